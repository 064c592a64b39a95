//! The imported triangle mesh, in a local frame whose origin is kept in f64.
//!
//! Positions are f32 relative to [`Mesh::origin`]: a model 10⁷ units from its file's
//! origin keeps its sub-millimetre detail, because the importers compute every position
//! in f64 and subtract the origin before anything becomes f32 ([`local_origin`] says
//! which origin). The bake works in this frame; the renderer adds the origin back in f64,
//! relative to the eye (docs/format.md, "Local origin").

use glam::{DVec3, Vec2, Vec3, Vec4};

use crate::Material;

/// An indexed triangle mesh in object space. All per-vertex arrays have the same length.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Where the local frame's origin lies in the model file's coordinates (f64): the
    /// point `origin + positions[i]` is vertex `i` as the file places it.
    pub origin: DVec3,
    /// Vertex positions relative to `origin`.
    pub positions: Vec<Vec3>,
    /// Unit shading normals (generated, area-weighted, where the file has none).
    pub normals: Vec<Vec3>,
    /// UVs in image convention: (0, 0) is the top-left of the texture, v grows downward.
    /// (0, 0) where the file has none.
    pub uvs: Vec<Vec2>,
    /// Linear RGBA vertex colours; (1, 1, 1, 1) where the file has none.
    pub colors: Vec<Vec4>,
    /// Counter-clockwise triangles (seen from the front).
    pub triangles: Vec<[u32; 3]>,
    /// Material index of each triangle into `materials`.
    pub triangle_materials: Vec<u32>,
    /// At least one material (the default one where the file names none).
    pub materials: Vec<Material>,
}

impl Mesh {
    /// Axis-aligned bounds (min, max) of the vertices used by triangles, in the local
    /// frame (relative to [`origin`](Self::origin)).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for t in &self.triangles {
            for &i in t {
                let p = self.positions[i as usize];
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo, hi)
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The same mesh placed `offset` further along in the file's coordinates: only the
    /// origin moves, so no position loses precision however large the offset.
    pub fn translated(mut self, offset: DVec3) -> Mesh {
        self.origin += offset;
        self
    }

    /// Append `other`'s vertices, triangles and materials (indices are offset); its
    /// positions are moved into this mesh's local frame (the origins' difference in f64).
    pub fn append(&mut self, other: Mesh) {
        let base = self.positions.len() as u32;
        let material_base = self.materials.len() as u32;
        let shift = other.origin - self.origin;
        if shift == DVec3::ZERO {
            self.positions.extend(other.positions);
        } else {
            self.positions
                .extend(other.positions.iter().map(|p| (p.as_dvec3() + shift).as_vec3()));
        }
        self.normals.extend(other.normals);
        self.uvs.extend(other.uvs);
        self.colors.extend(other.colors);
        self.triangles.extend(other.triangles.into_iter().map(|t| t.map(|i| i + base)));
        self.triangle_materials
            .extend(other.triangle_materials.into_iter().map(|m| m + material_base));
        self.materials.extend(other.materials);
    }
}

/// The local origin for vertices spanning `[lo, hi]` (f64, file coordinates): none (zero)
/// while the box's distance from the file's origin is at most 16 times its size, where f32
/// positions lose at most about 2⁻¹⁹ of the size, and the box's centre otherwise. So
/// ordinary models keep their coordinates as the file has them, and a model far from its
/// origin is re-centred before its positions become f32.
pub fn local_origin(lo: DVec3, hi: DVec3) -> DVec3 {
    let extent = (hi - lo).max_element();
    let reach = lo.abs().max(hi.abs()).max_element();
    if !(lo.is_finite() && hi.is_finite()) || reach <= 16.0 * extent {
        DVec3::ZERO
    } else {
        0.5 * (lo + hi)
    }
}

/// What an import dropped, assumed or could not find.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImportReport {
    /// Triangles in the file before degenerate ones were dropped.
    pub triangles_read: u64,
    /// Zero-area or non-finite triangles dropped.
    pub degenerate_dropped: u64,
    /// glTF point and line primitives ignored.
    pub non_triangle_primitives_ignored: u64,
    /// Whether smooth normals were generated for (part of) the mesh.
    pub normals_generated: bool,
    /// Warnings to show the user (for example a missing texture, naming the file).
    pub warnings: Vec<String>,
    /// `blake3:` + hex hash of the model file's bytes.
    pub source_hash: String,
    /// Every file the import read, each once: the model first, then the material
    /// libraries, external buffers and images it names (in the order first read, images
    /// sorted), and the texture of `LoadOptions` last. A build keyed on the model must
    /// hash all of them.
    pub inputs: Vec<std::path::PathBuf>,
    /// Files the model names that could not be read (each is also a warning): a build
    /// should look again, since the model changes when one appears.
    pub missing: Vec<std::path::PathBuf>,
}
