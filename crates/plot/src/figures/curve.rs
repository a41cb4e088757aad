//! Figures of events against a tolerance curve (ITIC) and of a metric over a two-parameter grid
//! (heat map).

use super::{color, e2s, DrawResult, FONT};
use crate::{font, Error, ImageFormat, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Events as points (duration, magnitude) on a log duration axis between two envelope polylines.
#[derive(Debug, Clone)]
pub struct CurveFigure<'a> {
    /// Title.
    pub title: String,
    /// Upper and lower envelopes: (duration s, value) polylines, drawn in black.
    pub envelopes: Vec<&'a [(f64, f64)]>,
    /// Point sets with their legend labels (x: duration s > 0).
    pub points: Vec<(&'a str, Vec<(f64, f64)>)>,
    /// Duration axis range, s (log).
    pub x_range: (f64, f64),
    /// Value axis range (points beyond are drawn at its edge).
    pub y_range: (f64, f64),
    /// Axis labels.
    pub x_label: String,
    /// See `x_label`.
    pub y_label: String,
    /// Image size, pixels.
    pub size: (u32, u32),
}

fn draw_curve<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &CurveFigure) -> DrawResult {
    root.fill(&WHITE).map_err(e2s)?;
    let (x0, x1) = fig.x_range;
    let (y0, y1) = fig.y_range;
    let mut chart = ChartBuilder::on(root)
        .caption(&fig.title, (FONT, 22))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
        .map_err(e2s)?;
    chart
        .configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(e2s)?;
    let clip = |(x, y): (f64, f64)| (x.clamp(x0, x1), y.clamp(y0, y1));
    for env in &fig.envelopes {
        chart
            .draw_series(LineSeries::new(
                env.iter().copied().map(clip),
                BLACK.stroke_width(2),
            ))
            .map_err(e2s)?;
    }
    for (i, (label, pts)) in fig.points.iter().enumerate() {
        let c = color(i);
        let ser = chart
            .draw_series(
                pts.iter()
                    .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0)
                    .map(|&p| Circle::new(clip(p), 5, c.filled())),
            )
            .map_err(e2s)?;
        if !label.is_empty() {
            ser.label(*label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
        }
    }
    if fig.points.iter().any(|(l, _)| !l.is_empty()) {
        chart
            .configure_series_labels()
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e2s)?;
    }
    Ok(())
}

/// Draw a [`CurveFigure`] to `path` (.png or .svg).
pub fn curve(path: &Path, fig: &CurveFigure) -> Result<()> {
    let (x0, x1) = fig.x_range;
    if !(x0 > 0.0 && x1 > x0 && fig.y_range.1 > fig.y_range.0) {
        return Err(Error::BadData {
            figure: fig.title.clone(),
            message: "the axis ranges must be increasing (and the duration positive)".into(),
        });
    }
    render!(path, fig.size, draw_curve(fig))
}

/// A metric over a grid of two parameters, as coloured cells with their values written in.
#[derive(Debug, Clone)]
pub struct HeatmapFigure<'a> {
    /// Title.
    pub title: String,
    /// The x parameter's values (columns) and label.
    pub x: &'a [f64],
    /// See `x`.
    pub x_label: String,
    /// The y parameter's values (rows) and label.
    pub y: &'a [f64],
    /// See `y`.
    pub y_label: String,
    /// `z[row][column]` (NaN: no value, drawn grey).
    pub z: &'a [Vec<f64>],
    /// What z is (the colour bar's meaning, in the caption).
    pub z_label: String,
    /// Values at or above this are drawn green, below red (a pass/fail threshold, e.g. 0 for margins);
    /// the shade grows with the distance from it.
    pub threshold: f64,
    /// Image size, pixels.
    pub size: (u32, u32),
}

fn shade(v: f64, thr: f64, span: f64) -> RGBColor {
    if !v.is_finite() {
        return RGBColor(190, 190, 190);
    }
    let s = ((v - thr).abs() / span).clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * (0.25 + 0.75 * s)) as u8;
    if v >= thr {
        RGBColor(mix(255, 26), mix(255, 150), mix(255, 65))
    } else {
        RGBColor(mix(255, 215), mix(255, 48), mix(255, 39))
    }
}

