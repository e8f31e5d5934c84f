//! A geometrically nonlinear reference model of the same scene: corotational Euler-Bernoulli
//! frame elements in the inertial frame, the root node driven by the prescribed hub motion, and
//! generalized-alpha (its internal forces blended; or the trapezoidal rule) with modified Newton iterations
//! at every step, on a factorised tangent held while it converges and turned with the nodes.
//!
//! Element (Crisfield; Battini's 2D corotational beam): with the current chord length `l_n` and
//! angle `beta`, the rigid rotation is `alpha = beta - beta_0`, and the local deformations are the
//! stretch `u_l = l_n - l_0` and the end rotations `theta_i,l = theta_i - alpha`. A linear beam in
//! the corotated frame gives `N = EA u_l / l_0` and `(M1, M2) = EI / l_0 [[4, 2], [2, 4]] theta_l`.
//! Large rotations live in the corotation, so the motion-induced stiffening comes out of the
//! geometry: there is no stiffening switch.
//!
//! Inertia ([`Inertia`]): by default that of the element's own displacement field in the
//! corotated frame, axial linear and transverse the Hermite cubic of the local end rotations
//! (as Le, Battini & Hjiaj 2011, Comput. Mech. 48, do for 2D corotational beams). A point at
//! `xi = s / l_0` is at `r = p1 + xi (p2 - p1) + w(xi) n`, `w = l_0 (H2(xi) theta_1,l +
//! H4(xi) theta_2,l)`, n the chord's normal; the kinetic energy `1/2 int rho |r'|^2 ds` is
//! integrated by three Gauss points (exact to degree 5: enough for a cubic element to keep its
//! fourth order, and 8-10 % faster than the four that are exact for it), each a particle of mass
//! `rho l_0 w_g` whose acceleration `r'' = J d'' + h(d')` (`J = dr/dd`, h its velocity-quadratic
//! part) is exact, so the inertia force `sum m_g J^T r''` is the Lagrangian one of that field. At
//! small deflections it is the consistent cubic mass of the linear models. The older choice, the
//! consistent mass of linearly interpolated translations (as the Exudyn references' element),
//! is kept as [`Inertia::Linear`] for comparison. The nodal unknowns are displacements from the
//! undeformed configuration in the inertial frame, (u_x, u_y, theta).

use std::f64::consts::TAU;

use nalgebra::{Matrix2x6, Matrix3, Matrix6, Matrix6x3, Vector2, Vector3, Vector6};

use crate::fe::assembly::{global_matrix, scatter_matrix, scatter_vector};
use crate::fe::damping::Rayleigh;
use crate::fe::element::{GAUSS_2, GAUSS_3};
use crate::model::motion::{HubBody, HubMotion, MotionState, PerTerm};
use crate::model::structure::{Structure, NODE_DOFS};
use crate::solve::linalg::BandMatrix;

/// Newton's iteration has converged when the correction is below this, relative to the
/// structure's size (m) for displacements and to 1 rad for rotations.
pub const NEWTON_TOLERANCE: f64 = 1e-11;
/// Iterations allowed per step before the step is declared failed.
pub const NEWTON_MAX_ITERATIONS: usize = 25;
/// The time loop keeps its factorised tangent (modified Newton) while each correction is at most
/// this fraction of the one before; the tangent is formed afresh at the next iteration otherwise.
pub(crate) const HELD_TANGENT_CONTRACTION: f64 = 0.03;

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
    /// Its nodes and their DOFs (None: clamped), read at every evaluation.
    nodes: [usize; 2],
    dofs: [Option<usize>; 6],
}

/// Wraps an angle into [-pi, pi]: `a - 2 pi round(a / 2 pi)` (the nodal rotations of a spinning
/// structure grow without bound; the local ones it is used for are small).
fn wrap(a: f64) -> f64 {
    a - TAU * round(a / TAU)
}

/// x rounded to the nearest whole number (ties to even) for |x| < 2^51, by adding and taking off
/// 1.5 2^52, where f64 has no fraction bits left: `f64::round` is a library call on the baseline
/// x86-64, and it was 3 % of a nonlinear run (BENCHMARKS.md). Larger |x| are whole already.
fn round(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    if x.abs() < 2_251_799_813_685_248.0 {
        (x + SHIFT) - SHIFT
    } else {
        x
    }
}

/// One element's corotated deformation at a displacement: what its internal force and its tangent
/// are made of (see [`Corotational::deform`]).
struct Deformation {
    /// The chord's length l_n (m).
    ln: f64,
    /// `r = dl_n/dd`, `z` (`l_n dbeta/dd = -z`), and `b_i = e_theta_i - z / l_n`, the derivatives of
    /// the local end rotations.
    r: Vector6<f64>,
    z: Vector6<f64>,
    b1: Vector6<f64>,
    b2: Vector6<f64>,
    /// The axial force N (N) and the end moments with the shallow-arch terms, f1 and f2 (N m).
    n: f64,
    f1: f64,
    f2: f64,
    /// `d eps / dd`.
    strain: Vector6<f64>,
    /// The local end rotations (rad).
    t1: f64,
    t2: f64,
}

impl Corotational {
    /// Whether a node is clamped to the hub (the elements a hub body's equation reads).
    fn is_clamped(&self) -> bool {
        self.dofs.iter().any(Option::is_none)
    }

    /// The deformation at the nodes' undeformed positions `x1`, `x2` and displacements
    /// `d = (u1x, u1y, theta1, u2x, u2y, theta2)`.
    fn deform(&self, x1: [f64; 2], x2: [f64; 2], d: &Vector6<f64>) -> Deformation {
        let dx = x2[0] + d[3] - x1[0] - d[0];
        let dy = x2[1] + d[4] - x1[1] - d[1];
        let ln = (dx * dx + dy * dy).sqrt();
        let (c, s) = (dx / ln, dy / ln);
        let alpha = dy.atan2(dx) - self.angle;
        let (t1, t2) = (wrap(d[2] - alpha), wrap(d[5] - alpha));
        let l0 = self.length;
        // Shallow-arch local strain (Battini): the chord's stretch plus the mean of w'^2 / 2 over
        // the local cubic, eps = u_l / l_0 + (2 t1^2 - t1 t2 + 2 t2^2) / 30, so the axial force
        // also acts on the element's own bending (its geometric stiffness), not only on the chord.
        let eps = (ln - l0) / l0 + (2.0 * t1 * t1 - t1 * t2 + 2.0 * t2 * t2) / 30.0;
        let n = self.ea * eps;
        let k = self.ei / l0;
        let (g1, g2) = ((4.0 * t1 - t2) / 30.0, (4.0 * t2 - t1) / 30.0);
        let (f1, f2) = (k * (4.0 * t1 + 2.0 * t2) + n * l0 * g1, k * (2.0 * t1 + 4.0 * t2) + n * l0 * g2);
        let r = Vector6::new(-c, -s, 0.0, c, s, 0.0);
        let z = Vector6::new(s, -c, 0.0, -s, c, 0.0);
        let mut b1 = -z / ln;
        b1[2] += 1.0;
        let mut b2 = -z / ln;
        b2[5] += 1.0;
        let strain = r / l0 + b1 * g1 + b2 * g2;
        Deformation { ln, r, z, b1, b2, n, f1, f2, strain, t1, t2 }
    }

    /// The strain energy `EA l_0 eps^2 / 2 + (EI / l_0) (2 t1^2 + 2 t1 t2 + 2 t2^2)`, J.
    fn energy(&self, def: &Deformation) -> f64 {
        let eps = def.n / self.ea;
        let (t1, t2) = (def.t1, def.t2);
        0.5 * self.ea * self.length * eps * eps + self.ei / self.length * 2.0 * (t1 * t1 + t1 * t2 + t2 * t2)
    }

    /// The internal force `r N + b1 f1 + b2 f2`, with, given `damping = (beta, v)`, the
    /// stiffness-proportional damping of the corotated deformation rates, `beta B^T K_l B v`
    /// ([`Corotational::material`]).
    fn force(&self, def: &Deformation, damping: Option<(f64, &Vector6<f64>)>) -> Vector6<f64> {
        let mut force = def.r * def.n + def.b1 * def.f1 + def.b2 * def.f2;
        if let Some((beta, v)) = damping.filter(|(beta, _)| *beta != 0.0) {
            force += self.material(def) * (beta * v);
        }
        force
    }

    /// The material stiffness `B^T K_l B = EA l_0 eps' eps'^T + EI / l_0 (4 b1 b1^T + 2 (b1 b2^T +
    /// b2 b1^T) + 4 b2 b2^T)` (B the rows r, b1, b2 that map nodal rates to the rates of the
    /// stretch and of the local end rotations; K_l the local stiffness).
    fn material(&self, def: &Deformation) -> Matrix6<f64> {
        let Deformation { b1, b2, strain, .. } = def;
        (strain * strain.transpose()) * (self.ea * self.length)
            + (b1 * b1.transpose() * 4.0
                + (b1 * b2.transpose() + b2 * b1.transpose()) * 2.0
                + b2 * b2.transpose() * 4.0)
                * (self.ei / self.length)
    }

