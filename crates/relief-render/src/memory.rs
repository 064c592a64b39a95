//! What a frame will hold, estimated before anything is allocated, so that a command can
//! refuse a plan over its memory cap in one line ([`relief_core::over_cap`]) instead of
//! failing in an allocation or a GPU error.
//!
//! The figures are upper bounds of what this renderer allocates:
//! * a target: per sample 4 B colour + 4 B depth (+ 16 B G-buffer), per output pixel the
//!   read-back copies (4 B colour, + 16 B G-buffer) twice (the GPU buffer and the image);
//! * a relief object: its textures in memory (every face, layer and level), and per face
//!   and layer, each at most [`MAX_SCALE`]² × the face's texels: the warp's staging (20 B
//!   a texel: colour RGBA8 + normal-depth f32) and two warped texture sets on the GPU (10 B:
//!   colour RGBA8, octahedral normal Rg16Uint, unorm16 depth R16Uint) with their packed CPU
//!   copies (6 B) and the GPU warp's depth buffers (4 B); and per face texel the GPU warp's
//!   prepared grids (12 B, every level: a third more) and each set's inner-plane grid (12 B);
//! * a mesh: 48 B per vertex and 12 B per triangle, plus its base-colour textures (4 B per
//!   texel on the GPU, 16 B in memory).

use relief_core::ReliefObject;
use relief_mesh::Mesh;
use relief_warp::MAX_SCALE;

/// Bytes of a `width` × `height` target drawing `factor` × `factor` samples per pixel.
pub fn target_bytes(width: u32, height: u32, gbuffer: bool, factor: u32) -> u64 {
    let pixels = width as u64 * height as u64;
    let samples = pixels.saturating_mul(factor as u64 * factor as u64);
    let (per_sample, per_pixel) = if gbuffer { (24, 2 * 20) } else { (8, 2 * 4) };
    samples.saturating_mul(per_sample).saturating_add(pixels.saturating_mul(per_pixel))
}

/// Bytes a relief object holds while drawn: its textures, and the warp's largest targets
/// for every face and layer (two GPU sets and one CPU staging copy).
pub fn relief_bytes(object: &ReliefObject) -> u64 {
    let warped: u64 = object
        .bases()
        .map(|(face, _, _)| {
            let frame = object.frame(face);
            warped_bytes(frame.width, frame.height).saturating_add(gpu_warp_bytes(frame.width, frame.height))
        })
        .sum();
    (object.byte_size() as u64).saturating_add(warped)
}

/// The same bound for a bake not made yet: `resolution`² faces (the most a face can have),
/// six of them with `layers` layers each, their levels a third more.
pub fn planned_relief_bytes(resolution: u32, layers: u32) -> u64 {
    let texels = resolution as u64 * resolution as u64;
    let face = (texels * 20 * 4 / 3)
        .saturating_add(warped_bytes(resolution, resolution))
        .saturating_add(gpu_warp_bytes(resolution, resolution));
    face.saturating_mul(6 * layers as u64)
}

/// Bytes per texel of a warped target: the warp's f32 staging, and two compact GPU sets
/// with their packed normal and depth on the CPU and the GPU warp's depth buffer.
const WARPED_TEXEL_BYTES: u64 = 20 + 2 * (10 + 6 + 4);

/// The GPU warp's prepared grids of a face of `width` × `height` texels: one per level (a
/// third more than the face, 12 B a texel of the grid one texel wider each side) and the
/// inner-plane grid of each texture set.
fn gpu_warp_bytes(width: u32, height: u32) -> u64 {
    let grid = (width as u64 + 2).saturating_mul(height as u64 + 2);
    grid.saturating_mul(12 * 4 / 3 + 2 * 12)
}

/// Two GPU sets (and their packed CPU copies) and one CPU staging copy of the largest
/// warped target of a face of `width` × `height` texels.
fn warped_bytes(width: u32, height: u32) -> u64 {
    let w = (MAX_SCALE * width as f64).ceil() as u64;
    let h = (MAX_SCALE * height as f64).ceil() as u64;
    w.saturating_mul(h).saturating_mul(WARPED_TEXEL_BYTES)
}

/// GPU bytes of a mesh drawn directly: vertices (48 B), indices (12 B per triangle) and
/// its base-colour textures as sRGB8.
pub fn mesh_gpu_bytes(mesh: &Mesh) -> u64 {
    (mesh.positions.len() as u64 * 48)
        .saturating_add(mesh.triangles.len() as u64 * 12)
        .saturating_add(texture_texels(mesh).saturating_mul(4))
}

/// Bytes of a mesh drawn directly: [`mesh_gpu_bytes`] and the linear texels (16 B) its
/// textures hold in memory.
pub fn mesh_bytes(mesh: &Mesh) -> u64 {
    mesh_gpu_bytes(mesh).saturating_add(texture_texels(mesh).saturating_mul(16))
}

fn texture_texels(mesh: &Mesh) -> u64 {
    mesh.materials
        .iter()
        .filter_map(|m| m.base_color_texture.as_deref())
        .map(|t| t.width as u64 * t.height as u64)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_scale_with_samples() {
        assert_eq!(target_bytes(10, 10, false, 1), 100 * 16);
        assert_eq!(target_bytes(10, 10, false, 2), 400 * 8 + 100 * 8);
        assert_eq!(target_bytes(10, 10, true, 1), 100 * 64);
        // A 20000² frame does not fit 4 GiB; 4K at 4×4 samples does not overflow.
        assert!(target_bytes(20000, 20000, false, 1) > 4 << 30);
        assert!(target_bytes(3840, 2160, true, 16) > target_bytes(3840, 2160, true, 4));
    }
}
