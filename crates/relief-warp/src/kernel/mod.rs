//! The 1-D line kernel of the two-pass variants and the texel helpers every variant shares.
//!
//! This module owns how one line (a row or a column) is pre-warped: its rules, the scalar
//! code that states them and their SSE2/AVX2 twins. It leaves the choice of lines, their
//! order across the image, threading and the intermediate image to [`crate::two_pass`].
//!
//! * `texel`: the texel rules every variant shares (coverage, clean depth, colour blends).
//! * [`line`]: the scalar line kernel, the reference for every vector kernel.
//! * `sse2`, `avx2`: one file per instruction set, lane for lane the scalar arithmetic.
//!
//! See [`line`] for the 1-D rules.

#[cfg(target_arch = "x86_64")]
mod avx2;
pub(crate) mod line;
#[cfg(target_arch = "x86_64")]
pub(crate) mod sse2;
mod texel;

pub(crate) use line::{band_chunk, band_finish, warp_band, warp_line, warp_lines8, ColumnState, LineSpec, Stage, BAND};
#[cfg(any(test, not(target_arch = "x86_64")))]
pub(crate) use texel::{ceil_small, floor_small};
pub(crate) use texel::{blend3, clean_depth, covered, load_attrs, Attrs};
pub use line::{set_scalar_only, take_vector_kernels_ran, VectorKernelsRan};
