//! Results against golden results (`flexbeam check`): every CSV column and every number of
//! `summary.json` except timings, by name, within `|ours - golden| <= atol + rtol |golden|`.
//!
//! A file, column, row or key of the golden results that the results lack is a failure that
//! names it; extra ones in the results are not (newer versions may add columns and keys).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

/// Tolerances of a check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Relative, to |golden|.
    pub rtol: f64,
    /// Absolute, in the column's unit.
    pub atol: f64,
}

impl Tolerance {
    /// How far `ours` is outside the tolerance band around `golden`, as a multiple of the band
    /// (<= 1 passes). A non-finite or missing number never passes.
    fn excess(&self, ours: f64, golden: f64) -> f64 {
        let band = self.atol + self.rtol * golden.abs();
        let d = (ours - golden).abs();
        if !d.is_finite() {
            f64::INFINITY
        } else if band > 0.0 {
            d / band
        } else if d == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }
}

/// The largest difference found in one column (or one summary key).
#[derive(Clone, Debug, PartialEq)]
pub struct Worst {
    /// `file: column` or `summary.json: models.full.points.beam1_end.v_min`.
    pub what: String,
    /// The time of the row (CSV), if any.
    pub t: Option<f64>,
    pub ours: f64,
    pub golden: f64,
    /// |ours - golden| over the tolerance band: above 1 fails.
    pub excess: f64,
}

/// The outcome of a check.
#[derive(Clone, Debug, Default)]
pub struct CheckReport {
    /// One entry per compared column or key, worst first.
    pub worst: Vec<Worst>,
    /// Files, columns, rows or keys the golden results have and the results lack, or that are
    /// not numbers where the golden ones are, or strings that differ.
    pub problems: Vec<String>,
    /// Files compared.
    pub files: usize,
}

impl CheckReport {
    /// Within tolerance, with nothing missing.
    pub fn passed(&self) -> bool {
        self.problems.is_empty() && self.worst.iter().all(|w| w.excess <= 1.0)
    }
}

/// Keys of `summary.json` that hold timings (never compared): they end in `_s` but are not one
/// of the physical times.
fn is_timing(key: &str) -> bool {
    key.ends_with("_s") && !matches!(key, "dt_s" | "t_end_s" | "diverged_at_s")
}

/// A CSV's rows of numbers (None where a cell is not a number).
type NumberRows = Vec<Vec<Option<f64>>>;

/// A CSV as its header and rows of numbers.
fn read_csv(path: &Path) -> Result<(Vec<String>, NumberRows), String> {
    let (header, rows) = crate::output::read_csv(path)?;
    Ok((header, rows.iter().map(|r| r.iter().map(|c| c.trim().parse::<f64>().ok()).collect()).collect()))
}

fn compare_csv(ours: &Path, golden: &Path, name: &str, tol: Tolerance, report: &mut CheckReport) -> Result<(), String> {
    let (gh, grows) = read_csv(golden)?;
    let (oh, orows) = read_csv(ours)?;
    if orows.len() != grows.len() {
        report.problems.push(format!("{name}: {} rows, the golden file has {}", orows.len(), grows.len()));
    }
    let time = gh.iter().position(|c| c == "t");
    for (g, column) in gh.iter().enumerate() {
        let Some(o) = oh.iter().position(|c| c == column) else {
            report.problems.push(format!("{name}: column {column} is missing"));
            continue;
        };
        let mut worst: Option<Worst> = None;
        for (row, (gr, or)) in grows.iter().zip(&orows).enumerate() {
            let (Some(golden), Some(ours)) = (gr.get(g).copied().flatten(), or.get(o).copied().flatten()) else {
                if gr.get(g).copied().flatten().is_some() {
                    report.problems.push(format!("{name}: column {column}, row {}: not a number", row + 1));
                }
                continue;
            };
            let excess = tol.excess(ours, golden);
            if worst.as_ref().is_none_or(|w| excess > w.excess) {
                let t = time.and_then(|k| gr[k]);
                worst = Some(Worst { what: format!("{name}: {column}"), t, ours, golden, excess });
            }
        }
        report.worst.extend(worst);
    }
    Ok(())
}

