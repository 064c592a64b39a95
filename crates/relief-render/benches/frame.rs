//! Frame-time benchmark: relief frames (warp, upload, draw; sequential and overlapped) against
//! the direct mesh render of the same model, on a turntable, medians of N frames.
//!
//! `cargo bench -p relief-render --bench frame [-- quick] [-- warp]` (`warp`: the first table only). Prints markdown tables (the
//! source of the figures in docs/render.md): first the warp per variant, the GPU warp beside
//! the CPU ones. The model is a noise-displaced sphere generated
//! here at several triangle counts (up to about 1M), baked with relief-bake.

use std::sync::Arc;
use std::time::Instant;

use glam::{DMat4, Vec4};
use relief_bake::{bake, BakeOptions};
use relief_core::{ReliefObject, SourceRecord};
use relief_mesh::{Material, Mesh};
use relief_render::{Camera, FrameReport, FrameSpec, Gpu, Renderer, Schedule, Target, Variant};

/// The benchmark model: a bumpy sphere with a plain material.
fn bumpy_sphere(nu: usize, nv: usize) -> Mesh {
    let material = Material {
        base_color_factor: Vec4::new(0.75, 0.55, 0.35, 1.0),
        ..Material::default()
    };
    relief_mesh::shapes::bumpy_sphere(nu, nv, material)
}

fn bake_at(mesh: &Mesh, resolution: u32) -> Arc<ReliefObject> {
    let source = SourceRecord {
        file: "bumpy".into(),
        hash: "blake3:0".into(),
        triangles: mesh.triangles.len() as u64,
    };
    Arc::new(
        bake(
            mesh,
            source,
            &BakeOptions {
                resolution,
                samples: 2,
                ..BakeOptions::default()
            },
            &|_| {},
        )
        .unwrap()
        .0,
    )
}

struct Stats {
    warp: f64,
    upload: f64,
    draw: f64,
    frame: f64,
}

fn stats(r: &[FrameReport]) -> Stats {
    let m = |f: &dyn Fn(&FrameReport) -> f64| 1e3 * relief_core::median(&mut r.iter().map(f).collect::<Vec<_>>());
    Stats {
        warp: m(&|r| r.timings.warp_s),
        upload: m(&|r| r.timings.upload_s),
        draw: m(&|r| r.timings.draw_s),
        frame: m(&|r| r.timings.frame_s),
    }
}

fn path(renderer: &Renderer, n: usize, moving: bool, reliefs: bool) -> Vec<FrameSpec> {
    variant_path(renderer, n, moving, reliefs, Variant::TwoPass)
}

fn variant_path(renderer: &Renderer, n: usize, moving: bool, reliefs: bool, variant: Variant) -> Vec<FrameSpec> {
    let b = renderer.bounds().unwrap();
    (0..n)
        .map(|i| {
            let az = if moving { 30.0 + 360.0 * i as f64 / n as f64 } else { 30.0 };
            let mut s = FrameSpec::new(Camera::orbit(b.centre, az, 20.0, None, 40.0, 1.0, b));
            s.variant = variant;
            s.draw_reliefs = reliefs;
            s.draw_meshes = !reliefs;
            s
        })
        .collect()
}

/// The warp of each variant, the GPU's beside the CPU's: per frame and per face warped,
/// level 0 of `res`² faces, 512² output, moving eye, sequential, no reuse.
fn warp_per_variant(gpu: &Gpu, big: &Mesh, frames: usize, resolutions: &[u32]) {
    println!("\n### The warp per variant (ms, medians, level 0, 512² output, moving eye, sequential)\n");
    println!("| face | variant | warp per frame | faces warped per frame | warp per face | draw | frame |");
    println!("|---|---|---|---|---|---|---|");
    let target = Target::new(gpu, 512, 512, false).unwrap();
    for &res in resolutions {
        let object = bake_at(big, res);
        for variant in [Variant::TwoPass, Variant::OnePass, Variant::Gpu] {
            let mut r = Renderer::new(gpu);
            r.add_relief(object.clone(), DMat4::IDENTITY).unwrap();
            let specs = |r: &Renderer, n: usize| -> Vec<FrameSpec> {
                let mut v = variant_path(r, n, true, true, variant);
                for s in &mut v {
                    s.lod = relief_render::Lod::Level(0);
                    s.reuse_tolerance_px = 0.0;
                }
                v
            };
            let warm = specs(&r, 3);
            r.render_path(&target, &warm, Schedule::Sequential, |_, _| {}).unwrap();
            let moving = specs(&r, frames);
            let reports = r.render_path(&target, &moving, Schedule::Sequential, |_, _| {}).unwrap();
            let st = stats(&reports);
            let faces = relief_core::median(&mut reports.iter().map(|r| r.faces_warped as f64).collect::<Vec<_>>());
            println!(
                "| {res}² | {variant} | {:.2} | {faces:.1} | {:.2} | {:.2} | {:.2} |",
                st.warp,
                st.warp / faces.max(1.0),
                st.draw,
                st.frame
            );
        }
    }
}

