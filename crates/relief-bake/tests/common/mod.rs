//! What the bake's integration tests share: the source record of a generated mesh.

use relief_core::SourceRecord;

/// The source record of a mesh generated in a test (no file behind it).
pub fn source() -> SourceRecord {
    SourceRecord {
        file: "generated".into(),
        hash: "blake3:0".into(),
        triangles: 0,
    }
}
