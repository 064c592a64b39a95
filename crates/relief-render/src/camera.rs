//! The camera: right-handed, +Y up, looking down −Z in view space, depth 0 (near) to 1 (far).
//!
//! Orbit angles (docs/render.md): the azimuth is measured in the xz-plane from +z toward +x,
//! the elevation up from the xz-plane; the eye is `target + distance·(cos el·sin az,
//! sin el, cos el·cos az)`. The default target is the box centre and the default distance
//! frames the box's bounding sphere in the field of view.
//!
//! Everything here is f64: a scene 10⁷ units from its origin has an eye there too, and f32
//! would round both to whole units. The renderer draws camera-relative: it subtracts the
//! eye from every model matrix in f64 ([`Camera::relative`]) and hands the GPU only the
//! view's rotation ([`Camera::rotation`]), so nothing large ever becomes f32.

use glam::{DMat4, DVec3, DVec4};
use serde::Serialize;

/// A perspective camera.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Camera {
    pub eye: DVec3,
    pub target: DVec3,
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f64,
    pub near: f64,
    pub far: f64,
}

/// A bounding sphere of the scene, used to place the clip planes and frame the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub centre: DVec3,
    pub radius: f64,
}

impl Bounds {
    pub fn from_box(min: DVec3, max: DVec3) -> Bounds {
        Bounds {
            centre: 0.5 * (min + max),
            // A point still has a radius, relative to its distance from the origin.
            radius: (0.5 * (max - min).length())
                .max(1e-9 * min.abs().max(max.abs()).max_element())
                .max(1e-300),
        }
    }

    /// The bounds of the box `[lo, hi]` (object space) placed by `model`: the sphere
    /// around its eight transformed corners' axis-aligned box.
    pub fn of_box(model: &DMat4, lo: DVec3, hi: DVec3) -> Bounds {
        let (mut wlo, mut whi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for i in 0..8 {
            let c = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let p = model.transform_point3(c);
            wlo = wlo.min(p);
            whi = whi.max(p);
        }
        Bounds::from_box(wlo, whi)
    }

    pub fn union(self, o: Bounds) -> Bounds {
        let d = o.centre - self.centre;
        let len = d.length();
        if len + o.radius <= self.radius {
            return self;
        }
        if len + self.radius <= o.radius {
            return o;
        }
        let radius = 0.5 * (len + self.radius + o.radius);
        let centre = self.centre + d * ((radius - self.radius) / len.max(1e-30));
        Bounds { centre, radius }
    }
}

/// Unit direction from the target toward the eye for orbit angles in degrees.
pub fn orbit_direction(azimuth_deg: f64, elevation_deg: f64) -> DVec3 {
    relief_core::orbit_direction(azimuth_deg, elevation_deg)
}

impl Camera {
    /// A camera at `eye` looking at `target`, clip planes fitted to `bounds`.
    pub fn look_at(eye: DVec3, target: DVec3, fov_y_deg: f64, bounds: Bounds) -> Camera {
        let dir = (target - eye).normalize_or(DVec3::NEG_Z);
        // +Y up unless looking (almost) straight up or down.
        let up = if dir.y.abs() > 0.999 {
            DVec3::new(0.0, 0.0, -dir.y.signum())
        } else {
            DVec3::Y
        };
        let mut c = Camera {
            eye,
            target,
            up,
            fov_y_deg,
            near: 0.01,
            far: 100.0,
        };
        c.fit_clip(bounds);
        c
    }

    /// An orbit camera around `target`; `distance` defaults to framing `bounds` for the
    /// field of view and aspect ratio (the narrower of the two angles).
    pub fn orbit(
        target: DVec3,
        azimuth_deg: f64,
        elevation_deg: f64,
        distance: Option<f64>,
        fov_y_deg: f64,
        aspect: f64,
        bounds: Bounds,
    ) -> Camera {
        let distance = distance.unwrap_or_else(|| framing_distance(bounds.radius + (bounds.centre - target).length(), fov_y_deg, aspect));
        Camera::look_at(
            target + distance * orbit_direction(azimuth_deg, elevation_deg),
            target,
            fov_y_deg,
            bounds,
        )
    }

