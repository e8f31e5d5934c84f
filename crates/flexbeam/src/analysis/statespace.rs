//! The plant a control engineer designs with: the structure on a hub of inertia J free to turn
//! about its centre (or, of mass m, floating free in the plane), linearised at rest, as
//! `x' = A x + B u, y = C x + D u` from the hub torque (N m; and the force on a floating hub's
//! centre, N) to the hub angle and rate (and a floating hub's centre) and the beam ends'
//! deflections.
//!
//! With the coordinates `p = (q, h)`, h the hub's (theta, or x, y, theta; [`FreeHub`]):
//! `M_a p'' + C_a p' + K_a p = E u`, `M_a = [[M, B], [B^T, R]]`, `K_a = [[K, 0], [0, 0]]`,
//! `C_a = [[C_d, 0], [0, 0]]`, E the unit columns of h.
//! - Full basis, `x = (p, p')`: `A = [[0, I], [-M_a^-1 K_a, -M_a^-1 C_a]]`, `B = [0; M_a^-1 E]`.
//! - Modal basis, `p = Phi eta` with the rigid motions `(0, L^-T)` (R = L L^T) and the lowest
//!   flexible modes `(phi, -R^-1 B^T phi)` (phi orthonormal in `M - B R^-1 B^T`, so Phi^T M_a
//!   Phi = I): `A = [[0, I], [-Lambda, -Phi^T C_a Phi]]`, `B = [0; Phi^T E]`.
//!
//! Outputs: `hub_theta` (rad), `hub_omega` (rad/s), a floating hub's `hub_x`, `hub_y` (m, hub axes
//! at rest), and each output point's `_v`, `_u` (m, along its beam's transverse axis and axis,
//! first order, in the hub frame). D is zero.

use nalgebra::{DMatrix, DVector};

use crate::analysis::simulation::SimulationError;
use crate::analysis::statics::steady_state;
use crate::analysis::vibration::{checked_pencil, FreeHub, Hanging};
use crate::fe::assembly::{LinearSystem, RigidBody};
use crate::model::motion::{LoadTerm, PerTerm};
use crate::model::structure::{Structure, NODE_DOFS};
use crate::solve::linalg::{dot, BandMatrix, EigenError};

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

impl StateSpace {
    /// Its outputs `y = C x` every `every` steps of `dt` from rest, the input over step k linear
    /// from `inputs[k].0` to `inputs[k].1` (equal where it is held), integrated exactly: `(x, u,
    /// u')` stepped by `exp([[A, B, 0], [0, 0, I], [0, 0, 0]] dt)`.
    pub fn response(&self, dt: f64, inputs: &[(Vec<f64>, Vec<f64>)], every: usize) -> Vec<DVector<f64>> {
        let (n, m) = (self.a.nrows(), self.b.ncols());
        let mut augmented = DMatrix::zeros(n + 2 * m, n + 2 * m);
        augmented.view_mut((0, 0), (n, n)).copy_from(&(&self.a * dt));
        augmented.view_mut((0, n), (n, m)).copy_from(&(&self.b * dt));
        augmented.view_mut((n, n + m), (m, m)).fill_diagonal(dt);
        let step = augmented.exp();
        let (phi, held, ramp) = (step.view((0, 0), (n, n)), step.view((0, n), (n, m)), step.view((0, n + m), (n, m)));
        let mut x = DVector::zeros(n);
        let mut out = vec![&self.c * &x];
        for (k, (start, end)) in inputs.iter().enumerate() {
            let u = DVector::from_column_slice(start);
            let rate = (DVector::from_column_slice(end) - &u) / dt;
            x = phi * &x + held * u + ramp * rate;
            if (k + 1) % every == 0 {
                out.push(&self.c * &x);
            }
        }
        out
    }
}

