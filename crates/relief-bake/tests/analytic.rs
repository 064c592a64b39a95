//! The baker against analytic shapes generated here: every covered texel, turned back into
//! a 3D point with the face frame, must lie on the analytic surface within half a texel plus
//! the tessellation error, with the analytic normal, and coverage must match where the
//! analytic ray hits.

mod common;

use std::f64::consts::PI;

use glam::{DVec3, Vec2, Vec3, Vec4};
use relief_bake::{bake, BakeOptions};
use relief_core::{Face, FaceFrame, ReliefObject, ReliefTexture};
use relief_mesh::{shapes, Material, Mesh, Texture, Wrap};

use common::source;

fn run(mesh: &Mesh, resolution: u32, samples: u32) -> ReliefObject {
    let options = BakeOptions {
        resolution,
        samples,
        ..BakeOptions::default()
    };
    bake(mesh, source(), &options, &|_| {}).unwrap().0
}

fn sphere(centre: DVec3, r: f64, nu: usize, nv: usize) -> Mesh {
    shapes::sphere(centre, r, nu, nv, Material::default())
}

fn torus(big_r: f64, r: f64, nu: usize, nv: usize) -> Mesh {
    shapes::torus(big_r, r, nu, nv, Material::default())
}

fn cuboid(lo: DVec3, hi: DVec3) -> Mesh {
    shapes::cuboid(lo, hi, Material::default())
}

/// Per covered texel: the reconstructed point and object-space normal.
fn covered(frame: &FaceFrame, tex: &ReliefTexture, full_only: bool) -> Vec<(u32, u32, DVec3, DVec3)> {
    let mut out = Vec::new();
    for y in 0..tex.height {
        for x in 0..tex.width {
            let i = tex.index(x, y);
            let cov = tex.color[i][3];
            if cov == 0 || (full_only && cov < 255) {
                continue;
            }
            let nd = tex.normal_depth[i];
            let p = frame.point(x as f64 + 0.5, y as f64 + 0.5, nd[3] as f64);
            let n = frame.from_tangent(DVec3::new(nd[0] as f64, nd[1] as f64, nd[2] as f64));
            out.push((x, y, p, n));
        }
    }
    out
}

fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn sphere_depth_and_normals_match_the_analytic_sphere() {
    let (c, r) = (DVec3::new(0.3, -0.2, 0.1), 1.0);
    let (nu, nv) = (512, 256);
    let mesh = sphere(c, r, nu, nv);
    let res = 512;
    let obj = run(&mesh, res, 2);
    let texel = obj.relief_box.texel_size;
    // Tessellation error: the sagitta of the finest grid edge, r(1 − cos(π/nv)).
    let tess = r * (1.0 - (PI / nv as f64).cos());
    for (&face, tex) in &obj.faces {
        let frame = obj.frame(face);
        let mut sum_err = 0.0;
        let mut count = 0;
        let mut worst_normal: f64 = 0.0;
        for (x, y, p, n) in covered(&frame, tex, true) {
            // Depth error along the ray, in texels: where the analytic sphere is hit by the
            // ray through the texel centre, against the baked depth.
            let o = frame.point(x as f64 + 0.5, y as f64 + 0.5, 0.0);
            let d = -frame.normal;
            let oc = o - c;
            let bq = oc.dot(d);
            let disc = bq * bq - (oc.length_squared() - r * r);
            let analytic_n = (p - c).normalize();
            // Away from silhouettes (normal within 60° of the face normal) the texel centre's
            // ray hits the sphere, and depth along it is well defined.
            if disc <= 0.0 || analytic_n.dot(frame.normal) < 0.5 {
                continue;
            }
            let t = -bq - disc.sqrt();
            let t_baked = (p - o).dot(d);
            let err = (t_baked - t).abs() / texel;
            // Each texel: half a texel of sub-sample spread plus tessellation.
            assert!(err <= 0.5 + tess / texel, "{face} texel ({x},{y}): depth off by {err} texels");
            sum_err += err;
            count += 1;
            worst_normal = worst_normal.max(angle_deg(n, analytic_n));
        }
        let mean = sum_err / count as f64;
        eprintln!("sphere {face}: {count} texels, mean depth error {mean:.4} texel, worst normal error {worst_normal:.3}°");
        assert!(count > 1000, "{face}: only {count} texels checked");
        assert!(mean < 0.1, "{face}: mean depth error {mean} texels");
        assert!(worst_normal < 1.0, "{face}: normal error {worst_normal}°");
        // Coverage of the face: the sphere's disc, π r² over the face area.
        let area = frame.width as f64 * frame.height as f64 * texel * texel;
        let expected = PI * r * r / area;
        assert!(
            (tex.coverage() - expected).abs() < 0.01,
            "{face}: coverage {} vs {expected}",
            tex.coverage()
        );
    }
}

