//! Image metrics of a method's render against the ground-truth mesh render.
//!
//! Both renders carry the lit colour (sRGB8, alpha = coverage) and a G-buffer (world-space
//! normal, eye depth; zeros where nothing was drawn). With `M` = pixels the mesh covers and
//! `R` = pixels the method covers:
//!
//! * **PSNR** of the lit colour over `M ∪ R`, 8-bit sRGB RGB, peak 255; an uncovered pixel
//!   counts as black (the transparent background), so a hole or a spill is a colour error.
//!   The definition and the colour rule are relief-render's ([`relief_render::metrics::psnr_db`],
//!   [`relief_render::metrics::over_black`]); `psnr_both_db` is the same PSNR over `M ∩ R`.
//! * **SSIM** of the luma (`0.299 R + 0.587 G + 0.114 B`, uncovered = 0) in 8×8 windows at
//!   stride 4, the mean over the windows that touch `M ∪ R`, with the usual constants
//!   `C1 = (0.01·255)²`, `C2 = (0.03·255)²`.
//! * **IoU** `|M ∩ R| / |M ∪ R|`, **holes** `|M \ R| / |M ∪ R|`, **spill** `|R \ M| / |M ∪ R|`
//!   (so IoU + holes + spill = 1). With supersampling, pixels are partly covered and the
//!   sets are fuzzy: `|M ∩ R|` sums `min(a_M, a_R)`, `|M ∪ R|` sums `max`, holes `(a_M − a_R)⁺`.
//!   A partly covered pixel's colour counts composited over black, in linear light.
//! * **Normal error**: the angle between the two world-space normals over `M ∩ R`, mean and
//!   95th percentile (from a 0.05° histogram), degrees.
//! * **Depth error**: |eye depth of the method − eye depth of the mesh| over `M ∩ R`, divided
//!   by the bake's texel size (world units per texel), mean and max.
//!
//! [`Accum`] holds sums, so the figures of several views pool exactly (PSNR from the pooled
//! squared error, SSIM as the mean over all windows, percentiles from the merged histogram).

use image::RgbaImage;
use relief_render::metrics::{over_black, psnr_db};
use serde::Serialize;

use crate::holes::Causes;

/// A render read back: colour and G-buffer (normal xyz, eye depth) of the same size.
#[derive(Clone, Debug)]
pub struct Frame {
    pub color: RgbaImage,
    pub gbuffer: Vec<[f32; 4]>,
}

const HIST_BIN_DEG: f64 = 0.05;
const HIST_BINS: usize = (180.0 / HIST_BIN_DEG) as usize + 1;

/// Pooled sums of a comparison (one view or many).
#[derive(Clone, Debug)]
pub struct Accum {
    pub views: u64,
    pub sse: f64,
    /// Colour channels summed in `sse` (3 per union pixel).
    pub samples: u64,
    pub union: u64,
    pub both: u64,
    pub holes: u64,
    pub spill: u64,
    pub ssim_sum: f64,
    pub ssim_windows: u64,
    pub normal_sum: f64,
    pub normal_n: u64,
    pub normal_hist: Vec<u64>,
    pub normal_max: f64,
    /// Squared colour error over the pixels both cover (3 channels each).
    pub sse_both: f64,
    pub depth_sum: f64,
    pub depth_n: u64,
    pub depth_max: f64,
    /// Non-finite values in the method's G-buffer where it covers a pixel.
    pub nonfinite: u64,
    /// Coverage sums over the union (alpha / 255 per pixel; 0 or 1 unless supersampled):
    /// Σ max, Σ min, Σ (mesh − method)⁺, Σ (method − mesh)⁺.
    pub cov_max: f64,
    pub cov_min: f64,
    pub cov_holes: f64,
    pub cov_spill: f64,
    /// `cov_holes` split by cause ([`crate::holes`]); zero where not attributed (the mesh).
    pub hole_causes: Causes,
    /// Pixels compared (every pixel of every view pooled).
    pub pixels: u64,
    /// Coverage of the reference (the mesh) summed over all pixels: `Σ a_M`.
    pub cov_reference: f64,
}

