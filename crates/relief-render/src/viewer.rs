//! The interactive viewer behind `relief view` (winit 0.30).
//!
//! Left drag orbits the camera, the wheel zooms, right drag (or shift + left drag) moves the
//! light around the object. Keys: `V` / `1`–`6` switch the pre-warp variant (6: gpu), `R` toggles
//! GPU ray-marching of the baked faces (32 + 6 steps) instead of the pre-warp, `M` toggles
//! between the relief object and the mesh (when one was given), `B` draws both, `Esc`
//! quits. The title shows the variant, what is drawn and the frame time split.

use std::sync::Arc;
use std::time::Instant;

use glam::{DMat4, DVec3, Vec3};
use relief_core::ReliefObject;
use relief_mesh::Mesh;
use relief_warp::Variant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, ModifiersState, NamedKey};
use winit::window::{Window, WindowId};

use crate::camera::{framing_distance, orbit_direction, Camera};
use crate::device::Gpu;
use crate::error::{RenderError, Result};
use crate::lighting::{Light, Material};
use crate::raymarch::RayMarch;
use crate::renderer::{FrameSpec, Renderer};
use crate::target::{DepthBuffer, Views};

/// What to show.
pub struct ViewerOptions {
    pub object: Arc<ReliefObject>,
    pub mesh: Option<Mesh>,
    /// The initial variant; `None`: the adapter's default ([`Gpu::default_variant`]).
    pub variant: Option<Variant>,
    pub material: Material,
    pub fov_y_deg: f64,
    pub size: (u32, u32),
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Show {
    Relief,
    Mesh,
    Both,
}

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    renderer: Renderer,
    depth: DepthBuffer,
}

struct App {
    options: ViewerOptions,
    instance: wgpu::Instance,
    state: Option<State>,
    error: Option<RenderError>,
    azimuth: f64,
    elevation: f64,
    distance: f64,
    light_azimuth: f64,
    light_elevation: f64,
    variant: Variant,
    raymarch: bool,
    show: Show,
    cursor: (f64, f64),
    orbiting: bool,
    lighting: bool,
    modifiers: ModifiersState,
    frame_ms: f64,
    last_title: Instant,
}

