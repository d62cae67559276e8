//! SVG figures: 2-D line and scatter charts (one chart or a grid of subplots) drawn with
//! [`plotters`], and 3-D scenes (points, convex polytopes and paths) in orthographic projection.
//!
//! The 3-D scene stays hand-written: plotters' 3-D charts draw polygons, points and paths in the
//! order they are given (only its box element sorts its own faces) and draw no face as a back
//! face, so the points inside a polytope could not be shown between its back and front faces,
//! and the facets-to-faces step and the compact point clouds would be ours anyway.
//!
//! ```
//! use qpgen_workspace::plot::{chart_svg, Chart, Series, Style};
//! let t: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.1).collect();
//! let chart = Chart {
//!     title: "Joint angle".into(),
//!     x_label: "time [s]".into(),
//!     y_label: "theta1 [deg]".into(),
//!     series: vec![Series::new("theta1", t.clone(), t.iter().map(|s| 90.0 * s.sin()).collect(),
//!         Style::line("#1f77b4"))],
//!     hlines: vec![(80.0, Style::dashed("#d62728"), "limit".into())],
//!     ..Chart::default()
//! };
//! let svg = chart_svg(&chart, 640.0, 400.0);
//! assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
//! ```
//!
//! A 3-D scene: the faces of the unit cube from its facets and vertices, with points inside.
//!
//! ```
//! use qpgen_workspace::plot::{polytope_faces, scene_svg, PointSet3, Polytope3, Scene3, View};
//! let normals = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0],
//!     [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
//! let offsets = [1.0, 0.0, 1.0, 0.0, 1.0, 0.0];
//! let vertices: Vec<[f64; 3]> = (0..8)
//!     .map(|i| [0, 1, 2].map(|k| f64::from((i >> k) & 1)))
//!     .collect();
//! let faces = polytope_faces(&normals, &offsets, &vertices, 1e-9);
//! assert_eq!(faces.len(), 6);
//! let scene = Scene3 {
//!     title: "(b) polytope".into(),
//!     points: vec![PointSet3::new("feasible", vec![[0.5, 0.5, 0.5]], "#2ca02c")],
//!     polytopes: vec![Polytope3::new("P", faces, "#1f77b4")],
//!     ..Scene3::default()
//! };
//! let svg = scene_svg(&scene, &View::default(), 500.0, 450.0);
//! assert!(svg.contains(r#"xmlns="http://www.w3.org/2000/svg""#));
//! ```
//!
//! The output is a complete SVG document, deterministic for equal inputs (no timestamps, no
//! random ids; charts in whole pixels, scenes with at most 2 decimals) and readable in browsers
//! and by `rsvg-convert`. Charts need no fonts to be drawn: plotters estimates text widths and
//! writes `<text>` elements. Text and every user-supplied attribute are escaped (charts take
//! colours as `#rgb`, `#rrggbb` or a few names, and draw unknown ones black). Nothing here
//! panics: NaN and infinite values are skipped (a line is broken there), empty inputs give an
//! empty frame, and nonsensical sizes fall back to defaults.
//!
//! Large point clouds stay small on disk: the points of one set that are adjacent in drawing
//! order share one `<path>` of tiny (0.01 pixel) round-capped segments (about 17 bytes a point), and
//! [`PointSet3::max_points`] thins a set deterministically.

use std::fmt::{self, Write as _};

use plotters::backend::{DrawingBackend, SVGBackend};
use plotters::chart::{ChartBuilder, ChartContext, SeriesLabelPosition};
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::drawing::{DrawingArea, DrawingAreaErrorKind, IntoDrawingArea};
use plotters::element::{
    Circle, Cross, DashedPathElement, EmptyElement, IntoDynElement, Rectangle, Text,
};
use plotters::series::{DashedLineSeries, LineSeries};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, FontDesc, FontStyle, IntoFont, RGBColor, ShapeStyle, WHITE};

/// A categorical colour palette (matplotlib's "tab10"); [`Style::palette`] cycles through it.
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// Width and height used when a size passed in is not a positive finite number.
const DEFAULT_SIZE: (f64, f64) = (640.0, 400.0);
/// Font size of tick labels, legends and other small text, in pixels.
const FONT_SMALL: f64 = 11.0;
/// Font size of axis labels, in pixels.
const FONT_LABEL: f64 = 12.0;
/// Font size of titles, in pixels.
const FONT_TITLE: f64 = 14.0;
/// Estimated advance of one character, times the font size (a sans-serif font's average).
const CHAR_WIDTH: f64 = 0.6;

// ---------------------------------------------------------------------------------------------
// Styles
// ---------------------------------------------------------------------------------------------

/// The shape drawn at each data point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Marker {
    /// A filled disc.
    Circle,
    /// An `x` made of two strokes.
    Cross,
    /// A filled axis-aligned square.
    Square,
}

/// How a series, path or reference line is drawn.
///
/// A line is drawn when `width > 0`. Markers, when set, have a diameter of
/// `max(6, 3 * width)` pixels, so [`Style::points`] (width 0) draws 6-pixel markers only.
#[derive(Clone, Debug, PartialEq)]
pub struct Style {
    /// Any SVG colour, e.g. `"#1f77b4"` or `"black"`.
    pub color: String,
    /// Line width in pixels; `0` draws no line (markers only).
    pub width: f64,
    /// An SVG `stroke-dasharray`, e.g. `"6 4"`; `None` draws a solid line. Charts draw even
    /// dashes, of the pattern's first dash and gap.
    pub dash: Option<String>,
    /// The marker drawn at every point, if any.
    pub marker: Option<Marker>,
}

impl Style {
    /// A solid line of width 1.5.
    #[must_use]
    pub fn line(color: &str) -> Self {
        Self {
            color: color.to_owned(),
            width: 1.5,
            dash: None,
            marker: None,
        }
    }

    /// A dashed line (`6 4`) of width 1.5.
    #[must_use]
    pub fn dashed(color: &str) -> Self {
        Self {
            dash: Some("6 4".to_owned()),
            ..Self::line(color)
        }
    }

    /// Circle markers without a line.
    #[must_use]
    pub fn points(color: &str) -> Self {
        Self {
            color: color.to_owned(),
            width: 0.0,
            dash: None,
            marker: Some(Marker::Circle),
        }
    }

    /// A solid line in colour `index` of [`PALETTE`] (cycling).
    #[must_use]
    pub fn palette(index: usize) -> Self {
        Self::line(PALETTE[index % PALETTE.len()])
    }

    /// The same style with another line width.
    #[must_use]
    pub fn with_width(mut self, width: f64) -> Self {
        self.width = width;
        self
    }

    /// The same style with a marker at every point.
    #[must_use]
    pub fn with_marker(mut self, marker: Marker) -> Self {
        self.marker = Some(marker);
        self
    }

    /// The same style with a dash pattern (an SVG `stroke-dasharray`).
    #[must_use]
    pub fn with_dash(mut self, dash: &str) -> Self {
        self.dash = Some(dash.to_owned());
        self
    }

    /// The line width, or 0 when it is not a positive finite number (then no line is drawn).
    fn line_width(&self) -> f64 {
        if self.width.is_finite() && self.width > 0.0 {
            self.width.min(50.0)
        } else {
            0.0
        }
    }

    /// The marker diameter in pixels.
    fn marker_size(&self) -> f64 {
        (3.0 * self.line_width()).max(6.0)
    }
}

impl Default for Style {
    /// A solid line in the first palette colour.
    fn default() -> Self {
        Self::palette(0)
    }
}

// ---------------------------------------------------------------------------------------------
// 2-D charts
// ---------------------------------------------------------------------------------------------

/// One data series of a [`Chart`]: points `(x[i], y[i])` joined in order.
///
/// Points where `x` or `y` is not finite are skipped and break the line. If `x` and `y` differ in
/// length, the extra values are ignored.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Series {
    /// The legend entry; an empty name gives no entry.
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// How the series is drawn.
    pub style: Style,
}

impl Series {
    /// A series from its parts.
    #[must_use]
    pub fn new(name: &str, x: Vec<f64>, y: Vec<f64>, style: Style) -> Self {
        Self {
            name: name.to_owned(),
            x,
            y,
            style,
        }
    }
}

/// A 2-D chart: axes with ticks, grid lines, labels, series, reference lines and a legend.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Chart {
    /// Title above the plot area; empty for none.
    pub title: String,
    /// Label below the x axis; empty for none.
    pub x_label: String,
    /// Label left of the y axis (rotated); empty for none.
    pub y_label: String,
    /// The data, drawn in order (later series on top).
    pub series: Vec<Series>,
    /// Fixed x range `(min, max)`; `None` (or a non-finite range) fits the data exactly.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range `(min, max)`; `None` (or a non-finite range) fits the data and the reference
    /// lines with a 5 % margin.
    pub y_range: Option<(f64, f64)>,
    /// Horizontal reference lines `(y, style, label)`, e.g. joint limits. The label, if not
    /// empty, is written above the line's right end.
    pub hlines: Vec<(f64, Style, String)>,
}

impl Chart {
    /// An empty chart with a title and axis labels.
    #[must_use]
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.to_owned(),
            x_label: x_label.to_owned(),
            y_label: y_label.to_owned(),
            ..Self::default()
        }
    }
}

/// One chart as an SVG document of `width` x `height` pixels.
#[must_use]
pub fn chart_svg(chart: &Chart, width: f64, height: f64) -> String {
    charts_svg(std::slice::from_ref(chart), 1, width, height, "")
}

/// A grid of charts (subplots), `columns` per row (at least 1), each in a cell of
/// `cell_width` x `cell_height` pixels, under an overall `title` (empty for none).
#[must_use]
pub fn charts_svg(
    charts: &[Chart],
    columns: usize,
    cell_width: f64,
    cell_height: f64,
    title: &str,
) -> String {
    let cell = (
        pixels(cell_width, DEFAULT_SIZE.0),
        pixels(cell_height, DEFAULT_SIZE.1),
    );
    let cols = columns.max(1).min(charts.len().max(1));
    let rows = charts.len().div_ceil(cols).max(1);
    let band = if title.is_empty() { 0 } else { 32 };
    let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let size = (
        cell.0.saturating_mul(count(cols)),
        cell.1.saturating_mul(count(rows)).saturating_add(band),
    );
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        // The string backend cannot fail to write; a layout error (an area too small for its
        // labels) leaves a chart unfinished in a still complete document.
        let _ = root.fill(&WHITE);
        if !title.is_empty() {
            let style = font(FONT_TITLE + 2.0)
                .style(FontStyle::Bold)
                .color(&RGBColor(0x11, 0x11, 0x11))
                .pos(Pos::new(HPos::Center, VPos::Top));
            let at = (i32::try_from(size.0 / 2).unwrap_or(i32::MAX), 8);
            let _ = root.draw(&Text::new(clean(title), at, style));
        }
        let (_, body) = root.split_vertically(band);
        let cells = body.split_evenly((rows, cols));
        for (chart, area) in charts.iter().zip(&cells) {
            let _ = draw_chart(area, chart);
        }
        let _ = root.present();
    }
    out
}

