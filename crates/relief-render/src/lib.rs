//! wgpu renderer for relief objects, and the direct mesh renderer used as ground truth.
//!
//! * [`Gpu`]: one device set-up path, headless (offscreen [`Target`] read back to images) or
//!   for a window surface; on a machine without a GPU it runs on Mesa's lavapipe.
//! * [`Renderer`]: relief objects (visible faces pre-warped on the CPU by relief-warp,
//!   uploaded into textures grown to need, drawn as face quads with per-pixel tangent-space
//!   Blinn–Phong lighting and corrected fragment depth) and meshes (drawn from their
//!   triangles with the same camera, lights, material and lighting WGSL), in one depth buffer.
//!   With [`Variant::Gpu`] the same one-pass rules run on the GPU as a render pass into the
//!   face textures instead (`gpu_warp.rs`).
//! * [`RayMarch`]: GPU per-pixel relief mapping instead of the pre-warp (the fragment shader
//!   ray-marches the baked faces' depth maps, linear then binary search), for comparison.
//! * [`Lod`]: each face's level of detail per frame (auto: texels about a pixel on screen).
//! * Warp reuse ([`max_eye_move`]): a face's warped image is drawn again, unwarped, while the
//!   eye moves less than the bound that keeps every point within a tolerance in pixels.
//! * [`Schedule`]: sequential, or CPU warp of frame n+1 overlapped with the GPU draw of frame n.
//! * [`Camera`] (orbit convention in docs/render.md), [`Light`], [`Material`].
//! * [`metrics`]: PSNR and coverage IoU between renders; [`output`]: PNG and EXR writers.
//! * [`viewer`]: the interactive window behind `relief view`.
//!
//! It does not bake, import or warp (relief-bake, relief-mesh, relief-warp do).

mod camera;
mod device;
mod error;
mod gpu_warp;
mod lighting;
mod lod;
pub mod memory;
mod mesh_gpu;
pub mod metrics;
pub mod output;
mod quad_bands;
mod raymarch;
mod readback;
mod relief_gpu;
mod renderer;
mod reuse;
mod target;
pub mod viewer;

pub use camera::{framing_distance, orbit_direction, Bounds, Camera};
pub use device::{AdapterSummary, Gpu};
pub use error::{AdapterTries, RenderError, Result, SizeProblem, MAX_SUPERSAMPLE};
pub use glam;
pub use lighting::{parse_vec3, Light, Material, MAX_LIGHTS};
pub use lod::{pixel_angle, Lod};
pub use raymarch::{raymarch_texture_bytes, RayMarch, Search};
pub use relief_warp::{Variant, WarpOptions};
pub use renderer::{FrameReport, FrameSpec, FrameTimings, Renderer, Schedule};
pub use reuse::{corner_pixel_angle, max_eye_move};
pub use target::{check_size, read_rgba8, DepthBuffer, Target, Views, COLOR_FORMAT, DEPTH_FORMAT, GBUFFER_FORMAT};
