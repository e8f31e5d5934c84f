//! `simulation.model = "auto"`: the chosen model meets the stated tolerance against the
//! converged model, costs a small fraction of it, and says when the linear theory cannot.

use std::path::PathBuf;

use flexbeam::analysis::simulation::{max_lateral_difference, run, Response};
use flexbeam::model::scenario::{ModelKind, Scenario};
use flexbeam::study::auto::{plan, Decision};

use crate::common::*;

fn auto_scenario(file: &str, tolerance: f64) -> Scenario {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/auto").join(file);
    let text =
        std::fs::read_to_string(&path).unwrap().replace("tolerance = 1e-3", &format!("tolerance = {tolerance:e}"));
    Scenario::from_toml(&text, &path, "auto").unwrap()
}

/// The `auto` scenario with the linear models as the only candidates (`models` under `auto`):
/// the plan of the linear model, however far the linear theory is from the truth.
fn auto_linear(file: &str, tolerance: f64) -> Scenario {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/auto").join(file);
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("tolerance = 1e-3", &format!("tolerance = {tolerance:e}"))
        .replace("model = \"auto\"", "model = \"auto\"\nmodels = [\"full\", \"reduced\"]");
    Scenario::from_toml(&text, &path, "auto").unwrap()
}

/// Error of every beam end's lateral deflection, relative to the largest peak of the structure
/// (the tolerance's definition).
fn error(a: &Response, b: &Response) -> f64 {
    let peak = (0..b.points.len()).map(|k| peak(b, k)).fold(0.0, f64::max);
    max_lateral_difference(a, b).into_iter().fold(0.0, f64::max) / peak
}

#[test]
fn auto_models_meet_their_tolerance_at_a_fraction_of_the_cost() {
    let cases: [(&str, &[BeamSpec]); 4] = [
        ("right_angle_auto.toml", &[(10.0, 0.0, 80), (1.0, -90.0, 8)]),
        ("right_angle_10_2_auto.toml", &[(10.0, 0.0, 80), (2.0, -90.0, 16)]),
        ("straight_10m_auto.toml", &[(10.0, 0.0, 80)]),
        ("straight_5_5_auto.toml", &[(5.0, 0.0, 40), (5.0, 0.0, 40)]),
    ];
    for (file, beams) in cases {
        // The converged linear model: 0.125 m elements, dt = 3.125e-4 (mesh and step errors far
        // below 1e-5 of the peak, from the convergence studies).
        let converged = run_scenario(&spin_up_toml(beams, 6.0, "models = [\"full\"]\ndt = 3.125e-4"));
        let reference = &converged.responses[0];
        let reference_work = (reference.dofs * reference.stats.steps) as f64;
        for tolerance in [1e-2, 1e-3, 1e-4] {
            let p = plan(&auto_linear(file, tolerance)).unwrap();
            let result = run(&p.scenario, &mut |_, _| {}).unwrap();
            let r = &result.responses[0];
            let e = error(r, reference);
            assert!(e < tolerance, "{file} at {tolerance:e}: true error {e:.2e}\n{}", p.describe());
            let estimate = p.linear_estimate.unwrap();
            assert!(estimate < tolerance, "{file}: the discretisation estimate itself is within the tolerance");
            // The estimate is an estimate: within a factor of 10 of the true error, or below a tenth of the tolerance.
            assert!(
                e < 10.0 * estimate.max(tolerance / 100.0),
                "{file} at {tolerance:e}: true error {e:.2e} against the estimate {estimate:.2e}"
            );
            // Cost as work (coordinates x steps), not wall-clock: under 1 % of the converged model.
            let work = (r.dofs * r.stats.steps) as f64 / reference_work;
            assert!(work < 0.01, "{file} at {tolerance:e}: {:.2} % of the converged model's work", 100.0 * work);
            if file == "straight_10m_auto.toml" || file == "right_angle_auto.toml" {
                docs_say(&readme_row(file, tolerance, &p, e));
            }
        }
    }
}

/// The deterministic columns of README's `auto` table, as `bench/auto_table.py` prints them.
fn readme_row(file: &str, tolerance: f64, p: &flexbeam::study::auto::Plan, true_error: f64) -> String {
    let choices: Vec<String> = p.choices.iter().map(|c| format!("{} {}", c.what.name(), c.value)).collect();
    let meets = match (p.meets_tolerance, p.linearization) {
        (true, _) => "yes".to_owned(),
        (false, Some(l)) => format!("no: linear vs nonlinear {l:.0e}"),
        (false, None) => "no".to_owned(),
    };
    format!(
        "| {} | {tolerance:e} | {} | {:.1e} | {true_error:.1e} | {meets} |",
        file.trim_end_matches(".toml"),
        choices.join("; "),
        p.linear_estimate.unwrap()
    )
}

