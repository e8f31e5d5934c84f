//! Result files: tip-deflection CSVs and `summary.json`, written atomically.
//!
//! Every file is first written in full to a temporary file beside its destination and then
//! renamed over it, so a reader (or an interrupted run) never sees a half-written result, and a
//! failed run leaves earlier results intact.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use crate::format::number;

use crate::analysis::simulation::{max_lateral_difference, Balance, Response, RunResult, Status};
use crate::model::motion::HubDrive;
use crate::model::scenario::{ModelKind, Scenario};

/// A result file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {reason}", path.display())]
pub struct OutputError {
    pub path: PathBuf,
    /// Why (not an error source: it is part of the message, so it is not printed twice).
    pub reason: io::Error,
}

/// A temporary file in `path`'s folder (created if missing), to be renamed over `path`. It gets
/// the permissions of a normally created file (0666 less the umask), not tempfile's 0600.
pub fn temporary_beside(path: &Path, suffix: &str) -> Result<tempfile::NamedTempFile, OutputError> {
    let err = |reason| OutputError { path: path.to_owned(), reason };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(err)?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".flexbeam-").suffix(suffix);
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    builder.tempfile_in(dir).map_err(err)
}

/// Files staged in their destination folder, renamed into place by [`Staged::commit`].
#[derive(Default)]
pub struct Staged {
    files: Vec<(tempfile::NamedTempFile, PathBuf)>,
}

impl Staged {
    /// Writes `path`'s full content to a temporary file in the same folder.
    pub fn add(
        &mut self,
        path: &Path,
        write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    ) -> Result<(), OutputError> {
        let err = |reason| OutputError { path: path.to_owned(), reason };
        let mut tmp = temporary_beside(path, ".tmp")?;
        {
            let mut w = io::BufWriter::new(tmp.as_file_mut());
            write(&mut w).map_err(err)?;
            w.flush().map_err(err)?;
        }
        tmp.as_file().sync_all().map_err(err)?;
        self.files.push((tmp, path.to_owned()));
        Ok(())
    }

    /// Renames every staged file into place; returns the paths written. Destinations that
    /// cannot be replaced by a file are found before anything is renamed, so a failure leaves
    /// the earlier results as they were.
    pub fn commit(self) -> Result<Vec<PathBuf>, OutputError> {
        for (_, path) in &self.files {
            if path.is_dir() {
                return Err(OutputError {
                    path: path.clone(),
                    reason: io::Error::other("is a directory, not a result file"),
                });
            }
        }
        let mut written = Vec::with_capacity(self.files.len());
        for (tmp, path) in self.files {
            tmp.persist(&path).map_err(|e| OutputError { path: path.clone(), reason: e.error })?;
            written.push(path);
        }
        Ok(written)
    }
}

/// Writes a file atomically on its own.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), OutputError> {
    let mut staged = Staged::default();
    staged.add(path, write)?;
    staged.commit().map(|_| ())
}

/// Writes a table as CSV.
pub fn write_csv(w: &mut dyn Write, header: &[String], rows: impl Iterator<Item = Vec<String>>) -> io::Result<()> {
    let mut csv = csv::Writer::from_writer(w);
    csv.write_record(header)?;
    for row in rows {
        csv.write_record(&row)?;
    }
    csv.flush()
}

/// A CSV file as its header and its rows of cells; the error names the file.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), String> {
    let err = |e: csv::Error| format!("{}: {e}", path.display());
    let mut reader = csv::Reader::from_path(path).map_err(err)?;
    let header = reader.headers().map_err(err)?.iter().map(str::to_owned).collect();
    let rows = reader
        .records()
        .map(|r| r.map(|r| r.iter().map(str::to_owned).collect()))
        .collect::<Result<_, _>>()
        .map_err(err)?;
    Ok((header, rows))
}

/// A response as CSV: `t,beam1_end_v,beam1_end_u,...,beam1_root_M,beam1_root_Q,beam1_root_N,...`
/// (and `hub_theta,hub_omega,hub_torque` where the hub is a body), one row per sample.
pub(crate) fn write_response(w: &mut dyn Write, response: &Response) -> io::Result<()> {
    let rows = (0..response.times.len())
        .map(|i| std::iter::once(response.times[i]).chain(response.values(i)).map(number).collect());
    write_csv(w, &response.columns(), rows)
}

