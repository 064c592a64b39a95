//! Scenes for `relief build`: what objects a scene holds, how it will be seen, and what
//! each object therefore needs baked.
//!
//! * `file`: the TOML scene file (docs/pipeline.md), checked into a [`Scene`]; errors give
//!   the file, line and column.
//! * `eyes`: view regions and camera paths sampled into [`Eye`]s.
//! * `needs`: per object, the faces some eye may see and the resolution rule.
//! * `record`: content hashes, asset keys, build records and depfiles.
//!
//! No baking, rendering or GPU here: the `relief` command's `build` drives those.

pub mod eyes;
pub mod file;
pub mod needs;
pub mod record;

pub use eyes::{sample, sample_every, view_names, Eye};
pub use file::{load, parse, BakeSettings, Keyframe, Layers, Object, Region, Scene, SceneError, Transform};
pub use needs::{candidates, needs, resolution_bound, seeing, Needs, LADDER};
pub use record::{BuildRecord, InputRecord, Measured};
