//! Casting one face: K×K sub-samples per texel traced a tile at a time, nearest depth
//! cluster per texel, averaging in linear light.

use glam::{Vec3, Vec4};
use rayon::prelude::*;
use relief_core::{FaceFrame, ReliefTexture, CLUSTER_GAP_TEXELS};
use relief_mesh::linear_to_srgb;

use crate::scene::{Hit, HitSet, LayerWalk, RayGrid, Scene, TileHit, TileHits, TileScratch, LAYER_CROSSINGS, MAX_LAYERS};

/// Texels per side of a traversal tile. 8×8 texels of 2×2 samples is 256 rays sharing one
/// BVH walk; larger tiles visit more nodes that only some rays need.
const TILE: usize = 8;

struct Scratch {
    tile: TileScratch,
    tile_hits: Vec<TileHit>,
    texel_hits: Vec<Hit>,
}

/// What casting a face's rays needs, from its frame and K.
#[derive(Clone, Copy)]
struct Cast {
    w: usize,
    h: usize,
    k: usize,
    grid: RayGrid,
    /// The rays' direction, −n.
    dir: Vec3,
    extent: f64,
    texel: f32,
    /// Depth gap between two clusters of a texel's hits ([`CLUSTER_GAP_TEXELS`]).
    gap: f32,
    /// The face's tangent frame (x̂, ŷ, ẑ).
    basis: (Vec3, Vec3, Vec3),
}

impl Cast {
    fn new(frame: &FaceFrame, samples: u32) -> Cast {
        let texel = frame.a.length() as f32;
        let (tx, ty, tz) = frame.tangent_frame();
        Cast {
            w: frame.width as usize,
            h: frame.height as usize,
            k: samples as usize,
            grid: RayGrid::new(frame, samples),
            dir: (-frame.normal).as_vec3(),
            extent: frame.depth_extent(),
            texel,
            gap: CLUSTER_GAP_TEXELS * texel,
            basis: (tx.as_vec3(), ty.as_vec3(), tz.as_vec3()),
        }
    }

    /// Resolve the `tw × th` texels of the tile at texel column `x0` of a band from their
    /// sub-samples' hits (`hit(r)`: the hit, if any, of the tile's ray `r`, row-major over
    /// the tile's `tw·k × th·k` rays), into the band's colour and normal-depth rows. Returns
    /// how many texels it covered.
    fn resolve_tile(
        &self,
        scene: &Scene,
        (x0, tw, th): (usize, usize, usize),
        texel_hits: &mut Vec<Hit>,
        (cband, ndband): (&mut [[u8; 4]], &mut [[f32; 4]]),
        hit: impl Fn(usize) -> Option<TileHit>,
    ) -> usize {
        let (k, ni) = (self.k, tw * self.k);
        let mut covered = 0;
        for ty in 0..th {
            for tx in 0..tw {
                texel_hits.clear();
                for j in 0..k {
                    for i in 0..k {
                        if let Some(f) = hit((ty * k + j) * ni + tx * k + i) {
                            texel_hits.push(scene.shade(f.triangle as usize, f.bary, self.dir, f.t as f32));
                        }
                    }
                }
                if let Some((color, nd)) = resolve(texel_hits, k, self.gap, self.extent, self.basis) {
                    let idx = ty * self.w + x0 + tx;
                    cband[idx] = color;
                    ndband[idx] = nd;
                    covered += 1;
                }
            }
        }
        covered
    }
}

pub fn bake_face(scene: &Scene, frame: &FaceFrame, samples: u32, progress: &(dyn Fn(u64) + Sync)) -> ReliefTexture {
    let cast = Cast::new(frame, samples);
    let Cast { w, h, k, grid, .. } = cast;
    let mut tex = ReliefTexture::empty(frame.width, frame.height);

    tex.color
        .par_chunks_mut(w * TILE)
        .zip(tex.normal_depth.par_chunks_mut(w * TILE))
        .enumerate()
        .for_each_init(
            || Scratch {
                tile: TileScratch::default(),
                tile_hits: vec![TileHit::NONE; TILE * TILE * k * k],
                texel_hits: Vec::with_capacity(k * k),
            },
            |s, (band, (cband, ndband))| {
                let y0 = band * TILE;
                let th = TILE.min(h - y0);
                for x0 in (0..w).step_by(TILE) {
                    let tw = TILE.min(w - x0);
                    let (ni, nj) = (tw * k, th * k);
                    scene.trace_tile(&grid, (x0 * k, y0 * k, ni, nj), &mut s.tile_hits, &mut s.tile);
                    let hits = &s.tile_hits;
                    cast.resolve_tile(scene, (x0, tw, th), &mut s.texel_hits, (cband, ndband), |r| {
                        Some(hits[r]).filter(TileHit::is_hit)
                    });
                }
                progress(th as u64);
            },
        );
    tex
}

