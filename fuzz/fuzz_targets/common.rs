//! One libFuzzer input for a relief-fuzz target, in the pick-byte form of
//! `Setup::files` (its first byte picks the seed file the rest replaces), read by
//! `Setup::run_pick`; a crash it reports (a panic, a message that is not one line naming the
//! file, an over-allocation) becomes a panic, which libFuzzer saves.

use std::sync::OnceLock;

use relief_fuzz::targets::{Outcome, Setup, Target};

pub fn run(target: Target, setup: &'static OnceLock<Setup>, data: &[u8]) {
    let setup = setup.get_or_init(|| Setup::new(target).expect("writing the seed environments"));
    if let Some((rel, Outcome::Crash(problem))) = setup.run_pick(data) {
        panic!("{} {rel}: {problem}", target.name());
    }
}
