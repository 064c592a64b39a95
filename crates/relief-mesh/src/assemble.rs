//! Appending importer output ("parts") to one [`Mesh`], with the checks shared by
//! every format.
//!
//! A part is one glTF primitive instance or one OBJ object/group/material run, in its
//! own vertex numbering. Every part goes through the same steps:
//! 1. Out-of-range indices and non-finite positions used by a triangle are errors.
//! 2. Once every part is in, the mesh's local origin is chosen from the f64 bounds of all
//!    of them ([`local_origin`](crate::local_origin)) and each position becomes f32
//!    relative to it.
//! 3. Degenerate triangles (in the local frame) are dropped and counted.
//! 4. Missing normals are generated, and unusable ones are repaired.
//!
//! The checks run here, so both importers report the same problem in the same words.

use std::path::Path;

use glam::{DVec3, Vec2, Vec3, Vec4};

use crate::{normals, ImportReport, Material, Mesh, MeshError, Result};

/// One importer-level piece of geometry. Optional attributes, when present, have one
/// entry per position.
pub(crate) struct Part {
    /// Where the part came from, for messages ("mesh 0 primitive 1"), or empty.
    pub label: String,
    /// In the file's coordinates, f64 (the importer's transforms applied).
    pub positions: Vec<DVec3>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<Vec2>>,
    pub colors: Option<Vec<Vec4>>,
    /// Counter-clockwise triangles indexing `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Index into the materials passed to [`MeshBuilder::finish`].
    pub material: u32,
}

pub(crate) struct MeshBuilder<'a> {
    path: &'a Path,
    /// Checked parts, appended to the mesh once the local origin is known.
    parts: Vec<Part>,
    report: ImportReport,
}

impl<'a> MeshBuilder<'a> {
    pub fn new(path: &'a Path) -> Self {
        MeshBuilder {
            path,
            parts: Vec::new(),
            report: ImportReport::default(),
        }
    }

    fn invalid(&self, label: &str, message: String) -> MeshError {
        let message = if label.is_empty() { message } else { format!("{label}: {message}") };
        MeshError::Invalid {
            path: self.path.to_path_buf(),
            message,
        }
    }

    /// Every index must be in range, and every vertex a triangle uses must be finite.
    /// [`add`](Self::add) checks this; an importer that transforms positions can check
    /// them first too, so that the message shows the values in the file.
    pub fn check(&self, label: &str, positions: &[DVec3], triangles: &[[u32; 3]]) -> Result<()> {
        let n = positions.len();
        for (t, tri) in triangles.iter().enumerate() {
            for &i in tri {
                let Some(p) = positions.get(i as usize) else {
                    return Err(self.invalid(label, format!("triangle {t} refers to vertex {i} but there are {n} vertices")));
                };
                if !p.is_finite() {
                    return Err(self.invalid(
                        label,
                        format!(
                            "triangle {t} uses vertex {i}, whose position ({}, {}, {}) is not finite",
                            p.x, p.y, p.z
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Check one part and keep it for [`finish`](Self::finish).
    pub fn add(&mut self, part: Part) -> Result<()> {
        self.check(&part.label, &part.positions, &part.triangles)?;
        self.report.triangles_read += part.triangles.len() as u64;
        let total = self.parts.iter().map(|p| p.positions.len()).sum::<usize>() + part.positions.len();
        if total > u32::MAX as usize {
            return Err(self.invalid(&part.label, format!("more than {} vertices in total", u32::MAX)));
        }
        self.parts.push(part);
        Ok(())
    }

    /// Clean one part in the local frame of `origin` and append it to `mesh`.
    fn append(&mut self, mesh: &mut Mesh, part: Part) {
        let Part {
            positions,
            normals,
            uvs,
            colors,
            triangles,
            material,
            ..
        } = part;
        let positions: Vec<Vec3> = positions.iter().map(|&p| (p - mesh.origin).as_vec3()).collect();
        let n = positions.len();
        let mut kept = Vec::with_capacity(triangles.len());
        for tri in &triangles {
            let [p0, p1, p2] = tri.map(|i| positions[i as usize]);
            if normals::is_degenerate(p0, p1, p2) {
                self.report.degenerate_dropped += 1;
            } else {
                kept.push(*tri);
            }
        }

        // The importers guarantee matching lengths; anything else is treated as absent
        // rather than letting one bad attribute shift every vertex after it.
        let matching = |len: usize| len == n;
        let mut normals = match normals.filter(|v| matching(v.len())) {
            Some(v) => v,
            None => {
                self.report.normals_generated = true;
                normals::smooth(&positions, &kept)
            }
        };
        normals::repair(&mut normals, &positions, &kept);

        // Checked in `add`: the total fits u32 indices.
        let base = mesh.positions.len() as u32;
        mesh.positions.extend_from_slice(&positions);
        mesh.normals.extend_from_slice(&normals);
        match uvs.filter(|v| matching(v.len())) {
            Some(v) => mesh.uvs.extend_from_slice(&v),
            None => mesh.uvs.resize(mesh.positions.len(), Vec2::ZERO),
        }
        match colors.filter(|v| matching(v.len())) {
            Some(v) => mesh.colors.extend_from_slice(&v),
            None => mesh.colors.resize(mesh.positions.len(), Vec4::ONE),
        }
        mesh.triangles.extend(kept.iter().map(|t| t.map(|i| i + base)));
        mesh.triangle_materials.resize(mesh.triangles.len(), material);
    }

    /// Refuse a mesh with nothing left to bake, and attach the materials (the default one
    /// where there are none).
    pub fn finish(mut self, mut materials: Vec<Material>, warnings: Vec<String>) -> Result<(Mesh, ImportReport)> {
        if self.report.triangles_read == 0 {
            return Err(self.invalid("", "no triangles".into()));
        }
        // The f64 bounds of every vertex a triangle uses (all finite: `check` saw them).
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for part in &self.parts {
            for &i in part.triangles.iter().flatten() {
                lo = lo.min(part.positions[i as usize]);
                hi = hi.max(part.positions[i as usize]);
            }
        }
        let mut mesh = Mesh {
            origin: crate::local_origin(lo, hi),
            ..Mesh::default()
        };
        for part in std::mem::take(&mut self.parts) {
            self.append(&mut mesh, part);
        }
        if mesh.triangles.is_empty() {
            return Err(self.invalid("", format!("all {} triangles are degenerate", self.report.triangles_read)));
        }
        if materials.is_empty() {
            materials.push(Material::default());
        }
        debug_assert!(mesh.triangle_materials.iter().all(|&m| (m as usize) < materials.len()));
        mesh.materials = materials;
        self.report.warnings = warnings;
        Ok((mesh, self.report))
    }
}
