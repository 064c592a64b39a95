//! The two-pass variants: a 1-D pass along one axis into an intermediate image, then a 1-D
//! pass along the other axis into the target (see [`crate::kernel::line`] for the 1-D rules).
//!
//! Because `u'` depends only on `(u, s)` and `v'` only on `(v, s)`, the horizontal pass
//! moves every texel to its final column and the vertical pass, reading the depth that the
//! first pass left in each intermediate texel, moves it to its final row. Rows of a
//! horizontal pass and columns of a vertical pass are independent: they run in parallel
//! and each target texel has exactly one writer, so the result is the same for any number
//! of threads.
//!
//! Horizontal first, the passes are fused: the rows are warped a chunk at a time, in the
//! order in which the vertical pass reads them (the sheet before the epipole's row
//! ascending, then the one after it descending), into a ring of a few rows that stays in
//! cache, and every column's vertical sweep then advances over the chunk, its state kept
//! from chunk to chunk. Each column still sees its samples in the same order as when run
//! alone, so the result is the same as running the passes one after the other.

use rayon::prelude::*;

use crate::buffers::{Plane, SrcPlane};
use crate::kernel::{
    band_chunk, band_finish, warp_band, warp_line, warp_lines8, ColumnState, FirstPass, LineSpec, PassKind, SecondPass, Stage, BAND,
};
use crate::map::PosFn;

/// One 1-D pass: the positions, the tear threshold (in depth units) and the epipole split.
#[derive(Clone, Copy)]
pub(crate) struct Pass<'a, P> {
    pub pos: &'a P,
    pub tear: f32,
    /// The other axis's tear threshold (second pass: see [`crate::kernel::line`]).
    pub tear_across: f32,
    pub split: usize,
}

/// Scratch of the two-pass variants kept from frame to frame: the fused vertical pass's
/// column states and the tasks' stages (so a frame neither allocates nor clears them).
#[derive(Default)]
pub(crate) struct Scratch {
    columns: Vec<ColumnState>,
    stages: Vec<Stage>,
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scratch")
            .field("columns", &self.columns.len())
            .field("stages", &self.stages.len())
            .finish()
    }
}

impl Clone for Scratch {
    /// Scratch holds no result: a clone starts empty.
    fn clone(&self) -> Scratch {
        Scratch::default()
    }
}

impl Scratch {
    /// At least `n` stages (grows only).
    fn stages(&mut self, n: usize) -> &mut [Stage] {
        while self.stages.len() < n {
            self.stages.push(Stage::new());
        }
        &mut self.stages[..n]
    }
}

/// Rows per task of the horizontal pass: eight, warped in lockstep (see `warp_lines8`).
const ROW_GROUP: usize = 8;

/// Bytes of ring the fused passes aim for per chunk (well inside L2).
const RING_BYTES: usize = 1 << 20;

fn row_spec(r: usize, w_in: usize, w_out: usize, dst_row: usize, split: usize) -> LineSpec {
    LineSpec {
        src_base: r * w_in,
        src_stride: 1,
        n_in: w_in,
        dst_base: dst_row * w_out,
        dst_stride: 1,
        n_out: w_out,
        split,
        line: r,
        along_u: true,
        row0: 0,
    }
}

/// Specs of the columns `x0 .. x0 + count` of a band reading `n_in` rows from `row0` of an
/// image `w_src` wide (held from its row 0) into `h_out` rows of one `w_dst` wide.
#[allow(clippy::too_many_arguments)]
fn band_specs(
    x0: usize,
    count: usize,
    (w_src, w_dst): (usize, usize),
    n_in: usize,
    h_out: usize,
    split: usize,
    row0: usize,
) -> [LineSpec; BAND] {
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
        row0: 0,
    }; BAND];
    for (k, spec) in specs[..count.min(BAND)].iter_mut().enumerate() {
        let x = x0 + k;
        *spec = LineSpec {
            src_base: x,
            src_stride: w_src,
            n_in,
            dst_base: x,
            dst_stride: w_dst,
            n_out: h_out,
            split,
            line: x,
            along_u: false,
            row0,
        };
    }
    specs
}

