//! The native half of the Python package `flexbeam` (`flexbeam._native`): a scenario held as its
//! TOML document, and the library's runs and studies on it, each returning Python objects (time
//! histories as numpy arrays, moved out of Rust without a copy). The package's Python half
//! (`python/flexbeam/__init__.py`) wraps the results in classes. Every long call releases the
//! GIL, so that threads run scenarios in parallel.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use flexbeam::analysis::simulation::{run_each, Response, RunResult, SimulationError, Status};
use flexbeam::model::scenario::{ModelKind, Scenario, ScenarioError};
use flexbeam::study::compare as study;
use flexbeam::study::plant;
use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// `linearize(modes=...)`: a count or a name (`"auto"`).
#[derive(FromPyObject)]
enum ModesArg {
    Count(usize),
    Named(String),
}

create_exception!(_native, ScenarioError_, PyValueError, "A scenario that is not valid: its file, key and problem.");
create_exception!(_native, SimulationError_, PyRuntimeError, "A model that could not be built or integrated.");

/// A scenario error as the command line words it, with its parts as attributes.
fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let err = ScenarioError_::new_err(e.to_string());
    let (file, key, problem) = match e {
        ScenarioError::Read { file, reason } => (file, None, reason.to_string()),
        ScenarioError::Parse { file, message } => (file, None, message.clone()),
        ScenarioError::Invalid { file, key, problem } => (file, Some(key.clone()), problem.clone()),
    };
    let value = err.value(py);
    // Setting attributes on a fresh exception object cannot fail in practice; if it did, the
    // message still says everything.
    let _ = value.setattr("file", file.display().to_string());
    let _ = value.setattr("key", key);
    let _ = value.setattr("problem", problem);
    err
}

fn simulation_error(file: &Path, e: impl std::fmt::Display) -> PyErr {
    SimulationError_::new_err(format!("{}: {e}", file.display()))
}

/// A Python value (dict, list, tuple, str, bool, int, float, or anything `float()` takes, such as
/// numpy's scalars) as a TOML value; `key` names it in the error.
fn to_toml(value: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(value.extract()?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.extract()?));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let name: String =
                k.extract().map_err(|_| PyValueError::new_err(format!("{key}: keys must be strings")))?;
            let path = if key.is_empty() { name.clone() } else { format!("{key}.{name}") };
            table.insert(name, to_toml(&v, &path)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = value.try_iter()?.collect::<PyResult<_>>()?;
        let array = items.iter().enumerate().map(|(i, v)| to_toml(v, &format!("{key}[{}]", i + 1)));
        return Ok(toml::Value::Array(array.collect::<PyResult<_>>()?));
    }
    if let Ok(x) = value.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    let kind = value.get_type().name()?.to_string();
    Err(PyValueError::new_err(format!("{key}: a {kind} has no TOML form (give a number, string, bool, list or dict)")))
}

/// A TOML value as a Python one (tables as dicts, arrays as lists).
fn toml_to_py<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(x) => x.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => {
            PyList::new(py, a.iter().map(|v| toml_to_py(py, v)).collect::<PyResult<Vec<_>>>()?)?.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, v) in t {
                d.set_item(k, toml_to_py(py, v)?)?;
            }
            d.into_any()
        }
    })
}

/// A JSON value as a Python one.
fn json_to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(x)) => x.into_pyobject(py)?.into_any(),
            (None, None) => n.to_string().into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            PyList::new(py, a.iter().map(|v| json_to_py(py, v)).collect::<PyResult<Vec<_>>>()?)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, v) in o {
                d.set_item(k, json_to_py(py, v)?)?;
            }
            d.into_any()
        }
    })
}

/// The document validated as the library reads a file (`file` names it in messages).
fn check(doc: &toml::Value, file: &Path, default_name: &str) -> Result<Scenario, ScenarioError> {
    let text =
        toml::to_string(doc).map_err(|e| ScenarioError::Parse { file: file.to_owned(), message: e.to_string() })?;
    Scenario::from_toml(&text, file, default_name)
}

