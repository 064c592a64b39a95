//! Drawing one frame: the globals (camera-relative view, lights, material) and every
//! object's per-frame uniforms written, one render pass encoded (meshes, then relief face
//! quads or ray-marched boxes), submitted, and waited for.
//!
//! What is drawn was chosen and uploaded before (`schedule.rs`); the layouts and pipelines
//! are `pipelines.rs`'s.

use std::time::Instant;

use glam::Vec3;

use crate::error::Result;
use crate::lighting::{LightRaw, MAX_LIGHTS};
use crate::raymarch::{MarchParamsRaw, Search};
use crate::relief_gpu::Prepared;
use crate::target::Views;

use super::frame::FrameSpec;
use super::Core;

/// The globals uniform, as the WGSL lighting module declares it.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct GlobalsRaw {
    view: [[f32; 4]; 4],
    proj: [[f32; 4]; 4],
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    ambient: [f32; 4],
    material: [f32; 4],
    lights: [LightRaw; MAX_LIGHTS],
}

impl Core {
    /// Encode and submit the frame, then wait for the GPU; returns the seconds it took.
    pub(super) fn draw(&self, views: Views<'_>, spec: &FrameSpec, prepared: &Prepared, set: usize) -> Result<f64> {
        let start = Instant::now();
        let pipes = self.pipelines_for(views, spec.lights.len());
        let aspect = views.width as f64 / views.height as f64;
        let cam = &spec.camera;
        // Camera-relative: the GPU sees the world with the eye at its origin, so it gets the
        // view's rotation alone, models with the eye subtracted in f64, and a zero eye.
        let (view, proj) = (cam.rotation(), cam.projection(aspect));
        let mut lights = [LightRaw::default(); MAX_LIGHTS];
        for (raw, l) in lights.iter_mut().zip(&spec.lights) {
            *raw = l.raw(cam.eye);
        }
        let m = spec.material;
        let globals = GlobalsRaw {
            view: view.as_mat4().to_cols_array_2d(),
            proj: proj.as_mat4().to_cols_array_2d(),
            view_proj: (proj * view).as_mat4().to_cols_array_2d(),
            eye: [0.0, 0.0, 0.0, 1.0],
            ambient: (Vec3::splat(m.ambient)).extend(0.0).to_array(),
            // The fourth is unused: the light count is the pipelines' (`LIGHTS`).
            material: [m.diffuse, m.specular, m.shininess.max(1e-3), 0.0],
            lights,
        };
        let queue = &self.gpu.queue;
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        if spec.draw_meshes {
            for mesh in &self.meshes {
                mesh.update(queue, cam);
            }
        }
        if spec.draw_reliefs {
            for (ri, relief) in self.reliefs.iter().enumerate() {
                let drawn = prepared.faces.iter().filter(|f| f.0 == ri).map(|f| f.1);
                match (&spec.raymarch, &self.marches[ri]) {
                    (Some(_), Some(march)) => march.update(queue, relief, cam),
                    (Some(_), None) => {}
                    (None, _) => relief.update_models(queue, cam, set, drawn),
                }
            }
        }
        if let Some(m) = &spec.raymarch {
            queue.write_buffer(&self.march_params, 0, bytemuck::bytes_of(&MarchParamsRaw::new(m)));
        }
        let mut enc = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        {
            let bg = spec.background;
            let attachments = [
                Some(wgpu::RenderPassColorAttachment {
                    view: views.color,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: if spec.clear {
                            wgpu::LoadOp::Clear(wgpu::Color {
                                r: bg[0],
                                g: bg[1],
                                b: bg[2],
                                a: bg[3],
                            })
                        } else {
                            wgpu::LoadOp::Load
                        },
                        store: wgpu::StoreOp::Store,
                    },
                }),
                views.gbuffer.map(|g| wgpu::RenderPassColorAttachment {
                    view: g,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: if spec.clear {
                            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                        } else {
                            wgpu::LoadOp::Load
                        },
                        store: wgpu::StoreOp::Store,
                    },
                }),
            ];
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: views.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: if spec.clear { wgpu::LoadOp::Clear(1.0) } else { wgpu::LoadOp::Load },
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.globals_bg, &[]);
            if spec.draw_meshes && !self.meshes.is_empty() {
                pass.set_pipeline(&pipes.mesh);
                for mesh in &self.meshes {
                    pass.set_bind_group(1, &mesh.object, &[]);
                    pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    for (range, material) in &mesh.groups {
                        pass.set_bind_group(2, material, &[]);
                        pass.draw_indexed(range.clone(), 0, 0..1);
                    }
                }
            }
            if let (true, Some(m), false) = (spec.draw_reliefs, &spec.raymarch, prepared.faces.is_empty()) {
                // One draw per object with a visible face: the box's sides facing the eye (36
                // vertices), every visible face's height field marched per fragment.
                pass.set_pipeline(&pipes.raymarch[usize::from(m.search == Search::Texels)]);
                pass.set_bind_group(2, &self.march_params_bg, &[]);
                let mut last = usize::MAX;
                for &(ri, _) in &prepared.faces {
                    if ri == last {
                        continue;
                    }
                    last = ri;
                    let march = self.marches[ri].as_ref().expect("ray-march textures are uploaded before drawing");
                    pass.set_bind_group(1, &march.bind_group, &[]);
                    pass.draw(0..36, 0..1);
                }
            } else if spec.draw_reliefs && !prepared.faces.is_empty() {
                pass.set_pipeline(&pipes.relief);
                for &(ri, fi) in &prepared.faces {
                    let fs = &self.reliefs[ri].faces[fi].sets[set];
                    pass.set_bind_group(1, &fs.bind_group(), &[]);
                    // One instance per row band of the quad (quad_bands::covered_quad).
                    pass.draw(0..4, 0..fs.band_count());
                }
            }
        }
        queue.submit([enc.finish()]);
        self.gpu.wait()?;
        Ok(start.elapsed().as_secs_f64())
    }
}
