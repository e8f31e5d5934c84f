//! Global matrices of the structure: element matrices and point masses scattered into band
//! storage through the one DOF map of [`Structure`].

use nalgebra::{Matrix6, Vector6};

use crate::fe::element::unit_acceleration;
use crate::model::motion::{LoadTerm, PerTerm};
use crate::model::structure::Structure;
use crate::solve::linalg::{lowest_eigenpairs, BandMatrix, EigenError, LowestModes, Product};

/// The linear equations of motion in the rotating hub frame (docs/design.md):
///
/// `M q'' + (C_d + 2 omega G) q' + (K + sum_j c_j K_Gj + omega' G - omega^2 M) q = sum_j c_j f_j`
///
/// with `c = (a_A1 - g_1, a_A2 - g_2, omega', omega^2)` and the structural damping `C_d`. The same type holds the full model (band
/// matrices) and the reduced one (dense matrices stored as full bands).
#[derive(Clone, Debug)]
pub struct LinearSystem {
    /// M, kg (consistent mass, paper eq. 19, plus the point masses and their rotary inertia).
    pub mass: BandMatrix,
    /// M_t, the translational part of M, on which the spin acts (`-omega^2 M_t`); `None` when M
    /// has no rotary inertia (M_t = M).
    pub centrifugal: Option<BandMatrix>,
    /// G, kg (skew; Coriolis 2 omega G and Euler omega' G).
    pub gyroscopic: BandMatrix,
    /// K, elastic stiffness (paper eq. 20 plus axial).
    pub stiffness: BandMatrix,
    /// K_Gj, the motion-induced stiffness per unit c_j; `None` for the conventional linear model.
    pub geometric: Option<PerTerm<BandMatrix>>,
    /// f_j, the inertia load per unit c_j.
    pub loads: PerTerm<Vec<f64>>,
    /// C_d, the structural damping (`alpha M + beta K`, see [`crate::fe::damping`]); `None`: undamped.
    pub damping: Option<BandMatrix>,
    /// `K q` element by element from each element's deformation (the finite element model;
    /// `None` for a projected one, whose K is modal).
    pub elastic: Option<ElasticForces>,
}

/// The elastic forces `K q`, evaluated element by element from each element's deformation: its
/// displacements less the rigid motion of its first node,
/// `d' = (0, 0, 0, du, dw - l phi_a, phi_b - phi_a)` in local axes, the nodal differences taken in
/// hub axes before they are turned (K_e annihilates rigid motion, so `K_e d = K_e d'`).
///
/// In floating point `K q` from the assembled band carries an error of `eps |K| |q|`: at fine
/// meshes (`|K|` growing as `h^-3`) that swamps the forces of a smooth deflection. From the
/// deformation the error is `eps |K| |d'|`, where `d'` is smaller than q by about the element
/// size over the structure's length squared.
#[derive(Clone, Debug)]
pub struct ElasticForces {
    elements: Vec<ElasticElement>,
    /// The largest eigenvalue of any element's pencil (K_e, M_e), 1/s^2.
    largest_eigenvalue: f64,
}

#[derive(Clone, Debug)]
struct ElasticElement {
    dofs: [Option<usize>; 6],
    cos: f64,
    sin: f64,
    length: f64,
    /// The columns of the local K_e for node b's DOFs.
    k: nalgebra::Matrix6x3<f64>,
}

impl ElasticForces {
    pub fn new(structure: &Structure) -> Self {
        let elements = structure
            .elements()
            .iter()
            .enumerate()
            .map(|(e, element)| ElasticElement {
                dofs: structure.element_dofs(e),
                cos: element.angle.cos(),
                sin: element.angle.sin(),
                length: element.length,
                k: element.local_stiffness().fixed_columns::<3>(3).into_owned(),
            })
            .collect();
        let largest_eigenvalue = structure.elements().iter().map(element_eigenvalue_bound).fold(0.0, f64::max);
        Self { elements, largest_eigenvalue }
    }

    /// An upper bound of the assembled pencil's largest eigenvalue `lambda_max(K, M)`, 1/s^2: the
    /// largest of the elements' (Irons' element eigenvalue bound; point masses only lower it).
    pub(crate) fn largest_eigenvalue(&self) -> f64 {
        self.largest_eigenvalue
    }

