//! Four-lane SSE2 forms of the scalar helpers in [`super::texel`], lane for lane the same
//! IEEE operations (no fused multiply-add, NaN and signed zero handled as the scalar code
//! handles them), so vector and scalar staging give bit-identical samples. SSE2 is part of
//! the x86-64 baseline: no runtime detection is needed.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use super::line::{Line, PassKind};
use super::stage::{Stage, CAP};
use super::texel::RowCoverage;
use crate::map::{AxisMap, PosFn};

/// `mask ? a : b`, per lane.
#[inline(always)]
pub(crate) fn select(mask: __m128, a: __m128, b: __m128) -> __m128 {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe { _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)) }
}

/// All-ones where the lane is finite (`f32::is_finite`).
#[inline(always)]
pub(crate) fn finite(x: __m128) -> __m128 {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe {
        let bits = _mm_and_si128(_mm_castps_si128(x), _mm_set1_epi32(0x7fff_ffff));
        _mm_castsi128_ps(_mm_cmplt_epi32(bits, _mm_set1_epi32(0x7f80_0000)))
    }
}

/// `f32::clamp(x, lo, hi)`: `x < lo → lo`, then `x > hi → hi`; NaN and −0.0 pass unchanged.
#[inline(always)]
pub(crate) fn clamp(x: __m128, lo: __m128, hi: __m128) -> __m128 {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe {
        let x = select(_mm_cmplt_ps(x, lo), lo, x);
        select(_mm_cmpgt_ps(x, hi), hi, x)
    }
}

/// [`super::texel::floor_small`]: `t = x as i32 as f32` (NaN → 0), minus one where `t > x`.
/// For lanes within the i32 range or NaN (callers clamp first).
#[inline(always)]
pub(crate) fn floor_small(x: __m128) -> __m128 {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe {
        let t = _mm_cvtepi32_ps(_mm_cvttps_epi32(x));
        // `as i32` maps NaN to 0, where cvttps2dq gives i32::MIN.
        let t = _mm_and_ps(t, _mm_cmpord_ps(x, x));
        let gt = _mm_cmpgt_ps(t, x);
        select(gt, _mm_sub_ps(t, _mm_set1_ps(1.0)), t)
    }
}

/// [`super::texel::ceil_small`]: `−floor_small(−x)`.
#[inline(always)]
pub(crate) fn ceil_small(x: __m128) -> __m128 {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe {
        let sign = _mm_set1_ps(-0.0);
        _mm_xor_ps(floor_small(_mm_xor_ps(x, sign)), sign)
    }
}

/// Transpose four rows of four lanes.
#[inline(always)]
pub(crate) fn transpose(r: [__m128; 4]) -> [__m128; 4] {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe {
        let t0 = _mm_unpacklo_ps(r[0], r[1]);
        let t1 = _mm_unpacklo_ps(r[2], r[3]);
        let t2 = _mm_unpackhi_ps(r[0], r[1]);
        let t3 = _mm_unpackhi_ps(r[2], r[3]);
        [
            _mm_movelh_ps(t0, t1),
            _mm_movehl_ps(t1, t0),
            _mm_movelh_ps(t2, t3),
            _mm_movehl_ps(t3, t2),
        ]
    }
}

/// Store the four lanes of `v` at `p[k + j·ks]`.
///
/// # Safety
/// Those four elements are in bounds of `p`'s allocation.
#[inline(always)]
pub(crate) unsafe fn store4(p: *mut f32, (k, ks): (usize, usize), v: __m128) {
    // SAFETY: in bounds by the contract; SSE2 is baseline on x86-64.
    unsafe {
        if ks == 1 {
            _mm_storeu_ps(p.add(k), v);
        } else {
            let mut t = [0.0f32; 4];
            _mm_storeu_ps(t.as_mut_ptr(), v);
            for (j, x) in t.into_iter().enumerate() {
                *p.add(k + j * ks) = x;
            }
        }
    }
}

