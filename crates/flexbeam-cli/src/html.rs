//! `report.html`: one self-contained page of a run that works offline (inline SVG, CSS and a
//! small script; nothing is fetched): the scenario in words and as a sketch, the models run
//! and how far apart they are, the beam-end histories and root moments of every model, an
//! animation of the deforming structure in the inertial and the hub frame, the `auto` plan,
//! and the tables and figures of the `compare` studies found beside it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::plot::{figure_svg, Figure, Series};
use flexbeam::analysis::recovery::Shape;
use flexbeam::analysis::simulation::{Response, RunResult, Status};
use flexbeam::model::motion::{HubBody, HubDrive, HubTranslation, Pivot, Spin};
use flexbeam::model::scenario::{DampingRequest, InitialState, ModelKind, Scenario};
use flexbeam::model::structure::{Mount, Structure};
use flexbeam::output::{write_atomic, OutputError};

/// At most this many frames are embedded for the animation (the run's samples are thinned to
/// them): a 30 s run at 0.01 s keeps the page small.
pub const ANIMATION_FRAMES: usize = 300;

/// The sample stride that keeps a run of `samples` samples within [`ANIMATION_FRAMES`].
pub fn frame_stride(samples: usize) -> usize {
    samples.div_ceil(ANIMATION_FRAMES).max(1)
}

/// The study files a report embeds when they are in the run's folder, in this order:
/// (table, figure, heading).
const STUDIES: [(&str, &str, &str); 6] = [
    ("stiffening.md", "stiffening.svg", "Stiffening on and off (`compare stiffening`)"),
    ("elements.md", "elements_convergence.svg", "Mesh convergence (`compare elements`)"),
    ("dt.md", "dt_convergence.svg", "Time-step convergence (`compare dt`)"),
    ("accuracy.md", "accuracy.svg", "Speed against error (`compare accuracy`)"),
    ("modes.md", "campbell.svg", "Frequencies and Campbell diagram (`modes`)"),
    ("static.md", "", "Steady deflection (`static`)"),
];

/// Writes `dir/report.html` for a run whose responses hold their shapes, and returns its path.
pub fn write_report(
    dir: &Path,
    scenario: &Scenario,
    result: &RunResult,
    summary: &Value,
) -> Result<PathBuf, OutputError> {
    let path = dir.join("report.html");
    let page = page(dir, scenario, result, summary);
    write_atomic(&path, |w| w.write_all(page.as_bytes()))?;
    Ok(path)
}

/// `<`, `>`, `&` and quotes escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn page(dir: &Path, scenario: &Scenario, result: &RunResult, summary: &Value) -> String {
    let structure = &result.full.structure;
    let mut body = String::new();
    let title = escape(&scenario.name);
    let _ = writeln!(body, "<h1>{title}</h1>");
    if let Some(d) = &scenario.description {
        let _ = writeln!(body, "<p class=\"lead\">{}</p>", escape(d));
    }
    let _ = writeln!(body, "<section><h2>The scenario</h2><div class=\"row\"><ul>");
    for line in scenario_in_words(scenario, structure) {
        let _ = writeln!(body, "<li>{}</li>", escape(&line));
    }
    let _ = writeln!(body, "</ul>{}</div></section>", sketch(structure));
    let _ = writeln!(body, "<section><h2>Models run</h2>{}</section>", models_table(result, summary));
    if let Some(plan) = summary.get("auto") {
        let _ = writeln!(body, "<section><h2>The <code>auto</code> plan</h2>{}</section>", plan_html(plan));
    }
    let _ = writeln!(body, "<section><h2>The structure moving</h2>{}</section>", animation(scenario, result));
    let _ = writeln!(
        body,
        "<section><h2>Beam-end deflection</h2>{}</section>",
        svg_or_note(&crate::report::response_plot(scenario, result))
    );
    if let Some(figure) = crate::report::hub_plot(scenario, result) {
        let words = hub_run_in_words(&result.responses);
        let _ = writeln!(body, "<section><h2>Hub angle</h2>{}{words}</section>", svg_or_note(&figure));
    }
    let _ = writeln!(
        body,
        "<section><h2>Root bending moment</h2>{}</section>",
        svg_or_note(&moment_plot(scenario, result))
    );
    for (table, figure, heading) in STUDIES {
        let (md, svg) = (
            std::fs::read_to_string(dir.join(table)).ok(),
            (!figure.is_empty()).then(|| std::fs::read_to_string(dir.join(figure)).ok()).flatten(),
        );
        if md.is_none() && svg.is_none() {
            continue;
        }
        let _ = writeln!(body, "<section><h2>{}</h2>", inline_code(&escape(heading)));
        let stem = table.trim_end_matches(".md");
        if !crate::report::computed_from(dir, stem, scenario) {
            let _ = writeln!(
                body,
                "<p class=\"note\">Left out: <code>{table}</code> in this folder was computed from another version of this \
                 scenario's file (or by an older flexbeam, before studies recorded their scenario). Run the study again to show it here.</p></section>"
            );
            continue;
        }
        if let Some(md) = md {
            body += &markdown_html(&md);
        }
        if let Some(svg) = svg {
            let _ = writeln!(body, "<div class=\"figure\">{}</div>", strip_xml_declaration(&svg));
        }
        body += "</section>\n";
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title}: flexbeam report</title>\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<style>{STYLE}</style></head>\n\
         <body>\n<p id=\"errors\" class=\"errors\"></p>\n{body}<footer>Written by flexbeam {}. Every number on this page is in the \
         run's <code>summary.json</code> and CSV files.</footer>\n</body></html>\n",
        env!("CARGO_PKG_VERSION")
    )
}