fn main() {
    // `cargo test --all-targets` runs bench binaries too, without `--bench`: do nothing then.
    if !std::env::args().any(|a| a == "--bench") {
        println!("frame benchmark: run it with `cargo bench -p relief-render --bench frame`");
        return;
    }
    let quick = std::env::args().any(|a| a == "quick");
    let frames = if quick { 8 } else { 24 };
    let gpu = Gpu::headless().expect("the benchmark needs a graphics adapter");
    println!(
        "adapter: {}; {} frames per median; {} CPU threads",
        gpu.summary,
        frames,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let t = Instant::now();
    let big = bumpy_sphere(if quick { 250 } else { 708 }, if quick { 125 } else { 708 });
    println!(
        "model: bumpy sphere, {} triangles (generated in {:.1} s)",
        big.triangles.len(),
        t.elapsed().as_secs_f64()
    );

    warp_per_variant(&gpu, &big, frames, if quick { &[256] } else { &[256, 512] });
    if std::env::args().any(|a| a == "warp") {
        return;
    }

    println!("\n### Frame time split (ms, medians, moving eye, two-pass)\n");
    println!("| face | output | warp | upload | draw | sequential frame | overlapped frame | ideal max(warp, upload+draw) | overlap efficiency | mesh frame ({} tris) | mesh / relief |", big.triangles.len());
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut gains = Vec::new();
    for res in [256u32, 512] {
        let t = Instant::now();
        let object = bake_at(&big, res);
        eprintln!("baked {res}² in {:.1} s", t.elapsed().as_secs_f64());
        for out in [512u32, 1024] {
            let target = Target::new(&gpu, out, out, false).unwrap();
            let mut r = Renderer::new(&gpu);
            r.add_relief(object.clone(), DMat4::IDENTITY).unwrap();
            r.add_mesh(&big, DMat4::IDENTITY);
            let warm = path(&r, 3, true, true);
            r.render_path(&target, &warm, Schedule::Sequential, |_, _| {}).unwrap();
            let moving = path(&r, frames, true, true);
            let seq = stats(&r.render_path(&target, &moving, Schedule::Sequential, |_, _| {}).unwrap());
            let ovl = stats(&r.render_path(&target, &moving, Schedule::Overlapped, |_, _| {}).unwrap());
            let mesh_path = path(&r, frames.min(12), true, false);
            r.render_path(&target, &mesh_path[..2], Schedule::Sequential, |_, _| {}).unwrap();
            let mesh = stats(&r.render_path(&target, &mesh_path, Schedule::Sequential, |_, _| {}).unwrap());
            let ideal = seq.warp.max(seq.upload + seq.draw);
            println!(
                "| {res}² | {out}² | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0}% | {:.1} | {:.1}× |",
                seq.warp,
                seq.upload,
                seq.draw,
                seq.frame,
                ovl.frame,
                ideal,
                100.0 * ideal / ovl.frame,
                mesh.frame,
                mesh.frame / seq.frame
            );
            // Static eye, same sizes.
            let still = path(&r, frames, false, true);
            let s_seq = stats(&r.render_path(&target, &still, Schedule::Sequential, |_, _| {}).unwrap());
            let s_ovl = stats(&r.render_path(&target, &still, Schedule::Overlapped, |_, _| {}).unwrap());
            gains.push((res, out, seq.frame, ovl.frame, s_seq.frame, s_ovl.frame));
        }
    }
    println!("\n### Overlap gain (sequential / overlapped − 1)\n");
    println!("| face | output | moving: seq → ovl (ms) | gain | static: seq → ovl (ms) | gain |");
    println!("|---|---|---|---|---|---|");
    for (res, out, ms, mo, ss, so) in gains {
        println!(
            "| {res}² | {out}² | {ms:.2} → {mo:.2} | {:.0}% | {ss:.2} → {so:.2} | {:.0}% |",
            100.0 * (ms / mo - 1.0),
            100.0 * (ss / so - 1.0)
        );
    }

    println!("\n### Cost against triangle count (256² faces, 512² output, sequential, moving eye)\n");
    println!("| triangles | relief frame (ms) | mesh frame (ms) | mesh / relief |");
    println!("|---|---|---|---|");
    let target = Target::new(&gpu, 512, 512, false).unwrap();
    let sizes: &[(usize, usize)] = if quick {
        &[(50, 25), (250, 125)]
    } else {
        &[(71, 71), (224, 224), (708, 708)]
    };
    for &(nu, nv) in sizes {
        let mesh = if (nu, nv) == (708, 708) && !quick {
            big.clone()
        } else {
            bumpy_sphere(nu, nv)
        };
        let object = bake_at(&mesh, 256);
        let mut r = Renderer::new(&gpu);
        r.add_relief(object, DMat4::IDENTITY).unwrap();
        r.add_mesh(&mesh, DMat4::IDENTITY);
        r.render_path(&target, &path(&r, 3, true, true), Schedule::Sequential, |_, _| {})
            .unwrap();
        let relief = stats(
            &r.render_path(&target, &path(&r, frames, true, true), Schedule::Sequential, |_, _| {})
                .unwrap(),
        );
        r.render_path(&target, &path(&r, 2, true, false), Schedule::Sequential, |_, _| {})
            .unwrap();
        let m = stats(
            &r.render_path(&target, &path(&r, frames.min(12), true, false), Schedule::Sequential, |_, _| {})
                .unwrap(),
        );
        println!(
            "| {} | {:.2} | {:.2} | {:.1}× |",
            mesh.triangles.len(),
            relief.frame,
            m.frame,
            m.frame / relief.frame
        );
    }
}
