//! Materials and base-colour textures.

use std::sync::Arc;

use glam::{Vec2, Vec4};
use relief_core::{linear_to_srgb, srgb_to_linear};

/// Texture wrap mode (glTF sampler wrapS / wrapT).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    #[default]
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

/// A decoded base-colour texture in *linear* RGBA (decoded from sRGB at load time).
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Row-major, row 0 at the top.
    pub texels: Vec<Vec4>,
    /// Where it came from, for reports.
    pub source: String,
}

/// How a material's alpha (factor × texture × vertex colour) decides where its surface is.
/// The baker and the mesh renderer apply the same rule (docs/format.md, "Alpha"): a surface
/// point exists where its alpha reaches [`AlphaMode::cutoff`], and is opaque there; below it,
/// rays and fragments pass through as if the triangle were not there.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored: every point of the surface exists.
    #[default]
    Opaque,
    /// glTF `MASK`: the surface exists where alpha ≥ the cutoff.
    Mask { cutoff: f32 },
    /// glTF `BLEND` (and OBJ `d` < 1): a relief holds one opaque surface per texel and layer,
    /// so a blended surface is kept where it is at least half opaque, as a mask at 0.5.
    Blend,
}

impl AlphaMode {
    /// Cutoff used for blended materials.
    pub const BLEND_CUTOFF: f32 = 0.5;

    /// The alpha below which a surface point does not exist; `None` for opaque materials.
    pub fn cutoff(self) -> Option<f32> {
        match self {
            AlphaMode::Opaque => None,
            AlphaMode::Mask { cutoff } => Some(cutoff),
            AlphaMode::Blend => Some(Self::BLEND_CUTOFF),
        }
    }
}

/// A material: base colour factor (linear) times an optional texture (sRGB-decoded).
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    /// Linear RGBA factor.
    pub base_color_factor: Vec4,
    pub base_color_texture: Option<Arc<Texture>>,
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
    pub alpha_mode: AlphaMode,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color_factor: Vec4::ONE,
            base_color_texture: None,
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            alpha_mode: AlphaMode::Opaque,
        }
    }
}

impl Material {
    /// Linear base colour at `uv` (image convention: (0, 0) is the top-left corner of the
    /// texture): factor × bilinear texture sample with this material's wrap modes.
    pub fn base_color(&self, uv: Vec2) -> Vec4 {
        match &self.base_color_texture {
            Some(t) => self.base_color_factor * t.sample_bilinear(uv, self.wrap_s, self.wrap_t),
            None => self.base_color_factor,
        }
    }

    /// Whether the surface exists at a point with base colour `base` (from
    /// [`base_color`](Self::base_color)) and vertex-colour alpha `vertex_alpha`.
    pub fn is_solid(&self, base: Vec4, vertex_alpha: f32) -> bool {
        self.alpha_mode.cutoff().is_none_or(|c| base.w * vertex_alpha >= c)
    }
}

fn wrap_index(i: i64, n: u32, mode: Wrap) -> u32 {
    let n = n as i64;
    match mode {
        Wrap::Repeat => i.rem_euclid(n) as u32,
        Wrap::ClampToEdge => i.clamp(0, n - 1) as u32,
        Wrap::MirroredRepeat => {
            let p = i.rem_euclid(2 * n);
            (if p < n { p } else { 2 * n - 1 - p }) as u32
        }
    }
}