    /// The tangent stiffness: the material one plus the geometric terms of the shallow-arch
    /// strain and of the chord's rotation.
    fn tangent(&self, def: &Deformation, material: &Matrix6<f64>) -> Matrix6<f64> {
        let Deformation { ln, r, z, b1, b2, n, f1, f2, .. } = def;
        material
            + (b1 * b1.transpose() * 4.0 - (b1 * b2.transpose() + b2 * b1.transpose()) + b2 * b2.transpose() * 4.0)
                * (n * self.length / 30.0)
            + (z * z.transpose()) * (n / ln)
            + (r * z.transpose() + z * r.transpose()) * ((f1 + f2) / (ln * ln))
    }

    /// Internal force and tangent stiffness at displacements `d`; with `damping = (beta, v)`, the
    /// force also holds the damping of the corotated deformation rates and the third matrix is
    /// its derivative with respect to v, `beta B^T K_l B` (zero without damping).
    fn force_and_tangent(
        &self,
        x1: [f64; 2],
        x2: [f64; 2],
        d: &Vector6<f64>,
        damping: Option<(f64, &Vector6<f64>)>,
    ) -> (Vector6<f64>, Matrix6<f64>, Matrix6<f64>) {
        let def = self.deform(x1, x2, d);
        let material = self.material(&def);
        let tangent = self.tangent(&def, &material);
        let mut force = self.force(&def, None);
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

/// How the nonlinear model's beams carry inertia.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Inertia {
    /// The element's cubic transverse field in the corotated frame (converges as the linear
    /// models do).
    #[default]
    Cubic,
    /// Linearly interpolated translations, no rotary inertia of the beams (the Exudyn
    /// references' element; converges as h^2).
    Linear,
}

/// One Gauss point of an element as a particle: its mass (kg), position (m), `J = dr/dd` and
/// the part of its acceleration that does not multiply `d''` (m/s^2). J is kept factored,
/// `J = P_xi + e along^T + n slope^T` (P_xi the linear interpolation of the nodes' translations),
/// so that `J x` and `J^T f` cost a few dot products.
struct Particle {
    mass: f64,
    position: Vector2<f64>,
    xi: f64,
    e: Vector2<f64>,
    n: Vector2<f64>,
    along: Vector6<f64>,
    slope: Vector6<f64>,
    quadratic: Vector2<f64>,
}

impl Particle {
    /// `J x`.
    fn map(&self, x: &Vector6<f64>) -> Vector2<f64> {
        Vector2::new(x[0], x[1]) * (1.0 - self.xi)
            + Vector2::new(x[3], x[4]) * self.xi
            + self.e * self.along.dot(x)
            + self.n * self.slope.dot(x)
    }

    /// `J^T f`.
    fn pull_back(&self, f: &Vector2<f64>) -> Vector6<f64> {
        let (a, b) = (f * (1.0 - self.xi), f * self.xi);
        Vector6::new(a.x, a.y, 0.0, b.x, b.y, 0.0) + self.along * self.e.dot(f) + self.slope * self.n.dot(f)
    }

    /// J itself.
    fn jacobian(&self) -> Matrix2x6<f64> {
        let mut jacobian = self.e * self.along.transpose() + self.n * self.slope.transpose();
        for k in 0..2 {
            jacobian[(k, k)] += 1.0 - self.xi;
            jacobian[(k, 3 + k)] += self.xi;
        }
        jacobian
    }
}

impl Corotational {
    /// The element's particles at displacement d and velocity v: `r = p1 + xi (p2 - p1) + w n`,
    /// `J = P_xi - (w / l_n) e z^T + n l_0 (H2 b1 + H4 b2)^T` and
    /// `h = [2 l_0 (H2 + H4) beta' l_n' / l_n - w beta'^2] n + [2 w beta' l_n' / l_n - 2 w' beta'] e`,
    /// with e, n the chord's unit vector and normal, `beta' = z . v / l_n`, `l_n' = r . v`,
    /// `w' = l_0 (H2 (v_theta1 - beta') + H4 (v_theta2 - beta'))` (z, r, b1, b2 as in
    /// [`Deformation`]).
    fn particles(
        &self,
        x1: [f64; 2],
        x2: [f64; 2],
        d: &Vector6<f64>,
        v: &Vector6<f64>,
        inertia: Inertia,
        out: &mut Vec<Particle>,
    ) {
        out.clear();
        let p1 = Vector2::new(x1[0] + d[0], x1[1] + d[1]);
        let chord = Vector2::new(x2[0] + d[3], x2[1] + d[4]) - p1;
        let ln = chord.norm();
        let e = chord / ln;
        let n = Vector2::new(-e.y, e.x);
        let z = Vector6::new(-n.x, -n.y, 0.0, n.x, n.y, 0.0);
        let r = Vector6::new(-e.x, -e.y, 0.0, e.x, e.y, 0.0);
        let (beta_rate, ln_rate) = (z.dot(v) / ln, r.dot(v));
        let rule: &[(f64, f64)] = match inertia {
            // 3 points for the cubic field (see the module doc); 2, exact, for the linear field's.
            Inertia::Cubic => &GAUSS_3,
            Inertia::Linear => &GAUSS_2,
        };
        let l0 = self.length;
        let (t1, t2) = match inertia {
            Inertia::Cubic => {
                let alpha = e.y.atan2(e.x) - self.angle;
                (wrap(d[2] - alpha), wrap(d[5] - alpha))
            }
            Inertia::Linear => (0.0, 0.0),
        };
        for &(xi, weight) in rule {
            let (h2, h4) = match inertia {
                Inertia::Cubic => (xi * (1.0 - xi) * (1.0 - xi), -xi * xi * (1.0 - xi)),
                Inertia::Linear => (0.0, 0.0),
            };
            let w = l0 * (h2 * t1 + h4 * t2);
            let w_rate = l0 * (h2 * (v[2] - beta_rate) + h4 * (v[5] - beta_rate));
            // l_0 (H2 b1 + H4 b2), b_i = e_theta_i - z / l_n.
            let mut slope = z * (-l0 * (h2 + h4) / ln);
            slope[2] += l0 * h2;
            slope[5] += l0 * h4;
            let quadratic = n * (2.0 * l0 * (h2 + h4) * beta_rate * ln_rate / ln - w * beta_rate * beta_rate)
                + e * (2.0 * w * beta_rate * ln_rate / ln - 2.0 * w_rate * beta_rate);
            out.push(Particle {
                mass: self.rho * l0 * weight,
                position: p1 + chord * xi + n * w,
                xi,
                e,
                n,
                along: z * (-w / ln),
                slope,
                quadratic,
            });
        }
    }
}

/// The rates an internal force's damping reads: the free DOFs' velocities, the clamped nodes'
/// velocities and the factor of the damping's tangent.
pub(crate) type Rates<'a> = (&'a [f64], &'a [[f64; 3]], f64);

/// The nonlinear model of a meshed structure.
#[derive(Clone, Debug)]
pub struct NonlinearModel {
    /// The topology (nodes, DOF map, connectivity) the linear models read too.
    pub(crate) structure: Structure,
    elements: Vec<Corotational>,
    pub(crate) inertia: Inertia,
    /// The point masses on free nodes: (node, its first DOF, mass kg, rotary inertia kg m^2).
    pub(crate) point_masses: Vec<(usize, usize, f64, f64)>,
    /// Free DOFs.
    pub(crate) order: usize,
    /// The coupling pattern of the free-DOF matrices: ones where element blocks couple (what the
    /// tree elimination reads the structure from), zeros elsewhere.
    pub(crate) pattern: BandMatrix,
    /// [`Structure::length_scale`], m, which Newton's tolerance is relative to (kept for the
    /// iterations).
    pub(crate) scale: f64,
    /// Structural damping: beta on the corotated deformation rates, alpha on the velocity
    /// relative to the hub frame's rigid motion.
    pub(crate) damping: Option<Rayleigh>,
    /// The hub as a body turned by a torque, its angle a degree of freedom (None: the hub's
    /// motion is prescribed).
    pub(crate) hub: Option<HubBody>,
    /// The point masses on clamped nodes, carried by the hub: (node, mass kg, inertia kg m^2).
    clamped_masses: Vec<(usize, f64, f64)>,
}

/// The hub body's share of the nonlinear equations, in its coordinates `h = (x, y, theta)`: its
/// centre's displacement and its angle (about a fixed pivot only theta moves). The clamped nodes
/// follow it, `x_c = (x, y) + R(theta) r0 - r0`, `theta_c = theta`, so the forces f_c the elements
/// put on them act on it through `G_c = dx_c/dh = [[1, 0, -(R r0)_y], [0, 1, (R r0)_x], [0, 0, 1]]`:
/// the generalized force `sum_c G_c^T f_c`; the border `B = K_fc G_c` (the free rows' derivative
/// with respect to h, and the transpose of the hub rows'); and the corner `D = sum_c G_c^T K_cc
/// G_c`, with `-(R r0) . f_c` in its theta-theta entry (from `dG_c/dtheta`).
#[derive(Clone, Debug)]
pub(crate) struct HubCoupling {
    pub(crate) force: Vector3<f64>,
    /// B's columns, one per hub coordinate.
    pub(crate) border: [Vec<f64>; 3],
    pub(crate) corner: Matrix3<f64>,
}

impl HubCoupling {
    pub(crate) fn zeros(order: usize) -> Self {
        HubCoupling {
            force: Vector3::zeros(),
            border: std::array::from_fn(|_| vec![0.0; order]),
            corner: Matrix3::zeros(),
        }
    }

