//! Design sweeps (`flexbeam sweep`): one scenario file, some of its keys set to each point of a
//! Cartesian grid of values, every point validated and run on its own, in parallel.
//!
//! A point's row (in grid order, the first parameter varying slowest) holds the values set, its
//! status, and per beam end the min, max and late mean (last sixth of the run) of `v`, with the
//! lowest rotating frequency at the final spin. Rows are deterministic; timings are kept apart.

use std::path::Path;

use rayon::prelude::*;
use toml::Value;

use crate::analysis::simulation::{run, Status};
use crate::model::scenario::{ModelKind, Scenario, ScenarioFile};

/// One `--set KEY=VALUES`: a scenario key path and the values it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// As given: `motion.omega_s`, `beam[2].length` (1-based), `beam.arm.length` (by name).
    pub key: String,
    pub values: Vec<Value>,
}

impl Parameter {
    /// Parses `KEY=VALUES`, VALUES being `start:stop:step` (stop included when it falls on the
    /// grid, to a millionth of a step) or a comma list of numbers, booleans or words.
    pub fn parse(text: &str) -> Result<Parameter, String> {
        let (key, values) = text.split_once('=').ok_or_else(|| format!("--set {text:?}: expected KEY=VALUES"))?;
        let key = key.trim();
        if key.is_empty() {
            return Err(format!("--set {text:?}: the key is empty"));
        }
        let values = if values.contains(':') {
            let parts: Vec<f64> = values
                .split(':')
                .map(|p| p.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("--set {key}: {values:?} is not start:stop:step"))?;
            let [start, stop, step] = parts[..] else {
                return Err(format!("--set {key}: {values:?} is not start:stop:step"));
            };
            if !(start.is_finite() && stop.is_finite() && step > 0.0 && step.is_finite()) || stop < start {
                return Err(format!("--set {key}: {values:?} needs stop >= start and step > 0"));
            }
            let n = ((stop - start) / step + 1e-6).floor() as usize + 1;
            if n > 1_000_000 {
                return Err(format!("--set {key}: {values:?} has more than a million values"));
            }
            let integer = [start, step].iter().all(|x| x.fract() == 0.0) && !values.contains('.');
            // On the decimal grid of start and step: 1:2:0.1 gives 1.2, not 1.2000000000000002.
            let scale = 10f64.powi(decimals(start).max(decimals(step)));
            (0..n)
                .map(|i| ((start + i as f64 * step) * scale).round() / scale)
                .map(|x| if integer { Value::Integer(x as i64) } else { Value::Float(x) })
                .collect()
        } else {
            values.split(',').map(|v| literal(v.trim())).collect()
        };
        Ok(Parameter { key: key.to_owned(), values })
    }
}

/// The fewest decimal places (up to 12) that write `x` exactly as its shortest decimal form does.
fn decimals(x: f64) -> i32 {
    (0..12)
        .find(|&d| {
            let scale = 10f64.powi(d);
            (x * scale).round() / scale == x
        })
        .unwrap_or(12)
}

/// A value as TOML would read it: an integer, a float, a boolean, else a string.
fn literal(text: &str) -> Value {
    if let Ok(i) = text.parse::<i64>() {
        Value::Integer(i)
    } else if let Ok(x) = text.parse::<f64>() {
        Value::Float(x)
    } else if let Ok(b) = text.parse::<bool>() {
        Value::Boolean(b)
    } else {
        Value::String(text.trim_matches('"').to_owned())
    }
}

/// A value as the CSV shows it: the text it would have in the file.
fn show(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        Value::Float(x) => format!("{x}"),
        other => other.to_string(),
    }
}

