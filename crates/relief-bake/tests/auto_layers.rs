//! `--layers auto` beyond the fourth layer: thin parts stacked along an axis keep every
//! layer they need; surface no eye outside can see is not kept (relief-bake's
//! `layer_choice`).

mod common;

use glam::DVec3;
use relief_bake::{bake, BakeOptions, AUTO_LAYERS, AUTO_LAYER_MIN_FRACTION};
use relief_core::{Face, ReliefObject};
use relief_mesh::{devset, shapes, Material, Mesh};

fn bake_with(mesh: &Mesh, layers: u32, layer_min_fraction: f64) -> ReliefObject {
    let options = BakeOptions {
        resolution: 96,
        samples: 2,
        layers,
        layer_min_fraction,
        ..BakeOptions::default()
    };
    bake(mesh, common::source(), &options, &|_| {}).unwrap().0
}

fn auto(mesh: &Mesh) -> ReliefObject {
    bake_with(mesh, AUTO_LAYERS, AUTO_LAYER_MIN_FRACTION)
}

/// The chair's back: five slats between two posts, seen by the side faces only through
/// each other (edge-on from the other four faces). Every slat side is a layer of its own,
/// and each shows between the others from oblique views: auto keeps them all.
#[test]
fn stacked_thin_parts_keep_every_layer_they_need() {
    let chair = devset::chair();
    let all = bake_with(&chair, 8, 0.0);
    let kept = auto(&chair);
    for face in [Face::PosX, Face::NegX] {
        let found = all.layer_count(face);
        assert!(found >= 7, "{face:?}: the slats give {found} layers");
        assert_eq!(kept.layer_count(face), found, "{face:?}: auto keeps every slat's layer");
    }
}

/// A closed, thick-walled container holding four boxes stacked along z: from ±z six
/// surfaces one behind the other (the lid, the four boxes, the floor or the ceiling inside),
/// but the walls shut everything in, so no eye outside sees anything behind the first. The
/// four layers auto keeps without asking are kept; the fifth and sixth are not.
#[test]
fn layers_no_eye_outside_can_see_are_not_kept() {
    let cuboid = |lo: [f64; 3], hi: [f64; 3]| shapes::cuboid(DVec3::from(lo), DVec3::from(hi), Material::default());
    let mut scene = cuboid([-1.0; 3], [1.0; 3]);
    // The cavity: a box wound inward.
    let mut cavity = cuboid([-0.8; 3], [0.8; 3]);
    for t in cavity.triangles.iter_mut() {
        t.swap(1, 2);
    }
    for n in cavity.normals.iter_mut() {
        *n = -*n;
    }
    scene.append(cavity);
    for k in 0..4 {
        let z = -0.7 + 0.35 * k as f64;
        scene.append(cuboid([-0.5, -0.5, z], [0.5, 0.5, z + 0.2]));
    }
    let all = bake_with(&scene, 8, 0.0);
    let kept = auto(&scene);
    for face in [Face::PosZ, Face::NegZ] {
        assert_eq!(all.layer_count(face), 6, "{face:?}: six surfaces one behind the other");
        assert_eq!(kept.layer_count(face), 4, "{face:?}: the hidden fifth and sixth are dropped");
        assert_eq!(kept.layers[&face][..], all.layers[&face][..3], "{face:?}: the first four as traced");
    }
}
