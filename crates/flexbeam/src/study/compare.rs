//! The seed paper's studies as computations: full against reduced with timings (Table 2),
//! stiffening on and off (Fig. 6), mesh and time-step convergence (Fig. 2, Fig. 5), the
//! steady-spin statics (the ANSYS check) and the rotating spectrum (Campbell diagram).
//! Each returns plain data; the command line (`flexbeam-cli`, its `report`) turns it into tables and figures.

use std::path::Path;
use std::time::Instant;

use crate::analysis::recovery::OutputPoints;
use crate::analysis::simulation::{
    max_lateral_difference, simulate, FullModel, ReducedModel, Response, SimulationError, Status,
};
use crate::analysis::statics::{steady, StaticDeflection, StaticModel};
use crate::analysis::vibration::{
    critical_hub_acceleration, critical_speed, free_hub_spectrum, servo_hub_spectrum, spectrum, Spectrum,
};
use crate::fe::assembly::LinearSystem;
use crate::fe::reduction::{modal_basis, project};
use crate::model::motion::PerTerm;
use crate::model::motion::{HubBody, HubDrive, HubTranslation, Spin};
use crate::model::scenario::Recovery;
use crate::model::scenario::{fingerprint, ModelKind, Scenario, ScenarioError};
use crate::solve::linalg::EigenError;
use crate::study::plant::{at_rest, hanging};
use crate::study::reference::{largest_difference, nonlinear_run, reference, Estimate};

/// One of the paper's Table 2 cases: its file as shipped in `scenarios/` (built into the
/// binary), the paper's full and reduced times (s, on its hardware of 2000), and whether the study
/// runs it again with more modes and with static corrections, which the case needs.
#[derive(Clone, Copy, Debug)]
pub struct PaperCase {
    pub path: &'static str,
    pub text: &'static str,
    pub paper_s: [f64; 2],
    pub basis_variants: bool,
}

/// The paper's four Table 2 cases.
pub(crate) const TABLE2_CASES: [PaperCase; 4] = [
    PaperCase {
        path: "scenarios/straight_10m.toml",
        text: include_str!("../../../../scenarios/straight_10m.toml"),
        paper_s: [713.2, 2.3],
        basis_variants: false,
    },
    PaperCase {
        path: "scenarios/straight_5_5.toml",
        text: include_str!("../../../../scenarios/straight_5_5.toml"),
        paper_s: [871.7, 3.5],
        basis_variants: false,
    },
    PaperCase {
        path: "scenarios/right_angle.toml",
        text: include_str!("../../../../scenarios/right_angle.toml"),
        paper_s: [786.4, 3.3],
        basis_variants: false,
    },
    PaperCase {
        path: "scenarios/right_angle_10_2.toml",
        text: include_str!("../../../../scenarios/right_angle_10_2.toml"),
        paper_s: [794.2, 3.3],
        basis_variants: true,
    },
];

impl PaperCase {
    /// The case whose shipped text `scenario` was read from, by the fingerprint of the text: an
    /// edited copy is not the paper's case.
    pub fn of(scenario: &Scenario) -> Option<&'static PaperCase> {
        TABLE2_CASES.iter().find(|c| fingerprint(c.text) == scenario.source)
    }
}

/// The built-in Table 2 scenarios, validated.
pub fn table2_scenarios() -> Result<Vec<Scenario>, ScenarioError> {
    TABLE2_CASES
        .iter()
        .map(|case| {
            let stem = Path::new(case.path).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            Scenario::from_toml(case.text, Path::new(case.path), &stem)
        })
        .collect()
}

/// Median wall-clock time of repeated calls to `f` (at least 3, and until [`TIMING_S`] have
/// passed: one run of a few milliseconds is noise; one, where it took [`ONE_RUN_S`]), with the
/// last result.
pub(crate) fn median_time<T>(f: impl FnMut() -> T) -> (T, f64) {
    median_time_over(f, TIMING_S)
}

