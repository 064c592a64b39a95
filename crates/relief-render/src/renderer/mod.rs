//! The renderer: [`Renderer`] holds the scene's relief objects and meshes on the GPU and
//! draws frames of them with one camera and one set of lights.
//!
//! A relief frame is: choose each object's visible faces, pre-warp them on the CPU
//! (relief-warp), upload the warped images, draw one quad per face. Meshes are drawn in the
//! same pass with the same globals (camera, lights, material) and the same lighting WGSL.
//! With [`FrameSpec::raymarch`] set, relief objects are drawn instead by GPU per-pixel relief
//! mapping ([`RayMarch`](crate::RayMarch)): the fragment shader ray-marches the baked faces'
//! depth maps, uploaded once; nothing is warped or uploaded per frame.
//!
//! One file per job:
//! * this file: the renderer and its scene (adding objects, bounds, texture bytes) and the
//!   check of a frame's spec;
//! * `frame.rs`: what a frame is asked for and what it reports ([`FrameSpec`],
//!   [`FrameTimings`], [`FrameReport`], built in one place) and [`Schedule`];
//! * `pipelines.rs`: bind group layouts, shader modules, uniform buffers and pipelines;
//! * `schedule.rs`: a frame's CPU part (warp and upload) and the sequential and overlapped
//!   schedules;
//! * `draw.rs`: one frame's render pass, submitted and waited for.
//!
//! The per-object GPU resources are `relief_gpu.rs`, `mesh_gpu.rs` and `raymarch.rs`'s, the
//! attachments `target.rs`'s, the warp relief-warp's.

mod draw;
mod frame;
mod pipelines;
mod schedule;

use std::sync::Arc;

use glam::DMat4;
use relief_core::ReliefObject;
use relief_mesh::Mesh;
use relief_warp::{WarpOptions, Warper};

use crate::camera::Bounds;
use crate::device::Gpu;
use crate::error::{RenderError, Result};
use crate::gpu_warp::WarpPipelines;
use crate::lighting::MAX_LIGHTS;
use crate::lod::Lod;
use crate::mesh_gpu::MeshGpu;
use crate::raymarch::MarchObject;
use crate::relief_gpu::{Prepared, ReliefGpu};

pub use frame::{FrameReport, FrameSpec, FrameTimings, Schedule};
use pipelines::Pipelines;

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
    /// The GPU warp's pipelines, made the first time a frame asks for [`Variant::Gpu`](relief_warp::Variant::Gpu).
    gpu_warp: std::sync::OnceLock<WarpPipelines>,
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
    /// The options of every warper ([`Renderer::set_warp_options`]).
    warp_options: WarpOptions,
    prepared: [Prepared; 2],
}

impl Renderer {
    pub fn new(gpu: &Gpu) -> Renderer {
        Renderer {
            core: Core::new(gpu),
            warpers: Vec::new(),
            warp_options: WarpOptions::default(),
            prepared: Default::default(),
        }
    }

    /// Tune the pre-warp of every relief object, present and added later (default:
    /// [`WarpOptions::default`]). The GPU warp follows the plan's options (tears, joins,
    /// feathering, inner planes); skins are drawn by the CPU one-pass only.
    pub fn set_warp_options(&mut self, options: WarpOptions) {
        self.warp_options = options;
        for w in self.warpers.iter_mut().flatten() {
            w.set_options(options);
        }
    }

    pub fn gpu(&self) -> &Gpu {
        &self.core.gpu
    }

    /// Add a relief object drawn with `model` (object to world, f64; rigid or uniformly
    /// scaled). The object's own origin ([`ReliefObject::origin`]) comes first.
    pub fn add_relief(&mut self, object: Arc<ReliefObject>, model: DMat4) -> Result<usize> {
        if !model.is_finite() || model.determinant().abs() < 1e-30 {
            return Err(RenderError::ModelMatrix);
        }
        let r = ReliefGpu::new(&self.core.gpu, object, model, &self.core.face_layout)?;
        self.core.reliefs.push(r);
        self.core.marches.push(None);
        let o = self.warp_options;
        self.warpers.push([Warper::with_options(o), Warper::with_options(o)]);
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
    /// per face and layer, each grown to the largest target the warp returned for it (and
    /// its depth buffer once the GPU warp has drawn into it); with the GPU warp, also the
    /// prepared grids uploaded so far.
    pub fn relief_texture_bytes(&self) -> u64 {
        let faces = || self.core.reliefs.iter().flat_map(|r| &r.faces);
        faces().flat_map(|f| &f.sets).map(|s| s.texture_bytes()).sum::<u64>() + faces().map(|f| f.grid_bytes()).sum::<u64>()
    }

    pub fn mesh_triangles(&self) -> usize {
        self.core.mesh_triangles()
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
}

fn check_spec(spec: &FrameSpec) -> Result<()> {
    let c = &spec.camera;
    if !(c.eye.is_finite() && c.target.is_finite() && c.up.is_finite()) {
        return Err(RenderError::CameraNotFinite);
    }
    if (c.eye - c.target).length_squared() == 0.0 {
        return Err(RenderError::EyeOnTarget);
    }
    if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
        return Err(RenderError::FieldOfView { degrees: c.fov_y_deg });
    }
    if !(c.near > 0.0 && c.far > c.near) {
        return Err(RenderError::ClipPlanes { near: c.near, far: c.far });
    }
    if spec.lights.len() > MAX_LIGHTS {
        return Err(RenderError::TooManyLights { given: spec.lights.len() });
    }
    if let Some(m) = &spec.raymarch {
        m.check()?;
    }
    if !(spec.reuse_tolerance_px >= 0.0 && spec.reuse_tolerance_px.is_finite()) {
        return Err(RenderError::ReuseTolerance {
            px: spec.reuse_tolerance_px,
        });
    }
    if let Lod::Auto { bias } = spec.lod {
        if !bias.is_finite() {
            return Err(RenderError::LodBias { bias });
        }
    }
    Ok(())
}

impl Core {
    /// Triangles of all meshes.
    fn mesh_triangles(&self) -> usize {
        self.meshes.iter().map(|m| m.triangles).sum()
    }

    /// Upload the baked faces of every relief object for the ray-march (once per object).
    fn ensure_marches(&mut self) {
        for (relief, march) in self.reliefs.iter().zip(self.marches.iter_mut()) {
            if march.is_none() {
                *march = Some(MarchObject::new(&self.gpu, relief, &self.march_layout));
            }
        }
    }
}