#[test]
fn cube_and_off_centre_box_bake_flat_faces_at_the_padding_depth() {
    for (lo, hi) in [
        (DVec3::splat(-1.0), DVec3::splat(1.0)),
        (DVec3::new(2.0, -1.0, 10.0), DVec3::new(5.0, 0.0, 10.5)),
    ] {
        let obj = run(&cuboid(lo, hi), 64, 2);
        for (&face, tex) in &obj.faces {
            let frame = obj.frame(face);
            // Fully covered texels only: a partly covered edge texel's centre is off the
            // surface, and sub-samples exactly on an edge may graze the side faces.
            let pts = covered(&frame, tex, true);
            assert!(!pts.is_empty());
            for (x, y, p, n) in pts {
                // Surfaces lie half a texel (or more, after rounding to whole texels) inside
                // the face plane; reconstructed points lie on the box face.
                let plane = if face.is_positive() { hi[face.axis()] } else { lo[face.axis()] };
                assert!((p[face.axis()] - plane).abs() < 1e-4, "{face} ({x},{y}): {p:?}");
                assert!(angle_deg(n, frame.normal) < 1e-3, "{face}: normal {n:?}");
            }
            // Every texel whose footprint lies inside the box's face is fully covered.
            let (lo_u, lo_v, _) = frame.locate(project_lo(&frame, lo, hi));
            let (hi_u, hi_v, _) = frame.locate(project_hi(&frame, lo, hi));
            let (u0, u1) = (lo_u.min(hi_u).ceil() as u32, lo_u.max(hi_u).floor() as u32);
            let (v0, v1) = (lo_v.min(hi_v).ceil() as u32, lo_v.max(hi_v).floor() as u32);
            for y in v0..v1 {
                for x in u0..u1 {
                    assert_eq!(tex.color[tex.index(x, y)][3], 255, "{face} ({x},{y}) not covered");
                }
            }
        }
    }
}

fn project_lo(frame: &FaceFrame, lo: DVec3, _hi: DVec3) -> DVec3 {
    let mut p = lo;
    p[frame.face.axis()] = frame.origin[frame.face.axis()];
    p
}

fn project_hi(frame: &FaceFrame, _lo: DVec3, hi: DVec3) -> DVec3 {
    let mut p = hi;
    p[frame.face.axis()] = frame.origin[frame.face.axis()];
    p
}

#[test]
fn torus_points_lie_on_the_torus() {
    let (big_r, r) = (1.0, 0.35);
    let (nu, nv) = (256, 128);
    let obj = run(&torus(big_r, r, nu, nv), 128, 2);
    let texel = obj.relief_box.texel_size;
    let tess = (big_r + r) * (1.0 - (PI / nu as f64).cos()) + r * (1.0 - (PI / nv as f64).cos());
    for (&face, tex) in &obj.faces {
        let frame = obj.frame(face);
        let mut checked = 0;
        for (x, y, p, n) in covered(&frame, tex, true) {
            let q = (p.x * p.x + p.z * p.z).sqrt() - big_r;
            let dist = (q * q + p.y * p.y).sqrt() - r;
            // Distance to the surface is at most the depth error along the ray.
            assert!(
                dist.abs() <= 0.5 * texel + tess,
                "{face} ({x},{y}): {dist} from the torus ({} texels)",
                dist / texel
            );
            // Where the surface faces the ray steeply enough, the normal is the analytic one.
            let ring = DVec3::new(p.x, 0.0, p.z).normalize() * big_r;
            let analytic = (p - ring).normalize();
            if analytic.dot(frame.normal) > 0.5 {
                assert!(
                    angle_deg(n, analytic) < 2.0,
                    "{face} ({x},{y}): normal off by {}°",
                    angle_deg(n, analytic)
                );
                checked += 1;
            }
        }
        assert!(checked > 100, "{face}: {checked}");
    }
    // The hole of the torus is empty seen from ±y.
    let tex = &obj.faces[&Face::PosY];
    let frame = obj.frame(Face::PosY);
    let (u, v, _) = frame.locate(DVec3::new(0.0, 0.0, 0.0));
    assert_eq!(tex.color[tex.index(u as u32, v as u32)][3], 0);
}

