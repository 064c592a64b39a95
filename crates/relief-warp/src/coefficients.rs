//! Pre-warp coefficients of one face for one eye, in the asset's convention.
//!
//! A surface point is `X = Cs + u·a + v·b + s·f` with `f = −n·extent` pointing into the box
//! and `s ∈ [0, 1]`. Write the eye `Ct` in the same frame, `Ct − Cs = e_u·a + e_v·b − H·f`,
//! so `H = (Ct − Cs)·n / extent > 0` is the eye's height above the face plane in units of
//! depth and `(e_u, e_v)` is the epipole (the eye projected along `f`). The ray from `Ct`
//! through `X` meets the plane `s = 0` at the ray parameter `t = H / (H + s)`, so
//!
//! ```text
//! u' = e_u + (u − e_u)·H/(H + s) = (u + k1·s) / (1 + k3·s)      k1 = e_u/H, k2 = e_v/H, k3 = 1/H
//! v' = e_v + (v − e_v)·H/(H + s) = (v + k2·s) / (1 + k3·s)
//! X  = Ct + (1 + k3·s)·(P − Ct),   P = Cs + u'·a + v'·b
//! ```
//!
//! With the eye on the outward side `k3 > 0` and `1 + k3·s ≥ 1`: the pre-warp is never
//! singular, and deeper texels slide toward the epipole. Homogeneously, for an eye `(x, w)`
//! (`w = 0`: a direction toward an eye at infinity) with `x − w·Cs = E_a·a + E_b·b + E_f·f`,
//! `(k1, k2, k3) = (E_a, E_b, w) / (−E_f)`: no division by `w`, so an eye at infinity is
//! exact (`k3 = 0`, a shear) and a far eye is as accurate as a near one. Everything here is
//! f64 and relative to `Cs`; only the per-texel work downstream is f32.

use glam::{DVec2, DVec3, DVec4};
use relief_core::FaceFrame;

/// Relative margin (of the face size and of the eye's distance) by which the eye must be on
/// the outward side of the face plane; closer than that the face is edge-on and skipped,
/// since its quad covers no area on screen and its texels collapse onto the epipole.
pub const EDGE_ON_MARGIN: f64 = 1e-6;

/// Why a face was not warped. The warper then leaves its output untouched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Skip {
    /// The eye is on the inward side of the face plane (the face looks away from it).
    #[error("eye is behind the face plane")]
    Behind,
    /// The eye lies on the face plane within the margin [`EDGE_ON_MARGIN`].
    #[error("face is seen edge-on (eye on its plane)")]
    EdgeOn,
    /// The texture's dimensions or buffers do not match the frame's.
    #[error("texture size does not match the face frame")]
    SizeMismatch,
}

/// Per-face, per-eye pre-warp coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// `k1 = e_u/H`: texels of u-shift per unit depth, before the perspective divide.
    pub k1: f64,
    /// `k2 = e_v/H`.
    pub k2: f64,
    /// `k3 = 1/H`, `H` the eye height in units of depth; 0 for an eye at infinity.
    pub k3: f64,
    /// The eye, homogeneous, in the frame relative to `Cs`: `(E_a, E_b, −E_f, w)`, normalised
    /// to unit length, with `−E_f > 0`. The epipole is `(E_a, E_b) / w` when `w > 0`.
    pub eye_frame: DVec4,
    /// The eye, homogeneous, in object space (`w = 0`: a direction toward it).
    pub eye: DVec4,
    /// Dual basis of `(a, b, f)`: `u = (p − Cs)·du` for a point `p`, etc.
    du: DVec3,
    dv: DVec3,
    origin: DVec3,
    normal: DVec3,
}

impl Coefficients {
    /// Coefficients for an eye at a point in object space.
    pub fn new(frame: &FaceFrame, eye: DVec3) -> Result<Coefficients, Skip> {
        Coefficients::from_homogeneous(frame, eye.extend(1.0))
    }

