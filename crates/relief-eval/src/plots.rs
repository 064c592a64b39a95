//! PNG plots (plotters, bitmap backend, an embedded font) and the contact sheet.

use std::path::{Path, PathBuf};

use image::{Rgba, RgbaImage};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::crossover::{Crossover, FamilyPoint};
use crate::eval::ContactView;
use crate::views::ViewClass;

static FONT: &[u8] = include_bytes!("../fonts/Cantarell-Regular.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// A colour per method name, stable across plots. The ray-march methods (`raymarch-N`,
/// `raymarch-texel`) share one hue, darker with more steps (8 → light, 64 and texel steps →
/// dark).
pub fn method_color(method: &str) -> RGBColor {
    let i = ["two-pass", "asymmetric", "compensated", "one-pass", "mesh", "raymarch"]
        .iter()
        .position(|m| method.starts_with(m))
        .unwrap_or(7);
    let c = PALETTE[i];
    if i != 5 {
        return c;
    }
    let steps = match method.strip_prefix("raymarch-") {
        Some("texel") => 64.0,
        m => m.and_then(|n| n.parse::<f64>().ok()).unwrap_or(32.0),
    };
    // Mix with white: 8 steps 55% white, 64 steps none.
    let white = ((6.0 - steps.max(1.0).log2()) / 3.0 * 0.55).clamp(0.0, 0.8);
    let mix = |v: u8| (v as f64 + (255.0 - v as f64) * white).round() as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}

/// Why a plot was not written; every variant names the file it was for.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Plotters refused to draw (a font, a range, the backend).
    #[error("{}: drawing the plot failed: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    /// The crossover plot had no point with finite, positive coordinates.
    #[error("{}: no finite points to plot", path.display())]
    NoPoints { path: PathBuf },
    /// Encoding or writing the PNG failed.
    #[error("{}: writing the plot failed: {source}", path.display())]
    Save {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
}

/// A drawing step's failure, before it is known which file the plot was for.
type Drawn<T> = std::result::Result<T, String>;

fn drawing(e: impl std::fmt::Display) -> String {
    e.to_string()
}

impl PlotError {
    fn draw(path: &Path) -> impl FnOnce(String) -> PlotError + '_ {
        move |message| PlotError::Draw {
            path: path.to_path_buf(),
            message,
        }
    }
}

fn save_rgb(buf: Vec<u8>, w: u32, h: u32, path: &Path) -> Result<(), PlotError> {
    let img = image::RgbImage::from_raw(w, h, buf).expect("a plot's buffer holds w × h RGB pixels");
    img.save(path).map_err(|source| PlotError::Save {
        path: path.to_path_buf(),
        source,
    })
}

fn range(vals: impl Iterator<Item = f64>, pad_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if pad_zero {
        lo = lo.min(0.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - if pad_zero && lo == 0.0 { 0.0 } else { pad }, hi + pad)
}

/// Size of the speed-error and line plots, pixels.
const PLOT_SIZE: (u32, u32) = (900, 600);

/// Where a plot put its data: the pixel rectangle of the data area (`x` from left to right,
/// `y` from top to bottom, end exclusive) and the data ranges it spans (`y` bottom to top).
#[derive(Clone, Debug, PartialEq)]
struct DataArea {
    x_px: std::ops::Range<i32>,
    y_px: std::ops::Range<i32>,
    x: (f64, f64),
    y: (f64, f64),
}

impl DataArea {
    fn of<DB: DrawingBackend>(
        chart: &ChartContext<'_, DB, plotters::coord::cartesian::Cartesian2d<RangedCoordf64, RangedCoordf64>>,
        x: (f64, f64),
        y: (f64, f64),
    ) -> DataArea {
        let (x_px, y_px) = chart.plotting_area().get_pixel_range();
        DataArea { x_px, y_px, x, y }
    }
}

/// A plot with nothing to show says so: the title and "no data" in the middle, no axes.
fn no_data(buf: &mut [u8], title: &str) -> Drawn<()> {
    let (w, h) = PLOT_SIZE;
    let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(drawing)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(drawing)?;
    let (aw, ah) = root.dim_in_pixel();
    let style = TextStyle::from(("sans-serif", 28).into_font()).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Center,
    ));
    root.draw(&Text::new("no data", (aw as i32 / 2, ah as i32 / 2), style))
        .map_err(drawing)?;
    root.present().map_err(drawing)?;
    Ok(())
}

