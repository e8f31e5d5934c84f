//! Section loads at the beam roots (`<beam>_root_M`, `_Q`, `_N`) against closed forms, and the
//! models against one another.

use flexbeam::analysis::simulation::Response;
use flexbeam::model::scenario::ModelKind::{self, Full, Nonlinear, Reduced};

use crate::common::*;

/// Table 1: mass per length (kg/m).
const RHO: f64 = 1.2;

/// The largest |x| of load column `i` (0 M, 1 Q, 2 N) of beam `k`.
fn peak_load(r: &Response, k: usize, i: usize) -> f64 {
    r.loads.iter().map(|row| row[3 * k + i].abs()).fold(0.0, f64::max)
}

/// Every sample's `[M, Q, N]` of beam k is within `tol` of `expected` (absolute, N m / N).
fn loads_stay(r: &Response, k: usize, expected: [f64; 3], tol: [f64; 3], what: &str) {
    for (t, row) in r.times.iter().zip(&r.loads) {
        for i in 0..3 {
            let got = row[3 * k + i];
            assert!(
                (got - expected[i]).abs() <= tol[i],
                "{what}, {}: {} at t = {t} is {got}, expected {}",
                r.model,
                ["M", "Q", "N"][i],
                expected[i]
            );
        }
    }
}

/// A horizontal 2 m cantilever hanging still under gravity from its static sag carries the
/// uniform load q = rho g: the root moment is `-q L^2 / 2` (it sags towards -b2), the shear
/// `-q L`, no axial force. The linear models sum the loads outboard of the root, which is exact
/// whatever the mesh or the basis; the nonlinear model reads its root element and sags 1.7 mm,
/// which shortens the lever arm by a relative 1e-6.
#[test]
fn a_cantilever_under_gravity_carries_q_l2_over_2_at_its_root() {
    let (l, g) = (2.0, 9.81);
    let q = RHO * g;
    let result = run_scenario(&format!(
        "[[beam]]\nlength = {l:?}\nangle_deg = 0.0\nelements = 8\n[motion]\nprofile = \
        \"none\"\n[environment]\ngravity = [0.0, {:?}]\n\
         [initial]\nstate = \"static\"\n[simulation]\nt_end = 0.2\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \
             \"nonlinear\"]\nmodes = 2\n",
        -g
    ));
    let exact = [-q * l * l / 2.0, -q * l, 0.0];
    for kind in [Full, Reduced] {
        loads_stay(response(&result, kind), 0, exact, [1e-9 * q * l * l, 1e-9 * q * l, 1e-9 * q * l], "gravity");
    }
    loads_stay(response(&result, Nonlinear), 0, exact, [1e-5 * q * l * l, 1e-5 * q * l, 1e-5 * q * l], "gravity");
}

/// A radial beam clamped at hub radius r (at 30 deg from a1, so that both hub axes enter its
/// loads) spinning steadily at Omega carries the centrifugal tension
/// `N = rho Omega^2 (r L + L^2 / 2)` at its root and no moment or shear. The stretch it causes
/// adds a relative `~ rho Omega^2 L^2 / EA = 1e-4` (the linear models' `-omega^2 M q`, the
/// nonlinear model's geometry), the bound.
#[test]
fn a_steady_spin_pulls_the_root_with_the_centrifugal_load() {
    let (l, r, omega) = (10.0, 2.0, 6.0);
    let (x, y) = (r * 30f64.to_radians().cos(), r * 30f64.to_radians().sin());
    let result = run_scenario(&format!(
        "[[beam]]\nlength = {l:?}\nangle_deg = 30.0\nelements = 10\nroot = [{x:?}, {y:?}]\n[motion]\nprofile = \
        \"constant\"\nomega_s = {omega:?}\n\
         [initial]\nstate = \"static\"\n[simulation]\nt_end = 0.2\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \
             \"nonlinear\"]\n"
    ));
    let n = RHO * omega * omega * (r * l + l * l / 2.0);
    let stretch = RHO * omega * omega * l * l / (7.0e10 * 4.0e-4);
    for kind in [Full, Reduced] {
        loads_stay(response(&result, kind), 0, [0.0, 0.0, n], [1e-9 * n * l, 1e-9 * n, stretch * n], "steady spin");
    }
    // The nonlinear model turns with the hub in the inertial frame, and its step's error
    // (measured: a moment of 3e-7 N L) shows as a bending ripple.
    loads_stay(
        response(&result, Nonlinear),
        0,
        [0.0, 0.0, n],
        [stretch * n * l, stretch * n, stretch * n],
        "steady spin",
    );
}

