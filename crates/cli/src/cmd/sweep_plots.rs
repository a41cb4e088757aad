//! The figures of `emt sweep`: for a grid sweep each value against each numeric swept parameter
//! (`sweep_<value>_<param>.png`; a DVR sweep draws THD and the voltages), for a random sweep the
//! distribution of each measurement (`dist_<value>.png`, per grid point `dist_<value>_<k>.png`:
//! histogram and cumulative distribution with the 2 % and 98 % quantiles); a DVR sweep of two
//! numeric parameters also draws the worst ITIC margin as a heat map (`sweep_itic_margin.png`).

use emt_cases::sweep::{self, Cell, Columns, Layout, Row};
use std::path::Path;

/// Most figures one sweep draws (a netlist with many measurements and parameters).
const MAX_FIGURES: usize = 100;

fn file_part(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

fn warn(path: &Path, e: emt_plot::Error) {
    eprintln!("warning: {}: plot not written: {e}", path.display());
}

/// Draw the sweep's figures into `dir` (failures are warnings: the tables are what counts).
pub(crate) fn plots(dir: &Path, cols: &Columns, layout: &Layout, rows: &[Row]) {
    match &layout.sampling {
        Some((_, grid)) => distributions(dir, cols, grid, rows),
        None if cols.values == sweep::METRIC_COLUMNS => {
            dvr(dir, cols, rows);
            if cols.params.len() == 2 {
                heatmap(dir, cols, rows);
            }
        }
        None => against_params(dir, cols, rows),
    }
}

/// The numeric values of column `j` against parameter `p` over the finished runs.
fn xy_of(rows: &[Row], p: usize, j: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for r in rows.iter().filter(|r| r.ok) {
        if let (Ok(v), Some(Cell::Num(m))) = (r.params[p].parse::<f64>(), r.values.get(j)) {
            x.push(v);
            y.push(*m);
        }
    }
    (x, y)
}

fn log_x(x: &[f64]) -> bool {
    x.iter().all(|&v| v > 0.0)
        && x.iter().cloned().fold(0.0, f64::max) / x.iter().cloned().fold(f64::INFINITY, f64::min)
            > 100.0
}

/// THD and voltages against each numeric swept parameter (one PNG per parameter and quantity).
fn dvr(dir: &Path, cols: &Columns, rows: &[Row]) {
    for (p, key) in cols.params.iter().enumerate() {
        let (x, thd) = xy_of(rows, p, 0);
        let (_, vl) = xy_of(rows, p, 2);
        let (_, vp) = xy_of(rows, p, 3);
        if x.len() < 2 {
            continue;
        }
        let figs = [
            (
                "thd",
                "load-voltage THD (%)",
                vec![emt_plot::XySeries {
                    label: "THD, worst phase",
                    x: &x,
                    y: &thd,
                }],
            ),
            (
                "voltage",
                "fundamental (pu)",
                vec![
                    emt_plot::XySeries {
                        label: "load voltage",
                        x: &x,
                        y: &vl,
                    },
                    emt_plot::XySeries {
                        label: "PCC voltage",
                        x: &x,
                        y: &vp,
                    },
                ],
            ),
        ];
        for (what, y_label, series) in figs {
            let path = dir.join(format!("sweep_{what}_{}.png", key.replace('.', "_")));
            let fig = emt_plot::XyFigure {
                title: format!("{y_label} against {key}"),
                x_label: key.clone(),
                y_label: y_label.to_string(),
                series,
                log_x: log_x(&x),
                size: (900, 600),
            };
            if let Err(e) = emt_plot::xy(&path, &fig) {
                warn(&path, e);
            }
        }
    }
}

/// With exactly two numeric swept parameters: the worst ITIC margin per grid point as a heat map
/// (`sweep_itic_margin.png`; x the first parameter, y the second; grey: no excursion the curve limits,
/// or a failed run).
fn heatmap(dir: &Path, cols: &Columns, rows: &[Row]) {
    let Some(col) = cols.values.iter().position(|c| c == "itic_margin_pu") else {
        return;
    };
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    let mut cells = Vec::new();
    for r in rows {
        let (Ok(x), Ok(y)) = (r.params[0].parse::<f64>(), r.params[1].parse::<f64>()) else {
            return;
        };
        for (v, list) in [(x, &mut xs), (y, &mut ys)] {
            if !list.contains(&v) {
                list.push(v);
            }
        }
        let z = match (r.ok, r.values.get(col)) {
            (true, Some(Cell::Num(m))) => *m,
            _ => f64::NAN,
        };
        cells.push((x, y, z));
    }
    if xs.is_empty() {
        return;
    }
    let mut z = vec![vec![f64::NAN; xs.len()]; ys.len()];
    for (x, y, v) in cells {
        let (Some(i), Some(j)) = (
            ys.iter().position(|&a| a == y),
            xs.iter().position(|&a| a == x),
        ) else {
            continue;
        };
        z[i][j] = v;
    }
    let path = dir.join("sweep_itic_margin.png");
    let fig = emt_plot::HeatmapFigure {
        title: "worst ITIC margin".into(),
        x: &xs,
        x_label: cols.params[0].clone(),
        y: &ys,
        y_label: cols.params[1].clone(),
        z: &z,
        z_label: "pu, load voltage; grey: no excursion the curve limits".into(),
        threshold: 0.0,
        size: (900, 700),
    };
    if let Err(e) = emt_plot::heatmap(&path, &fig) {
        warn(&path, e);
    }
}

/// Each measurement against each numeric parameter (runs in table order).
fn against_params(dir: &Path, cols: &Columns, rows: &[Row]) {
    let mut drawn = 0;
    for (p, key) in cols.params.iter().enumerate() {
        for (j, name) in cols.values.iter().enumerate() {
            let (x, y) = xy_of(rows, p, j);
            if x.len() < 2 {
                continue;
            }
            if drawn == MAX_FIGURES {
                eprintln!("note: more than {MAX_FIGURES} figures: the others are not drawn");
                return;
            }
            drawn += 1;
            let path = dir.join(format!("sweep_{}_{}.png", file_part(name), file_part(key)));
            let fig = emt_plot::XyFigure {
                title: format!("{name} against {key}"),
                x_label: key.clone(),
                y_label: name.clone(),
                series: vec![emt_plot::XySeries {
                    label: "",
                    x: &x,
                    y: &y,
                }],
                log_x: log_x(&x),
                size: (900, 600),
            };
            if let Err(e) = emt_plot::xy(&path, &fig) {
                warn(&path, e);
            }
        }
    }
}

/// The distribution figure of each measurement at each grid point.
fn distributions(dir: &Path, cols: &Columns, grid: &[String], rows: &[Row]) {
    let groups = sweep::summarise(cols, grid, rows);
    let points: usize = groups
        .iter()
        .map(|g| &g.point)
        .fold(Vec::new(), |mut v, p| {
            if !v.contains(&p) {
                v.push(p);
            }
            v
        })
        .len();
    let mut seen: Vec<&Vec<(String, String)>> = Vec::new();
    for (drawn, g) in groups.iter().enumerate() {
        if drawn == MAX_FIGURES {
            eprintln!("note: more than {MAX_FIGURES} figures: the others are not drawn");
            return;
        }
        if g.values.is_empty() {
            continue;
        }
        let k = match seen.iter().position(|p| **p == g.point) {
            Some(k) => k,
            None => {
                seen.push(&g.point);
                seen.len() - 1
            }
        };
        let (name, at) = if points > 1 {
            let at: Vec<String> = g.point.iter().map(|(k, v)| format!("{k}={v}")).collect();
            (
                format!("dist_{}_{}.png", file_part(&g.column), k + 1),
                format!(" at {}", at.join(", ")),
            )
        } else {
            (format!("dist_{}.png", file_part(&g.column)), String::new())
        };
        let s = &g.summary;
        let path = dir.join(name);
        let fig = emt_plot::DistributionFigure {
            title: format!(
                "{}{at}: {} runs, mean {:.4}, sd {:.3}",
                g.column, s.n, s.mean, s.sd
            ),
            x_label: g.column.clone(),
            values: &g.values,
            marks: vec![
                (format!("2 % quantile {:.4}", s.q02), s.q02),
                (format!("98 % quantile {:.4}", s.q98), s.q98),
            ],
            bins: 0,
            size: (1200, 500),
        };
        if let Err(e) = emt_plot::distribution(&path, &fig) {
            warn(&path, e);
        }
    }
}