/// A point of the speed-error plot.
#[derive(Clone, Debug)]
pub struct SpeedPoint {
    pub method: String,
    pub label: String,
    pub frame_ms: f64,
    pub error: f64,
}

/// Indices of the Pareto-optimal points (no other point is both faster and more accurate).
pub fn pareto_front(points: &[SpeedPoint]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| {
            let p = &points[i];
            !points
                .iter()
                .any(|q| q.frame_ms <= p.frame_ms && q.error <= p.error && (q.frame_ms < p.frame_ms || q.error < p.error))
        })
        .collect();
    idx.sort_by(|&a, &b| points[a].frame_ms.total_cmp(&points[b].frame_ms));
    idx
}

/// Error against time per frame, one colour per method, the Pareto front as a line. With no
/// point with finite coordinates, a "no data" image.
pub fn speed_error(points: &[SpeedPoint], title: &str, path: &Path) -> Result<(), PlotError> {
    let (buf, _) = speed_error_image(points, title).map_err(PlotError::draw(path))?;
    save_rgb(buf, PLOT_SIZE.0, PLOT_SIZE.1, path)
}

/// [`speed_error`]'s RGB pixels, and where its data went (`None`: no data).
fn speed_error_image(points: &[SpeedPoint], title: &str) -> Drawn<(Vec<u8>, Option<DataArea>)> {
    register_font();
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    if !points.iter().any(|p| p.frame_ms.is_finite() && p.error.is_finite()) {
        no_data(&mut buf, title)?;
        return Ok((buf, None));
    }
    let area;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        let (x0, x1) = range(points.iter().map(|p| p.frame_ms), true);
        let (y0, y1) = range(points.iter().map(|p| p.error), true);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(drawing)?;
        area = DataArea::of(&chart, (x0, x1), (y0, y1));
        chart
            .configure_mesh()
            .x_desc("time per frame (ms, median)")
            .y_desc("RMS colour error (8-bit levels)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(drawing)?;
        let front = pareto_front(points);
        chart
            .draw_series(LineSeries::new(
                front.iter().map(|&i| (points[i].frame_ms, points[i].error)),
                BLACK.stroke_width(1),
            ))
            .map_err(drawing)?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
        let mut methods: Vec<&str> = points.iter().map(|p| p.method.as_str()).collect();
        methods.dedup();
        let mut seen = std::collections::BTreeSet::new();
        for m in methods {
            if !seen.insert(m) {
                continue;
            }
            let c = method_color(m);
            chart
                .draw_series(
                    points
                        .iter()
                        .filter(|p| p.method == m)
                        .map(|p| Circle::new((p.frame_ms, p.error), 5, c.filled())),
                )
                .map_err(drawing)?
                .label(m)
                .legend(move |(x, y)| Circle::new((x + 9, y), 5, c.filled()));
        }
        for &i in &front {
            let p = &points[i];
            chart
                .draw_series(std::iter::once(Circle::new((p.frame_ms, p.error), 9, BLACK.stroke_width(2))))
                .map_err(drawing)?;
        }
        chart
            .draw_series(
                points
                    .iter()
                    .map(|p| Text::new(p.label.clone(), (p.frame_ms, p.error), ("sans-serif", 12).into_font())),
            )
            .map_err(drawing)?;
        // The y axis starts at 0 and every method lies well above it: the lower right is the
        // emptiest corner.
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        root.present().map_err(drawing)?;
    }
    Ok((buf, Some(area)))
}

