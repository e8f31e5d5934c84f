//! Property tests over scenario text and values: every input gives a result or a clear error,
//! never a panic, a hang or a non-finite number in a result.

use std::path::Path;
use std::process::Command;

use proptest::prelude::*;
use proptest::test_runner::RngSeed;

use flexbeam::analysis::simulation::run;
use flexbeam::model::scenario::Scenario;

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
    (number(), number(), integer())
        .prop_map(|(l, a, n)| format!("[[beam]]\nlength = {l}\nangle_deg = {a}\nelements = {n}\n\n"))
}

fn scenario_text() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(beam(), 0..4),
        prop_oneof![
            6 => (number(), number()).prop_map(|(w, t)| format!("profile = \"spin-up\"\nomega_s = {w}\nt_s = {t}")),
            2 => number().prop_map(|w| format!("profile = \"constant\"\nomega_s = {w}")),
            1 => Just("profile = \"none\"".to_owned()),
            1 => number().prop_map(|w| format!("profile = \"wobble\"\nomega_s = {w}")),
            1 => (number(), number()).prop_map(|(a, b)| format!("profile = \"none\"\n[motion.hub]\nacceleration = \
                [{a}, {b}]")),
            2 => (number(), number()).prop_map(|(a, t)| format!("profile = \"slew\"\nangle_deg = {a}\nt_s = {t}")),
            1 => Just("profile = \"table\"\nfile = \"missing.csv\"".to_owned()),
        ],
        // The environment, damping and initial state: absent mostly, sometimes anything.
        prop_oneof![
            12 => Just(String::new()),
            1 => (number(), number()).prop_map(|(x, y)| format!("[environment]\ngravity = [{x}, {y}]\n")),
            1 => (number(), number()).prop_map(|(a, b)| format!("[damping]\nalpha = {a}\nbeta = {b}\n")),
            1 => number().prop_map(|r| format!("[damping]\nratio = {r}\n")),
            1 => Just("[initial]\nstate = \"static\"\n[environment]\ngravity = [0.0, -9.81]\n".to_owned()),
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
        .prop_map(|(beams, motion, environment, t_end, dt, modes, extra)| {
            format!(
                "{}[motion]\n{motion}\n\n{environment}[simulation]\nt_end = {t_end}\ndt = {dt}\nmodes = \
                {modes}\n{extra}",
                beams.concat()
            )
        })
}

/// Validates and, when the model is small enough to run in a moment, runs; true when it ran to
/// a result (ok or diverged, every value finite).
fn check(text: &str) -> bool {
    let Ok(scenario) = Scenario::from_toml(text, Path::new("fuzz.toml"), "fuzz") else { return false };
    if scenario.dofs() * scenario.simulation.steps > 2_000_000 {
        return false;
    }
    let Ok(result) = run(&scenario, &mut |_, _| {}) else { return false };
    for r in &result.responses {
        assert!(r.rows.iter().flatten().all(|x| x.is_finite()), "non-finite value in a result:\n{text}");
    }
    true
}

/// The hostile generator is not so hostile that nothing ever runs.
#[test]
fn a_fair_share_of_generated_scenarios_runs() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let ran = (0..200).filter(|_| check(&scenario_text().new_tree(&mut runner).unwrap().current())).count();
    eprintln!("{ran} of 200 generated scenarios ran");
    assert!(ran >= 20, "only {ran} of 200 generated scenarios ran");
}

/// A scenario every value of which is in range, so that it must validate and run: 1-3 beams of
/// 0.1-20 m (element lengths within the factor 1000 allowed), any angles, a spin-up or constant
/// spin to at most 20 rad/s, t_end a whole number of steps and of samples.
#[derive(Clone, Debug)]
struct Valid {
    beams: Vec<(f64, f64, usize)>,
    omega: f64,
    constant: bool,
    t_s: f64,
    steps: usize,
    sample_every: usize,
    modes: usize,
    nonlinear: bool,
    /// `[damping] ratio` and `[environment] gravity`, when given.
    damping_ratio: Option<f64>,
    gravity: Option<(f64, f64)>,
}

impl Valid {
    const DT: f64 = 1e-3;

    fn dofs(&self) -> usize {
        3 * self.beams.iter().map(|b| b.2).sum::<usize>()
    }

