//! Factor once, solve many: the one interface of the static solves and Newton iterations, and
//! the solver that takes the fastest factorisation that applies to a structure's matrices.

use crate::blocklu::BlockLu;
use crate::linalg::{BandLu, BandMatrix, Singular};

/// A factorisation of matrices of one shape and pattern, refactored in place.
pub trait LinearSolver {
    /// Factors `a`, which has the shape and pattern of the matrix the solver was made for.
    fn factor(&mut self, a: &BandMatrix) -> Result<(), Singular>;
    /// `b <- A^-1 b` with the last factors.
    fn solve_in_place(&self, b: &mut [f64]);
}

impl LinearSolver for BandLu {
    fn factor(&mut self, a: &BandMatrix) -> Result<(), Singular> {
        BandLu::factor(self, a)
    }

    fn solve_in_place(&self, b: &mut [f64]) {
        BandLu::solve_in_place(self, b)
    }
}

/// Block elimination on the tree of 3 x 3 node blocks ([`BlockLu`], no pivoting, linear in the
/// node count) where the pattern is a structure's; the band LU with partial pivoting where it
/// is not, and from the first nearly singular pivot block on. For matrices whose symmetric part
/// is positive definite (stiffness, mass, the Newton tangent of a stable step); an indefinite
/// matrix with moderate pivots would be eliminated without pivoting, so those use [`BandLu`].
#[derive(Clone, Debug)]
pub struct TreeLu {
    block: Option<BlockLu>,
    band: BandLu,
}

impl TreeLu {
    /// For matrices of `a`'s shape and pattern.
    pub fn new(a: &BandMatrix) -> Self {
        Self { block: BlockLu::new(a), band: BandLu::new(a) }
    }

    /// Whether the block elimination is in use (false once it has fallen back).
    pub fn is_block(&self) -> bool {
        self.block.is_some()
    }
}

impl LinearSolver for TreeLu {
    fn factor(&mut self, a: &BandMatrix) -> Result<(), Singular> {
        if self.block.as_mut().is_some_and(|b| b.factor(a).is_err()) {
            self.block = None;
        }
        match self.block {
            Some(_) => Ok(()),
            None => self.band.factor(a),
        }
    }

    fn solve_in_place(&self, b: &mut [f64]) {
        match &self.block {
            Some(block) => block.solve_in_place(b),
            None => self.band.solve_in_place(b),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of node blocks with a zero first pivot block in the second matrix: the block path
    /// solves the first, the band LU (after the fallback) the second and every later one.
    #[test]
    fn falls_back_to_the_band_lu_for_good() {
        let n = 6;
        let spd = |i: usize, j: usize| if i == j { 4.0 } else if i.abs_diff(j) == 3 { 1.0 } else { 0.0 };
        let a = BandMatrix::from_dense(&nalgebra::DMatrix::from_fn(n, n, spd));
        // Node block 1 (rows 3..6) zero on its diagonal: no pivot there without pivoting.
        let b = BandMatrix::from_dense(&nalgebra::DMatrix::from_fn(n, n, |i, j| if i >= 3 && i == j { 0.0 } else { spd(i, j) }));
        let mut lu = TreeLu::new(&a);
        assert!(lu.is_block());
        for (m, block) in [(&a, true), (&b, false), (&a, false)] {
            lu.factor(m).unwrap();
            assert_eq!(lu.is_block(), block);
            let rhs: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
            let mut x = rhs.clone();
            lu.solve_in_place(&mut x);
            let mut back = vec![0.0; n];
            m.mul_add(1.0, &x, &mut back);
            for (p, q) in back.iter().zip(&rhs) {
                assert!((p - q).abs() < 1e-12 * q.abs(), "{p} vs {q}");
            }
        }
    }
}
