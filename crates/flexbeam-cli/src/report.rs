//! The studies of [`flexbeam::study`] as files: a CSV for scripts, a Markdown table for people
//! (also printed), and figures. Every file is written atomically.

use std::path::{Path, PathBuf};

use crate::plot::{write_figure, Figure, Series, Style};
use flexbeam::analysis::simulation::{Response, RunResult, Status};
use flexbeam::analysis::statics::StaticDeflection;
use flexbeam::format::{duration, number};
use flexbeam::model::motion::HubDrive;
use flexbeam::model::scenario::Scenario;
use flexbeam::output::{write_atomic, write_csv, OutputError};
use flexbeam::study::compare::{observed_orders, AccuracyStudy, Campbell, Level, StiffeningStudy, Table2Row};

/// What a report wrote, and the table to print.
#[derive(Debug)]
pub struct Report {
    pub markdown: String,
    pub written: Vec<PathBuf>,
    /// The result as JSON (`--json`), for the commands that offer it; null for the others.
    pub json: serde_json::Value,
}

/// A Markdown table.
pub fn markdown(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = format!("| {} |\n|{}\n", header.join(" | "), " --- |".repeat(header.len()));
    for row in rows {
        out += &format!("| {} |\n", row.join(" | "));
    }
    out
}

/// `DIR/<stem>.source.json`: the scenario a study's files were computed from (its name and the
/// fingerprint of its text), which the report checks before it shows them.
fn write_source(dir: &Path, stem: &str, scenario: &Scenario) -> Result<PathBuf, OutputError> {
    let path = source_path(dir, stem);
    let json = serde_json::json!({ "scenario": scenario.name, "source": scenario.source });
    write_atomic(&path, |w| writeln!(w, "{}", serde_json::to_string_pretty(&json).expect("plain JSON")))?;
    Ok(path)
}

/// Where a study's `<stem>.source.json` lives.
pub fn source_path(dir: &Path, stem: &str) -> PathBuf {
    dir.join(format!("{stem}.source.json"))
}

/// Whether the study `stem` in `dir` was computed from the text of `scenario`.
pub fn computed_from(dir: &Path, stem: &str, scenario: &Scenario) -> bool {
    let read = std::fs::read_to_string(source_path(dir, stem))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    read.is_some_and(|v| v["source"].as_str() == Some(scenario.source.as_str()))
}

fn write_table(
    dir: &Path,
    stem: &str,
    header: &[&str],
    rows: &[Vec<String>],
    md: &str,
) -> Result<Vec<PathBuf>, OutputError> {
    let csv = dir.join(format!("{stem}.csv"));
    let header: Vec<String> = header.iter().map(|s| s.to_string()).collect();
    write_atomic(&csv, |w| write_csv(w, &header, rows.iter().cloned()))?;
    let md_path = dir.join(format!("{stem}.md"));
    write_atomic(&md_path, |w| w.write_all(md.as_bytes()))?;
    Ok(vec![csv, md_path])
}

fn percent(x: f64) -> String {
    if x == 0.0 || 100.0 * x.abs() >= 1e-2 {
        format!("{:.3} %", 100.0 * x)
    } else {
        format!("{:.2e} %", 100.0 * x)
    }
}

/// `table2.csv`, `table2.md` and `table2.png`/`.svg` in `dir`.
pub fn table2(dir: &Path, rows: &[Table2Row]) -> Result<Report, OutputError> {
    let header = [
        "scenario",
        "full_dofs",
        "reduced_modes",
        "full_s",
        "reduced_s",
        "speedup",
        "max_abs_diff_m",
        "rel_diff",
        "status",
        "diverged_at_s",
    ];
    let md = table2_markdown(rows);
    let mut written = write_table(dir, "table2", &header, &table2_rows(rows), &md)?;
    written.extend(write_figure(&dir.join("table2"), &table2_figure(rows))?);
    Ok(Report { markdown: md, written, json: serde_json::Value::Null })
}

/// `table2.csv`'s rows.
fn table2_rows(rows: &[Table2Row]) -> Vec<Vec<String>> {
    rows.iter()
        .map(|r| {
            let mut row = vec![
                r.label.clone(),
                r.full_dofs.to_string(),
                r.reduced_size().to_string(),
                number(r.full_s()),
                number(r.reduced_s()),
                number(r.speedup()),
                number(r.max_abs_diff_m),
                number(r.rel_diff),
            ];
            row.extend(status_columns(&r.status));
            row
        })
        .collect()
}

/// `table2.md`, with the paper's own times beside ours.
fn table2_markdown(rows: &[Table2Row]) -> String {
    let md_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let paper = r.paper_s;
            vec![
                r.label.clone(),
                r.full_dofs.to_string(),
                match r.corrections {
                    0 => r.modes.to_string(),
                    c => format!("{} + {c}", r.modes),
                },
                duration(r.assembly_s),
                duration(r.modal_s),
                duration(r.full_integration_s),
                duration(r.reduced_integration_s),
                duration(r.full_s()),
                duration(r.reduced_s()),
                format!("{:.1}", r.speedup()),
                r.point.clone(),
                format!("{:.3e}", r.max_abs_diff_m),
                percent(r.rel_diff),
                paper.map_or("".into(), |p| format!("{} s", p[0])),
                paper.map_or("".into(), |p| format!("{} s", p[1])),
                status_text(&r.status),
            ]
        })
        .collect();
    let mut md = String::from(
        "Full against modally reduced model (paper Table 2). Times are medians of repeated runs on \
         this machine: assembly (mesh, matrices, stiffening solves) is shared; the reduced total adds \
         the modal analysis. The difference is the largest |reduced - full| lateral deflection over \
         the run at the beam end that deflects most, relative to the full model's peak there. The \
         paper columns are the paper's own times, on its hardware of 2000. A diverged row's times \
         and difference are those of a run cut short.\n\n",
    );
    md += &markdown(
        &[
            "scenario",
            "full DOFs",
            "modes",
            "assembly",
            "modal analysis",
            "full integration",
            "reduced integration",
            "full total",
            "reduced total",
            "speed-up",
            "point",
            "max abs diff (m)",
            "of peak",
            "paper full",
            "paper reduced",
            "status",
        ],
        &md_rows,
    );
    md
}

