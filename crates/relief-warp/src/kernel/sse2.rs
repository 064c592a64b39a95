//! Four-lane SSE2 forms of the scalar helpers in [`super::texel`], lane for lane the same
//! IEEE operations (no fused multiply-add, NaN and signed zero handled as the scalar code
//! handles them), so vector and scalar staging give bit-identical samples. SSE2 is part of
//! the x86-64 baseline: no runtime detection is needed.

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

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
