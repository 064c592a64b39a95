//! The mesh prepared for ray casting: a BVH2 built by obvhs over the triangles, a
//! tile-coherent traversal for the bake's parallel rays, and the per-hit shading.
//!
//! All rays of one face are parallel to a box axis and start on a regular grid in the face
//! plane, so a *tile* of them (a few texels square, every sub-sample) forms an axis-aligned
//! prism. [`Scene::trace_tile`] walks the BVH once per tile: a node is visited when its box
//! overlaps the prism and is nearer than the farthest current hit of the tile; at a leaf,
//! each triangle is tested only against the rays inside its projected bounding box (an
//! index range on the grid). This shares the traversal among all rays of the tile, the
//! "tile-coherent traversal" the design asks for, and is several times faster than single
//! rays (figures in docs/bake.md). [`Scene::trace`] is obvhs' own single-ray traversal,
//! kept as the independent reference the tests compare against.

use glam::{DVec2, DVec3, Vec2, Vec3, Vec3A, Vec4};
use obvhs::{
    bvh2::builder::build_bvh2_from_tris, bvh2::Bvh2, ray::Ray, ray::RayHit, rt_triangle::RtTriangle, triangle::Triangle, BvhBuildParams,
};
use relief_core::FaceFrame;
use relief_mesh::Mesh;

/// What a ray found: enough to shade and place the sample.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray.
    pub t: f32,
    /// Linear RGBA: base colour factor × texture × vertex colour.
    pub color: Vec4,
    /// Unit shading normal in object space, turned to face the ray.
    pub normal: Vec3,
}

/// The nearest hit of one ray of a tile: distance, original triangle, barycentrics of v1, v2.
#[derive(Clone, Copy, Debug)]
pub struct TileHit {
    pub t: f64,
    pub triangle: u32,
    pub bary: DVec2,
}

impl TileHit {
    pub const NONE: TileHit = TileHit {
        t: f64::INFINITY,
        triangle: u32::MAX,
        bary: DVec2::ZERO,
    };

    pub fn is_hit(&self) -> bool {
        self.triangle != u32::MAX
    }
}

/// What one ray of a tile keeps of the hits the traversal offers it: the nearest
/// ([`TileHit`], [`Scene::trace_tile`]) or the nearest few ([`TileHits`],
/// [`Scene::trace_tile_hits`]). One traversal serves both.
pub trait HitSet: Copy {
    /// No hit kept.
    const EMPTY: Self;
    /// The distance beyond which no hit can change the set.
    fn far(&self) -> f64;
    /// Keep `hit`, nearer than [`far`](Self::far).
    fn offer(&mut self, hit: TileHit);
}

impl HitSet for TileHit {
    const EMPTY: TileHit = TileHit::NONE;

    #[inline(always)]
    fn far(&self) -> f64 {
        self.t
    }

    #[inline(always)]
    fn offer(&mut self, hit: TileHit) {
        *self = hit;
    }
}

/// Hits a ray of the layer walk keeps per traversal: enough for three layers of a closed
/// mesh (enter, leave, enter, leave, enter) and a few extra crossings, so most rays need one
/// traversal for all their layers.
pub const TILE_HITS: usize = 8;

/// The nearest [`TILE_HITS`] hits of a ray, nearest first; hits at equal distance in the
/// order the traversal found them (as [`TileHit`] keeps the first found).
#[derive(Clone, Copy, Debug)]
pub struct TileHits {
    pub len: usize,
    pub hits: [TileHit; TILE_HITS],
}

impl TileHits {
    /// The hits kept, nearest first.
    pub fn as_slice(&self) -> &[TileHit] {
        &self.hits[..self.len]
    }

    /// Whether the set is full: hits beyond its last one may exist.
    pub fn is_full(&self) -> bool {
        self.len == TILE_HITS
    }
}

impl HitSet for TileHits {
    const EMPTY: TileHits = TileHits {
        len: 0,
        hits: [TileHit::NONE; TILE_HITS],
    };

    #[inline(always)]
    fn far(&self) -> f64 {
        if self.len == TILE_HITS {
            self.hits[TILE_HITS - 1].t
        } else {
            f64::INFINITY
        }
    }

    #[inline(always)]
    fn offer(&mut self, hit: TileHit) {
        let mut i = if self.len < TILE_HITS {
            self.len += 1;
            self.len - 1
        } else {
            TILE_HITS - 1
        };
        while i > 0 && self.hits[i - 1].t > hit.t {
            self.hits[i] = self.hits[i - 1];
            i -= 1;
        }
        self.hits[i] = hit;
    }
}

/// Hits walked per ray and layer looking for the next layer (enter, leave, enter: three
/// for most).
pub const LAYER_CROSSINGS: usize = 8;

pub use relief_core::MAX_LAYERS;

/// How a ray crosses the surface at a hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Crossing {
    /// Into the mesh: the triangle's winding faces the ray.
    Enter,
    /// Out of the mesh: the winding faces away.
    Leave,
    /// Through an open (two-sided) surface, a sheet with no inside: it both leaves whatever
    /// the ray was in and enters what is behind.
    Both,
}

/// The layer rule, fed a ray's hits in order: the next layer is the first hit that enters
/// the mesh after the ray has left the surface of the previous layer (the first hit, for
/// layer 1), and lies more than `gap` beyond it. Leaving is a hit on a triangle
/// facing away; a first hit that faces away, or a layer's hit on a two-sided surface, counts
/// as having left already. A hit on an open surface ([`Crossing::Both`]) enters and leaves at once, so
/// every sheet a ray passes is a layer of its own.
#[derive(Clone, Copy, Debug, Default)]
pub struct LayerWalk {
    last: Option<f64>,
    left: bool,
}

impl LayerWalk {
    /// A walk that has seen no hit yet.
    pub const NEW: LayerWalk = LayerWalk { last: None, left: false };

