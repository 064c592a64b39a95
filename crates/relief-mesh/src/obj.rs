//! Wavefront OBJ import with tobj.
//!
//! Rules for reading the file:
//! * OBJ `vt` has its origin at the bottom-left, so v is flipped into image convention.
//! * MTL `Kd` is taken as linear.
//! * `map_Kd` is resolved against the directory of the `.mtl` that names it, and it
//!   repeats unless the statement says `-clamp on`.
//! * A missing library or texture is a warning; the base colour factor is used instead.
//! * OBJ vertex colours (`v x y z r g b`) are taken as linear, like `Kd`.
//! * Numbers are read in f64 (tobj's `use_f64`), so positions far from the file's origin
//!   keep their precision until the mesh is re-centred (crate::assemble).
//!
//! [`obj_scan`](crate::obj_scan) checks every face index, because tobj's errors carry no
//! line number and a bad index can make it panic. The scan runs on a second thread while
//! tobj parses the same text; when the scan rejects the file its error is returned and
//! whatever tobj did (including a panic, caught and kept off stderr) is discarded.

use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec2, Vec4};

use crate::assemble::{MeshBuilder, Part};
use crate::mtl::{self, Materials};
use crate::textures::TextureCache;
use crate::{obj_scan, AlphaMode, ImportReport, Material, Mesh, MeshError, Result, Wrap};

/// A material library that tobj merged, in order: its materials follow the previous
/// libraries' materials in tobj's list.
struct Library {
    path: std::path::PathBuf,
    count: usize,
}

