//! The vector kernels (SSE2 staging, AVX2 staging and lane walks) give the scalar kernels'
//! output bit for bit, on the test shapes and on garbage (NaN, ±∞ and out-of-range depths,
//! non-finite normals, empty patches), tracked and untracked, at sizes with partial lane
//! groups. The kernels record that they ran ([`take_vector_kernels_ran`]): the scalar runs
//! must take none of them, and on x86-64 the vector runs must take the SSE2 staging, and
//! where the CPU has AVX2 the AVX2 staging and walks, so that the comparison is between two
//! different code paths. In its own test binary: it switches the kernels process-wide.

mod common;
use common::*;
use relief_core::glam::DVec3;
use relief_core::{Face, FaceFrame, ReliefTexture};
use relief_warp::{set_scalar_only, take_vector_kernels_ran, Variant, VectorKernelsRan, WarpOptions, WarpedFace, Warper};

fn garbage(frame: &FaceFrame, seed: u64) -> ReliefTexture {
    let mut t = shape(frame, Shape::Bumps);
    let mut x = seed | 1;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let bad = [f32::NAN, -0.0, -3.0, 7.0, f32::INFINITY, f32::NEG_INFINITY, 1e-40];
    for k in 0..t.len() {
        let r = rnd();
        if r < 0.05 {
            t.normal_depth[k][3] = bad[(rnd() * bad.len() as f64) as usize % bad.len()];
        } else if r < 0.08 {
            t.normal_depth[k][(rnd() * 3.0) as usize % 3] = bad[(rnd() * bad.len() as f64) as usize % bad.len()];
        } else if r < 0.15 {
            t.color[k][3] = 0;
        }
    }
    t
}

/// A warped face's size and every channel's bits.
type Bits = (u32, u32, Vec<[u8; 4]>, Vec<[u32; 4]>, Option<Vec<[u32; 2]>>);

fn bits(w: &WarpedFace) -> Bits {
    (
        w.target_width,
        w.target_height,
        w.color().to_vec(),
        w.normal_depth().iter().map(|nd| nd.map(f32::to_bits)).collect(),
        w.source_uv().map(|uv| uv.iter().map(|x| x.map(f32::to_bits)).collect()),
    )
}

#[test]
fn vector_kernels_match_scalar() {
    let mut inputs = Vec::new();
    for (n, depth) in [(77u32, 0.3), (40, 1.0)] {
        let frame = test_box(n, depth).frame(Face::PosZ);
        for s in SHAPES {
            inputs.push((frame, shape(&frame, s)));
        }
        inputs.push((frame, garbage(&frame, n as u64)));
    }
    let sbox = test_box(70, 1.0);
    for f in [Face::PosZ, Face::PosX, Face::NegY] {
        inputs.push(scene_face(&sbox, f));
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        for track in [false, true] {
            let mut ran = VectorKernelsRan::default();
            let mut w = Warper::with_options(WarpOptions {
                track_source: track,
                ..WarpOptions::default()
            });
            for (frame, tex) in &inputs {
                let c = frame.origin + 0.5 * (frame.width as f64 * frame.a + frame.height as f64 * frame.b);
                let mut eyes: Vec<DVec3> = VIEWS.iter().map(|&v| eye(frame, v)).collect();
                eyes.push(c + 2.0 * frame.normal + frame.a * 15.0 - frame.b * 9.0);
                for e in eyes {
                    for v in [Variant::TwoPass, Variant::Asymmetric, Variant::Compensated] {
                        set_scalar_only(true);
                        take_vector_kernels_ran();
                        let scalar = w.warp(frame, tex, e, v).map(bits);
                        assert_eq!(
                            take_vector_kernels_ran(),
                            VectorKernelsRan::default(),
                            "{v}: a vector kernel ran with the scalar kernels chosen"
                        );
                        set_scalar_only(false);
                        let vector = w.warp(frame, tex, e, v).map(bits);
                        let now = take_vector_kernels_ran();
                        ran.sse2_staging |= now.sse2_staging;
                        ran.avx2_staging |= now.avx2_staging;
                        ran.avx2_walk |= now.avx2_walk;
                        assert!(
                            scalar == vector,
                            "{v} {:?} track {track}: vector and scalar kernels differ",
                            frame.face
                        );
                    }
                }
            }
            println!("track {track}: vector kernels that ran: {ran:?}");
            if cfg!(target_arch = "x86_64") {
                assert!(ran.sse2_staging, "track {track}: the SSE2 staging never ran");
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                assert!(ran.avx2_staging, "track {track}: AVX2 present but its staging never ran");
                // The lane walks paint the target only: not with source tracking.
                assert!(ran.avx2_walk || track, "track {track}: AVX2 present but the lane walks never ran");
            }
        }
    });
}
