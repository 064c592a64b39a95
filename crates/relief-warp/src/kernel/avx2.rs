//! The segment walk of eight neighbouring columns of a band at once (AVX2, detected at run
//! time), for the vertical pass into the target (no source tracking, no auxiliary output):
//! lane `k` is column `k0 + k`, and every lane takes the same decisions, in the same order,
//! with the same IEEE operations as the scalar walk ([`Line::walk`]) of its column: the
//! joins test, the splat, then the fill of each texel of the segment, lerped and written
//! for the lanes that have it. Columns write disjoint texels, so only each lane's own order
//! matters; the result is bit-identical to the scalar walk.

use std::arch::x86_64::*;

use super::line::{Line, PassKind, ADJACENT};
use super::stage::{Stage, Tail, CAP, SLOTS};
use crate::map::PosFn;

/// Eight samples, one per lane, structure of arrays.
#[derive(Clone, Copy)]
struct Lanes {
    pos: __m256,
    s: __m256,
    d: __m256,
    a: __m256,
    e: __m256i,
    ok: __m256,
    n: [__m256; 4],
    col: __m256i,
}

/// Load slots `k .. k + 8` of the stage.
///
/// # Safety
/// AVX2 is available and `k + 8 ≤ SLOTS`.
#[target_feature(enable = "avx2")]
unsafe fn load(st: &Stage, k: usize, exact: bool, aux: bool) -> Lanes {
    // SAFETY: slots k..k + 8 are in bounds by the contract.
    unsafe {
        let f = |a: &[f32]| _mm256_loadu_ps(a.as_ptr().add(k));
        let ok8 = std::ptr::read_unaligned(st.ok.as_ptr().add(k) as *const u64);
        let ok = _mm256_castsi256_ps(_mm256_cmpgt_epi32(
            _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(ok8 as i64)),
            _mm256_setzero_si256(),
        ));
        let n = soa(st.nd.as_ptr().add(k));
        Lanes {
            pos: f(&st.pos),
            s: f(&st.s),
            d: if exact { f(&st.d) } else { _mm256_set1_ps(1.0) },
            a: if aux { f(&st.a) } else { _mm256_setzero_ps() },
            e: _mm256_loadu_si256(st.e.as_ptr().add(k) as *const __m256i),
            ok,
            n,
            col: _mm256_loadu_si256(st.col.as_ptr().add(k) as *const __m256i),
        }
    }
}

/// Store eight samples to slots `k .. k + 8` (a tail).
///
/// # Safety
/// AVX2 is available and `k + 8 ≤ SLOTS`.
#[target_feature(enable = "avx2")]
unsafe fn store(st: &mut Stage, k: usize, p: &Lanes, exact: bool, aux: bool) {
    // SAFETY: slots k..k + 8 are in bounds by the contract.
    unsafe {
        _mm256_storeu_ps(st.pos.as_mut_ptr().add(k), p.pos);
        _mm256_storeu_ps(st.s.as_mut_ptr().add(k), p.s);
        if exact {
            _mm256_storeu_ps(st.d.as_mut_ptr().add(k), p.d);
        }
        if aux {
            _mm256_storeu_ps(st.a.as_mut_ptr().add(k), p.a);
        }
        _mm256_storeu_si256(st.e.as_mut_ptr().add(k) as *mut __m256i, p.e);
        _mm256_storeu_si256(st.col.as_mut_ptr().add(k) as *mut __m256i, p.col);
        let bits = _mm256_movemask_ps(p.ok);
        for j in 0..8 {
            st.ok[k + j] = bits >> j & 1 != 0;
        }
        let nd = aos(&p.n);
        for (j, v) in nd.iter().enumerate() {
            st.nd[k + j] = *v;
        }
    }
}

