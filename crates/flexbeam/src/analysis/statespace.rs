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

use crate::analysis::vibration::FreeHub;
use crate::fe::assembly::LinearSystem;
use crate::model::structure::{Structure, NODE_DOFS};
use crate::solve::linalg::{backward_error, symmetric_pencil_eigen, EigenError, RESIDUAL_LIMIT};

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
    let hub = FreeHub::new(system, structure, inertia);
    let n = system.order();
    let outputs = output_rows(structure, n);
    match modes {
        None => full_basis(system, &hub, structure, &outputs),
        Some(k) => modal_basis(system, &hub, k.min(n), &outputs),
    }
}

/// The output rows over p = (q, theta): hub_theta, then each point's `_v` and `_u` (hub_omega
/// is hub_theta's row on p'). Names with them.
fn output_rows(structure: &Structure, n: usize) -> Vec<(String, Vec<f64>)> {
    let mut theta = vec![0.0; n + 1];
    theta[n] = 1.0;
    let mut rows = vec![("hub_theta".to_owned(), theta)];
    for point in structure.output_points() {
        let Some(d) = structure.node_dofs(point.node) else { continue };
        let (s, c) = structure.beams()[point.beam].angle.sin_cos();
        let (mut v, mut u) = (vec![0.0; n + 1], vec![0.0; n + 1]);
        (v[d], v[d + 1], u[d], u[d + 1]) = (-s, c, c, s);
        rows.push((format!("{}_v", point.name), v));
        rows.push((format!("{}_u", point.name), u));
    }
    rows
}

/// `M_a`, `K_a`, `C_a` dense, of order n + 1.
fn augmented(system: &LinearSystem, hub: &FreeHub) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = system.order();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&system.mass.to_dense());
    for i in 0..n {
        (m[(i, n)], m[(n, i)]) = (hub.coupling[i], hub.coupling[i]);
    }
    m[(n, n)] = hub.total_inertia;
    let pad = |a: Option<DMatrix<f64>>| {
        let mut out = DMatrix::zeros(n + 1, n + 1);
        if let Some(a) = a {
            out.view_mut((0, 0), (n, n)).copy_from(&a);
        }
        out
    };
    (m, pad(Some(system.stiffness.to_dense())), pad(system.damping.as_ref().map(|d| d.to_dense())))
}

/// A, B, C, D from the second-order form `p'' = -S p - R p' + g tau` in coordinates of size r,
/// with the output rows `out` over p (the first also read on p', as the rate).
fn first_order(
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
    g: &[f64],
    out: &[Vec<f64>],
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let k = g.len();
    let mut a = DMatrix::zeros(2 * k, 2 * k);
    a.view_mut((0, k), (k, k)).fill_with_identity();
    a.view_mut((k, 0), (k, k)).copy_from(&(-s));
    a.view_mut((k, k), (k, k)).copy_from(&(-r));
    let mut b = DMatrix::zeros(2 * k, 1);
    for i in 0..k {
        b[(k + i, 0)] = g[i];
    }
    let mut c = DMatrix::zeros(out.len() + 1, 2 * k);
    for j in 0..k {
        c[(0, j)] = out[0][j];
        c[(1, k + j)] = out[0][j];
        for (i, row) in out.iter().enumerate().skip(1) {
            c[(i + 1, j)] = row[j];
        }
    }
    (a, b, c)
}

fn named(outputs: &[(String, Vec<f64>)]) -> Vec<String> {
    let mut names = vec![outputs[0].0.clone(), "hub_omega".to_owned()];
    names.extend(outputs[1..].iter().map(|(name, _)| name.clone()));
    names
}

fn full_basis(
    system: &LinearSystem,
    hub: &FreeHub,
    structure: &Structure,
    outputs: &[(String, Vec<f64>)],
) -> Result<StateSpace, EigenError> {
    let n = system.order();
    let (m, k, c) = augmented(system, hub);
    // M_a is positive definite: its Schur complement M - b b^T / J_t is the flexible modes' mass.
    let inverse = m.cholesky().ok_or(EigenError::MassNotDefinite)?.inverse();
    let mut g = vec![0.0; n + 1];
    g.copy_from_slice(inverse.column(n).as_slice());
    let rows: Vec<Vec<f64>> = outputs.iter().map(|(_, r)| r.clone()).collect();
    let (a, b, c) = first_order(&(&inverse * k), &(&inverse * c), &g, &rows);
    let mut coordinates = vec![String::new(); n + 1];
    for node in 0..structure.nodes().len() {
        if let Some(d) = structure.node_dofs(node) {
            for (j, component) in ["u", "v", "phi"].iter().enumerate().take(NODE_DOFS) {
                coordinates[d + j] = format!("node{node}_{component}");
            }
        }
    }
    coordinates[n] = "hub_theta".to_owned();
    let states = coordinates.iter().cloned().chain(coordinates.iter().map(|s| format!("{s}_rate"))).collect();
    Ok(StateSpace {
        d: DMatrix::zeros(c.nrows(), 1),
        a,
        b,
        c,
        states,
        inputs: vec!["hub_torque".to_owned()],
        outputs: named(outputs),
    })
}

fn modal_basis(
    system: &LinearSystem,
    hub: &FreeHub,
    count: usize,
    outputs: &[(String, Vec<f64>)],
) -> Result<StateSpace, EigenError> {
    let n = system.order();
    let flexible = &hub.flexible;
    let pairs = symmetric_pencil_eigen(&flexible.stiffness.to_dense(), &flexible.mass.to_dense())?;
    let (abs_k, abs_m) = (flexible.stiffness.abs(), flexible.mass.abs());
    let mut phi = DMatrix::zeros(n + 1, count + 1);
    phi[(n, 0)] = 1.0 / hub.total_inertia.sqrt();
    let mut lambda = vec![0.0; count + 1];
    for j in 0..count {
        let x = pairs.vectors.column(j);
        let residual =
            backward_error(&flexible.stiffness, &abs_k, &flexible.mass, &abs_m, pairs.values[j], x.as_slice());
        if !(residual <= RESIDUAL_LIMIT) {
            return Err(EigenError::Residual { residual });
        }
        phi.view_mut((0, j + 1), (n, 1)).copy_from(&x);
        phi[(n, j + 1)] = -hub.coupling.iter().zip(x.iter()).map(|(b, x)| b * x).sum::<f64>() / hub.total_inertia;
        lambda[j + 1] = pairs.values[j];
    }
    let (_, _, c_a) = augmented(system, hub);
    let damping = phi.transpose() * c_a * &phi;
    let g: Vec<f64> = phi.row(n).iter().copied().collect();
    let rows: Vec<Vec<f64>> =
        outputs.iter().map(|(_, r)| (DMatrix::from_row_slice(1, n + 1, r) * &phi).iter().copied().collect()).collect();
    let (a, b, c) = first_order(&DMatrix::from_diagonal(&nalgebra::DVector::from_vec(lambda)), &damping, &g, &rows);
    let coordinates: Vec<String> =
        std::iter::once("rigid".to_owned()).chain((1..=count).map(|k| format!("mode{k}"))).collect();
    let states = coordinates.iter().cloned().chain(coordinates.iter().map(|s| format!("{s}_rate"))).collect();
    Ok(StateSpace {
        d: DMatrix::zeros(c.nrows(), 1),
        a,
        b,
        c,
        states,
        inputs: vec!["hub_torque".to_owned()],
        outputs: named(outputs),
    })
}
