//! The paper's studies as commands (`compare`, `static`, `modes`): the files they write and the
//! numbers in them.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn flexbeam(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_flexbeam")).args(args).output().expect("flexbeam starts");
    assert_eq!(o.status.code(), Some(0), "flexbeam {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn shipped(name: &str) -> String {
    PathBuf::from(crate::common::REPO).join("scenarios").join(name).to_string_lossy().into_owned()
}

/// Rows of a CSV as header -> value maps.
fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let mut reader = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let headers: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    reader.records().map(|r| headers.iter().cloned().zip(r.unwrap().iter().map(str::to_owned)).collect()).collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key].parse().unwrap_or_else(|_| panic!("{key} = {:?} is not a number", row[key]))
}

/// A PNG that exists, carries the PNG signature and is not trivially small; its SVG too.
fn assert_figure(stem: &Path) {
    let png = std::fs::read(stem.with_extension("png")).unwrap_or_else(|e| panic!("{}: {e}", stem.display()));
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000, "{} is not a real PNG", stem.display());
    let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("<text"), "{} has no labelled SVG", stem.display());
}

#[test]
fn table2_reduced_is_faster_and_its_error_is_honest() {
    let out = tempfile::tempdir().unwrap();
    let printed = flexbeam(&["compare", "full-vs-reduced", "--out", out.path().to_str().unwrap()]);
    let rows = read_csv(&out.path().join("table2.csv"));
    let labels: Vec<&str> = rows.iter().map(|r| r["scenario"].as_str()).collect();
    assert_eq!(
        labels,
        [
            "straight_10m",
            "straight_5_5",
            "right_angle",
            "right_angle_10_2",
            "right_angle_10_2 (6 modes)",
            "right_angle_10_2 (3 modes + corrections)"
        ]
    );
    for r in &rows {
        // Medians measured side by side in this run; a ratio, not a fixed time.
        assert!(num(r, "speedup") > 1.0 && num(r, "reduced_s") < num(r, "full_s"), "{r:?}");
        assert!((num(r, "speedup") - num(r, "full_s") / num(r, "reduced_s")).abs() < 1e-6 * num(r, "speedup"));
    }
    let rel: Vec<f64> = rows.iter().map(|r| num(r, "rel_diff")).collect();
    // tests/data/README.md: 0.06 %, 0.06 %, 0.56 % with 3 modes; 4.9 % for 10 m + 2 m; six modes or two
    // corrections bring it under 0.1 %.
    assert!(rel[0] < 0.01 && rel[1] < 0.01 && rel[2] < 0.01, "{rel:?}");
    assert!((rel[3] - 0.049).abs() < 0.003, "10 m + 2 m with 3 modes: {}", rel[3]);
    assert!(rel[4] < 1e-3 && rel[5] < 1e-3, "{rel:?}");
    assert_eq!(rows[0]["full_dofs"], "60");
    assert!(rows.iter().all(|r| r["status"] == "ok" && r["diverged_at_s"].is_empty()), "{rows:?}");
    assert_eq!(rows[5]["reduced_modes"], "5");
    let md = std::fs::read_to_string(out.path().join("table2.md")).unwrap();
    assert!(md.contains("713.2 s") && md.contains("paper"), "the paper's times are shown, labelled");
    assert_eq!(md.lines().filter(|l| l.starts_with("| right_angle")).count(), 4);
    assert!(printed.contains("| straight_10m |"));
    assert_figure(&out.path().join("table2"));
    crate::common::assert_docs_block_is("table2", &md);
    crate::common::docs_say(&format!(
        "holds for its 10 m + 1 m case ({:.2} %), not for 10 m + 2 m ({:.1} %)",
        100.0 * rel[2],
        100.0 * rel[3]
    ));
    crate::common::docs_say(&format!("bring the error to {:.3} % and {:.3} %", 100.0 * rel[4], 100.0 * rel[5]));
}

