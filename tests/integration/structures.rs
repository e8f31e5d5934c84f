//! The user's structure: trees of beams, roots at hub offsets, point masses. Each check is a
//! closed form, a consequence of symmetry or of the description (a chain written as a tree is
//! that chain), or an independent reference (tests/data: Exudyn).

use flexbeam::analysis::recovery::OutputPoints;
use flexbeam::analysis::simulation::{FullModel, Response, Status};
use flexbeam::analysis::statics::{steady_spin, StaticModel};
use flexbeam::analysis::vibration::spectrum;
use flexbeam::model::scenario::ModelKind::{Full, Nonlinear, Reduced};
use flexbeam::model::scenario::Recovery;

use crate::common::*;

/// Scenario text: the paper's material and spin-up to `omega_s` in 15 s, the given `[[beam]]`
/// and `[[mass]]` tables, and `simulation` keys.
fn scene(structure: &str, omega_s: f64, simulation: &str) -> String {
    format!(
        "name = \"test\"\n{structure}\n[motion]\nprofile = \"spin-up\"\nomega_s = {omega_s:?}\nt_s = \
        15.0\n\n[simulation]\n{simulation}\n"
    )
}

fn column<'a>(r: &'a Response, name: &str) -> impl Iterator<Item = f64> + 'a {
    let k =
        r.columns().iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {:?}", r.columns()))
            - 1;
    r.rows.iter().map(move |row| row[k])
}

/// Largest difference of `ours` against the reference column, relative to the reference's peak.
fn relative_error(r: &Response, ours: &str, reference: &[f64]) -> f64 {
    let peak = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    max_abs_diff(column(r, ours), reference) / peak
}

const TIP_MASS: &str =
    "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n\n[[mass]]\nat = \"beam1\"\nmass = 1.2\ninertia = 0.01\n";

/// The 10 m beam with a tip mass of a tenth of its own (1.2 kg, 0.01 kg m^2) against Exudyn.
/// The linear theory is good to about 0.1 % of the peak here, as for the bare beam (the tip
/// deflection is 7.5 % of the length); the nonlinear model at 40 elements to its mesh error.
#[test]
fn tip_mass_follows_the_nonlinear_reference() {
    let reference = reference("tip_mass_10m_omega6.csv");
    let result = run_scenario(&scene(TIP_MASS, 6.0, "models = [\"full\"]"));
    let full = response(&result, Full);
    // Measured 0.061 % (v) and 0.124 % (u) of the peaks; bounds about twice that.
    for (ours, theirs, bound) in [("beam1_end_v", "tip_v", 1.2e-3), ("beam1_end_u", "tip_u", 2.5e-3)] {
        let e = relative_error(full, ours, &reference[theirs]);
        assert!(e < bound, "full {ours} against {theirs}: {:.4} % of the peak", 100.0 * e);
    }
    let v = relative_error(full, "beam1_end_v", &reference["tip_v"]);
    docs_say(&format!("tip mass: {:.2} %", 100.0 * v));
    // Without the mass the tip swings 24 % less far: the test sees the mass.
    let bare = run_scenario(&spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "models = [\"full\"]"));
    assert!(relative_error(response(&bare, Full), "beam1_end_v", &reference["tip_v"]) > 0.2);

    let fine = TIP_MASS.replace("elements = 20", "elements = 40");
    let result = run_scenario(&scene(&fine, 6.0, "models = [\"nonlinear\"]"));
    let nonlinear = response(&result, Nonlinear);
    // Measured 0.032 % and 0.038 %; bounds twice that.
    for (ours, theirs, bound) in [("beam1_end_v", "tip_v", 6.5e-4), ("beam1_end_u", "tip_u", 8e-4)] {
        let e = relative_error(nonlinear, ours, &reference[theirs]);
        assert!(e < bound, "nonlinear {ours} against {theirs}: {:.4} % of the peak", 100.0 * e);
    }
}

const TREE_T: &str = "[[beam]]\nname = \"arm\"\nlength = 6.0\nangle_deg = 0.0\nelements = 12\n\n\
[[beam]]\nname = \"left\"\nfrom = \"arm\"\nlength = 2.0\nangle_deg = 90.0\nelements = 4\n\n\
[[beam]]\nname = \"right\"\nfrom = \"arm\"\nlength = 1.0\nangle_deg = -90.0\nelements = 2\n";

