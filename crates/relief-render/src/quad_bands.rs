//! Which part of a warped target a face quad is drawn over ([`covered_quad`]): the covered
//! rectangle, and the row bands of it the quad is split into (one instance each), so fragments are spent
//! where the warp wrote something. The warp owns the target ([`relief_warp::WarpedFace`]);
//! `relief_gpu` uploads it and stores the bands in the face's uniform; the relief shader
//! maps an instance's band back onto the quad.
//!
//! The fragment shader filters four taps (bilinear), so a fragment at texel position `p`
//! can see the texels within one texel of `p − ½`: every rectangle here is widened by one
//! texel each way to keep that footprint.

/// Row bands a face quad is drawn in at most (the uniform's array length, `relief.wgsl`).
pub(crate) const MAX_BANDS: usize = 32;

/// Rows a band spans at least: fewer, larger instances where a target is small.
const MIN_BAND_ROWS: u32 = 8;

/// Row bands in the form the uniform holds: `[x0, y0, x1, y1]` in target texels.
pub(crate) type Bands = [[f32; 4]; MAX_BANDS];

/// The quad drawn over a warped target: the rectangle its corner and edges span, and the
/// row bands of it drawn, one instance each (the first `count` of `bands`).
pub(crate) struct Quad {
    /// `[x0, y0, x1, y1)` in target texels.
    pub rect: [u32; 4],
    pub bands: Bands,
    pub count: u32,
}

impl Quad {
    /// The whole of `rect` as one band (a GPU warp's target is not read back).
    pub(crate) fn whole(rect: [u32; 4]) -> Quad {
        let mut bands = [[0.0; 4]; MAX_BANDS];
        bands[0] = rect.map(|c| c as f32);
        Quad { rect, bands, count: 1 }
    }
}

/// The quad over the coverage of a target (alpha > 0 in `color`, `tw × th` row-major), or
/// `None` if nothing is covered; each covered row is scanned once.
///
/// The rectangle holds every covered texel, widened by one texel each side for the bilinear
/// footprint and clamped to the target. The placement bounds every warped sample
/// conservatively (extreme depths at extreme texels), so the full target can reach far
/// beyond the samples, and toward the eye such empty parts cover much of the screen.
///
/// The rectangle is split into row bands, up to [`MAX_BANDS`] of equal height (at least
/// [`MIN_BAND_ROWS`] rows), each narrowed to the covered columns of its rows widened by a
/// texel, and reaching half a texel into each neighbour band: a fragment reads the row
/// beside only within half a texel of the seam, and that strip is drawn by both bands, so a
/// pixel centre on the shared edge cannot fall to neither quad either (their edges come
/// from different corners; a pixel both draw gets the same fragment twice, no blending).
/// Bands with nothing covered are left out. A layer behind the first covers a few per cent
/// of its face, spread over most of it: drawn as one quad, nearly all its fragments would be
/// discarded.
pub(crate) fn covered_quad(color: &[[u8; 4]], tw: u32, th: u32) -> Option<Quad> {
    let covered = |y: &u32| row_span(color, tw, *y).is_some();
    let first = (0..th).find(covered)?;
    let last = (0..th).rev().find(covered).unwrap_or(first);
    let (top, bottom) = (first.saturating_sub(1), (last + 2).min(th));
    let rows = bottom - top;
    let n = rows.div_ceil(MIN_BAND_ROWS).clamp(1, MAX_BANDS as u32);
    let seam = |y: u32| if y > top && y < bottom { 0.5 } else { 0.0 };
    let mut quad = Quad {
        rect: [u32::MAX, top, 0, bottom],
        bands: [[0.0; 4]; MAX_BANDS],
        count: 0,
    };
    for b in 0..n {
        let (y0, y1) = (top + rows * b / n, top + rows * (b + 1) / n);
        let spans = (y0..y1).filter_map(|y| row_span(color, tw, y));
        let Some((lo, hi)) = spans.reduce(|a, b| (a.0.min(b.0), a.1.max(b.1))) else {
            continue;
        };
        let (x0, x1) = (lo.saturating_sub(1), (hi + 2).min(tw));
        quad.rect[0] = quad.rect[0].min(x0);
        quad.rect[2] = quad.rect[2].max(x1);
        quad.bands[quad.count as usize] = [x0 as f32, y0 as f32 - seam(y0), x1 as f32, y1 as f32 + seam(y1)];
        quad.count += 1;
    }
    Some(quad)
}

