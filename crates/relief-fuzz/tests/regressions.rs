//! Every crash the fuzzer found, replayed through the reader it crashed: each must now be
//! read or refused with one line naming the file, without a panic and without an
//! allocation above the counting allocator's limits (`src/alloc.rs`). The cases are the
//! folders under `regressions/TARGET/` (docs/hostile_input.md says how to add one).

use std::path::Path;

use relief_fuzz::alloc::CountingAlloc;
use relief_fuzz::targets::{install_panic_hook, replay, Outcome, Setup, Target};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn every_kept_crash_is_now_read_or_refused_on_one_line() {
    install_panic_hook(|| {});
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("regressions");
    let (mut replayed, mut failures) = (0, Vec::new());
    for target in Target::ALL {
        let dir = root.join(target.name());
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        let mut cases: Vec<_> = entries.flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect();
        cases.sort();
        let setup = Setup::new(target).unwrap();
        for case in cases {
            let outcome = replay(&setup, &case).unwrap();
            if matches!(outcome, Outcome::Crash(_)) {
                failures.push(format!("{}: {outcome:?}", case.display()));
            }
            println!("{}: {outcome:?}", case.display());
            replayed += 1;
        }
    }
    // The fuzz hook keeps panic messages quiet: back to the default one to report.
    drop(std::panic::take_hook());
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(replayed >= 5, "only {replayed} regression cases found under {}", root.display());
}

#[test]
fn the_seeds_are_read() {
    install_panic_hook(|| {});
    let mut failures = Vec::new();
    for target in Target::ALL {
        let setup = Setup::new(target).unwrap();
        for (e, env) in setup.envs.iter().enumerate() {
            let outcome = setup.run(e, &[]);
            if outcome != Outcome::Accepted {
                failures.push(format!("{}: {outcome:?}", env.name));
            }
        }
    }
    drop(std::panic::take_hook());
    assert!(failures.is_empty(), "{failures:#?}");
}
