//! The plane a face is warped into: its own, or, when the eye is behind (or on) the face
//! plane, an inner plane parallel to it beyond the eye ([`WarpOptions::inner_planes`],
//! docs/prewarp.md §2), with the face's texture seen from there.
//!
//! This file owns that choice and the size check of the inputs. Where the inner plane lies
//! and the inset texture are [`crate::inner`]'s; the warp onto the chosen plane is
//! [`super::warp`]'s.

use glam::DVec4;
use relief_core::{FaceFrame, ReliefTexture};

use super::slots::{Context, Slot};
use super::warp::warp;
use super::WarpOptions;
use crate::coefficients::{Coefficients, Skip};
use crate::inner;
use crate::variant::Variant;

/// Warp `tex` on `frame` for the homogeneous eye `eye` into `slot.out`: on the face plane
/// when the face is visible, else on an inner plane when [`WarpOptions::inner_planes`] finds
/// one.
pub(super) fn run(
    slot: &mut Slot,
    frame: &FaceFrame,
    tex: &ReliefTexture,
    eye: DVec4,
    variant: Variant,
    opt: &WarpOptions,
    cx: Context<'_>,
) -> Result<(), Skip> {
    let n = frame.width as usize * frame.height as usize;
    if tex.width != frame.width || tex.height != frame.height || tex.color.len() != n || tex.normal_depth.len() != n {
        return Err(Skip::SizeMismatch);
    }
    match Coefficients::from_homogeneous(frame, eye) {
        Ok(c) => {
            slot.out.plane_depth = 0.0;
            slot.out.frame = *frame;
            warp(slot, frame, tex, c, variant, opt, cx)
        }
        Err(skip) => {
            let Some(s_p) = opt.inner_planes.then(|| inner::plane_depth(frame, tex, eye)).flatten() else {
                return Err(skip);
            };
            let inset = inner::inset_frame(frame, s_p);
            let c = Coefficients::from_homogeneous(&inset, eye).map_err(|_| skip)?;
            let mut inner = std::mem::replace(&mut slot.inner, ReliefTexture::empty(0, 0));
            inner::inset_texture(tex, s_p, &mut inner);
            slot.out.plane_depth = s_p as f64;
            slot.out.frame = inset;
            let r = warp(slot, &inset, &inner, c, variant, opt, cx);
            slot.inner = inner;
            r
        }
    }
}
