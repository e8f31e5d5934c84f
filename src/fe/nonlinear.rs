//! A geometrically nonlinear reference model of the same scene: corotational Euler-Bernoulli
//! frame elements in the inertial frame, the root node driven by the prescribed hub motion, and
//! Newmark's average-acceleration scheme with Newton iterations at every step.
//!
//! Element (Crisfield; Battini's 2D corotational beam): with the current chord length `l_n` and
//! angle `beta`, the rigid rotation is `alpha = beta - beta_0`, and the local deformations are the
//! stretch `u_l = l_n - l_0` and the end rotations `theta_i,l = theta_i - alpha`. A linear beam in
//! the corotated frame gives `N = EA u_l / l_0` and `(M1, M2) = EI / l_0 [[4, 2], [2, 4]] theta_l`.
//! Large rotations live in the corotation, so the motion-induced stiffening comes out of the
//! geometry: there is no stiffening switch. Inertia: the consistent mass of linearly interpolated
//! translations (exact kinetic energy of that field), no rotary inertia, as in the Exudyn
//! references. The nodal unknowns are displacements from the undeformed configuration in the
//! inertial frame, (u_x, u_y, theta); the hub frame coincides with it at t = 0.

use std::f64::consts::PI;

use nalgebra::{Matrix6, Vector6};

use crate::assembly::{global_matrix, scatter_matrix, scatter_vector};
use crate::integrate::{IntegrationStats, TimeGrid};
use crate::linalg::BandMatrix;
use crate::damping::Rayleigh;
use crate::motion::HubMotion;
use crate::solver::{LinearSolver, TreeLu};
use crate::structure::{Structure, NODE_DOFS};

/// Newton's iteration has converged when the correction is below this, relative to the
/// structure's size (m) for displacements and to 1 rad for rotations.
pub const NEWTON_TOLERANCE: f64 = 1e-11;
/// Iterations allowed per step before the step is declared failed.
pub const NEWTON_MAX_ITERATIONS: usize = 25;

/// One corotational element.
#[derive(Clone, Copy, Debug)]
struct Corotational {
    /// Undeformed length l_0, m, and chord angle beta_0, rad.
    length: f64,
    angle: f64,
    ea: f64,
    ei: f64,
    /// Mass per length, kg/m.
    rho: f64,
}

/// Wraps an angle into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

impl Corotational {
    /// Internal force and tangent stiffness for the nodes' undeformed positions `x1`, `x2` and
    /// displacements `d = (u1x, u1y, theta1, u2x, u2y, theta2)`. With `damping = (beta, v)`, the
    /// force also holds the stiffness-proportional damping of the corotated deformation rates,
    /// `B^T beta K_l B v` (`B` the rows r, b1, b2 that map nodal rates to the rates of the stretch
    /// and of the local end rotations; `K_l` the local stiffness), and the third matrix is its
    /// derivative with respect to v, `beta B^T K_l B` (zero without damping).
    fn force_and_tangent(&self, x1: [f64; 2], x2: [f64; 2], d: &Vector6<f64>, damping: Option<(f64, &Vector6<f64>)>) -> (Vector6<f64>, Matrix6<f64>, Matrix6<f64>) {
        let dx = x2[0] + d[3] - x1[0] - d[0];
        let dy = x2[1] + d[4] - x1[1] - d[1];
        let ln = dx.hypot(dy);
        let (c, s) = (dx / ln, dy / ln);
        let alpha = dy.atan2(dx) - self.angle;
        let (t1, t2) = (wrap(d[2] - alpha), wrap(d[5] - alpha));
        let l0 = self.length;
        let n = self.ea * (ln - l0) / l0;
        let k = self.ei / l0;
        let (m1, m2) = (k * (4.0 * t1 + 2.0 * t2), k * (2.0 * t1 + 4.0 * t2));
        let r = Vector6::new(-c, -s, 0.0, c, s, 0.0);
        let z = Vector6::new(s, -c, 0.0, -s, c, 0.0);
        let mut b1 = -z / ln;
        b1[2] += 1.0;
        let mut b2 = -z / ln;
        b2[5] += 1.0;
        let mut force = r * n + b1 * m1 + b2 * m2;
        let material = (r * r.transpose()) * (self.ea / l0)
            + (b1 * b1.transpose() * 4.0 + (b1 * b2.transpose() + b2 * b1.transpose()) * 2.0 + b2 * b2.transpose() * 4.0) * k;
        let tangent = material
            + (z * z.transpose()) * (n / ln)
            + (r * z.transpose() + z * r.transpose()) * ((m1 + m2) / (ln * ln));
        let damping_tangent = match damping {
            Some((beta, v)) if beta != 0.0 => {
                let c = material * beta;
                force += c * v;
                c
            }
            _ => Matrix6::zeros(),
        };
        (force, tangent, damping_tangent)
    }
}