/// One line per series (name, points), x and y labelled. With no point with finite
/// coordinates, a "no data" image.
pub fn lines(series: &[(String, Vec<(f64, f64)>)], title: &str, x_desc: &str, y_desc: &str, path: &Path) -> Result<(), PlotError> {
    let (buf, _) = lines_image(series, title, x_desc, y_desc).map_err(PlotError::draw(path))?;
    save_rgb(buf, PLOT_SIZE.0, PLOT_SIZE.1, path)
}

/// [`lines`]' RGB pixels, and where its data went (`None`: no data).
fn lines_image(series: &[(String, Vec<(f64, f64)>)], title: &str, x_desc: &str, y_desc: &str) -> Drawn<(Vec<u8>, Option<DataArea>)> {
    register_font();
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    if !series.iter().flat_map(|s| &s.1).any(|p| p.0.is_finite() && p.1.is_finite()) {
        no_data(&mut buf, title)?;
        return Ok((buf, None));
    }
    let area;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        let (x0, x1) = range(series.iter().flat_map(|s| s.1.iter().map(|p| p.0)), false);
        let (y0, y1) = range(series.iter().flat_map(|s| s.1.iter().map(|p| p.1)), true);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(drawing)?;
        area = DataArea::of(&chart, (x0, x1), (y0, y1));
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(drawing)?;
        for (name, pts) in series {
            let c = method_color(name);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(drawing)?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(drawing)?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
        root.present().map_err(drawing)?;
    }
    Ok((buf, Some(area)))
}

/// The crossover plot: frame time against triangle count (both logarithmic) for the mesh
/// (dashed) and the cheapest relief meeting the error target (solid), one colour per view
/// class, each class's crossover marked and labelled.
pub fn crossover(points: &[FamilyPoint], crossovers: &[Crossover], title: &str, path: &Path) -> Result<(), PlotError> {
    let (w, h) = (900u32, 600u32);
    match crossover_image(points, crossovers, title, (w, h)).map_err(PlotError::draw(path))? {
        Some(buf) => save_rgb(buf, w, h, path),
        None => Err(PlotError::NoPoints { path: path.to_path_buf() }),
    }
}

/// [`crossover`]'s RGB pixels at `(w, h)`; `None` when no point has finite coordinates.
fn crossover_image(points: &[FamilyPoint], crossovers: &[Crossover], title: &str, (w, h): (u32, u32)) -> Drawn<Option<Vec<u8>>> {
    register_font();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        let tris = points.iter().map(|p| p.triangles as f64);
        let (x0, x1) = tris.fold((f64::INFINITY, 0.0f64), |(lo, hi), t| (lo.min(t), hi.max(t)));
        let ms = points
            .iter()
            .flat_map(|p| [Some(p.mesh_ms), p.relief_ms])
            .flatten()
            .filter(|m| m.is_finite() && *m > 0.0);
        let (y0, y1) = ms.fold((f64::INFINITY, 0.0f64), |(lo, hi), m| (lo.min(m), hi.max(m)));
        if !(x0.is_finite() && y0.is_finite()) {
            return Ok(None);
        }
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d((x0 * 0.8..x1 * 1.25).log_scale(), (y0 * 0.8..y1 * 1.25).log_scale())
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .x_desc("triangles")
            .y_desc("time per frame (ms, median)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(drawing)?;
        let mut classes: Vec<ViewClass> = points.iter().map(|p| p.class).collect();
        classes.sort();
        classes.dedup();
        for (i, &class) in classes.iter().enumerate() {
            let c = PALETTE[i % PALETTE.len()];
            let of = |p: &&FamilyPoint| p.class == class;
            let mesh: Vec<(f64, f64)> = points.iter().filter(of).map(|p| (p.triangles as f64, p.mesh_ms)).collect();
            let relief: Vec<(f64, f64)> = points
                .iter()
                .filter(of)
                .filter_map(|p| p.relief_ms.map(|r| (p.triangles as f64, r)))
                .collect();
            chart
                .draw_series(DashedLineSeries::new(mesh.iter().copied(), 8, 5, c.stroke_width(2)))
                .map_err(drawing)?
                .label(format!("mesh, {}", class.name()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 8, y)], c.stroke_width(2)));
            chart
                .draw_series(LineSeries::new(relief.iter().copied(), c.stroke_width(3)))
                .map_err(drawing)?
                .label(format!("relief, {}", class.name()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3)));
            chart
                .draw_series(relief.iter().chain(&mesh).map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(drawing)?;
            if let Some(x) = crossovers.iter().find(|x| x.class == class).and_then(|x| x.triangles) {
                // The crossover sits on the relief line: its time there, interpolated.
                let y = interpolate_log(&relief, x).unwrap_or(y0);
                chart
                    .draw_series([EmptyElement::at((x, y))
                        + Circle::new((0, 0), 9, c.stroke_width(2))
                        + Text::new(format!("{:.0}k", x / 1e3), (8, -18), ("sans-serif", 14).into_font())])
                    .map_err(drawing)?;
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(drawing)?;
    }
    Ok(Some(buf))
}

