//! `simulation.model = "auto"`: choose the cheapest model that meets a stated tolerance, and
//! say why, from a-posteriori estimates that are cheap to compute.
//!
//! The linear plan estimates each error source on its own and holds it below a quarter of the
//! tolerance, so that their sum stays below it:
//! - mesh: element size halved until the static beam-end deflection under the peak inertia load
//!   and the three lowest frequencies change by less than that;
//! - stiffening: kept when dropping it changes that static deflection by more than that
//!   (always, when the unstiffened model would be unstable);
//! - modes: the reduced model (with static correction vectors, which carry the quasi-static
//!   part of every load) run with m and m + 2 modes, m growing until they agree;
//! - dt: the model run at dt and dt / 2; the difference, times 4/3 for a second-order scheme,
//!   estimates the error at dt.
//!
//! The linearisation: the nonlinear model (generalized-alpha, rho_infinity 0.8) against the full
//! linear one on the planned mesh, at a step fine enough for the nonlinear model (at most 2.5e-3 s). The linear model's estimated
//! error against the truth is its discretisation estimate plus that difference.
//!
//! Where that exceeds the tolerance (or the linear models diverge), the nonlinear model is
//! planned the same way, each of its two error sources held below half the tolerance: the mesh
//! by a half-size check at the coarsest step (16/15 of the difference: the element converges as
//! h^4), then dt on that mesh by a half-step check (4/3 of the difference) or the Richardson
//! estimate of the finer step's error; the trapezoidal rule first, generalized-alpha with
//! `rho_infinity = 0.8` where it fails. With `max_time_s`, a refinement whose run is
//! predicted (from the run before it, each halving doubling the cost) to take longer is not
//! tried, and the plan runs the best it found and says the tolerance is not met.

use std::time::Instant;

use crate::analysis::recovery::OutputPoints;
use std::sync::Mutex;

use crate::analysis::simulation::{
    max_lateral_difference, run, run_each_reusing, run_key, FullModel, Response, RunResult, SimulationError, Status,
};
use crate::fe::assembly::LinearSystem;
use crate::fe::reduction::modal_basis;
use crate::model::defaults;
use crate::model::motion::{LoadTerm, PerTerm};
use crate::model::scenario::Recovery;
use crate::model::scenario::{AutoRequest, ModelKind, Scenario};
use crate::model::structure::Structure;
use crate::study::reference::nonlinear_run;
use crate::study::richardson::Convergence;

/// What a choice of the plan decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    Elements,
    Stiffening,
    Modes,
    Dt,
    NonlinearElements,
    NonlinearDt,
    RhoInfinity,
    Model,
}

impl Decision {
    /// Its name in the plan's text and JSON (`"what"`).
    pub fn name(self) -> &'static str {
        match self {
            Decision::Elements => "elements",
            Decision::Stiffening => "stiffening",
            Decision::Modes => "modes",
            Decision::Dt => "dt",
            Decision::NonlinearElements => "nonlinear elements",
            Decision::NonlinearDt => "nonlinear dt",
            Decision::RhoInfinity => "rho_infinity",
            Decision::Model => "model",
        }
    }
}

/// One decision of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub what: Decision,
    pub value: String,
    pub reason: String,
    /// Estimated error contribution, relative to the peak deflection.
    pub estimate: Option<f64>,
}

/// The chosen model and why.
#[derive(Clone, Debug)]
pub struct Plan {
    pub tolerance: f64,
    /// The concrete scenario to run.
    pub scenario: Scenario,
    /// The runs of its models that planning made, keyed by [`run_key`]: [`Plan::run`] takes
    /// them instead of running them again.
    pub runs: Vec<(Scenario, Response)>,
    pub choices: Vec<Choice>,
    /// The model chosen.
    pub model: ModelKind,
    /// The chosen model's estimated error against the truth, relative to the peak: for a linear
    /// model its discretisation estimate plus the linear-against-nonlinear difference, for the
    /// nonlinear model its step and mesh estimates.
    pub estimated_error: f64,
    /// The linear plan's discretisation estimate, against the converged linear model (None when
    /// no linear model is a candidate).
    pub linear_estimate: Option<f64>,
    /// Difference between the linear and the nonlinear model, relative to the peak (None when
    /// not checked, or when the nonlinear model did not run; infinite when the linear diverged).
    pub linearization: Option<f64>,
    /// Whether the linearisation was checked (a moving hub, a linear candidate).
    pub linearization_checked: bool,
    /// The nonlinear plan's estimate, when it was planned.
    pub nonlinear_estimate: Option<f64>,
    /// The planned nonlinear run's wall time while planning, s.
    pub nonlinear_run_s: Option<f64>,
    /// Whether the chosen model's estimate meets the tolerance.
    pub meets_tolerance: bool,
    /// Why not, when it does not.
    pub not_met: Option<String>,
    /// The first divergence of a linear model met while planning (which model, when, why).
    pub linear_divergence: Option<String>,
    pub planning_s: f64,
}

/// The coefficients c = (a_A1 - g_1, a_A2 - g_2, omega', omega^2) at their largest over the run:
/// each the value of largest magnitude among 400 evenly spaced instants and the spin's peaks.
fn peak_load(s: &Scenario) -> PerTerm<f64> {
    const INSTANTS: usize = 400;
    let mut peak = PerTerm([0.0_f64; 4]);
    for k in 0..=INSTANTS {
        let c = s.motion.state(s.simulation.t_end * k as f64 / INSTANTS as f64).c;
        for j in LoadTerm::ALL {
            if c[j].abs() > peak[j].abs() {
                peak[j] = c[j];
            }
        }
    }
    let w = s.motion.spin.peak_rate();
    peak[LoadTerm::SpinSquared] = w * w;
    peak[LoadTerm::SpinAcceleration] = peak[LoadTerm::SpinAcceleration].signum() * s.motion.spin.peak_acceleration();
    peak
}

/// Static beam-end deflections `[v, u, ...]` under the load coefficients `c` (linear recovery),
/// or None when the stiffness is singular.
fn static_deflection(structure: &Structure, system: &LinearSystem, c: &PerTerm<f64>) -> Option<Vec<f64>> {
    let (q, _) =
        crate::analysis::statics::equilibrium(system, c, crate::analysis::statics::StaticModel::Stiffened).ok()?;
    let points = OutputPoints::beam_ends(structure, Recovery::Linear);
    let mut out = vec![0.0; points.width()];
    points.recover(&q, &mut out);
    Some(out)
}

fn relative_change(a: &[f64], b: &[f64]) -> f64 {
    let peak = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if peak == 0.0 {
        return 0.0;
    }
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / peak
}

/// The scenario meshed at element size `h` where the file did not fix the element count.
fn meshed(s: &Scenario, request: &AutoRequest, h: f64) -> Scenario {
    let mut out = s.clone();
    for (beam, given) in out.layout.beams.iter_mut().zip(&request.elements_given) {
        if !given {
            beam.elements = ((beam.length / h) - 1e-9).ceil().max(1.0) as usize;
        }
    }
    out
}

/// The mesh that `s` (meshed at `h`) is checked against: the beams flexbeam meshes at `h / 2`,
/// those whose element count the file gives at twice that count (so that a given mesh gets an
/// honest estimate too).
fn refined(s: &Scenario, request: &AutoRequest, h: f64) -> Scenario {
    let mut out = meshed(s, request, h / 2.0);
    for (beam, given) in out.layout.beams.iter_mut().zip(&request.elements_given) {
        if *given {
            beam.elements *= 2;
        }
    }
    out
}