#[test]
fn auto_says_when_the_linear_theory_cannot_deliver() {
    // The linear and the nonlinear model differ by several 1e-4 of the peak in the 6 rad/s
    // spin-up (0.03-0.05 % against Exudyn): 1e-3 is within reach, 1e-4 is not.
    let loose = plan(&auto_linear("right_angle_auto.toml", 1e-3)).unwrap();
    assert!(loose.meets_tolerance, "{}", loose.describe());
    let tight = plan(&auto_linear("right_angle_auto.toml", 1e-4)).unwrap();
    assert!(!tight.meets_tolerance && tight.describe().contains("cannot deliver"), "{}", tight.describe());
    assert!(
        tight.not_met.as_deref().is_some_and(|w| w.contains("not among simulation.models")),
        "{}",
        tight.describe()
    );
    assert!(tight.linearization.unwrap() > 1e-4);
}

#[test]
fn given_values_are_respected() {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/auto/straight_10m_auto.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("angle_deg = 0.0\n", "angle_deg = 0.0\nelements = 12\n")
        .replace("t_end = 30.0", "t_end = 30.0\ndt = 5e-3\nstiffening = true");
    let p = plan(&Scenario::from_toml(&text, &path, "given").unwrap()).unwrap();
    assert_eq!(p.scenario.layout.beams[0].elements, 12);
    assert_eq!(p.scenario.simulation.dt, 5e-3);
    assert!(p.scenario.simulation.stiffening);
    let json = p.to_json();
    assert_eq!(json["choices"].as_array().unwrap().len(), 5);
    // The given mesh is checked against twice its elements, so its estimate is a real one.
    let mesh = p.choices[0].estimate.unwrap();
    assert!(mesh > 0.0 && mesh < 1e-3, "mesh estimate {mesh:e}");
}

/// The 180 deg fold buckles under its own centrifugal compression: every linear model diverges
/// and the nonlinear one does not, and the plan says so instead of quoting an error.
#[test]
fn auto_says_when_every_linear_model_diverges() {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/hard/fold_back.toml");
    // The linear candidates only (the nonlinear plan of the fold takes 32 + 16 elements and
    // dt 1.25e-3, some 15 s of planning).
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("[simulation]", "[simulation]\nmodel = \"auto\"\nmodels = [\"full\", \"reduced\"]");
    let p = plan(&Scenario::from_toml(&text, &path, "fold").unwrap()).unwrap();
    let text = p.describe();
    assert!(!p.meets_tolerance, "{text}");
    assert_eq!(p.scenario.simulation.models, vec![flexbeam::model::scenario::ModelKind::Full], "{text}");
    assert!(p.linear_divergence.as_deref().is_some_and(|d| d.contains("diverges at t =")), "{text}");
    assert!(text.contains("no linear model holds here") && text.contains("NOT MET") && !text.contains("inf"), "{text}");
    assert!(p.to_json()["estimated_error"].is_null());
}

