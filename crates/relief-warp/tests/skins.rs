//! Skins and inner planes against analytic geometry: shapes made of boxes, baked, warped
//! through `Warper::warp_object`, and every covered target texel's relief point compared
//! with the boxes themselves (an independent computation: ray–box intersection and distance
//! to the boxes' surfaces, no relief code).

mod common;
use common::ray_box;
use relief_bake::{bake, BakeOptions};
use relief_core::glam::DVec3;
use relief_core::{Face, FaceFrame, ReliefObject, ReliefTexture, SourceRecord};
use relief_mesh::{shapes, Material, Mesh};
use relief_warp::{Variant, WarpOptions, WarpedFace, Warper};

type Aabb = (DVec3, DVec3);

fn bake_boxes(boxes: &[Aabb], resolution: u32) -> ReliefObject {
    let mut mesh = Mesh::default();
    for &(lo, hi) in boxes {
        mesh.append(shapes::cuboid(lo, hi, Material::default()));
    }
    let source = SourceRecord {
        file: "generated".into(),
        hash: "blake3:0".into(),
        triangles: mesh.triangles.len() as u64,
    };
    let options = BakeOptions {
        resolution,
        samples: 2,
        ..BakeOptions::default()
    };
    bake(&mesh, source, &options, &|_| {}).expect("bake").0
}

/// Distance from `p` to the nearest box surface.
fn surface_distance(boxes: &[Aabb], p: DVec3) -> f64 {
    boxes
        .iter()
        .map(|&(lo, hi)| {
            let out = (lo - p).max(p - hi).max(DVec3::ZERO);
            if out != DVec3::ZERO {
                out.length()
            } else {
                (p - lo).min(hi - p).min_element()
            }
        })
        .fold(f64::INFINITY, f64::min)
}

