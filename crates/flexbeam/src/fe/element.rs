//! The planar frame element: one element's matrices and load vectors in the rotating hub frame.
//!
//! Two nodes, DOFs `(u, v, phi)` per node in hub components a1, a2 (paper eq. 9 rotates them into
//! the beam axes b1, b2). Axial displacement is linear, transverse displacement Hermite cubic
//! (paper eq. 3). Every integral is evaluated by 4-point Gauss-Legendre quadrature, exact for
//! polynomials up to degree 7; the integrands here are at most degree 6.

use nalgebra::{Matrix2x6, Matrix6, RowVector6, Vector2, Vector6};

use crate::model::motion::{LoadTerm, PerTerm};
use crate::model::structure::Element;

/// Section loads per beam root and sample: `[M, Q, N]` (N m, N, N) for each beam, in beam order.
pub const PER_BEAM: usize = 3;

/// The loads a beam applies to its support, `-r_a`, from the root element's force on its inboard
/// node `r_a = (r_1, r_2, r_phi)` in hub components, turned into the beam's axes at angle `angle`:
/// `[M, Q, N] = [-r_phi, -(-sin r_1 + cos r_2), -(cos r_1 + sin r_2)]`.
pub(crate) fn from_support_force(r: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    [-r[2], s * r[0] - c * r[1], -(c * r[0] + s * r[1])]
}

/// Gauss-Legendre points and weights on [0, 1].
pub(crate) const GAUSS: [(f64, f64); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
    (0.330_009_478_207_571_87, 0.326_072_577_431_273_07),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
];

/// 3-point Gauss-Legendre points and weights on [0, 1] (exact to degree 5), for the nonlinear
/// model's cubic-field inertia.
pub(crate) const GAUSS_3: [(f64, f64); 3] =
    [(0.112_701_665_379_258_31, 5.0 / 18.0), (0.5, 4.0 / 9.0), (0.887_298_334_620_741_7, 5.0 / 18.0)];

/// 2-point Gauss-Legendre points and weights on [0, 1], for the output recovery (and the
/// nonlinear model's linear-field inertia).
pub(crate) const GAUSS_2: [(f64, f64); 2] = [(0.211_324_865_405_187_1, 0.5), (0.788_675_134_594_812_9, 0.5)];

/// Interpolation rows at `xi = x / l` for the local DOFs `(u1, v1, phi1, u2, v2, phi2)`.
struct Shape {
    /// Axial u(x) and its x-derivative.
    u: RowVector6<f64>,
    du: RowVector6<f64>,
    /// Transverse v(x) (Hermite cubic) and its first and second x-derivatives.
    v: RowVector6<f64>,
    dv: RowVector6<f64>,
    ddv: RowVector6<f64>,
}

impl Shape {
    fn at(xi: f64, l: f64) -> Self {
        let (x2, x3) = (xi * xi, xi * xi * xi);
        Self {
            u: RowVector6::new(1.0 - xi, 0.0, 0.0, xi, 0.0, 0.0),
            du: RowVector6::new(-1.0 / l, 0.0, 0.0, 1.0 / l, 0.0, 0.0),
            v: RowVector6::new(
                0.0,
                1.0 - 3.0 * x2 + 2.0 * x3,
                l * (xi - 2.0 * x2 + x3),
                0.0,
                3.0 * x2 - 2.0 * x3,
                l * (x3 - x2),
            ),
            dv: RowVector6::new(
                0.0,
                (6.0 * x2 - 6.0 * xi) / l,
                1.0 - 4.0 * xi + 3.0 * x2,
                0.0,
                (6.0 * xi - 6.0 * x2) / l,
                3.0 * x2 - 2.0 * xi,
            ),
            ddv: RowVector6::new(
                0.0,
                (12.0 * xi - 6.0) / (l * l),
                (6.0 * xi - 4.0) / l,
                0.0,
                (6.0 - 12.0 * xi) / (l * l),
                (6.0 * xi - 2.0) / l,
            ),
        }
    }

    /// S_loc: the 2x6 map from local DOFs to the displacement in beam axes (b1, b2).
    fn local(&self) -> Matrix2x6<f64> {
        let mut s = Matrix2x6::zeros();
        s.set_row(0, &self.u);
        s.set_row(1, &self.v);
        s
    }
}

