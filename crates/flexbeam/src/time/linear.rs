//! Implicit time integration of `M q'' + C(t) q' + K(t) q = f(t)`.
//!
//! Newmark's average-acceleration scheme (beta = 1/4, gamma = 1/2): second-order accurate,
//! unconditionally stable and free of numerical damping for linear systems, so the stiff axial
//! modes of the full model need no small step. Each step is taken in displacement form: with the
//! predictors `q* = q + dt v + (1/2 - beta) dt^2 a` and `v* = v + (1 - gamma) dt a`,
//!
//! `S(t) q_{n+1} = beta dt^2 f + M q* + C (gamma dt q* - beta dt^2 v*)`,
//! `S(t) = M + gamma dt C(t) + beta dt^2 K(t)`,
//!
//! then `a = (q_{n+1} - q*) / (beta dt^2)` and `v = v* + gamma dt a`. This is the same scheme as
//! solving for the acceleration, but its right-hand side needs only the constant M and G
//! (`C = 2 omega G`), never K(t). Its round-off, `eps |S| |q|` per step read as an acceleration,
//! grows with the stiffest element; on meshes where it would show ([`ROUND_OFF_LIMIT`]) the step
//! is taken in increments, `S a_{n+1} = f - C v* - K(t) q*`, with `K q*` from each element's
//! deformation ([`crate::fe::assembly::ElasticForces`]). The matrices change with the hub motion through scalars only
//! (`K(t) = K + sum_j c_j K_Gj + omega' G - omega^2 M`); the motion is prescribed, so S(t) is
//! evaluated and factored for several coming steps at once (see [`crate::solve::blocklu`]), and once
//! the motion is steady the factorisation is kept. Nothing is allocated inside the time loop.

use std::ops::ControlFlow;

use crate::fe::assembly::{ElasticForces, LinearSystem};
use crate::model::motion::{HubMotion, LoadTerm, MotionState, PerTerm};
use crate::solve::blocklu::{BlockNewmark, Changed, LANES, MAX_TERMS};
use crate::solve::linalg::{BandLu, BandMatrix, LuOperand, Product, Singular};
use crate::solve::solver::{band_lu_fits, LinearSolver, TreeLu};
use crate::solve::sparse::SparseLu;
use crate::time::scheme::{
    newmark_predictors, Integration, IntegrationStats, LocalErrors, Sample, StepError, Stepper, Stopped, TimeGrid,
    TimeScheme,
};

/// Integrates from rest (q = q' = 0 at t = 0), calling `observe` at every sample; the observer
/// may stop the run by returning `ControlFlow::Break`.
pub fn integrate<F>(
    system: &LinearSystem,
    motion: &HubMotion,
    grid: TimeGrid,
    scheme: TimeScheme,
    observe: F,
) -> Integration
where
    F: FnMut(&Sample) -> ControlFlow<()>,
{
    integrate_from(system, motion, grid, scheme, &vec![0.0; system.order()], observe)
}

/// Integrates from the displacement `q0` at rest (q' = 0 at t = 0), as [`integrate`].
///
/// # Panics
/// If `scheme` is not of Newmark's family ([`TimeScheme::is_newmark`]).
pub fn integrate_from<F>(
    system: &LinearSystem,
    motion: &HubMotion,
    grid: TimeGrid,
    scheme: TimeScheme,
    q0: &[f64],
    mut observe: F,
) -> Integration
where
    F: FnMut(&Sample) -> ControlFlow<()>,
{
    assert!(scheme.is_newmark(), "the linear stepper takes equilibrium at the end of the step");
    let dt = grid.dt;
    let mut stats = IntegrationStats::default();
    // The displacement form's error is `eps |S| |q|` per step, which the update reads as an
    // acceleration; where the stiffest element makes that visible, the step is taken in
    // increments instead, from the deformation's elastic forces (see [`ROUND_OFF_LIMIT`]).
    let beta_dt2 = scheme.beta * dt * dt;
    let increments = system.elastic.as_ref().filter(|_| round_off(system, beta_dt2) > ROUND_OFF_LIMIT);
    let mut s = Newmark::new(scheme, dt, q0, increments.is_some());
    s.initial_acceleration(system, &motion.state(0.0)).map_err(|e| singular_at(stats, 0.0, e))?;
    let errors = &s.errors.sums;
    if observe(&Sample { step: 0, t: 0.0, q: &s.q, v: &s.v, a: &s.a, iterations: 0, local_errors: errors, hub: None })
        .is_break()
    {
        return Ok(stats);
    }
    let mut kernel = Kernel::new(system, motion.active_loads(), beta_dt2, scheme.gamma * dt);
    let mut batch = Batch::EMPTY;
    for step in 1..=grid.steps {
        let t = step as f64 * dt;
        let state = batch.state_at(step).unwrap_or_else(|| motion.state(t));
        let lane = match batch.lane_of(&state) {
            Some(lane) => lane,
            None => {
                batch.fill(motion, dt, step, grid.steps);
                kernel.update(&batch.states).map_err(|e| singular_at(stats, t, e))?;
                stats.factorisations += batch.distinct();
                0
            }
        };
        match increments {
            Some(elastic) => s.step_in_increments(system, elastic, &mut kernel, lane, &state),
            None => s.step_in_displacements(system, &mut kernel, lane, &state),
        }
        .map_err(|e| singular_at(stats, t, e))?;
        stats.steps = step;
        let errors = &s.errors.sums;
        let sample = || Sample { step, t, q: &s.q, v: &s.v, a: &s.a, iterations: 0, local_errors: errors, hub: None };
        if step % grid.sample_every == 0 && observe(&sample()).is_break() {
            break;
        }
    }
    Ok(stats)
}

/// Newmark's state `(q, v, a)` and the step's work vectors.
struct Newmark {
    beta: f64,
    gamma: f64,
    dt: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// `gamma dt q* - beta dt^2 v*` (the displacement form).
    w: Vec<f64>,
    rhs: Vec<f64>,
    /// The increment form's zero `q*`, `w` for the kernel (empty in the displacement form).
    zeros: Vec<f64>,
    errors: LocalErrors,
}

