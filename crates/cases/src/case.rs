//! Case files: loading TOML with positions, dotted-key overrides (`--set key=value`), and errors that name
//! the file, line, column and key.
//!
//! Every study's case struct derives `Deserialize` with `#[serde(deny_unknown_fields)]` and has a
//! `study: String` field (the key that selects the runner), so an unknown or misspelled key is an error
//! at its position in the file. Overrides are applied on the parsed table and re-checked by the same
//! struct, so a bad `--set` names the argument.

use crate::Error;
use serde::de::DeserializeOwned;
use std::fmt;
use std::path::{Path, PathBuf};

/// A loaded case file: its text, the study it selects and the overrides to apply.
#[derive(Clone, Debug)]
pub struct CaseFile {
    /// Where the file was read from.
    pub path: PathBuf,
    /// The case name: the file stem (`case1_sag_rl` for `cases/case1_sag_rl.toml`).
    pub name: String,
    /// The value of the top-level `study` key (`"dvr"`, `"tank"`).
    pub study: String,
    source: String,
    table: toml::Table,
    overrides: Vec<(String, String, toml::Value)>,
}

/// 1-based line and column of a byte offset in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

fn at(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let (line, col) = e.span().map_or((1, 1), |s| line_col(text, s.start));
    Error::CaseAt {
        path: path.to_path_buf(),
        line,
        col,
        message: e.message().trim().to_string(),
    }
}

/// Read and parse a case file; it must be valid TOML with a string `study` key.
pub fn load(path: &Path) -> Result<CaseFile, Error> {
    let source = std::fs::read_to_string(path).map_err(|source| Error::CaseIo {
        path: path.to_path_buf(),
        source,
    })?;
    from_str(path, source)
}

/// Parse case-file text as if read from `path` (used by `load` and by tests).
pub fn from_str(path: &Path, source: String) -> Result<CaseFile, Error> {
    let table: toml::Table = toml::from_str(&source).map_err(|e| at(path, &source, &e))?;
    let study = match table.get("study") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(_) => {
            let off = source.find("study").unwrap_or(0);
            let (line, col) = line_col(&source, off);
            return Err(Error::CaseAt {
                path: path.to_path_buf(),
                line,
                col,
                message: "`study` must be a string".into(),
            });
        }
        None => {
            return Err(Error::CaseAt {
                path: path.to_path_buf(),
                line: 1,
                col: 1,
                message: "missing top-level key `study` (for example `study = \"dvr\"`)".into(),
            })
        }
    };
    let name = path
        .file_stem()
        .map_or_else(|| "case".to_string(), |s| s.to_string_lossy().into_owned());
    Ok(CaseFile {
        path: path.to_path_buf(),
        name,
        study,
        source,
        table,
        overrides: Vec::new(),
    })
}

/// Parse the value of a `--set` argument: a TOML value (`0.66`, `true`, `[1, 2]`, `"text"`), else a bare string.
fn parse_value(text: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(text.to_string())),
        Err(_) => toml::Value::String(text.to_string()),
    }
}

