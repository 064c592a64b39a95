//! The `--mesh MODEL [--mesh-texture IMAGE]` arguments of `relief render` and `relief view`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use relief_core::ReliefObject;
use relief_mesh::Mesh;

/// Loads the comparison mesh. Without `--mesh-texture`, materials that name no texture get
/// the one the asset was baked with (`bake.texture` in its manifest), so the mesh and the
/// relief show the same colours: an OBJ without a material library would otherwise render
/// white beside a textured relief.
pub fn load(path: &Path, texture: Option<&Path>, asset: &Path, object: &ReliefObject) -> Result<Mesh> {
    let texture = match texture {
        Some(t) => Some(t.to_path_buf()),
        None => baked_texture(asset, object),
    };
    let (mesh, report) = relief_mesh::load(path, &relief_mesh::LoadOptions { texture })?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    Ok(mesh)
}

/// The texture recorded in the asset, looked for as written (relative to the working
/// directory, as `relief bake --texture` got it), then beside the asset.
fn baked_texture(asset: &Path, object: &ReliefObject) -> Option<PathBuf> {
    let recorded = PathBuf::from(object.bake.texture.as_deref()?);
    let beside = asset.parent().map(|dir| dir.join(&recorded));
    let found = std::iter::once(recorded.clone()).chain(beside).find(|p| p.is_file());
    if found.is_none() {
        eprintln!(
            "warning: {}: baked with the texture {}, which is not found; --mesh-texture gives the mesh one",
            asset.display(),
            recorded.display()
        );
    }
    found
}
