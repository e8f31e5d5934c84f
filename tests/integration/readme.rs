//! README.md says only what is measured: its deterministic numbers (deflections, errors,
//! frequencies, choices) are recomputed here and compared with its text, so a change that moves
//! one fails until README is updated. Timings are not compared; `bench/readme.py` regenerates
//! them (and the blocks checked here) in one dated run.

use std::process::Command;

use crate::common::*;

fn flexbeam(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_flexbeam")).current_dir(crate::common::REPO).args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "flexbeam {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The example of "Two commands" is what `flexbeam run scenarios/right_angle.toml` prints, up to
/// the timings; and the remedies it names do what README says.
#[test]
fn the_run_example_is_what_run_prints() {
    let out = tempfile::tempdir().unwrap();
    let printed = flexbeam(&["run", "scenarios/right_angle.toml", "--out", out.path().to_str().unwrap()]);
    let table: String = printed.lines().filter(|l| !l.starts_with("wrote ")).collect::<Vec<_>>().join("\n");
    let block = docs_block("run-example");
    let block = block.trim_start_matches("```").trim_end_matches("```").trim();
    assert_eq!(
        without_timings(block),
        without_timings(&table),
        "README's run example differs from what run prints now"
    );
    // "modes = 6 ... X %, correction_modes = true ... Y %" at beam 2's end.
    let beam2 = |extra: &str| {
        let text =
            std::fs::read_to_string(std::path::Path::new(crate::common::REPO).join("scenarios/right_angle.toml"))
                .unwrap()
                .replace("modes = 3", extra);
        let result = run_scenario(&text);
        let (full, reduced) = (
            response(&result, flexbeam::model::scenario::ModelKind::Full),
            response(&result, flexbeam::model::scenario::ModelKind::Reduced),
        );
        100.0 * flexbeam::analysis::simulation::max_lateral_difference(reduced, full)[1] / peak(full, 1)
    };
    docs_say(&format!("`modes = 6` leaves it at {:.2} %", beam2("modes = 6")));
    docs_say(&format!("`correction_modes = true` brings it to {:.3} %", beam2("modes = 3\ncorrection_modes = true")));
}

/// Largest |a - b| of point 0's `_v`, relative to b's peak.
fn relative_difference(
    a: &flexbeam::analysis::simulation::Response,
    b: &flexbeam::analysis::simulation::Response,
) -> f64 {
    flexbeam::analysis::simulation::max_lateral_difference(a, b)[0] / peak(b, 0)
}

/// "Where the linear model departs from the nonlinear one": the full model on the scene's mesh
/// against flexbeam's nonlinear model at 20 and 40 elements, at 20 rad/s and for the abrupt start
/// (the Exudyn comparisons at 6 and 10 rad/s are checked in references.rs and hard.rs).
#[test]
fn where_the_linear_model_departs_from_the_nonlinear_one() {
    use flexbeam::model::scenario::ModelKind::{Full, Nonlinear};
    let hard = |name: &str| std::path::Path::new(crate::common::REPO).join("scenarios/hard").join(name);
    let percent = |e: f64| if e > 0.1 { format!("{:.0} %", 100.0 * e) } else { format!("{:.2} %", 100.0 * e) };
    for (file, says) in [("fast_spin_20.toml", "at 20 rad/s"), ("abrupt_start.toml", "for the abrupt start")] {
        let text = std::fs::read_to_string(hard(file)).unwrap();
        let text: String = text.lines().filter(|l| !l.starts_with("models")).map(|l| format!("{l}\n")).collect();
        let with = |models: &str, elements: usize| {
            text.replace("[simulation]", &format!("[simulation]\nmodels = {models}"))
                .replace("elements = 20", &format!("elements = {elements}"))
        };
        let result = run_scenario(&with("[\"full\", \"nonlinear\"]", 20));
        let fine = run_scenario(&with("[\"nonlinear\"]", 40));
        let full = response(&result, Full);
        let (coarse, fine) = (
            relative_difference(full, response(&result, Nonlinear)),
            relative_difference(full, response(&fine, Nonlinear)),
        );
        docs_say(&format!("{} {says} ({} against 40 nonlinear elements)", percent(coarse), percent(fine)));
    }
}

/// The introduction's range: the full linear model against the Exudyn references at 6 rad/s,
/// every beam-end column (the individual bounds are in references.rs).
#[test]
fn the_linear_models_agreement_with_the_references() {
    let mut errors = vec![];
    for (beams, file, columns) in [
        (&[(10.0, 0.0, 20)][..], "spinup_10m_omega6.csv", &[("beam1_end_v", "tip_v"), ("beam1_end_u", "tip_u")][..]),
        (
            &[(10.0, 0.0, 20), (1.0, -90.0, 2)][..],
            "right_angle_10_1_omega6.csv",
            &[
                ("beam1_end_v", "joint_v"),
                ("beam1_end_u", "joint_u"),
                ("beam2_end_v", "tip_wb"),
                ("beam2_end_u", "tip_sb"),
            ][..],
        ),
    ] {
        let result = run_scenario(&spin_up_toml(beams, 6.0, "models = [\"full\"]"));
        let r = response(&result, flexbeam::model::scenario::ModelKind::Full);
        let reference = reference(file);
        for (ours, theirs) in columns {
            let k = r.columns().iter().position(|c| c == ours).unwrap() - 1;
            let p = reference[*theirs].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            errors.push(max_abs_diff(r.rows.iter().map(|row| row[k]), &reference[*theirs]) / p);
        }
    }
    let (low, high) = errors.iter().fold((f64::INFINITY, 0.0_f64), |(l, h), e| (l.min(*e), h.max(*e)));
    docs_say(&format!("beam-end deflections agree to {:.2}-{:.2} % of their peak", 100.0 * low, 100.0 * high));
}

/// The right-angle case's first natural frequency, where the unstiffened model runs away.
#[test]
fn the_right_angle_cases_first_natural_frequency() {
    let s = scenario(
        &std::fs::read_to_string(std::path::Path::new(crate::common::REPO).join("scenarios/right_angle.toml")).unwrap(),
    );
    let full = flexbeam::analysis::simulation::FullModel::build(&s).unwrap();
    let w = flexbeam::fe::reduction::modal_basis(&full.system, 1).unwrap().frequencies[0];
    docs_say(&format!("first natural frequency ({w:.2} rad/s for the right-angle case)"));
}