/// Largest element length of a mesh, m.
fn element_size(s: &Scenario) -> f64 {
    s.layout.beams.iter().map(|b| b.length / b.elements as f64).fold(0.0, f64::max)
}

/// Every run the plan makes, by [`run_key`]: a run asked for twice is made once, and the run
/// the plan chooses is taken from here instead of being made again.
#[derive(Default)]
struct RunLog(Mutex<Vec<(Scenario, Timed)>>);

impl RunLog {
    /// `kind` alone on `s`: its response and wall time, s.
    fn run(&self, s: &Scenario, kind: ModelKind) -> Result<Timed, SimulationError> {
        let key = run_key(s, kind);
        if let Some(known) = self.get(&key) {
            return Ok(known);
        }
        let timed = match kind {
            ModelKind::Nonlinear => nonlinear_run(&key)?,
            _ => {
                let start = Instant::now();
                let mut result = run(&key, &mut |_, _| {})?;
                (result.responses.remove(0), start.elapsed().as_secs_f64())
            }
        };
        self.0.lock().expect("a planning run panicked").push((key, timed.clone()));
        Ok(timed)
    }

    fn response(&self, s: &Scenario, kind: ModelKind) -> Result<Response, SimulationError> {
        Ok(self.run(s, kind)?.0)
    }

    fn get(&self, key: &Scenario) -> Option<Timed> {
        let runs = self.0.lock().expect("a planning run panicked");
        runs.iter().find(|(k, _)| k == key).map(|(_, timed)| timed.clone())
    }

    /// Whether the run of `key` has been made (without copying its response).
    fn has(&self, key: &Scenario) -> bool {
        self.0.lock().expect("a planning run panicked").iter().any(|(k, _)| k == key)
    }

    /// The runs of `scenario`'s models that the plan made.
    fn of(&self, scenario: &Scenario) -> Vec<(Scenario, Response)> {
        let keys = scenario.simulation.models.iter().map(|&kind| run_key(scenario, kind));
        keys.filter_map(|key| self.get(&key).map(|(response, _)| (key, response))).collect()
    }
}

/// Which model diverged, when and why, if it did.
fn divergence(r: &Response) -> Option<String> {
    match &r.status {
        Status::Ok => None,
        Status::Diverged { t, cause, .. } => {
            Some(format!("the {} model diverges at t = {t:.2} s ({cause})", r.model.name()))
        }
    }
}

/// Largest |a - b| over all beam ends' `_v`, relative to b's peak; infinite if either diverged.
fn response_difference(a: &Response, b: &Response) -> f64 {
    if !matches!((&a.status, &b.status), (Status::Ok, Status::Ok)) || a.rows.len() != b.rows.len() {
        return f64::INFINITY;
    }
    max_lateral_difference(a, b).into_iter().fold(0.0, f64::max) / b.largest_deflection().max(f64::MIN_POSITIVE)
}

/// Time steps tried, coarse to fine: halvings of the output interval.
fn dt_ladder(s: &Scenario) -> Vec<f64> {
    (0..8)
        .map(|k| s.output.sample_dt / f64::powi(2.0, k))
        .filter(|dt| s.with_dt(*dt, "simulation.dt").is_ok())
        .collect()
}

/// The parts of the plan the linear models share: the mesh and the stiffening.
struct Mesh {
    scenario: Scenario,
    estimate: f64,
}

/// The linear model planned: which one, on what basis and step, and its estimate against the
/// converged linear model.
struct LinearPlan {
    scenario: Scenario,
    kind: ModelKind,
    /// Sum of the mesh, modes and dt estimates.
    estimate: f64,
    divergence: Option<String>,
    /// Whether the step's estimate met its budget.
    dt_within_budget: bool,
}

/// The nonlinear model planned.
struct NonlinearPlan {
    scenario: Scenario,
    /// dt and mesh estimates, each against the step or mesh halved.
    dt_estimate: f64,
    mesh_estimate: f64,
    /// Measured wall time of the chosen run while planning, s.
    run_s: f64,
    /// Why the refinement stopped short of the budgets, when it did.
    stopped: Option<String>,
}

/// "estimated 1.5e-4 (budget 2.5e-4)", or "estimated 4.6e-2, OVER the budget 2.5e-4".
/// The coarsest step of `ladder` whose half-step check `check(dt, next dt)` is within `budget`,
/// else the finest step (`fallback` without a ladder) with a quarter of the last check (second
/// order), which may be within the budget where no pair's check was: the step, its estimate and
/// why, in words that agree with the numbers.
fn coarsest_within<E>(
    ladder: &[f64],
    fallback: f64,
    budget: f64,
    mut check: impl FnMut(f64, f64) -> Result<f64, E>,
) -> Result<(f64, f64, String), E> {
    let mut finest = (*ladder.last().unwrap_or(&fallback), f64::NAN);
    for pair in ladder.windows(2) {
        let estimate = check(pair[0], pair[1])?;
        if estimate < budget {
            return Ok((
                pair[0],
                estimate,
                format!(
                    "the coarsest step whose half-step check is within the budget: {}",
                    against_budget(estimate, budget)
                ),
            ));
        }
        finest = (pair[1], estimate / Convergence::TIME.ratio());
    }
    let reason = if finest.1 < budget {
        format!(
            "the finest step tried, by a quarter of the half-step check that reached it (second order): {}",
            against_budget(finest.1, budget)
        )
    } else {
        format!("no step down to the finest tried meets the budget; the finest: {}", against_budget(finest.1, budget))
    };
    Ok((finest.0, finest.1, reason))
}

fn against_budget(estimate: f64, budget: f64) -> String {
    if !estimate.is_finite() {
        "no estimate (a run diverged, or the half-step run is not possible)".to_owned()
    } else if estimate <= budget {
        format!("estimated {estimate:.1e} of the peak (budget {budget:.1e})")
    } else {
        format!("estimated {estimate:.1e} of the peak, OVER the budget {budget:.1e}")
    }
}

fn plan_mesh(
    scenario: &Scenario,
    request: &AutoRequest,
    c: &PerTerm<f64>,
    budget: f64,
    choices: &mut Vec<Choice>,
) -> Result<Mesh, SimulationError> {
    let longest = scenario.layout.beams.iter().map(|b| b.length).fold(0.0, f64::max);
    let mut h = longest / 2.0;
    let mut s = meshed(scenario, request, h);
    let estimate;
    loop {
        let finer = refined(&s, request, h);
        let (a, b) = (FullModel::build(&s.with_stiffening(true))?, FullModel::build(&finer.with_stiffening(true))?);
        let static_change =
            match (static_deflection(&a.structure, &a.system, c), static_deflection(&b.structure, &b.system, c)) {
                (Some(x), Some(y)) => relative_change(&x, &y),
                _ => f64::INFINITY,
            };
        let modes = 3.min(a.system.order());
        let (wa, wb) = (modal_basis(&a.system, modes)?.frequencies, modal_basis(&b.system, modes)?.frequencies);
        let freq_change = wa.iter().zip(&wb).map(|(x, y)| (x - y).abs() / y).fold(0.0, f64::max);
        let change = static_change.max(freq_change);
        let too_fine = finer.layout.beams.iter().any(|b| b.elements > 400);
        if change < budget || too_fine || request.elements_given.iter().all(|g| *g) {
            estimate = change;
            break;
        }
        h /= 2.0;
        s = meshed(scenario, request, h);
    }
    let elements: Vec<String> = s.layout.beams.iter().map(|b| b.elements.to_string()).collect();
    choices.push(Choice {
        what: Decision::Elements,
        value: elements.join(", "),
        reason: format!(
            "element size {:.3} m: halving it changes the static deflection under the peak inertia load and the \
             three lowest frequencies by {}{}",
            element_size(&s),
            against_budget(estimate, budget).trim_start_matches("estimated ").replacen(" of the peak", "", 1),
            if request.elements_given.iter().any(|g| *g) { "; element counts given in the file are kept" } else { "" }
        ),
        estimate: Some(estimate),
    });
    Ok(Mesh { scenario: s, estimate })
}

