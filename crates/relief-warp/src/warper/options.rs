//! [`WarpOptions`]: the tuning of a warp (tears, joins, feathering, lookup tables, source
//! tracking, inner planes, skins), with the defaults the tests and benchmarks use.
//!
//! This file owns the options and their meaning; the code that reads them is in
//! [`super::warp`] (and [`super::plane`] for inner planes).

/// Tuning of the warp. The defaults are what the tests and benchmarks use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarpOptions {
    /// A step between neighbouring texels whose depth changes by more than this many texel
    /// sizes is a tear (a discontinuity): nothing is interpolated across it.
    pub tear_slope: f64,
    /// A steeper step is still joined (interpolated, not torn) when both texels' normals lie
    /// within `asin(join_sine)` of the chord between them: a continuous flank the face sees
    /// nearly edge-on (one-pass and reference; see docs/prewarp.md). 0 turns this off.
    pub join_sine: f64,
    /// Feathered silhouettes (one-pass and reference): empty texels next to covered ones
    /// become zero-coverage corners of drawn cells, so the silhouette falls within a texel
    /// where the edge texels' coverage puts it (see docs/prewarp.md §5). The target grows
    /// by a texel on each side for them.
    pub feather_edges: bool,
    /// Evaluate positions through per-frame lookup tables over quantised depth instead of
    /// directly (two-pass variants only). Off by default: measured slower on the benchmark
    /// machine, and lossy (see docs/prewarp.md).
    pub lut: bool,
    /// Also produce, per target texel, the source texel coordinates it came from
    /// ([`WarpedFace::source_uv`](crate::WarpedFace::source_uv)); costs time, meant for evaluation.
    pub track_source: bool,
    /// Warp a face whose plane the eye is behind (or on) onto an inner plane parallel to
    /// it, when some of its relief lies a texel or more beyond the eye: the texels beyond
    /// the eye are drawn, the rest dropped ([`WarpedFace::plane_depth`](crate::WarpedFace::plane_depth), docs/prewarp.md §2).
    /// Off, such a face is skipped with [`Skip::Behind`](crate::Skip::Behind) or [`Skip::EdgeOn`](crate::Skip::EdgeOn).
    pub inner_planes: bool,
    /// One-pass, through [`Warper::warp_object`](crate::Warper::warp_object): draw torn cells with four covered corners
    /// as skins, except where another face of the object sees past them (`crate::skins`,
    /// docs/prewarp.md §4).
    pub skins: bool,
    /// Carve skins where another face sees past them. Off, every skin is drawn (a rubber
    /// sheet over every tear); for tests and comparisons.
    pub carve_skins: bool,
}

impl Default for WarpOptions {
    fn default() -> WarpOptions {
        WarpOptions {
            tear_slope: 4.0,
            join_sine: 0.2,
            feather_edges: true,
            lut: false,
            track_source: false,
            inner_planes: true,
            skins: true,
            carve_skins: true,
        }
    }
}
