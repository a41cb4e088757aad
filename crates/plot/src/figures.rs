//! The figure functions: each takes borrowed data and writes one PNG or SVG file.

use crate::{font, Error, ImageFormat, Result};
use emt_analysis::ThdResult;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Line colours (matplotlib's "tab10" order), used per trace in order.
const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
const WINDOW_RED: RGBColor = RGBColor(220, 20, 20);
pub(crate) const FONT: &str = "sans-serif";

pub(crate) fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

pub(crate) type DrawResult = std::result::Result<(), String>;

fn e2s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Open `path` as PNG or SVG with `size` (pixels) and run `draw` on each backend type. The figure is
/// drawn into a temporary file beside `path` and renamed into place when complete
/// (`emt_analysis::atomic`): a failed draw or write leaves the previous figure, never half a file.
macro_rules! render {
    ($path:expr, $size:expr, $draw:ident ( $($arg:expr),* )) => {{
        font::ensure();
        let path: &Path = $path;
        let wrap = |message: String| Error::Draw { path: path.to_path_buf(), message };
        let format = ImageFormat::from_path(path)?;
        let tmp = emt_analysis::atomic::temp_path(path);
        let drawn = (|| -> std::result::Result<(), String> {
            match format {
                ImageFormat::Png => {
                    let root = BitMapBackend::new(&tmp, $size).into_drawing_area();
                    $draw(&root, $($arg),*)?;
                    root.present().map_err(|e| e.to_string())?;
                }
                ImageFormat::Svg => {
                    let root = SVGBackend::new(&tmp, $size).into_drawing_area();
                    $draw(&root, $($arg),*)?;
                    root.present().map_err(|e| e.to_string())?;
                }
            }
            Ok(())
        })();
        match drawn {
            Ok(()) => emt_analysis::atomic::commit(&tmp, path).map_err(|e| wrap(e.to_string())),
            Err(m) => {
                let _ = std::fs::remove_file(&tmp);
                Err(wrap(m))
            }
        }
    }};
}
pub(crate) use render;

/// Reduce a long trace to at most about `4 * cols` points, keeping each column's min and max,
/// so that a million-sample waveform draws quickly and still shows its envelope.
fn decimate(time: &[f64], values: &[f64], cols: usize) -> Vec<(f64, f64)> {
    let n = time.len().min(values.len());
    if n <= 4 * cols || n < 2 {
        return (0..n)
            .filter(|&k| values[k].is_finite())
            .map(|k| (time[k], values[k]))
            .collect();
    }
    let (t0, t1) = (time[0], time[n - 1]);
    let mut out = Vec::with_capacity(4 * cols);
    let mut k = 0;
    for c in 0..cols {
        let end_t = t0 + (t1 - t0) * (c + 1) as f64 / cols as f64;
        let start = k;
        let (mut imin, mut imax) = (usize::MAX, usize::MAX);
        while k < n && (time[k] <= end_t || c + 1 == cols) {
            if values[k].is_finite() {
                if imin == usize::MAX || values[k] < values[imin] {
                    imin = k;
                }
                if imax == usize::MAX || values[k] > values[imax] {
                    imax = k;
                }
            }
            k += 1;
        }
        if k == start || imin == usize::MAX {
            continue;
        }
        let (a, b) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((time[a], values[a]));
        if b != a {
            out.push((time[b], values[b]));
        }
    }
    out
}

/// Smallest and largest value of magnitude at most [`AXIS_MAX`] (NaN and infinities skipped).
pub(crate) fn finite_range<'a>(it: impl IntoIterator<Item = &'a f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in it {
        // beyond +-AXIS_MAX a range's width or padding would overflow (plotters then never ends
        // laying out ticks): such values are left out of the axis and drawn clipped
        if v.abs() <= AXIS_MAX {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Largest magnitude that sets an axis range (see [`finite_range`]).
const AXIS_MAX: f64 = 1e300;

/// Pad a data range by 5 % each side (or +-1 / +-5 % for a flat line).
pub(crate) fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    if hi > lo {
        let p = 0.05 * (hi - lo);
        (lo - p, hi + p)
    } else {
        let p = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo - p, hi + p)
    }
}

/// Four significant digits, as powergui prints the fundamental.
fn sig4(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    // Round to 4 significant digits first, so that 0.99999 prints as 1.000, not 1.0000.
    let r: f64 = format!("{x:.3e}").parse().unwrap_or(x);
    let digits = (3 - r.abs().log10().floor() as i32).max(0) as usize;
    format!("{r:.digits$}")
}

/// One trace of a waveform panel.
#[derive(Debug, Clone, Copy)]
pub struct Trace<'a> {
    /// Legend label (empty: no legend entry).
    pub label: &'a str,
    /// Samples, one per time point of the figure.
    pub values: &'a [f64],
}

