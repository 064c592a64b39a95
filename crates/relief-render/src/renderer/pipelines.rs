//! The fixed GPU state of a renderer: bind group layouts, the shader modules (each with the
//! shared lighting WGSL, and the relief and ray-march ones the compact texel decoders), the globals and ray-march uniform buffers, and the three render
//! pipelines (mesh, relief face quad, ray-march) built once per attachment format and light
//! count.
//!
//! It records no commands: what is written into the buffers and drawn with the pipelines is
//! `draw.rs`'s; the per-object resources are `relief_gpu.rs`, `mesh_gpu.rs` and `raymarch.rs`'s.

use crate::device::Gpu;
use crate::mesh_gpu::Vertex;
use crate::raymarch::MarchParamsRaw;
use crate::target::{Views, DEPTH_FORMAT, GBUFFER_FORMAT};

use super::draw::GlobalsRaw;
use super::Core;

const LIGHTING_WGSL: &str = include_str!("../shaders/lighting.wgsl");
const MESH_WGSL: &str = include_str!("../shaders/mesh.wgsl");
const RELIEF_WGSL: &str = include_str!("../shaders/relief.wgsl");
const RAYMARCH_WGSL: &str = include_str!("../shaders/raymarch.wgsl");
const TEXEL_CODEC_WGSL: &str = include_str!("../shaders/texel_codec.wgsl");

/// The pipelines for one colour format, with or without a G-buffer attachment, and one
/// light count (the shaders' `LIGHTS`).
pub(super) struct Pipelines {
    pub(super) key: (wgpu::TextureFormat, bool, usize),
    pub(super) mesh: wgpu::RenderPipeline,
    pub(super) relief: wgpu::RenderPipeline,
    /// The ray-march with equal steps, and with texel steps ([`Search`](crate::Search)).
    pub(super) raymarch: [wgpu::RenderPipeline; 2],
}

/// A uniform buffer of `size` bytes, written by the queue, and its bind group (binding 0
/// of `layout`).
fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize, layout: &wgpu::BindGroupLayout) -> (wgpu::Buffer, wgpu::BindGroup) {
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    });
    (buffer, group)
}

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn texture_entry(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// An unsigned-integer texture read with `textureLoad` (the compact normal and depth).
fn uint_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Uint,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn array_texture_entry(binding: u32, sample_type: wgpu::TextureSampleType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2Array,
            multisampled: false,
        },
        count: None,
    }
}

