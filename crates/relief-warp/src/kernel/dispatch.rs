//! Where each vectorised kernel is chosen at run time, with the scalar path beside it.
//! [`Kernels::now`] is the one run-time choice of instruction set (SSE2 baseline, AVX2
//! detected, both off under [`set_scalar_only`]); each vector kernel then has one dispatch
//! point that consults it:
//!
//! * staging (`Line::stage4`, SSE2 four lanes; `Line::stage8`, AVX2 eight lanes): the
//!   private `Line::stage_run`, whose scalar loop ([`Line::stage`]) takes what the lanes
//!   leave; a line's samples ([`Line::stage_line`]) and a band's rows ([`Line::stage_band`])
//!   both go through it;
//! * the eight-lane walk (`avx2::walk8`): [`Kernels::walk8`] decides and the private
//!   `walk8` here is its one caller, for a band's columns ([`Band::walk_lanes`], the rest
//!   walked by [`Line::walk`]) and eight rows in lockstep ([`warp_lines8`], else eight
//!   [`warp_line`] calls).
//!
//! Each vector kernel gives its scalar twin's bits (tested here and in `tests/kernels.rs`).
//! This file also owns the switches that tests and profiling use: [`set_scalar_only`] and
//! [`take_vector_kernels_ran`]. The kernels themselves are in [`super::line`] (scalar),
//! `sse2` and `avx2`; the band's sweep is in [`super::band`]. The SSE2 forms of the texel
//! helpers (blends, rounding, a box's texel centres, a row's coverage) need no run-time
//! choice and are chosen at compile time in `texel`.

use std::sync::atomic::{AtomicBool, Ordering};

use super::band::{Band, BAND, BAND_ROWS};
use super::line::{warp_line, Line, LineSpec, PassKind};
use super::stage::{tail_slots, Stage, Tail, CAP};
use crate::buffers::{SharedPlane, SrcPlane};
use crate::map::PosFn;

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

/// The vector kernels that may run now: the one run-time choice of instruction set for
/// every vectorised kernel (SSE2 is baseline on x86-64; AVX2 is detected, once, by std),
/// read once per line group or band sweep and handed to the dispatch points below.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Kernels {
    /// Four-lane SSE2 staging ([`Line::stage4`]).
    pub(super) sse2: bool,
    /// Eight-lane AVX2 staging (`Line::stage8`) and walk (`avx2::walk8`).
    pub(super) avx2: bool,
}

