//! The process's resident memory over many warm frames, the driver's own allocations
//! included (which the counting allocator of `alloc.rs` cannot see): it must level off.
//! Mesa's lavapipe recompiles a shader whenever a uniform its loops are bounded by is
//! written, with the value inlined, and keeps every copy; a light-count loop bounded by the
//! globals did that every frame (about 3 MB a frame for the ray-march), so a long eval grew
//! by gigabytes. Linux only (`/proc/self/statm`), one test per binary so nothing else
//! allocates beside it; fails, never skips, without an adapter.

mod common;

use common::*;
use glam::{DMat4, Vec4};
use relief_render::{FrameSpec, RayMarch, Renderer, Target, Variant};

/// Resident set size in MiB.
fn resident_mib() -> f64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: f64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .expect("resident pages");
    pages * 4096.0 / (1024.0 * 1024.0)
}

#[test]
fn warm_frames_do_not_grow_the_process() {
    let gpu = gpu();
    let mesh = torus(1.0, 0.35, 48, 16, Vec4::new(0.3, 0.7, 0.4, 1.0));
    let object = bake_mesh_layers(&mesh, 32, 2);
    let target = Target::new(&gpu, 64, 64, false).unwrap();
    let mut r = Renderer::new(&gpu);
    r.add_relief(object, DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let specs: Vec<FrameSpec> = (0..4)
        .flat_map(|k| {
            let camera = orbit(&r, 30.0 + 10.0 * k as f64, 20.0);
            let mut march = FrameSpec::new(camera);
            march.raymarch = Some(RayMarch::default());
            march.draw_meshes = false;
            let mut warp = FrameSpec::new(camera);
            warp.variant = Variant::OnePass;
            [march, warp]
        })
        .collect();
    let frames = |n: usize, r: &mut Renderer| {
        for k in 0..n {
            r.render(&target, &specs[k % specs.len()]).unwrap();
        }
        target.read_color(&gpu).unwrap();
    };
    // Warm: pipelines compiled, textures uploaded, buffers grown.
    frames(16, &mut r);
    let before = resident_mib();
    frames(64, &mut r);
    let grown = resident_mib() - before;
    eprintln!("64 warm frames (32 ray-marched): resident memory grew {grown:.1} MiB");
    // Measured: 0.0 MiB; with the light loop bounded by the uniform, 120 MiB.
    assert!(grown < 24.0, "64 warm frames grew the process by {grown:.1} MiB");
}
