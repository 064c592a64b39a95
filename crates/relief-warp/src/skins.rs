//! Skins: surface that no face sees, filled in across tears and carved by the other faces.
//!
//! Six single-layer faces cannot see every surface of a concave model: the inner sides of
//! two legs face each other, the inside of an arm faces the body. In the face that looks
//! along such a wall, the wall is a tear: a covered texel on its top edge beside a covered
//! texel far deeper at its foot. The one-pass warp tears there, and wherever the eye sees
//! the wall a hole opens (about 1–5 % of the pixels of the bundled models' views).
//!
//! A *skin* draws a torn cell anyway, as the straight wall between its corners: depth and
//! colour interpolated (perspective-correctly: the cell spans a large depth range, across
//! which the warp is far from affine), the normal that of the cell's own triangle in the
//! face's tangent space (a wall's, nearly perpendicular to the face), stored at length
//! [`SKIN_NORMAL_LENGTH`] so the renderer lets any face that sees real surface there win. A skin only fills target texels that
//! are still empty: it never covers what the face itself saw.
//!
//! Across a tear between separate parts (an arm held away from the body, an overhang) the
//! straight wall would be a membrane over free space. The other faces of the object tell
//! the two apart: a skin point is *carved* (not drawn) when some other face sees past it:
//! the point projects inside that face, and none of the 2 × 2 texels around it is covered at
//! a depth up to [`CARVE_TOLERANCE`] texels beyond the point's. Points no other face can
//! judge (outside their rectangles) are kept.

use glam::DVec3;
use relief_core::{FaceFrame, ReliefTexture};

use crate::kernel::{clean_depth, covered};

/// A carving face must see past a skin point by more than this many of its texels (of
/// depth) before the point counts as free space: the point lies within half a texel of the
/// wall it stands for, and the faces' depths are quantised to their texels.
pub const CARVE_TOLERANCE: f32 = 1.5;

/// Skin texels store their normal scaled to this length (every other texel's is at most 1),
/// so the renderer can tell them apart after bilinear filtering and let real surface from
/// any face win over them (`SKIN_DEPTH_BIAS` in the relief shader).
pub const SKIN_NORMAL_LENGTH: f32 = 2.0;

/// Another face of the object, as a carving test: texel coordinates and depth of a point
/// given relative to the warped face's origin.
#[derive(Clone, Copy, Debug)]
struct Carver<'a> {
    /// Its index in the object's faces the skins were made with.
    face: usize,
    /// The warped face's origin minus this face's, object space.
    offset: [f32; 3],
    du: [f32; 3],
    dv: [f32; 3],
    df: [f32; 3],
    tol: f32,
    tex: &'a ReliefTexture,
}

/// The warped face's geometry and the object's other faces, for drawing skins.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Skins<'a> {
    a: [f32; 3],
    b: [f32; 3],
    f: [f32; 3],
    /// Tangent-space lengths of one texel along u and v, and of depth 1.
    ta: f32,
    tb: f32,
    te: f32,
    /// The warp's `k3`: a skin spans a large depth range within one cell, so its attributes
    /// are interpolated perspective-correctly, weighting corner `k` by `1/(1 + k3·s_k)`.
    pub k3: f32,
    carvers: [Option<Carver<'a>>; 6],
    /// The face's layer 1 (right behind the first), if it has one: where it covers a corner of a torn cell,
    /// it holds the surface behind the tear, and the cell gets no skin.
    behind: Option<&'a ReliefTexture>,
}

/// The skins of one warp as numbers, for a warp run outside this crate:
/// the plane's axes (object space, per texel and per unit depth), their tangent-space lengths
/// (`texel`: u, v, depth), the clamped `k3`, and up to six carving faces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkinTerms {
    pub a: [f32; 3],
    pub b: [f32; 3],
    pub f: [f32; 3],
    pub texel: [f32; 3],
    pub k3: f32,
    pub carvers: [Option<CarverTerms>; 6],
}

/// One carving face ([`SkinTerms`]): a point `x` relative to the warped plane's origin is at
/// `p = x + offset`, texel coordinates `(p·du, p·dv)` and depth `p·df` in that face, whose
/// texture (`faces[face]` of the warp, `width × height`) sees past it where none of the
/// 2 × 2 covered texels around it is deeper than `p·df + tolerance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarverTerms {
    pub face: usize,
    pub offset: [f32; 3],
    pub du: [f32; 3],
    pub dv: [f32; 3],
    pub df: [f32; 3],
    pub tolerance: f32,
    pub width: u32,
    pub height: u32,
}

fn v3(d: DVec3) -> [f32; 3] {
    d.as_vec3().to_array()
}

fn dot(p: [f32; 3], q: [f32; 3]) -> f32 {
    p[0] * q[0] + p[1] * q[1] + p[2] * q[2]
}

