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
}

pub fn bake_face(scene: &Scene, frame: &FaceFrame, samples: u32, progress: &(dyn Fn(u64) + Sync)) -> ReliefTexture {
    let Cast {
        w,
        h,
        k,
        grid,
        dir,
        extent,
        gap,
        basis,
        ..
    } = Cast::new(frame, samples);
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
                    for ty_ in 0..th {
                        for tx_ in 0..tw {
                            s.texel_hits.clear();
                            for j in 0..k {
                                for i in 0..k {
                                    let th_ = s.tile_hits[(ty_ * k + j) * ni + tx_ * k + i];
                                    if th_.is_hit() {
                                        s.texel_hits.push(scene.shade(th_.triangle as usize, th_.bary, dir, th_.t as f32));
                                    }
                                }
                            }
                            if let Some((color, nd)) = resolve(&mut s.texel_hits, k, gap, extent, basis) {
                                let idx = ty_ * w + x0 + tx_;
                                cband[idx] = color;
                                ndband[idx] = nd;
                            }
                        }
                    }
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

/// The layers behind the first of a face (layer 1, 2, … up to `max_behind` of them) under the
/// texels `first` covers, on the same K×K sub-samples, each resolved like the first; the list
/// ends at the last layer any ray finds. A ray's layers are the hits [`LayerWalk`] picks, with
/// a gap of `CLUSTER_GAP_TEXELS`, within [`LAYER_CROSSINGS`] hits per layer. Every layer
/// comes from one walk: each tile traversal hands every ray its next few hits in order
/// ([`Scene::trace_tile_hits`]), and a tile is traced again, from past each ray's last hit,
/// only while some ray's set was full and it still looks for layers ([`Scene::trace_layers`]
/// is the single-ray reference). The scene should know its open surfaces
/// ([`Scene::with_open_surfaces`]), or a sheet seen through another sheet is lost. Seams
/// along occluders are then filled from the layer in front ([`SEAM_TEXELS`]).
pub fn bake_layers(scene: &Scene, frame: &FaceFrame, samples: u32, first: &ReliefTexture, max_behind: usize) -> Vec<ReliefTexture> {
    let mut layers = walk_layers(scene, frame, samples, first, max_behind);
    let Cast { w, h, texel, extent, .. } = Cast::new(frame, samples);
    let close = SEAM_TEXELS * texel / extent as f32;
    for l in 0..layers.len() {
        let (front, rest) = layers.split_at_mut(l);
        let front = front.last().unwrap_or(first);
        fill_seams(&mut rest[0], front, w, h, close);
    }
    layers
}

/// The layers of [`bake_layers`] as the rays find them, before seams are filled.
fn walk_layers(scene: &Scene, frame: &FaceFrame, samples: u32, first: &ReliefTexture, max_behind: usize) -> Vec<ReliefTexture> {
    let Cast {
        w,
        h,
        k,
        grid,
        dir,
        extent,
        texel,
        gap,
        basis,
    } = Cast::new(frame, samples);
    let max_behind = max_behind.min(MAX_LAYERS - 1);
    if max_behind == 0 {
        return Vec::new();
    }
    let mut layers: Vec<ReliefTexture> = (0..max_behind).map(|_| ReliefTexture::empty(frame.width, frame.height)).collect();
    // Past a hit (and a neighbour sharing its edge at the same distance).
    let step = texel as f64 * 1e-4;
    let n = TILE * TILE * k * k;
    // Bands of TILE rows, each written by one task: per layer, its colour and normal rows.
    let mut bands: Vec<Vec<BandRows>> = (0..h.div_ceil(TILE)).map(|_| Vec::with_capacity(max_behind)).collect();
    for layer in layers.iter_mut() {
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
                    if !(0..th).any(|ty| (0..tw).any(|tx| first.color[(y0 + ty) * w + x0 + tx][3] > 0)) {
                        continue;
                    }
                    let (ni, nj) = (tw * k, th * k);
                    let tile = (x0 * k, y0 * k, ni, nj);
                    // Each traversal hands every ray its next TILE_HITS hits; a ray whose
                    // set was full and that still looks for layers is traced again from past
                    // its last hit. The first traversal starts at the face plane.
                    walks[..ni * nj].fill(Walk::IDLE);
                    let mut first_pass = true;
                    loop {
                        scene.trace_tile_hits(&grid, tile, (!first_pass).then_some(&tmin[..ni * nj]), hits, scratch);
                        let mut active = 0;
                        for r in 0..ni * nj {
                            if !first_pass && !tmin[r].is_finite() {
                                continue;
                            }
                            let walk = &mut walks[r];
                            // Hits at or before `cursor` are the last hit's twins (a neighbour
                            // sharing its edge at the same distance): as if traced from past it.
                            let mut cursor = if first_pass { f64::NEG_INFINITY } else { tmin[r] };
                            let mut done = false;
                            for hit in hits[r].as_slice() {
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
                                        if walk.count == max_behind {
                                            done = true;
                                            break;
                                        }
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
                    for (l, (cband, ndband)) in out.iter_mut().enumerate() {
                        for ty_ in 0..th {
                            for tx_ in 0..tw {
                                texel_hits.clear();
                                for j in 0..k {
                                    for i in 0..k {
                                        let walk = &walks[(ty_ * k + j) * ni + tx_ * k + i];
                                        if l < walk.count {
                                            let f = walk.found[l];
                                            texel_hits.push(scene.shade(f.triangle as usize, f.bary, dir, f.t as f32));
                                        }
                                    }
                                }
                                if let Some((color, nd)) = resolve(texel_hits, k, gap, extent, basis) {
                                    let idx = ty_ * w + x0 + tx_;
                                    cband[idx] = color;
                                    ndband[idx] = nd;
                                    count[l] += 1;
                                }
                            }
                        }
                    }
                }
                count
            },
        )
        .reduce(|| vec![0; max_behind], |a, b| a.iter().zip(&b).map(|(x, y)| x + y).collect());
    drop(bands);
    let kept = found.iter().rposition(|&c| c > 0).map_or(0, |l| l + 1);
    layers.truncate(kept);
    layers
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
            let layers = walk_layers(&scene, &frame, 1, &first, 4);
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
