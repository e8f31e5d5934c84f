//! The command line as scripts see it: files, columns and exit codes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn flexbeam(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexbeam")).args(args).output().expect("flexbeam starts")
}

fn shipped(name: &str) -> String {
    PathBuf::from(crate::common::REPO).join("scenarios").join(name).to_string_lossy().into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A scenario file in `dir` with the given text.
fn write_scenario(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

const GOOD: &str = r#"
[[beam]]
length = 10.0
angle_deg = 0.0
elements = 4

[motion]
profile = "spin-up"
omega_s = 6.0
t_s = 15.0

[simulation]
t_end = 2.0
dt = 1.0e-3
"#;

#[test]
fn run_writes_the_documented_files_and_columns() {
    let out = tempfile::tempdir().unwrap();
    let o = flexbeam(&["run", &shipped("right_angle.toml"), "--out", out.path().to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "--quiet prints nothing");
    let folder = out.path().join("right_angle");
    for model in ["full", "reduced"] {
        let text = std::fs::read_to_string(folder.join(format!("{model}.csv"))).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,beam1_end_v,beam1_end_u,beam2_end_v,beam2_end_u,beam1_root_M,beam1_root_Q,beam1_root_N,beam2_root_M,beam2_root_Q,beam2_root_N"));
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 3001, "rows every 0.01 s from 0 to 30 s");
        let last: Vec<f64> = rows[3000].split(',').map(|x| x.parse().unwrap()).collect();
        assert!((last[0] - 30.0).abs() < 1e-9 && last.iter().all(|x| x.is_finite()));
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "right_angle");
    assert_eq!(summary["models"]["full"]["dofs"], 66);
    assert_eq!(summary["models"]["full"]["steps"], 30000);
    assert_eq!(summary["models"]["full"]["status"], "ok");
    assert_eq!(summary["models"]["reduced"]["modes"], 3);
    for key in ["assembly_s", "integration_s"] {
        assert!(summary["models"]["full"][key].as_f64().unwrap() >= 0.0);
    }
    let joint = &summary["models"]["full"]["points"]["beam1_end"];
    assert!((joint["v_min"].as_f64().unwrap() + 0.726).abs() < 2e-3, "{joint}");
    assert!(joint["t_of_max_abs_v"].as_f64().unwrap() > 6.0);
    let diff = summary["reduced_vs_full"]["beam1_end"].as_f64().unwrap();
    assert!(diff > 0.0 && diff < 0.01 * 0.726, "{diff}");
    let leftovers: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".flexbeam-"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary files remain");
}

#[test]
fn same_input_gives_byte_identical_csvs() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let file = write_scenario(a.path(), "s.toml", GOOD);
    for out in [&a, &b] {
        let o = flexbeam(&["run", &file, "--out", out.path().to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    for model in ["full.csv", "reduced.csv"] {
        let x = std::fs::read(a.path().join("s").join(model)).unwrap();
        let y = std::fs::read(b.path().join("s").join(model)).unwrap();
        assert!(x == y, "{model} differs between two runs");
    }
}

#[test]
fn bad_scenarios_exit_2_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, String, &str)] = &[
        ("unknown key", GOOD.replace("elements = 4", "elements = 4\nelemnts = 3"), "elemnts"),
        ("wrong type", GOOD.replace("length = 10.0", "length = \"ten\""), "length"),
        ("negative length", GOOD.replace("length = 10.0", "length = -10.0"), "beam[1].length"),
        ("zero elements", GOOD.replace("elements = 4", "elements = 0"), "beam[1].elements"),
        ("no beams", GOOD.replace("[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 4\n", ""), "beam"),
        ("unknown profile", GOOD.replace("\"spin-up\"", "\"sideways\""), "motion.profile"),
        ("nan", GOOD.replace("omega_s = 6.0", "omega_s = nan"), "motion.omega_s"),
        ("infinite", GOOD.replace("t_end = 2.0", "t_end = inf"), "simulation.t_end"),
        ("zero dt", GOOD.replace("dt = 1.0e-3", "dt = 0.0"), "simulation.dt"),
        ("modes above DOFs", GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\nmodes = 13"), "simulation.modes"),
        ("unknown model", GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\nmodels = [\"exact\"]"), "simulation.models"),
        (
            "spectral radius above 1",
            GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\nrho_infinity = 1.5"),
            "simulation.rho_infinity",
        ),
        ("absurd size", GOOD.replace("elements = 4", "elements = 1000000000"), "memory"),
        ("syntax", GOOD.replace("[motion]", "[motion"), "line"),
        ("missing motion", GOOD.replace("[motion]", "[motionx]"), "motion"),
        (
            "missing table",
            GOOD.replace(
                "profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0",
                "profile = \"table\"\nfile = \"slew.csv\"",
            ),
            "motion.file: cannot read",
        ),
        ("negative damping", format!("{GOOD}\n[damping]\nbeta = -1.0\n"), "damping.beta"),
        ("gravity of one number", format!("{GOOD}\n[environment]\ngravity = [9.81]\n"), "environment.gravity"),
        (
            "a step tolerance no model reads",
            GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\nstep_tolerance = 1e-6"),
            "simulation.step_tolerance: only the nonlinear model",
        ),
        (
            "a negative step tolerance",
            GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\nmodels = [\"nonlinear\"]\nstep_tolerance = -1e-6"),
            "simulation.step_tolerance: must be positive",
        ),
        (
            "a step tolerance with a hub body",
            GOOD.replace(
                "profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0",
                "profile = \"torque\"\ntorque_steps = [[0.0, 10.0]]",
            )
            .replace("[simulation]", "[hub]\ninertia = 5.0\n\n[simulation]")
            .replace("dt = 1.0e-3", "dt = 1.0e-3\nmodels = [\"nonlinear\"]\nstep_tolerance = 1e-6"),
            "simulation.step_tolerance: the adaptive step is not available with a hub body",
        ),
    ];
    for (what, text, key) in cases {
        let file = write_scenario(dir.path(), "bad.toml", text);
        let o = flexbeam(&["run", &file, "--out", dir.path().to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: exit status, stderr: {err}");
        assert!(
            err.contains("bad.toml") && err.contains(key),
            "{what}: message should name the file and {key:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(!dir.path().join("bad").exists(), "{what}: no results written");
    }
}

#[test]
fn unreadable_inputs_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.toml");
    let o = flexbeam(&["run", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("missing.toml"), "{}", stderr(&o));
    let o = flexbeam(&["run", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("directory"), "{}", stderr(&o));
    let o = flexbeam(&["frobnicate"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn divergence_exits_3_and_keeps_the_rows_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = GOOD.replace("t_end = 2.0", "t_end = 15.0").replace("dt = 1.0e-3", "dt = 1.0e-3\nstiffening = false");
    let file = write_scenario(dir.path(), "unstiff.toml", &text);
    let o = flexbeam(&["run", &file, "--out", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("diverged at t =") && stdout.contains("no stiffening"), "{stdout}");
    let csv = std::fs::read_to_string(dir.path().join("unstiff/full.csv")).unwrap();
    let rows = csv.lines().count() - 1;
    assert!(rows > 800 && rows < 1500, "{rows} rows kept");
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("unstiff/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["models"]["full"]["status"], "diverged");
    assert_eq!(summary["models"]["full"]["code"], "statically_unstable");
    assert!(summary["models"]["full"]["diverged_at_s"].as_f64().unwrap() > 8.0);
}

#[test]
fn unwritable_output_exits_1_with_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_scenario(dir.path(), "s.toml", GOOD);
    let blocker = dir.path().join("not_a_dir");
    std::fs::write(&blocker, "a file where the results folder should be").unwrap();
    let o = flexbeam(&["run", &file, "--out", blocker.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("not_a_dir"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&blocker).unwrap(), "a file where the results folder should be");
}

#[test]
fn a_failed_write_leaves_earlier_results_intact() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_scenario(dir.path(), "s.toml", GOOD);
    let out = dir.path().join("out");
    let o = flexbeam(&["run", &file, "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0));
    let earlier = std::fs::read(out.join("s/full.csv")).unwrap();
    // Something in the way of one result file: the run must fail before touching the others.
    std::fs::remove_file(out.join("s/summary.json")).unwrap();
    std::fs::create_dir(out.join("s/summary.json")).unwrap();
    let changed = write_scenario(dir.path(), "s.toml", &GOOD.replace("omega_s = 6.0", "omega_s = 5.0"));
    let o = flexbeam(&["run", &changed, "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("summary.json"), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("s/full.csv")).unwrap(), earlier, "earlier results intact");
    let leftovers = std::fs::read_dir(out.join("s"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".flexbeam-"))
        .count();
    assert_eq!(leftovers, 0, "temporary files removed");
}

#[test]
fn an_interrupted_run_leaves_no_result_file() {
    let dir = tempfile::tempdir().unwrap();
    // A long run (several seconds), interrupted after half a second.
    let text = GOOD.replace("t_end = 2.0", "t_end = 3000.0").replace("elements = 4", "elements = 40");
    let file = write_scenario(dir.path(), "long.toml", &text);
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
        .args(["run", &file, "--out", out.to_str().unwrap(), "-q"])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    // SIGTERM (a cancelled CI job; Ctrl-C's SIGINT acts the same, flexbeam handles neither):
    // a shell without job control starts background jobs with SIGINT ignored, and the child
    // would inherit that, so SIGINT would not test anything there.
    let killed = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run was interrupted");
    let files: Vec<String> = std::fs::read_dir(out.join("long"))
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    assert!(files.iter().all(|f| f.starts_with(".flexbeam-")), "no result file, complete or partial: {files:?}");
}

#[test]
fn auto_run_reports_its_choices() {
    let out = tempfile::tempdir().unwrap();
    let file = PathBuf::from(crate::common::REPO).join("scenarios/auto/straight_10m_auto.toml");
    let o = flexbeam(&["run", file.to_str().unwrap(), "--out", out.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("auto model for tolerance 1e-3")
            && stdout.contains("the tolerance is met: the reduced model, estimated"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("straight_10m_auto/summary.json")).unwrap())
            .unwrap();
    let choices = summary["auto"]["choices"].as_array().unwrap();
    let whats: Vec<&str> = choices.iter().map(|c| c["what"].as_str().unwrap()).collect();
    assert_eq!(whats, ["elements", "stiffening", "modes", "dt", "model"]);
    assert!(choices.iter().all(|c| !c["reason"].as_str().unwrap().is_empty()));
    assert_eq!(summary["auto"]["meets_tolerance"], true);
    let plan = flexbeam(&["plan", file.to_str().unwrap()]);
    assert_eq!(plan.status.code(), Some(0));
    let not_auto = flexbeam(&["plan", &shipped("straight_10m.toml")]);
    assert_eq!(not_auto.status.code(), Some(2));
}

/// Killed (SIGKILL, no chance to clean up) at the moment a result file first appears, the run
/// leaves that file complete: results are written to a temporary file and renamed into place, so
/// a reader never sees a partial CSV. (A run writing the file in place would be caught here with
/// a few of its 2e6 rows.)
#[test]
fn a_run_killed_while_it_writes_leaves_each_result_complete() {
    let dir = tempfile::tempdir().unwrap();
    // 2e6 samples of a one-element beam: a 35 MB CSV that takes a while to write.
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 1\n\n[motion]\nprofile = \"constant\"\nomega_s \
        = 1.0\n\n\
                [simulation]\nt_end = 2000.0\ndt = 1e-3\nmodels = [\"full\"]\nmodes = 1\n\n[output]\nsample_dt = \
                    1e-3\n";
    let file = write_scenario(dir.path(), "big.toml", text);
    let out = dir.path().join("out");
    let result = out.join("big/full.csv");
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexbeam"))
        .args(["run", &file, "--out", out.to_str().unwrap(), "-q"])
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let mut appeared = false;
    while start.elapsed() < std::time::Duration::from_secs(120) {
        if result.exists() {
            appeared = true;
            break;
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
    child.kill().ok();
    child.wait().unwrap();
    assert!(appeared, "full.csv appeared while the run was going");
    let text = std::fs::read_to_string(&result).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2_000_002, "header and every sample, none missing");
    let last: Vec<f64> = lines[lines.len() - 1].split(',').map(|x| x.parse().unwrap()).collect();
    assert!(text.ends_with('\n') && last.len() == 6 && last[0] == 2000.0, "the last row is t = 2000 s: {last:?}");
}

/// The progress bar is for people: drawn on a terminal (here a pseudo-terminal made by
/// `script`), and absent from a pipe, where stderr holds nothing but errors.
#[test]
fn the_progress_bar_is_drawn_on_a_terminal_and_silent_in_a_pipe() {
    let dir = tempfile::tempdir().unwrap();
    // A run of a second or so: long enough for the bar to be drawn.
    let text = GOOD.replace("t_end = 2.0", "t_end = 200.0").replace("elements = 4", "elements = 20");
    let file = write_scenario(dir.path(), "s.toml", &text);
    let out = dir.path().join("out");
    let piped = flexbeam(&["run", &file, "--out", out.to_str().unwrap()]);
    assert_eq!(piped.status.code(), Some(0), "{}", stderr(&piped));
    assert!(piped.stderr.is_empty(), "nothing on stderr in a pipe: {:?}", stderr(&piped));
    assert!(String::from_utf8_lossy(&piped.stdout).contains("lateral deflection"), "the table is printed");
    let command = format!("{} run {file} --out {}", env!("CARGO_BIN_EXE_flexbeam"), out.to_str().unwrap());
    let terminal =
        Command::new("script").args(["-qec", &command, "/dev/null"]).output().expect("script (util-linux) runs");
    assert_eq!(terminal.status.code(), Some(0), "{}", String::from_utf8_lossy(&terminal.stdout));
    let screen = String::from_utf8_lossy(&terminal.stdout);
    assert!(
        screen.contains("steps") && screen.contains("full") && screen.contains("[="),
        "a progress bar on the terminal: {screen:?}"
    );
}

/// `export` writes the full model's matrices for other tools (`bench/peers.py` reads them):
/// read back, they are the model, checked against closed forms for the 10 m cantilever
/// (20 elements, node n >= 1 owning DOFs 3 (n - 1) + (u, v, phi)).
#[test]
fn exported_matrices_read_back_as_the_cantilever() {
    use nalgebra::{DMatrix, DVector};
    let out = tempfile::tempdir().unwrap();
    let o = flexbeam(&["export", &shipped("straight_10m.toml"), "--out", out.path().to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("straight_10m/matrices.json")).unwrap()).unwrap();
    let n = json["dofs"].as_u64().unwrap() as usize;
    assert_eq!(n, 60);
    // Sparse coordinate form: (i, j, v) triplets, 0-based.
    let matrix = |m: &serde_json::Value| {
        assert_eq!((m["rows"].as_u64(), m["cols"].as_u64()), (Some(n as u64), Some(n as u64)));
        let mut d = DMatrix::zeros(n, n);
        for ((i, j), v) in
            m["i"].as_array().unwrap().iter().zip(m["j"].as_array().unwrap()).zip(m["v"].as_array().unwrap())
        {
            d[(i.as_u64().unwrap() as usize, j.as_u64().unwrap() as usize)] += v.as_f64().unwrap();
        }
        d
    };
    let vector = |v: &serde_json::Value| DVector::from_fn(n, |i, _| v[i].as_f64().unwrap());
    let (m, g, k) = (matrix(&json["mass"]), matrix(&json["gyroscopic"]), matrix(&json["stiffness"]));
    assert!(
        (&m - m.transpose()).abs().max() < 1e-12
            && (&k - k.transpose()).abs().max() < 1e-6
            && (&g + g.transpose()).abs().max() < 1e-12
    );
    let (rho, ei, l) = (1.2_f64, 14000.0_f64, 10.0_f64);
    let h = l / 20.0;
    let tip = n - 3;
    // The DOF map: the tip node's (u, v, phi) are the last three DOFs, at x = 10 m.
    assert_eq!(json["dof_map"][tip + 1], serde_json::json!({"node": 20, "component": "v"}));
    assert_eq!(json["nodes"][20], serde_json::json!([10.0, 0.0]));
    // A tip force P: v = P L^3 / (3 EI), phi = P L^2 / (2 EI), exact for Hermite elements.
    let mut force = DVector::zeros(n);
    force[tip + 1] = 100.0;
    let x = k.clone().lu().solve(&force).unwrap();
    assert!((x[tip + 1] - 100.0 * l.powi(3) / (3.0 * ei)).abs() < 1e-9 * x[tip + 1], "tip deflection {}", x[tip + 1]);
    assert!((x[tip + 2] - 100.0 * l.powi(2) / (2.0 * ei)).abs() < 1e-9 * x[tip + 2], "tip rotation {}", x[tip + 2]);
    // The unit inertia loads: a_A2 = 1 loads the beam with -rho per metre transversely, so the
    // tip sags by -rho L^4 / (8 EI) (exact at the nodes with consistent loads); a_A1 = 1 pulls
    // every node axially, -rho (L - h/2) in all (the clamped root takes the rest).
    let loads: Vec<DVector<f64>> = (0..4).map(|j| vector(&json["loads"][j])).collect();
    let sag = k.clone().lu().solve(&loads[1]).unwrap()[tip + 1];
    assert!((sag + rho * l.powi(4) / (8.0 * ei)).abs() < 1e-9 * sag.abs(), "uniform-load sag {sag}");
    let axial: f64 = (0..20).map(|node| loads[0][3 * node]).sum();
    assert!((axial + rho * (l - h / 2.0)).abs() < 1e-12, "axial load {axial}");
    // The mass: a unit transverse translation of the free nodes moves every element rigidly but
    // the root one, where v = 3 xi^2 - 2 xi^3: kinetic mass rho (L - h) + rho h 13/35.
    let translation = DVector::from_fn(n, |i, _| if i % 3 == 1 { 1.0 } else { 0.0 });
    let mass = (translation.transpose() * &m * &translation)[(0, 0)];
    let exact = rho * (l - h) + rho * h * 13.0 / 35.0;
    assert!((mass - exact).abs() < 1e-12 * exact, "translational mass {mass} kg vs {exact} kg");
    // The centrifugal geometric stiffness (the omega^2 term) is symmetric and stiffens bending.
    let kg = matrix(&json["geometric"][3]);
    assert!((&kg - kg.transpose()).abs().max() < 1e-9);
    let bend = DVector::from_fn(n, |i, _| if i % 3 == 1 { ((i / 3 + 1) as f64 * h / l).powi(2) } else { 0.0 });
    assert!((bend.transpose() * &kg * &bend)[(0, 0)] > 0.0, "tension stiffens");
}

/// What scripts rely on, each once found broken: result files with a normal file's
/// permissions, a run's folder holding exactly its results, messages said once, negative spin
/// rates accepted, counts of 0 refused, a sample interval that misses t_end refused.
#[test]
fn the_command_line_keeps_its_word() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let file = write_scenario(dir.path(), "s.toml", GOOD);
    let o = flexbeam(&["run", &file, "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // 0666 less the umask (0022 under CI and cargo), never tempfile's 0600.
    let mode = std::fs::metadata(out.join("s/full.csv")).unwrap().permissions().mode() & 0o777;
    assert!(mode & 0o044 != 0, "full.csv is readable by others: mode {mode:o}");
    // A second run with one model: the first run's reduced.csv is gone.
    let one = write_scenario(dir.path(), "s.toml", &GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\nmodels = [\"full\"]"));
    let o = flexbeam(&["run", &one, "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut files: Vec<String> = std::fs::read_dir(out.join("s"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["full.csv", "summary.json"]);
    // reduced_vs_full is there exactly when both models ran (README).
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("s/summary.json")).unwrap()).unwrap();
    assert!(summary.get("reduced_vs_full").is_none() && summary["models"].as_object().unwrap().len() == 1, "{summary}");

    // Three models: each is measured against the most accurate one that ran (README), and the
    // numbers are the largest |difference| of the CSV columns written beside them.
    let three = write_scenario(
        dir.path(),
        "s.toml",
        &GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\nmodels = [\"reduced\", \"full\", \"nonlinear\"]"),
    );
    let o = flexbeam(&["run", &three, "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("s/summary.json")).unwrap()).unwrap();
    let column = |model: &str| -> Vec<f64> {
        let text = std::fs::read_to_string(out.join(format!("s/{model}.csv"))).unwrap();
        text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect()
    };
    let mut keys: Vec<&str> = summary
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .filter(|k| k.contains("_vs_") && !k.ends_with("_relative"))
        .collect();
    keys.sort();
    assert_eq!(keys, ["full_vs_nonlinear", "reduced_vs_full", "reduced_vs_nonlinear"], "{summary}");
    for (a, b) in [("reduced", "full"), ("reduced", "nonlinear"), ("full", "nonlinear")] {
        let (x, y) = (column(a), column(b));
        let largest = x.iter().zip(&y).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        let written = summary[format!("{a}_vs_{b}")]["beam1_end"].as_f64().unwrap();
        // The CSVs hold ten significant digits.
        assert!(
            (written - largest).abs() <= 1e-9 * y.iter().fold(0.0_f64, |m, v| m.max(v.abs())) + 1e-12,
            "{a} vs {b}: {written} against {largest}"
        );
        let peak = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let relative = summary[format!("{a}_vs_{b}_relative")]["beam1_end"].as_f64().unwrap();
        assert!((relative - written / peak).abs() <= 1e-6 * relative, "{a} vs {b}: relative {relative}");
        assert!(written > 0.0, "{a} and {b} are different models");
    }
    let printed =
        String::from_utf8_lossy(&flexbeam(&["run", &three, "--out", out.to_str().unwrap()]).stdout).into_owned();
    for line in ["reduced vs full, largest", "reduced vs nonlinear, largest", "full vs nonlinear, largest"] {
        assert!(printed.contains(line), "printed summary lacks {line:?}: {printed}");
    }

    for (args, once) in [
        (vec!["run", "nosuch.toml"], "No such file or directory"),
        (vec!["run", dir.path().to_str().unwrap()], "is a directory"),
        (vec!["run", &file, "--out", file.as_str(), "-q"], "is not a folder"),
    ] {
        let o = flexbeam(&args);
        let err = stderr(&o);
        assert_eq!(err.matches(once).count(), 1, "{args:?}: said once: {err}");
    }

    // Negative spin rates are numbers, not flags; each static run adds its rows to static.csv.
    for omega in ["-6", "3"] {
        let o = flexbeam(&["static", &file, "--omega", omega, "--out", out.to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(0), "--omega {omega}: {}", stderr(&o));
    }
    let table = std::fs::read_to_string(out.join("s/static.csv")).unwrap();
    let omegas: Vec<f64> = table.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    assert_eq!(omegas, [-6.0, -6.0, -6.0, 3.0, 3.0, 3.0], "{table}");
    let o = flexbeam(&["modes", &file, "--omega", "-2", "--count", "2", "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    for args in
        [vec!["compare", "accuracy", file.as_str(), "--max-modes", "0"], vec!["modes", file.as_str(), "--count", "0"]]
    {
        let o = flexbeam(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: 0 is refused");
        assert!(stderr(&o).contains("at least 1"), "{}", stderr(&o));
    }

    let uneven = write_scenario(
        dir.path(),
        "uneven.toml",
        &GOOD.replace("dt = 1.0e-3", "dt = 1.0e-3\n[output]\nsample_dt = 0.007"),
    );
    let o = flexbeam(&["run", &uneven, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("output.sample_dt") && stderr(&o).contains("t_end"), "{}", stderr(&o));

    // A time step that does not divide the sample interval is named as such, with the file.
    let o = flexbeam(&["compare", "dt", &file, "--dt", "0.01,0.004", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("s.toml: --dt: 0.004 s does not divide output.sample_dt = 0.01 s"), "{}", stderr(&o));

    // An output "folder" that is a file is refused before the study runs, naming it.
    let o = flexbeam(&["compare", "full-vs-reduced", &file, "--out", file.as_str()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("s.toml is not a folder"), "{}", stderr(&o));
    assert!(!out.join("table2.csv").exists());

    // Every command's --help describes FILE and --out; compare lists all its studies.
    for command in ["run", "plan", "static", "modes", "export"] {
        let help = String::from_utf8_lossy(&flexbeam(&[command, "--help"]).stdout)
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        assert!(help.contains("<FILE> Scenario file (TOML)"), "{command} --help: {help}");
        assert!(command == "plan" || help.contains("--out <OUT> Results folder"), "{command} --help: {help}");
    }
    let help = String::from_utf8_lossy(&flexbeam(&["compare", "--help"]).stdout).into_owned();
    for study in ["full-vs-reduced", "stiffening", "elements", "accuracy", "dt"] {
        assert!(help.contains(study), "compare --help lists {study}: {help}");
    }
}

/// The example CI script runs a scenario and checks it against the committed golden results:
/// exit 0. A golden value moved beyond the tolerance, or a column taken away, is exit 5 with
/// the column and time named.
#[test]
fn the_example_ci_script_checks_against_golden_results() {
    let script = PathBuf::from(crate::common::REPO).join("examples/ci-check.sh");
    let o = Command::new("bash").arg(&script).env("FLEXBEAM", env!("CARGO_BIN_EXE_flexbeam")).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("check passed"));

    let dir = tempfile::tempdir().unwrap();
    let golden = PathBuf::from(crate::common::REPO).join("examples/golden/right_angle");
    let o = flexbeam(&["run", &shipped("right_angle.toml"), "--out", dir.path().to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0));
    let moved = dir.path().join("moved");
    std::fs::create_dir(&moved).unwrap();
    for f in ["reduced.csv", "summary.json"] {
        std::fs::copy(golden.join(f), moved.join(f)).unwrap();
    }
    // beam1_end_v at t = 10 s (row 1001) moved by 1 mm; beam2_end_u taken away.
    let text = std::fs::read_to_string(golden.join("full.csv")).unwrap();
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut cells: Vec<String> = l.split(',').map(str::to_owned).collect();
            if i == 1001 {
                cells[1] = format!("{:e}", cells[1].parse::<f64>().unwrap() + 1e-3);
            }
            cells.truncate(4);
            cells.join(",")
        })
        .collect();
    std::fs::write(moved.join("full.csv"), lines.join("\n") + "\n").unwrap();
    let ours = dir.path().join("right_angle");
    let o = flexbeam(&["check", ours.to_str().unwrap(), "--against", moved.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.contains("OUT full.csv: beam1_end_v at t = 10 s"), "{printed}");
    // The results have a column the golden file lacks: not a failure. A looser tolerance passes.
    let o = flexbeam(&["check", ours.to_str().unwrap(), "--against", moved.to_str().unwrap(), "--atol", "2e-3"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
    // A column of the golden results missing from ours is a failure that names it.
    let o = flexbeam(&["check", moved.to_str().unwrap(), "--against", ours.to_str().unwrap(), "--atol", "2e-3"]);
    assert_eq!(o.status.code(), Some(5));
    assert!(String::from_utf8_lossy(&o.stdout).contains("full.csv: column beam2_end_u is missing"));
    let o = flexbeam(&["check", ours.to_str().unwrap(), "--against", dir.path().join("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "a golden folder that is not there is bad input");
}

/// `--json` on run, plan, static, modes and check: stdout is one JSON document and nothing
/// else, the human text goes to stderr.
#[test]
fn json_on_stdout_and_the_human_text_on_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let file = write_scenario(dir.path(), "s.toml", GOOD);
    let auto = PathBuf::from(crate::common::REPO).join("scenarios/auto/straight_10m_auto.toml");
    let results = dir.path().join("s");
    let results = results.to_str().unwrap();
    for args in [
        vec!["run", file.as_str(), "--out", out, "--json"],
        vec!["static", file.as_str(), "--out", out, "--json"],
        vec!["modes", file.as_str(), "--count", "2", "--out", out, "--json"],
        vec!["plan", auto.to_str().unwrap(), "--json"],
        vec!["check", results, "--against", results, "--json"],
    ] {
        let o = flexbeam(&args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        let value: serde_json::Value = serde_json::from_slice(&o.stdout)
            .unwrap_or_else(|e| panic!("{args:?}: stdout is not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)));
        assert!(!stderr(&o).is_empty(), "{args:?}: the human text is on stderr");
        match args[0] {
            "run" => assert_eq!(value["models"]["full"]["status"], "ok"),
            "static" => assert_eq!(value["models"][0]["model"], "stiffened"),
            "modes" => assert!(value["spectra"][0]["frequency_rad_s"][0].as_f64().unwrap() > 3.7),
            "plan" => assert_eq!(value["meets_tolerance"], true),
            _ => assert_eq!(value["passed"], true),
        }
    }
    // The run's JSON is summary.json.
    let o = flexbeam(&["run", &file, "--out", out, "--json", "-q"]);
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s/summary.json")).unwrap()).unwrap();
    assert_eq!(printed, written);
    assert!(o.stderr.is_empty(), "--quiet: nothing on stderr");
}

/// The 2000-element model exports in a moment (sparse, a few MB), where dense matrices would
/// have needed gigabytes.
#[test]
fn export_of_a_large_model_is_sparse() {
    let out = tempfile::tempdir().unwrap();
    let file = PathBuf::from(crate::common::REPO).join("scenarios/hard/size_2000.toml");
    let o = flexbeam(&["export", file.to_str().unwrap(), "--out", out.path().to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let bytes = std::fs::metadata(out.path().join("size_2000/matrices.json")).unwrap().len();
    assert!(bytes < 20_000_000, "{bytes} bytes");
}

/// `sweep`: one row per grid point in grid order, a bad point is a row with its message, the
/// numbers are those of a plain run of that point, the rows do not depend on the number of jobs,
/// and shards merged give the same bytes as one run.
#[test]
fn sweep_rows_shards_and_merge() {
    let dir = tempfile::tempdir().unwrap();
    let base = write_scenario(dir.path(), "s.toml", GOOD);
    let out = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let sets = ["--set", "motion.omega_s=2:6:2", "--set", "beam[1].length=5,-1,10"];
    let sweep = |extra: &[&str], to: &str| {
        let mut args = vec!["sweep", base.as_str()];
        args.extend(sets);
        args.extend(extra);
        args.extend(["--out", to]);
        let o = flexbeam(&args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(o.stderr.is_empty(), "silent on stderr in a pipe: {}", stderr(&o));
        std::fs::read(PathBuf::from(to).join("s/sweep.csv")).unwrap()
    };
    let one = sweep(&["--jobs", "1", "-q"], &out("one"));
    let two = sweep(&["--jobs", "2", "-q"], &out("two"));
    assert!(one == two, "sweep.csv does not depend on the number of jobs");
    let text = String::from_utf8(one.clone()).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.splitn(11, ',').collect()).collect();
    // point, omega_s, length, status, model, diverged_at_s, beam1_end v min/max/late mean,
    // lowest frequency, message.
    assert_eq!(rows.len(), 9, "3 x 3 points");
    assert_eq!((rows[1][1], rows[1][2]), ("2", "-1"), "the first parameter varies slowest");
    assert_eq!(rows[1][3], "invalid");
    assert!(rows[1][10].contains("beam[1].length") && rows[1][10].contains("must be positive"), "{:?}", rows[1]);
    // Point 5 (omega_s = 4, 10 m) is the base scenario at 4 rad/s: its row is a plain run's.
    let plain = write_scenario(dir.path(), "p.toml", &GOOD.replace("omega_s = 6.0", "omega_s = 4.0"));
    let o = flexbeam(&["run", &plain, "--out", &out("plain"), "--json", "-q"]);
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let v_min: f64 = rows[5][6].parse().unwrap();
    assert_eq!((rows[5][3], rows[5][4]), ("ok", "full"));
    // (sweep.csv has ten significant digits)
    assert!(
        (v_min - summary["models"]["full"]["points"]["beam1_end"]["v_min"].as_f64().unwrap()).abs()
            < 1e-9 * v_min.abs(),
        "{:?}",
        rows[5]
    );
    // The lowest rotating frequency at the final spin (the spin-up's rate at t_end = 2 s) is
    // modes' first there (with Coriolis).
    let (os, ts, t) = (4.0_f64, 15.0_f64, 2.0_f64);
    let final_spin = os / ts * (t - ts / (2.0 * std::f64::consts::PI) * (2.0 * std::f64::consts::PI * t / ts).sin());
    let o = flexbeam(&[
        "modes",
        &plain,
        "--omega",
        &final_spin.to_string(),
        "--count",
        "1",
        "--out",
        &out("plain"),
        "--json",
        "-q",
    ]);
    let modes: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f: f64 = rows[5][9].parse().unwrap();
    assert!((f - modes["spectra"][0]["frequency_rad_s"][0].as_f64().unwrap()).abs() < 1e-9 * f);
    // Shards, merged, are the single run byte for byte; the timings are kept apart.
    for i in 1..=3 {
        let shard = format!("{i}/3");
        sweep(&["--shard", &shard, "-q"], &out(&format!("shard{i}")));
    }
    let shards: Vec<String> = (1..=3).map(|i| out(&format!("shard{i}/s"))).collect();
    let mut args = vec!["sweep", "--merge"];
    args.extend(shards.iter().map(String::as_str));
    let merged = out("merged");
    args.extend(["--out", merged.as_str(), "-q"]);
    let o = flexbeam(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::read(dir.path().join("merged/s/sweep.csv")).unwrap() == one, "merged shards = one run");
    assert_eq!(std::fs::read_to_string(dir.path().join("merged/s/sweep_times.csv")).unwrap().lines().count(), 10);
    // Two varying parameters: a heat map (PNG and SVG); the invalid points are cells of their own.
    let svg = std::fs::read_to_string(dir.path().join("one/s/sweep.svg")).unwrap();
    assert!(
        svg.contains("largest |v| of any beam end") && svg.contains("motion.omega_s") && svg.contains("beam[1].length"),
        "heat map labelled"
    );
    assert!(std::fs::read(dir.path().join("one/s/sweep.png")).unwrap().starts_with(b"\x89PNG"));
    // An incomplete merge is refused, naming what is missing.
    let o = flexbeam(&["sweep", "--merge", &shards[0], &shards[1], "--out", &merged]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("of the 9 points"), "{}", stderr(&o));
    for bad in [
        vec!["sweep", base.as_str()],
        vec!["sweep", base.as_str(), "--set", "motion.omega_s"],
        vec!["sweep", base.as_str(), "--set", "a=1", "--shard", "4/3"],
    ] {
        assert_eq!(flexbeam(&bad).status.code(), Some(2), "{bad:?}");
    }
}

/// A mistyped key is refused before any point runs: exit 2 naming the key and the keys that
/// exist there, and the good `sweep.csv` of an earlier sweep stays as it was (it used to be
/// overwritten by a grid of `invalid` rows, with exit 0).
#[test]
fn a_sweep_of_a_mistyped_key_runs_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{GOOD}\n[[beam]]\nname = \"left\"\nlength = 1.0\nangle_deg = 90.0\nelements = 2\n")
        .replace("[simulation]\nt_end = 2.0", "[simulation]\nt_end = 0.1");
    let base = write_scenario(dir.path(), "s.toml", &text);
    let out = dir.path().to_string_lossy().into_owned();
    let o = flexbeam(&["sweep", &base, "--set", "motion.omega_s=1,2", "--out", &out, "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let good = std::fs::read(dir.path().join("s/sweep.csv")).unwrap();
    for (key, says) in [
        ("beam.lfet.length=1,2", "no [[beam]] is named \"lfet\" (the names are \"left\""),
        ("motion.omgea_s=1,2", "unknown field `omgea_s`, expected one of"),
        ("beam[2].lenght=1,2", "unknown field `lenght`, expected one of"),
        ("simulaton.dt=1e-3", "unknown field `simulaton`"),
        ("beam[3].length=1", "there is no beam[3]"),
    ] {
        let o = flexbeam(&["sweep", &base, "--set", "motion.omega_s=3", "--set", key, "--out", &out, "-q"]);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(&base) && e.contains(key.split('=').next().unwrap()) && e.contains(says), "{key}: {e}");
        assert_eq!(std::fs::read(dir.path().join("s/sweep.csv")).unwrap(), good, "{key}: sweep.csv was rewritten");
    }
    // The keys that exist are listed.
    let o = flexbeam(&["sweep", &base, "--set", "motion.omgea_s=1", "--out", &out, "-q"]);
    assert!(stderr(&o).contains("`omega_s`"), "{}", stderr(&o));
}

/// A model that cannot be built stops only itself: the reduced model of a beam carrying a 2e12 kg
/// payload (a mass matrix whose entries span fifteen decades) is refused, exit 1 with the file and
/// the model named, while the full model's results are written and `summary.json` gives the
/// reduced model `"status": "failed"` with its cause.
#[test]
fn a_failed_model_does_not_stop_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let text = GOOD
        .replace("[motion]", "[[mass]]\nat = \"beam1\"\nmass = 2.0e12\n\n[motion]")
        .replace("t_end = 2.0", "t_end = 0.1");
    let file = write_scenario(dir.path(), "heavy.toml", &text);
    let o = flexbeam(&["run", &file, "--out", dir.path().to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(&file) && e.contains("the reduced model: modal analysis failed"), "{e}");
    assert!(dir.path().join("heavy/full.csv").is_file() && !dir.path().join("heavy/reduced.csv").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("heavy/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["models"]["full"]["status"], "ok");
    assert_eq!(summary["models"]["reduced"]["status"], "failed");
    assert_eq!(summary["models"]["reduced"]["code"], "modes");
    assert!(summary["models"]["reduced"]["cause"].as_str().unwrap().contains("modal analysis failed"));
}

/// `compare dt` without `--dt` takes steps that fit the file's output grid: with
/// `sample_dt = 0.005` (where the old fixed default began at 0.01 and was refused) it halves from
/// 0.005; with 0.04, from 0.01 (0.04 / 4).
#[test]
fn compare_dt_defaults_fit_the_sample_step() {
    let dir = tempfile::tempdir().unwrap();
    for (sample_dt, first) in [("0.005", "5e-3"), ("0.04", "1e-2")] {
        let text = GOOD
            .replace("t_end = 2.0", "t_end = 0.4")
            .replace("dt = 1.0e-3", &format!("dt = 1.0e-3\n[output]\nsample_dt = {sample_dt}"));
        let file = write_scenario(dir.path(), "s.toml", &text);
        let o = flexbeam(&["compare", "dt", &file, "--out", dir.path().to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(0), "sample_dt {sample_dt}: {}", stderr(&o));
        let csv = std::fs::read_to_string(dir.path().join("s/dt.csv")).unwrap();
        let steps: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
        assert_eq!((steps.len(), steps[0]), (5, first), "sample_dt {sample_dt}: {csv}");
    }
}

/// A response of 4e-7 m (the right angle spun up to 3e-6 rad/s) prints significant digits, not
/// `-0.0000`, and its model difference is given against the structure's reach too, in the run's
/// lines and in the report.
#[test]
fn a_small_response_prints_its_digits() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("right_angle.toml"))
        .unwrap()
        .replace("omega_s = 6.0", "omega_s = 3.0e-6")
        .replace("t_end = 30.0", "t_end = 10.0");
    let file = write_scenario(dir.path(), "tiny.toml", &text);
    let o = flexbeam(&["run", &file, "--out", dir.path().to_str().unwrap(), "--report"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    let full = printed.lines().find(|l| l.starts_with("full ")).expect("the full model's line");
    assert!(full.contains("beam1_end: -4.355e-7 / +0.0000"), "{full}");
    assert!(
        printed.contains("% of peak; the response peaks at only 4.35e-7 m, below 1e-6 of the structure's reach"),
        "{printed}"
    );
    let page = std::fs::read_to_string(dir.path().join("right_angle/report.html")).unwrap();
    assert!(
        page.contains("the response peaks at only 4.35e-7 m, below 1e-6 of the structure's reach"),
        "the report's models table"
    );
}

/// An adaptive step writes how it went into summary.json: the tolerance, the smallest and largest
/// step, the steps' estimates added up and how many were over their share.
#[test]
fn an_adaptive_step_reports_its_steps() {
    let dir = tempfile::tempdir().unwrap();
    let text = GOOD.replace("dt = 1.0e-3", "dt = 1.0e-2\nmodels = [\"nonlinear\"]\nstep_tolerance = 1e-6");
    let file = write_scenario(dir.path(), "adaptive.toml", &text);
    let o = flexbeam(&["run", &file, "--out", dir.path().to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("adaptive/summary.json")).unwrap()).unwrap();
    let step = &summary["models"]["nonlinear"]["adaptive_step"];
    assert_eq!(step["step_tolerance_m"], 1e-6);
    let (smallest, largest) = (step["smallest_dt_s"].as_f64().unwrap(), step["largest_dt_s"].as_f64().unwrap());
    assert!(0.0 < smallest && smallest < largest && largest <= 1e-2 * (1.0 + 1e-9), "{step}");
    let estimate = step["estimated_error_m"].as_f64().unwrap();
    assert!(estimate > 0.0 && estimate < 1e-6, "{step}");
    assert!(step["steps_over_budget"].as_u64().is_some(), "{step}");
    let rows = std::fs::read_to_string(dir.path().join("adaptive/nonlinear.csv")).unwrap().lines().count() - 1;
    assert_eq!(rows, 201, "a row every 0.01 s over 2 s");
}

/// A Newton failure of the nonlinear model is a divergence for scripts: exit 3, its rows so far
/// written, and summary.json's code and its cause naming the remedy (docs/commands.md's exit codes).
/// A hub of 1 kg m^2 under 2000 N m swings the 10 m beam to 11 rad/s in 2.3 s, where the step of
/// 5 ms no longer converges.
#[test]
fn a_newton_failure_exits_3_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n\n[hub]\ninertia = 1.0\n\n[motion]\n\
        profile = \"torque\"\ntorque_steps = [[0.0, 2000.0]]\n\n[simulation]\nmodels = [\"nonlinear\"]\nt_end = 10.0\n\
        dt = 5e-3\n";
    let file = write_scenario(dir.path(), "newton.toml", text);
    let o = flexbeam(&["run", &file, "--out", dir.path().to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("newton/summary.json")).unwrap()).unwrap();
    let model = &summary["models"]["nonlinear"];
    assert_eq!(model["status"], "diverged");
    assert_eq!(model["code"], "not_converged");
    assert!(model["cause"].as_str().unwrap().contains("rho_infinity"), "{model}");
    assert!(std::fs::read_to_string(dir.path().join("newton/nonlinear.csv")).unwrap().lines().count() > 1);
}

/// A tree as scripts see it: the beams' names in the columns and summary, a column pair for a
/// mass inside a beam, the export's DOF map of a branch, and a bad `from` refused with exit 2
/// before anything is written.
#[test]
fn trees_and_masses_through_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let text = std::fs::read_to_string(shipped("tree_T.toml"))
        .unwrap()
        .replace("t_end = 30.0", "t_end = 1.0")
        .replace("[motion]", "[[mass]]\nat = \"left\"\ns = 0.75\nmass = 0.5\n\n[motion]");
    let file = write_scenario(dir.path(), "tree.toml", &text);
    let o = flexbeam(&["run", &file, "--out", out.to_str().unwrap(), "-q", "--plot"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let folder = out.join("tree_T");
    for model in ["full", "reduced", "nonlinear"] {
        let csv = std::fs::read_to_string(folder.join(format!("{model}.csv"))).unwrap();
        assert_eq!(
            csv.lines().next(),
            Some("t,arm_end_v,arm_end_u,left_end_v,left_end_u,right_end_v,right_end_u,left_mass1_v,left_mass1_u,arm_root_M,arm_root_Q,arm_root_N,left_root_M,left_root_Q,left_root_N,right_root_M,right_root_Q,right_root_N"),
            "{model}"
        );
    }
    assert!(folder.join("response.png").exists() && folder.join("response.svg").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap()).unwrap();
    assert!(summary["models"]["full"]["points"]["left_mass1"]["v_min"].is_number(), "{summary}");
    assert!(summary["models"]["full"]["root_loads"]["right"]["M_max"].is_number(), "{summary}");
    // 12 + 5 (the mass splits an element of "left") + 2 elements.
    assert_eq!(summary["models"]["full"]["dofs"], 57);
    // A run without --plot removes the earlier figure: the folder holds this run's results.
    assert_eq!(flexbeam(&["run", &file, "--out", out.to_str().unwrap(), "-q"]).status.code(), Some(0));
    assert!(!folder.join("response.png").exists());

    let o = flexbeam(&["export", &file, "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("matrices.json")).unwrap()).unwrap();
    // Node 0 clamped at the hub; nodes 1..12 the arm; "left" starts at the arm's end (node 12),
    // its first element ends at node 13 (x = 6, y = 0.5): DOFs 36..38.
    assert_eq!(json["clamped"], serde_json::json!([0]));
    assert_eq!(json["elements"][12], serde_json::json!([12, 13]));
    assert_eq!(json["dof_map"][37], serde_json::json!({"node": 13, "component": "v"}));
    assert_eq!(json["nodes"][13], serde_json::json!([6.0, 0.5]));

    let at = text.rfind("from = \"arm\"").unwrap();
    let bad = write_scenario(dir.path(), "bad.toml", &format!("{}from = \"leg\"{}", &text[..at], &text[at + 12..]));
    let fresh = dir.path().join("fresh");
    let o = flexbeam(&["run", &bad, "--out", fresh.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("bad.toml") && e.contains("beam[3].from") && e.contains("\"leg\""), "{e}");
    assert!(!fresh.exists(), "nothing written for bad input");
}

/// `static`, `modes` and `export` on a `model = "auto"` file use the planned mesh and say so,
/// never the one-element placeholder: the right-angle case's static deflection is the one of the
/// shipped 20 + 2 element file (+0.1245 m at the end of beam 1), not +0.1116 m.
#[test]
fn study_commands_on_auto_files_use_the_planned_mesh() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().to_str().unwrap();
    let auto = PathBuf::from(crate::common::REPO).join("scenarios/auto/right_angle_auto.toml");
    let auto = auto.to_str().unwrap();
    let stiffened_v = |o: &Output| -> f64 {
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let row = json["models"].as_array().unwrap().iter().find(|r| r["model"] == "stiffened").unwrap().clone();
        row["points"]["beam1_end"]["v"].as_f64().unwrap_or_else(|| panic!("{row}"))
    };
    let planned = flexbeam(&["static", auto, "--out", dir, "--json"]);
    assert_eq!(planned.status.code(), Some(0), "{}", stderr(&planned));
    assert!(
        stderr(&planned).contains("model = \"auto\": using the planned reduced model (elements 16, 2"),
        "{}",
        stderr(&planned)
    );
    let given = flexbeam(&["static", &shipped("right_angle.toml"), "--out", dir, "--json"]);
    let (a, b) = (stiffened_v(&planned), stiffened_v(&given));
    assert!(
        (a - 0.1245).abs() < 5e-4 && (a - b).abs() < 1e-3 * b.abs(),
        "planned {a} against the 20 + 2 element file's {b}"
    );
    let modes = flexbeam(&["modes", auto, "--out", dir]);
    assert!(
        String::from_utf8_lossy(&modes.stdout).contains("using the planned reduced model"),
        "{}",
        String::from_utf8_lossy(&modes.stdout)
    );
    let export = flexbeam(&["export", auto, "--out", dir]);
    let said = String::from_utf8_lossy(&export.stdout);
    assert!(said.contains("using the planned") && said.contains("(54 DOFs)"), "{said}");
}

/// A hub driven by a torque: `modes` gives the coupled spectrum at rest (the rigid rotation at
/// 0 rad/s first); `static` and `modes --omega W`, which would hold a prescribed spin, refuse
/// with exit 1 and say why, writing nothing; every model runs it and writes the hub's columns
/// and extremes.
#[test]
fn a_hub_body_runs_in_every_model_and_is_refused_a_spin() {
    let dir = tempfile::tempdir().unwrap();
    let text = GOOD.replace(
        "profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0",
        "profile = \"torque\"\ntorque_steps = [[0.0, 100.0], [2.0, 0.0]]\n[hub]\ninertia = 50.0",
    );
    let file = write_scenario(dir.path(), "torque.toml", &text);
    let out = dir.path().join("out");
    let o = flexbeam(&["modes", &file, "--out", out.to_str().unwrap(), "--count", "3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let w = &json["spectra"][0]["frequency_rad_s"];
    assert_eq!(w[0], 0.0);
    // 4 elements: within 1e-3 of the exact 10.1005 rad/s (tests/data/README.md).
    assert!((w[1].as_f64().unwrap() / 10.1005 - 1.0).abs() < 1e-3, "{w}");
    for args in [vec!["modes", &file, "--omega", "3"], vec!["static", &file]] {
        let o = flexbeam(&[&args[..], &["--out", out.join("refused").to_str().unwrap()]].concat());
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("torque.toml") && e.contains("a hub driven by a torque"), "{args:?}: {e}");
        assert!(!out.join("refused").join("torque").exists(), "{args:?} wrote results");
    }
    let o = flexbeam(&["run", &file, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for model in ["full", "reduced"] {
        let csv = std::fs::read_to_string(out.join(format!("torque/{model}.csv"))).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(header.ends_with(",hub_theta,hub_omega,hub_torque"), "{model}: {header}");
    }
    let nonlinear = write_scenario(
        dir.path(),
        "torque.toml",
        &text.replace("[simulation]", "[simulation]\nmodels = [\"nonlinear\"]"),
    );
    let o = flexbeam(&["run", &nonlinear, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("torque/nonlinear.csv")).unwrap();
    assert!(
        csv.lines().next().unwrap().ends_with(",hub_theta,hub_omega,hub_torque"),
        "{}",
        csv.lines().next().unwrap()
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("torque/summary.json")).unwrap()).unwrap();
    let hub = &summary["models"]["nonlinear"]["hub"];
    assert!(hub["theta_rad"]["max"].as_f64().unwrap() > 0.0 && hub["torque_n_m"]["max"] == 100.0, "{hub}");
}

/// `linearize --modes auto`: linear.json says which count it chose, at which tolerance, and every
/// count it tried; a count that is not one, a tolerance without auto, and a servo's file (no
/// torque of its own) are refused with the option or the reason named.
#[test]
fn linearize_modes_auto_writes_its_choice_and_refuses_what_it_cannot_size() {
    let dir = tempfile::tempdir().unwrap();
    let file = shipped("spacecraft_slew.toml");
    let out = dir.path().to_str().unwrap();
    let o = flexbeam(&["linearize", &file, "--modes", "auto", "--tolerance", "1e-2", "--out", out]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("spacecraft_slew/linear.json")).unwrap())
            .unwrap();
    let auto = &saved["modes_auto"];
    let modes = auto["modes"].as_u64().unwrap() as usize;
    assert_eq!((auto["tolerance"].as_f64(), auto["tried"].as_array().unwrap().len()), (Some(1e-2), modes));
    assert!(auto["error"].as_f64().unwrap() <= 1e-2 && saved["states"].as_array().unwrap().len() == 2 * (modes + 1));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("modes auto: {modes} flexible modes")));
    for (args, says, code) in [
        (vec!["--modes", "six"], "--modes", 2),
        (vec!["--tolerance", "1e-2"], "--tolerance: only with modes auto", 2),
        (vec!["--modes", "auto", "--tolerance", "0"], "--tolerance: must be a positive number", 2),
        (vec!["--omega", "NaN"], "--omega: must be a finite number", 2),
    ] {
        let o = flexbeam(&[&["linearize", file.as_str(), "--out", out], &args[..]].concat());
        assert!(o.status.code() == Some(code) && stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
    // More modes than the 48 DOFs of the panels: all 48, and the file says 48.
    let o = flexbeam(&["linearize", &file, "--modes", "500", "--out", out]);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("spacecraft_slew/linear.json")).unwrap())
            .unwrap();
    assert!(
        o.status.code() == Some(0) && saved["basis"].as_str().unwrap().ends_with(" and 48 flexible modes"),
        "{}",
        saved["basis"]
    );
    assert_eq!(saved["states"].as_array().unwrap().len(), 2 * (48 + 1));
    // A floating hub: three inputs (the force too); measured 7 modes, the rigid motions beside them.
    let o = flexbeam(&["linearize", &shipped("spacecraft_free_slew.toml"), "--modes", "auto", "--out", out]);
    assert!(o.status.code() == Some(0) && String::from_utf8_lossy(&o.stdout).contains("modes auto: 7 flexible modes"));
    let o = flexbeam(&["linearize", &shipped("robot_arm_servo.toml"), "--modes", "auto", "--out", out]);
    assert!(o.status.code() == Some(1) && stderr(&o).contains("servo"), "{}", stderr(&o));
}

/// The step's estimated error is printed against the largest deflection; a structure at rest
/// (no motion, no gravity) has none, and the line says so rather than dividing by it.
#[test]
fn the_step_error_line_reads_its_estimate_against_the_deflection() {
    let dir = tempfile::tempdir().unwrap();
    let still =
        GOOD.replace("profile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0", "profile = \"constant\"\nomega_s = 0.0");
    for (text, expect) in [(GOOD.to_owned(), " of the largest deflection)"), (still, "(no deflection)")] {
        let file = write_scenario(dir.path(), "s.toml", &text);
        let out = flexbeam(&["run", &file, "--out", dir.path().to_str().unwrap()]);
        assert!(out.status.success(), "{}", stderr(&out));
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let line = stdout.lines().find(|l| l.starts_with("time step's estimated error, largest: full ")).unwrap_or("");
        assert!(line.contains(expect) && !line.contains("NaN"), "{stdout}");
    }
}
