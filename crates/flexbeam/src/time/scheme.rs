//! What both time steppers share: the scheme, the time grid, the state handed to an observer at
//! a sample, the cost of an integration and why one stopped early, and the [`Stepper`]
//! interface the linear system and the nonlinear model implement.

use std::ops::{Add, ControlFlow, Mul};

use crate::fe::nonlinear::{HubInstant, NEWTON_TOLERANCE};
use crate::format::decimal;
use crate::model::motion::HubMotion;

/// A time-stepping scheme of the generalized-alpha family: equilibrium
/// `M a_{n+1-alpha_m} + f_int(q_{n+1-alpha_f}) = f(t_{n+1-alpha_f})`, where
/// `x_{n+1-alpha} = (1 - alpha) x_{n+1} + alpha x_n`, with Newmark's updates
/// `q_{n+1} = q_n + dt v_n + dt^2 ((1/2 - beta) a_n + beta a_{n+1})`,
/// `v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})`.
/// Newmark's family is `alpha_m = alpha_f = 0`; its average acceleration, the trapezoidal rule,
/// is [`TimeScheme::AVERAGE_ACCELERATION`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeScheme {
    pub alpha_m: f64,
    pub alpha_f: f64,
    pub beta: f64,
    pub gamma: f64,
}

impl TimeScheme {
    /// Newmark's average acceleration (trapezoidal rule): equilibrium at the end of the step.
    pub const AVERAGE_ACCELERATION: TimeScheme = TimeScheme { alpha_m: 0.0, alpha_f: 0.0, beta: 0.25, gamma: 0.5 };

    /// Chung & Hulbert's generalized-alpha scheme (J. Appl. Mech. 60, 1993, eqs. 25 and 17) for
    /// the spectral radius `rho_inf` in [0, 1] at infinite frequency: `alpha_m = (2 rho - 1) /
    /// (rho + 1)`, `alpha_f = rho / (rho + 1)`, `gamma = 1/2 - alpha_m + alpha_f`,
    /// `beta = (1 - alpha_m + alpha_f)^2 / 4`. Second order and unconditionally stable for
    /// linear systems; the modes the step cannot resolve are damped towards `rho_inf` per step
    /// (1: none, the generalized midpoint rule), the low modes hardly at all.
    pub fn generalized_alpha(rho_inf: f64) -> TimeScheme {
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let g = 1.0 - alpha_m + alpha_f;
        TimeScheme { alpha_m, alpha_f, beta: 0.25 * g * g, gamma: 0.5 - alpha_m + alpha_f }
    }

    /// Whether equilibrium is taken at the end of the step (`alpha_m = alpha_f = 0`), as the
    /// linear stepper takes it.
    pub fn is_newmark(&self) -> bool {
        self.alpha_m == 0.0 && self.alpha_f == 0.0
    }

    /// The displacement's local error constant `|beta - 1/6|`: a step of dt leaves an error of
    /// `|beta - 1/6| dt^3 |q'''|` (Zienkiewicz & Xie, Earthq. Eng. Struct. Dyn. 20, 1991; 1/12 for
    /// the trapezoidal rule).
    pub fn local_error_constant(&self) -> f64 {
        (self.beta - 1.0 / 6.0).abs()
    }
}

/// The time grid: `steps` steps of `dt` from t = 0, with the state handed out every
/// `sample_every` steps (step 0 included).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeGrid {
    /// Step, s.
    pub dt: f64,
    pub steps: usize,
    pub sample_every: usize,
}

/// The state handed to the observer at a sample.
#[derive(Debug)]
pub struct Sample<'a> {
    pub step: usize,
    /// s.
    pub t: f64,
    /// Coordinates q (m, rad, or modal).
    pub q: &'a [f64],
    /// Their rates q'.
    pub v: &'a [f64],
    /// Their accelerations q''.
    pub a: &'a [f64],
    /// Newton iterations of the step that led here (0 for a linear model, solved once per step).
    pub iterations: usize,
    /// Each coordinate's local errors summed over the steps so far ([`LocalErrors`]), as many
    /// as q.
    pub local_errors: &'a [f64],
    /// The hub body's state, where the hub is a body turned by its torque (None: prescribed).
    pub hub: Option<HubSample>,
}

