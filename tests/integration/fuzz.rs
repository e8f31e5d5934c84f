//! Property tests over scenario text and values: every input gives a result or a clear error,
//! never a panic, a hang or a non-finite number in a result.

use std::path::Path;
use std::process::Command;

use proptest::prelude::*;
use proptest::test_runner::RngSeed;

use flexbeam::scenario::Scenario;
use flexbeam::simulation::run;

/// Deterministic in CI (a landing must not depend on the draw), fresh inputs on every local run.
fn seed() -> RngSeed {
    if std::env::var_os("CI").is_some() {
        RngSeed::Fixed(20_261_213)
    } else {
        RngSeed::Random
    }
}

/// Numbers a careless or hostile scenario might hold.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        60 => (0.1f64..20.0).prop_map(|x| format!("{x:?}")),
        2 => (0.001f64..0.1).prop_map(|x| format!("{x:?}")),
        1 => Just("0.0".to_owned()),
        1 => Just("-1.0".to_owned()),
        1 => Just("nan".to_owned()),
        1 => Just("inf".to_owned()),
        1 => Just("-inf".to_owned()),
        1 => Just("1e300".to_owned()),
        1 => Just("1e-300".to_owned()),
        1 => Just("\"ten\"".to_owned()),
        1 => (-5i64..1_000_000).prop_map(|n| n.to_string()),
    ]
}

fn integer() -> impl Strategy<Value = String> {
    prop_oneof![
        40 => (1i64..8).prop_map(|n| n.to_string()),
        1 => Just("0".to_owned()),
        1 => Just("-3".to_owned()),
        1 => Just("1000000000000".to_owned()),
        1 => Just("2.5".to_owned()),
    ]
}

fn beam() -> impl Strategy<Value = String> {
    (number(), number(), integer()).prop_map(|(l, a, n)| format!("[[beam]]\nlength = {l}\nangle_deg = {a}\nelements = {n}\n\n"))
}

fn scenario_text() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(beam(), 0..4),
        prop_oneof![
            6 => (number(), number()).prop_map(|(w, t)| format!("profile = \"spin-up\"\nomega_s = {w}\nt_s = {t}")),
            2 => number().prop_map(|w| format!("profile = \"constant\"\nomega_s = {w}")),
            1 => Just("profile = \"none\"".to_owned()),
            1 => number().prop_map(|w| format!("profile = \"wobble\"\nomega_s = {w}")),
            1 => (number(), number()).prop_map(|(a, b)| format!("profile = \"none\"\n[motion.hub]\nacceleration = [{a}, {b}]")),
        ],
        prop_oneof![4 => Just("0.1"), 2 => Just("0.5"), 1 => Just("0.003"), 1 => Just("-1"), 1 => Just("nan")],
        prop_oneof![4 => Just("0.001"), 2 => Just("0.01"), 1 => Just("0.0"), 1 => Just("0.7")],
        integer(),
        prop_oneof![
            4 => Just(""),
            2 => Just("stiffening = false\n"),
            2 => Just("models = [\"nonlinear\", \"reduced\"]\n"),
            1 => Just("models = [\"nonlinear\"]\nrho_infinity = 0.5\n"),
            1 => Just("rho_infinity = -0.5\n"),
            1 => Just("correction_modes = true\n"),
            1 => Just("models = []\n"),
            1 => Just("bogus = 1\n"),
        ],
    )
        .prop_map(|(beams, motion, t_end, dt, modes, extra)| {
            format!("{}[motion]\n{motion}\n\n[simulation]\nt_end = {t_end}\ndt = {dt}\nmodes = {modes}\n{extra}", beams.concat())
        })
}

/// Validates and, when the model is small enough to run in a moment, runs; says which.
fn check(text: &str) -> bool {
    let Ok(scenario) = Scenario::from_toml(text, Path::new("fuzz.toml"), "fuzz") else { return false };
    if scenario.dofs() * scenario.simulation.steps > 2_000_000 {
        return false;
    }
    if let Ok(result) = run(&scenario, &mut |_, _| {}) {
        for r in &result.responses {
            assert!(r.rows.iter().flatten().all(|x| x.is_finite()), "non-finite value in a result:\n{text}");
        }
    }
    true
}

