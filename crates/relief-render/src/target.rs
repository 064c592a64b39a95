//! Offscreen render targets and reading them back to images.

use relief_mesh::{linear_to_srgb, srgb_to_linear};

use crate::device::Gpu;
use crate::error::{RenderError, Result, SizeProblem, MAX_SUPERSAMPLE};

/// The colour format of offscreen targets: shaders write linear colour, stored sRGB.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// World-space normal (rgb) and eye depth (a) per pixel.
pub const GBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The attachments one frame draws into.
#[derive(Clone, Copy, Debug)]
pub struct Views<'a> {
    pub color: &'a wgpu::TextureView,
    pub color_format: wgpu::TextureFormat,
    pub gbuffer: Option<&'a wgpu::TextureView>,
    pub depth: &'a wgpu::TextureView,
    pub width: u32,
    pub height: u32,
}

/// A depth buffer of a given size.
#[derive(Debug)]
pub struct DepthBuffer {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
}

impl DepthBuffer {
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> DepthBuffer {
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        DepthBuffer { texture, view }
    }
}

/// An offscreen colour target (plus optional G-buffer) with its depth buffer.
///
/// A *supersampled* target ([`Target::supersampled`]) draws at `factor` × the output size
/// and reads back a `width` × `height` image whose pixels average their `factor`²
/// samples: anti-aliased edges for both the mesh and the relief, at `factor`² the fill cost.
#[derive(Debug)]
pub struct Target {
    /// Output size in pixels (what the read-back images have).
    pub width: u32,
    pub height: u32,
    /// Samples per pixel along each axis (1: no supersampling).
    pub factor: u32,
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    gbuffer: Option<(wgpu::Texture, wgpu::TextureView)>,
    depth: DepthBuffer,
}

/// Check an output size against the device.
pub fn check_size(gpu: &Gpu, width: u32, height: u32) -> Result<()> {
    let max = gpu.max_texture_side();
    if width == 0 || height == 0 {
        return Err(RenderError::BadSize {
            width,
            height,
            why: SizeProblem::Empty,
        });
    }
    if width > max || height > max {
        return Err(RenderError::BadSize {
            width,
            height,
            why: SizeProblem::OverDeviceLimit { max_side: max },
        });
    }
    Ok(())
}

impl Target {
    pub fn new(gpu: &Gpu, width: u32, height: u32, gbuffer: bool) -> Result<Target> {
        Target::supersampled(gpu, width, height, gbuffer, 1)
    }

    /// A target drawing `factor` × `factor` samples per output pixel.
    pub fn supersampled(gpu: &Gpu, width: u32, height: u32, gbuffer: bool, factor: u32) -> Result<Target> {
        if factor == 0 || factor > MAX_SUPERSAMPLE {
            return Err(RenderError::BadSize {
                width,
                height,
                why: SizeProblem::Supersample { factor },
            });
        }
        let (out_w, out_h) = (width, height);
        check_size(gpu, out_w, out_h)?;
        let (width, height) = (width.saturating_mul(factor), height.saturating_mul(factor));
        check_size(gpu, width, height)?;
        let make = |label, format| {
            let t = gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let v = t.create_view(&Default::default());
            (t, v)
        };
        let (color, color_view) = make("color", COLOR_FORMAT);
        let gbuffer = gbuffer.then(|| make("gbuffer", GBUFFER_FORMAT));
        Ok(Target {
            width: out_w,
            height: out_h,
            factor,
            color,
            color_view,
            gbuffer,
            depth: DepthBuffer::new(gpu, width, height),
        })
    }