fn plan_stiffening(
    scenario: &Scenario,
    request: &AutoRequest,
    mesh: &Scenario,
    c: &PerTerm<f64>,
    budget: f64,
    choices: &mut Vec<Choice>,
) -> Result<bool, SimulationError> {
    let stiff = FullModel::build(&mesh.with_stiffening(true))?;
    let plain = LinearSystem { geometric: None, ..stiff.system.clone() };
    let change =
        match (static_deflection(&stiff.structure, &stiff.system, c), static_deflection(&stiff.structure, &plain, c)) {
            (Some(x), Some(y)) => relative_change(&y, &x),
            _ => f64::INFINITY,
        };
    let mut k_plain = plain.stiffness.clone();
    plain.effective_stiffness(c, &mut k_plain);
    let (stiffening, reason) = if request.stiffening_given {
        (scenario.simulation.stiffening, "given in the file".to_owned())
    } else if scenario.hub.is_some() {
        (true, "kept: a hub body's spin is found by the run, so no load is known before it to judge it by".to_owned())
    } else if !k_plain.is_positive_definite() {
        (true, "required: without it the model is unstable at the peak spin or acceleration".to_owned())
    } else if change > budget {
        (
            true,
            format!("leaving it out changes the static deflection by {change:.1e}, more than the budget {budget:.1e}"),
        )
    } else {
        (false, format!("leaving it out changes the static deflection by only {change:.1e} (budget {budget:.1e})"))
    };
    choices.push(Choice { what: Decision::Stiffening, value: stiffening.to_string(), reason, estimate: None });
    Ok(stiffening)
}

/// The linear model the modes' plan chose, with its basis.
struct ModesPlan {
    /// The reduced model, or the full one where no basis meets the budget.
    kind: ModelKind,
    modes: usize,
    /// The basis's estimated error (0 for the full model).
    estimate: f64,
    /// A divergence of the reduced runs.
    divergence: Option<String>,
}

/// The reduced model's modes (with static corrections) at the fine step `at_fine`: the fewest
/// whose difference to two more is within the budget.
fn plan_modes(
    log: &RunLog,
    s: &Scenario,
    at_fine: &Scenario,
    request: &AutoRequest,
    candidates: &[ModelKind],
    budget: f64,
    choices: &mut Vec<Choice>,
) -> Result<ModesPlan, SimulationError> {
    let dofs = s.dofs();
    let max_modes = 30.min(dofs.saturating_sub(6).max(1));
    let mut modes = if request.modes_given { s.simulation.modes.min(dofs) } else { 1 };
    let (mut estimate, mut divergence_found);
    loop {
        let a = log.response(&at_fine.with_basis(modes, true), ModelKind::Reduced)?;
        let b = log.response(&at_fine.with_basis((modes + 2).min(dofs), true), ModelKind::Reduced)?;
        estimate = response_difference(&a, &b);
        // A reduced model that diverges is unstable, not short of modes: more will not help.
        divergence_found = divergence(&a).or_else(|| divergence(&b));
        if estimate < budget || request.modes_given || modes >= max_modes || divergence_found.is_some() {
            break;
        }
        modes += 1;
    }
    let only_reduced = !candidates.contains(&ModelKind::Full);
    let use_reduced = divergence_found.is_none() && (estimate < budget || request.modes_given || only_reduced);
    let given = if request.modes_given { "given in the file; " } else { "" };
    choices.push(Choice {
        what: Decision::Modes,
        value: if use_reduced { format!("{modes} + static corrections") } else { "none (full model)".into() },
        reason: if use_reduced {
            format!(
                "{given}{modes} and {} modes (with static corrections) differ by \
                {}",
                modes + 2,
                against_budget(estimate, budget).trim_start_matches("estimated ")
            )
        } else if divergence_found.is_some() {
            format!("{given}the reduced models diverge: the full model is used")
        } else {
            format!(
                "even {max_modes} modes leave {estimate:.1e} of the peak (budget {budget:.1e}): the full \
                model is used"
            )
        },
        estimate: Some(if use_reduced { estimate } else { 0.0 }),
    });
    let kind = if use_reduced { ModelKind::Reduced } else { ModelKind::Full };
    Ok(ModesPlan { kind, modes, estimate: if use_reduced { estimate } else { 0.0 }, divergence: divergence_found })
}

/// Modes (when the reduced model is a candidate) and dt of the linear model.
fn plan_linear(
    log: &RunLog,
    s: &Scenario,
    request: &AutoRequest,
    candidates: &[ModelKind],
    mesh_estimate: f64,
    budget: f64,
    choices: &mut Vec<Choice>,
) -> Result<LinearPlan, SimulationError> {
    let ladder = dt_ladder(s);
    let fine_dt =
        if request.dt_given { s.simulation.dt } else { *ladder.get(3).or(ladder.last()).unwrap_or(&s.simulation.dt) };
    let at_fine = s.with_dt(fine_dt, "simulation.dt").unwrap_or_else(|_| s.clone());
    let basis = match candidates.contains(&ModelKind::Reduced) {
        true => plan_modes(log, s, &at_fine, request, candidates, budget, choices)?,
        false => ModesPlan { kind: ModelKind::Full, modes: s.simulation.modes, estimate: 0.0, divergence: None },
    };
    let kind = basis.kind;
    let s = s.with_basis(basis.modes, true).with_models(&[kind]);

    // Time step: the coarsest whose half-step check passes.
    let (dt, dt_estimate, reason) = if request.dt_given {
        let estimate = match s.with_dt(s.simulation.dt / 2.0, "simulation.dt") {
            Ok(half) => Convergence::TIME
                .coarse_error(response_difference(&log.response(&s, kind)?, &log.response(&half, kind)?)),
            Err(_) => f64::NAN,
        };
        (s.simulation.dt, estimate, format!("given in the file: {}", against_budget(estimate, budget)))
    } else {
        coarsest_within(&ladder, s.simulation.dt, budget, |coarse, half| {
            let coarse = s.with_dt(coarse, "simulation.dt").expect("on the ladder");
            let half = s.with_dt(half, "simulation.dt").expect("on the ladder");
            Ok::<f64, SimulationError>(
                Convergence::TIME
                    .coarse_error(response_difference(&log.response(&coarse, kind)?, &log.response(&half, kind)?)),
            )
        })?
    };
    choices.push(Choice { what: Decision::Dt, value: format!("{dt:e}"), reason, estimate: Some(dt_estimate) });
    let s = s.with_dt(dt, "simulation.dt").unwrap_or(s);
    let estimate = mesh_estimate + basis.estimate + if dt_estimate.is_finite() { dt_estimate } else { 0.0 };
    Ok(LinearPlan {
        scenario: s,
        kind,
        estimate,
        divergence: basis.divergence,
        dt_within_budget: dt_estimate <= budget,
    })
}

/// The linear plan's error sources (mesh, modes, step, linearisation), each held below this
/// share of the tolerance so that their sum stays below it.
const LINEAR_ERROR_SOURCES: f64 = 4.0;
/// The nonlinear plan's error sources (mesh, step), each held below this share of the tolerance.
const NONLINEAR_ERROR_SOURCES: f64 = 2.0;

/// The largest step of the linearisation check, s: the check runs at the largest halving of the
/// output interval at or below it, a step the nonlinear plan's ladder holds too, so that a
/// nonlinear plan can take the check's run as its own.
const LINEARISATION_DT: f64 = 2.5e-3;

