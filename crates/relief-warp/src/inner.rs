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
//!
//! From afar the elevation limit can leave nothing (an eye at a model's mid-height sees the
//! top of its base at 2°): the *fallback* plane then keeps what the eye sees at
//! [`INNER_FALLBACK_ELEVATION`] or more, only the texels facing this face squarely, on a
//! plane deep enough for the guard band ([`plane_depth`], docs/prewarp.md).

use glam::DVec4;
use rayon::prelude::*;
use relief_core::{FaceFrame, ReliefTexture};

use crate::kernel::{clean_depth, covered};

/// Degrees: an inner plane leaves out the surfaces the eye sees at a lower elevation than
/// this over the face rectangle's nearest point.
pub const INNER_MIN_ELEVATION: f64 = 5.0;

/// Degrees: where no covered texel is seen at [`INNER_MIN_ELEVATION`] (an eye far beside the
/// box, low over the face: the top of a base seen from a distance), the inner plane leaves
/// out only what the eye sees under this. Those surfaces still cover pixels from afar, and no
/// other face holds them.
pub const INNER_FALLBACK_ELEVATION: f64 = 1.0;

/// The fallback plane is used only where it keeps at least this fraction of the face's
/// texels.
const FALLBACK_MIN_FRACTION: f64 = 0.01;

/// Where the eye is against `frame`: its depth `s_eye` (units of the box extent; negative in
/// front of the face plane), one texel of depth, the depth below the eye's height at which
/// the face rectangle's nearest point is seen at `elevation_deg` (0 for an eye over the
/// rectangle), and `reach`: the most that the guard band lets a sample's warped image move
/// toward the eye, as a fraction of the way from the sample to where the eye's ray meets the
/// plane ([`crate::GUARD`] times the rectangle's shorter side over the eye's distance beyond
/// it; infinite for an eye over it). That is the band of target.rs for a face at least as
/// wide as it is deep, and less than it for a deeper one (where target.rs counts depths), so
/// the plane may lie deeper than the band needs. `None` for an eye at infinity.
struct EyeDepths {
    s_eye: f64,
    texel: f64,
    grazing: f64,
    reach: f64,
}

fn eye_depths(frame: &FaceFrame, eye: DVec4, elevation_deg: f64) -> Option<EyeDepths> {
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
    let beside = du.hypot(dv);
    let grazing = elevation_deg.to_radians().tan() * beside / extent;
    let side = (frame.width as f64 * ta).min(frame.height as f64 * tb);
    let reach = if beside > 0.0 {
        crate::GUARD * side / beside
    } else {
        f64::INFINITY
    };
    (s_eye.is_finite() && texel.is_finite() && grazing.is_finite() && !reach.is_nan()).then_some(EyeDepths {
        s_eye,
        texel,
        grazing,
        reach,
    })
}

/// Whether an eye in front of `frame`'s plane sees the face rectangle's nearest point at
/// under [`INNER_MIN_ELEVATION`] (the grazing case of the module docs). Eyes at infinity
/// never graze: their rays are parallel and the face plane stays well-conditioned.
pub(crate) fn grazes(frame: &FaceFrame, eye: DVec4) -> bool {
    eye_depths(frame, eye, INNER_MIN_ELEVATION).is_some_and(|e| e.s_eye < 0.0 && -e.s_eye < e.grazing)
}

/// An inner plane: its depth `s_p`, and whether it keeps only the texels that face the face
/// squarely ([`Plane::keeps`]; the fallback plane of [`plane_depth`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Plane {
    pub depth: f32,
    pub squarely_only: bool,
}

impl Plane {
    /// Whether the plane keeps a covered texel of normal `n` (tangent frame): every texel, or
    /// with `squarely_only`, those whose normal is nearer the face's axis than either other
    /// axis (a surface that this face holds better than the faces beside it).
    #[inline(always)]
    fn keeps(squarely_only: bool, n: [f32; 4]) -> bool {
        !squarely_only || n[2] >= n[0].abs().max(n[1].abs())
    }
}

/// The inner plane for an eye behind `frame`'s plane, or [`grazes`] over it, or `None` when
/// the eye is at infinity, the plane would lie within a texel of the face's back plane, or no
/// covered texel lies that deep. The plane is the shallowest covered depth seen at
/// [`INNER_MIN_ELEVATION`] or more. Where there is none (an eye far beside the box and low),
/// the fallback keeps what the eye sees at [`INNER_FALLBACK_ELEVATION`] or more, but only
/// the texels that face this face squarely (the faces beside hold the rest, seen from there
/// at a better angle, and warping them all again would cost a whole face for a few pixels),
/// on a plane deep enough that the deepest of them stays inside the guard band.
pub(crate) fn plane_depth(frame: &FaceFrame, tex: &ReliefTexture, eye: DVec4) -> Option<Plane> {
    let depth = plane_depth_at(tex, &eye_depths(frame, eye, INNER_MIN_ELEVATION)?, false);
    depth
        .map(|depth| Plane {
            depth,
            squarely_only: false,
        })
        .or_else(|| {
            let depth = plane_depth_at(tex, &eye_depths(frame, eye, INNER_FALLBACK_ELEVATION)?, true)?;
            Some(Plane {
                depth,
                squarely_only: true,
            })
        })
}

