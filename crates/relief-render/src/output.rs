//! Writing renders: PNG (sRGB, alpha = coverage) and the G-buffer as OpenEXR.

use std::path::Path;

use crate::error::{RenderError, Result};

/// Write an RGBA image as PNG.
pub fn write_png(path: &Path, img: &image::RgbaImage) -> Result<()> {
    img.save_with_format(path, image::ImageFormat::Png).map_err(|e| RenderError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Write the G-buffer as a float OpenEXR: R, G, B = world-space unit normal, A = eye depth
/// (distance along the view axis, object units); all zero where nothing was drawn.
pub fn write_gbuffer_exr(path: &Path, width: u32, height: u32, texels: &[[f32; 4]]) -> Result<()> {
    use exr::prelude::*;
    let w = width as usize;
    write_rgba_file(path, w, height as usize, |x, y| {
        let t = texels[y * w + x];
        (t[0], t[1], t[2], t[3])
    })
    .map_err(|e| RenderError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
