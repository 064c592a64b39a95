//! Baking meshes into six-face relief textures.
//!
//! The mesh is enclosed in its [`ReliefBox`] (bounding box padded by half a texel, grown to
//! whole square texels). From each requested face, orthographic rays are cast inward on a
//! K×K stratified grid of sub-samples per texel through one BVH built once per model; the
//! first hit of each ray gives colour (base colour factor × texture × vertex colour), the
//! shading normal turned toward the ray, and the depth. Per texel the hit sub-samples are
//! clustered by depth and the nearest cluster is kept, so silhouettes and depth
//! discontinuities never average two surfaces. See `docs/bake.md`.
//!
//! Faces and rows run in parallel with rayon; every texel is computed from its own rays
//! only, so the output is byte-identical for any thread count.

// Negated comparisons (`!(x > 0.0)`) are deliberate here: they are also true for NaN,
// which the plain comparison the lint suggests would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod dilate;
mod face_bake;
mod layer_choice;
mod scene;

use std::collections::BTreeMap;
use std::time::Instant;

pub use relief_core::DEFAULT_MEMORY_CAP;
use relief_core::{human_bytes, BakeRecord, Face, FaceFrame, ReliefBox, ReliefObject, ReliefTexture, SourceRecord};
use relief_mesh::Mesh;
use serde::Serialize;

pub use scene::{Scene, MAX_LAYERS};

/// What to bake.
#[derive(Clone, Debug)]
pub struct BakeOptions {
    /// Texels along the longest side of the box.
    pub resolution: u32,
    /// K: K×K sub-samples per texel.
    pub samples: u32,
    /// Faces to bake (any subset of the six, in any order; duplicates ignored).
    pub faces: Vec<Face>,
    /// How many texels colour and normal are dilated into empty texels.
    pub dilation: u32,
    /// Refuse bakes whose estimated memory exceeds this many bytes.
    pub memory_cap: u64,
    /// The most depth layers per face (1 to [`MAX_LAYERS`]): the first surface and the
    /// surfaces behind it ([`Scene::trace_layers`]), kept for the faces where any is found.
    pub layers: u32,
    /// Layers behind the first stop at the first one covering less than this fraction of
    /// its face's texels (`--layers auto`: [`AUTO_LAYER_MIN_FRACTION`]; 0: keep every layer
    /// found, up to `layers`). Above 0, layers from [`AUTO_CHECKED_FROM`] on also keep only
    /// surface an eye outside can see, and stop at the first holding less than the fraction
    /// of surface no other face's layers in front of them sample (`layer_choice`).
    pub layer_min_fraction: f64,
}

/// The layers a bake keeps, as `--layers` gives them: `auto` (at most [`AUTO_LAYERS`], each
/// behind the first over [`AUTO_LAYER_MIN_FRACTION`] of its face, from [`AUTO_CHECKED_FROM`]
/// on only what an eye outside can see and no other face samples) or a count from 1 to
/// [`MAX_LAYERS`] (every layer found, up to the count). Returns (`layers`,
/// `layer_min_fraction`) for [`BakeOptions`].
pub fn parse_layers(s: &str) -> Result<(u32, f64), String> {
    if s.eq_ignore_ascii_case("auto") {
        return Ok((AUTO_LAYERS, AUTO_LAYER_MIN_FRACTION));
    }
    match s.trim().parse::<u32>() {
        Ok(n) if (1..=MAX_LAYERS as u32).contains(&n) => Ok((n, 0.0)),
        _ => Err(format!("expected auto or a layer count from 1 to {MAX_LAYERS}, got `{s}`")),
    }
}

/// `--layers auto`: at most this many layers per face (every layer the walk can find)…
pub const AUTO_LAYERS: u32 = 8;
/// …each behind the first covering at least this fraction of its face's texels (0.1 %)…
pub const AUTO_LAYER_MIN_FRACTION: f64 = 0.001;
/// …and from this layer on (counting the first as 0: the fifth), holding only surface an eye outside
/// can see, and at least that fraction of the face of surface no other face's layers in
/// front of it sample. Thin parts stacked along an axis need these; on most models the deep
/// layers are an inner wall or what another face sees squarely.
pub const AUTO_CHECKED_FROM: usize = 4;

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            resolution: 256,
            samples: 2,
            faces: Face::ALL.to_vec(),
            dilation: 4,
            memory_cap: DEFAULT_MEMORY_CAP,
            layers: AUTO_LAYERS,
            layer_min_fraction: AUTO_LAYER_MIN_FRACTION,
        }
    }
}

