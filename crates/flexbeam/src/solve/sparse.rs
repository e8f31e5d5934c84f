//! A general sparse LU (faer's, with partial pivoting and a COLAMD column ordering) for the
//! structure's matrices where the block elimination does not apply: the symbolic factorisation
//! once for a pattern, the numeric one refactored in place.
//!
//! The pattern is that of the structure's node blocks: entry (i, j) of the band is in it when
//! the 3 x 3 block of nodes (i / 3, j / 3) holds a nonzero in the matrix the solver is made for,
//! or i = j. Every matrix of one model couples the same node pairs (the nodes of one element,
//! or of one point mass), so an entry that is zero at rest (the axial-transverse coupling of a
//! straight unstressed beam) but not later is still in it.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::perm::PermRef;
use faer::sparse::linalg::lu::simplicial::{
    factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_scratch, solve_in_place_scratch, SimplicialLu,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuSymbolicParams, SymbolicLu};
use faer::sparse::linalg::{LuError, SupernodalThreshold};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

use crate::solve::linalg::{BandMatrix, Singular};

/// `P A Q = L U` of a sparse matrix stored as a band, refactored in place.
#[derive(Clone, Debug)]
pub struct SparseLu {
    n: usize,
    /// The pattern in compressed columns, checked once.
    pattern: SymbolicSparseColMat<usize>,
    /// The values of the pattern's entries, gathered from the band at each factorisation.
    values: Vec<f64>,
    /// The fill-reducing column ordering Q (COLAMD), from the symbolic factorisation.
    symbolic: SymbolicLu<usize>,
    /// The row interchanges P of the last factorisation, and their inverse.
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    numeric: SimplicialLu<usize, f64>,
    /// Workspace of the numeric factorisation and of the substitutions, allocated once.
    factor_work: Workspace,
    solve_work: Workspace,
}

/// A faer workspace of a fixed size (a clone allocates its own).
struct Workspace {
    size: StackReq,
    buffer: MemBuffer,
}

impl Workspace {
    fn new(size: StackReq) -> Self {
        Self { size, buffer: MemBuffer::new(size) }
    }

    fn stack(&mut self) -> &mut MemStack {
        MemStack::new(&mut self.buffer)
    }
}

impl Clone for Workspace {
    fn clone(&self) -> Self {
        Self::new(self.size)
    }
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Workspace({} bytes)", self.size.size_bytes())
    }
}

/// The pattern of `a`'s node blocks in compressed columns: entry (i, j) of the band when i = j
/// or the 3 x 3 block of nodes (i / 3, j / 3) holds a non-zero of `a`.
fn node_block_pattern(a: &BandMatrix) -> SymbolicSparseColMat<usize> {
    let n = a.order();
    let (kl, ku) = a.bandwidths();
    let coupled: std::collections::HashSet<(usize, usize)> = (0..n)
        .flat_map(|i| (i.saturating_sub(kl)..=(i + ku).min(n.saturating_sub(1))).map(move |j| (i, j)))
        .filter(|&(i, j)| a.get(i, j) != 0.0)
        .map(|(i, j)| (i / 3, j / 3))
        .collect();
    let mut columns = Vec::with_capacity(n + 1);
    let mut rows = Vec::new();
    columns.push(0);
    for j in 0..n {
        for i in j.saturating_sub(ku)..=(j + kl).min(n.saturating_sub(1)) {
            if i == j || coupled.contains(&(i / 3, j / 3)) {
                rows.push(i);
            }
        }
        columns.push(rows.len());
    }
    SymbolicSparseColMat::new_checked(n, n, columns, None, rows)
}

