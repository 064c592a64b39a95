//! Models far from the file's origin: positions are read in f64 and re-centred on a local
//! origin before they become f32, so detail far below f32's spacing at that distance
//! survives (at 10⁷, f32 steps by 1 unit).

use glam::DVec3;

use crate::common::{load_ok, write, Gltf};

/// A small tetrahedron's corners (detail of 10⁻³ units) around `at`.
fn corners(at: DVec3) -> [DVec3; 4] {
    [
        at,
        at + DVec3::new(1e-3, 0.0, 0.0),
        at + DVec3::new(0.0, 1e-3, 0.0),
        at + DVec3::new(0.0, 0.0, 1e-3),
    ]
}

/// Every vertex of the imported mesh, in the file's coordinates (origin + local, in f64).
fn file_positions(mesh: &relief_mesh::Mesh) -> Vec<DVec3> {
    mesh.positions.iter().map(|p| mesh.origin + p.as_dvec3()).collect()
}

#[test]
fn obj_positions_ten_million_units_out_keep_their_detail() {
    let dir = tempfile::tempdir().unwrap();
    for at in [DVec3::new(1e7 + 0.123, -5e6 + 0.377, 2e7 - 0.9), DVec3::new(-3e6, 1e7, 0.25)] {
        let c = corners(at);
        let mut text = String::new();
        for p in &c {
            text += &format!("v {:.6} {:.6} {:.6}\n", p.x, p.y, p.z);
        }
        text += "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
        let (mesh, report) = load_ok(&write(dir.path(), "far.obj", &text));
        assert_eq!(report.degenerate_dropped, 0, "f32 positions at 1e7 would collapse these triangles");
        // Re-centred: the origin is near the model and the local positions are small.
        assert!((mesh.origin - at).length() < 1e-2, "origin {}", mesh.origin);
        for p in file_positions(&mesh) {
            let nearest = c.iter().map(|q| (p - *q).length()).fold(f64::INFINITY, f64::min);
            // f32 relative to a 10⁻³ model: about 10⁻¹⁰ units, not f32's 1 unit at 10⁷.
            assert!(nearest < 1e-8, "{p} is {nearest} from the nearest corner");
        }
    }
}

#[test]
fn a_model_near_its_origin_keeps_the_file_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 3 2 1\nf 1 2 3\nf 2 4 3\n";
    let (mesh, _) = load_ok(&write(dir.path(), "near.obj", text));
    assert_eq!(mesh.origin, DVec3::ZERO);
    assert_eq!(mesh.positions[3], glam::Vec3::new(3.0, 2.0, 1.0));
}

#[test]
fn gltf_node_translations_are_composed_in_f64() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Gltf::default();
    f.vec3(&[[0.0, 0.0, 0.0], [0.001, 0.0, 0.0], [0.0, 0.001, 0.0]]);
    // A parent 10⁷ units out and a child 0.3 units further: gltf's f32 would give the
    // parent 10000000 and the child 10000000.25 or so.
    let rest = r#"{"scene":0,"scenes":[{"nodes":[0]}],
        "nodes":[{"translation":[10000000.125,-20000000.5,5000000.3],"children":[1]},
                 {"translation":[0.3,0.0,0.0],"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
    let (mesh, _) = load_ok(&f.write(dir.path(), "far.gltf", rest));
    let at = DVec3::new(10000000.425, -20000000.5, 5000000.3);
    let want = [at, at + DVec3::new(0.001, 0.0, 0.0), at + DVec3::new(0.0, 0.001, 0.0)];
    let got = file_positions(&mesh);
    for (g, w) in got.iter().zip(want) {
        assert!((*g - w).length() < 1e-6, "{g} vs {w}");
    }
}