/// Table 2's timings repeat each run for this long, s.
const TIMING_S: f64 = 0.2;
/// The accuracy ladder's, whose fifteen rungs of a few milliseconds took three seconds at 0.2 s
/// each and whose times are read at two digits, s.
const LADDER_TIMING_S: f64 = 0.05;

/// [`median_time`], repeating for at least `window` s.
fn median_time_over<T>(mut f: impl FnMut() -> T, window: f64) -> (T, f64) {
    let mut times = Vec::new();
    let start = Instant::now();
    loop {
        let t0 = Instant::now();
        let value = f();
        times.push(t0.elapsed().as_secs_f64());
        if times.len() == 1 && times[0] >= ONE_RUN_S || times.len() >= 3 && start.elapsed().as_secs_f64() >= window {
            times.sort_by(f64::total_cmp);
            return (value, times[times.len() / 2]);
        }
    }
}

/// A run at least this long is timed once, s: its noise is then a few per cent of it, and
/// repeating the nonlinear rungs of `compare accuracy` three times was a third of the study.
const ONE_RUN_S: f64 = 0.5;

/// One row of the Table 2 analogue.
#[derive(Clone, Debug)]
pub struct Table2Row {
    /// Scenario name, with the basis when it is not the scenario's own.
    pub label: String,
    /// The paper's full and reduced times for its own case, s ([`PaperCase`]).
    pub paper_s: Option<[f64; 2]>,
    pub full_dofs: usize,
    pub modes: usize,
    pub corrections: usize,
    /// Medians, s: meshing + assembly + stiffening (shared by both models), the modal analysis
    /// and projection, and each model's time loop (output recovery included).
    pub assembly_s: f64,
    pub modal_s: f64,
    pub full_integration_s: f64,
    pub reduced_integration_s: f64,
    /// The beam end with the largest deflection (the structure's tip or joint).
    pub point: String,
    /// Largest |reduced - full| of its lateral deflection over the run, m.
    pub max_abs_diff_m: f64,
    /// The same over the full model's peak there.
    pub rel_diff: f64,
    /// Diverged when either model did (at the earlier time): the times and the difference are
    /// then those of a run cut short.
    pub status: Status,
}

impl Table2Row {
    /// Full simulation, s: assembly and time loop.
    pub fn full_s(&self) -> f64 {
        self.assembly_s + self.full_integration_s
    }

    /// Reduced simulation, s: assembly, modal analysis and time loop.
    pub fn reduced_s(&self) -> f64 {
        self.assembly_s + self.modal_s + self.reduced_integration_s
    }

    pub fn speedup(&self) -> f64 {
        self.full_s() / self.reduced_s()
    }

    pub fn reduced_size(&self) -> usize {
        self.modes + self.corrections
    }
}

fn no_progress(_: usize) {}

/// Times the full and the reduced model of `scenario` side by side and compares their tip
/// deflection.
pub(crate) fn full_vs_reduced(label: &str, scenario: &Scenario) -> Result<Table2Row, SimulationError> {
    let (full, assembly_s) = median_time(|| FullModel::build(scenario));
    let full = full?;
    let (reduced, modal_s) = median_time(|| ReducedModel::build(scenario, &full));
    let reduced = reduced?;
    let (full_response, full_integration_s) =
        median_time(|| simulate(scenario, &full, ModelKind::Full, &full.system, None, &mut no_progress));
    let (reduced_response, reduced_integration_s) = median_time(|| {
        simulate(scenario, &full, ModelKind::Reduced, &reduced.system, Some(&reduced.basis.shapes), &mut no_progress)
    });
    let (full_response, reduced_response) = (full_response?, reduced_response?);
    let peaks: Vec<f64> = full_response.peak_laterals();
    let k = (0..peaks.len()).max_by(|&a, &b| peaks[a].total_cmp(&peaks[b])).unwrap_or(0);
    let diff = max_lateral_difference(&reduced_response, &full_response)[k];
    Ok(Table2Row {
        label: label.to_owned(),
        paper_s: None,
        full_dofs: full.structure.dofs(),
        modes: reduced.basis.frequencies.len(),
        corrections: reduced.basis.corrections,
        assembly_s,
        modal_s,
        full_integration_s,
        reduced_integration_s,
        point: full_response.points[k].clone(),
        max_abs_diff_m: diff,
        rel_diff: diff / peaks[k],
        status: [&full_response.status, &reduced_response.status]
            .into_iter()
            .filter(|s| matches!(s, Status::Diverged { .. }))
            .min_by(|a, b| match (a, b) {
                (Status::Diverged { t: x, .. }, Status::Diverged { t: y, .. }) => x.total_cmp(y),
                _ => std::cmp::Ordering::Equal,
            })
            .cloned()
            .unwrap_or(Status::Ok),
    })
}

