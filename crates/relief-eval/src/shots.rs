//! The error of one relief object against its mesh from given cameras: what `relief build`
//! measures to choose a resolution, and `relief eval --scene` to check a built scene.
//!
//! The mesh and the relief are drawn alone (the scene's other objects do not occlude them),
//! placed by the same model matrix, each camera at its own output size; the relief at one
//! sample per pixel with auto LOD and no warp reuse, the mesh (the ground truth) at
//! [`REFERENCE_SUPERSAMPLE`]² samples per pixel as in the eval. The comparison is pooled
//! over the cameras ([`crate::metrics`]). The cameras themselves come from the caller.

use std::collections::HashMap;
use std::sync::Arc;

use anyhow::Result;
use glam::DMat4;
use relief_core::ReliefObject;
use relief_mesh::Mesh;
use relief_render::{Bounds, Camera, FrameSpec, Gpu, Renderer, Target};

use crate::eval::read;
use crate::metrics::{compare, Accum, Metrics};

/// Samples per pixel along each axis of the mesh's reference render.
pub const REFERENCE_SUPERSAMPLE: u32 = 4;

/// One camera and the output size it is seen at.
#[derive(Clone, Copy, Debug)]
pub struct Shot {
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
}

impl Shot {
    /// A shot from `eye` toward `target`, clip planes around `bounds`.
    pub fn look_at(eye: glam::DVec3, target: glam::DVec3, fov_y_deg: f64, (width, height): (u32, u32), bounds: Bounds) -> Shot {
        Shot {
            camera: Camera::look_at(eye, target, fov_y_deg, bounds),
            width,
            height,
        }
    }
}

/// What [`measure`] found.
#[derive(Clone, Debug)]
pub struct Measurement {
    /// The relief against the reference.
    pub relief: Metrics,
    /// The mesh itself drawn at one sample per pixel against the same reference: the error
    /// floor of a one-sample render of these shots.
    pub mesh: Metrics,
    /// The relief against the reference, shot by shot.
    pub per_shot: Vec<Metrics>,
}

/// Render `mesh` and `object` (both placed by `model`) from every shot and compare.
pub fn measure(gpu: &Gpu, mesh: &Mesh, object: Arc<ReliefObject>, model: DMat4, shots: &[Shot]) -> Result<Measurement> {
    let texel = object.relief_box.texel_size;
    let mut renderer = Renderer::new(gpu);
    renderer.add_mesh(mesh, model);
    renderer.add_relief(object, model)?;
    let mut targets: HashMap<(u32, u32), (Target, Target)> = HashMap::new();
    let mut pooled = Accum::default();
    let mut mesh_pooled = Accum::default();
    let mut per_shot = Vec::with_capacity(shots.len());
    for shot in shots {
        let key = (shot.width, shot.height);
        if let std::collections::hash_map::Entry::Vacant(slot) = targets.entry(key) {
            let plain = Target::new(gpu, shot.width, shot.height, true)?;
            let fine = Target::supersampled(gpu, shot.width, shot.height, true, REFERENCE_SUPERSAMPLE)?;
            slot.insert((plain, fine));
        }
        let (target, reference) = &targets[&key];
        let mut spec = FrameSpec::new(shot.camera);
        spec.reuse_tolerance_px = 0.0;
        spec.draw_reliefs = false;
        renderer.render(reference, &spec)?;
        let mesh_frame = read(reference, gpu)?;
        renderer.render(target, &spec)?;
        mesh_pooled.merge(&compare(&mesh_frame, &read(target, gpu)?, texel));
        spec.draw_reliefs = true;
        spec.draw_meshes = false;
        renderer.render(target, &spec)?;
        let relief_frame = read(target, gpu)?;
        let one = compare(&mesh_frame, &relief_frame, texel);
        per_shot.push(one.finish());
        pooled.merge(&one);
    }
    Ok(Measurement {
        relief: pooled.finish(),
        mesh: mesh_pooled.finish(),
        per_shot,
    })
}