/// The reduced models' time against their error.
fn table2_figure(rows: &[Table2Row]) -> Figure {
    let (f0, f1) = rows.iter().fold((f64::INFINITY, 0.0_f64), |(a, b), r| (a.min(r.full_s()), b.max(r.full_s())));
    let mut figure = Figure::new(
        format!("Reduced models: time against error (full models: {} to {})", duration(f0), duration(f1)),
        "reduced simulation time (s)",
        "max |reduced - full| / peak",
    );
    figure.log_axes = true;
    for r in rows {
        let label = match r.status {
            Status::Ok => format!("{} ({} DOF)", r.label, r.reduced_size()),
            ref diverged => format!("{} ({} DOF): {}, cut short", r.label, r.reduced_size(), status_text(diverged)),
        };
        let style = if matches!(r.status, Status::Ok) { Style::Points } else { Style::Crosses };
        figure.series.push(Series::new(label, vec![(r.reduced_s(), r.rel_diff.max(1e-12))], style));
    }
    figure
}

fn lateral_series(label: String, r: &Response, k: usize, style: Style) -> Series {
    Series::new(label, r.times.iter().copied().zip(r.lateral(k)).collect(), style)
}

/// For people: `ok` or `diverged at t = 9.17 s`.
fn status_text(status: &Status) -> String {
    match status {
        Status::Ok => "ok".into(),
        Status::Diverged { t, .. } => format!("diverged at t = {t:.2} s"),
    }
}

/// For scripts, the CSV columns `status` (`ok` or `diverged`) and `diverged_at_s` (empty when ok).
fn status_columns(status: &Status) -> [String; 2] {
    match status {
        Status::Ok => ["ok".into(), String::new()],
        Status::Diverged { t, .. } => ["diverged".into(), number(*t)],
    }
}

fn range_v(r: &Response, k: usize) -> (f64, f64) {
    r.lateral(k).fold((0.0_f64, 0.0_f64), |(a, b), v| (a.min(v), b.max(v)))
}

/// `stiffening.csv`, `.md`, `.png`, `.svg` in `dir`.
pub fn stiffening(dir: &Path, scenario: &Scenario, study: &StiffeningStudy) -> Result<Report, OutputError> {
    let k = study.stiffened.main_point();
    let point = study.stiffened.points[k].clone();
    let static_v = |m: usize| study.statics[m].values[2 * k];
    let crit = |c: Option<f64>| c.map_or("none".to_owned(), number);
    let mut rows = Vec::new();
    for (name, r, statics, critical) in [
        ("stiffened", &study.stiffened, 0, study.critical_stiffened),
        ("unstiffened", &study.unstiffened, 1, study.critical_unstiffened),
    ] {
        let (lo, hi) = range_v(r, k);
        let [status, diverged] = status_columns(&r.status);
        rows.push(vec![
            name.into(),
            status,
            diverged,
            point.clone(),
            number(lo),
            number(hi),
            number(static_v(statics)),
            crit(critical),
        ]);
    }
    rows.push(vec![
        "K alone (static)".into(),
        "static only".into(),
        "".into(),
        point.clone(),
        "".into(),
        "".into(),
        number(static_v(2)),
        "".into(),
    ]);
    let header =
        ["variant", "status", "diverged_at_s", "point", "v_min_m", "v_max_m", "static_v_m", "critical_speed_rad_s"];
    let md_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let f = |s: &String| s.parse::<f64>().map_or(s.clone(), |x| format!("{x:+.4}"));
            vec![r[0].clone(), r[1].clone(), f(&r[4]), f(&r[5]), f(&r[6]), r[7].clone()]
        })
        .collect();
    let mut md = format!(
        "{}: full model with and without motion-induced stiffening (paper Fig. 6), lateral deflection at \
         {point} (linear recovery, as in the paper). Static: steady deflection at omega = {} rad/s; \
         critical speed: the spin at which the model's effective stiffness becomes singular.\n\n",
        scenario.name, study.omega
    );
    md +=
        &markdown(&["variant", "status", "v min (m)", "v max (m)", "static v (m)", "critical speed (rad/s)"], &md_rows);
    let mut written = write_table(dir, "stiffening", &header, &rows, &md)?;
    written.push(write_source(dir, "stiffening", scenario)?);

    let mut figure = Figure::new(
        format!("{}: lateral deflection at {point}", scenario.name),
        "time (s)",
        "lateral deflection v (m)",
    );
    let (lo, hi) = range_v(&study.stiffened, k);
    let span = (hi - lo).max(1e-6);
    figure.y_range = Some((lo - 1.5 * span, hi + 1.5 * span));
    figure.series.push(lateral_series("with stiffening".into(), &study.stiffened, k, Style::Solid));
    figure.series.push(lateral_series(
        "without stiffening (conventional linear)".into(),
        &study.unstiffened,
        k,
        Style::Dashed,
    ));
    if let Status::Diverged { t, .. } = study.unstiffened.status {
        figure.markers.push((t, format!(" diverged at {t:.2} s")));
    }
    written.extend(write_figure(&dir.join("stiffening"), &figure)?);
    Ok(Report { markdown: md, written, json: serde_json::Value::Null })
}

/// The most output points `response.*` draws.
const RESPONSE_POINTS: usize = 8;

/// `stem.png` and `stem.svg`: the lateral deflection of each output point (the first
/// [`RESPONSE_POINTS`]) over time, one colour per point, one line style per model
/// ([`model_style`]).
pub fn response_figure(stem: &Path, scenario: &Scenario, result: &RunResult) -> Result<Vec<PathBuf>, OutputError> {
    write_figure(stem, &response_plot(scenario, result))
}

/// The line of the m-th model run in a figure of several: solid, dashed, dotted.
pub fn model_style(m: usize) -> Style {
    [Style::Solid, Style::Dashed, Style::Dotted][m.min(2)]
}