/// The spectral radius the plan falls back to where the file's scheme fails (and the file does
/// not fix it): generalized-alpha damping the modes the step cannot resolve more.
const FALLBACK_RHO_INFINITY: f64 = 0.8;

/// A planning run's response and its wall time, s.
type Timed = (Response, f64);

/// The linearisation check: the linear model's difference to the nonlinear one.
struct Linearisation {
    /// Relative to the peak; None when the nonlinear model ran at no step tried.
    difference: Option<f64>,
    /// The linear run's divergence, if any.
    divergence: Option<String>,
}

/// The nonlinear model against the full linear one on the mesh of `s`, at the largest step of
/// the ladder at or below `max_dt` and `LINEARISATION_DT`, with generalized-alpha
/// (rho_infinity 0.8, or the file's), halving the step up to three times where it fails. It
/// depends on `s`'s mesh only, not on its model, basis or step.
///
/// At 2.5e-3 the check is a little less exact than at 2e-3, as the nonlinear model's step error
/// enters it (against 4.72e-4 at dt 5e-4, the right angle gives 5.14e-4 at 2.5e-3 and 4.80e-4 at
/// 2e-3; the 10 m beam 2.76e-4 and 2.92e-4 against 3.21e-4), well within the tolerances it
/// serves. (On twice the element size the check would cost half as much, and the difference of
/// the two models hardly moves on the paper's spin-ups: 2.926e-4 of the peak on 8 elements
/// against 2.924e-4 on 16 for the 10 m beam. Near buckling it does: 8.8e-4 against 5.3e-4 under
/// a hub acceleration at 88 % of the critical one, `scenarios/hard/buckling_80.toml`.)
fn linearisation(log: &RunLog, s: &Scenario, max_dt: f64) -> Result<Linearisation, SimulationError> {
    // The file's scheme (generalized-alpha, by default rho_infinity 0.9): at these steps its
    // damping of the low modes is far below the tolerances (on the right-angle case rho_infinity
    // 0.8, 0.9 and 0.95 agree to 3e-6 of the peak), and the plan reuses its runs.
    let rho = s.simulation.rho_infinity;
    let first = linearisation_step(s, max_dt);
    for k in 0..4 {
        let step = first / f64::powi(2.0, k);
        let Ok(candidate) = s.with_dt(step, "simulation.dt") else { continue };
        let candidate = candidate.with_rho_infinity(rho);
        let (nonlinear, _) = log.run(&candidate, ModelKind::Nonlinear)?;
        if nonlinear.status == Status::Ok {
            let linear = log.response(&candidate.with_stiffening(true), ModelKind::Full)?;
            return Ok(Linearisation {
                difference: Some(response_difference(&linear, &nonlinear)),
                divergence: divergence(&linear),
            });
        }
    }
    Ok(Linearisation { difference: None, divergence: None })
}

/// The first step the linearisation check tries: the largest of the ladder at or below `max_dt`
/// and `LINEARISATION_DT`.
fn linearisation_step(s: &Scenario, max_dt: f64) -> f64 {
    let limit = max_dt.min(LINEARISATION_DT);
    dt_ladder(s).into_iter().find(|dt| *dt <= limit * (1.0 + 1e-12)).unwrap_or(limit)
}

/// The error at the finer of two steps `dt` and `dt / 2` whose responses differ by `d`, given
/// the difference `d_coarser` of the pair one halving coarser: d / (2^p - 1), p the observed
/// order log2(d_coarser / d), never credited above 2 (the scheme's order). None when the
/// differences do not fall at least as fast as first order (no asymptotic range to trust).
/// Returns the estimate and the order credited.
fn richardson_fine(d: f64, d_coarser: f64) -> Option<(f64, f64)> {
    if !(d.is_finite() && d_coarser.is_finite()) || d > 0.5 * d_coarser {
        return None;
    }
    let order = Convergence::TIME.order as f64;
    let p = if d > 0.0 { (d_coarser / d).log2().min(order) } else { order };
    Some((d / (f64::powf(2.0, p) - 1.0), p))
}

/// The nonlinear model's runs while planning, with the time-integration scheme they share: the
/// trapezoidal rule until it first fails, generalized-alpha (rho_infinity 0.8) from then on.
struct NonlinearRuns<'a> {
    request: &'a AutoRequest,
    rho: Option<f64>,
    /// Why the scheme is what it is.
    scheme_reason: String,
    /// The plan's runs (the linearisation check's among them), taken instead of running again.
    log: &'a RunLog,
}

impl NonlinearRuns<'_> {
    /// The nonlinear model on `s` (its response and wall time, s), switching to generalized-alpha
    /// and running again the first time the trapezoidal rule fails.
    fn run(&mut self, s: &Scenario) -> Result<Timed, SimulationError> {
        let run = self.log.run(&s.with_rho_infinity(self.rho), ModelKind::Nonlinear)?;
        if self.switches(s, &run.0) {
            return self.log.run(&s.with_rho_infinity(self.rho), ModelKind::Nonlinear);
        }
        Ok(run)
    }

    /// [`Self::run`] on `a` and `b` at once (on two cores where there are), both with the same
    /// scheme: where either makes the trapezoidal rule fail, both again with generalized-alpha.
    fn pair(&mut self, a: &Scenario, b: &Scenario) -> Result<(Timed, Timed), SimulationError> {
        if self.known(a) || self.known(b) {
            return Ok((self.run(a)?, self.run(b)?));
        }
        let run = |s: &Scenario, rho| self.log.run(&s.with_rho_infinity(rho), ModelKind::Nonlinear);
        let both = |rho| rayon::join(|| run(a, rho), || run(b, rho));
        let (ra, rb) = both(self.rho);
        let (ra, rb) = (ra?, rb?);
        if self.switches(a, &ra.0) || self.switches(b, &rb.0) {
            let (ra, rb) = both(self.rho);
            return Ok((ra?, rb?));
        }
        Ok((ra, rb))
    }

    /// Whether `s` has been run before under the current scheme.
    fn known(&self, s: &Scenario) -> bool {
        self.log.has(&run_key(&s.with_rho_infinity(self.rho), ModelKind::Nonlinear))
    }

    /// Whether `r`, a run of `s` under the current scheme, switches it to generalized-alpha (the
    /// trapezoidal rule failed, and the file does not fix the scheme); if so, switches it.
    fn switches(&mut self, s: &Scenario, r: &Response) -> bool {
        if r.status == Status::Ok || self.rho == Some(FALLBACK_RHO_INFINITY) || self.request.rho_given {
            return false;
        }
        let failed = self
            .rho
            .map_or("the trapezoidal rule".to_owned(), |rho| format!("generalized-alpha with rho_infinity {rho}"));
        self.rho = Some(FALLBACK_RHO_INFINITY);
        let at = match r.status {
            Status::Diverged { t, .. } => format!(" at t = {t:.2} s"),
            Status::Ok => String::new(),
        };
        self.scheme_reason = format!(
            "{failed} fails at dt {:e}{at}: rho_infinity {FALLBACK_RHO_INFINITY}, which damps the modes the step \
            cannot resolve more",
            s.simulation.dt
        );
        true
    }
}

/// What the nonlinear model's plan asks of it: the budget of each error source, the ladder of
/// steps (from `dt0` down), and the limit on a run's time.
struct NonlinearAsk<'a> {
    request: &'a AutoRequest,
    budget: f64,
    ladder: Vec<f64>,
}