/// One texel from its hit sub-samples: coverage from all of them; colour, normal and depth
/// from the nearest depth cluster only.
fn resolve(hits: &mut [Hit], k: usize, gap: f32, extent: f64, (tx, ty, tz): (Vec3, Vec3, Vec3)) -> Option<([u8; 4], [f32; 4])> {
    if hits.is_empty() {
        return None;
    }
    let coverage = hits.len() as f32 / (k * k) as f32;
    // Sort by depth (a total order, so the result is deterministic) and cut at the first gap.
    hits.sort_by(|p, q| p.t.total_cmp(&q.t));
    let mut n = 1;
    while n < hits.len() && hits[n].t - hits[n - 1].t <= gap {
        n += 1;
    }
    let cluster = &hits[..n];
    let mut color = Vec4::ZERO;
    let mut normal = Vec3::ZERO;
    let mut t = 0.0f64;
    for hit in cluster {
        color += hit.color;
        normal += hit.normal;
        t += hit.t as f64;
    }
    color /= n as f32;
    let normal = normal.normalize_or(hits[0].normal);
    let nt = Vec3::new(normal.dot(tx), normal.dot(ty), normal.dot(tz)).normalize_or(Vec3::Z);
    let depth = ((t / n as f64) / extent).clamp(0.0, 1.0) as f32;
    Some((
        [
            linear_to_srgb(color.x),
            linear_to_srgb(color.y),
            linear_to_srgb(color.z),
            (coverage * 255.0).round() as u8,
        ],
        [nt.x, nt.y, nt.z, depth],
    ))
}

/// A seam texel of a layer behind (empty there, covered in the layer in front) copies the
/// layer in front when its depth lies within this many texels of a 4-neighbour's depth in
/// the layer behind: the surface seen directly beside an occluder and the same surface seen
/// behind it then join into one continuous sheet in the layer behind, with no crack along
/// the occluder's outline.
const SEAM_TEXELS: f32 = 4.0;

/// One layer's colour and normal-depth rows of a band.
type BandRows<'a> = (&'a mut [[u8; 4]], &'a mut [[f32; 4]]);

/// Per-ray state of the layer walk: the rule's, the layers found and the hits left to walk.
#[derive(Clone, Copy)]
struct Walk {
    rule: LayerWalk,
    /// Whether the ray's first hit (the first layer's, never a layer behind) was walked.
    started: bool,
    found: [TileHit; MAX_LAYERS - 1],
    count: usize,
    budget: usize,
}

impl Walk {
    const IDLE: Walk = Walk {
        rule: LayerWalk::NEW,
        started: false,
        found: [TileHit::NONE; MAX_LAYERS - 1],
        count: 0,
        budget: 0,
    };
}

