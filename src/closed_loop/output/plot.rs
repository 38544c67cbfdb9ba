//! Figures of a run: `states.png`/`states.svg` (the paper's Figure 2: one
//! panel per state against time) and `path.png` (the x–y plane).
//!
//! Colours encode the mode the way the paper does: reference red, clear
//! loop blue, encrypted loop black, quantized loop green dashed. Text is
//! rendered with the DejaVu Sans font embedded in the binary, so figures
//! come out the same on a machine without any system fonts.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Which loop a series comes from; fixes its colour and line style.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The reference trajectory (red).
    Reference,
    /// The clear f64 loop (blue, thick).
    Clear,
    /// The CKKS-encrypted loop (black, thin, drawn on top).
    Encrypted,
    /// The fixed-point loop (green, dashed).
    Quantized,
}

/// One curve: `(abscissa, ordinate)` points. Non-finite points are skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Mode, hence colour.
    pub role: Role,
    /// Points, usually `(t, value)`; for the path figure `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

/// One panel of the states figure: one state, all modes.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Vertical axis label, e.g. `"θ [rad]"`.
    pub y_label: String,
    /// Curves to overlay.
    pub series: Vec<Series>,
}

/// Why a figure could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The embedded font was rejected by the renderer.
    #[error("registering the embedded font failed")]
    Font,
    /// Nothing to draw.
    #[error("no panels to draw")]
    Empty,
    /// Drawing or encoding failed (I/O included).
    #[error("drawing {path}: {message}")]
    Draw {
        /// The figure being drawn.
        path: PathBuf,
        /// The renderer's message.
        message: String,
    },
}

const PANEL_SIZE: (u32, u32) = (1000, 300);
const TITLE_HEIGHT: u32 = 50;

/// Make the embedded DejaVu Sans the `sans-serif` family (plotters' default).
/// Idempotent; the figure functions call it themselves.
pub fn register_embedded_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        [
            (FontStyle::Normal, dejavu::sans::regular()),
            (FontStyle::Bold, dejavu::sans::bold()),
            (FontStyle::Oblique, dejavu::sans::oblique()),
            (FontStyle::Italic, dejavu::sans::oblique()),
        ]
        .into_iter()
        .all(|(style, bytes)| plotters::style::register_font("sans-serif", style, bytes).is_ok())
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// Write `states.png` and `states.svg` into `dir`: panels stacked
/// vertically, shared time axis label `x_label`. Returns the files written.
pub fn states_figure(
    dir: &Path,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<Vec<PathBuf>, PlotError> {
    register_embedded_font()?;
    if panels.is_empty() {
        return Err(PlotError::Empty);
    }
    let size = (
        PANEL_SIZE.0,
        TITLE_HEIGHT + PANEL_SIZE.1 * panels.len() as u32,
    );
    let png = dir.join("states.png");
    let svg = dir.join("states.svg");
    let draw = |root: DrawingArea<_, Shift>| draw_states(root, title, x_label, panels);
    draw(BitMapBackend::new(&png, size).into_drawing_area()).map_err(|m| draw_error(&png, m))?;
    draw_states(
        SVGBackend::new(&svg, size).into_drawing_area(),
        title,
        x_label,
        panels,
    )
    .map_err(|m| draw_error(&svg, m))?;
    Ok(vec![png, svg])
}

/// Write `path.png` into `dir`: each series as a curve in the x–y plane.
pub fn path_figure(dir: &Path, title: &str, series: &[Series]) -> Result<PathBuf, PlotError> {
    register_embedded_font()?;
    let png = dir.join("path.png");
    let root = BitMapBackend::new(&png, (800, 845)).into_drawing_area();
    draw_path(root, title, series).map_err(|m| draw_error(&png, m))?;
    Ok(png)
}

fn draw_error(path: &Path, message: String) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        message,
    }
}

