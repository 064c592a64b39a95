//! Analytic meshes for tests, benchmarks and the evaluation's hard cases and development
//! set: parametric surfaces (sphere, ellipsoid, torus, a tube along a curve, a disc, an open
//! sheet), flat-shaded boxes, and [`unweld`] (one vertex per triangle corner, as a
//! non-indexed file has). Closed shapes are counter-clockwise seen from outside. The
//! development set's models, built from these, are in [`crate::devset`].

use std::f64::consts::PI;

use glam::{DVec3, Vec2, Vec4};

use crate::{Material, Mesh};

/// A parametric surface sampled on a (nu+1)×(nv+1) grid of (s, t) ∈ [0, 1]², where `f`
/// gives the position and unit normal; zero-area triangles (at poles) are left out. Each
/// triangle is wound counter-clockwise around the normals `f` gives, whatever the
/// orientation of the parametrisation.
pub fn parametric(nu: usize, nv: usize, material: Material, f: impl Fn(f64, f64) -> (DVec3, DVec3)) -> Mesh {
    let mut mesh = Mesh {
        materials: vec![material],
        ..Default::default()
    };
    for j in 0..=nv {
        for i in 0..=nu {
            let (p, n) = f(i as f64 / nu as f64, j as f64 / nv as f64);
            mesh.positions.push(p.as_vec3());
            mesh.normals.push(n.as_vec3());
            mesh.uvs.push(Vec2::new(i as f32 / nu as f32, j as f32 / nv as f32));
            mesh.colors.push(Vec4::ONE);
        }
    }
    let idx = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            for t in [[a, b, c], [a, c, d]] {
                let [p0, p1, p2] = t.map(|k| mesh.positions[k as usize]);
                let n = (p1 - p0).cross(p2 - p0);
                if n.length_squared() > 0.0 {
                    let shading: glam::Vec3 = t.iter().map(|&k| mesh.normals[k as usize]).sum();
                    mesh.triangles.push(if n.dot(shading) >= 0.0 { t } else { [t[0], t[2], t[1]] });
                    mesh.triangle_materials.push(0);
                }
            }
        }
    }
    mesh
}

/// A UV sphere: `nu` segments around +y, `nv` from pole to pole.
pub fn sphere(centre: DVec3, r: f64, nu: usize, nv: usize, material: Material) -> Mesh {
    parametric(nu, nv, material, |s, t| {
        let (phi, theta) = (2.0 * PI * s, PI * t);
        let n = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        (centre + n * r, n)
    })
}

/// A unit sphere at the origin whose radius is modulated by a sum of sines (deterministic
/// "noise", ±16 %), with normals from the surface's partial derivatives: a large, detailed,
/// closed mesh for benchmarks (`nu` = 1000, `nv` = 500 gives about 1M triangles).
pub fn bumpy_sphere(nu: usize, nv: usize, material: Material) -> Mesh {
    let dir = |s: f64, t: f64| {
        let (phi, theta) = (2.0 * PI * s, PI * t);
        DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin())
    };
    let point = |s: f64, t: f64| {
        let d = dir(s, t);
        d * (1.0 + 0.08 * (7.0 * d.x).sin() * (5.0 * d.y).cos() + 0.05 * (11.0 * d.z + 3.0 * d.x).sin() + 0.03 * (23.0 * d.y).sin())
    };
    parametric(nu, nv, material, |s, t| {
        let h = 1e-5;
        let ds = point(s + h, t) - point(s - h, t);
        let dt = point(s, (t + h).min(1.0)) - point(s, (t - h).max(0.0));
        // s runs around +y and t from +y to −y, so ∂t × ∂s points outward; at the poles
        // ∂s vanishes and the radial direction stands in.
        let n = dt
            .cross(ds)
            .try_normalize()
            .filter(|n| n.dot(dir(s, t)) > 0.0)
            .unwrap_or_else(|| dir(s, t));
        (point(s, t), n)
    })
}

/// A torus around +y through the origin: ring radius `big_r`, tube radius `r`.
pub fn torus(big_r: f64, r: f64, nu: usize, nv: usize, material: Material) -> Mesh {
    parametric(nu, nv, material, |s, t| {
        let (phi, theta) = (2.0 * PI * s, 2.0 * PI * t);
        let ring = DVec3::new(phi.cos(), 0.0, -phi.sin());
        let n = ring * theta.cos() + DVec3::Y * theta.sin();
        (ring * big_r + n * r, n)
    })
}

