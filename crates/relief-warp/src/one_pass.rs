//! The one-pass variant: a single 2-D pass over source cells in occlusion-compatible order.
//!
//! Every texel is mapped with both equations, `(x, y) = (pos_u(u, s), pos_v(v, s))`. A cell
//! is the square between four neighbouring texel centres, drawn as the triangles
//! `(00, 10, 11)` and `(00, 11, 01)` with barycentric interpolation of every channel. A cell
//! with an empty corner or an edge spanning a tear (`|Δs|` above the tear threshold) is not
//! drawn; its covered corners are splatted to the target texel containing them instead
//! (border cells, with corners outside the texture, count as such cells, so lone texels and
//! edges survive). A triangle whose orientation flips is a fold (a back face) and is culled.
//! Steep steps whose normals agree with them are joined ([`crate::joins`]); with feathering,
//! empty texels beside covered ones are zero-coverage *ghost* corners ([`ghost_depth`]), so
//! silhouette cells are drawn with coverage falling to 0 instead of splatted.
//!
//! Order: the epipole's row and column split the cells into four quadrants; within each,
//! rows are stepped toward the epipole and, within a row, cells toward it. Samples never
//! cross the epipole's row or column, so the quadrants' outputs are disjoint: they run in
//! parallel, each clipped to its own rectangle of the target. The cells straddling the
//! epipole's column, then its row, then the centre cell are drawn last, serially.

use rayon::prelude::*;

use crate::buffers::{Plane, SharedPlane, EMPTY_COLOR, EMPTY_ND};
use crate::joins::Joins;
use crate::kernel::{blend3, clean_depth, covered, load_attrs, Attrs};
#[cfg(not(target_arch = "x86_64"))]
use crate::kernel::{ceil_small, floor_small};
use crate::map::{AxisMap, PosFn};
use crate::skins::{Skins, SKIN_NORMAL_LENGTH};
use relief_core::ReliefTexture;

/// `min`/`max` as one `minss`/`maxss`: equal to `f32::min`/`max` unless the receiver is NaN,
/// which the rasteriser's positions and weights never are (finite coefficients, clean depths;
/// the property tests check that no coefficient or output is NaN).
trait FastMinMax {
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    fn fmin(self, o: f32) -> f32;
    fn fmax(self, o: f32) -> f32;
}

impl FastMinMax for f32 {
    #[inline(always)]
    fn fmin(self, o: f32) -> f32 {
        if o < self {
            o
        } else {
            self
        }
    }
    #[inline(always)]
    fn fmax(self, o: f32) -> f32 {
        if o > self {
            o
        } else {
            self
        }
    }
}

/// Barycentric tolerance: a texel centre on a shared edge belongs to both triangles, so no
/// crack opens between cells whatever the rounding of the edge functions.
const BARY_EPS: f32 = 1e-5;

#[derive(Clone, Copy, Debug)]
pub(crate) struct Clip {
    x0: i64,
    x1: i64,
    y0: i64,
    y1: i64,
}

pub(crate) struct OnePass<'a, const TRACK: bool> {
    pub tex: &'a ReliefTexture,
    pub pos: &'a [[f32; 2]],
    pub prep: &'a [Prep],
    /// Per source column, a conservative range of the target x its covered texels land on
    /// (see [`column_reach`]).
    pub reach: &'a [[f32; 2]],
    pub dst: SharedPlane<'a>,
    pub tw: usize,
    pub th: usize,
    pub joins: Joins,
    /// Draw torn cells as carved skins ([`crate::skins`]).
    pub skins: Option<&'a Skins<'a>>,
}

/// A texel prepared once per frame for the four cells that share it: coverage, and the
/// cleaned attributes (`load_attrs`: non-finite normal → flat; depth cleaned, in `nd[3]`).
/// `ok`: a corner cells may use, covered or a *ghost* (see [`ghost_depth`]).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Prep {
    pub nd: [f32; 4],
    pub col: u32,
    pub ok: bool,
    pub ghost: bool,
}