    /// The attachments, at the drawing size (`factor` × the output size).
    pub fn views(&self) -> Views<'_> {
        Views {
            color: &self.color_view,
            color_format: COLOR_FORMAT,
            gbuffer: self.gbuffer.as_ref().map(|g| &g.1),
            depth: &self.depth.view,
            width: self.width * self.factor,
            height: self.height * self.factor,
        }
    }

    pub fn has_gbuffer(&self) -> bool {
        self.gbuffer.is_some()
    }

    /// The colour image: sRGB RGBA8, alpha = coverage (0 where nothing was drawn). When
    /// supersampled, a pixel is the mean of its samples in linear light, alpha the mean
    /// coverage, and the colour that of the covered samples alone (straight alpha).
    pub fn read_color(&self, gpu: &Gpu) -> Result<image::RgbaImage> {
        let f = self.factor;
        let bytes = read_texture(gpu, &self.color, self.width * f, self.height * f, 4)?;
        let full = rgba8(self.width * f, self.height * f, bytes)?;
        if f == 1 {
            return Ok(full);
        }
        let lin: [f32; 256] = std::array::from_fn(|v| srgb_to_linear(v as u8));
        let mut out = image::RgbaImage::new(self.width, self.height);
        for (x, y, px) in out.enumerate_pixels_mut() {
            let (mut acc, mut alpha) = ([0.0f32; 3], 0.0f32);
            for j in 0..f {
                for i in 0..f {
                    let p = full.get_pixel(x * f + i, y * f + j);
                    let a = p[3] as f32 / 255.0;
                    for c in 0..3 {
                        acc[c] += lin[p[c] as usize] * a;
                    }
                    alpha += a;
                }
            }
            let n = (f * f) as f32;
            *px = if alpha > 0.0 {
                image::Rgba([
                    linear_to_srgb(acc[0] / alpha),
                    linear_to_srgb(acc[1] / alpha),
                    linear_to_srgb(acc[2] / alpha),
                    (alpha / n * 255.0).round().clamp(1.0, 255.0) as u8,
                ])
            } else {
                image::Rgba([0, 0, 0, 0])
            };
        }
        Ok(out)
    }

    /// World-space normal and eye depth per pixel (zeros where nothing was drawn). When
    /// supersampled: the normal (renormalised) and depth averaged over the pixel's samples
    /// that hold anything.
    pub fn read_gbuffer(&self, gpu: &Gpu) -> Result<Option<Vec<[f32; 4]>>> {
        let Some((tex, _)) = &self.gbuffer else { return Ok(None) };
        let f = self.factor as usize;
        let (fw, fh) = (self.width as usize * f, self.height as usize * f);
        let bytes = read_texture(gpu, tex, fw as u32, fh as u32, 16)?;
        let full = bytemuck::cast_slice::<u8, [f32; 4]>(&bytes);
        if f == 1 {
            return Ok(Some(full.to_vec()));
        }
        let (w, h) = (self.width as usize, self.height as usize);
        let mut out = vec![[0.0f32; 4]; w * h];
        for y in 0..h {
            for x in 0..w {
                let (mut acc, mut n) = ([0.0f32; 4], 0u32);
                for j in 0..f {
                    for i in 0..f {
                        let g = full[(y * f + j) * fw + x * f + i];
                        if g != [0.0; 4] {
                            for c in 0..4 {
                                acc[c] += g[c];
                            }
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    let l = (acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2]).sqrt();
                    let s = if l > 0.0 { 1.0 / l } else { 0.0 };
                    out[y * w + x] = [acc[0] * s, acc[1] * s, acc[2] * s, acc[3] / n as f32];
                }
            }
        }
        Ok(Some(out))
    }
}

/// Copy a texture into a buffer, wait, and strip the row padding.
/// Read back an RGBA8 texture (a colour attachment another application made, say) made
/// with `COPY_SRC`.
pub fn read_rgba8(gpu: &Gpu, texture: &wgpu::Texture, width: u32, height: u32) -> Result<image::RgbaImage> {
    let bytes = read_texture(gpu, texture, width, height, 4)?;
    rgba8(width, height, bytes)
}

/// `bytes` as a `width` × `height` RGBA8 image, or the error saying they are not one.
fn rgba8(width: u32, height: u32, bytes: Vec<u8>) -> Result<image::RgbaImage> {
    let n = bytes.len();
    image::RgbaImage::from_raw(width, height, bytes).ok_or(RenderError::ReadbackSize { width, height, bytes: n })
}

fn read_texture(gpu: &Gpu, texture: &wgpu::Texture, width: u32, height: u32, bytes_per_texel: u32) -> Result<Vec<u8>> {
    let row = width * bytes_per_texel;
    let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    gpu.queue.submit([enc.finish()]);
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    gpu.wait()?;
    rx.recv().map_err(|_| RenderError::MapDropped)?.map_err(RenderError::Map)?;
    let data = slice.get_mapped_range().map_err(RenderError::MapRange)?;
    let mut out = Vec::with_capacity((row * height) as usize);
    for chunk in data.chunks(padded as usize) {
        out.extend_from_slice(&chunk[..row as usize]);
    }
    drop(data);
    buffer.unmap();
    Ok(out)
}
