//! Heap allocations per warm frame (the shared counting global allocator,
//! `relief_core::testing::alloc`; in its own test binary so it counts nothing else).
//!
//! A frame cannot allocate nothing: wgpu allocates in every queue write (a staging buffer)
//! and every submission, and Mesa's driver mallocs on its own (not counted here: it does not
//! go through Rust's allocator). What this test holds is that the relief adds nothing of its
//! own: beyond a mesh frame's allocations, only a bounded number per queue write of the faces
//! drawn (their uniforms) and warped (their textures), measured with heaptrack to be wgpu's
//! (`Queue::write_texture`, `Queue::write_buffer`).

mod common;

use common::*;
use glam::{DMat4, Vec4};
use relief_core::testing::alloc::{self, CountingAlloc};
use relief_render::{Camera, FrameSpec, Renderer, Target, Variant};

#[global_allocator]
static A: CountingAlloc = CountingAlloc;

#[test]
fn allocations_per_frame() {
    let gpu = gpu();
    let mesh = torus(1.0, 0.35, 64, 24, Vec4::new(0.3, 0.7, 0.4, 1.0));
    let object = bake_mesh_layers(&mesh, 64, 2);
    let target = Target::new(&gpu, 96, 96, false).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    // (allocations per frame, faces drawn, faces warped)
    let count = |variant: Option<Variant>, moving: bool| {
        let mut r = Renderer::new(&gpu);
        r.add_relief(object.clone(), DMat4::IDENTITY).unwrap();
        r.add_mesh(&mesh, DMat4::IDENTITY);
        let b = r.bounds().unwrap();
        let spec = |k: usize| {
            let az = if moving { 30.0 + 7.0 * k as f64 } else { 30.0 };
            let mut s = FrameSpec::new(Camera::orbit(b.centre, az, 25.0, None, 40.0, 1.0, b));
            s.draw_reliefs = variant.is_some();
            s.draw_meshes = variant.is_none();
            s.variant = variant.unwrap_or(Variant::OnePass);
            s
        };
        pool.install(|| {
            for k in 0..4 {
                r.render(&target, &spec(k)).unwrap();
            }
            let n = 8;
            let (mut drawn, mut warped) = (0, 0);
            alloc::reset();
            for k in 4..4 + n {
                let rep = r.render(&target, &spec(k)).unwrap();
                drawn += rep.faces_drawn;
                warped += rep.faces_warped;
            }
            (
                alloc::usage().count as f64 / n as f64,
                drawn as f64 / n as f64,
                warped as f64 / n as f64,
            )
        })
    };
    let (mesh_frame, ..) = count(None, true);
    let one_pass = count(Some(Variant::OnePass), true);
    let reused = count(Some(Variant::OnePass), false);
    let gpu_warp = count(Some(Variant::Gpu), true);
    eprintln!(
        "allocations per frame: mesh {mesh_frame:.0}; one-pass {:.0} ({:.1} faces drawn, {:.1} warped); reused {:.0} ({:.1} drawn, {:.1} warped); gpu {:.0} ({:.1} drawn, {:.1} warped)",
        one_pass.0, one_pass.1, one_pass.2, reused.0, reused.1, reused.2, gpu_warp.0, gpu_warp.1, gpu_warp.2
    );
    // Measured (lavapipe): about 8 more per face drawn (its uniform's write, its draw's
    // commands), 60 per face warped on the CPU (three texture writes and a uniform) and 82 on
    // the GPU (two uniform writes and a render pass; its bind groups are made once). A warp
    // or upload that allocated per row or per texel would break these bounds many times over.
    let bound = |(_, drawn, warped): (f64, f64, f64), per_warp: f64| mesh_frame + 10.0 * drawn + per_warp * warped;
    assert_eq!(reused.2, 0.0, "a static eye reuses every warped image");
    assert!(
        reused.0 <= bound(reused, 0.0),
        "reused frame: {reused:?} against the mesh's {mesh_frame}"
    );
    assert!(
        one_pass.0 <= bound(one_pass, 70.0),
        "one-pass frame: {one_pass:?} against the mesh's {mesh_frame}"
    );
    assert!(
        gpu_warp.0 <= bound(gpu_warp, 100.0),
        "gpu frame: {gpu_warp:?} against the mesh's {mesh_frame}"
    );
}
