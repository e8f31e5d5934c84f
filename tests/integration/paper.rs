//! The formulation's numbers (`tests/data/README.md`, computed independently) and the paper's
//! claims about its own study.

use flexbeam::analysis::simulation::Divergence;
use flexbeam::analysis::simulation::{max_lateral_difference, FullModel, Status};
use flexbeam::model::scenario::ModelKind::{Full, Reduced};
use flexbeam::solve::linalg::lowest_eigenpairs;

use crate::common::*;

const STRAIGHT: &[BeamSpec] = &[(10.0, 0.0, 20)];
const RIGHT_ANGLE: &[BeamSpec] = &[(10.0, 0.0, 20), (1.0, -90.0, 2)];
const RIGHT_ANGLE_10_2: &[BeamSpec] = &[(10.0, 0.0, 20), (2.0, -90.0, 4)];

#[test]
fn rotating_frequencies_at_six_rad_per_s() {
    // tests/data/README.md: stiffened, with -omega^2 M, no Coriolis: 4.513 and 27.63 rad/s. Tolerances are
    // half a unit of the last quoted digit.
    let full = FullModel::build(&scenario(&spin_up_toml(STRAIGHT, 6.0, ""))).unwrap();
    let mut k_eff = full.system.stiffness.clone();
    full.system.effective_stiffness(&flexbeam::model::motion::PerTerm([0.0, 0.0, 0.0, 36.0]), &mut k_eff);
    let w: Vec<f64> = lowest_eigenpairs(&k_eff, &k_eff, &full.system.mass, 2)
        .unwrap()
        .pairs
        .values
        .iter()
        .map(|l| l.sqrt())
        .collect();
    assert!((w[0] - 4.513).abs() < 5e-4, "first: {}", w[0]);
    assert!((w[1] - 27.63).abs() < 5e-3, "second: {}", w[1]);
}

#[test]
fn spin_up_of_the_10m_beam_dips_to_minus_0_574_m_at_6_76_s() {
    let result = run_scenario(&spin_up_toml(STRAIGHT, 6.0, "models = [\"full\"]"));
    let r = response(&result, Full);
    let (i, v) = r.lateral(0).enumerate().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!((v + 0.574).abs() < 5e-4, "minimum {v} m");
    assert!((r.times[i] - 6.76).abs() < 0.015, "at {} s", r.times[i]);
    assert_eq!(r.status, Status::Ok);
}

#[test]
fn unstiffened_spin_up_diverges_and_says_why() {
    let result = run_scenario(&spin_up_toml(STRAIGHT, 6.0, "stiffening = false"));
    for kind in [Full, Reduced] {
        let r = response(&result, kind);
        let Status::Diverged { t, reason, cause } = &r.status else { panic!("{kind} did not diverge") };
        // K - omega^2 M loses definiteness: the run stops where the deflection leaves small-deflection
        // theory and the check finds it, well before the bound of 1000 lengths.
        assert_eq!(*reason, Divergence::StaticallyUnstable, "{kind}");
        assert_eq!(reason.code(), "statically_unstable");
        // Unstable once omega > 3.80 rad/s (t > 8.5 s); by 15 s the formulation's numbers see 1e11 m.
        assert!(*t > 8.0 && *t < 15.0, "{kind} diverged at {t} s");
        assert!(cause.contains("no stiffening") && cause.contains("3.80 rad/s"), "{cause}");
        assert!(r.rows.iter().flatten().all(|x| x.is_finite() && x.abs() <= 1e4), "rows kept are finite and bounded");
        assert!((r.times.last().unwrap() - (t - 0.01)).abs() < 1e-9, "rows up to the divergence are kept");
    }
}

#[test]
fn right_angle_steady_state_is_plus_0_124_m() {
    let result = run_scenario(&spin_up_toml(RIGHT_ANGLE, 6.0, "models = [\"full\"]"));
    let mean = mean_v(response(&result, Full), 0, 25.0, 30.0);
    assert!((mean - 0.124).abs() < 5e-4, "mean over 25-30 s: {mean} m");
    docs_say(&format!("with stiffening the joint settles at {mean:+.3} m"));
}

#[test]
fn two_5m_beams_at_0_deg_are_the_10m_beam_to_round_off() {
    // Same structure, same element size: the response must agree to round-off, unlike the
    // paper's 1-2 %. 1e-9 of the peak allows for the different operation order.
    let one = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "models = [\"full\"]"));
    let two = run_scenario(&spin_up_toml(&[(5.0, 0.0, 10), (5.0, 0.0, 10)], 6.0, "models = [\"full\"]"));
    let (a, b) = (response(&one, Full), response(&two, Full));
    let diff =
        a.rows.iter().zip(&b.rows).map(|(x, y)| (x[0] - y[2]).abs().max((x[1] - y[3]).abs())).fold(0.0, f64::max);
    assert!(diff < 1e-9 * peak(a, 0), "tip difference {diff:e} m");
}

fn reduced_error(beams: &[BeamSpec], modes: usize) -> Vec<f64> {
    let result = run_scenario(&spin_up_toml(beams, 6.0, &format!("modes = {modes}")));
    let (full, reduced) = (response(&result, Full), response(&result, Reduced));
    max_lateral_difference(reduced, full).iter().enumerate().map(|(k, d)| d / peak(full, k)).collect()
}

#[test]
fn three_modes_are_within_one_percent_for_the_straight_and_10_1_cases() {
    // tests/data/README.md: 0.06 % and 0.56 % of the peak (measured 0.060 % and 0.557 %).
    let straight = reduced_error(STRAIGHT, 3);
    assert!(straight[0] < 0.01 && (straight[0] - 0.0006).abs() < 0.0002, "{straight:?}");
    let right = reduced_error(RIGHT_ANGLE, 3);
    assert!(right[0] < 0.01 && (right[0] - 0.0056).abs() < 0.0005, "{right:?}");
}

#[test]
fn three_modes_are_not_enough_for_10_2_but_six_are() {
    // tests/data/README.md: 4.9 % at the joint with 3 modes (measured 4.89 %); six bring the
    // joint to 0.058 % (beam 2's own end stays at 0.32 %).
    let three = reduced_error(RIGHT_ANGLE_10_2, 3);
    assert!((three[0] - 0.049).abs() < 0.003, "3 modes: {three:?}");
    let six = reduced_error(RIGHT_ANGLE_10_2, 6);
    assert!(six[0] < 0.001, "6 modes: {six:?}");
}

#[test]
fn halving_dt_shows_second_order() {
    // Reduced model (same integrator, cheap): differences between successive dt levels fall by
    // about 4 per halving for a second-order scheme.
    let tip = |dt: f64| {
        let sim = format!("t_end = 10.0\ndt = {dt:?}\nmodels = [\"reduced\"]\n[output]\nsample_dt = 0.02");
        let result = run_scenario(&spin_up_toml(STRAIGHT, 6.0, &sim));
        response(&result, Reduced).lateral(0).collect::<Vec<f64>>()
    };
    let (a, b, c) = (tip(4e-3), tip(2e-3), tip(1e-3));
    let d1 = max_abs_diff(a.iter().copied(), &b);
    let d2 = max_abs_diff(b.iter().copied(), &c);
    let ratio = d1 / d2;
    assert!((ratio - 4.0).abs() < 0.4, "ratio {ratio} ({d1:e}, {d2:e})");
}