    /// The scenario text, with one value replaced by `bad` (or added, for a key not written).
    fn text(&self, bad: Option<&Bad>) -> String {
        let mut t = String::new();
        for (i, (l, a, n)) in self.beams.iter().enumerate() {
            t += "[[beam]]\n";
            for (key, value) in
                [("length", format!("{l:?}")), ("angle_deg", format!("{a:?}")), ("elements", n.to_string())]
            {
                let value = match bad.filter(|b| b.beam == Some(i) && b.key == key) {
                    Some(b) => b.value.to_owned(),
                    None => value,
                };
                t += &format!("{key} = {value}\n");
            }
            t += "\n";
        }
        let motion = if self.constant {
            format!("profile = \"constant\"\nomega_s = {:?}", self.omega)
        } else {
            format!("profile = \"spin-up\"\nomega_s = {:?}\nt_s = {:?}", self.omega, self.t_s)
        };
        let models = if self.nonlinear { "[\"full\", \"reduced\", \"nonlinear\"]" } else { "[\"full\", \"reduced\"]" };
        let t_end = self.steps as f64 * Self::DT;
        let sample_dt = self.sample_every as f64 * Self::DT;
        t += &format!(
            "[motion]\n{motion}\n\n[simulation]\nt_end = {t_end:?}\ndt = {:?}\nmodes = {}\nmodels = \
            {models}\n\n[output]\nsample_dt = {sample_dt:?}\n",
            Self::DT,
            self.modes
        );
        if let Some(ratio) = self.damping_ratio {
            t += &format!("\n[damping]\nratio = {ratio:?}\n");
        }
        if let Some((x, y)) = self.gravity {
            t += &format!("\n[environment]\ngravity = [{x:?}, {y:?}]\n");
        }
        // A bad value for a section key replaces the generated line, or is appended to its section.
        if let Some(b) = bad.filter(|b| b.beam.is_none()) {
            let (section, key) = b.key.split_once('.').unwrap();
            let header = format!("[{section}]\n");
            let start = t.find(&header).unwrap() + header.len();
            let end = t[start..].find("\n\n").map_or(t.len(), |e| start + e);
            let body: String = t[start..end]
                .lines()
                .filter(|l| !l.starts_with(&format!("{key} =")))
                .map(|l| format!("{l}\n"))
                .collect();
            t = format!("{}{body}{key} = {}{}", &t[..start], b.value, &t[end..]);
        }
        t
    }
}

fn valid() -> impl Strategy<Value = Valid> {
    (
        prop::collection::vec((0.1f64..20.0, -180.0f64..180.0, 1usize..5), 1..4),
        (0.1f64..20.0, any::<bool>(), 0.05f64..2.0),
        (1usize..400, 1usize..4, 1usize..4, prop::bool::weighted(0.15)),
        (prop::option::weighted(0.3, 0.0f64..0.5), prop::option::weighted(0.3, (-20.0f64..20.0, -20.0f64..20.0))),
    )
        .prop_map(
            |(beams, (omega, constant, t_s), (samples, sample_every, modes, nonlinear), (damping_ratio, gravity))| {
                Valid {
                    beams,
                    omega,
                    constant,
                    t_s,
                    steps: samples * sample_every,
                    sample_every,
                    modes,
                    nonlinear,
                    damping_ratio,
                    gravity,
                }
            },
        )
}

/// One value out of its range, and the key the error must name.
#[derive(Clone, Debug)]
struct Bad {
    /// `Some(k)`: a key of beam k (0-based); `None`: `key` is `section.key`.
    beam: Option<usize>,
    key: &'static str,
    value: &'static str,
}

impl Bad {
    /// The key as validation names it; a value of the wrong type is a TOML error, which names
    /// the key on its line.
    fn named(&self) -> String {
        match self.beam {
            _ if self.value.starts_with('"') && self.key != "motion.profile" && self.key != "output.recovery" => {
                "line".to_owned()
            }
            Some(k) => format!("beam[{}].{}", k + 1, self.key),
            None => self.key.to_owned(),
        }
    }
}

