//! The GPU pre-warp (variant [`Variant::Gpu`](relief_warp::Variant::Gpu)): the one-pass
//! warp's rules run as a render pass (`shaders/warp.wgsl`) into the same warped-face
//! textures the draw samples.
//!
//! What it is given comes from relief-warp, so that the two warps cannot drift apart: the
//! per-frame plan of each face ([`relief_warp::Warper::plan_layers`]: the plane, inner
//! planes included, the placement, the position maps, the join thresholds) and each source
//! texture's prepared grid ([`relief_warp::prepared_grid`]: covered texels, ghosts, lone
//! texels, where the layer behind covers), which does not depend on the eye and is uploaded
//! once per face, layer and level the first time a frame draws it (an inner plane's inset
//! grid, which depends on the eye, is written per frame it is used); and for a first layer
//! its skins' numbers ([`relief_warp::SkinTerms`]). Cells are drawn as triangles, torn
//! cells' corners as points, torn cells with four covered corners as skins carved by the
//! other faces' grids; occlusion is a depth test on the warped depth, so the adapter needs
//! no optional feature. See docs/render.md, "The GPU warp".
//!
//! This file owns the pipelines, the grid textures, the per-set warp state and the encoding
//! of one face's warp. Which faces are warped, and when an image is reused, is
//! `relief_gpu.rs`'s, as for the CPU variants.

use std::sync::Arc;

use relief_core::texel_codec::{encode_depth, encode_oct, encode_target_normal, DEPTH_ONE};
use relief_core::ReliefTexture;
use relief_warp::{prepared_grid, GridTexel, WarpPlan};

const WARP_WGSL: &str = include_str!("shaders/warp.wgsl");
const TEXEL_CODEC_WGSL: &str = include_str!("shaders/texel_codec.wgsl");

/// Depth format of the warp's occlusion test.
const ZBUF_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The colour target's view the warp writes through: raw sRGB bytes, interpolated as the CPU
/// warp interpolates them (the texture itself is Rgba8UnormSrgb for the draw).
pub(crate) const RAW_COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Bytes per grid texel on the GPU: colour RGBA8, then octahedral normal, depth and flags
/// (Rgba16Uint).
const GRID_TEXEL_BYTES: u64 = 4 + 8;