/// The paper's Table 2 study: the four shipped cases with their 3 modes, then the 10 m + 2 m
/// case again with 6 modes and with 3 modes plus static corrections, which it needs.
pub fn table2(scenarios: &[Scenario]) -> Result<Vec<Table2Row>, SimulationError> {
    let mut rows = Vec::new();
    for s in scenarios {
        let mut row = full_vs_reduced(&s.name, s)?;
        row.paper_s = PaperCase::of(s).map(|c| c.paper_s);
        rows.push(row);
    }
    if scenarios.iter().all(|s| PaperCase::of(s).is_some()) {
        for s in scenarios.iter().filter(|s| PaperCase::of(s).is_some_and(|c| c.basis_variants)) {
            rows.push(full_vs_reduced(&format!("{} (6 modes)", s.name), &s.with_basis(6, false))?);
            rows.push(full_vs_reduced(&format!("{} (3 modes + corrections)", s.name), &s.with_basis(3, true))?);
        }
    }
    Ok(rows)
}

/// A full-model response of a scenario variant.
fn full_response(scenario: &Scenario) -> Result<Response, SimulationError> {
    let full = FullModel::build(scenario)?;
    simulate(scenario, &full, ModelKind::Full, &full.system, None, &mut no_progress)
}

/// Fig. 6: the full model with and without stiffening, and both statics at the steady spin.
#[derive(Clone, Debug)]
pub struct StiffeningStudy {
    pub stiffened: Response,
    pub unstiffened: Response,
    /// Spin rate of the statics, rad/s.
    pub omega: f64,
    /// Steady deflection for each [`StaticModel`].
    pub statics: Vec<StaticDeflection>,
    /// Critical speeds of the unstiffened and the stiffened model, rad/s.
    pub critical_unstiffened: Option<f64>,
    pub critical_stiffened: Option<f64>,
}

///
/// Responses use the linear recovery, as the paper did: the second-order recovery of a runaway
/// linear solution curls the beam up and would hide its growth.
pub fn stiffening(scenario: &Scenario) -> Result<StiffeningStudy, SimulationError> {
    let linear = scenario.with_recovery(Recovery::Linear);
    let stiffened = full_response(&linear.with_stiffening(true))?;
    let unstiffened = full_response(&linear.with_stiffening(false))?;
    let omega = scenario.motion.spin.peak_rate();
    let statics = steady_spin_study(scenario, omega)?;
    let (stiff, _) = spectral_system(&FullModel::build(&scenario.with_stiffening(true))?)?;
    let plain = LinearSystem { geometric: None, ..stiff.clone() };
    Ok(StiffeningStudy {
        stiffened,
        unstiffened,
        omega,
        statics,
        critical_unstiffened: critical_speed(&plain)?,
        critical_stiffened: critical_speed(&stiff)?,
    })
}