/// Why a bake was refused. The messages speak of [`BakeOptions`]' fields, not of the
/// command-line flags that may have set them: the binary names its flags where it reports
/// these.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// [`BakeOptions::resolution`] is 0.
    #[error("invalid option: the resolution must be at least 1")]
    ZeroResolution,
    /// [`BakeOptions::samples`] is 0.
    #[error("invalid option: the sample count must be at least 1")]
    ZeroSamples,
    /// [`BakeOptions::layers`] is not between 1 and [`MAX_LAYERS`].
    #[error("invalid option: the layer count must be 1 to {MAX_LAYERS}, not {layers}")]
    Layers { layers: u32 },
    /// [`BakeOptions::layer_min_fraction`] is not in [0, 1).
    #[error("invalid option: the least coverage of a layer must be a fraction in [0, 1), not {fraction}")]
    LayerFraction { fraction: f64 },
    /// [`BakeOptions::faces`] is empty.
    #[error("invalid option: no faces to bake")]
    NoFaces,
    #[error("a {what} bake would need about {needed}, over the memory cap of {cap}; lower the resolution or the sample count")]
    TooBig { what: String, needed: String, cap: String },
    #[error("the mesh has no triangles to bake")]
    EmptyMesh,
}

/// Per-face figures of a bake.
#[derive(Clone, Debug, Serialize)]
pub struct FaceReport {
    pub face: Face,
    pub width: u32,
    pub height: u32,
    /// Mean coverage in [0, 1].
    pub coverage: f64,
    /// Mean coverage of each layer behind the first that was kept (layer 1 first).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub layer_coverage: Vec<f64>,
}

/// Figures of one bake, for the command's summary and `--json` report.
#[derive(Clone, Debug, Serialize)]
pub struct BakeReport {
    pub triangles: u64,
    pub bvh_build_seconds: f64,
    pub trace_seconds: f64,
    pub total_seconds: f64,
    pub rays: u64,
    pub rays_per_second: f64,
    pub threads: usize,
    pub faces: Vec<FaceReport>,
}

/// The estimated peak memory of a bake, in bytes, of a mesh of `triangles` triangles into
/// `faces` faces of up to `resolution`² texels with `layers` layers each: per texel 20 B of
/// output (and a third of that for the levels of detail), 20 B of dilation scratch and one
/// 32-byte sample record per sub-sample of a row in flight (negligible); the BVH and
/// triangle copies take about 400 B per triangle. What [`check_options`] holds against
/// [`BakeOptions::memory_cap`], for callers planning a run of several bakes.
pub fn bake_bytes(triangles: usize, faces: usize, resolution: u32, layers: u32) -> u64 {
    let r = resolution as u64;
    let texels = (faces as u64).saturating_mul(r.saturating_mul(r)).saturating_mul(layers as u64);
    texels.saturating_mul(47).saturating_add((triangles as u64).saturating_mul(400))
}

