//! Skins in the one-pass warp: a torn cell with four covered corners drawn as the wall
//! between them ([`crate::skins`]), into target texels still empty.
//!
//! This file owns the glue: the cell's two triangles, flat-shaded and perspective-correct,
//! each point kept unless [`Skins`] carves it. What a skin is and how it is carved is
//! [`crate::skins`]'s; which cells are torn is [`super::cells`]'s.

use super::cells::OnePass;
use super::raster::{raster, texel_box, Clip};
use crate::kernel::{blend3, Attrs};
use crate::skins::{Skins, SKIN_NORMAL_LENGTH};

impl OnePass<'_> {
    /// A torn cell with four covered corners drawn as a skin ([`crate::skins`]): its two
    /// triangles, each flat-shaded with its own normal, into texels still empty, except
    /// where another face sees past the wall.
    #[cold]
    pub(super) fn skin_cell<const TRACK: bool>(&self, sk: &Skins<'_>, i: i64, j: i64, c: [usize; 4], clip: Clip) {
        if sk.behind_covers(i, j) {
            return;
        }
        let p = c.map(|k| self.pos[k]);
        let [bx0, by0, bx1, by1] = texel_box(&p, clip);
        if !(bx0 <= bx1 && by0 <= by1) {
            return;
        }
        let (u0, v0) = (i as f32 + 0.5, j as f32 + 0.5);
        let src = [[u0, v0], [u0 + 1.0, v0], [u0, v0 + 1.0], [u0 + 1.0, v0 + 1.0]];
        let at = c.map(|k| self.attrs::<TRACK>(k));
        for t in [[0, 1, 3], [0, 3, 2]] {
            let q = t.map(|n| [src[n][0], src[n][1], at[n].nd[3]]);
            let normal = sk.normal(q);
            self.skin_triangle::<TRACK>(sk, t.map(|n| p[n]), t.map(|n| &at[n]), q, normal, clip);
        }
    }

    #[cold]
    fn skin_triangle<const TRACK: bool>(
        &self,
        sk: &Skins<'_>,
        p: [[f32; 2]; 3],
        a: [&Attrs; 3],
        q: [[f32; 3]; 3],
        normal: [f32; 3],
        clip: Clip,
    ) {
        let rw = q.map(|c| 1.0 / (1.0 + sk.k3 * c[2]));
        // A skin triangle is long and thin (one texel across, a wall's height along): rows
        // visit only their spans.
        raster::<true>(&p, clip, |x, y, [w0, w1, w2]| {
            let idx = y as usize * self.tw + x as usize;
            // SAFETY: as `write`: (x, y) is in this task's clip rectangle.
            if unsafe { self.dst.alpha(idx) } != 0 {
                return;
            }
            // Perspective-correct: the target is the projection of the 3-D triangle.
            let (w0, w1, w2) = (w0 * rw[0], w1 * rw[1], w2 * rw[2]);
            let sum = w0 + w1 + w2;
            if !(sum > 0.0) {
                return;
            }
            let (w0, w1, w2) = (w0 / sum, w1 / sum, w2 / sum);
            let at = |k: usize| q[0][k] * w0 + q[1][k] * w1 + q[2][k] * w2;
            let s = at(2).clamp(0.0, 1.0);
            if sk.carved(at(0), at(1), s) {
                return;
            }
            let mut r = *a[0];
            r.nd = [
                normal[0] * SKIN_NORMAL_LENGTH,
                normal[1] * SKIN_NORMAL_LENGTH,
                normal[2] * SKIN_NORMAL_LENGTH,
                s,
            ];
            r.col = blend3([a[0].col, a[1].col, a[2].col], [w0, w1, w2]);
            if TRACK {
                r.uv = [at(0), at(1)];
            }
            self.write(x, y, &r);
        });
    }
}