impl Core {
    /// The layouts, shader modules and uniform buffers on `gpu`, with no pipelines yet and
    /// an empty scene.
    pub(super) fn new(gpu: &Gpu) -> Core {
        let device = &gpu.device;
        let vf = wgpu::ShaderStages::VERTEX_FRAGMENT;
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[uniform_entry(0, vf)],
        });
        let object_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("object"),
            entries: &[uniform_entry(0, vf)],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material"),
            entries: &[
                uniform_entry(0, vf),
                texture_entry(1, true),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let face_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("face"),
            entries: &[
                uniform_entry(0, vf),
                texture_entry(1, false),
                uint_texture_entry(2),
                uint_texture_entry(3),
            ],
        });
        let float = wgpu::TextureSampleType::Float { filterable: false };
        let march_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("march object"),
            entries: &[
                uniform_entry(0, vf),
                array_texture_entry(1, float),
                array_texture_entry(2, wgpu::TextureSampleType::Uint),
                array_texture_entry(3, float),
                array_texture_entry(4, float),
            ],
        });
        let march_params_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("march params"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::FRAGMENT)],
        });
        let (march_params, march_params_bg) =
            uniform_buffer(device, "march params", std::mem::size_of::<MarchParamsRaw>(), &march_params_layout);
        let (globals, globals_bg) = uniform_buffer(device, "globals", std::mem::size_of::<GlobalsRaw>(), &globals_layout);
        let module = |label, src: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(format!("{LIGHTING_WGSL}\n{src}").into()),
            })
        };
        let mesh_module = module("mesh.wgsl", MESH_WGSL);
        let relief_module = module("relief.wgsl", &format!("{TEXEL_CODEC_WGSL}\n{RELIEF_WGSL}"));
        let raymarch_module = module("raymarch.wgsl", &format!("{TEXEL_CODEC_WGSL}\n{RAYMARCH_WGSL}"));
        Core {
            gpu: gpu.clone(),
            globals,
            globals_bg,
            globals_layout,
            object_layout,
            material_layout,
            face_layout,
            march_layout,
            march_params_layout,
            march_params,
            march_params_bg,
            mesh_module,
            relief_module,
            raymarch_module,
            pipelines: Vec::new(),
            gpu_warp: Default::default(),
            reliefs: Vec::new(),
            marches: Vec::new(),
            meshes: Vec::new(),
        }
    }

    /// Build the pipelines for attachments of `format` (and a G-buffer) and `lights` lights
    /// unless built.
    pub(super) fn ensure_pipelines(&mut self, format: wgpu::TextureFormat, gbuffer: bool, lights: usize) {
        if self.pipelines.iter().any(|p| p.key == (format, gbuffer, lights)) {
            return;
        }
        let light_count = lights as f64;
        let device = &self.gpu.device;
        let targets = [
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            }),
            gbuffer.then_some(wgpu::ColorTargetState {
                format: GBUFFER_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            }),
        ];
        let depth = Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        });
        let mesh_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mesh"),
            bind_group_layouts: &[Some(&self.globals_layout), Some(&self.object_layout), Some(&self.material_layout)],
            immediate_size: 0,
        });
        let relief_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("relief"),
            bind_group_layouts: &[Some(&self.globals_layout), Some(&self.face_layout)],
            immediate_size: 0,
        });
        let raymarch_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raymarch"),
            bind_group_layouts: &[
                Some(&self.globals_layout),
                Some(&self.march_layout),
                Some(&self.march_params_layout),
            ],
            immediate_size: 0,
        });
        // The three pipelines differ only in these; same targets, depth test, no culling.
        let pipeline = |label: &str,
                        layout: &wgpu::PipelineLayout,
                        module: &wgpu::ShaderModule,
                        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                        topology: wgpu::PrimitiveTopology,
                        constants: &[(&str, f64)]| {
            let options = || wgpu::PipelineCompilationOptions {
                constants,
                ..Default::default()
            };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs"),
                    compilation_options: options(),
                    buffers,
                },
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs"),
                    compilation_options: options(),
                    targets: &targets,
                }),
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: depth.clone(),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        let mesh = pipeline(
            "mesh",
            &mesh_layout,
            &self.mesh_module,
            &[Some(Vertex::layout())],
            wgpu::PrimitiveTopology::TriangleList,
            &[("LIGHTS", light_count)],
        );
        let relief = pipeline(
            "relief",
            &relief_layout,
            &self.relief_module,
            &[],
            wgpu::PrimitiveTopology::TriangleStrip,
            &[("LIGHTS", light_count)],
        );
        // One per search (raymarch.wgsl's TEXEL_SEARCH): with both searches in one shader,
        // the one not taken made lavapipe's equal-step ray-march 1.45x slower.
        let raymarch = [false, true].map(|texels| {
            pipeline(
                if texels { "raymarch texels" } else { "raymarch" },
                &raymarch_layout,
                &self.raymarch_module,
                &[],
                wgpu::PrimitiveTopology::TriangleList,
                &[("LIGHTS", light_count), ("TEXEL_SEARCH", f64::from(u8::from(texels)))],
            )
        });
        self.pipelines.push(Pipelines {
            key: (format, gbuffer, lights),
            mesh,
            relief,
            raymarch,
        });
    }

    /// The pipelines for `views`' attachments and `lights` lights, built by
    /// [`Core::ensure_pipelines`].
    pub(super) fn pipelines_for(&self, views: Views<'_>, lights: usize) -> &Pipelines {
        self.pipelines
            .iter()
            .find(|p| p.key == (views.color_format, views.gbuffer.is_some(), lights))
            .expect("pipelines are built before drawing")
    }
}
