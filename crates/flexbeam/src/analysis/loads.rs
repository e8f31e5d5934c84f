//! Section loads at every beam's root: the axial force N, the shear Q and the bending moment M
//! that the beam applies to what it is mounted on (the hub, or the parent beam at a joint),
//! in the beam's undeformed axes turning with the hub: N along b1 (tension positive), Q along
//! b2, M counterclockwise (docs/design.md, "Section loads").
//!
//! Every model takes them as the resultant of the loads on all that is outboard of the section,
//! `r_a`, the force and moment (about the root point) that the support exerts on the beam and
//! its outboard beams; the loads are `(N, Q, M) = -r_a` in beam axes. In the linear models (hub
//! frame) this is the force summation over that subtree T with the rigid-body modes `Phi_a` of a
//! turn about the root point (docs/design.md, "Section loads"):
//!
//! `r_a = Phi_a^T [M q'' + (alpha M + 2 omega G) q' + (sum_j c_j K_Gj + omega' G - omega^2 M_t) q - sum_j c_j f_j]_T`,
//!
//! the equations of [`crate::fe::assembly::LinearSystem`] restricted to T's elements and point
//! masses. The elastic forces `K q` (and the stiffness-proportional damping) drop out, since
//! `K_e Phi_a = 0` for every element: no round-off of `K q` at fine meshes, and the same loads
//! from a reduced model's accelerations as from the full model's, where the element's own
//! `K_e q_e` would need the axial and high modes a reduced basis leaves out. A cantilever under a
//! uniform load q gets `M = q L^2 / 2` and `Q = q L` exactly, a spinning one the centrifugal
//! tension `m omega^2 (r L + L^2 / 2)`. The nonlinear model reads its root element's equation
//! at the root node instead ([`crate::fe::nonlinear::NonlinearModel::root_loads`]), which is the same
//! resultant where every other node is in equilibrium.

use nalgebra::{DMatrix, Matrix3, Matrix3x6, Vector3};

use crate::fe::assembly::LinearSystem;
use crate::fe::element::{from_support_force, unit_acceleration, PER_BEAM};
use crate::fe::stiffening::{unit_axial_forces, AxialForce};
use crate::model::motion::MotionState;
use crate::model::motion::{LoadTerm, PerTerm};
use crate::model::structure::Structure;
use crate::solve::linalg::Singular;

/// The CSV columns of the section loads: `<beam>_root_M`, `<beam>_root_Q`, `<beam>_root_N`.
pub fn columns(beams: &[String]) -> Vec<String> {
    beams.iter().flat_map(|b| ["M", "Q", "N"].map(|x| format!("{b}_root_{x}"))).collect()
}

/// The force summation of a linear model: per beam root, the rigid-body projections `Phi_a^T X_T`
/// (3 rows, one column per coordinate) of its subtree's matrices and loads.
#[derive(Clone, Debug)]
pub(crate) struct SectionLoads {
    roots: Vec<Root>,
    /// Rayleigh's mass-proportional damping, 1/s.
    alpha: f64,
}

#[derive(Clone, Debug)]
struct Root {
    angle: f64,
    /// The coordinates the rows below read (those of the subtree's nodes, or all modal ones).
    columns: Vec<usize>,
    mass: DMatrix<f64>,
    centrifugal: DMatrix<f64>,
    gyroscopic: DMatrix<f64>,
    /// `Phi_a^T K_Gj`, when the model has the motion-induced stiffness.
    geometric: Option<PerTerm<DMatrix<f64>>>,
    loads: PerTerm<Vector3<f64>>,
}

