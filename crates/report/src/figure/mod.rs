//! A small generic plotting layer on top of plotters.
//!
//! A [`Figure`] is a grid of [`Panel`]s; each panel has a title, x/y axis labels (put the unit
//! in the label, e.g. `"t [s]"`), any number of named [`Series`] (shown in a legend) and optional
//! dashed [`RefLine`]s (bounds, targets). The same figure renders to SVG ([`Figure::to_svg_string`],
//! [`Figure::write_svg`]) and PNG ([`Figure::to_png_bytes`], [`Figure::write_png`]).
//!
//! Non-finite points (NaN, ±inf) are never drawn: a line is broken at them. Axis ranges default
//! to the finite data (plus reference lines) with a 5 % margin on y.
//!
//! A long trace is drawn through what the panel's pixels can show: a line with more than 4
//! points per pixel column keeps, per column, its first, lowest, highest and last point (the
//! min/max envelope is exact), and markers keep one per pixel. So a figure's size follows its
//! pixel size, not the trace's length (issue 12 item 10: `simulate` with `steps = 1000000`).
//!
//! ```
//! use sightline_report::{Figure, Panel, Series, RefLine};
//! let pts: Vec<(f64, f64)> = (0..50).map(|k| (k as f64 * 0.1, (k as f64 * 0.1).sin())).collect();
//! let fig = Figure::new("A sine")
//!     .size(640, 400)
//!     .panel(
//!         Panel::new("sin t")
//!             .x_label("t [s]")
//!             .y_label("y [-]")
//!             .series(Series::line("sin", pts))
//!             .ref_line(RefLine::horizontal("zero", 0.0)),
//!     );
//! let svg = fig.to_svg_string().unwrap();
//! assert!(svg.starts_with("<svg") && svg.contains("sin t") && svg.contains("t [s]"));
//! let png = fig.to_png_bytes().unwrap();
//! assert_eq!(&png[1..4], b"PNG");
//! ```

use crate::error::{ReportError, Result};

mod backend;

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Color(pub u8, pub u8, pub u8);

impl Color {
    /// The default palette (matplotlib's tab10): blue, orange, green, red, purple, brown, pink,
    /// grey, olive, cyan.
    pub const PALETTE: [Color; 10] = [
        Color(31, 119, 180),
        Color(255, 127, 14),
        Color(44, 160, 44),
        Color(214, 39, 40),
        Color(148, 103, 189),
        Color(140, 86, 75),
        Color(227, 119, 194),
        Color(127, 127, 127),
        Color(188, 189, 34),
        Color(23, 190, 207),
    ];
    /// Black.
    pub const BLACK: Color = Color(0, 0, 0);
    /// Mid grey (reference lines).
    pub const GREY: Color = Color(110, 110, 110);

    /// Colour `i` of [`Color::PALETTE`] (wrapping).
    pub fn palette(i: usize) -> Color {
        Self::PALETTE[i % Self::PALETTE.len()]
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesKind {
    /// A solid polyline.
    Line,
    /// A dashed polyline.
    Dashed,
    /// Filled circles only.
    Markers,
    /// A solid polyline with a circle at each point.
    LineMarkers,
}

/// One named data series: (x, y) points in drawing order.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (empty: not shown in the legend).
    pub name: String,
    /// The points; non-finite ones break the line and are not drawn.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub kind: SeriesKind,
    /// Colour; `None` picks palette colour `i` for the `i`-th series of the panel.
    pub color: Option<Color>,
    /// Stroke width (px) or marker radius (px).
    pub width: u32,
}

impl Series {
    fn with(name: impl Into<String>, points: Vec<(f64, f64)>, kind: SeriesKind) -> Self {
        Self {
            name: name.into(),
            points,
            kind,
            color: None,
            width: if matches!(kind, SeriesKind::Markers) {
                3
            } else {
                2
            },
        }
    }
    /// A solid line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::with(name, points, SeriesKind::Line)
    }
    /// A dashed line.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::with(name, points, SeriesKind::Dashed)
    }
    /// Markers only.
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::with(name, points, SeriesKind::Markers)
    }
    /// A line with markers.
    pub fn line_markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::with(name, points, SeriesKind::LineMarkers)
    }
    /// Sets the colour.
    pub fn color(mut self, c: Color) -> Self {
        self.color = Some(c);
        self
    }
    /// Sets the stroke width / marker radius in pixels (at least 1).
    pub fn width(mut self, w: u32) -> Self {
        self.width = w.max(1);
        self
    }
}

