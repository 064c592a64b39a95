//! The viewing conventions the renderer's level of detail and the scene pipeline's rules
//! must share: orbit angles, and the angle one output pixel spans.
//!
//! Orbit angles (docs/render.md): the azimuth is measured in the xz-plane from +z toward
//! +x, the elevation up from the xz-plane. Cameras themselves live in relief-render.

use glam::DVec3;

/// Unit direction from the target toward the eye for orbit angles in degrees.
pub fn orbit_direction(azimuth_deg: f64, elevation_deg: f64) -> DVec3 {
    let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    DVec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos())
}

/// The angle (radians) one pixel of a `height`-pixel raster subtends at the centre of a
/// camera with vertical field of view `fov_y_deg`.
pub fn pixel_angle(fov_y_deg: f64, height: u32) -> f64 {
    2.0 * (0.5 * fov_y_deg).to_radians().tan() / height.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orbit_angles_and_pixel_angles_follow_the_convention() {
        assert!((orbit_direction(0.0, 0.0) - DVec3::Z).length() < 1e-15);
        assert!((orbit_direction(90.0, 0.0) - DVec3::X).length() < 1e-15);
        assert!((orbit_direction(0.0, 90.0) - DVec3::Y).length() < 1e-15);
        // 90° over 2 pixels: each spans tan(45°) = 1 of the image plane at distance 1.
        assert!((pixel_angle(90.0, 2) - 1.0).abs() < 1e-15);
    }
}
