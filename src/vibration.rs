//! Natural frequencies of the rotating structure and its critical speeds.
//!
//! At a constant spin omega (hub point fixed) the free motion about the steady state obeys
//! `M q'' + 2 omega G q' + K_eff q = 0`, `K_eff = K + omega^2 K_G4 - omega^2 M` (no `K_G4` for the
//! conventional linear model). Two spectra are given:
//! - without Coriolis, the symmetric problem `K_eff x = lambda M x`, reported as the signed
//!   frequency `sign(lambda) sqrt(|lambda|)`: it passes through zero where `K_eff` loses
//!   definiteness, which is where the model becomes unstable;
//! - with Coriolis, the quadratic eigenproblem `(s^2 M + s 2 omega G + K_eff) x = 0`, solved in
//!   first-order form; frequencies are `|Im s|` and the largest `Re s` is the growth rate
//!   (zero for a stable, undamped system).

use nalgebra::DMatrix;

use crate::assembly::LinearSystem;
use crate::linalg::{critical_load_factor, symmetric_pencil_eigenvalues, EigenError};

/// Frequencies at one spin rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// Spin rate, rad/s.
    pub omega: f64,
    /// Signed frequencies without Coriolis coupling, rad/s, ascending.
    pub without_coriolis: Vec<f64>,
    /// Frequencies with Coriolis coupling, rad/s, ascending (a divergent pair counts as 0).
    pub with_coriolis: Vec<f64>,
    /// Largest real part of the eigenvalues with Coriolis, 1/s; > 0 means unstable.
    pub growth_rate: f64,
}

impl Spectrum {
    /// Stable when no eigenvalue has a positive real part (to round-off).
    pub fn is_stable(&self) -> bool {
        let scale = self.with_coriolis.last().copied().unwrap_or(1.0).max(1.0);
        self.growth_rate <= 1e-7 * scale
    }
}

/// `K_eff = K + a_A1 K_G1 + a_A2 K_G2 + omega^2 (K_G4 - M)` (the geometric terms only when the
/// system has them), dense.
fn effective_stiffness(system: &LinearSystem, omega: f64, hub_acceleration: [f64; 2]) -> DMatrix<f64> {
    let mut k = system.stiffness.clone();
    system.effective_stiffness(&[hub_acceleration[0], hub_acceleration[1], 0.0, omega * omega], &mut k);
    k.to_dense()
}

/// The `count` lowest frequencies of `system` spinning steadily at `omega` with the hub point
/// accelerating steadily at `hub_acceleration` (hub components, m/s^2).
pub fn spectrum(system: &LinearSystem, omega: f64, hub_acceleration: [f64; 2], count: usize) -> Result<Spectrum, EigenError> {
    let n = system.order();
    let m = system.mass.to_dense();
    let k = effective_stiffness(system, omega, hub_acceleration);
    let signed = |l: f64| l.signum() * l.abs().sqrt();
    let without_coriolis: Vec<f64> = symmetric_pencil_eigenvalues(&k, &m)?.into_iter().take(count).map(signed).collect();

    // First-order form z = (q, q'): z' = A z with A = [[0, I], [-M^-1 K_eff, -M^-1 C]].
    let chol = m.clone().cholesky().ok_or(EigenError::MassNotDefinite)?;
    let minv_k = chol.solve(&k);
    let minv_c = chol.solve(&(system.gyroscopic.to_dense() * (2.0 * omega)));
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    a.view_mut((0, n), (n, n)).fill_with_identity();
    a.view_mut((n, 0), (n, n)).copy_from(&(-minv_k));
    a.view_mut((n, n), (n, n)).copy_from(&(-minv_c));
    let eigenvalues = a.complex_eigenvalues();
    let scale = eigenvalues.iter().fold(1.0_f64, |s, z| s.max(z.norm()));
    let growth_rate = eigenvalues.iter().fold(f64::NEG_INFINITY, |g, z| g.max(z.re));
    // One frequency per conjugate pair (Im > 0); real eigenvalues come in (+s, -s) pairs for this
    // Hamiltonian system, so each pair with s > 0 is one divergent mode of frequency 0.
    let tol = 1e-9 * scale;
    let mut with_coriolis: Vec<f64> = eigenvalues
        .iter()
        .filter(|z| z.im > tol || (z.im.abs() <= tol && z.re > tol))
        .map(|z| if z.im > tol { z.im } else { 0.0 })
        .collect();
    with_coriolis.sort_by(f64::total_cmp);
    with_coriolis.truncate(count);
    Ok(Spectrum { omega, without_coriolis, with_coriolis, growth_rate })
}

/// The lowest spin rate at which `K_eff` becomes singular, rad/s: `K x = omega^2 (M - K_G4) x`.
/// For the conventional linear model this is the first natural frequency; with stiffening it is
/// usually far higher (an axial mode). `None` when no spin destabilises the model.
pub fn critical_speed(system: &LinearSystem) -> Result<Option<f64>, EigenError> {
    let mut b = system.mass.to_dense();
    if let Some(kg) = &system.geometric {
        b -= kg[3].to_dense();
    }
    Ok(critical_load_factor(&system.stiffness.to_dense(), &b)?.map(f64::sqrt))
}

/// The hub acceleration along `direction` (a unit vector, hub frame, no spin) at which
/// `K + a (d1 K_G1 + d2 K_G2)` becomes singular, m/s^2: the buckling load of the structure under
/// its own inertia. `None` without stiffening or when that direction only pulls.
pub fn critical_hub_acceleration(system: &LinearSystem, direction: [f64; 2]) -> Result<Option<f64>, EigenError> {
    let Some(kg) = &system.geometric else { return Ok(None) };
    let b = (kg[0].to_dense() * direction[0] + kg[1].to_dense() * direction[1]) * -1.0;
    critical_load_factor(&system.stiffness.to_dense(), &b)
}