/// An axis-aligned ellipsoid with semi-axes `radii`, normals from its implicit gradient.
pub fn ellipsoid(centre: DVec3, radii: DVec3, nu: usize, nv: usize, material: Material) -> Mesh {
    parametric(nu, nv, material, |s, t| {
        let (phi, theta) = (2.0 * PI * s, PI * t);
        let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        ((centre + d * radii), (d / radii).normalize())
    })
}

/// A unit vector perpendicular to `t` (unit): the reference frame of a tube's cross-section.
fn perpendicular(t: DVec3) -> DVec3 {
    let reference = if t.y.abs() < 0.9 { DVec3::Y } else { DVec3::X };
    (reference - t * reference.dot(t)).normalize()
}

/// A flat disc of radius `r` facing `normal` (one-sided: counter-clockwise seen from `normal`).
pub fn disc(centre: DVec3, normal: DVec3, r: f64, segments: usize, material: Material) -> Mesh {
    let n = normal.normalize();
    let u = perpendicular(n);
    disc_on(centre, (u, n.cross(u)), r, segments, material)
}

/// A disc in the plane of the unit axes `(u, v)`, its rim vertex k at angle 2πk/segments
/// from `u` toward `v` (so a tube's end ring on the same axes meets it vertex for vertex).
fn disc_on(centre: DVec3, (u, v): (DVec3, DVec3), r: f64, segments: usize, material: Material) -> Mesh {
    let n = u.cross(v).normalize();
    parametric(segments, 1, material, |s, t| {
        let phi = 2.0 * PI * s;
        (centre + (u * phi.cos() + v * phi.sin()) * (r * t), n)
    })
}

/// A closed tube of radius `r` along the curve `path(t)`, t ∈ [0, 1]: `nu` segments around,
/// `nv` along, capped with discs at both ends that share the end rings' vertex positions (a
/// watertight surface). The cross-section's frame is carried along the curve by projection
/// (no twist for curves that turn less than 90° per segment).
pub fn tube(path: impl Fn(f64) -> DVec3, r: f64, nu: usize, nv: usize, material: Material) -> Mesh {
    let h = 1e-4;
    let tangent = |t: f64| (path((t + h).min(1.0)) - path((t - h).max(0.0))).normalize();
    // Frames at the samples along the curve, each projected from the previous one.
    let mut frames = Vec::with_capacity(nv + 1);
    let mut normal = perpendicular(tangent(0.0));
    for j in 0..=nv {
        let t = tangent(j as f64 / nv as f64);
        normal = (normal - t * normal.dot(t)).try_normalize().unwrap_or_else(|| perpendicular(t));
        frames.push((normal, t.cross(normal)));
    }
    let mut mesh = parametric(nu, nv, material.clone(), |s, t| {
        let j = ((t * nv as f64).round() as usize).min(nv);
        let (n, b) = frames[j];
        let phi = 2.0 * PI * s;
        let radial = n * phi.cos() + b * phi.sin();
        (path(t) + radial * r, radial)
    });
    // The start cap faces back along the curve (−b for b: its rim runs the other way).
    let ((n0, b0), (n1, b1)) = (frames[0], frames[nv]);
    mesh.append(disc_on(path(0.0), (n0, -b0), r, nu, material.clone()));
    mesh.append(disc_on(path(1.0), (n1, b1), r, nu, material));
    mesh
}

/// A capped cylinder of radius `r` from `a` to `b`.
pub fn cylinder(a: DVec3, b: DVec3, r: f64, segments: usize, material: Material) -> Mesh {
    tube(|t| a.lerp(b, t), r, segments, 1, material)
}

/// An open sheet (zero thickness, one normal per point, as an exported cloth or leaf has):
/// `f` gives the position of (s, t) ∈ [0, 1]², normals from its partial derivatives.
pub fn sheet(nu: usize, nv: usize, material: Material, f: impl Fn(f64, f64) -> DVec3) -> Mesh {
    parametric(nu, nv, material, |s, t| {
        let h = 1e-5;
        let ds = f(s + h, t) - f(s - h, t);
        let dt = f(s, t + h) - f(s, t - h);
        (f(s, t), ds.cross(dt).try_normalize().unwrap_or(DVec3::Y))
    })
}

