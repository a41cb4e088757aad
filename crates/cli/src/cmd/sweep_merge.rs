//! `emt sweep merge DIR`: join `DIR/shard-K-of-N.csv` into `DIR/sweep.csv`, `DIR/sweep.json` and the
//! figures. The shards must form one sweep: all of them there, the same `--set` record, layout and
//! columns, no run in two of them.

use super::sweep::{finish, report, split_record, Table};
use crate::exit::{CmdResult, Exit};
use emt_cases::sweep::{self, Columns, Layout, Row};
use std::path::{Path, PathBuf};

/// The shard files in DIR, sorted by K, all of one N.
fn shard_files(dir: &Path) -> Result<(usize, Vec<PathBuf>), Exit> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| Exit::bad_input(format!("{}: {e}", dir.display())))?;
    let mut shards: Vec<(usize, usize, PathBuf)> = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name
            .strip_prefix("shard-")
            .and_then(|r| r.strip_suffix(".csv"))
        else {
            continue;
        };
        let Some((k, n)) = rest.split_once("-of-") else {
            continue;
        };
        if let (Ok(k), Ok(n)) = (k.parse::<usize>(), n.parse::<usize>()) {
            shards.push((k, n, e.path()));
        }
    }
    let Some(&(_, n, _)) = shards.first() else {
        return Err(Exit::bad_input(format!(
            "{}: no shard-K-of-N.csv files",
            dir.display()
        )));
    };
    if shards.iter().any(|s| s.1 != n) {
        return Err(Exit::bad_input(format!(
            "{}: shard files of different N",
            dir.display()
        )));
    }
    shards.sort();
    let have: Vec<usize> = shards.iter().map(|s| s.0).collect();
    if have != (1..=n).collect::<Vec<_>>() {
        return Err(Exit::bad_input(format!(
            "{}: need shards 1..{n} of {n}, found {have:?}",
            dir.display()
        )));
    }
    Ok((n, shards.into_iter().map(|s| s.2).collect()))
}

/// One shard: its `--set` record, layout line, layout, columns and rows.
struct Shard {
    record: Option<String>,
    layout_line: Option<String>,
    layout: Layout,
    cols: Columns,
    rows: Vec<Row>,
}

fn read_shard(p: &Path) -> Result<Shard, Exit> {
    let whole =
        std::fs::read_to_string(p).map_err(|e| Exit::bad_input(format!("{}: {e}", p.display())))?;
    let file = p.display().to_string();
    let (record, text) = split_record(&whole);
    let (layout_line, text) = sweep::split_layout(text);
    let layout = match layout_line {
        Some(l) => Layout::parse(&file, l).map_err(Exit::bad_input)?,
        // a DVR grid table: the parameter columns are those before the first metric
        None => {
            let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
            let np = header
                .iter()
                .position(|h| *h == sweep::METRIC_COLUMNS[0])
                .ok_or_else(|| Exit::bad_input(format!("{file}: not a sweep table")))?;
            Layout {
                params: np,
                sampling: None,
            }
        }
    };
    let (cols, rows) = sweep::from_csv(&file, layout.params, text).map_err(Exit::bad_input)?;
    Ok(Shard {
        record: record.map(str::to_string),
        layout_line: layout_line.map(str::to_string),
        layout,
        cols,
        rows,
    })
}

/// `emt sweep merge DIR`.
pub(crate) fn merge(dir: &Path) -> CmdResult {
    let (n, files) = shard_files(dir)?;
    let mut shards: Vec<Shard> = Vec::new();
    for p in &files {
        let s = read_shard(p)?;
        if let Some(first) = shards.first() {
            if first.record != s.record {
                let show = |r: &Option<String>| match r {
                    Some(r) => format!("--set `{r}`"),
                    None => "no --set record".to_string(),
                };
                return Err(Exit::bad_input(format!(
                    "{}: computed with {}, the other shards with {}: shards of one sweep share \
                     their --set values",
                    p.display(),
                    show(&s.record),
                    show(&first.record)
                )));
            }
            if first.layout_line != s.layout_line {
                return Err(Exit::bad_input(format!(
                    "{}: layout `{}` differs from the other shards' `{}` (other --samples, --seed \
                     or parameters)",
                    p.display(),
                    s.layout_line.as_deref().unwrap_or("DVR grid"),
                    first.layout_line.as_deref().unwrap_or("DVR grid")
                )));
            }
            if first.cols != s.cols {
                return Err(Exit::bad_input(format!(
                    "{}: parameters differ from the other shards",
                    p.display()
                )));
            }
        }
        shards.push(s);
    }
    // Every run is in exactly one shard: a parameter point seen twice means a shard was copied
    // under another name (its rows would be doubled and the real shard's missing).
    let mut seen = std::collections::HashSet::new();
    for (p, s) in files.iter().zip(&shards) {
        for r in &s.rows {
            if !seen.insert(r.params.clone()) {
                return Err(Exit::bad_input(format!(
                    "{}: the run {} = {:?} is also in another shard (the same shard twice?)",
                    p.display(),
                    s.cols.params.join(","),
                    r.params
                )));
            }
        }
    }
    let total: usize = shards.iter().map(|s| s.rows.len()).sum();
    // Shard k (1-based) holds runs k-1, k-1+n, ...: interleave them back into table order.
    let mut rows = Vec::with_capacity(total);
    for i in 0..total {
        let row = shards[i % n].rows.get(i / n).ok_or_else(|| {
            Exit::bad_input(format!(
                "{}: shard sizes do not fit one sweep",
                dir.display()
            ))
        })?;
        rows.push(row.clone());
    }
    let path = dir.join("sweep.csv");
    super::outdir::refuse_folders("sweep merge", &[&path, &dir.join("sweep.json")])?;
    let first = shards.swap_remove(0);
    let table = Table {
        fixed: first.record.as_deref(),
        layout: first.layout_line.is_some().then_some(&first.layout),
        cols: &first.cols,
        full: &first.layout,
    };
    finish(dir, &path, &table, &rows, true)?;
    report(&path, &first.cols, &rows)
}