/// The nonlinear model of a meshed structure.
#[derive(Clone, Debug)]
pub struct NonlinearModel {
    /// The topology (nodes, DOF map, connectivity) the linear models read too.
    structure: Structure,
    elements: Vec<Corotational>,
    /// Free-DOF mass, kg (translations; the point masses' rotary inertia on the rotations).
    mass: BandMatrix,
    /// Mass coupling of a clamped node's translation with a free node's: (free node's first DOF,
    /// clamped node, kg).
    root_couplings: Vec<(usize, usize, f64)>,
    /// [`Structure::length_scale`], m, which Newton's tolerance is relative to (kept for the
    /// iterations).
    scale: f64,
    /// Structural damping: beta on the corotated deformation rates, alpha on the velocity
    /// relative to the hub frame's rigid motion.
    damping: Option<Rayleigh>,
}

impl NonlinearModel {
    pub fn new(structure: &Structure) -> Self {
        let elements: Vec<Corotational> = structure
            .elements()
            .iter()
            .map(|e| Corotational {
                length: e.length,
                angle: e.angle,
                ea: e.material.ea(),
                ei: e.material.ei(),
                rho: e.material.mass_per_length,
            })
            .collect();
        let mut mass = global_matrix(structure);
        let mut root_couplings = Vec::new();
        for (e, el) in elements.iter().enumerate() {
            // The consistent mass of linearly interpolated translations, rho l / 6 [[2, 1], [1, 2]].
            let m = el.rho * el.length / 6.0;
            let me = Matrix6::from_fn(|a, b| match (a % NODE_DOFS < 2 && a % NODE_DOFS == b % NODE_DOFS, a == b) {
                (true, true) => 2.0 * m,
                (true, false) => m,
                (false, _) => 0.0,
            });
            scatter_matrix(structure, e, &me, &mut mass);
            let nodes = structure.element_nodes(e);
            for (own, other) in [(0, 1), (1, 0)] {
                if let (Some(d), None) = (structure.node_dofs(nodes[own]), structure.node_dofs(nodes[other])) {
                    root_couplings.push((d, nodes[other], m));
                }
            }
        }
        for (point, node) in structure.masses() {
            if let Some(d) = structure.node_dofs(node) {
                mass.add(d, d, point.mass);
                mass.add(d + 1, d + 1, point.mass);
                mass.add(d + 2, d + 2, point.inertia);
            }
        }
        Self { structure: structure.clone(), elements, mass, root_couplings, scale: structure.length_scale(), damping: None }
    }

    /// The same model damped by `damping` (None: undamped).
    pub fn with_damping(mut self, damping: Option<Rayleigh>) -> Self {
        self.damping = damping.filter(|d| d.alpha != 0.0 || d.beta != 0.0);
        self
    }

    /// Free DOFs.
    pub fn dofs(&self) -> usize {
        self.mass.order()
    }

    /// Element e's vector from the free DOFs' values `q` and the clamped nodes' prescribed ones.
    fn element_dofs(&self, e: usize, q: &[f64], roots: &[[f64; 3]]) -> Vector6<f64> {
        let (dofs, nodes) = (self.structure.element_dofs(e), self.structure.element_nodes(e));
        Vector6::from_fn(|a, _| dofs[a].map_or_else(|| roots[nodes[a / NODE_DOFS]][a % NODE_DOFS], |i| q[i]))
    }

    /// The prescribed displacement of every clamped node at hub position `hub` and angle
    /// `theta`: the point r0 moves to `hub + R(theta) r0` and turns by theta (other entries 0).
    fn clamped_displacements(&self, hub: [f64; 2], theta: f64, out: &mut [[f64; 3]]) {
        let (s, c) = theta.sin_cos();
        for (node, x) in self.structure.nodes().iter().enumerate() {
            out[node] = match self.structure.node_dofs(node) {
                Some(_) => [0.0; 3],
                None => [hub[0] + c * x[0] - s * x[1] - x[0], hub[1] + s * x[0] + c * x[1] - x[1], theta],
            };
        }
    }

