//! Checks against closed-form results.

use flexbeam::fe::assembly::assemble;
use flexbeam::fe::reduction::modal_basis;
use flexbeam::model::structure::Material;
use flexbeam::model::structure::{Beam, Structure};

use crate::common::cantilever_frequency;

fn cantilever(elements: usize) -> Structure {
    Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements, material: Material::PAPER }])
}

#[test]
fn cantilever_frequencies_match_euler_bernoulli() {
    // Hermite cubic elements with consistent mass converge as (beta h)^4 in frequency, with a
    // constant near 7e-4 here: about 1e-6 for mode 1, 3e-5 for mode 2 and 3e-4 for mode 3 at
    // 10 elements. The bounds are twice that; the first is far below the 1e-4 asked for.
    let s = cantilever(10);
    let basis = modal_basis(&assemble(&s), 3).unwrap();
    for (n, (w, tol)) in basis.frequencies.iter().zip([2e-6, 7e-5, 6e-4]).enumerate() {
        let exact = cantilever_frequency(n);
        let rel = (w - exact).abs() / exact;
        assert!(rel < tol, "mode {}: {w} rad/s vs {exact} rad/s, relative error {rel:e}", n + 1);
        // FE frequencies of a consistent-mass model bound the exact ones from above.
        assert!(*w >= exact * (1.0 - 1e-12), "mode {} below the exact value", n + 1);
    }
    assert!(
        (basis.frequencies[0] - 3.798).abs() < 5e-4,
        "the formulation's numbers (tests/data/README.md): 3.798 rad/s"
    );
}

#[test]
fn frequency_error_falls_as_h_to_the_fourth() {
    let err = |elements| {
        let w = modal_basis(&assemble(&cantilever(elements)), 3).unwrap().frequencies[1];
        (w - cantilever_frequency(1)) / cantilever_frequency(1)
    };
    let (coarse, fine) = (err(8), err(16));
    let order = (coarse / fine).log2();
    assert!((order - 4.0).abs() < 0.2, "observed order {order} (errors {coarse:e}, {fine:e})");
}

#[test]
fn assembled_matrices_are_symmetric_and_the_pencil_definite() {
    let s = Structure::chain(&[
        Beam { length: 10.0, angle: 0.0, elements: 20, material: Material::PAPER },
        Beam { length: 1.0, angle: -90f64.to_radians(), elements: 2, material: Material::PAPER },
    ]);
    let sys = assemble(&s);
    assert!(sys.mass.asymmetry() < 1e-14 && sys.stiffness.asymmetry() < 1e-14);
    assert!(sys.mass.is_positive_definite() && sys.stiffness.is_positive_definite());
    let g = sys.gyroscopic.to_dense();
    assert!((&g + g.transpose()).abs().max() < 1e-14, "G must be skew");
}