impl SparseLu {
    /// For matrices of `a`'s order and pattern (node blocks, see the module's documentation).
    pub fn new(a: &BandMatrix) -> Self {
        let n = a.order();
        let pattern = node_block_pattern(a);
        // Left-looking (simplicial, Gilbert-Peierls): the pattern's fronts are a few 3 x 3 blocks.
        let params = LuSymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), params).expect("the symbolic LU of a square pattern");
        Self {
            n,
            values: vec![0.0; pattern.row_idx().len()],
            pattern,
            symbolic,
            row_perm: vec![0; n],
            row_perm_inv: vec![0; n],
            numeric: SimplicialLu::new(),
            factor_work: Workspace::new(factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n)),
            solve_work: Workspace::new(solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq)),
        }
    }

    /// Factors `a`, whose nonzeros lie in the pattern of the matrix given to [`SparseLu::new`].
    pub fn factor(&mut self, a: &BandMatrix) -> Result<(), Singular> {
        assert_eq!(a.order(), self.n, "orders differ");
        let (columns, rows) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for j in 0..self.n {
            let column = columns[j]..columns[j + 1];
            for (value, &i) in self.values[column.clone()].iter_mut().zip(&rows[column]) {
                *value = a.get(i, j);
            }
        }
        if let Some(k) = self.values.iter().position(|x| !x.is_finite()) {
            return Err(Singular { column: rows[k] });
        }
        let matrix = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        factorize_simplicial_numeric_lu(
            &mut self.row_perm,
            &mut self.row_perm_inv,
            &mut self.numeric,
            matrix,
            self.symbolic.col_perm(),
            self.factor_work.stack(),
        )
        .map_err(|e| match e {
            LuError::SymbolicSingular { index } => Singular { column: index },
            LuError::Generic(_) => Singular { column: 0 },
        })?;
        // A zero pivot is taken when a column has nothing else: refuse it, as the band LU does.
        let u = self.numeric.u_factor_unsorted();
        for j in 0..self.n {
            let diagonal = u.row_idx_of_col(j).zip(u.val_of_col(j)).find(|(i, _)| *i == j).map_or(0.0, |(_, x)| *x);
            if diagonal == 0.0 || !diagonal.is_finite() {
                return Err(Singular { column: j });
            }
        }
        Ok(())
    }

    /// `b <- A^-1 b` with the last factors.
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        assert_eq!(b.len(), self.n);
        let rows = PermRef::new_checked(&self.row_perm, &self.row_perm_inv, self.n);
        let rhs = MatMut::from_column_major_slice_mut(b, self.n, 1);
        self.numeric.solve_in_place_with_conj(
            rows,
            self.symbolic.col_perm(),
            Conj::No,
            rhs,
            Par::Seq,
            self.solve_work.stack(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::linalg::BandLu;

    /// A tree of node blocks numbered parents first whose band is wide: node 0 has three children
    /// (1, 4, 7), each the root of a chain of three; diagonally dominant, unsymmetric.
    fn wide_tree(values: impl Fn(usize, usize) -> f64) -> BandMatrix {
        let parents = [None, Some(0), Some(1), Some(2), Some(0), Some(4), Some(5), Some(0), Some(7), Some(8)];
        let n = 3 * parents.len();
        let coupled = |bi: usize, bj: usize| bi == bj || parents[bi] == Some(bj) || parents[bj] == Some(bi);
        let w = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|&(i, j)| coupled(i / 3, j / 3))
            .map(|(i, j)| i.abs_diff(j))
            .max()
            .unwrap();
        let mut a = BandMatrix::zeros(n, w, w);
        for i in 0..n {
            for j in 0..n {
                if coupled(i / 3, j / 3) {
                    a.set(i, j, values(i, j));
                }
            }
        }
        a
    }

    fn residual(a: &BandMatrix, x: &[f64], b: &[f64]) -> f64 {
        let mut r = b.iter().map(|v| -v).collect::<Vec<_>>();
        a.mul_add(1.0, x, &mut r);
        r.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// Solves agree with the band LU's to round-off, refactored with new values of one pattern,
    /// including values that were zero when the pattern was taken.
    #[test]
    fn solves_a_wide_tree_as_the_band_lu_does() {
        let first = wide_tree(|i, j| {
            if i == j {
                10.0 + i as f64
            } else if (i + j) % 4 == 0 {
                0.0
            } else {
                1.0 / (1.0 + i as f64 + 2.0 * j as f64)
            }
        });
        let second =
            wide_tree(|i, j| if i == j { 7.0 - 0.1 * i as f64 } else { 0.5 * ((i * 7 + j * 3) % 5) as f64 - 1.0 });
        let mut sparse = SparseLu::new(&first);
        for a in [&first, &second, &first] {
            sparse.factor(a).unwrap();
            let mut band = BandLu::new(a);
            band.factor(a).unwrap();
            let b: Vec<f64> = (0..a.order()).map(|i| (i as f64).sin() + 2.0).collect();
            let (mut x, mut y) = (b.clone(), b.clone());
            sparse.solve_in_place(&mut x);
            band.solve_in_place(&mut y);
            assert!(residual(a, &x, &b) < 1e-13, "residual {}", residual(a, &x, &b));
            for (p, q) in x.iter().zip(&y) {
                assert!((p - q).abs() < 1e-12 * q.abs().max(1.0), "{p} vs {q}");
            }
        }
    }

    /// A matrix that needs row interchanges (zero diagonal blocks) is factored with pivoting;
    /// a singular one is refused.
    #[test]
    fn pivots_and_refuses_a_singular_matrix() {
        let swap = wide_tree(|i, j| {
            if i == j {
                0.0
            } else if i / 3 == j / 3 {
                3.0 + (i + 2 * j) as f64
            } else {
                0.25
            }
        });
        let mut lu = SparseLu::new(&swap);
        lu.factor(&swap).unwrap();
        let b: Vec<f64> = (0..swap.order()).map(|i| 1.0 + i as f64).collect();
        let mut x = b.clone();
        lu.solve_in_place(&mut x);
        assert!(residual(&swap, &x, &b) < 1e-11, "residual {}", residual(&swap, &x, &b));
        let zero = wide_tree(|_, _| 0.0);
        assert!(lu.factor(&zero).is_err());
        let mut nan = swap.clone();
        nan.set(4, 4, f64::NAN);
        assert!(lu.factor(&nan).is_err());
    }

    /// The pattern is the node blocks of the band that hold a non-zero, and the whole diagonal:
    /// checked entry by entry against that rule on a tree where the root's block with its first
    /// child holds one entry, in its first row (at (0, 3)), and one node's diagonal block is zero.
    #[test]
    fn the_pattern_is_every_node_block_with_a_non_zero_and_the_diagonal() {
        let a = wide_tree(|i, j| match (i / 3, j / 3) {
            (0, 1) if (i, j) != (0, 3) => 0.0,
            (5, 5) => 0.0,
            _ => 1.0 + (i + 2 * j) as f64,
        });
        let n = a.order();
        let holds = |bi: usize, bj: usize| (0..3).any(|r| (0..3).any(|c| a.get(3 * bi + r, 3 * bj + c) != 0.0));
        let (kl, ku) = a.bandwidths();
        let pattern = node_block_pattern(&a);
        for j in 0..n {
            let rows = &pattern.row_idx()[pattern.col_ptr()[j]..pattern.col_ptr()[j + 1]];
            let expected: Vec<usize> =
                (0..n).filter(|&i| i + ku >= j && j + kl >= i && (i == j || holds(i / 3, j / 3))).collect();
            assert_eq!(rows, expected, "column {j}");
        }
        assert!(holds(0, 1) && !holds(5, 5), "the test matrix");
    }
}
