//! Image comparison between a relief render and the ground-truth mesh render, and the one
//! PSNR definition of the project (relief-eval's metrics and `relief render`'s comparison
//! call [`psnr_db`] and [`over_black`]; docs/results/README.md "Metrics").
//!
//! **PSNR** is `10·log10(255² / MSE)` dB (+∞ when the error is 0), the MSE taken over the
//! three colour channels of a set of pixels, each channel in 8-bit sRGB levels of the pixel
//! composited over black ([`over_black`]: a fully covered pixel as it is, an uncovered one
//! black, a partly covered pixel of a supersampled render scaled by its coverage in linear
//! light). The pixel set is the caller's: relief-eval reports it over the union of the two
//! coverages (`psnr_db`, holes and spill count as colour errors) and over the pixels both
//! cover (`psnr_both_db`, "PSNR ∩"); [`compare`] gives the second.
//!
//! * Coverage IoU: |A ∩ B| / |A ∪ B| over pixels with alpha > 0 (silhouette agreement).
//! * [`Comparison::psnr_db`]: the PSNR over the pixels both cover, so that silhouette
//!   differences are measured once, by the IoU, not twice.
//!
//! This module compares images; rendering them is the renderer's, and the eval's other
//! figures (SSIM, holes, normal and depth errors) are relief-eval's.

use image::RgbaImage;

/// Comparison of two renders of the same size.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// PSNR ([`psnr_db`]) over the pixels both cover: relief-eval's `psnr_both_db`.
    pub psnr_db: f64,
    pub coverage_iou: f64,
    /// Pixels covered by both.
    pub both: u64,
    /// Pixels covered by either.
    pub either: u64,
}

/// PSNR in dB of `sse`, the summed squared error of `samples` colour channels in 8-bit
/// levels: `10·log10(255² / (sse / samples))`, +∞ when `sse` is 0 or nothing was compared.
pub fn psnr_db(sse: f64, samples: u64) -> f64 {
    let mse = if samples > 0 { sse / samples as f64 } else { 0.0 };
    if mse > 0.0 {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    } else {
        f64::INFINITY
    }
}

/// Channel `c` (sRGB8 levels) of pixel `p` composited over black: the pixel itself where
/// fully covered, 0 where uncovered, and for the partly covered pixels of a supersampled
/// render the colour scaled by coverage in linear light.
pub fn over_black(p: &image::Rgba<u8>, c: usize) -> f64 {
    match p[3] {
        255 => p[c] as f64,
        0 => 0.0,
        a => {
            let v = p[c] as f64 / 255.0;
            let lin = if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) };
            let l = lin * a as f64 / 255.0;
            255.0
                * if l <= 0.003_130_8 {
                    l * 12.92
                } else {
                    1.055 * l.powf(1.0 / 2.4) - 0.055
                }
        }
    }
}

pub fn compare(a: &RgbaImage, b: &RgbaImage) -> Comparison {
    assert_eq!(a.dimensions(), b.dimensions(), "images must be the same size");
    let (mut both, mut either, mut se) = (0u64, 0u64, 0f64);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let (ca, cb) = (p[3] > 0, q[3] > 0);
        if ca || cb {
            either += 1;
        }
        if ca && cb {
            both += 1;
            for k in 0..3 {
                let d = over_black(p, k) - over_black(q, k);
                se += d * d;
            }
        }
    }
    let coverage_iou = if either > 0 { both as f64 / either as f64 } else { 1.0 };
    Comparison {
        psnr_db: psnr_db(se, 3 * both),
        coverage_iou,
        both,
        either,
    }
}

/// Fraction of pixels with alpha > 0.
pub fn coverage(img: &RgbaImage) -> f64 {
    let n = img.pixels().filter(|p| p[3] > 0).count();
    n as f64 / (img.width() as f64 * img.height() as f64).max(1.0)
}