impl CaseFile {
    /// Add `--set key=value` overrides (dotted keys address nested tables: `fault.resistance=0.66`).
    pub fn with_overrides<S: AsRef<str>>(mut self, sets: &[S]) -> Result<Self, Error> {
        for s in sets {
            let arg = s.as_ref();
            let (key, value) = arg.split_once('=').ok_or_else(|| Error::CaseOverride {
                arg: arg.to_string(),
                message: "expected KEY=VALUE".into(),
            })?;
            let key = key.trim();
            if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
                return Err(Error::CaseOverride {
                    arg: arg.to_string(),
                    message: format!("bad key `{key}`"),
                });
            }
            if key == "study" {
                return Err(Error::CaseOverride {
                    arg: arg.to_string(),
                    message: "the study cannot be overridden".into(),
                });
            }
            self.overrides
                .push((arg.to_string(), key.to_string(), parse_value(value.trim())));
        }
        Ok(self)
    }

    /// The overrides as (key, value) pairs, in the order given.
    pub fn overrides(&self) -> impl Iterator<Item = (&str, &toml::Value)> {
        self.overrides.iter().map(|(_, k, v)| (k.as_str(), v))
    }

    /// The parsed table with the overrides applied.
    pub fn table(&self) -> Result<toml::Table, Error> {
        let mut table = self.table.clone();
        for (arg, key, value) in &self.overrides {
            set_dotted(&mut table, key, value.clone()).map_err(|message| Error::CaseOverride {
                arg: arg.clone(),
                message,
            })?;
        }
        Ok(table)
    }

    /// Deserialise the case into the study's struct. Errors in the file carry file:line:col; errors that
    /// only appear with the overrides name the offending `--set` argument.
    ///
    /// Every number must be finite: TOML's `inf` and `nan` are refused here, for every study, naming
    /// the key (a setpoint of `inf` would otherwise run and fail later with a NaN state).
    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, Error> {
        let from_file: T =
            toml::from_str(&self.source).map_err(|e| at(&self.path, &self.source, &e))?;
        if let Some((key, x)) = first_non_finite(&self.table, "") {
            let (line, col) = locate_non_finite(&self.source, &key);
            return Err(Error::CaseAt {
                path: self.path.clone(),
                line,
                col,
                message: format!("`{key}` = {x}: every number in a case file must be finite"),
            });
        }
        for (arg, key, value) in &self.overrides {
            let mut one = toml::Table::new();
            one.insert(key.clone(), value.clone());
            if let Some((_, x)) = first_non_finite(&one, "") {
                return Err(Error::CaseOverride {
                    arg: arg.clone(),
                    message: format!("{x} is not a finite number"),
                });
            }
        }
        if self.overrides.is_empty() {
            return Ok(from_file);
        }
        // Apply the overrides one at a time so that an error names the argument that caused it.
        let mut table = self.table.clone();
        for (arg, key, value) in &self.overrides {
            set_dotted(&mut table, key, value.clone()).map_err(|message| Error::CaseOverride {
                arg: arg.clone(),
                message,
            })?;
            T::deserialize(toml::Value::Table(table.clone())).map_err(|e| Error::CaseOverride {
                arg: arg.clone(),
                message: e.message().trim().to_string(),
            })?;
        }
        T::deserialize(toml::Value::Table(table)).map_err(|e| Error::CaseOverride {
            arg: String::from("(all)"),
            message: e.message().trim().to_string(),
        })
    }
}

impl fmt::Display for CaseFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.name, self.path.display())
    }
}

/// The dotted key (`a.b[2]`) and value of the first non-finite float in `table`, in key order.
fn first_non_finite(table: &toml::Table, prefix: &str) -> Option<(String, f64)> {
    fn walk(v: &toml::Value, key: String) -> Option<(String, f64)> {
        match v {
            toml::Value::Float(x) if !x.is_finite() => Some((key, *x)),
            toml::Value::Table(t) => first_non_finite(t, &key),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, v)| walk(v, format!("{key}[{i}]"))),
            _ => None,
        }
    }
    table.iter().find_map(|(k, v)| {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        walk(v, key)
    })
}

/// Best-effort 1-based line and column of the non-finite value of `key` in the source: the first
/// `last_segment = ...` line with an `inf` or `nan` token after the `=` (1:1 if none is found).
fn locate_non_finite(source: &str, key: &str) -> (usize, usize) {
    let last = key.rsplit('.').next().unwrap_or(key);
    let last = last.split('[').next().unwrap_or(last);
    for (i, line) in source.lines().enumerate() {
        let t = line.trim_start();
        let Some(rest) = t
            .strip_prefix(last)
            .or_else(|| t.strip_prefix(&format!("\"{last}\"")))
        else {
            continue;
        };
        let Some(value) = rest.trim_start().strip_prefix('=') else {
            continue;
        };
        let value = value.split('#').next().unwrap_or("");
        if let Some(pos) = ["inf", "nan"].iter().filter_map(|w| value.find(w)).min() {
            let mut col = line.len() - value.len() + pos;
            if col > 0 && matches!(line.as_bytes()[col - 1], b'+' | b'-') {
                col -= 1;
            }
            return (i + 1, line[..col].chars().count() + 1);
        }
    }
    (1, 1)
}

