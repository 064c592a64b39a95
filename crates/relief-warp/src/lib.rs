//! CPU pre-warp of relief textures (Oliveira's equations, occlusion-compatible order).
//!
//! For one face of a relief object and an eye, the pre-warp moves every texel of the face's
//! relief texture to where the ray from the eye through the relief point pierces the face
//! plane. Drawing the warped image on a quad in that plane with ordinary projective texture
//! mapping then shows the relief with parallax and occlusion. This crate computes the warp
//! on the CPU; it does not touch the GPU, load assets or bake. See `docs/prewarp.md` for the
//! equations in this asset's convention, the order, the variants and their artefacts.
//!
//! # Use
//!
//! ```
//! use relief_core::{Face, ReliefBox, ReliefTexture, glam::DVec3};
//! use relief_warp::{Variant, Warper};
//!
//! let bbox = ReliefBox::fit(DVec3::ZERO, DVec3::ONE, 32);
//! let frame = bbox.frame(Face::PosZ);
//! let mut tex = ReliefTexture::empty(frame.width, frame.height);
//! tex.color.fill([200, 100, 50, 255]);
//! tex.normal_depth.fill([0.0, 0.0, 1.0, 0.5]);
//! let mut warper = Warper::new(); // keep it: it owns the buffers reused every frame
//! let eye = DVec3::new(0.3, 0.2, 4.0);
//! let warped = warper.warp(&frame, &tex, eye, Variant::TwoPass).unwrap();
//! // Upload warped.color() and warped.normal_depth() (target_width × target_height, row
//! // major) and draw the quad warped.quad() (in the plane warped.frame).
//! assert!(!warped.is_empty());
//! ```
//!
//! * [`Variant`]: `two-pass`, `asymmetric`, `compensated`, `one-pass`, `reference`
//!   (`FromStr`/`Display` use these names; [`Variant::ALL`]), and `gpu`, the one-pass rules
//!   that relief-render runs on the GPU (a [`Warper`] given it warps one-pass).
//! * For a warp run elsewhere: [`Warper::plan_layers`] gives each face's [`WarpPlan`] (plane,
//!   placement, position maps, join thresholds, [`SkinTerms`]) and [`prepared_grid`] a
//!   texture's prepared texels, by the same rules as the CPU one-pass.
//! * [`Coefficients::new`]`(frame, eye)`: `k1, k2, k3`, the homogeneous epipole and the
//!   eye height; `Err(`[`Skip`]`)` when the face is not visible (behind, edge-on).
//! * [`Warper`]: owns all scratch; [`Warper::warp`] for one face,
//!   [`Warper::warp_faces`] for several in parallel, [`Warper::warp_object`] for faces of one
//!   object given all of them (one-pass then fills walls no face sees with skins, carved by
//!   the other faces). No allocation per frame once warm. A face whose plane the eye is
//!   behind is warped from an inner plane beyond the eye when some relief lies there
//!   ([`WarpOptions::inner_planes`]; [`WarpedFace::frame`] is the plane used).
//! * [`WarpedFace`]: the placement of the target in the face plane (`origin_u, origin_v,
//!   width, height` in source texels: the quad spans `Cs + [origin_u, origin_u + width]·a +
//!   [origin_v, origin_v + height]·b`), its size in texels, `color()` (sRGB, alpha =
//!   coverage) and `normal_depth()` (tangent-space normal, depth `s`), and the coefficients
//!   for fragment depth: `X = Ct + (1 + k3·s)(P − Ct)`.
//!
//! Results are identical for any number of rayon threads.

// Negated comparisons (`!(x > 0.0)`) are deliberate here: they are also true for NaN,
// which the plain comparison the lint suggests would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod buffers;
mod coefficients;
mod inner;
mod joins;
mod kernel;
mod map;
mod one_pass;
mod order;
mod reference;
mod skins;
mod target;
mod two_pass;
mod variant;
mod warper;

pub use coefficients::{Coefficients, Skip, EDGE_ON_MARGIN};
pub use inner::{INNER_FALLBACK_ELEVATION, INNER_MIN_ELEVATION};
#[doc(hidden)]
pub use kernel::{set_scalar_only, take_vector_kernels_ran, VectorKernelsRan};
pub use map::LUT_LEVELS;
pub use one_pass::{prepared_grid, GridTexel};
pub use skins::{CarverTerms, SkinTerms, CARVE_TOLERANCE, SKIN_NORMAL_LENGTH};
pub use target::{GUARD, MAX_SCALE};
pub use variant::{UnknownVariant, Variant};
pub use warper::{AxisTerms, JoinTerms, WarpOptions, WarpPlan, WarpedFace, Warper};