#[test]
fn static_check_of_the_right_angle_case() {
    let out = tempfile::tempdir().unwrap();
    flexbeam(&["static", &shipped("right_angle.toml"), "--omega", "6", "--out", out.path().to_str().unwrap()]);
    let rows = read_csv(&out.path().join("right_angle/static.csv"));
    let by_model: HashMap<&str, &HashMap<String, String>> = rows.iter().map(|r| (r["model"].as_str(), r)).collect();
    // tests/data/README.md: K alone gives +0.257 m (tip force -21.6 N, tip moment 216 N m).
    let plain = num(by_model["K alone"], "beam1_end_v");
    assert!((plain - 0.257).abs() < 5e-4, "K alone: {plain}");
    // The stiffened static deflection is the centre of the steady oscillation, +0.124 m.
    let stiff = num(by_model["stiffened"], "beam1_end_v");
    assert!((stiff - 0.124).abs() < 1e-3, "stiffened: {stiff}");
    assert_eq!(by_model["unstiffened"]["stable"], "false", "6 rad/s is above the unstiffened critical speed");
    for (model, equation) in [("stiffened", "K + w^2 K_G - w^2 M"), ("unstiffened", "K - w^2 M"), ("K alone", "K")] {
        assert_eq!(by_model[model]["equation"], equation);
    }
    assert_eq!(by_model["stiffened"]["stable"], "true");
    assert!(out.path().join("right_angle/static.md").exists());
}

#[test]
fn modes_match_the_formulations_numbers_and_the_campbell_curve_crosses_zero_at_3_80() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().to_str().unwrap();
    flexbeam(&["modes", &shipped("straight_10m.toml"), "--sweep", "0:6:0.25", "--count", "3", "--out", dir]);
    let rows = read_csv(&out.path().join("straight_10m/modes.csv"));
    let freq = |model: &str, omega: f64, mode: &str, key: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| r["model"] == model && (num(r, "omega_rad_s") - omega).abs() < 1e-9 && r["mode"] == mode)
            .unwrap();
        num(r, key)
    };
    // Non-rotating: 3.798, 23.80, 66.64 rad/s (tests/data/README.md; half a unit of the last digit).
    for (mode, f, tol) in [("1", 3.798, 5e-4), ("2", 23.80, 5e-3), ("3", 66.64, 5e-3)] {
        let got = freq("stiffened", 0.0, mode, "frequency_rad_s");
        assert!((got - f).abs() < tol, "mode {mode} at rest: {got}");
    }
    // At 6 rad/s, stiffened, no Coriolis: 4.513 and 27.63 rad/s.
    assert!((freq("stiffened", 6.0, "1", "frequency_no_coriolis_rad_s") - 4.513).abs() < 5e-4);
    assert!((freq("stiffened", 6.0, "2", "frequency_no_coriolis_rad_s") - 27.63).abs() < 5e-3);
    // Unstiffened: the lowest signed frequency passes through zero between the sweep points
    // around the first natural frequency, 3.80 rad/s.
    let first: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r["model"] == "unstiffened" && r["mode"] == "1")
        .map(|r| (num(r, "omega_rad_s"), num(r, "frequency_no_coriolis_rad_s")))
        .collect();
    let crossing = first.windows(2).find(|w| w[0].1 > 0.0 && w[1].1 <= 0.0).expect("a zero crossing");
    assert!(crossing[0].0 <= 3.80 && crossing[1].0 >= 3.80, "crossing between {} and {}", crossing[0].0, crossing[1].0);
    let md = std::fs::read_to_string(out.path().join("straight_10m/modes.md")).unwrap();
    assert!(md.contains("unstiffened 3.7977 rad/s"), "critical speed stated: {md}");
    assert_figure(&out.path().join("straight_10m/campbell"));
}

