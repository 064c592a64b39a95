//! Mutations of one input file's bytes, chosen by what the file is.
//!
//! Every kind gets the byte-level mutations (bit flips, interesting bytes and 16/32-bit
//! integers in both byte orders, chunk insertion, deletion and duplication, truncation,
//! splicing with another seed). Text formats (OBJ, MTL, JSON) also get numeric-token
//! replacement (a number becomes `1e9`, `-1`, `nan`, `inf`, `4294967296`, …) and line
//! edits. PNG chunks get their CRCs fixed after a mutation, so that most inputs reach the
//! decoder proper rather than its checksum test; a GLB's JSON and BIN chunks are mutated
//! inside the container and the container rebuilt with consistent lengths.
//!
//! Only bytes are made here; running them through a reader is [`crate::targets`]'s job.

use relief_core::export::glb_container;
use relief_core::testing::crc32;

use crate::rng::Rng;

/// What a file is, for choosing mutations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// OBJ or MTL text.
    Text,
    /// A JSON document (a relief manifest, a `.gltf`).
    Json,
    Png,
    Exr,
    Glb,
    /// Anything else (a glTF `.bin`).
    Binary,
}

impl Kind {
    /// The kind of a file, by its name.
    pub fn of(name: &str) -> Kind {
        let lower = name.to_ascii_lowercase();
        match lower.rsplit('.').next().unwrap_or("") {
            "obj" | "mtl" => Kind::Text,
            "json" | "gltf" => Kind::Json,
            "png" => Kind::Png,
            "exr" => Kind::Exr,
            "glb" => Kind::Glb,
            _ => Kind::Binary,
        }
    }
}

/// Numbers that readers get wrong: huge, negative, not finite, just past an integer type.
pub const NUMBERS: &[&str] = &[
    "1e9",
    "-1",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "infinity",
    "4294967296",
    "4294967295",
    "2147483648",
    "-2147483649",
    "18446744073709551616",
    "9223372036854775807",
    "0",
    "-0",
    "1e308",
    "1e309",
    "-1e309",
    "1e-45",
    "65536",
    "1000000000000",
    "0.5",
    "3",
    "7",
    "8",
    "1.0000001",
];

const BYTES: &[u8] = &[
    0, 1, 0x7f, 0x80, 0xfe, 0xff, b'0', b'9', b'-', b'.', b'e', b'"', b'{', b'}', b'[', b']', b',', b'\n', b'/',
];
const WORDS: &[u32] = &[
    0,
    1,
    2,
    0x7f,
    0x80,
    0xff,
    0x100,
    0x7fff,
    0x8000,
    0xffff,
    0x1_0000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    1_000_000_000,
    0xffff_fffe,
    16385,
    65537,
];

/// One to four mutations of `input`; `others` are seeds of any kind to splice from.
pub fn mutate(rng: &mut Rng, kind: Kind, input: &[u8], others: &[&[u8]]) -> Vec<u8> {
    let mut out = input.to_vec();
    let rounds = 1 + rng.below(4);
    for _ in 0..rounds {
        out = match kind {
            Kind::Text | Kind::Json if rng.chance(0.6) => text(rng, &out),
            Kind::Glb if rng.chance(0.7) => glb(rng, &out, others),
            _ => bytes(rng, &out, others),
        };
    }
    if kind == Kind::Png && rng.chance(0.9) {
        fix_png_crcs(&mut out);
    }
    out
}

