//! The Newmark step for block-tridiagonal systems with 3 x 3 node blocks, the shape of every
//! chain's matrices (an element couples a node only with its neighbours).
//!
//! Each step solves `S(t) a = f - K(t) q* - c G v*` with `K(t) = K_0 + sum_k x_k(t) K_k` and
//! `S(t) = M + beta dt^2 K(t) + gamma dt c G` in one forward and one backward sweep over the
//! nodes. When the motion has changed, one pass first evaluates K(t) and S(t), and the forward
//! sweep factors S(t) by block elimination without pivoting between blocks,
//! `W_i = L_i D'_{i-1}^-1`, `D'_i = D_i - W_i U_{i-1}` (each `D'_i` inverted in closed form),
//! together with the forces and the forward substitution `y_i = r_i - W_i y_{i-1}`; the back
//! substitution is `a_i = D'_i^-1 (y_i - U_i a_{i+1})`. Fixed-size 3 x 3 algebra written out
//! keeps each node's work to a few dozen multiply-adds, which is what these small systems are
//! limited by (a general band LU spends most of its time on index arithmetic and pivot search). Elimination without pivoting is safe for the Newmark matrix, whose
//! symmetric part is positive definite in every stable and mildly unstable regime; a nearly
//! singular pivot block is reported, and the caller falls back to the band LU with partial
//! pivoting.

use multiversion::multiversion;
use nalgebra::{Matrix3, Vector3};

use crate::linalg::BandMatrix;

/// One node row of a block-tridiagonal matrix: `[L_i, D_i, U_i]`, coupling node i with nodes
/// i - 1, i and i + 1 (the missing neighbours of the end nodes are zero blocks).
type BlockRow = [Matrix3<f64>; 3];

/// The node rows of `a`, or `None` if `a` is not block-tridiagonal with 3 x 3 blocks. An order
/// that is not a multiple of 3 (a reduced model of 1, 2, 4 or 5 coordinates) is padded with
/// uncoupled coordinates whose diagonal entry is `padding`.
fn block_rows(a: &BandMatrix, padding: f64) -> Option<Vec<BlockRow>> {
    let n = a.order();
    if n == 0 {
        return None;
    }
    let (kl, ku) = a.bandwidths();
    // Every stored entry must fall in the three blocks of its row.
    for i in 0..n {
        for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
            if (i / 3).abs_diff(j / 3) > 1 && a.get(i, j) != 0.0 {
                return None;
            }
        }
    }
    let nodes = n.div_ceil(3);
    let entry = |i: usize, j: usize| match (i < n && j < n, i == j) {
        (true, _) => a.get(i, j),
        (false, true) => padding,
        (false, false) => 0.0,
    };
    let block = |bi: usize, bj: usize| Matrix3::from_fn(|r, c| entry(3 * bi + r, 3 * bj + c));
    let row = |i: usize| {
        let lower = if i > 0 { block(i, i - 1) } else { Matrix3::zeros() };
        let upper = if i + 1 < nodes { block(i, i + 1) } else { Matrix3::zeros() };
        [lower, block(i, i), upper]
    };
    Some((0..nodes).map(row).collect())
}

#[inline(always)]
fn node(x: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2])
}

#[inline(always)]
fn set_node(x: &mut [f64], i: usize, value: Vector3<f64>) {
    x[3 * i..3 * i + 3].copy_from_slice(value.as_slice());
}

/// `a x`, written out: the generic product compiles to slower code for these small operands.
#[inline(always)]
fn mul(a: &Matrix3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        a.m11 * x.x + a.m12 * x.y + a.m13 * x.z,
        a.m21 * x.x + a.m22 * x.y + a.m23 * x.z,
        a.m31 * x.x + a.m32 * x.y + a.m33 * x.z,
    )
}

/// `a b`, column by column.
#[inline(always)]
fn mul_matrix(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
    let column = |j: usize| mul(a, &Vector3::new(b[(0, j)], b[(1, j)], b[(2, j)]));
    Matrix3::from_columns(&[column(0), column(1), column(2)])
}

/// Row i of `A x`.
#[inline(always)]
fn row_product(row: &BlockRow, x: &[f64], i: usize) -> Vector3<f64> {
    let mut s = mul(&row[1], &node(x, i));
    if i > 0 {
        s += mul(&row[0], &node(x, i - 1));
    }
    if 3 * (i + 1) < x.len() {
        s += mul(&row[2], &node(x, i + 1));
    }
    s
}

/// A block is treated as singular when |det| falls below this times its largest entry cubed.
const BLOCK_PIVOT_TOLERANCE: f64 = 1e-12;

/// The inverse of a 3 x 3 matrix by its adjugate, or `None` when it is nearly singular.
#[inline(always)]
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
    (det.abs() > BLOCK_PIVOT_TOLERANCE * scale && det.is_finite()).then(|| adj * det.recip())
}

/// A pivot block of the Newmark matrix was nearly singular; the solution is unusable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NearlySingularBlock;

