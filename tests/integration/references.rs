//! Against the independent geometrically nonlinear references (tests/data, Exudyn).
//!
//! The linear stiffened model is expected close to them, not on them: model.md quotes about
//! 0.1 % of the peak for the 10 m beam at 6 rad/s. The beam-1 lateral deflection is compared
//! here; the outboard beam's own axes need the second-order recovery of a later issue.

use flexbeam::scenario::ModelKind::Full;

use crate::common::*;

#[test]
fn ten_metre_spin_up_follows_the_nonlinear_reference() {
    let result = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "models = [\"full\"]"));
    let reference = reference("spinup_10m_omega6.csv");
    let tip = &reference["tip_v"];
    let peak_ref = tip.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let diff = max_abs_diff(response(&result, Full).lateral(0), tip);
    // Measured 0.107 % of the peak; 0.2 % leaves room for mesh changes, not for a wrong model.
    assert!(diff < 2e-3 * peak_ref, "max difference {diff} m = {:.3} % of the peak", 100.0 * diff / peak_ref);
}

#[test]
fn right_angle_joint_follows_the_nonlinear_reference() {
    let result = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], 6.0, "models = [\"full\"]"));
    let reference = reference("right_angle_10_1_omega6.csv");
    let joint = &reference["joint_v"];
    let peak_ref = joint.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let diff = max_abs_diff(response(&result, Full).lateral(0), joint);
    // Measured 0.169 % of the peak (issue 8 quotes 0.17 %); bound 0.3 %.
    assert!(diff < 3e-3 * peak_ref, "max difference {diff} m = {:.3} % of the peak", 100.0 * diff / peak_ref);
    let mean = mean_v(response(&result, Full), 0, 25.0, 30.0);
    let ref_mean = joint[2500..].iter().sum::<f64>() / joint[2500..].len() as f64;
    assert!((mean - ref_mean).abs() < 1e-3 * peak_ref, "steady mean {mean} vs reference {ref_mean}");
}
