//! A hub with inertia of its own turned by a torque (`[hub]`, profile "torque"): every model's
//! time histories against an independent multibody code, a rigid structure against
//! `J_t theta'' = tau`, and small motions of a tree against the linear plant of `linearize`.

use flexbeam::analysis::simulation::{Response, Status};
use flexbeam::model::scenario::ModelKind;

/// A hub-body column of a response: 0 hub_theta, 1 hub_omega, 2 hub_torque.
fn hub(r: &Response, k: usize) -> Vec<f64> {
    r.hub.iter().map(|h| h[k]).collect()
}

/// The run of the shipped scenario `file` (in scenarios/).
fn shipped(file: &str) -> flexbeam::analysis::simulation::RunResult {
    let path = std::path::Path::new(crate::common::REPO).join("scenarios").join(file);
    let s = flexbeam::model::scenario::Scenario::from_file(&path).unwrap();
    flexbeam::analysis::simulation::run(&s, &mut |_, _| {}).unwrap()
}

/// The mean hub angle from time `from` on (a coasting spacecraft's, about which its bus swings).
fn coasting_angle(r: &Response, from: f64) -> f64 {
    let coasting: Vec<f64> = r.times.iter().zip(hub(r, 0)).filter(|(t, _)| **t >= from).map(|(_, x)| x).collect();
    coasting.iter().sum::<f64>() / coasting.len() as f64
}