/// Python's `(key, value)` pairs with their values as TOML.
fn toml_items(items: &[(String, Bound<'_, PyAny>)]) -> PyResult<Vec<(String, toml::Value)>> {
    items.iter().map(|(key, value)| Ok((key.clone(), to_toml(value, key)?))).collect()
}

/// Sets each key of `items` by the sweep's key paths, in order; `file` names the document.
fn set_keys(doc: &mut toml::Value, file: &Path, items: Vec<(String, toml::Value)>) -> Result<(), ScenarioError> {
    for (key, value) in items {
        flexbeam::study::sweep::set_key(doc, &key, value).map_err(|problem| ScenarioError::Invalid {
            file: file.to_owned(),
            key,
            problem,
        })?;
    }
    Ok(())
}

/// Why a call without the GIL failed: a scenario error (raised with its parts once the GIL is
/// back) or a Python error.
enum Failure {
    Scenario(ScenarioError),
    Python(PyErr),
}

/// A scenario: the TOML document it was read from, the file that names it in messages, and the
/// validated [`Scenario`] the library runs.
#[pyclass(module = "flexbeam._native", name = "Scenario", skip_from_py_object)]
#[derive(Clone)]
struct PyScenario {
    doc: toml::Value,
    file: PathBuf,
    default_name: String,
    scenario: Scenario,
}

impl PyScenario {
    fn validated(py: Python<'_>, doc: toml::Value, file: PathBuf, default_name: String) -> PyResult<PyScenario> {
        // Validation is the library's alone: other threads run Python meanwhile.
        let scenario = py.detach(|| check(&doc, &file, &default_name)).map_err(|e| scenario_error(py, &e))?;
        Ok(PyScenario { doc, file, default_name, scenario })
    }

    /// The scenario a study works on: for `model = "auto"` the planned one (as the command line's).
    fn planned(&self) -> Result<Scenario, PyErr> {
        if self.scenario.auto.is_none() {
            return Ok(self.scenario.clone());
        }
        let plan = flexbeam::study::auto::plan(&self.scenario).map_err(|e| simulation_error(&self.file, e))?;
        let mut planned = plan.scenario;
        planned.auto = None;
        Ok(planned)
    }
}

#[pymethods]
impl PyScenario {
    /// Reads a scenario from a TOML file's path, or from TOML text (which names itself
    /// `<string>` in messages, and `scenario` unless it has a `name`).
    #[staticmethod]
    fn from_toml(py: Python<'_>, source: &str) -> PyResult<PyScenario> {
        let path = Path::new(source);
        let is_path = !source.contains('\n') && !source.contains('=') && path.extension().is_some();
        if is_path {
            // The library's own reading, so that the messages are the command line's.
            let scenario = Scenario::from_file(path).map_err(|e| scenario_error(py, &e))?;
            let text = std::fs::read_to_string(path).map_err(|e| PyValueError::new_err(e.to_string()))?;
            let doc: toml::Value = toml::from_str(&text).map_err(|e| PyValueError::new_err(e.to_string()))?;
            let stem = path.file_stem().map_or("scenario".into(), |s| s.to_string_lossy().into_owned());
            return Ok(PyScenario { doc, file: path.to_owned(), default_name: stem, scenario });
        }
        let file = PathBuf::from("<string>");
        let doc: toml::Value = toml::from_str(source).map_err(|e| {
            scenario_error(
                py,
                &ScenarioError::Parse { file: file.clone(), message: e.to_string().trim_end().to_owned() },
            )
        })?;
        PyScenario::validated(py, doc, file, "scenario".to_owned())
    }

    /// A scenario from a dict with the TOML file's keys (`{"beam": [{"length": 10.0, ...}], ...}`).
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<PyScenario> {
        let doc = to_toml(d.as_any(), "")?;
        PyScenario::validated(py, doc, PathBuf::from("<dict>"), "scenario".to_owned())
    }

    /// The scenario as TOML text (the keys as given, not the defaults filled in).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.doc).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The scenario's keys as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        toml_to_py(py, &self.doc)
    }

    /// Sets keys by the sweep's key paths (`beam[2].length`, `motion.omega_s`), in order, and
    /// validates the result once; on an error the scenario is left as it was.
    fn set_many(&mut self, py: Python<'_>, items: Vec<(String, Bound<'_, PyAny>)>) -> PyResult<()> {
        let mut doc = self.doc.clone();
        set_keys(&mut doc, &self.file, toml_items(&items)?).map_err(|e| scenario_error(py, &e))?;
        *self = PyScenario::validated(py, doc, self.file.clone(), self.default_name.clone())?;
        Ok(())
    }

    /// A copy that `set` can change without changing this one.
    fn copy(&self) -> PyScenario {
        self.clone()
    }

    fn __copy__(&self) -> PyScenario {
        self.clone()
    }

    #[getter]
    fn name(&self) -> &str {
        &self.scenario.name
    }

    #[getter]
    fn file(&self) -> String {
        self.file.display().to_string()
    }

    /// The full model's degrees of freedom.
    #[getter]
    fn dofs(&self) -> usize {
        self.scenario.dofs()
    }

    /// True for `simulation.model = "auto"`.
    #[getter]
    fn is_auto(&self) -> bool {
        self.scenario.auto.is_some()
    }

    fn __repr__(&self) -> String {
        let models: Vec<&str> = self.scenario.simulation.models.iter().map(|m| m.name()).collect();
        format!("Scenario({:?}, {} DOFs, models {:?})", self.scenario.name, self.scenario.dofs(), models)
    }

    /// Runs the scenario's models (an `auto` file: the plan, then the model it chose), without
    /// the GIL, into a [`PyRun`] (`run_s`: the library's run's wall-clock, s).
    /// `progress(model, step, steps)` is called about a hundred times a model. `set` runs the
    /// scenario with those keys set (as `set_many`), leaving it as it is, in one release of
    /// the GIL: a threaded sweep's points hand the GIL over once each.
    #[pyo3(signature = (progress=None, set=None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        progress: Option<Py<PyAny>>,
        set: Option<Vec<(String, Bound<'py, PyAny>)>>,
    ) -> PyResult<PyRun> {
        let mut this = self.clone();
        // The values turned into TOML with the GIL; set, validated and run without it.
        let items = toml_items(set.as_deref().unwrap_or_default())?;
        let outcome = py.detach(move || {
            if !items.is_empty() {
                set_keys(&mut this.doc, &this.file, items).map_err(Failure::Scenario)?;
                this.scenario = check(&this.doc, &this.file, &this.default_name).map_err(Failure::Scenario)?;
            }
            let start = std::time::Instant::now();
            let (scenario, result, auto) = this.run_detached(progress.as_ref()).map_err(Failure::Python)?;
            Ok((RunData { scenario, result, auto }, start.elapsed().as_secs_f64()))
        });
        let (data, run_s) = outcome.map_err(|e| match e {
            Failure::Scenario(e) => scenario_error(py, &e),
            Failure::Python(e) => e,
        })?;
        Ok(PyRun { data: Arc::new(data), run_s })
    }

    /// The plan of an `auto` file (the dict `flexbeam plan` prints).
    fn plan<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if self.scenario.auto.is_none() {
            return Err(PyValueError::new_err(format!(
                "{}: simulation.model is not \"auto\": there is nothing to plan",
                self.file.display()
            )));
        }
        let (scenario, file) = (self.scenario.clone(), self.file.clone());
        let plan = py.detach(move || flexbeam::study::auto::plan(&scenario).map_err(|e| simulation_error(&file, e)))?;
        json_to_py(py, &plan.to_json())
    }

    /// The `count` lowest frequencies at each spin rate of `omegas` (rad/s; default the motion's
    /// peak): the dict `flexbeam modes --json` prints (stiffened and unstiffened spectra, with and
    /// without Coriolis coupling, and the critical speeds).
    #[pyo3(signature = (omegas=None, count=6))]
    fn modes<'py>(&self, py: Python<'py>, omegas: Option<Vec<f64>>, count: usize) -> PyResult<Bound<'py, PyAny>> {
        let scenario = self.planned()?;
        let omegas = omegas.unwrap_or_else(|| vec![scenario.motion.spin.peak_rate()]);
        if let Some(w) = omegas.iter().find(|w| !w.is_finite()) {
            return Err(PyValueError::new_err(format!("omega: must be a finite number of rad/s, got {w}")));
        }
        let count = count.clamp(1, scenario.dofs());
        let file = self.file.clone();
        let json = py.detach(move || {
            let c = study::campbell(&scenario, &omegas, count).map_err(|e| simulation_error(&file, e))?;
            Ok::<_, PyErr>(c.to_json(&scenario))
        })?;
        json_to_py(py, &json)
    }

    /// The steady deflection at spin rate `omega` (rad/s; default the motion's peak) of each
    /// static model: `{model: {"values": {point_v: m, point_u: m, ...}, "stable": bool}}`.
    #[pyo3(name = "static", signature = (omega=None))]
    fn steady<'py>(&self, py: Python<'py>, omega: Option<f64>) -> PyResult<Bound<'py, PyDict>> {
        let scenario = self.planned()?;
        let omega = omega.unwrap_or_else(|| scenario.motion.spin.peak_rate());
        let structure = flexbeam::model::structure::Structure::new(&scenario.layout);
        let points: Vec<String> = structure.output_points().iter().map(|p| p.name.clone()).collect();
        let file = self.file.clone();
        let results =
            py.detach(move || study::steady_spin_study(&scenario, omega).map_err(|e| simulation_error(&file, e)))?;
        statics_to_py(py, &results, &points)
    }

    /// The stiffened full model's matrices and DOF map (the dict of `flexbeam export`'s
    /// matrices.json; each matrix in coordinate form `rows, cols, i, j, v`).
    fn matrices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let scenario = self.planned()?;
        let file = self.file.clone();
        let value = py.detach(move || {
            let full = flexbeam::analysis::simulation::FullModel::build(&scenario.with_stiffening(true))
                .map_err(|e| simulation_error(&file, e))?;
            Ok::<_, PyErr>(flexbeam::output::matrices(&full.structure, &full.system))
        })?;
        json_to_py(py, &value)
    }

    /// `flexbeam linearize`: the state-space model of a hub body at rest, `A`, `B`, `C`, `D` as
    /// numpy arrays with the `states`, `inputs` and `outputs` they name, in the full basis or
    /// with `modes` flexible modes beside the rigid rotation (`"auto"`: the fewest within
    /// `tolerance`, as `--modes auto`, with its `modes_auto`); or about the steady spin `omega`
    /// (rad/s; a fixed pivot).
    #[pyo3(signature = (modes=None, omega=0.0, tolerance=None))]
    fn linearize<'py>(
        &self,
        py: Python<'py>,
        modes: Option<ModesArg>,
        omega: f64,
        tolerance: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (scenario, file) = (self.scenario.clone(), self.file.clone());
        let modes = modes.as_ref().map(|m| match m {
            ModesArg::Count(k) => plant::ModesArg::Count(*k),
            ModesArg::Named(name) => plant::ModesArg::Name(name),
        });
        let request =
            plant::PlantRequest::new(omega, modes, tolerance).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let plant::Plant { model, choice, .. } =
            py.detach(move || plant::plant(&scenario, &request).map_err(|e| simulation_error(&file, e)))?;
        let dense = |m: &nalgebra::DMatrix<f64>| -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
            let rows: Vec<f64> = m.transpose().iter().copied().collect();
            PyArray1::from_vec(py, rows).reshape([m.nrows(), m.ncols()])
        };
        let d = PyDict::new(py);
        for (name, m) in [("A", &model.a), ("B", &model.b), ("C", &model.c), ("D", &model.d)] {
            d.set_item(name, dense(m)?)?;
        }
        d.set_item("states", model.states)?;
        d.set_item("inputs", model.inputs)?;
        d.set_item("outputs", model.outputs)?;
        if let Some(c) = choice {
            let auto = PyDict::new(py);
            auto.set_item("tolerance", c.tolerance)?;
            auto.set_item("modes", c.modes)?;
            auto.set_item("error", c.error)?;
            auto.set_item("tried", c.tried)?;
            d.set_item("modes_auto", auto)?;
        }
        Ok(d)
    }

    /// `compare full-vs-reduced` on this scenario: the full and reduced models timed side by side
    /// (medians), with their largest difference at the beam end that deflects most.
    fn full_vs_reduced<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (scenario, file) = (self.planned()?, self.file.clone());
        let rows = py.detach(move || study::table2(&[scenario]).map_err(|e| simulation_error(&file, e)))?;
        table2_row(py, &rows[0])
    }

    /// `compare accuracy`: every cheaper model against the nonlinear reference, as a dict with
    /// its `rows` (label, model, dofs, dt, time_s, max_error_m, mean_error_m, status).
    #[pyo3(signature = (max_modes=6))]
    fn accuracy<'py>(&self, py: Python<'py>, max_modes: usize) -> PyResult<Bound<'py, PyDict>> {
        let scenario = self.planned()?;
        let file = self.file.clone();
        let a = py.detach(move || study::accuracy(&scenario, max_modes).map_err(|e| simulation_error(&file, e)))?;
        let row = |r: &study::AccuracyRow| -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            d.set_item("label", &r.label)?;
            d.set_item("model", r.model.name())?;
            d.set_item("dofs", r.dofs)?;
            d.set_item("dt", r.dt)?;
            d.set_item("time_s", r.time_s)?;
            d.set_item("runs", r.runs)?;
            d.set_item("max_error_m", r.max_error_m)?;
            d.set_item("mean_error_m", r.mean_error_m)?;
            d.set_item("status", status_word(&r.status))?;
            Ok(d)
        };
        let d = PyDict::new(py);
        d.set_item("point", &a.point)?;
        d.set_item("peak_m", a.peak_m)?;
        d.set_item("reference", row(&a.reference)?)?;
        d.set_item("reference_elements", a.reference_elements)?;
        d.set_item("reference_error_m", a.reference_estimate.total_m())?;
        d.set_item("rows", PyList::new(py, a.rows.iter().map(row).collect::<PyResult<Vec<_>>>()?)?)?;
        Ok(d)
    }

    /// `compare elements`: the full model (the nonlinear one when the file runs it alone) at each
    /// element count of beam 1 (ascending), with each level's difference to the finest.
    fn elements<'py>(&self, py: Python<'py>, elements: Vec<usize>) -> PyResult<Bound<'py, PyDict>> {
        if elements.is_empty() || elements.windows(2).any(|w| w[0] >= w[1]) || elements[0] == 0 {
            return Err(PyValueError::new_err("elements: give element counts of at least 1, ascending"));
        }
        let scenario = self.planned()?;
        let file = self.file.clone();
        let levels =
            py.detach(move || study::elements(&scenario, &elements).map_err(|e| simulation_error(&file, e)))?;
        levels_to_py(py, levels, &self.scenario)
    }

    /// `compare stiffening`: the full model with and without the motion-induced stiffening
    /// (linear recovery, as the paper), the statics at the peak spin, the critical speeds.
    fn stiffening<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let scenario = self.planned()?;
        let file = self.file.clone();
        let names = scenario.layout.clone();
        let st = py.detach(move || study::stiffening(&scenario).map_err(|e| simulation_error(&file, e)))?;
        let structure = flexbeam::model::structure::Structure::new(&names);
        let points: Vec<String> = structure.output_points().iter().map(|p| p.name.clone()).collect();
        let d = PyDict::new(py);
        d.set_item("stiffened", response_to_py(st.stiffened, &structure))?;
        d.set_item("unstiffened", response_to_py(st.unstiffened, &structure))?;
        d.set_item("omega", st.omega)?;
        d.set_item("statics", statics_to_py(py, &st.statics, &points)?)?;
        d.set_item("critical_speed_stiffened", st.critical_stiffened)?;
        d.set_item("critical_speed_unstiffened", st.critical_unstiffened)?;
        Ok(d)
    }

    /// `compare time-steps`: the same at each time step (descending; default the command
    /// line's five).
    #[pyo3(signature = (dts=None))]
    fn time_steps<'py>(&self, py: Python<'py>, dts: Option<Vec<f64>>) -> PyResult<Bound<'py, PyDict>> {
        let scenario = self.planned()?;
        let dts = dts.unwrap_or_else(|| study::default_time_steps(&scenario));
        if dts.is_empty() || dts.windows(2).any(|w| w[0] <= w[1]) {
            return Err(PyValueError::new_err("dts: give time steps in s, descending"));
        }
        let file = self.file.clone();
        let levels = py.detach(move || {
            study::time_steps(&scenario, &dts)
                .map_err(|e| PyValueError::new_err(e.to_string()))?
                .map_err(|e| simulation_error(&file, e))
        })?;
        levels_to_py(py, levels, &self.scenario)
    }
}

