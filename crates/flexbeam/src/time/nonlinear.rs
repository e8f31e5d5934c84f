//! The nonlinear model's time stepping: the scheme's equilibrium at every step solved by
//! modified Newton iterations on a factorised tangent, held while it converges and turned with
//! the nodes; and the static equilibrium a run can start from.

use std::ops::ControlFlow;

use nalgebra::{Matrix3, Vector3};

use crate::fe::nonlinear::{
    node_turns, turn_translations, Clamps, HubCoupling, HubInstant, HubShare, Kinematics, NonlinearModel, StartFrame,
    HELD_TANGENT_CONTRACTION, NEWTON_MAX_ITERATIONS, NEWTON_TOLERANCE,
};
use crate::model::motion::{HubBody, HubMotion};
use crate::model::structure::NODE_DOFS;
use crate::solve::linalg::{dot, BandMatrix};
use crate::solve::solver::{LinearSolver, TreeLu};
use crate::time::hub::HubState;
use crate::time::scheme::{
    left_within, march, march_adaptive, newmark_predictors, AdaptiveSteps, Integration, IntegrationStats, LocalErrors,
    Sample, StepControl, StepError, Stepper, Steps, TimeGrid, TimeScheme,
};

/// Integrates the model from `q0` (free-DOF displacements in the hub frame at t = 0; zeros: the
/// undeformed structure) at rest in the hub frame, calling `observe` at every sample; returns the
/// statistics, or with them the step that failed.
pub fn integrate<F>(
    model: &NonlinearModel,
    motion: &HubMotion,
    grid: TimeGrid,
    scheme: TimeScheme,
    q0: &[f64],
    observe: F,
) -> Integration
where
    F: FnMut(&Sample) -> ControlFlow<()>,
{
    march(&mut NewtonSteps::new(model, motion, scheme, grid.dt, q0), grid, observe)
}

/// [`integrate`] with the step adapted to `control` ([`march_adaptive`]; a prescribed hub motion
/// only), `grid.dt` the largest step.
pub fn integrate_adaptive<F>(
    model: &NonlinearModel,
    motion: &HubMotion,
    grid: TimeGrid,
    control: StepControl,
    scheme: TimeScheme,
    q0: &[f64],
    observe: F,
) -> Integration
where
    F: FnMut(&Sample) -> ControlFlow<()>,
{
    assert!(model.hub.is_none(), "the adaptive step follows a prescribed hub motion");
    march_adaptive(&mut NewtonSteps::new(model, motion, scheme, grid.dt, q0), grid, control, observe)
}

/// A hub body's coordinates beside the nodes' ([`HubState`]), with their share of the held
/// Newton matrix: `[[A, B], [B^T, D]]` is solved by A's factors, with `Y = A^-1 B` and the Schur
/// complement `S = D - B^T Y` kept while the matrix is held. A fixed pivot's x and y rows are the
/// identity's.
struct HubCoordinates<'a> {
    state: HubState<'a>,
    /// The internal forces' generalized force on the hub at t_n, which generalized-alpha blends.
    internal_previous: Vector3<f64>,
    /// This iteration's forces and derivatives on the hub, and the held border, `Y` and `S^-1`.
    coupling: HubCoupling,
    border: [Vec<f64>; 3],
    solved_border: [Vec<f64>; 3],
    schur_inverse: Matrix3<f64>,
}

impl<'a> HubCoordinates<'a> {
    fn new(model: &NonlinearModel, body: &'a HubBody) -> Self {
        let n = model.dofs();
        let column = || std::array::from_fn(|_| vec![0.0; n]);
        HubCoordinates {
            state: HubState::new(body),
            internal_previous: Vector3::zeros(),
            coupling: HubCoupling::zeros(n),
            border: column(),
            solved_border: column(),
            schur_inverse: Matrix3::identity(),
        }
    }

    /// Keeps the border of the matrix just factored in `lu`, its solve and the inverse of its
    /// Schur complement `S = D - B^T A^-1 B`, `D = coupling.corner + inertia_factor diag(m, m, J)`,
    /// over the moving coordinates.
    fn hold(&mut self, lu: &mut TreeLu, inertia_factor: f64) -> Result<(), ()> {
        let mut schur = Matrix3::identity();
        for &j in self.state.moving {
            self.border[j].copy_from_slice(&self.coupling.border[j]);
            self.solved_border[j].copy_from_slice(&self.border[j]);
            lu.solve_in_place(&mut self.solved_border[j]);
        }
        for &i in self.state.moving {
            for &j in self.state.moving {
                let d = self.coupling.corner[(i, j)] + if i == j { inertia_factor * self.state.mass[i] } else { 0.0 };
                schur[(i, j)] = d - dot(&self.border[i], &self.solved_border[j]);
                if i == j && !(schur[(i, i)].abs() > f64::EPSILON * d.abs()) {
                    return Err(());
                }
            }
        }
        match schur.try_inverse() {
            Some(inverse) if inverse.iter().all(|x| x.is_finite()) => {
                self.schur_inverse = inverse;
                Ok(())
            }
            _ => Err(()),
        }
    }

    /// The bordered solve `[[A, B], [B^T, D]] (x, dh) = (r, r_h)`, given `x = A^-1 r` in place:
    /// `dh = S^-1 (r_h - B^T x)`, `x -= Y dh`; returns dh (zero in the held coordinates).
    fn solve(&self, x: &mut [f64], r_h: &Vector3<f64>) -> Vector3<f64> {
        let mut rhs = Vector3::zeros();
        for &i in self.state.moving {
            rhs[i] = r_h[i] - dot(&self.border[i], x);
        }
        let dh = self.schur_inverse * rhs;
        for &j in self.state.moving {
            x.iter_mut().zip(&self.solved_border[j]).for_each(|(x, y)| *x -= y * dh[j]);
        }
        dh
    }

    /// The coupling, to take its share of an evaluation of the forces at hub angle `angle`
    /// ([`HubShare`]); `afresh`: cleared first.
    fn share<F>(&mut self, angle: f64, factors: Option<F>, afresh: bool) -> HubShare<'_, F> {
        if afresh {
            self.coupling.clear();
        }
        HubShare { angle, factors, out: &mut self.coupling }
    }
}