/// The result of drawing with plotters on `DB`.
type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Draws `chart` into `area` with plotters: frame, mesh, tick and axis labels, reference lines,
/// series and legend.
fn draw_chart<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, chart: &Chart) -> Drawn<DB> {
    let bounds = chart_bounds(chart);
    let (xlo, xhi, ylo, yhi) = (bounds.x, bounds.x + bounds.w, bounds.y, bounds.y + bounds.h);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(10)
        .margin_right(24)
        .x_label_area_size(if chart.x_label.is_empty() { 24 } else { 42 })
        .y_label_area_size(if chart.y_label.is_empty() { 48 } else { 66 });
    if !chart.title.is_empty() {
        let style = font(FONT_TITLE)
            .style(FontStyle::Bold)
            .color(&RGBColor(0x11, 0x11, 0x11));
        builder.caption(clean(&chart.title), style);
    }
    let mut ctx = builder.build_cartesian_2d(xlo..xhi, ylo..yhi)?;
    let (width, height) = ctx.plotting_area().dim_in_pixel();
    let mut mesh = ctx.configure_mesh();
    mesh.max_light_lines(0)
        .bold_line_style(RGBColor(0xe6, 0xe6, 0xe6))
        .axis_style(RGBColor(0x55, 0x55, 0x55))
        .label_style(font(FONT_SMALL).color(&RGBColor(0x33, 0x33, 0x33)))
        .axis_desc_style(font(FONT_LABEL).color(&RGBColor(0x22, 0x22, 0x22)))
        // Plotters takes the most ticks it may draw: twice the number aimed at.
        .x_labels(2 * tick_target(f64::from(width), 90.0))
        .y_labels(2 * tick_target(f64::from(height), 45.0));
    let (x_desc, y_desc) = (clean(&chart.x_label), clean(&chart.y_label));
    if !x_desc.is_empty() {
        mesh.x_desc(x_desc);
    }
    if !y_desc.is_empty() {
        mesh.y_desc(y_desc);
    }
    mesh.draw()?;

    draw_hlines(&mut ctx, chart, bounds)?;

    let mut named = false;
    for series in &chart.series {
        let name = clean(&series.name);
        if !name.is_empty() {
            // An empty element that carries the legend entry, drawn or not drawn data alike.
            let style = series.style.clone();
            ctx.draw_series(std::iter::empty::<EmptyElement<(f64, f64), DB>>())?
                .label(name)
                .legend(move |(x, y)| legend_sample(&style, x, y));
            named = true;
        }
        if series.style.line_width() > 0.0 {
            for run in visible_runs(series, bounds) {
                draw_line(&mut ctx, &series.style, run)?;
            }
        }
        if let Some(marker) = series.style.marker {
            let inside: Vec<(f64, f64)> = finite_points(series)
                .filter(|&p| bounds.contains(p, 0.0))
                .collect();
            draw_markers(&mut ctx, &series.style, marker, &inside)?;
        }
    }
    if named {
        ctx.configure_series_labels()
            .position(legend_position(chart, bounds))
            .margin(8)
            .legend_area_size(30)
            .label_font(font(FONT_SMALL).color(&RGBColor(0x22, 0x22, 0x22)))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0xbb, 0xbb, 0xbb))
            .draw()?;
    }
    Ok(())
}

/// The data range a chart shows, `x` to `x + w` by `y` to `y + h`: the fixed ranges, or the
/// data's (with a 5 % margin in y, where the reference lines count too).
fn chart_bounds(chart: &Chart) -> Rect {
    let (xlo, xhi) = finite_span(axis_range(
        chart.x_range,
        min_max(
            chart
                .series
                .iter()
                .flat_map(|s| finite_points(s).map(|p| p.0)),
        ),
        0.0,
    ));
    let (ylo, yhi) = finite_span(axis_range(
        chart.y_range,
        min_max(
            chart
                .series
                .iter()
                .flat_map(|s| finite_points(s).map(|p| p.1))
                .chain(chart.hlines.iter().map(|l| l.0)),
        ),
        0.05,
    ));
    Rect {
        x: xlo,
        y: ylo,
        w: xhi - xlo,
        h: yhi - ylo,
    }
}

/// The chart's reference lines inside the y range, across the plot area, each with its label
/// above its right end.
fn draw_hlines<DB: DrawingBackend>(
    ctx: &mut Ctx<'_, DB>,
    chart: &Chart,
    bounds: Rect,
) -> Drawn<DB> {
    let (xlo, xhi) = (bounds.x, bounds.x + bounds.w);
    for (v, style, label) in &chart.hlines {
        if !(v.is_finite() && (bounds.y..=bounds.y + bounds.h).contains(v)) {
            continue;
        }
        let line = Style {
            width: style.line_width().max(1.0),
            marker: None,
            ..style.clone()
        };
        draw_line(ctx, &line, vec![(xlo, *v), (xhi, *v)])?;
        let label = clean(label);
        if !label.is_empty() {
            let text = font(10.0)
                .color(&rgb(&style.color))
                .pos(Pos::new(HPos::Right, VPos::Bottom));
            ctx.plotting_area()
                .draw(&(EmptyElement::at((xhi, *v)) + Text::new(label, (-4, -4), text)))?;
        }
    }
    Ok(())
}

/// The 2-D chart context [`draw_chart`] draws into.
type Ctx<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// One polyline of `points` in `style`: solid, or dashed with the first dash and gap of the
/// style's pattern (plotters draws even dashes only, so `8 3 2 3` becomes `8 3`).
fn draw_line<DB: DrawingBackend>(
    ctx: &mut Ctx<'_, DB>,
    style: &Style,
    points: Vec<(f64, f64)>,
) -> Drawn<DB> {
    let shape = stroke(style);
    match dash_pattern(style) {
        Some((dash, gap)) => ctx.draw_series(DashedLineSeries::new(points, dash, gap, shape))?,
        None => ctx.draw_series(LineSeries::new(points, shape))?,
    };
    Ok(())
}

/// A marker of `style` at each of `points`.
fn draw_markers<DB: DrawingBackend>(
    ctx: &mut Ctx<'_, DB>,
    style: &Style,
    marker: Marker,
    points: &[(f64, f64)],
) -> Drawn<DB> {
    let color = rgb(&style.color);
    let r = marker_radius(style);
    match marker {
        Marker::Circle => {
            ctx.draw_series(points.iter().map(|&p| Circle::new(p, r, color.filled())))?;
        }
        Marker::Cross => {
            let line = color.stroke_width(stroke_pixels(style.line_width().max(1.5)));
            ctx.draw_series(points.iter().map(|&p| Cross::new(p, r, line)))?;
        }
        Marker::Square => {
            ctx.draw_series(points.iter().map(|&p| {
                EmptyElement::at(p) + Rectangle::new([(-r, -r), (r, r)], color.filled())
            }))?;
        }
    }
    Ok(())
}

/// The legend's sample of `style` at `(x, y)`: a 20-pixel line, dashed like the series, and the
/// marker, if any. The
/// parts a style does not have are drawn transparent, which plotters leaves out of the SVG (so
/// that every sample has one type, as a legend needs).
fn legend_sample<'a, DB: DrawingBackend + 'a>(
    style: &Style,
    x: i32,
    y: i32,
) -> impl IntoDynElement<'a, DB, (i32, i32)> {
    let color = rgb(&style.color);
    let hidden: ShapeStyle = color.mix(0.0).into();
    let shown = |visible: bool, shape: ShapeStyle| if visible { shape } else { hidden };
    let r = marker_radius(style);
    let line = shown(style.line_width() > 0.0, stroke(style));
    let (dash, gap) = dash_pattern(style).unwrap_or((20, 0));
    let marker = |m: Marker, shape: ShapeStyle| shown(style.marker == Some(m), shape);
    EmptyElement::at((x, y))
        + DashedPathElement::new(vec![(0, 0), (20, 0)], dash, gap, line)
        + Circle::new((10, 0), r, marker(Marker::Circle, color.filled()))
        + Cross::new((10, 0), r, marker(Marker::Cross, stroke(style)))
        + Rectangle::new(
            [(10 - r, -r), (10 + r, r)],
            marker(Marker::Square, color.filled()),
        )
}

/// The corner of the plot area whose quarter holds the fewest data points, a reference line's
/// label counting as 1000 (ties in the order upper right, upper left, lower right, lower left).
fn legend_position(chart: &Chart, bounds: Rect) -> SeriesLabelPosition {
    let (mx, my) = (bounds.x + bounds.w / 2.0, bounds.y + bounds.h / 2.0);
    let labels = chart
        .hlines
        .iter()
        .filter(|(_, _, label)| !label.trim().is_empty())
        .map(|&(v, _, _)| ((bounds.x + bounds.w, v), 1000));
    let points = chart.series.iter().flat_map(finite_points).map(|p| (p, 1));
    let mut counts = [0usize; 4];
    for (p, weight) in points.chain(labels) {
        if bounds.contains(p, 0.0) {
            counts[usize::from(p.0 < mx) + 2 * usize::from(p.1 < my)] += weight;
        }
    }
    match (0..4).min_by_key(|&k| counts[k]) {
        Some(1) => SeriesLabelPosition::UpperLeft,
        Some(2) => SeriesLabelPosition::LowerRight,
        Some(3) => SeriesLabelPosition::LowerLeft,
        _ => SeriesLabelPosition::UpperRight,
    }
}

/// The finite points `(x[i], y[i])` of a series.
fn finite_points(series: &Series) -> impl Iterator<Item = (f64, f64)> + '_ {
    series
        .x
        .iter()
        .zip(&series.y)
        .map(|(&x, &y)| (x, y))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
}

/// The pieces of a series' line inside `bounds` (data coordinates), each with at least two
/// points: plotters does not clip, so a segment is cut where it leaves the plot area and a
/// non-finite point ends a piece.
fn visible_runs(series: &Series, bounds: Rect) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    let mut flush = |run: &mut Vec<(f64, f64)>| {
        if run.len() >= 2 {
            runs.push(std::mem::take(run));
        } else {
            run.clear();
        }
    };
    for (&x, &y) in series.x.iter().zip(&series.y) {
        if !(x.is_finite() && y.is_finite()) {
            flush(&mut run);
            prev = None;
            continue;
        }
        if let Some(a) = prev {
            match clip_segment(a, (x, y), bounds) {
                Some(c) => {
                    if run.is_empty() || c.start_moved {
                        flush(&mut run);
                        run.push(c.start);
                    }
                    run.push(c.end);
                    if c.end_moved {
                        flush(&mut run);
                    }
                }
                None => flush(&mut run),
            }
        }
        prev = Some((x, y));
    }
    flush(&mut run);
    runs
}

/// `(lo, hi)` with finite ends and a finite length: plotters' tick search does not end on an
/// infinite one.
fn finite_span((lo, hi): (f64, f64)) -> (f64, f64) {
    let limit = f64::MAX / 4.0;
    (lo.clamp(-limit, limit), hi.clamp(-limit, limit))
}

