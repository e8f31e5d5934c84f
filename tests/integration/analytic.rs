//! Checks against closed-form results.

use flexbeam::assembly::assemble;
use flexbeam::element::Material;
use flexbeam::reduction::modal_basis;
use flexbeam::structure::{Beam, Structure};

/// Cantilever roots beta_n L of 1 + cos(bL) cosh(bL) = 0.
const BETA_L: [f64; 3] = [1.875_104_068_711_961, 4.694_091_132_974_175, 7.854_757_438_237_613];

fn cantilever(elements: usize) -> Structure {
    Structure::new(&[Beam { length: 10.0, angle: 0.0, elements, material: Material::PAPER }])
}

/// omega_n = (beta_n L)^2 sqrt(EI / (rho L^4)).
fn closed_form(n: usize) -> f64 {
    let m = Material::PAPER;
    BETA_L[n].powi(2) * (m.ei() / (m.mass_per_length * 10f64.powi(4))).sqrt()
}

#[test]
fn cantilever_frequencies_match_euler_bernoulli() {
    // Hermite cubic elements with consistent mass converge as (beta h)^4 in frequency, with a
    // constant near 7e-4 here: about 1e-6 for mode 1, 3e-5 for mode 2 and 3e-4 for mode 3 at
    // 10 elements. The bounds are twice that; the first is far below the 1e-4 asked for.
    let s = cantilever(10);
    let basis = modal_basis(&assemble(&s), 3).unwrap();
    for (n, (w, tol)) in basis.frequencies.iter().zip([2e-6, 7e-5, 6e-4]).enumerate() {
        let exact = closed_form(n);
        let rel = (w - exact).abs() / exact;
        assert!(rel < tol, "mode {}: {w} rad/s vs {exact} rad/s, relative error {rel:e}", n + 1);
        // FE frequencies of a consistent-mass model bound the exact ones from above.
        assert!(*w >= exact * (1.0 - 1e-12), "mode {} below the exact value", n + 1);
    }
    assert!((basis.frequencies[0] - 3.798).abs() < 5e-4, "model.md: 3.798 rad/s");
}

#[test]
fn frequency_error_falls_as_h_to_the_fourth() {
    let err = |elements| {
        let w = modal_basis(&assemble(&cantilever(elements)), 3).unwrap().frequencies[1];
        (w - closed_form(1)) / closed_form(1)
    };
    let (coarse, fine) = (err(8), err(16));
    let order = (coarse / fine).log2();
    assert!((order - 4.0).abs() < 0.2, "observed order {order} (errors {coarse:e}, {fine:e})");
}

#[test]
fn assembled_matrices_are_symmetric_and_the_pencil_definite() {
    let s = Structure::new(&[
        Beam { length: 10.0, angle: 0.0, elements: 20, material: Material::PAPER },
        Beam { length: 1.0, angle: -90f64.to_radians(), elements: 2, material: Material::PAPER },
    ]);
    let sys = assemble(&s);
    assert!(sys.mass.asymmetry() < 1e-14 && sys.stiffness.asymmetry() < 1e-14);
    assert!(sys.mass.is_positive_definite() && sys.stiffness.is_positive_definite());
    let g = sys.gyroscopic.to_dense();
    assert!((&g + g.transpose()).abs().max() < 1e-14, "G must be skew");
}
