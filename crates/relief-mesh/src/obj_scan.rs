//! A pass over the OBJ text before tobj sees it.
//!
//! tobj reports a bad face index only as "face vertex index out of bounds", with no line
//! number. Some bad indices also overflow its index arithmetic: a large relative `vt` or
//! `vn` index panics in a debug build and indexes out of bounds in a release build. So
//! every face index is checked here first, against the same numbering tobj uses:
//! * `k > 0` is vertex k - 1 of the whole file;
//! * `k < 0` counts back from the vertices defined so far;
//! * `vt`/`vn` indices are ignored when the file has no `vt`/`vn` at all.
//!
//! The errors name the line and the triangle, in file order: a polygon with n corners
//! becomes the n - 2 fan triangles tobj makes. The scan also finds the non-finite
//! positions that a face uses, and the `usemtl` names.

use std::collections::HashSet;
use std::path::Path;

use crate::{MeshError, Result};

/// What the scan learnt besides "the indices are valid".
#[derive(Debug, Default)]
pub(crate) struct Scan {
    /// Distinct `usemtl` names, in order of first use.
    pub material_names: Vec<String>,
    /// Point and line elements (`p`, `l`, and `f` with fewer than three corners), which
    /// are not baked.
    pub points_and_lines: u64,
    /// `l` lines with three or more vertices. tobj would read these as polygons, so they
    /// must be removed before tobj sees the text.
    pub long_polylines: u64,
}

/// The three kinds of OBJ element a face can index.
#[derive(Clone, Copy)]
enum Kind {
    Position,
    TexCoord,
    Normal,
}

impl Kind {
    fn noun(self) -> &'static str {
        match self {
            Kind::Position => "vertex",
            Kind::TexCoord => "texture coordinate",
            Kind::Normal => "normal",
        }
    }
}

pub(crate) fn scan(path: &Path, text: &str) -> Result<Scan> {
    let malformed = |line: usize, message: String| MeshError::Malformed {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    };
    let invalid = |line: usize, message: String| MeshError::Invalid {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    };

    // Totals first: absolute indices may refer forward, as long as tobj has read the
    // vertex by the end of the object.
    let mut totals = [0usize; 3];
    for line in text.lines() {
        match line.split_whitespace().next() {
            Some("v") => totals[0] += 1,
            Some("vt") => totals[1] += 1,
            Some("vn") => totals[2] += 1,
            _ => {}
        }
    }

    let mut scan = Scan::default();
    let mut seen_names = HashSet::new();
    let mut defined = [0usize; 3];
    let mut nonfinite: HashSet<usize> = HashSet::new();
    let mut triangle = 0u64;
    for (number, line) in text.lines().enumerate() {
        let number = number + 1;
        let mut words = line.split_whitespace();
        let Some(keyword) = words.next() else { continue };
        let kind = match keyword {
            "v" => Kind::Position,
            "vt" => Kind::TexCoord,
            "vn" => Kind::Normal,
            "f" => {
                let corners = words.clone().count();
                if corners < 3 {
                    scan.points_and_lines += 1;
                    continue;
                }
                for (corner, word) in words.enumerate() {
                    // The first fan triangle that uses this corner.
                    let t = triangle + corner.saturating_sub(2) as u64;
                    let mut parts = word.split('/');
                    for kind in [Kind::Position, Kind::TexCoord, Kind::Normal] {
                        let slot = kind as usize;
                        let part = parts.next().unwrap_or("");
                        if part.is_empty() {
                            if slot == 0 {
                                return Err(malformed(number, format!("face corner {} has no vertex index", quoted(word))));
                            }
                            continue;
                        }
                        let Ok(k) = part.parse::<i64>() else {
                            return Err(malformed(number, format!("cannot parse face corner {}", quoted(word))));
                        };
                        if totals[slot] == 0 && slot > 0 {
                            continue; // tobj ignores vt/vn indices when there are none
                        }
                        let noun = kind.noun();
                        let index = if k > 0 {
                            let index = (k - 1) as usize;
                            if index >= totals[slot] {
                                return Err(invalid(
                                    number,
                                    format!("triangle {t} refers to {noun} {k} but {}", there_are(totals[slot], noun)),
                                ));
                            }
                            index
                        } else if k < 0 {
                            let Some(index) = defined[slot].checked_sub(k.unsigned_abs() as usize) else {
                                return Err(invalid(
                                    number,
                                    format!(
                                        "triangle {t} refers to {noun} {k} (relative) but it is preceded by {}",
                                        plural(defined[slot], noun)
                                    ),
                                ));
                            };
                            index
                        } else {
                            return Err(invalid(
                                number,
                                format!("triangle {t} refers to {noun} 0, but OBJ indices start at 1"),
                            ));
                        };
                        if slot == 0 && nonfinite.contains(&index) {
                            return Err(invalid(
                                number,
                                format!("triangle {t} uses vertex {}, whose position is not finite", index + 1),
                            ));
                        }
                    }
                    if parts.any(|p| !p.is_empty()) {
                        return Err(malformed(
                            number,
                            format!("face corner {} has more than three indices", quoted(word)),
                        ));
                    }
                }
                triangle += corners as u64 - 2;
                continue;
            }
            "l" => {
                scan.points_and_lines += 1;
                if words.count() >= 3 {
                    scan.long_polylines += 1;
                }
                continue;
            }
            "p" => {
                scan.points_and_lines += 1;
                continue;
            }
            "usemtl" => {
                let name = line.trim_start()["usemtl".len()..].trim();
                if !name.is_empty() && seen_names.insert(name.to_owned()) {
                    scan.material_names.push(name.to_owned());
                }
                continue;
            }
            _ => continue,
        };
        // tobj needs this many leading numbers (and would say only "position parse error").
        let needed = if let Kind::TexCoord = kind { 2 } else { 3 };
        let mut finite = true;
        for _ in 0..needed {
            match words.next().map(str::parse::<f32>) {
                Some(Ok(x)) => finite &= x.is_finite(),
                _ => return Err(malformed(number, format!("cannot parse {} {}", kind.noun(), quoted(line.trim())))),
            }
        }
        if let Kind::Position = kind {
            if !finite {
                nonfinite.insert(defined[0]);
            }
        }
        defined[kind as usize] += 1;
    }
    Ok(scan)
}