const FLAG_OK: u16 = 1;
const FLAG_GHOST: u16 = 2;
const FLAG_ISOLATED: u16 = 4;
const FLAG_BEHIND: u16 = 8;
/// Carving faces a skin is tested against: the object's other five.
const CARVERS: usize = 5;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct WarpRaw {
    map_u: [f32; 4],
    map_v: [f32; 4],
    joins: [f32; 4],
    params: [f32; 4],
    size: [u32; 4],
    rect: [u32; 4],
    /// Skins: the plane's axes a, b, f (w: skins on, k3, unused), their tangent-space
    /// lengths, and the carvers (relief_warp::SkinTerms).
    skin_a: [f32; 4],
    skin_b: [f32; 4],
    skin_f: [f32; 4],
    skin_texel: [f32; 4],
    carvers: [CarverRaw; CARVERS],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct CarverRaw {
    /// xyz: offset; w: tolerance.
    offset: [f32; 4],
    /// xyz: du; w: width in texels (0: no carver).
    du: [f32; 4],
    /// xyz: dv; w: height in texels.
    dv: [f32; 4],
    df: [f32; 4],
}

/// The warp's pipelines (cells as triangles, splats as points, skins as triangles) and their
/// bind group layout.
pub(crate) struct WarpPipelines {
    layout: wgpu::BindGroupLayout,
    cells: wgpu::RenderPipeline,
    splats: wgpu::RenderPipeline,
    skins: wgpu::RenderPipeline,
    /// What an unused carver binding reads.
    none: wgpu::TextureView,
}

impl WarpPipelines {
    pub(crate) fn new(device: &wgpu::Device) -> WarpPipelines {
        let texture = |binding, sample_type| wgpu::BindGroupLayoutEntry {
            binding,
            // The grids are read per vertex, the carvers' per skin fragment.
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type,
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gpu warp"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                texture(1, wgpu::TextureSampleType::Float { filterable: false }),
                texture(2, wgpu::TextureSampleType::Uint),
                texture(3, wgpu::TextureSampleType::Uint),
                texture(4, wgpu::TextureSampleType::Uint),
                texture(5, wgpu::TextureSampleType::Uint),
                texture(6, wgpu::TextureSampleType::Uint),
                texture(7, wgpu::TextureSampleType::Uint),
            ],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("warp.wgsl"),
            source: wgpu::ShaderSource::Wgsl(format!("{TEXEL_CODEC_WGSL}\n{WARP_WGSL}").into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gpu warp"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let targets = [
            target(RAW_COLOR_FORMAT),
            target(wgpu::TextureFormat::Rg16Uint),
            target(wgpu::TextureFormat::R16Uint),
        ];
        let pipeline = |label: &str, entry: &str, fragment: &str, topology| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fragment),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                primitive: wgpu::PrimitiveState {
                    topology,
                    // Target y grows downward, NDC y upward: a cell's triangles, counter-
                    // clockwise in the target, are clockwise here. Folds are back faces.
                    front_face: wgpu::FrontFace::Cw,
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: ZBUF_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        // A grid of one texel, read by the carver bindings no face fills.
        let none = Grid::new(device, 0, 0);
        WarpPipelines {
            cells: pipeline("gpu warp cells", "vs_cell", "fs", wgpu::PrimitiveTopology::TriangleList),
            splats: pipeline("gpu warp splats", "vs_splat", "fs", wgpu::PrimitiveTopology::PointList),
            skins: pipeline("gpu warp skins", "vs_skin", "fs_skin", wgpu::PrimitiveTopology::TriangleList),
            none: none.data.create_view(&Default::default()),
            layout,
        }
    }
}

/// One source texture's prepared grid on the GPU: `(w + 2) × (h + 2)` texels.
pub(crate) struct Grid {
    width: u32,
    height: u32,
    color: wgpu::Texture,
    data: wgpu::Texture,
}

/// CPU buffers a grid is prepared and packed in, reused from upload to upload.
#[derive(Default)]
pub(crate) struct GridScratch {
    texels: Vec<GridTexel>,
    color: Vec<[u8; 4]>,
    data: Vec<[u16; 4]>,
}

impl Grid {
    /// A grid of textures for a `w × h` source (never written yet).
    fn new(device: &wgpu::Device, w: u32, h: u32) -> Grid {
        let make = |label, format| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w + 2,
                    height: h + 2,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        };
        Grid {
            width: w,
            height: h,
            color: make("warp grid colour", RAW_COLOR_FORMAT),
            data: make("warp grid data", wgpu::TextureFormat::Rgba16Uint),
        }
    }

    /// The prepared grid of `tex` ([`prepared_grid`], with `feather`, marking where `behind`
    /// covers) in a new grid.
    pub(crate) fn upload(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        tex: &ReliefTexture,
        feather: bool,
        behind: Option<&ReliefTexture>,
        scratch: &mut GridScratch,
    ) -> Grid {
        let grid = Grid::new(device, tex.width, tex.height);
        grid.write(queue, tex, feather, behind, scratch);
        grid
    }

    /// Write the prepared grid of `tex` (of this grid's size) into the textures.
    fn write(&self, queue: &wgpu::Queue, tex: &ReliefTexture, feather: bool, behind: Option<&ReliefTexture>, scratch: &mut GridScratch) {
        prepared_grid(tex, feather, behind, &mut scratch.texels);
        scratch.color.clear();
        scratch.data.clear();
        for t in &scratch.texels {
            scratch.color.push(t.color);
            let [u, v] = encode_oct([t.nd[0], t.nd[1], t.nd[2]]);
            let flag = |on: bool, f: u16| if on { f } else { 0 };
            let flags = flag(t.ok, FLAG_OK) | flag(t.ghost, FLAG_GHOST) | flag(t.isolated, FLAG_ISOLATED) | flag(t.behind, FLAG_BEHIND);
            let depth = if t.ok { encode_depth(t.nd[3]) } else { DEPTH_ONE };
            scratch.data.push([u, v, depth, flags]);
        }
        let (gw, gh) = (self.width + 2, self.height + 2);
        let size = wgpu::Extent3d {
            width: gw,
            height: gh,
            depth_or_array_layers: 1,
        };
        let layout = |bytes_per_texel: u32| wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(bytes_per_texel * gw),
            rows_per_image: Some(gh),
        };
        queue.write_texture(self.color.as_image_copy(), bytemuck::cast_slice(&scratch.color), layout(4), size);
        queue.write_texture(self.data.as_image_copy(), bytemuck::cast_slice(&scratch.data), layout(8), size);
    }

    /// GPU bytes of the grid.
    pub(crate) fn bytes(&self) -> u64 {
        (self.width as u64 + 2) * (self.height as u64 + 2) * GRID_TEXEL_BYTES
    }
}

