//! Every variant against the exact 3-D reference, per shape and view class, with a stated
//! bound per variant and view class (measured values are in docs/prewarp.md); and the
//! reference itself against the projection computed directly in the test
//! ([`common::reference_geometry`]), which it is never compared with as one of the variants.

mod common;

use common::*;
use relief_core::glam::DVec3;
use relief_core::{Face, FaceFrame, ReliefTexture};
use relief_warp::{Variant, WarpOptions, Warper};

fn tracked_options() -> WarpOptions {
    WarpOptions {
        track_source: true,
        ..WarpOptions::default()
    }
}

fn tracked() -> Warper {
    Warper::with_options(tracked_options())
}

/// The references for [`check`]: with one-pass's rules, and with the two-pass variants'
/// ([`rules_of`]).
fn references() -> [Warper; 2] {
    [Variant::OnePass, Variant::TwoPass].map(|v| Warper::with_options(rules_of(v, tracked_options())))
}

/// Bounds: (min IoU, max fraction > 1 texel off, max crack fraction, max mean colour
/// difference, max mean depth difference in texels).
fn bound(v: Variant, view: View) -> (f64, f64, f64, f64, f64) {
    use View::*;
    match (v, view) {
        (Variant::Reference, _) => unreachable!("the reference is checked by direct projection"),
        (Variant::Gpu, _) => unreachable!("not a CPU variant: relief-render's tests compare it"),
        (Variant::OnePass, Near | Oblique) => (0.999, 0.003, 0.001, 0.5, 0.05),
        (Variant::OnePass, Grazing) => (0.97, 0.003, 0.03, 0.5, 0.05),
        // The two-pass family's second pass tears across a visibility switch whose depth step
        // a surface could not make (`kernel::line`): few samples more than a texel off (the
        // smear it drew there before: off 0.06-0.09, colour up to 6.6 at oblique and grazing
        // views), more cracks where the first pass lost what the second reveals.
        (_, Near) => (0.985, 0.008, 0.012, 1.0, 0.08),
        (Variant::TwoPass | Variant::Compensated, Oblique) => (0.935, 0.008, 0.065, 1.7, 0.1),
        (Variant::TwoPass | Variant::Compensated, Grazing) => (0.90, 0.08, 0.04, 6.0, 0.4),
        (Variant::Asymmetric, Oblique) => (0.86, 0.008, 0.14, 1.6, 0.1),
        // The guard band of three face widths keeps samples a grazing eye moves far off the
        // face, where the asymmetric variant's misplaced samples show most (measured: IoU
        // 0.789, off 0.074, colour 8.05, depth 0.70 at worst over the cases).
        (Variant::Asymmetric, Grazing) => (0.78, 0.09, 0.2, 9.0, 0.8),
    }
}

/// Most source texels per thousand the reference may lose ([`Geometry::lost`]): measured
/// at most 3 of 16384 (0.2 per thousand, on the smooth bumps, where a texel's projection and
/// its neighbours' centres see depths a little beyond the 1e-3 tolerance).
const REFERENCE_LOST_MAX: usize = 1;

#[allow(clippy::too_many_arguments)] // the cases read as rows: name, face, texture, eye, variant and bounds
fn check(
    name: &str,
    frame: &FaceFrame,
    tex: &ReliefTexture,
    view: View,
    e: DVec3,
    rw: &mut [Warper; 2],
    vw: &mut Warper,
    fails: &mut Vec<String>,
) {
    let [joined, depth_only] = rw;
    let refs = [
        joined.warp(frame, tex, e, Variant::Reference).unwrap(),
        depth_only.warp(frame, tex, e, Variant::Reference).unwrap(),
    ];
    for (rules, r) in ["one-pass", "two-pass"].iter().zip(&refs) {
        let g = reference_geometry(frame, tex, e, r);
        println!(
            "{name:>10} {view:>8?}    reference ({rules} rules): {} of {} texels shown off their ray, {} of {} source texels lost",
            g.misplaced, g.shown, g.lost, g.texels
        );
        assert!(g.shown > 0 && g.texels > 0, "{name} {view:?}: the reference shows nothing");
        if g.misplaced > 0 || g.lost * 1000 > REFERENCE_LOST_MAX * g.texels {
            fails.push(format!("{name} {view:?} reference, {rules} rules: {g:?}"));
        }
    }
    for v in Variant::ALL.into_iter().filter(|&v| v != Variant::Reference) {
        let r = refs[two_pass_rules(v) as usize];
        let w = vw.warp(frame, tex, e, v).unwrap();
        let d = diff(r, w, frame.depth_extent() / frame.a.length());
        println!(
            "{name:>10} {view:>8?} {v:>12}: IoU {:.4}  off {:.4}  cracks {:.4}  colour {:.2}  depth {:.3}",
            d.iou, d.off, d.cracks, d.color, d.depth
        );
        let (iou, off, cracks, color, depth) = bound(v, view);
        assert!(d.covered > 0, "{name} {view:?}: reference covers nothing");
        if !(d.iou >= iou && d.off <= off && d.cracks <= cracks && d.color <= color && d.depth <= depth) {
            fails.push(format!("{name} {view:?} {v}: {d:?}"));
        }
    }
}

