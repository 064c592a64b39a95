//! Tables: CSV and Markdown of the rows, pooled summaries over models and views.

use std::fmt::Write as _;

use serde::Serialize;

use crate::eval::{Method, Row, TimingMs, ViewRecord};
use crate::metrics::{Accum, Metrics};

/// A pooled aggregate over several models and views (one method at one resolution).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub resolution: u32,
    pub method: &'static str,
    pub views: u64,
    pub metrics: Metrics,
    pub timing_ms: TimingMs,
}

/// Pool the view records that `keep` accepts, per (resolution, method).
pub fn summarize(views: &[ViewRecord], keep: impl Fn(&ViewRecord) -> bool) -> Vec<Summary> {
    let mut keys: Vec<(u32, &'static str)> = views.iter().filter(|v| keep(v)).map(|v| (v.resolution, v.method)).collect();
    keys.sort_by_key(|k| (k.0, Method::parse(k.1)));
    keys.dedup();
    keys.into_iter()
        .map(|(res, method)| {
            let mut acc = Accum::default();
            let mut t = Vec::new();
            for v in views.iter().filter(|v| keep(v) && v.resolution == res && v.method == method) {
                acc.merge(&v.accum);
                t.extend_from_slice(&v.timings);
            }
            Summary {
                resolution: res,
                method,
                views: acc.views,
                metrics: acc.finish(),
                timing_ms: TimingMs::median_of(&t),
            }
        })
        .collect()
}

fn f(v: f64, digits: usize) -> String {
    if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{v:.digits$}")
    }
}

pub const CSV_HEADER: &str = "model,resolution,method,view_class,views,psnr_db,psnr_both_db,ssim,rmse,iou,holes,holes_edge,holes_unsampled,holes_not_drawn,holes_torn,spill,normal_mean_deg,normal_p95_deg,depth_mean_texels,depth_max_texels,nonfinite,warp_ms,upload_ms,draw_ms,frame_ms,texture_bytes,gpu_bytes,gpu_bytes_held";

pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        let m = &r.metrics;
        let t = &r.timing_ms;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.model,
            r.resolution,
            r.method,
            r.class.name(),
            r.views,
            f(m.psnr_db, 2),
            f(m.psnr_both_db, 2),
            f(m.ssim, 4),
            f(m.rmse, 3),
            f(m.iou, 4),
            f(m.holes, 4),
            f(m.holes_edge, 4),
            f(m.holes_unsampled, 4),
            f(m.holes_not_drawn, 4),
            f(m.holes_torn, 4),
            f(m.spill, 4),
            f(m.normal_mean_deg, 2),
            f(m.normal_p95_deg, 2),
            f(m.depth_mean_texels, 3),
            f(m.depth_max_texels, 2),
            m.nonfinite,
            f(t.warp, 2),
            f(t.upload, 2),
            f(t.draw, 2),
            f(t.total, 2),
            r.texture_bytes,
            r.gpu_bytes,
            r.gpu_bytes_held
        );
    }
    s
}

fn mib(b: u64) -> String {
    format!("{:.2}", b as f64 / (1u64 << 20) as f64)
}

/// A Markdown table of rows.
pub fn markdown_rows(rows: &[Row]) -> String {
    let mut s = String::from(
        "| model | res | method | views | n | PSNR dB | SSIM | IoU | holes | spill | normal mean° | normal p95° | depth mean tx | depth max tx | warp ms | upload ms | draw ms | frame ms | tex MiB | GPU MiB |\n|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let m = &r.metrics;
        let t = &r.timing_ms;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.model,
            r.resolution,
            r.method,
            r.class.name(),
            r.views,
            f(m.psnr_db, 2),
            f(m.ssim, 4),
            f(m.iou, 4),
            f(m.holes, 4),
            f(m.spill, 4),
            f(m.normal_mean_deg, 2),
            f(m.normal_p95_deg, 2),
            f(m.depth_mean_texels, 2),
            f(m.depth_max_texels, 1),
            f(t.warp, 1),
            f(t.upload, 1),
            f(t.draw, 1),
            f(t.total, 1),
            mib(r.texture_bytes),
            mib(r.gpu_bytes)
        );
    }
    s
}

/// A Markdown table of pooled summaries.
pub fn markdown_summary(rows: &[Summary]) -> String {
    let mut s = String::from(
        "| res | method | views | PSNR dB | PSNR ∩ dB | SSIM | IoU | holes | spill | normal mean° | normal p95° | depth mean tx | warp ms | upload ms | draw ms | frame ms |\n|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let m = &r.metrics;
        let t = &r.timing_ms;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.resolution,
            r.method,
            r.views,
            f(m.psnr_db, 2),
            f(m.psnr_both_db, 2),
            f(m.ssim, 4),
            f(m.iou, 4),
            f(m.holes, 4),
            f(m.spill, 4),
            f(m.normal_mean_deg, 2),
            f(m.normal_p95_deg, 2),
            f(m.depth_mean_texels, 2),
            f(t.warp, 1),
            f(t.upload, 1),
            f(t.draw, 1),
            f(t.total, 1)
        );
    }
    s
}

/// A Markdown table of where the holes of pooled summaries come from (`crate::holes`), as
/// fractions of the union like `holes`; the mesh's own row has no attribution.
pub fn markdown_hole_causes(rows: &[Summary]) -> String {
    let mut s = String::from("| res | method | holes | edge | unsampled | not drawn | torn |\n|---:|---|---:|---:|---:|---:|---:|\n");
    for r in rows.iter().filter(|r| r.method != Method::Mesh.name()) {
        let m = &r.metrics;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.resolution,
            r.method,
            f(m.holes, 4),
            f(m.holes_edge, 4),
            f(m.holes_unsampled, 4),
            f(m.holes_not_drawn, 4),
            f(m.holes_torn, 4)
        );
    }
    s
}

/// The best CPU variant of a summary at a resolution: highest PSNR (neither the mesh nor the
/// GPU ray-march).
pub fn best_variant(rows: &[Summary], resolution: u32) -> Option<&Summary> {
    rows.iter()
        .filter(|r| r.resolution == resolution && matches!(Method::parse(r.method), Some(Method::Warp(_))))
        .max_by(|a, b| a.metrics.psnr_db.total_cmp(&b.metrics.psnr_db))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_has_one_header_and_writes_inf() {
        assert_eq!(f(f64::INFINITY, 2), "inf");
        assert_eq!(f(1.23456, 2), "1.23");
        assert_eq!(csv(&[]).lines().count(), 1);
    }
}