impl Default for Accum {
    fn default() -> Accum {
        Accum {
            views: 0,
            sse: 0.0,
            samples: 0,
            union: 0,
            both: 0,
            holes: 0,
            spill: 0,
            ssim_sum: 0.0,
            ssim_windows: 0,
            normal_sum: 0.0,
            normal_n: 0,
            normal_hist: vec![0; HIST_BINS],
            normal_max: 0.0,
            sse_both: 0.0,
            depth_sum: 0.0,
            depth_n: 0,
            depth_max: 0.0,
            nonfinite: 0,
            cov_max: 0.0,
            cov_min: 0.0,
            cov_holes: 0.0,
            cov_spill: 0.0,
            hole_causes: Causes::default(),
            pixels: 0,
            cov_reference: 0.0,
        }
    }
}

/// Finished figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Metrics {
    pub psnr_db: f64,
    /// PSNR over the pixels both cover only (relief-render's `metrics::compare`).
    pub psnr_both_db: f64,
    /// Root-mean-square colour error over the union, 8-bit levels (the "error" of the plots).
    pub rmse: f64,
    pub ssim: f64,
    pub iou: f64,
    pub holes: f64,
    /// `holes` by cause ([`crate::holes::Cause`]): outline, unsampled, not drawn, torn.
    pub holes_edge: f64,
    pub holes_unsampled: f64,
    pub holes_not_drawn: f64,
    pub holes_torn: f64,
    pub spill: f64,
    pub normal_mean_deg: f64,
    pub normal_p95_deg: f64,
    pub depth_mean_texels: f64,
    pub depth_max_texels: f64,
    pub nonfinite: u64,
    /// Share of the pixels the reference (the mesh) covers: 0 when it drew nothing, and then
    /// the other figures (IoU 1, PSNR ∞ for two empty images) say nothing. Not written to
    /// the reports.
    #[serde(skip)]
    pub reference_coverage: f64,
}

fn luma(p: &image::Rgba<u8>) -> f64 {
    0.299 * over_black(p, 0) + 0.587 * over_black(p, 1) + 0.114 * over_black(p, 2)
}