/// One panel of stacked waveforms.
#[derive(Debug, Clone)]
pub struct Panel<'a> {
    /// Y-axis label with unit, e.g. `Va (pu)`.
    pub y_label: String,
    /// The traces drawn in this panel.
    pub traces: Vec<Trace<'a>>,
}

/// Waveforms in stacked panels sharing one time axis (as the thesis's Figs 5.11, 5.13, 5.15, 5.17).
#[derive(Debug, Clone)]
pub struct WaveformFigure<'a> {
    /// Title above the panels (may be empty).
    pub title: String,
    /// Time axis, s.
    pub time: &'a [f64],
    /// The panels, top to bottom.
    pub panels: Vec<Panel<'a>>,
    /// Image size, pixels (width, height).
    pub size: (u32, u32),
}

fn draw_waveforms<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &WaveformFigure,
) -> DrawResult {
    root.fill(&WHITE).map_err(e2s)?;
    let area = if fig.title.is_empty() {
        root.clone()
    } else {
        root.titled(&fig.title, (FONT, 22)).map_err(e2s)?
    };
    let n = fig.panels.len();
    let (t0, t1) = (fig.time[0], fig.time[fig.time.len() - 1]);
    let cols = fig.size.0 as usize;
    // Give the bottom panel extra room for the time axis description.
    let h = area.dim_in_pixel().1 as i32;
    let bottom_extra = 30;
    let each = (h - bottom_extra) / n as i32;
    let mut rest = area;
    for (i, p) in fig.panels.iter().enumerate() {
        let (this, next) = if i + 1 < n {
            rest.split_vertically(each)
        } else {
            (rest.clone(), rest.clone().shrink((0, 0), (0, 0)))
        };
        rest = next;
        let range =
            finite_range(p.traces.iter().flat_map(|t| t.values.iter())).unwrap_or((-1.0, 1.0));
        let (ylo, yhi) = padded(range);
        let last = i + 1 == n;
        let mut chart = ChartBuilder::on(&this)
            .margin_left(10)
            .margin_right(20)
            .margin_top(8)
            .x_label_area_size(if last { 50 } else { 22 })
            .y_label_area_size(75)
            .build_cartesian_2d(t0..t1, ylo..yhi)
            .map_err(e2s)?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(p.y_label.as_str())
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .light_line_style(WHITE.mix(0.0));
        if last {
            mesh.x_desc("Time (s)");
        }
        mesh.draw().map_err(e2s)?;
        let mut any_label = false;
        for (j, tr) in p.traces.iter().enumerate() {
            let c = color(j + i * usize::from(p.traces.len() == 1));
            let s = chart
                .draw_series(LineSeries::new(
                    decimate(fig.time, tr.values, cols),
                    c.stroke_width(1),
                ))
                .map_err(e2s)?;
            if !tr.label.is_empty() {
                any_label = true;
                s.label(tr.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
        }
        if any_label && p.traces.len() > 1 {
            chart
                .configure_series_labels()
                .label_font((FONT, 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(e2s)?;
        }
    }
    Ok(())
}

fn check_waveforms(fig: &WaveformFigure) -> Result<()> {
    let bad = |m: String| {
        Err(Error::BadData {
            figure: fig.title.clone(),
            message: m,
        })
    };
    if fig.time.len() < 2 {
        return bad("fewer than two time points".into());
    }
    if fig.panels.is_empty() {
        return bad("no panels".into());
    }
    for p in &fig.panels {
        for t in &p.traces {
            if t.values.len() != fig.time.len() {
                return bad(format!(
                    "trace `{}` has {} samples for {} times",
                    t.label,
                    t.values.len(),
                    fig.time.len()
                ));
            }
        }
    }
    Ok(())
}

/// Draw stacked waveform panels to `path` (.png or .svg).
pub fn waveforms(path: &Path, fig: &WaveformFigure) -> Result<()> {
    check_waveforms(fig)?;
    render!(path, fig.size, draw_waveforms(fig))
}

/// Three phases in three stacked panels (labels like `"Va (pu)"`), 900 x 700 pixels.
pub fn three_phase(
    path: &Path,
    title: &str,
    time: &[f64],
    phases: [(&str, &[f64]); 3],
) -> Result<()> {
    let fig = WaveformFigure {
        title: title.to_string(),
        time,
        panels: phases
            .iter()
            .map(|(label, values)| Panel {
                y_label: label.to_string(),
                traces: vec![Trace { label: "", values }],
            })
            .collect(),
        size: (900, 700),
    };
    waveforms(path, &fig)
}

/// The powergui FFT figure (as the thesis's Fig 5.12): the signal with the analysed window in red
/// on a small panel, and the spectrum as bars in % of the fundamental against harmonic order,
/// titled "Fundamental (50 Hz) = X, THD = Y %". The fundamental's bar is clipped at the top, as
/// powergui's axis is scaled to the harmonics.
#[derive(Debug, Clone)]
pub struct SpectrumFigure<'a> {
    /// Time axis of the whole signal, s.
    pub time: &'a [f64],
    /// The whole signal.
    pub values: &'a [f64],
    /// Y label of the signal panel, e.g. `Va (pu)`.
    pub signal_label: String,
    /// The analysis result (window and spectrum).
    pub result: &'a ThdResult,
    /// Fundamental frequency of the analysis, Hz.
    pub f0: f64,
    /// Highest harmonic order shown on the bar chart.
    pub max_order: usize,
    /// Image size, pixels.
    pub size: (u32, u32),
}

fn draw_spectrum<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &SpectrumFigure,
) -> DrawResult {
    root.fill(&WHITE).map_err(e2s)?;
    let r = fig.result;
    let h = root.dim_in_pixel().1 as i32;
    let (top, bottom) = root.split_vertically(h * 38 / 100);
    let (t0, t1) = (fig.time[0], fig.time[fig.time.len() - 1]);
    let cycles = ((r.window_end - r.window_start) * fig.f0).round();
    let caption = format!(
        "Selected signal: {:.2} cycles. FFT window (in red): {} cycles",
        (t1 - t0) * fig.f0,
        cycles as u64
    );
    let (ylo, yhi) = padded(finite_range(fig.values.iter()).unwrap_or((-1.0, 1.0)));
    let mut chart = ChartBuilder::on(&top)
        .caption(caption, (FONT, 18))
        .margin_left(10)
        .margin_right(20)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(t0..t1, ylo..yhi)
        .map_err(e2s)?;
    chart
        .configure_mesh()
        .x_desc("Time (s)")
        .y_desc(fig.signal_label.as_str())
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e2s)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(r.window_start, ylo), (r.window_end, yhi)],
            WINDOW_RED.mix(0.12).filled(),
        )))
        .map_err(e2s)?;
    let cols = fig.size.0 as usize;
    chart
        .draw_series(LineSeries::new(
            decimate(fig.time, fig.values, cols),
            color(0),
        ))
        .map_err(e2s)?;
    let k0 = fig.time.partition_point(|&t| t < r.window_start);
    let k1 = fig.time.partition_point(|&t| t <= r.window_end);
    if k1 > k0 + 1 {
        chart
            .draw_series(LineSeries::new(
                decimate(&fig.time[k0..k1], &fig.values[k0..k1], cols),
                WINDOW_RED.stroke_width(1),
            ))
            .map_err(e2s)?;
    }

    // The bar chart.
    let fund = r.fundamental;
    let title = format!(
        "Fundamental ({} Hz) = {}, THD = {:.2} %",
        fig.f0,
        sig4(fund),
        r.thd_percent
    );
    let max_order = fig.max_order.max(1) as f64;
    let bins: Vec<(f64, f64)> = r
        .spectrum
        .iter()
        .map(|b| {
            (
                b.frequency_hz / fig.f0,
                if fund > 0.0 {
                    100.0 * b.magnitude.abs() / fund
                } else {
                    0.0
                },
            )
        })
        .filter(|(o, _)| *o <= max_order + 1e-9)
        .collect();
    let ymax = bins
        .iter()
        .filter(|(o, _)| (o - 1.0).abs() > 1e-9)
        .map(|b| b.1)
        .fold(0.0f64, f64::max)
        .max(0.1)
        * 1.2;
    let mut chart = ChartBuilder::on(&bottom)
        .caption(title, (FONT, 20))
        .margin_left(10)
        .margin_right(20)
        .margin_top(5)
        .margin_bottom(8)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d(-0.5..max_order + 0.5, 0.0..ymax)
        .map_err(e2s)?;
    chart
        .configure_mesh()
        .x_desc("Harmonic order")
        .y_desc("Mag (% of Fundamental)")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .light_line_style(WHITE.mix(0.0))
        .x_labels((max_order as usize + 1).min(26))
        .x_label_formatter(&|x| format!("{}", x.round() as i64))
        .draw()
        .map_err(e2s)?;
    let spacing = 1.0 / cycles.max(1.0);
    let half = (0.4 * spacing).max(0.02);
    chart
        .draw_series(bins.iter().filter(|b| b.1 > 0.0).map(|&(o, p)| {
            // Integer harmonics as wide bars, interharmonic bins as thin ones.
            let hw = if (o - o.round()).abs() < 1e-9 {
                0.3
            } else {
                half
            };
            Rectangle::new([(o - hw, 0.0), (o + hw, p.min(ymax))], color(0).filled())
        }))
        .map_err(e2s)?;
    Ok(())
}

