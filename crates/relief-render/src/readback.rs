//! Reading a target's attachments back to the CPU: the copy into a mappable buffer kept
//! between reads, and the resolve of a supersampled attachment to one value per output
//! pixel straight from the mapped rows.
//!
//! This file owns how bytes come back and how samples are averaged. Which attachments a
//! target has and what their pixels mean are [`crate::target`]'s.
//!
//! A fresh readback buffer per read cost more than the frame on a CPU driver: every 4 KiB
//! of it is a page fault, and a 4×4-supersampled 512² G-buffer is 64 MiB. So each
//! attachment keeps its buffer ([`Readback`]), and the resolve reads the mapped rows in
//! place instead of copying them out first.

use std::sync::Mutex;

use rayon::prelude::*;
use relief_mesh::{linear_to_srgb, srgb_to_linear};

use crate::device::Gpu;
use crate::error::{RenderError, Result};

/// A mappable buffer kept between reads of one attachment (made on the first read).
#[derive(Debug, Default)]
pub(crate) struct Readback(Mutex<Option<wgpu::Buffer>>);

/// Rows of a mapped texture copy: `padded` bytes apart, the first `row` of each meaningful.
pub(crate) struct Rows<'a> {
    pub data: &'a [u8],
    pub padded: usize,
    pub row: usize,
}

impl Rows<'_> {
    pub fn row(&self, y: usize) -> &[u8] {
        &self.data[y * self.padded..y * self.padded + self.row]
    }
}

/// Copy `texture` (`width` × `height`, `bytes_per_texel` each) into `cache`'s buffer, wait
/// for it, and hand its rows to `f`.
pub(crate) fn map_texture<R>(
    gpu: &Gpu,
    texture: &wgpu::Texture,
    (width, height): (u32, u32),
    bytes_per_texel: u32,
    cache: &Readback,
    f: impl FnOnce(&Rows<'_>) -> R,
) -> Result<R> {
    let row = width * bytes_per_texel;
    let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let size = padded as u64 * height as u64;
    // A poisoned lock only means an earlier read panicked; the buffer is still a buffer.
    let mut slot = cache.0.lock().unwrap_or_else(|e| e.into_inner());
    let buffer = match slot.as_ref() {
        Some(b) if b.size() == size => b,
        _ => slot.insert(gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        })),
    };
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer,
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
    let out = f(&Rows {
        data: &data,
        padded: padded as usize,
        row: row as usize,
    });
    drop(data);
    buffer.unmap();
    Ok(out)
}

/// The rows without their padding, as one tightly packed byte vector.
pub(crate) fn packed(rows: &Rows<'_>, height: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(rows.row * height);
    for y in 0..height {
        out.extend_from_slice(rows.row(y));
    }
    out
}

/// An sRGB RGBA8 attachment of `w·f × h·f` samples resolved to `w × h` pixels: the mean in
/// linear light of the covered samples weighted by coverage (straight alpha), alpha the
/// mean coverage (at least 1/255 where any sample is covered).
pub(crate) fn resolve_color(rows: &Rows<'_>, (w, h): (usize, usize), f: usize) -> Vec<u8> {
    let lin: [f32; 256] = std::array::from_fn(|v| srgb_to_linear(v as u8));
    let n = (f * f) as f32;
    let mut out = vec![0u8; w * h * 4];
    out.par_chunks_exact_mut(w * 4).enumerate().for_each(|(y, line)| {
        for (x, px) in line.chunks_exact_mut(4).enumerate() {
            let (mut acc, mut alpha) = ([0.0f32; 3], 0.0f32);
            for j in 0..f {
                let r = &rows.row(y * f + j)[x * f * 4..(x + 1) * f * 4];
                for p in r.chunks_exact(4) {
                    let a = p[3] as f32 / 255.0;
                    for c in 0..3 {
                        acc[c] += lin[p[c] as usize] * a;
                    }
                    alpha += a;
                }
            }
            if alpha > 0.0 {
                px.copy_from_slice(&[
                    linear_to_srgb(acc[0] / alpha),
                    linear_to_srgb(acc[1] / alpha),
                    linear_to_srgb(acc[2] / alpha),
                    (alpha / n * 255.0).round().clamp(1.0, 255.0) as u8,
                ]);
            }
        }
    });
    out
}

/// An RGBA32F G-buffer (normal, depth) of `w·f × h·f` samples resolved to `w × h` pixels:
/// over the samples that hold anything, the normal averaged and renormalised and the depth
/// averaged; zeros where none does. `f = 1` copies the rows.
pub(crate) fn resolve_gbuffer(rows: &Rows<'_>, (w, h): (usize, usize), f: usize) -> Vec<[f32; 4]> {
    let sample = |x: usize, y: usize| -> [f32; 4] {
        let b = &rows.row(y)[x * 16..x * 16 + 16];
        std::array::from_fn(|c| f32::from_le_bytes([b[4 * c], b[4 * c + 1], b[4 * c + 2], b[4 * c + 3]]))
    };
    let mut out = vec![[0.0f32; 4]; w * h];
    out.par_chunks_exact_mut(w).enumerate().for_each(|(y, line)| {
        for (x, px) in line.iter_mut().enumerate() {
            if f == 1 {
                *px = sample(x, y);
                continue;
            }
            let (mut acc, mut n) = ([0.0f32; 4], 0u32);
            for j in 0..f {
                for i in 0..f {
                    let g = sample(x * f + i, y * f + j);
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
                *px = [acc[0] * s, acc[1] * s, acc[2] * s, acc[3] / n as f32];
            }
        }
    });
    out
}
