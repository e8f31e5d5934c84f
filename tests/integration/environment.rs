//! The user's motion and environment: slews and tables, gravity, structural damping and a start
//! from static equilibrium, each against a closed form or an independent run of the same scene.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::Command;

use flexbeam::analysis::recovery::OutputPoints;
use flexbeam::analysis::simulation::{max_lateral_difference, run, FullModel, Status};
use flexbeam::analysis::statics::StaticModel;
use flexbeam::fe::reduction::modal_basis;
use flexbeam::model::scenario::ModelKind::{Full, Nonlinear, Reduced};
use flexbeam::model::scenario::Recovery;
use flexbeam::model::scenario::Scenario;
use flexbeam::time::linear::integrate_from;
use flexbeam::time::scheme::{TimeGrid, TimeScheme};

use crate::common::*;

/// Table 1: EI (N m^2) and mass per length (kg/m).
const EI: f64 = 14_000.0;
const RHO: f64 = 1.2;

fn hard(name: &str) -> PathBuf {
    PathBuf::from(crate::common::REPO).join("scenarios/hard").join(name)
}

fn load(path: &Path) -> Scenario {
    Scenario::from_file(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Largest |v| difference of point 0 over the run, relative to the peak of `b`.
fn relative_difference(
    a: &flexbeam::analysis::simulation::Response,
    b: &flexbeam::analysis::simulation::Response,
) -> f64 {
    max_lateral_difference(a, b)[0] / peak(b, 0)
}

/// Largest |v - v(0)| of point 0 over the run: how far a run drifts from where it started.
fn drift_from_start(r: &flexbeam::analysis::simulation::Response) -> f64 {
    r.lateral(0).map(|v| (v - r.rows[0][0]).abs()).fold(0.0, f64::max)
}

fn sag_scenario(elements: usize, models: &str) -> String {
    format!(
        "[[beam]]\nlength = 5.0\nangle_deg = 0.0\nelements = {elements}\n[motion]\nprofile = \"none\"\n\
         [environment]\ngravity = [0.0, -9.81]\n[initial]\nstate = \"static\"\n[output]\nrecovery = \"linear\"\n\
         [simulation]\nt_end = 1.0\ndt = 1.0e-3\nmodels = {models}\n"
    )
}

/// A horizontal cantilever sags by `m g L^4 / (8 EI)` under its weight (0.0657 m for 5 m of the
/// paper's beam): the static analysis gives it to round-off (cubic elements are exact at the
/// nodes under a uniform load), a run started there stays there, and the nonlinear model agrees
/// to the order of its geometric nonlinearity at every mesh.
#[test]
fn a_cantilever_sags_by_the_closed_form_and_a_static_start_stays_there() {
    let sag = -RHO * 9.81 * 5.0_f64.powi(4) / (8.0 * EI);
    assert!((sag + 0.0657).abs() < 5e-5);
    let s = scenario(&sag_scenario(10, "[\"full\", \"reduced\"]"));
    let statics = flexbeam::study::compare::steady_spin_study(&s, 0.0).unwrap();
    for model in &statics {
        assert!((model.values[0] - sag).abs() < 1e-9 * sag.abs(), "{:?}: {} vs {sag}", model.model, model.values[0]);
    }
    let result = run(&s, &mut |_, _| {}).unwrap();
    for kind in [Full, Reduced] {
        let r = response(&result, kind);
        let drift = r.lateral(0).map(|v| (v - sag).abs()).fold(0.0, f64::max);
        // The reduced model's static start is its own equilibrium in 3 modes: 1.6e-4 off.
        let allowed = if kind == Full { 1e-9 } else { 3e-4 };
        assert!(drift < allowed * sag.abs(), "{kind}: {drift:e} m from the sag");
    }
    let nonlinear: Vec<f64> = [10, 20, 40]
        .iter()
        .map(|&n| {
            let r = run(&scenario(&sag_scenario(n, "[\"nonlinear\"]")), &mut |_, _| {}).unwrap();
            let r = response(&r, Nonlinear);
            let v0 = r.rows[0][0];
            let drift = drift_from_start(r);
            assert!(drift < 1e-9 * sag.abs(), "nonlinear, {n} elements: a static start drifts by {drift:e} m");
            (v0 - sag) / sag.abs()
        })
        .collect();
    // Measured: 1.380e-4 of the sag at 10, 20 and 40 elements alike (to 5e-9): the weight of the
    // element's own cubic field is exact at any mesh, and what is left is the geometry's own
    // effect, of order (v/L)^2 with v/L = 1.3 %.
    for e in &nonlinear {
        assert!((e - 1.38e-4).abs() < 2e-6, "nonlinear sag off by {e:.3e} ({nonlinear:?})");
    }
}

/// At a constant spin, `initial.state = "static"` starts the right-angle structure in its steady
/// deflection: the linear models stay at the `static` command's values to round-off, and the
/// nonlinear model stays at its own equilibrium, which agrees with them.
#[test]
fn a_static_start_at_a_constant_spin_does_not_ring() {
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[[beam]]\nlength = 1.0\nangle_deg = \
        -90.0\nelements = 2\n\
                [motion]\nprofile = \"constant\"\nomega_s = 4.0\n[initial]\nstate = \"static\"\n\
                [simulation]\nt_end = 2.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\nmodes = \
                    3\ncorrection_modes = true\n";
    let s = scenario(text);
    let stiffened = &flexbeam::study::compare::steady_spin_study(&s, 4.0).unwrap()[0];
    assert_eq!(stiffened.model, StaticModel::Stiffened);
    let expected = stiffened.values[0];
    assert!(expected.abs() > 1e-3, "the joint deflects sideways: {expected}");
    let result = run(&s, &mut |_, _| {}).unwrap();
    for kind in [Full, Reduced, Nonlinear] {
        let r = response(&result, kind);
        let v0 = r.rows[0][0];
        let drift = drift_from_start(r);
        let from_static = (v0 - expected).abs() / expected.abs();
        let (start, steady) = match kind {
            Full => (1e-12, 1e-9),
            // Its own equilibrium in 3 modes and 2 static corrections: measured 7.4e-5 off.
            Reduced => (1.5e-4, 1e-9),
            // Its own equilibrium: 20 corotational elements against the linear theory (measured
            // 4.2e-4 off); it stays there to 8e-13 of the deflection, as its coordinates are
            // stepped relative to the turning hub. (Stepped in the inertial frame, the scheme
            // turned the structure with a phase error of order (omega dt)^2, which the clamp held
            // back: it rang at 2.1e-4 of the deflection, a fourth of it at half the step.)
            Nonlinear => (2e-3, 1e-9),
        };
        assert!(from_static < start, "{kind}: starts {from_static:.2e} away from the static deflection");
        assert!(drift < steady * expected.abs(), "{kind}: drifts by {drift:e} m from a static start");
    }
}

fn damped_cantilever(damping: &str) -> Scenario {
    scenario(&format!(
        "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[motion]\nprofile = \"none\"\n[damping]\n{damping}\n\
         [output]\nrecovery = \"linear\"\n[simulation]\nt_end = 20.0\ndt = 1.0e-3\n"
    ))
}

/// Started from a mode shape, the non-rotating damped cantilever rings down in that mode alone,
/// with `zeta_i = alpha / (2 w_i) + beta w_i / 2` measured from the logarithmic decrement; a
/// ratio is matched at the two lowest frequencies; `modes` reports the same ratios.
#[test]
fn a_free_decay_has_the_rayleigh_damping_ratio() {
    for (damping, alpha, beta) in [("alpha = 0.1\nbeta = 1.0e-3", 0.1, 1e-3), ("beta = 4.0e-4", 0.0, 4e-4)] {
        let s = damped_cantilever(damping);
        let full = FullModel::build(&s).unwrap();
        let used = full.damping.unwrap().rayleigh;
        assert_eq!((used.alpha, used.beta), (alpha, beta));
        let basis = modal_basis(&full.system, 2).unwrap();
        let points = OutputPoints::beam_ends(&full.structure, Recovery::Linear);
        for mode in 0..2 {
            let w = basis.frequencies[mode];
            let q0: Vec<f64> = basis.shapes.column(mode).iter().copied().collect();
            let mut tip = vec![];
            let grid = TimeGrid { dt: 1e-3, steps: if mode == 0 { 20_000 } else { 4_000 }, sample_every: 1 };
            integrate_from(&full.system, &s.motion, grid, TimeScheme::AVERAGE_ACCELERATION, &q0, |sample| {
                let mut row = vec![0.0; 2];
                points.recover(sample.q, &mut row);
                tip.push(row[0]);
                ControlFlow::Continue(())
            })
            .unwrap();
            let measured = decrement_ratio(&tip);
            let expected = alpha / (2.0 * w) + beta * w / 2.0;
            // The trapezoidal rule damps exactly as the continuous system to O((w dt)^2) (1e-5 in
            // mode 1, 6e-4 in mode 2); peaks sampled every step add about as much.
            assert!(
                (measured - expected).abs() < 2e-3 * expected,
                "mode {}: zeta {measured} from the decay, {expected} from Rayleigh's formula",
                mode + 1
            );
        }
    }
    let matched = FullModel::build(&damped_cantilever("ratio = 0.02")).unwrap().damping.unwrap();
    let m = matched.matched.unwrap();
    let (zeta, [w1, w2]) = (m.zeta, m.at);
    assert!(!m.given);
    assert_eq!(zeta, 0.02);
    assert!(
        (matched.rayleigh.ratio_at(w1) - 0.02).abs() < 1e-12 && (matched.rayleigh.ratio_at(w2) - 0.02).abs() < 1e-12
    );
    // w1 = 3.516 sqrt(EI / (m L^4)) for the clamped beam (1.875^2).
    assert!((w1 / cantilever_frequency(0) - 1.0).abs() < 1e-4, "w1 = {w1}");

    // `modes` gives the same ratios (with Coriolis and damping: the first-order form).
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("damped.toml");
    std::fs::write(
        &file,
        "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[motion]\nprofile = \
        \"none\"\n[damping]\nalpha = 0.1\nbeta = 1.0e-3\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
        .args(["modes", file.to_str().unwrap(), "--count", "3", "--out", dir.path().to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let mut reader = csv::Reader::from_path(dir.path().join("damped/modes.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let mut checked = 0;
    for record in reader.records() {
        let record = record.unwrap();
        if &record[col("model")] != "stiffened" {
            continue;
        }
        let w: f64 = record[col("frequency_no_coriolis_rad_s")].parse().unwrap();
        let zeta: f64 = record[col("damping_ratio")].parse().unwrap();
        let expected = 0.1 / (2.0 * w) + 1e-3 * w / 2.0;
        assert!((zeta - expected).abs() < 1e-6 * expected, "mode at {w} rad/s: zeta {zeta} vs {expected}");
        // The damped frequency is w sqrt(1 - zeta^2).
        let wd: f64 = record[col("frequency_rad_s")].parse().unwrap();
        assert!((wd - w * (1.0 - expected * expected).sqrt()).abs() < 1e-6 * w, "damped frequency {wd}");
        checked += 1;
    }
    assert_eq!(checked, 3);

    // `summary.json` reports the pair used and where it came from.
    let file = dir.path().join("ratio.toml");
    std::fs::write(
        &file,
        "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[motion]\nprofile = \
        \"spin-up\"\nomega_s = 1.0\nt_s = 1.0\n[damping]\nratio = 0.02\n[simulation]\nt_end = 0.1\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
        .args(["run", file.to_str().unwrap(), "--out", dir.path().to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("ratio/summary.json")).unwrap()).unwrap();
    let d = &summary["damping"];
    // The same pair to round-off (the two files' models differ in their motion, not their modes).
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(
        close(d["alpha_1_s"].as_f64().unwrap(), matched.rayleigh.alpha)
            && close(d["beta_s"].as_f64().unwrap(), matched.rayleigh.beta),
        "{d}"
    );
    assert_eq!(d["ratio"].as_f64(), Some(0.02));
    assert!(close(d["matched_at_rad_s"][0].as_f64().unwrap(), w1));
    assert_eq!(summary["initial_state"], "rest");
}

/// Writes a motion table next to a scenario and returns the scenario's path.
fn table_scenario(dir: &Path, name: &str, header: &str, rows: impl Iterator<Item = String>, scene: &str) -> PathBuf {
    let csv: Vec<String> = std::iter::once(header.to_owned()).chain(rows).collect();
    std::fs::write(dir.join(format!("{name}.csv")), csv.join("\n") + "\n").unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, format!("{scene}\n[motion]\nprofile = \"table\"\nfile = \"{name}.csv\"\n")).unwrap();
    path
}

const BEAM_10: &str = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[simulation]\nt_end = 30.0\ndt = \
    1.0e-3\nmodels = [\"full\"]";

/// The paper's spin-up law (eq. 30): omega and the angle at t.
fn spin_up(t: f64) -> (f64, f64) {
    let (w, ts, tau) = (6.0, 15.0, std::f64::consts::TAU);
    if t < ts {
        (
            w / ts * (t - ts / tau * (tau * t / ts).sin()),
            w / ts * (t * t / 2.0 + (ts / tau).powi(2) * ((tau * t / ts).cos() - 1.0)),
        )
    } else {
        (w, w * (ts / 2.0 + t - ts))
    }
}

/// A table of the paper's spin-up sampled every 0.05 s, by omega or by angle, reproduces the
/// analytic run to well within 0.1 % of the peak; one sampled every 0.5 s (500 steps per sample)
/// to 0.1 %; a table of hub positions reproduces `[motion.hub]`.
#[test]
fn tables_reproduce_the_analytic_motion() {
    let analytic =
        run_scenario(&spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "t_end = 30.0\ndt = 1.0e-3\nmodels = [\"full\"]"));
    let analytic = response(&analytic, Full);
    let dir = tempfile::tempdir().unwrap();
    let samples = |step: f64, until: f64| (0..=(until / step).round() as usize).map(move |k| k as f64 * step);
    let by_rate = table_scenario(
        dir.path(),
        "rate",
        "t,omega",
        samples(0.05, 30.0).map(|t| format!("{t},{:.17e}", spin_up(t).0)),
        BEAM_10,
    );
    let by_angle = table_scenario(
        dir.path(),
        "angle",
        "t,angle_deg",
        samples(0.05, 30.0).map(|t| format!("{t},{:.17e}", spin_up(t).1.to_degrees())),
        BEAM_10,
    );
    let mut errors = vec![];
    for file in [by_rate, by_angle, hard("coarse_table.toml")] {
        let result = run(&load(&file), &mut |_, _| {}).unwrap();
        errors.push(relative_difference(response(&result, Full), analytic));
    }
    // Measured: 3.7e-10 by omega (the spline's error in omega), 8.4e-6 by angle (omega' is the
    // spline's second derivative, one order less accurate), 7.6e-5 every 0.5 s.
    assert!(errors[0] < 1e-9 && errors[1] < 2e-5, "0.05 s tables: {errors:?} of the peak");
    assert!(errors[2] < 1.5e-4, "0.5 s table: {:.4} % of the peak", 100.0 * errors[2]);
    docs_say(&format!(
        "reproduces the analytic run to {:.0e} of the peak (by angle; {:.0e} by omega), every 0.5 s to {:.0e}",
        errors[1], errors[0], errors[2]
    ));

    // The hub ramp of [motion.hub] (velocity [3, -2] m/s in 5 s) as a table of positions.
    let ramp = flexbeam::model::motion::HubTranslation::Ramp { velocity: [3.0, -2.0], t_s: 5.0 };
    let hub_text = spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "t_end = 10.0\ndt = 1.0e-3\nmodels = [\"full\"]")
        .replace("t_s = 15.0\n", "t_s = 15.0\n[motion.hub]\nvelocity = [3.0, -2.0]\nt_s = 5.0\n");
    let analytic = run_scenario(&hub_text);
    let scene = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[simulation]\nt_end = 10.0\ndt = \
        1.0e-3\nmodels = [\"full\"]";
    let rows = samples(0.05, 10.0).map(|t| {
        let p = ramp.position(t);
        format!("{t},{:.17e},{:.17e},{:.17e}", spin_up(t).0, p[0], p[1])
    });
    let table = run(&load(&table_scenario(dir.path(), "hub", "t,omega,x,y", rows, scene)), &mut |_, _| {}).unwrap();
    let e = relative_difference(response(&table, Full), response(&analytic, Full));
    // Measured 1.1e-5: the hub acceleration is the positions' second derivative.
    assert!(e < 2.5e-5, "hub table: {:.4} % of the peak", 100.0 * e);
    docs_say(&format!("a table of hub positions reproduces `[motion.hub]` to {e:.0e}"));
}

/// A table sampled a hundred times finer than the step (every 1e-5 s, 200 001 rows) gives the
/// analytic run as well: the spline is built in O(n) and read by bisection.
#[test]
fn a_table_a_hundred_times_finer_than_the_step() {
    let dir = tempfile::tempdir().unwrap();
    let scene = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[simulation]\nt_end = 2.0\ndt = \
        1.0e-3\nmodels = [\"full\"]";
    let law = |t: f64| {
        let tau = std::f64::consts::TAU;
        3.0 / 2.0 * (t - 2.0 / tau * (tau * t / 2.0).sin())
    };
    let file = table_scenario(
        dir.path(),
        "fine",
        "t,omega",
        (0..=200_000).map(|k| k as f64 * 1e-5).map(|t| format!("{t},{:.17e}", law(t))),
        scene,
    );
    let table = run(&load(&file), &mut |_, _| {}).unwrap();
    let analytic = run_scenario(&(scene.to_owned() + "\n[motion]\nprofile = \"spin-up\"\nomega_s = 3.0\nt_s = 2.0\n"));
    let e = relative_difference(response(&table, Full), response(&analytic, Full));
    // Measured 2.6e-12: round-off.
    assert!(e < 1e-10, "a table every 1e-5 s: {e:e} of the peak");
    docs_say(&format!("to 8e-5 and {e:.0e} of the peak"));
}

/// A bang-bang slew table (the angular acceleration jumps at 0, 1 and 2 s) does not make the
/// spline ring: its omega stays within the table's range, is back at rest within 2 % of the peak
/// rate 0.2 s after the end of the slew, and the response is that of the same table sampled
/// ten times finer, to the difference the smoothing of the jumps makes.
#[test]
fn a_bang_bang_table_does_not_ring() {
    let s = load(&hard("bang_bang_table.toml"));
    let peak_rate = std::f64::consts::FRAC_PI_2; // a t at t = 1 s
    for k in 0..=5000 {
        let t = k as f64 * 1e-3;
        let w = s.motion.spin.rate(t);
        assert!(w > -0.02 * peak_rate && w < 1.02 * peak_rate, "omega({t}) = {w}");
        if t >= 2.2 {
            assert!(w.abs() < 0.02 * peak_rate, "omega({t}) = {w} after the slew");
        }
    }
    assert!((s.motion.spin.angle(5.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let dir = tempfile::tempdir().unwrap();
    let a = std::f64::consts::FRAC_PI_2;
    let theta = |t: f64| {
        if t <= 1.0 {
            a * t * t / 2.0
        } else if t <= 2.0 {
            a - a * (2.0 - t).powi(2) / 2.0
        } else {
            a
        }
    };
    let scene = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[simulation]\nt_end = 5.0\ndt = \
        1.0e-3\nmodels = [\"full\"]";
    let fine = table_scenario(
        dir.path(),
        "fine",
        "t,angle_deg",
        (0..=1000).map(|k| k as f64 * 5e-3).map(|t| format!("{t},{:.17e}", theta(t).to_degrees())),
        scene,
    );
    let coarse = run(&s, &mut |_, _| {}).unwrap();
    let fine = run(&load(&fine), &mut |_, _| {}).unwrap();
    assert_eq!(response(&coarse, Full).status, Status::Ok);
    let e = relative_difference(response(&coarse, Full), response(&fine, Full));
    // Measured 4.3e-4.
    assert!(e < 1e-3, "bang-bang: {:.3} % of the peak between the 0.05 s and 0.005 s tables", 100.0 * e);
    docs_say(&format!("sampled ten times finer to {:.2} % of the peak", 100.0 * e));
}

/// A hub starting to turn at a constant angular acceleration (a rate table linear in t) loads a
/// radial cantilever (at 30 deg, so that the load has both hub components), at rest, by the
/// Euler inertia `-m omega' x` along it and, at a tip mass M with rotary inertia I, by
/// `-M omega' L` and the moment `-I omega'`: the static start's tip deflection is
/// `-omega' (11 rho L^5 / 120 + M L^4 / 3 + I L^2 / 2) / EI` in the linear theory, which the
/// full model gives to round-off and the nonlinear one to its geometry's (v/L)^2.
#[test]
fn a_static_start_under_an_angular_acceleration_is_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let (l, omega_dot, mass, inertia): (f64, f64, f64, f64) = (5.0, 0.05, 1.0, 0.5);
    let scene = "[[beam]]\nlength = 5.0\nangle_deg = 30.0\nelements = 10\n[[mass]]\nat = \"beam1\"\nmass = \
        1.0\ninertia = 0.5\n\
                 [initial]\nstate = \"static\"\n[output]\nrecovery = \"linear\"\n[simulation]\nt_end = 0.01\ndt = \
                     1.0e-3\nmodels = [\"full\", \"nonlinear\"]";
    let file = table_scenario(
        dir.path(),
        "turning",
        "t,omega",
        (0..=20).map(|k| format!("{},{:e}", k as f64 * 0.1, omega_dot * k as f64 * 0.1)),
        scene,
    );
    let result = run(&load(&file), &mut |_, _| {}).unwrap();
    let expected = -omega_dot * (11.0 * RHO * l.powi(5) / 120.0 + mass * l.powi(4) / 3.0 + inertia * l * l / 2.0) / EI;
    for kind in [Full, Nonlinear] {
        let start = response(&result, kind).rows[0][0];
        // Measured: 1.9e-11 (full, linear recovery: the second-order one adds the (v/L)^2 of the
        // geometry) and 6.0e-8 (nonlinear; (v/L)^2 = 1.6e-7).
        let allowed = if kind == Full { 1e-9 } else { 1e-6 };
        assert!(
            (start - expected).abs() < allowed * expected.abs(),
            "{kind}: the tip starts at {start} m, the closed form is {expected} m"
        );
    }
}

/// In the hub frame a hub accelerating at `a` loads the structure as gravity `-a` does: from the
/// static start, a beam at 30 deg with a tip mass, on a hub accelerating at (3, 9.81) m/s^2, sags
/// and stays as the same beam under gravity (-3, -9.81) m/s^2, in every model; the nonlinear
/// model, in the inertial frame, carries its clamp along the hub's parabola instead.
#[test]
fn a_hub_accelerating_upwards_is_gravity_downwards() {
    let scene = |load: &str| {
        format!(
            "[[beam]]\nlength = 5.0\nangle_deg = 30.0\nelements = 10\n[[mass]]\nat = \"beam1\"\nmass = 0.5\ninertia \
            = 0.1\n\
             {load}\n[initial]\nstate = \"static\"\n\
             [simulation]\nt_end = 0.5\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\n"
        )
    };
    let weight = run_scenario(&scene("[motion]\nprofile = \"none\"\n[environment]\ngravity = [-3.0, -9.81]\n"));
    let pushed = run_scenario(&scene("[motion]\nprofile = \"none\"\n[motion.hub]\nacceleration = [3.0, 9.81]\n"));
    for kind in [Full, Reduced, Nonlinear] {
        let (a, b) = (response(&weight, kind), response(&pushed, kind));
        let sag = peak(a, 0);
        assert!(sag > 0.04, "{kind}: sags by {sag} m");
        let d = max_lateral_difference(a, b)[0];
        // Measured: 0 in the linear models (the same load term), 2.1e-12 of the sag in the
        // nonlinear one (round-off of the clamp's 1.3 m in the inertial frame).
        assert!(d < 1e-9 * sag, "{kind}: {d:e} m apart");
        // And the start is each model's equilibrium: the pushed run stays there (a load term
        // wrong alike in both would pass the comparison).
        let drift = drift_from_start(b);
        // Measured: 1.5e-11 of the sag at most (the full model).
        assert!(drift < 1e-9 * sag, "{kind}: drifts by {drift:e} m from its static start");
    }
}

/// A radial beam spinning at a constant rate, from its static start, stays straight however it
/// is damped: the damping acts on the velocity relative to the hub frame, which is zero there,
/// for the beam's particles and for a tip mass's translation and its rotation.
#[test]
fn damping_leaves_a_steady_spin_alone() {
    let text = "[[beam]]\nlength = 5.0\nangle_deg = 0.0\nelements = 10\n[[mass]]\nat = \"beam1\"\nmass = \
        2.0\ninertia = 0.5\n\
                [motion]\nprofile = \"constant\"\nomega_s = 3.0\n[initial]\nstate = \"static\"\n[damping]\nalpha = \
                    0.2\nbeta = 1.0e-3\n\
                [simulation]\nt_end = 2.0\ndt = 1.0e-3\nmodels = [\"full\", \"nonlinear\"]\n";
    let result = run_scenario(text);
    for kind in [Full, Nonlinear] {
        let r = response(&result, kind);
        let bent = peak(r, 0);
        // The full model: round-off (measured 1.5e-18 m). The nonlinear model turns the beam in
        // the inertial frame with the trapezoidal rule's phase error, of order (omega dt)^2 =
        // 9e-6 rad, which the clamp holds back: measured 1.2e-6 m, a fourth of it at half the
        // step. A mass-proportional damping on the inertial velocity of the mass's rotation
        // (planted) bends it by 1.0e-3 m.
        let allowed = if kind == Full { 1e-12 } else { 1e-5 };
        assert!(bent < allowed, "{kind}: the tip moves sideways by {bent:e} m");
    }
}

/// At 10 rad/s, above the first frequency (3.8 rad/s), the nonlinear static start still finds
/// the model's own steady deflection, and the run stays there. Newton's tangent holds the
/// centrifugal term `-omega^2 M`; with `+omega^2 M` the first mode's error would shrink by only
/// about `2 omega^2 / (omega_1^2 + 2.2 omega^2)` = 0.86 an iteration and the start would fail.
#[test]
fn a_static_start_at_a_fast_spin_finds_the_steady_deflection() {
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[[beam]]\nlength = 1.0\nangle_deg = \
        -90.0\nelements = 2\n\
                [motion]\nprofile = \"constant\"\nomega_s = 10.0\n[initial]\nstate = \"static\"\n\
                [simulation]\nt_end = 0.5\ndt = 1.0e-3\nmodels = [\"nonlinear\"]\n";
    let expected = flexbeam::study::compare::steady_spin_study(&scenario(text), 10.0).unwrap()[0].values[0];
    let result = run_scenario(text);
    let r = response(&result, Nonlinear);
    let (start, drift) = (r.rows[0][0], drift_from_start(r));
    // The joint's sideways deflection, 0.18 m, is the linear stiffened one to 5.8e-3 (4.2e-4 at
    // 4 rad/s, 2.2e-3 at 7): the geometric nonlinearity of the larger deflection, not the mesh
    // (20 and 40 elements give the same to 1e-6 in either model).
    assert!(
        (start - expected).abs() < 1e-2 * expected.abs(),
        "the static start's joint deflection {start} m, the linear stiffened {expected} m"
    );
    // In the inertial frame the trapezoidal rule turns the structure with a phase error of order
    // (omega dt)^2 = 1e-4, which the clamp holds back (the test above): measured 1.0e-3 of the
    // deflection.
    assert!(drift < 2e-3 * start.abs(), "drifts by {drift:e} m from a static start");
}

/// Just below the Greenhill load `g_cr = 7.8373 EI / (m L^3)` a standing beam stays up; just
/// above, the linear models report the instability and its cause; `modes` finds g_cr and
/// `static` says which equilibrium is unstable.
#[test]
fn a_standing_beam_buckles_under_its_weight_at_the_greenhill_load() {
    let g_cr = 7.8373 * EI / (RHO * 1000.0);
    let below = run(&load(&hard("standing_below_greenhill.toml")), &mut |_, _| {}).unwrap();
    for r in &below.responses {
        assert_eq!(r.status, Status::Ok, "{}", r.model);
        assert!(peak(r, 0) < 0.2, "{}: {} m", r.model, peak(r, 0));
    }
    let above = run(&load(&hard("standing_above_greenhill.toml")), &mut |_, _| {}).unwrap();
    for r in &above.responses {
        let Status::Diverged { cause, .. } = &r.status else {
            panic!("{} stayed bounded above the Greenhill load", r.model)
        };
        assert!(cause.contains("not positive definite") && cause.contains("gravity"), "{cause}");
    }
    let dir = tempfile::tempdir().unwrap();
    for (file, stable) in [("standing_below_greenhill.toml", true), ("standing_above_greenhill.toml", false)] {
        let path = hard(file);
        let out = dir.path().to_str().unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
            .args(["modes", path.to_str().unwrap(), "--count", "1", "--out", out])
            .output()
            .unwrap();
        let md = String::from_utf8_lossy(&o.stdout).into_owned();
        let stated = stated_critical_acceleration(&md);
        assert!((stated - g_cr).abs() < 1e-3 * g_cr, "critical gravity {stated} vs {g_cr}");
        docs_say(&format!("`modes` finds {stated:.3}"));
        let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
            .args(["static", path.to_str().unwrap(), "--out", out])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0));
        let name = file.trim_end_matches(".toml");
        let csv = std::fs::read_to_string(dir.path().join(name).join("static.csv")).unwrap();
        let row = csv.lines().find(|l| l.starts_with("stiffened,")).unwrap();
        assert_eq!(row.split(',').nth(3).unwrap(), stable.to_string(), "{file}: {row}");
    }
}

/// Damping of one and three times critical in the first mode: `modes` gives those ratios, and the
/// lag of the spin-up creeps back to zero without swinging through it.
#[test]
fn critical_and_overcritical_damping_creep_back() {
    for (file, zeta) in [("critical_damping.toml", 1.0), ("overcritical_damping.toml", 3.0)] {
        let s = load(&hard(file));
        let result = run(&s, &mut |_, _| {}).unwrap();
        for r in &result.responses {
            assert_eq!(r.status, Status::Ok, "{file}: {}", r.model);
            let v: Vec<f64> = r.lateral(0).collect();
            let p = peak(r, 0);
            let overshoot = v.iter().map(|x| x.max(0.0)).fold(0.0, f64::max);
            assert!(overshoot < 0.01 * p, "{file}, {}: swings through zero by {overshoot} of a peak {p}", r.model);
        }
        let full = FullModel::build(&s).unwrap();
        let alpha = full.damping.as_ref().unwrap().rayleigh.alpha;
        let spectrum = flexbeam::analysis::vibration::spectrum(&full.system, 0.0, [0.0, 0.0], 3).unwrap();
        let first = spectrum.damping_ratios[0].unwrap();
        assert!((first - zeta).abs() < 1e-3 * zeta, "{file}: first-mode ratio {first}");
        if zeta > 1.0 {
            assert_eq!(spectrum.with_coriolis[0], 0.0, "an overdamped mode does not oscillate");
            // It decays as its slower root, -w_1 (zeta - sqrt(zeta^2 - 1)).
            let slower = -cantilever_frequency(0) * (zeta - (zeta * zeta - 1.0).sqrt());
            assert!(
                (spectrum.growth_rates[0] - slower).abs() < 1e-3 * slower.abs(),
                "{file}: mode 1 decays at {} vs {slower}",
                spectrum.growth_rates[0]
            );
        }
        // Modes 2 and 3 are underdamped, each listed once: mass-proportional damping keeps the
        // modes apart, zeta_i = alpha / (2 w_i) at the clamped beam's w_i = (beta_i L)^2
        // sqrt(EI / (m L^4)), ringing at w_i sqrt(1 - zeta_i^2) (20 elements: w_2, w_3 within 1e-5).
        assert_eq!(spectrum.with_coriolis.len(), 3, "{file}: {spectrum:?}");
        for i in [1, 2] {
            let w = cantilever_frequency(i);
            let expected = alpha / (2.0 * w);
            let ratio = spectrum.damping_ratios[i].unwrap();
            assert!((ratio - expected).abs() < 1e-3 * expected, "{file}: mode {} ratio {ratio} vs {expected}", i + 1);
            let damped = w * (1.0 - expected * expected).sqrt();
            assert!(
                (spectrum.with_coriolis[i] - damped).abs() < 1e-3 * damped,
                "{file}: mode {} rings at {} vs {damped}",
                i + 1,
                spectrum.with_coriolis[i]
            );
            // Its pair -zeta w +- i w sqrt(1 - zeta^2) decays at alpha / 2.
            assert!(
                (spectrum.growth_rates[i] + alpha / 2.0).abs() < 1e-6 * alpha,
                "{file}: mode {} decays at {}",
                i + 1,
                spectrum.growth_rates[i]
            );
        }
    }
}

/// With damping the nonlinear model and the linear ones agree at small deflections as closely as
/// without: the paper's spin-up to 6 rad/s, undamped and with 2 % damping.
#[test]
fn the_damped_nonlinear_model_agrees_with_the_linear_ones() {
    let base = spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "t_end = 30.0\ndt = 1.0e-3\nmodels = [\"full\", \"nonlinear\"]");
    let undamped = run_scenario(&base);
    let damped = run_scenario(&format!("{base}\n[damping]\nratio = 0.02\n"));
    let e0 = relative_difference(response(&undamped, Full), response(&undamped, Nonlinear));
    let e1 = relative_difference(response(&damped, Full), response(&damped, Nonlinear));
    // Measured: 1.013e-3 undamped, 1.002e-3 damped.
    assert!(e1 < 1.2 * e0 && e0 < 2e-3, "damped {e1:e} vs undamped {e0:e}");
    // And damping does something: the late oscillation about the steady deflection shrinks.
    let late = |r: &flexbeam::analysis::simulation::Response| {
        let v: Vec<f64> = r.lateral(0).skip(2000).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max)
    };
    for kind in [Full, Nonlinear] {
        assert!(late(response(&damped, kind)) < 0.5 * late(response(&undamped, kind)), "{kind}: damping did not damp");
    }
}

/// The shipped robot-arm slew under gravity: every model runs, the nonlinear one agrees with the
/// linear ones, and the link ends at rest upright, its weight compressing it.
#[test]
fn the_robot_arm_slews_and_settles_upright() {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/robot_arm_slew.toml");
    let result = run(&load(&path), &mut |_, _| {}).unwrap();
    let full = response(&result, Full);
    for r in &result.responses {
        assert_eq!(r.status, Status::Ok, "{}", r.model);
    }
    let e = relative_difference(response(&result, Nonlinear), full);
    let r = relative_difference(response(&result, Reduced), full);
    // Measured: 1.4e-3 and 3.8e-9 (3 modes with static corrections for gravity's two directions
    // and the spin terms).
    assert!(e < 3e-3 && r < 1e-8, "nonlinear {e:e}, reduced {r:e} of the peak");
    docs_say(&format!("the nonlinear model within {:.2} % of the full one's peak", 100.0 * e));
    let p = peak(full, 0);
    docs_say(&format!("lags by {p:.2} m as the slew accelerates it"));
    docs_say(&format!("starts at its static sag ({:.3} m)", full.rows[0][0]));
    // Upright at the end the weight is axial: the link rings down about v = 0 (2 % damping at
    // w1 = 9.9 rad/s: a factor e^-0.2 per second), no sag left.
    let window: Vec<f64> = full.times.iter().zip(full.lateral(0)).filter(|(t, _)| **t >= 5.0).map(|(_, v)| v).collect();
    let middle =
        (window.iter().fold(f64::MIN, |m, v| m.max(*v)) + window.iter().fold(f64::MAX, |m, v| m.min(*v))) / 2.0;
    // Horizontal, the link and payload sag by m g L^4 / (8 EI) + P L^3 / (3 EI) = 0.124 m.
    let sag = RHO * 9.81 * 5.0_f64.powi(4) / (8.0 * EI) + 2.0 * 9.81 * 125.0 / (3.0 * EI);
    assert!(middle.abs() < 0.05 * sag, "upright, the link swings about {middle} m, not 0");
    let amplitude = |t0: f64, t1: f64| {
        full.times
            .iter()
            .zip(full.lateral(0))
            .filter(|(t, _)| **t >= t0 && **t <= t1)
            .map(|(_, v)| v.abs())
            .fold(0.0, f64::max)
    };
    let decay = amplitude(5.0, 6.0) / amplitude(3.0, 4.0);
    assert!(decay < (-0.02 * 9.0 * 1.5_f64).exp(), "amplitude ratio over 2 s: {decay}");
}

/// The abrupt start with 1 % damping: `compare accuracy` measures the models, not phase drift.
/// Undamped, the stiffened linear model is 34 % of the peak off the nonlinear reference (README);
/// damped, 9.1 %, and the 20-element nonlinear model 0.008 %, far below every linear model.
#[test]
fn a_damped_abrupt_start_measures_the_models() {
    let out = tempfile::tempdir().unwrap();
    let path = PathBuf::from(crate::common::REPO).join("scenarios/abrupt_start_damped.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
        .args(["compare", "accuracy", path.to_str().unwrap(), "--out", out.path().to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let mut reader = csv::Reader::from_path(out.path().join("abrupt_start_damped/accuracy.csv")).unwrap();
    let headers = reader.headers().unwrap().clone();
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let error = |label: &str| -> f64 {
        let row = rows
            .iter()
            .find(|r| &r[headers.iter().position(|h| h == "label").unwrap()] == label)
            .unwrap_or_else(|| panic!("no row {label}"));
        row[headers.iter().position(|h| h == "rel_error").unwrap()].parse().unwrap()
    };
    let linear = error("full, stiffened, dt = 1e-3");
    let nonlinear = error("nonlinear, 20 el, dt = 1e-3");
    assert!((linear - 0.091).abs() < 0.005, "linear stiffened: {:.2} % of the peak", 100.0 * linear);
    assert!(nonlinear < 1e-3, "nonlinear 20 el: {:.3} % of the peak", 100.0 * nonlinear);
    docs_say(&format!(
        "the linear stiffened model is {:.1} % of the peak off, the 20-element nonlinear model {:.3} %",
        100.0 * linear,
        100.0 * nonlinear
    ));
    assert_docs_block_is(
        "accuracy-damped",
        &std::fs::read_to_string(out.path().join("abrupt_start_damped/accuracy.md")).unwrap(),
    );
}

/// Gravity stiffens a hanging beam and softens a standing one: with Southwell's relation the first
/// frequency follows `w^2 = w0^2 (1 -+ g / g_cr)` (as the Greenhill cases show near g_cr: 0.98 g_cr
/// leaves 2.0 % of w0^2). Checked at 1 g, to 1 % of the change.
#[test]
fn gravity_stiffens_a_hanging_beam_and_softens_a_standing_one() {
    let g_cr = 7.8373 * EI / (RHO * 1000.0);
    let first = |angle: f64, g: f64| {
        let s = scenario(&format!(
            "[[beam]]\nlength = 10.0\nangle_deg = {angle:?}\nelements = 20\n[motion]\nprofile \
            = \"none\"\n[environment]\ngravity = [0.0, {g:?}]\n"
        ));
        flexbeam::study::compare::campbell(&s, &[0.0], 1).unwrap().stiffened[0].without_coriolis[0]
    };
    let w0 = first(90.0, 0.0);
    for (angle, sign) in [(-90.0, 1.0), (90.0, -1.0)] {
        let w = first(angle, -9.81);
        let change = (w / w0).powi(2) - 1.0;
        let southwell = sign * 9.81 / g_cr;
        assert!(
            (change - southwell).abs() < 0.01 * southwell.abs(),
            "angle {angle}: w^2/w0^2 - 1 = {change}, Southwell {southwell}"
        );
    }
}

/// A table that starts at 30 deg and stays there is the structure mounted at 30 deg: under
/// gravity (with a sideways part, so that both of its inertial components are turned into the
/// hub frame), from its static sag, every model gives the same deflection in the beam's axes (the
/// nonlinear model works in the hub frame at t = 0, whatever the angle then).
#[test]
fn a_table_starting_at_an_angle_is_that_mounting() {
    let dir = tempfile::tempdir().unwrap();
    let scene = "[[beam]]\nlength = 5.0\nangle_deg = 0.0\nelements = 10\n[environment]\ngravity = [4.0, \
        -9.81]\n[initial]\nstate = \"static\"\n\
                 [simulation]\nt_end = 0.5\ndt = 1.0e-3\nmodels = [\"full\", \"nonlinear\"]";
    let table =
        table_scenario(dir.path(), "held", "t,angle_deg", (0..=5).map(|k| format!("{},30", k as f64 * 0.1)), scene);
    let held = run(&load(&table), &mut |_, _| {}).unwrap();
    let mounted = run_scenario(
        &scene
            .replace("angle_deg = 0.0", "angle_deg = 30.0")
            .replace("[environment]", "[motion]\nprofile = \"none\"\n[environment]"),
    );
    for kind in [Full, Nonlinear] {
        let (a, b) = (response(&held, kind), response(&mounted, kind));
        let sag = b.rows[0][0];
        assert!(sag < -0.05, "{kind}: sag {sag}");
        let e = max_lateral_difference(a, b)[0];
        assert!(e < 1e-9 * sag.abs(), "{kind}: {e:e} m apart");
    }
}

/// `export` writes the damping matrix of a damped scenario: `alpha M + beta K`, entry by entry.
#[test]
fn export_writes_the_damping_matrix() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("d.toml");
    std::fs::write(
        &file,
        "[[beam]]\nlength = 2.0\nangle_deg = 0.0\nelements = 3\n[motion]\nprofile = \
        \"none\"\n[damping]\nalpha = 0.3\nbeta = 2.0e-3\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
        .args(["export", file.to_str().unwrap(), "--out", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("d/matrices.json")).unwrap()).unwrap();
    let dense = |m: &serde_json::Value| {
        let n = m["rows"].as_u64().unwrap() as usize;
        let mut a = vec![vec![0.0; n]; n];
        for k in 0..m["v"].as_array().unwrap().len() {
            a[m["i"][k].as_u64().unwrap() as usize][m["j"][k].as_u64().unwrap() as usize] = m["v"][k].as_f64().unwrap();
        }
        a
    };
    let (c, m, k) = (dense(&json["damping"]), dense(&json["mass"]), dense(&json["stiffness"]));
    for i in 0..c.len() {
        for j in 0..c.len() {
            let expected = 0.3 * m[i][j] + 2e-3 * k[i][j];
            assert!(
                (c[i][j] - expected).abs() <= 1e-12 * expected.abs().max(1.0),
                "C[{i}][{j}] = {} vs {expected}",
                c[i][j]
            );
        }
    }
}