fn strip_xml_declaration(svg: &str) -> &str {
    svg.find("<svg").map_or(svg, |i| &svg[i..])
}

/// `` `x` `` as `<code>x</code>`.
fn inline_code(text: &str) -> String {
    let mut out = String::new();
    for (i, part) in text.split('`').enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<code>{part}</code>");
        } else {
            out += part;
        }
    }
    out
}

fn svg_or_note(figure: &Figure) -> String {
    match figure_svg(figure) {
        Ok(svg) => format!("<div class=\"figure\">{}</div>", strip_xml_declaration(&svg)),
        Err(e) => format!("<p>The figure could not be drawn: {}</p>", escape(&e)),
    }
}

/// A Markdown table (and the lines around it) as HTML.
fn markdown_html(md: &str) -> String {
    let mut out = String::new();
    let mut in_table = false;
    for line in md.lines().map(str::trim) {
        if line.starts_with('|') {
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            if cells.iter().all(|c| c.chars().all(|ch| ch == '-' || ch == ':')) {
                continue;
            }
            let tag = if in_table { "td" } else { "th" };
            if !in_table {
                out += "<table>";
                in_table = true;
            }
            out += "<tr>";
            for c in cells {
                let _ = write!(out, "<{tag}>{}</{tag}>", inline_code(&escape(c)));
            }
            out += "</tr>\n";
        } else {
            if in_table {
                out += "</table>\n";
                in_table = false;
            }
            if !line.is_empty() {
                let _ = writeln!(out, "<p>{}</p>", inline_code(&escape(line.trim_start_matches('#').trim())));
            }
        }
    }
    if in_table {
        out += "</table>\n";
    }
    out
}

/// A number with `digits` significant digits, plain where that reads well.
fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    if (-3..6).contains(&magnitude) {
        let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
        let plain = format!("{x:.decimals$}");
        // 6.000 reads as 6, 1.200 as 1.2.
        if plain.contains('.') {
            plain.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            plain
        }
    } else {
        format!("{x:.prec$e}", prec = digits - 1)
    }
}

/// The scenario as sentences: structure, masses, material, motion, environment, run.
fn scenario_in_words(scenario: &Scenario, structure: &Structure) -> Vec<String> {
    let mut lines = structure_in_words(scenario, structure);
    lines.extend(motion_in_words(scenario));
    match scenario.damping {
        Some(DampingRequest::Ratio { zeta, at: None }) => lines.push(format!(
            "Structural damping: ratio {} at the two lowest distinct frequencies at rest.",
            sig(zeta, 3)
        )),
        Some(DampingRequest::Ratio { zeta, at: Some([w1, w2]) }) => lines.push(format!(
            "Structural damping: ratio {} at {} and {} rad/s.",
            sig(zeta, 3),
            sig(w1, 4),
            sig(w2, 4)
        )),
        Some(DampingRequest::Rayleigh { alpha, beta }) => {
            lines.push(format!("Rayleigh damping alpha {} 1/s, beta {} s.", sig(alpha, 3), sig(beta, 3)))
        }
        None => {}
    }
    if scenario.initial == InitialState::Static {
        lines.push("The run starts from the static equilibrium under the loads at t = 0.".to_owned());
    }
    let sim = &scenario.simulation;
    lines.push(format!(
        "{} s in steps of {} s, motion-induced stiffening {}; models: {}.",
        sig(sim.t_end, 4),
        sig(sim.dt, 3),
        if sim.stiffening { "on" } else { "off" },
        sim.models.iter().map(|m| m.name()).collect::<Vec<_>>().join(", ")
    ));
    lines
}

