//! Rendering on the real device (lavapipe in CI): relief against mesh, depth, lighting,
//! robustness. Every test fails, never skips, without an adapter.

mod common;

use common::*;
use glam::{DMat4, DVec3, Vec3, Vec4};
use relief_render::{Camera, FrameSpec, Light, Material, RayMarch, Renderer, Target, Variant};

fn srgb(c: f32) -> u8 {
    relief_mesh::linear_to_srgb(c)
}

/// Two blank renders are no match: the tests' comparison refuses a reference that covers
/// nothing (the metrics alone would score them IoU 1 and PSNR ∞).
#[test]
#[should_panic(expected = "nothing to compare")]
fn blank_renders_are_refused_as_a_comparison() {
    let blank = image::RgbaImage::new(64, 64);
    let m = relief_render::metrics::compare(&blank, &blank);
    assert_eq!((m.coverage_iou, m.psnr_db, m.either), (1.0, f64::INFINITY, 0));
    compare(&blank, &blank);
}

/// A reference that does cover is compared as before.
#[test]
fn a_covered_reference_is_compared() {
    let mut a = image::RgbaImage::new(64, 64);
    for (x, _, p) in a.enumerate_pixels_mut() {
        if x < 32 {
            *p = image::Rgba([200, 10, 10, 255]);
        }
    }
    let c = compare(&image::RgbaImage::new(64, 64), &a);
    assert_eq!((c.coverage_iou, c.both, c.either), (0.0, 0, 64 * 32));
}

#[test]
fn flat_face_under_a_known_light_renders_the_expected_colour() {
    let gpu = gpu();
    let albedo = Vec3::new(0.6, 0.3, 0.15);
    let mesh = cuboid(DVec3::splat(-1.0), DVec3::splat(1.0), albedo.extend(1.0));
    let object = bake_mesh(&mesh, 64);
    let mut r = Renderer::new(&gpu);
    r.add_relief(object, DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 64, 64, false).unwrap();
    let b = r.bounds().unwrap();
    // Looking straight at the +z face, light from +z: n·l = 1, no specular.
    let camera = Camera::look_at(DVec3::new(0.0, 0.0, 6.0), DVec3::ZERO, 30.0, b);
    let mut spec = FrameSpec::new(camera);
    spec.lights = vec![Light::directional(Vec3::Z, Vec3::ONE)];
    spec.material = Material {
        ambient: 0.1,
        diffuse: 0.8,
        specular: 0.0,
        shininess: 16.0,
    };
    let expected = (albedo * 0.9).to_array().map(srgb);
    let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
    keep("flat_relief", &relief);
    for img in [&relief, &mesh_img] {
        let p = img.get_pixel(32, 32);
        for k in 0..3 {
            assert!((p[k] as i32 - expected[k] as i32).abs() <= 2, "pixel {p:?}, expected {expected:?}");
        }
        assert_eq!(p[3], 255);
        // Outside the box: transparent background.
        assert_eq!(img.get_pixel(0, 0)[3], 0);
    }
    // With a specular term the two renderers still agree at the centre.
    spec.material.specular = 0.5;
    let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
    let (p, q) = (relief.get_pixel(32, 32), mesh_img.get_pixel(32, 32));
    for k in 0..3 {
        assert!((p[k] as i32 - q[k] as i32).abs() <= 3, "relief {p:?} mesh {q:?}");
    }
    assert!(p[0] > expected[0], "specular adds light: {p:?} vs {expected:?}");

    // Every light counts, whatever their number (the pipelines are built per light count):
    // none leaves the ambient term; two halves of the white light, or four quarters with a
    // fifth direction behind the face, give the same colour as the one light. The ray-march
    // shades with the same lights.
    spec.material.specular = 0.0;
    let half = Light::directional(Vec3::Z, Vec3::splat(0.5));
    let quarter = Light::directional(Vec3::Z, Vec3::splat(0.25));
    let behind = Light::directional(Vec3::NEG_Z, Vec3::ONE);
    let cases = [
        (vec![], albedo * 0.1),
        (vec![half, half], albedo * 0.9),
        (vec![quarter, quarter, behind, quarter], albedo * 0.7),
        (vec![quarter, quarter, quarter, quarter], albedo * 0.9),
    ];
    for (lights, colour) in cases {
        let n = lights.len();
        spec.lights = lights;
        let expected = colour.to_array().map(srgb);
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        let mut marched = spec.clone();
        marched.raymarch = Some(RayMarch::default());
        let (march_img, _) = relief_and_mesh(&gpu, &mut r, &target, &marched);
        for (what, img) in [("relief", &relief), ("mesh", &mesh_img), ("ray-march", &march_img)] {
            let p = img.get_pixel(32, 32);
            for k in 0..3 {
                assert!(
                    (p[k] as i32 - expected[k] as i32).abs() <= 2,
                    "{what}, {n} lights: pixel {p:?}, expected {expected:?}"
                );
            }
        }
    }
}

/// Render `mesh` and its bake at `resolution` from `views` (orbit azimuth, elevation) with
/// two variants and check PSNR and coverage IoU against the mesh render: `bounds(variant)`
/// gives the least (PSNR dB, IoU) (bounds quoted in docs/render.md).
fn views_against_mesh(name: &str, mesh: &relief_mesh::Mesh, resolution: u32, views: &[(f64, f64)], bounds: impl Fn(Variant) -> (f64, f64)) {
    against_mesh(mesh, resolution, views, |i, (az, el), camera| {
        [Variant::TwoPass, Variant::OnePass]
            .into_iter()
            .map(|variant| {
                let mut spec = FrameSpec::new(camera);
                spec.variant = variant;
                let (min_psnr_db, min_iou) = bounds(variant);
                MeshCheck {
                    label: format!("{name} view {i} ({az}, {el}) {variant}"),
                    keep: format!("{name}_{i}_{variant}"),
                    spec,
                    min_psnr_db,
                    min_iou,
                }
            })
            .collect()
    });
}

