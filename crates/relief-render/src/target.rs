//! Offscreen render targets and reading them back to images.

use crate::device::Gpu;
use crate::error::{RenderError, Result};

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
#[derive(Debug)]
pub struct Target {
    pub width: u32,
    pub height: u32,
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
            why: "both sides must be at least 1 pixel".into(),
        });
    }
    if width > max || height > max {
        return Err(RenderError::BadSize {
            width,
            height,
            why: format!("the device allows at most {max} pixels per side"),
        });
    }
    Ok(())
}

impl Target {
    pub fn new(gpu: &Gpu, width: u32, height: u32, gbuffer: bool) -> Result<Target> {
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
            width,
            height,
            color,
            color_view,
            gbuffer,
            depth: DepthBuffer::new(gpu, width, height),
        })
    }

    pub fn views(&self) -> Views<'_> {
        Views {
            color: &self.color_view,
            color_format: COLOR_FORMAT,
            gbuffer: self.gbuffer.as_ref().map(|g| &g.1),
            depth: &self.depth.view,
            width: self.width,
            height: self.height,
        }
    }

    pub fn has_gbuffer(&self) -> bool {
        self.gbuffer.is_some()
    }

    /// The colour image: sRGB RGBA8, alpha = coverage (0 where nothing was drawn).
    pub fn read_color(&self, gpu: &Gpu) -> Result<image::RgbaImage> {
        let bytes = read_texture(gpu, &self.color, self.width, self.height, 4)?;
        image::RgbaImage::from_raw(self.width, self.height, bytes).ok_or_else(|| RenderError::Readback("size mismatch".into()))
    }

    /// World-space normal and eye depth per pixel (zeros where nothing was drawn).
    pub fn read_gbuffer(&self, gpu: &Gpu) -> Result<Option<Vec<[f32; 4]>>> {
        let Some((tex, _)) = &self.gbuffer else { return Ok(None) };
        let bytes = read_texture(gpu, tex, self.width, self.height, 16)?;
        Ok(Some(bytemuck::cast_slice::<u8, [f32; 4]>(&bytes).to_vec()))
    }
}

/// Copy a texture into a buffer, wait, and strip the row padding.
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
    rx.recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let data = slice.get_mapped_range().map_err(|e| RenderError::Readback(e.to_string()))?;
    let mut out = Vec::with_capacity((row * height) as usize);
    for chunk in data.chunks(padded as usize) {
        out.extend_from_slice(&chunk[..row as usize]);
    }
    drop(data);
    buffer.unmap();
    Ok(out)
}
