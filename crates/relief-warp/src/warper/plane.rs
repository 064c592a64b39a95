//! The plane a face is warped into: its own, or, when the eye is behind (or on) the face
//! plane or grazes it, an inner plane parallel to it beyond the eye
//! ([`WarpOptions::inner_planes`], docs/prewarp.md §2), with the face's texture seen from
//! there.
//!
//! This file owns that choice and the size check of the inputs, for a warp here ([`run`]) and
//! for a plan handed to a warp elsewhere ([`plan`]). Where the inner plane lies
//! and the inset texture are [`crate::inner`]'s; the warp onto the chosen plane is
//! [`super::warp`]'s.

use glam::DVec4;
use relief_core::{FaceFrame, ReliefTexture};

use super::plan::WarpPlan;
use super::slots::{Context, Slot};
use super::warp::{skins, warp};
use super::WarpOptions;
use crate::coefficients::{Coefficients, Skip};
use crate::inner;
use crate::variant::Variant;

/// The plane `tex` on `frame` is warped into for the homogeneous eye `eye`: the face plane
/// when the face is visible and the eye does not graze it, else an inner plane when
/// [`WarpOptions::inner_planes`] finds one, whose inset texture is then written into
/// `slot.inner` (a grazed face without one stays on its own plane).
enum Chosen {
    Face(Coefficients),
    Inner { s_p: f32, inset: FaceFrame, c: Coefficients },
}

fn choose(slot: &mut Slot, frame: &FaceFrame, tex: &ReliefTexture, eye: DVec4, opt: &WarpOptions) -> Result<Chosen, Skip> {
    let n = frame.width as usize * frame.height as usize;
    if tex.width != frame.width || tex.height != frame.height || tex.color.len() != n || tex.normal_depth.len() != n {
        return Err(Skip::SizeMismatch);
    }
    let on_face = Coefficients::from_homogeneous(frame, eye);
    // A visible face is warped on its own plane unless the eye grazes it.
    if let Ok(c) = on_face {
        if !(opt.inner_planes && inner::grazes(frame, eye)) {
            return Ok(Chosen::Face(c));
        }
    }
    let inset = opt
        .inner_planes
        .then(|| inner::plane_depth(frame, tex, eye))
        .flatten()
        .and_then(|plane| {
            let inset = inner::inset_frame(frame, plane.depth);
            Coefficients::from_homogeneous(&inset, eye).ok().map(|c| (plane, inset, c))
        });
    match (inset, on_face) {
        (Some((plane, inset, c)), _) => {
            inner::inset_texture(tex, plane, &mut slot.inner);
            Ok(Chosen::Inner {
                s_p: plane.depth,
                inset,
                c,
            })
        }
        // Grazing with nothing deep enough for an inner plane: the face plane after all.
        (None, Ok(c)) => Ok(Chosen::Face(c)),
        (None, Err(skip)) => Err(skip),
    }
}

/// Warp `tex` on `frame` for the homogeneous eye `eye` into `slot.out`, on the plane
/// [`choose`] picks.
pub(super) fn run(
    slot: &mut Slot,
    frame: &FaceFrame,
    tex: &ReliefTexture,
    eye: DVec4,
    variant: Variant,
    opt: &WarpOptions,
    cx: Context<'_>,
) -> Result<(), Skip> {
    match choose(slot, frame, tex, eye, opt)? {
        Chosen::Face(c) => {
            slot.out.plane_depth = 0.0;
            slot.out.frame = *frame;
            warp(slot, frame, tex, c, variant, opt, cx)
        }
        Chosen::Inner { s_p, inset, c } => {
            let inner = std::mem::replace(&mut slot.inner, ReliefTexture::empty(0, 0));
            slot.out.plane_depth = s_p as f64;
            slot.out.frame = inset;
            let r = warp(slot, &inset, &inner, c, variant, opt, cx);
            slot.inner = inner;
            r
        }
    }
}

/// The plan of the one-pass warp of `tex` on `frame` for `eye`, on the plane [`choose`]
/// picks, with its skins in the context `cx`, into `slot.plan`; `Ok(true)` when that is an
/// inner plane (its texture is then `slot.inner`).
pub(super) fn plan(
    slot: &mut Slot,
    frame: &FaceFrame,
    tex: &ReliefTexture,
    eye: DVec4,
    opt: &WarpOptions,
    cx: Context<'_>,
) -> Result<bool, Skip> {
    let (mut plan, inner) = match choose(slot, frame, tex, eye, opt)? {
        Chosen::Face(c) => (WarpPlan::make(frame, 0.0, tex, c, Variant::Gpu, opt).plan, false),
        Chosen::Inner { s_p, inset, c } => (WarpPlan::make(&inset, s_p as f64, &slot.inner, c, Variant::Gpu, opt).plan, true),
    };
    plan.skins = skins(&plan.frame, &plan.coefficients, opt, cx).map(|s| s.terms());
    slot.plan = Some(plan);
    Ok(inner)
}
