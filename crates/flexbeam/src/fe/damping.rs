//! Structural damping of the elastic motion relative to the hub frame: Rayleigh's
//! `C = alpha M + beta K`, whose modal damping ratio at natural frequency `w` is
//! `zeta(w) = alpha / (2 w) + beta w / 2`.

use crate::fe::assembly::LinearSystem;
use crate::solve::linalg::BandMatrix;

/// The Rayleigh pair.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Rayleigh {
    /// Mass-proportional, 1/s.
    pub alpha: f64,
    /// Stiffness-proportional, s.
    pub beta: f64,
}

impl Rayleigh {
    /// The pair that gives damping ratio `zeta` at both `w1` and `w2` (rad/s):
    /// `alpha = 2 zeta w1 w2 / (w1 + w2)`, `beta = 2 zeta / (w1 + w2)`.
    pub(crate) fn with_ratio_at(zeta: f64, w1: f64, w2: f64) -> Rayleigh {
        Rayleigh { alpha: 2.0 * zeta * w1 * w2 / (w1 + w2), beta: 2.0 * zeta / (w1 + w2) }
    }

    /// `zeta(w) = alpha / (2 w) + beta w / 2`.
    pub fn ratio_at(&self, w: f64) -> f64 {
        self.alpha / (2.0 * w) + self.beta * w / 2.0
    }

    /// `C = alpha M + beta K` of `system` (its elastic stiffness: the motion-induced terms are not
    /// damped).
    pub fn matrix(&self, system: &LinearSystem) -> BandMatrix {
        let mut c = system.mass.clone();
        c.assign_scaled(self.alpha, &system.mass);
        c.axpy(self.beta, &system.stiffness);
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pair_from_a_ratio_damps_both_frequencies_by_it() {
        let r = Rayleigh::with_ratio_at(0.02, 3.0, 19.0);
        assert!((r.ratio_at(3.0) - 0.02).abs() < 1e-15 && (r.ratio_at(19.0) - 0.02).abs() < 1e-15);
        // Between the two it damps less, outside more.
        assert!(r.ratio_at(8.0) < 0.02 && r.ratio_at(60.0) > 0.02);
    }
}
