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

use crate::buffers::{SharedPlane, SrcPlane};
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

/// The channels of one texel: normal-depth, colour packed little-endian RGBA, source uv.
#[derive(Clone, Copy)]
pub(crate) struct Attrs {
    pub nd: [f32; 4],
    pub col: u32,
    pub uv: [f32; 2],
}

/// Lerp of packed RGBA8 with an 8-bit weight, two channels per multiply. The result lies
/// between the ends per channel, so coverage interpolated between covered texels stays ≥ 1.
#[inline(always)]
pub(crate) fn lerp_rgba(p: u32, q: u32, t: u32) -> u32 {
    let u = 256 - t;
    let rb = ((p & 0x00ff_00ff) * u + (q & 0x00ff_00ff) * t) >> 8 & 0x00ff_00ff;
    let ga = ((p >> 8 & 0x00ff_00ff) * u + (q >> 8 & 0x00ff_00ff) * t) & 0xff00_ff00;
    rb | ga
}

/// Weighted sum of three packed RGBA8 colours (weights sum to 1).
#[inline(always)]
pub(crate) fn blend3(c: [u32; 3], w: [f32; 3]) -> u32 {
    let mut out = 0u32;
    for k in 0..4 {
        let ch = |x: u32| (x >> (8 * k) & 0xff) as f32;
        let v = ch(c[0]) * w[0] + ch(c[1]) * w[1] + ch(c[2]) * w[2];
        // Within [min, max] of the inputs up to rounding; `as` saturates.
        let v = (v + 0.5) as u32;
        out |= v.min(255) << (8 * k);
    }
    // Interpolated coverage between covered texels stays ≥ 1.
    if out >> 24 == 0 {
        out |= 1 << 24;
    }
    out
}

impl Attrs {
    #[inline(always)]
    pub fn lerp(&self, o: &Attrs, t: f32) -> Attrs {
        let mut r = *self;
        for k in 0..4 {
            r.nd[k] = self.nd[k] + t * (o.nd[k] - self.nd[k]);
        }
        for k in 0..2 {
            r.uv[k] = self.uv[k] + t * (o.uv[k] - self.uv[k]);
        }
        // t ∈ [0, 1], so the weight is in [0, 256].
        r.col = lerp_rgba(self.col, o.col, (t * 256.0 + 0.5) as u32);
        r
    }
}

/// `floor` for values already clamped to the i32 range, without a libm call (the default
/// x86-64 target has no SSE4.1 `roundss`).
#[inline(always)]
pub(crate) fn floor_small(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

#[inline(always)]
pub(crate) fn ceil_small(x: f32) -> f32 {
    -floor_small(-x)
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
    Attrs { nd: [n[0], n[1], n[2], clean_depth(nd[3])], col: u32::from_le_bytes(color), uv }
}

struct Line<'a, P, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool> {
    src: SrcPlane<'a>,
    dst: SharedPlane<'a>,
    pos: &'a P,
    tear: f32,
    tear_across: f32,
    spec: LineSpec,
}