impl NonlinearAsk<'_> {
    /// Whether a run predicted to take `seconds` exceeds `max_time_s`.
    fn too_slow(&self, seconds: f64) -> bool {
        self.request.max_time_s.is_some_and(|limit| seconds > limit)
    }
}

/// The nonlinear plan as it refines: the scenario so far, its run and that run's time, a run at
/// the next step made beside a mesh check (used if the mesh is kept), and why the refinement
/// stopped short of the budgets.
struct NonlinearRefinement<'a> {
    runs: NonlinearRuns<'a>,
    s: Scenario,
    coarse: Response,
    coarse_s: f64,
    speculative: Option<Timed>,
    stopped: Option<String>,
}

/// The nonlinear model's mesh and step, from the mesh of `mesh` and the step `dt0` on.
///
/// The mesh first, at `dt0`: its half-size difference hardly depends on the step (on the 10 m +
/// 2 m right angle 6.34e-5 of the peak at dt 1e-2 and 6.51e-5 at 1.25e-3; on the zig-zag 1.010e-4
/// and 1.008e-4 at 1e-2 and 2.5e-3), and runs at the coarsest step are the cheapest. Then the
/// step, on that mesh: halved until the half-step check meets the budget, or until the Richardson
/// estimate of the finer step's error (from the last two differences, `richardson_fine`) does,
/// which saves the run at the finest step.
fn plan_nonlinear(
    mesh: &Scenario,
    request: &AutoRequest,
    linear_mesh_estimate: f64,
    dt0: f64,
    budget: f64,
    log: &RunLog,
) -> Result<(NonlinearPlan, [Choice; 3]), SimulationError> {
    let base = mesh.with_models(&[ModelKind::Nonlinear]);
    let ladder: Vec<f64> = dt_ladder(&base).into_iter().filter(|dt| *dt <= dt0 * (1.0 + 1e-12)).collect();
    let ask = NonlinearAsk { request, budget, ladder };
    let mut runs = NonlinearRuns {
        request,
        rho: base.simulation.rho_infinity,
        scheme_reason: if request.rho_given {
            "given in the file".to_owned()
        } else {
            format!("the default, rho_infinity {}, runs", defaults::RHO_INFINITY)
        },
        log,
    };
    let first = ask.ladder.first().copied().unwrap_or(base.simulation.dt);
    let s = base.with_dt(first, "simulation.dt").unwrap_or_else(|_| base.clone());
    let (coarse, coarse_s) = runs.run(&s)?;
    let mut refinement = NonlinearRefinement { runs, s, coarse, coarse_s, speculative: None, stopped: None };
    let (mesh_estimate, mesh_reason) = refinement.refine_mesh(&ask, linear_mesh_estimate)?;
    let mesh_dt = refinement.s.simulation.dt;
    let (dt_estimate, dt_reason) = refinement.refine_step(&ask)?;
    let NonlinearRefinement { runs, s, coarse_s, stopped, .. } = refinement;
    let s = s.with_rho_infinity(runs.rho);
    let elements: Vec<String> = s.layout.beams.iter().map(|b| b.elements.to_string()).collect();
    let choices = [
        Choice {
            what: Decision::NonlinearElements,
            value: elements.join(", "),
            reason: mesh_reason.unwrap_or_else(|| {
                format!(
                    "element size {:.3} m: halving it changes the nonlinear response at dt {mesh_dt:e} by (16/15 of \
                    it) {}",
                    element_size(&s),
                    against_budget(mesh_estimate, budget).trim_start_matches("estimated ")
                )
            }),
            estimate: Some(mesh_estimate),
        },
        Choice {
            what: Decision::NonlinearDt,
            value: format!("{:e}", s.simulation.dt),
            reason: format!("{dt_reason}: {}", against_budget(dt_estimate, budget)),
            estimate: Some(dt_estimate),
        },
        Choice {
            what: Decision::RhoInfinity,
            value: runs.rho.map_or("none (trapezoidal)".to_owned(), |r| r.to_string()),
            reason: runs.scheme_reason,
            estimate: None,
        },
    ];
    Ok((NonlinearPlan { scenario: s, dt_estimate, mesh_estimate, run_s: coarse_s, stopped }, choices))
}

impl NonlinearRefinement<'_> {
    /// Halves the element size at the first step until the half-size check is within the
    /// budget; returns the mesh estimate, and the reason when it is not the check's own. Beside
    /// the first check runs the step check's first run on this mesh, which is needed unless the
    /// mesh is refined.
    fn refine_mesh(
        &mut self,
        ask: &NonlinearAsk,
        linear_mesh_estimate: f64,
    ) -> Result<(f64, Option<String>), SimulationError> {
        let (request, budget) = (ask.request, ask.budget);
        let mut h = element_size(&self.s);
        let mut mesh_estimate = f64::INFINITY;
        let second_step =
            ask.ladder.get(1).filter(|_| !request.dt_given).and_then(|dt| self.s.with_dt(*dt, "simulation.dt").ok());
        loop {
            let every_beam = AutoRequest { elements_given: vec![false; self.s.layout.beams.len()], ..request.clone() };
            let finer = meshed(&self.s, &every_beam, h / 2.0);
            if ask.too_slow(2.0 * self.coarse_s) {
                let coarse_s = self.coarse_s;
                self.stopped.get_or_insert_with(|| {
                    format!(
                        "a run at element size {:.3} m would take about {:.1} s, beyond max_time_s",
                        h / 2.0,
                        2.0 * coarse_s
                    )
                });
                if !mesh_estimate.is_finite() {
                    // Not checked on the nonlinear model: the linear mesh estimate stands in for it.
                    let reason = format!(
                        "not checked on the nonlinear model (its half-size run would exceed max_time_s); the linear \
                        mesh check's {}",
                        against_budget(linear_mesh_estimate, budget).trim_start_matches("estimated ")
                    );
                    return Ok((linear_mesh_estimate, Some(reason)));
                }
                return Ok((mesh_estimate, None));
            }
            let scheme = self.runs.rho;
            let (fine, fine_s) = match (&second_step, mesh_estimate.is_finite()) {
                (Some(next), false) => {
                    let (fine, next) = self.runs.pair(&finer, next)?;
                    self.speculative = Some(next);
                    fine
                }
                _ => self.runs.run(&finer)?,
            };
            if self.runs.rho != scheme {
                // The finer mesh made the trapezoidal rule fail: the coarse one again, with the same scheme.
                (self.coarse, self.coarse_s) = self.runs.run(&self.s)?;
            }
            let previous = mesh_estimate;
            mesh_estimate = Convergence::NONLINEAR_MESH.coarse_error(response_difference(&self.coarse, &fine));
            if mesh_estimate < budget || finer.layout.beams.iter().any(|b| b.elements > 400) {
                return Ok((mesh_estimate, None));
            }
            let falling = mesh_estimate.is_finite() && mesh_estimate < 0.5 * previous;
            (self.s, self.coarse, self.coarse_s) = (finer, fine, fine_s);
            self.speculative = None;
            mesh_estimate /= Convergence::NONLINEAR_MESH.ratio();
            h /= 2.0;
            if !falling && previous.is_finite() {
                self.stopped.get_or_insert_with(|| {
                    "the half-size differences stopped falling with the element size: \
                    the nonlinear response does not converge in the mesh"
                        .to_owned()
                });
                return Ok((mesh_estimate, None));
            }
        }
    }

    /// Halves the step until the half-step check, or the Richardson estimate at the finer step,
    /// is within the budget; returns the step's estimate and how it was made.
    fn refine_step(&mut self, ask: &NonlinearAsk) -> Result<(f64, String), SimulationError> {
        let (request, budget) = (ask.request, ask.budget);
        let mut k = 0;
        let mut dt_estimate = f64::INFINITY;
        let mut stalled = 0;
        if request.dt_given {
            // Kept, and checked against half of it.
            if let Ok(half) = self.s.with_dt(self.s.simulation.dt / 2.0, "simulation.dt") {
                let (fine, _) = self.runs.run(&half)?;
                dt_estimate = Convergence::TIME.coarse_error(response_difference(&self.coarse, &fine));
            }
        }
        let mut difference = f64::INFINITY;
        while let (false, Some(&half_dt)) = (request.dt_given, ask.ladder.get(k + 1)) {
            // The first check always runs: the plan needs an estimate.
            if k > 0 && ask.too_slow(2.0 * self.coarse_s) {
                self.stopped = Some(format!(
                    "a run at dt {half_dt:e} would take about {:.1} s, beyond max_time_s",
                    2.0 * self.coarse_s
                ));
                break;
            }
            let half = self.s.with_dt(half_dt, "simulation.dt").expect("on the ladder");
            let (fine, fine_s) = match self.speculative.take() {
                Some(run) => run,
                None => self.runs.run(&half)?,
            };
            let previous = dt_estimate;
            let coarser_difference = difference;
            difference = response_difference(&self.coarse, &fine);
            dt_estimate = Convergence::TIME.coarse_error(difference);
            if dt_estimate < budget {
                break;
            }
            // Second order: each halving should divide the difference by about 4. Where two halvings
            // running do not halve it, the response does not converge in dt (a chaotic or failing
            // run): finer steps would cost more and say nothing more.
            stalled = if dt_estimate.is_finite() && dt_estimate < 0.5 * previous { 0 } else { stalled + 1 };
            // Keep the finer step; its error is about a quarter of the coarse one's.
            (self.s, self.coarse, self.coarse_s, k) = (half, fine, fine_s, k + 1);
            dt_estimate /= Convergence::TIME.ratio();
            if let Some((e, p)) = richardson_fine(difference, coarser_difference).filter(|(e, _)| *e < budget) {
                let dt = self.s.simulation.dt;
                let reason = format!(
                    "Richardson estimate from the runs at dt {:e}, {:e} and {dt:e} (order {p:.1})",
                    4.0 * dt,
                    2.0 * dt
                );
                return Ok((e, reason));
            }
            if stalled >= 2 {
                self.stopped = Some(format!(
                    "the half-step differences stopped falling with dt (down to dt {:e}): \
                    the nonlinear response does not converge in dt",
                    self.s.simulation.dt
                ));
                break;
            }
            if ask.ladder.get(k + 1).is_none() {
                self.stopped.get_or_insert_with(|| "no finer step on the ladder of sample_dt halvings".to_owned());
            }
        }
        Ok((dt_estimate, "half-step check (4/3 of the difference)".to_owned()))
    }
}

