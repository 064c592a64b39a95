//! GPU per-pixel relief mapping (ray-marching the baked faces) against the mesh render, on the
//! real device (lavapipe in CI). Every test fails, never skips, without an adapter.

mod common;

use common::*;
use glam::{DMat4, DVec3, Vec3, Vec4};
use relief_mesh::Mesh;
use relief_render::{Camera, FrameSpec, RayMarch, Renderer, Target};

fn raymarch_spec(camera: Camera, linear_steps: u32) -> FrameSpec {
    let mut spec = FrameSpec::new(camera);
    spec.raymarch = Some(RayMarch::with_steps(linear_steps));
    spec
}

/// Ray-march `mesh`'s bake from several views and check PSNR (over the pixels both cover) and
/// coverage IoU against the mesh render (bounds quoted in docs/render.md).
fn raymarch_against_mesh(name: &str, mesh: &relief_mesh::Mesh, resolution: u32, steps: u32, min_psnr_db: f64, min_iou: f64) {
    against_mesh(mesh, resolution, &FIVE_VIEWS, |i, (az, el), camera| {
        vec![MeshCheck {
            label: format!("raymarch {name} view {i} ({az}, {el}) {steps} steps"),
            keep: format!("raymarch_{name}_{i}"),
            spec: raymarch_spec(camera, steps),
            min_psnr_db,
            min_iou,
        }]
    });
}

#[test]
fn raymarched_sphere_matches_the_mesh_render_from_several_views() {
    let mesh = sphere(DVec3::ZERO, 1.0, 96, 48, Vec4::new(0.8, 0.5, 0.3, 1.0));
    raymarch_against_mesh("sphere", &mesh, 128, 32, 45.0, 0.99);
}

#[test]
fn raymarched_bumpy_ellipsoid_matches_the_mesh_render_from_several_views() {
    let mesh = parametric(128, 64, Vec4::new(0.8, 0.5, 0.3, 1.0), |s, t| {
        let (phi, theta) = (2.0 * std::f64::consts::PI * s, std::f64::consts::PI * t);
        let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        let radii = DVec3::new(1.3, 0.8, 1.0) * (1.0 + 0.06 * (5.0 * phi).sin() * (3.0 * theta).sin());
        let p = d * radii;
        (p, (p / (radii * radii)).normalize())
    });
    raymarch_against_mesh("ellipsoid", &mesh, 128, 32, 28.0, 0.98);
}

/// RMS colour error (8-bit levels) over the pixels either render covers, an uncovered pixel
/// counting as black: holes and spill are errors too.
fn union_rmse(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let (mut se, mut n) = (0.0, 0u64);
    for (p, q) in a.pixels().zip(b.pixels()) {
        if p[3] == 0 && q[3] == 0 {
            continue;
        }
        n += 1;
        for k in 0..3 {
            let (x, y) = (if p[3] > 0 { p[k] } else { 0 }, if q[3] > 0 { q[k] } else { 0 });
            se += (x as f64 - y as f64).powi(2);
        }
    }
    (se / (3.0 * n.max(1) as f64)).sqrt()
}

/// An egg-crate height field, y = A·sin(ωx)·sin(ωz) over [−1, 1]²: seen at a low angle, the
/// ray crosses several bumps per step of a coarse linear search.
fn egg_crate() -> Mesh {
    let (a, w) = (0.25, 2.0 * std::f64::consts::PI);
    parametric(192, 192, Vec4::new(0.7, 0.6, 0.4, 1.0), |s, t| {
        let (x, z) = (2.0 * s - 1.0, 1.0 - 2.0 * t);
        let y = a * (w * x).sin() * (w * z).sin();
        let (dx, dz) = (a * w * (w * x).cos() * (w * z).sin(), a * w * (w * x).sin() * (w * z).cos());
        (DVec3::new(x, y, z), DVec3::new(-dx, 1.0, -dz).normalize())
    })
}