/// Output column against reference column, with today's error (fraction of the peak).
const TREE_COLUMNS: [(&str, &str); 6] = [
    ("arm_end_v", "end1_v"),
    ("arm_end_u", "end1_u"),
    ("left_end_v", "end2_wb"),
    ("left_end_u", "end2_sb"),
    ("right_end_v", "end3_wb"),
    ("right_end_u", "end3_sb"),
];

/// The T (6 m arm, 2 m and 1 m branches at +-90 deg) against Exudyn. The branches bend far: the
/// 2 m one deflects by 0.17 m (9 % of its length) under the arm's centrifugal field, so the
/// linear theory is good to about 0.35 % here (0.57 % for the arm's small axial motion), and no
/// mesh or step improves it (measured unchanged at 4x the elements and dt / 4). The nonlinear
/// model at 0.25 m elements is within 0.008 % of the reference at every column.
#[test]
fn tree_follows_the_nonlinear_reference() {
    let reference = reference("tree_T_6_2_1_omega6.csv");
    let result = run_scenario(&scene(TREE_T, 6.0, "models = [\"full\"]"));
    let full = response(&result, Full);
    // Measured 0.339, 0.573, 0.335, 0.357, 0.379, 0.333 %; bounds 1.5 times that (the error is
    // the linearisation's, not a tolerance's).
    let measured = [3.39e-3, 5.73e-3, 3.35e-3, 3.57e-3, 3.79e-3, 3.33e-3];
    for ((ours, theirs), m) in TREE_COLUMNS.iter().zip(measured) {
        let e = relative_error(full, ours, &reference[*theirs]);
        assert!(
            e < 1.5 * m,
            "full {ours} against {theirs}: {:.4} % of the peak (measured {:.3} %)",
            100.0 * e,
            100.0 * m
        );
    }
    let e = relative_error(full, "left_end_v", &reference["end2_wb"]);
    docs_say(&format!("T-shaped tree: {:.2} %", 100.0 * e));

    let fine = TREE_T
        .replace("elements = 12", "elements = 24")
        .replace("elements = 4", "elements = 8")
        .replace("elements = 2\n", "elements = 4\n");
    let result = run_scenario(&scene(&fine, 6.0, "models = [\"nonlinear\"]"));
    let nonlinear = response(&result, Nonlinear);
    // Measured 0.0073, 0.0047, 0.0022, 0.0073, 0.0016, 0.0074 %; bounds twice that. (The
    // right branch's 0.0016 % was 0.0007 % when the model stepped its inertial coordinates, whose
    // error of the spin, (omega dt)^2, the reference's own step shares.)
    let measured = [7.3e-5, 4.7e-5, 2.2e-5, 7.3e-5, 1.6e-5, 7.4e-5];
    for ((ours, theirs), m) in TREE_COLUMNS.iter().zip(measured) {
        let e = relative_error(nonlinear, ours, &reference[*theirs]);
        assert!(
            e < 2.0 * m,
            "nonlinear {ours} against {theirs}: {:.4} % of the peak (measured {:.3} %)",
            100.0 * e,
            100.0 * m
        );
    }
}

