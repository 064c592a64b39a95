//! [`WarpPlan`]: what the warp of one texture on one plane is given before any texel moves —
//! the plane, the coefficients, the target's placement, the per-axis position maps and the
//! join thresholds — made in one place ([`WarpPlan::make`]) for every CPU variant and for a
//! warp run outside this crate (relief-render's GPU pass, through [`Warper::plan_layers`](super::Warper::plan_layers)).
//!
//! This file owns those numbers. Choosing the plane is [`super::plane`]'s; moving texels is
//! [`super::warp`]'s and the variants'.

use rayon::prelude::*;
use relief_core::{FaceFrame, ReliefTexture};

use super::WarpOptions;
use crate::coefficients::Coefficients;
use crate::joins::Joins;
use crate::kernel::row_coverage;
use crate::map::AxisMap;
use crate::skins::SkinTerms;
use crate::target::{Coverage, Placement};
use crate::variant::Variant;

/// One axis of the per-texel position map: target coordinate
/// `x = (coord + k·s) · scale / (1 + k3·s) − offset` for the source texel coordinate `coord`
/// (a texel centre, `i + 0.5`) at depth `s`; target texel `c` has its centre at `x = c`
/// (docs/prewarp.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisTerms {
    pub k: f32,
    pub k3: f32,
    pub scale: f32,
    pub offset: f32,
}

/// The join rule's thresholds for one face (docs/prewarp.md, "Joins"): depth steps up to
/// `tear_u`/`tear_v` are joined; steeper ones when both normals agree with the chord
/// (`depth_u`/`depth_v`: the box extent in texels along u/v; `sine2`: squared sine of the
/// largest angle between the chord and a texel's tangent plane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JoinTerms {
    pub tear_u: f32,
    pub tear_v: f32,
    pub depth_u: f32,
    pub depth_v: f32,
    pub sine2: f32,
}

/// What one warp of one texture on one plane is given (see the module docs).
#[derive(Clone, Copy, Debug)]
pub struct WarpPlan {
    /// The plane warped into: the face's frame or an inner one ([`WarpedFace::frame`](super::WarpedFace::frame)).
    pub frame: FaceFrame,
    /// Depth of that plane in the face's own frame (0: the face plane).
    pub plane_depth: f64,
    pub coefficients: Coefficients,
    /// Placement of the target in source texel units in the plane, and its size in texels
    /// (as in [`WarpedFace`](super::WarpedFace); 0 × 0: nothing covered).
    pub origin_u: f64,
    pub origin_v: f64,
    pub width: f64,
    pub height: f64,
    pub target_width: u32,
    pub target_height: u32,
    /// The covered source texels' bounding rectangle, `[c0, r0, c1, r1]` inclusive (`None`:
    /// nothing covered): no cell outside it, widened by a texel, is drawn.
    pub covered: Option<[u32; 4]>,
    pub map_u: AxisTerms,
    pub map_v: AxisTerms,
    pub joins: JoinTerms,
    /// Silhouettes feathered with ghost corners (one-pass and the reference, with
    /// [`WarpOptions::feather_edges`]).
    pub feather: bool,
    /// The one-pass skins of torn cells, for a first layer warped with its object's faces
    /// and [`WarpOptions::skins`] (see `skins.rs`; `None` otherwise).
    pub skins: Option<SkinTerms>,
}

/// Bounding box and depth range of the covered texels (parallel over rows; min/max make
/// the result independent of the split).
pub(super) fn coverage(tex: &ReliefTexture) -> Option<Coverage> {
    let w = tex.width as usize;
    if w == 0 || tex.height == 0 {
        return None;
    }
    tex.color
        .par_chunks(w)
        .zip(tex.normal_depth.par_chunks(w))
        .enumerate()
        .with_min_len(8)
        .map(|(r, (c, nd))| {
            row_coverage(c, nd).map(|(c0, c1, s_lo, s_hi)| Coverage {
                c0,
                c1,
                r0: r as u32,
                r1: r as u32,
                s_lo,
                s_hi,
            })
        })
        .reduce(
            || None,
            |a, b| match (a, b) {
                (Some(a), Some(b)) => Some(a.merge(b)),
                (a, None) => a,
                (None, b) => b,
            },
        )
}

/// A [`WarpPlan`] and the crate-internal forms of its parts, for the CPU variants.
pub(super) struct Planned {
    pub plan: WarpPlan,
    pub cov: Option<Coverage>,
    pub place: Placement,
    pub pu: AxisMap,
    pub pv: AxisMap,
    pub joins: Joins,
}

impl WarpPlan {
    /// The plan for warping `tex` on `frame` (at depth `plane_depth` of the face's own
    /// frame) with coefficients `c` by `variant`.
    pub(super) fn make(
        frame: &FaceFrame,
        plane_depth: f64,
        tex: &ReliefTexture,
        c: Coefficients,
        variant: Variant,
        opt: &WarpOptions,
    ) -> Planned {
        let cov = coverage(tex);
        let feather = opt.feather_edges && matches!(variant.on_cpu(), Variant::OnePass | Variant::Reference);
        let extent = frame.depth_extent();
        let depth_in_texels = extent / frame.a.length().max(frame.b.length());
        let place = Placement::new(&c, frame.width, frame.height, depth_in_texels, cov, if feather { 1 } else { 0 });
        let tear = |step: f64| {
            let t = opt.tear_slope * step / extent;
            if t.is_finite() {
                t.min(2.0) as f32
            } else {
                2.0
            }
        };
        let depth_texels = |step: f64| {
            let r = extent / step;
            if r.is_finite() {
                r.min(1e6) as f32
            } else {
                0.0
            }
        };
        let joins = Joins {
            tear_u: tear(frame.a.length()),
            tear_v: tear(frame.b.length()),
            depth_u: depth_texels(frame.a.length()),
            depth_v: depth_texels(frame.b.length()),
            sine2: (opt.join_sine * opt.join_sine).min(1.0) as f32,
        };
        let pu = AxisMap::new(&c, true, &place.u);
        let pv = AxisMap::new(&c, false, &place.v);
        let terms = |m: &AxisMap| AxisTerms {
            k: m.k,
            k3: m.k3,
            scale: m.scale,
            offset: m.offset,
        };
        let plan = WarpPlan {
            frame: *frame,
            plane_depth,
            coefficients: c,
            origin_u: place.u.origin,
            origin_v: place.v.origin,
            width: place.u.extent(),
            height: place.v.extent(),
            target_width: place.u.texels as u32,
            target_height: place.v.texels as u32,
            covered: cov.map(|k| [k.c0, k.r0, k.c1, k.r1]),
            map_u: terms(&pu),
            map_v: terms(&pv),
            joins: JoinTerms {
                tear_u: joins.tear_u,
                tear_v: joins.tear_v,
                depth_u: joins.depth_u,
                depth_v: joins.depth_v,
                sine2: joins.sine2,
            },
            feather,
            skins: None,
        };
        Planned {
            plan,
            cov,
            place,
            pu,
            pv,
            joins,
        }
    }

    /// Nothing to draw: no covered texel.
    pub fn is_empty(&self) -> bool {
        self.target_width == 0 || self.target_height == 0
    }
}
