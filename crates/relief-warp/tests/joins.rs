//! The rules that decide what the one-pass warp draws between samples, against cases with a
//! known answer.
//!
//! The join rule (steep but continuous steps are interpolated, not torn): a plane five times
//! steeper than the tear slope, seen squarely by an eye far along its normal. It is one
//! continuous surface, so every target texel between the leftmost and rightmost covered
//! texel of a row must be covered. With depth-only tears (`join_sine` 0) the flank falls
//! apart into splats a few texels apart.
//!
//! Feathered silhouettes: see the second test.

use relief_core::glam::DVec3;
use relief_core::{Face, ReliefBox, ReliefTexture};
use relief_warp::{Variant, WarpOptions, Warper};

/// Fraction of the target texels between the first and last covered texel of their row
/// that are empty.
fn gaps(color: &[[u8; 4]], w: usize) -> f64 {
    let (mut inside, mut empty) = (0usize, 0usize);
    for row in color.chunks(w) {
        let covered: Vec<usize> = (0..w).filter(|&x| row[x][3] > 0).collect();
        if let (Some(&a), Some(&b)) = (covered.first(), covered.last()) {
            inside += b - a + 1;
            empty += (a..=b).filter(|&x| row[x][3] == 0).count();
        }
    }
    assert!(inside > 0, "nothing covered");
    empty as f64 / inside as f64
}

#[test]
fn a_steep_flank_seen_squarely_has_no_gaps() {
    let bbox = ReliefBox::fit(DVec3::ZERO, DVec3::ONE, 128);
    let frame = bbox.frame(Face::PosZ);
    let (w, h) = (frame.width as usize, frame.height as usize);
    let r = frame.depth_extent() / frame.a.length(); // depth extent in texels
    let slope = 5.0; // texels of depth per texel across: beyond the tear slope (4)
    let n_t = DVec3::new(slope, 0.0, 1.0).normalize(); // tangent-space normal of the flank
    let mut tex = ReliefTexture::empty(frame.width, frame.height);
    for j in 0..h {
        for i in 0..w {
            let s = 0.02 + slope * (i as f64 + 0.5) / r;
            if s <= 0.98 {
                tex.color[j * w + i] = [180, 120, 60, 255];
                tex.normal_depth[j * w + i] = [n_t.x as f32, n_t.y as f32, n_t.z as f32, s as f32];
            }
        }
    }
    // The eye far along the flank's object-space normal from its centre.
    let (x, _, z) = frame.tangent_frame();
    let n_obj = n_t.x * x + n_t.z * z;
    let centre = frame.point(0.02 * r / slope + 0.48 * r / slope, 0.5 * h as f64, 0.5);
    let eye = centre + 6.0 * n_obj;
    let warp = |join_sine: f64| {
        let mut warper = Warper::with_options(WarpOptions {
            join_sine,
            ..WarpOptions::default()
        });
        [Variant::OnePass, Variant::Reference].map(|v| {
            let out = warper.warp(&frame, &tex, eye, v).unwrap();
            gaps(out.color(), out.target_width as usize)
        })
    };
    let joined = warp(WarpOptions::default().join_sine);
    let torn = warp(0.0);
    println!("gaps with joins {joined:?}, depth-only tears {torn:?}");
    for g in joined {
        assert!(g < 0.01, "joined flank has gaps: {g}");
    }
    for g in torn {
        assert!(g > 0.3, "the check cannot tell a torn flank: {g}");
    }
}

/// Where the renderer's half-coverage threshold puts a silhouette, against where it is.
/// A flat square at depth 0.5 whose left edge lies at `edge` (source texels), its texels'
/// coverage the exact covered fraction, seen from an oblique eye. Along the middle row the
/// renderer's bilinear coverage (between target texel centres) crosses 1/2 at some plane
/// coordinate; the true edge is the edge's warped position. Feathered silhouettes put the
/// crossing within a small fraction of a texel; splatting edge texels into the target texel
/// holding them puts it up to half a texel off.
#[test]
fn feathered_silhouettes_land_where_the_coverage_puts_them() {
    let bbox = ReliefBox::fit(DVec3::ZERO, DVec3::ONE, 64);
    let frame = bbox.frame(Face::PosZ);
    let (w, h) = (frame.width as usize, frame.height as usize);
    let worst = |feather_edges: bool| {
        let mut worst = 0.0f64;
        for k in 0..10 {
            let edge = 20.05 + 0.1 * k as f64;
            let mut tex = ReliefTexture::empty(frame.width, frame.height);
            for j in 0..h {
                for i in 0..w {
                    let cov = ((i as f64 + 1.0 - edge).clamp(0.0, 1.0) * 255.0).round() as u8;
                    if cov > 0 && i < 44 {
                        tex.color[j * w + i] = [200, 200, 200, cov];
                        tex.normal_depth[j * w + i] = [0.0, 0.0, 1.0, 0.5];
                    }
                }
            }
            let eye = frame.point(0.5 * w as f64, 0.5 * h as f64, 0.0) + 2.0 * frame.normal + 0.7 * frame.a * w as f64;
            let mut warper = Warper::with_options(WarpOptions {
                feather_edges,
                ..WarpOptions::default()
            });
            for v in [Variant::OnePass, Variant::Reference] {
                let out = warper.warp(&frame, &tex, eye, v).unwrap();
                let (tw, th) = (out.target_width as usize, out.target_height as usize);
                let y = th / 2;
                // Beyond the target counts as empty, as in the renderer.
                let alpha = |x: i64| {
                    if x < 0 {
                        0.0
                    } else {
                        out.color()[y * tw + x as usize][3] as f64 / 255.0
                    }
                };
                // The first crossing of 1/2 from the left, between texel centres x and x + 1.
                let x = (-1..tw as i64 - 1)
                    .find(|&x| alpha(x) < 0.5 && alpha(x + 1) >= 0.5)
                    .expect("an edge");
                let t = (0.5 - alpha(x)) / (alpha(x + 1) - alpha(x));
                let (u1, _) = out.texel_centre((x + 1) as u32, y as u32);
                let step = out.width / tw as f64;
                let crossing = u1 - (1.0 - t) * step;
                let truth = out.coefficients.warp_u(edge, 0.5);
                worst = worst.max((crossing - truth).abs());
            }
        }
        worst
    };
    let (feathered, splatted) = (worst(true), worst(false));
    println!("worst silhouette error: feathered {feathered:.3} texel, splatted {splatted:.3}");
    // Measured 0.115 (the linear fall-off to a ghost puts coverage c's edge at (c − 1/2)/c
    // of a texel beyond the edge texel, the truth being c − 1/2) against 0.54 splatted.
    assert!(feathered < 0.15, "feathered silhouette {feathered} texels off");
    assert!(splatted > 0.3, "the check cannot tell splatted edges: {splatted}");
}
