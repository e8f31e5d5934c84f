//! The C2 cubic interpolating spline through a table of samples, with its derivatives and its
//! integral: how a measured or designed motion (`profile = "table"`) becomes the smooth motion
//! state the models need.

/// `s(t)`: cubic on each interval `[t_i, t_i+1]`, through every sample, with continuous first
/// and second derivatives, and "not-a-knot" ends (the third derivative is also continuous at the
/// second and the last-but-one sample, so a table of a cubic is reproduced exactly and no end
/// condition such as `s'' = 0` is imposed on the data). On an interval of length `h`, with
/// `A = (t_i+1 - t) / h`, `B = 1 - A` and `m_i = s''(t_i)`:
///
/// `s = A y_i + B y_i+1 + ((A^3 - A) m_i + (B^3 - B) m_i+1) h^2 / 6`.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// `s''` at each sample.
    m: Vec<f64>,
    /// `integral of s from t_0 to t_i`.
    integral: Vec<f64>,
}

/// The fewest samples a spline is built from: four determine a not-a-knot cubic.
pub const MIN_SAMPLES: usize = 4;

impl CubicSpline {
    /// The spline through `(t_i, y_i)`; `t` strictly increasing, at least [`MIN_SAMPLES`] samples
    /// (the scenario checks both before).
    pub fn new(t: Vec<f64>, y: Vec<f64>) -> CubicSpline {
        assert!(t.len() >= MIN_SAMPLES && y.len() == t.len(), "a spline needs at least {MIN_SAMPLES} samples");
        let m = not_a_knot_curvatures(&t, &y);
        let integral = cumulative_integrals(&t, &y, &m);
        CubicSpline { t, y, m, integral }
    }

    /// The sample times.
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// The interval holding t (the first or last one outside the table), found by bisection, and
    /// `(h, A, B)` there.
    fn locate(&self, t: f64) -> (usize, f64, f64, f64) {
        let i = self.t.partition_point(|&ti| ti <= t).clamp(1, self.t.len() - 1) - 1;
        let h = self.t[i + 1] - self.t[i];
        let b = (t - self.t[i]) / h;
        (i, h, 1.0 - b, b)
    }

    /// `s(t)`.
    pub fn value(&self, t: f64) -> f64 {
        let (i, h, a, b) = self.locate(t);
        a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * self.m[i] + (b * b * b - b) * self.m[i + 1]) * h * h / 6.0
    }

    /// `s'(t) = (y_i+1 - y_i) / h - (3 A^2 - 1) h m_i / 6 + (3 B^2 - 1) h m_i+1 / 6`.
    pub fn derivative(&self, t: f64) -> f64 {
        let (i, h, a, b) = self.locate(t);
        (self.y[i + 1] - self.y[i]) / h - (3.0 * a * a - 1.0) * h * self.m[i] / 6.0
            + (3.0 * b * b - 1.0) * h * self.m[i + 1] / 6.0
    }

    /// `s''(t) = A m_i + B m_i+1` (continuous: piecewise linear).
    pub(crate) fn second_derivative(&self, t: f64) -> f64 {
        let (i, _, a, b) = self.locate(t);
        a * self.m[i] + b * self.m[i + 1]
    }

    /// `integral of s from t_0 to t`: on the interval, `h (y_i (B - B^2/2) + y_i+1 B^2/2 +
    /// h^2/6 (m_i ((1 - A^4)/4 - B + B^2/2) + m_i+1 (B^4/4 - B^2/2)))`.
    pub fn integral(&self, t: f64) -> f64 {
        let (i, h, a, b) = self.locate(t);
        let (b2, b4) = (b * b, b * b * b * b);
        self.integral[i]
            + h * (self.y[i] * (b - b2 / 2.0)
                + self.y[i + 1] * b2 / 2.0
                + h * h / 6.0
                    * (self.m[i] * ((1.0 - a * a * a * a) / 4.0 - b + b2 / 2.0)
                        + self.m[i + 1] * (b4 / 4.0 - b2 / 2.0)))
    }

    /// The largest `|s|` over the table: at the samples and at the extremes of each cubic piece
    /// (where `s' = 0`).
    pub fn max_abs(&self) -> f64 {
        let mut peak = self.y.iter().fold(0.0_f64, |p, y| p.max(y.abs()));
        for i in 0..self.t.len() - 1 {
            // s' is quadratic in B on each piece: check its roots inside the interval.
            let (h, y0, y1, m0, m1) = (self.t[i + 1] - self.t[i], self.y[i], self.y[i + 1], self.m[i], self.m[i + 1]);
            // s'(B) = (y1 - y0)/h - (3 (1-B)^2 - 1) h m0/6 + (3 B^2 - 1) h m1/6 = c2 B^2 + c1 B + c0.
            let c2 = h * (m1 - m0) / 2.0;
            let c1 = h * m0;
            let c0 = (y1 - y0) / h - h * m0 / 3.0 - h * m1 / 6.0;
            // Its roots as `q / c2` and `c0 / q`, `q = -(c1 + sign(c1) sqrt(d)) / 2`: no
            // cancellation where s' is nearly linear (c2 small beside c1, as on a near-parabola,
            // where `(-c1 + sqrt(d)) / (2 c2)` loses the root), and no special case where it is
            // linear (c2 = 0: `q / c2` is infinite) or constant (c1 = c2 = 0: both are not
            // numbers); a root that is not finite is never inside the interval.
            let d = c1 * c1 - 4.0 * c2 * c0;
            let roots = if d < 0.0 {
                vec![]
            } else {
                let q = -0.5 * (c1 + c1.signum() * d.sqrt());
                vec![q / c2, c0 / q]
            };
            for b in roots.into_iter().filter(|b| (0.0..=1.0).contains(b)) {
                peak = peak.max(self.value(self.t[i] + b * h).abs());
            }
        }
        peak
    }
}

