//! The eval driver: bake a model at each resolution, render the mesh and every method from
//! every view with the same camera, lights, material and size, compare, time.

use std::sync::Arc;

use anyhow::{Context, Result};
use glam::{DMat4, DVec3};
use image::RgbaImage;
use relief_bake::{bake, BakeOptions};
use relief_core::{ReliefObject, SourceRecord};
use relief_mesh::Mesh;
use relief_render::{
    framing_distance, Bounds, Camera, FrameReport, FrameSpec, FrameTimings, Gpu, Lod, RayMarch, Renderer, Search, Target, Variant,
};
use serde::Serialize;

use crate::metrics::{compare, Accum, Frame, Metrics};
use crate::views::{View, ViewClass};

/// A way of drawing the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// The full mesh: the reference for error, a baseline for speed.
    Mesh,
    /// Relief faces pre-warped on the CPU with a relief-warp variant.
    Warp(VariantKey),
    /// GPU per-pixel relief mapping: the baked faces ray-marched in the fragment shader with
    /// this search (and [`RayMarch::DEFAULT_BINARY_STEPS`] binary steps). Named `raymarch-N`
    /// for N equal linear steps, `raymarch-texel` for texel steps with tile skipping.
    RayMarch(Search),
}

/// [`Variant`] with an order (for sorting rows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VariantKey {
    TwoPass,
    Asymmetric,
    Compensated,
    OnePass,
    /// The one-pass rules on the GPU ([`Variant::Gpu`]): not in [`VariantKey::ALL`], the
    /// default methods, on a software adapter, where it shares the CPU (see [`Method::defaults`]).
    Gpu,
}

impl VariantKey {
    pub const ALL: [VariantKey; 4] = [
        VariantKey::TwoPass,
        VariantKey::Asymmetric,
        VariantKey::Compensated,
        VariantKey::OnePass,
    ];
    pub fn variant(self) -> Variant {
        match self {
            VariantKey::TwoPass => Variant::TwoPass,
            VariantKey::Asymmetric => Variant::Asymmetric,
            VariantKey::Compensated => Variant::Compensated,
            VariantKey::OnePass => Variant::OnePass,
            VariantKey::Gpu => Variant::Gpu,
        }
    }
}

/// Linear step counts of the ray-marching methods in the default method list: the points of
/// its own speed-error curve (`--methods raymarch-16,raymarch-texel` adds others). On lavapipe
/// a 512² ray-marched frame costs 90–1000 ms, so the eval draws the ray-march at the top bake
/// resolution only (see [`Method::at_resolution`]).
pub const RAYMARCH_STEPS: [u32; 1] = [32];

impl Method {
    /// The CPU pre-warp variants, the ray-march at each of [`RAYMARCH_STEPS`], then the mesh.
    pub fn all() -> Vec<Method> {
        let mut v: Vec<Method> = VariantKey::ALL.into_iter().map(Method::Warp).collect();
        v.extend(RAYMARCH_STEPS.into_iter().map(|n| Method::RayMarch(Search::Steps(n))));
        v.push(Method::Mesh);
        v
    }

    /// The default methods on an adapter: [`Method::all`] but the two-pass variants
    /// `asymmetric` and `compensated`, with the GPU warp beside the CPU variants on a hardware
    /// adapter (on a software one it shares the CPU and costs the eval minutes; `--methods
    /// gpu` asks for it). The two variants are dominated: no faster than two-pass and no
    /// nearer the mesh than one-pass in any eval (docs/results), and they were a fifth of the
    /// eval's timed frames; `--methods asymmetric,compensated` still runs them.
    pub fn defaults(software_adapter: bool) -> Vec<Method> {
        let mut v = Method::all();
        v.retain(|m| !matches!(m, Method::Warp(VariantKey::Asymmetric | VariantKey::Compensated)));
        if !software_adapter {
            v.push(Method::Warp(VariantKey::Gpu));
            v.sort();
        }
        v
    }

