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
//! coordinate `a` along the first pass's axis, and the second pass tears where the depth
//! step exceeds `tear + tear_across·min(|Δa|, ADJACENT)`: between source neighbours
//! (`|Δa| ≤ ADJACENT`) the step a surface sloping at the tear slope along both axes can
//! make; across a visibility switch (`|Δa| > ADJACENT`) no more than between neighbours, so
//! two surfaces far apart in depth are not bridged (the classic two-pass smear, which hung
//! curtains between a near and a far part).
//!
//! A covered sample whose segments are not both filled (a run's ends, lone texels) is also
//! splatted to the target texel that contains it, so thin features survive. The interpolation
//! weight is linear in `x`, or with `EXACT` the exact inverse of the segment's 1-D projective
//! map `x(λ) = N(λ)/D(λ)`, `D = 1 + k3·s`: `λ = t·D_p / ((1 − t)·D_q + t·D_p)`.
//!
//! This file owns the scalar line kernel: the per-sample staging ([`Line::stage`]), the
//! joins test, the splat, the fill, the walk of a sheet and the straddle, and
//! [`warp_line`]. It leaves the stage's layout to [`super::stage`], the texel rules to
//! `texel`, the vector twins to `sse2` and `avx2`, and the run-time choice between them to
//! [`super::dispatch`]; bands of columns are in [`super::band`].

use std::marker::PhantomData;

use super::stage::{tail_slots, Sample, Stage, Tail, CAP, SLOTS};
use super::texel::{ceil_small, clean_depth, covered, floor_small, lerp_rgba, load_attrs};
use crate::buffers::{SharedPlane, SrcPlane};
use crate::map::PosFn;

/// Intermediate texels whose first-pass source coordinates differ by at most this many
/// texels are treated as neighbours on the surface in the second pass; farther apart (a
/// visibility switch) they are joined only across the depth step neighbours this far apart
/// may make.
pub(crate) const ADJACENT: f32 = 1.5;

/// Which of the two 1-D passes a line kernel runs, as a type: the first pass writes each
/// texel's source coordinate along its axis into the intermediate image (`AUX_OUT`), the
/// second reads it back for its tear test (`AUX_IN`). No pass does both or neither.
pub(crate) trait PassKind: 'static {
    /// The source carries the first pass's source coordinates (`SrcPlane::aux`), and the
    /// tear test uses them (see the module documentation).
    const AUX_IN: bool;
    /// The destination is an intermediate image: it receives each texel's source
    /// coordinate, and clearing it only needs its coverage cleared.
    const AUX_OUT: bool;
}

/// The first pass: source texture into the intermediate image.
pub(crate) enum FirstPass {}

/// The second pass: intermediate image into the target.
pub(crate) enum SecondPass {}

impl PassKind for FirstPass {
    const AUX_IN: bool = false;
    const AUX_OUT: bool = true;
}

impl PassKind for SecondPass {
    const AUX_IN: bool = true;
    const AUX_OUT: bool = false;
}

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
    /// The line index of the first source texel at `src_base`: 0, or for a band reading a
    /// chunk of rows held alone (the fused passes' ring), the chunk's first row. The line's
    /// `n_in` texels from `src_base` are then indices `row0 .. row0 + n_in`.
    pub row0: usize,
}

pub(super) struct Line<'a, P, const EXACT: bool, const TRACK: bool, K: PassKind> {
    pub(super) src: SrcPlane<'a>,
    pub(super) dst: SharedPlane<'a>,
    pub(super) pos: &'a P,
    pub(super) tear: f32,
    pub(super) tear_across: f32,
    pub(super) spec: LineSpec,
    /// `n_out` as a float, and the last target index.
    pub(super) n: f32,
    pub(super) n_last: i32,
    /// The pass, as a type only.
    pub(super) pass: PhantomData<K>,
}

