//! What one object needs from the scene's eyes: which faces, and how fine a bake.
//!
//! * **Faces.** The renderer draws a face wherever [`relief_core::FaceFrame::relief_may_show`] holds (the
//!   eye is not behind the box's opposite side). A face is needed when that holds, with the
//!   eye moved toward the face by its sampling slack, for some eye whose view cone holds the
//!   object's bounding sphere. Faces no eye can use are not baked.
//! * **Resolution.** Auto LOD (relief-render's `lod.rs`) draws the coarsest level whose texel
//!   diagonal spans at most a pixel, at the eye's distance `d` to the box and pixel angle
//!   `p`. A bake whose texel `t` has `2·√2·t ≤ d·p` at every eye is never drawn at its base
//!   level, so the finest texel worth baking is `t = d_min·p/√2`: for a box whose longest
//!   side is `L`, [`resolution_bound`]` = ⌈√2·L/(d_min·p)⌉ + 1` texels (docs/pipeline.md
//!   derives it). The build measures rungs of [`LADDER`] at and below the bound, at the
//!   eyes where the object is largest ([`Needs::critical`]), and keeps the smallest that
//!   meets the error target.
//!
//! Distances are in object space, as the renderer's LOD measures them. No GPU here.

use glam::{DMat4, DVec3};
use relief_core::{Face, ReliefBox};
use serde::Serialize;

use crate::eyes::Eye;

/// Candidate resolutions: powers of two and the halves between.
pub const LADDER: [u32; 19] = [
    16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024, 1536, 2048, 3072, 4096, 6144, 8192,
];
/// Eyes measured for the resolution at most.
pub const CRITICAL_EYES: usize = 4;
/// Critical eyes look at the object from directions at least this far apart, degrees.
pub const CRITICAL_SEPARATION_DEG: f64 = 30.0;

/// What an object needs, for one bake box.
#[derive(Clone, Debug, Serialize)]
pub struct Needs {
    /// Sampled eyes whose view holds the object.
    pub eyes_seeing: usize,
    /// Per face in [`Face::ALL`] order: how many of those eyes may see its relief.
    pub seen_by: [usize; 6],
    /// The faces some eye may see.
    pub faces: Vec<Face>,
    /// The smallest `d·p` over the eyes (object units of distance × pixel angle): the
    /// object is largest on screen there.
    pub nearest: f64,
    /// The largest `d·p`: where it is smallest.
    pub farthest: f64,
    /// `resolution_bound` at `nearest`, before `max_resolution`.
    pub resolution_bound: u64,
    /// The eyes to measure the error at: the object at (nearly) its largest among the eyes
    /// that frame its centre, from directions [`CRITICAL_SEPARATION_DEG`] apart.
    #[serde(skip)]
    pub critical: Vec<Eye>,
}

/// The finest resolution auto LOD would ever draw at its base level, for a box of longest
/// side `longest` whose nearest eye has distance × pixel angle `dp` (object units).
pub fn resolution_bound(longest: f64, dp: f64) -> u64 {
    if !(dp > 0.0 && longest > 0.0) {
        return u64::MAX;
    }
    let r = (std::f64::consts::SQRT_2 * longest / dp).ceil() + 1.0;
    if r >= u64::MAX as f64 {
        u64::MAX
    } else {
        r as u64
    }
}

/// The rungs to try, finest first: the first rung at or above `bound` (or `max`, if lower)
/// and every rung below it.
pub fn candidates(bound: u64, max: u32) -> Vec<u32> {
    let top = LADDER.iter().copied().find(|&r| r as u64 >= bound).unwrap_or(u32::MAX).min(max);
    let mut out: Vec<u32> = LADDER.iter().copied().filter(|&r| r < top).collect();
    out.push(top);
    out.reverse();
    out
}

/// Tangents of the half angles of `eye`'s image: horizontal, vertical.
fn half_tans(eye: &Eye) -> (f64, f64) {
    let tan_y = (0.5 * eye.fov_y_deg).to_radians().tan();
    (tan_y * eye.width as f64 / eye.height.max(1) as f64, tan_y)
}

/// The bounding sphere in the scene of mesh bounds `[lo, hi]` placed by `model`, and the
/// model's smallest axis scale.
fn placed(lo: DVec3, hi: DVec3, model: DMat4) -> (DVec3, f64, f64) {
    let scales = [model.x_axis, model.y_axis, model.z_axis].map(|a| a.truncate().length());
    let (min_scale, max_scale) = scales.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &s| (lo.min(s), hi.max(s)));
    (
        model.transform_point3(0.5 * (lo + hi)),
        0.5 * (hi - lo).length() * max_scale,
        min_scale,
    )
}

/// Whether a point projects inside the image of `eye`.
fn in_frame(eye: &Eye, p: DVec3) -> bool {
    let forward = (eye.target - eye.eye).normalize_or_zero();
    let up0 = if forward.y.abs() > 0.999 {
        DVec3::new(0.0, 0.0, -forward.y.signum())
    } else {
        DVec3::Y
    };
    let right = forward.cross(up0).normalize_or_zero();
    let up = right.cross(forward);
    let d = p - eye.eye;
    let z = d.dot(forward);
    if z <= 0.0 {
        return false;
    }
    let (tan_x, tan_y) = half_tans(eye);
    (d.dot(right) / z).abs() <= tan_x && (d.dot(up) / z).abs() <= tan_y
}