impl Root {
    /// The force summation at the root of beam b: `Phi_a^T` of the mass, centrifugal (`M_t`),
    /// gyroscopic and motion-induced stiffness matrices and of the unit loads of every element
    /// and point mass outboard of the section (`outboard[k]`: beam k is b or outboard of it),
    /// with `Phi_a` the rigid-body modes of a turn about the root point. A point mass at the root
    /// node sits at the joint, not outboard of it.
    fn summed_over(structure: &Structure, b: usize, outboard: &[bool], axial: Option<&[PerTerm<AxialForce>]>) -> Root {
        let n = structure.dofs();
        let beams = structure.beams().len();
        let about_node = structure.root_node(b);
        let about = structure.nodes()[about_node];
        let zeros = || DMatrix::zeros(3, n);
        let mut root = Root {
            angle: structure.beams()[b].angle,
            columns: (0..n).collect(),
            mass: zeros(),
            centrifugal: zeros(),
            gyroscopic: zeros(),
            geometric: axial.map(|_| PerTerm::from_fn(|_| zeros())),
            loads: PerTerm::from_fn(|_| Vector3::zeros()),
        };
        for k in (0..beams).filter(|&k| outboard[k]) {
            for e in structure.beam_elements(k) {
                let element = &structure.elements()[e];
                let nodes = structure.element_nodes(e);
                let mut phi_t = Matrix3x6::zeros();
                for (i, node) in nodes.iter().enumerate() {
                    phi_t.fixed_columns_mut::<3>(3 * i).copy_from(&rigid_rows(structure.nodes()[*node], about));
                }
                let dofs = structure.element_dofs(e);
                let scatter = |rows: Matrix3x6<f64>, into: &mut DMatrix<f64>| {
                    for (i, d) in dofs.iter().enumerate() {
                        if let Some(d) = d {
                            let mut column = into.column_mut(*d);
                            column += rows.column(i);
                        }
                    }
                };
                let mass = phi_t * element.mass();
                scatter(mass, &mut root.mass);
                scatter(mass, &mut root.centrifugal);
                scatter(phi_t * element.gyroscopic(), &mut root.gyroscopic);
                if let (Some(kg), Some(forces)) = (root.geometric.as_mut(), axial) {
                    for j in LoadTerm::ALL {
                        let n = forces[e][j];
                        scatter(phi_t * element.geometric_stiffness(n.n0, n.p0, n.p1), &mut kg[j]);
                    }
                }
                let f = element.unit_loads();
                for j in LoadTerm::ALL {
                    root.loads[j] += phi_t * f[j];
                }
            }
        }
        // Point masses outboard of the section (one at the root node sits at the joint).
        for (point, node) in structure.masses().filter(|(p, node)| outboard[p.beam] && *node != about_node) {
            let Some(d) = structure.node_dofs(node) else { continue };
            let (m, r0) = (point.mass, structure.nodes()[node]);
            let phi_t = rigid_rows(r0, about);
            let add = |x: Matrix3<f64>, into: &mut DMatrix<f64>| {
                let mut block = into.fixed_view_mut::<3, 3>(0, d);
                block += phi_t * x;
            };
            add(Matrix3::from_diagonal(&Vector3::new(m, m, point.inertia)), &mut root.mass);
            add(Matrix3::from_diagonal(&Vector3::new(m, m, 0.0)), &mut root.centrifugal);
            add(Matrix3::new(0.0, -m, 0.0, m, 0.0, 0.0, 0.0, 0.0, 0.0), &mut root.gyroscopic);
            for j in LoadTerm::ALL {
                let a = unit_acceleration(j, r0);
                let spin = if j == LoadTerm::SpinAcceleration { point.inertia } else { 0.0 };
                root.loads[j] += phi_t * Vector3::new(-m * a[0], -m * a[1], -spin);
            }
        }
        root.keep_read_columns();
        root
    }

    /// Drops the columns no row reads (coordinates outside the subtree).
    fn keep_read_columns(&mut self) {
        let read = |j: usize| {
            let mut matrices = vec![&self.mass, &self.centrifugal, &self.gyroscopic];
            matrices.extend(self.geometric.iter().flat_map(|kg| kg.iter()));
            matrices.iter().any(|m| m.column(j).iter().any(|x| *x != 0.0))
        };
        let columns: Vec<usize> = self.columns.iter().copied().filter(|&j| read(j)).collect();
        self.mass = self.mass.select_columns(&columns);
        self.centrifugal = self.centrifugal.select_columns(&columns);
        self.gyroscopic = self.gyroscopic.select_columns(&columns);
        if let Some(kg) = self.geometric.as_mut() {
            *kg = kg.map(|k| k.select_columns(&columns));
        }
        self.columns = columns;
    }
}