/// The three statics of a scenario at the steady spin `omega` (rad/s), hub point fixed, under
/// the scenario's gravity as it acts in the hub frame at t = 0.
pub fn steady_spin_study(scenario: &Scenario, omega: f64) -> Result<Vec<StaticDeflection>, SimulationError> {
    if scenario.hub.is_some() {
        return Err(SimulationError::HubStatics);
    }
    let full = FullModel::build(&scenario.with_stiffening(true))?;
    let points = OutputPoints::beam_ends(&full.structure, scenario.output.recovery);
    let g = static_gravity(scenario);
    StaticModel::ALL
        .iter()
        .map(|&m| {
            steady(&full.system, &points, &PerTerm([-g[0], -g[1], 0.0, omega * omega]), m)
                .map_err(SimulationError::Stiffness)
        })
        .collect()
}

/// Gravity in hub components at t = 0, m/s^2: what a static analysis holds constant.
pub fn static_gravity(scenario: &Scenario) -> [f64; 2] {
    let g = scenario.motion.gravity;
    let (s, c) = scenario.motion.spin.angle(0.0).sin_cos();
    [c * g[0] + s * g[1], -s * g[0] + c * g[1]]
}

/// One level of a convergence study.
#[derive(Clone, Debug)]
pub struct Level {
    /// The varied parameter: elements on beam 1, or dt in s.
    pub parameter: f64,
    pub dofs: usize,
    pub response: Response,
    /// Largest |v - v_finest| of each point over the run, m.
    pub diff_to_finest: Vec<f64>,
}

/// Responses at each level, finest last, with each level's difference to the finest.
/// The levels' responses: of the nonlinear model when the file runs that model alone, else of the
/// full linear model.
fn convergence(scenarios: Vec<(f64, Scenario)>) -> Result<Vec<Level>, SimulationError> {
    let mut levels = Vec::new();
    for (parameter, s) in scenarios {
        let response =
            if s.simulation.models == [ModelKind::Nonlinear] { nonlinear_run(&s)?.0 } else { full_response(&s)? };
        levels.push(Level { parameter, dofs: s.dofs(), response, diff_to_finest: vec![] });
    }
    let finest = levels.last().expect("at least one level").response.clone();
    for level in &mut levels {
        level.diff_to_finest = max_lateral_difference(&level.response, &finest);
    }
    Ok(levels)
}

/// Fig. 2: the full model (or the nonlinear one, when the file runs it alone) at beam-1 element
/// counts `elements` (ascending; others beams at the same element size).
pub fn elements(scenario: &Scenario, elements: &[usize]) -> Result<Vec<Level>, SimulationError> {
    convergence(elements.iter().map(|&n| (n as f64, scenario.with_mesh(n))).collect())
}

/// The time-step study's steps when none are given: five, halving from the largest
/// `sample_dt / 2^k` at or below 0.01 s, each a whole number of steps of the output grid (and so
/// of `t_end`) whatever its `sample_dt`.
pub fn default_time_steps(scenario: &Scenario) -> Vec<f64> {
    let mut first = scenario.output.sample_dt;
    while first > 0.01 * (1.0 + 1e-9) {
        first /= 2.0;
    }
    (0..5).map(|k| first / f64::powi(2.0, k)).collect()
}

/// The time-step study: the full model (or the nonlinear one, when the file runs it alone) at
/// each dt (descending, so the finest is last).
pub fn time_steps(scenario: &Scenario, dts: &[f64]) -> Result<Result<Vec<Level>, SimulationError>, ScenarioError> {
    let variants: Result<Vec<(f64, Scenario)>, ScenarioError> =
        dts.iter().map(|&dt| scenario.with_dt(dt, "--dt").map(|s| (dt, s))).collect();
    Ok(convergence(variants?))
}

/// Observed order of convergence between successive levels: `log(d_i / d_{i+1}) / log(r)` with r
/// the refinement ratio of the parameter (elements grow, dt shrinks).
pub fn observed_orders(levels: &[Level], point: usize) -> Vec<Option<f64>> {
    // The finest level's difference is zero by construction; it and its neighbour give no order.
    let usable = levels.len().saturating_sub(1);
    (0..levels.len())
        .map(|i| {
            if i + 1 >= usable {
                return None;
            }
            let (a, b) = (levels[i].diff_to_finest[point], levels[i + 1].diff_to_finest[point]);
            let ratio = (levels[i + 1].parameter / levels[i].parameter).ln().abs();
            (a > 0.0 && b > 0.0 && ratio > 0.0).then(|| (a / b).ln() / ratio)
        })
        .collect()
}