/// Whether a sphere is inside the view cone of `eye` (the cone around the view direction
/// through the corners of the image).
fn in_view(eye: &Eye, centre: DVec3, radius: f64) -> bool {
    let to = centre - eye.eye;
    let dist = to.length();
    if dist <= radius + eye.slack {
        return true;
    }
    let forward = (eye.target - eye.eye).normalize_or_zero();
    let (tan_x, tan_y) = half_tans(eye);
    let half_diag = (tan_x * tan_x + tan_y * tan_y).sqrt().atan();
    let angle = forward.dot(to / dist).clamp(-1.0, 1.0).acos();
    angle <= half_diag + ((radius + eye.slack) / dist).clamp(-1.0, 1.0).asin()
}

/// The eyes whose view holds an object with mesh bounds `[lo, hi]` placed by `model`.
pub fn seeing(lo: DVec3, hi: DVec3, model: DMat4, eyes: &[Eye]) -> Vec<Eye> {
    let (centre, radius, _) = placed(lo, hi, model);
    eyes.iter().filter(|e| in_view(e, centre, radius)).copied().collect()
}

/// What an object with mesh bounds `[lo, hi]` (object space), placed by `model`, needs
/// from `eyes` when baked into `relief_box`.
pub fn needs(lo: DVec3, hi: DVec3, relief_box: &ReliefBox, model: DMat4, eyes: &[Eye]) -> Needs {
    let inverse = model.inverse();
    // The smallest scale turns a scene-unit slack into the largest object-unit one.
    let (centre, radius, min_scale) = placed(lo, hi, model);
    let centre_obj = 0.5 * (lo + hi);
    let frames = relief_box.frames();
    let mut seen_by = [0usize; 6];
    let mut seeing: Vec<(f64, DVec3, Eye, bool)> = Vec::new();
    for e in eyes {
        if !in_view(e, centre, radius) {
            continue;
        }
        let local = inverse.transform_point3(e.eye);
        let slack = e.slack / min_scale.max(1e-300);
        for (k, frame) in frames.iter().enumerate() {
            // The eye moved by its slack toward the face's side.
            if frame.relief_may_show(local + frame.normal * slack) {
                seen_by[k] += 1;
            }
        }
        let d = ((local - local.clamp(lo, hi)).length() - slack).max(0.0);
        seeing.push((
            d * e.pixel_angle(),
            (local - centre_obj).normalize_or_zero(),
            *e,
            in_frame(e, centre),
        ));
    }
    let faces = Face::ALL.iter().zip(&seen_by).filter(|(_, &n)| n > 0).map(|(&f, _)| f).collect();
    seeing.sort_by(|a, b| a.0.total_cmp(&b.0));
    let nearest = seeing.first().map_or(f64::INFINITY, |s| s.0);
    let farthest = seeing.last().map_or(f64::INFINITY, |s| s.0);
    let longest = (hi - lo).max_element();
    // Measured where the object is largest among the eyes that frame its centre (an eye
    // that sees only an edge of it measures a few pixels); the bound above takes every eye.
    let framed: Vec<&(f64, DVec3, Eye, bool)> = match seeing.iter().filter(|s| s.3).count() {
        0 => seeing.iter().collect(),
        _ => seeing.iter().filter(|s| s.3).collect(),
    };
    let nearest_framed = framed.first().map_or(f64::INFINITY, |s| s.0);
    let mut critical: Vec<(DVec3, Eye)> = Vec::new();
    let cos_sep = CRITICAL_SEPARATION_DEG.to_radians().cos();
    for (dp, dir, e, _) in framed {
        if critical.len() >= CRITICAL_EYES || *dp > 1.25 * nearest_framed {
            break;
        }
        if critical.iter().all(|(d, _)| d.dot(*dir) < cos_sep) {
            critical.push((*dir, *e));
        }
    }
    Needs {
        eyes_seeing: seeing.len(),
        seen_by,
        faces,
        nearest,
        farthest,
        resolution_bound: resolution_bound(longest, nearest),
        critical: critical.into_iter().map(|(_, e)| e).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eye(at: DVec3) -> Eye {
        Eye {
            eye: at,
            target: DVec3::ZERO,
            fov_y_deg: 40.0,
            width: 256,
            height: 256,
            view: 0,
            slack: 0.0,
        }
    }

    #[test]
    fn the_bound_is_the_resolution_whose_texel_diagonal_spans_a_pixel_at_the_nearest_eye() {
        // L = 2, nearest eye 3 units off the box, 256 px over 40°.
        let p = eye(DVec3::ZERO).pixel_angle();
        let r = resolution_bound(2.0, 3.0 * p);
        let texel = 2.0 / (r - 1) as f64;
        assert!(std::f64::consts::SQRT_2 * texel <= 3.0 * p + 1e-12);
        let coarser = 2.0 / (r - 2) as f64;
        assert!(std::f64::consts::SQRT_2 * coarser > 3.0 * p);
        assert_eq!(resolution_bound(2.0, 0.0), u64::MAX);
    }

    #[test]
    fn candidates_run_down_the_ladder_from_the_bound() {
        assert_eq!(candidates(300, 2048), vec![384, 256, 192, 128, 96, 64, 48, 32, 24, 16]);
        assert_eq!(candidates(256, 2048)[0], 256);
        assert_eq!(candidates(u64::MAX, 1000)[..2], [1000, 768]);
        assert_eq!(candidates(5, 2048), vec![16]);
    }

    #[test]
    fn a_scene_seen_only_from_above_needs_no_bottom_face() {
        let (lo, hi) = (DVec3::splat(-1.0), DVec3::splat(1.0));
        let b = ReliefBox::fit(lo, hi, 64);
        let eyes: Vec<Eye> = (0..36)
            .map(|k| {
                let az = (k as f64 * 10.0).to_radians();
                eye(DVec3::new(4.0 * az.sin(), 3.0, 4.0 * az.cos()))
            })
            .collect();
        let n = needs(lo, hi, &b, DMat4::IDENTITY, &eyes);
        assert_eq!(n.eyes_seeing, 36);
        assert!(!n.faces.contains(&Face::NegY), "{:?}", n.faces);
        assert!(n.faces.contains(&Face::PosY));
        // From height 3 outside the box, each side face is in front of some eyes.
        assert_eq!(n.faces.len(), 5);
        // Moved below the box's bottom plane, the top face is no longer needed... and the
        // bottom face is; a translated object moves the question with it.
        let model = DMat4::from_translation(DVec3::new(0.0, 10.0, 0.0));
        let up: Vec<Eye> = eyes
            .iter()
            .map(|e| Eye {
                target: DVec3::new(0.0, 10.0, 0.0),
                ..*e
            })
            .collect();
        assert_eq!(needs(lo, hi, &b, model, &eyes).eyes_seeing, 0, "looking past it");
        let n = needs(lo, hi, &b, model, &up);
        assert!(n.faces.contains(&Face::NegY) && !n.faces.contains(&Face::PosY), "{:?}", n.faces);
        assert!(n.critical.len() >= 2 && n.critical.len() <= CRITICAL_EYES);
    }

    #[test]
    fn eyes_that_look_away_see_nothing() {
        let (lo, hi) = (DVec3::splat(-1.0), DVec3::splat(1.0));
        let b = ReliefBox::fit(lo, hi, 64);
        let mut e = eye(DVec3::new(0.0, 0.0, 10.0));
        e.target = DVec3::new(0.0, 0.0, 20.0);
        let n = needs(lo, hi, &b, DMat4::IDENTITY, &[e]);
        assert_eq!(n.eyes_seeing, 0);
        assert!(n.faces.is_empty());
        e.target = DVec3::ZERO;
        assert_eq!(needs(lo, hi, &b, DMat4::IDENTITY, &[e]).eyes_seeing, 1);
    }

    #[test]
    fn the_measured_eyes_frame_the_object() {
        let (lo, hi) = (DVec3::splat(-1.0), DVec3::splat(1.0));
        let b = ReliefBox::fit(lo, hi, 64);
        // Near, but looking past the object so that only its edge is in the image; farther,
        // looking at it.
        let mut edge = eye(DVec3::new(0.0, 0.0, 3.0));
        edge.target = DVec3::new(2.0, 0.0, 0.0);
        let framed = eye(DVec3::new(0.0, 0.0, 6.0));
        let n = needs(lo, hi, &b, DMat4::IDENTITY, &[edge, framed]);
        assert_eq!(n.eyes_seeing, 2);
        assert_eq!(n.critical, vec![framed]);
        // The bound still comes from the nearest eye.
        assert_eq!(n.resolution_bound, resolution_bound(2.0, 2.0 * edge.pixel_angle()));
    }

    #[test]
    fn a_nearer_eye_needs_a_finer_bake_and_scale_does_not_change_it() {
        let (lo, hi) = (DVec3::splat(-1.0), DVec3::splat(1.0));
        let b = ReliefBox::fit(lo, hi, 64);
        let far = needs(lo, hi, &b, DMat4::IDENTITY, &[eye(DVec3::new(0.0, 0.0, 9.0))]);
        let near = needs(lo, hi, &b, DMat4::IDENTITY, &[eye(DVec3::new(0.0, 0.0, 3.0))]);
        assert!(
            near.resolution_bound > 3 * far.resolution_bound,
            "{} {}",
            near.resolution_bound,
            far.resolution_bound
        );
        // The same view of the object scaled by 2 and seen from twice as far.
        let model = DMat4::from_scale(DVec3::splat(2.0));
        let scaled = needs(lo, hi, &b, model, &[eye(DVec3::new(0.0, 0.0, 6.0))]);
        assert_eq!(scaled.resolution_bound, near.resolution_bound);
    }
}