/// `outboard[b][k]`: beam k is beam b or outboard of it, from each beam's parent (parents come
/// first).
fn outboard_beams(structure: &Structure) -> Vec<Vec<bool>> {
    let beams = structure.beams().len();
    let mut outboard = vec![vec![false; beams]; beams];
    for b in 0..beams {
        for k in b..beams {
            outboard[b][k] = k == b || structure.parent_beam(k).is_some_and(|p| outboard[b][p]);
        }
    }
    outboard
}

/// The rigid-body modes of a turn about `about` at a node at `x`, as rows of `Phi^T` (3 x 3):
/// translations along a1 and a2, and the turn `(u, v, phi) = (-(y - y_a), x - x_a, 1)`.
fn rigid_rows(x: [f64; 2], about: [f64; 2]) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -(x[1] - about[1]), x[0] - about[0], 1.0)
}

impl SectionLoads {
    /// The force summation of the full model `system` of `structure` (with its stiffening, when
    /// it has it), damped by `alpha M` (the `beta K` part does not load a section's resultant).
    pub fn new(structure: &Structure, system: &LinearSystem, alpha: f64) -> Result<Self, Singular> {
        let axial = match system.geometric {
            Some(_) => Some(unit_axial_forces(structure, system)?),
            None => None,
        };
        let outboard = outboard_beams(structure);
        let roots = (0..structure.beams().len())
            .map(|b| Root::summed_over(structure, b, &outboard[b], axial.as_deref()))
            .collect();
        Ok(Self { roots, alpha })
    }

    /// The same force summation for the coordinates p of `q = Phi p` (a reduced model).
    pub(crate) fn project(&self, phi: &DMatrix<f64>) -> Self {
        let roots = self
            .roots
            .iter()
            .map(|r| {
                let phi = phi.select_rows(&r.columns);
                Root {
                    angle: r.angle,
                    columns: (0..phi.ncols()).collect(),
                    mass: &r.mass * &phi,
                    centrifugal: &r.centrifugal * &phi,
                    gyroscopic: &r.gyroscopic * &phi,
                    geometric: r.geometric.as_ref().map(|kg| kg.map(|k| k * &phi)),
                    loads: r.loads,
                }
            })
            .collect();
        Self { roots, alpha: self.alpha }
    }

