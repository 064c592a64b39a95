//! A relief object on the GPU and the per-frame CPU side: choose the visible faces, pre-warp
//! them, upload the warped images.
//!
//! Each baked face owns two sets of textures in the compact texel encoding
//! ([`relief_core::texel_codec`], 10 B per texel): colour RGBA8 sRGB, the normal as Rg16Uint
//! (octahedral, with the skin flag, [`encode_target_normal`]) and the depth as R16Uint
//! (unorm16), grown up to the largest target the warp can return (`MAX_SCALE` × the face).
//! The warp's f32 normal-depth is packed into them at upload, into CPU buffers each set
//! keeps. Set `k` is written while the GPU may still be drawing with set `1 − k`: that is the
//! double buffering the overlapped schedule needs.

use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use glam::{DMat4, DVec3, Mat3, Vec3};
use rayon::prelude::*;
use relief_core::texel_codec::{encode_depth, encode_target_normal, DEPTH_ONE};
use relief_core::{Face, FaceFrame, ReliefObject, ReliefTexture};
use relief_warp::{Variant, WarpPlan, WarpedFace, Warper, MAX_SCALE, SKIN_NORMAL_LENGTH};

use crate::camera::{Bounds, Camera};
use crate::device::Gpu;
use crate::error::RenderError;
use crate::gpu_warp::{self, Grid, GridScratch, WarpPipelines, WarpSet, WarpTargets, RAW_COLOR_FORMAT};
use crate::lod::Lod;
use crate::quad_bands::{covered_quad, Bands, Quad};
use crate::reuse::max_eye_move;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct FaceRaw {
    /// Local frame to world minus the eye (camera-relative); first, so that it can be
    /// rewritten alone each frame ([`ReliefGpu::update_models`]).
    pub model: [[f32; 4]; 4],
    pub corner: [f32; 4],
    pub edge_u: [f32; 4],
    pub edge_v: [f32; 4],
    pub tangent: [f32; 4],
    pub bitangent: [f32; 4],
    pub normal: [f32; 4],
    pub params: [f32; 4],
    /// The drawn part of the target, in target texels: x0, y0, x1, y1 (exclusive); the
    /// quad's corner and edges span it.
    pub texel_rect: [f32; 4],
    /// The quad is drawn as these row bands of `texel_rect` (the same form), one instance
    /// each ([`covered_quad`]); the first `FaceSet::bands` are meaningful.
    pub bands: Bands,
}

/// One of a face's two texture sets: its uniform, and textures that start at the face's size
/// and grow (never shrink) to the largest target the warp has returned for this set, up to
/// `MAX_SCALE` × the face. The textures sit behind a lock because the overlapped schedule
/// grows set `k` on the warp worker while the main thread draws with set `1 − k`.
pub(crate) struct FaceSet {
    pub uniform: wgpu::Buffer,
    label: String,
    textures: Mutex<SetTextures>,
    /// The GPU warp's uniform and bind groups for this set.
    warp: Mutex<WarpSet>,
    /// How many of the uniform's bands the quad is drawn in (instances).
    bands: AtomicU32,
}

/// Bytes per warped target texel on the GPU: colour RGBA8, normal Rg16Uint, depth R16Uint.
pub(crate) const WARPED_TEXEL_BYTES: u64 = 4 + 4 + 2;

struct SetTextures {
    color: wgpu::Texture,
    normal: wgpu::Texture,
    depth: wgpu::Texture,
    bind_group: wgpu::BindGroup,
    /// The views the GPU warp renders through (colour as raw bytes), and its depth buffer,
    /// made the first time it warps into these textures.
    attachments: [wgpu::TextureView; 3],
    zbuf: Option<wgpu::TextureView>,
    /// The last upload's packed normal and depth, kept to be reused ([`Packed::pack`]).
    packed: Packed,
}

/// CPU buffers of a set's compact normal and depth, written at upload from the warp's f32
/// normal-depth. They grow to the largest target the set has held and are then reused: a
/// warm set packs without allocating.
#[derive(Default)]
struct Packed {
    normal: Vec<[u16; 2]>,
    depth: Vec<u16>,
}

/// A normal at least this long is a skin's ([`SKIN_NORMAL_LENGTH`]; any other is at most 1).
const SKIN_LENGTH_SQUARED: f32 = (0.5 * (1.0 + SKIN_NORMAL_LENGTH)) * (0.5 * (1.0 + SKIN_NORMAL_LENGTH));

/// Rows per parallel packing task.
const PACK_ROWS: usize = 16;

