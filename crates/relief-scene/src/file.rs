//! The scene file: TOML read with serde, checked, and turned into a [`Scene`].
//!
//! docs/pipeline.md specifies the keys. Every error is one line that names the file and,
//! for a problem inside it, the line and column (from toml's spans) or the object's name.
//! This module only reads and checks; what the views need is `needs`, how they are sampled
//! `eyes`.

use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{DMat4, DQuat, DVec3, EulerRot};
use relief_core::MAX_LAYERS;
use serde::{Deserialize, Serialize};
use toml::Spanned;

/// A scene file that cannot be used, as one line naming the file (and where in it).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SceneError(pub String);

/// The largest output side a view may ask for.
pub const MAX_OUTPUT_SIDE: u32 = 16384;
/// The default and the largest `max_resolution`.
pub const DEFAULT_MAX_RESOLUTION: u32 = 2048;
pub const LARGEST_RESOLUTION: u32 = 8192;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    target: Spanned<RawTarget>,
    #[serde(default)]
    max_resolution: Option<Spanned<u32>>,
    #[serde(default)]
    bake: Option<RawBake>,
    #[serde(default, rename = "object")]
    objects: Vec<Spanned<RawObject>>,
    #[serde(default, rename = "view")]
    views: Vec<Spanned<RawView>>,
    #[serde(default, rename = "camera")]
    cameras: Vec<Spanned<RawCamera>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    psnr_db: Option<Spanned<f64>>,
    rms_error: Option<Spanned<f64>>,
}

#[derive(Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
struct RawBake {
    samples: Option<Spanned<u32>>,
    layers: Option<Spanned<RawLayers>>,
    texture: Option<Spanned<String>>,
    half: Option<bool>,
}