fn quad(z: f32, material: Material) -> Mesh {
    Mesh {
        origin: glam::DVec3::ZERO,
        positions: vec![
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(-1.0, 1.0, z),
        ],
        normals: vec![Vec3::Z; 4],
        // Image convention: uv (0, 0) is the texture's top-left, at the quad's top-left (−1, +1).
        uvs: vec![Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)],
        colors: vec![Vec4::ONE; 4],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        triangle_materials: vec![0, 0],
        materials: vec![material],
    }
}

#[test]
fn open_flat_quad_is_seen_from_both_sides_in_a_zero_thickness_box() {
    let obj = run(&quad(0.25, Material::default()), 32, 2);
    // The flat axis gets a box one texel thick.
    assert_eq!(obj.relief_box.texels[2], 1);
    for face in [Face::PosZ, Face::NegZ] {
        let tex = &obj.faces[&face];
        let frame = obj.frame(face);
        let pts = covered(&frame, tex, true);
        assert!(pts.len() as f64 > 0.8 * tex.len() as f64, "{face}: {} covered", pts.len());
        for (_, _, p, n) in pts {
            assert!((p.z - 0.25).abs() < 1e-5);
            // Turned to face the ray: tangent-space +z on both sides.
            assert!(angle_deg(n, frame.normal) < 1e-3, "{face}: {n:?}");
        }
        // Depth is half the box's thickness: the quad sits mid-box.
        let nd = tex.normal_depth[tex.index(tex.width / 2, tex.height / 2)];
        assert!((nd[3] - 0.5).abs() < 1e-5, "{face}: depth {}", nd[3]);
    }
    // Seen edge-on from the sides, nothing is hit.
    for face in [Face::PosX, Face::NegX, Face::PosY, Face::NegY] {
        assert_eq!(obj.faces[&face].coverage(), 0.0, "{face}");
    }
}

/// Bilinear sample with texel centres at (i + 0.5)/n and clamped edges: written out here
/// independently of the mesh crate's sampler.
fn expected_bilinear(tex: &[[f32; 4]], n: usize, u: f64, v: f64) -> [f32; 4] {
    let x = (u * n as f64 - 0.5).clamp(0.0, n as f64 - 1.0);
    let y = (v * n as f64 - 0.5).clamp(0.0, n as f64 - 1.0);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(n - 1), (y0 + 1).min(n - 1));
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let mut out = [0.0; 4];
    for c in 0..4 {
        let top = tex[y0 * n + x0][c] * (1.0 - fx) + tex[y0 * n + x1][c] * fx;
        let bot = tex[y1 * n + x0][c] * (1.0 - fx) + tex[y1 * n + x1][c] * fx;
        out[c] = top * (1.0 - fy) + bot * fy;
    }
    out
}

