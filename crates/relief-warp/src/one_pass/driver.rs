//! The one-pass driver: the cells of a frame in occlusion-compatible order, the four
//! quadrants around the epipole split into stripes of the target that run in parallel,
//! then the straddling cells serially ([`OnePass::run`]).
//!
//! This file owns the order and the parallel split (and why the split cannot change a
//! texel's writes). Each cell is drawn by [`super::cells`].

use rayon::prelude::*;

use super::cells::OnePass;
use super::raster::Clip;

/// Target stripes per quadrant at most (one per thread).
const STRIPES: usize = 8;

/// Cell index ranges in painting order along one axis with `n` texels and split `m`:
/// before the epipole `[-1, m-2]` ascending, after it `[m, n-1]` descending; the straddling
/// cell is `m - 1`.
fn before(m: usize) -> impl DoubleEndedIterator<Item = i64> + Clone {
    -1..m as i64 - 1
}
fn after(m: usize, n: usize) -> impl DoubleEndedIterator<Item = i64> + Clone {
    (m as i64..n as i64).rev()
}

impl OnePass<'_> {
    /// Draw the frame: the cells around the split `(mu, mv)` (the epipole's source cell),
    /// whose target coordinates are `(xe, ye)`; `track`: also write each texel's source
    /// coordinates (the one run-time choice between the two instantiations).
    pub fn run(&self, track: bool, split: (usize, usize), epipole: (Option<f32>, Option<f32>)) {
        if track {
            self.draw::<true>(split, epipole);
        } else {
            self.draw::<false>(split, epipole);
        }
    }

    fn draw<const TRACK: bool>(&self, (mu, mv): (usize, usize), (xe, ye): (Option<f32>, Option<f32>)) {
        let (w, h) = (self.tex.width as usize, self.tex.height as usize);
        let full = Clip {
            x0: 0,
            x1: self.tw as i64 - 1,
            y0: 0,
            y1: self.th as i64 - 1,
        };
        // Texel centres before the epipole land at x < xe, after it at x ≥ xe.
        let cut = |e: Option<f32>, hi: i64, both: bool| match e {
            Some(e) if both => (e.ceil() as i64).clamp(0, hi + 1),
            _ => 0,
        };
        let cx = cut(xe, full.x1, mu > 0 && mu < w);
        let cy = cut(ye, full.y1, mv > 0 && mv < h);
        let left = Clip {
            x1: if mu > 0 && mu < w { cx - 1 } else { full.x1 },
            ..full
        };
        let right = Clip { x0: cx, ..full };
        let top = |c: Clip| Clip {
            y1: if mv > 0 && mv < h { cy - 1 } else { full.y1 },
            ..c
        };
        let bottom = |c: Clip| Clip { y0: cy, ..c };
        // Each quadrant in vertical stripes of the target, one task each: a stripe's task
        // paints the quadrant's cells in the same order, clipped to its stripe, so every
        // texel gets the same writes in the same order whatever the split (and the thread
        // count); `reach` lets it skip the source columns that cannot land in its stripe.
        let quads = [
            (false, false, top(left)),
            (false, true, top(right)),
            (true, false, bottom(left)),
            (true, true, bottom(right)),
        ];
        let k = rayon::current_num_threads().clamp(1, STRIPES);
        let mut tasks = [(false, false, full); 4 * STRIPES];
        let mut n = 0;
        for (after_v, after_u, clip) in quads {
            if clip.x0 > clip.x1 || clip.y0 > clip.y1 {
                continue;
            }
            let width = clip.x1 - clip.x0 + 1;
            let parts = (k as i64).min(width);
            for p in 0..parts {
                let (x0, x1) = (clip.x0 + width * p / parts, clip.x0 + width * (p + 1) / parts - 1);
                tasks[n] = (after_v, after_u, Clip { x0, x1, ..clip });
                n += 1;
            }
        }
        tasks[..n]
            .par_iter()
            .with_max_len(1)
            .for_each(|&(after_v, after_u, clip)| match (after_v, after_u) {
                (false, false) => self.quadrant::<TRACK>(before(mv), before(mu), clip),
                (false, true) => self.quadrant::<TRACK>(before(mv), after(mu, w), clip),
                (true, false) => self.quadrant::<TRACK>(after(mv, h), before(mu), clip),
                (true, true) => self.quadrant::<TRACK>(after(mv, h), after(mu, w), clip),
            });
        let (si, sj) = (mu as i64 - 1, mv as i64 - 1);
        for j in before(mv).chain(after(mv, h)) {
            self.cell::<TRACK>(si, j, full);
        }
        for i in before(mu).chain(after(mu, w)) {
            self.cell::<TRACK>(i, sj, full);
        }
        self.cell::<TRACK>(si, sj, full);
    }

    fn quadrant<const TRACK: bool>(&self, rows: impl Iterator<Item = i64>, cols: impl Iterator<Item = i64> + Clone, clip: Clip) {
        if clip.x0 > clip.x1 || clip.y0 > clip.y1 {
            return;
        }
        // The cells (columns i, i + 1) that can reach the stripe: splats land at x + 0.5 in
        // [x0, x1 + 1), triangles cover centres in [x0, x1].
        let reaches = |i: i64| {
            let w = self.reach.len() as i64;
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for c in [i, i + 1] {
                if (0..w).contains(&c) {
                    let [l, h] = self.reach[c as usize];
                    if !(l.is_finite() && h.is_finite()) {
                        return true;
                    }
                    lo = lo.min(l);
                    hi = hi.max(h);
                }
            }
            hi >= clip.x0 as f32 - 1.0 && lo <= clip.x1 as f32 + 1.0
        };
        let (mut first, mut last) = (i64::MAX, i64::MIN);
        for i in cols.clone() {
            if reaches(i) {
                first = first.min(i);
                last = last.max(i);
            }
        }
        if first > last {
            return;
        }
        for j in rows {
            // Cells of this row with a corner the spans allow (cell i has corners i, i + 1).
            let [lo, hi] = self.cell_span(j);
            let (lo, hi) = (first.max(lo - 1), last.min(hi));
            if lo > hi {
                continue;
            }
            for i in cols.clone() {
                if (lo..=hi).contains(&i) {
                    self.cell::<TRACK>(i, j, clip);
                }
            }
        }
    }
}
