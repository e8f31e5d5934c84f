//! The nonlinear model's time stepping: the scheme's equilibrium at every step solved by
//! modified Newton iterations on a factorised tangent, held while it converges and turned with
//! the nodes; and the static equilibrium a run can start from.

use std::ops::ControlFlow;

use crate::fe::nonlinear::{
    node_turns, turn_translations, Kinematics, NonlinearModel, StartFrame, HELD_TANGENT_CONTRACTION,
    NEWTON_MAX_ITERATIONS, NEWTON_TOLERANCE,
};
use crate::model::motion::HubMotion;
use crate::model::structure::NODE_DOFS;
use crate::solve::solver::{LinearSolver, TreeLu};
use crate::time::scheme::{Integration, IntegrationStats, Sample, StepError, Stepper, Stopped, TimeGrid, TimeScheme};

/// Integrates the model from `q0` (free-DOF displacements in the hub frame at t = 0; zeros: the
/// undeformed structure) at rest in the hub frame, calling `observe` at every sample; returns the
/// statistics, or with them the step that failed.
pub fn integrate<F>(
    model: &NonlinearModel,
    motion: &HubMotion,
    grid: TimeGrid,
    scheme: TimeScheme,
    q0: &[f64],
    mut observe: F,
) -> Integration
where
    F: FnMut(&Sample) -> ControlFlow<()>,
{
    let n = model.dofs();
    let TimeScheme { alpha_m, alpha_f, beta, gamma } = scheme;
    let dt = grid.dt;
    let frame = StartFrame::of(motion);
    let g = frame.gravity();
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
    let (mut v_new, mut v_alpha, mut a_new, mut a_alpha) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut force = vec![0.0; n];
    // The internal forces (elastic and damping) at the end of the step before: generalized-alpha
    // blends them, not the configurations (below).
    let mut f_int_previous = vec![0.0; n];
    let mut tangent = model.pattern.clone();
    // The structure's tangent couples its node blocks as a tree: block elimination, or the band
    // LU with pivoting from the first nearly singular pivot block on.
    let mut lu = TreeLu::new(&tangent);
    let mut stats = IntegrationStats::default();
    let clamped = model.structure.nodes().len();
    // The clamped nodes' prescribed displacements, velocities and accelerations at t_{n+1} and
    // t_n, and their blends at n+1-alpha.
    let zero = vec![[0.0; 3]; clamped];
    let (mut roots_now, mut roots_previous, mut roots) = (zero.clone(), zero.clone(), zero.clone());
    let (mut roots_v_now, mut roots_v_previous, mut roots_v) = (zero.clone(), zero.clone(), zero.clone());
    let (mut roots_a_now, mut roots_a_previous, mut roots_a) = (zero.clone(), zero.clone(), zero);
    let prescribed = |t: f64, x: &mut [[f64; 3]], xv: &mut [[f64; 3]], xa: &mut [[f64; 3]]| {
        let (theta, omega, omega_dot) = (frame.angle(t), motion.spin.rate(t), motion.spin.acceleration(t));
        model.clamped_displacements(frame.hub_position(t), theta, x);
        model.clamped_velocities(frame.hub_velocity(t), theta, omega, xv);
        model.clamped_accelerations(frame.hub_acceleration(t), theta, omega, omega_dot, xa);
    };
    let blend = |now: &[[f64; 3]], previous: &[[f64; 3]], alpha: f64, out: &mut [[f64; 3]]| {
        for ((o, x), y) in out.iter_mut().zip(now).zip(previous) {
            *o = std::array::from_fn(|k| (1.0 - alpha) * x[k] + alpha * y[k]);
        }
    };
    prescribed(0.0, &mut roots_previous, &mut roots_v_previous, &mut roots_a_previous);

    // The consistent initial acceleration: M(q0) a0 = -(f_int + f_d + f_inertia(a = 0) - f_g).
    {
        model.internal(&q, &roots_previous, Some((&v, &roots_v_previous, 0.0)), &mut force, Some(&mut tangent));
        f_int_previous.copy_from_slice(&force);
        let mut mass = model.zeros();
        let at_rest = Kinematics {
            q: &q,
            v: &v,
            a: &a,
            roots: &roots_previous,
            roots_v: &roots_v_previous,
            roots_a: &roots_a_previous,
            field: None,
        };
        model.inertia_forces(&at_rest, g, ([0.0, 0.0], hub_v0, omega0), 1.0, 0.0, &mut force, Some(&mut mass));
        for i in 0..n {
            if mass.get(i, i) == 0.0 {
                // A massless rotation (linear inertia, no point mass): quasi-static, no acceleration.
                mass.add(i, i, 1.0);
                force[i] = 0.0;
            }
        }
        a.iter_mut().zip(&force).for_each(|(x, f)| *x = -f);
        if a.iter().any(|x| *x != 0.0) {
            if lu.factor(&mass).is_err() {
                return Err(Stopped { stats, error: StepError::Singular { t: 0.0, column: None } });
            }
            lu.solve_in_place(&mut a);
        }
    }
    if observe(&Sample { step: 0, t: 0.0, q: &q, v: &v, a: &a, iterations: 0 }).is_break() {
        return Ok(stats);
    }
    let c_mass = 1.0 / (beta * dt * dt);
    let velocity_factor = gamma / (beta * dt);
    // Modified Newton: the factorised tangent is kept from iteration to iteration and from step to
    // step while it converges (the LU holds the mass matrix now). The structure turns with the hub
    // and its elements turn with their nodes; an objective tangent turns with them,
    // K ~ R K_0 R^T (R turning each node's translation by the change of its rotation since the
    // tangent was formed), so the held one is solved as `R K_0^-1 R^T`.
    let mut stale = true;
    let mut held_at = vec![0.0; n];
    let mut turns = vec![(0.0, 1.0); n / NODE_DOFS];
    let damped = model.damping.is_some();
    for step in 1..=grid.steps {
        let t = step as f64 * dt;
        let t_alpha = t - alpha_f * dt;
        // The prescribed motion at t_{n+1}; displacements and rates blended at n+1-alpha_f,
        // accelerations at n+1-alpha_m.
        prescribed(t, &mut roots_now, &mut roots_v_now, &mut roots_a_now);
        blend(&roots_now, &roots_previous, alpha_f, &mut roots);
        blend(&roots_v_now, &roots_v_previous, alpha_f, &mut roots_v);
        blend(&roots_a_now, &roots_a_previous, alpha_m, &mut roots_a);
        let hub_frame = (frame.hub_position(t_alpha), frame.hub_velocity(t_alpha), motion.spin.rate(t_alpha));
        for i in 0..n {
            q_star[i] = q[i] + dt * v[i] + dt * dt * (0.5 - beta) * a[i];
        }
        // Start from a_{n+1} = a_n: q_{n+1} = q* + beta dt^2 a_n. (Extrapolating from a_{n-1} as
        // well takes fewer iterations, but a stiff mode's step-to-step jitter in a then throws
        // Newton's start far off: the right angle with one element in beam 2 failed so.)
        q_previous.copy_from_slice(&q);
        for i in 0..n {
            q[i] = q_star[i] + beta * dt * dt * a[i];
        }
        let mut iterations = 0;
        let mut last_correction = f64::INFINITY;
        loop {
            iterations += 1;
            stats.newton_iterations += 1;
            // a_{n+1} = (q - q*) / (beta dt^2), v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1}),
            // and their blends: q, v at n+1-alpha_f, a at n+1-alpha_m.
            for i in 0..n {
                a_new[i] = (q[i] - q_star[i]) * c_mass;
                v_new[i] = v[i] + dt * ((1.0 - gamma) * a[i] + gamma * a_new[i]);
                q_alpha[i] = (1.0 - alpha_f) * q[i] + alpha_f * q_previous[i];
                v_alpha[i] = (1.0 - alpha_f) * v_new[i] + alpha_f * v[i];
                a_alpha[i] = (1.0 - alpha_m) * a_new[i] + alpha_m * a[i];
            }
            // R = f_inertia(q, v, a) - f_g at the blends, plus the blend of the internal forces
            // (1 - alpha_f) f(q_{n+1}, v_{n+1}) + alpha_f f(q_n, v_n), f = f_int + f_d (Chung and
            // Hulbert's form: the internal force of a blended configuration is not objective, as
            // the mean of two turned configurations is a shortened one, and its spurious strain,
            // (omega dt)^2 / 8 in a spinning beam, put the 10 m spin-up's tip u 0.24 % off at dt 1e-3);
            // dR/dq = (1 - alpha_f) (K_T + gamma / (beta dt) C_T) + (1 - alpha_m) M(q) / (beta dt^2),
            // formed only when the held one is stale.
            let rates = damped.then_some((&v_new[..], &roots_v_now[..], velocity_factor));
            let refresh = stale;
            model.internal(&q, &roots_now, rates, &mut force, refresh.then_some(&mut tangent));
            force.iter_mut().zip(&f_int_previous).for_each(|(f, f0)| *f = (1.0 - alpha_f) * *f + alpha_f * f0);
            if refresh {
                tangent.scale(1.0 - alpha_f);
            }
            let state = Kinematics {
                q: &q_alpha,
                v: &v_alpha,
                a: &a_alpha,
                roots: &roots,
                roots_v: &roots_v,
                roots_a: &roots_a,
                field: None,
            };
            model.inertia_forces(
                &state,
                g,
                hub_frame,
                (1.0 - alpha_m) * c_mass,
                (1.0 - alpha_f) * velocity_factor,
                &mut force,
                refresh.then_some(&mut tangent),
            );
            if refresh {
                if lu.factor(&tangent).is_err() {
                    return Err(Stopped { stats, error: StepError::Singular { t, column: None } });
                }
                stats.factorisations += 1;
                stale = false;
                held_at.copy_from_slice(&q_alpha);
            }
            force.iter_mut().for_each(|r| *r = -*r);
            node_turns(&held_at, &q_alpha, &mut turns);
            turn_translations(&mut force, &turns, true);
            lu.solve_in_place(&mut force);
            turn_translations(&mut force, &turns, false);
            let correction = correction_size(&force, model.scale);
            q.iter_mut().zip(&force).for_each(|(x, dx)| *x += dx);
            if !correction.is_finite() {
                return Err(Stopped { stats, error: StepError::NotConverged { t, correction } });
            }
            if correction < NEWTON_TOLERANCE {
                break;
            }
            if iterations >= NEWTON_MAX_ITERATIONS {
                return Err(Stopped { stats, error: StepError::NotConverged { t, correction } });
            }
            // A held tangent that no longer shrinks the correction fast enough is refactored.
            if correction > HELD_TANGENT_CONTRACTION * last_correction {
                stale = true;
            }
            last_correction = correction;
        }
        for i in 0..n {
            let a_next = (q[i] - q_star[i]) * c_mass;
            v[i] += dt * ((1.0 - gamma) * a[i] + gamma * a_next);
            a[i] = a_next;
        }
        if alpha_f != 0.0 {
            // The blend's f(q_n, v_n) of the next step, at the converged state: the last iterate's
            // is one Newton correction off, times the axial stiffness (it put the axial force of a
            // cantilever hanging still under gravity 1.2e-3 N off, 5 times what the test allows).
            let rates = damped.then_some((&v[..], &roots_v_now[..], 0.0));
            model.internal(&q, &roots_now, rates, &mut f_int_previous, None);
        }
        std::mem::swap(&mut roots_previous, &mut roots_now);
        std::mem::swap(&mut roots_v_previous, &mut roots_v_now);
        std::mem::swap(&mut roots_a_previous, &mut roots_a_now);
        stats.steps = step;
        if step % grid.sample_every == 0 && observe(&Sample { step, t, q: &q, v: &v, a: &a, iterations }).is_break() {
            break;
        }
    }
    Ok(stats)
}

