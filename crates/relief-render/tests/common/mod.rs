//! Shared by the rendering tests: analytic meshes built here, baked here, so the relief
//! render and the mesh render come from the same geometry. A missing adapter fails the
//! test (it never skips).

#![allow(dead_code)]

use std::sync::Arc;

use glam::{DMat4, DVec3, Vec2, Vec3, Vec4};
use relief_bake::{bake, BakeOptions};
use relief_core::{ReliefObject, SourceRecord};
use relief_mesh::{shapes, Material, Mesh};
use relief_render::{Camera, FrameReport, FrameSpec, Gpu, Renderer, Schedule, Target};

pub fn gpu() -> Gpu {
    match Gpu::headless() {
        Ok(g) => g,
        Err(e) => panic!("rendering tests need a graphics adapter and do not skip without one: {e}"),
    }
}

pub fn material(color: Vec4) -> Material {
    Material {
        base_color_factor: color,
        ..Material::default()
    }
}

/// A parametric surface on a (nu+1)×(nv+1) grid, counter-clockwise seen from outside.
pub fn parametric(nu: usize, nv: usize, color: Vec4, f: impl Fn(f64, f64) -> (DVec3, DVec3)) -> Mesh {
    shapes::parametric(nu, nv, material(color), f)
}

pub fn sphere(centre: DVec3, r: f64, nu: usize, nv: usize, color: Vec4) -> Mesh {
    shapes::sphere(centre, r, nu, nv, material(color))
}

/// A torus around +y: a shape with concavities and self-occlusion.
pub fn torus(big_r: f64, r: f64, nu: usize, nv: usize, color: Vec4) -> Mesh {
    shapes::torus(big_r, r, nu, nv, material(color))
}

/// An axis-aligned box, flat-shaded.
pub fn cuboid(lo: DVec3, hi: DVec3, color: Vec4) -> Mesh {
    shapes::cuboid(lo, hi, material(color))
}

/// A two-sided square in the plane through `centre` spanned by `u` and `v` (half-extents).
pub fn quad(centre: Vec3, u: Vec3, v: Vec3, color: Vec4) -> Mesh {
    let n = u.cross(v).normalize();
    let mut mesh = Mesh {
        materials: vec![material(color)],
        ..Default::default()
    };
    for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        mesh.positions.push(centre + u * su + v * sv);
        mesh.normals.push(n);
        mesh.uvs.push(Vec2::ZERO);
        mesh.colors.push(Vec4::ONE);
    }
    mesh.triangles = vec![[0, 1, 2], [0, 2, 3]];
    mesh.triangle_materials = vec![0, 0];
    mesh
}

pub fn bake_mesh(mesh: &Mesh, resolution: u32) -> Arc<ReliefObject> {
    bake_mesh_layers(mesh, resolution, BakeOptions::default().layers)
}

/// [`bake_mesh`] with `layers` depth layers per face.
pub fn bake_mesh_layers(mesh: &Mesh, resolution: u32, layers: u32) -> Arc<ReliefObject> {
    let source = SourceRecord {
        file: "generated".into(),
        hash: "blake3:0".into(),
        triangles: mesh.triangles.len() as u64,
    };
    let options = BakeOptions {
        resolution,
        samples: 2,
        layers,
        ..BakeOptions::default()
    };
    Arc::new(bake(mesh, source, &options, &|_| {}).expect("bake").0)
}

/// Least share of the target the reference image of a comparison must cover.
pub const MIN_REFERENCE_COVERAGE: f64 = 0.02;

/// `metrics::compare(a, reference)`, refused (a panic) when the reference covers less than
/// [`MIN_REFERENCE_COVERAGE`] of the image: every comparison in these tests frames an
/// object, and two empty images would score IoU 1 and PSNR ∞, so a bug that blanks both
/// renders would pass every comparison.
pub fn compare(a: &image::RgbaImage, reference: &image::RgbaImage) -> relief_render::metrics::Comparison {
    let covered = relief_render::metrics::coverage(reference);
    assert!(
        covered >= MIN_REFERENCE_COVERAGE,
        "the reference image covers {:.2} % of the target: nothing to compare",
        covered * 100.0
    );
    relief_render::metrics::compare(a, reference)
}

/// Render `spec` into `target` with the reliefs only (`reliefs`) or the meshes only.
pub fn render_only(renderer: &mut Renderer, target: &Target, spec: &FrameSpec, reliefs: bool) {
    let mut s = spec.clone();
    s.draw_meshes = !reliefs;
    s.draw_reliefs = reliefs;
    renderer
        .render(target, &s)
        .expect(if reliefs { "relief render" } else { "mesh render" });
}

/// Render relief only and mesh only with the same spec; returns (relief, mesh).
pub fn relief_and_mesh(gpu: &Gpu, renderer: &mut Renderer, target: &Target, spec: &FrameSpec) -> (image::RgbaImage, image::RgbaImage) {
    render_only(renderer, target, spec, true);
    let relief = target.read_color(gpu).expect("readback");
    render_only(renderer, target, spec, false);
    let mesh = target.read_color(gpu).expect("readback");
    // Every caller frames an object: a mesh render that covers (almost) nothing means a
    // broken renderer or camera, which would otherwise pass every comparison (two empty
    // images have IoU 1 and no colour error).
    let covered = relief_render::metrics::coverage(&mesh);
    assert!(
        covered >= MIN_REFERENCE_COVERAGE,
        "the mesh render covers {:.2} % of the target",
        covered * 100.0
    );
    (relief, mesh)
}

pub fn orbit(renderer: &Renderer, azimuth: f64, elevation: f64) -> Camera {
    let b = renderer.bounds().unwrap();
    Camera::orbit(b.centre, azimuth, elevation, None, 40.0, 1.0, b)
}

