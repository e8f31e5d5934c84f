//! Natural frequencies of the rotating structure and its critical speeds.
//!
//! At a constant spin omega (hub point fixed) the free motion about the steady state obeys
//! `M q'' + 2 omega G q' + K_eff q = 0`, `K_eff = K + omega^2 K_G4 - omega^2 M` (no `K_G4` for the
//! conventional linear model). Two spectra are given:
//! - without Coriolis, the symmetric problem `K_eff x = lambda M x`, reported as the signed
//!   frequency `sign(lambda) sqrt(|lambda|)`: it passes through zero where `K_eff` loses
//!   definiteness, which is where the model becomes unstable;
//! - with Coriolis (and the structural damping `C_d`, when there is one), the quadratic
//!   eigenproblem `(s^2 M + s (C_d + 2 omega G) + K_eff) x = 0`, solved in first-order form;
//!   frequencies are `|Im s|`, damping ratios `-Re s / |s|`, and `Re s` is each mode's growth
//!   rate (zero for a stable, undamped system). A real part below `1e-9` times the spectrum's
//!   largest `|s|` is round-off and counts as 0, so stability is decided relative to the
//!   frequencies.
//!
//! A hub with inertia of its own, free to turn ([`free_hub_spectrum`]), adds its angle to the
//! coordinates; the spectrum at rest is then that of the coupled hub and beams.

use nalgebra::{Complex, DMatrix};

use crate::analysis::statics::steady_state;
use crate::fe::assembly::{LinearSystem, RigidBody};
use crate::model::motion::{LoadTerm, PerTerm};
use crate::model::structure::Structure;
use crate::solve::linalg::{
    backward_error, critical_load_factor, dot, symmetric_pencil_eigen, BandMatrix, EigenError, EigenPairs, Singular,
    RESIDUAL_LIMIT,
};

/// Frequencies at one spin rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// Spin rate, rad/s.
    pub omega: f64,
    /// Signed frequencies without Coriolis coupling, rad/s, ascending.
    pub without_coriolis: Vec<f64>,
    /// Frequencies with Coriolis coupling (and damping), rad/s, ascending (a divergent or an
    /// overdamped mode counts as 0).
    pub with_coriolis: Vec<f64>,
    /// The damping ratio of each of those modes, `-Re s / |s|`: 0 undamped, 1 critical. An
    /// overdamped mode's is its modal value `phi^T C_d phi / (2 w)` (exact for Rayleigh damping
    /// without Coriolis coupling); `None` for a divergent mode.
    pub damping_ratios: Vec<Option<f64>>,
    /// The growth rate `Re s` of each of those modes, 1/s: > 0 grows, < 0 decays; exactly 0 where
    /// `|Re s|` is round-off (below [`Spectrum::round_off`]).
    pub growth_rates: Vec<f64>,
    /// Largest real part of all the eigenvalues with Coriolis (not only the listed modes'), 1/s,
    /// 0 where that is round-off.
    pub growth_rate: f64,
    /// The size below which a real part is round-off, 1/s: [`ROUND_OFF`] times the largest
    /// `|s|` of the whole spectrum (its stiffest mode, not the lowest listed).
    pub round_off: f64,
}

/// Relative size of the round-off in the eigenvalues of the first-order form: its largest `|s|`
/// times this. (LAPACK-style Hessenberg QR is backward stable to a few ulps times the matrix
/// norm; 1e-9 leaves a margin of 10^6 over f64's 2.2e-16 for the error growth with the order.)
pub const ROUND_OFF: f64 = 1e-9;

impl Spectrum {
    /// Puts `count` rigid modes first: at 0 rad/s, undamped, not growing.
    fn lead_with_rigid_modes(&mut self, count: usize) {
        for _ in 0..count {
            self.without_coriolis.insert(0, 0.0);
            self.with_coriolis.insert(0, 0.0);
            self.damping_ratios.insert(0, Some(0.0));
            self.growth_rates.insert(0, 0.0);
        }
    }

    /// Stable when no eigenvalue has a real part above round-off.
    pub fn is_stable(&self) -> bool {
        self.growth_rate <= 0.0
    }