/// The figure of [`response_figure`].
pub fn response_plot(scenario: &Scenario, result: &RunResult) -> Figure {
    let mut figure = Figure::new(
        format!("{}: lateral deflection v of each point", scenario.name),
        "time (s)",
        "lateral deflection v (m)",
    );
    for (m, r) in result.responses.iter().enumerate() {
        for (k, point) in r.points.iter().enumerate().take(RESPONSE_POINTS) {
            figure.series.push(lateral_series(format!("{point} ({})", r.model), r, k, model_style(m)).colored(k));
        }
        if let Status::Diverged { t, .. } = r.status {
            figure.markers.push((t, format!(" {} diverged at {t:.2} s", r.model)));
        }
    }
    figure
}

/// `stem.png` and `stem.svg`, where the hub is a body: [`hub_plot`] (nothing written otherwise).
pub fn hub_figure(stem: &Path, scenario: &Scenario, result: &RunResult) -> Result<Vec<PathBuf>, OutputError> {
    match hub_plot(scenario, result) {
        Some(figure) => write_figure(stem, &figure),
        None => Ok(vec![]),
    }
}

/// The hub body's angle (deg) over time, for every model that turned it (None: the hub's
/// motion is prescribed).
pub fn hub_plot(scenario: &Scenario, result: &RunResult) -> Option<Figure> {
    let turned: Vec<_> = result.responses.iter().filter(|r| !r.hub.is_empty()).collect();
    if turned.is_empty() {
        return None;
    }
    let mut figure = Figure::new(format!("{}: hub angle", scenario.name), "time (s)", "hub angle theta (deg)");
    for (m, r) in turned.iter().enumerate() {
        let points = r.times.iter().zip(&r.hub).map(|(t, h)| (*t, h[0].to_degrees())).collect();
        figure.series.push(Series::new(format!("hub ({})", r.model), points, model_style(m)).colored(0));
    }
    if let Some(HubDrive::Servo(servo)) = scenario.hub.as_ref().map(|h| &h.drive) {
        let points = turned[0].times.iter().map(|t| (*t, servo.reference(*t).0.to_degrees())).collect();
        figure.series.push(Series::new("the servo's reference".to_owned(), points, Style::Dotted).colored(1));
    }
    Some(figure)
}

/// How many deformed instants `shape.*` draws.
const SHAPE_INSTANTS: usize = 6;

/// `stem.png` and `stem.svg`: the most accurate model's deformed structure in the hub frame at
/// [`SHAPE_INSTANTS`] instants spread over the run (and the undeformed one, grey), deflections
/// magnified as in the report so that they show.
pub fn shape_figure(stem: &Path, scenario: &Scenario, result: &RunResult) -> Result<Vec<PathBuf>, OutputError> {
    let structure = &result.full.structure;
    let nodes = structure.nodes();
    let shown = result
        .reference()
        .filter(|r| r.shape.is_some())
        .or_else(|| result.responses.iter().find(|r| r.shape.is_some()));
    let empty = flexbeam::analysis::recovery::Shape::default();
    let (model, shape) = shown.map_or(("none", &empty), |r| (r.model.name(), r.shape.as_ref().expect("filtered")));
    let magnification = crate::html::default_magnification(shape.largest(), structure);
    let mut figure = Figure::new(
        format!("{}: {model} model in the hub frame (deflection x {magnification})", scenario.name),
        "a1 (m)",
        "a2 (m)",
    );
    let n = shape.frames.len();
    let instants: Vec<usize> =
        if n == 0 { vec![] } else { (1..=SHAPE_INSTANTS).map(|i| (i * (n - 1)).div_ceil(SHAPE_INSTANTS)).collect() };
    let mut add = |label: String, color: usize, displacement: &dyn Fn(usize) -> [f64; 2], style: Style| {
        for k in 0..structure.beams().len() {
            let points = structure
                .beam_nodes(k)
                .into_iter()
                .map(|i| {
                    let d = displacement(i);
                    (nodes[i][0] + magnification * d[0], nodes[i][1] + magnification * d[1])
                })
                .collect();
            let label = if k == 0 { label.clone() } else { String::new() };
            figure.series.push(Series::new(label, points, style).colored(color));
        }
    };
    add("undeformed".to_owned(), 0, &|_| [0.0, 0.0], Style::Guide);
    for (c, &f) in instants.iter().enumerate() {
        add(format!("t = {:.2} s", shape.times[f]), c, &|i| shape.frames[f][i], Style::Solid);
    }
    // Equal scales on both axes (the plotting area is about 1.45 times wider than high).
    if let Some(((x0, x1), (y0, y1))) = figure.bounds() {
        let height = ((x1 - x0) / 1.45).max(y1 - y0) * 1.15;
        let middle = 0.5 * (y0 + y1);
        figure.y_range = Some((middle - 0.5 * height, middle + 0.5 * height));
    }
    write_figure(stem, &figure)
}

/// `elements.*` or `dt.*` in `dir`: one row per level, figures of the responses and of the
/// convergence.
pub fn convergence(
    dir: &Path,
    scenario: &Scenario,
    levels: &[Level],
    kind: ConvergenceKind,
) -> Result<Report, OutputError> {
    let study = ConvergenceView::new(scenario, levels, kind);
    let stem = match kind {
        ConvergenceKind::Elements => "elements",
        ConvergenceKind::TimeStep => "dt",
    };
    let header0 = match kind {
        ConvergenceKind::Elements => "elements_beam1",
        ConvergenceKind::TimeStep => "dt_s",
    };
    let header =
        [header0, "dofs", "point", "max_abs_diff_to_finest_m", "rel_diff", "observed_order", "status", "diverged_at_s"];
    let md = study.markdown();
    let mut written = write_table(dir, stem, &header, &study.rows(), &md)?;
    written.push(write_source(dir, stem, scenario)?);
    written.extend(write_figure(&dir.join(stem), &study.differences_figure())?);
    written.extend(write_figure(&dir.join(format!("{stem}_convergence")), &study.convergence_figure())?);
    Ok(Report { markdown: md, written, json: serde_json::Value::Null })
}