/// `shape.csv`: every node of every beam at every recorded sample of every model, one row each:
/// `model,t,beam,s,x0,y0,dx,dy` with `s` the arc length from the beam's root (m), `(x0, y0)`
/// the undeformed position and `(dx, dy)` the displacement, both in the hub frame's axes a1, a2
/// (m). A joint node appears once for each beam that meets there.
pub(crate) fn write_shape(
    w: &mut dyn Write,
    structure: &crate::model::structure::Structure,
    responses: &[Response],
) -> io::Result<()> {
    let header: Vec<String> = ["model", "t", "beam", "s", "x0", "y0", "dx", "dy"].map(str::to_owned).to_vec();
    let nodes = structure.nodes();
    let beams: Vec<(String, Vec<(usize, f64)>)> = (0..structure.beams().len())
        .map(|k| {
            let list = structure.beam_nodes(k);
            let root = nodes[list[0]];
            let stations = list.iter().map(|&n| (n, (nodes[n][0] - root[0]).hypot(nodes[n][1] - root[1]))).collect();
            (structure.beam_names()[k].clone(), stations)
        })
        .collect();
    let rows = responses.iter().filter_map(|r| r.shape.as_ref().map(|shape| (r.model.name(), shape))).flat_map(
        |(model, shape)| {
            let beams = &beams;
            shape.times.iter().zip(&shape.frames).flat_map(move |(t, frame)| {
                beams.iter().flat_map(move |(name, stations)| {
                    stations.iter().map(move |&(n, s)| {
                        vec![
                            model.to_owned(),
                            number(*t),
                            name.clone(),
                            number(s),
                            number(nodes[n][0]),
                            number(nodes[n][1]),
                            number(frame[n][0]),
                            number(frame[n][1]),
                        ]
                    })
                })
            })
        },
    );
    write_csv(w, &header, rows)
}

