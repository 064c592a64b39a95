//! glTF 2.0 import (`.gltf` with external or data-URI buffers, and `.glb`).
//!
//! The file is parsed with `gltf::Gltf` and its buffers loaded with gltf's
//! buffer helpers. Images are decoded here, not by `gltf::import`, for two reasons:
//! * `gltf::import` fails on the first missing image, and a missing texture should
//!   only be a warning;
//! * only base-colour images are ever decoded (no normal or occlusion maps).
//!
//! Every node of the default scene (else the first scene) is placed with its world
//! transform W, composed in f64 from the node transforms as the JSON writes them (gltf
//! parses them into f32, which would move a node 10⁷ units out by up to half a unit):
//! * positions become W·p, in f64 (then re-centred, crate::assemble);
//! * normals are multiplied by the inverse transpose of W's upper 3×3;
//! * a mirroring W (negative determinant) reverses the winding, so two indices of each
//!   triangle are swapped to keep them counter-clockwise.
//!
//! gltf's readers assume the accessor types the specification allows. They hit
//! `unreachable!` or a debug assertion otherwise, and their range arithmetic can
//! overflow. So every accessor is checked (type, count, stride, range) before it is
//! read.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DMat4, DQuat, DVec3, Mat3, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};

use crate::assemble::{MeshBuilder, Part};
use crate::{AlphaMode, ImportReport, Material, Mesh, MeshError, Result, Texture, Wrap};

pub(crate) fn import(path: &Path, bytes: &[u8]) -> Result<(Mesh, ImportReport)> {
    let malformed = |message: String| MeshError::Malformed {
        path: path.to_path_buf(),
        message,
    };
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| malformed(e.to_string()))?;
    // gltf's validation indexes the accessors with each POSITION index before it checks
    // that index, so an out-of-range one would panic there.
    for (m, mesh) in document.as_json().meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = primitive
                .attributes
                .get(&gltf::json::validation::Checked::Valid(Semantic::Positions));
            if let Some(index) = position.filter(|i| i.value() >= document.as_json().accessors.len()) {
                return Err(malformed(format!(
                    "mesh {m} primitive {p}: POSITION accessor {} does not exist ({} accessors)",
                    index.value(),
                    document.as_json().accessors.len()
                )));
            }
        }
    }
    let document = gltf::Document::from_json(document.into_json()).map_err(|e| malformed(e.to_string()))?;
    // gltf's `Image::source` unwraps the fields the specification requires, unchecked.
    let bad_images = document
        .as_json()
        .images
        .iter()
        .map(|image| match (&image.buffer_view, &image.uri, &image.mime_type) {
            (Some(_), _, None) => Some("it has a bufferView but no mimeType"),
            (None, None, _) => Some("it has neither a uri nor a bufferView"),
            _ => None,
        })
        .collect();
    let dir = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(path, &document, dir, blob)?;
    check_views(&document, &buffers).map_err(malformed)?;

    let mut importer = Importer {
        path,
        dir,
        buffers: &buffers,
        builder: MeshBuilder::new(path),
        materials: Vec::new(),
        material_index: HashMap::new(),
        images: HashMap::new(),
        bad_images,
        image_files: (Vec::new(), Vec::new()),
        warnings: Vec::new(),
        non_triangle_primitives: 0,
    };

    let roots: Vec<gltf::Node> = match document.default_scene().or_else(|| document.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            // Not rendered by a strict viewer, but the user asked for this file.
            importer
                .warnings
                .push(format!("{}: no scene; using every root node", path.display()));
            let mut is_child = vec![false; document.nodes().len()];
            for child in document.nodes().flat_map(|n| n.children()) {
                is_child[child.index()] = true;
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    // Depth-first, in file order. A path longer than the number of nodes must visit some
    // node twice: the hierarchy has a cycle (which gltf's validation does not catch).
    let node_count = document.nodes().len();
    let local = node_transforms(bytes, &document);
    let mut stack: Vec<(gltf::Node, DMat4, usize)> = roots.into_iter().rev().map(|n| (n, DMat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth >= node_count {
            return Err(malformed(format!(
                "the node hierarchy has a cycle (node {} is nested {depth} levels deep among {node_count} nodes)",
                node.index()
            )));
        }
        let world = parent * local[node.index()];
        if let Some(mesh) = node.mesh() {
            importer.add_mesh(&node, &mesh, &world)?;
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world, depth + 1)));
    }

    let Importer {
        builder,
        materials,
        warnings,
        non_triangle_primitives,
        image_files: (mut images, mut failed),
        ..
    } = importer;
    let (mesh, mut report) = builder.finish(materials, warnings)?;
    report.non_triangle_primitives_ignored = non_triangle_primitives;
    images.sort();
    failed.sort();
    report.inputs.extend(document.buffers().filter_map(|b| external_buffer(dir, &b)));
    report.inputs.extend(images);
    report.missing = failed;
    Ok((mesh, report))
}