fn draw_heatmap<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &HeatmapFigure,
) -> DrawResult {
    root.fill(&WHITE).map_err(e2s)?;
    let (nx, ny) = (fig.x.len(), fig.y.len());
    let caption = format!("{} ({})", fig.title, fig.z_label);
    let mut chart = ChartBuilder::on(root)
        .caption(&caption, (FONT, 20))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
        .map_err(e2s)?;
    let xs = fig.x.to_vec();
    let ys = fig.y.to_vec();
    let fmt = |v: f64| {
        let s = format!("{v}");
        if s.len() > 7 {
            format!("{v:.3}")
        } else {
            s
        }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        // label points every half cell: the formatter names the cells' centres
        .x_labels(2 * nx + 1)
        .y_labels(2 * ny + 1)
        .x_label_formatter(&|v| {
            let i = v.floor() as usize;
            if (v - v.floor() - 0.5).abs() < 0.26 && i < xs.len() {
                fmt(xs[i])
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| {
            let i = v.floor() as usize;
            if (v - v.floor() - 0.5).abs() < 0.26 && i < ys.len() {
                fmt(ys[i])
            } else {
                String::new()
            }
        })
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(e2s)?;
    let span = fig
        .z
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .map(|v| (v - fig.threshold).abs())
        .fold(0.0, f64::max)
        .max(1e-12);
    for (r, row) in fig.z.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            let (x, y) = (c as f64, r as f64);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x, y), (x + 1.0, y + 1.0)],
                    shade(v, fig.threshold, span).filled(),
                )))
                .map_err(e2s)?;
            let text = if v.is_finite() {
                format!("{v:.3}")
            } else {
                "-".into()
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    (x + 0.3, y + 0.55),
                    (FONT, 13).into_font().color(&BLACK),
                )))
                .map_err(e2s)?;
        }
    }
    Ok(())
}

/// Draw a [`HeatmapFigure`] to `path` (.png or .svg).
pub fn heatmap(path: &Path, fig: &HeatmapFigure) -> Result<()> {
    let bad = |m: String| {
        Err(Error::BadData {
            figure: fig.title.clone(),
            message: m,
        })
    };
    if fig.x.is_empty() || fig.y.is_empty() {
        return bad("no grid".into());
    }
    if fig.z.len() != fig.y.len() || fig.z.iter().any(|r| r.len() != fig.x.len()) {
        return bad(format!(
            "z must have {} rows of {} values",
            fig.y.len(),
            fig.x.len()
        ));
    }
    render!(path, fig.size, draw_heatmap(fig))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curve_and_heatmap_render_as_svg() {
        let dir = std::env::temp_dir();
        let p = dir.join(format!("emt-plot-curve-{}.svg", std::process::id()));
        let env = [(1e-5, 1.2), (0.5, 1.2), (0.5, 1.1), (100.0, 1.1)];
        let fig = CurveFigure {
            title: "ITIC test".into(),
            envelopes: vec![&env],
            points: vec![("sv", vec![(1e-3, 1.3), (0.1, 0.5)])],
            x_range: (1e-5, 100.0),
            y_range: (0.0, 2.0),
            x_label: "duration (s)".into(),
            y_label: "pu".into(),
            size: (600, 400),
        };
        curve(&p, &fig).unwrap();
        assert!(std::fs::read_to_string(&p).unwrap().contains("ITIC test"));
        let z = vec![vec![0.1, -0.2], vec![f64::NAN, 0.3]];
        let fig = HeatmapFigure {
            title: "margin".into(),
            x: &[1.0, 2.0],
            x_label: "x".into(),
            y: &[10.0, 20.0],
            y_label: "y".into(),
            z: &z,
            z_label: "pu".into(),
            threshold: 0.0,
            size: (600, 400),
        };
        heatmap(&p, &fig).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.contains("-0.200") && svg.contains("0.300"));
        std::fs::remove_file(&p).unwrap();
        let bad = HeatmapFigure { z: &z[..1], ..fig };
        assert!(heatmap(&p, &bad).is_err());
    }
}