/// A beam clamped at hub radius r under steady spin, the centrifugal load applied to the
/// unstiffened structure (`K q = omega^2 f`, which leaves out the axial softening
/// `-omega^2 M`, a relative 1e-4 for this beam): the stretch is
/// `u(x) = (rho Omega^2 / EA) [r (L x - x^2 / 2) + (L^2 x - x^3 / 3) / 2]`, which linear axial
/// elements with consistent loads reproduce at the nodes to round-off.
#[test]
fn offset_root_stretch_is_the_closed_form() {
    let (r, l, omega) = (2.0, 10.0, 6.0);
    // Massless points at quarter lengths give output columns there.
    let text = scene(
        &format!(
            "[[beam]]\nlength = {l:?}\nangle_deg = 0.0\nelements = 20\nroot = [{r:?}, 0.0]\n\n\
             [[mass]]\nat = \"beam1\"\ns = 2.5\nmass = 0.0\n\n[[mass]]\nat = \"beam1\"\ns = 5.0\nmass = 0.0\n\n\
             [[mass]]\nat = \"beam1\"\ns = 7.5\nmass = 0.0\n"
        ),
        omega,
        "models = [\"full\"]",
    );
    let scenario = scenario(&text);
    let full = FullModel::build(&scenario).unwrap();
    let points = OutputPoints::beam_ends(&full.structure, Recovery::Linear);
    assert_eq!(points.names(), ["beam1_end", "beam1_mass1", "beam1_mass2", "beam1_mass3"]);
    let elastic = steady_spin(&full.system, &points, omega, StaticModel::ElasticOnly).unwrap();
    let (rho, ea) = (1.2, 7.0e10 * 4.0e-4);
    let exact = |x: f64| rho * omega * omega / ea * (r * (l * x - x * x / 2.0) + (l * l * x - x.powi(3) / 3.0) / 2.0);
    for (k, x) in [l, 2.5, 5.0, 7.5].into_iter().enumerate() {
        let (u, v) = (elastic.values[2 * k + 1], elastic.values[2 * k]);
        assert!((u - exact(x)).abs() < 1e-12 * exact(l), "u({x}) = {u:e} vs {:e}", exact(x));
        assert!(v.abs() < 1e-15, "a radial beam does not bend under steady spin: v({x}) = {v:e}");
    }
    // With the softening the stretch grows by about rho Omega^2 L^2 / EA ~ 1e-4 (relative).
    let stiffened = steady_spin(&full.system, &points, omega, StaticModel::Stiffened).unwrap();
    let growth = stiffened.values[1] / exact(l) - 1.0;
    assert!(
        growth > 0.0 && growth < 3.0 * rho * omega * omega * l * l / ea,
        "softening changed the stretch by {growth:e}"
    );
}

/// Southwell: a rotating cantilever's squared frequencies grow linearly with the hub radius to
/// first order, `omega_n^2 = omega_n0^2 + (a_n + b_n r) Omega^2` (the tension carries a term
/// `rho Omega^2 r (L - x)`). The stiffened model's frequencies must rise with r, and the
/// midpoint of three radii must sit on the chord to within a small fraction of the rise.
#[test]
fn frequencies_rise_with_the_hub_radius() {
    let omega = 6.0;
    let squared = |r: f64| -> Vec<f64> {
        let text = scene(
            &format!("[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\nroot = [{r:?}, 0.0]\n"),
            omega,
            "models = [\"full\"]",
        );
        let full = FullModel::build(&scenario(&text)).unwrap();
        spectrum(&full.system, omega, [0.0, 0.0], 3).unwrap().without_coriolis.iter().map(|w| w * w).collect()
    };
    let (w0, w1, w2) = (squared(0.0), squared(2.5), squared(5.0));
    for n in 0..3 {
        let rise = w2[n] - w0[n];
        assert!(w1[n] > w0[n] && w2[n] > w1[n], "mode {}: {:.4} {:.4} {:.4} rad^2/s^2", n + 1, w0[n], w1[n], w2[n]);
        let off_chord = (w1[n] - 0.5 * (w0[n] + w2[n])).abs() / rise;
        // Measured 0.068 %, 0.089 % and 0.10 % of the rise (second-order perturbation terms);
        // bound twice the largest.
        assert!(
            off_chord < 2e-3,
            "mode {}: the midpoint is {:.3} % of the rise off the chord",
            n + 1,
            100.0 * off_chord
        );
    }
    // The first frequency at r = 0 is the formulation's 4.513 rad/s (tests/data/README.md).
    assert!((w0[0].sqrt() - 4.513).abs() < 5e-4, "{}", w0[0].sqrt());
}