/// A hub body's state at a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HubSample {
    /// Its motion: the angle from the start, its rates, and its centre's (which a fixed pivot
    /// holds at the origin).
    pub motion: HubInstant,
    /// The torque on the hub, N m.
    pub torque: f64,
    /// The work on the hub since t = 0 of its torque and of the force on a free hub's centre,
    /// `sum dt (tau (omega_n + omega_{n+1}) + F . (V_n + V_{n+1})) / 2` (J), their angular impulse
    /// about the origin, `sum dt (tau + P x F)` (N m s, P the centre at mid-step), and the force's
    /// impulse, `sum dt F` (N s), over the steps.
    pub work: f64,
    pub impulse: f64,
    pub force_impulse: [f64; 2],
}

/// What a finished integration cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IntegrationStats {
    /// Steps taken (fewer than asked when the observer stopped early).
    pub steps: usize,
    /// Factorisations of the effective matrix.
    pub factorisations: usize,
    /// Newton iterations, each an evaluation of the residual (the nonlinear model; 0 for the
    /// linear time loop, which solves each step once).
    pub newton_iterations: usize,
    /// How an adaptive step went (None: the fixed step).
    pub adaptive: Option<AdaptiveStats>,
}

/// Why an integration stopped before the end of its grid.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The matrix of the step at `t` (the linear models' effective matrix `S(t)`, the nonlinear
    /// model's tangent; at t = 0 the mass matrix of the initial acceleration) is singular, with a
    /// zero pivot in `column` where the factorisation tells it.
    #[error("the step's matrix became singular at t = {} \
        s{}", decimal(*t), column.map_or(String::new(), |c| format!(" (zero pivot in column {c})")))]
    Singular { t: f64, column: Option<usize> },
    /// Newton's iteration did not converge within the allowed iterations at `t`; `correction` is
    /// its last correction (relative to the structure's size).
    #[error("Newton's iteration did not converge at t = {} s (last correction {correction:.3e})", decimal(*t))]
    NotConverged { t: f64, correction: f64 },
    /// An adaptive step would have had to fall to `dt` at `t`, below [`SHORTEST_STEP`] of the
    /// largest, to keep within its tolerance.
    #[error("the step would have had to fall to {dt:.3e} s at t = {} s to keep within \
        simulation.step_tolerance", decimal(*t))]
    ToleranceUnreachable { t: f64, dt: f64 },
    /// A linear model's hub equation lost its inertia at `t`: the hub's effective inertia in the
    /// step (kg m^2) fell to `inertia`, below [`crate::time::hybrid::LEAST_HUB_INERTIA`] of
    /// the `rigid` one it has without the deflection's terms.
    #[error("the hub's effective inertia fell from {rigid:.3e} to {inertia:.3e} kg m^2 at t = {} s with the \
        deflection's terms of first order: a hub so light beside its structure is beyond linear theory \
        (the nonlinear model is not)", decimal(*t))]
    HubInertiaLost { t: f64, inertia: f64, rigid: f64 },
}

impl StepError {
    /// The time of the step that failed, s.
    pub fn t(&self) -> f64 {
        match *self {
            StepError::Singular { t, .. }
            | StepError::NotConverged { t, .. }
            | StepError::ToleranceUnreachable { t, .. }
            | StepError::HubInertiaLost { t, .. } => t,
        }
    }

    /// The name `summary.json` gives it (`"code"`).
    pub fn code(&self) -> &'static str {
        match self {
            StepError::Singular { .. } => "singular",
            StepError::NotConverged { .. } => "not_converged",
            StepError::ToleranceUnreachable { .. } => "step_tolerance_unreachable",
            StepError::HubInertiaLost { .. } => "hub_inertia_lost",
        }
    }
}

/// An integration that stopped before the end of its grid: what it cost up to then, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stopped {
    pub stats: IntegrationStats,
    pub error: StepError,
}

