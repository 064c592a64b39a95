//! MTL material libraries: reading them, and finding the files they name.
//!
//! Real MTL files are less tidy than the format description. 3ds Max indents its
//! statements, and tobj reads `map_Kd` only at the start of a line. MilkShape writes
//! Windows paths such as `.\wal67ar_small.jpg`. Exporters also write absolute paths from
//! the author's machine. So lines are un-indented before tobj parses them, and a named
//! file that cannot be found where it says is looked for by name beside the library.

use std::io::Cursor;
use std::path::{Path, PathBuf};

/// Materials and their index by name, as tobj returns them. (The map type depends on
/// tobj's features, so it is taken from tobj's own result type.)
pub(crate) type Materials = <tobj::MTLLoadResult as Success>::Value;

pub(crate) trait Success {
    type Value;
}

impl<T, E> Success for Result<T, E> {
    type Value = T;
}

/// Parse one `.mtl` file. The error is a sentence that names the file.
pub(crate) fn read_library(path: &Path) -> Result<Materials, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read material library: {e}", path.display()))?;
    // Lossy: a Latin-1 comment or material name should not lose the whole library.
    let text = String::from_utf8_lossy(&bytes);
    let mut unindented = String::with_capacity(text.len());
    for line in text.lines() {
        unindented.push_str(line.trim_start());
        unindented.push('\n');
    }
    tobj::load_mtl_buf(&mut Cursor::new(unindented.as_bytes()))
        .map_err(|e| format!("{}: cannot parse material library: {e}", path.display()))
}

/// Find a file named in an OBJ or MTL file, relative to that file's directory `dir`.
/// Backslashes are separators (files written on Windows), and a missing path falls back
/// to the bare file name in `dir`, matched without regard to case. If nothing is found,
/// the error holds the path that was looked for first, for the warning.
pub(crate) fn resolve(dir: &Path, written: &str) -> Result<PathBuf, PathBuf> {
    let written = written.trim().replace('\\', "/");
    let direct = dir.join(&written);
    if direct.is_file() {
        return Ok(direct);
    }
    let Some(name) = Path::new(&written).file_name() else {
        return Err(direct);
    };
    let beside = dir.join(name);
    if beside.is_file() {
        return Ok(beside);
    }
    let name = name.to_string_lossy().to_lowercase();
    let found = std::fs::read_dir(dir).ok().and_then(|entries| {
        entries
            .flatten()
            .map(|e| e.path())
            .find(|p| p.is_file() && p.file_name().is_some_and(|f| f.to_string_lossy().to_lowercase() == name))
    });
    found.ok_or(direct)
}

/// A `map_Kd` statement: the file name and the one option that matters here.
#[derive(Debug, PartialEq)]
pub(crate) struct TextureStatement<'a> {
    pub file: &'a str,
    /// `-clamp on`: the texture is clamped instead of repeated.
    pub clamp: bool,
}

/// Split `[options] file` as written after `map_Kd`. Options take a fixed number of
/// arguments, except `-o`, `-s` and `-t`, which take one to three numbers. The file
/// name is the rest of the line, because it may contain spaces. Returns `None` when
/// no file name is left.
pub(crate) fn parse_texture_statement(text: &str) -> Option<TextureStatement<'_>> {
    let mut clamp = false;
    let mut words = text.split_whitespace().peekable();
    while let Some(&word) = words.peek() {
        let fixed = match word {
            "-blendu" | "-blendv" | "-bm" | "-boost" | "-cc" | "-clamp" | "-imfchan" | "-texres" | "-type" => 1,
            "-mm" => 2,
            "-o" | "-s" | "-t" => 0,
            _ if word.starts_with('-') && word.len() > 1 && word[1..].parse::<f32>().is_err() => 0,
            _ => break,
        };
        words.next();
        if fixed == 0 {
            // Up to three numbers (an unknown option: any numbers that follow).
            for _ in 0..3 {
                if words.next_if(|w| w.parse::<f32>().is_ok()).is_none() {
                    break;
                }
            }
        }
        for _ in 0..fixed {
            let argument = words.next()?;
            if word == "-clamp" {
                clamp = argument.eq_ignore_ascii_case("on");
            }
        }
    }
    let first = words.next()?;
    // `first` is a subslice of `text`; the file name runs from it to the end of the line.
    let start = first.as_ptr() as usize - text.as_ptr() as usize;
    Some(TextureStatement {
        file: text[start..].trim_end(),
        clamp,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> Option<&str> {
        parse_texture_statement(text).map(|s| s.file)
    }

    #[test]
    fn options_are_stripped() {
        assert_eq!(file("wood.png"), Some("wood.png"));
        assert_eq!(file("-bm 1.0 wood.png"), Some("wood.png"));
        assert_eq!(file("-o 0.5 0.5 -s 2 -mm 0 1 my wood.png"), Some("my wood.png"));
        assert_eq!(file("-s 1 1 1 -t 0 0 0 .\\wood.jpg"), Some(".\\wood.jpg"));
        assert_eq!(
            file("-blendu on -blendv off -bm 0.2 -imfchan r -texres 512 -type sphere wood.png"),
            Some("wood.png")
        );
        assert_eq!(file("-bm 1.0"), None);
        assert_eq!(file(""), None);
        assert_eq!(
            parse_texture_statement("-clamp on a.png"),
            Some(TextureStatement {
                file: "a.png",
                clamp: true
            })
        );
        assert_eq!(
            parse_texture_statement("-clamp off a.png"),
            Some(TextureStatement {
                file: "a.png",
                clamp: false
            })
        );
    }

    #[test]
    fn windows_paths_and_case_resolve() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("Wood.JPG"), b"x").unwrap();
        std::fs::create_dir(dir.path().join("tex")).unwrap();
        std::fs::write(dir.path().join("tex/a.png"), b"x").unwrap();
        assert_eq!(resolve(dir.path(), ".\\tex\\a.png"), Ok(dir.path().join("./tex/a.png")));
        assert_eq!(resolve(dir.path(), "C:\\Users\\me\\Wood.JPG"), Ok(dir.path().join("Wood.JPG")));
        assert_eq!(resolve(dir.path(), ".\\wood.jpg"), Ok(dir.path().join("Wood.JPG")));
        assert_eq!(resolve(dir.path(), "missing.png"), Err(dir.path().join("missing.png")));
    }
}