/// Feathered silhouettes: an empty texel next to covered ones (its 8 neighbours, the texels
/// just outside the texture included) is a *ghost* corner at the nearest of those
/// neighbours' depths, with its dilated colour at coverage 0 and its normal. Cells between
/// covered texels and ghosts are drawn, so coverage falls linearly from the edge texel's to 0
/// across them, and the renderer's half-coverage threshold cuts the silhouette within the
/// cell, near where the edge texel's coverage puts it, instead of at whichever target
/// texel centre an edge sample happened to land in (up to half a texel either way). Where a
/// ghost cell's coverage is below half it only writes over emptier texels, so it never eats
/// into a surface painted before it. Returns the ghost's depth, or `None` (covered, or no
/// covered neighbour).
pub(crate) fn ghost_depth(tex: &ReliefTexture, i: i64, j: i64) -> Option<f32> {
    let (w, h) = (tex.width as i64, tex.height as i64);
    if (0..w).contains(&i) && (0..h).contains(&j) {
        let k = (j * w + i) as usize;
        if covered(tex.color[k], tex.normal_depth[k]) {
            return None;
        }
    }
    let mut best: Option<f32> = None;
    for dj in -1..=1 {
        for di in -1..=1 {
            let (x, y) = (i + di, j + dj);
            if (di, dj) == (0, 0) || !(0..w).contains(&x) || !(0..h).contains(&y) {
                continue;
            }
            let k = (y * w + x) as usize;
            if covered(tex.color[k], tex.normal_depth[k]) {
                let s = clean_depth(tex.normal_depth[k][3]);
                best = Some(best.map_or(s, |b| b.min(s)));
            }
        }
    }
    best
}

/// Whether the texel `(i, j)` has no covered 4-neighbour: a covered one is then splatted as
/// well as drawn in its ghost cells, or it would stay under half coverage everywhere.
#[cold]
pub(crate) fn isolated(tex: &ReliefTexture, i: i64, j: i64) -> bool {
    let (w, h) = (tex.width as i64, tex.height as i64);
    let real = |i: i64, j: i64| {
        (0..w).contains(&i) && (0..h).contains(&j) && {
            let k = (j * w + i) as usize;
            covered(tex.color[k], tex.normal_depth[k])
        }
    };
    !(real(i - 1, j) || real(i + 1, j) || real(i, j - 1) || real(i, j + 1))
}

/// The texels one step outside a `w × h` texture, stored after its `w·h` texels: the row
/// above (`i` from −1 to `w`), the row below, then the columns left and right.
fn frame_len(w: usize, h: usize) -> usize {
    2 * (w + 2) + 2 * h
}

fn frame_index(i: i64, j: i64, w: i64, h: i64) -> Option<usize> {
    let n = (w * h) as usize;
    let k = if j == -1 && (-1..=w).contains(&i) {
        i + 1
    } else if j == h && (-1..=w).contains(&i) {
        (w + 2) + i + 1
    } else if i == -1 && (0..h).contains(&j) {
        2 * (w + 2) + j
    } else if i == w && (0..h).contains(&j) {
        2 * (w + 2) + h + j
    } else {
        return None;
    };
    Some(n + k as usize)
}

fn frame_coords(k: usize, w: i64, h: i64) -> (i64, i64) {
    let k = k as i64;
    if k < w + 2 {
        (k - 1, -1)
    } else if k < 2 * (w + 2) {
        (k - (w + 2) - 1, h)
    } else if k < 2 * (w + 2) + h {
        (-1, k - 2 * (w + 2))
    } else {
        (w, k - 2 * (w + 2) - h)
    }
}

/// The ghost (if any) at texel coordinates `(i, j)`, which may be just outside the texture:
/// its depth, and the attributes of the nearest texel inside with coverage 0.
pub(crate) fn ghost_prep(tex: &ReliefTexture, i: i64, j: i64) -> Option<Prep> {
    let s = ghost_depth(tex, i, j)?;
    let (w, h) = (tex.width as i64, tex.height as i64);
    let k = (j.clamp(0, h - 1) * w + i.clamp(0, w - 1)) as usize;
    let a = load_attrs(tex.color[k], tex.normal_depth[k], [0.0; 2]);
    Some(Prep {
        nd: [a.nd[0], a.nd[1], a.nd[2], s],
        col: a.col & 0x00ff_ffff,
        ok: true,
        ghost: true,
    })
}

