//! Image comparison between a relief render and the ground-truth mesh render.
//!
//! * Coverage IoU: |A ∩ B| / |A ∪ B| over pixels with alpha > 0 (silhouette agreement).
//! * PSNR of the lit colour (8-bit sRGB RGB, peak 255) over the pixels both cover, so that
//!   silhouette differences are measured once, by the IoU, not twice.

use image::RgbaImage;

/// Comparison of two renders of the same size.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Comparison {
    pub psnr_db: f64,
    pub coverage_iou: f64,
    /// Pixels covered by both.
    pub both: u64,
    /// Pixels covered by either.
    pub either: u64,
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
                let d = p[k] as f64 - q[k] as f64;
                se += d * d;
            }
        }
    }
    let mse = if both > 0 { se / (3.0 * both as f64) } else { 0.0 };
    let psnr_db = if mse > 0.0 {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    } else {
        f64::INFINITY
    };
    let coverage_iou = if either > 0 { both as f64 / either as f64 } else { 1.0 };
    Comparison {
        psnr_db,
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
