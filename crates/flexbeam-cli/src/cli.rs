//! The command line: argument parsing, the printed tables and the exit codes.
//!
//! Exit codes (a contract for scripts): 0 success; 1 a run-time failure (results could not be
//! written, a solver failed); 2 bad input (arguments or scenario file); 3 a simulation diverged
//! (its rows up to the divergence are still written); 4 `run` with `model = "auto"` could not
//! meet the tolerance (the best model found is run and written, `summary.json` says why); 5 `check` found results that differ from
//! the golden ones.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crate::report::{self, ConvergenceKind, Report};
use flexbeam::analysis::simulation::{max_lateral_difference, run_each, RunResult, Status};
use flexbeam::format::duration;
use flexbeam::model::scenario::{ModelKind, Scenario};
use flexbeam::output::write_run;
use flexbeam::study::auto::Decision;
use flexbeam::study::compare as study;
use flexbeam::study::plant::{plant, ModesArg, Plant, PlantRequest};

/// Appends one formatted line to a String.
macro_rules! emit {
    ($out:expr, $($arg:tt)*) => {{
        $out.push_str(&format!($($arg)*));
        $out.push('\n');
    }};
}

/// Writes to stdout; a closed pipe (`flexbeam run ... | head`) is not an error.
fn print(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}

/// Where a command's words go: its human text to stdout, or to stderr under `--json` (so that
/// stdout holds the JSON alone); under `--quiet` nothing but errors and the JSON asked for.
#[derive(Clone, Copy, Debug)]
struct Voice {
    quiet: bool,
    json: bool,
}

impl Voice {
    fn say(self, text: &str) {
        if self.quiet {
        } else if self.json {
            eprint!("{text}");
        } else {
            print(text);
        }
    }

    /// The command's result as JSON on stdout, when asked for.
    fn result(self, value: &serde_json::Value) {
        if self.json {
            print(&format!("{}\n", serde_json::to_string_pretty(value).expect("JSON values serialise")));
        }
    }
}

/// Exit status for each way a command can end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    Ok = 0,
    Failure = 1,
    BadInput = 2,
    Diverged = 3,
    /// `run` with `model = "auto"`: the chosen model's estimated error does not meet the
    /// tolerance (its results are still written; `summary.json`'s `auto.not_met` says why).
    NotMet = 4,
    /// `check` only: the results differ from the golden ones beyond the tolerance, or lack a
    /// file, column, row or key of them.
    Differs = 5,
}

/// A command that failed, with the exit status it maps to.
#[derive(Debug)]
pub struct Failed {
    pub exit: Exit,
    pub error: anyhow::Error,
}

