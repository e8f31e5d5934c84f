//! Figures as PNG and SVG (plotters, with an embedded DejaVu Sans so no system fonts are needed).
//! Each figure is written atomically like every other result file.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use flexbeam::output::{write_atomic, OutputError};

static FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The embedded font is valid; if registration ever failed, text would be missing but
        // plotting itself would still report its error below.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Solid,
    Dashed,
    /// Short dashes: a third curve over a solid and a dashed one.
    Dotted,
    /// A line with a marker at every computed point (a convergence study's levels).
    LinePoints,
    /// Markers only.
    Points,
    /// Hollow markers only (a second set of points over lines, which stay visible beneath).
    Rings,
    /// Crosses only: results of runs that diverged (cut short), marked as such.
    Crosses,
    /// A thin grey dashed guide line (a reference slope, `f = omega`), whatever its colour.
    Guide,
}

/// The palette: strong colours that stay apart on white (no pale yellow or cyan).
const COLORS: [RGBColor; 8] = [
    RGBColor(31, 95, 168),
    RGBColor(209, 73, 91),
    RGBColor(46, 139, 87),
    RGBColor(230, 126, 34),
    RGBColor(142, 68, 173),
    RGBColor(121, 85, 72),
    RGBColor(0, 150, 160),
    RGBColor(60, 60, 60),
];

/// Palette colour `i` (cycling).
fn palette(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

/// One labelled curve.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Palette index; default: the series' position.
    pub color: Option<usize>,
}

impl Series {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self { label: label.into(), points, style, color: None }
    }

    /// The same series drawn in palette colour `index`.
    pub fn colored(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
}

/// A figure with linear or logarithmic axes.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Fixed y range; default (and when not a finite, non-empty interval): the data's, with a
    /// margin.
    pub y_range: Option<(f64, f64)>,
    pub log_axes: bool,
    /// Vertical marker lines: (x, label).
    pub markers: Vec<(f64, String)>,
}

impl Figure {
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: vec![],
            y_range: None,
            log_axes: false,
            markers: vec![],
        }
    }

    /// The points drawn: finite, and positive on logarithmic axes.
    fn finite_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!self.log_axes || (*x > 0.0 && *y > 0.0)))
    }

    /// The smallest box `((x0, x1), (y0, y1))` holding the points drawn; None without any.
    pub fn bounds(&self) -> Option<((f64, f64), (f64, f64))> {
        self.finite_points().fold(None, |bounds, (x, y)| {
            let ((x0, x1), (y0, y1)) = bounds.unwrap_or(((x, x), (y, y)));
            Some(((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))))
        })
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let ((mut x0, mut x1), (y0, y1)) = self.bounds().unwrap_or(((1.0, 10.0), (1.0, 10.0)));
        // A non-finite range would make plotters lay out ticks for ever.
        let fixed = self.y_range.filter(|(a, b)| a.is_finite() && b.is_finite() && a < b);
        let (mut y0, mut y1) = fixed.unwrap_or((y0, y1));
        if self.log_axes {
            // A fifth of a decade beyond the data on each side (markers stay inside).
            let pad = |a: f64, b: f64| if a == b { (a / 2.0, b * 2.0) } else { (a / 1.3, b * 1.3) };
            ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
        } else {
            if y0 == y1 {
                (y0, y1) = (y0 - 1.0, y1 + 1.0);
            }
            let margin = 0.05 * (y1 - y0);
            if fixed.is_none() {
                (y0, y1) = (y0 - margin, y1 + margin);
            }
            if x0 == x1 {
                (x0, x1) = (x0 - 1.0, x1 + 1.0);
            }
        }
        ((x0, x1), (y0, y1))
    }
}

const SIZE: (u32, u32) = (1200, 640);

/// Width of the legend panel on the right of a figure, px: the legend never covers the data.
const LEGEND_WIDTH: u32 = 330;