/// The state of the nonlinear model's time loop and its work buffers: nothing is allocated
/// inside the loop.
struct NewtonSteps<'a> {
    model: &'a NonlinearModel,
    frame: StartFrame<'a>,
    gravity: [f64; 2],
    scheme: TimeScheme,
    dt: f64,
    /// Newton's tolerance, relative to the structure's size ([`NEWTON_TOLERANCE`] unless an
    /// adaptive step asks for less).
    tolerance: f64,
    /// Whether the coordinates below are relative to the prescribed hub frame (`u`, the node's
    /// displacement, rates and rotation in it), which the scheme then steps: its rigid motion is
    /// carried exactly, not integrated (a hub body's coordinates are inertial).
    relative: bool,
    /// The hub frame at t_{n+1} and at the blend t_{n+1-alpha_f} of the step under way.
    carrier_now: Carrier,
    carrier_alpha: Carrier,
    /// The inertial displacements, rates and accelerations at t_{n+1} and at the blends, which
    /// the forces read.
    inertial: [Vec<f64>; 3],
    inertial_alpha: [Vec<f64>; 3],
    /// The state at t_n (after a step, t_{n+1}): free-DOF displacements, rates, accelerations.
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Newmark's predictor `q* = q_n + dt v_n + dt^2 (1/2 - beta) a_n`, and `q_n` itself.
    q_star: Vec<f64>,
    q_previous: Vec<f64>,
    /// The iterate's rates at t_{n+1}, and the blends at n+1-alpha of q, v (alpha_f), a (alpha_m).
    v_new: Vec<f64>,
    a_new: Vec<f64>,
    q_alpha: Vec<f64>,
    v_alpha: Vec<f64>,
    a_alpha: Vec<f64>,
    /// The residual, then the correction.
    force: Vec<f64>,
    /// The internal forces (elastic and damping) at the end of the step before: generalized-alpha
    /// blends them, not the configurations.
    f_int_previous: Vec<f64>,
    /// Relative coordinates: f_int_previous in the frame of the step's blend.
    f_int_turned: Vec<f64>,
    tangent: BandMatrix,
    /// The structure's tangent couples its node blocks as a tree: block elimination, or the band
    /// LU with pivoting from the first nearly singular pivot block on.
    lu: TreeLu,
    /// Modified Newton: the factorised tangent is kept while it converges (`stale` when it must
    /// be formed afresh), formed at the blend `held_at`; `turns` turns it with the nodes since.
    stale: bool,
    held_at: Vec<f64>,
    turns: Vec<(f64, f64)>,
    /// The clamped nodes at t_{n+1}, at t_n and blended at n+1-alpha.
    clamps_now: Clamps,
    clamps_previous: Clamps,
    clamps: Clamps,
    /// The hub body's coordinates, when the model has one.
    hub: Option<HubCoordinates<'a>>,
    /// The coordinates' local errors: of the relative ones from their accelerations' changes, of
    /// a hub body's inertial ones from the third differences of the nodes' displacements in the
    /// hub frame (theirs are mostly the rigid motion's), `relative_history`.
    errors: LocalErrors,
    /// A hub body's nodes' displacements in its frame over the last steps, newest last.
    relative_history: std::collections::VecDeque<Vec<f64>>,
}

impl<'a> NewtonSteps<'a> {
    /// At `q0` and at rest in the hub frame at t = 0: the frame's rigid velocity,
    /// `hub_v + omega J p`, at every free node.
    fn new(model: &'a NonlinearModel, motion: &'a HubMotion, scheme: TimeScheme, dt: f64, q0: &[f64]) -> Self {
        let n = model.dofs();
        let frame = StartFrame::of(motion);
        let mut v = vec![0.0; n];
        let (omega0, hub_v0) = (motion.spin.rate(0.0), frame.hub_velocity(0.0));
        for (node, x) in model.structure.nodes().iter().enumerate() {
            if let Some(b) = model.structure.node_dofs(node) {
                let p = [x[0] + q0[b], x[1] + q0[b + 1]];
                (v[b], v[b + 1], v[b + 2]) = (hub_v0[0] - omega0 * p[1], hub_v0[1] + omega0 * p[0], omega0);
            }
        }
        let tangent = model.pattern.clone();
        let clamps = Clamps::zeros(model.structure.nodes().len());
        let relative = model.hub.is_none();
        let mut q = q0.to_vec();
        if relative {
            let (x, xv) = (q.clone(), v.clone());
            model.relative(&frame.at(0.0), [&x, &xv, &vec![0.0; n]], [&mut q, &mut v, &mut vec![0.0; n]]);
        }
        let zeros = || std::array::from_fn(|_| vec![0.0; n]);
        NewtonSteps {
            model,
            gravity: frame.gravity(),
            frame,
            scheme,
            dt,
            tolerance: NEWTON_TOLERANCE,
            relative,
            carrier_now: Carrier::at(HubInstant::default()),
            carrier_alpha: Carrier::at(HubInstant::default()),
            inertial: zeros(),
            inertial_alpha: zeros(),
            q,
            v,
            a: vec![0.0; n],
            q_star: vec![0.0; n],
            q_previous: vec![0.0; n],
            v_new: vec![0.0; n],
            a_new: vec![0.0; n],
            q_alpha: vec![0.0; n],
            v_alpha: vec![0.0; n],
            a_alpha: vec![0.0; n],
            force: vec![0.0; n],
            f_int_previous: vec![0.0; n],
            f_int_turned: vec![0.0; n],
            lu: TreeLu::new(&tangent),
            tangent,
            stale: true,
            held_at: vec![0.0; n],
            turns: vec![(0.0, 1.0); n / NODE_DOFS],
            clamps_now: clamps.clone(),
            clamps_previous: clamps.clone(),
            clamps,
            hub: model.hub.as_ref().map(|body| HubCoordinates::new(model, body)),
            errors: LocalErrors::new(scheme, dt, n),
            relative_history: std::collections::VecDeque::with_capacity(4),
        }
    }

    /// The clamps at t = 0 and the consistent initial accelerations ([`NewtonSteps::accelerate`]).
    fn start(&mut self) -> Result<(), StepError> {
        let hub0 = match self.hub {
            None => self.frame.at(0.0),
            Some(_) => HubInstant::default(),
        };
        self.clamps_previous.follow(self.model, &hub0);
        self.accelerate(0.0, &hub0)
    }