#[derive(Deserialize, Clone)]
#[serde(untagged)]
enum RawLayers {
    Count(i64),
    Word(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    name: Spanned<String>,
    model: Spanned<String>,
    translation: Option<Spanned<[f64; 3]>>,
    rotation_deg: Option<Spanned<[f64; 3]>>,
    scale: Option<Spanned<RawScale>>,
    bake: Option<RawBake>,
    target: Option<Spanned<RawTarget>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawScale {
    Uniform(f64),
    Axes([f64; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawView {
    name: Option<String>,
    target: Option<Spanned<[f64; 3]>>,
    azimuth_deg: Spanned<[f64; 2]>,
    elevation_deg: Spanned<[f64; 2]>,
    distance: Spanned<[f64; 2]>,
    size: Spanned<[u32; 2]>,
    fov_deg: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    name: Option<String>,
    eye: Spanned<[f64; 3]>,
    target: Spanned<[f64; 3]>,
    size: Spanned<[u32; 2]>,
    fov_deg: Spanned<f64>,
}

/// How many depth layers an object's faces keep (as `relief bake --layers`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layers {
    Auto,
    Count(u32),
}

/// Bake settings of one object (the scene's `[bake]` table, overridden per object).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BakeSettings {
    pub samples: u32,
    pub layers: Layers,
    /// A base-colour texture for a model that names none, resolved against the scene file.
    #[serde(skip)]
    pub texture: Option<PathBuf>,
    /// The texture as the scene file writes it.
    pub texture_written: Option<String>,
    /// Normal-depth stored as f16.
    pub half: bool,
}

/// Where an object sits in the scene: scale, then rotation (degrees about x, then y, then
/// z), then translation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Transform {
    pub translation: [f64; 3],
    pub rotation_deg: [f64; 3],
    pub scale: [f64; 3],
}

impl Transform {
    /// Object to scene (world) coordinates.
    pub fn matrix(&self) -> DMat4 {
        let [x, y, z] = self.rotation_deg.map(f64::to_radians);
        DMat4::from_scale_rotation_translation(
            DVec3::from(self.scale),
            DQuat::from_euler(EulerRot::ZYX, z, y, x),
            DVec3::from(self.translation),
        )
    }
}

/// One object of the scene.
#[derive(Clone, Debug, Serialize)]
pub struct Object {
    pub name: String,
    /// The model path as the scene file writes it.
    pub model_written: String,
    /// The model path resolved against the scene file's directory.
    #[serde(skip)]
    pub model: PathBuf,
    pub transform: Transform,
    pub bake: BakeSettings,
    /// This object's error target (its own `target` table, else the scene's): PSNR over
    /// the pixels both the mesh and the relief cover, dB.
    pub psnr_db: f64,
}

/// A region the eye may be anywhere in: around `target`, at orbit angles (docs/render.md's
/// convention) within the azimuth and elevation ranges and at a distance within the range.
#[derive(Clone, Debug, Serialize)]
pub struct Region {
    pub name: String,
    pub target: [f64; 3],
    pub azimuth_deg: [f64; 2],
    pub elevation_deg: [f64; 2],
    pub distance: [f64; 2],
    pub size: [u32; 2],
    pub fov_deg: f64,
}

/// A camera keyframe; consecutive keyframes are joined by a straight path.
#[derive(Clone, Debug, Serialize)]
pub struct Keyframe {
    pub name: String,
    pub eye: [f64; 3],
    pub target: [f64; 3],
    pub size: [u32; 2],
    pub fov_deg: f64,
}

/// A checked scene.
#[derive(Clone, Debug, Serialize)]
pub struct Scene {
    /// The scene file.
    #[serde(skip)]
    pub path: PathBuf,
    /// Its directory: model, texture and output paths are relative to it.
    #[serde(skip)]
    pub dir: PathBuf,
    /// The scene's error target: PSNR over the pixels both the mesh and the relief cover
    /// (each object's own is [`Object::psnr_db`]).
    pub psnr_db: f64,
    /// The finest resolution any object may get.
    pub max_resolution: u32,
    pub objects: Vec<Object>,
    pub regions: Vec<Region>,
    pub keyframes: Vec<Keyframe>,
}

/// Read and check a scene file. Model and texture files must exist.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError(format!("{}: cannot read the scene file: {e}", path.display())))?;
    parse(path, &text)
}

/// Check a scene file's text (`path` names it in errors and places relative paths).
pub fn parse(path: &Path, text: &str) -> Result<Scene, SceneError> {
    let at = |span: Option<Range<usize>>, message: &str| {
        let place = span
            .map(|s| line_col(text, s.start))
            .map(|(l, c)| format!(":{l}:{c}"))
            .unwrap_or_default();
        SceneError(format!("{}{place}: {message}", path.display()))
    };
    let raw: RawScene = toml::from_str(text).map_err(|e| at(e.span(), &first_line(e.message())))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let dir = if dir.as_os_str().is_empty() { PathBuf::from(".") } else { dir };

    let psnr_db = target_psnr(raw.target, &at)?;
    let max_resolution = match raw.max_resolution {
        Some(m) => {
            let v = *m.get_ref();
            if !(16..=LARGEST_RESOLUTION).contains(&v) {
                return Err(at(
                    Some(m.span()),
                    &format!("max_resolution must be from 16 to {LARGEST_RESOLUTION}, not {v}"),
                ));
            }
            v
        }
        None => DEFAULT_MAX_RESOLUTION,
    };
    let defaults = bake_settings(&BakeSettings::default(), raw.bake.as_ref(), &dir, &at)?;

    if raw.objects.is_empty() {
        return Err(at(None, "the scene has no [[object]]"));
    }
    let mut objects: Vec<Object> = Vec::new();
    for o in raw.objects {
        let span = o.span();
        let o = o.into_inner();
        let name = o.name.get_ref().clone();
        let name_ok = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)) && !name.starts_with('.');
        if !name_ok {
            return Err(at(
                Some(o.name.span()),
                &format!("object name {name:?} must be letters, digits, '-', '_' or '.' (it names the asset's file)"),
            ));
        }
        if objects.iter().any(|p| p.name == name) {
            return Err(at(Some(o.name.span()), &format!("a second object named {name:?}")));
        }
        let model = dir.join(o.model.get_ref());
        if !model.is_file() {
            return Err(at(
                Some(o.model.span()),
                &format!("object {name:?}: model {} not found", model.display()),
            ));
        }
        let finite3 = |v: &Option<Spanned<[f64; 3]>>, default: [f64; 3], what: &str| -> Result<[f64; 3], SceneError> {
            match v {
                Some(s) if s.get_ref().iter().all(|x| x.is_finite()) => Ok(*s.get_ref()),
                Some(s) => Err(at(Some(s.span()), &format!("object {name:?}: {what} must be finite"))),
                None => Ok(default),
            }
        };
        let translation = finite3(&o.translation, [0.0; 3], "translation")?;
        let rotation_deg = finite3(&o.rotation_deg, [0.0; 3], "rotation_deg")?;
        let scale = match &o.scale {
            None => [1.0; 3],
            Some(s) => {
                let v = match s.get_ref() {
                    RawScale::Uniform(k) => [*k; 3],
                    RawScale::Axes(a) => *a,
                };
                if !v.iter().all(|k| k.is_finite() && *k > 0.0) {
                    return Err(at(Some(s.span()), &format!("object {name:?}: scale must be positive and finite")));
                }
                v
            }
        };
        let _ = span;
        objects.push(Object {
            psnr_db: match o.target {
                Some(t) => target_psnr(t, &at)?,
                None => psnr_db,
            },
            bake: bake_settings(&defaults, o.bake.as_ref(), &dir, &at)?,
            name,
            model_written: o.model.into_inner(),
            model,
            transform: Transform {
                translation,
                rotation_deg,
                scale,
            },
        });
    }

    let mut regions = Vec::new();
    for (i, v) in raw.views.into_iter().enumerate() {
        let span = v.span();
        let v = v.into_inner();
        let name = v.name.unwrap_or_else(|| format!("view {}", i + 1));
        let [a0, a1] = *v.azimuth_deg.get_ref();
        let [e0, e1] = *v.elevation_deg.get_ref();
        let [d0, d1] = *v.distance.get_ref();
        let finite = |s: &Spanned<[f64; 2]>, what: &str| {
            if s.get_ref().iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(at(Some(s.span()), &format!("{name}: {what} must be finite")))
            }
        };
        finite(&v.azimuth_deg, "azimuth_deg")?;
        finite(&v.elevation_deg, "elevation_deg")?;
        finite(&v.distance, "distance")?;
        if a1 < a0 || a1 - a0 > 360.0 {
            return Err(at(
                Some(v.azimuth_deg.span()),
                &format!("{name}: empty view region: azimuth_deg [{a0}, {a1}] must run upward over at most 360°"),
            ));
        }
        if e1 < e0 || e0 < -90.0 || e1 > 90.0 {
            return Err(at(
                Some(v.elevation_deg.span()),
                &format!("{name}: empty view region: elevation_deg [{e0}, {e1}] must run upward within -90° to 90°"),
            ));
        }
        if d0 <= 0.0 {
            return Err(at(Some(v.distance.span()), &format!("{name}: distance must be positive, not {d0}")));
        }
        if d1 < d0 {
            return Err(at(
                Some(v.distance.span()),
                &format!("{name}: empty view region: distance [{d0}, {d1}] must run upward"),
            ));
        }
        let target = match &v.target {
            Some(t) if t.get_ref().iter().all(|x| x.is_finite()) => *t.get_ref(),
            Some(t) => return Err(at(Some(t.span()), &format!("{name}: target must be finite"))),
            None => [0.0; 3],
        };
        let _ = span;
        regions.push(Region {
            size: output_size(&v.size, &name, &at)?,
            fov_deg: fov(&v.fov_deg, &name, &at)?,
            name,
            target,
            azimuth_deg: [a0, a1],
            elevation_deg: [e0, e1],
            distance: [d0, d1],
        });
    }
    let mut keyframes = Vec::new();
    for (i, c) in raw.cameras.into_iter().enumerate() {
        let span = c.span();
        let c = c.into_inner();
        let name = c.name.unwrap_or_else(|| format!("camera {}", i + 1));
        let (eye, target) = (*c.eye.get_ref(), *c.target.get_ref());
        if !eye.iter().chain(&target).all(|x| x.is_finite()) {
            return Err(at(Some(span), &format!("{name}: eye and target must be finite")));
        }
        if DVec3::from(eye).distance(DVec3::from(target)) <= 0.0 {
            return Err(at(Some(c.target.span()), &format!("{name}: the target is at the eye")));
        }
        keyframes.push(Keyframe {
            size: output_size(&c.size, &name, &at)?,
            fov_deg: fov(&c.fov_deg, &name, &at)?,
            name,
            eye,
            target,
        });
    }
    if regions.is_empty() && keyframes.is_empty() {
        return Err(at(
            None,
            "the scene says nothing about how it is seen: add a [[view]] or a [[camera]]",
        ));
    }
    Ok(Scene {
        path: path.to_path_buf(),
        dir,
        psnr_db,
        max_resolution,
        objects,
        regions,
        keyframes,
    })
}

