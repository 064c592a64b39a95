//! GPU per-pixel relief mapping: the comparison method to the CPU pre-warp. The fragment
//! shader (`shaders/raymarch.wgsl`) ray-marches each visible baked face's depth map, linear
//! search then binary refinement (Policarpo, Oliveira and Comba 2005), and shades the hit
//! with the baked colour and normal through the shared lighting WGSL.
//!
//! Every depth layer of a face is marched, the layers behind the first too (after Policarpo
//! and Oliveira 2006, several depth layers per texel): a layer texel stores only the depth of
//! the surface its rays *enter* (docs/format.md, "Layers"), not where they leave the solid
//! again, so each layer is marched as a height field of its own, and the nearest hit over
//! every face and layer wins (on a layer behind the first, only a hit whose baked normal
//! faces the ray). Each layer's search covers only the part of the ray within that layer's
//! depth range and the rectangle of its covered texels: N equal linear steps
//! ([`Search::Steps`], the default, the same steps as a search of the whole box), or steps
//! of a texel ([`Search::Texels`]) taken only where the layer's tile pyramid of depth bounds
//! (built here at upload, [`tile_pyramid`]) says the ray can meet the surface.
//!
//! The baked textures are uploaded once per relief object, the first time a frame asks for
//! ray-marching, into texture arrays with one array layer per baked (face, layer) (colour
//! RGBA8 sRGB, the normal as octahedral RG16Uint ([`relief_core::texel_codec`]), and an RG32F
//! height map (coverage · depth, coverage)), and the tile pyramids (RG32F, a mip level per
//! pyramid level); the object's uniform holds the face frames, per
//! face the slots of its layers (array layer, depth range, covered rectangle) and the model
//! matrix, so nothing is warped or uploaded per frame. See docs/render.md.

use glam::{DVec3, Mat3, Mat4, Vec3};
use relief_core::texel_codec::encode_oct;
use relief_core::{FaceFrame, MAX_LAYERS};
use serde::Serialize;

use crate::device::Gpu;
use crate::error::RenderError;
use crate::relief_gpu::ReliefGpu;

/// How the ray-march searches each layer's height field along a ray before the bisection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Search {
    /// This many equal steps through the box along the ray (the classic linear search: a
    /// part thinner than a step can be stepped over).
    Steps(u32),
    /// Steps of at most a texel across the face (and 8 texels of depth), taken only where
    /// the ray can meet the surface: a walk over tiles of 8 × 8 texels skips each tile's
    /// part of the ray that lies in front of (or far behind) the depths its texels hold.
    Texels,
}

/// The search and refinement of the ray-march: `search` through the box along the ray,
/// then `binary_steps` bisections of the bracket it found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct RayMarch {
    pub search: Search,
    pub binary_steps: u32,
}

impl Default for RayMarch {
    fn default() -> RayMarch {
        RayMarch {
            search: Search::Steps(RayMarch::DEFAULT_LINEAR_STEPS),
            binary_steps: RayMarch::DEFAULT_BINARY_STEPS,
        }
    }
}

/// The side, in texels, of the tiles whose depth bounds [`Search::Texels`] walks.
pub const TILE: u32 = 8;

impl RayMarch {
    pub const DEFAULT_LINEAR_STEPS: u32 = 32;
    pub const DEFAULT_BINARY_STEPS: u32 = 6;
    pub const MAX_LINEAR_STEPS: u32 = 4096;
    pub const MAX_BINARY_STEPS: u32 = 32;

    /// `linear_steps` equal linear steps and the default binary steps.
    pub fn with_steps(linear_steps: u32) -> RayMarch {
        RayMarch {
            search: Search::Steps(linear_steps),
            ..RayMarch::default()
        }
    }

    /// Whether the step counts are usable (at least one linear step, bounded loops).
    pub fn check(&self) -> Result<(), RenderError> {
        if let Search::Steps(steps) = self.search {
            if !(1..=RayMarch::MAX_LINEAR_STEPS).contains(&steps) {
                return Err(RenderError::LinearSteps { steps });
            }
        }
        if self.binary_steps > RayMarch::MAX_BINARY_STEPS {
            return Err(RenderError::BinarySteps { steps: self.binary_steps });
        }
        Ok(())
    }
}

