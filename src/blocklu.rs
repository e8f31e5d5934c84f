//! LU factorisation of block-tridiagonal matrices with 3 x 3 node blocks, the shape of every
//! chain's matrices (an element couples a node only with its neighbours).
//!
//! Block elimination without pivoting between blocks: `D'_0 = D_0`,
//! `W_i = L_i D'_{i-1}^-1`, `D'_i = D_i - W_i U_{i-1}`; each `D'_i` is inverted in closed form.
//! Fixed-size 3 x 3 algebra keeps the dependency chains short, which is what limits the band
//! LU on these small, latency-bound systems. It is safe for the Newmark matrix
//! `M + gamma dt C + beta dt^2 K(t)`, whose symmetric part is positive definite in every stable
//! and mildly unstable regime; a block that is nearly singular makes [`BlockLu::factor_combination`]
//! fail, and the caller falls back to the band LU with partial pivoting.

use nalgebra::{Matrix3, Vector3};

use crate::linalg::BandMatrix;

/// A matrix as `(L_i, D_i, U_i)` blocks per node row: `L_i` couples node i with node i - 1,
/// `U_i` with node i + 1.
#[derive(Clone, Debug)]
pub struct BlockOperand(Vec<[Matrix3<f64>; 3]>);

impl BlockOperand {
    /// The blocks of `a`, or `None` if `a` is not block-tridiagonal with 3 x 3 blocks.
    pub fn from_band(a: &BandMatrix) -> Option<BlockOperand> {
        let n = a.order();
        if n % 3 != 0 || n == 0 {
            return None;
        }
        let (kl, ku) = a.bandwidths();
        let nodes = n / 3;
        // Every stored entry must fall in the three blocks of its row.
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                if (i / 3).abs_diff(j / 3) > 1 && a.get(i, j) != 0.0 {
                    return None;
                }
            }
        }
        let block = |bi: usize, bj: usize| Matrix3::from_fn(|r, c| a.get(3 * bi + r, 3 * bj + c));
        Some(BlockOperand(
            (0..nodes)
                .map(|i| {
                    let lower = if i > 0 { block(i, i - 1) } else { Matrix3::zeros() };
                    let upper = if i + 1 < nodes { block(i, i + 1) } else { Matrix3::zeros() };
                    [lower, block(i, i), upper]
                })
                .collect(),
        ))
    }
}

impl BlockOperand {
    /// `self = constant + sum alpha_k term_k` (same shapes).
    pub fn assign_combination<'a>(&mut self, constant: &BlockOperand, terms: impl IntoIterator<Item = (f64, &'a BlockOperand)>) {
        self.0.copy_from_slice(&constant.0);
        for (alpha, term) in terms {
            if alpha != 0.0 {
                for (b, t) in self.0.iter_mut().zip(&term.0) {
                    for k in 0..3 {
                        b[k] += t[k] * alpha;
                    }
                }
            }
        }
    }

    /// `y += alpha A x + beta B x2` in one pass (B of the same shape).
    pub fn mul_add2(&self, alpha: f64, x: &[f64], other: &BlockOperand, beta: f64, x2: &[f64], y: &mut [f64]) {
        let nodes = self.0.len();
        let get = |x: &[f64], i: usize| Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
        for (i, ([l, d, u], [bl, bd, bu])) in self.0.iter().zip(&other.0).enumerate() {
            let mut s = d * get(x, i) * alpha + bd * get(x2, i) * beta;
            if i > 0 {
                s += l * get(x, i - 1) * alpha + bl * get(x2, i - 1) * beta;
            }
            if i + 1 < nodes {
                s += u * get(x, i + 1) * alpha + bu * get(x2, i + 1) * beta;
            }
            for r in 0..3 {
                y[3 * i + r] += s[r];
            }
        }
    }

    /// `y += alpha A x`.
    pub fn mul_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        let nodes = self.0.len();
        let get = |i: usize| Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
        for (i, [lower, diagonal, upper]) in self.0.iter().enumerate() {
            let mut s = diagonal * get(i);
            if i > 0 {
                s += lower * get(i - 1);
            }
            if i + 1 < nodes {
                s += upper * get(i + 1);
            }
            for r in 0..3 {
                y[3 * i + r] += alpha * s[r];
            }
        }
    }
}

/// A block is treated as singular when |det| falls below this times its largest entry cubed.
const BLOCK_PIVOT_TOLERANCE: f64 = 1e-12;

