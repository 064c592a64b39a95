//! The renderer: pipelines, the scene's relief objects and meshes, and the frame schedule.
//!
//! A relief frame is: choose each object's visible faces, pre-warp them on the CPU
//! (relief-warp), upload the warped images, draw one quad per face. Meshes are drawn in the
//! same pass with the same globals (camera, lights, material) and the same lighting WGSL.
//!
//! With [`FrameSpec::raymarch`] set, relief objects are drawn instead by GPU per-pixel relief
//! mapping ([`RayMarch`]): the fragment shader ray-marches the baked faces' depth maps,
//! uploaded once; nothing is warped or uploaded per frame.
//!
//! Two schedules ([`Schedule`]): `Sequential` does warp → upload → draw → wait per frame;
//! `Overlapped` warps and uploads frame n+1 on a worker thread (into the other texture set)
//! while the main thread draws frame n and waits for the GPU (Fonseca's parallel scheme).

use std::sync::Arc;
use std::time::Instant;

use glam::{DMat4, Vec3};
use relief_core::ReliefObject;
use relief_mesh::Mesh;
use relief_warp::{Variant, Warper};
use serde::Serialize;

use crate::camera::{Bounds, Camera};
use crate::device::Gpu;
use crate::error::{RenderError, Result};
use crate::lighting::{Light, LightRaw, Material, MAX_LIGHTS};
use crate::lod::{pixel_angle, Lod};
use crate::mesh_gpu::{MeshGpu, Vertex};
use crate::raymarch::{MarchObject, MarchParamsRaw, RayMarch};
use crate::relief_gpu::{visible_faces, warp_and_upload, Prepared, ReliefGpu, WarpSpec};
use crate::reuse::corner_pixel_angle;
use crate::target::{Target, Views, DEPTH_FORMAT, GBUFFER_FORMAT};

const LIGHTING_WGSL: &str = include_str!("../shaders/lighting.wgsl");
const MESH_WGSL: &str = include_str!("../shaders/mesh.wgsl");
const RELIEF_WGSL: &str = include_str!("../shaders/relief.wgsl");
const RAYMARCH_WGSL: &str = include_str!("../shaders/raymarch.wgsl");

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct GlobalsRaw {
    view: [[f32; 4]; 4],
    proj: [[f32; 4]; 4],
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    ambient: [f32; 4],
    material: [f32; 4],
    lights: [LightRaw; MAX_LIGHTS],
}

/// Everything one frame needs besides the scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameSpec {
    pub camera: Camera,
    pub lights: Vec<Light>,
    pub material: Material,
    #[serde(serialize_with = "ser_variant")]
    pub variant: Variant,
    /// Draw relief objects by GPU ray-marching of the baked faces with these step counts
    /// instead of the CPU pre-warp (`variant` is then unused).
    pub raymarch: Option<RayMarch>,
    /// How each relief face's level of detail is chosen (default: auto, no bias).
    pub lod: Lod,
    /// Draw a face's warped image again, without warping, while the eye has moved so
    /// little since it was warped that no point of the relief moves more than this many
    /// pixels (the bound of `reuse.rs`, docs/render.md "Warp reuse"), with the same variant
    /// and levels. 0 warps every frame. Default 0.5.
    pub reuse_tolerance_px: f64,
    pub draw_reliefs: bool,
    pub draw_meshes: bool,
    /// Linear RGBA clear colour; alpha 0 gives a transparent background.
    pub background: [f64; 4],
    /// Clear the attachments first (default). `false` draws over what they hold, depth
    /// tested against it: how another application composes relief objects into its own
    /// frame (`examples/embed.rs`).
    pub clear: bool,
}

fn ser_variant<S: serde::Serializer>(v: &Variant, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(v.name())
}

impl FrameSpec {
    pub fn new(camera: Camera) -> FrameSpec {
        FrameSpec {
            camera,
            lights: vec![Light::key_light(camera.eye, camera.target)],
            material: Material::default(),
            variant: Variant::OnePass,
            raymarch: None,
            lod: Lod::default(),
            reuse_tolerance_px: 0.5,
            draw_reliefs: true,
            draw_meshes: true,
            background: [0.0; 4],
            clear: true,
        }
    }
}