/// [`views_against_mesh`] from five views spread around the object, one bound for both
/// variants.
fn relief_against_mesh(name: &str, mesh: &relief_mesh::Mesh, resolution: u32, min_psnr_db: f64, min_iou: f64) {
    views_against_mesh(name, mesh, resolution, &FIVE_VIEWS, |_| (min_psnr_db, min_iou));
}

const MIN_IOU: f64 = 0.95;

#[test]
fn relief_of_a_bumpy_ellipsoid_matches_the_mesh_render_from_several_views() {
    // Star-shaped from the box centre: the six faces see all of it.
    let mesh = parametric(128, 64, Vec4::new(0.8, 0.5, 0.3, 1.0), |s, t| {
        let (phi, theta) = (2.0 * std::f64::consts::PI * s, std::f64::consts::PI * t);
        let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        let radii = DVec3::new(1.3, 0.8, 1.0) * (1.0 + 0.06 * (5.0 * phi).sin() * (3.0 * theta).sin());
        let p = d * radii;
        // Normal of the implicit ellipsoid (ignoring the small bumps' tilt: the bake and the
        // mesh use the same shading normals either way).
        (p, (p / (radii * radii)).normalize())
    });
    relief_against_mesh("ellipsoid", &mesh, 128, 27.0, MIN_IOU);
}

/// An object near the image's edge, as most objects of a scene are: with the camera turned
/// away from it, the clip planes must still hold it (they once cut its front, measured
/// along its distance instead of the view axis).
#[test]
fn an_object_near_the_edge_of_the_image_matches_the_mesh_render() {
    let mesh = parametric(96, 48, Vec4::new(0.3, 0.6, 0.8, 1.0), |s, t| {
        let (phi, theta) = (2.0 * std::f64::consts::PI * s, std::f64::consts::PI * t);
        let p = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        (p, p)
    });
    let gpu = gpu();
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 96), DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    let bounds = r.bounds().unwrap();
    let eye = DVec3::new(0.0, 1.5, 5.0);
    // The view axis passes 4 units beside the sphere, 37° off it: it sits near the edge of
    // an 80° image.
    for (look_at, variant, raymarch) in [
        (DVec3::new(4.0, 0.0, 0.0), Variant::OnePass, None),
        (DVec3::new(-4.0, 0.5, 0.0), Variant::OnePass, None),
        (DVec3::new(4.0, 0.0, 0.0), Variant::OnePass, Some(RayMarch::default())),
    ] {
        let mut spec = FrameSpec::new(Camera::look_at(eye, look_at, 80.0, bounds));
        spec.variant = variant;
        spec.raymarch = raymarch;
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        let c = compare(&relief, &mesh_img);
        keep_diff(&format!("edge_{}_{}", look_at.x, raymarch.is_some()), &relief, &mesh_img);
        eprintln!("beside {look_at}: PSNR {:.1} dB, IoU {:.4}", c.psnr_db, c.coverage_iou);
        assert!(c.coverage_iou >= MIN_IOU, "beside {look_at}: IoU {:.4}", c.coverage_iou);
        assert!(c.psnr_db >= 27.0, "beside {look_at}: PSNR {:.2} dB", c.psnr_db);
    }
}

#[test]
fn relief_of_a_torus_matches_the_mesh_render_up_to_disocclusion() {
    // The inside of the hole is partly hidden from all six faces: the relief leaves gaps
    // there (a limit of six single-layer faces, not of the renderer), hence the lower IoU.
    let mesh = torus(1.0, 0.4, 96, 48, Vec4::new(0.8, 0.5, 0.3, 1.0));
    relief_against_mesh("torus", &mesh, 128, 27.0, 0.85);
}

/// A box fills its faces to their edges, so its silhouette and the seams between its faces
/// are where the warped targets end: the fragment's bilinear taps beyond a target must count
/// as empty. Clamped to the border texel they stretched it up to a texel outward, over the
/// silhouette and over the neighbouring face at the seams (PSNR 31-36 dB at two of these
/// views; 47-56 dB with empty taps).
#[test]
fn silhouettes_at_the_targets_edges_are_not_stretched() {
    let color = Vec4::new(0.8, 0.5, 0.3, 1.0);
    let mesh = cuboid(DVec3::new(-0.5, -0.4, -0.6), DVec3::new(0.5, 0.4, 0.6), color);
    // Measured IoU 0.985-0.991: the edge lands on a target texel centre, up to half a texel
    // from the true edge either way.
    views_against_mesh("box_edges", &mesh, 96, &[(40.0, 30.0), (180.0, -45.0), (250.0, 10.0)], |_| {
        (42.0, 0.98)
    });
}