impl Newmark {
    fn new(scheme: TimeScheme, dt: f64, q0: &[f64], increments: bool) -> Self {
        let n = q0.len();
        Self {
            beta: scheme.beta,
            gamma: scheme.gamma,
            dt,
            q: q0.to_vec(),
            v: vec![0.0; n],
            a: vec![0.0; n],
            w: vec![0.0; n],
            rhs: vec![0.0; n],
            zeros: vec![0.0; if increments { n } else { 0 }],
            errors: LocalErrors::new(scheme, dt, n),
        }
    }

    /// `M a0 = f(0) - K(0) q0` (v0 = 0).
    fn initial_acceleration(&mut self, system: &LinearSystem, state0: &MotionState) -> Result<(), Singular> {
        system.load(&state0.c, &mut self.a);
        if self.q.iter().any(|x| *x != 0.0) {
            let mut k0 = system.stiffness.clone();
            system.effective_stiffness(&state0.c, &mut k0);
            k0.axpy(state0.c[LoadTerm::SpinAcceleration], &system.gyroscopic);
            k0.mul_add(-1.0, &self.q, &mut self.a);
        }
        if self.a.iter().any(|x| *x != 0.0) {
            let mut m_lu = TreeLu::new(&system.mass);
            m_lu.factor(&system.mass)?;
            m_lu.solve_in_place(&mut self.a);
        }
        Ok(())
    }

    /// Newmark's predictors ([`newmark_predictors`]) in place of q and q'.
    fn predict(&mut self) {
        let (dt, beta, gamma) = (self.dt, self.beta, self.gamma);
        for ((q, v), a) in self.q.iter_mut().zip(&mut self.v).zip(&self.a) {
            (*q, *v) = newmark_predictors(beta, gamma, dt, (*q, *v, *a));
        }
    }

    /// `S a_{n+1} = f - C v* - K(t) q*` with `K q*` from the deformation; then
    /// `q = q* + beta dt^2 a`, `v = v* + gamma dt a`.
    fn step_in_increments(
        &mut self,
        system: &LinearSystem,
        elastic: &ElasticForces,
        kernel: &mut Kernel,
        lane: usize,
        state: &MotionState,
    ) -> Result<(), Singular> {
        self.predict();
        system.load(&state.c, &mut self.rhs);
        residual(system, elastic, state, &self.q, &self.v, &mut self.rhs);
        kernel.solve(lane, &self.zeros, &self.zeros, &mut self.rhs)?;
        self.errors.add(&self.a, &self.rhs);
        self.a.copy_from_slice(&self.rhs);
        let (beta_dt2, gamma_dt) = (self.beta * self.dt * self.dt, self.gamma * self.dt);
        for ((q, v), a) in self.q.iter_mut().zip(&mut self.v).zip(&self.a) {
            *q += beta_dt2 * a;
            *v += gamma_dt * a;
        }
        Ok(())
    }

    /// `S q_{n+1} = beta dt^2 f + M q* + C w`, `w = gamma dt q* - beta dt^2 v*`; then
    /// `a = (q_{n+1} - q*) / (beta dt^2)`, `v = v* + gamma dt a`.
    fn step_in_displacements(
        &mut self,
        system: &LinearSystem,
        kernel: &mut Kernel,
        lane: usize,
        state: &MotionState,
    ) -> Result<(), Singular> {
        self.predict();
        let (beta_dt2, gamma_dt) = (self.beta * self.dt * self.dt, self.gamma * self.dt);
        for ((w, q), v) in self.w.iter_mut().zip(&self.q).zip(&self.v) {
            *w = gamma_dt * q - beta_dt2 * v;
        }
        system.load(&state.c.map(|c| beta_dt2 * c), &mut self.rhs);
        kernel.solve(lane, &self.q, &self.w, &mut self.rhs)?;
        let c = self.errors.per_change;
        let state = self.a.iter_mut().zip(&mut self.v).zip(&mut self.q);
        for ((((a, v), q), x), e) in state.zip(&self.rhs).zip(&mut self.errors.sums) {
            let next = (x - *q) / beta_dt2;
            *e += c * (next - *a).abs();
            *a = next;
            *v += gamma_dt * *a;
            *q = *x;
        }
        Ok(())
    }
}

/// The integration stopped at `t` by a singular factorisation.
fn singular_at(stats: IntegrationStats, t: f64, e: Singular) -> Stopped {
    Stopped { stats, error: StepError::Singular { t, column: Some(e.column) } }
}

impl Stepper for LinearSystem {
    fn dofs(&self) -> usize {
        self.order()
    }

    /// Newmark's scheme, [`integrate_from`].
    fn integrate(
        &self,
        motion: &HubMotion,
        grid: TimeGrid,
        scheme: TimeScheme,
        q0: &[f64],
        observe: &mut dyn FnMut(&Sample) -> ControlFlow<()>,
    ) -> Integration {
        integrate_from(self, motion, grid, scheme, q0, observe)
    }
}

/// The relative round-off of a displacement-form step above which the step is taken in
/// increments: `eps beta dt^2 lambda_max`, the stiffest mode's share of `S = M + beta dt^2 K`,
/// which the round-off of `S q` brings into the low modes at every step. On the 10 m beam at
/// dt 1e-3 (its first 10 s) it is 8.7e-14 at 20 elements, 8.7e-10 at 200, 3.4e-8 at 500 and
/// 8.7e-6 at 2000, where the displacement form is 3.5e-7, 1e-5 and 6e-3 of the peak off the
/// converged answer, and the increment form 3.1e-7 at each (the step's own error).
pub const ROUND_OFF_LIMIT: f64 = 1e-10;

/// `eps beta dt^2 lambda_max(K, M)`, with `lambda_max` bounded by the largest element's
/// (Irons' element eigenvalue bound: the assembled pencil's largest eigenvalue is at most the
/// largest of its elements').
pub(super) fn round_off(system: &LinearSystem, beta_dt2: f64) -> f64 {
    let Some(elastic) = &system.elastic else { return 0.0 };
    f64::EPSILON * beta_dt2 * elastic.largest_eigenvalue()
}

