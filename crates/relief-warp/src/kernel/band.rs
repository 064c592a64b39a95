//! The column-band sweep: up to [`BAND`] neighbouring columns warped in lockstep,
//! [`BAND_ROWS`] rows at a time ([`warp_band`]), and the fused passes' column state between
//! chunks of rows ([`ColumnState`], [`band_chunk`], [`band_finish`]), with the prefetch of
//! the rows a band reads next.
//!
//! This file owns how a band steps through its rows and carries its sheets' tails. Each
//! column follows the scalar rules of [`super::line`]; the staging of a band's rows and the
//! eight-lane walk are chosen in [`super::dispatch`]; which columns form a band and which
//! chunks of rows come when is [`crate::two_pass`]'s business.

use super::dispatch::Kernels;
use super::line::{Line, LineSpec, PassKind};
use super::stage::{tail_slots, Sample, Stage, Tail, CAP};
use crate::buffers::{SharedPlane, SrcPlane};
use crate::map::PosFn;

/// Columns swept together by [`warp_band`].
pub(crate) const BAND: usize = 32;

/// Rows of a band staged at a time.
pub(super) const BAND_ROWS: usize = CAP / BAND;

/// Up to [`BAND`] neighbouring columns warped in lockstep, [`BAND_ROWS`] rows at a time: one
/// row of the band is contiguous in memory, so staging runs over it as over a row, and the
/// rows a step touches stay in cache from column to column. Same result as warping each line
/// alone (each line's own order is unchanged, and lines write disjoint texels).
pub(super) struct Band<'a, P, const EXACT: bool, const TRACK: bool, K: PassKind> {
    pub(super) lines: [Option<Line<'a, P, EXACT, TRACK, K>>; BAND],
    pub(super) first: LineSpec,
    pub(super) cols: usize,
}

impl<'a, P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind> Band<'a, P, EXACT, TRACK, K> {
    pub(super) fn new(src: SrcPlane<'a>, dst: SharedPlane<'a>, pos: &'a P, tears: (f32, f32), specs: &[LineSpec]) -> Option<Self> {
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
        })
    }

    pub(super) fn lines(&self) -> impl Iterator<Item = &Line<'a, P, EXACT, TRACK, K>> {
        self.lines[..self.cols].iter().flatten()
    }

    /// Clear the band's destination columns, row by row: in the band's task, so the clear
    /// runs on every core and the texels are still cached when painted. As for rows, an
    /// intermediate image only needs its coverage cleared.
    pub(super) fn clear(&self) {
        let (f, lead) = (&self.first, self.lines().next());
        if let (Some(lead), true) = (lead, f.dst_stride != 1) {
            for y in 0..f.n_out {
                // SAFETY: texel y of the band's columns, neighbours in the destination row;
                // this band alone writes them (`clear_run` checks the bounds).
                unsafe {
                    lead.dst
                        .clear_run(f.dst_base + y * f.dst_stride, self.cols, !K::AUX_OUT, !K::AUX_OUT && TRACK)
                }
            }
        }
    }

    /// Paint rows `lo .. hi` of every column (a sheet's rows, or a chunk of them), in the
    /// sheet's order, after the sheets' `tails` (whose samples are in the stage's tail slots).
    pub(super) fn advance<const FORWARD: bool>(&self, st: &mut Stage, (lo, hi): (usize, usize), tails: &mut [Option<Tail>; BAND]) {
        let (f, cols) = (&self.first, self.cols);
        let Some(lead) = self.lines().next() else { return };
        let kernels = Kernels::now();
        let tail_slot = |k: usize| if FORWARD { tail_slots(k).0 } else { tail_slots(k).1 };
        if FORWARD {
            for from in (lo..hi).step_by(BAND_ROWS) {
                let cnt = BAND_ROWS.min(hi - from);
                prefetch_rows(f, lead.src, (from + cnt - f.row0)..((from + 2 * cnt).min(hi) - f.row0), cols);
                lead.stage_band::<true>(kernels, st, f, from, cnt, cols);
                let k0 = self.walk_lanes::<true>(kernels, st, from, cnt, tails);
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
                lead.stage_band::<false>(kernels, st, f, from, top - from, cols);
                let k0 = self.walk_lanes::<false>(kernels, st, from, top - from, tails);
                for (k, (line, t)) in self.lines().zip(tails.iter_mut()).enumerate().skip(k0) {
                    line.walk::<false>(st, (k, BAND), from, top - from, t, tail_slot(k));
                }
                top = from;
            }
        }
    }

    pub(super) fn finish(&self, st: &Stage, before: &[Option<Tail>; BAND], after: &[Option<Tail>; BAND]) {
        for (k, line) in self.lines().enumerate() {
            line.finish(st, k, before[k], after[k]);
        }
    }
}

/// Warp up to [`BAND`] neighbouring columns (see [`Band`]), all rows.
///
/// # Safety
/// No other thread touches the destination texels of these lines while it runs.
pub(crate) unsafe fn warp_band<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec],
    st: &mut Stage,
) {
    let Some(band) = Band::<P, EXACT, TRACK, K>::new(src, dst, pos, tears, specs) else {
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
pub(crate) unsafe fn band_chunk<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec],
    forward: bool,
    (states, first): (&mut [ColumnState], bool),
    st: &mut Stage,
) {
    let Some(band) = Band::<P, EXACT, TRACK, K>::new(src, dst, pos, tears, specs) else {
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
pub(crate) unsafe fn band_finish<P: PosFn, const EXACT: bool, const TRACK: bool, K: PassKind>(
    src: SrcPlane<'_>,
    dst: SharedPlane<'_>,
    pos: &P,
    tears: (f32, f32),
    specs: &[LineSpec],
    states: &[ColumnState],
    st: &mut Stage,
) {
    let Some(band) = Band::<P, EXACT, TRACK, K>::new(src, dst, pos, tears, specs) else {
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
        use super::sse2::prefetch as run;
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
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (first, src, rows, cols);
}