/// The sans-serif font of `size` pixels. Plotters writes `size / 1.24` into the SVG, so this
/// undoes that scaling.
fn font(size: f64) -> FontDesc<'static> {
    ("sans-serif", size * 1.24).into_font()
}

/// The line style of `style` (its colour and width, at least 1 pixel).
fn stroke(style: &Style) -> ShapeStyle {
    rgb(&style.color).stroke_width(stroke_pixels(style.line_width()))
}

/// A line width rounded to whole pixels, at least 1 (plotters' widths are integers).
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    reason = "line widths are clamped to 1..=50 first"
)]
fn stroke_pixels(width: f64) -> u32 {
    width.round().clamp(1.0, 50.0) as u32
}

/// Half the marker size of `style`, in whole pixels.
#[allow(
    clippy::cast_possible_truncation,
    reason = "marker sizes are at most 150 pixels"
)]
fn marker_radius(style: &Style) -> i32 {
    (style.marker_size() / 2.0).round() as i32
}

/// The first dash and gap of a style's dash pattern in whole pixels, or `None` for a solid line
/// (no pattern, or one without a positive dash).
#[allow(
    clippy::cast_possible_truncation,
    reason = "dash lengths are clamped to 1..=1000 first"
)]
fn dash_pattern(style: &Style) -> Option<(i32, i32)> {
    let mut lengths = style
        .dash
        .as_deref()?
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter_map(|s| s.parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .map(|v| v.round().clamp(1.0, 1000.0) as i32);
    let dash = lengths.next()?;
    Some((dash, lengths.next().unwrap_or(dash)))
}

/// An SVG colour as plotters' RGB: `#rgb`, `#rrggbb` or one of a few names; anything else is
/// drawn black.
fn rgb(color: &str) -> RGBColor {
    let named = match color.trim().to_ascii_lowercase().as_str() {
        "white" => Some([255, 255, 255]),
        "red" => Some([255, 0, 0]),
        "green" => Some([0, 128, 0]),
        "blue" => Some([0, 0, 255]),
        "gray" | "grey" => Some([128, 128, 128]),
        "orange" => Some([255, 165, 0]),
        _ => None,
    };
    let [r, g, b] = parse_hex(color.trim()).or(named).unwrap_or([0, 0, 0]);
    RGBColor(r, g, b)
}

/// A size in whole pixels: [`sanitize_size`] rounded.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    reason = "sizes are clamped to 20..=100000 first"
)]
fn pixels(v: f64, default: f64) -> u32 {
    sanitize_size(v, default).round() as u32
}

/// Text for plotters, which escapes XML's special characters itself: line breaks and tabs
/// become spaces, and characters XML 1.0 forbids are dropped.
fn clean(text: &str) -> String {
    text.chars()
        .filter_map(|c| match c {
            '\t' | '\n' | '\r' => Some(' '),
            c if u32::from(c) < 0x20 || c == '\u{fffe}' || c == '\u{ffff}' => None,
            c => Some(c),
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Hand-written SVG helpers of the 3-D scenes (and range and clipping helpers of the charts)
// ---------------------------------------------------------------------------------------------

/// Tick values for the interval `[lo, hi]`: the multiples of a step of 1, 2 or 5 times a power
/// of ten that lie in the interval, about `target` of them (at least 2 when the interval is not
/// empty). Returns `[lo]` when `lo == hi` and nothing when the interval is empty or not finite.
/// The 3-D scenes' axes use them; the charts' ticks are plotters'.
#[must_use]
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    ticks_with_step(lo, hi, target).0
}

/// A point on screen, in pixels.
type Pt = (f64, f64);

/// A rectangle in pixels.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Rect {
    fn contains(&self, p: (f64, f64), slack: f64) -> bool {
        p.0 >= self.x - slack
            && p.0 <= self.x + self.w + slack
            && p.1 >= self.y - slack
            && p.1 <= self.y + self.h + slack
    }
}

/// Liang-Barsky clipping of the segment `a`-`b` to `r`: the clipped segment and whether its
/// start and its end were moved, or `None` when nothing of it is inside.
fn clip_segment(a: (f64, f64), b: (f64, f64), r: Rect) -> Option<Clipped> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0 = 0.0_f64;
    let mut t1 = 1.0_f64;
    for (p, q) in [
        (-dx, a.0 - r.x),
        (dx, r.x + r.w - a.0),
        (-dy, a.1 - r.y),
        (dy, r.y + r.h - a.1),
    ] {
        if p.abs() < f64::MIN_POSITIVE {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    if !(dx.is_finite() && dy.is_finite()) {
        return None;
    }
    Some(Clipped {
        start: (a.0 + t0 * dx, a.1 + t0 * dy),
        end: (a.0 + t1 * dx, a.1 + t1 * dy),
        start_moved: t0 > 0.0,
        end_moved: t1 < 1.0,
    })
}

/// A segment clipped by [`clip_segment`].
struct Clipped {
    start: (f64, f64),
    end: (f64, f64),
    start_moved: bool,
    end_moved: bool,
}

/// A short sample of `style` (line and marker) from `x0` to `x1` at height `y`, for a legend.
fn push_legend_sample(out: &mut String, style: &Style, x0: f64, x1: f64, y: f64) {
    let lw = style.line_width();
    if lw > 0.0 {
        let _ = write!(
            out,
            r#"<path d="M{} {}H{}" fill="none" stroke="{}" stroke-width="{}""#,
            N(x0),
            N(y),
            N(x1),
            Esc(&style.color),
            N(lw)
        );
        push_dash(out, style);
        let _ = writeln!(out, "/>");
    }
    if let Some(marker) = style.marker {
        push_markers(
            out,
            marker,
            &style.color,
            style.marker_size(),
            lw,
            1.0,
            &[(f64::midpoint(x0, x1), y)],
        );
    }
}

/// One `<path>` with a marker of diameter `size` at every point of `pts` (nothing if empty).
fn push_markers(
    out: &mut String,
    marker: Marker,
    color: &str,
    size: f64,
    line_width: f64,
    opacity: f64,
    pts: &[(f64, f64)],
) {
    if pts.is_empty() {
        return;
    }
    let _ = write!(out, r#"<path d=""#);
    match marker {
        Marker::Circle | Marker::Square => {
            for p in pts {
                let _ = write!(out, "M{} {}h0.01", N(p.0), N(p.1));
            }
        }
        Marker::Cross => {
            let a = 0.4 * size;
            for p in pts {
                let _ = write!(
                    out,
                    "M{} {}l{} {}M{} {}l{} {}",
                    N(p.0 - a),
                    N(p.1 - a),
                    N(2.0 * a),
                    N(2.0 * a),
                    N(p.0 - a),
                    N(p.1 + a),
                    N(2.0 * a),
                    N(-2.0 * a)
                );
            }
        }
    }
    let (width, cap) = match marker {
        Marker::Circle => (size, "round"),
        Marker::Square => (size * 0.85, "square"),
        Marker::Cross => (line_width.max(1.5), "butt"),
    };
    let _ = write!(
        out,
        r#"" fill="none" stroke="{}" stroke-width="{}" stroke-linecap="{cap}""#,
        Esc(color),
        N(width)
    );
    if opacity < 1.0 {
        let _ = write!(out, r#" stroke-opacity="{}""#, N(opacity));
    }
    let _ = writeln!(out, "/>");
}

/// ` stroke-dasharray="..."` when the style is dashed.
fn push_dash(out: &mut String, style: &Style) {
    if let Some(dash) = &style.dash {
        if !dash.trim().is_empty() {
            let _ = write!(out, r#" stroke-dasharray="{}""#, Esc(dash));
        }
    }
}

/// A bold, centred title with its baseline at `y`.
fn push_title(out: &mut String, title: &str, x: f64, y: f64, size: f64) {
    let _ = writeln!(
        out,
        r##"<text x="{}" y="{}" font-size="{}" font-weight="bold" fill="#111111" text-anchor="middle">{}</text>"##,
        N(x),
        N(y),
        N(size),
        Esc(title)
    );
}

/// The range of one axis: the fixed range if it is usable, else the data range widened by
/// `margin` (a fraction of its length); degenerate ranges are widened to a non-empty one.
fn axis_range(fixed: Option<(f64, f64)>, data: Option<(f64, f64)>, margin: f64) -> (f64, f64) {
    if let Some((a, b)) = fixed {
        if a.is_finite() && b.is_finite() {
            return widen((a.min(b), a.max(b)));
        }
    }
    match data {
        Some((lo, hi)) => {
            let pad = (hi - lo) * margin;
            let padded = (lo - pad, hi + pad);
            if padded.0.is_finite() && padded.1.is_finite() {
                widen(padded)
            } else {
                widen((lo, hi))
            }
        }
        None => (0.0, 1.0),
    }
}

/// `(lo, hi)` made non-degenerate: an empty interval becomes one of width `2 max(1, |lo|)/10`
/// (at least 2 for 0).
fn widen((lo, hi): (f64, f64)) -> (f64, f64) {
    let scale = lo.abs().max(hi.abs());
    if hi - lo > scale * 1e-12 && (hi - lo).is_finite() {
        (lo, hi)
    } else if scale == 0.0 {
        (-1.0, 1.0)
    } else {
        let half = (scale * 0.1).min(f64::MAX / 4.0);
        (lo - half, hi + half)
    }
}

/// Minimum and maximum of the finite values, if there are any.
fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// About one tick per `spacing` pixels of an axis of `length` pixels, 2 to 10 ticks.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    reason = "the value is clamped to 2..=10 first"
)]
fn tick_target(length: f64, spacing: f64) -> usize {
    (length / spacing).round().clamp(2.0, 10.0) as usize
}

/// The ticks of [`nice_ticks`] and their step (0 when there is none).
fn ticks_with_step(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return (Vec::new(), 0.0);
    }
    let span = hi - lo;
    if span <= 0.0 || !span.is_finite() {
        return (vec![lo], 0.0);
    }
    let raw = span / count_f64(target.clamp(1, 1000));
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let step = mag
        * if norm < 1.5 {
            1.0
        } else if norm < 3.5 {
            2.0
        } else if norm < 7.5 {
            5.0
        } else {
            10.0
        };
    if !(step.is_finite() && step > 0.0) || lo.abs().max(hi.abs()) / step > 1e15 {
        return (vec![lo, hi], 0.0);
    }
    let eps = 1e-9;
    let mut k = (lo / step - eps).ceil();
    let last = (hi / step + eps).floor();
    let mut ticks = Vec::new();
    while k <= last && ticks.len() < 2000 {
        let v = k * step;
        ticks.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
        k += 1.0;
    }
    (ticks, step)
}

/// A tick label for `v` on an axis with tick `step` whose largest magnitude is `max_abs`:
/// fixed-point with as many decimals as the step needs (at most 6, below 10^7), else
/// scientific with the exponent of `max_abs` shared by all labels of the axis (`0.5e-7`,
/// `1.0e-7`, ...).
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    reason = "exponents and digit counts are clamped to small ranges first"
)]
fn format_tick(v: f64, step: f64, max_abs: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if step <= 0.0 || !step.is_finite() {
        return format!("{}", N(v));
    }
    let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
    let step_exp = step.log10().floor();
    if max_abs < 1e7 && step_exp >= -6.0 {
        let decimals = (-step_exp).clamp(0.0, 6.0) as usize;
        format!("{v:.decimals$}")
    } else if v == 0.0 {
        "0".to_owned()
    } else {
        let exp = max_abs.log10().floor().clamp(-300.0, 300.0);
        let digits = (exp - step_exp).clamp(0.0, 8.0) as usize;
        let mantissa = v / 10f64.powi(exp as i32);
        format!("{mantissa:.digits$}e{exp}")
    }
}