/// Geometry of a reference line.
#[derive(Debug, Clone, PartialEq)]
pub enum RefGeometry {
    /// y = value across the panel.
    Horizontal(f64),
    /// x = value across the panel.
    Vertical(f64),
    /// An arbitrary polyline in data coordinates (e.g. a bound curve).
    Polyline(Vec<(f64, f64)>),
}

/// A dashed reference line (bound, target, threshold).
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    /// Legend entry (empty: not in the legend).
    pub label: String,
    /// Where it is.
    pub geometry: RefGeometry,
    /// Colour (grey by default).
    pub color: Color,
}

impl RefLine {
    /// y = `y` across the panel.
    pub fn horizontal(label: impl Into<String>, y: f64) -> Self {
        Self {
            label: label.into(),
            geometry: RefGeometry::Horizontal(y),
            color: Color::GREY,
        }
    }
    /// x = `x` across the panel.
    pub fn vertical(label: impl Into<String>, x: f64) -> Self {
        Self {
            label: label.into(),
            geometry: RefGeometry::Vertical(x),
            color: Color::GREY,
        }
    }
    /// A dashed polyline through `points`.
    pub fn polyline(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            geometry: RefGeometry::Polyline(points),
            color: Color::GREY,
        }
    }
    /// Sets the colour.
    pub fn color(mut self, c: Color) -> Self {
        self.color = c;
        self
    }
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// The corner with the fewest data points under it (default).
    #[default]
    Auto,
    /// Upper right corner.
    UpperRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower right corner.
    LowerRight,
    /// Lower left corner.
    LowerLeft,
    /// No legend.
    Hidden,
}

/// One plot: axes, series, reference lines.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Caption above the plot.
    pub title: String,
    /// x axis label, with unit (e.g. `"t [s]"`).
    pub x_label: String,
    /// y axis label, with unit.
    pub y_label: String,
    /// Data series, drawn in order (later on top).
    pub series: Vec<Series>,
    /// Dashed reference lines, drawn beneath the series.
    pub ref_lines: Vec<RefLine>,
    /// Fixed x range (min < max); `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (min < max); `None` fits the data with a 5 % margin.
    pub y_range: Option<(f64, f64)>,
    /// Legend placement.
    pub legend: LegendPosition,
    /// Extend the y range upwards so the legend fits above the data (about 20 px per entry);
    /// panels that share a y range and have as many entries keep sharing it.
    pub legend_headroom: bool,
}