    /// Coefficients for a homogeneous eye `(x, w)`; `w = 0` means an eye at infinity in
    /// direction `x` (an orthographic view looking along `−x`).
    pub fn from_homogeneous(frame: &FaceFrame, eye: DVec4) -> Result<Coefficients, Skip> {
        let eye = if eye.w < 0.0 { -eye } else { eye };
        if !eye.is_finite() || eye == DVec4::ZERO {
            return Err(Skip::EdgeOn);
        }
        let (a, b, f, n) = (frame.a, frame.b, frame.f, frame.normal);
        let det = a.dot(b.cross(f));
        if !det.is_finite() || det == 0.0 {
            return Err(Skip::EdgeOn);
        }
        // Dual basis: (p·da, p·db, p·df) are p's components along (a, b, f).
        let da = b.cross(f) / det;
        let db = f.cross(a) / det;
        let df = a.cross(b) / det;
        let w = eye.w;
        let r = eye.truncate() - w * frame.origin;
        let (ea, eb, ef) = (r.dot(da), r.dot(db), r.dot(df));
        // Height test in object units, against both the face's size and the eye's distance
        // from the face centre, so a far grazing eye and a near eye on the plane both skip.
        let size = (a.length() * frame.width as f64)
            .max(b.length() * frame.height as f64)
            .max(f.length());
        let centre = 0.5 * frame.width as f64 * a + 0.5 * frame.height as f64 * b;
        let dist = (r - w * centre).length();
        let height = r.dot(n);
        let margin = EDGE_ON_MARGIN * (size * w).max(dist);
        if !(height.is_finite() && margin.is_finite()) {
            return Err(Skip::EdgeOn);
        }
        if height < -margin {
            return Err(Skip::Behind);
        }
        if height <= margin || -ef <= 0.0 {
            return Err(Skip::EdgeOn);
        }
        let hh = -ef;
        let g = DVec4::new(ea, eb, hh, w);
        let g = g / g.length();
        let k = DVec3::new(ea, eb, w) / hh;
        if !k.is_finite() || !g.is_finite() {
            return Err(Skip::EdgeOn);
        }
        Ok(Coefficients {
            k1: k.x,
            k2: k.y,
            k3: k.z,
            eye_frame: g,
            eye,
            du: da,
            dv: db,
            origin: frame.origin,
            normal: n,
        })
    }

    /// The epipole `(e_u, e_v)` in texel coordinates, or `None` for an eye at infinity.
    pub fn epipole(&self) -> Option<DVec2> {
        let g = self.eye_frame;
        (g.w > 0.0).then(|| DVec2::new(g.x / g.w, g.y / g.w)).filter(|e| e.is_finite())
    }

    /// Eye height above the face plane in object units (`+∞` for an eye at infinity).
    pub fn height(&self) -> f64 {
        if self.eye.w > 0.0 {
            (self.eye.truncate() / self.eye.w - self.origin).dot(self.normal)
        } else {
            f64::INFINITY
        }
    }

    /// The pre-warp of one texel coordinate, f64: `(u + k1·s) / (1 + k3·s)`.
    #[inline]
    pub fn warp_u(&self, u: f64, s: f64) -> f64 {
        (u + self.k1 * s) / (1.0 + self.k3 * s)
    }

    /// `(v + k2·s) / (1 + k3·s)`.
    #[inline]
    pub fn warp_v(&self, v: f64, s: f64) -> f64 {
        (v + self.k2 * s) / (1.0 + self.k3 * s)
    }

    /// `1 + k3·s`: the ratio of the eye distances of the surface point and of its image on
    /// the plane. Multiply a fragment's eye-space depth on the quad by it to get the relief's.
    #[inline]
    pub fn depth_factor(&self, s: f64) -> f64 {
        1.0 + self.k3 * s
    }

    /// The surface point seen through plane coordinates `(u', v')` at warped depth `s`:
    /// `X = Ct + (1 + k3·s)(P − Ct) = P + s·(w·P − x)/H_h` (homogeneous eye, `H_h = −E_f`),
    /// finite for an eye at infinity as well.
    pub fn surface_point(&self, frame: &FaceFrame, u: f64, v: f64, s: f64) -> DVec3 {
        let p = frame.origin + u * frame.a + v * frame.b;
        let x = self.eye.truncate();
        let w = self.eye.w;
        let hh = -(x - w * frame.origin).dot(self.dual_f(frame));
        p + s * (w * p - x) / hh
    }

    fn dual_f(&self, frame: &FaceFrame) -> DVec3 {
        let det = frame.a.dot(frame.b.cross(frame.f));
        frame.a.cross(frame.b) / det
    }

    /// Exact 3-D projection of an object-space point onto the face plane from the eye,
    /// as texel coordinates `(u', v')`: the ray–plane intersection the equations replace.
    pub fn project(&self, p: DVec3) -> DVec2 {
        let (x, w) = (self.eye.truncate(), self.eye.w);
        let q = if w > 0.0 {
            let ct = x / w;
            let t = (ct - self.origin).dot(self.normal) / (ct - p).dot(self.normal);
            ct + t * (p - ct)
        } else {
            p - x * ((p - self.origin).dot(self.normal) / x.dot(self.normal))
        };
        let d = q - self.origin;
        DVec2::new(d.dot(self.du), d.dot(self.dv))
    }
}

impl Coefficients {
    /// All-zero coefficients for a warper output that has not been written yet.
    pub(crate) fn placeholder() -> Coefficients {
        Coefficients {
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            eye_frame: DVec4::Z,
            eye: DVec4::Z,
            du: DVec3::X,
            dv: DVec3::Y,
            origin: DVec3::ZERO,
            normal: DVec3::Z,
        }
    }
}