impl Kernels {
    /// The kernels this machine has, unless [`set_scalar_only`] turned them off.
    #[inline(always)]
    pub(super) fn now() -> Kernels {
        #[cfg(target_arch = "x86_64")]
        {
            let on = !SCALAR_ONLY.load(Ordering::Relaxed);
            Kernels {
                sse2: on,
                avx2: on && std::arch::is_x86_feature_detected!("avx2"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Kernels { sse2: false, avx2: false }
        }
    }

    /// Whether the eight-lane walk runs for lines that track source coordinates (`TRACK`)
    /// or not: AVX2, and no tracking (the lanes carry none). Else each line takes the scalar
    /// walk ([`Line::walk`]).
    #[inline(always)]
    pub(super) fn walk8<const TRACK: bool>(self) -> bool {
        !TRACK && self.avx2
    }
}

impl<'a, P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind> Line<'a, P, EXACT, TRACK, K> {
    /// Stage `cnt` source texels, lane `j` (texel `idx + j·step`) into slot `k + j·ks` as
    /// sample `i0 + j·di` of line `l0 + j·dl`: the one dispatch point of the staging kernels.
    /// Eight lanes at a time with AVX2 where the lanes are neighbouring lines' same sample
    /// into neighbouring slots (a band's row), four with SSE2 where the texels are
    /// consecutive, through a direct map; the rest, and everything else, scalar
    /// ([`Line::stage`]), which every vector form equals bit for bit.
    ///
    /// # Safety
    /// Every texel `idx + j·step` is as for [`Line::stage`], every slot below `CAP`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    unsafe fn stage_run<const FORWARD: bool>(
        &self,
        kernels: Kernels,
        st: &mut Stage,
        (k, ks): (usize, usize),
        (idx, step): (usize, usize),
        cnt: usize,
        (i0, di): (usize, usize),
        (l0, dl): (usize, usize),
    ) {
        let mut j = 0;
        #[cfg(target_arch = "x86_64")]
        if let (Some(map), 1) = (self.pos.direct(), step) {
            if kernels.avx2 && (ks, di, dl) == (1, 0, 1) {
                if cnt >= 8 {
                    mark(&RAN_AVX2_STAGING);
                }
                while j + 8 <= cnt {
                    // SAFETY: AVX2 was detected; slots k + j .. k + j + 8 and texels idx + j ..
                    // idx + j + 8 by the contract: sample i0 of lines l0 + j .. l0 + j + 8.
                    unsafe { self.stage8::<FORWARD>(map, st, k + j, idx + j, i0, l0 + j) };
                    j += 8;
                }
            }
            if kernels.sse2 {
                if j + 4 <= cnt {
                    mark(&RAN_SSE2_STAGING);
                }
                while j + 4 <= cnt {
                    let i = [0, 1, 2, 3].map(|q| i0 + (j + q) * di);
                    let l = [0, 1, 2, 3].map(|q| l0 + (j + q) * dl);
                    // SAFETY: slots and texels by the contract (consecutive: step 1).
                    unsafe { self.stage4::<FORWARD>(map, st, (k + j * ks, ks), idx + j, i, l) };
                    j += 4;
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = kernels;
        for j in j..cnt {
            // SAFETY: by the contract.
            unsafe { self.stage::<FORWARD>(st, k + j * ks, idx + j * step, i0 + j * di, l0 + j * dl) }
        }
    }

    /// Stage samples `i0 .. i0 + cnt` of this line into slots `slot0 + j·ks`, `j < cnt`.
    #[inline(always)]
    pub(super) fn stage_line<const FORWARD: bool>(&self, st: &mut Stage, i0: usize, cnt: usize, (slot0, ks): (usize, usize)) {
        let cnt = cnt.min(self.spec.n_in.saturating_sub(i0));
        assert!(ks > 0 && (cnt == 0 || slot0 + (cnt - 1) * ks < CAP), "stage slots out of bounds");
        let (base, step) = (self.spec.src_base + i0 * self.spec.src_stride, self.spec.src_stride);
        // SAFETY: slots below CAP (checked above); samples i0 .. i0 + cnt ≤ n_in are texels of
        // this line, `src_stride` apart in the source.
        unsafe { self.stage_run::<FORWARD>(Kernels::now(), st, (slot0, ks), (base, step), cnt, (i0, 1), (self.spec.line, 0)) }
    }

    /// Stage rows `lo .. lo + cnt` of the `cols` neighbouring columns starting at `first` (a
    /// band, this line the first of them): slot `r·BAND + k` for row `lo + r`, column k.
    #[inline(always)]
    pub(super) fn stage_band<const FORWARD: bool>(
        &self,
        kernels: Kernels,
        st: &mut Stage,
        first: &LineSpec,
        lo: usize,
        cnt: usize,
        cols: usize,
    ) {
        let (cnt, cols) = (cnt.min(BAND_ROWS).min((first.row0 + first.n_in).saturating_sub(lo)), cols.min(BAND));
        assert!(lo >= first.row0, "band rows before the staged source");
        for r in 0..cnt {
            let i = lo + r;
            let base = first.src_base + (i - first.row0) * first.src_stride;
            // SAFETY: row0 ≤ i < row0 + n_in, so `base + k` is texel i of column k < cols of
            // the band, which `Band::new` checked with `Line::new`; slots r·BAND + k < CAP.
            unsafe { self.stage_run::<FORWARD>(kernels, st, (r * BAND, 1), (base, 1), cols, (i, 0), (first.line, 1)) }
        }
    }
}

/// The eight-lane walk ([`super::avx2::walk8`], see it for the arguments), marked as run:
/// the one caller of it, for a band's columns ([`Band::walk_lanes`]) and for eight rows in
/// lockstep ([`warp_lines8`]), each of which takes the scalar walk where
/// [`Kernels::walk8`] says no.
///
/// # Safety
/// [`Kernels::walk8`] said yes (AVX2 is available).
#[cfg(target_arch = "x86_64")]
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn walk8<P: PosFn, const FORWARD: bool, const EXACT: bool, const TRACK: bool, K: PassKind>(
    lines: &[&Line<'_, P, EXACT, TRACK, K>; 8],
    st: &mut Stage,
    slots: (usize, usize),
    tslot: usize,
    i0: usize,
    cnt: usize,
    tails: &mut [Option<Tail>],
) {
    mark(&RAN_AVX2_WALK);
    // SAFETY: AVX2 by the contract.
    unsafe { super::avx2::walk8::<P, FORWARD, EXACT, TRACK, K>(lines, st, slots, tslot, i0, cnt, tails) }
}

impl<'a, P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind> Band<'a, P, EXACT, TRACK, K> {
    /// Walk the staged rows `i0 .. i0 + cnt` eight columns at a time where the lane walk
    /// applies ([`Kernels::walk8`]; painting the target: no auxiliary output); returns how
    /// many leading columns it walked (the rest take the scalar walk).
    #[inline(always)]
    pub(super) fn walk_lanes<const FORWARD: bool>(
        &self,
        kernels: Kernels,
        st: &mut Stage,
        i0: usize,
        cnt: usize,
        tails: &mut [Option<Tail>; BAND],
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if !K::AUX_OUT && kernels.walk8::<TRACK>() {
            let groups = self.cols / 8;
            for g in 0..groups {
                let k0 = 8 * g;
                let lines: [&Line<'a, P, EXACT, TRACK, K>; 8] = std::array::from_fn(|j| self.lines[k0 + j].as_ref().expect("band line"));
                let tslot = if FORWARD { tail_slots(k0).0 } else { tail_slots(k0).1 };
                // SAFETY: `Kernels::walk8` said yes.
                unsafe {
                    walk8::<P, FORWARD, EXACT, TRACK, K>(&lines, st, (k0, BAND), tslot, i0, cnt.min(BAND_ROWS), &mut tails[k0..k0 + 8])
                };
            }
            return 8 * groups;
        }
        let _ = (kernels, st, i0, cnt, tails);
        0
    }
}

/// Warp eight lines of `src` into `dst` (rows of one length and split), as eight
/// [`warp_line`] calls would: in lockstep, one lane per line, where the lane walk applies
/// ([`Kernels::walk8`]), else one after the other.
///
/// # Safety
/// No other thread touches the destination texels of these lines while it runs.
pub(crate) unsafe fn warp_lines8<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind>(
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
    if same && Kernels::now().walk8::<TRACK>() {
        let lines: [Line<P, EXACT, TRACK, K>; 8] = std::array::from_fn(|l| Line::new(src, dst, pos, tears, specs[l]));
        let lanes: [&Line<P, EXACT, TRACK, K>; 8] = std::array::from_fn(|l| &lines[l]);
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
            // SAFETY: `Kernels::walk8` said yes.
            unsafe { walk8::<P, true, EXACT, TRACK, K>(&lanes, st, (0, 8), tail_slots(0).0, from, cnt, &mut before) };
        }
        let mut hi = n;
        while hi > m {
            let lo = hi.saturating_sub(per).max(m);
            for (l, line) in lines.iter().enumerate() {
                line.stage_line::<false>(st, lo, hi - lo, (l, 8));
            }
            // SAFETY: as above.
            unsafe { walk8::<P, false, EXACT, TRACK, K>(&lanes, st, (0, 8), tail_slots(0).1, lo, hi - lo, &mut after) };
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
        unsafe { warp_line::<P, EXACT, TRACK, K>(src, dst, pos, tears, *spec, st) }
    }
}

#[cfg(test)]
mod tests {
    use super::super::line::SecondPass;
    use super::super::stage::Sample;
    use super::*;
    use crate::buffers::Plane;
    use crate::map::AxisMap;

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
        let vals = super::super::AWKWARD;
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
            let line = Line::<AxisMap, true, true, SecondPass>::new(src, dst.shared(), &map, (0.1, 0.1), spec);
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
                if Kernels::now().avx2 {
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