    /// The acceleration of clamped node `node`: `a_hub + R(theta) (omega' J r0 - omega^2 r0)`.
    fn clamped_acceleration(&self, node: usize, a_hub: [f64; 2], theta: f64, omega: f64, omega_dot: f64) -> [f64; 2] {
        let x = self.structure.nodes()[node];
        let local = [-omega_dot * x[1] - omega * omega * x[0], omega_dot * x[0] - omega * omega * x[1]];
        let (s, c) = theta.sin_cos();
        [a_hub[0] + c * local[0] - s * local[1], a_hub[1] + s * local[0] + c * local[1]]
    }

    /// The velocity of every clamped node at hub velocity `hub_v`, angle theta and spin omega:
    /// `hub_v + omega J R(theta) r0`, turning at omega.
    fn clamped_velocities(&self, hub_v: [f64; 2], theta: f64, omega: f64, out: &mut [[f64; 3]]) {
        let (s, c) = theta.sin_cos();
        for (node, x) in self.structure.nodes().iter().enumerate() {
            let r = [c * x[0] - s * x[1], s * x[0] + c * x[1]];
            out[node] = [hub_v[0] - omega * r[1], hub_v[1] + omega * r[0], omega];
        }
    }

    /// Internal forces (with the damping forces at velocity `v`, clamped nodes at `roots_v`,
    /// when the model is damped) into `force`, and `K_T + velocity_factor C_T` into `tangent`
    /// (free DOFs). The alpha part of the damping is added by the caller, which knows the frame.
    fn internal(&self, q: &[f64], roots: &[[f64; 3]], rates: Option<(&[f64], &[[f64; 3]], f64)>, force: &mut [f64], tangent: &mut BandMatrix) {
        force.fill(0.0);
        tangent.assign_scaled(0.0, &self.mass);
        let beta = self.damping.map_or(0.0, |d| d.beta);
        for (e, el) in self.elements.iter().enumerate() {
            let [na, nb] = self.structure.element_nodes(e);
            let d = self.element_dofs(e, q, roots);
            let ve = rates.filter(|_| beta != 0.0).map(|(v, roots_v, _)| self.element_dofs(e, v, roots_v));
            let (f, mut k, c) = el.force_and_tangent(self.structure.nodes()[na], self.structure.nodes()[nb], &d, ve.as_ref().map(|v| (beta, v)));
            if let (Some((_, _, factor)), Some(_)) = (rates, ve) {
                k += c * factor;
            }
            scatter_vector(&self.structure, e, &f, force);
            scatter_matrix(&self.structure, e, &k, tangent);
        }
    }

    /// The mass-proportional damping force `alpha M (v - v_frame)` added to `force`, with
    /// `v_frame = hub_v + omega J (p - hub)` at each free node's current position p (and omega
    /// on the rotations), and `alpha velocity_factor M` added to `tangent`. (The clamped nodes
    /// move with the frame: their couplings carry no relative velocity.)
    #[allow(clippy::too_many_arguments)]
    fn frame_damping(&self, alpha: f64, q: &[f64], v: &[f64], hub: [f64; 2], hub_v: [f64; 2], omega: f64, velocity_factor: f64, relative: &mut [f64], force: &mut [f64], tangent: &mut BandMatrix) {
        for (node, x0) in self.structure.nodes().iter().enumerate() {
            if let Some(b) = self.structure.node_dofs(node) {
                let p = [x0[0] + q[b] - hub[0], x0[1] + q[b + 1] - hub[1]];
                relative[b] = v[b] - (hub_v[0] - omega * p[1]);
                relative[b + 1] = v[b + 1] - (hub_v[1] + omega * p[0]);
                relative[b + 2] = v[b + 2] - omega;
            }
        }
        self.mass.mul_add(alpha, relative, force);
        tangent.axpy(alpha * velocity_factor, &self.mass);
    }

    /// Output-point displacements in the rotating hub frame along each point's beam axes,
    /// `[<point>_v, <point>_u, ...]`, at time t.
    pub fn recover(&self, q: &[f64], motion: &HubMotion, t: f64, out: &mut [f64]) {
        let frame = StartFrame::of(motion);
        let hub = frame.hub_position(t);
        let (sh, ch) = frame.angle(t).sin_cos();
        for (k, point) in self.structure.output_points().iter().enumerate() {
            let (node, angle) = (point.node, self.structure.beams()[point.beam].angle);
            let (base, x0) = (self.structure.node_dofs(node).expect("output points are free nodes"), self.structure.nodes()[node]);
            let x = [x0[0] + q[base] - hub[0], x0[1] + q[base + 1] - hub[1]];
            // Into the hub frame, minus the undeformed position.
            let d = [ch * x[0] + sh * x[1] - x0[0], -sh * x[0] + ch * x[1] - x0[1]];
            let (s, c) = angle.sin_cos();
            out[2 * k] = -s * d[0] + c * d[1];
            out[2 * k + 1] = c * d[0] + s * d[1];
        }
    }

