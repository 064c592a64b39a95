//! The reconstruction variants, selectable by name.

use std::fmt;
use std::str::FromStr;

/// How the pre-warp reconstructs the warped image (see `docs/prewarp.md` for each one's
/// definition and artefacts).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variant {
    /// Horizontal 1-D pass, then vertical 1-D pass, linear interpolation in both.
    TwoPass,
    /// Two-pass with the pass order chosen per view: the pass with less parallax first.
    Asymmetric,
    /// Two-pass (H then V) with exact per-segment inversion in both passes, so the depth
    /// handed to the second pass is the depth of the surface point actually in that texel.
    Compensated,
    /// Single 2-D pass: each source cell rasterised as two triangles in occlusion order.
    OnePass,
    /// Exact, slow 3-D reference: cells projected in full 3-D with a depth test.
    Reference,
    /// The one-pass rules run on the GPU by relief-render (cells rasterised by the GPU,
    /// occlusion by a depth test). This crate's [`Warper`](crate::Warper), given it, warps
    /// one-pass on the CPU: the reference it is checked against and its fallback.
    Gpu,
}

impl Variant {
    /// The CPU variants.
    pub const ALL: [Variant; 5] = [
        Variant::TwoPass,
        Variant::Asymmetric,
        Variant::Compensated,
        Variant::OnePass,
        Variant::Reference,
    ];

    /// Every variant by name: the CPU ones ([`Variant::ALL`]) and [`Variant::Gpu`].
    pub const NAMED: [Variant; 6] = [
        Variant::TwoPass,
        Variant::Asymmetric,
        Variant::Compensated,
        Variant::OnePass,
        Variant::Reference,
        Variant::Gpu,
    ];

    /// The variant a CPU warper runs for this one: itself, or one-pass for [`Variant::Gpu`].
    pub fn on_cpu(self) -> Variant {
        match self {
            Variant::Gpu => Variant::OnePass,
            v => v,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Variant::TwoPass => "two-pass",
            Variant::Asymmetric => "asymmetric",
            Variant::Compensated => "compensated",
            Variant::OnePass => "one-pass",
            Variant::Reference => "reference",
            Variant::Gpu => "gpu",
        }
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name given to [`Variant::from_str`] is not one of [`Variant::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown pre-warp variant `{0}` (expected one of: two-pass, asymmetric, compensated, one-pass, reference, gpu)")]
pub struct UnknownVariant(pub String);

impl FromStr for Variant {
    type Err = UnknownVariant;
    fn from_str(s: &str) -> Result<Variant, UnknownVariant> {
        Variant::NAMED
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| UnknownVariant(s.to_string()))
    }
}
