//! The join rule (steep but continuous steps are interpolated, not torn) against a case
//! with a known answer: a plane five times steeper than the tear slope, seen squarely by an
//! eye far along its normal. It is one continuous surface, so every target texel between
//! the leftmost and rightmost covered texel of a row must be covered. With depth-only tears
//! (`join_sine` 0) the flank falls apart into splats a few texels apart.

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