    /// Take the next hit along the ray, at distance `t`; whether it is the next layer.
    pub fn is_layer(&mut self, t: f64, crossing: Crossing, gap: f64) -> bool {
        let enters = crossing != Crossing::Leave;
        let leaves = crossing != Crossing::Enter;
        match self.last {
            None => {
                self.last = Some(t);
                self.left = leaves;
                false
            }
            Some(t0) => {
                if enters && self.left && t > t0 + gap {
                    self.last = Some(t);
                    self.left = crossing == Crossing::Both;
                    return true;
                }
                self.left |= leaves;
                false
            }
        }
    }
}

/// Whether each triangle lies on an open surface: its connected piece (triangles joined by
/// edges between vertices at the same position) has an edge that only one triangle uses.
/// Closed pieces have an inside; open ones (sheets, quads, leaves) are seen from both sides.
pub fn open_triangles(mesh: &Mesh) -> Vec<bool> {
    use rayon::prelude::*;
    let n = mesh.triangles.len();
    // Weld vertices by position, rounded to a millionth of the model's size, so that split
    // normals or UVs, and seams whose copies differ in the last bits (cos 2π against cos 0),
    // do not open a closed surface: vertices sorted by rounded position, one id per run.
    let (lo, hi) = mesh.bounds();
    let cell = ((hi - lo).max_element() as f64 * 1e-6).max(f64::MIN_POSITIVE);
    let mut keys: Vec<([i64; 3], u32)> = mesh
        .positions
        .par_iter()
        .enumerate()
        .map(|(i, p)| (((p - lo).as_dvec3() / cell).round().to_array().map(|c| c as i64), i as u32))
        .collect();
    keys.par_sort_unstable();
    let mut weld = vec![0u32; mesh.positions.len()];
    let mut welded = 0usize;
    for (k, &(key, vertex)) in keys.iter().enumerate() {
        if k > 0 && key != keys[k - 1].0 {
            welded += 1;
        }
        weld[vertex as usize] = welded as u32;
    }
    let welded = welded + usize::from(!keys.is_empty());
    // Edges bucketed by their lower welded vertex (a counting sort), as (upper vertex,
    // triangle); the copies of one edge then lie together in one small bucket.
    let edge = |t: &[u32; 3], e: usize| {
        let (a, b) = (weld[t[e] as usize], weld[t[(e + 1) % 3] as usize]);
        (a.min(b), a.max(b))
    };
    let mut start = vec![0u32; welded + 1];
    for t in &mesh.triangles {
        for e in 0..3 {
            start[edge(t, e).0 as usize + 1] += 1;
        }
    }
    for v in 0..welded {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut slots = vec![(0u32, 0u32); 3 * n];
    for (k, t) in mesh.triangles.iter().enumerate() {
        for e in 0..3 {
            let (lo, hi) = edge(t, e);
            slots[fill[lo as usize] as usize] = (hi, k as u32);
            fill[lo as usize] += 1;
        }
    }
    drop(fill);
    // Union-find over triangles sharing an edge; an edge only one triangle uses is a
    // boundary. A mesh without one is closed throughout.
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let mut boundary = Vec::new();
    for v in 0..welded {
        let bucket = &mut slots[start[v] as usize..start[v + 1] as usize];
        bucket.sort_unstable();
        let mut i = 0;
        while i < bucket.len() {
            let mut j = i + 1;
            while j < bucket.len() && bucket[j].0 == bucket[i].0 {
                let (a, b) = (find(&mut parent, bucket[i].1), find(&mut parent, bucket[j].1));
                parent[a as usize] = b;
                j += 1;
            }
            if j - i == 1 {
                boundary.push(bucket[i].1);
            }
            i = j;
        }
    }
    if boundary.is_empty() {
        return vec![false; n];
    }
    let mut open_root = vec![false; n];
    for t in boundary {
        let r = find(&mut parent, t);
        open_root[r as usize] = true;
    }
    (0..n as u32).map(|t| open_root[find(&mut parent, t) as usize]).collect()
}

/// The grid of rays of one face: axis `axis` with rays toward −n, sub-sample (i, j) at the
/// in-plane coordinates [`GridAxis::coord`] gives along the axes (`right`, `up`).
#[derive(Clone, Copy, Debug)]
pub struct RayGrid {
    axis: usize,
    right: usize,
    up: usize,
    positive: bool,
    plane: f64,
    r: GridAxis,
    q: GridAxis,
    tmax: f64,
}

/// One in-plane axis of a face's ray grid. Sub-sample coordinates are counted from the
/// box's larger coordinate along the axis, downward, whichever way the face's own index
/// runs (`flip`: the face's index runs upward, and is mirrored), so that a face and its
/// opposite, whose grids are mirror images, give the rays on one line the same coordinates
/// to the bit: the same triangles, even where the line runs exactly along an edge.
#[derive(Clone, Copy, Debug)]
struct GridAxis {
    /// The larger coordinate of the box along the axis.
    start: f64,
    /// From one sub-sample to the next, downward (negative), and its reciprocal.
    step: f64,
    per_unit: f64,
    /// Sub-samples along the axis.
    count: i64,
    flip: bool,
}

impl GridAxis {
    /// The axis of a face whose texel `x` starts at `origin + x·d` along it, `texels` of
    /// them, K = `k`.
    fn new(origin: f64, d: f64, texels: u32, k: usize) -> GridAxis {
        // The face whose index runs downward starts at the larger coordinate; the other
        // reaches it as the box's extent (`texels · texel`, as the box computes its size).
        let (start, flip) = if d < 0.0 {
            (origin, false)
        } else {
            (origin + texels as f64 * d, true)
        };
        GridAxis {
            start,
            step: -d.abs() / k as f64,
            per_unit: k as f64 / -d.abs(),
            count: texels as i64 * k as i64,
            flip,
        }
    }

    /// Counted from `start` (downward): the face's index `i`, or its mirror.
    #[inline(always)]
    fn counted(&self, i: i64) -> i64 {
        if self.flip {
            self.count - 1 - i
        } else {
            i
        }
    }

    /// The coordinate of the face's sub-sample index `i`.
    #[inline(always)]
    fn coord(&self, i: i64) -> f64 {
        self.start + self.step * (self.counted(i) as f64 + 0.5)
    }

    /// The face's sub-sample index range `[lo, hi]` (inclusive, possibly empty) whose
    /// coordinates fall in `[c_lo, c_hi]`.
    #[inline(always)]
    fn range(&self, c_lo: f64, c_hi: f64) -> (i64, i64) {
        // Counted index c sits at (c + ½) sub-samples from start.
        let (a, b) = ((c_lo - self.start) * self.per_unit - 0.5, (c_hi - self.start) * self.per_unit - 0.5);
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let (lo, hi) = (ceil_i64(lo), floor_i64(hi));
        if self.flip {
            (self.counted(hi), self.counted(lo))
        } else {
            (lo, hi)
        }
    }
}

impl RayGrid {
    pub fn new(frame: &FaceFrame, k: u32) -> RayGrid {
        let axis = frame.face.axis();
        let right = (0..3).find(|&i| frame.a[i] != 0.0).unwrap();
        let up = (0..3).find(|&i| frame.b[i] != 0.0).unwrap();
        let k = k as usize;
        RayGrid {
            axis,
            right,
            up,
            positive: frame.face.is_positive(),
            plane: frame.origin[axis],
            r: GridAxis::new(frame.origin[right], frame.a[right], frame.width, k),
            q: GridAxis::new(frame.origin[up], frame.b[up], frame.height, k),
            tmax: frame.depth_extent(),
        }
    }

    #[inline(always)]
    fn right_range(&self, lo: f64, hi: f64) -> (i64, i64) {
        self.r.range(lo, hi)
    }

    #[inline(always)]
    fn up_range(&self, lo: f64, hi: f64) -> (i64, i64) {
        self.q.range(lo, hi)
    }

    /// Distance along the ray from the face plane to a point's coordinate on the axis.
    #[inline]
    fn depth_of(&self, c: f64) -> f64 {
        if self.positive {
            self.plane - c
        } else {
            c - self.plane
        }
    }
}

/// floor and ceil to integers without a libm call (x86-64's baseline has no rounding
/// instruction, and these sit in the innermost loop). Saturates far out of range.
#[inline(always)]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    t - ((x < t as f64) as i64)
}

