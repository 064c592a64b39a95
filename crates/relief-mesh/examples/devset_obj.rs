//! Write the development set (`relief_mesh::devset`) as files to try the command on:
//! `cargo run -p relief-mesh --example devset_obj -- DIR` writes `DIR/dev-NAME.obj` with its
//! `.mtl` and texture PNGs (the low-poly model also as the GLB it is generated as). Alpha
//! modes become `d` (blend) and a `map_d` texture (mask); OBJ has no mask cutoff, so a masked
//! material is written as a blended one with the same texture, which the importer reads as
//! blend (cut at 0.5, as the mask here is).

use std::fmt::Write as _;
use std::path::PathBuf;

use relief_mesh::{devset, AlphaMode, Texture};

fn save_png(texture: &Texture, path: &std::path::Path) {
    let bytes: Vec<u8> = texture.to_srgb8().into_iter().flatten().collect();
    image::RgbaImage::from_raw(texture.width, texture.height, bytes)
        .expect("texture size")
        .save(path)
        .expect("writing a texture");
}

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "devset".into()));
    std::fs::create_dir_all(&dir).expect("creating the output directory");
    std::fs::write(dir.join("dev-lowpoly.glb"), devset::lowpoly_glb()).expect("writing the GLB");
    for model in devset::models() {
        let m = &model.mesh;
        let (mut obj, mut mtl) = (String::new(), String::new());
        writeln!(obj, "# {}: {}\nmtllib {}.mtl", model.name, model.purpose, model.name).unwrap();
        for p in &m.positions {
            writeln!(obj, "v {} {} {}", p.x, p.y, p.z).unwrap();
        }
        for n in &m.normals {
            writeln!(obj, "vn {} {} {}", n.x, n.y, n.z).unwrap();
        }
        // OBJ's v grows upward; the mesh's UVs are in image convention.
        for t in &m.uvs {
            writeln!(obj, "vt {} {}", t.x, 1.0 - t.y).unwrap();
        }
        for (k, mat) in m.materials.iter().enumerate() {
            let c = mat.base_color_factor;
            writeln!(mtl, "newmtl m{k}\nKd {} {} {}", c.x, c.y, c.z).unwrap();
            if mat.alpha_mode != AlphaMode::Opaque {
                writeln!(
                    mtl,
                    "d {}",
                    if mat.alpha_mode == AlphaMode::Blend {
                        c.w.min(0.999)
                    } else {
                        0.999
                    }
                )
                .unwrap();
            }
            if let Some(t) = &mat.base_color_texture {
                let file = format!("{}-m{k}.png", model.name);
                save_png(t, &dir.join(&file));
                writeln!(mtl, "map_Kd {file}").unwrap();
            }
        }
        let mut current = u32::MAX;
        for (t, &mat) in m.triangles.iter().zip(&m.triangle_materials) {
            if mat != current {
                writeln!(obj, "usemtl m{mat}").unwrap();
                current = mat;
            }
            let [a, b, c] = t.map(|i| i + 1);
            writeln!(obj, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}").unwrap();
        }
        std::fs::write(dir.join(format!("{}.obj", model.name)), obj).expect("writing an OBJ");
        std::fs::write(dir.join(format!("{}.mtl", model.name)), mtl).expect("writing an MTL");
        println!("{}: {} triangles", model.name, m.triangles.len());
    }
}
