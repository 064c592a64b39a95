//! No allocation per frame once the warper is warm (the shared counting global allocator,
//! `relief_core::testing::alloc`; in its own test binary so it counts nothing else).

mod common;
use common::*;
use relief_core::glam::DVec3;
use relief_core::testing::alloc::{self, CountingAlloc};
use relief_core::Face;
use relief_warp::{Variant, Warper};

#[global_allocator]
static A: CountingAlloc = CountingAlloc;

#[test]
fn no_allocation_per_frame_after_warm_up() {
    let bbox = test_box(64, 1.0);
    let faces: Vec<_> = [Face::PosX, Face::PosY, Face::PosZ]
        .into_iter()
        .map(|f| scene_face(&bbox, f))
        .collect();
    let inputs: Vec<_> = faces.iter().map(|(f, t)| (f, t)).collect();
    let eyes: Vec<DVec3> = (0..8)
        .map(|k| bbox.centre() + DVec3::new(1.5 + 0.1 * k as f64, 1.1, 1.9 - 0.05 * k as f64))
        .collect();
    // All six faces for `warp_object` (skins carve with the others), and eyes beside the box
    // at mid-height, where faces the eye is behind are warped from inner planes.
    let all: Vec<_> = Face::ALL.into_iter().map(|f| scene_face(&bbox, f)).collect();
    let all_inputs: Vec<_> = all.iter().map(|(f, t)| (f, t)).collect();
    let which: Vec<usize> = (0..all_inputs.len()).collect();
    // Second layers for three of them (here the first layers again: any texture will do).
    let layers: Vec<Option<&relief_core::ReliefTexture>> = all.iter().enumerate().map(|(k, (_, t))| (k % 2 == 0).then_some(t)).collect();
    let behind: Vec<(usize, &relief_core::ReliefTexture)> = [0usize, 2, 4].iter().map(|&k| (k, layers[k].unwrap())).collect();
    let side_eyes: Vec<DVec3> = (0..4)
        .map(|k| bbox.centre() + DVec3::new(0.1 * k as f64, 0.05 * k as f64 - 0.1, 2.5))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        let mut w = Warper::new();
        let frame = |w: &mut Warper| {
            for &e in &eyes {
                for v in [Variant::TwoPass, Variant::Asymmetric, Variant::Compensated, Variant::OnePass] {
                    let _ = w.warp(inputs[2].0, inputs[2].1, e, v).map(|f| f.target_width);
                    let _ = w.warp_faces(&inputs, e, v).filter(|r| r.is_ok()).count();
                }
            }
            for &e in eyes.iter().chain(&side_eyes) {
                let _ = w
                    .warp_object(&all_inputs, &which, e, Variant::OnePass)
                    .filter(|r| r.is_ok())
                    .count();
                let _ = w
                    .warp_layers(&all_inputs, &layers, &which, &behind, e, Variant::OnePass)
                    .filter(|r| r.is_ok())
                    .count();
            }
        };
        frame(&mut w);
        frame(&mut w);
        let before = alloc::usage().count;
        frame(&mut w);
        frame(&mut w);
        let after = alloc::usage().count;
        assert_eq!(after - before, 0, "allocations per frame after warm-up");
        // The side eyes did exercise the inner planes.
        let inner = side_eyes
            .iter()
            .map(|&e| {
                w.warp_object(&all_inputs, &which, e, Variant::OnePass)
                    .filter(|r| r.is_ok_and(|f| f.plane_depth > 0.0))
                    .count()
            })
            .sum::<usize>();
        assert!(inner > 0, "no face was warped from an inner plane");
    });
}