/// A convergence study as the report shows it, at the point that swings the most in the finest
/// level.
struct ConvergenceView<'a> {
    scenario: &'a Scenario,
    levels: &'a [Level],
    kind: ConvergenceKind,
    k: usize,
    point: String,
    /// The finest level's peak at the point, m.
    peak: f64,
    orders: Vec<Option<f64>>,
}

impl<'a> ConvergenceView<'a> {
    fn new(scenario: &'a Scenario, levels: &'a [Level], kind: ConvergenceKind) -> Self {
        let finest = &levels.last().expect("levels").response;
        let k = finest.main_point();
        Self {
            scenario,
            levels,
            kind,
            k,
            point: finest.points[k].clone(),
            peak: finest.peak_lateral(k),
            orders: observed_orders(levels, k),
        }
    }

    /// The parameter's name with its unit.
    fn parameter(&self) -> &'static str {
        match self.kind {
            ConvergenceKind::Elements => "elements on beam 1",
            ConvergenceKind::TimeStep => "dt (s)",
        }
    }

    fn show(&self, p: f64) -> String {
        match self.kind {
            ConvergenceKind::Elements => format!("{p:.0}"),
            ConvergenceKind::TimeStep => format!("{p:e}"),
        }
    }

    /// The CSV rows, one per level.
    fn rows(&self) -> Vec<Vec<String>> {
        let mut rows = Vec::new();
        for (level, order) in self.levels.iter().zip(&self.orders) {
            let d = level.diff_to_finest[self.k];
            let mut row = vec![
                self.show(level.parameter),
                level.dofs.to_string(),
                self.point.clone(),
                number(d),
                number(d / self.peak),
                order.map_or(String::new(), number),
            ];
            row.extend(status_columns(&level.response.status));
            rows.push(row);
        }
        rows
    }

    fn markdown(&self) -> String {
        let (point, peak) = (&self.point, self.peak);
        let what = match self.kind {
            ConvergenceKind::Elements => "mesh (paper Fig. 2; other beams at the same element size)",
            ConvergenceKind::TimeStep => "time step (the counterpart of the paper's Fig. 5)",
        };
        let mut md = format!(
            "{}: convergence of the {} model's lateral deflection at {point} with the {what}. Each \
             level's largest difference to the finest level over the run, relative to the peak \
             {peak:.4} m; the observed order compares successive levels.\n\n",
            self.scenario.name,
            self.levels[0].response.model.name()
        );
        let md_rows: Vec<Vec<String>> = self
            .levels
            .iter()
            .zip(&self.orders)
            .map(|(level, order)| {
                let d = level.diff_to_finest[self.k];
                vec![
                    self.show(level.parameter),
                    level.dofs.to_string(),
                    format!("{d:.3e}"),
                    percent(d / peak),
                    order.map_or("".into(), |o| format!("{o:.2}")),
                    status_text(&level.response.status),
                ]
            })
            .collect();
        let header = [self.parameter(), "DOFs", "max abs diff to finest (m)", "of peak", "observed order", "status"];
        md += &markdown(&header, &md_rows);
        md
    }

    /// The levels' responses lie on one another: their differences to the finest level show.
    fn differences_figure(&self) -> Figure {
        let (k, parameter) = (self.k, self.parameter());
        let finest = self.levels.last().expect("levels");
        let mut figure = Figure::new(
            format!("{}: difference to the finest level at {}", self.scenario.name, self.point),
            format!(
                "time (s); finest level {} = {}, its peak {:.4} m",
                parameter,
                self.show(finest.parameter),
                self.peak
            ),
            "v - v_finest (m)",
        );
        let finest_v: Vec<f64> = finest.response.lateral(k).collect();
        for (i, level) in self.levels[..self.levels.len() - 1].iter().enumerate() {
            let points = level
                .response
                .times
                .iter()
                .zip(level.response.lateral(k))
                .zip(&finest_v)
                .map(|((t, v), f)| (*t, v - f))
                .collect();
            let label = format!("{} = {}", parameter, self.show(level.parameter));
            figure.series.push(Series::new(label, points, Style::Solid).colored(i));
            if let Status::Diverged { t, .. } = level.response.status {
                figure.markers.push((t, format!(" {} = {} diverged", parameter, self.show(level.parameter))));
            }
        }
        figure
    }

    /// Each level's difference to the finest against its parameter, on log axes, with the
    /// expected order as a guide through the finest computed level: h^4 (error falling as
    /// elements^-4) or dt^2.
    fn convergence_figure(&self) -> Figure {
        let (k, peak) = (self.k, self.peak);
        let title = format!("{}: convergence at {}", self.scenario.name, self.point);
        let mut conv = Figure::new(title, self.parameter(), "max |v - v_finest| / peak");
        conv.log_axes = true;
        let coarser = &self.levels[..self.levels.len() - 1];
        let pts: Vec<(f64, f64)> =
            coarser.iter().map(|l| (l.parameter, l.diff_to_finest[k] / peak)).filter(|p| p.1 > 0.0).collect();
        let diverged: Vec<(f64, f64)> = coarser
            .iter()
            .filter(|l| !matches!(l.response.status, Status::Ok))
            .map(|l| (l.parameter, (l.diff_to_finest[k] / peak).max(1e-12)))
            .collect();
        let (order, name) = match self.kind {
            ConvergenceKind::Elements => (-4.0, "slope of h^4"),
            ConvergenceKind::TimeStep => (2.0, "slope of dt^2"),
        };
        let guide = pts.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map(|&(x, y)| {
            let (xa, xb) = pts.iter().fold((x, x), |(a, b), p| (a.min(p.0), b.max(p.0)));
            vec![(xa, y * (xa / x).powf(order)), (xb, y * (xb / x).powf(order))]
        });
        conv.series.push(Series::new("difference to the finest level", pts, Style::LinePoints));
        if !diverged.is_empty() {
            conv.series.push(Series::new("a level that diverged (cut short)", diverged, Style::Crosses));
        }
        if let Some(guide) = guide {
            conv.series.push(Series::new(name, guide, Style::Guide));
        }
        conv
    }
}

/// Which parameter a convergence study varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConvergenceKind {
    Elements,
    TimeStep,
}