/// Writes `stem.svg` and `stem.png`, each drawn by `draw` on its backend (the PNG through a
/// temporary file renamed into place, like every result file).
fn write_svg_and_png(
    stem: &Path,
    draw_svg: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
    draw_png: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
) -> Result<Vec<PathBuf>, OutputError> {
    register_font();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let fail = |path: &Path, e: String| OutputError { path: path.to_owned(), reason: std::io::Error::other(e) };
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw_svg(&root).map_err(|e| fail(&svg, e))?;
        root.present().map_err(|e| fail(&svg, e.to_string()))?;
    }
    write_atomic(&svg, |w| w.write_all(text.as_bytes()))?;
    let tmp = flexbeam::output::temporary_beside(&png, ".png")?;
    {
        let root = BitMapBackend::new(tmp.path(), SIZE).into_drawing_area();
        draw_png(&root).map_err(|e| fail(&png, e))?;
        root.present().map_err(|e| fail(&png, e.to_string()))?;
    }
    tmp.persist(&png).map_err(|e| OutputError { path: png.clone(), reason: e.error })?;
    Ok(vec![png, svg])
}

/// The figure as SVG text (for a page that embeds it).
pub fn figure_svg(figure: &Figure) -> Result<String, String> {
    register_font();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw(&root, figure)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(text)
}

/// Writes `stem.png` and `stem.svg`.
pub fn write_figure(stem: &Path, figure: &Figure) -> Result<Vec<PathBuf>, OutputError> {
    write_svg_and_png(stem, |root| draw(root, figure), |root| draw(root, figure))
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let ((x0, x1), (y0, y1)) = figure.ranges();
    let labelled = figure.series.iter().any(|s| !s.label.is_empty());
    let (plot_area, legend_area) = root.split_horizontally(SIZE.0 - if labelled { LEGEND_WIDTH } else { 0 });
    if labelled {
        draw_legend(&legend_area, figure)?;
    }
    let mut builder = ChartBuilder::on(&plot_area);
    builder.caption(&figure.title, ("sans-serif", 24)).margin(16).x_label_area_size(50).y_label_area_size(80);
    // The axes' labels and style, with extra mesh settings per coordinate type.
    macro_rules! mesh {
        ($chart:expr $(, $setting:ident($($arg:expr),*))*) => {
            $chart
                .configure_mesh()
                $(.$setting($($arg),*))*
                .x_desc(&figure.x_label)
                .y_desc(&figure.y_label)
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 18))
                .draw()
                .map_err(|e| e.to_string())
        };
    }
    if figure.log_axes {
        let x_axis = (x0..x1).log_scale().with_key_points(log_grid(x0, x1));
        let y_axis = (y0..y1).log_scale().with_key_points(log_grid(y0, y1));
        let mut chart = builder.build_cartesian_2d(x_axis, y_axis).map_err(|e| e.to_string())?;
        // Many candidate ticks, of which only 1, 2, 5 times a power of ten (or the decades
        // alone, over more than two) carry a label, all in one format per axis.
        let (x_tick, y_tick) = (LogTicks::new(x0, x1), LogTicks::new(y0, y1));
        // The ticks' grid lines faint (a log grid at 1..9 times each decade), the labels sparse.
        mesh!(
            chart,
            x_labels(60),
            y_labels(40),
            x_label_formatter(&|v| x_tick.label(*v)),
            y_label_formatter(&|v| y_tick.label(*v)),
            bold_line_style(RGBColor(222, 222, 222)),
            light_line_style(TRANSPARENT)
        )?;
        draw_series(&mut chart, figure, (y0, y1))
    } else {
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| e.to_string())?;
        mesh!(
            chart,
            x_label_formatter(&|v| linear_tick(*v, (x0, x1))),
            y_label_formatter(&|v| linear_tick(*v, (y0, y1)))
        )?;
        draw_series(&mut chart, figure, (y0, y1))
    }
}

fn draw_series<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    figure: &Figure,
    (y0, y1): (f64, f64),
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    for (i, s) in figure.series.iter().enumerate() {
        let style = ShapeStyle::from(series_color(s, i)).stroke_width(2);
        draw_line(chart, s, style, (y0, y1))?;
        draw_markers(chart, s, style, marker_kind(s, i), (y0, y1))?;
    }
    for (x, label) in &figure.markers {
        let style = ShapeStyle::from(BLACK.mix(0.6)).stroke_width(1);
        chart.draw_series(DashedLineSeries::new(vec![(*x, y0), (*x, y1)], 4, 4, style)).map_err(e)?;
        chart.draw_series(std::iter::once(Text::new(label.clone(), (*x, y1), ("sans-serif", 14)))).map_err(e)?;
    }
    Ok(())
}

