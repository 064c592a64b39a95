//! Appending importer output ("parts") to one [`Mesh`], with the checks shared by
//! every format.
//!
//! A part is one glTF primitive instance or one OBJ object/group/material run, in its
//! own vertex numbering. Every part goes through the same steps:
//! 1. Out-of-range indices and non-finite positions used by a triangle are errors.
//! 2. Degenerate triangles are dropped and counted.
//! 3. Missing normals are generated, and unusable ones are repaired.
//!
//! The checks run here, so both importers report the same problem in the same words.

use std::path::Path;

use glam::{Vec2, Vec3, Vec4};

use crate::{normals, ImportReport, Material, Mesh, MeshError, Result};

/// One importer-level piece of geometry. Optional attributes, when present, have one
/// entry per position.
pub(crate) struct Part {
    /// Where the part came from, for messages ("mesh 0 primitive 1"), or empty.
    pub label: String,
    pub positions: Vec<Vec3>,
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
    mesh: Mesh,
    report: ImportReport,
}

impl<'a> MeshBuilder<'a> {
    pub fn new(path: &'a Path) -> Self {
        MeshBuilder {
            path,
            mesh: Mesh::default(),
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
    pub fn check(&self, label: &str, positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<()> {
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

    /// Check, clean and append one part.
    pub fn add(&mut self, part: Part) -> Result<()> {
        let Part {
            label,
            positions,
            normals,
            uvs,
            colors,
            triangles,
            material,
        } = part;
        self.check(&label, &positions, &triangles)?;
        let n = positions.len();
        self.report.triangles_read += triangles.len() as u64;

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

        // Triangles store u32 indices.
        let base = self.mesh.positions.len();
        if base + n > u32::MAX as usize {
            return Err(self.invalid(&label, format!("more than {} vertices in total", u32::MAX)));
        }
        let base = base as u32;
        self.mesh.positions.extend_from_slice(&positions);
        self.mesh.normals.extend_from_slice(&normals);
        match uvs.filter(|v| matching(v.len())) {
            Some(v) => self.mesh.uvs.extend_from_slice(&v),
            None => self.mesh.uvs.resize(self.mesh.positions.len(), Vec2::ZERO),
        }
        match colors.filter(|v| matching(v.len())) {
            Some(v) => self.mesh.colors.extend_from_slice(&v),
            None => self.mesh.colors.resize(self.mesh.positions.len(), Vec4::ONE),
        }
        self.mesh.triangles.extend(kept.iter().map(|t| t.map(|i| i + base)));
        self.mesh.triangle_materials.resize(self.mesh.triangles.len(), material);
        Ok(())
    }

    /// Refuse a mesh with nothing left to bake, and attach the materials (the default one
    /// where there are none).
    pub fn finish(mut self, mut materials: Vec<Material>, warnings: Vec<String>) -> Result<(Mesh, ImportReport)> {
        if self.report.triangles_read == 0 {
            return Err(self.invalid("", "no triangles".into()));
        }
        if self.mesh.triangles.is_empty() {
            return Err(self.invalid("", format!("all {} triangles are degenerate", self.report.triangles_read)));
        }
        if materials.is_empty() {
            materials.push(Material::default());
        }
        debug_assert!(self.mesh.triangle_materials.iter().all(|&m| (m as usize) < materials.len()));
        self.mesh.materials = materials;
        self.report.warnings = warnings;
        Ok((self.mesh, self.report))
    }
}