/// Two panels on opposite sides of a bus (roots at (+-1, 0), pointing outwards): by symmetry each
/// is the single panel at its offset, to round-off, in the linear and in the nonlinear model.
#[test]
fn symmetric_satellite_panels_are_each_the_single_panel() {
    let panel = |name: &str, x: f64, angle: f64| {
        format!(
            "[[beam]]\nname = \"{name}\"\nfrom = \"hub\"\nroot = [{x:?}, 0.0]\nlength = 5.0\nangle_deg = \
            {angle:?}\nelements = 10\n\n"
        )
    };
    let models = "models = [\"full\", \"reduced\", \"nonlinear\"]\nmodes = 6\nt_end = 10.0";
    let both = run_scenario(&scene(&(panel("east", 1.0, 0.0) + &panel("west", -1.0, 180.0)), 6.0, models));
    let single = run_scenario(&scene(&panel("east", 1.0, 0.0), 6.0, &models.replace("modes = 6", "modes = 3")));
    for kind in [Full, Reduced, Nonlinear] {
        let (b, s) = (response(&both, kind), response(&single, kind));
        assert_eq!(b.status, Status::Ok);
        let peak = column(s, "east_end_v").fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(peak > 0.01, "the panel deflects: {peak} m");
        let reference: Vec<f64> = column(s, "east_end_v").collect();
        for name in ["east_end_v", "west_end_v"] {
            let d = max_abs_diff(column(b, name), &reference);
            // The reduced model of both panels has each mode twice (a symmetric and an
            // antisymmetric one), so 6 modes of the pair are 3 of the single panel. Measured:
            // full 1.8e-12, reduced 8.1e-12, nonlinear 1.3e-9 of the peak (its Newton tolerance
            // is relative to the structure's size, which differs, and 10 000 steps add up what
            // each leaves, a tenth of it).
            let allowed = if kind == Nonlinear { 5e-9 } else { 1e-9 };
            assert!(d < allowed * peak, "{kind}: {name} differs from the single panel by {d:e} m");
        }
    }
}

/// Turning the whole structure about the hub axis changes nothing in the beams' own axes: a
/// damped beam with a tip mass, rooted 1.5 m out and spun up abruptly (3 rad/s in 2 s), moves
/// the same with root, beam and mass along the hub's x axis and along its y axis, in every
/// model. (A quarter turn keeps the nonlinear model's max-norm of Newton's correction, so its
/// iterations stop alike; at 120 deg they differ by 2e-8 of the peak, within what Newton's
/// tolerance leaves over 4 000 steps.)
#[test]
fn a_structure_turned_about_the_hub_moves_the_same() {
    let turned = |deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        run_scenario(&format!(
            "[[beam]]\nroot = [{:?}, {:?}]\nlength = 5.0\nangle_deg = {deg:?}\nelements = 10\n\n[[mass]]\nat = \
            \"beam1\"\nmass = 2.0\ninertia = 0.5\n\n\
             [motion]\nprofile = \"spin-up\"\nomega_s = 3.0\nt_s = 2.0\n\n[damping]\nalpha = 0.2\nbeta = 1.0e-3\n\n\
             [simulation]\nt_end = 4.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\nmodes = 4\n",
            1.5 * c,
            1.5 * s
        ))
    };
    let (along, across) = (turned(0.0), turned(90.0));
    for kind in [Full, Reduced, Nonlinear] {
        let (a, b) = (response(&along, kind), response(&across, kind));
        for name in ["beam1_end_v", "beam1_end_u"] {
            let e = relative_error(b, name, &column(a, name).collect::<Vec<_>>());
            // Measured: at most 2.1e-11 of the peak (the nonlinear v), round-off.
            assert!(e < 1e-9, "{kind}: {name} differs by {e:e} of its peak when the structure is turned");
        }
    }
}

