//! The triangle rasteriser of the one-pass warp: a clip rectangle of the target
//! ([`Clip`]), the texel centres a triangle or cell's box spans, and the walk over the
//! texel centres inside a triangle with its barycentric weights ([`raster`]).
//!
//! This file owns which target texel centres a triangle covers and with which weights. What
//! is interpolated and written there is left to [`super::cells`] and [`super::skin`]; the
//! box arithmetic itself (scalar and SSE2 forms, tested bit-identical) is
//! [`crate::kernel::texel_box`].

use crate::kernel::FastMinMax;

/// Barycentric tolerance: a texel centre on a shared edge belongs to both triangles, so no
/// crack opens between cells whatever the rounding of the edge functions.
const BARY_EPS: f32 = 1e-5;

/// A rectangle of target texels, bounds inclusive: the part of the target one task paints.
#[derive(Clone, Copy, Debug)]
pub(super) struct Clip {
    pub(super) x0: i64,
    pub(super) x1: i64,
    pub(super) y0: i64,
    pub(super) y1: i64,
}

/// The texel centres `[x0, y0, x1, y1]` (inclusive, clipped to `clip`) that the points'
/// bounding box spans ([`crate::kernel::texel_box`]).
#[inline(always)]
pub(super) fn texel_box<const N: usize>(p: &[[f32; 2]; N], clip: Clip) -> [f32; 4] {
    crate::kernel::texel_box(p, [clip.x0 as f32, clip.y0 as f32, clip.x1 as f32, clip.y1 as f32])
}

/// A triangle's reciprocal signed area and the texel centres its box spans ([`texel_box`]),
/// or `None` when it folded over (negative area: a back face, hidden), covers no area, or
/// spans no texel centre in `clip`.
#[inline(always)]
fn setup(p: &[[f32; 2]; 3], clip: Clip) -> Option<(f32, [f32; 4])> {
    let area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
    if !(area > 1e-12) {
        return None;
    }
    let b = texel_box(p, clip);
    (b[0] <= b[2] && b[1] <= b[3]).then_some((1.0 / area, b))
}

/// Calls `f(x, y, [w0, w1, w2])` for every texel centre of `clip` inside the triangle `p`
/// (within [`BARY_EPS`]), with the barycentric weights clamped to [0, 1]. `SPANS`: each row
/// visits only the span where the three edge functions can be non-negative (widened by a
/// texel; the exact test still decides), instead of the whole bounding box: for long thin
/// triangles, whose box holds hundreds of times their texels.
#[inline(always)]
pub(super) fn raster<const SPANS: bool>(p: &[[f32; 2]; 3], clip: Clip, mut f: impl FnMut(i64, i64, [f32; 3])) {
    let Some((inv, [x0, y0, x1, y1])) = setup(p, clip) else { return };
    // (a, o, dx): the edge function at (px, py) is a·(px − o.x) + dx·(py − o.y)·inv.
    let edges = [
        (-(p[2][1] - p[1][1]) * inv, p[1], p[2][0] - p[1][0]),
        (-(p[0][1] - p[2][1]) * inv, p[2], p[0][0] - p[2][0]),
        (-(p[1][1] - p[0][1]) * inv, p[0], p[1][0] - p[0][0]),
    ];
    for y in y0 as i64..=y1 as i64 {
        let py = y as f32;
        let (xa, xb) = if SPANS {
            let (mut lo, mut hi) = (x0, x1);
            for &(a, o, dx) in &edges {
                let b = dx * (py - o[1]) * inv;
                if a > 0.0 {
                    lo = lo.max(o[0] - b / a - 1.0);
                } else if a < 0.0 {
                    hi = hi.min(o[0] - b / a + 1.0);
                } else if b < -BARY_EPS {
                    hi = lo - 1.0;
                }
            }
            if !(lo <= hi) {
                continue;
            }
            (lo.max(x0).ceil() as i64, hi.min(x1).floor() as i64)
        } else {
            (x0 as i64, x1 as i64)
        };
        for x in xa..=xb {
            let px = x as f32;
            let w0 = ((p[2][0] - p[1][0]) * (py - p[1][1]) - (p[2][1] - p[1][1]) * (px - p[1][0])) * inv;
            let w1 = ((p[0][0] - p[2][0]) * (py - p[2][1]) - (p[0][1] - p[2][1]) * (px - p[2][0])) * inv;
            let w2 = 1.0 - w0 - w1;
            if w0 >= -BARY_EPS && w1 >= -BARY_EPS && w2 >= -BARY_EPS {
                let (w0, w1) = (w0.clamp(0.0, 1.0), w1.clamp(0.0, 1.0));
                f(x, y, [w0, w1, (1.0 - w0 - w1).fmax(0.0)]);
            }
        }
    }
}
