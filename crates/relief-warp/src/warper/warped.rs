//! [`WarpedFace`]: one face pre-warped for one eye, the warper's output: where the target
//! lies in the face plane, its size, its texels, and the coefficients for fragment depth.
//!
//! This file owns the output type and its accessors. It is filled in by [`super::warp`]
//! (placement and texels) and [`super::plane`] (which plane); its buffers live in the
//! warper's slots ([`super::slots`]).

use glam::DVec3;
use relief_core::{Face, FaceFrame};

use crate::buffers::Plane;
use crate::coefficients::Coefficients;
use crate::variant::Variant;

/// One face pre-warped for one eye: an image lying in the face plane, possibly beyond the
/// face rectangle. Draw the quad `Cs + [origin_u, origin_u + width]·a + [origin_v, origin_v
/// + height]·b` textured with it. Target texel `(x, y)` has its centre at source texel
/// coordinates `(origin_u + (x + 0.5)·width/target_width, origin_v + (y + 0.5)·height/target_height)`.
#[derive(Clone, Debug)]
pub struct WarpedFace {
    pub face: Face,
    pub variant: Variant,
    /// The coefficients used; for the depth of a fragment at plane point `P` with warped
    /// depth `s`: `X = Ct + (1 + k3·s)(P − Ct)` ([`Coefficients::surface_point`]).
    pub coefficients: Coefficients,
    /// Placement in source texel units in the face plane.
    pub origin_u: f64,
    pub origin_v: f64,
    pub width: f64,
    pub height: f64,
    /// Target size in texels (0 × 0: nothing covered, draw nothing). One target texel is
    /// one source texel unless the size cap (twice the source per axis) forced it larger.
    pub target_width: u32,
    pub target_height: u32,
    /// The plane the target lies in, whose texel coordinates the placement uses: the face's
    /// own frame, or, when the eye is behind the face plane, the frame moved in to
    /// [`plane_depth`](Self::plane_depth) (its depths then run from that plane).
    pub frame: FaceFrame,
    /// Depth `s_p` (of the face's own frame) of the plane warped into: 0 for the face plane;
    /// above 0 for an inner plane ([`WarpOptions::inner_planes`](crate::WarpOptions::inner_planes)), when only the texels at
    /// `s_p` and deeper were warped.
    pub plane_depth: f64,
    pub(super) plane: Plane,
}

impl WarpedFace {
    pub(super) fn new() -> WarpedFace {
        WarpedFace {
            face: Face::PosZ,
            variant: Variant::TwoPass,
            coefficients: Coefficients::placeholder(),
            origin_u: 0.0,
            origin_v: 0.0,
            width: 0.0,
            height: 0.0,
            target_width: 0,
            target_height: 0,
            frame: FaceFrame {
                face: Face::PosZ,
                width: 0,
                height: 0,
                origin: DVec3::ZERO,
                a: DVec3::X,
                b: DVec3::NEG_Y,
                f: DVec3::NEG_Z,
                normal: DVec3::Z,
            },
            plane_depth: 0.0,
            plane: Plane::default(),
        }
    }

    /// RGBA8 per target texel, row-major: sRGB colour, alpha = coverage (0 = empty).
    pub fn color(&self) -> &[[u8; 4]] {
        &self.plane.color
    }

    /// Tangent-space normal (interpolated, not renormalised) and warped depth `s` per texel.
    /// Empty texels hold (0, 0, 1, 1).
    pub fn normal_depth(&self) -> &[[f32; 4]] {
        &self.plane.nd
    }

    /// Source texel coordinates `(u, v)` per target texel, when
    /// [`WarpOptions::track_source`](crate::WarpOptions::track_source) is on.
    pub fn source_uv(&self) -> Option<&[[f32; 2]]> {
        (!self.plane.uv.is_empty()).then_some(&self.plane.uv[..])
    }

    /// Nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.target_width == 0 || self.target_height == 0
    }

    /// Source texel coordinates of the centre of target texel `(x, y)`.
    pub fn texel_centre(&self, x: u32, y: u32) -> (f64, f64) {
        let su = self.width / self.target_width.max(1) as f64;
        let sv = self.height / self.target_height.max(1) as f64;
        (self.origin_u + (x as f64 + 0.5) * su, self.origin_v + (y as f64 + 0.5) * sv)
    }

    /// Object-space corners of the quad to draw, in [`frame`](Self::frame)'s plane: top-left,
    /// top-right, bottom-left, bottom-right.
    pub fn quad(&self) -> [DVec3; 4] {
        let frame = &self.frame;
        let p = |u: f64, v: f64| frame.origin + u * frame.a + v * frame.b;
        let (u0, v0, u1, v1) = (
            self.origin_u,
            self.origin_v,
            self.origin_u + self.width,
            self.origin_v + self.height,
        );
        [p(u0, v0), p(u1, v0), p(u0, v1), p(u1, v1)]
    }
}
