//! Feathered silhouettes: the ghost corners one-pass and the reference draw beside covered
//! texels, the prepared texel ([`Prep`]) that carries them, and the frame of texels just
//! outside the texture where ghosts of edge texels live.
//!
//! This file owns which empty texels are ghosts, at what depth and with which attributes,
//! and where the ones outside the texture are stored. Drawing the cells they take part in is
//! left to [`super::cells`] (and to [`crate::reference`], which imports [`ghost_prep`] and
//! [`isolated`]); the per-frame preparation that fills [`Prep`]s is in [`super::prepare`].

use relief_core::ReliefTexture;

use crate::kernel::{clean_depth, covered, load_attrs};

/// A texel prepared once per frame for the four cells that share it: coverage, and the
/// cleaned attributes (`load_attrs`: non-finite normal → flat; depth cleaned, in `nd[3]`).
/// `ok`: a corner cells may use, covered or a *ghost* (see [`ghost_depth`]).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Prep {
    pub nd: [f32; 4],
    pub col: u32,
    pub ok: bool,
    pub ghost: bool,
}

/// Feathered silhouettes: an empty texel next to covered ones (its 8 neighbours, the texels
/// just outside the texture included) is a *ghost* corner at the nearest of those
/// neighbours' depths, with its dilated colour at coverage 0 and its normal. Cells between
/// covered texels and ghosts are drawn, so coverage falls linearly from the edge texel's to 0
/// across them, and the renderer's half-coverage threshold cuts the silhouette within the
/// cell, near where the edge texel's coverage puts it, instead of at whichever target
/// texel centre an edge sample happened to land in (up to half a texel either way). Where a
/// ghost cell's coverage is below half it only writes over emptier texels, so it never eats
/// into a surface painted before it. Returns the ghost's depth, or `None` (covered, or no
/// covered neighbour).
pub(crate) fn ghost_depth(tex: &ReliefTexture, i: i64, j: i64) -> Option<f32> {
    let (w, h) = (tex.width as i64, tex.height as i64);
    if (0..w).contains(&i) && (0..h).contains(&j) {
        let k = (j * w + i) as usize;
        if covered(tex.color[k], tex.normal_depth[k]) {
            return None;
        }
    }
    let mut best: Option<f32> = None;
    for dj in -1..=1 {
        for di in -1..=1 {
            let (x, y) = (i + di, j + dj);
            if (di, dj) == (0, 0) || !(0..w).contains(&x) || !(0..h).contains(&y) {
                continue;
            }
            let k = (y * w + x) as usize;
            if covered(tex.color[k], tex.normal_depth[k]) {
                let s = clean_depth(tex.normal_depth[k][3]);
                best = Some(best.map_or(s, |b| b.min(s)));
            }
        }
    }
    best
}

/// Whether the texel `(i, j)` has no covered 4-neighbour: a covered one is then splatted as
/// well as drawn in its ghost cells, or it would stay under half coverage everywhere.
#[cold]
pub(crate) fn isolated(tex: &ReliefTexture, i: i64, j: i64) -> bool {
    let (w, h) = (tex.width as i64, tex.height as i64);
    let real = |i: i64, j: i64| {
        (0..w).contains(&i) && (0..h).contains(&j) && {
            let k = (j * w + i) as usize;
            covered(tex.color[k], tex.normal_depth[k])
        }
    };
    !(real(i - 1, j) || real(i + 1, j) || real(i, j - 1) || real(i, j + 1))
}

/// The texels one step outside a `w × h` texture, stored after its `w·h` texels: the row
/// above (`i` from −1 to `w`), the row below, then the columns left and right.
pub(super) fn frame_len(w: usize, h: usize) -> usize {
    2 * (w + 2) + 2 * h
}

pub(super) fn frame_index(i: i64, j: i64, w: i64, h: i64) -> Option<usize> {
    let n = (w * h) as usize;
    let k = if j == -1 && (-1..=w).contains(&i) {
        i + 1
    } else if j == h && (-1..=w).contains(&i) {
        (w + 2) + i + 1
    } else if i == -1 && (0..h).contains(&j) {
        2 * (w + 2) + j
    } else if i == w && (0..h).contains(&j) {
        2 * (w + 2) + h + j
    } else {
        return None;
    };
    Some(n + k as usize)
}

pub(super) fn frame_coords(k: usize, w: i64, h: i64) -> (i64, i64) {
    let k = k as i64;
    if k < w + 2 {
        (k - 1, -1)
    } else if k < 2 * (w + 2) {
        (k - (w + 2) - 1, h)
    } else if k < 2 * (w + 2) + h {
        (-1, k - 2 * (w + 2))
    } else {
        (w, k - 2 * (w + 2) - h)
    }
}

/// The ghost (if any) at texel coordinates `(i, j)`, which may be just outside the texture:
/// its depth, and the attributes of the nearest texel inside with coverage 0.
pub(crate) fn ghost_prep(tex: &ReliefTexture, i: i64, j: i64) -> Option<Prep> {
    let s = ghost_depth(tex, i, j)?;
    let (w, h) = (tex.width as i64, tex.height as i64);
    let k = (j.clamp(0, h - 1) * w + i.clamp(0, w - 1)) as usize;
    let a = load_attrs(tex.color[k], tex.normal_depth[k], [0.0; 2]);
    Some(Prep {
        nd: [a.nd[0], a.nd[1], a.nd[2], s],
        col: a.col & 0x00ff_ffff,
        ok: true,
        ghost: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_index_and_coords_are_inverse() {
        let (w, h) = (5i64, 3i64);
        let mut seen = vec![false; frame_len(5, 3)];
        for j in -1..=h {
            for i in -1..=w {
                let inside = (0..w).contains(&i) && (0..h).contains(&j);
                match frame_index(i, j, w, h) {
                    Some(k) => {
                        assert!(!inside);
                        let k = k - (w * h) as usize;
                        assert!(!seen[k]);
                        seen[k] = true;
                        assert_eq!(frame_coords(k, w, h), (i, j));
                    }
                    None => assert!(inside, "({i}, {j})"),
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(frame_index(-2, 0, w, h), None);
    }
}
