//! Test textures: analytic height fields with exact normals, and a small ray-cast scene.
#![allow(dead_code)]

use relief_core::glam::DVec3;
use relief_core::{Face, FaceFrame, ReliefBox, ReliefTexture};
use relief_warp::{Variant, WarpOptions, WarpedFace};

/// A depth field on a face: depth `s` and its derivatives per texel `(ds/du, ds/dv)`,
/// or `None` for an empty texel.
pub type Field = dyn Fn(f64, f64) -> Option<(f64, f64, f64)>;

/// Texture of a depth field: tangent-space normal from the gradient (x = â, y = n × â, z = n;
/// the surface is `Cs + u·a + v·b + s·f`), colour from a pattern of the texel coordinates.
pub fn from_field(frame: &FaceFrame, field: &Field) -> ReliefTexture {
    let mut tex = ReliefTexture::empty(frame.width, frame.height);
    let (t_u, t_v, e) = (frame.a.length(), frame.b.length(), frame.depth_extent());
    for j in 0..frame.height {
        for i in 0..frame.width {
            let (u, v) = (i as f64 + 0.5, j as f64 + 0.5);
            let idx = tex.index(i, j);
            if let Some((s, su, sv)) = field(u, v) {
                // Height above the bottom z = −e·s over (x, y) = (u·t_u, −v·t_v).
                let n = DVec3::new(e * su / t_u, -e * sv / t_v, 1.0).normalize();
                tex.normal_depth[idx] = [n.x as f32, n.y as f32, n.z as f32, s as f32];
                tex.color[idx] = pattern(u, v);
            }
        }
    }
    tex
}

pub fn pattern(u: f64, v: f64) -> [u8; 4] {
    let r = (u * 7.0) as u32 % 256;
    let g = (v * 5.0) as u32 % 256;
    let b = if ((u / 8.0) as i64 + (v / 8.0) as i64) % 2 == 0 { 40 } else { 220 };
    [r as u8, g as u8, b, 255]
}

/// The test box: unit square face, relief `depth` thick, `n` texels across.
pub fn test_box(n: u32, depth: f64) -> ReliefBox {
    ReliefBox::fit(DVec3::ZERO, DVec3::new(1.0, 1.0, depth), n)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// A hemisphere on a flat floor.
    SphereCap,
    /// Gaussian bumps on a floor.
    Bumps,
    /// Steep boxes (vertical walls: tears) on a floor.
    Boxes,
    /// A sphere cap alone: empty texels around it.
    Island,
}

pub const SHAPES: [Shape; 4] = [Shape::SphereCap, Shape::Bumps, Shape::Boxes, Shape::Island];

/// Texture of an analytic shape on `frame` (depths as fractions of the face size).
pub fn shape(frame: &FaceFrame, shape: Shape) -> ReliefTexture {
    let (w, h) = (frame.width as f64, frame.height as f64);
    let ext_tx = frame.depth_extent() / frame.a.length(); // depth 1 in texels
    let floor = 0.95;
    let sphere = move |u: f64, v: f64, r: f64, floor: Option<f64>| {
        let (du, dv) = (u - 0.5 * w, v - 0.55 * h);
        let rr = r * w;
        let q = rr * rr - du * du - dv * dv;
        if q > 0.0 {
            let z = q.sqrt(); // height in texels above the bottom
            let s = 1.0 - z / ext_tx;
            if floor.is_none_or(|f| s < f) {
                return Some((s, du / (z * ext_tx), dv / (z * ext_tx)));
            }
        }
        floor.map(|f| (f, 0.0, 0.0))
    };
    let field: Box<Field> = match shape {
        Shape::SphereCap => Box::new(move |u, v| sphere(u, v, 0.3, Some(floor))),
        Shape::Island => Box::new(move |u, v| sphere(u, v, 0.35, None)),
        Shape::Bumps => Box::new(move |u, v| {
            let bumps = [
                (0.3, 0.3, 0.12, 0.5),
                (0.7, 0.4, 0.08, 0.7),
                (0.45, 0.75, 0.15, 0.4),
                (0.8, 0.8, 0.05, 0.3),
            ];
            let (mut s, mut su, mut sv) = (floor, 0.0, 0.0);
            for (cx, cy, sig, amp) in bumps {
                let (du, dv) = ((u - cx * w) / (sig * w), (v - cy * h) / (sig * h));
                let g = amp * (-(du * du + dv * dv)).exp();
                s -= g;
                su += 2.0 * du / (sig * w) * g;
                sv += 2.0 * dv / (sig * h) * g;
            }
            Some((s.max(0.0), su, sv))
        }),
        Shape::Boxes => Box::new(move |u, v| {
            let boxes = [
                (0.15, 0.2, 0.4, 0.45, 0.35),
                (0.55, 0.3, 0.85, 0.5, 0.6),
                (0.3, 0.6, 0.7, 0.85, 0.1),
            ];
            for (x0, y0, x1, y1, s) in boxes {
                if u > x0 * w && u < x1 * w && v > y0 * h && v < y1 * h {
                    return Some((s, 0.0, 0.0));
                }
            }
            Some((floor, 0.0, 0.0))
        }),
    };
    from_field(frame, &*field)
}