/// A `target` table as PSNR in dB.
fn target_psnr(raw: Spanned<RawTarget>, at: &dyn Fn(Option<Range<usize>>, &str) -> SceneError) -> Result<f64, SceneError> {
    let span = raw.span();
    let target = raw.into_inner();
    match (target.psnr_db, target.rms_error) {
        (Some(p), None) => {
            let v = *p.get_ref();
            if !(v.is_finite() && v > 0.0 && v <= 100.0) {
                return Err(at(Some(p.span()), &format!("psnr_db must be between 0 and 100 dB, not {v}")));
            }
            Ok(v)
        }
        (None, Some(r)) => {
            let v = *r.get_ref();
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return Err(at(
                    Some(r.span()),
                    &format!("rms_error must be between 0 and 1 (of full scale), not {v}"),
                ));
            }
            Ok(-20.0 * v.log10())
        }
        (Some(_), Some(r)) => Err(at(Some(r.span()), "give psnr_db or rms_error, not both")),
        (None, None) => Err(at(Some(span), "the target needs psnr_db or rms_error")),
    }
}

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings {
            samples: 2,
            layers: Layers::Auto,
            texture: None,
            texture_written: None,
            half: false,
        }
    }
}

fn bake_settings(
    base: &BakeSettings,
    raw: Option<&RawBake>,
    dir: &Path,
    at: &dyn Fn(Option<Range<usize>>, &str) -> SceneError,
) -> Result<BakeSettings, SceneError> {
    let mut out = base.clone();
    let Some(raw) = raw else { return Ok(out) };
    if let Some(s) = &raw.samples {
        let k = *s.get_ref();
        if !(1..=16).contains(&k) {
            return Err(at(Some(s.span()), &format!("samples must be from 1 to 16, not {k}")));
        }
        out.samples = k;
    }
    if let Some(l) = &raw.layers {
        out.layers = match l.get_ref() {
            RawLayers::Word(w) if w.eq_ignore_ascii_case("auto") => Layers::Auto,
            RawLayers::Count(n) if (1..=MAX_LAYERS as i64).contains(n) => Layers::Count(*n as u32),
            _ => {
                return Err(at(
                    Some(l.span()),
                    &format!("layers must be \"auto\" or a count from 1 to {MAX_LAYERS}"),
                ))
            }
        };
    }
    if let Some(t) = &raw.texture {
        let file = dir.join(t.get_ref());
        if !file.is_file() {
            return Err(at(Some(t.span()), &format!("texture {} not found", file.display())));
        }
        out.texture = Some(file);
        out.texture_written = Some(t.get_ref().clone());
    }
    if let Some(h) = raw.half {
        out.half = h;
    }
    Ok(out)
}

