//! Modal coordinate reduction (paper eq. 31): `q = Phi p` with Phi the lowest modes of (K, M).
//!
//! Every matrix of the linear system, the geometric stiffness included, is projected once, so the
//! reduced model keeps the motion-induced stiffening while its time step costs O(n^2) in the
//! number of modes.

use nalgebra::DMatrix;

use crate::assembly::LinearSystem;
use crate::linalg::{dot, lowest_eigenpairs, BandMatrix, EigenError};

/// The retained modes of the non-rotating structure.
#[derive(Clone, Debug)]
pub struct ModalBasis {
    /// Natural frequencies, rad/s, ascending.
    pub frequencies: Vec<f64>,
    /// Mode shapes, one column each, `Phi^T M Phi = I`.
    pub shapes: DMatrix<f64>,
}

/// The `modes` lowest modes of `K phi = omega^2 M phi`.
pub fn modal_basis(system: &LinearSystem, modes: usize) -> Result<ModalBasis, EigenError> {
    let pairs = lowest_eigenpairs(&system.stiffness, &system.mass, modes)?;
    Ok(ModalBasis { frequencies: pairs.values.iter().map(|l| l.sqrt()).collect(), shapes: pairs.vectors })
}

/// `Phi^T A Phi` as a dense matrix in full-band storage.
fn project_matrix(a: &BandMatrix, phi: &DMatrix<f64>) -> BandMatrix {
    let mut a_phi = DMatrix::<f64>::zeros(phi.nrows(), phi.ncols());
    for j in 0..phi.ncols() {
        a.mul_add(1.0, phi.column(j).as_slice(), a_phi.column_mut(j).as_mut_slice());
    }
    BandMatrix::from_dense(&(phi.transpose() * a_phi))
}

/// The reduced system in the coordinates p of `q = Phi p`.
pub fn project(system: &LinearSystem, phi: &DMatrix<f64>) -> LinearSystem {
    LinearSystem {
        mass: project_matrix(&system.mass, phi),
        gyroscopic: project_matrix(&system.gyroscopic, phi),
        stiffness: project_matrix(&system.stiffness, phi),
        geometric: system.geometric.as_ref().map(|kg| std::array::from_fn(|j| project_matrix(&kg[j], phi))),
        loads: std::array::from_fn(|j| phi.column_iter().map(|c| dot(c.as_slice(), &system.loads[j])).collect()),
    }
}
