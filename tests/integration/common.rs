//! Shared helpers: scenarios written as TOML text, runs through the library, reference data.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use flexbeam::analysis::simulation::{run, Response, RunResult};
use flexbeam::model::scenario::{ModelKind, Scenario};

/// The repository's top folder, which holds `scenarios/` and `tests/data/` (the tests are the
/// `flexbeam-cli` package's, two folders down).
pub const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// A beam of a test chain: (length m, angle deg, elements).
pub type BeamSpec = (f64, f64, usize);

/// Scenario text with Table 1 data, the paper's spin-up (eq. 30) to `omega_s` in 15 s, and
/// `extra` appended (more `[simulation]` keys go in `simulation`).
pub fn spin_up_toml(beams: &[BeamSpec], omega_s: f64, simulation: &str) -> String {
    let mut text = String::from("name = \"test\"\n");
    for (l, a, n) in beams {
        text += &format!("[[beam]]\nlength = {l:?}\nangle_deg = {a:?}\nelements = {n}\n\n");
    }
    text += &format!("[motion]\nprofile = \"spin-up\"\nomega_s = {omega_s:?}\nt_s = 15.0\n\n");
    text += &format!("[simulation]\n{simulation}\n");
    text
}

pub fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text, Path::new("test.toml"), "test").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

pub fn run_scenario(text: &str) -> RunResult {
    run(&scenario(text), &mut |_, _| {}).expect("run succeeds")
}

pub fn response(result: &RunResult, kind: ModelKind) -> &Response {
    result.response(kind).expect("model was run")
}

/// Largest |v| of point k.
pub fn peak(r: &Response, k: usize) -> f64 {
    r.lateral(k).fold(0.0, |m, v| m.max(v.abs()))
}

/// Mean of point k's `_v` over t in [t0, t1].
pub fn mean_v(r: &Response, k: usize, t0: f64, t1: f64) -> f64 {
    let vals: Vec<f64> = r
        .times
        .iter()
        .zip(r.lateral(k))
        .filter(|(t, _)| **t >= t0 - 1e-9 && **t <= t1 + 1e-9)
        .map(|(_, v)| v)
        .collect();
    vals.iter().sum::<f64>() / vals.len() as f64
}

/// The repository's copy of a reference CSV, column name -> values.
pub fn reference(file: &str) -> HashMap<String, Vec<f64>> {
    let path = PathBuf::from(crate::common::REPO).join("tests/data").join(file);
    let mut reader = csv::Reader::from_path(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let headers: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    let mut columns: HashMap<String, Vec<f64>> = headers.iter().map(|h| (h.clone(), vec![])).collect();
    for record in reader.records() {
        for (h, v) in headers.iter().zip(record.unwrap().iter()) {
            columns.get_mut(h).unwrap().push(v.parse().unwrap());
        }
    }
    columns
}

/// The critical hub acceleration `flexbeam modes` states in its Markdown (m/s^2).
pub fn stated_critical_acceleration(md: &str) -> f64 {
    let sentence = "along it (buckling under the structure's own inertia) is ";
    md.split(sentence).nth(1).unwrap().split(' ').next().unwrap().parse().unwrap()
}

/// Largest |a_i - b_i| over the common samples.
pub fn max_abs_diff(a: impl Iterator<Item = f64>, b: &[f64]) -> f64 {
    // A difference that is not a number stays so (`f64::max` would drop it, and a NaN response
    // would pass every bound).
    a.zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, |m, d| if d.is_nan() || m.is_nan() { f64::NAN } else { m.max(d) })
}

/// The pages that state measured numbers: README.md and docs/*.md, each with its name.
pub fn doc_pages() -> Vec<(String, String)> {
    let root = PathBuf::from(crate::common::REPO);
    let mut names = vec!["README.md".to_owned()];
    let mut docs: Vec<String> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".md"))
        .map(|n| format!("docs/{n}"))
        .collect();
    docs.sort();
    names.extend(docs);
    names
        .into_iter()
        .map(|n| (std::fs::read_to_string(root.join(&n)).unwrap_or_else(|e| panic!("{n}: {e}")), n))
        .collect()
}

/// README.md or a page of docs/ states `fragment` (a measured number in its sentence): when a
/// change moves the number, this fails until the page says the new one. Line breaks and runs of
/// spaces count as one space.
pub fn docs_say(fragment: &str) {
    let found =
        doc_pages().iter().any(|(text, _)| text.split_whitespace().collect::<Vec<_>>().join(" ").contains(fragment));
    assert!(found, "README.md or docs/ should say {fragment:?} (measured now): update the page");
}

/// The text between `<!-- begin NAME` ... `-->` and `<!-- end NAME -->` in README.md or a page
/// of docs/, which `bench/readme.py` regenerates.
pub fn docs_block(name: &str) -> String {
    let begin = format!("<!-- begin {name}");
    let pages = doc_pages();
    let (text, page) = pages
        .iter()
        .find(|(text, _)| text.contains(&begin))
        .unwrap_or_else(|| panic!("no page of README.md and docs/ has the block {name}"));
    let start = text.find(&begin).unwrap();
    let start = start + text[start..].find("-->").unwrap() + 3;
    let end = text[start..]
        .find(&format!("<!-- end {name} -->"))
        .unwrap_or_else(|| panic!("{page}: block {name} is not closed"))
        + start;
    text[start..end].trim().to_owned()
}