/// The first layer of a face and the layers behind it (layer 1, 2, … up to `max_behind` of
/// them), on the same K×K sub-samples, each resolved like the first ([`bake_face`]'s texels
/// exactly); the list ends at the last layer any ray finds. A ray's layers are the hits
/// [`LayerWalk`] picks, with a gap of `CLUSTER_GAP_TEXELS`, within [`LAYER_CROSSINGS`] hits
/// per layer. Every layer comes from one walk: each tile traversal hands every ray its next
/// few hits in order ([`Scene::trace_tile_hits`]), the first of them the first layer's, and
/// a tile is traced again, from past each ray's last hit, only while some ray's set was full
/// and it still looks for layers ([`Scene::trace_layers`] is the single-ray reference). The
/// scene should know its open surfaces ([`Scene::with_open_surfaces`]), or a sheet seen
/// through another sheet is lost. Seams along occluders are then filled from the layer in
/// front ([`SEAM_TEXELS`]).
pub fn bake_layers(
    scene: &Scene,
    frame: &FaceFrame,
    samples: u32,
    max_behind: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> (ReliefTexture, Vec<ReliefTexture>) {
    let (first, mut layers) = walk_layers(scene, frame, samples, max_behind, progress);
    let Cast { w, h, texel, extent, .. } = Cast::new(frame, samples);
    let close = SEAM_TEXELS * texel / extent as f32;
    for l in 0..layers.len() {
        let (front, rest) = layers.split_at_mut(l);
        let front = front.last().unwrap_or(&first);
        fill_seams(&mut rest[0], front, w, h, close);
    }
    (first, layers)
}

/// The layers of [`bake_layers`] as the rays find them, before seams are filled.
fn walk_layers(
    scene: &Scene,
    frame: &FaceFrame,
    samples: u32,
    max_behind: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> (ReliefTexture, Vec<ReliefTexture>) {
    let cast = Cast::new(frame, samples);
    let Cast {
        w,
        h,
        k,
        grid,
        dir,
        texel,
        gap,
        ..
    } = cast;
    let max_behind = max_behind.min(MAX_LAYERS - 1);
    let mut first = ReliefTexture::empty(frame.width, frame.height);
    let mut layers: Vec<ReliefTexture> = (0..max_behind).map(|_| ReliefTexture::empty(frame.width, frame.height)).collect();
    // Past a hit (and a neighbour sharing its edge at the same distance).
    let step = texel as f64 * 1e-4;
    let n = TILE * TILE * k * k;
    // Bands of TILE rows, each written by one task: per layer, the first first, its colour
    // and normal rows.
    let mut bands: Vec<Vec<BandRows>> = (0..h.div_ceil(TILE)).map(|_| Vec::with_capacity(max_behind + 1)).collect();
    for layer in std::iter::once(&mut first).chain(layers.iter_mut()) {
        for (band, (c, nd)) in layer
            .color
            .chunks_mut(w * TILE)
            .zip(layer.normal_depth.chunks_mut(w * TILE))
            .enumerate()
        {
            bands[band].push((c, nd));
        }
    }
    let found: Vec<usize> = bands
        .par_iter_mut()
        .enumerate()
        .map_init(
            || {
                (
                    TileScratch::default(),
                    vec![TileHits::EMPTY; n],
                    vec![0.0f64; n],
                    vec![Walk::IDLE; n],
                    Vec::with_capacity(k * k),
                )
            },
            |(scratch, hits, tmin, walks, texel_hits), (band, out)| {
                let y0 = band * TILE;
                let th = TILE.min(h - y0);
                let mut count = vec![0usize; max_behind];
                for x0 in (0..w).step_by(TILE) {
                    let tw = TILE.min(w - x0);
                    let (ni, nj) = (tw * k, th * k);
                    let tile = (x0 * k, y0 * k, ni, nj);
                    // Each traversal hands every ray its next TILE_HITS hits; a ray whose
                    // set was full and that still looks for layers is traced again from past
                    // its last hit. The first traversal starts at the face plane, and its
                    // nearest hits are the first layer's.
                    walks[..ni * nj].fill(Walk::IDLE);
                    let mut first_pass = true;
                    loop {
                        scene.trace_tile_hits(&grid, tile, (!first_pass).then_some(&tmin[..ni * nj]), hits, scratch);
                        if first_pass {
                            let (c, nd) = &mut out[0];
                            let hits = &*hits;
                            cast.resolve_tile(scene, (x0, tw, th), texel_hits, (c, nd), |r| hits[r].as_slice().first().copied());
                        }
                        let mut active = 0;
                        for r in 0..ni * nj {
                            if !first_pass && !tmin[r].is_finite() {
                                continue;
                            }
                            let walk = &mut walks[r];
                            // Hits at or before `cursor` are the last hit's twins (a neighbour
                            // sharing its edge at the same distance): as if traced from past it.
                            let mut cursor = if first_pass { f64::NEG_INFINITY } else { tmin[r] };
                            let mut done = max_behind == 0;
                            for hit in hits[r].as_slice() {
                                if done {
                                    break;
                                }
                                if !(hit.t > cursor) {
                                    continue;
                                }
                                let crossing = scene.crossing(hit.triangle as usize, dir);
                                if !walk.started {
                                    // A first hit is never a layer behind.
                                    walk.rule.is_layer(hit.t, crossing, gap as f64);
                                    walk.started = true;
                                    walk.budget = LAYER_CROSSINGS * max_behind - 1;
                                } else {
                                    if walk.budget == 0 {
                                        done = true;
                                        break;
                                    }
                                    walk.budget -= 1;
                                    if walk.rule.is_layer(hit.t, crossing, gap as f64) {
                                        walk.found[walk.count] = *hit;
                                        walk.count += 1;
                                        done = walk.count == max_behind;
                                    }
                                }
                                cursor = hit.t + step;
                            }
                            if done || !hits[r].is_full() {
                                tmin[r] = f64::INFINITY;
                            } else {
                                tmin[r] = cursor;
                                active += 1;
                            }
                        }
                        first_pass = false;
                        if active == 0 {
                            break;
                        }
                    }
                    for (l, (cband, ndband)) in out.iter_mut().skip(1).enumerate() {
                        let walks = &*walks;
                        count[l] += cast.resolve_tile(scene, (x0, tw, th), texel_hits, (cband, ndband), |r| {
                            let walk = &walks[r];
                            (l < walk.count).then(|| walk.found[l])
                        });
                    }
                }
                progress(th as u64);
                count
            },
        )
        .reduce(|| vec![0; max_behind], |a, b| a.iter().zip(&b).map(|(x, y)| x + y).collect());
    drop(bands);
    let kept = found.iter().rposition(|&c| c > 0).map_or(0, |l| l + 1);
    layers.truncate(kept);
    (first, layers)
}

/// A seam texel of a layer (empty there, covered in the layer in front) copies the layer in
/// front when its depth lies within `close` of a 4-neighbour's depth in this layer.
fn fill_seams(tex: &mut ReliefTexture, front: &ReliefTexture, w: usize, h: usize, close: f32) {
    let layer = tex.clone();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if layer.color[i][3] != 0 || front.color[i][3] == 0 {
                continue;
            }
            let s = front.normal_depth[i][3];
            let near = [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)].iter().any(|&(dx, dy)| {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    return false;
                }
                let j = ny as usize * w + nx as usize;
                layer.color[j][3] != 0 && (layer.normal_depth[j][3] - s).abs() <= close
            });
            if near {
                tex.color[i] = front.color[i];
                tex.normal_depth[i] = front.normal_depth[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use relief_core::{Face, ReliefBox};
    use relief_mesh::{shapes, Material};

    /// The tiled layer walk against the single-ray reference [`Scene::trace_layers`],
    /// one ray per texel, on a torus seen along its axis and across it (two and four
    /// crossings) and a box inside a box (nested shells).
    #[test]
    fn tiled_second_layers_match_single_rays() {
        let mut mesh = shapes::torus(1.0, 0.35, 48, 24, Material::default());
        mesh.append(shapes::cuboid(
            DVec3::new(1.6, -0.4, -0.4),
            DVec3::new(2.4, 0.4, 0.4),
            Material::default(),
        ));
        mesh.append(shapes::cuboid(
            DVec3::new(1.8, -0.2, -0.2),
            DVec3::new(2.2, 0.2, 0.2),
            Material::default(),
        ));
        // Off the symmetric placement, so that no texel's ray runs exactly through a
        // triangle edge, where the single-ray f32 test can slip between two triangles (the
        // tiled test has an edge slack).
        for p in &mut mesh.positions {
            *p += glam::Vec3::new(0.01234, 0.00711, 0.00493);
        }
        // And an open sheet (two-sided) in front of it all: every ray through it has one
        // more layer.
        // Tilted the same way to every axis (54.7°), so no face's rays graze it, and clear
        // of the other parts (x + y + z = −2.3), so no two hits coincide where it would
        // cut through them.
        let (u, v) = (DVec3::new(1.0, -1.0, 0.0) / 2f64.sqrt(), DVec3::new(1.0, 1.0, -2.0) / 6f64.sqrt());
        mesh.append(shapes::sheet(8, 8, Material::default(), |s, t| {
            DVec3::splat(-2.3 / 3.0) + u * (3.0 * s - 1.5) + v * (2.4 * t - 1.2)
        }));
        let scene = Scene::build(&mesh).with_open_surfaces();
        let (lo, hi) = mesh.bounds();
        let rb = ReliefBox::fit(lo.as_dvec3(), hi.as_dvec3(), 48);
        let mut compared = [0; 4];
        for face in Face::ALL {
            let frame = rb.frame(face);
            let first = bake_face(&scene, &frame, 1, &|_| {});
            let (walked_first, layers) = walk_layers(&scene, &frame, 1, 4, &|_| {});
            // The walk's first layer is the first layer's own bake, texel for texel.
            assert!(
                walked_first.color == first.color && walked_first.normal_depth == first.normal_depth,
                "{face}: first layers differ"
            );
            let dir = (-frame.normal).as_vec3();
            let texel = frame.a.length() as f32;
            let extent = frame.depth_extent() as f32;
            for y in 0..frame.height {
                for x in 0..frame.width {
                    let i = (y * frame.width + x) as usize;
                    let origin = frame.point(x as f64 + 0.5, y as f64 + 0.5, 0.0).as_vec3();
                    let reference = if first.color[i][3] > 0 {
                        scene.trace_layers(origin, dir, extent * 1.0001, CLUSTER_GAP_TEXELS * texel, 4)
                    } else {
                        Vec::new()
                    };
                    for (l, count) in compared.iter_mut().enumerate() {
                        let got = layers.get(l).filter(|t| t.color[i][3] > 0).map(|t| t.normal_depth[i][3] * extent);
                        match (reference.get(l), got) {
                            (None, None) => {}
                            (Some(r), Some(t)) => {
                                assert!(
                                    (r.t - t).abs() <= 1e-3 * texel.max(1e-3),
                                    "{face} ({x}, {y}) layer {}: {t} against {}",
                                    l + 1,
                                    r.t
                                );
                                *count += 1;
                            }
                            (r, g) => panic!("{face} ({x}, {y}) layer {}: tiled {g:?}, single ray {:?}", l + 1, r.map(|h| h.t)),
                        }
                    }
                }
            }
        }
        assert!(
            compared[0] > 400 && compared[1] > 100 && compared[2] > 20,
            "layer texels compared: {compared:?}"
        );
    }
}