/// The legend of every plot: a translucent white box with a black border at `position`.
fn draw_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, position: SeriesLabelPosition) -> Drawn<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(drawing)
}

/// y at `x` on the polyline `pts` (sorted by x), interpolated in log-log.
fn interpolate_log(pts: &[(f64, f64)], x: f64) -> Option<f64> {
    let k = pts.windows(2).position(|w| w[0].0 <= x && x <= w[1].0)?;
    let (a, b) = (pts[k], pts[k + 1]);
    let t = if b.0 > a.0 {
        (x.ln() - a.0.ln()) / (b.0.ln() - a.0.ln())
    } else {
        0.0
    };
    Some((a.1.ln() + t * (b.1.ln() - a.1.ln())).exp())
}

/// |a − b| per channel × `gain` over the union of coverage (uncovered = black).
pub fn difference(a: &RgbaImage, b: &RgbaImage, gain: f32) -> RgbaImage {
    let mut out = RgbaImage::from_pixel(a.width(), a.height(), Rgba([0, 0, 0, 255]));
    for (o, (p, q)) in out.pixels_mut().zip(a.pixels().zip(b.pixels())) {
        let c = |img: &Rgba<u8>, k: usize| if img[3] > 0 { img[k] as f32 } else { 0.0 };
        for k in 0..3 {
            o[k] = ((c(p, k) - c(q, k)).abs() * gain).min(255.0) as u8;
        }
    }
    out
}

