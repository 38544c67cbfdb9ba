//! Figures of a run: `states` (the paper's Figure 2: one panel per state
//! against time), `inputs` (one panel per applied input), `errors` (the
//! deviation of each mode from the clear loop on a log scale, with the
//! bounds that are supposed to hold it) and `path` (the x–y plane).
//!
//! Every mode is told apart by more than its colour, so a figure reads in
//! greyscale and where curves coincide (encrypted ≈ clear to 1e-8): the
//! reference is a thin red line, the clear loop a wide translucent blue band,
//! the quantized loop a green dashed line and the encrypted loop a thin black
//! line with round markers, drawn last so it stays visible on top. The
//! legend sits in a strip of its own under the title, off the data. Text is
//! rendered with the DejaVu Sans font embedded in the binary, so figures
//! come out the same on a machine without any system fonts.

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Which loop a series comes from; fixes its colour, width, dashes and
/// markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The reference trajectory (thin red line).
    Reference,
    /// The clear f64 loop (wide translucent blue band).
    Clear,
    /// The CKKS-encrypted loop (thin black line with markers, on top).
    Encrypted,
    /// The fixed-point loop (green, dashed).
    Quantized,
}

/// One curve: `(abscissa, ordinate)` points. Non-finite points are skipped,
/// and so are non-positive ones on a log scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Mode, hence look.
    pub role: Role,
    /// Points, usually `(t, value)`; for the path figure `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

/// One panel of a stacked figure: one quantity, all modes.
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

