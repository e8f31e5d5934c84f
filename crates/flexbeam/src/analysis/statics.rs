//! Static equilibrium in the hub frame under steady loads (the paper's ANSYS check, gravity).
//!
//! With the load coefficients c held constant and the structure at rest in the hub frame, the
//! equilibrium solves `(K + sum_j c_j K_Gj + omega' G - omega^2 M_t) q = sum_j c_j f_j` (`f_j`,
//! `K_Gj`: the unit loads and their geometric stiffness; at a constant spin only `omega^2` and,
//! with gravity or a steady hub acceleration, `a_A - g` are non-zero). Leaving terms out gives
//! the two simpler models a user may compare with: the conventional linear model (no `K_G`) and
//! a plain static analysis of the same loads, as a general FE program would do it (`K` alone).

use crate::analysis::recovery::OutputPoints;
use crate::fe::assembly::LinearSystem;
use crate::model::motion::{LoadTerm, PerTerm};
use crate::solve::linalg::{BandMatrix, Singular};
use crate::solve::solver::{LinearSolver, PivotingLu};

/// Which stiffness the static problem keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StaticModel {
    /// `K + sum_j c_j K_Gj - omega^2 M_t`: the paper's model.
    Stiffened,
    /// `K - omega^2 M`: the conventional linear model.
    Unstiffened,
    /// `K`: the centrifugal load applied to the structure at rest.
    ElasticOnly,
}

impl StaticModel {
    pub const ALL: [StaticModel; 3] = [StaticModel::Stiffened, StaticModel::Unstiffened, StaticModel::ElasticOnly];

    pub fn name(self) -> &'static str {
        match self {
            StaticModel::Stiffened => "stiffened",
            StaticModel::Unstiffened => "unstiffened",
            StaticModel::ElasticOnly => "K alone",
        }
    }

    /// The stiffness matrix, in words.
    pub fn equation(self) -> &'static str {
        match self {
            StaticModel::Stiffened => "K + w^2 K_G - w^2 M",
            StaticModel::Unstiffened => "K - w^2 M",
            StaticModel::ElasticOnly => "K",
        }
    }
}

/// One static solution.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticDeflection {
    pub model: StaticModel,
    /// `[beam1_end_v, beam1_end_u, ...]`, m.
    pub values: Vec<f64>,
    /// False when the stiffness is not positive definite: the equilibrium exists but is
    /// unstable (the spin is above that model's critical speed).
    pub stable: bool,
}

/// The static stiffness of `model` at load coefficients `c` (for [`StaticModel::Stiffened`],
/// with the geometric stiffness `system` carries).
pub(crate) fn static_stiffness(system: &LinearSystem, c: &PerTerm<f64>, model: StaticModel) -> BandMatrix {
    let mut k = system.stiffness.clone();
    match model {
        StaticModel::Stiffened => {
            system.effective_stiffness(c, &mut k);
            k.axpy(c[LoadTerm::SpinAcceleration], &system.gyroscopic);
        }
        StaticModel::Unstiffened => {
            k.axpy(-c[LoadTerm::SpinSquared], system.centrifugal_mass());
            k.axpy(c[LoadTerm::SpinAcceleration], &system.gyroscopic);
        }
        StaticModel::ElasticOnly => {}
    }
    k
}

/// The equilibrium coordinates of `model` under the load coefficients `c`, and whether it is
/// stable (the symmetric part of the stiffness positive definite).
pub fn equilibrium(system: &LinearSystem, c: &PerTerm<f64>, model: StaticModel) -> Result<(Vec<f64>, bool), Singular> {
    let k = static_stiffness(system, c, model);
    let mut symmetric = k.clone();
    if c[LoadTerm::SpinAcceleration] != 0.0 && model != StaticModel::ElasticOnly {
        symmetric.axpy(-c[LoadTerm::SpinAcceleration], &system.gyroscopic);
    }
    let stable = symmetric.is_positive_definite();
    let mut lu = PivotingLu::new(&k);
    lu.factor(&k)?;
    let mut q = vec![0.0; system.order()];
    system.load(c, &mut q);
    lu.solve_in_place(&mut q);
    Ok((q, stable))
}