impl Packed {
    /// Pack `nd` (rows of `width` texels, `color` their colours) into the buffers, in
    /// parallel over bands of rows. Empty texels (coverage 0), which the shader never reads
    /// but for their colour, get the codes of (0, 0, 1) and depth 1 without encoding.
    fn pack(&mut self, color: &[[u8; 4]], nd: &[[f32; 4]], width: usize) {
        let n = nd.len();
        self.normal.resize(n, [0, 0]);
        self.depth.resize(n, 0);
        let band = (PACK_ROWS * width).max(1);
        let empty_normal = encode_target_normal([0.0, 0.0, 1.0], false);
        nd.par_chunks(band)
            .zip(color.par_chunks(band))
            .zip(self.normal[..n].par_chunks_mut(band))
            .zip(self.depth[..n].par_chunks_mut(band))
            .for_each(|(((src, color), normal), depth)| {
                for (((t, c), n), d) in src.iter().zip(color).zip(normal).zip(depth) {
                    if c[3] == 0 {
                        *n = empty_normal;
                        *d = DEPTH_ONE;
                        continue;
                    }
                    let skin = t[0] * t[0] + t[1] * t[1] + t[2] * t[2] >= SKIN_LENGTH_SQUARED;
                    *n = encode_target_normal([t[0], t[1], t[2]], skin);
                    *d = encode_depth(t[3]);
                }
            });
    }
}

impl FaceSet {
    fn new(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, label: &str, width: u32, height: u32) -> FaceSet {
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("face"),
            size: std::mem::size_of::<FaceRaw>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let textures = SetTextures::new(device, layout, label, &uniform, width, height, Packed::default());
        FaceSet {
            uniform,
            label: label.to_string(),
            textures: Mutex::new(textures),
            warp: Mutex::new(WarpSet::new(device)),
            bands: AtomicU32::new(0),
        }
    }

    /// The instances of the set's quad (its bands, [`covered_quad`]).
    pub fn band_count(&self) -> u32 {
        self.bands.load(Ordering::Acquire)
    }

    /// The set's textures, grown first if a target of `w × h` does not fit: by at least a
    /// quarter per axis (fewer regrowths), in steps of 16 texels, within `cap` (the largest
    /// target the warp can return).
    fn fitting(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        (w, h): (u32, u32),
        cap: (u32, u32),
    ) -> std::sync::MutexGuard<'_, SetTextures> {
        let mut tex = self.lock();
        let (cw, ch) = (tex.color.width(), tex.color.height());
        if w > cw || h > ch {
            let grow = |need: u32, have: u32, cap: u32| need.max(have + have / 4).next_multiple_of(16).min(cap).max(need);
            let (nw, nh) = (grow(w, cw, cap.0), grow(h, ch, cap.1));
            let packed = std::mem::take(&mut tex.packed);
            *tex = SetTextures::new(device, layout, &self.label, &self.uniform, nw, nh, packed);
        }
        tex
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, SetTextures> {
        self.textures.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The bind group of the current textures.
    pub fn bind_group(&self) -> wgpu::BindGroup {
        self.lock().bind_group.clone()
    }

    /// Bytes of the set's textures as now allocated (with the GPU warp's depth buffer, 4 B
    /// a texel, once made).
    pub fn texture_bytes(&self) -> u64 {
        let t = self.lock();
        let per_texel = WARPED_TEXEL_BYTES + if t.zbuf.is_some() { 4 } else { 0 };
        t.color.width() as u64 * t.color.height() as u64 * per_texel
    }
}

impl SetTextures {
    /// `packed`: the buffers of the textures replaced, kept.
    fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        label: &str,
        uniform: &wgpu::Buffer,
        w: u32,
        h: u32,
        packed: Packed,
    ) -> SetTextures {
        let make = |what: &str, format, view_formats: &[wgpu::TextureFormat]| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(&format!("{label} {what}")),
                size: wgpu::Extent3d {
                    width: w.max(1),
                    height: h.max(1),
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                // Written by the queue (CPU variants) or rendered into (the GPU warp).
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats,
            })
        };
        let color = make("colour", wgpu::TextureFormat::Rgba8UnormSrgb, &[RAW_COLOR_FORMAT]);
        let normal = make("normal", wgpu::TextureFormat::Rg16Uint, &[]);
        let depth = make("depth", wgpu::TextureFormat::R16Uint, &[]);
        let cv = color.create_view(&Default::default());
        let nv = normal.create_view(&Default::default());
        let dv = depth.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("face"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&cv),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&nv),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&dv),
                },
            ],
        });
        let raw = color.create_view(&wgpu::TextureViewDescriptor {
            format: Some(RAW_COLOR_FORMAT),
            ..Default::default()
        });
        SetTextures {
            color,
            normal,
            depth,
            bind_group,
            attachments: [raw, nv, dv],
            zbuf: None,
            packed,
        }
    }
}

