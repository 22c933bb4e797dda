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
