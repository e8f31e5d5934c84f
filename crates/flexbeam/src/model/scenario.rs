//! The scenario file: its TOML format (`ScenarioFile`, exactly what the file holds) and its
//! validation into a ready-to-run [`Scenario`] (defaults filled, units checked). Every error names
//! the file, the key and what is wrong; TOML syntax and type errors also give line and column.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;

use crate::model::defaults;
use crate::model::motion::{HubBody, HubDrive, HubMotion, HubTranslation, LoadTerm, PerTerm, Pivot, Servo, Spin};
use crate::model::structure::Material;
use crate::model::structure::{Beam, Layout, Mount, PointMass, NODE_DOFS, SAME_STATION};
use crate::model::table;

/// How displacements are recovered from the linear solution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recovery {
    Linear,
    SecondOrder,
}

impl Recovery {
    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Recovery::Linear => "linear",
            Recovery::SecondOrder => "second-order",
        }
    }
}

/// `[material]` and the per-beam `material = { ... }` override. All keys optional.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    pub mass_per_length: Option<f64>,
    pub youngs_modulus: Option<f64>,
    pub area: Option<f64>,
    pub second_moment: Option<f64>,
}

/// One `[[beam]]`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct BeamFile {
    pub name: Option<String>,
    pub length: f64,
    pub angle_deg: f64,
    pub elements: Option<i64>,
    pub material: Option<MaterialFile>,
    /// `"hub"` or the name of an earlier beam.
    pub from: Option<String>,
    /// With `from = "hub"`: the clamp point in the hub frame, m.
    pub root: Option<Vec<f64>>,
    /// A closed frame (not supported: refused with the reason).
    pub to: Option<String>,
}

/// One `[[mass]]`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct MassFile {
    /// A beam's name.
    pub at: String,
    /// Arc length from that beam's root, m (default: its free end).
    pub s: Option<f64>,
    pub mass: f64,
    pub inertia: Option<f64>,
}

/// `[motion.hub]`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct HubFile {
    pub velocity: Option<Vec<f64>>,
    pub t_s: Option<f64>,
    pub acceleration: Option<Vec<f64>>,
}

/// `[motion]`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct MotionFile {
    pub profile: String,
    pub omega_s: Option<f64>,
    pub t_s: Option<f64>,
    /// `profile = "slew"`: the angle slewed through, deg.
    pub angle_deg: Option<f64>,
    /// `profile = "table"`: the CSV file, relative to the scenario file.
    pub file: Option<String>,
    /// `profile = "torque"`: `[[t, torque], ...]`, s and N m, each held until the next.
    pub torque_steps: Option<Vec<Vec<f64>>>,
    /// `profile = "servo"`: the gains (N m / rad, N m s / rad), the saturation (N m) and the
    /// reference motion, with the keys of `[motion]`.
    pub kp: Option<f64>,
    pub kd: Option<f64>,
    pub torque_limit: Option<f64>,
    pub reference: Option<Box<MotionFile>>,
    pub hub: Option<HubFile>,
}

/// `[hub]`: the hub as a body of its own.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct HubBodyFile {
    /// kg m^2, about the hub centre.
    pub inertia: Option<f64>,
    /// `"fixed"` (turns about its centre) or `"free"` (floats in the plane).
    pub pivot: Option<String>,
    /// kg, for a free hub.
    pub mass: Option<f64>,
}

/// `[environment]`.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentFile {
    /// Inertial frame, m/s^2.
    pub gravity: Option<Vec<f64>>,
}

/// `[damping]`.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct DampingFile {
    pub alpha: Option<f64>,
    pub beta: Option<f64>,
    pub ratio: Option<f64>,
    pub at_rad_s: Option<Vec<f64>>,
}

/// `[initial]`.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct InitialFile {
    pub state: Option<String>,
}

/// `[simulation]`.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct SimulationFile {
    pub model: Option<String>,
    pub tolerance: Option<f64>,
    pub max_time_s: Option<f64>,
    pub t_end: Option<f64>,
    pub dt: Option<f64>,
    pub models: Option<Vec<String>>,
    pub modes: Option<i64>,
    pub correction_modes: Option<bool>,
    pub stiffening: Option<bool>,
    pub rho_infinity: Option<f64>,
    pub step_tolerance: Option<f64>,
}

/// `[output]`.
#[derive(Debug, Default, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct OutputFile {
    pub sample_dt: Option<f64>,
    pub recovery: Option<String>,
    pub shape: Option<bool>,
}

/// The scenario file exactly as written.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: Option<String>,
    pub description: Option<String>,
    pub material: Option<MaterialFile>,
    #[serde(default)]
    pub beam: Vec<BeamFile>,
    #[serde(default)]
    pub mass: Vec<MassFile>,
    pub motion: MotionFile,
    pub hub: Option<HubBodyFile>,
    pub environment: Option<EnvironmentFile>,
    pub damping: Option<DampingFile>,
    pub initial: Option<InitialFile>,
    pub simulation: Option<SimulationFile>,
    pub output: Option<OutputFile>,
}

/// Which model of the scene to integrate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ModelKind {
    /// Every finite element DOF.
    Full,
    /// The lowest `modes` modes of (K, M).
    Reduced,
    /// The geometrically nonlinear (corotational) reference model.
    Nonlinear,
}

impl ModelKind {
    pub const ALL: [ModelKind; 3] = [ModelKind::Full, ModelKind::Reduced, ModelKind::Nonlinear];
    /// Most accurate first: the geometrically nonlinear model, the full linear one, the reduced one.
    pub const BY_ACCURACY: [ModelKind; 3] = [ModelKind::Nonlinear, ModelKind::Full, ModelKind::Reduced];

    /// The name used in scenario files, file names and tables.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Full => "full",
            ModelKind::Reduced => "reduced",
            ModelKind::Nonlinear => "nonlinear",
        }
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `[simulation]`, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulation {
    /// End time, s.
    pub t_end: f64,
    /// Time step, s.
    pub dt: f64,
    /// `t_end / dt`.
    pub steps: usize,
    /// In the order given, without repeats.
    pub models: Vec<ModelKind>,
    /// Size of the reduced model.
    pub modes: usize,
    /// Add the static responses to the active unit loads to the reduced basis.
    pub correction_modes: bool,
    /// Motion-induced stiffening on (the paper's model) or off (conventional linear model).
    pub stiffening: bool,
    /// The nonlinear model's time scheme: generalized-alpha with this high-frequency spectral
    /// radius (a file without `rho_infinity`: [`defaults::RHO_INFINITY`]), or Newmark's average
    /// acceleration when `None` (for programs; no file asks for it).
    pub rho_infinity: Option<f64>,
    /// The nonlinear model's step adapts to keep the error it adds to the displacements over
    /// the run below this, m (`dt` is then its largest step); None: the fixed step `dt`.
    pub step_tolerance: Option<f64>,
}

/// `[output]`, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Time between CSV rows, s.
    pub sample_dt: f64,
    /// `sample_dt / dt`.
    pub sample_every: usize,
    /// How beam-end displacements are recovered from the solution.
    pub recovery: Recovery,
    /// `output.shape = true`: write `shape.csv`, every node at every sample.
    pub shape: bool,
    /// Samples between the recorded frames of the deformed shape; `None`: no shape recorded.
    /// `output.shape` records every sample; a report asks for enough frames to animate.
    pub shape_every: Option<usize>,
}

/// `model = "auto"`: what flexbeam is to choose, and the accuracy it must deliver.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoRequest {
    /// Largest tip-deflection error allowed, relative to its peak.
    pub tolerance: f64,
    /// Which values the file gave (those are respected): elements per beam, dt, modes, stiffening.
    pub elements_given: Vec<bool>,
    pub dt_given: bool,
    pub modes_given: bool,
    pub stiffening_given: bool,
    /// `simulation.models` given: the candidates flexbeam chooses among (else all three).
    pub models_given: bool,
    /// `simulation.rho_infinity` given: the nonlinear model's scheme is kept.
    pub rho_given: bool,
    /// The longest the chosen model's run may take, s (predicted from the planning runs):
    /// refinements predicted to take longer are not tried. None: no limit.
    pub max_time_s: Option<f64>,
}

/// `[damping]`, validated: structural damping `C = alpha M + beta K` of the elastic motion
/// relative to the hub frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DampingRequest {
    /// The Rayleigh pair as given: alpha (1/s), beta (s).
    Rayleigh { alpha: f64, beta: f64 },
    /// The pair that gives the damping ratio `zeta` at two frequencies, rad/s: those given, else
    /// the two lowest distinct natural frequencies of the non-rotating structure (resolved when
    /// the model is built).
    Ratio { zeta: f64, at: Option<[f64; 2]> },
}

/// `[initial]`, validated: the elastic state at t = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum InitialState {
    /// Undeformed, at rest in the hub frame.
    #[default]
    Rest,
    /// The static equilibrium under the loads at t = 0, at rest in the hub frame.
    Static,
}

impl InitialState {
    pub fn name(self) -> &'static str {
        match self {
            InitialState::Rest => "rest",
            InitialState::Static => "static",
        }
    }
}