/// Rows of an earlier `static.csv` with the same columns, except those at spin rate `omega`:
/// each `static --omega W` adds its rows (or replaces its own) instead of overwriting the others.
fn earlier_static_rows(path: &Path, header: &[String], omega: &str) -> Vec<Vec<String>> {
    match flexbeam::output::read_csv(path) {
        Ok((h, rows)) if h == header => rows.into_iter().filter(|r| r[2] != omega).collect(),
        _ => vec![],
    }
}

/// `static.csv` (rows for every spin rate computed so far, ascending) and `static.md` (this one) in `dir`.
pub fn statics(
    dir: &Path,
    scenario: &Scenario,
    omega: f64,
    results: &[StaticDeflection],
    points: &[String],
) -> Result<Report, OutputError> {
    let mut header = vec!["model".to_owned(), "equation".into(), "omega_rad_s".into(), "stable".into()];
    header.extend(points.iter().flat_map(|p| [format!("{p}_v"), format!("{p}_u")]));
    let mut rows = earlier_static_rows(&dir.join("static.csv"), &header, &number(omega));
    rows.extend(results.iter().map(|r| {
        let mut row = vec![r.model.name().into(), r.model.equation().into(), number(omega), r.stable.to_string()];
        row.extend(r.values.iter().map(|v| number(*v)));
        row
    }));
    // Stable: the models keep their order within one spin rate.
    rows.sort_by(|a, b| a[2].parse::<f64>().unwrap_or(f64::NAN).total_cmp(&b[2].parse::<f64>().unwrap_or(f64::NAN)));
    let md_rows: Vec<Vec<String>> = results
        .iter()
        .map(|r| {
            let mut row = vec![
                r.model.name().to_owned(),
                format!("`{}`", r.model.equation()),
                if r.stable { "yes".into() } else { "no (beyond its critical speed or buckling load)".into() },
            ];
            row.extend(r.values.iter().map(|v| format!("{v:+.4}")));
            row
        })
        .collect();
    let mut md_header = vec!["model", "stiffness", "stable"];
    let cols: Vec<String> = points.iter().flat_map(|p| [format!("{p} v (m)"), format!("{p} u (m)")]).collect();
    md_header.extend(cols.iter().map(String::as_str));
    let g = flexbeam::study::compare::static_gravity(scenario);
    let gravity = if g == [0.0, 0.0] {
        String::new()
    } else {
        format!(" and gravity [{:.4}, {:.4}] m/s^2 in the hub frame (as at t = 0)", g[0], g[1])
    };
    let mut md = format!(
        "{}: steady deflection under a constant spin of {omega} rad/s (hub point fixed){gravity}, solving \
         `A q = f` with each stiffness A ({} recovery of the displacements); an unstable equilibrium is \
         one beyond that model's critical speed or buckling load.\n\n",
        scenario.name,
        scenario.output.recovery.name()
    );
    md += &markdown(&md_header, &md_rows);
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut written = write_table(dir, "static", &header, &rows, &md)?;
    written.push(write_source(dir, "static", scenario)?);
    let json = serde_json::json!({
        "scenario": scenario.name,
        "omega_rad_s": omega,
        "models": results.iter().map(|r| serde_json::json!({
            "model": r.model.name(),
            "equation": r.model.equation(),
            "stable": r.stable,
            "points": points.iter().enumerate().map(|(k, p)| (p.clone(), serde_json::json!({"v": r.values[2 * k], "u": r.values[2 * k + 1]}))).collect::<serde_json::Map<_, _>>(),
        })).collect::<Vec<_>>(),
    });
    Ok(Report { markdown: md, written, json })
}

/// `modes.csv`, `modes.md` and (for a sweep) `campbell.png`/`.svg` in `dir`.
pub fn modes(dir: &Path, scenario: &Scenario, study: &Campbell) -> Result<Report, OutputError> {
    let header = [
        "omega_rad_s",
        "model",
        "mode",
        "frequency_no_coriolis_rad_s",
        "frequency_rad_s",
        "growth_rate_1_s",
        "damping_ratio",
        "stable",
    ];
    let md = modes_markdown(scenario, study);
    let mut written = write_table(dir, "modes", &header, &modes_rows(study), &md)?;
    written.push(write_source(dir, "modes", scenario)?);
    if study.stiffened.len() > 1 {
        written.extend(write_figure(&dir.join("campbell"), &campbell_figure(scenario, study))?);
    }
    Ok(Report { markdown: md, written, json: study.to_json(scenario) })
}

/// `modes.csv`'s rows: one per spin rate, model and mode.
fn modes_rows(study: &Campbell) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for (name, spectra) in [("stiffened", &study.stiffened), ("unstiffened", &study.unstiffened)] {
        for s in spectra.iter() {
            for (i, (((a, b), zeta), growth)) in
                s.without_coriolis.iter().zip(&s.with_coriolis).zip(&s.damping_ratios).zip(&s.growth_rates).enumerate()
            {
                let zeta = zeta.map_or(String::new(), number);
                let stable = (*growth <= 0.0).to_string();
                rows.push(vec![
                    number(s.omega),
                    name.into(),
                    (i + 1).to_string(),
                    number(*a),
                    number(*b),
                    number(*growth),
                    zeta,
                    stable,
                ]);
            }
        }
    }
    rows
}

