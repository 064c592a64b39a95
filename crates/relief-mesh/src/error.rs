use std::path::PathBuf;

/// Import errors. Each names the file and the problem in one line.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: unsupported file type: {message}")]
    Unsupported { path: PathBuf, message: String },
    #[error("{path}: malformed file: {message}")]
    Malformed { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

pub type Result<T, E = MeshError> = std::result::Result<T, E>;