/// Validate options and estimate the bake's peak memory ([`bake_bytes`]) against the cap.
pub fn check_options(mesh: &Mesh, options: &BakeOptions) -> Result<ReliefBox, BakeError> {
    if options.resolution == 0 {
        return Err(BakeError::ZeroResolution);
    }
    if options.samples == 0 {
        return Err(BakeError::ZeroSamples);
    }
    if !(1..=MAX_LAYERS as u32).contains(&options.layers) {
        return Err(BakeError::Layers { layers: options.layers });
    }
    if !(0.0..1.0).contains(&options.layer_min_fraction) {
        return Err(BakeError::LayerFraction {
            fraction: options.layer_min_fraction,
        });
    }
    if options.faces.is_empty() {
        return Err(BakeError::NoFaces);
    }
    if mesh.triangles.is_empty() {
        return Err(BakeError::EmptyMesh);
    }
    let r = options.resolution as u64;
    let k = options.samples as u64;
    let faces = options.faces.len() as u64;
    let needed = bake_bytes(mesh.triangles.len(), options.faces.len(), options.resolution, options.layers);
    // The sub-sample count per texel bounds the per-texel work and the scratch for one row.
    let per_texel_samples = k.saturating_mul(k);
    if needed > options.memory_cap || per_texel_samples > 4096 {
        return Err(BakeError::TooBig {
            what: format!("{faces}-face {r}² × {k}×{k}"),
            needed: if per_texel_samples > 4096 {
                format!("{per_texel_samples} samples per texel (at most 4096)")
            } else {
                human_bytes(needed)
            },
            cap: human_bytes(options.memory_cap),
        });
    }
    let (lo, hi) = mesh.bounds();
    Ok(ReliefBox::fit(lo.as_dvec3(), hi.as_dvec3(), options.resolution))
}