/// Two legs under a body: no face sees the legs' inner sides (the side faces look at the
/// outer ones, the front and back faces through the gap, the bottom face at the feet). From
/// below, one-pass fills them with skins (relief_warp::skins); two-pass leaves them open.
#[test]
fn walls_no_face_sees_are_filled_by_skins() {
    let color = Vec4::new(0.8, 0.5, 0.3, 1.0);
    let mut mesh = cuboid(DVec3::new(-1.0, 0.5, -0.5), DVec3::new(1.0, 1.0, 0.5), color);
    mesh.append(cuboid(DVec3::new(-1.0, -1.0, -0.5), DVec3::new(-0.4, 0.5, 0.5), color));
    mesh.append(cuboid(DVec3::new(0.4, -1.0, -0.5), DVec3::new(1.0, 0.5, 0.5), color));
    // Measured: one-pass IoU 0.989-0.994, PSNR 29-34 dB; two-pass IoU 0.81-0.87 (the walls
    // are holes there).
    views_against_mesh("skins", &mesh, 96, &[(60.0, -35.0), (120.0, -40.0), (250.0, -30.0)], |v| match v {
        Variant::OnePass => (26.0, 0.97),
        _ => (20.0, 0.5),
    });
}

/// Eyes beside the box barely in front of a face plane (0.02 to 0.03 of the box's size; the
/// hose of the development set, its box (−0.8, −0.2, −0.8)..(0.8, 0.89, 0.8)): that plane runs
/// almost through the eye, so the face is warped from an inner plane deeper in
/// (relief_warp's inner planes, grazing case). Warped on its own plane it drew sheets far
/// outside the silhouette. Measured at 128² faces: one-pass IoU 0.84-0.98, PSNR 24.6-26.0 dB,
/// two-pass IoU 0.81-0.97; on the face planes one-pass fell to IoU 0.54-0.90, PSNR 16.8-21.4 dB.
#[test]
fn faces_the_eye_grazes_draw_no_sheets() {
    let gpu = gpu();
    let mesh = relief_mesh::devset::models()
        .into_iter()
        .find(|m| m.name == "dev-hose")
        .expect("the hose")
        .mesh;
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 128), DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    let b = r.bounds().unwrap();
    // Grazing +x, −y (beside and below), +z, −x, +y (above and beside).
    let eyes = [
        DVec3::new(0.82, 0.2, 3.3),
        DVec3::new(-1.3, -0.22, -3.1),
        DVec3::new(3.7, 0.4, 0.83),
        DVec3::new(-0.83, -0.9, 3.0),
        DVec3::new(2.5, 0.91, 2.5),
    ];
    for (i, eye) in eyes.into_iter().enumerate() {
        let mut spec = FrameSpec::new(Camera::look_at(eye, DVec3::new(0.0, 0.3, 0.0), 40.0, b));
        spec.variant = Variant::OnePass;
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        assert_close_to_mesh(
            &format!("grazing eye {i} {eye}"),
            &format!("grazing_{i}"),
            &relief,
            &mesh_img,
            23.5,
            0.82,
        );
    }
}

/// A small cube behind a large one along x: the small cube's +x side faces the large cube,
/// and no face's first layer sees it (the +x face sees the large cube in front of it, the
/// others see it edge-on). Looking into the gap between them, it is a hole unless the
/// second layers are baked and drawn.
#[test]
fn surface_no_first_layer_sees_is_drawn_from_second_layers() {
    let gpu = gpu();
    let color = Vec4::new(0.8, 0.5, 0.3, 1.0);
    let mut mesh = cuboid(DVec3::new(0.4, -0.5, -0.5), DVec3::new(1.0, 0.5, 0.5), color);
    mesh.append(cuboid(
        DVec3::new(-1.0, -0.3, -0.3),
        DVec3::new(-0.4, 0.3, 0.3),
        Vec4::new(0.2, 0.6, 0.9, 1.0),
    ));
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    // Measured (one-pass): two layers IoU 0.984-0.991, PSNR 33-45 dB (cracks along the large
    // cube's edges, holes with one layer, now show the small cube behind); one layer IoU
    // 0.925-0.949.
    let mut iou = [[0.0f64; 3]; 2];
    for (k, layers) in [2u32, 1].into_iter().enumerate() {
        let mut r = Renderer::new(&gpu);
        r.add_relief(bake_mesh_layers(&mesh, 96, layers), DMat4::IDENTITY).unwrap();
        r.add_mesh(&mesh, DMat4::IDENTITY);
        for (i, &(az, el)) in [(60.0f64, 10.0f64), (120.0, -15.0), (90.0, 35.0)].iter().enumerate() {
            let mut spec = FrameSpec::new(orbit(&r, az, el));
            spec.variant = Variant::OnePass;
            let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
            keep_diff(&format!("layers{layers}_{i}"), &relief, &mesh_img);
            let c = compare(&relief, &mesh_img);
            eprintln!(
                "{layers} layer(s), view {i} ({az}, {el}): PSNR {:.1} dB, IoU {:.4}",
                c.psnr_db, c.coverage_iou
            );
            iou[k][i] = c.coverage_iou;
            if layers == 2 {
                assert!(c.coverage_iou >= 0.97, "view {i}: IoU {:.4} with second layers", c.coverage_iou);
                assert!(c.psnr_db >= 28.0, "view {i}: PSNR {:.1} dB with second layers", c.psnr_db);
            }
        }
    }
    // The views do look into the gap: with first layers only, part of the hidden side is a hole.
    for (i, (one, two)) in iou[1].iter().zip(&iou[0]).enumerate() {
        assert!(*one < two - 0.01, "view {i}: IoU {one:.4} with one layer, {two:.4} with two");
    }
}

