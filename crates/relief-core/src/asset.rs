//! Reading and writing the `NAME.relief/` asset directory (specified in `docs/format.md`).
//!
//! Writes are atomic: everything goes into a hidden temporary directory beside the target,
//! which replaces the target by rename only once complete. Reads validate everything and
//! return a typed [`AssetError`] naming the offending file.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use exr::prelude::{f16, Encoding, Image, LineOrder, SpecificChannels, Vec2, WritableImage};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::asset_lock::{parent_and_name, AssetLock};
use crate::error::{AssetError, Result};
use crate::texel_codec;
use crate::{BakeRecord, Face, FaceRecord, ReliefBox, ReliefObject, ReliefTexture, SourceRecord, MAX_LAYERS};

pub const FORMAT_NAME: &str = "relief-texture";
pub const FORMAT_VERSION: u32 = 5;
/// Versions the reader accepts: 1 (no stored levels of detail; they are made on reading),
/// 2 and 3 (no local origin: the box is in the model file's coordinates), 4 (no compact
/// normal-depth, [`DepthPrecision::Oct16`]) and [`FORMAT_VERSION`].
const OLDEST_VERSION: u32 = 1;
pub const MANIFEST_FILE: &str = "relief.json";

/// Tolerance on |normal| − 1 when reading (f16 storage rounds components to ~1e-3).
const UNIT_TOLERANCE: f32 = 1e-2;
/// Tolerance on a face frame recomputed from the box, relative to the texel size.
const FRAME_TOLERANCE: f64 = 1e-6;

/// How the normal-depth images are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DepthPrecision {
    /// `FACE.normal_depth.exr`, f32 channels.
    #[default]
    F32,
    /// `FACE.normal_depth.exr`, f16 channels.
    F16,
    /// `FACE.normal_depth.png`, 16-bit RGB in the compact encoding
    /// ([`crate::texel_codec`]): R, G the octahedral normal, B the unorm16 depth (version 5).
    Oct16,
}

/// The first version with [`DepthPrecision::Oct16`].
const COMPACT_VERSION: u32 = 5;

#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions {
    pub precision: DepthPrecision,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format: String,
    version: u32,
    source: SourceRecord,
    bake: BakeRecord,
    #[serde(rename = "box")]
    relief_box: BoxRecord,
    normal_depth_precision: DepthPrecision,
    faces: Vec<ManifestFace>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxRecord {
    /// The local frame's origin in the model file's coordinates (version 4; absent: zero).
    #[serde(default, skip_serializing_if = "is_origin")]
    origin: DVec3,
    min: DVec3,
    max: DVec3,
    texel_size: f64,
    texels: [u32; 3],
}

// (flatten and deny_unknown_fields do not combine in serde.)
#[derive(Serialize, Deserialize)]
struct ManifestFace {
    #[serde(flatten)]
    record: FaceRecord,
    /// 0: the face's first surface; k: the k-th layer behind it. Omitted for 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    layer: u32,
    /// Level of detail: 0 for the base, k for the level on `FaceFrame::level(k)`. Omitted for 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    level: u32,
    color: String,
    normal_depth: String,
}

