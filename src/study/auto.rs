//! `simulation.model = "auto"`: choose the cheapest model that meets a stated tolerance, and
//! say why, from a-posteriori estimates that are cheap to compute.
//!
//! Each error source is estimated on its own and held below a quarter of the tolerance, so their
//! sum stays below it:
//! - mesh: element size halved until the static beam-end deflection under the peak inertia load
//!   and the three lowest frequencies change by less than that;
//! - stiffening: kept when dropping it changes that static deflection by more than half the
//!   tolerance (always, when the unstiffened model would be unstable);
//! - modes: the reduced model (with static correction vectors, which carry the quasi-static
//!   part of every load) run with m and m + 2 modes, m growing until they agree;
//! - dt: the reduced model run at dt and dt / 2; the difference, times 4/3 for a second-order
//!   scheme, estimates the error at dt.
//!
//! Finally the nonlinear model (0.25 m elements) is compared with the linear one on the same
//! mesh and step: where they differ by more than the tolerance, the plan says the linear theory
//! cannot deliver it.

use std::time::Instant;

use crate::assembly::LinearSystem;
use crate::motion::{LoadTerm, PerTerm};
use crate::recovery::{OutputPoints, Recovery};
use crate::reduction::modal_basis;
use crate::scenario::{AutoRequest, ModelKind, Scenario};
use crate::simulation::{max_lateral_difference, run, simulate_nonlinear, FullModel, Response, SimulationError, Status};
use crate::structure::Structure;

/// One decision of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// "elements", "stiffening", "modes", "dt", "model".
    pub what: String,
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
    pub choices: Vec<Choice>,
    /// Sum of the estimates of the chosen model's error against the converged linear model.
    pub estimated_error: f64,
    /// Estimated difference between the linear and the nonlinear model, relative to the peak
    /// (None when not checked, or when the nonlinear model did not run).
    pub linearization: Option<f64>,
    /// Whether the linearisation was checked (a moving hub).
    pub linearization_checked: bool,
    /// False when the linear theory itself cannot meet the tolerance.
    pub meets_tolerance: bool,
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
    let (q, _) = crate::statics::equilibrium(system, c, crate::statics::StaticModel::Stiffened).ok()?;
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

fn response_of(s: &Scenario, kind: ModelKind) -> Result<Response, SimulationError> {
    let mut result = run(&s.with_models(&[kind]), &mut |_, _| {})?;
    Ok(result.responses.remove(0))
}

/// Which model diverged, when and why, if it did.
fn divergence(r: &Response) -> Option<String> {
    match &r.status {
        Status::Ok => None,
        Status::Diverged { t, cause } => Some(format!("the {} model diverges at t = {t:.2} s ({cause})", r.model.name())),
    }
}

/// Largest |a - b| over all beam ends' `_v`, relative to b's peak; infinite if either diverged.
fn response_difference(a: &Response, b: &Response) -> f64 {
    if !matches!((&a.status, &b.status), (Status::Ok, Status::Ok)) || a.rows.len() != b.rows.len() {
        return f64::INFINITY;
    }
    let peak = (0..b.points.len()).map(|k| b.lateral(k).fold(0.0_f64, |m, v| m.max(v.abs()))).fold(0.0, f64::max);
    max_lateral_difference(a, b).into_iter().fold(0.0, f64::max) / peak.max(f64::MIN_POSITIVE)
}

/// Time steps tried, coarse to fine: halvings of the output interval.
fn dt_ladder(s: &Scenario) -> Vec<f64> {
    (0..8).map(|k| s.output.sample_dt / f64::powi(2.0, k)).filter(|dt| s.with_dt(*dt, "simulation.dt").is_ok()).collect()
}