/// Stability per mode, relative to the frequencies: on a fine right-angle mesh (80 + 8
/// elements, where the stiffest mode's |s| is about 1e6 1/s and the round-off in Re s about
/// 1e-6 of the lowest frequency) the stiffened model is stable at every speed, every mode's
/// growth rate exactly 0; the unstiffened one loses stability where its K_eff becomes singular
/// (the critical speed, computed by a separate eigenproblem), and only its first mode grows.
#[test]
fn modes_decide_stability_per_mode_relative_to_the_frequencies() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path();
    let text = std::fs::read_to_string(shipped("right_angle.toml"))
        .unwrap()
        .replace("elements = 20", "elements = 80")
        .replace("elements = 2\n", "elements = 8\n");
    let file = dir.join("fine_right_angle.toml");
    std::fs::write(&file, text.replace("name = \"right_angle\"", "name = \"fine_right_angle\"")).unwrap();
    let o = flexbeam(&[
        "modes",
        file.to_str().unwrap(),
        "--sweep",
        "0:10:1",
        "--count",
        "3",
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]);
    let json: serde_json::Value = serde_json::from_str(&o).unwrap();
    let critical = json["critical_speed_rad_s"]["unstiffened"].as_f64().unwrap();
    assert!((critical - 3.2025).abs() < 1e-3, "unstiffened critical speed {critical}");
    let rows = read_csv(&dir.join("fine_right_angle/modes.csv"));
    assert_eq!(rows.len(), 11 * 2 * 3);
    for r in &rows {
        let omega = num(r, "omega_rad_s");
        let growth = num(r, "growth_rate_1_s");
        let grows = r["model"] == "unstiffened" && r["mode"] == "1" && omega > critical;
        assert_eq!(r["stable"], (!grows).to_string(), "{r:?}");
        if grows {
            // A divergent mode of K_eff = K - omega^2 M grows at about sqrt(omega^2 - omega_c^2),
            // less what the Coriolis coupling to the stretch takes (within a quarter here).
            let estimate = (omega * omega - critical * critical).sqrt();
            assert!(
                growth > 0.75 * estimate && growth <= estimate * 1.01,
                "{r:?}: growth {growth} against about {estimate}"
            );
        } else {
            assert_eq!(growth, 0.0, "{r:?}: an undamped stable mode neither grows nor decays");
        }
    }
    let md = std::fs::read_to_string(dir.join("fine_right_angle/modes.md")).unwrap();
    assert!(md.contains("| 10 | unstiffened | no (mode 1 grows at "), "{md}");
    assert!(md.contains("| 10 | stiffened | yes |"), "{md}");
}

#[test]
fn stiffening_study_reports_the_unstiffened_divergence() {
    let out = tempfile::tempdir().unwrap();
    flexbeam(&["compare", "stiffening", &shipped("straight_10m.toml"), "--out", out.path().to_str().unwrap()]);
    let rows = read_csv(&out.path().join("straight_10m/stiffening.csv"));
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0]["status"], "ok");
    assert_eq!(rows[1]["status"], "diverged", "{:?}", rows[1]);
    let t = num(&rows[1], "diverged_at_s");
    assert!(t > 8.0 && t < 15.0, "diverged at {t}");
    assert!((num(&rows[0], "v_min_m") + 0.574).abs() < 1e-3);
    assert!((num(&rows[1], "critical_speed_rad_s") - 3.798).abs() < 1e-3);
    assert_figure(&out.path().join("straight_10m/stiffening"));
}

#[test]
fn mesh_and_time_step_studies_converge_at_their_orders() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().to_str().unwrap();
    flexbeam(&["compare", "elements", &shipped("straight_10m.toml"), "--elements", "2,4,8,16,32", "--out", dir]);
    let rows = read_csv(&out.path().join("straight_10m/elements.csv"));
    assert_eq!(rows.len(), 5);
    let diffs: Vec<f64> = rows.iter().map(|r| num(r, "max_abs_diff_to_finest_m")).collect();
    assert!(diffs.windows(2).all(|w| w[1] < w[0] || w[1] == 0.0), "differences fall with the mesh: {diffs:?}");
    // Hermite cubics: displacement error ~ h^4 in the asymptotic range.
    let order = num(&rows[2], "observed_order");
    assert!(order > 3.5 && order < 4.5, "mesh order {order}");
    let orders: Vec<f64> = rows.iter().filter_map(|r| r["observed_order"].parse().ok()).collect();
    let (lo, hi) = orders.iter().fold((f64::INFINITY, 0.0_f64), |(l, h), o| (l.min(*o), h.max(*o)));
    crate::common::docs_say(&format!("observed order {lo:.1}-{hi:.1}"));
    assert_figure(&out.path().join("straight_10m/elements"));
    assert_figure(&out.path().join("straight_10m/elements_convergence"));

    flexbeam(&["compare", "dt", &shipped("straight_10m.toml"), "--dt", "0.01,0.005,0.0025,0.00125", "--out", dir]);
    let rows = read_csv(&out.path().join("straight_10m/dt.csv"));
    assert_eq!(rows.len(), 4);
    // Newmark average acceleration is second order.
    let order = num(&rows[0], "observed_order");
    assert!((order - 2.0).abs() < 0.3, "time-step order {order}");
    assert_figure(&out.path().join("straight_10m/dt"));
}