/// The covered columns `[first, last]` of target row `y`, if any.
fn row_span(color: &[[u8; 4]], tw: u32, y: u32) -> Option<(u32, u32)> {
    let row = &color[(y * tw) as usize..((y + 1) * tw) as usize];
    let first = row.iter().position(|c| c[3] > 0)?;
    let last = row.iter().rposition(|c| c[3] > 0).unwrap_or(first);
    Some((first as u32, last as u32))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A `tw × th` target covered where `covered(x, y)`.
    fn target(tw: u32, th: u32, covered: impl Fn(u32, u32) -> bool) -> Vec<[u8; 4]> {
        (0..th)
            .flat_map(|y| (0..tw).map(move |x| (x, y)))
            .map(|(x, y)| if covered(x, y) { [9, 9, 9, 255] } else { [0; 4] })
            .collect()
    }

    /// Every point a covered texel's tap can be read from (within one texel of its centre,
    /// on a quarter-texel grid, inside the target) lies in the rectangle and in some band;
    /// returns the bands' area over the rectangle's.
    fn check_footprint(color: &[[u8; 4]], tw: u32, th: u32) -> f64 {
        let Some(Quad { rect, bands, count: n }) = covered_quad(color, tw, th) else {
            assert!(color.iter().all(|c| c[3] == 0), "coverage but no rectangle");
            return 0.0;
        };
        assert!(n as usize <= MAX_BANDS && n > 0);
        let inside = |r: [f32; 4], x: f32, y: f32| x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3];
        let rectf = rect.map(|c| c as f32);
        for (i, c) in color.iter().enumerate() {
            if c[3] == 0 {
                continue;
            }
            let (cx, cy) = ((i as u32 % tw) as f32 + 0.5, (i as u32 / tw) as f32 + 0.5);
            for j in 0..=8 {
                for k in 0..=8 {
                    let (x, y) = (cx - 1.0 + j as f32 * 0.25, cy - 1.0 + k as f32 * 0.25);
                    if x < 0.0 || y < 0.0 || x > tw as f32 || y > th as f32 {
                        continue;
                    }
                    assert!(inside(rectf, x, y), "({x}, {y}) outside the rectangle {rect:?}");
                    let hit = bands[..n as usize].iter().any(|&b| inside(b, x, y));
                    assert!(hit, "({x}, {y}) in no band of {:?}", &bands[..n as usize]);
                }
            }
        }
        for b in &bands[..n as usize] {
            assert!(b[0] >= rectf[0] && b[2] <= rectf[2] && b[1] >= rectf[1] - 0.5 && b[3] <= rectf[3] + 0.5);
        }
        let area = |r: &[f32; 4]| ((r[2] - r[0]) * (r[3] - r[1])) as f64;
        bands[..n as usize].iter().map(area).sum::<f64>() / area(&rectf)
    }

    #[test]
    fn a_diagonal_stripe_is_drawn_over_its_rows_spans_only() {
        // A thin diagonal stripe (a slat seen by a layer behind the first): the rectangle is
        // the whole target, the bands a narrow staircase along the stripe.
        let (tw, th) = (256, 256);
        let color = target(tw, th, |x, y| x.abs_diff(y) < 2);
        let share = check_footprint(&color, tw, th);
        assert!(share < 0.08, "bands cover {share:.3} of the rectangle");
        // Two specks in opposite corners: a band each, none over the empty rows between.
        let color = target(tw, th, |x, y| (x, y) == (3, 3) || (x, y) == (250, 250));
        let share = check_footprint(&color, tw, th);
        assert!(share < 0.01, "two specks: bands cover {share:.3} of the rectangle");
    }

    #[test]
    fn nothing_covered_draws_nothing() {
        assert!(covered_quad(&target(8, 8, |_, _| false), 8, 8).is_none());
        let corner = covered_quad(&target(8, 8, |x, y| (x, y) == (0, 7)), 8, 8).unwrap();
        assert_eq!(corner.rect, [0, 6, 2, 8]);
        assert_eq!(corner.count, 1);
    }

    proptest! {
        #[test]
        fn every_covered_texels_footprint_is_in_a_band(
            tw in 1u32..80, th in 1u32..300, seed in any::<u64>(), density in 0.0f64..0.2,
        ) {
            let hash = |x: u32, y: u32| {
                let mut h = seed ^ ((x as u64) << 32 | y as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                h ^= h >> 29;
                h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
                (h >> 11) as f64 / (1u64 << 53) as f64
            };
            check_footprint(&target(tw, th, |x, y| hash(x, y) < density), tw, th);
        }
    }
}