    /// Whether the eval draws this method at bake resolution `res` of an eval whose greatest
    /// is `top`: the ray-march at `top` only (its frame costs the same at every bake
    /// resolution, and it is the eval's costliest method), every other method at each.
    pub fn at_resolution(self, res: u32, top: u32) -> bool {
        !matches!(self, Method::RayMarch(_)) || res == top
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Mesh => "mesh",
            Method::Warp(k) => k.variant().name(),
            Method::RayMarch(Search::Steps(n)) => raymarch_name(n),
            Method::RayMarch(Search::Texels) => "raymarch-texel",
        }
    }

    /// A method by name: `mesh`, a pre-warp variant, or `raymarch-N` for N linear steps
    /// (1 to [`RayMarch::MAX_LINEAR_STEPS`]; plain `raymarch` is `raymarch-32`), or
    /// `raymarch-texel` for texel steps.
    pub fn parse(s: &str) -> Option<Method> {
        if s == "raymarch" {
            return Some(Method::RayMarch(RayMarch::default().search));
        }
        if s == "raymarch-texel" {
            return Some(Method::RayMarch(Search::Texels));
        }
        if let Some(digits) = s.strip_prefix("raymarch-") {
            // Canonical digits only, so that the name round-trips.
            return digits
                .parse::<u32>()
                .ok()
                .filter(|n| (1..=RayMarch::MAX_LINEAR_STEPS).contains(n) && n.to_string() == digits)
                .map(|n| Method::RayMarch(Search::Steps(n)));
        }
        Method::all()
            .into_iter()
            .chain([Method::Warp(VariantKey::Gpu)])
            .find(|m| m.name() == s)
    }

    /// Set `spec` up to draw the relief object with this method (the mesh: nothing to set).
    pub fn apply(self, spec: &mut FrameSpec) {
        match self {
            Method::Mesh => {}
            Method::Warp(k) => {
                spec.variant = k.variant();
                spec.raymarch = None;
            }
            Method::RayMarch(search) => {
                spec.raymarch = Some(RayMarch {
                    search,
                    ..RayMarch::default()
                })
            }
        }
    }
}

/// `raymarch-N`, interned so that method names stay `&'static str`.
fn raymarch_name(steps: u32) -> &'static str {
    use std::collections::BTreeMap;
    use std::sync::{Mutex, OnceLock};
    static NAMES: OnceLock<Mutex<BTreeMap<u32, &'static str>>> = OnceLock::new();
    let mut names = NAMES.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
    names
        .entry(steps)
        .or_insert_with(|| Box::leak(format!("raymarch-{steps}").into_boxed_str()))
}

/// What to run.
#[derive(Clone, Debug)]
pub struct Config {
    pub resolutions: Vec<u32>,
    pub views: Vec<View>,
    pub width: u32,
    pub height: u32,
    /// Timed frames per view and method (after one untimed warm-up frame per method).
    pub repeats: usize,
    pub methods: Vec<Method>,
    /// Bake sub-samples per texel (K for K×K).
    pub samples: u32,
    /// Depth layers baked per face: the most (1 to 8) and the least coverage of a layer
    /// behind the first (as `relief bake --layers`, [`relief_bake::parse_layers`]).
    pub layers: (u32, f64),
    /// Samples per output pixel along each axis, for every method and the mesh alike
    /// (`Target::supersampled`; 1: none).
    pub supersample: u32,
    /// Samples per pixel along each axis of the ground truth, the mesh (`None`: as
    /// `supersample`). Above `supersample`, the reference is anti-aliased beyond the
    /// methods, the mesh's own row measures the mesh at `supersample` against it, and a
    /// method that filters (a coarse level of detail) is not scored against aliasing.
    /// Only its colour and coverage are finer: its normals and depths are the mesh's at
    /// `supersample`, sampled where the methods' are (see [`run_model`]).
    pub reference_supersample: Option<u32>,
    /// Level of detail of the relief faces, for every pre-warp method.
    pub lod: Lod,
    pub fov_y_deg: f64,
    /// Views (by name) whose images go to the contact sheet, at the highest resolution.
    pub contact_views: Vec<String>,
    /// Methods not drawn on the grazing views (`relief eval` with its default methods: the
    /// ray-march, whose grazing frames were a seventh of the eval's time).
    pub skip_on_grazing: Vec<Method>,
}