/// Sets `key` (a path of `.`-separated names, a name followed by `[k]` for the k-th table of
/// an array, or `array.NAME` for the table of that array whose `name` is NAME) in `doc`.
pub fn set_key(doc: &mut Value, key: &str, value: Value) -> Result<(), String> {
    let segments: Vec<&str> = key.split('.').collect();
    let mut node = doc;
    let mut i = 0;
    while i < segments.len() {
        let segment = segments[i];
        let last = i + 1 == segments.len();
        let table = node.as_table_mut().ok_or_else(|| format!("{key}: {segment} is not inside a table"))?;
        if let Some((name, index)) = segment.strip_suffix(']').and_then(|s| s.split_once('[')) {
            let k: usize = index.parse().map_err(|_| format!("{key}: [{index}] is not a position (1, 2, ...)"))?;
            let items = table
                .get_mut(name)
                .and_then(Value::as_array_mut)
                .ok_or_else(|| format!("{key}: the file has no [[{name}]]"))?;
            let count = items.len();
            node = items
                .get_mut(k.wrapping_sub(1))
                .ok_or_else(|| format!("{key}: there is no {name}[{k}] (the file has {count})"))?;
        } else if last {
            table.insert(segment.to_owned(), value);
            return Ok(());
        } else if table.get(segment).is_some_and(Value::is_array) {
            // `beam.arm.length`: the table of the array named by the next segment.
            let wanted = segments[i + 1];
            let items = table.get_mut(segment).and_then(Value::as_array_mut).expect("checked");
            let names: Vec<String> =
                items.iter().filter_map(|t| t.get("name").and_then(Value::as_str)).map(|n| format!("{n:?}")).collect();
            node =
                items.iter_mut().find(|t| t.get("name").and_then(Value::as_str) == Some(wanted)).ok_or_else(|| {
                    let named = if names.is_empty() {
                        "none is \
                    named"
                            .to_owned()
                    } else {
                        format!("the names are {}", names.join(", "))
                    };
                    format!(
                        "{key}: no [[{segment}]] is named {wanted:?} ({named}; or give its position, {segment}[1], \
                    ...)"
                    )
                })?;
            i += 1;
        } else {
            node = table.entry(segment).or_insert_with(|| Value::Table(Default::default()));
        }
        i += 1;
    }
    Err(format!("{key}: names a table, not a key"))
}

/// Checks the keys of a sweep before any point runs: the file's own keys, then each parameter's
/// path (set to its first value), must be keys the scenario format knows and places `set_key`
/// reaches. The message names the key and, for an unknown one, the keys that exist there.
pub fn check_keys(base: &Value, parameters: &[Parameter]) -> Result<(), String> {
    let unknown = |doc: &Value| -> Option<String> {
        let text = toml::to_string(doc).ok()?;
        let message = toml::from_str::<ScenarioFile>(&text).err()?.message().to_owned();
        message.starts_with("unknown field").then_some(message)
    };
    if let Some(message) = unknown(base) {
        return Err(message);
    }
    for p in parameters {
        let Some(first) = p.values.first() else { return Err(format!("--set {}: no values", p.key)) };
        let mut doc = base.clone();
        set_key(&mut doc, &p.key, first.clone()).map_err(|e| format!("--set {e}"))?;
        if let Some(message) = unknown(&doc) {
            return Err(format!("--set {}: {message}", p.key));
        }
    }
    Ok(())
}

/// The points of the grid, in order: each a value per parameter, the first varying slowest.
pub fn grid(parameters: &[Parameter]) -> Vec<Vec<Value>> {
    let mut points = vec![vec![]];
    for p in parameters {
        points = points
            .into_iter()
            .flat_map(|point| p.values.iter().map(move |v| [point.clone(), vec![v.clone()]].concat()))
            .collect();
    }
    points
}

/// How a point ended.
#[derive(Clone, Debug, PartialEq)]
pub enum PointStatus {
    Ok,
    /// A model diverged (at `t`, s).
    Diverged {
        t: f64,
    },
    /// The scenario with these values is not valid (the message names the key).
    Invalid(String),
    /// A solver failed.
    Failed(String),
}

impl PointStatus {
    pub(crate) fn word(&self) -> &'static str {
        match self {
            PointStatus::Ok => "ok",
            PointStatus::Diverged { .. } => "diverged",
            PointStatus::Invalid(_) => "invalid",
            PointStatus::Failed(_) => "failed",
        }
    }
}

/// One point's outcome.
#[derive(Clone, Debug)]
pub struct PointResult {
    /// Grid index, 0-based.
    pub index: usize,
    pub values: Vec<Value>,
    pub status: PointStatus,
    /// The model the numbers are of (the most accurate one that ran).
    pub model: Option<ModelKind>,
    /// Per beam end: (name, v_min, v_max, late mean of v), m.
    pub ends: Vec<(String, f64, f64, f64)>,
    /// Lowest frequency at the final spin rate, Coriolis included, rad/s.
    pub lowest_frequency: Option<f64>,
    /// Wall-clock of the point, s (kept out of the deterministic rows).
    pub time_s: f64,
}