/// Per-texel target positions and prepared texels, computed once per frame in parallel by
/// rows; with `feather`, also the ghosts ([`ghost_depth`]), those just outside the texture
/// stored after it ([`frame_index`]).
pub(crate) fn positions(tex: &ReliefTexture, pu: &AxisMap, pv: &AxisMap, feather: bool, out: &mut Vec<[f32; 2]>, prep: &mut Vec<Prep>) {
    let (w, h) = (tex.width as usize, tex.height as usize);
    let n = tex.len();
    let frame = if feather && w > 0 && h > 0 { frame_len(w, h) } else { 0 };
    out.resize(n + frame, [0.0; 2]);
    prep.resize(n + frame, Prep::default());
    if w == 0 || h == 0 {
        return;
    }
    let (inner_pos, frame_pos) = out.split_at_mut(n);
    let (inner_prep, frame_prep) = prep.split_at_mut(n);
    inner_pos
        .par_chunks_mut(w)
        .zip(inner_prep.par_chunks_mut(w))
        .zip(tex.normal_depth.par_chunks(w).zip(tex.color.par_chunks(w)))
        .enumerate()
        .for_each(|(r, ((row, prow), (nd, col)))| {
            let v = r as f32 + 0.5;
            for (i, ((p, q), (nd, c))) in row.iter_mut().zip(prow.iter_mut()).zip(nd.iter().zip(col)).enumerate() {
                let ok = covered(*c, *nd);
                let ghost = if feather && !ok {
                    ghost_prep(tex, i as i64, r as i64)
                } else {
                    None
                };
                let a = load_attrs(*c, *nd, [0.0; 2]);
                *q = ghost.unwrap_or(Prep {
                    nd: a.nd,
                    col: a.col,
                    ok,
                    ghost: false,
                });
                let s = q.nd[3];
                *p = [pu.pos(i as f32 + 0.5, s), pv.pos(v, s)];
            }
        });
    for (k, (p, q)) in frame_pos.iter_mut().zip(frame_prep.iter_mut()).enumerate() {
        let (i, j) = frame_coords(k, w as i64, h as i64);
        *q = ghost_prep(tex, i, j).unwrap_or_default();
        let s = q.nd[3];
        *p = [pu.pos(i as f32 + 0.5, s), pv.pos(j as f32 + 0.5, s)];
    }
}

/// Target stripes per quadrant at most (one per thread).
const STRIPES: usize = 8;

/// Per source column `i`, a range of target x that holds the positions of all its texels
/// with depth in `[s_lo, s_hi]` (the covered depth range): `u'` is monotone in `s`, so the
/// extremes are at the ends; widened by a texel against rounding.
pub(crate) fn column_reach(pu: &AxisMap, width: usize, (s_lo, s_hi): (f32, f32), out: &mut Vec<[f32; 2]>) {
    out.clear();
    out.extend((0..width).map(|i| {
        let (a, b) = (pu.pos(i as f32 + 0.5, s_lo), pu.pos(i as f32 + 0.5, s_hi));
        [a.min(b) - 1.0, a.max(b) + 1.0]
    }));
}

/// Clear the target in parallel by rows.
pub(crate) fn clear(dst: &mut Plane) {
    let w = dst.w.max(1);
    dst.color.par_chunks_mut(w).for_each(|c| c.fill(EMPTY_COLOR));
    dst.nd.par_chunks_mut(w).for_each(|c| c.fill(EMPTY_ND));
    dst.uv.par_chunks_mut(w).for_each(|c| c.fill([0.0; 2]));
}

/// Cell index ranges in painting order along one axis with `n` texels and split `m`:
/// before the epipole `[-1, m-2]` ascending, after it `[m, n-1]` descending; the straddling
/// cell is `m - 1`.
fn before(m: usize) -> impl DoubleEndedIterator<Item = i64> + Clone {
    -1..m as i64 - 1
}
fn after(m: usize, n: usize) -> impl DoubleEndedIterator<Item = i64> + Clone {
    (m as i64..n as i64).rev()
}

