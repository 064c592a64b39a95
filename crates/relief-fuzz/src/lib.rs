//! Coverage-free mutation fuzzing of the readers of hostile files: the relief asset
//! reader (`relief_core::read_asset`), the OBJ/MTL importer and the glTF/GLB importer
//! (`relief_mesh::load`).
//!
//! It runs on a stable toolchain as a plain binary (`cargo xtask fuzz [--seconds N]`
//! without nightly, docs/hostile_input.md): a seeded PRNG ([`rng`])
//! picks mutations ([`mutate`]) of small valid inputs ([`seeds`]), each mutated input goes
//! through the real reader in-process ([`targets`]), and a panic, an error message that is
//! not one line naming the file, or an allocation above the limits of the counting
//! allocator ([`alloc`]) is saved as a crash. Every crash found is kept under
//! `regressions/` and replayed by this crate's tests, which CI runs.
//!
//! Where a nightly toolchain with cargo-fuzz exists, `cargo xtask fuzz` runs the same
//! targets coverage-guided under libFuzzer instead (`fuzz/` at the repository root, which
//! reads inputs in [`targets::Setup::run_pick`]'s pick-byte form).
//!
//! The readers themselves, and the fixes, live in relief-core and relief-mesh.

pub mod alloc;
pub mod mutate;
pub mod rng;
pub mod seeds;
pub mod targets;
