//! Support shared by the workspace's tests and its fuzzer, not part of the format API:
//! the sample relief object ([`sample_object`]), a counting global allocator
//! ([`alloc`]) and PNG headers that claim another size ([`png_claiming`]).
//!
//! It lives here, at the bottom of the dependency order, so that relief-core's own tests,
//! relief-mesh's, relief-warp's and relief-fuzz can all use one implementation.

pub mod alloc;
mod png;
mod sample;

pub use png::{crc32, png_claiming};
pub use sample::sample_object;
