//! The accuracy guard run in CI: a reduced eval (the bundled spot model baked at 128²,
//! 160×160 output, seven views) must keep every method within its stated bounds, so an
//! accuracy regression cannot land (the four CPU variants and the GPU ray-march,
//! `raymarch-32`). The same eval with a deliberately wrong camera (the
//! methods' eye shifted sideways by 0.5% of the eye distance, about one pixel) must break the bounds, which
//! proves the check can fail. A missing adapter fails the test (it never skips).
//!
//! Bounds: measured on lavapipe (figures printed by this test, quoted beside `BOUNDS`), with
//! a margin below each (down to 0.5 dB of PSNR, and 0.004 of IoU for one-pass, where a wider
//! one would let a lost layer through), mean normal error 2° above (docs/results/README.md).

use std::path::Path;

use relief_eval::eval::{shifted_camera, Config, Method, VariantKey};
use relief_eval::{load_model, run_model, views, Metrics, Row};
use relief_render::Gpu;

struct Bound {
    method: &'static str,
    min_psnr_db: f64,
    min_iou: f64,
    max_normal_mean_deg: f64,
}

// Measured (lavapipe, this test's printout), with the default layers (auto) and
// auto level of detail: two-pass 17.36 dB / 0.9594 / 1.80°, asymmetric 17.36 / 0.9594 /
// 2.52°, compensated 17.37 / 0.9594 / 1.81°, one-pass 19.18 / 0.9691 / 1.39°, GPU
// ray-march with 32 linear + 6 binary steps 23.35 / 0.9898 / 0.94° (18.49 / 0.9705 / 0.91°
// when it marched the first layers only, so its bounds fail if it loses the layers behind).
// With first layers only
// (`cfg.layers = (1, 0.0)`, measured the same way) two-pass 15.14 / 0.9226, asymmetric and
// compensated the same, one-pass 18.44 / 0.9605: the IoU margin of one-pass is 0.004 so
// that losing the layers behind breaks every CPU variant's bounds (checked by hand). The
// two-pass variants lost 2.4 dB against the figures of one layer behind (19.80 dB): every
// layer they draw adds its curtains across depth steps (issue 13, item 6).
const BOUNDS: [Bound; 5] = [
    Bound {
        method: "two-pass",
        min_psnr_db: 16.8,
        min_iou: 0.956,
        max_normal_mean_deg: 3.5,
    },
    Bound {
        method: "asymmetric",
        min_psnr_db: 15.6,
        min_iou: 0.956,
        max_normal_mean_deg: 4.5,
    },
    Bound {
        method: "compensated",
        min_psnr_db: 16.8,
        min_iou: 0.956,
        max_normal_mean_deg: 3.55,
    },
    Bound {
        method: "one-pass",
        min_psnr_db: 18.2,
        min_iou: 0.965,
        max_normal_mean_deg: 3.2,
    },
    Bound {
        method: "raymarch-32",
        min_psnr_db: 22.5,
        min_iou: 0.985,
        max_normal_mean_deg: 2.9,
    },
];

/// Least share of the frame the mesh must cover in the guard's views: every view frames the
/// model, and two empty renders would meet every bound (IoU 1, PSNR ∞).
const MIN_MESH_COVERAGE: f64 = 0.02;

fn violations(rows: &[Row]) -> Vec<String> {
    let mut out = Vec::new();
    for b in &BOUNDS {
        let r = rows
            .iter()
            .find(|r| r.method == b.method)
            .unwrap_or_else(|| panic!("no row for {}", b.method));
        out.extend(bound_violations(b, &r.metrics));
    }
    out
}

// `!(x >= bound)` rather than `x < bound`: a NaN figure must break the bound too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn bound_violations(b: &Bound, m: &Metrics) -> Vec<String> {
    let mut out = Vec::new();
    if !(m.reference_coverage >= MIN_MESH_COVERAGE) {
        out.push(format!(
            "{}: the mesh covers {:.2} % of the frames: nothing to compare",
            b.method,
            m.reference_coverage * 100.0
        ));
    }
    if !(m.psnr_db >= b.min_psnr_db) {
        out.push(format!("{}: PSNR {:.2} dB < {:.2}", b.method, m.psnr_db, b.min_psnr_db));
    }
    if !(m.iou >= b.min_iou) {
        out.push(format!("{}: IoU {:.4} < {:.4}", b.method, m.iou, b.min_iou));
    }
    if !(m.normal_mean_deg <= b.max_normal_mean_deg) {
        out.push(format!(
            "{}: mean normal error {:.2}° > {:.2}°",
            b.method, m.normal_mean_deg, b.max_normal_mean_deg
        ));
    }
    if !m.is_sane() {
        out.push(format!("{}: non-finite figures {m:?}", b.method));
    }
    out
}