    /// `out += alpha K q`.
    pub fn mul_add(&self, alpha: f64, q: &[f64], out: &mut [f64]) {
        for el in &self.elements {
            let d: [f64; 6] = std::array::from_fn(|a| el.dofs[a].map_or(0.0, |i| q[i]));
            let (dx, dy) = (d[3] - d[0], d[4] - d[1]);
            let du = el.cos * dx + el.sin * dy;
            let dw = -el.sin * dx + el.cos * dy - el.length * d[2];
            let f = el.k * nalgebra::Vector3::new(du, dw, d[5] - d[2]);
            // Back to hub axes: (f_u, f_w) turned by the element angle at each node.
            for node in 0..2 {
                let (fu, fw, m) = (f[3 * node], f[3 * node + 1], f[3 * node + 2]);
                let hub = [el.cos * fu - el.sin * fw, el.sin * fu + el.cos * fw, m];
                for (k, value) in hub.into_iter().enumerate() {
                    if let Some(i) = el.dofs[3 * node + k] {
                        out[i] += alpha * value;
                    }
                }
            }
        }
    }
}

impl Product for ElasticForces {
    fn mul_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        ElasticForces::mul_add(self, alpha, x, y);
    }
}

impl LinearSystem {
    /// The `count` lowest modes of `K x = lambda M x`, each checked by its residual and a Sturm
    /// count ([`lowest_eigenpairs`]), with `K x` from the elements' deformation where the system
    /// has them.
    pub fn lowest_modes(&self, count: usize) -> Result<LowestModes, EigenError> {
        lowest_eigenpairs(&self.stiffness, self.stiffness_product(), &self.mass, count)
    }

    /// The most accurate products `K x` the system has: from the elements' deformation, else
    /// from the band.
    pub(crate) fn stiffness_product(&self) -> &dyn Product {
        match &self.elastic {
            Some(elastic) => elastic,
            None => &self.stiffness,
        }
    }

    /// Number of coordinates.
    pub fn order(&self) -> usize {
        self.mass.order()
    }

    /// The effective stiffness `K + sum_j c_j K_Gj - omega^2 M` written into `out`: the symmetric
    /// part of the stiffness at load coefficients `c` (the skew `omega' G` is left out).
    pub fn effective_stiffness(&self, c: &PerTerm<f64>, out: &mut BandMatrix) {
        out.assign_scaled(1.0, &self.stiffness);
        if let Some(kg) = &self.geometric {
            for (cj, kgj) in c.iter().zip(kg.iter()) {
                out.axpy(*cj, kgj);
            }
        }
        out.axpy(-c[LoadTerm::SpinSquared], self.centrifugal_mass());
    }

    /// M_t: the mass the spin's `-omega^2 M_t` softening acts on (rotary inertia left out).
    pub(crate) fn centrifugal_mass(&self) -> &BandMatrix {
        self.centrifugal.as_ref().unwrap_or(&self.mass)
    }

    /// The load `sum_j c_j f_j`.
    pub fn load(&self, c: &PerTerm<f64>, out: &mut [f64]) {
        out.fill(0.0);
        for (cj, fj) in c.iter().zip(self.loads.iter()) {
            if *cj != 0.0 {
                out.iter_mut().zip(fj).for_each(|(o, f)| *o += cj * f);
            }
        }
    }
}

/// Adds an element matrix into a global band matrix, skipping the clamped DOFs.
pub(crate) fn scatter_matrix(structure: &Structure, e: usize, ke: &Matrix6<f64>, global: &mut BandMatrix) {
    let dofs = structure.element_dofs(e);
    for (a, ia) in dofs.iter().enumerate() {
        let Some(i) = ia else { continue };
        for (b, ib) in dofs.iter().enumerate() {
            if let Some(j) = ib {
                global.add(*i, *j, ke[(a, b)]);
            }
        }
    }
}

/// Adds an element vector into a global vector, skipping the clamped DOFs.
pub(crate) fn scatter_vector(structure: &Structure, e: usize, fe: &Vector6<f64>, global: &mut [f64]) {
    for (a, ia) in structure.element_dofs(e).iter().enumerate() {
        if let Some(i) = ia {
            global[*i] += fe[a];
        }
    }
}

/// An empty global band matrix for `structure`.
pub(crate) fn global_matrix(structure: &Structure) -> BandMatrix {
    let w = structure.half_bandwidth();
    BandMatrix::zeros(structure.dofs(), w, w)
}

