//! The sRGB transfer function, used wherever 8-bit colour is averaged or shaded in linear
//! light (the bake, the mip pyramid, the mesh importer, the renderer's read-back).

/// sRGB-encoded 8-bit value to linear.
pub fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear value in [0, 1] to 8-bit sRGB (rounded; clamped; non-finite → 0).
pub fn linear_to_srgb(c: f32) -> u8 {
    let c = if c.is_finite() { c.clamp(0.0, 1.0) } else { 0.0 };
    let s = if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip() {
        for c in 0..=255u8 {
            assert_eq!(linear_to_srgb(srgb_to_linear(c)), c);
        }
    }

    #[test]
    fn srgb_matches_the_standard_at_known_points() {
        // 50 % linear grey is sRGB 188 (0.7354 × 255 = 187.5, rounded up).
        assert_eq!(linear_to_srgb(0.5), 188);
        assert!((srgb_to_linear(128) - 0.2158605).abs() < 1e-6);
        assert_eq!(linear_to_srgb(f32::NAN), 0);
    }
}
