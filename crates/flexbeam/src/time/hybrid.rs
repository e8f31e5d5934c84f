//! The linear models with a hub body: the beams' equations of [`crate::time::linear`] in the
//! frame of a hub whose angle (and, floating free, centre) are unknowns, bordered by the hub's
//! equations to first order in the deflection q:
//!
//! `(J_t + 2 f_w^T q) omega' + 2 omega f_w^T q' + b^T q'' + (s_0 + S q) x a = tau`,
//! `m_t (X'' - g) + R [S q'' + 2 omega J S q' + (omega' J - omega^2) (s_0 + S q)] = F`,
//!
//! the angular momentum about the hub centre and the linear momentum (inertial axes) of the hub
//! and the structure it carries. `f_w = f_omega^2` (`f_w^T q = sum m r_0 . u`), `b = -f_omega'`
//! (`b^T q'` the deflection's angular momentum), `S = -(f_x, f_y)^T` (`S q = sum m u`), `a = R^T
//! (X'' - g)` the frame's acceleration in hub axes (the beams' `c_x, c_y`), and J_t, m_t, s_0
//! the inertia, mass and first moment of hub and structure at rest (`X'' = 0` about a fixed
//! pivot). Each step solves Newmark's equilibrium at t_{n+1} by modified Newton iterations on
//! `[[S(t), B], [B^T, D]] (dq'', dh'') = (r_q, r_h)`, with `B = (S^T R^T, b)` and `D` the rigid
//! mass matrix (less the servo's stiffness): the coupling of the accelerations, exact; the terms
//! in omega and q left to the iterations, which contract by about `omega dt`, unless the hub is
//! light beside its structure: then theta's column takes them too ([`DeflectionColumn`]), and
//! a hub whose effective inertia they halve is beyond linear theory (the step stops, saying so).
//! S(t) is factored at the state of the step where it is formed and held while the iterations
//! contract. Each
//! correction is taken in displacement form, as the prescribed motion's step is: the held S(t)
//! solves `M q* + C w`, the load and the products of the terms that changed since it was held
//! (`(c_j - c_j,h) (K_Gj + ...)`, `2 (omega - omega_h) G`) in one sweep (`Kernel::solve_changed`);
//! in increments, from the whole residual, where the displacement form's round-off would show
//! ([`crate::time::linear::ROUND_OFF_LIMIT`]).

use std::ops::ControlFlow;

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::fe::assembly::{LinearSystem, RigidBody};
use crate::fe::nonlinear::{HubInstant, HELD_TANGENT_CONTRACTION, NEWTON_MAX_ITERATIONS, NEWTON_TOLERANCE};
use crate::model::motion::{HubBody, LoadTerm, MotionState, PerTerm};
use crate::solve::blocklu::LANES;
use crate::solve::linalg::{dot, Singular};
use crate::solve::solver::{LinearSolver, TreeLu};
use crate::time::hub::HubState;
use crate::time::linear::{residual, round_off, Change, Kernel, ROUND_OFF_LIMIT};
use crate::time::scheme::{
    left_within_tolerance, march, newmark_predictors, Integration, IntegrationStats, LocalErrors, Sample, StepError,
    Steps, Stopped, TimeGrid, TimeScheme,
};

/// The most steps taken on the contraction measured before the iterations measure it again.
pub const MEASURE_EVERY: usize = 8;

/// The contraction above which the step takes the deflection's products into theta's column
/// ([`DeflectionColumn`]): a light hub's, where they are of the size of its Schur complement.
pub const DEFLECTION_COLUMN_CONTRACTION: f64 = 0.1;

/// The least share of the hub's effective inertia that the deflection may leave it
/// ([`StepError::HubInertiaLost`]): below it, the terms of first order in the deflection are not
/// small against the rigid ones, which is linear theory's premise.
pub const LEAST_HUB_INERTIA: f64 = 0.5;

/// A hub body and the structure it carries, as the linear models' hub equations read them.
#[derive(Clone, Copy, Debug)]
pub struct Hybrid<'a> {
    pub body: &'a HubBody,
    /// The structure at rest, about the hub centre.
    pub carried: RigidBody,
    /// Gravity, inertial axes, m/s^2.
    pub gravity: [f64; 2],
    /// The size a coordinate's correction is read against: the structure's length (m) for the
    /// full model's displacements, times the square root of its mass for modal coordinates.
    pub coordinate_scale: f64,
    /// The structure's length, m, which a free hub centre's correction is read against.
    pub length: f64,
}

/// Integrates from the displacement `q0` at rest (q' = 0, the hub still at the origin, t = 0),
/// calling `observe` at every sample, as [`crate::time::linear::integrate_from`].
///
/// # Panics
/// If `scheme` is not of Newmark's family ([`TimeScheme::is_newmark`]).
pub fn integrate<F>(
    system: &LinearSystem,
    hybrid: &Hybrid,
    grid: TimeGrid,
    scheme: TimeScheme,
    q0: &[f64],
    observe: F,
) -> Integration
where
    F: FnMut(&Sample) -> ControlFlow<()>,
{
    assert!(scheme.is_newmark(), "the linear stepper takes equilibrium at the end of the step");
    match HybridSteps::new(system, hybrid, scheme, grid.dt, q0) {
        Ok(mut steps) => march(&mut steps, grid, observe),
        Err(e) => Err(Stopped { stats: IntegrationStats::default(), error: singular(0.0, e) }),
    }
}

/// The momenta whose rates the hub equations are, at (q, q') and the hub's `motion`: `H =
/// (J_t + 2 f_w^T q) omega + b^T q'` about the hub centre, and `P = m_t V + R (S q' + omega J
/// (s_0 + S q))` in inertial axes (`m_t V` the hub's own share where it floats).
pub fn momenta(
    system: &LinearSystem,
    body: &HubBody,
    carried: &RigidBody,
    (q, v): (&[f64], &[f64]),
    motion: &HubInstant,
) -> (f64, [f64; 2]) {
    let loads = &system.loads;
    let inertia = body.inertia + carried.inertia;
    let h = (inertia + 2.0 * dot(&loads[LoadTerm::SpinSquared], q)) * motion.omega
        - dot(&loads[LoadTerm::SpinAcceleration], v);
    // S x = -(f_x, f_y)^T x.
    let first = |x: &[f64]| Vector2::new(-dot(&loads[LoadTerm::HubX], x), -dot(&loads[LoadTerm::HubY], x));
    let s = Vector2::from(carried.first_moment) + first(q);
    let inner = first(v) + quarter_turn(s) * motion.omega;
    let mass = body.free_mass().unwrap_or(0.0) + carried.mass;
    let p = Vector2::from(motion.velocity) * mass + rotation(motion.angle) * inner;
    (h, [p.x, p.y])
}