fn is_origin(v: &DVec3) -> bool {
    *v == DVec3::ZERO
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

/// `px`; `px.layerK` for the K-th layer behind the first; `.lodK` after either for level K.
fn file_stem(face: Face, layer: u32, level: u32) -> String {
    let mut stem = face.file_stem().to_string();
    if layer > 0 {
        stem += &format!(".layer{layer}");
    }
    if level > 0 {
        stem += &format!(".lod{level}");
    }
    stem
}

fn color_file(face: Face, layer: u32, level: u32) -> String {
    format!("{}.color.png", file_stem(face, layer, level))
}

fn normal_depth_file(face: Face, layer: u32, level: u32, precision: DepthPrecision) -> String {
    let ext = if precision == DepthPrecision::Oct16 { "png" } else { "exr" };
    format!("{}.normal_depth.{ext}", file_stem(face, layer, level))
}

/// Write `object` to the directory `path` (conventionally `NAME.relief`), replacing any
/// existing asset there only once the new one is complete. Takes the path's
/// [`AssetLock`] for the write; a caller that holds it for a whole bake uses
/// [`write_asset_locked`].
pub fn write_asset(path: &Path, object: &ReliefObject, options: WriteOptions) -> Result<()> {
    write_asset_locked(&AssetLock::acquire(path)?, object, options)
}

/// [`write_asset`] to the path of a lock the caller holds.
///
/// The asset is written into a hidden sibling directory and then swapped with the old one
/// in one atomic exchange (Linux `renameat2(RENAME_EXCHANGE)`; elsewhere two renames), so a
/// writer killed at any moment leaves either the old asset or the new one at the path,
/// never a part. Leftovers of killed writers are swept first.
pub fn write_asset_locked(lock: &AssetLock, object: &ReliefObject, options: WriteOptions) -> Result<()> {
    let path = lock.asset();
    let (parent, name) = parent_and_name(path)?;
    if path.is_file() {
        return Err(AssetError::invalid(path, "exists and is a file, not a relief asset directory"));
    }
    lock.sweep();
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let tmp = parent.join(format!(".{name}.tmp-{}-{stamp}", std::process::id()));
    fs::create_dir_all(&parent).map_err(|e| AssetError::io(&parent, e))?;
    fs::create_dir(&tmp).map_err(|e| AssetError::io(&tmp, e))?;
    let result = write_contents(&tmp, object, options).and_then(|()| replace_dir(&tmp, path));
    if result.is_err() {
        let _ = fs::remove_dir_all(&tmp);
    }
    result
}

/// Swap two paths atomically, where the system can.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let a = std::ffi::CString::new(a.as_os_str().as_bytes())?;
    let b = std::ffi::CString::new(b.as_os_str().as_bytes())?;
    // SAFETY: two valid NUL-terminated paths, relative to the working directory.
    let r = unsafe { libc::renameat2(libc::AT_FDCWD, a.as_ptr(), libc::AT_FDCWD, b.as_ptr(), libc::RENAME_EXCHANGE) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

fn replace_dir(tmp: &Path, path: &Path) -> Result<()> {
    if path.exists() {
        // Refuse to clobber a directory that is not a relief asset.
        if !path.join(MANIFEST_FILE).is_file() && fs::read_dir(path).map(|mut d| d.next().is_some()).unwrap_or(true) {
            return Err(AssetError::invalid(
                path,
                "exists and is not a relief asset; refusing to replace it",
            ));
        }
        if exchange(tmp, path).is_ok() {
            // `tmp` now holds the old asset.
            let _ = fs::remove_dir_all(tmp);
            return Ok(());
        }
        // No atomic exchange here: move the old asset aside, the new one in, the old out.
        let old = tmp.with_extension("old");
        fs::rename(path, &old).map_err(|e| AssetError::io(path, e))?;
        if let Err(e) = fs::rename(tmp, path) {
            let _ = fs::rename(&old, path);
            return Err(AssetError::io(path, e));
        }
        let _ = fs::remove_dir_all(&old);
        Ok(())
    } else {
        fs::rename(tmp, path).map_err(|e| AssetError::io(path, e))
    }
}

fn write_contents(dir: &Path, object: &ReliefObject, options: WriteOptions) -> Result<()> {
    let b = &object.relief_box;
    let mut faces = Vec::new();
    let keep = object.bake.layers.clamp(1, MAX_LAYERS as u32);
    if let Some((face, ls)) = object.layers.iter().find(|(_, ls)| ls.len() as u32 >= keep) {
        return Err(AssetError::invalid(
            dir,
            format!(
                "face {face}: {} layers, but the bake record keeps {} (at most {MAX_LAYERS})",
                ls.len() + 1,
                object.bake.layers
            ),
        ));
    }
    for (face, layer, base) in object.bases() {
        let frame = b.frame(face);
        check_size(dir, face, base, &frame)?;
        // The stored levels, or made now if the object has none for this face.
        let made;
        let levels = match object.levels.get(&(face, layer)) {
            Some(l) => l,
            None => {
                made = crate::mip::pyramid(&frame, base);
                &made
            }
        };
        let expected = crate::mip::level_count(frame.width, frame.height) as usize - 1;
        if levels.len() != expected {
            return Err(AssetError::invalid(
                dir,
                format!(
                    "face {face} layer {layer}: {} levels of detail, the box gives {expected}",
                    levels.len()
                ),
            ));
        }
        for (level, tex) in std::iter::once(base).chain(levels).enumerate() {
            let level = level as u32;
            let frame = frame.level(level);
            if level > 0 {
                // The base was checked above, before its levels were made from it.
                check_size(dir, face, tex, &frame)?;
            }
            write_face(dir, face, layer, level, tex, options)?;
            faces.push(ManifestFace {
                record: FaceRecord {
                    frame,
                    coverage: tex.coverage(),
                },
                layer,
                level,
                color: color_file(face, layer, level),
                normal_depth: normal_depth_file(face, layer, level, options.precision),
            });
        }
    }
    let manifest = Manifest {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        source: object.source.clone(),
        bake: object.bake.clone(),
        relief_box: BoxRecord {
            origin: object.origin,
            min: b.min,
            max: b.max(),
            texel_size: b.texel_size,
            texels: b.texels,
        },
        normal_depth_precision: options.precision,
        faces,
    };
    let mpath = dir.join(MANIFEST_FILE);
    let text = serde_json::to_string_pretty(&manifest).expect("manifest serialises");
    fs::write(&mpath, text + "\n").map_err(|e| AssetError::io(&mpath, e))
}

fn check_size(dir: &Path, face: Face, tex: &ReliefTexture, frame: &crate::FaceFrame) -> Result<()> {
    if tex.width != frame.width || tex.height != frame.height || tex.color.len() != tex.len() || tex.normal_depth.len() != tex.len() {
        return Err(AssetError::invalid(
            dir,
            format!(
                "face {face}: texture is {}x{} but the box gives {}x{}",
                tex.width, tex.height, frame.width, frame.height
            ),
        ));
    }
    Ok(())
}

/// The two image files of one face, layer and level.
fn write_face(dir: &Path, face: Face, layer: u32, level: u32, tex: &ReliefTexture, options: WriteOptions) -> Result<()> {
    let cpath = dir.join(color_file(face, layer, level));
    let img = image::RgbaImage::from_raw(tex.width, tex.height, tex.color.iter().flatten().copied().collect()).expect("size checked");
    img.save_with_format(&cpath, image::ImageFormat::Png)
        .map_err(|e| AssetError::image(&cpath, e))?;
    let npath = dir.join(normal_depth_file(face, layer, level, options.precision));
    if options.precision == DepthPrecision::Oct16 {
        let data: Vec<u16> = tex
            .normal_depth
            .iter()
            .flat_map(|&nd| texel_codec::encode_normal_depth(nd))
            .collect();
        let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(tex.width, tex.height, data).expect("size checked");
        return img
            .save_with_format(&npath, image::ImageFormat::Png)
            .map_err(|e| AssetError::image(&npath, e));
    }
    let w = tex.width as usize;
    let px = |x: usize, y: usize| tex.normal_depth[y * w + x];
    // Blocks in increasing order: the default order ("unspecified") writes them as the
    // compression threads finish, so the same texels would give different file bytes.
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let written = match options.precision {
        DepthPrecision::F32 => Image::from_encoded_channels(
            (w, tex.height as usize),
            encoding,
            SpecificChannels::rgba(|Vec2(x, y)| {
                let p = px(x, y);
                (p[0], p[1], p[2], p[3])
            }),
        )
        .write()
        .to_file(&npath),
        DepthPrecision::F16 | DepthPrecision::Oct16 => Image::from_encoded_channels(
            (w, tex.height as usize),
            encoding,
            SpecificChannels::rgba(|Vec2(x, y)| {
                let p = px(x, y);
                (f16::from_f32(p[0]), f16::from_f32(p[1]), f16::from_f32(p[2]), f16::from_f32(p[3]))
            }),
        )
        .write()
        .to_file(&npath),
    };
    written.map_err(|e| AssetError::image(&npath, e))
}

/// How the asset at `path` stores its normal-depth images (its manifest's
/// `normal_depth_precision`; `None` when there is no readable manifest): what an incremental
/// bake compares with the precision asked for before calling an asset up to date.
pub fn stored_precision(path: &Path) -> Option<DepthPrecision> {
    #[derive(Deserialize)]
    struct Precision {
        #[serde(default)]
        normal_depth_precision: DepthPrecision,
    }
    let text = fs::read_to_string(path.join(MANIFEST_FILE)).ok()?;
    serde_json::from_str::<Precision>(&text).ok().map(|p| p.normal_depth_precision)
}

/// Read and validate the asset directory at `path`.
pub fn read_asset(path: &Path) -> Result<ReliefObject> {
    let mpath = path.join(MANIFEST_FILE);
    if !path.exists() {
        return Err(AssetError::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such asset directory"),
        ));
    }
    let text = fs::read_to_string(&mpath).map_err(|e| AssetError::io(&mpath, e))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| AssetError::Manifest {
        path: mpath.clone(),
        message: e.to_string(),
    })?;
    match value.get("format").and_then(|f| f.as_str()) {
        Some(FORMAT_NAME) => {}
        other => {
            return Err(AssetError::Manifest {
                path: mpath,
                message: format!("\"format\" is {other:?}, expected \"{FORMAT_NAME}\""),
            });
        }
    }
    // Compared as written: a version past u32 must not wrap round to a supported one.
    let version = match value.get("version").and_then(|v| v.as_u64()) {
        Some(v) if (OLDEST_VERSION as u64..=FORMAT_VERSION as u64).contains(&v) => v as u32,
        _ => {
            let found = value.get("version").map_or_else(|| "(none)".to_owned(), |v| v.to_string());
            return Err(AssetError::Version {
                path: mpath,
                found: found.chars().take(40).collect(),
                supported: FORMAT_VERSION,
            });
        }
    };
    let manifest: Manifest = serde_json::from_value(value).map_err(|e| AssetError::Manifest {
        path: mpath.clone(),
        message: e.to_string(),
    })?;
    let bad = |m: String| AssetError::Manifest {
        path: mpath.clone(),
        message: m,
    };
    let rb = &manifest.relief_box;
    if !rb.origin.is_finite() {
        return Err(bad(format!("box origin {:?} is not finite", rb.origin)));
    }
    if !(rb.texel_size.is_finite() && rb.texel_size > 0.0 && rb.min.is_finite() && rb.max.is_finite()) {
        return Err(bad(format!("box has a non-finite or non-positive texel size ({})", rb.texel_size)));
    }
    if rb.texels.contains(&0) {
        return Err(bad(format!("box has a zero texel count {:?}", rb.texels)));
    }
    let compact = manifest.normal_depth_precision == DepthPrecision::Oct16;
    if compact && version < COMPACT_VERSION {
        return Err(bad(format!(
            "normal_depth_precision \"oct16\" needs version {COMPACT_VERSION}; this is version {version}"
        )));
    }
    let relief_box = ReliefBox {
        min: rb.min,
        texel_size: rb.texel_size,
        texels: rb.texels,
    };
    if (relief_box.max() - rb.max).abs().max_element() > FRAME_TOLERANCE * rb.texel_size.max(rb.max.abs().max_element() * 1e-9) * 1e3 {
        return Err(bad(format!(
            "box max {:?} disagrees with min + texels × texel_size = {:?}",
            rb.max,
            relief_box.max()
        )));
    }
    let mut faces = BTreeMap::new();
    let mut layers: BTreeMap<Face, BTreeMap<u32, ReliefTexture>> = BTreeMap::new();
    let mut levels: BTreeMap<(Face, u32), BTreeMap<u32, ReliefTexture>> = BTreeMap::new();
    let max_layer = manifest.bake.layers.clamp(1, MAX_LAYERS as u32) - 1;
    for mf in &manifest.faces {
        let face = mf.record.frame.face;
        let (layer, level) = (mf.layer, mf.level);
        if layer > max_layer {
            return Err(bad(format!(
                "face {face}: layer {layer}, but the bake record keeps {} layer(s) (0 to {max_layer})",
                manifest.bake.layers
            )));
        }
        let base = relief_box.frame(face);
        let count = crate::mip::level_count(base.width, base.height);
        if level > 0 && (version < 2 || level >= count) {
            return Err(bad(format!(
                "face {face} layer {layer}: level {level}; a version-{version} asset of this box has levels 0 to {}",
                if version < 2 { 0 } else { count - 1 }
            )));
        }
        let listed = match (level, layer) {
            (0, 0) => faces.contains_key(&face),
            (0, l) => layers.get(&face).is_some_and(|ls| ls.contains_key(&l)),
            (k, _) => levels.get(&(face, layer)).is_some_and(|l| l.contains_key(&k)),
        };
        if listed {
            return Err(bad(format!("face {face} layer {layer} level {level} is listed twice")));
        }
        let expected = base.level(level);
        let fr = &mf.record.frame;
        let tol = FRAME_TOLERANCE * rb.texel_size * 1e3 * (1u64 << level) as f64;
        let close = |a: DVec3, b: DVec3| (a - b).abs().max_element() <= tol;
        if fr.width != expected.width
            || fr.height != expected.height
            || !close(fr.origin, expected.origin)
            || !close(fr.a, expected.a)
            || !close(fr.b, expected.b)
            || !close(fr.f, expected.f)
            || !close(fr.normal, expected.normal)
        {
            return Err(bad(format!(
                "face {face} level {level}: frame does not match the box (see docs/format.md)"
            )));
        }
        for name in [&mf.color, &mf.normal_depth] {
            if name.contains('/') || name.contains('\\') || name.starts_with('.') {
                return Err(bad(format!(
                    "face {face}: file name {name:?} must be a plain name inside the asset"
                )));
            }
        }
        let tex = read_face(path, &mf.color, &mf.normal_depth, expected.width, expected.height, compact)?;
        match (level, layer) {
            (0, 0) => faces.insert(face, tex),
            (0, l) => layers.entry(face).or_default().insert(l, tex),
            (k, _) => levels.entry((face, layer)).or_default().insert(k, tex),
        };
    }
    let mut behind = BTreeMap::new();
    for (face, ls) in layers {
        // Layers 1, 2, … with none missing, behind a first layer.
        let missing = (0..=ls.len() as u32).find(|&l| if l == 0 { !faces.contains_key(&face) } else { !ls.contains_key(&l) });
        if let Some(l) = missing {
            let last = ls.keys().next_back().copied().unwrap_or(0);
            return Err(bad(format!("face {face} has a layer {last} but no layer {l}")));
        }
        behind.insert(face, ls.into_values().collect::<Vec<_>>());
    }
    let layers = behind;
    let listed = manifest.faces;
    let mut object = ReliefObject {
        origin: rb.origin,
        relief_box,
        source: manifest.source,
        bake: manifest.bake,
        faces,
        layers,
        levels: BTreeMap::new(),
    };
    if version < 2 {
        // Version 1 stored no levels of detail: make them as the bake would.
        check_no_extra_face_files(path, &listed)?;
        object.build_levels();
        return Ok(object);
    }
    let bases: Vec<(Face, u32, u32)> = object
        .bases()
        .map(|(f, l, t)| (f, l, crate::mip::level_count(t.width, t.height)))
        .collect();
    for (face, layer, count) in bases {
        let have = levels.remove(&(face, layer)).unwrap_or_default();
        if have.len() as u32 != count - 1 {
            return Err(bad(format!(
                "face {face} layer {layer}: {} of its {} levels of detail are listed",
                have.len(),
                count - 1
            )));
        }
        object.levels.insert((face, layer), have.into_values().collect());
    }
    if let Some(&(face, layer)) = levels.keys().next() {
        return Err(bad(format!("face {face} layer {layer} has levels of detail but no level 0")));
    }
    // After the manifest's own checks, which say more about a manifest that lost entries.
    check_no_extra_face_files(path, &listed)?;
    Ok(object)
}