/// Chordwise (in-plane) frequencies of a rotating cantilever with the stretch-Coriolis coupling,
/// against the published table of Hamza-Cherif & Houmat, "Natural frequencies of rotating
/// cantilever flexible beams by using the p-version of the finite element method", 24th ICAS
/// congress (2004), Table 2: slenderness ratio `lambda = L sqrt(A / I) = 70`, dimensionless spin
/// `mu = Omega T` and frequency `omega T`, `T = sqrt(rho A L^4 / (E I))` (the same values as Yoo &
/// Shin 1998, J. Sound Vib. 212). Copied in `tests/data/README.md`.
///
/// The table's flapwise frequencies (out of the plane of rotation, no Coriolis) give an
/// independent check of the spectrum without Coriolis: in-plane, the centrifugal softening
/// `-Omega^2 M` lowers the squared frequency by exactly `mu^2`, so `(omega T)^2 = flap^2 - mu^2`.
/// With Coriolis the chordwise mode couples to the stretch and drops further: from 10.45 to
/// 7.34 at mu = 50.
#[test]
fn coriolis_coupled_chordwise_frequencies_match_the_published_table() {
    const MU: [f64; 6] = [2.0, 4.0, 6.0, 8.0, 10.0, 50.0];
    const FLAPWISE: [f64; 6] = [4.1373, 5.5850, 7.3603, 9.2568, 11.2023, 51.0805];
    const CHORDWISE: [f64; 6] = [3.6195, 3.888, 4.2393, 4.6105, 4.97, 7.3362];
    // Any consistent units: a square section with I = A^2 / 12 and L = 70 sqrt(I / A).
    let area = 1e-4;
    let second_moment = area * area / 12.0;
    let material = Material { mass_per_length: 2700.0 * area, youngs_modulus: 7e10, area, second_moment };
    let length = 70.0 * (second_moment / area).sqrt();
    let s = Structure::chain(&[Beam { length, angle: 0.0, elements: 40, material }]);
    let system = flexbeam::fe::stiffening::with_stiffening(&s, assemble(&s)).unwrap();
    let t = (material.mass_per_length * length.powi(4) / material.ei()).sqrt();
    for ((mu, flap), chord) in MU.iter().zip(FLAPWISE).zip(CHORDWISE) {
        let spectrum = flexbeam::analysis::vibration::spectrum(&system, mu / t, [0.0, 0.0], 2).unwrap();
        let no_coriolis = spectrum.without_coriolis[0] * t;
        let expected = (flap * flap - mu * mu).sqrt();
        // Measured within 5e-6 of flap^2 (the table's 5 digits, amplified by flap^2 / expected^2 =
        // 24 at mu = 50); bound 1e-5.
        assert!(
            (no_coriolis - expected).abs() * expected < 1e-5 * flap * flap,
            "mu {mu}: without Coriolis {no_coriolis} vs {expected}"
        );
        let coriolis = spectrum.with_coriolis[0] * t;
        // Measured: within 2e-5 relative of the table for mu <= 10 (which truncates rather than
        // rounds its last digit), 1.1e-4 at mu = 50; bound 2e-4. Without Coriolis the values are
        // 0.2-2 % higher, so a missing Coriolis term fails at every mu.
        assert!((coriolis - chord).abs() < 2e-4 * chord, "mu {mu}: with Coriolis {coriolis} vs the table's {chord}");
        // Undamped and stable: the growth rate is round-off (measured up to 4e-9 1/s against
        // frequencies of 1e3-1e4 rad/s), and the spectrum says so.
        assert!(
            spectrum.growth_rate.abs() < 1e-6 * spectrum.with_coriolis[1],
            "mu {mu}: growth rate {}",
            spectrum.growth_rate
        );
        assert!(spectrum.is_stable(), "mu {mu}: stable");
    }
}

/// The eigensolver on fine meshes, whose stiffness spans fifteen decades: a 10 m cantilever of 500
/// to 4000 elements keeps the Euler-Bernoulli frequencies of its first three modes (the
/// discretisation error is below 1e-10 there; before the stiffness products came from the
/// elements' deformation, 2000 elements lost 3e-4 of the first), and every pair is checked (its
/// backward error at most `RESIDUAL_LIMIT`, three eigenvalues below the Sturm shift).
#[test]
fn fine_meshes_keep_the_euler_bernoulli_frequencies() {
    for elements in [500, 2000, 4000] {
        let basis = modal_basis(&assemble(&cantilever(elements)), 3).unwrap();
        for (n, w) in basis.frequencies.iter().enumerate() {
            let exact = cantilever_frequency(n);
            assert!((w - exact).abs() < 1e-7 * exact, "{elements} elements, mode {}: {w} vs {exact} rad/s", n + 1);
        }
        assert!(
            basis.check.residual <= flexbeam::solve::linalg::RESIDUAL_LIMIT && basis.check.below_shift == 3,
            "{elements} elements: {:?}",
            basis.check
        );
    }
}

/// The exact frequencies (rad/s) of an Euler-Bernoulli cantilever (EI, rho A, length L) clamped
/// at radius r on its own axis to a hub of inertia J free to turn about its centre: with the
/// lateral deflection `Y = A cosh bx + B sinh bx + C cos bx + D sin bx`, `b^4 = rho A w^2 / EI`,
/// the root follows the hub, `Y(0) = r Y'(0)`, the hub obeys `-J w^2 Y'(0) = EI Y''(0) - r EI
/// Y'''(0)` (Hamilton's principle: the bending moment and the shear's moment at the root turn
/// it), and the free end carries neither, `Y''(L) = Y'''(L) = 0`. The roots of the 4 x 4
/// determinant are bracketed on a grid of b and bisected.
fn free_hub_roots(ei: f64, rho_a: f64, l: f64, r: f64, j: f64, count: usize) -> Vec<f64> {
    hub_roots(ei, rho_a, l, r, (None, j, 0.0), count)
}

