//! A relief object: the box, its baked faces and where they came from.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::{Face, FaceFrame, ReliefBox, ReliefTexture};

/// The most depth layers a face keeps: its first surface and seven behind it.
pub const MAX_LAYERS: usize = 8;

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
    /// The most depth layers kept per face (1 to 8): the first surface and those behind it
    /// (`ReliefObject::layers`). Absent in manifests written before layers existed.
    #[serde(default = "one_layer")]
    pub layers: u32,
    /// With `relief bake --layers auto`: a layer behind was kept only if it covers at least
    /// this fraction of its face's texels (and so are all in front of it), from the fifth
    /// on only its surface an eye outside can see, and only if at least this fraction of
    /// the face is surface no other face's first four layers sample; 0 keeps every layer
    /// found, up to `layers`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub layer_min_fraction: f64,
    /// Extra base-colour texture given on the command line, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<String>,
    /// Version of the tool that baked it.
    pub tool: String,
}

fn one_layer() -> u32 {
    1
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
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
    /// Where the box's local frame has its origin, in the model file's coordinates (f64):
    /// the box, its faces and every depth are relative to it, as the mesh's positions
    /// were when it was baked (`relief_mesh::Mesh::origin`). Zero for a model near its
    /// file's origin.
    pub origin: DVec3,
    pub relief_box: ReliefBox,
    pub source: SourceRecord,
    pub bake: BakeRecord,
    pub faces: BTreeMap<Face, ReliefTexture>,
    /// The layers behind the first: per face (only those with any), layer 1, 2, … in
    /// order (index 0 holds layer 1), each the next surface a texel's ray enters after
    /// leaving the one in front, in the face's own frame and texel grid (docs/format.md,
    /// "Layers"). Empty for a one-layer bake.
    pub layers: BTreeMap<Face, Vec<ReliefTexture>>,
    /// Coarser levels of detail of every face and layer, keyed by (face, layer):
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
            .chain(self.layers.values().flatten())
            .chain(levels)
            .map(ReliefTexture::byte_size)
            .sum()
    }

    /// The base texture of a face's layer (0: first, 1: second, …), if baked.
    pub fn base(&self, face: Face, layer: u32) -> Option<&ReliefTexture> {
        match layer {
            0 => self.faces.get(&face),
            k => self.layers.get(&face)?.get(k as usize - 1),
        }
    }

    /// The layers a face has, the first included (0 if the face is not baked).
    pub fn layer_count(&self, face: Face) -> u32 {
        match self.faces.get(&face) {
            Some(_) => 1 + self.layers.get(&face).map_or(0, |l| l.len() as u32),
            None => 0,
        }
    }

    /// Every baked (face, layer) with its base texture: first layers, then layers behind
    /// (per face, nearest first).
    pub fn bases(&self) -> impl Iterator<Item = (Face, u32, &ReliefTexture)> + '_ {
        let first = self.faces.iter().map(|(&f, t)| (f, 0, t));
        let behind = self
            .layers
            .iter()
            .flat_map(|(&f, ls)| ls.iter().enumerate().map(move |(k, t)| (f, k as u32 + 1, t)));
        first.chain(behind)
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