/// The state-space model of the structure on a hub of inertia `inertia` (kg m^2) free to turn
/// about its centre, or with `mass` (kg) floating free, at rest: in the full basis, or with
/// `modes = Some(k)` in that of the rigid motions and the k lowest flexible modes (each
/// eigenpair's backward error checked).
pub fn free_hub_state_space(
    system: &LinearSystem,
    structure: &Structure,
    inertia: f64,
    mass: Option<f64>,
    modes: Option<usize>,
) -> Result<StateSpace, EigenError> {
    let hub = FreeHub::new(system, structure, inertia, mass);
    let n = system.order();
    let coordinates = Coordinates::of(&hub);
    let outputs = Outputs::of(structure, n, &coordinates);
    match modes {
        None => full_basis(system, &hub, structure, &coordinates, outputs),
        Some(k) => modal_basis(system, &hub, k.min(n), &coordinates, outputs),
    }
}

/// The plant of the structure on a hub of inertia `inertia` (kg m^2) about a fixed pivot,
/// linearised about its steady spin `omega` (rad/s), or at rest under gravity (held at its
/// starting angle: `hanging`; not both), in the full basis: the hybrid equations
/// ([`crate::time::hybrid`]) about the steady deflection `q_s`, `K_eff q_s = sum_j c_j f_j`
/// with `c = (-g, 0, omega^2)`, `K_eff = K + sum_j c_j K_Gj - omega^2 M_t`, with `p = (dq,
/// dtheta)`:
///
/// `M_a = [[M, b_s], [b^T, J_s]]`, `C_a = [[C_d + 2 omega G, -2 omega g_s], [2 omega f_w^T, 0]]`,
/// `K_a = [[K_eff, 0], [0, 0]]` (under gravity `[[K_eff, k], [k^T, g . s]]`, [`Hanging`]'s),
///
/// `b_s = b + (K_Gomega' + G) q_s`, `g_s = f_w - (K_Gomega^2 - M_t) q_s`, `J_s = J_t + 2 f_w^T
/// q_s` (the beams' share of the hub's angular acceleration and rate, deflected), `b =
/// -f_omega'`. `system` is stiffened where the spin stiffens it (`geometric`).
///
/// With `modes = Some(k)`, projected (Galerkin) on `p = Phi eta`: the hub's rotation `(0, 1)`
/// and the k lowest modes of the spinning structure on the hub free to turn, without Coriolis
/// (`K_eff phi = lambda (M - b b^T / J_t) phi`, each residual checked), as `(phi, 0)` (their
/// hub part, `-b^T phi / J_t`, adds only the rotation, already in the basis):
/// `Phi^T M_a Phi eta'' + Phi^T C_a Phi eta' + Phi^T K_a Phi eta = Phi^T E u`. The spin couples
/// the modes (Coriolis, the deflected borders), so the projected matrices are full.
pub fn steady_hub_state_space(
    system: &LinearSystem,
    structure: &Structure,
    inertia: f64,
    omega: f64,
    hanging: Option<&Hanging>,
    modes: Option<usize>,
) -> Result<StateSpace, SimulationError> {
    let n = system.order();
    assert!(omega == 0.0 || hanging.is_none(), "gravity turns in the frame of a spinning hub");
    let spinning;
    let (q_s, k_eff) = match hanging {
        Some(h) => (&h.sag, &h.stiffness),
        None => {
            // Singular at a critical speed: the spin buckles the structure.
            spinning =
                steady_state(system, &PerTerm([0.0, 0.0, 0.0, omega * omega])).map_err(SimulationError::Stiffness)?;
            (&spinning.0, &spinning.1)
        }
    };
    let product = |m: Option<&BandMatrix>, x: &[f64]| {
        let mut out = vec![0.0; n];
        if let Some(m) = m {
            m.mul_add(1.0, x, &mut out);
        }
        out
    };
    let geometric = |j: LoadTerm| system.geometric.as_ref().map(|k| &k[j]);
    let (f_w, f_b) = (&system.loads[LoadTerm::SpinSquared], &system.loads[LoadTerm::SpinAcceleration]);
    let (kg_b, g_qs) = (product(geometric(LoadTerm::SpinAcceleration), q_s), product(Some(&system.gyroscopic), q_s));
    let (kg_w, mt_qs) = (product(geometric(LoadTerm::SpinSquared), q_s), product(Some(system.centrifugal_mass()), q_s));
    let j_s = inertia + RigidBody::of(structure).inertia + 2.0 * dot(f_w, q_s);
    let mut m = bordered(&system.mass.to_dense(), 1);
    let mut damping = damping(system, 1);
    let gyroscopic = system.gyroscopic.to_dense();
    let mut coriolis = damping.view_mut((0, 0), (n, n));
    coriolis += gyroscopic * (2.0 * omega);
    for i in 0..n {
        m[(i, n)] = -f_b[i] + kg_b[i] + g_qs[i];
        m[(n, i)] = -f_b[i];
        damping[(i, n)] = -2.0 * omega * (f_w[i] - kg_w[i] + mt_qs[i]);
        damping[(n, i)] = 2.0 * omega * f_w[i];
    }
    m[(n, n)] = j_s;
    let coordinates = Coordinates { names: vec!["hub_theta"], inputs: vec!["hub_torque".to_owned()] };
    let outputs = Outputs::of(structure, n, &coordinates);
    let mut stiffness = bordered(&k_eff.to_dense(), 1);
    if let Some(hanging) = hanging {
        for (i, k) in hanging.coupling.iter().enumerate() {
            (stiffness[(i, n)], stiffness[(n, i)]) = (*k, *k);
        }
        stiffness[(n, n)] = hanging.pendulum;
    }
    let mut torque = DMatrix::zeros(n + 1, 1);
    torque[(n, 0)] = 1.0;
    let (phi, names) = match modes {
        None => (None, coordinate_names(structure, n, &coordinates)),
        Some(count) => {
            let hub = FreeHub::new(system, structure, inertia, None);
            let count = count.min(n);
            let pairs = checked_pencil(k_eff, &hub.flexible.mass, count).map_err(SimulationError::Modes)?;
            let mut phi = DMatrix::zeros(n + 1, count + 1);
            phi[(n, 0)] = 1.0;
            phi.view_mut((0, 1), (n, count)).copy_from(&pairs.vectors.columns(0, count));
            let names = std::iter::once("rigid".to_owned()).chain((1..=count).map(|k| format!("mode{k}"))).collect();
            (Some(phi), names)
        }
    };
    // Phi^T A Phi (A itself in the full basis), and the outputs' rows over eta.
    let project = |a: DMatrix<f64>| match &phi {
        None => a,
        Some(phi) => phi.transpose() * a * phi,
    };
    let (rows, torque) = match &phi {
        None => (outputs.rows, torque),
        Some(phi) => (outputs.rows * phi, phi.transpose() * torque),
    };
    let outputs = Outputs { rows, names: outputs.names };
    let inverse = project(m).try_inverse().ok_or(SimulationError::Modes(EigenError::MassNotDefinite))?;
    let (s, r, g) = (&inverse * project(stiffness), &inverse * project(damping), &inverse * torque);
    Ok(plant(&s, &r, &g, &coordinates.inputs, &outputs, names))
}