#[test]
fn textured_quad_reads_back_texel_by_texel() {
    let n = 4;
    // sRGB texels: a red top-left corner, so orientation errors show.
    let mut srgb = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let px: [u8; 4] = if (x, y) == (0, 0) {
                [255, 0, 0, 255]
            } else {
                [(x * 60) as u8, (y * 60) as u8, 128, 255]
            };
            srgb.extend(px);
        }
    }
    let texture = Texture::from_srgb8(n as u32, n as u32, &srgb, "test");
    let linear: Vec<[f32; 4]> = texture.texels.iter().map(|t| t.to_array()).collect();
    let material = Material {
        base_color_texture: Some(std::sync::Arc::new(texture)),
        wrap_s: Wrap::ClampToEdge,
        wrap_t: Wrap::ClampToEdge,
        ..Material::default()
    };
    let obj = run(&quad(0.0, material), 32, 2);
    let tex = &obj.faces[&Face::PosZ];
    let frame = obj.frame(Face::PosZ);
    let mut checked = 0;
    for y in 0..tex.height {
        for x in 0..tex.width {
            let i = tex.index(x, y);
            if tex.color[i][3] != 255 {
                continue;
            }
            let mut sum = [0.0f32; 4];
            for (du, dv) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                let p = frame.point(x as f64 + du, y as f64 + dv, 0.0);
                // The quad maps x ∈ [−1, 1] to u ∈ [0, 1] and y ∈ [1, −1] to v ∈ [0, 1].
                let s = expected_bilinear(&linear, n, (p.x + 1.0) / 2.0, (1.0 - p.y) / 2.0);
                for c in 0..4 {
                    sum[c] += s[c] / 4.0;
                }
            }
            for (c, &sum) in sum.iter().enumerate().take(3) {
                let want = relief_mesh::linear_to_srgb(sum) as i32;
                let got = tex.color[i][c] as i32;
                assert!((want - got).abs() <= 1, "texel ({x},{y}) channel {c}: {got} vs {want}");
            }
            checked += 1;
        }
    }
    assert!(checked > 500);
    // Seen from +z the red corner is at the top-left of the image.
    let tl = tex.color[tex.index(1, 1)];
    assert!(tl[0] > 200 && tl[1] < 60, "{tl:?}");
    // Seen from −z (from behind) it is at the top-right.
    let back = &obj.faces[&Face::NegZ];
    let tr = back.color[back.index(back.width - 2, 1)];
    assert!(tr[0] > 200 && tr[1] < 60, "{tr:?}");
}

#[test]
fn output_is_identical_for_one_and_two_threads() {
    let mesh = torus(1.0, 0.4, 64, 32);
    let bake_with = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        // Several 64×64 EXR tiles per face, so that the order the compression threads
        // finish in could show in the file if the writer let it.
        pool.install(|| run(&mesh, 160, 2))
    };
    let one = bake_with(1);
    let two = bake_with(2);
    assert_eq!(one, two);
    let dir = tempfile::tempdir().unwrap();
    for (name, obj) in [("one.relief", &one), ("two.relief", &two)] {
        relief_core::write_asset(&dir.path().join(name), obj, Default::default()).unwrap();
    }
    assert!(!one.layers.is_empty(), "the torus has second layers");
    for face in Face::ALL {
        for suffix in ["color.png", "normal_depth.exr", "layer1.color.png", "layer1.normal_depth.exr"] {
            let f = format!("{}.{suffix}", face.file_stem());
            if suffix.starts_with("layer1") && one.layer_count(face) < 2 {
                continue;
            }
            let a = std::fs::read(dir.path().join("one.relief").join(&f)).unwrap();
            let b = std::fs::read(dir.path().join("two.relief").join(&f)).unwrap();
            assert!(a == b, "{f} differs between thread counts");
        }
    }
}

#[test]
fn nested_surfaces_keep_the_nearest_cluster() {
    // Two parallel quads 10 texels apart, the near one covering only the left half of a
    // texel column: texels on its edge must take the near depth, not a mean.
    let mut mesh = quad(0.0, Material::default());
    let near = quad(1.0, Material::default());
    let base = mesh.positions.len() as u32;
    mesh.positions
        .extend(near.positions.iter().map(|p| Vec3::new(p.x.min(0.0), p.y, p.z)));
    mesh.normals.extend(near.normals);
    mesh.uvs.extend(near.uvs);
    mesh.colors.extend(near.colors);
    mesh.triangles.extend(near.triangles.iter().map(|t| t.map(|i| i + base)));
    mesh.triangle_materials.extend([0, 0]);
    let obj = run(&mesh, 20, 4);
    let tex = &obj.faces[&Face::PosZ];
    let frame = obj.frame(Face::PosZ);
    for (_, _, p, _) in covered(&frame, tex, false) {
        assert!(
            (p.z - 1.0).abs() < 1e-4 || p.z.abs() < 1e-4,
            "depth averaged across surfaces: z = {}",
            p.z
        );
    }
}

