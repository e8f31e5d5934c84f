//! The geometrically nonlinear (corotational) model against the independent Exudyn references
//! and against closed-form small-amplitude vibration.

use flexbeam::model::scenario::ModelKind::Nonlinear;

use crate::common::*;

/// Mesh and step of these checks: 40 elements per 10 m (4 on the 1 m beam), dt = 1e-3 s.
const STRAIGHT: &[BeamSpec] = &[(10.0, 0.0, 40)];
const RIGHT_ANGLE: &[BeamSpec] = &[(10.0, 0.0, 40), (1.0, -90.0, 4)];

struct Agreement {
    /// Largest difference over the history, relative to the reference peak.
    history: f64,
    /// Difference of the extreme values, and of the means over 25-30 s, relative to the peak.
    peak: f64,
    late_mean: f64,
}

fn agreement(ours: &[f64], reference: &[f64]) -> Agreement {
    let peak_of = |x: &[f64]| x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let extreme = |x: &[f64]| *x.iter().max_by(|a, b| a.abs().total_cmp(&b.abs())).unwrap();
    let mean = |x: &[f64]| x[2500..3001].iter().sum::<f64>() / 501.0;
    let p = peak_of(reference);
    Agreement {
        history: max_abs_diff(ours.iter().copied(), reference) / p,
        peak: (extreme(ours) - extreme(reference)).abs() / p,
        late_mean: (mean(ours) - mean(reference)).abs() / p,
    }
}

/// Agreement measured today for one column: (history, peak, late mean), relative to the peak.
type Measured = (f64, f64, f64);

/// Runs the nonlinear model and checks each column against the reference within twice what was
/// measured (at least 2e-5 of the peak for the late mean, the reference's own rounding): a change
/// that triples an error fails. Returns the history errors.
fn check(beams: &[BeamSpec], omega: f64, file: &str, columns: &[(usize, &str, Measured)]) -> Vec<f64> {
    let result = run_scenario(&spin_up_toml(beams, omega, "models = [\"nonlinear\"]"));
    let r = response(&result, Nonlinear);
    assert_eq!(r.rows.len(), 3001);
    let reference = reference(file);
    let mut errors = vec![];
    for (column, name, (history, peak, late_mean)) in columns {
        let ours: Vec<f64> = r.rows.iter().map(|row| row[*column]).collect();
        let a = agreement(&ours, &reference[*name]);
        assert!(
            a.history < 2.0 * history && a.peak < 2.0 * peak && a.late_mean < (2.0 * late_mean).max(2e-5),
            "{file} {name}: {:.5} / {:.5} / {:.5} % of the peak, measured {:.5} / {:.5} / {:.5} %",
            100.0 * a.history,
            100.0 * a.peak,
            100.0 * a.late_mean,
            100.0 * history,
            100.0 * peak,
            100.0 * late_mean
        );
        errors.push(a.history);
    }
    errors
}

/// Every reference, at 40 elements per 10 m and dt = 1e-3; README quotes the range of the 6 rad/s
/// spin-ups. At 10 rad/s the model's own step error is 2e-6 of the peak (against dt = 2.5e-4);
/// the 6e-5 left is between the two converged solutions: that reference's shear (GA = EA) and its
/// own step (Exudyn integrates the inertial coordinates, whose error of the spin goes as
/// (omega dt)^2; the same model, so stepped, was 3.9e-5 off at dt 1e-3 and is 2.3e-6 at 2.5e-4).
#[test]
fn the_nonlinear_model_follows_every_reference() {
    let mut six = check(
        STRAIGHT,
        6.0,
        "spinup_10m_omega6.csv",
        &[(0, "tip_v", (8.97e-6, 1.72e-6, 1.5e-7)), (1, "tip_u", (1.27e-5, 5.75e-6, 4.3e-8))],
    );
    check(
        STRAIGHT,
        10.0,
        "spinup_10m_omega10.csv",
        &[(0, "tip_v", (5.91e-5, 2.90e-5, 1.7e-6)), (1, "tip_u", (7.43e-5, 4.35e-5, 1.0e-7))],
    );
    six.extend(check(
        RIGHT_ANGLE,
        6.0,
        "right_angle_10_1_omega6.csv",
        &[
            (0, "joint_v", (8.61e-6, 5.99e-6, 3.1e-6)),
            (1, "joint_u", (1.62e-5, 1.59e-5, 2.7e-6)),
            (2, "tip_wb", (1.94e-5, 1.02e-5, 3.0e-6)),
            (3, "tip_sb", (8.67e-6, 6.26e-6, 3.1e-6)),
        ],
    ));
    let (low, high) = six.iter().fold((f64::INFINITY, 0.0_f64), |(l, h), e| (l.min(*e), h.max(*e)));
    docs_say(&format!("the nonlinear one to {:.4}-{:.4} %", 100.0 * low, 100.0 * high));
}