    /// The accelerations consistent with the state at t (q, v and the clamps, the hub at `hub`):
    /// `M(q) a = -(f_int + f_d + f_inertia(a = 0) - f_g)`, with the hub body's rows
    /// `diag(m, m, J) h'' + G^T (...) = (m g + F, tau) + drag` bordering it, tau the torque from t
    /// on. A run starts so, and
    /// restarts so at each switch of the torque, where the accelerations jump: carried over, the
    /// old ones would leave the rates off by a step's share of the jump. The LU then holds the
    /// mass matrix, which the next step replaces.
    fn accelerate(&mut self, t: f64, hub: &HubInstant) -> Result<(), StepError> {
        let (model, n) = (self.model, self.model.dofs());
        // Solved for the inertial accelerations at rest (a = 0) in the inertial frame.
        self.a.fill(0.0);
        carry(model, self.relative, &Carrier::at(*hub), [&self.q, &self.v, &self.a], &mut self.inertial);
        let [x, xv, xa] = &mut self.inertial;
        xa.fill(0.0);
        let previous = &self.clamps_previous;
        let rates = Some((&xv[..], &previous.v[..], 0.0));
        let mut body = self.hub.as_mut();
        let share = body.as_deref_mut().map(|body| body.share(hub.angle, None, true));
        model.internal(x, &previous.x, rates, &mut self.force, None, share);
        if let Some(body) = body.as_deref_mut() {
            body.internal_previous = body.coupling.force;
        }
        self.f_int_previous.copy_from_slice(&self.force);
        if self.relative {
            turn_translations(&mut self.f_int_previous, std::iter::repeat(hub.angle.sin_cos()), true);
        }
        let mut mass = model.zeros();
        let at_rest = Kinematics {
            q: x,
            v: xv,
            a: xa,
            roots: &previous.x,
            roots_v: &previous.v,
            roots_a: &previous.a,
            field: None,
        };
        let frame = hub.frame();
        let share = body.as_deref_mut().map(|body| body.share(hub.angle, Some((1.0, 0.0)), false));
        let drag =
            model.inertia_forces(&at_rest, self.gravity, frame, 1.0, 0.0, 0.0, &mut self.force, Some(&mut mass), share);
        let hub_residual = body.map(|body| {
            let state = &mut body.state;
            state.torque = state.torque_from(t, self.dt);
            state.applied(state.torque, state.body.force_at(t), self.gravity) + drag - body.coupling.force
        });
        for i in 0..n {
            if mass.get(i, i) == 0.0 {
                // A massless rotation (linear inertia, no point mass): quasi-static, no acceleration.
                mass.add(i, i, 1.0);
                self.force[i] = 0.0;
            }
        }
        xa.iter_mut().zip(&self.force).for_each(|(x, f)| *x = -f);
        self.stale = true;
        if xa.iter().any(|x| *x != 0.0) || hub_residual.is_some() {
            let singular = StepError::Singular { t, column: None };
            self.lu.factor(&mass).map_err(|_| singular)?;
            self.lu.solve_in_place(xa);
            if let (Some(body), Some(r)) = (self.hub.as_mut(), hub_residual) {
                body.hold(&mut self.lu, 1.0).map_err(|_| singular)?;
                body.state.acceleration = body.solve(xa, &r);
                // The clamps accelerate with the hub (the next step blends them).
                self.clamps_previous.follow(model, &body.state.now());
            }
        }
        match self.relative {
            // u'' alone is new: u and u' go to scratch (they are q and v again, to round-off).
            true => model.relative(hub, [x, xv, xa], [&mut self.q_star, &mut self.v_new, &mut self.a]),
            false => self.a.copy_from_slice(xa),
        }
        Ok(())
    }

    /// One step to `t`: the clamps' motion, Newmark's predictor, Newton's iterations on the
    /// scheme's equilibrium, and the update of the rates; returns the iterations it took.
    fn step(&mut self, t: f64, stats: &mut IntegrationStats) -> Result<usize, StepError> {
        let TimeScheme { alpha_f, beta, gamma, .. } = self.scheme;
        let dt = self.dt;
        let t_alpha = t - alpha_f * dt;
        // A hub body's frame comes from its iterate, in each Newton iteration.
        let prescribed_frame = match self.hub.as_mut() {
            None => {
                // The coordinates are relative to the frame: its blend is the frame at t_alpha,
                // where the clamps are too.
                (self.carrier_now, self.carrier_alpha) =
                    (Carrier::at(self.frame.at(t)), Carrier::at(self.frame.at(t_alpha)));
                self.clamps_now.follow(self.model, &self.carrier_now.instant);
                self.clamps.follow(self.model, &self.carrier_alpha.instant);
                self.carrier_alpha.instant.frame()
            }
            Some(hub) => {
                hub.state.predict(self.scheme, dt);
                ([0.0; 2], [0.0; 2], 0.0)
            }
        };
        // Relative coordinates: the blend's internal forces at t_n in the frame of the blend, where
        // those at t_{n+1} are taken too. Blending the forces of two turned configurations would
        // shorten them by (omega dt)^2 alpha_f (1 - alpha_f) / 2 (it put the 10 m spin-up's tip
        // 6e-6 m off at dt 1e-3, ten times the scheme's own error); one of them turned would
        // leave the tangent a turn off the residual (0.2 of each correction at 6 rad/s).
        if self.relative {
            self.f_int_turned.copy_from_slice(&self.f_int_previous);
            turn_translations(&mut self.f_int_turned, std::iter::repeat(self.carrier_alpha.turn), false);
        }
        let n = self.model.dofs();
        for i in 0..n {
            (self.q_star[i], _) = newmark_predictors(beta, gamma, dt, (self.q[i], self.v[i], self.a[i]));
        }
        // Start from a_{n+1} = a_n: q_{n+1} = q* + beta dt^2 a_n. (Extrapolating from a_{n-1} as
        // well takes fewer iterations, but a stiff mode's step-to-step jitter in a then throws
        // Newton's start far off: the right angle with one element in beam 2 failed so.)
        self.q_previous.copy_from_slice(&self.q);
        for i in 0..n {
            self.q[i] = self.q_star[i] + beta * dt * dt * self.a[i];
        }
        let mut iterations = 0;
        let mut last_correction = f64::INFINITY;
        loop {
            iterations += 1;
            stats.newton_iterations += 1;
            let correction = self.newton_iteration(t, prescribed_frame, stats)?;
            if !correction.is_finite() {
                return Err(StepError::NotConverged { t, correction });
            }
            if converged(correction, last_correction, self.tolerance) {
                break;
            }
            if iterations >= NEWTON_MAX_ITERATIONS {
                return Err(StepError::NotConverged { t, correction });
            }
            // A held tangent that no longer shrinks the correction fast enough is refactored.
            if correction > HELD_TANGENT_CONTRACTION * last_correction {
                self.stale = true;
            }
            last_correction = correction;
        }
        self.finish_step();
        if let Some(hub) = self.hub.as_ref().filter(|hub| hub.state.body.drive.switches_at(t, self.dt)) {
            let at = hub.state.now();
            self.accelerate(t, &at)?;
        } else if let Some(hub) = self.hub.as_mut() {
            hub.state.torque = hub.state.torque_from(t, self.dt);
        }
        Ok(iterations)
    }

