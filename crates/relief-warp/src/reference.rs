//! The exact, slow 3-D reference (for tests and evaluation, not for frames).
//!
//! Each texel centre `X = Cs + u·a + v·b + s·f` is projected onto the face plane by the
//! exact ray–plane intersection from the eye (no pre-warp equations). Each valid cell (same
//! rule as the one-pass variant: four covered corners, no edge spanning a tear) is two
//! planar 3-D triangles, rasterised with perspective-correct interpolation (attributes over
//! `D = 1 + k3·s`, the ratio of eye distances, are affine in the plane) and a depth test on
//! the interpolated depth `s` (along one ray through the plane, `s` grows with distance from
//! the eye). No triangle is culled and no order is assumed. Invalid cells splat their
//! covered corners with the same depth test.

use relief_core::{FaceFrame, ReliefTexture};

use crate::buffers::{Plane, SharedPlane};
use crate::coefficients::Coefficients;
use crate::joins::Joins;
use crate::line::{blend3, clean_depth, covered, load_attrs, Attrs};
use crate::target::Placement;

pub(crate) struct Reference<'a> {
    pub frame: &'a FaceFrame,
    pub tex: &'a ReliefTexture,
    pub c: &'a Coefficients,
    pub place: Placement,
    pub joins: Joins,
    pub track: bool,
}

struct Vertex {
    x: f64,
    y: f64,
    inv_d: f64,
    a: Attrs,
}

impl Reference<'_> {
    /// Target coordinates of texel (i, j) by 3-D projection.
    fn vertex(&self, idx: usize) -> Vertex {
        let w = self.tex.width as usize;
        let (i, j) = (idx % w, idx / w);
        let (u, v) = (i as f64 + 0.5, j as f64 + 0.5);
        let nd = self.tex.normal_depth[idx];
        let s = clean_depth(nd[3]) as f64;
        let p = self.c.project(self.frame.point(u, v, s));
        let x = (p.x - self.place.u.origin) / self.place.u.scale - 0.5;
        let y = (p.y - self.place.v.origin) / self.place.v.scale - 0.5;
        let uv = if self.track { [u as f32, v as f32] } else { [0.0; 2] };
        Vertex {
            x,
            y,
            inv_d: 1.0 / self.c.depth_factor(s),
            a: load_attrs(self.tex.color[idx], nd, uv),
        }
    }

    fn texel(&self, i: i64, j: i64) -> Option<usize> {
        let (w, h) = (self.tex.width as i64, self.tex.height as i64);
        if i < 0 || j < 0 || i >= w || j >= h {
            return None;
        }
        let idx = (j * w + i) as usize;
        covered(self.tex.color[idx], self.tex.normal_depth[idx]).then_some(idx)
    }

    /// Render into `dst` (already sized and cleared) using `zbuf` as scratch.
    pub fn run(&self, dst: &mut Plane, zbuf: &mut Vec<f32>) {
        let (tw, th) = (dst.w, dst.h);
        zbuf.clear();
        zbuf.resize(tw * th, f32::MAX);
        let out = dst.shared();
        let (w, h) = (self.tex.width as i64, self.tex.height as i64);
        for j in -1..h {
            for i in -1..w {
                let c = [
                    self.texel(i, j),
                    self.texel(i + 1, j),
                    self.texel(i, j + 1),
                    self.texel(i + 1, j + 1),
                ];
                let valid = match c {
                    [Some(a), Some(b), Some(cc), Some(d)] => {
                        let nd = |k: usize| load_attrs(self.tex.color[k], self.tex.normal_depth[k], [0.0; 2]).nd;
                        self.joins.cell([&nd(a), &nd(b), &nd(cc), &nd(d)])
                    }
                    _ => false,
                };
                if !valid {
                    for idx in c.into_iter().flatten() {
                        let v = self.vertex(idx);
                        let (x, y) = ((v.x + 0.5).floor(), (v.y + 0.5).floor());
                        if x >= 0.0 && y >= 0.0 && x < tw as f64 && y < th as f64 {
                            depth_write(&out, zbuf, y as usize * tw + x as usize, &v.a);
                        }
                    }
                    continue;
                }
                let v = c.map(|k| self.vertex(k.unwrap_or(0)));
                self.triangle([&v[0], &v[1], &v[3]], &out, zbuf, tw, th);
                self.triangle([&v[0], &v[3], &v[2]], &out, zbuf, tw, th);
            }
        }
    }

    fn triangle(&self, v: [&Vertex; 3], out: &SharedPlane<'_>, zbuf: &mut [f32], tw: usize, th: usize) {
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
                depth_write(out, zbuf, y * tw + x, &r);
            }
        }
    }
}

fn depth_write(out: &SharedPlane<'_>, zbuf: &mut [f32], idx: usize, a: &Attrs) {
    if a.nd[3] < zbuf[idx] {
        zbuf[idx] = a.nd[3];
        // SAFETY: the reference runs on one thread.
        unsafe { out.put(idx, a.col, a.nd, a.uv) }
    }
}
