//! One run of a scenario: build the full model, reduce it, integrate each model asked for, and
//! collect the beam-end response. A run is a pure function of its scenario (timings aside).

use std::ops::ControlFlow;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use crate::analysis::loads::SectionLoads;
use crate::analysis::recovery::{OutputPoints, Shape};
use crate::analysis::statics::{equilibrium, StaticModel};
use crate::fe::assembly::{assemble, LinearSystem, RigidBody};
use crate::fe::damping::Rayleigh;
use crate::fe::element::PER_BEAM;
use crate::fe::nonlinear::{HubInstant, NonlinearModel, StartFrame};
use crate::fe::reduction::{add_static_corrections, modal_basis, project, ModalBasis};
use crate::fe::stiffening::with_stiffening;
use crate::model::defaults;
use crate::model::motion::{HubBody, LoadTerm, MotionState};
use crate::model::scenario::{DampingRequest, InitialState, ModelKind, Scenario};
use crate::model::structure::Structure;
use crate::solve::linalg::{EigenError, Singular};
use crate::time::hybrid::{self, Hybrid};
use crate::time::linear::integrate_from;
use crate::time::nonlinear;
use crate::time::scheme::{HubSample, IntegrationStats, Sample, StepControl, StepError, Stopped, TimeGrid, TimeScheme};

/// A response is declared diverged when a coordinate (m or rad) or a recovered displacement
/// exceeds this many structure lengths.
pub const DIVERGENCE_FACTOR: f64 = 1e3;

/// Why a model could not be built or integrated.
#[derive(Clone, Debug, thiserror::Error)]
pub enum SimulationError {
    #[error("the stiffness matrix is singular ({0}); is the structure clamped to the hub?")]
    Stiffness(Singular),
    #[error("modal analysis failed: {0}")]
    Modes(EigenError),
    #[error("the {model} model's time step failed: {error}")]
    Integration { model: ModelKind, error: StepError },
    #[error(
        "initial.state = \"static\": the {model} model has no static equilibrium under the loads at t = 0 \
        ({singular}): the structure buckles under them"
    )]
    InitialState { model: ModelKind, singular: Singular },
    #[error(
        "a hub driven by a torque has no prescribed spin: its coupled modes are those at rest (spin rate 0), \
        not at {0} rad/s"
    )]
    HubSpin(f64),
    #[error(
        "static holds a prescribed spin steady, and a hub driven by a torque has none: its spin comes from the \
        run (`flexbeam run`); `flexbeam modes` gives its coupled modes at rest"
    )]
    HubStatics,
    #[error("linearize --omega: the plant about a steady spin is built {0}")]
    SpinningPlant(&'static str),
    #[error(
        "linearize --modes auto: a servo's file gives no torque of its own to size the plant by (its torque \
        comes from the loop the plant leaves out); give --modes N"
    )]
    ModesAutoServo,
    #[error(
        "linearize needs a hub with inertia of its own ([hub] with profile \"torque\"): the plant's input is \
        the hub torque, and a prescribed hub has none"
    )]
    NoHubBody,
    /// A failure of one model's build or integration, naming the model.
    #[error("the {model} model: {cause}")]
    Model { model: ModelKind, cause: Box<SimulationError> },
}

impl SimulationError {
    /// The model that failed, when the failure is one model's.
    pub fn model(&self) -> Option<ModelKind> {
        match self {
            SimulationError::Integration { model, .. }
            | SimulationError::InitialState { model, .. }
            | SimulationError::Model { model, .. } => Some(*model),
            _ => None,
        }
    }

    /// The name `summary.json` gives it (`"code"`).
    pub fn code(&self) -> &'static str {
        match self {
            SimulationError::Stiffness(_) => "singular_stiffness",
            SimulationError::Modes(_) => "modes",
            SimulationError::Integration { error, .. } => error.code(),
            SimulationError::InitialState { .. } => "no_static_equilibrium",
            SimulationError::HubSpin(_) => "hub_body_spin",
            SimulationError::HubStatics => "hub_body_statics",
            SimulationError::SpinningPlant(_) => "spinning_plant",
            SimulationError::ModesAutoServo => "modes_auto_servo",
            SimulationError::NoHubBody => "no_hub_body",
            SimulationError::Model { cause, .. } => cause.code(),
        }
    }

    /// This failure, naming `model` unless it already does.
    fn of(self, model: ModelKind) -> SimulationError {
        match self.model() {
            Some(_) => self,
            None => SimulationError::Model { model, cause: Box::new(self) },
        }
    }
}

impl From<EigenError> for SimulationError {
    fn from(e: EigenError) -> Self {
        SimulationError::Modes(e)
    }
}

/// The full finite element model of a scenario.
#[derive(Clone, Debug)]
pub struct FullModel {
    pub structure: Structure,
    /// With the geometric stiffness when the scenario asks for stiffening, and the damping.
    pub system: LinearSystem,
    /// The structural damping, when the scenario has one.
    pub damping: Option<DampingUsed>,
    /// Wall-clock time of meshing, assembly and the stiffening solves, s.
    pub assembly_s: f64,
}

/// The Rayleigh pair a model is damped with, and where it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DampingUsed {
    pub rayleigh: Rayleigh,
    /// With `damping.ratio`: the ratio and the two frequencies it holds at.
    pub matched: Option<RatioMatch>,
}

/// A damping ratio matched at two frequencies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RatioMatch {
    pub zeta: f64,
    /// The two frequencies, rad/s, ascending.
    pub at: [f64; 2],
    /// Given in the file (`damping.at_rad_s`), else the two lowest distinct natural frequencies
    /// of the non-rotating structure.
    pub given: bool,
}

/// Two natural frequencies are distinct for the Rayleigh fit when the higher exceeds the lower by
/// more than this fraction: a symmetric structure's repeated frequencies (equal to round-off,
/// or split by a per cent of asymmetry) would make the fit ill-posed (`beta` of `1 / (w2 - w1)`).
pub const DISTINCT_FREQUENCIES: f64 = 0.05;

impl DampingUsed {
    /// The pair a scenario asks for, resolved on its (undamped) system: a ratio is matched at the
    /// frequencies given, else at the lowest natural frequency of `K x = w^2 M x` and the lowest
    /// one above it by more than [`DISTINCT_FREQUENCIES`].
    pub fn resolve(request: DampingRequest, system: &LinearSystem) -> Result<DampingUsed, EigenError> {
        Ok(match request {
            DampingRequest::Rayleigh { alpha, beta } => {
                DampingUsed { rayleigh: Rayleigh { alpha, beta }, matched: None }
            }
            DampingRequest::Ratio { zeta, at } => {
                let (at, given) = match at {
                    Some(at) => (at, true),
                    None => (lowest_distinct_frequencies(system)?, false),
                };
                DampingUsed {
                    rayleigh: Rayleigh::with_ratio_at(zeta, at[0], at[1]),
                    matched: Some(RatioMatch { zeta, at, given }),
                }
            }
        })
    }
}