fn reduced_config() -> Config {
    let names = [
        "near +00",
        "near 0+0",
        "near 00-",
        "near +++",
        "near -+-",
        "far +-+",
        "grazing +y 83°",
    ];
    let all = views::select(relief_eval::ViewSet::All);
    let v: Vec<_> = names
        .iter()
        .map(|n| all.iter().find(|v| v.name == *n).unwrap_or_else(|| panic!("view {n}")).clone())
        .collect();
    let mut cfg = Config::new(vec![128], v, 160, 160);
    cfg.methods = VariantKey::ALL.into_iter().map(Method::Warp).collect();
    cfg.methods.push(Method::RayMarch(relief_render::Search::Steps(32)));
    cfg
}

/// Blank renders (mesh and method alike) break every method's bounds, though every other
/// figure of theirs is perfect.
#[test]
fn blank_renders_break_the_bounds() {
    let blank = relief_eval::Frame {
        color: image::RgbaImage::new(160, 160),
        gbuffer: vec![[0.0; 4]; 160 * 160],
    };
    let m = relief_eval::compare(&blank, &blank, 0.01).finish();
    assert!(m.is_sane() && m.iou == 1.0 && m.psnr_db == f64::INFINITY);
    for b in &BOUNDS {
        let v = bound_violations(b, &m);
        assert!(v.len() == 1 && v[0].contains("nothing to compare"), "{}: {v:?}", b.method);
    }
}

#[test]
fn reduced_eval_stays_within_the_stated_bounds_and_a_wrong_render_does_not() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("the eval guard needs a graphics adapter and does not skip without one: {e}"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/spot");
    let model = load_model(&root.join("spot_triangulated.obj"), Some(&root.join("spot_texture.png"))).expect("load spot");
    let cfg = reduced_config();
    let pooled = |rows: Vec<Row>| -> Vec<Row> {
        // Pool the classes: one row per method over all seven views.
        let mut out: Vec<Row> = Vec::new();
        for m in BOUNDS.iter().map(|b| b.method) {
            let rs: Vec<&Row> = rows.iter().filter(|r| r.method == m).collect();
            let n: u64 = rs.iter().map(|r| r.views).sum();
            let w = |f: &dyn Fn(&Metrics) -> f64| rs.iter().map(|r| f(&r.metrics) * r.views as f64).sum::<f64>() / n as f64;
            let mut row = rs[0].clone();
            // The worst class decides the PSNR and IoU; means are view-weighted.
            row.metrics.psnr_db = rs.iter().map(|r| r.metrics.psnr_db).fold(f64::INFINITY, f64::min);
            row.metrics.iou = rs.iter().map(|r| r.metrics.iou).fold(1.0, f64::min);
            row.metrics.normal_mean_deg = w(&|m| m.normal_mean_deg);
            row.metrics.nonfinite = rs.iter().map(|r| r.metrics.nonfinite).sum();
            row.metrics.reference_coverage = w(&|m| m.reference_coverage);
            row.views = n;
            out.push(row);
        }
        out
    };
    let good = pooled(run_model(&gpu, &model, &cfg, &mut |_| {}, None).expect("eval").rows);
    for r in &good {
        eprintln!(
            "guard {}: worst-class PSNR {:.2} dB, worst-class IoU {:.4}, mean normal error {:.2}°",
            r.method, r.metrics.psnr_db, r.metrics.iou, r.metrics.normal_mean_deg
        );
    }
    let v = violations(&good);
    assert!(v.is_empty(), "accuracy regression against the stated bounds:\n{}", v.join("\n"));

    let shift = shifted_camera(0.005);
    let bad = pooled(run_model(&gpu, &model, &cfg, &mut |_| {}, Some(&shift)).expect("eval").rows);
    let v = violations(&bad);
    eprintln!("shifted camera (must fail): {v:?}");
    for b in &BOUNDS {
        assert!(
            v.iter().any(|s| s.starts_with(&format!("{}:", b.method))),
            "a shifted camera should break {}'s bounds; got {v:?}",
            b.method
        );
    }
}

