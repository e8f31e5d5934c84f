//! What a scenario file may leave out, and what it then is: the one place for each default
//! (docs/scenario.md gives the same values).

use crate::model::scenario::ModelKind;
use crate::model::structure::Material;

/// `[material]`: the paper's Table 1, rho = 1.2 kg/m, E = 70 GPa, A = 4e-4 m^2, I = 2e-7 m^4.
pub(crate) const MATERIAL: Material = Material::PAPER;
/// `mass.inertia`, a point mass's rotary inertia: none, kg m^2.
pub(crate) const POINT_MASS_INERTIA: f64 = 0.0;
/// `damping.alpha` (1/s) and `damping.beta` (s) when the other is given: none.
pub(crate) const DAMPING_ALPHA: f64 = 0.0;
pub(crate) const DAMPING_BETA: f64 = 0.0;
/// `simulation.t_end`, s: the paper's 30 s.
pub(crate) const T_END_S: f64 = 30.0;
/// `simulation.dt`, s: the paper's step.
pub(crate) const DT_S: f64 = 1e-3;
/// `simulation.models`: the two linear models.
pub(crate) const MODELS: [ModelKind; 2] = [ModelKind::Full, ModelKind::Reduced];
/// `simulation.modes`: the reduced model's modes, the paper's three.
pub(crate) const MODES: usize = 3;
/// `simulation.correction_modes`: no static correction vectors.
pub(crate) const CORRECTION_MODES: bool = false;
/// `simulation.stiffening`: the motion-induced stiffening on (the paper's model).
pub(crate) const STIFFENING: bool = true;
/// `simulation.tolerance` with `model = "auto"`: the largest error allowed, relative to the peak.
pub(crate) const TOLERANCE: f64 = 1e-3;
/// `simulation.rho_infinity`, the nonlinear model's high-frequency spectral radius: generalized-alpha damps the
/// modes the step cannot resolve by a factor of 0.9 a step and the resolved ones hardly at all,
/// where the undamped trapezoidal rule, not energy-stable for the nonlinear equations, let a
/// zig-zag of three beams fail at 29.55 s at dt 1e-3 and earlier, at 28.26 s, at 5e-4
/// (docs/design.md, "The nonlinear model's time scheme").
pub const RHO_INFINITY: f64 = 0.9;
/// `output.sample_dt`, s, where it is a whole number of steps and of t_end (else every step).
pub(crate) const SAMPLE_DT_S: f64 = 0.01;
/// `output.shape`: no `shape.csv`.
pub(crate) const SHAPE: bool = false;