/// Rows of `src` to the same rows of `dst` (`dst.h == src.h`, any `dst.w`).
pub(crate) fn row_pass<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind>(src: SrcPlane<'_>, dst: &mut Plane, pass: Pass<'_, P>) {
    debug_assert_eq!(src.h, dst.h);
    let (w_in, w_out, h) = (src.w, dst.w, src.h.min(dst.h));
    let shared = dst.shared();
    let tears = (pass.tear, pass.tear_across);
    (0..h.div_ceil(ROW_GROUP)).into_par_iter().for_each_init(Stage::new, |st, g| {
        let r0 = g * ROW_GROUP;
        if r0 + ROW_GROUP <= h {
            let specs: [LineSpec; ROW_GROUP] = std::array::from_fn(|k| row_spec(r0 + k, w_in, w_out, r0 + k, pass.split));
            // SAFETY: rows r0 .. r0 + 8 of dst are written by this task only.
            unsafe { warp_lines8::<P, EXACT, TRACK, K>(src, shared, pass.pos, tears, &specs, st) }
        } else {
            for r in r0..h {
                // SAFETY: row r of dst is written by this task only.
                unsafe { warp_line::<P, EXACT, TRACK, K>(src, shared, pass.pos, tears, row_spec(r, w_in, w_out, r, pass.split), st) }
            }
        }
    });
}

/// Columns of `src` to the same columns of `dst` (`dst.w == src.w`, any `dst.h`).
/// Neighbouring columns run in the same task, so the rows they stride over stay in cache.
pub(crate) fn column_pass<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind>(
    src: SrcPlane<'_>,
    dst: &mut Plane,
    pass: Pass<'_, P>,
) {
    debug_assert_eq!(src.w, dst.w);
    let (w, h_in, h_out) = (src.w.min(dst.w), src.h, dst.h);
    let (w_src, w_dst) = (src.w, dst.w);
    let shared = dst.shared();
    let bands = w.div_ceil(BAND);
    (0..bands).into_par_iter().for_each_init(Stage::new, |st, band| {
        let x0 = band * BAND;
        let count = BAND.min(w - x0);
        let specs = band_specs(x0, count, (w_src, w_dst), h_in, h_out, pass.split, 0);
        // SAFETY: columns x0..x0 + count of dst are written by this task only.
        unsafe { warp_band::<P, EXACT, TRACK, K>(src, shared, pass.pos, (pass.tear, pass.tear_across), &specs[..count], st) }
    });
}