impl<'a> Skins<'a> {
    /// Skins for `frame` (the plane warped into, perhaps an inner one) carved by `others`
    /// (the object's other faces; more than six are ignored), none where the face's second
    /// layer `behind` covers a corner.
    pub fn new(
        frame: &FaceFrame,
        k3: f64,
        others: impl Iterator<Item = (usize, &'a FaceFrame, &'a ReliefTexture)>,
        behind: Option<&'a ReliefTexture>,
    ) -> Skins<'a> {
        let mut carvers = [None; 6];
        for (slot, (face, g, tex)) in carvers.iter_mut().zip(others) {
            let dual = |d: DVec3| {
                let l = d.length_squared();
                if l > 0.0 && l.is_finite() {
                    v3(d / l)
                } else {
                    [0.0; 3]
                }
            };
            let extent = g.depth_extent();
            let tol = CARVE_TOLERANCE as f64 * g.a.length() / extent;
            if tex.width != g.width || tex.height != g.height || !(tol.is_finite() && extent > 0.0) {
                continue;
            }
            *slot = Some(Carver {
                face,
                offset: v3(frame.origin - g.origin),
                du: dual(g.a),
                dv: dual(g.b),
                df: dual(g.f),
                tol: tol as f32,
                tex,
            });
        }
        Skins {
            a: v3(frame.a),
            b: v3(frame.b),
            f: v3(frame.f),
            ta: frame.a.length() as f32,
            tb: frame.b.length() as f32,
            te: frame.depth_extent() as f32,
            k3: if k3.is_finite() { k3.max(0.0) as f32 } else { 0.0 },
            carvers,
            behind: behind.filter(|t| t.width == frame.width && t.height == frame.height),
        }
    }

    /// The numbers of these skins, for a warp run elsewhere (relief-render's GPU pass).
    pub fn terms(&self) -> SkinTerms {
        SkinTerms {
            a: self.a,
            b: self.b,
            f: self.f,
            texel: [self.ta, self.tb, self.te],
            k3: self.k3,
            carvers: self.carvers.map(|c| {
                c.map(|c| CarverTerms {
                    face: c.face,
                    offset: c.offset,
                    du: c.du,
                    dv: c.dv,
                    df: c.df,
                    tolerance: c.tol,
                    width: c.tex.width,
                    height: c.tex.height,
                })
            }),
        }
    }

    /// Whether layer 1 covers a corner of the cell whose first corner is source
    /// texel `(i, j)`.
    pub fn behind_covers(&self, i: i64, j: i64) -> bool {
        let Some(t) = self.behind else { return false };
        let (w, h) = (t.width as i64, t.height as i64);
        [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)].into_iter().any(|(x, y)| {
            if x < 0 || y < 0 || x >= w || y >= h {
                return false;
            }
            let k = (y * w + x) as usize;
            covered(t.color[k], t.normal_depth[k])
        })
    }

    /// Whether some other face sees past the point at source coordinates `(u, v)`, depth `s`.
    pub fn carved(&self, u: f32, v: f32, s: f32) -> bool {
        let x = [0, 1, 2].map(|k| u * self.a[k] + v * self.b[k] + s * self.f[k]);
        self.carvers.iter().flatten().any(|c| {
            let p = [0, 1, 2].map(|k| x[k] + c.offset[k]);
            let (cu, cv, cs) = (dot(p, c.du), dot(p, c.dv), dot(p, c.df));
            let (w, h) = (c.tex.width as i64, c.tex.height as i64);
            if !(cu >= 0.0 && cv >= 0.0 && cu < w as f32 && cv < h as f32) {
                return false;
            }
            let (i0, j0) = ((cu - 0.5).floor() as i64, (cv - 0.5).floor() as i64);
            for j in [j0, j0 + 1] {
                for i in [i0, i0 + 1] {
                    let (i, j) = (i.clamp(0, w - 1), j.clamp(0, h - 1));
                    let k = (j * w + i) as usize;
                    let (col, nd) = (c.tex.color[k], c.tex.normal_depth[k]);
                    if covered(col, nd) && clean_depth(nd[3]) <= cs + c.tol {
                        return false;
                    }
                }
            }
            true
        })
    }

    /// Tangent-space unit normal of the triangle through the source points `(u, v, s)`,
    /// facing out of the face (`z ≥ 0`), as a height field's always does.
    pub fn normal(&self, p: [[f32; 3]; 3]) -> [f32; 3] {
        let t = p.map(|[u, v, s]| [u * self.ta, -v * self.tb, -s * self.te]);
        let e1 = [0, 1, 2].map(|k| t[1][k] - t[0][k]);
        let e2 = [0, 1, 2].map(|k| t[2][k] - t[0][k]);
        let mut n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        if n[2] < 0.0 {
            n = n.map(|x| -x);
        }
        let l = dot(n, n).sqrt();
        if l > 0.0 && l.is_finite() {
            n.map(|x| x / l)
        } else {
            [0.0, 0.0, 1.0]
        }
    }
}