pub(crate) struct FaceGpu {
    pub face: Face,
    /// 0: the face's first layer; k: the k-th layer behind it (`ReliefObject::layers`).
    pub layer: u32,
    /// Index in `ReliefGpu::faces` of this face's first layer (itself for layer 0).
    pub base: usize,
    pub frame: FaceFrame,
    /// The frame of each level of detail the face's layer has (`levels[0]` is `frame`).
    pub levels: Vec<FaceFrame>,
    pub sets: [FaceSet; 2],
    /// The GPU warp's prepared grid of each level, uploaded the first time it is warped.
    grids: Mutex<Vec<Option<Arc<Grid>>>>,
}

impl FaceGpu {
    /// Some ray from the eye through the box runs the way the face's rays do (into the box,
    /// along −n): the eye is on the outward side of the opposite face's plane, outside this
    /// face or in its slab. These are the faces the ray-march marches (raymarch.wgsl).
    pub fn marched_from(&self, eye: DVec3) -> bool {
        self.frame.normal.dot(eye - (self.frame.origin + self.frame.f)) > 0.0
    }

    /// GPU bytes of the GPU warp's prepared grids uploaded for this face so far.
    pub fn grid_bytes(&self) -> u64 {
        let grids = self.grids.lock().unwrap_or_else(|e| e.into_inner());
        grids.iter().flatten().map(|g| g.bytes()).sum()
    }

    /// Some of the face's relief may be seen ([`FaceFrame::relief_may_show`]).
    pub fn relief_may_show(&self, eye: DVec3) -> bool {
        self.frame.relief_may_show(eye)
    }
}

pub(crate) struct ReliefGpu {
    pub(crate) device: wgpu::Device,
    layout: wgpu::BindGroupLayout,
    pub object: Arc<ReliefObject>,
    /// The box's local frame to world, f64: the caller's model matrix after the object's
    /// origin ([`ReliefObject::origin`]).
    pub model: DMat4,
    pub inverse: DMat4,
    pub faces: Vec<FaceGpu>,
    pub bounds: Bounds,
    /// Buffers the GPU warp prepares grids in.
    grid_scratch: Mutex<GridScratch>,
}

/// The faces one frame draws, and what preparing them cost.
#[derive(Clone, Debug, Default)]
pub(crate) struct Prepared {
    /// (relief index, face index) of every face with something to draw.
    pub faces: Vec<(usize, usize)>,
    pub warp_s: f64,
    pub upload_s: f64,
    pub warnings: Vec<String>,
    /// The coarsest and finest levels of detail drawn, `[finest, coarsest]` (`[0, 0]` when
    /// nothing was warped).
    pub lod_range: [u32; 2],
    /// Bytes of the warped images drawn (colour, normal and depth per target texel,
    /// [`WARPED_TEXEL_BYTES`]).
    pub warped_bytes: u64,
    /// Faces warped this frame (the others drawn were reused).
    pub faces_warped: usize,
    /// Per relief, what this set holds since its last warp.
    pub last: Vec<LastWarp>,
}

impl Prepared {
    /// Start a frame that draws nothing yet: no faces, warnings, time, levels or bytes.
    /// What the set holds since its last warp (`last`) stays: its textures still hold it.
    pub(crate) fn clear_frame(&mut self) {
        self.faces.clear();
        self.warnings.clear();
        self.warp_s = 0.0;
        self.upload_s = 0.0;
        self.lod_range = [0, 0];
        self.warped_bytes = 0;
        self.faces_warped = 0;
    }

    /// Draw relief `ri` from what this set holds since its last warp (just made, or
    /// reused): its faces, their levels and bytes count into the frame.
    fn draw_last(&mut self, ri: usize) {
        let last = &self.last[ri];
        self.faces.extend(last.drawn.iter().map(|&fi| (ri, fi)));
        self.lod_range = [self.lod_range[0].min(last.lod_range[0]), self.lod_range[1].max(last.lod_range[1])];
        self.warped_bytes += last.warped_bytes;
    }
}

/// Largest warped target for a face of `n` texels along an axis.
fn max_target(n: u32) -> u32 {
    (MAX_SCALE * n as f64).ceil().max(1.0) as u32
}

