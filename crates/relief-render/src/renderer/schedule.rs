//! A frame's CPU part and the order of frames: choosing and pre-warping the visible faces
//! (or, for the ray-march, only choosing them), uploading the warped images, and the two
//! schedules ([`Schedule`]): `Sequential` does warp → upload → draw → wait per frame;
//! `Overlapped` warps and uploads frame n+1 on a worker thread (into the other texture set)
//! while the main thread draws frame n and waits for the GPU (Fonseca's parallel scheme).
//!
//! The warp itself is relief-warp's and the upload `relief_gpu.rs`'s; the draw is `draw.rs`'s.

use std::time::Instant;

use relief_warp::{Variant, Warper};

use crate::error::Result;
use crate::gpu_warp::WarpPipelines;
use crate::lod::pixel_angle;
use crate::relief_gpu::{visible_faces, warp_and_upload, Prepared, WarpSpec};
use crate::reuse::corner_pixel_angle;
use crate::target::{Target, Views};

use super::frame::{FrameReport, FrameSpec, Schedule};
use super::{check_spec, Core, Renderer};

impl Renderer {
    /// Render one frame into an offscreen target (sequentially) and wait for it.
    pub fn render(&mut self, target: &Target, spec: &FrameSpec) -> Result<FrameReport> {
        self.render_views(target.views(), spec)
    }

    /// Render one frame into the given attachments (a window's surface, for example).
    pub fn render_views(&mut self, views: Views<'_>, spec: &FrameSpec) -> Result<FrameReport> {
        check_spec(spec)?;
        self.core
            .ensure_pipelines(views.color_format, views.gbuffer.is_some(), spec.lights.len());
        let start = Instant::now();
        let Renderer {
            core, warpers, prepared, ..
        } = self;
        let prep = &mut prepared[0];
        if spec.draw_reliefs && spec.raymarch.is_some() {
            core.ensure_marches();
        }
        prepare(core, warpers, 0, spec, (views.width, views.height), prep);
        let draw_s = core.draw(views, spec, prep, 0)?;
        Ok(FrameReport::new(
            spec,
            prep,
            draw_s,
            start.elapsed().as_secs_f64(),
            core.mesh_triangles(),
        ))
    }

    /// Render a camera path, one frame per spec, waiting for the GPU after each frame. With
    /// [`Schedule::Overlapped`], frame n+1 is warped and uploaded on a worker thread while
    /// frame n is drawn. `after_frame` sees each frame's report (e.g. to read the target back).
    pub fn render_path(
        &mut self,
        target: &Target,
        specs: &[FrameSpec],
        schedule: Schedule,
        mut after_frame: impl FnMut(usize, &FrameReport),
    ) -> Result<Vec<FrameReport>> {
        for s in specs {
            check_spec(s)?;
        }
        let views = target.views();
        for s in specs {
            self.core
                .ensure_pipelines(views.color_format, views.gbuffer.is_some(), s.lights.len());
        }
        if specs.iter().any(|s| s.draw_reliefs && s.raymarch.is_some()) {
            self.core.ensure_marches();
        }
        let mut reports = Vec::with_capacity(specs.len());
        if schedule == Schedule::Sequential {
            for (i, s) in specs.iter().enumerate() {
                let r = self.render_views(views, s)?;
                after_frame(i, &r);
                reports.push(r);
            }
            return Ok(reports);
        }
        let Renderer {
            core, warpers, prepared, ..
        } = self;
        let core: &Core = core;
        let size = (views.width, views.height);
        let prepare = |ws: &mut [[Warper; 2]], set: usize, spec: &FrameSpec, out: &mut Prepared| prepare(core, ws, set, spec, size, out);
        if let Some(first) = specs.first() {
            prepare(warpers, 0, first, &mut prepared[0]);
        }
        for (i, spec) in specs.iter().enumerate() {
            let set = i % 2;
            let start = Instant::now();
            let [p0, p1] = prepared;
            let (this, next) = if set == 0 { (&*p0, p1) } else { (&*p1, p0) };
            let draw_s = std::thread::scope(|scope| {
                let worker = specs.get(i + 1).map(|next_spec| {
                    let ws = &mut *warpers;
                    let next = &mut *next;
                    scope.spawn(move || prepare(ws, 1 - set, next_spec, next))
                });
                let d = core.draw(views, spec, this, set);
                if let Some(w) = worker {
                    w.join().expect("warp worker panicked");
                }
                d
            })?;
            let r = FrameReport::new(spec, this, draw_s, start.elapsed().as_secs_f64(), core.mesh_triangles());
            after_frame(i, &r);
            reports.push(r);
        }
        Ok(reports)
    }
}

/// A frame's CPU part into texture set `set`, the same for both schedules: for the
/// ray-march only the visible faces; else the faces pre-warped by the relief's warpers of
/// that set (`warpers[relief][set]`) and uploaded; with no reliefs drawn, nothing (what the
/// set holds stays for later frames to reuse). Drawn into a raster of `size` samples.
fn prepare(core: &Core, warpers: &mut [[Warper; 2]], set: usize, spec: &FrameSpec, (width, height): (u32, u32), out: &mut Prepared) {
    if spec.draw_reliefs && spec.raymarch.is_some() {
        visible_faces(&core.reliefs, spec.camera.eye, out);
    } else if spec.draw_reliefs {
        let mut ws: Vec<&mut Warper> = warpers.iter_mut().map(|w| &mut w[set]).collect();
        let gpu_warp = (spec.variant == Variant::Gpu).then(|| core.gpu_warp.get_or_init(|| WarpPipelines::new(&core.gpu.device)));
        warp_and_upload(
            &core.gpu.queue,
            gpu_warp,
            &core.reliefs,
            &mut ws,
            set,
            warp_spec(spec, width, height),
            out,
        );
    } else {
        out.clear_frame();
    }
}

/// The warp's part of a frame drawn into a raster of `width` × `height` samples.
fn warp_spec(spec: &FrameSpec, width: u32, height: u32) -> WarpSpec {
    WarpSpec {
        eye_world: spec.camera.eye,
        variant: spec.variant,
        lod: spec.lod,
        pixel_angle: pixel_angle(spec.camera.fov_y_deg, height),
        pixel_angle_min: corner_pixel_angle(spec.camera.fov_y_deg, width, height),
        reuse_tolerance_px: spec.reuse_tolerance_px,
    }
}
