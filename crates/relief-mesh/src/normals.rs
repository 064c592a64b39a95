//! Face normals, generated smooth normals and repair of unusable normals.
//!
//! Cross products are taken in f64. The coordinates are f32, so every product in
//! `e1 × e2` is exact in f64 (24 + 24 significant bits < 53) and the difference is
//! rounded once. The result is zero only when the triangle is exactly degenerate.
//! It also cannot overflow or underflow, so huge and tiny models are treated the same.
//! In f32, a 1e20-sized triangle would overflow to infinity, and a 1e-23-sized one
//! would underflow to zero.

use glam::{DVec3, Vec3};

/// Unnormalised normal `(p1 - p0) × (p2 - p0)` in f64 (its length is twice the area).
#[inline]
pub(crate) fn area_vector(p0: Vec3, p1: Vec3, p2: Vec3) -> DVec3 {
    let (p0, p1, p2) = (p0.as_dvec3(), p1.as_dvec3(), p2.as_dvec3());
    (p1 - p0).cross(p2 - p0)
}

/// A triangle is degenerate when its area vector is zero or not finite (a non-finite
/// vertex). Repeated indices give a zero vector too.
#[inline]
pub(crate) fn is_degenerate(p0: Vec3, p1: Vec3, p2: Vec3) -> bool {
    let a = area_vector(p0, p1, p2);
    a == DVec3::ZERO || !a.is_finite()
}

/// Unit vector along `v`, or `None` when `v` is zero or not finite. The f64 vector may be
/// far outside f32 range (or subnormal in it); it is normalised before narrowing.
#[inline]
pub(crate) fn unit_f32(v: DVec3) -> Option<Vec3> {
    if !v.is_finite() || v == DVec3::ZERO {
        return None;
    }
    let n = v.normalize().as_vec3();
    n.is_finite().then_some(n)
}

/// Unit face normal of a counter-clockwise triangle, `None` if it is degenerate.
#[inline]
pub(crate) fn face_normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Option<Vec3> {
    unit_f32(area_vector(p0, p1, p2))
}

/// Area-weighted smooth vertex normals: each vertex gets the normalised sum of the
/// unnormalised face normals of its triangles. Large faces count more than the slivers
/// around them. A vertex with no triangles, or whose faces cancel, gets a zero vector;
/// [`repair`] fixes it.
pub(crate) fn smooth(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sums = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let n = area_vector(positions[a], positions[b], positions[c]);
        sums[a] += n;
        sums[b] += n;
        sums[c] += n;
    }
    sums.into_iter().map(|s| unit_f32(s).unwrap_or(Vec3::ZERO)).collect()
}

/// Normalise `normals` in place. A zero or non-finite normal is replaced by the face
/// normal of a triangle that uses the vertex. The triangles must be non-degenerate.
/// A vertex that no triangle uses is never shaded; it gets +Z so that every stored
/// normal is a unit vector.
pub(crate) fn repair(normals: &mut [Vec3], positions: &[Vec3], triangles: &[[u32; 3]]) {
    let mut broken = false;
    for n in normals.iter_mut() {
        match unit_f32(n.as_dvec3()) {
            Some(u) => *n = u,
            None => {
                *n = Vec3::ZERO;
                broken = true;
            }
        }
    }
    if !broken {
        return;
    }
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        if normals[a] != Vec3::ZERO && normals[b] != Vec3::ZERO && normals[c] != Vec3::ZERO {
            continue;
        }
        if let Some(f) = face_normal(positions[a], positions[b], positions[c]) {
            for i in [a, b, c] {
                if normals[i] == Vec3::ZERO {
                    normals[i] = f;
                }
            }
        }
    }
    for n in normals.iter_mut().filter(|n| **n == Vec3::ZERO) {
        *n = Vec3::Z;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_is_exact_and_scale_free() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        assert!(!is_degenerate(a, b, c));
        assert!(is_degenerate(a, b, 2.0 * b));
        assert!(is_degenerate(a, a, c));
        assert!(is_degenerate(a, b, Vec3::new(f32::NAN, 0.0, 0.0)));
        // Overflows and underflows in f32, fine in f64.
        assert!(!is_degenerate(a * 1e20, b * 1e20, c * 1e20));
        assert!(!is_degenerate(a * 1e-30, b * 1e-30, c * 1e-30));
        assert_eq!(face_normal(a * 1e-30, b * 1e-30, c * 1e-30), Some(Vec3::Z));
    }

    #[test]
    fn smooth_normals_are_area_weighted() {
        // Two faces sharing vertex 0: a big one facing +Z and a small one facing +X.
        let p = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.0, 0.1, 0.0),
            Vec3::new(0.0, 0.0, 0.1),
        ];
        let n = smooth(&p, &[[0, 1, 2], [0, 3, 4]]);
        let expected = DVec3::new(0.01, 0.0, 4.0).normalize().as_vec3();
        assert!((n[0] - expected).length() < 1e-6, "{:?}", n[0]);
        assert_eq!(n[1], Vec3::Z);
        assert_eq!(n[4], Vec3::X);
    }

    #[test]
    fn repair_uses_a_face_normal_and_unit_z_for_unused_vertices() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE];
        let mut n = [Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO];
        repair(&mut n, &p, &[[0, 1, 2]]);
        assert_eq!(n, [Vec3::Z, Vec3::Z, Vec3::Y, Vec3::Z]);
    }
}
