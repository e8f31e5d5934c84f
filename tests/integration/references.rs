//! Against the independent geometrically nonlinear references (tests/data, Exudyn).
//!
//! The linear stiffened model is expected close to them, not on them (the difference is the
//! linearisation, docs/design.md). Each test states the error measured today and allows about twice
//! that, so a change that triples an error fails: removing the Coriolis term from the time loop,
//! for one, takes the right-angle joint from 0.048 % to 0.142 % of the peak. With the second-order recovery of the
//! displacements (the default) every column follows the reference, axial ones and the
//! outboard beam included; the plain linear recovery misses beam 2's deflection by about 24 %.

use flexbeam::model::scenario::ModelKind::Full;

use crate::common::*;

#[test]
fn ten_metre_spin_up_follows_the_nonlinear_reference() {
    let result = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "models = [\"full\"]"));
    let reference = reference("spinup_10m_omega6.csv");
    let tip = &reference["tip_v"];
    let peak_ref = tip.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let diff = max_abs_diff(response(&result, Full).lateral(0), tip);
    // Measured 0.032 % of the peak; bound 0.065 %.
    assert!(diff < 6.5e-4 * peak_ref, "max difference {diff} m = {:.3} % of the peak", 100.0 * diff / peak_ref);
    docs_say(&format!("{:.3} % of the peak at 6 rad/s for the 10 m beam", 100.0 * diff / peak_ref));
}

#[test]
fn right_angle_joint_follows_the_nonlinear_reference() {
    let result = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], 6.0, "models = [\"full\"]"));
    let reference = reference("right_angle_10_1_omega6.csv");
    let joint = &reference["joint_v"];
    let peak_ref = joint.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let diff = max_abs_diff(response(&result, Full).lateral(0), joint);
    // Measured 0.048 % of the peak; bound 0.1 %.
    assert!(diff < 1e-3 * peak_ref, "max difference {diff} m = {:.3} % of the peak", 100.0 * diff / peak_ref);
    docs_say(&format!("{:.3} % at the right-angle joint", 100.0 * diff / peak_ref));
    let mean = mean_v(response(&result, Full), 0, 25.0, 30.0);
    let ref_mean = joint[2500..].iter().sum::<f64>() / joint[2500..].len() as f64;
    // Measured 0.023 % of the peak; bound 0.05 %.
    docs_say(&format!("the nonlinear reference's {ref_mean:+.4} m"));
    assert!((mean - ref_mean).abs() < 5e-4 * peak_ref, "steady mean {mean} vs reference {ref_mean}");
}

/// Largest difference of our column against the reference's, relative to the reference peak.
fn relative_error(ours: impl Iterator<Item = f64>, reference: &[f64]) -> f64 {
    let peak = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    max_abs_diff(ours, reference) / peak
}

fn column<'a>(r: &'a flexbeam::analysis::simulation::Response, name: &'a str) -> impl Iterator<Item = f64> + 'a {
    let k = r.columns().iter().position(|c| c == name).expect("column exists") - 1;
    r.rows.iter().map(move |row| row[k])
}

#[test]
fn second_order_recovery_follows_the_reference_at_every_beam_end() {
    let result = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], 6.0, "models = [\"full\"]"));
    let r = response(&result, Full);
    let reference = reference("right_angle_10_1_omega6.csv");
    // Measured: 0.048 %, 0.064 % and 0.048 % of the peaks ; bounds
    // twice that.
    for (ours, theirs, bound) in
        [("beam1_end_v", "joint_v", 1e-3), ("beam2_end_v", "tip_wb", 1.3e-3), ("beam2_end_u", "tip_sb", 1e-3)]
    {
        let e = relative_error(column(r, ours), &reference[theirs]);
        assert!(e < bound, "{ours} against {theirs}: {:.3} % of the peak", 100.0 * e);
        if ours == "beam2_end_v" {
            docs_say(&format!("(linear recovery) to {:.3} %", 100.0 * e));
        }
    }
    // The joint's axial motion is the foreshortening (about -0.03 m), which a linear field
    // leaves out entirely (100 % error); measured 0.098 %, bound 0.2 %.
    let e = relative_error(column(r, "beam1_end_u"), &reference["joint_u"]);
    assert!(e < 2e-3, "beam1_end_u against joint_u: {:.3} % of the peak", 100.0 * e);
}

#[test]
fn ten_metre_axial_motion_is_foreshortening_plus_stretch() {
    let result = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "models = [\"full\"]"));
    let reference = reference("spinup_10m_omega6.csv");
    // Measured 0.068 % of the peak of tip_u (0.019 m); bound 0.14 %. (Three bending modes alone
    // hold no axial stretch: the reduced model is 2.7 % off here.)
    let e = relative_error(column(response(&result, Full), "beam1_end_u"), &reference["tip_u"]);
    assert!(e < 1.4e-3, "beam1_end_u against tip_u: {:.3} % of the peak", 100.0 * e);
}

#[test]
fn linear_recovery_is_still_available_and_misses_the_outboard_beam() {
    let text =
        spin_up_toml(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], 6.0, "models = [\"full\"]\n[output]\nrecovery = \"linear\"");
    let result = run_scenario(&text);
    let reference = reference("right_angle_10_1_omega6.csv");
    let e = relative_error(column(response(&result, Full), "beam2_end_v"), &reference["tip_wb"]);
    // The linear displacement is off by 23.9 % of the peak here (measured).
    assert!((e - 0.239).abs() < 0.005, "linear recovery error {:.1} %", 100.0 * e);
    docs_say(&format!("from {:.1} % of its peak (linear recovery)", 100.0 * e));
}
