//! libFuzzer target: relief-fuzz's `Obj` reader (see common.rs).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use relief_fuzz::alloc::CountingAlloc;
use relief_fuzz::targets::{Setup, Target};

mod common;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

static SETUP: OnceLock<Setup> = OnceLock::new();

fuzz_target!(|data: &[u8]| common::run(Target::Obj, &SETUP, data));