impl<'a, P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind> Line<'a, P, EXACT, TRACK, K> {
    /// Check once that every source and destination texel of the line is in bounds (a
    /// panic, never a stray access): the per-texel accesses below rely on it.
    pub(super) fn new(src: SrcPlane<'a>, dst: SharedPlane<'a>, pos: &'a P, (tear, tear_across): (f32, f32), spec: LineSpec) -> Self {
        let n_src = src.color.len().min(src.nd.len());
        let last = (spec.n_in > 0).then(|| spec.src_base + (spec.n_in - 1) * spec.src_stride);
        let src_ok = last.is_none_or(|l| {
            l < n_src && (!K::AUX_IN || src.aux.is_some_and(|a| l < a.len())) && (!TRACK || src.uv.is_none_or(|uv| l < uv.len()))
        });
        assert!(src_ok && spec.n_in <= u32::MAX as usize, "source line out of bounds");
        // Whole texel indices up to n_out are exact in f32.
        assert!(spec.n_out <= 1 << 24, "line too long");
        assert!(
            dst.holds_run(spec.dst_base, spec.dst_stride, spec.n_out, K::AUX_OUT, TRACK),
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
            pass: PhantomData,
        }
    }

    /// `ceil` (forward) or `floor` (backward) of `x` clamped to `[−2, n + 1]`, as an integer.
    #[inline(always)]
    pub(super) fn edge<const FORWARD: bool>(&self, x: f32) -> i32 {
        let x = x.clamp(-2.0, self.n + 1.0);
        (if FORWARD { ceil_small(x) } else { floor_small(x) }) as i32
    }

    /// Stage sample `i` of a line (source texel `idx`; `line`: the line's index along the
    /// other axis, for implicit source coordinates) into slot `k`.
    ///
    /// # Safety
    /// `idx` is a source index of a line that [`Line::new`] checked with these parameters.
    #[inline(always)]
    pub(super) unsafe fn stage<const FORWARD: bool>(&self, st: &mut Stage, k: usize, idx: usize, i: usize, line: usize) {
        // SAFETY: by the contract, `idx` is in bounds of every channel read here.
        let (c, nd) = unsafe { (*self.src.color.get_unchecked(idx), *self.src.nd.get_unchecked(idx)) };
        let s = clean_depth(nd[3]);
        st.s[k] = s;
        if EXACT {
            st.d[k] = self.pos.denom(s);
        }
        if K::AUX_IN {
            if let Some(aux) = self.src.aux {
                // SAFETY: as above.
                st.a[k] = unsafe { *aux.get_unchecked(idx) };
            }
        }
        // i < n_in ≤ u32::MAX (checked in `new`); exact as f32 for any realistic line.
        let fi = i as u32 as f32;
        if TRACK {
            st.uv[k] = match self.src.uv {
                // SAFETY: as above.
                Some(uv) => unsafe { *uv.get_unchecked(idx) },
                None if self.spec.along_u => [fi + 0.5, line as f32 + 0.5],
                None => [line as f32 + 0.5, fi + 0.5],
            };
        }
        let pos = self.pos.pos(fi + 0.5, s);
        st.pos[k] = pos;
        st.e[k] = self.edge::<FORWARD>(pos);
        st.ok[k] = covered(c, nd);
        let at = load_attrs(c, nd, [0.0; 2]);
        st.nd[k] = at.nd;
        st.col[k] = at.col;
    }

    #[inline(always)]
    pub(super) fn put(&self, c: usize, col: u32, nd: [f32; 4], uv: [f32; 2], coord: f32) {
        let idx = self.spec.dst_base + c * self.spec.dst_stride;
        // SAFETY: c < n_out (callers clamp to it), so idx lies in the run `new` checked with
        // these K::AUX_OUT and TRACK; this line's destination texels belong to this call alone.
        unsafe { self.dst.put_unchecked::<TRACK>(idx, col, nd, uv, K::AUX_OUT.then_some(coord)) }
    }