impl Panel {
    /// An empty panel with a title.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            ..Self::default()
        }
    }
    /// Sets the x axis label (include the unit).
    pub fn x_label(mut self, l: impl Into<String>) -> Self {
        self.x_label = l.into();
        self
    }
    /// Sets the y axis label (include the unit).
    pub fn y_label(mut self, l: impl Into<String>) -> Self {
        self.y_label = l.into();
        self
    }
    /// Adds a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    /// Adds a reference line.
    pub fn ref_line(mut self, r: RefLine) -> Self {
        self.ref_lines.push(r);
        self
    }
    /// Fixes the x range.
    pub fn x_range(mut self, min: f64, max: f64) -> Self {
        self.x_range = Some((min, max));
        self
    }
    /// Fixes the y range.
    pub fn y_range(mut self, min: f64, max: f64) -> Self {
        self.y_range = Some((min, max));
        self
    }
    /// Sets the legend position.
    pub fn legend(mut self, p: LegendPosition) -> Self {
        self.legend = p;
        self
    }
    /// Reserves room above the data for the legend (see [`Panel::legend_headroom`]).
    pub fn with_legend_headroom(mut self) -> Self {
        self.legend_headroom = true;
        self
    }

    /// The (min, max) of the finite data, series and reference lines, along x (`axis = 0`) or y.
    /// `None` when there is no finite value.
    pub fn data_range(&self, axis: usize) -> Option<(f64, f64)> {
        let pick = |p: &(f64, f64)| if axis == 0 { p.0 } else { p.1 };
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let mut push = |v: f64| {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        };
        for s in &self.series {
            s.points.iter().for_each(|p| push(pick(p)));
        }
        for r in &self.ref_lines {
            match &r.geometry {
                RefGeometry::Horizontal(y) if axis == 1 => push(*y),
                RefGeometry::Vertical(x) if axis == 0 => push(*x),
                RefGeometry::Polyline(pts) => pts.iter().for_each(|p| push(pick(p))),
                _ => {}
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    fn resolved_ranges(&self) -> ((f64, f64), (f64, f64)) {
        let x = valid_range(self.x_range)
            .or_else(|| self.data_range(0))
            .map(widen_degenerate)
            .unwrap_or((0.0, 1.0));
        let y = valid_range(self.y_range).unwrap_or_else(|| {
            self.data_range(1)
                .map(widen_degenerate)
                .map(|(lo, hi)| {
                    let m = 0.05 * (hi - lo);
                    (lo - m, hi + m)
                })
                .unwrap_or((-1.0, 1.0))
        });
        (x, y)
    }
}

fn valid_range(r: Option<(f64, f64)>) -> Option<(f64, f64)> {
    r.filter(|(a, b)| a.is_finite() && b.is_finite() && a < b)
}

fn widen_degenerate((lo, hi): (f64, f64)) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.5 * lo.abs() };
        (lo - d, hi + d)
    }
}

/// Number of decimals that resolves ticks of a span split into about 5 intervals.
fn tick_decimals(lo: f64, hi: f64) -> usize {
    let step = (hi - lo) / 5.0;
    if !(step.is_finite() && step > 0.0) {
        return 2;
    }
    let d = -step.log10().floor();
    d.clamp(0.0, 8.0) as usize
}

fn fmt_tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    // Avoid "-0.00".
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// Largest figure accepted, in pixels (width × height): 24 Mpx, a 72 MiB RGB buffer.
pub const MAX_PIXELS: u64 = 24_000_000;