/// One pass over the texels a plane keeps (`squarely_only` as in [`Plane::keeps`]): the
/// shallowest clean depth at or below `lo`, how many lie there, and the deepest of all.
#[derive(Clone, Copy, Debug)]
struct Kept {
    shallowest: f32,
    count: usize,
    deepest: f32,
}

fn kept_below(tex: &ReliefTexture, squarely_only: bool, lo: f32) -> Kept {
    let none = Kept {
        shallowest: f32::INFINITY,
        count: 0,
        deepest: f32::NEG_INFINITY,
    };
    let w = tex.width.max(1) as usize;
    tex.color
        .par_chunks(w)
        .zip(tex.normal_depth.par_chunks(w))
        .with_min_len(8)
        .map(|(c, nd)| {
            c.iter().zip(nd).fold(none, |mut k, (&c, &nd)| {
                if covered(c, nd) && Plane::keeps(squarely_only, nd) {
                    let s = clean_depth(nd[3]);
                    k.deepest = k.deepest.max(s);
                    if s >= lo {
                        k.shallowest = k.shallowest.min(s);
                        k.count += 1;
                    }
                }
                k
            })
        })
        .reduce(
            || none,
            |a, b| Kept {
                shallowest: a.shallowest.min(b.shallowest),
                count: a.count + b.count,
                deepest: a.deepest.max(b.deepest),
            },
        )
}