#[test]
fn more_steps_do_not_get_worse_on_a_view_with_strong_parallax() {
    let gpu = gpu();
    let mesh = egg_crate();
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 128), DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    // 15° above the plane (75° from the +y face's normal): strong parallax.
    let camera = orbit(&r, 30.0, 15.0);
    let mut errors = Vec::new();
    for steps in [2, 4, 8, 16, 32, 64] {
        let spec = raymarch_spec(camera, steps);
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        let e = union_rmse(&relief, &mesh_img);
        let c = compare(&relief, &mesh_img);
        keep_diff(&format!("raymarch_eggcrate_{steps}"), &relief, &mesh_img);
        eprintln!(
            "egg crate, {steps} linear steps: RMS error {e:.2}, PSNR ∩ {:.1} dB, IoU {:.4}",
            c.psnr_db, c.coverage_iou
        );
        errors.push((steps, e));
    }
    for w in errors.windows(2) {
        let ((s0, e0), (s1, e1)) = (w[0], w[1]);
        // Allow a little noise between neighbours; the trend must not go up.
        assert!(e1 <= e0 + 0.5, "{s1} steps ({e1:.2}) worse than {s0} steps ({e0:.2})");
    }
    let (first, last) = (errors[0].1, errors.last().unwrap().1);
    assert!(
        last < 0.75 * first,
        "64 steps ({last:.2}) should clearly beat 2 steps ({first:.2}) on this view"
    );
}

#[test]
fn raymarch_frames_warp_and_upload_nothing_and_march_the_faces_their_rays_run_along() {
    let gpu = gpu();
    let mesh = sphere(DVec3::ZERO, 1.0, 32, 16, Vec4::ONE);
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 48), DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 64, 64, false).unwrap();
    let spec = raymarch_spec(orbit(&r, 45.0, 35.0), 16);
    for _ in 0..2 {
        let rep = r.render(&target, &spec).unwrap();
        assert_eq!(rep.faces_drawn, 3, "a corner view sees three faces");
        assert_eq!(rep.timings.warp_s, 0.0);
        assert_eq!(rep.timings.upload_s, 0.0);
        assert!(rep.timings.draw_s > 0.0);
    }
    assert!(relief_render::metrics::coverage(&target.read_color(&gpu).unwrap()) > 0.1);
    let face_on = raymarch_spec(
        Camera::look_at(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, 40.0, r.bounds().unwrap()),
        16,
    );
    // The face looked at, and the four whose slabs the eye is in: rays through the box run
    // each of their ways (into the box from its plane) somewhere.
    assert_eq!(
        r.render(&target, &face_on).unwrap().faces_drawn,
        5,
        "a face-on view marches five faces"
    );
}

#[test]
fn raymarched_objects_intersect_each_other_and_meshes_correctly() {
    let gpu = gpu();
    let red = sphere(DVec3::ZERO, 1.0, 64, 32, Vec4::new(0.9, 0.1, 0.1, 1.0));
    let green = sphere(DVec3::ZERO, 1.0, 64, 32, Vec4::new(0.1, 0.9, 0.1, 1.0));
    let (m_red, m_green) = (
        DMat4::from_translation(DVec3::new(-0.5, 0.0, 0.0)),
        DMat4::from_translation(DVec3::new(0.5, 0.1, 0.2)),
    );
    // Two interpenetrating relief spheres and a blue plane mesh cutting both.
    let plane = quad(
        Vec3::new(0.0, 0.1, 0.0),
        Vec3::new(1.9, 0.0, 0.5),
        Vec3::new(0.0, 0.4, 1.4),
        Vec4::new(0.1, 0.1, 0.9, 1.0),
    );
    let mut with_relief = Renderer::new(&gpu);
    with_relief.add_relief(bake_mesh(&red, 96), m_red).unwrap();
    with_relief.add_relief(bake_mesh(&green, 96), m_green).unwrap();
    with_relief.add_mesh(&plane, DMat4::IDENTITY);
    let mut ground_truth = Renderer::new(&gpu);
    ground_truth.add_mesh(&red, m_red);
    ground_truth.add_mesh(&green, m_green);
    ground_truth.add_mesh(&plane, DMat4::IDENTITY);
    let target = Target::new(&gpu, 160, 160, false).unwrap();
    for (az, el) in [(0.0, 10.0), (70.0, 30.0), (160.0, -20.0), (250.0, -25.0)] {
        let spec = raymarch_spec(orbit(&ground_truth, az, el), 32);
        with_relief.render(&target, &spec).unwrap();
        let a = target.read_color(&gpu).unwrap();
        ground_truth.render(&target, &spec).unwrap();
        let b = target.read_color(&gpu).unwrap();
        keep(&format!("raymarch_scene_{az}_relief"), &a);
        keep(&format!("raymarch_scene_{az}_mesh"), &b);
        let agree = channel_agreement(&a, &b);
        let c = compare(&a, &b);
        eprintln!(
            "({az}, {el}): agreement {agree:.4}, IoU {:.4}, PSNR {:.1}",
            c.coverage_iou, c.psnr_db
        );
        assert!(
            agree > 0.99,
            "which surface is in front disagrees on {:.2}% of pixels",
            100.0 * (1.0 - agree)
        );
        assert!(c.coverage_iou > 0.97);
    }
}