/// The paper's right-angle spin-up (10 m + 1 m at -90 deg to 6 rad/s): a small-deflection case
/// where the three models must give the same section loads at both roots. Beam 2's root carries
/// its own centrifugal load across it, `Q ~ rho L_2 Omega^2 10 m = 432 N`.
#[test]
fn the_models_agree_on_the_section_loads_of_the_right_angle() {
    let result = run_scenario(&spin_up_toml(
        &[(10.0, 0.0, 20), (1.0, -90.0, 2)],
        6.0,
        "t_end = 30.0\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \"nonlinear\"]\nmodes = 3",
    ));
    let full = response(&result, Full);
    assert_eq!(
        full.columns()[5..],
        ["beam1_root_M", "beam1_root_Q", "beam1_root_N", "beam2_root_M", "beam2_root_Q", "beam2_root_N"]
    );
    let q2 = peak_load(full, 1, 1);
    assert!((q2 - RHO * 1.0 * 36.0 * 10.0).abs() < 0.01 * q2, "beam 2's shear at 6 rad/s: {q2} N");
    // Measured, as a fraction of the full model's peak of each load (beam 1 M, Q, N, then
    // beam 2): reduced 0.29 %, 1.5 %, 0.037 %, 0.027 %, 0.099 %, 0.65 %; nonlinear 0.091 %,
    // 0.30 %, 0.061 %, 0.094 %, 0.078 %, 0.28 %. Bounds about twice those.
    let bounds: [(ModelKind, [f64; 6]); 2] =
        [(Reduced, [6e-3, 3e-2, 8e-4, 6e-4, 2e-3, 1.3e-2]), (Nonlinear, [2e-3, 6e-3, 1.2e-3, 2e-3, 1.6e-3, 6e-3])];
    for (kind, bound) in bounds {
        let other = response(&result, kind);
        for c in 0..6 {
            let (k, i) = (c / 3, c % 3);
            let difference = full.loads.iter().zip(&other.loads).map(|(a, b)| (a[c] - b[c]).abs()).fold(0.0, f64::max);
            let relative = difference / peak_load(full, k, i);
            assert!(
                relative < bound[c],
                "{kind} beam {} {}: {:.3} % of the peak apart",
                k + 1,
                ["M", "Q", "N"][i],
                100.0 * relative
            );
        }
    }
}

/// With structural damping the linear models' force summation carries `alpha M q'` (the
/// stiffness-proportional `beta K q'`, like `K q`, is internal to the outboard part and drops
/// out) and the nonlinear model its own damping forces in the root element's: the two must still
/// agree on the 10 m spin-up. Mass-proportional (alpha = 0.5 1/s), measured as a fraction of the
/// full model's peak: M 0.055 %, Q 0.19 %, N 0.066 %; stiffness-proportional (beta = 1e-2 s):
/// M 0.056 %, Q 0.20 %, N 0.064 %, where leaving the damping force out of the nonlinear model's root element
/// moves M by 0.26 %. Bounds twice those measured.
#[test]
fn damped_section_loads_agree_between_the_models() {
    for (alpha, beta, bounds) in [(0.5, 0.0, [1.1e-3, 3.9e-3, 1.4e-3]), (0.0, 1e-2, [1.1e-3, 4.1e-3, 1.3e-3])] {
        let text =
            spin_up_toml(&[(10.0, 0.0, 20)], 6.0, "t_end = 10.0\ndt = 1.0e-3\nmodels = [\"full\", \"nonlinear\"]")
                .replace("[simulation]", &format!("[damping]\nalpha = {alpha:?}\nbeta = {beta:?}\n\n[simulation]"));
        let result = run_scenario(&text);
        let (full, nonlinear) = (response(&result, Full), response(&result, Nonlinear));
        for (i, bound) in bounds.into_iter().enumerate() {
            let difference =
                full.loads.iter().zip(&nonlinear.loads).map(|(a, b)| (a[i] - b[i]).abs()).fold(0.0, f64::max);
            let relative = difference / peak_load(full, 0, i);
            assert!(
                relative < bound,
                "alpha {alpha}, beta {beta}, {}: {:.3} % of the peak apart",
                ["M", "Q", "N"][i],
                100.0 * relative
            );
        }
    }
}

