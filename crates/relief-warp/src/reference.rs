//! The exact, slow 3-D reference (for tests and evaluation, not for frames).
//!
//! Each texel centre `X = Cs + u·a + v·b + s·f` is projected onto the face plane by the
//! exact ray–plane intersection from the eye (no pre-warp equations). Each valid cell (same
//! rule as the one-pass variant: four covered corners, no edge spanning a tear) is two
//! planar 3-D triangles, rasterised with perspective-correct interpolation (attributes over
//! `D = 1 + k3·s`, the ratio of eye distances, are affine in the plane) and a depth test on
//! the interpolated depth `s` (along one ray through the plane, `s` grows with distance from
//! the eye). No triangle is culled and no order is assumed. Invalid cells splat their
//! covered corners with the same depth test. Joins and feathered silhouettes follow the
//! one-pass rules (`joins.rs`, `one_pass::ghost_prep`).

use relief_core::{FaceFrame, ReliefTexture};

use crate::buffers::{Plane, SharedPlane};
use crate::coefficients::Coefficients;
use crate::joins::Joins;
use crate::kernel::{blend3, clean_depth, covered, load_attrs, Attrs};
use crate::one_pass::{ghost_prep, isolated};
use crate::target::Placement;

pub(crate) struct Reference<'a> {
    pub frame: &'a FaceFrame,
    pub tex: &'a ReliefTexture,
    pub c: &'a Coefficients,
    pub place: Placement,
    pub joins: Joins,
    pub feather: bool,
    pub track: bool,
}

struct Vertex {
    x: f64,
    y: f64,
    inv_d: f64,
    a: Attrs,
    ghost: bool,
}