/// A hard case of `scenarios/hard/` with mesh, step and modes left to flexbeam.
fn auto_hard(file: &str, tolerance: f64) -> Scenario {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/hard").join(file);
    let text: String = std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .filter(|l| !["elements =", "dt =", "modes =", "models ="].iter().any(|k| l.starts_with(k)))
        .map(|l| {
            if l == "[simulation]" {
                format!("{l}\nmodel = \"auto\"\nmodels = [\"full\", \"reduced\"]\ntolerance = {tolerance:e}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    Scenario::from_toml(&text, &path, "auto_hard").unwrap()
}

/// The hard case's own scene, converged: four times its elements, dt = 3.125e-4, full model.
fn converged_hard(file: &str) -> flexbeam::analysis::simulation::RunResult {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/hard").join(file);
    let text: String = std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .map(|l| match l.strip_prefix("elements = ") {
            Some(n) => format!("elements = {}\n", 4 * n.trim().parse::<usize>().unwrap()),
            None if l.starts_with("dt =") => "dt = 3.125e-4\n".to_owned(),
            None if l.starts_with("models =") => "models = [\"full\"]\n".to_owned(),
            None => format!("{l}\n"),
        })
        .collect();
    run_scenario(&text)
}

#[test]
fn hard_cases_get_a_model_within_tolerance_or_an_honest_refusal() {
    // Fast spins, the linear models the only candidates: the chosen linear model is within the
    // tolerance of the converged linear model at every tolerance; whether the linear theory
    // itself delivers it depends on its distance to the nonlinear model, added to the
    // discretisation estimate (the plans: 5.5e-4 of the peak at 10 rad/s, 1.1e-3 at 20).
    for (file, omega, linear_enough) in
        [("fast_spin_10.toml", 10.0, [true, true, false]), ("fast_spin_20.toml", 20.0, [true, false, false])]
    {
        let converged = run_scenario(&spin_up_toml(&[(10.0, 0.0, 80)], omega, "models = [\"full\"]\ndt = 3.125e-4"));
        for (tolerance, expected) in [1e-2, 1e-3, 1e-4].into_iter().zip(linear_enough) {
            let p = plan(&auto_hard(file, tolerance)).unwrap();
            let result = run(&p.scenario, &mut |_, _| {}).unwrap();
            let e = error(&result.responses[0], &converged.responses[0]);
            assert!(e < tolerance, "{file} at {tolerance:e}: true error {e:.2e}\n{}", p.describe());
            assert_eq!(p.meets_tolerance, expected, "{file} at {tolerance:e}\n{}", p.describe());
        }
    }
    // A hub accelerating at 88 % of the buckling load, and a chain with a 1 cm beam: the chosen
    // model meets 1e-3 against the converged linear model; near buckling the linear theory is
    // 5.3e-4 of the peak off the nonlinear model (the plan), with the discretisation estimate
    // 7.7e-4, within the tolerance; in the chain with the 1 cm beam 1.1e-3, beyond it, and the
    // plan says so.
    for (file, linear_enough) in [("buckling_80.toml", true), ("short_beam_in_chain.toml", false)] {
        let p = plan(&auto_hard(file, 1e-3)).unwrap();
        let result = run(&p.scenario, &mut |_, _| {}).unwrap();
        let converged = converged_hard(file);
        let e = error(&result.responses[0], &converged.responses[0]);
        assert!(e < 1e-3, "{file}: true error {e:.2e}\n{}", p.describe());
        assert_eq!(p.meets_tolerance, linear_enough, "{file}\n{}", p.describe());
    }
    // The abrupt start swings the tip by 70 % of the beam: far beyond the linear theory.
    let p = plan(&auto_hard("abrupt_start.toml", 1e-3)).unwrap();
    assert!(!p.meets_tolerance && p.linearization.unwrap() > 0.1, "{}", p.describe());
}

/// A tree (the T of `scenarios/tree_T.toml`) with flexbeam choosing: the plan's own estimate of
/// the linearisation error, against the nonlinear model at its mesh and step, is of the size the
/// Exudyn reference shows for the linear model (0.33 to 0.57 % of the peaks,
/// tests/integration/structures.rs), so at 1e-3 it says the linear theory cannot deliver, and
/// at 1e-2 it can.
#[test]
fn auto_on_a_tree_knows_where_the_linear_theory_ends() {
    let text = std::fs::read_to_string(PathBuf::from(crate::common::REPO).join("scenarios/tree_T.toml")).unwrap();
    let text: String = text
        .lines()
        .filter(|l| {
            !l.starts_with("elements") && !l.starts_with("models") && !l.starts_with("modes") && !l.starts_with("dt")
        })
        .map(|l| {
            if l == "[simulation]" {
                "[simulation]\nmodel = \"auto\"\nmodels = [\"full\", \"reduced\"]\ntolerance = 1e-3".to_owned()
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let strict = plan(&Scenario::from_toml(&text, std::path::Path::new("tree.toml"), "tree").unwrap()).unwrap();
    let linearization = strict.linearization.expect("checked: the hub moves");
    // Measured 3.5e-3 of the peak (the plan's mesh: 0.75 m elements).
    assert!((2e-3..7e-3).contains(&linearization), "{linearization:e}");
    assert!(!strict.meets_tolerance, "{}", strict.describe());
    let loose = plan(
        &Scenario::from_toml(
            &text.replace("tolerance = 1e-3", "tolerance = 1e-2"),
            std::path::Path::new("tree.toml"),
            "tree",
        )
        .unwrap(),
    )
    .unwrap();
    assert!(loose.meets_tolerance, "{}", loose.describe());
}

/// Where the linear theory is 12 % off (the zig-zag of `scenarios/auto/zigzag_auto.toml`), `auto`
/// plans the nonlinear model, runs it, and its true error against the converged nonlinear
/// solution (16 + 8 + 8 elements at dt 1.25e-3, within 4e-7 of 32 + 16 + 16) is within the
/// tolerance and of the size the plan estimates (measured: 5.7e-4 against 7.6e-4).
#[test]
fn auto_takes_the_step_to_the_nonlinear_model() {
    let p = plan(&auto_scenario("zigzag_auto.toml", 1e-2)).unwrap();
    let text = p.describe();
    assert_eq!(p.model, ModelKind::Nonlinear, "{text}");
    assert!(p.meets_tolerance && p.not_met.is_none(), "{text}");
    assert!(p.linearization.unwrap() > 0.05, "{text}");
    assert!(p.linear_estimate.unwrap() < 2.5e-3, "the linear plan met its own budgets: {text}");
    let result = run(&p.scenario, &mut |_, _| {}).unwrap();
    let converged = run_scenario(
        &std::fs::read_to_string(PathBuf::from(crate::common::REPO).join("scenarios/auto/zigzag_auto.toml"))
            .unwrap()
            .replace("model = \"auto\"", "models = [\"nonlinear\"]\ndt = 1.25e-3")
            .replace("tolerance = 1e-2", "")
            .replace("angle_deg = 0.0\n", "angle_deg = 0.0\nelements = 16\n")
            .replace("angle_deg = 90.0\n", "angle_deg = 90.0\nelements = 8\n"),
    );
    // The third beam (2 m at 0 deg) got 16 elements from the replacement above: finer, not coarser.
    let e = error(&result.responses[0], &converged.responses[0]);
    assert!(e < 1e-2, "true error {e:.2e}\n{text}");
    assert!(
        e < 2.0 * p.estimated_error && e > p.estimated_error / 10.0,
        "true error {e:.2e} against the estimate {:.2e}\n{text}",
        p.estimated_error
    );
    // The plan's lines match its numbers: the model line names its estimate and the budget.
    assert!(
        text.contains(&format!("the nonlinear model: estimated {:.1e} of the peak (budget 1.0e-2)", p.estimated_error)),
        "{text}"
    );
}

/// `models` under `auto` lists the candidates: only the nonlinear model, or only the full one.
#[test]
fn models_under_auto_are_the_candidates() {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/auto/straight_10m_auto.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace("tolerance = 1e-3", "tolerance = 1e-2");
    let with = |models: &str| {
        plan(
            &Scenario::from_toml(
                &text.replace("model = \"auto\"", &format!("model = \"auto\"\nmodels = {models}")),
                &path,
                "m",
            )
            .unwrap(),
        )
        .unwrap()
    };
    let nonlinear = with("[\"nonlinear\"]");
    assert_eq!(nonlinear.model, ModelKind::Nonlinear, "{}", nonlinear.describe());
    assert!(
        nonlinear.choices.iter().all(|c| c.what != Decision::Modes && c.what != Decision::Stiffening),
        "{}",
        nonlinear.describe()
    );
    assert!(nonlinear.meets_tolerance && nonlinear.linear_estimate.is_none(), "{}", nonlinear.describe());
    let full = with("[\"full\"]");
    assert_eq!(full.model, ModelKind::Full, "{}", full.describe());
    assert!(full.choices.iter().all(|c| c.what != Decision::Modes), "{}", full.describe());
    assert_eq!(full.scenario.simulation.models, vec![ModelKind::Full]);
}

/// `max_time_s` bounds the chosen run: at 1e-6 on the zig-zag (the nonlinear model its only
/// candidate) the plan would refine its step far beyond 0.05 s of run; it stops, runs the best it
/// found, says "not met" with the estimate, and `run` exits 4 with the files written and
/// `summary.json` saying why.
#[test]
fn auto_that_cannot_meet_the_tolerance_in_time_says_so_and_exits_4() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(PathBuf::from(crate::common::REPO).join("scenarios/auto/zigzag_auto.toml"))
        .unwrap()
        .replace("tolerance = 1e-2", "tolerance = 1e-6\nmax_time_s = 0.05\nmodels = [\"nonlinear\"]");
    // (The first half-step check always runs, whatever the limit: the plan needs an estimate.)
    let file = dir.path().join("zigzag_hurried.toml");
    std::fs::write(&file, text.replace("name = \"zigzag_auto\"", "name = \"zigzag_hurried\"")).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_flexbeam"))
        .args(["run", file.to_str().unwrap(), "--out", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(4), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("NOT MET") && stdout.contains("max_time_s"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("zigzag_hurried/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["auto"]["meets_tolerance"], false);
    assert!(summary["auto"]["not_met"].as_str().unwrap().contains("max_time_s"), "{summary}");
    assert!(summary["auto"]["estimated_error"].as_f64().unwrap() > 1e-6, "{summary}");
    assert!(dir.path().join("zigzag_hurried/nonlinear.csv").is_file());
}

/// Every line of a plan agrees with its numbers: an estimate above its budget is called OVER,
/// one within it never is (over the shipped auto scenarios and a given dt that is too coarse).
#[test]
fn plan_lines_agree_with_their_numbers() {
    let path = PathBuf::from(crate::common::REPO).join("scenarios/auto/straight_10m_auto.toml");
    let coarse = std::fs::read_to_string(&path)
        .unwrap()
        .replace("t_end = 30.0", "t_end = 30.0\ndt = 1e-2")
        .replace("tolerance = 1e-3", "tolerance = 1e-5\nmodels = [\"reduced\"]");
    let plans = [
        plan(&auto_linear("right_angle_auto.toml", 1e-4)).unwrap(),
        plan(&Scenario::from_toml(&coarse, &path, "coarse").unwrap()).unwrap(),
    ];
    let number = |text: &str| -> f64 { text.trim_matches(|c: char| !c.is_ascii_digit()).parse().unwrap() };
    let mut over = 0;
    for p in &plans {
        for c in &p.choices {
            let Some(at) = c.reason.find("budget ") else { continue };
            let budget = number(c.reason[at + 7..].split_whitespace().next().unwrap());
            let estimate = c.estimate.unwrap();
            let called_over = c.reason.contains("OVER");
            assert_eq!(
                called_over,
                estimate > budget * 1.05,
                "{}: {} (estimate {estimate:e}, budget {budget:e})",
                c.what.name(),
                c.reason
            );
            over += called_over as usize;
        }
    }
    // The given dt of 1e-2 is far too coarse for 1e-5, and says so.
    let dt = plans[1].choices.iter().find(|c| c.what == Decision::Dt).unwrap();
    assert!(dt.reason.starts_with("given in the file") && dt.reason.contains("OVER"), "{}", dt.reason);
    assert!(over >= 1);
}

/// A plan has already run the model it chose: `Plan::run` takes that run, which is the run a
/// fresh one of the plan's scenario makes, number for number, whichever model was chosen (the
/// reduced one on the right angle, the nonlinear one on the zig-zag).
#[test]
fn the_plan_s_run_is_taken_and_is_the_run_itself() {
    for (file, model) in [("right_angle_auto.toml", ModelKind::Reduced), ("zigzag_auto.toml", ModelKind::Nonlinear)] {
        let plan = plan(&auto_scenario(file, 1e-3)).unwrap();
        assert_eq!(plan.model, model, "{file}");
        assert_eq!(plan.runs.len(), plan.scenario.simulation.models.len(), "{file}: every chosen model was run");
        let mut steps = Vec::new();
        let taken = plan.run(&plan.scenario, &mut |kind, step| steps.push((kind, step))).unwrap();
        assert_eq!(steps, [(model, plan.scenario.simulation.steps)], "{file}: one report, the whole run");
        let fresh = run(&plan.scenario, &mut |_, _| {}).unwrap();
        let (a, b) = (&taken.responses[0], &fresh.responses[0]);
        assert!(a.rows == b.rows && a.loads == b.loads && a.times == b.times, "{file}");
        // More output asked for (the report's frames) is another run, made afresh.
        let mut framed = plan.scenario.clone();
        framed.output.shape_every = Some(10);
        let mut reports = 0;
        let framed_run = plan.run(&framed, &mut |_, _| reports += 1).unwrap();
        assert!(framed_run.responses[0].shape.is_some() && reports == framed.samples(), "{file}: {reports} reports");
        assert_eq!(framed_run.responses[0].rows, a.rows, "{file}");
    }
}