fn output_size(s: &Spanned<[u32; 2]>, name: &str, at: &dyn Fn(Option<Range<usize>>, &str) -> SceneError) -> Result<[u32; 2], SceneError> {
    let v = *s.get_ref();
    if v.iter().all(|&k| (1..=MAX_OUTPUT_SIDE).contains(&k)) {
        Ok(v)
    } else {
        Err(at(
            Some(s.span()),
            &format!("{name}: size {v:?} must be from 1 to {MAX_OUTPUT_SIDE} pixels a side"),
        ))
    }
}

fn fov(s: &Spanned<f64>, name: &str, at: &dyn Fn(Option<Range<usize>>, &str) -> SceneError) -> Result<f64, SceneError> {
    let v = *s.get_ref();
    if v.is_finite() && v > 0.0 && v < 180.0 {
        Ok(v)
    } else {
        Err(at(Some(s.span()), &format!("{name}: fov_deg must be between 0 and 180, not {v}")))
    }
}

/// 1-based line and column (in characters) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

fn first_line(message: &str) -> String {
    message.lines().next().unwrap_or("").trim().to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_from_one() {
        let text = "a\nbcd\né=1";
        assert_eq!(line_col(text, 0), (1, 1));
        assert_eq!(line_col(text, 3), (2, 2));
        assert_eq!(line_col(text, text.find('=').unwrap()), (3, 2));
    }

    #[test]
    fn the_transform_scales_then_rotates_then_translates() {
        let t = Transform {
            translation: [1.0, 2.0, 3.0],
            rotation_deg: [0.0, 90.0, 0.0],
            scale: [2.0; 3],
        };
        // +x scaled to 2, turned 90° about y to -z, moved.
        let p = t.matrix().transform_point3(DVec3::X);
        assert!((p - DVec3::new(1.0, 2.0, 1.0)).length() < 1e-12, "{p}");
        let t = Transform {
            translation: [0.0; 3],
            rotation_deg: [90.0, 90.0, 0.0],
            scale: [1.0; 3],
        };
        // About x first: +y to +z; then about y: +z to +x.
        let p = t.matrix().transform_point3(DVec3::Y);
        assert!((p - DVec3::X).length() < 1e-12, "{p}");
    }

    #[test]
    fn an_object_may_set_its_own_target() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let view = "[[camera]]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nsize = [8, 8]\nfov_deg = 40\n";
        let text = format!(
            "[target]\npsnr_db = 30\n[[object]]\nname = \"a\"\nmodel = \"m.obj\"\n[[object]]\nname = \"b\"\nmodel = \"m.obj\"\ntarget = {{ rms_error = 0.1 }}\n{view}"
        );
        let s = parse(&dir.path().join("s.toml"), &text).unwrap();
        assert_eq!(s.objects[0].psnr_db, 30.0);
        assert!((s.objects[1].psnr_db - 20.0).abs() < 1e-12);
        let bad = text.replace("rms_error = 0.1", "rms_error = 2");
        let e = parse(&dir.path().join("s.toml"), &bad).unwrap_err().to_string();
        assert!(e.contains("s.toml:9:") && e.contains("rms_error must be between 0 and 1"), "{e}");
    }
}