/// Seconds spent per step of a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FrameTimings {
    /// CPU pre-warp of the visible faces.
    pub warp_s: f64,
    /// Copying the warped images and face uniforms into the queue.
    pub upload_s: f64,
    /// Encoding, submitting and waiting for the GPU.
    pub draw_s: f64,
    /// Wall-clock time of the whole frame (with overlap, less than the sum).
    pub frame_s: f64,
}

/// What a frame drew.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FrameReport {
    pub timings: FrameTimings,
    /// Relief face quads drawn: first layers and the layers behind them.
    pub faces_drawn: usize,
    /// The finest and coarsest level of detail of the warped faces drawn.
    pub lod_range: [u32; 2],
    /// Bytes of the warped images drawn this frame (colour RGBA8 + normal-depth RGBA32F per
    /// target texel): what one texture set must hold for it.
    pub warped_bytes: u64,
    /// Relief faces warped this frame; the other faces drawn reused their images.
    pub faces_warped: usize,
    pub mesh_triangles: usize,
    pub warnings: Vec<String>,
}

/// How frames of a camera path are scheduled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    Sequential,
    Overlapped,
}

struct Pipelines {
    key: (wgpu::TextureFormat, bool),
    mesh: wgpu::RenderPipeline,
    relief: wgpu::RenderPipeline,
    raymarch: wgpu::RenderPipeline,
}

/// GPU state shared by the draw (main thread) and the warp worker.
struct Core {
    gpu: Gpu,
    globals: wgpu::Buffer,
    globals_bg: wgpu::BindGroup,
    globals_layout: wgpu::BindGroupLayout,
    object_layout: wgpu::BindGroupLayout,
    material_layout: wgpu::BindGroupLayout,
    face_layout: wgpu::BindGroupLayout,
    march_layout: wgpu::BindGroupLayout,
    march_params_layout: wgpu::BindGroupLayout,
    march_params: wgpu::Buffer,
    march_params_bg: wgpu::BindGroup,
    mesh_module: wgpu::ShaderModule,
    relief_module: wgpu::ShaderModule,
    raymarch_module: wgpu::ShaderModule,
    pipelines: Vec<Pipelines>,
    reliefs: Vec<ReliefGpu>,
    /// Ray-march resources per relief object, created the first time a frame ray-marches.
    marches: Vec<Option<MarchObject>>,
    meshes: Vec<MeshGpu>,
}

/// Draws relief objects and meshes with one camera and one set of lights.
pub struct Renderer {
    core: Core,
    /// Two warpers per relief object: the CPU staging of texture set 0 and set 1.
    warpers: Vec<[Warper; 2]>,
    prepared: [Prepared; 2],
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

fn array_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2Array,
            multisampled: false,
        },
        count: None,
    }
}