impl Config {
    /// Whether `method` is drawn on `view` ([`Config::skip_on_grazing`]).
    pub fn draws(&self, method: Method, view: &View) -> bool {
        !(view.class == ViewClass::Grazing && self.skip_on_grazing.contains(&method))
    }

    pub fn new(resolutions: Vec<u32>, views: Vec<View>, width: u32, height: u32) -> Config {
        Config {
            resolutions,
            views,
            width,
            height,
            repeats: 1,
            methods: Method::all(),
            samples: 2,
            layers: (BakeOptions::default().layers, BakeOptions::default().layer_min_fraction),
            supersample: 1,
            reference_supersample: None,
            lod: Lod::default(),
            fov_y_deg: 40.0,
            contact_views: Vec::new(),
            skip_on_grazing: Vec::new(),
        }
    }
}

/// A model to evaluate.
pub struct ModelInput {
    pub name: String,
    pub mesh: Mesh,
    pub source: SourceRecord,
}

impl ModelInput {
    /// A generated mesh (hard cases, the development set): source `generated:NAME`.
    pub fn generated(name: &str, mesh: Mesh) -> ModelInput {
        let source = SourceRecord {
            file: format!("generated:{name}"),
            hash: "blake3:0".into(),
            triangles: mesh.triangles.len() as u64,
        };
        ModelInput {
            name: name.into(),
            mesh,
            source,
        }
    }
}

/// Milliseconds per frame step, medians over the timed frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TimingMs {
    pub warp: f64,
    pub upload: f64,
    pub draw: f64,
    pub total: f64,
}

impl TimingMs {
    pub fn median_of(t: &[FrameTimings]) -> TimingMs {
        let pick = |f: fn(&FrameTimings) -> f64| relief_core::median(&mut t.iter().map(|x| f(x) * 1e3).collect::<Vec<_>>());
        TimingMs {
            warp: pick(|x| x.warp_s),
            upload: pick(|x| x.upload_s),
            draw: pick(|x| x.draw_s),
            total: pick(|x| x.frame_s),
        }
    }
}

/// One (model, resolution, method, view) result.
#[derive(Clone, Debug, Serialize)]
pub struct ViewRecord {
    pub model: String,
    pub resolution: u32,
    pub method: &'static str,
    pub view: String,
    pub class: ViewClass,
    pub angle_deg: f32,
    pub metrics: Metrics,
    pub timing_ms: TimingMs,
    /// GPU bytes the view's frame needs for this object: the warped-face textures of the
    /// faces drawn, both sets (pre-warp), the baked faces (ray-march), or the mesh's buffers.
    pub gpu_bytes: u64,
    #[serde(skip)]
    pub accum: Accum,
    #[serde(skip)]
    pub timings: Vec<FrameTimings>,
}

/// One row of the tables: a (model, resolution, method, view class) aggregate.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub model: String,
    pub resolution: u32,
    pub method: &'static str,
    pub class: ViewClass,
    pub views: u64,
    pub metrics: Metrics,
    pub timing_ms: TimingMs,
    /// Texture bytes resident per object: the relief asset's face textures in memory (or the
    /// mesh's vertex, index and texture bytes for the mesh).
    pub texture_bytes: u64,
    /// GPU bytes the class's views need for the object, the largest over them (pre-warp: the
    /// warped-face textures of the faces drawn, both texture sets, colour RGBA8 +
    /// normal-depth RGBA32F, at the level of detail drawn; ray-march: the baked faces once,
    /// colour RGBA8 + normal-depth RGBA32F + height RG32F; or the mesh's buffers and textures).
    pub gpu_bytes: u64,
    /// GPU bytes the renderer holds after every view and method ran (pre-warp: the texture
    /// sets as grown, a peak over the classes; otherwise as `gpu_bytes`).
    pub gpu_bytes_held: u64,
}