    /// `[M, Q, N]` of every beam root into `out` for the model's coordinates, rates and
    /// accelerations `q`, `v`, `a` at motion `state`.
    pub(crate) fn evaluate(&self, q: &[f64], v: &[f64], a: &[f64], state: &MotionState, out: &mut [f64]) {
        let (omega, c) = (state.omega, &state.c);
        for (k, root) in self.roots.iter().enumerate() {
            // `m x` over the columns read: a 3-row matrix's columns are contiguous triples.
            let times = |m: &DMatrix<f64>, x: &[f64]| -> Vector3<f64> {
                m.as_slice()
                    .chunks_exact(3)
                    .zip(&root.columns)
                    .fold(Vector3::zeros(), |r, (col, i)| r + Vector3::new(col[0], col[1], col[2]) * x[*i])
            };
            let mut r = times(&root.mass, a) + times(&root.gyroscopic, v) * (2.0 * omega);
            if self.alpha != 0.0 {
                r += times(&root.mass, v) * self.alpha;
            }
            r += times(&root.gyroscopic, q) * c[LoadTerm::SpinAcceleration]
                - times(&root.centrifugal, q) * c[LoadTerm::SpinSquared];
            if let Some(kg) = &root.geometric {
                for (cj, kgj) in c.iter().zip(kg.iter()) {
                    if *cj != 0.0 {
                        r += times(kgj, q) * *cj;
                    }
                }
            }
            for (cj, fj) in c.iter().zip(root.loads.iter()) {
                r -= fj * *cj;
            }
            out[PER_BEAM * k..PER_BEAM * (k + 1)].copy_from_slice(&from_support_force([r[0], r[1], r[2]], root.angle));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assembly::assemble;
    use crate::model::structure::Material;
    use crate::model::structure::{Beam, Layout, Mount, PointMass};

    /// Two beams on the hub: each root's force summation reads its own beam's coordinates and no
    /// other (the other subtree's loads do not pass through this section).
    #[test]
    fn each_root_reads_only_its_subtree() {
        let beam = |angle: f64| Beam { length: 2.0, angle, elements: 3, material: Material::PAPER };
        let layout = Layout {
            beams: vec![beam(0.0), beam(std::f64::consts::PI)],
            mounts: vec![Mount::Hub { root: [0.5, 0.0] }, Mount::Hub { root: [-0.5, 0.0] }],
            names: vec!["east".into(), "west".into()],
            masses: vec![],
        };
        let structure = Structure::new(&layout);
        let loads = SectionLoads::new(&structure, &assemble(&structure), 0.0).unwrap();
        // Beam k's three free nodes own DOFs 9 k .. 9 k + 8.
        for (k, root) in loads.roots.iter().enumerate() {
            assert_eq!(root.columns, (9 * k..9 * k + 9).collect::<Vec<_>>(), "root {k}");
            assert_eq!(root.mass.ncols(), 9);
        }
    }

    /// A tree under every load term at once: each root carries the inertia of what is outboard
    /// of it, `r_a = sum dm acc` and `M_a = sum (x - x_a) x dm acc + sum J phi''`, integrated
    /// along each beam by Simpson's rule (exact: the integrand is quadratic in the arc length),
    /// and the loads are `(N, Q, M) = -(r_a . b1, r_a . b2, M_a)`. At rest (q = q' = q'' = 0)
    /// at both roots: `acc = (c_1, c_2) + omega' z x x - omega^2 x` and `phi'' = omega'`. Then the
    /// tip beam (every node of it free, so a rigid motion is one of its states) displaced,
    /// moving and accelerating rigidly (`q = t + theta z x (x - x_a)`, and the same form for q'
    /// and q''), without the motion-induced stiffness (whose `K_G q` a turn would load): `acc`
    /// at `x + q`, plus `2 omega z x q' + q''`, and `phi'' = omega' + theta''`. The point
    /// masses: one inside the arm (splitting an element), one with rotary inertia at the arm's
    /// end (the joint, inboard of the tip beam's root), one with rotary inertia at the tip.
    #[test]
    fn a_trees_root_loads_are_the_inertia_outboard_of_each_root() {
        let material = Material::PAPER;
        let beam = |length: f64, angle_deg: f64, elements: usize| Beam {
            length,
            angle: angle_deg.to_radians(),
            elements,
            material,
        };
        let mass = |beam: usize, s: f64, mass: f64, inertia: f64| PointMass { beam, s, mass, inertia };
        let hub_root = [0.8, -0.3];
        let layout = Layout {
            beams: vec![beam(3.0, 20.0, 4), beam(1.5, 110.0, 3)],
            mounts: vec![Mount::Hub { root: hub_root }, Mount::Beam(0)],
            names: vec!["arm".into(), "tip".into()],
            masses: vec![mass(0, 1.3, 0.7, 0.0), mass(0, 3.0, 0.4, 0.05), mass(1, 1.5, 0.25, 0.02)],
        };
        let structure = Structure::new(&layout);
        let loads = SectionLoads::new(&structure, &assemble(&structure), 0.0).unwrap();
        // Without the motion-induced stiffness, whose `K_G q` a turn would load.
        let unstiffened =
            SectionLoads::new(&structure, &LinearSystem { geometric: None, ..assemble(&structure) }, 0.0).unwrap();
        let c = [0.3, -1.1, 0.7, 2.0];
        let state = MotionState { omega: 2f64.sqrt(), c: PerTerm(c) };
        let cross = |p: [f64; 2]| [-p[1], p[0]];
        // The arm's root on the hub, the tip beam's at the arm's end.
        let root_of = |k: usize| {
            let (a, l) = (layout.beams[0].angle, layout.beams[0].length);
            if k == 0 {
                hub_root
            } else {
                [hub_root[0] + l * a.cos(), hub_root[1] + l * a.sin()]
            }
        };
        let at = |k: usize, s: f64| {
            let (root, angle) = (root_of(k), layout.beams[k].angle);
            [root[0] + s * angle.cos(), root[1] + s * angle.sin()]
        };
        // A rigid state of the tip beam about its root: translation t, turn theta.
        let rigid = |t: [f64; 2], theta: f64| {
            let about = root_of(1);
            let mut x = vec![0.0; structure.dofs()];
            for node in 0..structure.nodes().len() {
                if let Some(d) = structure.node_dofs(node) {
                    let r = structure.nodes()[node];
                    let turn = cross([r[0] - about[0], r[1] - about[1]]);
                    x[d..d + 3].copy_from_slice(&[t[0] + theta * turn[0], t[1] + theta * turn[1], theta]);
                }
            }
            x
        };
        let rest = (([0.0; 2], 0.0), ([0.0; 2], 0.0), ([0.0; 2], 0.0));
        let moving = (([0.01, -0.02], 0.15), ([0.3, 0.1], -0.2), ([-0.4, 0.6], 0.5));
        for (loads, roots, (q, qv, qa)) in [(&loads, vec![0, 1], rest), (&unstiffened, vec![1], moving)] {
            let mut out = vec![0.0; PER_BEAM * 2];
            loads.evaluate(&rigid(q.0, q.1), &rigid(qv.0, qv.1), &rigid(qa.0, qa.1), &state, &mut out);
            for b in roots {
                let about = root_of(b);
                // The hub-frame acceleration of the point at x in the state above.
                let acc = |x: [f64; 2]| {
                    let arm = [x[0] - about[0], x[1] - about[1]];
                    let displaced = cross(arm);
                    let y = [x[0] + q.0[0] + q.1 * displaced[0], x[1] + q.0[1] + q.1 * displaced[1]];
                    let (turn_y, turn_arm) = (cross(y), cross(arm));
                    let rate = [qv.0[0] + qv.1 * turn_arm[0], qv.0[1] + qv.1 * turn_arm[1]];
                    let coriolis = cross(rate);
                    let relative = [qa.0[0] + qa.1 * turn_arm[0], qa.0[1] + qa.1 * turn_arm[1]];
                    std::array::from_fn::<f64, 2, _>(|i| {
                        c[i] + c[2] * turn_y[i] - c[3] * y[i] + 2.0 * state.omega * coriolis[i] + relative[i]
                    })
                };
                let mut r = [0.0; 3];
                let mut add = |x: [f64; 2], dm: f64| {
                    let g = acc(x);
                    let f = [dm * g[0], dm * g[1], dm * ((x[0] - about[0]) * g[1] - (x[1] - about[1]) * g[0])];
                    (0..3).for_each(|i| r[i] += f[i]);
                };
                let outboard: &[usize] = if b == 0 { &[0, 1] } else { &[1] };
                for &k in outboard {
                    let l = layout.beams[k].length;
                    for (s, weight) in [(0.0, 1.0), (0.5 * l, 4.0), (l, 1.0)] {
                        add(at(k, s), material.mass_per_length * l * weight / 6.0);
                    }
                }
                // The joint's mass sits inboard of the tip beam's root.
                let masses: Vec<&PointMass> =
                    layout.masses.iter().filter(|p| outboard.contains(&p.beam) && !(b == 1 && p.beam == 0)).collect();
                for p in &masses {
                    add(at(p.beam, p.s), p.mass);
                }
                r[2] += masses.iter().map(|p| p.inertia * (c[2] + qa.1)).sum::<f64>();
                let angle = layout.beams[b].angle;
                let (b1, b2) = ([angle.cos(), angle.sin()], [-angle.sin(), angle.cos()]);
                let expected = [-r[2], -(r[0] * b2[0] + r[1] * b2[1]), -(r[0] * b1[0] + r[1] * b1[1])];
                let scale = expected.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                for i in 0..3 {
                    let got = out[PER_BEAM * b + i];
                    assert!(
                        (got - expected[i]).abs() < 1e-12 * scale,
                        "root {b}, {}: {got} vs {}",
                        ["M", "Q", "N"][i],
                        expected[i]
                    );
                }
            }
        }
    }
}
