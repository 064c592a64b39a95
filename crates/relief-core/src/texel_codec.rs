//! The compact encoding of a texel's normal and depth: a unit normal as two octahedral
//! components and the depth `s` as unorm16.
//!
//! This module owns the bit layout shared by the stored asset (version 5's
//! `FACE.normal_depth.png`), the renderer's warped targets on the GPU and the WGSL decoders
//! in `relief-render` (which mirror [`decode_oct`] and [`decode_depth`] exactly); see
//! docs/format.md, "The compact encoding". It does no I/O and knows nothing of faces.
//!
//! * **Normal.** The full-sphere octahedral map (Meyer et al. 2010; Cigolle et al. 2014):
//!   the unit vector is projected onto the octahedron `|x| + |y| + |z| = 1`, the lower
//!   half (`z < 0`) folded over the diagonals onto the corners of the square, and the
//!   square's two coordinates `p` in [−1, 1] stored as unsigned integers of `bits` bits
//!   (16 in every format of this project) centred on `h = 2^(bits−1) − 1`:
//!   `q = round(p · h) + h`, in [0, 2h] (65535 is unused and reads as 65534). So +z (the
//!   flat normal, `(h, h)`), the four axes in the plane and −z (every corner of the square)
//!   are exact. On a fold (`z = 0`, the square's inner diamond) both halves give the same
//!   point. Decoding returns a unit vector.
//! * **Depth.** `round(clamp(s, 0, 1) · 65535)`, decoded as `q / 65535`; 0 and 1 (an empty
//!   texel's depth) are exact.
//! * **Input that is not finite.** A normal with a NaN component, an infinite one, or of zero
//!   length encodes as +z, the flat normal of an empty texel; a NaN depth as 1 (empty),
//!   ±∞ clamp to 1 and 0. Nothing panics.
//!
//! The measured cost against f32 (analytic sphere and torus) is in docs/format.md; 16 bits
//! per octahedral component keep the angle error near 0.003°, and unorm16 depth within half
//! a step, `0.5 / 65535` of the box extent (under 0.1 texel for boxes up to 13 107 texels
//! deep).

/// Bits per octahedral component in every compact format of this project.
pub const OCT_BITS: u32 = 16;

/// The largest unorm16 value: depth 1.
pub const DEPTH_ONE: u16 = u16::MAX;