/// Assembles M, G, K and the unit loads f_j; the geometric stiffness is left to
/// [`crate::fe::stiffening`].
pub fn assemble(structure: &Structure) -> LinearSystem {
    let n = structure.dofs();
    let mut mass = global_matrix(structure);
    let mut gyroscopic = global_matrix(structure);
    let mut stiffness = global_matrix(structure);
    let mut loads: PerTerm<Vec<f64>> = PerTerm::from_fn(|_| vec![0.0; n]);
    for (e, element) in structure.elements().iter().enumerate() {
        scatter_matrix(structure, e, &element.mass(), &mut mass);
        scatter_matrix(structure, e, &element.gyroscopic(), &mut gyroscopic);
        scatter_matrix(structure, e, &element.stiffness(), &mut stiffness);
        let fe = element.unit_loads();
        for j in LoadTerm::ALL {
            scatter_vector(structure, e, &fe[j], &mut loads[j]);
        }
    }
    // A point mass m with rotary inertia J at r0: M += diag(m, m, J), G += m J on (u, v), and the
    // unit loads -m a_hat_j(r0) on (u, v), -J on phi for the angular acceleration.
    let mut rotary = false;
    for (point, node) in structure.masses() {
        let Some(d) = structure.node_dofs(node) else { continue };
        let (m, r0) = (point.mass, structure.nodes()[node]);
        mass.add(d, d, m);
        mass.add(d + 1, d + 1, m);
        mass.add(d + 2, d + 2, point.inertia);
        rotary |= point.inertia != 0.0;
        gyroscopic.add(d, d + 1, -m);
        gyroscopic.add(d + 1, d, m);
        for j in LoadTerm::ALL {
            let a = unit_acceleration(j, r0);
            loads[j][d] -= m * a[0];
            loads[j][d + 1] -= m * a[1];
        }
        loads[LoadTerm::SpinAcceleration][d + 2] -= point.inertia;
    }
    let centrifugal = rotary.then(|| {
        let mut t = mass.clone();
        for (point, node) in structure.masses() {
            if let Some(d) = structure.node_dofs(node) {
                t.add(d + 2, d + 2, -point.inertia);
            }
        }
        t
    });
    LinearSystem {
        mass,
        centrifugal,
        gyroscopic,
        stiffness,
        geometric: None,
        loads,
        damping: None,
        elastic: Some(ElasticForces::new(structure)),
    }
}

/// `lambda_max(K_e, M_e)` of one element: the largest eigenvalue of `L^-1 K_e L^-T`, `M_e = L L^T`.
fn element_eigenvalue_bound(element: &crate::model::structure::Element) -> f64 {
    let Some(l) = element.mass().cholesky() else { return 0.0 };
    let l_inv = l.l().try_inverse().unwrap_or_else(Matrix6::zeros);
    let a = l_inv * element.stiffness() * l_inv.transpose();
    a.symmetric_eigenvalues().max()
}

/// The undeformed structure as a rigid body about the hub centre (hub axes): its beams' and its
/// point masses' (clamped ones too: they turn with the hub).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    /// kg.
    pub mass: f64,
    /// `sum m r`, kg m.
    pub first_moment: [f64; 2],
    /// `sum m |r|^2 + I`, kg m^2.
    pub inertia: f64,
}