    #[inline(always)]
    pub(super) fn splat(&self, p: &Sample) {
        let x = p.pos + 0.5;
        if x >= 0.0 && x < self.n {
            // 0 ≤ x < n_out ≤ i32::MAX: the cast truncates like the unsigned one.
            self.put(x as i32 as usize, p.col, p.nd, p.uv, p.i as f32 + 0.5);
        }
    }

    /// Whether `p → q` is filled (both covered, no tear, no fold).
    #[inline(always)]
    pub(super) fn joins<const FORWARD: bool>(&self, p: &Sample, q: &Sample) -> bool {
        if !(p.ok && q.ok && if FORWARD { q.pos > p.pos } else { q.pos < p.pos }) {
            return false;
        }
        let ds = (p.s - q.s).abs();
        if K::AUX_IN {
            let da = (p.a - q.a).abs();
            ds <= self.tear + self.tear_across * da.min(ADJACENT)
        } else {
            ds <= self.tear
        }
    }

    #[inline(always)]
    pub(super) fn fill<const FORWARD: bool>(&self, p: &Sample, q: &Sample) {
        // Centres in [x_p, x_q) going forward, (x_q, x_p] going backward, from the samples'
        // edges (clamped before rounding, so far-away samples cost nothing and index nothing).
        let (lo, hi) = if FORWARD { (p.e, q.e - 1) } else { (q.e + 1, p.e) };
        let (lo, hi) = (if lo < 0 { 0 } else { lo }, if hi > self.n_last { self.n_last } else { hi });
        if lo > hi {
            return;
        }
        let inv = 1.0 / (q.pos - p.pos);
        let (base, di) = (p.i as f32 + 0.5, q.i as f32 - p.i as f32);
        let dn: [f32; 4] = std::array::from_fn(|k| q.nd[k] - p.nd[k]);
        let duv = [q.uv[0] - p.uv[0], q.uv[1] - p.uv[1]];
        for c in lo..hi + 1 {
            let mut t = ((c as f32 - p.pos) * inv).clamp(0.0, 1.0);
            if EXACT {
                t = t * p.d / ((1.0 - t) * q.d + t * p.d);
            }
            let nd: [f32; 4] = std::array::from_fn(|k| p.nd[k] + t * dn[k]);
            let uv = if TRACK {
                [p.uv[0] + t * duv[0], p.uv[1] + t * duv[1]]
            } else {
                [0.0; 2]
            };
            // t ∈ [0, 1], so the weight is in [0, 256]. (Through i32: the same value, a
            // cheaper conversion.)
            let col = lerp_rgba(p.col, q.col, (t * 256.0 + 0.5) as i32 as u32);
            self.put(c as usize, col, nd, uv, base + t * di);
        }
    }

    /// One segment `p → q` of a sheet; returns whether it was filled.
    #[inline(always)]
    pub(super) fn segment<const FORWARD: bool>(&self, p: &Sample, p_joined: bool, q: &Sample) -> bool {
        let joined = self.joins::<FORWARD>(p, q);
        if p.ok && !(p_joined && joined) {
            self.splat(p);
        }
        if joined {
            self.fill::<FORWARD>(p, q);
        }
        joined
    }