/// The warp state of one texture set of one face: the uniform of its plan, the inset grid of
/// an inner plane (rewritten each frame it is used), and the bind groups of the grids drawn
/// from and carved by, made once per combination and kept (a few).
pub(crate) struct WarpSet {
    uniform: wgpu::Buffer,
    inner: Option<Arc<Grid>>,
    /// (grid identities: own, then the carvers'; the bind group).
    groups: Vec<([usize; 1 + CARVERS], wgpu::BindGroup)>,
}

/// Bind groups a set keeps: the combinations of levels a few frames draw.
const GROUPS_KEPT: usize = 8;

impl WarpSet {
    pub(crate) fn new(device: &wgpu::Device) -> WarpSet {
        WarpSet {
            uniform: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gpu warp"),
                size: std::mem::size_of::<WarpRaw>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            inner: None,
            groups: Vec::new(),
        }
    }

    /// The bind group of `own` (the grid warped) with `carvers` (the first up to five that
    /// are present), made the first time this combination is drawn.
    pub(crate) fn group(
        &mut self,
        device: &wgpu::Device,
        pipes: &WarpPipelines,
        own: Arc<Grid>,
        carvers: [Option<Arc<Grid>>; 6],
    ) -> wgpu::BindGroup {
        let mut bound: [Option<Arc<Grid>>; CARVERS] = Default::default();
        for (slot, g) in bound.iter_mut().zip(carvers.into_iter().flatten()) {
            *slot = Some(g);
        }
        let id = |g: &Arc<Grid>| Arc::as_ptr(g) as usize;
        let mut key = [id(&own); 1 + CARVERS];
        for (k, g) in key[1..].iter_mut().zip(&bound) {
            *k = g.as_ref().map_or(0, id);
        }
        if let Some((_, g)) = self.groups.iter().find(|(k, _)| *k == key) {
            return g.clone();
        }
        let cv = own.color.create_view(&Default::default());
        let dv = own.data.create_view(&Default::default());
        let carver_views: Vec<wgpu::TextureView> = bound
            .iter()
            .map(|g| {
                g.as_ref()
                    .map_or_else(|| pipes.none.clone(), |g| g.data.create_view(&Default::default()))
            })
            .collect();
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: self.uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&cv),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(&dv),
            },
        ];
        for (n, v) in carver_views.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry {
                binding: 3 + n as u32,
                resource: wgpu::BindingResource::TextureView(v),
            });
        }
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gpu warp"),
            layout: &pipes.layout,
            entries: &entries,
        });
        if self.groups.len() >= GROUPS_KEPT {
            self.groups.remove(0);
        }
        self.groups.push((key, group.clone()));
        group
    }

    /// This set's inner grid with the inset grid of `inset` (an inner plane's texture, the
    /// layer right behind marked from `behind`) written into it now; remade only when the
    /// size changes.
    pub(crate) fn inner_grid(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        inset: &ReliefTexture,
        feather: bool,
        behind: Option<&ReliefTexture>,
        scratch: &mut GridScratch,
    ) -> Arc<Grid> {
        let fits = self
            .inner
            .as_ref()
            .is_some_and(|g| g.width == inset.width && g.height == inset.height);
        if !fits {
            self.inner = Some(Arc::new(Grid::new(device, inset.width, inset.height)));
        }
        let grid = self.inner.clone().expect("made above");
        grid.write(queue, inset, feather, behind, scratch);
        grid
    }

    /// Write `plan` into the uniform.
    pub(crate) fn write_plan(&self, queue: &wgpu::Queue, plan: &WarpPlan) {
        let m = |a: &relief_warp::AxisTerms| [a.k, a.k3, a.scale, a.offset];
        let j = &plan.joins;
        let mut raw = WarpRaw {
            map_u: m(&plan.map_u),
            map_v: m(&plan.map_v),
            joins: [j.tear_u, j.tear_v, j.depth_u, j.depth_v],
            params: [j.sine2, plan.target_width as f32, plan.target_height as f32, 0.0],
            size: [plan.frame.width, plan.frame.height, 0, 0],
            rect: plan.covered.unwrap_or_default(),
            ..WarpRaw::default()
        };
        if let Some(sk) = &plan.skins {
            let v = |x: [f32; 3], w: f32| [x[0], x[1], x[2], w];
            raw.skin_a = v(sk.a, 1.0);
            raw.skin_b = v(sk.b, sk.k3);
            raw.skin_f = v(sk.f, 0.0);
            raw.skin_texel = v(sk.texel, 0.0);
            for (slot, c) in raw.carvers.iter_mut().zip(sk.carvers.iter().flatten()) {
                *slot = CarverRaw {
                    offset: v(c.offset, c.tolerance),
                    du: v(c.du, c.width as f32),
                    dv: v(c.dv, c.height as f32),
                    df: v(c.df, 0.0),
                };
            }
        }
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&raw));
    }
}