/// Bake `mesh`. `progress` is called with the number of texel rows just finished (from
/// worker threads) so a caller can drive a progress bar; the total is [`total_rows`].
pub fn bake(
    mesh: &Mesh,
    source: SourceRecord,
    options: &BakeOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(ReliefObject, BakeReport), BakeError> {
    let start = Instant::now();
    let relief_box = check_options(mesh, options)?;
    let mut faces: Vec<Face> = options.faces.clone();
    faces.sort();
    faces.dedup();

    let bvh_start = Instant::now();
    let scene = if options.layers > 1 {
        Scene::build_with_open_surfaces(mesh)
    } else {
        Scene::build(mesh)
    };
    let bvh_build_seconds = bvh_start.elapsed().as_secs_f64();

    let trace_start = Instant::now();
    let baked: Vec<_> = {
        use rayon::prelude::*;
        let auto = options.layer_min_fraction > 0.0;
        // With layers, a face and its opposite are walked together (one walk along their
        // common lines); the first layer alone traces only nearest hits.
        let max_behind = options.layers as usize - 1;
        let paired = |f: Face| options.layers > 1 && faces.contains(&f.opposite());
        let jobs: Vec<Vec<Face>> = faces
            .iter()
            .filter_map(|&f| match (paired(f), f.is_positive()) {
                (true, true) => Some(vec![f, f.opposite()]),
                (true, false) => None,
                (false, _) => Some(vec![f]),
            })
            .collect();
        let mut traced: Vec<_> = jobs
            .par_iter()
            .flat_map_iter(|job| {
                let frames: Vec<FaceFrame> = job.iter().map(|&f| relief_box.frame(f)).collect();
                let baked = match frames.as_slice() {
                    [a, b] => Vec::from(face_bake::bake_layer_pair(&scene, (a, b), options.samples, max_behind, progress)),
                    [a] if max_behind > 0 => vec![face_bake::bake_layers(&scene, a, options.samples, max_behind, progress)],
                    [a] => vec![(face_bake::bake_face(&scene, a, options.samples, progress), Vec::new())],
                    _ => unreachable!("a job is one face or a pair"),
                };
                job.clone()
                    .into_iter()
                    .zip(frames)
                    .zip(baked)
                    .map(|((face, frame), (tex, behind))| (face, frame, tex, behind))
            })
            .collect();
        traced.sort_by_key(|t| t.0);
        let least: Vec<usize> = traced.iter().map(|t| least_texels(options.layer_min_fraction, &t.2)).collect();
        let checked_from = if auto { AUTO_CHECKED_FROM } else { usize::MAX };
        let kept_of = |traced: &[(Face, FaceFrame, ReliefTexture, Vec<ReliefTexture>)]| -> Vec<usize> {
            let views: Vec<_> = traced
                .iter()
                .map(|(_, frame, first, behind)| layer_choice::BakedFace { frame, first, behind })
                .collect();
            (0..traced.len())
                .into_par_iter()
                .map(|me| layer_choice::kept_behind(&views, me, least[me], checked_from))
                .collect()
        };
        if auto {
            // Auto: what no eye outside can see is dropped from the deep layers (from
            // `AUTO_CHECKED_FROM` on). That only clears texels, so where the rules below end a
            // face's layers before it, they end them there or sooner after it: only the layers
            // in front of that are tested (the others are dropped anyway, and the rules read
            // other faces' layers in front of `AUTO_CHECKED_FROM` only, which no test clears).
            let before = kept_of(&traced);
            traced.par_iter_mut().zip(before).for_each(|((_, frame, _, behind), kept)| {
                for l in behind.iter_mut().take(kept).skip(AUTO_CHECKED_FROM - 1) {
                    layer_choice::clear_hidden(&scene, frame, l);
                }
            });
        }
        // Layers stop where one would add too little of the face; with auto, a deep one
        // also where too little of it is surface no other face's front layers sample.
        let kept = kept_of(&traced);
        traced
            .into_par_iter()
            .zip(kept)
            .map(|((face, frame, mut tex, mut behind), kept)| {
                behind.truncate(kept);
                dilate::dilate(&mut tex, options.dilation);
                for l in behind.iter_mut() {
                    dilate::dilate(l, options.dilation);
                }
                // Levels of detail, made from the dilated textures.
                let levels = relief_core::pyramid(&frame, &tex);
                let behind: Vec<_> = behind
                    .into_iter()
                    .map(|l| {
                        let levels = relief_core::pyramid(&frame, &l);
                        (l, levels)
                    })
                    .collect();
                (face, (tex, levels), behind)
            })
            .collect()
    };
    let trace_seconds = trace_start.elapsed().as_secs_f64();

    let rays: u64 = baked.iter().map(|(_, (t, _), _)| t.len() as u64).sum::<u64>() * (options.samples as u64).pow(2);
    let face_reports = baked
        .iter()
        .map(|(f, (t, _), l)| FaceReport {
            face: *f,
            width: t.width,
            height: t.height,
            coverage: t.coverage(),
            layer_coverage: l.iter().map(|(l, _)| l.coverage()).collect(),
        })
        .collect();
    let mut layers = BTreeMap::new();
    let mut first = BTreeMap::new();
    let mut levels = BTreeMap::new();
    for (f, (t, t_levels), behind) in baked {
        first.insert(f, t);
        levels.insert((f, 0), t_levels);
        if !behind.is_empty() {
            let mut textures = Vec::with_capacity(behind.len());
            for (k, (l, l_levels)) in behind.into_iter().enumerate() {
                textures.push(l);
                levels.insert((f, k as u32 + 1), l_levels);
            }
            layers.insert(f, textures);
        }
    }
    let object = ReliefObject {
        origin: scene.origin(),
        relief_box,
        source: SourceRecord {
            triangles: scene.triangle_count() as u64,
            ..source
        },
        bake: BakeRecord {
            resolution: options.resolution,
            samples: options.samples,
            faces: faces.clone(),
            layers: options.layers,
            layer_min_fraction: options.layer_min_fraction,
            texture: None,
            tool: format!("relief {}", env!("CARGO_PKG_VERSION")),
        },
        faces: first,
        layers,
        levels,
    };
    let report = BakeReport {
        triangles: scene.triangle_count() as u64,
        bvh_build_seconds,
        trace_seconds,
        total_seconds: start.elapsed().as_secs_f64(),
        rays,
        rays_per_second: rays as f64 / trace_seconds.max(1e-9),
        threads: rayon::current_num_threads(),
        faces: face_reports,
    };
    Ok((object, report))
}

/// The least covered texels a layer behind the first keeps (`--layers auto`): `fraction` of
/// its face's texels, and at least one.
fn least_texels(fraction: f64, first: &relief_core::ReliefTexture) -> usize {
    ((fraction * first.len() as f64).ceil() as usize).max(1)
}

/// Texel rows a bake of `faces` will report through the progress callback.
pub fn total_rows(relief_box: &ReliefBox, faces: &[Face]) -> u64 {
    let mut faces = faces.to_vec();
    faces.sort();
    faces.dedup();
    faces.iter().map(|&f| relief_box.frame(f).height as u64).sum()
}