/// Every hard case (thin, concave, flat, far from the origin, tiny, huge; grazing, eye
/// inside the box, very distant eye) renders without a panic and gives finite figures for
/// every method. The precision cases hold their accuracy: the spheres of radius 10⁻⁴ and
/// 10⁶ score the same one-pass IoU in every view, and every view from outside the solid
/// (all but the eye inside the box) keeps one-pass IoU ≥ 0.97 at 10⁵ and 10⁷ units out and
/// at both sizes.
#[test]
fn hard_cases_give_finite_figures_and_no_panic() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("the eval guard needs a graphics adapter and does not skip without one: {e}"));
    let mut cfg = Config::new(vec![64], relief_eval::hard::views(), 96, 96);
    cfg.methods = Method::all();
    let mut one_pass: std::collections::BTreeMap<String, Vec<(String, f64)>> = Default::default();
    for model in relief_eval::hard::models() {
        let r = run_model(&gpu, &model, &cfg, &mut |_| {}, None).unwrap_or_else(|e| panic!("{}: {e:#}", model.name));
        for v in &r.views {
            assert!(v.metrics.is_sane(), "{} {} {}: {:?}", model.name, v.method, v.view, v.metrics);
        }
        let control = r
            .views
            .iter()
            .find(|v| v.method == "two-pass" && v.view.starts_with("control"))
            .unwrap();
        eprintln!(
            "hard {}: control view PSNR {:.2} dB, IoU {:.3}",
            model.name, control.metrics.psnr_db, control.metrics.iou
        );
        let views = r.views.iter().filter(|v| v.method == "one-pass");
        one_pass.insert(model.name.clone(), views.map(|v| (v.view.clone(), v.metrics.iou)).collect());
    }
    let (tiny, huge) = (&one_pass["hard-tiny-1e-4"], &one_pass["hard-huge-1e6"]);
    for ((view, a), (_, b)) in tiny.iter().zip(huge) {
        assert!((a - b).abs() < 1e-3, "{view}: IoU {a:.4} at radius 1e-4 but {b:.4} at 1e6");
    }
    for name in ["hard-far-1e5", "hard-far-1e7", "hard-tiny-1e-4", "hard-huge-1e6"] {
        for (view, iou) in &one_pass[name] {
            eprintln!("precision {name} {view}: one-pass IoU {iou:.4}");
            if !view.starts_with("eye inside") {
                assert!(*iou >= 0.97, "{name} {view}: one-pass IoU {iou:.4}");
            }
        }
    }
}

