//! The two-pass variants: a 1-D pass along one axis into an intermediate image, then a 1-D
//! pass along the other axis into the target (see [`crate::line`] for the 1-D rules).
//!
//! Because `u'` depends only on `(u, s)` and `v'` only on `(v, s)`, the horizontal pass
//! moves every texel to its final column and the vertical pass, reading the depth that the
//! first pass left in each intermediate texel, moves it to its final row. Rows of a
//! horizontal pass and columns of a vertical pass are independent: they run in parallel
//! and each target texel has exactly one writer, so the result is the same for any number
//! of threads.

use rayon::prelude::*;

use crate::buffers::{Plane, SrcPlane};
use crate::line::{warp_band, warp_line, LineSpec, Stage, BAND};
use crate::map::PosFn;

/// One 1-D pass: the positions, the tear threshold (in depth units) and the epipole split.
#[derive(Clone, Copy)]
pub(crate) struct Pass<'a, P> {
    pub pos: &'a P,
    pub tear: f32,
    /// The other axis's tear threshold (second pass: see [`crate::line`]).
    pub tear_across: f32,
    pub split: usize,
}

/// Rows of `src` to the same rows of `dst` (`dst.h == src.h`, any `dst.w`).
pub(crate) fn row_pass<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: &mut Plane,
    pass: Pass<'_, P>,
) {
    debug_assert_eq!(src.h, dst.h);
    let (w_in, w_out, h) = (src.w, dst.w, src.h.min(dst.h));
    let shared = dst.shared();
    (0..h).into_par_iter().with_min_len(4).for_each_init(Stage::new, |st, r| {
        let spec = LineSpec {
            src_base: r * w_in,
            src_stride: 1,
            n_in: w_in,
            dst_base: r * w_out,
            dst_stride: 1,
            n_out: w_out,
            split: pass.split,
            line: r,
            along_u: true,
        };
        // SAFETY: row r of dst is written by this task only.
        unsafe { warp_line::<P, EXACT, TRACK, AUX_IN, AUX_OUT>(src, shared, pass.pos, (pass.tear, pass.tear_across), spec, st) }
    });
}

/// Columns of `src` to the same columns of `dst` (`dst.w == src.w`, any `dst.h`).
/// Neighbouring columns run in the same task, so the rows they stride over stay in cache.
pub(crate) fn column_pass<P: PosFn, const EXACT: bool, const TRACK: bool, const AUX_IN: bool, const AUX_OUT: bool>(
    src: SrcPlane<'_>,
    dst: &mut Plane,
    pass: Pass<'_, P>,
) {
    debug_assert_eq!(src.w, dst.w);
    let (w, h_in, h_out) = (src.w.min(dst.w), src.h, dst.h);
    let (w_src, w_dst) = (src.w, dst.w);
    let shared = dst.shared();
    let bands = w.div_ceil(BAND);
    (0..bands).into_par_iter().for_each(|band| {
        let x0 = band * BAND;
        let mut specs = [LineSpec {
            src_base: 0,
            src_stride: 0,
            n_in: 0,
            dst_base: 0,
            dst_stride: 0,
            n_out: 0,
            split: 0,
            line: 0,
            along_u: false,
        }; BAND];
        let count = BAND.min(w - x0);
        for (k, spec) in specs[..count].iter_mut().enumerate() {
            let x = x0 + k;
            *spec = LineSpec {
                src_base: x,
                src_stride: w_src,
                n_in: h_in,
                dst_base: x,
                dst_stride: w_dst,
                n_out: h_out,
                split: pass.split,
                line: x,
                along_u: false,
            };
        }
        // SAFETY: columns x0..x0 + count of dst are written by this task only.
        unsafe {
            warp_band::<P, EXACT, TRACK, AUX_IN, AUX_OUT>(
                src,
                shared,
                pass.pos,
                (pass.tear, pass.tear_across),
                &specs[..count],
                &mut Stage::new(),
            )
        }
    });
}

/// Both passes. `h_first`: horizontal then vertical (else vertical then horizontal);
/// `exact`: exact per-segment inversion (the compensated variant).
#[allow(clippy::too_many_arguments)]
pub(crate) fn two_pass<P: PosFn>(
    src: SrcPlane<'_>,
    inter: &mut Plane,
    dst: &mut Plane,
    (tw, th): (usize, usize),
    pu: Pass<'_, P>,
    pv: Pass<'_, P>,
    h_first: bool,
    exact: bool,
    track: bool,
) {
    match (exact, track) {
        (false, false) => run::<P, false, false>(src, inter, dst, (tw, th), pu, pv, h_first),
        (false, true) => run::<P, false, true>(src, inter, dst, (tw, th), pu, pv, h_first),
        (true, false) => run::<P, true, false>(src, inter, dst, (tw, th), pu, pv, h_first),
        (true, true) => run::<P, true, true>(src, inter, dst, (tw, th), pu, pv, h_first),
    }
}

fn run<P: PosFn, const EXACT: bool, const TRACK: bool>(
    src: SrcPlane<'_>,
    inter: &mut Plane,
    dst: &mut Plane,
    (tw, th): (usize, usize),
    pu: Pass<'_, P>,
    pv: Pass<'_, P>,
    h_first: bool,
) {
    dst.resize(tw, th, TRACK);
    if h_first {
        inter.resize_intermediate(tw, src.h, TRACK);
        row_pass::<P, EXACT, TRACK, false, true>(src, inter, pu);
        column_pass::<P, EXACT, TRACK, true, false>(inter.src(), dst, pv);
    } else {
        inter.resize_intermediate(src.w, th, TRACK);
        column_pass::<P, EXACT, TRACK, false, true>(src, inter, pv);
        row_pass::<P, EXACT, TRACK, true, false>(inter.src(), dst, pu);
    }
}
