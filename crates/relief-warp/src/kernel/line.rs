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

use std::sync::atomic::{AtomicBool, Ordering};

use super::texel::{ceil_small, clean_depth, covered, floor_small, lerp_rgba, load_attrs};
use crate::buffers::{SharedPlane, SrcPlane};

use crate::map::{AxisMap, PosFn};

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
    /// The line index of the first source texel at `src_base`: 0, or for a band reading a
    /// chunk of rows held alone (the fused passes' ring), the chunk's first row. The line's
    /// `n_in` texels from `src_base` are then indices `row0 .. row0 + n_in`.
    pub row0: usize,
}

/// Samples one [`Stage`] holds: a row stages up to this many of its samples at a time, a band
/// of the column pass [`BAND_ROWS`] rows of its [`BAND`] columns.
pub(super) const CAP: usize = 512;

static SCALAR_ONLY: AtomicBool = AtomicBool::new(false);

/// Use only the scalar kernels: no SSE2 staging, no AVX2 staging or lane walks (for tests
/// and profiling: the vector kernels must give the same bits). The SSE2 row scans that find
/// a row's coverage and a cell's bounds are not kernels and stay on. Not meant for callers.
#[doc(hidden)]
pub fn set_scalar_only(on: bool) {
    SCALAR_ONLY.store(on, Ordering::Relaxed);
}

/// Which vector kernels ran: see [`take_vector_kernels_ran`].
#[doc(hidden)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VectorKernelsRan {
    /// Four-lane SSE2 staging of samples ([`Line::stage4`]).
    pub sse2_staging: bool,
    /// Eight-lane AVX2 staging of a band's columns.
    pub avx2_staging: bool,
    /// Eight-lane AVX2 walks (a band's columns, or eight rows in lockstep).
    pub avx2_walk: bool,
}

static RAN_SSE2_STAGING: AtomicBool = AtomicBool::new(false);
static RAN_AVX2_STAGING: AtomicBool = AtomicBool::new(false);
static RAN_AVX2_WALK: AtomicBool = AtomicBool::new(false);

/// Which vector kernels ran (in any thread) since the last call, and forget it: for tests
/// that must show the vector path was taken. Not meant for callers.
#[doc(hidden)]
pub fn take_vector_kernels_ran() -> VectorKernelsRan {
    VectorKernelsRan {
        sse2_staging: RAN_SSE2_STAGING.swap(false, Ordering::Relaxed),
        avx2_staging: RAN_AVX2_STAGING.swap(false, Ordering::Relaxed),
        avx2_walk: RAN_AVX2_WALK.swap(false, Ordering::Relaxed),
    }
}

/// Record that a vector kernel ran: a load, and a store only the first time (no write to
/// the shared flag in the hot path once set).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
#[inline(always)]
fn mark(flag: &AtomicBool) {
    if !flag.load(Ordering::Relaxed) {
        flag.store(true, Ordering::Relaxed);
    }
}

/// Whether the four-lane SSE2 staging may run (SSE2 is baseline on x86-64): not disabled.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn staging4_enabled() -> bool {
    !SCALAR_ONLY.load(Ordering::Relaxed)
}

/// Whether the eight-lane walk may run: AVX2 present (detected once by std) and not disabled.
fn lanes_enabled() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && !SCALAR_ONLY.load(Ordering::Relaxed)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Columns swept together by [`warp_band`].
pub(crate) const BAND: usize = 32;

/// Rows of a band staged at a time.
const BAND_ROWS: usize = CAP / BAND;

/// Staged samples, a structure of arrays: position, edge, depth, coverage and the cleaned
/// attributes of each sample are computed in one branch-free loop over contiguous source
/// texels (a row, or one row of a band's columns), then the segment walk reads them.
/// Slots are written before they are read; `d`, `a` and `uv` only when the pass uses them.
/// Slots `CAP + lane` and `CAP + BAND + lane` hold the last sample of lane `lane`'s sheet
/// before and after the epipole (see [`Tail`]).
#[repr(C, align(64))]
pub(crate) struct Stage {
    pub(super) pos: [f32; SLOTS],
    pub(super) s: [f32; SLOTS],
    pub(super) d: [f32; SLOTS],
    pub(super) a: [f32; SLOTS],
    pub(super) e: [i32; SLOTS],
    pub(super) ok: [bool; SLOTS],
    pub(super) nd: [[f32; 4]; SLOTS],
    pub(super) col: [u32; SLOTS],
    pub(super) uv: [[f32; 2]; SLOTS],
}

pub(super) const SLOTS: usize = CAP + 2 * BAND;

impl Stage {
    pub(crate) fn new() -> Stage {
        Stage {
            pos: [0.0; SLOTS],
            s: [0.0; SLOTS],
            d: [1.0; SLOTS],
            a: [0.0; SLOTS],
            e: [0; SLOTS],
            ok: [false; SLOTS],
            nd: [[0.0; 4]; SLOTS],
            col: [0; SLOTS],
            uv: [[0.0; 2]; SLOTS],
        }
    }