/// The system on which the rotating spectrum is computed, and a note when it is not the full one:
/// above 600 DOFs the dense eigenproblems are solved in the basis of the 40 lowest modes.
pub(crate) fn spectral_system(full: &FullModel) -> Result<(LinearSystem, Option<String>), EigenError> {
    const DENSE_LIMIT: usize = 600;
    if full.system.order() <= DENSE_LIMIT {
        return Ok((full.system.clone(), None));
    }
    let basis = modal_basis(&full.system, 40)?;
    Ok((
        project(&full.system, &basis.shapes),
        Some(format!("{} DOFs: spectra computed in the basis of the 40 lowest modes", full.system.order())),
    ))
}

/// Spectra of the stiffened and the unstiffened model at each spin rate.
#[derive(Clone, Debug)]
pub struct Campbell {
    pub stiffened: Vec<Spectrum>,
    pub unstiffened: Vec<Spectrum>,
    pub critical_unstiffened: Option<f64>,
    pub critical_stiffened: Option<f64>,
    /// Steady hub acceleration the spectra include (hub frame, m/s^2), and the critical
    /// acceleration along its direction (buckling under the structure's own inertia).
    pub hub_acceleration: [f64; 2],
    pub critical_hub_acceleration: Option<f64>,
    pub note: Option<String>,
}

impl Campbell {
    /// What `flexbeam modes --json` prints (and Python's `Scenario.modes` returns).
    pub fn to_json(&self, scenario: &Scenario) -> serde_json::Value {
        let spectra = |name: &str, spectra: &[Spectrum]| -> Vec<serde_json::Value> {
            spectra
                .iter()
                .map(|s| {
                    serde_json::json!({
                        "omega_rad_s": s.omega, "model": name, "stable": s.is_stable(),
                        "growth_rate_1_s": s.growth_rate, "mode_growth_rates_1_s": s.growth_rates,
                        "round_off_1_s": s.round_off, "frequency_no_coriolis_rad_s": s.without_coriolis,
                        "frequency_rad_s": s.with_coriolis, "damping_ratio": s.damping_ratios,
                    })
                })
                .collect()
        };
        let mut all = spectra("stiffened", &self.stiffened);
        all.extend(spectra("unstiffened", &self.unstiffened));
        serde_json::json!({
            "scenario": scenario.name,
            "critical_speed_rad_s": {"stiffened": self.critical_stiffened, "unstiffened": self.critical_unstiffened},
            "hub_acceleration": self.hub_acceleration,
            "critical_hub_acceleration": self.critical_hub_acceleration,
            "note": self.note,
            "spectra": all,
        })
    }
}

/// The `count` lowest rotating frequencies at each spin rate of `omegas`; of a hub body
/// ([`free_hub_campbell`]), the coupled ones at rest.
pub fn campbell(scenario: &Scenario, omegas: &[f64], count: usize) -> Result<Campbell, SimulationError> {
    if let Some(hub) = &scenario.hub {
        return free_hub_campbell(scenario, hub, omegas, count);
    }
    let full = FullModel::build(&scenario.with_stiffening(true))?;
    let (stiff, note) = spectral_system(&full)?;
    let plain = LinearSystem { geometric: None, ..stiff.clone() };
    // A constant hub acceleration, and gravity, are steady in the hub frame only when the hub
    // does not spin; they enter as `a_A - g`.
    let steady_translation = matches!(&scenario.motion.translation, None | Some(HubTranslation::Accelerating { .. }));
    let (hub_acceleration, note) = match (&scenario.motion.spin, steady_translation) {
        (Spin::None, true) => (scenario.motion.apparent_acceleration(0.0), note),
        _ if scenario.motion.gravity != [0.0, 0.0] => {
            let left_out = "gravity turns in the frame of a spinning hub, so the spectra leave it out";
            ([0.0, 0.0], Some(note.map_or(left_out.to_owned(), |n| format!("{n}; {left_out}"))))
        }
        _ => ([0.0, 0.0], note),
    };
    let sweep = |system: &LinearSystem| -> Result<Vec<Spectrum>, EigenError> {
        omegas.iter().map(|&w| spectrum(system, w, hub_acceleration, count)).collect()
    };
    let norm = hub_acceleration[0].hypot(hub_acceleration[1]);
    let critical_hub_acceleration = if norm > 0.0 {
        critical_hub_acceleration(&stiff, [hub_acceleration[0] / norm, hub_acceleration[1] / norm])?
    } else {
        None
    };
    Ok(Campbell {
        stiffened: sweep(&stiff)?,
        unstiffened: sweep(&plain)?,
        critical_unstiffened: critical_speed(&plain)?,
        critical_stiffened: critical_speed(&stiff)?,
        hub_acceleration,
        critical_hub_acceleration,
        note,
    })
}

