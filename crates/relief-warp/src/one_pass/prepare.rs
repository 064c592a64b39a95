//! Per-frame preparation of the one-pass warp: every texel's target position and prepared
//! attributes ([`positions`]), each source column's reach in the target ([`column_reach`]),
//! and the cleared target ([`clear`]).
//!
//! This file owns the work done once per frame before any cell is drawn, in parallel by
//! rows, and the same texels prepared once for a warp run elsewhere ([`prepared_grid`]:
//! relief-render's GPU pass). Which texels are ghosts is [`super::feather`]'s rule; drawing is left to
//! [`super::driver`] and [`super::cells`].

use rayon::prelude::*;
use relief_core::ReliefTexture;

use super::feather::{frame_coords, frame_len, ghost_prep, Prep};
use crate::buffers::{Plane, EMPTY_COLOR, EMPTY_ND};
use crate::kernel::{covered, load_attrs};
use crate::map::{AxisMap, PosFn};

/// Per-texel target positions and prepared texels, computed once per frame in parallel by
/// rows; with `feather`, also the ghosts ([`super::feather::ghost_depth`]), those just outside the texture
/// stored after it ([`super::feather::frame_index`]).
///
/// `spans` gets, per row (its first `height` entries), the columns `[lo, hi]` (inclusive; `lo > hi`: none) outside which
/// no texel of the row is a corner cells may use: the covered texels of the row and of the
/// rows beside it, widened by a texel (where ghosts can be). Outside it a texel is only
/// marked unusable, without its position: a layer behind the first covers a few per cent of
/// its face, and the cells skip what the spans leave out ([`super::cells::OnePass::spans`]).
pub(crate) fn positions(
    tex: &ReliefTexture,
    pu: &AxisMap,
    pv: &AxisMap,
    feather: bool,
    out: &mut Vec<[f32; 2]>,
    prep: &mut Vec<Prep>,
    spans: &mut Vec<[i32; 2]>,
) {
    let (w, h) = (tex.width as usize, tex.height as usize);
    let n = tex.len();
    let frame = if feather && w > 0 && h > 0 { frame_len(w, h) } else { 0 };
    out.resize(n + frame, [0.0; 2]);
    prep.resize(n + frame, Prep::default());
    // The widened spans, then each row's covered columns (what they are made from).
    spans.resize(2 * h, [0, -1]);
    if w == 0 || h == 0 {
        return;
    }
    let (widened, rows) = spans.split_at_mut(h);
    rows.par_iter_mut()
        .zip(tex.color.par_chunks(w).zip(tex.normal_depth.par_chunks(w)))
        .for_each(|(span, (col, nd))| {
            let first = col.iter().zip(nd).position(|(c, nd)| covered(*c, *nd));
            let last = col.iter().zip(nd).rposition(|(c, nd)| covered(*c, *nd));
            *span = match (first, last) {
                (Some(a), Some(b)) => [a as i32, b as i32],
                _ => [0, -1],
            };
        });
    let rows: &[[i32; 2]] = rows;
    widened.par_iter_mut().enumerate().for_each(|(r, span)| {
        let (mut lo, mut hi) = (i32::MAX, i32::MIN);
        for &[a, b] in &rows[r.saturating_sub(1)..(r + 2).min(h)] {
            if a <= b {
                (lo, hi) = (lo.min(a), hi.max(b));
            }
        }
        *span = if lo > hi {
            [0, -1]
        } else {
            [(lo - 1).max(0), (hi + 1).min(w as i32 - 1)]
        };
    });
    let widened: &[[i32; 2]] = widened;
    let (inner_pos, frame_pos) = out.split_at_mut(n);
    let (inner_prep, frame_prep) = prep.split_at_mut(n);
    inner_pos
        .par_chunks_mut(w)
        .zip(inner_prep.par_chunks_mut(w))
        .zip(tex.normal_depth.par_chunks(w).zip(tex.color.par_chunks(w)))
        .enumerate()
        .for_each(|(r, ((row, prow), (nd, col)))| {
            let [lo, hi] = widened[r];
            let v = r as f32 + 0.5;
            for (i, ((p, q), (nd, c))) in row.iter_mut().zip(prow.iter_mut()).zip(nd.iter().zip(col)).enumerate() {
                if (i as i32) < lo || (i as i32) > hi {
                    *q = Prep::default();
                    continue;
                }
                let ok = covered(*c, *nd);
                let ghost = if feather && !ok {
                    ghost_prep(tex, i as i64, r as i64)
                } else {
                    None
                };
                let a = load_attrs(*c, *nd, [0.0; 2]);
                *q = ghost.unwrap_or(Prep {
                    nd: a.nd,
                    col: a.col,
                    ok,
                    ghost: false,
                });
                let s = q.nd[3];
                *p = [pu.pos(i as f32 + 0.5, s), pv.pos(v, s)];
            }
        });
    for (k, (p, q)) in frame_pos.iter_mut().zip(frame_prep.iter_mut()).enumerate() {
        let (i, j) = frame_coords(k, w as i64, h as i64);
        *q = ghost_prep(tex, i, j).unwrap_or_default();
        let s = q.nd[3];
        *p = [pu.pos(i as f32 + 0.5, s), pv.pos(j as f32 + 0.5, s)];
    }
}