/// The static equilibrium in the hub frame under the loads at t = 0, at rest there: the free-DOF
/// displacements q with `f_int(q) + sum m J^T (a(r) - g) = 0` over the particles and point
/// masses, where a point at rest in the hub frame at position r accelerates by
/// `a_A + omega' J r - omega^2 r` (its rotation by omega'). Newton's iteration on the tangent
/// `K_T - omega^2 M(q)` (the small skew omega' term is left to the iteration), with the loads
/// applied in 1, then 4, then 16 increments until it converges.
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

pub fn static_equilibrium(model: &NonlinearModel, motion: &HubMotion) -> Result<Vec<f64>, StepError> {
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
                model.internal(&q, roots, None, &mut force, Some(&mut tangent));
                let at_rest =
                    Kinematics { q: &q, v: &zero, a: &zero, roots, roots_v, roots_a, field: Some((ah, wd, w2)) };
                let mut mass = model.zeros();
                model.inertia_forces(
                    &at_rest,
                    [load * g[0], load * g[1]],
                    ([0.0, 0.0], [0.0, 0.0], 0.0),
                    1.0,
                    0.0,
                    &mut force,
                    Some(&mut mass),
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

    /// An integration's cost and the error that stopped it, if any.
    fn split(r: Integration) -> (IntegrationStats, Option<StepError>) {
        match r {
            Ok(stats) => (stats, None),
            Err(Stopped { stats, error }) => (stats, Some(error)),
        }
    }
    use crate::fe::damping::Rayleigh;
    use crate::model::structure::Structure;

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
    /// `NEWTON_MAX_ITERATIONS` iterations: at 20 rad/s the trapezoidal rule's step of 5 ms (five
    /// times what the spin needs) fails so, and the statistics count the failing step's
    /// iterations beside those of the steps before it.
    #[test]
    fn a_step_that_does_not_converge_stops_at_the_iteration_limit() {
        use crate::model::motion::Spin;
        use crate::model::structure::Beam;
        use crate::model::structure::Material;
        let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 20, material: Material::PAPER }]);
        let model = NonlinearModel::new(&s);
        let motion = HubMotion::new(Spin::SpinUp { omega_s: 20.0, t_s: 15.0 }, None);
        let grid = TimeGrid { dt: 5e-3, steps: 6000, sample_every: 1 };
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
                    shapes.extend(model.node_displacements(sample.q, &motion, sample.t).into_iter().flatten());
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