/// Bake one face of a small analytic scene (spheres and an axis-aligned box inside the
/// unit cube) by orthographic ray casting along −n: the "real model" of the tests.
/// Slab test: where the ray `o + t·dir` (t ≥ 0) enters the box `[lo, hi]`, and the outward
/// normal there (zero when `o` is inside).
pub fn ray_box(o: DVec3, dir: DVec3, lo: DVec3, hi: DVec3) -> Option<(f64, DVec3)> {
    let (mut t0, mut t1, mut nrm) = (0.0f64, f64::INFINITY, DVec3::ZERO);
    for k in 0..3 {
        if dir[k].abs() < 1e-12 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (a, b) = ((lo[k] - o[k]) / dir[k], (hi[k] - o[k]) / dir[k]);
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        if near > t0 {
            t0 = near;
            nrm = DVec3::ZERO;
            nrm[k] = -dir[k].signum();
        }
        t1 = t1.min(far);
    }
    (t0 <= t1).then_some((t0, nrm))
}

pub fn scene_face(bbox: &ReliefBox, face: Face) -> (FaceFrame, ReliefTexture) {
    let frame = bbox.frame(face);
    let mut tex = ReliefTexture::empty(frame.width, frame.height);
    let spheres = [
        (DVec3::new(0.35, 0.4, 0.45), 0.25, [220u8, 60, 40]),
        (DVec3::new(0.7, 0.65, 0.6), 0.2, [40, 200, 90]),
    ];
    let (blo, bhi, bcol) = (DVec3::new(0.15, 0.1, 0.05), DVec3::new(0.85, 0.3, 0.5), [60u8, 80, 230]);
    let dir = -frame.normal;
    let ext = frame.depth_extent();
    for j in 0..frame.height {
        for i in 0..frame.width {
            let o = frame.point(i as f64 + 0.5, j as f64 + 0.5, 0.0);
            let mut best: Option<(f64, DVec3, [u8; 3])> = None;
            for (c, r, col) in spheres {
                let oc = o - c;
                let b = oc.dot(dir);
                let q = b * b - (oc.length_squared() - r * r);
                if q >= 0.0 {
                    let t = -b - q.sqrt();
                    if t >= 0.0 && best.is_none_or(|(bt, _, _)| t < bt) {
                        best = Some((t, (o + t * dir - c).normalize(), col));
                    }
                }
            }
            if let Some((t0, nrm)) = ray_box(o, dir, blo, bhi) {
                if best.is_none_or(|(bt, _, _)| t0 < bt) {
                    best = Some((t0, nrm, bcol));
                }
            }
            if let Some((t, n, col)) = best {
                let s = t / ext;
                if s <= 1.0 {
                    let idx = tex.index(i, j);
                    let nt = frame.to_tangent(n);
                    tex.normal_depth[idx] = [nt.x as f32, nt.y as f32, nt.z as f32, s as f32];
                    let shade = pattern(i as f64, j as f64);
                    tex.color[idx] = [col[0] / 2 + shade[2] / 2, col[1], col[2], 255];
                }
            }
        }
    }
    (frame, tex)
}