pub fn identity() -> DMat4 {
    DMat4::IDENTITY
}

/// Save an image under target/test-renders/ for inspection when a test fails.
pub fn keep(name: &str, img: &image::RgbaImage) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("renders");
    let _ = std::fs::create_dir_all(&dir);
    let _ = img.save(dir.join(format!("{name}.png")));
}

/// Relief | mesh | coverage difference (red: relief only, green: mesh only), for inspection.
pub fn keep_diff(name: &str, a: &image::RgbaImage, b: &image::RgbaImage) {
    let (w, h) = a.dimensions();
    let mut out = image::RgbaImage::from_pixel(3 * w, h, image::Rgba([40, 40, 40, 255]));
    for (x, y, p) in a.enumerate_pixels() {
        let q = b.get_pixel(x, y);
        if p[3] > 0 {
            out.put_pixel(x, y, *p);
        }
        if q[3] > 0 {
            out.put_pixel(w + x, y, *q);
        }
        let d = match (p[3] > 0, q[3] > 0) {
            (true, false) => [255, 0, 0, 255],
            (false, true) => [0, 255, 0, 255],
            (true, true) => [90, 90, 90, 255],
            _ => [0, 0, 0, 255],
        };
        out.put_pixel(2 * w + x, y, image::Rgba(d));
    }
    keep(name, &out);
}

/// Share of covered pixels whose dominant channel agrees between two renders.
pub fn channel_agreement(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let dominant = |p: &image::Rgba<u8>| (0..3).max_by_key(|&k| p[k]).unwrap();
    let (mut same, mut n) = (0, 0);
    for (p, q) in a.pixels().zip(b.pixels()) {
        if p[3] > 0 && q[3] > 0 {
            n += 1;
            if dominant(p) == dominant(q) {
                same += 1;
            }
        }
    }
    same as f64 / n.max(1) as f64
}

/// Renders `specs` sequentially, then overlapped; asserts that both schedules give the same
/// frames and returns the reports of each.
pub fn frames_under_both_schedules(gpu: &Gpu, r: &mut Renderer, target: &Target, specs: &[FrameSpec]) -> [Vec<FrameReport>; 2] {
    let (mut frames, mut reports) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    for (k, schedule) in [Schedule::Sequential, Schedule::Overlapped].into_iter().enumerate() {
        let out = &mut frames[k];
        reports[k] = r
            .render_path(target, specs, schedule, |_, _| out.push(target.read_color(gpu).unwrap()))
            .unwrap();
    }
    for (i, (a, b)) in frames[0].iter().zip(&frames[1]).enumerate() {
        assert!(a == b, "frame {i} differs between schedules");
    }
    reports
}

/// The five views (orbit azimuth, elevation in degrees) spread around an object from which
/// the render-against-mesh checks compare.
pub const FIVE_VIEWS: [(f64, f64); 5] = [(0.0, 0.0), (35.0, 25.0), (120.0, -30.0), (210.0, 60.0), (300.0, 10.0)];

/// One frame of a render-against-mesh check: what to draw and the least figures it must reach.
pub struct MeshCheck {
    /// Printed with the figures and in a failed assertion.
    pub label: String,
    /// The name the relief | mesh | difference image is kept under ([`keep_diff`]).
    pub keep: String,
    pub spec: FrameSpec,
    pub min_psnr_db: f64,
    pub min_iou: f64,
}

/// The render-against-mesh loop of the relief and ray-march tests: `mesh` and its bake at
/// `resolution` in one renderer, a 192² target; from each of `views` (view index, orbit
/// azimuth and elevation, the orbit camera), every check `checks` gives is drawn as relief
/// and as mesh, kept, printed, and must reach its PSNR (over the pixels both cover,
/// [`compare`]) and coverage IoU.
pub fn against_mesh(mesh: &Mesh, resolution: u32, views: &[(f64, f64)], checks: impl Fn(usize, (f64, f64), Camera) -> Vec<MeshCheck>) {
    let gpu = gpu();
    let mut r = Renderer::new(&gpu);
    r.add_relief(bake_mesh(mesh, resolution), DMat4::IDENTITY).unwrap();
    r.add_mesh(mesh, DMat4::IDENTITY);
    let target = Target::new(&gpu, 192, 192, false).unwrap();
    for (i, &(az, el)) in views.iter().enumerate() {
        for check in checks(i, (az, el), orbit(&r, az, el)) {
            let (relief, mesh_img) = relief_and_mesh(&gpu, &mut r, &target, &check.spec);
            assert_close_to_mesh(&check.label, &check.keep, &relief, &mesh_img, check.min_psnr_db, check.min_iou);
        }
    }
}

/// `relief` against `mesh_img`: kept as a diff under `keep`, printed under `label`, and
/// asserted to reach `min_psnr_db` (over the pixels both cover, [`compare`]) and `min_iou`.
pub fn assert_close_to_mesh(
    label: &str,
    keep: &str,
    relief: &image::RgbaImage,
    mesh_img: &image::RgbaImage,
    min_psnr_db: f64,
    min_iou: f64,
) {
    let c = compare(relief, mesh_img);
    keep_diff(keep, relief, mesh_img);
    eprintln!("{label}: PSNR {:.1} dB, IoU {:.4}", c.psnr_db, c.coverage_iou);
    assert!(c.psnr_db >= min_psnr_db, "{label}: PSNR {:.2} dB < {min_psnr_db}", c.psnr_db);
    assert!(c.coverage_iou >= min_iou, "{label}: IoU {:.4} < {min_iou}", c.coverage_iou);
}
