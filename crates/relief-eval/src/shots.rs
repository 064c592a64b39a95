//! The error of one relief object against its mesh from given cameras: what `relief build`
//! measures to choose a resolution, and `relief eval --scene` to check a built scene.
//!
//! The mesh and the relief are drawn alone (the scene's other objects do not occlude them),
//! placed by the same model matrix, each camera at its own output size, one sample per
//! pixel, auto LOD, no warp reuse; the comparison is pooled over the cameras
//! ([`crate::metrics`]). The cameras themselves come from the caller.

use std::collections::HashMap;
use std::sync::Arc;

use anyhow::Result;
use glam::Mat4;
use relief_core::ReliefObject;
use relief_mesh::Mesh;
use relief_render::{Bounds, Camera, FrameSpec, Gpu, Renderer, Target};

use crate::eval::read;
use crate::metrics::{compare, Accum, Metrics};

/// One camera and the output size it is seen at.
#[derive(Clone, Copy, Debug)]
pub struct Shot {
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
}

impl Shot {
    /// A shot from `eye` toward `target`, clip planes around `bounds`.
    pub fn look_at(eye: glam::Vec3, target: glam::Vec3, fov_y_deg: f32, (width, height): (u32, u32), bounds: Bounds) -> Shot {
        Shot {
            camera: Camera::look_at(eye, target, fov_y_deg, bounds),
            width,
            height,
        }
    }
}

/// Render `mesh` and `object` (both placed by `model`) from every shot and compare.
pub fn measure(gpu: &Gpu, mesh: &Mesh, object: Arc<ReliefObject>, model: Mat4, shots: &[Shot]) -> Result<Metrics> {
    let texel = object.relief_box.texel_size;
    let mut renderer = Renderer::new(gpu);
    renderer.add_mesh(mesh, model);
    renderer.add_relief(object, model)?;
    let mut targets: HashMap<(u32, u32), Target> = HashMap::new();
    let mut pooled = Accum::default();
    for shot in shots {
        let key = (shot.width, shot.height);
        if !targets.contains_key(&key) {
            targets.insert(key, Target::new(gpu, shot.width, shot.height, true)?);
        }
        let target = &targets[&key];
        let mut spec = FrameSpec::new(shot.camera);
        spec.reuse_tolerance_px = 0.0;
        spec.draw_reliefs = false;
        renderer.render(target, &spec)?;
        let mesh_frame = read(target, gpu)?;
        spec.draw_reliefs = true;
        spec.draw_meshes = false;
        renderer.render(target, &spec)?;
        let relief_frame = read(target, gpu)?;
        pooled.merge(&compare(&mesh_frame, &relief_frame, texel));
    }
    Ok(pooled.finish())
}