/// The lowest natural frequency and the lowest one above it by more than
/// [`DISTINCT_FREQUENCIES`], rad/s; from 2 modes, then 8, 32 and all, until one is found.
fn lowest_distinct_frequencies(system: &LinearSystem) -> Result<[f64; 2], EigenError> {
    let n = system.order();
    let mut count = 2;
    loop {
        let w: Vec<f64> = system.lowest_modes(count.min(n))?.pairs.values.iter().map(|l| l.sqrt()).collect();
        if let Some(&w2) = w.iter().find(|&&w2| w2 > w[0] * (1.0 + DISTINCT_FREQUENCIES)) {
            return Ok([w[0], w2]);
        }
        if count >= n {
            // Every frequency within 5 % of the lowest: the structure has no second frequency
            // to fit at; the highest is the best there is.
            return Ok([w[0], w[w.len() - 1]]);
        }
        count *= 4;
    }
}

impl FullModel {
    /// Meshes and assembles the scenario's structure, clamped to the hub (a hub body's
    /// coordinates border it in the time loop).
    pub fn build(scenario: &Scenario) -> Result<FullModel, SimulationError> {
        let start = Instant::now();
        let structure = Structure::new(&scenario.layout);
        let mut system = assemble(&structure);
        if scenario.simulation.stiffening {
            system = with_stiffening(&structure, system).map_err(SimulationError::Stiffness)?;
        }
        let damping = scenario.damping.map(|d| DampingUsed::resolve(d, &system)).transpose()?;
        system.damping = damping.map(|d| d.rayleigh.matrix(&system));
        Ok(FullModel { structure, system, damping, assembly_s: start.elapsed().as_secs_f64() })
    }
}

/// The modally reduced model.
#[derive(Clone, Debug)]
pub struct ReducedModel {
    pub basis: ModalBasis,
    /// The projected system, coordinates p of `q = Phi p`.
    pub system: LinearSystem,
    /// Wall-clock time of the modal analysis and the projection, s.
    pub reduction_s: f64,
}

impl ReducedModel {
    /// Projects the full model onto the scenario's reduced basis: its `modes` lowest modes,
    /// plus static correction vectors for the loads its motion produces when asked.
    pub fn build(scenario: &Scenario, full: &FullModel) -> Result<ReducedModel, SimulationError> {
        let start = Instant::now();
        let mut basis = modal_basis(&full.system, scenario.simulation.modes)?;
        if scenario.simulation.correction_modes {
            basis = add_static_corrections(&full.system, basis, scenario.active_loads())?;
        }
        let system = project(&full.system, &basis.shapes);
        Ok(ReducedModel { basis, system, reduction_s: start.elapsed().as_secs_f64() })
    }
}

/// A hub body's reduced model run again with [`BASIS_CHECK_MODES`] more modes (its static
/// corrections alike) over the same grid: the modes of a structure clamped to its hub hold a
/// light hub's coupled motion slowly, and the difference estimates what the basis leaves out
/// (as `auto`'s choice of modes does).
#[derive(Clone, Debug, PartialEq)]
pub struct BasisCheck {
    /// The larger basis's modes.
    pub modes: usize,
    /// Each point's largest |difference| of v between the two runs, m.
    pub differences: Vec<f64>,
    /// The largest difference over the largest beam-end deflection.
    pub relative: f64,
}

/// How many modes the basis check adds.
pub const BASIS_CHECK_MODES: usize = 2;

impl BasisCheck {
    /// `reduced`, the response of `scenario`'s reduced model, against the run with
    /// [`BASIS_CHECK_MODES`] more modes of `full`'s (None where the structure has no more; a
    /// diverging run is compared up to where both have samples).
    fn of(scenario: &Scenario, full: &FullModel, reduced: &Response) -> Result<Option<BasisCheck>, SimulationError> {
        let sim = &scenario.simulation;
        let modes = (sim.modes + BASIS_CHECK_MODES).min(full.system.order());
        if modes <= sim.modes {
            return Ok(None);
        }
        let larger = scenario.with_basis(modes, sim.correction_modes);
        let model = ReducedModel::build(&larger, full)?;
        let kind = ModelKind::Reduced;
        let other = simulate(&larger, full, kind, &model.system, Some(&model.basis.shapes), &mut |_| {})?;
        let differences = max_lateral_difference(reduced, &other);
        let relative = differences.iter().fold(0.0, |m: f64, d| m.max(*d)) / other.largest_deflection();
        Ok(Some(BasisCheck { modes, differences, relative }))
    }

    /// A warning when the bases differ by more than [`CHECK_WARNING`] of the largest deflection.
    fn warning(&self, modes: usize) -> Option<String> {
        (self.relative > CHECK_WARNING).then(|| {
            format!(
                "the reduced basis's check: {} modes differ from these {modes} by {:.1} % of the largest \
                 deflection: the modes of the structure clamped to the hub do not hold the coupled motion of \
                 a hub this light; more modes (simulation.modes), or the full model",
                self.modes,
                100.0 * self.relative
            )
        })
    }
}

/// How a model's integration ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Ok,
    /// Stopped at `t` for `reason`; `cause` says it in a sentence, with the likely remedy.
    Diverged {
        t: f64,
        reason: Divergence,
        cause: String,
    },
}

/// Why a response stopped before the end of the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Divergence {
    /// A displacement became non-finite or exceeded [`DIVERGENCE_FACTOR`] structure lengths.
    Unbounded,
    /// A linear model's effective stiffness `K + K_G(t) - omega^2 M` lost positive definiteness
    /// while it deflected beyond small-deflection theory: a static instability.
    StaticallyUnstable,
    /// A time step failed (the nonlinear model's Newton iteration, or its singular tangent).
    Step(StepError),
}

impl Divergence {
    /// The name `summary.json` gives it (`"code"`).
    pub fn code(&self) -> &'static str {
        match self {
            Divergence::Unbounded => "unbounded",
            Divergence::StaticallyUnstable => "statically_unstable",
            Divergence::Step(error) => error.code(),
        }
    }
}

/// How well a hub body's run kept its balances, over the samples: `E - E_0 = W`, the energy
/// (kinetic, strain, gravity's, the hub's own) against the torque's work (None with damping,
/// which dissipates); `H - H_0 = int tau dt`, the angular momentum about the pivot (a free hub:
/// about where its centre started) against the torque's impulse (None under gravity, whose
/// moment it leaves out); and for a free hub `p - p_0 = m_total g t + int F dt`, the linear momentum (read
/// against the largest momentum the hub body traded with the beams, where that is larger).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Balances {
    pub energy: Option<Balance>,
    pub angular_momentum: Option<Balance>,
    pub linear_momentum: Option<Balance>,
}

/// The largest departure from one balance, and the largest term it is read against (the work
/// or impulse put in, the change it made).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Balance {
    pub departure: f64,
    pub scale: f64,
}

