//! The plant a control engineer designs with: the structure on a hub of inertia J free to turn
//! about its centre, linearised at rest, as `x' = A x + B u, y = C x + D u` from the hub torque
//! (N m) to the hub angle and rate and the beam ends' deflections.
//!
//! With the coordinates `p = (q, theta)` ([`FreeHub`]): `M_a p'' + C_a p' + K_a p = e_theta tau`,
//! `M_a = [[M, b], [b^T, J_t]]`, `K_a = [[K, 0], [0, 0]]`, `C_a = [[C_d, 0], [0, 0]]`.
//! - Full basis, `x = (p, p')`: `A = [[0, I], [-M_a^-1 K_a, -M_a^-1 C_a]]`, `B = [0; M_a^-1 e_theta]`.
//! - Modal basis, `p = Phi eta` with the rigid rotation `(0, 1 / sqrt(J_t))` and the lowest
//!   flexible modes `(phi, -b^T phi / J_t)` (phi M_s-orthonormal, so Phi^T M_a Phi = I):
//!   `A = [[0, I], [-Lambda, -Phi^T C_a Phi]]`, `B = [0; Phi^T e_theta]`.
//!
//! Outputs: `hub_theta` (rad), `hub_omega` (rad/s), and each output point's `_v`, `_u` (m, along
//! its beam's transverse axis and axis, first order, in the hub frame). D is zero.

use nalgebra::DMatrix;

use crate::analysis::vibration::{checked_pencil, FreeHub};
use crate::fe::assembly::LinearSystem;
use crate::model::structure::{Structure, NODE_DOFS};
use crate::solve::linalg::EigenError;

/// A linear time-invariant model `x' = A x + B u, y = C x + D u`, each row and column named.
#[derive(Clone, Debug)]
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
}

/// The state-space model of the structure on a free hub of inertia `inertia` (kg m^2), at rest:
/// in the full basis, or with `modes = Some(k)` in that of the rigid rotation and the k lowest
/// flexible modes (each eigenpair's backward error checked).
pub fn free_hub_state_space(
    system: &LinearSystem,
    structure: &Structure,
    inertia: f64,
    modes: Option<usize>,
) -> Result<StateSpace, EigenError> {
    let hub = FreeHub::new(system, structure, inertia, None);
    let n = system.order();
    let outputs = Outputs::of(structure, n);
    match modes {
        None => full_basis(system, &hub, structure, outputs),
        Some(k) => modal_basis(system, &hub, k.min(n), outputs),
    }
}

/// The outputs as rows over p = (q, theta): hub_theta first, then each point's `_v` and `_u`
/// (hub_omega is hub_theta's row read on p').
struct Outputs {
    names: Vec<String>,
    rows: DMatrix<f64>,
}

impl Outputs {
    fn of(structure: &Structure, n: usize) -> Outputs {
        let mut names = vec!["hub_theta".to_owned()];
        let mut rows = vec![vec![0.0; n + 1]];
        rows[0][n] = 1.0;
        for point in structure.output_points() {
            let Some(d) = structure.node_dofs(point.node) else { continue };
            let (s, c) = structure.beams()[point.beam].angle.sin_cos();
            let (mut v, mut u) = (vec![0.0; n + 1], vec![0.0; n + 1]);
            (v[d], v[d + 1], u[d], u[d + 1]) = (-s, c, c, s);
            names.extend([format!("{}_v", point.name), format!("{}_u", point.name)]);
            rows.extend([v, u]);
        }
        Outputs { rows: DMatrix::from_fn(rows.len(), n + 1, |i, j| rows[i][j]), names }
    }
}

/// `a` (of order n) bordered by a zero row and column for the hub angle.
fn bordered(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let mut out = DMatrix::zeros(n + 1, n + 1);
    out.view_mut((0, 0), (n, n)).copy_from(a);
    out
}