/// `m_i = s''(t_i)` of the not-a-knot spline through `(t_i, y_i)`. Continuity of s' at the
/// interior samples i = 1 .. n-2, with `h_i = t_i+1 - t_i` and the slopes
/// `d_i = (y_i+1 - y_i) / h_i`:
///
/// `h_i-1 m_i-1 + 2 (h_i-1 + h_i) m_i + h_i m_i+1 = 6 (d_i - d_i-1)`;
///
/// not-a-knot (s''' continuous at t_1): `m_0 = ((h_0 + h_1) m_1 - h_0 m_2) / h_1`, and its
/// mirror at the right end. Eliminated from the first and last rows, they leave a tridiagonal
/// system in m_1 .. m_n-2, solved by the Thomas algorithm.
fn not_a_knot_curvatures(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    let k = n - 2;
    let (mut sub, mut diag, mut sup, mut rhs) = (vec![0.0; k], vec![0.0; k], vec![0.0; k], vec![0.0; k]);
    for r in 0..k {
        let i = r + 1;
        sub[r] = h[i - 1];
        diag[r] = 2.0 * (h[i - 1] + h[i]);
        sup[r] = h[i];
        rhs[r] = 6.0 * (slope[i] - slope[i - 1]);
    }
    let (h0, h1) = (h[0], h[1]);
    diag[0] += h0 * (h0 + h1) / h1;
    sup[0] -= h0 * h0 / h1;
    let (ha, hb) = (h[n - 3], h[n - 2]);
    diag[k - 1] += hb * (ha + hb) / ha;
    sub[k - 1] -= hb * hb / ha;
    // Thomas algorithm (with n = 4 the two rows are coupled through both corrections).
    for r in 1..k {
        let f = sub[r] / diag[r - 1];
        diag[r] -= f * sup[r - 1];
        rhs[r] -= f * rhs[r - 1];
    }
    let mut m = vec![0.0; n];
    m[k] = rhs[k - 1] / diag[k - 1];
    for r in (0..k - 1).rev() {
        m[r + 1] = (rhs[r] - sup[r] * m[r + 2]) / diag[r];
    }
    m[0] = ((h0 + h1) * m[1] - h0 * m[2]) / h1;
    m[n - 1] = ((ha + hb) * m[n - 2] - hb * m[n - 3]) / ha;
    m
}

