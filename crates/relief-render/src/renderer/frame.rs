//! What a frame is asked for and what it reports: [`FrameSpec`], [`FrameTimings`],
//! [`FrameReport`] (built here, in [`FrameReport::new`], for every schedule) and
//! [`Schedule`].
//!
//! It holds no GPU state: preparing a frame is `schedule.rs`'s, drawing it `draw.rs`'s.

use relief_warp::Variant;
use serde::Serialize;

use crate::camera::Camera;
use crate::lighting::{Light, Material};
use crate::lod::Lod;
use crate::raymarch::RayMarch;
use crate::relief_gpu::Prepared;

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
    /// Bytes of the warped images drawn this frame (colour RGBA8, octahedral normal Rg16Uint
    /// and unorm16 depth R16Uint: 10 B per target texel): what one texture set must hold
    /// for it.
    pub warped_bytes: u64,
    /// Relief faces warped this frame; the other faces drawn reused their images.
    pub faces_warped: usize,
    pub mesh_triangles: usize,
    pub warnings: Vec<String>,
}

impl FrameReport {
    /// The report of a frame drawn with `spec` from `prepared` (its CPU part), whose draw
    /// took `draw_s` and the whole frame `frame_s` seconds; `mesh_triangles` is the scene's
    /// count, reported when the frame draws meshes.
    pub(super) fn new(spec: &FrameSpec, prepared: &Prepared, draw_s: f64, frame_s: f64, mesh_triangles: usize) -> FrameReport {
        FrameReport {
            timings: FrameTimings {
                warp_s: prepared.warp_s,
                upload_s: prepared.upload_s,
                draw_s,
                frame_s,
            },
            faces_drawn: if spec.draw_reliefs { prepared.faces.len() } else { 0 },
            lod_range: prepared.lod_range,
            warped_bytes: prepared.warped_bytes,
            faces_warped: prepared.faces_warped,
            mesh_triangles: if spec.draw_meshes { mesh_triangles } else { 0 },
            warnings: prepared.warnings.clone(),
        }
    }
}

/// How frames of a camera path are scheduled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    Sequential,
    Overlapped,
}
