//! The distribution figure of a random sweep's measurement: a histogram (left) and the empirical
//! cumulative distribution (right) of the values, with marked values (e.g. the 2 % and 98 %
//! quantiles) as vertical lines on both.

use crate::figures::{color, finite_range, padded, DrawResult, FONT};
use crate::{font, Error, ImageFormat, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A histogram and cumulative-distribution figure.
#[derive(Debug, Clone)]
pub struct DistributionFigure<'a> {
    /// Title (above both panels).
    pub title: String,
    /// The quantity, with unit (the x axis of both panels).
    pub x_label: String,
    /// The values (non-finite ones are left out).
    pub values: &'a [f64],
    /// Marked values: (legend label, x), drawn as vertical lines.
    pub marks: Vec<(String, f64)>,
    /// Histogram bins (0: the square root of the count, between 5 and 50).
    pub bins: usize,
    /// Image size, pixels.
    pub size: (u32, u32),
}

/// The bin counts of `x` (finite, sorted) over `bins` equal bins on [lo, hi].
fn histogram(x: &[f64], lo: f64, hi: f64, bins: usize) -> Vec<usize> {
    let mut counts = vec![0usize; bins];
    let w = (hi - lo) / bins as f64;
    for v in x {
        let k = if w > 0.0 {
            (((v - lo) / w) as usize).min(bins - 1)
        } else {
            0
        };
        counts[k] += 1;
    }
    counts
}

fn draw_distribution<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &DistributionFigure,
    x: &[f64],
) -> DrawResult {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let e2s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let root = root
        .titled(&fig.title, (FONT, 22))
        .map_err(|e| e.to_string())?;
    let (left, right) = root.split_horizontally(fig.size.0 / 2);
    let (lo, hi) = finite_range(x.iter()).ok_or("no finite values")?;
    let (xlo, xhi) = padded((lo, hi));
    let bins = match fig.bins {
        0 => ((x.len() as f64).sqrt().ceil() as usize).clamp(5, 50),
        b => b,
    };
    let (blo, bhi) = if hi > lo { (lo, hi) } else { (xlo, xhi) };
    let counts = histogram(x, blo, bhi, bins);
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
    let width = (bhi - blo) / bins as f64;
    let mark_style = |i: usize| color(i + 1).stroke_width(2);

    let mut h = ChartBuilder::on(&left)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(xlo..xhi, 0.0..top)
        .map_err(|e| e.to_string())?;
    h.configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc("runs")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(|e| e.to_string())?;
    h.draw_series(counts.iter().enumerate().map(|(k, &c)| {
        let a = blo + width * k as f64;
        Rectangle::new(
            [(a, 0.0), (a + width, c as f64)],
            color(0).mix(0.6).filled(),
        )
    }))
    .map_err(|e| e.to_string())?;
    for (i, (_, m)) in fig.marks.iter().enumerate() {
        h.draw_series(LineSeries::new([(*m, 0.0), (*m, top)], mark_style(i)))
            .map_err(e2s)?;
    }

    let mut c = ChartBuilder::on(&right)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(xlo..xhi, 0.0..1.0)
        .map_err(|e| e.to_string())?;
    c.configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc("cumulative probability")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(|e| e.to_string())?;
    // the empirical CDF as a step line: F = k/n just after the k-th smallest value
    let n = x.len() as f64;
    let mut pts = vec![(xlo, 0.0)];
    for (k, v) in x.iter().enumerate() {
        pts.push((*v, k as f64 / n));
        pts.push((*v, (k + 1) as f64 / n));
    }
    pts.push((xhi, 1.0));
    c.draw_series(LineSeries::new(pts, color(0).stroke_width(2)))
        .map_err(e2s)?
        .label("empirical CDF")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color(0).stroke_width(2)));
    for (i, (label, m)) in fig.marks.iter().enumerate() {
        c.draw_series(LineSeries::new([(*m, 0.0), (*m, 1.0)], mark_style(i)))
            .map_err(e2s)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], mark_style(i)));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Draw a distribution figure to `path` (.png or .svg), atomically.
pub fn distribution(path: &Path, fig: &DistributionFigure) -> Result<()> {
    let mut x: Vec<f64> = fig
        .values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if x.is_empty() {
        return Err(Error::BadData {
            figure: fig.title.clone(),
            message: "no finite values".into(),
        });
    }
    x.sort_by(f64::total_cmp);
    crate::figures::render!(path, fig.size, draw_distribution(fig, &x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_hold_every_value() {
        let x = [0.0, 0.1, 0.5, 0.9, 1.0];
        assert_eq!(histogram(&x, 0.0, 1.0, 2), [2, 3]);
        assert_eq!(histogram(&[2.0, 2.0], 2.0, 2.0, 3), [2, 0, 0]);
    }

    #[test]
    fn svg_has_title_and_marks() {
        let d = std::env::temp_dir().join(format!("emt-plot-dist-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("dist.svg");
        let values: Vec<f64> = (0..200).map(|k| (k as f64 * 0.37).sin()).collect();
        let fig = DistributionFigure {
            title: "vmax distribution".into(),
            x_label: "vmax".into(),
            values: &values,
            marks: vec![
                ("2 % quantile".into(), -0.99),
                ("98 % quantile".into(), 0.99),
            ],
            bins: 0,
            size: (1000, 450),
        };
        distribution(&p, &fig).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.contains("vmax distribution") && svg.contains("98 % quantile"));
        assert!(distribution(
            &p,
            &DistributionFigure {
                values: &[f64::NAN],
                ..fig
            }
        )
        .is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