/// SSIM of luma over `WIN`×`WIN` windows at stride `WIN/2` touching the union; (sum, windows).
pub fn ssim_sums(a: &RgbaImage, b: &RgbaImage) -> (f64, u64) {
    const WIN: u32 = 8;
    const STRIDE: u32 = 4;
    let (w, h) = a.dimensions();
    let la: Vec<f64> = a.pixels().map(luma).collect();
    let lb: Vec<f64> = b.pixels().map(luma).collect();
    let cov: Vec<bool> = a.pixels().zip(b.pixels()).map(|(p, q)| p[3] > 0 || q[3] > 0).collect();
    let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
    let (mut sum, mut n) = (0.0, 0u64);
    let ww = WIN.min(w);
    let wh = WIN.min(h);
    let mut y = 0;
    while y + wh <= h {
        let mut x = 0;
        while x + ww <= w {
            let (mut sa, mut sb, mut saa, mut sbb, mut sab, mut any) = (0.0, 0.0, 0.0, 0.0, 0.0, false);
            for j in y..y + wh {
                for i in x..x + ww {
                    let k = (j * w + i) as usize;
                    any |= cov[k];
                    let (p, q) = (la[k], lb[k]);
                    sa += p;
                    sb += q;
                    saa += p * p;
                    sbb += q * q;
                    sab += p * q;
                }
            }
            if any {
                let m = (ww * wh) as f64;
                let (ma, mb) = (sa / m, sb / m);
                let va = (saa / m - ma * ma).max(0.0);
                let vb = (sbb / m - mb * mb).max(0.0);
                let cab = sab / m - ma * mb;
                sum += ((2.0 * ma * mb + c1) * (2.0 * cab + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
                n += 1;
            }
            x += STRIDE;
        }
        y += STRIDE;
    }
    (sum, n)
}

fn unit(v: [f32; 4]) -> Option<glam::DVec3> {
    let n = glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    let l = n.length();
    (l > 1e-6 && l.is_finite()).then(|| n / l)
}

/// Compare `method` against `reference` (the mesh). `texel_size`: world units per bake texel.
pub fn compare(reference: &Frame, method: &Frame, texel_size: f64) -> Accum {
    assert_eq!(
        reference.color.dimensions(),
        method.color.dimensions(),
        "frames must be the same size"
    );
    let px = reference.color.width() as usize * reference.color.height() as usize;
    assert!(
        reference.gbuffer.len() == px && method.gbuffer.len() == px,
        "G-buffers must match the colour size"
    );
    let mut a = Accum {
        views: 1,
        pixels: px as u64,
        ..Accum::default()
    };
    let texel = if texel_size > 0.0 && texel_size.is_finite() {
        texel_size
    } else {
        1.0
    };
    for (k, (p, q)) in reference.color.pixels().zip(method.color.pixels()).enumerate() {
        let (cm, cr) = (p[3] > 0, q[3] > 0);
        if !(cm || cr) {
            continue;
        }
        a.cov_reference += p[3] as f64 / 255.0;
        a.union += 1;
        let (am, ar) = (p[3] as f64 / 255.0, q[3] as f64 / 255.0);
        a.cov_max += am.max(ar);
        a.cov_min += am.min(ar);
        a.cov_holes += (am - ar).max(0.0);
        a.cov_spill += (ar - am).max(0.0);
        for c in 0..3 {
            let (x, y) = (over_black(p, c), over_black(q, c));
            a.sse += (x - y) * (x - y);
            if cm && cr {
                a.sse_both += (x - y) * (x - y);
            }
        }
        a.samples += 3;
        let g = method.gbuffer[k];
        if cr && g.iter().any(|v| !v.is_finite()) {
            a.nonfinite += 1;
        }
        match (cm, cr) {
            (true, false) => a.holes += 1,
            (false, true) => a.spill += 1,
            _ => {
                a.both += 1;
                let r = reference.gbuffer[k];
                // A finer reference's coverage reaches pixels whose centre its G-buffer
                // (sampled at the centres) misses: no normal or depth to compare there.
                if r == [0.0; 4] {
                    continue;
                }
                if let (Some(n0), Some(n1)) = (unit(r), unit(g)) {
                    let ang = n0.dot(n1).clamp(-1.0, 1.0).acos().to_degrees();
                    a.normal_sum += ang;
                    a.normal_max = a.normal_max.max(ang);
                    a.normal_n += 1;
                    a.normal_hist[((ang / HIST_BIN_DEG) as usize).min(HIST_BINS - 1)] += 1;
                }
                let d = ((g[3] as f64) - (r[3] as f64)).abs() / texel;
                if d.is_finite() {
                    a.depth_sum += d;
                    a.depth_n += 1;
                    a.depth_max = a.depth_max.max(d);
                }
            }
        }
    }
    let (s, n) = ssim_sums(&reference.color, &method.color);
    a.ssim_sum = s;
    a.ssim_windows = n;
    a
}

impl Accum {
    pub fn merge(&mut self, o: &Accum) {
        self.views += o.views;
        self.sse += o.sse;
        self.samples += o.samples;
        self.union += o.union;
        self.both += o.both;
        self.holes += o.holes;
        self.spill += o.spill;
        self.ssim_sum += o.ssim_sum;
        self.ssim_windows += o.ssim_windows;
        self.normal_sum += o.normal_sum;
        self.normal_max = self.normal_max.max(o.normal_max);
        self.sse_both += o.sse_both;
        self.normal_n += o.normal_n;
        for (a, b) in self.normal_hist.iter_mut().zip(&o.normal_hist) {
            *a += b;
        }
        self.depth_sum += o.depth_sum;
        self.depth_n += o.depth_n;
        self.depth_max = self.depth_max.max(o.depth_max);
        self.nonfinite += o.nonfinite;
        self.cov_max += o.cov_max;
        self.cov_min += o.cov_min;
        self.cov_holes += o.cov_holes;
        self.cov_spill += o.cov_spill;
        self.hole_causes.add(&o.hole_causes);
        self.pixels += o.pixels;
        self.cov_reference += o.cov_reference;
    }

    fn percentile(&self, q: f64) -> f64 {
        if self.normal_n == 0 {
            return 0.0;
        }
        let want = (q * self.normal_n as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (i, &c) in self.normal_hist.iter().enumerate() {
            seen += c;
            if seen >= want {
                return ((i as f64 + 1.0) * HIST_BIN_DEG).min(self.normal_max);
            }
        }
        180.0
    }

    pub fn finish(&self) -> Metrics {
        let mse = if self.samples > 0 { self.sse / self.samples as f64 } else { 0.0 };
        let u = if self.cov_max > 0.0 { self.cov_max } else { 1.0 };
        let empty = self.union == 0;
        Metrics {
            psnr_db: psnr_db(self.sse, self.samples),
            psnr_both_db: psnr_db(self.sse_both, 3 * self.both),
            rmse: mse.sqrt(),
            ssim: if self.ssim_windows > 0 {
                self.ssim_sum / self.ssim_windows as f64
            } else {
                1.0
            },
            iou: if empty { 1.0 } else { self.cov_min / u },
            holes: self.cov_holes / u,
            holes_edge: self.hole_causes.mass[0] / u,
            holes_unsampled: self.hole_causes.mass[1] / u,
            holes_not_drawn: self.hole_causes.mass[2] / u,
            holes_torn: self.hole_causes.mass[3] / u,
            spill: self.cov_spill / u,
            normal_mean_deg: if self.normal_n > 0 {
                self.normal_sum / self.normal_n as f64
            } else {
                0.0
            },
            normal_p95_deg: self.percentile(0.95),
            depth_mean_texels: if self.depth_n > 0 {
                self.depth_sum / self.depth_n as f64
            } else {
                0.0
            },
            depth_max_texels: self.depth_max,
            nonfinite: self.nonfinite,
            reference_coverage: if self.pixels > 0 {
                self.cov_reference / self.pixels as f64
            } else {
                0.0
            },
        }
    }
}

impl Metrics {
    /// Every figure is a number (PSNR may be +∞ for identical images) and nothing non-finite
    /// came out of the method's G-buffer.
    pub fn is_sane(&self) -> bool {
        let finite = [
            self.rmse,
            self.ssim,
            self.iou,
            self.holes,
            self.spill,
            self.normal_mean_deg,
            self.normal_p95_deg,
            self.depth_mean_texels,
            self.depth_max_texels,
        ];
        finite.iter().all(|v| v.is_finite()) && !self.psnr_db.is_nan() && self.nonfinite == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    fn frame(w: u32, h: u32, f: impl Fn(u32, u32) -> Option<([u8; 3], [f32; 4])>) -> Frame {
        let mut color = RgbaImage::new(w, h);
        let mut gbuffer = vec![[0.0; 4]; (w * h) as usize];
        for y in 0..h {
            for x in 0..w {
                if let Some((c, g)) = f(x, y) {
                    color.put_pixel(x, y, Rgba([c[0], c[1], c[2], 255]));
                    gbuffer[(y * w + x) as usize] = g;
                }
            }
        }
        Frame { color, gbuffer }
    }

    /// A disc of radius 10 centred at (cx, 16), shaded by x, facing +z at depth 5.
    fn disc(cx: f32) -> Frame {
        frame(32, 32, |x, y| {
            let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - 16.0);
            (dx * dx + dy * dy <= 100.0).then(|| ([(x * 8) as u8, 128, 200], [0.0, 0.0, 1.0, 5.0]))
        })
    }

    #[test]
    fn identical_frames_are_perfect() {
        let a = disc(16.0);
        let m = compare(&a, &a, 0.1).finish();
        assert_eq!(m.psnr_db, f64::INFINITY);
        assert_eq!(m.psnr_both_db, f64::INFINITY);
        assert_eq!(m.rmse, 0.0);
        assert!((m.ssim - 1.0).abs() < 1e-12, "{}", m.ssim);
        assert_eq!((m.iou, m.holes, m.spill), (1.0, 0.0, 0.0));
        assert_eq!(
            (m.normal_mean_deg, m.normal_p95_deg, m.depth_mean_texels, m.depth_max_texels),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert!(m.is_sane());
    }

    #[test]
    fn a_uniform_colour_offset_gives_the_hand_computed_psnr() {
        // 4×4, fully covered both; every channel differs by 10: MSE = 100, PSNR = 10·log10(255²/100).
        let a = frame(4, 4, |_, _| Some(([100, 100, 100], [0.0, 1.0, 0.0, 2.0])));
        let b = frame(4, 4, |_, _| Some(([110, 110, 110], [0.0, 1.0, 0.0, 2.0])));
        let m = compare(&a, &b, 1.0).finish();
        assert!((m.psnr_db - 10.0 * (65025.0f64 / 100.0).log10()).abs() < 1e-9, "{}", m.psnr_db);
        assert!((m.rmse - 10.0).abs() < 1e-12);
        assert_eq!(m.iou, 1.0);
        // Flat windows: SSIM = (2·100·110 + C1) / (100² + 110² + C1) (variances 0).
        let c1 = (0.01f64 * 255.0).powi(2);
        let want = (2.0 * 100.0 * 110.0 + c1) / (100.0f64.powi(2) + 110.0f64.powi(2) + c1);
        assert!((m.ssim - want).abs() < 1e-9, "{} vs {want}", m.ssim);
    }

    #[test]
    fn a_one_column_shift_counts_holes_and_spill_and_union_colour() {
        // A 2-pixel-wide bar at x = 1..3 vs x = 2..4 in an 8×2 image, white on black.
        let bar = |x0: u32| {
            frame(8, 2, move |x, _| {
                (x >= x0 && x < x0 + 2).then_some(([255, 255, 255], [1.0, 0.0, 0.0, 3.0]))
            })
        };
        let (a, b) = (bar(1), bar(2));
        let m = compare(&a, &b, 1.0).finish();
        // Union 3 columns × 2 rows = 6 px, both 2, holes 2, spill 2.
        assert!((m.iou - 2.0 / 6.0).abs() < 1e-12);
        assert!((m.holes - 2.0 / 6.0).abs() < 1e-12 && (m.spill - 2.0 / 6.0).abs() < 1e-12);
        // 4 of 6 union pixels differ by 255 in every channel: MSE = 255²·4/6.
        let want = 10.0 * (6.0f64 / 4.0).log10();
        assert!((m.psnr_db - want).abs() < 1e-9, "{}", m.psnr_db);
        // The two pixels both cover agree exactly.
        assert_eq!(m.psnr_both_db, f64::INFINITY);
    }

    /// Supersampled renders cover pixels partly: coverage counts by its fraction, and colour
    /// composited over black in linear light.
    #[test]
    fn partly_covered_pixels_count_by_their_coverage() {
        // One pixel, white: the mesh covers it fully, the method half (alpha 128).
        let full = frame(1, 1, |_, _| Some(([255, 255, 255], [0.0, 0.0, 1.0, 1.0])));
        let mut half = full.clone();
        half.color.get_pixel_mut(0, 0)[3] = 128;
        let m = compare(&full, &half, 1.0).finish();
        let a = 128.0 / 255.0;
        assert!(
            (m.iou - a).abs() < 1e-12 && (m.holes - (1.0 - a)).abs() < 1e-12 && m.spill == 0.0,
            "{m:?}"
        );
        // White at coverage a over black, in linear light, is sRGB-encoded a: 1.055·a^(1/2.4) − 0.055.
        let shown = 255.0 * (1.055 * f64::powf(a, 1.0 / 2.4) - 0.055);
        let want = 10.0 * (65025.0 / (255.0 - shown).powi(2)).log10();
        assert!((m.psnr_db - want).abs() < 1e-9, "{} vs {want}", m.psnr_db);
        // Fully covered or empty pixels are unchanged by the rule (the other tests).
        assert_eq!(compare(&half, &half, 1.0).finish().psnr_db, f64::INFINITY);
    }

    #[test]
    fn normal_and_depth_errors_are_measured_in_degrees_and_texels() {
        let a = frame(10, 10, |_, _| Some(([50, 50, 50], [0.0, 0.0, 1.0, 4.0])));
        // Half the pixels tilted by 30° about x, all 0.25 deeper; texel size 0.05 → 5 texels.
        let t = 30f32.to_radians();
        let b = frame(10, 10, |x, _| {
            Some((
                [50, 50, 50],
                if x < 5 {
                    [0.0, t.sin(), t.cos(), 4.25]
                } else {
                    [0.0, 0.0, 2.0, 4.25]
                },
            ))
        });
        let m = compare(&a, &b, 0.05).finish();
        assert!((m.normal_mean_deg - 15.0).abs() < 1e-3, "{}", m.normal_mean_deg);
        assert!((m.normal_p95_deg - 30.0).abs() <= 0.051, "{}", m.normal_p95_deg);
        assert!((m.depth_mean_texels - 5.0).abs() < 1e-4 && (m.depth_max_texels - 5.0).abs() < 1e-4);
    }

    #[test]
    fn a_shifted_render_scores_worse_and_pooling_is_exact() {
        let (a, b) = (disc(16.0), disc(18.0));
        let one = compare(&a, &b, 1.0);
        let m = one.finish();
        assert!(m.iou < 0.9 && m.iou > 0.6, "{}", m.iou);
        assert!(m.ssim < 0.95 && m.psnr_db < 20.0);
        // Pooling a view with itself changes no ratio.
        let mut two = one.clone();
        two.merge(&one);
        let p = two.finish();
        assert!((p.psnr_db - m.psnr_db).abs() < 1e-9 && (p.iou - m.iou).abs() < 1e-12 && (p.ssim - m.ssim).abs() < 1e-12);
        assert_eq!(two.views, 2);
    }

    /// Two empty frames score as a perfect match on every figure but the reference's
    /// coverage, which is what tells them from a real one.
    #[test]
    fn two_empty_frames_show_an_empty_reference() {
        let blank = frame(16, 16, |_, _| None);
        let m = compare(&blank, &blank, 1.0).finish();
        assert_eq!((m.iou, m.psnr_db), (1.0, f64::INFINITY));
        assert_eq!(m.reference_coverage, 0.0);
        let d = disc(16.0);
        let m = compare(&d, &frame(32, 32, |_, _| None), 1.0).finish();
        // π·10² of 32² pixels, pooled exactly with a blank view of the same size.
        assert!((m.reference_coverage - 317.0 / 1024.0).abs() < 0.01, "{}", m.reference_coverage);
        let mut two = compare(&d, &d, 1.0);
        two.merge(&compare(&frame(32, 32, |_, _| None), &d, 1.0));
        assert!((two.finish().reference_coverage - m.reference_coverage / 2.0).abs() < 1e-12);
    }

    #[test]
    fn non_finite_g_buffer_values_are_flagged() {
        let a = frame(2, 2, |_, _| Some(([1, 2, 3], [0.0, 0.0, 1.0, 1.0])));
        let b = frame(2, 2, |x, _| Some(([1, 2, 3], [0.0, 0.0, 1.0, if x == 0 { f32::NAN } else { 1.0 }])));
        let m = compare(&a, &b, 1.0).finish();
        assert_eq!(m.nonfinite, 2);
        assert!(!m.is_sane());
    }
}