/// [`super::texel::blend3`]'s channels (before its coverage floor), four at a time:
/// `(v + 0.5) as u32` then `min(255)` per channel, as the scalar form.
#[inline(always)]
pub(crate) fn blend3_channels(c: [u32; 3], w: [f32; 3]) -> u32 {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe {
        let z = _mm_setzero_si128();
        let ch = |x: u32| _mm_cvtepi32_ps(_mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(x as i32), z), z));
        let v = _mm_add_ps(
            _mm_add_ps(_mm_mul_ps(ch(c[0]), _mm_set1_ps(w[0])), _mm_mul_ps(ch(c[1]), _mm_set1_ps(w[1]))),
            _mm_mul_ps(ch(c[2]), _mm_set1_ps(w[2])),
        );
        // `(v + 0.5) as u32` then `min(255)`, per channel: NaN and negatives go to 0
        // (maxps returns its second operand for NaN), the rest truncate, capped at 255.
        let v = _mm_min_ps(_mm_max_ps(_mm_add_ps(v, _mm_set1_ps(0.5)), _mm_setzero_ps()), _mm_set1_ps(255.0));
        let i = _mm_cvttps_epi32(v);
        _mm_cvtsi128_si32(_mm_packus_epi16(_mm_packs_epi32(i, z), z)) as u32
    }
}

/// `x as i32 as f32` for [`super::texel::floor_small`], without the saturating cast's
/// branches where the value is in range.
#[inline(always)]
pub(crate) fn trunc(x: f32) -> f32 {
    // cvttss2si gives i32::MIN for NaN and out-of-range values, where `as i32` gives 0 or
    // saturates: only then take the saturating cast (same value either way).
    // SAFETY: SSE is baseline on x86-64.
    let r = unsafe { _mm_cvttss_si32(_mm_set_ss(x)) };
    if r != i32::MIN {
        r as f32
    } else {
        x as i32 as f32
    }
}

/// [`super::texel::texel_box`] in one register: lanes `(x, y, x, y)`, minima in the first
/// two, maxima in the last two. `a.fmin(b)` is `b < a ? b : a`, which is `minps(b, a)`;
/// likewise for max.
#[inline(always)]
pub(crate) fn texel_box<const N: usize>(p: &[[f32; 2]; N], [cx0, cy0, cx1, cy1]: [f32; 4]) -> [f32; 4] {
    // SAFETY: SSE2 is baseline on x86-64.
    unsafe {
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
        let v = floor_small(_mm_min_ps(bound, v));
        let v = _mm_xor_ps(_mm_min_ps(_mm_xor_ps(_mm_setr_ps(cx0, cy0, cx1, cy1), sign), v), sign);
        let mut out = [0.0f32; 4];
        _mm_storeu_ps(out.as_mut_ptr(), v);
        out
    }
}

/// [`super::texel::row_coverage`] four texels at a time, the tail (under four) scalar.
#[inline]
pub(crate) fn row_coverage(c: &[[u8; 4]], nd: &[[f32; 4]]) -> Option<(u32, u32, f32, f32)> {
    let n = c.len().min(nd.len());
    let mut r = RowCoverage::NONE;
    let mut i0 = 0;
    // SAFETY: SSE2 is baseline on x86-64; loads of texels i0..i0 + 4 ≤ n.
    unsafe {
        let (mut vlo, mut vhi) = (_mm_set1_ps(f32::INFINITY), _mm_set1_ps(f32::NEG_INFINITY));
        let (zero, one) = (_mm_setzero_ps(), _mm_set1_ps(1.0));
        while i0 + 4 <= n {
            let p = nd.as_ptr().add(i0) as *const f32;
            let [_, _, _, w] = transpose([
                _mm_loadu_ps(p),
                _mm_loadu_ps(p.add(4)),
                _mm_loadu_ps(p.add(8)),
                _mm_loadu_ps(p.add(12)),
            ]);
            let col = _mm_loadu_si128(c.as_ptr().add(i0) as *const __m128i);
            let alpha0 = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_srli_epi32::<24>(col), _mm_setzero_si128()));
            let ok = _mm_andnot_ps(alpha0, finite(w));
            let bits = _mm_movemask_ps(ok) as u32;
            if bits != 0 {
                // Covered lanes have a finite depth: clean_depth is the clamp.
                let s = clamp(w, zero, one);
                vlo = _mm_min_ps(vlo, select(ok, s, _mm_set1_ps(f32::INFINITY)));
                vhi = _mm_max_ps(vhi, select(ok, s, _mm_set1_ps(f32::NEG_INFINITY)));
                r.first = r.first.min(i0 + bits.trailing_zeros() as usize);
                r.last = i0 + 31 - bits.leading_zeros() as usize;
            }
            i0 += 4;
        }
        let (mut l, mut h) = ([0.0f32; 4], [0.0f32; 4]);
        _mm_storeu_ps(l.as_mut_ptr(), vlo);
        _mm_storeu_ps(h.as_mut_ptr(), vhi);
        for k in 0..4 {
            r.lo = r.lo.min(l[k]);
            r.hi = r.hi.max(h[k]);
        }
    }
    r.scan(c, nd, i0..n);
    r.finish()
}

