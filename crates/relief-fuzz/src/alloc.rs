//! The counting global allocator the fuzz binary, the libFuzzer targets and the regression
//! test declare: relief-core's (`relief_core::testing::alloc`, one implementation for every
//! test binary of the workspace), re-exported under the name the harness uses.

pub use relief_core::testing::alloc::*;