/// Draw the FFT figure to `path` (.png or .svg).
pub fn spectrum(path: &Path, fig: &SpectrumFigure) -> Result<()> {
    if fig.time.len() < 2 || fig.time.len() != fig.values.len() {
        return Err(Error::BadData {
            figure: "spectrum".into(),
            message: format!("{} times and {} values", fig.time.len(), fig.values.len()),
        });
    }
    if fig.f0.is_nan() || fig.f0 <= 0.0 || fig.result.spectrum.is_empty() {
        return Err(Error::BadData {
            figure: "spectrum".into(),
            message: "no spectrum or f0 <= 0".into(),
        });
    }
    render!(path, fig.size, draw_spectrum(fig))
}

/// The frequency axis of a Bode plot: what the curves' `freq` values are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FreqUnit {
    /// Angular frequency, rad/s (control-loop plots).
    RadPerSec,
    /// Frequency, Hz (network scans).
    Hz,
}

impl FreqUnit {
    fn axis_label(self) -> &'static str {
        match self {
            FreqUnit::RadPerSec => "Frequency (rad/s)",
            FreqUnit::Hz => "Frequency (Hz)",
        }
    }
}

/// One curve of a Bode plot.
#[derive(Debug, Clone, Copy)]
pub struct BodeCurve<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Frequencies in the plot's [`FreqUnit`] (> 0, increasing).
    pub freq: &'a [f64],
    /// Magnitude, dB.
    pub mag_db: &'a [f64],
    /// Phase, degrees.
    pub phase_deg: &'a [f64],
}