/// The hub's coordinates (the last of p) and the inputs that drive them.
struct Coordinates {
    names: Vec<&'static str>,
    inputs: Vec<String>,
}

impl Coordinates {
    fn of(hub: &FreeHub) -> Coordinates {
        if hub.borders.len() == 1 {
            Coordinates { names: vec!["hub_theta"], inputs: vec!["hub_torque".to_owned()] }
        } else {
            let inputs = ["hub_force_x", "hub_force_y", "hub_torque"].map(str::to_owned).to_vec();
            Coordinates { names: vec!["hub_x", "hub_y", "hub_theta"], inputs }
        }
    }
}

/// The outputs as rows over p = (q, h): hub_theta first, a floating hub's hub_x and hub_y, then
/// each point's `_v` and `_u` (hub_omega is hub_theta's row read on p').
struct Outputs {
    names: Vec<String>,
    rows: DMatrix<f64>,
}

impl Outputs {
    fn of(structure: &Structure, n: usize, hub: &Coordinates) -> Outputs {
        let k = hub.names.len();
        let unit = |j: usize| {
            let mut row = vec![0.0; n + k];
            row[n + j] = 1.0;
            row
        };
        let mut names = vec!["hub_theta".to_owned()];
        let mut rows = vec![unit(k - 1)];
        for j in 0..k - 1 {
            names.push(hub.names[j].to_owned());
            rows.push(unit(j));
        }
        for point in structure.output_points() {
            let Some(d) = structure.node_dofs(point.node) else { continue };
            let (s, c) = structure.beams()[point.beam].angle.sin_cos();
            let (mut v, mut u) = (vec![0.0; n + k], vec![0.0; n + k]);
            (v[d], v[d + 1], u[d], u[d + 1]) = (-s, c, c, s);
            names.extend([format!("{}_v", point.name), format!("{}_u", point.name)]);
            rows.extend([v, u]);
        }
        Outputs { rows: DMatrix::from_fn(rows.len(), n + k, |i, j| rows[i][j]), names }
    }
}