impl ReliefGpu {
    pub fn new(gpu: &Gpu, object: Arc<ReliefObject>, model: DMat4, layout: &wgpu::BindGroupLayout) -> Result<ReliefGpu, RenderError> {
        let model = model * DMat4::from_translation(object.origin);
        let max_side = gpu.max_texture_side();
        let mut faces = Vec::new();
        // First layers, then the layers behind (so a first layer's index is its input
        // index for `Warper::warp_layers`).
        let layers = object.bases().filter(|&(f, l, _)| l == 0 || object.faces.contains_key(&f));
        for (face, layer, tex) in layers {
            let frame = object.frame(face);
            if tex.width != frame.width || tex.height != frame.height {
                return Err(RenderError::FaceTexture {
                    face,
                    width: tex.width,
                    height: tex.height,
                    box_width: frame.width,
                    box_height: frame.height,
                });
            }
            let (w, h) = (max_target(frame.width), max_target(frame.height));
            if w > max_side || h > max_side {
                return Err(RenderError::TargetTooLarge {
                    face,
                    width: w,
                    height: h,
                    max_side,
                });
            }
            // Sized for what the first frames need and grown from there: a distant object
            // drawn from a coarse level never holds textures of the face's full size.
            let set = |k: usize| FaceSet::new(&gpu.device, layout, &format!("{face} layer {layer} set {k}"), 16, 16);
            let base = if layer == 0 {
                faces.len()
            } else {
                faces
                    .iter()
                    .position(|f: &FaceGpu| f.face == face && f.layer == 0)
                    .expect("first layers come first")
            };
            let levels = (0..object.level_count(face, layer)).map(|k| frame.level(k)).collect();
            faces.push(FaceGpu {
                face,
                layer,
                base,
                frame,
                levels,
                sets: [set(0), set(1)],
                grids: Mutex::new(Vec::new()),
            });
        }
        let b = &object.relief_box;
        let bounds = Bounds::of_box(&model, b.min, b.max());
        Ok(ReliefGpu {
            device: gpu.device.clone(),
            layout: layout.clone(),
            object,
            model,
            inverse: model.inverse(),
            faces,
            bounds,
            grid_scratch: Mutex::new(GridScratch::default()),
        })
    }

    /// The eye in object space, or `None` (with a warning) when it is not finite; warns when
    /// it is inside the box.
    pub fn object_eye(&self, ri: usize, eye_world: DVec3, warnings: &mut Vec<String>) -> Option<DVec3> {
        let eye = self.inverse.transform_point3(eye_world);
        if !eye.is_finite() {
            warnings.push(format!("relief object {ri}: the eye is not finite in object space; nothing drawn"));
            return None;
        }
        if self.eye_inside(eye) {
            warnings.push(format!(
                "relief object {ri}: the eye is inside its box; each face shows only the relief beyond the eye, so surfaces near the eye may be missing"
            ));
        }
        Some(eye)
    }

    /// Whether an object-space eye is inside (or on) the bake box.
    pub fn eye_inside(&self, eye: DVec3) -> bool {
        let b = &self.object.relief_box;
        (eye - b.min).min_element() >= 0.0 && (b.max() - eye).min_element() >= 0.0
    }

    /// Write this frame's eye-relative model matrix (the eye subtracted in f64) into the
    /// uniforms of the faces drawn from texture set `set`: a reused image was warped for
    /// another eye, so its uniform's matrix is rewritten every frame, not at the warp.
    pub fn update_models(&self, queue: &wgpu::Queue, camera: &Camera, set: usize, faces: impl Iterator<Item = usize>) {
        let rel = camera.relative(&self.model).as_mat4().to_cols_array_2d();
        for fi in faces {
            queue.write_buffer(&self.faces[fi].sets[set].uniform, 0, bytemuck::bytes_of(&rel));
        }
    }

    /// The layer right behind `fg` at `level`, whose coverage stops skins: a first layer's
    /// layer 1, if it has one (the layers behind draw no skins).
    fn behind(&self, fg: &FaceGpu, level: u32) -> Option<&ReliefTexture> {
        (fg.layer == 0)
            .then(|| self.object.level(fg.face, 1, level).map(|(_, t)| t))
            .flatten()
    }

    /// The GPU warp's prepared grid of face `fi` (an index into `faces`) at `level`,
    /// uploaded the first time (a first layer's marks where its layer 1 covers).
    fn grid(&self, queue: &wgpu::Queue, fi: usize, level: u32, feather: bool, scratch: &mut GridScratch) -> Arc<Grid> {
        let fg = &self.faces[fi];
        let mut grids = fg.grids.lock().unwrap_or_else(|e| e.into_inner());
        let k = level as usize;
        if grids.len() <= k {
            grids.resize(k + 1, None);
        }
        grids[k]
            .get_or_insert_with(|| {
                let (_, tex) = self.object.level(fg.face, fg.layer, level).expect("levels listed at upload");
                Arc::new(Grid::upload(&self.device, queue, tex, feather, self.behind(fg, level), scratch))
            })
            .clone()
    }