    /// Back to zero, keeping the border's storage.
    pub(crate) fn clear(&mut self) {
        self.force = Vector3::zeros();
        self.border.iter_mut().for_each(|b| b.fill(0.0));
        self.corner = Matrix3::zeros();
    }
}

/// What the hub body's equation takes from one evaluation of the forces: added to `out` at hub
/// angle `angle`, with the factors of its matrix (None: the generalized force only).
pub(crate) struct HubShare<'a, F> {
    pub(crate) angle: f64,
    pub(crate) factors: Option<F>,
    pub(crate) out: &'a mut HubCoupling,
}

/// `G = dx_c/dh` of a node clamped to the hub at `r = R(theta) r0` from its centre ([`HubCoupling`]).
fn clamp_jacobian(r: [f64; 2]) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, -r[1], 0.0, 1.0, r[0], 0.0, 0.0, 1.0)
}

/// The clamped nodes' prescribed displacements, velocities and accelerations.
#[derive(Clone)]
pub(crate) struct Clamps {
    pub(crate) x: Vec<[f64; 3]>,
    pub(crate) v: Vec<[f64; 3]>,
    pub(crate) a: Vec<[f64; 3]>,
}

impl Clamps {
    pub(crate) fn zeros(nodes: usize) -> Self {
        let zero = vec![[0.0; 3]; nodes];
        Clamps { x: zero.clone(), v: zero.clone(), a: zero }
    }

    /// The clamped nodes of `model` with the hub at `hub`.
    pub(crate) fn at(model: &NonlinearModel, hub: &HubInstant) -> Self {
        let mut clamps = Clamps::zeros(model.structure.nodes().len());
        clamps.follow(model, hub);
        clamps
    }

    /// The kinematics of free DOFs at `q`, `v`, `a` with these clamps.
    pub(crate) fn kinematics<'a>(&'a self, q: &'a [f64], v: &'a [f64], a: &'a [f64]) -> Kinematics<'a> {
        Kinematics { q, v, a, roots: &self.x, roots_v: &self.v, roots_a: &self.a, field: None }
    }

    /// The hub's motion carried to the clamped nodes.
    pub(crate) fn follow(&mut self, model: &NonlinearModel, hub: &HubInstant) {
        model.clamp(hub, &mut self.x, &mut self.v, &mut self.a);
    }

    /// `x_{n+1-alpha} = (1 - alpha) x_{n+1} + alpha x_n`: displacements and velocities at
    /// `alpha_f`, accelerations at `alpha_m`.
    pub(crate) fn blend(&mut self, now: &Clamps, previous: &Clamps, alpha_f: f64, alpha_m: f64) {
        let blend = |now: &[[f64; 3]], previous: &[[f64; 3]], alpha: f64, out: &mut [[f64; 3]]| {
            for ((o, x), y) in out.iter_mut().zip(now).zip(previous) {
                *o = std::array::from_fn(|k| (1.0 - alpha) * x[k] + alpha * y[k]);
            }
        };
        blend(&now.x, &previous.x, alpha_f, &mut self.x);
        blend(&now.v, &previous.v, alpha_f, &mut self.v);
        blend(&now.a, &previous.a, alpha_m, &mut self.a);
    }
}

/// The element vectors of one evaluation: displacement, velocity and acceleration of each DOF
/// (free ones from the state, clamped ones prescribed by the hub motion).
pub(crate) struct Kinematics<'a> {
    pub(crate) q: &'a [f64],
    pub(crate) v: &'a [f64],
    pub(crate) a: &'a [f64],
    pub(crate) roots: &'a [[f64; 3]],
    pub(crate) roots_v: &'a [[f64; 3]],
    pub(crate) roots_a: &'a [[f64; 3]],
    /// For a static problem: every point at rest in the hub frame, accelerating by
    /// `a_A + omega' J r - omega^2 r` (a_A, omega', omega^2), in place of the rates above.
    pub(crate) field: Option<([f64; 2], f64, f64)>,
}

impl NonlinearModel {
    pub fn new(structure: &Structure) -> Self {
        let elements: Vec<Corotational> = structure
            .elements()
            .iter()
            .enumerate()
            .map(|(k, e)| Corotational {
                length: e.length,
                angle: e.angle,
                ea: e.material.ea(),
                ei: e.material.ei(),
                rho: e.material.mass_per_length,
                nodes: structure.element_nodes(k),
                dofs: structure.element_dofs(k),
            })
            .collect();
        let point_masses = structure
            .masses()
            .filter_map(|(point, node)| structure.node_dofs(node).map(|d| (node, d, point.mass, point.inertia)))
            .collect();
        let clamped_masses = structure
            .masses()
            .filter(|(_, node)| structure.node_dofs(*node).is_none())
            .map(|(point, node)| (node, point.mass, point.inertia))
            .collect();
        let mut pattern = global_matrix(structure);
        for e in 0..elements.len() {
            scatter_matrix(structure, e, &Matrix6::from_element(1.0), &mut pattern);
        }
        Self {
            structure: structure.clone(),
            elements,
            inertia: Inertia::default(),
            point_masses,
            clamped_masses,
            order: pattern.order(),
            pattern,
            scale: structure.length_scale(),
            damping: None,
            hub: None,
        }
    }

    /// The same model with the hub a body of its own, turned by its torque (None: prescribed).
    pub fn with_hub(mut self, hub: Option<HubBody>) -> Self {
        self.hub = hub;
        self
    }

    /// The same model damped by `damping` (None: undamped).
    pub(crate) fn with_damping(mut self, damping: Option<Rayleigh>) -> Self {
        self.damping = damping.filter(|d| d.alpha != 0.0 || d.beta != 0.0);
        self
    }

    /// The same model with the beams' inertia of `inertia`.
    pub fn with_inertia(mut self, inertia: Inertia) -> Self {
        self.inertia = inertia;
        self
    }

    /// Free DOFs.
    pub fn dofs(&self) -> usize {
        self.order
    }

    /// A zero matrix of the free DOFs' band.
    pub(crate) fn zeros(&self) -> BandMatrix {
        let mut m = self.pattern.clone();
        m.scale(0.0);
        m
    }