impl Reference<'_> {
    /// The cell corner at texel `(i, j)`: a covered texel, or (feathering) a ghost, which may
    /// lie just outside the texture ([`ghost_prep`]).
    fn corner(&self, i: i64, j: i64) -> Option<Vertex> {
        let (w, h) = (self.tex.width as i64, self.tex.height as i64);
        let inside = i >= 0 && j >= 0 && i < w && j < h;
        let k = (j.clamp(0, h - 1) * w + i.clamp(0, w - 1)) as usize;
        let (color, nd) = (self.tex.color[k], self.tex.normal_depth[k]);
        let (u, v) = (i as f64 + 0.5, j as f64 + 0.5);
        let uv = if self.track { [u as f32, v as f32] } else { [0.0; 2] };
        let (mut a, ghost) = if inside && covered(color, nd) {
            (load_attrs(color, nd, uv), false)
        } else if self.feather {
            let g = ghost_prep(self.tex, i, j)?;
            (Attrs { nd: g.nd, col: g.col, uv }, true)
        } else {
            return None;
        };
        a.nd[3] = clean_depth(a.nd[3]);
        let s = a.nd[3] as f64;
        let p = self.c.project(self.frame.point(u, v, s));
        let x = (p.x - self.place.u.origin) / self.place.u.scale - 0.5;
        let y = (p.y - self.place.v.origin) / self.place.v.scale - 0.5;
        Some(Vertex {
            x,
            y,
            inv_d: 1.0 / self.c.depth_factor(s),
            a,
            ghost,
        })
    }

    /// Render into `dst` (already sized and cleared) using `zbuf` as scratch.
    pub fn run(&self, dst: &mut Plane, zbuf: &mut Vec<f32>) {
        let (tw, th) = (dst.w, dst.h);
        zbuf.clear();
        zbuf.resize(tw * th, f32::MAX);
        let out = dst.shared();
        let (w, h) = (self.tex.width as i64, self.tex.height as i64);
        if w == 0 || h == 0 {
            return;
        }
        for j in -1..h {
            for i in -1..w {
                let c = [
                    self.corner(i, j),
                    self.corner(i + 1, j),
                    self.corner(i, j + 1),
                    self.corner(i + 1, j + 1),
                ];
                let valid = match &c {
                    [Some(a), Some(b), Some(cc), Some(d)] => {
                        !(a.ghost && b.ghost && cc.ghost && d.ghost) && self.joins.cell([&a.a.nd, &b.a.nd, &cc.a.nd, &d.a.nd])
                    }
                    _ => false,
                };
                if !valid {
                    for v in c.iter().flatten().filter(|v| !v.ghost) {
                        splat(v, &out, zbuf, (tw, th));
                    }
                    continue;
                }
                let soft = c.iter().flatten().any(|v| v.ghost);
                let v = c.map(Option::unwrap);
                if soft {
                    // As one-pass: a texel with no covered 4-neighbour is also splatted.
                    for (n, v) in v.iter().enumerate() {
                        if !v.ghost && isolated(self.tex, i + (n & 1) as i64, j + (n >> 1) as i64) {
                            splat(v, &out, zbuf, (tw, th));
                        }
                    }
                }
                self.triangle([&v[0], &v[1], &v[3]], &out, zbuf, (tw, th), soft);
                self.triangle([&v[0], &v[3], &v[2]], &out, zbuf, (tw, th), soft);
            }
        }
    }

    /// `soft`: a cell with a ghost corner; its texels below half coverage only replace
    /// emptier ones and leave the depth buffer alone.
    fn triangle(&self, v: [&Vertex; 3], out: &SharedPlane<'_>, zbuf: &mut [f32], (tw, th): (usize, usize), soft: bool) {
        let area = (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x);
        if !(area.abs() > 1e-15) {
            return;
        }
        let x0 = v.iter().map(|p| p.x).fold(f64::INFINITY, f64::min).ceil().max(0.0);
        let x1 = v.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max).floor().min(tw as f64 - 1.0);
        let y0 = v.iter().map(|p| p.y).fold(f64::INFINITY, f64::min).ceil().max(0.0);
        let y1 = v.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max).floor().min(th as f64 - 1.0);
        if !(x0 <= x1 && y0 <= y1) {
            return;
        }
        let inv = 1.0 / area;
        for y in y0 as usize..=y1 as usize {
            for x in x0 as usize..=x1 as usize {
                let (px, py) = (x as f64, y as f64);
                let b0 = ((v[2].x - v[1].x) * (py - v[1].y) - (v[2].y - v[1].y) * (px - v[1].x)) * inv;
                let b1 = ((v[0].x - v[2].x) * (py - v[2].y) - (v[0].y - v[2].y) * (px - v[2].x)) * inv;
                let b2 = 1.0 - b0 - b1;
                let eps = -1e-9;
                if b0 < eps || b1 < eps || b2 < eps {
                    continue;
                }
                // Perspective-correct weights: screen barycentrics over D, renormalised.
                let (w0, w1, w2) = (b0.max(0.0) * v[0].inv_d, b1.max(0.0) * v[1].inv_d, b2.max(0.0) * v[2].inv_d);
                let sum = w0 + w1 + w2;
                if !(sum > 0.0) {
                    continue;
                }
                let (w0, w1, w2) = ((w0 / sum) as f32, (w1 / sum) as f32, (w2 / sum) as f32);
                let mut r = v[0].a;
                for k in 0..4 {
                    r.nd[k] = v[0].a.nd[k] * w0 + v[1].a.nd[k] * w1 + v[2].a.nd[k] * w2;
                }
                r.col = blend3([v[0].a.col, v[1].a.col, v[2].a.col], [w0, w1, w2]);
                // The weights sum to 1 only up to rounding; depth stays in [0, 1].
                r.nd[3] = r.nd[3].clamp(0.0, 1.0);
                for k in 0..2 {
                    r.uv[k] = v[0].a.uv[k] * w0 + v[1].a.uv[k] * w1 + v[2].a.uv[k] * w2;
                }
                let idx = y * tw + x;
                let alpha = (r.col >> 24) as u8;
                if soft && alpha < 128 {
                    // SAFETY: the reference runs on one thread.
                    if unsafe { out.alpha(idx) } < alpha {
                        unsafe { out.put(idx, r.col, r.nd, r.uv) }
                    }
                } else {
                    depth_write(out, zbuf, idx, &r);
                }
            }
        }
    }
}

/// A covered corner into the target texel containing it, depth-tested.
fn splat(v: &Vertex, out: &SharedPlane<'_>, zbuf: &mut [f32], (tw, th): (usize, usize)) {
    let (x, y) = ((v.x + 0.5).floor(), (v.y + 0.5).floor());
    if x >= 0.0 && y >= 0.0 && x < tw as f64 && y < th as f64 {
        depth_write(out, zbuf, y as usize * tw + x as usize, &v.a);
    }
}

fn depth_write(out: &SharedPlane<'_>, zbuf: &mut [f32], idx: usize, a: &Attrs) {
    if a.nd[3] < zbuf[idx] {
        zbuf[idx] = a.nd[3];
        // SAFETY: the reference runs on one thread.
        unsafe { out.put(idx, a.col, a.nd, a.uv) }
    }
}
