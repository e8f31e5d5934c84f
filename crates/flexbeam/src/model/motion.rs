//! The prescribed rigid-body motion of the hub and the load coefficients it produces.

use std::f64::consts::TAU;
use std::ops::{Index, IndexMut};
use std::sync::Arc;

use super::spline::CubicSpline;

/// One of the four terms of the inertia load `f(t) = sum_j c_j(t) f_j` (docs/design.md, "The
/// equations"): the coefficient `c_j` and its unit load `f_j`, geometric stiffness `K_Gj`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LoadTerm {
    /// `a_A1`: the hub point's acceleration along a1, m/s^2.
    HubX,
    /// `a_A2`: along a2, m/s^2.
    HubY,
    /// `omega'`, rad/s^2.
    SpinAcceleration,
    /// `omega^2`, rad^2/s^2.
    SpinSquared,
}

impl LoadTerm {
    /// In the order of `c = (a_A1, a_A2, omega', omega^2)`.
    pub const ALL: [LoadTerm; 4] = [LoadTerm::HubX, LoadTerm::HubY, LoadTerm::SpinAcceleration, LoadTerm::SpinSquared];
}

/// One value per load term, indexed by [`LoadTerm`]: the coefficients c, the unit loads f_j,
/// the geometric stiffnesses K_Gj, which terms a motion makes non-zero.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize)]
#[serde(transparent)]
pub struct PerTerm<T>(pub [T; 4]);

impl<T> PerTerm<T> {
    /// `f(j)` for every term j.
    pub fn from_fn(mut f: impl FnMut(LoadTerm) -> T) -> Self {
        PerTerm(LoadTerm::ALL.map(&mut f))
    }

    /// The values in the order of [`LoadTerm::ALL`].
    pub fn iter(&self) -> std::slice::Iter<'_, T> {
        self.0.iter()
    }

    /// `f` of each value.
    pub fn map<U>(&self, mut f: impl FnMut(&T) -> U) -> PerTerm<U> {
        PerTerm::from_fn(|j| f(&self[j]))
    }
}

impl<T> Index<LoadTerm> for PerTerm<T> {
    type Output = T;
    fn index(&self, j: LoadTerm) -> &T {
        &self.0[j as usize]
    }
}

impl<T> IndexMut<LoadTerm> for PerTerm<T> {
    fn index_mut(&mut self, j: LoadTerm) -> &mut T {
        &mut self.0[j as usize]
    }
}

/// Spin rate of the hub about a3.
#[derive(Clone, Debug, PartialEq)]
pub enum Spin {
    /// No rotation.
    None,
    /// omega = omega_s from t = 0 (an impulsive start).
    Constant { omega_s: f64 },
    /// Paper eq. 30: `omega = (omega_s / t_s) (t - t_s / (2 pi) sin(2 pi t / t_s))` up to t_s,
    /// omega_s after.
    SpinUp { omega_s: f64, t_s: f64 },
    /// Rest to rest through `angle` (rad) in t_s: `theta = angle (t/t_s - sin(2 pi t/t_s) / (2 pi))`
    /// up to t_s, `angle` after.
    Slew { angle: f64, t_s: f64 },
    /// A table interpolated by a C2 cubic spline.
    Table(Arc<SpinTable>),
}

/// A spin given as samples: of the angle (then `omega = s'`, `omega' = s''`) or of the rate
/// (then `omega' = s'` and the angle is the spline's integral from 0).
#[derive(Clone, Debug, PartialEq)]
pub enum SpinTable {
    /// theta(t), rad.
    Angle(CubicSpline),
    /// omega(t), rad/s.
    Rate(CubicSpline),
}

/// Translation of the hub point A*, in the inertial frame.
#[derive(Clone, Debug, PartialEq)]
pub enum HubTranslation {
    /// Velocity `V (t/t_s - sin(2 pi t/t_s) / (2 pi))` up to t_s, V after (the smooth ramp of
    /// eq. 30 applied to velocity). V in m/s, t_s in s.
    Ramp { velocity: [f64; 2], t_s: f64 },
    /// A constant acceleration from t = 0, m/s^2 (from rest).
    Accelerating { acceleration: [f64; 2] },
    /// Positions (x, y) of A*, m, as splines of a table; the position at t = 0 is the origin of
    /// the motion (only the displacement from it matters).
    Table(Arc<[CubicSpline; 2]>),
}

