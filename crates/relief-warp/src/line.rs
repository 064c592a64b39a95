//! The 1-D pre-warp of one line (a row or a column), shared by every two-pass variant.
//!
//! Along the line, sample `i` (texel centre `i + 0.5`, depth `s`) lands at target coordinate
//! `x_i = pos(i + 0.5, s)` (see [`crate::map`]). The line splits at the epipole into two
//! sheets: texels before it are painted in increasing order, texels after it in decreasing
//! order, so each sheet runs from the far side toward the epipole (occlusion-compatible
//! order: later writes are nearer the eye). The segment straddling the epipole goes last.
//! Texels never cross the epipole, so the two sheets write disjoint ranges.
//!
//! Between consecutive samples `p → q` every target texel centre `c` with `x_p ≤ c < x_q`
//! (in the traversal direction) gets every channel interpolated, unless
//! * `p` or `q` is empty (coverage 0, or a non-finite depth),
//! * `|s_q − s_p| > tear` (a depth discontinuity: a wall steeper than the tear slope), or
//! * `x_q` is not beyond `x_p` in the traversal direction (a fold: a back-facing piece,
//!   hidden by what is painted later).
//!
//! In the second pass the neighbours along a line of the intermediate image need not be
//! neighbours on the surface: where the first pass switched visibility between two lines,
//! they come from far-apart source texels. The intermediate therefore carries the source
//! coordinate `a` along the first pass's axis, and the second pass tears only between
//! source neighbours (`|Δa| ≤ ADJACENT`) whose depth step exceeds `tear + tear_across·|Δa|`;
//! across a visibility switch it interpolates (the classic two-pass smear, not a hole).
//!
//! A covered sample whose segments are not both filled (a run's ends, lone texels) is also
//! splatted to the target texel that contains it, so thin features survive. The interpolation
//! weight is linear in `x`, or with `EXACT` the exact inverse of the segment's 1-D projective
//! map `x(λ) = N(λ)/D(λ)`, `D = 1 + k3·s`: `λ = t·D_p / ((1 − t)·D_q + t·D_p)`.

use crate::buffers::{SharedPlane, SrcPlane, EMPTY_COLOR, EMPTY_ND};
use crate::map::PosFn;

/// Intermediate texels whose first-pass source coordinates differ by at most this many
/// texels are treated as neighbours on the surface in the second pass.
pub(crate) const ADJACENT: f32 = 1.5;

/// Where one line lives in its source and destination images.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LineSpec {
    pub src_base: usize,
    pub src_stride: usize,
    pub n_in: usize,
    pub dst_base: usize,
    pub dst_stride: usize,
    pub n_out: usize,
    /// Number of texel centres before the epipole along the line.
    pub split: usize,
    /// For implicit source coordinates: the line's index along the other axis, and
    /// whether the line runs along u (a row).
    pub line: usize,
    pub along_u: bool,
}

#[derive(Clone, Copy)]
struct Sample {
    i: usize,
    pos: f32,
    s: f32,
    d: f32,
    /// First-pass source coordinate (second pass only).
    a: f32,
    ok: bool,
}

#[derive(Clone, Copy)]
pub(crate) struct Attrs {
    pub nd: [f32; 4],
    pub col: [f32; 4],
    pub uv: [f32; 2],
}

impl Attrs {
    #[inline(always)]
    pub fn lerp(&self, o: &Attrs, t: f32) -> Attrs {
        let mut r = *self;
        for k in 0..4 {
            r.nd[k] = self.nd[k] + t * (o.nd[k] - self.nd[k]);
            r.col[k] = self.col[k] + t * (o.col[k] - self.col[k]);
        }
        for k in 0..2 {
            r.uv[k] = self.uv[k] + t * (o.uv[k] - self.uv[k]);
        }
        r
    }

    #[inline(always)]
    pub fn color_u8(&self) -> [u8; 4] {
        // Coverage of an interpolated covered texel stays ≥ 1 (both ends are ≥ 1).
        self.col.map(|c| (c + 0.5) as u8)
    }
}

/// Depth of a texel with NaN mapped to 1 and the rest clamped to [0, 1].
#[inline(always)]
pub(crate) fn clean_depth(s: f32) -> f32 {
    if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

#[inline(always)]
pub(crate) fn covered(color: [u8; 4], nd: [f32; 4]) -> bool {
    color[3] > 0 && nd[3].is_finite()
}

/// Attributes of a texel with a non-finite normal replaced by the flat one.
#[inline(always)]
pub(crate) fn load_attrs(color: [u8; 4], nd: [f32; 4], uv: [f32; 2]) -> Attrs {
    let n = if nd[0].is_finite() && nd[1].is_finite() && nd[2].is_finite() { [nd[0], nd[1], nd[2]] } else { [0.0, 0.0, 1.0] };
    Attrs { nd: [n[0], n[1], n[2], clean_depth(nd[3])], col: color.map(|c| c as f32), uv }
}

struct Line<'a, P, const EXACT: bool, const TRACK: bool> {
    src: SrcPlane<'a>,
    dst: SharedPlane<'a>,
    pos: &'a P,
    tear: f32,
    tear_across: f32,
    spec: LineSpec,
}

