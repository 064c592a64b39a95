//! The 1-D line kernel of the two-pass variants and the texel helpers every variant shares.
//!
//! This module owns how one line (a row or a column) is pre-warped: its rules, the scalar
//! code that states them, their SSE2/AVX2 twins and the run-time choice between them. It
//! leaves the choice of lines, their order across the image, threading and the intermediate
//! image to [`crate::two_pass`]. Read it in this order:
//!
//! * `texel`: the texel rules every variant shares (coverage, clean depth, colour blends).
//! * [`stage`]: the structure-of-arrays stage between loading and walking a line.
//! * [`line`](mod@line): the scalar line kernel (see it for the 1-D rules), the reference for every
//!   vector kernel.
//! * [`band`]: neighbouring columns swept in lockstep, and the fused passes' column state.
//! * `sse2`, `avx2`: one file per instruction set, lane for lane the scalar arithmetic.
//! * [`dispatch`]: the one run-time choice per vectorised function, scalar path beside it.

#[cfg(target_arch = "x86_64")]
mod avx2;
pub(crate) mod band;
pub(crate) mod dispatch;
pub(crate) mod line;
#[cfg(target_arch = "x86_64")]
pub(crate) mod sse2;
pub(crate) mod stage;
mod texel;

pub(crate) use band::{band_chunk, band_finish, warp_band, ColumnState, BAND};
pub(crate) use dispatch::warp_lines8;
pub use dispatch::{set_scalar_only, take_vector_kernels_ran, VectorKernelsRan};
pub(crate) use line::{warp_line, FirstPass, LineSpec, PassKind, SecondPass};
pub(crate) use stage::Stage;
pub(crate) use texel::{blend3, clean_depth, covered, load_attrs, row_coverage, texel_box, Attrs, FastMinMax};

/// Values the vector kernels' tests feed where the scalar code's answer is easy to miss:
/// both zeros, the ends of [0, 1] and beyond, NaN, both infinities, a subnormal, a value
/// just below 1 and values far out of range.
#[cfg(test)]
const AWKWARD: [f32; 13] = [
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
