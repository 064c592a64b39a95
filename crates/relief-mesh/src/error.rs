use std::path::PathBuf;

/// Import errors. Each names the file and the problem in one line.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{path}: {error}")]
    // The io::Error is part of the message, not a `source()`: a chain printer would repeat it.
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: unsupported file type: {message}")]
    Unsupported { path: PathBuf, message: String },
    #[error("{path}: malformed file: {message}")]
    Malformed { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

pub type Result<T, E = MeshError> = std::result::Result<T, E>;

impl MeshError {
    /// The same error with control characters in its message escaped, so that text
    /// quoted from a hostile file (a carriage return, say) cannot break the one line.
    pub(crate) fn on_one_line(self) -> MeshError {
        let clean = |message: String| relief_core::one_line(&message);
        match self {
            MeshError::Unsupported { path, message } => MeshError::Unsupported {
                path,
                message: clean(message),
            },
            MeshError::Malformed { path, message } => MeshError::Malformed {
                path,
                message: clean(message),
            },
            MeshError::Invalid { path, message } => MeshError::Invalid {
                path,
                message: clean(message),
            },
            io => io,
        }
    }
}
