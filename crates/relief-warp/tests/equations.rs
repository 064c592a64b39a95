//! The pre-warp equations against full 3-D ray–plane projection, and the skip rules.

use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use relief_core::glam::{DVec3, DVec4};
use relief_core::{Face, ReliefBox};
use relief_warp::{Coefficients, Skip, Variant};

fn frame_of(lo: [f64; 3], size: [f64; 3], res: u32, face: usize) -> relief_core::FaceFrame {
    let lo = DVec3::from(lo);
    ReliefBox::fit(lo, lo + DVec3::from(size), res).frame(Face::ALL[face])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))), ..ProptestConfig::default() })]

    /// u' = (u + k1 s)/(1 + k3 s), v' likewise, is where the ray from the eye through
    /// X = Cs + u a + v b + s f meets the face plane; X = Ct + (1 + k3 s)(P − Ct).
    #[test]
    fn equations_match_3d_projection(
        lo in prop::array::uniform3(-50.0f64..50.0), size in prop::array::uniform3(0.01f64..20.0),
        res in 1u32..300, face in 0usize..6,
        dir in prop::array::uniform3(-1.0f64..1.0), dist in 0.5f64..100.0,
        u in 0.0f64..1.0, v in 0.0f64..1.0, s in 0.0f64..1.0,
    ) {
        let frame = frame_of(lo, size, res, face);
        let centre = frame.point(frame.width as f64 / 2.0, frame.height as f64 / 2.0, 0.0);
        let d = DVec3::from(dir) + frame.normal * 1.1; // outward side
        let eye = centre + d.normalize() * dist * frame.depth_extent().max(frame.a.length() * frame.width as f64);
        let c = Coefficients::new(&frame, eye).unwrap();
        let (u, v) = (u * frame.width as f64, v * frame.height as f64);
        let p = c.project(frame.point(u, v, s));
        let scale = 1.0 + u.abs() + v.abs() + c.k1.abs() + c.k2.abs();
        prop_assert!((c.warp_u(u, s) - p.x).abs() <= 1e-10 * scale, "{} vs {}", c.warp_u(u, s), p.x);
        prop_assert!((c.warp_v(v, s) - p.y).abs() <= 1e-10 * scale);
        // Radial form about the epipole, and the point on the ray.
        let e = c.epipole().unwrap();
        let t = 1.0 / c.depth_factor(s);
        prop_assert!((e.x + (u - e.x) * t - p.x).abs() <= 1e-9 * (scale + e.x.abs()));
        let x = c.surface_point(&frame, p.x, p.y, s);
        let want = frame.point(u, v, s);
        prop_assert!((x - want).length() <= 1e-9 * (1.0 + want.length() + (eye - want).length()));
        // Eye outside the box, inward depth: the factor never drops below 1.
        prop_assert!(c.k3 > 0.0 && c.depth_factor(s) >= 1.0);
        prop_assert!((c.height() - (eye - frame.origin).dot(frame.normal)).abs() <= 1e-9 * (1.0 + eye.length()));
    }

    /// An eye at infinity is exact (k3 = 0, a shear), and a far eye approaches it.
    #[test]
    fn eye_at_infinity(face in 0usize..6, dir in prop::array::uniform3(-1.0f64..1.0), s in 0.0f64..1.0, u in 0.0f64..64.0) {
        let frame = frame_of([0.0; 3], [1.0, 2.0, 0.5], 64, face);
        let d = (DVec3::from(dir) + frame.normal * 1.1).normalize();
        let inf = Coefficients::from_homogeneous(&frame, d.extend(0.0)).unwrap();
        prop_assert_eq!(inf.k3, 0.0);
        prop_assert!(inf.epipole().is_none());
        let p = inf.project(frame.point(u, u, s));
        prop_assert!((inf.warp_u(u, s) - p.x).abs() < 1e-9 && (inf.warp_v(u, s) - p.y).abs() < 1e-9);
        let far = Coefficients::new(&frame, frame.origin + d * 1e6).unwrap();
        prop_assert!((far.warp_u(u, s) - inf.warp_u(u, s)).abs() < 1e-3 * (1.0 + inf.k1.abs()));
        let x = inf.surface_point(&frame, p.x, p.y, s);
        prop_assert!((x - frame.point(u, u, s)).length() < 1e-9);
    }
}

#[test]
fn skips_say_why() {
    let bbox = ReliefBox::fit(DVec3::ZERO, DVec3::ONE, 32);
    let frame = bbox.frame(Face::PosZ);
    let on_plane = frame.point(10.0, 10.0, 0.0) + DVec3::new(3.0, 0.0, 0.0);
    assert_eq!(Coefficients::new(&frame, on_plane), Err(Skip::EdgeOn));
    assert_eq!(Coefficients::new(&frame, on_plane + frame.normal * 1e-9), Err(Skip::EdgeOn));
    assert_eq!(Coefficients::new(&frame, on_plane - frame.normal * 0.5), Err(Skip::Behind));
    assert!(Coefficients::new(&frame, on_plane + frame.normal * 0.5).is_ok());
    // Inside the box: behind every face.
    for f in bbox.frames() {
        assert_eq!(Coefficients::new(&f, bbox.centre()), Err(Skip::Behind));
    }
    // Direction in the plane, or away from it.
    assert_eq!(
        Coefficients::from_homogeneous(&frame, DVec4::new(1.0, 0.0, 0.0, 0.0)),
        Err(Skip::EdgeOn)
    );
    assert_eq!(
        Coefficients::from_homogeneous(&frame, DVec4::new(0.0, 0.0, -1.0, 0.0)),
        Err(Skip::Behind)
    );
    assert_eq!(Coefficients::new(&frame, DVec3::NAN), Err(Skip::EdgeOn));
    assert!(Skip::Behind.to_string().contains("behind"));
}

#[test]
fn variant_names_round_trip() {
    for v in Variant::ALL {
        assert_eq!(v.to_string().parse::<Variant>(), Ok(v));
    }
    assert!("three-pass".parse::<Variant>().is_err());
    assert_eq!(
        Variant::ALL.map(|v| v.name()),
        ["two-pass", "asymmetric", "compensated", "one-pass", "reference"]
    );
}