/// The beams' side of the hub equations: `W = (S_x, S_y, b)` (kg, kg, kg m per unit coordinate)
/// and `f_w`, with the whole body's rigid terms.
struct Coupling {
    w: [Vec<f64>; 3],
    /// `f_w` (kg m per unit coordinate): `f_w^T q = sum m r_0 . u`, the deflection's share of
    /// the inertia's change, on which the spin rate's terms of the Newton matrix stand.
    f_w: Vec<f64>,
    /// Whether the hub's centre moves or gravity acts: the frame's acceleration is not zero.
    translating: bool,
    /// m_t, kg; s_0, kg m (hub axes); J_t, kg m^2.
    mass: f64,
    first_moment: Vector2<f64>,
    inertia: f64,
}

impl Coupling {
    fn new(system: &LinearSystem, hybrid: &Hybrid) -> Coupling {
        let minus = |j: LoadTerm| system.loads[j].iter().map(|f| -f).collect();
        let carried = hybrid.carried;
        Coupling {
            w: [minus(LoadTerm::HubX), minus(LoadTerm::HubY), minus(LoadTerm::SpinAcceleration)],
            f_w: system.loads[LoadTerm::SpinSquared].clone(),
            translating: hybrid.body.floats() || hybrid.gravity != [0.0, 0.0],
            mass: hybrid.body.free_mass().unwrap_or(0.0) + carried.mass,
            first_moment: Vector2::from(carried.first_moment),
            inertia: hybrid.body.inertia + carried.inertia,
        }
    }

    /// `W^T x` over the columns `columns` (zero in the others).
    fn project(&self, x: &[f64], columns: &[usize]) -> Vector3<f64> {
        let mut out = Vector3::zeros();
        for &j in columns {
            out[j] = dot(&self.w[j], x);
        }
        out
    }

    /// `D`, the rigid mass matrix of the moving coordinates at the hub's rotation `r` = R(theta),
    /// less `stiffness` (the drive's `dtau/dtheta''`) on theta's diagonal: `[[m_t I, R J s_0],
    /// [., J_t]]`.
    fn rigid(&self, r: &Matrix2<f64>, stiffness: f64) -> Matrix3<f64> {
        let lever = r * quarter_turn(self.first_moment);
        let m = self.mass;
        #[rustfmt::skip]
        let d = Matrix3::new(
            m, 0.0, lever.x,
            0.0, m, lever.y,
            lever.x, lever.y, self.inertia - stiffness,
        );
        d
    }
}

/// `A^-1 W` and `W^T A^-1 W` for the matrix A last factored, over the coordinates that move,
/// and the same with `f_w` beside W (the spin rate's share of theta's column and row).
struct Border {
    solved: [Vec<f64>; 3],
    gram: Matrix3<f64>,
    /// `A^-1 f_w`; `W_i^T A^-1 f_w`, `f_w^T A^-1 W_j`, `f_w^T A^-1 f_w`.
    solved_spin: Vec<f64>,
    column_spin: Vector3<f64>,
    row_spin: Vector3<f64>,
    spin_spin: f64,
}

/// The spin rate's terms of theta's column and row in the Newton matrix, as multiples of `f_w`:
/// the column `b + column f_w`, the row `b + row f_w` (both zero where the rate is held).
#[derive(Clone, Copy, Debug, Default)]
struct SpinTerms {
    column: f64,
    row: f64,
}

impl SpinTerms {
    /// At the hub's motion `instant`: theta'' moves omega by gamma dt, and with it omega^2 f_w
    /// (the column's `-2 omega gamma dt f_w`) and the hub's `2 omega f_w^T q'` (the row's `2 (beta
    /// dt^2 omega' + gamma dt omega) f_w`): near `omega dt` of the coupling. The products of the
    /// deflection are [`DeflectionColumn`]'s.
    fn at(instant: &HubInstant, beta_dt2: f64, gamma_dt: f64) -> SpinTerms {
        let (omega, omega_dot) = (instant.omega, instant.omega_dot);
        SpinTerms { column: -2.0 * omega * gamma_dt, row: 2.0 * (beta_dt2 * omega_dot + gamma_dt * omega) }
    }
}

/// The deflection's share of theta's column in the Newton matrix, `g = (K_G,omega' + G) q + 2
/// omega gamma dt (K_G,omega^2 - M_t) q + 2 gamma dt G q'` (`-dr_q/dtheta''` through the
/// products of K(t) and C(t)), formed at a step's first iterate and held over its iterations:
/// `S^-1 g`, `W^T S^-1 g` and `f_w^T S^-1 g`. Left out, they slow the iterations where the hub's
/// Schur complement is small against them (a hub light beside its structure: 0.5 a correction
/// for 0.01 kg m^2 under the 10 m beam's 400).
struct DeflectionColumn {
    solved: Vec<f64>,
    projected: Vector3<f64>,
    spin: f64,
    /// The deflection's share of D's theta entry, `2 f_w^T (q + gamma dt q')` (kg m^2).
    inertia: f64,
}