/// The generator is not so hostile that nothing ever runs.
#[test]
fn a_fair_share_of_generated_scenarios_runs() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let ran = (0..200).filter(|_| check(&scenario_text().new_tree(&mut runner).unwrap().current())).count();
    eprintln!("{ran} of 200 generated scenarios ran");
    assert!(ran >= 20, "only {ran} of 200 generated scenarios ran");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, rng_seed: seed(), ..ProptestConfig::default() })]

    #[test]
    fn structured_scenarios_validate_or_run_without_panicking(text in scenario_text()) {
        check(&text);
    }


    #[test]
    fn garbled_text_is_an_error_not_a_panic(text in scenario_text(), cut in 0usize..400, junk in "[\\[\\]=\"#a-z0-9 \n.-]{0,20}") {
        let mut garbled = text.clone();
        garbled.truncate(cut.min(garbled.len()));
        garbled.push_str(&junk);
        check(&garbled);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, rng_seed: seed(), ..ProptestConfig::default() })]

    /// Through the binary: exit 0, 2 or 3, never a panic (101) or a signal.
    #[test]
    fn the_command_line_exits_0_2_or_3(text in scenario_text()) {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("fuzz.toml");
        std::fs::write(&file, &text).unwrap();
        let small = Scenario::from_toml(&text, &file, "fuzz").map(|s| s.dofs() * s.simulation.steps <= 2_000_000).unwrap_or(true);
        prop_assume!(small);
        let o = Command::new(env!("CARGO_BIN_EXE_flexbeam")).args(["run", file.to_str().unwrap(), "--out", dir.path().to_str().unwrap(), "-q"]).output().unwrap();
        let code = o.status.code();
        prop_assert!(matches!(code, Some(0) | Some(2) | Some(3)), "exit {code:?}: {}\n{text}", String::from_utf8_lossy(&o.stderr));
        if code == Some(2) {
            prop_assert!(String::from_utf8_lossy(&o.stderr).contains("fuzz.toml"));
        }
    }
}

/// Found by the property test above: a short, nearly collinear chain whose spectrum spans many
/// decades made the subspace iteration's first Ritz step singular (now M-orthonormalised).
#[test]
fn regression_short_chain_modal_analysis() {
    let text = "[[beam]]\nlength = 0.1\nangle_deg = 0.1\nelements = 4\n\n[[beam]]\nlength = 0.1\nangle_deg = 0.1\nelements = 4\n\n\
                [motion]\nprofile = \"none\"\n[motion.hub]\nacceleration = [0.1, 0.1]\n\n[simulation]\nt_end = 0.1\ndt = 0.001\nmodes = 5\n";
    let scenario = Scenario::from_toml(text, Path::new("regression.toml"), "regression").unwrap();
    let result = run(&scenario, &mut |_, _| {}).expect("modal analysis succeeds");
    assert_eq!(result.reduced.unwrap().basis.frequencies.len(), 5);
}

/// Found by the property test above: a spin of 1e300 rad/s made every matrix infinite. The time
/// grid must resolve the motion; this is bad input (exit 2), named by its key.
#[test]
fn regression_unresolvable_spin_is_refused() {
    let text = "[[beam]]\nlength = 0.1\nangle_deg = 0.1\nelements = 1\n\n[motion]\nprofile = \"spin-up\"\nomega_s = 1e300\nt_s = 0.1\n\n\
                [simulation]\nt_end = 0.1\ndt = 0.001\nmodes = 1\n";
    let err = Scenario::from_toml(text, Path::new("regression.toml"), "regression").unwrap_err().to_string();
    assert!(err.contains("simulation.dt") && err.contains("rad per step"), "{err}");
}