/// Rows of (mesh, each method) and under each its amplified difference from the mesh.
pub fn contact_sheet(views: &[ContactView], thumb: u32, gain: f32) -> RgbaImage {
    let cols = views.iter().map(|v| v.images.len()).max().unwrap_or(1) as u32;
    let gap = 4;
    // Per view: the images, their differences from the mesh, and (when attributed) their
    // holes coloured by cause.
    let rows = if views.iter().any(|v| !v.holes.is_empty()) { 3 } else { 2 };
    let (w, h) = (cols * (thumb + gap) + gap, views.len() as u32 * rows * (thumb + gap) + gap);
    let mut sheet = RgbaImage::from_pixel(w, h, Rgba([48, 48, 48, 255]));
    let put = |sheet: &mut RgbaImage, img: &RgbaImage, col: u32, row: u32| {
        let t = if img.dimensions() == (thumb, thumb) {
            img.clone()
        } else {
            image::imageops::resize(img, thumb, thumb, image::imageops::FilterType::Triangle)
        };
        let (x0, y0) = (gap + col * (thumb + gap), gap + row * (thumb + gap));
        for (x, y, p) in t.enumerate_pixels() {
            let bg = [24u8, 24, 24];
            let a = p[3] as f32 / 255.0;
            let px = Rgba(
                [0, 1, 2]
                    .map(|k| (p[k] as f32 * a + bg[k] as f32 * (1.0 - a)) as u8)
                    .into_iter()
                    .chain([255])
                    .collect::<Vec<_>>()
                    .try_into()
                    .unwrap(),
            );
            sheet.put_pixel(x0 + x, y0 + y, px);
        }
    };
    for (r, v) in views.iter().enumerate() {
        let mesh = &v.images[0].1;
        let row = rows * r as u32;
        for (c, (_, img)) in v.images.iter().enumerate() {
            put(&mut sheet, img, c as u32, row);
            if c > 0 {
                put(&mut sheet, &difference(mesh, img, gain), c as u32, row + 1);
                if let Some(holes) = v.holes.get(c - 1) {
                    put(&mut sheet, &crate::holes::thumbnail(holes, thumb), c as u32, row + 2);
                }
            }
        }
    }
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_non_dominated_points() {
        let p = |t: f64, e: f64| SpeedPoint {
            method: "m".into(),
            label: String::new(),
            frame_ms: t,
            error: e,
        };
        let pts = vec![p(1.0, 5.0), p(2.0, 3.0), p(3.0, 4.0), p(4.0, 0.0), p(2.5, 3.0)];
        assert_eq!(pareto_front(&pts), vec![0, 1, 3]);
    }

    /// The pixel (column, row) where data point `(x, y)` belongs, by the linear axis mapping
    /// of the data area, computed here from its corners.
    fn pixel_of(a: &DataArea, (x, y): (f64, f64)) -> (i32, i32) {
        let (xw, yh) = ((a.x_px.end - 1 - a.x_px.start) as f64, (a.y_px.end - 1 - a.y_px.start) as f64);
        let px = a.x_px.start as f64 + (x - a.x.0) / (a.x.1 - a.x.0) * xw;
        let py = a.y_px.end as f64 - 1.0 - (y - a.y.0) / (a.y.1 - a.y.0) * yh;
        (px.round() as i32, py.round() as i32)
    }

    fn rgb_at(buf: &[u8], (x, y): (i32, i32)) -> [u8; 3] {
        let k = 3 * (y as usize * PLOT_SIZE.0 as usize + x as usize);
        [buf[k], buf[k + 1], buf[k + 2]]
    }

    fn rgb(c: RGBColor) -> [u8; 3] {
        [c.0, c.1, c.2]
    }

    /// Pixels within two of `at` (of 25) exactly in `c`: a marker (radius 4 or 5) there
    /// fills most of them, though a front line or a label may cross it.
    fn marker_pixels(buf: &[u8], at: (i32, i32), c: RGBColor) -> usize {
        (-2..=2)
            .flat_map(|dy| (-2..=2).map(move |dx| (at.0 + dx, at.1 + dy)))
            .filter(|&q| rgb_at(buf, q) == rgb(c))
            .count()
    }

    /// The markers are drawn, in their method's colour, where the axes put the data; away
    /// from them the data area is white.
    #[test]
    fn markers_sit_where_the_axes_put_the_data() {
        let p = |method: &str, label: &str, frame_ms: f64, error: f64| SpeedPoint {
            method: method.into(),
            label: label.into(),
            frame_ms,
            error,
        };
        // one-pass (15, 5) is dominated by the others (the Pareto front): no ring or front
        // line near it, and no label. The lower right, where the legend goes, stays empty.
        let pts = vec![
            p("two-pass", "256", 5.0, 3.0),
            p("mesh", "", 10.0, 2.0),
            p("one-pass", "", 15.0, 5.0),
        ];
        let (buf, area) = speed_error_image(&pts, "test").unwrap();
        let area = area.expect("a data area");
        for q in &pts {
            let at = pixel_of(&area, (q.frame_ms, q.error));
            let n = marker_pixels(&buf, at, method_color(&q.method));
            assert!(n >= 12, "{} at {at:?}: {n} of 25 pixels in its colour", q.method);
        }
        let (x, y) = pixel_of(&area, (15.0, 5.0));
        for d in [(3, 0), (-3, 0), (0, 3), (0, -3)] {
            let at = (x + d.0, y + d.1);
            assert_eq!(rgb_at(&buf, at), rgb(method_color("one-pass")), "one-pass marker at {at:?}");
        }
        // Away from the points (only grid lines there), no marker colour.
        let empty = pixel_of(&area, (12.5, 4.3));
        for q in &pts {
            assert_eq!(marker_pixels(&buf, empty, method_color(&q.method)), 0, "{} at {empty:?}", q.method);
        }

        // Lines: the middle point's marker shows below its horizontal segment, where the
        // line (2 pixels wide) does not reach.
        let series = vec![
            ("one-pass".to_string(), vec![(0.0, 1.0), (10.0, 1.0), (20.0, 2.0)]),
            ("two-pass".to_string(), vec![(0.0, 3.0), (10.0, 3.5), (20.0, 4.0)]),
        ];
        let (buf, area) = lines_image(&series, "t", "x", "y").unwrap();
        let area = area.expect("a data area");
        for (name, pts) in &series {
            // The inner points: the ends sit on the axis or under the legend (middle right).
            for &q in pts.iter().filter(|q| q.0 > 0.0 && q.0 < 20.0) {
                let n = marker_pixels(&buf, pixel_of(&area, q), method_color(name));
                assert!(n >= 12, "{name} {q:?}: {n} of 25 pixels in its colour");
            }
        }
        let (x, y) = pixel_of(&area, (10.0, 1.0));
        assert_eq!(rgb_at(&buf, (x, y + 3)), rgb(method_color("one-pass")), "marker below the line");
        let between = pixel_of(&area, (10.0, 2.3));
        for (name, _) in &series {
            assert_eq!(marker_pixels(&buf, between, method_color(name)), 0, "{name} between the lines");
        }
    }

    /// No data gives an explicit "no data" image (title and text, no data area), not an
    /// empty chart.
    #[test]
    fn no_data_says_so() {
        let dark = |buf: &[u8]| buf.chunks(3).filter(|p| p.iter().all(|&c| c < 100)).count();
        for (buf, area) in [
            speed_error_image(&[], "empty").unwrap(),
            lines_image(&[], "empty", "x", "y").unwrap(),
            lines_image(&[("one-pass".into(), vec![(f64::NAN, 1.0)])], "empty", "x", "y").unwrap(),
        ] {
            assert_eq!(area, None);
            assert_eq!(buf.len(), 3 * (PLOT_SIZE.0 * PLOT_SIZE.1) as usize);
            // Text (the title and "no data"), far less ink than axes with ticks and labels.
            let ink = dark(&buf);
            assert!(ink > 100, "{ink} dark pixels");
            let (w, h) = (PLOT_SIZE.0 as i32, PLOT_SIZE.1 as i32);
            let middle = (w / 2 - 60..w / 2 + 60)
                .flat_map(|x| (h / 2 - 20..h / 2 + 20).map(move |y| (x, y)))
                .filter(|&q| rgb_at(&buf, q).iter().all(|&c| c < 100))
                .count();
            assert!(middle > 50, "'no data' in the middle: {middle} dark pixels");
        }
        let with_data = lines_image(&[("one-pass".into(), vec![(0.0, 1.0), (1.0, 2.0)])], "t", "x", "y").unwrap();
        assert!(dark(&with_data.0) > 2 * dark(&speed_error_image(&[], "empty").unwrap().0));
    }

    #[test]
    fn plots_render_text_without_system_fonts() {
        let dir = std::env::temp_dir().join(format!("relief-eval-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts = vec![
            SpeedPoint {
                method: "two-pass".into(),
                label: "256".into(),
                frame_ms: 10.0,
                error: 3.0,
            },
            SpeedPoint {
                method: "mesh".into(),
                label: String::new(),
                frame_ms: 20.0,
                error: 0.0,
            },
        ];
        speed_error(&pts, "test", &dir.join("a.png")).unwrap();
        lines(
            &[("one-pass".into(), vec![(0.0, 1.0), (45.0, 2.0)])],
            "t",
            "x",
            "y",
            &dir.join("b.png"),
        )
        .unwrap();
        let img = image::open(dir.join("a.png")).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (900, 600));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