impl<P: PosFn, const EXACT: bool, const TRACK: bool> Line<'_, P, EXACT, TRACK> {
    #[inline(always)]
    fn sample(&self, i: usize) -> Sample {
        let idx = self.spec.src_base + i * self.spec.src_stride;
        let (c, nd) = (self.src.color[idx], self.src.nd[idx]);
        let s = clean_depth(nd[3]);
        let d = if EXACT { self.pos.denom(s) } else { 1.0 };
        let a = match self.src.aux {
            Some(aux) => aux[idx],
            None => 0.0,
        };
        Sample { i, pos: self.pos.pos(i as f32 + 0.5, s), s, d, a, ok: covered(c, nd) }
    }

    #[inline(always)]
    fn attrs(&self, i: usize) -> Attrs {
        let idx = self.spec.src_base + i * self.spec.src_stride;
        let uv = if TRACK {
            match self.src.uv {
                Some(uv) => uv[idx],
                None if self.spec.along_u => [i as f32 + 0.5, self.spec.line as f32 + 0.5],
                None => [self.spec.line as f32 + 0.5, i as f32 + 0.5],
            }
        } else {
            [0.0; 2]
        };
        load_attrs(self.src.color[idx], self.src.nd[idx], uv)
    }

    #[inline(always)]
    fn put(&self, c: usize, a: &Attrs, coord: f32) {
        let idx = self.spec.dst_base + c * self.spec.dst_stride;
        // SAFETY: this line's destination texels belong to this call alone (one line per task).
        unsafe {
            self.dst.put(idx, a.color_u8(), a.nd, a.uv);
            if self.dst.has_aux() {
                self.dst.put_aux(idx, coord);
            }
        }
    }

    #[inline(always)]
    fn splat(&self, p: &Sample) {
        let c = (p.pos + 0.5).floor();
        if c >= 0.0 && c < self.spec.n_out as f32 {
            self.put(c as usize, &self.attrs(p.i), p.i as f32 + 0.5);
        }
    }

    /// Whether `p → q` is filled (both covered, no tear, no fold).
    #[inline(always)]
    fn joins(&self, p: &Sample, q: &Sample, forward: bool) -> bool {
        if !(p.ok && q.ok && if forward { q.pos > p.pos } else { q.pos < p.pos }) {
            return false;
        }
        let ds = (p.s - q.s).abs();
        if self.src.aux.is_some() {
            let da = (p.a - q.a).abs();
            da > ADJACENT || ds <= self.tear + self.tear_across * da
        } else {
            ds <= self.tear
        }
    }

    #[inline(always)]
    fn fill(&self, p: &Sample, q: &Sample, forward: bool) {
        let last = self.spec.n_out as f32 - 1.0;
        // Centres in [x_p, x_q) going forward, (x_q, x_p] going backward; clamped in float
        // before the cast, so far-away samples cost nothing and index nothing.
        let (lo, hi) = if forward { (p.pos.ceil(), q.pos.ceil() - 1.0) } else { (q.pos.floor() + 1.0, p.pos.floor()) };
        let (lo, hi) = (lo.max(0.0), hi.min(last));
        if !(lo <= hi) {
            return;
        }
        let (ap, aq) = (self.attrs(p.i), self.attrs(q.i));
        let inv = 1.0 / (q.pos - p.pos);
        for c in lo as usize..=hi as usize {
            let mut t = ((c as f32 - p.pos) * inv).clamp(0.0, 1.0);
            if EXACT {
                t = t * p.d / ((1.0 - t) * q.d + t * p.d);
            }
            let coord = p.i as f32 + 0.5 + t * (q.i as f32 - p.i as f32);
            self.put(c, &ap.lerp(&aq, t), coord);
        }
    }

    /// Paint one sheet; returns its last sample (nearest the epipole) and whether the
    /// segment leading to it was filled.
    #[inline(always)]
    fn sheet(&self, mut order: impl Iterator<Item = usize>, forward: bool) -> Option<(Sample, bool)> {
        let mut p = self.sample(order.next()?);
        let mut p_joined = false;
        for i in order {
            let q = self.sample(i);
            let joined = self.joins(&p, &q, forward);
            if p.ok && !(p_joined && joined) {
                self.splat(&p);
            }
            if joined {
                self.fill(&p, &q, forward);
            }
            p = q;
            p_joined = joined;
        }
        Some((p, p_joined))
    }

    fn run(&self) {
        let spec = &self.spec;
        for c in 0..spec.n_out {
            // SAFETY: as in `put`.
            unsafe { self.dst.put(spec.dst_base + c * spec.dst_stride, EMPTY_COLOR, EMPTY_ND, [0.0; 2]) }
        }
        let m = spec.split.min(spec.n_in);
        let before = self.sheet(0..m, true);
        let after = self.sheet((m..spec.n_in).rev(), false);
        match (before, after) {
            (Some((p, pj)), Some((q, qj))) => {
                let joined = self.joins(&p, &q, true);
                if p.ok && !(pj && joined) {
                    self.splat(&p);
                }
                if q.ok && !(qj && joined) {
                    self.splat(&q);
                }
                if joined {
                    self.fill(&p, &q, true);
                    // The straddle's half-open fill stops short of q's own texel.
                    self.splat(&q);
                }
            }
            (Some((p, _)), None) | (None, Some((p, _))) => {
                if p.ok {
                    self.splat(&p);
                }
            }
            (None, None) => {}
        }
    }
}

/// Warp one line of `src` into `dst`.
///
/// # Safety
/// No other thread touches the destination texels of this line while it runs.
pub(crate) unsafe fn warp_line<P: PosFn, const EXACT: bool, const TRACK: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    (tear, tear_across): (f32, f32),
    spec: LineSpec,
) {
    Line::<P, EXACT, TRACK> { src, dst, pos, tear, tear_across, spec }.run()
}