fn draw_bode<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    unit: FreqUnit,
    curves: &[BodeCurve],
) -> DrawResult {
    root.fill(&WHITE).map_err(e2s)?;
    let area = if title.is_empty() {
        root.clone()
    } else {
        root.titled(title, (FONT, 22)).map_err(e2s)?
    };
    let (wlo, whi) =
        finite_range(curves.iter().flat_map(|c| c.freq.iter())).ok_or("no frequencies")?;
    let h = area.dim_in_pixel().1 as i32;
    let (top, bottom) = area.split_vertically(h / 2);
    for (panel, part) in [(0, top), (1, bottom)] {
        fn data<'a>(panel: i32, c: &BodeCurve<'a>) -> &'a [f64] {
            if panel == 0 {
                c.mag_db
            } else {
                c.phase_deg
            }
        }
        let (lo, hi) = padded(
            finite_range(curves.iter().flat_map(|c| data(panel, c).iter())).unwrap_or((-1.0, 1.0)),
        );
        let mut chart = ChartBuilder::on(&part)
            .margin_left(10)
            .margin_right(20)
            .margin_top(8)
            .x_label_area_size(if panel == 1 { 50 } else { 25 })
            .y_label_area_size(75)
            .build_cartesian_2d((wlo..whi).log_scale(), lo..hi)
            .map_err(e2s)?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(if panel == 0 {
            "Magnitude (dB)"
        } else {
            "Phase (deg)"
        })
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .x_label_formatter(&|w| format!("{w:.0e}"));
        if panel == 1 {
            mesh.x_desc(unit.axis_label());
        }
        mesh.draw().map_err(e2s)?;
        for (i, c) in curves.iter().enumerate() {
            let col = color(i);
            let pts = c
                .freq
                .iter()
                .zip(data(panel, c))
                .filter(|(w, v)| **w > 0.0 && v.is_finite())
                .map(|(w, v)| (*w, *v));
            let s = chart
                .draw_series(LineSeries::new(pts, col.stroke_width(2)))
                .map_err(e2s)?;
            if panel == 0 && !c.label.is_empty() {
                s.label(c.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
            }
        }
        if panel == 0 && curves.iter().any(|c| !c.label.is_empty()) {
            chart
                .configure_series_labels()
                .label_font((FONT, 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(e2s)?;
        }
    }
    Ok(())
}

/// Draw a Bode plot (magnitude dB over phase deg, log frequency axis in rad/s), 900 x 700 pixels.
pub fn bode(path: &Path, title: &str, unit: FreqUnit, curves: &[BodeCurve]) -> Result<()> {
    let bad = |m: String| {
        Err(Error::BadData {
            figure: title.to_string(),
            message: m,
        })
    };
    if curves.is_empty() {
        return bad("no curves".into());
    }
    for c in curves {
        if c.freq.len() < 2 || c.mag_db.len() != c.freq.len() || c.phase_deg.len() != c.freq.len() {
            return bad(format!(
                "curve `{}`: {} frequencies, {} magnitudes, {} phases",
                c.label,
                c.freq.len(),
                c.mag_db.len(),
                c.phase_deg.len()
            ));
        }
        if c.freq.iter().any(|w| w.is_nan() || *w <= 0.0) {
            return bad(format!("curve `{}`: frequencies must be positive", c.label));
        }
    }
    render!(path, (900, 700), draw_bode(title, unit, curves))
}

/// One series of an x-y figure.
#[derive(Debug, Clone, Copy)]
pub struct XySeries<'a> {
    /// Legend label (empty: none).
    pub label: &'a str,
    /// X values.
    pub x: &'a [f64],
    /// Y values.
    pub y: &'a [f64],
}