/// Ask the cache for `n` elements of `v` from `idx` (a hint only).
#[inline(always)]
pub(crate) fn prefetch<T>(v: &[T], idx: usize, n: usize) {
    let bytes = n * std::mem::size_of::<T>();
    let p = v.as_ptr().wrapping_add(idx) as *const i8;
    for off in (0..bytes).step_by(64) {
        // SAFETY: SSE is part of the x86-64 baseline, and a prefetch is a hint that
        // never faults whatever the address (`wrapping_add` keeps the arithmetic defined).
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(off)) };
    }
}

impl<'a, P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind> Line<'a, P, EXACT, TRACK, K> {
    /// [`Line::stage`] for the four consecutive source texels `idx .. idx + 4` into slots
    /// `k .. k + 4`, lane `j` being sample `i[j]` at texel coordinate `coord[j]` of line
    /// `line[j]`: the same arithmetic, four lanes at a time, through the direct map `map`.
    ///
    /// # Safety
    /// `k + 4 ≤ CAP`, and every `idx + j` is as for [`Line::stage`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(super) unsafe fn stage4<const FORWARD: bool>(
        &self,
        map: &AxisMap,
        st: &mut Stage,
        (k, ks): (usize, usize),
        idx: usize,
        i: [usize; 4],
        line: [usize; 4],
    ) {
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
            let [x, y, z, w] = transpose(rows);
            let (zero, one) = (_mm_setzero_ps(), _mm_set1_ps(1.0));
            let fin_w = finite(w);
            let s = select(fin_w, clamp(w, zero, one), one);
            store4(st.s.as_mut_ptr(), (k, ks), s);
            if EXACT {
                store4(st.d.as_mut_ptr(), (k, ks), _mm_add_ps(one, _mm_mul_ps(_mm_set1_ps(map.k3), s)));
            }
            if K::AUX_IN {
                if let Some(aux) = self.src.aux {
                    store4(st.a.as_mut_ptr(), (k, ks), _mm_loadu_ps(aux.as_ptr().add(idx)));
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
            store4(st.pos.as_mut_ptr(), (k, ks), pos);
            let x_e = clamp(pos, _mm_set1_ps(-2.0), _mm_set1_ps(self.n + 1.0));
            let e = if FORWARD { ceil_small(x_e) } else { floor_small(x_e) };
            store4(st.e.as_mut_ptr() as *mut f32, (k, ks), _mm_castsi128_ps(_mm_cvttps_epi32(e)));
            let col = _mm_loadu_si128(self.src.color.as_ptr().add(idx) as *const __m128i);
            store4(st.col.as_mut_ptr() as *mut f32, (k, ks), _mm_castsi128_ps(col));
            let alpha = _mm_srli_epi32::<24>(col);
            let ok = _mm_andnot_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(alpha, _mm_setzero_si128())), fin_w);
            let bits = _mm_movemask_ps(ok);
            for j in 0..4 {
                st.ok[k + j * ks] = bits >> j & 1 != 0;
            }
            // Attributes: a non-finite normal becomes the flat one; depth is the clean one.
            let fin_n = _mm_and_ps(_mm_and_ps(finite(x), finite(y)), finite(z));
            let out = transpose([select(fin_n, x, zero), select(fin_n, y, zero), select(fin_n, z, one), s]);
            for (j, v) in out.into_iter().enumerate() {
                _mm_storeu_ps(st.nd.as_mut_ptr().add(k + j * ks) as *mut f32, v);
            }
        }
    }
}