    /// Adds the inertia, gravity and mass-proportional damping forces of every particle and
    /// point mass to `force`, `sum m J^T (r'' - g) + alpha m J^T (r' - v_frame(r))`, and, given a
    /// `tangent`, `(mass_factor + alpha velocity_factor) sum m J^T J` to it, with `turn_factor`
    /// times its quarter turn ([`turned_mass`]) for coordinates in a turning frame. `frame` is the hub
    /// frame's `(hub position, hub velocity, omega)` for the alpha term. Returns that term's
    /// resultant and moment about the hub centre, `sum alpha m (r' - v_frame(r))` and `sum (r - p)
    /// x alpha m (r' - v_frame(r))` (with the point masses' `alpha I (phi' - omega)`): the drag of
    /// the frame, which a hub body takes up. Given `hub`, adds the clamped elements' and the
    /// carried point masses' share of the hub body's equation to it ([`HubShare`]; its factors
    /// `(mass, curvature)`: the border and corner of `mass sum m J^T J`, the corner's `dG/dtheta .
    /// f` times `curvature`).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn inertia_forces(
        &self,
        k: &Kinematics,
        g: [f64; 2],
        frame: ([f64; 2], [f64; 2], f64),
        mass_factor: f64,
        velocity_factor: f64,
        turn_factor: f64,
        force: &mut [f64],
        mut tangent: Option<&mut BandMatrix>,
        mut hub: Option<HubShare<(f64, f64)>>,
    ) -> Vector3<f64> {
        let alpha = self.damping.map_or(0.0, |d| d.alpha);
        let g = Vector2::new(g[0], g[1]);
        let omega = frame.2;
        let factor = mass_factor + alpha * velocity_factor;
        let hub_matrix = hub.as_ref().is_some_and(|h| h.factors.is_some());
        let mut particles = Vec::with_capacity(3);
        let mut drag = Vector3::zeros();
        for e in 0..self.elements.len() {
            let mass = tangent.is_some() || hub_matrix;
            let (fe, me, moment) = self.element_inertia(e, k, g, frame, mass, &mut particles);
            drag += moment;
            scatter_vector(&self.structure, e, &fe, force);
            if let (Some(tangent), Some(me)) = (tangent.as_deref_mut(), me.as_ref()) {
                scatter_matrix(&self.structure, e, &turned_mass(me, factor, turn_factor), tangent);
            }
            if let Some(share) = hub.as_mut().filter(|_| self.elements[e].is_clamped()) {
                let matrix = me.as_ref().zip(share.factors).map(|(m, (mass, curvature))| (m, mass, curvature));
                self.couple_to_hub(e, share.angle, &fe, matrix, share.out);
            }
        }
        if let Some(share) = hub.as_mut() {
            self.couple_clamped_masses(k, g, share);
        }
        for &(node, b, m, inertia) in &self.point_masses {
            let x0 = self.structure.nodes()[node];
            let p = Vector2::new(x0[0] + k.q[b], x0[1] + k.q[b + 1]);
            let relative = Vector2::new(k.v[b], k.v[b + 1]) - frame_velocity(frame, &p);
            let (acceleration, turning) = match k.field {
                Some(field) => (steady_acceleration(field, &p), field.1),
                None => (Vector2::new(k.a[b], k.a[b + 1]), k.a[b + 2]),
            };
            force[b] += m * (acceleration.x - g.x + alpha * relative.x);
            force[b + 1] += m * (acceleration.y - g.y + alpha * relative.y);
            force[b + 2] += inertia * (turning + alpha * (k.v[b + 2] - omega));
            let moment = m * cross(&(p - hub_point(frame)), &relative) + inertia * (k.v[b + 2] - omega);
            drag += Vector3::new(m * relative.x, m * relative.y, moment) * alpha;
            if let Some(tangent) = tangent.as_deref_mut() {
                tangent.add(b, b, m * factor);
                tangent.add(b + 1, b + 1, m * factor);
                tangent.add(b, b + 1, -m * turn_factor);
                tangent.add(b + 1, b, m * turn_factor);
                tangent.add(b + 2, b + 2, inertia * factor);
            }
        }
        drag
    }

    /// Element e's share of [`NonlinearModel::inertia_forces`]: the force
    /// `sum m J^T (r'' - g) + alpha m J^T (r' - v_frame(r))` over its particles, if `mass`
    /// `sum m J^T J`, and the alpha term's resultant and moment about the hub centre.
    #[allow(clippy::too_many_arguments)]
    fn element_inertia(
        &self,
        e: usize,
        k: &Kinematics,
        g: Vector2<f64>,
        frame: ([f64; 2], [f64; 2], f64),
        mass: bool,
        particles: &mut Vec<Particle>,
    ) -> (Vector6<f64>, Option<Matrix6<f64>>, Vector3<f64>) {
        let alpha = self.damping.map_or(0.0, |d| d.alpha);
        let el = &self.elements[e];
        let [na, nb] = el.nodes;
        let (d, v, a) = (
            self.element_dofs(e, k.q, k.roots),
            self.element_dofs(e, k.v, k.roots_v),
            self.element_dofs(e, k.a, k.roots_a),
        );
        el.particles(self.structure.nodes()[na], self.structure.nodes()[nb], &d, &v, self.inertia, particles);
        let (mut fe, mut me, mut drag) = (Vector6::zeros(), Matrix6::zeros(), Vector3::zeros());
        for p in particles.iter() {
            let mut load = match k.field {
                Some(field) => steady_acceleration(field, &p.position),
                None => p.map(&a) + p.quadratic,
            } - g;
            if alpha != 0.0 {
                let relative = (p.map(&v) - frame_velocity(frame, &p.position)) * alpha;
                let moment = cross(&(p.position - hub_point(frame)), &relative);
                drag += Vector3::new(relative.x, relative.y, moment) * p.mass;
                load += relative;
            }
            fe += p.pull_back(&load) * p.mass;
            if mass {
                let jacobian = p.jacobian();
                me += jacobian.transpose() * jacobian * p.mass;
            }
        }
        (fe, mass.then_some(me), drag)
    }

    /// `[M, Q, N]` at every beam's root ([`crate::analysis::loads`]) for the free-DOF state `q`, `v`, `a`
    /// with the hub at `hub`, under gravity `g` (inertial): the root element's internal, damping
    /// and inertia forces on its inboard node, `r_a`, turned from the inertial frame into the hub
    /// frame.
    pub fn root_loads(&self, q: &[f64], v: &[f64], a: &[f64], hub: &HubInstant, g: [f64; 2], out: &mut [f64]) {
        let clamps = Clamps::at(self, hub);
        let (roots, roots_v) = (&clamps.x, &clamps.v);
        let state = clamps.kinematics(q, v, a);
        let g = Vector2::new(g[0], g[1]);
        let beta = self.damping.map_or(0.0, |d| d.beta);
        let (sh, ch) = hub.angle.sin_cos();
        let mut particles = Vec::with_capacity(3);
        for k in 0..self.structure.beams().len() {
            let e = self.structure.root_element(k);
            let [na, nb] = self.elements[e].nodes;
            let (d, ve) = (self.element_dofs(e, q, roots), self.element_dofs(e, v, roots_v));
            let (internal, _, _) = self.elements[e].force_and_tangent(
                self.structure.nodes()[na],
                self.structure.nodes()[nb],
                &d,
                Some((beta, &ve)),
            );
            let (inertia, _, _) = self.element_inertia(e, &state, g, hub.frame(), false, &mut particles);
            let r = internal + inertia;
            let hub = [ch * r[0] + sh * r[1], -sh * r[0] + ch * r[1], r[2]];
            out[crate::fe::element::PER_BEAM * k..crate::fe::element::PER_BEAM * (k + 1)]
                .copy_from_slice(&crate::fe::element::from_support_force(hub, self.elements[e].angle));
        }
    }

    /// Element e's vector from the free DOFs' values `q` and the clamped nodes' prescribed ones.
    pub(crate) fn element_dofs(&self, e: usize, q: &[f64], roots: &[[f64; 3]]) -> Vector6<f64> {
        let Corotational { dofs, nodes, .. } = &self.elements[e];
        Vector6::from_fn(|a, _| dofs[a].map_or_else(|| roots[nodes[a / NODE_DOFS]][a % NODE_DOFS], |i| q[i]))
    }

    /// Every clamped node's displacement, velocity and acceleration with the hub at `hub`: the
    /// point r0 moves to `p + R(theta) r0` and turns by theta, at `p' + omega J R r0`, accelerating by
    /// `p'' + R (omega' J r0 - omega^2 r0)` (other entries 0).
    pub(crate) fn clamp(&self, hub: &HubInstant, x: &mut [[f64; 3]], v: &mut [[f64; 3]], a: &mut [[f64; 3]]) {
        let turn = hub.angle.sin_cos();
        for (node, x0) in self.structure.nodes().iter().enumerate() {
            if self.structure.node_dofs(node).is_none() {
                (x[node], v[node], a[node]) = hub.carry(turn, *x0, [[0.0; 3]; 3]);
            }
        }
    }

    /// The free DOFs' displacements, rates and accelerations relative to the hub frame at `hub`,
    /// `rel = (u, u', u'')`, in the inertial frame ([`HubInstant::carry`] at each free node;
    /// `turn` the (sin, cos) of the hub's angle).
    pub(crate) fn carry(&self, hub: &HubInstant, turn: (f64, f64), rel: [&[f64]; 3], out: [&mut [f64]; 3]) {
        let [x, v, a] = out;
        for (node, x0) in self.structure.nodes().iter().enumerate() {
            if let Some(b) = self.structure.node_dofs(node) {
                let node_dofs = rel.map(|r| [r[b], r[b + 1], r[b + 2]]);
                let carried = hub.carry(turn, *x0, node_dofs);
                x[b..b + NODE_DOFS].copy_from_slice(&carried.0);
                v[b..b + NODE_DOFS].copy_from_slice(&carried.1);
                a[b..b + NODE_DOFS].copy_from_slice(&carried.2);
            }
        }
    }

    /// The inverse of [`NonlinearModel::carry`]: inertial `(x, x', x'')` of the free DOFs to the
    /// hub frame's `(u, u', u'')`.
    pub(crate) fn relative(&self, hub: &HubInstant, inertial: [&[f64]; 3], out: [&mut [f64]; 3]) {
        let (s, c) = hub.angle.sin_cos();
        let back = |p: [f64; 2]| [c * p[0] + s * p[1], -s * p[0] + c * p[1]];
        let (w, wd) = (hub.omega, hub.omega_dot);
        let [u, v, a] = out;
        for (node, x0) in self.structure.nodes().iter().enumerate() {
            if let Some(b) = self.structure.node_dofs(node) {
                let [x, xv, xa] = inertial.map(|r| [r[b], r[b + 1], r[b + 2]]);
                let p = back([x0[0] + x[0] - hub.position[0], x0[1] + x[1] - hub.position[1]]);
                let rate = back([xv[0] - hub.velocity[0], xv[1] - hub.velocity[1]]);
                let rel_v = [rate[0] + w * p[1], rate[1] - w * p[0]];
                let acc = back([xa[0] - hub.acceleration[0], xa[1] - hub.acceleration[1]]);
                // u'' = R^T (x'' - p'') - (omega' J r - omega^2 r) - 2 omega J u'.
                let rel_a = [
                    acc[0] + wd * p[1] + w * w * p[0] + 2.0 * w * rel_v[1],
                    acc[1] - wd * p[0] + w * w * p[1] - 2.0 * w * rel_v[0],
                ];
                u[b..b + NODE_DOFS].copy_from_slice(&[p[0] - x0[0], p[1] - x0[1], x[2] - hub.angle]);
                v[b..b + NODE_DOFS].copy_from_slice(&[rel_v[0], rel_v[1], xv[2] - w]);
                a[b..b + NODE_DOFS].copy_from_slice(&[rel_a[0], rel_a[1], xa[2] - wd]);
            }
        }
    }

    /// Internal forces (with the damping forces at velocity `v`, clamped nodes at `roots_v`,
    /// when the model is damped) into `force`, and, given a `tangent`, `K_T + velocity_factor C_T`
    /// into it (free DOFs). The alpha part of the damping is added by the caller, which knows the
    /// frame. Given `hub`, adds the clamped elements' share of the hub body's equation to it
    /// ([`HubShare`]; its factor: of `K_T + velocity_factor C_T` in the border and corner).
    pub(crate) fn internal(
        &self,
        q: &[f64],
        roots: &[[f64; 3]],
        rates: Option<Rates>,
        force: &mut [f64],
        mut tangent: Option<&mut BandMatrix>,
        mut hub: Option<HubShare<f64>>,
    ) {
        force.fill(0.0);
        if let Some(t) = tangent.as_deref_mut() {
            t.assign_scaled(0.0, &self.pattern);
        }
        let hub_matrix = hub.as_ref().is_some_and(|h| h.factors.is_some());
        for e in 0..self.elements.len() {
            let (f, k) = self.element_internal(e, q, roots, rates, tangent.is_some() || hub_matrix);
            scatter_vector(&self.structure, e, &f, force);
            if let (Some(tangent), Some(k)) = (tangent.as_deref_mut(), k.as_ref()) {
                scatter_matrix(&self.structure, e, k, tangent);
            }
            if let Some(share) = hub.as_mut().filter(|_| self.elements[e].is_clamped()) {
                let matrix = k.as_ref().zip(share.factors).map(|(k, factor)| (k, factor, factor));
                self.couple_to_hub(e, share.angle, &f, matrix, share.out);
            }
        }
    }

    /// Element e's share of [`NonlinearModel::internal`]: its force, and, if `tangent`,
    /// `K_T + velocity_factor C_T`.
    fn element_internal(
        &self,
        e: usize,
        q: &[f64],
        roots: &[[f64; 3]],
        rates: Option<Rates>,
        tangent: bool,
    ) -> (Vector6<f64>, Option<Matrix6<f64>>) {
        let el = &self.elements[e];
        let beta = self.damping.map_or(0.0, |d| d.beta);
        let [na, nb] = el.nodes;
        let d = self.element_dofs(e, q, roots);
        let ve = rates.filter(|_| beta != 0.0).map(|(v, roots_v, _)| self.element_dofs(e, v, roots_v));
        let damping = ve.as_ref().map(|v| (beta, v));
        let (x1, x2) = (self.structure.nodes()[na], self.structure.nodes()[nb]);
        if !tangent {
            return (el.force(&el.deform(x1, x2, &d), damping), None);
        }
        let (f, mut k, c) = el.force_and_tangent(x1, x2, &d, damping);
        if let (Some((_, _, factor)), Some(_)) = (rates, ve) {
            k += c * factor;
        }
        (f, Some(k))
    }

    /// The point masses the hub carries: their inertia and gravity forces' share of the hub
    /// body's equation, and given `factors = (mass, curvature)`, the corner's `mass G^T diag(m, m,
    /// I) G` and `dG/dtheta . f` times `curvature` ([`HubCoupling`]).
    fn couple_clamped_masses(&self, k: &Kinematics, g: Vector2<f64>, share: &mut HubShare<(f64, f64)>) {
        let (s, c) = share.angle.sin_cos();
        for &(node, m, inertia) in &self.clamped_masses {
            let (x0, a) = (self.structure.nodes()[node], k.roots_a[node]);
            let r = [c * x0[0] - s * x0[1], s * x0[0] + c * x0[1]];
            let f = Vector3::new(m * (a[0] - g.x), m * (a[1] - g.y), inertia * a[2]);
            let jacobian = clamp_jacobian(r);
            share.out.force += jacobian.transpose() * f;
            if let Some((mass, curvature)) = share.factors {
                let masses = Matrix3::from_diagonal(&Vector3::new(m, m, inertia));
                share.out.corner += jacobian.transpose() * masses * jacobian * mass;
                share.out.corner[(2, 2)] -= curvature * (r[0] * f[0] + r[1] * f[1]);
            }
        }
    }

    /// Adds element e's force `f` on its clamped nodes to the hub's share, and given `matrix =
    /// (A, factor, curvature)`, `factor A G` to the border and `factor G^T A G - curvature (R r0)
    /// . f_c` to the corner ([`HubCoupling`]).
    fn couple_to_hub(
        &self,
        e: usize,
        angle: f64,
        f: &Vector6<f64>,
        matrix: Option<(&Matrix6<f64>, f64, f64)>,
        out: &mut HubCoupling,
    ) {
        let Corotational { dofs, nodes, .. } = &self.elements[e];
        let (s, c) = angle.sin_cos();
        let mut g = Matrix6x3::zeros();
        let mut curvature = 0.0;
        for end in 0..2 {
            if dofs[NODE_DOFS * end].is_some() {
                continue;
            }
            let x0 = self.structure.nodes()[nodes[end]];
            let r = [c * x0[0] - s * x0[1], s * x0[0] + c * x0[1]];
            let b = NODE_DOFS * end;
            g.fixed_view_mut::<3, 3>(b, 0).copy_from(&clamp_jacobian(r));
            curvature -= r[0] * f[b] + r[1] * f[b + 1];
        }
        out.force += g.transpose() * f;
        if let Some((a, factor, curvature_factor)) = matrix {
            let columns = a * g;
            for (i, dof) in dofs.iter().enumerate() {
                if let Some(dof) = dof {
                    for (j, border) in out.border.iter_mut().enumerate() {
                        border[*dof] += factor * columns[(i, j)];
                    }
                }
            }
            out.corner += g.transpose() * columns * factor;
            out.corner[(2, 2)] += curvature_factor * curvature;
        }
    }

    /// The mechanical state of the structure and the hub body at displacements q and velocities v
    /// with the hub at `hub`, under gravity g, all about the origin (the fixed pivot, or where a
    /// free hub's centre started): kinetic energy `sum m |r'|^2 / 2` (particles, point masses and
    /// those the hub carries, and the hub body's own), strain energy, potential `-sum m g . r`,
    /// linear momentum `sum m r'` and angular momentum `sum m r x r' + I phi'`.
    pub(crate) fn mechanics(&self, q: &[f64], v: &[f64], hub: &HubInstant, g: [f64; 2]) -> Mechanics {
        let Clamps { x: roots, v: roots_v, .. } = Clamps::at(self, hub);
        let mut out = Mechanics::default();
        let g = Vector2::new(g[0], g[1]);
        let mut particles = Vec::with_capacity(3);
        let mut elastic = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let [na, nb] = el.nodes;
            let (x1, x2) = (self.structure.nodes()[na], self.structure.nodes()[nb]);
            let (d, ve) = (self.element_dofs(e, q, &roots), self.element_dofs(e, v, &roots_v));
            elastic += el.energy(&el.deform(x1, x2, &d));
            el.particles(x1, x2, &d, &ve, self.inertia, &mut particles);
            for particle in &particles {
                out.add_particle(particle.mass, particle.position, particle.map(&ve), g);
            }
        }
        for &(node, b, m, inertia) in &self.point_masses {
            let x0 = self.structure.nodes()[node];
            out.add_particle(m, Vector2::new(x0[0] + q[b], x0[1] + q[b + 1]), Vector2::new(v[b], v[b + 1]), g);
            out.add_spin(inertia, v[b + 2]);
        }
        for &(node, m, inertia) in &self.clamped_masses {
            let (x0, x, rate) = (self.structure.nodes()[node], roots[node], roots_v[node]);
            out.add_particle(m, Vector2::new(x0[0] + x[0], x0[1] + x[1]), Vector2::new(rate[0], rate[1]), g);
            out.add_spin(inertia, hub.omega);
        }
        if let Some(body) = &self.hub {
            let [m, _, inertia] = body.mass_matrix();
            out.add_particle(m, Vector2::from(hub.position), Vector2::from(hub.velocity), g);
            out.add_spin(inertia, hub.omega);
        }
        out.elastic = elastic;
        out
    }

    /// Every node's displacement `(U, V)` in the hub frame's axes with the hub at `hub` (clamped
    /// nodes: zero).
    pub(crate) fn node_displacements(&self, q: &[f64], hub: &HubInstant) -> Vec<[f64; 2]> {
        (0..self.structure.nodes().len()).map(|node| self.hub_displacement(node, q, hub)).collect()
    }

    /// The free nodes' displacements in the hub frame's axes with the hub at `hub`, at their
    /// translations' places of the coordinates (`out` as long as `q`; rotations left alone).
    pub(crate) fn hub_displacements_into(&self, q: &[f64], hub: &HubInstant, out: &mut [f64]) {
        for node in 0..self.structure.nodes().len() {
            if let Some(base) = self.structure.node_dofs(node) {
                [out[base], out[base + 1]] = self.hub_displacement(node, q, hub);
            }
        }
    }

    /// Output-point displacements in the rotating hub frame along each point's beam axes,
    /// `[<point>_v, <point>_u, ...]`, with the hub at `hub`.
    pub fn recover(&self, q: &[f64], hub: &HubInstant, out: &mut [f64]) {
        for (k, point) in self.structure.output_points().iter().enumerate() {
            let d = self.hub_displacement(point.node, q, hub);
            let (s, c) = self.structure.beams()[point.beam].angle.sin_cos();
            out[2 * k] = -s * d[0] + c * d[1];
            out[2 * k + 1] = c * d[0] + s * d[1];
        }
    }

    /// A node's displacement in the hub frame: its inertial position less the hub's, turned by
    /// minus the hub angle, less its undeformed position.
    fn hub_displacement(&self, node: usize, q: &[f64], hub: &HubInstant) -> [f64; 2] {
        let Some(base) = self.structure.node_dofs(node) else { return [0.0, 0.0] };
        let x0 = self.structure.nodes()[node];
        let x = [x0[0] + q[base] - hub.position[0], x0[1] + q[base + 1] - hub.position[1]];
        let (sin, cos) = hub.angle.sin_cos();
        [cos * x[0] + sin * x[1] - x0[0], -sin * x[0] + cos * x[1] - x0[1]]
    }
}