impl DeflectionColumn {
    /// Forms g at (q, q') and the spin rate `omega`, and solves it with `solve`.
    #[allow(clippy::too_many_arguments)]
    fn form(
        &mut self,
        system: &LinearSystem,
        coupling: &Coupling,
        moving: &[usize],
        (q, v): (&[f64], &[f64]),
        omega: f64,
        gamma_dt: f64,
        solve: impl FnOnce(&mut [f64]) -> Result<(), Singular>,
    ) -> Result<(), Singular> {
        let g = &mut self.solved;
        g.fill(0.0);
        let spin = 2.0 * omega * gamma_dt;
        if let Some(kg) = &system.geometric {
            kg[LoadTerm::SpinAcceleration].mul_add(1.0, q, g);
            kg[LoadTerm::SpinSquared].mul_add(spin, q, g);
        }
        system.centrifugal_mass().mul_add(-spin, q, g);
        system.gyroscopic.mul_add(1.0, q, g);
        system.gyroscopic.mul_add(2.0 * gamma_dt, v, g);
        solve(g)?;
        self.projected = coupling.project(g, moving);
        self.spin = dot(&coupling.f_w, g);
        self.inertia = 2.0 * (dot(&coupling.f_w, q) + gamma_dt * dot(&coupling.f_w, v));
        Ok(())
    }

    /// Its share of the Schur complement's theta entry (kg m^2): D's less theta's row times `S^-1 g`.
    fn share(&self, spin: SpinTerms) -> f64 {
        self.inertia - self.projected.z - spin.row * self.spin
    }
}

impl Border {
    fn zeros(n: usize) -> Border {
        Border {
            solved: std::array::from_fn(|_| vec![0.0; n]),
            gram: Matrix3::zeros(),
            solved_spin: vec![0.0; n],
            column_spin: Vector3::zeros(),
            row_spin: Vector3::zeros(),
            spin_spin: 0.0,
        }
    }

    /// Solves A against W's moving columns and f_w with `solve` (`x <- A^-1 x`).
    fn hold(
        &mut self,
        coupling: &Coupling,
        moving: &[usize],
        mut solve: impl FnMut(&mut [f64]) -> Result<(), Singular>,
    ) -> Result<(), Singular> {
        self.gram = Matrix3::zeros();
        for &j in moving {
            self.solved[j].copy_from_slice(&coupling.w[j]);
            solve(&mut self.solved[j])?;
        }
        self.solved_spin.copy_from_slice(&coupling.f_w);
        solve(&mut self.solved_spin)?;
        for &i in moving {
            for &j in moving {
                self.gram[(i, j)] = dot(&coupling.w[i], &self.solved[j]);
            }
            self.column_spin[i] = dot(&coupling.w[i], &self.solved_spin);
            self.row_spin[i] = dot(&coupling.f_w, &self.solved[i]);
        }
        self.spin_spin = dot(&coupling.f_w, &self.solved_spin);
        Ok(())
    }

    /// The bordered solve `[[A, C], [R^T, D]] (x, dh) = (r, r_h)` given `x = A^-1 r` in place,
    /// `C = W P^T + column f_w e_theta^T`, `R = W P^T + row f_w e_theta^T`, `P =
    /// diag(R(theta), 1)`: `dh = (D - R^T A^-1 C)^-1 (r_h - R^T x)` over the moving coordinates,
    /// `x -= A^-1 C dh`, at the hub's rotation `r` = R(theta); returns dh (None if the Schur
    /// complement is singular) and the complement's theta entry, the hub's effective inertia in
    /// the step (kg m^2). With `deflection`, theta's column of C also has its g, and D's theta
    /// entry its share.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &self,
        coupling: &Coupling,
        moving: &[usize],
        r: &Matrix2<f64>,
        d: &Matrix3<f64>,
        spin: SpinTerms,
        deflection: Option<&DeflectionColumn>,
        x: &mut [f64],
        r_h: &Vector3<f64>,
    ) -> Option<(Vector3<f64>, f64)> {
        let p = turn(r);
        let e = Vector3::z();
        let mut column = p * self.column_spin * spin.column;
        let mut d = *d;
        if let Some(g) = deflection {
            column += p * g.projected + e * (spin.row * g.spin);
            d[(2, 2)] += g.inertia;
        }
        let row = p * self.row_spin * spin.row;
        let schur_full = d
            - p * self.gram * p.transpose()
            - column * e.transpose()
            - e * row.transpose()
            - e * e.transpose() * (spin.row * spin.column * self.spin_spin);
        let rhs_full = r_h - p * coupling.project(x, moving) - e * (spin.row * dot(&coupling.f_w, x));
        let (mut schur, mut rhs) = (Matrix3::identity(), Vector3::zeros());
        for &i in moving {
            rhs[i] = rhs_full[i];
            for &j in moving {
                schur[(i, j)] = schur_full[(i, j)];
            }
        }
        let dh = schur.try_inverse().filter(|s| s.iter().all(|x| x.is_finite()))? * rhs;
        let back = p.transpose() * dh;
        for &j in moving {
            x.iter_mut().zip(&self.solved[j]).for_each(|(x, y)| *x -= y * back[j]);
        }
        let spin_back = spin.column * dh.z;
        if spin_back != 0.0 {
            x.iter_mut().zip(&self.solved_spin).for_each(|(x, y)| *x -= y * spin_back);
        }
        if let Some(g) = deflection {
            x.iter_mut().zip(&g.solved).for_each(|(x, y)| *x -= y * dh.z);
        }
        Some((dh, schur_full[(2, 2)]))
    }
}

/// The hub's motion at an iterate with what the equations read of it, each formed once: R(theta)
/// and the frame's state ([`HubInstant::frame_state`]).
struct At {
    motion: HubInstant,
    rotation: Matrix2<f64>,
    state: MotionState,
}

impl At {
    fn new(motion: HubInstant, gravity: [f64; 2]) -> At {
        let turn = motion.angle.sin_cos();
        At { rotation: rotation_of(turn), state: motion.frame_state_turned(gravity, turn), motion }
    }
}

/// R(theta), the hub axes in inertial ones.
fn rotation(theta: f64) -> Matrix2<f64> {
    rotation_of(theta.sin_cos())
}

/// R from `(sin, cos)` of its angle.
fn rotation_of((s, c): (f64, f64)) -> Matrix2<f64> {
    Matrix2::new(c, -s, s, c)
}

/// `P = diag(R, 1)`, which takes the hub rows (x, y in hub axes, theta) to inertial ones.
fn turn(r: &Matrix2<f64>) -> Matrix3<f64> {
    Matrix3::new(r[(0, 0)], r[(0, 1)], 0.0, r[(1, 0)], r[(1, 1)], 0.0, 0.0, 0.0, 1.0)
}

