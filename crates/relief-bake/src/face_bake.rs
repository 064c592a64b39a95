//! Casting one face: K×K sub-samples per texel traced a tile at a time, nearest depth
//! cluster per texel, averaging in linear light.

use glam::{Vec3, Vec4};
use rayon::prelude::*;
use relief_core::{FaceFrame, ReliefTexture, CLUSTER_GAP_TEXELS};
use relief_mesh::linear_to_srgb;

use crate::scene::{Crossing, Hit, HitSet, LayerWalk, RayGrid, Scene, TileHit, TileHits, TileScratch, LAYER_CROSSINGS, MAX_LAYERS};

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

/// Per-ray state of the layer walk: the rule's, the first hit, the layers found and the
/// hits left to walk.
#[derive(Clone, Copy)]
struct Walk {
    rule: LayerWalk,
    /// The ray's first hit (the first layer's, never a layer behind); none before it.
    first: TileHit,
    found: [TileHit; MAX_LAYERS - 1],
    count: usize,
    budget: usize,
    /// Whether the walk wants no more hits: every layer found, or the budget spent.
    done: bool,
}

impl Walk {
    const IDLE: Walk = Walk {
        rule: LayerWalk::NEW,
        first: TileHit::NONE,
        found: [TileHit::NONE; MAX_LAYERS - 1],
        count: 0,
        budget: 0,
        done: false,
    };

    /// Take the ray's next hit (beyond the last one's twins): the first is the first
    /// layer's; after it, each of the next `LAYER_CROSSINGS · max_behind − 1` hits is fed to
    /// the rule.
    fn take(&mut self, hit: TileHit, crossing: Crossing, gap: f64, max_behind: usize) {
        if self.done {
            return;
        }
        if !self.first.is_hit() {
            self.first = hit;
            self.rule.is_layer(hit.t, crossing, gap);
            self.budget = (LAYER_CROSSINGS * max_behind).saturating_sub(1);
            self.done = max_behind == 0;
            return;
        }
        if self.budget == 0 {
            self.done = true;
            return;
        }
        self.budget -= 1;
        if self.rule.is_layer(hit.t, crossing, gap) {
            self.found[self.count] = hit;
            self.count += 1;
            self.done = self.count == max_behind;
        }
    }
}

/// Hits a ray of a face pair keeps along its line for the opposite face (which walks them
/// from the other end); a line with more is traced again from the opposite face.
const LINE_HITS: usize = 64;

/// What [`Cast::walk_tile`]'s traversals need per ray: the tile's hit sets and each ray's
/// minimum distance (`+∞`: left out).
struct Tracer {
    tile: TileScratch,
    hits: Vec<TileHits>,
    tmin: Vec<f64>,
}

/// What a band task of the layer walk keeps from tile to tile.
struct WalkScratch {
    tracer: Tracer,
    walks: Vec<Walk>,
    /// Per ray, the hits along its line, nearest first, twins left out (face pairs only).
    line: Vec<Vec<TileHit>>,
    /// Per ray, whether `line` holds every hit along it.
    whole: Vec<bool>,
    /// The opposite face's walks, and which of its rays must be traced again.
    opposite: Vec<Walk>,
    retrace: Vec<bool>,
    texel_hits: Vec<Hit>,
}

impl WalkScratch {
    fn new(k: usize) -> WalkScratch {
        let n = TILE * TILE * k * k;
        WalkScratch {
            tracer: Tracer {
                tile: TileScratch::default(),
                hits: vec![TileHits::EMPTY; n],
                tmin: vec![0.0; n],
            },
            walks: vec![Walk::IDLE; n],
            line: vec![Vec::new(); n],
            whole: vec![false; n],
            opposite: vec![Walk::IDLE; n],
            retrace: vec![false; n],
            texel_hits: Vec::with_capacity(k * k),
        }
    }
}

/// A ray's hits along its line, for the opposite face: kept in `line` (up to `keep`, or as
/// many as the walk takes), `whole` set where they are all of them and no more than `keep`
/// (0: no line is whole, the opposite face traces every line itself).
struct Line<'a> {
    line: &'a mut [Vec<TileHit>],
    whole: &'a mut [bool],
    keep: usize,
}

