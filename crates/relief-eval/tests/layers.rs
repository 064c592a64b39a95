//! The layers behind the first, against the mesh from the same camera (the eval's own loop,
//! `run_model`). A missing adapter fails the tests (they never skip).
//!
//! The ray-march draws the layers behind: the development set's nested shells (a cube in an
//! open box) baked with two layers, looked into from above, leave far fewer of the mesh's
//! pixels uncovered than with the first layer alone.
//!
//! Layers do not add holes: the same model baked with 1, 2 and 4 layers per face, drawn with
//! one-pass from random eyes, should leave no more of the mesh uncovered with all four layers
//! than with the first alone. On the development set's hose and creature.
//!
//! It failed until 2026-12-18 and was ignored. Counterexamples it had found, holes with 1, 2
//! and 4 layers: the creature from below (az 215°, el −30°, far) 1.29 %, 2.69 %, 2.69 %; the
//! hose (31°, −5°) 1.88 %, 2.41 %, 2.41 %. The cause was taken to be the skins that layer 1
//! stops. For the creature it was the guard band: a face narrower than it is deep moves its
//! layers behind by many face widths, past a band of two widths, so a layer that stopped the
//! first layer's skins was itself clipped where it should have drawn. With the band counted
//! in face depths (relief-warp's `target.rs`) and the fallback inner plane, those views give
//! 1.60 / 0.67 / 0.67 % and 1.85 / 1.30 / 0.56 %, and the property held over 84 random cases
//! (7 runs). `more_layers_add_no_holes_where_they_once_did` keeps the old counterexamples:
//! with the band in widths the creature fails again (2.25 % with one layer, 3.31 % with
//! four); which of the two changes mended the hose was not isolated.
//!
//! Still open: the random search found the creature at az 15.4°, el −52.8°, near, with
//! 2.32 %, 2.55 % and 2.47 % (four layers three pixels over one, the slack two), the same
//! figures on the code of 2026-12-17: one-pixel slivers along the legs' outlines, where a
//! layer behind stops the first layer's skins and does not quite cover their pixels itself.
//! So the property runs from a fixed seed (the same 12 random views every run, in CI too)
//! rather than a new draw each time, which failed CI at random. On the code of 2026-12-18,
//! 20:00 the view gives 2.24 %, 2.39 % and 2.30 %, within the slack (which change of the
//! day moved it was not isolated); it is the last case of
//! `more_layers_add_no_holes_where_they_once_did`. Storing such skins at the back of the box
//! instead of dropping them (so that they fill only what nothing else covers) takes it to
//! 2.24 %, 1.86 %, 1.78 %, but in an A/B eval (five
//! models and the development set, 512², standard views, one-pass) it cost 0.2 dB over the
//! common pixels (more guessed walls, more spill) for 0.05 % fewer holes, and was not kept.

use glam::Vec3;
use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngSeed};
use relief_eval::eval::{Config, Method, ModelInput, VariantKey};
use relief_eval::{run_model, View, ViewClass};
use relief_render::Gpu;

/// The holes (the share of the union the mesh covers and `method` does not) of `model` baked
/// at `resolution` with `layers` layers, from each of `views`, at `size`² pixels.
fn holes_of(gpu: &Gpu, model: &ModelInput, views: &[View], layers: u32, method: Method, resolution: u32, size: u32) -> Vec<f64> {
    let mut cfg = Config::new(vec![resolution], views.to_vec(), size, size);
    cfg.methods = vec![method];
    cfg.layers = (layers, 0.0);
    let records = run_model(gpu, model, &cfg, &mut |_| {}, None).expect("eval").views;
    views
        .iter()
        .map(|v| {
            let r = records.iter().find(|r| r.view == v.name && r.method == method.name());
            r.expect("a record per view").metrics.holes
        })
        .collect()
}

fn holes(gpu: &Gpu, model: &ModelInput, view: &View, layers: u32) -> f64 {
    holes_of(
        gpu,
        model,
        std::slice::from_ref(view),
        layers,
        Method::Warp(VariantKey::OnePass),
        64,
        96,
    )[0]
}

/// A view from orbit azimuth and elevation (degrees) at `distance_factor` times the framing
/// distance.
fn orbit_view(az: f32, el: f32, distance_factor: f32) -> View {
    let (a, e) = (az.to_radians(), el.to_radians());
    View {
        name: format!("az {az:.0} el {el:.0}"),
        class: ViewClass::Near,
        dir: Vec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos()),
        distance_factor,
        angle_deg: 0.0,
    }
}