/// Chooses mesh, stiffening, modes and dt for a scenario with `model = "auto"`.
pub fn plan(scenario: &Scenario) -> Result<Plan, SimulationError> {
    let start = Instant::now();
    let request = scenario.auto.clone().expect("plan() needs simulation.model = \"auto\"");
    let tol = request.tolerance;
    let budget = tol / 4.0;
    let c = peak_load(scenario);
    let mut choices = Vec::new();

    // Mesh.
    let longest = scenario.layout.beams.iter().map(|b| b.length).fold(0.0, f64::max);
    let mut h = longest / 2.0;
    let mut s = meshed(scenario, &request, h);
    let mesh_estimate;
    loop {
        let finer = refined(&s, &request, h);
        let (a, b) = (FullModel::build(&s.with_stiffening(true))?, FullModel::build(&finer.with_stiffening(true))?);
        let static_change = match (static_deflection(&a.structure, &a.system, &c), static_deflection(&b.structure, &b.system, &c)) {
            (Some(x), Some(y)) => relative_change(&x, &y),
            _ => f64::INFINITY,
        };
        let modes = 3.min(a.system.order());
        let (wa, wb) = (modal_basis(&a.system, modes)?.frequencies, modal_basis(&b.system, modes)?.frequencies);
        let freq_change = wa.iter().zip(&wb).map(|(x, y)| (x - y).abs() / y).fold(0.0, f64::max);
        let estimate = static_change.max(freq_change);
        let too_fine = finer.layout.beams.iter().any(|b| b.elements > 400);
        if estimate < budget || too_fine || request.elements_given.iter().all(|g| *g) {
            mesh_estimate = estimate;
            break;
        }
        h /= 2.0;
        s = meshed(scenario, &request, h);
    }
    let elements: Vec<String> = s.layout.beams.iter().map(|b| b.elements.to_string()).collect();
    choices.push(Choice {
        what: "elements".into(),
        value: elements.join(", "),
        reason: format!(
            "element size {:.3} m: halving it changes the static deflection under the peak inertia load and the three lowest \
             frequencies by {:.1e} (budget {budget:.1e}){}",
            element_size(&s),
            mesh_estimate,
            if request.elements_given.iter().any(|g| *g) { "; element counts given in the file are kept" } else { "" }
        ),
        estimate: Some(mesh_estimate),
    });

    // Stiffening.
    let stiff = FullModel::build(&s.with_stiffening(true))?;
    let plain = LinearSystem { geometric: None, ..stiff.system.clone() };
    let stiffening_change = match (static_deflection(&stiff.structure, &stiff.system, &c), static_deflection(&stiff.structure, &plain, &c)) {
        (Some(x), Some(y)) => relative_change(&y, &x),
        _ => f64::INFINITY,
    };
    let mut k_plain = plain.stiffness.clone();
    plain.effective_stiffness(&c, &mut k_plain);
    let (stiffening, reason) = if request.stiffening_given {
        (scenario.simulation.stiffening, "given in the file".to_owned())
    } else if !k_plain.is_positive_definite() {
        (true, "required: without it the model is unstable at the peak spin or acceleration".to_owned())
    } else if stiffening_change > tol / 2.0 {
        (true, format!("leaving it out changes the static deflection by {stiffening_change:.1e}, more than half the tolerance"))
    } else {
        (false, format!("leaving it out changes the static deflection by only {stiffening_change:.1e}"))
    };
    choices.push(Choice { what: "stiffening".into(), value: stiffening.to_string(), reason, estimate: None });
    let s = s.with_stiffening(stiffening);

    // Modes, with static corrections, at a fine step.
    let ladder = dt_ladder(&s);
    let fine_dt = if request.dt_given { s.simulation.dt } else { *ladder.get(3).or(ladder.last()).unwrap_or(&s.simulation.dt) };
    let at_fine = s.with_dt(fine_dt, "simulation.dt").unwrap_or_else(|_| s.clone());
    let dofs = s.dofs();
    let max_modes = 30.min(dofs.saturating_sub(6).max(1));
    let mut modes = if request.modes_given { s.simulation.modes.min(dofs) } else { 1 };
    let mut modes_estimate;
    let mut linear_divergence;
    loop {
        let a = response_of(&at_fine.with_basis(modes, true), ModelKind::Reduced)?;
        let b = response_of(&at_fine.with_basis((modes + 2).min(dofs), true), ModelKind::Reduced)?;
        modes_estimate = response_difference(&a, &b);
        // A reduced model that diverges is unstable, not short of modes: more will not help.
        linear_divergence = divergence(&a).or_else(|| divergence(&b));
        if modes_estimate < budget || request.modes_given || modes >= max_modes || linear_divergence.is_some() {
            break;
        }
        modes += 1;
    }
    let use_reduced = (modes_estimate < budget || request.modes_given) && linear_divergence.is_none();
    let given = if request.modes_given { "given in the file; " } else { "" };
    choices.push(Choice {
        what: "modes".into(),
        value: if use_reduced { format!("{modes} + static corrections") } else { "none (full model)".into() },
        reason: if use_reduced {
            format!("{given}{modes} and {} modes (with static corrections) differ by {modes_estimate:.1e} of the peak", modes + 2)
        } else if linear_divergence.is_some() {
            format!("{given}the reduced models diverge: the full model is used")
        } else {
            format!("even {max_modes} modes leave {modes_estimate:.1e} of the peak: the full model is used")
        },
        estimate: Some(if use_reduced { modes_estimate } else { 0.0 }),
    });
    let kind = if use_reduced { ModelKind::Reduced } else { ModelKind::Full };
    let s = s.with_basis(modes, true).with_models(&[kind]);

    // Time step: the coarsest whose half-step check passes.
    let (dt, dt_estimate) = if request.dt_given {
        let half = s.with_dt(s.simulation.dt / 2.0, "simulation.dt").ok();
        let estimate = match half {
            Some(h) => response_difference(&response_of(&s, kind)?, &response_of(&h, kind)?) * 4.0 / 3.0,
            None => f64::NAN,
        };
        (s.simulation.dt, estimate)
    } else {
        let mut chosen = (*ladder.last().unwrap_or(&s.simulation.dt), f64::NAN);
        for pair in ladder.windows(2) {
            let coarse = s.with_dt(pair[0], "simulation.dt").expect("on the ladder");
            let half = s.with_dt(pair[1], "simulation.dt").expect("on the ladder");
            let estimate = response_difference(&response_of(&coarse, kind)?, &response_of(&half, kind)?) * 4.0 / 3.0;
            if estimate < budget {
                chosen = (pair[0], estimate);
                break;
            }
            chosen = (pair[1], estimate / 4.0);
        }
        chosen
    };
    choices.push(Choice {
        what: "dt".into(),
        value: format!("{dt:e}"),
        reason: if request.dt_given {
            "given in the file".into()
        } else {
            format!("the coarsest step whose half-step check is below the budget: estimated {dt_estimate:.1e} of the peak")
        },
        estimate: Some(dt_estimate),
    });
    let s = s.with_dt(dt, "simulation.dt").unwrap_or(s);
    choices.push(Choice {
        what: "model".into(),
        value: kind.name().into(),
        reason: match (use_reduced, modes_estimate < budget) {
            (true, true) => "the reduced model meets the budget and is the cheapest".into(),
            (true, false) => "the reduced model with the modes given in the file (above the budget)".into(),
            (false, _) if linear_divergence.is_some() => "the reduced models diverge".into(),
            (false, _) => "no reduced basis met the budget".into(),
        },
        estimate: None,
    });

    // Linearisation: the nonlinear model against the linear one on the same (fine enough) mesh.
    // Both converge as h^4 (at 0.5 m elements each is within about 1e-5 of the peak of its
    // converged answer on the paper's spin-up), but the nonlinear trapezoidal rule at the coarse
    // steps tried first fails on a 1 m beam of two such elements: 0.25 m.
    let linearization = if scenario.motion.spin.peak_rate() > 0.0 || scenario.motion.translation.is_some() || scenario.motion.gravity != [0.0, 0.0] {
        let mesh = meshed(&s, &AutoRequest { elements_given: vec![false; s.layout.beams.len()], ..request.clone() }, element_size(&s).min(0.25));
        // The nonlinear trapezoidal scheme can fail on stiff, fast-spinning cases: halve the step
        // until it runs (or give up: the check is then reported as unavailable).
        let mut check = None;
        for k in 0..4 {
            let step = dt.min(2e-3) / f64::powi(2.0, k);
            let Ok(candidate) = mesh.with_dt(step, "simulation.dt") else { continue };
            let nonlinear = simulate_nonlinear(&candidate, &FullModel::build(&candidate)?, &mut |_| {});
            if nonlinear.status == Status::Ok {
                let linear = response_of(&candidate.with_stiffening(true), ModelKind::Full)?;
                linear_divergence = linear_divergence.or_else(|| divergence(&linear));
                check = Some(response_difference(&linear, &nonlinear));
                break;
            }
        }
        check
    } else {
        None
    };
    let estimated_error = mesh_estimate + choices[2].estimate.unwrap_or(0.0) + if dt_estimate.is_finite() { dt_estimate } else { 0.0 };
    let meets_tolerance = linearization.is_none_or(|l| l <= tol) && estimated_error <= tol;
    let linearization_checked = scenario.motion.spin.peak_rate() > 0.0 || scenario.motion.translation.is_some() || scenario.motion.gravity != [0.0, 0.0];
    Ok(Plan {
        tolerance: tol,
        scenario: s,
        choices,
        estimated_error,
        linearization,
        linearization_checked,
        meets_tolerance: meets_tolerance && linear_divergence.is_none(),
        linear_divergence,
        planning_s: start.elapsed().as_secs_f64(),
    })
}