#[test]
fn options_out_of_range_are_refused_with_the_figure() {
    let mesh = cuboid(DVec3::ZERO, DVec3::ONE);
    let bad = |o: BakeOptions| bake(&mesh, source(), &o, &|_| {}).unwrap_err().to_string();
    assert!(bad(BakeOptions {
        resolution: 0,
        ..Default::default()
    })
    .contains("resolution"));
    assert!(bad(BakeOptions {
        samples: 0,
        ..Default::default()
    })
    .contains("sample count"));
    let msg = bad(BakeOptions {
        resolution: 100_000,
        ..Default::default()
    });
    assert!(msg.contains("GiB") && msg.contains("memory cap"), "{msg}");
    let msg = bad(BakeOptions {
        samples: 100,
        ..Default::default()
    });
    assert!(msg.contains("10000 samples per texel"), "{msg}");
    assert!(bad(BakeOptions {
        faces: vec![],
        ..Default::default()
    })
    .contains("no faces"));
    let empty = Mesh {
        materials: vec![Material::default()],
        ..Default::default()
    };
    assert!(bake(&empty, source(), &BakeOptions::default(), &|_| {})
        .unwrap_err()
        .to_string()
        .contains("no triangles"));
}

#[test]
fn only_requested_faces_are_baked() {
    let options = BakeOptions {
        resolution: 16,
        faces: vec![Face::NegY, Face::PosX, Face::PosX],
        ..Default::default()
    };
    let (obj, report) = bake(&cuboid(DVec3::ZERO, DVec3::ONE), source(), &options, &|_| {}).unwrap();
    assert_eq!(obj.faces.keys().copied().collect::<Vec<_>>(), vec![Face::PosX, Face::NegY]);
    assert_eq!(report.rays, obj.faces.values().map(|t| t.len() as u64 * 4).sum::<u64>());
}

/// Second layers: a small cube behind a large one along x, hidden from +x by it. Under the
/// large cube, the +x face's second layer holds the small cube's +x side; under the small
/// cube, the −x face's holds the large cube's −x side (and, around it, seam texels that copy
/// the same side from the first layer). The faces along y and z see through one cube only:
/// no second layer. A single cube, or a one-layer bake, has none at all.
#[test]
fn second_layers_hold_the_surface_behind_the_first() {
    let mut mesh = cuboid(DVec3::new(0.4, -0.5, -0.5), DVec3::new(1.0, 0.5, 0.5));
    mesh.append(cuboid(DVec3::new(-1.0, -0.3, -0.3), DVec3::new(-0.4, 0.3, 0.3)));
    let res = 64;
    let obj = run(&mesh, res, 2);
    assert_eq!(obj.bake.layers, relief_bake::AUTO_LAYERS);
    let keys: Vec<Face> = obj.layers.keys().copied().collect();
    assert_eq!(keys, vec![Face::PosX, Face::NegX], "second layers only along x");
    let texel = obj.relief_box.texel_size;
    for (face, x_behind) in [(Face::PosX, -0.4), (Face::NegX, 0.4)] {
        let frame = obj.frame(face);
        assert_eq!(obj.layer_count(face), 2, "{face}: one layer behind the first, no more");
        let tex = &obj.layers[&face][0];
        let (mut inside, mut found) = (0, 0);
        for y in 0..tex.height {
            for x in 0..tex.width {
                let i = (y * tex.width + x) as usize;
                let centre = frame.point(x as f64 + 0.5, y as f64 + 0.5, 0.0);
                let r = centre.y.abs().max(centre.z.abs());
                let covered = tex.color[i][3] > 0;
                if r < 0.3 - texel {
                    inside += 1;
                    found += covered as u32;
                }
                if face == Face::PosX && r > 0.3 + texel {
                    assert!(!covered, "{face} texel ({x}, {y}) covered beside the hidden cube");
                }
                if covered {
                    let nd = tex.normal_depth[i];
                    let p = frame.point(x as f64 + 0.5, y as f64 + 0.5, nd[3] as f64);
                    assert!(
                        (p.x - x_behind).abs() <= 0.5 * texel + 1e-6,
                        "{face} texel ({x}, {y}): second layer at x = {}, expected {x_behind}",
                        p.x
                    );
                    assert!(nd[2] > 0.999, "{face} texel ({x}, {y}): normal {nd:?} does not face the face");
                }
            }
        }
        assert!(
            inside > 200 && found == inside,
            "{face}: {found} of {inside} texels behind the first cube"
        );
    }
    // One cube: its far sides face away, and nothing lies beyond them.
    let single = run(&cuboid(DVec3::splat(-0.5), DVec3::splat(0.5)), 32, 2);
    assert!(single.layers.is_empty());
    // Wound the other way throughout (as some exporters write): the same layers, not the
    // far sides of every part.
    let flip = |m: &Mesh| {
        let mut m = m.clone();
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
        m
    };
    let inverted = run(&flip(&mesh), res, 2);
    assert_eq!(inverted.layers.keys().collect::<Vec<_>>(), obj.layers.keys().collect::<Vec<_>>());
    for (face, tex) in &obj.layers {
        let (a, b) = (tex[0].coverage(), inverted.layers[face][0].coverage());
        assert!((a - b).abs() < 1e-9, "{face}: second-layer coverage {a} outward, {b} inverted");
    }
    assert!(run(&flip(&cuboid(DVec3::splat(-0.5), DVec3::splat(0.5))), 32, 2).layers.is_empty());
    let options = BakeOptions {
        resolution: 32,
        samples: 2,
        layers: 1,
        ..BakeOptions::default()
    };
    let one = bake(&mesh, source(), &options, &|_| {}).unwrap().0;
    assert!(one.layers.is_empty() && one.bake.layers == 1);
    assert_eq!(one.faces, run_with_layers_1_reference(&mesh));
    for layers in [0, 9] {
        let bad = BakeOptions { layers, ..options.clone() };
        let err = bake(&mesh, source(), &bad, &|_| {}).unwrap_err();
        assert!(matches!(err, relief_bake::BakeError::Layers { layers: l } if l == layers), "{err}");
        assert!(err.to_string().contains("layer count"), "{err}");
    }
}