/// Estimated width of `text` in pixels at font size `size`.
fn text_width(text: &str, size: f64) -> f64 {
    count_f64(text.chars().count()) * size * CHAR_WIDTH
}

/// A count as `f64` (exact for any count this module sees).
#[allow(clippy::cast_precision_loss, reason = "counts are far below 2^52")]
fn count_f64(n: usize) -> f64 {
    n as f64
}

// ---------------------------------------------------------------------------------------------
// 3-D scenes
// ---------------------------------------------------------------------------------------------

/// The direction a [`Scene3`] is seen from: the viewer sits at azimuth `azimuth_deg` (measured
/// in the x-y plane from +x towards +y) and elevation `elevation_deg` (above the x-y plane), so
/// +z is up on the page.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Azimuth in degrees.
    pub azimuth_deg: f64,
    /// Elevation in degrees.
    pub elevation_deg: f64,
}

impl Default for View {
    /// Azimuth 35°, elevation 25°.
    fn default() -> Self {
        Self {
            azimuth_deg: 35.0,
            elevation_deg: 25.0,
        }
    }
}

impl View {
    /// The orthonormal right-handed basis of the view: screen right, screen up, and the unit
    /// vector pointing towards the viewer. Non-finite angles are replaced by the default ones.
    #[must_use]
    pub fn basis(&self) -> [[f64; 3]; 3] {
        let default = Self::default();
        let az = if self.azimuth_deg.is_finite() {
            self.azimuth_deg
        } else {
            default.azimuth_deg
        };
        let el = if self.elevation_deg.is_finite() {
            self.elevation_deg
        } else {
            default.elevation_deg
        };
        let (sa, ca) = az.to_radians().sin_cos();
        let (se, ce) = el.to_radians().sin_cos();
        [
            [-sa, ca, 0.0],
            [-se * ca, -se * sa, ce],
            [ce * ca, ce * sa, se],
        ]
    }

    /// The unit vector from the scene towards the viewer.
    #[must_use]
    pub fn direction(&self) -> [f64; 3] {
        self.basis()[2]
    }

    /// `p` in view coordinates: `[right, up, depth]`, larger depth being nearer the viewer.
    #[must_use]
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let [r, u, d] = self.basis();
        [dot3(&r, &p), dot3(&u, &p), dot3(&d, &p)]
    }
}

/// A set of points drawn as discs of one colour.
#[derive(Clone, Debug, PartialEq)]
pub struct PointSet3 {
    /// The legend entry; an empty name gives no entry.
    pub name: String,
    /// The points; non-finite ones are skipped.
    pub points: Vec<[f64; 3]>,
    /// Any SVG colour.
    pub color: String,
    /// Disc radius in pixels.
    pub radius: f64,
    /// Opacity from 0 to 1.
    pub opacity: f64,
    /// Draw at most this many points: with `n` points, every `ceil(n / max)`-th one from the
    /// first (deterministic). `None` draws all.
    pub max_points: Option<usize>,
}

impl PointSet3 {
    /// Opaque points of radius 2 pixels, not thinned.
    #[must_use]
    pub fn new(name: &str, points: Vec<[f64; 3]>, color: &str) -> Self {
        Self {
            name: name.to_owned(),
            points,
            color: color.to_owned(),
            radius: 2.0,
            opacity: 1.0,
            max_points: None,
        }
    }

    /// The points that are drawn: thinned to [`PointSet3::max_points`], finite ones only.
    fn drawn(&self) -> impl Iterator<Item = &[f64; 3]> {
        let n = self.points.len();
        let (stride, take) = match self.max_points {
            Some(0) => (1, 0),
            Some(max) if n > max => (n.div_ceil(max), n),
            _ => (1, n),
        };
        self.points
            .iter()
            .take(take)
            .step_by(stride)
            .filter(|p| finite3(p))
    }
}

/// A polyline in 3-D, e.g. a trajectory in joint space. Non-finite points break it.
#[derive(Clone, Debug, PartialEq)]
pub struct Path3 {
    /// The legend entry; an empty name gives no entry.
    pub name: String,
    /// The vertices, joined in order.
    pub points: Vec<[f64; 3]>,
    /// Line (and optional marker) style.
    pub style: Style,
}

impl Path3 {
    /// A path from its parts.
    #[must_use]
    pub fn new(name: &str, points: Vec<[f64; 3]>, style: Style) -> Self {
        Self {
            name: name.to_owned(),
            points,
            style,
        }
    }
}

/// A convex polytope given by its faces, drawn semi-transparent: faces turned away from the
/// viewer lighter with dashed edges, faces turned towards the viewer shaded.
#[derive(Clone, Debug, PartialEq)]
pub struct Polytope3 {
    /// The legend entry; an empty name gives no entry.
    pub name: String,
    /// Each face a planar polygon, vertices in order around it (see [`polytope_faces`]). Faces
    /// with fewer than 3 vertices or a non-finite vertex are skipped.
    pub faces: Vec<Vec<[f64; 3]>>,
    /// Fill colour (shading works on `#rgb` and `#rrggbb` colours; others are drawn flat).
    pub fill: String,
    /// Fill opacity of the faces turned towards the viewer, from 0 to 1 (half of it for the
    /// others).
    pub fill_opacity: f64,
    /// Edge colour.
    pub edge: String,
}

impl Polytope3 {
    /// A polytope with fill opacity 0.25 and dark grey edges.
    #[must_use]
    pub fn new(name: &str, faces: Vec<Vec<[f64; 3]>>, fill: &str) -> Self {
        Self {
            name: name.to_owned(),
            faces,
            fill: fill.to_owned(),
            fill_opacity: 0.25,
            edge: "#333333".to_owned(),
        }
    }
}

/// A 3-D scene: points, polytopes and paths inside a box with labelled axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene3 {
    /// Title above the scene; empty for none.
    pub title: String,
    /// Labels of the x, y and z axes.
    pub axis_labels: [String; 3],
    /// Point sets.
    pub points: Vec<PointSet3>,
    /// Polytopes.
    pub polytopes: Vec<Polytope3>,
    /// Paths.
    pub paths: Vec<Path3>,
}

impl Default for Scene3 {
    /// An empty scene with axes `x`, `y`, `z`.
    fn default() -> Self {
        Self {
            title: String::new(),
            axis_labels: ["x".to_owned(), "y".to_owned(), "z".to_owned()],
            points: Vec::new(),
            polytopes: Vec::new(),
            paths: Vec::new(),
        }
    }
}

/// The faces of the polytope `{x : n_i . x <= b_i}` with the given vertices: for each facet
/// `i` (in order), the vertices `v` with `|n_i . v - b_i| <= tol` (with unit normals `tol` is a
/// distance), without duplicates (within `tol`), ordered counter-clockwise around their
/// centroid as seen from outside (from the side `n_i` points to). Facets with fewer than 3
/// distinct vertices, collinear vertices, a zero or non-finite normal are skipped, and so are
/// non-finite vertices; extra normals or offsets (when the lengths differ) are ignored.
#[must_use]
pub fn polytope_faces(
    normals: &[[f64; 3]],
    offsets: &[f64],
    vertices: &[[f64; 3]],
    tol: f64,
) -> Vec<Vec<[f64; 3]>> {
    let tol = if tol.is_finite() { tol.abs() } else { 0.0 };
    let mut faces = Vec::new();
    for (n, &b) in normals.iter().zip(offsets) {
        let len = dot3(n, n).sqrt();
        if !(len > 0.0 && len.is_finite() && b.is_finite()) {
            continue;
        }
        let unit = scale3(n, 1.0 / len);
        let mut on: Vec<[f64; 3]> = Vec::new();
        for v in vertices.iter().filter(|v| finite3(v)) {
            if (dot3(n, v) - b).abs() <= tol && !on.iter().any(|w| dist3(w, v) <= tol) {
                on.push(*v);
            }
        }
        if on.len() < 3 {
            continue;
        }
        let inv = 1.0 / count_f64(on.len());
        let c = on
            .iter()
            .fold([0.0; 3], |acc, v| add3(&acc, &scale3(v, inv)));
        let Some(far) = on
            .iter()
            .max_by(|a, b| dist3(a, &c).total_cmp(&dist3(b, &c)))
        else {
            continue;
        };
        let radial = sub3(far, &c);
        let e1 = sub3(&radial, &scale3(&unit, dot3(&unit, &radial)));
        let e1_len = dot3(&e1, &e1).sqrt();
        if !(e1_len > 0.0 && e1_len.is_finite()) {
            continue;
        }
        let e1 = scale3(&e1, 1.0 / e1_len);
        let e2 = cross3(&unit, &e1);
        let angle = |v: &[f64; 3]| {
            let r = sub3(v, &c);
            dot3(&r, &e2).atan2(dot3(&r, &e1))
        };
        on.sort_by(|a, b| angle(a).total_cmp(&angle(b)));
        // Collinear vertices span no area.
        let area = dot3(&newell_normal(&on), &unit).abs() / 2.0;
        if area <= 1e-12 * e1_len * e1_len {
            continue;
        }
        faces.push(on);
    }
    faces
}

/// One scene as an SVG document of `width` x `height` pixels, seen from `view`.
///
/// The projection is orthographic with equal units on all axes (a cube looks like a cube);
/// the scene's bounding box is scaled to fit. Faces, points and path segments are drawn far to
/// near (painter's algorithm: a point or segment by its depth, a face turned towards the viewer
/// by its nearest vertex and one turned away by its farthest, which is exact for points inside
/// a convex polytope). The three walls of the bounding box behind the scene are drawn with
/// grid lines, and the x, y and z axes get ticks and labels along three outer edges.
#[must_use]
pub fn scene_svg(scene: &Scene3, view: &View, width: f64, height: f64) -> String {
    let w = sanitize_size(width, DEFAULT_SIZE.0);
    let h = sanitize_size(height, DEFAULT_SIZE.1);
    let mut out = String::new();
    open_svg(&mut out, w, h);
    render_scene(
        &mut out,
        scene,
        view,
        Rect {
            x: 0.0,
            y: 0.0,
            w,
            h,
        },
    );
    close_svg(&mut out);
    out
}