/// Every number of `golden` (a JSON tree) against `ours`, timings aside.
fn compare_json(ours: &Value, golden: &Value, path: &str, tol: Tolerance, report: &mut CheckReport) {
    let last = path.rsplit('.').next().unwrap_or(path);
    match golden {
        Value::Object(map) => {
            for (key, g) in map {
                let child = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
                match ours.get(key) {
                    Some(o) => compare_json(o, g, &child, tol, report),
                    None if !is_timing(key) => report.problems.push(format!("summary.json: key {child} is missing")),
                    None => {}
                }
            }
        }
        Value::Number(g) if !is_timing(last) => match ours.as_f64() {
            Some(o) => {
                let g = g.as_f64().unwrap_or(f64::NAN);
                report.worst.push(Worst {
                    what: format!("summary.json: {path}"),
                    t: None,
                    ours: o,
                    golden: g,
                    excess: tol.excess(o, g),
                })
            }
            None => report.problems.push(format!("summary.json: {path} is {ours}, the golden value is {g}")),
        },
        Value::Array(items) => {
            for (i, g) in items.iter().enumerate() {
                match ours.get(i) {
                    Some(o) => compare_json(o, g, &format!("{path}[{i}]"), tol, report),
                    None => report.problems.push(format!("summary.json: {path}[{i}] is missing")),
                }
            }
        }
        Value::String(_) | Value::Bool(_) | Value::Null
            if ours != golden && !last.ends_with("cause") && last != "warnings" =>
        {
            report.problems.push(format!("summary.json: {path} is {ours}, the golden value is {golden}"));
        }
        _ => {}
    }
}

/// Compares the results folder `ours` (a run's `DIR/<name>/`) with `golden`: every `*.csv` and
/// `summary.json` of `golden`. Err when `golden` cannot be read at all.
pub fn check(ours: &Path, golden: &Path, tol: Tolerance) -> Result<CheckReport, String> {
    let mut report = CheckReport::default();
    let mut files: BTreeMap<String, PathBuf> = BTreeMap::new();
    let entries = std::fs::read_dir(golden).map_err(|e| format!("{}: {e}", golden.display()))?;
    for entry in entries {
        let entry = entry.map_err(|e| format!("{}: {e}", golden.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".csv") || name == "summary.json" {
            files.insert(name, entry.path());
        }
    }
    if files.is_empty() {
        return Err(format!("{}: no CSV files or summary.json to check against", golden.display()));
    }
    for (name, golden_path) in &files {
        let ours_path = ours.join(name);
        if !ours_path.is_file() {
            report.problems.push(format!("{name} is missing from {}", ours.display()));
            continue;
        }
        report.files += 1;
        if name == "summary.json" {
            let read = |p: &Path| -> Result<Value, String> {
                let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
            };
            compare_json(&read(&ours_path)?, &read(golden_path)?, "", tol, &mut report);
        } else {
            compare_csv(&ours_path, golden_path, name, tol, &mut report)?;
        }
    }
    report.worst.sort_by(|a, b| b.excess.total_cmp(&a.excess));
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) {
        std::fs::write(dir.join(name), text).unwrap();
    }

    #[test]
    fn differences_are_measured_against_the_band_and_missing_pieces_named() {
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        write(b.path(), "full.csv", "t,beam1_end_v\n0,0\n0.01,1.0\n");
        write(
            b.path(),
            "summary.json",
            r#"{"scenario": "s", "models": {"full": {"dofs": 60, "integration_s": 0.04}}}"#,
        );
        write(a.path(), "full.csv", "t,beam1_end_v\n0,0\n0.01,1.002\n");
        write(a.path(), "summary.json", r#"{"scenario": "s", "models": {"full": {"dofs": 60, "integration_s": 9.0}}}"#);
        let tol = Tolerance { rtol: 1e-3, atol: 0.0 };
        let r = check(a.path(), b.path(), tol).unwrap();
        // 0.002 against a band of 0.001: twice the band, at t = 0.01 s; timings are not compared.
        assert!(!r.passed());
        assert_eq!(r.worst[0].what, "full.csv: beam1_end_v");
        assert!((r.worst[0].excess - 2.0).abs() < 1e-9 && r.worst[0].t == Some(0.01));
        assert!(check(a.path(), b.path(), Tolerance { rtol: 3e-3, atol: 0.0 }).unwrap().passed());
        write(a.path(), "full.csv", "t,beam2_end_v\n0,0\n");
        let r = check(a.path(), b.path(), tol).unwrap();
        assert!(r.problems.iter().any(|p| p.contains("column beam1_end_v is missing")), "{:?}", r.problems);
        assert!(r.problems.iter().any(|p| p.contains("1 rows, the golden file has 2")), "{:?}", r.problems);
        std::fs::remove_file(a.path().join("summary.json")).unwrap();
        let r = check(a.path(), b.path(), tol).unwrap();
        assert!(r.problems.iter().any(|p| p.starts_with("summary.json is missing")), "{:?}", r.problems);
    }
}