/// `modes.md`: the critical speeds and a table of the frequencies.
fn modes_markdown(scenario: &Scenario, study: &Campbell) -> String {
    let crit = |c: Option<f64>| c.map_or("none".to_owned(), |w| format!("{w:.4} rad/s"));
    let mut md = format!(
        "{}: natural frequencies of the rotating structure (rad/s). Without Coriolis: the signed \
         frequency sign(l) sqrt(|l|) of (K_eff, M), zero where the model loses stability; with \
         Coriolis: |Im s| of the quadratic eigenproblem. Critical speed (K_eff singular): \
         stiffened {}, unstiffened {}.{}\n\n",
        scenario.name,
        crit(study.critical_stiffened),
        crit(study.critical_unstiffened),
        study.note.as_ref().map_or(String::new(), |n| format!(" Note: {n}."))
    );
    if study.hub_acceleration != [0.0, 0.0] {
        md += &format!(
            "Spectra include the steady hub acceleration less gravity, a_A - g = [{}, {}] m/s^2 (hub frame); the \
             critical hub acceleration along it (buckling under the structure's own inertia) is {}.\n\n",
            study.hub_acceleration[0],
            study.hub_acceleration[1],
            study.critical_hub_acceleration.map_or("none (it only pulls)".to_owned(), |a| format!("{a:.3} m/s^2"))
        );
    }
    let count = study.stiffened.first().map_or(0, |s| s.with_coriolis.len());
    let mut md_header = vec!["omega".to_owned(), "model".into(), "stable".into()];
    md_header.extend((1..=count).map(|i| format!("mode {i}: no Coriolis / with")));
    let mut md_rows = Vec::new();
    for (a, b) in study.stiffened.iter().zip(&study.unstiffened) {
        for (name, s) in [("stiffened", a), ("unstiffened", b)] {
            let mut row = vec![
                format!("{}", s.omega),
                name.into(),
                s.instability().map_or("yes".into(), |why| format!("no ({why})")),
            ];
            row.extend(s.without_coriolis.iter().zip(&s.with_coriolis).zip(&s.damping_ratios).map(|((x, y), zeta)| {
                match zeta {
                    Some(z) if *z != 0.0 => format!("{x:.4} / {y:.4} (zeta {z:.4})"),
                    _ => format!("{x:.4} / {y:.4}"),
                }
            }));
            md_rows.push(row);
        }
    }
    let md_header: Vec<&str> = md_header.iter().map(String::as_str).collect();
    md += &markdown(&md_header, &md_rows);
    md
}

/// The Campbell diagram of a sweep over spin rates.
fn campbell_figure(scenario: &Scenario, study: &Campbell) -> Figure {
    let count = study.stiffened.first().map_or(0, |s| s.with_coriolis.len());
    let mut figure = Figure::new(
        format!("{}: Campbell diagram (lines: no Coriolis, rings: with; below zero: divergence)", scenario.name),
        "spin rate omega (rad/s)",
        "signed frequency (rad/s)",
    );
    for i in 0..count {
        let curve = |spectra: &[flexbeam::analysis::vibration::Spectrum]| -> Vec<(f64, f64)> {
            spectra.iter().map(|s| (s.omega, s.without_coriolis[i])).collect()
        };
        let coriolis: Vec<(f64, f64)> = study.stiffened.iter().map(|s| (s.omega, s.with_coriolis[i])).collect();
        figure
            .series
            .push(Series::new(format!("mode {} stiffened", i + 1), curve(&study.stiffened), Style::Solid).colored(i));
        figure
            .series
            .push(Series::new(format!("mode {} stiffened, with Coriolis", i + 1), coriolis, Style::Rings).colored(i));
        figure.series.push(
            Series::new(format!("mode {} unstiffened", i + 1), curve(&study.unstiffened), Style::Dashed).colored(i),
        );
    }
    let (w0, w1) = (study.stiffened[0].omega, study.stiffened.last().expect("sweep").omega);
    figure.series.push(Series::new("f = omega (once per revolution)", vec![(w0, w0), (w1, w1)], Style::Guide));
    if let Some(w) = study.critical_unstiffened.filter(|w| *w >= w0 && *w <= w1) {
        figure.markers.push((w, format!(" unstiffened unstable above {w:.2} rad/s")));
    }
    figure
}

/// `accuracy.csv`, `.md`, `.png`, `.svg` in `dir`.
pub fn accuracy(dir: &Path, scenario: &Scenario, study: &AccuracyStudy) -> Result<Report, OutputError> {
    let header = [
        "model",
        "label",
        "dofs",
        "dt_s",
        "time_s",
        "runs",
        "status",
        "max_abs_error_m",
        "rel_error",
        "late_mean_error_m",
        "rel_mean_error",
        "diverged_at_s",
        "reference_error_m",
    ];
    let md = accuracy_markdown(scenario, study);
    let mut written = write_table(dir, "accuracy", &header, &accuracy_rows(study), &md)?;
    written.push(write_source(dir, "accuracy", scenario)?);
    written.extend(write_figure(&dir.join("accuracy"), &accuracy_figure(scenario, study))?);
    Ok(Report { markdown: md, written, json: serde_json::Value::Null })
}

/// The reference's row, then the ladder's.
fn accuracy_all(study: &AccuracyStudy) -> Vec<&flexbeam::study::compare::AccuracyRow> {
    std::iter::once(&study.reference).chain(&study.rows).collect()
}

/// `accuracy.csv`'s rows.
fn accuracy_rows(study: &AccuracyStudy) -> Vec<Vec<String>> {
    let reference_error = study.reference_estimate.total_m();
    let all = accuracy_all(study);
    let opt = |x: Option<f64>| x.map_or(String::new(), number);
    all.iter()
        .map(|r| {
            let [status, diverged_at] = status_columns(&r.status);
            vec![
                r.model.name().into(),
                r.label.clone(),
                r.dofs.to_string(),
                number(r.dt),
                number(r.time_s),
                r.runs.to_string(),
                status,
                opt(r.max_error_m),
                opt(r.max_error_m.map(|e| e / study.peak_m)),
                opt(r.mean_error_m),
                opt(r.mean_error_m.map(|e| e / study.peak_m)),
                diverged_at,
                opt(Some(reference_error).filter(|e| e.is_finite())),
            ]
        })
        .collect()
}