/// A small transverse kick of the hub (0.01 m/s in 0.5 s, no spin) leaves the cantilever in
/// free vibration dominated by its first mode; the period between upward zero crossings of the
/// tip deflection (about its mean) gives the first frequency, 3.7977 rad/s in closed form.
#[test]
fn small_amplitude_free_vibration_has_the_cantilever_frequency() {
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n\n[motion]\nprofile = \"none\"\n\
                [motion.hub]\nvelocity = [0.0, 0.01]\nt_s = 0.5\n\n[simulation]\nmodels = [\"nonlinear\"]\n\
                t_end = 20.0\ndt = 1e-3\n\n[output]\nsample_dt = 0.001\n";
    let result = run_scenario(text);
    let r = response(&result, Nonlinear);
    let samples: Vec<(f64, f64)> = r.times.iter().copied().zip(r.lateral(0)).filter(|(t, _)| *t >= 1.0).collect();
    let mean = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    let crossings: Vec<f64> = samples
        .windows(2)
        .filter(|w| w[0].1 < mean && w[1].1 >= mean)
        .map(|w| w[0].0 + (mean - w[0].1) * (w[1].0 - w[0].0) / (w[1].1 - w[0].1))
        .collect();
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let omega = 2.0 * std::f64::consts::PI / period;
    let exact = cantilever_frequency(0);
    // Measured 4e-5 relative; the lumped-rotation mass converges as h^2 and the crossings are
    // interpolated at 1 ms, so 5e-4 is the bound.
    assert!((omega - exact).abs() < 5e-4 * exact, "{omega} rad/s vs {exact} rad/s");
    assert!(samples.iter().all(|s| s.1.abs() < 0.01), "small amplitude (below 1 cm)");
}

/// Damped by stiffness alone (`beta = 4e-3`, no alpha), the same kicked cantilever rings down
/// in its first mode with Rayleigh's ratio `zeta_1 = beta w_1 / 2` (7.6e-3), measured from the
/// logarithmic decrement of the tip's peaks: at a few millimetres the corotated deformation rates
/// are the linear ones, and the second mode (`zeta_2` = 4.8e-2) has died out by the third peak.
#[test]
fn a_stiffness_damped_free_decay_has_the_rayleigh_ratio() {
    let beta = 4e-3;
    let text = format!(
        "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n\n[motion]\nprofile = \"none\"\n\
         [motion.hub]\nvelocity = [0.0, 0.01]\nt_s = 0.5\n\n[damping]\nbeta = {beta:e}\n\n[simulation]\n\
         models = [\"nonlinear\"]\nt_end = 20.0\ndt = 1e-3\n\n[output]\nsample_dt = 0.001\n"
    );
    let result = run_scenario(&text);
    let r = response(&result, Nonlinear);
    let decay: Vec<f64> = r.times.iter().zip(r.lateral(0)).filter(|(t, _)| **t >= 1.0).map(|(_, v)| v).collect();
    let measured = decrement_ratio(&decay);
    let expected = beta * cantilever_frequency(0) / 2.0;
    // Measured 1.7e-5 relative: the trapezoidal rule's O((w dt)^2) (1.4e-5) and the model's
    // first frequency (4e-5 from the closed form, above) bound it well below 2e-4.
    assert!(
        (measured - expected).abs() < 2e-4 * expected,
        "zeta {measured} from the decay, {expected} from Rayleigh's formula"
    );
}