#[inline(always)]
fn ceil_i64(x: f64) -> i64 {
    let t = x as i64;
    t + ((x > t as f64) as i64)
}

/// Per-thread scratch for [`Scene::trace_tile`].
#[derive(Default)]
pub struct TileScratch {
    stack: Vec<u32>,
}

/// A mesh with its BVH, ready to trace.
pub struct Scene<'m> {
    mesh: &'m Mesh,
    bvh: Bvh2,
    /// Triangle vertices in BVH order (f64 so far-from-origin models keep precision).
    bvh_tris: Vec<[DVec3; 3]>,
    /// Whether the mesh's winding is outward (counter-clockwise seen from outside): its
    /// signed volume is not negative. A mesh wound the other way throughout (as some
    /// exporters write) has its facing flipped in [`Scene::faces_ray`].
    outward: bool,
    /// Per original triangle, how rays along the box axes cross it ([`crossing_table`]):
    /// whether it lies on an open surface ([`open_triangles`]) and which way its winding
    /// faces; empty until [`Scene::with_open_surfaces`] (only the layer walk needs it).
    crossings: Vec<u8>,
}

/// [`Scene::crossings`]: the triangle lies on an open surface.
const OPEN_SURFACE: u8 = 1 << 6;

/// Per triangle of `mesh`, [`OPEN_SURFACE`] where `open` says so, and bit [`axis_slot`] of
/// each of the six axis directions where the triangle's winding faces a ray along it (the
/// same test as [`Scene::crossing`]'s for any direction).
fn crossing_table(mesh: &Mesh, open: &[bool]) -> Vec<u8> {
    use rayon::prelude::*;
    mesh.triangles
        .par_iter()
        .zip(open)
        .map(|(t, &open)| {
            let normal = winding_normal(mesh, t);
            let mut bits = if open { OPEN_SURFACE } else { 0 };
            for axis in 0..3 {
                for sign in [1.0f32, -1.0] {
                    let mut dir = Vec3::ZERO;
                    dir[axis] = sign;
                    if normal.dot(dir) < 0.0 {
                        bits |= 1 << axis_slot(dir).expect("an axis direction");
                    }
                }
            }
            bits
        })
        .collect()
}

/// The (unnormalised) normal of a triangle's winding, counter-clockwise: what
/// [`Scene::crossing`] and [`crossing_table`] test a ray's direction against.
fn winding_normal(mesh: &Mesh, triangle: &[u32; 3]) -> Vec3 {
    let [p0, p1, p2] = triangle.map(|i| mesh.positions[i as usize]);
    (p1 - p0).cross(p2 - p0)
}

/// The bit of an axis direction (`±1` along one axis, zero along the others) in
/// [`crossing_table`]: `2·axis`, plus one for the negative direction.
#[inline]
fn axis_slot(dir: Vec3) -> Option<u32> {
    let axis = (0..3).find(|&a| dir[a].abs() == 1.0)?;
    ((0..3).all(|a| a == axis || dir[a] == 0.0)).then_some(2 * axis as u32 + u32::from(dir[axis] < 0.0))
}

/// Slack on node boxes (f32) and on barycentrics, so rays exactly on a shared edge or a
/// box boundary never fall through a crack between triangles.
const NODE_SLACK: f64 = 1e-6;
const EDGE_SLACK: f64 = 1e-9;