const WIDTH: u32 = 1000;
const PANEL_HEIGHT: u32 = 280;
const TITLE_HEIGHT: u32 = 44;
const LEGEND_HEIGHT: u32 = 34;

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
/// vertically over a shared time axis labelled `x_label`. Returns the files
/// written.
pub fn states_figure(
    dir: &Path,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<Vec<PathBuf>, PlotError> {
    stacked_figure(dir, "states", title, x_label, panels, Scale::Linear)
}

/// Write `inputs.png` and `inputs.svg` into `dir`: the applied inputs, one
/// panel each, drawn like the states.
pub fn inputs_figure(
    dir: &Path,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<Vec<PathBuf>, PlotError> {
    stacked_figure(dir, "inputs", title, x_label, panels, Scale::Linear)
}

/// Write `errors.png` and `errors.svg` into `dir`: deviations between modes
/// (e.g. |encrypted − clear| per state) on a log scale. The bounds that are
/// claimed to hold them are drawn as horizontal lines on every panel when
/// known: `predicted_bound` (the `Bound` dry run's error on each value the
/// cloud returns) and `certified_radius` (the certificate's ultimate bound on
/// the state deviation). Zero deviations cannot be drawn on a log scale and
/// are left out.
pub fn errors_figure(
    dir: &Path,
    title: &str,
    x_label: &str,
    panels: &[Panel],
    predicted_bound: Option<f64>,
    certified_radius: Option<f64>,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut levels = Vec::new();
    if let Some(v) = predicted_bound {
        levels.push(Level::new(
            "predicted bound δ (per cloud value)",
            v,
            PREDICTED,
        ));
    }
    if let Some(v) = certified_radius {
        levels.push(Level::new("certified radius (state)", v, CERTIFIED));
    }
    stacked_figure(dir, "errors", title, x_label, panels, Scale::Log(levels))
}

/// Write `path.png` into `dir`: each series as a curve in the plane, with
/// equal scales on both axes, so a circle looks like a circle.
pub fn path_figure(
    dir: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    series: &[Series],
) -> Result<PathBuf, PlotError> {
    register_embedded_font()?;
    let png = dir.join("path.png");
    let root = BitMapBackend::new(&png, (800, 880)).into_drawing_area();
    draw_path(root, title, (x_label, y_label), series).map_err(|m| draw_error(&png, m))?;
    Ok(png)
}

/// Write `<stem>.png` into `dir`: [`path_figure`] under another name (a
/// fleet's sampled robots, `fleet_paths`).
pub fn named_path_figure(
    dir: &Path,
    stem: &str,
    title: &str,
    labels: (&str, &str),
    series: &[Series],
) -> Result<PathBuf, PlotError> {
    register_embedded_font()?;
    let png = dir.join(format!("{stem}.png"));
    let root = BitMapBackend::new(&png, (800, 880)).into_drawing_area();
    draw_path(root, title, labels, series).map_err(|m| draw_error(&png, m))?;
    Ok(png)
}

/// Write `<stem>.png` and `.svg` into `dir`: panels of a quantity against
/// its quantile over a population on a log scale (a fleet's tracking
/// errors, `fleet_errors`).
pub fn distribution_figure(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<Vec<PathBuf>, PlotError> {
    stacked_figure(dir, stem, title, x_label, panels, Scale::Log(Vec::new()))
}

/// A horizontal line across a log-scale panel: a bound with its name.
#[derive(Debug, Clone)]
struct Level {
    label: String,
    value: f64,
    look: Look,
}

impl Level {
    fn new(label: &str, value: f64, look: Look) -> Level {
        Level {
            label: label.into(),
            value,
            look,
        }
    }
}

/// How the vertical axis of a stacked figure is scaled.
#[derive(Debug, Clone)]
enum Scale {
    Linear,
    /// Logarithmic, with horizontal lines drawn in (finite positive ones).
    Log(Vec<Level>),
}

fn stacked_figure(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    panels: &[Panel],
    scale: Scale,
) -> Result<Vec<PathBuf>, PlotError> {
    register_embedded_font()?;
    if panels.is_empty() {
        return Err(PlotError::Empty);
    }
    let size = (
        WIDTH,
        TITLE_HEIGHT + LEGEND_HEIGHT + PANEL_HEIGHT * panels.len() as u32,
    );
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let fig = Stacked {
        title,
        x_label,
        panels,
        scale: &scale,
    };
    fig.draw(BitMapBackend::new(&png, size).into_drawing_area())
        .map_err(|m| draw_error(&png, m))?;
    fig.draw(SVGBackend::new(&svg, size).into_drawing_area())
        .map_err(|m| draw_error(&svg, m))?;
    Ok(vec![png, svg])
}

fn draw_error(path: &Path, message: String) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        message,
    }
}

/// The look of a curve: colour, opacity, width, dashes, markers.
#[derive(Debug, Clone, Copy)]
struct Look {
    color: RGBColor,
    opacity: f64,
    width: u32,
    /// Dash and gap lengths in pixels; solid when `None`.
    dash: Option<(u32, u32)>,
    markers: bool,
}

impl Look {
    fn style(&self) -> ShapeStyle {
        self.color.mix(self.opacity).stroke_width(self.width)
    }
}

const PREDICTED: Look = Look {
    color: RGBColor(200, 30, 30),
    opacity: 1.0,
    width: 2,
    dash: Some((12, 6)),
    markers: false,
};
const CERTIFIED: Look = Look {
    color: RGBColor(120, 40, 160),
    opacity: 1.0,
    width: 2,
    dash: Some((4, 4)),
    markers: false,
};

fn look(role: Role) -> Look {
    match role {
        Role::Reference => Look {
            color: RGBColor(210, 30, 30),
            opacity: 1.0,
            width: 2,
            dash: None,
            markers: false,
        },
        Role::Clear => Look {
            color: RGBColor(40, 110, 220),
            opacity: 0.45,
            width: 7,
            dash: None,
            markers: false,
        },
        Role::Quantized => Look {
            color: RGBColor(0, 140, 60),
            opacity: 1.0,
            width: 2,
            dash: Some((10, 6)),
            markers: false,
        },
        Role::Encrypted => Look {
            color: BLACK,
            opacity: 1.0,
            width: 1,
            dash: None,
            markers: true,
        },
    }
}

/// Drawing order: the wide clear band first, the reference over it (it is
/// still visible where the loops track it), the encrypted curve last, so it
/// stays visible on top of an identical clear one.
const ORDER: [Role; 4] = [
    Role::Clear,
    Role::Reference,
    Role::Quantized,
    Role::Encrypted,
];

/// Legend order: the reference, then the modes.
const LEGEND: [Role; 4] = [
    Role::Reference,
    Role::Clear,
    Role::Quantized,
    Role::Encrypted,
];

/// Markers per curve: enough to follow the curve, few enough to leave it
/// readable.
const MARKERS: usize = 24;

struct Stacked<'a> {
    title: &'a str,
    x_label: &'a str,
    panels: &'a [Panel],
    scale: &'a Scale,
}

