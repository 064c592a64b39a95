//! One cell of the one-pass warp: the [`OnePass`] state a frame's drawing shares, and how a
//! cell (the square between four neighbouring texel centres) is drawn: two interpolated
//! triangles when it is valid, its covered corners splatted when it is not.
//!
//! This file owns the cell rule (which corners, joins, ghosts, splats) and what each
//! covered target texel receives. The order of cells and the split into parallel tasks are
//! [`super::driver`]'s; the texel centres a triangle covers are [`super::raster`]'s; torn
//! cells drawn as skins are [`super::skin`]'s.

use super::feather::{frame_coords, frame_index, isolated, Prep};
use super::raster::{raster, texel_box, Clip};
use crate::buffers::SharedPlane;
use crate::joins::Joins;
use crate::kernel::{blend3, Attrs};
use crate::skins::Skins;
use relief_core::ReliefTexture;

/// One frame of the one-pass warp: the source texture, its texels' target positions and
/// prepared attributes ([`super::prepare`]), the target it paints and the rules every cell
/// follows (joins, skins). Built once per frame by the warper; [`OnePass::run`] draws it.
pub(crate) struct OnePass<'a> {
    pub tex: &'a ReliefTexture,
    pub pos: &'a [[f32; 2]],
    pub prep: &'a [Prep],
    /// Per source column, a conservative range of the target x its covered texels land on
    /// (see [`super::column_reach`]).
    pub reach: &'a [[f32; 2]],
    /// Per source row, the columns outside which none of its texels is a usable corner
    /// (`[lo, hi]`, inclusive; `lo > hi`: none), from [`super::positions`]: cells with no
    /// corner inside are skipped, as they would draw nothing.
    pub spans: &'a [[i32; 2]],
    pub dst: SharedPlane<'a>,
    pub tw: usize,
    pub th: usize,
    pub joins: Joins,
    /// Draw torn cells as carved skins ([`crate::skins`]).
    pub skins: Option<&'a Skins<'a>>,
}