/// Images of one contact-sheet view: the mesh, then each method; and for each method its
/// holes coloured by cause ([`crate::holes::attribute`]), in the same order.
#[derive(Clone, Debug)]
pub struct ContactView {
    pub view: String,
    pub images: Vec<(&'static str, RgbaImage)>,
    pub holes: Vec<RgbaImage>,
}

/// Everything a model's eval produced.
#[derive(Debug, Default)]
pub struct ModelResult {
    pub views: Vec<ViewRecord>,
    pub rows: Vec<Row>,
    pub contact: Vec<ContactView>,
    pub bake_seconds: Vec<(u32, f64)>,
}

/// Progress events for a caller's progress bar.
pub enum Progress<'a> {
    Baking {
        model: &'a str,
        resolution: u32,
    },
    /// One render done (mesh or method, one view).
    Rendered {
        model: &'a str,
        view: &'a str,
    },
}

/// Renders per model: one mesh render per view plus one per method, resolution (that the
/// method is drawn at, [`Method::at_resolution`]) and view it is drawn on ([`Config::draws`]).
pub fn renders_per_model(cfg: &Config) -> u64 {
    let top = cfg.resolutions.iter().copied().max().unwrap_or(0);
    let relief: u64 = cfg
        .methods
        .iter()
        .filter(|m| **m != Method::Mesh)
        .map(|m| {
            let res = cfg.resolutions.iter().filter(|&&r| m.at_resolution(r, top)).count() as u64;
            let views = cfg.views.iter().filter(|v| cfg.draws(*m, v)).count() as u64;
            res * views
        })
        .sum();
    cfg.views.len() as u64 + relief
}

pub fn bake_model(
    input: &ModelInput,
    resolution: u32,
    samples: u32,
    (layers, layer_min_fraction): (u32, f64),
) -> Result<(Arc<ReliefObject>, f64)> {
    let options = BakeOptions {
        resolution,
        samples,
        layers,
        layer_min_fraction,
        ..BakeOptions::default()
    };
    let (object, report) =
        bake(&input.mesh, input.source.clone(), &options, &|_| {}).with_context(|| format!("baking {} at {resolution}²", input.name))?;
    Ok((Arc::new(object), report.total_seconds))
}

/// An upper bound of the memory [`run_model`] holds at its peak for `input` under `cfg`:
/// the targets, the mesh drawn directly, every resolution's relief object and warped
/// textures (all kept for the model's views), and the largest bake's own peak on top
/// ([`relief_bake::bake_bytes`]).
pub fn plan_bytes(input: &ModelInput, cfg: &Config) -> u64 {
    use relief_render::memory;
    let mut total = memory::target_bytes(cfg.width, cfg.height, true, cfg.supersample);
    if let Some(n) = cfg.reference_supersample.filter(|&n| n != cfg.supersample) {
        total += memory::target_bytes(cfg.width, cfg.height, false, n);
    }
    total += memory::mesh_bytes(&input.mesh);
    let layers = cfg.layers.0.max(1);
    for &r in &cfg.resolutions {
        total = total.saturating_add(memory::planned_relief_bytes(r, layers));
    }
    // The largest bake, of all six faces.
    let top = cfg.resolutions.iter().copied().max().unwrap_or(0);
    total.saturating_add(relief_bake::bake_bytes(input.mesh.triangles.len(), 6, top, layers))
}

/// The camera of a view: looking at the model's box centre, from `dir · factor · framing`.
pub fn camera_for(view: &View, frame: Bounds, clip: Bounds, fov_y_deg: f64, aspect: f64) -> Camera {
    let d = framing_distance(frame.radius, fov_y_deg, aspect) * view.distance_factor as f64;
    let mut c = Camera::look_at(frame.centre + view.dir.as_dvec3() * d, frame.centre, fov_y_deg, clip);
    c.fit_clip(clip);
    c
}

/// Bounds used to frame the views of a mesh, and to place the clip planes, in the model
/// file's coordinates (the mesh's local bounds plus its origin, in f64).
pub fn mesh_bounds(mesh: &Mesh) -> (Bounds, Bounds) {
    let (lo, hi) = mesh.bounds();
    let frame = Bounds::from_box(mesh.origin + lo.as_dvec3(), mesh.origin + hi.as_dvec3());
    // The relief boxes are the mesh's box padded by at most a texel or so; 10% covers them.
    let clip = Bounds {
        centre: frame.centre,
        radius: frame.radius * 1.1,
    };
    (frame, clip)
}