impl Balance {
    /// Takes one sample's `change` against `input`; a departure that is not a number stays so
    /// (`f64::max` would drop it).
    fn record(&mut self, change: f64, input: f64) {
        let departure = (change - input).abs();
        self.departure =
            if departure.is_nan() || self.departure.is_nan() { f64::NAN } else { self.departure.max(departure) };
        self.scale = self.scale.max(change.abs()).max(input.abs());
    }

    /// Reads the departures against `scale` too, where the largest term is not the change or
    /// the input (a free hub's momentum, traded with the beams, where the total's is none).
    fn widen(&mut self, scale: f64) {
        self.scale = self.scale.max(scale.abs());
    }

    /// The departure over the scale (0 when nothing moved).
    pub fn relative(&self) -> f64 {
        if self.scale > 0.0 {
            self.departure / self.scale
        } else {
            0.0
        }
    }
}

/// The hub body's columns, in the order of [`Response::hub`]: a hub about a fixed pivot has the
/// first three, a free one all five.
pub const HUB_COLUMNS: [&str; 5] = ["hub_theta", "hub_omega", "hub_torque", "hub_x", "hub_y"];

/// The hub columns of the scenario's CSVs: [`HUB_COLUMNS`] for a free hub, the first three for
/// one about a fixed pivot, none for a prescribed motion.
fn hub_columns(scenario: &Scenario) -> &'static [&'static str] {
    match &scenario.hub {
        None => &[],
        Some(body) if body.floats() => &HUB_COLUMNS,
        Some(_) => &HUB_COLUMNS[..3],
    }
}

/// The beam-end response of one model.
#[derive(Clone, Debug)]
pub struct Response {
    pub model: ModelKind,
    /// `beam1_end`, ... (two columns each, `_v` and `_u`).
    pub points: Vec<String>,
    /// Sample times, s.
    pub times: Vec<f64>,
    /// One row per sample: `[beam1_end_v, beam1_end_u, beam2_end_v, ...]`, m.
    pub rows: Vec<Vec<f64>>,
    /// The beams whose root section loads are in `loads` (their names, in beam order).
    pub beams: Vec<String>,
    /// One row per sample: `[M, Q, N]` at each beam's root (N m, N, N; [`crate::analysis::loads`]).
    pub loads: Vec<Vec<f64>>,
    /// One row per sample where the hub is a body: `[hub_theta, hub_omega, hub_torque, hub_x,
    /// hub_y]` (rad, rad/s, N m, m, m; x, y zero about a fixed pivot); empty where its motion is
    /// prescribed.
    pub hub: Vec<[f64; 5]>,
    /// The hub columns the CSV has: [`HUB_COLUMNS`] or its first three (none where prescribed).
    pub hub_columns: &'static [&'static str],
    /// Where the hub is a body: how well the run kept its energy and momentum balances.
    pub balances: Option<Balances>,
    /// Every node's displacement at every `output.shape_every`-th sample, when asked for.
    pub shape: Option<Shape>,
    pub status: Status,
    pub stats: IntegrationStats,
    /// Coordinates integrated.
    pub dofs: usize,
    /// Wall-clock time of the time loop, s, including `recovery_s`.
    pub integration_s: f64,
    /// Of which spent expanding and recovering the beam-end displacements at the samples, s.
    pub recovery_s: f64,
    /// The time step's estimated error in each point's lateral deflection v, m: the sum of the
    /// steps' local errors ([`crate::time::scheme::LocalErrors`]; empty where the run stopped
    /// before its first sample).
    pub step_errors: Vec<f64>,
    /// A hub body's reduced model: its basis against one with two more modes.
    pub basis_check: Option<BasisCheck>,
    /// What the user should know about the result (e.g. deflections beyond linear theory).
    pub warnings: Vec<String>,
}

impl Response {
    /// CSV header: `t`, two columns per point, then three per beam root (`_root_M`, `_Q`, `_N`),
    /// then, where the hub is a body, [`HUB_COLUMNS`].
    pub fn columns(&self) -> Vec<String> {
        std::iter::once("t".to_owned())
            .chain(self.points.iter().flat_map(|n| [format!("{n}_v"), format!("{n}_u")]))
            .chain(crate::analysis::loads::columns(&self.beams))
            .chain(self.hub_columns.iter().map(|c| c.to_string()))
            .collect()
    }

    /// Whether the hub is a body floating free (its rows and CSV have `hub_x`, `hub_y`).
    pub fn hub_floats(&self) -> bool {
        self.hub_columns.len() == HUB_COLUMNS.len()
    }

    /// Sample i's values after `t`, in the order of [`Response::columns`].
    pub fn values(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        let hub = self.hub.get(i).map_or(&[][..], |h| &h[..self.hub_columns.len()]);
        self.rows[i].iter().chain(&self.loads[i]).chain(hub).copied()
    }

    /// Column j of [`Response::columns`] over the samples (None past the last column).
    pub fn column(&self, j: usize) -> Option<Vec<f64>> {
        let width = self.columns().len();
        match j {
            0 => Some(self.times.clone()),
            j if j < width => Some(
                (0..self.times.len())
                    .map(|i| self.values(i).nth(j - 1).expect("every sample has every column"))
                    .collect(),
            ),
            _ => None,
        }
    }

    /// The `_v` history of point `k`.
    pub fn lateral(&self, k: usize) -> impl Iterator<Item = f64> + '_ {
        self.rows.iter().map(move |r| r[2 * k])
    }

    /// The mean of point `k`'s `v` over the last sixth of the run (its last `ceil(n / 6)`
    /// samples), m.
    pub fn late_mean(&self, k: usize) -> f64 {
        let late = self.rows.len().div_ceil(6);
        self.lateral(k).skip(self.rows.len() - late).sum::<f64>() / late.max(1) as f64
    }

    /// `max_t |v_k(t)|` of point `k`, m.
    pub fn peak_lateral(&self, k: usize) -> f64 {
        self.lateral(k).fold(0.0, |m, v| m.max(v.abs()))
    }

    /// Every point's [`Response::peak_lateral`], m.
    pub fn peak_laterals(&self) -> Vec<f64> {
        (0..self.points.len()).map(|k| self.peak_lateral(k)).collect()
    }

    /// The point with the largest estimated step error, and that error, m (None: not estimated).
    pub fn largest_step_error(&self) -> Option<(usize, f64)> {
        self.step_errors.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The largest |v| of any point, m: what the checks' differences are read against.
    pub fn largest_deflection(&self) -> f64 {
        self.peak_laterals().into_iter().fold(0.0, f64::max)
    }

    /// The point that swings the most, the one a study's figure and error follow.
    pub fn main_point(&self) -> usize {
        (0..self.points.len()).max_by(|&a, &b| self.peak_lateral(a).total_cmp(&self.peak_lateral(b))).unwrap_or(0)
    }
}