/// The texel centres `[x0, y0, x1, y1]` (inclusive, clipped) that the points' bounding box
/// spans: `x0 = ceil(min x)` and `x1 = floor(max x)`, the extremes folded in order with
/// `fmin`/`fmax` and clamped to one texel beyond `clip` before rounding, then to `clip`.
#[inline(always)]
fn texel_box<const N: usize>(p: &[[f32; 2]; N], clip: Clip) -> [f32; 4] {
    let (cx0, cx1, cy0, cy1) = (clip.x0 as f32, clip.x1 as f32, clip.y0 as f32, clip.y1 as f32);
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is baseline on x86-64.
        unsafe {
            // Lanes (x, y, x, y): minima in the first two, maxima in the last two.
            // `a.fmin(b)` is `b < a ? b : a`, which is `minps(b, a)`; likewise for max.
            let at = |q: [f32; 2]| _mm_setr_ps(q[0], q[1], q[0], q[1]);
            let (mut lo, mut hi) = (at(p[0]), at(p[0]));
            for q in &p[1..] {
                lo = _mm_min_ps(at(*q), lo);
                hi = _mm_max_ps(at(*q), hi);
            }
            // ceil(t) = −floor(−t) and t.fmax(c) = −(−t).fmin(−c): the minima run negated, so
            // all four lanes take fmin with the bound, floor, then fmin with the clip.
            let sign = _mm_setr_ps(-0.0, -0.0, 0.0, 0.0);
            let v = _mm_shuffle_ps::<0b11_10_01_00>(_mm_xor_ps(lo, sign), hi);
            let bound = _mm_xor_ps(_mm_setr_ps(cx0 - 1.0, cy0 - 1.0, cx1 + 1.0, cy1 + 1.0), sign);
            let v = crate::kernel::sse2::floor_small(_mm_min_ps(bound, v));
            let v = _mm_xor_ps(_mm_min_ps(_mm_xor_ps(_mm_setr_ps(cx0, cy0, cx1, cy1), sign), v), sign);
            let mut out = [0.0f32; 4];
            _mm_storeu_ps(out.as_mut_ptr(), v);
            out
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let (mut x0, mut x1, mut y0, mut y1) = (p[0][0], p[0][0], p[0][1], p[0][1]);
        for q in &p[1..] {
            x0 = x0.fmin(q[0]);
            x1 = x1.fmax(q[0]);
            y0 = y0.fmin(q[1]);
            y1 = y1.fmax(q[1]);
        }
        [
            ceil_small(x0.fmax(cx0 - 1.0)).fmax(cx0),
            ceil_small(y0.fmax(cy0 - 1.0)).fmax(cy0),
            floor_small(x1.fmin(cx1 + 1.0)).fmin(cx1),
            floor_small(y1.fmin(cy1 + 1.0)).fmin(cy1),
        ]
    }
}

/// A triangle's reciprocal signed area and the texel centres its box spans ([`texel_box`]),
/// or `None` when it folded over (negative area: a back face, hidden), covers no area, or
/// spans no texel centre in `clip`.
#[inline(always)]
fn setup(p: &[[f32; 2]; 3], clip: Clip) -> Option<(f32, [f32; 4])> {
    let area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
    if !(area > 1e-12) {
        return None;
    }
    let b = texel_box(p, clip);
    (b[0] <= b[2] && b[1] <= b[3]).then_some((1.0 / area, b))
}