#[test]
fn study_arguments_are_checked() {
    for args in [
        vec!["compare", "elements", "scenarios/straight_10m.toml", "--elements", "8,4"],
        vec!["compare", "dt", "scenarios/straight_10m.toml", "--dt", "0.003,0.001"],
        vec!["modes", "scenarios/straight_10m.toml", "--sweep", "5:1:1"],
        vec!["static", "scenarios/straight_10m.toml", "--omega", "nan"],
    ] {
        let o =
            Command::new(env!("CARGO_BIN_EXE_flexbeam")).current_dir(crate::common::REPO).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--") && !err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn accuracy_ladder_against_the_nonlinear_reference() {
    let out = tempfile::tempdir().unwrap();
    flexbeam(&["compare", "accuracy", &shipped("straight_10m.toml"), "--out", out.path().to_str().unwrap()]);
    let rows = read_csv(&out.path().join("straight_10m/accuracy.csv"));
    let find = |label: &str| rows.iter().find(|r| r["label"] == label).unwrap_or_else(|| panic!("no row {label}"));
    assert_eq!(rows[0]["model"], "nonlinear");
    assert_eq!(num(&rows[0], "rel_error"), 0.0);
    // The stiffened linear model sits within 0.1 % of the peak of the nonlinear one at 6 rad/s
    // (tests/data/README.md; measured 0.02 %), at every step size in the ladder.
    for r in rows.iter().filter(|r| r["label"].starts_with("full, stiffened")) {
        assert!(num(r, "rel_error") < 1e-3, "{}: {}", r["label"], r["rel_error"]);
    }
    let unstiffened = find("full, unstiffened, dt = 1e-3");
    assert_eq!(unstiffened["status"], "diverged", "{unstiffened:?}");
    assert!((num(unstiffened, "diverged_at_s") - 9.17).abs() < 0.05, "{unstiffened:?}");
    assert!(unstiffened["max_abs_error_m"].is_empty(), "no error is claimed for a diverged model");
    // More modes never make the reduced model much worse (25 % allows the wiggle between 5 and
    // 6 modes measured here), and three modes are within 0.2 %.
    let reduced: Vec<f64> = (1..=6).map(|m| num(find(&format!("reduced, {m} modes")), "rel_error")).collect();
    for w in reduced.windows(2) {
        assert!(w[1] <= 1.25 * w[0], "{reduced:?}");
    }
    assert!(reduced[2] < 2e-3, "{reduced:?}");
    let corrected = num(find("reduced, 3 modes + static corrections"), "rel_error");
    assert!(corrected < reduced[2], "static corrections help: {corrected} vs {}", reduced[2]);
    // The reference is extrapolated from 40-element runs at dt = 1e-3 and 5e-4, its step's error
    // from the pair at 2e-3 and 1e-3 (2.2e-8 m) and its mesh's from 20 elements (3.3e-8 m):
    // within 1e-7 of the peak (5.7e-8 m) without a finer run (the module's own test shows such
    // estimates bound the errors). Against it the nonlinear model on the scenario's own 20
    // elements is 8.3e-7 of the peak off at dt = 1e-3 and 3.2e-5 with rho_inf = 0.8 at
    // dt = 5e-3; bounds twice that.
    assert_eq!(rows[0]["label"], "nonlinear reference, 40 elements on beam 1, extrapolated from dt = 1e-3 and 5e-4");
    assert_eq!(rows[0]["runs"], "5", "three steps, two on half the mesh, no refinement");
    let reference_error = num(&rows[0], "reference_error_m");
    assert!(reference_error > 0.0 && reference_error < 5.74e-8, "reference's estimate {reference_error:e} m");
    let smallest = rows
        .iter()
        .filter_map(|r| r["max_abs_error_m"].parse::<f64>().ok())
        .filter(|e| *e > 0.0)
        .fold(f64::INFINITY, f64::min);
    // The reference resolves every row: a tenth of the smallest error, or 1e-7 of the 0.5738 m
    // peak.
    assert!(
        reference_error < (smallest / 10.0).max(1e-7 * 0.5738),
        "the reference resolves every row: {reference_error:e} m against {smallest:e} m"
    );
    for (label, measured) in
        [("nonlinear, 20 el, dt = 1e-3", 8.3e-7), ("nonlinear, 20 el, rho_inf = 0.8, dt = 5e-3", 3.2e-5)]
    {
        let r = find(label);
        assert!(r["status"] == "ok" && num(r, "rel_error") < 2.0 * measured, "{label}: {r:?}");
    }
    for r in &rows {
        assert!(num(r, "time_s") > 0.0 && r["runs"].parse::<usize>().unwrap() >= 1);
    }
    assert_figure(&out.path().join("straight_10m/accuracy"));
    crate::common::assert_docs_block_is(
        "accuracy",
        &std::fs::read_to_string(out.path().join("straight_10m/accuracy.md")).unwrap(),
    );
}

/// A file with an adaptive step: the reference and every rung but one are at fixed steps, so they
/// are those of the same file without it (an adaptive reference would have estimated its step's
/// error from two runs adapting to one tolerance); the adaptive run is its own rung.
#[test]
fn accuracy_of_an_adaptive_file_keeps_a_fixed_step_reference() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("straight_10m.toml"))
        .unwrap()
        .replace("t_end = 30.0", "t_end = 10.0")
        .replace("models = [\"full\", \"reduced\"]", "models = [\"full\", \"nonlinear\"]");
    let rows = |name: &str, extra: &str| {
        let file = dir.path().join(format!("{name}.toml"));
        std::fs::write(&file, text.replace("[simulation]\n", &format!("[simulation]\n{extra}"))).unwrap();
        let out = dir.path().join("out");
        flexbeam(&["compare", "accuracy", file.to_str().unwrap(), "--max-modes", "1", "--out", out.to_str().unwrap()]);
        read_csv(&out.join("straight_10m").join("accuracy.csv"))
    };
    let (fixed, adaptive) = (rows("fixed", ""), rows("adaptive", "step_tolerance = 1e-5\n"));
    assert_eq!(adaptive.len(), fixed.len() + 1);
    for (a, f) in adaptive.iter().zip(&fixed) {
        for key in ["label", "max_abs_error_m", "reference_error_m"] {
            assert_eq!(a[key], f[key], "{key}: {a:?} against {f:?}");
        }
    }
    let last = adaptive.last().unwrap();
    assert_eq!(last["label"], "nonlinear, 20 el, step_tolerance = 1e-5 m");
    // Measured 3.0e-7 m, the fixed 1e-3 s step's 3.4e-7: the mesh's error, well within the
    // tolerance.
    assert!(last["status"] == "ok" && num(last, "max_abs_error_m") < 1e-5, "{last:?}");
}

/// A diverging scenario in Table 2 is marked, not shown as a normal row: status `diverged` with
/// its time in the CSV, the status in the table and the figure's legend.
#[test]
fn table2_marks_a_diverging_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("straight_10m.toml"))
        .unwrap()
        .replace("stiffening = true", "stiffening = false");
    let file = dir.path().join("unstiffened.toml");
    std::fs::write(&file, text).unwrap();
    let printed =
        flexbeam(&["compare", "full-vs-reduced", file.to_str().unwrap(), "--out", dir.path().to_str().unwrap()]);
    let rows = read_csv(&dir.path().join("table2.csv"));
    assert_eq!(rows[0]["status"], "diverged");
    assert!(num(&rows[0], "diverged_at_s") > 8.0, "{:?}", rows[0]);
    assert!(printed.contains("diverged at t = "), "{printed}");
    let svg = std::fs::read_to_string(dir.path().join("table2.svg")).unwrap();
    assert!(svg.contains("cut short"), "the figure marks the diverged row");
}