/// A hub with inertia of its own under its drive (`[hub]` with `profile = "torque"` or
/// `"servo"`): its angle is a degree of freedom, no longer prescribed, and so is its centre's
/// position where it floats free.
#[derive(Clone, Debug, PartialEq)]
pub struct HubBody {
    /// Polar moment of inertia about the hub centre, kg m^2 (the beams' comes on top).
    pub inertia: f64,
    pub pivot: Pivot,
    pub drive: HubDrive,
    /// The force on a free hub's centre, N, inertial axes (the hub's at t = 0), from the torque
    /// table's `force_x`, `force_y` (None: no force).
    pub force: Option<Arc<[CubicSpline; 2]>>,
}

/// What holds a hub body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pivot {
    /// It turns about its centre, held fixed (the origin of the hub frame).
    Fixed,
    /// It floats in the plane: its centre, where its own mass (kg) sits, translates freely.
    Free { mass: f64 },
}

impl HubBody {
    /// The body's own mass matrix in its coordinates (x, y, theta): `diag(m, m, J)` (m = 0
    /// about a fixed pivot, whose reaction holds x and y).
    pub fn mass_matrix(&self) -> [f64; 3] {
        let m = self.free_mass().unwrap_or(0.0);
        [m, m, self.inertia]
    }

    /// A free hub's own mass, kg (None about a fixed pivot).
    pub fn free_mass(&self) -> Option<f64> {
        match self.pivot {
            Pivot::Fixed => None,
            Pivot::Free { mass } => Some(mass),
        }
    }

    /// The force on its centre at t, N.
    pub fn force_at(&self, t: f64) -> [f64; 2] {
        self.force.as_ref().map_or([0.0, 0.0], |f| [f[0].value(t), f[1].value(t)])
    }

    /// Whether its centre translates.
    pub fn floats(&self) -> bool {
        self.free_mass().is_some()
    }
}

/// What turns a hub body.
#[derive(Clone, Debug, PartialEq)]
pub enum HubDrive {
    /// A torque given in time: `(t, torque)`, s and N m, times ascending, each held from its time
    /// to the next one's (none before the first).
    Steps(Vec<(f64, f64)>),
    /// A torque table (`file` with columns t, torque), interpolated by a C2 cubic spline, N m.
    Table(Arc<CubicSpline>),
    /// A servo tracking a reference motion ([`Servo`]).
    Servo(Servo),
}

/// A PD servo: `tau = kp (theta_r - theta) + kd (omega_r - omega)`, clipped to `+-limit`, with
/// the reference angle `theta_r` counted from its value at t = 0 (where the hub starts).
#[derive(Clone, Debug, PartialEq)]
pub struct Servo {
    /// N m / rad and N m s / rad.
    pub kp: f64,
    pub kd: f64,
    /// N m (None: no saturation).
    pub limit: Option<f64>,
    pub reference: Spin,
}

impl Servo {
    /// The reference angle (from its value at t = 0) and rate at t.
    pub fn reference(&self, t: f64) -> (f64, f64) {
        (self.reference.angle(t) - self.reference.angle(0.0), self.reference.rate(t))
    }

    /// The servo's torque at t with the hub at angle theta and rate omega, and its derivatives
    /// with respect to them (zero where it saturates).
    pub fn torque(&self, t: f64, theta: f64, omega: f64) -> (f64, f64, f64) {
        let (theta_r, omega_r) = self.reference(t);
        let tau = self.kp * (theta_r - theta) + self.kd * (omega_r - omega);
        match self.limit {
            Some(limit) if tau.abs() > limit => (limit.copysign(tau), 0.0, 0.0),
            _ => (tau, -self.kp, -self.kd),
        }
    }
}