    /// Why the spectrum is unstable, in words (None when stable): the listed modes that grow, or
    /// the growth of a mode above them.
    pub fn instability(&self) -> Option<String> {
        if self.is_stable() {
            return None;
        }
        let growing: Vec<String> = (0..self.growth_rates.len())
            .filter(|&i| self.growth_rates[i] > 0.0)
            .map(|i| format!("mode {} grows at {:.3} 1/s", i + 1, self.growth_rates[i]))
            .collect();
        Some(if growing.is_empty() {
            format!("a mode above those listed grows at {:.3} 1/s", self.growth_rate)
        } else {
            growing.join(", ")
        })
    }
}

/// A real part, or exactly 0 when it is within round-off of 0.
fn beyond_round_off(re: f64, round_off: f64) -> f64 {
    if re.abs() <= round_off {
        0.0
    } else {
        re
    }
}

/// `K_eff = K + a_A1 K_G1 + a_A2 K_G2 + omega^2 (K_G4 - M_t)` (the geometric terms only when the
/// system has them).
fn effective_stiffness(system: &LinearSystem, omega: f64, hub_acceleration: [f64; 2]) -> BandMatrix {
    let mut k = system.stiffness.clone();
    system.effective_stiffness(&PerTerm([hub_acceleration[0], hub_acceleration[1], 0.0, omega * omega]), &mut k);
    k
}

/// The `count` lowest frequencies of `system` spinning steadily at `omega` with the hub point
/// accelerating steadily at `hub_acceleration` (hub components, m/s^2).
///
/// A 10 m cantilever built in code, clamped to the hub axis, at rest and spinning at 1 rad/s:
///
/// ```
/// use flexbeam::analysis::vibration::spectrum;
/// use flexbeam::fe::{assembly::assemble, stiffening::with_stiffening};
/// use flexbeam::model::structure::{Beam, Material, Structure};
///
/// let m = Material::PAPER;
/// let beam = Beam { length: 10.0, angle: 0.0, elements: 10, material: m };
/// let structure = Structure::chain(&[beam]);
/// let conventional = assemble(&structure);
/// let stiffened = with_stiffening(&structure, conventional.clone()).unwrap();
///
/// // At rest, Euler-Bernoulli's first root (1.875104)^2 sqrt(EI / (rho L^4)).
/// let w0 = 1.875104_f64.powi(2) * (m.ei() / (m.mass_per_length * 1e4)).sqrt();
/// let rest = spectrum(&stiffened, 0.0, [0.0, 0.0], 1).unwrap();
/// assert!((rest.without_coriolis[0] / w0 - 1.0).abs() < 1e-5);
///
/// // Spinning, the conventional model softens by exactly omega^2 (w^2 = w0^2 - omega^2), while
/// // the stiffened one stiffens with Southwell's in-plane coefficient, 1.1933 - 1 (exact as
/// // omega / w0 -> 0; here omega / w0 = 0.26).
/// let soft = spectrum(&conventional, 1.0, [0.0, 0.0], 1).unwrap().without_coriolis[0];
/// let stiff = spectrum(&stiffened, 1.0, [0.0, 0.0], 1).unwrap().without_coriolis[0];
/// assert!((soft.powi(2) - (w0 * w0 - 1.0)).abs() < 1e-4 * w0 * w0);
/// assert!((stiff.powi(2) / (w0 * w0 + 0.1933) - 1.0).abs() < 1e-3, "{stiff}");
/// ```
pub fn spectrum(
    system: &LinearSystem,
    omega: f64,
    hub_acceleration: [f64; 2],
    count: usize,
) -> Result<Spectrum, EigenError> {
    let k_band = effective_stiffness(system, omega, hub_acceleration);
    let modes = checked_pencil(&k_band, &system.mass, count)?;
    let signed = |l: f64| l.signum() * l.abs().sqrt();
    let without_coriolis: Vec<f64> = modes.values.iter().take(count).map(|&l| signed(l)).collect();

    // With Coriolis, in the M-orthonormal modes of K_eff (q = Phi eta): eta'' + C eta' + Lambda eta
    // = 0 with C = 2 omega Phi^T G Phi (skew). In first-order form on z = (S eta, eta'), S = |Lambda|^1/2,
    // z' = A z with A = [[0, S], [-sign(Lambda) S, -C]]: every entry is of the size of a frequency,
    // where the plain form [[0, I], [-M^-1 K_eff, ...]] spans their squares and loses the low
    // frequencies of a stiff structure to round-off. (A is skew for a stable undamped system.)
    // (Where Lambda_i = 0 the row is zero and the pair of zero eigenvalues is the mode's own.)
    let n = modes.values.len();
    let s: Vec<f64> = modes.values.iter().map(|l| l.abs().sqrt()).collect();
    let mut c = modes.vectors.transpose() * system.gyroscopic.to_dense() * &modes.vectors * (2.0 * omega);
    if let Some(d) = &system.damping {
        c += modes.vectors.transpose() * d.to_dense() * &modes.vectors;
    }
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = s[i];
        a[(n + i, i)] = -modes.values[i].signum() * s[i];
    }
    a.view_mut((n, n), (n, n)).copy_from(&(-&c));
    let eigenvalues = crate::solve::linalg::eigenvalues(&a)?;
    let scale = eigenvalues.iter().fold(1.0_f64, |s, z| s.max(z.norm()));
    let round_off = ROUND_OFF * scale;
    let growth_rate = beyond_round_off(eigenvalues.iter().fold(f64::NEG_INFINITY, |g, z| g.max(z.re)), round_off);
    let mut modes_found = modes_of(&eigenvalues, &s, &c, round_off);
    modes_found.sort_by(|a, b| a.order.total_cmp(&b.order));
    modes_found.truncate(count);
    let with_coriolis = modes_found.iter().map(|m| m.frequency).collect();
    let damping_ratios = modes_found.iter().map(|m| m.damping_ratio).collect();
    let growth_rates = modes_found.iter().map(|m| m.growth_rate).collect();
    Ok(Spectrum { omega, without_coriolis, with_coriolis, damping_ratios, growth_rates, growth_rate, round_off })
}