/// A validated scenario, ready to build and run.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Names the results folder.
    pub name: String,
    pub description: Option<String>,
    /// The structure: beams, their mounts and names, point masses.
    pub layout: Layout,
    /// The prescribed hub motion and gravity (no spin when the hub is a body).
    pub motion: HubMotion,
    /// The hub as a body driven by a torque (`[hub]`, `profile = "torque"`); `None`: its motion
    /// is prescribed.
    pub hub: Option<HubBody>,
    pub damping: Option<DampingRequest>,
    pub initial: InitialState,
    pub simulation: Simulation,
    pub output: Output,
    /// Present when the file asks flexbeam to choose the model (`simulation.model = "auto"`); the
    /// values above are then placeholders until [`crate::study::auto::plan`] fills them in.
    pub auto: Option<AutoRequest>,
    /// A fingerprint of the text the scenario was read from (FNV-1a, 64 bits, in hex): the files
    /// of a study carry it, and the report shows only studies of the text it reports.
    pub source: String,
}

/// FNV-1a (64 bits) of `text`, in 16 hex digits.
pub fn fingerprint(text: &str) -> String {
    let hash =
        text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3));
    format!("{hash:016x}")
}

/// What is wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// `reason` is part of the message (not an error source, which would print it twice).
    #[error("{file}: cannot read: {reason}")]
    Read { file: PathBuf, reason: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: {key}: {problem}")]
    Invalid { file: PathBuf, key: String, problem: String },
}

/// Largest hub rotation per time step that the time grid is taken to resolve, rad.
pub const MAX_TURN_PER_STEP: f64 = 0.5;

/// Largest ratio of element lengths in one model (see `Validator::conditioning`).
pub const MAX_ELEMENT_LENGTH_RATIO: f64 = 1e3;

/// The largest model flexbeam agrees to build, in bytes of working memory.
pub(crate) const MEMORY_LIMIT_BYTES: f64 = 8.0 * 1024.0 * 1024.0 * 1024.0;

/// Working memory of a full model whose matrices have half-bandwidth `w`, bytes per DOF: nine
/// band matrices of width `2 w + 1`, the block LU and its operand (as narrow as a chain's, 16
/// numbers each, in any tree) and the time loop's 3 x 3 block copies (about 100 numbers).
fn full_model_bytes_per_dof(w: usize) -> f64 {
    (9.0 * (2 * w + 1) as f64 + 16.0 + 16.0 + 100.0) * 8.0
}

impl Scenario {
    /// Which load coefficients the run can make non-zero: the motion's, and where the hub is a
    /// body, its turning's (and its centre's acceleration, where it floats).
    pub fn active_loads(&self) -> PerTerm<bool> {
        let mut active = self.motion.active_loads();
        if let Some(body) = &self.hub {
            active[LoadTerm::SpinAcceleration] = true;
            active[LoadTerm::SpinSquared] = true;
            if body.floats() {
                active[LoadTerm::HubX] = true;
                active[LoadTerm::HubY] = true;
            }
        }
        active
    }

    /// Reads and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        if path.is_dir() {
            return Err(ScenarioError::Read {
                file: path.to_owned(),
                reason: std::io::Error::other("is a directory, not a scenario file"),
            });
        }
        let text =
            std::fs::read_to_string(path).map_err(|reason| ScenarioError::Read { file: path.to_owned(), reason })?;
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scenario".into());
        Scenario::from_toml(&text, path, &stem)
    }

    /// Parses and validates scenario text; `file` names it in errors, `default_name` is used
    /// when the file has no `name`.
    pub fn from_toml(text: &str, file: &Path, default_name: &str) -> Result<Scenario, ScenarioError> {
        let raw: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            file: file.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        let mut scenario = Validator { file }.scenario(raw, default_name)?;
        scenario.source = fingerprint(text);
        Ok(scenario)
    }

    /// Free DOFs of the full model.
    pub fn dofs(&self) -> usize {
        self.layout.dofs()
    }

    /// Number of CSV rows.
    pub fn samples(&self) -> usize {
        self.simulation.steps / self.output.sample_every + 1
    }

    /// The same scenario with time step `dt`; `t_end` and `sample_dt` must stay whole numbers of
    /// steps. Errors name `key` (where dt came from) and the scenario's name, not its file.
    pub(crate) fn with_dt(&self, dt: f64, key: &str) -> Result<Scenario, ScenarioError> {
        let v = Validator { file: Path::new(&self.name) };
        let dt = v.positive(key, dt)?;
        let mut s = self.clone();
        s.simulation.dt = dt;
        let divides = |name: &str, value: f64| {
            v.steps_of(key, value, dt)
                .map_err(|_| v.invalid(key, format!("{dt} s does not divide {name} = {value} s into whole steps")))
        };
        s.simulation.steps = divides("simulation.t_end", self.simulation.t_end)?;
        s.output.sample_every = divides("output.sample_dt", self.output.sample_dt)?;
        Ok(s)
    }

    /// The same scenario with `elements` on beam 1 and every other beam meshed at the same
    /// element size (rounded up, at least one element).
    pub(crate) fn with_mesh(&self, elements: usize) -> Scenario {
        let mut s = self.clone();
        let h = self.layout.beams[0].length / elements.max(1) as f64;
        for (k, beam) in s.layout.beams.iter_mut().enumerate() {
            beam.elements = if k == 0 { elements.max(1) } else { ((beam.length / h) - 1e-9).ceil().max(1.0) as usize };
        }
        s
    }

    /// The same scenario at a fixed step (no `simulation.step_tolerance`).
    pub(crate) fn with_fixed_step(&self) -> Scenario {
        let mut s = self.clone();
        s.simulation.step_tolerance = None;
        s
    }

    /// The same scenario with stiffening on or off.
    pub fn with_stiffening(&self, on: bool) -> Scenario {
        let mut s = self.clone();
        s.simulation.stiffening = on;
        s
    }

    /// The same scenario with the nonlinear model's generalized-alpha spectral radius (None: the
    /// trapezoidal rule).
    pub(crate) fn with_rho_infinity(&self, rho_infinity: Option<f64>) -> Scenario {
        let mut s = self.clone();
        s.simulation.rho_infinity = rho_infinity;
        s
    }

    /// The same scenario with another reduced basis.
    pub fn with_basis(&self, modes: usize, correction_modes: bool) -> Scenario {
        let mut s = self.clone();
        s.simulation.modes = modes.clamp(1, self.dofs());
        s.simulation.correction_modes = correction_modes;
        s
    }

    /// The same scenario with another output recovery.
    pub(crate) fn with_recovery(&self, recovery: Recovery) -> Scenario {
        let mut s = self.clone();
        s.output.recovery = recovery;
        s
    }

    /// The same scenario running only `models`.
    pub fn with_models(&self, models: &[ModelKind]) -> Scenario {
        let mut s = self.clone();
        s.simulation.models = models.to_vec();
        s
    }
}

struct Validator<'a> {
    file: &'a Path,
}

type Checked<T> = Result<T, ScenarioError>;

