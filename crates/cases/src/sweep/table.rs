//! The result table of a sweep: parameter columns, value columns (the DVR metrics or a netlist's
//! `.meas` results), `status`, `error`, `wall_time_s`; CSV and JSON text, read back exactly for
//! `--resume` and `merge`; the layout record line that tells a table's parameter columns and sampling.

use super::stats;
use crate::Error;

/// One value cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    /// A number (CSV: shortest round-trip text; JSON: a number, `null` when not finite).
    Num(f64),
    /// A flag (`true`/`false`).
    Bool(bool),
    /// No value (CSV: empty; JSON: `null`).
    Empty,
}

/// One row of a sweep table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Parameter values in column order, as given to the run.
    pub params: Vec<String>,
    /// The value columns (for a failed run, what the table holds for one).
    pub values: Vec<Cell>,
    /// Whether the run finished (`status` `ok`, else `error`).
    pub ok: bool,
    /// The error message of a failed run, or the notes of a finished one (measurements without a
    /// value); empty when there is nothing to say.
    pub error: String,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

/// The column names of a table: parameter columns, then value columns (then `status`, `error`,
/// `wall_time_s`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Columns {
    /// Parameter columns (`sample` first in a random sweep).
    pub params: Vec<String>,
    /// Value columns.
    pub values: Vec<String>,
}

/// The last three columns of every table.
pub const TAIL_COLUMNS: [&str; 3] = ["status", "error", "wall_time_s"];

impl Columns {
    /// The CSV header.
    pub fn header(&self) -> Vec<String> {
        self.params
            .iter()
            .chain(&self.values)
            .cloned()
            .chain(TAIL_COLUMNS.iter().map(|c| c.to_string()))
            .collect()
    }
}

/// Start of a table's layout line (after the `--set` record): the number of parameter columns and,
/// for a random sweep, the sampling.
pub const LAYOUT_MARK: &str = "# emt sweep layout: ";

/// How a table's columns are laid out: written as `params=P` or `params=P samples=N seed=S grid=a,b`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// Number of parameter columns.
    pub params: usize,
    /// Samples per grid point and seed, and the grid parameters' names (random sweeps).
    pub sampling: Option<(super::Sampling, Vec<String>)>,
}

impl Layout {
    /// The line's text (without the mark).
    pub fn text(&self) -> String {
        match &self.sampling {
            None => format!("params={}", self.params),
            Some((s, grid)) => format!(
                "params={} samples={} seed={} grid={}",
                self.params,
                s.samples,
                s.seed,
                grid.join(",")
            ),
        }
    }

    /// Parse [`Layout::text`].
    pub fn parse(file: &str, text: &str) -> Result<Layout, Error> {
        let bad = || Error::SweepTable {
            file: file.to_string(),
            message: format!("cannot read the layout line `{LAYOUT_MARK}{text}`"),
        };
        let mut params = None;
        let (mut samples, mut seed, mut grid) = (None, None, None);
        for item in text.split_whitespace() {
            let (k, v) = item.split_once('=').ok_or_else(bad)?;
            match k {
                "params" => params = Some(v.parse().map_err(|_| bad())?),
                "samples" => samples = Some(v.parse().map_err(|_| bad())?),
                "seed" => seed = Some(v.parse().map_err(|_| bad())?),
                "grid" => {
                    grid = Some(
                        v.split(',')
                            .filter(|s| !s.is_empty())
                            .map(String::from)
                            .collect(),
                    )
                }
                _ => return Err(bad()),
            }
        }
        let sampling = match (samples, seed, grid) {
            (Some(samples), Some(seed), Some(grid)) => {
                Some((super::Sampling { samples, seed }, grid))
            }
            (None, None, None) => None,
            _ => return Err(bad()),
        };
        Ok(Layout {
            params: params.ok_or_else(bad)?,
            sampling,
        })
    }
}

/// Split a table's text after its `--set` record into its layout line (if any) and the CSV.
pub fn split_layout(text: &str) -> (Option<&str>, &str) {
    match text.strip_prefix(LAYOUT_MARK) {
        Some(rest) => {
            let (line, table) = rest.split_once('\n').unwrap_or((rest, ""));
            (Some(line), table)
        }
        None => (None, text),
    }
}

fn cell_text(c: &Cell) -> String {
    match c {
        Cell::Num(v) => super::format_number(*v),
        Cell::Bool(b) => b.to_string(),
        Cell::Empty => String::new(),
    }
}