impl HubDrive {
    /// The given torque at t, N m (a servo's depends on the state: [`Servo::torque`]).
    pub fn steps_torque(steps: &[(f64, f64)], t: f64) -> f64 {
        steps.iter().take_while(|(from, _)| *from <= t).last().map_or(0.0, |(_, tau)| *tau)
    }

    /// Whether the torque switches at the grid time t of step dt (within half a step of it; the
    /// scenario puts every switch on the grid). A table's or a servo's torque has no switches.
    pub fn switches_at(&self, t: f64, dt: f64) -> bool {
        match self {
            HubDrive::Steps(steps) => steps.iter().any(|(from, _)| (from - t).abs() < 0.5 * dt),
            HubDrive::Table(_) | HubDrive::Servo(_) => false,
        }
    }
}

/// The whole prescribed motion, and the uniform gravity the structure moves in: everything the
/// inertia loads come from. In the hub frame gravity loads the structure exactly as an
/// acceleration `-g` of the hub point does, so it enters the equations through the hub-point
/// load terms (and their geometric stiffness).
#[derive(Clone, Debug, PartialEq)]
pub struct HubMotion {
    pub spin: Spin,
    pub translation: Option<HubTranslation>,
    /// g, inertial frame, m/s^2 (`[0, 0]`: none).
    pub gravity: [f64; 2],
}

/// What the equations of motion need at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionState {
    /// omega, rad/s.
    pub omega: f64,
    /// `c = (a_A1 - g_1, a_A2 - g_2, omega', omega^2)`: hub-point acceleration less gravity, in hub
    /// components (m/s^2), angular acceleration (rad/s^2) and the square of the spin rate
    /// (rad^2/s^2).
    pub c: PerTerm<f64>,
}

impl Spin {
    /// omega(t), rad/s.
    pub fn rate(&self, t: f64) -> f64 {
        match self {
            Spin::None => 0.0,
            Spin::Constant { omega_s } => *omega_s,
            &Spin::SpinUp { omega_s, t_s } if t < t_s => omega_s / t_s * (t - t_s / TAU * (TAU * t / t_s).sin()),
            Spin::SpinUp { omega_s, .. } => *omega_s,
            &Spin::Slew { angle, t_s } if t < t_s => angle / t_s * (1.0 - (TAU * t / t_s).cos()),
            Spin::Slew { .. } => 0.0,
            Spin::Table(table) => match table.as_ref() {
                SpinTable::Angle(s) => s.derivative(t),
                SpinTable::Rate(s) => s.value(t),
            },
        }
    }

    /// omega'(t), rad/s^2 (exactly zero once the spin is steady).
    pub fn acceleration(&self, t: f64) -> f64 {
        match self {
            &Spin::SpinUp { omega_s, t_s } if t < t_s => omega_s / t_s * (1.0 - (TAU * t / t_s).cos()),
            &Spin::Slew { angle, t_s } if t < t_s => angle * TAU / (t_s * t_s) * (TAU * t / t_s).sin(),
            Spin::Table(table) => match table.as_ref() {
                SpinTable::Angle(s) => s.second_derivative(t),
                SpinTable::Rate(s) => s.derivative(t),
            },
            _ => 0.0,
        }
    }

    /// Hub rotation angle theta(t), rad: `integral omega dt`, or the table's angle.
    pub fn angle(&self, t: f64) -> f64 {
        match self {
            Spin::None => 0.0,
            Spin::Constant { omega_s } => omega_s * t,
            &Spin::SpinUp { omega_s, t_s } if t < t_s => {
                let k = t_s / TAU;
                omega_s / t_s * (0.5 * t * t + k * k * ((TAU * t / t_s).cos() - 1.0))
            }
            Spin::SpinUp { omega_s, t_s } => omega_s * (0.5 * t_s + (t - t_s)),
            &Spin::Slew { angle, t_s } if t < t_s => angle * (t / t_s - (TAU * t / t_s).sin() / TAU),
            Spin::Slew { angle, .. } => *angle,
            Spin::Table(table) => match table.as_ref() {
                SpinTable::Angle(s) => s.value(t),
                SpinTable::Rate(s) => s.integral(t),
            },
        }
    }

