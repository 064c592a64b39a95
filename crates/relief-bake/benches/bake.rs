//! Bake throughput: BVH build and rays per second for a generated ~1M-triangle mesh and
//! for the largest model in ../shared/assets (if present), 6 faces × 512² × 2×2 samples,
//! with the default layers (auto) and with the first layer only.
//!
//! `cargo bench -p relief-bake` (or `cargo xtask bench`). Figures are in docs/bake.md.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use relief_bake::{bake, BakeOptions, Scene};
use relief_core::SourceRecord;
use relief_mesh::{Material, Mesh};

fn source() -> SourceRecord {
    SourceRecord {
        file: "bench".into(),
        hash: "blake3:0".into(),
        triangles: 0,
    }
}

fn bench_mesh(c: &mut Criterion, name: &str, mesh: &Mesh) {
    let mut group = c.benchmark_group(format!("bake/{name}"));
    group.sample_size(10);
    group.bench_function("bvh_build", |b| b.iter(|| Scene::build(mesh)));
    let options = BakeOptions {
        resolution: 512,
        samples: 2,
        ..BakeOptions::default()
    };
    // The default (auto layers: up to 8) and the first layer alone: the cost of the layers
    // behind is the ratio of the two.
    let first_only = BakeOptions {
        layers: 1,
        layer_min_fraction: 0.0,
        ..options.clone()
    };
    group.bench_function("6x512²x2x2", |b| b.iter(|| bake(mesh, source(), &options, &|_| {}).unwrap()));
    group.bench_function("6x512²x2x2 layers 1", |b| {
        b.iter(|| bake(mesh, source(), &first_only, &|_| {}).unwrap())
    });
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
    let sphere = relief_mesh::shapes::bumpy_sphere(1000, 500, Material::default());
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
