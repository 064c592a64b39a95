//! The warp of one texture on one plane: its plan ([`super::plan`]: placement, position
//! maps, join thresholds), then the variant (two-pass, one-pass or the reference) into the
//! slot's output.
//!
//! This file owns how a [`WarpedFace`](super::WarpedFace)'s placement is filled from the
//! plan and which variant runs. The variants themselves are [`crate::two_pass`], [`crate::one_pass`] and
//! [`crate::reference`]; the plane is chosen by [`super::plane`], the slot by
//! [`super::slots`].

use relief_core::{FaceFrame, ReliefTexture};

use super::plan::{Planned, WarpPlan};
use super::slots::{Context, Slot};
use super::WarpOptions;
use crate::buffers::{Plane, SrcPlane};
use crate::coefficients::{Coefficients, Skip};
use crate::map::PosFn;
use crate::one_pass::{self, OnePass};
use crate::order::split;
use crate::reference::Reference;
use crate::skins::Skins;
use crate::two_pass::{two_pass, Pass, Scratch};
use crate::variant::Variant;

/// Warp `tex` on `frame` (the face's, or an inset one) with coefficients `c` into `slot.out`.
pub(super) fn warp(
    slot: &mut Slot,
    frame: &FaceFrame,
    tex: &ReliefTexture,
    c: Coefficients,
    variant: Variant,
    opt: &WarpOptions,
    cx: Context<'_>,
) -> Result<(), Skip> {
    let Planned {
        plan,
        cov,
        place,
        pu,
        pv,
        joins,
    } = WarpPlan::make(frame, slot.out.plane_depth, tex, c, variant, opt);
    let variant = variant.on_cpu();
    let feather = plan.feather;
    let track = opt.track_source;
    let out = &mut slot.out;
    out.face = frame.face;
    out.variant = variant;
    out.coefficients = c;
    out.origin_u = plan.origin_u;
    out.origin_v = plan.origin_v;
    out.width = plan.width;
    out.height = plan.height;
    out.target_width = plan.target_width;
    out.target_height = plan.target_height;
    let (tw, th) = (place.u.texels, place.v.texels);
    if place.is_empty() {
        out.plane.resize(0, 0, track);
        return Ok(());
    }
    let (tear_u, tear_v) = (joins.tear_u, joins.tear_v);
    let (mu, mv) = (split(&c, true, frame.width as usize), split(&c, false, frame.height as usize));
    let src = SrcPlane {
        w: tex.width as usize,
        h: tex.height as usize,
        color: &tex.color,
        nd: &tex.normal_depth,
        uv: None,
        aux: None,
    };
    match variant {
        Variant::TwoPass | Variant::Asymmetric | Variant::Compensated => {
            let h_first = match variant {
                // Less parallax first: compare how far the deepest covered depth moves the
                // face centre along each axis.
                Variant::Asymmetric => {
                    let s = cov.map_or(1.0, |k| k.s_hi as f64);
                    let (uc, vc) = (0.5 * frame.width as f64, 0.5 * frame.height as f64);
                    (c.warp_u(uc, s) - uc).abs() <= (c.warp_v(vc, s) - vc).abs()
                }
                _ => true,
            };
            let exact = variant == Variant::Compensated;
            if opt.lut {
                slot.lut_u.rebuild(&pu);
                slot.lut_v.rebuild(&pv);
                let (lu, lv) = (&slot.lut_u, &slot.lut_v);
                two_pass_warp(
                    src,
                    (&mut slot.inter, &mut slot.scratch),
                    &mut out.plane,
                    (tw, th),
                    lu,
                    lv,
                    (tear_u, tear_v),
                    (mu, mv),
                    h_first,
                    exact,
                    track,
                );
            } else {
                two_pass_warp(
                    src,
                    (&mut slot.inter, &mut slot.scratch),
                    &mut out.plane,
                    (tw, th),
                    &pu,
                    &pv,
                    (tear_u, tear_v),
                    (mu, mv),
                    h_first,
                    exact,
                    track,
                );
            }
        }
        Variant::OnePass | Variant::Gpu => {
            let skins = skins(frame, &c, opt, cx);
            let skins = skins.as_ref();
            one_pass::positions(tex, &pu, &pv, feather, &mut slot.pos, &mut slot.prep, &mut slot.spans);
            let depths = cov.map_or((0.0, 1.0), |k| (k.s_lo, k.s_hi));
            one_pass::column_reach(&pu, frame.width as usize, depths, &mut slot.reach);
            out.plane.resize(tw, th, track);
            one_pass::clear(&mut out.plane);
            let epi = c.epipole();
            let xe = epi.map(|e| pu.pos(e.x as f32, 0.0));
            let ye = epi.map(|e| pv.pos(e.y as f32, 0.0));
            OnePass {
                tex,
                pos: &slot.pos,
                prep: &slot.prep,
                reach: &slot.reach,
                spans: &slot.spans,
                dst: out.plane.shared(),
                tw,
                th,
                joins,
                skins,
            }
            .run(track, (mu, mv), (xe, ye));
        }
        Variant::Reference => {
            out.plane.resize(tw, th, track);
            one_pass::clear(&mut out.plane);
            Reference {
                frame,
                tex,
                c: &c,
                place,
                joins,
                feather,
                track,
            }
            .run(&mut out.plane, &mut slot.zbuf);
        }
    }
    Ok(())
}

/// The one-pass warp's skins of `frame` with coefficients `c` ([`WarpOptions::skins`]),
/// carved by the object's other faces unless [`WarpOptions::carve_skins`] is off; none
/// without the object's faces (a single face, a layer behind).
pub(super) fn skins<'a>(frame: &FaceFrame, c: &Coefficients, opt: &WarpOptions, cx: Context<'a>) -> Option<Skins<'a>> {
    (opt.skins && !cx.faces.is_empty()).then(|| {
        let carve = opt.carve_skins;
        let others = cx
            .faces
            .iter()
            .enumerate()
            .filter(move |&(k, _)| carve && k != cx.own)
            .map(|(k, &(g, t))| (k, g, t));
        Skins::new(frame, c.k3, others, cx.behind)
    })
}

#[allow(clippy::too_many_arguments)]
/// The two-pass variants through the axis maps `pu`, `pv` (direct or lookup tables).
fn two_pass_warp<P: PosFn>(
    src: SrcPlane<'_>,
    (inter, scratch): (&mut Plane, &mut Scratch),
    dst: &mut Plane,
    size: (usize, usize),
    pu: &P,
    pv: &P,
    (tear_u, tear_v): (f32, f32),
    (mu, mv): (usize, usize),
    h_first: bool,
    exact: bool,
    track: bool,
) {
    let pass_u = Pass {
        pos: pu,
        tear: tear_u,
        tear_across: tear_v,
        split: mu,
    };
    let pass_v = Pass {
        pos: pv,
        tear: tear_v,
        tear_across: tear_u,
        split: mv,
    };
    two_pass(src, inter, dst, scratch, size, pass_u, pass_v, h_first, exact, track);
}