/// Second-order kinematics of one element (issue 8): the vector from the deformed first node to
/// the deformed second node, `int_0^l (1 + u'(x)) (cos psi, sin psi) dx` with
/// `psi = theta + v'(x)`, by 2-point Gauss quadrature (exact to cubics: for a beam of curvature
/// kappa the error per element is about l^5 kappa^4 / 4320, below 1e-12 m for 0.5 m elements
/// bent to a 10 m radius). It keeps the foreshortening
/// `-1/2 int v'^2 dx` that a linear displacement field drops, and carries the rotation of a
/// joint to the next beam.
#[derive(Clone, Debug)]
pub(crate) struct ChordRule {
    /// Per Gauss point: the weight w l, and the rows giving u' and v' from hub-frame DOFs.
    points: [(f64, RowVector6<f64>, RowVector6<f64>); 2],
    /// cos and sin of the beam angle theta.
    cos: f64,
    sin: f64,
}

impl ChordRule {
    /// The deformed chord for hub-frame element DOFs `d`, m.
    pub fn chord(&self, d: &Vector6<f64>) -> [f64; 2] {
        self.points.iter().fold([0.0, 0.0], |acc, (wl, du, dv)| {
            let stretch = wl * (1.0 + (du * d)[0]);
            // psi = theta + v': rotate (cos v', sin v') by theta.
            let (s, c) = small_sin_cos((dv * d)[0]);
            let (cos_psi, sin_psi) = (self.cos * c - self.sin * s, self.sin * c + self.cos * s);
            [acc[0] + stretch * cos_psi, acc[1] + stretch * sin_psi]
        })
    }
}

/// `(sin x, cos x)`: Taylor polynomials for the small slopes of a beam (|x| < 0.1), the library
/// function otherwise. The first left-out terms, `x^11 / 11!` and `x^10 / 10!`, are below 3e-17:
/// for cos that is under half the spacing of doubles near 1 (5.6e-17), so a further term could
/// not change its result by more than the last bit.
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= 0.1 {
        return x.sin_cos();
    }
    const S: [f64; 5] = [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0];
    const C: [f64; 5] = [1.0, -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0];
    let x2 = x * x;
    let sin = x * S.iter().rev().fold(0.0, |acc, k| acc * x2 + k);
    let cos = C.iter().rev().fold(0.0, |acc, k| acc * x2 + k);
    (sin, cos)
}

/// The acceleration (hub components) of the point at r0 of the hub frame per unit load
/// coefficient c_j, `a_hat_j = (e1, e2, J r0, -r0)` for `c = (a_A1, a_A2, omega', omega^2)`: a
/// mass dm there carries the inertia load `-dm a_hat_j` per unit c_j.
pub fn unit_acceleration(j: LoadTerm, r0: [f64; 2]) -> [f64; 2] {
    match j {
        LoadTerm::HubX => [1.0, 0.0],
        LoadTerm::HubY => [0.0, 1.0],
        LoadTerm::SpinAcceleration => quarter_turn(r0),
        LoadTerm::SpinSquared => [-r0[0], -r0[1]],
    }
}

/// J = [[0, -1], [1, 0]] applied to a 2-vector (a quarter turn counterclockwise).
pub(crate) fn quarter_turn(r: [f64; 2]) -> [f64; 2] {
    [-r[1], r[0]]
}

impl Element {
    /// Unit vector along the beam axis b1, hub components.
    pub fn axis(&self) -> [f64; 2] {
        [self.angle.cos(), self.angle.sin()]
    }

    /// Undeformed position r0(x) of the point at distance x from the first node.
    pub fn position(&self, x: f64) -> [f64; 2] {
        let b1 = self.axis();
        [self.origin[0] + x * b1[0], self.origin[1] + x * b1[1]]
    }

    /// T: hub-frame element DOFs to local DOFs (paper eq. 9), `d_local = T d_hub`.
    pub fn transformation(&self) -> Matrix6<f64> {
        let (c, s) = (self.angle.cos(), self.angle.sin());
        let mut t = Matrix6::zeros();
        for node in 0..2 {
            let o = 3 * node;
            t[(o, o)] = c;
            t[(o, o + 1)] = s;
            t[(o + 1, o)] = -s;
            t[(o + 1, o + 1)] = c;
            t[(o + 2, o + 2)] = 1.0;
        }
        t
    }

    /// `sum_g w_g l F(x_g)` over the Gauss points, with F built from the shape at x.
    fn integrate<F: Fn(&Shape, f64) -> Matrix6<f64>>(&self, integrand: F) -> Matrix6<f64> {
        let l = self.length;
        GAUSS.iter().map(|&(xi, w)| integrand(&Shape::at(xi, l), xi * l) * (w * l)).sum()
    }

