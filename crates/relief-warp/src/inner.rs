//! Inner planes: warping a face onto a plane parallel to it inside the box, when its own
//! plane is no place to warp it from this eye.
//!
//! Two cases. *Behind*: the box's face plane passes through the model's outermost point
//! along the normal (an antenna's tip, the top of a head of hair). An eye lower than that,
//! beside the model, is behind the face plane, so the face is not warped, and yet the eye
//! sees the surfaces the face saw below its own height: the top of a head under the
//! antennae, shoulders, the top of a foot. No other face sees those squarely, so they were
//! holes. *Grazing*: an eye beside the box, in front of the face plane but barely above it
//! (under [`INNER_MIN_ELEVATION`] over the face rectangle's nearest point). The face plane
//! then runs almost through the eye: the texels' images on it spread toward the eye, where
//! one warped texel covers many pixels, and the cells stretched across it draw sheets far
//! outside the model's silhouette. A plane deeper inside, seen at that elevation, samples
//! what the face still shows one to one.
//!
//! Either way the face is warped onto a plane parallel to it at depth `s_p`, the shallowest
//! covered depth at least one texel, and at least [`INNER_MIN_ELEVATION`] seen from the eye,
//! beyond the eye's height (so the nearest surface the face still shows is sampled one to
//! one). The texels shallower than `s_p` are dropped: behind, they lie above the eye, which
//! sees their other side that other faces hold; grazing, the eye sees them at under
//! [`INNER_MIN_ELEVATION`], where they cover almost no pixels and the faces beside see them
//! better. The rest is an ordinary face: the frame moved in by `s_p` (origin `Cs + s_p·f`,
//! depth vector `(1 − s_p)·f`) and depths remapped to `(s − s_p)/(1 − s_p)` ∈ [0, 1], with
//! the eye on its outward side, so every variant, the placement and the renderer's fragment
//! depth apply unchanged.

use glam::DVec4;
use rayon::prelude::*;
use relief_core::{FaceFrame, ReliefTexture};

use crate::kernel::{clean_depth, covered};

/// Degrees: an inner plane leaves out the surfaces the eye sees at a lower elevation than
/// this over the face rectangle's nearest point.
pub const INNER_MIN_ELEVATION: f64 = 5.0;

/// Where the eye is against `frame`: its depth `s_eye` (units of the box extent; negative in
/// front of the face plane), one texel of depth, and the depth below the eye's height at
/// which the face rectangle's nearest point is seen at [`INNER_MIN_ELEVATION`] (0 for an
/// eye over the rectangle). `None` for an eye at infinity.
struct EyeDepths {
    s_eye: f64,
    texel: f64,
    grazing: f64,
}

fn eye_depths(frame: &FaceFrame, eye: DVec4) -> Option<EyeDepths> {
    if !(eye.w > 0.0) {
        return None;
    }
    let p = eye.truncate() / eye.w;
    let extent = frame.depth_extent();
    let s_eye = -(p - frame.origin).dot(frame.normal) / extent;
    let (ta, tb) = (frame.a.length(), frame.b.length());
    let texel = ta.max(tb) / extent;
    let d = p - frame.origin;
    let (eu, ev) = (d.dot(frame.a) / (ta * ta), d.dot(frame.b) / (tb * tb));
    let du = (-eu).max(eu - frame.width as f64).max(0.0) * ta;
    let dv = (-ev).max(ev - frame.height as f64).max(0.0) * tb;
    let grazing = INNER_MIN_ELEVATION.to_radians().tan() * du.hypot(dv) / extent;
    (s_eye.is_finite() && texel.is_finite() && grazing.is_finite()).then_some(EyeDepths { s_eye, texel, grazing })
}

/// Whether an eye in front of `frame`'s plane sees the face rectangle's nearest point at
/// under [`INNER_MIN_ELEVATION`] (the grazing case of the module docs). Eyes at infinity
/// never graze: their rays are parallel and the face plane stays well-conditioned.
pub(crate) fn grazes(frame: &FaceFrame, eye: DVec4) -> bool {
    eye_depths(frame, eye).is_some_and(|e| e.s_eye < 0.0 && -e.s_eye < e.grazing)
}

/// The depth `s_p` of the inner plane for an eye behind `frame`'s plane, or [`grazes`] over
/// it, or `None` when the eye is at infinity, the plane would lie within a texel of the
/// face's back plane, or no covered texel lies that deep.
pub(crate) fn plane_depth(frame: &FaceFrame, tex: &ReliefTexture, eye: DVec4) -> Option<f32> {
    let EyeDepths { s_eye, texel, grazing } = eye_depths(frame, eye)?;
    // One texel of depth: nearer the eye's height than this, a surface is seen edge-on.
    // From beside the face, surfaces within `INNER_MIN_ELEVATION` of the eye's height are
    // seen so obliquely that they cover almost no pixels, while the plane just below the eye
    // would squeeze everything deeper toward the epipole (k3 in the hundreds, slow and of no
    // use): start below that.
    let lo = s_eye + texel.max(grazing);
    if !lo.is_finite() || lo > 1.0 - texel {
        return None;
    }
    let lo = lo as f32;
    let w = tex.width.max(1) as usize;
    let found = tex
        .color
        .par_chunks(w)
        .zip(tex.normal_depth.par_chunks(w))
        .with_min_len(8)
        .map(|(c, nd)| {
            c.iter().zip(nd).fold(f32::INFINITY, |m, (&c, &nd)| {
                let s = clean_depth(nd[3]);
                if covered(c, nd) && s >= lo && s < m {
                    s
                } else {
                    m
                }
            })
        })
        .reduce(|| f32::INFINITY, f32::min);
    // Keep a texel of depth for the slab so the frame never degenerates.
    found.is_finite().then(|| found.min((1.0 - texel) as f32))
}

/// The frame moved in to depth `s_p`.
pub(crate) fn inset_frame(frame: &FaceFrame, s_p: f32) -> FaceFrame {
    let s = s_p as f64;
    FaceFrame {
        origin: frame.origin + s * frame.f,
        f: (1.0 - s) * frame.f,
        ..*frame
    }
}

/// `tex` as seen from the inner plane at `s_p`, written into `out` (reused frame to frame):
/// texels shallower than `s_p` lose their coverage (their colour and normal stay, as the
/// bake's dilation left them for empty texels), the others' depths are remapped to the
/// inset frame.
pub(crate) fn inset_texture(tex: &ReliefTexture, s_p: f32, out: &mut ReliefTexture) {
    out.width = tex.width;
    out.height = tex.height;
    out.color.resize(tex.color.len(), [0; 4]);
    out.normal_depth.resize(tex.normal_depth.len(), [0.0; 4]);
    let scale = 1.0 / (1.0 - s_p);
    let w = tex.width.max(1) as usize;
    out.color
        .par_chunks_mut(w)
        .zip(out.normal_depth.par_chunks_mut(w))
        .zip(tex.color.par_chunks(w).zip(tex.normal_depth.par_chunks(w)))
        .with_min_len(8)
        .for_each(|((oc, ond), (c, nd))| {
            for (((oc, ond), &c), &nd) in oc.iter_mut().zip(ond).zip(c).zip(nd) {
                let s = clean_depth(nd[3]);
                let keep = covered(c, nd) && s >= s_p;
                *oc = [c[0], c[1], c[2], if keep { c[3] } else { 0 }];
                *ond = [nd[0], nd[1], nd[2], if keep { ((s - s_p) * scale).clamp(0.0, 1.0) } else { 0.0 }];
            }
        });
}
