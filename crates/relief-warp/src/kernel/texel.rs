//! The texel rules every variant shares: what counts as covered, how a depth and a normal
//! are cleaned, how packed colours blend, and the libm-free rounding the kernels use.
//!
//! This file owns the scalar statement of each rule. Where x86-64 has a faster form of the
//! same arithmetic (SSE2 is baseline there, so no runtime detection), it lives in
//! [`super::sse2`] and is chosen here, at compile time, with the scalar form beside it and
//! tested bit-identical to it. Lines, cells and images are left to the modules that use
//! these helpers (the line kernel, the one-pass, reference and skin code, the coverage scan).

/// The channels of one texel: normal-depth, colour packed little-endian RGBA, source uv.
#[derive(Clone, Copy)]
pub(crate) struct Attrs {
    pub nd: [f32; 4],
    pub col: u32,
    pub uv: [f32; 2],
}

/// Lerp of packed RGBA8 with an 8-bit weight, two channels per multiply. The result lies
/// between the ends per channel, so coverage interpolated between covered texels stays ≥ 1.
#[inline(always)]
pub(crate) fn lerp_rgba(p: u32, q: u32, t: u32) -> u32 {
    let u = 256 - t;
    let rb = ((p & 0x00ff_00ff) * u + (q & 0x00ff_00ff) * t) >> 8 & 0x00ff_00ff;
    let ga = ((p >> 8 & 0x00ff_00ff) * u + (q >> 8 & 0x00ff_00ff) * t) & 0xff00_ff00;
    rb | ga
}

/// Weighted sum of three packed RGBA8 colours (weights sum to 1).
#[inline(always)]
pub(crate) fn blend3(c: [u32; 3], w: [f32; 3]) -> u32 {
    #[cfg(target_arch = "x86_64")]
    let out = super::sse2::blend3_channels(c, w);
    #[cfg(not(target_arch = "x86_64"))]
    let out = blend3_channels(c, w);
    // Interpolated coverage between covered texels stays ≥ 1.
    if out >> 24 == 0 {
        out | 1 << 24
    } else {
        out
    }
}

/// The channels of [`blend3`] before its coverage floor: per channel `(v + 0.5) as u32`
/// capped at 255 (NaN and negatives go to 0). The scalar form of
/// [`super::sse2::blend3_channels`].
#[cfg(any(test, not(target_arch = "x86_64")))]
#[inline(always)]
pub(super) fn blend3_channels(c: [u32; 3], w: [f32; 3]) -> u32 {
    let mut out = 0u32;
    for k in 0..4 {
        let ch = |x: u32| (x >> (8 * k) & 0xff) as f32;
        let v = ch(c[0]) * w[0] + ch(c[1]) * w[1] + ch(c[2]) * w[2];
        // Within [min, max] of the inputs up to rounding; `as` saturates.
        let v = (v + 0.5) as u32;
        out |= v.min(255) << (8 * k);
    }
    out
}

/// `floor` for values already clamped to the i32 range, without a libm call (the default
/// x86-64 target has no SSE4.1 `roundss`): `t = x as i32 as f32`, minus one where `t > x`.
#[inline(always)]
pub(crate) fn floor_small(x: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    let t = super::sse2::trunc(x);
    #[cfg(not(target_arch = "x86_64"))]
    let t = trunc(x);
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `x as i32 as f32`: the scalar form of [`super::sse2::trunc`].
#[cfg(any(test, not(target_arch = "x86_64")))]
#[inline(always)]
pub(super) fn trunc(x: f32) -> f32 {
    x as i32 as f32
}

#[inline(always)]
pub(crate) fn ceil_small(x: f32) -> f32 {
    -floor_small(-x)
}

/// Depth of a texel with NaN mapped to 1 and the rest clamped to [0, 1].
#[inline(always)]
pub(crate) fn clean_depth(s: f32) -> f32 {
    if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

#[inline(always)]
pub(crate) fn covered(color: [u8; 4], nd: [f32; 4]) -> bool {
    color[3] > 0 && nd[3].is_finite()
}

/// Attributes of a texel with a non-finite normal replaced by the flat one.
#[inline(always)]
pub(crate) fn load_attrs(color: [u8; 4], nd: [f32; 4], uv: [f32; 2]) -> Attrs {
    let n = if nd[0].is_finite() && nd[1].is_finite() && nd[2].is_finite() {
        [nd[0], nd[1], nd[2]]
    } else {
        [0.0, 0.0, 1.0]
    };
    Attrs {
        nd: [n[0], n[1], n[2], clean_depth(nd[3])],
        col: u32::from_le_bytes(color),
        uv,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WEIGHTS: [f32; 10] = [0.0, 1.0, 0.5, 0.333_333_34, -0.2, 1.7, f32::NAN, f32::INFINITY, -1e-7, 0.999_999_9];
    const COLOURS: [u32; 5] = [0u32, 0xffff_ffff, 0x80ff_0001, 0x0102_0304, 0xff00_ff00];
    const FLOORS: [f32; 14] = [
        0.0,
        -0.0,
        0.5,
        -0.5,
        -1.0,
        3.999_999_8,
        -2.0e9,
        -2_147_483_648.0,
        -2_147_483_904.0,
        2.2e9,
        1e30,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
    ];

    /// `blend3` and `floor_small` against their plain definitions, on edge cases too.
    #[test]
    fn helpers_match_definitions() {
        let blend_def = |c: [u32; 3], w: [f32; 3]| {
            let mut out = 0u32;
            for k in 0..4 {
                let ch = |x: u32| (x >> (8 * k) & 0xff) as f32;
                let v = ch(c[0]) * w[0] + ch(c[1]) * w[1] + ch(c[2]) * w[2];
                out |= ((v + 0.5) as u32).min(255) << (8 * k);
            }
            if out >> 24 == 0 {
                out | 1 << 24
            } else {
                out
            }
        };
        for &a in &WEIGHTS {
            for &b in &WEIGHTS {
                for &c0 in &COLOURS {
                    let (w, c) = ([a, b, 1.0 - a - b], [c0, c0.rotate_left(8), !c0]);
                    assert_eq!(blend3(c, w), blend_def(c, w), "{c:x?} {w:?}");
                }
            }
        }
        let floor_def = |x: f32| {
            let t = x as i32 as f32;
            if t > x {
                t - 1.0
            } else {
                t
            }
        };
        for x in FLOORS {
            assert_eq!(floor_small(x).to_bits(), floor_def(x).to_bits(), "{x}");
        }
    }

    /// The SSE2 forms give the scalar forms' bits.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse2_helpers_match_scalar() {
        for &a in &WEIGHTS {
            for &b in &WEIGHTS {
                for &c0 in &COLOURS {
                    let (w, c) = ([a, b, 1.0 - a - b], [c0, c0.rotate_left(8), !c0]);
                    assert_eq!(super::super::sse2::blend3_channels(c, w), blend3_channels(c, w), "{c:x?} {w:?}");
                }
            }
        }
        for x in FLOORS {
            assert_eq!(super::super::sse2::trunc(x).to_bits(), trunc(x).to_bits(), "{x}");
        }
    }
}