/// J v, a quarter turn counterclockwise.
fn quarter_turn(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// The hub equations' residual `r_h = (F + m_t g - m_t X'' - R i, tau - l)` at the hub's
/// motion `at`, for the deflection (q, q', q''): the momentum's rate less the applied force and
/// torque ([module docs](self)), with `i = S q'' + 2 omega J S q' + (omega' J - omega^2) s`,
/// `l = (J_t + 2 f_w^T q) omega' + 2 omega f_w^T q' + b^T q'' + s x a`, `s = s_0 + S q`.
fn hub_residual(
    coupling: &Coupling,
    f_w: &[f64],
    at: &At,
    gravity: [f64; 2],
    (torque, force): (f64, [f64; 2]),
    (q, v, a): (&[f64], &[f64], &[f64]),
) -> Vector3<f64> {
    // The deflection's first moment S q acts where the frame translates or gravity pulls.
    let columns: &[usize] = if coupling.translating { &[0, 1, 2] } else { &[2] };
    let (sq, sv, sa) = (coupling.project(q, columns), coupling.project(v, columns), coupling.project(a, columns));
    let (instant, state) = (&at.motion, &at.state);
    let (omega, omega_dot) = (instant.omega, instant.omega_dot);
    let s = coupling.first_moment + Vector2::new(sq.x, sq.y);
    let frame = Vector2::new(state.c[LoadTerm::HubX], state.c[LoadTerm::HubY]);
    let spin = (coupling.inertia + 2.0 * dot(f_w, q)) * omega_dot + 2.0 * omega * dot(f_w, v) + sa.z;
    let moment = spin + s.x * frame.y - s.y * frame.x;
    let inner =
        Vector2::new(sa.x, sa.y) + quarter_turn(Vector2::new(sv.x, sv.y)) * (2.0 * omega) + quarter_turn(s) * omega_dot
            - s * (omega * omega);
    let m = coupling.mass;
    let translation = Vector2::new(
        force[0] + m * (gravity[0] - instant.acceleration[0]),
        force[1] + m * (gravity[1] - instant.acceleration[1]),
    ) - at.rotation * inner;
    Vector3::new(translation.x, translation.y, torque - moment)
}

/// The state of the time loop and its work buffers: nothing is allocated inside the loop.
struct HybridSteps<'a> {
    system: &'a LinearSystem,
    hybrid: &'a Hybrid<'a>,
    coupling: Coupling,
    hub: HubState<'a>,
    scheme: TimeScheme,
    dt: f64,
    /// The state at t_n (after a step, t_{n+1}), and Newmark's predictors.
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    q_star: Vec<f64>,
    v_star: Vec<f64>,
    /// The iterate of t_{n+1}: q, q' from q''.
    q_new: Vec<f64>,
    v_new: Vec<f64>,
    a_new: Vec<f64>,
    /// The residual, then the correction.
    rhs: Vec<f64>,
    zeros: Vec<f64>,
    /// `gamma dt q* - beta dt^2 v*`, for the displacement form's right-hand side.
    w: Vec<f64>,
    /// Whether the step is taken in displacement form (where its round-off does not show,
    /// [`crate::time::linear::ROUND_OFF_LIMIT`]), else in increments.
    displacement: bool,
    kernel: Kernel,
    /// The factored S(t) is stale (formed afresh at the next iteration), and its border (the
    /// state it was formed at is the kernel's).
    stale: bool,
    border: Border,
    /// The iterations' contraction, last measured: `|dq_2| / |dq_1|`.
    contraction: f64,
    /// Steps since the contraction was last measured.
    unmeasured: usize,
    /// Whether the steps take the deflection's column (once the contraction has exceeded
    /// [`DEFLECTION_COLUMN_CONTRACTION`], for the rest of the run), and the column.
    takes_deflection: bool,
    deflection: DeflectionColumn,
    /// M's factors and border, for the accelerations at t = 0 and where the torque switches.
    mass_lu: TreeLu,
    mass_border: Border,
    errors: LocalErrors,
}

impl<'a> HybridSteps<'a> {
    fn new(
        system: &'a LinearSystem,
        hybrid: &'a Hybrid<'a>,
        scheme: TimeScheme,
        dt: f64,
        q0: &[f64],
    ) -> Result<Self, Singular> {
        let n = system.order();
        let hub = HubState::new(hybrid.body);
        let coupling = Coupling::new(system, hybrid);
        let translating = coupling.translating;
        let active = PerTerm([translating, translating, true, true]);
        let beta_dt2 = scheme.beta * dt * dt;
        let kernel = Kernel::new(system, active, beta_dt2, scheme.gamma * dt);
        let displacement = round_off(system, beta_dt2) <= ROUND_OFF_LIMIT;
        let mut mass_lu = TreeLu::new(&system.mass);
        mass_lu.factor(&system.mass)?;
        let mut mass_border = Border::zeros(n);
        mass_border.hold(&coupling, hub.moving, |x| {
            mass_lu.solve_in_place(x);
            Ok(())
        })?;
        let zeros = || vec![0.0; n];
        Ok(HybridSteps {
            system,
            hybrid,
            coupling,
            hub,
            scheme,
            dt,
            q: q0.to_vec(),
            v: zeros(),
            a: zeros(),
            q_star: zeros(),
            v_star: zeros(),
            q_new: zeros(),
            v_new: zeros(),
            a_new: zeros(),
            rhs: zeros(),
            zeros: zeros(),
            w: zeros(),
            displacement,
            kernel,
            stale: true,
            border: Border::zeros(n),
            contraction: 1.0,
            unmeasured: 0,
            takes_deflection: false,
            deflection: DeflectionColumn { solved: zeros(), projected: Vector3::zeros(), spin: 0.0, inertia: 0.0 },
            mass_lu,
            mass_border,
            errors: LocalErrors::new(scheme, dt, n),
        })
    }

