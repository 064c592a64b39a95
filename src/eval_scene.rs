//! `relief eval --scene`: the assets `relief build` made, measured from the scene's own
//! views, and whether each object meets the scene's error target.
//!
//! The eyes are the scene's regions sampled every `--scene-step` degrees (at the nearest,
//! middle and farthest distance) and its camera path, those whose view holds the object.
//! Each object is measured alone against its mesh (relief-eval's `shots`): pooled over the
//! eyes, the worst eye, and at the nearest eyes the build measured at.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Context, Result};
use relief_eval::shots::measure;
use relief_mesh::LoadOptions;
use relief_render::Gpu;
use serde::Serialize;

use crate::build_cmd::{bounds_world, shots_for};

#[derive(Serialize)]
struct ObjectEval {
    name: String,
    asset: PathBuf,
    resolution: u32,
    eyes: usize,
    psnr_common_db: f64,
    worst_psnr_common_db: f64,
    worst_eye: [f64; 3],
    nearest_psnr_common_db: f64,
    iou: f64,
    mesh_psnr_common_db: f64,
    target_psnr_db: f64,
    /// Pooled over every eye.
    meets: bool,
    /// At the nearest eyes, where the build chose the resolution.
    meets_nearest: bool,
}

pub fn run(scene_path: &Path, build_dir: &Path, step_deg: f64, out: &Path, json: bool) -> Result<ExitCode> {
    let scene = relief_scene::load(scene_path)?;
    let eyes = relief_scene::sample_every(&scene, step_deg);
    // The build's own sampling, for the critical eyes it measured at.
    let fine_eyes = relief_scene::sample(&scene);
    let gpu = Gpu::headless()?;
    let mut rows = Vec::new();
    for object in &scene.objects {
        let asset_path = build_dir.join(format!("{}.relief", object.name));
        if !asset_path.exists() {
            eprintln!(
                "warning: object {:?}: no built asset in {} (not seen, failed, or not built yet)",
                object.name,
                build_dir.display()
            );
            continue;
        }
        let asset = relief_core::read_asset(&asset_path).with_context(|| format!("object {:?}", object.name))?;
        let (mesh, _) = relief_mesh::load(
            &object.model,
            &LoadOptions {
                texture: object.bake.texture.clone(),
            },
        )?;
        let (lo, hi) = mesh.bounds();
        let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
        let model_file = object.transform.matrix();
        let model = model_file * relief_render::glam::DMat4::from_translation(mesh.origin);
        let world = bounds_world(lo, hi, model);
        let seeing = relief_scene::seeing(lo, hi, model, &eyes);
        if seeing.is_empty() {
            continue;
        }
        let resolution = asset.bake.resolution;
        let asset = Arc::new(asset);
        let all = measure(&gpu, &mesh, asset.clone(), model_file, &shots_for(&seeing, world))?;
        let b = relief_core::ReliefBox::fit(lo, hi, resolution);
        let nearest = relief_scene::needs(lo, hi, &b, model, &fine_eyes).critical;
        let near = measure(&gpu, &mesh, asset, model_file, &shots_for(&nearest, world))?;
        let (worst, worst_eye) = all
            .per_shot
            .iter()
            .zip(&seeing)
            .filter(|(m, _)| m.psnr_both_db.is_finite())
            .map(|(m, e)| (m.psnr_both_db, e.eye.to_array()))
            .fold((f64::INFINITY, [0.0; 3]), |a, b| if b.0 < a.0 { b } else { a });
        rows.push(ObjectEval {
            name: object.name.clone(),
            asset: asset_path,
            resolution,
            eyes: seeing.len(),
            psnr_common_db: all.relief.psnr_both_db,
            worst_psnr_common_db: worst,
            worst_eye,
            nearest_psnr_common_db: near.relief.psnr_both_db,
            iou: all.relief.iou,
            mesh_psnr_common_db: all.mesh.psnr_both_db,
            target_psnr_db: object.psnr_db,
            meets: all.relief.psnr_both_db >= object.psnr_db,
            meets_nearest: near.relief.psnr_both_db >= object.psnr_db,
        });
    }
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output directory", out.display()))?;
    let mut csv = String::from("object,resolution,eyes,psnr_common_db,worst_psnr_common_db,nearest_psnr_common_db,iou,mesh_psnr_common_db,target_psnr_db,meets,meets_nearest\n");
    for r in &rows {
        csv += &format!(
            "{},{},{},{:.3},{:.3},{:.3},{:.5},{:.3},{},{},{}\n",
            r.name,
            r.resolution,
            r.eyes,
            r.psnr_common_db,
            r.worst_psnr_common_db,
            r.nearest_psnr_common_db,
            r.iou,
            r.mesh_psnr_common_db,
            r.target_psnr_db,
            r.meets,
            r.meets_nearest
        );
    }
    let csv_path = out.join("scene.csv");
    relief_core::write_file_atomic(&csv_path, csv.as_bytes()).with_context(|| format!("{}: cannot write", csv_path.display()))?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "scene": scene_path, "target_psnr_db": scene.psnr_db, "objects": rows }))?
        );
    } else {
        println!(
            "scene target {} dB over the pixels both cover (eyes every {step_deg}°)",
            scene.psnr_db
        );
        for r in &rows {
            println!(
                "{:<12} {:>5}²  {:>3} eyes  pooled {:5.1} dB  worst {:5.1} dB  nearest {:5.1} dB  IoU {:.4}  mesh at 1 spp {:5.1} dB  target {} dB: pooled {}, nearest {}",
                r.name,
                r.resolution,
                r.eyes,
                r.psnr_common_db,
                r.worst_psnr_common_db,
                r.nearest_psnr_common_db,
                r.iou,
                r.mesh_psnr_common_db,
                r.target_psnr_db,
                if r.meets { "meets" } else { "MISSES" },
                if r.meets_nearest { "meets" } else { "MISSES" }
            );
        }
        println!("wrote {}", csv_path.display());
    }
    Ok(ExitCode::SUCCESS)
}
