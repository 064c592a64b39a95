//! What makes a build incremental and hermetic: content hashes of every input, the key of
//! an object's asset, the build record kept beside it, and the Make-format depfile.
//!
//! An object's key hashes the tool version, the scene's description of the object and of
//! how it is seen (not the other objects), and the content of every file its import read
//! (and whether each file it named but could not read is still absent). The record
//! `OUT/NAME.build.json` keeps the key and those files' hashes, so the next build can tell
//! without importing whether anything changed. Paths in records are relative to the scene
//! file's directory, so a build moved elsewhere keeps its keys. The command writes records
//! and depfiles with `relief_core::write_file_atomic`.

use std::path::{Path, PathBuf};

use relief_core::Face;
use serde::{Deserialize, Serialize};

/// One input file and the hash of its bytes (`None`: it could not be read).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputRecord {
    /// Relative to the scene file's directory where it lies below it, else as given.
    pub path: String,
    pub hash: Option<String>,
}

/// One measured rung of the resolution ladder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    pub resolution: u32,
    /// Pooled over the critical eyes; capped at 200 dB (identical images).
    pub psnr_common_db: f64,
    pub iou: f64,
    pub meets: bool,
    /// The mesh drawn at one sample per pixel, against the same reference: what a
    /// one-sample render of these views can reach at all.
    pub mesh_psnr_common_db: f64,
}

/// What a build leaves beside an asset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildRecord {
    pub tool: String,
    pub key: String,
    /// Every file the import read, with its hash.
    pub inputs: Vec<InputRecord>,
    /// Files the model names that were absent.
    pub missing: Vec<InputRecord>,
    pub resolution: u32,
    pub faces: Vec<Face>,
    /// Empty when the resolution was not measured (`--no-measure`).
    pub measured: Vec<Measured>,
}

/// `blake3:` + hex of a file's bytes, or `None` when it cannot be read.
pub fn hash_file(path: &Path) -> Option<String> {
    std::fs::read(path).ok().map(|b| format!("blake3:{}", blake3::hash(&b).to_hex()))
}

/// `path` relative to `dir` with `/` separators when it lies below it, else as given.
pub fn relative(dir: &Path, path: &Path) -> String {
    match path.strip_prefix(dir) {
        Ok(rel) => rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join("/"),
        Err(_) => path.to_string_lossy().into_owned(),
    }
}

/// Input records for files, hashed now.
pub fn records(dir: &Path, files: &[PathBuf]) -> Vec<InputRecord> {
    files
        .iter()
        .map(|f| InputRecord {
            path: relative(dir, f),
            hash: hash_file(f),
        })
        .collect()
}

/// The key of an object's asset: the tool, the object's part of the scene (any JSON value
/// that is the same exactly when the scene asks for the same asset) and its inputs.
pub fn object_key(tool: &str, description: &serde_json::Value, inputs: &[InputRecord], missing: &[InputRecord]) -> String {
    let all = serde_json::json!({ "tool": tool, "scene": description, "inputs": inputs, "missing": missing });
    format!("blake3:{}", blake3::hash(all.to_string().as_bytes()).to_hex())
}

/// Where the record of object `name` lives.
pub fn record_path(out: &Path, name: &str) -> PathBuf {
    out.join(format!("{name}.build.json"))
}

/// The record, when there is a readable one.
pub fn read_record(path: &Path) -> Option<BuildRecord> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// Whether a record still describes what the scene asks for: same tool, and the key
/// recomputed from the recorded files as they are now (and the scene's description) equal.
pub fn still_valid(record: &BuildRecord, dir: &Path, tool: &str, description: &serde_json::Value) -> bool {
    let rehash = |r: &[InputRecord]| -> Vec<InputRecord> {
        r.iter()
            .map(|i| InputRecord {
                path: i.path.clone(),
                hash: hash_file(&dir.join(&i.path)),
            })
            .collect()
    };
    record.tool == tool && object_key(tool, description, &rehash(&record.inputs), &rehash(&record.missing)) == record.key
}

/// A Make-format dependency file: one rule per target, prerequisites escaped for Make
/// (spaces, `#`, `$`), one per continued line.
pub fn depfile(rules: &[(PathBuf, Vec<PathBuf>)]) -> String {
    let escape = |p: &Path| {
        let s = p.to_string_lossy();
        let mut out = String::with_capacity(s.len());
        for c in s.chars() {
            match c {
                ' ' => out.push_str("\\ "),
                '#' => out.push_str("\\#"),
                '$' => out.push_str("$$"),
                _ => out.push(c),
            }
        }
        out
    };
    let mut text = String::new();
    for (target, prerequisites) in rules {
        text.push_str(&escape(target));
        text.push(':');
        for p in prerequisites {
            text.push_str(" \\\n  ");
            text.push_str(&escape(p));
        }
        text.push('\n');
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_changes_with_any_input_byte_and_with_the_description() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.obj"), dir.path().join("tex.png"));
        std::fs::write(&a, "v 0 0 0").unwrap();
        std::fs::write(&b, "png").unwrap();
        let missing = vec![dir.path().join("gone.png")];
        let desc = serde_json::json!({"resolution": 1});
        let files = [a.clone(), b.clone()];
        let key = object_key("t", &desc, &records(dir.path(), &files), &records(dir.path(), &missing));
        let record = BuildRecord {
            tool: "t".into(),
            key,
            inputs: records(dir.path(), &files),
            missing: records(dir.path(), &missing),
            resolution: 64,
            faces: vec![Face::PosX],
            measured: vec![],
        };
        assert_eq!(record.inputs[1].path, "tex.png");
        assert_eq!(relative(Path::new("/a/b"), Path::new("/a/b/c/d.png")), "c/d.png");
        assert_eq!(relative(Path::new("/a/b"), Path::new("/x/y.png")), "/x/y.png");
        assert!(still_valid(&record, dir.path(), "t", &desc));
        assert!(!still_valid(&record, dir.path(), "u", &desc));
        assert!(!still_valid(&record, dir.path(), "t", &serde_json::json!({"resolution": 2})));
        std::fs::write(&b, "pnh").unwrap();
        assert!(!still_valid(&record, dir.path(), "t", &desc));
        std::fs::write(&b, "png").unwrap();
        assert!(still_valid(&record, dir.path(), "t", &desc));
        // A named file that appears changes the key too.
        std::fs::write(&missing[0], "new").unwrap();
        assert!(!still_valid(&record, dir.path(), "t", &desc));
    }

    #[test]
    fn depfiles_escape_what_make_would_misread() {
        let text = depfile(&[(
            PathBuf::from("out/a b.relief/manifest.json"),
            vec![PathBuf::from("m$1#.obj"), PathBuf::from("t.png")],
        )]);
        assert_eq!(text, "out/a\\ b.relief/manifest.json: \\\n  m$$1\\#.obj \\\n  t.png\n");
    }
}