/// The structure at rest on a hub of inertia J free to turn about its centre. With the hub angle
/// theta beside q, `M q'' + b theta'' + K q = 0` and `b^T q'' + J_t theta'' = tau`, where `b =
/// -f_omega'` couples the hub's rotation to the beams (the Euler load per unit angular
/// acceleration, negated) and `J_t = J + j_b`, j_b the undeformed structure's rigid inertia
/// about the centre ([`RigidBody`]). Eliminating theta'' leaves the pencil
/// `(K, M - b b^T / J_t)` of the flexible modes; the rigid rotation of hub and beams together
/// (q = 0) is the other mode, at 0 rad/s. A hub of mass m floating free adds its centre's
/// translation: the coordinates h = (x, y, theta), the borders `B = -(f_a1, f_a2, f_omega')`
/// and the rigid mass matrix `R = [[m_t, 0, -S_2], [0, m_t, S_1], [-S_2, S_1, J_t]]` (m_t the
/// total mass, S the structure's first moment about the centre), the pencil `(K, M - B R^-1
/// B^T)` and three rigid modes.
pub(crate) struct FreeHub {
    /// The flexible modes' system: M the Schur complement `M - B R^-1 B^T` (full), K, C_d.
    pub(crate) flexible: LinearSystem,
    /// B's columns, one per hub coordinate (x, y where the hub floats, then theta): kg, kg, kg m.
    pub(crate) borders: Vec<Vec<f64>>,
    /// R over the same coordinates (kg, kg m, kg m^2).
    pub(crate) rigid: DMatrix<f64>,
}