#[test]
fn overlapped_schedule_draws_the_same_raymarched_frames_as_sequential() {
    let gpu = gpu();
    let mesh = torus(1.0, 0.4, 48, 24, Vec4::new(0.8, 0.6, 0.2, 1.0));
    let mut r = Renderer::new(&gpu);
    let object = bake_mesh(&mesh, 64);
    // At most five faces (one per axis whose slab the eye is outside of, two per axis whose
    // slab it is in, and it is outside at least one), each with its layers (the torus has
    // layers behind the first).
    let most = 5 * object.faces.keys().map(|&f| object.layer_count(f) as usize).max().unwrap();
    r.add_relief(object, DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 96, 96, false).unwrap();
    let specs: Vec<FrameSpec> = (0..4).map(|i| raymarch_spec(orbit(&r, 50.0 * i as f64, 20.0), 16)).collect();
    for reports in frames_under_both_schedules(&gpu, &mut r, &target, &specs) {
        assert!(reports
            .iter()
            .all(|rep| rep.faces_drawn >= 1 && rep.faces_drawn <= most && rep.timings.warp_s == 0.0));
    }
}

#[test]
fn raymarch_with_the_eye_inside_the_box_warns_and_renders_no_nan() {
    let gpu = gpu();
    let mesh = sphere(DVec3::ZERO, 1.0, 32, 16, Vec4::ONE);
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 32), DMat4::IDENTITY).unwrap();
    let plane = quad(Vec3::new(0.0, 0.0, -3.0), Vec3::X * 2.0, Vec3::Y * 2.0, Vec4::ONE);
    r.add_mesh(&plane, DMat4::IDENTITY);
    let target = Target::new(&gpu, 64, 64, true).unwrap();
    let b = r.bounds().unwrap();
    for eye in [DVec3::ZERO, DVec3::new(0.3, -0.2, 0.95)] {
        let spec = raymarch_spec(Camera::look_at(eye, DVec3::new(0.0, 0.0, -3.0), 60.0, b), 32);
        let report = r.render(&target, &spec).unwrap();
        assert!(!report.warnings.is_empty(), "eye {eye:?}: expected a warning");
        let g = target.read_gbuffer(&gpu).unwrap().unwrap();
        assert!(g.iter().flatten().all(|x| x.is_finite()), "NaN in the G-buffer");
        assert!(
            target.read_color(&gpu).unwrap().get_pixel(32, 32)[3] == 255,
            "the mesh behind is drawn"
        );
    }
}