impl OnePass<'_> {
    #[inline(always)]
    fn texel(&self, i: i64, j: i64) -> Option<usize> {
        let (w, h) = (self.tex.width as i64, self.tex.height as i64);
        let idx = if i < 0 || j < 0 || i >= w || j >= h {
            // Just outside: a ghost when feathering (the frame after the texels).
            frame_index(i, j, w, h).filter(|&k| k < self.prep.len())?
        } else {
            (j * w + i) as usize
        };
        self.prep[idx].ok.then_some(idx)
    }

    /// The columns `[lo, hi]` of the usable corners of cell row `j` (source rows `j` and
    /// `j + 1`, those inside the texture).
    pub(super) fn cell_span(&self, j: i64) -> [i64; 2] {
        let h = self.tex.height as i64;
        let (mut lo, mut hi) = (i64::MAX, i64::MIN);
        for r in [j, j + 1] {
            if (0..h).contains(&r) {
                if let Some(&[a, b]) = self.spans.get(r as usize) {
                    if a <= b {
                        (lo, hi) = (lo.min(a as i64), hi.max(b as i64));
                    }
                }
            }
        }
        [lo, hi]
    }

    #[inline(always)]
    pub(super) fn attrs<const TRACK: bool>(&self, idx: usize) -> Attrs {
        let (w, h) = (self.tex.width as usize, self.tex.height as usize);
        let uv = if TRACK {
            let (i, j) = if idx < w * h {
                ((idx % w) as i64, (idx / w) as i64)
            } else {
                frame_coords(idx - w * h, w as i64, h as i64)
            };
            [i as f32 + 0.5, j as f32 + 0.5]
        } else {
            [0.0; 2]
        };
        let p = &self.prep[idx];
        Attrs { nd: p.nd, col: p.col, uv }
    }

    #[inline(always)]
    pub(super) fn write(&self, x: i64, y: i64, a: &Attrs) {
        let idx = y as usize * self.tw + x as usize;
        // SAFETY: (x, y) lies in this task's clip rectangle; quadrant rectangles are disjoint
        // and the straddling cells run after all quadrants.
        unsafe { self.dst.put(idx, a.col, a.nd, a.uv) }
    }

    fn splat<const TRACK: bool>(&self, idx: usize, clip: Clip) {
        let [x, y] = self.pos[idx];
        let (x, y) = (x + 0.5, y + 0.5);
        if x >= clip.x0 as f32 && x < (clip.x1 + 1) as f32 && y >= clip.y0 as f32 && y < (clip.y1 + 1) as f32 {
            self.write(x as i64, y as i64, &self.attrs::<TRACK>(idx));
        }
    }

    #[inline(always)]
    pub(super) fn cell<const TRACK: bool>(&self, i: i64, j: i64, clip: Clip) {
        let w = self.tex.width as i64;
        let c = if i >= 0 && j >= 0 && i + 1 < w && j + 1 < self.tex.height as i64 {
            // An interior cell: its corners are in range.
            let k = (j * w + i) as usize;
            let ok = |k: usize| self.prep[k].ok.then_some(k);
            [ok(k), ok(k + 1), ok(k + w as usize), ok(k + w as usize + 1)]
        } else {
            [
                self.texel(i, j),
                self.texel(i + 1, j),
                self.texel(i, j + 1),
                self.texel(i + 1, j + 1),
            ]
        };
        let g = |k: usize| self.prep[k].ghost;
        let valid = match c {
            [Some(a), Some(b), Some(cc), Some(d)] => {
                let nd = |k: usize| &self.prep[k].nd;
                !(g(a) && g(b) && g(cc) && g(d)) && self.joins.cell([nd(a), nd(b), nd(cc), nd(d)])
            }
            _ => false,
        };
        if !valid {
            for idx in c.into_iter().flatten() {
                if !g(idx) {
                    self.splat::<TRACK>(idx, clip);
                }
            }
            if let (Some(sk), [Some(a), Some(b), Some(cc), Some(d)]) = (self.skins, c) {
                if !(g(a) || g(b) || g(cc) || g(d)) {
                    self.skin_cell::<TRACK>(sk, i, j, [a, b, cc, d], clip);
                }
            }
            return;
        }
        let soft = c.into_iter().flatten().any(g);
        if soft {
            // A texel with no covered 4-neighbour (a lone point, a diagonal chain) would keep
            // under half coverage at every target texel centre: splat it as before.
            for (n, k) in c.iter().enumerate() {
                let k = k.unwrap_or(0);
                if !g(k) && isolated(self.tex, i + (n & 1) as i64, j + (n >> 1) as i64) {
                    self.splat::<TRACK>(k, clip);
                }
            }
        }
        let [a, b, cc, d] = c.map(|k| k.unwrap_or(0));
        let p = [self.pos[a], self.pos[b], self.pos[cc], self.pos[d]];
        // Early out: no texel centre inside the cell's bounding box (minification).
        let [bx0, by0, bx1, by1] = texel_box(&p, clip);
        if !(bx0 <= bx1 && by0 <= by1) {
            return;
        }
        let at = [
            self.attrs::<TRACK>(a),
            self.attrs::<TRACK>(b),
            self.attrs::<TRACK>(cc),
            self.attrs::<TRACK>(d),
        ];
        self.triangle([p[0], p[1], p[3]], [&at[0], &at[1], &at[3]], clip, soft);
        self.triangle([p[0], p[3], p[2]], [&at[0], &at[3], &at[2]], clip, soft);
    }

    /// `soft`: a cell with a ghost corner, whose texels below half coverage only replace
    /// emptier ones ([`super::feather::ghost_depth`]).
    #[inline(always)]
    fn triangle(&self, p: [[f32; 2]; 3], a: [&Attrs; 3], clip: Clip, soft: bool) {
        raster::<false>(&p, clip, |x, y, [w0, w1, w2]| {
            let mut r = *a[0];
            for k in 0..4 {
                r.nd[k] = a[0].nd[k] * w0 + a[1].nd[k] * w1 + a[2].nd[k] * w2;
            }
            r.col = blend3([a[0].col, a[1].col, a[2].col], [w0, w1, w2]);
            // The weights sum to 1 only up to rounding; depth stays in [0, 1].
            r.nd[3] = r.nd[3].clamp(0.0, 1.0);
            for k in 0..2 {
                r.uv[k] = a[0].uv[k] * w0 + a[1].uv[k] * w1 + a[2].uv[k] * w2;
            }
            if soft {
                let alpha = (r.col >> 24) as u8;
                // SAFETY: as `write`: (x, y) is in this task's clip rectangle.
                if alpha < 128 && unsafe { self.dst.alpha(y as usize * self.tw + x as usize) } >= alpha {
                    return;
                }
            }
            self.write(x, y, &r);
        });
    }
}
