//! The hard cases of `scenarios/hard/`: where simulators break. Each test states what must hold.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::Command;

use flexbeam::analysis::simulation::{max_lateral_difference, run, FullModel, ReducedModel, Response, Status};
use flexbeam::model::scenario::ModelKind::{Full, Reduced};
use flexbeam::model::scenario::Scenario;
use flexbeam::time::linear::integrate;
use flexbeam::time::scheme::{TimeGrid, TimeScheme};

use crate::common::*;

fn hard(name: &str) -> PathBuf {
    PathBuf::from(crate::common::REPO).join("scenarios/hard").join(name)
}

fn load(name: &str) -> Scenario {
    Scenario::from_file(&hard(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn run_hard(name: &str) -> flexbeam::analysis::simulation::RunResult {
    run(&load(name), &mut |_, _| {}).expect("runs")
}

#[test]
fn fast_spins_stay_bounded_and_the_reduced_model_keeps_up() {
    // Measured with 3 modes: 0.48 % at 10 rad/s (0.06 % at 6), 2.0 % at 20 rad/s, where the
    // stiffened shapes depart from the non-rotating modes; the summary reports it (checked in
    // the CLI tests), and 6 modes + static corrections bring it back to 0.045 %. The checks pin
    // the measured values to 10 % (README quotes them).
    for (file, omega, measured) in [("fast_spin_10.toml", 10.0, 4.78e-3), ("fast_spin_20.toml", 20.0, 2.04e-2)] {
        let result = run_hard(file);
        let (full, reduced) = (response(&result, Full), response(&result, Reduced));
        assert_eq!(full.status, Status::Ok, "{file}");
        assert_eq!(reduced.status, Status::Ok, "{file}");
        // Bounded: well below the beam's length, and settled after the spin-up (the late
        // oscillation is a small fraction of the peak).
        let p = peak(full, 0);
        assert!(p < 2.0, "{file}: peak {p} m at {omega} rad/s");
        let late = full.lateral(0).skip(2500).fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(late < 0.05 * p, "{file}: late amplitude {late} m");
        let rel = max_lateral_difference(reduced, full)[0] / p;
        assert!(
            (rel - measured).abs() < 0.1 * measured,
            "{file}: reduced vs full {:.3} % of the peak, measured {:.3} %",
            100.0 * rel,
            100.0 * measured
        );
        docs_say(&format!("{:.2} % at {omega} rad/s with 3 modes", 100.0 * rel));
    }
    let richer = load("fast_spin_20.toml").with_basis(6, true);
    let result = run(&richer, &mut |_, _| {}).unwrap();
    let (full, reduced) = (response(&result, Full), response(&result, Reduced));
    let rel = max_lateral_difference(reduced, full)[0] / peak(full, 0);
    assert!(rel < 9e-4, "20 rad/s, 6 modes + corrections: {:.3} % (measured 0.045 %)", 100.0 * rel);
    docs_say(&format!("{:.3} % with 6 modes + corrections", 100.0 * rel));
    // At 10 rad/s the linear stiffened model still follows the nonlinear reference (Exudyn).
    let result = run_hard("fast_spin_10.toml");
    let reference = reference("spinup_10m_omega10.csv");
    let tip = &reference["tip_v"];
    let p = tip.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let e = max_abs_diff(response(&result, Full).lateral(0), tip) / p;
    assert!(e < 1.1e-3, "10 rad/s against the nonlinear reference: {:.3} % of the peak (measured 0.055 %)", 100.0 * e);
    docs_say(&format!("{:.3} % at 10 rad/s", 100.0 * e));
}

#[test]
fn abrupt_start_runs_and_says_the_deflection_is_beyond_linear_theory() {
    let result = run_hard("abrupt_start.toml");
    for kind in [Full, Reduced] {
        let r = response(&result, kind);
        assert_eq!(r.status, Status::Ok);
        assert!(r.rows.iter().flatten().all(|x| x.is_finite()));
        // Spinning up to 3 rad/s in 0.5 s is nearly impulsive: the linear model swings the tip by
        // about 70 % of the beam's length, which it must not present as trustworthy.
        assert!(r.warnings.iter().any(|w| w.contains("beyond small-deflection theory")), "{:?}", r.warnings);
        if kind == Full {
            docs_say(&format!("warns that the deflection ({:.0} % of the length)", 100.0 * peak(r, 0) / 10.0));
        }
    }
}

#[test]
fn fine_mesh_of_400_elements_is_stable_at_dt_1e_3() {
    let fine = run_hard("fine_mesh_400.toml");
    let f = response(&fine, Full);
    assert_eq!(f.status, Status::Ok);
    // Axial frequencies above 1e5 rad/s (omega dt = 100): the implicit scheme stays bounded and
    // agrees with the 20-element model to the mesh error (h^4: measured 5e-7 of the peak since
    // fine meshes take their steps in increments; 1.9e-6 in displacement form, whose round-off
    // moved the fine model by some 1e-6 of the peak).
    let coarse = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "models = [\"full\"]"));
    let c = response(&coarse, Full);
    let rel = max_lateral_difference(f, c)[0] / peak(c, 0);
    assert!(rel < 1e-6, "400 vs 20 elements: {rel:e} of the peak");
    docs_say(&format!("within {rel:.0e} of the peak of the 20-element model"));
}

/// A finer mesh is never further from the answer: the 10 m spin-up's first 5 s at dt 1e-3, from
/// 10 to 2000 elements, against 320 elements at the same step (so that only the mesh differs).
/// Measured: 1.1e-7, 9.8e-9, 3.0e-9, 2.1e-10 and 1.3e-9 of the peak at 10, 20, 80, 500 and 2000
/// elements; before the fine meshes took their steps in increments, 2000 elements were 6e-3 off
/// (the displacement form's round-off, `eps |S| |q|` per step read as an acceleration).
#[test]
fn refining_the_mesh_never_moves_away_from_the_converged_answer() {
    let spin_up = |elements: usize| {
        run_scenario(&spin_up_toml(&[(10.0, 0.0, elements)], 6.0, "models = [\"full\"]\nt_end = 5.0"))
    };
    let converged = spin_up(320);
    let reference = response(&converged, Full);
    let errors: Vec<(usize, f64)> = [10, 20, 80, 500, 2000]
        .into_iter()
        .map(|n| (n, max_lateral_difference(response(&spin_up(n), Full), reference)[0] / peak(reference, 0)))
        .collect();
    // Non-increasing, to the round-off floor of the finest meshes (a few 1e-9 of the peak).
    for pair in errors.windows(2) {
        assert!(
            pair[1].1 <= pair[0].1 + 3e-9,
            "{} elements {:.2e} of the peak, {} elements {:.2e}: {errors:?}",
            pair[0].0,
            pair[0].1,
            pair[1].0,
            pair[1].1
        );
    }
    assert!(errors[0].1 > 3e-8 && errors[4].1 < 1e-8, "{errors:?}");
}

/// E = 1/2 q'^T M q' + 1/2 q^T K_eff q - q^T f for the time-invariant system after the spin-up.
fn energy(system: &flexbeam::fe::assembly::LinearSystem, omega: f64, q: &[f64], v: &[f64]) -> (f64, f64) {
    let mut k_eff = system.stiffness.clone();
    system.effective_stiffness(&flexbeam::model::motion::PerTerm([0.0, 0.0, 0.0, omega * omega]), &mut k_eff);
    let kinetic = 0.5 * system.mass.bilinear(v, v);
    let strain = 0.5 * k_eff.bilinear(q, q);
    let work: f64 = q
        .iter()
        .zip(&system.loads[flexbeam::model::motion::LoadTerm::SpinSquared])
        .map(|(a, b)| a * b * omega * omega)
        .sum();
    (kinetic + strain - work, kinetic + strain.abs() + work.abs())
}

#[test]
fn long_run_conserves_energy_to_round_off() {
    // 1000 s of steady spin after the spin-up: gyroscopic forces do no work, so E is conserved
    // by the exact solution, and by the average-acceleration scheme (a Cayley transform of the
    // linear system preserves its quadratic invariant) up to round-off.
    let s = load("long_run.toml");
    let full = FullModel::build(&s).unwrap();
    let reduced = ReducedModel::build(&s, &full).unwrap();
    let t_s = 15.0;
    for (name, system) in [("full", &full.system), ("reduced", &reduced.system)] {
        let grid = TimeGrid { dt: s.simulation.dt, steps: s.simulation.steps, sample_every: s.output.sample_every };
        let (mut e0, mut scale, mut drift) = (None, 0.0_f64, 0.0_f64);
        integrate(system, &s.motion, grid, TimeScheme::AVERAGE_ACCELERATION, |sample| {
            if sample.t >= t_s {
                let (e, magnitude) = energy(system, 6.0, sample.q, sample.v);
                let reference = *e0.get_or_insert(e);
                scale = scale.max(magnitude);
                drift = drift.max((e - reference).abs());
            }
            ControlFlow::Continue(())
        })
        .unwrap();
        let relative = drift / scale;
        // A million steps of round-off: measured 2e-14 (full) and 7e-11 (reduced; the
        // displacement form's a = (q_{n+1} - q*) / (beta dt^2) loses the digits of q that the
        // slow modal coordinates do not move in a step).
        assert!(relative < 1e-9, "{name}: relative energy drift {relative:e} over 1000 s");
    }
}

#[test]
fn buckling_under_the_hubs_acceleration() {
    // Below the critical acceleration (91.4 m/s^2 = 7.837 EI / (rho L^3)) the response stays
    // small; above it the stiffened linear model grows and is reported as unstable.
    let below = run_hard("buckling_80.toml");
    let r = response(&below, Full);
    assert_eq!(r.status, Status::Ok);
    assert!(peak(r, 0) < 0.1, "bounded below the critical acceleration: {} m", peak(r, 0));
    let above = run_hard("buckling_100.toml");
    for kind in [Full, Reduced] {
        let Status::Diverged { cause, .. } = &response(&above, kind).status else {
            panic!("{kind} above critical did not diverge")
        };
        assert!(cause.contains("not positive definite"), "{cause}");
    }
}

#[test]
fn modes_find_the_critical_hub_acceleration() {
    let dir = tempfile::tempdir().unwrap();
    let critical = 7.837 * 14000.0 / (1.2 * 1000.0);
    let mut lowest = vec![];
    for factor in [0.99, 1.01] {
        let text = std::fs::read_to_string(hard("buckling_80.toml"))
            .unwrap()
            .replace("[80.0, 0.01]", &format!("[{:?}, 0.0]", factor * critical));
        let file = dir.path().join(format!("b{factor}.toml"));
        std::fs::write(&file, text).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
            .args(["modes", file.to_str().unwrap(), "--count", "1", "--out", dir.path().to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let md = String::from_utf8_lossy(&o.stdout).into_owned();
        let stated = stated_critical_acceleration(&md);
        assert!((stated - critical).abs() < 0.01 * critical, "critical acceleration {stated} vs {critical}");
        let csv = std::fs::read_to_string(dir.path().join(format!("b{factor}/modes.csv"))).unwrap();
        let row = csv.lines().find(|l| l.contains(",stiffened,1,")).unwrap();
        lowest.push(row.split(',').nth(3).unwrap().parse::<f64>().unwrap());
    }
    // The lowest (signed) frequency passes through zero between 0.99 and 1.01 of the critical load.
    assert!(lowest[0] > 0.0 && lowest[1] < 0.0, "lowest frequencies {lowest:?}");
}

#[test]
fn awkward_geometries_run_or_are_refused_clearly() {
    let out = tempfile::tempdir().unwrap();
    for (file, expected) in [
        ("short_beam_in_chain.toml", 0),
        // Buckles under its own centrifugal compression at 13.1 s: a divergence, exit 3.
        ("fold_back.toml", 3),
        ("zigzag_50.toml", 0),
        ("mixed_lengths.toml", 2),
        ("size_2000.toml", 0),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
            .args(["run", hard(file).to_str().unwrap(), "--out", out.path().to_str().unwrap(), "-q"])
            .output()
            .unwrap();
        let code = o.status.code().unwrap_or(-1);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(code, expected, "{file}: exit status, stderr: {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
        if code == 2 {
            assert!(err.contains("ill-conditioned") && err.contains("beam[1].elements"), "{file}: {err}");
            continue;
        }
        let name = file.trim_end_matches(".toml");
        for csv in ["full.csv", "reduced.csv"] {
            let text = std::fs::read_to_string(out.path().join(name).join(csv)).unwrap();
            assert!(text.lines().count() > 1 && !text.contains("NaN") && !text.contains("inf"), "{file} {csv}");
        }
        if code == 3 {
            let summary = std::fs::read_to_string(out.path().join(name).join("summary.json")).unwrap();
            assert!(summary.contains("\"cause\""), "{file}: a divergence comes with its cause");
        }
    }
    // The mixed mesh runs once beam 1 is refined as the refusal says.
    let text =
        std::fs::read_to_string(hard("mixed_lengths.toml")).unwrap().replacen("elements = 1\n", "elements = 10\n", 1);
    let result = run_scenario(&text);
    assert!(result.responses.iter().all(|r| r.status == Status::Ok && r.rows.iter().flatten().all(|x| x.is_finite())));
}

#[test]
fn reduced_model_with_every_mode_is_the_full_model() {
    // A complete modal basis is a change of coordinates, and Newmark's scheme is invariant under
    // it: the responses agree to round-off (1e-9 of the peak allows for the conditioning of the
    // stiffest axial modes).
    let text = spin_up_toml(&[(10.0, 0.0, 6), (1.0, -90.0, 2)], 6.0, "modes = 24\nt_end = 10.0");
    let result = run_scenario(&text);
    let (full, reduced) = (response(&result, Full), response(&result, Reduced));
    for k in 0..2 {
        let d = max_lateral_difference(reduced, full)[k];
        assert!(d < 1e-9 * peak(full, k), "point {k}: {d:e} m");
    }
}

/// The lowest non-rotating frequencies of the cantilever with tip mass `mu rho L` and rotary
/// inertia `j rho L^3` against the frequency equation ([`tip_mass_roots`]), rad/s.
fn assert_tip_mass_frequencies(name: &str, mu: f64, j: f64) {
    let full = FullModel::build(&load(name)).unwrap();
    let ours = flexbeam::analysis::vibration::spectrum(&full.system, 0.0, [0.0, 0.0], 2).unwrap().without_coriolis;
    let scale = (7.0e10 * 2.0e-7 / (1.2 * 1e4_f64)).sqrt();
    for (n, root) in tip_mass_roots(mu, j, 2).into_iter().enumerate() {
        let exact = root * root * scale;
        // 20 Hermite elements: well below 1e-5 (h^4, as in structures.rs at 40 elements).
        assert!((ours[n] - exact).abs() < 1e-5 * exact, "{name}, mode {}: {} vs {exact} rad/s", n + 1, ours[n]);
    }
}

/// A payload of 100 beam masses swings the boom's end by 87 % of its length during the slew: the
/// linear models run stably and say they are qualitative there; the nonlinear model runs too.
/// The structure is the frequency equation's (0.187 rad/s: the boom barely holds the payload).
#[test]
fn a_payload_of_a_hundred_beam_masses_runs_and_is_flagged() {
    assert_tip_mass_frequencies("tip_mass_100.toml", 100.0, 100.0 / 1200.0);
    let result = run_hard("tip_mass_100.toml");
    for kind in [Full, Reduced, flexbeam::model::scenario::ModelKind::Nonlinear] {
        let r = response(&result, kind);
        assert_eq!(r.status, Status::Ok, "{kind}");
        assert!(peak(r, 0) > 5.0 && peak(r, 0) < 10.0, "{kind}: peak {} m", peak(r, 0));
        if kind != flexbeam::model::scenario::ModelKind::Nonlinear {
            assert!(
                r.warnings.iter().any(|w| w.contains("beyond small-deflection theory")),
                "{kind}: {:?}",
                r.warnings
            );
        }
    }
}

/// A flywheel alone (rotary inertia 50 kg m^2, no mass) at the tip: the frequencies are the
/// frequency equation's, and it carries its inertia through the spin-up in the nonlinear model
/// as in the linear one: measured 0.044 % of the peak apart (the linearisation: the nonlinear
/// model's own mesh error at 20 elements is 0.001 % for the bare beam); bound 0.09 %.
/// Without the flywheel the peak would be 0.574 m, 18 % less.
#[test]
fn a_rotary_inertia_alone_is_carried_by_every_model() {
    assert_tip_mass_frequencies("rotary_inertia_only.toml", 0.0, 50.0 / 1200.0);
    let result = run_hard("rotary_inertia_only.toml");
    let full = response(&result, Full);
    let nonlinear = response(&result, flexbeam::model::scenario::ModelKind::Nonlinear);
    assert!(peak(full, 0) > 0.68, "the flywheel makes the tip lag further: {} m", peak(full, 0));
    let d = max_lateral_difference(full, nonlinear)[0] / peak(nonlinear, 0);
    assert!(d < 9e-4, "full vs nonlinear: {:.3} % of the peak", 100.0 * d);
}

/// A 1 cm stub at the end of the 10 m boom (element lengths 50 to 1 apart, stub frequencies
/// near 4e6 rad/s at dt = 1e-3): it runs stably and acts as the rigid 12 g it weighs. The same
/// boom and 2 m branch with a 12 g point mass at the joint instead follow it to 1.3e-5 and
/// 2.0e-5 of the peaks (measured; the rest is the stub's 5 mm lever); leaving the 12 g out
/// shifts the late phase and moves the joint by 0.24 % of its peak.
#[test]
fn a_one_centimetre_branch_runs_and_acts_as_its_mass() {
    let result = run_hard("tiny_branch.toml");
    let full = response(&result, Full);
    assert_eq!(full.status, Status::Ok);
    assert_eq!(full.points, ["boom_end", "stub_end", "tip_end"]);
    let lumped = spin_up_toml(&[(10.0, 0.0, 20), (2.0, -90.0, 4)], 6.0, "models = [\"full\"]")
        .replace("[motion]", "[[mass]]\nat = \"beam1\"\nmass = 0.012\n\n[motion]");
    let lumped = run_scenario(&lumped);
    let chain = response(&lumped, Full);
    for (ours, theirs) in [(0, 0), (2, 1)] {
        let d = max_abs_diff(full.lateral(ours), &chain.lateral(theirs).collect::<Vec<_>>());
        assert!(
            d < 4e-5 * peak(chain, theirs),
            "point {ours}: {:e} of the peak from the lumped stub",
            d / peak(chain, theirs)
        );
    }
}

/// Twenty blades around a 1 m hub, every 18 deg: by symmetry every blade moves as blade 1,
/// which moves as a single blade at that radius, to round-off (the kernel takes the forest of
/// twenty roots; the reduced model, with the twenty-fold first mode, as well).
#[test]
fn twenty_roots_around_the_hub_move_alike() {
    let result = run_hard("twenty_roots.toml");
    let single = run_scenario(
        "[[beam]]\nfrom = \"hub\"\nroot = [1.0, 0.0]\nlength = 5.0\nangle_deg = 0.0\nelements = 10\n\n\
         [motion]\nprofile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0\n\n[simulation]\nmodels = [\"full\", \
             \"reduced\"]\nmodes = 1\n",
    );
    for kind in [Full, Reduced] {
        let (r, s) = (response(&result, kind), response(&single, kind));
        assert_eq!(r.status, Status::Ok, "{kind}");
        assert_eq!(r.points.len(), 20);
        let reference: Vec<f64> = s.lateral(0).collect();
        let p = peak(s, 0);
        for k in 0..20 {
            let d = max_abs_diff(r.lateral(k), &reference);
            assert!(d < 1e-9 * p, "{kind}: blade {} differs from the single blade by {d:e} m", k + 1);
        }
    }
}

/// A tree three levels deep, at a hub radius, with masses on two twigs: every model runs, the
/// reduced one (8 modes and the static corrections) follows the full one (measured 0.01 % of
/// the peaks), and the nonlinear model agrees with the linear one to the linearisation's error
/// (its own mesh error is below 0.01 %): measured 0.35 to 0.65 % of the peaks, bound 1.3 %.
#[test]
fn a_tree_three_levels_deep_runs_in_every_model() {
    let result = run_hard("tree_three_levels.toml");
    let (full, reduced, nonlinear) = (
        response(&result, Full),
        response(&result, Reduced),
        response(&result, flexbeam::model::scenario::ModelKind::Nonlinear),
    );
    assert_eq!(full.points.len(), 7);
    for k in 0..7 {
        let p = peak(full, k);
        assert!(max_lateral_difference(reduced, full)[k] < 1e-3 * p, "reduced, {}", full.points[k]);
        let d = max_lateral_difference(nonlinear, full)[k] / p;
        assert!(d < 1.3e-2, "nonlinear vs full at {}: {:.3} % of the peak", full.points[k], 100.0 * d);
    }
}

/// A hub of 1e-3 kg m^2 turning the 10 m beam (400 kg m^2 about the hub) by +-10 N m: the tip
/// swings by 0.65 % of the length, yet the full model's hub equation, first order in the
/// deflection, cannot hold it. Its effective inertia in a step (the theta entry of the Newton
/// matrix's Schur complement: 0.036 kg m^2 without the deflection at dt 1e-3, the root's share
/// beside the hub's own) carries the deflection's terms `2 f_w^T q - b^T S^-1 (K_G + G) q - ...`;
/// below half (measured 8.5e-3 kg m^2 at t = 3.18 s; at dt 5e-4 to 1e-4 the same, at 2.2 to 3.3
/// s) the model says so and stops, where it used to run on to a Newton failure two steps later. The nonlinear model, whose mass matrix stays definite, runs to the end, its
/// angular momentum balance to 4.4e-6 of the torque's impulse (bound 1e-4).
#[test]
fn a_hub_too_light_for_linear_theory_is_told_so() {
    let result = flexbeam::analysis::simulation::run_each(&load("light_hub.toml"), &mut |_, _| {}).unwrap();
    let lost = result.failed.iter().find_map(|e| match e {
        flexbeam::analysis::simulation::SimulationError::Integration {
            model: Full,
            error: flexbeam::time::scheme::StepError::HubInertiaLost { t, inertia, rigid },
        } => Some((*t, *inertia, *rigid)),
        _ => None,
    });
    let (t, inertia, rigid) = lost.unwrap_or_else(|| panic!("the full model runs on: {:?}", result.failed));
    assert!(inertia < 0.5 * rigid && rigid > 0.02 && t > 1.0, "at t = {t} s: {inertia} of {rigid} kg m^2");
    assert_eq!(result.failed[0].code(), "hub_inertia_lost");
    let flexbeam::analysis::simulation::SimulationError::Integration { error, .. } = &result.failed[0] else {
        unreachable!()
    };
    assert_eq!(error.t(), t);
    let message = result.failed[0].to_string();
    assert!(message.contains("beyond linear theory") && message.contains("nonlinear model"), "{message}");
    let nonlinear = response(&result, flexbeam::model::scenario::ModelKind::Nonlinear);
    assert_eq!(nonlinear.status, Status::Ok);
    let momentum = nonlinear.balances.and_then(|b| b.angular_momentum).unwrap();
    assert!(momentum.relative() < 1e-4 && momentum.scale > 10.0, "{momentum:?}");
    // The hub's own mode rings unresolved at any practical step (the nonlinear tip 13 % off at dt
    // 1e-3, 9 % at 1e-4, against dt / 8): the sum of its local errors grows with the steps,
    // 7.6 times the peak, and is held at twice it, the most a bounded response's error can be.
    let e = nonlinear.step_errors[0];
    assert_eq!(e, 2.0 * peak(nonlinear, 0), "{e}");
    assert!(
        nonlinear.warnings.iter().any(|w| w.contains("as large as the response itself")),
        "{:?}",
        nonlinear.warnings
    );
    // The reduced model (3 clamped modes) runs on, and says twice how far to trust it.
    let reduced = response(&result, Reduced);
    // Its step's error (41 % of the peak, below the cap) goes as dt^2: dt / 7 is the remedy.
    for check in ["does not resolve the response (dt / 7 brings it under 1 %)", "the reduced basis's check"] {
        assert!(reduced.warnings.iter().any(|w| w.contains(check)), "{check}: {:?}", reduced.warnings);
    }
}

/// `path` (from the repository's root) run with `model` alone at the step `dt`, with the
/// replacements `edits` (`(from, to)`) made in its text.
fn run_at_step(path: &str, model: flexbeam::model::scenario::ModelKind, dt: f64, edits: &[(&str, &str)]) -> Response {
    let text = std::fs::read_to_string(PathBuf::from(crate::common::REPO).join(path)).unwrap();
    let text = edits.iter().fold(text.replace("dt = 1.0e-3", &format!("dt = {dt:e}")), |t, (a, b)| t.replace(a, b));
    let scenario = scenario(&text).with_models(&[model]);
    let result = run(&scenario, &mut |_, _| {}).expect("runs");
    response(&result, model).clone()
}

/// The step's error at point k measured: the run at dt against one at dt / 8, `64/63` of their
/// largest difference (Richardson's, the error going as dt^2).
fn measured_step_error(coarse: &Response, fine: &Response, k: usize) -> f64 {
    let every = (fine.times.len() - 1) / (coarse.times.len() - 1);
    let fine: Vec<f64> = fine.lateral(k).step_by(every).collect();
    64.0 / 63.0 * max_abs_diff(coarse.lateral(k), &fine)
}

/// The step's error each run estimates (`Response::step_errors`: the steps' local errors summed)
/// against the error measured. On the right-angle spin-up (full model; nonlinear over its first
/// 10 s), the spacecraft's bang-bang slew (reduced model) and the 10 m beam on a hub of 10 kg m^2
/// under +-10 N m (nonlinear: a hub body's inertial coordinates, read in its frame), where dt =
/// 1e-3 resolves the response, the estimates were 0.67, 0.83, 1.6 and 0.61 times the measured
/// errors (0.25 to 4 on the scenes of docs/commands.md): the test holds them within a factor of
/// 4, and no run warns.
#[test]
fn the_step_s_estimated_error_follows_its_measured_one() {
    let right_angle = "scenarios/right_angle.toml";
    let cases = [
        (right_angle, Full, &[][..]),
        (right_angle, flexbeam::model::scenario::ModelKind::Nonlinear, &[("t_end = 30.0", "t_end = 10.0")]),
        ("scenarios/spacecraft_slew.toml", Reduced, &[]),
        (
            "scenarios/hard/light_hub.toml",
            flexbeam::model::scenario::ModelKind::Nonlinear,
            &[("inertia = 0.001", "inertia = 10.0")],
        ),
    ];
    for (path, model, edit) in cases {
        let coarse = run_at_step(path, model, 1e-3, edit);
        let fine = run_at_step(path, model, 1.25e-4, edit);
        let measured = measured_step_error(&coarse, &fine, 0);
        let estimate = coarse.step_errors[0];
        let case = format!("{path}, {model:?}");
        assert!(estimate > 0.25 * measured && estimate < 4.0 * measured, "{case}: {estimate:e} for {measured:e}");
        assert!(measured < 1e-2 * peak(&fine, 0), "{case}: {measured:e}");
        assert!(coarse.warnings.is_empty(), "{case}: {:?}", coarse.warnings);
    }
}

/// A hub of 0.1 kg m^2 under the 10 m beam (`light_hub.toml`'s scene, a hundred times heavier):
/// the torque's switches ring coupled modes up to about 1000 rad/s, which dt = 1e-3 does not
/// resolve: the three models are several per cent off a run at dt / 8 and say so (a warning
/// naming the step), with estimates above 1 % of the peak.
#[test]
fn a_step_too_long_for_a_light_hub_is_told_so() {
    let path = "scenarios/hard/light_hub.toml";
    for model in [Full, Reduced, flexbeam::model::scenario::ModelKind::Nonlinear] {
        let heavier = [("inertia = 0.001", "inertia = 0.1")];
        let coarse = run_at_step(path, model, 1e-3, &heavier);
        let fine = run_at_step(path, model, 1.25e-4, &heavier);
        let (measured, p) = (measured_step_error(&coarse, &fine, 0), peak(&fine, 0));
        assert!(measured > 0.05 * p, "{model:?}: {measured:e} of {p:e}");
        assert!(coarse.step_errors[0] > 0.25 * measured, "{model:?}: {:e} for {measured:e}", coarse.step_errors[0]);
        let warned = coarse.warnings.iter().any(|w| w.contains("dt = 1e-3 s does not resolve the response"));
        assert!(warned, "{model:?}: {:?}", coarse.warnings);
    }
}