/// [`free_hub_roots`] for a hub `(m, J, kp)`: held by a servo's stiffness kp (N m/rad), which turns
/// the hub's `J w^2` into `J w^2 - kp`; and with a mass m (`Some`, kg) floating free, its centre
/// moving across the beam by `T = Y(0) - r Y'(0)` under the root's shear, `-m w^2 T + EI Y'''(0)
/// = 0` (Hamilton's principle, as the rotation's row), instead of held at `T = 0`. The
/// translation along the beam moves only its axial modes, far above these.
fn hub_roots(ei: f64, rho_a: f64, l: f64, r: f64, (m, j, kp): (Option<f64>, f64, f64), count: usize) -> Vec<f64> {
    let det = |b: f64| {
        let w2 = b.powi(4) * ei / rho_a;
        let (ch, sh, c, s) = ((b * l).cosh(), (b * l).sinh(), (b * l).cos(), (b * l).sin());
        let (j_w2b, e3, e2) = ((j * w2 - kp) * b, ei * b.powi(3), ei * b * b);
        // Columns: cosh, sinh, cos, sin; rows: the hub's translation and rotation (each over the
        // size of its terms), the free end's moment and shear (over cosh), so that the
        // determinant stays of order one.
        let translation = match m {
            None => [1.0, -r * b, 1.0, -r * b],
            Some(m) => {
                let (m_w2, size) = (m * w2, m * w2 * (1.0 + r * b) + e3);
                [-m_w2 / size, (m_w2 * r * b + e3) / size, -m_w2 / size, (m_w2 * r * b - e3) / size]
            }
        };
        let size = e2 + j_w2b.abs() + r * e3;
        #[rustfmt::skip]
        let matrix = nalgebra::Matrix4::new(
            translation[0], translation[1], translation[2], translation[3],
            -e2 / size, (-j_w2b + r * e3) / size, e2 / size, (-j_w2b - r * e3) / size,
            1.0, sh / ch, -c / ch, -s / ch,
            sh / ch, 1.0, s / ch, -c / ch,
        );
        matrix.determinant()
    };
    let roots = crate::common::bisected_roots(det, 1e-3 / l, 1e-3 / l, count);
    roots.iter().map(|b| b * b * (ei / rho_a).sqrt()).collect()
}

/// A beam on a hub free to turn (`[hub] inertia`, profile "torque"): `modes` lists the rigid
/// rotation at 0 rad/s, then the coupled frequencies of the exact frequency equation above, for
/// hub inertias from 1e-2 to 1e6 kg m^2 (the paper's 10 m beam, 20 elements: the consistent mass
/// bounds each frequency from above, by at most 1.0e-6, 1.1e-5 and 4.6e-5 for the first three
/// flexible modes, measured; the bounds are about three times that). The ends are the classical
/// ones: a hub far lighter than the beam's own 400 kg m^2 (1e-6) leaves it pinned-free (b L =
/// 3.9266), a far heavier one (1e9) clamped-free (1.8751). Then
/// a beam at 30 deg rooted 1 m out on its own axis, where the root's travel r theta and the
/// shear's moment enter. (Reference for J = 50: 10.1005 rad/s, tests/data/README.md.)
#[test]
fn a_beam_on_a_free_hub_has_the_exact_coupled_frequencies() {
    let (ei, rho_a, l) = (Material::PAPER.ei(), Material::PAPER.mass_per_length, 10.0_f64);
    let scale = (ei / (rho_a * l.powi(4))).sqrt();
    let modes = |r: f64, angle_deg: f64, j: f64| -> Vec<f64> {
        let (c, s) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
        let text = format!(
            "[[beam]]\nfrom = \"hub\"\nroot = [{:?}, {:?}]\nlength = 10.0\nangle_deg = {angle_deg:?}\nelements = 20\n\
             [hub]\ninertia = {j:?}\n[motion]\nprofile = \"torque\"\ntorque_steps = [[0.0, 1.0]]\n\
             [simulation]\nt_end = 1.0\nmodels = [\"full\"]\n",
            r * c,
            r * s
        );
        let s = crate::common::scenario(&text);
        let c = flexbeam::study::compare::campbell(&s, &[0.0], 4).unwrap();
        assert_eq!(c.stiffened[0].with_coriolis[0], 0.0, "the rigid rotation comes first");
        c.stiffened[0].with_coriolis.clone()
    };
    for j in [1e-2, 1.0, 50.0, 1e3, 1e6] {
        let exact = free_hub_roots(ei, rho_a, l, 0.0, j, 3);
        let fe = modes(0.0, 0.0, j);
        for (k, (w, x)) in fe[1..].iter().zip(&exact).enumerate() {
            let bound = [3e-6, 3e-5, 1e-4][k];
            assert!(w / x - 1.0 > 0.0 && w / x - 1.0 < bound, "J = {j}: mode {}: {w} against {x} rad/s", k + 2);
        }
    }
    let ends = |j: f64| modes(0.0, 0.0, j)[1] / scale;
    assert!((ends(1e-6) / 3.926_602_3_f64.powi(2) - 1.0).abs() < 1e-5, "pinned-free: {}", ends(1e-6));
    assert!((ends(1e9) / 1.875_104_1_f64.powi(2) - 1.0).abs() < 1e-5, "clamped-free: {}", ends(1e9));
    assert!((modes(0.0, 0.0, 50.0)[1] - 10.1005).abs() < 1e-4);
    let (exact, fe) = (free_hub_roots(ei, rho_a, l, 1.0, 50.0, 2), modes(1.0, 30.0, 50.0));
    for (w, x) in fe[1..].iter().zip(&exact) {
        assert!((w / x - 1.0).abs() < 1e-5, "r = 1 m, 30 deg: {w} against {x} rad/s");
    }
}