/// Integrates `system` with the scenario's motion and time grid; `expand` maps the system's
/// coordinates to the full DOFs (the mode shapes of a reduced model). `progress` is called with
/// the step count at every sample.
pub(crate) fn simulate(
    scenario: &Scenario,
    full: &FullModel,
    kind: ModelKind,
    system: &LinearSystem,
    expand: Option<&DMatrix<f64>>,
    progress: &mut dyn FnMut(usize),
) -> Result<Response, SimulationError> {
    let grid = TimeGrid {
        dt: scenario.simulation.dt,
        steps: scenario.simulation.steps,
        sample_every: scenario.output.sample_every,
    };
    let q0 = initial_coordinates(scenario, system, kind)?;
    let mut recorder = LinearRecorder::new(scenario, full, system, expand)?;
    let start = Instant::now();
    let mut observe = |sample: &Sample| {
        let flow = recorder.record(sample, grid.sample_every);
        if flow.is_continue() {
            progress(sample.step);
        }
        flow
    };
    let scheme = TimeScheme::AVERAGE_ACCELERATION;
    let integration = match &scenario.hub {
        None => integrate_from(system, &scenario.motion, grid, scheme, &q0, &mut observe),
        Some(body) => {
            let structure = &full.structure;
            let carried = RigidBody::of(structure);
            let length = structure.length_scale();
            let hybrid = Hybrid {
                body,
                carried,
                gravity: StartFrame::of(&scenario.motion).gravity(),
                // Modal coordinates are M-normalised: a displacement times the root of a mass.
                coordinate_scale: if expand.is_some() { length * carried.mass.sqrt() } else { length },
                length,
            };
            hybrid::integrate(system, &hybrid, grid, scheme, &q0, &mut observe)
        }
    };
    let stats = integration.map_err(|Stopped { error, .. }| SimulationError::Integration { model: kind, error })?;
    let integration_s = start.elapsed().as_secs_f64();
    let LinearRecorder {
        points, times, rows, loads, hub, momenta, shape, recovery_s, diverged_at, local_errors, ..
    } = recorder;
    let status = match diverged_at {
        None => Status::Ok,
        Some((t, reason)) => Status::Diverged { t, reason, cause: divergence_cause(scenario, full, system, t) },
    };
    let step_errors = match expand {
        // Each mode's error spread over its shape: |q_i - q_i*| <= sum_k |phi_ik| e_k.
        Some(phi) => points.lateral_bounds((phi.abs() * DVector::from_vec(local_errors)).as_slice()),
        None => points.lateral_bounds(&local_errors),
    };
    let warnings = large_deflection_warning(&times, &rows, full.structure.length_scale()).into_iter().collect();
    let mut response = Response {
        model: kind,
        points: points.names().to_vec(),
        times,
        rows,
        beams: full.structure.beam_names().to_vec(),
        loads,
        hub,
        hub_columns: hub_columns(scenario),
        balances: scenario.hub.as_ref().map(|_| momenta.map_or_else(Balances::default, |m| m.balances())),
        shape,
        status,
        stats,
        dofs: system.order(),
        integration_s,
        recovery_s,
        step_errors,
        basis_check: None,
        warnings,
    };
    bound_step_errors(&mut response);
    response.warnings.extend(step_error_warning(&response, scenario.simulation.dt));
    Ok(response)
}

/// The coordinates at t = 0: at rest, or in the static equilibrium under the loads of t = 0.
fn initial_coordinates(
    scenario: &Scenario,
    system: &LinearSystem,
    kind: ModelKind,
) -> Result<Vec<f64>, SimulationError> {
    match scenario.initial {
        InitialState::Rest => Ok(vec![0.0; system.order()]),
        InitialState::Static => {
            let c = scenario.motion.state(0.0).c;
            let (q, _) = equilibrium(system, &c, StaticModel::Stiffened)
                .map_err(|singular| SimulationError::InitialState { model: kind, singular })?;
            Ok(q)
        }
    }
}

/// What a linear run keeps at each sample (the output points, the root section loads, the
/// shape), and the checks that stop it when it diverges.
struct LinearRecorder<'a> {
    scenario: &'a Scenario,
    system: &'a LinearSystem,
    /// The reduced model's mode shapes, and the full DOFs they expand into.
    expand: Option<(&'a DMatrix<f64>, Vec<f64>)>,
    points: OutputPoints,
    sections: SectionLoads,
    beams: usize,
    /// |q| or a displacement beyond this is a divergence, m.
    bound: f64,
    /// The deflection at which the static stability is checked next, m.
    instability_check_at: f64,
    times: Vec<f64>,
    rows: Vec<Vec<f64>>,
    loads: Vec<Vec<f64>>,
    /// Where the hub is a body: its row at each sample ([`Response::hub`]).
    hub: Vec<[f64; 5]>,
    /// Gravity, inertial axes (what a hub body's frame state reads).
    gravity: [f64; 2],
    /// A hub body's momentum balances.
    momenta: Option<HybridMomenta<'a>>,
    shape: Option<Shape>,
    recovery_s: f64,
    diverged_at: Option<(f64, Divergence)>,
    /// The coordinates' summed local errors at the last sample ([`Sample::local_errors`]).
    local_errors: Vec<f64>,
}

impl<'a> LinearRecorder<'a> {
    fn new(
        scenario: &'a Scenario,
        full: &FullModel,
        system: &'a LinearSystem,
        expand: Option<&'a DMatrix<f64>>,
    ) -> Result<Self, SimulationError> {
        let structure = &full.structure;
        let sections = SectionLoads::new(structure, &full.system, full.damping.map_or(0.0, |d| d.rayleigh.alpha))
            .map_err(SimulationError::Stiffness)?;
        let sections = match expand {
            Some(phi) => sections.project(phi),
            None => sections,
        };
        Ok(Self {
            scenario,
            system,
            expand: expand.map(|phi| (phi, vec![0.0; structure.dofs()])),
            points: OutputPoints::beam_ends(structure, scenario.output.recovery),
            sections,
            beams: structure.beams().len(),
            bound: DIVERGENCE_FACTOR * structure.length_scale(),
            instability_check_at: LARGE_DEFLECTION * structure.length_scale(),
            times: Vec::with_capacity(scenario.samples()),
            rows: Vec::with_capacity(scenario.samples()),
            loads: Vec::with_capacity(scenario.samples()),
            hub: Vec::new(),
            gravity: StartFrame::of(&scenario.motion).gravity(),
            momenta: scenario.hub.as_ref().map(|body| HybridMomenta::new(body, structure, scenario.motion.gravity)),
            shape: scenario.output.shape_every.map(|_| Shape::default()),
            recovery_s: 0.0,
            diverged_at: None,
            local_errors: Vec::with_capacity(system.order()),
        })
    }