impl FreeHub {
    /// About a fixed pivot (`mass` None) or floating free with the hub's own mass.
    pub(crate) fn new(system: &LinearSystem, structure: &Structure, inertia: f64, mass: Option<f64>) -> FreeHub {
        let n = system.order();
        let border = |term: LoadTerm| -> Vec<f64> { system.loads[term].iter().map(|f| -f).collect() };
        let b = border(LoadTerm::SpinAcceleration);
        let body = RigidBody::of(structure);
        let total = inertia + body.inertia;
        let (borders, rigid) = match mass {
            None => (vec![b], DMatrix::from_element(1, 1, total)),
            Some(m) => {
                let (m_t, s) = (m + body.mass, body.first_moment);
                #[rustfmt::skip]
                let rigid = DMatrix::from_row_slice(3, 3, &[
                    m_t, 0.0, -s[1],
                    0.0, m_t, s[0],
                    -s[1], s[0], total,
                ]);
                (vec![border(LoadTerm::HubX), border(LoadTerm::HubY), b], rigid)
            }
        };
        let inverse = rigid.clone().try_inverse().expect("a rigid mass matrix with a positive mass is definite");
        // The rank-k term fills the mass matrix: every matrix in the full band.
        let full = |m: &BandMatrix| {
            let (kl, ku) = m.bandwidths();
            let mut out = BandMatrix::zeros(n, n - 1, n - 1);
            for i in 0..n {
                for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                    out.set(i, j, m.get(i, j));
                }
            }
            out
        };
        let mut flexible_mass = full(&system.mass);
        subtract_coupling(&mut flexible_mass, &borders, &inverse);
        let flexible = LinearSystem {
            mass: flexible_mass,
            centrifugal: None,
            gyroscopic: full(&system.gyroscopic),
            stiffness: full(&system.stiffness),
            geometric: None,
            loads: system.loads.clone(),
            damping: system.damping.as_ref().map(full),
            elastic: None,
        };
        FreeHub { flexible, borders, rigid }
    }

    /// b, the rotation's border (kg m).
    pub(crate) fn coupling(&self) -> &[f64] {
        self.borders.last().expect("a hub turns")
    }

    /// J_t, kg m^2.
    pub(crate) fn total_inertia(&self) -> f64 {
        let k = self.borders.len();
        self.rigid[(k - 1, k - 1)]
    }
}

/// The spectrum at rest of the structure on a hub of inertia `inertia` (kg m^2) free to turn
/// about its centre, or with `mass` (kg) floating free ([`FreeHub`]): the rigid modes first, at 0
/// rad/s and undamped, then the flexible modes.
pub fn free_hub_spectrum(
    system: &LinearSystem,
    structure: &Structure,
    inertia: f64,
    mass: Option<f64>,
    count: usize,
) -> Result<Spectrum, EigenError> {
    let hub = FreeHub::new(system, structure, inertia, mass);
    let rigid = hub.borders.len();
    let mut s = spectrum(&hub.flexible, 0.0, [0.0, 0.0], count.saturating_sub(rigid).max(1))?;
    s.lead_with_rigid_modes(rigid);
    for list in [&mut s.without_coriolis, &mut s.with_coriolis, &mut s.growth_rates] {
        list.truncate(count);
    }
    s.damping_ratios.truncate(count);
    Ok(s)
}

/// A hub about a fixed pivot at rest under gravity `g` (inertial axes, the hub's at its starting
/// angle), held there: the structure sags to `q_s`, `K_eff q_s = c_x f_x + c_y f_y` with the
/// frame's `c = R^T (X'' - g) = -g` and `K_eff = K + c_x K_Gx + c_y K_Gy` (its weight's axial
/// load stiffens it); turning the hub by theta turns gravity in its frame, `dc = (-g_y, g_x)
/// theta`. The stiffness about that state over `(q, theta)` is the potential's Hessian to first
/// order in q_s, `[[K_eff, k], [k^T, g . s]]`: `k = (dc_x K_Gx + dc_y K_Gy) q_s - dc_x f_x - dc_y
/// f_y`, `s = s_0 + S q_s` the sagging structure's first moment (a pendulum's `m g l` where it
/// hangs below the pivot, negative above it).
pub struct Hanging {
    /// q_s, the sag.
    pub(crate) sag: Vec<f64>,
    /// K_eff, the stiffness about it.
    pub(crate) stiffness: BandMatrix,
    /// k (N per rad per unit coordinate).
    pub(crate) coupling: Vec<f64>,
    /// `g . s`, N m/rad.
    pub(crate) pendulum: f64,
}