/// `rhs -= C(t) v + K(t) q`, `C = C_d + 2 omega G`, `K(t) = K + sum_j c_j K_Gj + omega' G -
/// omega^2 M_t`, with `K q` from the elements' deformation.
pub(crate) fn residual(
    system: &LinearSystem,
    stiffness: &dyn Product,
    state: &MotionState,
    q: &[f64],
    v: &[f64],
    rhs: &mut [f64],
) {
    stiffness.mul_add(-1.0, q, rhs);
    if let Some(kg) = &system.geometric {
        for (c, k) in state.c.iter().zip(kg.iter()) {
            if *c != 0.0 {
                k.mul_add(-c, q, rhs);
            }
        }
    }
    system.centrifugal_mass().mul_add(state.c[LoadTerm::SpinSquared], q, rhs);
    system.gyroscopic.mul_add(-state.c[LoadTerm::SpinAcceleration], q, rhs);
    system.gyroscopic.mul_add(-2.0 * state.omega, v, rhs);
    if let Some(d) = &system.damping {
        d.mul_add(-1.0, v, rhs);
    }
}

/// The motion states of [`LANES`] consecutive steps from `first`, which the kernel factors in one
/// pass before they are needed (the motion is prescribed); past the last step of the run the
/// last state is repeated.
struct Batch {
    first: usize,
    states: [MotionState; LANES],
}

impl Batch {
    /// A batch that covers no step and holds no state (NaN equals nothing).
    const EMPTY: Batch =
        Batch { first: usize::MAX, states: [MotionState { omega: f64::NAN, c: PerTerm([f64::NAN; 4]) }; LANES] };

    /// The states of the steps from `first` on (filled in place: the batch is moved nowhere).
    fn fill(&mut self, motion: &HubMotion, dt: f64, first: usize, last: usize) {
        self.first = first;
        for (l, state) in self.states.iter_mut().enumerate() {
            *state = motion.state((first + l).min(last) as f64 * dt);
        }
    }

    /// The state at `step`, if the batch covers it.
    fn state_at(&self, step: usize) -> Option<MotionState> {
        self.states.get(step.checked_sub(self.first)?).copied()
    }

    /// The first lane factored for `state`.
    fn lane_of(&self, state: &MotionState) -> Option<usize> {
        self.states.iter().position(|s| s == state)
    }

    /// How many different states the batch holds: the factorisations it stands for.
    fn distinct(&self) -> usize {
        (0..LANES).filter(|&l| self.lane_of(&self.states[l]) == Some(l)).count()
    }
}

/// A batch's states before its first factorisation.
const UNFACTORED: MotionState = MotionState { omega: 0.0, c: PerTerm([0.0; 4]) };

/// The time loop's linear algebra: the motion-dependent Newmark matrix
/// `S(t) = M + gamma dt C(t) + beta dt^2 K(t)`, M and G in the layout of the fastest kernel that
/// fits, with the factorisations of S for a [`Batch`] of motion states. Every structure's
/// matrices couple 3 x 3 node blocks as a tree (so do reduced models of up to 6 coordinates,
/// padded to whole nodes): those get the block kernel; anything else, or a block factorisation
/// that meets a nearly singular pivot block, gets an LU with partial pivoting ([`StepLu`]).
// One kernel per integration: the size of its variants does not matter.
#[allow(clippy::large_enum_variant)]
pub(super) enum Kernel {
    Block {
        kernel: Box<BlockNewmark>,
        /// The scalars of the kernel's terms of S(t), in its order.
        scalars: Vec<Scalar>,
        /// Built on first need.
        fallback: Option<Box<Kernel>>,
        parts: BandParts,
        /// The motion states of the batch factored last.
        batch: [MotionState; LANES],
    },
    /// Factors one state at a time: the batch's lane that is solved with.
    Pivoting { parts: BandParts, lu: StepLu, batch: [MotionState; LANES], factored: Option<usize> },
}

/// The pivoting LU of S(t), as [`band_lu_fits`] chooses: the band LU, which forms S from its
/// own layout of the terms (`operands`), or faer's sparse LU of S formed in `s`.
pub(super) enum StepLu {
    Band { operands: Affine<LuOperand>, lu: BandLu },
    Sparse { s: BandMatrix, lu: Box<SparseLu> },
}

impl StepLu {
    fn new(effective: &Affine) -> StepLu {
        if band_lu_fits(&effective.constant) {
            let lu = BandLu::new(&effective.constant);
            StepLu::Band { operands: effective.map(|a| lu.operand(a)), lu }
        } else {
            // The pattern of every term: their sum with unit scalars.
            let mut s = effective.constant.clone();
            effective.terms.iter().for_each(|(_, m)| s.axpy(1.0, m));
            StepLu::Sparse { lu: Box::new(SparseLu::new(&s)), s }
        }
    }

    /// Factors S at `state`.
    fn factor(&mut self, effective: &Affine, state: &MotionState) -> Result<(), Singular> {
        match self {
            StepLu::Band { operands, lu } => {
                lu.factor_combination(&operands.constant, operands.terms.iter().map(|(x, m)| (x.of(state), m)))
            }
            StepLu::Sparse { s, lu } => {
                s.assign_scaled(1.0, &effective.constant);
                effective.terms.iter().for_each(|(x, m)| s.axpy(x.of(state), m));
                lu.factor(s)
            }
        }
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        match self {
            StepLu::Band { lu, .. } => lu.solve_in_place(b),
            StepLu::Sparse { lu, .. } => lu.solve_in_place(b),
        }
    }
}

/// What the kernels are built from.
pub(super) struct BandParts {
    effective: Affine,
    mass: BandMatrix,
    gyroscopic: BandMatrix,
    damping: Option<BandMatrix>,
}

impl Kernel {
    pub(super) fn new(system: &LinearSystem, active: PerTerm<bool>, beta_dt2: f64, gamma_dt: f64) -> Kernel {
        let parts = BandParts {
            effective: Affine::effective(system, active, beta_dt2, gamma_dt),
            mass: system.mass.clone(),
            gyroscopic: system.gyroscopic.clone(),
            damping: system.damping.clone(),
        };
        let terms: Vec<&BandMatrix> = parts.effective.terms.iter().map(|(_, s)| s).collect();
        match BlockNewmark::new(
            &parts.mass,
            &parts.gyroscopic,
            parts.damping.as_ref(),
            &parts.effective.constant,
            &terms,
        ) {
            Some(kernel) => Kernel::Block {
                kernel: Box::new(kernel),
                scalars: parts.effective.terms.iter().map(|(x, _)| *x).collect(),
                fallback: None,
                parts,
                batch: [UNFACTORED; LANES],
            },
            None => Kernel::pivoting(parts),
        }
    }