/// The linear model planned, with what its linearisation check found: the difference against
/// the nonlinear model (where the hub moves) and a divergence of either check.
struct LinearCandidate {
    plan: LinearPlan,
    linearization: Option<f64>,
    divergence: Option<String>,
}

impl LinearCandidate {
    /// The estimated error against the truth: the discretisation estimate plus the linearisation
    /// difference; infinite where a linear run diverges.
    fn total(&self) -> f64 {
        match (&self.divergence, self.linearization) {
            (Some(_), _) => f64::INFINITY,
            (None, Some(d)) => self.plan.estimate + d,
            (None, None) => self.plan.estimate,
        }
    }

    fn meets(&self, tol: f64) -> bool {
        self.divergence.is_none() && self.total() <= tol && self.linearization.is_none_or(|d| d.is_finite())
    }
}

/// Stiffening, modes and dt of the linear model on `mesh`, and beside it (on a second core) the
/// linearisation check at its largest step, run again after the plan only where the plan chose a
/// finer step than the check ran at.
fn plan_linear_candidate(
    log: &RunLog,
    scenario: &Scenario,
    request: &AutoRequest,
    candidates: &[ModelKind],
    mesh: &Mesh,
    load: (&PerTerm<f64>, f64),
    choices: &mut Vec<Choice>,
) -> Result<LinearCandidate, SimulationError> {
    let (c, budget) = load;
    let moving = hub_moves(scenario);
    let (l, checked) = rayon::join(
        || -> Result<LinearPlan, SimulationError> {
            let stiffening = plan_stiffening(scenario, request, &mesh.scenario, c, budget, choices)?;
            let s = mesh.scenario.with_stiffening(stiffening);
            plan_linear(log, &s, request, candidates, mesh.estimate, budget, choices)
        },
        || moving.then(|| linearisation(log, &mesh.scenario, LINEARISATION_DT)),
    );
    let plan = l?;
    let checked = match checked {
        Some(_)
            if plan.scenario.simulation.dt < linearisation_step(&mesh.scenario, LINEARISATION_DT) * (1.0 - 1e-12) =>
        {
            Some(linearisation(log, &plan.scenario, plan.scenario.simulation.dt))
        }
        checked => checked,
    };
    let mut candidate = LinearCandidate { divergence: plan.divergence.clone(), plan, linearization: None };
    if let Some(check) = checked {
        let check = check?;
        candidate.linearization = check.difference;
        candidate.divergence = candidate.divergence.or(check.divergence);
    }
    Ok(candidate)
}

/// Whether the hub moves (a spin, a translation, a hub body's drive) or gravity acts: otherwise
/// nothing loads the structure and the linearisation has nothing to check.
fn hub_moves(scenario: &Scenario) -> bool {
    scenario.hub.is_some()
        || scenario.motion.spin.peak_rate() > 0.0
        || scenario.motion.translation.is_some()
        || scenario.motion.gravity != [0.0, 0.0]
}