/// The structure: its size, each beam with its mount and material, the point masses.
fn structure_in_words(scenario: &Scenario, structure: &Structure) -> Vec<String> {
    let layout = &scenario.layout;
    let mut lines = vec![format!(
        "{} straight beam{}, {} m of beam and {} kg in all, {} elements, {} degrees of freedom.",
        layout.beams.len(),
        if layout.beams.len() == 1 { "" } else { "s" },
        sig(layout.total_length(), 4),
        sig(structure.total_mass(), 4),
        structure.elements().len(),
        structure.dofs()
    )];
    for (k, beam) in layout.beams.iter().enumerate() {
        let mount = match layout.mounts[k] {
            Mount::Hub { root } => format!("clamped to the hub at ({}, {}) m", sig(root[0], 4), sig(root[1], 4)),
            Mount::Beam(p) => format!("welded to the free end of {}", layout.names[p]),
        };
        let m = &beam.material;
        lines.push(format!(
            "{}: {} m at {} deg from the hub axis a1, {} elements, {mount}; {} kg/m, EA {} N, EI {} N m^2.",
            layout.names[k],
            sig(beam.length, 4),
            sig(beam.angle.to_degrees(), 4),
            structure.beam_elements(k).len(),
            sig(m.mass_per_length, 4),
            sig(m.ea(), 3),
            sig(m.ei(), 3)
        ));
    }
    for mass in &layout.masses {
        lines.push(format!(
            "A point mass of {} kg (rotary inertia {} kg m^2) on {} at {} m from its root.",
            sig(mass.mass, 4),
            sig(mass.inertia, 3),
            layout.names[mass.beam],
            sig(mass.s, 4)
        ));
    }
    lines
}

/// A prescribed spin in a sentence.
fn spin_in_words(spin: &Spin) -> String {
    match spin {
        Spin::None => "The hub does not turn.".to_owned(),
        Spin::Constant { omega_s } => format!("The hub spins at a constant {} rad/s from t = 0.", sig(*omega_s, 4)),
        Spin::SpinUp { omega_s, t_s } => format!(
            "The hub spins up smoothly from rest to {} rad/s in {} s, then turns steadily.",
            sig(*omega_s, 4),
            sig(*t_s, 4)
        ),
        Spin::Slew { angle, t_s } => {
            format!("The hub slews rest to rest through {} deg in {} s.", sig(angle.to_degrees(), 4), sig(*t_s, 4))
        }
        Spin::Table(_) => "The hub turns as the motion table prescribes (a C2 cubic spline of its samples).".to_owned(),
    }
}

/// A hub body and what drives it, in a sentence.
fn hub_in_words(hub: &HubBody) -> String {
    let body = match hub.pivot {
        Pivot::Fixed => format!("The hub is a body of {} kg m^2 about its fixed centre", sig(hub.inertia, 4)),
        Pivot::Free { mass } => format!(
            "The hub is a body of {} kg and {} kg m^2 floating free in the plane",
            sig(mass, 4),
            sig(hub.inertia, 4)
        ),
    };
    match &hub.drive {
        HubDrive::Steps(steps) => {
            let steps: Vec<String> =
                steps.iter().map(|(t, tau)| format!("{} N m from {} s", sig(*tau, 4), sig(*t, 4))).collect();
            format!("{body}, turned by its torque: {}.", steps.join(", "))
        }
        HubDrive::Table(table) => format!(
            "{body}, turned by the torque of its table ({} samples, a C2 cubic spline, at most {} N m).",
            table.times().len(),
            sig(table.max_abs(), 4)
        ),
        HubDrive::Servo(servo) => format!(
            "{body}, turned by a servo (kp = {} N m/rad, kd = {} N m s/rad{}) that tracks this reference: {}",
            sig(servo.kp, 4),
            sig(servo.kd, 4),
            servo.limit.map_or(String::new(), |l| format!(", torque limit {} N m", sig(l, 4))),
            spin_in_words(&servo.reference)
        ),
    }
}