    /// Moves a local-DOF matrix to hub DOFs: `T^T A T`.
    fn in_hub_frame(&self, local: Matrix6<f64>) -> Matrix6<f64> {
        let t = self.transformation();
        t.transpose() * local * t
    }

    /// Consistent mass `M_e = int rho S^T S dx` (paper eq. 19, with the axial part).
    pub fn mass(&self) -> Matrix6<f64> {
        let rho = self.material.mass_per_length;
        // S = R S_loc T with R orthogonal, so S^T S = T^T S_loc^T S_loc T.
        self.in_hub_frame(self.integrate(|sh, _| rho * sh.local().transpose() * sh.local()))
    }

    /// Gyroscopic matrix `G_e = int rho S^T J S dx` (skew; Coriolis and Euler terms, docs/design.md).
    pub fn gyroscopic(&self) -> Matrix6<f64> {
        let rho = self.material.mass_per_length;
        // R^T J R = J for a plane rotation, so G_e = T^T (int rho S_loc^T J S_loc) T, and
        // S_loc^T J S_loc = N_v^T N_u - N_u^T N_v.
        self.in_hub_frame(self.integrate(|sh, _| rho * (sh.v.transpose() * sh.u - sh.u.transpose() * sh.v)))
    }

    /// Elastic stiffness `K_e = int (EI v''^T v'' + EA u'^T u') dx` (paper eq. 20 plus axial).
    pub fn stiffness(&self) -> Matrix6<f64> {
        self.in_hub_frame(self.local_stiffness())
    }

    /// `K_e` in the element's local DOFs `(u_a, w_a, phi_a, u_b, w_b, phi_b)`.
    pub(crate) fn local_stiffness(&self) -> Matrix6<f64> {
        let (ea, ei) = (self.material.ea(), self.material.ei());
        self.integrate(|sh, _| ei * sh.ddv.transpose() * sh.ddv + ea * sh.du.transpose() * sh.du)
    }

    /// [`unit_acceleration`] at distance x from the first node.
    fn unit_acceleration(&self, j: LoadTerm, x: f64) -> [f64; 2] {
        unit_acceleration(j, self.position(x))
    }

    /// Distributed unit load j along the beam axis b1, N/m per unit c_j (linear in x).
    pub(crate) fn axial_unit_load(&self, j: LoadTerm, x: f64) -> f64 {
        let a = self.unit_acceleration(j, x);
        let b1 = self.axis();
        -self.material.mass_per_length * (a[0] * b1[0] + a[1] * b1[1])
    }

    /// Consistent unit load vectors `f_je = -int rho S^T a_hat_j dx` (docs/design.md, `f(t)`).
    pub(crate) fn unit_loads(&self) -> PerTerm<Vector6<f64>> {
        let rho = self.material.mass_per_length;
        let l = self.length;
        let (c, s) = (self.angle.cos(), self.angle.sin());
        let t = self.transformation();
        PerTerm::from_fn(|j| {
            let local: Vector6<f64> = GAUSS
                .iter()
                .map(|&(xi, w)| {
                    let a = self.unit_acceleration(j, xi * l);
                    // hub components -> beam axes
                    let a_local = Vector2::new(c * a[0] + s * a[1], -s * a[0] + c * a[1]);
                    Shape::at(xi, l).local().transpose() * a_local * (-rho * w * l)
                })
                .sum();
            t.transpose() * local
        })
    }

    /// Geometric stiffness `int N(x) v'^T v' dx` for an axial force (tension positive)
    /// `N(x) = n0 - p0 x - p1 x^2 / 2`, the exact force under the distributed axial load
    /// `p(x) = p0 + p1 x` (docs/design.md, "The equations"; paper eq. 21 for a single beam).
    pub(crate) fn geometric_stiffness(&self, n0: f64, p0: f64, p1: f64) -> Matrix6<f64> {
        self.in_hub_frame(self.integrate(|sh, x| (n0 - p0 * x - 0.5 * p1 * x * x) * sh.dv.transpose() * sh.dv))
    }

    /// The element's second-order kinematics, precomputed for evaluation at many samples.
    pub(crate) fn chord_rule(&self) -> ChordRule {
        let (l, t) = (self.length, self.transformation());
        ChordRule {
            points: GAUSS_2.map(|(xi, w)| {
                let sh = Shape::at(xi, l);
                (w * l, sh.du * t, sh.dv * t)
            }),
            cos: self.angle.cos(),
            sin: self.angle.sin(),
        }
    }

