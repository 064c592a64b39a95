//! Choosing a face's level of detail per frame ([`Lod`]).
//!
//! The asset stores, per face and layer, levels whose texels are `2^k` bake texels
//! (relief-core's `mip.rs` makes them; docs/format.md, "Levels"). A texel of level `k`, as
//! large as `2^k · t` in object space, seen from distance `d` with a camera whose pixels
//! subtend `p` radians (`p = 2·tan(fov_y / 2) / H` for an H-pixel-high raster) spans about
//! `2^k · t / (d · p)` pixels. [`Lod::Auto`] takes the coarsest level whose texels' diagonal
//! still spans at most one pixel at the point of the object's box nearest the eye (so
//! nowhere on the object is a texel wider than `1/√2` pixel, up to the `1 / cos²` growth off
//! the view axis): `k = floor(log2(d · p / (√2 · t)) + bias)`, clamped to the levels the
//! face has. The warp's cost then follows the object's size on screen instead of the bake
//! resolution. (The eval chose the diagonal: with texels up to a whole pixel wide the error
//! over the common pixels rose by 0.8 dB in far views; with the diagonal, by 0.1 dB.)
//!
//! This file owns the rule; the renderer (`relief_gpu.rs`) applies it per face and frame.

use glam::DVec3;
use serde::Serialize;

/// How each relief face's level of detail is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Lod {
    /// The coarsest level whose texels' diagonal spans at most one pixel, plus `bias`
    /// levels (negative: finer, positive: coarser; fractional biases shift the switch
    /// distance).
    Auto { bias: f64 },
    /// This level for every face (clamped to the levels a face has); 0 is the bake's own.
    Level(u32),
}

impl Default for Lod {
    fn default() -> Lod {
        Lod::Auto { bias: 0.0 }
    }
}

impl Lod {
    /// The level to draw for a face with `levels` levels, of an object whose box is
    /// `[lo, hi]` with bake texels `texel` (object space), seen from `eye` (object space) by
    /// a camera whose pixels subtend `pixel_angle` radians.
    pub fn pick(self, levels: u32, lo: DVec3, hi: DVec3, texel: f64, eye: DVec3, pixel_angle: f64) -> u32 {
        let top = levels.saturating_sub(1);
        match self {
            Lod::Level(k) => k.min(top),
            Lod::Auto { bias } => {
                let d = (eye - eye.clamp(lo, hi)).length();
                let ratio = d * pixel_angle / (std::f64::consts::SQRT_2 * texel);
                if !(ratio > 0.0 && ratio.is_finite() && bias.is_finite()) {
                    return 0;
                }
                let k = (ratio.log2() + bias).floor();
                if k <= 0.0 {
                    0
                } else {
                    (k as u32).min(top)
                }
            }
        }
    }

    /// Parse `auto` or a level number (the `--lod` argument) with its bias (`--lod-bias`,
    /// which only auto takes).
    pub fn parse(s: &str, bias: f64) -> Result<Lod, String> {
        if s == "auto" {
            if !bias.is_finite() {
                return Err(format!("the LOD bias must be finite, not {bias}"));
            }
            return Ok(Lod::Auto { bias });
        }
        let level = s
            .parse::<u32>()
            .map_err(|_| format!("`{s}` is not a level of detail (expected auto or a level number 0, 1, 2, …)"))?;
        if bias != 0.0 {
            return Err(format!("a bias ({bias}) applies to auto only, not to level {level}"));
        }
        Ok(Lod::Level(level))
    }
}

/// The angle one pixel of an `height`-pixel raster subtends at the centre of a camera with
/// vertical field of view `fov_y_deg`.
pub fn pixel_angle(fov_y_deg: f64, height: u32) -> f64 {
    relief_core::pixel_angle(fov_y_deg, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_picks_the_level_whose_texel_diagonal_spans_at_most_a_pixel() {
        let (lo, hi) = (DVec3::splat(-1.0), DVec3::splat(1.0));
        let texel = 2.0 / 512.0;
        let p = pixel_angle(40.0, 512);
        let lod = Lod::default();
        // At a distance where a bake texel's diagonal spans exactly 1/2^k pixels, level k;
        // just nearer, level k − 1 (its texels' diagonal would span more than a pixel).
        let diagonal = std::f64::consts::SQRT_2 * texel;
        for k in 0..6u32 {
            let d = diagonal * (1u32 << k) as f64 / p;
            let eye = DVec3::new(0.0, 0.0, 1.0 + d * 1.0001);
            assert_eq!(lod.pick(7, lo, hi, texel, eye, p), k, "k = {k}");
            let eye = DVec3::new(0.0, 0.0, 1.0 + d * 0.9999);
            assert_eq!(lod.pick(7, lo, hi, texel, eye, p), k.saturating_sub(1), "k = {k}");
            // Checked independently: the level-k texel seen from there spans ≤ 1/√2 pixel.
            let span = texel * (1u32 << k) as f64 / (d * 1.0001 * p);
            assert!(span <= 0.5f64.sqrt());
        }
        // Clamped to the levels there are; inside the box, the base.
        assert_eq!(lod.pick(3, lo, hi, texel, DVec3::new(0.0, 0.0, 1e6), p), 2);
        assert_eq!(lod.pick(7, lo, hi, texel, DVec3::ZERO, p), 0);
        // A bias of one level doubles the switch distances.
        let d = diagonal * 4.0 / p;
        let eye = DVec3::new(0.0, 0.0, 1.0 + d * 1.0001);
        assert_eq!(Lod::Auto { bias: 1.0 }.pick(7, lo, hi, texel, eye, p), 3);
        assert_eq!(Lod::Auto { bias: -1.0 }.pick(7, lo, hi, texel, eye, p), 1);
        assert_eq!(Lod::Level(9).pick(7, lo, hi, texel, eye, p), 6);
    }

    #[test]
    fn lod_arguments_parse_or_say_why_not() {
        assert_eq!(Lod::parse("auto", 0.5).unwrap(), Lod::Auto { bias: 0.5 });
        assert_eq!(Lod::parse("2", 0.0).unwrap(), Lod::Level(2));
        assert!(Lod::parse("-1", 0.0).unwrap_err().contains("not a level"));
        assert!(Lod::parse("auto", f64::NAN).unwrap_err().contains("finite"));
        assert!(Lod::parse("1", 1.0).unwrap_err().contains("auto only"));
    }
}
