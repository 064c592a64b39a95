//! The crossover: for each screen size (view class), the triangle count above which a relief
//! is cheaper to draw than its mesh (docs/results/README.md, "Crossover").
//!
//! One shape at rising triangle counts (the bumpy sphere of `relief_mesh::shapes`), each baked
//! once and rendered through [`run_model`] from the same views of every class, as the mesh
//! and as the relief drawn with each pre-warp variant of [`CrossoverConfig::variants`] at
//! auto level of detail with each bias of [`CrossoverConfig::lod_biases`] (0: the level whose
//! texels' diagonal spans at most a pixel; 1: one coarser). Per class and triangle count, the
//! relief's cost is that of the cheapest (variant, bias) whose pooled PSNR over the common
//! pixels meets [`CrossoverConfig::psnr_target_db`]; the
//! crossover is where the mesh's frame time, rising with the triangles, meets it, found by
//! interpolating `log(mesh / relief)` linearly in `log(triangles)` between the two counts
//! around the sign change.
//!
//! This file owns the family, the rule and its result; rendering and metrics are `eval.rs`'s.

use anyhow::Result;
use glam::Vec4;
use relief_core::SourceRecord;
use relief_mesh::{shapes, Material};
use relief_render::{Gpu, Lod};
use serde::Serialize;

use crate::eval::{run_model, Config, Method, ModelInput, Progress, VariantKey, ViewRecord};
use crate::report::summarize;
use crate::views::{self, View, ViewClass};

/// What the crossover runs.
#[derive(Clone, Debug)]
pub struct CrossoverConfig {
    /// Bumpy-sphere grids (nu, nv): about 2·nu·nv triangles each.
    pub family: Vec<(usize, usize)>,
    pub resolution: u32,
    pub width: u32,
    pub height: u32,
    /// Ground-truth samples per pixel along each axis (the methods draw one).
    pub reference_supersample: u32,
    pub lod_biases: Vec<f64>,
    /// The pre-warp variants the relief may be drawn with (the cheapest meeting the target
    /// counts).
    pub variants: Vec<VariantKey>,
    pub psnr_target_db: f64,
    /// Timed frames per view and method.
    pub repeats: usize,
    pub classes: Vec<ViewClass>,
}

impl CrossoverConfig {
    /// The variants' names, as the report's titles give them ("one-pass and two-pass").
    pub fn variant_names(&self) -> String {
        self.variants.iter().map(|v| v.variant().name()).collect::<Vec<_>>().join(" and ")
    }
}

impl Default for CrossoverConfig {
    fn default() -> CrossoverConfig {
        CrossoverConfig {
            family: vec![(50, 25), (158, 79), (500, 250), (1000, 500)],
            resolution: 512,
            width: 512,
            height: 512,
            reference_supersample: 4,
            lod_biases: vec![0.0, 1.0],
            variants: vec![VariantKey::OnePass, VariantKey::TwoPass],
            psnr_target_db: 30.0,
            repeats: 3,
            classes: vec![ViewClass::Near, ViewClass::Far, ViewClass::Distant],
        }
    }
}

/// One (triangle count, class) of the family.
#[derive(Clone, Debug, Serialize)]
pub struct FamilyPoint {
    pub triangles: u64,
    pub class: ViewClass,
    pub mesh_ms: f64,
    /// The cheapest relief meeting the target: its frame time, variant, bias and PSNR over
    /// the common pixels; `None` if none met it (the PSNR is then the first variant's at the
    /// first bias).
    pub relief_ms: Option<f64>,
    pub variant: Option<&'static str>,
    pub lod_bias: Option<f64>,
    pub relief_psnr_both_db: f64,
    pub mesh_psnr_both_db: f64,
}

/// The crossover of one class.
#[derive(Clone, Debug, Serialize)]
pub struct Crossover {
    pub class: ViewClass,
    /// Triangles above which the relief is cheaper; `None` if it never is in the family.
    /// Equal to the smallest count when it is cheaper already there.
    pub triangles: Option<f64>,
}

/// The views of the crossover: the 6 axis and 8 corner directions in each class.
fn family_views(classes: &[ViewClass]) -> Vec<View> {
    views::standard()
        .into_iter()
        .filter(|v| classes.contains(&v.class) && (v.angle_deg < 1e-3 || (v.angle_deg - 54.7356).abs() < 1e-3))
        .collect()
}

/// Renders [`run`] reports through its progress callback.
pub fn renders(cfg: &CrossoverConfig) -> u64 {
    let views = family_views(&cfg.classes).len() as u64;
    // Per bias one mesh render (the reference) and one relief render per variant and view.
    cfg.family.len() as u64 * cfg.lod_biases.len() as u64 * views * (1 + cfg.variants.len() as u64)
}