/// A hub body's run in a paragraph: how far a free hub's centre went (in the most accurate
/// model's run), and the balances each model's run kept (their departures relative to the work,
/// impulse or momentum they are read against).
fn hub_run_in_words(responses: &[Response]) -> String {
    let turned: Vec<&Response> = responses.iter().filter(|r| !r.hub.is_empty()).collect();
    let mut words = Vec::new();
    let most_accurate = ModelKind::BY_ACCURACY.iter().find_map(|&k| turned.iter().find(|r| r.model == k));
    if let Some(r) = most_accurate.filter(|r| r.hub_floats()) {
        let reach = r.hub.iter().map(|h| h[3].hypot(h[4])).fold(0.0, f64::max);
        let last = r.hub.last().map_or([0.0; 5], |h| *h);
        words.push(format!(
            "The hub centre floats: in the {} model it goes up to {} m from where it started and ends at ({}, {}) m.",
            r.model,
            sig(reach, 3),
            sig(last[3], 3),
            sig(last[4], 3)
        ));
    }
    for r in turned {
        let balances = r.balances.unwrap_or_default();
        let kept: Vec<String> = [
            ("energy against the torque's work", balances.energy),
            ("angular momentum against its impulse", balances.angular_momentum),
            ("linear momentum", balances.linear_momentum),
        ]
        .into_iter()
        .filter_map(|(what, b)| b.map(|b| format!("its {what} to {}", sig(b.relative(), 2))))
        .collect();
        if !kept.is_empty() {
            words.push(format!("The {} model's run kept {}.", r.model, kept.join(", ")));
        }
    }
    if words.is_empty() {
        String::new()
    } else {
        format!("<p>{}</p>", words.join(" "))
    }
}

/// The hub's spin and translation, and gravity.
fn motion_in_words(scenario: &Scenario) -> Vec<String> {
    let mut lines = Vec::new();
    lines.push(match &scenario.hub {
        Some(hub) => hub_in_words(hub),
        None => spin_in_words(&scenario.motion.spin),
    });
    if let Some(t) = &scenario.motion.translation {
        lines.push(match t {
            HubTranslation::Ramp { velocity, t_s } => format!(
                "The hub point speeds up to ({}, {}) m/s in {} s.",
                sig(velocity[0], 4),
                sig(velocity[1], 4),
                sig(*t_s, 4)
            ),
            HubTranslation::Accelerating { acceleration } => format!(
                "The hub point accelerates at ({}, {}) m/s^2 from rest.",
                sig(acceleration[0], 4),
                sig(acceleration[1], 4)
            ),
            HubTranslation::Table(_) => "The hub point moves as the motion table prescribes.".to_owned(),
        });
    }
    if scenario.motion.gravity != [0.0, 0.0] {
        let g = scenario.motion.gravity;
        lines.push(format!("Gravity ({}, {}) m/s^2.", sig(g[0], 4), sig(g[1], 4)));
    }
    lines
}

/// The undeformed structure as an SVG sketch: the hub, every beam with its name, the point
/// masses, and the hub axes.
fn sketch(structure: &Structure) -> String {
    let nodes = structure.nodes();
    let (mut x0, mut x1, mut y0, mut y1) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for p in nodes {
        (x0, x1, y0, y1) = (x0.min(p[0]), x1.max(p[0]), y0.min(p[1]), y1.max(p[1]));
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-9);
    let pad = 0.12 * span;
    let (w, h) = (x1 - x0 + 2.0 * pad, y1 - y0 + 2.0 * pad);
    let scale = 360.0 / w.max(h);
    // Room on the right for the label of a beam that ends there.
    let (width, height) = (w * scale + 60.0, h * scale);
    let px = |p: [f64; 2]| ((p[0] - x0 + pad) * scale, (y1 + pad - p[1]) * scale);
    let mut svg = format!("<svg class=\"sketch\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.1} {height:.1}\">");
    let (hx, hy) = px([0.0, 0.0]);
    let axis = 0.08 * span * scale;
    let _ = write!(
        svg,
        "<circle cx=\"{hx:.1}\" cy=\"{hy:.1}\" r=\"{:.1}\" class=\"hub\"/><line x1=\"{hx:.1}\" y1=\"{hy:.1}\" x2=\"{:.1}\" y2=\"{hy:.1}\" class=\"axis\"/><text x=\"{:.1}\" y=\"{:.1}\" class=\"small\">a1</text>\
         <line x1=\"{hx:.1}\" y1=\"{hy:.1}\" x2=\"{hx:.1}\" y2=\"{:.1}\" class=\"axis\"/><text x=\"{:.1}\" y=\"{:.1}\" class=\"small\">a2</text>",
        0.03 * span * scale,
        hx + axis,
        hx + axis - 6.0,
        hy + 13.0,
        hy - axis,
        hx + 3.0,
        hy - axis
    );
    for k in 0..structure.beams().len() {
        let list = structure.beam_nodes(k);
        let points: Vec<String> = list.iter().map(|&n| px(nodes[n])).map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
        let _ = write!(svg, "<polyline points=\"{}\" class=\"beam\"/>", points.join(" "));
        for &n in &list[1..] {
            let (x, y) = px(nodes[n]);
            let _ = write!(svg, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"1.6\" class=\"node\"/>");
        }
        let (a, b) = (nodes[list[0]], nodes[*list.last().expect("a beam has nodes")]);
        let (mx, my) = px([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]);
        let _ = write!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" class=\"label\">{}</text>",
            mx + 4.0,
            my - 5.0,
            escape(&structure.beam_names()[k])
        );
    }
    for (_, node) in structure.masses() {
        let (x, y) = px(nodes[node]);
        let _ = write!(svg, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"5\" class=\"mass\"/>");
    }
    svg + "</svg>"
}