impl<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool> Line<'_, P, EXACT, TRACK, AUX_IN, AUX_OUT> {
    #[inline(always)]
    fn sample(&self, i: usize) -> Sample {
        let idx = self.spec.src_base + i * self.spec.src_stride;
        let (c, nd) = (self.src.color[idx], self.src.nd[idx]);
        let s = clean_depth(nd[3]);
        let d = if EXACT { self.pos.denom(s) } else { 1.0 };
        let a = match self.src.aux {
            Some(aux) if AUX_IN => aux[idx],
            _ => 0.0,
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
            self.dst.put(idx, a.col, a.nd, a.uv);
            if AUX_OUT {
                self.dst.put_aux(idx, coord);
            }
        }
    }

    #[inline(always)]
    fn splat(&self, p: &Sample, ap: &Attrs) {
        let x = p.pos + 0.5;
        if x >= 0.0 && x < self.spec.n_out as f32 {
            self.put(x as usize, ap, p.i as f32 + 0.5);
        }
    }

    /// Whether `p → q` is filled (both covered, no tear, no fold).
    #[inline(always)]
    fn joins(&self, p: &Sample, q: &Sample, forward: bool) -> bool {
        if !(p.ok && q.ok && if forward { q.pos > p.pos } else { q.pos < p.pos }) {
            return false;
        }
        let ds = (p.s - q.s).abs();
        if AUX_IN {
            let da = (p.a - q.a).abs();
            da > ADJACENT || ds <= self.tear + self.tear_across * da
        } else {
            ds <= self.tear
        }
    }

    #[inline(always)]
    fn fill(&self, p: &Sample, q: &Sample, ap: &Attrs, aq: &Attrs, forward: bool) {
        let n = self.spec.n_out as f32;
        // Centres in [x_p, x_q) going forward, (x_q, x_p] going backward; clamped in float
        // before rounding and the cast, so far-away samples cost nothing and index nothing.
        let (xp, xq) = (p.pos.clamp(-2.0, n + 1.0), q.pos.clamp(-2.0, n + 1.0));
        let (lo, hi) = if forward { (ceil_small(xp), ceil_small(xq) - 1.0) } else { (floor_small(xq) + 1.0, floor_small(xp)) };
        let (lo, hi) = (lo.max(0.0), hi.min(n - 1.0));
        if !(lo <= hi) {
            return;
        }
        let inv = 1.0 / (q.pos - p.pos);
        for c in lo as usize..=hi as usize {
            let mut t = ((c as f32 - p.pos) * inv).clamp(0.0, 1.0);
            if EXACT {
                t = t * p.d / ((1.0 - t) * q.d + t * p.d);
            }
            let coord = p.i as f32 + 0.5 + t * (q.i as f32 - p.i as f32);
            self.put(c, &ap.lerp(aq, t), coord);
        }
    }

    /// One step of a sheet: sample `i` follows the state's last sample.
    #[inline(always)]
    fn step(&self, state: &mut Option<Tail>, i: usize, forward: bool) {
        let q = self.sample(i);
        let aq = self.attrs(i);
        let joined = match state {
            None => false,
            Some(Tail { p, ap, joined: p_joined }) => {
                let joined = self.joins(p, &q, forward);
                if p.ok && !(*p_joined && joined) {
                    self.splat(p, ap);
                }
                if joined {
                    self.fill(p, &q, ap, &aq, forward);
                }
                joined
            }
        };
        *state = Some(Tail { p: q, ap: aq, joined });
    }

    fn clear(&self) {
        if self.spec.dst_stride == 1 {
            // SAFETY: as in `put`. (Strided lines are cleared by the caller, in bulk.)
            unsafe { self.dst.clear_run(self.spec.dst_base, self.spec.n_out) }
        }
    }

    /// After both sheets: the segment straddling the epipole, and the sheets' last splats.
    fn finish(&self, before: Option<Tail>, after: Option<Tail>) {
        match (before, after) {
            (Some(Tail { p, ap, joined: pj }), Some(Tail { p: q, ap: aq, .. })) => {
                let joined = self.joins(&p, &q, true);
                if p.ok && !(pj && joined) {
                    self.splat(&p, &ap);
                }
                if joined {
                    self.fill(&p, &q, &ap, &aq, true);
                }
                // The straddle's half-open fill stops short of q's own texel.
                if q.ok {
                    self.splat(&q, &aq);
                }
            }
            (Some(Tail { p, ap, .. }), None) | (None, Some(Tail { p, ap, .. })) => {
                if p.ok {
                    self.splat(&p, &ap);
                }
            }
            (None, None) => {}
        }
    }

    fn run(&self) {
        self.clear();
        let m = self.spec.split.min(self.spec.n_in);
        let mut before = None;
        for i in 0..m {
            self.step(&mut before, i, true);
        }
        let mut after = None;
        for i in (m..self.spec.n_in).rev() {
            self.step(&mut after, i, false);
        }
        self.finish(before, after);
    }
}

/// The last sample of a sheet so far, its attributes, and whether the segment into it was
/// filled.
#[derive(Clone, Copy)]
struct Tail {
    p: Sample,
    ap: Attrs,
    joined: bool,
}

/// Columns swept together by [`warp_band`].
pub(crate) const BAND: usize = 32;

/// Warp up to [`BAND`] neighbouring lines in lockstep, sample by sample: for columns of a
/// row-major image every access then runs along a row instead of striding across pages.
/// Same result as warping each line alone (each line's own order is unchanged).
///
/// # Safety
/// No other thread touches the destination texels of these lines while it runs.
pub(crate) unsafe fn warp_band<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    (tear, tear_across): (f32, f32),
    specs: &[LineSpec],
) {
    let specs = &specs[..specs.len().min(BAND)];
    let Some(first) = specs.first() else { return };
    debug_assert!(specs.iter().all(|s| s.n_in == first.n_in && s.split == first.split));
    let line = |spec: LineSpec| Line::<P, EXACT, TRACK, AUX_IN, AUX_OUT> { src, dst, pos, tear, tear_across, spec };
    let (n, m) = (first.n_in, first.split.min(first.n_in));
    for spec in specs {
        line(*spec).clear();
    }
    let mut before: [Option<Tail>; BAND] = [None; BAND];
    let mut after: [Option<Tail>; BAND] = [None; BAND];
    for i in 0..m {
        for (k, spec) in specs.iter().enumerate() {
            line(*spec).step(&mut before[k], i, true);
        }
    }
    for i in (m..n).rev() {
        for (k, spec) in specs.iter().enumerate() {
            line(*spec).step(&mut after[k], i, false);
        }
    }
    for (k, spec) in specs.iter().enumerate() {
        line(*spec).finish(before[k], after[k]);
    }
}

/// Warp one line of `src` into `dst`.
///
/// # Safety
/// No other thread touches the destination texels of this line while it runs.
pub(crate) unsafe fn warp_line<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    (tear, tear_across): (f32, f32),
    spec: LineSpec,
) {
    debug_assert_eq!(AUX_IN, src.aux.is_some());
    debug_assert!(!AUX_OUT || dst.has_aux());
    Line::<P, EXACT, TRACK, AUX_IN, AUX_OUT> { src, dst, pos, tear, tear_across, spec }.run()
}
