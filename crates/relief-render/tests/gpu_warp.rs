//! The GPU pre-warp (variant `gpu`) against the CPU one-pass it mirrors: the same views of
//! the same baked objects must agree (PSNR over the common pixels, coverage IoU), on
//! ordinary views and on the hard eyes (on a face plane, grazing, inside the box, very far).
//! Fails, never skips, without an adapter.

mod common;

use common::*;
use glam::{DMat4, DVec3, Vec4};
use relief_render::{Camera, FrameSpec, Renderer, Target, Variant};

/// Render `camera` with `variant`, reliefs only; the image and the frame's report.
fn shot(
    gpu: &relief_render::Gpu,
    r: &mut Renderer,
    target: &Target,
    camera: Camera,
    variant: Variant,
) -> (image::RgbaImage, relief_render::FrameReport) {
    let mut spec = FrameSpec::new(camera);
    spec.variant = variant;
    spec.draw_meshes = false;
    spec.reuse_tolerance_px = 0.0;
    let rep = r.render(target, &spec).expect("render");
    (target.read_color(gpu).expect("readback"), rep)
}

/// The GPU warp against the CPU one-pass (default options) over `cameras`:
/// the worst PSNR over the common pixels, and the coverage IoU pooled over the views (pixels
/// both cover over pixels either covers, summed: a small object's few silhouette pixels do
/// not decide alone).
fn agreement(name: &str, object: std::sync::Arc<relief_core::ReliefObject>, cameras: impl Fn(&Renderer) -> Vec<Camera>) -> (f64, f64) {
    let gpu = gpu();
    let mut r = Renderer::new(&gpu);
    r.add_relief(object, DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    let (mut psnr, mut both, mut either) = (f64::INFINITY, 0u64, 0u64);
    for (k, camera) in cameras(&r).into_iter().enumerate() {
        let (cpu, _) = shot(&gpu, &mut r, &target, camera, Variant::OnePass);
        let (gpu_img, rep) = shot(&gpu, &mut r, &target, camera, Variant::Gpu);
        assert!(rep.faces_warped >= 1, "{name} view {k}: the GPU warp warped nothing");
        let c = compare(&gpu_img, &cpu);
        eprintln!("{name} view {k}: PSNR {:.2} dB, IoU {:.5}", c.psnr_db, c.coverage_iou);
        if c.psnr_db < 40.0 || c.coverage_iou < 0.998 {
            keep(&format!("gpu_warp_{name}_{k}_gpu"), &gpu_img);
            keep(&format!("gpu_warp_{name}_{k}_cpu"), &cpu);
            keep_diff(&format!("gpu_warp_{name}_{k}_diff"), &gpu_img, &cpu);
        }
        psnr = psnr.min(c.psnr_db);
        both += c.both;
        either += c.either;
    }
    (psnr, both as f64 / either as f64)
}

fn ring(r: &Renderer) -> Vec<Camera> {
    [(30.0, 25.0), (135.0, -20.0), (250.0, 40.0), (0.0, 89.0)]
        .into_iter()
        .map(|(az, el)| orbit(r, az, el))
        .collect()
}

/// `mesh` with a high-contrast vertex-colour pattern (about 12 texels a period at the bakes
/// here), so that a texel's position a fraction off shows in the colours.
fn patterned(mut mesh: relief_mesh::Mesh) -> relief_mesh::Mesh {
    for (c, p) in mesh.colors.iter_mut().zip(&mesh.positions) {
        let t = (9.0 * p.x).sin() * (9.0 * p.y).sin() * (9.0 * p.z).sin();
        *c = if t > 0.0 {
            Vec4::new(1.0, 0.9, 0.2, 1.0)
        } else {
            Vec4::new(0.1, 0.2, 0.9, 1.0)
        };
    }
    mesh
}

#[test]
fn gpu_warp_agrees_with_the_cpu_one_pass_on_a_sphere_and_a_torus_with_layers() {
    let sphere = bake_mesh(&patterned(sphere(DVec3::ZERO, 1.0, 160, 80, Vec4::ONE)), 96);
    let (psnr, iou) = agreement("sphere", sphere, ring);
    assert!(psnr >= 40.0 && iou >= 0.999, "sphere: PSNR {psnr:.2} dB, IoU {iou:.5}");
    let torus = bake_mesh_layers(&torus(1.0, 0.35, 64, 24, Vec4::new(0.3, 0.7, 0.4, 1.0)), 96, 2);
    let (psnr, iou) = agreement("torus", torus, ring);
    assert!(psnr >= 40.0 && iou >= 0.999, "torus: PSNR {psnr:.2} dB, IoU {iou:.5}");
}

/// The hard eyes: on a face plane, grazing, very far: as close to the CPU one-pass as the
/// ordinary views.
#[test]
fn gpu_warp_agrees_with_the_cpu_one_pass_from_the_hard_eyes() {
    let torus = bake_mesh(&torus(1.0, 0.35, 64, 24, Vec4::new(0.3, 0.7, 0.4, 1.0)), 96);
    let (psnr, iou) = agreement("hard", torus, |r| {
        let b = r.bounds().unwrap();
        let at = |eye: DVec3| Camera::look_at(eye, DVec3::ZERO, 40.0, b);
        let mut far = at(DVec3::new(3.0e3, 2.0e3, 4.0e3));
        far.fov_y_deg = 0.08;
        // On the +y face plane of the box (the torus' top at 0.35), grazing over it, far.
        vec![at(DVec3::new(3.0, 0.35, 2.0)), at(DVec3::new(4.0, 0.5, 0.3)), far]
    });
    assert!(psnr >= 40.0 && iou >= 0.999, "hard eyes: PSNR {psnr:.2} dB, IoU {iou:.5}");
}

/// From inside the box (every face drawn from an inner plane) the two part: the CPU
/// one-pass's order draws a false fold there that the GPU's depth test does not. Both
/// against the mesh instead: the GPU warp no worse.
#[test]
fn gpu_warp_from_inside_the_box_is_no_worse_than_the_cpu_one_pass_against_the_mesh() {
    let gpu = gpu();
    let mesh = torus(1.0, 0.35, 64, 24, Vec4::new(0.3, 0.7, 0.4, 1.0));
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 96), DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    let b = r.bounds().unwrap();
    // In the hole of the torus, looking at the inside of its tube.
    let camera = Camera::look_at(DVec3::new(0.0, 0.1, 0.0), DVec3::new(1.0, -0.1, 0.2), 40.0, b);
    let mut against_mesh = Vec::new();
    for variant in [Variant::OnePass, Variant::Gpu] {
        let mut spec = FrameSpec::new(camera);
        spec.variant = variant;
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        let c = compare(&relief, &mesh_img);
        eprintln!(
            "inside the box, {variant} against the mesh: PSNR {:.2} dB, IoU {:.4}",
            c.psnr_db, c.coverage_iou
        );
        keep(&format!("gpu_warp_inside_{variant}"), &relief);
        against_mesh.push(c);
    }
    let (cpu, gpu_c) = (&against_mesh[0], &against_mesh[1]);
    assert!(
        gpu_c.psnr_db >= cpu.psnr_db - 0.5,
        "GPU {:.2} dB, CPU {:.2} dB",
        gpu_c.psnr_db,
        cpu.psnr_db
    );
    assert!(
        gpu_c.coverage_iou >= cpu.coverage_iou - 0.002,
        "GPU IoU {:.4}, CPU {:.4}",
        gpu_c.coverage_iou,
        cpu.coverage_iou
    );
}