/// Run the family; `progress` as in [`run_model`].
pub fn run(gpu: &Gpu, cfg: &CrossoverConfig, progress: &mut dyn FnMut(Progress)) -> Result<(Vec<FamilyPoint>, Vec<Crossover>)> {
    let views = family_views(&cfg.classes);
    let mut points = Vec::new();
    for &(nu, nv) in &cfg.family {
        let material = Material {
            base_color_factor: Vec4::new(0.75, 0.6, 0.45, 1.0),
            ..Material::default()
        };
        let mesh = shapes::bumpy_sphere(nu, nv, material);
        let triangles = mesh.triangles.len() as u64;
        let input = ModelInput {
            name: format!("bumpy-sphere-{triangles}"),
            source: SourceRecord {
                file: "generated".into(),
                hash: "blake3:0".into(),
                triangles,
            },
            mesh,
        };
        let mut records: Vec<(f64, Vec<ViewRecord>)> = Vec::new();
        for (i, &bias) in cfg.lod_biases.iter().enumerate() {
            let mut c = Config::new(vec![cfg.resolution], views.clone(), cfg.width, cfg.height);
            c.methods = cfg.variants.iter().map(|&v| Method::Warp(v)).collect();
            if i == 0 {
                c.methods.insert(0, Method::Mesh);
            }
            c.reference_supersample = Some(cfg.reference_supersample);
            c.lod = Lod::Auto { bias };
            c.repeats = cfg.repeats;
            records.push((bias, run_model(gpu, &input, &c, progress, None)?.views));
        }
        for &class in &cfg.classes {
            let in_class = |v: &ViewRecord| v.class == class;
            let mesh = summarize(&records[0].1, |v| in_class(v) && v.method == "mesh");
            let (mesh_ms, mesh_psnr) = mesh
                .first()
                .map_or((f64::NAN, f64::NAN), |s| (s.timing_ms.total, s.metrics.psnr_both_db));
            let mut best: Option<(f64, &'static str, f64)> = None;
            let mut best_psnr = f64::NAN;
            for (bias, recs) in &records {
                for v in &cfg.variants {
                    let name = v.variant().name();
                    let Some(s) = summarize(recs, |r| in_class(r) && r.method == name).into_iter().next() else {
                        continue;
                    };
                    if best.is_none() && best_psnr.is_nan() {
                        best_psnr = s.metrics.psnr_both_db;
                    }
                    if s.metrics.psnr_both_db >= cfg.psnr_target_db && best.is_none_or(|(ms, ..)| s.timing_ms.total < ms) {
                        best = Some((s.timing_ms.total, name, *bias));
                        best_psnr = s.metrics.psnr_both_db;
                    }
                }
            }
            points.push(FamilyPoint {
                triangles,
                class,
                mesh_ms,
                relief_ms: best.map(|b| b.0),
                variant: best.map(|b| b.1),
                lod_bias: best.map(|b| b.2),
                relief_psnr_both_db: best_psnr,
                mesh_psnr_both_db: mesh_psnr,
            });
        }
    }
    let crossovers = cfg
        .classes
        .iter()
        .map(|&class| {
            let pts: Vec<(f64, Option<f64>, f64)> = points
                .iter()
                .filter(|p| p.class == class)
                .map(|p| (p.triangles as f64, p.relief_ms, p.mesh_ms))
                .collect();
            Crossover {
                class,
                triangles: crossing(&pts),
            }
        })
        .collect();
    Ok((points, crossovers))
}

/// The triangle count where the mesh's time meets the relief's, from (triangles, relief ms
/// if usable, mesh ms) in rising triangle order: the first count where the relief is cheaper
/// if it is at the first; otherwise interpolated in log-log between the last count where
/// it is not and the first where it is; `None` if it never is.
pub fn crossing(points: &[(f64, Option<f64>, f64)]) -> Option<f64> {
    let gain = |&(_, relief, mesh): &(f64, Option<f64>, f64)| relief.map(|r| (mesh / r).ln());
    let first = points.iter().position(|p| gain(p).is_some_and(|g| g > 0.0))?;
    if first == 0 {
        return Some(points[0].0);
    }
    let (a, b) = (&points[first - 1], &points[first]);
    let gb = gain(b)?;
    match gain(a) {
        // Relief unusable below: the crossover is where it becomes usable.
        None => Some(b.0),
        Some(ga) => {
            let t = ga / (ga - gb);
            Some((a.0.ln() + t * (b.0.ln() - a.0.ln())).exp())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crossing_interpolates_in_log_log() {
        // Mesh time proportional to triangles, relief constant at 10 ms: they meet where the
        // mesh takes 10 ms.
        let mesh = |n: f64| n / 1e4;
        let pts: Vec<_> = [1e4, 1e5, 1e6].iter().map(|&n| (n, Some(10.0), mesh(n))).collect();
        let x = crossing(&pts).unwrap();
        assert!((x / 1e5 - 1.0).abs() < 1e-9, "{x}");
        let pts: Vec<_> = [1e4, 3e4, 1e6].iter().map(|&n| (n, Some(10.0), mesh(n))).collect();
        let x = crossing(&pts).unwrap();
        assert!((x / 1e5 - 1.0).abs() < 1e-9, "{x}");
        // Cheaper from the start; never cheaper; unusable until it is cheaper.
        assert_eq!(crossing(&[(1e4, Some(0.5), 1.0), (1e5, Some(0.5), 10.0)]), Some(1e4));
        assert_eq!(crossing(&[(1e4, Some(50.0), 1.0), (1e5, Some(50.0), 10.0)]), None);
        assert_eq!(crossing(&[(1e4, None, 1.0), (1e5, Some(5.0), 10.0)]), Some(1e5));
    }

    #[test]
    fn the_family_views_are_axes_and_corners_of_each_class() {
        let v = family_views(&[ViewClass::Far, ViewClass::Distant]);
        assert_eq!(v.len(), 28);
        assert!(v.iter().all(|v| v.class != ViewClass::Near));
    }
}
