//! The GPU pre-warp (variant `gpu`) against the CPU one-pass over the bundled models'
//! standard views (docs/results, "View set"): the two renders of each view compared with
//! each other, not with the mesh; PSNR over the common pixels and coverage IoU pooled over
//! the views. `RELIEF_GPU_AGREEMENT_FULL=1` runs it at the eval's sizes (512² bakes, 512²
//! output) instead of CI's. Bakes at 128² to keep CI short; `cargo xtask eval` and
//! `relief eval --methods one-pass,gpu` measure both against the mesh at the full sizes.
//! A missing adapter fails the test (it never skips).

use std::path::Path;

use glam::DMat4;
use relief_eval::eval::{bake_model, camera_for, load_model};
use relief_render::{metrics, Bounds, FrameSpec, Gpu, Renderer, Target, Variant};

#[test]
fn gpu_warp_agrees_with_the_cpu_one_pass_on_the_bundled_models() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("needs a graphics adapter and does not skip without one: {e}"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    let models = [
        ("spot/spot_triangulated.obj", Some("spot/spot_texture.png")),
        ("kenney_alien/alien.glb", None),
        ("box_textured/BoxTextured.glb", None),
    ];
    let full = std::env::var_os("RELIEF_GPU_AGREEMENT_FULL").is_some();
    let (w, h, resolution) = if full { (512, 512, 512) } else { (160, 160, 128) };
    let target = Target::new(&gpu, w, h, false).unwrap();
    let views = relief_eval::views::standard();
    let (mut worst_psnr, mut both, mut either, mut sse_views, mut sse) = (f64::INFINITY, 0u64, 0u64, Vec::new(), 0.0);
    for (file, tex) in models {
        let input = load_model(&root.join(file), tex.map(|t| root.join(t)).as_deref()).expect("bundled model");
        let (object, _) = bake_model(&input, resolution, 2, (1, 0.0)).expect("bake");
        let b = &object.relief_box;
        let bounds = Bounds::from_box(b.min + object.origin, b.max() + object.origin);
        let mut r = Renderer::new(&gpu);
        r.add_relief(object.clone(), DMat4::IDENTITY).unwrap();
        for view in &views {
            let camera = camera_for(view, bounds, bounds, 40.0, 1.0);
            let mut shot = |variant| {
                let mut spec = FrameSpec::new(camera);
                spec.variant = variant;
                spec.draw_meshes = false;
                r.render(&target, &spec).expect("render");
                target.read_color(&gpu).expect("readback")
            };
            let (cpu, gpu_img) = (shot(Variant::OnePass), shot(Variant::Gpu));
            assert!(
                metrics::coverage(&cpu) > 0.001,
                "{} {}: the one-pass render is empty",
                input.name,
                view.name
            );
            let c = metrics::compare(&gpu_img, &cpu);
            worst_psnr = worst_psnr.min(c.psnr_db);
            if c.psnr_db.is_finite() {
                sse += 3.0 * c.both as f64 * 255.0 * 255.0 / 10f64.powf(c.psnr_db / 10.0);
            }
            both += c.both;
            either += c.either;
            sse_views.push((c.psnr_db, format!("{} {}", input.name, view.name)));
        }
    }
    sse_views.sort_by(|a, b| a.0.total_cmp(&b.0));
    let iou = both as f64 / either as f64;
    eprintln!("worst views: {:?}", &sse_views[..5]);
    let pooled = metrics::psnr_db(sse, 3 * both);
    eprintln!(
        "{} views: pooled PSNR {pooled:.2} dB, worst {worst_psnr:.2} dB, pooled IoU {iou:.5}",
        sse_views.len()
    );
    // Pooled over the views, as the eval pools; a few far and distant views of the low-poly
    // alien part more (29 dB: its coarse levels tear at almost every cell, and where the CPU's
    // order and the GPU's depth test pick different splats, whole pixels differ).
    assert!(pooled >= 40.0, "pooled PSNR {pooled:.2} dB");
    assert!(iou >= 0.999, "pooled IoU {iou:.5}");
    assert!(worst_psnr >= 25.0, "worst PSNR {worst_psnr:.2} dB ({})", sse_views[0].1);
}
