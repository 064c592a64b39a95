//! The `relief-fuzz` binary: run the fuzz targets by time budget, or replay saved cases.
//!
//! ```text
//! relief-fuzz [--seconds N] [--seed S] [--targets asset,obj,gltf] [--crashes DIR]
//! relief-fuzz replay CASE_DIR...
//! relief-fuzz corpus TARGET DIR
//! relief-fuzz pick TARGET INPUT CASES_DIR
//! ```
//!
//! `corpus` writes a target's seeds in the pick-byte form the libFuzzer targets under
//! `fuzz/` read (`Setup::pick_inputs`), as their starting corpus.
//!
//! The first form is a supervisor: it runs each target in a worker process (this binary,
//! `worker …`) for its share of the seconds, and starts a new worker with the next seed
//! if one dies (an abort: a refused allocation, a panic on a thread the reader spawned).
//! It prints executions, executions per second and crashes per target. Workers keep the
//! input being read where their panic hook, allocation-refusal hook and hang watchdog can
//! save it; the mutation loop itself and the checks are in the library.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use relief_fuzz::alloc::{self, CountingAlloc};
use relief_fuzz::mutate::{self, Kind};
use relief_fuzz::rng::Rng;
use relief_fuzz::targets::{self, install_panic_hook, save_crash, Outcome, Setup, Target};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// The input being read now, for the hooks that must save it from outside the loop.
struct Current {
    target: Target,
    crashes: PathBuf,
    rel: String,
    bytes: Vec<u8>,
}

static CURRENT: Mutex<Option<Current>> = Mutex::new(None);
static EXECS: AtomicU64 = AtomicU64::new(0);

/// Save the current input as `crashes/TARGET/NAME/` (overwritten each time).
fn save_current(name: &str, why: &str) {
    let Ok(current) = CURRENT.try_lock() else { return };
    if let Some(c) = current.as_ref() {
        let case = c.crashes.join(c.target.name()).join(name);
        let _ = std::fs::remove_dir_all(&case);
        let path = case.join(&c.rel);
        let _ = std::fs::create_dir_all(path.parent().unwrap_or(&case));
        let _ = std::fs::write(&path, &c.bytes);
        let _ = std::fs::write(case.join("crash.txt"), format!("{}: {}\n{why}\n", c.target.name(), c.rel));
    }
}

fn on_panic() {
    save_current("last-panic", "the last input that panicked (the worker may have died of it)");
}

fn on_refusal(size: usize) {
    eprintln!("relief-fuzz: refusing an allocation of {size} bytes; the input is saved as last-refused-alloc");
    save_current(
        "last-refused-alloc",
        &format!("an allocation of {size} bytes was refused (the process aborted)"),
    );
}

const USAGE: &str = "usage: relief-fuzz [--seconds N] [--seed S] [--targets asset,obj,gltf] [--crashes DIR]
       relief-fuzz replay CASE_DIR...
       relief-fuzz corpus TARGET DIR
       relief-fuzz pick TARGET INPUT CASES_DIR";

/// `pick TARGET INPUT CASES_DIR`: run one libFuzzer input (pick-byte form) and, if it
/// crashes, save it as a case folder under `CASES_DIR/TARGET/` (the form `replay` and the
/// regression test read): how a libFuzzer artifact becomes a kept regression.
fn pick(args: &[String]) -> Result<ExitCode, Usage> {
    let [target, input, cases] = args else {
        return Err(Usage("pick takes a target, an input file and a cases directory".into()));
    };
    let target = Target::from_name(target).ok_or_else(|| Usage(format!("unknown target `{target}`")))?;
    let data = std::fs::read(input).map_err(|e| Usage(format!("{input}: {e}")))?;
    install_panic_hook(|| {});
    let setup = Setup::new(target).map_err(|e| Usage(format!("cannot write the seeds: {e}")))?;
    match setup.run_pick(&data) {
        Some((rel, Outcome::Crash(problem))) => {
            let bytes = &data[1..];
            let case = save_crash(Path::new(cases), target, problem.kind(), &rel, bytes, &problem.to_string())
                .map_err(|e| Usage(format!("{cases}: {e}")))?;
            println!("{}: {problem}", case.display());
            Ok(ExitCode::FAILURE)
        }
        Some((rel, outcome)) => {
            println!("{input} ({rel}): {outcome:?}");
            Ok(ExitCode::SUCCESS)
        }
        None => Err(Usage(format!("{input}: an empty input picks no file"))),
    }
}

