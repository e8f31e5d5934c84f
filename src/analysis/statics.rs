//! Static equilibrium in the hub frame under steady loads (the paper's ANSYS check, gravity).
//!
//! With the load coefficients c held constant and the structure at rest in the hub frame, the
//! equilibrium solves `(K + sum_j c_j K_Gj + omega' G - omega^2 M_t) q = sum_j c_j f_j` (`f_j`,
//! `K_Gj`: the unit loads and their geometric stiffness; at a constant spin only `omega^2` and,
//! with gravity or a steady hub acceleration, `a_A - g` are non-zero). Leaving terms out gives
//! the two simpler models a user may compare with: the conventional linear model (no `K_G`) and
//! a plain static analysis of the same loads, as a general FE program would do it (`K` alone).

use crate::assembly::LinearSystem;
use crate::linalg::{BandMatrix, Singular};
use crate::solver::{LinearSolver, PivotingLu};
use crate::motion::{LoadTerm, PerTerm};
use crate::recovery::OutputPoints;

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
pub fn static_stiffness(system: &LinearSystem, c: &PerTerm<f64>, model: StaticModel) -> BandMatrix {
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
pub fn steady(system: &LinearSystem, points: &OutputPoints, c: &PerTerm<f64>, model: StaticModel) -> Result<StaticDeflection, Singular> {
    let (q, stable) = equilibrium(system, c, model)?;
    let mut values = vec![0.0; points.width()];
    points.recover(&q, &mut values);
    Ok(StaticDeflection { model, values, stable })
}

/// The steady deflection at spin rate `omega` (rad/s), hub point fixed, no gravity.
pub fn steady_spin(system: &LinearSystem, points: &OutputPoints, omega: f64, model: StaticModel) -> Result<StaticDeflection, Singular> {
    steady(system, points, &PerTerm([0.0, 0.0, 0.0, omega * omega]), model)
}