    /// Records one sample, or stops the run where it diverges.
    fn record(&mut self, sample: &Sample, sample_every: usize) -> ControlFlow<()> {
        // Kept from every sample handed over, the one a divergence stops at included.
        self.local_errors.clear();
        self.local_errors.extend_from_slice(sample.local_errors);
        let q: &[f64] = match &mut self.expand {
            Some((phi, q_full)) => {
                // q = Phi p, column by column over contiguous slices (the strided column
                // iterator did not vectorise, and was a third of a reduced run at dt = 1e-2).
                q_full.fill(0.0);
                for (j, pj) in sample.q.iter().enumerate() {
                    q_full.iter_mut().zip(phi.column(j).as_slice()).for_each(|(qi, fi)| *qi += pj * fi);
                }
                q_full
            }
            None => sample.q,
        };
        let recovery_start = Instant::now();
        let mut row = vec![0.0; self.points.width()];
        // Judged on the coordinates themselves first: the second-order recovery of a runaway
        // linear solution can stay bounded.
        let beyond = |x: &[f64]| x.iter().any(|x| !x.is_finite() || x.abs() > self.bound);
        let unbounded = beyond(q) || {
            self.points.recover(q, &mut row);
            beyond(&row)
        };
        if unbounded {
            self.diverged_at = Some((sample.t, Divergence::Unbounded));
            return ControlFlow::Break(());
        }
        // A deflection beyond small-deflection theory is where a statically unstable linear
        // model has visibly started to run away (slow exponential growth, as just above a
        // buckling load, may never reach `bound`): check there, and again each time the
        // deflection grows tenfold.
        let state = match sample.hub {
            Some(hub) => hub.motion.frame_state(self.gravity),
            None => self.scenario.motion.state(sample.t),
        };
        if q.iter().any(|x| x.abs() > self.instability_check_at) {
            self.instability_check_at *= 10.0;
            if !statically_stable(self.system, &state) {
                self.diverged_at = Some((sample.t, Divergence::StaticallyUnstable));
                return ControlFlow::Break(());
            }
        }
        let mut section = vec![0.0; PER_BEAM * self.beams];
        self.sections.evaluate(sample.q, sample.v, sample.a, &state, &mut section);
        if let (Some(shape), Some(every)) = (self.shape.as_mut(), self.scenario.output.shape_every) {
            shape.record(sample.step / sample_every, every, sample.t, || self.points.node_displacements(q));
        }
        self.recovery_s += recovery_start.elapsed().as_secs_f64();
        self.times.push(sample.t);
        self.rows.push(row);
        self.loads.push(section);
        if let Some(h) = sample.hub {
            let m = h.motion;
            self.hub.push([m.angle, m.omega, h.torque, m.position[0], m.position[1]]);
            if let Some(momenta) = &mut self.momenta {
                momenta.record(self.system, sample, &h);
            }
        }
        ControlFlow::Continue(())
    }
}

/// The linear models' momenta, their hub equations' ([`hybrid::momenta`]), against what the
/// drive and gravity put in: about a fixed pivot without gravity the angular momentum against
/// the torque's impulse; for a free hub the linear momentum against `m_t g t + int F dt`.
struct HybridMomenta<'a> {
    body: &'a HubBody,
    carried: RigidBody,
    gravity: [f64; 2],
    /// H_0 and P_0.
    start: Option<(f64, [f64; 2])>,
    angular: Option<Balance>,
    linear: Option<Balance>,
}

impl<'a> HybridMomenta<'a> {
    fn new(body: &'a HubBody, structure: &Structure, gravity: [f64; 2]) -> Self {
        HybridMomenta {
            body,
            carried: RigidBody::of(structure),
            gravity,
            start: None,
            angular: (!body.floats() && gravity == [0.0, 0.0]).then(Balance::default),
            linear: body.floats().then(Balance::default),
        }
    }

    fn record(&mut self, system: &LinearSystem, sample: &Sample, hub: &HubSample) {
        let m = &hub.motion;
        let (h, p) = hybrid::momenta(system, self.body, &self.carried, (sample.q, sample.v), m);
        let (h0, p0) = *self.start.get_or_insert((h, p));
        if let Some(angular) = &mut self.angular {
            angular.record(h - h0, hub.impulse);
        }
        if let Some(linear) = &mut self.linear {
            let hub_mass = self.body.free_mass().unwrap_or(0.0);
            let mass = hub_mass + self.carried.mass;
            for k in 0..2 {
                linear.record(p[k] - p0[k], mass * self.gravity[k] * sample.t + hub.force_impulse[k]);
                linear.widen(hub_mass * m.velocity[k]);
            }
        }
    }

    fn balances(&self) -> Balances {
        Balances { energy: None, angular_momentum: self.angular, linear_momentum: self.linear }
    }
}

/// Deflections above this fraction of the structure's length are beyond small-deflection theory.
pub const LARGE_DEFLECTION: f64 = 0.1;

/// A warning when a linear model's largest beam-end displacement exceeds [`LARGE_DEFLECTION`]
/// of the structure's length.
fn large_deflection_warning(times: &[f64], rows: &[Vec<f64>], length: f64) -> Option<String> {
    let (t, d) = times
        .iter()
        .zip(rows)
        .map(|(t, r)| (*t, r.iter().fold(0.0_f64, |m, x| m.max(x.abs()))))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    (d > LARGE_DEFLECTION * length).then(|| {
        format!(
            "the largest displacement, {d:.3} m at t = {t:.2} s, is {:.0} % of the structure's length: beyond \
             small-deflection theory, so the linear models are qualitative here; the nonlinear model \
             (models = [\"nonlinear\"]) tells how far off they are",
            100.0 * d / length
        )
    })
}

/// A check (the time step's estimated error, a reduced basis against a larger one) beyond this
/// fraction of the largest beam-end deflection is a warning: the result is not what it claims.
pub const CHECK_WARNING: f64 = 0.01;

/// Caps each point's summed local errors at [`STEP_ERROR_BOUND`] times its peak |v|: an
/// unresolved mode's error saturates near its amplitude while the sum of its local errors grows
/// with every step.
fn bound_step_errors(response: &mut Response) {
    let peaks = response.peak_laterals();
    response.step_errors.iter_mut().zip(peaks).for_each(|(e, p)| *e = e.min(STEP_ERROR_BOUND * p));
}

/// The largest error a bounded response can carry, over its peak: its own swing and the true one.
pub const STEP_ERROR_BOUND: f64 = 2.0;

/// A warning when the estimated step error of a point exceeds [`CHECK_WARNING`] of the largest
/// deflection.
fn step_error_warning(response: &Response, dt: f64) -> Option<String> {
    let peak = response.largest_deflection();
    let (k, e) = response.largest_step_error()?;
    let remedy = match e < STEP_ERROR_BOUND * response.peak_lateral(k) {
        // The error goes as dt^2.
        true => format!("dt / {} brings it under 1 %", (e / (CHECK_WARNING * peak)).sqrt().ceil()),
        false => "as large as the response itself: a much smaller dt".to_owned(),
    };
    (e > CHECK_WARNING * peak).then(|| {
        format!(
            "the time step's estimated error at {} is {e:.3e} m, {:.1} % of the largest deflection: dt = {dt:e} s \
             does not resolve the response ({remedy})",
            response.points[k],
            100.0 * e / peak,
        )
    })
}

