//! The [`Warper`]: owns every buffer, so a frame allocates nothing once warmed up. Read it
//! in this order:
//!
//! * [`options`]: [`WarpOptions`], the tuning of a warp.
//! * [`warped`]: [`WarpedFace`], the output.
//! * [`slots`]: the [`Warper`], its per-face slots and entry points.
//! * [`plane`]: the face plane or an inner plane.
//! * [`plan`]: [`WarpPlan`], what a warp is given before any texel moves.
//! * [`warp`](mod@warp): one texture on one plane, through the chosen variant.

mod options;
mod plan;
mod plane;
mod slots;
mod warp;
mod warped;

pub use options::WarpOptions;
pub use plan::{AxisTerms, JoinTerms, WarpPlan};
pub use slots::Warper;
pub use warped::WarpedFace;