fn bad(beams: usize) -> impl Strategy<Value = Bad> {
    let beam_key = prop_oneof![
        Just(("length", "-1.0")),
        Just(("length", "nan")),
        Just(("elements", "0")),
        Just(("angle_deg", "inf")),
        Just(("length", "\"ten\""))
    ];
    let section_key = prop_oneof![
        Just(("motion.omega_s", "nan")),
        Just(("motion.omega_s", "-inf")),
        Just(("motion.profile", "\"wobble\"")),
        Just(("simulation.dt", "0.0")),
        Just(("simulation.dt", "-1e-3")),
        Just(("simulation.t_end", "inf")),
        Just(("simulation.modes", "0")),
        Just(("simulation.models", "[\"exact\"]")),
        Just(("simulation.rho_infinity", "1.5")),
        Just(("output.sample_dt", "0.0")),
        Just(("output.recovery", "\"cubic\"")),
    ];
    prop_oneof![
        (0..beams, beam_key).prop_map(|(k, (key, value))| Bad { beam: Some(k), key, value }),
        section_key.prop_map(|(key, value)| Bad { beam: None, key, value }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: seed(), ..ProptestConfig::default() })]

    /// In-range scenarios validate and run: every model gives its rows (one per sample, to
    /// t_end, or up to a divergence that names its cause), two columns per beam end, all finite.
    #[test]
    fn valid_scenarios_validate_and_run(v in valid()) {
        let text = v.text(None);
        let scenario = Scenario::from_toml(&text, Path::new("fuzz.toml"), "fuzz").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(scenario.dofs(), v.dofs());
        let result = run(&scenario, &mut |_, _| {}).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(result.responses.len(), if v.nonlinear { 3 } else { 2 });
        let samples = v.steps / v.sample_every + 1;
        for r in &result.responses {
            prop_assert_eq!(r.columns().len(), 1 + 5 * v.beams.len());
            prop_assert!(r.rows.iter().flatten().chain(r.loads.iter().flatten()).all(|x| x.is_finite()), "non-finite \
                value:\n{}", text);
            match &r.status {
                flexbeam::analysis::simulation::Status::Ok => prop_assert_eq!(r.rows.len(), samples, "{} \
                    rows\n{}", r.model, text),
                flexbeam::analysis::simulation::Status::Diverged { cause, .. } => prop_assert!(r.rows.len() < samples && !cause.is_empty(), "{}", text),
            }
        }
    }

    /// One value out of range in an otherwise valid scenario: refused, naming that key and the file.
    #[test]
    fn one_bad_value_is_refused_naming_its_key((v, bad) in valid().prop_flat_map(|v| { let n = v.beams.len(); (Just(v), bad(n)) })) {
        let text = v.text(Some(&bad));
        match Scenario::from_toml(&text, Path::new("fuzz.toml"), "fuzz") {
            Ok(_) => prop_assert!(false, "{} = {} was accepted:\n{}", bad.named(), bad.value, text),
            Err(e) => {
                let message = e.to_string();
                let key = bad.key.rsplit('.').next().unwrap();
                prop_assert!(message.contains("fuzz.toml") && message.contains(&bad.named()) && message.contains(key), "{} = {}: {}\n{}", bad.named(), bad.value, message, text);
            }
        }
    }

    /// Garbled text: an error or a result, never a panic or a non-finite number.
    #[test]
    fn garbled_text_is_an_error_not_a_panic(text in scenario_text(), cut in 0usize..400, junk in "[\\[\\]=\"#a-z0-9 \
        \n.-]{0,20}") {
        let mut garbled = text.clone();
        garbled.truncate(cut.min(garbled.len()));
        garbled.push_str(&junk);
        check(&garbled);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, rng_seed: seed(), ..ProptestConfig::default() })]

    /// Through the binary, the exact exit code: 2 when the library refuses the file (with the
    /// file named), 3 when a model diverges, 0 otherwise; never a panic (101) or a signal.
    #[test]
    fn the_command_line_exit_code_is_the_documented_one(text in scenario_text()) {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("fuzz.toml");
        std::fs::write(&file, &text).unwrap();
        let scenario = Scenario::from_toml(&text, &file, "fuzz");
        let small = scenario.as_ref().map(|s| s.dofs() * s.simulation.steps <= 2_000_000).unwrap_or(true);
        prop_assume!(small);
        let expected = match &scenario {
            Err(_) => 2,
            Ok(s) => match run(s, &mut |_, _| {}) {
                Ok(r) if r.responses.iter().all(|r| r.status == flexbeam::analysis::simulation::Status::Ok) => 0,
                Ok(_) => 3,
                Err(_) => 1,
            },
        };
        let o = Command::new(env!("CARGO_BIN_EXE_flexbeam")).args(["run", file.to_str().unwrap(), "--out", dir.path().to_str().unwrap(), "-q"]).output().unwrap();
        prop_assert_eq!(o.status.code(), Some(expected), "{}\n{}", String::from_utf8_lossy(&o.stderr), text);
        if expected == 2 {
            prop_assert!(String::from_utf8_lossy(&o.stderr).contains("fuzz.toml"));
        }
    }
}

/// Found by the property test above: a short, nearly collinear chain whose spectrum spans many
/// decades made the subspace iteration's first Ritz step singular (now M-orthonormalised).
#[test]
fn regression_short_chain_modal_analysis() {
    let text = "[[beam]]\nlength = 0.1\nangle_deg = 0.1\nelements = 4\n\n[[beam]]\nlength = 0.1\nangle_deg = \
        0.1\nelements = 4\n\n\
                [motion]\nprofile = \"none\"\n[motion.hub]\nacceleration = [0.1, 0.1]\n\n[simulation]\nt_end = \
                    0.1\ndt = 0.001\nmodes = 5\n";
    let scenario = Scenario::from_toml(text, Path::new("regression.toml"), "regression").unwrap();
    let result = run(&scenario, &mut |_, _| {}).expect("modal analysis succeeds");
    assert_eq!(result.reduced.unwrap().basis.frequencies.len(), 5);
}

/// Found by the property test above: a spin of 1e300 rad/s made every matrix infinite. The time
/// grid must resolve the motion; this is bad input (exit 2), named by its key.
#[test]
fn regression_unresolvable_spin_is_refused() {
    let text = "[[beam]]\nlength = 0.1\nangle_deg = 0.1\nelements = 1\n\n[motion]\nprofile = \"spin-up\"\nomega_s = \
        1e300\nt_s = 0.1\n\n\
                [simulation]\nt_end = 0.1\ndt = 0.001\nmodes = 1\n";
    let err = Scenario::from_toml(text, Path::new("regression.toml"), "regression").unwrap_err().to_string();
    assert!(err.contains("simulation.dt") && err.contains("rad per step"), "{err}");
}