impl std::fmt::Display for RayMarch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.search {
            Search::Steps(n) => write!(f, "{n} linear + {} binary steps", self.binary_steps),
            Search::Texels => write!(f, "texel steps + {} binary steps", self.binary_steps),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct FaceDataRaw {
    to_u: [f32; 4],
    to_v: [f32; 4],
    to_s: [f32; 4],
    tangent: [f32; 4],
    bitangent: [f32; 4],
    normal: [f32; 4],
    params: [f32; 4],
    plane: [f32; 4],
}

/// Slots of the uniform's layer table: [`MAX_LAYERS`] per face.
const SLOTS: usize = 6 * MAX_LAYERS;

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct MarchObjectRaw {
    model: [[f32; 4]; 4],
    inverse: [[f32; 4]; 4],
    box_min: [f32; 4],
    box_max: [f32; 4],
    faces: [FaceDataRaw; 6],
    /// Per face k, its layers l at `k · MAX_LAYERS + l`.
    slots: [SlotRaw; SLOTS],
}

/// One (face, layer) of the uniform: where it is in the texture arrays and the box in face
/// coordinates outside which the ray-march finds no surface of it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct SlotRaw {
    /// Texture array layer, least and greatest depth of the layer's covered texels, unused.
    layer_depths: [f32; 4],
    /// The (u, v) rectangle (texels: u0, v0, u1, v1) the surface reconstructed from the
    /// covered texels can reach: their centres' 2×2 footprints, and half a texel more.
    rect: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MarchParamsRaw {
    pub steps: [u32; 4],
}

impl MarchParamsRaw {
    pub fn new(m: &RayMarch) -> MarchParamsRaw {
        // The search itself is the pipeline's (raymarch.wgsl's TEXEL_SEARCH).
        let linear = match m.search {
            Search::Steps(n) => n,
            Search::Texels => 0,
        };
        MarchParamsRaw {
            steps: [linear, m.binary_steps, 0, 0],
        }
    }
}

/// The ray-march resources of one relief object (group 1 of the ray-march pipeline): one
/// uniform with every face's frame and its layers' slots, and three texture arrays with an
/// array layer per baked (face, layer).
pub(crate) struct MarchObject {
    pub bind_group: wgpu::BindGroup,
    _textures: [wgpu::Texture; 4],
    uniform: wgpu::Buffer,
}

/// The affine map from object space to one face coordinate: `dot(axis, x) + w` with
/// `axis = e / |e|²` and `w = −origin·axis`.
fn row(e: DVec3, origin: DVec3) -> [f32; 4] {
    let axis = e / e.length_squared();
    [axis.x as f32, axis.y as f32, axis.z as f32, (-origin.dot(axis)) as f32]
}

/// The uniform's record of a face with `layers` baked layers (0: not baked).
fn face_raw(relief: &ReliefGpu, frame: &FaceFrame, layers: u32) -> FaceDataRaw {
    let lin = Mat3::from_mat4(relief.model.as_mat4());
    let (t, bt, n) = frame.tangent_frame();
    let world = |d: DVec3| (lin * d.as_vec3()).normalize_or(Vec3::Z).extend(0.0).to_array();
    let nrm = frame.normal;
    FaceDataRaw {
        to_u: row(frame.a, frame.origin),
        to_v: row(frame.b, frame.origin),
        to_s: row(frame.f, frame.origin),
        tangent: world(t),
        bitangent: world(bt),
        normal: world(n),
        params: [
            frame.width as f32,
            frame.height as f32,
            (frame.a.length() / frame.depth_extent()) as f32,
            layers as f32,
        ],
        plane: [nrm.x as f32, nrm.y as f32, nrm.z as f32, nrm.dot(frame.origin) as f32],
    }
}

/// A layer's slot: its texture array layer, and the depth range and rectangle of its covered
/// texels (the shader searches the ray only where it can meet them; an empty layer gets
/// depths beyond the box and a rectangle beside the face, so no search).
fn slot(array_layer: u32, tex: &relief_core::ReliefTexture) -> SlotRaw {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    let (mut i0, mut j0, mut i1, mut j1) = (u32::MAX, u32::MAX, 0, 0);
    for (n, (c, nd)) in tex.color.iter().zip(&tex.normal_depth).enumerate() {
        if c[3] > 0 {
            let (i, j) = (n as u32 % tex.width, n as u32 / tex.width);
            (lo, hi) = (lo.min(nd[3]), hi.max(nd[3]));
            (i0, j0, i1, j1) = (i0.min(i), j0.min(j), i1.max(i), j1.max(j));
        }
    }
    if lo > hi {
        return SlotRaw {
            layer_depths: [array_layer as f32, 2.0, 2.0, 0.0],
            rect: [0.0, 0.0, -1.0, -1.0],
        };
    }
    // Texel i's centre is at u = i + ½; the footprint of a point reaches the centres within
    // a texel of it.
    SlotRaw {
        layer_depths: [array_layer as f32, lo, hi, 0.0],
        rect: [i0 as f32 - 1.0, j0 as f32 - 1.0, i1 as f32 + 2.0, j1 as f32 + 2.0],
    }
}

/// The depth bounds of a layer's tiles for [`Search::Texels`]: per tile of [`TILE`]² texels
/// (`tiles_w` across, row by row), the least and greatest depth of the covered texels whose
/// 2×2 footprint reaches into the tile (its own and one texel more on each side, clamped to
/// the face as the shader clamps its loads), or (2, −1) where none does.
fn tile_bounds(tex: &relief_core::ReliefTexture, tiles_w: u32, tiles_h: u32) -> Vec<[f32; 2]> {
    let (w, h) = (tex.width as i64, tex.height as i64);
    let t = TILE as i64;
    let mut out = vec![EMPTY_BOUNDS; (tiles_w * tiles_h) as usize];
    for tj in 0..tiles_h as i64 {
        for ti in 0..tiles_w as i64 {
            let mut b = EMPTY_BOUNDS;
            for j in (tj * t - 1).max(0)..(tj * t + t + 1).min(h) {
                for i in (ti * t - 1).max(0)..(ti * t + t + 1).min(w) {
                    let n = (j * w + i) as usize;
                    if tex.color[n][3] > 0 {
                        let d = tex.normal_depth[n][3];
                        b = [b[0].min(d), b[1].max(d)];
                    }
                }
            }
            out[(tj * tiles_w as i64 + ti) as usize] = b;
        }
    }
    out
}

/// Depth bounds of no surface: the least above the greatest.
const EMPTY_BOUNDS: [f32; 2] = [2.0, -1.0];

/// The sizes of a pyramid's levels on a `w` × `h` grid: the grid itself, then each level
/// half the one below (at least 1) up to a single cell. One per mip level of `tile_tex`.
fn pyramid_sizes(w: u32, h: u32) -> Vec<(u32, u32)> {
    let mut sizes = vec![(w, h)];
    while let Some(&(lw, lh)) = sizes.last().filter(|l| l.0 > 1 || l.1 > 1) {
        sizes.push(((lw / 2).max(1), (lh / 2).max(1)));
    }
    sizes
}

/// The tile pyramid of a layer: level 0 its [`tile_bounds`] on a `w` × `h` grid (powers of
/// two), each level above at the next of [`pyramid_sizes`], each cell the union of the cells
/// below it, up to a single cell.
fn tile_pyramid(tex: &relief_core::ReliefTexture, w: u32, h: u32) -> Vec<(u32, u32, Vec<[f32; 2]>)> {
    let sizes = pyramid_sizes(w, h);
    let mut levels = vec![(w, h, tile_bounds(tex, w, h))];
    for &(nw, nh) in &sizes[1..] {
        let (lw, _, below) = levels.last().expect("level 0 is there");
        let lw = *lw;
        let mut up = vec![EMPTY_BOUNDS; (nw * nh) as usize];
        for (n, b) in below.iter().enumerate() {
            let (x, y) = (n as u32 % lw, n as u32 / lw);
            let u = &mut up[((y / 2).min(nh - 1) * nw + (x / 2).min(nw - 1)) as usize];
            *u = [u[0].min(b[0]), u[1].max(b[1])];
        }
        levels.push((nw, nh, up));
    }
    levels
}

/// The tile grid of faces up to `width` × `height` texels: [`TILE`]² tiles, rounded up to
/// powers of two so that each pyramid level halves it exactly.
fn tile_grid(width: u32, height: u32) -> (u32, u32) {
    (width.div_ceil(TILE).next_power_of_two(), height.div_ceil(TILE).next_power_of_two())
}

impl MarchObject {
    /// Write this frame's eye-relative model matrix and its inverse (the first two fields
    /// of the uniform), from the f64 model with the eye subtracted.
    pub fn update(&self, queue: &wgpu::Queue, relief: &ReliefGpu, camera: &crate::Camera) {
        let rel = camera.relative(&relief.model);
        let both = [rel.as_mat4().to_cols_array_2d(), rel.inverse().as_mat4().to_cols_array_2d()];
        queue.write_buffer(&self.uniform, 0, bytemuck::cast_slice(&both));
    }