impl Renderer {
    pub fn new(gpu: &Gpu) -> Renderer {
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
            entries: &[uniform_entry(0, vf), texture_entry(1, false), texture_entry(2, false)],
        });
        let march_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("march object"),
            entries: &[
                uniform_entry(0, vf),
                array_texture_entry(1),
                array_texture_entry(2),
                array_texture_entry(3),
            ],
        });
        let march_params_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("march params"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::FRAGMENT)],
        });
        let march_params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("march params"),
            size: std::mem::size_of::<MarchParamsRaw>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let march_params_bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("march params"),
            layout: &march_params_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: march_params.as_entire_binding(),
            }],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<GlobalsRaw>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let globals_bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &globals_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let module = |label, src: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(format!("{LIGHTING_WGSL}\n{src}").into()),
            })
        };
        let mesh_module = module("mesh.wgsl", MESH_WGSL);
        let relief_module = module("relief.wgsl", RELIEF_WGSL);
        let raymarch_module = module("raymarch.wgsl", RAYMARCH_WGSL);
        let core = Core {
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
            reliefs: Vec::new(),
            marches: Vec::new(),
            meshes: Vec::new(),
        };
        Renderer {
            core,
            warpers: Vec::new(),
            prepared: Default::default(),
        }
    }

    pub fn gpu(&self) -> &Gpu {
        &self.core.gpu
    }

    /// Add a relief object drawn with `model` (object to world, f64; rigid or uniformly
    /// scaled). The object's own origin ([`ReliefObject::origin`]) comes first.
    pub fn add_relief(&mut self, object: Arc<ReliefObject>, model: DMat4) -> Result<usize> {
        if !model.is_finite() || model.determinant().abs() < 1e-30 {
            return Err(RenderError::Invalid("the relief object's model matrix is not invertible".into()));
        }
        let r = ReliefGpu::new(&self.core.gpu, object, model, &self.core.face_layout).map_err(RenderError::Invalid)?;
        self.core.reliefs.push(r);
        self.core.marches.push(None);
        self.warpers.push([Warper::new(), Warper::new()]);
        Ok(self.core.reliefs.len() - 1)
    }

    /// Add a mesh for the direct renderer, drawn with `model` (object to world, f64) after
    /// the mesh's own origin ([`Mesh::origin`]).
    pub fn add_mesh(&mut self, mesh: &Mesh, model: DMat4) -> usize {
        let m = MeshGpu::new(&self.core.gpu, mesh, model, &self.core.object_layout, &self.core.material_layout);
        self.core.meshes.push(m);
        self.core.meshes.len() - 1
    }

    pub fn relief_count(&self) -> usize {
        self.core.reliefs.len()
    }

    /// GPU bytes of the warped-face textures now allocated for all relief objects: two sets
    /// per face and layer, each grown to the largest target the warp returned for it.
    pub fn relief_texture_bytes(&self) -> u64 {
        self.core
            .reliefs
            .iter()
            .flat_map(|r| &r.faces)
            .flat_map(|f| &f.sets)
            .map(|s| s.texture_bytes())
            .sum()
    }

    pub fn mesh_triangles(&self) -> usize {
        self.core.meshes.iter().map(|m| m.triangles).sum()
    }

    /// Bounding sphere of all relief boxes and meshes.
    pub fn bounds(&self) -> Option<Bounds> {
        let all = self
            .core
            .reliefs
            .iter()
            .map(|r| r.bounds)
            .chain(self.core.meshes.iter().map(|m| m.bounds));
        all.reduce(Bounds::union)
    }

    /// Bounding sphere of the relief boxes only (or of everything when there are none).
    pub fn relief_bounds(&self) -> Option<Bounds> {
        self.core
            .reliefs
            .iter()
            .map(|r| r.bounds)
            .reduce(Bounds::union)
            .or_else(|| self.bounds())
    }

    /// Render one frame into an offscreen target (sequentially) and wait for it.
    pub fn render(&mut self, target: &Target, spec: &FrameSpec) -> Result<FrameReport> {
        self.render_views(target.views(), spec)
    }

    /// Render one frame into the given attachments (a window's surface, for example).
    pub fn render_views(&mut self, views: Views<'_>, spec: &FrameSpec) -> Result<FrameReport> {
        check_spec(spec)?;
        self.core.ensure_pipelines(views.color_format, views.gbuffer.is_some());
        let start = Instant::now();
        let Renderer { core, warpers, prepared } = self;
        let prep = &mut prepared[0];
        if spec.draw_reliefs && spec.raymarch.is_some() {
            core.ensure_marches();
            visible_faces(&core.reliefs, spec.camera.eye, prep);
        } else if spec.draw_reliefs {
            let mut ws: Vec<&mut Warper> = warpers.iter_mut().map(|w| &mut w[0]).collect();
            warp_and_upload(
                &core.gpu.queue,
                &core.reliefs,
                &mut ws,
                0,
                warp_spec(spec, views.width, views.height),
                prep,
            );
        } else {
            prep.faces.clear();
            prep.warnings.clear();
            prep.warp_s = 0.0;
            prep.upload_s = 0.0;
        }
        let draw_s = core.draw(views, spec, prep, 0)?;
        Ok(FrameReport {
            timings: FrameTimings {
                warp_s: prep.warp_s,
                upload_s: prep.upload_s,
                draw_s,
                frame_s: start.elapsed().as_secs_f64(),
            },
            faces_drawn: if spec.draw_reliefs { prep.faces.len() } else { 0 },
            lod_range: prep.lod_range,
            warped_bytes: prep.warped_bytes,
            faces_warped: prep.faces_warped,
            mesh_triangles: if spec.draw_meshes {
                core.meshes.iter().map(|m| m.triangles).sum()
            } else {
                0
            },
            warnings: prep.warnings.clone(),
        })
    }

    /// Render a camera path, one frame per spec, waiting for the GPU after each frame. With
    /// [`Schedule::Overlapped`], frame n+1 is warped and uploaded on a worker thread while
    /// frame n is drawn. `after_frame` sees each frame's report (e.g. to read the target back).
    pub fn render_path(
        &mut self,
        target: &Target,
        specs: &[FrameSpec],
        schedule: Schedule,
        mut after_frame: impl FnMut(usize, &FrameReport),
    ) -> Result<Vec<FrameReport>> {
        for s in specs {
            check_spec(s)?;
        }
        let views = target.views();
        self.core.ensure_pipelines(views.color_format, views.gbuffer.is_some());
        if specs.iter().any(|s| s.draw_reliefs && s.raymarch.is_some()) {
            self.core.ensure_marches();
        }
        let mut reports = Vec::with_capacity(specs.len());
        if schedule == Schedule::Sequential {
            for (i, s) in specs.iter().enumerate() {
                let r = self.render_views(views, s)?;
                after_frame(i, &r);
                reports.push(r);
            }
            return Ok(reports);
        }
        let Renderer { core, warpers, prepared } = self;
        let core: &Core = core;
        let prepare = |ws: &mut [[Warper; 2]], set: usize, spec: &FrameSpec, out: &mut Prepared| {
            if spec.draw_reliefs && spec.raymarch.is_some() {
                visible_faces(&core.reliefs, spec.camera.eye, out);
            } else if spec.draw_reliefs {
                let mut ws: Vec<&mut Warper> = ws.iter_mut().map(|w| &mut w[set]).collect();
                warp_and_upload(
                    &core.gpu.queue,
                    &core.reliefs,
                    &mut ws,
                    set,
                    warp_spec(spec, views.width, views.height),
                    out,
                );
            } else {
                *out = Prepared::default();
            }
        };
        if let Some(first) = specs.first() {
            prepare(warpers, 0, first, &mut prepared[0]);
        }
        for (i, spec) in specs.iter().enumerate() {
            let set = i % 2;
            let start = Instant::now();
            let [p0, p1] = prepared;
            let (this, next) = if set == 0 { (&*p0, p1) } else { (&*p1, p0) };
            let draw_s = std::thread::scope(|scope| {
                let worker = specs.get(i + 1).map(|next_spec| {
                    let ws = &mut *warpers;
                    let next = &mut *next;
                    scope.spawn(move || prepare(ws, 1 - set, next_spec, next))
                });
                let d = core.draw(views, spec, this, set);
                if let Some(w) = worker {
                    w.join().expect("warp worker panicked");
                }
                d
            })?;
            let r = FrameReport {
                timings: FrameTimings {
                    warp_s: this.warp_s,
                    upload_s: this.upload_s,
                    draw_s,
                    frame_s: start.elapsed().as_secs_f64(),
                },
                faces_drawn: this.faces.len(),
                lod_range: this.lod_range,
                warped_bytes: this.warped_bytes,
                faces_warped: this.faces_warped,
                mesh_triangles: if spec.draw_meshes {
                    core.meshes.iter().map(|m| m.triangles).sum()
                } else {
                    0
                },
                warnings: this.warnings.clone(),
            };
            after_frame(i, &r);
            reports.push(r);
        }
        Ok(reports)
    }
}