/// The output-point deflections of one model under the load coefficients `c`.
///
/// A 10 m cantilever on a hub that accelerates steadily at 9.81 m/s^2 across it carries the
/// uniform inertia load rho a; its tip deflects by `rho a L^4 / (8 EI)`, which cubic elements
/// with consistent loads give exactly at the nodes:
///
/// ```
/// use flexbeam::analysis::recovery::OutputPoints;
/// use flexbeam::analysis::statics::{steady, StaticModel};
/// use flexbeam::fe::assembly::assemble;
/// use flexbeam::model::motion::PerTerm;
/// use flexbeam::model::scenario::Recovery;
/// use flexbeam::model::structure::{Beam, Material, Structure};
///
/// let m = Material::PAPER;
/// let structure = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 4, material: m }]);
/// let system = assemble(&structure);
/// let points = OutputPoints::beam_ends(&structure, Recovery::Linear);
/// // c = (a_A1 - g_1, a_A2 - g_2, omega', omega^2): the hub point accelerating along y.
/// let tip = steady(&system, &points, &PerTerm([0.0, 9.81, 0.0, 0.0]), StaticModel::ElasticOnly).unwrap();
/// let closed_form = m.mass_per_length * 9.81 * 1e4 / (8.0 * m.ei());
/// assert!((tip.values[0].abs() / closed_form - 1.0).abs() < 1e-9, "{:?}", tip.values);
/// ```
pub fn steady(
    system: &LinearSystem,
    points: &OutputPoints,
    c: &PerTerm<f64>,
    model: StaticModel,
) -> Result<StaticDeflection, Singular> {
    let (q, stable) = equilibrium(system, c, model)?;
    let mut values = vec![0.0; points.width()];
    points.recover(&q, &mut values);
    Ok(StaticDeflection { model, values, stable })
}

/// The stiffened model's steady deflection `q_s` under the load coefficients `c` (a steady
/// state: no spin acceleration) and the stiffness `K_eff = K + sum_j c_j K_Gj - omega^2 M_t`
/// about it, which small motions about that state see.
pub(crate) fn steady_state(system: &LinearSystem, c: &PerTerm<f64>) -> Result<(Vec<f64>, BandMatrix), Singular> {
    debug_assert_eq!(c[LoadTerm::SpinAcceleration], 0.0);
    let (q_s, _) = equilibrium(system, c, StaticModel::Stiffened)?;
    let mut k_eff = system.stiffness.clone();
    system.effective_stiffness(c, &mut k_eff);
    Ok((q_s, k_eff))
}

/// The steady deflection at spin rate `omega` (rad/s), hub point fixed, no gravity.
pub fn steady_spin(
    system: &LinearSystem,
    points: &OutputPoints,
    omega: f64,
    model: StaticModel,
) -> Result<StaticDeflection, Singular> {
    steady(system, points, &PerTerm([0.0, 0.0, 0.0, omega * omega]), model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assembly::assemble;
    use crate::fe::stiffening::with_stiffening;
    use crate::model::structure::Material;
    use crate::model::structure::{Beam, Structure};

    /// A steady spin acceleration alone (omega = 0) on a radial cantilever: its load is
    /// transverse, so it leaves no axial force and no geometric stiffness, and its term
    /// `omega' G` is skew (`G^T = -G`). The symmetric part of every model's stiffness is then the
    /// elastic `K` of a clamped beam, positive definite: each equilibrium is stable however large
    /// `omega'` is, although `K + omega' G` itself fails a Cholesky test at the larger rates.
    #[test]
    fn a_spin_acceleration_alone_leaves_every_equilibrium_stable() {
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 4, material: Material::PAPER }]);
        let system = with_stiffening(&s, assemble(&s)).unwrap();
        let mut skew_matters = false;
        for rate in [1.0, 1e2, 1e4] {
            let c = PerTerm([0.0, 0.0, rate, 0.0]);
            skew_matters |= !static_stiffness(&system, &c, StaticModel::Stiffened).is_positive_definite();
            for model in StaticModel::ALL {
                let (q, stable) = equilibrium(&system, &c, model).unwrap();
                assert!(stable, "{model:?} at omega' = {rate} rad/s^2 reported unstable");
                assert!(q.iter().all(|x| x.is_finite()) && q.iter().any(|x| *x != 0.0), "{model:?} at {rate}: {q:?}");
            }
        }
        assert!(skew_matters, "the test never reached a rate where the skew term spoils a Cholesky test");
    }
}