/// Each node's local transform in f64, read from the JSON as written; where the JSON
/// cannot be read again (it already parsed once), gltf's f32 transform.
fn node_transforms(bytes: &[u8], document: &gltf::Document) -> Vec<DMat4> {
    let f32_transform = |n: &gltf::Node| glam::Mat4::from_cols_array_2d(&n.transform().matrix()).as_dmat4();
    let json: Option<serde_json::Value> = if bytes.starts_with(b"glTF") {
        gltf::binary::Glb::from_slice(bytes)
            .ok()
            .and_then(|g| serde_json::from_slice(&g.json).ok())
    } else {
        serde_json::from_slice(bytes).ok()
    };
    let nodes = json.as_ref().and_then(|j| j.get("nodes")).and_then(|n| n.as_array());
    document
        .nodes()
        .map(|n| {
            nodes
                .and_then(|all| all.get(n.index()))
                .and_then(node_transform_f64)
                .unwrap_or_else(|| f32_transform(&n))
        })
        .collect()
}

/// A node's `matrix`, or `translation`·`rotation`·`scale`, in f64 (None if malformed:
/// gltf validated the document, so that does not happen for a file it accepted).
fn node_transform_f64(node: &serde_json::Value) -> Option<DMat4> {
    let numbers = |key: &str, n: usize| -> Option<Option<Vec<f64>>> {
        match node.get(key) {
            None => Some(None),
            Some(v) => {
                let a = v.as_array()?;
                let out: Option<Vec<f64>> = a.iter().map(|x| x.as_f64()).collect();
                out.filter(|o| o.len() == n).map(Some)
            }
        }
    };
    if let Some(m) = numbers("matrix", 16)? {
        return Some(DMat4::from_cols_slice(&m));
    }
    let t = numbers("translation", 3)?.map_or(DVec3::ZERO, |v| DVec3::from_slice(&v));
    let r = numbers("rotation", 4)?.map_or(DQuat::IDENTITY, |v| DQuat::from_xyzw(v[0], v[1], v[2], v[3]).normalize());
    let s = numbers("scale", 3)?.map_or(DVec3::ONE, |v| DVec3::from_slice(&v));
    let m = DMat4::from_scale_rotation_translation(s, r, t);
    m.is_finite().then_some(m)
}

struct Importer<'a> {
    path: &'a Path,
    dir: &'a Path,
    buffers: &'a [gltf::buffer::Data],
    builder: MeshBuilder<'a>,
    materials: Vec<Material>,
    /// glTF material index (`None`: the default material) to (our index, UV set of its
    /// base-colour texture).
    material_index: HashMap<Option<usize>, (u32, u32)>,
    /// Decoded base-colour images by glTF image index; `None` where loading failed.
    images: HashMap<usize, Option<Arc<Texture>>>,
    /// Per glTF image, why gltf cannot give its source (`None`: it can).
    bad_images: Vec<Option<&'static str>>,
    /// Image files named by URI: those read and those that could not be.
    image_files: (Vec<PathBuf>, Vec<PathBuf>),
    warnings: Vec<String>,
    non_triangle_primitives: u64,
}