/// An element's mass matrix in Newton's matrix, `M (f I + t J)`: J the quarter turn of each node's
/// translation pair, the share of coordinates in a turning frame (their accelerations' Coriolis,
/// Euler and centripetal terms, [`HubInstant::carry`]).
fn turned_mass(me: &Matrix6<f64>, factor: f64, turning: f64) -> Matrix6<f64> {
    let mut m = me * factor;
    if turning != 0.0 {
        for node in [0, NODE_DOFS] {
            for i in 0..6 {
                let (x, y) = (me[(i, node)], me[(i, node + 1)]);
                m[(i, node)] += turning * y;
                m[(i, node + 1)] -= turning * x;
            }
        }
    }
    m
}

/// Each node's turn `(sin, cos)` of the change of its rotation from the free-DOF vector `from` to
/// `to` (rad).
pub(crate) fn node_turns(from: &[f64], to: &[f64], out: &mut [(f64, f64)]) {
    for ((turn, a), b) in out.iter_mut().zip(from.chunks_exact(NODE_DOFS)).zip(to.chunks_exact(NODE_DOFS)) {
        *turn = (b[2] - a[2]).sin_cos();
    }
}

/// Turns the translation `(u_x, u_y)` of each node of the free-DOF vector `x` by its turn in
/// `turns` ([`node_turns`]), or back by it (`back`: R^T).
pub(crate) fn turn_translations(x: &mut [f64], turns: impl IntoIterator<Item = (f64, f64)>, back: bool) {
    for (node, (s, c)) in x.chunks_exact_mut(NODE_DOFS).zip(turns) {
        let s = if back { -s } else { s };
        (node[0], node[1]) = (c * node[0] - s * node[1], s * node[0] + c * node[1]);
    }
}