/// Eight texels of four channels at `p` to four lanes-of-eight channels (the inverse of
/// [`aos`]).
///
/// # Safety
/// `p..p + 8` is readable.
#[target_feature(enable = "avx2")]
unsafe fn soa(p: *const [f32; 4]) -> [__m256; 4] {
    let p = p as *const f32;
    // SAFETY: 32 floats from `p`, readable by the contract.
    let r = unsafe {
        [
            _mm256_loadu_ps(p),
            _mm256_loadu_ps(p.add(8)),
            _mm256_loadu_ps(p.add(16)),
            _mm256_loadu_ps(p.add(24)),
        ]
    };
    // [t0, t4], [t1, t5], [t2, t6], [t3, t7], then a 4 × 4 transpose per half.
    let a0 = _mm256_permute2f128_ps::<0x20>(r[0], r[2]);
    let a1 = _mm256_permute2f128_ps::<0x31>(r[0], r[2]);
    let a2 = _mm256_permute2f128_ps::<0x20>(r[1], r[3]);
    let a3 = _mm256_permute2f128_ps::<0x31>(r[1], r[3]);
    let t0 = _mm256_unpacklo_ps(a0, a1);
    let t1 = _mm256_unpacklo_ps(a2, a3);
    let t2 = _mm256_unpackhi_ps(a0, a1);
    let t3 = _mm256_unpackhi_ps(a2, a3);
    [
        _mm256_shuffle_ps::<0x44>(t0, t1),
        _mm256_shuffle_ps::<0xEE>(t0, t1),
        _mm256_shuffle_ps::<0x44>(t2, t3),
        _mm256_shuffle_ps::<0xEE>(t2, t3),
    ]
}

/// Four lanes-of-eight channels back to eight texels of four channels.
#[target_feature(enable = "avx2")]
fn aos(n: &[__m256; 4]) -> [[f32; 4]; 8] {
    let mut out = [[0.0f32; 4]; 8];
    let t0 = _mm256_unpacklo_ps(n[0], n[1]);
    let t1 = _mm256_unpackhi_ps(n[0], n[1]);
    let t2 = _mm256_unpacklo_ps(n[2], n[3]);
    let t3 = _mm256_unpackhi_ps(n[2], n[3]);
    let b0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let b1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let b2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let b3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let p = out.as_mut_ptr() as *mut f32;
    // SAFETY: 32 floats of `out`, written 8 at a time.
    unsafe {
        _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(b0, b1));
        _mm256_storeu_ps(p.add(8), _mm256_permute2f128_ps::<0x20>(b2, b3));
        _mm256_storeu_ps(p.add(16), _mm256_permute2f128_ps::<0x31>(b0, b1));
        _mm256_storeu_ps(p.add(24), _mm256_permute2f128_ps::<0x31>(b2, b3));
    }
    out
}

/// `mask ? a : b`.
#[target_feature(enable = "avx2")]
fn select(mask: __m256, a: __m256, b: __m256) -> __m256 {
    _mm256_blendv_ps(b, a, mask)
}

/// `f32::clamp(x, 0, 1)` lane by lane (NaN and −0.0 pass unchanged).
#[target_feature(enable = "avx2")]
fn clamp01(x: __m256) -> __m256 {
    let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
    let x = select(_mm256_cmp_ps::<_CMP_LT_OQ>(x, zero), zero, x);
    select(_mm256_cmp_ps::<_CMP_GT_OQ>(x, one), one, x)
}

/// [`super::texel::lerp_rgba`] lane by lane.
#[target_feature(enable = "avx2")]
fn lerp_rgba(p: __m256i, q: __m256i, t: __m256i) -> __m256i {
    let m = _mm256_set1_epi32(0x00ff_00ff);
    let u = _mm256_sub_epi32(_mm256_set1_epi32(256), t);
    let rb = _mm256_add_epi32(
        _mm256_mullo_epi32(_mm256_and_si256(p, m), u),
        _mm256_mullo_epi32(_mm256_and_si256(q, m), t),
    );
    let rb = _mm256_and_si256(_mm256_srli_epi32::<8>(rb), m);
    let ga = _mm256_add_epi32(
        _mm256_mullo_epi32(_mm256_and_si256(_mm256_srli_epi32::<8>(p), m), u),
        _mm256_mullo_epi32(_mm256_and_si256(_mm256_srli_epi32::<8>(q), m), t),
    );
    let ga = _mm256_and_si256(ga, _mm256_set1_epi32(0xff00_ff00u32 as i32));
    _mm256_or_si256(rb, ga)
}

