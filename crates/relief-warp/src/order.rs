//! Occlusion-compatible order.
//!
//! A ray from the eye projects along `f` onto the line from the epipole `e` outward, and a
//! point's distance from `e` (in source coordinates) grows with its distance from the eye.
//! So painting from the far side of the epipole toward it, later writes are nearer: along
//! each axis, texels before `e` ascending, texels after `e` descending, the pair that
//! straddles `e` last. With the homogeneous eye `(g_u, g_v, g_h, g_w)` (`g_w ≥ 0`), texel
//! centre `c` lies before the epipole iff `g_u − c·g_w > 0`, which stays meaningful for an
//! eye at infinity (`g_w = 0`: one sheet, in the direction of `sign(g_u)`).

use crate::coefficients::Coefficients;

/// Number of texel centres `i + 0.5` (of `n`) before the epipole along an axis.
pub(crate) fn split(c: &Coefficients, along_u: bool, n: usize) -> usize {
    let g = c.eye_frame;
    let gu = if along_u { g.x } else { g.y };
    if g.w > 0.0 {
        let e = gu / g.w;
        if !e.is_finite() {
            return if gu > 0.0 { n } else { 0 };
        }
        // centres i + 0.5 < e  ⇔  i < e − 0.5.
        (e - 0.5).ceil().clamp(0.0, n as f64) as usize
    } else if gu > 0.0 {
        n
    } else {
        0
    }
}