/// A tree three levels deep and not radial, spinning steadily at Omega (from its static
/// deflection): a trunk rooted at (1, 0.5) m pointing along a2, a branch from its end along a1
/// (an absolute angle, 90 deg from its parent's), and two twigs from the branch's end at 135 and
/// -45 deg, one carrying a 0.5 kg tip mass. Every beam's root carries the centrifugal load of all
/// the mass outboard of it, grandchildren included: with S the first moment of that mass about
/// the hub axis, `N = Omega^2 S . b1`, `Q = Omega^2 S . b2` and `M = -Omega^2 (r0 x S)` at a root
/// r0 (the moment about r0 of loads `Omega^2 m r`). The beams are 1000 times stiffer in bending
/// than Table 1's (with Table 1's the branch's pull turns the twigs by 2e-3 rad at 1 rad/s, and
/// their loads with them), so that at 3 rad/s the deflection turns them by about 2e-5 rad; the
/// bound is 1e-3 of each beam's `Omega^2 |S| L` (and of `Omega^2 |S|` for the forces; measured: 1.2e-5 in
/// the linear models, 1.0e-4 in the nonlinear one, whose root element drifts by its step error).
#[test]
fn a_tree_of_three_levels_carries_its_grandchildren_at_the_root() {
    let omega = 3.0;
    let c = std::f64::consts::FRAC_1_SQRT_2;
    // (name, from, start, axis, length)
    let beams = [
        ("trunk", "hub", [1.0, 0.5], [0.0, 1.0], 3.0),
        ("branch", "trunk", [1.0, 3.5], [1.0, 0.0], 2.0),
        ("up", "branch", [3.0, 3.5], [-c, c], 1.0),
        ("down", "branch", [3.0, 3.5], [c, -c], 1.0),
    ];
    let angles = [90.0, 0.0, 135.0, -45.0];
    let tip_mass = ("up", 0.5);
    let mut text = String::from("[material]\nsecond_moment = 2.0e-4\n\n");
    for ((name, from, start, _, l), angle) in beams.iter().zip(angles) {
        let root = if *from == "hub" {
            format!("root = [{:?}, {:?}]\n", start[0], start[1])
        } else {
            format!("from = \"{from}\"\n")
        };
        text += &format!(
            "[[beam]]\nname = \"{name}\"\n{root}length = {l:?}\nangle_deg = {angle:?}\nelements = {}\n\n",
            (l * 2.0) as usize
        );
    }
    text += &format!("[[mass]]\nat = \"{}\"\nmass = {:?}\n\n", tip_mass.0, tip_mass.1);
    text += &format!(
        "[motion]\nprofile = \"constant\"\nomega_s = {omega:?}\n[initial]\nstate = \"static\"\n\
                      [simulation]\nt_end = 0.05\ndt = 1.0e-3\nmodels = [\"full\", \"reduced\", \
                          \"nonlinear\"]\nmodes = 6\ncorrection_modes = true\n"
    );
    let result = run_scenario(&text);
    // The first moment of the mass outboard of (and on) beam k: its descendants are the beams
    // whose chain of parents reaches it.
    let descends = |mut b: usize, k: usize| loop {
        if b == k {
            return true;
        }
        match beams.iter().position(|x| x.0 == beams[b].1) {
            Some(parent) => b = parent,
            None => return false,
        }
    };
    for (k, (name, _, r0, e, l)) in beams.iter().enumerate() {
        let mut s = [0.0, 0.0];
        for (_, (other, _, p, eb, lb)) in beams.iter().enumerate().filter(|(b, _)| descends(*b, k)) {
            for i in 0..2 {
                s[i] += RHO * lb * (p[i] + lb / 2.0 * eb[i]);
                if *other == tip_mass.0 {
                    s[i] += tip_mass.1 * (p[i] + lb * eb[i]);
                }
            }
        }
        let w2 = omega * omega;
        let expected =
            [-w2 * (r0[0] * s[1] - r0[1] * s[0]), w2 * (-e[1] * s[0] + e[0] * s[1]), w2 * (e[0] * s[0] + e[1] * s[1])];
        let size = w2 * s[0].hypot(s[1]);
        for kind in [Full, Reduced, Nonlinear] {
            loads_stay(
                response(&result, kind),
                k,
                expected,
                [1e-3 * size * l, 1e-3 * size, 1e-3 * size],
                &format!("{name} root"),
            );
        }
    }
}