impl Texture {
    /// Build from 8-bit sRGB RGBA texels.
    pub fn from_srgb8(width: u32, height: u32, rgba: &[u8], source: impl Into<String>) -> Texture {
        // One `powf` per possible byte value instead of three per texel.
        let lut: [f32; 256] = std::array::from_fn(|c| srgb_to_linear(c as u8));
        let texels = rgba
            .chunks_exact(4)
            .map(|p| Vec4::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize], p[3] as f32 / 255.0))
            .collect();
        Texture {
            width,
            height,
            texels,
            source: source.into(),
        }
    }

    /// The texels back as 8-bit sRGB RGBA (alpha linear), the inverse of
    /// [`from_srgb8`](Self::from_srgb8) up to rounding: for a GPU upload or a PNG.
    pub fn to_srgb8(&self) -> Vec<[u8; 4]> {
        self.texels
            .iter()
            .map(|c| {
                [
                    linear_to_srgb(c.x),
                    linear_to_srgb(c.y),
                    linear_to_srgb(c.z),
                    (c.w.clamp(0.0, 1.0) * 255.0).round() as u8,
                ]
            })
            .collect()
    }

    pub fn texel(&self, x: u32, y: u32) -> Vec4 {
        self.texels[y as usize * self.width as usize + x as usize]
    }

    /// Bilinear sample; texel centres at (i + 0.5) / width. Non-finite UVs give texel (0, 0).
    pub fn sample_bilinear(&self, uv: Vec2, wrap_s: Wrap, wrap_t: Wrap) -> Vec4 {
        if self.width == 0 || self.height == 0 {
            return Vec4::ONE;
        }
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        let x = uv.x as f64 * self.width as f64 - 0.5;
        let y = uv.y as f64 * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let xs = [wrap_index(x0, self.width, wrap_s), wrap_index(x0 + 1, self.width, wrap_s)];
        let ys = [wrap_index(y0, self.height, wrap_t), wrap_index(y0 + 1, self.height, wrap_t)];
        let top = self.texel(xs[0], ys[0]).lerp(self.texel(xs[1], ys[0]), fx);
        let bottom = self.texel(xs[0], ys[1]).lerp(self.texel(xs[1], ys[1]), fx);
        top.lerp(bottom, fy)
    }

    /// Load an image file (PNG or JPEG) as an sRGB base-colour texture.
    pub fn load(path: &std::path::Path) -> Result<Texture, String> {
        let img = image::ImageReader::open(path)
            .map_err(|e| e.to_string())?
            .with_guessed_format()
            .map_err(|e| e.to_string())?
            .decode()
            .map_err(|e| e.to_string())?
            .to_rgba8();
        Ok(Texture::from_srgb8(
            img.width(),
            img.height(),
            img.as_raw(),
            path.display().to_string(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb8_round_trips_every_byte() {
        let rgba: Vec<u8> = (0..=255u8).flat_map(|b| [b, 255 - b, b / 2, b]).collect();
        let t = Texture::from_srgb8(256, 1, &rgba, "test");
        assert_eq!(t.to_srgb8().into_iter().flatten().collect::<Vec<u8>>(), rgba);
    }

    #[test]
    fn wrap_modes() {
        assert_eq!(wrap_index(-1, 4, Wrap::Repeat), 3);
        assert_eq!(wrap_index(5, 4, Wrap::Repeat), 1);
        assert_eq!(wrap_index(-1, 4, Wrap::ClampToEdge), 0);
        assert_eq!(wrap_index(9, 4, Wrap::ClampToEdge), 3);
        assert_eq!(wrap_index(4, 4, Wrap::MirroredRepeat), 3);
        assert_eq!(wrap_index(-1, 4, Wrap::MirroredRepeat), 0);
    }

    #[test]
    fn bilinear_hits_texel_centres() {
        let t = Texture {
            width: 2,
            height: 1,
            texels: vec![Vec4::ZERO, Vec4::ONE],
            source: String::new(),
        };
        assert_eq!(
            t.sample_bilinear(Vec2::new(0.25, 0.5), Wrap::ClampToEdge, Wrap::ClampToEdge),
            Vec4::ZERO
        );
        assert_eq!(
            t.sample_bilinear(Vec2::new(0.75, 0.5), Wrap::ClampToEdge, Wrap::ClampToEdge),
            Vec4::ONE
        );
        assert!((t.sample_bilinear(Vec2::new(0.5, 0.5), Wrap::ClampToEdge, Wrap::ClampToEdge).x - 0.5).abs() < 1e-6);
    }
}
