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

/// `message` on one line: trailing white space trimmed and every control character left
/// escaped (`\n`, `\r`, `\u{1b}`), so that a decoder's message or text quoted from a
/// hostile file cannot break an error's single line. Every reader's errors go through it.
pub fn one_line(message: &str) -> String {
    let message = message.trim_end();
    if !message.chars().any(char::is_control) {
        return message.to_string();
    }
    message
        .chars()
        .flat_map(|c| {
            let escaped: Vec<char> = if c.is_control() { c.escape_default().collect() } else { vec![c] };
            escaped
        })
        .collect()
}

impl AssetError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        AssetError::Io {
            path: path.into(),
            error: source,
        }
    }
    /// A face image that did not decode, the decoder's message on one line.
    pub(crate) fn image(path: impl Into<PathBuf>, error: impl std::fmt::Display) -> Self {
        AssetError::Image {
            path: path.into(),
            message: one_line(&error.to_string()),
        }
    }
    pub(crate) fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        AssetError::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
}
