//! The plotters backend of [`Figure`]: SVG and PNG rendering (embedded font), drawing of the
//! panels, legends and reference lines. The figure model (what is drawn) is the parent module.

use std::path::Path;

use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::Color as _;

use super::Color;
use super::*;
use crate::error::{ReportError, Result};
use crate::font::ensure_font;
use crate::output::write_atomic;

impl Color {
    fn rgb(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

impl Figure {
    /// Renders to an SVG document (a single `<svg>` element, suitable for inlining in HTML).
    pub fn to_svg_string(&self) -> Result<String> {
        ensure_font()?;
        let shape = self.shape()?;
        let mut s = String::new();
        {
            let root =
                SVGBackend::with_string(&mut s, (self.width, self.height)).into_drawing_area();
            self.draw(&root, shape).map_err(|m| self.render_err(m))?;
            root.present().map_err(|e| self.render_err(e.to_string()))?;
        }
        Ok(s)
    }

    /// Renders to PNG bytes (8-bit RGB).
    pub fn to_png_bytes(&self) -> Result<Vec<u8>> {
        use image::ImageEncoder;
        ensure_font()?;
        let shape = self.shape()?;
        let (w, h) = (self.width, self.height);
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(&root, shape).map_err(|m| self.render_err(m))?;
            root.present().map_err(|e| self.render_err(e.to_string()))?;
        }
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(&buf, w, h, image::ExtendedColorType::Rgb8)
            .map_err(|e| ReportError::Encode {
                figure: self.name(),
                message: e.to_string(),
            })?;
        Ok(out)
    }

    /// Writes the SVG to `path` atomically.
    pub fn write_svg(&self, path: impl AsRef<Path>) -> Result<()> {
        write_atomic(path.as_ref(), self.to_svg_string()?.as_bytes())
    }

    /// Writes the PNG to `path` atomically.
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<()> {
        write_atomic(path.as_ref(), &self.to_png_bytes()?)
    }

    fn render_err(&self, message: String) -> ReportError {
        ReportError::Render {
            figure: self.name(),
            message,
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        (rows, cols): (usize, usize),
    ) -> std::result::Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let area = if self.title.is_empty() {
            root.clone()
        } else {
            root.titled(&self.title, ("sans-serif", 22).into_font())
                .map_err(e)?
        };
        let cells = area.split_evenly((rows, cols));
        for (panel, cell) in self.panels.iter().zip(cells.iter()) {
            draw_panel(panel, cell)?;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let ((x0, x1), (y0, mut y1)) = p.resolved_ranges();
    if p.legend_headroom {
        let entries = p.series.iter().filter(|s| !s.name.is_empty()).count()
            + p.ref_lines.iter().filter(|r| !r.label.is_empty()).count();
        // Plot height ≈ cell height minus caption and x label area.
        let plot_h = (area.dim_in_pixel().1 as f64 - 90.0).max(100.0);
        let frac = ((20 * entries + 16) as f64 / plot_h).min(0.6);
        if entries > 0 {
            y1 = y0 + (y1 - y0) / (1.0 - frac);
        }
    }
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(8)
        .margin_right(18)
        .x_label_area_size(44)
        .y_label_area_size(64);
    if !p.title.is_empty() {
        builder.caption(&p.title, ("sans-serif", 17).into_font());
    }
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
    let xd = tick_decimals(x0, x1);
    let yd = tick_decimals(y0, y1);
    let xf = move |v: &f64| fmt_tick(*v, xd);
    let yf = move |v: &f64| fmt_tick(*v, yd);
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(8)
        .y_labels(7)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style(("sans-serif", 13).into_font())
        .axis_desc_style(("sans-serif", 14).into_font())
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(e)?;

    let mut any_label = false;
    for r in &p.ref_lines {
        let style = ShapeStyle::from(r.color.rgb()).stroke_width(2);
        let pts: Vec<(f64, f64)> = match &r.geometry {
            RefGeometry::Horizontal(y) => vec![(x0, *y), (x1, *y)],
            RefGeometry::Vertical(x) => vec![(*x, y0), (*x, y1)],
            RefGeometry::Polyline(v) => v.clone(),
        };
        let runs = finite_runs(&pts, x0, x1, y0, y1);
        let mut first = true;
        for run in runs.iter().filter(|r| r.len() >= 2) {
            let anno = chart
                .draw_series(DashedLineSeries::new(run.iter().copied(), 8, 5, style))
                .map_err(e)?;
            if first && !r.label.is_empty() {
                any_label = true;
                let c = r.color.rgb();
                anno.label(r.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 8, y)], c.stroke_width(2))
                });
            }
            first = false;
        }
    }

    for (i, s) in p.series.iter().enumerate() {
        let c = s.color.unwrap_or(Color::palette(i)).rgb();
        let w = s.width;
        let runs = finite_runs(
            &s.points,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
        );
        // Long traces (issue 12 item 10): a panel shows at most its pixel columns, so a run is
        // drawn through what each column can show (its first, lowest, highest and last point)
        // and markers one per pixel; the envelope, and so the picture, stays the same.
        let plot = chart.plotting_area().dim_in_pixel();
        let runs: Vec<Vec<(f64, f64)>> = runs
            .into_iter()
            .map(|run| match s.kind {
                SeriesKind::Markers => one_per_pixel(run, (x0, x1), (y0, y1), plot),
                _ => decimate(run, (x0, x1), plot.0),
            })
            .collect();
        let mut labelled = false;
        let mut label_anno = |anno: &mut SeriesAnno<'_, DB>, kind: SeriesKind| {
            if !labelled && !s.name.is_empty() {
                labelled = true;
                any_label = true;
                match kind {
                    SeriesKind::Markers => {
                        anno.label(s.name.as_str())
                            .legend(move |(x, y)| Circle::new((x + 8, y), w.max(3), c.filled()));
                    }
                    SeriesKind::Dashed => {
                        anno.label(s.name.as_str()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 7, y)], c.stroke_width(w))
                        });
                    }
                    _ => {
                        anno.label(s.name.as_str()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(w))
                        });
                    }
                }
            }
        };
        for run in &runs {
            let anno = match s.kind {
                SeriesKind::Line | SeriesKind::LineMarkers => chart
                    .draw_series(LineSeries::new(run.iter().copied(), c.stroke_width(w)))
                    .map_err(e)?,
                SeriesKind::Dashed => chart
                    .draw_series(DashedLineSeries::new(
                        run.iter().copied(),
                        7,
                        4,
                        c.stroke_width(w),
                    ))
                    .map_err(e)?,
                SeriesKind::Markers => chart
                    .draw_series(run.iter().map(|&pt| Circle::new(pt, w, c.filled())))
                    .map_err(e)?,
            };
            label_anno(anno, s.kind);
            if s.kind == SeriesKind::LineMarkers {
                chart
                    .draw_series(run.iter().map(|&pt| Circle::new(pt, w + 1, c.filled())))
                    .map_err(e)?;
            }
        }
        if runs.is_empty() && !s.name.is_empty() {
            // Keep the legend entry for an empty (e.g. all-NaN) series.
            let anno = chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(e)?;
            label_anno(anno, s.kind);
        }
    }

    let legend = if p.legend == LegendPosition::Auto {
        match auto_corner(p, (x0, x1), (y0, y1)) {
            // The headroom band is empty: keep the legend at the top.
            LegendPosition::LowerLeft if p.legend_headroom => LegendPosition::UpperLeft,
            LegendPosition::LowerRight if p.legend_headroom => LegendPosition::UpperRight,
            other => other,
        }
    } else {
        p.legend
    };
    let pos = match legend {
        LegendPosition::Auto | LegendPosition::UpperRight => Some(SeriesLabelPosition::UpperRight),
        LegendPosition::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
        LegendPosition::LowerRight => Some(SeriesLabelPosition::LowerRight),
        LegendPosition::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
        LegendPosition::Hidden => None,
    };
    if let (true, Some(pos)) = (any_label, pos) {
        chart
            .configure_series_labels()
            .position(pos)
            .margin(8)
            .legend_area_size(26)
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 13).into_font())
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// The corner (upper right, upper left, lower right, lower left, in that order of preference)
/// whose 40 % × 40 % box holds the fewest series points (line segments sampled finely).
fn auto_corner(p: &Panel, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> LegendPosition {
    let corners = [
        (LegendPosition::UpperRight, true, true),
        (LegendPosition::UpperLeft, false, true),
        (LegendPosition::LowerRight, true, false),
        (LegendPosition::LowerLeft, false, false),
    ];
    let mut counts = [0usize; 4];
    let (w, h) = (x1 - x0, y1 - y0);
    let mut add = |x: f64, y: f64| {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let u = (x - x0) / w;
        let v = (y - y0) / h;
        for (i, &(_, right, top)) in corners.iter().enumerate() {
            let inx = if right { u >= 0.6 } else { u <= 0.4 };
            let iny = if top { v >= 0.6 } else { v <= 0.4 };
            if inx && iny && (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v) {
                counts[i] += 1;
            }
        }
    };
    for s in &p.series {
        for w2 in s.points.windows(2) {
            let ((ax, ay), (bx, by)) = (w2[0], w2[1]);
            for k in 0..8 {
                let f = k as f64 / 8.0;
                add(ax + f * (bx - ax), ay + f * (by - ay));
            }
        }
        if let Some(&(x, y)) = s.points.last() {
            add(x, y);
        }
    }
    let best = (0..4).min_by_key(|&i| (counts[i], i)).unwrap_or(0);
    corners[best].0
}

/// Above this many points per pixel column a line is decimated ([`decimate`]).
const POINTS_PER_COLUMN: usize = 4;

/// The column (0..`columns`) of `x` on an axis `x0..x1` drawn `columns` pixels wide.
fn column(x: f64, (x0, x1): (f64, f64), columns: u32) -> i64 {
    let u = (x - x0) / (x1 - x0);
    (u * f64::from(columns))
        .floor()
        .clamp(-1.0, f64::from(columns)) as i64
}

/// A polyline reduced to what `columns` pixel columns can show (min/max per pixel column, the
/// "M4" reduction): each maximal stretch of consecutive points in one column keeps its first,
/// lowest, highest and last point, in their order. The drawn line covers the same vertical
/// extent in every column and joins the stretches at the same points, so the envelope of the
/// trace is kept exactly while the points drawn are at most 4 per column (per stretch). A run
/// with at most [`POINTS_PER_COLUMN`] points per column is returned as it is.
pub(crate) fn decimate(run: Vec<(f64, f64)>, xr: (f64, f64), columns: u32) -> Vec<(f64, f64)> {
    let columns = columns.max(1);
    let spans = xr.1 > xr.0;
    if run.len() <= POINTS_PER_COLUMN * columns as usize || !spans {
        return run;
    }
    let mut out = Vec::with_capacity(4 * columns as usize + 4);
    let mut i = 0;
    while i < run.len() {
        let c = column(run[i].0, xr, columns);
        let mut j = i + 1;
        let (mut lo, mut hi) = (i, i);
        while j < run.len() && column(run[j].0, xr, columns) == c {
            if run[j].1 < run[lo].1 {
                lo = j;
            }
            if run[j].1 > run[hi].1 {
                hi = j;
            }
            j += 1;
        }
        let mut keep = [i, lo.min(hi), lo.max(hi), j - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(run[k]);
                last = k;
            }
        }
        i = j;
    }
    out
}