/// The shallowest kept depth at or below the elevation limit of `e`; for the fallback
/// (`squarely_only`), also deep enough for the guard band, and only where it keeps
/// [`FALLBACK_MIN_FRACTION`] of the face.
fn plane_depth_at(tex: &ReliefTexture, e: &EyeDepths, squarely_only: bool) -> Option<f32> {
    let EyeDepths {
        s_eye,
        texel,
        grazing,
        reach,
    } = *e;
    // One texel of depth: nearer the eye's height than this, a surface is seen edge-on.
    // From beside the face, surfaces within the elevation limit of the eye's height are seen
    // so obliquely that they cover almost no pixels, while the plane just below the eye
    // would squeeze everything deeper toward the epipole (k3 in the hundreds, slow and of no
    // use): start below that.
    let lo = s_eye + texel.max(grazing);
    if !lo.is_finite() || lo > 1.0 - texel {
        return None;
    }
    let mut kept = kept_below(tex, squarely_only, lo as f32);
    if squarely_only {
        // The fallback draws only where it shows a part of the face: warping a whole face
        // for a few texels seen edge-on cost the bundled models a fifth of their warp for no
        // pixel. (A deeper plane keeps fewer, so this pass can already say no.)
        let enough = |k: &Kept| k.count as f64 >= FALLBACK_MIN_FRACTION * (tex.width as f64 * tex.height as f64);
        if !enough(&kept) {
            return None;
        }
        // A texel at depth `s` below a plane at `s_p` lands on it the fraction
        // `(s − s_p)/(s − s_eye)` of the way toward the eye: at most `reach` for the deepest
        // kept texel, or the guard band clips it.
        let s_max = kept.deepest as f64;
        let guard = s_max - reach * (s_max - s_eye);
        if guard > lo {
            if guard > 1.0 - texel {
                return None;
            }
            kept = kept_below(tex, true, guard as f32);
            if !enough(&kept) {
                return None;
            }
        }
    }
    // Keep a texel of depth for the slab so the frame never degenerates.
    kept.shallowest.is_finite().then(|| kept.shallowest.min((1.0 - texel) as f32))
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

/// `tex` as seen from the inner plane `plane`, written into `out` (reused frame to frame):
/// texels shallower than its depth `s_p`, or that it does not keep, lose their coverage
/// (their colour and normal stay, as the bake's dilation left them for empty texels), the
/// others' depths are remapped to the inset frame.
pub(crate) fn inset_texture(tex: &ReliefTexture, plane: Plane, out: &mut ReliefTexture) {
    let Plane { depth: s_p, squarely_only } = plane;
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
                let keep = covered(c, nd) && s >= s_p && Plane::keeps(squarely_only, nd);
                *oc = [c[0], c[1], c[2], if keep { c[3] } else { 0 }];
                *ond = [nd[0], nd[1], nd[2], if keep { ((s - s_p) * scale).clamp(0.0, 1.0) } else { 0.0 }];
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use relief_core::{Face, ReliefBox};

    /// A 64² +y face of the unit cube whose texels hold, by column, a slope at depth 0.9
    /// (normal 60° off the face's axis), a plateau at 0.75, a base at 0.85 and a pit at 0.95
    /// (those three facing straight out of the face); and an eye far beside it, low: 0.6 of
    /// the extent down from the face plane, 6.5 extents beside the rectangle along +z.
    fn terraces() -> (FaceFrame, ReliefTexture, DVec4) {
        let frame = ReliefBox::fit(DVec3::ZERO, DVec3::ONE, 64).frame(Face::PosY);
        let mut tex = ReliefTexture::empty(frame.width, frame.height);
        let (sin, cos) = 60f32.to_radians().sin_cos();
        for y in 0..tex.height {
            for x in 0..tex.width {
                let i = tex.index(x, y);
                tex.color[i] = [200, 200, 200, 255];
                tex.normal_depth[i] = match x / 16 {
                    0 => [sin, 0.0, cos, 0.9],
                    1 => [0.0, 0.0, 1.0, 0.75],
                    2 => [0.0, 0.0, 1.0, 0.85],
                    _ => [0.0, 0.0, 1.0, 0.95],
                };
            }
        }
        (frame, tex, eye_at(&frame, 0.6, 7.0))
    }

    /// The eye `down` extents below the face plane over the face's centre, moved `out` along
    /// +z.
    fn eye_at(frame: &FaceFrame, down: f64, out: f64) -> DVec4 {
        let c = 0.5 * (frame.point(0.0, 0.0, 0.0) + frame.point(frame.width as f64, frame.height as f64, 0.0));
        (c + down * frame.f + DVec3::new(0.0, 0.0, out)).extend(1.0)
    }

    #[test]
    fn a_far_low_eye_gets_the_fallback_plane_that_keeps_only_square_texels() {
        let (frame, tex, eye) = terraces();
        // Independently: the deepest texels (0.95) lie 0.35 of the extent below the eye, 6.5
        // beside it: seen at about 3°, under INNER_MIN_ELEVATION, so only the fallback can
        // show them.
        let extent = frame.depth_extent();
        let pit_elevation = (0.35 * extent / (6.5 * extent)).atan().to_degrees();
        assert!(pit_elevation < INNER_MIN_ELEVATION, "{pit_elevation}");
        let plane = plane_depth(&frame, &tex, eye).expect("a fallback plane");
        assert!(plane.squarely_only, "{plane:?}");
        let mut out = ReliefTexture::empty(0, 0);
        inset_texture(&tex, plane, &mut out);
        let kept = |x: u32| out.color[out.index(x, 10)][3] > 0;
        // The slope is not kept (the faces beside hold it); the plateau lies too shallow for
        // the guard band (below); the base and the pit stay.
        assert!(!kept(5) && !kept(20) && kept(40) && kept(60), "plane {plane:?}");
        // The pit's image on the plane, by the equations of target.rs (`u' − e_u = (u −
        // e_u)·H/(H + s)`, heights in depth units), stays in the guard band along the axis
        // toward the eye, at both ends of the face. On the plateau's plane (0.75) it would not.
        let axis_toward_eye = if frame.a.z.abs() > 0.5 {
            (frame.a, frame.width)
        } else {
            (frame.b, frame.height)
        };
        let (axis, n) = (axis_toward_eye.0, axis_toward_eye.1 as f64);
        let e = (eye.truncate() - frame.origin).dot(axis) / axis.length_squared();
        let in_band = |s_p: f64| {
            let h = s_p - 0.6;
            let t = h / (h + (0.95 - s_p));
            [0.5, n - 0.5].iter().all(|&u| {
                let img = e + (u - e) * t;
                // The unit cube's face is as deep as it is wide: the band is GUARD widths.
                img >= -crate::GUARD * n && img <= (1.0 + crate::GUARD) * n
            })
        };
        assert!(in_band(plane.depth as f64), "plane {plane:?}");
        assert!(!in_band(0.75));
    }

    #[test]
    fn a_fallback_plane_that_would_keep_a_few_texels_is_not_used() {
        // The terraces with the base and the pit cut down to a 5×5 patch (0.6 % of the
        // face): from the far, low eye there is nothing worth a warp.
        let (frame, mut tex, eye) = terraces();
        for y in 0..tex.height {
            for x in 32..tex.width {
                let i = tex.index(x, y);
                if !(x < 37 && y < 5) {
                    tex.color[i][3] = 0;
                }
            }
        }
        assert_eq!(plane_depth(&frame, &tex, eye), None);
    }

    #[test]
    fn a_near_eye_keeps_every_texel() {
        // Beside the face but near: the plateau is seen at over 5°, on the ordinary inner
        // plane, which keeps the slope too.
        let (frame, tex, _) = terraces();
        let plane = plane_depth(&frame, &tex, eye_at(&frame, 0.3, 1.5)).expect("an inner plane");
        assert!(!plane.squarely_only, "{plane:?}");
        let mut out = ReliefTexture::empty(0, 0);
        inset_texture(&tex, plane, &mut out);
        assert!(out.color[out.index(5, 10)][3] > 0);
    }
}