#[test]
fn bad_step_counts_are_rejected() {
    let gpu = gpu();
    let mut r = Renderer::new(&gpu);
    let target = Target::new(&gpu, 8, 8, false).unwrap();
    let camera = Camera::look_at(
        DVec3::Z * 3.0,
        DVec3::ZERO,
        40.0,
        relief_render::Bounds {
            centre: DVec3::ZERO,
            radius: 1.0,
        },
    );
    for m in [
        RayMarch::with_steps(0),
        RayMarch {
            binary_steps: 1000,
            ..RayMarch::with_steps(8)
        },
    ] {
        let mut spec = FrameSpec::new(camera);
        spec.raymarch = Some(m);
        let err = r.render(&target, &spec).unwrap_err().to_string();
        assert!(err.contains("steps"), "{err}");
    }
}

#[test]
fn a_rotated_and_scaled_raymarched_object_matches_its_mesh() {
    let gpu = gpu();
    let mesh = parametric(96, 48, Vec4::new(0.3, 0.6, 0.8, 1.0), |s, t| {
        let (phi, theta) = (2.0 * std::f64::consts::PI * s, std::f64::consts::PI * t);
        let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        let radii = DVec3::new(1.2, 0.7, 0.9);
        let p = d * radii;
        (p, (p / (radii * radii)).normalize())
    });
    let model = DMat4::from_translation(DVec3::new(0.4, -0.2, 0.3))
        * DMat4::from_rotation_y(0.6)
        * DMat4::from_rotation_x(-0.4)
        * DMat4::from_scale(DVec3::splat(1.5));
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 128), model).unwrap();
    r.add_mesh(&mesh, model);
    let target = Target::new(&gpu, 160, 160, false).unwrap();
    for (az, el) in [(20.0, 15.0), (140.0, -35.0)] {
        let spec = raymarch_spec(orbit(&r, az, el), 32);
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        assert_close_to_mesh(
            &format!("transformed ({az}, {el})"),
            &format!("raymarch_transformed_{az}"),
            &relief,
            &mesh_img,
            45.0,
            0.98,
        );
    }
}

/// The development set's chair baked at 256² and its mesh, in a renderer, and a 256² target.
fn chair_at_256(gpu: &relief_render::Gpu) -> (Renderer, Target) {
    let chair = relief_mesh::devset::chair();
    let mut r = Renderer::new(gpu);
    r.add_relief(bake_mesh(&chair, 256), DMat4::IDENTITY).unwrap();
    r.add_mesh(&chair, DMat4::IDENTITY);
    let target = Target::new(gpu, 256, 256, false).unwrap();
    (r, target)
}

/// The development set's chair (slats, legs and rungs a few texels thick) from below the seat
/// (15° under the horizon, the eye between the planes of the box's top and bottom): equal
/// linear steps step over the thin parts, and the seat's underside is held only by the bottom
/// face's layer, whose plane the eye is inside of. Measured (256² bake, 256² output,
/// lavapipe): IoU against the mesh 0.98 with texel steps, 0.91 with 32 linear steps; 0.87
/// with texel steps when only the faces the eye is outside of were marched. On 2026-12-18
/// (the bakes of that day): 0.969 with texel steps, 0.934 with 32 steps, 0.941 once the
/// linear search re-arms beneath a layer's nearer parts
/// (`a_ray_beneath_a_nearer_part_of_a_layer_still_meets_the_layer_behind_it`).
#[test]
fn texel_search_keeps_thin_parts_and_the_underside_seen_through_a_side() {
    let gpu = gpu();
    let (mut r, target) = chair_at_256(&gpu);
    let camera = orbit(&r, 120.0, -15.0);
    let mut iou = Vec::new();
    let texels = RayMarch {
        search: relief_render::Search::Texels,
        ..RayMarch::default()
    };
    for (name, m) in [("texel", texels), ("32-steps", RayMarch::with_steps(32))] {
        let mut spec = FrameSpec::new(camera);
        spec.raymarch = Some(m);
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        keep_diff(&format!("raymarch_chair_{name}"), &relief, &mesh_img);
        let c = compare(&relief, &mesh_img);
        eprintln!("chair from below, {name}: IoU {:.4}, PSNR ∩ {:.1} dB", c.coverage_iou, c.psnr_db);
        iou.push(c.coverage_iou);
    }
    assert!(iou[0] >= 0.96, "texel steps: IoU {:.4} against the mesh", iou[0]);
    assert!(
        iou[0] > iou[1] + 0.02,
        "texel steps ({:.4}) should clearly beat 32 linear steps ({:.4})",
        iou[0],
        iou[1]
    );
}

