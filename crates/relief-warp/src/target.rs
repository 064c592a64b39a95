//! Where the warped image lies in the face plane, and the buffers that hold it.
//!
//! Every warped sample satisfies `u' − e_u = (u − e_u)·t` with `t = H/(H + s) ∈ (0, 1]`:
//! `u'` is monotone in `u` for fixed `s` and moves monotonically toward `e_u` as `s` grows.
//! So the warped samples of texel centres `u ∈ [u0, u1]` with depths in `[s_lo, s_hi]` lie
//! between the extremes of `u'` at the four corners `(u0|u1, s_lo|s_hi)`; likewise for v.
//! The target is that box, aligned to the source texel grid, clipped to a guard band of
//! [`GUARD`] face sizes (or depths, if larger) beyond each edge and capped at [`MAX_SCALE`]
//! times the source size per axis (beyond the cap a target texel covers several source
//! texels).

use crate::coefficients::Coefficients;

/// Samples may land up to this many face widths (heights) beyond the face's edges, or this
/// many face depths where the face is deeper than it is wide; beyond that they are clipped.
/// An eye low over a face and far to its side moves the deep relief a long way toward the
/// epipole, off the face: the top of a base seen across a face from beside the model lands
/// up to two face widths out, and no other face holds that surface (at 1 face width the
/// development set's creature lost 2.5 % and its low-poly animal 3 % of their near views at
/// 256²; at 2, 0.56 % and 1.0 %). A face narrower than it is deep (the side of a long, thin
/// model) moves its deep relief by up to its depth times the tangent of the view angle, many
/// widths: there the band is counted in depths (the low-poly animal's far legs, seen from a
/// diagonal through its side face's layer behind: its holes 1.0 → 0.34 % near, 1.8 → 0.8 %
/// far). Wider bands cost resolution: a target wider than [`MAX_SCALE`] face widths is drawn
/// with fewer texels than the source.
pub const GUARD: f64 = 2.0;

/// The target has at most this many times the source's texels per axis.
pub const MAX_SCALE: f64 = 2.0;

/// Covered texels of a source texture: their bounding box and depth range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Coverage {
    pub c0: u32,
    pub c1: u32,
    pub r0: u32,
    pub r1: u32,
    pub s_lo: f32,
    pub s_hi: f32,
}

impl Coverage {
    pub fn merge(self, o: Coverage) -> Coverage {
        Coverage {
            c0: self.c0.min(o.c0),
            c1: self.c1.max(o.c1),
            r0: self.r0.min(o.r0),
            r1: self.r1.max(o.r1),
            s_lo: self.s_lo.min(o.s_lo),
            s_hi: self.s_hi.max(o.s_hi),
        }
    }
}

/// One axis of the placement: target texel `c` has its centre at source coordinate
/// `origin + (c + 0.5)·scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisPlacement {
    pub origin: f64,
    pub scale: f64,
    pub texels: usize,
}

impl AxisPlacement {
    const EMPTY: AxisPlacement = AxisPlacement {
        origin: 0.0,
        scale: 1.0,
        texels: 0,
    };

    /// Place the interval `[lo, hi]` of warped coordinates of an axis with `n` source texels,
    /// on a face `depth` texels deep.
    fn fit(lo: f64, hi: f64, n: u32, depth: f64) -> AxisPlacement {
        let n = n as f64;
        let band = GUARD * n.max(depth);
        let lo = lo.max(-band);
        let hi = hi.min(n + band);
        if !(lo <= hi) {
            return AxisPlacement::EMPTY;
        }
        // Whole source texels from the one holding `lo` to the one holding `hi`.
        let origin = lo.floor();
        let span = (hi.floor() - origin + 1.0).max(1.0);
        let cap = (MAX_SCALE * n).ceil().max(1.0);
        if span <= cap {
            AxisPlacement {
                origin,
                scale: 1.0,
                texels: span as usize,
            }
        } else {
            AxisPlacement {
                origin,
                scale: span / cap,
                texels: cap as usize,
            }
        }
    }

    /// Extent in source texels.
    pub fn extent(&self) -> f64 {
        self.texels as f64 * self.scale
    }
}

/// The target of one warp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Placement {
    pub u: AxisPlacement,
    pub v: AxisPlacement,
}

impl Placement {
    pub const EMPTY: Placement = Placement {
        u: AxisPlacement::EMPTY,
        v: AxisPlacement::EMPTY,
    };

    /// The target for a source of `width × height` texels whose covered texels are `cov`,
    /// and the `margin` texels around them (feathering's ghosts, at covered depths).
    pub fn new(c: &Coefficients, width: u32, height: u32, depth: f64, cov: Option<Coverage>, margin: u32) -> Placement {
        let Some(cov) = cov else { return Placement::EMPTY };
        let m = margin as f64;
        let (s0, s1) = (cov.s_lo as f64, cov.s_hi as f64);
        let extremes = |vals: [f64; 4]| {
            (
                vals.iter().copied().fold(f64::INFINITY, f64::min),
                vals.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let (u0, u1) = (cov.c0 as f64 + 0.5 - m, cov.c1 as f64 + 0.5 + m);
        let (v0, v1) = (cov.r0 as f64 + 0.5 - m, cov.r1 as f64 + 0.5 + m);
        let (ul, uh) = extremes([c.warp_u(u0, s0), c.warp_u(u0, s1), c.warp_u(u1, s0), c.warp_u(u1, s1)]);
        let (vl, vh) = extremes([c.warp_v(v0, s0), c.warp_v(v0, s1), c.warp_v(v1, s0), c.warp_v(v1, s1)]);
        let p = Placement {
            u: AxisPlacement::fit(ul, uh, width, depth),
            v: AxisPlacement::fit(vl, vh, height, depth),
        };
        if p.is_empty() {
            Placement::EMPTY
        } else {
            p
        }
    }

    pub fn is_empty(&self) -> bool {
        self.u.texels == 0 || self.v.texels == 0
    }
}
