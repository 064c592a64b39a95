//! A relief object as one glTF 2.0 binary (GLB) that an engine can load: `relief export`.
//!
//! Core glTF carries what any viewer shows: one node, one mesh, and one quad per face on the
//! face's plane, with the face's colour (coverage in alpha, `MASK` at 0.5) and its normal map
//! as ordinary material textures. The vendor extension `RELIEF_relief_texture` (docs/format.md
//! "glTF export") carries what reconstructing the relief needs: the box, every face frame and
//! layer, and per face and layer the image indices of its colour, normal and 16-bit depth.
//! Only the base level is exported; an engine makes its own mips. Nothing is read from disk.

use glam::DVec3;
use serde_json::{json, Value};

use crate::{Face, ReliefObject, FORMAT_VERSION};

/// The vendor extension's name.
pub const EXTENSION: &str = "RELIEF_relief_texture";

/// Everything the GLB's binary chunk holds, with the buffer views into it.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
}

impl Bin {
    /// Append `data` 4-byte aligned as a new buffer view; returns its index.
    fn view(&mut self, data: &[u8], target: Option<u32>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bytes.extend_from_slice(data);
        self.views.push(v);
        self.views.len() - 1
    }
}

/// An image as PNG bytes.
fn png(image: impl Into<image::DynamicImage>) -> Vec<u8> {
    let mut out = Vec::new();
    image
        .into()
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .expect("PNG encoding to memory");
    out
}

/// A tangent-space normal as an 8-bit value per axis: `round((n + 1) / 2 · 255)`.
pub fn encode_normal(n: f32) -> u8 {
    ((n.clamp(-1.0, 1.0) + 1.0) * 0.5 * 255.0).round() as u8
}

/// Depth `s` in [0, 1] as a 16-bit value: `round(s · 65535)`.
pub fn encode_depth(s: f32) -> u16 {
    (s.clamp(0.0, 1.0) * 65535.0).round() as u16
}

fn v3(v: DVec3) -> [f64; 3] {
    v.to_array()
}

/// The object as GLB bytes.
pub fn to_glb(object: &ReliefObject) -> Vec<u8> {
    let mut bin = Bin::default();
    let mut images = Vec::new();
    let mut textures = Vec::new();
    let mut materials = Vec::new();
    let mut accessors = Vec::new();
    let mut primitives = Vec::new();
    let mut faces = Vec::new();
    let mut image = |bin: &mut Bin, png: Vec<u8>, name: String| -> usize {
        let view = bin.view(&png, None);
        images.push(json!({ "bufferView": view, "mimeType": "image/png", "name": name }));
        images.len() - 1
    };
    for (face, layer, tex) in object.bases() {
        let frame = object.relief_box.frame(face);
        let (w, h) = (tex.width, tex.height);
        let stem = format!(
            "{}{}",
            face.file_stem(),
            if layer == 0 { String::new() } else { format!(".layer{layer}") }
        );
        let rgba = image::RgbaImage::from_raw(w, h, tex.color.as_flattened().to_vec()).expect("texture size");
        let color = image(&mut bin, png(rgba), format!("{stem}.color"));
        let rgb: Vec<u8> = tex
            .normal_depth
            .iter()
            .flat_map(|t| [encode_normal(t[0]), encode_normal(t[1]), encode_normal(t[2])])
            .collect();
        let normal = image(
            &mut bin,
            png(image::RgbImage::from_raw(w, h, rgb).expect("texture size")),
            format!("{stem}.normal"),
        );
        let depth_values: Vec<u16> = tex.normal_depth.iter().map(|t| encode_depth(t[3])).collect();
        let depth_image = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(w, h, depth_values).expect("texture size");
        let depth = image(&mut bin, png(depth_image), format!("{stem}.depth"));
        let mut record = json!({
            "face": face.name(),
            "layer": layer,
            "width": w,
            "height": h,
            "origin": v3(frame.origin),
            "a": v3(frame.a),
            "b": v3(frame.b),
            "f": v3(frame.f),
            "normal": v3(frame.normal),
            "color": color,
            "normal_map": normal,
            "depth": depth,
        });
        if layer == 0 {
            record["primitive"] = json!(primitives.len());
            textures.push(json!({ "source": color, "sampler": 0 }));
            textures.push(json!({ "source": normal, "sampler": 0 }));
            let (tc, tn) = (textures.len() - 2, textures.len() - 1);
            materials.push(json!({
                "name": format!("relief {}", face.name()),
                "pbrMetallicRoughness": { "baseColorTexture": { "index": tc }, "metallicFactor": 0.0, "roughnessFactor": 1.0 },
                "normalTexture": { "index": tn },
                "alphaMode": "MASK",
                "alphaCutoff": 0.5,
            }));
            primitives.push(quad(&mut bin, &mut accessors, face, &frame, materials.len() - 1));
        }
        faces.push(record);
    }
    let b = &object.relief_box;
    let extension = json!({
        "asset_format_version": FORMAT_VERSION,
        "box": { "origin": v3(object.origin), "min": v3(b.min), "texel_size": b.texel_size, "texels": b.texels },
        "source": object.source,
        "bake": object.bake,
        "normal_encoding": "RGB8: tangent-space normal (x along a, y against b, z out of the face), each round((n + 1) / 2 * 255)",
        "depth_encoding": "16-bit grey: normalised depth s in [0, 1] as round(s * 65535); the point of texel (i, j) is origin + (i + 1/2) a + (j + 1/2) b + s f; coverage 0 texels hold 1",
        "faces": faces,
    });
    let doc = json!({
        "asset": { "version": "2.0", "generator": format!("relief {}", env!("CARGO_PKG_VERSION")) },
        "extensionsUsed": [EXTENSION],
        "extensions": { EXTENSION: extension },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        // The quads are in the box's local frame; the node puts it at the origin (JSON
        // doubles keep the f64, however far out).
        "nodes": [if object.origin == glam::DVec3::ZERO {
            json!({ "mesh": 0, "name": object.source.file })
        } else {
            json!({ "mesh": 0, "name": object.source.file, "translation": v3(object.origin) })
        }],
        "meshes": [{ "primitives": primitives, "name": "relief faces" }],
        "materials": materials,
        "textures": textures,
        "samplers": [{ "magFilter": 9729, "minFilter": 9729, "wrapS": 33071, "wrapT": 33071 }],
        "images": images,
        "accessors": accessors,
        "bufferViews": bin.views,
        "buffers": [{ "byteLength": bin.bytes.len() }],
    });
    glb(&serde_json::to_vec(&doc).expect("JSON serialises"), bin.bytes)
}