    /// Upload every baked face of `relief` (once).
    pub fn new(gpu: &Gpu, relief: &ReliefGpu, layout: &wgpu::BindGroupLayout) -> MarchObject {
        use wgpu::util::DeviceExt;
        let device = &gpu.device;
        let object = &relief.object;
        let b = &object.relief_box;
        let mut raw = MarchObjectRaw {
            // Written per frame, eye-relative (`update`).
            model: Mat4::IDENTITY.to_cols_array_2d(),
            inverse: Mat4::IDENTITY.to_cols_array_2d(),
            box_min: [b.min.x as f32, b.min.y as f32, b.min.z as f32, b.texel_size as f32],
            box_max: b.max().as_vec3().extend(TILE as f32).to_array(),
            faces: Default::default(),
            slots: [SlotRaw::default(); SLOTS],
        };
        for (k, frame) in b.frames().iter().enumerate() {
            raw.faces[k] = face_raw(relief, frame, object.layer_count(frame.face));
        }
        // Every baked (face, layer), one array layer each: first layers, then layers behind.
        let bases: Vec<_> = object.bases().collect();
        let layers = bases.len().max(1) as u32;
        let width = bases.iter().map(|(_, _, t)| t.width).max().unwrap_or(1);
        let height = bases.iter().map(|(_, _, t)| t.height).max().unwrap_or(1);
        let make = |label: &str, format, width, height| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: layers,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        };
        let color = make("march colour", wgpu::TextureFormat::Rgba8UnormSrgb, width, height);
        let normal = make("march normal", wgpu::TextureFormat::Rg16Uint, width, height);
        let height_tex = make("march height", wgpu::TextureFormat::Rg32Float, width, height);
        let (tiles_w, tiles_h) = tile_grid(width, height);
        let tile_tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("march tiles"),
            size: wgpu::Extent3d {
                width: tiles_w,
                height: tiles_h,
                depth_or_array_layers: layers,
            },
            mip_level_count: pyramid_sizes(tiles_w, tiles_h).len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rg32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (array_layer, &(face, layer, tex)) in bases.iter().enumerate() {
            let k = b.frames().iter().position(|f| f.face == face).expect("a face of the box");
            raw.slots[k * MAX_LAYERS + layer as usize] = slot(array_layer as u32, tex);
            // The normal in the compact encoding (octahedral, 2 × 16 bits); depth is in the
            // height map.
            let normals: Vec<[u16; 2]> = tex.normal_depth.iter().map(|nd| encode_oct([nd[0], nd[1], nd[2]])).collect();
            let heights: Vec<[f32; 2]> = tex
                .color
                .iter()
                .zip(&tex.normal_depth)
                .map(|(c, nd)| {
                    let cov = c[3] as f32 / 255.0;
                    [cov * nd[3], cov]
                })
                .collect();
            let write = |t: &wgpu::Texture, data: &[u8], bytes_per_texel: u32, width: u32, height: u32, mip_level: u32| {
                gpu.queue.write_texture(
                    wgpu::TexelCopyTextureInfo {
                        texture: t,
                        mip_level,
                        origin: wgpu::Origin3d {
                            x: 0,
                            y: 0,
                            z: array_layer as u32,
                        },
                        aspect: wgpu::TextureAspect::All,
                    },
                    data,
                    wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(bytes_per_texel * width),
                        rows_per_image: Some(height),
                    },
                    wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
                );
            };
            write(&color, bytemuck::cast_slice(&tex.color), 4, tex.width, tex.height, 0);
            write(&normal, bytemuck::cast_slice(&normals), 4, tex.width, tex.height, 0);
            write(&height_tex, bytemuck::cast_slice(&heights), 8, tex.width, tex.height, 0);
            for (level, (w, h, bounds)) in tile_pyramid(tex, tiles_w, tiles_h).iter().enumerate() {
                write(&tile_tex, bytemuck::cast_slice(bounds), 8, *w, *h, level as u32);
            }
        }
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("march object"),
            contents: bytemuck::bytes_of(&raw),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let array = wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        };
        let views = [&color, &normal, &height_tex, &tile_tex].map(|t| t.create_view(&array));
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("march object"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&views[0]),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&views[1]),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&views[2]),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::TextureView(&views[3]),
                },
            ],
        });
        MarchObject {
            bind_group,
            _textures: [color, normal, height_tex, tile_tex],
            uniform,
        }
    }
}