    fn pivoting(parts: BandParts) -> Kernel {
        Kernel::Pivoting { lu: StepLu::new(&parts.effective), parts, batch: [UNFACTORED; LANES], factored: None }
    }

    /// Sets the motion states of a batch: S(t) is evaluated and factored for each (by the
    /// pivoting kernel when a lane is first solved with).
    pub(super) fn update(&mut self, states: &[MotionState; LANES]) -> Result<(), Singular> {
        match self {
            Kernel::Block { fallback: Some(pivoting), .. } => pivoting.update(states),
            Kernel::Block { kernel, scalars, fallback, parts, batch } => {
                *batch = *states;
                let mut y = [[0.0; LANES]; 5];
                for (y, scalar) in y.iter_mut().zip(scalars.iter()) {
                    *y = states.map(|s| scalar.of(&s));
                }
                if kernel.factor(&y[..scalars.len()], states.map(|s| 2.0 * s.omega)).is_ok() {
                    return Ok(());
                }
                let parts = BandParts {
                    effective: parts.effective.map(|m| m.clone()),
                    mass: parts.mass.clone(),
                    gyroscopic: parts.gyroscopic.clone(),
                    damping: parts.damping.clone(),
                };
                let mut pivoting = Kernel::pivoting(parts);
                pivoting.update(states)?;
                *fallback = Some(Box::new(pivoting));
                Ok(())
            }
            Kernel::Pivoting { batch, factored, .. } => {
                *batch = *states;
                *factored = None;
                Ok(())
            }
        }
    }

    /// `rhs <- S(t)^-1 (rhs + M q + C(t) w)`, `C = C_d + 2 omega G`, at the state in `lane` of
    /// the batch last set.
    pub(super) fn solve(&mut self, lane: usize, q: &[f64], w: &[f64], rhs: &mut [f64]) -> Result<(), Singular> {
        self.solve_changed(lane, q, w, None, rhs)
    }

    /// [`solve`](Self::solve) with `change`'s products in the right-hand side too: `rhs + M q +
    /// C(t) w - beta dt^2 ((K(to) - K(from)) z + (C(to) - C(from)) u)`, the matrices of the
    /// state `to` against those of the state `from` the lane was factored at, `(K - K(from)) z`
    /// from the kernel's own terms of S(t).
    pub(super) fn solve_changed(
        &mut self,
        lane: usize,
        q: &[f64],
        w: &[f64],
        change: Option<&Change>,
        rhs: &mut [f64],
    ) -> Result<(), Singular> {
        match self {
            Kernel::Block { fallback: Some(pivoting), .. } => pivoting.solve_changed(lane, q, w, change, rhs),
            Kernel::Block { kernel, scalars, batch, .. } => {
                match change {
                    None => kernel.solve(lane, q, w, rhs),
                    Some(change) => {
                        let from = &batch[lane];
                        let mut terms = [0.0; MAX_TERMS];
                        for (d, scalar) in terms.iter_mut().zip(scalars.iter()) {
                            *d = change.stiffness_term(*scalar, from);
                        }
                        let changed = Changed {
                            terms: &terms[..scalars.len()],
                            z: change.z,
                            gyroscopic: change.gyroscopic(from),
                            u: change.u,
                        };
                        kernel.solve_changed(lane, q, w, &changed, rhs)
                    }
                }
                Ok(())
            }
            Kernel::Pivoting { parts, lu, batch, factored } => {
                let state = &batch[lane];
                if *factored != Some(lane) {
                    lu.factor(&parts.effective, state)?;
                    *factored = Some(lane);
                }
                parts.mass.mul_add(1.0, q, rhs);
                parts.gyroscopic.mul_add(2.0 * state.omega, w, rhs);
                if let Some(c) = &parts.damping {
                    c.mul_add(1.0, w, rhs);
                }
                if let Some(change) = change {
                    for (scalar, term) in &parts.effective.terms {
                        let d = change.stiffness_term(*scalar, state);
                        if d != 0.0 {
                            term.mul_add(d, change.z, rhs);
                        }
                    }
                    let e = change.gyroscopic(state);
                    if e != 0.0 {
                        parts.gyroscopic.mul_add(e, change.u, rhs);
                    }
                }
                lu.solve_in_place(rhs);
                Ok(())
            }
        }
    }
}

/// A motion state other than the one S(t) was factored at, for [`Kernel::solve_changed`]: the
/// change of K(t) multiplies `z`, that of C(t) `u`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Change<'a> {
    pub to: MotionState,
    pub z: &'a [f64],
    pub u: &'a [f64],
    pub beta_dt2: f64,
}

impl Change<'_> {
    /// The coefficient `d_k` of a term `S_k` of S(t) in `-beta dt^2 (K(to) - K(from)) z = sum_k
    /// d_k S_k z`: `-(c_j(to) - c_j(from))` for a load term's `beta dt^2 K_j`, 0 for the spin's
    /// `2 gamma dt G` (its change is C's, on u).
    fn stiffness_term(&self, scalar: Scalar, from: &MotionState) -> f64 {
        match scalar {
            Scalar::Omega => 0.0,
            Scalar::Load(_) => -(scalar.of(&self.to) - scalar.of(from)),
        }
    }

    /// `-beta dt^2 (C(to) - C(from)) = -2 beta dt^2 (omega(to) - omega(from)) G`: G's coefficient.
    fn gyroscopic(&self, from: &MotionState) -> f64 {
        -2.0 * self.beta_dt2 * (self.to.omega - from.omega)
    }
}

/// The scalars through which the matrices depend on the motion: omega (the Coriolis term) and
/// the load coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Scalar {
    Omega,
    Load(LoadTerm),
}

impl Scalar {
    pub(super) fn of(self, state: &MotionState) -> f64 {
        match self {
            Scalar::Omega => state.omega,
            Scalar::Load(j) => state.c[j],
        }
    }
}