/// The same triangles with one vertex per triangle corner and no normals of their own (each
/// corner gets its triangle's face normal): what a non-indexed, flat-shaded file becomes.
pub fn unweld(mesh: &Mesh) -> Mesh {
    let mut out = Mesh {
        materials: mesh.materials.clone(),
        triangle_materials: mesh.triangle_materials.clone(),
        ..Default::default()
    };
    for t in &mesh.triangles {
        let [p0, p1, p2] = t.map(|i| mesh.positions[i as usize]);
        let n = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        let base = out.positions.len() as u32;
        for &i in t {
            out.positions.push(mesh.positions[i as usize]);
            out.normals.push(n);
            out.uvs.push(mesh.uvs[i as usize]);
            out.colors.push(mesh.colors[i as usize]);
        }
        out.triangles.push([base, base + 1, base + 2]);
    }
    out
}

/// An axis-aligned box as 12 flat-shaded triangles.
pub fn cuboid(lo: DVec3, hi: DVec3, material: Material) -> Mesh {
    let mut mesh = Mesh {
        materials: vec![material],
        ..Default::default()
    };
    let (c, half) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let mut n = DVec3::ZERO;
            n[axis] = sign;
            // Two in-plane axes with r × u = n, so the quad is counter-clockwise from outside.
            let mut r = DVec3::ZERO;
            r[(axis + 1) % 3] = 1.0;
            let u = n.cross(r);
            let base = mesh.positions.len() as u32;
            for (sr, su) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                mesh.positions.push((c + n * half + r * half * sr + u * half * su).as_vec3());
                mesh.normals.push(n.as_vec3());
                mesh.uvs.push(Vec2::new((sr as f32 + 1.0) / 2.0, (1.0 - su as f32) / 2.0));
                mesh.colors.push(Vec4::ONE);
            }
            mesh.triangles.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
            mesh.triangle_materials.extend([0, 0]);
        }
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bumpy_sphere_normals_face_outward_and_follow_the_surface() {
        let m = bumpy_sphere(128, 64, Material::default());
        assert!((2 * 128 * 64 - 2 * 128..=2 * 128 * 64).contains(&m.triangles.len()));
        for t in &m.triangles {
            let [p0, p1, p2] = t.map(|k| m.positions[k as usize]);
            let face = (p1 - p0).cross(p2 - p0).normalize();
            let centroid = (p0 + p1 + p2) / 3.0;
            assert!(face.dot(centroid) > 0.0, "triangle {t:?} faces inward");
            for &k in t {
                let n = m.normals[k as usize];
                assert!((n.length() - 1.0).abs() < 1e-5 && n.dot(m.positions[k as usize]) > 0.0);
            }
        }
        // Away from the poles the vertex normal is close to the faces around it.
        let mean_dot: f32 = m
            .triangles
            .iter()
            .map(|t| {
                let [p0, p1, p2] = t.map(|k| m.positions[k as usize]);
                let face = (p1 - p0).cross(p2 - p0).normalize();
                t.iter().map(|&k| m.normals[k as usize].dot(face)).sum::<f32>() / 3.0
            })
            .sum::<f32>()
            / m.triangles.len() as f32;
        assert!(mean_dot > 0.98, "mean cos between vertex and face normals {mean_dot}");
    }

    #[test]
    fn shapes_are_closed_counter_clockwise_and_on_their_surface() {
        let sphere = sphere(DVec3::new(1.0, 2.0, 3.0), 0.5, 32, 16, Material::default());
        let cube = cuboid(DVec3::splat(-1.0), DVec3::new(1.0, 2.0, 3.0), Material::default());
        let torus = torus(1.0, 0.25, 32, 16, Material::default());
        for mesh in [&sphere, &cube, &torus] {
            assert!(!mesh.triangles.is_empty());
            for t in &mesh.triangles {
                let [p0, p1, p2] = t.map(|k| mesh.positions[k as usize]);
                let n = (p1 - p0).cross(p2 - p0);
                let shading = mesh.normals[t[0] as usize] + mesh.normals[t[1] as usize] + mesh.normals[t[2] as usize];
                assert!(n.dot(shading) > 0.0, "triangle {t:?} is clockwise");
            }
        }
        for p in &sphere.positions {
            assert!((p.as_dvec3() - DVec3::new(1.0, 2.0, 3.0)).length() - 0.5 < 1e-6);
        }
        assert_eq!(cube.triangles.len(), 12);
        assert_eq!(cube.bounds(), (glam::Vec3::splat(-1.0), glam::Vec3::new(1.0, 2.0, 3.0)));
    }
}