impl Stacked<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let text = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(text)?;
        let (head, body) = root.split_vertically(TITLE_HEIGHT + LEGEND_HEIGHT);
        let (title_area, legend_area) = head.split_vertically(TITLE_HEIGHT);
        title_area
            .draw_text(
                self.title,
                &("sans-serif", 26)
                    .into_font()
                    .style(FontStyle::Bold)
                    .color(&BLACK)
                    .pos(text_anchor::Pos::new(
                        text_anchor::HPos::Center,
                        text_anchor::VPos::Center,
                    )),
                (WIDTH as i32 / 2, TITLE_HEIGHT as i32 / 2 + 2),
            )
            .map_err(text)?;
        let mut entries = legend_entries(self.panels);
        if let Scale::Log(levels) = self.scale {
            entries.extend(
                levels
                    .iter()
                    .filter(|l| l.value.is_finite() && l.value > 0.0)
                    .map(|l| (l.label.clone(), l.look)),
            );
        }
        draw_legend(&legend_area, &entries).map_err(text)?;
        let x_range = time_range(self.panels);
        for (area, panel) in body
            .split_evenly((self.panels.len(), 1))
            .iter()
            .zip(self.panels)
        {
            match self.scale {
                Scale::Linear => {
                    let all = panel.series.iter().flat_map(|s| s.points.iter().copied());
                    let (_, ys) = ranges(all, 0.0);
                    let mut chart = panel_chart(area, x_range.clone(), ys).map_err(text)?;
                    chart
                        .configure_mesh()
                        .x_desc(self.x_label)
                        .y_desc(panel.y_label.as_str())
                        .light_line_style(RGBColor(235, 235, 235))
                        .bold_line_style(RGBColor(200, 200, 200))
                        .label_style(("sans-serif", 15))
                        .axis_desc_style(("sans-serif", 17))
                        .draw()
                        .map_err(text)?;
                    draw_curves(&mut chart, &panel.series, false).map_err(text)?;
                }
                Scale::Log(levels) => {
                    let ys = log_range(panel, levels);
                    let mut chart =
                        panel_chart(area, x_range.clone(), ys.log_scale()).map_err(text)?;
                    chart
                        .configure_mesh()
                        .x_desc(self.x_label)
                        .y_desc(panel.y_label.as_str())
                        .y_label_formatter(&|v| format!("{v:.0e}"))
                        .light_line_style(RGBColor(235, 235, 235))
                        .bold_line_style(RGBColor(200, 200, 200))
                        .label_style(("sans-serif", 15))
                        .axis_desc_style(("sans-serif", 17))
                        .draw()
                        .map_err(text)?;
                    for level in levels
                        .iter()
                        .filter(|l| l.value.is_finite() && l.value > 0.0)
                    {
                        let line = vec![(x_range.start, level.value), (x_range.end, level.value)];
                        draw_curve(&mut chart, line, level.look).map_err(text)?;
                    }
                    draw_curves(&mut chart, &panel.series, true).map_err(text)?;
                }
            }
        }
        root.present().map_err(text)
    }
}

fn panel_chart<'a, DB: DrawingBackend, Y: Ranged<ValueType = f64>>(
    area: &'a DrawingArea<DB, Shift>,
    xs: Range<f64>,
    ys: impl plotters::coord::ranged1d::AsRangedCoord<CoordDescType = Y, Value = f64>,
) -> Result<Chart<'a, DB, Y>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .margin_top(8)
        .margin_bottom(4)
        .margin_left(10)
        .margin_right(24)
        .x_label_area_size(42)
        .y_label_area_size(82)
        .build_cartesian_2d(xs, ys)
}

/// The roles present, in legend order, with the label of their first
/// series.
fn legend_entries(panels: &[Panel]) -> Vec<(String, Look)> {
    LEGEND
        .iter()
        .filter_map(|&role| {
            panels
                .iter()
                .flat_map(|p| &p.series)
                .find(|s| s.role == role)
                .map(|s| (s.label.clone(), look(role)))
        })
        .collect()
}

/// One row of legend entries, each a sample of the curve and its label.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Look)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font = ("sans-serif", 16)
        .into_font()
        .color(&BLACK)
        .pos(text_anchor::Pos::new(
            text_anchor::HPos::Left,
            text_anchor::VPos::Center,
        ));
    let y = LEGEND_HEIGHT as i32 / 2;
    let widths: Vec<i32> = entries
        .iter()
        .map(|(label, _)| {
            let (w, _) = area.estimate_text_size(label, &font).unwrap_or((0, 0));
            50 + w as i32 + 28
        })
        .collect();
    let width = area.dim_in_pixel().0 as i32;
    let mut x = (width - widths.iter().sum::<i32>()).max(0) / 2;
    for ((label, look), w) in entries.iter().zip(widths) {
        let sample = vec![(x, y), (x + 40, y)];
        draw_sample(area, sample, *look)?;
        area.draw_text(label, &font, (x + 50, y))?;
        x += w;
    }
    Ok(())
}

fn draw_sample<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: Vec<(i32, i32)>,
    look: Look,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mid = ((points[0].0 + points[1].0) / 2, points[0].1);
    match look.dash {
        Some((on, off)) => area.draw(&DashedPathElement::new(points, on, off, look.style()))?,
        None => area.draw(&PathElement::new(points, look.style()))?,
    }
    if look.markers {
        area.draw(&Circle::new(mid, 3, look.color.filled()))?;
    }
    Ok(())
}

type Chart<'a, DB, Y> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>;