/// One row of `compare full-vs-reduced` (the columns of table2.csv, and the times' parts).
fn table2_row<'py>(py: Python<'py>, r: &study::Table2Row) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("scenario", &r.label)?;
    d.set_item("full_dofs", r.full_dofs)?;
    d.set_item("reduced_modes", r.reduced_size())?;
    d.set_item("full_s", r.full_s())?;
    d.set_item("reduced_s", r.reduced_s())?;
    d.set_item("speedup", r.speedup())?;
    d.set_item("assembly_s", r.assembly_s)?;
    d.set_item("modal_s", r.modal_s)?;
    d.set_item("point", &r.point)?;
    d.set_item("max_abs_diff_m", r.max_abs_diff_m)?;
    d.set_item("rel_diff", r.rel_diff)?;
    d.set_item("status", status_word(&r.status))?;
    Ok(d)
}

/// Static deflections by model: `{model: {"values": {point_v: m, point_u: m, ...}, "stable": bool}}`.
fn statics_to_py<'py>(
    py: Python<'py>,
    results: &[flexbeam::analysis::statics::StaticDeflection],
    points: &[String],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for r in results {
        let values = PyDict::new(py);
        for (k, p) in points.iter().enumerate() {
            values.set_item(format!("{p}_v"), r.values[2 * k])?;
            values.set_item(format!("{p}_u"), r.values[2 * k + 1])?;
        }
        let m = PyDict::new(py);
        m.set_item("values", values)?;
        m.set_item("stable", r.stable)?;
        d.set_item(r.model.name(), m)?;
    }
    Ok(d)
}