/// Horizontal then vertical pass, fused through a ring of `ring.h` rows (see the module
/// documentation). `states`: one per target column, reset here.
fn fused<P: PosFn, const EXACT: bool, const TRACK: bool>(
    src: SrcPlane<'_>,
    ring: &mut Plane,
    dst: &mut Plane,
    scratch: &mut Scratch,
    pu: Pass<'_, P>,
    pv: Pass<'_, P>,
) {
    let (w_in, h, tw, th) = (src.w, src.h, dst.w, dst.h);
    let row_bytes = tw * (4 + 16 + 4 + if TRACK { 8 } else { 0 });
    let rows = (RING_BYTES / row_bytes.max(1)).clamp(16, 64) / 16 * 16;
    ring.resize_intermediate(tw, rows.min(h.max(1)), TRACK);
    let r_max = ring.h;
    let bands = tw.div_ceil(BAND);
    scratch.stages(bands.max(r_max.div_ceil(ROW_GROUP)));
    let Scratch { columns: states, stages } = scratch;
    states.clear();
    states.resize(tw, ColumnState::NEW);
    let m = pv.split.min(h);
    // Chunks in the vertical pass's order: before the epipole ascending, after it descending.
    let forward = (0..m).step_by(r_max).map(|lo| (lo, (lo + r_max).min(m), true));
    let backward = (0..(h - m).div_ceil(r_max)).map(|c| {
        let hi = h - c * r_max;
        (hi.saturating_sub(r_max).max(m), hi, false)
    });
    let dst_shared = dst.shared();
    for (c, (lo, hi, fwd)) in forward.chain(backward).enumerate() {
        {
            let ring_shared = ring.shared();
            stages[..(hi - lo).div_ceil(ROW_GROUP)]
                .par_iter_mut()
                .enumerate()
                .for_each(|(g, st)| {
                    let r0 = lo + g * ROW_GROUP;
                    let tears = (pu.tear, pu.tear_across);
                    if r0 + ROW_GROUP <= hi {
                        let specs: [LineSpec; ROW_GROUP] = std::array::from_fn(|k| row_spec(r0 + k, w_in, tw, r0 + k - lo, pu.split));
                        // SAFETY: ring rows r0 − lo .. r0 − lo + 8 are written by this task only.
                        unsafe { warp_lines8::<P, EXACT, TRACK, FirstPass>(src, ring_shared, pu.pos, tears, &specs, st) }
                    } else {
                        for r in r0..hi {
                            // SAFETY: ring row r − lo is written by this task only.
                            unsafe {
                                warp_line::<P, EXACT, TRACK, FirstPass>(
                                    src,
                                    ring_shared,
                                    pu.pos,
                                    tears,
                                    row_spec(r, w_in, tw, r - lo, pu.split),
                                    st,
                                )
                            }
                        }
                    }
                });
        }
        let ring_src = ring.src();
        states
            .par_chunks_mut(BAND)
            .zip(stages[..bands].par_iter_mut())
            .enumerate()
            .for_each(|(band, (cs, st))| {
                let x0 = band * BAND;
                let specs = band_specs(x0, cs.len(), (tw, tw), hi - lo, th, pv.split, lo);
                // SAFETY: columns x0..x0 + BAND of dst are written by this task only.
                unsafe {
                    band_chunk::<P, EXACT, TRACK, SecondPass>(
                        ring_src,
                        dst_shared,
                        pv.pos,
                        (pv.tear, pv.tear_across),
                        &specs[..cs.len()],
                        fwd,
                        (cs, c == 0),
                        st,
                    )
                }
            });
    }
    let ring_src = ring.src();
    states
        .par_chunks(BAND)
        .zip(stages[..bands].par_iter_mut())
        .enumerate()
        .for_each(|(band, (cs, st))| {
            let x0 = band * BAND;
            let specs = band_specs(x0, cs.len(), (tw, tw), 0, th, pv.split, 0);
            // SAFETY: as above.
            unsafe {
                band_finish::<P, EXACT, TRACK, SecondPass>(
                    ring_src,
                    dst_shared,
                    pv.pos,
                    (pv.tear, pv.tear_across),
                    &specs[..cs.len()],
                    cs,
                    st,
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
    scratch: &mut Scratch,
    (tw, th): (usize, usize),
    pu: Pass<'_, P>,
    pv: Pass<'_, P>,
    h_first: bool,
    exact: bool,
    track: bool,
) {
    match (exact, track) {
        (false, false) => run::<P, false, false>(src, inter, dst, scratch, (tw, th), pu, pv, h_first),
        (false, true) => run::<P, false, true>(src, inter, dst, scratch, (tw, th), pu, pv, h_first),
        (true, false) => run::<P, true, false>(src, inter, dst, scratch, (tw, th), pu, pv, h_first),
        (true, true) => run::<P, true, true>(src, inter, dst, scratch, (tw, th), pu, pv, h_first),
    }
}

#[allow(clippy::too_many_arguments)]
fn run<P: PosFn, const EXACT: bool, const TRACK: bool>(
    src: SrcPlane<'_>,
    inter: &mut Plane,
    dst: &mut Plane,
    scratch: &mut Scratch,
    (tw, th): (usize, usize),
    pu: Pass<'_, P>,
    pv: Pass<'_, P>,
    h_first: bool,
) {
    dst.resize(tw, th, TRACK);
    if h_first {
        fused::<P, EXACT, TRACK>(src, inter, dst, scratch, pu, pv);
    } else {
        inter.resize_intermediate(src.w, th, TRACK);
        column_pass::<P, EXACT, TRACK, FirstPass>(src, inter, pv);
        row_pass::<P, EXACT, TRACK, SecondPass>(inter.src(), dst, pu);
    }
}
