//! Hole attribution: for each pixel the mesh covers and a relief method leaves empty, why.
//!
//! The mesh's G-buffer gives the surface point P seen at the pixel (the eye ray at the
//! pixel's eye depth). P is *held* by a (face, layer) when a covered texel of that layer's
//! base texture, at or beside the texel P falls in, lies within a depth tolerance of P (two
//! texels, or two pixel footprints at P where those are larger). The causes:
//!
//! * **edge**: the mesh covers the pixel only in part (its silhouette, anti-aliased in a
//!   supersampled ground truth): the point is ill-defined and the hole is an outline effect;
//! * **unsampled**: no layer of any face holds P — the bake never saw that surface (more
//!   layers, or faces, would);
//! * **not drawn**: held only by layers of faces the frame does not draw
//!   ([`FaceFrame::relief_may_show`]);
//! * **torn**: held by a layer the frame draws, yet nothing reached the pixel: the warp tore
//!   the surface there and nothing bridged the tear, or the reconstruction dropped it
//!   (clipped by the warp target or lost in the draw are not told apart from tears yet).
//!
//! The sums are coverage masses like `Accum::cov_holes` (mesh − method coverage per pixel),
//! so the causes add up to the holes. The metrics own the pooling; the contact sheet shows
//! the colour-coded image [`attribute`] returns.

use glam::DVec3;
use image::{Rgba, RgbaImage};
use relief_core::{FaceFrame, ReliefObject};
use relief_render::Camera;

use crate::metrics::Frame;

/// Why a hole pixel is empty, in the order of [`Causes::mass`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cause {
    Edge,
    Unsampled,
    NotDrawn,
    Torn,
}

impl Cause {
    pub const ALL: [Cause; 4] = [Cause::Edge, Cause::Unsampled, Cause::NotDrawn, Cause::Torn];

    pub fn name(self) -> &'static str {
        match self {
            Cause::Edge => "edge",
            Cause::Unsampled => "unsampled",
            Cause::NotDrawn => "not drawn",
            Cause::Torn => "torn",
        }
    }

    /// The colour of the cause in the contact sheet's hole images.
    pub fn color(self) -> [u8; 3] {
        match self {
            Cause::Edge => [110, 110, 110],
            Cause::Unsampled => [255, 60, 40],
            Cause::NotDrawn => [255, 220, 0],
            Cause::Torn => [230, 0, 255],
        }
    }
}

/// Hole coverage mass per cause, in [`Cause::ALL`] order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Causes {
    pub mass: [f64; 4],
}

impl Causes {
    pub fn add(&mut self, other: &Causes) {
        for (a, b) in self.mass.iter_mut().zip(other.mass) {
            *a += b;
        }
    }
}

/// The world-space point the mesh shows at pixel (x, y) of a `w`×`h` image, from its eye
/// depth (distance along the view axis).
fn surface_point(camera: &Camera, view_inv: &glam::DMat4, (x, y): (u32, u32), (w, h): (u32, u32), eye_depth: f64) -> DVec3 {
    let tan = (0.5 * camera.fov_y_deg).to_radians().tan();
    let aspect = w as f64 / h as f64;
    let ndc_x = (x as f64 + 0.5) / w as f64 * 2.0 - 1.0;
    let ndc_y = 1.0 - (y as f64 + 0.5) / h as f64 * 2.0;
    // View space: looking down −z, so the point at eye depth d is (x·t·a·d, y·t·d, −d).
    let p_view = DVec3::new(ndc_x * tan * aspect * eye_depth, ndc_y * tan * eye_depth, -eye_depth);
    view_inv.transform_point3(p_view)
}

/// Whether a layer of `frame` whose base is `tex` holds point `p` within `tol` (object units).
fn holds(frame: &FaceFrame, tex: &relief_core::ReliefTexture, p: DVec3, tol: f64) -> bool {
    let (x, y, s) = frame.locate(p);
    if !(x.is_finite() && y.is_finite() && s.is_finite()) {
        return false;
    }
    let tol_s = tol / frame.depth_extent();
    let (ix, iy) = (x.floor() as i64, y.floor() as i64);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (tx, ty) = (ix + dx, iy + dy);
            if tx < 0 || ty < 0 || tx >= tex.width as i64 || ty >= tex.height as i64 {
                continue;
            }
            let i = tex.index(tx as u32, ty as u32);
            if tex.color[i][3] > 0 && (tex.normal_depth[i][3] as f64 - s).abs() <= tol_s {
                return true;
            }
        }
    }
    false
}