/// Chooses mesh, stiffening, modes and dt for a scenario with `model = "auto"`, and the model:
/// the cheapest linear one when its estimated error (discretisation plus linearisation) meets
/// the tolerance, else the nonlinear one planned to meet it.
///
/// A beam spun up to 2 rad/s, to 1 % of its peak deflection:
///
/// ```
/// use flexbeam::analysis::simulation::run;
/// use flexbeam::model::scenario::Scenario;
/// use flexbeam::study::auto::plan;
///
/// let text = r#"
/// [[beam]]
/// length = 10.0
/// angle_deg = 0.0
/// [motion]
/// profile = "spin-up"
/// omega_s = 2.0
/// t_s = 5.0
/// [simulation]
/// t_end = 8.0
/// model = "auto"
/// tolerance = 1.0e-2
/// "#;
/// let scenario = Scenario::from_toml(text, "inline.toml".as_ref(), "auto_spin_up").unwrap();
/// let plan = plan(&scenario).unwrap();
/// assert!(plan.meets_tolerance && plan.estimated_error <= 1e-2, "{}", plan.describe());
/// // The plan's scenario is an ordinary one: run it as any other.
/// let result = run(&plan.scenario, &mut |_, _| {}).unwrap();
/// assert_eq!(result.responses[0].model, plan.model);
/// ```
pub fn plan(scenario: &Scenario) -> Result<Plan, SimulationError> {
    let start = Instant::now();
    let request = scenario.auto.clone().expect("plan() needs simulation.model = \"auto\"");
    let tol = request.tolerance;
    let budget = tol / LINEAR_ERROR_SOURCES;
    let candidates: Vec<ModelKind> =
        if request.models_given { scenario.simulation.models.clone() } else { ModelKind::ALL.to_vec() };
    let linear_allowed = candidates.iter().any(|k| *k != ModelKind::Nonlinear);
    let nonlinear_allowed = candidates.contains(&ModelKind::Nonlinear);
    let c = peak_load(scenario);
    let log = RunLog::default();
    let mut choices = Vec::new();
    let mesh = plan_mesh(scenario, &request, &c, budget, &mut choices)?;
    let linear = match linear_allowed {
        true => Some(plan_linear_candidate(&log, scenario, &request, &candidates, &mesh, (&c, budget), &mut choices)?),
        false => None,
    };
    let linear_meets = linear.as_ref().is_some_and(|l| l.meets(tol));

    let nonlinear = if nonlinear_allowed && (!linear_meets || !linear_allowed) {
        // The nonlinear model's step error is larger than the linear one's at the same step (it
        // integrates the rigid rotation too): start from the linear plan's step when that met its
        // budget, else from the output interval.
        let dt0 = match &linear {
            _ if request.dt_given => scenario.simulation.dt,
            Some(l) if l.plan.dt_within_budget => l.plan.scenario.simulation.dt,
            _ => scenario.output.sample_dt,
        };
        let budget = tol / NONLINEAR_ERROR_SOURCES;
        let (plan, planned) = plan_nonlinear(&mesh.scenario, &request, mesh.estimate, dt0, budget, &log)?;
        choices.extend(planned);
        Some(plan)
    } else {
        None
    };
    let pick = Pick::between(linear.as_ref(), nonlinear.as_ref(), tol);
    let (chosen, kind) = match (&pick, &nonlinear, &linear) {
        (Pick::Nonlinear { .. }, Some(n), _) => (n.scenario.clone(), ModelKind::Nonlinear),
        (_, _, Some(l)) => (l.plan.scenario.clone(), l.plan.kind),
        _ => unreachable!("a linear candidate when the nonlinear model is not chosen"),
    };
    let estimated_error = pick.estimate();
    let meets_tolerance = pick.meets();
    let linear_divergence = linear.as_ref().and_then(|l| l.divergence.clone());
    let not_met = (!meets_tolerance)
        .then(|| not_met_reason(&pick, linear_divergence.as_deref(), nonlinear_allowed, nonlinear.as_ref()));
    choices.push(Choice {
        what: Decision::Model,
        value: kind.name().into(),
        reason: model_reason(&pick, kind, linear.as_ref(), tol),
        estimate: Some(estimated_error),
    });
    Ok(Plan {
        tolerance: tol,
        runs: log.of(&chosen),
        scenario: chosen,
        choices,
        model: kind,
        estimated_error,
        linear_estimate: linear.as_ref().map(|l| l.plan.estimate),
        linearization: linear.as_ref().and_then(|l| l.linearization),
        linearization_checked: hub_moves(scenario) && linear_allowed,
        nonlinear_estimate: nonlinear.as_ref().map(|n| n.dt_estimate + n.mesh_estimate),
        nonlinear_run_s: nonlinear.as_ref().map(|n| n.run_s),
        meets_tolerance,
        not_met,
        linear_divergence,
        planning_s: start.elapsed().as_secs_f64(),
    })
}

/// The model chosen, with its estimated error and whether it meets the tolerance.
enum Pick {
    Linear { estimate: f64, meets: bool },
    Nonlinear { estimate: f64, meets: bool },
}

impl Pick {
    /// The linear model when it meets the tolerance, else the nonlinear one when it does, else
    /// the one with the smaller estimate.
    fn between(linear: Option<&LinearCandidate>, nonlinear: Option<&NonlinearPlan>, tol: f64) -> Pick {
        let nonlinear_total = nonlinear.map(|n| n.dt_estimate + n.mesh_estimate);
        let nonlinear_meets = nonlinear_total.is_some_and(|e| e <= tol);
        let linear_total = linear.map(LinearCandidate::total);
        let pick_nonlinear = match (linear, nonlinear) {
            (_, None) => false,
            (None, Some(_)) => true,
            (Some(l), Some(_)) => {
                nonlinear_meets
                    || l.divergence.is_some()
                    || nonlinear_total.unwrap_or(f64::INFINITY) < linear_total.unwrap_or(f64::INFINITY)
            }
        };
        match pick_nonlinear {
            true => Pick::Nonlinear { estimate: nonlinear_total.expect("planned"), meets: nonlinear_meets },
            false => Pick::Linear {
                estimate: linear_total.expect("a linear candidate when the nonlinear model is not chosen"),
                meets: linear.is_some_and(|l| l.meets(tol)),
            },
        }
    }

    fn estimate(&self) -> f64 {
        match *self {
            Pick::Linear { estimate, .. } | Pick::Nonlinear { estimate, .. } => estimate,
        }
    }

    fn meets(&self) -> bool {
        match *self {
            Pick::Linear { meets, .. } | Pick::Nonlinear { meets, .. } => meets,
        }
    }
}

/// Why the plan chose `kind`, in words.
fn model_reason(pick: &Pick, kind: ModelKind, linear: Option<&LinearCandidate>, tol: f64) -> String {
    let mut why = Vec::new();
    let linear_total = linear.map(LinearCandidate::total);
    let linear_diverges = linear.is_some_and(|l| l.divergence.is_some());
    match pick {
        Pick::Nonlinear { estimate, .. } => {
            if linear_diverges {
                why.push("the linear models diverge".to_owned());
            } else if let Some(t) = linear_total {
                why.push(format!(
                    "the linear model's estimate {t:.1e} (discretisation plus linear against nonlinear) \
                    exceeds the tolerance"
                ));
            }
            why.push(format!("the nonlinear model: {}", against_budget(*estimate, tol)));
        }
        Pick::Linear { .. } if linear_diverges => {
            why.push(format!("the {} model, which diverges: no estimate", kind.name()));
        }
        Pick::Linear { .. } => {
            if let (Some(t), Some(l)) = (linear_total, linear) {
                why.push(format!(
                    "the {} model: discretisation {:.1e} plus linear against nonlinear {} = {}",
                    kind.name(),
                    l.plan.estimate,
                    l.linearization.map_or("not checked".to_owned(), |d| format!("{d:.1e}")),
                    against_budget(t, tol)
                ));
            }
        }
    }
    why.join("; ")
}

/// Why the chosen model does not meet the tolerance.
fn not_met_reason(
    pick: &Pick,
    linear_divergence: Option<&str>,
    nonlinear_allowed: bool,
    nonlinear: Option<&NonlinearPlan>,
) -> String {
    let picked_nonlinear = matches!(pick, Pick::Nonlinear { .. });
    let mut reason = match (linear_divergence, picked_nonlinear, nonlinear_allowed) {
        (Some(d), false, false) => {
            format!("{d}; no linear model holds here and the nonlinear model is not among simulation.models")
        }
        (Some(d), false, true) => format!("{d}; the nonlinear model did not do better"),
        (None, false, false) => {
            "the linear theory cannot deliver it here and the nonlinear model is not among simulation.models".to_owned()
        }
        _ => format!("the best found is estimated {:.1e} of the peak", pick.estimate()),
    };
    if let Some(stop) = nonlinear.and_then(|n| n.stopped.clone()) {
        reason += &format!(" ({stop})");
    }
    reason
}

impl Plan {
    /// Runs `scenario`, the plan's own or it with more output asked for, taking each model's
    /// response from the plan's [`Plan::runs`] where one of them is that very run.
    pub fn run(
        &self,
        scenario: &Scenario,
        progress: &mut dyn FnMut(ModelKind, usize),
    ) -> Result<RunResult, SimulationError> {
        run_each_reusing(scenario, &self.runs, progress)
    }