/// A grid of scenes, each with its own view, `columns` per row (at least 1), each in a cell of
/// `cell_width` x `cell_height` pixels, under an overall `title` (empty for none); e.g. three
/// panels (a) points, (b) polytope, (c) both.
#[must_use]
pub fn scenes_svg(
    scenes: &[(Scene3, View)],
    columns: usize,
    cell_width: f64,
    cell_height: f64,
    title: &str,
) -> String {
    grid_svg(
        scenes.len(),
        columns,
        cell_width,
        cell_height,
        title,
        |out, i, cell| {
            if let Some((scene, view)) = scenes.get(i) {
                render_scene(out, scene, view, cell);
            }
        },
    )
}

/// Something drawn in a scene, with its screen coordinates.
enum Prim {
    /// Point `p` of point set `set`.
    Point { set: usize, p: (f64, f64) },
    /// Face `face` of polytope `poly`; `front` when it is turned towards the viewer.
    Face {
        poly: usize,
        face: usize,
        front: bool,
        shade: f64,
    },
    /// Segment from vertex `index` to vertex `index + 1` of path `path`.
    Segment {
        path: usize,
        index: usize,
        a: (f64, f64),
        b: (f64, f64),
    },
    /// A marker at a vertex of path `path`.
    Vertex { path: usize, p: (f64, f64) },
}

/// The screen mapping of a scene: view basis, data centre, scale and screen origin.
struct Projector {
    basis: [[f64; 3]; 3],
    centre: [f64; 3],
    scale: f64,
    origin: (f64, f64),
}

impl Projector {
    /// View coordinates (unscaled) of `p` relative to the centre.
    fn view(&self, p: &[f64; 3]) -> [f64; 3] {
        let q = sub3(p, &self.centre);
        [
            dot3(&self.basis[0], &q),
            dot3(&self.basis[1], &q),
            dot3(&self.basis[2], &q),
        ]
    }

    /// Screen position of `p`.
    fn screen(&self, p: &[f64; 3]) -> (f64, f64) {
        let v = self.view(p);
        (
            self.origin.0 + self.scale * v[0],
            self.origin.1 - self.scale * v[1],
        )
    }

    /// Depth of `p` in pixels, larger nearer the viewer.
    fn depth(&self, p: &[f64; 3]) -> f64 {
        self.scale * self.view(p)[2]
    }
}

/// Draws `scene` into `cell`.
fn render_scene(out: &mut String, scene: &Scene3, view: &View, cell: Rect) {
    let basis = view.basis();
    let faces = finite_faces(scene);
    let (lo, hi) = scene_bounds(scene, &faces);

    // Layout: fit the projected box into the cell (equal units on all axes), and put the legend
    // in a corner of the cell that the box and its labels leave free; if none is, shrink the
    // box until it fits beside or below the legend.
    let title_h = if scene.title.is_empty() { 6.0 } else { 28.0 };
    let area = Rect {
        x: cell.x + 62.0,
        y: cell.y + title_h + 14.0,
        w: (cell.w - 124.0).max(10.0),
        h: (cell.h - title_h - 14.0 - 52.0).max(10.0),
    };
    let legend_size = scene_legend_size(scene);
    let mut proj = fit_projector(basis, &lo, &hi, area);
    let mut ticks = scene_ticks(&proj, &lo, &hi);
    let mut layout = scene_axes_layout(scene, &proj, &lo, &hi, &ticks);
    let mut legend_at = (cell.x + 8.0, cell.y + title_h);
    if let Some((lw, lh)) = legend_size {
        // Corners (top left, top right, bottom left, bottom right), each with the direction
        // the box moves when it shrinks away from it.
        let candidates = [
            ((cell.x + 8.0, cell.y + title_h), (1.0, 1.0)),
            ((cell.x + cell.w - lw - 8.0, cell.y + title_h), (0.0, 1.0)),
            ((cell.x + 8.0, cell.y + cell.h - lh - 8.0), (1.0, 0.0)),
            (
                (cell.x + cell.w - lw - 8.0, cell.y + cell.h - lh - 8.0),
                (0.0, 0.0),
            ),
        ];
        'fit: for step in 0..=10 {
            let f = 1.0 - 0.05 * f64::from(step);
            for &((x, y), (ax, ay)) in &candidates {
                let shrunk = Rect {
                    x: area.x + ax * (1.0 - f) * area.w,
                    y: area.y + ay * (1.0 - f) * area.h,
                    w: f * area.w,
                    h: f * area.h,
                };
                let p = fit_projector(basis, &lo, &hi, shrunk);
                let t = scene_ticks(&p, &lo, &hi);
                let l = scene_axes_layout(scene, &p, &lo, &hi, &t);
                let legend = Rect { x, y, w: lw, h: lh };
                let hull = inflate(&convex_hull(&box_outline(&p, &lo, &hi)), 6.0);
                let free = !rect_hits_polygon(legend, &hull)
                    && !l.rects.iter().any(|r| overlaps(r, &legend, 4.0));
                if free || step == 10 {
                    (proj, ticks, layout, legend_at) = (p, t, l, (x, y));
                    break 'fit;
                }
            }
        }
    }
    draw_box(out, &proj, &lo, &hi, &ticks);
    push_axes(out, &layout);
    let mut items = scene_items(scene, &faces, &proj);
    items.sort_by(|a, b| a.0.total_cmp(&b.0));
    emit_scene_items(out, scene, &faces, &proj, &items);

    if !scene.title.is_empty() {
        push_title(
            out,
            &scene.title,
            cell.x + cell.w / 2.0,
            cell.y + 8.0 + FONT_TITLE,
            FONT_TITLE,
        );
    }
    if legend_size.is_some() {
        push_scene_legend(out, scene, legend_at.0, legend_at.1);
    }
}

/// Per polytope, its faces with at least 3 vertices, all finite.
fn finite_faces(scene: &Scene3) -> Vec<Vec<&Vec<[f64; 3]>>> {
    scene
        .polytopes
        .iter()
        .map(|p| {
            p.faces
                .iter()
                .filter(|f| f.len() >= 3 && f.iter().all(finite3))
                .collect()
        })
        .collect()
}