/// Attribute the holes of `method` against `reference` (the mesh, same camera and size) for
/// `object` drawn with the identity model matrix from `camera`. Returns the masses per cause
/// and an image: each hole pixel in its cause's colour ([`Cause::color`]), the pixels both
/// cover in dark grey, the rest transparent.
pub fn attribute(reference: &Frame, method: &Frame, camera: &Camera, object: &ReliefObject) -> (Causes, RgbaImage) {
    let (w, h) = reference.color.dimensions();
    let mut out = RgbaImage::new(w, h);
    let mut causes = Causes::default();
    // The object is drawn at its origin (identity model): world minus origin is its frame.
    let view_inv = camera.view().inverse();
    let eye = camera.eye - object.origin;
    let pixel_angle = relief_render::pixel_angle(camera.fov_y_deg, h);
    let texel = object.relief_box.texel_size;
    // Each face's frame and whether the frame draws it, once per image.
    let faces: Vec<(relief_core::Face, FaceFrame, bool)> = relief_core::Face::ALL
        .iter()
        .map(|&f| {
            let frame = object.frame(f);
            (f, frame, frame.relief_may_show(eye))
        })
        .collect();
    for (k, (p, q)) in reference.color.pixels().zip(method.color.pixels()).enumerate() {
        let (x, y) = (k as u32 % w, k as u32 / w);
        let (am, ar) = (p[3] as f64 / 255.0, q[3] as f64 / 255.0);
        if am > 0.0 && ar > 0.0 && am <= ar {
            out.put_pixel(x, y, Rgba([50, 50, 50, 255]));
        }
        let hole = (am - ar).max(0.0);
        if hole <= 0.0 {
            continue;
        }
        let depth = reference.gbuffer[k][3] as f64;
        let cause = if p[3] < 255 || !(depth > 0.0 && depth.is_finite()) {
            Cause::Edge
        } else {
            let point = surface_point(camera, &view_inv, (x, y), (w, h), depth) - object.origin;
            let tol = (2.0 * texel).max(2.0 * pixel_angle * depth);
            let (mut held, mut held_drawn) = (false, false);
            for (face, _, tex) in object.bases() {
                let (_, frame, drawn) = faces.iter().find(|f| f.0 == face).expect("every face");
                if holds(frame, tex, point, tol) {
                    held = true;
                    held_drawn |= *drawn;
                    if held_drawn {
                        break;
                    }
                }
            }
            match (held, held_drawn) {
                (false, _) => Cause::Unsampled,
                (true, false) => Cause::NotDrawn,
                (true, true) => Cause::Torn,
            }
        };
        causes.mass[cause as usize] += hole;
        let c = cause.color();
        out.put_pixel(x, y, Rgba([c[0], c[1], c[2], 255]));
    }
    (causes, out)
}

