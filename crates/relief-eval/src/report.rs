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

/// A metric column of the reports: its name in the CSVs, its header in the Markdown tables
/// and its digits in each; the one list every table takes its metric columns from, in order.
pub struct MetricColumn {
    pub csv: &'static str,
    pub markdown: &'static str,
    pub value: fn(&Metrics) -> f64,
    /// Digits in the CSVs.
    pub csv_digits: usize,
    /// In the per-view CSV (`views.csv`, `hard_views.csv`) besides the row CSV.
    pub in_view_csv: bool,
    /// Digits in the Markdown table of rows ([`markdown_rows`]); `None`: not shown there.
    pub rows_digits: Option<usize>,
    /// Digits in the Markdown table of summaries ([`markdown_summary`]); `None`: not shown.
    pub summary_digits: Option<usize>,
}

const fn column(
    csv: &'static str,
    markdown: &'static str,
    value: fn(&Metrics) -> f64,
    csv_digits: usize,
    in_view_csv: bool,
    rows_digits: Option<usize>,
    summary_digits: Option<usize>,
) -> MetricColumn {
    MetricColumn {
        csv,
        markdown,
        value,
        csv_digits,
        in_view_csv,
        rows_digits,
        summary_digits,
    }
}

/// The metric columns of the CSVs and Markdown tables.
#[rustfmt::skip]
pub const METRIC_COLUMNS: &[MetricColumn] = &[
    column("psnr_db", "PSNR dB", |m| m.psnr_db, 2, true, Some(2), Some(2)),
    column("psnr_both_db", "PSNR ∩ dB", |m| m.psnr_both_db, 2, false, None, Some(2)),
    column("ssim", "SSIM", |m| m.ssim, 4, true, Some(4), Some(4)),
    column("rmse", "RMSE", |m| m.rmse, 3, true, None, None),
    column("iou", "IoU", |m| m.iou, 4, true, Some(4), Some(4)),
    column("holes", "holes", |m| m.holes, 4, true, Some(4), Some(4)),
    column("holes_edge", "edge", |m| m.holes_edge, 4, true, None, None),
    column("holes_unsampled", "unsampled", |m| m.holes_unsampled, 4, true, None, None),
    column("holes_not_drawn", "not drawn", |m| m.holes_not_drawn, 4, true, None, None),
    column("holes_torn", "torn", |m| m.holes_torn, 4, true, None, None),
    column("spill", "spill", |m| m.spill, 4, true, Some(4), Some(4)),
    column("normal_mean_deg", "normal mean°", |m| m.normal_mean_deg, 2, true, Some(2), Some(2)),
    column("normal_p95_deg", "normal p95°", |m| m.normal_p95_deg, 2, true, Some(2), Some(2)),
    column("depth_mean_texels", "depth mean tx", |m| m.depth_mean_texels, 3, true, Some(2), Some(2)),
    column("depth_max_texels", "depth max tx", |m| m.depth_max_texels, 2, true, Some(1), None),
    column("nonfinite", "nonfinite", |m| m.nonfinite as f64, 0, false, None, None),
];

/// The metric columns `keep` selects, as CSV names and as cells of `m`.
fn csv_columns(keep: fn(&MetricColumn) -> bool) -> impl Iterator<Item = &'static MetricColumn> {
    METRIC_COLUMNS.iter().filter(move |c| keep(c))
}

fn csv_header_of(keep: fn(&MetricColumn) -> bool) -> String {
    csv_columns(keep).map(|c| c.csv).collect::<Vec<_>>().join(",")
}

fn csv_cells(m: &Metrics, keep: fn(&MetricColumn) -> bool) -> String {
    csv_columns(keep)
        .map(|c| f((c.value)(m), c.csv_digits))
        .collect::<Vec<_>>()
        .join(",")
}