impl Failed {
    fn bad_input(error: impl Into<anyhow::Error>) -> Self {
        Self { exit: Exit::BadInput, error: error.into() }
    }
    fn runtime(error: impl Into<anyhow::Error>) -> Self {
        Self { exit: Exit::Failure, error: error.into() }
    }
    /// A computation on the scenario of `file` that failed: the message names the file (and the
    /// error, the model).
    fn computing(file: &Path, error: impl std::fmt::Display) -> Self {
        Self { exit: Exit::Failure, error: anyhow::anyhow!("{}: {error}", file.display()) }
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "flexbeam",
    version,
    about = "Flexible beam chains on a moving hub: full and modally reduced FE models with motion-induced stiffening"
)]
pub struct Cli {
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Build and integrate the scenario's models; write CSVs and summary.json to OUT/<name>/.
    Run {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print the result as JSON on stdout and nothing else there (the human text goes to stderr).
        #[arg(long)]
        json: bool,
        /// Also draw the lateral deflection of every output point (up to 8) of every model run,
        /// OUT/<name>/response.png and .svg, and the deformed shapes at a few instants,
        /// OUT/<name>/shape.png and .svg.
        #[arg(long)]
        plot: bool,
        /// Also write OUT/<name>/report.html (as `flexbeam report`).
        #[arg(long)]
        report: bool,
    },
    /// Run the scenario as `run` does and write OUT/<name>/report.html: one self-contained page
    /// with the scenario, the models, their histories, an animation of the deforming structure
    /// and the studies found in OUT/<name>/.
    Report {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Studies: Table 2 timings, stiffening on/off, mesh and time-step convergence, speed against error.
    Compare {
        #[command(subcommand)]
        study: Study,
    },
    /// Steady deflection under a constant spin: stiffened, unstiffened and K alone.
    Static {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Spin rate, rad/s, negative for clockwise [default: the scenario's omega_s].
        #[arg(long, allow_negative_numbers = true)]
        omega: Option<f64>,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print the result as JSON on stdout and nothing else there (the human text goes to stderr).
        #[arg(long)]
        json: bool,
    },
    /// For a scenario with simulation.model = "auto": print the chosen model and its estimates.
    Plan {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Print the result as JSON on stdout and nothing else there (the human text goes to stderr).
        #[arg(long)]
        json: bool,
    },
    /// Write the full model's matrices (M, G, K, K_Gj, f_j) as JSON, for other tools.
    Export {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Compare a run's results folder with golden results: every CSV column and summary.json
    /// number (timings aside) within |ours - golden| <= atol + rtol |golden|. Exit 5 when not.
    Check {
        /// A run's results folder (OUT/<name>/).
        results: PathBuf,
        /// The golden results folder (a run's folder, committed).
        #[arg(long)]
        against: PathBuf,
        /// Relative tolerance.
        #[arg(long, default_value_t = 1e-6)]
        rtol: f64,
        /// Absolute tolerance (m for displacements).
        #[arg(long, default_value_t = 1e-9)]
        atol: f64,
        /// Print the result as JSON on stdout and nothing else there (the human text goes to stderr).
        #[arg(long)]
        json: bool,
    },
    /// A design sweep: the scenario with keys set to every point of a grid, each point validated
    /// and run on its own, in parallel; writes OUT/<name>/sweep.csv, sweep_times.csv, sweep.json,
    /// sweep.md and sweep.png/.svg.
    Sweep {
        /// Scenario file (TOML): the base of every point (not with --merge).
        #[arg(required_unless_present = "merge")]
        file: Option<PathBuf>,
        /// KEY=VALUES: a scenario key (motion.omega_s, beam[2].length, simulation.modes, ...) and
        /// its values, start:stop:step (stop included when on the grid) or a comma list.
        /// Repeat for a Cartesian product; the first varies slowest.
        #[arg(long = "set", value_name = "KEY=VALUES", allow_hyphen_values = true)]
        set: Vec<String>,
        /// Parallel jobs [default: every core].
        #[arg(long, value_parser = at_least_one)]
        jobs: Option<usize>,
        /// I/N: run every N-th point from the I-th (1-based), for job arrays; merge the shards
        /// with --merge.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Join the shards' folders (each OUT/<name>/ of a --shard run) into one sweep.
        #[arg(long, num_args = 1.., conflicts_with_all = ["file", "set", "shard"])]
        merge: Vec<PathBuf>,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// The state-space model x' = A x + B u, y = C x + D u from the hub torque of a hub with
    /// inertia ([hub], profile "torque") to the hub angle and rate and the beam ends'
    /// deflections, at rest or about a steady spin.
    Linearize {
        /// Scenario file (TOML).
        file: PathBuf,
        /// The steady spin to linearise about, rad/s (not 0: a fixed pivot, no gravity).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        omega: f64,
        /// The basis of the rigid rotation and this many flexible modes, or `auto`: the fewest
        /// whose response to the file's own torque is within --tolerance of the full plant's
        /// [default: the full basis].
        #[arg(long)]
        modes: Option<String>,
        /// With --modes auto: the largest difference allowed, relative to each output's peak
        /// [default: an auto file's tolerance, else 1e-3].
        #[arg(long)]
        tolerance: Option<f64>,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Natural frequencies of the rotating structure, or a Campbell diagram over a sweep.
    Modes {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Spin rate, rad/s, negative for clockwise [default: the scenario's omega_s].
        #[arg(long, conflicts_with = "sweep", allow_negative_numbers = true)]
        omega: Option<f64>,
        /// Spin rates START:END:STEP in rad/s, e.g. 0:10:0.5 or -5:5:1.
        #[arg(long, allow_negative_numbers = true)]
        sweep: Option<String>,
        /// How many of the lowest frequencies, at least 1.
        #[arg(long, default_value_t = 4, value_parser = at_least_one)]
        count: usize,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print the result as JSON on stdout and nothing else there (the human text goes to stderr).
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
enum Study {
    /// Table 2: full against reduced, timed side by side [default: the four shipped Table 2 scenarios].
    FullVsReduced {
        /// Scenario files (TOML) [default: the four shipped Table 2 scenarios and two variants].
        files: Vec<PathBuf>,
        /// Results folder: table2.csv, .md, .png and .svg go there.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Fig. 6: with and without motion-induced stiffening.
    Stiffening {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Fig. 2: the response against the mesh (elements on beam 1, comma-separated, ascending).
    Elements {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Element counts on beam 1, ascending.
        #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32")]
        elements: Vec<usize>,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Speed against error: every cheaper model against the nonlinear reference.
    Accuracy {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Largest reduced basis in the ladder, at least 1.
        #[arg(long, default_value_t = 6, value_parser = at_least_one)]
        max_modes: usize,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// The response against the time step (comma-separated, descending; each must divide sample_dt).
    Dt {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Time steps in s, descending [default: five halvings from the largest output.sample_dt /
        /// 2^k at or below 0.01 s: 0.01,0.005,...,0.000625 for sample_dt = 0.01].
        #[arg(long, value_delimiter = ',')]
        dt: Option<Vec<f64>>,
        /// Results folder: files go to OUT/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
}

/// A count that must be at least 1 (`--count`, `--max-modes`): 0 is refused, not taken as 1.
fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".to_owned()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// Runs the command line and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { Exit::BadInput as u8 } else { Exit::Ok as u8 });
        }
    };
    let quiet = cli.quiet;
    let voice = |json: bool| Voice { quiet, json };
    let outcome = match &cli.command {
        Command::Run { file, out, json, plot, report } => {
            run_command(file, out, Extras { plot: *plot, report: *report }, voice(*json))
        }
        Command::Report { file, out } => run_command(file, out, Extras { plot: false, report: true }, voice(false)),
        Command::Compare { study } => compare_command(study, voice(false)),
        Command::Static { file, omega, out, json } => static_command(file, *omega, out, voice(*json)),
        Command::Export { file, out } => export_command(file, out, voice(false)),
        Command::Plan { file, json } => plan_command(file, voice(*json)),
        Command::Sweep { file, set, jobs, shard, merge, out } => match file {
            Some(file) => sweep_command(file, set, *jobs, shard.as_deref(), out, voice(false)),
            None => merge_command(merge, out, voice(false)),
        },
        Command::Check { results, against, rtol, atol, json } => {
            check_command(results, against, *rtol, *atol, voice(*json))
        }
        Command::Linearize { file, omega, modes, tolerance, out } => {
            linearize_command(file, *omega, modes.as_deref(), *tolerance, out, voice(false))
        }
        Command::Modes { file, omega, sweep, count, out, json } => {
            modes_command(file, *omega, sweep.as_deref(), *count, out, voice(*json))
        }
    };
    match outcome {
        Ok(exit) => ExitCode::from(exit as u8),
        Err(failed) => {
            eprintln!("error: {:#}", failed.error);
            ExitCode::from(failed.exit as u8)
        }
    }
}

fn progress_bar(quiet: bool, total: u64, label: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>8} [{bar:40}] {pos}/{len} steps {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(label.to_owned());
    bar
}

/// What a run writes beyond its CSVs and summary.
#[derive(Clone, Copy, Debug)]
struct Extras {
    /// `response.*` and `shape.*`.
    plot: bool,
    /// `report.html`.
    report: bool,
}

fn run_command(file: &Path, out: &Path, extras: Extras, voice: Voice) -> Result<Exit, Failed> {
    let mut scenario = Scenario::from_file(file).map_err(Failed::bad_input)?;
    check_output_folder(out)?;
    let plan = match scenario.auto {
        Some(_) => {
            let plan = plan_of(&scenario, file)?;
            voice.say(&plan.describe());
            scenario = plan.scenario.clone();
            Some(plan)
        }
        None => None,
    };
    if (extras.report || extras.plot) && scenario.output.shape_every.is_none() {
        // Enough frames to animate or draw, not every sample.
        scenario.output.shape_every = Some(crate::html::frame_stride(scenario.samples()));
    }
    let steps = scenario.simulation.steps as u64;
    let mut bars: Vec<(ModelKind, ProgressBar)> = Vec::new();
    let mut progress = |kind: ModelKind, step: usize| {
        if bars.last().map(|b| b.0) != Some(kind) {
            if let Some((_, b)) = bars.last() {
                b.finish_and_clear();
            }
            bars.push((kind, progress_bar(voice.quiet, steps, kind.name())));
        }
        bars.last().expect("pushed").1.set_position(step as u64);
    };
    // The plan has run the model it chose: its run is taken, not made again.
    let result = match &plan {
        Some(plan) => plan.run(&scenario, &mut progress),
        None => run_each(&scenario, &mut progress),
    }
    .map_err(|e| Failed::runtime(anyhow::anyhow!("{}: {e}", file.display())))?;
    if let Some((_, b)) = bars.last() {
        b.finish_and_clear();
    }
    let failures = || result.failed.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ");
    if result.responses.is_empty() {
        // No model ran: there is nothing to write.
        return Err(Failed::runtime(anyhow::anyhow!("{}: {}", file.display(), failures())));
    }
    let (mut written, summary) =
        write_run(out, &scenario, &result, plan.as_ref().map(|p| p.to_json())).map_err(Failed::runtime)?;
    let folder = out.join(&scenario.name);
    let (response, shape) = (folder.join("response"), folder.join("shape"));
    if extras.plot {
        written.extend(report::response_figure(&response, &scenario, &result).map_err(Failed::runtime)?);
        written.extend(report::shape_figure(&shape, &scenario, &result).map_err(Failed::runtime)?);
        written.extend(report::hub_figure(&folder.join("hub"), &scenario, &result).map_err(Failed::runtime)?);
    }
    if extras.report {
        written.push(crate::html::write_report(&folder, &scenario, &result, &summary).map_err(Failed::runtime)?);
    }
    // The folder holds this run's results only: no figure or page of an earlier run.
    let stale = [
        response.with_extension("png"),
        response.with_extension("svg"),
        shape.with_extension("png"),
        shape.with_extension("svg"),
        folder.join("hub.png"),
        folder.join("hub.svg"),
        folder.join("report.html"),
    ];
    for stale in stale.iter().filter(|p| !written.contains(p) && p.exists()) {
        std::fs::remove_file(stale)
            .map_err(|e| Failed::runtime(anyhow::anyhow!("{}: cannot remove: {e}", stale.display())))?;
    }
    voice.say(&render_run(&scenario, &result, &written));
    voice.result(&summary);
    if !result.failed.is_empty() {
        return Err(Failed::runtime(anyhow::anyhow!(
            "{}: {} (the other models' results are written)",
            file.display(),
            failures()
        )));
    }
    let diverged = result.responses.iter().any(|r| matches!(r.status, Status::Diverged { .. }));
    Ok(if diverged {
        Exit::Diverged
    } else if plan.as_ref().is_some_and(|p| !p.meets_tolerance) {
        Exit::NotMet
    } else {
        Exit::Ok
    })
}

/// Prints a study's table and the files it wrote.
fn print_report(report: &Report, voice: Voice) {
    let mut text = report.markdown.clone();
    for path in &report.written {
        text += &format!("wrote {}\n", path.display());
    }
    voice.say(&text);
    voice.result(&report.json);
}

fn load(file: &Path) -> Result<Scenario, Failed> {
    Scenario::from_file(file).map_err(Failed::bad_input)
}

/// The scenario a study command works on: the file's, or for `model = "auto"` the planned one
/// (its mesh, step, basis and stiffening), said in one line, so that no study ever runs the
/// placeholder mesh of an unplanned file.
fn load_planned(file: &Path, voice: Voice) -> Result<Scenario, Failed> {
    let scenario = load(file)?;
    if scenario.auto.is_none() {
        return Ok(scenario);
    }
    let plan = plan_of(&scenario, file)?;
    let values: Vec<String> = plan
        .choices
        .iter()
        .filter(|c| c.what != Decision::Model)
        .map(|c| format!("{} {}", c.what.name(), c.value))
        .collect();
    voice.say(&format!(
        "{}: model = \"auto\": using the planned {} model ({}; planning took {:.2} s)\n",
        file.display(),
        plan.model.name(),
        values.join(", "),
        plan.planning_s
    ));
    let mut planned = plan.scenario;
    planned.auto = None;
    Ok(planned)
}

/// Refuses an output folder that cannot be one (it, or the nearest existing folder above it, is
/// a file) before any work is done, rather than after a long study.
fn check_output_folder(out: &Path) -> Result<(), Failed> {
    let existing = out.ancestors().find(|p| p.as_os_str().is_empty() || p.exists()).unwrap_or(Path::new("."));
    if !existing.as_os_str().is_empty() && !existing.is_dir() {
        return Err(Failed::runtime(anyhow::anyhow!(
            "cannot write results under {}: {} is not a folder",
            out.display(),
            existing.display()
        )));
    }
    Ok(())
}

fn compare_command(study: &Study, voice: Voice) -> Result<Exit, Failed> {
    let (Study::FullVsReduced { out, .. }
    | Study::Stiffening { out, .. }
    | Study::Elements { out, .. }
    | Study::Accuracy { out, .. }
    | Study::Dt { out, .. }) = study;
    check_output_folder(out)?;
    let report = match study {
        Study::FullVsReduced { files, out } => {
            let scenarios = if files.is_empty() {
                study::table2_scenarios().map_err(Failed::bad_input)?
            } else {
                files.iter().map(|f| load_planned(f, voice)).collect::<Result<Vec<_>, _>>()?
            };
            let scenarios: Vec<Scenario> =
                scenarios.into_iter().map(|s| s.with_models(&[ModelKind::Full, ModelKind::Reduced])).collect();
            let rows = study::table2(&scenarios).map_err(Failed::runtime)?;
            report::table2(out, &rows).map_err(Failed::runtime)?
        }
        Study::Stiffening { file, out } => {
            let scenario = load_planned(file, voice)?;
            let result = study::stiffening(&scenario).map_err(|e| Failed::computing(file, e))?;
            report::stiffening(&out.join(&scenario.name), &scenario, &result).map_err(Failed::runtime)?
        }
        Study::Elements { file, elements, out } => {
            let scenario = load_planned(file, voice)?;
            let levels = ascending_levels(elements)?;
            let result = study::elements(&scenario, &levels).map_err(|e| Failed::computing(file, e))?;
            report::convergence(&out.join(&scenario.name), &scenario, &result, ConvergenceKind::Elements)
                .map_err(Failed::runtime)?
        }
        Study::Accuracy { file, max_modes, out } => {
            let scenario = load_planned(file, voice)?;
            let result = study::accuracy(&scenario, *max_modes).map_err(|e| Failed::computing(file, e))?;
            report::accuracy(&out.join(&scenario.name), &scenario, &result).map_err(Failed::runtime)?
        }
        Study::Dt { file, dt, out } => {
            let scenario = load_planned(file, voice)?;
            let dt = dt.clone().unwrap_or_else(|| study::default_time_steps(&scenario));
            if dt.len() < 2 || dt.windows(2).any(|w| !(w[1] < w[0])) {
                return Err(Failed::bad_input(anyhow::anyhow!(
                    "--dt: give at least two time steps in descending order, got {dt:?}"
                )));
            }
            let in_file = |e: flexbeam::model::scenario::ScenarioError| match e {
                flexbeam::model::scenario::ScenarioError::Invalid { key, problem, .. } => {
                    Failed::bad_input(anyhow::anyhow!("{}: {key}: {problem}", file.display()))
                }
                other => Failed::bad_input(other),
            };
            let result = study::time_steps(&scenario, &dt).map_err(in_file)?.map_err(|e| Failed::computing(file, e))?;
            report::convergence(&out.join(&scenario.name), &scenario, &result, ConvergenceKind::TimeStep)
                .map_err(Failed::runtime)?
        }
    };
    print_report(&report, voice);
    Ok(Exit::Ok)
}

fn ascending_levels(levels: &[usize]) -> Result<Vec<usize>, Failed> {
    if levels.len() < 2 || levels.windows(2).any(|w| w[1] <= w[0]) || levels[0] == 0 {
        return Err(Failed::bad_input(anyhow::anyhow!(
            "--elements: give at least two element counts, positive and ascending, got {levels:?}"
        )));
    }
    if levels.iter().any(|&n| n > 100_000) {
        return Err(Failed::bad_input(anyhow::anyhow!("--elements: at most 100000 elements per level")));
    }
    Ok(levels.to_vec())
}

/// The spin rate of a static or modal analysis: given, or the scenario's peak rate.
fn spin_rate(scenario: &Scenario, omega: Option<f64>) -> Result<f64, Failed> {
    let w = omega.unwrap_or_else(|| scenario.motion.spin.peak_rate());
    if !w.is_finite() {
        return Err(Failed::bad_input(anyhow::anyhow!("--omega: must be a finite number of rad/s, got {w}")));
    }
    Ok(w)
}

fn static_command(file: &Path, omega: Option<f64>, out: &Path, voice: Voice) -> Result<Exit, Failed> {
    let scenario = load_planned(file, voice)?;
    check_output_folder(out)?;
    let omega = spin_rate(&scenario, omega)?;
    let results = study::steady_spin_study(&scenario, omega).map_err(|e| Failed::computing(file, e))?;
    let structure = flexbeam::model::structure::Structure::new(&scenario.layout);
    let points: Vec<String> = structure.output_points().iter().map(|p| p.name.clone()).collect();
    let report =
        report::statics(&out.join(&scenario.name), &scenario, omega, &results, &points).map_err(Failed::runtime)?;
    print_report(&report, voice);
    Ok(Exit::Ok)
}

fn plan_of(scenario: &Scenario, file: &Path) -> Result<flexbeam::study::auto::Plan, Failed> {
    if scenario.auto.is_none() {
        return Err(Failed::bad_input(anyhow::anyhow!(
            "{}: simulation.model is not \"auto\": there is nothing to plan",
            file.display()
        )));
    }
    flexbeam::study::auto::plan(scenario).map_err(|e| Failed::computing(file, e))
}

fn check_command(results: &Path, golden: &Path, rtol: f64, atol: f64, voice: Voice) -> Result<Exit, Failed> {
    if !(rtol >= 0.0 && atol >= 0.0 && rtol.is_finite() && atol.is_finite()) {
        return Err(Failed::bad_input(anyhow::anyhow!(
            "--rtol and --atol must be finite and >= 0, got {rtol} and {atol}"
        )));
    }
    if !results.is_dir() {
        return Err(Failed::bad_input(anyhow::anyhow!("{}: not a results folder", results.display())));
    }
    let report = flexbeam::study::check::check(results, golden, flexbeam::study::check::Tolerance { rtol, atol })
        .map_err(|e| Failed::bad_input(anyhow::anyhow!(e)))?;
    let mut text = String::new();
    let compared = report.worst.len();
    emit!(
        text,
        "{} against {}: {} files, {compared} columns and summary numbers, tolerance atol {atol:e} + rtol \
        {rtol:e} |golden|",
        results.display(),
        golden.display(),
        report.files
    );
    for problem in &report.problems {
        emit!(text, "MISSING or DIFFERENT: {problem}");
    }
    for w in report.worst.iter().take(10) {
        if w.excess == 0.0 {
            emit!(text, " ok {}: identical", w.what);
            continue;
        }
        let at = w.t.map_or(String::new(), |t| format!(" at t = {} s", flexbeam::format::decimal(t)));
        let verdict = if w.excess <= 1.0 { "ok" } else { "OUT" };
        emit!(
            text,
            "{verdict:>3} {}{at}: {} vs golden {} ({:.3} of the tolerance)",
            w.what,
            flexbeam::format::number(w.ours),
            flexbeam::format::number(w.golden),
            w.excess
        );
    }
    let passed = report.passed();
    emit!(text, "{}", if passed { "check passed" } else { "check FAILED" });
    voice.say(&text);
    voice.result(&serde_json::json!({
        "results": results, "golden": golden, "rtol": rtol, "atol": atol, "passed": passed, "files": report.files,
        "problems": report.problems,
        "worst": report.worst.iter().map(|w| serde_json::json!({"what": w.what, "t_s": w.t, "ours": w.ours, "golden": w.golden, "excess": w.excess})).collect::<Vec<_>>(),
    }));
    if passed {
        Ok(Exit::Ok)
    } else {
        let outside = report.worst.iter().filter(|w| w.excess > 1.0).count();
        eprintln!(
            "error: {}: {outside} columns or keys outside the tolerance, {} missing or different",
            results.display(),
            report.problems.len()
        );
        Ok(Exit::Differs)
    }
}

/// Parses `--shard I/N`.
fn parse_shard(text: Option<&str>) -> Result<(usize, usize), Failed> {
    let Some(text) = text else { return Ok((1, 1)) };
    let bad = || Failed::bad_input(anyhow::anyhow!("--shard {text:?}: expected I/N with 1 <= I <= N, e.g. 2/8"));
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if i == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

fn sweep_command(
    file: &Path,
    set: &[String],
    jobs: Option<usize>,
    shard: Option<&str>,
    out: &Path,
    voice: Voice,
) -> Result<Exit, Failed> {
    use flexbeam::study::sweep::{grid, header, row, sweep, Parameter};
    if set.is_empty() {
        return Err(Failed::bad_input(anyhow::anyhow!("sweep: give at least one --set KEY=VALUES")));
    }
    let parameters: Vec<Parameter> = set
        .iter()
        .map(|s| Parameter::parse(s))
        .collect::<Result<_, _>>()
        .map_err(|e| Failed::bad_input(anyhow::anyhow!(e)))?;
    let shard = parse_shard(shard)?;
    let text = std::fs::read_to_string(file)
        .map_err(|e| Failed::bad_input(anyhow::anyhow!("{}: cannot read: {e}", file.display())))?;
    let base: toml::Value = toml::from_str(&text)
        .map_err(|e| Failed::bad_input(anyhow::anyhow!("{}: {}", file.display(), e.to_string().trim_end())))?;
    let stem = file.file_stem().map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let name = base.get("name").and_then(toml::Value::as_str).map_or(stem.clone(), str::to_owned);
    flexbeam::study::sweep::check_keys(&base, &parameters)
        .map_err(|e| Failed::bad_input(anyhow::anyhow!("{}: {e}", file.display())))?;
    check_output_folder(out)?;
    let ends = flexbeam::study::sweep::output_points(&text, &base, file);
    let total = grid(&parameters).len();
    let mine = (0..total).filter(|i| i % shard.1 == shard.0 - 1).count();
    let bar = progress_bar(voice.quiet, mine as u64, "sweep");
    bar.set_style(
        ProgressStyle::with_template("{prefix:>8} [{bar:40}] {pos}/{len} points {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let tick = || bar.inc(1);
    let results = match jobs {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(Failed::runtime)?
            .install(|| sweep(&base, &parameters, shard, file, &stem, &tick)),
        None => sweep(&base, &parameters, shard, file, &stem, &tick),
    };
    bar.finish_and_clear();
    let rows: Vec<Vec<String>> = results.iter().map(|r| row(r, &ends)).collect();
    let times: Vec<Vec<String>> =
        results.iter().map(|r| vec![r.index.to_string(), flexbeam::format::number(r.time_s)]).collect();
    let meta = report::sweep_meta(&name, &parameters, &ends, total, shard);
    let report =
        report::sweep(&out.join(&name), &meta, &header(&parameters, &ends), &rows, &times).map_err(Failed::runtime)?;
    print_report(&report, voice);
    Ok(Exit::Ok)
}

/// `sweep --merge DIR...`: the shards' rows joined in grid order, into the `sweep.csv` one run
/// would have written.
fn merge_command(dirs: &[PathBuf], out: &Path, voice: Voice) -> Result<Exit, Failed> {
    check_output_folder(out)?;
    let bad = |m: String| Failed::bad_input(anyhow::anyhow!(m));
    let (mut header, mut meta): (Option<Vec<String>>, Option<serde_json::Value>) = (None, None);
    let (mut rows, mut times): (Vec<Vec<String>>, Vec<Vec<String>>) = (vec![], vec![]);
    for dir in dirs {
        let read_csv = |name: &str| flexbeam::output::read_csv(&dir.join(name)).map_err(bad);
        let meta_path = dir.join("sweep.json");
        let m: serde_json::Value = std::fs::read_to_string(&meta_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| bad(format!("{}: not a sweep's folder (no readable sweep.json)", dir.display())))?;
        let (h, r) = read_csv("sweep.csv")?;
        let (_, t) = read_csv("sweep_times.csv")?;
        let same = |a: &serde_json::Value, b: &serde_json::Value| {
            a["scenario"] == b["scenario"] && a["parameters"] == b["parameters"] && a["points"] == b["points"]
        };
        if meta.as_ref().is_some_and(|m0| !same(m0, &m)) || header.as_ref().is_some_and(|h0| *h0 != h) {
            return Err(bad(format!(
                "{}: a shard of another sweep (scenario, parameters or columns differ)",
                dir.display()
            )));
        }
        header.get_or_insert(h);
        meta.get_or_insert(m);
        rows.extend(r);
        times.extend(t);
    }
    let (Some(header), Some(mut meta)) = (header, meta) else { return Err(bad("--merge: no folders given".into())) };
    let index = |r: &Vec<String>| r[0].parse::<usize>().unwrap_or(usize::MAX);
    rows.sort_by_key(index);
    times.sort_by_key(index);
    let total = meta["points"].as_u64().unwrap_or(0) as usize;
    let have: Vec<usize> = rows.iter().map(index).collect();
    if have != (0..total).collect::<Vec<_>>() {
        let missing: Vec<usize> = (0..total).filter(|i| !have.contains(i)).take(10).collect();
        return Err(bad(format!(
            "--merge: the shards hold {} of the {total} points (missing {missing:?}, or some twice)",
            rows.len()
        )));
    }
    meta["shard"] = serde_json::json!([1, 1]);
    let name = meta["scenario"].as_str().unwrap_or("sweep").to_owned();
    let report = report::sweep(&out.join(name), &meta, &header, &rows, &times).map_err(Failed::runtime)?;
    print_report(&report, voice);
    Ok(Exit::Ok)
}

fn plan_command(file: &Path, voice: Voice) -> Result<Exit, Failed> {
    let plan = plan_of(&load(file)?, file)?;
    voice.say(&plan.describe());
    voice.result(&plan.to_json());
    Ok(Exit::Ok)
}

fn export_command(file: &Path, out: &Path, voice: Voice) -> Result<Exit, Failed> {
    let scenario = load_planned(file, voice)?;
    check_output_folder(out)?;
    let bytes = scenario.dofs() as f64 * flexbeam::output::EXPORT_BYTES_PER_DOF;
    if bytes > 4.0 * 1024.0 * 1024.0 * 1024.0 {
        return Err(Failed::bad_input(anyhow::anyhow!(
            "{}: {} DOFs would make matrices.json about {:.1} GiB; export a coarser mesh",
            file.display(),
            scenario.dofs(),
            bytes / (1024.0 * 1024.0 * 1024.0)
        )));
    }
    let full = flexbeam::analysis::simulation::FullModel::build(&scenario.with_stiffening(true))
        .map_err(|e| Failed::computing(file, e))?;
    let path = out.join(&scenario.name).join("matrices.json");
    let value = flexbeam::output::matrices(&full.structure, &full.system);
    flexbeam::output::write_atomic(&path, |w| serde_json::to_writer(&mut *w, &value).map_err(std::io::Error::other))
        .map_err(Failed::runtime)?;
    voice.say(&format!("wrote {} ({} DOFs)\n", path.display(), full.system.order()));
    Ok(Exit::Ok)
}

fn linearize_command(
    file: &Path,
    omega: f64,
    modes: Option<&str>,
    tolerance: Option<f64>,
    out: &Path,
    voice: Voice,
) -> Result<Exit, Failed> {
    let scenario = load(file)?;
    check_output_folder(out)?;
    let request = PlantRequest::new(omega, modes.map(ModesArg::Name), tolerance)
        .map_err(|e| Failed::bad_input(anyhow::anyhow!("--{}: {}", e.argument, e.problem)))?;
    let Plant { model, choice, modes: count } = plant(&scenario, &request).map_err(|e| Failed::computing(file, e))?;
    let rigid = if model.inputs.len() == 1 { "the rigid rotation" } else { "the three rigid motions" };
    let basis = count.map_or("the full basis".to_owned(), |k| format!("the basis of {rigid} and {k} flexible modes"));
    let unit = |input: &String| if input == "hub_torque" { format!("{input} (N m)") } else { format!("{input} (N)") };
    let mut meta = serde_json::json!({"scenario": scenario.name, "omega_rad_s": omega, "basis": basis});
    if let Some(c) = &choice {
        meta["modes_auto"] = serde_json::json!({
            "tolerance": c.tolerance, "modes": c.modes, "error": c.error,
            "tried": c.tried.iter().map(|(k, e)| serde_json::json!([k, e])).collect::<Vec<_>>(),
        });
    }
    let dir = out.join(&scenario.name);
    let written = flexbeam::output::write_state_space(&dir, &model, meta).map_err(Failed::runtime)?;
    let about = if omega == 0.0 { "at rest".to_owned() } else { format!("about the steady spin {omega} rad/s") };
    let mut text = format!(
        "{}: x' = A x + B u, y = C x + D u {about}, in {}: {} states, inputs {}, outputs {}\n",
        scenario.name,
        basis,
        model.states.len(),
        model.inputs.iter().map(unit).collect::<Vec<_>>().join(", "),
        model.outputs.join(", ")
    );
    if let Some(c) = &choice {
        let fewer = c.tried.iter().rev().nth(1).map_or(String::new(), |(k, e)| format!("; on {k}: {e:.1e}"));
        text += &format!(
            "modes auto: {} flexible modes, their response to the file's drive {:.1e} off the full plant's \
             (tolerance {:e}{fewer})\n",
            c.modes, c.error, c.tolerance
        );
    }
    for path in &written {
        text += &format!("wrote {}\n", path.display());
    }
    voice.say(&text);
    Ok(Exit::Ok)
}

/// Parses `START:END:STEP` into the spin rates it names.
fn parse_sweep(text: &str) -> Result<Vec<f64>, Failed> {
    let bad = |why: &str| {
        Failed::bad_input(anyhow::anyhow!("--sweep {text:?}: {why}; expected START:END:STEP in rad/s, e.g. 0:10:0.5"))
    };
    let parts: Vec<f64> = text
        .split(':')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad("not three numbers"))?;
    let [a, b, step] = parts[..] else { return Err(bad("not three numbers")) };
    if !(a.is_finite() && b.is_finite() && step.is_finite()) || step <= 0.0 || b < a {
        return Err(bad("needs END >= START and STEP > 0"));
    }
    let n = ((b - a) / step + 1e-9).floor() as usize + 1;
    if n > 10_000 {
        return Err(bad("more than 10000 spin rates"));
    }
    Ok((0..n).map(|i| a + i as f64 * step).collect())
}

fn modes_command(
    file: &Path,
    omega: Option<f64>,
    sweep: Option<&str>,
    count: usize,
    out: &Path,
    voice: Voice,
) -> Result<Exit, Failed> {
    let scenario = load_planned(file, voice)?;
    check_output_folder(out)?;
    let omegas = match sweep {
        Some(text) => parse_sweep(text)?,
        None => vec![spin_rate(&scenario, omega)?],
    };
    if count == 0 {
        return Err(Failed::bad_input(anyhow::anyhow!("--count: must be at least 1")));
    }
    let count = count.min(scenario.dofs());
    let study = study::campbell(&scenario, &omegas, count).map_err(|e| Failed::computing(file, e))?;
    let report = report::modes(&out.join(&scenario.name), &scenario, &study).map_err(Failed::runtime)?;
    print_report(&report, voice);
    Ok(Exit::Ok)
}

/// The human summary of a run.
fn render_run(scenario: &Scenario, result: &RunResult, written: &[PathBuf]) -> String {
    let mut out = String::new();
    match &scenario.description {
        Some(d) => emit!(out, "{}: {d}", scenario.name),
        None => emit!(out, "{}", scenario.name),
    }
    if let Some(d) = &result.full.damping {
        out += &render_damping(d);
    }
    if scenario.initial == flexbeam::model::scenario::InitialState::Static {
        emit!(out, "started from the static equilibrium under the loads at t = 0");
    }
    emit!(
        out,
        "{:<8} {:>6} {:>10} {:>12}  {:<9} lateral deflection v at each beam end, min / max (m)",
        "model",
        "DOFs",
        "build",
        "integration",
        "status"
    );
    for response in &result.responses {
        out += &render_response(result, response);
    }
    let costs: Vec<String> = result
        .responses
        .iter()
        .map(|r| {
            format!(
                "{} {} ({:.1} % of its integration)",
                r.model,
                duration(r.recovery_s),
                100.0 * r.recovery_s / r.integration_s.max(1e-300)
            )
        })
        .collect();
    emit!(out, "{} recovery of the beam-end displacements: {}", scenario.output.recovery.name(), costs.join(", "));
    let step_errors: Vec<String> = result
        .responses
        .iter()
        .filter_map(|r| {
            let (k, e) = r.largest_step_error()?;
            let peak = r.largest_deflection();
            let share =
                if peak > 0.0 { format!("{:.1e} of the largest deflection", e / peak) } else { "no deflection".into() };
            Some(format!("{} {e:.1e} m at {} ({share})", r.model.name(), r.points[k]))
        })
        .collect();
    if !step_errors.is_empty() {
        emit!(out, "time step's estimated error, largest: {}", step_errors.join(", "));
    }
    if let Some(r) = &result.reduced {
        let f: Vec<String> = r.basis.frequencies.iter().map(|w| flexbeam::format::fixed(*w, 3, false)).collect();
        // A hub body's modes are its structure's clamped to the hub, not those of hub and structure.
        let structure = if scenario.hub.is_some() { "structure clamped to the hub" } else { "non-rotating structure" };
        emit!(
            out,
            "reduced basis: {} modes of the {structure} at {} rad/s{}",
            f.len(),
            f.join(", "),
            match r.basis.corrections {
                0 => String::new(),
                c => format!(", plus {c} static correction vectors"),
            }
        );
        if let Some(check) = result.response(ModelKind::Reduced).and_then(|r| r.basis_check.as_ref()) {
            emit!(
                out,
                "reduced basis check: {} modes{} differ from these by {:.1e} of the largest deflection",
                check.modes,
                if r.basis.corrections > 0 { " (with the static corrections)" } else { "" },
                check.relative
            );
        }
    }
    for (model, against) in result.compared_pairs() {
        let diffs = max_lateral_difference(model, against);
        let peaks = against.peak_laterals();
        let parts: Vec<String> = against
            .points
            .iter()
            .zip(diffs.iter().zip(&peaks))
            .map(|(n, (d, p))| {
                format!(
                    "{n} {d:.3e} m ({})",
                    flexbeam::format::relative_difference(*d, *p, result.full.structure.length_scale())
                )
            })
            .collect();
        let parts = if parts.len() > 4 { [&parts[..2], &parts[parts.len() - 1..]].concat() } else { parts };
        emit!(
            out,
            "{} vs {}, largest |difference| of v: {}",
            model.model.name(),
            against.model.name(),
            parts.join(", ")
        );
    }
    for path in written {
        emit!(out, "wrote {}", path.display());
    }
    out
}

/// The damping a run used, and how it was matched.
fn render_damping(d: &flexbeam::analysis::simulation::DampingUsed) -> String {
    let mut out = String::new();
    let matched = d.matched.map_or(String::new(), |m| {
        let source = if m.given { "given in damping.at_rad_s" } else { "the two lowest distinct frequencies at rest" };
        format!(": damping ratio {} at {:.4} and {:.4} rad/s, {source}", m.zeta, m.at[0], m.at[1])
    });
    emit!(
        out,
        "damping C = alpha M + beta K with alpha = {:.6e} 1/s, beta = {:.6e} s{matched}",
        d.rayleigh.alpha,
        d.rayleigh.beta
    );
    out
}

/// One model's line of the run's table, with its cause of divergence and its warnings.
fn render_response(result: &RunResult, response: &flexbeam::analysis::simulation::Response) -> String {
    let mut out = String::new();
    let build = match response.model {
        ModelKind::Full | ModelKind::Nonlinear => result.full.assembly_s,
        ModelKind::Reduced => result.reduced.as_ref().map_or(0.0, |r| r.reduction_s),
    };
    let status = match response.status {
        Status::Ok => "ok".to_owned(),
        Status::Diverged { t, .. } => format!("diverged at t = {t:.2} s"),
    };
    // Long chains: the first two beam ends and the last one.
    let n = response.points.len();
    let shown: Vec<usize> = if n <= 4 { (0..n).collect() } else { vec![0, 1, n - 1] };
    let ranges: Vec<String> = shown
        .iter()
        .map(|&k| {
            let (lo, hi) = response.lateral(k).fold((0.0_f64, 0.0_f64), |(a, b), v| (a.min(v), b.max(v)));
            format!(
                "{}: {} / {}",
                response.points[k],
                flexbeam::format::fixed(lo, 4, true),
                flexbeam::format::fixed(hi, 4, true)
            )
        })
        .collect();
    emit!(
        out,
        "{:<8} {:>6} {:>10} {:>12}  {:<9} {}",
        response.model.name(),
        response.dofs,
        duration(build),
        duration(response.integration_s),
        status,
        ranges.join(", ") + if n > 4 { " (every beam end in summary.json)" } else { "" }
    );
    if let Status::Diverged { cause, .. } = &response.status {
        emit!(out, "         cause: {cause}");
    }
    for w in &response.warnings {
        emit!(out, "         warning: {w}");
    }
    out
}