/// One face's quad on its plane, wound counter-clockwise seen from outside.
fn quad(bin: &mut Bin, accessors: &mut Vec<Value>, face: Face, frame: &crate::FaceFrame, material: usize) -> Value {
    let corners = [
        (0.0, 0.0),
        (frame.width as f64, 0.0),
        (frame.width as f64, frame.height as f64),
        (0.0, frame.height as f64),
    ];
    let p: Vec<[f32; 3]> = corners.iter().map(|&(u, v)| frame.point(u, v, 0.0).as_vec3().to_array()).collect();
    let uv: [[f32; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let n = frame.normal.as_vec3().to_array();
    let t = frame.a.normalize().as_vec3();
    let (lo, hi) = p.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), q| {
        (
            [lo[0].min(q[0]), lo[1].min(q[1]), lo[2].min(q[2])],
            [hi[0].max(q[0]), hi[1].max(q[1]), hi[2].max(q[2])],
        )
    });
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let mut add = |bytes: Vec<u8>, target: u32, accessor: Value| -> usize {
        let view = bin.view(&bytes, Some(target));
        let mut a = accessor;
        a["bufferView"] = json!(view);
        accessors.push(a);
        accessors.len() - 1
    };
    let pos = add(
        f32s(p.as_flattened()),
        34962,
        json!({ "componentType": 5126, "count": 4, "type": "VEC3", "min": lo, "max": hi }),
    );
    let nor = add(
        f32s(&[n; 4].concat()),
        34962,
        json!({ "componentType": 5126, "count": 4, "type": "VEC3" }),
    );
    let tan = add(
        f32s(&[[t.x, t.y, t.z, 1.0]; 4].concat()),
        34962,
        json!({ "componentType": 5126, "count": 4, "type": "VEC4" }),
    );
    let tex = add(
        f32s(uv.as_flattened()),
        34962,
        json!({ "componentType": 5126, "count": 4, "type": "VEC2" }),
    );
    let indices: [u16; 6] = [0, 3, 2, 0, 2, 1];
    let idx = add(
        indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
        34963,
        json!({ "componentType": 5123, "count": 6, "type": "SCALAR" }),
    );
    json!({
        "attributes": { "POSITION": pos, "NORMAL": nor, "TANGENT": tan, "TEXCOORD_0": tex },
        "indices": idx,
        "material": material,
        "extras": { "face": face.name() },
    })
}

/// The GLB container (glTF 2.0 §4.4) with a binary chunk: [`glb_container`] with `bin`.
pub fn glb(json: &[u8], bin: Vec<u8>) -> Vec<u8> {
    glb_container(json, Some(&bin))
}

/// The GLB container (glTF 2.0 §4.4): header, JSON chunk (space-padded), and the binary
/// chunk (zero-padded) when `bin` is given, each length as the spec says.
pub fn glb_container(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let pad = |n: usize| n.next_multiple_of(4);
    let (json_len, bin_len) = (pad(json.len()), bin.map(|b| pad(b.len())));
    let total = 12 + 8 + json_len + bin_len.map_or(0, |n| 8 + n);
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.resize(20 + json_len, b' ');
    if let (Some(b), Some(n)) = (bin, bin_len) {
        out.extend_from_slice(&(n as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(b);
        out.resize(total, 0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodings_round_trip_within_their_steps() {
        for k in 0..=1000 {
            let s = k as f32 / 1000.0;
            assert!((encode_depth(s) as f32 / 65535.0 - s).abs() <= 0.5 / 65535.0 + 1e-7);
            let n = 2.0 * s - 1.0;
            assert!((encode_normal(n) as f32 / 255.0 * 2.0 - 1.0 - n).abs() <= 1.0 / 255.0 + 1e-6);
        }
        assert_eq!(encode_depth(2.0), 65535);
        assert_eq!(encode_normal(-3.0), 0);
    }
}