/// Each coordinate's local errors summed over the steps taken: a step of dt leaves `C dt^3
/// |q'''|` ([`TimeScheme::local_error_constant`]), with `q''' ~ (q''_{n+1} - q''_n) / dt`. The
/// sum is what the steps added to the coordinate, were none of it damped out: for a mode of
/// frequency w and amplitude A over a time T, `A w T (w dt)^2 / 12`, its phase error.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct LocalErrors {
    /// `C dt^2`, what a change of the acceleration leaves.
    pub(crate) per_change: f64,
    pub(crate) sums: Vec<f64>,
}

impl LocalErrors {
    pub(crate) fn new(scheme: TimeScheme, dt: f64, coordinates: usize) -> Self {
        LocalErrors { per_change: scheme.local_error_constant() * dt * dt, sums: vec![0.0; coordinates] }
    }

    /// Adds the step whose accelerations went from `before` to `after`.
    pub(crate) fn add(&mut self, before: &[f64], after: &[f64]) {
        let c = self.per_change;
        for ((e, b), a) in self.sums.iter_mut().zip(before).zip(after) {
            *e += c * (a - b).abs();
        }
    }
}

/// Newmark's predictors of (q, q', q'') over a step dt: `q* = q + dt q' + dt^2 (1/2 - beta) q''`,
/// `q'* = q' + dt (1 - gamma) q''`.
pub(crate) fn newmark_predictors<T>(beta: f64, gamma: f64, dt: f64, (q, v, a): (T, T, T)) -> (T, T)
where
    T: Copy + Add<Output = T> + Mul<f64, Output = T>,
{
    (q + v * dt + a * (dt * dt * (0.5 - beta)), v + a * (dt * (1.0 - gamma)))
}

/// What an integration returns: its cost, or where and why it stopped. An observer's `Break` is
/// not a failure: the integration returns `Ok` with the steps taken so far.
pub(crate) type Integration = Result<IntegrationStats, Stopped>;

/// Whether the error a Newton correction of size `correction` leaves, `theta / (1 - theta)
/// |dq|` at the contraction `theta` (Hairer & Wanner's estimate, IV.8), is below a tenth of
/// [`NEWTON_TOLERANCE`]; never where theta is not below 1.
pub(crate) fn left_within_tolerance(theta: f64, correction: f64) -> bool {
    left_within(theta, correction, NEWTON_TOLERANCE)
}

/// [`left_within_tolerance`] for the relative `tolerance`.
pub(crate) fn left_within(theta: f64, correction: f64, tolerance: f64) -> bool {
    theta < 1.0 && theta / (1.0 - theta) * correction < 0.1 * tolerance
}

/// A time loop's state that takes one step at a time (the nonlinear model's, the hybrid's).
pub(crate) trait Steps {
    /// The consistent state at t = 0.
    fn start(&mut self) -> Result<(), StepError>;
    /// One step to t; returns the iterations it took.
    fn step(&mut self, t: f64, stats: &mut IntegrationStats) -> Result<usize, StepError>;
    fn sample(&self, step: usize, t: f64, iterations: usize) -> Sample<'_>;
}

/// Takes `steps` over `grid`: its start and the sample at t = 0, then each step, handing every
/// `grid.sample_every`-th to `observe` until it breaks or the grid ends.
pub(crate) fn march<S: Steps>(
    steps: &mut S,
    grid: TimeGrid,
    mut observe: impl FnMut(&Sample) -> ControlFlow<()>,
) -> Integration {
    let mut stats = IntegrationStats::default();
    if let Err(error) = steps.start() {
        return Err(Stopped { stats, error });
    }
    if observe(&steps.sample(0, 0.0, 0)).is_break() {
        return Ok(stats);
    }
    for step in 1..=grid.steps {
        let t = step as f64 * grid.dt;
        let iterations = steps.step(t, &mut stats).map_err(|error| Stopped { stats, error })?;
        stats.steps = step;
        if step % grid.sample_every == 0 && observe(&steps.sample(step, t, iterations)).is_break() {
            break;
        }
    }
    Ok(stats)
}