impl Cast {
    /// Walk the layers of the tile's rays (sub-sample rectangle `tile`; only those set in
    /// `rays`, if given) into `walks`, `max_behind` layers behind the first at most. Each
    /// traversal hands every ray its next few hits in order ([`Scene::trace_tile_hits`]),
    /// the first of them the first layer's, and the tile is traced again, from past each
    /// ray's last hit, while some ray's set was full and it still wants hits: for its walk,
    /// or for `line`.
    #[allow(clippy::too_many_arguments)]
    fn walk_tile(
        &self,
        scene: &Scene,
        tile: (usize, usize, usize, usize),
        max_behind: usize,
        rays: Option<&[bool]>,
        s: &mut Tracer,
        walks: &mut [Walk],
        mut line: Option<Line>,
    ) {
        let n = tile.2 * tile.3;
        // Past a hit (and a neighbour sharing its edge at the same distance).
        let step = self.texel as f64 * 1e-4;
        let gap = self.gap as f64;
        for r in 0..n {
            if rays.is_none_or(|m| m[r]) {
                walks[r] = Walk::IDLE;
                s.tmin[r] = f64::NEG_INFINITY;
            } else {
                s.tmin[r] = f64::INFINITY;
            }
        }
        if let Some(l) = &mut line {
            l.line[..n].iter_mut().for_each(Vec::clear);
            l.whole[..n].fill(false);
        }
        let mut first_pass = true;
        loop {
            // The first traversal of every ray starts at the face plane.
            let tmin = (!first_pass || rays.is_some()).then_some(&s.tmin[..n]);
            scene.trace_tile_hits(&self.grid, tile, tmin, &mut s.hits, &mut s.tile);
            first_pass = false;
            let mut active = 0;
            for (r, walk) in walks[..n].iter_mut().enumerate() {
                if s.tmin[r] == f64::INFINITY {
                    continue;
                }
                // Hits at or before `cursor` are the last hit's twins (a neighbour sharing
                // its edge at the same distance): as if traced from past it.
                let mut cursor = s.tmin[r];
                for &hit in s.hits[r].as_slice() {
                    if walk.done && line.is_none() {
                        break;
                    }
                    if !(hit.t > cursor) {
                        continue;
                    }
                    if !walk.done {
                        walk.take(hit, scene.crossing(hit.triangle as usize, self.dir), gap, max_behind);
                    }
                    if let Some(l) = &mut line {
                        l.line[r].push(hit);
                    }
                    cursor = hit.t + step;
                }
                let wants_line = line.as_ref().is_some_and(|l| l.line[r].len() < l.keep);
                if !s.hits[r].is_full() {
                    s.tmin[r] = f64::INFINITY;
                    if let Some(l) = &mut line {
                        l.whole[r] = l.keep > 0 && l.line[r].len() <= l.keep;
                    }
                } else if walk.done && !wants_line {
                    s.tmin[r] = f64::INFINITY;
                } else {
                    s.tmin[r] = cursor;
                    active += 1;
                }
            }
            if active == 0 {
                break;
            }
        }
    }

    /// Resolve the tile's texels (at texel column `x0` of the band, `tw × th`) from its
    /// rays' walks: the first layer into `out[0]`, layer `l` behind it into `out[l]`,
    /// counting the texels each layer behind covers into `count`.
    fn resolve_walks(
        &self,
        scene: &Scene,
        texels: (usize, usize, usize),
        walks: &[Walk],
        texel_hits: &mut Vec<Hit>,
        out: &mut [BandRows],
        count: &mut [usize],
    ) {
        let (c, nd) = &mut out[0];
        self.resolve_tile(scene, texels, texel_hits, (c, nd), |r| Some(walks[r].first).filter(TileHit::is_hit));
        // Layers no ray of the tile reached stay empty.
        let reached = walks[..texels.1 * texels.2 * self.k * self.k]
            .iter()
            .map(|w| w.count)
            .max()
            .unwrap_or(0);
        for (l, (cband, ndband)) in out.iter_mut().skip(1).take(reached).enumerate() {
            count[l] += self.resolve_tile(scene, texels, texel_hits, (cband, ndband), |r| {
                let walk = &walks[r];
                (l < walk.count).then(|| walk.found[l])
            });
        }
    }
}

