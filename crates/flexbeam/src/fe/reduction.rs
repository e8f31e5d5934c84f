//! Modal coordinate reduction (paper eq. 31): `q = Phi p` with Phi the lowest modes of (K, M).
//!
//! Every matrix of the linear system, the geometric stiffness included, is projected once, so the
//! reduced model keeps the motion-induced stiffening while its time step costs O(n^2) in the
//! number of modes.

use nalgebra::DMatrix;

use crate::fe::assembly::LinearSystem;
use crate::model::motion::{LoadTerm, PerTerm};
use crate::solve::linalg::{dot, BandMatrix, EigenCheck, EigenError, Product};
use crate::solve::solver::{LinearSolver, TreeLu};

/// The reduced basis: the retained modes of the non-rotating structure, optionally followed by
/// static correction vectors.
#[derive(Clone, Debug)]
pub struct ModalBasis {
    /// Natural frequencies of the retained modes, rad/s, ascending.
    pub frequencies: Vec<f64>,
    /// Basis vectors, one column each, `Phi^T M Phi = I`: the modes, then the corrections.
    pub shapes: DMatrix<f64>,
    /// How many of the columns are static correction vectors.
    pub corrections: usize,
    /// How the modes were checked.
    pub check: EigenCheck,
}

/// The `modes` lowest modes of `K phi = omega^2 M phi`.
pub fn modal_basis(system: &LinearSystem, modes: usize) -> Result<ModalBasis, EigenError> {
    let modes = system.lowest_modes(modes)?;
    Ok(ModalBasis {
        frequencies: modes.pairs.values.iter().map(|l| l.sqrt()).collect(),
        shapes: modes.pairs.vectors,
        corrections: 0,
        check: modes.check,
    })
}

/// Appends static correction vectors to `basis`: for every load j marked in `loads`, the static
/// response `K^-1 f_j`, M-orthogonalised (twice, for round-off) against the basis so far and
/// M-normalised. A response already in the span (relative M-norm left below 1e-8) is dropped.
/// They carry the quasi-static part of the response, such as the centrifugal stretch, that the
/// lowest modes miss (mode-acceleration idea).
pub(crate) fn add_static_corrections(
    system: &LinearSystem,
    basis: ModalBasis,
    loads: PerTerm<bool>,
) -> Result<ModalBasis, EigenError> {
    let mut lu = TreeLu::new(&system.stiffness);
    lu.factor(&system.stiffness).map_err(|_| EigenError::StiffnessNotDefinite)?;
    let n = system.order();
    let mut columns: Vec<Vec<f64>> = basis.shapes.column_iter().map(|c| c.iter().copied().collect()).collect();
    let mut corrections = 0;
    let mut m_x = vec![0.0; n];
    for j in LoadTerm::ALL.into_iter().filter(|&j| loads[j]) {
        let mut x = system.loads[j].clone();
        lu.solve_in_place(&mut x);
        // A zero (or non-finite) response fails the norm test below and is dropped.
        let norm0 = system.mass.bilinear(&x, &x).sqrt();
        for _ in 0..2 {
            for phi in &columns {
                m_x.fill(0.0);
                system.mass.mul_add(1.0, &x, &mut m_x);
                let c = dot(phi, &m_x);
                x.iter_mut().zip(phi).for_each(|(xi, pi)| *xi -= c * pi);
            }
        }
        let norm = system.mass.bilinear(&x, &x).sqrt();
        if norm > 1e-8 * norm0 {
            x.iter_mut().for_each(|xi| *xi /= norm);
            columns.push(x);
            corrections += 1;
        }
    }
    let shapes = DMatrix::from_fn(n, columns.len(), |i, j| columns[j][i]);
    Ok(ModalBasis { frequencies: basis.frequencies, shapes, corrections, check: basis.check })
}

/// `Phi^T A Phi` as a dense matrix in full-band storage.
fn project_matrix(a: &dyn Product, phi: &DMatrix<f64>) -> BandMatrix {
    let mut a_phi = DMatrix::<f64>::zeros(phi.nrows(), phi.ncols());
    for j in 0..phi.ncols() {
        a.mul_add(1.0, phi.column(j).as_slice(), a_phi.column_mut(j).as_mut_slice());
    }
    BandMatrix::from_dense(&(phi.transpose() * a_phi))
}