    /// The largest spin rate reached, rad/s.
    pub fn peak_rate(&self) -> f64 {
        match self {
            Spin::None => 0.0,
            Spin::Constant { omega_s } | Spin::SpinUp { omega_s, .. } => omega_s.abs(),
            Spin::Slew { angle, t_s } => 2.0 * angle.abs() / t_s,
            Spin::Table(table) => match table.as_ref() {
                SpinTable::Rate(s) => s.max_abs(),
                // omega = s' is quadratic on each piece: its peak is at a sample or where s'' = 0.
                SpinTable::Angle(s) => peak_of(s, |t| s.derivative(t)),
            },
        }
    }

    /// The largest angular acceleration |omega'| reached, rad/s^2.
    pub(crate) fn peak_acceleration(&self) -> f64 {
        match self {
            Spin::SpinUp { omega_s, t_s } => 2.0 * omega_s.abs() / t_s,
            Spin::Slew { angle, t_s } => TAU * angle.abs() / (t_s * t_s),
            Spin::Table(table) => match table.as_ref() {
                // Piecewise linear: its peak is at a sample.
                SpinTable::Angle(s) => peak_of(s, |t| s.second_derivative(t)),
                SpinTable::Rate(s) => peak_of(s, |t| s.derivative(t)),
            },
            Spin::None | Spin::Constant { .. } => 0.0,
        }
    }

    /// Does the spin rate change over the run?
    pub fn accelerates(&self) -> bool {
        !matches!(self, Spin::None | Spin::Constant { .. })
    }
}

/// The largest `|f|` over a spline's table, from f at each sample and at eight points inside
/// each interval (exact for the piecewise-linear `s''`; for the piecewise-quadratic `s'`, within
/// a small fraction of its variation over one interval).
fn peak_of(s: &CubicSpline, f: impl Fn(f64) -> f64) -> f64 {
    let t = s.times();
    let mut peak = f(t[0]).abs();
    for w in t.windows(2) {
        for k in 1..=8 {
            peak = peak.max(f(w[0] + (w[1] - w[0]) * k as f64 / 8.0).abs());
        }
    }
    peak
}

impl HubTranslation {
    /// Inertial acceleration of A*, m/s^2.
    pub fn acceleration(&self, t: f64) -> [f64; 2] {
        match self {
            &HubTranslation::Ramp { velocity, t_s } if t < t_s => {
                let k = (1.0 - (TAU * t / t_s).cos()) / t_s;
                [k * velocity[0], k * velocity[1]]
            }
            HubTranslation::Ramp { .. } => [0.0, 0.0],
            HubTranslation::Accelerating { acceleration } => *acceleration,
            HubTranslation::Table(xy) => [xy[0].second_derivative(t), xy[1].second_derivative(t)],
        }
    }

    /// Inertial velocity of A*, m/s.
    pub fn velocity(&self, t: f64) -> [f64; 2] {
        let shape = match self {
            &HubTranslation::Ramp { velocity, t_s } => {
                let shape = if t < t_s { t / t_s - (TAU * t / t_s).sin() / TAU } else { 1.0 };
                return [velocity[0] * shape, velocity[1] * shape];
            }
            HubTranslation::Accelerating { acceleration } => return [acceleration[0] * t, acceleration[1] * t],
            HubTranslation::Table(xy) => xy,
        };
        [shape[0].derivative(t), shape[1].derivative(t)]
    }

    /// Inertial displacement of A* from its position at t = 0, m.
    pub fn position(&self, t: f64) -> [f64; 2] {
        let (direction, shape) = match self {
            &HubTranslation::Ramp { velocity, t_s } => {
                let k = t_s / TAU;
                let shape = if t < t_s {
                    t * t / (2.0 * t_s) + k * k / t_s * ((t / k).cos() - 1.0)
                } else {
                    0.5 * t_s + (t - t_s)
                };
                (velocity, shape)
            }
            HubTranslation::Accelerating { acceleration } => (*acceleration, 0.5 * t * t),
            HubTranslation::Table(xy) => return [xy[0].value(t) - xy[0].value(0.0), xy[1].value(t) - xy[1].value(0.0)],
        };
        [direction[0] * shape, direction[1] * shape]
    }