/// The spectrum at rest of the beams on a hub body, once for each spin rate asked for, which must
/// be 0 (a hub body has no prescribed spin to be linearised about): free to turn about its centre
/// under a given torque ([`free_hub_spectrum`]), or held by its servo ([`servo_hub_spectrum`]).
fn free_hub_campbell(
    scenario: &Scenario,
    hub: &HubBody,
    omegas: &[f64],
    count: usize,
) -> Result<Campbell, SimulationError> {
    if let Some(&w) = omegas.iter().find(|w| **w != 0.0) {
        return Err(SimulationError::HubSpin(w));
    }
    let mass = hub.free_mass();
    let (structure, system) = at_rest(scenario)?;
    let inertia = hub.inertia;
    let hanging = hanging(scenario, &structure, &system)?;
    let held = match (mass, &hanging) {
        (None, Some(h)) => format!(
            "turning about its centre under gravity, held at its starting angle (gravity's stiffness on it, \
            g . s = {} N m/rad: a pendulum's where the structure hangs below the pivot)",
            crate::format::fixed(h.pendulum, 4, false)
        ),
        (None, None) => {
            "free to turn about its centre: the first mode is the rigid rotation of hub and beams".to_owned()
        }
        (Some(m), _) => format!(
            "floating free with its {m} kg: the first three modes are the rigid motions of hub and beams \
            (two translations and the rotation; gravity, where there is any, does not act on motions relative \
            to its free fall)"
        ),
    };
    let (spectrum, note) = match &hub.drive {
        HubDrive::Steps(_) | HubDrive::Table(_) if hanging.is_some() => (
            servo_hub_spectrum(&system, &structure, inertia, mass, 0.0, hanging.as_ref(), count)?,
            format!("the hub (inertia {inertia} kg m^2) is {held}, at 0 rad/s"),
        ),
        HubDrive::Steps(_) | HubDrive::Table(_) => (
            free_hub_spectrum(&system, &structure, inertia, mass, count.min(system.order() + 1))?,
            format!(
                "the hub (inertia {inertia} kg m^2) is {held}, at 0 rad/s; at rest the stiffened and \
                unstiffened models agree"
            ),
        ),
        HubDrive::Servo(servo) => (
            servo_hub_spectrum(&system, &structure, inertia, mass, servo.kp, hanging.as_ref(), count)?,
            format!(
                "the hub (inertia {inertia} kg m^2) is held by its servo's stiffness, kp = {} N m/rad{}: these \
                are the closed loop's modes without the servo's damping kd (which can overdamp them) and \
                saturation; at rest the stiffened and unstiffened models agree",
                servo.kp,
                mass.map_or(String::new(), |m| format!(
                    ", floating free with its {m} kg (the first two modes, at 0 rad/s, its translations)"
                ))
            ),
        ),
    };
    let spectra = vec![spectrum; omegas.len()];
    Ok(Campbell {
        stiffened: spectra.clone(),
        unstiffened: spectra,
        critical_unstiffened: None,
        critical_stiffened: None,
        hub_acceleration: [0.0, 0.0],
        critical_hub_acceleration: None,
        note: Some(note),
    })
}

