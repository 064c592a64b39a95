//! Levels of detail: the mip pyramid of one face's relief texture (docs/format.md, "Levels").
//!
//! Level `k + 1` is made from level `k` by 2×2 blocks of texels, with the rule the bake
//! uses for the sub-samples of one texel, so that a coarse level looks like a bake at the
//! coarser resolution:
//! * coverage: the mean over the four (a texel beyond the last row or column is empty);
//! * colour: the mean premultiplied by coverage, in linear light (straight colour stored);
//! * depth and normal: from the nearest depth cluster only (the covered texels sorted by
//!   depth and cut at the first gap of more than [`CLUSTER_GAP_TEXELS`] of the coarse
//!   level's texels), coverage-weighted, the normal renormalised. Depth is never averaged
//!   across a silhouette: a block that straddles one takes the near surface's depth.
//!
//! This file owns the rule and the level count; the frames of the levels are
//! [`FaceFrame::level`], their storage is `asset.rs`, the choice of a level per frame is the
//! renderer's.

use crate::srgb::{linear_to_srgb, srgb_to_linear};
use crate::{FaceFrame, ReliefTexture};

/// Two depth samples of one texel (the bake's sub-samples, or the four texels under a
/// coarser one) belong to different surfaces when their depths differ by more than this
/// many texels (of the texel being made) with no sample in between: gaps on a steep but
/// continuous slope stay below it; a silhouette over a far background does not.
pub const CLUSTER_GAP_TEXELS: f32 = 2.0;

/// Levels stop once the longer side of a level is at most this many texels.
pub const MIN_LEVEL_TEXELS: u32 = 8;

/// The number of levels a face of `width` × `height` texels has, the base included:
/// halving (rounding up) until the longer side is at most [`MIN_LEVEL_TEXELS`].
pub fn level_count(width: u32, height: u32) -> u32 {
    let mut side = width.max(height);
    let mut n = 1;
    while side > MIN_LEVEL_TEXELS {
        side = side.div_ceil(2);
        n += 1;
    }
    n
}

/// Levels 1, 2, … of a face whose level 0 is `base` on `frame` (index 0 of the result is
/// level 1). Panics if `base` is not `frame`'s size (the callers have checked it).
pub fn pyramid(frame: &FaceFrame, base: &ReliefTexture) -> Vec<ReliefTexture> {
    assert!(base.width == frame.width && base.height == frame.height && base.color.len() == base.len());
    let lut: [f32; 256] = std::array::from_fn(|c| srgb_to_linear(c as u8));
    let extent = frame.depth_extent();
    let n = level_count(frame.width, frame.height);
    let mut out: Vec<ReliefTexture> = Vec::with_capacity(n as usize - 1);
    for level in 1..n {
        let coarse = frame.level(level);
        // The depth gap of the coarse level's texels, in normalised depth.
        let gap = (CLUSTER_GAP_TEXELS as f64 * coarse.a.length() / extent) as f32;
        let finer = out.last().unwrap_or(base);
        out.push(downsample(finer, coarse.width, coarse.height, gap, &lut));
    }
    out
}

/// One coarser level of `fine` (`width` × `height` = its size halved, rounded up).
fn downsample(fine: &ReliefTexture, width: u32, height: u32, gap: f32, lut: &[f32; 256]) -> ReliefTexture {
    let mut out = ReliefTexture::empty(width, height);
    let mut block: Vec<Texel> = Vec::with_capacity(4);
    for y in 0..height {
        for x in 0..width {
            block.clear();
            let mut normals = [0.0f32; 3];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (fx, fy) = (2 * x + dx, 2 * y + dy);
                if fx >= fine.width || fy >= fine.height {
                    continue;
                }
                let i = fine.index(fx, fy);
                let (c, nd) = (fine.color[i], fine.normal_depth[i]);
                for (n, c) in normals.iter_mut().zip(nd) {
                    *n += c;
                }
                if c[3] > 0 {
                    block.push(Texel { color: c, nd });
                }
            }
            let o = out.index(x, y);
            match resolve(&mut block, gap, lut) {
                Some((c, nd)) => {
                    out.color[o] = c;
                    out.normal_depth[o] = nd;
                }
                // Empty: the four (dilated) normals averaged, as the bake's dilation would
                // give; depth 1.
                None => {
                    let [x, y, z] = unit(normals).unwrap_or([0.0, 0.0, 1.0]);
                    out.normal_depth[o] = [x, y, z, 1.0];
                }
            }
        }
    }
    out
}

#[derive(Clone, Copy)]
struct Texel {
    color: [u8; 4],
    nd: [f32; 4],
}

/// The coarse texel over the covered texels of one block (at most four), or `None` if none is.
fn resolve(block: &mut [Texel], gap: f32, lut: &[f32; 256]) -> Option<([u8; 4], [f32; 4])> {
    if block.is_empty() {
        return None;
    }
    let alpha_sum: u32 = block.iter().map(|t| t.color[3] as u32).sum();
    // Coverage over all four (missing texels count as empty); a covered block keeps at
    // least 1/255 so that "coverage 0" still means empty.
    let coverage = alpha_sum.div_ceil(4).clamp(1, 255) as u8;
    let mut rgb = [0.0f32; 3];
    for t in block.iter() {
        let a = t.color[3] as f32;
        for (c, &v) in rgb.iter_mut().zip(&t.color) {
            *c += a * lut[v as usize];
        }
    }
    let rgb = rgb.map(|c| linear_to_srgb(c / alpha_sum as f32));
    // Nearest depth cluster (a total order, so the result is deterministic).
    block.sort_by(|p, q| p.nd[3].total_cmp(&q.nd[3]));
    let mut n = 1;
    while n < block.len() && block[n].nd[3] - block[n - 1].nd[3] <= gap {
        n += 1;
    }
    let cluster = &block[..n];
    let (mut normal, mut depth, mut weight) = ([0.0f32; 3], 0.0f64, 0.0f64);
    for t in cluster {
        let a = t.color[3] as f32;
        for (n, c) in normal.iter_mut().zip(t.nd) {
            *n += a * c;
        }
        depth += a as f64 * t.nd[3] as f64;
        weight += a as f64;
    }
    let [nx, ny, nz] = unit(normal).unwrap_or([cluster[0].nd[0], cluster[0].nd[1], cluster[0].nd[2]]);
    let s = ((depth / weight) as f32).clamp(0.0, 1.0);
    Some(([rgb[0], rgb[1], rgb[2], coverage], [nx, ny, nz, s]))
}

fn unit(v: [f32; 3]) -> Option<[f32; 3]> {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (len.is_finite() && len > 1e-12).then(|| v.map(|c| c / len))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Face, ReliefBox};
    use glam::DVec3;

    #[test]
    fn level_counts_halve_to_the_minimum_side() {
        assert_eq!(level_count(8, 8), 1);
        assert_eq!(level_count(9, 1), 2);
        assert_eq!(level_count(512, 512), 7); // 512 256 128 64 32 16 8
        assert_eq!(level_count(300, 17), 7); // 300 150 75 38 19 10 5
        let frame = ReliefBox::fit(DVec3::ZERO, DVec3::new(3.0, 1.0, 2.0), 300).frame(Face::PosZ);
        let l = frame.level(2);
        assert_eq!((l.width, l.height), (frame.width.div_ceil(4), frame.height.div_ceil(4)));
        assert_eq!(l.a, 4.0 * frame.a);
        // Texel (i, j) of level 2 starts where base texel (4i, 4j) does.
        assert!((l.point(3.0, 5.0, 0.5) - frame.point(12.0, 20.0, 0.5)).length() < 1e-12);
    }
}