/// `text` with every duration (`12.3 ms`, `4 µs`, `0.55 s`) and share of a duration
/// (`5.2 % of its integration`) replaced by `#`, and runs of spaces made one: what stays is
/// deterministic.
pub fn without_timings(text: &str) -> String {
    let words: Vec<&str> = text.split_whitespace().collect();
    let mut out: Vec<&str> = Vec::with_capacity(words.len());
    let mut i = 0;
    while i < words.len() {
        let number = words[i].trim_start_matches('(').parse::<f64>().is_ok();
        let unit = words.get(i + 1).map(|w| w.trim_end_matches([',', ')', ';']));
        if number && matches!(unit, Some("µs" | "ms" | "s" | "ns")) {
            out.push("#");
            i += 2;
        } else if number && unit == Some("%") && words.get(i + 3) == Some(&"its") {
            out.push("#");
            i += 5;
        } else {
            out.push(words[i]);
            i += 1;
        }
    }
    out.join(" ")
}

/// Columns of the generated Markdown tables that hold timings (or ratios of timings).
const TIMING_COLUMNS: &[&str] = &[
    "assembly",
    "modal analysis",
    "full integration",
    "reduced integration",
    "full total",
    "reduced total",
    "speed-up",
    "time",
];

/// The docs' block `name` is `fresh` (a study's Markdown, just written) but for the timing
/// columns and durations: every deterministic cell and sentence agrees.
pub fn assert_docs_block_is(name: &str, fresh: &str) {
    let block = docs_block(name);
    let (ours, theirs): (Vec<&str>, Vec<&str>) = (
        block.lines().filter(|l| !l.trim().is_empty()).collect(),
        fresh.lines().filter(|l| !l.trim().is_empty()).collect(),
    );
    assert_eq!(
        ours.len(),
        theirs.len(),
        "docs block {name} has {} lines, the study wrote {}:\n{fresh}",
        ours.len(),
        theirs.len()
    );
    let mut header: Vec<String> = vec![];
    for (a, b) in ours.iter().zip(&theirs) {
        let cells = |l: &str| l.trim().trim_matches('|').split('|').map(|c| c.trim().to_owned()).collect::<Vec<_>>();
        if !a.starts_with('|') {
            assert_eq!(
                without_timings(a),
                without_timings(b),
                "docs block {name} says\n{a}\nthe study now writes\n{b}"
            );
            continue;
        }
        let (x, y) = (cells(a), cells(b));
        if header.is_empty() {
            header = y.clone();
        }
        assert_eq!(x.len(), y.len(), "docs block {name}: {a} vs {b}");
        for ((p, q), column) in x.iter().zip(&y).zip(&header) {
            if !TIMING_COLUMNS.contains(&column.as_str()) {
                assert_eq!(
                    p, q,
                    "docs block {name}, column {column:?}: the page says {p:?}, the study now writes {q:?} (row {b})"
                );
            }
        }
    }
}

/// The damping ratio of a free decay from its logarithmic decrement over the positive peaks of
/// `v` (sampled every dt), from the third peak to the last.
pub fn decrement_ratio(v: &[f64]) -> f64 {
    let peaks: Vec<f64> =
        (1..v.len() - 1).filter(|&i| v[i] > v[i - 1] && v[i] >= v[i + 1] && v[i] > 0.0).map(|i| v[i]).collect();
    assert!(peaks.len() >= 4, "{} peaks", peaks.len());
    let (first, last) = (2, peaks.len() - 1);
    let delta = (peaks[first] / peaks[last]).ln() / (last - first) as f64;
    delta / (4.0 * std::f64::consts::PI * std::f64::consts::PI + delta * delta).sqrt()
}

/// Cantilever roots beta_n L of 1 + cos(bL) cosh(bL) = 0.
const BETA_L: [f64; 3] = [1.875_104_068_711_961, 4.694_091_132_974_175, 7.854_757_438_237_613];

/// The 10 m beam of Table 1, clamped: its n-th natural frequency (from 0), rad/s,
/// `omega_n = (beta_n L)^2 sqrt(EI / (rho L^4))`.
pub fn cantilever_frequency(n: usize) -> f64 {
    let m = flexbeam::model::structure::Material::PAPER;
    BETA_L[n].powi(2) * (m.ei() / (m.mass_per_length * 10f64.powi(4))).sqrt()
}

/// Roots of the cantilever with a tip mass `mu rho L` and rotary inertia `j rho L^3`:
/// `1 + cos l cosh l + mu l (cos l sinh l - sin l cosh l) - j l^3 (cosh l sin l + sinh l cos l) +
/// mu j l^4 (1 - cos l cosh l) = 0` (the limits mu -> inf and j -> inf give the
/// clamped-pinned and clamped-sliding beams), found by bisection on a fine grid of l.
pub fn tip_mass_roots(mu: f64, j: f64, count: usize) -> Vec<f64> {
    let f = |l: f64| {
        let (c, s, ch, sh) = (l.cos(), l.sin(), l.cosh(), l.sinh());
        (1.0 + c * ch + mu * l * (c * sh - s * ch) - j * l.powi(3) * (ch * s + sh * c)
            + mu * j * l.powi(4) * (1.0 - c * ch))
            / ch
    };
    bisected_roots(f, 0.05, 0.01, count)
}

/// The first `count` roots of `f` above `start`: each sign change between grid points `step`
/// apart, bisected to round-off.
pub fn bisected_roots(f: impl Fn(f64) -> f64, start: f64, step: f64, count: usize) -> Vec<f64> {
    let mut roots = Vec::new();
    let mut a = start;
    while roots.len() < count {
        let b = a + step;
        if f(a).signum() != f(b).signum() {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if f(lo).signum() == f(mid).signum() {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        a = b;
    }
    roots
}