/// One model of the accuracy ladder.
#[derive(Clone, Debug)]
pub struct AccuracyRow {
    /// What was run, e.g. "full, stiffened, dt = 1e-3" or "reduced, 3 modes".
    pub label: String,
    pub model: ModelKind,
    pub dofs: usize,
    pub dt: f64,
    /// Median wall-clock of the whole run (build and integration), s; the reference is run once.
    pub time_s: f64,
    pub runs: usize,
    /// Largest |v - v_ref| at the reference's main point over the run, m (None if diverged).
    pub max_error_m: Option<f64>,
    /// Difference of the late-time means (last sixth of the run), m.
    pub mean_error_m: Option<f64>,
    pub status: Status,
}

/// The accuracy ladder of a scenario against its nonlinear reference.
#[derive(Clone, Debug)]
pub struct AccuracyStudy {
    pub reference: AccuracyRow,
    /// The reference's elements on beam 1.
    pub reference_elements: usize,
    /// The reference's own estimated error.
    pub reference_estimate: Estimate,
    pub point: String,
    /// Peak |v| of the reference at the point, m.
    pub peak_m: f64,
    pub rows: Vec<AccuracyRow>,
}

/// One model of the accuracy ladder, run and timed.
struct Rung {
    label: String,
    model: ModelKind,
    scenario: Scenario,
    response: Response,
    /// Median wall time of its runs, s.
    time_s: f64,
    runs: usize,
}

impl Rung {
    /// Runs `kind` on `scenario` until its median time is steady ([`median_time_over`]).
    fn run(label: String, kind: ModelKind, scenario: Scenario) -> Result<Rung, SimulationError> {
        let mut runs = 0;
        let only = scenario.with_models(&[kind]);
        let (response, time_s) = median_time_over(
            || {
                runs += 1;
                crate::analysis::simulation::run(&only, &mut |_, _| {}).map(|mut res| res.responses.remove(0))
            },
            LADDER_TIMING_S,
        );
        Ok(Rung { label, model: kind, scenario, response: response?, time_s, runs })
    }

    /// Its row of the study: its errors at point k against the reference (whose late mean is
    /// `reference_mean`), where it ran to the end.
    fn row(self, reference: &Response, k: usize, reference_mean: f64) -> AccuracyRow {
        let r = &self.response;
        let ran = r.status == Status::Ok && r.rows.len() == reference.rows.len();
        let (max_error_m, mean_error_m) = match ran {
            true => (Some(largest_difference(r, reference, k)), Some((r.late_mean(k) - reference_mean).abs())),
            false => (None, None),
        };
        AccuracyRow {
            label: self.label,
            model: self.model,
            dofs: r.dofs,
            dt: self.scenario.simulation.dt,
            time_s: self.time_s,
            runs: self.runs,
            max_error_m,
            mean_error_m,
            status: self.response.status,
        }
    }
}

/// The nonlinear model at five times the step with generalized-alpha damping: its rho_inf.
const LADDER_RHO_INFINITY: f64 = 0.8;