fn peak(values: &[f64]) -> f64 {
    values.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// tests/data/torque_hub_10m_J50.csv (Exudyn's ANCF cable, 64 elements): the paper's 10 m beam
/// on a hub of 50 kg m^2 under +100 N m for 2 s, then -100 N m for 2 s, free for 16 s. The
/// nonlinear model, 20 elements at dt = 2.5e-4 s (the torque steps ring the higher modes
/// undamped for the whole run, so the step shows: at dt = 1e-3 the tip is 0.24 % off, as the
/// reference's own 20-element runs are), measured off it by 3.4e-6 of the peak in the hub angle,
/// 2.2e-4 in its rate, 8.3e-5 in the tip deflection and 2.9e-3 in the root moment (the
/// reference's own errors: 1e-5 m of the tip, 0.4 N m of the moment, 1.5e-3). The bounds are
/// two to three times those. The reference's moment has the opposite sign to flexbeam's `EI v''`: at
/// 0.01 s it is +2.84 N m, where the beam lags the hub and its root curvature is negative. The
/// linear models (full, and 6 modes with static corrections) are off it by 1.0e-3, 1.9e-2,
/// 1.8e-2 and 3.7e-2: the tip swings by 5 % of the beam, and linear theory's error, `(v/L)^2`
/// against the peak, shows in the hub's coasting rate and the phase of 25 cycles
/// ([`the_linear_models_error_on_a_hub_body_is_second_order`]); the bounds are 1.5 times those.
#[test]
fn a_torque_driven_hub_follows_the_independent_reference() {
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[hub]\ninertia = 50.0\n[motion]\n\
                profile = \"torque\"\ntorque_steps = [[0.0, 100.0], [2.0, -100.0], [4.0, 0.0]]\n\
                [simulation]\nt_end = 20.0\ndt = 2.5e-4\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\n\
                modes = 6\ncorrection_modes = true\n[output]\nsample_dt = 0.01\n";
    let result = crate::common::run_scenario(text);
    let reference = crate::common::reference("torque_hub_10m_J50.csv");
    for (kind, bounds) in [(ModelKind::Full, [2e-3, 3e-2, 3e-2, 5e-2]), (ModelKind::Reduced, [2e-3, 3e-2, 3e-2, 5e-2])]
    {
        let r = crate::common::response(&result, kind);
        assert_eq!(r.status, Status::Ok);
        let moment: Vec<f64> = r.loads.iter().map(|l| -l[0]).collect();
        let cases = [("theta", hub(r, 0)), ("omega", hub(r, 1)), ("tip_v", r.lateral(0).collect()), ("root_M", moment)];
        for ((name, ours), bound) in cases.into_iter().zip(bounds) {
            let off = crate::common::max_abs_diff(ours.into_iter(), &reference[name]) / peak(&reference[name]);
            assert!(off < bound, "{kind:?} {name}: off by {off} of its peak");
        }
        // Their hub equation is `dH/dt = tau`, `H = (J_t + 2 f_w^T q) omega + b^T q'`: kept to
        // Newton's tolerance: measured 1.4e-8 of the impulse, 5.3e-7 with the lever `2 f_w^T q` left out.
        let momentum = r.balances.and_then(|b| b.angular_momentum).expect("a linear hub body checks its momentum");
        assert!(momentum.relative() < 5e-8 && momentum.scale > 199.0, "{kind:?}: {momentum:?}");
    }
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    assert_eq!(r.status, Status::Ok);
    assert_eq!(r.times.len(), reference["t"].len());
    let moment: Vec<f64> = r.loads.iter().map(|l| -l[0]).collect();
    let cases = [
        ("theta", hub(r, 0), 1e-5),
        ("omega", hub(r, 1), 5e-4),
        ("tip_v", r.lateral(0).collect(), 2e-4),
        ("root_M", moment, 6e-3),
    ];
    for (name, ours, bound) in cases {
        let off = crate::common::max_abs_diff(ours.into_iter(), &reference[name]) / peak(&reference[name]);
        assert!(off < bound, "{name}: off by {off} of its peak");
    }
    // The run's own checks: the energy (kinetic, strain, the hub's) changes by the torque's work
    // and the angular momentum by its impulse, measured to 6.5e-9 and 3.4e-9 of them (second
    // order in dt: 2.5e-6 and 2.5e-7 at dt = 1e-3).
    let balances = r.balances.expect("a hub body's run checks its balances");
    let (energy, momentum) = (balances.energy.unwrap(), balances.angular_momentum.unwrap());
    assert!(energy.relative() < 3e-8 && momentum.relative() < 3e-8, "{balances:?}");
    assert!(energy.scale > 45.0 && momentum.scale > 199.0, "{balances:?}");
    // The torque written at t is the one applied from t on.
    let torque = hub(r, 2);
    let written = (torque[0], torque[199], torque[200], torque[399], torque[400], torque[2000]);
    assert_eq!(written, (100.0, 100.0, -100.0, -100.0, 0.0, 0.0));
}

/// The linear models' hybrid equations are first order in the deflection, so their departure
/// from the nonlinear model falls as the square of the motion: the paper's 10 m beam on 50 kg m^2
/// under +-100 N m and +-10 N m (the tip swinging by 5 % and 0.5 % of the beam), both models at
/// 20 elements and dt = 2.5e-4. Measured, over the peak: the tip 1.84e-2 and 1.80e-4, the hub
/// rate 1.88e-2 and 1.85e-4, the angle 1.0e-3 and 9.8e-6: a hundredfold for a tenfold torque.
/// The lever `2 f_w^T q` and the Coriolis `2 omega f_w^T q'` are of the second order too in a
/// start from rest (q grows with omega^2): the momentum balance of
/// [`a_torque_driven_hub_follows_the_independent_reference`] checks them.
#[test]
fn the_linear_models_error_on_a_hub_body_is_second_order() {
    let off = |torque: f64| {
        let text = format!(
            "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[hub]\ninertia = 50.0\n[motion]\n\
             profile = \"torque\"\ntorque_steps = [[0.0, {torque}], [2.0, -{torque}], [4.0, 0.0]]\n[simulation]\n\
             t_end = 20.0\ndt = 2.5e-4\nmodels = [\"full\", \"nonlinear\"]\n[output]\nsample_dt = 0.01\n"
        );
        let result = crate::common::run_scenario(&text);
        let (linear, nonlinear) =
            (crate::common::response(&result, ModelKind::Full), crate::common::response(&result, ModelKind::Nonlinear));
        let relative = |a: Vec<f64>, b: Vec<f64>| crate::common::max_abs_diff(a.into_iter(), &b) / peak(&b);
        [
            relative(linear.lateral(0).collect(), nonlinear.lateral(0).collect()),
            relative(hub(linear, 1), hub(nonlinear, 1)),
            relative(hub(linear, 0), hub(nonlinear, 0)),
        ]
    };
    let (large, small) = (off(100.0), off(10.0));
    for (name, (large, small)) in ["tip", "rate", "angle"].iter().zip(large.iter().zip(&small)) {
        let ratio = large / small;
        assert!((70.0..140.0).contains(&ratio), "{name}: {large} at 100 N m, {small} at 10 N m (ratio {ratio})");
    }
    assert!(small[0] < 3e-4 && small[1] < 3e-4, "{small:?}");
}

/// A structure a million times stiffer than the paper's turns as one body: `J_t theta'' = tau`,
/// so under +tau for 2 s and -tau for 2 s, `theta = tau t^2 / (2 J_t)` up to 2 s, it comes to
/// rest at `tau 4 / J_t` at 4 s and stays there. The beam is rooted 1 m out at (0.6, 0.8) m and
/// across the radius (at 90 deg to it), with 5 kg at its tip and 10 kg at its root (carried by the hub):
/// `J_t = 50 + rho (L r^2 + L^3 / 3) + 5 (1 + 100) + 10 + 2 = 979 kg m^2` (the root mass turning
/// with the hub at 2 kg m^2), which an offset or a mass left out of the hub's equation would
/// change. The trapezoidal rule integrates a constant
/// acceleration exactly (the run restarts at each switch with the accelerations of the new torque); what
/// is left is the stiff beam's own swing, measured 1.0e-5 of the final angle (the linear models,
/// whose stiff beam barely swings in the hub's frame, 1.6e-7).
#[test]
fn a_rigid_structure_turns_as_one_body() {
    let text =
        "[[beam]]\nfrom = \"hub\"\nroot = [0.6, 0.8]\nlength = 10.0\nangle_deg = 143.13010235415598\nelements = 10\n\
                [material]\nyoungs_modulus = 7.0e16\n[[mass]]\nat = \"beam1\"\nmass = 5.0\n\
                [[mass]]\nat = \"beam1\"\ns = 0.0\nmass = 10.0\ninertia = 2.0\n[hub]\ninertia = 50.0\n[motion]\n\
                profile = \"torque\"\ntorque_steps = [[0.0, 100.0], [2.0, -100.0], [4.0, 0.0]]\n\
                [simulation]\nt_end = 6.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\n\
                [output]\nsample_dt = 0.01\n";
    let result = crate::common::run_scenario(text);
    let j_t = 50.0 + 1.2 * (10.0 + 1000.0 / 3.0) + 5.0 * 101.0 + 10.0 + 2.0;
    let exact = |t: f64| {
        let a = 100.0 / j_t;
        match t {
            t if t <= 2.0 => 0.5 * a * t * t,
            t if t <= 4.0 => 4.0 * a - 0.5 * a * (4.0 - t) * (4.0 - t),
            _ => 4.0 * a,
        }
    };
    for kind in [ModelKind::Full, ModelKind::Reduced, ModelKind::Nonlinear] {
        let r = crate::common::response(&result, kind);
        let theta = hub(r, 0);
        let off = r.times.iter().zip(&theta).map(|(t, x)| (x - exact(*t)).abs()).fold(0.0, f64::max);
        assert!(off < 2e-5 * 4.0 * 100.0 / j_t, "{kind:?}: the hub angle is off J_t theta'' = tau by {off} rad");
    }
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    // The hub's row of Newton's matrix holds the root mass's share: measured 1.91 iterations a
    // step; with that share's corner term wrong (planted, `mass +` for `mass *`), 2.05.
    let (iterations, steps) = (r.stats.newton_iterations as f64, r.stats.steps as f64);
    assert!(iterations <= 1.95 * steps, "{:?}", r.stats);
    // Its energy and angular momentum balances (the root mass's lever and speed in them): measured
    // 4.8e-6 and 5.4e-6 of the work and impulse.
    let balances = r.balances.unwrap();
    assert!(balances.energy.unwrap().relative() < 2e-5 && balances.angular_momentum.unwrap().relative() < 2e-5);
}

/// The stiff structure of [`a_rigid_structure_turns_as_one_body`] on a hub of 100 kg that
/// floats free (`pivot = "free"`): with no force on it, the centre of mass of hub and structure
/// stays where it was, and the whole turns about it as one body, `J_C theta'' = tau`,
/// `J_C = J_O - M |c|^2 = 979 - 12829 / 127 = 877.98 kg m^2` (M = 100 + 10 + 12 + 5 kg, the first moment
/// `M c = 27 r0 + 110 d` of the root, beam and tip masses about the hub centre, r0 the root and d
/// the beam's direction, at right angles). The hub centre then goes round the fixed centre of
/// mass, `p = c - R(theta) c`. Measured: the angle 4.3e-6 of the final one off the closed form;
/// the linear momentum kept to 6.9e-5 of the hub's (1.1e-3 N s: the clamped roots' velocities
/// and accelerations, which follow the hub's by its turn, keep Newmark's relation only to
/// O(dt^2)), so the centre of mass drifts by up to that over M for 6 s, 5e-5 m: the hub centre
/// is measured 1.8e-5 m off the circle, the bound 5e-5; the angular momentum kept to 9.6e-7 of
/// the torque's impulse. The linear models, whose translation equation is the whole structure's
/// momentum, are 1.4e-7 off in the angle and 1.8e-7 m off the circle.
#[test]
fn a_rigid_structure_on_a_free_hub_turns_about_its_centre_of_mass() {
    let text =
        "[[beam]]\nfrom = \"hub\"\nroot = [0.6, 0.8]\nlength = 10.0\nangle_deg = 143.13010235415598\nelements = 10\n\
                [material]\nyoungs_modulus = 7.0e16\n[[mass]]\nat = \"beam1\"\nmass = 5.0\n\
                [[mass]]\nat = \"beam1\"\ns = 0.0\nmass = 10.0\ninertia = 2.0\n\
                [hub]\ninertia = 50.0\npivot = \"free\"\nmass = 100.0\n[motion]\n\
                profile = \"torque\"\ntorque_steps = [[0.0, 100.0], [2.0, -100.0], [4.0, 0.0]]\n\
                [simulation]\nt_end = 6.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\n\
                [output]\nsample_dt = 0.01\n";
    let result = crate::common::run_scenario(text);
    for kind in [ModelKind::Full, ModelKind::Reduced] {
        let r = crate::common::response(&result, kind);
        let (off, wander) = turns_about_the_centre_of_mass(r);
        assert!(off < 2e-5 && wander < 5e-5, "{kind:?}: {off} of the angle off, {wander} m off the circle");
    }
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    assert_eq!(r.status, Status::Ok);
    let (off, wander) = turns_about_the_centre_of_mass(r);
    assert!(off < 2e-5, "the hub angle is off J_C theta'' = tau by {off} of its final value");
    assert!(wander < 5e-5, "the hub centre leaves the circle about the centre of mass by {wander} m");
    assert!(peak(&hub(r, 3)).max(peak(&hub(r, 4))) > 0.3, "the hub centre hardly moves: the test would not see it");
    let balances = r.balances.unwrap();
    let (linear, angular) = (balances.linear_momentum.unwrap(), balances.angular_momentum.unwrap());
    assert!(linear.relative() < 2e-4 && angular.relative() < 1e-5, "{balances:?}");
    assert_eq!(r.columns()[r.columns().len() - 2..], ["hub_x", "hub_y"]);
}

/// How far the stiff structure's run `r` on its free hub is from turning as one body about the
/// centre of mass: the angle's largest error relative to its final value, and the hub centre's
/// distance from the circle `c - R(theta) c`, m.
fn turns_about_the_centre_of_mass(r: &Response) -> (f64, f64) {
    let (r0, d) = ([0.6, 0.8], [-0.8, 0.6]);
    let c = [(27.0 * r0[0] + 110.0 * d[0]) / 127.0, (27.0 * r0[1] + 110.0 * d[1]) / 127.0];
    let j_c = 979.0 - 12829.0 / 127.0;
    let a = 100.0 / j_c;
    let exact = |t: f64| match t {
        t if t <= 2.0 => 0.5 * a * t * t,
        t if t <= 4.0 => 4.0 * a - 0.5 * a * (4.0 - t) * (4.0 - t),
        _ => 4.0 * a,
    };
    let theta = hub(r, 0);
    let off = r.times.iter().zip(&theta).map(|(t, x)| (x - exact(*t)).abs()).fold(0.0, f64::max);
    let (x, y) = (hub(r, 3), hub(r, 4));
    let mut wander = 0.0_f64;
    for ((theta, x), y) in theta.iter().zip(&x).zip(&y) {
        let (s, co) = theta.sin_cos();
        let circle = [c[0] - (co * c[0] - s * c[1]), c[1] - (s * c[0] + co * c[1])];
        wander = wander.max((x - circle[0]).hypot(y - circle[1]));
    }
    (off / (4.0 * a), wander)
}

/// A force on a free hub's centre (the torque table's `force_x`, `force_y`), along the line from
/// the centre of mass through the hub centre of the stiff structure above: the whole translates
/// without turning, `M P'' = F`, so the hub centre is at `F t^2 / (2 M)` (M = 127 kg, 100 N,
/// 14 m in 6 s). Measured: 6.5e-9 m off that and 6e-9 rad of turn (the stiff beam's swing); its
/// energy balance (the force's work, 1.4 kJ) and linear momentum balance (its impulse, 464 N s)
/// to 4e-11. The linear models, whose stiff beam's iterations stop at Newton's tolerance after
/// one correction, 5.8e-7 and 4.6e-7 m off (full, reduced), their momentum to 3.8e-8 and 3.6e-8.
#[test]
fn a_force_on_a_free_hub_moves_the_whole_structure() {
    let dir = std::env::temp_dir().join(format!("flexbeam-force-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c: [f64; 2] = [(27.0 * 0.6 - 110.0 * 0.8) / 127.0, (27.0 * 0.8 + 110.0 * 0.6) / 127.0];
    let norm = c[0].hypot(c[1]);
    let f = [-100.0 * c[0] / norm, -100.0 * c[1] / norm];
    let rows: String = (0..=6).map(|t| format!("{t},0,{},{}\n", f[0], f[1])).collect();
    std::fs::write(dir.join("push.csv"), format!("t,torque,force_x,force_y\n{rows}")).unwrap();
    let text = "[[beam]]\nfrom = \"hub\"\nroot = [0.6, 0.8]\nlength = 10.0\nangle_deg = 143.13010235415598\n\
                elements = 10\n[material]\nyoungs_modulus = 7.0e16\n[[mass]]\nat = \"beam1\"\nmass = 5.0\n\
                [[mass]]\nat = \"beam1\"\ns = 0.0\nmass = 10.0\ninertia = 2.0\n\
                [hub]\ninertia = 50.0\npivot = \"free\"\nmass = 100.0\n[motion]\nprofile = \"torque\"\n\
                file = \"push.csv\"\n[simulation]\nt_end = 6.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\n\
                [output]\nsample_dt = 0.01\n";
    let file = dir.join("push.toml");
    std::fs::write(&file, text).unwrap();
    let s = flexbeam::model::scenario::Scenario::from_file(&file).unwrap();
    let result = flexbeam::analysis::simulation::run(&s, &mut |_, _| {}).unwrap();
    for kind in ModelKind::ALL {
        let r = crate::common::response(&result, kind);
        let (x, y) = (hub(r, 3), hub(r, 4));
        let off = r.times.iter().zip(x.iter().zip(&y)).fold(0.0_f64, |m, (t, (x, y))| {
            let reach = 0.5 * t * t / 127.0;
            m.max((x - f[0] * reach).hypot(y - f[1] * reach))
        });
        let turn = peak(&hub(r, 0));
        let linear = r.balances.and_then(|b| b.linear_momentum).expect("a free hub checks its momentum");
        let (bound, kept) = if kind == ModelKind::Nonlinear { (5e-8, 1e-9) } else { (2e-6, 2e-7) };
        assert!(
            off < bound && turn < bound,
            "{kind:?}: the hub centre is {off} m off F t^2 / 2M, turned by {turn} rad"
        );
        assert!(linear.relative() < kept && linear.scale > 400.0, "{kind:?}: {linear:?}");
    }
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    let balances = r.balances.unwrap();
    let (energy, linear) = (balances.energy.unwrap(), balances.linear_momentum.unwrap());
    assert!(energy.relative() < 1e-9 && linear.relative() < 1e-9 && energy.scale > 1e3, "{balances:?}");
    // On a fixed pivot the force is refused, naming the key.
    std::fs::write(&file, text.replace("pivot = \"free\"\nmass = 100.0\n", "")).unwrap();
    let e = flexbeam::model::scenario::Scenario::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("motion.file") && e.contains("free hub"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A free hub and its flexible structure fall together under gravity, undeformed: the hub
/// centre at `g t^2 / 2`, the beam ends not deflected, whatever the structure's shape (here a
/// 5 m beam across the radius, 2 kg at its tip, and the hub's own 40 kg in the hub's equation).
/// Measured 3.5e-12 m off the free fall and 1.2e-12 m (and rad) of deflection (Newton's
/// tolerance), and its momentum and energy balances; the linear models 8e-10 m off (Newton's
/// tolerance on the hub's rows, 1e-11 of the length a step) and 4e-16 of deflection.
#[test]
fn a_free_hub_falls_with_its_structure() {
    let text = "[[beam]]\nfrom = \"hub\"\nroot = [0.5, 0.0]\nlength = 5.0\nangle_deg = 60.0\nelements = 5\n\
                [[mass]]\nat = \"beam1\"\nmass = 2.0\n[hub]\ninertia = 5.0\npivot = \"free\"\nmass = 40.0\n\
                [motion]\nprofile = \"torque\"\ntorque_steps = [[0.0, 0.0]]\n[environment]\ngravity = [3.0, -9.81]\n\
                [simulation]\nt_end = 2.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\n\
                [output]\nsample_dt = 0.01\n";
    let result = crate::common::run_scenario(text);
    for kind in [ModelKind::Full, ModelKind::Reduced, ModelKind::Nonlinear] {
        let r = crate::common::response(&result, kind);
        let (x, y) = (hub(r, 3), hub(r, 4));
        let fall =
            r.times.iter().zip(x.iter().zip(&y)).map(|(t, (x, y))| (x - 1.5 * t * t).hypot(y + 0.5 * 9.81 * t * t));
        let off = fall.fold(0.0_f64, f64::max);
        let deflection = peak(&r.lateral(0).collect::<Vec<_>>()).max(peak(&hub(r, 0)));
        assert!(off < 3e-9 && y.last().unwrap() < &-19.0, "{kind:?}: the hub centre is {off} m off the free fall");
        assert!(deflection < 1e-9, "{kind:?}: the falling structure deflects by {deflection}");
        if kind != ModelKind::Nonlinear {
            // The linear models' translation equation is their momentum's rate: it grows by the
            // weight's impulse, (40 + 6 + 2) kg g t, measured to 7.3e-11 of it.
            let linear = r.balances.and_then(|b| b.linear_momentum).expect("a free hub checks its momentum");
            assert!(linear.relative() < 1e-9 && linear.scale > 900.0, "{kind:?}: {linear:?}");
        }
    }
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    // Its momentum grows by the weight's impulse, (40 + 6 + 2) kg g t (measured to 7e-13 of
    // it), and its energy stays (to 1.2e-8 J of the 10 kJ it falls through).
    let balances = r.balances.unwrap();
    let (linear, energy) = (balances.linear_momentum.unwrap(), balances.energy.unwrap());
    assert!(linear.relative() < 1e-11 && linear.scale > 900.0 && energy.departure < 1e-6, "{balances:?}");
}

/// Small motions of a tree that is neither radial nor on the hub's axis: a 5 m beam rooted
/// 1 m out at 30 deg, a 3 m beam welded to its end at 120 deg, 2 kg at that tip, on a hub of
/// 20 kg m^2, under +-1 N m for 0.5 s each. The deflections are 1e-4 of the lengths and the spin
/// 1e-2 rad/s, so the nonlinear model (inertial frame, the hub angle bordering the nodes) must
/// give what the linear plant of `linearize` does (hub frame, the hub row from the Schur
/// complement of the held structure; its frequencies are the exact frequency equation's):
/// integrated exactly for the piecewise-constant torque against the nonlinear model at dt =
/// 2.5e-4, measured 9.9e-5 of the peak in the hub angle, 3.6e-4 and 5.5e-4 in the tips (the
/// step's error: 1.2e-3 to 4.8e-3 at dt = 1e-3, 4e-5 to 4e-4 at 1e-4); the bounds 3e-4, 1e-3,
/// 1.5e-3.
#[test]
fn small_motions_of_a_tree_are_those_of_the_linear_plant() {
    let tree = small_tree("[hub]\ninertia = 20.0\n");
    let (nonlinear, linear) = nonlinear_and_linear(&tree, &["hub_theta", "arm_end_v", "hand_end_v"]);
    for ((name, x), (y, bound)) in
        ["hub_theta", "arm_end_v", "hand_end_v"].iter().zip(&nonlinear).zip(linear.iter().zip([3e-4, 1e-3, 1.5e-3]))
    {
        let off = crate::common::max_abs_diff(x.iter().copied(), y) / peak(y);
        assert!(off < bound, "{name}: the nonlinear model is off the linear plant by {off} of its peak {}", peak(y));
    }
}

/// The tree of [`small_motions_of_a_tree_are_those_of_the_linear_plant`] with `hub` (its `[hub]`).
fn small_tree(hub: &str) -> String {
    "[[beam]]\nname = \"arm\"\nfrom = \"hub\"\nroot = [0.8660254037844386, 0.5]\nlength = 5.0\n\
     angle_deg = 30.0\nelements = 10\n[[beam]]\nname = \"hand\"\nfrom = \"arm\"\nlength = 3.0\n\
     angle_deg = 120.0\nelements = 6\n[[mass]]\nat = \"hand\"\nmass = 2.0\n"
        .to_owned()
        + hub
        + "[motion]\nprofile = \"torque\"\ntorque_steps = [[0.0, 1.0], [0.5, -1.0], [1.0, 0.0]]\n\
           [simulation]\nt_end = 3.0\ndt = 1.0e-4\nmodels = [\"nonlinear\"]\n[output]\nsample_dt = 0.01\n"
}

/// The nonlinear model's history of the columns `names` under the tree's +-1 N m, and the linear
/// plant's of `linearize` (the same outputs), integrated exactly over each 0.01 s sample for the
/// piecewise-constant torque (its other inputs zero).
fn nonlinear_and_linear(text: &str, names: &[&str]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let s = crate::common::scenario(text);
    let result = crate::common::run_scenario(text);
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    let plant = flexbeam::study::plant::linearize(&s, 0.0, None).unwrap();
    // The torque held over each sample's step, the plant's other inputs zero.
    let torque = plant.inputs.iter().position(|i| i == "hub_torque").unwrap();
    let inputs: Vec<(Vec<f64>, Vec<f64>)> = (0..r.times.len() - 1)
        .map(|k| {
            let mut u = vec![0.0; plant.inputs.len()];
            u[torque] = match k {
                k if k < 50 => 1.0,
                k if k < 100 => -1.0,
                _ => 0.0,
            };
            (u.clone(), u)
        })
        .collect();
    let row = |name: &str| plant.outputs.iter().position(|o| o == name).unwrap();
    let y = plant.response(0.01, &inputs, 1);
    let linear = names.iter().map(|name| y.iter().map(|y| y[row(name)]).collect()).collect();
    let columns = r.columns();
    let nonlinear =
        names.iter().map(|name| r.column(columns.iter().position(|c| c == name).unwrap()).unwrap()).collect();
    (nonlinear, linear)
}

/// The same tree on a hub of 30 kg floating free: the nonlinear model's small motions against
/// the floating plant of `linearize` (inputs the torque and the force on the hub centre, outputs
/// the centre's position too). Measured: 7.8e-5 of the peak in the hub angle, 5.6e-4 and 4.6e-4
/// in its centre's x and y, 3.9e-4 and 5.2e-4 in the tips (the step's error, as above); the
/// bounds about three times that. Held at its centre, the hub would not move at all.
#[test]
fn small_motions_of_a_tree_on_a_floating_hub_are_those_of_its_plant() {
    let tree = small_tree("[hub]\ninertia = 20.0\npivot = \"free\"\nmass = 30.0\n");
    let names = ["hub_theta", "hub_x", "hub_y", "arm_end_v", "hand_end_v"];
    let (nonlinear, linear) = nonlinear_and_linear(&tree, &names);
    for ((name, x), (y, bound)) in
        names.iter().zip(&nonlinear).zip(linear.iter().zip([3e-4, 1.5e-3, 1.5e-3, 1.2e-3, 1.5e-3]))
    {
        let off = crate::common::max_abs_diff(x.iter().copied(), y) / peak(y);
        assert!(off < bound, "{name}: the nonlinear model is off the floating plant by {off} of its peak {}", peak(y));
    }
    let s = crate::common::scenario(&tree);
    let plant = flexbeam::study::plant::linearize(&s, 0.0, None).unwrap();
    assert_eq!(plant.inputs, ["hub_force_x", "hub_force_y", "hub_torque"]);
    assert_eq!(plant.outputs[..4], ["hub_theta", "hub_omega", "hub_x", "hub_y"]);
}

/// The floating plant's force inputs: the tree on its free hub driven by a table whose force
/// and torque grow as lines from 0 (`F = c (2, -1) t` N, `tau = 0.2 c t` N m; a spline of a
/// line is that line), against the plant's response to the same ramps integrated exactly (`u`
/// and `u'` as states of the exponential). The force on the hub centre, off the centre of mass,
/// turns the tree as well as moving it. The nonlinear model departs from the plant by the
/// motion's second order: measured at c = 1e-2 (the hub turning 5.1e-4 rad, moving 2.6e-3 m),
/// 4.2e-5, 5.7e-5 and 6.1e-5 of the peaks in the hub angle, x and y, 5.3e-3 and 1.4e-2 in the
/// tips' deflections (1.8e-6 m against the hub's 2.6e-3 m of travel); ten times smaller at
/// c = 1e-3 in every one (9.97 to 10.01 times): the plant is the first order of the motion.
#[test]
fn a_force_on_a_floating_hub_moves_it_as_its_plant_says() {
    let dir = tempfile::tempdir().unwrap();
    let names = ["hub_theta", "hub_x", "hub_y", "arm_end_v", "hand_end_v"];
    let off = |c: f64| -> Vec<f64> {
        let rate = [2.0 * c, -c, 0.2 * c];
        let rows: String = (0..=6)
            .map(|k| 0.5 * k as f64)
            .map(|t| format!("{t},{},{},{}\n", rate[2] * t, rate[0] * t, rate[1] * t))
            .collect();
        std::fs::write(dir.path().join("drive.csv"), format!("t,torque,force_x,force_y\n{rows}")).unwrap();
        let text = small_tree("[hub]\ninertia = 20.0\npivot = \"free\"\nmass = 30.0\n")
            .replace("torque_steps = [[0.0, 1.0], [0.5, -1.0], [1.0, 0.0]]", "file = \"drive.csv\"");
        let file = dir.path().join("pushed.toml");
        std::fs::write(&file, &text).unwrap();
        let s = flexbeam::model::scenario::Scenario::from_file(&file).unwrap();
        let result = flexbeam::analysis::simulation::run(&s, &mut |_, _| {}).unwrap();
        let r = crate::common::response(&result, ModelKind::Nonlinear);
        let plant = flexbeam::study::plant::linearize(&s, 0.0, None).unwrap();
        assert_eq!(plant.inputs, ["hub_force_x", "hub_force_y", "hub_torque"]);
        // The ramps, linear over each sample's step, from 0.
        let inputs: Vec<(Vec<f64>, Vec<f64>)> = (0..r.times.len() - 1)
            .map(|k| (rate.map(|c| c * k as f64 * 0.01).to_vec(), rate.map(|c| c * (k + 1) as f64 * 0.01).to_vec()))
            .collect();
        let row = |name: &str| plant.outputs.iter().position(|o| o == name).unwrap();
        let y = plant.response(0.01, &inputs, 1);
        let linear: Vec<Vec<f64>> = names.iter().map(|name| y.iter().map(|y| y[row(name)]).collect()).collect();
        let columns = r.columns();
        names
            .iter()
            .zip(&linear)
            .map(|(name, y)| {
                let x = r.column(columns.iter().position(|c| c == name).unwrap()).unwrap();
                crate::common::max_abs_diff(x.iter().copied(), y) / peak(y)
            })
            .collect()
    };
    let (coarse, fine) = (off(1e-2), off(1e-3));
    for ((name, c), (f, bound)) in names.iter().zip(&coarse).zip(fine.iter().zip([2e-4, 2e-4, 2e-4, 1.5e-2, 3e-2])) {
        assert!(*c < bound, "{name}: the nonlinear model is off the floating plant by {c} of its peak");
        assert!(c / f > 8.0, "{name}: the difference falls only {} times with a ten times smaller push", c / f);
    }
}

/// A floating hub of 20 kg and 5 kg m^2 carrying the paper's 10 m beam (12 kg) along x, pushed
/// along the beam by `F(t)` (0 to 320 N in 1 s, down to -480 N at 6 s: the whole accelerates at
/// up to 10 m/s^2, which compresses the beam, then 15 m/s^2 the other way, which stretches it)
/// while a torque pulse (0.5 s up to 5 N m, 0.5 s down) sets it swinging laterally by 1.6 cm.
/// The frame's acceleration `a = R^T X''` is an unknown of the step; its axial load (`rho a L =
/// 120 N` at the root at 1 s, against `EI / L^2 = 140 N`) changes the beam's bending stiffness
/// by `a_j K_Gj` as it goes, and its changes within the step are what the held matrix's
/// corrections carry. The full model and the reduced one (6 modes with the correction modes)
/// follow the nonlinear model's tip to 1.5e-4 and 1.6e-4 of its peak: linear theory's own error
/// (the beam's axial strain, `rho a L^2 / 2EA` = 2e-5: it halves with the force, stays with the
/// swing's size, 1.2e-4 at a quarter of the step); the bound 5e-4. The conventional model
/// (`stiffening = false`) is 0.22 off, and so is a step that holds `a` where its matrix was
/// formed (0.24, planted by hand). The root's axial force is the beam's inertia, `-rho L a_x`
/// (at 1 s, 320 N on 32 kg), to 1e-3.
#[test]
fn a_push_along_a_floating_beam_stiffens_it_as_it_accelerates() {
    let dir = tempfile::tempdir().unwrap();
    let rows: String = (0..=12)
        .map(|k| {
            let t = 0.5 * k as f64;
            let torque = if k == 1 { 5.0 } else { 0.0 };
            let force = if t <= 1.0 { 320.0 * t } else { 320.0 - 160.0 * (t - 1.0) };
            format!("{t},{torque},{force},0\n")
        })
        .collect();
    std::fs::write(dir.path().join("push.csv"), format!("t,torque,force_x,force_y\n{rows}")).unwrap();
    let text = "[[beam]]\nfrom = \"hub\"\nroot = [0.0, 0.0]\nlength = 10.0\nangle_deg = 0.0\nelements = 10\n\
                [hub]\ninertia = 5.0\npivot = \"free\"\nmass = 20.0\n[motion]\nprofile = \"torque\"\nfile = \"push.csv\"\n\
                [simulation]\nt_end = 6.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\nmodes = 6\n\
                correction_modes = true\n[output]\nsample_dt = 0.01\n";
    let run = |text: &str| {
        let file = dir.path().join("push.toml");
        std::fs::write(&file, text).unwrap();
        let s = flexbeam::model::scenario::Scenario::from_file(&file).unwrap();
        flexbeam::analysis::simulation::run(&s, &mut |_, _| {}).unwrap()
    };
    let result = run(text);
    let nonlinear = crate::common::response(&result, ModelKind::Nonlinear);
    let tip: Vec<f64> = nonlinear.lateral(0).collect();
    assert!(peak(&tip) > 0.01, "the beam swings by {} m only", peak(&tip));
    for kind in [ModelKind::Full, ModelKind::Reduced] {
        let r = crate::common::response(&result, kind);
        assert_eq!(r.status, Status::Ok);
        let off = crate::common::max_abs_diff(r.lateral(0), &tip) / peak(&tip);
        assert!(off < 5e-4, "{kind:?}: the tip is off the nonlinear model's by {off} of its peak");
    }
    // At 1 s: N = -rho L a_x, a_x = F cos(theta) / m_t in the beam's axes.
    let columns = nonlinear.columns();
    let at = nonlinear.times.iter().position(|t| (t - 1.0).abs() < 1e-9).unwrap();
    let [normal, theta] = ["beam1_root_N", "hub_theta"].map(|c| {
        let j = columns.iter().position(|n| n == c).unwrap_or_else(|| panic!("no column {c}: {columns:?}"));
        nonlinear.column(j).unwrap()[at]
    });
    let expected = -12.0 * 320.0 * theta.cos() / 32.0;
    assert!((normal / expected - 1.0).abs() < 1e-3, "the root's axial force is {normal} N, not {expected} N");
    // Without the acceleration's stiffening the swing is another.
    let plain = run(&text.replace("correction_modes = true\n", "correction_modes = true\nstiffening = false\n"));
    let r = crate::common::response(&plain, ModelKind::Full);
    let off = crate::common::max_abs_diff(r.lateral(0), &tip) / peak(&tip);
    assert!(off > 0.1, "the conventional model is only {off} off the nonlinear model");
}

/// The shipped spacecraft slew (scenarios/spacecraft_slew.toml): a bus of 200 kg m^2 and two
/// 8 m panels rooted 1 m out on either side, +-50 N m for 4 s each. Once the torque stops, the
/// angular momentum is zero and the rigid rotation stands at `tau t_1^2 / J_t`, `J_t = 200 +
/// 2 rho ((L + r)^3 - r^3) / 3 = 782.4 kg m^2`, with the bus swinging about it as the panels
/// vibrate (+-1e-3 rad): its mean over the 12 s of coasting is that angle, measured to 1.2e-5
/// (the bound 1e-4: the swing's unfinished cycles), and so is the linear models'. Its energy and angular momentum balances hold
/// to 8.5e-8 and 5.2e-8 of the torque's work and impulse, with 2 Newton iterations a step. The panels, mirror images, deflect
/// alike in their own axes, to Newton's tolerance.
#[test]
fn the_shipped_spacecraft_slew_ends_where_a_rigid_one_does() {
    let result = shipped("spacecraft_slew.toml");
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    let j_t = 200.0 + 2.0 * 1.2 * (9.0_f64.powi(3) - 1.0) / 3.0;
    let rigid = 50.0 * 16.0 / j_t;
    for kind in ModelKind::ALL {
        let mean = coasting_angle(crate::common::response(&result, kind), 8.0);
        assert!((mean / rigid - 1.0).abs() < 1e-4, "{kind:?}: the bus coasts at {mean} rad on average, rigid {rigid}");
    }
    // The linear models hold one S(t) for the whole run, and a step takes one correction but
    // where it measures the contraction again (every 8th step, and where the one it measured
    // leaves too much): measured 1.14 (full) and 1.13 (reduced) a step.
    for kind in [ModelKind::Full, ModelKind::Reduced] {
        let stats = crate::common::response(&result, kind).stats;
        let iterations = stats.newton_iterations;
        assert!(stats.factorisations == 1 && (stats.steps..=stats.steps * 6 / 5).contains(&iterations), "{stats:?}");
    }
    let balances = r.balances.unwrap();
    assert!(balances.energy.unwrap().relative() < 1e-6 && balances.angular_momentum.unwrap().relative() < 1e-6);
    // The hub's row of Newton's matrix is its derivative: the held matrix serves the whole run
    // but for the restarts at the two switches, and each step converges in its first correction
    // (a second confirms it), as on a prescribed slew (BENCHMARKS.md).
    assert!(r.stats.factorisations <= 3 && r.stats.newton_iterations <= 2 * r.stats.steps, "{:?}", r.stats);
    let mirror = crate::common::max_abs_diff(r.lateral(0), &r.lateral(1).collect::<Vec<_>>());
    assert!(mirror < 1e-9 && peak(&r.lateral(0).collect::<Vec<_>>()) > 0.04, "the panels differ by {mirror} m");
}

/// The shipped free-floating spacecraft (scenarios/spacecraft_free_slew.toml): the bus of
/// spacecraft_slew (200 kg m^2, here 150 kg and nothing holding it), its two 8 m panels, and a 4 m
/// boom with 3 kg at its tip. Coasting after the +-50 N m, the spacecraft turns about its centre
/// of mass by `tau t_1^2 / J_C`, `J_C = J_O - M c^2 = 907 - 29.4^2 / 177 = 902.12 kg m^2` (the
/// boom's first moment 4.8 * 3 + 3 * 5 = 29.4 kg m off the bus's centre, M = 177 kg), with the
/// bus swinging about that as the panels vibrate: the coasting mean, measured 3.8e-5 off (the
/// bound 2e-4: the swing's unfinished cycles; the linear models' too); the bus centre on the circle `c - R(theta) c`
/// about the centre of mass to 8e-4 m (the panels' and boom's vibration moves their own centre
/// of mass: 0.6 % of the 0.14 m the bus travels; the bound 3e-3). Its
/// balances hold to 1.5e-7 (energy), 7.6e-8 (angular momentum) and 7.3e-6 (linear momentum,
/// against the bus's), in 2 Newton iterations a step.
#[test]
fn the_shipped_free_spacecraft_turns_about_its_centre_of_mass() {
    let result = shipped("spacecraft_free_slew.toml");
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    let (first_moment, m_total) = (4.8 * 3.0 + 3.0 * 5.0, 177.0);
    let j_c = 200.0 + 2.0 * 1.2 * (9.0_f64.powi(3) - 1.0) / 3.0 + 1.2 * (125.0 - 1.0) / 3.0 + 75.0
        - first_moment * first_moment / m_total;
    let rigid = 50.0 * 16.0 / j_c;
    for kind in ModelKind::ALL {
        let mean = coasting_angle(crate::common::response(&result, kind), 8.0);
        assert!((mean / rigid - 1.0).abs() < 2e-4, "{kind:?}: the bus coasts at {mean} rad on average, rigid {rigid}");
    }
    // The linear models' translation equation is their linear momentum's rate: kept to 5.9e-6
    // (full) and 2.3e-5 (reduced) of the bus's, Newmark's O(dt^2) on the turning `R s`. The
    // bus centre's share of the stopping test is read over the structure's length: 1.30 (full)
    // and 1.19 (reduced) corrections a step, 1.47 and 1.59 were it read times the length.
    for kind in [ModelKind::Full, ModelKind::Reduced] {
        let stats = crate::common::response(&result, kind).stats;
        assert!((stats.steps..=stats.steps * 7 / 5).contains(&stats.newton_iterations), "{kind:?}: {stats:?}");
        let balances = crate::common::response(&result, kind).balances.unwrap();
        let linear = balances.linear_momentum.expect("a free hub checks its linear momentum");
        assert!(linear.relative() < 1e-4 && linear.scale > 1.0 && balances.energy.is_none(), "{kind:?}: {balances:?}");
    }
    let theta = hub(r, 0);
    let c = first_moment / m_total;
    let (x, y) = (hub(r, 3), hub(r, 4));
    let wander = theta.iter().zip(x.iter().zip(&y)).fold(0.0_f64, |w, (theta, (x, y))| {
        let (s, co) = theta.sin_cos();
        w.max((x - c * s).hypot(y - c * (1.0 - co)))
    });
    assert!(wander < 3e-3 && peak(&x) > 0.1, "the bus centre leaves the circle by {wander} m");
    let balances = r.balances.unwrap();
    let relative =
        [balances.energy, balances.angular_momentum, balances.linear_momentum].map(|b| b.unwrap().relative());
    assert!(relative[0] < 1e-6 && relative[1] < 1e-6 && relative[2] < 3e-5, "{balances:?}");
    assert!(r.stats.newton_iterations <= 2 * r.stats.steps + 20, "{:?}", r.stats);
}

/// A servo holding its hub against a constant disturbance: a 5 m beam rooted 0.5 m out on a
/// light hub in a vertical plane, at 30 deg with gravity turned with it (9.81 m/s^2 across the
/// beam, so that both its components act), 3 kg at its root, the PD servo (kp = 2000 N m/rad) tracking a
/// hub at rest. Once the motion has died out (5 % damping), the servo's torque `-kp theta`
/// carries the weight moment about the pivot, `M = rho g int X ds + m g r cos(theta)`, X the
/// horizontal position of the sagging beam turned by theta: with the cantilever's static sag
/// v(s) under `q = rho g cos(theta)` and its foreshortening `u = -1/2 int v'^2`, `X = (r + s + u)
/// cos(theta) - v sin(theta)`. Solved by fixed point; the rigid beam's closed form is 8e-4 off
/// it. Measured 1.3e-6 apart (the sag's own higher orders, `(v/L)^2`); the bound 1e-5.
#[test]
fn a_servo_holds_its_hub_against_a_constant_disturbance() {
    let text =
        "[[beam]]\nfrom = \"hub\"\nroot = [0.4330127018922193, 0.25]\nlength = 5.0\nangle_deg = 30.0\nelements = 10\n\
                [[mass]]\nat = \"beam1\"\ns = 0.0\nmass = 3.0\n[hub]\ninertia = 5.0\n[motion]\n\
                profile = \"servo\"\nkp = 2000.0\nkd = 400.0\n[motion.reference]\nprofile = \"none\"\n\
                [environment]\ngravity = [4.905, -8.495709211102033]\n[damping]\nratio = 0.05\n\
                [simulation]\nt_end = 20.0\ndt = 1.0e-3\nmodels = [\"nonlinear\"]\n[output]\nsample_dt = 0.01\n";
    let result = crate::common::run_scenario(text);
    let response = crate::common::response(&result, ModelKind::Nonlinear);
    let (rho, g, l, kp, r, m_root) = (1.2, 9.81, 5.0, 2000.0, 0.5, 3.0);
    let ei = flexbeam::model::structure::Material::PAPER.ei();
    let moment = |theta: f64| {
        let q = rho * g * theta.cos();
        let n = 20_000;
        let h = l / n as f64;
        let (mut u, mut integral, mut last) = (0.0, 0.0, 0.0_f64);
        for k in 0..=n {
            let s = k as f64 * h;
            let v = -q * s * s * (6.0 * l * l - 4.0 * l * s + s * s) / (24.0 * ei);
            let slope = -q * s * (3.0 * l * l - 3.0 * l * s + s * s) / (6.0 * ei);
            if k > 0 {
                u -= 0.25 * h * (slope * slope + last * last);
            }
            last = slope;
            let x = (r + s + u) * theta.cos() - v * theta.sin();
            integral += if k == 0 || k == n { 0.5 * h * x } else { h * x };
        }
        rho * g * integral + m_root * g * r * theta.cos()
    };
    let mut theta = 0.0;
    for _ in 0..60 {
        theta = -moment(theta) / kp;
    }
    let last = response.hub.last().unwrap();
    assert!((last[0] / theta - 1.0).abs() < 1e-5, "the hub holds at {} rad, the closed form at {theta}", last[0]);
    assert!((last[2] / moment(theta) - 1.0).abs() < 1e-5 && last[1].abs() < 1e-9, "{last:?}");
}

/// The shipped robot arm (scenarios/robot_arm_servo.toml): a PD servo saturating at 120 N m
/// tracks a 90 deg slew of a 5 m link with a payload. The torque never exceeds the limit and
/// reaches it; the hub overshoots the reference (the saturated servo lags, then catches up) and
/// settles on 90 deg: 5 s after the slew ends it is within 1e-6 rad of it, the rate within 1e-5
/// rad/s (measured 3e-7 and 4e-7); the tip is still (the link's 2 % damping). The damping's
/// mass-proportional part drags the link towards the hub frame, and pushes the hub back: the
/// angular momentum changes by the servo's impulse to 2.4e-5 of it (generalized-alpha's
/// accelerations lag the torque by `(1/2 - alpha_f) dt`; taken up by nothing, the drag put it
/// 3.2e-3 off). Damped, the run writes no energy balance.
#[test]
fn the_shipped_servo_tracks_its_slew_and_settles() {
    let result = shipped("robot_arm_servo.toml");
    // The servo's stiffness in the hub's row of the linear models' held matrix keeps it for the
    // whole run: measured 1.43 (full) and 1.08 (reduced) corrections a step; with its sign
    // wrong, 3177 factorisations and 2.07.
    for kind in [ModelKind::Full, ModelKind::Reduced] {
        let stats = crate::common::response(&result, kind).stats;
        let iterations = stats.newton_iterations;
        assert!(stats.factorisations == 1 && (stats.steps..=stats.steps * 3 / 2).contains(&iterations), "{stats:?}");
    }
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    let torque = hub(r, 2);
    assert!(peak(&torque) <= 120.0 && torque.iter().any(|tau| tau.abs() == 120.0), "{}", peak(&torque));
    let last = r.hub.last().unwrap();
    let right = std::f64::consts::FRAC_PI_2;
    assert!((last[0] - right).abs() < 1e-6 && last[1].abs() < 1e-5, "{last:?}");
    assert!(hub(r, 0).iter().fold(0.0_f64, |m, x| m.max(*x)) > right + 0.05, "a saturated servo overshoots");
    assert!(r.lateral(0).last().unwrap().abs() < 1e-5);
    let balances = r.balances.unwrap();
    assert!(balances.energy.is_none() && balances.angular_momentum.unwrap().relative() < 1e-4, "{balances:?}");
}

/// tests/data/servo_slew_5m.csv (Exudyn's geometrically exact beam, 32 elements, made by
/// bench/servo_reference.py): the shipped robot arm undamped, its servo saturating at 120 N m
/// while it tracks a 90 deg slew. The nonlinear model at 10 elements and dt = 2.5e-4 s (converged
/// to 1e-5 in the step: dt 1e-4 moves nothing more) is off it by 1.9e-5 of the peak hub angle,
/// 4.0e-4 of the rate, 1.2e-3 of the torque and 8.6e-4 of the tip deflection, about the
/// reference's own error (its mesh's and its step's: tests/data/README.md). The bounds are about
/// twice the reference's error: 1e-4, 1e-3, 3e-3, 2.5e-3. The linear models (the tip swings by
/// 1.3 % of the arm) are as close: 1.5e-5, 4.4e-4, 1.4e-3 and 9.6e-4 (full), 1.7e-5, 4.2e-4,
/// 1.5e-3 and 9.3e-4 (3 modes); the same bounds.
#[test]
fn a_servo_slew_follows_the_independent_reference() {
    let path = std::path::Path::new(crate::common::REPO).join("scenarios/robot_arm_servo.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let undamped: String = text
        .lines()
        .filter(|l| !l.starts_with("[damping]") && !l.starts_with("ratio"))
        .map(|l| if l.starts_with("dt = ") { "dt = 2.5e-4\n".to_owned() } else { format!("{l}\n") })
        .collect();
    assert!(!undamped.contains("[damping]") && undamped.contains("dt = 2.5e-4"), "the shipped file changed");
    assert!(undamped.contains("models = [\"full\", \"reduced\", \"nonlinear\"]"), "the shipped file changed");
    let result = crate::common::run_scenario(&undamped);
    let reference = crate::common::reference("servo_slew_5m.csv");
    for (kind, bounds) in [
        (ModelKind::Nonlinear, [1e-4, 1e-3, 3e-3, 2.5e-3]),
        (ModelKind::Full, [1e-4, 1e-3, 3e-3, 2.5e-3]),
        (ModelKind::Reduced, [1e-4, 1e-3, 3e-3, 2.5e-3]),
    ] {
        let r = crate::common::response(&result, kind);
        assert_eq!(r.times.len(), reference["t"].len());
        let cases =
            [("theta", hub(r, 0)), ("omega", hub(r, 1)), ("torque", hub(r, 2)), ("tip_v", r.lateral(0).collect())];
        for ((name, ours), bound) in cases.into_iter().zip(bounds) {
            let off = crate::common::max_abs_diff(ours.into_iter(), &reference[name]) / peak(&reference[name]);
            assert!(off < bound, "{kind:?} {name}: off by {off} of its peak");
        }
    }
}

/// A torque table (`profile = "torque"` with `file`, columns t and torque): the stiff structure of
/// `a_rigid_structure_turns_as_one_body` under a torque growing as `tau = c t` (a spline of a
/// line is that line) turns as `theta = c t^3 / (6 J_t)`; measured within 6.0e-6 of the angle at
/// 6 s (the stiff beam's swing, as above). A table and steps together are refused, naming the key.
#[test]
fn a_torque_table_drives_the_hub() {
    let dir = tempfile::tempdir().unwrap();
    let rows: String = (0..=12).map(|k| format!("{},{}\n", 0.5 * k as f64, 10.0 * k as f64)).collect();
    std::fs::write(dir.path().join("torque.csv"), format!("t,torque\n{rows}")).unwrap();
    let text =
        "[[beam]]\nfrom = \"hub\"\nroot = [0.6, 0.8]\nlength = 10.0\nangle_deg = 143.13010235415598\nelements = 10\n\
                [material]\nyoungs_modulus = 7.0e16\n[[mass]]\nat = \"beam1\"\nmass = 5.0\n\
                [[mass]]\nat = \"beam1\"\ns = 0.0\nmass = 10.0\ninertia = 2.0\n[hub]\ninertia = 50.0\n[motion]\n\
                profile = \"torque\"\nfile = \"torque.csv\"\n\
                [simulation]\nt_end = 6.0\ndt = 1.0e-3\nmodels = [\"nonlinear\"]\n[output]\nsample_dt = 0.01\n";
    let file = dir.path().join("table.toml");
    std::fs::write(&file, text).unwrap();
    let s = flexbeam::model::scenario::Scenario::from_file(&file).unwrap();
    let result = flexbeam::analysis::simulation::run(&s, &mut |_, _| {}).unwrap();
    let r = crate::common::response(&result, ModelKind::Nonlinear);
    let j_t = 50.0 + 1.2 * (10.0 + 1000.0 / 3.0) + 5.0 * 101.0 + 10.0 + 2.0;
    let theta = hub(r, 0);
    let last = 20.0 * 216.0 / (6.0 * j_t);
    let off = r.times.iter().zip(&theta).map(|(t, x)| (x - 20.0 * t.powi(3) / (6.0 * j_t)).abs()).fold(0.0, f64::max);
    assert!(off < 3e-5 * last, "the hub angle is off c t^3 / (6 J_t) by {off} rad of {last}");
    assert!((hub(r, 2)[300] - 60.0).abs() < 1e-9, "the torque written at 3 s: {}", hub(r, 2)[300]);
    std::fs::write(&file, text.replace("file = \"torque.csv\"", "file = \"torque.csv\"\ntorque_steps = [[0.0, 1.0]]"))
        .unwrap();
    let e = flexbeam::model::scenario::Scenario::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("motion.file") && e.contains("not both"), "{e}");
}

/// The plant about a steady spin (`linearize --omega W`, the hybrid equations linearised about
/// their steady deflection): the paper's 10 m beam rooted 1 m out at 30 deg to the radius (so
/// that the spin bends it, and a change of spin pushes it sideways) on a hub of 50 kg m^2, spun
/// up by 60 N m for 9 s to 0.954 rad/s, its vibration damped out (5 % at the two lowest
/// frequencies) by 25 s, then pushed by +-0.5 N m for 2 s. Each model's response to the push
/// (half the difference of its two runs: the push's second order cancels) against the plant's
/// at that model's coasting spin, integrated exactly over each sample. The full model's, whose
/// equations the plant linearises, measured 8.1e-6 and 1.6e-5 off it in the hub rate and the
/// tip deflection (the bound 1e-4); the nonlinear model's 8.8e-4 and 1.9e-3 (the first-order
/// equations' own departure at a deflection of 0.5 % of the beam, the full model's too; the
/// bound 3e-3); the plant at rest is 9.5e-3 and 0.15 off the nonlinear model. Left out, each
/// coupling term of the plant puts it that far off the full model: the spin rate's lateral push
/// `2 omega g_s` 2.3e-2 and 0.18, its trim `(K_G - M_t) q_s` 3.8e-3 in the tip, the hub row's
/// `2 omega f_w^T` 2.9e-2 and 6.4e-2, the deflected `b_s` 1.6e-3, `J_s` 1.1e-3. The Coriolis
/// `2 omega G` acts along the beam, on its stiff axial motion, and shows in neither (the right
/// angle's test below sees it).
/// The plant on the hub's rotation and the spinning structure's lowest modes (`--modes k`)
/// converges to the full one: measured off the full model, 3.4e-3 and 3.9e-3 on 2 modes, 1.1e-4
/// and 9.2e-5 on 4 (bound 2e-4), 1.3e-5 and 3.9e-5 on 8.
#[test]
fn small_motions_about_a_spin_are_those_of_the_spinning_plant() {
    let beam = "[[beam]]\nfrom = \"hub\"\nroot = [1.0, 0.0]\nlength = 10.0\nangle_deg = 30.0\nelements = 10\n";
    let [linearised, reference, at_rest, modal] = pushed_at_spin(beam, 60.0, "beam1_end_v", 4);
    assert!(modal[0] < 2e-4 && modal[1] < 2e-4, "the plant on 4 modes is off the full model by {modal:?}");
    assert!(linearised[0] < 1e-4 && linearised[1] < 1e-4, "the plant is off the full model by {linearised:?}");
    assert!(reference[0] < 3e-3 && reference[1] < 3e-3, "the plant is off the nonlinear model by {reference:?}");
    assert!(at_rest[0] > 5e-3 && at_rest[1] > 0.1, "the plant at rest is only {at_rest:?} off");
}

/// The same for the paper's 10 m + 2 m right angle (10 + 2 elements) on the hub's centre, spun
/// up by 40 N m for 9 s to 0.52 rad/s, where the Coriolis term `2 omega G` acts: the 2 m beam's
/// bending is radial, and its Coriolis force along it bends the 10 m beam. Measured in the hub
/// rate and the joint's deflection: the full model 2.0e-6 and 1.5e-6 off the plant, the
/// nonlinear model 4.1e-4 and 4.5e-4 (bound 1e-3); the plant with the Coriolis term left out (by
/// hand) is 9.8e-4 and 3.9e-3 off the full model and 6.3e-4 and 3.6e-3 off the nonlinear one.
/// On 3, 6 and 10 modes the plant is 8.0e-4 and 6.8e-4, 4.2e-6 and 2.3e-6 (bound 1e-5), 2.5e-6
/// and 1.8e-6 off the full model.
#[test]
fn small_motions_of_a_right_angle_about_a_spin_see_its_coriolis_term() {
    let beams = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 10\n\
                 [[beam]]\nlength = 2.0\nangle_deg = -90.0\nelements = 2\n";
    let [linearised, reference, _, modal] = pushed_at_spin(beams, 40.0, "beam1_end_v", 6);
    assert!(modal[0] < 1e-5 && modal[1] < 1e-5, "the plant on 6 modes is off the full model by {modal:?}");
    assert!(linearised[0] < 1e-4 && linearised[1] < 1e-4, "the plant is off the full model by {linearised:?}");
    assert!(reference[0] < 1e-3 && reference[1] < 1e-3, "the plant is off the nonlinear model by {reference:?}");
}

/// On all its modes the plant about a spin is the full one in other coordinates: its Markov
/// parameters `C A^k B`, which no basis changes, agree with the full plant's to round-off (the
/// 30-degree beam of the test above, damped, at 0.95 rad/s).
#[test]
fn the_spinning_plant_on_all_its_modes_is_the_full_plant() {
    let text = "[[beam]]\nfrom = \"hub\"\nroot = [1.0, 0.0]\nlength = 10.0\nangle_deg = 30.0\nelements = 10\n\
                [hub]\ninertia = 50.0\n[motion]\nprofile = \"torque\"\ntorque_steps = [[0.0, 1.0]]\n\
                [damping]\nratio = 0.05\n[simulation]\nt_end = 1.0\nmodels = [\"full\"]\n";
    let s = crate::common::scenario(text);
    let full = flexbeam::study::plant::linearize(&s, 0.95, None).unwrap();
    let modal = flexbeam::study::plant::linearize(&s, 0.95, Some(30)).unwrap();
    assert_eq!((modal.a.nrows(), modal.outputs.clone()), (full.a.nrows(), full.outputs.clone()));
    let mut powers = (full.b.clone(), modal.b.clone());
    for k in 0..6 {
        for (i, name) in full.outputs.iter().enumerate() {
            let (x, y) = ((full.c.row(i) * &powers.0)[0], (modal.c.row(i) * &powers.1)[0]);
            let scale = (full.c.row(1) * &powers.0)[0].abs();
            assert!((x - y).abs() <= 1e-9 * (x.abs() + scale), "C A^{k} B of {name}: {x} full, {y} modal");
        }
        powers = (&full.a * &powers.0, &modal.a * &powers.1);
    }
}

/// `beams` on a hub of 50 kg m^2 spun up by `torque` N m for 9 s, its vibration damped out (5 %
/// at the two lowest frequencies) by 25 s, then pushed by +-0.5 N m for 2 s: how far the plant at
/// the coasting spin is off the full model's response to the push, off the nonlinear model's,
/// (at rest) off the nonlinear model's, and (on `modes` modes) off the full model's, each in the
/// hub rate and `point`'s deflection, over their peaks. A model's response is half the difference of its two runs pushed either way (the
/// push's second order cancels); the plant's is integrated exactly over each sample.
fn pushed_at_spin(beams: &str, torque: f64, point: &str, modes: usize) -> [[f64; 2]; 4] {
    let text = |steps: &str| {
        format!(
            "{beams}[hub]\ninertia = 50.0\n[motion]\nprofile = \"torque\"\ntorque_steps = {steps}\n[damping]\nratio = 0.05\n\
             [simulation]\nt_end = 35.0\ndt = 2.5e-4\nmodels = [\"full\", \"nonlinear\"]\n[output]\nsample_dt = 0.01\n"
        )
    };
    let base = text(&format!("[[0.0, {torque:?}], [9.0, 0.0]]"));
    let push = |tau: f64| text(&format!("[[0.0, {torque:?}], [9.0, 0.0], [25.0, {tau}], [27.0, 0.0]]"));
    let runs = [push(-0.5), push(0.5)].map(|t| crate::common::run_scenario(&t));
    let start = 2500;
    let k = crate::common::response(&runs[0], ModelKind::Full).points.iter().position(|p| format!("{p}_v") == point);
    let k = k.unwrap_or_else(|| panic!("no point {point}"));
    // The push's response in `kind` (hub rate, the point), and that model's spin when it starts.
    let pushed = |kind: ModelKind| {
        let [r0, r1] = [0, 1].map(|j| crate::common::response(&runs[j], kind));
        let spin = r0.hub[start][1];
        let mean = r0.hub[start..].iter().zip(&r1.hub[start..]).map(|(a, b)| 0.5 * (a[1] + b[1]));
        assert!(mean.fold(0.0_f64, |m, w| m.max((w / spin - 1.0).abs())) < 1e-4, "{kind:?}: the spin is not steady");
        let difference =
            |a: Vec<f64>, b: Vec<f64>| -> Vec<f64> { a.iter().zip(&b).map(|(a, b)| 0.5 * (a - b)).collect() };
        let rate = |r: &Response| -> Vec<f64> { r.hub[start..].iter().map(|h| h[1]).collect() };
        let deflection = |r: &Response| -> Vec<f64> { r.lateral(k).skip(start).collect() };
        ([difference(rate(r1), rate(r0)), difference(deflection(r1), deflection(r0))], spin)
    };
    let off = |omega: f64, modes: Option<usize>, response: &[Vec<f64>; 2]| {
        let plant = flexbeam::study::plant::linearize(&crate::common::scenario(&base), omega, modes).unwrap();
        let n = plant.a.nrows();
        match modes {
            None => assert_eq!(
                (&plant.states[..3], &plant.states[n / 2 - 1]),
                (&["node1_u", "node1_v", "node1_phi"].map(str::to_owned)[..], &"hub_theta".to_owned())
            ),
            Some(k) => assert_eq!((&plant.states[..2], n), (&["rigid", "mode1"].map(str::to_owned)[..], 2 * (k + 1))),
        }
        let row = |name: &str| plant.outputs.iter().position(|o| o == name).unwrap();
        let inputs: Vec<(Vec<f64>, Vec<f64>)> = (0..response[0].len() - 1)
            .map(|j| if j < 200 { (vec![0.5], vec![0.5]) } else { (vec![0.0], vec![0.0]) })
            .collect();
        let y = plant.response(0.01, &inputs, 1);
        let linear = [row("hub_omega"), row(point)].map(|i| y.iter().map(|y| y[i]).collect::<Vec<f64>>());
        [0, 1].map(|j| crate::common::max_abs_diff(linear[j].iter().copied(), &response[j]) / peak(&response[j]))
    };
    let ((full, full_spin), (nonlinear, spin)) = (pushed(ModelKind::Full), pushed(ModelKind::Nonlinear));
    assert!(peak(&nonlinear[1]) > 1e-4, "the push hardly moves {point}: {}", peak(&nonlinear[1]));
    [
        off(full_spin, None, &full),
        off(spin, None, &nonlinear),
        off(0.0, None, &nonlinear),
        off(full_spin, Some(modes), &full),
    ]
}

/// Two 2 m arms rooted 0.5 m either side of a fixed pivot (not radial), hanging, 5 kg at each
/// end, on a hub of 0.1 kg m^2 under gravity: the weight turns with the hub and holds it as a
/// pendulum, `J_p w^2 = g . s` (s the first moment about the pivot; 2.201448 rad/s were the arms
/// rigid), which `modes` and the plant of `linearize` find to 7e-6 and 9e-6 (the arms' own
/// flexibility; bound 2e-5), with the arms' modes stiffened by their tension (30.807 rad/s, 30.708
/// without gravity). The nonlinear model from the static start, under +-1 N m for 0.5 s each,
/// follows the plant (exactly integrated) to 6.6e-5 of the peak in the hub angle and 3.7e-3 in
/// the arms' ends at dt 1e-4 (the step's error: 2.6e-4 and 1.4e-2 at 2.5e-4); the bounds three
/// times that. The plant's frequencies are the modes' (to 1e-5: its deflected borders); the arms'
/// mirror mode, which puts no torque on the hub, is the one the prescribed motion's modes give
/// for arms on a hub held still; a servo adds its kp to `g . s` (2.1e-4 off the rigid arms' at
/// kp = 100 N m/rad). A free hub falls instead: its plant is the plant without gravity, to the
/// bit (in free fall gravity does not act on motions relative to the fall).
#[test]
fn a_hub_hanging_under_gravity_swings_as_a_pendulum() {
    let arms = "[[beam]]\nname = \"left\"\nfrom = \"hub\"\nroot = [-0.5, 0.0]\nlength = 2.0\nangle_deg = -90.0\n\
                elements = 4\n[[beam]]\nname = \"right\"\nfrom = \"hub\"\nroot = [0.5, 0.0]\nlength = 2.0\n\
                angle_deg = -90.0\nelements = 4\n[[mass]]\nat = \"left\"\nmass = 5.0\n[[mass]]\nat = \"right\"\n\
                mass = 5.0\n[material]\nyoungs_modulus = 7.0e10\n[environment]\ngravity = [0.0, -9.81]\n\
                [initial]\nstate = \"static\"\n";
    let text = arms.to_owned()
        + "[hub]\ninertia = 0.1\n[motion]\nprofile = \"torque\"\ntorque_steps = [[0.0, 1.0], [0.5, -1.0], [1.0, 0.0]]\n\
           [simulation]\nt_end = 3.0\ndt = 1.0e-4\nmodels = [\"nonlinear\"]\n[output]\nsample_dt = 0.01\n";
    let s = crate::common::scenario(&text);
    let (l, rho, m): (f64, f64, f64) = (2.0, 1.2, 5.0);
    let first_moment = 9.81 * 2.0 * (rho * l * l / 2.0 + m * l);
    let inertia = 0.1 + 2.0 * (rho * (0.25 * l + l * l * l / 3.0) + m * (0.25 + l * l));
    let pendulum = (first_moment / inertia).sqrt();
    let modes = flexbeam::study::compare::campbell(&s, &[0.0], 3).unwrap();
    let w = modes.stiffened[0].without_coriolis[0];
    let plant = flexbeam::study::plant::linearize(&s, 0.0, None).unwrap();
    let eigen = plant.a.clone().complex_eigenvalues();
    let w_plant = eigen.iter().map(|z| z.im.abs()).filter(|w| *w > 1e-6).fold(f64::INFINITY, f64::min);
    for (what, w) in [("modes", w), ("plant", w_plant)] {
        assert!((w / pendulum - 1.0).abs() < 2e-5, "{what}: {w} rad/s, the pendulum's {pendulum}");
    }
    let names = ["hub_theta", "left_end_v", "right_end_v"];
    let (nonlinear, linear) = nonlinear_and_linear(&text, &names);
    for ((name, x), (y, bound)) in names.iter().zip(&nonlinear).zip(linear.iter().zip([2e-4, 1e-2, 1e-2])) {
        let off = crate::common::max_abs_diff(x.iter().copied(), y) / peak(y);
        assert!(off < bound, "{name}: the nonlinear model is off the plant by {off} of its peak {}", peak(y));
    }
    // The same turned by 30 deg with its gravity: the same pendulum and arms (measured 2.7e-9
    // apart: the dense eigensolver's round-off against the axial stiffness).
    let (sin, cos) = 30f64.to_radians().sin_cos();
    let turned = text
        .replace("root = [-0.5, 0.0]", &format!("root = [{:?}, {:?}]", -0.5 * cos, -0.5 * sin))
        .replace("root = [0.5, 0.0]", &format!("root = [{:?}, {:?}]", 0.5 * cos, 0.5 * sin))
        .replace("angle_deg = -90.0", "angle_deg = -60.0")
        .replace("gravity = [0.0, -9.81]", &format!("gravity = [{:?}, {:?}]", 9.81 * sin, -9.81 * cos));
    let turned_scene = crate::common::scenario(&turned);
    let turned = flexbeam::study::compare::campbell(&turned_scene, &[0.0], 3).unwrap();
    for (a, b) in turned.stiffened[0].without_coriolis.iter().zip(&modes.stiffened[0].without_coriolis) {
        assert!((a / b - 1.0).abs() < 1e-7, "turned by 30 deg: {a} rad/s against {b}");
    }
    // The plant's frequencies are the modes' (the same scene, the turned one too).
    let plant_frequencies = |s: &flexbeam::model::scenario::Scenario| {
        let a = flexbeam::study::plant::linearize(s, 0.0, None).unwrap().a;
        let mut w: Vec<f64> = a.complex_eigenvalues().iter().map(|z| z.im.abs()).filter(|w| *w > 1e-6).collect();
        w.sort_by(f64::total_cmp);
        w.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-9);
        w
    };
    for (scene, spectrum) in [(&s, &modes), (&turned_scene, &turned)] {
        let w = plant_frequencies(scene);
        for (a, b) in w.iter().zip(&spectrum.stiffened[0].without_coriolis) {
            assert!((a / b - 1.0).abs() < 5e-5, "the plant's {a} rad/s against the modes' {b}");
        }
    }
    // The arms swinging in mirror image put no torque on the hub: that mode is the one of the
    // arms clamped to a hub held still, as the prescribed motion's modes give it (with their
    // tension; measured 5e-11 apart).
    let held = arms.to_owned() + "[motion]\nprofile = \"none\"\n";
    let held = flexbeam::study::compare::campbell(&crate::common::scenario(&held), &[0.0], 2).unwrap();
    let (mirror, clamped) = (modes.stiffened[0].without_coriolis[1], held.stiffened[0].without_coriolis[0]);
    assert!((mirror / clamped - 1.0).abs() < 1e-9, "the mirror mode at {mirror} rad/s, held still {clamped}");
    // A servo adds its stiffness to gravity's: `J_p w^2 = g . s + kp`.
    let servo = text.replace(
        "profile = \"torque\"\ntorque_steps = [[0.0, 1.0], [0.5, -1.0], [1.0, 0.0]]",
        "profile = \"servo\"\nkp = 100.0\nkd = 0.0\n[motion.reference]\nprofile = \"none\"",
    );
    let servo = flexbeam::study::compare::campbell(&crate::common::scenario(&servo), &[0.0], 2).unwrap();
    let held_by_both = ((first_moment + 100.0) / inertia).sqrt();
    let w = servo.stiffened[0].without_coriolis[0];
    assert!((w / held_by_both - 1.0).abs() < 5e-4, "held by servo and gravity: {w} rad/s, not {held_by_both}");
    // Floating free, it falls: its motions relative to the fall are those without gravity.
    let free = |gravity: &str| {
        let text = text
            .replace("inertia = 0.1\n", "inertia = 0.1\npivot = \"free\"\nmass = 3.0\n")
            .replace("[initial]\nstate = \"static\"\n", "");
        let s = crate::common::scenario(&text.replace("gravity = [0.0, -9.81]", gravity));
        flexbeam::study::plant::linearize(&s, 0.0, None).unwrap().a
    };
    assert_eq!(free("gravity = [0.0, -9.81]"), free("gravity = [0.0, 0.0]"));
}

/// A hub body's reduced model checks its basis against one with two more modes
/// (`Response::basis_check`). On the 10 m beam on a hub of 1 kg m^2 (`light_hub.toml`'s scene a
/// thousand times heavier; dt 1.25e-4, where the step's own error is 1e-4 of the peak) three
/// clamped modes are 31 % off the full model and five are 27 % off three: the check warns, within
/// 0.8 to 1.2 times the error (measured 0.89); on the shipped spacecraft slew (6 modes and the
/// static corrections) it is 3.1e-4 against 3.4e-4, and silent.
#[test]
fn a_reduced_basis_too_small_for_its_hub_is_told_so() {
    let path = std::path::Path::new(crate::common::REPO).join("scenarios/hard/light_hub.toml");
    let text = std::fs::read_to_string(path).unwrap().replace("inertia = 0.001", "inertia = 1.0");
    let text = text.replace("dt = 1.0e-3", "dt = 1.25e-4").replace("\"nonlinear\"]", "]");
    let light = crate::common::run_scenario(&text);
    for (result, warns) in [(&light, true), (&shipped("spacecraft_slew.toml"), false)] {
        let (full, reduced) =
            (crate::common::response(result, ModelKind::Full), crate::common::response(result, ModelKind::Reduced));
        let error =
            flexbeam::analysis::simulation::max_lateral_difference(reduced, full).into_iter().fold(0.0, f64::max)
                / full.largest_deflection();
        let check = reduced.basis_check.as_ref().expect("a hub body's reduced model checks its basis");
        assert_eq!(check.modes, result.reduced.as_ref().unwrap().basis.frequencies.len() + 2);
        assert!(check.relative > 0.8 * error && check.relative < 1.2 * error, "{} for {error}", check.relative);
        let warned = reduced.warnings.iter().any(|w| w.contains("the reduced basis's check"));
        assert_eq!(warned, warns, "{:?}", reduced.warnings);
        assert!(full.basis_check.is_none());
    }
}
