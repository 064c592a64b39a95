//! Offscreen render targets: their attachments, and reading them back to images (through
//! [`crate::readback`], which owns the copies and the resolve of supersampled samples).

use crate::device::Gpu;
use crate::error::{RenderError, Result, SizeProblem, MAX_SUPERSAMPLE};
use crate::readback::{map_texture, packed, resolve_color, resolve_gbuffer, Readback};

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
    /// The buffers the attachments are read back through, kept between reads.
    color_readback: Readback,
    gbuffer_readback: Readback,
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
            color_readback: Readback::default(),
            gbuffer_readback: Readback::default(),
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
        let (w, h) = (self.width as usize, self.height as usize);
        let size = (self.width * f, self.height * f);
        let bytes = map_texture(gpu, &self.color, size, 4, &self.color_readback, |rows| {
            if f == 1 {
                packed(rows, h)
            } else {
                resolve_color(rows, (w, h), f as usize)
            }
        })?;
        rgba8(self.width, self.height, bytes)
    }

    /// World-space normal and eye depth per pixel (zeros where nothing was drawn). When
    /// supersampled: the normal (renormalised) and depth averaged over the pixel's samples
    /// that hold anything.
    pub fn read_gbuffer(&self, gpu: &Gpu) -> Result<Option<Vec<[f32; 4]>>> {
        let Some((tex, _)) = &self.gbuffer else { return Ok(None) };
        let f = self.factor;
        let (w, h) = (self.width as usize, self.height as usize);
        let size = (self.width * f, self.height * f);
        map_texture(gpu, tex, size, 16, &self.gbuffer_readback, |rows| {
            resolve_gbuffer(rows, (w, h), f as usize)
        })
        .map(Some)
    }
}

/// Read back an RGBA8 texture (a colour attachment another application made, say) made
/// with `COPY_SRC`.
pub fn read_rgba8(gpu: &Gpu, texture: &wgpu::Texture, width: u32, height: u32) -> Result<image::RgbaImage> {
    let bytes = map_texture(gpu, texture, (width, height), 4, &Readback::default(), |rows| {
        packed(rows, height as usize)
    })?;
    rgba8(width, height, bytes)
}

/// `bytes` as a `width` × `height` RGBA8 image, or the error saying they are not one.
fn rgba8(width: u32, height: u32, bytes: Vec<u8>) -> Result<image::RgbaImage> {
    let n = bytes.len();
    image::RgbaImage::from_raw(width, height, bytes).ok_or(RenderError::ReadbackSize { width, height, bytes: n })
}
