use std::path::PathBuf;

/// Everything that can go wrong reading or writing a relief asset. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    #[error("{path}: {error}")]
    // The io::Error is part of the message, not a `source()`: a chain printer would repeat it.
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: malformed manifest: {message}")]
    Manifest { path: PathBuf, message: String },
    #[error("{path}: unsupported format version {found} (this build reads versions 1 to {supported}; re-bake the model with this build)")]
    Version { path: PathBuf, found: String, supported: u32 },
    #[error("{path}: {message}")]
    Image { path: PathBuf, message: String },
    #[error("{path}: invalid data: {message}")]
    Invalid { path: PathBuf, message: String },
}

pub type Result<T, E = AssetError> = std::result::Result<T, E>;

impl AssetError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        AssetError::Io {
            path: path.into(),
            error: source,
        }
    }
    pub(crate) fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        AssetError::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
}