/// Is `K + K_G(t) - omega^2 M` positive definite at `state`?
fn statically_stable(system: &LinearSystem, state: &MotionState) -> bool {
    let mut k_eff = system.stiffness.clone();
    system.effective_stiffness(&state.c, &mut k_eff);
    k_eff.is_positive_definite()
}

/// Integrates the geometrically nonlinear model of the scenario's structure.
pub(crate) fn simulate_nonlinear(scenario: &Scenario, full: &FullModel, progress: &mut dyn FnMut(usize)) -> Response {
    let structure = &full.structure;
    let model =
        NonlinearModel::new(structure).with_damping(full.damping.map(|d| d.rayleigh)).with_hub(scenario.hub.clone());
    let gravity = StartFrame::of(&scenario.motion).gravity();
    let mut hub_rows = Vec::new();
    let hub_mass = scenario.hub.as_ref().map_or(0.0, |body| body.mass_matrix()[0]);
    let (mut energy, mut momentum, mut linear) = (Balance::default(), Balance::default(), Balance::default());
    let mut at_start = None;
    let points = OutputPoints::beam_ends(structure, scenario.output.recovery);
    let bound = DIVERGENCE_FACTOR * structure.length_scale();
    let grid = TimeGrid {
        dt: scenario.simulation.dt,
        steps: scenario.simulation.steps,
        sample_every: scenario.output.sample_every,
    };
    let mut times = Vec::with_capacity(scenario.samples());
    let mut rows = Vec::with_capacity(scenario.samples());
    let mut loads = Vec::with_capacity(scenario.samples());
    let mut shape = scenario.output.shape_every.map(|_| Shape::default());
    let mut diverged = None;
    let mut recovery_s = 0.0;
    let mut local_errors = Vec::new();
    let start = Instant::now();
    let scheme =
        scenario.simulation.rho_infinity.map_or(TimeScheme::AVERAGE_ACCELERATION, TimeScheme::generalized_alpha);
    let q0 = match scenario.initial {
        InitialState::Rest => Ok(vec![0.0; model.dofs()]),
        InitialState::Static => nonlinear::static_equilibrium(&model, &scenario.motion),
    };
    let integration = match q0 {
        Err(error) => Err(Stopped { stats: IntegrationStats::default(), error }),
        Ok(q0) => {
            let observe = |sample: &Sample| {
                local_errors.clear();
                local_errors.extend_from_slice(sample.local_errors);
                let mut row = vec![0.0; points.width()];
                let mut section = vec![0.0; PER_BEAM * structure.beams().len()];
                let t0 = Instant::now();
                let hub = match sample.hub {
                    Some(h) => h.motion,
                    None => HubInstant::prescribed(&scenario.motion, sample.t),
                };
                model.recover(sample.q, &hub, &mut row);
                model.root_loads(sample.q, sample.v, sample.a, &hub, gravity, &mut section);
                if row.iter().any(|x| !x.is_finite() || x.abs() > bound) {
                    diverged = Some((
                        sample.t,
                        Divergence::Unbounded,
                        "the displacement became non-finite or exceeded 1000 structure lengths".to_owned(),
                    ));
                    return ControlFlow::Break(());
                }
                // Only a sample whose row is written has a frame.
                if let (Some(shape), Some(every)) = (shape.as_mut(), scenario.output.shape_every) {
                    shape.record(sample.step / grid.sample_every, every, sample.t, || {
                        model.node_displacements(sample.q, &hub)
                    });
                }
                recovery_s += t0.elapsed().as_secs_f64();
                times.push(sample.t);
                rows.push(row);
                loads.push(section);
                if let Some(h) = sample.hub {
                    hub_rows.push([hub.angle, hub.omega, h.torque, hub.position[0], hub.position[1]]);
                    let m = model.mechanics(sample.q, sample.v, &hub, gravity);
                    let e = m.kinetic + m.elastic + m.potential;
                    let (e0, m0) = *at_start.get_or_insert((e, m));
                    energy.record(e - e0, h.work);
                    momentum.record(m.angular_momentum - m0.angular_momentum, h.impulse);
                    for k in 0..2 {
                        linear.record(
                            m.momentum[k] - m0.momentum[k],
                            m.mass * gravity[k] * sample.t + h.force_impulse[k],
                        );
                        linear.widen(hub_mass * hub.velocity[k]);
                    }
                }
                progress(sample.step);
                ControlFlow::Continue(())
            };
            match scenario.simulation.step_tolerance {
                None => nonlinear::integrate(&model, &scenario.motion, grid, scheme, &q0, observe),
                Some(tolerance) => {
                    let control = StepControl { tolerance, t_end: scenario.simulation.t_end };
                    nonlinear::integrate_adaptive(&model, &scenario.motion, grid, control, scheme, &q0, observe)
                }
            }
        }
    };
    let integration_s = start.elapsed().as_secs_f64();
    let (stats, failure) = match integration {
        Ok(stats) => (stats, None),
        Err(Stopped { stats, error }) => {
            (stats, Some((error.t(), Divergence::Step(error), step_failure_cause(scenario, error))))
        }
    };
    let status = match diverged.or(failure) {
        None => Status::Ok,
        Some((t, reason, cause)) => Status::Diverged { t, reason, cause },
    };
    let step_errors = if local_errors.is_empty() { vec![] } else { points.lateral_bounds(&local_errors) };
    let mut response = Response {
        model: ModelKind::Nonlinear,
        points: points.names().to_vec(),
        times,
        rows,
        beams: structure.beam_names().to_vec(),
        loads,
        hub: hub_rows,
        hub_columns: hub_columns(scenario),
        balances: scenario.hub.as_ref().map(|body| Balances {
            energy: full.damping.is_none().then_some(energy),
            angular_momentum: (gravity == [0.0, 0.0]).then_some(momentum),
            linear_momentum: body.floats().then_some(linear),
        }),
        shape,
        status,
        stats,
        dofs: model.dofs(),
        integration_s,
        recovery_s,
        step_errors,
        basis_check: None,
        warnings: vec![],
    };
    bound_step_errors(&mut response);
    // An adaptive step holds its own estimate to its tolerance.
    if scenario.simulation.step_tolerance.is_none() {
        response.warnings.extend(step_error_warning(&response, scenario.simulation.dt));
    }
    response
}