/// The elastica of a cantilever under a dead tip load P, by shooting: `theta'' = -alpha cos theta`
/// along s in [0, 1] (the arc length over L, theta the slope), `theta(0) = 0`, `theta'(1) = 0`,
/// `alpha = P L^2 / EI`; the slope at the clamp is bisected, the rest integrated by RK4 in 4 000
/// steps (1e-12 off). Returns the tip's deflection and shortening over L.
fn elastica(alpha: f64) -> (f64, f64) {
    // (theta, theta', x, y) at s = 1 from theta'(0) = k0.
    let shoot = |k0: f64| {
        let rate = |y: [f64; 4]| [y[1], -alpha * y[0].cos(), y[0].cos(), y[0].sin()];
        let h = 1.0 / 4000.0;
        let along = |y: [f64; 4], d: [f64; 4], f: f64| std::array::from_fn::<f64, 4, _>(|i| y[i] + f * h * d[i]);
        let mut y = [0.0, k0, 0.0, 0.0];
        for _ in 0..4000 {
            let k1 = rate(y);
            let k2 = rate(along(y, k1, 0.5));
            let k3 = rate(along(y, k2, 0.5));
            let k4 = rate(along(y, k3, 1.0));
            y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        y
    };
    // The moment at the clamp is P x_tip <= P L: theta'(0) lies in [0, alpha].
    let (mut low, mut high) = (0.0, alpha);
    for _ in 0..60 {
        let mid = 0.5 * (low + high);
        if shoot(mid)[1] > 0.0 {
            high = mid
        } else {
            low = mid
        }
    }
    let tip = shoot(0.5 * (low + high));
    (tip[3], 1.0 - tip[2])
}

/// A heavy point mass at the tip of a nearly massless cantilever under gravity, from the static
/// start, hangs in the elastica: at `P L^2 / EI = 10` the tip drops by 0.81 L and comes in by
/// 0.55 L (its slope is 79 deg). Newton's iteration from the straight beam does not converge
/// under the whole load, so the static start takes it in increments: 4 with 20 elements, 16 with
/// 10 (both measured). The beam is made stiff in tension (EA L^2 / EI = 2e7) so that the
/// inextensible elastica applies.
#[test]
fn a_heavy_tip_mass_hangs_in_the_elastica() {
    // The shooting against Mattiasson's elliptic-integral table (Int. J. Numer. Meth. Eng. 17,
    // 1981, 145-153: tip load, w/L and u/L to five digits).
    for (alpha, w, u) in [(1.0, 0.30172, 0.05643), (10.0, 0.81061, 0.55500)] {
        let (dw, du) = elastica(alpha);
        assert!((dw - w).abs() < 6e-6 && (du - u).abs() < 6e-6, "elastica at {alpha}: ({dw}, {du}), table ({w}, {u})");
    }
    let alpha = 10.0;
    let (w, u) = elastica(alpha);
    // The scenario keeps the default material's E and I.
    let ei = flexbeam::model::structure::Material::PAPER.ei();
    // Measured: 1.5e-5 (10 elements), 7.9e-7 (20, of which 5e-7 is the axial strain P / EA the
    // elastica leaves out).
    for (elements, allowed) in [(10, 3e-5), (20, 2e-6)] {
        let text = format!(
            "[material]\nmass_per_length = 1.0e-6\narea = 4.0\n[[beam]]\nlength = 1.0\nangle_deg = 0.0\nelements = \
            {elements}\n\
             [[mass]]\nat = \"beam1\"\nmass = {:?}\n[motion]\nprofile = \"none\"\n[environment]\ngravity = [0.0, \
                 -9.81]\n\
             [initial]\nstate = \"static\"\n[simulation]\nt_end = 1.0e-3\ndt = 1.0e-3\nmodels = [\"nonlinear\"]\n",
            alpha * ei / 9.81
        );
        let result = run_scenario(&text);
        let start = &response(&result, Nonlinear).rows[0];
        let (dw, du) = ((start[0] + w) / w, (start[1] + u) / u);
        assert!(
            dw.abs() < allowed && du.abs() < allowed,
            "{elements} elements: tip at ({}, {}) L, elastica (-{w}, -{u}) L",
            start[0],
            start[1]
        );
    }
}

/// Lateral deflection of the first beam end over the run.
fn tip(result: &flexbeam::analysis::simulation::RunResult) -> Vec<f64> {
    response(result, Nonlinear).lateral(0).collect()
}

/// The generalized-alpha scheme against the independent reference at 10 rad/s, at the mesh and
/// step of the checks above: numerical damping of the unresolved modes leaves the response the
/// same.
#[test]
fn generalized_alpha_follows_the_reference() {
    let result = run_scenario(&spin_up_toml(STRAIGHT, 10.0, "models = [\"nonlinear\"]\nrho_infinity = 0.8"));
    let a = agreement(&tip(&result), &reference("spinup_10m_omega10.csv")["tip_v"]);
    // Measured 0.052 % / 0.026 % / 0.0015 % of the peak, as the trapezoidal rule's 0.051 % /
    // 0.025 % / 0.0014 %; bounds twice that.
    assert!(
        a.history < 1.03e-3 && a.peak < 5.1e-4 && a.late_mean < 3e-5,
        "{:.5} / {:.5} / {:.5}",
        a.history,
        a.peak,
        a.late_mean
    );
}

/// Second order: halving the step divides the error (against the same scheme at a tenth of the
/// coarse step) by about four (measured 4.13), and so it does with a heavy Rayleigh damping
/// (zeta_1 = 0.27) while the hub also translates (measured 4.13): the mass-proportional part
/// acts on the velocity relative to the hub frame at the blend's time, `t_{n+1} - alpha_f dt`
/// (the frame at `t_{n+1} + alpha_f dt`, planted, is a first-order error: ratio 2.2).
#[test]
fn generalized_alpha_is_second_order() {
    let spin_up = spin_up_toml(&[(10.0, 0.0, 10)], 6.0, "models = [\"nonlinear\"]\nrho_infinity = 0.8\nt_end = 10.0\n");
    let damped = spin_up.replace(
        "t_s = 15.0\n",
        "t_s = 15.0\n[motion.hub]\nvelocity = [3.0, -2.0]\nt_s = 5.0\n[damping]\nalpha = 2.0\nbeta = 1.0e-3\n",
    );
    for scene in [spin_up, damped] {
        let run_at = |dt: f64| tip(&run_scenario(&format!("{scene}dt = {dt:e}\n")));
        // Steps that divide the 0.01 s output interval, so that the samples line up.
        let fine = run_at(5e-4);
        let errors: Vec<f64> = [5e-3, 2.5e-3].iter().map(|dt| max_abs_diff(run_at(*dt).into_iter(), &fine)).collect();
        let ratio = errors[0] / errors[1];
        assert!((3.3..=4.7).contains(&ratio), "halving dt divided the error by {ratio} ({errors:?})");
    }
}

/// At 20 rad/s (5.3 times the first frequency) the default scheme (generalized-alpha, rho_inf =
/// 0.9) carries the spin at coarse steps: its coordinates relative to the hub and the frame's
/// Coriolis term in its matrix, Newton takes 2.0 and 2.6 iterations a step at dt = 5e-3 and 1e-2
/// (stepped in the inertial frame it failed at 5e-3). Against dt = 1e-3, measured 1.05e-4 and
/// 4.35e-4 of the peak: second order in the step.
#[test]
fn generalized_alpha_carries_a_fast_spin_at_coarse_steps() {
    let toml = |dt: &str| spin_up_toml(&[(10.0, 0.0, 20)], 20.0, &format!("models = [\"nonlinear\"]\ndt = {dt}\n"));
    let fine = tip(&run_scenario(&toml("1e-3")));
    let peak = fine.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let errors = ["5e-3", "1e-2"].map(|dt| {
        let result = run_scenario(&toml(dt));
        let r = response(&result, Nonlinear);
        assert_eq!(r.status, flexbeam::analysis::simulation::Status::Ok, "dt = {dt}");
        assert!(r.stats.newton_iterations < 3 * r.stats.steps, "dt = {dt}: {:?}", r.stats);
        max_abs_diff(tip(&result).into_iter(), &fine) / peak
    });
    let ratio = errors[1] / errors[0];
    assert!(errors[0] < 2.0 * 1.05e-4 && (3.3..4.7).contains(&ratio), "{errors:?} of the peak");
}

/// Largest |nonlinear - full| of every `_v` and `_u` column, relative to the full model's peak of
/// that column, and the full model's largest |v|.
fn nonlinear_against_linear(text: &str) -> (Vec<f64>, f64) {
    let result = run_scenario(text);
    let (full, nonlinear) =
        (response(&result, flexbeam::model::scenario::ModelKind::Full), response(&result, Nonlinear));
    let columns = full.rows[0].len();
    let relative = (0..columns)
        .map(|c| {
            let peak = full.rows.iter().fold(0.0_f64, |m, r| m.max(r[c].abs()));
            full.rows.iter().zip(&nonlinear.rows).fold(0.0_f64, |m, (a, b)| m.max((a[c] - b[c]).abs())) / peak
        })
        .collect();
    (relative, peak(full, 0))
}

/// Under a hub translation the nonlinear model (inertial frame, root driven by the hub) and the
/// linear one (hub frame, translation as inertia loads) must agree at small amplitude, in sign
/// and in size: a transverse kick of the hub without spin, and a translation along both axes
/// during a spin-up, where the hub-frame load is the inertial acceleration rotated by minus the
/// hub angle.
#[test]
fn hub_translation_agrees_with_the_linear_model_at_small_amplitude() {
    let kick = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n\n[motion]\nprofile = \"none\"\n\
                [motion.hub]\nvelocity = [0.0, 0.01]\nt_s = 0.5\n\n[simulation]\nmodels = [\"full\", \"nonlinear\"]\n\
                t_end = 10.0\ndt = 1e-3\n";
    let (relative, peak) = nonlinear_against_linear(kick);
    // The tip swings by 3.9 mm and then vibrates freely for 9.5 s; the models differ by 0.74 % of
    // the peak (measured; 0.18 % at 40 elements: the phase drift of the nonlinear model's
    // second-order inertia over 15 periods). A reversed translation would differ by 200 %.
    assert!(peak > 3.5e-3 && peak < 4.3e-3, "tip peak {peak} m");
    assert!(relative[0] < 1.5e-2, "kick: nonlinear vs full {:.4} % of the peak", 100.0 * relative[0]);

    let moving = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n\n[motion]\nprofile = \
        \"spin-up\"\nomega_s = 1.0\nt_s = 15.0\n\
                  [motion.hub]\nvelocity = [0.3, 0.2]\nt_s = 5.0\n\n[simulation]\nmodels = [\"full\", \"nonlinear\"]\n\
                  t_end = 20.0\ndt = 1e-3\n";
    let (relative, peak) = nonlinear_against_linear(moving);
    // Tip peak 0.104 m; measured 0.043 % (v) and 0.036 % (u) of the peaks, bounds twice that.
    assert!(peak > 0.1 && peak < 0.11, "tip peak {peak} m");
    assert!(
        relative[0] < 9e-4 && relative[1] < 7.5e-4,
        "spin and translation: nonlinear vs full {:.4} % (v), {:.4} % (u) of the peaks",
        100.0 * relative[0],
        100.0 * relative[1]
    );
}

/// The nonlinear model converges as the linear ones do (h^4): its beams carry the inertia of the
/// element's own cubic field and a shallow-arch local strain. Against its own 80-element
/// solution, on the paper's spin-up the 20-element model is within 0.05 % of the peak (measured
/// 4.2e-7) and on an abrupt spin-up to 3 rad/s in 2 s, where the tip swings by 3.7 m, within
/// 0.3 % (the targets; measured 4.7e-6); the observed order is 3.9 on both.
#[test]
fn the_nonlinear_model_converges_at_fourth_order() {
    for (omega, t_s, t_end, at_20, measured) in [(6.0, 15.0, 30.0, 5e-4, 4.2e-7), (3.0, 2.0, 10.0, 3e-3, 4.7e-6)] {
        let text = |n: usize| {
            spin_up_toml(&[(10.0, 0.0, n)], omega, &format!("t_end = {t_end:?}\nmodels = [\"nonlinear\"]"))
                .replace("t_s = 15.0", &format!("t_s = {t_s:?}"))
        };
        let runs: Vec<Vec<f64>> = [10, 20, 40, 80]
            .iter()
            .map(|&n| response(&run_scenario(&text(n)), Nonlinear).lateral(0).collect())
            .collect();
        let converged = &runs[3];
        let p = converged.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let errors: Vec<f64> = runs[..3].iter().map(|r| max_abs_diff(r.iter().copied(), converged) / p).collect();
        assert!(errors[1] < at_20, "20 elements: {:.2e} of the peak", errors[1]);
        assert!(errors[1] < 2.0 * measured, "20 elements: {:.2e}, measured {measured:e}", errors[1]);
        // (e10 - e80) / (e20 - e80) ~ 2^order with e80 taken as the truth: at least 3.5.
        let order = (errors[0] / errors[1]).log2();
        assert!(order > 3.5, "observed order {order:.2} ({errors:?})");
    }
}

/// The inertia the nonlinear model's beams carried before the cubic field, kept as
/// `Inertia::Linear` for comparison (the consistent mass of linearly interpolated translations,
/// no rotary inertia of the beams, as the Exudyn references' element), converges as h^2, and 6
/// elements of the cubic field are closer than 40 of it (docs/design.md). The first 10 s of the
/// paper's 6 rad/s spin-up, tip deflection against the Exudyn reference (itself within 8e-6 of
/// the peak). Measured, of the peak: 1.29e-3, 3.25e-4 and 8.53e-5 at 10, 20 and 40 linear
/// elements (orders 1.99 and 1.93), 1.02e-4 at 5 cubic ones and 5.40e-5 at 6.
#[test]
fn the_linear_inertia_converges_at_second_order_and_six_cubic_elements_beat_forty_of_it() {
    use std::ops::ControlFlow;

    use flexbeam::fe::nonlinear::{Inertia, NonlinearModel};
    use flexbeam::model::motion::{HubMotion, Spin};
    use flexbeam::model::structure::Material;
    use flexbeam::model::structure::{Beam, Structure};
    use flexbeam::time::nonlinear::integrate;
    use flexbeam::time::scheme::TimeGrid;
    use flexbeam::time::scheme::TimeScheme;
    let reference = &reference("spinup_10m_omega6.csv")["tip_v"][..1001];
    let peak = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let error = |elements: usize, inertia: Inertia| {
        let model = NonlinearModel::new(&Structure::chain(&[Beam {
            length: 10.0,
            angle: 0.0,
            elements,
            material: Material::PAPER,
        }]))
        .with_inertia(inertia);
        let motion = HubMotion::new(Spin::SpinUp { omega_s: 6.0, t_s: 15.0 }, None);
        let grid = TimeGrid { dt: 1e-3, steps: 10_000, sample_every: 10 };
        let (mut tip, mut out) = (Vec::new(), [0.0; 2]);
        let integration =
            integrate(&model, &motion, grid, TimeScheme::AVERAGE_ACCELERATION, &vec![0.0; model.dofs()], |sample| {
                model.recover(sample.q, &flexbeam::fe::nonlinear::HubInstant::prescribed(&motion, sample.t), &mut out);
                tip.push(out[0]);
                ControlFlow::Continue(())
            });
        assert!(integration.is_ok(), "{elements} elements, {inertia:?}: {integration:?}");
        max_abs_diff(tip.into_iter(), reference) / peak
    };
    let linear = [10, 20, 40].map(|n| error(n, Inertia::Linear));
    let cubic = error(6, Inertia::Cubic);
    let orders = [(linear[0] / linear[1]).log2(), (linear[1] / linear[2]).log2()];
    assert!(
        orders.iter().all(|o| (1.8..2.3).contains(o)) && linear[2] < 2.0 * 8.53e-5,
        "linear inertia: observed orders {orders:?} ({linear:?} of the peak)"
    );
    assert!(cubic < linear[2], "6 cubic elements {cubic:.2e}, 40 linear {:.2e} of the peak", linear[2]);
}

/// `compare elements` and `compare dt` on a file that runs the nonlinear model alone measure that
/// model: on the paper's 10 m spin-up (first 10 s) its observed order is about 4 in the mesh
/// (measured 3.31 and 3.92 from 2 to 8 elements against 16) and 2 in the step (2.07 and 2.32
/// from 5e-3 to 1.25e-3 s against 6.25e-4), as the element's cubic field and the second-order
/// scheme give.
#[test]
fn convergence_studies_measure_the_nonlinear_model_when_it_runs_alone() {
    let dir = tempfile::tempdir().unwrap();
    let text = crate::common::spin_up_toml(&[(10.0, 0.0, 8)], 6.0, "models = [\"nonlinear\"]\nt_end = 10.0\ndt = 1e-3")
        .replace("name = \"test\"", "name = \"nl\"");
    let file = dir.path().join("nl.toml");
    std::fs::write(&file, text).unwrap();
    let study = |args: &[&str], csv: &str, column: &str| -> Vec<(f64, f64)> {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_flexbeam"))
            .args(args)
            .args([file.to_str().unwrap(), "--out", dir.path().to_str().unwrap(), "-q"])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let mut reader = csv::Reader::from_path(dir.path().join("nl").join(csv)).unwrap();
        let headers = reader.headers().unwrap().clone();
        let at = |name: &str| headers.iter().position(|h| h == name).unwrap();
        reader
            .records()
            .map(|r| r.unwrap())
            .filter(|r| !r[at("observed_order")].is_empty())
            .map(|r| (r[at(column)].parse().unwrap(), r[at("observed_order")].parse().unwrap()))
            .collect()
    };
    let mesh = study(&["compare", "elements", "--elements", "2,4,8,16"], "elements.csv", "elements_beam1");
    assert_eq!(mesh.len(), 2, "{mesh:?}");
    assert!(mesh.iter().all(|(_, order)| (3.1..4.6).contains(order)), "h^4: {mesh:?}");
    let step = study(&["compare", "dt", "--dt", "0.005,0.0025,0.00125,0.000625"], "dt.csv", "dt_s");
    assert!(step.iter().all(|(_, order)| (1.8..2.6).contains(order)), "dt^2: {step:?}");
    let md = std::fs::read_to_string(dir.path().join("nl/elements.md")).unwrap();
    assert!(md.contains("convergence of the nonlinear model's lateral deflection"), "{md}");
}

/// The default scheme carries a zig-zag of three beams (6 m, 3 m at 90 deg, 2 m at 0 deg,
/// 12/6/4 elements, the spin-up to 6 rad/s in 15 s) through its 30 s at dt 1e-3 and at half that,
/// and the two agree to their step error (measured 6.0e-6 of the peak; second order, the finer
/// step's error a third of it). The undamped trapezoidal rule, the default before, failed there at
/// 29.55 s at dt 1e-3 and sooner, at 28.26 s, at 5e-4: it is not energy-stable for the nonlinear
/// equations.
#[test]
fn the_default_scheme_carries_the_zig_zag_at_every_step() {
    let zig_zag = |dt: &str| {
        spin_up_toml(
            &[(6.0, 0.0, 12), (3.0, 90.0, 6), (2.0, 0.0, 4)],
            6.0,
            &format!("models = [\"nonlinear\"]\ndt = {dt}"),
        )
    };
    let runs: Vec<_> = ["1e-3", "5e-4"].iter().map(|dt| run_scenario(&zig_zag(dt))).collect();
    assert_eq!(scenario(&zig_zag("1e-3")).simulation.rho_infinity, Some(flexbeam::model::defaults::RHO_INFINITY));
    for r in &runs {
        assert_eq!(
            response(r, Nonlinear).status,
            flexbeam::analysis::simulation::Status::Ok,
            "{:?}",
            response(r, Nonlinear).status
        );
    }
    let (coarse, fine) = (response(&runs[0], Nonlinear), response(&runs[1], Nonlinear));
    for k in 0..3 {
        let fine_v: Vec<f64> = fine.lateral(k).collect();
        let peak = fine_v.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let d = max_abs_diff(coarse.lateral(k), &fine_v) / peak;
        assert!(d < 2e-5, "beam {} end: dt 1e-3 and 5e-4 differ by {d:e} of the peak", k + 1);
    }
}

/// `simulation.step_tolerance`: the nonlinear model's step adapts so that the error it adds to
/// the displacements over the run stays below the tolerance. The 10 m spin-up at 5 elements, with
/// steps of at most 1e-2 s, against the same mesh at dt = 1e-4 (whose own step error is 7e-9 m):
/// measured 5.6e-6 and 6.7e-7 m at tolerances of 1e-5 and 1e-6 m, the steps' estimates adding up
/// to 2.9e-6 and 3.2e-7 m; a tenth of the tolerance took 3.0 times the steps (the error goes as
/// dt^2). Every sample falls on the output grid.
#[test]
fn an_adaptive_step_keeps_within_its_tolerance() {
    let toml =
        |simulation: &str| spin_up_toml(&[(10.0, 0.0, 5)], 6.0, &format!("models = [\"nonlinear\"]\n{simulation}\n"));
    let fine = tip(&run_scenario(&toml("dt = 1e-4")));
    let mut steps = vec![];
    for tolerance in [1e-5, 1e-6] {
        let result = run_scenario(&toml(&format!("dt = 1e-2\nstep_tolerance = {tolerance:e}")));
        let r = response(&result, Nonlinear);
        assert_eq!(r.status, flexbeam::analysis::simulation::Status::Ok);
        assert!(
            r.times.len() == 3001 && r.times.iter().enumerate().all(|(k, t)| (t - k as f64 * 0.01).abs() < 1e-9),
            "the samples are the output grid's"
        );
        let error = max_abs_diff(tip(&result).into_iter(), &fine);
        let a = r.stats.adaptive.expect("an adaptive run's statistics");
        assert!(error < tolerance && error > 0.1 * tolerance, "tolerance {tolerance:e} m: error {error:e} m");
        assert!(
            a.estimated_error_m < tolerance && a.estimated_error_m > 0.25 * error,
            "tolerance {tolerance:e} m: estimated {:e} m, error {error:e} m",
            a.estimated_error_m
        );
        assert!(a.smallest_dt < a.largest_dt && a.largest_dt <= 1e-2 * (1.0 + 1e-9), "{a:?}");
        // The tip's own sum of local errors, each step's at its own dt, is the run's estimate read
        // at the tip (which it is: the largest third derivative is the tip's): measured 1.016 and
        // 1.002 times it.
        let ratio = r.step_errors[0] / a.estimated_error_m;
        assert!(ratio > 0.9 && ratio < 1.1, "{:e} for {:e}", r.step_errors[0], a.estimated_error_m);
        steps.push(r.stats.steps as f64);
    }
    assert!((2.5..4.0).contains(&(steps[1] / steps[0])), "steps {steps:?}");
}