    /// The beams' residual `r_q = sum_j c_j f_j - M q'' - C(t) q' - K(t) q` into `rhs`, and the
    /// hub's ([`hub_residual`]), at the hub's motion `at` with `drive` = (torque, force).
    fn residuals(&mut self, at: &At, drive: (f64, [f64; 2]), q: &[f64], v: &[f64], a: &[f64]) -> Vector3<f64> {
        let system = self.system;
        let state = &at.state;
        system.load(&state.c, &mut self.rhs);
        system.mass.mul_add(-1.0, a, &mut self.rhs);
        residual(system, system.stiffness_product(), state, q, v, &mut self.rhs);
        self.hub_residual(at, drive, (q, v, a))
    }

    /// [`hub_residual`] of this system.
    fn hub_residual(&self, at: &At, drive: (f64, [f64; 2]), deflection: (&[f64], &[f64], &[f64])) -> Vector3<f64> {
        let f_w = &self.system.loads[LoadTerm::SpinSquared];
        hub_residual(&self.coupling, f_w, at, self.hybrid.gravity, drive, deflection)
    }

    /// The held matrix's correction of the step's accelerations q'' (iterate `q_new`, `v_new`,
    /// `a_new`) into `rhs`, before the hub's share: in increments `S_h^-1 r_q`; in displacement
    /// form `(x - q) / (beta dt^2)`, `S_h x = beta dt^2 (sum_j c_j f_j - (K(t) - K_h) q - (C(t) -
    /// C_h) q') + M q* + C_h w`, the same correction with the terms held in S_h (the elastic,
    /// the damping, the mass) left out of the products (`S_h`, `K_h`, `C_h` at the held state).
    fn beam_correction(&mut self, state: &MotionState) -> Result<(), Singular> {
        let system = self.system;
        let beta_dt2 = self.scheme.beta * self.dt * self.dt;
        if !self.displacement {
            system.load(&state.c, &mut self.rhs);
            system.mass.mul_add(-1.0, &self.a_new, &mut self.rhs);
            residual(system, system.stiffness_product(), state, &self.q_new, &self.v_new, &mut self.rhs);
            return self.kernel.solve(0, &self.zeros, &self.zeros, &mut self.rhs);
        }
        system.load(&state.c.map(|c| beta_dt2 * c), &mut self.rhs);
        let change = Change { to: *state, z: &self.q_new, u: &self.v_new, beta_dt2 };
        self.kernel.solve_changed(0, &self.q_star, &self.w, Some(&change), &mut self.rhs)?;
        self.rhs.iter_mut().zip(&self.q_new).for_each(|(x, q)| *x = (*x - q) / beta_dt2);
        Ok(())
    }

    /// A correction of the accelerations (q'', h'') read as displacements over `scale2` (dt^2
    /// beta): the largest coordinate's over the coordinate scale, the hub's angle, its centre's
    /// over the structure's length.
    fn correction_size(&self, dh: &Vector3<f64>, scale2: f64) -> f64 {
        let dq = self.rhs.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / self.hybrid.coordinate_scale;
        scale2 * dq.max(dh.z.abs()).max(dh.x.hypot(dh.y) / self.hybrid.length)
    }

    /// The accelerations consistent with the state at t (q, q', the hub's h, h') and the drive
    /// from t on: `[[M, B], [B^T, D]] (dq'', dh'') = (r_q, r_h)` iterated from the present ones.
    /// A run starts so, and restarts so at each switch of the torque, where the accelerations
    /// jump.
    fn accelerate(&mut self, t: f64) -> Result<(), StepError> {
        let not_converged = |correction| StepError::NotConverged { t, correction };
        let (q, v, a) = (std::mem::take(&mut self.q), std::mem::take(&mut self.v), std::mem::take(&mut self.a));
        let mut a = a;
        self.hub.torque = self.hub.torque_from(t, self.dt);
        let drive = (self.hub.torque, self.hub.body.force_at(t));
        let scale2 = self.scheme.beta * self.dt * self.dt;
        let mut outcome = Err(not_converged(f64::INFINITY));
        for _ in 0..NEWTON_MAX_ITERATIONS {
            let at = At::new(self.hub.now(), self.hybrid.gravity);
            let r_h = self.residuals(&at, drive, &q, &v, &a);
            self.mass_lu.solve_in_place(&mut self.rhs);
            let d = self.coupling.rigid(&at.rotation, 0.0);
            let dh = self.mass_border.solve(
                &self.coupling,
                self.hub.moving,
                &at.rotation,
                &d,
                SpinTerms::default(),
                None,
                &mut self.rhs,
                &r_h,
            );
            let Some((dh, _)) = dh else {
                outcome = Err(StepError::Singular { t, column: None });
                break;
            };
            a.iter_mut().zip(&self.rhs).for_each(|(x, dx)| *x += dx);
            self.hub.acceleration += dh;
            let correction = self.correction_size(&dh, scale2);
            if !correction.is_finite() {
                outcome = Err(not_converged(correction));
                break;
            }
            if correction < NEWTON_TOLERANCE {
                outcome = Ok(());
                break;
            }
            outcome = Err(not_converged(correction));
        }
        (self.q, self.v, self.a) = (q, v, a);
        outcome
    }

