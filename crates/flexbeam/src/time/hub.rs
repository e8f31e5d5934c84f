//! A hub body's coordinates in time, shared by the steppers: `h = (x, y, theta)` (its centre's
//! displacement, held at zero by a fixed pivot, and its angle) with Newmark's rates, the drive's
//! torque over each step, and the work and impulses the drive puts in.

use nalgebra::Vector3;

use crate::fe::nonlinear::HubInstant;
use crate::model::motion::{HubBody, HubDrive};
use crate::time::scheme::{newmark_predictors, HubSample, TimeScheme};

/// The hub body's state at t_n, and during a step its iterate of t_{n+1}.
pub(crate) struct HubState<'a> {
    pub(crate) body: &'a HubBody,
    /// The body's own `diag(m, m, J)` (the point masses it carries are the structure's).
    pub(crate) mass: Vector3<f64>,
    /// The coordinates that move: theta, and x, y where the hub floats.
    pub(crate) moving: &'static [usize],
    /// h (during a step, the iterate of h_{n+1}), h_n, and at t_n: h', h''.
    pub(crate) h: Vector3<f64>,
    pub(crate) h_previous: Vector3<f64>,
    pub(crate) rate: Vector3<f64>,
    pub(crate) acceleration: Vector3<f64>,
    /// Newmark's predictor, `h_n + dt h'_n + dt^2 (1/2 - beta) h''_n`.
    pub(crate) h_star: Vector3<f64>,
    /// The torque from t_n on (what a sample at t_n reports), and over the last step, N m.
    pub(crate) torque: f64,
    pub(crate) torque_step: f64,
    /// The force on a free hub's centre over the last step, N.
    pub(crate) force_step: [f64; 2],
    /// The torque's and force's work (J), their angular impulse about the origin (N m s) and the
    /// force's impulse (N s) since t = 0 ([`HubSample`]).
    work: f64,
    impulse: f64,
    force_impulse: [f64; 2],
}

impl<'a> HubState<'a> {
    /// At rest at the origin, turned by nothing yet.
    pub(crate) fn new(body: &'a HubBody) -> Self {
        HubState {
            body,
            mass: Vector3::from(body.mass_matrix()),
            moving: if body.floats() { &[0, 1, 2] } else { &[2] },
            h: Vector3::zeros(),
            h_previous: Vector3::zeros(),
            rate: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            h_star: Vector3::zeros(),
            torque: 0.0,
            torque_step: 0.0,
            force_step: [0.0; 2],
            work: 0.0,
            impulse: 0.0,
            force_impulse: [0.0; 2],
        }
    }

    /// The torque over the step to t, and its derivatives with respect to the hub's angle and
    /// rate: the given steps', constant over the step (their switches are on the grid); or the
    /// table's, or the servo's with the hub at theta, omega, at the step's equilibrium time t_alpha.
    pub(crate) fn torque_in_step(&self, t: f64, dt: f64, t_alpha: f64, theta: f64, omega: f64) -> (f64, f64, f64) {
        match &self.body.drive {
            HubDrive::Steps(steps) => (HubDrive::steps_torque(steps, t - 0.5 * dt), 0.0, 0.0),
            HubDrive::Table(table) => (table.value(t_alpha), 0.0, 0.0),
            HubDrive::Servo(servo) => servo.torque(t_alpha, theta, omega),
        }
    }

    /// The torque from t on, with the hub at its current state.
    pub(crate) fn torque_from(&self, t: f64, dt: f64) -> f64 {
        match &self.body.drive {
            HubDrive::Steps(steps) => HubDrive::steps_torque(steps, t + 0.5 * dt),
            HubDrive::Table(table) => table.value(t),
            HubDrive::Servo(servo) => servo.torque(t, self.h.z, self.rate.z).0,
        }
    }

    /// The hub's motion at h with rates `rate` and accelerations `acceleration`.
    pub(crate) fn instant(h: &Vector3<f64>, rate: &Vector3<f64>, acceleration: &Vector3<f64>) -> HubInstant {
        HubInstant {
            position: [h.x, h.y],
            velocity: [rate.x, rate.y],
            acceleration: [acceleration.x, acceleration.y],
            angle: h.z,
            omega: rate.z,
            omega_dot: acceleration.z,
        }
    }

    /// Its motion at t_n.
    pub(crate) fn now(&self) -> HubInstant {
        Self::instant(&self.h, &self.rate, &self.acceleration)
    }

    pub(crate) fn sample(&self) -> HubSample {
        HubSample {
            motion: self.now(),
            torque: self.torque,
            work: self.work,
            impulse: self.impulse,
            force_impulse: self.force_impulse,
        }
    }

    /// Newmark's predictor, and the iterate's start `h_{n+1} = h* + beta dt^2 h''_n`.
    pub(crate) fn predict(&mut self, scheme: TimeScheme, dt: f64) {
        let beta = scheme.beta;
        (self.h_star, _) = newmark_predictors(beta, scheme.gamma, dt, (self.h, self.rate, self.acceleration));
        self.h_previous = self.h;
        self.h = self.h_star + self.acceleration * (beta * dt * dt);
    }

    /// The iterate's rates and accelerations at t_{n+1}, Newmark's, from h_{n+1}.
    pub(crate) fn rates(&self, scheme: TimeScheme, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
        let acceleration = (self.h - self.h_star) / (scheme.beta * dt * dt);
        (self.rate + ((1.0 - scheme.gamma) * self.acceleration + scheme.gamma * acceleration) * dt, acceleration)
    }

    /// Ends the step at the converged h: its rates, and the drive's work and impulses over it
    /// (the torque and force of the step, at the mean rate and the mid-step centre).
    pub(crate) fn finish(&mut self, scheme: TimeScheme, dt: f64) {
        let (rate, acceleration) = self.rates(scheme, dt);
        let (f, mean, centre) = (self.force_step, (self.rate + rate) * 0.5, (self.h + self.h_previous) * 0.5);
        self.work += dt * (self.torque_step * mean.z + f[0] * mean.x + f[1] * mean.y);
        self.impulse += dt * (self.torque_step + centre.x * f[1] - centre.y * f[0]);
        self.force_impulse = [self.force_impulse[0] + dt * f[0], self.force_impulse[1] + dt * f[1]];
        (self.rate, self.acceleration) = (rate, acceleration);
    }

    /// The generalized force of the drive and of gravity on the body's own mass: `(m g + F, tau)`.
    pub(crate) fn applied(&self, torque: f64, force: [f64; 2], g: [f64; 2]) -> Vector3<f64> {
        Vector3::new(self.mass.x * g[0] + force[0], self.mass.y * g[1] + force[1], torque)
    }
}