/// An x-y figure (parameter sweeps): lines with point markers.
#[derive(Debug, Clone)]
pub struct XyFigure<'a> {
    /// Title.
    pub title: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// Y-axis label with unit.
    pub y_label: String,
    /// The series.
    pub series: Vec<XySeries<'a>>,
    /// Logarithmic x axis (x must be > 0).
    pub log_x: bool,
    /// Image size, pixels.
    pub size: (u32, u32),
}

fn draw_xy<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &XyFigure) -> DrawResult {
    root.fill(&WHITE).map_err(e2s)?;
    let (xlo, xhi) =
        finite_range(fig.series.iter().flat_map(|s| s.x.iter())).ok_or("no x values")?;
    let (ylo, yhi) =
        padded(finite_range(fig.series.iter().flat_map(|s| s.y.iter())).ok_or("no y values")?);
    let (xlo, xhi) = if fig.log_x {
        (xlo, if xhi > xlo { xhi } else { xlo * 10.0 })
    } else {
        padded((xlo, xhi))
    };
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(fig.x_label.as_str())
                .y_desc(fig.y_label.as_str())
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 16))
                .draw()
                .map_err(e2s)?;
            for (i, s) in fig.series.iter().enumerate() {
                let c = color(i);
                let pts: Vec<(f64, f64)> = s
                    .x
                    .iter()
                    .zip(s.y)
                    .filter(|(x, y)| x.is_finite() && y.is_finite() && (!fig.log_x || **x > 0.0))
                    .map(|(x, y)| (*x, *y))
                    .collect();
                let ser = chart
                    .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                    .map_err(e2s)?;
                if !s.label.is_empty() {
                    ser.label(s.label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                }
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(e2s)?;
            }
            if fig.series.iter().any(|s| !s.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .label_font((FONT, 14))
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .draw()
                    .map_err(e2s)?;
            }
        }};
    }
    let mut b = ChartBuilder::on(root);
    b.caption(&fig.title, (FONT, 22))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80);
    if fig.log_x {
        body!(b
            .build_cartesian_2d((xlo..xhi).log_scale(), ylo..yhi)
            .map_err(e2s)?);
    } else {
        body!(b.build_cartesian_2d(xlo..xhi, ylo..yhi).map_err(e2s)?);
    }
    Ok(())
}