    /// One step to t: Newmark's predictors, the iterations on the equilibrium at t, the rates;
    /// returns the iterations it took.
    ///
    /// The iterations stop once a correction is below [`NEWTON_TOLERANCE`], or after the first
    /// where the error it leaves, `theta / (1 - theta) |dq_1|` with the contraction theta last
    /// measured (the iterations contract by about `omega dt`: 1e-5 on the spacecraft slew), is
    /// below a tenth of it (RADAU5's test, Hairer & Wanner IV.8); theta is measured again at
    /// least every [`MEASURE_EVERY`] steps.
    fn step(&mut self, t: f64, stats: &mut IntegrationStats) -> Result<usize, StepError> {
        let TimeScheme { beta, gamma, .. } = self.scheme;
        let dt = self.dt;
        let (beta_dt2, gamma_dt) = (beta * dt * dt, gamma * dt);
        let predictors = self.q_star.iter_mut().zip(&mut self.v_star).zip(&mut self.w);
        for (((q_star, v_star), w), ((q, v), a)) in predictors.zip(self.q.iter().zip(&self.v).zip(&self.a)) {
            (*q_star, *v_star) = newmark_predictors(beta, gamma, dt, (*q, *v, *a));
            *w = gamma_dt * *q_star - beta_dt2 * *v_star;
        }
        self.a_new.copy_from_slice(&self.a);
        self.hub.predict(self.scheme, dt);
        let force = self.hub.body.force_at(t);
        self.unmeasured += 1;
        let mut last_correction = f64::INFINITY;
        let mut iterations = 0;
        let mut deflection_formed = false;
        loop {
            iterations += 1;
            stats.newton_iterations += 1;
            newmark(beta_dt2, gamma_dt, (&self.q_star, &self.v_star, &self.a_new), (&mut self.q_new, &mut self.v_new));
            let (rate, acceleration) = self.hub.rates(self.scheme, dt);
            let at = At::new(HubState::instant(&self.hub.h, &rate, &acceleration), self.hybrid.gravity);
            let instant = &at.motion;
            let (torque, d_theta, d_omega) = self.hub.torque_in_step(t, dt, t, instant.angle, instant.omega);
            (self.hub.torque_step, self.hub.force_step) = (torque, force);
            let state = at.state;
            if self.stale {
                self.hold(t, &state)?;
                stats.factorisations += 1;
                deflection_formed = false;
            }
            self.beam_correction(&state).map_err(|e| singular(t, e))?;
            if self.takes_deflection && !deflection_formed {
                let (kernel, zeros) = (&mut self.kernel, &self.zeros);
                self.deflection
                    .form(
                        self.system,
                        &self.coupling,
                        self.hub.moving,
                        (&self.q_new, &self.v_new),
                        instant.omega,
                        gamma_dt,
                        |x| kernel.solve(0, zeros, zeros, x),
                    )
                    .map_err(|e| singular(t, e))?;
                deflection_formed = true;
            }
            let r_h = self.hub_residual(&at, (torque, force), (&self.q_new, &self.v_new, &self.a_new));
            let spin = SpinTerms::at(instant, beta_dt2, gamma_dt);
            let d = self.coupling.rigid(&at.rotation, d_theta * beta_dt2 + d_omega * gamma_dt);
            let deflection = self.takes_deflection.then_some(&self.deflection);
            let (dh, inertia) = self
                .border
                .solve(&self.coupling, self.hub.moving, &at.rotation, &d, spin, deflection, &mut self.rhs, &r_h)
                .ok_or(StepError::Singular { t, column: None })?;
            if let Some(g) = deflection {
                let rigid = inertia - g.share(spin);
                if inertia < LEAST_HUB_INERTIA * rigid {
                    return Err(StepError::HubInertiaLost { t, inertia, rigid });
                }
            }
            self.a_new.iter_mut().zip(&self.rhs).for_each(|(x, dx)| *x += dx);
            self.hub.h += dh * beta_dt2;
            let correction = self.correction_size(&dh, beta_dt2);
            if !correction.is_finite() {
                return Err(StepError::NotConverged { t, correction });
            }
            if iterations > 1 {
                self.contraction = correction / last_correction;
                self.unmeasured = 0;
                self.takes_deflection |= self.contraction > DEFLECTION_COLUMN_CONTRACTION;
            }
            let carried = iterations == 1 && self.unmeasured < MEASURE_EVERY;
            if correction < NEWTON_TOLERANCE || (carried && left_within_tolerance(self.contraction, correction)) {
                break;
            }
            if iterations >= NEWTON_MAX_ITERATIONS {
                return Err(StepError::NotConverged { t, correction });
            }
            if correction > HELD_TANGENT_CONTRACTION * last_correction {
                self.stale = true;
            }
            last_correction = correction;
        }
        newmark(beta_dt2, gamma_dt, (&self.q_star, &self.v_star, &self.a_new), (&mut self.q, &mut self.v));
        // The switches' jumps of the accelerations (`accelerate`) fall between steps: not counted.
        self.errors.add(&self.a, &self.a_new);
        self.a.copy_from_slice(&self.a_new);
        self.hub.finish(self.scheme, dt);
        if self.hub.body.drive.switches_at(t, dt) {
            self.accelerate(t)?;
        } else {
            self.hub.torque = self.hub.torque_from(t, dt);
        }
        Ok(iterations)
    }

    /// Factors S(t) at `state` and solves its border.
    fn hold(&mut self, t: f64, state: &MotionState) -> Result<(), StepError> {
        self.kernel.update(&[*state; LANES]).map_err(|e| singular(t, e))?;
        let (kernel, zeros) = (&mut self.kernel, &self.zeros);
        self.border
            .hold(&self.coupling, self.hub.moving, |x| kernel.solve(0, zeros, zeros, x))
            .map_err(|e| singular(t, e))?;
        self.stale = false;
        Ok(())
    }
}

impl Steps for HybridSteps<'_> {
    fn start(&mut self) -> Result<(), StepError> {
        self.accelerate(0.0)
    }

    fn step(&mut self, t: f64, stats: &mut IntegrationStats) -> Result<usize, StepError> {
        HybridSteps::step(self, t, stats)
    }

    fn sample(&self, step: usize, t: f64, iterations: usize) -> Sample<'_> {
        let (q, v, a, local_errors) = (&self.q, &self.v, &self.a, &self.errors.sums[..]);
        Sample { step, t, q, v, a, iterations, local_errors, hub: Some(self.hub.sample()) }
    }
}

/// Newmark's `q = q* + beta dt^2 q''`, `q' = q'* + gamma dt q''`.
fn newmark(
    beta_dt2: f64,
    gamma_dt: f64,
    (q_star, v_star, a): (&[f64], &[f64], &[f64]),
    (q, v): (&mut [f64], &mut [f64]),
) {
    for (((q, v), (q_star, v_star)), a) in q.iter_mut().zip(v).zip(q_star.iter().zip(v_star)).zip(a) {
        *q = q_star + beta_dt2 * a;
        *v = v_star + gamma_dt * a;
    }
}