/// A convergence study's levels: `parameter` (elements or dt), `dofs`, each point's largest
/// difference to the finest level (m) and the observed orders, and each level's response.
fn levels_to_py<'py>(py: Python<'py>, levels: Vec<study::Level>, scenario: &Scenario) -> PyResult<Bound<'py, PyDict>> {
    let structure = flexbeam::model::structure::Structure::new(&scenario.layout);
    let points = levels.first().map_or(vec![], |l| l.response.points.clone());
    let d = PyDict::new(py);
    d.set_item("parameter", levels.iter().map(|l| l.parameter).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("dofs", levels.iter().map(|l| l.dofs).collect::<Vec<_>>())?;
    let diffs = PyDict::new(py);
    let orders = PyDict::new(py);
    for (k, p) in points.iter().enumerate() {
        diffs.set_item(p, levels.iter().map(|l| l.diff_to_finest[k]).collect::<Vec<_>>().into_pyarray(py))?;
        let observed: Vec<f64> = study::observed_orders(&levels, k).iter().map(|o| o.unwrap_or(f64::NAN)).collect();
        orders.set_item(p, observed.into_pyarray(py))?;
    }
    d.set_item("diff_to_finest_m", diffs)?;
    d.set_item("observed_order", orders)?;
    let responses: Vec<PyResponse> = levels.into_iter().map(|l| response_to_py(l.response, &structure)).collect();
    d.set_item("responses", responses)?;
    Ok(d)
}