impl Plan {
    /// The plan as printed by `flexbeam plan` and `run`.
    pub fn describe(&self) -> String {
        let mut out = format!("auto model for tolerance {:e} (relative to the peak deflection):\n", self.tolerance);
        for c in &self.choices {
            out += &format!("  {:<10} {:<24} {}\n", c.what, c.value, c.reason);
        }
        match &self.linear_divergence {
            None => out += &format!("  estimated error against the converged linear model: {:.1e}\n", self.estimated_error),
            Some(_) => out += "  estimated error against the converged linear model: not available (a linear model diverges)\n",
        }
        match self.linearization {
            Some(l) if l.is_finite() => out += &format!("  linear against nonlinear model (same mesh and step): {l:.1e} of the peak\n"),
            Some(_) => out += "  linear against nonlinear model (same mesh and step): the linear model diverges, the nonlinear model runs\n",
            None if self.linearization_checked => {
                out += "  linear against nonlinear model: not available (the nonlinear model did not run at any step tried)\n"
            }
            None => {}
        }
        if let Some(d) = &self.linear_divergence {
            out += &format!("  WARNING: {d}; no linear model holds here: use models = [\"nonlinear\"]\n");
        } else if !self.meets_tolerance {
            out += &format!(
                "  WARNING: the linear theory cannot deliver {:e} here (the nonlinear model differs by more); use models = [\"nonlinear\"]\n",
                self.tolerance
            );
        }
        out += &format!("  planning took {:.2} s\n", self.planning_s);
        out
    }

    /// The `auto` section of summary.json.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "tolerance": self.tolerance,
            "choices": self.choices.iter().map(|c| serde_json::json!({
                "what": c.what, "value": c.value, "reason": c.reason, "estimate": c.estimate.filter(|e| e.is_finite()),
            })).collect::<Vec<_>>(),
            "estimated_error": Some(self.estimated_error).filter(|_| self.linear_divergence.is_none()),
            "linearization_error": self.linearization.filter(|l| l.is_finite()),
            "linear_divergence": self.linear_divergence,
            "meets_tolerance": self.meets_tolerance,
            "planning_s": self.planning_s,
        })
    }
}