/// `a` (of order n) bordered by k zero rows and columns for the hub's coordinates.
fn bordered(a: &DMatrix<f64>, k: usize) -> DMatrix<f64> {
    let n = a.nrows();
    let mut out = DMatrix::zeros(n + k, n + k);
    out.view_mut((0, 0), (n, n)).copy_from(a);
    out
}

/// The plant of the second-order form `p'' = -S p - R p' + G u` in the coordinates named
/// `coordinates`, the outputs `names` with their `rows` over p (the first also read on p', as
/// hub_omega):
/// `x = (p, p')`, `A = [[0, I], [-S, -R]]`, `B = [0; G]`, D zero.
fn plant(
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
    g: &DMatrix<f64>,
    inputs: &[String],
    outputs: &Outputs,
    coordinates: Vec<String>,
) -> StateSpace {
    let (k, rows, names) = (g.nrows(), &outputs.rows, &outputs.names);
    let mut a = DMatrix::zeros(2 * k, 2 * k);
    a.view_mut((0, k), (k, k)).fill_with_identity();
    a.view_mut((k, 0), (k, k)).copy_from(&(-s));
    a.view_mut((k, k), (k, k)).copy_from(&(-r));
    let mut b = DMatrix::zeros(2 * k, g.ncols());
    b.view_mut((k, 0), (k, g.ncols())).copy_from(g);
    let mut c = DMatrix::zeros(rows.nrows() + 1, 2 * k);
    c.view_mut((0, 0), (1, k)).copy_from(&rows.row(0));
    c.view_mut((1, k), (1, k)).copy_from(&rows.row(0));
    c.view_mut((2, 0), (rows.nrows() - 1, k)).copy_from(&rows.rows(1, rows.nrows() - 1));
    let mut output_names = vec![names[0].clone(), "hub_omega".to_owned()];
    output_names.extend(names[1..].iter().cloned());
    let states = coordinates.iter().cloned().chain(coordinates.iter().map(|s| format!("{s}_rate"))).collect();
    StateSpace {
        d: DMatrix::zeros(c.nrows(), g.ncols()),
        a,
        b,
        c,
        states,
        inputs: inputs.to_vec(),
        outputs: output_names,
    }
}