/// A chain written as a tree (names and `from`) is the chain, bit for bit; a point mass of zero
/// at a beam's end changes nothing, bit for bit; one inside a beam adds a node and changes the
/// response by no more than that finer mesh does.
#[test]
fn descriptions_of_one_structure_agree() {
    let chain = spin_up_toml(
        &[(10.0, 0.0, 20), (1.0, -90.0, 2)],
        6.0,
        "models = [\"full\", \"reduced\", \"nonlinear\"]\nt_end = 8.0",
    );
    let plain = run_scenario(&chain);
    let named = chain
        .replacen("[[beam]]\n", "[[beam]]\nname = \"boom\"\nfrom = \"hub\"\nroot = [0.0, 0.0]\n", 1)
        .replacen("[[beam]]\nlength = 1.0", "[[beam]]\nname = \"tip\"\nfrom = \"boom\"\nlength = 1.0", 1);
    let tree = run_scenario(&named);
    let zero_end =
        run_scenario(&chain.replace("[motion]", "[[mass]]\nat = \"beam2\"\nmass = 0.0\ninertia = 0.0\n\n[motion]"));
    for kind in [Full, Reduced, Nonlinear] {
        let (a, b, c) = (response(&plain, kind), response(&tree, kind), response(&zero_end, kind));
        assert_eq!(b.columns()[1..5], ["boom_end_v", "boom_end_u", "tip_end_v", "tip_end_u"]);
        assert_eq!(
            b.columns()[5..],
            ["boom_root_M", "boom_root_Q", "boom_root_N", "tip_root_M", "tip_root_Q", "tip_root_N"]
        );
        assert_eq!(a.rows, b.rows, "{kind}: the chain as a tree");
        assert_eq!(a.rows, c.rows, "{kind}: a zero mass at the end");
        assert_eq!(a.loads, b.loads, "{kind}: the chain's section loads as a tree's");
        assert_eq!(a.loads, c.loads, "{kind}: section loads with a zero mass at the end");
    }
    let inside = run_scenario(&chain.replace("[motion]", "[[mass]]\nat = \"beam1\"\ns = 3.3\nmass = 0.0\n\n[motion]"));
    let (a, c) = (response(&plain, Full), response(&inside, Full));
    assert_eq!(
        c.columns().len(),
        13,
        "a column pair for the mass inside beam 1 (and three section loads per beam): {:?}",
        c.columns()
    );
    let peak = peak(a, 0);
    let d = max_abs_diff(a.lateral(0), &c.lateral(0).collect::<Vec<_>>());
    // The extra node splits one element, which refines the mesh there: measured 9.9e-9 of the
    // peak, bound 2e-8 (a massless node that changed the physics would move it far more).
    assert!(d < 2e-8 * peak, "a zero mass inside beam 1 moved the joint by {d:e} m");
}

/// The non-rotating cantilever with a tip mass equal to its own (mu = 1, no rotary inertia):
/// `omega sqrt(rho L^4 / EI)` = 1.5573, 16.250, 50.896 (the closed form, and the roots
/// above); with rotary inertia alone and with both, the roots of the frequency equation.
#[test]
fn tip_mass_frequencies_are_the_closed_form() {
    let (l, rho, ei) = (10.0_f64, 1.2, 7.0e10 * 2.0e-7);
    let scale = (ei / (rho * l.powi(4))).sqrt();
    let published = [1.5573, 16.250, 50.896];
    for (mu, j) in [(1.0, 0.0), (0.0, 0.05), (0.5, 0.02)] {
        let text = scene(
            &format!(
                "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 40\n\n[[mass]]\nat = \"beam1\"\nmass = \
                {:?}\ninertia = {:?}\n",
                mu * rho * l,
                j * rho * l.powi(3)
            ),
            6.0,
            "models = [\"full\"]",
        );
        let full = FullModel::build(&scenario(&text)).unwrap();
        let ours = spectrum(&full.system, 0.0, [0.0, 0.0], 3).unwrap().without_coriolis;
        let exact: Vec<f64> = tip_mass_roots(mu, j, 3).iter().map(|x| x * x).collect();
        for n in 0..3 {
            let w = ours[n] / scale;
            // 40 Hermite elements (h^4): measured relative errors up to 8e-9, 7e-8 and 7e-7 for
            // modes 1, 2, 3; bound 1.5e-6.
            assert!((w - exact[n]).abs() < 1.5e-6 * exact[n], "mu {mu}, j {j}, mode {}: {w} vs {}", n + 1, exact[n]);
            if (mu, j) == (1.0, 0.0) {
                assert!((w - published[n]).abs() < 6e-5 * published[n], "mode {}: {w} vs {}", n + 1, published[n]);
            }
        }
    }
}