/// Whether `name` is the name of a face file: `STEM[.layerK][.lodK].color.png` or
/// `….normal_depth.exr` or `….normal_depth.png`, with STEM one of `px`, `nx`, `py`, `ny`,
/// `pz`, `nz`.
fn is_face_file_name(name: &str) -> bool {
    let Some(rest) = name
        .strip_suffix(".color.png")
        .or_else(|| name.strip_suffix(".normal_depth.exr"))
        .or_else(|| name.strip_suffix(".normal_depth.png"))
    else {
        return false;
    };
    let mut parts = rest.split('.');
    let stem_ok = parts.next().is_some_and(|s| Face::ALL.iter().any(|f| f.file_stem() == s));
    let numbered = |p: &str, prefix: &str| {
        p.strip_prefix(prefix)
            .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
    };
    stem_ok && parts.all(|p| numbered(p, "layer") || numbered(p, "lod"))
}

/// A face file in the directory that the manifest does not list is a damaged or mixed-up
/// asset (files of another bake copied in, or a manifest that lost entries): refused.
/// Other files (notes, a desktop's metadata) are left alone.
fn check_no_extra_face_files(dir: &Path, listed: &[ManifestFace]) -> Result<()> {
    let entries = fs::read_dir(dir).map_err(|e| AssetError::io(dir, e))?;
    let mut extra: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| is_face_file_name(n) && !listed.iter().any(|f| f.color == *n || f.normal_depth == *n))
        .collect();
    extra.sort();
    match extra.first() {
        Some(name) => Err(AssetError::invalid(
            dir.join(name),
            format!("a face file that {MANIFEST_FILE} does not list (a damaged or mixed-up asset; re-bake it)"),
        )),
        None => Ok(()),
    }
}