/// An asset whose one baked face is a face the eye is not outside of but inside the slab of
/// (between its plane and the opposite one): the rays through the box that run that face's
/// way (into the box from its plane) meet its layers front first, so the ray-march draws what
/// it saw. The frame must list the face for that, not only the faces the eye is outside of.
#[test]
fn a_face_whose_slab_the_eye_is_in_is_marched() {
    let gpu = gpu();
    let colour = Vec4::new(0.7, 0.6, 0.4, 1.0);
    // A wall facing +x at x = -0.5, and a small block in a far corner so that the box spans
    // x in [-0.5, 0.5]; only the +x face is baked.
    let mut mesh = quad(Vec3::new(-0.5, 0.0, 0.0), Vec3::Y, Vec3::Z, colour);
    mesh.append(cuboid(DVec3::new(0.4, 0.9, -1.0), DVec3::new(0.5, 1.0, -0.9), colour));
    let source = relief_core::SourceRecord {
        file: "generated".into(),
        hash: "blake3:0".into(),
        triangles: mesh.triangles.len() as u64,
    };
    let options = relief_bake::BakeOptions {
        resolution: 128,
        faces: vec![relief_core::Face::PosX],
        ..Default::default()
    };
    let object = std::sync::Arc::new(relief_bake::bake(&mesh, source, &options, &|_| {}).expect("bake").0);
    let mut r = Renderer::new(&gpu);
    r.add_relief(object, DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 128, 128, false).unwrap();
    // The eye in front of the +z side, at x = 0.45: inside the +x face's slab, looking at the
    // wall from its +x side.
    let camera = Camera::look_at(DVec3::new(0.45, 0.0, 2.5), DVec3::new(-0.5, 0.0, 0.0), 50.0, r.bounds().unwrap());
    let (marched, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &raymarch_spec(camera, 32));
    keep("raymarch_slab_face", &marched);
    keep("raymarch_slab_face_mesh", &mesh_img);
    let c = compare(&marched, &mesh_img);
    assert!(c.coverage_iou > 0.9, "IoU {:.3} against the mesh", c.coverage_iou);
}

/// A layer behind the first is a patchwork of surfaces at different depths, and below each
/// of them is not solid to the back of the box: a ray that passes beneath a nearer part of a
/// layer (a slat of the development set's chair seen past another) may still meet a surface
/// of that layer further on, from above. The linear search re-arms once the ray is more than
/// its slab (6 texels and a step) below the surface under it. Measured (256² bake, 256²
/// output, 32 steps, lavapipe), coverage IoU against the mesh over eight oblique views: mean
/// 0.9406, least 0.9308 (0.9327 and 0.9219 without re-arming: the strip under the seat's
/// front edge, held by a layer behind, and parts of the slats were missing); no view worse.
#[test]
fn a_ray_beneath_a_nearer_part_of_a_layer_still_meets_the_layer_behind_it() {
    let gpu = gpu();
    let (mut r, target) = chair_at_256(&gpu);
    let mut ious = Vec::new();
    for k in 0..8 {
        let (az, el) = (22.5 + 45.0 * k as f64, if k % 2 == 0 { 30.0 } else { -20.0 });
        let spec = raymarch_spec(orbit(&r, az, el), 32);
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        keep_diff(&format!("raymarch_chair_layers_{k}"), &relief, &mesh_img);
        let c = compare(&relief, &mesh_img);
        eprintln!("chair ({az}, {el}): IoU {:.4}, PSNR ∩ {:.1} dB", c.coverage_iou, c.psnr_db);
        ious.push(c.coverage_iou);
    }
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    let least = ious.iter().copied().fold(1.0, f64::min);
    assert!(
        mean >= 0.937 && least >= 0.926,
        "coverage IoU against the mesh: mean {mean:.4}, least {least:.4}"
    );
}