/// The bounding box of everything drawn, made usable by [`scene_box`].
fn scene_bounds(scene: &Scene3, faces: &[Vec<&Vec<[f64; 3]>>]) -> ([f64; 3], [f64; 3]) {
    let all = scene
        .points
        .iter()
        .flat_map(PointSet3::drawn)
        .chain(faces.iter().flatten().flat_map(|f| f.iter()))
        .chain(
            scene
                .paths
                .iter()
                .flat_map(|p| p.points.iter())
                .filter(|p| finite3(p)),
        );
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in all {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    scene_box(lo, hi)
}

/// The projector that fits the box `lo`..`hi`, seen in `basis`, centred into `area`.
fn fit_projector(basis: [[f64; 3]; 3], lo: &[f64; 3], hi: &[f64; 3], area: Rect) -> Projector {
    let centre = [0, 1, 2].map(|k| f64::midpoint(lo[k], hi[k]));
    let mut proj = Projector {
        basis,
        centre,
        scale: 1.0,
        origin: (0.0, 0.0),
    };
    let mut rx = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ry = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..8 {
        let v = proj.view(&corner(lo, hi, i));
        rx = (rx.0.min(v[0]), rx.1.max(v[0]));
        ry = (ry.0.min(v[1]), ry.1.max(v[1]));
    }
    let fit = |avail: f64, ext: f64| {
        if ext > 0.0 {
            avail / ext
        } else {
            f64::INFINITY
        }
    };
    let mut scale = fit(area.w, rx.1 - rx.0).min(fit(area.h, ry.1 - ry.0));
    if !(scale.is_finite() && scale > 0.0) {
        scale = 1.0;
    }
    proj.scale = scale;
    proj.origin = (
        area.x + area.w / 2.0 - scale * f64::midpoint(rx.0, rx.1),
        area.y + area.h / 2.0 + scale * f64::midpoint(ry.0, ry.1),
    );
    proj
}

/// The screen positions of the 8 corners of the box.
fn box_outline(proj: &Projector, lo: &[f64; 3], hi: &[f64; 3]) -> Vec<(f64, f64)> {
    (0..8).map(|i| proj.screen(&corner(lo, hi, i))).collect()
}

/// Whether wall `side` (0 low, 1 high) of axis `k` faces away from a viewer in direction
/// `toward` (those walls are drawn as the background).
fn is_back_wall(toward: &[f64; 3], k: usize, side: usize) -> bool {
    if side == 1 {
        toward[k] < -1e-9
    } else {
        toward[k] > 1e-9
    }
}

/// The back walls of the box with grid lines at the ticks, and the 12 box edges (those of the
/// back walls solid, the others dashed and light).
fn draw_box(
    out: &mut String,
    proj: &Projector,
    lo: &[f64; 3],
    hi: &[f64; 3],
    ticks: &[(Vec<f64>, f64)],
) {
    let toward = proj.basis[2];
    let mut walls = String::new();
    let mut grid = String::new();
    for k in 0..3 {
        for s in 0..2 {
            if !is_back_wall(&toward, k, s) {
                continue;
            }
            let side = |p: &mut [f64; 3]| p[k] = if s == 1 { hi[k] } else { lo[k] };
            let quad = [[0, 0], [1, 0], [1, 1], [0, 1]].map(|sides| {
                let mut p = edge_point(lo, hi, k, sides, 0.0);
                side(&mut p);
                proj.screen(&p)
            });
            push_polygon_d(&mut walls, &quad);
            for j in 0..2 {
                // Lines of constant coordinate on axis `along`, across axis `across`.
                let along = (k + 1 + j) % 3;
                let across = (k + 2 - j) % 3;
                for &t in ticks.get(along).map_or(&[][..], |t| &t.0[..]) {
                    let mut p = [0.0; 3];
                    side(&mut p);
                    p[along] = t;
                    p[across] = lo[across];
                    let p0 = proj.screen(&p);
                    p[across] = hi[across];
                    let p1 = proj.screen(&p);
                    let _ = write!(grid, "M{} {}L{} {}", N(p0.0), N(p0.1), N(p1.0), N(p1.1));
                }
            }
        }
    }
    if !walls.is_empty() {
        let _ = writeln!(out, r##"<path d="{walls}" fill="#f3f3f3" stroke="none"/>"##);
    }
    if !grid.is_empty() {
        let _ = writeln!(
            out,
            r##"<path d="{grid}" fill="none" stroke="#dcdcdc" stroke-width="0.8"/>"##
        );
    }
    let mut back_edges = String::new();
    let mut front_edges = String::new();
    for k in 0..3 {
        for m in 0..4 {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            let (sa, sb) = (m & 1, (m >> 1) & 1);
            let p0 = proj.screen(&edge_point(lo, hi, k, [sa, sb], lo[k]));
            let p1 = proj.screen(&edge_point(lo, hi, k, [sa, sb], hi[k]));
            let target = if is_back_wall(&toward, a, sa) || is_back_wall(&toward, b, sb) {
                &mut back_edges
            } else {
                &mut front_edges
            };
            let _ = write!(target, "M{} {}L{} {}", N(p0.0), N(p0.1), N(p1.0), N(p1.1));
        }
    }
    let _ = writeln!(
        out,
        r##"<path d="{back_edges}" fill="none" stroke="#999999" stroke-width="0.8"/>"##
    );
    if !front_edges.is_empty() {
        let _ = writeln!(
            out,
            r##"<path d="{front_edges}" fill="none" stroke="#c8c8c8" stroke-width="0.8" stroke-dasharray="3 3"/>"##
        );
    }
}

/// A text of a scene's axes, placed.
struct AxisText {
    x: f64,
    y: f64,
    anchor: &'static str,
    size: f64,
    rotate: bool,
    text: String,
}

/// The tick marks (a path's `d`) and texts of a scene's axes, and the boxes the texts cover.
struct AxesLayout {
    marks: String,
    texts: Vec<AxisText>,
    rects: Vec<Rect>,
}

/// The ticks of each axis of the box for `proj`: about one per 50 pixels of edge, 3 to 6.
fn scene_ticks(proj: &Projector, lo: &[f64; 3], hi: &[f64; 3]) -> Vec<(Vec<f64>, f64)> {
    (0..3)
        .map(|k| {
            let p0 = proj.screen(&edge_point(lo, hi, k, [0, 0], lo[k]));
            let p1 = proj.screen(&edge_point(lo, hi, k, [0, 0], hi[k]));
            let length = (p1.0 - p0.0).hypot(p1.1 - p0.1);
            ticks_with_step(lo[k], hi[k], tick_target(length, 50.0).clamp(3, 6))
        })
        .collect()
}

/// Tick marks, tick labels and axis labels: x and y along their lowest box edge on screen, z
/// along its leftmost. A tick label that would overlap one already placed is left out, and an
/// axis label moves outwards until it overlaps none.
fn scene_axes_layout(
    scene: &Scene3,
    proj: &Projector,
    lo: &[f64; 3],
    hi: &[f64; 3],
    ticks: &[(Vec<f64>, f64)],
) -> AxesLayout {
    let centre = proj.screen(&proj.centre);
    let mut layout = AxesLayout {
        marks: String::new(),
        texts: Vec::new(),
        rects: Vec::new(),
    };
    let mut axis_labels = Vec::new();
    for (k, (tick_vals, step)) in ticks.iter().enumerate().take(3) {
        let (sides, p0, p1, mid) = label_edge(proj, lo, hi, k, centre);
        let outward = outward_normal(p0, p1, mid, centre);
        let max_abs = lo[k].abs().max(hi[k].abs());
        let anchor = text_anchor(outward.0);
        for &t in tick_vals {
            let p = proj.screen(&edge_point(lo, hi, k, sides, t));
            let _ = write!(
                layout.marks,
                "M{} {}l{} {}",
                N(p.0),
                N(p.1),
                N(4.0 * outward.0),
                N(4.0 * outward.1)
            );
            let text = format_tick(t, *step, max_abs);
            let x = p.0 + 8.0 * outward.0;
            let y = p.1 + 8.0 * outward.1 + 3.5 + 4.5 * outward.1;
            let r = text_rect(x, y, text_width(&text, 10.0), 10.0, anchor);
            if layout.rects.iter().any(|q| overlaps(q, &r, 1.0)) {
                continue;
            }
            layout.rects.push(r);
            layout.texts.push(AxisText {
                x,
                y,
                anchor,
                size: 10.0,
                rotate: false,
                text,
            });
        }
        axis_labels.push((k, mid, outward));
    }
    for (k, mid, outward) in axis_labels {
        let Some(label) = scene.axis_labels.get(k).filter(|l| !l.is_empty()) else {
            continue;
        };
        let len = text_width(label, FONT_LABEL);
        let rotate = outward.0.abs() > 0.8 && len > 30.0;
        let (w, h) = if rotate {
            (FONT_LABEL, len)
        } else {
            (len, FONT_LABEL)
        };
        let rect_at = |dist: f64| Rect {
            x: mid.0 + dist * outward.0 - w / 2.0,
            y: mid.1 + dist * outward.1 - h / 2.0,
            w,
            h,
        };
        let mut dist = 16.0;
        while dist < 120.0
            && layout
                .rects
                .iter()
                .any(|q| overlaps(q, &rect_at(dist), 2.0))
        {
            dist += 3.0;
        }
        layout.rects.push(rect_at(dist));
        let (cx, cy) = (mid.0 + dist * outward.0, mid.1 + dist * outward.1);
        // The baseline sits 0.35 em below (or, rotated, right of) the centre.
        let (x, y) = if rotate {
            (cx + 0.35 * FONT_LABEL, cy)
        } else {
            (cx, cy + 0.35 * FONT_LABEL)
        };
        layout.texts.push(AxisText {
            x,
            y,
            anchor: "middle",
            size: FONT_LABEL,
            rotate,
            text: label.clone(),
        });
    }
    layout
}

/// The box edge parallel to axis `k` that carries its labels: for x and y the lowest on
/// screen (the one farther from the centre on ties), for z the leftmost. Returns its sides (see
/// [`edge_point`]), screen end points and midpoint.
fn label_edge(
    proj: &Projector,
    lo: &[f64; 3],
    hi: &[f64; 3],
    k: usize,
    centre: (f64, f64),
) -> ([usize; 2], Pt, Pt, Pt) {
    let edge = |m: usize| {
        let sides = [m & 1, (m >> 1) & 1];
        let p0 = proj.screen(&edge_point(lo, hi, k, sides, lo[k]));
        let p1 = proj.screen(&edge_point(lo, hi, k, sides, hi[k]));
        (
            sides,
            p0,
            p1,
            (f64::midpoint(p0.0, p1.0), f64::midpoint(p0.1, p1.1)),
        )
    };
    // Larger merit is better; ties keep the first edge.
    let merit = |mid: (f64, f64)| {
        if k == 2 {
            -mid.0
        } else {
            mid.1 + 1e-3 * (mid.0 - centre.0).abs()
        }
    };
    let mut best = edge(0);
    for m in 1..4 {
        let e = edge(m);
        if merit(e.3) > merit(best.3) + 1e-6 {
            best = e;
        }
    }
    best
}

/// Writes the tick marks and texts of a scene's axes.
fn push_axes(out: &mut String, layout: &AxesLayout) {
    if !layout.marks.is_empty() {
        let _ = writeln!(
            out,
            r##"<path d="{}" fill="none" stroke="#666666" stroke-width="0.8"/>"##,
            layout.marks
        );
    }
    for t in &layout.texts {
        let fill = if t.size < FONT_LABEL {
            "#444444"
        } else {
            "#222222"
        };
        let _ = write!(
            out,
            r#"<text x="{}" y="{}" font-size="{}" fill="{fill}" text-anchor="{}""#,
            N(t.x),
            N(t.y),
            N(t.size),
            t.anchor
        );
        if t.rotate {
            let _ = write!(out, r#" transform="rotate(-90 {} {})""#, N(t.x), N(t.y));
        }
        let _ = writeln!(out, ">{}</text>", Esc(&t.text));
    }
}

/// The box of a one-line text of width `w` and font size `size` whose anchor point is
/// `(x, baseline)`.
fn text_rect(x: f64, baseline: f64, w: f64, size: f64, anchor: &str) -> Rect {
    let left = match anchor {
        "start" => x,
        "end" => x - w,
        _ => x - w / 2.0,
    };
    Rect {
        x: left,
        y: baseline - 0.8 * size,
        w,
        h: size,
    }
}

/// Whether two rectangles, each grown by `slack`, overlap.
fn overlaps(a: &Rect, b: &Rect, slack: f64) -> bool {
    a.x - slack < b.x + b.w
        && b.x - slack < a.x + a.w
        && a.y - slack < b.y + b.h
        && b.y - slack < a.y + a.h
}

/// The depth-keyed items of a scene (unsorted).
fn scene_items(
    scene: &Scene3,
    faces: &[Vec<&Vec<[f64; 3]>>],
    proj: &Projector,
) -> Vec<(f64, Prim)> {
    let [right, up, toward] = proj.basis;
    let light = normalize3(&add3(
        &add3(&toward, &scale3(&up, 0.8)),
        &scale3(&right, -0.4),
    ));
    let mut items: Vec<(f64, Prim)> = Vec::new();
    for (set, ps) in scene.points.iter().enumerate() {
        for p in ps.drawn() {
            // Points are sorted in 1-pixel depth slabs so that the points of one set that are
            // close in depth share one <path>; within a slab the order is invisible.
            items.push((
                proj.depth(p).floor(),
                Prim::Point {
                    set,
                    p: proj.screen(p),
                },
            ));
        }
    }
    for (poly, fs) in faces.iter().enumerate() {
        let body = centroid(fs.iter().flat_map(|f| f.iter()));
        for (face, f) in fs.iter().enumerate() {
            let mut normal = normalize3(&newell_normal(f));
            if dot3(&normal, &sub3(&centroid(f.iter()), &body)) < 0.0 {
                normal = scale3(&normal, -1.0);
            }
            let front = dot3(&normal, &toward) > 1e-9;
            let depths = f.iter().map(|v| proj.depth(v));
            let key = if front {
                depths.fold(f64::NEG_INFINITY, f64::max)
            } else {
                depths.fold(f64::INFINITY, f64::min)
            };
            let shade = dot3(&normal, &light);
            items.push((
                key,
                Prim::Face {
                    poly,
                    face,
                    front,
                    shade,
                },
            ));
        }
    }
    for (path, p3) in scene.paths.iter().enumerate() {
        for (index, pair) in p3.points.windows(2).enumerate() {
            if let [a, b] = pair {
                if finite3(a) && finite3(b) {
                    let key = f64::midpoint(proj.depth(a), proj.depth(b));
                    items.push((
                        key,
                        Prim::Segment {
                            path,
                            index,
                            a: proj.screen(a),
                            b: proj.screen(b),
                        },
                    ));
                }
            }
        }
        if p3.style.marker.is_some() {
            for p in p3.points.iter().filter(|p| finite3(p)) {
                items.push((
                    proj.depth(p).floor(),
                    Prim::Vertex {
                        path,
                        p: proj.screen(p),
                    },
                ));
            }
        }
    }
    items
}

/// The mean of some points (the origin for none).
fn centroid<'a>(points: impl Iterator<Item = &'a [f64; 3]>) -> [f64; 3] {
    let (sum, n) = points.fold(([0.0; 3], 0_usize), |(s, n), p| (add3(&s, p), n + 1));
    if n == 0 {
        sum
    } else {
        scale3(&sum, 1.0 / count_f64(n))
    }
}

/// The convex hull of screen points, counter-clockwise on screen (monotone chain).
fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// A convex polygon with every vertex moved `by` pixels away from its centre.
fn inflate(poly: &[(f64, f64)], by: f64) -> Vec<(f64, f64)> {
    let inv = 1.0 / count_f64(poly.len().max(1));
    let c = poly
        .iter()
        .fold((0.0, 0.0), |acc, p| (acc.0 + p.0 * inv, acc.1 + p.1 * inv));
    poly.iter()
        .map(|p| {
            let (dx, dy) = (p.0 - c.0, p.1 - c.1);
            let len = dx.hypot(dy);
            if len > 0.0 {
                (p.0 + by * dx / len, p.1 + by * dy / len)
            } else {
                *p
            }
        })
        .collect()
}

/// Whether a rectangle and a convex polygon overlap (separating axis test).
fn rect_hits_polygon(r: Rect, poly: &[(f64, f64)]) -> bool {
    if poly.is_empty() {
        return false;
    }
    let corners = [
        (r.x, r.y),
        (r.x + r.w, r.y),
        (r.x + r.w, r.y + r.h),
        (r.x, r.y + r.h),
    ];
    let mut axes = vec![(1.0, 0.0), (0.0, 1.0)];
    for (i, a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        axes.push((b.1 - a.1, a.0 - b.0));
    }
    axes.iter().all(|&(ax, ay)| {
        let span = |pts: &mut dyn Iterator<Item = (f64, f64)>| {
            pts.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let v = p.0 * ax + p.1 * ay;
                (lo.min(v), hi.max(v))
            })
        };
        let (a0, a1) = span(&mut corners.iter().copied());
        let (b0, b1) = span(&mut poly.iter().copied());
        a0 <= b1 && b0 <= a1
    })
}