/// A beam on a hub floating free (`pivot = "free"`): `modes` lists the three rigid motions at 0
/// rad/s, then the frequencies of the exact equation above, for hubs from far lighter than the
/// beam (12 kg, 400 kg m^2) to far heavier, on the hub's centre and rooted 1 m out at 30 deg.
/// The ends are the classical ones: a hub of next to no mass leaves the beam free-free (b L =
/// 4.7300), a massive one clamped-free (1.8751); the lightest hub's translation raises the first
/// frequency by 27 % over a hub of its inertia about a fixed pivot. Measured: 1.3e-6, 8.5e-6 and 2.8e-5 above
/// the exact ones at most (the consistent mass bounds them from above); the bounds three times that.
#[test]
fn a_beam_on_a_floating_hub_has_the_exact_coupled_frequencies() {
    let (ei, rho_a, l) = (Material::PAPER.ei(), Material::PAPER.mass_per_length, 10.0_f64);
    let scale = (ei / (rho_a * l.powi(4))).sqrt();
    let modes = |r: f64, angle_deg: f64, m: f64, j: f64| -> Vec<f64> {
        let (c, s) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
        let text = format!(
            "[[beam]]\nfrom = \"hub\"\nroot = [{:?}, {:?}]\nlength = 10.0\nangle_deg = {angle_deg:?}\nelements = 20\n\
             [hub]\ninertia = {j:?}\npivot = \"free\"\nmass = {m:?}\n[motion]\nprofile = \"torque\"\n\
             torque_steps = [[0.0, 1.0]]\n[simulation]\nt_end = 1.0\nmodels = [\"nonlinear\"]\n",
            r * c,
            r * s
        );
        let s = crate::common::scenario(&text);
        let c = flexbeam::study::compare::campbell(&s, &[0.0], 6).unwrap();
        assert_eq!(c.stiffened[0].with_coriolis[..3], [0.0; 3], "the rigid motions come first");
        assert!(c.note.as_deref().unwrap().contains("floating free"));
        c.stiffened[0].with_coriolis[3..].to_vec()
    };
    for (r, angle) in [(0.0, 0.0), (1.0, 30.0)] {
        for (m, j) in [(1.0, 1.0), (12.0, 50.0), (200.0, 400.0), (1e4, 1e5)] {
            let exact = hub_roots(ei, rho_a, l, r, (Some(m), j, 0.0), 3);
            let fe = modes(r, angle, m, j);
            for (k, (w, x)) in fe.iter().zip(&exact).enumerate() {
                let bound = [4e-6, 3e-5, 1e-4][k];
                assert!(w / x - 1.0 > -1e-9 && w / x - 1.0 < bound, "m = {m}, J = {j}, r = {r}: {w} against {x} rad/s");
            }
        }
    }
    let ends = |m: f64| modes(0.0, 0.0, m, m)[0] / scale;
    assert!((ends(1e-6) / 4.730_040_7_f64.powi(2) - 1.0).abs() < 1e-5, "free-free: {}", ends(1e-6));
    assert!((ends(1e9) / 1.875_104_1_f64.powi(2) - 1.0).abs() < 1e-5, "clamped-free: {}", ends(1e9));
}