/// The ladder's models: the full linear one with and without stiffening and at coarser steps,
/// the reduced one with 1..=max_modes modes, with 3 and static corrections and at coarser steps,
/// and the nonlinear one on the scenario's mesh at its step and at five times it, all at fixed
/// steps; then, where the file asks for an adaptive step, the nonlinear one with it.
fn ladder(scenario: &Scenario, max_modes: usize) -> Result<Vec<Rung>, SimulationError> {
    let base = scenario.with_models(&[ModelKind::Full]).with_fixed_step();
    let dt = scenario.simulation.dt;
    let mut ladder = Vec::new();
    for (factor, stiff) in [(1, true), (1, false), (2, true), (5, true), (10, true)] {
        let Ok(s) = base.with_stiffening(stiff).with_dt(dt * factor as f64, "simulation.dt") else { continue };
        let label = format!("full, {}, dt = {:e}", if stiff { "stiffened" } else { "unstiffened" }, s.simulation.dt);
        ladder.push(Rung::run(label, ModelKind::Full, s)?);
    }
    for modes in 1..=max_modes.min(scenario.dofs()) {
        ladder.push(Rung::run(format!("reduced, {modes} modes"), ModelKind::Reduced, base.with_basis(modes, false))?);
    }
    let corrected = base.with_basis(3.min(scenario.dofs()), true);
    ladder.push(Rung::run("reduced, 3 modes + static corrections".into(), ModelKind::Reduced, corrected.clone())?);
    for factor in [5, 10] {
        let Ok(s) = corrected.with_dt(dt * factor as f64, "simulation.dt") else { continue };
        let label = format!("reduced, 3 modes + corrections, dt = {:e}", s.simulation.dt);
        ladder.push(Rung::run(label, ModelKind::Reduced, s)?);
    }
    for (factor, rho) in [(1, None), (5, Some(LADDER_RHO_INFINITY))] {
        let Ok(s) = base.with_rho_infinity(rho).with_dt(dt * factor as f64, "simulation.dt") else { continue };
        let scheme = rho.map_or(String::new(), |rho| format!(", rho_inf = {rho}"));
        let label = format!("nonlinear, {} el{scheme}, dt = {:e}", s.layout.beams[0].elements, s.simulation.dt);
        ladder.push(Rung::run(label, ModelKind::Nonlinear, s)?);
    }
    if let Some(tolerance) = scenario.simulation.step_tolerance {
        let label = format!("nonlinear, {} el, step_tolerance = {tolerance:e} m", scenario.layout.beams[0].elements);
        ladder.push(Rung::run(label, ModelKind::Nonlinear, scenario.with_models(&[ModelKind::Full]))?);
    }
    Ok(ladder)
}

/// Runs the [`ladder`], then the nonlinear reference (see [`reference`]), whose estimated
/// error is held below a tenth of the smallest error in the ladder (and 1e-7 of the peak).
pub fn accuracy(scenario: &Scenario, max_modes: usize) -> Result<AccuracyStudy, SimulationError> {
    let ladder = ladder(scenario, max_modes)?;
    let target = |reference: &Response, k: usize| -> f64 {
        let peak = reference.peak_lateral(k).max(f64::MIN_POSITIVE);
        let smallest = ladder
            .iter()
            .map(|rung| largest_difference(&rung.response, reference, k))
            .filter(|e| e.is_finite() && *e > 0.0)
            .fold(f64::INFINITY, f64::min);
        (smallest / peak / 10.0).max(1e-7)
    };
    let reference = reference(&scenario.with_models(&[ModelKind::Full]), target)?;
    let k = reference.response.main_point();
    let reference_mean = reference.response.late_mean(k);
    let rows = ladder.into_iter().map(|rung| rung.row(&reference.response, k, reference_mean)).collect();
    let reference_elements = reference.scenario.layout.beams[0].elements;
    let dt = reference.scenario.simulation.dt;
    let steps = match reference.estimate.extrapolated {
        true => format!("extrapolated from dt = {:e} and {dt:e}", 2.0 * dt),
        false => format!("dt = {dt:e}"),
    };
    Ok(AccuracyStudy {
        reference: AccuracyRow {
            label: format!("nonlinear reference, {reference_elements} elements on beam 1, {steps}"),
            model: ModelKind::Nonlinear,
            dofs: reference.response.dofs,
            dt,
            time_s: reference.time_s,
            runs: reference.runs,
            max_error_m: Some(0.0),
            mean_error_m: Some(0.0),
            status: reference.response.status.clone(),
        },
        reference_elements,
        reference_estimate: reference.estimate,
        point: reference.response.points[k].clone(),
        peak_m: reference.response.peak_lateral(k),
        rows,
    })
}