    /// Axial force at the first node from the element's nodal forces `r = K_e q_e - f_e` (hub
    /// frame): the inboard side pulls with `-N(0)` along b1.
    pub(crate) fn axial_force_at_start(&self, nodal_forces: &Vector6<f64>) -> f64 {
        -(self.transformation() * nodal_forces)[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::structure::Material;

    fn element(angle_deg: f64) -> Element {
        Element { length: 0.7, angle: angle_deg.to_radians(), origin: [1.0, -2.0], material: Material::PAPER }
    }

    #[test]
    fn stiffness_matches_closed_form_local_matrix() {
        let e = element(0.0);
        let (l, ea, ei) = (e.length, e.material.ea(), e.material.ei());
        let k = e.stiffness();
        let expect = [
            (0, 0, ea / l),
            (0, 3, -ea / l),
            (1, 1, 12.0 * ei / l.powi(3)),
            (1, 2, 6.0 * ei / l.powi(2)),
            (2, 2, 4.0 * ei / l),
            (2, 5, 2.0 * ei / l),
            (4, 5, -6.0 * ei / l.powi(2)),
        ];
        for (i, j, v) in expect {
            assert!((k[(i, j)] - v).abs() < 1e-12 * v.abs(), "K[{i},{j}] = {} vs {v}", k[(i, j)]);
        }
    }

    #[test]
    fn mass_matches_closed_form_and_is_invariant_under_rotation() {
        let e = element(0.0);
        let (l, rho) = (e.length, e.material.mass_per_length);
        let m = e.mass();
        assert!((m[(0, 0)] - rho * l / 3.0).abs() < 1e-14);
        assert!((m[(1, 1)] - 156.0 * rho * l / 420.0).abs() < 1e-14);
        assert!((m[(1, 2)] - 22.0 * rho * l * l / 420.0).abs() < 1e-14);
        assert!((m[(2, 5)] + 3.0 * rho * l.powi(3) / 420.0).abs() < 1e-14);
        // A rigid translation in any direction carries the element's whole mass.
        let r = element(33.0);
        let mr = r.mass();
        let d = Vector6::new(0.6, 0.8, 0.0, 0.6, 0.8, 0.0);
        assert!(((d.transpose() * mr * d)[0] - rho * l).abs() < 1e-13);
    }

    #[test]
    fn deformed_chord_keeps_foreshortening() {
        // A uniform slope v' = a (rigid rotation of the element by a about its first node):
        // the chord keeps its length and turns by a.
        let e = element(20.0);
        let a = 0.3_f64;
        let local = Vector6::new(0.0, 0.0, a, 0.0, a * e.length, a);
        let chord = e.chord_rule().chord(&(e.transformation().transpose() * local));
        let expect = [e.length * (e.angle + a).cos(), e.length * (e.angle + a).sin()];
        // v' = a exactly, so cos and sin of a constant integrate exactly.
        assert!((chord[0] - expect[0]).abs() < 1e-14 && (chord[1] - expect[1]).abs() < 1e-14);
    }

    #[test]
    fn small_angle_sin_cos_is_exact_to_round_off() {
        for x in [-0.0999, -0.05, -1e-3, 0.0, 1e-8, 0.02, 0.0999, 0.3, -2.0] {
            let (s, c) = small_sin_cos(x);
            assert!((s - x.sin()).abs() < 2e-17 && (c - x.cos()).abs() < 2e-16, "{x}: {s} {c}");
        }
    }

    #[test]
    fn gyroscopic_is_skew_and_unit_loads_sum_to_inertia() {
        let e = element(-57.0);
        let g = e.gyroscopic();
        assert!((g + g.transpose()).abs().max() < 1e-15);
        let f = e.unit_loads();
        let m = e.material.mass_per_length * e.length;
        // Translational unit accelerations: total force -m along the axis of acceleration.
        let (fx, fy, fw) = (&f[LoadTerm::HubX], &f[LoadTerm::HubY], &f[LoadTerm::SpinSquared]);
        assert!((fx[0] + fx[3] + m).abs() < 1e-13 && (fx[1] + fx[4]).abs() < 1e-13);
        assert!((fy[1] + fy[4] + m).abs() < 1e-13 && (fy[0] + fy[3]).abs() < 1e-13);
        // Centrifugal unit load: total force m r_c with r_c the element centre.
        let rc = e.position(0.5 * e.length);
        assert!((fw[0] + fw[3] - m * rc[0]).abs() < 1e-12);
        assert!((fw[1] + fw[4] - m * rc[1]).abs() < 1e-12);
    }
}