    /// The GPU warp's bind group for face `fi` in texture set `set` with `plan` written into
    /// its uniform: the grid of the face's level (`levels[first layer]`), or the inset grid of
    /// an inner plane (`inner`, written now), and the grids of the faces that carve its
    /// skins at their levels.
    #[allow(clippy::too_many_arguments)]
    fn warp_group(
        &self,
        queue: &wgpu::Queue,
        pipes: &WarpPipelines,
        fi: usize,
        set: usize,
        levels: &[u32; 6],
        inner: Option<&ReliefTexture>,
        plan: &WarpPlan,
    ) -> wgpu::BindGroup {
        let fg = &self.faces[fi];
        let mut ws = fg.sets[set].warp.lock().unwrap_or_else(|e| e.into_inner());
        ws.write_plan(queue, plan);
        let mut scratch = self.grid_scratch.lock().unwrap_or_else(|e| e.into_inner());
        let own = match inner {
            Some(inset) => ws.inner_grid(
                &self.device,
                queue,
                inset,
                plan.feather,
                self.behind(fg, levels[fg.base]),
                &mut scratch,
            ),
            None => self.grid(queue, fi, levels[fg.base], plan.feather, &mut scratch),
        };
        // Carvers name first layers by their order among the first layers (the warp's
        // inputs), which is their index in `faces`: first layers come first.
        let carvers = plan.skins.map(|sk| {
            sk.carvers
                .map(|c| c.map(|c| self.grid(queue, c.face, levels[c.face], plan.feather, &mut scratch)))
        });
        ws.group(&self.device, pipes, own, carvers.unwrap_or_default())
    }

    /// `quad`: the target texels to draw and their row bands, [`covered_quad`].
    fn face_raw(&self, w: &Place, quad: &Quad) -> FaceRaw {
        // The plane the warp wrote into: the face's, or an inner one.
        let fr = &w.frame;
        let rect = quad.rect;
        let (tw, th) = (w.target_width.max(1) as f64, w.target_height.max(1) as f64);
        let (su, sv) = (w.width / tw, w.height / th);
        let corner = fr.origin + (w.origin_u + rect[0] as f64 * su) * fr.a + (w.origin_v + rect[1] as f64 * sv) * fr.b;
        let edge_u = (rect[2] - rect[0]) as f64 * su * fr.a;
        let edge_v = (rect[3] - rect[1]) as f64 * sv * fr.b;
        // World-space tangent frame (rigid or uniformly scaled model matrices).
        let lin = Mat3::from_mat4(self.model.as_mat4());
        let (t, b, n) = fr.tangent_frame();
        let world = |d: DVec3| (lin * d.as_vec3()).normalize_or(Vec3::Z).extend(0.0).to_array();
        FaceRaw {
            // Written per frame, eye-relative ([`ReliefGpu::update_models`]).
            model: glam::Mat4::IDENTITY.to_cols_array_2d(),
            corner: corner.as_vec3().extend(1.0).to_array(),
            edge_u: edge_u.as_vec3().extend(0.0).to_array(),
            edge_v: edge_v.as_vec3().extend(0.0).to_array(),
            tangent: world(t),
            bitangent: world(b),
            normal: world(n),
            params: [
                w.k3 as f32,
                w.target_width as f32,
                w.target_height as f32,
                OBLIQUE_DEPTH_BIAS * (lin * fr.a.as_vec3()).length(),
            ],
            texel_rect: quad.rect.map(|c| c as f32),
            bands: quad.bands,
        }
    }
}

/// Where a warped target lies in its plane (a CPU warp's [`WarpedFace`] or a GPU warp's
/// [`WarpPlan`]): what the face quad's uniform is made of.
struct Place {
    frame: FaceFrame,
    origin_u: f64,
    origin_v: f64,
    width: f64,
    height: f64,
    target_width: u32,
    target_height: u32,
    k3: f64,
    plane_depth: f64,
}

impl From<&WarpedFace> for Place {
    fn from(w: &WarpedFace) -> Place {
        Place {
            frame: w.frame,
            origin_u: w.origin_u,
            origin_v: w.origin_v,
            width: w.width,
            height: w.height,
            target_width: w.target_width,
            target_height: w.target_height,
            k3: w.coefficients.k3,
            plane_depth: w.plane_depth,
        }
    }
}

impl From<&WarpPlan> for Place {
    fn from(p: &WarpPlan) -> Place {
        Place {
            frame: p.frame,
            origin_u: p.origin_u,
            origin_v: p.origin_v,
            width: p.width,
            height: p.height,
            target_width: p.target_width,
            target_height: p.target_height,
            k3: p.coefficients.k3,
            plane_depth: p.plane_depth,
        }
    }
}

/// How far (in bake texels, along the view ray) a relief fragment's depth-test depth is
/// pushed back when the face sees its surface edge-on, scaled by `1 − n_z` of the warped
/// tangent-space normal. Where two faces both show a surface, the one that sees it more
/// squarely (and so samples it more densely) wins the depth test instead of fighting with a
/// stretched edge-on view. Fragment depth only; the G-buffer's eye depth is the true one.
pub(crate) const OBLIQUE_DEPTH_BIAS: f32 = 2.0;