/// The reduced system in the coordinates p of `q = Phi p`.
pub(crate) fn project(system: &LinearSystem, phi: &DMatrix<f64>) -> LinearSystem {
    LinearSystem {
        mass: project_matrix(&system.mass, phi),
        centrifugal: system.centrifugal.as_ref().map(|m| project_matrix(m, phi)),
        gyroscopic: project_matrix(&system.gyroscopic, phi),
        stiffness: project_matrix(system.stiffness_product(), phi),
        geometric: system.geometric.as_ref().map(|kg| kg.map(|k| project_matrix(k, phi))),
        loads: system.loads.map(|f| phi.column_iter().map(|c| dot(c.as_slice(), f)).collect()),
        damping: system.damping.as_ref().map(|c| project_matrix(c, phi)),
        elastic: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assembly::assemble;
    use crate::model::structure::Material;
    use crate::model::structure::{Beam, Structure};

    /// Asserts `Phi^T M Phi = I` to round-off.
    fn assert_mass_orthonormal(shapes: &DMatrix<f64>, mass: &DMatrix<f64>) {
        let gram = shapes.transpose() * mass * shapes;
        let n = shapes.ncols();
        assert!((gram - DMatrix::<f64>::identity(n, n)).abs().max() < 1e-10, "Phi^T M Phi = I");
    }

    /// Modes and static corrections together are M-orthonormal (`Phi^T M Phi = I`), and each
    /// correction adds what the modes lack: the static response to its load lies in the span.
    #[test]
    fn corrected_basis_is_mass_orthonormal_and_holds_the_static_responses() {
        let s = Structure::chain(&[
            Beam { length: 10.0, angle: 0.0, elements: 10, material: Material::PAPER },
            Beam { length: 2.0, angle: -std::f64::consts::FRAC_PI_2, elements: 2, material: Material::PAPER },
        ]);
        let system = assemble(&s);
        let loads = PerTerm([false, false, true, true]);
        let basis = add_static_corrections(&system, modal_basis(&system, 3).unwrap(), loads).unwrap();
        assert_eq!((basis.shapes.ncols(), basis.corrections), (5, 2));
        let m = system.mass.to_dense();
        assert_mass_orthonormal(&basis.shapes, &m);
        for j in [LoadTerm::SpinAcceleration, LoadTerm::SpinSquared] {
            let x = system
                .stiffness
                .to_dense()
                .lu()
                .solve(&nalgebra::DVector::from_column_slice(&system.loads[j]))
                .unwrap();
            // Projection on the basis in the M inner product leaves no residual.
            let coefficients = basis.shapes.transpose() * &m * &x;
            let residual = &x - &basis.shapes * coefficients;
            assert!(
                residual.norm() < 1e-8 * x.norm(),
                "load {j:?}: static response outside the basis by {:e}",
                residual.norm() / x.norm()
            );
        }
    }

    /// A response already in the basis adds no vector: a load that is zero (its response is
    /// zero), or one equal to a load already corrected for (nothing is left of it after the
    /// M-orthogonalisation). The basis stays M-orthonormal and finite.
    #[test]
    fn a_zero_or_repeated_load_adds_no_correction() {
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 6, material: Material::PAPER }]);
        let mut system = assemble(&s);
        system.loads[LoadTerm::HubX] = vec![0.0; system.order()];
        system.loads[LoadTerm::HubY] = system.loads[LoadTerm::SpinSquared].clone();
        let basis = add_static_corrections(&system, modal_basis(&system, 2).unwrap(), PerTerm([true; 4])).unwrap();
        // In the order of `LoadTerm::ALL`: a_A1's is zero, a_A2's (the centrifugal load) and
        // omega''s are new, and omega^2's repeats a_A2's.
        assert_eq!((basis.shapes.ncols(), basis.corrections), (4, 2));
        assert!(basis.shapes.iter().all(|x| x.is_finite()));
        assert_mass_orthonormal(&basis.shapes, &system.mass.to_dense());
    }
}