/// `img` (from [`attribute`]) shrunk to `size`×`size` for the contact sheet, each thumbnail
/// pixel taking the most telling pixel of its block (torn, not drawn, unsampled, edge, then
/// covered), so that one-pixel holes stay visible.
pub fn thumbnail(img: &RgbaImage, size: u32) -> RgbaImage {
    let (w, h) = img.dimensions();
    let rank = |p: &Rgba<u8>| {
        if p[3] == 0 {
            return 0;
        }
        Cause::ALL.iter().position(|c| c.color() == [p[0], p[1], p[2]]).map_or(1, |k| 2 + k)
    };
    RgbaImage::from_fn(size, size, |tx, ty| {
        let (x0, x1) = (tx * w / size, ((tx + 1) * w / size).max(tx * w / size + 1).min(w));
        let (y0, y1) = (ty * h / size, ((ty + 1) * h / size).max(ty * h / size + 1).min(h));
        let mut best = Rgba([0, 0, 0, 0]);
        for y in y0..y1 {
            for x in x0..x1 {
                let p = *img.get_pixel(x, y);
                if rank(&p) > rank(&best) {
                    best = p;
                }
            }
        }
        best
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn surface_points_come_back_through_the_camera() {
        let camera = Camera {
            eye: DVec3::new(1.0, 2.0, 5.0),
            target: DVec3::new(0.1, -0.2, 0.3),
            up: DVec3::Y,
            fov_y_deg: 40.0,
            near: 0.1,
            far: 20.0,
        };
        let (w, h) = (64u32, 48u32);
        let vp = camera.projection(w as f64 / h as f64) * camera.view();
        let view_inv = camera.view().inverse();
        for (x, y, d) in [(0u32, 0u32, 3.0), (31, 20, 4.5), (63, 47, 6.0)] {
            let p = surface_point(&camera, &view_inv, (x, y), (w, h), d);
            // Project it back: the same pixel centre, at eye depth d.
            let clip = vp * p.extend(1.0);
            let (nx, ny) = (clip.x / clip.w, clip.y / clip.w);
            let px = (nx + 1.0) / 2.0 * w as f64;
            let py = (1.0 - ny) / 2.0 * h as f64;
            // (The camera's matrices are f64.)
            assert!(
                (px - (x as f64 + 0.5)).abs() < 1e-9 && (py - (y as f64 + 0.5)).abs() < 1e-9,
                "{px}, {py}"
            );
            let eye_depth = -(camera.view().transform_point3(p)).z;
            assert!((eye_depth - d).abs() < 1e-9);
        }
    }

    /// A unit cube seen from +z, the method's image empty: holes on the front face are torn
    /// when +z is baked (it holds them and is drawn), unsampled when only −z is (it sees the
    /// back); a partly covered pixel is an edge.
    #[test]
    fn causes_follow_what_the_bake_holds() {
        let mesh = relief_mesh::shapes::cuboid(DVec3::splat(-0.5), DVec3::splat(0.5), relief_mesh::Material::default());
        let camera = Camera {
            eye: DVec3::new(0.0, 0.0, 3.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_deg: 30.0,
            near: 0.1,
            far: 10.0,
        };
        let (w, h) = (32u32, 32u32);
        // The front face z = 0.5 fills the middle of the image at eye depth 2.5.
        let mut reference = Frame {
            color: RgbaImage::new(w, h),
            gbuffer: vec![[0.0; 4]; (w * h) as usize],
        };
        for y in 10..22 {
            for x in 10..22 {
                reference.color.put_pixel(x, y, Rgba([200, 200, 200, 255]));
                reference.gbuffer[(y * w + x) as usize] = [0.0, 0.0, 1.0, 2.5];
            }
        }
        reference.color.put_pixel(9, 15, Rgba([200, 200, 200, 128]));
        let method = Frame {
            color: RgbaImage::new(w, h),
            gbuffer: vec![[0.0; 4]; (w * h) as usize],
        };
        let bake = |faces: Vec<relief_core::Face>| {
            let options = relief_bake::BakeOptions {
                resolution: 32,
                faces,
                ..Default::default()
            };
            let source = relief_core::SourceRecord {
                file: "cube".into(),
                hash: "blake3:0".into(),
                triangles: 12,
            };
            relief_bake::bake(&mesh, source, &options, &|_| {}).unwrap().0
        };
        let front = bake(vec![relief_core::Face::PosZ]);
        let (c, img) = attribute(&reference, &method, &camera, &front);
        assert_eq!(c.mass[Cause::Torn as usize], 144.0);
        assert!((c.mass[Cause::Edge as usize] - 128.0 / 255.0).abs() < 1e-9);
        assert_eq!(c.mass[Cause::Unsampled as usize] + c.mass[Cause::NotDrawn as usize], 0.0);
        assert_eq!(img.get_pixel(15, 15).0[..3], Cause::Torn.color());
        let back = bake(vec![relief_core::Face::NegZ]);
        let (c, _) = attribute(&reference, &method, &camera, &back);
        assert_eq!(c.mass[Cause::Unsampled as usize], 144.0);
        // Drawn by the method: no hole, nothing attributed.
        let (c, _) = attribute(&reference, &reference, &camera, &front);
        assert_eq!(c.mass, [0.0; 4]);
    }
}