/// The Newmark step's linear algebra for a block-tridiagonal system.
#[derive(Clone, Debug)]
pub struct BlockNewmark {
    beta_dt2: f64,
    gamma_dt: f64,
    mass: Vec<BlockRow>,
    gyroscopic: Vec<BlockRow>,
    stiffness: Vec<BlockRow>,
    stiffness_terms: Vec<Vec<BlockRow>>,
    /// The motion scalars `x_k` and the damping coefficient c (`C = c G`).
    x: Vec<f64>,
    c: f64,
    /// K(t) and S(t) need evaluating and factoring for the current scalars.
    stale: bool,
    /// K(t) and S(t) at the current scalars.
    k_t: Vec<BlockRow>,
    s_t: Vec<BlockRow>,
    /// The factors of S(t) besides its upper blocks: `W_i` and `D'_i^-1` per node.
    multipliers: Vec<Matrix3<f64>>,
    inverses: Vec<Matrix3<f64>>,
    /// The right-hand side of a solve that refactors, restored if the factorisation fails.
    kept: Vec<f64>,
    /// q, v and rhs padded to whole nodes, when the order is not a multiple of 3.
    padded: Option<[Vec<f64>; 3]>,
}

impl BlockNewmark {
    /// The kernel for `M`, `G`, `K_0` and the `K_k`, or `None` if one of them is not
    /// block-tridiagonal in 3 x 3 node blocks.
    pub fn new(
        mass: &BandMatrix,
        gyroscopic: &BandMatrix,
        stiffness: &BandMatrix,
        stiffness_terms: &[&BandMatrix],
        beta_dt2: f64,
        gamma_dt: f64,
    ) -> Option<Self> {
        let order = mass.order();
        let mass = block_rows(mass, 1.0)?;
        let nodes = mass.len();
        let zero = Matrix3::zeros();
        Some(Self {
            beta_dt2,
            gamma_dt,
            gyroscopic: block_rows(gyroscopic, 0.0)?,
            k_t: block_rows(stiffness, 0.0)?,
            s_t: mass.clone(),
            stiffness: block_rows(stiffness, 0.0)?,
            stiffness_terms: stiffness_terms.iter().map(|k| block_rows(k, 0.0)).collect::<Option<_>>()?,
            x: vec![0.0; stiffness_terms.len()],
            c: 0.0,
            stale: true,
            multipliers: vec![zero; nodes],
            inverses: vec![zero; nodes],
            kept: vec![0.0; 3 * nodes],
            padded: (!order.is_multiple_of(3)).then(|| std::array::from_fn(|_| vec![0.0; 3 * nodes])),
            mass,
        })
    }

    /// Sets the motion scalars `x_k` and c; the next [`solve`](Self::solve) evaluates and
    /// factors the matrices for them.
    pub fn set_motion(&mut self, x: impl IntoIterator<Item = f64>, c: f64) {
        for (slot, value) in self.x.iter_mut().zip(x) {
            *slot = value;
        }
        self.c = c;
        self.stale = true;
    }

    /// `rhs <- S(t)^-1 (rhs - K(t) q - c G v)`. On error `rhs` is unchanged.
    pub fn solve(&mut self, q: &[f64], v: &[f64], rhs: &mut [f64]) -> Result<(), NearlySingularBlock> {
        let Some([mut qp, mut vp, mut rp]) = self.padded.take() else {
            return sweep(self, q, v, rhs);
        };
        let n = q.len();
        qp[..n].copy_from_slice(q);
        vp[..n].copy_from_slice(v);
        rp[..n].copy_from_slice(rhs);
        let solved = sweep(self, &qp, &vp, &mut rp);
        rhs.copy_from_slice(&rp[..n]);
        self.padded = Some([qp, vp, rp]);
        solved
    }

    /// `K(t) = K_0 + sum_k x_k K_k` and `S(t) = M + beta dt^2 K(t) + gamma dt c G`, in one
    /// pass over the blocks.
    #[inline(always)]
    fn evaluate(&mut self) {
        let c = self.gamma_dt * self.c;
        for i in 0..self.mass.len() {
            for b in 0..3 {
                let mut k: [f64; 9] = self.stiffness[i][b].as_slice().try_into().expect("3 x 3");
                for (x, term) in self.x.iter().zip(&self.stiffness_terms) {
                    for (k, t) in k.iter_mut().zip(term[i][b].as_slice()) {
                        *k += x * t;
                    }
                }
                let (m, g) = (self.mass[i][b].iter(), self.gyroscopic[i][b].iter());
                for (((s, m), g), k) in self.s_t[i][b].iter_mut().zip(m).zip(g).zip(&k) {
                    *s = m + self.beta_dt2 * k + c * g;
                }
                self.k_t[i][b].as_mut_slice().copy_from_slice(&k);
            }
        }
    }

