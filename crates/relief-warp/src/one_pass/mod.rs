//! The one-pass variant: a single 2-D pass over source cells in occlusion-compatible order.
//!
//! Every texel is mapped with both equations, `(x, y) = (pos_u(u, s), pos_v(v, s))`. A cell
//! is the square between four neighbouring texel centres, drawn as the triangles
//! `(00, 10, 11)` and `(00, 11, 01)` with barycentric interpolation of every channel. A cell
//! with an empty corner or an edge spanning a tear (`|Δs|` above the tear threshold) is not
//! drawn; its covered corners are splatted to the target texel containing them instead
//! (border cells, with corners outside the texture, count as such cells, so lone texels and
//! edges survive). A triangle whose orientation flips is a fold (a back face) and is culled.
//! Steep steps whose normals agree with them are joined ([`crate::joins`]); with feathering,
//! empty texels beside covered ones are zero-coverage *ghost* corners ([`feather::ghost_depth`]), so
//! silhouette cells are drawn with coverage falling to 0 instead of splatted.
//!
//! Order: the epipole's row and column split the cells into four quadrants; within each,
//! rows are stepped toward the epipole and, within a row, cells toward it. Samples never
//! cross the epipole's row or column, so the quadrants' outputs are disjoint: they run in
//! parallel, each clipped to its own rectangle of the target. The cells straddling the
//! epipole's column, then its row, then the centre cell are drawn last, serially.
//!
//! Read it in this order:
//!
//! * [`feather`]: ghost corners and the prepared texel (also used by [`crate::reference`]).
//! * [`prepare`]: per-frame positions, prepared texels, column reach, the cleared target.
//! * [`driver`]: the order of cells and the parallel split.
//! * [`cells`]: one cell, as two triangles or splats.
//! * [`raster`]: the texel centres a triangle covers.
//! * [`skin`]: torn cells drawn as skins.

mod cells;
mod driver;
pub(crate) mod feather;
mod prepare;
mod raster;
mod skin;

pub(crate) use cells::OnePass;
pub(crate) use feather::{ghost_prep, isolated, Prep};
pub(crate) use prepare::{clear, column_reach, positions};
pub use prepare::{prepared_grid, GridTexel};