/// The plant of the second-order form `p'' = -S p - R p' + g tau` in the coordinates named
/// `coordinates`, the outputs `names` with their `rows` over p (the first also read on p', as
/// hub_omega):
/// `x = (p, p')`, `A = [[0, I], [-S, -R]]`, `B = [0; g]`, D zero.
fn plant(
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
    g: &[f64],
    names: &[String],
    rows: &DMatrix<f64>,
    coordinates: Vec<String>,
) -> StateSpace {
    let k = g.len();
    let mut a = DMatrix::zeros(2 * k, 2 * k);
    a.view_mut((0, k), (k, k)).fill_with_identity();
    a.view_mut((k, 0), (k, k)).copy_from(&(-s));
    a.view_mut((k, k), (k, k)).copy_from(&(-r));
    let mut b = DMatrix::zeros(2 * k, 1);
    b.view_mut((k, 0), (k, 1)).copy_from_slice(g);
    let mut c = DMatrix::zeros(rows.nrows() + 1, 2 * k);
    c.view_mut((0, 0), (1, k)).copy_from(&rows.row(0));
    c.view_mut((1, k), (1, k)).copy_from(&rows.row(0));
    c.view_mut((2, 0), (rows.nrows() - 1, k)).copy_from(&rows.rows(1, rows.nrows() - 1));
    let mut outputs = vec![names[0].clone(), "hub_omega".to_owned()];
    outputs.extend(names[1..].iter().cloned());
    let states = coordinates.iter().cloned().chain(coordinates.iter().map(|s| format!("{s}_rate"))).collect();
    StateSpace { d: DMatrix::zeros(c.nrows(), 1), a, b, c, states, inputs: vec!["hub_torque".to_owned()], outputs }
}

fn full_basis(
    system: &LinearSystem,
    hub: &FreeHub,
    structure: &Structure,
    outputs: Outputs,
) -> Result<StateSpace, EigenError> {
    let n = system.order();
    let mut m = bordered(&system.mass.to_dense());
    for i in 0..n {
        (m[(i, n)], m[(n, i)]) = (hub.coupling[i], hub.coupling[i]);
    }
    m[(n, n)] = hub.total_inertia;
    // M_a is positive definite: its Schur complement M - b b^T / J_t is the flexible modes' mass.
    let inverse = m.cholesky().ok_or(EigenError::MassNotDefinite)?.inverse();
    let stiffness = &inverse * bordered(&system.stiffness.to_dense());
    let damping = &inverse * damping(system);
    let g: Vec<f64> = inverse.column(n).iter().copied().collect();
    let mut coordinates = vec![String::new(); n + 1];
    for node in 0..structure.nodes().len() {
        if let Some(d) = structure.node_dofs(node) {
            for (j, component) in ["u", "v", "phi"].iter().enumerate().take(NODE_DOFS) {
                coordinates[d + j] = format!("node{node}_{component}");
            }
        }
    }
    coordinates[n] = "hub_theta".to_owned();
    Ok(plant(&stiffness, &damping, &g, &outputs.names, &outputs.rows, coordinates))
}

/// `C_a`: the structural damping on q, none on the hub angle.
fn damping(system: &LinearSystem) -> DMatrix<f64> {
    let n = system.order();
    system.damping.as_ref().map_or_else(|| DMatrix::zeros(n + 1, n + 1), |d| bordered(&d.to_dense()))
}

fn modal_basis(system: &LinearSystem, hub: &FreeHub, count: usize, outputs: Outputs) -> Result<StateSpace, EigenError> {
    let n = system.order();
    let pairs = checked_pencil(&hub.flexible.stiffness, &hub.flexible.mass, count)?;
    let mut phi = DMatrix::zeros(n + 1, count + 1);
    phi[(n, 0)] = 1.0 / hub.total_inertia.sqrt();
    let mut lambda = vec![0.0; count + 1];
    for j in 0..count {
        let x = pairs.vectors.column(j);
        phi.view_mut((0, j + 1), (n, 1)).copy_from(&x);
        phi[(n, j + 1)] = -hub.coupling.iter().zip(x.iter()).map(|(b, x)| b * x).sum::<f64>() / hub.total_inertia;
        lambda[j + 1] = pairs.values[j];
    }
    let modal_damping = phi.transpose() * damping(system) * &phi;
    let g: Vec<f64> = phi.row(n).iter().copied().collect();
    let rows = &outputs.rows * &phi;
    let coordinates = std::iter::once("rigid".to_owned()).chain((1..=count).map(|k| format!("mode{k}"))).collect();
    let stiffness = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(lambda));
    Ok(plant(&stiffness, &modal_damping, &g, &outputs.names, &rows, coordinates))
}