/// Extremes of the section loads at each beam's root: `M_min`, `M_max`, `Q_min`, `Q_max`,
/// `N_min`, `N_max` (N m, N) and `t_of_max_abs_M` (s).
fn section_summary(response: &Response) -> Value {
    let mut beams = Map::new();
    for (k, name) in response.beams.iter().enumerate() {
        let mut entry = Map::new();
        for (i, load) in ["M", "Q", "N"].iter().enumerate() {
            let values = response.loads.iter().map(|row| row[crate::fe::element::PER_BEAM * k + i]);
            let (min, max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
            entry.insert(format!("{load}_min"), json!(if min.is_finite() { min } else { 0.0 }));
            entry.insert(format!("{load}_max"), json!(if max.is_finite() { max } else { 0.0 }));
        }
        let peak = response.times.iter().zip(&response.loads).max_by(|a, b| {
            a.1[crate::fe::element::PER_BEAM * k].abs().total_cmp(&b.1[crate::fe::element::PER_BEAM * k].abs())
        });
        entry.insert("t_of_max_abs_M".to_owned(), json!(peak.map_or(0.0, |(t, _)| *t)));
        beams.insert(name.clone(), Value::Object(entry));
    }
    Value::Object(beams)
}

/// Extremes of each point's response: `v_min`, `v_max`, `t_of_max_abs_v`, `u_min`, `u_max`.
fn point_summary(response: &Response) -> Value {
    let mut points = Map::new();
    for (k, name) in response.points.iter().enumerate() {
        let (mut v_min, mut v_max, mut u_min, mut u_max) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
        let (mut peak, mut t_peak) = (0.0_f64, 0.0);
        for (t, row) in response.times.iter().zip(&response.rows) {
            let (v, u) = (row[2 * k], row[2 * k + 1]);
            (v_min, v_max, u_min, u_max) = (v_min.min(v), v_max.max(v), u_min.min(u), u_max.max(u));
            if v.abs() > peak {
                (peak, t_peak) = (v.abs(), *t);
            }
        }
        let mut point =
            json!({"v_min": v_min, "v_max": v_max, "t_of_max_abs_v": t_peak, "u_min": u_min, "u_max": u_max});
        if let Some(e) = response.step_errors.get(k) {
            point["v_step_error_m"] = json!(e);
        }
        points.insert(name.clone(), point);
    }
    Value::Object(points)
}

/// The content of `summary.json` (the documented keys are a contract; more may be added).
pub fn summary(scenario: &Scenario, result: &RunResult) -> Value {
    let mut models = Map::new();
    for response in &result.responses {
        models.insert(response.model.name().to_owned(), model_summary(scenario, result, response));
    }
    for failure in &result.failed {
        let name = failure.model().map_or("model", |m| m.name());
        models.insert(
            name.to_owned(),
            json!({ "status": "failed", "code": failure.code(), "cause": failure.to_string() }),
        );
    }
    let mut out = json!({
        "scenario": scenario.name,
        "description": scenario.description,
        "stiffening": scenario.simulation.stiffening,
        "recovery": scenario.output.recovery.name(),
        "dt_s": scenario.simulation.dt,
        "t_end_s": scenario.simulation.t_end,
        "models": Value::Object(models),
        "initial_state": scenario.initial.name(),
    });
    if scenario.motion.gravity != [0.0, 0.0] {
        out["gravity_m_s2"] = json!(scenario.motion.gravity);
    }
    if let Some(d) = &result.full.damping {
        out["damping"] = json!({
            "alpha_1_s": d.rayleigh.alpha,
            "beta_s": d.rayleigh.beta,
            "ratio": d.matched.map(|m| m.zeta),
            "matched_at_rad_s": d.matched.map(|m| m.at),
            "matched_at": d.matched.map(|m| if m.given { "given" } else { "lowest distinct" }),
        });
    }
    for (model, against) in result.compared_pairs() {
        let diff = max_lateral_difference(model, against);
        let peaks = against.peak_laterals();
        let named = |values: Vec<f64>| -> Value {
            Value::Object(against.points.iter().cloned().zip(values.into_iter().map(|v| json!(v))).collect())
        };
        let relative = diff.iter().zip(&peaks).map(|(d, p)| if *p > 0.0 { d / p } else { 0.0 }).collect();
        let key = format!("{}_vs_{}", model.model.name(), against.model.name());
        out[format!("{key}_relative")] = named(relative);
        out[key] = named(diff);
    }
    out
}

/// A hub body's extremes: `{theta_rad: {min, max, final}, omega_rad_s: {...}, torque_n_m: {...}}`,
/// for a free hub `x_m`, `y_m` alike (its centre), for a servo `tracking_error_rad: {max_abs,
/// final}`, the reference less the hub angle, and the run's checks `energy_balance: {max_abs_j,
/// relative}`, `angular_momentum_balance: {max_abs_n_m_s, relative}` and for a free hub
/// `linear_momentum_balance: {max_abs_n_s, relative}` ([`Balances`]; null where one does not
/// hold) (None where the hub's motion is prescribed).
fn hub_summary(scenario: &Scenario, response: &Response) -> Option<Value> {
    let last = response.hub.last()?;
    let column = |k: usize| {
        let values = response.hub.iter().map(|h| h[k]);
        let (min, max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
        json!({ "min": min, "max": max, "final": last[k] })
    };
    let mut hub = json!({ "theta_rad": column(0), "omega_rad_s": column(1), "torque_n_m": column(2) });
    if response.hub_floats() {
        hub["x_m"] = column(3);
        hub["y_m"] = column(4);
    }
    if let Some(HubDrive::Servo(servo)) = scenario.hub.as_ref().map(|h| &h.drive) {
        let errors: Vec<f64> =
            response.times.iter().zip(&response.hub).map(|(t, h)| servo.reference(*t).0 - h[0]).collect();
        let max_abs = errors.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
        hub["tracking_error_rad"] = json!({ "max_abs": max_abs, "final": errors.last() });
    }
    let balance = |b: Option<Balance>, unit: &str| {
        b.map_or(Value::Null, |b| json!({ format!("max_abs_{unit}"): b.departure, "relative": b.relative() }))
    };
    let balances = response.balances.unwrap_or_default();
    hub["energy_balance"] = balance(balances.energy, "j");
    hub["angular_momentum_balance"] = balance(balances.angular_momentum, "n_m_s");
    if response.hub_floats() {
        hub["linear_momentum_balance"] = balance(balances.linear_momentum, "n_s");
    }
    Some(hub)
}

/// One model's entry of `summary.json`'s `models`.
fn model_summary(scenario: &Scenario, result: &RunResult, response: &Response) -> Value {
    let mut entry = json!({
        "dofs": response.dofs,
        "steps": response.stats.steps,
        "assembly_s": result.full.assembly_s,
        "integration_s": response.integration_s,
        "recovery_s": response.recovery_s,
        "status": match response.status { Status::Ok => "ok", Status::Diverged { .. } => "diverged" },
        "points": point_summary(response),
        "root_loads": section_summary(response),
        "factorisations": response.stats.factorisations,
    });
    if !response.warnings.is_empty() {
        entry["warnings"] = json!(response.warnings);
    }
    if let Status::Diverged { t, reason, cause } = &response.status {
        entry["diverged_at_s"] = json!(t);
        entry["code"] = json!(reason.code());
        entry["cause"] = json!(cause);
    }
    if let Some(hub) = hub_summary(scenario, response) {
        entry["hub"] = hub;
    }
    if response.model == ModelKind::Nonlinear {
        entry["rho_infinity"] = json!(scenario.simulation.rho_infinity);
        entry["newton_iterations"] = json!(response.stats.newton_iterations);
        if let Some(a) = response.stats.adaptive {
            entry["adaptive_step"] = json!({
                "step_tolerance_m": scenario.simulation.step_tolerance,
                "smallest_dt_s": a.smallest_dt,
                "largest_dt_s": a.largest_dt,
                "estimated_error_m": a.estimated_error_m,
                "steps_over_budget": a.over_budget,
            });
        }
    }
    if response.model == ModelKind::Reduced {
        if let Some(r) = &result.reduced {
            entry["modes"] = json!(r.basis.frequencies.len());
            entry["correction_modes"] = json!(r.basis.corrections);
            entry["reduction_s"] = json!(r.reduction_s);
            entry["frequencies_rad_s"] = json!(r.basis.frequencies);
            let c = r.basis.check;
            entry["modes_check"] = json!({
                "backward_error": c.residual,
                "sturm_shift_rad_s": c.sturm_shift.sqrt(),
                "modes_below_shift": c.below_shift,
            });
        }
        if let Some(check) = &response.basis_check {
            let differences = response.points.iter().cloned().zip(check.differences.iter().map(|d| json!(d)));
            entry["basis_check"] = json!({
                "modes": check.modes,
                "max_abs_diff_m": Value::Object(differences.collect()),
                "relative": check.relative,
            });
        }
    }
    entry
}

/// Writes `DIR/<name>/{full,reduced,nonlinear}.csv` and `summary.json` (with the `auto` section
/// when flexbeam chose the model); all or nothing. Returns the paths and the summary written.
///
/// ```
/// use flexbeam::analysis::simulation::run;
/// use flexbeam::model::scenario::Scenario;
/// use flexbeam::output::{read_csv, write_run};
///
/// let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 10\n[motion]\nprofile = \"spin-up\"\nomega_s = 2.0\n\
///             t_s = 5.0\n[simulation]\nt_end = 1.0\ndt = 1.0e-2\nmodels = [\"full\"]\n";
/// let scenario = Scenario::from_toml(text, "inline.toml".as_ref(), "exported").unwrap();
/// let result = run(&scenario, &mut |_, _| {}).unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let (files, summary) = write_run(dir.path(), &scenario, &result, None).unwrap();
/// assert_eq!(files.len(), 2); // full.csv and summary.json, in DIR/exported/
/// assert_eq!(summary["models"]["full"]["status"], "ok");
/// let (header, rows) = read_csv(&dir.path().join("exported/full.csv")).unwrap();
/// assert_eq!(header[..3], ["t", "beam1_end_v", "beam1_end_u"]);
/// assert_eq!(rows.len(), scenario.samples());
/// ```
pub fn write_run(
    dir: &Path,
    scenario: &Scenario,
    result: &RunResult,
    auto: Option<Value>,
) -> Result<(Vec<PathBuf>, Value), OutputError> {
    let folder = dir.join(&scenario.name);
    let mut staged = Staged::default();
    for response in &result.responses {
        staged.add(&folder.join(format!("{}.csv", response.model.name())), |w| write_response(w, response))?;
    }
    if scenario.output.shape {
        staged.add(&folder.join("shape.csv"), |w| write_shape(w, &result.full.structure, &result.responses))?;
    }
    let mut summary = summary(scenario, result);
    if let Some(auto) = auto {
        summary["auto"] = auto;
    }
    staged.add(&folder.join("summary.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &summary)?;
        writeln!(w)
    })?;
    let written = staged.commit()?;
    // The folder holds exactly this run's results: a model's CSV from an earlier run with other
    // models would sit beside a summary that does not mention it.
    let others = crate::model::scenario::ModelKind::ALL.map(|kind| format!("{}.csv", kind.name()));
    for file in others.iter().map(String::as_str).chain(["shape.csv"]) {
        let stale = folder.join(file);
        if !written.contains(&stale) && stale.is_file() {
            std::fs::remove_file(&stale).map_err(|reason| OutputError { path: stale.clone(), reason })?;
        }
    }
    Ok((written, summary))
}

/// Bytes of `matrices.json` per DOF, about: nine band matrices of up to 11 entries a row, each
/// entry three numbers of up to 25 characters; and four load vectors.
pub const EXPORT_BYTES_PER_DOF: f64 = 9.0 * 11.0 * 3.0 * 25.0 + 4.0 * 25.0;

/// The linear system as JSON, sparse: each matrix in coordinate form `{"rows", "cols", "i", "j",
/// "v"}` (0-based, zeros left out), the four `loads`, and the DOF map: `dofs[k]` = the node
/// and component (`u`, `v` hub components, `phi` rotation) of DOF k, `nodes[n]` = node n's
/// undeformed position in the hub frame, `clamped` the nodes clamped to the hub (no DOFs; node 0
/// of a chain), `elements[e]` element e's two nodes, and `centrifugal` the translational mass M_t
/// the spin softens (null: M_t = M, no rotary inertia), and `damping` C_d (null: undamped).
pub fn matrices(structure: &crate::model::structure::Structure, system: &crate::fe::assembly::LinearSystem) -> Value {
    let sparse = |m: &crate::solve::linalg::BandMatrix| -> Value {
        let n = m.order();
        let (kl, ku) = m.bandwidths();
        let (mut i, mut j, mut v) = (vec![], vec![], vec![]);
        for row in 0..n {
            for col in row.saturating_sub(kl)..(row + ku + 1).min(n) {
                let x = m.get(row, col);
                if x != 0.0 {
                    i.push(row);
                    j.push(col);
                    v.push(x);
                }
            }
        }
        json!({"rows": n, "cols": n, "i": i, "j": j, "v": v})
    };
    let nodes = structure.nodes();
    let mut dofs = vec![json!(null); system.order()];
    for node in 0..nodes.len() {
        if let Some(d) = structure.node_dofs(node) {
            for (c, component) in ["u", "v", "phi"].into_iter().enumerate() {
                dofs[d + c] = json!({"node": node, "component": component});
            }
        }
    }
    let clamped: Vec<usize> = (0..nodes.len()).filter(|&n| structure.node_dofs(n).is_none()).collect();
    let elements: Vec<[usize; 2]> = (0..structure.elements().len()).map(|e| structure.element_nodes(e)).collect();
    json!({
        "dofs": system.order(),
        "equation": "M q'' + (C_d + 2 omega G) q' + (K + sum_j c_j K_Gj + omega' G - omega^2 M_t) q = sum_j c_j f_j, \
        c = (a_A1 - g_1, a_A2 - g_2, omega', omega^2); M_t = centrifugal (M where null); C_d = damping (0 where null)",
        "format": "sparse coordinate (i, j, v), 0-based",
        "dof_map": dofs,
        "nodes": nodes,
        "clamped": clamped,
        "elements": elements,
        "mass": sparse(&system.mass),
        "centrifugal": system.centrifugal.as_ref().map(sparse),
        "gyroscopic": sparse(&system.gyroscopic),
        "stiffness": sparse(&system.stiffness),
        "geometric": system.geometric.as_ref().map(|kg| kg.iter().map(sparse).collect::<Vec<_>>()),
        "loads": system.loads,
        "damping": system.damping.as_ref().map(sparse),
    })
}

/// `linear.json` and `A.mtx`, `B.mtx`, `C.mtx`, `D.mtx` (Matrix Market, dense "array" format:
/// rows and columns, then the entries column by column, as MATLAB's `mmread`, scipy's
/// `scipy.io.mmread` and Julia's MatrixMarket read them) in `dir`; all or nothing.
pub fn write_state_space(
    dir: &Path,
    model: &crate::analysis::statespace::StateSpace,
    meta: Value,
) -> Result<Vec<PathBuf>, OutputError> {
    let rows =
        |m: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> { m.row_iter().map(|r| r.iter().copied().collect()).collect() };
    let mut json = json!({
        "equation": "x' = A x + B u, y = C x + D u",
        "A": rows(&model.a), "B": rows(&model.b), "C": rows(&model.c), "D": rows(&model.d),
        "states": model.states, "inputs": model.inputs, "outputs": model.outputs,
    });
    if let (Value::Object(out), Value::Object(extra)) = (&mut json, meta) {
        out.extend(extra);
    }
    let mut staged = Staged::default();
    staged.add(&dir.join("linear.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &json)?;
        writeln!(w)
    })?;
    for (name, m) in [("A", &model.a), ("B", &model.b), ("C", &model.c), ("D", &model.d)] {
        staged.add(&dir.join(format!("{name}.mtx")), |w| {
            writeln!(w, "%%MatrixMarket matrix array real general")?;
            writeln!(w, "% flexbeam linearize: {name} of x' = A x + B u, y = C x + D u (linear.json names the rows)")?;
            writeln!(w, "{} {}", m.nrows(), m.ncols())?;
            // Column-major, as the format has it.
            for x in m.iter() {
                writeln!(w, "{x:e}")?;
            }
            Ok(())
        })?;
    }
    staged.commit()
}
