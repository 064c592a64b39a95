//! What of the baked layers behind the first a face keeps (`--layers auto`). Layers stop at
//! the first covering less than a least fraction of the face ([`kept_behind`]); from
//! `AUTO_CHECKED_FROM` on (the fifth layer), texels whose surface no eye outside the mesh
//! can see are cleared first ([`clear_hidden`]), and the layers also stop at the first
//! holding less than that fraction of surface no other face's front layers sample. Tracing
//! the layers is `face_bake`'s; this module only tests and trims what was traced.
//!
//! A layer behind the first costs the renderer as much per texel as the first (warp,
//! upload, draw). On a scan or a shape with an inside (the Stanford bunny is an open shell)
//! what the deep layers hold is mostly an inner wall no view from outside shows, or surface
//! another face sees squarely; on thin parts stacked along one axis (a chair's slats) a
//! fifth or seventh layer is the only sample of a surface that shows between the others.
//! The first four layers are not tested: the outside test samples directions, and there it
//! cleared points seen only through narrow gaps (docs/bake.md, step 8).

use glam::{DVec3, Vec3};
use relief_core::{FaceFrame, ReliefTexture};

use crate::scene::Scene;

/// Directions tried per texel, spread evenly over the hemisphere about its normal.
const VISIBILITY_RAYS: usize = 48;

/// The directions' least cosine with the normal: nearer the tangent plane a ray mostly
/// meets the surface it starts on.
const VISIBILITY_MIN_COSINE: f32 = 0.15;

/// Rays start this many texels along their direction from the point, past the texel's own
/// surface (whose sample may lie a little below the true one).
const VISIBILITY_START_TEXELS: f32 = 1.0;

/// Clear the covered texels of `layer` (of the face `frame`) whose surface point sees out of
/// the mesh along none of [`VISIBILITY_RAYS`] directions about its normal: no eye outside
/// can see them, so no view needs them.
pub(crate) fn clear_hidden(scene: &Scene, frame: &FaceFrame, layer: &mut ReliefTexture) {
    use rayon::prelude::*;
    let dirs = hemisphere();
    let start = VISIBILITY_START_TEXELS * frame.a.length() as f32;
    let width = layer.width as usize;
    let hidden: Vec<usize> = layer
        .normal_depth
        .par_chunks(width.max(1))
        .zip(layer.color.par_chunks(width.max(1)))
        .enumerate()
        .flat_map_iter(|(y, (nd_row, c_row))| {
            let dirs = &dirs;
            (0..width).filter_map(move |x| {
                if c_row[x][3] == 0 {
                    return None;
                }
                let nd = nd_row[x];
                let p = frame.point(x as f64 + 0.5, y as f64 + 0.5, nd[3] as f64).as_vec3();
                let n = frame.from_tangent(DVec3::new(nd[0] as f64, nd[1] as f64, nd[2] as f64)).as_vec3();
                let (t, b) = n.normalize_or(Vec3::Z).any_orthonormal_pair();
                let sees_out = dirs
                    .iter()
                    .any(|d| scene.escapes(p, (d.x * t + d.y * b + d.z * n).normalize(), start));
                (!sees_out).then_some(y * width + x)
            })
        })
        .collect();
    for &i in &hidden {
        layer.color[i] = [0; 4];
        layer.normal_depth[i] = [0.0, 0.0, 1.0, 1.0];
    }
}

/// [`VISIBILITY_RAYS`] unit directions about +z, evenly spread (a Fibonacci spiral) over
/// the cap `z ≥ VISIBILITY_MIN_COSINE`.
fn hemisphere() -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..VISIBILITY_RAYS)
        .map(|i| {
            let z = 1.0 - (1.0 - VISIBILITY_MIN_COSINE) * (i as f32 + 0.5) / VISIBILITY_RAYS as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = golden * i as f32;
            Vec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// Two surface points are one where the layer's texel under a point is covered within this
/// many texels of depth of it, and the point's normal faces the layer's face at least this
/// squarely (cosine): an edge-on sample is no sample.
const SEEN_DEPTH_TEXELS: f64 = 2.0;
const SEEN_MIN_COSINE: f64 = 0.5;

/// One traced face as [`kept_behind`] sees it: its frame, first layer and layers behind.
pub(crate) struct BakedFace<'a> {
    pub frame: &'a FaceFrame,
    pub first: &'a ReliefTexture,
    pub behind: &'a [ReliefTexture],
}

impl BakedFace<'_> {
    /// Layer `l` (0: the first).
    fn layer(&self, l: usize) -> Option<&ReliefTexture> {
        if l == 0 {
            Some(self.first)
        } else {
            self.behind.get(l - 1)
        }
    }
}

/// How many layers behind the first face `me` keeps: up to the first covering fewer than
/// `least` texels and, from layer `checked_from` on (0: the first, [`usize::MAX`]: none), up
/// to the first holding fewer than `least` covered texels that no other face's layers in
/// front of `checked_from` sample ([`samples`]).
pub(crate) fn kept_behind(faces: &[BakedFace], me: usize, least: usize, checked_from: usize) -> usize {
    let face = &faces[me];
    let least = least.max(1);
    let mut kept = 0;
    for (k, layer) in face.behind.iter().enumerate() {
        let l = k + 1;
        if layer.covered_texels() < least || (l >= checked_from && novel_texels(faces, me, layer, checked_from) < least) {
            break;
        }
        kept = l;
    }
    kept
}