impl Importer<'_> {
    fn add_mesh(&mut self, node: &gltf::Node, mesh: &gltf::Mesh, world: &DMat4) -> Result<()> {
        let linear = Mat3::from_mat4(world.as_mat4());
        let det = linear.determinant();
        // A singular W flattens every triangle, so they are all dropped as degenerate;
        // its normal matrix does not matter.
        let normal_matrix = if det != 0.0 && det.is_finite() {
            linear.inverse().transpose()
        } else {
            linear
        };
        let mirrored = det < 0.0;
        for (p, primitive) in mesh.primitives().enumerate() {
            if !matches!(primitive.mode(), Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                self.non_triangle_primitives += 1;
                continue;
            }
            let name = mesh.name().map(|n| format!(" (\"{n}\")")).unwrap_or_default();
            let label = format!("node {} mesh {}{name} primitive {p}", node.index(), mesh.index());
            let (material, uv_set) = self.material(primitive.material());
            let part = self.read_primitive(&primitive, label, world, &normal_matrix, mirrored, material, uv_set)?;
            self.builder.add(part)?;
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn read_primitive(
        &mut self,
        primitive: &gltf::Primitive,
        label: String,
        world: &DMat4,
        normal_matrix: &Mat3,
        mirrored: bool,
        material: u32,
        uv_set: u32,
    ) -> Result<Part> {
        let buffers = self.buffers;
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let path = self.path;
        let malformed = |message: String| MeshError::Malformed {
            path: path.to_path_buf(),
            message: format!("{label}: {message}"),
        };
        let check = |semantic: &str, accessor: &gltf::Accessor, dims: &[Dimensions], types: &[DataType]| {
            check_accessor(accessor, dims, types).map_err(|e| malformed(format!("{semantic} accessor {}: {e}", accessor.index())))
        };
        let unreadable = |semantic: &str| malformed(format!("cannot read {semantic}"));

        let Some(accessor) = primitive.get(&Semantic::Positions) else {
            return Err(malformed("no POSITION attribute".into()));
        };
        check("POSITION", &accessor, &[Dimensions::Vec3], &[DataType::F32])?;
        let mut positions: Vec<DVec3> = reader
            .read_positions()
            .ok_or_else(|| unreadable("POSITION"))?
            .map(|p| Vec3::from(p).as_dvec3())
            .collect();
        let n = positions.len();

        let indices: Vec<u32> = match primitive.indices() {
            Some(accessor) => {
                check(
                    "indices",
                    &accessor,
                    &[Dimensions::Scalar],
                    &[DataType::U8, DataType::U16, DataType::U32],
                )?;
                reader.read_indices().ok_or_else(|| unreadable("indices"))?.into_u32().collect()
            }
            None => (0..n as u32).collect(),
        };
        let mut triangles = assemble_triangles(primitive.mode(), &indices);
        // Before the transform, so that a bad value is reported as the file has it.
        self.builder.check(&label, &positions, &triangles)?;
        for p in &mut positions {
            *p = world.transform_point3(*p);
        }
        if mirrored {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        let same_count = |semantic: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(malformed(format!("{semantic} has {len} elements but POSITION has {n}")))
            }
        };

        let normals = match primitive.get(&Semantic::Normals) {
            Some(accessor) => {
                check("NORMAL", &accessor, &[Dimensions::Vec3], &[DataType::F32])?;
                let normals: Vec<Vec3> = reader
                    .read_normals()
                    .ok_or_else(|| unreadable("NORMAL"))?
                    .map(|v| *normal_matrix * Vec3::from(v))
                    .collect();
                same_count("NORMAL", normals.len())?;
                Some(normals)
            }
            None => None,
        };

        let uv_semantic = format!("TEXCOORD_{uv_set}");
        let uvs = match primitive.get(&Semantic::TexCoords(uv_set)) {
            Some(accessor) => {
                check(
                    &uv_semantic,
                    &accessor,
                    &[Dimensions::Vec2],
                    &[DataType::F32, DataType::U8, DataType::U16],
                )?;
                let uvs: Vec<Vec2> = reader
                    .read_tex_coords(uv_set)
                    .ok_or_else(|| unreadable(&uv_semantic))?
                    .into_f32()
                    .map(Vec2::from)
                    .collect();
                same_count(&uv_semantic, uvs.len())?;
                Some(uvs)
            }
            None => {
                if self.materials[material as usize].base_color_texture.is_some() {
                    self.warnings.push(format!(
                        "{}: {label}: the base-colour texture uses {uv_semantic}, which the primitive lacks",
                        self.path.display()
                    ));
                }
                None
            }
        };

        let colors = match primitive.get(&Semantic::Colors(0)) {
            Some(accessor) => {
                check(
                    "COLOR_0",
                    &accessor,
                    &[Dimensions::Vec3, Dimensions::Vec4],
                    &[DataType::F32, DataType::U8, DataType::U16],
                )?;
                let colors: Vec<Vec4> = reader
                    .read_colors(0)
                    .ok_or_else(|| unreadable("COLOR_0"))?
                    .into_rgba_f32()
                    .map(Vec4::from)
                    .collect();
                same_count("COLOR_0", colors.len())?;
                Some(colors)
            }
            None => None,
        };

        Ok(Part {
            label,
            positions,
            normals,
            uvs,
            colors,
            triangles,
            material,
        })
    }

    /// Our material index for a glTF material, converting it on first use, and the UV
    /// set its base-colour texture reads.
    fn material(&mut self, material: gltf::Material) -> (u32, u32) {
        let key = material.index();
        if let Some(&found) = self.material_index.get(&key) {
            return found;
        }
        let pbr = material.pbr_metallic_roughness();
        let name = match (material.name(), key) {
            (Some(name), _) => name.to_owned(),
            (None, Some(i)) => format!("material {i}"),
            (None, None) => "default".to_owned(),
        };
        let mut converted = Material {
            name,
            base_color_factor: Vec4::from(pbr.base_color_factor()),
            alpha_mode: match material.alpha_mode() {
                gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                gltf::material::AlphaMode::Mask => AlphaMode::Mask {
                    cutoff: material.alpha_cutoff().unwrap_or(0.5),
                },
                gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            },
            ..Material::default()
        };
        let mut uv_set = 0;
        if let Some(info) = pbr.base_color_texture() {
            uv_set = info.tex_coord();
            let texture = info.texture();
            let sampler = texture.sampler();
            converted.wrap_s = wrap(sampler.wrap_s());
            converted.wrap_t = wrap(sampler.wrap_t());
            converted.base_color_texture = self.image(&texture.source());
        }
        self.materials.push(converted);
        let found = (self.materials.len() as u32 - 1, uv_set);
        self.material_index.insert(key, found);
        found
    }

    /// Decode an image once; a failure becomes a warning naming the image.
    fn image(&mut self, image: &gltf::Image) -> Option<Arc<Texture>> {
        if let Some(cached) = self.images.get(&image.index()) {
            return cached.clone();
        }
        if let Some(why) = self.bad_images.get(image.index()).copied().flatten() {
            self.warnings.push(format!(
                "{}: base-colour image {} could not be loaded: {why}; using the base colour factor",
                self.path.display(),
                image.index()
            ));
            self.images.insert(image.index(), None);
            return None;
        }
        let (source, uri) = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => (resolved(self.dir, uri).display().to_string(), Some(uri)),
            _ => (format!("{}#image{}", self.path.display(), image.index()), None),
        };
        // The encoded bytes where they are at hand (a buffer view or a file), to check the
        // header's size before gltf decodes it. (Data-URI images are left to the image
        // crate's 512 MiB allocation limit.)
        let encoded: Option<Vec<u8>> = match image.source() {
            gltf::image::Source::View { view, .. } => self
                .buffers
                .get(view.buffer().index())
                .and_then(|b| b.0.get(view.offset()..view.offset() + view.length()))
                .map(<[u8]>::to_vec),
            gltf::image::Source::Uri { .. } if uri.is_some() => std::fs::read(&source).ok(),
            _ => None,
        };
        let decoded = if uri.is_some_and(|u| percent_decode(u).is_none()) {
            Err("its URI is not valid percent-encoded UTF-8".to_owned())
        } else if let Some(why) = encoded.as_deref().and_then(crate::textures::claims_too_much) {
            Err(why)
        } else {
            gltf::image::Data::from_source(image.source(), Some(self.dir), self.buffers)
                .map_err(|e| e.to_string())
                .and_then(|data| {
                    let rgba = rgba8(&data).ok_or_else(|| format!("unexpected pixel data ({:?})", data.format))?;
                    Ok(Texture::from_srgb8(data.width, data.height, &rgba, source.clone()))
                })
        };
        if uri.is_some() {
            let file = PathBuf::from(&source);
            match decoded {
                Ok(_) => self.image_files.0.push(file),
                Err(_) => self.image_files.1.push(file),
            }
        }
        let texture = match decoded {
            Ok(texture) => Some(Arc::new(texture)),
            Err(e) => {
                let named = uri.map(|u| format!(" \"{u}\"")).unwrap_or_default();
                self.warnings.push(format!(
                    "{}: base-colour image {}{named} ({source}) could not be loaded: {e}; using the base colour factor",
                    self.path.display(),
                    image.index()
                ));
                None
            }
        };
        self.images.insert(image.index(), texture.clone());
        texture
    }
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
    }
}