    /// The gravity force on the free DOFs, `M g` with the couplings to the clamped nodes
    /// (gravity `g` in the model's frame).
    fn gravity_force(&self, g: [f64; 2]) -> Vec<f64> {
        let n = self.dofs();
        let mut field = vec![0.0; n];
        for node in field.chunks_exact_mut(NODE_DOFS) {
            (node[0], node[1]) = (g[0], g[1]);
        }
        let mut force = vec![0.0; n];
        self.mass.mul_add(1.0, &field, &mut force);
        for &(d, _, m) in &self.root_couplings {
            force[d] += m * g[0];
            force[d + 1] += m * g[1];
        }
        force
    }
}

/// The inertial frame the model works in: the hub frame at t = 0 (origin at the hub point A*
/// then, axes along the hub's), so that the undeformed structure needs no transformation at
/// the start, whatever the hub angle of a table at t = 0. Inertial vectors are rotated by
/// minus that angle.
struct StartFrame<'a> {
    motion: &'a HubMotion,
    theta0: f64,
}

impl<'a> StartFrame<'a> {
    fn of(motion: &'a HubMotion) -> Self {
        StartFrame { motion, theta0: motion.spin.angle(0.0) }
    }

    fn rotate(&self, v: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta0.sin_cos();
        [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
    }

    /// The hub's angle from its angle at t = 0, rad.
    fn angle(&self, t: f64) -> f64 {
        self.motion.spin.angle(t) - self.theta0
    }

    fn hub_position(&self, t: f64) -> [f64; 2] {
        self.rotate(self.motion.hub_position(t))
    }

    fn hub_velocity(&self, t: f64) -> [f64; 2] {
        self.rotate(self.motion.hub_velocity(t))
    }

    fn hub_acceleration(&self, t: f64) -> [f64; 2] {
        self.rotate(self.motion.hub_acceleration(t))
    }

    fn gravity(&self) -> [f64; 2] {
        self.rotate(self.motion.gravity)
    }
}

/// The time-stepping scheme of the nonlinear model: equilibrium
/// `M a_{n+1-alpha_m} + f_int(q_{n+1-alpha_f}) = f(t_{n+1-alpha_f})`, where
/// `x_{n+1-alpha} = (1 - alpha) x_{n+1} + alpha x_n`, with Newmark's updates
/// `q_{n+1} = q_n + dt v_n + dt^2 ((1/2 - beta) a_n + beta a_{n+1})`,
/// `v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeScheme {
    pub alpha_m: f64,
    pub alpha_f: f64,
    pub beta: f64,
    pub gamma: f64,
}

impl TimeScheme {
    /// Newmark's average acceleration (trapezoidal rule): equilibrium at the end of the step.
    pub const AVERAGE_ACCELERATION: TimeScheme = TimeScheme { alpha_m: 0.0, alpha_f: 0.0, beta: 0.25, gamma: 0.5 };

    /// Chung & Hulbert's generalized-alpha scheme (J. Appl. Mech. 60, 1993, eqs. 25 and 17) for
    /// the spectral radius `rho_inf` in [0, 1] at infinite frequency: `alpha_m = (2 rho - 1) /
    /// (rho + 1)`, `alpha_f = rho / (rho + 1)`, `gamma = 1/2 - alpha_m + alpha_f`,
    /// `beta = (1 - alpha_m + alpha_f)^2 / 4`. Second order and unconditionally stable for
    /// linear systems; the modes the step cannot resolve are damped towards `rho_inf` per step
    /// (1: none, the generalized midpoint rule), the low modes hardly at all.
    pub fn generalized_alpha(rho_inf: f64) -> TimeScheme {
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let g = 1.0 - alpha_m + alpha_f;
        TimeScheme { alpha_m, alpha_f, beta: 0.25 * g * g, gamma: 0.5 - alpha_m + alpha_f }
    }
}

/// Why the nonlinear integration stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// Newton did not converge within the allowed iterations at time t.
    NotConverged { t: f64, correction: f64 },
    /// The tangent matrix became singular at time t.
    Singular { t: f64 },
}

/// The state at a sample.
pub struct NonlinearSample<'a> {
    pub step: usize,
    pub t: f64,
    /// Free-DOF displacements, inertial frame (m, rad).
    pub q: &'a [f64],
    /// Newton iterations of the last step.
    pub iterations: usize,
}