/// An adaptive step's target: the error its steps may add to the displacements over the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepControl {
    /// m.
    pub tolerance: f64,
    /// The run's length, s: a step of dt may add `tolerance dt / t_end` (error per unit step).
    pub t_end: f64,
}

/// How an adaptive run's steps went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveStats {
    /// The smallest and largest step taken, s.
    pub smallest_dt: f64,
    pub largest_dt: f64,
    /// The sum of the steps' estimated local errors, m: what they added to the displacements,
    /// were none of it damped out.
    pub estimated_error_m: f64,
    /// Steps whose estimate exceeded their share of the tolerance (the step after is shorter).
    pub over_budget: usize,
}

/// A time loop whose step can change between steps.
pub(crate) trait AdaptiveSteps: Steps {
    /// The step the next steps take, s.
    fn set_dt(&mut self, dt: f64);
    /// Newton's tolerance on the error a step's iteration leaves, m (at most its own default).
    fn set_newton_tolerance(&mut self, m: f64);
    /// The free nodes' translations in the hub frame, m: what the step's error is read on (the
    /// hub's own motion, prescribed, has none).
    fn deflections(&self, out: &mut Vec<f64>);
    /// The scheme's local error constant: a step of dt leaves `constant dt^3 |u'''|`.
    fn error_constant(&self) -> f64;
}

/// The last four states an adaptive run went through, `(t, u)`, for `u'''` by divided
/// differences.
#[derive(Default)]
struct History {
    states: std::collections::VecDeque<(f64, Vec<f64>)>,
}

impl History {
    /// Adds `(t, u)`; once four are held, returns `max_i |u_i'''|` from their third divided
    /// difference, `u''' ~ 6 u[t0, t1, t2, t3]`.
    fn push(&mut self, t: f64, u: &[f64]) -> Option<f64> {
        let mut slot =
            if self.states.len() == 4 { self.states.pop_front().map(|(_, v)| v) } else { None }.unwrap_or_default();
        slot.clear();
        slot.extend_from_slice(u);
        self.states.push_back((t, slot));
        if self.states.len() < 4 {
            return None;
        }
        let [(t0, u0), (t1, u1), (t2, u2), (t3, u3)] = [0, 1, 2, 3].map(|k| (self.states[k].0, &self.states[k].1));
        let third = (0..u.len()).map(|i| {
            let (d01, d12, d23) =
                ((u1[i] - u0[i]) / (t1 - t0), (u2[i] - u1[i]) / (t2 - t1), (u3[i] - u2[i]) / (t3 - t2));
            let (d012, d123) = ((d12 - d01) / (t2 - t0), (d23 - d12) / (t3 - t1));
            6.0 * (d123 - d012) / (t3 - t0)
        });
        Some(third.fold(0.0, |m, x| m.max(x.abs())))
    }
}

/// A step is shortened or lengthened to `SAFETY (budget / estimate)^(1/2)` of itself (the
/// estimate goes as dt^3, its budget as dt), by at most these factors a step.
const SAFETY: f64 = 0.8;
const SHORTEST_CHANGE: f64 = 0.2;
const LONGEST_CHANGE: f64 = 2.0;
/// A longer step is taken once it is this much longer: each change forms the Newton matrix again.
const WORTH_LENGTHENING: f64 = 1.5;
/// The steps' estimates are held to this share of the tolerance: what they added up to was
/// within a factor of two of the error against a converged run (measured on the 10 m spin-up and
/// the damped abrupt start, 0.5 to 2 times it).
const TOLERANCE_SHARE: f64 = 0.5;
/// Newton leaves at most this share of a step's error budget.
const NEWTON_SHARE: f64 = 1.0;
/// The first step, as a fraction of the largest.
const FIRST_STEP: f64 = 1.0 / 64.0;
/// The shortest step, as a fraction of the largest: below it the tolerance is out of reach.
pub(crate) const SHORTEST_STEP: f64 = 1.0 / 4096.0;

