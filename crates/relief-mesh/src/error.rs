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
