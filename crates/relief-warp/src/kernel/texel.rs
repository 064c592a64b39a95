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

/// `min`/`max` as one `minss`/`maxss`: equal to `f32::min`/`max` unless the receiver is NaN,
/// which the rasteriser's positions and weights never are (finite coefficients, clean depths;
/// the property tests check that no coefficient or output is NaN).
pub(crate) trait FastMinMax {
    #[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
    fn fmin(self, o: f32) -> f32;
    fn fmax(self, o: f32) -> f32;
}

impl FastMinMax for f32 {
    #[inline(always)]
    fn fmin(self, o: f32) -> f32 {
        if o < self {
            o
        } else {
            self
        }
    }
    #[inline(always)]
    fn fmax(self, o: f32) -> f32 {
        if o > self {
            o
        } else {
            self
        }
    }
}

/// The texel centres `[x0, y0, x1, y1]` (inclusive) that the points' bounding box spans,
/// clipped to the texel rectangle `clip = [x0, y0, x1, y1]`: `x0 = ceil(min x)` and
/// `x1 = floor(max x)`, the extremes folded in order with `fmin`/`fmax` and clamped to one
/// texel beyond `clip` before rounding, then to `clip`. Empty when `x0 > x1` or `y0 > y1`.
#[inline(always)]
pub(crate) fn texel_box<const N: usize>(p: &[[f32; 2]; N], clip: [f32; 4]) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        super::sse2::texel_box(p, clip)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        texel_box_scalar(p, clip)
    }
}

/// [`texel_box`] as scalar code: the scalar form of [`super::sse2::texel_box`].
#[cfg(any(test, not(target_arch = "x86_64")))]
#[inline(always)]
pub(super) fn texel_box_scalar<const N: usize>(p: &[[f32; 2]; N], [cx0, cy0, cx1, cy1]: [f32; 4]) -> [f32; 4] {
    let (mut x0, mut x1, mut y0, mut y1) = (p[0][0], p[0][0], p[0][1], p[0][1]);
    for q in &p[1..] {
        x0 = x0.fmin(q[0]);
        x1 = x1.fmax(q[0]);
        y0 = y0.fmin(q[1]);
        y1 = y1.fmax(q[1]);
    }
    [
        ceil_small(x0.fmax(cx0 - 1.0)).fmax(cx0),
        ceil_small(y0.fmax(cy0 - 1.0)).fmax(cy0),
        floor_small(x1.fmin(cx1 + 1.0)).fmin(cx1),
        floor_small(y1.fmin(cy1 + 1.0)).fmin(cy1),
    ]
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

/// A row's coverage: first and last covered texel, and the range of their clean depths.
#[derive(Clone, Copy, Debug)]
pub(super) struct RowCoverage {
    pub(super) first: usize,
    pub(super) last: usize,
    pub(super) lo: f32,
    pub(super) hi: f32,
}

impl RowCoverage {
    pub(super) const NONE: RowCoverage = RowCoverage {
        first: usize::MAX,
        last: 0,
        lo: f32::INFINITY,
        hi: f32::NEG_INFINITY,
    };

    /// Fold in the texels `range` of the row, in order.
    #[inline(always)]
    pub(super) fn scan(&mut self, c: &[[u8; 4]], nd: &[[f32; 4]], range: std::ops::Range<usize>) {
        for i in range {
            if covered(c[i], nd[i]) {
                let s = clean_depth(nd[i][3]);
                self.first = self.first.min(i);
                self.last = i;
                self.lo = self.lo.min(s);
                self.hi = self.hi.max(s);
            }
        }
    }

    /// `(first, last, lo, hi)`, or `None` when nothing is covered. `+ 0.0` turns a −0.0
    /// extreme into +0.0 (and leaves every other value as it is), so the result does not
    /// depend on which of two zero depths the scan met first.
    #[inline(always)]
    pub(super) fn finish(self) -> Option<(u32, u32, f32, f32)> {
        (self.first != usize::MAX).then_some((self.first as u32, self.last as u32, self.lo + 0.0, self.hi + 0.0))
    }
}

/// First and last covered texel of a row (`c`, `nd`) and the depth range over its covered
/// texels (clean depths), or `None` when none is covered.
#[inline]
pub(crate) fn row_coverage(c: &[[u8; 4]], nd: &[[f32; 4]]) -> Option<(u32, u32, f32, f32)> {
    #[cfg(target_arch = "x86_64")]
    {
        super::sse2::row_coverage(c, nd)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        row_coverage_scalar(c, nd)
    }
}

/// [`row_coverage`] as scalar code: the scalar form of [`super::sse2::row_coverage`].
#[cfg(any(test, not(target_arch = "x86_64")))]
pub(super) fn row_coverage_scalar(c: &[[u8; 4]], nd: &[[f32; 4]]) -> Option<(u32, u32, f32, f32)> {
    let mut r = RowCoverage::NONE;
    r.scan(c, nd, 0..c.len().min(nd.len()));
    r.finish()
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

    /// The SSE2 `texel_box` gives the scalar form's bits: NaN, ±∞, signed zeros, values on
    /// and near texel centres, far values, boxes of three and four points.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse2_texel_box_matches_scalar() {
        let vals = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            3.0,
            2.999_999_8,
            -1.0,
            7.25,
            1e9,
            -1e9,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            12.5,
        ];
        let clips = [[0.0, 2.0, 9.0, 11.0], [-3.0, 0.0, 0.0, 0.0], [4.0, 4.0, 3.0, 5.0]];
        let mut k = 0usize;
        let mut next = || {
            k = (k * 7 + 3) % vals.len();
            vals[k]
        };
        for clip in clips {
            for _ in 0..3000 {
                let p3 = [[next(), next()], [next(), next()], [next(), next()]];
                let want = texel_box_scalar(&p3, clip).map(f32::to_bits);
                assert_eq!(super::super::sse2::texel_box(&p3, clip).map(f32::to_bits), want, "{p3:?} {clip:?}");
                let p4 = [p3[0], p3[1], p3[2], [next(), next()]];
                let want = texel_box_scalar(&p4, clip).map(f32::to_bits);
                assert_eq!(super::super::sse2::texel_box(&p4, clip).map(f32::to_bits), want, "{p4:?} {clip:?}");
            }
        }
    }

    /// The SSE2 row coverage scan gives the scalar scan's result, bit for bit: rows of every
    /// length up to 21 (groups of four and tails), empty texels, non-finite and out-of-range
    /// depths, both zeros.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse2_row_coverage_matches_scalar() {
        let depths = super::super::AWKWARD;
        let alphas = [0u8, 255, 1, 128, 0, 0];
        let bits = |r: Option<(u32, u32, f32, f32)>| r.map(|(a, b, lo, hi)| (a, b, lo.to_bits(), hi.to_bits()));
        for seed in 0..400usize {
            for n in 0..=21usize {
                let c: Vec<[u8; 4]> = (0..n).map(|i| [i as u8, 0, 0, alphas[(i * 5 + seed) % alphas.len()]]).collect();
                let nd: Vec<[f32; 4]> = (0..n)
                    .map(|i| [0.0, 0.0, 1.0, depths[(i * 7 + seed * 3 + i * i) % depths.len()]])
                    .collect();
                assert_eq!(
                    bits(super::super::sse2::row_coverage(&c, &nd)),
                    bits(row_coverage_scalar(&c, &nd)),
                    "{c:?} {nd:?}"
                );
            }
        }
    }
}
