//! The three fuzz targets and what counts as a crash.
//!
//! A [`Setup`] writes a target's seed environments ([`crate::seeds`]) under a temporary
//! root. [`Setup::run`] puts one mutated file in place, calls the real reader in-process
//! (`relief_core::read_asset` or `relief_mesh::load`) under `catch_unwind`, and puts the
//! original bytes back. The input is a crash ([`Problem`]) when the reader panics, when its
//! error spans several lines or does not name the file (the path of the environment it
//! read), or when it allocated above [`crate::alloc`]'s limits. Anything else, accepted or
//! refused, is fine.
//!
//! Crashes are saved as a folder holding the environment-relative files that differ from
//! the seed, and a `crash.txt` saying why; [`replay`] runs such a folder again (the
//! regression test does it for every folder kept under `regressions/`).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::alloc;
use crate::seeds::{self, Env};

/// A reader under test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `relief_core::read_asset` on a relief asset directory.
    Asset,
    /// `relief_mesh::load` on an OBJ with its MTL library and texture.
    Obj,
    /// `relief_mesh::load` on a glTF or GLB.
    Gltf,
}

impl Target {
    pub const ALL: [Target; 3] = [Target::Asset, Target::Obj, Target::Gltf];

    pub fn name(self) -> &'static str {
        match self {
            Target::Asset => "asset",
            Target::Obj => "obj",
            Target::Gltf => "gltf",
        }
    }

    pub fn from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }

    fn envs(self) -> Vec<Env> {
        match self {
            Target::Asset => seeds::asset_envs(),
            Target::Obj => seeds::obj_envs(),
            Target::Gltf => seeds::gltf_envs(),
        }
    }
}

/// Why an input is a crash.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Problem {
    /// The reader panicked (the message and where).
    Panic(String),
    /// The error message spans several lines or does not name the file.
    Message(String),
    /// The reader allocated above the limits.
    Alloc(alloc::Usage),
}

impl Problem {
    /// A short word for file names: `panic`, `message`, `alloc`.
    pub fn kind(&self) -> &'static str {
        match self {
            Problem::Panic(_) => "panic",
            Problem::Message(_) => "message",
            Problem::Alloc(_) => "alloc",
        }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Problem::Panic(m) => write!(f, "panic: {m}"),
            Problem::Message(m) => write!(f, "bad error message: {m:?}"),
            Problem::Alloc(u) => write!(
                f,
                "over-allocation: largest single allocation {} bytes, peak {} bytes live (limits {} and {})",
                u.largest,
                u.peak,
                alloc::SINGLE_LIMIT,
                alloc::TOTAL_LIMIT
            ),
        }
    }
}

/// How the reader answered one input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// It read the input.
    Accepted,
    /// It refused the input with a good one-line error (the message).
    Refused(String),
    /// A crash.
    Crash(Problem),
}

static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Install a panic hook that keeps the last panic's message and place (for
/// [`Problem::Panic`]) instead of printing it, then calls `also` (the fuzz binary saves the
/// input there: a panic on a thread the reader spawned may abort the process). Install
/// it before the first OBJ import: that importer's own quiet hook chains to this one.
pub fn install_panic_hook(also: fn()) {
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(no message)".into());
        let place = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        if let Ok(mut last) = LAST_PANIC.lock() {
            *last = Some(format!("{message}{place}"));
        }
        also();
    }));
}

/// A target's seed environments written under a temporary root.
pub struct Setup {
    pub target: Target,
    root: tempfile::TempDir,
    pub envs: Vec<Env>,
}

impl Setup {
    pub fn new(target: Target) -> std::io::Result<Setup> {
        let root = tempfile::Builder::new().prefix("relief-fuzz-").tempdir()?;
        let envs = target.envs();
        for f in envs.iter().flat_map(|e| &e.files) {
            write(&root.path().join(&f.rel), &f.bytes)?;
        }
        Ok(Setup { target, root, envs })
    }

    pub fn root(&self) -> &Path {
        self.root.path()
    }

    /// Run the reader on environment `env` with the files `overlay` (environment-relative
    /// path, bytes) in place of the seed's, then restore the seed's files (and remove
    /// files the seed lacks).
    pub fn run(&self, env: usize, overlay: &[(String, Vec<u8>)]) -> Outcome {
        let env = &self.envs[env];
        for (rel, bytes) in overlay {
            if let Err(e) = write(&self.root().join(rel), bytes) {
                panic!("writing {rel}: {e}");
            }
        }
        let outcome = self.read(env);
        for (rel, _) in overlay {
            let path = self.root().join(rel);
            match env.files.iter().find(|f| &f.rel == rel) {
                Some(seed) => write(&path, &seed.bytes).expect("restoring a seed file"),
                None => {
                    let _ = std::fs::remove_file(&path);
                }
            }
        }
        outcome
    }