/// Writes the depth-sorted scene items, joining runs of points (or segments, or markers) of one
/// set (or path) into one `<path>`.
#[allow(clippy::too_many_lines, reason = "one match arm per kind of item")]
fn emit_scene_items(
    out: &mut String,
    scene: &Scene3,
    faces: &[Vec<&Vec<[f64; 3]>>],
    proj: &Projector,
    items: &[(f64, Prim)],
) {
    let mut i = 0;
    while let Some((_, prim)) = items.get(i) {
        match *prim {
            Prim::Point { set, .. } => {
                let mut pts = Vec::new();
                while let Some((_, Prim::Point { set: s, p })) = items.get(i) {
                    if *s != set {
                        break;
                    }
                    pts.push(*p);
                    i += 1;
                }
                if let Some(ps) = scene.points.get(set) {
                    let radius = if ps.radius.is_finite() {
                        ps.radius.clamp(0.1, 50.0)
                    } else {
                        2.0
                    };
                    let opacity = if ps.opacity.is_finite() {
                        ps.opacity.clamp(0.0, 1.0)
                    } else {
                        1.0
                    };
                    push_markers(
                        out,
                        Marker::Circle,
                        &ps.color,
                        2.0 * radius,
                        0.0,
                        opacity,
                        &pts,
                    );
                }
            }
            Prim::Vertex { path, .. } => {
                let mut pts = Vec::new();
                while let Some((_, Prim::Vertex { path: q, p })) = items.get(i) {
                    if *q != path {
                        break;
                    }
                    pts.push(*p);
                    i += 1;
                }
                if let Some(p3) = scene.paths.get(path) {
                    if let Some(marker) = p3.style.marker {
                        let s = &p3.style;
                        push_markers(
                            out,
                            marker,
                            &s.color,
                            s.marker_size(),
                            s.line_width(),
                            1.0,
                            &pts,
                        );
                    }
                }
            }
            Prim::Segment { path, .. } => {
                let mut d = String::new();
                let mut last: Option<usize> = None;
                while let Some((
                    _,
                    Prim::Segment {
                        path: q,
                        index,
                        a,
                        b,
                    },
                )) = items.get(i)
                {
                    if *q != path {
                        break;
                    }
                    if last.is_none_or(|l| l + 1 != *index) {
                        let _ = write!(d, "M{} {}", N(a.0), N(a.1));
                    }
                    let _ = write!(d, "L{} {}", N(b.0), N(b.1));
                    last = Some(*index);
                    i += 1;
                }
                if let Some(p3) = scene.paths.get(path) {
                    let lw = p3.style.line_width();
                    if lw > 0.0 {
                        let _ = write!(
                            out,
                            r#"<path d="{d}" fill="none" stroke="{}" stroke-width="{}" stroke-linejoin="round" stroke-linecap="round""#,
                            Esc(&p3.style.color),
                            N(lw)
                        );
                        push_dash(out, &p3.style);
                        let _ = writeln!(out, "/>");
                    }
                }
            }
            Prim::Face {
                poly,
                face,
                front,
                shade,
            } => {
                i += 1;
                let (Some(p), Some(f)) = (
                    scene.polytopes.get(poly),
                    faces.get(poly).and_then(|fs| fs.get(face)),
                ) else {
                    continue;
                };
                push_face(out, p, &pts_of(f, proj), front, shade);
            }
        }
    }
}

/// Screen positions of a face's vertices.
fn pts_of(face: &[[f64; 3]], proj: &Projector) -> Vec<(f64, f64)> {
    face.iter().map(|v| proj.screen(v)).collect()
}

/// One face of polytope `p` at screen positions `pts`: shaded and opaque as given when it is
/// turned towards the viewer (`front`), else lighter with dashed edges.
fn push_face(out: &mut String, p: &Polytope3, pts: &[(f64, f64)], front: bool, shade: f64) {
    let mut d = String::new();
    push_polygon_d(&mut d, pts);
    let opacity = if p.fill_opacity.is_finite() {
        p.fill_opacity.clamp(0.0, 1.0)
    } else {
        0.25
    };
    if front {
        let fill = shaded(&p.fill, shade);
        let _ = writeln!(
            out,
            r#"<path d="{d}" fill="{}" fill-opacity="{}" stroke="{}" stroke-width="1" stroke-linejoin="round"/>"#,
            Esc(&fill),
            N(opacity),
            Esc(&p.edge)
        );
    } else {
        let _ = writeln!(
            out,
            r#"<path d="{d}" fill="{}" fill-opacity="{}" stroke="{}" stroke-width="0.8" stroke-opacity="0.6" stroke-dasharray="3 3" stroke-linejoin="round"/>"#,
            Esc(&p.fill),
            N(opacity * 0.5),
            Esc(&p.edge)
        );
    }
}

/// An entry of a scene's legend.
enum Entry<'a> {
    Points(&'a PointSet3),
    Poly(&'a Polytope3),
    Path(&'a Path3),
}

/// The named items of a scene: point sets, polytopes, then paths.
fn scene_legend_entries(scene: &Scene3) -> Vec<(&str, Entry<'_>)> {
    scene
        .points
        .iter()
        .map(|p| (p.name.as_str(), Entry::Points(p)))
        .chain(
            scene
                .polytopes
                .iter()
                .map(|p| (p.name.as_str(), Entry::Poly(p))),
        )
        .chain(
            scene
                .paths
                .iter()
                .map(|p| (p.name.as_str(), Entry::Path(p))),
        )
        .filter(|(name, _)| !name.is_empty())
        .collect()
}

/// Width and height of a scene's legend, `None` without entries.
fn scene_legend_size(scene: &Scene3) -> Option<(f64, f64)> {
    let entries = scene_legend_entries(scene);
    if entries.is_empty() {
        return None;
    }
    let widest = entries
        .iter()
        .map(|(name, _)| text_width(name, FONT_SMALL))
        .fold(0.0, f64::max);
    Some((30.0 + widest + 8.0, 6.0 + 16.0 * count_f64(entries.len())))
}

/// The legend of a scene (point sets, polytopes, paths with names), top left at `(x, y)`.
fn push_scene_legend(out: &mut String, scene: &Scene3, x: f64, y: f64) {
    let entries = scene_legend_entries(scene);
    let Some((lw, lh)) = scene_legend_size(scene) else {
        return;
    };
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{}" height="{}" rx="3" fill="#ffffff" fill-opacity="0.8" stroke="#cccccc"/>"##,
        N(x),
        N(y),
        N(lw),
        N(lh)
    );
    for (k, (name, entry)) in entries.iter().enumerate() {
        let cy = y + 3.0 + 16.0 * count_f64(k) + 8.0;
        match entry {
            Entry::Points(p) => {
                let r = if p.radius.is_finite() {
                    p.radius.clamp(2.5, 6.0)
                } else {
                    2.5
                };
                push_markers(
                    out,
                    Marker::Circle,
                    &p.color,
                    2.0 * r,
                    0.0,
                    1.0,
                    &[(x + 14.0, cy)],
                );
            }
            Entry::Poly(p) => {
                let _ = writeln!(
                    out,
                    r#"<rect x="{}" y="{}" width="16" height="10" fill="{}" fill-opacity="0.6" stroke="{}"/>"#,
                    N(x + 6.0),
                    N(cy - 5.0),
                    Esc(&p.fill),
                    Esc(&p.edge)
                );
            }
            Entry::Path(p) => push_legend_sample(out, &p.style, x + 4.0, x + 24.0, cy),
        }
        let _ = writeln!(
            out,
            r##"<text x="{}" y="{}" font-size="{}" fill="#222222">{}</text>"##,
            N(x + 30.0),
            N(cy + 0.35 * FONT_SMALL),
            N(FONT_SMALL),
            Esc(name)
        );
    }
}

/// The bounding box made usable: empty gives the unit cube, a flat axis is widened to a
/// twentieth of the largest extent (or to `±0.5` when all are flat).
fn scene_box(lo: [f64; 3], hi: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    if (0..3).any(|k| !(lo[k].is_finite() && hi[k].is_finite())) {
        return ([0.0; 3], [1.0; 3]);
    }
    let largest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let (mut lo, mut hi) = (lo, hi);
    for k in 0..3 {
        let extent = hi[k] - lo[k];
        if !(extent > largest * 1e-9 && extent > 0.0) {
            let half = if largest > 0.0 { largest / 20.0 } else { 0.5 };
            lo[k] -= half;
            hi[k] += half;
        }
    }
    (lo, hi)
}

/// Corner `i` of the box: bit `k` of `i` selects `hi[k]`.
fn corner(lo: &[f64; 3], hi: &[f64; 3], i: usize) -> [f64; 3] {
    [0, 1, 2].map(|k| if (i >> k) & 1 == 1 { hi[k] } else { lo[k] })
}

/// The point with coordinate `t` on axis `axis` of the box edge parallel to that axis at side
/// `sides[0]` (0 low, 1 high) of the next axis and `sides[1]` of the one after (cyclically).
fn edge_point(lo: &[f64; 3], hi: &[f64; 3], axis: usize, sides: [usize; 2], t: f64) -> [f64; 3] {
    let mut p = [0.0; 3];
    for (j, side) in sides.iter().enumerate() {
        let other = (axis + 1 + j) % 3;
        p[other] = if *side == 1 { hi[other] } else { lo[other] };
    }
    p[axis] = t;
    p
}

/// The unit normal of the screen segment `p0`-`p1` that points away from `centre` (through
/// `mid`); straight down when the segment is a point.
fn outward_normal(
    p0: (f64, f64),
    p1: (f64, f64),
    mid: (f64, f64),
    centre: (f64, f64),
) -> (f64, f64) {
    let (ex, ey) = (p1.0 - p0.0, p1.1 - p0.1);
    let len = ex.hypot(ey);
    let away = (mid.0 - centre.0, mid.1 - centre.1);
    if len < 1e-6 {
        let l = away.0.hypot(away.1);
        return if l > 1e-6 {
            (away.0 / l, away.1 / l)
        } else {
            (0.0, 1.0)
        };
    }
    let n = (-ey / len, ex / len);
    if n.0 * away.0 + n.1 * away.1 >= 0.0 {
        n
    } else {
        (-n.0, -n.1)
    }
}

/// The `text-anchor` for a label placed in screen direction `dx` from its point.
fn text_anchor(dx: f64) -> &'static str {
    if dx > 0.3 {
        "start"
    } else if dx < -0.3 {
        "end"
    } else {
        "middle"
    }
}

