//! Pre-warp timings: each variant at 256², 512², 1024², one thread and all cores, for a
//! near, an oblique and a grazing view; three faces at once; lookup tables vs direct; a
//! sparse texture (a layer behind the first).
//!
//! `cargo bench -p relief-warp -- --warm-up-time 1 --measurement-time 3`

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use relief_core::glam::DVec3;
use relief_core::Face;
use relief_warp::{Variant, WarpOptions, Warper};

fn pools() -> Vec<(usize, rayon::ThreadPool)> {
    let all = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut counts = vec![1];
    if all > 1 {
        counts.push(all);
    }
    counts
        .into_iter()
        .map(|n| (n, rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap()))
        .collect()
}

fn variants(c: &mut Criterion) {
    let pools = pools();
    let sizes: Vec<u32> = std::env::var("WARP_BENCH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![256, 512, 1024]);
    for &n in &sizes {
        let bbox = test_box(n, 0.3);
        let frame = bbox.frame(Face::PosZ);
        let tex = shape(&frame, Shape::Bumps);
        let mut group = c.benchmark_group(format!("warp/{n}"));
        group.sample_size(10);
        for view in VIEWS {
            let eye = eye(&frame, view);
            for variant in Variant::ALL {
                // The 3-D reference is a test oracle: time it at the smallest size only.
                if variant == Variant::Reference && n > 256 {
                    continue;
                }
                for (threads, pool) in &pools {
                    let mut warper = Warper::new();
                    let id = BenchmarkId::new(format!("{variant}/{view:?}"), format!("{threads}t"));
                    group.bench_function(id, |b| {
                        pool.install(|| b.iter(|| warper.warp(&frame, &tex, eye, variant).map(|w| w.target_width).unwrap()))
                    });
                }
            }
        }
        group.finish();
    }
}

/// A typical frame: the three faces of a box seen from a corner region.
fn three_faces(c: &mut Criterion) {
    let pools = pools();
    let bbox = test_box(512, 1.0);
    let faces: Vec<_> = [Face::PosX, Face::PosY, Face::PosZ]
        .into_iter()
        .map(|f| scene_face(&bbox, f))
        .collect();
    let eye = bbox.centre() + DVec3::new(1.3, 0.9, 1.6) * 2.0;
    let mut group = c.benchmark_group("three-faces/512");
    group.sample_size(10);
    for variant in [Variant::TwoPass, Variant::OnePass] {
        for (threads, pool) in &pools {
            let mut warper = Warper::new();
            let inputs: Vec<_> = faces.iter().map(|(f, t)| (f, t)).collect();
            group.bench_function(BenchmarkId::new(variant.name(), format!("{threads}t")), |b| {
                pool.install(|| b.iter(|| warper.warp_faces(&inputs, eye, variant).filter(|r| r.is_ok()).count()))
            });
        }
    }
    group.finish();
}

/// Position lookup tables over quantised depth against direct evaluation.
fn lut(c: &mut Criterion) {
    let pools = pools();
    let bbox = test_box(512, 0.3);
    let frame = bbox.frame(Face::PosZ);
    let tex = shape(&frame, Shape::Bumps);
    let mut group = c.benchmark_group("lut/512");
    group.sample_size(10);
    for view in VIEWS {
        let eye = eye(&frame, view);
        for lut in [false, true] {
            let (_, pool) = &pools[0];
            let mut warper = Warper::with_options(WarpOptions {
                lut,
                ..WarpOptions::default()
            });
            let name = if lut { "two-pass-lut" } else { "two-pass-direct" };
            group.bench_function(BenchmarkId::new(name, format!("{view:?}/1t")), |b| {
                pool.install(|| b.iter(|| warper.warp(&frame, &tex, eye, Variant::TwoPass).map(|w| w.target_width).unwrap()))
            });
        }
    }
    group.finish();
}

/// A layer behind the first: the bumps kept only in five small discs spread over the face
/// (4.5 % of its texels, their bounding box most of the face), as the layers right behind a
/// model's first surface cover a few per cent of their faces.
fn sparse(c: &mut Criterion) {
    let pools = pools();
    let bbox = test_box(512, 0.3);
    let frame = bbox.frame(Face::PosZ);
    let mut tex = shape(&frame, Shape::Bumps);
    let (w, h) = (frame.width as usize, frame.height as usize);
    let discs = [(0.15, 0.2), (0.8, 0.15), (0.5, 0.5), (0.2, 0.85), (0.85, 0.8)];
    for (k, c) in tex.color.iter_mut().enumerate() {
        let (u, v) = ((k % w) as f64 / w as f64, (k / w) as f64 / h as f64);
        let inside = discs.iter().any(|&(x, y)| (u - x).powi(2) + (v - y).powi(2) < 0.054f64.powi(2));
        if !inside {
            *c = [0; 4];
        }
    }
    let eye = eye(&frame, VIEWS[0]);
    let mut group = c.benchmark_group("sparse/512");
    group.sample_size(10);
    for variant in [Variant::TwoPass, Variant::OnePass] {
        for (threads, pool) in &pools {
            let mut warper = Warper::new();
            group.bench_function(BenchmarkId::new(variant.name(), format!("{threads}t")), |b| {
                pool.install(|| b.iter(|| warper.warp(&frame, &tex, eye, variant).map(|w| w.target_width).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, variants, three_faces, lut, sparse);
criterion_main!(benches);