/// Integrates the model from `q0` (free-DOF displacements in the hub frame at t = 0; zeros: the
/// undeformed structure) at rest in the hub frame, calling `observe` at every sample; returns the
/// statistics and the failure that stopped it, if any.
pub fn integrate<F>(
    model: &NonlinearModel,
    motion: &HubMotion,
    grid: TimeGrid,
    scheme: TimeScheme,
    q0: &[f64],
    mut observe: F,
) -> (IntegrationStats, Option<Failure>)
where
    F: FnMut(&NonlinearSample) -> std::ops::ControlFlow<()>,
{
    let n = model.dofs();
    let TimeScheme { alpha_m, alpha_f, beta, gamma } = scheme;
    let dt = grid.dt;
    let frame = StartFrame::of(motion);
    let gravity = model.gravity_force(frame.gravity());
    let alpha_damping = model.damping.map_or(0.0, |d| d.alpha);
    let mut q = q0.to_vec();
    let mut v = vec![0.0; n];
    let mut a = vec![0.0; n];
    // At rest in the hub frame at t = 0: the frame's rigid velocity, hub_v + omega J p.
    let (omega0, hub_v0) = (motion.spin.rate(0.0), frame.hub_velocity(0.0));
    for (node, x) in model.structure.nodes().iter().enumerate() {
        if let Some(b) = model.structure.node_dofs(node) {
            let p = [x[0] + q[b], x[1] + q[b + 1]];
            (v[b], v[b + 1], v[b + 2]) = (hub_v0[0] - omega0 * p[1], hub_v0[1] + omega0 * p[0], omega0);
        }
    }
    let mut q_star = vec![0.0; n];
    let (mut q_previous, mut q_alpha) = (vec![0.0; n], vec![0.0; n]);
    let (mut v_new, mut v_alpha, mut relative) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut force = vec![0.0; n];
    let mut residual = vec![0.0; n];
    let mut m_acc = vec![0.0; n];
    let mut tangent = model.mass.clone();
    // The structure's tangent couples its node blocks as a tree: block elimination, or the band
    // LU with pivoting from the first nearly singular pivot block on.
    let mut lu = TreeLu::new(&tangent);
    let mut stats = IntegrationStats::default();
    let clamped = model.structure.nodes().len();
    // The clamped nodes' prescribed displacements (and velocities) at t_{n+1}, t_n and n+1-alpha_f.
    let (mut roots_now, mut roots_previous, mut roots) = (vec![[0.0; 3]; clamped], vec![[0.0; 3]; clamped], vec![[0.0; 3]; clamped]);
    let mut roots_v = vec![[0.0; 3]; clamped];
    let roots_at = |t: f64, out: &mut [[f64; 3]]| model.clamped_displacements(frame.hub_position(t), frame.angle(t), out);
    // Each coupling's clamped-node acceleration at t.
    let couplings_at = |t: f64| -> Vec<[f64; 2]> {
        let a_hub = frame.hub_acceleration(t);
        let (theta, omega, omega_dot) = (frame.angle(t), motion.spin.rate(t), motion.spin.acceleration(t));
        model.root_couplings.iter().map(|&(_, node, _)| model.clamped_acceleration(node, a_hub, theta, omega, omega_dot)).collect()
    };
    roots_at(0.0, &mut roots_previous);
    let mut a_root_previous = couplings_at(0.0);

    // The consistent initial acceleration of the translations (and of rotations that carry
    // inertia), from M a0 = -(f_int + f_damping + M_f0 a_root - f_gravity) at t = 0; massless
    // rotations have none.
    {
        model.clamped_velocities(hub_v0, 0.0, omega0, &mut roots_v);
        model.internal(&q, &roots_previous, Some((&v, &roots_v, 0.0)), &mut force, &mut tangent);
        if alpha_damping != 0.0 {
            model.frame_damping(alpha_damping, &q, &v, [0.0, 0.0], hub_v0, omega0, 0.0, &mut relative, &mut force, &mut tangent);
        }
        for (&(d, _, m), root) in model.root_couplings.iter().zip(&a_root_previous) {
            force[d] += m * root[0];
            force[d + 1] += m * root[1];
        }
        let mut mass = model.mass.clone();
        for i in 0..n {
            a[i] = gravity[i] - force[i];
            if mass.get(i, i) == 0.0 {
                mass.add(i, i, 1.0);
                a[i] = 0.0;
            }
        }
        if a.iter().any(|x| *x != 0.0) {
            if lu.factor(&mass).is_err() {
                return (stats, Some(Failure::Singular { t: 0.0 }));
            }
            lu.solve_in_place(&mut a);
        }
    }
    if observe(&NonlinearSample { step: 0, t: 0.0, q: &q, iterations: 0 }).is_break() {
        return (stats, None);
    }
    let c_mass = 1.0 / (beta * dt * dt);
    let velocity_factor = gamma / (beta * dt);
    for step in 1..=grid.steps {
        let t = step as f64 * dt;
        let t_alpha = t - alpha_f * dt;
        // The clamped nodes' positions (the prescribed motion) at n+1-alpha_f, their
        // accelerations at n+1-alpha_m.
        roots_at(t, &mut roots_now);
        for ((r, now), previous) in roots.iter_mut().zip(&roots_now).zip(&roots_previous) {
            *r = std::array::from_fn(|k| (1.0 - alpha_f) * now[k] + alpha_f * previous[k]);
        }
        let damped = model.damping.is_some();
        let (hub_alpha, hub_v_alpha, omega_alpha) = (frame.hub_position(t_alpha), frame.hub_velocity(t_alpha), motion.spin.rate(t_alpha));
        if damped {
            model.clamped_velocities(hub_v_alpha, frame.angle(t_alpha), omega_alpha, &mut roots_v);
        }
        let a_root_now = couplings_at(t);
        for i in 0..n {
            q_star[i] = q[i] + dt * v[i] + dt * dt * (0.5 - beta) * a[i];
        }
        // Start from a_{n+1} = a_n: q_{n+1} = q* + beta dt^2 a_n.
        q_previous.copy_from_slice(&q);
        for i in 0..n {
            q[i] = q_star[i] + beta * dt * dt * a[i];
        }
        let mut iterations = 0;
        loop {
            iterations += 1;
            let q_eval = if alpha_f == 0.0 {
                &q
            } else {
                for i in 0..n {
                    q_alpha[i] = (1.0 - alpha_f) * q[i] + alpha_f * q_previous[i];
                }
                &q_alpha
            };
            // The rates at n+1-alpha_f, v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1}).
            let rates = if damped {
                for i in 0..n {
                    v_new[i] = v[i] + dt * ((1.0 - gamma) * a[i] + gamma * (q[i] - q_star[i]) * c_mass);
                    v_alpha[i] = (1.0 - alpha_f) * v_new[i] + alpha_f * v[i];
                }
                Some((&v_alpha[..], &roots_v[..], velocity_factor))
            } else {
                None
            };
            model.internal(q_eval, &roots, rates, &mut force, &mut tangent);
            if alpha_damping != 0.0 {
                model.frame_damping(alpha_damping, q_eval, &v_alpha, hub_alpha, hub_v_alpha, omega_alpha, velocity_factor, &mut relative, &mut force, &mut tangent);
            }
            // R = M ((1 - alpha_m) a_{n+1} + alpha_m a_n) + M_f0 a_root + f_int(q_alpha) + f_d - f_g,
            // a_{n+1} = (q - q*) / (beta dt^2); dR/dq = (1 - alpha_f) (K_T + gamma / (beta dt) C_T)
            // + (1 - alpha_m) M / (beta dt^2).
            for i in 0..n {
                m_acc[i] = (1.0 - alpha_m) * (q[i] - q_star[i]) * c_mass + alpha_m * a[i];
            }
            residual.copy_from_slice(&force);
            model.mass.mul_add(1.0, &m_acc, &mut residual);
            residual.iter_mut().zip(&gravity).for_each(|(r, g)| *r -= g);
            for (&(d, _, m), (now, previous)) in model.root_couplings.iter().zip(a_root_now.iter().zip(&a_root_previous)) {
                residual[d] += m * ((1.0 - alpha_m) * now[0] + alpha_m * previous[0]);
                residual[d + 1] += m * ((1.0 - alpha_m) * now[1] + alpha_m * previous[1]);
            }
            if alpha_f != 0.0 {
                tangent.scale(1.0 - alpha_f);
            }
            tangent.axpy((1.0 - alpha_m) * c_mass, &model.mass);
            if lu.factor(&tangent).is_err() {
                return (stats, Some(Failure::Singular { t }));
            }
            stats.factorisations += 1;
            residual.iter_mut().for_each(|r| *r = -*r);
            lu.solve_in_place(&mut residual);
            let correction = residual
                .chunks_exact(NODE_DOFS)
                .map(|d| (d[0].abs().max(d[1].abs()) / model.scale).max(d[2].abs()))
                .fold(0.0, f64::max);
            q.iter_mut().zip(&residual).for_each(|(x, dx)| *x += dx);
            if !correction.is_finite() {
                return (stats, Some(Failure::NotConverged { t, correction }));
            }
            if correction < NEWTON_TOLERANCE {
                break;
            }
            if iterations >= NEWTON_MAX_ITERATIONS {
                return (stats, Some(Failure::NotConverged { t, correction }));
            }
        }
        for i in 0..n {
            let a_new = (q[i] - q_star[i]) * c_mass;
            v[i] += dt * ((1.0 - gamma) * a[i] + gamma * a_new);
            a[i] = a_new;
        }
        std::mem::swap(&mut roots_previous, &mut roots_now);
        a_root_previous = a_root_now;
        stats.steps = step;
        if step % grid.sample_every == 0 && observe(&NonlinearSample { step, t, q: &q, iterations }).is_break() {
            break;
        }
    }
    (stats, None)
}

