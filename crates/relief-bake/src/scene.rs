//! The mesh prepared for ray casting: a CWBVH over the triangles, and the per-hit shading.

use glam::{Vec2, Vec3, Vec3A, Vec4};
use obvhs::{cwbvh::builder::build_cwbvh_from_tris, cwbvh::CwBvh, ray::Ray, ray::RayHit, rt_triangle::RtTriangle, triangle::Triangle, BvhBuildParams};
use relief_mesh::Mesh;

/// What a ray found: enough to shade and place the sample.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray.
    pub t: f32,
    /// Linear RGBA: base colour factor × texture × vertex colour.
    pub color: Vec4,
    /// Unit shading normal in object space, turned to face the ray.
    pub normal: Vec3,
}

/// A mesh with its BVH, ready to trace.
pub struct Scene<'m> {
    mesh: &'m Mesh,
    bvh: CwBvh,
    /// Triangles in BVH order, for the intersection test.
    bvh_tris: Vec<RtTriangle>,
}

impl<'m> Scene<'m> {
    /// Build the BVH. `fast_build` trades a little traversal speed for a much shorter build,
    /// which wins for bakes of a few million rays (measured in `docs/bake.md`).
    pub fn build(mesh: &'m Mesh) -> Scene<'m> {
        let tris: Vec<Triangle> = mesh
            .triangles
            .iter()
            .map(|t| Triangle {
                v0: Vec3A::from(mesh.positions[t[0] as usize]),
                v1: Vec3A::from(mesh.positions[t[1] as usize]),
                v2: Vec3A::from(mesh.positions[t[2] as usize]),
            })
            .collect();
        let bvh = build_cwbvh_from_tris(&tris, BvhBuildParams::fast_build(), &mut Default::default());
        let bvh_tris = bvh.primitive_indices.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
        Scene { mesh, bvh, bvh_tris }
    }

    pub fn triangle_count(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// First hit along `dir` (unit) from `origin` within [0, tmax].
    #[inline]
    pub fn trace(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        // `+ 0.0` turns −0.0 components into +0.0: the CWBVH picks the child order from
        // the sign bits of the direction and the slab test from its reciprocal, and the two
        // disagree for −0.0, so an axis-aligned ray like −x = (−1, −0, −0) missed everything.
        let dir = dir + Vec3::ZERO;
        let ray = Ray::new(origin.into(), dir.into(), 0.0, tmax);
        let mut hit = RayHit::none();
        let found = self.bvh.ray_traverse(ray, &mut hit, |r, id| self.bvh_tris[id].intersect(r));
        if !found || !hit.t.is_finite() {
            return None;
        }
        let tri = self.bvh.primitive_indices[hit.primitive_id as usize] as usize;
        Some(self.shade(tri, origin + dir * hit.t, dir, hit.t))
    }

    fn shade(&self, tri: usize, p: Vec3, dir: Vec3, t: f32) -> Hit {
        let m = self.mesh;
        let [i0, i1, i2] = m.triangles[tri].map(|i| i as usize);
        let (p0, p1, p2) = (m.positions[i0], m.positions[i1], m.positions[i2]);
        // Barycentrics of the hit point, computed directly (obvhs' Triangle barycentrics
        // are scaled by the triangle area; see CRATES.md).
        let (e1, e2, ep) = (p1 - p0, p2 - p0, p - p0);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (dp1, dp2) = (ep.dot(e1), ep.dot(e2));
        let den = d11 * d22 - d12 * d12;
        let (mut b1, mut b2) = if den > 0.0 { ((d22 * dp1 - d12 * dp2) / den, (d11 * dp2 - d12 * dp1) / den) } else { (0.0, 0.0) };
        b1 = b1.clamp(0.0, 1.0);
        b2 = b2.clamp(0.0, 1.0 - b1);
        let b0 = 1.0 - b1 - b2;
        let lerp3 = |a: Vec3, b: Vec3, c: Vec3| a * b0 + b * b1 + c * b2;
        let mut normal = lerp3(m.normals[i0], m.normals[i1], m.normals[i2]).normalize_or_zero();
        if normal == Vec3::ZERO {
            normal = e1.cross(e2).normalize_or(-dir);
        }
        // Open meshes and back faces: the normal always faces the ray that saw it.
        if normal.dot(dir) > 0.0 {
            normal = -normal;
        }
        let uv: Vec2 = m.uvs[i0] * b0 + m.uvs[i1] * b1 + m.uvs[i2] * b2;
        let vc: Vec4 = m.colors[i0] * b0 + m.colors[i1] * b1 + m.colors[i2] * b2;
        let mat = &m.materials[m.triangle_materials[tri] as usize];
        Hit { t, color: mat.base_color(uv) * vc, normal }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use relief_mesh::Material;

    #[test]
    fn traces_a_single_triangle() {
        let mesh = Mesh {
            positions: vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)],
            normals: vec![Vec3::Z; 3],
            uvs: vec![Vec2::ZERO; 3],
            colors: vec![Vec4::ONE; 3],
            triangles: vec![[0, 1, 2]],
            triangle_materials: vec![0],
            materials: vec![Material::default()],
        };
        let scene = Scene::build(&mesh);
        let hit = scene.trace(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z, 5.0).expect("hit");
        assert!((hit.t - 2.0).abs() < 1e-6);
        assert_eq!(hit.normal, Vec3::Z);
        assert!(scene.trace(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z, 1.5).is_none());
        assert!(scene.trace(Vec3::new(3.0, 0.0, 2.0), -Vec3::Z, 5.0).is_none());
    }
}