    /// The largest acceleration of A* reached, m/s^2.
    pub(crate) fn peak_acceleration(&self) -> f64 {
        match self {
            HubTranslation::Ramp { velocity, t_s } => velocity[0].hypot(velocity[1]) * 2.0 / t_s,
            HubTranslation::Accelerating { acceleration } => acceleration[0].hypot(acceleration[1]),
            HubTranslation::Table(xy) => {
                peak_of(&xy[0], |t| xy[0].second_derivative(t).hypot(xy[1].second_derivative(t)))
            }
        }
    }

    /// Does the hub point accelerate at all?
    pub(crate) fn is_moving(&self) -> bool {
        match self {
            HubTranslation::Ramp { velocity, .. } => *velocity != [0.0, 0.0],
            HubTranslation::Accelerating { acceleration } => *acceleration != [0.0, 0.0],
            HubTranslation::Table(_) => self.peak_acceleration() > 0.0,
        }
    }
}

impl HubMotion {
    /// A motion without gravity.
    pub fn new(spin: Spin, translation: Option<HubTranslation>) -> HubMotion {
        HubMotion { spin, translation, gravity: [0.0, 0.0] }
    }

    /// Inertial displacement of A* from t = 0, m.
    pub fn hub_position(&self, t: f64) -> [f64; 2] {
        self.translation.as_ref().map_or([0.0, 0.0], |tr| tr.position(t))
    }

    /// Inertial velocity of A*, m/s.
    pub(crate) fn hub_velocity(&self, t: f64) -> [f64; 2] {
        self.translation.as_ref().map_or([0.0, 0.0], |tr| tr.velocity(t))
    }

    /// Inertial acceleration of A*, m/s^2.
    pub fn hub_acceleration(&self, t: f64) -> [f64; 2] {
        self.translation.as_ref().map_or([0.0, 0.0], |tr| tr.acceleration(t))
    }

    /// `a_A - g` in hub components at time t: the inertial vector rotated by minus the hub angle,
    /// which equals docs/design.md's `a_A = (V1' - omega V2, V2' + omega V1)` less gravity.
    pub(crate) fn apparent_acceleration(&self, t: f64) -> [f64; 2] {
        let a = self.hub_acceleration(t);
        let a = [a[0] - self.gravity[0], a[1] - self.gravity[1]];
        if a == [0.0, 0.0] {
            return a;
        }
        let (s, c) = self.spin.angle(t).sin_cos();
        [c * a[0] + s * a[1], -s * a[0] + c * a[1]]
    }

    /// omega and the load coefficients at time t.
    pub fn state(&self, t: f64) -> MotionState {
        let omega = self.spin.rate(t);
        let a = self.apparent_acceleration(t);
        MotionState { omega, c: PerTerm([a[0], a[1], self.spin.acceleration(t), omega * omega]) }
    }

    /// Which load coefficients `c_j` this motion can make non-zero.
    pub(crate) fn active_loads(&self) -> PerTerm<bool> {
        let translating = self.translation.as_ref().is_some_and(|t| t.is_moving()) || self.gravity != [0.0, 0.0];
        let spinning = self.spin.peak_rate() != 0.0;
        PerTerm([translating, translating, self.spin.accelerates() && spinning, spinning])
    }

