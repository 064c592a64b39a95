//! The renderer's error type: one variant per thing that can go wrong, carrying what went
//! wrong in typed fields, each message one line.
//!
//! The messages speak of the renderer's inputs (the camera, the lights, a face's texture),
//! never of command-line flags: the binary names its flags where it reports them.

use std::path::PathBuf;

use relief_core::Face;

use crate::AdapterSummary;

/// Everything that can go wrong while setting up the GPU or rendering.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter: on a machine without a GPU, install Mesa's software Vulkan driver.
    #[error(
        "no graphics adapter found ({tries}). Install a Vulkan driver; on a machine without a GPU use Mesa's software driver \
         (lavapipe): on Debian and Ubuntu `apt-get install -y mesa-vulkan-drivers libvulkan1`"
    )]
    NoAdapter { tries: AdapterTries },
    /// The adapter refused to open a device with the limits the renderer needs.
    #[error("could not open the graphics device on {adapter}: {source}")]
    Device {
        adapter: Box<AdapterSummary>,
        #[source]
        source: wgpu::RequestDeviceError,
    },
    /// An output size the renderer or the device cannot draw.
    #[error("invalid render size {width}x{height}: {why}")]
    BadSize { width: u32, height: u32, why: SizeProblem },

    /// A relief object's model matrix is singular or not finite.
    #[error("the relief object's model matrix is not invertible")]
    ModelMatrix,
    /// A baked face's texture does not have the size its box gives it.
    #[error("face {face}: texture is {width}x{height} but the box needs {box_width}x{box_height}")]
    FaceTexture {
        face: Face,
        width: u32,
        height: u32,
        box_width: u32,
        box_height: u32,
    },
    /// A face's largest warped target does not fit the device's textures.
    #[error("face {face}: a warped target of {width}x{height} exceeds the device's {max_side} texels per side")]
    TargetTooLarge {
        face: Face,
        width: u32,
        height: u32,
        max_side: u32,
    },

    /// The camera's eye, target or up vector is not finite.
    #[error("the camera position is not finite")]
    CameraNotFinite,
    #[error("the camera's eye and target coincide")]
    EyeOnTarget,
    #[error("field of view {degrees} is not between 0 and 180 degrees")]
    FieldOfView { degrees: f64 },
    #[error("bad clip planes near {near} far {far}")]
    ClipPlanes { near: f64, far: f64 },
    #[error("at most {max} lights are supported, {given} given", max = crate::MAX_LIGHTS)]
    TooManyLights { given: usize },
    #[error("ray-march linear steps {steps} must be between 1 and {max}", max = crate::RayMarch::MAX_LINEAR_STEPS)]
    LinearSteps { steps: u32 },
    #[error("ray-march binary steps {steps} must be at most {max}", max = crate::RayMarch::MAX_BINARY_STEPS)]
    BinarySteps { steps: u32 },
    #[error("the reuse tolerance {px} px is not a finite number ≥ 0")]
    ReuseTolerance { px: f64 },
    #[error("the LOD bias {bias} is not finite")]
    LodBias { bias: f64 },

    /// Waiting for the GPU to finish its work failed.
    #[error("reading back the rendered image failed: {0}")]
    Poll(#[source] wgpu::PollError),
    /// Mapping the read-back buffer failed.
    #[error("reading back the rendered image failed: {0}")]
    Map(#[source] wgpu::BufferAsyncError),
    /// The mapped read-back buffer could not be viewed.
    #[error("reading back the rendered image failed: {0}")]
    MapRange(#[source] wgpu::MapRangeError),
    /// The read-back's callback was dropped without answering.
    #[error("reading back the rendered image failed: the buffer mapping never answered")]
    MapDropped,
    /// The bytes read back do not make an image of the target's size.
    #[error("reading back the rendered image failed: {bytes} bytes do not make a {width}x{height} RGBA8 image")]
    ReadbackSize { width: u32, height: u32, bytes: usize },

    #[error("{path}: {message}")]
    Write { path: PathBuf, message: String },

    /// No event loop: most often no display to open a window on.
    #[error("window: {0} (is a display available? set DISPLAY or WAYLAND_DISPLAY)")]
    NoDisplay(#[source] winit::error::EventLoopError),
    /// The window's event loop stopped with an error.
    #[error("window: {0}")]
    EventLoop(#[source] winit::error::EventLoopError),
    #[error("window: {0}")]
    CreateWindow(#[source] winit::error::OsError),
    #[error("window: {0}")]
    CreateSurface(#[source] wgpu::CreateSurfaceError),
    /// The window's surface has no configuration the adapter supports.
    #[error("window: the surface is not supported by the adapter")]
    SurfaceUnsupported,
}

/// Why an output size was refused ([`RenderError::BadSize`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SizeProblem {
    #[error("both sides must be at least 1 pixel")]
    Empty,
    /// A side above the device's largest 2-D texture.
    #[error("the device allows at most {max_side} pixels per side")]
    OverDeviceLimit { max_side: u32 },
    /// A supersampling factor outside 1 to [`MAX_SUPERSAMPLE`].
    #[error("supersampling factor {factor} is not in 1..={max}", max = MAX_SUPERSAMPLE)]
    Supersample { factor: u32 },
}

/// The most samples per pixel along each axis a target draws.
pub const MAX_SUPERSAMPLE: u32 = 8;

/// What each request for an adapter answered ([`RenderError::NoAdapter`]), one per backend
/// set tried ([`Gpu::backend_order`](crate::Gpu::backend_order)) in that order; shown joined
/// by `; `.
#[derive(Debug)]
pub struct AdapterTries(pub Vec<wgpu::RequestAdapterError>);

impl std::fmt::Display for AdapterTries {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, e) in self.0.iter().enumerate() {
            if k > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

pub type Result<T, E = RenderError> = std::result::Result<T, E>;