/// Builds, validates and runs one point. `file` names the sweep's scenario in messages.
fn run_point(
    base: &Value,
    parameters: &[Parameter],
    index: usize,
    values: Vec<Value>,
    file: &Path,
    name: &str,
) -> PointResult {
    let start = std::time::Instant::now();
    let mut result = PointResult {
        index,
        values: values.clone(),
        status: PointStatus::Ok,
        model: None,
        ends: vec![],
        lowest_frequency: None,
        time_s: 0.0,
    };
    let outcome = (|| -> Result<(), PointStatus> {
        let mut doc = base.clone();
        for (p, v) in parameters.iter().zip(values) {
            set_key(&mut doc, &p.key, v).map_err(PointStatus::Invalid)?;
        }
        let text = toml::to_string(&doc).map_err(|e| PointStatus::Invalid(e.to_string()))?;
        let mut scenario = Scenario::from_toml(&text, file, name).map_err(|e| PointStatus::Invalid(e.to_string()))?;
        if scenario.auto.is_some() {
            scenario = crate::study::auto::plan(&scenario).map_err(|e| PointStatus::Failed(e.to_string()))?.scenario;
        }
        let run = run(&scenario, &mut |_, _| {}).map_err(|e| PointStatus::Failed(e.to_string()))?;
        let best = [ModelKind::Nonlinear, ModelKind::Full, ModelKind::Reduced]
            .into_iter()
            .find_map(|k| run.response(k))
            .expect("a model ran");
        result.model = Some(best.model);
        result.ends = (0..best.points.len())
            .map(|k| {
                let (lo, hi) =
                    best.lateral(k).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
                (best.points[k].clone(), lo, hi, best.late_mean(k))
            })
            .collect();
        let omega = scenario.motion.spin.rate(scenario.simulation.t_end);
        let system =
            run.reduced.as_ref().filter(|_| best.model == ModelKind::Reduced).map_or(&run.full.system, |r| &r.system);
        result.lowest_frequency = crate::analysis::vibration::spectrum(system, omega, [0.0, 0.0], 1)
            .ok()
            .and_then(|s| s.with_coriolis.first().copied());
        if let Some(t) = run.responses.iter().find_map(|r| match r.status {
            Status::Diverged { t, .. } => Some(t),
            Status::Ok => None,
        }) {
            return Err(PointStatus::Diverged { t });
        }
        Ok(())
    })();
    if let Err(status) = outcome {
        result.status = status;
    }
    result.time_s = start.elapsed().as_secs_f64();
    result
}

/// Runs the points of `grid(parameters)` whose index is `shard.0 - 1` modulo `shard.1` (all with
/// `(1, 1)`), on the current rayon pool, calling `done` after each.
pub fn sweep(
    base: &Value,
    parameters: &[Parameter],
    shard: (usize, usize),
    file: &Path,
    name: &str,
    done: &(dyn Fn() + Sync),
) -> Vec<PointResult> {
    let points: Vec<(usize, Vec<Value>)> =
        grid(parameters).into_iter().enumerate().filter(|(i, _)| i % shard.1 == shard.0 - 1).collect();
    points
        .into_par_iter()
        .map(|(i, values)| {
            let r = run_point(base, parameters, i, values, file, name);
            done();
            r
        })
        .collect()
}

/// The output points a sweep of the file `text` (parsed: `base`) reports: those of its structure
/// when the file is valid as it stands, else each beam's end by its `name` (default `beam1`, ...).
pub fn output_points(text: &str, base: &Value, file: &std::path::Path) -> Vec<String> {
    if let Ok(s) = crate::model::scenario::Scenario::from_toml(text, file, "sweep") {
        return crate::model::structure::Structure::new(&s.layout)
            .output_points()
            .iter()
            .map(|p| p.name.clone())
            .collect();
    }
    base.get("beam")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice)
        .iter()
        .enumerate()
        .map(|(k, b)| {
            format!("{}_end", b.get("name").and_then(Value::as_str).map_or(format!("beam{}", k + 1), str::to_owned))
        })
        .collect()
}