    /// Block elimination of node row i of S(t) (rows before i done).
    #[inline(always)]
    fn eliminate(&mut self, i: usize) -> Result<(), NearlySingularBlock> {
        let [lower, mut d, _] = self.s_t[i];
        if i > 0 {
            let w = mul_matrix(&lower, &self.inverses[i - 1]);
            d -= mul_matrix(&w, &self.s_t[i - 1][2]);
            self.multipliers[i] = w;
        }
        self.inverses[i] = inverse(&d).ok_or(NearlySingularBlock)?;
        Ok(())
    }
}

/// [`BlockNewmark::solve`]: the forward sweep (eliminating S(t) first when the motion has
/// changed, then the forces and the forward substitution, node by node) and the back
/// substitution. Compiled also for AVX2 with FMA and chosen at run time where the processor has
/// them (the 3 x 3 algebra then takes about a tenth less time).
#[multiversion(targets("x86_64+avx2+fma"))]
fn sweep(kernel: &mut BlockNewmark, q: &[f64], v: &[f64], rhs: &mut [f64]) -> Result<(), NearlySingularBlock> {
    let refactor = kernel.stale;
    if refactor {
        kernel.kept.copy_from_slice(rhs);
        kernel.evaluate();
    }
    let mut previous = Vector3::zeros();
    for i in 0..kernel.mass.len() {
        if refactor && kernel.eliminate(i).is_err() {
            rhs.copy_from_slice(&kernel.kept);
            return Err(NearlySingularBlock);
        }
        let force = row_product(&kernel.k_t[i], q, i) + row_product(&kernel.gyroscopic[i], v, i) * kernel.c;
        previous = node(rhs, i) - force - mul(&kernel.multipliers[i], &previous);
        set_node(rhs, i, previous);
    }
    let mut next = Vector3::zeros();
    for i in (0..kernel.mass.len()).rev() {
        next = mul(&kernel.inverses[i], &(node(rhs, i) - mul(&kernel.s_t[i][2], &next)));
        set_node(rhs, i, next);
    }
    kernel.stale = false;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::BandLu;

    /// A block-tridiagonal test matrix of order n, diagonally dominant when `shift` is large.
    fn matrix(n: usize, seed: f64, shift: f64) -> BandMatrix {
        let mut a = BandMatrix::zeros(n, 5, 5);
        for i in 0..n {
            for j in i.saturating_sub(5)..=(i + 5).min(n - 1) {
                if (i / 3).abs_diff(j / 3) <= 1 {
                    let v = (seed * i as f64 + 1.3 * j as f64).sin();
                    a.set(i, j, if i == j { shift + v } else { v });
                }
            }
        }
        a
    }

    /// The step against forming `S` and `K q + c G v` in band storage and solving by the band
    /// LU with pivoting, for two motion states in turn and a repeated solve without refactoring.
    #[test]
    fn agrees_with_the_band_lu() {
        for n in 1..=15 {
            agrees_with_the_band_lu_at(n);
        }
    }

    fn agrees_with_the_band_lu_at(n: usize) {
        let (m, g, k0, k1, k2) = (matrix(n, 0.3, 4.0), matrix(n, 0.9, 0.0), matrix(n, 0.7, 2.0), matrix(n, 1.1, 0.5), matrix(n, 0.2, 0.1));
        let (beta_dt2, gamma_dt) = (0.3, 0.6);
        let mut kernel = BlockNewmark::new(&m, &g, &k0, &[&k1, &k2], beta_dt2, gamma_dt).expect("block tridiagonal");
        let q: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let v: Vec<f64> = (0..n).map(|i| (2.0 * i as f64).sin()).collect();
        let f: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
        for (x, c) in [([0.5, -0.25], 0.8), ([1.5, 0.75], -0.4)] {
            let mut kt = k0.clone();
            kt.axpy(x[0], &k1);
            kt.axpy(x[1], &k2);
            let mut s = m.clone();
            s.axpy(beta_dt2, &kt);
            s.axpy(gamma_dt * c, &g);
            let mut expected = f.clone();
            kt.mul_add(-1.0, &q, &mut expected);
            g.mul_add(-c, &v, &mut expected);
            let mut lu = BandLu::new(&s);
            lu.factor(&s).unwrap();
            lu.solve_in_place(&mut expected);

            kernel.set_motion(x, c);
            for _ in 0..2 {
                let mut got = f.clone();
                kernel.solve(&q, &v, &mut got).unwrap();
                for (p, e) in got.iter().zip(&expected) {
                    assert!((p - e).abs() < 1e-12 * e.abs().max(1.0), "{p} vs {e}");
                }
            }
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
        assert!(block_rows(&a, 0.0).is_none());
        let zero = BandMatrix::zeros(6, 5, 5);
        let mut kernel = BlockNewmark::new(&zero, &zero, &zero, &[], 1.0, 1.0).unwrap();
        let mut rhs = vec![1.0; 6];
        assert_eq!(kernel.solve(&[0.0; 6], &[0.0; 6], &mut rhs), Err(NearlySingularBlock));
    }
}