    /// One Newton correction of q_{n+1} (and of the hub body's h_{n+1}); returns its size
    /// relative to the structure.
    ///
    /// The residual at the blends: `R = f_inertia(q, v, a) - f_g` at n+1-alpha plus the blend of
    /// the internal forces `(1 - alpha_f) f(q_{n+1}, v_{n+1}) + alpha_f f(q_n, v_n)`,
    /// `f = f_int + f_d` (Chung and Hulbert's form: the internal force of a blended configuration
    /// is not objective, as the mean of two turned configurations is a shortened one, and its
    /// spurious strain, (omega dt)^2 / 8 in a spinning beam, put the 10 m spin-up's tip u 0.24 %
    /// off at dt 1e-3). Its derivative `dR/dq = (1 - alpha_f) (K_T + gamma / (beta dt) C_T) +
    /// (1 - alpha_m) M(q) / (beta dt^2)` is formed only when the held one is stale. The structure
    /// turns with the hub and its elements with their nodes; an objective tangent turns with them,
    /// `K ~ R K_0 R^T` (R turning each node's translation by the change of its rotation since the
    /// tangent was formed), so the held one is solved as `R K_0^-1 R^T`. A hub body adds its rows,
    /// `diag(m, m, J) h''_{n+1-alpha_m} + G^T f_c - (m g + F, tau) - drag` ([`HubCoordinates::torque_in_step`],
    /// [`HubCoupling`]), bordering the matrix.
    fn newton_iteration(
        &mut self,
        t: f64,
        prescribed_frame: ([f64; 2], [f64; 2], f64),
        stats: &mut IntegrationStats,
    ) -> Result<f64, StepError> {
        let TimeScheme { alpha_m, alpha_f, beta, gamma } = self.scheme;
        let (model, dt, n) = (self.model, self.dt, self.model.dofs());
        let c_mass = 1.0 / (beta * dt * dt);
        let velocity_factor = gamma / (beta * dt);
        // a_{n+1} = (q - q*) / (beta dt^2), v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1}),
        // and their blends: q, v at n+1-alpha_f, a at n+1-alpha_m.
        for i in 0..n {
            self.a_new[i] = (self.q[i] - self.q_star[i]) * c_mass;
            self.v_new[i] = self.v[i] + dt * ((1.0 - gamma) * self.a[i] + gamma * self.a_new[i]);
            self.q_alpha[i] = (1.0 - alpha_f) * self.q[i] + alpha_f * self.q_previous[i];
            self.v_alpha[i] = (1.0 - alpha_f) * self.v_new[i] + alpha_f * self.v[i];
            self.a_alpha[i] = (1.0 - alpha_m) * self.a_new[i] + alpha_m * self.a[i];
        }
        let relative = self.relative;
        // Relative coordinates: q_{n+1} placed in the frame of the blend, where the inertia is
        // taken (its internal forces are those at t_{n+1} turned by R_alpha R_{n+1}^T).
        carry(model, relative, &self.carrier_alpha, [&self.q, &self.v_new, &self.a_new], &mut self.inertial);
        carry(
            model,
            relative,
            &self.carrier_alpha,
            [&self.q_alpha, &self.v_alpha, &self.a_alpha],
            &mut self.inertial_alpha,
        );
        // A hub body's iterate: its rates and accelerations at t_{n+1} (Newmark's), the clamps
        // following it, and its coordinates and rates at n+1-alpha_f, the frame's.
        let hub_iterate = self.hub.as_ref().map(|hub| {
            let hub = &hub.state;
            let (rate, acceleration) = hub.rates(self.scheme, dt);
            let h_alpha = hub.h * (1.0 - alpha_f) + hub.h_previous * alpha_f;
            (HubState::instant(&hub.h, &rate, &acceleration), h_alpha, rate * (1.0 - alpha_f) + hub.rate * alpha_f)
        });
        let frame = match hub_iterate {
            None => prescribed_frame,
            Some((now, h_alpha, rate_alpha)) => {
                self.clamps_now.follow(model, &now);
                self.clamps.blend(&self.clamps_now, &self.clamps_previous, alpha_f, alpha_m);
                ([h_alpha.x, h_alpha.y], [rate_alpha.x, rate_alpha.y], rate_alpha.z)
            }
        };
        let h_alpha = hub_iterate.map(|(_, h_alpha, _)| h_alpha);
        let [x, xv, _] = &self.inertial;
        let clamps = if relative { &self.clamps } else { &self.clamps_now };
        let rates = model.damping.is_some().then_some((&xv[..], &clamps.v[..], velocity_factor));
        let refresh = self.stale;
        let share = self.hub.as_mut().map(|hub| hub.share(hub.state.h.z, refresh.then_some(1.0 - alpha_f), true));
        let tangent = refresh.then_some(&mut self.tangent);
        model.internal(x, &clamps.x, rates, &mut self.force, tangent, share);
        let previous = if relative { &self.f_int_turned } else { &self.f_int_previous };
        self.force.iter_mut().zip(previous).for_each(|(f, f0)| *f = (1.0 - alpha_f) * *f + alpha_f * f0);
        if refresh {
            self.tangent.scale(1.0 - alpha_f);
        }
        if let Some(hub) = self.hub.as_mut() {
            hub.coupling.force = (1.0 - alpha_f) * hub.coupling.force + alpha_f * hub.internal_previous;
        }
        let [x_alpha, v_alpha, a_alpha] = &self.inertial_alpha;
        let state = Kinematics {
            q: x_alpha,
            v: v_alpha,
            a: a_alpha,
            roots: &self.clamps.x,
            roots_v: &self.clamps.v,
            roots_a: &self.clamps.a,
            field: None,
        };
        let factors = refresh.then_some(((1.0 - alpha_m) * c_mass, 1.0 - alpha_f));
        let share = self.hub.as_mut().zip(h_alpha).map(|(hub, h_alpha)| hub.share(h_alpha.z, factors, false));
        // Relative coordinates: the frame's terms of x''_alpha, `R (omega' J r - omega^2 r + 2
        // omega J u')`, in the matrix too (the Coriolis term is 0.1 of the mass's at 20 rad/s and
        // dt 5e-3, where Newton without it took three iterations a step).
        let (mass_factor, turning) = match relative {
            true => {
                let HubInstant { omega, omega_dot, .. } = self.carrier_alpha.instant;
                let factor = (1.0 - alpha_m) * c_mass - (1.0 - alpha_f) * omega * omega;
                (factor, (1.0 - alpha_f) * (omega_dot + 2.0 * omega * velocity_factor))
            }
            false => ((1.0 - alpha_m) * c_mass, 0.0),
        };
        let drag = model.inertia_forces(
            &state,
            self.gravity,
            frame,
            mass_factor,
            (1.0 - alpha_f) * velocity_factor,
            turning,
            &mut self.force,
            refresh.then_some(&mut self.tangent),
            share,
        );
        let hub_residual = self.hub.as_mut().zip(hub_iterate).map(|(hub, (now, h_alpha, _))| {
            let acceleration = Vector3::new(now.acceleration[0], now.acceleration[1], now.omega_dot);
            let omega_alpha = frame.2;
            let state = &mut hub.state;
            let (torque, d_theta, d_omega) = state.torque_in_step(t, dt, t - alpha_f * dt, h_alpha.z, omega_alpha);
            state.torque_step = torque;
            state.force_step = state.body.force_at(t - alpha_f * dt);
            if refresh {
                // A servo's torque depends on the iterate: `-dtau/dtheta_{n+1}` joins the corner.
                hub.coupling.corner[(2, 2)] -= (1.0 - alpha_f) * (d_theta + d_omega * velocity_factor);
            }
            let state = &hub.state;
            let inertia = (acceleration * (1.0 - alpha_m) + state.acceleration * alpha_m).component_mul(&state.mass);
            // The frame's drag on the structure pushes the hub the other way.
            state.applied(torque, state.force_step, self.gravity) + drag - hub.coupling.force - inertia
        });
        if refresh {
            let singular = StepError::Singular { t, column: None };
            self.lu.factor(&self.tangent).map_err(|_| singular)?;
            if let Some(hub) = self.hub.as_mut() {
                hub.hold(&mut self.lu, (1.0 - alpha_m) * c_mass).map_err(|_| singular)?;
            }
            stats.factorisations += 1;
            self.stale = false;
            self.held_at.copy_from_slice(&self.inertial[0]);
        }
        self.force.iter_mut().for_each(|r| *r = -*r);
        node_turns(&self.held_at, &self.inertial[0], &mut self.turns);
        turn_translations(&mut self.force, self.turns.iter().copied(), true);
        self.lu.solve_in_place(&mut self.force);
        let dh = match (self.hub.as_ref(), hub_residual) {
            (Some(hub), Some(r)) => hub.solve(&mut self.force, &r),
            _ => Vector3::zeros(),
        };
        turn_translations(&mut self.force, self.turns.iter().copied(), false);
        if relative {
            // du = R_alpha^T dq, the correction in the frame.
            turn_translations(&mut self.force, std::iter::repeat(self.carrier_alpha.turn), true);
        }
        let hub_correction = (dh.x.hypot(dh.y) / model.scale).max(dh.z.abs());
        let correction = correction_size(&self.force, model.scale).max(hub_correction);
        self.q.iter_mut().zip(&self.force).for_each(|(x, dx)| *x += dx);
        if let Some(hub) = self.hub.as_mut() {
            hub.state.h += dh;
        }
        Ok(correction)
    }