/// Seen obliquely from near, deep samples of a face slide far toward the epipole, and the
/// face's quad reaches nearer to the eye than the bounding sphere (the near plane). The quad
/// must not be clipped there: the fragments carry the depth of the relief points they show.
#[test]
fn oblique_near_views_are_not_cut_by_the_near_plane() {
    // A body, a neck and a head in front of the body (+z): seen from below at 45 degrees,
    // the bottom face shows the head's underside, deep in it, and warps it far toward the
    // eye.
    let color = Vec4::new(0.8, 0.5, 0.3, 1.0);
    let mut mesh = cuboid(DVec3::new(-0.4, -0.5, -1.0), DVec3::new(0.4, 0.1, 0.3), color);
    mesh.append(cuboid(DVec3::new(-0.15, 0.1, 0.15), DVec3::new(0.15, 0.6, 0.45), color));
    mesh.append(cuboid(DVec3::new(-0.35, 0.5, 0.3), DVec3::new(0.35, 1.0, 1.0), color));
    // Measured IoU 0.93-0.98 (two-pass: rubber sheets under the head); with the quad cut at
    // the near plane, 0.66 from (0, -45). PSNR is over the common pixels: not the point here.
    views_against_mesh("near_plane", &mesh, 128, &[(0.0, -45.0), (30.0, -40.0), (-30.0, -50.0)], |_| {
        (20.0, 0.9)
    });
}

#[test]
fn two_overlapping_relief_objects_intersect_correctly() {
    let gpu = gpu();
    let red = sphere(DVec3::ZERO, 1.0, 64, 32, Vec4::new(0.9, 0.1, 0.1, 1.0));
    let green = sphere(DVec3::ZERO, 1.0, 64, 32, Vec4::new(0.1, 0.9, 0.1, 1.0));
    let (red_obj, green_obj) = (bake_mesh(&red, 96), bake_mesh(&green, 96));
    // Interpenetrating spheres: the intersection curve is only right with corrected depth.
    let (m_red, m_green) = (
        DMat4::from_translation(DVec3::new(-0.5, 0.0, 0.0)),
        DMat4::from_translation(DVec3::new(0.5, 0.1, 0.2)),
    );
    let mut r = Renderer::new(&gpu);
    r.add_relief(red_obj, m_red).unwrap();
    r.add_relief(green_obj, m_green).unwrap();
    r.add_mesh(&red, m_red);
    r.add_mesh(&green, m_green);
    let target = Target::new(&gpu, 160, 160, false).unwrap();
    for (az, el) in [(0.0, 10.0), (70.0, 30.0), (160.0, -20.0)] {
        let spec = FrameSpec::new(orbit(&r, az, el));
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        keep(&format!("two_spheres_{az}_relief"), &relief);
        keep(&format!("two_spheres_{az}_mesh"), &mesh_img);
        let agree = channel_agreement(&relief, &mesh_img);
        let c = compare(&relief, &mesh_img);
        eprintln!(
            "({az}, {el}): agreement {agree:.4}, IoU {:.4}, PSNR {:.1}",
            c.coverage_iou, c.psnr_db
        );
        assert!(
            agree > 0.99,
            "which sphere is in front disagrees on {:.2}% of pixels",
            100.0 * (1.0 - agree)
        );
        assert!(c.coverage_iou > MIN_IOU);
    }
}

#[test]
fn relief_object_crossing_an_ordinary_mesh_is_depth_correct() {
    let gpu = gpu();
    let red = sphere(DVec3::ZERO, 1.0, 64, 32, Vec4::new(0.9, 0.1, 0.1, 1.0));
    let object = bake_mesh(&red, 96);
    // A green plane cutting the sphere obliquely.
    let plane = quad(
        Vec3::new(0.0, 0.1, 0.0),
        Vec3::new(1.6, 0.0, 0.5),
        Vec3::new(0.0, 0.4, 1.4),
        Vec4::new(0.1, 0.9, 0.1, 1.0),
    );
    let mut with_relief = Renderer::new(&gpu);
    with_relief.add_relief(object.clone(), DMat4::IDENTITY).unwrap();
    with_relief.add_mesh(&plane, DMat4::IDENTITY);
    let mut ground_truth = Renderer::new(&gpu);
    ground_truth.add_mesh(&red, DMat4::IDENTITY);
    ground_truth.add_mesh(&plane, DMat4::IDENTITY);
    let mut plane_only = Renderer::new(&gpu);
    plane_only.add_mesh(&plane, DMat4::IDENTITY);
    let mut relief_only = Renderer::new(&gpu);
    relief_only.add_relief(object, DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 160, 160, false).unwrap();
    for (az, el) in [(20.0, 15.0), (100.0, 40.0), (250.0, -25.0)] {
        let spec = FrameSpec::new(orbit(&ground_truth, az, el));
        with_relief.render(&target, &spec).unwrap();
        let a = target.read_color(&gpu).unwrap();
        ground_truth.render(&target, &spec).unwrap();
        let b = target.read_color(&gpu).unwrap();
        keep(&format!("plane_{az}_relief"), &a);
        keep(&format!("plane_{az}_mesh"), &b);
        let agree = channel_agreement(&a, &b);
        eprintln!("({az}, {el}): agreement {agree:.4}");
        assert!(
            agree > 0.99,
            "relief and mesh disagree on which is in front on {:.2}% of pixels",
            100.0 * (1.0 - agree)
        );
        // Another application's frame: its own renderer draws the plane, then the relief is
        // drawn into the same attachments without clearing them (FrameSpec::clear), depth
        // tested against the plane.
        plane_only.render(&target, &spec).unwrap();
        let mut over = spec.clone();
        over.clear = false;
        relief_only.render(&target, &over).unwrap();
        let c = target.read_color(&gpu).unwrap();
        let agree = channel_agreement(&c, &b);
        assert!(
            agree > 0.99,
            "composed without clearing: {:.2}% of pixels differ",
            100.0 * (1.0 - agree)
        );
    }
}