/// A servo holding a hub that floats free (kp from 1e2 to 1e6 N m/rad on a 12 kg, 50 kg m^2 hub,
/// the beam rooted 1 m out at 30 deg): `modes` lists the hub's two free translations at 0 rad/s,
/// then the closed loop's frequencies of the floating equation with `J w^2 - kp`. Measured: the
/// first within 6e-8 of it either way (the root's bisection and the eigensolver), the second and
/// third above it by at most 2.1e-6 and 1.6e-5 (the consistent mass); the bounds about three
/// times that.
#[test]
fn a_servo_on_a_floating_hub_has_the_exact_closed_loop_frequencies() {
    let (ei, rho_a, l) = (Material::PAPER.ei(), Material::PAPER.mass_per_length, 10.0_f64);
    for kp in [1e2, 1e4, 1e6] {
        let text = format!(
            "[[beam]]\nfrom = \"hub\"\nroot = [{:?}, 0.5]\nlength = 10.0\nangle_deg = 30.0\nelements = 20\n\
             [hub]\ninertia = 50.0\npivot = \"free\"\nmass = 12.0\n[motion]\nprofile = \"servo\"\nkp = {kp:?}\n\
             kd = 100.0\n[motion.reference]\nprofile = \"none\"\n[simulation]\nt_end = 1.0\nmodels = [\"nonlinear\"]\n",
            3f64.sqrt() / 2.0
        );
        let s = crate::common::scenario(&text);
        let c = flexbeam::study::compare::campbell(&s, &[0.0], 5).unwrap();
        let fe = &c.stiffened[0].without_coriolis;
        assert_eq!(fe[..2], [0.0; 2], "the free translations come first");
        let exact = hub_roots(ei, rho_a, l, 1.0, (Some(12.0), 50.0, kp), 3);
        for (k, (w, x)) in fe[2..].iter().zip(&exact).enumerate() {
            let bound = [2e-7, 6e-6, 5e-5][k];
            assert!(w / x - 1.0 > -2e-7 && w / x - 1.0 < bound, "kp = {kp}: mode {}: {w} against {x} rad/s", k + 1);
        }
        assert!(c.note.as_deref().unwrap().contains("floating free"));
    }
}

/// A servo holds the hub (`profile = "servo"`): `modes` gives the closed loop's spectrum, the
/// hub held by the stiffness kp, against the exact frequency equation with `J w^2 - kp` in the
/// hub's row, for kp from 1e2 to 1e6 N m/rad (a soft servo's first mode is nearly the rigid
/// rotation on a spring, `sqrt(kp / J_t)`; a stiff one's the clamped-free beam's), the beam
/// rooted 1 m out at 30 deg. Measured: the first within 1e-7 of it either way (the root's
/// bisection and the eigensolver), the second and third above it by at most 2.1e-6 and 1.6e-5
/// (the consistent mass); the bounds about three times that.
#[test]
fn a_beam_on_a_servo_held_hub_has_the_exact_closed_loop_frequencies() {
    let (ei, rho_a, l) = (Material::PAPER.ei(), Material::PAPER.mass_per_length, 10.0_f64);
    for kp in [1e2, 1e4, 1e6] {
        let text = format!(
            "[[beam]]\nfrom = \"hub\"\nroot = [{:?}, 0.5]\nlength = 10.0\nangle_deg = 30.0\nelements = 20\n\
             [hub]\ninertia = 50.0\n[motion]\nprofile = \"servo\"\nkp = {kp:?}\nkd = 100.0\n\
             [motion.reference]\nprofile = \"none\"\n[simulation]\nt_end = 1.0\nmodels = [\"nonlinear\"]\n",
            3f64.sqrt() / 2.0
        );
        let s = crate::common::scenario(&text);
        let c = flexbeam::study::compare::campbell(&s, &[0.0], 3).unwrap();
        let fe = &c.stiffened[0].without_coriolis;
        let exact = hub_roots(ei, rho_a, l, 1.0, (None, 50.0, kp), 3);
        for (k, (w, x)) in fe.iter().zip(&exact).enumerate() {
            let bound = [3e-7, 6e-6, 5e-5][k];
            assert!(w / x - 1.0 > -3e-7 && w / x - 1.0 < bound, "kp = {kp}: mode {}: {w} against {x} rad/s", k + 1);
        }
        assert!(c.note.as_deref().unwrap().contains("held by its servo"));
    }
}

