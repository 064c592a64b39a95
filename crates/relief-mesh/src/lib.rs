//! Triangle meshes with materials, imported from Wavefront OBJ and glTF 2.0.
//!
//! [`load`] picks the importer from the file extension and returns a [`Mesh`] in object
//! space (glTF: every node of the default scene with its world transform applied; OBJ: as
//! is) plus an [`ImportReport`] of what was dropped or assumed. Every vertex carries a
//! normal (area-weighted smooth normals are generated where the file has none), a UV in
//! image convention (origin at the top-left of the texture, v down) and a linear RGBA vertex
//! colour. Degenerate triangles (zero area or non-finite) are dropped and counted.
//!
//! The baker and the direct mesh renderer (the ground truth) both use this crate. It only
//! reads files: no BVH, no baking, no GPU.
//!
//! Code map:
//! * `obj`, `obj_scan`, `mtl`: OBJ through tobj. `obj_scan` checks the face indices
//!   first, with line numbers; `mtl` finds libraries and textures.
//! * `gltf_import`: glTF and GLB through the gltf crate, with node transforms.
//! * `assemble`: the checks both formats share (index range, finite positions,
//!   degenerate triangles) and the concatenation into one [`Mesh`].
//! * `normals`: exact f64 face normals, area-weighted smooth normals, repair.
//! * `textures`: image files decoded once per path.
//! * `shapes`, `devset`: generated meshes; the development set built from them.

mod assemble;
pub mod devset;
mod error;
mod gltf_import;
mod material;
mod mesh;
mod mtl;
mod normals;
mod obj;
mod obj_scan;
pub mod shapes;
mod textures;

pub use error::{MeshError, Result};
pub use material::{AlphaMode, Material, Texture, Wrap};
pub use mesh::{local_origin, ImportReport, Mesh};
pub use relief_core::{linear_to_srgb, srgb_to_linear};

use std::path::Path;

/// Options for [`load`].
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// A base-colour texture applied to every material that names none (for example an OBJ
    /// shipped without an .mtl).
    pub texture: Option<std::path::PathBuf>,
}

/// The file formats [`load`] reads, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Obj,
    Gltf,
}

impl Format {
    /// Formats go by extension (case-insensitive). `.gltf` and `.glb` share one reader,
    /// which tells them apart by content.
    fn of(path: &Path) -> Result<Format> {
        let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("gltf" | "glb") => Ok(Format::Gltf),
            other => {
                let what = other.map_or("no file extension".to_owned(), |e| format!("\".{e}\""));
                Err(MeshError::Unsupported {
                    path: path.to_path_buf(),
                    message: format!("{what}; supported extensions are .obj, .gltf and .glb"),
                })
            }
        }
    }
}

/// Load a mesh from `.obj`, `.gltf` or `.glb`.
///
/// Errors name the file and say what is wrong in one line. Problems that still leave a
/// usable mesh are reported as `ImportReport::warnings` instead, such as a missing
/// texture or material library. A texture named in `options` is different: the user
/// asked for it, so a file that is missing or does not decode is an error.
pub fn load(path: &Path, options: &LoadOptions) -> Result<(Mesh, ImportReport)> {
    load_unchecked(path, options).map_err(MeshError::on_one_line)
}

fn load_unchecked(path: &Path, options: &LoadOptions) -> Result<(Mesh, ImportReport)> {
    let format = Format::of(path)?;
    let bytes = std::fs::read(path).map_err(|source| MeshError::Io {
        path: path.to_path_buf(),
        error: source,
    })?;
    let (mut mesh, mut report) = match format {
        Format::Obj => obj::import(path, &bytes)?,
        Format::Gltf => gltf_import::import(path, &bytes)?,
    };
    report.source_hash = format!("blake3:{}", blake3::hash(&bytes).to_hex());
    report.inputs.insert(0, path.to_path_buf());
    if let Some(texture) = &options.texture {
        report.inputs.push(texture.clone());
        let texture = std::sync::Arc::new(textures::read_texture(texture)?);
        for material in mesh.materials.iter_mut().filter(|m| m.base_color_texture.is_none()) {
            material.base_color_texture = Some(texture.clone());
        }
    }
    let mut seen = std::collections::HashSet::new();
    report.inputs.retain(|p| seen.insert(p.clone()));
    Ok((mesh, report))
}