impl PyScenario {
    /// The run of [`PyScenario::run`], with the GIL released.
    fn run_detached(self, progress: Option<&Py<PyAny>>) -> PyResult<(Scenario, RunResult, Option<serde_json::Value>)> {
        let plan = match self.scenario.auto {
            Some(_) => Some(flexbeam::study::auto::plan(&self.scenario).map_err(|e| simulation_error(&self.file, e))?),
            None => None,
        };
        let scenario = plan.as_ref().map_or_else(|| self.scenario.clone(), |p| p.scenario.clone());
        let steps = scenario.simulation.steps;
        let every = (steps / 100).max(1);
        let mut failure: Option<PyErr> = None;
        let mut report = |kind: ModelKind, step: usize| {
            if let (Some(callback), None) = (progress, &failure) {
                if step.is_multiple_of(every) || step == steps {
                    let called = Python::attach(|py| callback.call1(py, (kind.name(), step, steps)).map(|_| ()));
                    failure = called.err();
                }
            }
        };
        let result = match &plan {
            Some(plan) => plan.run(&scenario, &mut report),
            None => run_each(&scenario, &mut report),
        };
        if let Some(e) = failure {
            return Err(e);
        }
        let result: RunResult = result.map_err(|e: SimulationError| simulation_error(&self.file, e))?;
        Ok((scenario, result, plan.map(|p| p.to_json())))
    }
}