/// The attachments one face's warp writes: the set's colour (through its raw view), normal
/// and depth textures, and its occlusion depth buffer.
pub(crate) struct WarpTargets<'a> {
    pub color: &'a wgpu::TextureView,
    pub normal: &'a wgpu::TextureView,
    pub depth: &'a wgpu::TextureView,
    pub zbuf: &'a wgpu::TextureView,
}

/// A depth buffer for the warp of targets up to `w × h`.
pub(crate) fn zbuf(device: &wgpu::Device, w: u32, h: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("gpu warp depth"),
        size: wgpu::Extent3d {
            width: w.max(1),
            height: h.max(1),
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: ZBUF_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    })
}

/// Encode the warp of one face (its plan already written into the bind group's uniform)
/// into the top-left `plan.target_width × plan.target_height` texels of `targets`: clear,
/// then the cells, then the splats.
pub(crate) fn encode(
    encoder: &mut wgpu::CommandEncoder,
    pipes: &WarpPipelines,
    group: &wgpu::BindGroup,
    plan: &WarpPlan,
    targets: WarpTargets<'_>,
) {
    let clear = |view, c: [f64; 4]| {
        Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color {
                    r: c[0],
                    g: c[1],
                    b: c[2],
                    a: c[3],
                }),
                store: wgpu::StoreOp::Store,
            },
        })
    };
    let empty = encode_target_normal([0.0, 0.0, 1.0], false);
    let attachments = [
        clear(targets.color, [0.0; 4]),
        clear(targets.normal, [empty[0] as f64, empty[1] as f64, 0.0, 0.0]),
        clear(targets.depth, [DEPTH_ONE as f64, 0.0, 0.0, 0.0]),
    ];
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("gpu warp"),
        color_attachments: &attachments,
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: targets.zbuf,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        ..Default::default()
    });
    let (tw, th) = (plan.target_width as f32, plan.target_height as f32);
    pass.set_viewport(0.0, 0.0, tw, th, 0.0, 1.0);
    pass.set_scissor_rect(0, 0, plan.target_width, plan.target_height);
    pass.set_bind_group(0, group, &[]);
    let Some([c0, r0, c1, r1]) = plan.covered else { return };
    // Cells with a corner on a covered texel or a ghost beside one; splats of covered texels.
    let (w, h) = (c1 - c0 + 1, r1 - r0 + 1);
    pass.set_pipeline(&pipes.cells);
    pass.draw(0..6 * (w + 1) * (h + 1), 0..1);
    pass.set_pipeline(&pipes.splats);
    pass.draw(0..w * h, 0..1);
    if plan.skins.is_some() {
        // Last: skins fill only texels nothing else wrote.
        pass.set_pipeline(&pipes.skins);
        pass.draw(0..6 * (w + 1) * (h + 1), 0..1);
    }
}