/// `corpus TARGET DIR`: the target's seeds as libFuzzer inputs, one file each.
fn corpus(args: &[String]) -> Result<ExitCode, Usage> {
    let [target, dir] = args else {
        return Err(Usage("corpus takes a target (asset, obj, gltf) and a directory".into()));
    };
    let target = Target::from_name(target).ok_or_else(|| Usage(format!("unknown target `{target}`")))?;
    let dir = Path::new(dir);
    let write = || -> std::io::Result<usize> {
        std::fs::create_dir_all(dir)?;
        let inputs = Setup::new(target)?.pick_inputs();
        for (k, input) in inputs.iter().enumerate() {
            std::fs::write(dir.join(format!("seed-{k:03}")), input)?;
        }
        Ok(inputs.len())
    };
    match write() {
        Ok(n) => {
            println!("{n} seeds for {} in {}", target.name(), dir.display());
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("error: {}: {e}", dir.display());
            Ok(ExitCode::from(1))
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("worker") => worker(&args[1..]),
        Some("replay") => replay(&args[1..]),
        Some("corpus") => corpus(&args[1..]),
        Some("pick") => pick(&args[1..]),
        _ => supervise(&args),
    };
    match result {
        Ok(code) => code,
        Err(Usage(message)) => {
            eprintln!("error: {message}\n{USAGE}");
            ExitCode::from(2)
        }
    }
}

struct Usage(String);

struct Options {
    seconds: f64,
    seed: u64,
    targets: Vec<Target>,
    crashes: PathBuf,
}

fn parse(args: &[String]) -> Result<Options, Usage> {
    let mut o = Options {
        seconds: 60.0,
        seed: 1,
        targets: Target::ALL.to_vec(),
        crashes: PathBuf::from("target/fuzz-crashes"),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or_else(|| Usage(format!("{a} needs a value")));
        match a.as_str() {
            "--seconds" => {
                o.seconds = value()?
                    .parse()
                    .ok()
                    .filter(|s: &f64| *s > 0.0)
                    .ok_or_else(|| Usage("--seconds: a positive number".into()))?
            }
            "--seed" => o.seed = value()?.parse().map_err(|_| Usage("--seed: a whole number".into()))?,
            "--targets" | "--target" => {
                o.targets = value()?
                    .split(',')
                    .map(|t| Target::from_name(t).ok_or_else(|| Usage(format!("unknown target {t:?} (asset, obj, gltf)"))))
                    .collect::<Result<_, _>>()?
            }
            "--crashes" => o.crashes = PathBuf::from(value()?),
            other => return Err(Usage(format!("unknown argument {other:?}"))),
        }
    }
    Ok(o)
}

/// Per-target figures a worker prints on its last line.
#[derive(Default)]
struct Stats {
    execs: u64,
    accepted: u64,
    refused: u64,
    crashes: u64,
    distinct: Vec<String>,
}

fn supervise(args: &[String]) -> Result<ExitCode, Usage> {
    let o = parse(args)?;
    let exe = std::env::current_exe().map_err(|e| Usage(format!("cannot find this program: {e}")))?;
    let share = o.seconds / o.targets.len() as f64;
    println!(
        "relief-fuzz: {:.0} s over {} target(s), seed {}, crashes to {}",
        o.seconds,
        o.targets.len(),
        o.seed,
        o.crashes.display()
    );
    let mut rows = Vec::new();
    let mut any_crash = false;
    for &target in &o.targets {
        let start = Instant::now();
        let mut total = Stats::default();
        let mut deaths = 0;
        let mut seed = o.seed;
        while start.elapsed().as_secs_f64() < share - 0.5 {
            let left = share - start.elapsed().as_secs_f64();
            let out = Command::new(&exe)
                .args([
                    "worker",
                    "--targets",
                    target.name(),
                    "--seed",
                    &seed.to_string(),
                    "--seconds",
                    &format!("{left:.2}"),
                    "--crashes",
                ])
                .arg(&o.crashes)
                .stderr(std::process::Stdio::inherit())
                .output();
            let out = match out {
                Ok(out) => out,
                Err(e) => return Err(Usage(format!("cannot run a worker: {e}"))),
            };
            let text = String::from_utf8_lossy(&out.stdout);
            for line in text.lines() {
                if let Some(rest) = line.strip_prefix("crash ") {
                    total.distinct.push(rest.to_owned());
                    println!("  {}: {rest}", target.name());
                } else if let Some(rest) = line.strip_prefix("stats ") {
                    let n: Vec<u64> = rest.split_whitespace().filter_map(|w| w.parse().ok()).collect();
                    if let [execs, accepted, refused, crashes] = n[..] {
                        total.execs += execs;
                        total.accepted += accepted;
                        total.refused += refused;
                        total.crashes += crashes;
                    }
                }
            }
            if !out.status.success() {
                deaths += 1;
                println!(
                    "  {}: worker (seed {seed}) died: {}; its input is in {}",
                    target.name(),
                    out.status,
                    o.crashes.join(target.name()).display()
                );
            }
            seed = seed.wrapping_add(1_000_003);
        }
        let secs = start.elapsed().as_secs_f64();
        any_crash |= total.crashes > 0 || deaths > 0;
        rows.push(format!(
            "| {} | {secs:.0} | {} | {:.0} | {} | {} | {} | {deaths} |",
            target.name(),
            total.execs,
            total.execs as f64 / secs,
            total.accepted,
            total.refused,
            total.crashes
        ));
    }
    println!("\n| target | seconds | execs | execs/s | accepted | refused | crashing inputs | worker deaths |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in rows {
        println!("{r}");
    }
    Ok(if any_crash { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

/// Signature of a crash: its kind and, for a panic, its place; for a message, its words
/// without numbers or paths. One input is saved per signature.
fn signature(setup: &Setup, problem: &targets::Problem) -> String {
    let text = match problem {
        targets::Problem::Panic(m) => m.rsplit(" at ").next().unwrap_or(m).to_owned(),
        // The words before any quoted text from the file.
        targets::Problem::Message(m) => m
            .replace(&*setup.root().to_string_lossy(), "ROOT")
            .split(['\'', '"'])
            .next()
            .unwrap_or("")
            .to_owned(),
        targets::Problem::Alloc(_) => String::new(),
    };
    let text: String = text.chars().map(|c| if c.is_ascii_digit() { '#' } else { c }).collect();
    format!("{} {text}", problem.kind())
}

fn worker(args: &[String]) -> Result<ExitCode, Usage> {
    let o = parse(args)?;
    let [target] = o.targets[..] else {
        return Err(Usage("a worker runs one target".into()));
    };
    install_panic_hook(on_panic);
    alloc::set_refusal_hook(on_refusal);
    let setup = Setup::new(target).map_err(|e| Usage(format!("cannot write the seeds: {e}")))?;
    // (environment, file) pairs to mutate, each with its corpus (seed first).
    let mut slots: Vec<(usize, usize, Kind, Vec<Vec<u8>>)> = Vec::new();
    for (e, env) in setup.envs.iter().enumerate() {
        for (f, file) in env.files.iter().enumerate().filter(|(_, f)| f.mutable) {
            slots.push((e, f, Kind::of(&file.rel), vec![file.bytes.clone()]));
        }
    }
    let seeds: Vec<(Kind, Vec<u8>)> = slots.iter().map(|s| (s.2, s.3[0].clone())).collect();
    let mut rng = Rng::new(o.seed);
    let deadline = Instant::now() + Duration::from_secs_f64(o.seconds);
    std::thread::spawn(watchdog);
    let mut stats = Stats::default();
    let mut seen_messages = std::collections::HashSet::new();
    let mut signatures = std::collections::HashSet::new();
    while Instant::now() < deadline {
        let s = rng.below(slots.len());
        let (e, f, kind) = (slots[s].0, slots[s].1, slots[s].2);
        let base = rng.pick(&slots[s].3).clone();
        let others: Vec<&[u8]> = seeds.iter().filter(|(k, _)| *k == kind).map(|(_, b)| &b[..]).collect();
        let mut input = mutate::mutate(&mut rng, kind, &base, &others);
        input.truncate(1 << 20);
        let rel = setup.envs[e].files[f].rel.clone();
        if let Ok(mut c) = CURRENT.lock() {
            *c = Some(Current {
                target,
                crashes: o.crashes.clone(),
                rel: rel.clone(),
                bytes: input.clone(),
            });
        }
        let outcome = setup.run(e, &[(rel.clone(), input.clone())]);
        EXECS.fetch_add(1, Ordering::Relaxed);
        stats.execs += 1;
        match outcome {
            Outcome::Accepted => {
                stats.accepted += 1;
                // Valid variants are kept to mutate further (a crude stand-in for coverage).
                if slots[s].3.len() < 64 && input != base {
                    slots[s].3.push(input);
                }
            }
            Outcome::Refused(message) => {
                stats.refused += 1;
                // A new kind of refusal is a new path through the reader: keep the input.
                let words: String = message
                    .replace(&*setup.root().to_string_lossy(), "")
                    .chars()
                    .filter(|c| !c.is_ascii_digit())
                    .collect();
                if seen_messages.len() < 4096 && seen_messages.insert(words) && slots[s].3.len() < 256 {
                    slots[s].3.push(input);
                }
            }
            Outcome::Crash(problem) => {
                stats.crashes += 1;
                let sig = signature(&setup, &problem);
                if signatures.insert(sig.clone()) {
                    match save_crash(&o.crashes, target, problem.kind(), &rel, &input, &problem.to_string()) {
                        Ok(case) => println!("crash {} {}", case.display(), problem),
                        Err(err) => println!("crash (not saved: {err}) {problem}"),
                    }
                }
            }
        }
    }
    if let Ok(mut c) = CURRENT.lock() {
        *c = None;
    }
    println!("stats {} {} {} {}", stats.execs, stats.accepted, stats.refused, stats.crashes);
    Ok(ExitCode::SUCCESS)
}

/// Ends the worker when one input has been read for over 20 seconds (a hang), after
/// saving it.
fn watchdog() {
    let mut last = (EXECS.load(Ordering::Relaxed), Instant::now());
    loop {
        std::thread::sleep(Duration::from_millis(500));
        let now = EXECS.load(Ordering::Relaxed);
        if now != last.0 {
            last = (now, Instant::now());
        } else if last.1.elapsed() > Duration::from_secs(20) {
            eprintln!("relief-fuzz: one input has run for 20 s; saved as last-hang");
            save_current("last-hang", "this input ran for over 20 seconds (a hang)");
            std::process::exit(3);
        }
    }
}

fn replay(cases: &[String]) -> Result<ExitCode, Usage> {
    if cases.is_empty() {
        return Err(Usage("replay needs a case folder".into()));
    }
    install_panic_hook(|| {});
    let mut bad = false;
    for case in cases {
        let case = Path::new(case);
        // CASES/TARGET/NAME: the target is the parent folder's name.
        let target = case
            .parent()
            .and_then(|p| p.file_name())
            .and_then(|n| Target::from_name(&n.to_string_lossy()))
            .ok_or_else(|| Usage(format!("{}: not under a folder named asset, obj or gltf", case.display())))?;
        let setup = Setup::new(target).map_err(|e| Usage(format!("cannot write the seeds: {e}")))?;
        match targets::replay(&setup, case) {
            Ok(outcome) => {
                bad |= matches!(outcome, Outcome::Crash(_));
                println!("{}: {outcome:?}", case.display());
            }
            Err(e) => return Err(Usage(e.to_string())),
        }
    }
    Ok(if bad { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}