#[test]
fn variants_match_reference_on_analytic_shapes() {
    let bbox = test_box(128, 0.3);
    let frame = bbox.frame(Face::PosZ);
    let (mut rw, mut vw) = (references(), tracked());
    let mut fails = Vec::new();
    for shape_kind in SHAPES {
        let tex = shape(&frame, shape_kind);
        for view in VIEWS {
            check(
                &format!("{shape_kind:?}"),
                &frame,
                &tex,
                view,
                eye(&frame, view),
                &mut rw,
                &mut vw,
                &mut fails,
            );
        }
    }
    assert!(fails.is_empty(), "beyond the bounds:\n{}", fails.join("\n"));
}

#[test]
fn variants_match_reference_on_a_ray_cast_scene() {
    let bbox = test_box(128, 1.0);
    let (mut rw, mut vw) = (references(), tracked());
    let mut fails = Vec::new();
    for face in [Face::PosZ, Face::PosX, Face::NegY] {
        let (frame, tex) = scene_face(&bbox, face);
        for view in VIEWS {
            check(
                &format!("scene {face}"),
                &frame,
                &tex,
                view,
                eye(&frame, view),
                &mut rw,
                &mut vw,
                &mut fails,
            );
        }
    }
    assert!(fails.is_empty(), "beyond the bounds:\n{}", fails.join("\n"));
}

/// Painting in occlusion-compatible order (one-pass, no depth buffer) gives the image a
/// depth test gives (the reference: depth-tested, no order): the same source texel at
/// all but a sliver of pixels, for the epipole inside, outside and at infinity.
#[test]
fn occlusion_order_equals_depth_test() {
    let bbox = test_box(96, 0.3);
    let frame = bbox.frame(Face::PosZ);
    let (mut rw, mut vw) = (tracked(), tracked());
    for shape_kind in [Shape::Boxes, Shape::Bumps] {
        let tex = shape(&frame, shape_kind);
        let c = frame.origin + 0.5 * (frame.width as f64 * frame.a + frame.height as f64 * frame.b);
        let n = frame.normal;
        let eyes = [
            c + 1.5 * n + 0.2 * frame.a * 10.0,
            c + 1.5 * n + frame.a * 200.0 + frame.b * 150.0,
            c + 1e6 * (n + 0.7 * frame.a.normalize() - 0.4 * frame.b.normalize()),
        ];
        for e in eyes {
            let r = rw.warp(&frame, &tex, e, Variant::Reference).unwrap();
            let w = vw.warp(&frame, &tex, e, Variant::OnePass).unwrap();
            let d = diff(r, w, 1.0);
            println!("order vs depth test {shape_kind:?}: {d:?}");
            assert!(d.iou > 0.997 && d.off < 0.01, "{shape_kind:?} {e:?}: {d:?}");
        }
    }
}

/// The result does not depend on the number of threads, byte for byte.
#[test]
fn identical_for_any_thread_count() {
    let bbox = test_box(100, 0.5);
    let frame = bbox.frame(Face::NegX);
    let tex = shape(&frame, Shape::Bumps);
    let e = eye(&frame, View::Oblique);
    for v in Variant::ALL {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut w = tracked();
            pool.install(|| {
                let f = w.warp(&frame, &tex, e, v).unwrap();
                (
                    f.color().to_vec(),
                    f.normal_depth().iter().map(|x| x.map(f32::to_bits)).collect::<Vec<_>>(),
                )
            })
        };
        let one = run(1);
        for t in [2, 3, 5] {
            assert!(run(t) == one, "{v}: differs with {t} threads");
        }
    }
}

/// Several faces at once give the same images as one at a time.
#[test]
fn multi_face_matches_single_face() {
    let bbox = test_box(64, 1.0);
    let faces: Vec<_> = [Face::PosX, Face::PosY, Face::PosZ]
        .into_iter()
        .map(|f| scene_face(&bbox, f))
        .collect();
    let e = bbox.centre() + DVec3::new(1.5, 1.1, 1.9);
    let inputs: Vec<_> = faces.iter().map(|(f, t)| (f, t)).collect();
    let mut multi = Warper::new();
    let together: Vec<_> = multi
        .warp_faces(&inputs, e, Variant::TwoPass)
        .map(|r| r.unwrap().color().to_vec())
        .collect();
    let mut single = Warper::new();
    for ((frame, tex), img) in faces.iter().zip(&together) {
        assert_eq!(single.warp(frame, tex, e, Variant::TwoPass).unwrap().color(), &img[..]);
    }
    // The hidden faces are skipped with a reason.
    let back: Vec<_> = [Face::NegX, Face::NegY].into_iter().map(|f| scene_face(&bbox, f)).collect();
    let inputs: Vec<_> = back.iter().map(|(f, t)| (f, t)).collect();
    assert!(multi.warp_faces(&inputs, e, Variant::TwoPass).all(|r| r.is_err()));
}