/// The header of `sweep.csv` for these parameters and beam ends.
pub fn header(parameters: &[Parameter], ends: &[String]) -> Vec<String> {
    let mut h = vec!["point".to_owned()];
    h.extend(parameters.iter().map(|p| p.key.clone()));
    h.extend(["status", "model", "diverged_at_s"].map(String::from));
    for e in ends {
        h.extend([format!("{e}_v_min"), format!("{e}_v_max"), format!("{e}_v_late_mean")]);
    }
    h.extend(["lowest_frequency_rad_s", "message"].map(String::from));
    h
}

/// A point's row of `sweep.csv` for the output points `ends` (by name; ten significant digits,
/// empty where nothing was computed or the point has no such output point).
pub fn row(r: &PointResult, ends: &[String]) -> Vec<String> {
    let number = crate::format::number;
    let mut row = vec![r.index.to_string()];
    row.extend(r.values.iter().map(show));
    row.push(r.status.word().to_owned());
    row.push(r.model.map_or(String::new(), |m| m.name().to_owned()));
    row.push(match r.status {
        PointStatus::Diverged { t } => number(t),
        _ => String::new(),
    });
    for name in ends {
        match r.ends.iter().find(|e| e.0 == *name) {
            Some((_, lo, hi, mean)) => row.extend([number(*lo), number(*hi), number(*mean)]),
            None => row.extend([String::new(), String::new(), String::new()]),
        }
    }
    row.push(r.lowest_frequency.map_or(String::new(), number));
    row.push(match &r.status {
        PointStatus::Invalid(m) | PointStatus::Failed(m) => m.clone(),
        _ => String::new(),
    });
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_lists_and_the_grid() {
        let p = Parameter::parse("motion.omega_s=2:3:0.5").unwrap();
        assert_eq!(p.values, [Value::Float(2.0), Value::Float(2.5), Value::Float(3.0)]);
        // Values as a person writes them (1 + 2 * 0.1 is 1.2000000000000002 in floating point).
        let p = Parameter::parse("beam[1].length=1:1.3:0.1").unwrap();
        assert_eq!(p.values.iter().map(show).collect::<Vec<_>>(), ["1", "1.1", "1.2", "1.3"]);
        assert_eq!(
            Parameter::parse("simulation.dt=1e-3:3e-3:5e-4").unwrap().values.iter().map(show).collect::<Vec<_>>(),
            ["0.001", "0.0015", "0.002", "0.0025", "0.003"]
        );
        // stop off the grid is left out; integers stay integers
        assert_eq!(
            Parameter::parse("beam[1].elements=4:9:2").unwrap().values,
            [Value::Integer(4), Value::Integer(6), Value::Integer(8)]
        );
        assert_eq!(
            Parameter::parse("simulation.stiffening=true,false").unwrap().values,
            [Value::Boolean(true), Value::Boolean(false)]
        );
        assert!(Parameter::parse("motion.omega_s").is_err() && Parameter::parse("x=3:1:1").is_err());
        let g = grid(&[Parameter::parse("a=1,2").unwrap(), Parameter::parse("b=x,y,z").unwrap()]);
        assert_eq!(g.len(), 6);
        assert_eq!(g[1], [Value::Integer(1), Value::String("y".into())], "the first parameter varies slowest");
    }

    #[test]
    fn keys_by_path_position_and_name() {
        let mut doc: Value =
            toml::from_str("[[beam]]\nlength = 1.0\n[[beam]]\nname = \"arm\"\nlength = 2.0\n[motion]\nomega_s = 1.0\n")
                .unwrap();
        set_key(&mut doc, "motion.omega_s", Value::Float(4.0)).unwrap();
        set_key(&mut doc, "beam[1].length", Value::Float(5.0)).unwrap();
        set_key(&mut doc, "beam.arm.length", Value::Float(6.0)).unwrap();
        set_key(&mut doc, "simulation.modes", Value::Integer(2)).unwrap();
        assert_eq!(doc["motion"]["omega_s"].as_float(), Some(4.0));
        assert_eq!(doc["beam"][0]["length"].as_float(), Some(5.0));
        assert_eq!(doc["beam"][1]["length"].as_float(), Some(6.0));
        assert_eq!(doc["simulation"]["modes"].as_integer(), Some(2));
        assert!(set_key(&mut doc, "beam[3].length", Value::Float(1.0)).unwrap_err().contains("there is no beam[3]"));
        assert!(set_key(&mut doc, "beam.leg.length", Value::Float(1.0)).unwrap_err().contains("named \"leg\""));
    }
}