/// View classes of the comparisons, as eyes relative to the face's centre.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// ~1.5 face sizes above, epipole inside the face.
    Near,
    /// ~50° from the normal, epipole outside.
    Oblique,
    /// ~78° from the normal.
    Grazing,
}

pub const VIEWS: [View; 3] = [View::Near, View::Oblique, View::Grazing];

pub fn eye(frame: &FaceFrame, view: View) -> DVec3 {
    let size = frame.a.length() * frame.width as f64;
    let centre = frame.origin + 0.5 * frame.width as f64 * frame.a + 0.5 * frame.height as f64 * frame.b;
    let (au, bv, n) = (frame.a.normalize(), frame.b.normalize(), frame.normal);
    let (dir, dist): (DVec3, f64) = match view {
        View::Near => (0.12 * au - 0.2 * bv + n, 1.5),
        View::Oblique => (0.9 * au + 0.5 * bv + 0.9 * n, 4.0),
        View::Grazing => (0.95 * au - 0.3 * bv + 0.21 * n, 6.0),
    };
    centre + dir.normalize() * dist * size
}

/// Differences between a variant's output and the reference's (same placement).
#[derive(Clone, Copy, Debug, Default)]
pub struct Diff {
    pub iou: f64,
    /// Fraction of texels covered in both whose source texel is more than 1 texel off.
    pub off: f64,
    /// Fraction of the reference's covered texels that the variant leaves empty.
    pub cracks: f64,
    /// Mean absolute colour difference (0–255, RGB) over texels covered in both.
    pub color: f64,
    /// Mean absolute depth difference in texels over texels covered in both.
    pub depth: f64,
    pub covered: usize,
}

pub fn diff(r: &WarpedFace, w: &WarpedFace, depth_texels: f64) -> Diff {
    assert_eq!((r.target_width, r.target_height), (w.target_width, w.target_height));
    let (ruv, wuv) = (r.source_uv().unwrap(), w.source_uv().unwrap());
    let (mut inter, mut union, mut off, mut cracks, mut rc) = (0usize, 0usize, 0usize, 0usize, 0usize);
    let (mut col, mut dep) = (0.0, 0.0);
    for k in 0..r.color().len() {
        // Covered: at least half coverage, what the renderer's threshold draws (feathered
        // silhouettes leave lower coverage around the edges, whose extent depends on the
        // order of writes).
        let (a, b) = (r.color()[k][3] >= 128, w.color()[k][3] >= 128);
        rc += a as usize;
        if a || b {
            union += 1;
        }
        if a && !b {
            cracks += 1;
        }
        if a && b {
            inter += 1;
            let (p, q) = (ruv[k], wuv[k]);
            if ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() > 1.0 {
                off += 1;
            }
            for c in 0..3 {
                col += (r.color()[k][c] as f64 - w.color()[k][c] as f64).abs() / 3.0;
            }
            dep += (r.normal_depth()[k][3] - w.normal_depth()[k][3]).abs() as f64 * depth_texels;
        }
    }
    let n = inter.max(1) as f64;
    Diff {
        iou: if union == 0 { 1.0 } else { inter as f64 / union as f64 },
        off: off as f64 / n,
        cracks: cracks as f64 / rc.max(1) as f64,
        color: col / n,
        depth: dep / n,
        covered: rc,
    }
}

/// Whether `v` draws by the two-pass variants' rules: depth-only tears (no normal joins of
/// steep steps) and no feathered silhouettes. One-pass shares the reference's rules.
pub fn two_pass_rules(v: Variant) -> bool {
    !matches!(v, Variant::OnePass | Variant::Reference)
}

/// `base` with the rules `v` draws by, for the reference `v` is checked against: a
/// reference with other rules differs by design, and feathering also grows its target by a
/// texel per side, so texel `k` of one would not be texel `k` of the other.
pub fn rules_of(v: Variant, base: WarpOptions) -> WarpOptions {
    if two_pass_rules(v) {
        WarpOptions {
            join_sine: 0.0,
            feather_edges: false,
            ..base
        }
    } else {
        base
    }
}