#[test]
fn an_eye_inside_the_box_warns_and_renders_no_nan() {
    let gpu = gpu();
    let mesh = sphere(DVec3::ZERO, 1.0, 32, 16, Vec4::ONE);
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 32), DMat4::IDENTITY).unwrap();
    let plane = quad(Vec3::new(0.0, 0.0, -3.0), Vec3::X * 2.0, Vec3::Y * 2.0, Vec4::ONE);
    r.add_mesh(&plane, DMat4::IDENTITY);
    let target = Target::new(&gpu, 64, 64, true).unwrap();
    let b = r.bounds().unwrap();
    for eye in [DVec3::ZERO, DVec3::new(0.3, -0.2, 0.95), DVec3::new(0.0, 0.0, 1.0)] {
        let camera = Camera::look_at(eye, DVec3::new(0.0, 0.0, -3.0), 60.0, b);
        let report = r.render(&target, &FrameSpec::new(camera)).unwrap();
        assert!(!report.warnings.is_empty(), "eye {eye:?}: expected a warning");
        let g = target.read_gbuffer(&gpu).unwrap().unwrap();
        assert!(g.iter().flatten().all(|x| x.is_finite()), "NaN in the G-buffer");
        // What can be seen is drawn: the mesh behind.
        let img = target.read_color(&gpu).unwrap();
        assert!(img.get_pixel(32, 32)[3] == 255);
    }
}

#[test]
fn overlapped_schedule_draws_the_same_frames_as_sequential() {
    let gpu = gpu();
    let mesh = torus(1.0, 0.4, 48, 24, Vec4::new(0.8, 0.6, 0.2, 1.0));
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 64), DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 96, 96, false).unwrap();
    let specs: Vec<FrameSpec> = (0..5).map(|i| FrameSpec::new(orbit(&r, 40.0 * i as f64, 20.0))).collect();
    for reports in frames_under_both_schedules(&gpu, &mut r, &target, &specs) {
        assert_eq!(reports.len(), specs.len());
        // At most three faces, each with its first and (the torus has them) second layer.
        assert!(reports.iter().all(|rep| rep.faces_drawn >= 1 && rep.faces_drawn <= 6));
    }
}

#[test]
fn every_variant_renders_and_at_most_three_faces_are_drawn() {
    let gpu = gpu();
    let mesh = sphere(DVec3::ZERO, 1.0, 32, 16, Vec4::ONE);
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 48), DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 64, 64, false).unwrap();
    for variant in Variant::NAMED {
        let mut spec = FrameSpec::new(orbit(&r, 45.0, 35.0));
        spec.variant = variant;
        let rep = r.render(&target, &spec).unwrap();
        assert_eq!(rep.faces_drawn, 3, "{variant}: a corner view sees three faces");
        assert!(relief_render::metrics::coverage(&target.read_color(&gpu).unwrap()) > 0.1);
        spec.camera = Camera::look_at(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, 40.0, r.bounds().unwrap());
        assert_eq!(
            r.render(&target, &spec).unwrap().faces_drawn,
            1,
            "{variant}: a face-on view sees one face"
        );
    }
}

#[test]
fn bad_arguments_give_clear_errors() {
    let err = "two-passs".parse::<Variant>().unwrap_err().to_string();
    assert!(err.contains("two-passs") && err.contains("one-pass"), "{err}");
    let gpu = gpu();
    let err = Target::new(&gpu, 0, 64, false).unwrap_err().to_string();
    assert!(err.contains("0x64"), "{err}");
    let err = relief_core::read_asset(std::path::Path::new("/nonexistent/thing.relief"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("thing.relief"), "{err}");
    assert!("dir:0,0,0".parse::<Light>().is_err());
    assert!("spot:1,2,3".parse::<Light>().unwrap_err().contains("dir:X,Y,Z"));
    let mut r = Renderer::new(&gpu);
    let target = Target::new(&gpu, 8, 8, false).unwrap();
    let mut spec = FrameSpec::new(Camera::look_at(
        DVec3::Z,
        DVec3::ZERO,
        40.0,
        relief_render::Bounds {
            centre: DVec3::ZERO,
            radius: 1.0,
        },
    ));
    spec.camera.fov_y_deg = 0.0;
    assert!(r.render(&target, &spec).unwrap_err().to_string().contains("field of view"));
}

/// Runs in a child process with no display variables (see below).
#[test]
#[ignore = "run by headless_rendering_needs_no_display in a child process"]
fn child_headless_render() {
    assert!(std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none());
    let gpu = gpu();
    let mesh = cuboid(DVec3::splat(-1.0), DVec3::splat(1.0), Vec4::ONE);
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 16), DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 32, 32, false).unwrap();
    r.render(&target, &FrameSpec::new(orbit(&r, 30.0, 20.0))).unwrap();
    assert_eq!(target.read_color(&gpu).unwrap().get_pixel(16, 16)[3], 255);
}

