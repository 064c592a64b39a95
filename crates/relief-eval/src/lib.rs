//! Evaluation of relief rendering against the mesh (docs/results/README.md).
//!
//! * [`views`]: the fixed view set (26 directions at three distances, a grazing set).
//! * [`metrics`]: PSNR and SSIM of the lit colour over the union of coverages, coverage IoU,
//!   holes and spill, normal angular error, eye-depth error in texels.
//! * [`eval`]: bake at each resolution, render the mesh and each method with identical
//!   camera, lights, material and size, compare, time (medians, warm-up excluded).
//! * [`report`]: CSV, Markdown and JSON; [`plots`]: PNG plots and the contact sheet.
//! * [`crossover`]: per screen size, the triangle count above which a relief is cheaper
//!   than its mesh, over a family of one shape at rising triangle counts.
//! * [`holes`]: why a pixel the mesh covers is empty in a method's image (outline,
//!   unsampled, not drawn, torn), per view and pooled.
//! * [`shots`]: one object against its mesh from given cameras (`relief build`, `relief
//!   eval --scene`).
//! * [`hard`]: the hard cases (grazing, eye inside, distant eye, thin, concave, flat, far
//!   from the origin, tiny scale).

pub mod crossover;
pub mod eval;
pub mod hard;
pub mod holes;
pub mod metrics;
pub mod plots;
pub mod report;
pub mod shots;
pub mod views;

pub use eval::{load_model, plan_bytes, run_model, Config, Method, ModelInput, ModelResult, Progress, Row, ViewRecord};
pub use metrics::{compare, Accum, Frame, Metrics};
pub use views::{View, ViewClass, ViewSet};