/// `sign` with `sign(±0) = +1`, so that the fold maps ±0 consistently.
#[inline]
fn sign_not_zero(v: f32) -> f32 {
    if v < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// The octahedral square point in [−1, 1]² of a direction `n` (any length; not finite or
/// zero: +z's point, (0, 0)).
#[inline]
pub fn oct_square(n: [f32; 3]) -> [f32; 2] {
    let l1 = n[0].abs() + n[1].abs() + n[2].abs();
    if !(l1.is_finite() && l1 > 0.0) {
        return [0.0, 0.0];
    }
    let r = 1.0 / l1;
    let (x, y) = (n[0] * r, n[1] * r);
    if n[2] >= 0.0 {
        [x, y]
    } else {
        [(1.0 - y.abs()) * sign_not_zero(x), (1.0 - x.abs()) * sign_not_zero(y)]
    }
}

/// The unit direction of an octahedral square point (clamped to [−1, 1]²).
#[inline]
pub fn oct_direction(p: [f32; 2]) -> [f32; 3] {
    let (mut x, mut y) = (p[0].clamp(-1.0, 1.0), p[1].clamp(-1.0, 1.0));
    let z = 1.0 - x.abs() - y.abs();
    // Unfold the lower half: move (x, y) back toward the axes by how far z is below 0.
    let t = (-z).max(0.0);
    x += if x >= 0.0 { -t } else { t };
    y += if y >= 0.0 { -t } else { t };
    let len = (x * x + y * y + z * z).sqrt();
    [x / len, y / len, z / len]
}

/// The code of the square's centre for `bits` bits: `2^(bits−1) − 1` (32767 for 16).
#[inline]
fn oct_half(bits: u32) -> f32 {
    ((1u32 << (bits.clamp(2, 16) - 1)) - 1) as f32
}

/// Encode a direction as two octahedral components of `bits` bits (2 to 16), rounded to
/// nearest: `q = round(p · h) + h` with `h = 2^(bits−1) − 1` (ties round up). See the module
/// doc for non-finite input.
#[inline]
pub fn encode_oct_bits(n: [f32; 3], bits: u32) -> [u16; 2] {
    let h = oct_half(bits);
    oct_square(n).map(|c| quantise(c, h))
}

/// `round(c · h) + h` for `c` in [−1, 1] (clamped): a non-negative value, so adding ½ and
/// truncating rounds it without a call to `roundf`.
#[inline]
fn quantise(c: f32, h: f32) -> u16 {
    (c.clamp(-1.0, 1.0) * h + (h + 0.5)) as u16
}

/// Decode two octahedral components of `bits` bits into a unit direction (a code above
/// `2h` reads as `2h`).
#[inline]
pub fn decode_oct_bits(q: [u16; 2], bits: u32) -> [f32; 3] {
    let h = oct_half(bits);
    oct_direction(q.map(|c| ((c as f32).min(2.0 * h) - h) / h))
}

/// Encode a direction as two 16-bit octahedral components.
#[inline]
pub fn encode_oct(n: [f32; 3]) -> [u16; 2] {
    encode_oct_bits(n, OCT_BITS)
}

/// Decode two 16-bit octahedral components into a unit direction.
#[inline]
pub fn decode_oct(q: [u16; 2]) -> [f32; 3] {
    decode_oct_bits(q, OCT_BITS)
}

/// Encode the normal of a warped target texel, with a flag (a skin texel, see
/// `relief_warp::skins`): `u` as [`encode_oct`]'s, `v` at 15 bits in bits 1–15 and the flag
/// in bit 0. The relief shader decodes it per tap.
#[inline]
pub fn encode_target_normal(n: [f32; 3], flag: bool) -> [u16; 2] {
    let [x, y] = oct_square(n);
    let u = quantise(x, oct_half(OCT_BITS));
    let v = quantise(y, oct_half(OCT_BITS - 1));
    [u, (v << 1) | flag as u16]
}

/// The inverse of [`encode_target_normal`]: the unit normal and the flag.
#[inline]
pub fn decode_target_normal(q: [u16; 2]) -> ([f32; 3], bool) {
    let (hu, hv) = (oct_half(OCT_BITS), oct_half(OCT_BITS - 1));
    let u = ((q[0] as f32).min(2.0 * hu) - hu) / hu;
    let v = (((q[1] >> 1) as f32).min(2.0 * hv) - hv) / hv;
    (oct_direction([u, v]), q[1] & 1 == 1)
}

/// Encode a depth `s` as unorm16: `round(clamp(s, 0, 1) · 65535)` (ties up); NaN → 65535
/// (empty).
#[inline]
pub fn encode_depth(s: f32) -> u16 {
    if s.is_nan() {
        return DEPTH_ONE;
    }
    // Non-negative: adding ½ and truncating rounds (ties up).
    (s.clamp(0.0, 1.0) * DEPTH_ONE as f32 + 0.5) as u16
}

/// Decode a unorm16 depth: `q / 65535`.
#[inline]
pub fn decode_depth(q: u16) -> f32 {
    q as f32 / DEPTH_ONE as f32
}

/// A texel's normal-depth `[nx, ny, nz, s]` as `[oct u, oct v, depth]`.
#[inline]
pub fn encode_normal_depth(nd: [f32; 4]) -> [u16; 3] {
    let [u, v] = encode_oct([nd[0], nd[1], nd[2]]);
    [u, v, encode_depth(nd[3])]
}

/// The inverse of [`encode_normal_depth`]: a unit normal and the depth.
#[inline]
pub fn decode_normal_depth(q: [u16; 3]) -> [f32; 4] {
    let [x, y, z] = decode_oct([q[0], q[1]]);
    [x, y, z, decode_depth(q[2])]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(v: [f64; 3]) -> [f32; 3] {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [(v[0] / l) as f32, (v[1] / l) as f32, (v[2] / l) as f32]
    }

    fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
        let (a, b) = (a.map(|c| c as f64), b.map(|c| c as f64));
        let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let la = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let lb = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        (dot / (la * lb)).clamp(-1.0, 1.0).acos().to_degrees()
    }

    fn length(v: [f32; 3]) -> f32 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }

    /// The octahedral point computed independently, in f64, by the definition: project on
    /// |x|+|y|+|z| = 1, reflect the lower half over the square's diagonals.
    fn reference_square(n: [f64; 3]) -> [f64; 2] {
        let l1 = n[0].abs() + n[1].abs() + n[2].abs();
        let (x, y, z) = (n[0] / l1, n[1] / l1, n[2] / l1);
        if z >= 0.0 {
            [x, y]
        } else {
            let sx = if x < 0.0 { -1.0 } else { 1.0 };
            let sy = if y < 0.0 { -1.0 } else { 1.0 };
            [sx * (1.0 - y.abs()), sy * (1.0 - x.abs())]
        }
    }

    /// Directions over the whole sphere, a Fibonacci lattice, plus the special ones.
    fn directions() -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        let n = 20_000;
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for i in 0..n {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            out.push([r * phi.cos(), r * phi.sin(), z]);
        }
        out.extend(special());
        out
    }

    /// ±z, the axes, the octahedron's edges (two components equal in size, the third 0 or
    /// not), the folds (z = 0) and normals just below and above them.
    fn special() -> Vec<[f64; 3]> {
        let mut out = vec![
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
        ];
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for z in [-1.0, -0.5, -1e-4, -1e-7, 0.0, 1e-7, 1e-4, 0.5, 1.0] {
                    out.push([sx, sy, z]);
                    out.push([sx, 0.0, z]);
                    out.push([0.0, sy, z]);
                    out.push([sx * 0.3, sy * 0.7, z]);
                }
                out.push([sx * 1e-6, sy * 1e-6, -1.0]);
                out.push([sx * 1e-6, sy * 1e-6, 1.0]);
            }
        }
        out
    }

    #[test]
    fn square_matches_the_definition_everywhere() {
        for d in directions() {
            let p = oct_square(unit(d));
            let r = reference_square(d);
            assert!(
                (p[0] as f64 - r[0]).abs() < 1e-6 && (p[1] as f64 - r[1]).abs() < 1e-6,
                "{d:?}: {p:?} vs {r:?}"
            );
            assert!(
                p[0].abs() + p[1].abs() <= 1.0 + 1e-6 || d[2] < 0.0,
                "{d:?}: upper half outside the diamond"
            );
        }
    }

    #[test]
    fn round_trip_16_bit_is_within_a_hundredth_of_a_degree() {
        let mut worst: f64 = 0.0;
        for d in directions() {
            let n = unit(d);
            let back = decode_oct(encode_oct(n));
            assert!((length(back) - 1.0).abs() < 1e-6, "{d:?}: decoded length {}", length(back));
            let e = angle_deg(n, back);
            assert!(e < 0.01, "{d:?}: {e}° off");
            worst = worst.max(e);
        }
        // Half a step of 1/32767 across the square is at most about 2.4e-3°.
        assert!(worst > 0.0 && worst < 0.005, "worst {worst}°");
    }

    #[test]
    fn fewer_bits_cost_proportionally_more() {
        let worst = |bits: u32| {
            directions()
                .into_iter()
                .map(|d| {
                    let n = unit(d);
                    angle_deg(n, decode_oct_bits(encode_oct_bits(n, bits), bits))
                })
                .fold(0.0f64, f64::max)
        };
        let (w8, w12, w16) = (worst(8), worst(12), worst(16));
        assert!(w8 > 0.2 && w8 < 1.0, "8 bits: {w8}°");
        assert!(w12 > w16 * 8.0 && w12 < w8 / 8.0, "12 bits: {w12}°");
    }

    #[test]
    fn exact_points_decode_exactly() {
        // +z is the centre of the square, −z every corner, the axes the diamond's corners.
        assert_eq!(encode_oct([0.0, 0.0, 1.0]), [32767, 32767]);
        assert_eq!(decode_oct([32767, 32767]), [0.0, 0.0, 1.0]);
        for q in [[0, 0], [0, 65534], [65534, 0], [65534, 65534], [65535, 65535]] {
            assert_eq!(decode_oct(q), [0.0, 0.0, -1.0], "{q:?}");
        }
        assert_eq!(encode_oct([0.0, 0.0, -1.0]), [65534, 65534]);
        for axis in [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]] {
            assert_eq!(decode_oct(encode_oct(axis)), axis);
        }
    }

    #[test]
    fn both_sides_of_a_fold_meet() {
        // Just above and below z = 0 the encodings are neighbours, not across the square.
        for d in [[0.6, 0.8, 0.0], [-0.3, 0.9, 0.0], [0.5, -0.5, 0.0], [-1.0, -0.2, 0.0]] {
            let above = encode_oct(unit([d[0], d[1], 1e-5]));
            let below = encode_oct(unit([d[0], d[1], -1e-5]));
            let gap = (above[0] as i32 - below[0] as i32)
                .abs()
                .max((above[1] as i32 - below[1] as i32).abs());
            assert!(gap <= 2, "{d:?}: {above:?} vs {below:?}");
            assert!(decode_oct(below)[2] <= 1e-4, "{d:?}");
        }
    }

    #[test]
    fn non_finite_normals_encode_as_plus_z() {
        let plus_z = encode_oct([0.0, 0.0, 1.0]);
        for n in [
            [f32::NAN, 0.0, 1.0],
            [0.0, f32::NAN, 0.0],
            [f32::INFINITY, 0.0, 0.0],
            [0.0, f32::NEG_INFINITY, 1.0],
            [0.0, 0.0, 0.0],
            [f32::NAN; 3],
        ] {
            assert_eq!(encode_oct(n), plus_z, "{n:?}");
        }
        // Lengths do not matter: a skin's normal of length 2, a tiny interpolated one.
        assert_eq!(encode_oct([0.0, 1.2, 1.6]), encode_oct([0.0, 0.6, 0.8]));
        assert_eq!(encode_oct([0.0, 6e-39, 8e-39]), encode_oct([0.0, 0.6, 0.8]));
    }

    #[test]
    fn target_normals_keep_the_flag_and_a_hundredth_of_a_degree() {
        let mut worst: f64 = 0.0;
        for (i, d) in directions().into_iter().enumerate() {
            let n = unit(d);
            let flag = i % 3 == 0;
            let (back, f) = decode_target_normal(encode_target_normal(n, flag));
            assert_eq!(f, flag);
            assert!((length(back) - 1.0).abs() < 1e-6);
            worst = worst.max(angle_deg(n, back));
        }
        assert!(worst < 0.01, "worst {worst}°");
        assert_eq!(encode_target_normal([0.0, 0.0, 1.0], false), [32767, 32766]);
        assert_eq!(decode_target_normal([32767, 32767]), ([0.0, 0.0, 1.0], true));
        assert_eq!(
            decode_target_normal(encode_target_normal([f32::NAN; 3], true)),
            ([0.0, 0.0, 1.0], true)
        );
    }

    #[test]
    fn depth_rounds_to_nearest_and_clamps() {
        assert_eq!(encode_depth(0.0), 0);
        assert_eq!(encode_depth(1.0), DEPTH_ONE);
        assert_eq!(decode_depth(DEPTH_ONE), 1.0);
        assert_eq!(decode_depth(0), 0.0);
        assert_eq!(encode_depth(-0.5), 0);
        assert_eq!(encode_depth(7.0), DEPTH_ONE);
        assert_eq!(encode_depth(f32::INFINITY), DEPTH_ONE);
        assert_eq!(encode_depth(f32::NEG_INFINITY), 0);
        assert_eq!(encode_depth(f32::NAN), DEPTH_ONE);
        assert_eq!(encode_depth(0.4 / 65535.0), 0);
        assert_eq!(encode_depth(0.6 / 65535.0), 1);
        let mut worst = 0.0f64;
        for i in 0..=100_000 {
            let s = i as f64 / 100_000.0;
            let back = decode_depth(encode_depth(s as f32)) as f64;
            worst = worst.max((back - s).abs());
        }
        assert!(worst <= 0.5 / 65535.0 + 1e-7, "worst {worst}");
        for q in 0..=u16::MAX {
            assert_eq!(encode_depth(decode_depth(q)), q);
        }
    }

    #[test]
    fn normal_depth_round_trips() {
        let empty = [0.0, 0.0, 1.0, 1.0];
        let back = decode_normal_depth(encode_normal_depth(empty));
        assert_eq!(back[3], 1.0);
        assert!(angle_deg([back[0], back[1], back[2]], [0.0, 0.0, 1.0]) < 0.003);
        let q = encode_normal_depth([0.36, -0.48, -0.8, 0.25]);
        let back = decode_normal_depth(q);
        assert!(angle_deg([back[0], back[1], back[2]], [0.36, -0.48, -0.8]) < 0.003);
        assert!((back[3] - 0.25).abs() < 1e-5);
        // Decoding then encoding returns the same bits (the codes are fixed points).
        assert_eq!(encode_normal_depth(back), q);
    }
}