/// A series' line, if its style has one. A curve leaving a fixed y range is drawn to the edge and
/// broken there, so a diverging response runs off the plot instead of flattening it.
fn draw_line<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    s: &Series,
    style: ShapeStyle,
    (y0, y1): (f64, f64),
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    // (dash, gap) in pixels, None for a solid line.
    let (dashes, style) = match s.style {
        Style::Solid | Style::LinePoints => (None, style),
        Style::Dashed => (Some((8, 5)), style),
        Style::Dotted => (Some((2, 4)), style),
        Style::Guide => (Some((5, 5)), guide_style()),
        Style::Points | Style::Rings | Style::Crosses => return Ok(()),
    };
    for points in clip_segments(&s.points, y0, y1) {
        match dashes {
            None => chart.draw_series(LineSeries::new(points, style)).map_err(e)?,
            Some((dash, gap)) => chart.draw_series(DashedLineSeries::new(points, dash, gap, style)).map_err(e)?,
        };
    }
    Ok(())
}

/// A series' markers at its points inside the y range, if its style has them. Past the
/// palette's colours (`kind` 1, 2), squares and then triangles keep plain points apart.
fn draw_markers<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    s: &Series,
    style: ShapeStyle,
    kind: usize,
    (y0, y1): (f64, f64),
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let inside = |&(x, y): &(f64, f64)| x.is_finite() && y.is_finite() && y >= y0 && y <= y1;
    let points = s.points.iter().copied().filter(inside);
    match (s.style, kind) {
        (Style::LinePoints, _) => chart.draw_series(points.map(|p| Circle::new(p, 4, style.filled()))).map_err(e)?,
        (Style::Points, 0) => chart.draw_series(points.map(|p| Circle::new(p, 6, style.filled()))).map_err(e)?,
        (Style::Points, 1) => chart
            .draw_series(points.map(|p| EmptyElement::at(p) + Rectangle::new([(-6, -6), (6, 6)], style.filled())))
            .map_err(e)?,
        (Style::Points, _) => {
            chart.draw_series(points.map(|p| TriangleMarker::new(p, 7, style.filled()))).map_err(e)?
        }
        (Style::Rings, _) => chart.draw_series(points.map(|p| Circle::new(p, 5, style))).map_err(e)?,
        (Style::Crosses, _) => chart.draw_series(points.map(|p| Cross::new(p, 7, style.stroke_width(3)))).map_err(e)?,
        _ => return Ok(()),
    };
    Ok(())
}

/// Splits a curve into the runs that lie inside `[y0, y1]`, each extended to the edge where it
/// leaves or re-enters the range.
fn clip_segments(points: &[(f64, f64)], y0: f64, y1: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |y: f64| y >= y0 && y <= y1;
    let mut segments = vec![];
    let mut current: Vec<(f64, f64)> = vec![];
    let mut previous: Option<(f64, f64)> = None;
    for &(x, y) in points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
        if inside(y) {
            if current.is_empty() {
                if let Some((px, py)) = previous.filter(|p| !inside(p.1)) {
                    current.push((px, py.clamp(y0, y1)));
                }
            }
            current.push((x, y));
        } else if !current.is_empty() {
            current.push((x, y.clamp(y0, y1)));
            segments.push(std::mem::take(&mut current));
        }
        previous = Some((x, y));
    }
    if !current.is_empty() {
        segments.push(current);
    }
    segments
}

/// A short tick label on a linear axis: plain decimals between 1e-3 and 1e4, else scientific.
/// A label of a linear axis over `(lo, hi)`, with the digits that tell its ticks (about a tenth
/// of the span apart) from one another: decimals for an axis of 1e-3 or more, else scientific,
/// every label with the digits its largest needs (a response of 3e-7 m labels its ticks 5.0e-8,
/// 1.0e-7, ..., not 0.0).
fn linear_tick(v: f64, (lo, hi): (f64, f64)) -> String {
    let span = hi - lo;
    // A tick at zero may come out a round-off away from it (-1e-17): it is 0.
    if v.abs() <= 1e-9 * span || !(span > 0.0) {
        return if span > 0.0 { "0".to_owned() } else { format!("{v}") };
    }
    let step_decade = (span / 10.0).log10().floor();
    let largest = lo.abs().max(hi.abs());
    if span >= 1e-3 && largest < 1e5 {
        let decimals = (-step_decade).max(0.0) as usize;
        let text = format!("{v:.decimals$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            text
        }
    } else {
        let digits = (largest.log10().floor() - step_decade).max(0.0) as usize;
        format!("{v:.digits$e}")
    }
}

fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if (1e-3..1e4).contains(&v.abs()) {
        let text = format!("{v:.4}");
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        format!("{v:.0e}")
    }
}

/// Grid points of a logarithmic axis: 1..9 times every power of ten within `[lo, hi]`.
fn log_grid(lo: f64, hi: f64) -> Vec<f64> {
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (first..=last)
        .flat_map(|k| (1..10).map(move |m| m as f64 * 10f64.powi(k)))
        .filter(|v| *v >= lo && *v <= hi)
        .collect()
}

/// The labels of one logarithmic axis over `[lo, hi]`: which ticks carry one, and in which
/// format (plain decimals when the whole axis lies within 1e-3..1e4, else scientific for all).
struct LogTicks {
    /// The multiples of each power of ten that carry a label: every one over a decade or less,
    /// 1, 2 and 5 over up to two and a half, the powers alone beyond.
    mantissas: &'static [f64],
    plain: bool,
}

impl LogTicks {
    fn new(lo: f64, hi: f64) -> Self {
        let decades = (hi / lo).log10();
        let mantissas: &'static [f64] = match decades {
            d if d <= 1.0 => &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
            d if d <= 2.5 => &[1.0, 2.0, 5.0],
            _ => &[1.0],
        };
        Self { mantissas, plain: lo >= 1e-3 && hi < 1e4 }
    }

    fn label(&self, v: f64) -> String {
        if !(v > 0.0) {
            return String::new();
        }
        let decade = 10f64.powf(v.log10().floor());
        let mantissa = v / decade;
        let Some(m) = self.mantissas.iter().find(|m| (mantissa - **m).abs() < 1e-3 * **m) else { return String::new() };
        if self.plain {
            let text = format!("{:.6}", m * decade);
            text.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            format!("{}e{}", m, decade.log10().round() as i32)
        }
    }
}

/// The legend in its own panel, one entry per labelled series: its line, dashes or marker, and
/// its label (wrapped onto a second line when long).
fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let entries: Vec<&Series> = figure.series.iter().filter(|s| !s.label.is_empty()).collect();
    let font = if entries.len() > 22 { 12 } else { 14 };
    let width = (LEGEND_WIDTH as usize - 50) * 2 / font as usize;
    let mut y = 60;
    for (i, s) in figure.series.iter().enumerate().filter(|(_, s)| !s.label.is_empty()) {
        let color = series_color(s, i);
        let style = ShapeStyle::from(color).stroke_width(2);
        let mid = y + font / 2;
        match s.style {
            Style::Solid => area.draw(&PathElement::new(vec![(8, mid), (34, mid)], style)).map_err(e)?,
            Style::Dashed | Style::Guide => {
                let style = if s.style == Style::Guide { guide_style() } else { style };
                for x in [8, 18, 28] {
                    area.draw(&PathElement::new(vec![(x, mid), (x + 6, mid)], style)).map_err(e)?;
                }
            }
            Style::Dotted => {
                for x in [8, 14, 20, 26, 32] {
                    area.draw(&PathElement::new(vec![(x, mid), (x + 2, mid)], style)).map_err(e)?;
                }
            }
            Style::LinePoints => {
                area.draw(&PathElement::new(vec![(8, mid), (34, mid)], style)).map_err(e)?;
                area.draw(&Circle::new((21, mid), 4, style.filled())).map_err(e)?;
            }
            Style::Points => match marker_kind(s, i) {
                0 => area.draw(&Circle::new((21, mid), 5, style.filled())).map_err(e)?,
                1 => area.draw(&Rectangle::new([(16, mid - 5), (26, mid + 5)], style.filled())).map_err(e)?,
                _ => area.draw(&TriangleMarker::new((21, mid), 6, style.filled())).map_err(e)?,
            },
            Style::Rings => area.draw(&Circle::new((21, mid), 5, style)).map_err(e)?,
            Style::Crosses => area.draw(&Cross::new((21, mid), 5, style)).map_err(e)?,
        }
        // Wrap at a space near the width, at most two lines.
        let (first, rest) = match s.label.char_indices().rfind(|(k, c)| *c == ' ' && *k <= width) {
            Some((k, _)) if s.label.len() > width => (&s.label[..k], s.label[k + 1..].to_owned()),
            _ => (s.label.as_str(), String::new()),
        };
        area.draw(&Text::new(first.to_owned(), (42, y), ("sans-serif", font))).map_err(e)?;
        y += font + 6;
        if !rest.is_empty() {
            area.draw(&Text::new(rest, (42, y), ("sans-serif", font))).map_err(e)?;
            y += font + 6;
        }
        if y > SIZE.1 as i32 - 20 {
            area.draw(&Text::new("(more series than the legend holds)".to_owned(), (42, y), ("sans-serif", 12)))
                .map_err(e)?;
            break;
        }
    }
    Ok(())
}