/// The Markdown metric columns with their digits as `digits` picks them: headers, alignment
/// cells, and the cells of `m`.
fn markdown_columns(digits: fn(&MetricColumn) -> Option<usize>) -> impl Iterator<Item = (&'static MetricColumn, usize)> {
    METRIC_COLUMNS.iter().filter_map(move |c| digits(c).map(|d| (c, d)))
}

fn markdown_header_of(digits: fn(&MetricColumn) -> Option<usize>) -> (String, String) {
    let cols: Vec<_> = markdown_columns(digits).collect();
    let header = cols.iter().map(|(c, _)| format!(" {} |", c.markdown)).collect();
    let align = cols.iter().map(|_| "---:|").collect();
    (header, align)
}

fn markdown_cells(m: &Metrics, digits: fn(&MetricColumn) -> Option<usize>) -> String {
    markdown_columns(digits)
        .map(|(c, d)| format!(" {} |", f((c.value)(m), d)))
        .collect()
}

const ALL: fn(&MetricColumn) -> bool = |_| true;
const IN_VIEW_CSV: fn(&MetricColumn) -> bool = |c| c.in_view_csv;
const ROWS_MD: fn(&MetricColumn) -> Option<usize> = |c| c.rows_digits;
const SUMMARY_MD: fn(&MetricColumn) -> Option<usize> = |c| c.summary_digits;

/// The header line of [`csv`].
pub fn csv_header() -> String {
    format!(
        "model,resolution,method,view_class,views,{},warp_ms,upload_ms,draw_ms,frame_ms,texture_bytes,gpu_bytes,gpu_bytes_held",
        csv_header_of(ALL)
    )
}

pub fn csv(rows: &[Row]) -> String {
    let mut s = csv_header();
    s.push('\n');
    for r in rows {
        let t = &r.timing_ms;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.model,
            r.resolution,
            r.method,
            r.class.name(),
            r.views,
            csv_cells(&r.metrics, ALL),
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

/// The per-view CSV: one line per view record, its metrics and its frame time.
pub fn view_csv(records: &[ViewRecord]) -> String {
    let mut s = format!(
        "model,resolution,method,view,view_class,angle_deg,{},frame_ms\n",
        csv_header_of(IN_VIEW_CSV)
    );
    for v in records {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.1},{},{}",
            v.model,
            v.resolution,
            v.method,
            v.view,
            v.class.name(),
            v.angle_deg,
            csv_cells(&v.metrics, IN_VIEW_CSV),
            f(v.timing_ms.total, 2)
        );
    }
    s
}

fn mib(b: u64) -> String {
    format!("{:.2}", b as f64 / (1u64 << 20) as f64)
}

/// A Markdown table of rows.
pub fn markdown_rows(rows: &[Row]) -> String {
    let (header, align) = markdown_header_of(ROWS_MD);
    let mut s = format!(
        "| model | res | method | views | n |{header} warp ms | upload ms | draw ms | frame ms | tex MiB | GPU MiB |\n|---|---:|---|---|---:|{align}---:|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        let t = &r.timing_ms;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |{} {} | {} | {} | {} | {} | {} |",
            r.model,
            r.resolution,
            r.method,
            r.class.name(),
            r.views,
            markdown_cells(&r.metrics, ROWS_MD),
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
    let (header, align) = markdown_header_of(SUMMARY_MD);
    let mut s = format!(
        "| res | method | views |{header} warp ms | upload ms | draw ms | frame ms |\n|---:|---|---:|{align}---:|---:|---:|---:|\n"
    );
    for r in rows {
        let t = &r.timing_ms;
        let _ = writeln!(
            s,
            "| {} | {} | {} |{} {} | {} | {} | {} |",
            r.resolution,
            r.method,
            r.views,
            markdown_cells(&r.metrics, SUMMARY_MD),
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

/// The best pre-warp variant of a summary at a resolution, the GPU warp included: highest
/// PSNR (neither the mesh nor the GPU ray-march).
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
