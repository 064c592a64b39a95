//! The eyes a scene is seen from: view regions and camera paths sampled into cameras.
//!
//! A region is sampled on a grid of at most [`REGION_STEP_DEG`] in azimuth and elevation at
//! its nearest, middle and farthest distance; a camera path at [`PATH_SAMPLES`] points per
//! segment between keyframes. Each eye carries its `slack`: how far a true eye of the region
//! or path may lie from the nearest sample, so that tests on the samples can be made
//! conservative (`needs`). What an eye needs of an object is `needs`' job.

use glam::DVec3;
use relief_core::{orbit_direction, pixel_angle};

use crate::file::Scene;

/// The largest angular step between region samples, degrees.
pub const REGION_STEP_DEG: f64 = 1.0;
/// Samples per segment of a camera path (both keyframes included).
pub const PATH_SAMPLES: usize = 33;

/// One sampled camera: looking from `eye` at `target`, +y up (as `Camera::look_at`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eye {
    pub eye: DVec3,
    pub target: DVec3,
    pub fov_y_deg: f64,
    pub width: u32,
    pub height: u32,
    /// The region or keyframe path it samples: an index into [`view_names`].
    pub view: usize,
    /// How far (scene units) a true eye may be from this sample.
    pub slack: f64,
}

impl Eye {
    /// The angle one output pixel spans at the centre of the view, radians (as the
    /// renderer's level of detail measures it).
    pub fn pixel_angle(&self) -> f64 {
        pixel_angle(self.fov_y_deg, self.height)
    }
}

/// Names of the scene's views in [`Eye::view`] order: the regions, then the camera path.
pub fn view_names(scene: &Scene) -> Vec<String> {
    let mut names: Vec<String> = scene.regions.iter().map(|r| r.name.clone()).collect();
    if !scene.keyframes.is_empty() {
        names.push(format!("camera path ({} keyframes)", scene.keyframes.len()));
    }
    names
}

/// Every sampled eye of the scene, regions at [`REGION_STEP_DEG`].
pub fn sample(scene: &Scene) -> Vec<Eye> {
    sample_every(scene, REGION_STEP_DEG)
}