/// The static equilibrium in the hub frame under the loads at t = 0, at rest there: the free-DOF
/// displacements q with `f_int(q) + M a(q) + M_f0 a_root = M g`, where a point at rest in the hub
/// frame at position p accelerates by `a_A + omega' J p - omega^2 p` (its rotation by omega').
/// Newton's iteration on the tangent `K_T - omega^2 M_t` (the small skew omega' term is left to
/// the iteration), with the loads applied in 1, then 4, then 16 increments until it converges.
pub fn static_equilibrium(model: &NonlinearModel, motion: &HubMotion) -> Result<Vec<f64>, Failure> {
    let frame = StartFrame::of(motion);
    let n = model.dofs();
    let (a_hub, omega, omega_dot) = (frame.hub_acceleration(0.0), motion.spin.rate(0.0), motion.spin.acceleration(0.0));
    let gravity = model.gravity_force(frame.gravity());
    let roots = vec![[0.0; 3]; model.structure.nodes().len()];
    let mut translational = model.mass.clone();
    for i in (2..n).step_by(NODE_DOFS) {
        translational.add(i, i, -model.mass.get(i, i));
    }
    let (mut force, mut field) = (vec![0.0; n], vec![0.0; n]);
    let mut tangent = model.mass.clone();
    let mut lu = TreeLu::new(&tangent);
    let mut last = f64::INFINITY;
    for increments in [1, 4, 16] {
        let mut q = vec![0.0; n];
        let mut converged = true;
        'load: for k in 1..=increments {
            let load = k as f64 / increments as f64;
            let (w2, wd, ah) = (load * omega * omega, load * omega_dot, [load * a_hub[0], load * a_hub[1]]);
            for _ in 0..50 {
                model.internal(&q, &roots, None, &mut force, &mut tangent);
                for (node, x) in model.structure.nodes().iter().enumerate() {
                    if let Some(b) = model.structure.node_dofs(node) {
                        let p = [x[0] + q[b], x[1] + q[b + 1]];
                        (field[b], field[b + 1], field[b + 2]) = (ah[0] - wd * p[1] - w2 * p[0], ah[1] + wd * p[0] - w2 * p[1], wd);
                    }
                }
                model.mass.mul_add(1.0, &field, &mut force);
                for &(d, node, m) in &model.root_couplings {
                    let r = model.clamped_acceleration(node, ah, 0.0, (w2).sqrt(), wd);
                    force[d] += m * r[0];
                    force[d + 1] += m * r[1];
                }
                force.iter_mut().zip(&gravity).for_each(|(f, g)| *f -= load * g);
                tangent.axpy(-w2, &translational);
                if lu.factor(&tangent).is_err() {
                    return Err(Failure::Singular { t: 0.0 });
                }
                force.iter_mut().for_each(|r| *r = -*r);
                lu.solve_in_place(&mut force);
                q.iter_mut().zip(&force).for_each(|(x, dx)| *x += dx);
                last = force.chunks_exact(NODE_DOFS).map(|d| (d[0].abs().max(d[1].abs()) / model.scale).max(d[2].abs())).fold(0.0, f64::max);
                if !last.is_finite() {
                    break;
                }
                if last < NEWTON_TOLERANCE {
                    continue 'load;
                }
            }
            converged = false;
            break;
        }
        if converged {
            return Ok(q);
        }
    }
    Err(Failure::NotConverged { t: 0.0, correction: last })
}