/// The hose of the development set, baked with two layers, once for every eye.
fn hose() -> &'static (relief_mesh::Mesh, std::sync::Arc<relief_core::ReliefObject>) {
    use std::sync::OnceLock;
    static MODEL: OnceLock<(relief_mesh::Mesh, std::sync::Arc<relief_core::ReliefObject>)> = OnceLock::new();
    MODEL.get_or_init(|| {
        let mesh = relief_mesh::devset::models()
            .into_iter()
            .find(|m| m.name == "dev-hose")
            .expect("the hose")
            .mesh;
        let object = bake_mesh_layers(&mesh, 128, 2);
        (mesh, object)
    })
}

/// From the orbit eye (`az`, `el`, `distance` in units of the distance that frames the
/// object) around the hose: the GPU warp as close to the mesh as the CPU one-pass, and close
/// to it; the failure names the eye and every figure.
fn hose_from_eye(az: f64, el: f64, distance: f64) -> Result<(), String> {
    let (mesh, object) = hose();
    let gpu = gpu();
    let mut r = Renderer::new(&gpu);
    r.add_relief(object.clone(), DMat4::IDENTITY).unwrap();
    r.add_mesh(mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    let b = r.bounds().unwrap();
    let camera = Camera::orbit(
        b.centre,
        az,
        el,
        Some(distance * b.radius / (20.0f64).to_radians().sin()),
        40.0,
        1.0,
        b,
    );
    let (cpu, _) = shot(&gpu, &mut r, &target, camera, Variant::OnePass);
    let (gpu_img, _) = shot(&gpu, &mut r, &target, camera, Variant::Gpu);
    let mut spec = FrameSpec::new(camera);
    spec.draw_reliefs = false;
    r.render(&target, &spec).unwrap();
    let truth = target.read_color(&gpu).unwrap();
    let (g, c) = (compare(&gpu_img, &truth), compare(&cpu, &truth));
    let agree = compare(&gpu_img, &cpu);
    let at = format!("az {az:.1} el {el:.1} d {distance:.2}: against the mesh GPU {:.2} dB, IoU {:.4}, CPU {:.2} dB, IoU {:.4}; with each other {:.2} dB, IoU {:.4}", g.psnr_db, g.coverage_iou, c.psnr_db, c.coverage_iou, agree.psnr_db, agree.coverage_iou);
    eprintln!("{at}");
    let name = format!("gpu_warp_hose_{az:.0}_{el:.0}_{distance:.2}");
    keep(&format!("{name}_gpu"), &gpu_img);
    keep(&format!("{name}_cpu"), &cpu);
    keep(&format!("{name}_mesh"), &truth);
    keep_diff(&format!("{name}_diff"), &gpu_img, &cpu);
    if !(g.psnr_db >= c.psnr_db - 1.0 && g.coverage_iou >= c.coverage_iou - 0.005) {
        return Err(format!("further from the mesh than the CPU: {at}"));
    }
    if !(agree.psnr_db >= 30.0 && agree.coverage_iou >= 0.995) {
        return Err(format!("apart from the CPU: {at}"));
    }
    Ok(())
}

/// Eyes the property test below once found failing (with 96² faces and a 128² target),
/// kept as fixed cases. All but the first graze a face plane from beside the box (0.02 to
/// 0.06 of its size in front of it): warped on that plane, the face drew sheets outside the
/// silhouette, differently on the GPU and the CPU (agreement down to 19 dB, IoU 0.88); now
/// it is warped from an inner plane. The first is a checker on the plinth seen at 7°, which
/// aliased apart at the 128² target.
#[test]
fn gpu_warp_is_as_good_as_the_cpu_one_pass_from_eyes_once_found_failing() {
    for (az, el, d) in [
        (143.11979767032642, 6.961087218694675, 1.529183741845384),
        (194.476433601002, -21.223679837462107, 0.9834520813139465),
        (14.1, -2.4, 0.92),
        (202.7, -9.6, 0.91),
        (77.1, 31.7, 1.22),
    ] {
        hose_from_eye(az, el, d).unwrap();
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, failure_persistence: None, ..Default::default() })]

    /// From any eye around the development set's hose coiled over a plinth (tears, skins,
    /// a second layer; near, far, above, below, beside the box between two face planes,
    /// where faces come from inner planes), the GPU warp is as close to the mesh as the CPU
    /// one-pass, and close to it.
    #[test]
    fn gpu_warp_is_as_good_as_the_cpu_one_pass_from_any_eye(az in 0.0f64..360.0, el in -89.0f64..89.0, distance in 0.9f64..2.2) {
        hose_from_eye(az, el, distance).map_err(proptest::test_runner::TestCaseError::fail)?;
    }
}