/// `integral of s from t_0 to t_i` at every sample, interval by interval: the trapezoid rule
/// with its end correction `-h^2 (s'_i+1 - s'_i) / 12`, exact for a cubic piece, whose s'
/// changes by `h (m_i + m_i+1) / 2`: `h (y_i + y_i+1) / 2 - h^3 (m_i + m_i+1) / 24`.
fn cumulative_integrals(t: &[f64], y: &[f64], m: &[f64]) -> Vec<f64> {
    let mut integral = vec![0.0; t.len()];
    for i in 0..t.len() - 1 {
        let h = t[i + 1] - t[i];
        integral[i + 1] = integral[i] + h * (y[i] + y[i + 1]) / 2.0 - h.powi(3) * (m[i] + m[i + 1]) / 24.0;
    }
    integral
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Not-a-knot reproduces any cubic exactly, on any spacing, with its derivatives and
    /// integral.
    #[test]
    fn reproduces_a_cubic() {
        let f = |t: f64| 2.0 - t + 0.5 * t * t - 0.25 * t * t * t;
        let t = vec![0.0, 0.3, 1.0, 1.2, 2.0, 3.5];
        let s = CubicSpline::new(t.clone(), t.iter().map(|&x| f(x)).collect());
        for x in [0.0, 0.1, 0.7, 1.1, 1.9, 2.5, 3.5] {
            assert!((s.value(x) - f(x)).abs() < 1e-12, "s({x})");
            assert!((s.derivative(x) - (-1.0 + x - 0.75 * x * x)).abs() < 1e-12, "s'({x})");
            assert!((s.second_derivative(x) - (1.0 - 1.5 * x)).abs() < 1e-12, "s''({x})");
            let exact = 2.0 * x - x * x / 2.0 + x * x * x / 6.0 - x.powi(4) / 16.0;
            assert!((s.integral(x) - exact).abs() < 1e-12, "integral to {x}");
        }
        // Four samples are the smallest table, and determine the cubic.
        let s4 = CubicSpline::new(vec![0.0, 1.0, 2.5, 3.0], [0.0, 1.0, 2.5, 3.0].iter().map(|&x| f(x)).collect());
        assert!((s4.value(1.7) - f(1.7)).abs() < 1e-12);
    }

    /// On smooth data the interpolation error falls as h^4 (value) and h^2 (second derivative).
    #[test]
    fn converges_at_fourth_order() {
        let error = |n: usize| {
            let t: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64 * 3.0).collect();
            let s = CubicSpline::new(t.clone(), t.iter().map(|x| x.sin()).collect());
            (0..=30_000).map(|k| k as f64 / 10_000.0).map(|x| (s.value(x) - x.sin()).abs()).fold(0.0, f64::max)
        };
        // 2^4 = 16 once the error is asymptotic; SciPy's not-a-knot CubicSpline gives the same
        // errors here (1.94e-7 at 40 intervals, a ratio of 19.38 to 80, 17.0 from 160 to 320).
        let ratio = error(40) / error(80);
        assert!((error(40) - 1.940854849e-7).abs() < 1e-15, "error at 40 intervals {}", error(40));
        assert!((16.0..20.0).contains(&ratio), "error ratio on halving h: {ratio}");
    }

    /// A table of a parabola is reproduced exactly, and so is its vertex between two samples:
    /// s' is linear there (s'' equal at both ends to round-off), where the textbook quadratic
    /// formula cancels: it put the peak of `2 - 7 (t - 0.33)^2` at 1.9657, the sample at 0.4.
    #[test]
    fn the_vertex_of_a_parabola_between_samples_is_its_largest_magnitude() {
        let t = vec![0.0, 0.1, 0.25, 0.4, 0.6];
        let s = CubicSpline::new(t.clone(), t.iter().map(|&x| 2.0 - 7.0 * (x - 0.33) * (x - 0.33)).collect());
        assert!((s.max_abs() - 2.0).abs() < 1e-12, "{}", s.max_abs());
        // Linear and constant tables: their peaks are at the samples.
        let line = CubicSpline::new(t.clone(), t.iter().map(|&x| 1.0 - 3.0 * x).collect());
        assert!((line.max_abs() - 1.0).abs() < 1e-12, "{}", line.max_abs());
        assert_eq!(CubicSpline::new(t.clone(), vec![-0.5; 5]).max_abs(), 0.5);
    }

    /// A bump placed inside each interval in turn, up or down, on an uneven spacing (h from
    /// 0.15 to 0.65, none of them 1, so that a step h and its inverse differ): the largest `|s|`
    /// is the extreme between two samples, and `max_abs` finds it as a dense sampling of the same
    /// spline does (steps of 1.5e-4: the sampling misses the peak by at most
    /// `max |s''| step^2 / 8`, under 1e-7 here; 2e-8 measured). Each peak stands 2.5e-5 or more
    /// above the samples (1e-6 asserted), so a peak not found, falling back to them, fails.
    #[test]
    fn largest_magnitude_of_a_bump_in_each_interval_of_an_uneven_table() {
        let t: Vec<f64> = vec![0.0, 0.4, 0.55, 1.2, 1.5, 2.1, 2.35, 3.0];
        for i in 0..t.len() - 1 {
            for (sign, offset) in [(1.0, 0.37), (-1.0, 0.61)] {
                let centre = t[i] + offset * (t[i + 1] - t[i]);
                let y: Vec<f64> =
                    t.iter().map(|&x| sign * (1.0 + 0.3 * x) / (1.0 + 10.0 * (x - centre).powi(2))).collect();
                let s = CubicSpline::new(t.clone(), y.clone());
                let sampled = (0..=20_000).map(|k| s.value(k as f64 * 1.5e-4).abs()).fold(0.0, f64::max);
                let at_samples = y.iter().fold(0.0_f64, |p, y| p.max(y.abs()));
                let peak = s.max_abs();
                assert!(
                    (-1e-12..1e-7).contains(&(peak - sampled)),
                    "bump in interval {i}, sign {sign}: {peak} vs sampled {sampled}"
                );
                assert!(
                    peak > at_samples + 1e-6,
                    "bump in interval {i}: the peak {peak} is not between samples ({at_samples})"
                );
            }
        }
    }

    #[test]
    fn largest_magnitude_includes_the_extremes_between_samples() {
        let t: Vec<f64> = (0..8).map(|i| i as f64).collect();
        let s = CubicSpline::new(t.clone(), t.iter().map(|x| (x * 0.9).sin()).collect());
        let sampled = (0..7000).map(|k| s.value(k as f64 / 1000.0).abs()).fold(0.0, f64::max);
        assert!((s.max_abs() - sampled).abs() < 1e-6, "{} vs {sampled}", s.max_abs());
    }
}