/// Energies (J), mass (kg), linear (N s) and angular momentum about the origin (N m s) of the
/// structure and its hub body at an instant ([`NonlinearModel::mechanics`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mechanics {
    pub kinetic: f64,
    pub elastic: f64,
    pub potential: f64,
    pub mass: f64,
    pub momentum: [f64; 2],
    pub angular_momentum: f64,
}

impl Mechanics {
    /// A particle of mass m at r from the origin moving at r' (the potential measured from the
    /// origin's height).
    fn add_particle(&mut self, m: f64, r: Vector2<f64>, rate: Vector2<f64>, g: Vector2<f64>) {
        self.kinetic += 0.5 * m * rate.norm_squared();
        self.potential -= m * g.dot(&r);
        self.mass += m;
        self.momentum[0] += m * rate.x;
        self.momentum[1] += m * rate.y;
        self.angular_momentum += m * cross(&r, &rate);
    }

    /// A body of rotary inertia I turning at phi'.
    fn add_spin(&mut self, inertia: f64, rate: f64) {
        self.kinetic += 0.5 * inertia * rate * rate;
        self.angular_momentum += inertia * rate;
    }
}

/// One node's displacement, velocity and acceleration (translation and rotation).
pub(crate) type NodeMotion = ([f64; 3], [f64; 3], [f64; 3]);

/// The hub's rigid motion at one instant, in the model's inertial frame ([`StartFrame`]): what
/// the clamped nodes follow and what the outputs are seen from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HubInstant {
    /// The hub centre's position, velocity and acceleration, m, m/s, m/s^2.
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    pub acceleration: [f64; 2],
    /// Its angle from the start (rad), rate (rad/s) and acceleration (rad/s^2).
    pub angle: f64,
    pub omega: f64,
    pub omega_dot: f64,
}

impl HubInstant {
    /// The prescribed motion at t.
    pub fn prescribed(motion: &HubMotion, t: f64) -> Self {
        StartFrame::of(motion).at(t)
    }

    /// What the linear models' equations read of this motion under gravity `g` (inertial axes):
    /// `c = (R^T (A - g), omega', omega^2)`, the centre's acceleration less gravity in hub axes.
    pub fn frame_state(&self, g: [f64; 2]) -> MotionState {
        self.frame_state_turned(g, self.angle.sin_cos())
    }

    /// [`frame_state`](Self::frame_state) with `(sin, cos)` of the hub's angle given.
    pub(crate) fn frame_state_turned(&self, g: [f64; 2], (s, c): (f64, f64)) -> MotionState {
        let a = [self.acceleration[0] - g[0], self.acceleration[1] - g[1]];
        let along = [c * a[0] + s * a[1], -s * a[0] + c * a[1]];
        MotionState { omega: self.omega, c: PerTerm([along[0], along[1], self.omega_dot, self.omega * self.omega]) }
    }

    /// A node at `x0` (undeformed) displaced in the hub frame by `(u, u', u'')` (translation and
    /// rotation, each with its rates), carried into the inertial frame, `turn = (sin, cos)` of
    /// the hub's angle: with `r = x0 + u`, `x = p + R r - x0`, `x' = p' + R (omega J r + u')`,
    /// `x'' = p'' + R (omega' J r - omega^2 r + 2 omega J u' + u'')`, the rotation `theta + psi`
    /// and its rates `omega + psi'`, `omega' + psi''`.
    pub(crate) fn carry(&self, (s, c): (f64, f64), x0: [f64; 2], [u, v, a]: [[f64; 3]; 3]) -> NodeMotion {
        let turn = |p: [f64; 2]| [c * p[0] - s * p[1], s * p[0] + c * p[1]];
        let (w, wd) = (self.omega, self.omega_dot);
        let r = [x0[0] + u[0], x0[1] + u[1]];
        let local_v = [v[0] - w * r[1], v[1] + w * r[0]];
        let local_a =
            [a[0] - wd * r[1] - w * w * r[0] - 2.0 * w * v[1], a[1] + wd * r[0] - w * w * r[1] + 2.0 * w * v[0]];
        let (x, xv, xa) = (turn(r), turn(local_v), turn(local_a));
        (
            [self.position[0] + x[0] - x0[0], self.position[1] + x[1] - x0[1], self.angle + u[2]],
            [self.velocity[0] + xv[0], self.velocity[1] + xv[1], w + v[2]],
            [self.acceleration[0] + xa[0], self.acceleration[1] + xa[1], wd + a[2]],
        )
    }

    /// `(position, velocity, omega)`, what the mass-proportional damping's frame velocity reads.
    pub(crate) fn frame(&self) -> ([f64; 2], [f64; 2], f64) {
        (self.position, self.velocity, self.omega)
    }
}

/// The z component of `a x b`.
fn cross(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// The hub centre of `frame` = (hub position, hub velocity, omega).
fn hub_point(frame: ([f64; 2], [f64; 2], f64)) -> Vector2<f64> {
    Vector2::new(frame.0[0], frame.0[1])
}

/// The velocity of the hub frame's point at `p`, `hub_v + omega J (p - hub)`, for `frame` =
/// (hub position, hub velocity, omega).
fn frame_velocity((hub, hub_v, omega): ([f64; 2], [f64; 2], f64), p: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(hub_v[0] - omega * (p.y - hub[1]), hub_v[1] + omega * (p.x - hub[0]))
}

/// The acceleration of a point at rest in the hub frame at `p`, `a_A + omega' J p - omega^2 p`,
/// for `field` = (a_A, omega', omega^2).
fn steady_acceleration((a, wd, w2): ([f64; 2], f64, f64), p: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(a[0] - wd * p.y - w2 * p.x, a[1] + wd * p.x - w2 * p.y)
}

/// The inertial frame the model works in: the hub frame at t = 0 (origin at the hub point A*
/// then, axes along the hub's), so that the undeformed structure needs no transformation at
/// the start, whatever the hub angle of a table at t = 0. Inertial vectors are rotated by
/// minus that angle.
pub(crate) struct StartFrame<'a> {
    motion: &'a HubMotion,
    theta0: f64,
}

impl<'a> StartFrame<'a> {
    pub(crate) fn of(motion: &'a HubMotion) -> Self {
        StartFrame { motion, theta0: motion.spin.angle(0.0) }
    }