fn singular(t: f64, e: Singular) -> StepError {
    StepError::Singular { t, column: Some(e.column) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::motion::{HubDrive, Pivot};
    use crate::model::structure::{Beam, Layout, Material, Mount, Structure};

    /// A 4 m beam rooted 0.5 m out across the radius with a 2 m beam at 120 deg on its end,
    /// stiffened, on a free hub under a torque and gravity: every term of the hybrid equations.
    fn tree() -> (Structure, LinearSystem) {
        let beam = |length: f64, angle_deg: f64, elements: usize| Beam {
            length,
            angle: angle_deg.to_radians(),
            elements,
            material: Material::PAPER,
        };
        let layout = Layout {
            beams: vec![beam(4.0, 90.0, 4), beam(2.0, 210.0, 2)],
            mounts: vec![Mount::Hub { root: [0.5, 0.0] }, Mount::Beam(0)],
            names: vec!["arm".into(), "hand".into()],
            masses: vec![],
        };
        let s = Structure::new(&layout);
        let system = crate::fe::stiffening::with_stiffening(&s, crate::fe::assembly::assemble(&s)).unwrap();
        (s, system)
    }

    /// The tree's structure on `body` under `gravity`, lengths read against its 6 m.
    fn carried<'a>(body: &'a HubBody, structure: &Structure, gravity: [f64; 2]) -> Hybrid<'a> {
        Hybrid { body, carried: RigidBody::of(structure), gravity, coordinate_scale: 6.0, length: 6.0 }
    }

    /// A deflection of n coordinates, `scale sin(k i)`.
    fn wave(n: usize, scale: f64, k: f64) -> Vec<f64> {
        (0..n).map(|i| scale * (i as f64 * k).sin()).collect()
    }

    /// The held S(t) is formed again where the spin has moved it: the tree on a fixed hub of 50
    /// kg m^2 spun up by 400 N m to 7.3 rad/s in 2 s at dt 1e-2 (`omega dt` 0.07 at the end).
    /// Measured: 8 factorisations, 4.75 corrections a step (the deflection's products left out of
    /// the Newton matrix contract the iterations by about 0.2 there); held throughout, 1 and 5.5.
    #[test]
    fn the_held_matrix_is_formed_again_as_the_spin_moves_it() {
        let (structure, system) = tree();
        let body =
            HubBody { inertia: 50.0, pivot: Pivot::Fixed, drive: HubDrive::Steps(vec![(0.0, 400.0)]), force: None };
        let hybrid = carried(&body, &structure, [0.0, 0.0]);
        let grid = TimeGrid { dt: 1e-2, steps: 200, sample_every: 1 };
        let q0 = vec![0.0; system.order()];
        let mut omega = 0.0;
        let stats = integrate(&system, &hybrid, grid, TimeScheme::AVERAGE_ACCELERATION, &q0, |s| {
            omega = s.hub.unwrap().motion.omega;
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!(omega > 7.0, "the hub spins at {omega} rad/s only");
        assert!(stats.factorisations >= 4 && stats.newton_iterations <= 5 * stats.steps, "{stats:?}");
    }

    /// theta's column, row and diagonal in the Newton matrix, with the deflection's shares, are
    /// the residuals' derivatives: at a deflected, moving state of the tree on its fixed hub, the
    /// beams' residual differenced in theta'' (omega = omega* + gamma dt theta'', theta = theta* +
    /// beta dt^2 theta'') against `b + column f_w + g`, the hub's in q'' (q = q* + beta dt^2 q'',
    /// q' = q'* + gamma dt q'') against `b + row f_w`, and in theta'' against `J_t + 2 f_w^T (q +
    /// gamma dt q')`.
    #[test]
    fn the_newton_matrix_s_hub_terms_are_the_residuals_derivatives() {
        let (structure, system) = tree();
        let body = HubBody { inertia: 5.0, pivot: Pivot::Fixed, drive: HubDrive::Steps(vec![(0.0, 1.0)]), force: None };
        let hybrid = carried(&body, &structure, [0.0, 0.0]);
        let coupling = Coupling::new(&system, &hybrid);
        let f_w = &system.loads[LoadTerm::SpinSquared];
        let n = system.order();
        let (q_star, v_star, a) = (wave(n, 1e-2, 0.7), wave(n, 1e-1, 1.3), wave(n, 1.0, 2.1));
        let (beta_dt2, gamma_dt) = (2.5e-5, 0.5e-2);
        let (theta_star, omega_star, theta_dd) = (0.4, 0.8, 0.3);
        let instant = |theta_dd: f64| HubInstant {
            position: [0.0; 2],
            velocity: [0.0; 2],
            acceleration: [0.0; 2],
            angle: theta_star + beta_dt2 * theta_dd,
            omega: omega_star + gamma_dt * theta_dd,
            omega_dot: theta_dd,
        };
        // The residuals at (theta'', q'' = a + s dq''), and the deflection there.
        let dq: Vec<f64> = wave(n, 1.0, 0.37);
        let deflection = |s: f64| {
            let a: Vec<f64> = a.iter().zip(&dq).map(|(a, d)| a + s * d).collect();
            let q: Vec<f64> = q_star.iter().zip(&a).map(|(q, a)| q + beta_dt2 * a).collect();
            let v: Vec<f64> = v_star.iter().zip(&a).map(|(v, a)| v + gamma_dt * a).collect();
            (q, v, a)
        };
        let residuals = |theta_dd: f64, s: f64| {
            let (q, v, a) = deflection(s);
            let at = At::new(instant(theta_dd), [0.0, 0.0]);
            let mut rhs = vec![0.0; n];
            system.load(&at.state.c, &mut rhs);
            system.mass.mul_add(-1.0, &a, &mut rhs);
            residual(&system, system.stiffness_product(), &at.state, &q, &v, &mut rhs);
            (rhs, hub_residual(&coupling, f_w, &at, [0.0, 0.0], (1.0, [0.0, 0.0]), (&q, &v, &a)).z)
        };
        let h = 1e-4;
        let spin = SpinTerms::at(&instant(theta_dd), beta_dt2, gamma_dt);
        let (q, v, _) = deflection(0.0);
        let mut g = DeflectionColumn { solved: vec![0.0; n], projected: Vector3::zeros(), spin: 0.0, inertia: 0.0 };
        g.form(&system, &coupling, &[2], (&q, &v), instant(theta_dd).omega, gamma_dt, |_| Ok(())).unwrap();
        // theta's column.
        let ((plus, plus_h), (minus, minus_h)) = (residuals(theta_dd + h, 0.0), residuals(theta_dd - h, 0.0));
        let column = (0..n).fold(0.0_f64, |worst, i| {
            let derivative = -(plus[i] - minus[i]) / (2.0 * h);
            let ours = coupling.w[2][i] + spin.column * f_w[i] + g.solved[i];
            worst.max((derivative - ours).abs() / derivative.abs().max(1.0))
        });
        assert!(column < 1e-6, "theta's column is off -dr_q/dtheta'' by {column}");
        // theta's diagonal.
        let diagonal = -(plus_h - minus_h) / (2.0 * h);
        let ours = coupling.inertia + g.inertia;
        assert!((diagonal - ours).abs() < 1e-8 * ours, "D's theta entry {ours} against {diagonal}");
        // theta's row, along dq''.
        let (along, against) = (residuals(theta_dd, h).1, residuals(theta_dd, -h).1);
        let derivative = -(along - against) / (2.0 * h);
        let ours: f64 = dq.iter().enumerate().map(|(i, d)| (coupling.w[2][i] + spin.row * f_w[i]) * d).sum();
        assert!((derivative - ours).abs() < 1e-7 * ours.abs().max(1.0), "theta's row {ours} against {derivative}");
    }

    /// The bordered solve with the deflection's column solves the hub's rows: after it, `R^T x +
    /// D' dh = r_h` (D' with the deflection's diagonal), and the Schur complement's theta entry
    /// it returns is the rigid one plus the column's share. The tree on its fixed hub, S(t) held
    /// at a spinning state, a deflected iterate.
    #[test]
    fn the_bordered_solve_with_the_deflection_column_solves_the_hub_rows() {
        let (structure, system) = tree();
        let body = HubBody { inertia: 0.5, pivot: Pivot::Fixed, drive: HubDrive::Steps(vec![(0.0, 1.0)]), force: None };
        let hybrid = carried(&body, &structure, [0.0, 0.0]);
        let (scheme, dt) = (TimeScheme::AVERAGE_ACCELERATION, 1e-3);
        let (beta_dt2, gamma_dt) = (scheme.beta * dt * dt, scheme.gamma * dt);
        let n = system.order();
        let mut steps = HybridSteps::new(&system, &hybrid, scheme, dt, &vec![0.0; n]).unwrap();
        let instant = HubInstant {
            position: [0.0; 2],
            velocity: [0.0; 2],
            acceleration: [0.0; 2],
            angle: 0.3,
            omega: 2.0,
            omega_dot: 5.0,
        };
        let at = At::new(instant, [0.0, 0.0]);
        steps.hold(0.0, &at.state).unwrap();
        let (q, v) = (wave(n, 1e-2, 0.7), wave(n, 1e-1, 1.3));
        let moving = steps.hub.moving;
        let (kernel, zeros) = (&mut steps.kernel, &steps.zeros);
        steps
            .deflection
            .form(&system, &steps.coupling, moving, (&q, &v), 2.0, gamma_dt, |x| kernel.solve(0, zeros, zeros, x))
            .unwrap();
        let spin = SpinTerms::at(&instant, beta_dt2, gamma_dt);
        let d = steps.coupling.rigid(&at.rotation, 0.0);
        let r_h = Vector3::new(0.0, 0.0, 3.0);
        let x0 = wave(n, 1e-3, 0.9);
        let solve = |deflection: Option<&DeflectionColumn>| {
            let mut x = x0.clone();
            let (dh, inertia) =
                steps.border.solve(&steps.coupling, moving, &at.rotation, &d, spin, deflection, &mut x, &r_h).unwrap();
            (x, dh, inertia)
        };
        let (_, _, rigid) = solve(None);
        let (x, dh, inertia) = solve(Some(&steps.deflection));
        let share = steps.deflection.share(spin);
        assert!((inertia - rigid - share).abs() < 1e-12 * rigid.abs(), "{inertia} = {rigid} + {share}?");
        assert!(share.abs() > 1e-6 * rigid.abs(), "the deflection's share, {share}, is nothing");
        // theta's row: (b + row f_w)^T x + D'_thetatheta dh_theta = r_h,theta (a fixed pivot).
        let f_w = &system.loads[LoadTerm::SpinSquared];
        let row: f64 = x.iter().enumerate().map(|(i, x)| (steps.coupling.w[2][i] + spin.row * f_w[i]) * x).sum();
        let residual = row + (d[(2, 2)] + steps.deflection.inertia) * dh.z - r_h.z;
        assert!(residual.abs() < 1e-10 * r_h.z, "theta's row is off by {residual}");
    }

    /// The displacement form and the increments take the same steps: 400 steps of 1e-3 s of the
    /// tree spun up by 200 N m on a free hub of 60 kg under gravity, both to Newton's tolerance
    /// (measured 6.4e-13 m apart in the coordinates of a 5.2e-2 m peak, 6.4e-14 in the hub's).
    #[test]
    fn both_forms_take_the_same_steps() {
        let (structure, system) = tree();
        let body = HubBody {
            inertia: 5.0,
            pivot: Pivot::Free { mass: 60.0 },
            drive: HubDrive::Steps(vec![(0.0, 200.0)]),
            force: None,
        };
        let hybrid = carried(&body, &structure, [1.0, -9.81]);
        let run = |displacement: bool| {
            let mut steps =
                HybridSteps::new(&system, &hybrid, TimeScheme::AVERAGE_ACCELERATION, 1e-3, &vec![0.0; system.order()])
                    .unwrap();
            steps.displacement = displacement;
            steps.accelerate(0.0).unwrap();
            let mut stats = IntegrationStats::default();
            for step in 1..=400 {
                steps.step(step as f64 * 1e-3, &mut stats).unwrap();
            }
            (steps.q.clone(), steps.hub.h)
        };
        let ((q_d, h_d), (q_i, h_i)) = (run(true), run(false));
        let apart = q_d.iter().zip(&q_i).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        let peak = q_d.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        assert!(apart < 1e-11 && peak > 1e-3, "the forms are {apart} m apart (peak {peak} m)");
        assert!((h_d - h_i).abs().max() < 1e-11 && h_d.z > 0.1, "{h_d} against {h_i}");
    }
}