    /// The plan as printed by `flexbeam plan` and `run`.
    pub fn describe(&self) -> String {
        let mut out = format!("auto model for tolerance {:e} (relative to the peak deflection):\n", self.tolerance);
        for c in &self.choices {
            out += &format!("  {:<18} {:<24} {}\n", c.what.name(), c.value, c.reason);
        }
        if let Some(e) = self.linear_estimate {
            match &self.linear_divergence {
                None => {
                    out += &format!(
                        "  linear model's discretisation estimate (against the converged linear model): {e:.1e}\n"
                    )
                }
                Some(_) => out += "  linear model's discretisation estimate: not available (a linear model diverges)\n",
            }
        }
        match self.linearization {
            Some(l) if l.is_finite() => {
                out += &format!("  linear against nonlinear model (planned mesh): {l:.1e} of the peak\n")
            }
            Some(_) => out += "  linear against nonlinear model: the linear model diverges, the nonlinear model runs\n",
            None if self.linearization_checked => out +=
                "  linear against nonlinear model: not available (the nonlinear model did not run at any step tried)\n",
            None => {}
        }
        if let Some(e) = self.nonlinear_estimate {
            out += &format!("  nonlinear model's estimate (step and mesh): {e:.1e}\n");
        }
        if let Some(d) = &self.linear_divergence {
            out += &format!("  WARNING: {d}; no linear model holds here\n");
        }
        match &self.not_met {
            None => {
                out += &format!(
                    "  the tolerance is met: the {} model, estimated {:.1e} of the peak\n",
                    self.model.name(),
                    self.estimated_error
                )
            }
            Some(why) => {
                out += &format!("  NOT MET: {why}; running the {} model anyway (exit code 4)\n", self.model.name())
            }
        }
        out += &format!("  planning took {:.2} s\n", self.planning_s);
        out
    }

    /// The `auto` section of summary.json.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "tolerance": self.tolerance,
            "model": self.model.name(),
            "choices": self.choices.iter().map(|c| serde_json::json!({
                "what": c.what.name(), "value": c.value, "reason": c.reason, "estimate": c.estimate.filter(|e| e.is_finite()),
            })).collect::<Vec<_>>(),
            "estimated_error": Some(self.estimated_error).filter(|e| e.is_finite() && (self.model == ModelKind::Nonlinear || self.linear_divergence.is_none())),
            "linear_estimate": self.linear_estimate.filter(|_| self.linear_divergence.is_none()),
            "linearization_error": self.linearization.filter(|l| l.is_finite()),
            "nonlinear_estimate": self.nonlinear_estimate.filter(|e| e.is_finite()),
            "linear_divergence": self.linear_divergence,
            "meets_tolerance": self.meets_tolerance,
            "not_met": self.not_met,
            "max_time_s": self.scenario.auto.as_ref().and_then(|a| a.max_time_s),
            "planning_s": self.planning_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{coarsest_within, nonlinear_run, richardson_fine, run_key, ModelKind, NonlinearRuns, RunLog};
    use crate::model::scenario::Scenario;

    /// The step's line agrees with its numbers: where no pair's half-step check is within the
    /// budget but the finest step's own estimate (a quarter of the last check) is, the line says
    /// so rather than that no step meets it (which it said for 8.5e-7 against a budget 2.5e-6).
    #[test]
    fn the_step_choice_says_what_its_estimate_says() {
        let ladder = [1e-2, 5e-3, 2.5e-3, 1.25e-3];
        let floor = |d: f64| move |_: f64, _: f64| Ok::<f64, ()>(d);
        let (dt, e, why) = coarsest_within(&ladder, 1e-3, 2.5e-6, floor(3.4e-6)).unwrap();
        assert_eq!((dt, e), (1.25e-3, 8.5e-7));
        assert!(
            why.starts_with("the finest step tried") && why.contains("estimated 8.5e-7 of the peak (budget 2.5e-6)"),
            "{why}"
        );
        let (dt, e, why) = coarsest_within(&ladder, 1e-3, 2.5e-6, floor(1e-4)).unwrap();
        assert_eq!((dt, e), (1.25e-3, 2.5e-5));
        assert!(
            why.starts_with("no step down to the finest tried meets the budget") && why.contains("OVER the budget"),
            "{why}"
        );
        // Second order: the check falls by 4 a halving and passes at 5e-3 (its pair with 2.5e-3).
        let mut calls = 0;
        let (dt, e, why) = coarsest_within(&ladder, 1e-3, 3e-6, |coarse, _| {
            calls += 1;
            Ok::<f64, ()>(1e-5 * (coarse / 1e-2).powi(2))
        })
        .unwrap();
        assert_eq!((dt, calls), (5e-3, 2));
        assert!((e - 2.5e-6).abs() < 1e-18 && why.starts_with("the coarsest step"), "{e} {why}");
    }

    /// A run the plan made before (the linearisation check's) is taken for the same mesh, step
    /// and scheme only, whatever the settings only the linear models read.
    #[test]
    fn a_known_run_is_taken_for_its_own_mesh_step_and_scheme_only() {
        let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 2\n\n[motion]\nprofile = \
            \"spin-up\"\nomega_s = 6.0\nt_s = 15.0\n\n[simulation]\nmodel = \"auto\"\nt_end = 0.1\n";
        let s = Scenario::from_toml(text, std::path::Path::new("k.toml"), "k").unwrap();
        let request = s.auto.clone().unwrap();
        let at = |dt: f64, rho: Option<f64>| s.with_dt(dt, "simulation.dt").unwrap().with_rho_infinity(rho);
        let known = at(2.5e-3, Some(0.8)).with_stiffening(false).with_basis(5, true);
        let mut run = nonlinear_run(&known).unwrap();
        run.1 = -1.0; // a time no real run reports, to tell the known run apart
        let log = RunLog::default();
        log.0.lock().unwrap().push((run_key(&known, ModelKind::Nonlinear), run));
        let mut runs = NonlinearRuns { request: &request, rho: Some(0.8), scheme_reason: String::new(), log: &log };
        assert_eq!(runs.run(&at(2.5e-3, None)).unwrap().1, -1.0, "the same mesh, step and scheme");
        assert!(runs.run(&at(5e-3, None)).unwrap().1 >= 0.0, "another step");
        assert!(runs.run(&at(2.5e-3, None).with_mesh(4)).unwrap().1 >= 0.0, "another mesh");
        runs.rho = None;
        assert!(runs.run(&at(2.5e-3, None)).unwrap().1 >= 0.0, "another scheme");
        assert_eq!(log.0.lock().unwrap().len(), 4, "each run made once, and logged");
    }

    /// Differences of a scheme of order p between dt and dt / 2 are C dt^p (1 - 2^-p): the error
    /// left at dt / 2, C (dt / 2)^p, is the difference over 2^p - 1.
    #[test]
    fn richardson_recovers_the_error_at_the_finer_step() {
        let (c, dt) = (3.0, 0.01);
        for p in [1.0_f64, 1.5, 2.0] {
            let difference = |dt: f64| c * dt.powf(p) * (1.0 - 0.5_f64.powf(p));
            let (estimate, order) = richardson_fine(difference(dt / 2.0), difference(dt)).unwrap();
            let error = c * (dt / 4.0).powf(p);
            assert!((estimate - error).abs() < 1e-12 * error, "p {p}: {estimate:e} against {error:e}");
            assert!((order - p).abs() < 1e-12);
        }
        // A third-order fall is credited as second order: the estimate errs on the safe side.
        let (third, order) = richardson_fine(1.0, 8.0).unwrap();
        assert!((third - 1.0 / 3.0).abs() < 1e-15 && order == 2.0);
        // Differences that do not halve: no asymptotic range, no estimate.
        assert_eq!(richardson_fine(0.6, 1.0), None);
        assert_eq!(richardson_fine(1.0, f64::INFINITY), None);
    }
}
