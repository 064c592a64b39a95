//! A mesh uploaded for the direct renderer: one vertex and index buffer, triangles grouped
//! by material, one bind group per material.

use std::ops::Range;

use glam::{DMat4, DVec3, Mat3, Mat4, Vec3, Vec4};
use relief_mesh::{Mesh, Wrap};
use wgpu::util::DeviceExt;

use crate::camera::{Bounds, Camera};
use crate::device::Gpu;

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
    pub color: [f32; 4],
}

impl Vertex {
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 4] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4];
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &Self::ATTRIBUTES,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ObjectRaw {
    pub model: [[f32; 4]; 4],
    pub normal_matrix: [[f32; 4]; 4],
}

impl ObjectRaw {
    pub fn new(model: Mat4) -> ObjectRaw {
        let n = Mat3::from_mat4(model).inverse().transpose();
        ObjectRaw {
            model: model.to_cols_array_2d(),
            normal_matrix: Mat4::from_mat3(n).to_cols_array_2d(),
        }
    }
}

pub(crate) struct MeshGpu {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    /// Index ranges per material with the material's bind group.
    pub groups: Vec<(Range<u32>, wgpu::BindGroup)>,
    pub object: wgpu::BindGroup,
    object_buffer: wgpu::Buffer,
    /// Local frame to world, f64: the caller's model matrix after the mesh's origin.
    model: DMat4,
    pub bounds: Bounds,
    pub triangles: usize,
}

fn address_mode(w: Wrap) -> wgpu::AddressMode {
    match w {
        Wrap::Repeat => wgpu::AddressMode::Repeat,
        Wrap::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
        Wrap::ClampToEdge => wgpu::AddressMode::ClampToEdge,
    }
}

impl MeshGpu {
    pub fn new(
        gpu: &Gpu,
        mesh: &Mesh,
        model: DMat4,
        object_layout: &wgpu::BindGroupLayout,
        material_layout: &wgpu::BindGroupLayout,
    ) -> MeshGpu {
        let device = &gpu.device;
        let model = model * DMat4::from_translation(mesh.origin);
        let vertices: Vec<Vertex> = (0..mesh.positions.len())
            .map(|i| Vertex {
                position: mesh.positions[i].into(),
                normal: mesh.normals.get(i).copied().unwrap_or(Vec3::Z).into(),
                uv: mesh.uvs.get(i).copied().unwrap_or_default().into(),
                color: mesh.colors.get(i).copied().unwrap_or(Vec4::ONE).into(),
            })
            .collect();
        // Triangles sorted by material (stable, so the order within a material is the file's).
        let mut order: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
        order.sort_by_key(|&t| mesh.triangle_materials.get(t as usize).copied().unwrap_or(0));
        let mut indices = Vec::with_capacity(order.len() * 3);
        let mut ranges: Vec<(u32, Range<u32>)> = Vec::new();
        for &t in &order {
            let m = mesh.triangle_materials.get(t as usize).copied().unwrap_or(0);
            let start = indices.len() as u32;
            indices.extend_from_slice(&mesh.triangles[t as usize]);
            match ranges.last_mut() {
                Some((lm, r)) if *lm == m => r.end = start + 3,
                _ => ranges.push((m, start..start + 3)),
            }
        }
        let vb = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let ib = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let ob = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh object"),
            contents: bytemuck::bytes_of(&ObjectRaw::new(Mat4::IDENTITY)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let object = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: object_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: ob.as_entire_binding(),
            }],
        });
        let white = relief_mesh::Texture {
            width: 1,
            height: 1,
            texels: vec![Vec4::ONE],
            source: String::new(),
        };
        let groups = ranges
            .into_iter()
            .map(|(m, r)| {
                let default_material = relief_mesh::Material::default();
                let mat = mesh.materials.get(m as usize).unwrap_or(&default_material);
                let tex = mat.base_color_texture.as_deref().unwrap_or(&white);
                let texels = tex.to_srgb8();
                let texture = device.create_texture_with_data(
                    &gpu.queue,
                    &wgpu::TextureDescriptor {
                        label: Some("base colour"),
                        size: wgpu::Extent3d {
                            width: tex.width.max(1),
                            height: tex.height.max(1),
                            depth_or_array_layers: 1,
                        },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format: wgpu::TextureFormat::Rgba8UnormSrgb,
                        usage: wgpu::TextureUsages::TEXTURE_BINDING,
                        view_formats: &[],
                    },
                    wgpu::util::TextureDataOrder::LayerMajor,
                    bytemuck::cast_slice(&texels),
                );
                let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                    address_mode_u: address_mode(mat.wrap_s),
                    address_mode_v: address_mode(mat.wrap_t),
                    mag_filter: wgpu::FilterMode::Linear,
                    min_filter: wgpu::FilterMode::Linear,
                    ..Default::default()
                });
                let factor: [f32; 4] = mat.base_color_factor.into();
                let cutoff = mat.alpha_mode.cutoff().unwrap_or(-1.0);
                let uniform: [f32; 8] = [factor[0], factor[1], factor[2], factor[3], cutoff, 0.0, 0.0, 0.0];
                let mb = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("material"),
                    contents: bytemuck::bytes_of(&uniform),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let view = texture.create_view(&Default::default());
                let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("material"),
                    layout: material_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: mb.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::Sampler(&sampler),
                        },
                    ],
                });
                (r, bg)
            })
            .collect();
        let (lo, hi) = mesh.bounds();
        let (lo, hi) = if lo.is_finite() && hi.is_finite() {
            (lo.as_dvec3(), hi.as_dvec3())
        } else {
            (DVec3::ZERO, DVec3::ZERO)
        };
        MeshGpu {
            vertices: vb,
            indices: ib,
            groups,
            object,
            object_buffer: ob,
            bounds: Bounds::of_box(&model, lo, hi),
            model,
            triangles: mesh.triangles.len(),
        }
    }

    /// Write this frame's eye-relative model matrix (the eye subtracted in f64).
    pub fn update(&self, queue: &wgpu::Queue, camera: &Camera) {
        let rel = camera.relative(&self.model).as_mat4();
        queue.write_buffer(&self.object_buffer, 0, bytemuck::bytes_of(&ObjectRaw::new(rel)));
    }
}
