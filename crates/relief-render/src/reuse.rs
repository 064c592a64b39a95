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
//! Drawing the image warped for `e0` from `e1 = e0 + δ` (`|δ| ≤ ρ`) shows `X` at
//! `Q0 = Q(e0)` where a fresh warp would put it on the ray from `e1` through `X`. The error
//! is the angle `θ` at `e1` between `Q0 − e1` and `X − e1`. With `t0 = h/(d0 + h)`,
//! `Q0 − X = t0·(e0 − X)`, so
//!
//! ```text
//! (X − e1) × (Q0 − e1) = (X − e1) × (Q0 − X) = t0 · (e0 − X) × δ
//! sin θ = |t0 · (e0 − X) × δ| / (|X − e1| · |Q0 − e1|)
//!       ≤ t0 · ρ · R / ((R − ρ) · (d0 − ρ))          (R = |e0 − X|)
//! ```
//!
//! since `|X − e1| ≥ R − ρ` and `Q0` lies in the plane, at least `e1`'s height `d0 − ρ`
//! from it. Every box point lies on the inner side of the plane, so `R ≥ d0`, and `t0 ≤
//! H/(d0 + H)`; the right side is largest at `R = d0`:
//!
//! ```text
//! sin θ ≤ H/(d0 + H) · ρ · d0 / (d0 − ρ)²
//! ```
//!
//! In pixels that is at most `asin(·) / p_min` (`p_min`: the smallest angle a pixel of the
//! camera subtends, at the raster's corner). [`max_eye_move`] solves `pixels(ρ) =
//! tolerance` for `ρ`; the renderer reuses a face's image while the eye stays within that
//! radius of the eye it was warped for (and the variant and level of detail are unchanged).
//! The bound holds for the relief's own points; it ignores the resampling of the image
//! (which the reused image keeps from `e0`). It is nearly tight: the deepest points, seen
//! close to the plane's normal and moved across it, reach 0.99 of it in the test below. (An
//! earlier bound through the derivative of `Q` overstated the error by about `(R/d0)²`: on
//! a turntable a few framing distances out it allowed a tenth of this radius.)
//!
//! This file owns the bound; `relief_gpu.rs` keeps the per-set record of the last warp.

use glam::DVec3;
use relief_core::FaceFrame;

/// The largest distance (object space) the eye may move from `e0` while every point of the
/// face's relief stays within `tolerance_px` pixels of where a fresh warp would put it;
/// 0 when the eye is on or behind the face plane, or the tolerance is not positive.
/// `pixel_angle_min`: the smallest angle one pixel subtends ([`corner_pixel_angle`]).
pub fn max_eye_move(frame: &FaceFrame, e0: DVec3, pixel_angle_min: f64, tolerance_px: f64) -> f64 {
    let d0 = frame.normal.dot(e0 - frame.origin);
    if !(d0 > 0.0 && tolerance_px > 0.0 && pixel_angle_min > 0.0 && d0.is_finite()) {
        return 0.0;
    }
    let depth = frame.depth_extent();
    let t0 = depth / (d0 + depth);
    let pixels = |rho: f64| {
        let d = d0 - rho;
        let sin = t0 * rho * d0 / (d * d);
        sin.min(1.0).asin() / pixel_angle_min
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
                let rho = max_eye_move(&frame, e0, p_min, tol);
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
        // The bound is tight: some sampled points come within a factor 2 of it (measured:
        // 0.987 of it).
        assert!(worst > 0.5, "worst {worst}");
    }

    #[test]
    fn no_reuse_on_or_behind_the_plane_or_without_tolerance() {
        let b = ReliefBox::fit(DVec3::splat(-1.0), DVec3::splat(1.0), 64);
        let frame = b.frame(Face::PosZ);
        let p = corner_pixel_angle(40.0, 256, 256);
        assert_eq!(max_eye_move(&frame, DVec3::new(0.0, 0.0, 0.5), p, 0.5), 0.0);
        assert_eq!(max_eye_move(&frame, DVec3::new(0.0, 0.0, 5.0), p, 0.0), 0.0);
        let near = max_eye_move(&frame, DVec3::new(0.0, 0.0, 3.0), p, 0.5);
        let far = max_eye_move(&frame, DVec3::new(0.0, 0.0, 12.0), p, 0.5);
        assert!(0.0 < near && near < far, "{near} {far}");
    }
}