/// The scene's eyes with regions sampled at most `step_deg` apart (a coarse set for
/// measuring, as `relief eval --scene` does).
pub fn sample_every(scene: &Scene, step_deg: f64) -> Vec<Eye> {
    let mut eyes = Vec::new();
    for (vi, r) in scene.regions.iter().enumerate() {
        let steps = |range: [f64; 2]| ((range[1] - range[0]) / step_deg).ceil().max(0.0) as usize;
        let (na, ne) = (steps(r.azimuth_deg), steps(r.elevation_deg));
        let at = |range: [f64; 2], n: usize, k: usize| {
            if n == 0 {
                range[0]
            } else {
                range[0] + (range[1] - range[0]) * k as f64 / n as f64
            }
        };
        let step_a = if na == 0 {
            0.0
        } else {
            (r.azimuth_deg[1] - r.azimuth_deg[0]) / na as f64
        };
        let step_e = if ne == 0 {
            0.0
        } else {
            (r.elevation_deg[1] - r.elevation_deg[0]) / ne as f64
        };
        // Half the grid's diagonal, as an angle; the distances are sampled at their ends,
        // where the linear tests of `needs` are extreme.
        let half_diag = 0.5 * (step_a * step_a + step_e * step_e).sqrt();
        let target = DVec3::from(r.target);
        let [d0, d1] = r.distance;
        let slack = d1 * half_diag.to_radians();
        for ie in 0..=ne {
            let el = at(r.elevation_deg, ne, ie);
            // At the poles every azimuth is the same eye.
            let pole = el.abs() >= 90.0 - 1e-9;
            for ia in 0..=if pole { 0 } else { na } {
                let dir = orbit_direction(at(r.azimuth_deg, na, ia), el);
                for d in [d0, 0.5 * (d0 + d1), d1] {
                    eyes.push(Eye {
                        eye: target + d * dir,
                        target,
                        fov_y_deg: r.fov_deg,
                        width: r.size[0],
                        height: r.size[1],
                        view: vi,
                        slack,
                    });
                    if d1 == d0 {
                        break;
                    }
                }
            }
        }
    }
    let path = scene.regions.len();
    match scene.keyframes.as_slice() {
        [] => {}
        [only] => eyes.push(Eye {
            eye: DVec3::from(only.eye),
            target: DVec3::from(only.target),
            fov_y_deg: only.fov_deg,
            width: only.size[0],
            height: only.size[1],
            view: path,
            slack: 0.0,
        }),
        keys => {
            for pair in keys.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let (ea, eb) = (DVec3::from(a.eye), DVec3::from(b.eye));
                let (ta, tb) = (DVec3::from(a.target), DVec3::from(b.target));
                let slack = 0.5 * ea.distance(eb) / (PATH_SAMPLES - 1) as f64;
                for k in 0..PATH_SAMPLES {
                    let t = k as f64 / (PATH_SAMPLES - 1) as f64;
                    // The finer of the two keyframes' pixels along the whole segment.
                    let (wa, ha) = (a.size[0], a.size[1]);
                    let (wb, hb) = (b.size[0], b.size[1]);
                    let (fov, w, h) = if pixel_angle(a.fov_deg, ha) <= pixel_angle(b.fov_deg, hb) {
                        (a.fov_deg, wa, ha)
                    } else {
                        (b.fov_deg, wb, hb)
                    };
                    eyes.push(Eye {
                        eye: ea.lerp(eb, t),
                        target: ta.lerp(tb, t),
                        fov_y_deg: fov,
                        width: w,
                        height: h,
                        view: path,
                        slack,
                    });
                }
            }
        }
    }
    eyes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::file::parse;
    use std::path::Path;

    fn scene(views: &str) -> Scene {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let text = format!("[target]\npsnr_db = 30\n[[object]]\nname = \"m\"\nmodel = \"m.obj\"\n{views}");
        let mut s = parse(&dir.path().join("s.toml"), &text).unwrap();
        s.dir = Path::new("/nowhere").into();
        s
    }

    #[test]
    fn a_region_is_sampled_over_its_whole_range_at_three_distances() {
        let s = scene("[[view]]\nazimuth_deg = [0, 90]\nelevation_deg = [10, 20]\ndistance = [2, 4]\nsize = [100, 50]\nfov_deg = 40\n");
        let eyes = sample(&s);
        assert_eq!(eyes.len(), 91 * 11 * 3);
        let d: Vec<f64> = eyes.iter().map(|e| e.eye.length()).collect();
        assert!(d.iter().all(|&d| (2.0 - 1e-9..=4.0 + 1e-9).contains(&d)));
        let el: Vec<f64> = eyes.iter().map(|e| (e.eye.y / e.eye.length()).asin().to_degrees()).collect();
        assert!((el.iter().cloned().fold(f64::MAX, f64::min) - 10.0).abs() < 1e-9);
        assert!((el.iter().cloned().fold(f64::MIN, f64::max) - 20.0).abs() < 1e-9);
        // Azimuth 90° is +x.
        assert!(eyes
            .iter()
            .any(|e| (e.eye.normalize() - orbit_direction(90.0, 20.0)).length() < 1e-12));
        assert!(eyes.iter().all(|e| e.slack > 0.0 && e.slack < 4.0 * 0.02));
        assert!((eyes[0].pixel_angle() - 2.0 * 20f64.to_radians().tan() / 50.0).abs() < 1e-15);
    }

    #[test]
    fn a_camera_path_runs_through_its_keyframes() {
        let s = scene(
            "[[camera]]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nsize = [64, 64]\nfov_deg = 30\n\
             [[camera]]\neye = [5, 0, 0]\ntarget = [0, 1, 0]\nsize = [128, 128]\nfov_deg = 30\n",
        );
        let eyes = sample(&s);
        assert_eq!(eyes.len(), PATH_SAMPLES);
        assert_eq!(eyes[0].eye, DVec3::new(0.0, 0.0, 5.0));
        assert_eq!(eyes[PATH_SAMPLES - 1].eye, DVec3::new(5.0, 0.0, 0.0));
        assert_eq!(eyes[PATH_SAMPLES - 1].target, DVec3::Y);
        // The finer pixels of the two keyframes hold along the segment.
        assert!(eyes.iter().all(|e| e.height == 128));
    }
}