/// `accuracy.md`.
fn accuracy_markdown(scenario: &Scenario, study: &AccuracyStudy) -> String {
    let reference_error = study.reference_estimate.total_m();
    let all = accuracy_all(study);
    let md_rows: Vec<Vec<String>> = all
        .iter()
        .map(|r| {
            let err = |x: Option<f64>| match (&r.status, x) {
                (status @ Status::Diverged { .. }, _) => status_text(status),
                (_, Some(e)) if e > 0.0 && e < 2.0 * reference_error => {
                    format!("{e:.2e} m ({}; within twice the reference's own error)", percent(e / study.peak_m))
                }
                (_, Some(e)) => format!("{e:.2e} m ({})", percent(e / study.peak_m)),
                (_, None) => String::new(),
            };
            vec![
                r.label.clone(),
                r.dofs.to_string(),
                format!("{} ({} runs)", duration(r.time_s), r.runs),
                err(r.max_error_m),
                err(r.mean_error_m),
            ]
        })
        .collect();
    let mut md = format!(
        "{}: every cheaper model against the geometrically nonlinear reference (corotational, \
         {} elements on beam 1, dt = {:e} s{}), lateral deflection at {} (peak {:.4} m). Time: \
         median wall-clock of a whole run (build, modal analysis, integration; the reference's: all its \
         runs, on every core); error: the largest difference over the run, and that of the means over \
         the last sixth of it.{}\n\n",
        scenario.name,
        study.reference_elements,
        study.reference.dt,
        if study.reference_estimate.extrapolated {
            ", Richardson-extrapolated with the run at twice that step"
        } else {
            ""
        },
        study.point,
        study.peak_m,
        reference_words(&study.reference_estimate, study.peak_m)
    );
    md += &markdown(&["model", "DOFs", "time", "max error (of peak)", "late-mean error (of peak)"], &md_rows);
    md
}

/// Time against error, each model a point, the reference's own error as a floor.
fn accuracy_figure(scenario: &Scenario, study: &AccuracyStudy) -> Figure {
    let reference_error = study.reference_estimate.total_m();
    let mut figure = Figure::new(
        format!("{}: time against error (reference: nonlinear model)", scenario.name),
        "wall-clock time (s)",
        "max |v - v_ref| / peak",
    );
    figure.log_axes = true;
    for (i, r) in study.rows.iter().enumerate() {
        match (r.max_error_m, &r.status) {
            (Some(e), Status::Ok) => figure.series.push(
                Series::new(r.label.clone(), vec![(r.time_s, (e / study.peak_m).max(1e-9))], Style::Points).colored(i),
            ),
            // A run cut short has no error to compare: drawn as a cross at 100 % of the peak.
            (_, status) => figure.series.push(
                Series::new(
                    format!("{}: {} (drawn at 100 %)", r.label, status_text(status)),
                    vec![(r.time_s, 1.0)],
                    Style::Crosses,
                )
                .colored(i),
            ),
        }
    }
    let times = study.rows.iter().map(|r| r.time_s).filter(|t| *t > 0.0);
    let (t0, t1) = times.fold((f64::INFINITY, 0.0_f64), |(a, b), t| (a.min(t), b.max(t)));
    if reference_error.is_finite() && reference_error > 0.0 && t1 > 0.0 {
        let floor = reference_error / study.peak_m;
        figure.series.push(Series::new(
            "the reference's own estimated error",
            vec![(t0, floor), (t1, floor)],
            Style::Guide,
        ));
    }
    figure
}

/// The reference's own estimated error, in words.
fn reference_words(e: &flexbeam::study::reference::Estimate, peak: f64) -> String {
    if !e.total_m().is_finite() {
        return " The reference's own error could not be estimated (its companion runs were not possible).".to_owned();
    }
    let refined = match e.refinements {
        0 => "it needed no refinement to stay below a tenth of the smallest error in the table (or 1e-7 of the \
            peak)"
            .to_owned(),
        n => format!(
            "refined {n} time{} to bring it below a tenth of the smallest error in the table (or 1e-7 of \
            the peak, at most twice)",
            if n == 1 { "" } else { "s" }
        ),
    };
    let step = match e.extrapolated {
        true => "its step's as the change of the extrapolation from the pair of runs one halving coarser",
        false => "its step's from a run at twice its step (a third of the difference)",
    };
    format!(
        " The reference's own error, {step}, its mesh's from the same on half its elements (a seventh, third order): \
         {:.2e} m ({} of the peak; step {:.1e} m, mesh {:.1e} m); {refined}.",
        e.total_m(),
        percent(e.total_m() / peak),
        e.dt_m,
        e.mesh_m
    )
}

/// What a sweep wrote beside its rows: the parameters and the grid's size, so that shards can
/// be merged and checked complete.
pub fn sweep_meta(
    name: &str,
    parameters: &[flexbeam::study::sweep::Parameter],
    ends: &[String],
    total: usize,
    shard: (usize, usize),
) -> serde_json::Value {
    serde_json::json!({
        "scenario": name,
        "parameters": parameters.iter().map(|p| serde_json::json!({"key": p.key, "values": p.values.iter().map(|v| v.to_string()).collect::<Vec<_>>()})).collect::<Vec<_>>(),
        "ends": ends,
        "points": total,
        "shard": [shard.0, shard.1],
    })
}

/// `sweep.csv` (the rows, in grid order), `sweep_times.csv` (each point's wall-clock),
/// `sweep.json` (the grid), `sweep.md` and, for numeric parameters, `sweep.png`/`.svg`, in `dir`.
/// `rows` and `times` are already formatted: they may come from shards being merged.
pub fn sweep(
    dir: &Path,
    meta: &serde_json::Value,
    header: &[String],
    rows: &[Vec<String>],
    times: &[Vec<String>],
) -> Result<Report, OutputError> {
    let mut staged = flexbeam::output::Staged::default();
    staged.add(&dir.join("sweep.csv"), |w| write_csv(w, header, rows.iter().cloned()))?;
    staged.add(&dir.join("sweep_times.csv"), |w| {
        write_csv(w, &["point".to_owned(), "time_s".to_owned()], times.iter().cloned())
    })?;
    staged.add(&dir.join("sweep.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, meta)?;
        writeln!(w)
    })?;
    let table = SweepTable::new(meta, header, rows);
    let md = table.markdown(times);
    staged.add(&dir.join("sweep.md"), |w| w.write_all(md.as_bytes()))?;
    let mut written = staged.commit()?;
    // One numeric parameter: lines of each beam end's largest |v| over it. Two: a heat map of the
    // largest |v| of any beam end. More: no figure (the rows say it all).
    let axes: Vec<usize> = table.varying.iter().filter_map(|p| table.column(p)).collect();
    let all_numeric = axes.iter().all(|&c| rows.iter().all(|r| numeric(r, c).is_some()));
    if all_numeric && axes.len() == 1 {
        written.extend(write_figure(&dir.join("sweep"), &table.lines(axes[0]))?);
    } else if all_numeric && axes.len() == 2 {
        written.extend(crate::plot::write_heat_map(&dir.join("sweep"), &table.heat_map([axes[0], axes[1]]))?);
    }
    Ok(Report { markdown: md, written, json: serde_json::Value::Null })
}