fn status_word(status: &Status) -> String {
    match status {
        Status::Ok => "ok".to_owned(),
        Status::Diverged { t, .. } => format!("diverged at t = {t} s"),
    }
}

/// Where a response lives: in a run's results (shared with the run's summary), or on its own (a
/// study's level).
enum Source {
    Run(Arc<RunData>, usize),
    Own(Box<Response>),
}

/// A run's scenario, results and plan, kept as the library made them: what Python reads of them
/// is copied out when it is read, once.
struct RunData {
    scenario: Scenario,
    result: RunResult,
    auto: Option<serde_json::Value>,
}

/// One model's response (`flexbeam._native.Response`): its columns, the CSV's, each copied into
/// a numpy array when asked for (the Python layer keeps it), or all at once.
#[pyclass(module = "flexbeam._native", name = "Response", frozen)]
struct PyResponse {
    source: Source,
    nodes: usize,
}

impl PyResponse {
    fn response(&self) -> &Response {
        match &self.source {
            Source::Run(run, k) => &run.result.responses[*k],
            Source::Own(r) => r,
        }
    }
}

#[pymethods]
impl PyResponse {
    /// The CSV's header: `t`, each point's `_v`, `_u`, each beam root's `_M`, `_Q`, `_N`.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.response().columns()
    }

    #[getter]
    fn status(&self) -> String {
        status_word(&self.response().status)
    }

    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.response().warnings.clone()
    }

    /// Each point's estimated time-step error in v, m (empty where the run stopped before its
    /// first sample).
    #[getter]
    fn step_errors(&self) -> std::collections::BTreeMap<String, f64> {
        let r = self.response();
        r.points.iter().cloned().zip(r.step_errors.iter().copied()).collect()
    }

    /// Column `index` of the CSV's header, a new array.
    fn column<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let r = self.response();
        let values = r.column(index).ok_or_else(|| {
            PyValueError::new_err(format!("column {index}: the response has {} columns", r.columns().len()))
        })?;
        Ok(values.into_pyarray(py))
    }

    /// The column of that name, a new array (None: no such column).
    fn column_named<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        match self.response().columns().iter().position(|c| c == name) {
            Some(j) => self.column(py, j).map(Some),
            None => Ok(None),
        }
    }

    /// Every column, one row each (columns x samples), a new array filled in one pass.
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let r = self.response();
        let (columns, samples) = (r.columns().len(), r.times.len());
        let mut data = vec![0.0; columns * samples];
        data[..samples].copy_from_slice(&r.times);
        for i in 0..samples {
            for (j, x) in r.values(i).enumerate() {
                data[(j + 1) * samples + i] = x;
            }
        }
        PyArray1::from_vec(py, data).reshape([columns, samples])
    }

    /// Every node's displacement along the hub axes at the recorded frames, when the scenario
    /// asks for them: `{"t": frames, "displacement": frames x nodes x 2}`.
    fn shape<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(shape) = &self.response().shape else { return Ok(None) };
        let frames: Vec<f64> = shape.frames.iter().flat_map(|f| f.iter().flatten().copied()).collect();
        let d = PyDict::new(py);
        d.set_item("t", shape.times.clone().into_pyarray(py))?;
        d.set_item("displacement", PyArray1::from_vec(py, frames).reshape([shape.frames.len(), self.nodes, 2])?)?;
        Ok(Some(d))
    }
}

