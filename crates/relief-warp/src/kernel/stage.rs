//! The stage between loading a line's texels and walking its segments: a structure of
//! arrays of samples ([`Stage`]), its slot layout ([`CAP`] samples, then the tail slots of
//! [`BAND`] lanes before and after the epipole), one staged [`Sample`] and a sheet's
//! [`Tail`].
//!
//! This file owns the layout and the slot accessors only. The loaders that fill a stage are
//! [`Line::stage`](super::line::Line::stage) (scalar) and its twins in `sse2` (four lanes)
//! and `avx2` (eight lanes); the segment walk that reads it is in [`super::line`] (and
//! `avx2`); which of them runs is decided in [`super::dispatch`].

use super::band::BAND;

/// Samples one [`Stage`] holds: a row stages up to this many of its samples at a time, a band
/// of the column pass [`BAND_ROWS`](super::band::BAND_ROWS) rows of its [`BAND`] columns.
pub(super) const CAP: usize = 512;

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
    pub(super) unsafe fn get_unchecked(&self, k: usize, i: u32) -> Sample {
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

    pub(super) fn set(&mut self, k: usize, p: &Sample) {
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
    pub(super) fn copy(&mut self, from: usize, to: usize) {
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
    pub(super) fn get(&self, k: usize, i: u32) -> Sample {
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
    pub(super) i: u32,
    pub(super) pos: f32,
    pub(super) s: f32,
    pub(super) d: f32,
    pub(super) a: f32,
    /// The whole-texel edge of `pos` that bounds the segments at this sample: in a forward
    /// sheet `ceil(pos)`, in a backward one `floor(pos)`, of `pos` clamped to `[−2, n + 1]`.
    pub(super) e: i32,
    pub(super) ok: bool,
    pub(super) nd: [f32; 4],
    pub(super) col: u32,
    pub(super) uv: [f32; 2],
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