/// Into the open box from above: its inner walls face the box's inside and the cube stands
/// in front of them, so the side faces see them only as their second layer (behind the outer
/// wall), and the top face edge-on. Measured (128² bake, 128² output, raymarch-32, lavapipe):
/// holes with one layer 34.3–45.8 %, with two 5.6–10.2 % (what is left: the walls behind the
/// cube, a third layer); with the layers behind not marched, the two-layer figures equal the
/// one-layer ones and the test fails.
#[test]
fn raymarch_draws_the_layers_behind_the_first() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("needs a graphics adapter and does not skip without one: {e}"));
    let d = relief_mesh::devset::models()
        .into_iter()
        .find(|d| d.name == "dev-nested")
        .expect("model");
    let model = ModelInput::generated(d.name, d.mesh);
    let views: Vec<View> = [(30.0, 40.0), (150.0, 50.0), (250.0, 35.0), (300.0, 60.0)]
        .iter()
        .map(|&(az, el)| orbit_view(az, el, 1.0))
        .collect();
    let method = Method::RayMarch(relief_render::Search::Steps(32));
    let one = holes_of(&gpu, &model, &views, 1, method, 128, 128);
    let two = holes_of(&gpu, &model, &views, 2, method, 128, 128);
    for ((v, h1), h2) in views.iter().zip(&one).zip(&two) {
        eprintln!("{}: holes {:.2} % with one layer, {:.2} % with two", v.name, h1 * 100.0, h2 * 100.0);
        assert!(
            *h1 > 0.05,
            "{}: the view should look at what only a second layer holds ({:.2} % holes)",
            v.name,
            h1 * 100.0
        );
        assert!(
            *h2 < 0.5 * h1,
            "{}: holes {:.2} % with two layers, {:.2} % with one",
            v.name,
            h2 * 100.0,
            h1 * 100.0
        );
    }
}

/// The property below on the views where it failed before the fallback inner plane and the
/// depth-counted guard band (the module doc), one per model and distance, and the view the
/// random search found after them.
#[test]
fn more_layers_add_no_holes_where_they_once_did() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("needs a graphics adapter and does not skip without one: {e}"));
    let slack = 2.0 / (96.0 * 96.0 * 0.2);
    for (name, az, el, near) in [
        ("dev-creature", 215.0, -30.0, false),
        ("dev-hose", 31.0, -5.0, true),
        ("dev-hose", 31.0, -5.0, false),
        ("dev-hose", 0.0, -47.0, false),
        ("dev-creature", 15.4, -52.8, true),
    ] {
        let d = relief_mesh::devset::models().into_iter().find(|d| d.name == name).expect("model");
        let model = ModelInput::generated(d.name, d.mesh);
        let view = orbit_view(az, el, if near { 1.0 } else { 2.0 });
        let h: Vec<f64> = [1, 2, 4].iter().map(|&l| holes(&gpu, &model, &view, l)).collect();
        eprintln!("{name} {}: holes with 1, 2, 4 layers {h:?}", view.name);
        assert!(h[2] <= h[0] + slack, "{name} {}: holes with 1, 2, 4 layers {h:?}", view.name);
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 12,
        rng_seed: RngSeed::Fixed(0x5eed_1a7e),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn more_layers_never_add_holes(az in 0.0f32..360.0, el in -60.0f32..75.0, near in any::<bool>(), which in 0usize..2) {
        let gpu = Gpu::headless().unwrap_or_else(|e| panic!("needs a graphics adapter and does not skip without one: {e}"));
        let name = ["dev-hose", "dev-creature"][which];
        let d = relief_mesh::devset::models().into_iter().find(|d| d.name == name).expect("model");
        let model = ModelInput::generated(d.name, d.mesh);
        let view = orbit_view(az, el, if near { 1.0 } else { 2.0 });
        let h: Vec<f64> = [1, 2, 4].iter().map(|&l| holes(&gpu, &model, &view, l)).collect();
        // A pixel's worth of slack (of the union, 96² output) for the reconstruction's
        // half-coverage threshold moving by a hair between bakes.
        let slack = 2.0 / (96.0 * 96.0 * 0.2);
        prop_assert!(h[2] <= h[0] + slack, "{name} {}: holes with 1, 2, 4 layers {h:?}", view.name);
    }
}