/// The table of models: size, cost, status, difference to the reference, warnings.
fn models_table(result: &RunResult, summary: &Value) -> String {
    let reference = result.reference();
    let mut out = String::from("<table><tr><th>model</th><th>DOFs</th><th>integration (s)</th><th>status</th><th>largest beam-end difference to the reference</th><th>warnings</th></tr>\n");
    for r in &result.responses {
        let status = match &r.status {
            Status::Ok => "ok".to_owned(),
            Status::Diverged { t, cause, .. } => format!("diverged at t = {t:.3} s: {cause}"),
        };
        let difference = match reference {
            Some(reference) if reference.model != r.model => {
                let key = format!("{}_vs_{}_relative", r.model.name(), reference.model.name());
                let reach = result.full.structure.length_scale();
                let peak = reference.peak_laterals().into_iter().fold(0.0, f64::max);
                let worst = |key: &str| {
                    summary
                        .get(key)
                        .and_then(Value::as_object)
                        .map(|points| points.values().filter_map(Value::as_f64).fold(0.0, f64::max))
                };
                match (worst(&key), worst(&format!("{}_vs_{}", r.model.name(), reference.model.name()))) {
                    (Some(relative), Some(absolute)) => format!(
                        "{} % of the peak ({} model){}",
                        sig(100.0 * relative, 3),
                        reference.model.name(),
                        flexbeam::format::near_zero_note(absolute, peak, reach).unwrap_or_default()
                    ),
                    _ => "-".to_owned(),
                }
            }
            Some(_) => "the reference".to_owned(),
            None => "-".to_owned(),
        };
        let class = if matches!(r.status, Status::Ok) { "" } else { " class=\"bad\"" };
        let _ = writeln!(
            out,
            "<tr{class}><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            r.model.name(),
            r.dofs,
            sig(r.integration_s, 3),
            escape(&status),
            difference,
            escape(&r.warnings.join("; "))
        );
    }
    out + "</table>\n"
}

/// The `auto` section of `summary.json` as a table of choices and the plan's estimates.
fn plan_html(plan: &Value) -> String {
    let mut out = String::new();
    let met = plan["meets_tolerance"].as_bool().unwrap_or(false);
    let _ = writeln!(
        out,
        "<p>flexbeam chose the <b>{}</b> model for a tolerance of {} of the peak tip deflection: estimated error {}, <span class=\"{}\">{}</span>.</p>",
        escape(plan["model"].as_str().unwrap_or("?")),
        plan["tolerance"].as_f64().map_or("?".to_owned(), |t| sig(t, 3)),
        plan["estimated_error"].as_f64().map_or("not estimated".to_owned(), |e| sig(e, 3)),
        if met { "good" } else { "bad" },
        if met { "tolerance met" } else { "tolerance NOT met" }
    );
    out += "<table><tr><th>choice</th><th>value</th><th>estimate</th><th>reason</th></tr>\n";
    for c in plan["choices"].as_array().into_iter().flatten() {
        let text = |v: &Value| v.as_str().map(str::to_owned).unwrap_or_else(|| v.to_string());
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&text(&c["what"])),
            escape(&text(&c["value"])),
            c["estimate"].as_f64().map_or("-".to_owned(), |e| sig(e, 3)),
            escape(&text(&c["reason"]))
        );
    }
    out + "</table>\n"
}

/// The root bending moment of every beam over time, one colour per beam, one line style per model.
fn moment_plot(scenario: &Scenario, result: &RunResult) -> Figure {
    let mut figure = Figure::new(
        format!("{}: bending moment M at each beam's root", scenario.name),
        "time (s)",
        "root bending moment M (N m)",
    );
    for (m, r) in result.responses.iter().enumerate() {
        for (k, beam) in r.beams.iter().enumerate().take(8) {
            let points =
                r.times.iter().zip(&r.loads).map(|(t, l)| (*t, l[flexbeam::fe::element::PER_BEAM * k])).collect();
            figure
                .series
                .push(Series::new(format!("{beam} ({})", r.model), points, crate::report::model_style(m)).colored(k));
        }
    }
    figure
}

