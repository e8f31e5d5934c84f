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
