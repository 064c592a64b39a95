//! One face's relief texture: colour with coverage, tangent-space normal and depth.

/// The baked image of one face, row-major with row 0 at the top (v = 0).
///
/// * `color`: RGBA8, RGB sRGB-encoded, A = coverage (fraction of sub-samples that hit).
/// * `normal_depth`: tangent-space unit normal (x, y, z) and normalised depth `s` in [0, 1].
///   Empty texels (coverage 0) hold a dilated normal (or (0, 0, 1)) and depth 1.
#[derive(Clone, Debug, PartialEq)]
pub struct ReliefTexture {
    pub width: u32,
    pub height: u32,
    pub color: Vec<[u8; 4]>,
    pub normal_depth: Vec<[f32; 4]>,
}

impl ReliefTexture {
    /// An empty texture: nothing covered, flat normals, depth 1.
    pub fn empty(width: u32, height: u32) -> ReliefTexture {
        let n = width as usize * height as usize;
        ReliefTexture {
            width,
            height,
            color: vec![[0, 0, 0, 0]; n],
            normal_depth: vec![[0.0, 0.0, 1.0, 1.0]; n],
        }
    }

    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    #[inline]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// Texels with any coverage.
    pub fn covered_texels(&self) -> usize {
        self.color.iter().filter(|c| c[3] > 0).count()
    }

    /// Fraction of the face's area covered: the mean of the coverage channel.
    pub fn coverage(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        self.color.iter().map(|c| c[3] as f64 / 255.0).sum::<f64>() / self.len() as f64
    }

    /// Texture memory in bytes (colour + normal-depth as stored in memory).
    pub fn byte_size(&self) -> usize {
        self.len() * (4 + 16)
    }
}