    pub(crate) fn rotate(&self, v: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta0.sin_cos();
        [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
    }

    /// The hub's angle from its angle at t = 0, rad.
    pub(crate) fn angle(&self, t: f64) -> f64 {
        self.motion.spin.angle(t) - self.theta0
    }

    pub(crate) fn hub_position(&self, t: f64) -> [f64; 2] {
        self.rotate(self.motion.hub_position(t))
    }

    pub(crate) fn hub_velocity(&self, t: f64) -> [f64; 2] {
        self.rotate(self.motion.hub_velocity(t))
    }

    pub(crate) fn hub_acceleration(&self, t: f64) -> [f64; 2] {
        self.rotate(self.motion.hub_acceleration(t))
    }

    pub(crate) fn gravity(&self) -> [f64; 2] {
        self.rotate(self.motion.gravity)
    }

    /// The hub's motion at t.
    pub(crate) fn at(&self, t: f64) -> HubInstant {
        HubInstant {
            position: self.hub_position(t),
            velocity: self.hub_velocity(t),
            acceleration: self.hub_acceleration(t),
            angle: self.angle(t),
            omega: self.motion.spin.rate(t),
            omega_dot: self.motion.spin.acceleration(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    /// The shift rounds as `f64::round` does away from ties, and wraps into [-pi, pi].
    #[test]
    fn the_shift_rounds_and_wraps() {
        for x in [0.0, 0.49, -0.51, 1.5e3 + 0.3, -7.7, 3.0e14 + 0.25, 1e17, -1e300] {
            assert_eq!(round(x), x.round(), "{x}");
        }
        for a in [0.1, -3.0, 7.0, 6.0 * 30.0, -1e5 + 0.1] {
            let w = wrap(a);
            assert!(w.abs() <= PI && ((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-9, "{a} -> {w}");
        }
    }

    use super::*;
    use crate::solve::solver::{LinearSolver, TreeLu};

    /// Static equilibrium under a moment at the free end of the last beam (N m), applied in
    /// `steps` equal increments with Newton iterations; returns the free DOFs. For the check of
    /// large rotations below (test support, not the product's).
    fn static_tip_moment(model: &NonlinearModel, moment: f64, steps: usize) -> Option<Vec<f64>> {
        let n = model.dofs();
        let mut q = vec![0.0; n];
        let mut force = vec![0.0; n];
        let mut tangent = model.pattern.clone();
        let mut lu = TreeLu::new(&tangent);
        let roots = vec![[0.0; 3]; model.structure.nodes().len()];
        for k in 1..=steps {
            let load = moment * k as f64 / steps as f64;
            for _ in 0..50 {
                model.internal(&q, &roots, None, &mut force, Some(&mut tangent), None);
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

    #[test]
    fn tangent_is_the_derivative_of_the_force() {
        let el =
            Corotational { length: 0.8, angle: 0.3, ea: 2.8e5, ei: 1.4e2, rho: 1.2, nodes: [0, 1], dofs: [None; 6] };
        let (x1, x2) = ([0.1, 0.2], [0.1 + 0.8 * 0.3f64.cos(), 0.2 + 0.8 * 0.3f64.sin()]);
        let d = Vector6::new(0.01, -0.02, 0.3, 0.05, 0.1, 0.7);
        let (_, k, _) = el.force_and_tangent(x1, x2, &d, None);
        let h = 1e-7;
        for j in 0..6 {
            let mut dp = d;
            dp[j] += h;
            let mut dm = d;
            dm[j] -= h;
            let column =
                (el.force_and_tangent(x1, x2, &dp, None).0 - el.force_and_tangent(x1, x2, &dm, None).0) / (2.0 * h);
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
        use crate::model::structure::Beam;
        use crate::model::structure::Material;
        for elements in [10, 40] {
            let s = Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements, material: Material::PAPER }]);
            let model = NonlinearModel::new(&s);
            let q = static_tip_moment(&model, 2.0 * PI * Material::PAPER.ei() / 10.0, 20).expect("converges");
            let tip = model.dofs() - NODE_DOFS;
            let (x, y) = (10.0 + q[tip], q[tip + 1]);
            assert!(x.hypot(y) < 1e-9 * 10.0, "{elements} elements: tip at ({x}, {y})");
            assert!((q[tip + 2] - 2.0 * PI).abs() < 1e-9, "tip rotation {}", q[tip + 2]);
            // Half-way along, the beam is at the far side of the polygon's circumscribed circle,
            // of diameter l_n / sin(pi / n) (-> L / pi as the mesh is refined), l_n the chord: the
            // shallow-arch strain, zero without axial force, shortens it by
            // (2 t1^2 - t1 t2 + 2 t2^2) / 30 = (pi / n)^2 / 6 with t1 = -t2 = pi / n.
            let mid = NODE_DOFS * (elements / 2 - 1);
            let chord = (10.0 / elements as f64 + q[0]).hypot(q[1]);
            let t = PI / elements as f64;
            assert!(
                (chord - 10.0 / elements as f64 * (1.0 - t * t / 6.0)).abs() < 1e-12,
                "{elements} elements: chord {chord}"
            );
            let diameter = chord / t.sin();
            let (xm, ym) = (5.0 + q[mid], q[mid + 1]);
            assert!(xm.abs() < 1e-9 && (ym - diameter).abs() < 1e-9, "{elements} elements: middle at ({xm}, {ym})");
        }
    }

    /// Turning leaves rotations alone and turns each node's translation.
    #[test]
    fn translations_turn_node_by_node() {
        let mut x = [1.0, 0.0, 0.3, 0.0, 2.0, -0.1];
        let (from, to) = ([0.0, 0.0, 0.2, 0.0, 0.0, 1.0], [5.0, 5.0, 0.2 + PI / 2.0, 5.0, 5.0, 1.0 - PI]);
        let mut turns = [(0.0, 0.0); 2];
        node_turns(&from, &to, &mut turns);
        turn_translations(&mut x, turns.iter().copied(), false);
        let expected = [0.0, 1.0, 0.3, 0.0, -2.0, -0.1];
        assert!(x.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-15), "{x:?}");
        turn_translations(&mut x, turns.iter().copied(), true);
        let start = [1.0, 0.0, 0.3, 0.0, 2.0, -0.1];
        assert!(x.iter().zip(start).all(|(a, b)| (a - b).abs() < 1e-15), "{x:?}");
    }

    /// Newton's matrix is the derivative of the residual it drives to zero. The time loop ties
    /// the rates to q (`a = c_m (q - q*)`, `v = v_n + gamma dt (a - a_n)`), so `dR/dq = K_T + c_v C +
    /// c_m M` with `K_T = df_int/dq`, `C = df/dv` and `M = df/da`: `internal` and
    /// `inertia_forces` form it for given `(c_m, c_v)`. Checked entry by entry against central
    /// differences of the forces, on a damped tree with point masses (one with rotary inertia),
    /// gravity and a moving frame, turned by tenths of a radian at its nodes. At v = 0 the
    /// velocity-quadratic inertia has no derivative in v (central differences cancel it) and the
    /// damping force none in q, so there the three matrices are exact.
    #[test]
    fn the_newton_matrix_is_the_derivative_of_the_forces() {
        use crate::model::structure::Material;
        use crate::model::structure::{Beam, Layout, Mount, PointMass};
        let material = Material::PAPER;
        let layout = Layout {
            beams: vec![
                Beam { length: 3.0, angle: 0.35, elements: 3, material },
                Beam { length: 1.5, angle: 1.9, elements: 2, material },
            ],
            mounts: vec![Mount::Hub { root: [0.8, -0.3] }, Mount::Beam(0)],
            names: vec!["arm".into(), "tip".into()],
            masses: vec![
                PointMass { beam: 0, s: 1.3, mass: 0.7, inertia: 0.0 },
                PointMass { beam: 1, s: 1.5, mass: 0.25, inertia: 0.02 },
            ],
        };
        let model =
            NonlinearModel::new(&Structure::new(&layout)).with_damping(Some(Rayleigh { alpha: 0.3, beta: 2e-3 }));
        let n = model.dofs();
        let q: Vec<f64> = (0..n)
            .map(|i| if i % NODE_DOFS == 2 { 0.3 * (0.7 * i as f64).sin() } else { 1e-3 * (1.3 * i as f64).cos() })
            .collect();
        let a: Vec<f64> = (0..n).map(|i| (0.9 * i as f64).sin()).collect();
        let v = vec![0.0; n];
        let roots = vec![[0.0; 3]; model.structure.nodes().len()];
        let (g, frame) = ([0.4, -9.81], ([0.1, 0.2], [0.3, -0.1], 0.7));
        // (internal force, whole force) at (q, v, a), and Newton's matrix for (c_m, c_v) into `tangent`.
        let forces = |q: &[f64], v: &[f64], a: &[f64], (c_m, c_v): (f64, f64), mut tangent: Option<&mut BandMatrix>| {
            let mut internal = vec![0.0; n];
            model.internal(q, &roots, Some((v, &roots, c_v)), &mut internal, tangent.as_deref_mut(), None);
            let mut whole = internal.clone();
            let state = Kinematics { q, v, a, roots: &roots, roots_v: &roots, roots_a: &roots, field: None };
            model.inertia_forces(&state, g, frame, c_m, c_v, 0.0, &mut whole, tangent, None);
            (internal, whole)
        };
        let newton = |factors: (f64, f64)| {
            let mut tangent = model.zeros();
            forces(&q, &v, &a, factors, Some(&mut tangent));
            tangent
        };
        // Factors of the time loop's size (c_m = 4 / dt^2, c_v = 2 / dt at dt = 1 ms), so that M and C
        // stand out of K_T's round-off when it is subtracted.
        let (c_m, c_v) = (4e6, 2e3);
        let (plain, with_mass, with_damping) = (newton((0.0, 0.0)), newton((c_m, 0.0)), newton((0.0, c_v)));
        // Column j of d(force)/dx by central differences, x one of q, v, a (`which`), step h.
        let column = |which: usize, j: usize, h: f64| {
            let shifted = |sign: f64| {
                let mut x = [q.clone(), v.clone(), a.clone()];
                x[which][j] += sign * h;
                let (internal, whole) = forces(&x[0], &x[1], &x[2], (0.0, 0.0), None);
                if which == 0 {
                    internal
                } else {
                    whole
                }
            };
            let (up, down) = (shifted(1.0), shifted(-1.0));
            up.iter().zip(&down).map(|(u, d)| (u - d) / (2.0 * h)).collect::<Vec<f64>>()
        };
        let largest = |m: &dyn Fn(usize, usize) -> f64| {
            (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| m(i, j).abs()).fold(0.0, f64::max)
        };
        let k_t = |i: usize, j: usize| plain.get(i, j);
        let mass = |i: usize, j: usize| (with_mass.get(i, j) - plain.get(i, j)) / c_m;
        let damping = |i: usize, j: usize| (with_damping.get(i, j) - plain.get(i, j)) / c_v;
        let mut worst = [0.0_f64; 3];
        for (w, (which, matrix, h)) in
            [(0, &k_t as &dyn Fn(usize, usize) -> f64, 1e-6), (2, &mass, 1.0), (1, &damping, 1.0)]
                .into_iter()
                .enumerate()
        {
            let scale = largest(matrix);
            for j in 0..n {
                let fd = column(which, j, h);
                for i in 0..n {
                    worst[w] = worst[w].max((fd[i] - matrix(i, j)).abs() / scale);
                }
            }
        }
        // Measured: 8.4e-11 (K_T, the differences' truncation), 2.6e-11 (M, their round-off in
        // forces of 1e5 N), 2.5e-16 (C).
        assert!(
            worst[0] < 1e-9 && worst[1] < 1e-9 && worst[2] < 1e-12,
            "largest mismatches (of each matrix's largest entry): K_T {}, M {}, C {}",
            worst[0],
            worst[1],
            worst[2]
        );
    }

    /// A 3 m beam of `material` in `elements` rooted off the hub's centre at (0.8, -0.3) m and at
    /// 0.35 rad, 0.7 kg (0.05 kg m^2) at its root: what the hub body's coupling is checked on.
    fn arm_with_a_root_mass(material: crate::model::structure::Material, elements: usize) -> NonlinearModel {
        use crate::model::structure::{Beam, Layout, Mount, PointMass};
        let layout = Layout {
            beams: vec![Beam { length: 3.0, angle: 0.35, elements, material }],
            mounts: vec![Mount::Hub { root: [0.8, -0.3] }],
            names: vec!["arm".into()],
            masses: vec![PointMass { beam: 0, s: 0.0, mass: 0.7, inertia: 0.05 }],
        };
        NonlinearModel::new(&Structure::new(&layout))
    }

    /// The hub body's rows of Newton's matrix are the derivatives of its forces: with the clamped
    /// nodes following the hub's coordinates h = (x, y, theta) (a beam rooted off the centre, a
    /// mass with rotary inertia at its root), `internal`'s border is d f_free/dh and its corner
    /// d(G^T f_c)/dh, the curvature term included; `inertia_forces`' border and corner are the
    /// same forces' derivatives with respect to the hub's acceleration h''. Checked entry by entry
    /// against central differences, at a deformed state and a hub turned by 0.4 rad.
    #[test]
    fn the_hub_rows_are_the_derivatives_of_its_forces() {
        let model = arm_with_a_root_mass(crate::model::structure::Material::PAPER, 3);
        let n = model.dofs();
        let q: Vec<f64> = (0..n)
            .map(
                |i| if i % NODE_DOFS == 2 { 0.3 + 0.1 * (0.7 * i as f64).sin() } else { 1e-2 * (1.3 * i as f64).cos() },
            )
            .collect();
        let (v, a) = (vec![0.0; n], vec![0.0; n]);
        let hub_at = |h: [f64; 3], acceleration: [f64; 3]| HubInstant {
            position: [h[0], h[1]],
            acceleration: [acceleration[0], acceleration[1]],
            angle: h[2],
            omega_dot: acceleration[2],
            ..HubInstant::default()
        };
        // (free forces, hub forces, coupling with its matrix) of the internal forces at h, and of
        // the inertia forces at h'' (h = (0.1, -0.2, 0.4)).
        let internal = |h: [f64; 3]| {
            let clamps = Clamps::at(&model, &hub_at(h, [0.0; 3]));
            let (mut force, mut out) = (vec![0.0; n], HubCoupling::zeros(n));
            let share = HubShare { angle: h[2], factors: Some(1.0), out: &mut out };
            model.internal(&q, &clamps.x, None, &mut force, None, Some(share));
            (force, out)
        };
        let h0 = [0.1, -0.2, 0.4];
        let inertia = |acceleration: [f64; 3]| {
            let clamps = Clamps::at(&model, &hub_at(h0, acceleration));
            let state = clamps.kinematics(&q, &v, &a);
            let (mut force, mut out) = (vec![0.0; n], HubCoupling::zeros(n));
            let share = HubShare { angle: h0[2], factors: Some((1.0, 0.0)), out: &mut out };
            model.inertia_forces(
                &state,
                [0.0, 0.0],
                ([0.0; 2], [0.0; 2], 0.0),
                1.0,
                0.0,
                0.0,
                &mut force,
                None,
                Some(share),
            );
            (force, out)
        };
        for (name, evaluate, at, step) in [
            ("internal", &internal as &dyn Fn([f64; 3]) -> (Vec<f64>, HubCoupling), h0, 1e-6),
            ("inertia", &inertia, [0.3, -0.5, 0.7], 1e-3),
        ] {
            let (_, coupling) = evaluate(at);
            for j in 0..3 {
                let (mut plus, mut minus) = (at, at);
                plus[j] += step;
                minus[j] -= step;
                let ((fp, hp), (fm, hm)) = (evaluate(plus), evaluate(minus));
                let scale = coupling.border[j].iter().fold(coupling.corner.abs().max(), |m, x| m.max(x.abs()));
                for i in 0..n {
                    let fd = (fp[i] - fm[i]) / (2.0 * step);
                    assert!((fd - coupling.border[j][i]).abs() < 1e-6 * scale, "{name}: border {j}, row {i}: {fd}");
                }
                for r in 0..3 {
                    let fd = (hp.force[r] - hm.force[r]) / (2.0 * step);
                    assert!((fd - coupling.corner[(r, j)]).abs() < 1e-6 * scale, "{name}: corner ({r}, {j}): {fd}");
                }
            }
            assert!(coupling.corner.abs().max() > 0.0 && coupling.border[0].iter().any(|x| *x != 0.0));
        }
    }

    /// The corner's curvature term of the point masses the hub carries, `-(R r0) . f`: with the
    /// hub at rest (no rate, no angular acceleration) their force `m (a - g)` does not change as
    /// the hub turns, so the hub force's derivative with respect to theta is that term alone (the
    /// beam massless, so that only the carried mass has inertia; its centre accelerating and
    /// gravity slanted, so that both of the force's components act).
    #[test]
    fn the_carried_masses_lever_turns_with_the_hub() {
        use crate::model::structure::Material;
        let model = arm_with_a_root_mass(Material { mass_per_length: 0.0, ..Material::PAPER }, 2);
        let n = model.dofs();
        let zero = vec![0.0; n];
        let hub_force = |theta: f64| {
            let hub =
                HubInstant { position: [0.1, -0.2], acceleration: [0.3, -0.5], angle: theta, ..HubInstant::default() };
            let clamps = Clamps::at(&model, &hub);
            let state = clamps.kinematics(&zero, &zero, &zero);
            let (mut force, mut out) = (vec![0.0; n], HubCoupling::zeros(n));
            let share = HubShare { angle: theta, factors: Some((0.0, 1.0)), out: &mut out };
            model.inertia_forces(
                &state,
                [0.4, -9.81],
                ([0.0; 2], [0.0; 2], 0.0),
                1.0,
                0.0,
                0.0,
                &mut force,
                None,
                Some(share),
            );
            out
        };
        let (theta, h) = (0.4, 1e-6);
        let at = hub_force(theta);
        let (plus, minus) = (hub_force(theta + h), hub_force(theta - h));
        for r in 0..3 {
            let fd = (plus.force[r] - minus.force[r]) / (2.0 * h);
            assert!((fd - at.corner[(r, 2)]).abs() < 1e-8, "corner ({r}, 2): {} against {fd}", at.corner[(r, 2)]);
        }
        assert!(at.corner[(2, 2)].abs() > 0.1, "the lever's term is there: {}", at.corner[(2, 2)]);
    }

    #[test]
    fn rigid_motion_has_no_internal_force() {
        let el = Corotational { length: 1.0, angle: -0.5, ea: 1e6, ei: 1e3, rho: 1.0, nodes: [0, 1], dofs: [None; 6] };
        let (x1, x2) = ([0.0, 0.0], [0.5f64.cos(), -0.5f64.sin()]);
        let a = 2.5_f64; // a large rigid rotation about node 1, plus a translation
        let rot = |p: [f64; 2]| [a.cos() * p[0] - a.sin() * p[1], a.sin() * p[0] + a.cos() * p[1]];
        let p2 = rot(x2);
        let d = Vector6::new(0.3, -0.2, a, p2[0] - x2[0] + 0.3, p2[1] - x2[1] - 0.2, a);
        let (f, _, _) = el.force_and_tangent(x1, x2, &d, None);
        assert!(f.abs().max() < 1e-7, "{f}");
    }
}