/// The mesh does not move the lowest modes of a two-beam structure that is not radial (2 m along
/// a1, 1.5 m at 90 deg): from 20 to 4000 elements a beam, the reduced basis of `run` and the
/// spectrum of `modes` (at rest, without Coriolis, in the basis of the 40 lowest modes) give the
/// frequencies of 128 elements within 1e-6 (20 elements: within 5e-6, their discretisation error,
/// 1.1e-8 in mode 1 and 1.6e-6 in mode 3).
/// Before the eigenpairs were checked, the basis drifted to 40.357 rad/s at 2000 elements and
/// 40.835 at 4000, from 40.3695.
#[test]
fn the_lowest_modes_of_a_two_beam_structure_do_not_drift_with_the_mesh() {
    let text = |n: usize| spin_up_toml(&[(2.0, 0.0, n), (1.5, 90.0, n)], 2.0, "t_end = 0.01\nmodels = [\"reduced\"]");
    let basis = |n| {
        FullModel::build(&scenario(&text(n)))
            .and_then(|f| flexbeam::analysis::simulation::ReducedModel::build(&scenario(&text(n)), &f))
            .unwrap()
            .basis
    };
    let spectrum_at = |n| {
        flexbeam::study::compare::campbell(&scenario(&text(n)), &[0.0], 3).unwrap().stiffened[0]
            .without_coriolis
            .clone()
    };
    let (converged, converged_modes) = (basis(128).frequencies, spectrum_at(128));
    for (a, b) in converged.iter().zip(&converged_modes) {
        assert!((a - b).abs() < 1e-9 * a, "run {a} and modes {b} differ at 128 elements");
    }
    for n in [20, 500, 2000, 4000] {
        let tol = if n < 128 { 5e-6 } else { 1e-6 };
        let b = basis(n);
        for (j, (w, w0)) in b.frequencies.iter().zip(&converged).enumerate() {
            assert!((w - w0).abs() < tol * w0, "run, {n} elements a beam, mode {}: {w} vs {w0} rad/s", j + 1);
        }
        assert!(b.check.residual <= flexbeam::solve::linalg::RESIDUAL_LIMIT, "{n} elements: {:?}", b.check);
        if n <= 2000 {
            for (j, (w, w0)) in spectrum_at(n).iter().zip(&converged).enumerate() {
                assert!((w - w0).abs() < tol * w0, "modes, {n} elements a beam, mode {}: {w} vs {w0} rad/s", j + 1);
            }
        }
    }
}

/// A damping ratio on a symmetric structure (two 8 m panels on opposite sides of a 1 m bus) is
/// fitted at two distinct frequencies: each of its frequencies is repeated, so the two lowest are
/// one (the fit would be `beta = 2 zeta / (w1 + w2)` with `w1 = w2`, and give the second pair of
/// modes 3 times the ratio). The fit takes the single panel's two lowest, and every mode of the
/// pair gets the single panel's ratio, within the round-off of their splitting (1e-9). A pair of
/// frequencies named in `at_rad_s` is used as given.
#[test]
fn a_damping_ratio_is_fitted_at_distinct_frequencies() {
    let panel = |name: &str, x: f64, angle: f64| {
        format!(
            "[[beam]]\nname = \"{name}\"\nfrom = \"hub\"\nroot = [{x:?}, 0.0]\nlength = 8.0\nangle_deg = \
            {angle:?}\nelements = 8\n\n"
        )
    };
    let damped = |structure: String, damping: &str| {
        let text = format!("{structure}[motion]\nprofile = \"none\"\n[damping]\n{damping}\n");
        FullModel::build(&scenario(&text)).unwrap()
    };
    let single = damped(panel("east", 1.0, 0.0), "ratio = 0.005");
    let pair = damped(panel("east", 1.0, 0.0) + &panel("west", -1.0, 180.0), "ratio = 0.005");
    let (s, p) = (single.damping.unwrap().matched.unwrap(), pair.damping.unwrap().matched.unwrap());
    for k in 0..2 {
        assert!(
            (s.at[k] - p.at[k]).abs() < 1e-9 * s.at[k],
            "fitted at {:?} (pair) and {:?} (single panel)",
            p.at,
            s.at
        );
    }
    assert!(p.at[1] > 5.0 * p.at[0], "the second frequency is the panel's second mode: {:?}", p.at);
    // Every mode of the pair up to the second frequency: four modes, each the panel's twice.
    let zeta = |model: &FullModel, count: usize| {
        let modes = model.system.lowest_modes(count).unwrap().pairs;
        let (c, m) = (model.system.damping.as_ref().unwrap(), &model.system.mass);
        (0..count)
            .map(|j| {
                let x = modes.vectors.column(j);
                c.bilinear(x.as_slice(), x.as_slice())
                    / (2.0 * modes.values[j].sqrt() * m.bilinear(x.as_slice(), x.as_slice()))
            })
            .collect::<Vec<f64>>()
    };
    let (zs, zp) = (zeta(&single, 2), zeta(&pair, 4));
    for j in 0..4 {
        assert!(
            (zp[j] - zs[j / 2]).abs() < 1e-9,
            "mode {}: ratio {} (pair), {} (single panel)",
            j + 1,
            zp[j],
            zs[j / 2]
        );
        assert!((zp[j] - 0.005).abs() < 1e-12, "mode {}: ratio {}", j + 1, zp[j]);
    }
    let given = damped(panel("east", 1.0, 0.0), "ratio = 0.005\nat_rad_s = [1.0, 20.0]").damping.unwrap();
    assert_eq!((given.matched.unwrap().at, given.matched.unwrap().given), ([1.0, 20.0], true));
    assert!((given.rayleigh.ratio_at(20.0) - 0.005).abs() < 1e-15);
}