    /// The largest inertia load per unit mass at distance `reach` from the hub point, m/s^2.
    pub fn peak_load(&self, reach: f64) -> f64 {
        let w = self.spin.peak_rate();
        let hub = self.translation.as_ref().map_or(0.0, |t| t.peak_acceleration());
        (w * w + self.spin.peak_acceleration()) * reach + hub + self.gravity[0].hypot(self.gravity[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spin_up_rate_and_angle_are_consistent() {
        let spin = Spin::SpinUp { omega_s: 6.0, t_s: 15.0 };
        assert_eq!(spin.rate(0.0), 0.0);
        assert!((spin.rate(15.0) - 6.0).abs() < 1e-12);
        assert_eq!(spin.rate(20.0), 6.0);
        assert_eq!(spin.acceleration(15.0), 0.0);
        // Finite differences of the angle and rate.
        for t in [1.0, 7.5, 14.0, 16.0] {
            let h = 1e-5;
            let d_angle = (spin.angle(t + h) - spin.angle(t - h)) / (2.0 * h);
            let d_rate = (spin.rate(t + h) - spin.rate(t - h)) / (2.0 * h);
            assert!((d_angle - spin.rate(t)).abs() < 1e-8, "t={t}");
            assert!((d_rate - spin.acceleration(t)).abs() < 1e-8, "t={t}");
        }
        assert!((spin.angle(15.0) - 45.0).abs() < 1e-12);
    }

    #[test]
    fn hub_acceleration_rotates_into_the_hub_frame() {
        let motion = HubMotion::new(
            Spin::Constant { omega_s: 1.0 },
            Some(HubTranslation::Ramp { velocity: [0.0, 5.0], t_s: 5.0 }),
        );
        let t = 2.5; // peak of the ramp acceleration, 2 V / t_s = 2 m/s^2, inertial a2
        let c = motion.state(t).c;
        let angle: f64 = 2.5;
        assert!((c[LoadTerm::HubX] - 2.0 * angle.sin()).abs() < 1e-12);
        assert!((c[LoadTerm::HubY] - 2.0 * angle.cos()).abs() < 1e-12);
        assert_eq!(c[LoadTerm::SpinSquared], 1.0);
        // Position is the integral of the velocity ramp: V t_s / 2 at t_s.
        let ramp = motion.translation.clone().unwrap();
        assert!((ramp.position(5.0)[1] - 12.5).abs() < 1e-12);
        let h = 1e-4;
        let v = (ramp.position(2.5 + h)[1] - ramp.position(2.5 - h)[1]) / (2.0 * h);
        assert!((v - 5.0 * (0.5 - (std::f64::consts::PI).sin() / TAU)).abs() < 1e-6);
    }

    /// The slew is rest to rest: angle, rate and acceleration consistent, the rate peaking at
    /// 2 Theta / t_s half-way, everything at rest after t_s.
    #[test]
    fn slew_is_rest_to_rest() {
        let spin = Spin::Slew { angle: 1.5, t_s: 4.0 };
        assert_eq!((spin.rate(0.0), spin.acceleration(0.0)), (0.0, 0.0));
        assert!((spin.angle(4.0) - 1.5).abs() < 1e-15 && spin.angle(9.0) == 1.5);
        assert!((spin.rate(2.0) - spin.peak_rate()).abs() < 1e-15 && (spin.peak_rate() - 0.75).abs() < 1e-15);
        assert!((spin.acceleration(1.0) - spin.peak_acceleration()).abs() < 1e-12);
        assert_eq!((spin.rate(5.0), spin.acceleration(5.0)), (0.0, 0.0));
        for t in [0.5, 1.7, 3.9] {
            let h = 1e-5;
            assert!(((spin.angle(t + h) - spin.angle(t - h)) / (2.0 * h) - spin.rate(t)).abs() < 1e-9, "t={t}");
            assert!(((spin.rate(t + h) - spin.rate(t - h)) / (2.0 * h) - spin.acceleration(t)).abs() < 1e-9, "t={t}");
        }
    }

    /// `(f(t + h) - f(t - h)) / 2h`.
    fn central_difference(f: impl Fn(f64) -> f64, t: f64) -> f64 {
        let h = 1e-5;
        (f(t + h) - f(t - h)) / (2.0 * h)
    }

    /// The largest `|f|` on 200 001 evenly spaced instants of `[0, end]`.
    fn sampled_peak(f: impl Fn(f64) -> f64, end: f64) -> f64 {
        (0..=200_000).map(|k| f(end * k as f64 / 200_000.0).abs()).fold(0.0, f64::max)
    }

    /// A table of samples every 0.5 s over 10 s, of `y(t)`.
    fn table(y: impl Fn(f64) -> f64) -> CubicSpline {
        let t: Vec<f64> = (0..=20).map(|k| 0.5 * k as f64).collect();
        CubicSpline::new(t.clone(), t.iter().map(|&t| y(t)).collect())
    }

    /// Every spin profile's rate is its angle's derivative and its acceleration its rate's, its
    /// peaks are the largest values its own functions reach (sampled densely), and it says whether
    /// it accelerates: the closed forms, and the tables (of the angle, whose rate is the spline's
    /// derivative, and of the rate, whose angle is the spline's integral).
    #[test]
    fn every_spin_profile_is_consistent_with_its_own_peaks_and_derivatives() {
        let angle_table = Spin::Table(Arc::new(SpinTable::Angle(table(|t| 0.3 * t + (0.8 * t).sin()))));
        let rate_table = Spin::Table(Arc::new(SpinTable::Rate(table(|t| 2.0 * (0.6 * t).sin() - 0.5))));
        // The peaks are exact but where `peak_of` samples a piecewise-quadratic function (nine
        // points of each interval): there it may fall short of the largest value, never exceed it.
        let (exact, quadratic) = (1e-8, 1e-2);
        let cases = [
            (Spin::None, 10.0, false, [exact; 2]),
            (Spin::Constant { omega_s: -1.5 }, 10.0, false, [exact; 2]),
            (Spin::SpinUp { omega_s: -4.0, t_s: 6.0 }, 9.0, true, [exact; 2]),
            (Spin::Slew { angle: -2.0, t_s: 5.0 }, 8.0, true, [exact; 2]),
            (angle_table, 10.0, true, [quadratic, exact]),
            (rate_table, 10.0, true, [exact, quadratic]),
        ];
        for (spin, end, accelerates, tolerances) in cases {
            assert_eq!(spin.accelerates(), accelerates, "{spin:?}");
            for t in [0.3, 2.7, 4.9, 7.3] {
                assert!(
                    (central_difference(|t| spin.angle(t), t) - spin.rate(t)).abs() < 1e-7,
                    "{spin:?}: omega at {t}"
                );
                assert!(
                    (central_difference(|t| spin.rate(t), t) - spin.acceleration(t)).abs() < 1e-7,
                    "{spin:?}: omega' at {t}"
                );
            }
            for (peak, sampled, what, tolerance) in [
                (spin.peak_rate(), sampled_peak(|t| spin.rate(t), end), "rate", tolerances[0]),
                (spin.peak_acceleration(), sampled_peak(|t| spin.acceleration(t), end), "acceleration", tolerances[1]),
            ] {
                assert!(
                    peak <= sampled * (1.0 + 1e-8) + 1e-12 && peak >= sampled * (1.0 - tolerance),
                    "{spin:?}: peak {what} {peak} vs sampled {sampled}"
                );
            }
        }
    }

    /// Every hub translation's velocity is its position's derivative and its acceleration its
    /// velocity's, it starts at the origin, its peak acceleration is the largest its own function
    /// reaches, and it accelerates unless it is still or glides at a constant velocity (a table
    /// of positions linear in t, whose spline is exactly linear: no inertia load to model).
    #[test]
    fn every_hub_translation_is_consistent_with_its_own_peak_and_derivatives() {
        let xy = Arc::new([table(|t| 1.0 + 0.2 * t * t - 0.01 * t * t * t), table(|t| (0.7 * t).cos())]);
        let glide = Arc::new([table(|t| 0.5 + 3.0 * t), table(|t| -2.0 * t)]);
        let cases = [
            (HubTranslation::Ramp { velocity: [2.0, -3.0], t_s: 4.0 }, true),
            (HubTranslation::Ramp { velocity: [0.0, 0.0], t_s: 4.0 }, false),
            (HubTranslation::Accelerating { acceleration: [-0.5, 1.5] }, true),
            (HubTranslation::Accelerating { acceleration: [0.0, 0.0] }, false),
            (HubTranslation::Table(xy), true),
            (HubTranslation::Table(glide), false),
        ];
        for (translation, moving) in cases {
            assert_eq!(translation.is_moving(), moving, "{translation:?}");
            assert_eq!(translation.position(0.0), [0.0, 0.0], "{translation:?}");
            for t in [0.3, 2.1, 3.9, 6.5] {
                for i in 0..2 {
                    let v = central_difference(|t| translation.position(t)[i], t);
                    assert!((v - translation.velocity(t)[i]).abs() < 1e-7, "{translation:?}: velocity {i} at {t}");
                    let a = central_difference(|t| translation.velocity(t)[i], t);
                    assert!(
                        (a - translation.acceleration(t)[i]).abs() < 1e-7,
                        "{translation:?}: acceleration {i} at {t}"
                    );
                }
            }
            // Exact for the table too: `|a|^2` is convex on each interval (a is linear there),
            // so its peak is at a sample.
            let (peak, sampled) = (
                translation.peak_acceleration(),
                sampled_peak(|t| translation.acceleration(t)[0].hypot(translation.acceleration(t)[1]), 10.0),
            );
            assert!((peak - sampled).abs() <= 1e-8 * sampled, "{translation:?}: peak {peak} vs sampled {sampled}");
        }
    }

    /// The load bound adds the peaks: `(omega_max^2 + omega'_max) reach + |a_A|_max + |g|`; and a
    /// motion's active terms are those it can make non-zero.
    #[test]
    fn the_peak_load_adds_the_peaks_of_every_term() {
        let mut motion = HubMotion::new(
            Spin::SpinUp { omega_s: 3.0, t_s: 2.0 },
            Some(HubTranslation::Ramp { velocity: [3.0, 4.0], t_s: 5.0 }),
        );
        motion.gravity = [0.0, -9.81];
        // omega_max = 3, omega'_max = 2 omega_s / t_s = 3, |a_A|_max = 2 |V| / t_s = 2.
        assert!(
            (motion.peak_load(10.0) - ((9.0 + 3.0) * 10.0 + 2.0 + 9.81)).abs() < 1e-12,
            "{}",
            motion.peak_load(10.0)
        );
        assert_eq!(motion.active_loads(), PerTerm([true, true, true, true]));
        let still = HubMotion::new(
            Spin::Constant { omega_s: 2.0 },
            Some(HubTranslation::Accelerating { acceleration: [0.0, 0.0] }),
        );
        assert_eq!(still.peak_load(10.0), 40.0);
        assert_eq!(still.active_loads(), PerTerm([false, false, false, true]));
        let fixed = HubMotion::new(Spin::None, None);
        assert_eq!((fixed.peak_load(10.0), fixed.active_loads()), (0.0, PerTerm([false; 4])));
        // A slew accelerates as it spins.
        assert_eq!(
            HubMotion::new(Spin::Slew { angle: 1.0, t_s: 2.0 }, None).active_loads(),
            PerTerm([false, false, true, true])
        );
    }

    /// Gravity loads the structure as the hub point accelerating by -g, turned into the hub frame.
    #[test]
    fn gravity_enters_as_minus_a_hub_acceleration() {
        let mut motion = HubMotion::new(Spin::Slew { angle: std::f64::consts::FRAC_PI_2, t_s: 2.0 }, None);
        motion.gravity = [0.0, -9.81];
        assert_eq!(motion.state(0.0).c[LoadTerm::HubY], 9.81);
        // Turned upright, gravity points along -a1: c = (a_A - g) in hub components = (9.81, 0).
        let c = motion.state(3.0).c;
        assert!((c[LoadTerm::HubX] - 9.81).abs() < 1e-12 && c[LoadTerm::HubY].abs() < 1e-12);
        assert!(motion.active_loads()[LoadTerm::HubX]);
        // A slanted gravity: a_A - g = (-2, 9.81) inertially, turned by minus a quarter turn.
        motion.gravity = [2.0, -9.81];
        assert_eq!((motion.state(0.0).c[LoadTerm::HubX], motion.state(0.0).c[LoadTerm::HubY]), (-2.0, 9.81));
        let c = motion.state(3.0).c;
        assert!((c[LoadTerm::HubX] - 9.81).abs() < 1e-12 && (c[LoadTerm::HubY] - 2.0).abs() < 1e-12, "{c:?}");
    }
}