/// Byte-level mutations.
pub fn bytes(rng: &mut Rng, input: &[u8], others: &[&[u8]]) -> Vec<u8> {
    let mut b = input.to_vec();
    let len = b.len();
    let at = |rng: &mut Rng| rng.below(len.max(1));
    match rng.below(10) {
        0 if len > 0 => {
            for _ in 0..1 + rng.below(8) {
                let i = at(rng);
                b[i] ^= 1 << rng.below(8);
            }
        }
        1 if len > 0 => {
            let i = at(rng);
            b[i] = *rng.pick(BYTES);
        }
        2 if len >= 4 => {
            // An interesting 16- or 32-bit integer, either byte order, often aligned.
            let v = *rng.pick(WORDS);
            let wide = rng.chance(0.7);
            let n = if wide { 4 } else { 2 };
            let mut i = rng.below(len - n + 1);
            if rng.chance(0.5) {
                i &= !3;
            }
            let raw: Vec<u8> = match (wide, rng.chance(0.5)) {
                (true, true) => v.to_le_bytes().to_vec(),
                (true, false) => v.to_be_bytes().to_vec(),
                (false, true) => (v as u16).to_le_bytes().to_vec(),
                (false, false) => (v as u16).to_be_bytes().to_vec(),
            };
            b[i..i + n].copy_from_slice(&raw);
        }
        3 if len > 0 => {
            // Truncate: often near the end, sometimes anywhere.
            let keep = if rng.chance(0.5) {
                len - 1 - rng.below(len.min(64))
            } else {
                at(rng)
            };
            b.truncate(keep);
        }
        4 if len > 1 => {
            let i = at(rng);
            let n = 1 + rng.below((len - i).min(256));
            b.drain(i..i + n);
        }
        5 => {
            // Insert random bytes, or a copy of a chunk of the input.
            let i = at(rng);
            let chunk: Vec<u8> = if len > 0 && rng.chance(0.5) {
                let s = at(rng);
                let n = 1 + rng.below((len - s).min(256));
                b[s..s + n].to_vec()
            } else {
                (0..1 + rng.below(32)).map(|_| rng.next_u64() as u8).collect()
            };
            b.splice(i..i, chunk);
        }
        6 if len > 0 => {
            // Overwrite a run with one byte.
            let i = at(rng);
            let n = 1 + rng.below((len - i).min(64));
            let v = *rng.pick(BYTES);
            b[i..i + n].fill(v);
        }
        7 if !others.is_empty() => {
            // Splice: our head, another seed's tail.
            let other = *rng.pick(others);
            let i = at(rng);
            let j = rng.below(other.len().max(1));
            b.truncate(i);
            b.extend_from_slice(other.get(j..).unwrap_or(&[]));
        }
        8 if len > 1 => {
            // Swap two chunks' bytes.
            let (i, j) = (at(rng), at(rng));
            let n = 1 + rng.below((len - i.max(j)).min(32));
            for k in 0..n {
                b.swap(i + k, j + k);
            }
        }
        _ if len > 0 => {
            let i = at(rng);
            b[i] = rng.next_u64() as u8;
        }
        _ => b.push(rng.next_u64() as u8),
    }
    b
}