/// Read a target's colour and G-buffer back.
pub(crate) fn read(target: &Target, gpu: &Gpu) -> Result<Frame> {
    let color = target.read_color(gpu)?;
    let gbuffer = target.read_gbuffer(gpu)?.context("the target has no G-buffer")?;
    Ok(Frame { color, gbuffer })
}

/// Render `spec` `repeats` times; returns the last frame, the timings and the last report.
fn render_timed(
    renderer: &mut Renderer,
    target: &Target,
    spec: &FrameSpec,
    repeats: usize,
) -> Result<(Frame, Vec<FrameTimings>, FrameReport)> {
    let mut t = Vec::with_capacity(repeats);
    let mut last = FrameReport::default();
    for _ in 0..repeats.max(1) {
        last = renderer.render(target, spec)?;
        t.push(last.timings);
    }
    Ok((read(target, renderer.gpu())?, t, last))
}

/// A change of a view's camera (see [`run_model`]).
pub type CameraChange = dyn Fn(&View, Camera) -> Camera;

/// Evaluate one model. `perturb`, when given, changes the methods' camera (not the mesh's):
/// the CI guard uses it to prove that a wrong render fails the bounds.
pub fn run_model(
    gpu: &Gpu,
    input: &ModelInput,
    cfg: &Config,
    progress: &mut dyn FnMut(Progress),
    perturb: Option<&CameraChange>,
) -> Result<ModelResult> {
    let mut result = ModelResult::default();
    let target = Target::supersampled(gpu, cfg.width, cfg.height, true, cfg.supersample)?;
    // The ground truth's own target when it is sampled more finely than the methods: colour
    // and coverage only. Its normals and depths are the mesh frame's, sampled at the pixel
    // centres the methods sample (a 4×4 mean of depths across a silhouette is no surface's
    // depth), and a finer G-buffer was a quarter of the eval's reference cost (its 64 MiB
    // written and read back per view at 4×4).
    let reference_target = match cfg.reference_supersample {
        Some(n) if n != cfg.supersample => Some(Target::supersampled(gpu, cfg.width, cfg.height, false, n)?),
        _ => None,
    };
    let aspect = cfg.width as f64 / cfg.height as f64;
    let (frame_b, clip_b) = mesh_bounds(&input.mesh);
    let mut objects = Vec::new();
    for &res in &cfg.resolutions {
        progress(Progress::Baking {
            model: &input.name,
            resolution: res,
        });
        let (object, secs) = bake_model(input, res, cfg.samples, cfg.layers)?;
        result.bake_seconds.push((res, secs));
        let mut renderer = Renderer::new(gpu);
        renderer.add_mesh(&input.mesh, DMat4::IDENTITY);
        renderer.add_relief(object.clone(), DMat4::IDENTITY)?;
        objects.push((res, object, renderer));
    }
    let relief_methods: Vec<Method> = cfg.methods.iter().copied().filter(|m| *m != Method::Mesh).collect();
    let with_mesh_rows = cfg.methods.contains(&Method::Mesh);
    let top_res = cfg.resolutions.iter().copied().max().unwrap_or(0);

    let spec_for = |view: &View| FrameSpec::new(camera_for(view, frame_b, clip_b, cfg.fov_y_deg, aspect));
    // The methods' camera: the view's, unless perturbed (the mesh always gets the view's).
    let method_spec = |view: &View, base: &FrameSpec| {
        let mut s = base.clone();
        s.lod = cfg.lod;
        // Every timed frame warps: a repeat from the same eye must not reuse the last image.
        s.reuse_tolerance_px = 0.0;
        if let Some(p) = perturb {
            s.camera = p(view, s.camera);
        }
        s
    };
    // Warm-up: compile pipelines and touch every texture once per renderer and method.
    if let (Some(first), Some((_, _, r0))) = (cfg.views.first(), objects.first_mut()) {
        let mut s = spec_for(first);
        s.draw_reliefs = false;
        r0.render(&target, &s)?;
    }
    for (res, _, renderer) in objects.iter_mut() {
        if let Some(first) = cfg.views.first() {
            for &k in relief_methods.iter().filter(|k| k.at_resolution(*res, top_res)) {
                let mut s = spec_for(first);
                s.draw_meshes = false;
                k.apply(&mut s);
                renderer.render(&target, &s)?;
            }
        }
    }

    let mesh_texture_bytes = relief_render::memory::mesh_gpu_bytes(&input.mesh);
    for view in &cfg.views {
        let base = spec_for(view);
        // Ground truth.
        let mut ms = base.clone();
        ms.draw_reliefs = false;
        let (mesh_frame, mesh_t, _) = render_timed(&mut objects[0].2, &target, &ms, cfg.repeats)?;
        let reference = match &reference_target {
            Some(t) => {
                objects[0].2.render(t, &ms)?;
                Frame {
                    color: t.read_color(gpu)?,
                    gbuffer: mesh_frame.gbuffer.clone(),
                }
            }
            None => mesh_frame.clone(),
        };
        progress(Progress::Rendered {
            model: &input.name,
            view: &view.name,
        });
        let contact = cfg.contact_views.iter().any(|v| v == &view.name);
        let mut sheet = ContactView {
            view: view.name.clone(),
            images: vec![("mesh", mesh_frame.color.clone())],
            holes: Vec::new(),
        };
        for (res, object, renderer) in objects.iter_mut() {
            let texel = object.relief_box.texel_size;
            if with_mesh_rows {
                let acc = compare(&reference, &mesh_frame, texel);
                result.views.push(ViewRecord {
                    model: input.name.clone(),
                    resolution: *res,
                    method: Method::Mesh.name(),
                    view: view.name.clone(),
                    class: view.class,
                    angle_deg: view.angle_deg,
                    metrics: acc.finish(),
                    timing_ms: TimingMs::median_of(&mesh_t),
                    gpu_bytes: mesh_texture_bytes,
                    accum: acc,
                    timings: mesh_t.clone(),
                });
            }
            for &k in relief_methods
                .iter()
                .filter(|k| k.at_resolution(*res, top_res) && cfg.draws(**k, view))
            {
                let mut s = method_spec(view, &base);
                s.draw_meshes = false;
                k.apply(&mut s);
                let (f, t, report) = render_timed(renderer, &target, &s, cfg.repeats)?;
                progress(Progress::Rendered {
                    model: &input.name,
                    view: &view.name,
                });
                let mut acc = compare(&reference, &f, texel);
                let (causes, holes) = crate::holes::attribute(&reference, &f, &s.camera, object);
                acc.hole_causes = causes;
                let gpu_bytes = match k {
                    Method::RayMarch(_) => relief_render::raymarch_texture_bytes(object),
                    _ => 2 * report.warped_bytes,
                };
                if contact && *res == top_res {
                    sheet.images.push((k.name(), f.color));
                    sheet.holes.push(holes);
                }
                result.views.push(ViewRecord {
                    model: input.name.clone(),
                    resolution: *res,
                    method: k.name(),
                    view: view.name.clone(),
                    class: view.class,
                    angle_deg: view.angle_deg,
                    metrics: acc.finish(),
                    timing_ms: TimingMs::median_of(&t),
                    gpu_bytes,
                    accum: acc,
                    timings: t,
                });
            }
        }
        if contact {
            result.contact.push(sheet);
        }
    }

    // Aggregate per (resolution, method, class).
    let mut keys: Vec<(u32, &'static str, ViewClass)> = result.views.iter().map(|v| (v.resolution, v.method, v.class)).collect();
    keys.sort_by_key(|k| (k.0, Method::parse(k.1), k.2));
    keys.dedup();
    for (res, method, class) in keys {
        let mut acc = Accum::default();
        let mut times = Vec::new();
        let mut gpu_bytes = 0;
        for v in result
            .views
            .iter()
            .filter(|v| v.resolution == res && v.method == method && v.class == class)
        {
            acc.merge(&v.accum);
            times.extend_from_slice(&v.timings);
            gpu_bytes = gpu_bytes.max(v.gpu_bytes);
        }
        let (_, object, renderer) = objects.iter().find(|o| o.0 == res).expect("resolution");
        let (texture_bytes, gpu_bytes_held) = match Method::parse(method) {
            Some(Method::Mesh) => (mesh_texture_bytes, mesh_texture_bytes),
            Some(Method::RayMarch(_)) => (object.byte_size() as u64, relief_render::raymarch_texture_bytes(object)),
            // The warped-face textures as grown over every view and pre-warp method (a peak).
            _ => (object.byte_size() as u64, renderer.relief_texture_bytes()),
        };
        result.rows.push(Row {
            model: input.name.clone(),
            resolution: res,
            method,
            class,
            views: acc.views,
            metrics: acc.finish(),
            timing_ms: TimingMs::median_of(&times),
            texture_bytes,
            gpu_bytes,
            gpu_bytes_held,
        });
    }
    Ok(result)
}

/// A model from a file (OBJ or glTF), with an optional base-colour texture.
pub fn load_model(path: &std::path::Path, texture: Option<&std::path::Path>) -> Result<ModelInput> {
    let options = relief_mesh::LoadOptions {
        texture: texture.map(|t| t.to_path_buf()),
    };
    let (mesh, report) = relief_mesh::load(path, &options).with_context(|| format!("loading {}", path.display()))?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "model".into());
    let source = SourceRecord {
        file: path.display().to_string(),
        hash: report.source_hash.clone(),
        triangles: mesh.triangles.len() as u64,
    };
    Ok(ModelInput { name, mesh, source })
}