#[test]
fn headless_rendering_needs_no_display() {
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new(exe)
        .args(["--exact", "child_headless_render", "--ignored", "--nocapture", "--test-threads=1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && text.contains("1 passed"), "{text}");
}

/// A supersampled target reads back what a plain target of `factor` × the size draws,
/// averaged per pixel in linear light (computed here independently), with partial coverage
/// along the silhouette; the G-buffer averages the covered samples.
#[test]
fn supersampled_targets_average_their_samples() {
    let gpu = gpu();
    let mesh = sphere(DVec3::ZERO, 1.0, 48, 24, Vec4::new(0.8, 0.4, 0.2, 1.0));
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 48), DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let small = Target::supersampled(&gpu, 40, 32, true, 2).unwrap();
    let big = Target::new(&gpu, 80, 64, true).unwrap();
    assert_eq!(small.views().width, 80);
    let lin = |v: u8| {
        let c = v as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let enc = |l: f64| {
        255.0
            * if l <= 0.0031308 {
                l * 12.92
            } else {
                1.055 * l.powf(1.0 / 2.4) - 0.055
            }
    };
    for draw_meshes in [true, false] {
        let mut spec = FrameSpec::new(orbit(&r, 30.0, 20.0));
        spec.draw_meshes = draw_meshes;
        spec.draw_reliefs = !draw_meshes;
        r.render(&small, &spec).unwrap();
        r.render(&big, &spec).unwrap();
        let (a, b) = (small.read_color(&gpu).unwrap(), big.read_color(&gpu).unwrap());
        assert_eq!(a.dimensions(), (40, 32));
        let mut partial = 0;
        for (x, y, p) in a.enumerate_pixels() {
            let s: Vec<_> = (0..4).map(|k| *b.get_pixel(2 * x + (k & 1), 2 * y + (k >> 1))).collect();
            let alpha: f64 = s.iter().map(|q| q[3] as f64 / 255.0).sum();
            assert!((p[3] as f64 - (alpha / 4.0 * 255.0).round().max(if alpha > 0.0 { 1.0 } else { 0.0 })).abs() <= 0.5);
            if alpha > 0.0 {
                for c in 0..3 {
                    let want = enc(s.iter().map(|q| lin(q[c]) * q[3] as f64 / 255.0).sum::<f64>() / alpha);
                    assert!(
                        (p[c] as f64 - want).abs() <= 1.0,
                        "({x}, {y}) channel {c}: {} against {want:.1}",
                        p[c]
                    );
                }
            }
            partial += (p[3] > 0 && p[3] < 255) as u32;
        }
        assert!(partial > 20, "only {partial} partly covered pixels along the silhouette");
        let (ga, gb) = (small.read_gbuffer(&gpu).unwrap().unwrap(), big.read_gbuffer(&gpu).unwrap().unwrap());
        for y in 0..32usize {
            for x in 0..40usize {
                let s: Vec<[f32; 4]> = (0..4)
                    .map(|k| gb[(2 * y + (k >> 1)) * 80 + 2 * x + (k & 1)])
                    .filter(|g| *g != [0.0; 4])
                    .collect();
                let g = ga[y * 40 + x];
                if s.is_empty() {
                    assert_eq!(g, [0.0; 4]);
                } else {
                    let d = s.iter().map(|g| g[3]).sum::<f32>() / s.len() as f32;
                    assert!(
                        (g[3] - d).abs() <= 1e-4 * d.abs().max(1.0),
                        "({x}, {y}): depth {} against {d}",
                        g[3]
                    );
                    let n = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                    assert!((n - 1.0).abs() < 1e-4, "({x}, {y}): normal length {n}");
                }
            }
        }
    }
    // The targets keep their readback buffers between reads: a frame that draws nothing
    // must read back empty, not as the frame before.
    let mut empty = FrameSpec::new(orbit(&r, 30.0, 20.0));
    (empty.draw_meshes, empty.draw_reliefs) = (false, false);
    for t in [&small, &big] {
        r.render(t, &empty).unwrap();
        assert!(t.read_color(&gpu).unwrap().pixels().all(|p| p[3] == 0), "a stale colour read");
        assert!(
            t.read_gbuffer(&gpu).unwrap().unwrap().iter().all(|g| *g == [0.0; 4]),
            "a stale G-buffer read"
        );
    }
    assert!(Target::supersampled(&gpu, 8, 8, false, 0).is_err());
}

/// Levels of detail: far away, auto LOD draws from a coarse level (texels about a pixel),
/// and that image agrees with the base level's; a pinned level beyond the face's levels is
/// clamped to its coarsest. A level warped on the wrong frame (texels not 2^k bake texels)
/// would shrink or shift the object and fail the coverage bound.
#[test]
fn distant_objects_are_drawn_from_coarse_levels_that_match_the_base() {
    use relief_render::Lod;
    let gpu = gpu();
    let mesh = relief_mesh::shapes::bumpy_sphere(128, 64, material(Vec4::new(0.8, 0.5, 0.3, 1.0)));
    let object = bake_mesh(&mesh, 256);
    let top = object.level_count(relief_core::Face::PosX, 0) - 1;
    let mut r = Renderer::new(&gpu);
    r.add_relief(object, DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 256, 256, false).unwrap();
    let b = r.bounds().unwrap();
    for (i, (az, el)) in [(30.0, 20.0), (200.0, -35.0)].into_iter().enumerate() {
        // Three framing distances: the bounding sphere spans a third of the output's height.
        let mut camera = Camera::orbit(
            b.centre,
            az,
            el,
            Some(3.0 * relief_render::framing_distance(b.radius, 40.0, 1.0)),
            40.0,
            1.0,
            b,
        );
        camera.fit_clip(b);
        let render = |r: &mut Renderer, lod: Lod| {
            let mut spec = FrameSpec::new(camera);
            spec.variant = Variant::OnePass;
            spec.lod = lod;
            spec.draw_meshes = false;
            let report = r.render(&target, &spec).unwrap();
            (target.read_color(&gpu).unwrap(), report)
        };
        let (base, base_report) = render(&mut r, Lod::Level(0));
        let (auto, auto_report) = render(&mut r, Lod::default());
        let (clamped, clamped_report) = render(&mut r, Lod::Level(99));
        assert_eq!(base_report.lod_range, [0, 0]);
        // A 256-texel face seen a third of 256 pixels high: its texels are under 1/3 pixel,
        // so auto picks level 1 or coarser, the same for every face.
        let [lo, hi] = auto_report.lod_range;
        assert!(lo >= 1 && lo == hi, "view {i}: levels {lo} to {hi}");
        assert_eq!(clamped_report.lod_range, [top, top]);
        assert!(
            auto_report.warped_bytes * 3 < base_report.warped_bytes,
            "{} vs {}",
            auto_report.warped_bytes,
            base_report.warped_bytes
        );
        keep_diff(&format!("lod_auto_vs_base_{i}"), &auto, &base);
        let c = compare(&auto, &base);
        eprintln!(
            "view {i}: auto (level {lo}) against level 0: PSNR {:.1} dB, IoU {:.4}",
            c.psnr_db, c.coverage_iou
        );
        assert!(c.coverage_iou >= 0.99 && c.psnr_db >= 33.0, "view {i}: {c:?}");
        // The coarsest level (8 texels across) is a blob, but still in the right place.
        let c = compare(&clamped, &base);
        assert!(c.coverage_iou >= 0.6, "view {i}: {c:?}");
    }
}

/// Warp reuse: a static eye draws the faces again without warping and gives the same image;
/// an eye moved within the reuse radius reuses too, and its image stays close to a fresh
/// warp's; a larger move, another variant, or tolerance 0 warps again.
#[test]
fn warped_images_are_reused_while_the_eye_barely_moves() {
    let gpu = gpu();
    let mesh = relief_mesh::shapes::bumpy_sphere(96, 48, material(Vec4::new(0.8, 0.5, 0.3, 1.0)));
    let object = bake_mesh(&mesh, 128);
    let mut r = Renderer::new(&gpu);
    r.add_relief(object.clone(), DMat4::IDENTITY).unwrap();
    let target = Target::new(&gpu, 160, 160, false).unwrap();
    let mut spec = FrameSpec::new(orbit(&r, 30.0, 20.0));
    spec.variant = Variant::OnePass;
    spec.draw_meshes = false;
    let frame = |r: &mut Renderer, s: &FrameSpec| {
        let report = r.render(&target, s).unwrap();
        (target.read_color(&gpu).unwrap(), report)
    };
    let (first, a) = frame(&mut r, &spec);
    assert!(a.faces_warped >= 3 && a.faces_warped == a.faces_drawn, "{a:?}");
    let (again, b) = frame(&mut r, &spec);
    assert_eq!((b.faces_warped, b.faces_drawn), (0, a.faces_drawn));
    assert!(again == first, "a reused frame differs from the one it reuses");
    // The radius allowed from this eye: the smallest over the drawn faces.
    let eye = spec.camera.eye;
    let p_min = relief_render::corner_pixel_angle(40.0, 160, 160);
    let radius = relief_core::Face::ALL
        .iter()
        .map(|&f| object.frame(f))
        .filter(|fr| fr.normal.dot(eye - fr.origin) > 0.0)
        .map(|fr| relief_render::max_eye_move(&fr, eye, p_min, 0.5))
        .fold(f64::INFINITY, f64::min);
    assert!(radius > 0.0 && radius.is_finite());
    let side = spec.camera.eye.cross(DVec3::Y).normalize();
    let mut near = spec.clone();
    near.camera.eye += side * (0.9 * radius);
    let (reused, c) = frame(&mut r, &near);
    assert_eq!(c.faces_warped, 0, "a move within the radius warps again");
    let mut fresh_spec = near.clone();
    fresh_spec.reuse_tolerance_px = 0.0;
    let (fresh, d) = frame(&mut r, &fresh_spec);
    assert_eq!(d.faces_warped, a.faces_drawn, "tolerance 0 must warp");
    let cmp = compare(&reused, &fresh);
    eprintln!(
        "reused against fresh after a move of {radius:.2e}: PSNR {:.1} dB, IoU {:.4}",
        cmp.psnr_db, cmp.coverage_iou
    );
    // Relief points land within half a pixel of a fresh warp's (measured: 39.5 dB, IoU
    // 0.9984 at 160², 0.9 radius).
    assert!(cmp.psnr_db >= 37.0 && cmp.coverage_iou >= 0.997, "{cmp:?}");
    // Warped again at `near` (tolerance 0 recorded nothing to reuse), a move of 2.5 radii
    // from there warps again.
    let (_, g) = frame(&mut r, &near);
    assert_eq!(g.faces_warped, a.faces_drawn);
    let (_, h) = frame(&mut r, &near);
    assert_eq!(h.faces_warped, 0);
    let mut far = near.clone();
    far.camera.eye += side * (2.5 * radius);
    let (_, e) = frame(&mut r, &far);
    assert!(e.faces_warped > 0, "a move beyond the radius must warp");
    let mut other = far.clone();
    other.variant = Variant::TwoPass;
    let (_, f) = frame(&mut r, &other);
    assert!(f.faces_warped > 0, "another variant must warp");
}

/// An open sheet is two-sided: a face whose rays reach it from below (through the open rim,
/// or after crossing the sheet once already) bakes its underside, with the normal turned
/// toward those rays, at the same place as the top another face sees. From an eye above,
/// that underside sample must never be what is drawn over the top: it faces away from the
/// eye, and loses the depth test to the side the eye sees (`BACK_DEPTH_BIAS` in
/// relief.wgsl). Measured (one-pass, 128², four views from above, 192² output, two pixels
/// of the outline left out): pixels drawn from the side the eye does not see, 4–15 of
/// 6400–7800 (0.05–0.22 %) without the bias (dark specks lit by the ambient term alone),
/// none with it.
#[test]
fn the_far_side_of_an_open_sheet_never_wins_over_the_side_the_eye_sees() {
    let gpu = gpu();
    // A bumpy dome open at the bottom: rays from the side faces enter through its wall and
    // leave through the wall behind from below.
    let dome = relief_mesh::shapes::sheet(96, 48, material(Vec4::new(0.9, 0.85, 0.8, 1.0)), |s, t| {
        let (phi, theta) = (s * std::f64::consts::TAU, t * 1.45);
        let r = 1.0 + 0.04 * theta.sin() * (7.0 * phi).sin() * (9.0 * theta).cos();
        DVec3::new(r * theta.sin() * phi.cos(), r * theta.cos(), r * theta.sin() * phi.sin())
    });
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&dome, 128), DMat4::IDENTITY).unwrap();
    r.add_mesh(&dome, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, true).unwrap();
    for (i, &(az, el)) in [(30.0f64, 25.0f64), (75.0, 35.0), (150.0, 20.0), (250.0, 45.0)].iter().enumerate() {
        let camera = orbit(&r, az, el);
        let eye = camera.eye;
        let mut spec = FrameSpec::new(camera);
        spec.variant = Variant::OnePass;
        render_only(&mut r, &target, &spec, true);
        let relief = target.read_gbuffer(&gpu).unwrap().unwrap();
        let relief_img = target.read_color(&gpu).unwrap();
        render_only(&mut r, &target, &spec, false);
        let mesh = target.read_gbuffer(&gpu).unwrap().unwrap();
        let mesh_img = target.read_color(&gpu).unwrap();
        keep_diff(&format!("sheet_sides_{i}"), &relief_img, &mesh_img);
        let (mut both, mut flipped) = (0usize, 0usize);
        // The relief with its pixels from the unseen side in red, kept for inspection.
        let mut marked = relief_img.clone();
        // Pixels within two of the mesh's outline are left out: there the surface is seen
        // edge-on and either side's normal is as good.
        let n = 192usize;
        let inside = |j: usize| {
            let (x, y) = (j % n, j / n);
            (x.saturating_sub(2)..(x + 3).min(n)).all(|xx| (y.saturating_sub(2)..(y + 3).min(n)).all(|yy| mesh[yy * n + xx][3] > 0.0))
        };
        for (j, (a, b)) in relief.iter().zip(&mesh).enumerate() {
            if a[3] > 0.0 && inside(j) {
                both += 1;
                // The mesh turns an underside's normal toward the eye; opposite normals
                // are the two sides of the sheet.
                if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] < 0.0 {
                    flipped += 1;
                    marked.put_pixel((j % n) as u32, (j / n) as u32, image::Rgba([255, 0, 0, 255]));
                }
            }
        }
        keep(&format!("sheet_sides_{i}_unseen"), &marked);
        assert!(both > 2000, "view {i}: only {both} pixels covered by both");
        let share = flipped as f64 / both as f64;
        eprintln!(
            "view {i} ({az}, {el}), eye {eye:?}: {flipped} of {both} pixels from the unseen side ({:.2} %)",
            share * 100.0
        );
        assert!(
            share <= 2e-4,
            "view {i}: {:.2} % of the pixels show the side of the sheet the eye does not see",
            share * 100.0
        );
    }
}

