//! Warp reuse: how far the eye may move before a face's warped image must be made again.
//!
//! A face's warped image lies in the face plane (outward normal `n`, plane point `Cs`). A
//! surface point `X` at depth `h ∈ [0, H]` behind the plane (`H`: the box's extent along
//! `n`) is drawn where the ray from the eye `e` through `X` meets the plane:
//!
//! ```text
//! Q(e) = X + h / (d(e) + h) · (e − X),   d(e) = n·(e − Cs) > 0 (the eye's height over the plane)
//! ```
//!
//! Drawing the image warped for `e0` from `e1` shows `X` at `Q(e0)` instead of `Q(e1)`:
//! `ΔQ = h·(f(e0) − f(e1))` with `f(e) = (e − X)/(d(e) + h)`, whose derivative has norm at
//! most `1/(d + h) + |e − X|/(d + h)²`. For every eye within `ρ` of `e0` (`d ≥ d0 − ρ`,
//! `|e − X| ≤ r0 + ρ` with `r0` the distance from `e0` to the box's farthest corner):
//!
//! ```text
//! |ΔQ| ≤ H·ρ·(1/(d0 − ρ) + (r0 + ρ)/(d0 − ρ)²)
//! ```
//!
//! Both `Q`s lie in the plane, at least `d0 − ρ` from `e1`, so they are at most
//! `|ΔQ| / (d0 − ρ)` radians apart as seen from `e1`, which is at most that over `p_min`
//! pixels (`p_min`: the smallest angle a pixel of the camera subtends, at the raster's
//! corner). [`max_eye_move`] solves `pixels(ρ) = tolerance` for `ρ`; the renderer reuses a
//! face's image while the eye stays within that radius of the eye it was warped for (and
//! the variant and level of detail are unchanged). The bound holds for the relief's own
//! points; it ignores the resampling of the image (which the reused image keeps from
//! `e0`). It is conservative: for an object a few framing distances away it allows moves of
//! a few thousandths of its size at half a pixel, so a static or slowly drifting eye reuses
//! and a turning one does not.
//!
//! This file owns the bound; `relief_gpu.rs` keeps the per-set record of the last warp.

use glam::DVec3;
use relief_core::FaceFrame;

/// The largest distance (object space) the eye may move from `e0` while every point of the
/// face's relief stays within `tolerance_px` pixels of where a fresh warp would put it;
/// 0 when the eye is on or behind the face plane, or the tolerance is not positive.
/// `box_lo`, `box_hi`: the object's box; `pixel_angle_min`: the smallest angle one pixel
/// subtends ([`corner_pixel_angle`]).
pub fn max_eye_move(frame: &FaceFrame, box_lo: DVec3, box_hi: DVec3, e0: DVec3, pixel_angle_min: f64, tolerance_px: f64) -> f64 {
    let d0 = frame.normal.dot(e0 - frame.origin);
    if !(d0 > 0.0 && tolerance_px > 0.0 && pixel_angle_min > 0.0 && d0.is_finite()) {
        return 0.0;
    }
    let depth = frame.depth_extent();
    let r0 = (0..8)
        .map(|i| {
            let c = DVec3::new(
                if i & 1 == 0 { box_lo.x } else { box_hi.x },
                if i & 2 == 0 { box_lo.y } else { box_hi.y },
                if i & 4 == 0 { box_lo.z } else { box_hi.z },
            );
            (c - e0).length()
        })
        .fold(0.0, f64::max);
    let pixels = |rho: f64| {
        let d = d0 - rho;
        let shift = depth * rho * (1.0 / d + (r0 + rho) / (d * d));
        shift / d / pixel_angle_min
    };
    // pixels(ρ) rises from 0 at ρ = 0 to infinity at ρ = d0: bisect.
    let (mut lo, mut hi) = (0.0, d0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if pixels(mid) <= tolerance_px {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The angle one pixel subtends at the corner of a `width` × `height` raster with vertical
/// field of view `fov_y_deg` (the smallest over the raster: `p · cos²θ` at the corner's
/// angle `θ` off the axis, with `p` the angle at the centre).
pub fn corner_pixel_angle(fov_y_deg: f64, width: u32, height: u32) -> f64 {
    let t = (0.5 * fov_y_deg).to_radians().tan();
    let aspect = width.max(1) as f64 / height.max(1) as f64;
    let corner = t * (1.0 + aspect * aspect).sqrt();
    let cos2 = 1.0 / (1.0 + corner * corner);
    crate::lod::pixel_angle(fov_y_deg, height) * cos2
}

#[cfg(test)]
mod tests {
    use super::*;
    use relief_core::{Face, ReliefBox};

    /// Where the ray from `e` through `x` meets the plane of `frame` (independently of the
    /// formula above: a ray-plane intersection).
    fn plane_hit(frame: &FaceFrame, e: DVec3, x: DVec3) -> DVec3 {
        let n = frame.normal;
        let t = n.dot(frame.origin - e) / n.dot(x - e);
        e + t * (x - e)
    }

    #[test]
    fn points_move_no_more_than_the_tolerance_within_the_radius() {
        let b = ReliefBox::fit(DVec3::splat(-1.0), DVec3::new(1.0, 0.6, 1.2), 256);
        let (lo, hi) = (b.min, b.max());
        let p_min = corner_pixel_angle(40.0, 512, 512);
        let mut worst = 0.0f64;
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for face in Face::ALL {
            let frame = b.frame(face);
            for (dist, tol) in [(3.0, 0.5), (8.0, 0.5), (20.0, 2.0)] {
                let dir = (frame.normal * 2.0 + DVec3::new(0.3, 0.5, 0.2)).normalize();
                let e0 = b.centre() + dir * dist;
                let rho = max_eye_move(&frame, lo, hi, e0, p_min, tol);
                assert!(rho > 0.0, "{face} at {dist}");
                for _ in 0..400 {
                    let x = lo + (hi - lo) * DVec3::new(rand(), rand(), rand());
                    let step = DVec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5).normalize() * rho;
                    let e1 = e0 + step;
                    let (q0, q1) = (plane_hit(&frame, e0, x), plane_hit(&frame, e1, x));
                    // The angle between the two plane points seen from e1, in corner pixels.
                    let angle = (q0 - e1).angle_between(q1 - e1);
                    let px = angle / p_min;
                    assert!(px <= tol * (1.0 + 1e-9), "{face} at {dist}: {px} px > {tol}");
                    worst = worst.max(px / tol);
                }
            }
        }
        // The bound is not vacuous: some sampled points come within a factor 20 of it.
        assert!(worst > 0.05, "worst {worst}");
    }

    #[test]
    fn no_reuse_on_or_behind_the_plane_or_without_tolerance() {
        let b = ReliefBox::fit(DVec3::splat(-1.0), DVec3::splat(1.0), 64);
        let frame = b.frame(Face::PosZ);
        let p = corner_pixel_angle(40.0, 256, 256);
        assert_eq!(max_eye_move(&frame, b.min, b.max(), DVec3::new(0.0, 0.0, 0.5), p, 0.5), 0.0);
        assert_eq!(max_eye_move(&frame, b.min, b.max(), DVec3::new(0.0, 0.0, 5.0), p, 0.0), 0.0);
        let near = max_eye_move(&frame, b.min, b.max(), DVec3::new(0.0, 0.0, 3.0), p, 0.5);
        let far = max_eye_move(&frame, b.min, b.max(), DVec3::new(0.0, 0.0, 12.0), p, 0.5);
        assert!(0.0 < near && near < far, "{near} {far}");
    }
}
