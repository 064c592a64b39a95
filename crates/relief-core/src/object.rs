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
    /// Coarser levels of detail of every face and layer, keyed by (face, layer 0 or 1):
    /// levels 1, 2, … (index 0 holds level 1), each on [`FaceFrame::level`] and made from
    /// the one before by the rule of `mip.rs` (docs/format.md, "Levels"). Empty until
    /// [`build_levels`](Self::build_levels) runs; the bake and the asset reader fill it.
    pub levels: BTreeMap<(Face, u32), Vec<ReliefTexture>>,
}

impl ReliefObject {
    pub fn frame(&self, face: Face) -> FaceFrame {
        self.relief_box.frame(face)
    }

    /// Texture bytes resident in memory for all faces, layers and levels.
    pub fn byte_size(&self) -> usize {
        let levels = self.levels.values().flatten();
        self.faces
            .values()
            .chain(self.layers.values())
            .chain(levels)
            .map(ReliefTexture::byte_size)
            .sum()
    }

    /// The base texture of a face's layer (0: first, 1: second), if baked.
    pub fn base(&self, face: Face, layer: u32) -> Option<&ReliefTexture> {
        match layer {
            0 => self.faces.get(&face),
            1 => self.layers.get(&face),
            _ => None,
        }
    }

    /// Every baked (face, layer) with its base texture: first layers, then second layers.
    pub fn bases(&self) -> impl Iterator<Item = (Face, u32, &ReliefTexture)> + '_ {
        let first = self.faces.iter().map(|(&f, t)| (f, 0, t));
        first.chain(self.layers.iter().map(|(&f, t)| (f, 1, t)))
    }

    /// The levels a face's layer has, the base included (0 if the layer is not baked).
    pub fn level_count(&self, face: Face, layer: u32) -> u32 {
        match self.base(face, layer) {
            Some(_) => 1 + self.levels.get(&(face, layer)).map_or(0, |l| l.len() as u32),
            None => 0,
        }
    }

    /// Level `level` of a face's layer: its frame and texture, if there is one.
    pub fn level(&self, face: Face, layer: u32, level: u32) -> Option<(FaceFrame, &ReliefTexture)> {
        let tex = match level {
            0 => self.base(face, layer)?,
            k => self.levels.get(&(face, layer))?.get(k as usize - 1)?,
        };
        Some((self.frame(face).level(level), tex))
    }

    /// Make the levels of detail of every face and layer from its base (replacing any).
    /// Faces are independent; the result does not depend on the order or thread count.
    pub fn build_levels(&mut self) {
        let levels = self
            .bases()
            .map(|(face, layer, tex)| ((face, layer), crate::mip::pyramid(&self.frame(face), tex)))
            .collect();
        self.levels = levels;
    }
}
