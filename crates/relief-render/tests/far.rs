//! Precision by construction: a model far from its file's origin, or very small or very
//! large, renders as it does at unit scale near the origin. Both the mesh render and the
//! relief are compared with an independent f64 ray cast of the source triangles (in the
//! file's coordinates, origin added) through the same camera.

mod common;

use common::*;
use glam::{DMat4, DVec3, Vec4};
use relief_mesh::Mesh;
use relief_render::{Camera, FrameSpec, Renderer, Target};

const SIZE: u32 = 96;

/// Coverage of `mesh` (its triangles in f64 file coordinates) seen by `camera`: one ray
/// per pixel centre, Möller–Trumbore against every triangle, all in f64.
fn ray_cast(mesh: &Mesh, camera: &Camera) -> Vec<bool> {
    let tris: Vec<[DVec3; 3]> = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| mesh.origin + mesh.positions[i as usize].as_dvec3()))
        .collect();
    let inv = camera.view().inverse();
    let tan = (0.5 * camera.fov_y_deg).to_radians().tan();
    let mut out = vec![false; (SIZE * SIZE) as usize];
    for y in 0..SIZE {
        for x in 0..SIZE {
            let nx = (x as f64 + 0.5) / SIZE as f64 * 2.0 - 1.0;
            let ny = 1.0 - (y as f64 + 0.5) / SIZE as f64 * 2.0;
            let d = inv.transform_vector3(DVec3::new(nx * tan, ny * tan, -1.0)).normalize();
            let hit = tris.iter().any(|[a, b, c]| {
                let (e1, e2) = (*b - *a, *c - *a);
                let p = d.cross(e2);
                let det = e1.dot(p);
                if det.abs() < 1e-300 {
                    return false;
                }
                let s = camera.eye - *a;
                let u = s.dot(p) / det;
                let q = s.cross(e1);
                let v = d.dot(q) / det;
                let t = e2.dot(q) / det;
                (0.0..=1.0).contains(&u) && v >= 0.0 && u + v <= 1.0 && t > 0.0
            });
            out[(y * SIZE + x) as usize] = hit;
        }
    }
    out
}

fn iou(a: &[bool], img: &image::RgbaImage) -> f64 {
    let (mut both, mut either) = (0u32, 0u32);
    for (k, p) in img.pixels().enumerate() {
        let (x, y) = (a[k], p[3] > 0);
        both += (x && y) as u32;
        either += (x || y) as u32;
    }
    assert!(either > 50, "nothing to compare: {either} pixels covered");
    both as f64 / either as f64
}

/// A bumpy ellipsoid of size `scale` placed `offset` out (only the mesh's origin moves,
/// as an importer re-centres a far model), baked and rendered from a corner view.
fn case(gpu: &relief_render::Gpu, offset: DVec3, scale: f64) -> (f64, f64) {
    let mesh = parametric(48, 24, Vec4::new(0.8, 0.6, 0.3, 1.0), |s, t| {
        let (phi, theta) = (2.0 * std::f64::consts::PI * s, std::f64::consts::PI * t);
        let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        let r = scale * (1.0 + 0.1 * (4.0 * phi).sin() * (3.0 * theta).sin());
        (d * DVec3::new(1.0, 0.7, 0.85) * r, d)
    })
    .translated(offset);
    let object = bake_mesh(&mesh, 128);
    assert_eq!(object.origin, offset);
    let mut r = Renderer::new(gpu);
    r.add_relief(object, DMat4::IDENTITY).unwrap();
    r.add_mesh(&mesh, DMat4::IDENTITY);
    let b = r.bounds().unwrap();
    let camera = Camera::orbit(b.centre, 35.0, 25.0, None, 40.0, 1.0, b);
    let truth = ray_cast(&mesh, &camera);
    let target = Target::new(gpu, SIZE, SIZE, false).unwrap();
    let (relief, mesh_img) = relief_and_mesh(gpu, &mut r, &target, &FrameSpec::new(camera));
    keep(&format!("far_{:e}_{scale:e}_relief", offset.length()), &relief);
    keep(&format!("far_{:e}_{scale:e}_mesh", offset.length()), &mesh_img);
    (iou(&truth, &mesh_img), iou(&truth, &relief))
}

#[test]
fn far_small_and_large_models_match_a_ray_cast_of_the_source() {
    let gpu = gpu();
    let dir = DVec3::new(0.8, 0.5, -0.33);
    for (offset, scale) in [(0.0, 1.0), (1e5, 1.0), (1e7, 1.0), (1e7, 1e-2), (0.0, 1e-4), (0.0, 1e6), (1e7, 1e6)] {
        let (mesh, relief) = case(&gpu, dir * offset, scale);
        eprintln!("offset {offset:e}, scale {scale:e}: IoU mesh {mesh:.4}, relief {relief:.4}");
        assert!(mesh >= 0.99, "offset {offset:e}, scale {scale:e}: mesh IoU {mesh:.4}");
        assert!(relief >= 0.99, "offset {offset:e}, scale {scale:e}: relief IoU {relief:.4}");
    }
}