pub(crate) fn import(path: &Path, bytes: &[u8]) -> Result<(Mesh, ImportReport)> {
    let text = String::from_utf8_lossy(bytes);
    let dir = path.parent().unwrap_or(Path::new("."));
    let libraries = RefCell::new(Vec::<Library>::new());
    let warnings = RefCell::new(Vec::<String>::new());
    let missing_libraries = RefCell::new(Vec::<PathBuf>::new());
    let load_library = |written: &Path| -> tobj::MTLLoadResult {
        let written = written.to_string_lossy();
        // `mtllib` may list several files, but one name may also contain spaces.
        let names: Vec<&str> = if mtl::resolve(dir, &written).is_ok() {
            vec![&*written]
        } else {
            written.split_whitespace().collect()
        };
        let mut all: Materials = Default::default();
        for name in names {
            let read = mtl::resolve(dir, name)
                .map_err(|looked| {
                    let message = format!("{}: material library not found; using base colours", looked.display());
                    missing_libraries.borrow_mut().push(looked);
                    message
                })
                .and_then(|p| mtl::read_library(&p).map(|m| (p, m)));
            match read {
                Ok((path, (materials, names))) => {
                    let offset = all.0.len();
                    all.1.extend(names.into_iter().map(|(n, i)| (n, i + offset)));
                    libraries.borrow_mut().push(Library {
                        path,
                        count: materials.len(),
                    });
                    all.0.extend(materials);
                }
                Err(message) => warnings.borrow_mut().push(message),
            }
        }
        if all.0.is_empty() {
            Err(tobj::LoadError::OpenFileFailed)
        } else {
            Ok(all)
        }
    };

    // tobj's `merging` and `reordering` features add fields; they must stay off.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let parse = |text: &str| quietly(|| tobj::load_obj_buf(&mut Cursor::new(text.as_bytes()), &options, load_library));
    let (scan, loaded) = if has_line_elements(&text) {
        // tobj reads `l` like `f`, so a polyline of three or more points would come
        // back as a polygon: the scan must find those lines, and they are blanked
        // before tobj sees the text.
        let scan = obj_scan::scan(path, &text)?;
        let loaded = if scan.long_polylines > 0 {
            let blanked = text
                .lines()
                .map(|l| if l.split_whitespace().next() == Some("l") { "" } else { l })
                .collect::<Vec<_>>();
            parse(&blanked.join("\n"))
        } else {
            parse(&text)
        };
        (Ok(scan), loaded)
    } else {
        std::thread::scope(|s| {
            let scan = s.spawn(|| obj_scan::scan(path, &text));
            let loaded = parse(&text);
            (scan.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)), loaded)
        })
    };
    let scan = scan?;
    let (models, materials) = match loaded {
        Ok(Ok(loaded)) => loaded,
        Ok(Err(
            e @ (tobj::LoadError::FaceVertexOutOfBounds
            | tobj::LoadError::FaceTexCoordOutOfBounds
            | tobj::LoadError::FaceNormalOutOfBounds
            | tobj::LoadError::FaceColorOutOfBounds),
        )) => {
            // Indices that refer forward past the end of their object.
            return Err(MeshError::Invalid {
                path: path.to_path_buf(),
                message: e.to_string(),
            });
        }
        Ok(Err(e)) => {
            return Err(MeshError::Malformed {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
        }
        Err(_) => {
            return Err(MeshError::Malformed {
                path: path.to_path_buf(),
                message: "the OBJ reader failed on this file".into(),
            })
        }
    };
    let mtl_materials = materials.unwrap_or_default();
    let libraries = libraries.into_inner();
    let mut warnings = warnings.into_inner();
    if scan.points_and_lines > 0 {
        warnings.push(format!(
            "{}: {} point and line elements ignored",
            path.display(),
            scan.points_and_lines
        ));
    }
    if !libraries.is_empty() {
        for name in scan.material_names.iter().filter(|n| !mtl_materials.iter().any(|m| &m.name == *n)) {
            warnings.push(format!(
                "{}: material \"{name}\" is not in any material library; using the default material",
                path.display()
            ));
        }
    }

    // Materials in first-use order; only used ones are converted, so an unused
    // material's missing texture is neither loaded nor reported.
    let mut textures = TextureCache::default();
    let mut missing = missing_libraries.into_inner();
    let mut materials: Vec<Material> = Vec::new();
    let mut material_index: HashMap<Option<usize>, u32> = HashMap::new();
    let mut builder = MeshBuilder::new(path);
    for model in models {
        let m = model.mesh;
        let material = *material_index
            .entry(m.material_id.filter(|&i| i < mtl_materials.len()))
            .or_insert_with_key(|id| {
                materials.push(match id {
                    Some(i) => convert_material(
                        &mtl_materials[*i],
                        library_of(&libraries, *i),
                        &mut textures,
                        &mut warnings,
                        &mut missing,
                    ),
                    None => Material::default(),
                });
                materials.len() as u32 - 1
            });
        let n = m.positions.len() / 3;
        let label = format!("object \"{}\"", model.name);
        let normals = (!m.normals.is_empty()).then(|| {
            m.normals
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2]).as_vec3())
                .collect::<Vec<_>>()
        });
        if normals.as_ref().is_some_and(|v| v.len() != n) {
            warnings.push(format!(
                "{}: {label}: only some faces have normals; generating smooth normals",
                path.display()
            ));
        }
        let uvs = (!m.texcoords.is_empty()).then(|| {
            m.texcoords
                .chunks_exact(2)
                .map(|c| Vec2::new(c[0] as f32, (1.0 - c[1]) as f32))
                .collect::<Vec<_>>()
        });
        if uvs.as_ref().is_some_and(|v| v.len() != n) {
            warnings.push(format!(
                "{}: {label}: only some faces have texture coordinates; using (0, 0)",
                path.display()
            ));
        }
        let colors = (m.vertex_color.len() == 3 * n).then(|| {
            m.vertex_color
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2]).as_vec3().extend(1.0))
                .collect()
        });
        builder.add(Part {
            label,
            positions: m.positions.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect(),
            normals: normals.filter(|v| v.len() == n),
            uvs: uvs.filter(|v| v.len() == n),
            colors,
            triangles: m.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            material,
        })?;
    }
    let (mut mesh_and_report, (images, failed)) = (builder.finish(materials, warnings)?, textures.files());
    let report = &mut mesh_and_report.1;
    report.inputs.extend(libraries.iter().map(|l| l.path.clone()));
    report.inputs.extend(images);
    report.missing.extend(missing);
    report.missing.extend(failed);
    Ok(mesh_and_report)
}

