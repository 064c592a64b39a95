//! Dilation of colour and normal into empty texels, so bilinear sampling and mipmaps of
//! the relief texture do not bleed the background into silhouettes. Coverage stays 0 and
//! depth stays 1 in dilated texels.

use relief_core::ReliefTexture;

/// Grow colour and normal `rings` texels into empty texels: each ring gives every empty
/// texel with a filled 8-neighbour the mean of those neighbours (computed from the
/// previous ring only, so the result does not depend on traversal order).
pub fn dilate(tex: &mut ReliefTexture, rings: u32) {
    let (w, h) = (tex.width as usize, tex.height as usize);
    let mut filled: Vec<bool> = tex.color.iter().map(|c| c[3] > 0).collect();
    let mut next = Vec::new();
    for _ in 0..rings {
        next.clear();
        for y in 0..h {
            for x in 0..w {
                if filled[y * w + x] {
                    continue;
                }
                let mut rgb = [0u32; 3];
                let mut nrm = [0f32; 3];
                let mut count = 0u32;
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                            continue;
                        }
                        let i = ny as usize * w + nx as usize;
                        if filled[i] {
                            for c in 0..3 {
                                rgb[c] += tex.color[i][c] as u32;
                                nrm[c] += tex.normal_depth[i][c];
                            }
                            count += 1;
                        }
                    }
                }
                if count > 0 {
                    let c = |v: u32| ((v + count / 2) / count) as u8;
                    let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
                    let n = if len > 1e-6 {
                        [nrm[0] / len, nrm[1] / len, nrm[2] / len]
                    } else {
                        [0.0, 0.0, 1.0]
                    };
                    next.push((y * w + x, [c(rgb[0]), c(rgb[1]), c(rgb[2])], n));
                }
            }
        }
        if next.is_empty() {
            break;
        }
        for &(i, rgb, n) in &next {
            tex.color[i] = [rgb[0], rgb[1], rgb[2], 0];
            tex.normal_depth[i] = [n[0], n[1], n[2], 1.0];
            filled[i] = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_spreads_colour_but_not_coverage() {
        let mut t = ReliefTexture::empty(5, 1);
        t.color[0] = [200, 100, 50, 255];
        t.normal_depth[0] = [1.0, 0.0, 0.0, 0.25];
        dilate(&mut t, 2);
        assert_eq!(t.color[1], [200, 100, 50, 0]);
        assert_eq!(t.color[2], [200, 100, 50, 0]);
        assert_eq!(t.color[3], [0, 0, 0, 0]);
        assert_eq!(t.normal_depth[2], [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(t.normal_depth[0][3], 0.25);
    }
}