/// The marker of a `Points` series: 0 circle, 1 square, 2 triangle, by its turn through the
/// palette.
fn marker_kind(s: &Series, i: usize) -> usize {
    (s.color.unwrap_or(i) / COLORS.len()) % 3
}

/// The colour a series is drawn in.
fn series_color(s: &Series, i: usize) -> RGBAColor {
    match s.style {
        Style::Guide => RGBColor(130, 130, 130).to_rgba(),
        _ => palette(s.color.unwrap_or(i)).to_rgba(),
    }
}

fn guide_style() -> ShapeStyle {
    ShapeStyle::from(RGBColor(130, 130, 130).to_rgba()).stroke_width(1)
}

/// A value over a grid of two parameters, drawn as coloured cells with a colour bar.
#[derive(Clone, Debug)]
pub struct HeatMap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// What the colour shows, with its unit.
    pub z_label: String,
    /// Grid values, ascending.
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// `z[i][j]` at `(xs[i], ys[j])`; None where nothing was computed (drawn black).
    pub z: Vec<Vec<Option<f64>>>,
}

/// Blue (low) through yellow to red (high), for t in [0, 1].
fn heat_color(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64, s: f64| (a + (b - a) * s).round() as u8;
    let (a, b, s) = if t < 0.5 {
        ((49.0, 54.0, 149.0), (255.0, 255.0, 191.0), 2.0 * t)
    } else {
        ((255.0, 255.0, 191.0), (165.0, 0.0, 38.0), 2.0 * t - 1.0)
    };
    RGBColor(lerp(a.0, b.0, s), lerp(a.1, b.1, s), lerp(a.2, b.2, s))
}

/// Cell edges around ascending grid values: midway between neighbours, half a spacing outside.
fn edges(v: &[f64]) -> Vec<f64> {
    if v.len() == 1 {
        return vec![v[0] - 0.5, v[0] + 0.5];
    }
    let mut e = vec![v[0] - 0.5 * (v[1] - v[0])];
    e.extend(v.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(v[v.len() - 1] + 0.5 * (v[v.len() - 1] - v[v.len() - 2]));
    e
}

fn draw_heat_map<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, map: &HeatMap) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (plot, bar) = root.split_horizontally(SIZE.0 - 130);
    let (xe, ye) = (edges(&map.xs), edges(&map.ys));
    let values: Vec<f64> = map.z.iter().flatten().flatten().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    // A constant value gets a unit-wide scale around it; no value at all, [0, 1].
    let (lo, hi) = match (lo.is_finite(), hi > lo) {
        (true, true) => (lo, hi),
        (true, false) => (lo - 0.5, lo + 0.5),
        (false, _) => (0.0, 1.0),
    };
    let mut chart = ChartBuilder::on(&plot)
        .caption(&map.title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0]..ye[ye.len() - 1])
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&map.x_label)
        .y_desc(&map.y_label)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(e)?;
    let cells = (0..map.xs.len()).flat_map(|i| (0..map.ys.len()).map(move |j| (i, j)));
    chart
        .draw_series(cells.map(|(i, j)| {
            let color = match map.z[i][j] {
                Some(v) if v.is_finite() => heat_color((v - lo) / (hi - lo)).filled(),
                _ => RGBColor(20, 20, 20).filled(),
            };
            Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], color)
        }))
        .map_err(e)?;
    // The colour bar, with its scale.
    let mut scale = ChartBuilder::on(&bar)
        .margin_top(60)
        .margin_bottom(66)
        .margin_right(10)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    scale
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let steps = 100;
    scale
        .draw_series((0..steps).map(|k| {
            let (a, b) = (lo + (hi - lo) * k as f64 / steps as f64, lo + (hi - lo) * (k + 1) as f64 / steps as f64);
            Rectangle::new([(0.0, a), (1.0, b)], heat_color(k as f64 / (steps - 1) as f64).filled())
        }))
        .map_err(e)?;
    bar.draw(&Text::new(map.z_label.clone(), (4, 30), ("sans-serif", 14))).map_err(e)?;
    Ok(())
}