/// Set `a.b.c = value` in `table`, creating intermediate tables; fails if a prefix is not a table.
fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    let (last, prefix) = parts.split_last().ok_or_else(|| "empty key".to_string())?;
    let mut cur = table;
    let mut walked = String::new();
    for p in prefix {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(p);
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(format!(
                    "`{walked}` is not a table, so `{key}` cannot be set"
                ))
            }
        };
    }
    if let Some(toml::Value::Table(_)) = cur.get(*last) {
        return Err(format!("`{key}` is a table; set one of its keys instead"));
    }
    cur.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Fault {
        resistance: f64,
        #[serde(default)]
        start: f64,
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        study: String,
        fault: Fault,
        #[serde(default)]
        label: String,
    }

    fn case(text: &str) -> CaseFile {
        from_str(Path::new("cases/demo.toml"), text.to_string()).unwrap()
    }

    #[test]
    fn parses_and_overrides_dotted_keys() {
        let c = case("study = \"dvr\"\n[fault]\nresistance = 0.66\n")
            .with_overrides(&[
                "fault.resistance=0.001",
                "fault.start = 0.2",
                "label=imc run",
            ])
            .unwrap();
        assert_eq!(c.study, "dvr");
        assert_eq!(c.name, "demo");
        let d: Demo = c.parse().unwrap();
        assert_eq!(
            d.fault,
            Fault {
                resistance: 0.001,
                start: 0.2
            }
        );
        assert_eq!(d.label, "imc run");
    }

    #[test]
    fn unknown_key_in_file_names_line_col_and_key() {
        let c = case("study = \"dvr\"\n[fault]\nresistance = 0.66\nresistanse = 1\n");
        let e = c.parse::<Demo>().unwrap_err().to_string();
        assert!(e.starts_with("cases/demo.toml:4:1:"), "{e}");
        assert!(e.contains("resistanse"), "{e}");
    }

    #[test]
    fn non_finite_numbers_are_refused_with_key_and_position() {
        let e = case("study = \"demo\"\n[fault]\nresistance = -inf\n")
            .parse::<Demo>()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("demo.toml:3:14: `fault.resistance` = -inf"),
            "{e}"
        );
        let e = case("study = \"demo\"\n[fault]\nresistance = 1.0\nstart = nan\n")
            .parse::<Demo>()
            .unwrap_err()
            .to_string();
        assert!(e.contains("demo.toml:4:9: `fault.start` = NaN"), "{e}");
        let e = case("study = \"demo\"\n[fault]\nresistance = 1.0\n")
            .with_overrides(&["fault.start=inf"])
            .unwrap()
            .parse::<Demo>()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--set fault.start=inf: inf is not a finite number"),
            "{e}"
        );
    }

    #[test]
    fn bad_override_names_the_argument() {
        let c = case("study = \"dvr\"\n[fault]\nresistance = 0.66\n");
        let e = c
            .clone()
            .with_overrides(&["fault.resistence=1"])
            .unwrap()
            .parse::<Demo>()
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--set fault.resistence=1:") && e.contains("resistence"),
            "{e}"
        );
        let e = c
            .clone()
            .with_overrides(&["fault.resistance=abc"])
            .unwrap()
            .parse::<Demo>()
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--set fault.resistance=abc:"), "{e}");
        let e = c
            .clone()
            .with_overrides(&["fault"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected KEY=VALUE"), "{e}");
        let e = c
            .with_overrides(&["fault.resistance.x=1"])
            .unwrap()
            .parse::<Demo>()
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a table"), "{e}");
    }

    #[test]
    fn syntax_error_and_missing_study_have_positions() {
        let e = from_str(Path::new("c.toml"), "study = \"dvr\"\n[fault\n".into())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml:2:"), "{e}");
        let e = from_str(Path::new("c.toml"), "[fault]\nresistance = 1\n".into())
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing top-level key `study`"), "{e}");
        let e = from_str(Path::new("c.toml"), "\nstudy = 3\n".into())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml:2:1:"), "{e}");
    }
}