/// Column `c` of a formatted row as a number, where it is one.
fn numeric(r: &[String], c: usize) -> Option<f64> {
    r[c].parse::<f64>().ok()
}

/// A sweep's formatted rows with what `sweep.json` says of them.
struct SweepTable<'a> {
    meta: &'a serde_json::Value,
    header: &'a [String],
    rows: &'a [Vec<String>],
    /// The status column.
    status: usize,
    /// The beam ends, each with `_v_min` and `_v_max` columns.
    ends: Vec<String>,
    /// The parameters that vary (a --set with one value fixes a key, it is no axis).
    varying: Vec<String>,
    name: &'a str,
}

impl<'a> SweepTable<'a> {
    fn new(meta: &'a serde_json::Value, header: &'a [String], rows: &'a [Vec<String>]) -> Self {
        let status = header.iter().position(|h| h == "status").expect("sweep header has a status");
        let ends = meta["ends"]
            .as_array()
            .map_or(vec![], |a| a.iter().filter_map(|e| e.as_str().map(str::to_owned)).collect());
        let varying = meta["parameters"].as_array().map_or(vec![], |a| {
            a.iter()
                .filter(|p| p["values"].as_array().is_some_and(|v| v.len() > 1))
                .filter_map(|p| p["key"].as_str().map(str::to_owned))
                .collect()
        });
        let name = meta["scenario"].as_str().unwrap_or("");
        Self { meta, header, rows, status, ends, varying, name }
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The largest |v| of beam `end` in row r, where the point ran to the end.
    fn largest(&self, r: &[String], end: &str) -> Option<f64> {
        let (lo, hi) = (self.column(&format!("{end}_v_min"))?, self.column(&format!("{end}_v_max"))?);
        (r[self.status] == "ok").then(|| Some(numeric(r, lo)?.abs().max(numeric(r, hi)?.abs()))).flatten()
    }

    /// `sweep.md`: the counts by status, the total time and the first rows.
    fn markdown(&self, times: &[Vec<String>]) -> String {
        let rows = self.rows;
        let counts =
            ["ok", "diverged", "invalid", "failed"].map(|w| (w, rows.iter().filter(|r| r[self.status] == w).count()));
        let parameters: Vec<String> = self.meta["parameters"]
            .as_array()
            .map_or(vec![], |a| a.iter().filter_map(|p| p["key"].as_str().map(str::to_owned)).collect());
        let total_s: f64 = times.iter().filter_map(|t| t[1].parse::<f64>().ok()).sum();
        let mut md = format!(
            "{}: sweep over {} ({} points: {}). Per beam end the min, max and late mean (last sixth of \
             the run) of the lateral deflection v (m), and the lowest rotating frequency at the final \
             spin; {} of computing in all (`sweep_times.csv`).\n\n",
            self.name,
            parameters.join(", "),
            rows.len(),
            counts.iter().filter(|c| c.1 > 0).map(|(w, n)| format!("{n} {w}")).collect::<Vec<_>>().join(", "),
            flexbeam::format::duration(total_s),
        );
        const SHOWN: usize = 200;
        let header_refs: Vec<&str> = self.header.iter().map(String::as_str).collect();
        md += &markdown(&header_refs, &rows.iter().take(SHOWN).cloned().collect::<Vec<_>>());
        if rows.len() > SHOWN {
            md += &format!("\n(the first {SHOWN} of {} rows; all are in sweep.csv)\n", rows.len());
        }
        md
    }

    /// Each beam end's largest |v| over the parameter in column `axis`.
    fn lines(&self, axis: usize) -> Figure {
        let varying = &self.varying[0];
        let mut figure = Figure::new(
            format!("{}: largest |v| at each beam end over {varying}", self.name),
            varying.clone(),
            "largest |v| (m)",
        );
        for (i, end) in self.ends.iter().enumerate() {
            let points = self.rows.iter().filter_map(|r| Some((numeric(r, axis)?, self.largest(r, end)?))).collect();
            figure.series.push(Series::new(end.clone(), points, Style::LinePoints).colored(i));
        }
        // Points that did not run to the end (diverged, refused): crosses on the axis.
        let failed: Vec<(f64, f64)> = self
            .rows
            .iter()
            .filter(|r| r[self.status] != "ok")
            .filter_map(|r| Some((numeric(r, axis)?, 0.0)))
            .collect();
        if !failed.is_empty() {
            let label = "a point that is not ok (sweep.csv says why)";
            figure.series.push(Series::new(label, failed, Style::Crosses).colored(self.ends.len()));
        }
        figure
    }

    /// The largest |v| of any beam end over the parameters in columns `axes`.
    fn heat_map(&self, axes: [usize; 2]) -> crate::plot::HeatMap {
        let values = |c: usize| {
            let mut v: Vec<f64> = self.rows.iter().filter_map(|r| numeric(r, c)).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let (xs, ys) = (values(axes[0]), values(axes[1]));
        let mut z = vec![vec![None; ys.len()]; xs.len()];
        for r in self.rows {
            let (Some(x), Some(y)) = (numeric(r, axes[0]), numeric(r, axes[1])) else { continue };
            let (i, j) = (xs.partition_point(|v| *v < x), ys.partition_point(|v| *v < y));
            z[i][j] = self.ends.iter().filter_map(|e| self.largest(r, e)).reduce(f64::max);
        }
        crate::plot::HeatMap {
            title: format!("{}: largest |v| of any beam end (black: not ok)", self.name),
            x_label: self.varying[0].clone(),
            y_label: self.varying[1].clone(),
            z_label: "|v| (m)".into(),
            xs,
            ys,
            z,
        }
    }
}
