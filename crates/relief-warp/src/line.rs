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
    i: u32,
    pos: f32,
    s: f32,
    d: f32,
    /// First-pass source coordinate (second pass only).
    a: f32,
    ok: bool,
    /// The whole-texel edge of `pos` that bounds the segments at this sample: in a forward
    /// sheet `ceil(pos)`, in a backward one `floor(pos)`, of `pos` clamped to `[−2, n + 1]`.
    e: i32,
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
        // (Through i32: the same value, a cheaper conversion.)
        r.col = lerp_rgba(self.col, o.col, (t * 256.0 + 0.5) as i32 as u32);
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
    let n = if nd[0].is_finite() && nd[1].is_finite() && nd[2].is_finite() {
        [nd[0], nd[1], nd[2]]
    } else {
        [0.0, 0.0, 1.0]
    };
    Attrs {
        nd: [n[0], n[1], n[2], clean_depth(nd[3])],
        col: u32::from_le_bytes(color),
        uv,
    }
}

/// Samples loaded per line and step of a sweep: the loads run as one tight loop into this
/// many stack slots, then the segment loop walks them.
const CHUNK: usize = 64;

struct Line<'a, P, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool> {
    src: SrcPlane<'a>,
    dst: SharedPlane<'a>,
    pos: &'a P,
    tear: f32,
    tear_across: f32,
    spec: LineSpec,
    /// `n_out` as a float, and the last target index.
    n: f32,
    n_last: i32,
}