/// The sentence `summary.json` gives a failed step of the nonlinear model, with its remedy.
fn step_failure_cause(scenario: &Scenario, error: StepError) -> String {
    let at_start = error.t() == 0.0 && scenario.initial == InitialState::Static;
    match error {
        StepError::NotConverged { correction, .. } if at_start => format!(
            "initial.state = \"static\": Newton's iteration found no static equilibrium under the loads at t = 0 \
            (last correction {correction:.3e}); the structure may buckle under them"
        ),
        StepError::Singular { .. } if at_start => "initial.state = \"static\": the tangent stiffness became singular \
            on the way to the static equilibrium at t = 0 (buckling under the loads at t = 0)"
            .to_owned(),
        StepError::NotConverged { t, correction } => format!(
            "Newton's iteration did not converge at t = {} s (last correction {correction:.3e}); a smaller dt, or \
            simulation.rho_infinity below {} (more numerical damping of the modes the step cannot resolve), may help",
            crate::format::decimal(t),
            scenario.simulation.rho_infinity.map_or(
                "1, the trapezoidal \
                rule's"
                    .to_owned(),
                |rho| format!("the {rho} used")
            ),
        ),
        StepError::ToleranceUnreachable { t, dt } => format!(
            "to keep within simulation.step_tolerance the step would have had to fall to {dt:.3e} s at t = {} s \
            (below 1/{} of dt); a larger step_tolerance is within reach",
            crate::format::decimal(t),
            (1.0 / crate::time::scheme::SHORTEST_STEP).round()
        ),
        StepError::HubInertiaLost { .. } => error.to_string(),
        StepError::Singular { t, .. } => {
            format!(
                "the tangent stiffness became singular at t = {} s (buckling or \
                collapse)",
                crate::format::decimal(t)
            )
        }
    }
}

/// The likely reason a response diverged at `t`: the effective stiffness
/// `K + K_G(t) - omega^2 M` has lost positive definiteness (a static instability), or not.
fn divergence_cause(scenario: &Scenario, full: &FullModel, system: &LinearSystem, t: f64) -> String {
    let state = scenario.motion.state(t);
    if statically_stable(system, &state) {
        return format!(
            "the response exceeded {DIVERGENCE_FACTOR} times the structure's length while the effective \
             stiffness stayed positive definite (omega = {:.3} rad/s)",
            state.omega
        );
    }
    let first = full.system.lowest_modes(1).ok().and_then(|m| m.pairs.values.first().map(|l| l.sqrt()));
    match (scenario.simulation.stiffening, first) {
        (false, Some(w1)) if state.omega.abs() > w1 => format!(
            "no stiffening and omega = {:.3} rad/s above the first natural frequency {w1:.2} rad/s: the \
             conventional linear model is unstable there; set simulation.stiffening = true",
            state.omega.abs()
        ),
        _ => format!(
            "the effective stiffness K + K_G - omega^2 M is not positive definite at t = {} s \
             (omega = {:.3} rad/s, hub acceleration less gravity [{:.3}, {:.3}] m/s^2 in the hub frame): the \
             motion or gravity loads the structure beyond its stability limit (buckling under its own \
             inertia or weight, or a spin above the critical speed)",
            crate::format::decimal(t),
            state.omega,
            state.c[LoadTerm::HubX],
            state.c[LoadTerm::HubY]
        ),
    }
}

/// Everything one `flexbeam run` produced.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub full: FullModel,
    pub reduced: Option<ReducedModel>,
    /// In the scenario's model order.
    pub responses: Vec<Response>,
    /// The models that could not be built or integrated ([`run_each`]; empty from [`run`]).
    pub failed: Vec<SimulationError>,
}

impl RunResult {
    /// The response of one model, if it was run.
    pub fn response(&self, kind: ModelKind) -> Option<&Response> {
        self.responses.iter().find(|r| r.model == kind)
    }

    /// The most accurate model that ran, the one the others are measured against: the
    /// nonlinear, else the full, else the reduced model; one that ran to the end before one
    /// that diverged. None when only one model ran.
    pub fn reference(&self) -> Option<&Response> {
        if self.responses.len() < 2 {
            return None;
        }
        let rank = |r: &&Response| {
            (r.status == Status::Ok, ModelKind::BY_ACCURACY.iter().position(|k| *k == r.model).map(|i| usize::MAX - i))
        };
        self.responses.iter().max_by_key(rank)
    }

    /// The pairs of models compared in a run's summary, (model, against): every model against
    /// the reference, and the reduced model against the full one whenever both ran.
    pub fn compared_pairs(&self) -> Vec<(&Response, &Response)> {
        let Some(reference) = self.reference() else { return Vec::new() };
        let mut pairs = Vec::new();
        if let (Some(full), Some(reduced)) = (self.response(ModelKind::Full), self.response(ModelKind::Reduced)) {
            pairs.push((reduced, full));
        }
        for r in self.responses.iter().filter(|r| r.model != reference.model) {
            let linear_pair = [r.model, reference.model].contains(&ModelKind::Full)
                && [r.model, reference.model].contains(&ModelKind::Reduced);
            if !linear_pair {
                pairs.push((r, reference));
            }
        }
        pairs
    }
}

/// Builds and integrates every model the scenario asks for.
pub fn run(scenario: &Scenario, progress: &mut dyn FnMut(ModelKind, usize)) -> Result<RunResult, SimulationError> {
    let mut result = run_each(scenario, progress)?;
    match result.failed.is_empty() {
        true => Ok(result),
        false => Err(result.failed.remove(0)),
    }
}

/// [`run`], where a model that cannot be built or integrated is set aside in
/// [`RunResult::failed`] and the others still run. Only a full model that cannot be built (every
/// model stands on its structure, and the linear ones on its matrices) fails the whole run.
pub fn run_each(scenario: &Scenario, progress: &mut dyn FnMut(ModelKind, usize)) -> Result<RunResult, SimulationError> {
    run_each_reusing(scenario, &[], progress)
}

/// `scenario` reduced to what a run of `kind` reads: that model alone, and the settings only the
/// other models read at their defaults (the linear models' stiffening and reduced basis, the
/// nonlinear model's scheme). Two runs of `kind` are the same run exactly when their keys are equal.
pub fn run_key(scenario: &Scenario, kind: ModelKind) -> Scenario {
    let mut key = scenario.with_models(&[kind]);
    let sim = &mut key.simulation;
    if kind != ModelKind::Reduced {
        (sim.modes, sim.correction_modes) = (defaults::MODES, defaults::CORRECTION_MODES);
    }
    match kind {
        ModelKind::Nonlinear => sim.stiffening = defaults::STIFFENING,
        ModelKind::Full | ModelKind::Reduced => sim.rho_infinity = Some(defaults::RHO_INFINITY),
    }
    key
}

/// [`run_each`], taking each model's response from `known` (keyed by [`run_key`]) where it holds
/// that very run, as a plan does for the run it chose.
pub fn run_each_reusing(
    scenario: &Scenario,
    known: &[(Scenario, Response)],
    progress: &mut dyn FnMut(ModelKind, usize),
) -> Result<RunResult, SimulationError> {
    let full = FullModel::build(scenario).map_err(|e| e.of(ModelKind::Full))?;
    let mut failed = Vec::new();
    let reduced = if scenario.simulation.models.contains(&ModelKind::Reduced) {
        ReducedModel::build(scenario, &full).map_err(|e| failed.push(e.of(ModelKind::Reduced))).ok()
    } else {
        None
    };
    let mut responses = Vec::new();
    for &kind in &scenario.simulation.models {
        let key = run_key(scenario, kind);
        if let Some((_, response)) = known.iter().find(|(k, _)| *k == key) {
            progress(kind, response.stats.steps);
            responses.push(response.clone());
            continue;
        }
        let mut report = |step| progress(kind, step);
        let response = match kind {
            ModelKind::Full => simulate(scenario, &full, kind, &full.system, None, &mut report),
            ModelKind::Reduced => match reduced.as_ref() {
                Some(r) => simulate(scenario, &full, kind, &r.system, Some(&r.basis.shapes), &mut report)
                    .map(|response| with_basis_check(scenario, &full, response)),
                None => continue,
            },
            ModelKind::Nonlinear => Ok(simulate_nonlinear(scenario, &full, &mut report)),
        };
        match response {
            Ok(response) => responses.push(response),
            Err(e) => failed.push(e.of(kind)),
        }
    }
    Ok(RunResult { full, reduced, responses, failed })
}