/// GPU bytes the ray-march textures of an object take: one array layer per baked (face,
/// layer), the layers behind the first included, each the size of the largest face, colour
/// RGBA8 + octahedral normal RG16Uint + height RG32F per texel, and RG32F depth bounds per
/// tile of 8 × 8 texels.
pub fn raymarch_texture_bytes(object: &relief_core::ReliefObject) -> u64 {
    let w = object.bases().map(|(_, _, t)| t.width).max().unwrap_or(1);
    let h = object.bases().map(|(_, _, t)| t.height).max().unwrap_or(1);
    let (tw, th) = tile_grid(w, h);
    let tiles: u64 = pyramid_sizes(tw, th).iter().map(|&(lw, lh)| lw as u64 * lh as u64).sum();
    object.bases().count().max(1) as u64 * (w as u64 * h as u64 * (4 + 4 + 8) + tiles * 8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use relief_core::testing::sample_object;
    use relief_core::ReliefTexture;

    #[test]
    fn texture_bytes_count_every_layer_behind_the_first_and_the_tiles() {
        // Three faces and two layers behind +x: five array layers of the largest face.
        let object = sample_object();
        let (w, h) = object.faces.values().fold((0, 0), |(w, h), t| (w.max(t.width), h.max(t.height)));
        assert_eq!(object.bases().count(), 5);
        let tiles: u64 = {
            let (tw, th) = tile_grid(w, h);
            let levels = tile_pyramid(&ReliefTexture::empty(w, h), tw, th);
            levels.iter().map(|(lw, lh, _)| (lw * lh) as u64).sum()
        };
        assert_eq!(raymarch_texture_bytes(&object), 5 * (w as u64 * h as u64 * 16 + tiles * 8));
    }

    /// A 37 × 21 layer (not a multiple of the tile) with scattered covered texels.
    fn scattered() -> ReliefTexture {
        let mut t = ReliefTexture::empty(37, 21);
        let mut x = 7u32;
        for n in 0..t.color.len() {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            if (x >> 16).is_multiple_of(5) {
                t.color[n][3] = 255;
                t.normal_depth[n][3] = ((x >> 8) % 1000) as f32 / 1000.0;
            }
        }
        t
    }

    #[test]
    fn a_tile_bounds_every_covered_texel_its_footprints_reach_and_nothing_else() {
        let t = scattered();
        let (tw, th) = tile_grid(t.width, t.height);
        assert_eq!((tw, th), (8, 4), "37 / 8 → 5 → 8 tiles across, 21 / 8 → 3 → 4 down");
        let bounds = tile_bounds(&t, tw, th);
        for tj in 0..th as i64 {
            for ti in 0..tw as i64 {
                // Brute force: every texel whose centre lies within a texel of the tile's
                // square [8·ti, 8·ti + 8] (the 2×2 footprints of its points).
                let t8 = TILE as i64;
                let mut want = EMPTY_BOUNDS;
                for j in 0..t.height as i64 {
                    for i in 0..t.width as i64 {
                        let (cu, cv) = (i as f64 + 0.5, j as f64 + 0.5);
                        let near = cu > (ti * t8) as f64 - 1.0 && cu < (ti * t8 + t8) as f64 + 1.0;
                        let near = near && cv > (tj * t8) as f64 - 1.0 && cv < (tj * t8 + t8) as f64 + 1.0;
                        let n = (j * t.width as i64 + i) as usize;
                        if near && t.color[n][3] > 0 {
                            let d = t.normal_depth[n][3];
                            want = [want[0].min(d), want[1].max(d)];
                        }
                    }
                }
                assert_eq!(bounds[(tj * tw as i64 + ti) as usize], want, "tile ({ti}, {tj})");
            }
        }
        assert!(bounds.contains(&EMPTY_BOUNDS), "tiles past the face hold nothing");
    }

    #[test]
    fn each_pyramid_level_is_the_union_of_the_cells_below_up_to_one_cell() {
        let t = scattered();
        let (tw, th) = tile_grid(t.width, t.height);
        let levels = tile_pyramid(&t, tw, th);
        let dims: Vec<_> = levels.iter().map(|l| (l.0, l.1)).collect();
        assert_eq!(dims, vec![(8, 4), (4, 2), (2, 1), (1, 1)]);
        let base = &levels[0].2;
        for (k, (w, h, cells)) in levels.iter().enumerate() {
            let f = 1u32 << k;
            for cj in 0..*h {
                for ci in 0..*w {
                    let mut want = EMPTY_BOUNDS;
                    for y in 0..th {
                        for x in 0..tw {
                            if (x / f).min(w - 1) == ci && (y / f).min(h - 1) == cj {
                                let b = base[(y * tw + x) as usize];
                                want = [want[0].min(b[0]), want[1].max(b[1])];
                            }
                        }
                    }
                    assert_eq!(cells[(cj * w + ci) as usize], want, "level {k} cell ({ci}, {cj})");
                }
            }
        }
        let top = levels.last().unwrap().2[0];
        let covered = t.color.iter().zip(&t.normal_depth).filter(|(c, _)| c[3] > 0).map(|(_, nd)| nd[3]);
        let all = covered.fold(EMPTY_BOUNDS, |b, d| [b[0].min(d), b[1].max(d)]);
        assert_eq!(top, all, "the top cell bounds the whole layer");
    }

    #[test]
    fn a_slot_bounds_the_covered_texels_and_an_empty_layer_bounds_nothing() {
        let mut t = ReliefTexture::empty(8, 6);
        for (i, j, s) in [(2u32, 1u32, 0.25f32), (5, 3, 0.75), (3, 4, 0.5)] {
            let n = (j * 8 + i) as usize;
            t.color[n][3] = 255;
            t.normal_depth[n][3] = s;
        }
        let s = slot(7, &t);
        assert_eq!(s.layer_depths, [7.0, 0.25, 0.75, 0.0]);
        // Texels 2..=5 across, 1..=4 down, their footprints and half a texel more.
        assert_eq!(s.rect, [1.0, 0.0, 7.0, 6.0]);
        let empty = slot(3, &ReliefTexture::empty(8, 6));
        assert!(empty.layer_depths[1] > 1.0 && empty.rect[2] < empty.rect[0]);
    }
}
