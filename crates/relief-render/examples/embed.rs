//! Another wgpu application that draws a relief object into its own frame with its own
//! camera: it opens its own device, clears and draws its own ground plane with its own
//! pipeline, then lets relief draw the object over it, depth tested against the ground.
//!
//! `cargo run --release -p relief-render --example embed -- ASSET.relief OUT.png`

use std::sync::Arc;

use relief_render::glam::{DMat4, DVec3, Mat4, Vec3};
use relief_render::{Bounds, Camera, FrameSpec, Gpu, Renderer, Views, DEPTH_FORMAT};

/// The application's ground: a square under the object, its corners and camera written in.
fn ground_shader(view_proj: Mat4, lo: Vec3, hi: Vec3) -> String {
    let m = view_proj.to_cols_array().map(|v| format!("{v:?}")).join(", ");
    let (x0, x1, z0, z1, y) = (lo.x - 2.0, hi.x + 2.0, lo.z - 2.0, hi.z + 2.0, lo.y);
    format!(
        "@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {{
           let c = array(vec2({x0:?}, {z0:?}), vec2({x0:?}, {z1:?}), vec2({x1:?}, {z1:?}), vec2({x0:?}, {z0:?}), vec2({x1:?}, {z1:?}), vec2({x1:?}, {z0:?}));
           return mat4x4<f32>({m}) * vec4<f32>(c[i].x, {y:?}, c[i].y, 1.0); }}
         @fragment fn fs() -> @location(0) vec4<f32> {{ return vec4<f32>(0.25, 0.22, 0.18, 1.0); }}"
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, asset, out] = args.as_slice() else {
        return Err("usage: embed ASSET.relief OUT.png".into());
    };
    let (w, h, format) = (640u32, 400u32, wgpu::TextureFormat::Rgba8UnormSrgb);
    // The application's own device; relief needs nothing beyond the defaults.
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
        ..Default::default()
    }))?;
    let size = wgpu::Extent3d {
        width: w,
        height: h,
        depth_or_array_layers: 1,
    };
    let texture = |format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let color = texture(format, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
    let depth = texture(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
    let (color_view, depth_view) = (color.create_view(&Default::default()), depth.create_view(&Default::default()));

    // Its own camera and its own pass: a sky clear and a ground plane under the object.
    let object = Arc::new(relief_core::read_asset(std::path::Path::new(asset))?);
    let (lo, hi) = (object.origin + object.relief_box.min, object.origin + object.relief_box.max());
    let bounds = Bounds::from_box(lo - DVec3::splat(hi.distance(lo)), hi + DVec3::splat(hi.distance(lo)));
    let centre = 0.5 * (lo + hi);
    let camera = Camera::look_at(centre + DVec3::new(1.2, 0.7, 1.6) * hi.distance(lo), centre, 40.0, bounds);
    let view_proj = (camera.projection(w as f64 / h as f64) * camera.view()).as_mat4();
    let (lo, hi) = (lo.as_vec3(), hi.as_vec3());
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(ground_shader(view_proj, lo, hi).into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: None,
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(format.into())],
        }),
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        multiview_mask: None,
        cache: None,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let color_ops = wgpu::Operations {
            load: wgpu::LoadOp::Clear(wgpu::Color {
                r: 0.4,
                g: 0.6,
                b: 0.9,
                a: 1.0,
            }),
            store: wgpu::StoreOp::Store,
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &color_view,
                depth_slice: None,
                resolve_target: None,
                ops: color_ops,
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&pipeline);
        pass.draw(0..6, 0..1);
    }
    queue.submit([enc.finish()]);

    // relief draws the object into the same attachments, with the same camera, not clearing.
    let gpu = Gpu::from_device(instance, adapter, device, queue);
    let mut renderer = Renderer::new(&gpu);
    renderer.add_relief(object, DMat4::IDENTITY)?;
    let mut spec = FrameSpec::new(camera);
    spec.clear = false;
    let views = Views {
        color: &color_view,
        color_format: format,
        gbuffer: None,
        depth: &depth_view,
        width: w,
        height: h,
    };
    let report = renderer.render_views(views, &spec)?;
    println!("relief drew {} faces in {:.2} ms", report.faces_drawn, report.timings.frame_s * 1e3);
    relief_render::output::write_png(std::path::Path::new(out), &relief_render::read_rgba8(&gpu, &color, w, h)?)?;
    Ok(())
}
