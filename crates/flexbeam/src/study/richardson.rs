//! Richardson's error estimates from two runs a factor of 2 apart in their step or element size.

/// A response converging as `e(h) ~ C h^order` in the step (or element size) h.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Convergence {
    pub order: i32,
}

impl Convergence {
    /// Both time schemes (Newmark's average acceleration and generalized-alpha): second order
    /// in dt.
    pub(crate) const TIME: Convergence = Convergence { order: 2 };
    /// The nonlinear model's cubic-field elements: fourth order in the element size (observed
    /// 3.3-3.9 on the 10 m spin-up, docs/validation.md).
    pub(crate) const NONLINEAR_MESH: Convergence = Convergence { order: 4 };

    /// `2^order`: how much the error falls when h halves.
    pub fn ratio(self) -> f64 {
        2f64.powi(self.order)
    }

    /// The error of the finer run, from the difference `d` between the runs at h and h/2:
    /// `d / (2^p - 1)`.
    pub(crate) fn fine_error(self, d: f64) -> f64 {
        d / (self.ratio() - 1.0)
    }

    /// Richardson's extrapolation from the values at h and h/2: `f + (f - c) / (2^p - 1)`.
    pub(crate) fn extrapolate(self, coarse: f64, fine: f64) -> f64 {
        fine + (fine - coarse) / (self.ratio() - 1.0)
    }

    /// The error of the coarser run: `2^p d / (2^p - 1)`.
    pub(crate) fn coarse_error(self, d: f64) -> f64 {
        d * self.ratio() / (self.ratio() - 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On `e(h) = C h^p` exactly, the estimates are the errors: at h = 0.1 and 0.05, p = 2 and 4.
    #[test]
    fn the_estimates_are_the_errors_of_an_exact_power_law() {
        for (c, p) in [(Convergence::TIME, 2), (Convergence::NONLINEAR_MESH, 4)] {
            let e = |h: f64| 3.0 * h.powi(p);
            let d = e(0.1) - e(0.05);
            assert!((c.fine_error(d) / e(0.05) - 1.0).abs() < 1e-12);
            assert!((c.coarse_error(d) / e(0.1) - 1.0).abs() < 1e-12);
            assert_eq!(c.ratio(), (1 << p) as f64);
            // The exact value (0 here) from the two runs' values.
            assert!(c.extrapolate(e(0.1), e(0.05)).abs() < 1e-15);
        }
    }
}