/// Draw an x-y figure to `path` (.png or .svg).
pub fn xy(path: &Path, fig: &XyFigure) -> Result<()> {
    let bad = |m: String| {
        Err(Error::BadData {
            figure: fig.title.clone(),
            message: m,
        })
    };
    if fig.series.is_empty() {
        return bad("no series".into());
    }
    for s in &fig.series {
        if s.x.len() != s.y.len() || s.x.is_empty() {
            return bad(format!(
                "series `{}`: {} x and {} y values",
                s.label,
                s.x.len(),
                s.y.len()
            ));
        }
    }
    render!(path, fig.size, draw_xy(fig))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("emt-plot-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    /// Decode an RGB(A) PNG: (width, height, gray levels 0..=255 per pixel).
    fn gray(path: &Path) -> (usize, usize, Vec<u8>) {
        let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let ch = info.color_type.samples();
        let px = buf[..info.buffer_size()]
            .chunks(ch)
            .map(|p| ((p[0] as u32 + p[1 % ch] as u32 + p[2 % ch] as u32) / 3) as u8)
            .collect();
        (info.width as usize, info.height as usize, px)
    }

    /// Dark pixels (gray < 100) in the rectangle x0..x1, y0..y1.
    fn dark(img: &(usize, usize, Vec<u8>), x0: usize, x1: usize, y0: usize, y1: usize) -> usize {
        let (w, _, px) = img;
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| px[y * w + x]))
            .filter(|&g| g < 100)
            .count()
    }

    fn three_phase_data() -> (Vec<f64>, [Vec<f64>; 3]) {
        let time: Vec<f64> = (0..5000).map(|k| k as f64 * 2e-4).collect();
        let ph = |s: f64| {
            time.iter()
                .map(|t| (2.0 * std::f64::consts::PI * 50.0 * t - s).sin())
                .collect::<Vec<f64>>()
        };
        let v = [ph(0.0), ph(2.094), ph(4.189)];
        (time, v)
    }

    #[test]
    fn three_phase_png_has_text_and_curves() {
        let (time, v) = three_phase_data();
        let p = tmp("tp.png");
        three_phase(
            &p,
            "Load voltage",
            &time,
            [("Va (pu)", &v[0]), ("Vb (pu)", &v[1]), ("Vc (pu)", &v[2])],
        )
        .unwrap();
        let img = gray(&p);
        assert_eq!((img.0, img.1), (900, 700));
        // The title band (top 26 px, centre) holds the rendered title text and nothing else.
        let title = dark(&img, 350, 550, 0, 26);
        assert!(
            title > 40,
            "title band has {title} dark pixels: no text rendered"
        );
        // The y-label band (left 30 px) holds the rotated axis descriptions.
        let ylab = dark(&img, 0, 30, 30, 700);
        assert!(ylab > 60, "y-label band has {ylab} dark pixels");
        // Not blank: curves and axes.
        let total = img.2.iter().filter(|&&g| g < 200).count();
        assert!(total > 5000, "only {total} non-white pixels");
        let svg = tmp("tp.svg");
        three_phase(
            &svg,
            "Load voltage",
            &time,
            [("Va (pu)", &v[0]), ("Vb (pu)", &v[1]), ("Vc (pu)", &v[2])],
        )
        .unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("Vb (pu)") && text.contains("Time (s)"));
    }

    #[test]
    fn spectrum_png_has_title_and_bars() {
        let (time, v) = three_phase_data();
        let x: Vec<f64> = time
            .iter()
            .zip(&v[0])
            .map(|(t, a)| a + 0.1 * (2.0 * std::f64::consts::PI * 250.0 * t).sin())
            .collect();
        let cfg = emt_analysis::ThdConfig {
            start: 0.2,
            cycles: 10,
            ..Default::default()
        };
        let r = emt_analysis::analyse(&time, &x, &cfg).unwrap();
        let p = tmp("sp.png");
        let fig = SpectrumFigure {
            time: &time,
            values: &x,
            signal_label: "Va (pu)".into(),
            result: &r,
            f0: 50.0,
            max_order: 10,
            size: (900, 700),
        };
        spectrum(&p, &fig).unwrap();
        let img = gray(&p);
        let caption = dark(&img, 250, 650, 0, 24);
        assert!(caption > 40, "caption band has {caption} dark pixels");
        // The bar title sits just below the top panel (38 % of 700 px = 266 px).
        let bar_title = dark(&img, 250, 650, 266, 292);
        assert!(
            bar_title > 40,
            "bar-chart title band has {bar_title} dark pixels"
        );
        let svg = tmp("sp.svg");
        spectrum(&svg, &fig).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.contains("Fundamental (50 Hz) = 1.000, THD = 10.00 %"),
            "title missing"
        );
    }

    #[test]
    fn bode_and_xy_render() {
        let w: Vec<f64> = (0..200)
            .map(|k| 10f64.powf(1.0 + 4.0 * k as f64 / 199.0))
            .collect();
        let mag: Vec<f64> = w
            .iter()
            .map(|w| -10.0 * (1.0 + (w / 1e3).powi(2)).log10())
            .collect();
        let ph: Vec<f64> = w.iter().map(|w| -(w / 1e3).atan().to_degrees()).collect();
        let p = tmp("bode.png");
        let c = BodeCurve {
            label: "G(s)",
            freq: &w,
            mag_db: &mag,
            phase_deg: &ph,
        };
        bode(
            &p,
            "Loop",
            FreqUnit::RadPerSec,
            &[c, BodeCurve { label: "T(s)", ..c }],
        )
        .unwrap();
        let img = gray(&p);
        assert!(dark(&img, 350, 550, 0, 26) > 40);
        let p = tmp("xy.svg");
        let xs = [1.0, 2.0, 3.0];
        let fig = XyFigure {
            title: "Sweep".into(),
            x_label: "R (ohm)".into(),
            y_label: "THD (%)".into(),
            series: vec![XySeries {
                label: "case 1",
                x: &xs,
                y: &xs,
            }],
            log_x: false,
            size: (800, 500),
        };
        xy(&p, &fig).unwrap();
        assert!(std::fs::read_to_string(&p).unwrap().contains("THD (%)"));
        assert!(matches!(
            xy(&tmp("a.jpg"), &fig),
            Err(Error::UnknownFormat { .. })
        ));
        assert!(matches!(
            bode(&tmp("b.png"), "x", FreqUnit::Hz, &[]),
            Err(Error::BadData { .. })
        ));
    }

    #[test]
    fn decimation_keeps_extremes() {
        let time: Vec<f64> = (0..100_000).map(|k| k as f64 * 1e-5).collect();
        let v: Vec<f64> = time
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * 50.0 * t).sin())
            .collect();
        let d = decimate(&time, &v, 500);
        assert!(d.len() <= 1000);
        let hi = d.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let lo = d.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert!(hi > 0.9999 && lo < -0.9999);
        assert!(d.windows(2).all(|w| w[1].0 >= w[0].0));
    }

    #[test]
    fn four_significant_digits() {
        assert_eq!(sig4(0.93512), "0.9351");
        assert_eq!(sig4(8980.4), "8980");
        assert_eq!(sig4(12.3456), "12.35");
        assert_eq!(sig4(0.999_999), "1.000");
    }
}

mod curve;
pub use curve::{curve, heatmap, CurveFigure, HeatmapFigure};