/// The development set's guard: models with depth complexity (the hose coiled over a plinth,
/// the cube inside an open box, the curled sheet, the fence of alpha-masked bars) baked at
/// 128² with the default layers, one-pass, five views. Every model must keep its bounds
/// (measured on lavapipe, this test's printout, with margin), and the same eval with the
/// first layers only must break the hole bound of every model but the nested cube's (whose
/// inner cube these views see directly through the opening), so that losing a layer cannot
/// land. Through the box's opening, the nested cube and the box's inner walls are drawn with
/// a mean depth error under half a texel.
///
/// Measured (lavapipe): hose IoU 0.9836, holes 0.55 % (first layers only 5.0 %); nested
/// 0.9990, 0.01 %, depth 0.31 texel; curl 0.9748, 0.11 % (7.0 %); alpha 0.9844, 0.44 %
/// (3.6 %). What holes are left are tears (`relief_eval::holes`).
#[test]
fn development_set_keeps_its_bounds_and_needs_its_layers() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("the eval guard needs a graphics adapter and does not skip without one: {e}"));
    let view = |name: &str, dir: glam::Vec3| relief_eval::views::View {
        name: name.into(),
        class: relief_eval::ViewClass::Near,
        dir: dir.normalize(),
        distance_factor: 1.0,
        angle_deg: 0.0,
    };
    let views = vec![
        view("above", glam::Vec3::new(0.2, 1.0, 0.3)),
        view("above, steep", glam::Vec3::new(-0.5, 1.0, 0.2)),
        view("corner", glam::Vec3::new(1.0, 0.8, 1.0)),
        view("side", glam::Vec3::new(1.0, 0.25, -0.4)),
        view("below", glam::Vec3::new(0.3, -0.6, 1.0)),
    ];
    let mut cfg = Config::new(vec![128], views, 160, 160);
    cfg.methods = vec![Method::Warp(VariantKey::OnePass)];
    // (model, least IoU, most holes) with all layers; the holes with first layers only must
    // exceed `most holes`, except for the nested cube.
    let bounds = [
        ("dev-hose", 0.978, 0.009),
        ("dev-nested", 0.996, 0.001),
        ("dev-curl", 0.968, 0.003),
        ("dev-alpha", 0.978, 0.008),
    ];
    let models: Vec<_> = relief_mesh::devset::models()
        .into_iter()
        .filter(|d| bounds.iter().any(|b| b.0 == d.name))
        .map(|d| relief_eval::eval::ModelInput::generated(d.name, d.mesh))
        .collect();
    let run = |cfg: &Config, model| {
        let rows = run_model(&gpu, model, cfg, &mut |_| {}, None).expect("eval").rows;
        rows.into_iter().find(|r| r.method == "one-pass").expect("one-pass row")
    };
    for (model, &(name, min_iou, max_holes)) in models.iter().zip(&bounds) {
        assert_eq!(model.name, name);
        let all = run(&cfg, model);
        let mut first_only = cfg.clone();
        first_only.layers = (1, 0.0);
        let first = run(&first_only, model);
        let m = &all.metrics;
        eprintln!(
            "dev guard {name}: IoU {:.4}, holes {:.4} (torn {:.4}, unsampled {:.4}), depth mean {:.3} tx; first layers only: IoU {:.4}, holes {:.4}",
            m.iou, m.holes, m.holes_torn, m.holes_unsampled, m.depth_mean_texels, first.metrics.iou, first.metrics.holes
        );
        assert!(m.is_sane(), "{name}: {m:?}");
        assert!(
            m.iou >= min_iou && m.holes <= max_holes,
            "{name}: IoU {:.4} (≥ {min_iou}), holes {:.4} (≤ {max_holes})",
            m.iou,
            m.holes
        );
        if name == "dev-nested" {
            assert!(
                m.depth_mean_texels < 0.5,
                "nested: mean depth error {:.3} texels",
                m.depth_mean_texels
            );
        } else {
            assert!(
                first.metrics.holes > max_holes,
                "{name}: without its layers behind the first, holes {:.4} stay within {max_holes}: the bound cannot catch a lost layer",
                first.metrics.holes
            );
        }
    }
}

/// With a finer ground truth (4×4 samples), its coverage and colour are finer, while its
/// normals and depths are the mesh's at the methods' own pixel centres: the mesh scores no
/// normal or depth error against itself, and a relief's depth error stays a texel or so
/// where the finer coverage reaches pixels whose centre the mesh misses (no depth there to
/// compare against, not a depth of 0).
#[test]
fn a_finer_ground_truth_compares_normals_and_depths_at_the_methods_samples() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("the eval guard needs a graphics adapter and does not skip without one: {e}"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/spot");
    let model = load_model(&root.join("spot_triangulated.obj"), None).expect("load spot");
    let all = views::select(relief_eval::ViewSet::All);
    let v: Vec<_> = ["near +00", "far +-+"]
        .iter()
        .map(|n| all.iter().find(|v| v.name == *n).unwrap_or_else(|| panic!("view {n}")).clone())
        .collect();
    let mut cfg = Config::new(vec![64], v, 96, 96);
    cfg.methods = vec![Method::Mesh, Method::Warp(VariantKey::OnePass)];
    cfg.reference_supersample = Some(4);
    let rows = run_model(&gpu, &model, &cfg, &mut |_| {}, None).expect("eval").rows;
    for r in &rows {
        let m = &r.metrics;
        eprintln!(
            "{} {:?}: normal {:.3}°, depth mean {:.3} max {:.3} texels, coverage {:.4}",
            r.method, r.class, m.normal_mean_deg, m.depth_mean_texels, m.depth_max_texels, m.reference_coverage
        );
        assert!(m.is_sane(), "{}: {m:?}", r.method);
        if r.method == "mesh" {
            assert!(m.normal_mean_deg < 1e-3 && m.depth_max_texels == 0.0, "mesh against itself: {m:?}");
        } else {
            assert!(m.depth_mean_texels < 2.0, "{}: depth mean {} texels", r.method, m.depth_mean_texels);
        }
    }
}