/// Calls `f(x, y, [w0, w1, w2])` for every texel centre of `clip` inside the triangle `p`
/// (within [`BARY_EPS`]), with the barycentric weights clamped to [0, 1]. `SPANS`: each row
/// visits only the span where the three edge functions can be non-negative (widened by a
/// texel; the exact test still decides), instead of the whole bounding box: for long thin
/// triangles, whose box holds hundreds of times their texels.
#[inline(always)]
fn raster<const SPANS: bool>(p: &[[f32; 2]; 3], clip: Clip, mut f: impl FnMut(i64, i64, [f32; 3])) {
    let Some((inv, [x0, y0, x1, y1])) = setup(p, clip) else { return };
    // (a, o, dx): the edge function at (px, py) is a·(px − o.x) + dx·(py − o.y)·inv.
    let edges = [
        (-(p[2][1] - p[1][1]) * inv, p[1], p[2][0] - p[1][0]),
        (-(p[0][1] - p[2][1]) * inv, p[2], p[0][0] - p[2][0]),
        (-(p[1][1] - p[0][1]) * inv, p[0], p[1][0] - p[0][0]),
    ];
    for y in y0 as i64..=y1 as i64 {
        let py = y as f32;
        let (xa, xb) = if SPANS {
            let (mut lo, mut hi) = (x0, x1);
            for &(a, o, dx) in &edges {
                let b = dx * (py - o[1]) * inv;
                if a > 0.0 {
                    lo = lo.max(o[0] - b / a - 1.0);
                } else if a < 0.0 {
                    hi = hi.min(o[0] - b / a + 1.0);
                } else if b < -BARY_EPS {
                    hi = lo - 1.0;
                }
            }
            if !(lo <= hi) {
                continue;
            }
            (lo.max(x0).ceil() as i64, hi.min(x1).floor() as i64)
        } else {
            (x0 as i64, x1 as i64)
        };
        for x in xa..=xb {
            let px = x as f32;
            let w0 = ((p[2][0] - p[1][0]) * (py - p[1][1]) - (p[2][1] - p[1][1]) * (px - p[1][0])) * inv;
            let w1 = ((p[0][0] - p[2][0]) * (py - p[2][1]) - (p[0][1] - p[2][1]) * (px - p[2][0])) * inv;
            let w2 = 1.0 - w0 - w1;
            if w0 >= -BARY_EPS && w1 >= -BARY_EPS && w2 >= -BARY_EPS {
                let (w0, w1) = (w0.clamp(0.0, 1.0), w1.clamp(0.0, 1.0));
                f(x, y, [w0, w1, (1.0 - w0 - w1).fmax(0.0)]);
            }
        }
    }
}