/// [`march`] with the step adapted to `control`: `grid.dt` is the largest step and the first;
/// after each step the local error `C dt^3 |u'''|` ([`AdaptiveSteps`]) is held to its share of
/// the tolerance, `tolerance dt / t_end`, by the next steps' length, chosen as a whole fraction
/// of the sample interval so that every sample falls on a step. The estimate reads the last
/// four steps, so a step is not taken again: one over its budget shortens the steps after it.
pub(crate) fn march_adaptive<S: AdaptiveSteps>(
    steps: &mut S,
    grid: TimeGrid,
    control: StepControl,
    mut observe: impl FnMut(&Sample) -> ControlFlow<()>,
) -> Integration {
    let adaptive =
        AdaptiveStats { smallest_dt: f64::INFINITY, largest_dt: 0.0, estimated_error_m: 0.0, over_budget: 0 };
    let mut stats = IntegrationStats { adaptive: Some(adaptive), ..IntegrationStats::default() };
    if let Err(error) = steps.start() {
        return Err(Stopped { stats, error });
    }
    if observe(&steps.sample(0, 0.0, 0)).is_break() {
        return Ok(stats);
    }
    let sample_dt = grid.dt * grid.sample_every as f64;
    let constant = steps.error_constant();
    let (mut history, mut u) = (History::default(), Vec::new());
    steps.deflections(&mut u);
    history.push(0.0, &u);
    // Each step a whole fraction of the sample interval, so that the steps stay put; the first
    // ones, before an estimate, short ones that may double.
    let fraction = |h: f64| sample_dt / (sample_dt / h).ceil();
    let (mut t, mut wanted, mut dt) = (0.0, fraction(FIRST_STEP * grid.dt), grid.dt);
    for sample in 1..=grid.steps / grid.sample_every {
        let t_sample = sample as f64 * sample_dt;
        let iterations = loop {
            // The steps left to the sample, each at most `wanted` (to round-off).
            let count = ((t_sample - t) / wanted * (1.0 - 1e-9)).ceil().max(1.0);
            let h = (t_sample - t) / count;
            if (h - dt).abs() > 1e-9 * h {
                steps.set_dt(h);
                dt = h;
            }
            let budget = TOLERANCE_SHARE * control.tolerance * dt / control.t_end;
            steps.set_newton_tolerance(NEWTON_SHARE * budget);
            let t_next = if count == 1.0 { t_sample } else { t + dt };
            let iterations = steps.step(t_next, &mut stats).map_err(|error| Stopped { stats, error })?;
            stats.steps += 1;
            let adaptive = stats.adaptive.as_mut().expect("set above");
            t = t_next;
            adaptive.smallest_dt = adaptive.smallest_dt.min(dt);
            adaptive.largest_dt = adaptive.largest_dt.max(dt);
            steps.deflections(&mut u);
            if let Some(jerk) = history.push(t, &u) {
                let estimate = constant * dt.powi(3) * jerk;
                adaptive.estimated_error_m += estimate;
                adaptive.over_budget += usize::from(estimate > budget);
                let ratio = SAFETY * (budget / estimate).sqrt();
                let proposed = (dt * ratio.clamp(SHORTEST_CHANGE, LONGEST_CHANGE)).min(grid.dt);
                if estimate > budget || proposed > WORTH_LENGTHENING * wanted {
                    wanted = fraction(proposed);
                }
                if wanted < SHORTEST_STEP * grid.dt {
                    let error = StepError::ToleranceUnreachable { t, dt: wanted };
                    return Err(Stopped { stats, error });
                }
            }
            if count == 1.0 {
                break iterations;
            }
        };
        if observe(&steps.sample(sample * grid.sample_every, t, iterations)).is_break() {
            break;
        }
    }
    Ok(stats)
}

/// A model that steps in time: from the displacement `q0` at rest (q' = 0) at t = 0, over
/// `grid`, by `scheme`, under the hub's `motion`, handing the state to `observe` at every sample
/// (step 0 included); the observer may stop it by returning `ControlFlow::Break`.
pub trait Stepper {
    /// The number of coordinates q.
    fn dofs(&self) -> usize;