impl<'m> Scene<'m> {
    /// Build the BVH. `very_fast_build` keeps the build short for bakes of a few million
    /// rays; the tile traversal amortises the looser tree (measured in `docs/bake.md`).
    pub fn build(mesh: &'m Mesh) -> Scene<'m> {
        use rayon::prelude::*;
        let tris: Vec<Triangle> = mesh
            .triangles
            .par_iter()
            .map(|t| Triangle {
                v0: Vec3A::from(mesh.positions[t[0] as usize]),
                v1: Vec3A::from(mesh.positions[t[1] as usize]),
                v2: Vec3A::from(mesh.positions[t[2] as usize]),
            })
            .collect();
        let bvh = build_bvh2_from_tris(&tris, BvhBuildParams::very_fast_build(), &mut Default::default());
        let bvh_tris = bvh
            .primitive_indices
            .par_iter()
            .map(|&i| mesh.triangles[i as usize].map(|v| mesh.positions[v as usize].as_dvec3()))
            .collect();
        // Signed volume (×6) about the bounds' centre, for the winding's orientation.
        let (lo, hi) = mesh.bounds();
        let c = ((lo + hi) * 0.5).as_dvec3();
        let volume: f64 = mesh
            .triangles
            .par_iter()
            .map(|t| {
                let [a, b, d] = t.map(|i| mesh.positions[i as usize].as_dvec3() - c);
                a.dot(b.cross(d))
            })
            .sum();
        Scene {
            mesh,
            bvh,
            bvh_tris,
            outward: !(volume < 0.0),
            crossings: Vec::new(),
        }
    }

    /// Find the open surfaces, so that [`crossing`](Self::crossing) can tell them apart
    /// (the layer walk's rule for sheets).
    pub fn with_open_surfaces(mut self) -> Self {
        self.crossings = crossing_table(self.mesh, &open_triangles(self.mesh));
        self
    }

    /// [`build`](Self::build) and [`with_open_surfaces`](Self::with_open_surfaces) side by
    /// side: the BVH build is mostly serial, and finding the open surfaces (a weld and a sort
    /// of every edge) takes about as long on a large mesh.
    pub fn build_with_open_surfaces(mesh: &'m Mesh) -> Scene<'m> {
        let (scene, crossings) = rayon::join(|| Scene::build(mesh), || crossing_table(mesh, &open_triangles(mesh)));
        Scene { crossings, ..scene }
    }

    /// The mesh's local origin (file coordinates, f64): the bake works relative to it.
    pub fn origin(&self) -> glam::DVec3 {
        self.mesh.origin
    }

    pub fn triangle_count(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// Nearest hits of every sub-sample ray of the tile with sub-sample indices
    /// `i ∈ [i0, i0 + ni)`, `j ∈ [j0, j0 + nj)`, written to `hits[(j − j0)·ni + (i − i0)]`.
    pub fn trace_tile(&self, grid: &RayGrid, tile: (usize, usize, usize, usize), hits: &mut [TileHit], scratch: &mut TileScratch) {
        self.traverse_tile(grid, tile, None, hits, scratch);
    }

    /// [`trace_tile`](Self::trace_tile) keeping each ray's nearest `TILE_HITS` (8) hits,
    /// nearest first: one traversal for a ray's next few crossings. With `tmin`, only hits
    /// beyond `tmin[k]` (strictly) count for the ray of `hits[k]`; `f64::INFINITY` leaves a
    /// ray out, `f64::NEG_INFINITY` starts it at the face plane.
    pub fn trace_tile_hits(
        &self,
        grid: &RayGrid,
        tile: (usize, usize, usize, usize),
        tmin: Option<&[f64]>,
        hits: &mut [TileHits],
        scratch: &mut TileScratch,
    ) {
        self.traverse_tile(grid, tile, tmin, hits, scratch);
    }

    /// The tile traversal of [`trace_tile`](Self::trace_tile) and
    /// [`trace_tile_hits`](Self::trace_tile_hits): every hit nearer than its ray's
    /// [`HitSet::far`] (and beyond its `tmin`) is offered to the ray's set.
    fn traverse_tile<S: HitSet>(
        &self,
        grid: &RayGrid,
        (i0, j0, ni, nj): (usize, usize, usize, usize),
        tmin: Option<&[f64]>,
        hits: &mut [S],
        scratch: &mut TileScratch,
    ) {
        let hits = &mut hits[..ni * nj];
        hits.fill(S::EMPTY);
        if self.bvh.nodes.is_empty() {
            return;
        }
        let tmin = tmin.map(|t| &t[..ni * nj]);
        // Nodes wholly nearer than every ray's tmin cannot hold a hit.
        let tile_near = tmin.map_or(f64::NEG_INFINITY, |t| t.iter().fold(f64::INFINITY, |m, &x| m.min(x)));
        if tile_near == f64::INFINITY {
            return;
        }
        let (ti0, ti1) = (i0 as i64, (i0 + ni) as i64 - 1);
        let (tj0, tj1) = (j0 as i64, (j0 + nj) as i64 - 1);
        // The farthest current hit of the tile; nodes beyond it cannot change anything.
        let mut tile_far = grid.tmax;
        let stack = &mut scratch.stack;
        stack.clear();
        stack.push(0);
        while let Some(index) = stack.pop() {
            let node = &self.bvh.nodes[index as usize];
            let (lo, hi) = (node.aabb().min, node.aabb().max);
            let near = grid.depth_of(if grid.positive {
                hi[grid.axis] as f64
            } else {
                lo[grid.axis] as f64
            }) - NODE_SLACK;
            if near > tile_far {
                continue;
            }
            if tmin.is_some() {
                let far = grid.depth_of(if grid.positive {
                    lo[grid.axis] as f64
                } else {
                    hi[grid.axis] as f64
                }) + NODE_SLACK;
                if far <= tile_near {
                    continue;
                }
            }
            let (a0, a1) = grid.right_range(lo[grid.right] as f64 - NODE_SLACK, hi[grid.right] as f64 + NODE_SLACK);
            let (b0, b1) = grid.up_range(lo[grid.up] as f64 - NODE_SLACK, hi[grid.up] as f64 + NODE_SLACK);
            if a1 < ti0 || a0 > ti1 || b1 < tj0 || b0 > tj1 {
                continue;
            }
            if !node.is_leaf() {
                // Visit the nearer child first (pushed last).
                let (l, r) = (node.first_index, node.first_index + 1);
                let near_of = |n: u32| {
                    let b = self.bvh.nodes[n as usize].aabb();
                    grid.depth_of(if grid.positive {
                        b.max[grid.axis] as f64
                    } else {
                        b.min[grid.axis] as f64
                    })
                };
                if near_of(l) <= near_of(r) {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
                continue;
            }
            let mut updated = false;
            for p in node.first_index..node.first_index + node.prim_count {
                updated |= self.intersect_tile(grid, p as usize, (ti0, ti1, tj0, tj1), ni, tmin, hits);
            }
            if updated {
                // Rays left out (tmin +∞) never get a hit: they bound nothing. One ray with
                // no bound yet (no hit, or a set not full) keeps the tile's at `tmax`.
                tile_far = 0.0;
                for (k, h) in hits.iter().enumerate() {
                    if tmin.is_some_and(|m| m[k] == f64::INFINITY) {
                        continue;
                    }
                    tile_far = tile_far.max(h.far().min(grid.tmax));
                    if tile_far >= grid.tmax {
                        break;
                    }
                }
            }
        }
    }

    /// Test BVH-ordered triangle `p` against the tile's rays inside its projected bounds.
    #[inline]
    fn intersect_tile<S: HitSet>(
        &self,
        g: &RayGrid,
        p: usize,
        (ti0, ti1, tj0, tj1): (i64, i64, i64, i64),
        ni: usize,
        tmin: Option<&[f64]>,
        hits: &mut [S],
    ) -> bool {
        let [v0, v1, v2] = self.bvh_tris[p];
        let (p0, p1, p2) = (
            DVec2::new(v0[g.right], v0[g.up]),
            DVec2::new(v1[g.right], v1[g.up]),
            DVec2::new(v2[g.right], v2[g.up]),
        );
        let (e1, e2) = (p1 - p0, p2 - p0);
        let area = e1.perp_dot(e2);
        // Edge-on to the rays (or degenerate): parallel rays cannot hit it.
        if area == 0.0 || !area.is_finite() {
            return false;
        }
        let inv_area = 1.0 / area;
        let lo = p0.min(p1).min(p2);
        let hi = p0.max(p1).max(p2);
        let (a0, a1) = g.right_range(lo.x, hi.x);
        let (b0, b1) = g.up_range(lo.y, hi.y);
        let (a0, a1, b0, b1) = (a0.max(ti0), a1.min(ti1), b0.max(tj0), b1.min(tj1));
        let mut updated = false;
        for j in b0..=b1 {
            let q = g.q.coord(j);
            for i in a0..=a1 {
                let r = g.r.coord(i);
                let s = DVec2::new(r, q) - p0;
                let l1 = s.perp_dot(e2) * inv_area;
                let l2 = e1.perp_dot(s) * inv_area;
                let l0 = 1.0 - l1 - l2;
                if l0 < -EDGE_SLACK || l1 < -EDGE_SLACK || l2 < -EDGE_SLACK {
                    continue;
                }
                let t = g.depth_of(l0 * v0[g.axis] + l1 * v1[g.axis] + l2 * v2[g.axis]);
                let k = (j - tj0) as usize * ni + (i - ti0) as usize;
                if tmin.is_some_and(|m| !(t > m[k])) {
                    continue;
                }
                let slot = &mut hits[k];
                if t >= -NODE_SLACK
                    && t <= g.tmax + NODE_SLACK
                    && t < slot.far()
                    && self.is_solid(self.bvh.primitive_indices[p] as usize, l1, l2)
                {
                    slot.offer(TileHit {
                        t: t.clamp(0.0, g.tmax),
                        triangle: self.bvh.primitive_indices[p],
                        bary: DVec2::new(l1.clamp(0.0, 1.0), l2.clamp(0.0, 1.0)),
                    });
                    updated = true;
                }
            }
        }
        updated
    }

    /// First hit along `dir` (unit) from `origin` within [0, tmax], with obvhs' single-ray
    /// traversal and Möller–Trumbore test: the independent reference for [`Self::trace_tile`].
    pub fn trace(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        let (t, index, bary) = self.first_hit(origin, dir, 0.0, tmax)?;
        Some(self.shade(index, bary.as_dvec2(), dir, t))
    }

    /// Whether the ray along `dir` (unit) from `origin` meets nothing beyond `tmin`: it
    /// leaves the mesh (cut-outs of alpha-tested materials let it through).
    pub fn escapes(&self, origin: Vec3, dir: Vec3, tmin: f32) -> bool {
        // Any solid hit will do: the traversal stops at the first one.
        let dir = dir + Vec3::ZERO;
        let ray = Ray::new(origin.into(), dir.into(), tmin, f32::MAX);
        self.bvh.ray_traverse_miss(ray, |r, id| self.solid_distance(r, id, origin, dir))
    }

    /// How a ray along `dir` crosses original triangle `tri`: it enters where the
    /// triangle's winding faces the ray (the other way for a mesh wound inward throughout),
    /// and passes through an open surface ([`Scene::with_open_surfaces`]).
    pub fn crossing(&self, tri: usize, dir: Vec3) -> Crossing {
        if let Some(&bits) = self.crossings.get(tri) {
            if bits & OPEN_SURFACE != 0 {
                return Crossing::Both;
            }
            // Along a box axis (every ray of the bake) the table has the answer.
            if let Some(slot) = axis_slot(dir) {
                return if (bits >> slot & 1 == 1) == self.outward {
                    Crossing::Enter
                } else {
                    Crossing::Leave
                };
            }
        }
        if (winding_normal(self.mesh, &self.mesh.triangles[tri]).dot(dir) < 0.0) == self.outward {
            Crossing::Enter
        } else {
            Crossing::Leave
        }
    }

    /// The layers behind the first along a ray (`LayerWalk`), at most `max` of them,
    /// walking obvhs single rays: the reference of the tiled walk in
    /// `face_bake::bake_layers`.
    pub fn trace_layers(&self, origin: Vec3, dir: Vec3, tmax: f32, gap: f32, max: usize) -> Vec<Hit> {
        let mut tmin = 0.0f32;
        let mut walk = LayerWalk::default();
        let mut found = Vec::new();
        for _ in 0..LAYER_CROSSINGS * max {
            let Some((t, index, bary)) = self.first_hit(origin, dir, tmin, tmax) else {
                break;
            };
            if walk.is_layer(t as f64, self.crossing(index, dir), gap as f64) {
                found.push(self.shade(index, bary.as_dvec2(), dir, t));
                if found.len() == max {
                    break;
                }
            }
            // Past this hit (and a neighbour sharing its edge at the same distance).
            tmin = t + (t.abs() * 4.0 * f32::EPSILON).max(gap * 1e-3);
        }
        found
    }

    /// Nearest hit within [tmin, tmax]: distance, original triangle, barycentrics of v1, v2.
    fn first_hit(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Option<(f32, usize, Vec2)> {
        // `+ 0.0` turns −0.0 components into +0.0: obvhs orders children by the sign bits of
        // the direction but tests slabs with its reciprocal, and the two disagree for −0.0.
        let dir = dir + Vec3::ZERO;
        let ray = Ray::new(origin.into(), dir.into(), tmin, tmax);
        let mut hit = RayHit::none();
        let test = |r: &Ray, id: usize| self.solid_distance(r, id, origin, dir);
        if !self.bvh.ray_traverse(ray, &mut hit, test) || !hit.t.is_finite() {
            return None;
        }
        let index = self.bvh.primitive_indices[hit.primitive_id as usize] as usize;
        Some((hit.t, index, self.barycentrics(index, origin + dir * hit.t)))
    }

    /// The distance along `ray` (from `origin` along `dir`) to BVH-ordered triangle `id`, or
    /// infinity: a miss, or a cut-out point of an alpha-tested material (no hit: the ray goes
    /// on).
    fn solid_distance(&self, ray: &Ray, id: usize, origin: Vec3, dir: Vec3) -> f32 {
        let [a, b, c] = self.bvh_tris[id].map(|v| Vec3A::from(v.as_vec3()));
        let t = RtTriangle::new(a, b, c).intersect(ray);
        let index = self.bvh.primitive_indices[id] as usize;
        if t.is_finite() && self.has_alpha(index) {
            let b = self.barycentrics(index, origin + dir * t);
            if !self.is_solid(index, b.x as f64, b.y as f64) {
                return f32::INFINITY;
            }
        }
        t
    }

    /// Barycentrics (of v1, v2) of point `p` on original triangle `index`, computed directly
    /// (obvhs' triangle barycentrics are scaled by the triangle's area).
    fn barycentrics(&self, index: usize, p: Vec3) -> Vec2 {
        let [p0, p1, p2] = self.mesh.triangles[index].map(|i| self.mesh.positions[i as usize]);
        let (e1, e2, ep) = (p1 - p0, p2 - p0, p - p0);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (dp1, dp2) = (ep.dot(e1), ep.dot(e2));
        let den = d11 * d22 - d12 * d12;
        if den > 0.0 {
            Vec2::new((d22 * dp1 - d12 * dp2) / den, (d11 * dp2 - d12 * dp1) / den)
        } else {
            Vec2::ZERO
        }
    }

    /// Whether original triangle `tri`'s material tests alpha (mask or blend).
    fn has_alpha(&self, tri: usize) -> bool {
        let m = self.mesh;
        m.materials[m.triangle_materials[tri] as usize].alpha_mode.cutoff().is_some()
    }

    /// Whether the surface of original triangle `tri` exists at barycentrics (of v1, v2)
    /// `(l1, l2)`: always for an opaque material, else where its alpha reaches the cutoff
    /// ([`relief_mesh::AlphaMode`], the rule the mesh renderer applies too).
    fn is_solid(&self, tri: usize, l1: f64, l2: f64) -> bool {
        if !self.has_alpha(tri) {
            return true;
        }
        let (uv, vc) = self.uv_and_color(tri, self.corner_weights(DVec2::new(l1, l2)));
        let mat = &self.mesh.materials[self.mesh.triangle_materials[tri] as usize];
        mat.is_solid(mat.base_color(uv), vc.w)
    }

    /// The weights of a triangle's corners v0, v1, v2 at barycentrics (of v1, v2) `bary`,
    /// clamped into the triangle: where a hit is shaded and its alpha tested.
    fn corner_weights(&self, bary: DVec2) -> [f32; 3] {
        let b1 = bary.x.clamp(0.0, 1.0) as f32;
        let b2 = (bary.y as f32).clamp(0.0, 1.0 - b1);
        [1.0 - b1 - b2, b1, b2]
    }

    /// UV and linear vertex colour of original triangle `tri` at corner weights `w`.
    fn uv_and_color(&self, tri: usize, [b0, b1, b2]: [f32; 3]) -> (Vec2, Vec4) {
        let m = self.mesh;
        let [i0, i1, i2] = m.triangles[tri].map(|i| i as usize);
        (
            m.uvs[i0] * b0 + m.uvs[i1] * b1 + m.uvs[i2] * b2,
            m.colors[i0] * b0 + m.colors[i1] * b1 + m.colors[i2] * b2,
        )
    }

    /// Shade a hit on original triangle `tri` at barycentrics (of v1, v2) `bary`.
    pub fn shade(&self, tri: usize, bary: DVec2, dir: Vec3, t: f32) -> Hit {
        let m = self.mesh;
        let [i0, i1, i2] = m.triangles[tri].map(|i| i as usize);
        let w = self.corner_weights(bary);
        let [b0, b1, b2] = w;
        let mut normal = (m.normals[i0] * b0 + m.normals[i1] * b1 + m.normals[i2] * b2).normalize_or_zero();
        if normal == Vec3::ZERO {
            let [p0, p1, p2] = [i0, i1, i2].map(|i| m.positions[i]);
            normal = (p1 - p0).cross(p2 - p0).normalize_or(-dir);
        }
        // Open meshes and back faces: the normal always faces the ray that saw it.
        if normal.dot(dir) > 0.0 {
            normal = -normal;
        }
        let (uv, vc) = self.uv_and_color(tri, w);
        let mat = &m.materials[m.triangle_materials[tri] as usize];
        Hit {
            t,
            color: mat.base_color(uv) * vc,
            normal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use relief_core::{Face, ReliefBox};
    use relief_mesh::Material;

    fn one_triangle() -> Mesh {
        Mesh {
            origin: glam::DVec3::ZERO,
            positions: vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)],
            normals: vec![Vec3::Z; 3],
            uvs: vec![Vec2::ZERO; 3],
            colors: vec![Vec4::ONE; 3],
            triangles: vec![[0, 1, 2]],
            triangle_materials: vec![0],
            materials: vec![Material::default()],
        }
    }

    #[test]
    fn open_surfaces_are_told_from_closed_ones() {
        use relief_mesh::shapes;
        // A UV sphere (a seam whose copies differ in the last bits, poles of many vertices),
        // a box of split flat-shaded vertices, an open sheet, and a sphere with one triangle
        // taken out.
        let mut mesh = shapes::sphere(DVec3::ZERO, 1.0, 32, 16, Material::default());
        let sphere_tris = mesh.triangles.len();
        mesh.append(shapes::cuboid(DVec3::splat(2.0), DVec3::splat(3.0), Material::default()));
        mesh.append(shapes::sheet(4, 4, Material::default(), |s, t| DVec3::new(s, t, -3.0)));
        let mut holed = shapes::sphere(DVec3::new(5.0, 0.0, 0.0), 1.0, 32, 16, Material::default());
        holed.triangles.remove(100);
        holed.triangle_materials.remove(100);
        mesh.append(holed);
        // Tubes and cylinders are watertight: their caps meet the end rings.
        let tube_start = mesh.triangles.len();
        mesh.append(shapes::tube(
            |t| DVec3::new(t.cos(), t, t.sin()) * 3.0,
            0.1,
            12,
            30,
            Material::default(),
        ));
        mesh.append(shapes::cylinder(
            DVec3::ZERO,
            DVec3::new(1.0, 2.0, 3.0),
            0.1,
            7,
            Material::default(),
        ));
        let open = open_triangles(&mesh);
        assert!(open[tube_start..].iter().all(|&o| !o), "a tube is closed");
        let open = &open[..tube_start];
        let (sphere, rest) = open.split_at(sphere_tris);
        assert!(sphere.iter().all(|&o| !o), "the sphere is closed");
        assert!(rest[..12].iter().all(|&o| !o), "the box is closed");
        assert!(rest[12..12 + 32].iter().all(|&o| o), "the sheet is open");
        assert!(rest[12 + 32..].iter().all(|&o| o), "the holed sphere is open");
        // Closed pieces only: no boundary edge anywhere.
        let closed = shapes::sphere(DVec3::ZERO, 1.0, 32, 16, Material::default());
        assert!(open_triangles(&closed).iter().all(|&o| !o), "a closed mesh");
        assert!(open_triangles(&Mesh {
            triangles: vec![],
            triangle_materials: vec![],
            ..one_triangle()
        })
        .is_empty());
    }

    #[test]
    fn traces_a_single_triangle_on_every_axis_sign() {
        let mesh = one_triangle();
        let scene = Scene::build(&mesh);
        for dir in [-Vec3::Z, Vec3::Z] {
            let hit = scene.trace(-dir * 2.0, dir, 5.0).expect("hit");
            assert!((hit.t - 2.0).abs() < 1e-6);
            assert_eq!(hit.normal, -dir);
        }
        assert!(scene.trace(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z, 1.5).is_none());
        assert!(scene.trace(Vec3::new(3.0, 0.0, 2.0), -Vec3::Z, 5.0).is_none());
    }

    /// A cloud of 300 random triangles about the origin (the same for every call).
    fn random_cloud() -> Mesh {
        let mut mesh = Mesh {
            materials: vec![Material::default()],
            ..Default::default()
        };
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        for t in 0..300u32 {
            let c = Vec3::new(rnd(), rnd(), rnd());
            for _ in 0..3 {
                mesh.positions.push(c + 0.3 * Vec3::new(rnd(), rnd(), rnd()));
                mesh.normals.push(Vec3::Y);
                mesh.uvs.push(Vec2::ZERO);
                mesh.colors.push(Vec4::ONE);
            }
            mesh.triangles.push([3 * t, 3 * t + 1, 3 * t + 2]);
            mesh.triangle_materials.push(0);
        }
        mesh
    }

    /// The tile traversal agrees with obvhs' single rays on a cloud of random triangles.
    #[test]
    fn tile_traversal_matches_single_rays() {
        let mesh = random_cloud();
        let scene = Scene::build(&mesh);
        let (lo, hi) = mesh.bounds();
        let rbox = ReliefBox::fit(lo.as_dvec3(), hi.as_dvec3(), 24);
        let mut scratch = TileScratch::default();
        let (mut agree, mut total) = (0, 0);
        for face in Face::ALL {
            let frame = rbox.frame(face);
            let k = 2;
            let grid = RayGrid::new(&frame, k);
            let (ni, nj) = (frame.width as usize * 2, frame.height as usize * 2);
            let mut hits = vec![TileHit::NONE; ni * nj];
            scene.trace_tile(&grid, (0, 0, ni, nj), &mut hits, &mut scratch);
            for j in 0..nj {
                for i in 0..ni {
                    let o = frame.point((i as f64 + 0.5) / 2.0, (j as f64 + 0.5) / 2.0, 0.0).as_vec3();
                    let single = scene.trace(o, (-frame.normal).as_vec3(), frame.depth_extent() as f32);
                    let tile = hits[j * ni + i];
                    total += 1;
                    match single {
                        Some(h) if tile.is_hit() && (h.t as f64 - tile.t).abs() < 1e-4 => agree += 1,
                        None if !tile.is_hit() => agree += 1,
                        _ => {}
                    }
                }
            }
        }
        // Rays grazing an edge may differ between the two tests; nothing else may.
        assert!(agree as f64 >= 0.999 * total as f64, "{agree} of {total} agree");
    }

    /// The crossing table of the layer walk gives, along every axis direction, what the
    /// winding test computed from the triangle gives (a torus, wound outward and inward),
    /// and `Both` on an open sheet; other directions fall back to the test itself.
    #[test]
    fn axis_crossings_from_the_table_match_the_winding_test() {
        let torus = relief_mesh::shapes::torus(1.0, 0.35, 12, 8, Material::default());
        let mut inward = torus.clone();
        for t in &mut inward.triangles {
            t.swap(1, 2);
        }
        // The six axis directions, one with negative zeros (as a face's −normal has), and
        // one off the axes.
        let mut dirs = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        dirs.extend([Vec3::new(-0.0, -1.0, -0.0), Vec3::new(0.6, 0.0, 0.8)]);
        for mesh in [&torus, &inward] {
            let (plain, table) = (Scene::build(mesh), Scene::build(mesh).with_open_surfaces());
            assert_eq!(table.crossings.len(), mesh.triangles.len());
            let mut seen = [0; 2];
            for tri in 0..mesh.triangles.len() {
                for &d in &dirs {
                    let c = table.crossing(tri, d);
                    assert_eq!(c, plain.crossing(tri, d), "triangle {tri} along {d}");
                    seen[usize::from(c == Crossing::Enter)] += 1;
                }
            }
            assert!(seen[0] > 100 && seen[1] > 100, "{seen:?}");
        }
        let sheet = relief_mesh::shapes::sheet(2, 2, Material::default(), |s, t| glam::DVec3::new(s, t, 0.0));
        let scene = Scene::build(&sheet).with_open_surfaces();
        assert!((0..sheet.triangles.len()).all(|t| scene.crossing(t, Vec3::Z) == Crossing::Both));
    }

    /// Each ray's set from `trace_tile_hits` is its nearest `TILE_HITS` hits beyond its
    /// `tmin`, nearest first, as obvhs' single rays find them one after the other.
    #[test]
    fn tile_hits_are_each_rays_nearest_hits_in_order() {
        let mesh = random_cloud();
        let scene = Scene::build(&mesh);
        let (lo, hi) = mesh.bounds();
        let rbox = ReliefBox::fit(lo.as_dvec3(), hi.as_dvec3(), 24);
        let mut scratch = TileScratch::default();
        let (mut agree, mut total, mut deep) = (0, 0, 0);
        for face in Face::ALL {
            let frame = rbox.frame(face);
            let grid = RayGrid::new(&frame, 2);
            let (ni, nj) = (frame.width as usize * 2, frame.height as usize * 2);
            let dir = (-frame.normal).as_vec3();
            let tmax = frame.depth_extent() as f32;
            // Every hit of each ray, walked with single rays from just past the last.
            let walked: Vec<Vec<f64>> = (0..ni * nj)
                .map(|r| {
                    let o = frame
                        .point(((r % ni) as f64 + 0.5) / 2.0, ((r / ni) as f64 + 0.5) / 2.0, 0.0)
                        .as_vec3();
                    let (mut ts, mut tmin) = (Vec::new(), 0.0f32);
                    while let Some((t, _, _)) = scene.first_hit(o, dir, tmin, tmax) {
                        ts.push(t as f64);
                        tmin = t + 1e-5;
                    }
                    ts
                })
                .collect();
            // From the face plane, then from past each ray's second hit.
            let beyond: Vec<f64> = walked.iter().map(|ts| ts.get(1).map_or(f64::INFINITY, |t| t + 1e-5)).collect();
            for tmin in [None, Some(&beyond[..])] {
                let mut sets = vec![TileHits::EMPTY; ni * nj];
                scene.trace_tile_hits(&grid, (0, 0, ni, nj), tmin, &mut sets, &mut scratch);
                for (r, ts) in walked.iter().enumerate() {
                    let from = tmin.map_or(0, |_| 2);
                    let want: Vec<f64> = ts.iter().skip(from).take(TILE_HITS).copied().collect();
                    let got: Vec<f64> = sets[r].as_slice().iter().map(|h| h.t).collect();
                    total += 1;
                    deep += (want.len() > 2) as usize;
                    if want.len() == got.len() && want.iter().zip(&got).all(|(a, b)| (a - b).abs() < 1e-4) {
                        agree += 1;
                    }
                }
            }
        }
        // The cloud is deep enough that many rays have several hits to keep in order.
        assert!(deep > total / 20, "{deep} of {total} rays with three or more hits");
        // Rays grazing an edge may differ between the two tests; nothing else may.
        assert!(agree as f64 >= 0.999 * total as f64, "{agree} of {total} agree");
    }
}