/// [`Line::walk`] for eight lines at once: lane `l` is `lines[l]`, whose staged sample `j`
/// (line index `i0 + j`, `j < cnt`) is in slot `slot0 + j·ks + l` and whose tail is in slot
/// `tslot + l`; `tails` are the lines' tails, all present or all absent (the lines advance
/// together). The lines track no source coordinates (`TRACK` is false: a panic otherwise).
///
/// # Safety
/// AVX2 is available.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn walk8<P: PosFn, const FORWARD: bool, const EXACT: bool, const TRACK: bool, K: PassKind>(
    lines: &[&Line<'_, P, EXACT, TRACK, K>; 8],
    st: &mut Stage,
    (slot0, ks): (usize, usize),
    tslot: usize,
    i0: usize,
    cnt: usize,
    tails: &mut [Option<Tail>],
) {
    {
        assert!(!TRACK, "the eight-lane walk tracks no source coordinates");
        if cnt == 0 {
            return;
        }
        let l0 = lines[0];
        assert!(
            ks >= 8 && slot0 + 8 + (cnt - 1) * ks <= CAP && tslot >= CAP && tslot + 8 <= SLOTS && tails.len() == 8,
            "lanes out of the stage"
        );
        let have = tails[0].is_some();
        assert!(tails.iter().all(|t| t.is_some() == have), "lines out of step");
        assert!(
            lines
                .iter()
                .all(|l| l.n_last == l0.n_last && l.spec.dst_stride == l0.spec.dst_stride),
            "lines of different lengths"
        );
        let first = if FORWARD { 0 } else { cnt - 1 };
        // SAFETY: slots checked above (tail slots tslot..tslot + 8 ≤ SLOTS by construction).
        let (mut p, mut pj, mut p_slot, rest) = unsafe {
            if have {
                let bits: [bool; 8] = std::array::from_fn(|j| tails[j].is_some_and(|t| t.joined));
                let pj = _mm256_castsi256_ps(_mm256_setr_epi32(
                    -(bits[0] as i32),
                    -(bits[1] as i32),
                    -(bits[2] as i32),
                    -(bits[3] as i32),
                    -(bits[4] as i32),
                    -(bits[5] as i32),
                    -(bits[6] as i32),
                    -(bits[7] as i32),
                ));
                (load(st, tslot, EXACT, K::AUX_IN), pj, tslot, cnt)
            } else {
                let k = slot0 + first * ks;
                (load(st, k, EXACT, K::AUX_IN), _mm256_setzero_ps(), k, cnt - 1)
            }
        };
        let mut ip = match tails[0] {
            Some(t) => t.i,
            None => (i0 + first) as u32,
        };
        let (n, n_last) = (_mm256_set1_ps(l0.n), _mm256_set1_epi32(l0.n_last));
        let (tear, tear_across) = (_mm256_set1_ps(l0.tear), _mm256_set1_ps(l0.tear_across));
        let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
        let stride = l0.spec.dst_stride;
        let bases: [usize; 8] = std::array::from_fn(|j| lines[j].spec.dst_base);
        let step = |j: usize, p: &mut Lanes, pj: &mut __m256, p_slot: &mut usize, ip: &mut u32| {
            let q_slot = slot0 + j * ks;
            let iq = (i0 + j) as u32;
            // SAFETY: q_slot + 8 ≤ CAP (checked above); AVX2 by the contract.
            let q = unsafe { load(st, q_slot, EXACT, K::AUX_IN) };
            let fold = if FORWARD {
                _mm256_cmp_ps::<_CMP_GT_OQ>(q.pos, p.pos)
            } else {
                _mm256_cmp_ps::<_CMP_LT_OQ>(q.pos, p.pos)
            };
            let both = _mm256_and_ps(_mm256_and_ps(p.ok, q.ok), fold);
            let ds = _mm256_and_ps(_mm256_sub_ps(p.s, q.s), abs_mask);
            let tear_ok = if K::AUX_IN {
                let da = _mm256_min_ps(_mm256_and_ps(_mm256_sub_ps(p.a, q.a), abs_mask), _mm256_set1_ps(ADJACENT));
                _mm256_cmp_ps::<_CMP_LE_OQ>(ds, _mm256_add_ps(tear, _mm256_mul_ps(tear_across, da)))
            } else {
                _mm256_cmp_ps::<_CMP_LE_OQ>(ds, tear)
            };
            let joined = _mm256_and_ps(both, tear_ok);
            // Splat p where it is covered and not inside a filled run.
            let x = _mm256_add_ps(p.pos, _mm256_set1_ps(0.5));
            let inside = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(x, _mm256_setzero_ps()),
                _mm256_cmp_ps::<_CMP_LT_OQ>(x, n),
            );
            let splat = _mm256_and_ps(_mm256_andnot_ps(_mm256_and_ps(*pj, joined), p.ok), inside);
            let mut bits = _mm256_movemask_ps(splat) as u32;
            if bits != 0 {
                let mut xi = [0i32; 8];
                // SAFETY: eight i32 stores into `xi`.
                unsafe { _mm256_storeu_si256(xi.as_mut_ptr() as *mut __m256i, _mm256_cvttps_epi32(x)) };
                while bits != 0 {
                    let l = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    // The lane's p is slot p_slot + l of the stage (0 ≤ x < n_out: a texel of its line).
                    let (col, nd) = (st.col[*p_slot + l], st.nd[*p_slot + l]);
                    lines[l].put(xi[l] as usize, col, nd, [0.0; 2], *ip as f32 + 0.5);
                }
            }
            // Fill the texel centres of the segment.
            let (lo, hi) = if FORWARD {
                (p.e, _mm256_sub_epi32(q.e, _mm256_set1_epi32(1)))
            } else {
                (_mm256_add_epi32(q.e, _mm256_set1_epi32(1)), p.e)
            };
            let (lo, hi) = (_mm256_max_epi32(lo, _mm256_setzero_si256()), _mm256_min_epi32(hi, n_last));
            let fill = _mm256_andnot_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(lo, hi)), joined);
            if _mm256_movemask_ps(fill) != 0 {
                let inv = _mm256_div_ps(_mm256_set1_ps(1.0), _mm256_sub_ps(q.pos, p.pos));
                let dn: [__m256; 4] = std::array::from_fn(|k| _mm256_sub_ps(q.n[k], p.n[k]));
                let (base, di) = (_mm256_set1_ps(*ip as f32 + 0.5), _mm256_set1_ps(iq as f32 - *ip as f32));
                let fill_i = _mm256_castps_si256(fill);
                let span = _mm256_and_si256(_mm256_sub_epi32(hi, lo), fill_i);
                let mut spans = [0i32; 8];
                // SAFETY: eight i32 stores into `spans`.
                unsafe { _mm256_storeu_si256(spans.as_mut_ptr() as *mut __m256i, span) };
                let steps = spans.iter().copied().max().unwrap_or(0);
                for k in 0..=steps {
                    let c = _mm256_add_epi32(lo, _mm256_set1_epi32(k));
                    let m = _mm256_andnot_si256(_mm256_cmpgt_epi32(c, hi), fill_i);
                    let mut bits = _mm256_movemask_ps(_mm256_castsi256_ps(m)) as u32;
                    if bits == 0 {
                        continue;
                    }
                    let mut t = clamp01(_mm256_mul_ps(_mm256_sub_ps(_mm256_cvtepi32_ps(c), p.pos), inv));
                    if EXACT {
                        let one = _mm256_set1_ps(1.0);
                        t = _mm256_div_ps(
                            _mm256_mul_ps(t, p.d),
                            _mm256_add_ps(_mm256_mul_ps(_mm256_sub_ps(one, t), q.d), _mm256_mul_ps(t, p.d)),
                        );
                    }
                    let nd: [__m256; 4] = std::array::from_fn(|k| _mm256_add_ps(p.n[k], _mm256_mul_ps(t, dn[k])));
                    let wf = _mm256_add_ps(_mm256_mul_ps(t, _mm256_set1_ps(256.0)), _mm256_set1_ps(0.5));
                    // `as i32` maps NaN to 0 (cvttps2dq gives i32::MIN); t ≤ 1 otherwise.
                    let w = _mm256_and_si256(_mm256_cvttps_epi32(wf), _mm256_castps_si256(_mm256_cmp_ps::<_CMP_ORD_Q>(wf, wf)));
                    let col = lerp_rgba(p.col, q.col, w);
                    let nd = aos(&nd);
                    let (mut cols, mut cs, mut coords) = ([0u32; 8], [0i32; 8], [0.0f32; 8]);
                    // SAFETY: eight 32-bit stores into each array.
                    unsafe {
                        _mm256_storeu_si256(cols.as_mut_ptr() as *mut __m256i, col);
                        _mm256_storeu_si256(cs.as_mut_ptr() as *mut __m256i, c);
                        if K::AUX_OUT {
                            _mm256_storeu_ps(coords.as_mut_ptr(), _mm256_add_ps(base, _mm256_mul_ps(t, di)));
                        }
                    }
                    while bits != 0 {
                        let l = bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        let idx = bases[l] + cs[l] as usize * stride;
                        // SAFETY: 0 ≤ c ≤ n_last: a texel of lane l's line, which `Line::new`
                        // checked with K::AUX_OUT; this call alone writes it.
                        unsafe {
                            l0.dst
                                .put_unchecked::<false>(idx, cols[l], nd[l], [0.0; 2], K::AUX_OUT.then_some(coords[l]))
                        };
                    }
                }
            }
            *pj = joined;
            *p = q;
            *p_slot = q_slot;
            *ip = iq;
        };
        if FORWARD {
            for j in cnt - rest..cnt {
                step(j, &mut p, &mut pj, &mut p_slot, &mut ip);
            }
        } else {
            for j in (0..rest).rev() {
                step(j, &mut p, &mut pj, &mut p_slot, &mut ip);
            }
        }
        // SAFETY: tail slots tslot..tslot + 8 ≤ SLOTS.
        unsafe { store(st, tslot, &p, EXACT, K::AUX_IN) };
        let bits = _mm256_movemask_ps(pj);
        for (j, t) in tails.iter_mut().enumerate() {
            *t = Some(Tail {
                i: ip,
                joined: bits >> j & 1 != 0,
            });
        }
    }
}