/// A point mass's rotary inertia J takes no part in the spin's softening: a rigid body turning in
/// the plane of the spin keeps its centrifugal potential (`J` about the spin axis does not change
/// with its angle), so `-omega^2` acts on the translational mass `M_t` alone. Checked against
/// another description of the same body: a tip mass of 12.5 kg with J = 50 kg m^2 (4 % of
/// `rho L^3`), and a dumbbell of two 6.25 kg masses on stiff, light arms 2 m either side of the
/// tip (the same mass and J, with `M_t = M`; the arms add 4e-4 kg and 5e-4 kg m^2), on a 10 m
/// beam rooted 1.5 m off the hub axis (so the spin bends it and turns its tip). At 6 rad/s the
/// lowest frequencies of `K_eff = K + omega^2 (K_G - M_t)` and the steady deflection agree to
/// 1e-4 (measured: 8e-6 and 1.8e-5, the arms' mass and flexibility); with `M` in the softening
/// the first frequency falls by 16 %.
#[test]
fn rotary_inertia_takes_no_part_in_the_spin_softening() {
    let beam = "[[beam]]\nroot = [0.0, 1.5]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n\n";
    let point = format!("{beam}[[mass]]\nat = \"beam1\"\nmass = 12.5\ninertia = 50.0\n\n");
    let arm = |name: &str, angle: f64| {
        format!(
            "[[beam]]\nname = \"{name}\"\nfrom = \"beam1\"\nlength = 2.0\nangle_deg = {angle:?}\nelements = 2\n\
             material = {{ mass_per_length = 1e-4, youngs_modulus = 7.0e12, second_moment = 2.0e-5 \
                 }}\n\n[[mass]]\nat = \"{name}\"\nmass = 6.25\n\n"
        )
    };
    let dumbbell = format!("{beam}{}{}", arm("up", 90.0), arm("down", -90.0));
    let omega = 6.0;
    let build = |structure: &str| FullModel::build(&scenario(&scene(structure, omega, "models = [\"full\"]"))).unwrap();
    let (a, b) = (build(&point), build(&dumbbell));
    let frequencies = |m: &FullModel| {
        let mut k_eff = m.system.stiffness.clone();
        m.system.effective_stiffness(&flexbeam::model::motion::PerTerm([0.0, 0.0, 0.0, omega * omega]), &mut k_eff);
        flexbeam::solve::linalg::lowest_eigenpairs(&k_eff, &k_eff, &m.system.mass, 3)
            .unwrap()
            .pairs
            .values
            .iter()
            .map(|l| l.sqrt())
            .collect::<Vec<f64>>()
    };
    let (wa, wb) = (frequencies(&a), frequencies(&b));
    for j in 0..3 {
        assert!(
            (wa[j] - wb[j]).abs() < 1e-4 * wb[j],
            "mode {}: {} rad/s (point mass with J), {} rad/s (dumbbell)",
            j + 1,
            wa[j],
            wb[j]
        );
    }
    let deflection = |m: &FullModel| {
        steady_spin(&m.system, &OutputPoints::beam_ends(&m.structure, Recovery::Linear), omega, StaticModel::Stiffened)
            .unwrap()
            .values
    };
    let (da, db) = (deflection(&a), deflection(&b));
    assert!(db[0].abs() > 1e-3, "the spin bends the beam: v = {} m", db[0]);
    for k in 0..2 {
        assert!(
            (da[k] - db[k]).abs() < 1e-4 * db[0].abs(),
            "beam1_end {}: {} m (point mass with J), {} m (dumbbell)",
            ["v", "u"][k],
            da[k],
            db[k]
        );
    }
}