/// `flexbeam linearize` of the paper's 10 m beam on a hub of 50 kg m^2 (20 elements):
/// - the eigenvalues of A are 0 (the rigid rotation, twice) and +-i w_k with w_k the exact
///   coupled frequencies above, in the full basis and in the modal one;
/// - at t = 0+ the beam, at rest, holds nothing back: theta'' = tau / J (`C_omega B`), to the
///   root element's share of the consistent mass (1.6e-5 here, measured; the bound 5e-5);
/// - in the modal basis the rigid mode carries the whole inertia, `J_t = J + rho L^3 / 3 = 450`.
///
/// Then its response to the torque steps of tests/data/torque_hub_10m_J50.csv (Exudyn, geometrically
/// exact): the hub angle and the tip deflection, integrated exactly for the piecewise-constant
/// torque (the matrix exponential of `[[A, B], [0, 0]] dt`), 6 flexible modes. The model is
/// linear at rest; the reference spins up to 0.59 rad/s and swings the tip by 0.53 m, so they
/// differ by what the spin and the deflection add: measured, the angle by 0.036 % of its peak and
/// the tip by 0.63 % (the bounds 0.1 % and 1.5 %).
#[test]
fn the_state_space_plant_of_a_beam_on_a_free_hub() {
    let (ei, rho_a, l, j) = (Material::PAPER.ei(), Material::PAPER.mass_per_length, 10.0_f64, 50.0);
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[hub]\ninertia = 50.0\n[motion]\n\
                profile = \"torque\"\ntorque_steps = [[0.0, 100.0], [2.0, -100.0], [4.0, 0.0]]\n\
                [simulation]\nt_end = 20.0\ndt = 1.0e-2\nmodels = [\"full\"]\n";
    let s = crate::common::scenario(text);
    let exact = free_hub_roots(ei, rho_a, l, 0.0, j, 3);
    // The rigid rotation is a double zero of A (a Jordan block), split by round-off to 1e-5.
    let frequencies = |a: &nalgebra::DMatrix<f64>| {
        let mut w: Vec<f64> = a.complex_eigenvalues().iter().map(|z| z.im).filter(|w| *w > 1e-3).collect();
        w.sort_by(f64::total_cmp);
        w
    };
    let full = flexbeam::study::plant::linearize(&s, 0.0, None).unwrap();
    let modal = flexbeam::study::plant::linearize(&s, 0.0, Some(6)).unwrap();
    assert_eq!((full.a.nrows(), modal.a.nrows()), (2 * 61, 2 * 7));
    for a in [&full.a, &modal.a] {
        for (w, x) in frequencies(a).iter().zip(&exact) {
            assert!((w / x - 1.0).abs() < 3e-5, "{w} against {x} rad/s");
        }
    }
    let row =
        |m: &flexbeam::analysis::statespace::StateSpace, name: &str| m.outputs.iter().position(|o| o == name).unwrap();
    // The same beam at 30 deg is the same plant in its own axes: the Markov parameters C A^k B,
    // which no choice of basis or mode sign changes, agree output by output to round-off (of
    // the tip's lateral one; the axial `_u` is zero at this order, to round-off).
    let turned = crate::common::scenario(&text.replace("angle_deg = 0.0", "angle_deg = 30.0"));
    let turned = flexbeam::study::plant::linearize(&turned, 0.0, Some(6)).unwrap();
    let mut powers = (modal.b.clone(), turned.b.clone());
    for k in 1..=6 {
        powers = (&modal.a * &powers.0, &turned.a * &powers.1);
        let scale = (modal.c.row(row(&modal, "beam1_end_v")) * &powers.0)[0].abs();
        for name in ["hub_theta", "beam1_end_v", "beam1_end_u"] {
            let x = (modal.c.row(row(&modal, name)) * &powers.0)[0];
            let y = (turned.c.row(row(&turned, name)) * &powers.1)[0];
            assert!((x - y).abs() <= 1e-9 * (x.abs() + scale), "C A^{k} B of {name}: {x} at 0 deg, {y} at 30 deg");
        }
    }
    let first = (full.c.row(row(&full, "hub_omega")) * &full.b)[(0, 0)];
    assert!((first * j - 1.0).abs() < 5e-5, "theta''(0+) = {first} rad/s^2 per N m, against 1 / J");
    let rigid = modal.b[(7, 0)] * modal.c[(row(&modal, "hub_theta"), 0)];
    assert!((rigid * (j + rho_a * l.powi(3) / 3.0) - 1.0).abs() < 1e-12, "{rigid}");

    // Exact steps of dt = 0.01 s for the torque held over each.
    let reference = crate::common::reference("torque_hub_10m_J50.csv");
    let torque = |t: f64| {
        if t < 2.0 - 1e-9 {
            100.0
        } else if t < 4.0 - 1e-9 {
            -100.0
        } else {
            0.0
        }
    };
    let inputs: Vec<(Vec<f64>, Vec<f64>)> = (0..reference["theta"].len() - 1)
        .map(|k| (vec![torque(k as f64 * 0.01)], vec![torque(k as f64 * 0.01)]))
        .collect();
    let (mut theta_off, mut tip_off) = (0.0_f64, 0.0_f64);
    for (y, (theta, tip)) in
        modal.response(0.01, &inputs, 1).iter().zip(reference["theta"].iter().zip(&reference["tip_v"]))
    {
        theta_off = theta_off.max((y[row(&modal, "hub_theta")] - theta).abs());
        tip_off = tip_off.max((y[row(&modal, "beam1_end_v")] - tip).abs());
    }
    let peak = |name: &str| reference[name].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(theta_off < 1e-3 * peak("theta"), "hub angle off by {theta_off} rad of {}", peak("theta"));
    assert!(tip_off < 0.015 * peak("tip_v"), "tip off by {tip_off} m of {}", peak("tip_v"));
}