    fn read(&self, env: &Env) -> Outcome {
        let entry = self.root().join(&env.entry);
        let named = self.root().join(&env.name);
        if let Ok(mut last) = LAST_PANIC.lock() {
            *last = None;
        }
        alloc::reset();
        let target = self.target;
        let result = std::panic::catch_unwind(|| -> Result<(), String> {
            match target {
                Target::Asset => relief_core::read_asset(&entry).map(drop).map_err(|e| e.to_string()),
                Target::Obj | Target::Gltf => relief_mesh::load(&entry, &Default::default()).map(drop).map_err(|e| e.to_string()),
            }
        });
        let usage = alloc::usage();
        match result {
            Err(payload) => {
                let message = LAST_PANIC.lock().ok().and_then(|mut l| l.take()).unwrap_or_else(|| {
                    payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_default()
                });
                Outcome::Crash(Problem::Panic(message))
            }
            Ok(_) if usage.over() => Outcome::Crash(Problem::Alloc(usage)),
            Ok(Ok(())) => Outcome::Accepted,
            Ok(Err(message)) => {
                if message.contains('\n') || message.contains('\r') || !message.contains(&*named.to_string_lossy()) {
                    Outcome::Crash(Problem::Message(message))
                } else {
                    Outcome::Refused(message)
                }
            }
        }
    }

    /// Every seed file as (environment index, environment-relative path), environments in
    /// order and each one's files in order: how a one-byte pick names a file (the
    /// libFuzzer targets under `fuzz/` read their input as that byte and the file's bytes).
    pub fn files(&self) -> Vec<(usize, &str)> {
        self.envs
            .iter()
            .enumerate()
            .flat_map(|(e, env)| env.files.iter().map(move |f| (e, f.rel.as_str())))
            .collect()
    }

    /// The seeds in the pick-byte form of [`files`](Self::files): each seed file's index
    /// (mod 256) followed by its bytes.
    pub fn pick_inputs(&self) -> Vec<Vec<u8>> {
        let files = self.envs.iter().flat_map(|env| &env.files);
        files.enumerate().map(|(k, f)| [&[k as u8][..], &f.bytes].concat()).collect()
    }

    /// Run one pick-byte input (see [`files`](Self::files)); an empty input reads nothing.
    pub fn run_pick(&self, data: &[u8]) -> Option<(String, Outcome)> {
        let (&pick, bytes) = data.split_first()?;
        let files = self.files();
        let (env, rel) = files[pick as usize % files.len()];
        let rel = rel.to_string();
        let outcome = self.run(env, &[(rel.clone(), bytes.to_vec())]);
        Some((rel, outcome))
    }

    /// The environment whose name is `name`.
    pub fn env_named(&self, name: &str) -> Option<usize> {
        self.envs.iter().position(|e| e.name == name)
    }
}

fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)?;
    }
    std::fs::write(path, bytes)
}

/// FNV-1a, 64 bits: a stable name for a crashing input.
pub fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for p in parts {
        for &b in *p {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

/// Save a crashing input under `dir/TARGET/KIND-HASH/` (the file at its environment-
/// relative path, and `crash.txt` saying why). Returns the folder.
pub fn save_crash(dir: &Path, target: Target, kind: &str, rel: &str, bytes: &[u8], why: &str) -> std::io::Result<PathBuf> {
    let id = format!("{kind}-{:016x}", fnv1a(&[rel.as_bytes(), bytes]));
    let case = dir.join(target.name()).join(id);
    write(&case.join(rel), bytes)?;
    std::fs::write(case.join("crash.txt"), format!("{}: {rel}\n{why}\n", target.name()))?;
    Ok(case)
}

/// The files of a saved case: every file below `case`'s subfolders, as
/// (environment-relative path, bytes). Files directly in `case` are notes.
pub fn case_files(case: &Path) -> std::io::Result<Vec<(String, Vec<u8>)>> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<(String, Vec<u8>)>) -> std::io::Result<()> {
        let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<Result<_, _>>()?;
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            let path = e.path();
            if path.is_dir() {
                walk(base, &path, out)?;
            } else if dir != base {
                let rel = path.strip_prefix(base).expect("below base").to_string_lossy().replace('\\', "/");
                out.push((rel, std::fs::read(&path)?));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(case, case, &mut out)?;
    Ok(out)
}

/// Run a saved case (see [`save_crash`]) through `setup`'s reader.
pub fn replay(setup: &Setup, case: &Path) -> std::io::Result<Outcome> {
    let files = case_files(case)?;
    let env_name = files.first().and_then(|(rel, _)| rel.split('/').next()).unwrap_or("");
    let Some(env) = setup.env_named(env_name) else {
        return Err(std::io::Error::other(format!(
            "{}: no environment named {env_name:?}",
            case.display()
        )));
    };
    Ok(setup.run(env, &files))
}