    /// A hub body's step: the local errors of the nodes' displacements in the hub frame at `hub`,
    /// `C dt^3 |u'''|` with `dt^3 u''' ~ u_n - 3 u_{n-1} + 3 u_{n-2} - u_{n-3}` (a change of dt
    /// starts the differences afresh).
    fn add_relative_errors(&mut self, hub: &HubInstant) {
        let mut u = match self.relative_history.len() {
            4 => self.relative_history.pop_front().expect("four held"),
            _ => vec![0.0; self.q.len()],
        };
        self.model.hub_displacements_into(&self.q, hub, &mut u);
        self.relative_history.push_back(u);
        if let (Some(u0), Some(u1), Some(u2), Some(u3)) = (
            self.relative_history.front(),
            self.relative_history.get(1),
            self.relative_history.get(2),
            self.relative_history.get(3),
        ) {
            let c = self.scheme.local_error_constant();
            for (i, e) in self.errors.sums.iter_mut().enumerate() {
                *e += c * (u3[i] - 3.0 * u2[i] + 3.0 * u1[i] - u0[i]).abs();
            }
        }
    }

    /// The converged step's rates, the internal forces the next step blends, and the clamps
    /// moved on.
    fn finish_step(&mut self) {
        let TimeScheme { alpha_f, beta, gamma, .. } = self.scheme;
        let dt = self.dt;
        let c_mass = 1.0 / (beta * dt * dt);
        for i in 0..self.model.dofs() {
            let a_next = (self.q[i] - self.q_star[i]) * c_mass;
            if self.relative {
                self.errors.sums[i] += self.errors.per_change * (a_next - self.a[i]).abs();
            }
            self.v[i] += dt * ((1.0 - gamma) * self.a[i] + gamma * a_next);
            self.a[i] = a_next;
        }
        if let Some(hub) = self.hub.as_mut() {
            // The clamps at the converged h (the last iteration's were one correction off).
            hub.state.finish(self.scheme, dt);
            let now = hub.state.now();
            self.clamps_now.follow(self.model, &now);
            self.add_relative_errors(&now);
        }
        carry(self.model, self.relative, &self.carrier_now, [&self.q, &self.v, &self.a], &mut self.inertial);
        if alpha_f != 0.0 {
            // The blend's f(q_n, v_n) of the next step, at the converged state: the last iterate's
            // is one Newton correction off, times the axial stiffness (it put the axial force of a
            // cantilever hanging still under gravity 1.2e-3 N off, 5 times what the test allows).
            let [x, xv, _] = &self.inertial;
            let rates = self.model.damping.is_some().then_some((&xv[..], &self.clamps_now.v[..], 0.0));
            let share = self.hub.as_mut().map(|hub| hub.share(hub.state.h.z, None, true));
            self.model.internal(x, &self.clamps_now.x, rates, &mut self.f_int_previous, None, share);
            if self.relative {
                let turn = self.carrier_now.turn;
                turn_translations(&mut self.f_int_previous, std::iter::repeat(turn), true);
            }
            if let Some(hub) = self.hub.as_mut() {
                hub.internal_previous = hub.coupling.force;
            }
        }
        std::mem::swap(&mut self.clamps_previous, &mut self.clamps_now);
    }
}