/// Writes `stem.png` and `stem.svg` of a heat map.
pub fn write_heat_map(stem: &Path, map: &HeatMap) -> Result<Vec<PathBuf>, OutputError> {
    write_svg_and_png(stem, |root| draw_heat_map(root, map), |root| draw_heat_map(root, map))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small response's axis tells its ticks apart (3e-7 m of deflection labelled every tick
    /// 0.0 before), and an axis of ordinary size keeps plain decimals.
    #[test]
    fn linear_ticks_carry_the_digits_that_separate_them() {
        let labels =
            |ticks: &[f64], range: (f64, f64)| ticks.iter().map(|v| linear_tick(*v, range)).collect::<Vec<_>>();
        assert_eq!(
            labels(&[-3e-7, -1.5e-7, -5e-8, 0.0, 1.5e-7], (-3.2e-7, 2e-7)),
            ["-3.0e-7", "-1.5e-7", "-5.0e-8", "0", "1.5e-7"]
        );
        assert_eq!(labels(&[-0.7, -0.6, -1e-17, 0.05, 0.1], (-0.75, 0.15)), ["-0.7", "-0.6", "0", "0.05", "0.1"]);
        assert_eq!(labels(&[0.0, 10.0, 20.0, 30.0], (0.0, 30.0)), ["0", "10", "20", "30"]);
        assert_eq!(labels(&[2e5, 2.4e5], (0.0, 4e5)), ["2.0e5", "2.4e5"]);
    }

    /// A non-finite point or fixed range (a runaway frame) is left out, not drawn for ever.
    #[test]
    fn a_figure_with_non_finite_values_draws_its_finite_ones() {
        let dir = tempfile::tempdir().unwrap();
        let mut figure = Figure::new("t", "x", "y");
        figure.series.push(Series::new(
            "s",
            vec![(0.0, 1.0), (1.0, f64::INFINITY), (2.0, f64::NAN), (3.0, 2.0)],
            Style::Solid,
        ));
        assert_eq!(figure.finite_points().count(), 2);
        for range in [Some((f64::NEG_INFINITY, f64::INFINITY)), Some((0.0, f64::NAN)), Some((1.0, 1.0)), None] {
            figure.y_range = range;
            let ((x0, x1), (y0, y1)) = figure.ranges();
            // The data's range, 0-3 by 1-2, with the 5 % margin in y.
            assert_eq!(((x0, x1), (y0, y1)), ((0.0, 3.0), (0.95, 2.05)), "{range:?}");
            assert_eq!(write_figure(&dir.path().join("f"), &figure).unwrap().len(), 2);
        }
    }

    /// A grid whose every point failed (or holds one value) still draws, with a scale of its own
    /// (an infinite scale once made plotters loop for ever).
    #[test]
    fn a_heat_map_without_values_or_with_one_value_draws() {
        let dir = tempfile::tempdir().unwrap();
        for z in [vec![vec![None, None]; 2], vec![vec![Some(2.0), Some(2.0)]; 2]] {
            let map = HeatMap {
                title: "t".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                z_label: "z".into(),
                xs: vec![1.0, 2.0],
                ys: vec![3.0, 4.0],
                z,
            };
            let written = write_heat_map(&dir.path().join("map"), &map).unwrap();
            assert_eq!(written.len(), 2);
        }
    }
}