/// `linearize --modes auto`: the fewest modes whose response to the file's own torque (the
/// Exudyn reference's +-100 N m) is within the tolerance of the full plant's: the first count
/// that gets there (the one before it is over). Measured: 1 mode at 1e-2 (9.8e-3 off), 3 at
/// 1e-3 (2.3e-4; 2 modes 3.2e-3). Against the geometrically exact reference the chosen plant at
/// 1e-3 is as far off as the full plant plus at most its error: measured 0.036 % of the hub
/// angle's peak (the full plant's too) and 0.64 % of the tip's (0.62 %).
#[test]
fn modes_auto_sizes_the_plant_by_its_response_to_the_file_s_torque() {
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 20\n[hub]\ninertia = 50.0\n[motion]\n\
                profile = \"torque\"\ntorque_steps = [[0.0, 100.0], [2.0, -100.0], [4.0, 0.0]]\n\
                [simulation]\nt_end = 20.0\ndt = 1.0e-2\nmodels = [\"full\"]\n";
    let s = crate::common::scenario(text);
    let choose = |tolerance: f64| {
        let (plant, choice) = flexbeam::study::plant::linearize_auto(&s, 0.0, Some(tolerance)).unwrap();
        let (k, error) = (choice.modes, choice.error);
        assert!(error <= tolerance && choice.tried.len() == k && choice.tried[k - 1] == (k, error), "{choice:?}");
        assert!(k == 1 || choice.tried[k - 2].1 > tolerance, "{choice:?}");
        assert_eq!(plant.a.nrows(), 2 * (k + 1));
        (plant, choice)
    };
    let ((_, loose), (plant, tight)) = (choose(1e-2), choose(1e-3));
    assert!(tight.modes > loose.modes, "{loose:?} {tight:?}");
    let reference = crate::common::reference("torque_hub_10m_J50.csv");
    let inputs: Vec<(Vec<f64>, Vec<f64>)> = (0..reference["theta"].len() - 1)
        .map(|j| {
            let tau = [100.0, -100.0, 0.0][(j / 200).min(2)];
            (vec![tau], vec![tau])
        })
        .collect();
    let full = flexbeam::study::plant::linearize(&s, 0.0, None).unwrap();
    // The choice's error is the chosen plant's against the full one under this drive.
    let (y_full, y_ours) = (full.response(0.01, &inputs, 1), plant.response(0.01, &inputs, 1));
    let error = flexbeam::study::plant::plant_error(&full.outputs, &y_full, &y_ours);
    assert!((error / tight.error - 1.0).abs() < 1e-9, "{error} against the choice's {}", tight.error);
    let peak = |name: &str| reference[name].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let off = |plant: &flexbeam::analysis::statespace::StateSpace, name: &str, column: &str| {
        let row = plant.outputs.iter().position(|o| o == column).unwrap();
        let y = plant.response(0.01, &inputs, 1);
        crate::common::max_abs_diff(y.iter().map(|y| y[row]), &reference[name]) / peak(name)
    };
    for (name, column) in [("theta", "hub_theta"), ("tip_v", "beam1_end_v")] {
        let (ours, full) = (off(&plant, name, column), off(&full, name, column));
        // The tolerance is over the full plant's peak; the reference's differs from it by 0.6 %.
        assert!(ours <= full + 1.01 * tight.error, "{name}: {ours} of its peak off Exudyn, the full plant {full}");
        // And the full plant's own (the_state_space_plant_of_a_beam_on_a_free_hub: 0.036 %, 0.63 %).
        assert!(full < [1e-3, 1.5e-2][usize::from(name == "tip_v")], "{name}: the full plant {full} off Exudyn");
    }
}