/// The covered texels of `layer` (of face `me`) whose surface no other face's layers in
/// front of `upto` sample.
fn novel_texels(faces: &[BakedFace], me: usize, layer: &ReliefTexture, upto: usize) -> usize {
    let frame = faces[me].frame;
    let mut novel = 0;
    for y in 0..layer.height {
        for x in 0..layer.width {
            let i = layer.index(x, y);
            if layer.color[i][3] == 0 {
                continue;
            }
            let nd = layer.normal_depth[i];
            let p = frame.point(x as f64 + 0.5, y as f64 + 0.5, nd[3] as f64);
            let n = frame.from_tangent(DVec3::new(nd[0] as f64, nd[1] as f64, nd[2] as f64));
            let seen = faces.iter().enumerate().any(|(g, other)| g != me && samples(other, upto, p, n));
            novel += usize::from(!seen);
        }
    }
    novel
}

/// Whether one of `other`'s layers in front of `upto` samples the surface point `p` (object
/// space, unit normal `n`): `n` faces the face squarely enough, and the texel `p` projects
/// into is covered within [`SEEN_DEPTH_TEXELS`] of `p`'s depth.
fn samples(other: &BakedFace, upto: usize, p: DVec3, n: DVec3) -> bool {
    let f = other.frame;
    if n.dot(f.normal) < SEEN_MIN_COSINE {
        return false;
    }
    let (u, v, s) = f.locate(p);
    if !(u >= 0.0 && v >= 0.0 && u < f.width as f64 && v < f.height as f64) {
        return false;
    }
    let tol = SEEN_DEPTH_TEXELS * f.a.length() / f.depth_extent();
    (0..upto).filter_map(|l| other.layer(l)).any(|t| {
        let i = t.index(u as u32, v as u32);
        t.color[i][3] > 0 && (t.normal_depth[i][3] as f64 - s).abs() <= tol
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use relief_core::{Face, ReliefBox};

    /// Face +z with five layers behind the first, each covering the same texels at rising
    /// depth with object-space normal `normal`; face +x, whose first layer holds those points
    /// where `seen` (its texel under each point covered at the point's depth). Returns how
    /// many layers behind the first +z keeps, the deep ones checked from layer 4 on.
    fn kept_with(normal: DVec3, seen: bool) -> usize {
        let rbox = ReliefBox::fit(DVec3::splat(-1.0), DVec3::splat(1.0), 32);
        let (fz, fx) = (rbox.frame(Face::PosZ), rbox.frame(Face::PosX));
        let first = ReliefTexture::empty(fz.width, fz.height);
        let mut behind = vec![ReliefTexture::empty(fz.width, fz.height); 5];
        let mut x_first = ReliefTexture::empty(fx.width, fx.height);
        let tangent = fz.to_tangent(normal.normalize());
        for (k, layer) in behind.iter_mut().enumerate() {
            let s = 0.1 + 0.15 * k as f64;
            for y in 4..12 {
                let x = 4 + 3 * k as u32;
                let i = layer.index(x, y);
                layer.color[i] = [255; 4];
                layer.normal_depth[i] = [tangent.x as f32, tangent.y as f32, tangent.z as f32, s as f32];
                let (u, v, sx) = fx.locate(fz.point(x as f64 + 0.5, y as f64 + 0.5, s));
                let j = x_first.index(u as u32, v as u32);
                if seen {
                    x_first.color[j] = [255; 4];
                    x_first.normal_depth[j][3] = sx as f32;
                }
            }
        }
        let faces = [
            BakedFace {
                frame: &fz,
                first: &first,
                behind: &behind,
            },
            BakedFace {
                frame: &fx,
                first: &x_first,
                behind: &[],
            },
        ];
        kept_behind(&faces, 0, 1, 4)
    }

    #[test]
    fn a_deep_layer_another_face_samples_squarely_is_not_kept() {
        let tilted = DVec3::new(0.87, 0.0, 0.5);
        assert_eq!(kept_with(tilted, true), 3, "layer 4 on is +x's first surface");
        assert_eq!(kept_with(tilted, false), 5, "+x does not hold them");
        // Facing +z alone: +x would see them edge-on, which is no sample.
        assert_eq!(kept_with(DVec3::new(0.2, 0.0, 1.0), true), 5);
    }

    #[test]
    fn hemisphere_directions_are_unit_and_above_the_least_cosine() {
        let dirs = hemisphere();
        assert_eq!(dirs.len(), VISIBILITY_RAYS);
        for d in &dirs {
            assert!((d.length() - 1.0).abs() < 1e-5 && d.z >= VISIBILITY_MIN_COSINE - 1e-6, "{d}");
        }
        // Spread: the mean direction is near the axis, not bunched to one side.
        let mean = dirs.iter().copied().sum::<Vec3>() / dirs.len() as f32;
        assert!(mean.x.abs() < 0.05 && mean.y.abs() < 0.05, "{mean}");
    }
}
