//! A relief object: the box, its baked faces and where they came from.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::{Face, FaceFrame, ReliefBox, ReliefTexture};

/// The source model of a bake.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SourceRecord {
    /// The model's file name as given to the baker.
    pub file: String,
    /// `blake3:` followed by the hex BLAKE3 hash of the model file's bytes.
    pub hash: String,
    /// Triangles baked (after degenerate ones were dropped).
    pub triangles: u64,
}

/// The options a bake ran with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BakeRecord {
    /// Texels along the box's longest side.
    pub resolution: u32,
    /// Sub-samples per texel along each axis (K for K×K).
    pub samples: u32,
    /// The faces that were baked.
    pub faces: Vec<Face>,
    /// Depth layers cast per face: 1, or 2 to also record the surface behind the first
    /// (`ReliefObject::layers`). Absent in manifests written before layers existed.
    #[serde(default = "one_layer")]
    pub layers: u32,
    /// Extra base-colour texture given on the command line, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<String>,
    /// Version of the tool that baked it.
    pub tool: String,
}

fn one_layer() -> u32 {
    1
}

/// Per-face entry of the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceRecord {
    #[serde(flatten)]
    pub frame: FaceFrame,
    /// Mean coverage over the face, in [0, 1].
    pub coverage: f64,
}

/// The box, the baked faces (any subset of six) and the metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct ReliefObject {
    pub relief_box: ReliefBox,
    pub source: SourceRecord,
    pub bake: BakeRecord,
    pub faces: BTreeMap<Face, ReliefTexture>,
    /// Second layers: per face (only those with any coverage), the next surface each texel's
    /// ray enters after leaving the first one, in the face's own frame and texel grid
    /// (docs/format.md, "Layers"). Empty for a one-layer bake.
    pub layers: BTreeMap<Face, ReliefTexture>,
}

impl ReliefObject {
    pub fn frame(&self, face: Face) -> FaceFrame {
        self.relief_box.frame(face)
    }

    /// Texture bytes resident in memory for all faces and layers.
    pub fn byte_size(&self) -> usize {
        self.faces.values().chain(self.layers.values()).map(ReliefTexture::byte_size).sum()
    }
}
