//! Steady-state deflection under a constant spin (the paper's ANSYS check).
//!
//! At constant omega with the hub point fixed, the equilibrium in the rotating frame solves
//! `(K + omega^2 K_G4 - omega^2 M) q = omega^2 f_4` (`f_4`, `K_G4`: the centrifugal unit load and
//! its geometric stiffness). Leaving terms out gives the two simpler models a user may compare
//! with: the conventional linear model (no `K_G4`) and a plain static analysis of the
//! centrifugal load, as a general FE program would do it (`K` alone).

use crate::assembly::LinearSystem;
use crate::motion::LoadTerm;
use crate::linalg::{BandLu, Singular};
use crate::recovery::OutputPoints;

/// Which stiffness the static problem keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StaticModel {
    /// `K + omega^2 K_G4 - omega^2 M`: the paper's model.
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

/// The steady deflection at spin rate `omega` (rad/s) for one model. `system` must carry the
/// geometric stiffness for [`StaticModel::Stiffened`].
pub fn steady_spin(system: &LinearSystem, points: &OutputPoints, omega: f64, model: StaticModel) -> Result<StaticDeflection, Singular> {
    let w2 = omega * omega;
    let mut k = system.stiffness.clone();
    match model {
        StaticModel::Stiffened => {
            let kg = system.geometric.as_ref().expect("stiffened statics need the geometric stiffness");
            k.axpy(w2, &kg[LoadTerm::SpinSquared]);
            k.axpy(-w2, system.centrifugal_mass());
        }
        StaticModel::Unstiffened => k.axpy(-w2, system.centrifugal_mass()),
        StaticModel::ElasticOnly => {}
    }
    let stable = k.is_positive_definite();
    let mut lu = BandLu::new(&k);
    lu.factor(&k)?;
    let mut q: Vec<f64> = system.loads[LoadTerm::SpinSquared].iter().map(|f| w2 * f).collect();
    lu.solve_in_place(&mut q);
    let mut values = vec![0.0; points.width()];
    points.recover(&q, &mut values);
    Ok(StaticDeflection { model, values, stable })
}
