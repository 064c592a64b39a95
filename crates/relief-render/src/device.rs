//! One set-up path for the GPU, headless (offscreen targets read back to images) or with a
//! window surface.
//!
//! The instance tries the native backends first (Vulkan, Metal, DX12) and falls back to GL;
//! `WGPU_BACKEND=vulkan|gl|…` overrides the choice. On a machine without a GPU, Mesa's
//! software Vulkan driver (lavapipe, `mesa-vulkan-drivers` on Debian and Ubuntu) is a
//! complete WebGPU-compliant adapter; with no adapter at all the error says what to install.

use relief_warp::Variant;
use serde::Serialize;

use crate::error::{AdapterTries, RenderError, Result};

/// What adapter a render ran on, for reports (`relief render --json`).
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
}

impl AdapterSummary {
    fn of(adapter: &wgpu::Adapter) -> AdapterSummary {
        let info = adapter.get_info();
        AdapterSummary {
            name: info.name,
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver,
            driver_info: info.driver_info,
        }
    }

    /// Whether this is a CPU rasterizer such as llvmpipe/lavapipe.
    pub fn is_software(&self) -> bool {
        self.device_type == "Cpu"
    }
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {})", self.name, self.backend, self.device_type)
    }
}

/// The device and queue every renderer in this crate draws with.
#[derive(Clone, Debug)]
pub struct Gpu {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub summary: AdapterSummary,
}

impl Gpu {
    /// The pre-warp variant drawn when none is asked for: [`Variant::Gpu`] on a hardware
    /// adapter, where the CPU warp would make the GPU wait; on a software one (lavapipe),
    /// which shares the CPU, the most accurate CPU variant by the eval, one-pass.
    pub fn default_variant(&self) -> Variant {
        if self.summary.is_software() {
            Variant::OnePass
        } else {
            Variant::Gpu
        }
    }

    /// A device for offscreen rendering; needs no display.
    pub fn headless() -> Result<Gpu> {
        let (instance, adapter) = Self::adapter(
            |backends| {
                wgpu::Instance::new(wgpu::InstanceDescriptor {
                    backends,
                    ..wgpu::InstanceDescriptor::new_without_display_handle()
                })
            },
            None,
        )?;
        Self::open(instance, adapter)
    }

    /// A device able to present to `surface` (created from `instance`).
    pub fn for_surface(instance: wgpu::Instance, surface: &wgpu::Surface<'_>) -> Result<Gpu> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(surface),
            force_fallback_adapter: false,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter {
            tries: AdapterTries(vec![e]),
        })?;
        Self::open(instance, adapter)
    }

    /// The backends to try, in order: `WGPU_BACKEND` if set, else native first, then GL.
    pub fn backend_order() -> Vec<wgpu::Backends> {
        match wgpu::Backends::from_env() {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::GL],
        }
    }

    fn adapter(
        make: impl Fn(wgpu::Backends) -> wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<(wgpu::Instance, wgpu::Adapter)> {
        let mut errors = Vec::new();
        for backends in Self::backend_order() {
            let instance = make(backends);
            match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                compatible_surface: surface,
                force_fallback_adapter: false,
                ..Default::default()
            })) {
                Ok(adapter) => return Ok((instance, adapter)),
                Err(e) => errors.push(e),
            }
        }
        Err(RenderError::NoAdapter {
            tries: AdapterTries(errors),
        })
    }

    /// Wrap a device another application made, to draw relief objects with it. The device
    /// needs no features beyond wgpu's defaults and the downlevel default limits.
    pub fn from_device(instance: wgpu::Instance, adapter: wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Gpu {
        Gpu {
            summary: AdapterSummary::of(&adapter),
            instance,
            adapter,
            device,
            queue,
        }
    }

    fn open(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<Gpu> {
        let summary = AdapterSummary::of(&adapter);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("relief"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|source| RenderError::Device {
            adapter: Box::new(summary.clone()),
            source,
        })?;
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
            summary,
        })
    }

    /// Largest texture side the device accepts.
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }

    /// Block until all submitted work is done.
    pub fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(RenderError::Poll)
    }
}