/// The inverse of a 3 x 3 matrix by its adjugate, or `None` when it is nearly singular.
fn inverse(d: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let c = |r0: usize, r1: usize, c0: usize, c1: usize| d[(r0, c0)] * d[(r1, c1)] - d[(r0, c1)] * d[(r1, c0)];
    // Transposed cofactors.
    let adj = Matrix3::new(
        c(1, 2, 1, 2),
        -c(0, 2, 1, 2),
        c(0, 1, 1, 2),
        -c(1, 2, 0, 2),
        c(0, 2, 0, 2),
        -c(0, 1, 0, 2),
        c(1, 2, 0, 1),
        -c(0, 2, 0, 1),
        c(0, 1, 0, 1),
    );
    let det = d[(0, 0)] * adj[(0, 0)] + d[(0, 1)] * adj[(1, 0)] + d[(0, 2)] * adj[(2, 0)];
    let scale = d.amax().powi(3);
    (det.abs() > BLOCK_PIVOT_TOLERANCE * scale && det.is_finite()).then(|| adj / det)
}

/// The factors: `W_i` and `D'_i^-1` per node, and the upper blocks.
#[derive(Clone, Debug)]
pub struct BlockLu {
    blocks: BlockOperand,
    multipliers: Vec<Matrix3<f64>>,
    inverses: Vec<Matrix3<f64>>,
}

impl BlockLu {
    pub fn new(nodes: usize) -> Self {
        Self {
            blocks: BlockOperand(vec![[Matrix3::zeros(); 3]; nodes]),
            multipliers: vec![Matrix3::zeros(); nodes],
            inverses: vec![Matrix3::zeros(); nodes],
        }
    }

    /// Factors `constant + sum alpha_k term_k`; `false` when a pivot block is nearly singular
    /// (the factors are then unusable).
    pub fn factor_combination<'a>(&mut self, constant: &BlockOperand, terms: impl IntoIterator<Item = (f64, &'a BlockOperand)>) -> bool {
        self.blocks.assign_combination(constant, terms);
        let mut previous: Option<(Matrix3<f64>, Matrix3<f64>)> = None; // (D'^-1, U) of node i - 1
        for i in 0..self.blocks.0.len() {
            let [lower, diagonal, upper] = self.blocks.0[i];
            let mut d = diagonal;
            if let Some((inv, up)) = previous {
                let w = lower * inv;
                d -= w * up;
                self.multipliers[i] = w;
            }
            let Some(inv) = inverse(&d) else { return false };
            self.inverses[i] = inv;
            previous = Some((inv, upper));
        }
        true
    }

    /// Solves with the current factors, in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let nodes = self.blocks.0.len();
        let get = |b: &[f64], i: usize| Vector3::new(b[3 * i], b[3 * i + 1], b[3 * i + 2]);
        let set = |b: &mut [f64], i: usize, v: Vector3<f64>| b[3 * i..3 * i + 3].copy_from_slice(v.as_slice());
        for i in 1..nodes {
            let y = get(b, i) - self.multipliers[i] * get(b, i - 1);
            set(b, i, y);
        }
        let mut next = self.inverses[nodes - 1] * get(b, nodes - 1);
        set(b, nodes - 1, next);
        for i in (0..nodes - 1).rev() {
            next = self.inverses[i] * (get(b, i) - self.blocks.0[i][2] * next);
            set(b, i, next);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::BandLu;

    #[test]
    fn agrees_with_the_band_lu() {
        let n = 12;
        let mut a = BandMatrix::zeros(n, 5, 5);
        for i in 0..n {
            for j in i.saturating_sub(5)..=(i + 5).min(n - 1) {
                if (i / 3).abs_diff(j / 3) <= 1 {
                    let v = (0.7 * i as f64 + 1.3 * j as f64).sin();
                    a.set(i, j, if i == j { 4.0 + v } else { v });
                }
            }
        }
        let op = BlockOperand::from_band(&a).expect("block tridiagonal");
        let mut block = BlockLu::new(n / 3);
        assert!(block.factor_combination(&op, []));
        let mut band = BandLu::new(&a);
        band.factor(&a).unwrap();
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let (mut x, mut y) = (rhs.clone(), rhs.clone());
        block.solve_in_place(&mut x);
        band.solve_in_place(&mut y);
        for (p, q) in x.iter().zip(&y) {
            assert!((p - q).abs() < 1e-12 * q.abs().max(1.0), "{p} vs {q}");
        }
    }

    #[test]
    fn closed_form_inverse() {
        let d = Matrix3::new(4.0, 1.0, -2.0, 0.5, 3.0, 1.0, -1.0, 2.0, 5.0);
        let inv = inverse(&d).unwrap();
        assert!((inv * d - Matrix3::identity()).amax() < 1e-14);
        assert!(inverse(&Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0)).is_none());
    }

    #[test]
    fn refuses_what_is_not_block_tridiagonal_and_singular_blocks() {
        let mut a = BandMatrix::zeros(9, 5, 5);
        for i in 0..9 {
            a.set(i, i, 1.0);
        }
        a.set(2, 6, 1.0); // node 0 with node 2
        assert!(BlockOperand::from_band(&a).is_none());
        let zero = BlockOperand::from_band(&BandMatrix::zeros(6, 5, 5)).unwrap();
        assert!(!BlockLu::new(2).factor_combination(&zero, []));
    }
}