fn full_basis(
    system: &LinearSystem,
    hub: &FreeHub,
    structure: &Structure,
    coordinates: &Coordinates,
    outputs: Outputs,
) -> Result<StateSpace, EigenError> {
    let (n, k) = (system.order(), hub.borders.len());
    let mut m = bordered(&system.mass.to_dense(), k);
    for (j, border) in hub.borders.iter().enumerate() {
        for i in 0..n {
            (m[(i, n + j)], m[(n + j, i)]) = (border[i], border[i]);
        }
    }
    m.view_mut((n, n), (k, k)).copy_from(&hub.rigid);
    // M_a is positive definite: its Schur complement M - B R^-1 B^T is the flexible modes' mass.
    let inverse = m.cholesky().ok_or(EigenError::MassNotDefinite)?.inverse();
    let stiffness = &inverse * bordered(&system.stiffness.to_dense(), k);
    let damping = &inverse * damping(system, k);
    let g = inverse.columns(n, k).into_owned();
    Ok(plant(&stiffness, &damping, &g, &coordinates.inputs, &outputs, coordinate_names(structure, n, coordinates)))
}

/// The names of p = (q, h): each node's `node<k>_u`, `_v`, `_phi`, then the hub's.
fn coordinate_names(structure: &Structure, n: usize, coordinates: &Coordinates) -> Vec<String> {
    let mut names = vec![String::new(); n + coordinates.names.len()];
    for node in 0..structure.nodes().len() {
        if let Some(d) = structure.node_dofs(node) {
            for (j, component) in ["u", "v", "phi"].iter().enumerate().take(NODE_DOFS) {
                names[d + j] = format!("node{node}_{component}");
            }
        }
    }
    for (j, name) in coordinates.names.iter().enumerate() {
        names[n + j] = name.to_string();
    }
    names
}

/// `C_a`: the structural damping on q, none on the hub's coordinates.
fn damping(system: &LinearSystem, k: usize) -> DMatrix<f64> {
    let n = system.order();
    system.damping.as_ref().map_or_else(|| DMatrix::zeros(n + k, n + k), |d| bordered(&d.to_dense(), k))
}

fn modal_basis(
    system: &LinearSystem,
    hub: &FreeHub,
    count: usize,
    coordinates: &Coordinates,
    outputs: Outputs,
) -> Result<StateSpace, EigenError> {
    let (n, k) = (system.order(), hub.borders.len());
    let pairs = checked_pencil(&hub.flexible.stiffness, &hub.flexible.mass, count)?;
    let cholesky = hub.rigid.clone().cholesky().ok_or(EigenError::MassNotDefinite)?;
    let rigid_inverse = cholesky.inverse();
    let mut phi = DMatrix::zeros(n + k, k + count);
    // (0, L^-T): L^-1 R L^-T = I.
    let l_inverse_t = cholesky.l().try_inverse().ok_or(EigenError::MassNotDefinite)?.transpose();
    phi.view_mut((n, 0), (k, k)).copy_from(&l_inverse_t);
    let mut lambda = vec![0.0; k + count];
    for j in 0..count {
        let x = pairs.vectors.column(j);
        phi.view_mut((0, k + j), (n, 1)).copy_from(&x);
        let bx = DMatrix::from_fn(k, 1, |a, _| hub.borders[a].iter().zip(x.iter()).map(|(b, x)| b * x).sum::<f64>());
        phi.view_mut((n, k + j), (k, 1)).copy_from(&(-&rigid_inverse * bx));
        lambda[k + j] = pairs.values[j];
    }
    let modal_damping = phi.transpose() * damping(system, k) * &phi;
    let g = phi.rows(n, k).transpose();
    let rows = &outputs.rows * &phi;
    let outputs = Outputs { rows, names: outputs.names };
    let rigid_names: Vec<String> =
        if k == 1 { vec!["rigid".to_owned()] } else { (1..=k).map(|r| format!("rigid{r}")).collect() };
    let names = rigid_names.into_iter().chain((1..=count).map(|m| format!("mode{m}"))).collect();
    let stiffness = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(lambda));
    Ok(plant(&stiffness, &modal_damping, &g, &coordinates.inputs, &outputs, names))
}
