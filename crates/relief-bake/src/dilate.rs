//! Dilation of colour and normal into empty texels, so bilinear sampling and mipmaps of
//! the relief texture do not bleed the background into silhouettes. Coverage stays 0 and
//! depth stays 1 in dilated texels.

use relief_core::ReliefTexture;

/// Grow colour and normal `rings` texels into empty texels: each ring gives every empty
/// texel with a filled 8-neighbour the mean of those neighbours (computed from the
/// previous ring only, so the result does not depend on traversal order). Only the empty
/// neighbours of the texels the ring before filled (the covered texels, for the first ring)
/// can be reached, so only those are visited: a sparse layer behind the first costs its
/// outline, not its size.
pub fn dilate(tex: &mut ReliefTexture, rings: u32) {
    let (w, h) = (tex.width as usize, tex.height as usize);
    let mut filled: Vec<bool> = tex.color.iter().map(|c| c[3] > 0).collect();
    let mut last: Vec<usize> = (0..w * h).filter(|&i| filled[i]).collect();
    let mut queued = vec![false; w * h];
    let mut candidates = Vec::new();
    let mut next = Vec::new();
    let neighbours = |i: usize| {
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        (-1i64..=1)
            .flat_map(move |dy| (-1i64..=1).map(move |dx| (x + dx, y + dy)))
            .filter(move |&(nx, ny)| nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64)
            .map(move |(nx, ny)| ny as usize * w + nx as usize)
    };
    for _ in 0..rings {
        candidates.clear();
        for &i in &last {
            for j in neighbours(i) {
                if !filled[j] && !queued[j] {
                    queued[j] = true;
                    candidates.push(j);
                }
            }
        }
        next.clear();
        for &i in &candidates {
            queued[i] = false;
            let mut rgb = [0u32; 3];
            let mut nrm = [0f32; 3];
            let mut count = 0u32;
            for j in neighbours(i) {
                if filled[j] {
                    for c in 0..3 {
                        rgb[c] += tex.color[j][c] as u32;
                        nrm[c] += tex.normal_depth[j][c];
                    }
                    count += 1;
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
                next.push((i, [c(rgb[0]), c(rgb[1]), c(rgb[2])], n));
            }
        }
        if next.is_empty() {
            break;
        }
        last.clear();
        for &(i, rgb, n) in &next {
            tex.color[i] = [rgb[0], rgb[1], rgb[2], 0];
            tex.normal_depth[i] = [n[0], n[1], n[2], 1.0];
            filled[i] = true;
            last.push(i);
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

    /// The ring rule written out plainly (every empty texel, every ring) gives the same bytes
    /// as `dilate`, which visits only the texels the ring before can reach: on a sparse and
    /// a dense random texture, for 1 to 6 rings.
    #[test]
    fn dilation_visits_only_the_frontier_and_matches_the_plain_rule() {
        fn plain(tex: &mut ReliefTexture, rings: u32) {
            let (w, h) = (tex.width as i64, tex.height as i64);
            let mut filled: Vec<bool> = tex.color.iter().map(|c| c[3] > 0).collect();
            for _ in 0..rings {
                let (before, was) = (tex.clone(), filled.clone());
                let at = |x: i64, y: i64| {
                    (x >= 0 && y >= 0 && x < w && y < h)
                        .then(|| (y * w + x) as usize)
                        .filter(|&j| was[j])
                };
                for y in 0..h {
                    for x in 0..w {
                        let i = (y * w + x) as usize;
                        if was[i] {
                            continue;
                        }
                        let (mut rgb, mut nrm, mut count) = ([0u32; 3], [0f32; 3], 0u32);
                        for dy in -1..=1 {
                            for dx in -1..=1 {
                                if let Some(j) = at(x + dx, y + dy) {
                                    for c in 0..3 {
                                        rgb[c] += before.color[j][c] as u32;
                                        nrm[c] += before.normal_depth[j][c];
                                    }
                                    count += 1;
                                }
                            }
                        }
                        if count > 0 {
                            let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
                            let n = if len > 1e-6 { nrm.map(|v| v / len) } else { [0.0, 0.0, 1.0] };
                            let [r, g, b] = rgb.map(|v| ((v + count / 2) / count) as u8);
                            tex.color[i] = [r, g, b, 0];
                            tex.normal_depth[i] = [n[0], n[1], n[2], 1.0];
                            filled[i] = true;
                        }
                    }
                }
            }
        }
        let mut seed = 99u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        for density in [3u32, 60] {
            let mut t = ReliefTexture::empty(37, 23);
            for i in 0..t.color.len() {
                if rnd() % 100 < density {
                    t.color[i] = [(rnd() % 256) as u8, (rnd() % 256) as u8, (rnd() % 256) as u8, 255];
                    let n = [(rnd() % 100) as f32 - 50.0, (rnd() % 100) as f32 - 50.0, 60.0];
                    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    t.normal_depth[i] = [n[0] / l, n[1] / l, n[2] / l, 0.5];
                }
            }
            for rings in 1..=6 {
                let (mut a, mut b) = (t.clone(), t.clone());
                dilate(&mut a, rings);
                plain(&mut b, rings);
                assert!(
                    a.color == b.color && a.normal_depth == b.normal_depth,
                    "density {density} %, {rings} rings"
                );
            }
        }
    }
}