/// Static equilibrium under a moment at the free end of the last beam (N m), applied in `steps`
/// equal increments with Newton iterations; returns the free DOFs. For checks of large rotations.
pub fn static_tip_moment(model: &NonlinearModel, moment: f64, steps: usize) -> Option<Vec<f64>> {
    let n = model.dofs();
    let mut q = vec![0.0; n];
    let mut force = vec![0.0; n];
    let mut tangent = model.mass.clone();
    let mut lu = TreeLu::new(&tangent);
    let roots = vec![[0.0; 3]; model.structure.nodes().len()];
    for k in 1..=steps {
        let load = moment * k as f64 / steps as f64;
        for _ in 0..50 {
            model.internal(&q, &roots, None, &mut force, &mut tangent);
            force[n - 1] -= load;
            lu.factor(&tangent).ok()?;
            force.iter_mut().for_each(|r| *r = -*r);
            lu.solve_in_place(&mut force);
            q.iter_mut().zip(&force).for_each(|(x, dx)| *x += dx);
            if force.iter().fold(0.0_f64, |m, d| m.max(d.abs())) < 1e-12 * model.scale {
                break;
            }
        }
    }
    Some(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangent_is_the_derivative_of_the_force() {
        let el = Corotational { length: 0.8, angle: 0.3, ea: 2.8e5, ei: 1.4e2, rho: 1.2 };
        let (x1, x2) = ([0.1, 0.2], [0.1 + 0.8 * 0.3f64.cos(), 0.2 + 0.8 * 0.3f64.sin()]);
        let d = Vector6::new(0.01, -0.02, 0.3, 0.05, 0.1, 0.7);
        let (_, k, _) = el.force_and_tangent(x1, x2, &d, None);
        let h = 1e-7;
        for j in 0..6 {
            let mut dp = d;
            dp[j] += h;
            let mut dm = d;
            dm[j] -= h;
            let column = (el.force_and_tangent(x1, x2, &dp, None).0 - el.force_and_tangent(x1, x2, &dm, None).0) / (2.0 * h);
            for i in 0..6 {
                let scale = k.abs().max();
                assert!((column[i] - k[(i, j)]).abs() < 1e-6 * scale, "K[{i},{j}] = {} vs {}", k[(i, j)], column[i]);
            }
        }
    }

    /// A cantilever under the tip moment M = 2 pi EI / L bends into a full circle: its tip comes
    /// back to the clamp, turned by 2 pi. Corotational elements under a constant moment form a
    /// closed regular polygon, so this holds to round-off at any mesh.
    #[test]
    fn tip_moment_rolls_the_cantilever_into_a_circle() {
        use crate::element::Material;
        use crate::structure::Beam;
        for elements in [10, 40] {
            let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements, material: Material::PAPER }]);
            let model = NonlinearModel::new(&s);
            let q = static_tip_moment(&model, 2.0 * PI * Material::PAPER.ei() / 10.0, 20).expect("converges");
            let tip = model.dofs() - NODE_DOFS;
            let (x, y) = (10.0 + q[tip], q[tip + 1]);
            assert!(x.hypot(y) < 1e-9 * 10.0, "{elements} elements: tip at ({x}, {y})");
            assert!((q[tip + 2] - 2.0 * PI).abs() < 1e-9, "tip rotation {}", q[tip + 2]);
            // Half-way along, the beam is at the far side of the polygon's circumscribed circle,
            // of diameter l / sin(pi / n) (-> L / pi as the mesh is refined).
            let mid = NODE_DOFS * (elements / 2 - 1);
            let diameter = (10.0 / elements as f64) / (PI / elements as f64).sin();
            let (xm, ym) = (5.0 + q[mid], q[mid + 1]);
            assert!(xm.abs() < 1e-9 && (ym - diameter).abs() < 1e-9, "{elements} elements: middle at ({xm}, {ym})");
        }
    }

    #[test]
    fn rigid_motion_has_no_internal_force() {
        let el = Corotational { length: 1.0, angle: -0.5, ea: 1e6, ei: 1e3, rho: 1.0 };
        let (x1, x2) = ([0.0, 0.0], [0.5f64.cos(), -0.5f64.sin()]);
        let a = 2.5_f64; // a large rigid rotation about node 1, plus a translation
        let rot = |p: [f64; 2]| [a.cos() * p[0] - a.sin() * p[1], a.sin() * p[0] + a.cos() * p[1]];
        let p2 = rot(x2);
        let d = Vector6::new(0.3, -0.2, a, p2[0] - x2[0] + 0.3, p2[1] - x2[1] - 0.2, a);
        let (f, _, _) = el.force_and_tangent(x1, x2, &d, None);
        assert!(f.abs().max() < 1e-7, "{f}");
    }
}