impl Validator<'_> {
    fn invalid(&self, key: impl Into<String>, problem: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid { file: self.file.to_owned(), key: key.into(), problem: problem.into() }
    }

    fn finite(&self, key: &str, value: f64) -> Checked<f64> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.invalid(key, format!("must be a finite number, got {}", shown(value))))
        }
    }

    fn positive(&self, key: &str, value: f64) -> Checked<f64> {
        if self.finite(key, value)? > 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(key, format!("must be positive, got {}", shown(value))))
        }
    }

    /// Two finite numbers `[x, y]`.
    fn pair(&self, key: &str, values: &[f64], unit: &str) -> Checked<[f64; 2]> {
        if values.len() != 2 {
            return Err(self.invalid(key, format!("must be two numbers [x, y] in {unit}, got {} values", values.len())));
        }
        Ok([self.finite(key, values[0])?, self.finite(key, values[1])?])
    }

    fn material(&self, prefix: &str, base: Material, raw: Option<MaterialFile>) -> Checked<Material> {
        let raw = raw.unwrap_or_default();
        let pick = |key: &str, given: Option<f64>, default: f64| match given {
            Some(v) => self.positive(&format!("{prefix}.{key}"), v),
            None => Ok(default),
        };
        Ok(Material {
            mass_per_length: pick("mass_per_length", raw.mass_per_length, base.mass_per_length)?,
            youngs_modulus: pick("youngs_modulus", raw.youngs_modulus, base.youngs_modulus)?,
            area: pick("area", raw.area, base.area)?,
            second_moment: pick("second_moment", raw.second_moment, base.second_moment)?,
        })
    }

    /// A whole multiple of `dt`: `value / dt` within 1e-6 of an integer.
    fn steps_of(&self, key: &str, value: f64, dt: f64) -> Checked<usize> {
        let ratio = value / dt;
        let whole = ratio.round();
        if ratio > 1e12 {
            return Err(
                self.invalid(key, format!("{value} s is {ratio:.3e} steps of dt = {dt} s; at most 1e12 are allowed"))
            );
        }
        if whole < 1.0 || (ratio - whole).abs() > 1e-6 * whole.max(1.0) {
            return Err(self.invalid(
                key,
                format!("must be a whole number of time steps dt = {dt} s, got {value} s ({ratio:.4} steps)"),
            ));
        }
        Ok(whole as usize)
    }

    fn scenario(&self, raw: ScenarioFile, default_name: &str) -> Checked<Scenario> {
        let name = self.name(raw.name, default_name)?;
        let sim_raw = raw.simulation.unwrap_or_default();
        let auto = self.auto_asked(&sim_raw)?;
        let material = self.material("material", defaults::MATERIAL, raw.material)?;
        if raw.beam.is_empty() {
            return Err(self.invalid("beam", "the structure needs at least one [[beam]]"));
        }
        let elements_given: Vec<bool> = raw.beam.iter().map(|b| b.elements.is_some()).collect();
        let layout = self.layout(raw.beam, raw.mass, material, auto)?;
        self.fits_in_memory(&layout)?;
        self.conditioning(&layout)?;

        let (hub, reference_end) = self.hub_body(raw.hub, &raw.motion)?;
        let (mut motion, t_table) = self.motion(raw.motion, "motion")?;
        let t_table = t_table.or(reference_end);
        motion.gravity = match raw.environment.unwrap_or_default().gravity {
            Some(g) => self.pair("environment.gravity", &g, "m/s^2")?,
            None => [0.0, 0.0],
        };
        let damping = self.damping(raw.damping)?;
        let initial = self.initial(raw.initial.unwrap_or_default())?;
        let auto = if auto { Some(self.auto_request(&sim_raw, elements_given)?) } else { None };
        // With model = "auto" the mesh is not known yet: modes are checked against it once chosen.
        let simulation = self.simulation(sim_raw, if auto.is_some() { usize::MAX } else { layout.dofs() })?;
        if let Some(t_last) = t_table {
            if simulation.t_end > t_last * (1.0 + 1e-12) {
                return Err(self.invalid(
                    "simulation.t_end",
                    format!(
                        "{} s runs beyond the motion table, which ends at {t_last} s: extend the table or \
                        shorten the run",
                        simulation.t_end
                    ),
                ));
            }
        }
        self.resolvable(&motion, &simulation, &layout)?;
        self.adaptive_step(&simulation, hub.is_some(), auto.is_some())?;
        if let Some(hub) = &hub {
            self.switches_on_grid(hub, &simulation)?;
            if hub.floats() && initial == InitialState::Static {
                return Err(self.invalid(
                    "initial.state",
                    "a free hub (hub.pivot = \"free\") has no static equilibrium: nothing holds it up against \
                    gravity, and without gravity it starts at rest anyway; use \"rest\"",
                ));
            }
        }
        let output = self.output(raw.output.unwrap_or_default(), &simulation)?;
        self.samples_fit_in_memory(&layout, &simulation, &output)?;
        Ok(Scenario {
            name,
            description: raw.description,
            layout,
            motion,
            hub,
            damping,
            initial,
            simulation,
            output,
            auto,
            source: String::new(),
        })
    }

    /// Refuses `simulation.step_tolerance` where no model would adapt its step: only the
    /// nonlinear model does, on a prescribed hub motion, with the step given (not planned).
    fn adaptive_step(&self, simulation: &Simulation, hub_body: bool, auto: bool) -> Checked<()> {
        let key = "simulation.step_tolerance";
        if simulation.step_tolerance.is_none() {
            return Ok(());
        }
        if !simulation.models.contains(&ModelKind::Nonlinear) {
            return Err(self.invalid(key, "only the nonlinear model adapts its step: add \"nonlinear\" to models"));
        }
        if hub_body {
            return Err(
                self.invalid(key, "the adaptive step is not available with a hub body ([hub]) yet; give dt alone")
            );
        }
        if auto {
            return Err(self.invalid(key, "model = \"auto\" chooses the step itself; leave step_tolerance out"));
        }
        Ok(())
    }

    /// `[hub]` and its drive: a hub body for `profile = "torque"` or `"servo"`, none otherwise;
    /// with the end of a servo's reference table, if it has one.
    fn hub_body(&self, raw: Option<HubBodyFile>, motion: &MotionFile) -> Checked<(Option<HubBody>, Option<f64>)> {
        let profile = motion.profile.as_str();
        let torque = profile == "torque" || profile == "servo";
        let Some(hub) = raw else {
            if torque {
                return Err(self.invalid(
                    "hub.inertia",
                    format!("is required by profile {profile:?} (kg m^2, about the hub centre)"),
                ));
            }
            return Ok((None, None));
        };
        if !torque {
            return Err(self.invalid(
                "hub",
                format!(
                    "a hub with inertia of its own is turned by profile \"torque\" or \"servo\"; with profile {:?} \
                    the hub turns as prescribed whatever its inertia: leave [hub] out",
                    motion.profile
                ),
            ));
        }
        let pivot = match (hub.pivot.as_deref(), hub.mass) {
            (None | Some("fixed"), None) => Pivot::Fixed,
            (None | Some("fixed"), Some(_)) => {
                return Err(
                    self.invalid("hub.mass", "is read with pivot = \"free\" only (a fixed hub does not translate)")
                )
            }
            (Some("free"), Some(mass)) => Pivot::Free { mass: self.positive("hub.mass", mass)? },
            (Some("free"), None) => {
                return Err(self.invalid("hub.mass", "is required by pivot = \"free\" (kg, the hub's own mass)"))
            }
            (Some(other), _) => {
                return Err(
                    self.invalid("hub.pivot", format!("unknown pivot {other:?}; expected \"fixed\" or \"free\""))
                )
            }
        };
        let inertia = match hub.inertia {
            Some(j) => self.positive("hub.inertia", j)?,
            None => {
                return Err(self.invalid(
                    "hub.inertia",
                    format!("is required by profile {profile:?} (kg m^2, about the hub centre)"),
                ))
            }
        };
        if profile == "servo" {
            let (servo, table_end) = self.servo(motion)?;
            return Ok((Some(HubBody { inertia, pivot, drive: HubDrive::Servo(servo), force: None }), table_end));
        }
        let rows = match (&motion.torque_steps, &motion.file) {
            (Some(rows), None) => rows,
            (None, Some(file)) => {
                let path = self.file.parent().unwrap_or(Path::new("")).join(file);
                let table = table::read_torque(&path).map_err(|problem| self.invalid("motion.file", problem))?;
                if table.force.is_some() && pivot == Pivot::Fixed {
                    return Err(self.invalid(
                        "motion.file",
                        "force_x and force_y push a free hub's centre (hub.pivot = \"free\"); a fixed pivot takes \
                        any force: leave them out",
                    ));
                }
                let (drive, force) = (HubDrive::Table(Arc::new(table.torque)), table.force.map(Arc::new));
                return Ok((Some(HubBody { inertia, pivot, drive, force }), Some(table.t_last)));
            }
            (Some(_), Some(_)) => {
                return Err(self.invalid("motion.file", "give either torque_steps or a torque table (file), not both"))
            }
            (None, None) => {
                return Err(self.invalid(
                    "motion.torque_steps",
                    "is required by profile \"torque\": [[t, torque], ...] in s and N m, each held until the next \
                    (or file = \"torque.csv\", a table of t and torque)",
                ))
            }
        };
        let mut steps = Vec::with_capacity(rows.len());
        for (i, row) in rows.iter().enumerate() {
            let key = format!("motion.torque_steps[{}]", i + 1);
            let [t, tau] = row[..] else {
                return Err(
                    self.invalid(key, format!("must be two numbers [t, torque] (s, N m), got {} numbers", row.len()))
                );
            };
            if !(t.is_finite() && t >= 0.0 && tau.is_finite()) {
                return Err(
                    self.invalid(key, format!("must be a time of at least 0 s and a finite torque, got [{t}, {tau}]"))
                );
            }
            if steps.last().is_some_and(|&(before, _)| t <= before) {
                return Err(
                    self.invalid(key, format!("times must increase: {t} s follows {} s", steps[steps.len() - 1].0))
                );
            }
            steps.push((t, tau));
        }
        if steps.is_empty() {
            return Err(self.invalid("motion.torque_steps", "must list at least one [t, torque]"));
        }
        Ok((Some(HubBody { inertia, pivot, drive: HubDrive::Steps(steps), force: None }), None))
    }

    /// `profile = "servo"`: its gains, its saturation and its reference motion, with the end of
    /// the reference's table, if it is one.
    fn servo(&self, motion: &MotionFile) -> Checked<(Servo, Option<f64>)> {
        let gain = |key: &str, value: Option<f64>, unit: &str| -> Checked<f64> {
            let key = format!("motion.{key}");
            match value {
                None => Err(self.invalid(key, format!("is required by profile \"servo\" ({unit})"))),
                Some(v) if self.finite(&key, v)? < 0.0 => {
                    Err(self.invalid(key, format!("must not be negative, got {}", shown(v))))
                }
                Some(v) => Ok(v),
            }
        };
        let kp = gain("kp", motion.kp, "N m / rad, the stiffness of the servo")?;
        if kp == 0.0 {
            return Err(self.invalid("motion.kp", "must be positive: with kp = 0 the servo holds no angle"));
        }
        let kd = gain("kd", motion.kd, "N m s / rad, its damping")?;
        let limit = motion.torque_limit.map(|l| self.positive("motion.torque_limit", l)).transpose()?;
        let Some(reference) = motion.reference.clone() else {
            return Err(self.invalid(
                "motion.reference",
                "is required by profile \"servo\": [motion.reference] with the keys of a prescribed [motion] \
                (profile = \"slew\", \"spin-up\", \"table\", ...)",
            ));
        };
        let (reference, table_end) = self.motion(*reference, "motion.reference")?;
        Ok((Servo { kp, kd, limit, reference: reference.spin }, table_end))
    }

    /// Every torque switch on the step grid: a run restarts there with the accelerations of the
    /// new torque, and a switch inside a step would be taken a fraction of a step late or early.
    fn switches_on_grid(&self, hub: &HubBody, simulation: &Simulation) -> Checked<()> {
        let dt = simulation.dt;
        let HubDrive::Steps(steps) = &hub.drive else { return Ok(()) };
        for (i, t) in steps.iter().map(|(t, _)| *t).enumerate() {
            let steps = t / dt;
            if (steps - steps.round()).abs() > 1e-6 {
                return Err(self.invalid(
                    format!("motion.torque_steps[{}]", i + 1),
                    format!(
                        "the switch at {} s falls inside a time step of simulation.dt = {} s: put it on the \
                        step grid (a multiple of dt), where the run restarts with the new torque",
                        shown(t),
                        shown(dt)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `name`, which names the results folder (by default the file's stem).
    fn name(&self, raw: Option<String>, default_name: &str) -> Checked<String> {
        match raw {
            Some(n) if n.trim().is_empty() => Err(self.invalid("name", "must not be empty")),
            Some(n) if n.contains(['/', '\\']) || n == "." || n == ".." => {
                Err(self
                    .invalid("name", format!("names a results folder, so it cannot contain path separators: {n:?}")))
            }
            Some(n) => Ok(n),
            None => Ok(default_name.to_owned()),
        }
    }

    /// Whether `simulation.model` asks flexbeam to choose the model; the keys only that uses
    /// are refused otherwise.
    fn auto_asked(&self, sim: &SimulationFile) -> Checked<bool> {
        match sim.model.as_deref() {
            None | Some("given") => {
                if sim.tolerance.is_some() {
                    return Err(self.invalid("simulation.tolerance", "only applies with simulation.model = \"auto\""));
                }
                if sim.max_time_s.is_some() {
                    return Err(self.invalid("simulation.max_time_s", "only applies with simulation.model = \"auto\""));
                }
                Ok(false)
            }
            Some("auto") => Ok(true),
            Some(other) => {
                Err(self
                    .invalid("simulation.model", format!("unknown value {other:?}; expected \"auto\" or \"given\"")))
            }
        }
    }

    /// What `model = "auto"` may choose: the tolerance, and which values the file fixed.
    fn auto_request(&self, sim: &SimulationFile, elements_given: Vec<bool>) -> Checked<AutoRequest> {
        let tolerance = self.positive("simulation.tolerance", sim.tolerance.unwrap_or(defaults::TOLERANCE))?;
        if tolerance >= 1.0 {
            return Err(self.invalid(
                "simulation.tolerance",
                format!("is relative to the peak deflection and must be below 1, got {tolerance}"),
            ));
        }
        Ok(AutoRequest {
            tolerance,
            elements_given,
            dt_given: sim.dt.is_some(),
            modes_given: sim.modes.is_some(),
            stiffening_given: sim.stiffening.is_some(),
            models_given: sim.models.is_some(),
            rho_given: sim.rho_infinity.is_some(),
            max_time_s: sim.max_time_s.map(|t| self.positive("simulation.max_time_s", t)).transpose()?,
        })
    }

    /// `[initial] state`.
    fn initial(&self, raw: InitialFile) -> Checked<InitialState> {
        match raw.state.as_deref() {
            None | Some("rest") => Ok(InitialState::Rest),
            Some("static") => Ok(InitialState::Static),
            Some(other) => {
                Err(self.invalid("initial.state", format!("unknown state {other:?}; expected \"rest\" or \"static\"")))
            }
        }
    }

    /// Refuses a mesh whose full model would not fit in [`MEMORY_LIMIT_BYTES`]: its band
    /// matrices grow with the bandwidth, which a branch listed after a long sibling widens.
    fn fits_in_memory(&self, layout: &Layout) -> Checked<()> {
        let elements = layout.element_count();
        let w = layout.half_bandwidth();
        let dofs = layout.dofs() as f64;
        let bytes = dofs * full_model_bytes_per_dof(w);
        if bytes <= MEMORY_LIMIT_BYTES {
            return Ok(());
        }
        let narrow = dofs * full_model_bytes_per_dof(2 * NODE_DOFS - 1);
        let hint = if narrow <= MEMORY_LIMIT_BYTES {
            format!(
                "; its matrices are {w} DOFs wide either side of the diagonal because a branch is listed after a \
                 long sibling: list the longest branch of each junction last"
            )
        } else {
            String::new()
        };
        Err(self.invalid(
            "beam.elements",
            format!(
                "{elements} elements ({dofs:.3e} DOFs) would need about {} of memory; the limit is {}{hint}",
                human_bytes(bytes),
                human_bytes(MEMORY_LIMIT_BYTES)
            ),
        ))
    }

    /// Refuses a run whose samples would not fit in memory. Per sample: t, two values per point,
    /// three section loads per beam, and with `output.shape` two per node.
    fn samples_fit_in_memory(&self, layout: &Layout, simulation: &Simulation, output: &Output) -> Checked<()> {
        let nodes = if output.shape { layout.element_count() + layout.beams.len() } else { 0 };
        let per_sample = 1.0
            + 2.0 * (layout.beams.len() + layout.masses.len()) as f64
            + 3.0 * layout.beams.len() as f64
            + 2.0 * nodes as f64;
        let rows_bytes = (simulation.steps / output.sample_every + 1) as f64 * per_sample * 8.0;
        if rows_bytes > MEMORY_LIMIT_BYTES {
            return Err(self.invalid(
                "output.sample_dt",
                format!("the CSV would hold {} of samples; raise sample_dt", human_bytes(rows_bytes)),
            ));
        }
        Ok(())
    }

    /// The `[[beam]]` and `[[mass]]` tables as a layout: names, mounts, meshes and point masses,
    /// each checked.
    fn layout(&self, raw: Vec<BeamFile>, raw_masses: Vec<MassFile>, material: Material, auto: bool) -> Checked<Layout> {
        let mut layout = Layout { beams: Vec::new(), mounts: Vec::new(), names: Vec::new(), masses: Vec::new() };
        let all_names: Vec<Option<String>> = raw.iter().map(|b| b.name.clone()).collect();
        for (i, b) in raw.into_iter().enumerate() {
            let key = |k: &str| format!("beam[{}].{k}", i + 1);
            let name = self.beam_name(i, b.name.clone(), &layout.names)?;
            if let Some(to) = &b.to {
                return Err(self.invalid(
                    key("to"),
                    format!(
                        "closed frames are not supported: beam {} cannot be welded back to {to:?}; only trees of \
                        beams are",
                        i + 1
                    ),
                ));
            }
            let length = self.positive(&key("length"), b.length)?;
            let angle = self.finite(&key("angle_deg"), b.angle_deg)?.to_radians();
            let elements = match b.elements {
                Some(n) if n < 1 => return Err(self.invalid(key("elements"), format!("must be at least 1, got {n}"))),
                Some(n) => n,
                None if auto => 1,
                None => {
                    return Err(self
                        .invalid(key("elements"), "is required (or let flexbeam choose: simulation.model = \"auto\")"))
                }
            };
            let mount = self.mount(i, &b, &name, &layout.names, &all_names)?;
            let material = self.material(&key("material"), material, b.material)?;
            layout.beams.push(Beam { length, angle, elements: elements as usize, material });
            layout.mounts.push(mount);
            layout.names.push(name);
        }
        for (i, m) in raw_masses.into_iter().enumerate() {
            let mass = self.point_mass(i, m, &layout)?;
            layout.masses.push(mass);
        }
        Ok(layout)
    }

    /// Beam i's `name` (by default `beam<i+1>`): an identifier, not "hub", not one of the
    /// `earlier` beams'.
    fn beam_name(&self, i: usize, raw: Option<String>, earlier: &[String]) -> Checked<String> {
        let key = format!("beam[{}].name", i + 1);
        let name = match raw {
            None => format!("beam{}", i + 1),
            Some(n) if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') => {
                return Err(
                    self.invalid(key, format!("must be letters, digits and _ (it names output columns), got {n:?}"))
                )
            }
            Some(n) if n == "hub" => {
                return Err(self.invalid(key, "\"hub\" names the hub (from = \"hub\"); choose another name"))
            }
            Some(n) => n,
        };
        if let Some(k) = earlier.iter().position(|other| *other == name) {
            return Err(self.invalid(key, format!("{name:?} is already the name of beam {}", k + 1)));
        }
        Ok(name)
    }

    /// Where beam i (`name`) is mounted: `from` and `root`. By default the first beam is clamped
    /// at the hub's centre, a later one welded to the free end of the beam before it; a beam
    /// named in `from` must be one of the `earlier` ones (`all_names`: every beam's, for the error).
    fn mount(
        &self,
        i: usize,
        b: &BeamFile,
        name: &str,
        earlier: &[String],
        all_names: &[Option<String>],
    ) -> Checked<Mount> {
        let key = |k: &str| format!("beam[{}].{k}", i + 1);
        let parent = match b.from.as_deref() {
            None if i > 0 => {
                if b.root.is_some() {
                    return Err(self.invalid(
                        key("root"),
                        "only applies to a beam clamped to the hub: add from = \
                        \"hub\" (by default a later beam is welded to the one before)",
                    ));
                }
                return Ok(Mount::Beam(i - 1));
            }
            None | Some("hub") => {
                let root = b.root.as_ref().map(|r| self.pair(&key("root"), r, "m")).transpose()?;
                return Ok(Mount::Hub { root: root.unwrap_or([0.0, 0.0]) });
            }
            Some(parent) => parent,
        };
        if b.root.is_some() {
            return Err(self.invalid(
                key("root"),
                format!("only applies to a beam with from = \"hub\"; this one is welded to {parent:?}"),
            ));
        }
        match earlier.iter().position(|n| n == parent) {
            Some(k) => Ok(Mount::Beam(k)),
            None if parent == name => Err(self.invalid(key("from"), "a beam cannot be welded to itself")),
            None if all_names.iter().skip(i + 1).any(|n| n.as_deref() == Some(parent)) => Err(self.invalid(
                key("from"),
                format!(
                    "names beam {parent:?}, which comes later in the file: a beam is welded to one listed before \
                    it (this also rules out cycles)"
                ),
            )),
            None => Err(self
                .invalid(key("from"), format!("no beam is named {parent:?}; expected \"hub\" or one of {earlier:?}"))),
        }
    }

    /// Point mass i: on a beam of `layout`, at `s` along it (by default its end).
    fn point_mass(&self, i: usize, m: MassFile, layout: &Layout) -> Checked<PointMass> {
        let key = |k: &str| format!("mass[{}].{k}", i + 1);
        let Some(beam) = layout.names.iter().position(|n| *n == m.at) else {
            return Err(
                self.invalid(key("at"), format!("no beam is named {:?}; the beams are {:?}", m.at, layout.names))
            );
        };
        let length = layout.beams[beam].length;
        let s = match m.s {
            None => length,
            Some(s) if self.finite(&key("s"), s)? < 0.0 || s > length * (1.0 + SAME_STATION) => {
                return Err(self.invalid(
                    key("s"),
                    format!("must lie on beam {:?}, between 0 and its length {length} m, got {}", m.at, shown(s)),
                ))
            }
            Some(s) => s.min(length),
        };
        let non_negative = |k: &str, v: f64| -> Checked<f64> {
            if self.finite(&key(k), v)? < 0.0 {
                Err(self.invalid(key(k), format!("must not be negative, got {}", shown(v))))
            } else {
                Ok(v)
            }
        };
        let mass = non_negative("mass", m.mass)?;
        let inertia = non_negative("inertia", m.inertia.unwrap_or(defaults::POINT_MASS_INERTIA))?;
        Ok(PointMass { beam, s, mass, inertia })
    }

    /// Refuses meshes whose element lengths differ by more than [`MAX_ELEMENT_LENGTH_RATIO`]:
    /// bending stiffness scales as EI / l^3, so the stiffness matrix would span more than 1e9 and
    /// its factorisation and modes lose the digits the results need.
    fn conditioning(&self, layout: &Layout) -> Checked<()> {
        let beams = &layout.beams;
        let h: Vec<f64> = beams.iter().map(|b| b.length / b.elements as f64).collect();
        // Every element's stiffness and mass terms must be representable numbers.
        for (k, (b, l)) in beams.iter().zip(&h).enumerate() {
            let m = b.material;
            let terms = [m.ei() / l.powi(3), m.ea() / l, m.mass_per_length * l, m.mass_per_length * l.powi(3)];
            if terms.iter().any(|t| !(1e-150..1e150).contains(t)) {
                return Err(self.invalid(
                    format!("beam[{}]", k + 1),
                    format!(
                        "elements of {} m with this material give stiffness and mass terms outside 1e-150..1e150, \
                         which double precision cannot solve with: check the units of length and material",
                        shown(*l)
                    ),
                ));
            }
        }
        let (short, long) =
            (0..h.len()).fold((0, 0), |(s, l), k| (if h[k] < h[s] { k } else { s }, if h[k] > h[l] { k } else { l }));
        let ratio = h[long] / h[short];
        if ratio > MAX_ELEMENT_LENGTH_RATIO {
            let needed = (beams[long].length / (h[short] * MAX_ELEMENT_LENGTH_RATIO)).ceil();
            return Err(self.invalid(
                format!("beam[{}].elements", long + 1),
                format!(
                    "element lengths range from {:.3e} m (beam {}) to {:.3e} m (beam {}), a ratio of {ratio:.1e}; \
                     above {MAX_ELEMENT_LENGTH_RATIO:e} the stiffness matrix is too ill-conditioned to solve \
                     reliably: give beam {} at least {needed} elements",
                    h[short],
                    short + 1,
                    h[long],
                    long + 1,
                    long + 1
                ),
            ));
        }
        // A point mass inside an element splits it; the shorter piece must not be too short.
        for (i, m) in layout.masses.iter().enumerate() {
            let stations = layout.stations(m.beam);
            let piece = stations
                .windows(2)
                .filter(|w| w[0] <= m.s + 1e-12 && m.s <= w[1] + 1e-12)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
            if h[long] / piece > MAX_ELEMENT_LENGTH_RATIO {
                return Err(self.invalid(
                    format!("mass[{}].s", i + 1),
                    format!(
                        "s = {} m splits an element of beam {:?} into a piece of {piece:.3e} m, {:.1e} times shorter \
                         than the longest element: put the mass at a node (a multiple of {} m) or mesh the beam so \
                         that one falls there",
                        m.s,
                        layout.names[m.beam],
                        h[long] / piece,
                        h[m.beam]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The time grid must resolve the motion, and its loads must be representable: the hub may
    /// turn by at most [`MAX_TURN_PER_STEP`] rad per step, and every inertia load must be finite.
    fn resolvable(&self, motion: &HubMotion, sim: &Simulation, layout: &Layout) -> Checked<()> {
        let w = motion.spin.peak_rate();
        if w * sim.dt > MAX_TURN_PER_STEP {
            return Err(self.invalid(
                "simulation.dt",
                format!(
                    "the hub turns by {:.3e} rad per step at omega_s = {} rad/s; at most {MAX_TURN_PER_STEP} rad per \
                     step can be resolved: use dt <= {:.3e} s",
                    w * sim.dt,
                    shown(w),
                    MAX_TURN_PER_STEP / w
                ),
            ));
        }
        let reach = layout.length_scale();
        let load = motion.peak_load(reach);
        if !(load * 1e6).is_finite() {
            let key = if motion.translation.as_ref().is_none_or(|t| t.peak_acceleration() < 1e300) {
                "motion.omega_s"
            } else {
                "motion.hub"
            };
            return Err(self.invalid(
                key,
                format!("the inertia loads of this motion are not representable (about {load:.1e} m/s^2)"),
            ));
        }
        Ok(())
    }

    /// `[motion]` as the hub's motion (no gravity yet) and, for a table, its last sample time.
    fn motion(&self, raw: MotionFile, prefix: &str) -> Checked<(HubMotion, Option<f64>)> {
        let profile = raw.profile.as_str();
        let omega_s = || match raw.omega_s {
            Some(w) => self.finite(&format!("{prefix}.omega_s"), w),
            None => {
                Err(self.invalid(format!("{prefix}.omega_s"), format!("is required by profile \"{profile}\" (rad/s)")))
            }
        };
        let t_s = || match raw.t_s {
            Some(t) => self.positive(&format!("{prefix}.t_s"), t),
            None => Err(self.invalid(format!("{prefix}.t_s"), format!("is required by profile \"{profile}\" (s)"))),
        };
        // Keys that only some profiles read.
        let only = |key: &str, given: bool, profiles: &[&str]| -> Checked<()> {
            if given && !profiles.contains(&profile) {
                let list = profiles.iter().map(|p| format!("{p:?}")).collect::<Vec<_>>().join(" and ");
                return Err(
                    self.invalid(format!("{prefix}.{key}"), format!("is only used by profile {list}, not {profile:?}"))
                );
            }
            Ok(())
        };
        const PROFILES: [&str; 7] = ["spin-up", "constant", "slew", "table", "none", "torque", "servo"];
        if !PROFILES.contains(&profile) {
            return Err(self.invalid(
                format!("{prefix}.profile"),
                format!(
                    "unknown profile {profile:?}; expected \"spin-up\", \"constant\", \"slew\", \"table\", \"none\", \
                    \"torque\" or \"servo\""
                ),
            ));
        }
        let hub_body = profile == "torque" || profile == "servo";
        if hub_body && prefix != "motion" {
            return Err(self.invalid(
                format!("{prefix}.profile"),
                format!("a servo's reference is a prescribed motion, not {profile:?}"),
            ));
        }
        only("omega_s", raw.omega_s.is_some(), &["spin-up", "constant"])?;
        only("t_s", raw.t_s.is_some(), &["spin-up", "slew"])?;
        only("angle_deg", raw.angle_deg.is_some(), &["slew"])?;
        only("file", raw.file.is_some(), &["table", "torque"])?;
        only("torque_steps", raw.torque_steps.is_some(), &["torque"])?;
        for (key, given) in [
            ("kp", raw.kp.is_some()),
            ("kd", raw.kd.is_some()),
            ("torque_limit", raw.torque_limit.is_some()),
            ("reference", raw.reference.is_some()),
        ] {
            only(key, given, &["servo"])?;
        }
        if raw.hub.is_some() && (hub_body || prefix != "motion") {
            return Err(self.invalid(
                format!("{prefix}.hub"),
                "a hub body's centre is held (hub.pivot = \"fixed\") or floats (\"free\"); it cannot also be moved \
                as prescribed",
            ));
        }
        let mut table_end = None;
        let mut table_translation = None;
        let spin = match profile {
            "spin-up" => Spin::SpinUp { omega_s: omega_s()?, t_s: t_s()? },
            "constant" => Spin::Constant { omega_s: omega_s()? },
            // The hub body's angle is a degree of freedom ([`HubBody`]): nothing is prescribed.
            "none" | "torque" | "servo" => Spin::None,
            "slew" => {
                let angle = match raw.angle_deg {
                    Some(a) => self.finite(&format!("{prefix}.angle_deg"), a)?.to_radians(),
                    None => {
                        return Err(self.invalid(format!("{prefix}.angle_deg"), "is required by profile \"slew\" (deg)"))
                    }
                };
                Spin::Slew { angle, t_s: t_s()? }
            }
            "table" => {
                let Some(file) = &raw.file else {
                    return Err(self.invalid(
                        format!("{prefix}.file"),
                        "is required by profile \"table\": a CSV file with \
                        columns t and angle_deg or omega (optionally x, y)",
                    ));
                };
                let path = self.file.parent().unwrap_or(Path::new("")).join(file);
                let table = table::read(&path).map_err(|problem| self.invalid(format!("{prefix}.file"), problem))?;
                table_end = Some(table.t_last);
                table_translation = table.translation;
                table.spin
            }
            _ => unreachable!("profiles checked above"),
        };
        let translation = self.hub_translation(raw.hub, table_translation, prefix)?;
        Ok((HubMotion::new(spin, translation), table_end))
    }

    /// `[motion.hub]`: a velocity ramp or a constant acceleration of the hub point, unless the
    /// motion table gives its position (`table_translation`).
    fn hub_translation(
        &self,
        hub: Option<HubFile>,
        table_translation: Option<HubTranslation>,
        prefix: &str,
    ) -> Checked<Option<HubTranslation>> {
        let translation = match hub {
            None => table_translation,
            Some(_) if table_translation.is_some() => {
                return Err(self.invalid(
                    format!("{prefix}.hub"),
                    "the table already gives the hub position (columns x, y): give one or the other",
                ))
            }
            Some(hub) => Some(match (hub.velocity, hub.t_s, hub.acceleration) {
                (Some(v), Some(t_s), None) => HubTranslation::Ramp {
                    velocity: self.pair(&format!("{prefix}.hub.velocity"), &v, "m/s")?,
                    t_s: self.positive(&format!("{prefix}.hub.t_s"), t_s)?,
                },
                (None, None, Some(a)) => HubTranslation::Accelerating {
                    acceleration: self.pair(&format!("{prefix}.hub.acceleration"), &a, "m/s^2")?,
                },
                _ => return Err(self.invalid(
                    format!("{prefix}.hub"),
                    "give either velocity = [V1, V2] with t_s (a velocity ramp) or acceleration = [a1, a2] (constant)",
                )),
            }),
        };
        Ok(translation)
    }

    /// `[damping]`: alpha and beta (both default 0), or a ratio, not both.
    fn damping(&self, raw: Option<DampingFile>) -> Checked<Option<DampingRequest>> {
        let Some(raw) = raw else { return Ok(None) };
        let non_negative = |key: &str, v: f64| -> Checked<f64> {
            if self.finite(key, v)? < 0.0 {
                Err(self.invalid(key, format!("must not be negative (damping dissipates), got {}", shown(v))))
            } else {
                Ok(v)
            }
        };
        if raw.at_rad_s.is_some() && raw.ratio.is_none() {
            return Err(self.invalid(
                "damping.at_rad_s",
                "names the two frequencies a damping ratio holds at; give ratio with it",
            ));
        }
        match (raw.alpha, raw.beta, raw.ratio) {
            (None, None, None) => Ok(None),
            (alpha, beta, None) => Ok(Some(DampingRequest::Rayleigh {
                alpha: non_negative("damping.alpha", alpha.unwrap_or(defaults::DAMPING_ALPHA))?,
                beta: non_negative("damping.beta", beta.unwrap_or(defaults::DAMPING_BETA))?,
            })),
            (None, None, Some(ratio)) => {
                let ratio = non_negative("damping.ratio", ratio)?;
                if ratio >= 1.0 {
                    return Err(self.invalid(
                        "damping.ratio",
                        format!(
                            "must be below 1 (1 is critical damping, where the modes no longer oscillate), got {}",
                            shown(ratio)
                        ),
                    ));
                }
                let at = match raw.at_rad_s {
                    None => None,
                    Some(w) => {
                        let [w1, w2] = self.pair("damping.at_rad_s", &w, "rad/s")?;
                        if !(w1 > 0.0 && w2 > w1) {
                            return Err(self.invalid(
                                "damping.at_rad_s",
                                format!("must be two frequencies 0 < w1 < w2, got [{}, {}]", shown(w1), shown(w2)),
                            ));
                        }
                        Some([w1, w2])
                    }
                };
                Ok(Some(DampingRequest::Ratio { zeta: ratio, at }))
            }
            _ => Err(self.invalid("damping.ratio", "give either ratio or the Rayleigh pair alpha, beta, not both")),
        }
    }

    fn simulation(&self, raw: SimulationFile, dofs: usize) -> Checked<Simulation> {
        let t_end = self.positive("simulation.t_end", raw.t_end.unwrap_or(defaults::T_END_S))?;
        let dt = self.positive("simulation.dt", raw.dt.unwrap_or(defaults::DT_S))?;
        if dt > t_end {
            return Err(self.invalid("simulation.dt", format!("must not exceed t_end = {t_end} s, got {dt} s")));
        }
        let steps = self.steps_of("simulation.t_end", t_end, dt)?;
        let names = raw.models.unwrap_or_else(|| defaults::MODELS.map(|m| m.name().to_owned()).to_vec());
        if names.is_empty() {
            return Err(self.invalid("simulation.models", "must name at least one model"));
        }
        let mut models = Vec::new();
        for name in &names {
            let kind = ModelKind::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
                self.invalid(
                    "simulation.models",
                    format!("unknown model {name:?}; expected \"full\", \"reduced\" or \"nonlinear\""),
                )
            })?;
            if models.contains(&kind) {
                return Err(self.invalid("simulation.models", format!("{name:?} is listed twice")));
            }
            models.push(kind);
        }
        let modes = raw.modes.unwrap_or(defaults::MODES as i64);
        if modes < 1 || modes as u64 > dofs as u64 {
            return Err(
                self.invalid("simulation.modes", format!("must be between 1 and the model's {dofs} DOFs, got {modes}"))
            );
        }
        let modes = modes as usize;
        let reduced_bytes = 12.0 * (modes as f64).powi(2) * 8.0;
        if models.contains(&ModelKind::Reduced) && reduced_bytes > MEMORY_LIMIT_BYTES {
            return Err(self.invalid(
                "simulation.modes",
                format!("{modes} modes would need about {} for the dense reduced matrices", human_bytes(reduced_bytes)),
            ));
        }
        Ok(Simulation {
            t_end,
            dt,
            steps,
            models,
            modes,
            correction_modes: raw.correction_modes.unwrap_or(defaults::CORRECTION_MODES),
            stiffening: raw.stiffening.unwrap_or(defaults::STIFFENING),
            rho_infinity: match raw.rho_infinity {
                None => Some(defaults::RHO_INFINITY),
                Some(rho) if (0.0..=1.0).contains(&self.finite("simulation.rho_infinity", rho)?) => Some(rho),
                Some(rho) => {
                    return Err(self.invalid(
                        "simulation.rho_infinity",
                        format!("must lie between 0 and 1 (the high-frequency spectral radius), got {}", shown(rho)),
                    ))
                }
            },
            step_tolerance: raw.step_tolerance.map(|e| self.positive("simulation.step_tolerance", e)).transpose()?,
        })
    }

    fn output(&self, raw: OutputFile, sim: &Simulation) -> Checked<Output> {
        let sample_dt = match raw.sample_dt {
            Some(s) => self.positive("output.sample_dt", s)?,
            // The default when it is a whole number of steps and of t_end, else every step.
            None if sim.dt <= defaults::SAMPLE_DT_S
                && self
                    .steps_of("", defaults::SAMPLE_DT_S, sim.dt)
                    .is_ok_and(|every| sim.steps.is_multiple_of(every)) =>
            {
                defaults::SAMPLE_DT_S
            }
            None => sim.dt,
        };
        if sample_dt > sim.t_end {
            return Err(
                self.invalid("output.sample_dt", format!("must not exceed t_end = {} s, got {sample_dt} s", sim.t_end))
            );
        }
        let sample_every = self.steps_of("output.sample_dt", sample_dt, sim.dt)?;
        if !sim.steps.is_multiple_of(sample_every) {
            return Err(self.invalid(
                "output.sample_dt",
                format!(
                    "must divide t_end = {} s into whole intervals (the last row would miss t_end), got {sample_dt} s",
                    sim.t_end
                ),
            ));
        }
        let recovery = match raw.recovery.as_deref() {
            None | Some("second-order") => Recovery::SecondOrder,
            Some("linear") => Recovery::Linear,
            Some(other) => {
                return Err(self.invalid(
                    "output.recovery",
                    format!("unknown recovery {other:?}; expected \"second-order\" or \"linear\""),
                ))
            }
        };
        let shape = raw.shape.unwrap_or(defaults::SHAPE);
        Ok(Output { sample_dt, sample_every, recovery, shape, shape_every: shape.then_some(1) })
    }
}

/// A number as a user would write it: plain when moderate, scientific when huge or tiny.
fn shown(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// "1.5 GiB" and the like.
pub(crate) fn human_bytes(bytes: f64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut value = bytes;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
[[beam]]
length = 10.0
angle_deg = 0.0
elements = 10

[motion]
profile = "spin-up"
omega_s = 6.0
t_s = 15.0
"#;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(text, Path::new("test.toml"), "test")
    }

    #[test]
    fn defaults_are_filled() {
        let s = parse(MINIMAL).unwrap();
        assert_eq!(s.name, "test");
        assert_eq!(s.simulation.steps, 30_000);
        assert_eq!(s.simulation.models, vec![ModelKind::Full, ModelKind::Reduced]);
        assert_eq!(s.simulation.modes, 3);
        assert_eq!(s.output.sample_every, 10);
        assert_eq!(s.layout.beams[0].material, Material::PAPER);
        assert_eq!(s.samples(), 3001);
    }

    fn error_of(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_the_key() {
        let e = error_of(&MINIMAL.replace("length = 10.0", "length = -1.0"));
        assert!(e.contains("beam[1].length") && e.contains("positive"), "{e}");
        let e = error_of(&MINIMAL.replace("elements = 10", "elements = 0"));
        assert!(e.contains("beam[1].elements"), "{e}");
        let e = error_of(&MINIMAL.replace("\"spin-up\"", "\"wobble\""));
        assert!(e.contains("motion.profile") && e.contains("wobble"), "{e}");
        let e = error_of(&MINIMAL.replace("length = 10.0", "lenght = 10.0"));
        assert!(e.contains("lenght") && e.contains("line"), "{e}");
        let e = error_of(&format!("{MINIMAL}\n[simulation]\nmodes = 31\n"));
        assert!(e.contains("simulation.modes") && e.contains("30 DOFs"), "{e}");
        let e = error_of(&format!("{MINIMAL}\n[simulation]\ndt = 7e-4\n"));
        assert!(e.contains("simulation.t_end") && e.contains("whole number"), "{e}");
        let e = error_of(&MINIMAL.replace("elements = 10", "elements = 1000000000"));
        assert!(e.contains("memory") && e.contains("TiB"), "{e}");
        let e = error_of(&MINIMAL.replace("omega_s = 6.0", "omega_s = nan"));
        assert!(e.contains("motion.omega_s") && e.contains("finite"), "{e}");
    }

    /// A T whose long branch is listed first makes its short sibling's root element span the
    /// long one: 12 005 DOFs either side of the diagonal, some 19 GiB of matrices. Refused, with the order to
    /// list them in; listed the other way round the same tree is a narrow band.
    #[test]
    fn a_wide_band_is_refused_with_the_order_that_narrows_it() {
        // Elements of 0.1 m and 0.25 mm: a length ratio of 400, within the conditioning limit.
        let branch = |name: &str, length: f64, elements: usize| {
            format!(
                "[[beam]]\nname = \"{name}\"\nfrom = \"arm\"\nlength = {length}\nangle_deg = 90.0\nelements = \
                {elements}\n"
            )
        };
        let arm = "[[beam]]\nname = \"arm\"\nlength = 0.1\nangle_deg = 0.0\nelements = 1\n";
        let motion = "[motion]\nprofile = \"constant\"\nomega_s = 1.0\n[simulation]\nt_end = 1.0\n";
        let long_first = format!("{arm}{}{}{motion}", branch("long", 1.0, 4000), branch("short", 0.1, 1));
        let e = error_of(&long_first);
        assert!(e.contains("beam.elements") && e.contains("12005 DOFs wide") && e.contains("longest branch"), "{e}");
        let long_last = format!("{arm}{}{}{motion}", branch("short", 0.1, 1), branch("long", 1.0, 4000));
        let tree = parse(&long_last).unwrap();
        // The long branch's root element reaches back over the short one's single element.
        assert_eq!(tree.layout.half_bandwidth(), 8);
    }

    const TREE: &str = r#"
[[beam]]
name = "arm"
length = 6.0
angle_deg = 0.0
elements = 6

[[beam]]
name = "left"
from = "arm"
length = 2.0
angle_deg = 90.0
elements = 2

[[mass]]
at = "left"
s = 1.0
mass = 1.0

[motion]
profile = "constant"
omega_s = 1.0
"#;

    #[test]
    fn trees_roots_and_masses_are_read() {
        let s = parse(TREE).unwrap();
        assert_eq!(s.layout.names, ["arm", "left"]);
        assert_eq!(s.layout.mounts, [Mount::Hub { root: [0.0, 0.0] }, Mount::Beam(0)]);
        assert_eq!(s.layout.masses, [PointMass { beam: 1, s: 1.0, mass: 1.0, inertia: 0.0 }]);
        let s = parse(&TREE.replace("name = \"arm\"", "name = \"arm\"\nroot = [2.0, -1.0]")).unwrap();
        assert_eq!(s.layout.mounts[0], Mount::Hub { root: [2.0, -1.0] });
        // A mass without s sits at the beam's free end; a later beam without from is welded to
        // the one before.
        let s = parse(&MINIMAL.replace(
            "[motion]",
            "[[beam]]\nlength = 1.0\nangle_deg = 0.0\nelements = 1\n\n[[mass]]\nat = \"beam2\"\nmass = 2.0\n\n[motion]",
        ))
        .unwrap();
        assert_eq!(s.layout.mounts[1], Mount::Beam(0));
        assert_eq!(s.layout.masses[0].s, 1.0);
        assert_eq!(s.dofs(), 33);
    }

    #[test]
    fn structure_errors_name_the_key() {
        for (from, to, key, says) in [
            ("from = \"arm\"", "from = \"leg\"", "beam[2].from", "no beam is named \"leg\""),
            ("from = \"arm\"", "from = \"left\"", "beam[2].from", "itself"),
            ("name = \"left\"", "name = \"arm\"", "beam[2].name", "already the name of beam 1"),
            ("name = \"left\"", "name = \"le ft\"", "beam[2].name", "letters, digits"),
            ("from = \"arm\"", "from = \"arm\"\nroot = [1.0, 0.0]", "beam[2].root", "only applies"),
            ("from = \"arm\"", "from = \"arm\"\nto = \"arm\"", "beam[2].to", "closed frames are not supported"),
            ("at = \"left\"", "at = \"right\"", "mass[1].at", "no beam is named"),
            ("s = 1.0", "s = 2.5", "mass[1].s", "between 0 and its length 2"),
            ("s = 1.0", "s = -0.1", "mass[1].s", "between 0 and its length"),
            ("mass = 1.0", "mass = -1.0", "mass[1].mass", "must not be negative"),
            ("mass = 1.0", "mass = nan", "mass[1].mass", "finite"),
            ("mass = 1.0", "mass = 1.0\ninertia = -2.0", "mass[1].inertia", "must not be negative"),
            ("s = 1.0", "s = 1.0000001", "mass[1].s", "splits an element"),
        ] {
            let text = TREE.replacen(from, to, 1);
            assert_ne!(text, TREE, "{from}");
            let e = error_of(&text);
            assert!(e.contains(key) && e.contains(says), "{to}: {e}");
        }
        // A beam welded to one listed after it (which would allow a cycle).
        let later = TREE.replace("[[beam]]\nname = \"arm\"", "[[beam]]\nname = \"arm\"\nfrom = \"left\"");
        let e = error_of(&later);
        assert!(e.contains("beam[1].from") && e.contains("comes later"), "{e}");
        // root on a later beam without from = "hub".
        let e = error_of(&MINIMAL.replace(
            "[motion]",
            "[[beam]]\nlength = 1.0\nangle_deg = 0.0\nelements = 1\nroot = [1.0, 0.0]\n\n[motion]",
        ));
        assert!(e.contains("beam[2].root") && e.contains("from = \"hub\""), "{e}");
        let e = error_of(&TREE.replace("name = \"arm\"", "name = \"arm\"\nroot = [1.0]"));
        assert!(e.contains("beam[1].root") && e.contains("two numbers"), "{e}");
    }

    /// The keys of motion and environment: each rejection names its key and says why.
    #[test]
    fn motion_environment_and_damping_errors_name_the_key() {
        let with = |extra: &str| format!("{MINIMAL}\n{extra}\n");
        let slew = MINIMAL.replace("profile = \"spin-up\"\nomega_s = 6.0\n", "profile = \"slew\"\n");
        for (text, key, says) in [
            (with("[environment]\ngravity = [0.0]"), "environment.gravity", "two numbers"),
            (with("[environment]\ngravity = [0.0, nan]"), "environment.gravity", "finite"),
            (with("[damping]\nalpha = -0.1"), "damping.alpha", "must not be negative"),
            (with("[damping]\nbeta = -1e-4"), "damping.beta", "must not be negative"),
            (with("[damping]\nratio = 1.0"), "damping.ratio", "below 1"),
            (with("[damping]\nratio = -0.01"), "damping.ratio", "must not be negative"),
            (with("[damping]\nratio = 0.01\nbeta = 1e-3"), "damping.ratio", "not both"),
            (with("[damping]\nalpha = 0.1\nat_rad_s = [1.0, 2.0]"), "damping.at_rad_s", "give ratio with it"),
            (with("[damping]\nratio = 0.01\nat_rad_s = [2.0, 2.0]"), "damping.at_rad_s", "0 < w1 < w2"),
            (with("[damping]\nratio = 0.01\nat_rad_s = [1.0]"), "damping.at_rad_s", "two numbers"),
            (with("[initial]\nstate = \"moving\""), "initial.state", "\"rest\" or \"static\""),
            (slew.clone(), "motion.angle_deg", "required by profile \"slew\""),
            (slew.replace("t_s = 15.0", "angle_deg = 90.0"), "motion.t_s", "required by profile \"slew\""),
            (
                MINIMAL.replace("t_s = 15.0", "t_s = 15.0\nangle_deg = 3.0"),
                "motion.angle_deg",
                "only used by profile \"slew\"",
            ),
            (
                MINIMAL.replace("t_s = 15.0", "t_s = 15.0\nfile = \"a.csv\""),
                "motion.file",
                "only used by profile \"table\"",
            ),
            (
                MINIMAL.replace("profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0", "profile = \"table\""),
                "motion.file",
                "is required",
            ),
            (
                MINIMAL.replace(
                    "profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0",
                    "profile = \"table\"\nfile = \"no_such_table.csv\"",
                ),
                "motion.file",
                "cannot read no_such_table.csv",
            ),
        ] {
            let e = error_of(&text);
            assert!(e.starts_with("test.toml: ") && e.contains(key) && e.contains(says), "{text}\n=> {e}");
        }
    }

    /// `[hub]` with profile "torque": its keys, and every error naming its key.
    #[test]
    fn a_hub_body_and_its_torque_steps() {
        let torque = |hub: &str, steps: &str| {
            MINIMAL
                .replace("profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0", &format!("profile = \"torque\"\n{steps}"))
                + hub
        };
        let steps = "torque_steps = [[0.0, 100.0], [2.0, -100.0], [4.0, 0.0]]";
        let s = parse(&torque("[hub]\ninertia = 50.0\n", steps)).unwrap();
        let hub = s.hub.as_ref().expect("a hub body");
        assert_eq!((hub.inertia, hub.pivot), (50.0, Pivot::Fixed));
        assert_eq!(s.motion.spin, Spin::None, "nothing prescribed");
        let free = parse(&torque("[hub]\ninertia = 50.0\npivot = \"free\"\nmass = 200.0\n", steps)).unwrap();
        assert_eq!(free.hub.map(|h| h.pivot), Some(Pivot::Free { mass: 200.0 }));
        let HubDrive::Steps(given) = &hub.drive else { panic!("{:?}", hub.drive) };
        for (t, tau) in [(0.0, 100.0), (1.999, 100.0), (2.0, -100.0), (3.5, -100.0), (4.0, 0.0), (30.0, 0.0)] {
            assert_eq!(HubDrive::steps_torque(given, t), tau, "t = {t}");
        }
        assert_eq!(parse(MINIMAL).unwrap().hub, None);
        for (text, key, says) in [
            (torque("", steps), "hub.inertia", "required by profile \"torque\""),
            (torque("[hub]\n", steps), "hub.inertia", "required"),
            (torque("[hub]\ninertia = -1.0\n", steps), "hub.inertia", "positive"),
            (torque("[hub]\ninertia = 50.0\npivot = \"free\"\n", steps), "hub.mass", "required by pivot"),
            (torque("[hub]\ninertia = 50.0\npivot = \"free\"\nmass = 0.0\n", steps), "hub.mass", "positive"),
            (torque("[hub]\ninertia = 50.0\npivot = \"loose\"\n", steps), "hub.pivot", "unknown pivot"),
            (torque("[hub]\ninertia = 50.0\nmass = 9.0\n", steps), "hub.mass", "pivot = \"free\" only"),
            (
                torque("[hub]\ninertia = 50.0\npivot = \"free\"\nmass = 9.0\n[initial]\nstate = \"static\"\n", steps),
                "initial.state",
                "no static equilibrium",
            ),
            (torque("[hub]\ninertia = 50.0\n", ""), "motion.torque_steps", "is required"),
            (torque("[hub]\ninertia = 50.0\n", "torque_steps = []"), "motion.torque_steps", "at least one"),
            (
                torque("[hub]\ninertia = 50.0\n", "torque_steps = [[0.0, 1.0], [0.0105, 2.0]]"),
                "motion.torque_steps[2]",
                "falls inside a time step",
            ),
            (torque("[hub]\ninertia = 50.0\n", "torque_steps = [[0.0]]"), "motion.torque_steps[1]", "two numbers"),
            (torque("[hub]\ninertia = 50.0\n", "torque_steps = [[-1.0, 2.0]]"), "motion.torque_steps[1]", "at least 0"),
            (
                torque("[hub]\ninertia = 50.0\n", "torque_steps = [[1.0, 2.0], [1.0, 3.0]]"),
                "motion.torque_steps[2]",
                "times must increase",
            ),
            (MINIMAL.to_owned() + "[hub]\ninertia = 50.0\n", "hub", "leave [hub] out"),
            (
                MINIMAL.replace("t_s = 15.0", "t_s = 15.0\ntorque_steps = [[0.0, 1.0]]"),
                "motion.torque_steps",
                "only used",
            ),
            (
                torque("[hub]\ninertia = 50.0\n", &format!("{steps}\n[motion.hub]\nacceleration = [1.0, 0.0]")),
                "motion.hub",
                "cannot also be moved",
            ),
        ] {
            let e = error_of(&text);
            assert!(e.starts_with("test.toml: ") && e.contains(key) && e.contains(says), "{text}\n=> {e}");
        }
    }

    /// `profile = "servo"`: its gains, saturation and reference, and every error naming its key.
    #[test]
    fn a_servo_and_its_reference() {
        let servo = |keys: &str, reference: &str| {
            MINIMAL.replace("profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0", &format!("profile = \"servo\"\n{keys}"))
                + &format!("[hub]\ninertia = 5.0\n{reference}")
        };
        let gains = "kp = 2000.0\nkd = 600.0\ntorque_limit = 300.0";
        let slew = "[motion.reference]\nprofile = \"slew\"\nangle_deg = 90.0\nt_s = 3.0\n";
        let s = parse(&servo(gains, slew)).unwrap();
        let Some(HubDrive::Servo(servo_read)) = s.hub.as_ref().map(|h| &h.drive) else { panic!("{:?}", s.hub) };
        assert_eq!((servo_read.kp, servo_read.kd, servo_read.limit), (2000.0, 600.0, Some(300.0)));
        assert_eq!(servo_read.reference, Spin::Slew { angle: 90f64.to_radians(), t_s: 3.0 });
        assert_eq!(s.motion.spin, Spin::None, "nothing prescribed");
        // The law and its derivatives, and the saturation: 1 deg behind at rest is 34.9 N m.
        let (tau, d_theta, d_omega) = servo_read.torque(10.0, 89f64.to_radians(), 0.0);
        assert!((tau - 2000.0 * 1f64.to_radians()).abs() < 1e-9 && (d_theta, d_omega) == (-2000.0, -600.0));
        assert_eq!(servo_read.torque(10.0, 0.0, 0.0), (300.0, 0.0, 0.0), "saturated");
        assert_eq!(servo_read.torque(10.0, 3.0, 0.0), (-300.0, 0.0, 0.0), "saturated the other way");
        for (text, key, says) in [
            (servo("kd = 1.0", slew), "motion.kp", "is required"),
            (servo("kp = 0.0\nkd = 1.0", slew), "motion.kp", "must be positive"),
            (servo("kp = 1.0", slew), "motion.kd", "is required"),
            (servo("kp = 1.0\nkd = -1.0", slew), "motion.kd", "must not be negative"),
            (servo("kp = 1.0\nkd = 1.0\ntorque_limit = 0.0", slew), "motion.torque_limit", "positive"),
            (servo(gains, ""), "motion.reference", "is required"),
            (
                servo(gains, "[motion.reference]\nprofile = \"slew\"\nt_s = 3.0\n"),
                "motion.reference.angle_deg",
                "required",
            ),
            (
                servo(gains, "[motion.reference]\nprofile = \"torque\"\n"),
                "motion.reference.profile",
                "prescribed motion",
            ),
            (
                servo(
                    gains,
                    "[motion.reference]\nprofile = \"none\"\n[motion.reference.hub]\nacceleration = [1.0, 0.0]\n",
                ),
                "motion.reference.hub",
                "cannot also be moved",
            ),
            (MINIMAL.replace("t_s = 15.0", "t_s = 15.0\nkp = 1.0"), "motion.kp", "only used by profile \"servo\""),
        ] {
            let e = error_of(&text);
            assert!(e.starts_with("test.toml: ") && e.contains(key) && e.contains(says), "{text}\n=> {e}");
        }
    }

    /// A run may not go beyond its motion table, and the table and `[motion.hub]` cannot both
    /// move the hub.
    #[test]
    fn a_table_bounds_the_run() {
        let dir = std::env::temp_dir().join(format!("flexbeam-scenario-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("m.csv"), "t,omega,x,y\n0,0,0,0\n1,1,0,0\n2,1,0,0\n3,1,0,0\n").unwrap();
        let file = dir.join("s.toml");
        let text = |sim: &str, hub: &str| {
            format!(
                "[[beam]]\nlength = 1.0\nangle_deg = 0.0\nelements = 2\n[motion]\nprofile = \"table\"\nfile = \
                \"m.csv\"\n{hub}\n[simulation]\n{sim}\n"
            )
        };
        let ok = Scenario::from_toml(&text("t_end = 3.0\ndt = 1e-3", ""), &file, "s").unwrap();
        assert!((ok.motion.spin.rate(2.0) - 1.0).abs() < 1e-12, "the spline passes through the samples");
        let e = Scenario::from_toml(&text("t_end = 3.5\ndt = 1e-3", ""), &file, "s").unwrap_err().to_string();
        assert!(e.contains("simulation.t_end") && e.contains("beyond the motion table, which ends at 3 s"), "{e}");
        let e =
            Scenario::from_toml(&text("t_end = 3.0\ndt = 1e-3", "[motion.hub]\nacceleration = [1.0, 0.0]"), &file, "s")
                .unwrap_err()
                .to_string();
        assert!(e.contains("motion.hub") && e.contains("one or the other"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
