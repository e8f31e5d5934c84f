//! Motion-induced stiffening: axial forces of the unit inertia loads and the geometric stiffness
//! they produce (docs/design.md, "The equations").
//!
//! For each unit load j the static problem `K q_j = f_j` (clamped at the hub) gives every
//! element's end forces `K_e q_e - f_e`; the axial force at the element's first node plus the
//! exact integral of the distributed axial load gives `N_j(x)` along the element, and
//! `K_Gj = sum_e int N_j(x) v'^T v' dx`. Because the axial force comes from the whole-chain
//! solution, the tension in an inboard beam includes the inertia of every beam outboard of it.

use nalgebra::Vector6;

use crate::fe::assembly::{global_matrix, scatter_matrix, LinearSystem};
#[cfg(test)]
use crate::model::motion::LoadTerm;
use crate::model::motion::PerTerm;
use crate::model::structure::Structure;
use crate::solve::linalg::{BandMatrix, Singular};
use crate::solve::solver::{LinearSolver, TreeLu};

/// Axial force along one element, tension positive: `N(x) = n0 - p0 x - p1 x^2 / 2` N, where
/// `p(x) = p0 + p1 x` is the distributed axial load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxialForce {
    /// N(0), N.
    pub n0: f64,
    /// p(0), N/m.
    pub p0: f64,
    /// dp/dx, N/m^2.
    pub p1: f64,
}

impl AxialForce {
    /// N(x), N.
    pub fn at(&self, x: f64) -> f64 {
        self.n0 - self.p0 * x - 0.5 * self.p1 * x * x
    }
}

/// `N_j` for every element and unit load: `forces[e][j]`.
pub fn unit_axial_forces(structure: &Structure, system: &LinearSystem) -> Result<Vec<PerTerm<AxialForce>>, Singular> {
    let mut lu = TreeLu::new(&system.stiffness);
    lu.factor(&system.stiffness)?;
    let displacements: PerTerm<Vec<f64>> = PerTerm::from_fn(|j| {
        let mut q = system.loads[j].clone();
        lu.solve_in_place(&mut q);
        q
    });
    Ok(structure
        .elements()
        .iter()
        .enumerate()
        .map(|(e, element)| {
            let dofs = structure.element_dofs(e);
            let k = element.stiffness();
            let f = element.unit_loads();
            PerTerm::from_fn(|j| {
                let qe = Vector6::from_fn(|a, _| dofs[a].map_or(0.0, |i| displacements[j][i]));
                let nodal = k * qe - f[j];
                let l = element.length;
                let (pa, pb) = (element.axial_unit_load(j, 0.0), element.axial_unit_load(j, l));
                AxialForce { n0: element.axial_force_at_start(&nodal), p0: pa, p1: (pb - pa) / l }
            })
        })
        .collect())
}

/// The unit geometric stiffness matrices `K_Gj`.
pub fn geometric_stiffness(structure: &Structure, forces: &[PerTerm<AxialForce>]) -> PerTerm<BandMatrix> {
    PerTerm::from_fn(|j| {
        let mut kg = global_matrix(structure);
        for (e, element) in structure.elements().iter().enumerate() {
            let n = forces[e][j];
            scatter_matrix(structure, e, &element.geometric_stiffness(n.n0, n.p0, n.p1), &mut kg);
        }
        kg
    })
}

/// Adds the motion-induced stiffness to an assembled system.
pub fn with_stiffening(structure: &Structure, mut system: LinearSystem) -> Result<LinearSystem, Singular> {
    let forces = unit_axial_forces(structure, &system)?;
    system.geometric = Some(geometric_stiffness(structure, &forces));
    Ok(system)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assembly::assemble;
    use crate::model::structure::Beam;
    use crate::model::structure::Material;
    use std::f64::consts::FRAC_PI_2;

    /// Centrifugal tension of a spinning cantilever: N(x) = rho (L^2 - x^2) / 2 per unit omega^2.
    #[test]
    fn centrifugal_tension_is_exact_along_a_single_beam() {
        let rho = Material::PAPER.mass_per_length;
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.4, elements: 3, material: Material::PAPER }]);
        let forces = unit_axial_forces(&s, &assemble(&s)).unwrap();
        for (e, el) in s.elements().iter().enumerate() {
            for x in [0.0, 0.3 * el.length, el.length] {
                let r = e as f64 * el.length + x;
                let exact = 0.5 * rho * (100.0 - r * r);
                let got = forces[e][LoadTerm::SpinSquared].at(x);
                assert!((got - exact).abs() < 1e-9 * 60.0, "element {e}, x {x}: {got} vs {exact}");
            }
        }
    }

    /// The tension at the root of beam 1 includes the centrifugal load of the outboard beam:
    /// rho L1^2 / 2 + rho L2 |r_c2| projected on beam 1's axis (= rho L2 L1 for a right angle).
    #[test]
    fn outboard_beam_loads_the_inboard_one() {
        let rho = Material::PAPER.mass_per_length;
        let s = Structure::chain(&[
            Beam { length: 10.0, angle: 0.0, elements: 4, material: Material::PAPER },
            Beam { length: 2.0, angle: -FRAC_PI_2, elements: 2, material: Material::PAPER },
        ]);
        let forces = unit_axial_forces(&s, &assemble(&s)).unwrap();
        let root = forces[0][LoadTerm::SpinSquared].n0;
        let expected = 0.5 * rho * 100.0 + rho * 2.0 * 10.0;
        assert!((root - expected).abs() < 1e-9 * expected, "{root} vs {expected}");
    }
}