impl RigidBody {
    pub fn of(structure: &Structure) -> RigidBody {
        let nodes = structure.nodes();
        let mut body = RigidBody { mass: 0.0, first_moment: [0.0; 2], inertia: 0.0 };
        for (k, e) in structure.elements().iter().enumerate() {
            let (r, l) = (nodes[structure.element_nodes(k)[0]], e.length);
            let axis = [e.angle.cos(), e.angle.sin()];
            let (mass, along) = (e.material.mass_per_length * l, r[0] * axis[0] + r[1] * axis[1]);
            body.mass += mass;
            body.first_moment[0] += mass * (r[0] + 0.5 * l * axis[0]);
            body.first_moment[1] += mass * (r[1] + 0.5 * l * axis[1]);
            body.inertia += mass * (r[0] * r[0] + r[1] * r[1] + l * along + l * l / 3.0);
        }
        for (point, node) in structure.masses() {
            let r = nodes[node];
            body.mass += point.mass;
            body.first_moment[0] += point.mass * r[0];
            body.first_moment[1] += point.mass * r[1];
            body.inertia += point.mass * (r[0] * r[0] + r[1] * r[1]) + point.inertia;
        }
        body
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// K q from the elements' deformation is K q from the band, on a tree with beams at
    /// several angles, to round-off.
    #[test]
    fn elastic_forces_from_the_deformation_are_k_q() {
        use crate::model::structure::Material;
        use crate::model::structure::{Beam, Structure};
        let s = Structure::chain(&[
            Beam { length: 3.0, angle: 0.3, elements: 4, material: Material::PAPER },
            Beam { length: 2.0, angle: -1.2, elements: 3, material: Material::PAPER },
        ]);
        let system = assemble(&s);
        let q: Vec<f64> = (0..system.order()).map(|i| ((i * 7 + 3) % 11) as f64 * 0.01 - 0.05).collect();
        let (mut band, mut elements) = (vec![0.0; q.len()], vec![0.0; q.len()]);
        system.stiffness.mul_add(1.0, &q, &mut band);
        system.elastic.as_ref().unwrap().mul_add(1.0, &q, &mut elements);
        let scale = band.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        for (a, b) in band.iter().zip(&elements) {
            assert!((a - b).abs() < 1e-12 * scale, "{a} against {b}");
        }
        // The bound is the element's highest frequency squared: above the assembled pencil's.
        let lambda =
            crate::solve::linalg::symmetric_pencil_eigen(&system.stiffness.to_dense(), &system.mass.to_dense())
                .unwrap()
                .values;
        let bound = system.elastic.as_ref().unwrap().largest_eigenvalue();
        let top = lambda.iter().fold(0.0_f64, |m, x| m.max(*x));
        assert!(top <= bound * (1.0 + 1e-9) && top > 0.3 * bound, "lambda_max {top:e}, bound {bound:e}");
    }
    use crate::model::structure::Beam;
    use crate::model::structure::Material;

    #[test]
    fn assembled_matrices_are_symmetric_and_carry_the_total_mass() {
        let beams = [
            Beam { length: 5.0, angle: 0.3, elements: 5, material: Material::PAPER },
            Beam { length: 2.0, angle: -1.2, elements: 3, material: Material::PAPER },
        ];
        let s = Structure::chain(&beams);
        let sys = assemble(&s);
        assert!(sys.mass.asymmetry() < 1e-15);
        assert!(sys.stiffness.asymmetry() < 1e-15);
        // A rigid translation along a1 carries the total mass, less the hub node's terms of the
        // first element (the hub node is clamped, so its DOFs are not in the global matrices).
        let n = s.dofs();
        let ones: Vec<f64> = (0..n).map(|i| if i % 3 == 0 { 1.0 } else { 0.0 }).collect();
        let free_mass = sys.mass.bilinear(&ones, &ones);
        let first = s.elements()[0].mass();
        let hub_share = first[(0, 0)] + 2.0 * first[(0, 3)];
        let total = s.total_mass();
        assert!((free_mass + hub_share - total).abs() < 1e-12 * total, "{free_mass} + {hub_share} vs {total}");
    }

    /// A point mass adds exactly `diag(m, m, J)` to M (and `diag(m, m, 0)` to M_t), `m J` to G
    /// on its node's (u, v), and `-m a_j(r0)` and `-J` (for omega') to the loads; nothing else.
    #[test]
    fn a_point_mass_adds_its_own_terms_only() {
        use crate::model::structure::{Layout, PointMass};
        let beams = [Beam { length: 4.0, angle: 0.5, elements: 4, material: Material::PAPER }];
        let bare = Layout::chain(&beams);
        let (m, j) = (2.5, 0.3);
        let loaded = Layout { masses: vec![PointMass { beam: 0, s: 2.0, mass: m, inertia: j }], ..bare.clone() };
        let (s0, s1) = (Structure::new(&bare), Structure::new(&loaded));
        let (a, b) = (assemble(&s0), assemble(&s1));
        let node = s1.masses().next().unwrap().1;
        let d = s1.node_dofs(node).unwrap();
        assert_eq!(d, 3, "the mass sits at the second free node");
        let r0 = s1.nodes()[node];
        let n = s1.dofs();
        for r in 0..n {
            for c in 0..n {
                let expect_m = if r == c && (r == d || r == d + 1) {
                    m
                } else if r == c && r == d + 2 {
                    j
                } else {
                    0.0
                };
                let expect_g = if (r, c) == (d, d + 1) {
                    -m
                } else if (r, c) == (d + 1, d) {
                    m
                } else {
                    0.0
                };
                assert!((b.mass.get(r, c) - a.mass.get(r, c) - expect_m).abs() < 1e-12, "M[{r},{c}]");
                assert!((b.gyroscopic.get(r, c) - a.gyroscopic.get(r, c) - expect_g).abs() < 1e-12, "G[{r},{c}]");
                let t = b.centrifugal.as_ref().expect("rotary inertia keeps M_t");
                let expect_t = if r == c && r == d + 2 { 0.0 } else { expect_m };
                assert!((t.get(r, c) - a.mass.get(r, c) - expect_t).abs() < 1e-12, "M_t[{r},{c}]");
            }
        }
        for term in LoadTerm::ALL {
            let acc = unit_acceleration(term, r0);
            for r in 0..n {
                let expect = match r {
                    _ if r == d => -m * acc[0],
                    _ if r == d + 1 => -m * acc[1],
                    _ if r == d + 2 && term == LoadTerm::SpinAcceleration => -j,
                    _ => 0.0,
                };
                assert!((b.loads[term][r] - a.loads[term][r] - expect).abs() < 1e-12, "{term:?} load at {r}");
            }
        }
        assert!(a.centrifugal.is_none(), "no rotary inertia, no M_t");
    }
}