impl Steps for NewtonSteps<'_> {
    fn start(&mut self) -> Result<(), StepError> {
        NewtonSteps::start(self)
    }

    fn step(&mut self, t: f64, stats: &mut IntegrationStats) -> Result<usize, StepError> {
        NewtonSteps::step(self, t, stats)
    }

    fn sample(&self, step: usize, t: f64, iterations: usize) -> Sample<'_> {
        let hub = self.hub.as_ref().map(|hub| hub.state.sample());
        let [q, v, a] = &self.inertial;
        Sample { step, t, q, v, a, iterations, local_errors: &self.errors.sums, hub }
    }
}

impl AdaptiveSteps for NewtonSteps<'_> {
    fn set_dt(&mut self, dt: f64) {
        // The held matrix's mass term goes as 1 / dt^2.
        self.dt = dt;
        self.stale = true;
        self.errors.per_change = self.scheme.local_error_constant() * dt * dt;
        self.relative_history.clear();
    }

    fn set_newton_tolerance(&mut self, m: f64) {
        self.tolerance = (m / self.model.scale).min(NEWTON_TOLERANCE);
    }

    /// The translations of the coordinates, relative to the hub frame.
    fn deflections(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.q.chunks_exact(NODE_DOFS).flat_map(|u| [u[0], u[1]]));
    }

    fn error_constant(&self) -> f64 {
        self.scheme.local_error_constant()
    }
}

/// The hub frame at an instant with the (sin, cos) of its angle, which the step reads often.
#[derive(Clone, Copy, Debug)]
struct Carrier {
    instant: HubInstant,
    turn: (f64, f64),
}

impl Carrier {
    fn at(instant: HubInstant) -> Self {
        Carrier { instant, turn: instant.angle.sin_cos() }
    }
}

/// The inertial values of the coordinates `state = (q, q', q'')` at the hub frame `hub` into
/// `out`: carried where they are relative to it ([`NonlinearModel::carry`]), copied where they
/// are inertial already.
fn carry(model: &NonlinearModel, relative: bool, hub: &Carrier, state: [&[f64]; 3], out: &mut [Vec<f64>; 3]) {
    let [x, v, a] = out;
    match relative {
        true => model.carry(&hub.instant, hub.turn, state, [x, v, a]),
        false => [x, v, a].into_iter().zip(state).for_each(|(o, s)| o.copy_from_slice(s)),
    }
}

/// Newton's iterate is converged when its correction is below [`NEWTON_TOLERANCE`], or, once the
/// held tangent's contraction `theta = |dq_k| / |dq_k-1|` is measured, when the error left after
/// the correction, `theta / (1 - theta) |dq_k|` (Hairer & Wanner's estimate, IV.8), is below a
/// tenth of it. That saves the iteration that would only confirm it, a quarter of the 10 m
/// spin-up's, and moves its peak by 2e-10 of itself.
fn converged(correction: f64, last_correction: f64, tolerance: f64) -> bool {
    correction < tolerance
        || (last_correction.is_finite() && left_within(correction / last_correction, correction, tolerance))
}

impl Stepper for NonlinearModel {
    fn dofs(&self) -> usize {
        NonlinearModel::dofs(self)
    }

    /// The scheme's equilibrium solved by modified Newton iterations, [`integrate`].
    fn integrate(
        &self,
        motion: &HubMotion,
        grid: TimeGrid,
        scheme: TimeScheme,
        q0: &[f64],
        observe: &mut dyn FnMut(&Sample) -> ControlFlow<()>,
    ) -> Integration {
        integrate(self, motion, grid, scheme, q0, observe)
    }
}

