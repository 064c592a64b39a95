//! Small files written into a temporary directory: OBJ text, PNGs, and glTF JSON whose
//! binary data is built accessor by accessor.

use std::path::{Path, PathBuf};

use gltf::json::Value;
use relief_mesh::{load, ImportReport, LoadOptions, Mesh};

pub fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&path, contents).unwrap();
    path
}

pub fn load_ok(path: &Path) -> (Mesh, ImportReport) {
    load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

pub fn load_err(path: &Path) -> String {
    match load(path, &LoadOptions::default()) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e) => e.to_string(),
    }
}

/// PNG bytes of a `w`×`h` image of one colour.
pub fn png(w: u32, h: u32, rgba: [u8; 4]) -> Vec<u8> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    image::RgbaImage::from_pixel(w, h, image::Rgba(rgba))
        .write_to(&mut bytes, image::ImageFormat::Png)
        .unwrap();
    bytes.into_inner()
}

pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Builds a glTF's buffer, buffer views and accessors. Accessor indices are handed
/// out in call order, starting at 0; tests write the rest of the JSON by hand.
#[derive(Default)]
pub struct Gltf {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Gltf {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json(&format!(
            r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#,
            self.bin.len(),
            bytes.len()
        )));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn accessor(&mut self, bytes: &[u8], component: u32, count: usize, ty: &str, extra: &str) -> usize {
        let view = self.view(bytes);
        self.accessors.push(json(&format!(
            r#"{{"bufferView":{view},"componentType":{component},"count":{count},"type":"{ty}"{extra}}}"#
        )));
        self.accessors.len() - 1
    }

    /// A float VEC3 accessor with the min/max glTF requires for POSITION.
    pub fn vec3(&mut self, data: &[[f32; 3]]) -> usize {
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for v in data {
            for i in 0..3 {
                lo[i] = lo[i].min(v[i]);
                hi[i] = hi[i].max(v[i]);
            }
        }
        let bytes: Vec<u8> = data.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        // NaN makes min/max meaningless (and JSON has no NaN); gltf only needs them present.
        let fmt = |v: [f32; 3]| {
            format!(
                "[{}]",
                v.map(|x| if x.is_finite() { x } else { 0.0 }).map(|x| x.to_string()).join(",")
            )
        };
        self.accessor(
            &bytes,
            5126,
            data.len(),
            "VEC3",
            &format!(r#","min":{},"max":{}"#, fmt(lo), fmt(hi)),
        )
    }

    pub fn vec2(&mut self, data: &[[f32; 2]]) -> usize {
        let bytes: Vec<u8> = data.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        self.accessor(&bytes, 5126, data.len(), "VEC2", "")
    }

    /// Normalised unsigned-byte RGBA.
    pub fn rgba_u8(&mut self, data: &[[u8; 4]]) -> usize {
        self.accessor(data.as_flattened(), 5121, data.len(), "VEC4", r#","normalized":true"#)
    }

    pub fn indices_u16(&mut self, data: &[u16]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        self.accessor(&bytes, 5123, data.len(), "SCALAR", "")
    }

    pub fn indices_u32(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        self.accessor(&bytes, 5125, data.len(), "SCALAR", "")
    }

    /// A buffer view holding an image, for `"images":[{"bufferView":N,"mimeType":...}]`.
    pub fn image_view(&mut self, bytes: &[u8]) -> usize {
        self.view(bytes)
    }

    /// The complete glTF JSON: `rest` (meshes, nodes, scenes, materials, ...) plus the
    /// asset, accessors, views and one buffer with the given `uri`.
    fn document(&self, rest: &str, uri: &str) -> String {
        let mut root = json(rest);
        root["asset"] = json(r#"{"version":"2.0"}"#);
        root["buffers"] = json(&format!(r#"[{{"byteLength":{},"uri":"{uri}"}}]"#, self.bin.len()));
        root["bufferViews"] = Value::Array(self.views.clone());
        root["accessors"] = Value::Array(self.accessors.clone());
        gltf::json::serialize::to_string(&root).unwrap()
    }

    /// Write `name` with the buffer embedded as a base64 data URI.
    pub fn write(&self, dir: &Path, name: &str, rest: &str) -> PathBuf {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        write(dir, name, self.document(rest, &uri))
    }

    /// Write `name` and the buffer beside it as `bin_name`.
    pub fn write_external(&self, dir: &Path, name: &str, bin_name: &str, rest: &str) -> PathBuf {
        write(dir, bin_name, &self.bin);
        write(dir, name, self.document(rest, bin_name))
    }
}

pub fn json(text: &str) -> Value {
    gltf::json::deserialize::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// The unit geometric normal of triangle `t`, from its winding.
pub fn geometric_normal(mesh: &Mesh, t: usize) -> glam::Vec3 {
    let [a, b, c] = mesh.triangles[t].map(|i| mesh.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

pub fn close(a: glam::Vec3, b: glam::Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn base64_matches_the_rfc_examples() {
    assert_eq!(base64(b""), "");
    assert_eq!(base64(b"f"), "Zg==");
    assert_eq!(base64(b"fo"), "Zm8=");
    assert_eq!(base64(b"foo"), "Zm9v");
    assert_eq!(base64(b"foobar"), "Zm9vYmFy");
}