impl Hanging {
    /// `system` is stiffened (its `geometric` holds K_Gx, K_Gy).
    pub fn of(system: &LinearSystem, structure: &Structure, gravity: [f64; 2]) -> Result<Hanging, Singular> {
        let (q_s, stiffness) = steady_state(system, &PerTerm([-gravity[0], -gravity[1], 0.0, 0.0]))?;
        let mut coupling = vec![0.0; system.order()];
        for (j, dc) in [(LoadTerm::HubX, -gravity[1]), (LoadTerm::HubY, gravity[0])] {
            coupling.iter_mut().zip(&system.loads[j]).for_each(|(k, f)| *k -= dc * f);
            if let Some(kg) = &system.geometric {
                kg[j].mul_add(dc, &q_s, &mut coupling);
            }
        }
        let s0 = RigidBody::of(structure).first_moment;
        let s = [s0[0] - dot(&system.loads[LoadTerm::HubX], &q_s), s0[1] - dot(&system.loads[LoadTerm::HubY], &q_s)];
        Ok(Hanging { sag: q_s, stiffness, coupling, pendulum: gravity[0] * s[0] + gravity[1] * s[1] })
    }
}

/// The spectrum at rest of the structure on a hub of inertia `inertia` held by a servo's
/// stiffness kp (N m/rad), or by gravity ([`Hanging`], a fixed pivot), or both: the hub angle a
/// coordinate beside q, with the mass `[[M, b], [b^T, J_t]]` ([`FreeHub`]'s b and J_t), the
/// stiffness `[[K, 0], [0, kp]]` (under gravity `[[K_eff, k], [k^T, g . s + kp]]`) and the
/// structure's damping `[[C_d, 0], [0, 0]]`. The servo's damping is left out: it can overdamp
/// the hub's modes, which a list of frequencies does not show.
///
/// A hub of mass `mass` floating free keeps its centre's translation free: eliminated from the
/// equations (its rows carry no stiffness and no force), it leaves the mass the Schur
/// complement `M_a - C R_xy^-1 C^T` over (q, theta), C the x and y columns of the whole mass
/// matrix; the two rigid translations come first, at 0 rad/s.
pub fn servo_hub_spectrum(
    system: &LinearSystem,
    structure: &Structure,
    inertia: f64,
    mass: Option<f64>,
    kp: f64,
    hanging: Option<&Hanging>,
    count: usize,
) -> Result<Spectrum, EigenError> {
    let n = system.order();
    let hub = FreeHub::new(system, structure, inertia, mass);
    let bordered = |m: &BandMatrix, border: Option<&[f64]>, corner: f64| {
        let (kl, ku) = m.bandwidths();
        let mut out = BandMatrix::zeros(n + 1, n, n);
        for i in 0..n {
            for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                out.set(i, j, m.get(i, j));
            }
            if let Some(b) = border {
                out.set(i, n, b[i]);
                out.set(n, i, b[i]);
            }
        }
        out.set(n, n, corner);
        out
    };
    let damping = system.damping.as_ref().map(|c| bordered(c, None, 0.0));
    let mut closed_mass = bordered(&system.mass, Some(hub.coupling()), hub.total_inertia());
    let translations = hub.borders.len() - 1;
    if translations > 0 {
        let inverse = hub.rigid.view((0, 0), (2, 2)).into_owned().try_inverse().expect("a positive total mass");
        // The x and y columns of the whole mass matrix over (q, theta).
        let columns: Vec<Vec<f64>> =
            (0..2).map(|i| hub.borders[i].iter().copied().chain([hub.rigid[(2, i)]]).collect()).collect();
        subtract_coupling(&mut closed_mass, &columns, &inverse);
    }
    let closed = LinearSystem {
        mass: closed_mass,
        centrifugal: None,
        gyroscopic: bordered(&system.gyroscopic, None, 0.0),
        stiffness: match hanging {
            None => bordered(&system.stiffness, None, kp),
            Some(h) => bordered(&h.stiffness, Some(&h.coupling), h.pendulum + kp),
        },
        geometric: None,
        loads: system.loads.map(|f| f.iter().copied().chain([0.0]).collect()),
        damping,
        elastic: None,
    };
    let mut s = spectrum(&closed, 0.0, [0.0, 0.0], count.saturating_sub(translations).min(n + 1).max(1))?;
    s.lead_with_rigid_modes(translations);
    Ok(s)
}

/// `mass -= C R^-1 C^T`, C's columns `columns` (of mass's order) and `inverse` R^-1: eliminating
/// rigid coordinates that carry no stiffness (the rank-k term fills the matrix: `mass` must be full).
fn subtract_coupling(mass: &mut BandMatrix, columns: &[Vec<f64>], inverse: &DMatrix<f64>) {
    let n = mass.order();
    for (a, ca) in columns.iter().enumerate() {
        for (b, cb) in columns.iter().enumerate() {
            let r = inverse[(a, b)];
            for i in 0..n {
                for j in 0..n {
                    mass.add(i, j, -ca[i] * r * cb[j]);
                }
            }
        }
    }
}