fn draw_states<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<(), String> {
    let text = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(text)?;
    let body = root
        .titled(title, ("sans-serif", 28).into_font().style(FontStyle::Bold))
        .map_err(text)?;
    let areas = body.split_evenly((panels.len(), 1));
    for (i, (area, panel)) in areas.into_iter().zip(panels).enumerate() {
        let all = panel.series.iter().flat_map(|s| s.points.iter().copied());
        let (xs, ys) = ranges(all, 0.0);
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(xs, ys)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(text)?;
        // One legend, on the top panel, keeps the lower panels readable.
        draw_series(&mut chart, &panel.series, i == 0).map_err(text)?;
    }
    root.present().map_err(text)
}

fn draw_path<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    series: &[Series],
) -> Result<(), String> {
    let text = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(text)?;
    let (xs, ys) = equal_aspect(ranges(
        series.iter().flat_map(|s| s.points.iter().copied()),
        0.05,
    ));
    // Canvas taller by the caption so the plotting area is square.
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 28).into_font().style(FontStyle::Bold))
        .margin(15)
        .x_label_area_size(60)
        .y_label_area_size(60)
        .build_cartesian_2d(xs, ys)
        .map_err(text)?;
    chart
        .configure_mesh()
        .x_desc("x")
        .y_desc("y")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(text)?;
    draw_series(&mut chart, series, true).map_err(text)?;
    root.present().map_err(text)
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draw curves in a fixed order (reference, clear, quantized, encrypted) so
/// the encrypted curve stays visible on top of an identical clear one.
fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    series: &[Series],
    legend: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let order = [
        Role::Reference,
        Role::Clear,
        Role::Quantized,
        Role::Encrypted,
    ];
    for role in order {
        for s in series.iter().filter(|s| s.role == role) {
            let points: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .collect();
            let style = line_style(role);
            let sample = move |(x, y): (i32, i32)| [(x, y), (x + 30, y)];
            if role == Role::Quantized {
                chart
                    .draw_series(DashedLineSeries::new(points, 8, 5, style))?
                    .label(&s.label)
                    .legend(move |p| DashedPathElement::new(sample(p), 8, 5, style));
            } else {
                chart
                    .draw_series(LineSeries::new(points, style))?
                    .label(&s.label)
                    .legend(move |p| PathElement::new(sample(p), style));
            }
        }
    }
    if !legend || series.is_empty() {
        return Ok(());
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .legend_area_size(40)
        .label_font(("sans-serif", 16))
        .draw()
}

fn line_style(role: Role) -> ShapeStyle {
    match role {
        Role::Reference => RED.stroke_width(2),
        Role::Clear => BLUE.stroke_width(4),
        Role::Encrypted => BLACK.stroke_width(1),
        Role::Quantized => GREEN.stroke_width(2),
    }
}

/// Widen the narrower of two ranges to the span of the other, about its
/// centre, so a circle looks like a circle.
fn equal_aspect(
    (xs, ys): (std::ops::Range<f64>, std::ops::Range<f64>),
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let span = (xs.end - xs.start).max(ys.end - ys.start);
    let centred = |r: std::ops::Range<f64>| {
        let c = 0.5 * (r.start + r.end);
        c - 0.5 * span..c + 0.5 * span
    };
    (centred(xs), centred(ys))
}

/// Axis ranges covering the finite points, padded by 5% (abscissa by
/// `x_pad`: none for a time axis); a sane default
/// when there are none, and a unit-wide window around a constant.
fn ranges(
    points: impl Iterator<Item = (f64, f64)>,
    x_pad: f64,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let mut lo = (f64::INFINITY, f64::INFINITY);
    let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for (a, b) in points.filter(|(a, b)| a.is_finite() && b.is_finite()) {
        lo = (lo.0.min(a), lo.1.min(b));
        hi = (hi.0.max(a), hi.1.max(b));
    }
    let pad = |lo: f64, hi: f64, frac: f64| {
        if lo > hi {
            -1.0..1.0
        } else if hi - lo < 1e-12 * lo.abs().max(1.0) {
            lo - 0.5..hi + 0.5
        } else {
            let m = frac * (hi - lo);
            lo - m..hi + m
        }
    };
    (pad(lo.0, hi.0, x_pad), pad(lo.1, hi.1, 0.05))
}