    /// [`Stage::get`] without bounds checks.
    ///
    /// # Safety
    /// `k < SLOTS`.
    #[inline(always)]
    unsafe fn get_unchecked(&self, k: usize, i: u32) -> Sample {
        debug_assert!(k < SLOTS);
        // SAFETY: k < SLOTS, the length of every array.
        unsafe {
            Sample {
                i,
                pos: *self.pos.get_unchecked(k),
                s: *self.s.get_unchecked(k),
                d: *self.d.get_unchecked(k),
                a: *self.a.get_unchecked(k),
                e: *self.e.get_unchecked(k),
                ok: *self.ok.get_unchecked(k),
                nd: *self.nd.get_unchecked(k),
                col: *self.col.get_unchecked(k),
                uv: *self.uv.get_unchecked(k),
            }
        }
    }

    fn set(&mut self, k: usize, p: &Sample) {
        self.pos[k] = p.pos;
        self.s[k] = p.s;
        self.d[k] = p.d;
        self.a[k] = p.a;
        self.e[k] = p.e;
        self.ok[k] = p.ok;
        self.nd[k] = p.nd;
        self.col[k] = p.col;
        self.uv[k] = p.uv;
    }

    #[inline(always)]
    fn copy(&mut self, from: usize, to: usize) {
        self.pos[to] = self.pos[from];
        self.s[to] = self.s[from];
        self.d[to] = self.d[from];
        self.a[to] = self.a[from];
        self.e[to] = self.e[from];
        self.ok[to] = self.ok[from];
        self.nd[to] = self.nd[from];
        self.col[to] = self.col[from];
        self.uv[to] = self.uv[from];
    }

    #[inline(always)]
    fn get(&self, k: usize, i: u32) -> Sample {
        Sample {
            i,
            pos: self.pos[k],
            s: self.s[k],
            d: self.d[k],
            a: self.a[k],
            e: self.e[k],
            ok: self.ok[k],
            nd: self.nd[k],
            col: self.col[k],
            uv: self.uv[k],
        }
    }
}

/// One staged sample: line index `i` (texel centre `i + 0.5`), target position, depth `s`,
/// projective denominator `d` (exact inversion only), first-pass source coordinate `a`
/// (second pass only), coverage, and its cleaned channels.
#[derive(Clone, Copy)]
pub(super) struct Sample {
    i: u32,
    pos: f32,
    s: f32,
    d: f32,
    a: f32,
    /// The whole-texel edge of `pos` that bounds the segments at this sample: in a forward
    /// sheet `ceil(pos)`, in a backward one `floor(pos)`, of `pos` clamped to `[−2, n + 1]`.
    e: i32,
    ok: bool,
    nd: [f32; 4],
    col: u32,
    uv: [f32; 2],
}

/// The last sample of a sheet so far (kept in the lane's tail slot of the [`Stage`]): its
/// line index, and whether the segment into it was filled.
#[derive(Clone, Copy)]
pub(super) struct Tail {
    pub(super) i: u32,
    pub(super) joined: bool,
}

/// The tail slots of lane `lane`: before the epipole, after it.
pub(super) fn tail_slots(lane: usize) -> (usize, usize) {
    (CAP + lane, CAP + BAND + lane)
}

