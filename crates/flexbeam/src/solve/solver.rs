//! Factor once, solve many: the one interface of the static solves and Newton iterations, and
//! the solver that takes the fastest factorisation that applies to a structure's matrices.

use crate::solve::blocklu::BlockLu;
use crate::solve::linalg::{BandLu, BandMatrix, Singular};
use crate::solve::sparse::SparseLu;

/// A factorisation of matrices of one shape and pattern, refactored in place.
pub trait LinearSolver {
    /// Factors `a`, which has the shape and pattern of the matrix the solver was made for.
    fn factor(&mut self, a: &BandMatrix) -> Result<(), Singular>;
    /// `b <- A^-1 b` with the last factors.
    fn solve_in_place(&mut self, b: &mut [f64]);
}

/// The widest half-bandwidth at which the band LU, `n kl (2 kl + ku)` multiply-adds, is the
/// faster pivoting LU of a structure's matrices; beyond it faer's sparse LU, about linear in the
/// DOFs on a tree, is. Measured (BENCHMARKS.md, (i)): a chain (kl = 5) 6.4 us against 26 us, the
/// three-armed tree of 22 elements (kl = 23) 31 us against 38 us, three arms of 40 (kl = 125)
/// 3.3 ms against 0.25 ms.
pub const BAND_LU_WIDEST: usize = 30;

/// Whether the band LU is the one to use on matrices of `a`'s shape: a narrow band, or a full
/// one (a reduced model, dense, where a sparse LU has nothing to skip).
pub fn band_lu_fits(a: &BandMatrix) -> bool {
    let (kl, ku) = a.bandwidths();
    let last = a.order().saturating_sub(1);
    kl.max(ku) <= BAND_LU_WIDEST || (kl == last && ku == last)
}

/// LU with partial pivoting of matrices of any pattern: the band LU or faer's sparse LU, as
/// [`band_lu_fits`] says.
#[derive(Clone, Debug)]
pub enum PivotingLu {
    Band(BandLu),
    Sparse(Box<SparseLu>),
}

impl PivotingLu {
    /// For matrices of `a`'s shape and pattern.
    pub fn new(a: &BandMatrix) -> Self {
        if band_lu_fits(a) {
            Self::Band(BandLu::new(a))
        } else {
            Self::Sparse(Box::new(SparseLu::new(a)))
        }
    }
}

impl LinearSolver for PivotingLu {
    fn factor(&mut self, a: &BandMatrix) -> Result<(), Singular> {
        match self {
            Self::Band(lu) => lu.factor(a),
            Self::Sparse(lu) => lu.factor(a),
        }
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        match self {
            Self::Band(lu) => lu.solve_in_place(b),
            Self::Sparse(lu) => lu.solve_in_place(b),
        }
    }
}

/// Block elimination on the tree of 3 x 3 node blocks ([`BlockLu`], no pivoting, linear in the
/// node count) where the pattern is a structure's; an LU with partial pivoting ([`PivotingLu`])
/// where it is not, and from the first nearly singular pivot block on. For matrices whose
/// symmetric part is positive definite (stiffness, mass, the Newton tangent of a stable step); an
/// indefinite matrix with moderate pivots would be eliminated without pivoting, so those use
/// [`PivotingLu`].
#[derive(Clone, Debug)]
pub struct TreeLu {
    block: Option<BlockLu>,
    /// Made on first need.
    pivoting: Option<PivotingLu>,
}

impl TreeLu {
    /// For matrices of `a`'s shape and pattern.
    pub fn new(a: &BandMatrix) -> Self {
        Self { block: BlockLu::new(a), pivoting: None }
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
        if self.block.is_some() {
            return Ok(());
        }
        self.pivoting.get_or_insert_with(|| PivotingLu::new(a)).factor(a)
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        match (&self.block, &mut self.pivoting) {
            (Some(block), _) => block.solve_in_place(b),
            (None, Some(lu)) => lu.solve_in_place(b),
            (None, None) => panic!("solve before factor"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The band LU for a narrow band and a dense matrix, the sparse LU for a wide sparse band.
    #[test]
    fn the_pivoting_lu_is_chosen_by_the_band() {
        let shaped = |n: usize, w: usize| BandMatrix::zeros(n, w, w);
        assert!(matches!(PivotingLu::new(&shaped(300, BAND_LU_WIDEST)), PivotingLu::Band(_)));
        assert!(matches!(PivotingLu::new(&shaped(300, BAND_LU_WIDEST + 1)), PivotingLu::Sparse(_)));
        assert!(matches!(PivotingLu::new(&shaped(40, 39)), PivotingLu::Band(_)));
        // Full below the diagonal only is not dense.
        assert!(matches!(PivotingLu::new(&BandMatrix::zeros(40, 39, 5)), PivotingLu::Sparse(_)));
    }

    /// A chain of node blocks with a zero first pivot block in the second matrix: the block path
    /// solves the first, the band LU (after the fallback) the second and every later one.
    #[test]
    fn falls_back_to_the_band_lu_for_good() {
        let n = 6;
        let spd = |i: usize, j: usize| {
            if i == j {
                4.0
            } else if i.abs_diff(j) == 3 {
                1.0
            } else {
                0.0
            }
        };
        let a = BandMatrix::from_dense(&nalgebra::DMatrix::from_fn(n, n, spd));
        // Node block 1 (rows 3..6) zero on its diagonal: no pivot there without pivoting.
        let b =
            BandMatrix::from_dense(&nalgebra::DMatrix::from_fn(
                n,
                n,
                |i, j| if i >= 3 && i == j { 0.0 } else { spd(i, j) },
            ));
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
