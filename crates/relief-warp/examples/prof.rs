//! Profiling and regression helper (not part of the library).
//!
//! `prof hash` prints a hash of every variant's output over the test scenes (tracked and
//! untracked, 1 and 2 threads), to check that a change leaves results bit-identical.
//! `prof run <variant> <view> <size> <iters>` warps one face `iters` times on one thread
//! (for `valgrind --tool=callgrind`).

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use relief_core::Face;
use relief_warp::{Variant, WarpOptions, WarpedFace, Warper};
use std::hash::{DefaultHasher, Hash, Hasher};

fn hash_face(w: &WarpedFace, h: &mut DefaultHasher) {
    (w.target_width, w.target_height, w.origin_u.to_bits(), w.origin_v.to_bits()).hash(h);
    w.color().hash(h);
    for nd in w.normal_depth() {
        nd.map(f32::to_bits).hash(h);
    }
    if let Some(uv) = w.source_uv() {
        for x in uv {
            x.map(f32::to_bits).hash(h);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("hash") => {
            relief_warp::set_scalar_only(args.get(2).is_some_and(|a| a == "scalar"));
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| {
                    for track in [false, true] {
                        let mut warper = Warper::with_options(WarpOptions {
                            track_source: track,
                            ..WarpOptions::default()
                        });
                        for n in [96u32, 131] {
                            let bbox = test_box(n, 0.3);
                            let frame = bbox.frame(Face::PosZ);
                            let sbox = test_box(n, 1.0);
                            let mut inputs: Vec<_> = SHAPES.iter().map(|&s| (frame, shape(&frame, s))).collect();
                            for f in [Face::PosZ, Face::PosX, Face::NegY] {
                                inputs.push(scene_face(&sbox, f));
                            }
                            for variant in Variant::ALL {
                                let mut h = DefaultHasher::new();
                                for (frame, tex) in &inputs {
                                    for view in VIEWS {
                                        if let Ok(w) = warper.warp(frame, tex, eye(frame, view), variant) {
                                            hash_face(w, &mut h);
                                        }
                                    }
                                }
                                println!("{threads}t track={track} n={n} {variant:>12}: {:016x}", h.finish());
                            }
                        }
                    }
                });
            }
        }
        Some("run") => {
            let variant = Variant::ALL.into_iter().find(|v| v.name() == args[2]).expect("variant");
            let view = VIEWS
                .into_iter()
                .find(|v| format!("{v:?}").eq_ignore_ascii_case(&args[3]))
                .expect("view");
            let n: u32 = args[4].parse().unwrap();
            let iters: usize = args[5].parse().unwrap();
            let threads: usize = args.get(6).map_or(1, |t| t.parse().unwrap());
            relief_warp::set_scalar_only(args.get(7).is_some_and(|a| a == "scalar"));
            let bbox = test_box(n, 0.3);
            let frame = bbox.frame(Face::PosZ);
            let tex = shape(&frame, Shape::Bumps);
            let e = eye(&frame, view);
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut warper = Warper::new();
                let t = std::time::Instant::now();
                let mut sum = 0;
                for _ in 0..iters {
                    sum += warper.warp(&frame, &tex, e, variant).map(|w| w.target_width).unwrap();
                }
                eprintln!("{:.3} ms/warp ({sum})", t.elapsed().as_secs_f64() * 1e3 / iters as f64);
            });
        }
        _ => eprintln!("usage: prof hash [scalar] | prof run <variant> <view> <size> <iters> [threads [scalar]]"),
    }
}