/// Every eigenpair of `K x = lambda M x`, ascending, M-orthonormal, by the dense solver (none can
/// be skipped); the lowest `count` are checked by their backward error.
pub(crate) fn checked_pencil(k: &BandMatrix, m: &BandMatrix, count: usize) -> Result<EigenPairs, EigenError> {
    let pairs = symmetric_pencil_eigen(&k.to_dense(), &m.to_dense())?;
    let (abs_k, abs_m) = (k.abs(), m.abs());
    for j in 0..count.min(pairs.values.len()) {
        let residual = backward_error(k, &abs_k, m, &abs_m, pairs.values[j], pairs.vectors.column(j).as_slice());
        if !(residual <= RESIDUAL_LIMIT) {
            return Err(EigenError::Residual { residual });
        }
    }
    Ok(pairs)
}

/// One mode of the first-order eigenproblem, listed where its undamped frequency puts it.
struct FoundMode {
    /// |s| of a complex pair, the modal frequency of an overdamped mode, 0 for a divergent one.
    order: f64,
    /// rad/s (0 for an overdamped or divergent mode).
    frequency: f64,
    damping_ratio: Option<f64>,
    /// Re s, 1/s.
    growth_rate: f64,
}

/// The modes among the first-order `eigenvalues` of modal stiffness roots `s` and modal
/// damping `c` (`Re` within `round_off` counts as 0). One frequency per conjugate pair (Im > 0).
/// Undamped, real eigenvalues come in (+s, -s) pairs (a Hamiltonian system), so each s > 0 is
/// one divergent mode of frequency 0; damping keeps one positive root per divergent mode and
/// turns an overdamped mode into two negative ones.
fn modes_of(eigenvalues: &[Complex<f64>], s: &[f64], c: &DMatrix<f64>, round_off: f64) -> Vec<FoundMode> {
    let mut found: Vec<FoundMode> = eigenvalues
        .iter()
        .filter(|z| z.im > round_off || (z.im.abs() <= round_off && z.re > round_off))
        .map(|z| {
            let re = beyond_round_off(z.re, round_off);
            if z.im > round_off {
                let damping_ratio = Some(if re == 0.0 { 0.0 } else { -re / z.norm() });
                FoundMode { order: z.norm(), frequency: z.im, damping_ratio, growth_rate: re }
            } else {
                FoundMode { order: 0.0, frequency: 0.0, damping_ratio: None, growth_rate: re }
            }
        })
        .collect();
    let real = |positive: bool| {
        eigenvalues
            .iter()
            .filter(|z| z.im.abs() <= round_off && (z.re > round_off) == positive && z.re.abs() > round_off)
            .count()
    };
    let overdamped = real(false).saturating_sub(real(true)) / 2;
    if overdamped > 0 {
        let mut modal: Vec<(f64, f64)> =
            (0..s.len()).filter(|&i| s[i] > 0.0).map(|i| (s[i], c[(i, i)] / (2.0 * s[i]))).collect();
        modal.sort_by(|a, b| b.1.total_cmp(&a.1));
        // An overdamped mode decays as its slower root, -w (zeta - sqrt(zeta^2 - 1)).
        found.extend(modal.into_iter().take(overdamped).map(|(w, zeta)| FoundMode {
            order: w,
            frequency: 0.0,
            damping_ratio: Some(zeta),
            growth_rate: -w * (zeta - (zeta * zeta - 1.0).max(0.0).sqrt()),
        }));
    }
    found
}

/// The lowest spin rate at which `K_eff` becomes singular, rad/s: `K x = omega^2 (M_t - K_G4) x`.
/// For the conventional linear model this is the first natural frequency; with stiffening it is
/// usually far higher (an axial mode). `None` when no spin destabilises the model.
pub(crate) fn critical_speed(system: &LinearSystem) -> Result<Option<f64>, EigenError> {
    let mut b = system.centrifugal_mass().to_dense();
    if let Some(kg) = &system.geometric {
        b -= kg[LoadTerm::SpinSquared].to_dense();
    }
    Ok(critical_load_factor(&system.stiffness.to_dense(), &b)?.map(f64::sqrt))
}