/// A matrix that varies with the motion through a few scalars, `A(t) = A_0 + sum_k x_k(t) A_k`,
/// with the `A_k` combined once and only for the scalars the motion makes non-zero, so each
/// evaluation is as few passes over band storage as the scene needs.
pub(super) struct Affine<T = BandMatrix> {
    constant: T,
    pub(super) terms: Vec<(Scalar, T)>,
}

impl<T> Affine<T> {
    /// The same combination with every matrix converted.
    fn map<U>(&self, f: impl Fn(&T) -> U) -> Affine<U> {
        Affine { constant: f(&self.constant), terms: self.terms.iter().map(|(x, a)| (*x, f(a))).collect() }
    }
}

impl Affine {
    /// `S(t) = M + gamma dt C(t) + beta dt^2 K(t)`, `C = C_d + 2 omega G`: the Newmark matrix.
    fn effective(system: &LinearSystem, active: PerTerm<bool>, beta_dt2: f64, gamma_dt: f64) -> Affine {
        let mut constant = system.mass.clone();
        constant.axpy(beta_dt2, &system.stiffness);
        if let Some(c) = &system.damping {
            constant.axpy(gamma_dt, c);
        }
        let mut s = Self::from_stiffness(system, active, beta_dt2, constant);
        if active[LoadTerm::SpinSquared] {
            let mut g = system.gyroscopic.clone();
            g.assign_scaled(2.0 * gamma_dt, &system.gyroscopic);
            s.terms.push((Scalar::Omega, g));
        }
        s
    }