    /// Near and far planes that enclose `bounds` (with a margin), the near plane kept
    /// positive when the eye is inside them. The planes cut view-space depth, not distance:
    /// a sphere off the view axis lies nearer along the axis than its distance says.
    pub fn fit_clip(&mut self, bounds: Bounds) {
        let forward = (self.target - self.eye).normalize_or(DVec3::NEG_Z);
        let z = (bounds.centre - self.eye).dot(forward);
        let r = bounds.radius * 1.05;
        // Relative floors only: a model 10⁻⁴ units across has clip planes that small.
        self.far = (z + r).max(r * 1e-3);
        self.near = (z - r).max(self.far * 1e-4);
    }

    /// World to view: right-handed, looking down −Z.
    pub fn view(&self) -> DMat4 {
        self.rotation() * DMat4::from_translation(-self.eye)
    }

    /// The view's rotation alone: world directions to view directions, the eye at the
    /// origin. With [`relative`](Self::relative) models, what the GPU gets as its view.
    pub fn rotation(&self) -> DMat4 {
        let f = (self.target - self.eye).normalize();
        let s = f.cross(self.up).normalize();
        let u = s.cross(f);
        DMat4::from_cols(
            DVec4::new(s.x, u.x, -f.x, 0.0),
            DVec4::new(s.y, u.y, -f.y, 0.0),
            DVec4::new(s.z, u.z, -f.z, 0.0),
            DVec4::W,
        )
    }

    /// A model matrix (object to world) made eye-relative (object to world minus the eye),
    /// in f64: the matrix the GPU gets in f32, whose translation is small near the eye.
    pub fn relative(&self, model: &DMat4) -> DMat4 {
        DMat4::from_translation(-self.eye) * *model
    }

    /// Perspective projection to wgpu's clip space (depth 0 to 1).
    pub fn projection(&self, aspect: f64) -> DMat4 {
        let f = 1.0 / (0.5 * self.fov_y_deg.to_radians()).tan();
        let r = self.far / (self.near - self.far);
        DMat4::from_cols(
            DVec4::new(f / aspect, 0.0, 0.0, 0.0),
            DVec4::new(0.0, f, 0.0, 0.0),
            DVec4::new(0.0, 0.0, r, -1.0),
            DVec4::new(0.0, 0.0, r * self.near, 0.0),
        )
    }
}

/// Distance at which a sphere of `radius` fills the narrower field of view.
pub fn framing_distance(radius: f64, fov_y_deg: f64, aspect: f64) -> f64 {
    let half_v = 0.5 * fov_y_deg.to_radians();
    let half_h = (half_v.tan() * aspect).atan();
    let half = half_v.min(half_h).max(1e-3);
    radius / half.sin() * 1.02
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orbit_convention() {
        assert!((orbit_direction(0.0, 0.0) - DVec3::Z).length() < 1e-12);
        assert!((orbit_direction(90.0, 0.0) - DVec3::X).length() < 1e-6);
        assert!((orbit_direction(0.0, 90.0) - DVec3::Y).length() < 1e-6);
    }

    #[test]
    fn framing_puts_the_sphere_inside_the_frustum() {
        let b = Bounds {
            centre: DVec3::ONE,
            radius: 2.0,
        };
        let c = Camera::orbit(b.centre, 30.0, 20.0, None, 45.0, 1.0, b);
        let vp = c.projection(1.0) * c.view();
        for p in [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X, -DVec3::Y, -DVec3::Z] {
            let q = vp.project_point3(b.centre + 2.0 * p);
            assert!(q.x.abs() <= 1.0 && q.y.abs() <= 1.0 && (0.0..=1.0).contains(&q.z), "{q:?}");
        }
        // A sphere off the view axis (near the image's edge) lies within the clip planes too:
        // its nearest point along the axis is nearer than its distance minus its radius.
        let mut off = Camera::look_at(DVec3::new(0.0, 0.0, 10.0), DVec3::new(4.0, 0.0, 0.0), 60.0, b);
        off.fit_clip(Bounds {
            centre: DVec3::ZERO,
            radius: 1.0,
        });
        let vp = off.projection(1.0) * off.view();
        for p in [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X, -DVec3::Y, -DVec3::Z] {
            let q = vp.project_point3(p);
            assert!((0.0..=1.0).contains(&q.z), "{p} at clip depth {}", q.z);
        }
        // Looking straight down does not degenerate.
        let c = Camera::orbit(b.centre, 0.0, 90.0, None, 45.0, 1.0, b);
        assert!(c.view().is_finite());
    }
}