/// Open a window and run until it is closed.
pub fn run(options: ViewerOptions) -> Result<()> {
    let event_loop = EventLoop::new().map_err(RenderError::NoDisplay)?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let display = event_loop.owned_display_handle();
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY | wgpu::Backends::GL);
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends,
        ..wgpu::InstanceDescriptor::new_with_display_handle(Box::new(display))
    });
    let variant = options.variant.unwrap_or(Variant::OnePass);
    let mut app = App {
        options,
        instance,
        state: None,
        error: None,
        azimuth: 30.0,
        elevation: 20.0,
        distance: 0.0,
        light_azimuth: 0.0,
        light_elevation: 45.0,
        variant,
        raymarch: false,
        show: Show::Relief,
        cursor: (0.0, 0.0),
        orbiting: false,
        lighting: false,
        modifiers: ModifiersState::empty(),
        frame_ms: 0.0,
        last_title: Instant::now(),
    };
    event_loop.run_app(&mut app).map_err(RenderError::EventLoop)?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl App {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let (w, h) = self.options.size;
        let attrs = Window::default_attributes()
            .with_title("relief view")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(event_loop.create_window(attrs).map_err(RenderError::CreateWindow)?);
        let surface = self.instance.create_surface(window.clone()).map_err(RenderError::CreateSurface)?;
        let gpu = Gpu::for_surface(self.instance.clone(), &surface)?;
        if self.options.variant.is_none() {
            self.variant = gpu.default_variant();
        }
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .ok_or(RenderError::SurfaceUnsupported)?;
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&gpu.device, &config);
        let mut renderer = Renderer::new(&gpu);
        renderer.add_relief(self.options.object.clone(), DMat4::IDENTITY)?;
        if let Some(mesh) = &self.options.mesh {
            renderer.add_mesh(mesh, DMat4::IDENTITY);
        }
        let b = renderer.relief_bounds().unwrap_or(crate::camera::Bounds {
            centre: DVec3::ZERO,
            radius: 1.0,
        });
        self.distance = framing_distance(b.radius, self.options.fov_y_deg, config.width as f64 / config.height as f64);
        let depth = DepthBuffer::new(&gpu, config.width, config.height);
        self.state = Some(State {
            window,
            surface,
            config,
            gpu,
            renderer,
            depth,
        });
        Ok(())
    }

    fn spec(&self, s: &State) -> FrameSpec {
        let b = s.renderer.bounds().unwrap_or(crate::camera::Bounds {
            centre: DVec3::ZERO,
            radius: 1.0,
        });
        let target = s.renderer.relief_bounds().map_or(DVec3::ZERO, |r| r.centre);
        let eye = target + self.distance * orbit_direction(self.azimuth, self.elevation);
        let camera = Camera::look_at(eye, target, self.options.fov_y_deg, b);
        let mut spec = FrameSpec::new(camera);
        spec.lights = vec![Light::directional(
            orbit_direction(self.light_azimuth, self.light_elevation).as_vec3(),
            Vec3::ONE,
        )];
        spec.material = self.options.material;
        spec.variant = self.variant;
        spec.raymarch = self.raymarch.then(RayMarch::default);
        spec.draw_reliefs = self.show != Show::Mesh;
        spec.draw_meshes = self.show != Show::Relief;
        spec.background = [0.08, 0.08, 0.1, 1.0];
        spec
    }

    fn redraw(&mut self) -> Result<()> {
        let Some(s) = self.state.as_ref() else { return Ok(()) };
        let spec = self.spec(s);
        let s = self.state.as_mut().unwrap();
        let frame = match s.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            _ => {
                s.surface.configure(&s.gpu.device, &s.config);
                return Ok(());
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let views = Views {
            color: &view,
            color_format: s.config.format,
            gbuffer: None,
            depth: &s.depth.view,
            width: s.config.width,
            height: s.config.height,
        };
        let report = s.renderer.render_views(views, &spec)?;
        s.gpu.queue.present(frame);
        let ms = report.timings.frame_s * 1e3;
        self.frame_ms = if self.frame_ms == 0.0 { ms } else { 0.9 * self.frame_ms + 0.1 * ms };
        if self.last_title.elapsed().as_secs_f64() > 0.25 {
            self.last_title = Instant::now();
            let what = match self.show {
                Show::Relief => "relief",
                Show::Mesh => "mesh",
                Show::Both => "relief + mesh",
            };
            let t = report.timings;
            s.window.set_title(&format!(
                "relief view: {what}, {} | {:.1} ms (warp {:.1}, upload {:.1}, draw {:.1}) | level {}-{}, {} of {} faces warped | V/1-6 variant, R ray-march, M mesh, B both",
                if self.raymarch {
                    "raymarch".to_string()
                } else {
                    format!("variant {}", self.variant)
                },
                self.frame_ms,
                t.warp_s * 1e3,
                t.upload_s * 1e3,
                t.draw_s * 1e3,
                report.lod_range[0],
                report.lod_range[1],
                report.faces_warped,
                report.faces_drawn
            ));
        }
        Ok(())
    }

    fn key(&mut self, key: &Key) {
        if let Key::Character(c) = key {
            match c.as_str() {
                "v" | "V" => {
                    let i = Variant::NAMED.iter().position(|&v| v == self.variant).unwrap_or(0);
                    self.variant = Variant::NAMED[(i + 1) % Variant::NAMED.len()];
                    self.raymarch = false;
                }
                "1" | "2" | "3" | "4" | "5" | "6" => {
                    self.variant = Variant::NAMED[c.parse::<usize>().unwrap() - 1];
                    self.raymarch = false;
                }
                "r" | "R" => self.raymarch = !self.raymarch,
                "m" | "M" if self.options.mesh.is_some() => self.show = if self.show == Show::Relief { Show::Mesh } else { Show::Relief },
                "b" | "B" if self.options.mesh.is_some() => self.show = Show::Both,
                _ => {}
            }
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_none() {
            if let Err(e) = self.init(event_loop) {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(s) = self.state.as_mut() {
                    s.config.width = size.width.max(1);
                    s.config.height = size.height.max(1);
                    s.surface.configure(&s.gpu.device, &s.config);
                    s.depth = DepthBuffer::new(&s.gpu, s.config.width, s.config.height);
                }
            }
            WindowEvent::ModifiersChanged(m) => self.modifiers = m.state(),
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                match button {
                    MouseButton::Left if self.modifiers.shift_key() => self.lighting = down,
                    MouseButton::Left => self.orbiting = down,
                    MouseButton::Right => self.lighting = down,
                    _ => {}
                }
                if !down {
                    self.orbiting = false;
                    self.lighting = false;
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (dx, dy) = (position.x - self.cursor.0, position.y - self.cursor.1);
                self.cursor = (position.x, position.y);
                if self.orbiting {
                    self.azimuth -= 0.4 * dx;
                    self.elevation = (self.elevation + 0.4 * dy).clamp(-89.0, 89.0);
                } else if self.lighting {
                    self.light_azimuth -= 0.5 * dx;
                    self.light_elevation = (self.light_elevation + 0.5 * dy).clamp(-89.0, 89.0);
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                self.distance = (self.distance * 0.9f64.powf(steps)).max(f64::MIN_POSITIVE);
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                if event.logical_key == Key::Named(NamedKey::Escape) {
                    event_loop.exit();
                } else {
                    self.key(&event.logical_key);
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw() {
                    self.error = Some(e);
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(s) = &self.state {
            s.window.request_redraw();
        }
    }
}