pub(crate) fn static_equilibrium(model: &NonlinearModel, motion: &HubMotion) -> Result<Vec<f64>, StepError> {
    let frame = StartFrame::of(motion);
    let n = model.dofs();
    let (a_hub, omega, omega_dot) = (frame.hub_acceleration(0.0), motion.spin.rate(0.0), motion.spin.acceleration(0.0));
    let g = frame.gravity();
    let clamped = model.structure.nodes().len();
    // At rest in the hub frame the clamped nodes neither move nor accelerate in it; `field`
    // gives every particle's acceleration.
    let zeros = vec![[0.0; 3]; clamped];
    let (roots, roots_v, roots_a) = (&zeros, &zeros, &zeros);
    let (mut force, zero) = (vec![0.0; n], vec![0.0; n]);
    let mut tangent = model.pattern.clone();
    let mut lu = TreeLu::new(&tangent);
    let mut last = f64::INFINITY;
    for increments in [1, 4, 16] {
        let mut q = vec![0.0; n];
        let mut converged = true;
        'load: for k in 1..=increments {
            let load = k as f64 / increments as f64;
            let (w2, wd, ah) = (load * omega * omega, load * omega_dot, [load * a_hub[0], load * a_hub[1]]);
            for _ in 0..50 {
                model.internal(&q, roots, None, &mut force, Some(&mut tangent), None);
                let at_rest =
                    Kinematics { q: &q, v: &zero, a: &zero, roots, roots_v, roots_a, field: Some((ah, wd, w2)) };
                let mut mass = model.zeros();
                model.inertia_forces(
                    &at_rest,
                    [load * g[0], load * g[1]],
                    ([0.0, 0.0], [0.0, 0.0], 0.0),
                    1.0,
                    0.0,
                    0.0,
                    &mut force,
                    Some(&mut mass),
                    None,
                );
                tangent.axpy(-w2, &mass);
                if lu.factor(&tangent).is_err() {
                    return Err(StepError::Singular { t: 0.0, column: None });
                }
                force.iter_mut().for_each(|r| *r = -*r);
                lu.solve_in_place(&mut force);
                q.iter_mut().zip(&force).for_each(|(x, dx)| *x += dx);
                last = correction_size(&force, model.scale);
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
    Err(StepError::NotConverged { t: 0.0, correction: last })
}

/// The size of a Newton correction `dq` (free DOFs), which [`NEWTON_TOLERANCE`] bounds: the
/// largest nodal translation over the structure's `length_scale` (m), or rotation (rad).
fn correction_size(dq: &[f64], length_scale: f64) -> f64 {
    dq.chunks_exact(NODE_DOFS).map(|d| (d[0].abs().max(d[1].abs()) / length_scale).max(d[2].abs())).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::scheme::Stopped;

    /// An integration's cost and the error that stopped it, if any.
    fn split(r: Integration) -> (IntegrationStats, Option<StepError>) {
        match r {
            Ok(stats) => (stats, None),
            Err(Stopped { stats, error }) => (stats, Some(error)),
        }
    }
    use crate::fe::damping::Rayleigh;
    use crate::model::structure::Structure;

    /// The stopping test: a small correction, or a measured contraction that leaves less than a
    /// tenth of the tolerance after a larger one; never on a first correction, nor when diverging.
    #[test]
    fn newton_stops_when_the_error_left_is_below_the_tolerance() {
        let tol = NEWTON_TOLERANCE;
        assert!(converged(0.5 * tol, f64::INFINITY, tol));
        assert!(!converged(tol, f64::INFINITY, tol), "below the tolerance, not at it");
        assert!(!converged(2.0 * tol, f64::INFINITY, tol));
        // theta = 1e-3: 1e-3 / (1 - 1e-3) 10 tol < 0.1 tol.
        assert!(converged(10.0 * tol, 1e4 * tol, tol));
        // theta = 0.1: 0.11 10 tol > 0.1 tol.
        assert!(!converged(10.0 * tol, 100.0 * tol, tol));
        // theta / (1 - theta) just above and below a tenth of the tolerance at |dq| = 2 tol.
        assert!(!converged(2.0 * tol, 2.0 * tol / 0.0477, tol));
        assert!(converged(2.0 * tol, 2.0 * tol / 0.0475, tol));
        assert!(!converged(10.0 * tol, 5.0 * tol, tol));
    }

    /// On a fast spin-up the structure turns by tens of radians and swings about the hub's angle;
    /// the held tangent, turned with its nodes, is refactored in a small fraction of the steps
    /// (unturned, the axial stiffness it holds goes stale within a few steps: 26 000
    /// factorisations in 30 000 steps on the paper's spin-up; turned by the hub angle only, 4 400
    /// in these 5 000) and modified Newton takes few iterations a step, in either scheme
    /// (measured: 159 and 164 factorisations, 3.1 and 3.2 iterations a step; generalized-alpha's
    /// tangent unscaled by `1 - alpha_f`, planted, is refactored 30 000 times).
    #[test]
    fn the_held_tangent_turns_with_the_hub() {
        use crate::model::motion::Spin;
        use crate::model::structure::Beam;
        use crate::model::structure::Material;
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 5, material: Material::PAPER }]);
        let model = NonlinearModel::new(&s);
        let motion = HubMotion::new(Spin::SpinUp { omega_s: 6.0, t_s: 2.0 }, None);
        let grid = TimeGrid { dt: 1e-3, steps: 5000, sample_every: 1 };
        for scheme in [TimeScheme::AVERAGE_ACCELERATION, TimeScheme::generalized_alpha(0.8)] {
            let (mut tip, mut iterations, mut fewest) = (0.0_f64, 0, usize::MAX);
            let (stats, failure) =
                split(integrate(&model, &motion, grid, scheme, &vec![0.0; model.dofs()], |sample| {
                    let n = model.dofs();
                    tip = tip.max(sample.q[n - 3].hypot(sample.q[n - 2]));
                    if sample.step > 0 {
                        iterations += sample.iterations;
                        fewest = fewest.min(sample.iterations);
                    }
                    std::ops::ControlFlow::Continue(())
                }));
            assert!(failure.is_none(), "{failure:?}");
            assert_eq!(stats.steps, 5000);
            // The statistics count what the steps did: every step iterates at least once, and the
            // first one forms the tangent.
            assert!(
                stats.newton_iterations == iterations && fewest >= 1 && stats.factorisations >= 1,
                "{stats:?}: {iterations} iterations seen, at least {fewest} a step"
            );
            assert!(
                motion.spin.angle(5.0) > 20.0 && tip > 19.9,
                "the beam turned by {} rad, its tip moved up to {tip} m",
                motion.spin.angle(5.0)
            );
            assert!(
                stats.factorisations < stats.steps / 20,
                "{scheme:?}: {} factorisations in {} steps",
                stats.factorisations,
                stats.steps
            );
            assert!(
                stats.newton_iterations < 4 * stats.steps,
                "{scheme:?}: {} iterations in {} steps",
                stats.newton_iterations,
                stats.steps
            );
        }
    }

    /// Newton's matrix holds the chain rule through the blends, `dv_alpha/dq = (1 - alpha_f)
    /// gamma / (beta dt)` for the velocity terms beside `(1 - alpha_m) / (beta dt^2)` for the
    /// mass: on a linear problem it is then the exact, constant derivative of the residual, so
    /// one factorisation serves the whole run and each step converges in its first correction
    /// (a second iteration confirms it). A kicked cantilever a centimetre out (linear to (v/L)^2
    /// = 3e-6), damped by a mass-proportional alpha = 50 1/s at dt = 1e-2, where the damping's
    /// share of the matrix is `gamma alpha dt` = a quarter of the mass's: measured 1
    /// factorisation and 2.00 (trapezoidal) and 1.63 (generalized-alpha) iterations a step. With
    /// that velocity factor divided, added or taken with `1 + alpha_f` (planted), generalized-alpha
    /// refactors 224 to 344 times; the trapezoidal rule, where it differs, 311 times or takes 2.21
    /// iterations a step.
    #[test]
    fn newton_forms_the_matrix_of_a_linear_damped_vibration_once() {
        use crate::model::motion::{HubTranslation, Spin};
        use crate::model::structure::Beam;
        use crate::model::structure::Material;
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 20, material: Material::PAPER }]);
        let model = NonlinearModel::new(&s).with_damping(Some(Rayleigh { alpha: 50.0, beta: 0.0 }));
        let motion = HubMotion::new(Spin::None, Some(HubTranslation::Ramp { velocity: [0.0, 0.01], t_s: 0.5 }));
        let grid = TimeGrid { dt: 1e-2, steps: 200, sample_every: 1 };
        for scheme in [TimeScheme::AVERAGE_ACCELERATION, TimeScheme::generalized_alpha(0.8)] {
            let (stats, failure) = split(integrate(&model, &motion, grid, scheme, &vec![0.0; model.dofs()], |_| {
                std::ops::ControlFlow::Continue(())
            }));
            assert!(failure.is_none(), "{scheme:?}: {failure:?}");
            assert!(stats.factorisations == 1 && stats.newton_iterations <= 2 * stats.steps, "{scheme:?}: {stats:?}");
        }
    }

    /// A step whose Newton iteration does not converge stops the run after exactly
    /// `NEWTON_MAX_ITERATIONS` iterations, and the statistics count the failing step's iterations
    /// beside those of the steps before it. The model converges at steps far beyond any a
    /// scenario may ask (the hub turning by 0.5 rad a step); at 20 rad/s the trapezoidal rule's
    /// step of 1 s, 20 rad a step, fails (0.5 s converges).
    #[test]
    fn a_step_that_does_not_converge_stops_at_the_iteration_limit() {
        use crate::model::motion::Spin;
        use crate::model::structure::Beam;
        use crate::model::structure::Material;
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 20, material: Material::PAPER }]);
        let model = NonlinearModel::new(&s);
        let motion = HubMotion::new(Spin::SpinUp { omega_s: 20.0, t_s: 15.0 }, None);
        let grid = TimeGrid { dt: 1.0, steps: 30, sample_every: 1 };
        let mut completed = 0;
        let (stats, failure) = split(integrate(
            &model,
            &motion,
            grid,
            TimeScheme::AVERAGE_ACCELERATION,
            &vec![0.0; model.dofs()],
            |sample| {
                completed += sample.iterations;
                std::ops::ControlFlow::Continue(())
            },
        ));
        let Some(StepError::NotConverged { t, correction }) = failure else {
            panic!("expected Newton to fail, got {failure:?}")
        };
        assert!(correction.is_finite() && correction >= NEWTON_TOLERANCE, "{correction}");
        assert_eq!((t / grid.dt).round() as usize, stats.steps + 1, "the failing step follows the last completed one");
        assert_eq!(stats.newton_iterations - completed, NEWTON_MAX_ITERATIONS, "{stats:?}");
    }

    /// Galilean invariance: a hub gliding at a constant velocity changes nothing in its own frame.
    /// The same damped spin-up of a cantilever, with the hub at rest and with it gliding at
    /// (3, -2) m/s (a table of positions linear in t, whose spline is exactly linear), gives the
    /// same displacements in the hub frame: the structure starts with the hub's velocity, the
    /// clamped root moves with it, and the mass-proportional damping acts on the velocity
    /// relative to the hub frame, not on the inertial one.
    #[test]
    fn a_hub_gliding_at_a_constant_velocity_changes_nothing_in_its_frame() {
        use std::sync::Arc;

        use crate::model::motion::{HubTranslation, Spin};
        use crate::model::spline::CubicSpline;
        use crate::model::structure::Beam;
        use crate::model::structure::Material;
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 5, material: Material::PAPER }]);
        let model = NonlinearModel::new(&s).with_damping(Some(Rayleigh { alpha: 0.2, beta: 1e-3 }));
        let times: Vec<f64> = (0..=8).map(|k| 0.5 * k as f64).collect();
        let line = |speed: f64| CubicSpline::new(times.clone(), times.iter().map(|t| speed * t).collect());
        let glide = HubTranslation::Table(Arc::new([line(3.0), line(-2.0)]));
        let grid = TimeGrid { dt: 1e-3, steps: 3000, sample_every: 50 };
        let [still, gliding] = [None, Some(glide)].map(|translation| {
            let motion = HubMotion::new(Spin::SpinUp { omega_s: 2.0, t_s: 1.0 }, translation);
            let mut shapes = Vec::new();
            let (_, failure) = split(integrate(
                &model,
                &motion,
                grid,
                TimeScheme::AVERAGE_ACCELERATION,
                &vec![0.0; model.dofs()],
                |sample| {
                    shapes.extend(
                        model
                            .node_displacements(sample.q, &HubInstant::prescribed(&motion, sample.t))
                            .into_iter()
                            .flatten(),
                    );
                    std::ops::ControlFlow::Continue(())
                },
            ));
            assert!(failure.is_none(), "{failure:?}");
            shapes
        });
        let peak = still.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let difference = still.iter().zip(&gliding).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        // Measured: 9.4e-12 m of a 4.19 m peak; allowed, what Newton's tolerance leaves (1e-11 of
        // the structure's 10 m).
        assert!(
            peak > 4.0 && difference < NEWTON_TOLERANCE * s.length_scale(),
            "the glide moved the hub-frame displacements by {difference} m of {peak} m"
        );
    }
}