/// What decides the warp of a frame's faces.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WarpSpec {
    pub eye_world: DVec3,
    pub variant: Variant,
    pub lod: Lod,
    /// Radians one pixel of the raster drawn into subtends ([`crate::lod::pixel_angle`]).
    pub pixel_angle: f64,
    /// The same at the raster's corner, the smallest ([`crate::reuse::corner_pixel_angle`]).
    pub pixel_angle_min: f64,
    /// Reuse a warped image while no point moves more than this many pixels; 0: never.
    pub reuse_tolerance_px: f64,
}

/// What a texture set holds of one relief since its last warp, so that a later frame whose
/// eye is close enough can draw it again without warping ([`crate::reuse`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct LastWarp {
    valid: bool,
    /// Object-space eye of the warp.
    eye: DVec3,
    variant: Option<Variant>,
    /// The level of each first-layer face (in `ReliefGpu::faces` order).
    levels: [u32; 6],
    /// How far the eye may move from `eye` with the images reused (0: never), for
    /// `tolerance_px`.
    radius: f64,
    tolerance_px: f64,
    /// Indices into `ReliefGpu::faces` of the faces drawn.
    drawn: Vec<usize>,
    lod_range: [u32; 2],
    warped_bytes: u64,
}

/// One face's warp this frame: done on the CPU, or planned for the GPU (with the inset
/// texture of an inner plane).
enum Warped<'a> {
    Cpu(&'a WarpedFace),
    Gpu(&'a WarpPlan, Option<&'a ReliefTexture>),
}

/// Upload a CPU warp's target into the corner of a set's textures (packing the normal and
/// depth into the compact encoding on the way).
fn upload_warped(queue: &wgpu::Queue, tex: &mut SetTextures, w: &WarpedFace) {
    let size = wgpu::Extent3d {
        width: w.target_width,
        height: w.target_height,
        depth_or_array_layers: 1,
    };
    // One target's worth of `bytes_per_texel`-byte texels into `texture`'s corner.
    let upload = |texture: &wgpu::Texture, bytes: &[u8], bytes_per_texel: u32| {
        let layout = wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(bytes_per_texel * w.target_width),
            rows_per_image: Some(w.target_height),
        };
        queue.write_texture(texture.as_image_copy(), bytes, layout, size);
    };
    upload(&tex.color, bytemuck::cast_slice(w.color()), 4);
    tex.packed.pack(w.color(), w.normal_depth(), w.target_width as usize);
    upload(&tex.normal, bytemuck::cast_slice(&tex.packed.normal), 4);
    upload(&tex.depth, bytemuck::cast_slice(&tex.packed.depth), 2);
}