/// Draw the series of a panel in [`ORDER`].
fn draw_curves<'a, DB: DrawingBackend + 'a, Y: Ranged<ValueType = f64>>(
    chart: &mut Chart<'a, DB, Y>,
    series: &[Series],
    log: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for role in ORDER {
        for s in series.iter().filter(|s| s.role == role) {
            let points = s
                .points
                .iter()
                .copied()
                .filter(|&p| drawable(p, log))
                .collect();
            draw_curve(chart, points, look(role))?;
        }
    }
    Ok(())
}

/// Finite, and positive on a log axis (which has no room for 0).
fn drawable((a, b): (f64, f64), log: bool) -> bool {
    a.is_finite() && b.is_finite() && (!log || b > 0.0)
}

fn draw_curve<'a, DB: DrawingBackend + 'a, Y: Ranged<ValueType = f64>>(
    chart: &mut Chart<'a, DB, Y>,
    points: Vec<(f64, f64)>,
    look: Look,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    if points.is_empty() {
        return Ok(());
    }
    let step = points.len().div_ceil(MARKERS).max(1);
    let marks: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .skip(step / 2)
        .step_by(step)
        .collect();
    match look.dash {
        Some((on, off)) => {
            chart.draw_series(DashedLineSeries::new(points, on, off, look.style()))?
        }
        None => chart.draw_series(LineSeries::new(points, look.style()))?,
    };
    if look.markers {
        chart.draw_series(
            marks
                .into_iter()
                .map(|p| Circle::new(p, 3, look.color.filled())),
        )?;
    }
    Ok(())
}

fn draw_path<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    (x_label, y_label): (&str, &str),
    series: &[Series],
) -> Result<(), String> {
    let text = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(text)?;
    let (head, body) = root.split_vertically(TITLE_HEIGHT + LEGEND_HEIGHT);
    let (title_area, legend_area) = head.split_vertically(TITLE_HEIGHT);
    let (w, _) = title_area.dim_in_pixel();
    title_area
        .draw_text(
            title,
            &("sans-serif", 26)
                .into_font()
                .style(FontStyle::Bold)
                .color(&BLACK)
                .pos(text_anchor::Pos::new(
                    text_anchor::HPos::Center,
                    text_anchor::VPos::Center,
                )),
            (w as i32 / 2, TITLE_HEIGHT as i32 / 2 + 2),
        )
        .map_err(text)?;
    let panel = Panel {
        y_label: String::new(),
        series: series.to_vec(),
    };
    draw_legend(&legend_area, &legend_entries(std::slice::from_ref(&panel))).map_err(text)?;
    let (xs, ys) = equal_aspect(ranges(
        series.iter().flat_map(|s| s.points.iter().copied()),
        0.05,
    ));
    let mut chart = ChartBuilder::on(&body)
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(70)
        .build_cartesian_2d(xs, ys)
        .map_err(text)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(text)?;
    draw_curves(&mut chart, series, false).map_err(text)?;
    root.present().map_err(text)
}

/// Widen the narrower of two ranges to the span of the other, about its
/// centre, so a circle looks like a circle.
fn equal_aspect((xs, ys): (Range<f64>, Range<f64>)) -> (Range<f64>, Range<f64>) {
    let span = (xs.end - xs.start).max(ys.end - ys.start);
    let centred = |r: Range<f64>| {
        let c = 0.5 * (r.start + r.end);
        c - 0.5 * span..c + 0.5 * span
    };
    (centred(xs), centred(ys))
}

/// The time axis shared by every panel: the span of all finite abscissae.
fn time_range(panels: &[Panel]) -> Range<f64> {
    let all = panels
        .iter()
        .flat_map(|p| &p.series)
        .flat_map(|s| s.points.iter().copied());
    ranges(all, 0.0).0
}

/// Decades covering the positive finite ordinates of `panel` and the
/// levels, so every bound drawn is inside the panel; 1e-12..1 when there
/// is nothing positive.
fn log_range(panel: &Panel, levels: &[Level]) -> Range<f64> {
    let values = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(levels.iter().map(|l| l.value))
        .filter(|v| v.is_finite() && *v > 0.0);
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo > hi {
        return 1e-12..1.0;
    }
    let (lo, hi) = (lo.log10().floor(), hi.log10().ceil());
    let hi = if hi <= lo { lo + 1.0 } else { hi };
    10f64.powf(lo)..10f64.powf(hi)
}

/// Axis ranges covering the finite points, padded by 5% (abscissa by
/// `x_pad`: none for a time axis); a sane default
/// when there are none, and a unit-wide window around a constant.
fn ranges(points: impl Iterator<Item = (f64, f64)>, x_pad: f64) -> (Range<f64>, Range<f64>) {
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