pub(super) struct Line<'a, P, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool> {
    pub(super) src: SrcPlane<'a>,
    pub(super) dst: SharedPlane<'a>,
    pub(super) pos: &'a P,
    pub(super) tear: f32,
    pub(super) tear_across: f32,
    pub(super) spec: LineSpec,
    /// `n_out` as a float, and the last target index.
    pub(super) n: f32,
    pub(super) n_last: i32,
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

    /// Stage sample `i` of a line (source texel `idx`; `line`: the line's index along the
    /// other axis, for implicit source coordinates) into slot `k`.
    ///
    /// # Safety
    /// `idx` is a source index of a line that [`Line::new`] checked with these parameters.
    #[inline(always)]
    unsafe fn stage<const FORWARD: bool>(&self, st: &mut Stage, k: usize, idx: usize, i: usize, line: usize) {
        // SAFETY: by the contract, `idx` is in bounds of every channel read here.
        let (c, nd) = unsafe { (*self.src.color.get_unchecked(idx), *self.src.nd.get_unchecked(idx)) };
        let s = clean_depth(nd[3]);
        st.s[k] = s;
        if EXACT {
            st.d[k] = self.pos.denom(s);
        }
        if AUX_IN {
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

    /// [`Line::stage`] for the four consecutive source texels `idx .. idx + 4` into slots
    /// `k .. k + 4`, lane `j` being sample `i[j]` at texel coordinate `coord[j]` of line
    /// `line[j]`: the same arithmetic, four lanes at a time, through the direct map `map`.
    ///
    /// # Safety
    /// `k + 4 ≤ CAP`, and every `idx + j` is as for [`Line::stage`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn stage4<const FORWARD: bool>(
        &self,
        map: &AxisMap,
        st: &mut Stage,
        (k, ks): (usize, usize),
        idx: usize,
        i: [usize; 4],
        line: [usize; 4],
    ) {
        use super::sse2 as sse;
        use std::arch::x86_64::*;
        debug_assert!(k + 3 * ks < CAP && ks > 0);
        // SAFETY: loads of texels idx..idx + 4 and stores to slots k..k + 4, in bounds by the
        // contract; SSE2 is baseline on x86-64.
        unsafe {
            let ndp = self.src.nd.as_ptr().add(idx) as *const f32;
            let rows = [
                _mm_loadu_ps(ndp),
                _mm_loadu_ps(ndp.add(4)),
                _mm_loadu_ps(ndp.add(8)),
                _mm_loadu_ps(ndp.add(12)),
            ];
            let [x, y, z, w] = sse::transpose(rows);
            let (zero, one) = (_mm_setzero_ps(), _mm_set1_ps(1.0));
            let fin_w = sse::finite(w);
            let s = sse::select(fin_w, sse::clamp(w, zero, one), one);
            sse::store4(st.s.as_mut_ptr(), (k, ks), s);
            if EXACT {
                sse::store4(st.d.as_mut_ptr(), (k, ks), _mm_add_ps(one, _mm_mul_ps(_mm_set1_ps(map.k3), s)));
            }
            if AUX_IN {
                if let Some(aux) = self.src.aux {
                    sse::store4(st.a.as_mut_ptr(), (k, ks), _mm_loadu_ps(aux.as_ptr().add(idx)));
                }
            }
            let fi = i.map(|i| i as u32 as f32);
            if TRACK {
                for j in 0..4 {
                    st.uv[k + j * ks] = match self.src.uv {
                        Some(uv) => *uv.get_unchecked(idx + j),
                        None if self.spec.along_u => [fi[j] + 0.5, line[j] as f32 + 0.5],
                        None => [line[j] as f32 + 0.5, fi[j] + 0.5],
                    };
                }
            }
            // (coord + k·s)·(scale/(1 + k3·s)) − offset, as `AxisMap::pos`.
            let coord = _mm_add_ps(_mm_setr_ps(fi[0], fi[1], fi[2], fi[3]), _mm_set1_ps(0.5));
            let num = _mm_add_ps(coord, _mm_mul_ps(_mm_set1_ps(map.k), s));
            let den = _mm_div_ps(_mm_set1_ps(map.scale), _mm_add_ps(one, _mm_mul_ps(_mm_set1_ps(map.k3), s)));
            let pos = _mm_sub_ps(_mm_mul_ps(num, den), _mm_set1_ps(map.offset));
            sse::store4(st.pos.as_mut_ptr(), (k, ks), pos);
            let x_e = sse::clamp(pos, _mm_set1_ps(-2.0), _mm_set1_ps(self.n + 1.0));
            let e = if FORWARD { sse::ceil_small(x_e) } else { sse::floor_small(x_e) };
            sse::store4(st.e.as_mut_ptr() as *mut f32, (k, ks), _mm_castsi128_ps(_mm_cvttps_epi32(e)));
            let col = _mm_loadu_si128(self.src.color.as_ptr().add(idx) as *const __m128i);
            sse::store4(st.col.as_mut_ptr() as *mut f32, (k, ks), _mm_castsi128_ps(col));
            let alpha = _mm_srli_epi32::<24>(col);
            let ok = _mm_andnot_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(alpha, _mm_setzero_si128())), fin_w);
            let bits = _mm_movemask_ps(ok);
            for j in 0..4 {
                st.ok[k + j * ks] = bits >> j & 1 != 0;
            }
            // Attributes: a non-finite normal becomes the flat one; depth is the clean one.
            let fin_n = _mm_and_ps(_mm_and_ps(sse::finite(x), sse::finite(y)), sse::finite(z));
            let out = sse::transpose([
                sse::select(fin_n, x, zero),
                sse::select(fin_n, y, zero),
                sse::select(fin_n, z, one),
                s,
            ]);
            for (j, v) in out.into_iter().enumerate() {
                _mm_storeu_ps(st.nd.as_mut_ptr().add(k + j * ks) as *mut f32, v);
            }
        }
    }

    /// Stage samples `i0 .. i0 + cnt` of this line into slots `slot0 + j·ks`, `j < cnt`.
    #[inline(always)]
    fn stage_line<const FORWARD: bool>(&self, st: &mut Stage, i0: usize, cnt: usize, (slot0, ks): (usize, usize)) {
        let cnt = cnt.min(self.spec.n_in.saturating_sub(i0));
        assert!(ks > 0 && (cnt == 0 || slot0 + (cnt - 1) * ks < CAP), "stage slots out of bounds");
        let mut j0 = 0;
        #[cfg(target_arch = "x86_64")]
        if let (Some(map), 1, true) = (self.pos.direct(), self.spec.src_stride, staging4_enabled()) {
            if cnt >= 4 {
                mark(&RAN_SSE2_STAGING);
            }
            while j0 + 4 <= cnt {
                let i = i0 + j0;
                let line = [self.spec.line; 4];
                // SAFETY: slots below CAP (checked above); samples i..i + 4 < n_in are texels of
                // this line, consecutive in the source (stride 1).
                unsafe {
                    self.stage4::<FORWARD>(
                        map,
                        st,
                        (slot0 + j0 * ks, ks),
                        self.spec.src_base + i,
                        [i, i + 1, i + 2, i + 3],
                        line,
                    )
                };
                j0 += 4;
            }
        }
        for j in j0..cnt {
            let i = i0 + j;
            // SAFETY: i < n_in, a texel of this line.
            unsafe { self.stage::<FORWARD>(st, slot0 + j * ks, self.spec.src_base + i * self.spec.src_stride, i, self.spec.line) }
        }
    }

    /// Stage rows `lo .. lo + cnt` of the `cols` neighbouring columns starting at `first` (a
    /// band, this line the first of them): slot `r·BAND + k` for row `lo + r`, column k.
    #[inline(always)]
    fn stage_band<const FORWARD: bool>(&self, st: &mut Stage, first: &LineSpec, lo: usize, cnt: usize, cols: usize) {
        let (cnt, cols) = (cnt.min(BAND_ROWS).min((first.row0 + first.n_in).saturating_sub(lo)), cols.min(BAND));
        assert!(lo >= first.row0, "band rows before the staged source");
        let wide = lanes_enabled();
        #[cfg(target_arch = "x86_64")]
        let staging4 = staging4_enabled();
        #[cfg(target_arch = "x86_64")]
        if self.pos.direct().is_some() && cnt > 0 {
            if wide && cols >= 8 {
                mark(&RAN_AVX2_STAGING);
            }
            // The columns the eight-lane staging leaves.
            let rest = if wide { cols % 8 } else { cols };
            if staging4 && rest >= 4 {
                mark(&RAN_SSE2_STAGING);
            }
        }
        for r in 0..cnt {
            let i = lo + r;
            let base = first.src_base + (i - first.row0) * first.src_stride;
            let mut k0 = 0;
            #[cfg(target_arch = "x86_64")]
            if let Some(map) = self.pos.direct() {
                if wide {
                    while k0 + 8 <= cols {
                        // SAFETY: AVX2 was detected; slots r·BAND + k0 + 8 ≤ CAP; texels base +
                        // k0.. are texel i of columns k0..k0 + 8 of the band (as below).
                        unsafe { self.stage8::<FORWARD>(map, st, r * BAND + k0, base + k0, i, first.line + k0) };
                        k0 += 8;
                    }
                }
                while staging4 && k0 + 4 <= cols {
                    let l = first.line + k0;
                    // SAFETY: slots r·BAND + k0 + 4 ≤ CAP; texels base + k0.. are texel i of
                    // columns k0..k0 + 4 of the band (as below).
                    unsafe { self.stage4::<FORWARD>(map, st, (r * BAND + k0, 1), base + k0, [i; 4], [l, l + 1, l + 2, l + 3]) };
                    k0 += 4;
                }
            }
            for k in k0..cols {
                // SAFETY: row0 ≤ i < row0 + n_in, so `base + k` is texel i of column k of
                // the band, which `Band::new` checked with `Line::new`.
                unsafe { self.stage::<FORWARD>(st, r * BAND + k, base + k, i, first.line + k) }
            }
        }
    }

    #[inline(always)]
    pub(super) fn put(&self, c: usize, col: u32, nd: [f32; 4], uv: [f32; 2], coord: f32) {
        let idx = self.spec.dst_base + c * self.spec.dst_stride;
        // SAFETY: c < n_out (callers clamp to it), so idx lies in the run `new` checked with
        // these AUX_OUT/TRACK; this line's destination texels belong to this call alone.
        unsafe { self.dst.put_unchecked::<TRACK>(idx, col, nd, uv, AUX_OUT.then_some(coord)) }
    }

    #[inline(always)]
    fn splat(&self, p: &Sample) {
        let x = p.pos + 0.5;
        if x >= 0.0 && x < self.n {
            // 0 ≤ x < n_out ≤ i32::MAX: the cast truncates like the unsigned one.
            self.put(x as i32 as usize, p.col, p.nd, p.uv, p.i as f32 + 0.5);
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
    fn fill<const FORWARD: bool>(&self, p: &Sample, q: &Sample) {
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
    fn segment<const FORWARD: bool>(&self, p: &Sample, p_joined: bool, q: &Sample) -> bool {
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
    fn walk<const FORWARD: bool>(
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

    /// Clear a row's destination before painting it. An intermediate image (`AUX_OUT`) only
    /// needs its coverage cleared: the next pass reads nothing else of an uncovered texel.
    fn clear(&self) {
        if self.spec.dst_stride == 1 {
            // SAFETY: as in `put`. (Columns are cleared by `warp_band`, band by band.)
            unsafe { self.dst.clear_run(self.spec.dst_base, self.spec.n_out, !AUX_OUT, false) }
        }
    }

    /// After both sheets (tails in lane `lane`'s slots): the segment straddling the
    /// epipole, and the sheets' last splats.
    fn finish(&self, st: &Stage, lane: usize, before: Option<Tail>, after: Option<Tail>) {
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

    fn run(&self, st: &mut Stage) {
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

/// Up to [`BAND`] neighbouring columns warped in lockstep, [`BAND_ROWS`] rows at a time: one
/// row of the band is contiguous in memory, so staging runs over it as over a row, and the
/// rows a step touches stay in cache from column to column. Same result as warping each line
/// alone (each line's own order is unchanged, and lines write disjoint texels).
pub(super) struct Band<'a, P, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool> {
    pub(super) lines: [Option<Line<'a, P, EXACT, TRACK, AUX_IN, AUX_OUT>>; BAND],
    pub(super) first: LineSpec,
    pub(super) cols: usize,
    /// The eight-lane walk is available (AVX2).
    pub(super) lanes: bool,
}

impl<'a, P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>
    Band<'a, P, EXACT, TRACK, AUX_IN, AUX_OUT>
{
    fn new(src: SrcPlane<'a>, dst: SharedPlane<'a>, pos: &'a P, tears: (f32, f32), specs: &[LineSpec]) -> Option<Self> {
        let specs = &specs[..specs.len().min(BAND)];
        let first = *specs.first()?;
        assert!(
            specs.iter().enumerate().all(|(k, s)| s.n_in == first.n_in
                && s.split == first.split
                && s.src_stride == first.src_stride
                && s.src_base == first.src_base + k
                && s.line == first.line + k
                && s.along_u == first.along_u
                && s.row0 == first.row0
                && s.n_out == first.n_out
                && s.dst_stride == first.dst_stride
                && s.dst_base == first.dst_base + k),
            "band lines are not neighbouring columns of one length and split"
        );
        let mut lines = [const { None }; BAND];
        for (l, spec) in lines.iter_mut().zip(specs) {
            *l = Some(Line::new(src, dst, pos, tears, *spec));
        }
        Some(Band {
            lines,
            first,
            cols: specs.len(),
            lanes: lanes_enabled(),
        })
    }

    fn lines(&self) -> impl Iterator<Item = &Line<'a, P, EXACT, TRACK, AUX_IN, AUX_OUT>> {
        self.lines[..self.cols].iter().flatten()
    }

    /// Clear the band's destination columns, row by row: in the band's task, so the clear
    /// runs on every core and the texels are still cached when painted. As for rows, an
    /// intermediate image only needs its coverage cleared.
    fn clear(&self) {
        let (f, lead) = (&self.first, self.lines().next());
        if let (Some(lead), true) = (lead, f.dst_stride != 1) {
            for y in 0..f.n_out {
                // SAFETY: texel y of the band's columns, neighbours in the destination row;
                // this band alone writes them (`clear_run` checks the bounds).
                unsafe {
                    lead.dst
                        .clear_run(f.dst_base + y * f.dst_stride, self.cols, !AUX_OUT, !AUX_OUT && TRACK)
                }
            }
        }
    }

    /// Paint rows `lo .. hi` of every column (a sheet's rows, or a chunk of them), in the
    /// sheet's order, after the sheets' `tails` (whose samples are in the stage's tail slots).
    fn advance<const FORWARD: bool>(&self, st: &mut Stage, (lo, hi): (usize, usize), tails: &mut [Option<Tail>; BAND]) {
        let (f, cols) = (&self.first, self.cols);
        let Some(lead) = self.lines().next() else { return };
        let tail_slot = |k: usize| if FORWARD { tail_slots(k).0 } else { tail_slots(k).1 };
        if FORWARD {
            for from in (lo..hi).step_by(BAND_ROWS) {
                let cnt = BAND_ROWS.min(hi - from);
                prefetch_rows(f, lead.src, (from + cnt - f.row0)..((from + 2 * cnt).min(hi) - f.row0), cols);
                lead.stage_band::<true>(st, f, from, cnt, cols);
                let k0 = self.walk_lanes::<true>(st, from, cnt, tails);
                for (k, (line, t)) in self.lines().zip(tails.iter_mut()).enumerate().skip(k0) {
                    line.walk::<true>(st, (k, BAND), from, cnt, t, tail_slot(k));
                }
            }
        } else {
            let mut top = hi;
            while top > lo {
                let from = top.saturating_sub(BAND_ROWS).max(lo);
                let next = from.saturating_sub(BAND_ROWS).max(lo);
                prefetch_rows(f, lead.src, next.saturating_sub(f.row0)..from.saturating_sub(f.row0), cols);
                lead.stage_band::<false>(st, f, from, top - from, cols);
                let k0 = self.walk_lanes::<false>(st, from, top - from, tails);
                for (k, (line, t)) in self.lines().zip(tails.iter_mut()).enumerate().skip(k0) {
                    line.walk::<false>(st, (k, BAND), from, top - from, t, tail_slot(k));
                }
                top = from;
            }
        }
    }

    /// Walk the staged rows `i0 .. i0 + cnt` eight columns at a time where the lane walk
    /// applies (AVX2 present; painting the target: no tracking, no auxiliary output);
    /// returns how many leading columns it walked (the rest take the scalar walk).
    #[inline(always)]
    fn walk_lanes<const FORWARD: bool>(&self, st: &mut Stage, i0: usize, cnt: usize, tails: &mut [Option<Tail>; BAND]) -> usize {
        #[cfg(target_arch = "x86_64")]
        if !TRACK && !AUX_OUT && self.lanes {
            // SAFETY: with TRACK and AUX_OUT false this is the same type.
            let me = unsafe { &*(self as *const Self as *const Band<'a, P, EXACT, false, AUX_IN, false>) };
            let groups = self.cols / 8;
            if groups > 0 {
                mark(&RAN_AVX2_WALK);
            }
            for g in 0..groups {
                // SAFETY: AVX2 was detected (`self.lanes`).
                unsafe { me.walk_columns8::<FORWARD>(st, 8 * g, i0, cnt.min(BAND_ROWS), tails) };
            }
            return 8 * groups;
        }
        let _ = (st, i0, cnt, tails);
        0
    }

    fn finish(&self, st: &Stage, before: &[Option<Tail>; BAND], after: &[Option<Tail>; BAND]) {
        for (k, line) in self.lines().enumerate() {
            line.finish(st, k, before[k], after[k]);
        }
    }
}

/// Warp up to [`BAND`] neighbouring columns (see [`Band`]), all rows.
///
/// # Safety
/// No other thread touches the destination texels of these lines while it runs.
pub(crate) unsafe fn warp_band<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec],
    st: &mut Stage,
) {
    let Some(band) = Band::<P, EXACT, TRACK, AUX_IN, AUX_OUT>::new(src, dst, pos, tears, specs) else {
        return;
    };
    let f = band.first;
    let (n, m) = (f.row0 + f.n_in, (f.row0 + f.split).min(f.row0 + f.n_in));
    band.clear();
    let mut before = [None; BAND];
    let mut after = [None; BAND];
    band.advance::<true>(st, (f.row0, m), &mut before);
    band.advance::<false>(st, (m, n), &mut after);
    band.finish(st, &before, &after);
}

/// One column of a fused vertical pass between chunks: each sheet's tail and its sample.
#[derive(Clone, Copy)]
pub(crate) struct ColumnState {
    before: Option<(Tail, Sample)>,
    after: Option<(Tail, Sample)>,
}

impl std::fmt::Debug for ColumnState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ColumnState")
            .field("before", &self.before.is_some())
            .field("after", &self.after.is_some())
            .finish()
    }
}

impl ColumnState {
    pub(crate) const NEW: ColumnState = ColumnState { before: None, after: None };
}

/// Advance up to [`BAND`] neighbouring columns by rows `lo .. hi` of one sheet (`forward`:
/// before the epipole, ascending; else descending), read from `src`, which holds just those
/// rows (`specs[k].row0 == lo`, `n_in == hi − lo`). `states` carries each column from chunk to
/// chunk; `first`: the band's first chunk, which clears its destination columns.
///
/// # Safety
/// No other thread touches the destination texels of these lines while it runs.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn band_chunk<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec],
    forward: bool,
    (states, first): (&mut [ColumnState], bool),
    st: &mut Stage,
) {
    let Some(band) = Band::<P, EXACT, TRACK, AUX_IN, AUX_OUT>::new(src, dst, pos, tears, specs) else {
        return;
    };
    if first {
        band.clear();
    }
    let f = band.first;
    let mut tails = [None; BAND];
    for (k, cs) in states.iter().take(band.cols).enumerate() {
        let held = if forward { cs.before } else { cs.after };
        if let Some((t, p)) = held {
            tails[k] = Some(t);
            st.set(if forward { tail_slots(k).0 } else { tail_slots(k).1 }, &p);
        }
    }
    let rows = (f.row0, f.row0 + f.n_in);
    if forward {
        band.advance::<true>(st, rows, &mut tails);
    } else {
        band.advance::<false>(st, rows, &mut tails);
    }
    for (k, cs) in states.iter_mut().take(band.cols).enumerate() {
        if let Some(t) = tails[k] {
            let slot = if forward { tail_slots(k).0 } else { tail_slots(k).1 };
            let held = Some((t, st.get(slot, t.i)));
            if forward {
                cs.before = held;
            } else {
                cs.after = held;
            }
        }
    }
}

/// The end of a fused vertical pass for up to [`BAND`] columns: each column's segment across
/// the epipole and the sheets' last splats (as [`warp_band`] ends).
///
/// # Safety
/// As for [`band_chunk`].
pub(crate) unsafe fn band_finish<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec],
    states: &[ColumnState],
    st: &mut Stage,
) {
    let Some(band) = Band::<P, EXACT, TRACK, AUX_IN, AUX_OUT>::new(src, dst, pos, tears, specs) else {
        return;
    };
    let (mut before, mut after) = ([None; BAND], [None; BAND]);
    for (k, cs) in states.iter().take(band.cols).enumerate() {
        if let Some((t, p)) = cs.before {
            before[k] = Some(t);
            st.set(tail_slots(k).0, &p);
        }
        if let Some((t, p)) = cs.after {
            after[k] = Some(t);
            st.set(tail_slots(k).1, &p);
        }
    }
    band.finish(st, &before, &after);
}

/// Ask the cache for the staged rows `rows` (counted from `first.row0`) of a band of `cols`
/// lines starting with `first` (a hint only: the column pass reads an image larger than L2
/// across rows, which the hardware prefetcher does not follow).
#[inline(always)]
fn prefetch_rows(first: &LineSpec, src: SrcPlane<'_>, rows: std::ops::Range<usize>, cols: usize) {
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

/// Warp eight lines of `src` into `dst` (rows of one length and split), as eight
/// [`warp_line`] calls would: in lockstep, one lane per line, where the lane walk applies
/// (AVX2, no tracking), else one after the other.
///
/// # Safety
/// No other thread touches the destination texels of these lines while it runs.
pub(crate) unsafe fn warp_lines8<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec; 8],
    st: &mut Stage,
) {
    let s0 = specs[0];
    let same = specs
        .iter()
        .all(|s| s.n_in == s0.n_in && s.split == s0.split && s.n_out == s0.n_out && s.dst_stride == s0.dst_stride);
    #[cfg(target_arch = "x86_64")]
    if !TRACK && same && lanes_enabled() {
        let lines: [Line<P, EXACT, TRACK, AUX_IN, AUX_OUT>; 8] = std::array::from_fn(|l| Line::new(src, dst, pos, tears, specs[l]));
        // SAFETY: with TRACK false this is the same type.
        let lanes: [&Line<P, EXACT, false, AUX_IN, AUX_OUT>; 8] = std::array::from_fn(|l| unsafe {
            &*(&lines[l] as *const Line<P, EXACT, TRACK, AUX_IN, AUX_OUT> as *const Line<P, EXACT, false, AUX_IN, AUX_OUT>)
        });
        mark(&RAN_AVX2_WALK);
        for line in &lines {
            line.clear();
        }
        let (n, m) = (s0.n_in, s0.split.min(s0.n_in));
        let per = CAP / 8;
        let (mut before, mut after) = ([None; 8], [None; 8]);
        for from in (0..m).step_by(per) {
            let cnt = per.min(m - from);
            for (l, line) in lines.iter().enumerate() {
                line.stage_line::<true>(st, from, cnt, (l, 8));
            }
            // SAFETY: AVX2 was detected.
            unsafe { super::avx2::walk8::<P, true, EXACT, AUX_IN, AUX_OUT>(&lanes, st, (0, 8), tail_slots(0).0, from, cnt, &mut before) };
        }
        let mut hi = n;
        while hi > m {
            let lo = hi.saturating_sub(per).max(m);
            for (l, line) in lines.iter().enumerate() {
                line.stage_line::<false>(st, lo, hi - lo, (l, 8));
            }
            // SAFETY: as above.
            unsafe { super::avx2::walk8::<P, false, EXACT, AUX_IN, AUX_OUT>(&lanes, st, (0, 8), tail_slots(0).1, lo, hi - lo, &mut after) };
            hi = lo;
        }
        for (l, line) in lines.iter().enumerate() {
            line.finish(st, l, before[l], after[l]);
        }
        return;
    }
    let _ = same;
    for spec in specs {
        // SAFETY: by the contract, for each line.
        unsafe { warp_line::<P, EXACT, TRACK, AUX_IN, AUX_OUT>(src, dst, pos, tears, *spec, st) }
    }
}