/// Markers reduced to one per pixel of a `plot` (w, h) pixels plot area: the first marker
/// drawn on each pixel (a later one on the same pixel covers the same pixels).
fn one_per_pixel(
    run: Vec<(f64, f64)>,
    xr: (f64, f64),
    yr: (f64, f64),
    plot: (u32, u32),
) -> Vec<(f64, f64)> {
    let (w, h) = (plot.0.max(1), plot.1.max(1));
    let spans = xr.1 > xr.0 && yr.1 > yr.0;
    if run.len() <= (w as usize) || !spans {
        return run;
    }
    let mut seen = std::collections::HashSet::new();
    run.into_iter()
        .filter(|&(x, y)| seen.insert((column(x, xr, w), column(y, yr, h))))
        .collect()
}

/// Splits `pts` into maximal runs of finite points; points outside the clip box also break runs
/// (used for reference lines so a far-away bound does not stretch the drawing).
fn finite_runs(pts: &[(f64, f64)], x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in pts {
        let ok = x.is_finite() && y.is_finite() && x >= x0 && x <= x1 && y >= y0 && y <= y1;
        if ok {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A long noisy trace: 200 000 points over 500 columns.
    fn noisy(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|k| {
                let x = k as f64 / n as f64;
                // A slow sine, a deterministic ripple of period 11, a spike every 7919 points.
                let spike = if k % 7919 == 0 { 3.0 } else { 0.0 };
                (
                    x,
                    (6.0 * x).sin() + 0.1 * ((k * 37 % 11) as f64 - 5.0) + spike,
                )
            })
            .collect()
    }

    /// Per column (closed form: the definition of the envelope), the min and max of `pts`.
    fn envelope(pts: &[(f64, f64)], cols: u32) -> Vec<(f64, f64)> {
        let mut env = vec![(f64::INFINITY, f64::NEG_INFINITY); cols as usize + 2];
        for &(x, y) in pts {
            let c = (column(x, (0.0, 1.0), cols) + 1) as usize;
            env[c] = (env[c].0.min(y), env[c].1.max(y));
        }
        env
    }

    // Expected: the min/max per pixel column of the decimated line equals the original's
    // (the M4 reduction keeps every column's extremes), its first and last points are the
    // original's, and it has at most 4 points per column.
    #[test]
    fn decimation_keeps_the_envelope() {
        let pts = noisy(200_000);
        let d = decimate(pts.clone(), (0.0, 1.0), 500);
        assert!(d.len() <= 4 * 501, "{} points", d.len());
        assert_eq!(envelope(&d, 500), envelope(&pts, 500));
        assert_eq!((d[0], d[d.len() - 1]), (pts[0], pts[pts.len() - 1]));
        // Order is kept: x never goes back.
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    // Expected: a short run (≤ 4 points per column) is drawn exactly as given.
    #[test]
    fn short_runs_are_not_decimated() {
        let pts = noisy(2000);
        assert_eq!(decimate(pts.clone(), (0.0, 1.0), 500), pts);
    }

    // Expected: markers keep one per pixel, the first of each pixel.
    #[test]
    fn markers_keep_one_per_pixel() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| ((k % 100) as f64 / 100.0, 0.5))
            .collect();
        let d = one_per_pixel(pts.clone(), (0.0, 1.0), (0.0, 1.0), (50, 50));
        assert_eq!(d.len(), 50);
        assert_eq!(d[0], pts[0]);
    }
}