/// A grid of panels with an optional overall title.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Overall title (empty: none).
    pub title: String,
    /// Size in pixels (SVG user units), width × height; each side 64..=8192 and at most
    /// [`MAX_PIXELS`] in all.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Grid rows; `0` means "as needed for `cols`".
    pub rows: usize,
    /// Grid columns (at least 1).
    pub cols: usize,
    /// Panels in row-major order.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// An empty 1-column figure, 900 × 520 px.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            width: 900,
            height: 520,
            rows: 0,
            cols: 1,
            panels: Vec::new(),
        }
    }
    /// Sets the size in pixels.
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }
    /// Sets the grid shape (rows × cols).
    pub fn grid(mut self, rows: usize, cols: usize) -> Self {
        self.rows = rows;
        self.cols = cols;
        self
    }
    /// Adds a panel (row-major).
    pub fn panel(mut self, p: Panel) -> Self {
        self.panels.push(p);
        self
    }

    /// Gives the panels at `indices` one common y range: the union of their own ranges (fixed
    /// or fitted), so side-by-side comparisons are read on the same scale. Indices out of range
    /// are ignored.
    pub fn share_y(mut self, indices: &[usize]) -> Self {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for &i in indices {
            if let Some(p) = self.panels.get(i) {
                let (_, (a, b)) = p.resolved_ranges();
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        if lo < hi {
            for &i in indices {
                if let Some(p) = self.panels.get_mut(i) {
                    p.y_range = Some((lo, hi));
                }
            }
        }
        self
    }

    fn name(&self) -> String {
        if self.title.is_empty() {
            "(untitled)".to_string()
        } else {
            self.title.clone()
        }
    }

    fn shape(&self) -> Result<(usize, usize)> {
        let cols = self.cols.max(1);
        let rows = if self.rows == 0 {
            self.panels.len().div_ceil(cols).max(1)
        } else {
            self.rows
        };
        if self.panels.len() > rows * cols {
            return Err(ReportError::InvalidFigure {
                figure: self.name(),
                message: format!(
                    "{} panels do not fit a {rows}×{cols} grid",
                    self.panels.len()
                ),
            });
        }
        let pixels = u64::from(self.width) * u64::from(self.height);
        if self.width < 64 || self.height < 64 || self.width > 8192 || self.height > 8192 {
            return Err(ReportError::InvalidFigure {
                figure: self.name(),
                message: format!(
                    "size {}×{} px is outside 64..=8192 per side",
                    self.width, self.height
                ),
            });
        }
        if pixels > MAX_PIXELS {
            return Err(ReportError::InvalidFigure {
                figure: self.name(),
                message: format!(
                    "size {}×{} px exceeds {MAX_PIXELS} pixels",
                    self.width, self.height
                ),
            });
        }
        Ok((rows, cols))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(n: usize) -> Vec<(f64, f64)> {
        (0..n).map(|k| (k as f64, (k as f64 * 0.3).sin())).collect()
    }

    // Expected: the SVG names every title, axis label and legend entry we gave it (plotters
    // writes text as <text> elements).
    #[test]
    fn svg_contains_labels_and_legend() {
        let fig = Figure::new("Overall")
            .grid(1, 2)
            .size(800, 400)
            .panel(
                Panel::new("Left")
                    .x_label("t [s]")
                    .y_label("e [-]")
                    .series(Series::line("alpha", sine(20)))
                    .ref_line(RefLine::horizontal("bound", 0.5)),
            )
            .panel(Panel::new("Right").series(Series::markers("beta", sine(10))));
        let svg = fig.to_svg_string().unwrap();
        for needle in [
            "Overall", "Left", "Right", "t [s]", "e [-]", "alpha", "beta", "bound",
        ] {
            assert!(svg.contains(needle), "missing {needle}");
        }
    }

    // Expected: PNG decodes back to the requested size and is not a blank page (some pixels are
    // the palette's blue, 31,119,180, the first series colour).
    #[test]
    fn png_has_size_and_series_colour() {
        let fig = Figure::new("")
            .size(320, 200)
            .panel(Panel::new("p").series(Series::line("s", sine(30)).width(3)));
        let png = fig.to_png_bytes().unwrap();
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (320, 200));
        let blue = img.pixels().filter(|p| p.0 == [31, 119, 180]).count();
        assert!(blue > 50, "only {blue} series pixels");
    }

    // Expected (issue 12 item 10): a million-point trace gives an SVG of the size of a short
    // one: a 640-px figure has about 560 plot columns, at most 4 points each are drawn (about
    // 30 kB of path), where the million points took about 12 MB.
    #[test]
    fn issue12_item10_a_long_trace_gives_a_proportionate_figure() {
        let pts: Vec<(f64, f64)> = (0..1_000_000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                (t, t.sin() + (k % 13) as f64 * 1e-3)
            })
            .collect();
        let fig = Figure::new("long")
            .size(640, 400)
            .panel(Panel::new("p").series(Series::line("s", pts)));
        let svg = fig.to_svg_string().unwrap();
        assert!(svg.len() < 200_000, "{} bytes", svg.len());
        fig.to_png_bytes().unwrap();
    }

    // Expected: NaN/inf points are skipped (no "NaN" text in the SVG) and an all-NaN series does
    // not break rendering.
    #[test]
    fn non_finite_points_are_skipped() {
        let mut pts = sine(20);
        pts[5].1 = f64::NAN;
        pts[9].1 = f64::INFINITY;
        let fig = Figure::new("nan").panel(
            Panel::new("p")
                .series(Series::line("gappy", pts))
                .series(Series::line("void", vec![(0.0, f64::NAN)])),
        );
        let svg = fig.to_svg_string().unwrap();
        assert!(!svg.to_lowercase().contains("nan\""), "NaN leaked into SVG");
        assert!(svg.contains("void"));
        fig.to_png_bytes().unwrap();
    }

    // Expected: ranges come from the data (closed form: min/max of the points, y ± 5 %),
    // and a degenerate range is widened.
    #[test]
    fn ranges_fit_data() {
        let p = Panel::new("")
            .series(Series::line("", vec![(0.0, 1.0), (2.0, 3.0)]))
            .ref_line(RefLine::vertical("", 5.0));
        let ((x0, x1), (y0, y1)) = p.resolved_ranges();
        assert_eq!((x0, x1), (0.0, 5.0));
        assert!((y0 - 0.9).abs() < 1e-12 && (y1 - 3.1).abs() < 1e-12);
        let q = Panel::new("").series(Series::line("", vec![(1.0, 2.0)]));
        let ((a, b), (c, d)) = q.resolved_ranges();
        assert!(a < 1.0 && b > 1.0 && c < 2.0 && d > 2.0);
    }

    // Expected: share_y gives both panels the union of their fitted ranges.
    #[test]
    fn share_y_unites_ranges() {
        let fig = Figure::new("")
            .grid(1, 2)
            .panel(Panel::new("").series(Series::line("", vec![(0.0, 0.0), (1.0, 1.0)])))
            .panel(Panel::new("").series(Series::line("", vec![(0.0, -2.0), (1.0, 0.0)])))
            .share_y(&[0, 1]);
        assert_eq!(fig.panels[0].y_range, fig.panels[1].y_range);
        let (lo, hi) = fig.panels[0].y_range.unwrap();
        assert!(lo <= -2.0 && hi >= 1.0);
    }

    // Expected: a grid too small for its panels is a typed error naming the figure.
    #[test]
    fn too_many_panels_is_an_error() {
        let fig = Figure::new("crowded")
            .grid(1, 1)
            .panel(Panel::new("a"))
            .panel(Panel::new("b"));
        let err = fig.to_svg_string().unwrap_err();
        assert!(err.to_string().contains("crowded"), "{err}");
    }

    // Expected: rendering is deterministic (embedded font, no clock): the same figure gives
    // byte-identical SVG and PNG, also when rendered from several threads at once.
    #[test]
    fn rendering_is_deterministic() {
        let fig = Figure::new("det").size(400, 300).panel(
            Panel::new("p")
                .x_label("t [s]")
                .series(Series::line("s", sine(40)))
                .ref_line(RefLine::horizontal("r", 0.2)),
        );
        let (svg, png) = (fig.to_svg_string().unwrap(), fig.to_png_bytes().unwrap());
        let handles: Vec<_> = (0..4)
            .map(|_| {
                let f = fig.clone();
                std::thread::spawn(move || (f.to_svg_string().unwrap(), f.to_png_bytes().unwrap()))
            })
            .collect();
        for h in handles {
            let (s2, p2) = h.join().unwrap();
            assert_eq!(s2, svg);
            assert_eq!(p2, png);
        }
    }

    // Expected: tick formatting resolves a 5-step span and never prints "-0".
    #[test]
    fn tick_format() {
        assert_eq!(tick_decimals(0.0, 10.0), 0);
        assert_eq!(tick_decimals(0.0, 1.0), 1);
        assert_eq!(tick_decimals(-0.02, 0.02), 3);
        assert_eq!(fmt_tick(-0.0001, 2), "0.00");
        assert_eq!(fmt_tick(-0.5, 1), "-0.5");
    }
}
