//! The renderer's error type.

use std::path::PathBuf;

/// Everything that can go wrong while setting up the GPU or rendering.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter: on a machine without a GPU, install Mesa's software Vulkan driver.
    #[error(
        "no graphics adapter found ({0}). Install a Vulkan driver; on a machine without a GPU use Mesa's software driver \
         (lavapipe): on Debian and Ubuntu `apt-get install -y mesa-vulkan-drivers libvulkan1`"
    )]
    NoAdapter(String),
    #[error("could not open the graphics device on {adapter}: {message}")]
    Device { adapter: String, message: String },
    #[error("invalid render size {width}x{height}: {why}")]
    BadSize { width: u32, height: u32, why: String },
    #[error("{0}")]
    Invalid(String),
    #[error("reading back the rendered image failed: {0}")]
    Readback(String),
    #[error("{path}: {message}")]
    Write { path: PathBuf, message: String },
    #[error("window: {0}")]
    Window(String),
}

pub type Result<T, E = RenderError> = std::result::Result<T, E>;