/// Whether any line of `text` is an `l` (polyline) element.
fn has_line_elements(text: &str) -> bool {
    let bytes = text.as_bytes();
    let starts_line = |i: usize| {
        bytes[..i]
            .iter()
            .rev()
            .find(|&&b| b != b' ' && b != b'\t')
            .is_none_or(|&b| b == b'\n' || b == b'\r')
    };
    let mut from = 0;
    while let Some(i) = bytes[from..].iter().position(|&b| b == b'l').map(|i| i + from) {
        if bytes.get(i + 1).is_none_or(|b| b.is_ascii_whitespace()) && starts_line(i) {
            return true;
        }
        from = i + 1;
    }
    false
}

/// Runs `f` and catches a panic, keeping the panic message off stderr: tobj may panic on
/// a file that the scan rejects, and then the scan's error is the one to report. Other
/// panics still reach the hook that was installed before.
fn quietly<R>(f: impl FnOnce() -> R) -> std::thread::Result<R> {
    thread_local!(static QUIET: Cell<bool> = const { Cell::new(false) });
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info)
            }
        }));
    });
    QUIET.with(|q| q.set(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET.with(|q| q.set(false));
    result
}

/// The library that material `index` of tobj's merged list came from.
fn library_of(libraries: &[Library], index: usize) -> &Path {
    let mut end = 0;
    for library in libraries {
        end += library.count;
        if index < end {
            return &library.path;
        }
    }
    // Unreachable while tobj merges libraries in load order; a harmless fallback.
    Path::new(".")
}

/// One MTL material; a texture that cannot be found is a warning, and its path goes to
/// `missing`.
fn convert_material(
    m: &tobj::Material,
    library: &Path,
    textures: &mut TextureCache,
    warnings: &mut Vec<String>,
    missing: &mut Vec<PathBuf>,
) -> Material {
    // `d` (dissolve) is the opacity; below 1 the material blends (the texture's alpha then
    // multiplies it, as glTF's factor does).
    let opacity = m.dissolve.filter(|d| d.is_finite()).map_or(1.0, |d| d.clamp(0.0, 1.0)) as f32;
    let base_color_factor = m
        .diffuse
        .map_or(Vec4::ONE, |[r, g, b]| DVec3::new(r, g, b).as_vec3().extend(1.0))
        .with_w(opacity);
    let mut material = Material {
        name: m.name.clone(),
        base_color_factor,
        alpha_mode: if opacity < 1.0 { AlphaMode::Blend } else { AlphaMode::Opaque },
        ..Material::default()
    };
    let Some(statement) = &m.diffuse_texture else { return material };
    let context = format!("{}: material \"{}\"", library.display(), m.name);
    let Some(texture) = mtl::parse_texture_statement(statement) else {
        warnings.push(format!(
            "{context}: no file name in 'map_Kd {statement}'; using the base colour factor"
        ));
        return material;
    };
    if texture.clamp {
        material.wrap_s = Wrap::ClampToEdge;
        material.wrap_t = Wrap::ClampToEdge;
    }
    let dir = library.parent().unwrap_or(Path::new("."));
    match mtl::resolve(dir, texture.file) {
        Ok(file) => match textures.load(&file) {
            Ok(t) => material.base_color_texture = Some(t),
            Err(message) => warnings.push(format!("{context}: {message}; using the base colour factor")),
        },
        Err(looked) => {
            warnings.push(format!(
                "{context}: texture {} not found; using the base colour factor",
                looked.display()
            ));
            missing.push(looked);
        }
    }
    material
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_elements_are_found_only_at_the_start_of_a_line() {
        assert!(has_line_elements("l 1 2"));
        assert!(has_line_elements("v 0 0 0\n  l\t1 2 3\n"));
        assert!(has_line_elements("v 0 0 0\r\nl 1 2\r\n"));
        assert!(has_line_elements("v 0 0 0\nl"));
        assert!(!has_line_elements("mtllib a.mtl\nusemtl l\nv 0 0 0\nf 1 1 1\n# l 1 2\n"));
        assert!(!has_line_elements("lx 1 2\nvl 1 2\n"));
    }
}
