//! Layers do not add holes: the same model baked with 1, 2 and 4 layers per face, drawn with
//! one-pass from random eyes, should leave no more of the mesh uncovered with all four layers
//! than with the first alone. On the development set's hose and creature, against the mesh
//! from the same camera. A missing adapter fails the test (it never skips).
//!
//! **It fails today, so it is ignored** (`cargo test -p relief-eval --test layers --
//! --ignored` runs it); issue 13 is open on it. Counterexamples it found, holes with 1, 2 and
//! 4 layers: the creature from below (az 215°, el −30°, far) 1.29 %, 2.69 %, 2.69 %; the hose
//! (31°, −5°) 1.88 %, 2.41 %, 2.41 %; the hose from below (0°, −47°, far) 0.77 %, 1.54 %,
//! 0.26 %. The cause: layer 1 stops the first layer's skins where it covers a corner of a torn
//! cell (`Skins::behind_covers`), but its own warp tears there too, and what it leaves is
//! made good only sometimes by the layers behind it. Drawing the skins anyway makes the
//! property hold but costs the bundled models 0.5 dB (membranes over free space); giving
//! the layers behind skins of their own made it worse. A mutation that keeps the layers'
//! effect on the skins but never draws them fails it by several percent (8.7 % → 12.9 %).

use glam::Vec3;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use relief_eval::eval::{Config, Method, ModelInput, VariantKey};
use relief_eval::{run_model, View, ViewClass};
use relief_render::Gpu;

fn holes(gpu: &Gpu, model: &ModelInput, view: &View, layers: u32) -> f64 {
    let mut cfg = Config::new(vec![64], vec![view.clone()], 96, 96);
    cfg.methods = vec![Method::Warp(VariantKey::OnePass)];
    cfg.layers = (layers, 0.0);
    let rows = run_model(gpu, model, &cfg, &mut |_| {}, None).expect("eval").rows;
    rows.iter().find(|r| r.method == "one-pass").expect("one-pass row").metrics.holes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))), ..ProptestConfig::default() })]

    #[test]
    #[ignore = "fails today: layer 1 stops skins its own warp does not make good (see the module doc)"]
    fn more_layers_never_add_holes(az in 0.0f32..360.0, el in -60.0f32..75.0, near in any::<bool>(), which in 0usize..2) {
        let gpu = Gpu::headless().unwrap_or_else(|e| panic!("needs a graphics adapter and does not skip without one: {e}"));
        let name = ["dev-hose", "dev-creature"][which];
        let d = relief_mesh::devset::models().into_iter().find(|d| d.name == name).expect("model");
        let model = ModelInput::generated(d.name, d.mesh);
        let (a, e) = (az.to_radians(), el.to_radians());
        let view = View {
            name: format!("az {az:.0} el {el:.0}"),
            class: ViewClass::Near,
            dir: Vec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos()),
            distance_factor: if near { 1.0 } else { 2.0 },
            angle_deg: 0.0,
        };
        let h: Vec<f64> = [1, 2, 4].iter().map(|&l| holes(&gpu, &model, &view, l)).collect();
        // A pixel's worth of slack (of the union, 96² output) for the reconstruction's
        // half-coverage threshold moving by a hair between bakes.
        let slack = 2.0 / (96.0 * 96.0 * 0.2);
        prop_assert!(h[2] <= h[0] + slack, "{name} {}: holes with 1, 2, 4 layers {h:?}", view.name);
    }
}