impl<'a, P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>
    Line<'a, P, EXACT, TRACK, AUX_IN, AUX_OUT>
{
    /// Check once that every source and destination texel of the line is in bounds (a
    /// panic, never a stray access): the per-texel accesses below rely on it.
    fn new(src: SrcPlane<'a>, dst: SharedPlane<'a>, pos: &'a P, (tear, tear_across): (f32, f32), spec: LineSpec) -> Self {
        let n_src = src.color.len().min(src.nd.len());
        let last = (spec.n_in > 0).then(|| spec.src_base + (spec.n_in - 1) * spec.src_stride);
        let src_ok = last.is_none_or(|l| {
            l < n_src && (!AUX_IN || src.aux.is_some_and(|a| l < a.len())) && (!TRACK || src.uv.is_none_or(|uv| l < uv.len()))
        });
        assert!(src_ok && spec.n_in <= u32::MAX as usize, "source line out of bounds");
        // Whole texel indices up to n_out are exact in f32.
        assert!(spec.n_out <= 1 << 24, "line too long");
        assert!(
            dst.holds_run(spec.dst_base, spec.dst_stride, spec.n_out, AUX_OUT, TRACK),
            "target line out of bounds"
        );
        Line {
            src,
            dst,
            pos,
            tear,
            tear_across,
            spec,
            n: spec.n_out as f32,
            n_last: spec.n_out as i32 - 1,
        }
    }

    /// `ceil` (forward) or `floor` (backward) of `x` clamped to `[−2, n + 1]`, as an integer.
    #[inline(always)]
    fn edge<const FORWARD: bool>(&self, x: f32) -> i32 {
        let x = x.clamp(-2.0, self.n + 1.0);
        (if FORWARD { ceil_small(x) } else { floor_small(x) }) as i32
    }

    /// Sample `i` and its attributes.
    #[inline(always)]
    fn load<const FORWARD: bool>(&self, i: usize) -> (Sample, Attrs) {
        let idx = self.spec.src_base + i * self.spec.src_stride;
        // SAFETY: i < n_in, and `new` checked the line's last source index against every
        // channel read here.
        let (c, nd) = unsafe { (*self.src.color.get_unchecked(idx), *self.src.nd.get_unchecked(idx)) };
        let s = clean_depth(nd[3]);
        let d = if EXACT { self.pos.denom(s) } else { 1.0 };
        let a = match self.src.aux {
            // SAFETY: as above.
            Some(aux) if AUX_IN => unsafe { *aux.get_unchecked(idx) },
            _ => 0.0,
        };
        // i < n_in ≤ u32::MAX (checked in `new`); exact as f32 for any realistic line.
        let fi = i as u32 as f32;
        let uv = if TRACK {
            match self.src.uv {
                // SAFETY: as above.
                Some(uv) => unsafe { *uv.get_unchecked(idx) },
                None if self.spec.along_u => [fi + 0.5, self.spec.line as f32 + 0.5],
                None => [self.spec.line as f32 + 0.5, fi + 0.5],
            }
        } else {
            [0.0; 2]
        };
        let pos = self.pos.pos(fi + 0.5, s);
        let e = self.edge::<FORWARD>(pos);
        (
            Sample {
                i: i as u32,
                pos,
                s,
                d,
                a,
                ok: covered(c, nd),
                e,
            },
            load_attrs(c, nd, uv),
        )
    }

    #[inline(always)]
    fn put(&self, c: usize, a: &Attrs, coord: f32) {
        let idx = self.spec.dst_base + c * self.spec.dst_stride;
        // SAFETY: c < n_out (callers clamp to it), so idx lies in the run `new` checked with
        // these AUX_OUT/TRACK; this line's destination texels belong to this call alone.
        unsafe { self.dst.put_unchecked::<TRACK>(idx, a.col, a.nd, a.uv, AUX_OUT.then_some(coord)) }
    }

    #[inline(always)]
    fn splat(&self, p: &Sample, ap: &Attrs) {
        let x = p.pos + 0.5;
        if x >= 0.0 && x < self.n {
            // 0 ≤ x < n_out ≤ i32::MAX: the cast truncates like the unsigned one.
            self.put(x as i32 as usize, ap, p.i as f32 + 0.5);
        }
    }

    /// Whether `p → q` is filled (both covered, no tear, no fold).
    #[inline(always)]
    fn joins<const FORWARD: bool>(&self, p: &Sample, q: &Sample) -> bool {
        if !(p.ok && q.ok && if FORWARD { q.pos > p.pos } else { q.pos < p.pos }) {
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
    fn fill<const FORWARD: bool>(&self, p: &Sample, q: &Sample, ap: &Attrs, aq: &Attrs) {
        // Centres in [x_p, x_q) going forward, (x_q, x_p] going backward, from the samples'
        // edges (clamped before rounding, so far-away samples cost nothing and index nothing).
        let (lo, hi) = if FORWARD { (p.e, q.e - 1) } else { (q.e + 1, p.e) };
        let (lo, hi) = (if lo < 0 { 0 } else { lo }, if hi > self.n_last { self.n_last } else { hi });
        if lo > hi {
            return;
        }
        let inv = 1.0 / (q.pos - p.pos);
        let (base, di) = (p.i as f32 + 0.5, q.i as f32 - p.i as f32);
        for c in lo..hi + 1 {
            let mut t = ((c as f32 - p.pos) * inv).clamp(0.0, 1.0);
            if EXACT {
                t = t * p.d / ((1.0 - t) * q.d + t * p.d);
            }
            self.put(c as usize, &ap.lerp(aq, t), base + t * di);
        }
    }

    /// One segment `p → q` of a sheet; returns whether it was filled.
    #[inline(always)]
    fn segment<const FORWARD: bool>(&self, p: &Sample, ap: &Attrs, p_joined: bool, q: &Sample, aq: &Attrs) -> bool {
        let joined = self.joins::<FORWARD>(p, q);
        if p.ok && !(p_joined && joined) {
            self.splat(p, ap);
        }
        if joined {
            self.fill::<FORWARD>(p, q, ap, aq);
        }
        joined
    }

    /// Samples `from, from ± 1, …` (`len` of them, `len ≤ CHUNK`) of a sheet, after `tail`.
    #[inline(always)]
    fn chunk<const FORWARD: bool>(&self, tail: &mut Option<Tail>, from: usize, len: usize, buf: &mut Buf) {
        let (ss, aa) = (&mut buf.0[..len], &mut buf.1[..len]);
        for (j, (s, a)) in ss.iter_mut().zip(aa.iter_mut()).enumerate() {
            (*s, *a) = self.load::<FORWARD>(if FORWARD { from + j } else { from - j });
        }
        let (ss, aa) = (&*ss, &*aa);
        let Some((q0, a0)) = ss.first().zip(aa.first()) else { return };
        let mut joined = match tail {
            Some(t) => self.segment::<FORWARD>(&t.p, &t.ap, t.joined, q0, a0),
            None => false,
        };
        for j in 1..len {
            joined = self.segment::<FORWARD>(&ss[j - 1], &aa[j - 1], joined, &ss[j], &aa[j]);
        }
        *tail = Some(Tail {
            p: ss[len - 1],
            ap: aa[len - 1],
            joined,
        });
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
            (Some(Tail { p, ap, joined: pj }), Some(Tail { p: mut q, ap: aq, .. })) => {
                // q ends the backward sheet; the straddle runs forward.
                q.e = self.edge::<true>(q.pos);
                self.segment::<true>(&p, &ap, pj, &q, &aq);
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

    fn run(&self, buf: &mut Buf) {
        self.clear();
        let m = self.spec.split.min(self.spec.n_in);
        let mut before = None;
        for from in (0..m).step_by(CHUNK) {
            self.chunk::<true>(&mut before, from, CHUNK.min(m - from), buf);
        }
        let mut after = None;
        let n = self.spec.n_in;
        for k in (0..n - m).step_by(CHUNK) {
            self.chunk::<false>(&mut after, n - 1 - k, CHUNK.min(n - m - k), buf);
        }
        self.finish(before, after);
    }
}

/// Scratch for one chunk of loaded samples.
type Buf = ([Sample; CHUNK], [Attrs; CHUNK]);

fn new_buf() -> Buf {
    const S: Sample = Sample {
        i: 0,
        pos: 0.0,
        s: 0.0,
        d: 1.0,
        a: 0.0,
        ok: false,
        e: 0,
    };
    const A: Attrs = Attrs {
        nd: [0.0; 4],
        col: 0,
        uv: [0.0; 2],
    };
    ([S; CHUNK], [A; CHUNK])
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

/// Warp up to [`BAND`] neighbouring lines in lockstep, one chunk of samples at a time: for
/// columns of a row-major image the rows a chunk touches stay in cache from one column to
/// the next instead of striding across pages per column. Same result as warping each line
/// alone (each line's own order is unchanged, and lines write disjoint texels).
///
/// # Safety
/// No other thread touches the destination texels of these lines while it runs.
pub(crate) unsafe fn warp_band<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec],
) {
    let specs = &specs[..specs.len().min(BAND)];
    let Some(first) = specs.first() else { return };
    assert!(
        specs.iter().all(|s| s.n_in == first.n_in && s.split == first.split),
        "band lines differ in length or split"
    );
    let mut lines: [Option<Line<P, EXACT, TRACK, AUX_IN, AUX_OUT>>; BAND] = [const { None }; BAND];
    for (l, spec) in lines.iter_mut().zip(specs) {
        *l = Some(Line::new(src, dst, pos, tears, *spec));
    }
    let lines = &lines[..specs.len()];
    let (n, m) = (first.n_in, first.split.min(first.n_in));
    let mut buf = new_buf();
    for line in lines.iter().flatten() {
        line.clear();
    }
    let mut before: [Option<Tail>; BAND] = [None; BAND];
    let mut after: [Option<Tail>; BAND] = [None; BAND];
    let cols = specs.len();
    for from in (0..m).step_by(CHUNK) {
        prefetch_rows(src, first, from + CHUNK..(from + 2 * CHUNK).min(m), cols);
        for (line, t) in lines.iter().flatten().zip(&mut before) {
            line.chunk::<true>(t, from, CHUNK.min(m - from), &mut buf);
        }
    }
    for k in (0..n - m).step_by(CHUNK) {
        prefetch_rows(
            src,
            first,
            (n - m).saturating_sub(k + 2 * CHUNK) + m..(n - k).saturating_sub(CHUNK).max(m),
            cols,
        );
        for (line, t) in lines.iter().flatten().zip(&mut after) {
            line.chunk::<false>(t, n - 1 - k, CHUNK.min(n - m - k), &mut buf);
        }
    }
    for ((line, b), a) in lines.iter().flatten().zip(before).zip(after) {
        line.finish(b, a);
    }
}

/// Ask the cache for source samples `rows` of a band of `cols` lines starting with `first`
/// (a hint only: the column pass reads an image larger than L2 across rows, which the
/// hardware prefetcher does not follow).
#[inline(always)]
fn prefetch_rows(src: SrcPlane<'_>, first: &LineSpec, rows: std::ops::Range<usize>, cols: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        fn run<T>(v: &[T], idx: usize, n: usize) {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let bytes = n * std::mem::size_of::<T>();
            let p = v.as_ptr().wrapping_add(idx) as *const i8;
            for off in (0..bytes).step_by(64) {
                // SAFETY: SSE is part of the x86-64 baseline, and a prefetch is a hint that
                // never faults whatever the address (`wrapping_add` keeps the arithmetic defined).
                unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(off)) };
            }
        }
        if first.src_stride == 1 {
            return;
        }
        for i in rows {
            let idx = first.src_base + i * first.src_stride;
            run(src.color, idx, cols);
            run(src.nd, idx, cols);
            if let Some(aux) = src.aux {
                run(aux, idx, cols);
            }
            if let Some(uv) = src.uv {
                run(uv, idx, cols);
            }
        }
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
    tears: (f32, f32),
    spec: LineSpec,
) {
    debug_assert_eq!(AUX_IN, src.aux.is_some());
    debug_assert!(!AUX_OUT || dst.has_aux());
    Line::<P, EXACT, TRACK, AUX_IN, AUX_OUT>::new(src, dst, pos, tears, spec).run(&mut new_buf())
}
