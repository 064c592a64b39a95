//! The `--scene SCENE.toml [--build-dir DIR] [--view NAME] [--meshes]` arguments of
//! `relief render`: every object of a built scene, placed by its transform, and the
//! cameras the scene names.

use std::path::Path;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use relief_core::ReliefObject;
use relief_mesh::{LoadOptions, Mesh};
use relief_render::glam::{DMat4, DVec3};
use relief_scene::Scene;

/// One object to draw: its relief, its mesh (when asked for) and where it sits.
pub struct Placed {
    pub name: String,
    pub relief: Arc<ReliefObject>,
    pub mesh: Option<Mesh>,
    pub model: DMat4,
}

/// The scene's objects as `relief build` left them in `build_dir`.
pub fn load(scene: &Scene, build_dir: &Path, meshes: bool) -> Result<Vec<Placed>> {
    let mut out = Vec::new();
    for o in &scene.objects {
        let path = build_dir.join(format!("{}.relief", o.name));
        if !path.exists() {
            // An object no view holds is not built.
            continue;
        }
        let relief = Arc::new(relief_core::read_asset(&path).with_context(|| format!("object {:?}", o.name))?);
        let mesh = if meshes {
            let (m, report) = relief_mesh::load(
                &o.model,
                &LoadOptions {
                    texture: o.bake.texture.clone(),
                },
            )?;
            for w in &report.warnings {
                eprintln!("warning: {w}");
            }
            Some(m)
        } else {
            None
        };
        out.push(Placed {
            name: o.name.clone(),
            relief,
            mesh,
            model: o.transform.matrix(),
        });
    }
    if out.is_empty() {
        bail!(
            "{}: no built object in {} (run relief build {} --out {})",
            scene.path.display(),
            build_dir.display(),
            scene.path.display(),
            build_dir.display()
        );
    }
    Ok(out)
}

/// A camera the scene names: a view region (from the middle of its angles, at its nearest
/// distance) or a camera keyframe. Returns (eye, target, fov, size).
pub fn view(scene: &Scene, name: &str) -> Result<(DVec3, DVec3, f64, (u32, u32))> {
    if let Some(r) = scene.regions.iter().find(|r| r.name == name) {
        let az = 0.5 * (r.azimuth_deg[0] + r.azimuth_deg[1]);
        let el = 0.5 * (r.elevation_deg[0] + r.elevation_deg[1]);
        let target = glam_dvec(r.target);
        let eye = target + r.distance[0] * relief_core::orbit_direction(az, el);
        return Ok((eye, target, r.fov_deg, (r.size[0], r.size[1])));
    }
    if let Some(k) = scene.keyframes.iter().find(|k| k.name == name) {
        return Ok((glam_dvec(k.eye), glam_dvec(k.target), k.fov_deg, (k.size[0], k.size[1])));
    }
    let names: Vec<&str> = scene
        .regions
        .iter()
        .map(|r| r.name.as_str())
        .chain(scene.keyframes.iter().map(|k| k.name.as_str()))
        .collect();
    bail!(
        "{}: no view or camera named {name:?} (the scene has {})",
        scene.path.display(),
        names.join(", ")
    )
}

fn glam_dvec(v: [f64; 3]) -> DVec3 {
    DVec3::from(v)
}