    /// Walk staged samples `j = 0 .. cnt` (slot `lane + j·stride`, line index `i0 + j`) in the
    /// sheet's direction, after `tail` (held in slot `tslot`, where the new tail goes too).
    /// Samples are read from the stage where a segment uses them, not copied along.
    #[inline(always)]
    pub(super) fn walk<const FORWARD: bool>(
        &self,
        st: &mut Stage,
        (lane, stride): (usize, usize),
        i0: usize,
        cnt: usize,
        tail: &mut Option<Tail>,
        tslot: usize,
    ) {
        if cnt == 0 {
            return;
        }
        // Every slot read below is in bounds: checked once here, not per sample.
        assert!(
            lane + (cnt - 1) * stride < CAP && (CAP..SLOTS).contains(&tslot),
            "stage slot out of bounds"
        );
        let first = if FORWARD { 0 } else { cnt - 1 };
        let (mut ps, mut ip, mut pj, rest) = match *tail {
            Some(t) => (tslot, t.i, t.joined, cnt),
            None => (lane + first * stride, (i0 + first) as u32, false, cnt - 1),
        };
        let st_r = &*st;
        if FORWARD {
            for j in cnt - rest..cnt {
                let (qs, iq) = (lane + j * stride, (i0 + j) as u32);
                // SAFETY: ps and qs are slots checked above.
                pj = unsafe { self.segment::<true>(&st_r.get_unchecked(ps, ip), pj, &st_r.get_unchecked(qs, iq)) };
                (ps, ip) = (qs, iq);
            }
        } else {
            for j in (0..rest).rev() {
                let (qs, iq) = (lane + j * stride, (i0 + j) as u32);
                // SAFETY: as above.
                pj = unsafe { self.segment::<false>(&st_r.get_unchecked(ps, ip), pj, &st_r.get_unchecked(qs, iq)) };
                (ps, ip) = (qs, iq);
            }
        }
        if ps != tslot {
            st.copy(ps, tslot);
        }
        *tail = Some(Tail { i: ip, joined: pj });
    }

    /// Clear a row's destination before painting it. An intermediate image ([`PassKind::AUX_OUT`]) only
    /// needs its coverage cleared: the next pass reads nothing else of an uncovered texel.
    pub(super) fn clear(&self) {
        if self.spec.dst_stride == 1 {
            // SAFETY: as in `put`. (Columns are cleared by `warp_band`, band by band.)
            unsafe { self.dst.clear_run(self.spec.dst_base, self.spec.n_out, !K::AUX_OUT, false) }
        }
    }

    /// After both sheets (tails in lane `lane`'s slots): the segment straddling the
    /// epipole, and the sheets' last splats.
    pub(super) fn finish(&self, st: &Stage, lane: usize, before: Option<Tail>, after: Option<Tail>) {
        let (sb, sa) = tail_slots(lane);
        match (before, after) {
            (Some(b), Some(a)) => {
                let (p, mut q) = (st.get(sb, b.i), st.get(sa, a.i));
                // q ends the backward sheet; the straddle runs forward.
                q.e = self.edge::<true>(q.pos);
                self.segment::<true>(&p, b.joined, &q);
                // The straddle's half-open fill stops short of q's own texel.
                if q.ok {
                    self.splat(&q);
                }
            }
            (Some(t), None) | (None, Some(t)) => {
                let p = st.get(if before.is_some() { sb } else { sa }, t.i);
                if p.ok {
                    self.splat(&p);
                }
            }
            (None, None) => {}
        }
    }

    pub(super) fn run(&self, st: &mut Stage) {
        self.clear();
        let (n, m) = (self.spec.n_in, self.spec.split.min(self.spec.n_in));
        let (tb, ta) = tail_slots(0);
        let mut before = None;
        for from in (0..m).step_by(CAP) {
            let cnt = CAP.min(m - from);
            self.stage_line::<true>(st, from, cnt, (0, 1));
            self.walk::<true>(st, (0, 1), from, cnt, &mut before, tb);
        }
        let mut after = None;
        let mut hi = n;
        while hi > m {
            let lo = hi.saturating_sub(CAP).max(m);
            self.stage_line::<false>(st, lo, hi - lo, (0, 1));
            self.walk::<false>(st, (0, 1), lo, hi - lo, &mut after, ta);
            hi = lo;
        }
        self.finish(st, 0, before, after);
    }
}

/// Warp one line of `src` into `dst`, staging through `st`.
///
/// # Safety
/// No other thread touches the destination texels of this line while it runs.
pub(crate) unsafe fn warp_line<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    spec: LineSpec,
    st: &mut Stage,
) {
    debug_assert_eq!(K::AUX_IN, src.aux.is_some());
    debug_assert!(!K::AUX_OUT || dst.has_aux());
    Line::<P, EXACT, TRACK, K>::new(src, dst, pos, tears, spec).run(st)
}