/// The CSV text of a sweep table (header, then one line per row in the order given). Numbers are written
/// in shortest round-trip form, so a table read back and written again is byte-identical.
pub fn to_csv(cols: &Columns, rows: &[Row]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    // Writing to a Vec cannot fail.
    let _ = w.write_record(cols.header());
    for r in rows {
        let mut rec: Vec<String> = r.params.clone();
        rec.extend(r.values.iter().map(cell_text));
        rec.push(if r.ok { "ok" } else { "error" }.into());
        rec.push(r.error.clone());
        rec.push(super::format_number(r.wall_time_s));
        let _ = w.write_record(&rec);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

fn num(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// A parameter value as JSON: a number when it reads as one, else the text.
fn param_json(v: &str) -> serde_json::Value {
    v.parse::<f64>()
        .ok()
        .and_then(serde_json::Number::from_f64)
        .map_or_else(
            || serde_json::Value::String(v.to_string()),
            serde_json::Value::Number,
        )
}

/// The rows as JSON objects with the same fields as the CSV columns.
fn rows_json(cols: &Columns, rows: &[Row]) -> Vec<serde_json::Value> {
    rows.iter()
        .map(|r| {
            let mut o = serde_json::Map::new();
            for (k, v) in cols.params.iter().zip(&r.params) {
                o.insert(k.clone(), param_json(v));
            }
            for (k, c) in cols.values.iter().zip(&r.values) {
                let v = match c {
                    Cell::Num(x) => num(*x),
                    Cell::Bool(b) => (*b).into(),
                    Cell::Empty => serde_json::Value::Null,
                };
                o.insert(k.clone(), v);
            }
            o.insert("status".into(), if r.ok { "ok" } else { "error" }.into());
            o.insert(
                "error".into(),
                if r.error.is_empty() {
                    serde_json::Value::Null
                } else {
                    r.error.clone().into()
                },
            );
            o.insert("wall_time_s".into(), num(r.wall_time_s));
            serde_json::Value::Object(o)
        })
        .collect()
}

/// The JSON text of a sweep table. A grid sweep: a list of objects with the same fields as the CSV
/// columns. A random sweep (`layout.sampling`): `{"samples", "seed", "quantile_definition", "rows":
/// [...], "statistics": [...]}` with, per grid point and numeric value column, the count, mean,
/// standard deviation, 2 % and 98 % quantiles, minimum and maximum ([`stats::summarise`]).
pub fn to_json(cols: &Columns, layout: &Layout, rows: &[Row]) -> String {
    let list = rows_json(cols, rows);
    let value = match &layout.sampling {
        None => serde_json::Value::Array(list),
        Some((s, grid)) => {
            let mut o = serde_json::Map::new();
            o.insert("samples".into(), s.samples.into());
            o.insert("seed".into(), s.seed.into());
            o.insert(
                "quantile_definition".into(),
                stats::QUANTILE_DEFINITION.into(),
            );
            o.insert("rows".into(), serde_json::Value::Array(list));
            let groups = stats::summarise(cols, grid, rows);
            let st: Vec<serde_json::Value> = groups
                .iter()
                .map(|g| {
                    let mut m = serde_json::Map::new();
                    let point: serde_json::Map<String, serde_json::Value> = g
                        .point
                        .iter()
                        .map(|(k, v)| (k.clone(), param_json(v)))
                        .collect();
                    m.insert("point".into(), serde_json::Value::Object(point));
                    m.insert("measurement".into(), g.column.clone().into());
                    let s = &g.summary;
                    m.insert("n".into(), s.n.into());
                    m.insert("missing".into(), s.missing.into());
                    for (k, v) in [
                        ("mean", s.mean),
                        ("sd", s.sd),
                        ("q02", s.q02),
                        ("q98", s.q98),
                        ("min", s.min),
                        ("max", s.max),
                    ] {
                        m.insert(k.into(), num(v));
                    }
                    serde_json::Value::Object(m)
                })
                .collect();
            o.insert("statistics".into(), serde_json::Value::Array(st));
            serde_json::Value::Object(o)
        }
    };
    let mut s = serde_json::to_string_pretty(&value).unwrap_or_else(|_| "[]".into());
    s.push('\n');
    s
}

fn parse_cell(text: &str) -> Option<Cell> {
    match text {
        "" => Some(Cell::Empty),
        "true" => Some(Cell::Bool(true)),
        "false" => Some(Cell::Bool(false)),
        t => t.parse().ok().map(Cell::Num),
    }
}

/// Parse a sweep table written by [`to_csv`] with `params` parameter columns (for `--resume` and
/// `merge`): its columns and rows.
pub fn from_csv(file: &str, params: usize, text: &str) -> Result<(Columns, Vec<Row>), Error> {
    let err = |m: String| Error::SweepTable {
        file: file.to_string(),
        message: m,
    };
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = r
        .headers()
        .map_err(|e| err(e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    let n = header.len();
    if n < params + TAIL_COLUMNS.len() || header[n - 3..] != TAIL_COLUMNS {
        return Err(err(format!(
            "header `{}` is not a sweep table's with {params} parameter column(s)",
            header.join(",")
        )));
    }
    let cols = Columns {
        params: header[..params].to_vec(),
        values: header[params..n - 3].to_vec(),
    };
    let nv = cols.values.len();
    let mut rows = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| err(e.to_string()))?;
        let line = i + 2;
        let f = |j: usize| rec.get(j).unwrap_or("");
        let mut values = Vec::with_capacity(nv);
        for (j, name) in header.iter().enumerate().skip(params).take(nv) {
            values.push(parse_cell(f(j)).ok_or_else(|| {
                err(format!(
                    "line {line}: `{}` in column {name} is not a number",
                    f(j)
                ))
            })?);
        }
        let ok = match f(n - 3) {
            "ok" => true,
            "error" => false,
            other => return Err(err(format!("line {line}: unknown status `{other}`"))),
        };
        let wall_time_s = f(n - 1).parse().map_err(|_| {
            err(format!(
                "line {line}: `{}` in column wall_time_s is not a number",
                f(n - 1)
            ))
        })?;
        rows.push(Row {
            params: (0..params).map(|j| f(j).to_string()).collect(),
            values,
            ok,
            error: f(n - 2).to_string(),
            wall_time_s,
        });
    }
    Ok((cols, rows))
}
