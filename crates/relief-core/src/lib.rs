//! Geometry of relief textures and the on-disk relief asset.
//!
//! This crate owns the conventions every other crate relies on (see `docs/format.md`):
//! the bake box, its six [`Face`]s and their [`FaceFrame`]s (plane origin `Cs`, per-texel
//! steps `a` and `b`, inward displacement `f`), the per-face [`ReliefTexture`] (sRGB colour
//! with coverage in alpha; tangent-space normal and normalised depth as f32), the
//! [`ReliefObject`] that groups them with metadata, reading and writing the
//! `NAME.relief/` directory, its export as one glTF binary for engines ([`export`]), and the
//! compact texel encoding (octahedral normal, unorm16 depth) of [`texel_codec`].
//!
//! It does not load meshes, cast rays, warp or touch the GPU.

mod asset;
mod asset_lock;
mod error;
pub mod export;
mod face;
mod file_write;
mod memory;
mod mip;
mod object;
mod srgb;
mod stats;
#[doc(hidden)]
pub mod testing;
pub mod texel_codec;
mod texture;
mod view;

pub use asset::{
    read_asset, stored_precision, write_asset, write_asset_locked, DepthPrecision, WriteOptions, FORMAT_NAME, FORMAT_VERSION, MANIFEST_FILE,
};
pub use asset_lock::AssetLock;
pub use error::{one_line, AssetError, Result};
pub use face::{Face, FaceFrame, ReliefBox};
pub use file_write::write_file_atomic;
pub use memory::{human_bytes, over_cap, DEFAULT_MEMORY_CAP};
pub use mip::{level_count, pyramid, CLUSTER_GAP_TEXELS, MIN_LEVEL_TEXELS};
pub use object::{BakeRecord, FaceRecord, ReliefObject, SourceRecord, MAX_LAYERS};
pub use srgb::{linear_to_srgb, srgb_to_linear};
pub use stats::median;
pub use texture::ReliefTexture;
pub use view::{orbit_direction, pixel_angle};

pub use glam;
