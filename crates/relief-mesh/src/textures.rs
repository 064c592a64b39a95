//! Reading base-colour image files, once per file.
//!
//! Several materials often share one image (the spider's legs, or a glTF texture atlas).
//! The cache decodes each file once and hands out shared [`Arc`]s.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::{MeshError, Result, Texture};

/// Decode a PNG or JPEG file as an sRGB base-colour texture. The error names the file:
/// it is `Io` when the file cannot be read and `Malformed` when it does not decode.
pub(crate) fn read_texture(path: &Path) -> Result<Texture> {
    let bytes = std::fs::read(path).map_err(|source| MeshError::Io {
        path: path.to_path_buf(),
        error: source,
    })?;
    if let Some(why) = claims_too_much(&bytes) {
        return Err(MeshError::Malformed {
            path: path.to_path_buf(),
            message: format!("cannot decode image: {why}"),
        });
    }
    let image = image::load_from_memory(&bytes)
        .map_err(|e| MeshError::Malformed {
            path: path.to_path_buf(),
            message: format!("cannot decode image: {e}"),
        })?
        .to_rgba8();
    Ok(Texture::from_srgb8(
        image.width(),
        image.height(),
        image.as_raw(),
        path.display().to_string(),
    ))
}

/// PNG's deflate expands at most about 1032 to 1: a PNG cannot hold more RGBA texel bytes
/// than this many times its size (with room for small files).
const PNG_MAX_EXPANSION: u64 = 1100;
/// A Huffman-coded JPEG spends at least one bit on each 8×8 block (256 RGBA bytes of a
/// grey image): at most 2048 to 1; this leaves twice that for other formats.
const OTHER_MAX_EXPANSION: u64 = 4096;

/// Why an encoded image's header claims more texels than its bytes can hold, if it does:
/// such a file would make the decoder allocate the claimed size before failing. Read
/// from the header alone; `None` also when the header does not parse (the decoder then
/// says why).
pub(crate) fn claims_too_much(bytes: &[u8]) -> Option<String> {
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().ok()?;
    let expansion = match reader.format() {
        Some(image::ImageFormat::Png) => PNG_MAX_EXPANSION,
        _ => OTHER_MAX_EXPANSION,
    };
    let (w, h) = reader.into_dimensions().ok()?;
    (w as u64 * h as u64 * 4 > expansion * bytes.len() as u64 + 65536)
        .then(|| format!("its header claims {w}x{h} texels, more than its {} bytes can hold", bytes.len()))
}

/// Textures by resolved path. A failure is remembered too, as its message.
#[derive(Default)]
pub(crate) struct TextureCache {
    by_path: HashMap<PathBuf, Result<Arc<Texture>, String>>,
}

impl TextureCache {
    pub fn load(&mut self, path: &Path) -> Result<Arc<Texture>, String> {
        self.by_path
            .entry(path.to_path_buf())
            .or_insert_with(|| read_texture(path).map(Arc::new).map_err(|e| e.to_string()))
            .clone()
    }

    /// The files asked for, sorted: those that decoded and those that did not.
    pub fn files(&self) -> (Vec<PathBuf>, Vec<PathBuf>) {
        let mut read: Vec<PathBuf> = self.by_path.iter().filter(|(_, r)| r.is_ok()).map(|(p, _)| p.clone()).collect();
        let mut failed: Vec<PathBuf> = self.by_path.iter().filter(|(_, r)| r.is_err()).map(|(p, _)| p.clone()).collect();
        read.sort();
        failed.sort();
        (read, failed)
    }
}