/// Open sheets have no inside: every sheet a ray passes is a layer of its own. Four
/// parallel quads along z (the farthest a small square), seen from +z: three layers behind
/// the first, each at its quad's depth. Auto layers drop the last, which covers under 0.1 %
/// of the face; a fixed count keeps it; a one-sided reading of the quads (entering, never
/// leaving) would find none.
#[test]
fn every_open_sheet_a_ray_passes_is_a_layer() {
    let mut mesh = quad(0.6, Material::default());
    for z in [0.2, -0.2] {
        mesh.append(quad(z, Material::default()));
    }
    let mut small = quad(-0.6, Material::default());
    for p in &mut small.positions {
        p.x *= 0.02;
        p.y *= 0.02;
    }
    mesh.append(small);
    let bake_layers = |layers: u32, layer_min_fraction: f64| {
        let options = BakeOptions {
            resolution: 128,
            samples: 2,
            layers,
            layer_min_fraction,
            ..BakeOptions::default()
        };
        bake(&mesh, source(), &options, &|_| {}).unwrap().0
    };
    let fixed = bake_layers(4, 0.0);
    assert_eq!(fixed.layer_count(Face::PosZ), 4);
    let frame = fixed.frame(Face::PosZ);
    for (k, z) in [0.2, -0.2, -0.6].into_iter().enumerate() {
        let tex = &fixed.layers[&Face::PosZ][k];
        let (cx, cy) = (frame.width / 2, frame.height / 2);
        let i = tex.index(cx, cy);
        assert!(tex.color[i][3] == 255, "layer {} empty at the centre", k + 1);
        let p = frame.point(cx as f64 + 0.5, cy as f64 + 0.5, tex.normal_depth[i][3] as f64);
        assert!((p.z - z).abs() < 1e-3, "layer {} at z = {}, expected {z}", k + 1, p.z);
    }
    let auto = bake_layers(relief_bake::AUTO_LAYERS, relief_bake::AUTO_LAYER_MIN_FRACTION);
    assert_eq!(auto.layer_count(Face::PosZ), 3, "auto keeps the layers over 0.1 % of the face");
    assert_eq!(auto.layers[&Face::PosZ][..], fixed.layers[&Face::PosZ][..2]);
    assert_eq!(bake_layers(2, 0.0).layer_count(Face::PosZ), 2);
}

/// The first layers do not depend on whether second layers are baked.
fn run_with_layers_1_reference(mesh: &Mesh) -> std::collections::BTreeMap<Face, ReliefTexture> {
    let options = BakeOptions {
        resolution: 32,
        samples: 2,
        ..BakeOptions::default()
    };
    bake(mesh, source(), &options, &|_| {}).unwrap().0.faces
}