/// Two-pass stops interpolating across a depth step that no surface makes (issue of the
/// classic two-pass warp: where its first pass switched which surface a row shows, its
/// second pass bridged the two surfaces, however far apart in depth). The development
/// tripod seen from a corner: in the +x and +z faces a near leg and a far leg meet along
/// columns of the intermediate image, and two-pass hung a curtain between them. Measured
/// (256², 192² output): coverage IoU against the mesh 0.80 with the bridge, 0.93 without
/// (one-pass 0.96).
#[test]
fn two_pass_hangs_no_curtain_between_a_near_and_a_far_leg() {
    let gpu = gpu();
    let mesh = relief_mesh::devset::tripod();
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(&mesh, 256), DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    for variant in [Variant::TwoPass, Variant::OnePass] {
        let mut spec = FrameSpec::new(orbit(&r, 45.0, 35.26));
        spec.variant = variant;
        let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &spec);
        keep_diff(&format!("tripod_{}", variant.name()), &relief, &mesh_img);
        let c = compare(&relief, &mesh_img);
        eprintln!("{}: PSNR {:.1} dB, IoU {:.4}", variant.name(), c.psnr_db, c.coverage_iou);
        assert!(c.coverage_iou >= 0.92, "{}: IoU {:.4}", variant.name(), c.coverage_iou);
    }
}