/// Where the ray from `eye` through the relief point `(u, v, s)` of `frame` meets the face
/// plane, in `out`'s target texel coordinates (texel `(x, y)` has its centre at `(x, y)`):
/// the projection computed directly here (a ray–plane intersection in object space), not
/// with the crate's pre-warp coefficients.
pub fn project_to_target(frame: &FaceFrame, out: &WarpedFace, eye: DVec3, u: f64, v: f64, s: f64) -> (f64, f64) {
    let x = frame.origin + u * frame.a + v * frame.b + s * frame.f;
    let t = (frame.origin - eye).dot(frame.normal) / (x - eye).dot(frame.normal);
    let p = eye + t * (x - eye) - frame.origin;
    let (pu, pv) = (p.dot(frame.a) / frame.a.length_squared(), p.dot(frame.b) / frame.b.length_squared());
    let (su, sv) = (out.width / out.target_width as f64, out.height / out.target_height as f64);
    ((pu - out.origin_u) / su - 0.5, (pv - out.origin_v) / sv - 0.5)
}

/// The reference's output against the projection computed in the test
/// ([`project_to_target`]), both ways.
#[derive(Clone, Copy, Debug, Default)]
pub struct Geometry {
    /// Target texels at full coverage (α ≥ 128) checked.
    pub shown: usize,
    /// Of those, texels whose surface point (tracked source `(u, v)` and depth `s`) does not
    /// project into the texel: the point drawn is not on the texel's ray.
    pub misplaced: usize,
    /// Covered source texels whose projection lands inside the target.
    pub texels: usize,
    /// Of those, texels with no target texel within one of their projection that is covered
    /// and shows a depth no greater than theirs: lost (a hole) or hidden behind something
    /// farther (a wrong depth test).
    pub lost: usize,
}

/// Check a reference warp (`out`, tracked) of `tex` from `eye` by direct projection: every
/// texel it shows must hold a surface point on that texel's ray, and every covered source
/// texel must be visible where it projects, or hidden behind something nearer the eye.
pub fn reference_geometry(frame: &FaceFrame, tex: &ReliefTexture, eye: DVec3, out: &WarpedFace) -> Geometry {
    assert_eq!(out.plane_depth, 0.0, "the check is for the face plane");
    let uv = out.source_uv().expect("a tracked warp");
    let (tw, th) = (out.target_width as i64, out.target_height as i64);
    let mut g = Geometry::default();
    for y in 0..th {
        for x in 0..tw {
            let k = (y * tw + x) as usize;
            if out.color()[k][3] < 128 {
                continue;
            }
            g.shown += 1;
            let (px, py) = project_to_target(frame, out, eye, uv[k][0] as f64, uv[k][1] as f64, out.normal_depth()[k][3] as f64);
            // A point inside the cell the texel's ray crosses projects onto the texel's
            // centre (up to f32 rounding of (u, v, s)); a splatted lone corner anywhere in
            // the texel.
            if !((px - x as f64).abs() <= 0.5 + 1e-3 && (py - y as f64).abs() <= 0.5 + 1e-3) {
                g.misplaced += 1;
            }
        }
    }
    for j in 0..frame.height {
        for i in 0..frame.width {
            let idx = tex.index(i, j);
            let s = tex.normal_depth[idx][3];
            if tex.color[idx][3] == 0 || !s.is_finite() {
                continue;
            }
            let s = s.clamp(0.0, 1.0) as f64;
            let (px, py) = project_to_target(frame, out, eye, i as f64 + 0.5, j as f64 + 0.5, s);
            let (cx, cy) = ((px + 0.5).floor() as i64, (py + 0.5).floor() as i64);
            if cx < 0 || cy < 0 || cx >= tw || cy >= th {
                continue;
            }
            g.texels += 1;
            // The texel's own target texel shows the surface a little beside the texel
            // (up to half a texel): on a steep slope or at a wall's top edge that may be
            // the deeper surface, so any neighbour showing it or something nearer will do.
            let seen = (cy - 1..=cy + 1).any(|yy| {
                (cx - 1..=cx + 1).any(|xx| {
                    let inside = xx >= 0 && yy >= 0 && xx < tw && yy < th;
                    inside && {
                        let k = (yy * tw + xx) as usize;
                        out.color()[k][3] > 0 && out.normal_depth()[k][3] as f64 <= s + 1e-3
                    }
                })
            });
            if !seen {
                g.lost += 1;
            }
        }
    }
    g
}