/// Every `stride`-th frame of a shape, flattened to `[dx0, dy0, dx1, ...]`, rounded to 5
/// significant digits of the largest displacement.
fn frames_json(shape: &Shape, stride: usize, unit: f64) -> Value {
    let round = |x: f64| (x / unit).round() * unit;
    Value::Array(
        shape
            .frames
            .iter()
            .step_by(stride)
            .map(|frame| Value::Array(frame.iter().flat_map(|d| [json!(round(d[0])), json!(round(d[1]))]).collect()))
            .collect(),
    )
}

/// A magnification that shows the largest displacement `largest` (m) as about a tenth of the
/// structure's reach from the hub's centre: 1, 2 or 5 times a power of ten, never below 1.
pub fn default_magnification(largest: f64, structure: &Structure) -> f64 {
    let reach = structure.nodes().iter().fold(0.0_f64, |m, p| m.max(p[0].hypot(p[1])));
    if !(largest > 0.0) || largest >= 0.1 * reach {
        return 1.0;
    }
    let wanted = 0.1 * reach / largest;
    let decade = 10f64.powf(wanted.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * decade).filter(|m| *m <= wanted).fold(1.0, f64::max)
}

/// The animation: a canvas drawn by the page's script from the embedded frames.
fn animation(scenario: &Scenario, result: &RunResult) -> String {
    let structure = &result.full.structure;
    let with_shape: Vec<_> = result.responses.iter().filter_map(|r| r.shape.as_ref().map(|s| (r, s))).collect();
    let Some((_, first)) = with_shape.first() else {
        return "<p>No shapes were recorded for this run.</p>".to_owned();
    };
    let stride = frame_stride(first.times.len());
    let largest = with_shape.iter().map(|(_, s)| s.largest()).fold(0.0, f64::max);
    let magnification = default_magnification(largest, structure);
    let unit = if largest > 0.0 { largest * 1e-5 } else { 1.0 };
    let times: Vec<f64> = first.times.iter().step_by(stride).copied().collect();
    // The inertial frame drawn is the hub frame at t = 0 (as the nonlinear model's); a hub body
    // turns as the model that turned it says (the frames are at its samples).
    let theta0 = scenario.motion.spin.angle(0.0);
    let (s0, c0) = theta0.sin_cos();
    let body = result.responses.iter().find(|r| !r.hub.is_empty());
    let frame = |t: f64| match body {
        // [hub_theta, .., hub_x, hub_y] ([`Response::hub`]), already in that frame.
        Some(r) => {
            let h = r.hub[r.times.partition_point(|x| *x < t - 1e-9).min(r.hub.len() - 1)];
            json!([h[0], h[3], h[4]])
        }
        None => {
            let hub = scenario.motion.hub_position(t);
            json!([scenario.motion.spin.angle(t) - theta0, c0 * hub[0] + s0 * hub[1], -s0 * hub[0] + c0 * hub[1]])
        }
    };
    let data = json!({
        "times": times,
        "hub": times.iter().map(|t| frame(*t)).collect::<Vec<_>>(),
        "nodes": structure.nodes(),
        "beams": (0..structure.beams().len()).map(|k| structure.beam_nodes(k)).collect::<Vec<_>>(),
        "masses": structure.masses().map(|(_, n)| n).collect::<Vec<_>>(),
        "models": with_shape.iter().map(|(r, s)| json!({"name": r.model.name(), "frames": frames_json(s, stride, unit)})).collect::<Vec<_>>(),
        "magnification": magnification,
        "duration": scenario.simulation.t_end,
    });
    format!(
        "<div class=\"controls\"><button id=\"play\" type=\"button\">pause</button>\
         <input id=\"slider\" type=\"range\" min=\"0\" max=\"{last}\" value=\"0\" aria-label=\"time\">\
         <span id=\"time\">t = 0.00 s</span> <span id=\"counter\">frame 1 of {count}</span>\
         <label>deflection &times; <input id=\"scale\" type=\"number\" min=\"0\" step=\"any\" value=\"{magnification}\"></label>\
         <label><input type=\"radio\" name=\"frame\" id=\"inertial\" checked> inertial frame (the hub turning)</label>\
         <label><input type=\"radio\" name=\"frame\" id=\"hubframe\"> hub frame</label></div>\n\
         <p class=\"small\">Deflections drawn {drawn} (change it above); the undeformed structure in grey; \
         {count} frames of the {samples} samples; the whole run plays in about 10 s.</p>\n\
         <canvas id=\"anim\" width=\"900\" height=\"520\"></canvas><div id=\"legend\" class=\"small\"></div>\n\
         <script type=\"application/json\" id=\"frames\">{json}</script>\n<script>{SCRIPT}</script>",
        json = data.to_string().replace("</", "<\\/"),
        drawn = if magnification == 1.0 { "at their true size".to_owned() } else { format!("{magnification} times their size") },
        last = times.len() - 1,
        count = times.len(),
        samples = first.times.len(),
    )
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1060px;margin:1.5em auto;padding:0 1em;color:#1d232a;line-height:1.45}\
h1{margin-bottom:.2em}h2{border-bottom:1px solid #d0d7de;padding-bottom:.2em;margin-top:1.6em}.lead{font-size:1.1em;color:#444}\
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}th,td{border:1px solid #d0d7de;padding:.3em .6em;text-align:left;vertical-align:top}th{background:#f3f5f7}\
tr.bad td{background:#fdecea}.note{color:#8a5a00;font-style:italic}.bad{color:#b3261e;font-weight:600}.good{color:#1a7f37;font-weight:600}\
.row{display:flex;gap:2em;align-items:flex-start;flex-wrap:wrap}.row ul{flex:1;min-width:320px}\
.sketch{border:1px solid #d0d7de;background:#fafbfc}.sketch .beam{fill:none;stroke:#1f5fa8;stroke-width:3}.sketch .node{fill:#1f5fa8}\
.sketch .hub{fill:#888}.sketch .axis{stroke:#999;stroke-width:1}.sketch .mass{fill:#c0392b}.sketch .label{font-size:12px;fill:#1d232a}.sketch text.small{font-size:10px;fill:#777}\
.small{font-size:.85em;color:#555}.figure svg{max-width:100%;height:auto}canvas{border:1px solid #d0d7de;max-width:100%;background:#fff}\
.controls{display:flex;gap:1em;align-items:center;flex-wrap:wrap;margin:.4em 0}#slider{flex:1;min-width:200px}#scale{width:6em}\
.errors{color:#b3261e;font-weight:600}.errors:empty{display:none}footer{margin-top:2em;font-size:.8em;color:#666}code{background:#f3f5f7;padding:0 .2em}";

/// The animation's script: draws frame k of every model into the canvas, in the inertial frame
/// (turned by the hub angle and moved with the hub point) or the hub frame; plays by a timer so
/// that headless browsers with virtual time advance it too.
const SCRIPT: &str = r#"
(function () {
  window.addEventListener('error', function (e) { document.getElementById('errors').textContent += 'script error: ' + e.message + ' '; });
  var data = JSON.parse(document.getElementById('frames').textContent);
  var canvas = document.getElementById('anim'), ctx = canvas.getContext('2d');
  var slider = document.getElementById('slider'), timeText = document.getElementById('time');
  var counter = document.getElementById('counter'), scaleInput = document.getElementById('scale');
  var playButton = document.getElementById('play'), inertial = document.getElementById('inertial');
  var colors = ['#1f5fa8', '#d1495b', '#2e8b57', '#8e44ad'];
  var n = data.times.length, k = 0, playing = true;
  var legend = data.models.map(function (m, i) { return '<span style="color:' + colors[i % 4] + '">&#9644; ' + m.name + '</span>'; });
  document.getElementById('legend').innerHTML = legend.join(' &nbsp; ') + ' &nbsp; <span style="color:#bbb">&#9644; undeformed</span>';
  function place(p, d, f, mag, turn) {
    var x = p[0] + mag * d[0], y = p[1] + mag * d[1];
    if (!turn) return [x, y];
    var h = data.hub[f], c = Math.cos(h[0]), s = Math.sin(h[0]);
    return [h[1] + c * x - s * y, h[2] + s * x + c * y];
  }
  function displacement(m, f, node) { var a = data.models[m].frames[f]; return [a[2 * node], a[2 * node + 1]]; }
  var bounds = null;
  function computeBounds(mag, turn) {
    var b = [Infinity, -Infinity, Infinity, -Infinity];
    for (var f = 0; f < n; f++) {
      for (var m = 0; m < data.models.length; m++) {
        for (var i = 0; i < data.nodes.length; i++) {
          var q = place(data.nodes[i], displacement(m, f, i), f, mag, turn);
          b = [Math.min(b[0], q[0]), Math.max(b[1], q[0]), Math.min(b[2], q[1]), Math.max(b[3], q[1])];
        }
      }
      var h = data.hub[f];
      if (turn) b = [Math.min(b[0], h[1]), Math.max(b[1], h[1]), Math.min(b[2], h[2]), Math.max(b[3], h[2])];
      else b = [Math.min(b[0], 0), Math.max(b[1], 0), Math.min(b[2], 0), Math.max(b[3], 0)];
    }
    return b;
  }
  function draw() {
    var mag = parseFloat(scaleInput.value); if (!(mag >= 0)) mag = 0;
    var turn = inertial.checked;
    if (!bounds || bounds.mag !== mag || bounds.turn !== turn) { bounds = { box: computeBounds(mag, turn), mag: mag, turn: turn }; }
    var b = bounds.box, w = canvas.width, hgt = canvas.height, pad = 30;
    var s = Math.min((w - 2 * pad) / Math.max(b[1] - b[0], 1e-9), (hgt - 2 * pad) / Math.max(b[3] - b[2], 1e-9));
    var ox = (w - s * (b[1] - b[0])) / 2, oy = (hgt - s * (b[3] - b[2])) / 2;
    function px(q) { return [ox + s * (q[0] - b[0]), hgt - oy - s * (q[1] - b[2])]; }
    ctx.clearRect(0, 0, w, hgt);
    var h = data.hub[k], hub = px(turn ? [h[1], h[2]] : [0, 0]);
    ctx.fillStyle = '#888'; ctx.beginPath(); ctx.arc(hub[0], hub[1], 7, 0, 2 * Math.PI); ctx.fill();
    var a = turn ? h[0] : 0; ctx.strokeStyle = '#fff'; ctx.lineWidth = 2; ctx.beginPath(); ctx.moveTo(hub[0], hub[1]);
    ctx.lineTo(hub[0] + 7 * Math.cos(a), hub[1] - 7 * Math.sin(a)); ctx.stroke();
    var zero = [0, 0];
    function beams(dis, color, width) {
      ctx.strokeStyle = color; ctx.lineWidth = width;
      data.beams.forEach(function (list) {
        ctx.beginPath();
        list.forEach(function (node, j) { var q = px(place(data.nodes[node], dis(node), k, mag, turn)); if (j === 0) ctx.moveTo(q[0], q[1]); else ctx.lineTo(q[0], q[1]); });
        ctx.stroke();
      });
    }
    beams(function () { return zero; }, '#ccc', 2);
    data.models.forEach(function (m, i) {
      beams(function (node) { return displacement(i, k, node); }, colors[i % 4], 2.5);
      ctx.fillStyle = colors[i % 4];
      data.masses.forEach(function (node) { var q = px(place(data.nodes[node], displacement(i, k, node), k, mag, turn)); ctx.beginPath(); ctx.arc(q[0], q[1], 5, 0, 2 * Math.PI); ctx.fill(); });
    });
    slider.value = k;
    timeText.textContent = 't = ' + data.times[k].toFixed(2) + ' s';
    counter.textContent = 'frame ' + (k + 1) + ' of ' + n;
    canvas.setAttribute('data-frame', String(k));
  }
  var tick = Math.max(20, 10000 / n);
  setInterval(function () { if (playing && n > 1) { k = (k + 1) % n; draw(); } }, tick);
  playButton.addEventListener('click', function () { playing = !playing; playButton.textContent = playing ? 'pause' : 'play'; });
  slider.addEventListener('input', function () { k = parseInt(slider.value, 10); draw(); });
  scaleInput.addEventListener('input', draw);
  inertial.addEventListener('change', draw);
  document.getElementById('hubframe').addEventListener('change', draw);
  draw();
})();
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use flexbeam::model::structure::Beam;
    use flexbeam::model::structure::Material;

    /// On a 10 m cantilever (reach 10 m), the largest displacement is drawn at about a tenth of
    /// the reach: the wanted factor 1 m / largest, rounded down to 1, 2 or 5 times a power of ten.
    #[test]
    fn magnification_draws_the_largest_displacement_at_about_a_tenth_of_the_reach() {
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.3, elements: 4, material: Material::PAPER }]);
        for (largest, magnification) in
            [(0.0032, 200.0), (0.04, 20.0), (0.5, 2.0), (0.0007, 1000.0), (2.0, 1.0), (0.0, 1.0)]
        {
            assert_eq!(default_magnification(largest, &s), magnification, "largest {largest} m");
        }
    }
}