/// The last 12 bytes of every complete PNG: the empty IEND chunk and its CRC.
const PNG_END: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xae, 0x42, 0x60, 0x82];
/// Deflate expands at most about 1032 to 1: a PNG cannot hold more pixel bytes than this
/// many times its size (with room for its rows' filter bytes and small files).
const PNG_MAX_EXPANSION: u64 = 1100;

/// A PNG of the asset, its header's size checked against the manifest's before its pixels
/// are decoded (`bytes_per_texel` as decoded, for the expansion bound).
fn read_png(cpath: &Path, width: u32, height: u32, bytes_per_texel: u64) -> Result<image::DynamicImage> {
    let image_error = |path: &Path, e: image::ImageError| AssetError::image(path, e);
    let bytes = fs::read(cpath).map_err(|e| AssetError::io(cpath, e))?;
    // The writer always ends the file with IEND; a file cut after the last pixel row
    // still decodes, but it is not the file that was written.
    if !bytes.ends_with(&PNG_END) {
        return Err(AssetError::invalid(cpath, "truncated or not a PNG (no IEND chunk at the end)"));
    }
    // The header's size is checked before anything is allocated for the pixels.
    let decoder = image::ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .map_err(|e| AssetError::io(cpath, e))?
        .into_decoder()
        .map_err(|e| image_error(cpath, e))?;
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    if w != width || h != height {
        return Err(AssetError::invalid(
            cpath,
            format!("image is {w}x{h}, the manifest says {width}x{height}"),
        ));
    }
    if w as u64 * h as u64 * bytes_per_texel > PNG_MAX_EXPANSION * bytes.len() as u64 + 65536 {
        return Err(AssetError::invalid(
            cpath,
            format!("claims {w}x{h} texels, more than its {} bytes can hold", bytes.len()),
        ));
    }
    image::DynamicImage::from_decoder(decoder).map_err(|e| image_error(cpath, e))
}