/// Where the numeric tokens of a text are: runs of digits with sign, point and exponent.
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        let starts = c.is_ascii_digit() || ((c == b'-' || c == b'+' || c == b'.') && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts {
            let s = i;
            i += 1;
            while i < text.len() && (text[i].is_ascii_digit() || matches!(text[i], b'.' | b'e' | b'E' | b'-' | b'+')) {
                i += 1;
            }
            spans.push((s, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// Text-level mutations: numbers, lines, and JSON-ish tokens.
pub fn text(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    match rng.below(6) {
        0..=2 => {
            let spans = number_spans(input);
            if spans.is_empty() {
                return input.to_vec();
            }
            let mut out = input.to_vec();
            // Replace one number, sometimes several.
            let times = if rng.chance(0.2) { 1 + rng.below(8) } else { 1 };
            let mut chosen: Vec<(usize, usize)> = (0..times).map(|_| *rng.pick(&spans)).collect();
            chosen.sort();
            chosen.dedup();
            for (s, e) in chosen.into_iter().rev() {
                let mut with = rng.pick(NUMBERS).to_string();
                if rng.chance(0.1) {
                    // Index-like: a number just past the file's own range of integers.
                    with = (rng.next_u64() % 100_000).to_string();
                }
                // A JSON non-number must not always break the parse: quote it sometimes.
                if with.starts_with(|c: char| {
                    c.is_ascii_alphabetic() || c == '-' && with.len() > 1 && with.as_bytes()[1].is_ascii_alphabetic()
                }) && rng.chance(0.3)
                {
                    with = format!("\"{with}\"");
                }
                out.splice(s..e, with.into_bytes());
            }
            out
        }
        3 => {
            // Line edits: delete, duplicate or move a line.
            let mut lines: Vec<&[u8]> = input.split(|&c| c == b'\n').collect();
            if lines.is_empty() {
                return input.to_vec();
            }
            let i = rng.below(lines.len());
            match rng.below(3) {
                0 => {
                    lines.remove(i);
                }
                1 => {
                    let l = lines[i];
                    let j = rng.below(lines.len());
                    lines.insert(j, l);
                }
                _ => {
                    let j = rng.below(lines.len());
                    lines.swap(i, j);
                }
            }
            lines.join(&b'\n')
        }
        4 => {
            // A JSON/OBJ token in place of another: strings, arrays, objects, keywords.
            const TOKENS: &[&str] = &[
                "null",
                "true",
                "[]",
                "{}",
                "\"\"",
                "[1e9,1e9,1e9]",
                "\"../x\"",
                "\"+x\"",
                "-1",
                "f 1 2 3",
                "v nan 0 0",
                "\"data:,\"",
            ];
            let mut out = input.to_vec();
            let spans = number_spans(input);
            if let Some(&(s, e)) = (!spans.is_empty()).then(|| rng.pick(&spans)) {
                out.splice(s..e, rng.pick(TOKENS).bytes());
            }
            out
        }
        _ => {
            // Repeat a short piece many times: deep nesting, long lines.
            let mut out = input.to_vec();
            if input.is_empty() {
                return out;
            }
            let s = rng.below(input.len());
            let n = 1 + rng.below((input.len() - s).min(8));
            let piece = input[s..s + n].to_vec();
            let times = 1 + rng.below(200);
            let i = rng.below(out.len());
            out.splice(i..i, piece.iter().copied().cycle().take(n * times));
            out
        }
    }
}

/// Mutate a GLB's JSON or BIN chunk and rebuild the container with consistent lengths;
/// anything that does not parse as a GLB gets byte mutations.
fn glb(rng: &mut Rng, input: &[u8], others: &[&[u8]]) -> Vec<u8> {
    let Some((json, bin)) = split_glb(input) else {
        return bytes(rng, input, others);
    };
    let (json, bin) = if bin.is_none() || rng.chance(0.7) {
        let json = if rng.chance(0.7) { text(rng, json) } else { bytes(rng, json, &[]) };
        (json, bin.map(<[u8]>::to_vec))
    } else {
        (json.to_vec(), bin.map(|b| bytes(rng, b, &[])))
    };
    glb_container(&json, bin.as_deref())
}

/// The JSON and (optional) BIN chunks of a well-formed GLB.
pub fn split_glb(b: &[u8]) -> Option<(&[u8], Option<&[u8]>)> {
    let u32_at = |i: usize| b.get(i..i + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as usize);
    if b.get(0..4)? != b"glTF" {
        return None;
    }
    let json_len = u32_at(12)?;
    let json = b.get(20..20 + json_len)?;
    let rest = 20 + json_len;
    let bin = u32_at(rest).and_then(|n| b.get(rest + 8..rest + 8 + n));
    Some((json, bin))
}

/// Recompute the CRC of every whole chunk after the 8-byte PNG signature.
pub fn fix_png_crcs(b: &mut [u8]) {
    let mut i = 8;
    while i + 12 <= b.len() {
        let n = u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
        let Some(end) = (i + 8).checked_add(n).filter(|&e| e + 4 <= b.len()) else {
            return;
        };
        let crc = crc32(&b[i + 4..end]);
        b[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        i = end + 4;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_matches_the_png_reference() {
        // The CRC of the IEND chunk's type, as every PNG ends with it.
        assert_eq!(crc32(b"IEND"), 0xae42_6082);
    }

    #[test]
    fn glb_round_trips_through_split_and_build() {
        let glb = glb_container(b"{\"asset\":{}}", Some(&[1, 2, 3]));
        let (json, bin) = split_glb(&glb).unwrap();
        assert_eq!(json, b"{\"asset\":{}}");
        assert_eq!(bin, Some(&[1u8, 2, 3, 0][..]));
        assert_eq!(u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize, glb.len());
    }

    #[test]
    fn numbers_are_found_and_mutations_are_deterministic() {
        assert_eq!(number_spans(b"v 1.5 -2e3 x7"), [(2, 5), (6, 10), (12, 13)]);
        let run = |seed| {
            let mut rng = Rng::new(seed);
            (0..50)
                .map(|_| mutate(&mut rng, Kind::Text, b"v 0 0 0\nf 1 2 3\n", &[]))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }
}