/// A run's results (`flexbeam._native.Run`): the models' responses, summary.json (made when
/// asked for), the structure's nodes and beams, the models that failed.
#[pyclass(module = "flexbeam._native", name = "Run", frozen)]
struct PyRun {
    data: Arc<RunData>,
    /// The library's run's wall-clock, s.
    #[pyo3(get)]
    run_s: f64,
}

#[pymethods]
impl PyRun {
    #[getter]
    fn name(&self) -> String {
        self.data.scenario.name.clone()
    }

    /// The models that ran, in the file's order.
    #[getter]
    fn models(&self) -> Vec<&'static str> {
        self.data.result.responses.iter().map(|r| r.model.name()).collect()
    }

    /// A model's response, if it ran.
    fn response(&self, model: &str) -> Option<PyResponse> {
        let k = self.data.result.responses.iter().position(|r| r.model.name() == model)?;
        let nodes = self.data.result.full.structure.nodes().len();
        Some(PyResponse { source: Source::Run(self.data.clone(), k), nodes })
    }

    /// summary.json's text, made without the GIL.
    fn summary_json(&self, py: Python<'_>) -> String {
        let data = self.data.clone();
        py.detach(move || {
            let mut summary = flexbeam::output::summary(&data.scenario, &data.result);
            if let Some(auto) = &data.auto {
                summary["auto"] = auto.clone();
            }
            summary.to_string()
        })
    }

    #[getter]
    fn nodes(&self) -> Vec<Vec<f64>> {
        self.data.result.full.structure.nodes().iter().map(|x| x.to_vec()).collect()
    }

    #[getter]
    fn beams<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let structure = &self.data.result.full.structure;
        let beams = PyDict::new(py);
        for k in 0..structure.beams().len() {
            beams.set_item(&structure.beam_names()[k], structure.beam_nodes(k).to_vec())?;
        }
        Ok(beams)
    }

    #[getter]
    fn failed(&self) -> Vec<String> {
        self.data.result.failed.iter().map(|e| e.to_string()).collect()
    }
}

/// A study level's response on its own (see [`PyResponse`]).
fn response_to_py(response: Response, structure: &flexbeam::model::structure::Structure) -> PyResponse {
    PyResponse { source: Source::Own(Box::new(response)), nodes: structure.nodes().len() }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRun>()?;
    m.add_class::<PyResponse>()?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError_>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError_>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