/// The hub acceleration along `direction` (a unit vector, hub frame, no spin) at which
/// `K + a (d1 K_G1 + d2 K_G2)` becomes singular, m/s^2: the buckling load of the structure under
/// its own inertia. `None` without stiffening or when that direction only pulls.
pub fn critical_hub_acceleration(system: &LinearSystem, direction: [f64; 2]) -> Result<Option<f64>, EigenError> {
    let Some(kg) = &system.geometric else { return Ok(None) };
    let b = (kg[LoadTerm::HubX].to_dense() * direction[0] + kg[LoadTerm::HubY].to_dense() * direction[1]) * -1.0;
    critical_load_factor(&system.stiffness.to_dense(), &b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assembly::assemble;
    use crate::fe::stiffening::with_stiffening;
    use crate::model::structure::Material;
    use crate::model::structure::{Beam, Structure};

    fn cantilever() -> Structure {
        Structure::chain(&[Beam { length: 10.0, angle: 0.0, elements: 10, material: Material::PAPER }])
    }

    /// The rigid inertia about the hub centre of a bent chain rooted off the centre, with point
    /// masses at the clamped root, inside a beam and at the tip: against `int rho |r|^2 ds` by
    /// Simpson's rule on each straight beam (exact for the quadratic) and `m |r|^2 + J`.
    #[test]
    fn the_rigid_inertia_is_the_structures_second_moment_of_mass() {
        let text = "[[beam]]\nname = \"a\"\nfrom = \"hub\"\nroot = [1.0, 0.5]\nlength = 4.0\nangle_deg = 30.0\n\
                    elements = 3\n[[beam]]\nname = \"b\"\nfrom = \"a\"\nlength = 2.0\nangle_deg = -60.0\nelements = 2\n\
                    [[mass]]\nat = \"a\"\ns = 0.0\nmass = 5.0\ninertia = 0.5\n[[mass]]\nat = \"a\"\ns = 1.0\nmass = 2.0\n\
                    [[mass]]\nat = \"b\"\nmass = 1.5\ninertia = 0.25\n[motion]\nprofile = \"none\"\n";
        let s = crate::model::scenario::Scenario::from_toml(text, "r.toml".as_ref(), "r").unwrap();
        let structure = Structure::new(&s.layout);
        let rho = Material::PAPER.mass_per_length;
        let on = |r: [f64; 2], angle: f64, x: f64| {
            [r[0] + x * angle.to_radians().cos(), r[1] + x * angle.to_radians().sin()]
        };
        let second_moment = |r: [f64; 2], angle: f64, l: f64| {
            let f = |x: f64| {
                let p = on(r, angle, x);
                p[0] * p[0] + p[1] * p[1]
            };
            rho * l / 6.0 * (f(0.0) + 4.0 * f(l / 2.0) + f(l))
        };
        let joint = on([1.0, 0.5], 30.0, 4.0);
        let point = |p: [f64; 2], m: f64, j: f64| m * (p[0] * p[0] + p[1] * p[1]) + j;
        let expected = second_moment([1.0, 0.5], 30.0, 4.0)
            + second_moment(joint, -60.0, 2.0)
            + point([1.0, 0.5], 5.0, 0.5)
            + point(on([1.0, 0.5], 30.0, 1.0), 2.0, 0.0)
            + point(on(joint, -60.0, 2.0), 1.5, 0.25);
        let got = RigidBody::of(&structure).inertia;
        assert!((got / expected - 1.0).abs() < 1e-12, "{got} against {expected} kg m^2");
    }

    /// Without stiffening the 10 m cantilever is unstable above its first frequency (3.80
    /// rad/s): at 4 rad/s the divergent mode counts as frequency 0 and grows at about
    /// sqrt(omega^2 - omega_1^2) = 1.25 1/s (Coriolis coupling to the stretch aside). With
    /// stiffening it is stable, its growth rate round-off.
    #[test]
    fn stability_is_decided_by_the_growth_rate_against_the_frequencies() {
        let plain = assemble(&cantilever());
        let unstable = spectrum(&plain, 4.0, [0.0, 0.0], 3).unwrap();
        assert!(!unstable.is_stable(), "{unstable:?}");
        assert_eq!(unstable.with_coriolis[0], 0.0, "a divergent mode has no frequency");
        // Its pair of real eigenvalues (+s, -s) is one mode: the next is the second bending mode.
        assert!(unstable.with_coriolis[1] > 10.0, "{unstable:?}");
        assert!(unstable.without_coriolis[0] < 0.0, "signed: K_eff is indefinite");
        let expected = (16.0_f64 - 3.7977_f64.powi(2)).sqrt();
        assert!(
            (unstable.growth_rate - expected).abs() < 0.2 * expected,
            "growth rate {} vs about {expected}",
            unstable.growth_rate
        );
        // Only the divergent mode grows: the undamped oscillating modes' rates are round-off,
        // exactly 0, and the reason given names mode 1 alone.
        assert_eq!(unstable.growth_rates[1..], [0.0, 0.0]);
        assert_eq!(unstable.instability(), Some(format!("mode 1 grows at {:.3} 1/s", unstable.growth_rate)));
        let stiff = spectrum(&with_stiffening(&cantilever(), plain).unwrap(), 6.0, [0.0, 0.0], 3).unwrap();
        assert!(stiff.is_stable() && stiff.growth_rate.abs() < 1e-6, "{stiff:?}");
        assert_eq!(stiff.instability(), None);
        assert!((stiff.without_coriolis[0] - 4.513).abs() < 5e-3, "{stiff:?}");
    }

    /// With stiffening the straight cantilever's tension keeps bending stable at any spin; it
    /// loses stability in stretch, where `K_axial = omega^2 M_axial`: the first axial frequency of
    /// the clamped-free rod, `(pi / 2) sqrt(EA / (rho L^2))` = 758.8 rad/s; linear consistent-mass
    /// elements put it higher by `(k h)^2 / 24`, `k = pi / (2 L)` (1.03e-3 at 10 elements, the
    /// next term below 1e-6).
    /// Without stiffening it is the first bending frequency.
    #[test]
    fn critical_speeds_are_the_first_axial_and_bending_frequencies() {
        let s = cantilever();
        let m = Material::PAPER;
        let axial = std::f64::consts::FRAC_PI_2 * (m.ea() / (m.mass_per_length * 100.0)).sqrt();
        let stiff = critical_speed(&with_stiffening(&s, assemble(&s)).unwrap()).unwrap().unwrap();
        let fe = axial * (1.0 + (std::f64::consts::FRAC_PI_2 / 10.0).powi(2) / 24.0);
        assert!((stiff - fe).abs() < 2e-6 * fe, "stiffened critical speed {stiff} vs {fe} ({axial} exact)");
        let plain = critical_speed(&assemble(&s)).unwrap().unwrap();
        assert!((plain - 3.7977).abs() < 1e-3, "unstiffened {plain}");
    }

    /// A beam at 30 deg buckles under the hub's acceleration along its axis at the 10 m beam's
    /// 7.837 EI / (rho L^3) = 91.44 m/s^2; along a1 only the axial share cos 30 deg counts, so
    /// 91.44 / cos 30 deg; pulled (acceleration away from the tip), it never buckles.
    #[test]
    fn critical_hub_acceleration_follows_the_axial_share() {
        let angle = 30f64.to_radians();
        let s = Structure::chain(&[Beam { length: 10.0, angle, elements: 10, material: Material::PAPER }]);
        let system = with_stiffening(&s, assemble(&s)).unwrap();
        let exact = 7.837 * 14000.0 / (1.2 * 1000.0);
        let along = critical_hub_acceleration(&system, [angle.cos(), angle.sin()]).unwrap().unwrap();
        assert!((along - exact).abs() < 1e-3 * exact, "along the beam: {along} vs {exact}");
        let a1 = critical_hub_acceleration(&system, [1.0, 0.0]).unwrap().unwrap();
        assert!((a1 - exact / angle.cos()).abs() < 1e-3 * a1, "along a1: {a1}");
        assert_eq!(critical_hub_acceleration(&system, [-angle.cos(), -angle.sin()]).unwrap(), None);
    }
}