/// Triangles of a triangle-list, -strip or -fan index sequence, as the glTF
/// specification numbers them (§3.7.2.1). Triangle i of a strip is
/// (v_i, v_{i+1+i%2}, v_{i+2-i%2}), so every other triangle is turned round and all
/// keep the strip's orientation. Triangle i of a fan is (v_{i+1}, v_{i+2}, v_0).
pub(crate) fn assemble_triangles(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    let n = indices.len();
    match mode {
        Mode::Triangles => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| [indices[i], indices[i + 1 + i % 2], indices[i + 2 - i % 2]])
            .collect(),
        Mode::TriangleFan => (0..n.saturating_sub(2))
            .map(|i| [indices[i + 1], indices[i + 2], indices[0]])
            .collect(),
        _ => Vec::new(),
    }
}

/// The file of a buffer stored outside the glTF (`None` for the GLB blob and data URIs).
fn external_buffer(dir: &Path, buffer: &gltf::Buffer) -> Option<PathBuf> {
    match buffer.source() {
        gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => percent_decode(uri).map(|d| dir.join(d)),
        _ => None,
    }
}

/// Load every buffer. A missing external file is an `Io` error naming that file.
fn load_buffers(path: &Path, document: &gltf::Document, dir: &Path, mut blob: Option<Vec<u8>>) -> Result<Vec<gltf::buffer::Data>> {
    let malformed = |message: String| MeshError::Malformed {
        path: path.to_path_buf(),
        message,
    };
    let mut buffers = Vec::with_capacity(document.buffers().len());
    for buffer in document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            if !uri.starts_with("data:") && percent_decode(uri).is_none() {
                return Err(malformed(format!(
                    "buffer {}: URI {uri:?} is not valid percent-encoded UTF-8",
                    buffer.index()
                )));
            }
        }
        let external = external_buffer(dir, &buffer);
        let data = gltf::buffer::Data::from_source_and_blob(buffer.source(), Some(dir), &mut blob).map_err(|e| match (e, &external) {
            (gltf::Error::Io(source), Some(file)) => MeshError::Io {
                path: file.clone(),
                error: source,
            },
            (e, _) => malformed(format!("buffer {}: {e}", buffer.index())),
        })?;
        if data.len() < buffer.length() {
            return Err(malformed(format!(
                "buffer {} holds {} bytes but declares {}",
                buffer.index(),
                data.len(),
                buffer.length()
            )));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// Every buffer view must lie inside its buffer, or gltf's image reader panics.
fn check_views(document: &gltf::Document, buffers: &[gltf::buffer::Data]) -> std::result::Result<(), String> {
    for view in document.views() {
        let len = buffers.get(view.buffer().index()).map_or(0, |b| b.len());
        if view.offset().checked_add(view.length()).is_none_or(|end| end > len) {
            return Err(format!(
                "buffer view {} runs past the end of buffer {}",
                view.index(),
                view.buffer().index()
            ));
        }
    }
    Ok(())
}

/// Check what gltf's readers assume about an accessor.
fn check_accessor(accessor: &gltf::Accessor, dims: &[Dimensions], types: &[DataType]) -> std::result::Result<(), String> {
    if !dims.contains(&accessor.dimensions()) || !types.contains(&accessor.data_type()) {
        return Err(format!(
            "unsupported type {:?} of {:?}",
            accessor.dimensions(),
            accessor.data_type()
        ));
    }
    let count = accessor.count();
    if count == 0 {
        return Err("count is 0".into());
    }
    let size = accessor.size();
    let fits = |view: &gltf::buffer::View, offset: usize, count: usize, size: usize| -> std::result::Result<(), String> {
        let stride = view.stride().unwrap_or(size);
        if stride < size {
            return Err(format!(
                "buffer view {} has a stride of {stride} bytes, less than the {size}-byte element",
                view.index()
            ));
        }
        let end = stride
            .checked_mul(count - 1)
            .and_then(|s| s.checked_add(offset))
            .and_then(|s| s.checked_add(size));
        if end.is_none_or(|end| end > view.length()) {
            return Err(format!("runs past the end of buffer view {}", view.index()));
        }
        Ok(())
    };
    match (accessor.view(), accessor.sparse()) {
        (None, None) => return Err("has no buffer view (zero-filled accessors are not supported)".into()),
        (Some(view), _) => fits(&view, accessor.offset(), count, size)?,
        (None, Some(_)) => {}
    }
    if let Some(sparse) = accessor.sparse() {
        let sparse_count = sparse.count();
        if sparse_count == 0 || sparse_count > count {
            return Err(format!("sparse count {sparse_count} is not in 1..={count}"));
        }
        let indices = sparse.indices();
        fits(&indices.view(), indices.offset(), sparse_count, indices.index_type().size())?;
        let values = sparse.values();
        fits(&values.view(), values.offset(), sparse_count, size)?;
    }
    Ok(())
}

/// Percent-decode a relative URI as gltf does, or `None` where gltf's own decoding
/// would panic (the bytes are not UTF-8).
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (
            bytes[i],
            bytes.get(i + 1).copied().and_then(hex),
            bytes.get(i + 2).copied().and_then(hex),
        ) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// Expand gltf's decoded pixels to 8-bit RGBA. Grey images replicate their one channel;
/// 16-bit and float channels are rounded to 8 bits (the texture is stored in f32 later,
/// but the sRGB decoding table is 8-bit). `None` if the pixel count does not match.
fn rgba8(data: &gltf::image::Data) -> Option<Cow<'_, [u8]>> {
    use gltf::image::Format;
    let (channels, bytes_per_sample) = match data.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    let texels = data.width as usize * data.height as usize;
    if data.pixels.len() != texels * channels * bytes_per_sample {
        return None;
    }
    if channels == 4 && bytes_per_sample == 1 {
        return Some(Cow::Borrowed(&data.pixels));
    }
    // Samples are in native byte order (the image crate's `into_bytes`).
    let sample = |s: &[u8]| -> u8 {
        match *s {
            [v] => v,
            [a, b] => ((u16::from_ne_bytes([a, b]) as u32 * 255 + 32767) / 65535) as u8,
            [a, b, c, d] => {
                let v = f32::from_ne_bytes([a, b, c, d]);
                if v.is_finite() {
                    (v.clamp(0.0, 1.0) * 255.0).round() as u8
                } else {
                    0
                }
            }
            _ => 0,
        }
    };
    let mut rgba = Vec::with_capacity(texels * 4);
    for texel in data.pixels.chunks_exact(channels * bytes_per_sample) {
        let mut s = texel.chunks_exact(bytes_per_sample).map(sample);
        let mut next = || s.next().unwrap_or(255);
        let texel = match channels {
            1 => {
                let l = next();
                [l, l, l, 255]
            }
            2 => {
                let l = next();
                [l, l, l, next()]
            }
            3 => [next(), next(), next(), 255],
            _ => [next(), next(), next(), next()],
        };
        rgba.extend_from_slice(&texel);
    }
    Some(Cow::Owned(rgba))
}