    /// `constant + scale (K(t) - K)`.
    pub(super) fn from_stiffness(
        system: &LinearSystem,
        active: PerTerm<bool>,
        scale: f64,
        constant: BandMatrix,
    ) -> Affine {
        let kg = system.geometric.as_ref();
        let combine = |parts: &[(f64, Option<&BandMatrix>)]| {
            let mut out = BandMatrix::zeros(system.order(), system.mass.bandwidths().0, system.mass.bandwidths().1);
            for (alpha, m) in parts {
                if let Some(m) = m {
                    out.axpy(scale * alpha, m);
                }
            }
            out
        };
        // K(t) - K = sum_j c_j K_Gj + omega' G - omega^2 M_t, each term once.
        let mut terms = Vec::new();
        for j in [LoadTerm::SpinSquared, LoadTerm::SpinAcceleration, LoadTerm::HubX, LoadTerm::HubY]
            .into_iter()
            .filter(|&j| active[j])
        {
            let own = match j {
                LoadTerm::SpinSquared => Some((-1.0, system.centrifugal_mass())),
                LoadTerm::SpinAcceleration => Some((1.0, &system.gyroscopic)),
                LoadTerm::HubX | LoadTerm::HubY => None,
            };
            if kg.is_some() || own.is_some() {
                let parts = [(1.0, kg.map(|k| &k[j])), (own.map_or(0.0, |o| o.0), own.map(|o| o.1))];
                terms.push((Scalar::Load(j), combine(&parts)));
            }
        }
        Affine { constant, terms }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::motion::Spin;

    /// One coordinate of mass `mass`: `mass q'' + mass (w^2 + 1) q = f0` with the load and the
    /// softening `- omega^2 M` of a constant spin omega = 1 (c_4 = omega^2 = 1).
    fn oscillator(w: f64, mass: f64, f0: f64) -> (LinearSystem, HubMotion) {
        let m = BandMatrix::from_dense(&nalgebra::DMatrix::from_element(1, 1, mass));
        let k = BandMatrix::from_dense(&nalgebra::DMatrix::from_element(1, 1, mass * (w * w + 1.0)));
        let system = LinearSystem {
            mass: m,
            centrifugal: None,
            gyroscopic: BandMatrix::zeros(1, 0, 0),
            stiffness: k,
            geometric: None,
            loads: PerTerm([vec![0.0], vec![0.0], vec![0.0], vec![f0]]),
            damping: None,
            elastic: None,
        };
        (system, HubMotion::new(Spin::Constant { omega_s: 1.0 }, None))
    }

    /// One coordinate: mass q'' + mass w^2 q = f0 from rest, step load via the omega^2 term of a
    /// constant spin (c_4 = omega^2 = 1): q(t) = f0 / (mass w^2) (1 - cos w t). Newmark's average
    /// acceleration has a period error of (w dt)^2 / 12, so the phase error after time t is about
    /// w^3 dt^2 t / 12. (A mass other than 1 checks that the start solves M a0 = f(0).)
    #[test]
    fn single_oscillator_matches_closed_form_to_second_order() {
        let (w, mass, f0) = (2.0_f64, 2.5, 3.0);
        let (system, motion) = oscillator(w, mass, f0);
        let mut errors = vec![];
        for dt in [0.01, 0.005] {
            let grid = TimeGrid { dt, steps: (5.0 / dt) as usize, sample_every: 1 };
            let mut worst = 0.0_f64;
            integrate(&system, &motion, grid, TimeScheme::AVERAGE_ACCELERATION, |s| {
                let exact = f0 / (mass * w * w) * (1.0 - (w * s.t).cos());
                worst = worst.max((s.q[0] - exact).abs());
                ControlFlow::Continue(())
            })
            .unwrap();
            errors.push(worst);
        }
        let bound = f0 / (mass * w * w) * w.powi(3) * 0.01_f64.powi(2) * 5.0 / 12.0;
        assert!(errors[0] < 1.2 * bound, "error {} above the phase-error bound {bound}", errors[0]);
        let ratio = errors[0] / errors[1];
        assert!((ratio - 4.0).abs() < 0.1, "halving dt changed the error by {ratio}, not 4");
    }

    /// The steps' local errors summed on the oscillator above: `dt^2 / 12 sum |a_{n+1} - a_n|`
    /// tends to `dt^2 / 12 int |q'''| dt = dt^2 / 12 A w^2 int_0^{wT} |sin u| du` (A = f0 / (mass
    /// w^2)); the error they estimate is the phase error's, `A |sin w t| w t (w dt)^2 / 12`, at
    /// most `A w T (w dt)^2 / 12`, larger by `w T / int_0^{wT} |sin u| du` (pi / 2 over whole
    /// half-periods).
    #[test]
    fn the_summed_local_errors_are_the_oscillator_s_phase_error() {
        let (w, mass, f0, dt, t_end) = (2.0_f64, 2.5, 3.0, 0.01, 5.0);
        let (system, motion) = oscillator(w, mass, f0);
        let grid = TimeGrid { dt, steps: (t_end / dt) as usize, sample_every: 1 };
        let amplitude = f0 / (mass * w * w);
        let (mut last, mut worst, mut phase) = (0.0, 0.0_f64, 0.0_f64);
        integrate(&system, &motion, grid, TimeScheme::AVERAGE_ACCELERATION, |s| {
            let exact = amplitude * (1.0 - (w * s.t).cos());
            worst = worst.max((s.q[0] - exact).abs());
            phase = phase.max(amplitude * (w * s.t).sin().abs() * w * s.t * (w * dt).powi(2) / 12.0);
            last = s.local_errors[0];
            ControlFlow::Continue(())
        })
        .unwrap();
        // int_0^{wT} |sin u| du: whole half-periods (2 each) and the rest (wT = 10: three and a bit).
        let half_periods = (w * t_end / std::f64::consts::PI).floor();
        let integral = 2.0 * half_periods + 1.0 - (w * t_end - half_periods * std::f64::consts::PI).cos();
        let expected = dt * dt / 12.0 * amplitude * w * w * integral;
        assert!((last / expected - 1.0).abs() < 0.01, "summed {last:e}, closed form {expected:e}");
        assert!((worst / phase - 1.0).abs() < 0.01, "error {worst:e}, phase error {phase:e}");
        assert!(last < worst && last > 0.6 * worst, "estimate {last:e}, error {worst:e}");
    }

    /// A system whose Newmark matrix has a singular first node block (but is itself regular):
    /// the block kernel must hand over to the LU with pivoting and still solve exactly.
    #[test]
    fn a_singular_pivot_block_falls_back_to_the_pivoting_lu() {
        use nalgebra::{DMatrix, DVector};
        let n = 6;
        // S = M + beta dt^2 K with node blocks [[D, I], [I, 0]]: no pivot in block 1, the first
        // one eliminated.
        let mass = DMatrix::from_fn(n, n, |i, j| if i == j + 3 || j == i + 3 || (i < 3 && i == j) { 1.0 } else { 0.0 });
        let stiffness = DMatrix::from_fn(n, n, |i, j| if i < 3 && i == j { 2.0 } else { 0.0 });
        let gyroscopic = DMatrix::from_fn(n, n, |i, j| {
            if j == i + 3 {
                0.5
            } else if i == j + 3 {
                -0.5
            } else {
                0.0
            }
        });
        let system = LinearSystem {
            mass: BandMatrix::from_dense(&mass),
            centrifugal: None,
            gyroscopic: BandMatrix::from_dense(&gyroscopic),
            stiffness: BandMatrix::from_dense(&stiffness),
            geometric: None,
            loads: PerTerm::from_fn(|_| vec![0.0; n]),
            damping: None,
            elastic: None,
        };
        let (beta_dt2, gamma_dt) = (0.25, 0.5);
        let mut kernel = Kernel::new(&system, PerTerm([false, false, false, true]), beta_dt2, gamma_dt);
        assert!(matches!(kernel, Kernel::Block { .. }));
        let state = MotionState { omega: 1.5, c: PerTerm([0.0, 0.0, 0.0, 2.25]) };
        kernel.update(&[state; LANES]).unwrap();
        assert!(matches!(kernel, Kernel::Block { fallback: Some(_), .. }));
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        let w: Vec<f64> = (0..n).map(|i| 1.0 - 0.2 * i as f64).collect();
        let f: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        // K(t) = K - omega^2 M (no geometric stiffness), C = 2 omega G.
        let k_t = &stiffness - &mass * state.c[LoadTerm::SpinSquared];
        let c = &gyroscopic * (2.0 * state.omega);
        let s = &mass + &c * gamma_dt + &k_t * beta_dt2;
        let rhs =
            DVector::from_vec(f.clone()) + &mass * DVector::from_vec(q.clone()) + &c * DVector::from_vec(w.clone());
        let expected = s.lu().solve(&rhs).expect("regular");
        for _ in 0..2 {
            let mut got = f.clone();
            kernel.solve(0, &q, &w, &mut got).unwrap();
            for (g, e) in got.iter().zip(expected.iter()) {
                assert!((g - e).abs() < 1e-12 * e.abs().max(1.0), "{g} vs {e}");
            }
        }
    }

    /// The right-angle chain, stiffened, with hub translation too: every motion term present.
    fn right_angle_system() -> LinearSystem {
        use crate::model::structure::Material;
        use crate::model::structure::{Beam, Structure};
        let s = Structure::chain(&[
            Beam { length: 10.0, angle: 0.0, elements: 4, material: Material::PAPER },
            Beam { length: 1.0, angle: -std::f64::consts::FRAC_PI_2, elements: 2, material: Material::PAPER },
        ]);
        crate::fe::stiffening::with_stiffening(&s, crate::fe::assembly::assemble(&s)).unwrap()
    }

    /// A T: a 10 m arm of 4 elements with two 3 m branches of 12 at +-90 deg, stiffened. The
    /// second branch's first node couples to the joint across the first branch: a half-bandwidth
    /// of 41, past the band LU's (`BAND_LU_WIDEST`), so the pivoting kernel is faer's sparse LU.
    fn wide_tree_system() -> LinearSystem {
        use crate::model::structure::Material;
        use crate::model::structure::{Beam, Layout, Mount, Structure};
        let beam = |length: f64, angle_deg: f64, elements: usize| Beam {
            length,
            angle: angle_deg.to_radians(),
            elements,
            material: Material::PAPER,
        };
        let layout = Layout {
            beams: vec![beam(10.0, 0.0, 4), beam(3.0, 90.0, 12), beam(3.0, -90.0, 12)],
            mounts: vec![Mount::Hub { root: [0.0, 0.0] }, Mount::Beam(0), Mount::Beam(0)],
            names: vec!["arm".into(), "left".into(), "right".into()],
            masses: vec![],
        };
        let s = Structure::new(&layout);
        crate::fe::stiffening::with_stiffening(&s, crate::fe::assembly::assemble(&s)).unwrap()
    }

    /// Each lane of a batch of four different motion states, solved by the block kernel, against
    /// the pivoting kernel (the band LU on a chain, faer's sparse LU on the wide tree) for the
    /// same state.
    #[test]
    fn every_lane_of_the_block_kernel_agrees_with_the_pivoting_lu() {
        use crate::model::motion::HubTranslation;
        for (system, sparse) in [(right_angle_system(), false), (wide_tree_system(), true)] {
            let n = system.order();
            let motion = HubMotion::new(
                Spin::SpinUp { omega_s: 6.0, t_s: 15.0 },
                Some(HubTranslation::Ramp { velocity: [3.0, -2.0], t_s: 5.0 }),
            );
            let (beta_dt2, gamma_dt) = (0.25e-4, 0.5e-2);
            let mut block = Kernel::new(&system, motion.active_loads(), beta_dt2, gamma_dt);
            let parts = BandParts {
                effective: Affine::effective(&system, motion.active_loads(), beta_dt2, gamma_dt),
                mass: system.mass.clone(),
                gyroscopic: system.gyroscopic.clone(),
                damping: None,
            };
            let mut pivoting = Kernel::pivoting(parts);
            assert!(matches!(block, Kernel::Block { fallback: None, .. }));
            assert!(matches!(&pivoting, Kernel::Pivoting { lu: StepLu::Sparse { .. }, .. }) == sparse);
            let states: [MotionState; LANES] = std::array::from_fn(|l| motion.state(1.0 + 3.0 * l as f64));
            block.update(&states).unwrap();
            pivoting.update(&states).unwrap();
            let q: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64).sin()).collect();
            let w: Vec<f64> = (0..n).map(|i| 1e-4 * (0.7 * i as f64).cos()).collect();
            let f: Vec<f64> = (0..n).map(|i| 1e-5 * (1.0 + i as f64)).collect();
            for lane in [2, 0, 3, 1] {
                let (mut x_block, mut x_pivoting) = (f.clone(), f.clone());
                block.solve(lane, &q, &w, &mut x_block).unwrap();
                pivoting.solve(lane, &q, &w, &mut x_pivoting).unwrap();
                let scale = x_pivoting.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                for (a, b) in x_block.iter().zip(&x_pivoting) {
                    assert!((a - b).abs() < 1e-11 * scale, "lane {lane}: {a} vs {b}");
                }
            }
        }
    }

    /// A solve at one state with the change to another is the other's solve: `S(to) x = b +
    /// M q + C(to) w` is `S(from) x = b + M q + C(from) w - beta dt^2 ((K(to) - K(from)) x +
    /// (C(to) - C(from)) u)` with `u = (gamma dt x - w) / (beta dt^2)`. By the block kernel and by the
    /// pivoting one, with damping, on the right angle under every motion term, on the wide tree
    /// and on the right angle's 5 lowest modes (the kernel pads them to whole nodes); the states
    /// 6 s apart in a spin-up to 6 rad/s, so every term changes (the change moves the solve by
    /// more than 1 % of its size; measured agreement 2e-16 to 7e-13 of it).
    #[test]
    fn a_solve_with_a_change_of_state_is_the_solve_at_the_new_state() {
        use crate::fe::damping::Rayleigh;
        use crate::model::motion::HubTranslation;
        // And the right angle reduced to 5 modes: two padded nodes of the block kernel.
        let reduced = {
            let full = right_angle_system();
            let basis = crate::fe::reduction::modal_basis(&full, 5).unwrap();
            crate::fe::reduction::project(&full, &basis.shapes)
        };
        let systems = [
            (right_angle_system(), false),
            (right_angle_system(), true),
            (wide_tree_system(), false),
            (reduced, false),
        ];
        for (mut system, damped) in systems {
            if damped {
                system.damping = Some(Rayleigh { alpha: 0.2, beta: 2e-3 }.matrix(&system));
            }
            let n = system.order();
            let motion = HubMotion::new(
                Spin::SpinUp { omega_s: 6.0, t_s: 15.0 },
                Some(HubTranslation::Ramp { velocity: [3.0, -2.0], t_s: 5.0 }),
            );
            let (beta_dt2, gamma_dt) = (0.25e-4, 0.5e-2);
            let active = motion.active_loads();
            let parts = BandParts {
                effective: Affine::effective(&system, active, beta_dt2, gamma_dt),
                mass: system.mass.clone(),
                gyroscopic: system.gyroscopic.clone(),
                damping: system.damping.clone(),
            };
            let states: [MotionState; LANES] = std::array::from_fn(|l| motion.state(1.0 + 3.0 * l as f64));
            let q: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64).sin()).collect();
            let w: Vec<f64> = (0..n).map(|i| 1e-4 * (0.7 * i as f64).cos()).collect();
            let b: Vec<f64> = (0..n).map(|i| 1e-5 * (1.0 + i as f64)).collect();
            let block = Kernel::new(&system, active, beta_dt2, gamma_dt);
            assert!(matches!(block, Kernel::Block { fallback: None, .. }));
            for mut kernel in [block, Kernel::pivoting(parts)] {
                kernel.update(&states).unwrap();
                let mut x = b.clone();
                kernel.solve(2, &q, &w, &mut x).unwrap();
                let u: Vec<f64> = x.iter().zip(&w).map(|(x, w)| (gamma_dt * x - w) / beta_dt2).collect();
                let change = Change { to: states[2], z: &x, u: &u, beta_dt2 };
                let mut y = b.clone();
                kernel.solve_changed(0, &q, &w, Some(&change), &mut y).unwrap();
                let scale = x.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                let apart = x.iter().zip(&y).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(apart < 1e-11 * scale, "damped {damped}: {apart:e} of {scale:e}");
                // And the change is not nothing: without it, the solve is far off.
                let mut plain = b.clone();
                kernel.solve(0, &q, &w, &mut plain).unwrap();
                let off = x.iter().zip(&plain).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(off > 1e-2 * scale, "{off:e}");
            }
        }
    }

    /// The step in increments is the displacement form's step rearranged, so the two agree to
    /// round-off: on a step coarse enough (dt 0.05 s) that the right-angle chain takes its steps
    /// in increments, with damping, a spin-up, a hub ramp and gravity (every term of the
    /// residual), against the same system without its element forces, which steps in
    /// displacement form.
    #[test]
    fn the_step_in_increments_is_the_displacement_form_rearranged() {
        use crate::fe::damping::Rayleigh;
        use crate::model::motion::HubTranslation;
        let mut increments = right_angle_system();
        increments.damping = Some(Rayleigh { alpha: 0.2, beta: 2e-3 }.matrix(&increments));
        let grid = TimeGrid { dt: 0.05, steps: 200, sample_every: 1 };
        let beta_dt2 = 0.25 * grid.dt * grid.dt;
        assert!(round_off(&increments, beta_dt2) > ROUND_OFF_LIMIT, "{:e}", round_off(&increments, beta_dt2));
        let displacement = LinearSystem { elastic: None, ..increments.clone() };
        let mut motion = HubMotion::new(
            Spin::SpinUp { omega_s: 2.0, t_s: 5.0 },
            Some(HubTranslation::Ramp { velocity: [1.0, -2.0], t_s: 3.0 }),
        );
        motion.gravity = [0.5, -1.0];
        let history = |system: &LinearSystem| {
            let (mut q, mut errors) = (vec![], vec![]);
            integrate(system, &motion, grid, TimeScheme::AVERAGE_ACCELERATION, |s| {
                q.extend_from_slice(s.q);
                errors = s.local_errors.to_vec();
                ControlFlow::Continue(())
            })
            .unwrap();
            (q, errors)
        };
        let ((a, e_a), (b, e_b)) = (history(&increments), history(&displacement));
        let differ = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            (a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())), scale)
        };
        let (worst, scale) = differ(&a, &b);
        // Measured 1.6e-9 of the largest displacement (the displacement form's round-off,
        // `eps beta dt^2 lambda_max` = 2e-10 a step).
        assert!(scale > 1e-3 && worst < 5e-9 * scale, "increments vs displacement form: {worst:e} of {scale:e}");
        // Their local errors alike: the accelerations' changes are the same steps'.
        let (worst, scale) = differ(&e_a, &e_b);
        assert!(scale > 0.0 && worst < 1e-6 * scale, "local errors: {worst:e} of {scale:e}");
    }

    /// Started from a deflection, the first sample's acceleration is the equations of motion's
    /// at t = 0, `M a0 = f(0) - K(0) q0` with `K(0) = K + sum_j c_j K_Gj + omega' G - omega^2
    /// M_t` (the rates are 0), formed here from dense matrices: under a rate table that starts
    /// spinning and accelerating at once and a hub accelerating from t = 0, so every term is
    /// non-zero at the start.
    #[test]
    fn a_start_from_a_deflection_has_the_acceleration_of_the_equations_of_motion() {
        use crate::model::motion::{HubTranslation, SpinTable};
        use crate::model::spline::CubicSpline;
        use nalgebra::DVector;
        let system = right_angle_system();
        let n = system.order();
        // omega = 1 + 0.5 t: omega(0) = 1, omega'(0) = 0.5.
        let rate = CubicSpline::new(vec![0.0, 1.0, 2.0, 3.0], vec![1.0, 1.5, 2.0, 2.5]);
        let motion = HubMotion::new(
            Spin::Table(std::sync::Arc::new(SpinTable::Rate(rate))),
            Some(HubTranslation::Accelerating { acceleration: [0.4, -0.3] }),
        );
        let c = motion.state(0.0).c;
        assert!(c.iter().all(|c| *c != 0.0), "{c:?}");
        let q0: Vec<f64> = (0..n).map(|i| 1e-3 * (0.3 + 0.4 * i as f64).sin()).collect();
        let mut a0 = vec![];
        let grid = TimeGrid { dt: 1e-3, steps: 1, sample_every: 1 };
        integrate_from(&system, &motion, grid, TimeScheme::AVERAGE_ACCELERATION, &q0, |s| {
            if s.step == 0 {
                a0 = s.a.to_vec();
            }
            ControlFlow::Continue(())
        })
        .unwrap();
        let kg = system.geometric.as_ref().unwrap();
        let mut k = system.stiffness.to_dense() + system.gyroscopic.to_dense() * c[LoadTerm::SpinAcceleration]
            - system.centrifugal_mass().to_dense() * c[LoadTerm::SpinSquared];
        for j in LoadTerm::ALL {
            k += kg[j].to_dense() * c[j];
        }
        let f = LoadTerm::ALL
            .iter()
            .fold(DVector::zeros(n), |f, &j| f + DVector::from_column_slice(&system.loads[j]) * c[j]);
        let expected = system.mass.to_dense().lu().solve(&(f - k * DVector::from_column_slice(&q0))).unwrap();
        let scale = expected.amax();
        for (got, want) in a0.iter().zip(expected.iter()) {
            assert!((got - want).abs() < 1e-10 * scale, "a0 {got} vs {want}");
        }
    }

    /// The factorisations counted are the distinct motion states met, although the kernel factors
    /// four coming states per pass: one for a constant spin, one per step of the spin-up plus the
    /// steady state after it.
    #[test]
    fn factorisations_count_the_distinct_motion_states() {
        let system = right_angle_system();
        let grid = TimeGrid { dt: 1e-3, steps: 250, sample_every: 10 };
        let count = |motion: &HubMotion| {
            integrate(&system, motion, grid, TimeScheme::AVERAGE_ACCELERATION, |_| ControlFlow::Continue(()))
                .unwrap()
                .factorisations
        };
        assert_eq!(count(&HubMotion::new(Spin::Constant { omega_s: 2.0 }, None)), 1);
        let spin_up = HubMotion::new(Spin::SpinUp { omega_s: 2.0, t_s: 0.2 }, None);
        let mut distinct: Vec<MotionState> = Vec::new();
        for step in 1..=grid.steps {
            let state = spin_up.state(step as f64 * grid.dt);
            if !distinct.contains(&state) {
                distinct.push(state);
            }
        }
        assert!(distinct.len() >= 200, "the spin-up's states differ step by step");
        assert_eq!(count(&spin_up), distinct.len());
    }
}