/// The warp's part of a frame drawn into a raster of `width` × `height` samples.
fn warp_spec(spec: &FrameSpec, width: u32, height: u32) -> WarpSpec {
    WarpSpec {
        eye_world: spec.camera.eye,
        variant: spec.variant,
        lod: spec.lod,
        pixel_angle: pixel_angle(spec.camera.fov_y_deg, height),
        pixel_angle_min: corner_pixel_angle(spec.camera.fov_y_deg, width, height),
        reuse_tolerance_px: spec.reuse_tolerance_px,
    }
}

fn check_spec(spec: &FrameSpec) -> Result<()> {
    let c = &spec.camera;
    if !(c.eye.is_finite() && c.target.is_finite() && c.up.is_finite()) {
        return Err(RenderError::Invalid("the camera position is not finite".into()));
    }
    if (c.eye - c.target).length_squared() == 0.0 {
        return Err(RenderError::Invalid("the camera's eye and target coincide".into()));
    }
    if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
        return Err(RenderError::Invalid(format!(
            "field of view {} is not between 0 and 180 degrees",
            c.fov_y_deg
        )));
    }
    if !(c.near > 0.0 && c.far > c.near) {
        return Err(RenderError::Invalid(format!("bad clip planes near {} far {}", c.near, c.far)));
    }
    if spec.lights.len() > MAX_LIGHTS {
        return Err(RenderError::Invalid(format!(
            "at most {MAX_LIGHTS} lights are supported, {} given",
            spec.lights.len()
        )));
    }
    if let Some(m) = &spec.raymarch {
        m.check().map_err(RenderError::Invalid)?;
    }
    if !(spec.reuse_tolerance_px >= 0.0 && spec.reuse_tolerance_px.is_finite()) {
        return Err(RenderError::Invalid(format!(
            "the reuse tolerance {} px is not a finite number ≥ 0",
            spec.reuse_tolerance_px
        )));
    }
    if let Lod::Auto { bias } = spec.lod {
        if !bias.is_finite() {
            return Err(RenderError::Invalid(format!("the LOD bias {bias} is not finite")));
        }
    }
    Ok(())
}