/// `compact`: the normal-depth image is the 16-bit PNG of [`DepthPrecision::Oct16`].
fn read_face(dir: &Path, color: &str, normal_depth: &str, width: u32, height: u32, compact: bool) -> Result<ReliefTexture> {
    let cpath = dir.join(color);
    let img = read_png(&cpath, width, height, 4)?;
    let color: Vec<[u8; 4]> = img.to_rgba8().pixels().map(|p| p.0).collect();
    let npath = dir.join(normal_depth);
    if compact {
        let img = read_png(&npath, width, height, 6)?;
        let image::DynamicImage::ImageRgb16(rgb) = img else {
            return Err(AssetError::invalid(
                &npath,
                format!("a {:?} PNG; oct16 normal-depth is 16-bit RGB", img.color()),
            ));
        };
        let normal_depth = rgb.pixels().map(|p| texel_codec::decode_normal_depth(p.0)).collect();
        return Ok(ReliefTexture {
            width,
            height,
            color,
            normal_depth,
        });
    }
    // Likewise the EXR's header, before its pixels are read: the colour image of the same
    // size has shown that the size is real.
    // Read once, so that the header checked is the header decoded.
    let exr_bytes = fs::read(&npath).map_err(|e| AssetError::io(&npath, e))?;
    let meta =
        exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&exr_bytes), false).map_err(|e| AssetError::image(&npath, e))?;
    let [header] = &meta.headers[..] else {
        return Err(AssetError::invalid(
            &npath,
            format!("an EXR with {} layers, the format has one", meta.headers.len()),
        ));
    };
    let size = header.layer_size;
    if size.width() != width as usize || size.height() != height as usize {
        return Err(AssetError::invalid(
            &npath,
            format!("image is {}x{}, the manifest says {width}x{height}", size.width(), size.height()),
        ));
    }
    // The decoder allocates a whole block (a tile, or a group of scan lines) per chunk:
    // a header claiming blocks far larger than its image would make it allocate them.
    // (Allowed: the image, a 256² tile, or 256 scan lines, DWAB's block.)
    let bytes_per_pixel = header.channels.bytes_per_pixel;
    let block = header.max_block_byte_size();
    if block > bytes_per_pixel * size.area().max(256 * 256).max(256 * size.width()) {
        return Err(AssetError::invalid(
            &npath,
            format!("its blocks of {block} bytes are far larger than its {width}x{height} image"),
        ));
    }
    use exr::prelude::traits::{ReadChannels, ReadLayers};
    let layer = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |res, _| (res.width(), vec![[0f32; 4]; res.width() * res.height()]),
            |(w, px): &mut (usize, Vec<[f32; 4]>), p, (r, g, b, a): (f32, f32, f32, f32)| px[p.y() * *w + p.x()] = [r, g, b, a],
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(&exr_bytes))
        .map_err(|e| AssetError::image(&npath, e))?;
    let size = layer.layer_data.size;
    if size.width() != width as usize || size.height() != height as usize {
        return Err(AssetError::invalid(
            &npath,
            format!("image is {}x{}, the manifest says {width}x{height}", size.width(), size.height()),
        ));
    }
    let normal_depth = layer.layer_data.channel_data.pixels.1;
    for (i, p) in normal_depth.iter().enumerate() {
        let (x, y) = (i % width as usize, i / width as usize);
        if !p.iter().all(|c| c.is_finite()) {
            return Err(AssetError::invalid(&npath, format!("texel ({x}, {y}) is not finite: {p:?}")));
        }
        if !(0.0..=1.0).contains(&p[3]) {
            return Err(AssetError::invalid(
                &npath,
                format!("texel ({x}, {y}) has depth {} outside [0, 1]", p[3]),
            ));
        }
        let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        if (len - 1.0).abs() > UNIT_TOLERANCE {
            return Err(AssetError::invalid(
                &npath,
                format!("texel ({x}, {y}) has a normal of length {len}, expected 1"),
            ));
        }
    }
    Ok(ReliefTexture {
        width,
        height,
        color,
        normal_depth,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::sample_object;
    use exr::prelude::write_rgba_file;

    #[test]
    fn round_trip_f32_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("thing.relief");
        let obj = sample_object();
        write_asset(&path, &obj, WriteOptions::default()).unwrap();
        let back = read_asset(&path).unwrap();
        assert_eq!(back.relief_box, obj.relief_box);
        assert_eq!(back.source, obj.source);
        assert_eq!(back.bake, obj.bake);
        for (face, t) in &obj.faces {
            assert_eq!(back.faces[face].color, t.color, "{face}");
            assert_eq!(back.faces[face].normal_depth, t.normal_depth, "{face}");
        }
        assert_eq!(back.layers, obj.layers);
        assert!(path.join("px.layer1.color.png").is_file() && path.join("px.layer1.normal_depth.exr").is_file());
        assert!(path.join("px.layer2.color.png").is_file() && path.join("px.layer2.lod1.normal_depth.exr").is_file());
        assert!(path.join("px.layer1.lod1.color.png").is_file() && path.join("pz.lod1.normal_depth.exr").is_file());
        assert_eq!(back.levels.len(), 5);
        assert_eq!(back.level_count(Face::PosX, 1), 2);
        assert_eq!(back.layer_count(Face::PosX), 3);
        assert_eq!(back.layer_count(Face::NegY), 1);
        assert_eq!(back, obj);
        // Nothing temporary is left beside it.
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn round_trip_f16_is_close() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("thing.relief");
        let obj = sample_object();
        write_asset(
            &path,
            &obj,
            WriteOptions {
                precision: DepthPrecision::F16,
            },
        )
        .unwrap();
        let back = read_asset(&path).unwrap();
        for (face, t) in &obj.faces {
            let b = &back.faces[face];
            assert_eq!(b.color, t.color);
            for (p, q) in t.normal_depth.iter().zip(&b.normal_depth) {
                for k in 0..4 {
                    assert!((p[k] - q[k]).abs() < 1e-3, "{p:?} vs {q:?}");
                }
            }
        }
    }

    #[test]
    fn round_trip_oct16_is_the_codec_and_needs_version_5() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("thing.relief");
        let obj = sample_object();
        let compact = WriteOptions {
            precision: DepthPrecision::Oct16,
        };
        write_asset(&path, &obj, compact).unwrap();
        assert!(path.join("pz.normal_depth.png").is_file() && !path.join("pz.normal_depth.exr").exists());
        assert!(path.join("px.layer1.lod1.normal_depth.png").is_file());
        let back = read_asset(&path).unwrap();
        let check = |t: &ReliefTexture, b: &ReliefTexture| {
            assert_eq!(b.color, t.color);
            for (p, q) in t.normal_depth.iter().zip(&b.normal_depth) {
                assert_eq!(*q, texel_codec::decode_normal_depth(texel_codec::encode_normal_depth(*p)));
            }
        };
        for (face, t) in &obj.faces {
            check(t, &back.faces[face]);
        }
        for (face, layers) in &obj.layers {
            for (t, b) in layers.iter().zip(&back.layers[face]) {
                check(t, b);
            }
        }
        // The same bytes on a second write.
        let again = dir.path().join("again.relief");
        write_asset(&again, &obj, compact).unwrap();
        assert_eq!(
            fs::read(path.join("pz.normal_depth.png")).unwrap(),
            fs::read(again.join("pz.normal_depth.png")).unwrap()
        );
        // A version-4 manifest cannot say oct16.
        edit_manifest(&path, |v| v["version"] = 4.into());
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("oct16") && err.contains("version 5"), "{err}");
        // An 8-bit PNG in place of the 16-bit one is refused.
        edit_manifest(&path, |v| v["version"] = 5.into());
        let fr = obj.frame(Face::PosZ);
        image::RgbImage::new(fr.width, fr.height)
            .save(path.join("pz.normal_depth.png"))
            .unwrap();
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("pz.normal_depth.png") && err.contains("16-bit RGB"), "{err}");
    }

    #[test]
    fn overwrite_replaces_and_failed_write_keeps_old() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("thing.relief");
        let obj = sample_object();
        write_asset(&path, &obj, WriteOptions::default()).unwrap();
        write_asset(&path, &obj, WriteOptions::default()).unwrap();
        assert_eq!(read_asset(&path).unwrap(), obj);
        // A texture of the wrong size fails; the existing asset stays intact.
        let mut broken = obj.clone();
        broken.faces.get_mut(&Face::PosX).unwrap().width += 1;
        assert!(write_asset(&path, &broken, WriteOptions::default()).is_err());
        assert_eq!(read_asset(&path).unwrap(), obj);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn refuses_to_replace_a_foreign_directory() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("precious");
        fs::create_dir(&path).unwrap();
        fs::write(path.join("data.txt"), "keep me").unwrap();
        let err = write_asset(&path, &sample_object(), WriteOptions::default()).unwrap_err();
        assert!(err.to_string().contains("not a relief asset"), "{err}");
        assert_eq!(fs::read_to_string(path.join("data.txt")).unwrap(), "keep me");
    }

    fn written() -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("thing.relief");
        write_asset(&path, &sample_object(), WriteOptions::default()).unwrap();
        (dir, path)
    }

    /// Remove the face files the manifest no longer lists (the reader refuses them).
    fn remove_unlisted(path: &Path) {
        let m: Manifest = serde_json::from_str(&fs::read_to_string(path.join(MANIFEST_FILE)).unwrap()).unwrap();
        for e in fs::read_dir(path).unwrap().flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if is_face_file_name(&n) && !m.faces.iter().any(|f| f.color == n || f.normal_depth == n) {
                fs::remove_file(e.path()).unwrap();
            }
        }
    }

    fn edit_manifest(path: &Path, f: impl FnOnce(&mut serde_json::Value)) {
        let m = path.join(MANIFEST_FILE);
        let mut v: serde_json::Value = serde_json::from_str(&fs::read_to_string(&m).unwrap()).unwrap();
        f(&mut v);
        fs::write(&m, serde_json::to_string(&v).unwrap()).unwrap();
    }

    #[test]
    fn rejects_bad_version() {
        let (_d, path) = written();
        edit_manifest(&path, |v| v["version"] = 99.into());
        let err = read_asset(&path).unwrap_err();
        assert!(matches!(&err, AssetError::Version { found, .. } if found == "99"), "{err}");
        assert!(err.to_string().contains("relief.json"));
    }

    #[test]
    fn rejects_frame_mismatch_and_malformed_json() {
        let (_d, path) = written();
        edit_manifest(&path, |v| v["faces"][0]["width"] = 3.into());
        assert!(read_asset(&path).unwrap_err().to_string().contains("frame does not match"));
        fs::write(path.join(MANIFEST_FILE), "{ \"format\": ").unwrap();
        assert!(matches!(read_asset(&path).unwrap_err(), AssetError::Manifest { .. }));
    }

    #[test]
    fn layers_are_checked_and_old_manifests_read_as_one_layer() {
        let find = |v: &serde_json::Value, layer: u64| {
            v["faces"]
                .as_array()
                .unwrap()
                .iter()
                .position(|f| f["layer"].as_u64().unwrap_or(0) == layer)
                .unwrap()
        };
        // A layer beyond what the bake record keeps.
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            let k = find(v, 1);
            v["faces"][k]["layer"] = 5.into();
        });
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("layer 5, but the bake record keeps 3"), "{err}");
        // A gap in the layers: layer 2 without layer 1.
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            let k = find(v, 1);
            v["faces"].as_array_mut().unwrap().remove(k);
        });
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("has a layer 2 but no layer 1") && err.contains("relief.json"), "{err}");
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            let k = find(v, 1);
            v["faces"][k]["layer"] = 0.into();
        });
        assert!(read_asset(&path).unwrap_err().to_string().contains("listed twice"));
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            let k = find(v, 0);
            v["faces"].as_array_mut().unwrap().remove(k);
        });
        assert!(read_asset(&path).unwrap_err().to_string().contains("no layer 0"));
        // A manifest from before layers: no layer entries, no "layers" in the bake record.
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            v["version"] = 1.into();
            v["faces"]
                .as_array_mut()
                .unwrap()
                .retain(|f| f.get("layer").is_none() && f.get("level").is_none());
            v["bake"].as_object_mut().unwrap().remove("layers");
        });
        remove_unlisted(&path);
        let back = read_asset(&path).unwrap();
        assert!(back.layers.is_empty());
        assert_eq!(back.bake.layers, 1);
    }

    #[test]
    fn levels_are_checked_and_version_1_assets_get_them_on_reading() {
        let is_level = |f: &serde_json::Value| f["level"].as_u64().unwrap_or(0) > 0;
        // A missing level.
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            let k = v["faces"].as_array().unwrap().iter().position(is_level).unwrap();
            v["faces"].as_array_mut().unwrap().remove(k);
        });
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("relief.json") && err.contains("0 of its 1 levels"), "{err}");
        // A level the box does not have.
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            let k = v["faces"].as_array().unwrap().iter().position(is_level).unwrap();
            v["faces"][k]["level"] = 5.into();
        });
        assert!(read_asset(&path).unwrap_err().to_string().contains("level 5"));
        // A level image of the wrong size.
        let (_d, path) = written();
        image::RgbaImage::new(16, 16).save(path.join("pz.lod1.color.png")).unwrap();
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("pz.lod1.color.png") && err.contains("manifest says"), "{err}");
        // Version 1: no level entries; the reader makes them by the same rule.
        let (_d, path) = written();
        edit_manifest(&path, |v| {
            v["version"] = 1.into();
            v["faces"].as_array_mut().unwrap().retain(|f| !is_level(f));
        });
        remove_unlisted(&path);
        assert_eq!(read_asset(&path).unwrap(), sample_object());
        // ... and a version-1 manifest that lists levels is refused.
        let (_d, path) = written();
        edit_manifest(&path, |v| v["version"] = 1.into());
        assert!(read_asset(&path).unwrap_err().to_string().contains("version-1"));
    }

    #[test]
    fn rejects_wrong_image_size_and_bad_texels() {
        let (_d, path) = written();
        image::RgbaImage::new(2, 2).save(path.join("px.color.png")).unwrap();
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("px.color.png") && err.contains("manifest says"), "{err}");

        let (_d, path) = written();
        let fr = sample_object().relief_box.frame(Face::PosZ);
        write_rgba_file(path.join("pz.normal_depth.exr"), fr.width as usize, fr.height as usize, |x, _| {
            if x == 1 {
                (0.0f32, 0.0, 1.0, 1.5)
            } else {
                (0.0, 0.0, 1.0, 0.5)
            }
        })
        .unwrap();
        let err = read_asset(&path).unwrap_err().to_string();
        assert!(err.contains("pz.normal_depth.exr") && err.contains("outside [0, 1]"), "{err}");

        write_rgba_file(path.join("pz.normal_depth.exr"), fr.width as usize, fr.height as usize, |_, _| {
            (0.0f32, 0.5, 0.5, 0.5)
        })
        .unwrap();
        assert!(read_asset(&path).unwrap_err().to_string().contains("length"));

        write_rgba_file(path.join("pz.normal_depth.exr"), fr.width as usize, fr.height as usize, |_, _| {
            (f32::NAN, 0.0, 1.0, 0.5)
        })
        .unwrap();
        assert!(read_asset(&path).unwrap_err().to_string().contains("not finite"));

        fs::write(path.join("pz.normal_depth.exr"), b"truncated").unwrap();
        assert!(read_asset(&path).unwrap_err().to_string().contains("pz.normal_depth.exr"));
    }

    #[test]
    fn missing_asset_names_the_path() {
        let err = read_asset(Path::new("/nonexistent/x.relief")).unwrap_err().to_string();
        assert!(err.contains("/nonexistent/x.relief"), "{err}");
    }
}