/// Per source column `i`, a range of target x that holds the positions of all its texels
/// with depth in `[s_lo, s_hi]` (the covered depth range): `u'` is monotone in `s`, so the
/// extremes are at the ends; widened by a texel against rounding.
pub(crate) fn column_reach(pu: &AxisMap, width: usize, (s_lo, s_hi): (f32, f32), out: &mut Vec<[f32; 2]>) {
    out.clear();
    out.extend((0..width).map(|i| {
        let (a, b) = (pu.pos(i as f32 + 0.5, s_lo), pu.pos(i as f32 + 0.5, s_hi));
        [a.min(b) - 1.0, a.max(b) + 1.0]
    }));
}

/// Clear the target in parallel by rows.
pub(crate) fn clear(dst: &mut Plane) {
    let w = dst.w.max(1);
    dst.color.par_chunks_mut(w).for_each(|c| c.fill(EMPTY_COLOR));
    dst.nd.par_chunks_mut(w).for_each(|c| c.fill(EMPTY_ND));
    dst.uv.par_chunks_mut(w).for_each(|c| c.fill([0.0; 2]));
}

/// A texel of the prepared grid ([`prepared_grid`]): how the one-pass warp sees a source
/// texel, the same for every eye.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GridTexel {
    /// Tangent-space normal (non-finite: (0, 0, 1)) and depth (clamped to [0, 1]; a ghost's
    /// is its covered neighbours' nearest).
    pub nd: [f32; 4],
    /// sRGB colour, alpha = coverage (a ghost: its dilated colour at coverage 0).
    pub color: [u8; 4],
    /// A corner cells may use: covered, or a ghost.
    pub ok: bool,
    pub ghost: bool,
    /// Covered with no covered 4-neighbour: splatted as well as drawn in its ghost cells.
    pub isolated: bool,
    /// The face's layer right behind covers this texel: a torn cell with such a corner gets
    /// no skin (the surface behind the tear is there).
    pub behind: bool,
}

/// The one-pass warp's prepared texels of `tex` (the rules of its per-frame preparation: covered
/// texels, and with `feather` the ghosts beside them) over the grid one texel wider on every
/// side, `(w + 2) × (h + 2)` row-major, texel `(i, j)` at `(j + 1)·(w + 2) + i + 1`; for a
/// warp run elsewhere (relief-render's GPU pass); `behind`, the layer right behind `tex` (of
/// its size), marks where it covers. Parallel by rows; `out` is reused.
pub fn prepared_grid(tex: &ReliefTexture, feather: bool, behind: Option<&ReliefTexture>, out: &mut Vec<GridTexel>) {
    let (w, h) = (tex.width as i64, tex.height as i64);
    let gw = (w + 2) as usize;
    out.clear();
    out.resize(gw * (h + 2) as usize, GridTexel::default());
    if w == 0 || h == 0 {
        return;
    }
    let behind = behind.filter(|b| b.width == tex.width && b.height == tex.height);
    out.par_chunks_mut(gw).enumerate().for_each(|(r, row)| {
        let j = r as i64 - 1;
        for (c, t) in row.iter_mut().enumerate() {
            let i = c as i64 - 1;
            let inside = (0..w).contains(&i) && (0..h).contains(&j);
            let k = (j.clamp(0, h - 1) * w + i.clamp(0, w - 1)) as usize;
            if inside && covered(tex.color[k], tex.normal_depth[k]) {
                let a = load_attrs(tex.color[k], tex.normal_depth[k], [0.0; 2]);
                *t = GridTexel {
                    nd: a.nd,
                    color: tex.color[k],
                    ok: true,
                    ghost: false,
                    isolated: super::isolated(tex, i, j),
                    behind: false,
                };
            } else if let Some(g) = feather.then(|| ghost_prep(tex, i, j)).flatten() {
                *t = GridTexel {
                    nd: g.nd,
                    color: g.col.to_le_bytes(),
                    ok: true,
                    ghost: true,
                    isolated: false,
                    behind: false,
                };
            }
            if let Some(b) = behind.filter(|_| inside) {
                t.behind = covered(b.color[k], b.normal_depth[k]);
            }
        }
    });
}