/// All-ones where the lane is finite.
#[target_feature(enable = "avx2")]
fn finite(x: __m256) -> __m256 {
    let bits = _mm256_and_si256(_mm256_castps_si256(x), _mm256_set1_epi32(0x7fff_ffff));
    _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(0x7f80_0000), bits))
}

/// `f32::clamp(x, lo, hi)` lane by lane (NaN and −0.0 pass unchanged).
#[target_feature(enable = "avx2")]
fn clamp(x: __m256, lo: __m256, hi: __m256) -> __m256 {
    let x = select(_mm256_cmp_ps::<_CMP_LT_OQ>(x, lo), lo, x);
    select(_mm256_cmp_ps::<_CMP_GT_OQ>(x, hi), hi, x)
}

/// [`super::texel::floor_small`] lane by lane (as [`super::sse2::floor_small`]).
#[target_feature(enable = "avx2")]
fn floor_small(x: __m256) -> __m256 {
    let t = _mm256_cvtepi32_ps(_mm256_cvttps_epi32(x));
    let t = _mm256_and_ps(t, _mm256_cmp_ps::<_CMP_ORD_Q>(x, x));
    let gt = _mm256_cmp_ps::<_CMP_GT_OQ>(t, x);
    select(gt, _mm256_sub_ps(t, _mm256_set1_ps(1.0)), t)
}