/// Pre-warp the faces of every relief visible from `spec.eye_world`, each at the level of
/// detail `spec.lod` picks, with `warpers` (one per relief, holding this set's CPU staging)
/// and upload them into texture set `set`; a relief whose set holds images warped for an
/// eye within the reuse radius (same variant and levels) is drawn from them unchanged. With
/// `gpu_warp` (the pipelines of [`Variant::Gpu`]), the warpers only plan and the GPU warps.
pub(crate) fn warp_and_upload(
    queue: &wgpu::Queue,
    gpu_warp: Option<&WarpPipelines>,
    reliefs: &[ReliefGpu],
    warpers: &mut [&mut Warper],
    set: usize,
    spec: WarpSpec,
    out: &mut Prepared,
) {
    let WarpSpec {
        eye_world,
        variant,
        lod,
        pixel_angle,
        pixel_angle_min,
        reuse_tolerance_px,
    } = spec;
    out.clear_frame();
    out.lod_range = [u32::MAX, 0];
    out.last.resize_with(reliefs.len(), LastWarp::default);
    let mut inputs = Vec::with_capacity(6);
    let mut layers = Vec::with_capacity(6);
    let mut visible = Vec::with_capacity(6);
    let mut visible_layers = Vec::with_capacity(6);
    let mut drawn = Vec::with_capacity(12);
    for (ri, (relief, warper)) in reliefs.iter().zip(warpers.iter_mut()).enumerate() {
        let Some(eye) = relief.object_eye(ri, eye_world, &mut out.warnings) else {
            out.last[ri].valid = false;
            continue;
        };
        let object = &relief.object;
        let b = &object.relief_box;
        // A face and its layers behind share the level (they are warped on the first
        // layer's frame); all have the same number of levels.
        let mut levels = [0u32; 6];
        for (k, fg) in relief.faces.iter().filter(|f| f.layer == 0).enumerate().take(6) {
            levels[k] = lod.pick(fg.levels.len() as u32, b.min, b.max(), b.texel_size, eye, pixel_angle);
        }
        let last = &mut out.last[ri];
        let same = last.variant == Some(variant) && last.levels == levels && last.tolerance_px == reuse_tolerance_px;
        if last.valid && reuse_tolerance_px > 0.0 && same && (eye - last.eye).length() <= last.radius {
            out.draw_last(ri);
            continue;
        }
        inputs.clear();
        layers.clear();
        let mut range = [u32::MAX, 0];
        for (fg, &k) in relief.faces.iter().filter(|f| f.layer == 0).zip(&levels) {
            let (_, tex) = object.level(fg.face, 0, k).expect("levels listed at upload");
            inputs.push((&fg.levels[k as usize], tex));
            layers.push(object.level(fg.face, 1, k).map(|(_, t)| t));
            range = [range[0].min(k), range[1].max(k)];
        }
        visible.clear();
        visible_layers.clear();
        drawn.clear();
        // First layers come before the layers behind in `faces`, so `drawn` lists the first
        // layers' results before the others', as `warp_layers` returns them.
        for (fi, fg) in relief.faces.iter().enumerate().filter(|(_, f)| f.relief_may_show(eye)) {
            if fg.layer == 0 {
                visible.push(fi);
            } else {
                let (_, tex) = object.level(fg.face, fg.layer, levels[fg.base]).expect("levels listed at upload");
                visible_layers.push((fg.base, tex));
            }
            drawn.push(fi);
        }
        let t0 = Instant::now();
        let results: Vec<Option<Warped<'_>>> = match gpu_warp {
            Some(_) => warper
                .plan_layers(&inputs, &visible, &visible_layers, eye)
                .map(|r| r.ok().filter(|(p, _)| !p.is_empty()).map(|(p, inner)| Warped::Gpu(p, inner)))
                .collect(),
            None => warper
                .warp_layers(&inputs, &layers, &visible, &visible_layers, eye, variant)
                .map(|r| r.ok().filter(|w| !w.is_empty()).map(Warped::Cpu))
                .collect(),
        };
        let mut t1 = Instant::now();
        let mut encoder = None;
        let last = &mut out.last[ri];
        last.drawn.clear();
        last.warped_bytes = 0;
        // Every drawn face's plane bounds the move; a face drawn from an inner plane (the
        // eye behind its plane) allows none.
        last.radius = f64::INFINITY;
        for (&fi, w) in drawn.iter().zip(results) {
            let Some(w) = w else { continue };
            let fg = &relief.faces[fi];
            let fs = &fg.sets[set];
            let place = match &w {
                Warped::Cpu(w) => Place::from(*w),
                Warped::Gpu(p, _) => Place::from(*p),
            };
            let (tw, th) = (place.target_width, place.target_height);
            let cap = (max_target(fg.frame.width), max_target(fg.frame.height));
            let mut tex = fs.fitting(&relief.device, &relief.layout, (tw, th), cap);
            let quad = match (&w, gpu_warp) {
                (Warped::Cpu(w), _) => {
                    upload_warped(queue, &mut tex, w);
                    covered_quad(w.color(), w.target_width, w.target_height)
                }
                (Warped::Gpu(plan, inner), Some(pipes)) => {
                    let group = relief.warp_group(queue, pipes, fi, set, &levels, *inner, plan);
                    let tex = &mut *tex;
                    let zbuf = tex.zbuf.get_or_insert_with(|| {
                        gpu_warp::zbuf(&relief.device, tex.color.width(), tex.color.height()).create_view(&Default::default())
                    });
                    let [color, normal, depth] = &tex.attachments;
                    let targets = WarpTargets {
                        color,
                        normal,
                        depth,
                        zbuf,
                    };
                    let enc = encoder.get_or_insert_with(|| relief.device.create_command_encoder(&Default::default()));
                    gpu_warp::encode(enc, pipes, &group, plan, targets);
                    // Not read back: the quad spans the whole target.
                    (tw > 0 && th > 0).then(|| Quad::whole([0, 0, tw, th]))
                }
                (Warped::Gpu(..), None) => unreachable!("plans are made only for the GPU warp"),
            };
            drop(tex);
            last.warped_bytes += tw as u64 * th as u64 * WARPED_TEXEL_BYTES;
            out.faces_warped += 1;
            let Some(quad) = quad else { continue };
            queue.write_buffer(&fs.uniform, 0, bytemuck::bytes_of(&relief.face_raw(&place, &quad)));
            fs.bands.store(quad.count, Ordering::Release);
            let radius = if place.plane_depth > 0.0 {
                0.0
            } else {
                max_eye_move(&fg.frame, eye, pixel_angle_min, reuse_tolerance_px)
            };
            last.radius = last.radius.min(radius);
            last.drawn.push(fi);
        }
        if let Some(enc) = encoder {
            // The warp's time is the GPU's: submitted and waited for here.
            queue.submit([enc.finish()]);
            let _ = relief.device.poll(wgpu::PollType::wait_indefinitely());
            t1 = Instant::now();
        }
        last.valid = reuse_tolerance_px > 0.0 && last.radius.is_finite();
        last.eye = eye;
        last.tolerance_px = reuse_tolerance_px;
        last.variant = Some(variant);
        last.levels = levels;
        last.lod_range = if range[0] > range[1] { [0, 0] } else { range };
        out.draw_last(ri);
        // For the GPU warp: planning, grid uploads, encoding and the GPU's work.
        out.warp_s += (t1 - t0).as_secs_f64();
        out.upload_s += t1.elapsed().as_secs_f64();
    }
    if out.lod_range[0] > out.lod_range[1] {
        out.lod_range = [0, 0];
    }
}