/// Shift the eye sideways by `fraction` of the eye distance (a deliberately wrong camera,
/// used to prove that the accuracy guard can fail).
pub fn shifted_camera(fraction: f64) -> impl Fn(&View, Camera) -> Camera {
    move |_, mut c| {
        let f = (c.target - c.eye).normalize();
        let side = f.cross(if f.y.abs() > 0.9 { DVec3::Z } else { DVec3::Y }).normalize();
        let d = (c.target - c.eye).length() * fraction;
        c.eye += side * d;
        c.target += side * d;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip_and_raymarch_steps_parse() {
        for m in Method::all().into_iter().chain(Method::defaults(false)) {
            assert_eq!(Method::parse(m.name()), Some(m), "{}", m.name());
        }
        assert!(!Method::defaults(true).contains(&Method::Warp(VariantKey::Compensated)));
        assert_eq!(Method::parse("gpu"), Some(Method::Warp(VariantKey::Gpu)));
        assert!(!Method::defaults(true).contains(&Method::Warp(VariantKey::Gpu)));
        assert_eq!(Method::parse("raymarch-24"), Some(Method::RayMarch(Search::Steps(24))));
        assert_eq!(Method::RayMarch(Search::Steps(24)).name(), "raymarch-24");
        assert_eq!(Method::parse("raymarch"), Some(Method::RayMarch(Search::Steps(32))));
        assert_eq!(Method::parse("raymarch-texel"), Some(Method::RayMarch(Search::Texels)));
        for bad in ["raymarch-0", "raymarch-08", "raymarch-x", "raymarch-99999", "ray-march"] {
            assert_eq!(Method::parse(bad), None, "{bad}");
        }
        // Rows sort mesh, pre-warp variants, then ray-march by step count, texel steps last.
        let mut v = vec![
            Method::RayMarch(Search::Texels),
            Method::RayMarch(Search::Steps(64)),
            Method::RayMarch(Search::Steps(8)),
            Method::Mesh,
            Method::Warp(VariantKey::OnePass),
        ];
        v.sort();
        assert_eq!(
            v,
            vec![
                Method::Mesh,
                Method::Warp(VariantKey::OnePass),
                Method::RayMarch(Search::Steps(8)),
                Method::RayMarch(Search::Steps(64)),
                Method::RayMarch(Search::Texels)
            ]
        );
    }

    #[test]
    fn apply_sets_the_relief_method() {
        let cam = Camera::look_at(
            DVec3::Z,
            DVec3::ZERO,
            40.0,
            Bounds {
                centre: DVec3::ZERO,
                radius: 1.0,
            },
        );
        let mut s = FrameSpec::new(cam);
        Method::RayMarch(Search::Steps(16)).apply(&mut s);
        assert_eq!(s.raymarch.map(|m| m.search), Some(Search::Steps(16)));
        Method::Warp(VariantKey::Compensated).apply(&mut s);
        assert_eq!((s.raymarch, s.variant), (None, Variant::Compensated));
    }
}