/// First hit of the ray `o + t·d` (t > 0) with the boxes: (t, outward normal).
fn ray_hit(boxes: &[Aabb], o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
    boxes
        .iter()
        .filter_map(|&(lo, hi)| ray_box(o, d, lo, hi).filter(|&(t, _)| t > 0.0))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Every face of `obj` warped one-pass through `Warper::warp_object`; skipped and empty
/// faces left out.
fn warp_object(obj: &ReliefObject, eye: DVec3, options: WarpOptions) -> Vec<WarpedFace> {
    let frames: Vec<(FaceFrame, &ReliefTexture)> = obj.faces.iter().map(|(&f, t)| (obj.frame(f), t)).collect();
    let refs: Vec<(&FaceFrame, &ReliefTexture)> = frames.iter().map(|(f, t)| (f, *t)).collect();
    let which: Vec<usize> = (0..refs.len()).collect();
    let mut w = Warper::with_options(options);
    w.warp_object(&refs, &which, eye, Variant::OnePass)
        .filter_map(|r| r.ok().filter(|w| !w.is_empty()).cloned())
        .collect()
}

/// The relief point of every target texel at half coverage or more, with its face.
fn relief_points(w: &[WarpedFace]) -> Vec<(usize, DVec3)> {
    let mut out = Vec::new();
    for (k, f) in w.iter().enumerate() {
        for y in 0..f.target_height {
            for x in 0..f.target_width {
                let i = (y * f.target_width + x) as usize;
                if f.color()[i][3] < 128 {
                    continue;
                }
                let (u, v) = f.texel_centre(x, y);
                let s = f.normal_depth()[i][3] as f64;
                out.push((k, f.coefficients.surface_point(&f.frame, u, v, s)));
            }
        }
    }
    out
}

/// Whether some warped face shows the surface point `x` (seen from `eye`): the target texel
/// where the eye's ray to `x` crosses that face's plane is covered, with a relief point
/// within `tol` of `x`.
fn shown(w: &[WarpedFace], x: DVec3, tol: f64) -> bool {
    w.iter().any(|f| {
        let p = f.coefficients.project(x);
        let tx = ((p.x - f.origin_u) * f.target_width as f64 / f.width).floor();
        let ty = ((p.y - f.origin_v) * f.target_height as f64 / f.height).floor();
        if !(tx >= 0.0 && ty >= 0.0 && tx < f.target_width as f64 && ty < f.target_height as f64) {
            return false;
        }
        let (tx, ty) = (tx as u32, ty as u32);
        let i = (ty * f.target_width + tx) as usize;
        if f.color()[i][3] < 128 {
            return false;
        }
        let (u, v) = f.texel_centre(tx, ty);
        let s = f.normal_depth()[i][3] as f64;
        (f.coefficients.surface_point(&f.frame, u, v, s) - x).length() <= tol
    })
}

/// The share of `points` that [`shown`] finds in `w`, within 3 texels.
fn shown_fraction(w: &[WarpedFace], points: &[DVec3], texel: f64) -> f64 {
    points.iter().filter(|&&x| shown(w, x, 3.0 * texel)).count() as f64 / points.len() as f64
}

/// Every relief point `w` draws lies within 3 texels of the boxes (but for 0.2 %).
fn assert_on_boxes(boxes: &[Aabb], w: &[WarpedFace], texel: f64) {
    let pts = relief_points(w);
    let off = pts.iter().filter(|(_, p)| surface_distance(boxes, *p) > 3.0 * texel).count();
    assert!(
        (off as f64) < 0.002 * pts.len() as f64,
        "{off} of {} relief points off the surface",
        pts.len()
    );
}

/// Two legs under a body: the legs' inner sides face each other, so no face of the box sees
/// them (the ±x faces look at the outer sides, the ±z faces through the gap, −y at the feet).
fn legs() -> Vec<Aabb> {
    vec![
        (DVec3::new(-1.0, 0.5, -0.5), DVec3::new(1.0, 1.0, 0.5)),
        (DVec3::new(-1.0, -1.0, -0.5), DVec3::new(-0.4, 0.5, 0.5)),
        (DVec3::new(0.4, -1.0, -0.5), DVec3::new(1.0, 0.5, 0.5)),
    ]
}

/// Points of the left leg's inner side (x = −0.4, facing +x) that the eye sees.
fn visible_inner_side(boxes: &[Aabb], eye: DVec3) -> Vec<DVec3> {
    let mut pts = Vec::new();
    for j in 0..40 {
        for k in 0..20 {
            let x = DVec3::new(-0.4, -1.0 + 1.5 * (j as f64 + 0.5) / 40.0, -0.5 + (k as f64 + 0.5) / 20.0);
            let d = x - eye;
            if let Some((t, n)) = ray_hit(boxes, eye, d) {
                if (t - 1.0).abs() < 1e-6 && n.x > 0.5 {
                    pts.push(x);
                }
            }
        }
    }
    pts
}

#[test]
fn skins_show_the_walls_no_face_sees() {
    let boxes = legs();
    let obj = bake_boxes(&boxes, 96);
    let texel = obj.relief_box.texel_size;
    // Below and beside the legs, looking up into the gap at the left leg's inner side.
    let eye = DVec3::new(2.2, -3.0, 1.2);
    let wall = visible_inner_side(&boxes, eye);
    assert!(wall.len() > 100, "the view shows too little of the wall: {}", wall.len());
    let fraction = |options: WarpOptions| {
        let w = warp_object(&obj, eye, options);
        shown_fraction(&w, &wall, texel)
    };
    let with = fraction(WarpOptions::default());
    let without = fraction(WarpOptions {
        skins: false,
        ..WarpOptions::default()
    });
    let uncarved = fraction(WarpOptions {
        carve_skins: false,
        ..WarpOptions::default()
    });
    eprintln!(
        "inner side shown: {:.1}% with skins, {:.1}% uncarved, {:.1}% without",
        100.0 * with,
        100.0 * uncarved,
        100.0 * without
    );
    assert!(with >= 0.9, "skins show only {:.1}% of the wall", 100.0 * with);
    assert!(
        without <= 0.1,
        "without skins {:.1}% of the wall shows: the test sees no hidden wall",
        100.0 * without
    );
}

#[test]
fn skins_over_free_space_are_carved() {
    // A post with an arm reaching over a ground plate: from above, the arm's edges are tears
    // down to the ground, and a straight skin there would hang a curtain over free space.
    let boxes = vec![
        (DVec3::new(-1.0, -1.0, -1.0), DVec3::new(1.0, -0.8, 1.0)),
        (DVec3::new(-1.0, -0.8, -1.0), DVec3::new(-0.6, 1.0, 1.0)),
        (DVec3::new(-0.6, 0.6, -0.25), DVec3::new(1.0, 1.0, 0.25)),
    ];
    let obj = bake_boxes(&boxes, 96);
    let texel = obj.relief_box.texel_size;
    let off_surface = |options: WarpOptions, eye: DVec3| {
        let w = warp_object(&obj, eye, options);
        let pts = relief_points(&w);
        let off = pts.iter().filter(|(_, p)| surface_distance(&boxes, *p) > 3.0 * texel).count();
        (off, pts.len())
    };
    for eye in [DVec3::new(0.4, 2.5, 3.0), DVec3::new(2.5, 1.8, -2.0), DVec3::new(1.8, 2.2, 2.5)] {
        let (off, n) = off_surface(WarpOptions::default(), eye);
        let (off_uncarved, _) = off_surface(
            WarpOptions {
                carve_skins: false,
                ..WarpOptions::default()
            },
            eye,
        );
        eprintln!("eye {eye:?}: {off} of {n} relief points off the surface carved, {off_uncarved} uncarved");
        assert!(
            off_uncarved > 200,
            "eye {eye:?}: uncarved skins should hang over free space ({off_uncarved})"
        );
        assert!(
            (off as f64) < 0.002 * n as f64,
            "eye {eye:?}: {off} of {n} relief points lie off the surface"
        );
    }
}

/// A pillar 0.2 wide and 1 high standing on a 2 × 1 × 2 block whose top is at y = 0.
fn pillar_on_block() -> Vec<Aabb> {
    vec![
        (DVec3::new(-1.0, -1.0, -1.0), DVec3::new(1.0, 0.0, 1.0)),
        (DVec3::new(-0.1, 0.0, -0.1), DVec3::new(0.1, 1.0, 0.1)),
    ]
}

/// The points of a 30 × 30 grid on the block's top that `eye` sees (ray–box, no relief code).
fn visible_block_top(boxes: &[Aabb], eye: DVec3) -> Vec<DVec3> {
    (0..30)
        .flat_map(|i| (0..30).map(move |k| DVec3::new(-1.0 + 2.0 * (i as f64 + 0.5) / 30.0, 0.0, -1.0 + 2.0 * (k as f64 + 0.5) / 30.0)))
        .filter(|&x| ray_hit(boxes, eye, x - eye).is_some_and(|(t, n)| (t - 1.0).abs() < 1e-6 && n.y > 0.5))
        .collect()
}

#[test]
fn a_thin_deep_face_keeps_what_lands_beyond_two_face_widths() {
    // Two thin pillars one behind the other along x: the -x face is 0.2 wide (z) and 2 deep
    // (x). From 45° in the xz-plane the second pillar's -x side (the face's layer 1) is in
    // plain view, and its image on the face plane lands about 1.8 units, nine face widths,
    // beside the face: a guard band of face widths alone clipped it (the legs of a
    // four-legged animal seen from a diagonal).
    let boxes = vec![
        (DVec3::new(-1.0, 0.0, -0.1), DVec3::new(-0.8, 1.0, 0.1)),
        (DVec3::new(0.8, 0.0, -0.1), DVec3::new(1.0, 1.0, 0.1)),
    ];
    let obj = bake_boxes(&boxes, 96);
    let texel = obj.relief_box.texel_size;
    let eye = DVec3::new(-30.0, 0.5, 30.0);
    let side: Vec<DVec3> = (0..20)
        .flat_map(|i| (0..8).map(move |k| DVec3::new(0.8, (i as f64 + 0.5) / 20.0, -0.1 + 0.2 * (k as f64 + 0.5) / 8.0)))
        .filter(|&x| ray_hit(&boxes, eye, x - eye).is_some_and(|(t, n)| (t - 1.0).abs() < 1e-6 && n.x < -0.5))
        .collect();
    assert!(side.len() > 100, "{}", side.len());
    let face = Face::NegX;
    let frame = obj.frame(face);
    let layer = &obj.layers[&face][0];
    let inputs = [(&frame, &obj.faces[&face])];
    let mut w = Warper::new();
    let warped: Vec<WarpedFace> = w
        .warp_layers(&inputs, &[Some(layer)], &[0], &[(0, layer)], eye, Variant::OnePass)
        .filter_map(|r| r.ok().cloned())
        .collect();
    assert_eq!(warped.len(), 2);
    let shown = shown_fraction(&warped, &side, texel);
    assert!(shown >= 0.95, "{:.1}% of the second pillar's side shown", 100.0 * shown);
}

#[test]
fn a_far_low_eye_is_shown_the_top_of_a_base_from_a_fallback_plane() {
    // The pillar on a block again, the eye far beside it and low: it sees the block's top at
    // about 1.5° of elevation, under INNER_MIN_ELEVATION, so no inner plane at that limit
    // exists. No other face holds that top; from afar it still covers pixels (a band a few
    // pixels high, the base of a model on a plinth), so the fallback plane shows it.
    let boxes = pillar_on_block();
    let obj = bake_boxes(&boxes, 96);
    let texel = obj.relief_box.texel_size;
    let eye = DVec3::new(0.3, 0.5, 20.0);
    let top = visible_block_top(&boxes, eye);
    assert!(top.len() > 800, "{}", top.len());
    let w = warp_object(&obj, eye, WarpOptions::default());
    let shown = shown_fraction(&w, &top, texel);
    eprintln!("block top shown from afar: {:.1}%", 100.0 * shown);
    assert!(shown >= 0.95, "{:.1}%", 100.0 * shown);
    assert_on_boxes(&boxes, &w, texel);
}

#[test]
fn a_face_the_eye_is_behind_is_warped_from_an_inner_plane() {
    // A pillar on a block: the +y face plane is at the pillar's top. An eye beside the block,
    // above its top but below the pillar's, is behind that plane, yet sees the block's top.
    let boxes = pillar_on_block();
    let obj = bake_boxes(&boxes, 96);
    let texel = obj.relief_box.texel_size;
    let eye = DVec3::new(0.5, 0.5, 3.0);
    let top = visible_block_top(&boxes, eye);
    assert!(top.len() > 300, "{}", top.len());
    let fraction = |options: WarpOptions| {
        let w = warp_object(&obj, eye, options);
        let on_inner = w.iter().filter(|f| f.plane_depth > 0.0).count();
        let shown = shown_fraction(&w, &top, texel);
        (shown, on_inner)
    };
    let (with, inner) = fraction(WarpOptions::default());
    let (without, none) = fraction(WarpOptions {
        inner_planes: false,
        ..WarpOptions::default()
    });
    eprintln!(
        "block top shown: {:.1}% from inner planes ({inner} faces), {:.1}% without",
        100.0 * with,
        100.0 * without
    );
    assert!(inner >= 1 && none == 0);
    assert!(with >= 0.95, "{:.1}%", 100.0 * with);
    assert!(without <= 0.05, "{:.1}%", 100.0 * without);
    assert_on_boxes(&boxes, &warp_object(&obj, eye, WarpOptions::default()), texel);
}