/// A piece of the file for a message: in single quotes, control characters escaped (a
/// stray carriage return must not break the message's one line), and cut after 60
/// characters.
fn quoted(text: &str) -> String {
    let mut out = String::from("'");
    for (i, c) in text.chars().enumerate() {
        if i == 60 {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out.push('\'');
    out
}

fn there_are(n: usize, noun: &str) -> String {
    let verb = if n == 1 { "is" } else { "are" };
    format!("there {verb} {}", plural(n, noun))
}

fn plural(n: usize, noun: &str) -> String {
    match (n, noun) {
        (1, _) => format!("1 {noun}"),
        (_, "vertex") => format!("{n} vertices"),
        _ => format!("{n} {noun}s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(text: &str) -> String {
        scan(Path::new("m.obj"), text).unwrap_err().to_string()
    }

    #[test]
    fn out_of_range_indices_name_the_line_and_triangle() {
        let verts = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        assert_eq!(
            message(&format!("{verts}f 1 2 3\nf 1 2 3 9\n")),
            "m.obj: line 5: triangle 2 refers to vertex 9 but there are 3 vertices"
        );
        assert_eq!(
            message(&format!("{verts}f -1 -2 -4\n")),
            "m.obj: line 4: triangle 0 refers to vertex -4 (relative) but it is preceded by 3 vertices"
        );
        assert_eq!(
            message(&format!("{verts}f 0 1 2\n")),
            "m.obj: line 4: triangle 0 refers to vertex 0, but OBJ indices start at 1"
        );
        assert_eq!(
            message(&format!("{verts}vt 0 0\nf 1/1 2/-9 3/1\n")),
            "m.obj: line 5: triangle 0 refers to texture coordinate -9 (relative) but it is preceded by 1 texture coordinate"
        );
        assert_eq!(
            message(&format!("{verts}vn 0 0 1\nf 1//1 2//1 3//4611686018427387904\n")),
            "m.obj: line 5: triangle 0 refers to normal 4611686018427387904 but there is 1 normal"
        );
    }

    #[test]
    fn parse_errors_and_non_finite_vertices() {
        assert_eq!(
            message("v 0 0 zero\n"),
            "m.obj: malformed file: line 1: cannot parse vertex 'v 0 0 zero'"
        );
        assert_eq!(
            message("v 0 0 0\nf 1 1 x\n"),
            "m.obj: malformed file: line 2: cannot parse face corner 'x'"
        );
        assert_eq!(
            message("v 0 0 0\nf 1/1/1/1 1 1\n"),
            "m.obj: malformed file: line 2: face corner '1/1/1/1' has more than three indices"
        );
        assert_eq!(
            message("v 0 0 0\nv nan 0 0\nv 1e39 0 0\nf 1 2 3\n"),
            "m.obj: line 4: triangle 0 uses vertex 2, whose position is not finite"
        );
    }

    #[test]
    fn quoted_text_stays_on_one_short_line() {
        assert_eq!(
            message("v 0\r0 0\x011\n"),
            "m.obj: malformed file: line 1: cannot parse vertex 'v 0\\r0 0\\u{1}1'"
        );
        let long = format!("v 0 0 {}x\n", "1".repeat(100));
        assert_eq!(
            message(&long),
            format!("m.obj: malformed file: line 1: cannot parse vertex 'v 0 0 {}…'", "1".repeat(54))
        );
    }

    #[test]
    fn counts_lines_points_and_materials() {
        let s = scan(
            Path::new("m.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/-1\nl 1 2\nl 1 2 3\np 1\nf 1 2\n  usemtl  a b \nusemtl c\nusemtl a b\n",
        )
        .unwrap();
        assert_eq!(s.points_and_lines, 4);
        assert_eq!(s.long_polylines, 1);
        assert_eq!(s.material_names, ["a b", "c"]);
    }
}