impl Core {
    /// Upload the baked faces of every relief object for the ray-march (once per object).
    fn ensure_marches(&mut self) {
        for (relief, march) in self.reliefs.iter().zip(self.marches.iter_mut()) {
            if march.is_none() {
                *march = Some(MarchObject::new(&self.gpu, relief, &self.march_layout));
            }
        }
    }

    fn ensure_pipelines(&mut self, format: wgpu::TextureFormat, gbuffer: bool) {
        if self.pipelines.iter().any(|p| p.key == (format, gbuffer)) {
            return;
        }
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
                        topology: wgpu::PrimitiveTopology| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs"),
                    compilation_options: Default::default(),
                    buffers,
                },
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs"),
                    compilation_options: Default::default(),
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
        );
        let relief = pipeline(
            "relief",
            &relief_layout,
            &self.relief_module,
            &[],
            wgpu::PrimitiveTopology::TriangleStrip,
        );
        let raymarch = pipeline(
            "raymarch",
            &raymarch_layout,
            &self.raymarch_module,
            &[],
            wgpu::PrimitiveTopology::TriangleList,
        );
        self.pipelines.push(Pipelines {
            key: (format, gbuffer),
            mesh,
            relief,
            raymarch,
        });
    }

    /// Encode and submit the frame, then wait for the GPU; returns the seconds it took.
    fn draw(&self, views: Views<'_>, spec: &FrameSpec, prepared: &Prepared, set: usize) -> Result<f64> {
        let start = Instant::now();
        let pipes = self
            .pipelines
            .iter()
            .find(|p| p.key == (views.color_format, views.gbuffer.is_some()))
            .expect("pipelines are built before drawing");
        let aspect = views.width as f64 / views.height as f64;
        let cam = &spec.camera;
        // Camera-relative: the GPU sees the world with the eye at its origin, so it gets the
        // view's rotation alone, models with the eye subtracted in f64, and a zero eye.
        let (view, proj) = (cam.rotation(), cam.projection(aspect));
        let mut lights = [LightRaw::default(); MAX_LIGHTS];
        for (raw, l) in lights.iter_mut().zip(&spec.lights) {
            *raw = l.raw(cam.eye);
        }
        let m = spec.material;
        let globals = GlobalsRaw {
            view: view.as_mat4().to_cols_array_2d(),
            proj: proj.as_mat4().to_cols_array_2d(),
            view_proj: (proj * view).as_mat4().to_cols_array_2d(),
            eye: [0.0, 0.0, 0.0, 1.0],
            ambient: (Vec3::splat(m.ambient)).extend(0.0).to_array(),
            material: [m.diffuse, m.specular, m.shininess.max(1e-3), spec.lights.len() as f32],
            lights,
        };
        let queue = &self.gpu.queue;
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        if spec.draw_meshes {
            for mesh in &self.meshes {
                mesh.update(queue, cam);
            }
        }
        if spec.draw_reliefs {
            for (ri, relief) in self.reliefs.iter().enumerate() {
                let drawn = prepared.faces.iter().filter(|f| f.0 == ri).map(|f| f.1);
                match (&spec.raymarch, &self.marches[ri]) {
                    (Some(_), Some(march)) => march.update(queue, relief, cam),
                    (Some(_), None) => {}
                    (None, _) => relief.update_models(queue, cam, set, drawn),
                }
            }
        }
        if let Some(m) = &spec.raymarch {
            queue.write_buffer(&self.march_params, 0, bytemuck::bytes_of(&MarchParamsRaw::new(m)));
        }
        let mut enc = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        {
            let bg = spec.background;
            let attachments = [
                Some(wgpu::RenderPassColorAttachment {
                    view: views.color,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: if spec.clear {
                            wgpu::LoadOp::Clear(wgpu::Color {
                                r: bg[0],
                                g: bg[1],
                                b: bg[2],
                                a: bg[3],
                            })
                        } else {
                            wgpu::LoadOp::Load
                        },
                        store: wgpu::StoreOp::Store,
                    },
                }),
                views.gbuffer.map(|g| wgpu::RenderPassColorAttachment {
                    view: g,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: if spec.clear {
                            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                        } else {
                            wgpu::LoadOp::Load
                        },
                        store: wgpu::StoreOp::Store,
                    },
                }),
            ];
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: views.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: if spec.clear { wgpu::LoadOp::Clear(1.0) } else { wgpu::LoadOp::Load },
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.globals_bg, &[]);
            if spec.draw_meshes && !self.meshes.is_empty() {
                pass.set_pipeline(&pipes.mesh);
                for mesh in &self.meshes {
                    pass.set_bind_group(1, &mesh.object, &[]);
                    pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    for (range, material) in &mesh.groups {
                        pass.set_bind_group(2, material, &[]);
                        pass.draw_indexed(range.clone(), 0, 0..1);
                    }
                }
            }
            if spec.draw_reliefs && spec.raymarch.is_some() && !prepared.faces.is_empty() {
                // One draw per object with a visible face: the box's sides facing the eye (36
                // vertices), every visible face's height field marched per fragment.
                pass.set_pipeline(&pipes.raymarch);
                pass.set_bind_group(2, &self.march_params_bg, &[]);
                let mut last = usize::MAX;
                for &(ri, _) in &prepared.faces {
                    if ri == last {
                        continue;
                    }
                    last = ri;
                    let march = self.marches[ri].as_ref().expect("ray-march textures are uploaded before drawing");
                    pass.set_bind_group(1, &march.bind_group, &[]);
                    pass.draw(0..36, 0..1);
                }
            } else if spec.draw_reliefs && !prepared.faces.is_empty() {
                pass.set_pipeline(&pipes.relief);
                for &(ri, fi) in &prepared.faces {
                    pass.set_bind_group(1, &self.reliefs[ri].faces[fi].sets[set].bind_group(), &[]);
                    pass.draw(0..4, 0..1);
                }
            }
        }
        queue.submit([enc.finish()]);
        self.gpu.wait()?;
        Ok(start.elapsed().as_secs_f64())
    }
}