/// The faces of every relief visible from `eye_world`, for the ray-march (nothing to warp or
/// upload: the timings stay zero).
pub(crate) fn visible_faces(reliefs: &[ReliefGpu], eye_world: DVec3, out: &mut Prepared) {
    out.clear_frame();
    // The ray-march draws nothing into the texture sets: what they hold stays valid.
    for (ri, relief) in reliefs.iter().enumerate() {
        let Some(eye) = relief.object_eye(ri, eye_world, &mut out.warnings) else {
            continue;
        };
        for (fi, fg) in relief.faces.iter().enumerate() {
            // Every layer: the ray-march marches the layers behind the first too.
            if fg.marched_from(eye) {
                out.faces.push((ri, fi));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use relief_core::texel_codec::decode_target_normal;

    /// A target of `w` × `h` texels: covered in a disc, some skins, the rest empty.
    fn target(w: usize, h: usize) -> (Vec<[u8; 4]>, Vec<[f32; 4]>) {
        let mut color = vec![[0u8; 4]; w * h];
        let mut nd = vec![[0.0, 0.0, 1.0, 1.0]; w * h];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (2.0 * x as f32 / w as f32 - 1.0, 2.0 * y as f32 / h as f32 - 1.0);
                if u * u + v * v < 0.8 {
                    let i = y * w + x;
                    color[i] = [200, 100, 50, 255];
                    let z = (1.0 - u * u - v * v).max(0.0).sqrt();
                    let len = if (x + y) % 7 == 0 { SKIN_NORMAL_LENGTH } else { 0.9 };
                    nd[i] = [u * len, v * len, z * len, 0.5 * (1.0 - z)];
                }
            }
        }
        (color, nd)
    }

    #[test]
    fn packing_matches_the_scalar_codec_and_reuses_its_buffers() {
        let (w, h) = (67, 45);
        let (color, nd) = target(w, h);
        let mut packed = Packed::default();
        packed.pack(&color, &nd, w);
        for i in 0..w * h {
            let t = nd[i];
            if color[i][3] == 0 {
                assert_eq!(decode_target_normal(packed.normal[i]), ([0.0, 0.0, 1.0], false));
                assert_eq!(packed.depth[i], DEPTH_ONE);
                continue;
            }
            let skin = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt() > 1.5;
            assert_eq!(packed.normal[i], encode_target_normal([t[0], t[1], t[2]], skin));
            assert_eq!(decode_target_normal(packed.normal[i]).1, skin);
            assert_eq!(packed.depth[i], encode_depth(t[3]));
        }
        // A smaller target packs into the same allocation.
        let ptr = packed.normal.as_ptr();
        let (color, nd) = target(30, 20);
        packed.pack(&color, &nd, 30);
        assert_eq!(packed.normal.len(), 600);
        assert_eq!(packed.normal.as_ptr(), ptr);
    }

    /// How long packing a 1024² target takes, in parallel and on one thread (run with
    /// `--ignored --no-capture`).
    #[test]
    #[ignore]
    fn packing_time() {
        let (w, h) = (1024, 1024);
        let (color, nd) = target(w, h);
        let mut packed = Packed::default();
        packed.pack(&color, &nd, w);
        let time = |packed: &mut Packed| {
            let t0 = Instant::now();
            for _ in 0..20 {
                packed.pack(&color, &nd, w);
            }
            t0.elapsed().as_secs_f64() * 1e3 / 20.0
        };
        let parallel = time(&mut packed);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let single = one.install(|| time(&mut packed));
        eprintln!(
            "pack 1024²: {parallel:.2} ms on {} threads, {single:.2} ms on one",
            rayon::current_num_threads()
        );
    }
}