impl<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind> Line<'_, P, EXACT, TRACK, K> {
    /// [`Line::stage4`] for eight neighbouring columns of a band: source texels
    /// `idx .. idx + 8`, all sample `i` of lines `line0 .. line0 + 8`, into slots `k .. k + 8`.
    ///
    /// # Safety
    /// AVX2 is available, `k + 8 ≤ CAP`, and every `idx + j` is as for [`Line::stage`].
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn stage8<const FORWARD: bool>(
        &self,
        map: &crate::map::AxisMap,
        st: &mut Stage,
        k: usize,
        idx: usize,
        i: usize,
        line0: usize,
    ) {
        debug_assert!(k + 8 <= CAP);
        // SAFETY: loads of texels idx..idx + 8 and stores to slots k..k + 8, in bounds by the
        // contract.
        unsafe {
            let [x, y, z, w] = soa(self.src.nd.as_ptr().add(idx));
            let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
            let fin_w = finite(w);
            let s = select(fin_w, clamp(w, zero, one), one);
            _mm256_storeu_ps(st.s.as_mut_ptr().add(k), s);
            if EXACT {
                _mm256_storeu_ps(
                    st.d.as_mut_ptr().add(k),
                    _mm256_add_ps(one, _mm256_mul_ps(_mm256_set1_ps(map.k3), s)),
                );
            }
            if K::AUX_IN {
                if let Some(aux) = self.src.aux {
                    _mm256_storeu_ps(st.a.as_mut_ptr().add(k), _mm256_loadu_ps(aux.as_ptr().add(idx)));
                }
            }
            let fi = i as u32 as f32;
            if TRACK {
                for j in 0..8 {
                    st.uv[k + j] = match self.src.uv {
                        Some(uv) => *uv.get_unchecked(idx + j),
                        None if self.spec.along_u => [fi + 0.5, (line0 + j) as f32 + 0.5],
                        None => [(line0 + j) as f32 + 0.5, fi + 0.5],
                    };
                }
            }
            // (coord + k·s)·(scale/(1 + k3·s)) − offset, as `AxisMap::pos`.
            let num = _mm256_add_ps(_mm256_set1_ps(fi + 0.5), _mm256_mul_ps(_mm256_set1_ps(map.k), s));
            let den = _mm256_div_ps(
                _mm256_set1_ps(map.scale),
                _mm256_add_ps(one, _mm256_mul_ps(_mm256_set1_ps(map.k3), s)),
            );
            let pos = _mm256_sub_ps(_mm256_mul_ps(num, den), _mm256_set1_ps(map.offset));
            _mm256_storeu_ps(st.pos.as_mut_ptr().add(k), pos);
            let x_e = clamp(pos, _mm256_set1_ps(-2.0), _mm256_set1_ps(self.n + 1.0));
            let e = if FORWARD {
                let sign = _mm256_set1_ps(-0.0);
                _mm256_xor_ps(floor_small(_mm256_xor_ps(x_e, sign)), sign)
            } else {
                floor_small(x_e)
            };
            _mm256_storeu_si256(st.e.as_mut_ptr().add(k) as *mut __m256i, _mm256_cvttps_epi32(e));
            let col = _mm256_loadu_si256(self.src.color.as_ptr().add(idx) as *const __m256i);
            _mm256_storeu_si256(st.col.as_mut_ptr().add(k) as *mut __m256i, col);
            let alpha0 = _mm256_cmpeq_epi32(_mm256_srli_epi32::<24>(col), _mm256_setzero_si256());
            let ok = _mm256_andnot_ps(_mm256_castsi256_ps(alpha0), fin_w);
            let bits = _mm256_movemask_ps(ok);
            for j in 0..8 {
                st.ok[k + j] = bits >> j & 1 != 0;
            }
            // Attributes: a non-finite normal becomes the flat one; depth is the clean one.
            let fin_n = _mm256_and_ps(_mm256_and_ps(finite(x), finite(y)), finite(z));
            let nd = aos(&[select(fin_n, x, zero), select(fin_n, y, zero), select(fin_n, z, one), s]);
            for (j, v) in nd.iter().enumerate() {
                st.nd[k + j] = *v;
            }
        }
    }
}