/// `StateSpace::response` is exact for an input linear over each step: a rigid hub, `J theta'' =
/// tau`, under `tau = c t` turns as `c t^3 / (6 J)`, read every fifth step; and held over each
/// step (a staircase of the same line) as the sum of its steps' parabolas.
#[test]
fn a_plant_s_response_to_a_ramp_is_exact() {
    let (j, c, dt) = (4.0, 3.0, 0.01);
    let plant = flexbeam::analysis::statespace::StateSpace {
        a: nalgebra::DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
        b: nalgebra::DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / j]),
        c: nalgebra::DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        d: nalgebra::DMatrix::zeros(1, 1),
        states: vec!["theta".into(), "omega".into()],
        inputs: vec!["tau".into()],
        outputs: vec!["theta".into()],
    };
    let ramp: Vec<(Vec<f64>, Vec<f64>)> =
        (0..100).map(|k| (vec![c * k as f64 * dt], vec![c * (k + 1) as f64 * dt])).collect();
    let y = plant.response(dt, &ramp, 5);
    assert_eq!(y.len(), 21);
    for (i, y) in y.iter().enumerate() {
        let t = 5.0 * i as f64 * dt;
        assert!(
            (y[0] - c * t.powi(3) / (6.0 * j)).abs() < 1e-14,
            "{t}: {} against {}",
            y[0],
            c * t.powi(3) / (6.0 * j)
        );
    }
    // Held at its start over each step: omega_k = c dt^2 k (k - 1) / (2 J), theta adds
    // omega_k dt + tau_k dt^2 / (2 J) a step.
    let held: Vec<(Vec<f64>, Vec<f64>)> = ramp.iter().map(|(u, _)| (u.clone(), u.clone())).collect();
    let (mut theta, mut omega) = (0.0, 0.0);
    for (k, y) in plant.response(dt, &held, 1).iter().enumerate().skip(1) {
        let tau = c * (k - 1) as f64 * dt;
        theta += omega * dt + tau * dt * dt / (2.0 * j);
        omega += tau * dt / j;
        assert!((y[0] - theta).abs() < 1e-14, "step {k}: {} against {theta}", y[0]);
    }
}

/// `plant_error` reads the hub angle over its peak, a floating hub's centre over its larger peak
/// and the beam ends' `v` over the largest of theirs (rates and `u` left out); a response that is
/// not finite, or of another length, is infinitely off.
#[test]
fn a_plant_s_error_is_read_as_auto_s_tolerance() {
    use flexbeam::study::plant::plant_error;
    let names: Vec<String> =
        ["hub_theta", "hub_omega", "hub_x", "hub_y", "a_v", "a_u", "b_v"].iter().map(|s| s.to_string()).collect();
    let full = vec![nalgebra::DVector::from_vec(vec![2.0, 9.0, 4.0, -8.0, 1.0, 7.0, -5.0])];
    let off = |i: usize, by: f64| {
        let mut y = full[0].clone();
        y[i] += by;
        plant_error(&names, &full, &[y])
    };
    for (i, by, expected) in
        [(0, 0.1, 0.05), (1, 5.0, 0.0), (2, 0.4, 0.05), (3, 0.8, 0.1), (4, 0.5, 0.1), (5, 5.0, 0.0), (6, 1.0, 0.2)]
    {
        assert!((off(i, by) - expected).abs() < 1e-12, "{}: {} against {expected}", names[i], off(i, by));
    }
    assert_eq!(off(4, f64::NAN), f64::INFINITY);
    assert_eq!(plant_error(&names, &full, &[]), f64::INFINITY);
}

/// With damping (`ratio = 0.02`) the plant's flexible modes decay: every eigenvalue of A off the
/// rigid rotation has a negative real part, and the first mode's damping ratio `-Re s / |s|` is
/// the one `modes` gives for the coupled spectrum (full and modal basis alike).
#[test]
fn a_damped_plant_decays() {
    let text = "[[beam]]\nlength = 10.0\nangle_deg = 0.0\nelements = 10\n[hub]\ninertia = 50.0\n[motion]\n\
                profile = \"torque\"\ntorque_steps = [[0.0, 1.0]]\n[damping]\nratio = 0.02\n\
                [simulation]\nt_end = 1.0\nmodels = [\"full\"]\n";
    let s = crate::common::scenario(text);
    let modes = flexbeam::study::compare::campbell(&s, &[0.0], 3).unwrap();
    let zeta = modes.stiffened[0].damping_ratios[1].unwrap();
    // Rayleigh damping matched at the held hub's modes; the coupled mode's ratio is its own.
    assert!(zeta > 0.0 && zeta < 0.2, "{zeta}");
    for basis in [None, Some(4)] {
        let plant = flexbeam::study::plant::linearize(&s, 0.0, basis).unwrap();
        let eigenvalues = plant.a.complex_eigenvalues();
        let flexible: Vec<_> = eigenvalues.iter().filter(|z| z.norm() > 1e-3).collect();
        assert!(flexible.iter().all(|z| z.re < 0.0), "{basis:?}: a mode grows");
        let first = flexible.iter().min_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap();
        let ratio = -first.re / first.norm();
        assert!((ratio / zeta - 1.0).abs() < 1e-6, "{basis:?}: {ratio} against {zeta} from modes");
    }
}