/// The first layer of a face and the layers behind it (layer 1, 2, … up to `max_behind` of
/// them), on the same K×K sub-samples, each resolved like the first ([`bake_face`]'s texels
/// exactly); the list ends at the last layer any ray finds. A ray's layers are the hits
/// [`LayerWalk`] picks, with a gap of `CLUSTER_GAP_TEXELS`, within [`LAYER_CROSSINGS`] hits
/// per layer, from one walk ([`Cast::walk_tile`]; [`Scene::trace_layers`] is the single-ray
/// reference). The scene should know its open surfaces ([`Scene::with_open_surfaces`]), or a
/// sheet seen through another sheet is lost. Seams along occluders are then filled from the
/// layer in front ([`SEAM_TEXELS`]). [`bake_layer_pair`] bakes a face and its opposite for
/// about the cost of one.
pub fn bake_layers(
    scene: &Scene,
    frame: &FaceFrame,
    samples: u32,
    max_behind: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> (ReliefTexture, Vec<ReliefTexture>) {
    let layers = walk_layers(scene, frame, samples, max_behind, progress);
    fill_all_seams(frame, samples, layers)
}

/// [`bake_layers`] of a face and of its opposite face (the box face across from it), from
/// one walk along their common lines: the two faces' sub-sample rays lie on the same lines,
/// run the opposite way, so the hits one face's rays meet, walked from the far end, are the
/// other face's ([`walk_pair`]).
pub fn bake_layer_pair(
    scene: &Scene,
    frames: (&FaceFrame, &FaceFrame),
    samples: u32,
    max_behind: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> [(ReliefTexture, Vec<ReliefTexture>); 2] {
    let [a, b] = walk_pair(scene, frames, samples, max_behind, LINE_HITS, progress);
    [fill_all_seams(frames.0, samples, a), fill_all_seams(frames.1, samples, b)]
}

/// Split a walk's layers into the first and those behind it, with their seams filled.
fn fill_all_seams(frame: &FaceFrame, samples: u32, mut layers: Vec<ReliefTexture>) -> (ReliefTexture, Vec<ReliefTexture>) {
    let Cast { w, h, texel, extent, .. } = Cast::new(frame, samples);
    let close = SEAM_TEXELS * texel / extent as f32;
    let first = layers.remove(0);
    for l in 0..layers.len() {
        let (front, rest) = layers.split_at_mut(l);
        let front = front.last().unwrap_or(&first);
        fill_seams(&mut rest[0], front, w, h, close);
    }
    (first, layers)
}

/// Textures for a face's first layer and `max_behind` layers behind it, to be walked into:
/// the first empty ([`ReliefTexture::empty`]), those behind all zeros until [`drop_empty`]
/// keeps them (zeroed memory is handed out untouched, so the pages of the layers no ray
/// reaches are never written).
fn empty_layers(frame: &FaceFrame, max_behind: usize) -> Vec<ReliefTexture> {
    let n = frame.width as usize * frame.height as usize;
    let zeros = || ReliefTexture {
        width: frame.width,
        height: frame.height,
        color: vec![[0; 4]; n],
        normal_depth: vec![[0.0; 4]; n],
    };
    std::iter::once(ReliefTexture::empty(frame.width, frame.height))
        .chain((0..max_behind).map(|_| zeros()))
        .collect()
}

/// Bands of TILE rows of each layer (the first first), each band written by one task; with
/// `from_end`, band 0 is the last TILE rows (of a face whose rows run the other way).
fn layer_bands(layers: &mut [ReliefTexture], w: usize, from_end: bool) -> Vec<Vec<BandRows<'_>>> {
    let h = layers.first().map_or(0, |t| t.height as usize);
    let mut bands: Vec<Vec<BandRows>> = (0..h.div_ceil(TILE)).map(|_| Vec::with_capacity(layers.len())).collect();
    for layer in layers {
        let rows: Vec<BandRows> = if from_end {
            layer
                .color
                .rchunks_mut(w * TILE)
                .zip(layer.normal_depth.rchunks_mut(w * TILE))
                .collect()
        } else {
            layer
                .color
                .chunks_mut(w * TILE)
                .zip(layer.normal_depth.chunks_mut(w * TILE))
                .collect()
        };
        for (band, rows) in rows.into_iter().enumerate() {
            bands[band].push(rows);
        }
    }
    bands
}

/// Drop the empty layers at the back (the first layer always stays), and give the texels
/// no ray covered in those kept behind it an empty texel's values (as
/// [`ReliefTexture::empty`]'s).
fn drop_empty(mut layers: Vec<ReliefTexture>, found: &[usize]) -> Vec<ReliefTexture> {
    let kept = found.iter().rposition(|&c| c > 0).map_or(0, |l| l + 1);
    layers.truncate(kept + 1);
    let empty = ReliefTexture::empty(1, 1).normal_depth[0];
    for layer in layers.iter_mut().skip(1) {
        for (c, nd) in layer.color.iter().zip(layer.normal_depth.iter_mut()) {
            if c[3] == 0 {
                *nd = empty;
            }
        }
    }
    layers
}

/// The layers of [`bake_layers`] (the first first) as the rays find them, before seams are
/// filled.
fn walk_layers(scene: &Scene, frame: &FaceFrame, samples: u32, max_behind: usize, progress: &(dyn Fn(u64) + Sync)) -> Vec<ReliefTexture> {
    let cast = Cast::new(frame, samples);
    let Cast { w, h, k, .. } = cast;
    let max_behind = max_behind.min(MAX_LAYERS - 1);
    let mut layers = empty_layers(frame, max_behind);
    let found: Vec<usize> = layer_bands(&mut layers, w, false)
        .par_iter_mut()
        .enumerate()
        .map_init(
            || WalkScratch::new(k),
            |s, (band, out)| {
                let y0 = band * TILE;
                let th = TILE.min(h - y0);
                let mut count = vec![0usize; max_behind];
                for x0 in (0..w).step_by(TILE) {
                    let tw = TILE.min(w - x0);
                    let tile = (x0 * k, y0 * k, tw * k, th * k);
                    cast.walk_tile(scene, tile, max_behind, None, &mut s.tracer, &mut s.walks, None);
                    cast.resolve_walks(scene, (x0, tw, th), &s.walks, &mut s.texel_hits, out, &mut count);
                }
                progress(th as u64);
                count
            },
        )
        .reduce(|| vec![0; max_behind], add_counts);
    drop_empty(layers, &found)
}

fn add_counts(a: Vec<usize>, b: Vec<usize>) -> Vec<usize> {
    a.iter().zip(&b).map(|(x, y)| x + y).collect()
}

/// The layers of a face and of its opposite (`frames`), before seams are filled, from one
/// walk of the first face's rays that keeps, per ray, up to `keep` hits along its line: the
/// opposite face's ray on that line walks them from the far end (its first layer is the
/// line's last hit), and traces a line with more itself. The faces' sub-sample grids
/// coincide, mirrored along the columns (x and z faces) or the rows (y faces).
fn walk_pair(
    scene: &Scene,
    (fa, fb): (&FaceFrame, &FaceFrame),
    samples: u32,
    max_behind: usize,
    keep: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> [Vec<ReliefTexture>; 2] {
    assert_eq!(fa.face.opposite(), fb.face, "a face pair is a face and its opposite");
    let (ca, cb) = (Cast::new(fa, samples), Cast::new(fb, samples));
    let Cast { w, h, k, .. } = ca;
    assert!(cb.w == w && cb.h == h && cb.k == k, "opposite faces share their grid");
    // Which way the opposite face's grid runs against this one's.
    let columns = fa.a.dot(fb.a) < 0.0;
    debug_assert!(columns != (fa.b.dot(fb.b) < 0.0), "exactly one axis of the grid is mirrored");
    let max_behind = max_behind.min(MAX_LAYERS - 1);
    let (tmax, gap, dir_b) = (ca.extent, cb.gap as f64, cb.dir);
    let mut layers_a = empty_layers(fa, max_behind);
    let mut layers_b = empty_layers(fb, max_behind);
    let bands_b = layer_bands(&mut layers_b, w, !columns);
    let (found_a, found_b) = layer_bands(&mut layers_a, w, false)
        .into_par_iter()
        .zip(bands_b)
        .enumerate()
        .map_init(
            || WalkScratch::new(k),
            |s, (band, (mut out_a, mut out_b))| {
                let y0 = band * TILE;
                let th = TILE.min(h - y0);
                let (mut count_a, mut count_b) = (vec![0usize; max_behind], vec![0usize; max_behind]);
                for x0 in (0..w).step_by(TILE) {
                    let tw = TILE.min(w - x0);
                    let (ni, nj) = (tw * k, th * k);
                    let lines = Line {
                        line: &mut s.line,
                        whole: &mut s.whole,
                        keep,
                    };
                    ca.walk_tile(
                        scene,
                        (x0 * k, y0 * k, ni, nj),
                        max_behind,
                        None,
                        &mut s.tracer,
                        &mut s.walks,
                        Some(lines),
                    );
                    ca.resolve_walks(scene, (x0, tw, th), &s.walks, &mut s.texel_hits, &mut out_a, &mut count_a);
                    // The opposite face's rays of these lines, in its own tile order.
                    let WalkScratch {
                        tracer,
                        line,
                        whole,
                        opposite,
                        retrace,
                        texel_hits,
                        ..
                    } = s;
                    let mut any = false;
                    for rb in 0..ni * nj {
                        let (i, j) = (rb % ni, rb / ni);
                        let ra = if columns { j * ni + (ni - 1 - i) } else { (nj - 1 - j) * ni + i };
                        retrace[rb] = !whole[ra];
                        any |= retrace[rb];
                        if retrace[rb] {
                            continue;
                        }
                        let walk = &mut opposite[rb];
                        *walk = Walk::IDLE;
                        for hit in line[ra].iter().rev() {
                            if walk.done {
                                break;
                            }
                            let hit = TileHit {
                                t: (tmax - hit.t).clamp(0.0, tmax),
                                ..*hit
                            };
                            walk.take(hit, scene.crossing(hit.triangle as usize, dir_b), gap, max_behind);
                        }
                    }
                    let (xb, yb) = if columns { (w - x0 - tw, y0) } else { (x0, h - y0 - th) };
                    if any {
                        cb.walk_tile(scene, (xb * k, yb * k, ni, nj), max_behind, Some(retrace), tracer, opposite, None);
                    }
                    cb.resolve_walks(scene, (xb, tw, th), opposite, texel_hits, &mut out_b, &mut count_b);
                }
                progress(2 * th as u64);
                (count_a, count_b)
            },
        )
        .reduce(
            || (vec![0; max_behind], vec![0; max_behind]),
            |(a0, b0), (a1, b1)| (add_counts(a0, a1), add_counts(b0, b1)),
        );
    [drop_empty(layers_a, &found_a), drop_empty(layers_b, &found_b)]
}

/// A seam texel of a layer (empty there, covered in the layer in front) copies the layer in
/// front when its depth lies within `close` of a 4-neighbour's depth in this layer.
fn fill_seams(tex: &mut ReliefTexture, front: &ReliefTexture, w: usize, h: usize, close: f32) {
    // Found against the layer as traced, then filled: a filled texel is no neighbour.
    let seams: Vec<usize> = (0..w * h)
        .filter(|&i| {
            if tex.color[i][3] != 0 || front.color[i][3] == 0 {
                return false;
            }
            let (x, y) = (i % w, i / w);
            let s = front.normal_depth[i][3];
            [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)].iter().any(|&(dx, dy)| {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    return false;
                }
                let j = ny as usize * w + nx as usize;
                tex.color[j][3] != 0 && (tex.normal_depth[j][3] - s).abs() <= close
            })
        })
        .collect();
    for i in seams {
        tex.color[i] = front.color[i];
        tex.normal_depth[i] = front.normal_depth[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use relief_core::{Face, ReliefBox};
    use relief_mesh::{shapes, Material, Mesh};

    /// A torus (two and four crossings, along its axis and across it) beside a box inside a
    /// box (nested shells): the layer walk's test scene.
    fn torus_and_nested_boxes() -> Mesh {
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
        mesh
    }

    /// The tiled layer walk against the single-ray reference [`Scene::trace_layers`],
    /// one ray per texel, on a torus seen along its axis and across it (two and four
    /// crossings) and a box inside a box (nested shells).
    #[test]
    fn tiled_second_layers_match_single_rays() {
        let mut mesh = torus_and_nested_boxes();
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
            let mut layers = walk_layers(&scene, &frame, 1, 4, &|_| {});
            let walked_first = layers.remove(0);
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

    /// The layers of a face pair from one walk against each face walked alone: the first
    /// face's exactly; the opposite face's, walked from the far end of the first face's
    /// lines, the same coverage and colours, and normals and depths to rounding (a depth is
    /// the extent less the first face's, not measured from the opposite plane; of two
    /// triangles meeting at a ray, each walk keeps the one its traversal found first); and with no
    /// line handed over (`keep` 0: the opposite face traces every line itself), exactly.
    /// The torus's silhouettes and the boxes' edges along the rays are where the two faces'
    /// rays must be the same lines to the bit ([`RayGrid`]).
    #[test]
    fn a_face_pair_walks_as_each_face_alone() {
        let mut mesh = torus_and_nested_boxes();
        mesh.append(shapes::sheet(6, 6, Material::default(), |s, t| {
            DVec3::new(3.0 * s - 1.0, 2.0 * t - 1.0, 0.6 + 0.3 * (4.0 * s).sin())
        }));
        let scene = Scene::build(&mesh).with_open_surfaces();
        let (lo, hi) = mesh.bounds();
        let rb = ReliefBox::fit(lo.as_dvec3(), hi.as_dvec3(), 45);
        let same = |a: &[ReliefTexture], b: &[ReliefTexture]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.color == y.color && x.normal_depth == y.normal_depth)
        };
        let mut behind = 0;
        for face in [Face::PosX, Face::PosY, Face::PosZ] {
            let (fa, fb) = (rb.frame(face), rb.frame(face.opposite()));
            for k in [1, 2] {
                let alone = [walk_layers(&scene, &fa, k, 4, &|_| {}), walk_layers(&scene, &fb, k, 4, &|_| {})];
                let [a, b] = walk_pair(&scene, (&fa, &fb), k, 4, LINE_HITS, &|_| {});
                assert!(same(&a, &alone[0]), "{face} k={k}: the first face differs from its walk alone");
                assert_eq!(b.len(), alone[1].len(), "{face} k={k}: layer count");
                for (l, (got, want)) in b.iter().zip(&alone[1]).enumerate() {
                    assert!(got.color == want.color, "{face} k={k} layer {l}: colours or coverage differ");
                    for (i, (g, w)) in got.normal_depth.iter().zip(&want.normal_depth).enumerate() {
                        assert!(
                            (0..4).all(|c| (g[c] - w[c]).abs() <= 1e-6),
                            "{face} k={k} layer {l} texel {i}: {g:?} {w:?}"
                        );
                    }
                    behind += usize::from(l > 0) * got.covered_texels();
                }
                let [a0, b0] = walk_pair(&scene, (&fa, &fb), k, 4, 0, &|_| {});
                assert!(
                    same(&a0, &alone[0]) && same(&b0, &alone[1]),
                    "{face} k={k}: with no line handed over"
                );
            }
        }
        assert!(behind > 1000, "layers behind compared: {behind} texels");
    }
}