impl<const TRACK: bool> OnePass<'_, TRACK> {
    pub fn run(&self, (mu, mv): (usize, usize), (xe, ye): (Option<f32>, Option<f32>)) {
        let (w, h) = (self.tex.width as usize, self.tex.height as usize);
        let full = Clip {
            x0: 0,
            x1: self.tw as i64 - 1,
            y0: 0,
            y1: self.th as i64 - 1,
        };
        // Texel centres before the epipole land at x < xe, after it at x ≥ xe.
        let cut = |e: Option<f32>, hi: i64, both: bool| match e {
            Some(e) if both => (e.ceil() as i64).clamp(0, hi + 1),
            _ => 0,
        };
        let cx = cut(xe, full.x1, mu > 0 && mu < w);
        let cy = cut(ye, full.y1, mv > 0 && mv < h);
        let left = Clip {
            x1: if mu > 0 && mu < w { cx - 1 } else { full.x1 },
            ..full
        };
        let right = Clip { x0: cx, ..full };
        let top = |c: Clip| Clip {
            y1: if mv > 0 && mv < h { cy - 1 } else { full.y1 },
            ..c
        };
        let bottom = |c: Clip| Clip { y0: cy, ..c };
        // Each quadrant in vertical stripes of the target, one task each: a stripe's task
        // paints the quadrant's cells in the same order, clipped to its stripe, so every
        // texel gets the same writes in the same order whatever the split (and the thread
        // count); `reach` lets it skip the source columns that cannot land in its stripe.
        let quads = [
            (false, false, top(left)),
            (false, true, top(right)),
            (true, false, bottom(left)),
            (true, true, bottom(right)),
        ];
        let k = rayon::current_num_threads().clamp(1, STRIPES);
        let mut tasks = [(false, false, full); 4 * STRIPES];
        let mut n = 0;
        for (after_v, after_u, clip) in quads {
            if clip.x0 > clip.x1 || clip.y0 > clip.y1 {
                continue;
            }
            let width = clip.x1 - clip.x0 + 1;
            let parts = (k as i64).min(width);
            for p in 0..parts {
                let (x0, x1) = (clip.x0 + width * p / parts, clip.x0 + width * (p + 1) / parts - 1);
                tasks[n] = (after_v, after_u, Clip { x0, x1, ..clip });
                n += 1;
            }
        }
        tasks[..n]
            .par_iter()
            .with_max_len(1)
            .for_each(|&(after_v, after_u, clip)| match (after_v, after_u) {
                (false, false) => self.quadrant(before(mv), before(mu), clip),
                (false, true) => self.quadrant(before(mv), after(mu, w), clip),
                (true, false) => self.quadrant(after(mv, h), before(mu), clip),
                (true, true) => self.quadrant(after(mv, h), after(mu, w), clip),
            });
        let (si, sj) = (mu as i64 - 1, mv as i64 - 1);
        for j in before(mv).chain(after(mv, h)) {
            self.cell(si, j, full);
        }
        for i in before(mu).chain(after(mu, w)) {
            self.cell(i, sj, full);
        }
        self.cell(si, sj, full);
    }

    fn quadrant(&self, rows: impl Iterator<Item = i64>, cols: impl Iterator<Item = i64> + Clone, clip: Clip) {
        if clip.x0 > clip.x1 || clip.y0 > clip.y1 {
            return;
        }
        // The cells (columns i, i + 1) that can reach the stripe: splats land at x + 0.5 in
        // [x0, x1 + 1), triangles cover centres in [x0, x1].
        let reaches = |i: i64| {
            let w = self.reach.len() as i64;
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for c in [i, i + 1] {
                if (0..w).contains(&c) {
                    let [l, h] = self.reach[c as usize];
                    if !(l.is_finite() && h.is_finite()) {
                        return true;
                    }
                    lo = lo.min(l);
                    hi = hi.max(h);
                }
            }
            hi >= clip.x0 as f32 - 1.0 && lo <= clip.x1 as f32 + 1.0
        };
        let (mut first, mut last) = (i64::MAX, i64::MIN);
        for i in cols.clone() {
            if reaches(i) {
                first = first.min(i);
                last = last.max(i);
            }
        }
        if first > last {
            return;
        }
        for j in rows {
            for i in cols.clone() {
                if (first..=last).contains(&i) {
                    self.cell(i, j, clip);
                }
            }
        }
    }

    #[inline(always)]
    fn texel(&self, i: i64, j: i64) -> Option<usize> {
        let (w, h) = (self.tex.width as i64, self.tex.height as i64);
        let idx = if i < 0 || j < 0 || i >= w || j >= h {
            // Just outside: a ghost when feathering (the frame after the texels).
            frame_index(i, j, w, h).filter(|&k| k < self.prep.len())?
        } else {
            (j * w + i) as usize
        };
        self.prep[idx].ok.then_some(idx)
    }

    #[inline(always)]
    fn attrs(&self, idx: usize) -> Attrs {
        let (w, h) = (self.tex.width as usize, self.tex.height as usize);
        let uv = if TRACK {
            let (i, j) = if idx < w * h {
                ((idx % w) as i64, (idx / w) as i64)
            } else {
                frame_coords(idx - w * h, w as i64, h as i64)
            };
            [i as f32 + 0.5, j as f32 + 0.5]
        } else {
            [0.0; 2]
        };
        let p = &self.prep[idx];
        Attrs { nd: p.nd, col: p.col, uv }
    }

    #[inline(always)]
    fn write(&self, x: i64, y: i64, a: &Attrs) {
        let idx = y as usize * self.tw + x as usize;
        // SAFETY: (x, y) lies in this task's clip rectangle; quadrant rectangles are disjoint
        // and the straddling cells run after all quadrants.
        unsafe { self.dst.put(idx, a.col, a.nd, a.uv) }
    }

    fn splat(&self, idx: usize, clip: Clip) {
        let [x, y] = self.pos[idx];
        let (x, y) = (x + 0.5, y + 0.5);
        if x >= clip.x0 as f32 && x < (clip.x1 + 1) as f32 && y >= clip.y0 as f32 && y < (clip.y1 + 1) as f32 {
            self.write(x as i64, y as i64, &self.attrs(idx));
        }
    }

    #[inline(always)]
    fn cell(&self, i: i64, j: i64, clip: Clip) {
        let w = self.tex.width as i64;
        let c = if i >= 0 && j >= 0 && i + 1 < w && j + 1 < self.tex.height as i64 {
            // An interior cell: its corners are in range.
            let k = (j * w + i) as usize;
            let ok = |k: usize| self.prep[k].ok.then_some(k);
            [ok(k), ok(k + 1), ok(k + w as usize), ok(k + w as usize + 1)]
        } else {
            [
                self.texel(i, j),
                self.texel(i + 1, j),
                self.texel(i, j + 1),
                self.texel(i + 1, j + 1),
            ]
        };
        let g = |k: usize| self.prep[k].ghost;
        let valid = match c {
            [Some(a), Some(b), Some(cc), Some(d)] => {
                let nd = |k: usize| &self.prep[k].nd;
                !(g(a) && g(b) && g(cc) && g(d)) && self.joins.cell([nd(a), nd(b), nd(cc), nd(d)])
            }
            _ => false,
        };
        if !valid {
            for idx in c.into_iter().flatten() {
                if !g(idx) {
                    self.splat(idx, clip);
                }
            }
            if let (Some(sk), [Some(a), Some(b), Some(cc), Some(d)]) = (self.skins, c) {
                if !(g(a) || g(b) || g(cc) || g(d)) {
                    self.skin_cell(sk, i, j, [a, b, cc, d], clip);
                }
            }
            return;
        }
        let soft = c.into_iter().flatten().any(g);
        if soft {
            // A texel with no covered 4-neighbour (a lone point, a diagonal chain) would keep
            // under half coverage at every target texel centre: splat it as before.
            for (n, k) in c.iter().enumerate() {
                let k = k.unwrap_or(0);
                if !g(k) && isolated(self.tex, i + (n & 1) as i64, j + (n >> 1) as i64) {
                    self.splat(k, clip);
                }
            }
        }
        let [a, b, cc, d] = c.map(|k| k.unwrap_or(0));
        let p = [self.pos[a], self.pos[b], self.pos[cc], self.pos[d]];
        // Early out: no texel centre inside the cell's bounding box (minification).
        let [bx0, by0, bx1, by1] = texel_box(&p, clip);
        if !(bx0 <= bx1 && by0 <= by1) {
            return;
        }
        let at = [self.attrs(a), self.attrs(b), self.attrs(cc), self.attrs(d)];
        self.triangle([p[0], p[1], p[3]], [&at[0], &at[1], &at[3]], clip, soft);
        self.triangle([p[0], p[3], p[2]], [&at[0], &at[3], &at[2]], clip, soft);
    }

    /// A torn cell with four covered corners drawn as a skin ([`crate::skins`]): its two
    /// triangles, each flat-shaded with its own normal, into texels still empty, except
    /// where another face sees past the wall.
    #[cold]
    fn skin_cell(&self, sk: &Skins<'_>, i: i64, j: i64, c: [usize; 4], clip: Clip) {
        if sk.behind_covers(i, j) {
            return;
        }
        let p = c.map(|k| self.pos[k]);
        let [bx0, by0, bx1, by1] = texel_box(&p, clip);
        if !(bx0 <= bx1 && by0 <= by1) {
            return;
        }
        let (u0, v0) = (i as f32 + 0.5, j as f32 + 0.5);
        let src = [[u0, v0], [u0 + 1.0, v0], [u0, v0 + 1.0], [u0 + 1.0, v0 + 1.0]];
        let at = c.map(|k| self.attrs(k));
        for t in [[0, 1, 3], [0, 3, 2]] {
            let q = t.map(|n| [src[n][0], src[n][1], at[n].nd[3]]);
            let normal = sk.normal(q);
            self.skin_triangle(sk, t.map(|n| p[n]), t.map(|n| &at[n]), q, normal, clip);
        }
    }

    #[cold]
    fn skin_triangle(&self, sk: &Skins<'_>, p: [[f32; 2]; 3], a: [&Attrs; 3], q: [[f32; 3]; 3], normal: [f32; 3], clip: Clip) {
        let rw = q.map(|c| 1.0 / (1.0 + sk.k3 * c[2]));
        // A skin triangle is long and thin (one texel across, a wall's height along): rows
        // visit only their spans.
        raster::<true>(&p, clip, |x, y, [w0, w1, w2]| {
            let idx = y as usize * self.tw + x as usize;
            // SAFETY: as `write`: (x, y) is in this task's clip rectangle.
            if unsafe { self.dst.alpha(idx) } != 0 {
                return;
            }
            // Perspective-correct: the target is the projection of the 3-D triangle.
            let (w0, w1, w2) = (w0 * rw[0], w1 * rw[1], w2 * rw[2]);
            let sum = w0 + w1 + w2;
            if !(sum > 0.0) {
                return;
            }
            let (w0, w1, w2) = (w0 / sum, w1 / sum, w2 / sum);
            let at = |k: usize| q[0][k] * w0 + q[1][k] * w1 + q[2][k] * w2;
            let s = at(2).clamp(0.0, 1.0);
            if sk.carved(at(0), at(1), s) {
                return;
            }
            let mut r = *a[0];
            r.nd = [
                normal[0] * SKIN_NORMAL_LENGTH,
                normal[1] * SKIN_NORMAL_LENGTH,
                normal[2] * SKIN_NORMAL_LENGTH,
                s,
            ];
            r.col = blend3([a[0].col, a[1].col, a[2].col], [w0, w1, w2]);
            if TRACK {
                r.uv = [at(0), at(1)];
            }
            self.write(x, y, &r);
        });
    }

    /// `soft`: a cell with a ghost corner, whose texels below half coverage only replace
    /// emptier ones ([`ghost_depth`]).
    #[inline(always)]
    fn triangle(&self, p: [[f32; 2]; 3], a: [&Attrs; 3], clip: Clip, soft: bool) {
        raster::<false>(&p, clip, |x, y, [w0, w1, w2]| {
            let mut r = *a[0];
            for k in 0..4 {
                r.nd[k] = a[0].nd[k] * w0 + a[1].nd[k] * w1 + a[2].nd[k] * w2;
            }
            r.col = blend3([a[0].col, a[1].col, a[2].col], [w0, w1, w2]);
            // The weights sum to 1 only up to rounding; depth stays in [0, 1].
            r.nd[3] = r.nd[3].clamp(0.0, 1.0);
            for k in 0..2 {
                r.uv[k] = a[0].uv[k] * w0 + a[1].uv[k] * w1 + a[2].uv[k] * w2;
            }
            if soft {
                let alpha = (r.col >> 24) as u8;
                // SAFETY: as `write`: (x, y) is in this task's clip rectangle.
                if alpha < 128 && unsafe { self.dst.alpha(y as usize * self.tw + x as usize) } >= alpha {
                    return;
                }
            }
            self.write(x, y, &r);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{ceil_small, floor_small};

    #[test]
    fn frame_index_and_coords_are_inverse() {
        let (w, h) = (5i64, 3i64);
        let mut seen = vec![false; frame_len(5, 3)];
        for j in -1..=h {
            for i in -1..=w {
                let inside = (0..w).contains(&i) && (0..h).contains(&j);
                match frame_index(i, j, w, h) {
                    Some(k) => {
                        assert!(!inside);
                        let k = k - (w * h) as usize;
                        assert!(!seen[k]);
                        seen[k] = true;
                        assert_eq!(frame_coords(k, w, h), (i, j));
                    }
                    None => assert!(inside, "({i}, {j})"),
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(frame_index(-2, 0, w, h), None);
    }

    /// `texel_box` against its scalar definition, NaN, signed zeros and far values included.
    #[test]
    fn texel_box_matches_definition() {
        let vals = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            3.0,
            2.999_999_8,
            -1.0,
            7.25,
            1e9,
            -1e9,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            12.5,
        ];
        let clip = Clip {
            x0: 0,
            x1: 9,
            y0: 2,
            y1: 11,
        };
        let mut k = 0usize;
        let mut next = || {
            k = (k * 7 + 3) % vals.len();
            vals[k]
        };
        for _ in 0..3000 {
            let p = [[next(), next()], [next(), next()], [next(), next()]];
            let (mut x0, mut x1, mut y0, mut y1) = (p[0][0], p[0][0], p[0][1], p[0][1]);
            for q in &p[1..] {
                x0 = x0.fmin(q[0]);
                x1 = x1.fmax(q[0]);
                y0 = y0.fmin(q[1]);
                y1 = y1.fmax(q[1]);
            }
            let (cx0, cx1, cy0, cy1) = (clip.x0 as f32, clip.x1 as f32, clip.y0 as f32, clip.y1 as f32);
            let want = [
                ceil_small(x0.fmax(cx0 - 1.0)).fmax(cx0),
                ceil_small(y0.fmax(cy0 - 1.0)).fmax(cy0),
                floor_small(x1.fmin(cx1 + 1.0)).fmin(cx1),
                floor_small(y1.fmin(cy1 + 1.0)).fmin(cy1),
            ];
            assert_eq!(texel_box(&p, clip).map(f32::to_bits), want.map(f32::to_bits), "{p:?}");
        }
    }
}