/// A hub body's reduced `response` with its [`BasisCheck`] and the check's warning (a check run
/// that fails leaves the response unchecked, and says so).
fn with_basis_check(scenario: &Scenario, full: &FullModel, mut response: Response) -> Response {
    if scenario.hub.is_some() {
        match BasisCheck::of(scenario, full, &response) {
            Ok(check) => {
                response.warnings.extend(check.as_ref().and_then(|c| c.warning(scenario.simulation.modes)));
                response.basis_check = check;
            }
            Err(e) => response.warnings.push(format!("the reduced basis's check with two more modes failed: {e}")),
        }
    }
    response
}

/// Largest |a - b| of each point's `_v` over the samples both responses have, m.
pub fn max_lateral_difference(a: &Response, b: &Response) -> Vec<f64> {
    (0..a.points.len())
        .map(|k| a.lateral(k).zip(b.lateral(k)).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beam(extra: &str) -> Scenario {
        let text = format!(
            "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 2\n[motion]\nprofile = \"constant\"\n\
             omega_s = 1.0\n{extra}[simulation]\nt_end = 1.0\nmodels = [\"full\", \"nonlinear\"]\n"
        );
        Scenario::from_toml(&text, "r.toml".as_ref(), "r").unwrap()
    }

    /// A failed step at t = 0 of a static start is the static problem's failure; at t = 0 of a
    /// start from rest, or later, the time step's.
    #[test]
    fn a_failed_static_start_says_so() {
        let (rest, still) = (beam(""), beam("[initial]\nstate = \"static\"\n"));
        let unconverged = |t| StepError::NotConverged { t, correction: 1e-3 };
        let singular = |t| StepError::Singular { t, column: None };
        for error in [unconverged(0.0), singular(0.0)] {
            assert!(step_failure_cause(&still, error).starts_with("initial.state = \"static\""), "{error:?}");
            assert!(!step_failure_cause(&rest, error).starts_with("initial.state"), "{error:?}");
            assert!(!step_failure_cause(&still, StepError::NotConverged { t: 0.5, correction: 1e-3 })
                .starts_with("initial.state"));
        }
        assert!(step_failure_cause(&still, unconverged(0.0)).contains("no static equilibrium"));
        assert!(step_failure_cause(&still, singular(0.0)).contains("tangent stiffness became singular"));
    }

    /// A model's known run is taken where its key is the scenario's, and only there.
    #[test]
    fn a_known_run_is_taken_for_its_own_key_only() {
        let s = beam("");
        let mut fresh = run(&s, &mut |_, _| {}).unwrap();
        let mut known = fresh.responses.remove(0);
        known.integration_s = -1.0; // no real run takes a negative time
        let keyed = [(run_key(&s, ModelKind::Full), known.clone())];
        let taken = run_each_reusing(&s, &keyed, &mut |_, _| {}).unwrap();
        assert_eq!(taken.responses[0].integration_s, -1.0);
        assert!(taken.responses[1].integration_s >= 0.0, "the nonlinear model was not known");
        let other = [(run_key(&s.with_stiffening(false), ModelKind::Full), known)];
        let made = run_each_reusing(&s, &other, &mut |_, _| {}).unwrap();
        assert!(made.responses[0].integration_s >= 0.0, "another scenario's run is not taken");
        // What only the other models read does not tell two runs apart.
        let reduced_basis = s.with_basis(4, true);
        assert_eq!(run_key(&reduced_basis, ModelKind::Full), run_key(&s, ModelKind::Full));
        assert_ne!(run_key(&reduced_basis, ModelKind::Reduced), run_key(&s, ModelKind::Reduced));
        assert_eq!(run_key(&s.with_stiffening(false), ModelKind::Nonlinear), run_key(&s, ModelKind::Nonlinear));
    }

    /// A balance keeps the largest departure of a change from its input and the largest of
    /// either, and reads the one over the other: here 0.5 J of 3.5 J. Nothing moved, it reads 0;
    /// a departure that is not a number, NaN.
    #[test]
    fn a_balance_reads_its_largest_departure_over_its_largest_term() {
        let mut b = Balance::default();
        assert_eq!(b.relative(), 0.0, "nothing moved");
        b.record(2.0, 1.5);
        b.record(-3.0, -3.5);
        b.record(1.0, 0.9);
        assert_eq!((b.departure, b.scale), (0.5, 3.5));
        assert!((b.relative() - 0.5 / 3.5).abs() < 1e-15, "{}", b.relative());
        // A departure that is not a number is not lost in the largest.
        b.record(f64::NAN, 0.0);
        b.record(1.0, 1.0);
        assert!(b.relative().is_nan());
    }

    /// The recorder stops a run whose coordinates are not finite or beyond the bound (twice the
    /// structure's size and more), and records one that is not.
    #[test]
    fn the_recorder_stops_a_run_at_a_non_finite_or_runaway_sample() {
        let scenario = beam("");
        let full = FullModel::build(&scenario).unwrap();
        let n = full.system.order();
        let bound = DIVERGENCE_FACTOR * full.structure.length_scale();
        let zeros = vec![0.0; n];
        let verdict = |q: &[f64]| {
            let mut recorder = LinearRecorder::new(&scenario, &full, &full.system, None).unwrap();
            let sample =
                Sample { step: 1, t: 0.5, q, v: &zeros, a: &zeros, iterations: 0, local_errors: &zeros, hub: None };
            let flow = recorder.record(&sample, 1);
            // The recovery's cost is timed, and only where the sample is kept.
            assert_eq!(recorder.recovery_s > 0.0, flow.is_continue(), "{}", recorder.recovery_s);
            (flow, recorder.diverged_at, recorder.rows.len())
        };
        let mut small = zeros.clone();
        small[n - 2] = 1e-3;
        assert_eq!(verdict(&small), (ControlFlow::Continue(()), None, 1));
        for bad in [f64::NAN, f64::INFINITY, 1.01 * bound, -1.01 * bound] {
            let mut q = zeros.clone();
            q[n - 2] = bad;
            assert_eq!(verdict(&q), (ControlFlow::Break(()), Some((0.5, Divergence::Unbounded)), 0), "{bad}");
        }
    }
}
