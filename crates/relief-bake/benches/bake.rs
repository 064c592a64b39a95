//! Bake throughput: BVH build and rays per second for a generated ~1M-triangle mesh and
//! for the largest model in ../shared/assets (if present), 6 faces × 512² × 2×2 samples.
//!
//! `cargo bench -p relief-bake` (or `cargo xtask bench`). Figures are in docs/bake.md.

use std::f32::consts::PI;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Vec2, Vec3, Vec4};
use relief_bake::{bake, BakeOptions, Scene};
use relief_core::SourceRecord;
use relief_mesh::{Material, Mesh};

/// A bumpy sphere of 2·nu·nv triangles (nu = 1000, nv = 500 gives 1M).
fn bumpy_sphere(nu: usize, nv: usize) -> Mesh {
    let mut mesh = Mesh { materials: vec![Material::default()], ..Default::default() };
    for j in 0..=nv {
        for i in 0..=nu {
            let (phi, theta) = (2.0 * PI * i as f32 / nu as f32, PI * j as f32 / nv as f32);
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            let r = 1.0 + 0.05 * (7.0 * phi).sin() * (9.0 * theta).sin();
            mesh.positions.push(n * r);
            mesh.normals.push(n);
            mesh.uvs.push(Vec2::ZERO);
            mesh.colors.push(Vec4::ONE);
        }
    }
    for j in 0..nv {
        for i in 0..nu {
            let k = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
            for t in [[k(i, j), k(i + 1, j + 1), k(i + 1, j)], [k(i, j), k(i, j + 1), k(i + 1, j + 1)]] {
                let p = t.map(|i| mesh.positions[i as usize]);
                if (p[1] - p[0]).cross(p[2] - p[0]).length_squared() > 0.0 {
                    mesh.triangles.push(t);
                    mesh.triangle_materials.push(0);
                }
            }
        }
    }
    mesh
}

fn source() -> SourceRecord {
    SourceRecord { file: "bench".into(), hash: "blake3:0".into(), triangles: 0 }
}

fn bench_mesh(c: &mut Criterion, name: &str, mesh: &Mesh) {
    let mut group = c.benchmark_group(format!("bake/{name}"));
    group.sample_size(10);
    group.bench_function("bvh_build", |b| b.iter(|| Scene::build(mesh)));
    let options = BakeOptions { resolution: 512, samples: 2, ..BakeOptions::default() };
    group.bench_function("6x512²x2x2", |b| b.iter(|| bake(mesh, source(), &options, &|_| {}).unwrap()));
    group.finish();
    let (_, report) = bake(mesh, source(), &options, &|_| {}).unwrap();
    eprintln!(
        "{name}: {} triangles, BVH {:.0} ms, trace {:.0} ms, {:.2} M rays/s, total {:.0} ms on {} threads",
        report.triangles,
        report.bvh_build_seconds * 1e3,
        report.trace_seconds * 1e3,
        report.rays_per_second / 1e6,
        report.total_seconds * 1e3,
        report.threads
    );
}

fn benches(c: &mut Criterion) {
    let sphere = bumpy_sphere(1000, 500);
    bench_mesh(c, "bumpy_sphere_1M", &sphere);
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/stanford_bunny/stanford-bunny.obj");
    if bunny.exists() {
        let (mesh, _) = relief_mesh::load(&bunny, &Default::default()).expect("bunny loads");
        bench_mesh(c, "stanford_bunny", &mesh);
    } else {
        eprintln!("skipping the bunny: {} not found", bunny.display());
    }
}

criterion_group!(group, benches);
criterion_main!(group);