/// Where a relative URI points, for messages.
fn resolved(dir: &Path, uri: &str) -> PathBuf {
    dir.join(percent_decode(uri).unwrap_or_else(|| uri.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_keep_their_orientation() {
        assert_eq!(
            assemble_triangles(Mode::TriangleStrip, &[0, 1, 2, 3, 4]),
            [[0, 1, 2], [1, 3, 2], [2, 3, 4]]
        );
        assert_eq!(assemble_triangles(Mode::TriangleFan, &[0, 1, 2, 3]), [[1, 2, 0], [2, 3, 0]]);
        assert_eq!(assemble_triangles(Mode::Triangles, &[0, 1, 2, 3, 4]), [[0, 1, 2]]);
        assert!(assemble_triangles(Mode::TriangleStrip, &[0, 1]).is_empty());
    }

    #[test]
    fn pixels_expand_to_rgba8() {
        use gltf::image::{Data, Format};
        let data = |format, pixels: Vec<u8>| Data {
            pixels,
            format,
            width: 1,
            height: 1,
        };
        let grey16 = 0x8080u16.to_ne_bytes().to_vec();
        assert_eq!(rgba8(&data(Format::R16, grey16)).as_deref(), Some(&[128, 128, 128, 255][..]));
        assert_eq!(rgba8(&data(Format::R8G8, vec![7, 9])).as_deref(), Some(&[7, 7, 7, 9][..]));
        assert_eq!(rgba8(&data(Format::R8G8B8, vec![1, 2, 3])).as_deref(), Some(&[1, 2, 3, 255][..]));
        let rgba16: Vec<u8> = [0u16, 65535, 257, 65535].iter().flat_map(|v| v.to_ne_bytes()).collect();
        assert_eq!(rgba8(&data(Format::R16G16B16A16, rgba16)).as_deref(), Some(&[0, 255, 1, 255][..]));
        assert_eq!(rgba8(&data(Format::R8G8B8, vec![1, 2])), None);
    }

    #[test]
    fn percent_decoding_matches_gltf() {
        assert_eq!(percent_decode("my%20tex.png").as_deref(), Some("my tex.png"));
        assert_eq!(percent_decode("100%.png").as_deref(), Some("100%.png"));
        assert_eq!(percent_decode("%FF.png"), None);
    }
}
