//! Per-texel position of the pre-warp along one axis, in target texel coordinates.
//!
//! `x = (u' − origin)/scale − 0.5` with `u' = (u + k·s)/(1 + k3·s)`, so target texel `c`
//! has its centre at `x = c`. Two evaluations: [`AxisMap`] computes it directly (one
//! multiply-add and one division per texel), [`Lut`] reads the depth-only terms
//! `k·s` and `scale/(1 + k3·s)` from tables over depth quantised to [`LUT_LEVELS`]
//! levels, as in the seed (`u' = (u + T1[d])·T3[d]`).

use crate::coefficients::Coefficients;
use crate::target::AxisPlacement;

pub(crate) trait PosFn: Sync {
    /// Target coordinate of texel coordinate `coord` (a texel centre) at depth `s`.
    fn pos(&self, coord: f32, s: f32) -> f32;
    /// `1 + k3·s`, the projective denominator.
    fn denom(&self, s: f32) -> f32;
    /// The direct evaluation, when that is what `pos` computes (for the vector staging,
    /// which repeats its arithmetic lane by lane).
    fn direct(&self) -> Option<&AxisMap> {
        None
    }
}

/// f64 coefficients narrowed to f32 without overflowing to infinity.
fn narrow(x: f64) -> f32 {
    x.clamp(-1e30, 1e30) as f32
}

/// Direct evaluation along one axis.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AxisMap {
    pub k: f32,
    pub k3: f32,
    pub scale: f32,
    pub offset: f32,
}

impl AxisMap {
    pub fn new(c: &Coefficients, along_u: bool, place: &AxisPlacement) -> AxisMap {
        let k = if along_u { c.k1 } else { c.k2 };
        AxisMap {
            k: narrow(k),
            k3: narrow(c.k3),
            scale: narrow(1.0 / place.scale),
            offset: narrow(place.origin / place.scale + 0.5),
        }
    }
}

impl PosFn for AxisMap {
    #[inline(always)]
    fn pos(&self, coord: f32, s: f32) -> f32 {
        (coord + self.k * s) * (self.scale / (1.0 + self.k3 * s)) - self.offset
    }
    #[inline(always)]
    fn denom(&self, s: f32) -> f32 {
        1.0 + self.k3 * s
    }
    #[inline(always)]
    fn direct(&self) -> Option<&AxisMap> {
        Some(self)
    }
}

/// Number of depth levels of the lookup tables (12 bits: 32 KiB per axis, L1-resident).
pub const LUT_LEVELS: usize = 4096;

/// Table evaluation along one axis. `table[d] = (k·s_d, scale/(1 + k3·s_d))`.
#[derive(Clone, Debug)]
pub(crate) struct Lut {
    table: Vec<[f32; 2]>,
    k3: f32,
    offset: f32,
}

impl Default for Lut {
    fn default() -> Lut {
        Lut {
            table: Vec::new(),
            k3: 0.0,
            offset: 0.0,
        }
    }
}

impl Lut {
    /// Refill the tables for this frame (no allocation after the first).
    pub fn rebuild(&mut self, map: &AxisMap) {
        self.table.resize(LUT_LEVELS, [0.0; 2]);
        for (d, t) in self.table.iter_mut().enumerate() {
            let s = d as f32 / (LUT_LEVELS - 1) as f32;
            *t = [map.k * s, map.scale / (1.0 + map.k3 * s)];
        }
        self.k3 = map.k3;
        self.offset = map.offset;
    }
}

impl PosFn for Lut {
    #[inline(always)]
    fn pos(&self, coord: f32, s: f32) -> f32 {
        // s is already clamped to [0, 1]; `as` saturates, `min` keeps the index in range.
        let d = ((s * (LUT_LEVELS - 1) as f32 + 0.5) as usize).min(LUT_LEVELS - 1);
        let [t1, t3] = self.table[d];
        (coord + t1) * t3 - self.offset
    }
    #[inline(always)]
    fn denom(&self, s: f32) -> f32 {
        1.0 + self.k3 * s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::AxisPlacement;
    use glam::DVec3;
    use relief_core::{Face, ReliefBox};

    /// The f32 per-texel position against the f64 equation, for near, far and grazing eyes:
    /// within a few f32 ulps of the target coordinate's magnitude. The tables are within
    /// their quantisation error.
    #[test]
    fn f32_positions_match_f64_equation() {
        let bbox = ReliefBox::fit(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.4), 512);
        let frame = bbox.frame(Face::PosZ);
        let place = AxisPlacement {
            origin: -37.0,
            scale: 1.0,
            texels: 1024,
        };
        let eyes = [
            DVec3::new(0.5, 0.4, 1.5),
            DVec3::new(3.0, -2.0, 2.0),
            DVec3::new(5.0, 0.5, 0.45),
            DVec3::new(1e6, 3e5, 8e5),
        ];
        for eye in eyes {
            let c = Coefficients::new(&frame, eye).unwrap();
            let map = AxisMap::new(&c, true, &place);
            let mut lut = Lut::default();
            lut.rebuild(&map);
            for k in 0..2000 {
                let u = (k % 512) as f64 + 0.5;
                let s = (k as f64 * 0.618).fract();
                let want = (c.warp_u(u, s) - place.origin) / place.scale - 0.5;
                let got = map.pos(u as f32, s as f32) as f64;
                assert!(
                    (got - want).abs() <= 4e-7 * (1.0 + want.abs() + c.k1.abs()),
                    "{eye:?} u {u} s {s}: {got} vs {want}"
                );
                let slope = (c.k1 - c.k3 * c.warp_u(u, s)).abs() / (1.0 + c.k3 * s);
                let lut_err = (lut.pos(u as f32, s as f32) as f64 - want).abs();
                assert!(
                    lut_err <= slope * 0.5 / (LUT_LEVELS - 1) as f64 + 1e-3 * (1.0 + want.abs() * 1e-3),
                    "lut {lut_err}"
                );
            }
        }
    }
}