    fn integrate(
        &self,
        motion: &HubMotion,
        grid: TimeGrid,
        scheme: TimeScheme,
        q0: &[f64],
        observe: &mut dyn FnMut(&Sample) -> ControlFlow<()>,
    ) -> Integration;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The third divided difference is exact on a cubic at uneven times: `u = c t^3 + ...` has
    /// `u''' = 6 c` whatever the spacing; a quadratic has none.
    #[test]
    fn the_history_reads_the_third_derivative_of_a_cubic() {
        let mut history = History::default();
        let u = |t: f64| [2.0 * t * t * t - t * t + 3.0, -0.5 * t * t * t + 4.0 * t, 7.0 * t * t];
        let times = [0.0, 0.1, 0.25, 0.3, 0.7];
        let read: Vec<Option<f64>> = times.iter().map(|&t| history.push(t, &u(t))).collect();
        assert!(read[..3].iter().all(Option::is_none), "{read:?}");
        for jerk in &read[3..] {
            assert!((jerk.unwrap() - 12.0).abs() < 1e-9, "{read:?}");
        }
    }

    /// Chung & Hulbert's parameters give the spectral radius `rho_inf` at infinite frequency and
    /// no growth at any frequency. The scheme on `a + w^2 q = 0`, in `x = (q, dt v, dt^2 a)`,
    /// steps `x_{n+1} = A(W) x_n` at `W = w dt`, where equilibrium at the blends gives
    /// `dt^2 a_{n+1} = -(alpha_m x_2 + W^2 (x_0 + (1 - alpha_f) (x_1 + (1/2 - beta) x_2))) /
    /// ((1 - alpha_m) + W^2 (1 - alpha_f) beta)`; the radius is A's largest eigenvalue modulus.
    #[test]
    fn generalized_alpha_damps_the_highest_frequencies_by_rho_inf() {
        let radius = |scheme: TimeScheme, w: f64| {
            let TimeScheme { alpha_m, alpha_f, beta, gamma } = scheme;
            let step = |x: [f64; 3]| {
                let a = -(alpha_m * x[2] + w * w * (x[0] + (1.0 - alpha_f) * (x[1] + (0.5 - beta) * x[2])))
                    / ((1.0 - alpha_m) + w * w * (1.0 - alpha_f) * beta);
                [x[0] + x[1] + (0.5 - beta) * x[2] + beta * a, x[1] + (1.0 - gamma) * x[2] + gamma * a, a]
            };
            let columns = [step([1.0, 0.0, 0.0]), step([0.0, 1.0, 0.0]), step([0.0, 0.0, 1.0])];
            let amplification = nalgebra::Matrix3::from_fn(|i, j| columns[j][i]);
            // A non-finite or non-converging amplification (a wrong scheme) counts as growth.
            let schur = amplification
                .iter()
                .all(|x| x.is_finite())
                .then(|| nalgebra::linalg::Schur::try_new(amplification, f64::EPSILON, 10_000))
                .flatten();
            schur.map_or(f64::INFINITY, |s| s.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max))
        };
        for rho_inf in [0.0, 0.5, 0.8, 1.0] {
            let scheme = TimeScheme::generalized_alpha(rho_inf);
            // At W = 1e6 the radius is rho_inf to O(1/W^2); the eigenvalues meet there in a
            // triple root, which the eigensolver finds to about the cube root of that.
            let infinite = radius(scheme, 1e6);
            assert!((infinite - rho_inf).abs() < 1e-3, "rho_inf = {rho_inf}: spectral radius {infinite} at w dt = 1e6");
            for w in [0.01, 0.1, 1.0, 3.0, 10.0, 100.0] {
                let r = radius(scheme, w);
                assert!(
                    r <= 1.0 + 1e-9 && r >= rho_inf - 1e-9,
                    "rho_inf = {rho_inf}: spectral radius {r} at w dt = {w}"
                );
            }
        }
        // The trapezoidal rule neither damps nor grows at any frequency.
        for w in [0.01, 1.0, 1e6] {
            assert!((radius(TimeScheme::AVERAGE_ACCELERATION, w) - 1.0).abs() < 1e-9);
        }
    }
}