/// Appends a closed polygon to a path's `d`.
fn push_polygon_d(d: &mut String, pts: &[(f64, f64)]) {
    for (i, p) in pts.iter().enumerate() {
        let _ = write!(d, "{}{} {}", if i == 0 { "M" } else { "L" }, N(p.0), N(p.1));
    }
    if !pts.is_empty() {
        d.push('Z');
    }
}

/// `color` lightened (`shade > 0`) or darkened (`shade < 0`) when it is `#rgb` or `#rrggbb`;
/// otherwise unchanged.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    reason = "channel values are clamped to 0..=255 first"
)]
fn shaded(color: &str, shade: f64) -> String {
    let Some(rgb) = parse_hex(color) else {
        return color.to_owned();
    };
    let t = if shade.is_finite() {
        shade.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let mix = rgb.map(|c| {
        let c = f64::from(c);
        let v = if t >= 0.0 {
            c + (255.0 - c) * 0.35 * t
        } else {
            c * (1.0 + 0.35 * t)
        };
        v.round().clamp(0.0, 255.0) as u8
    });
    format!("#{:02x}{:02x}{:02x}", mix[0], mix[1], mix[2])
}

/// The channels of a `#rgb` or `#rrggbb` colour.
fn parse_hex(color: &str) -> Option<[u8; 3]> {
    let hex = color.strip_prefix('#')?;
    if !hex.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let channel = |s: &str| u8::from_str_radix(s, 16).ok();
    match hex.len() {
        3 => {
            let mut out = [0; 3];
            for (k, o) in out.iter_mut().enumerate() {
                let v = channel(hex.get(k..=k)?)?;
                *o = v * 17;
            }
            Some(out)
        }
        6 => Some([
            channel(hex.get(0..2)?)?,
            channel(hex.get(2..4)?)?,
            channel(hex.get(4..6)?)?,
        ]),
        _ => None,
    }
}

// ---------------------------------------------------------------------------------------------
// Documents
// ---------------------------------------------------------------------------------------------

/// A document with `n` cells in a grid, drawn by `draw(out, index, cell)`.
fn grid_svg(
    n: usize,
    columns: usize,
    cell_width: f64,
    cell_height: f64,
    title: &str,
    mut draw: impl FnMut(&mut String, usize, Rect),
) -> String {
    let cw = sanitize_size(cell_width, DEFAULT_SIZE.0);
    let ch = sanitize_size(cell_height, DEFAULT_SIZE.1);
    let cols = columns.max(1).min(n.max(1));
    let rows = n.div_ceil(cols).max(1);
    let band = if title.is_empty() { 0.0 } else { 32.0 };
    let (w, h) = (cw * count_f64(cols), band + ch * count_f64(rows));
    let mut out = String::new();
    open_svg(&mut out, w, h);
    if !title.is_empty() {
        push_title(&mut out, title, w / 2.0, 22.0, FONT_TITLE + 2.0);
    }
    for i in 0..n {
        let cell = Rect {
            x: cw * count_f64(i % cols),
            y: band + ch * count_f64(i / cols),
            w: cw,
            h: ch,
        };
        let _ = writeln!(out, "<g>");
        draw(&mut out, i, cell);
        let _ = writeln!(out, "</g>");
    }
    close_svg(&mut out);
    out
}

/// A size in pixels: `default` unless positive and finite, then at least 20 and at most 10^5.
fn sanitize_size(v: f64, default: f64) -> f64 {
    if v.is_finite() && v > 0.0 {
        v.clamp(20.0, 100_000.0)
    } else {
        default
    }
}

/// The `<svg>` start tag and a white background.
fn open_svg(out: &mut String, w: f64, h: f64) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Arial, Helvetica, sans-serif" font-size="{}">"#,
        N(FONT_SMALL),
        w = N(w),
        h = N(h)
    );
    let _ = writeln!(
        out,
        r##"<rect x="0" y="0" width="{}" height="{}" fill="#ffffff"/>"##,
        N(w),
        N(h)
    );
}

/// The `</svg>` end tag.
fn close_svg(out: &mut String) {
    out.push_str("</svg>\n");
}

/// A number in pixels, written with at most 2 decimals and no trailing zeros (non-finite
/// values as 0, magnitudes clamped to 10^12).
struct N(f64);

impl fmt::Display for N {
    #[allow(
        clippy::cast_possible_truncation,
        reason = "clamped to ±1e14 hundredths first"
    )]
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = if self.0.is_finite() {
            self.0.clamp(-1e12, 1e12)
        } else {
            0.0
        };
        let hundredths = (v * 100.0).round() as i64;
        let sign = if hundredths < 0 { "-" } else { "" };
        let a = hundredths.unsigned_abs();
        let (int, frac) = (a / 100, a % 100);
        if frac == 0 {
            write!(f, "{sign}{int}")
        } else if frac % 10 == 0 {
            write!(f, "{sign}{int}.{}", frac / 10)
        } else {
            write!(f, "{sign}{int}.{frac:02}")
        }
    }
}

/// Text escaped for XML character data and attribute values: `& < > " '` become entities,
/// tabs and line breaks become spaces, and characters XML 1.0 forbids are dropped.
struct Esc<'a>(&'a str);

impl fmt::Display for Esc<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for ch in self.0.chars() {
            match ch {
                '&' => f.write_str("&amp;")?,
                '<' => f.write_str("&lt;")?,
                '>' => f.write_str("&gt;")?,
                '"' => f.write_str("&quot;")?,
                '\'' => f.write_str("&apos;")?,
                '\t' | '\n' | '\r' => f.write_char(' ')?,
                c if u32::from(c) < 0x20 || c == '\u{fffe}' || c == '\u{ffff}' => {}
                c => f.write_char(c)?,
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Small vector helpers
// ---------------------------------------------------------------------------------------------

/// Whether all coordinates are finite.
fn finite3(p: &[f64; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Dot product.
fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Sum.
fn add3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Difference `a - b`.
fn sub3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a` times `s`.
fn scale3(a: &[f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Cross product.
fn cross3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean distance.
fn dist3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = sub3(a, b);
    dot3(&d, &d).sqrt()
}

/// `a` scaled to unit length (zero stays zero).
fn normalize3(a: &[f64; 3]) -> [f64; 3] {
    let len = dot3(a, a).sqrt();
    if len > 0.0 && len.is_finite() {
        scale3(a, 1.0 / len)
    } else {
        [0.0; 3]
    }
}

/// Newell's normal of a polygon: twice its vector area (counter-clockwise positive).
fn newell_normal(poly: &[[f64; 3]]) -> [f64; 3] {
    let mut n = [0.0; 3];
    for (i, a) in poly.iter().enumerate() {
        let b = &poly[(i + 1) % poly.len()];
        n[0] += (a[1] - b[1]) * (a[2] + b[2]);
        n[1] += (a[2] - b[2]) * (a[0] + b[0]);
        n[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    n
}

/// The picture of a workspace estimate in three variables: the boundary points of the
/// feasible set `V` and of the forbidden set `F` of a labelled grid (points with a neighbour
/// of the other label along a grid axis; interior points would only hide them) and the
/// polytope `P = {x : normals x <= offsets}` with the given vertices, seen from two sides.
///
/// Returns `None` unless the grid has three variables.
#[must_use]
pub fn grid_polytope_svg(
    grid: &crate::grid::Grid,
    normals: &[Vec<f64>],
    offsets: &[f64],
    vertices: &[Vec<f64>],
    title: &str,
) -> Option<String> {
    use crate::grid::Label;
    if grid.dim() != 3 {
        return None;
    }
    let strides = grid.strides();
    let mut boundary: [Vec<[f64; 3]>; 2] = [Vec::new(), Vec::new()];
    for (index, &label) in grid.labels.iter().enumerate() {
        let slot = match label {
            Label::Feasible => 0,
            Label::Forbidden => 1,
            Label::Unknown => continue,
        };
        let at = grid.multi_index(index);
        let other = (0..3).any(|k| {
            let mut neighbours = [None, None];
            if at[k] > 0 {
                neighbours[0] = Some(index - strides[k]);
            }
            if at[k] + 1 < grid.dims[k] {
                neighbours[1] = Some(index + strides[k]);
            }
            neighbours.iter().flatten().any(|&j| {
                let l = grid.labels[j];
                l != label && l != Label::Unknown
            })
        });
        if other {
            let p = grid.point(index);
            boundary[slot].push([p[0], p[1], p[2]]);
        }
    }
    let to3 = |v: &[f64]| [v[0], v[1], v[2]];
    let normals3: Vec<[f64; 3]> = normals.iter().map(|n| to3(n)).collect();
    let vertices3: Vec<[f64; 3]> = vertices.iter().map(|v| to3(v)).collect();
    let diameter = grid
        .step
        .iter()
        .zip(&grid.dims)
        .map(|(s, &d)| s * count_f64(d))
        .fold(0.0, f64::max);
    let faces = polytope_faces(&normals3, offsets, &vertices3, 1e-9 * diameter.max(1.0));
    let [feasible, forbidden] = boundary;
    let mut v = PointSet3::new(
        &format!("V boundary ({} points)", feasible.len()),
        feasible,
        "#2ca02c",
    );
    v.radius = 1.2;
    v.opacity = 0.35;
    v.max_points = Some(4000);
    let mut f = PointSet3::new(
        &format!("F boundary ({} points)", forbidden.len()),
        forbidden,
        "#d62728",
    );
    f.radius = 1.2;
    f.opacity = 0.35;
    f.max_points = Some(4000);
    let p = Polytope3::new(&format!("P ({} facets)", faces.len()), faces, "#1f77b4");
    let labels = grid.variables.clone();
    let axis_labels = [0, 1, 2].map(|k| match &grid.unit {
        Some(u) => format!("{} [{u}]", labels[k]),
        None => labels[k].clone(),
    });
    let scene = |sub: &str| Scene3 {
        title: sub.to_owned(),
        axis_labels: axis_labels.clone(),
        points: vec![v.clone(), f.clone()],
        polytopes: vec![p.clone()],
        paths: Vec::new(),
    };
    let views = [
        (
            scene("(a) front"),
            View {
                azimuth_deg: 35.0,
                elevation_deg: 25.0,
            },
        ),
        (
            scene("(b) back"),
            View {
                azimuth_deg: 215.0,
                elevation_deg: 25.0,
            },
        ),
    ];
    Some(scenes_svg(&views, 2, 560.0, 520.0, title))
}