/// Warp one line of `src` into `dst`, staging through `st`.
///
/// # Safety
/// No other thread touches the destination texels of this line while it runs.
pub(crate) unsafe fn warp_line<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    spec: LineSpec,
    st: &mut Stage,
) {
    debug_assert_eq!(AUX_IN, src.aux.is_some());
    debug_assert!(!AUX_OUT || dst.has_aux());
    Line::<P, EXACT, TRACK, AUX_IN, AUX_OUT>::new(src, dst, pos, tears, spec).run(st)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::buffers::Plane;

    /// Every field of a staged sample, bit for bit (NaN-safe equality).
    #[allow(clippy::type_complexity)]
    fn sample_bits(s: &Sample) -> (u32, u32, u32, u32, i32, bool, [u32; 4], u32, [u32; 2]) {
        (
            s.pos.to_bits(),
            s.s.to_bits(),
            s.d.to_bits(),
            s.a.to_bits(),
            s.e,
            s.ok,
            s.nd.map(f32::to_bits),
            s.col,
            s.uv.map(f32::to_bits),
        )
    }

    /// The vector staging gives the scalar staging's samples bit for bit, on garbage too
    /// (NaN, ±∞, −0, out-of-range depths, non-finite normals, empty texels).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_staging_matches_scalar() {
        let vals = [
            0.0,
            -0.0,
            0.25,
            1.0,
            1.5,
            -3.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            1e-40,
            0.999_999_9,
            7e37,
            -7e37,
        ];
        let n = 64;
        let mut color = Vec::new();
        let mut nd = Vec::new();
        let mut aux = Vec::new();
        for k in 0..n {
            let v = |j: usize| vals[(k * 7 + j * 5) % vals.len()];
            nd.push([v(0), v(1), v(2), v(3)]);
            color.push([k as u8, 3, 200, [0, 255, 1, 128][k % 4]]);
            aux.push(v(4));
        }
        let src = SrcPlane {
            w: n,
            h: 1,
            color: &color,
            nd: &nd,
            uv: None,
            aux: Some(&aux),
        };
        let mut dst = Plane::default();
        dst.resize_intermediate(100, 1, true);
        let maps = [
            AxisMap {
                k: 0.7,
                k3: 0.05,
                scale: 1.0,
                offset: -3.5,
            },
            AxisMap {
                k: -40.0,
                k3: 2.0,
                scale: 0.5,
                offset: 12.25,
            },
            AxisMap {
                k: 1e30,
                k3: 1e30,
                scale: 1e30,
                offset: 0.5,
            },
        ];
        for map in maps {
            let spec = LineSpec {
                src_base: 0,
                src_stride: 1,
                n_in: n,
                dst_base: 0,
                dst_stride: 1,
                n_out: 100,
                split: 0,
                line: 3,
                along_u: true,
                row0: 0,
            };
            let line = Line::<AxisMap, true, true, true, true>::new(src, dst.shared(), &map, (0.1, 0.1), spec);
            for forward in [false, true] {
                let (mut a, mut b) = (Stage::new(), Stage::new());
                for k in 0..n {
                    // SAFETY: k < n_in, a texel of the line.
                    unsafe {
                        if forward {
                            line.stage::<true>(&mut a, k, k, k, 3);
                        } else {
                            line.stage::<false>(&mut a, k, k, k, 3);
                        }
                    }
                }
                for k in (0..n).step_by(4) {
                    let i = [k, k + 1, k + 2, k + 3];
                    // SAFETY: slots and texels k..k + 4 ≤ n ≤ CAP.
                    unsafe {
                        if forward {
                            line.stage4::<true>(&map, &mut b, (k, 1), k, i, [3; 4]);
                        } else {
                            line.stage4::<false>(&map, &mut b, (k, 1), k, i, [3; 4]);
                        }
                    }
                }
                if lanes_enabled() {
                    // Eight columns of a band: one sample index, eight lines.
                    let (mut c8, mut s8) = (Stage::new(), Stage::new());
                    for k in (0..n).step_by(8) {
                        for j in 0..8 {
                            // SAFETY: texels k + j < n of the line.
                            unsafe {
                                if forward {
                                    line.stage::<true>(&mut s8, k + j, k + j, 5, 3 + j);
                                } else {
                                    line.stage::<false>(&mut s8, k + j, k + j, 5, 3 + j);
                                }
                            }
                        }
                        // SAFETY: AVX2 detected; slots and texels k..k + 8 ≤ n ≤ CAP.
                        unsafe {
                            if forward {
                                line.stage8::<true>(&map, &mut c8, k, k, 5, 3);
                            } else {
                                line.stage8::<false>(&map, &mut c8, k, k, 5, 3);
                            }
                        }
                    }
                    for k in 0..n {
                        assert_eq!(
                            sample_bits(&s8.get(k, 5)),
                            sample_bits(&c8.get(k, 5)),
                            "stage8 texel {k}, forward {forward}"
                        );
                    }
                }
                for k in 0..n {
                    let (p, q) = (a.get(k, k as u32), b.get(k, k as u32));
                    assert_eq!(
                        sample_bits(&p),
                        sample_bits(&q),
                        "texel {k}, {:?}, {:?}, forward {forward}",
                        nd[k],
                        color[k]
                    );
                }
            }
        }
    }
}
