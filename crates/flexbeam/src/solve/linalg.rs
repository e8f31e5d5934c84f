//! Linear algebra for banded systems: storage, LU with partial pivoting, and the symmetric
//! generalised eigenproblem.
//!
//! Every matrix of a beam chain is banded: nodes are numbered along the chain, an element couples
//! two neighbouring nodes of three DOFs each, so no entry lies more than five places from the
//! diagonal. A reduced (modal) model is dense, which is the band case `kl = ku = n - 1`. One
//! storage type therefore serves the full and the reduced models, and the time loop factors and
//! solves without allocating.

use nalgebra::{Complex, DMatrix};

use crate::solve::solver::{LinearSolver, TreeLu};

/// A square band matrix: entry (i, j) is stored when `i - kl <= j <= i + ku`.
///
/// Diagonal-major layout: diagonal `d = j - i` is stored contiguously, entry (i, j) at
/// `data[(j + kl - i) * n + i]`, so a product with a vector is a few long vectorisable loops.
/// Matrices of one model share `(n, kl, ku)`, so a linear combination of them is an axpy over
/// `data`.
#[derive(Clone, Debug, PartialEq)]
pub struct BandMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    data: Vec<f64>,
}

impl BandMatrix {
    /// The zero matrix of order `n` with `kl` sub- and `ku` super-diagonals.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        let (kl, ku) = (kl.min(n.saturating_sub(1)), ku.min(n.saturating_sub(1)));
        Self { n, kl, ku, data: vec![0.0; n * (kl + ku + 1)] }
    }

    /// A dense matrix stored as a full band (`kl = ku = n - 1`).
    pub(crate) fn from_dense(a: &DMatrix<f64>) -> Self {
        let n = a.nrows();
        let mut b = Self::zeros(n, n.saturating_sub(1), n.saturating_sub(1));
        for i in 0..n {
            for j in 0..n {
                b.set(i, j, a[(i, j)]);
            }
        }
        b
    }

    pub fn order(&self) -> usize {
        self.n
    }

    /// Number of (sub, super) diagonals.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    fn width(&self) -> usize {
        self.kl + self.ku + 1
    }

    fn in_band(&self, i: usize, j: usize) -> bool {
        j + self.kl >= i && j <= i + self.ku
    }

    fn index(&self, i: usize, j: usize) -> usize {
        debug_assert!(i < self.n && j < self.n && self.in_band(i, j));
        (j + self.kl - i) * self.n + i
    }

    /// Diagonal `dd - kl` as (first row, its entries).
    fn diagonal(&self, dd: usize) -> (usize, &[f64]) {
        let n = self.n;
        let (first_row, len) = if dd < self.kl { (self.kl - dd, n - (self.kl - dd)) } else { (0, n - (dd - self.kl)) };
        (first_row, &self.data[dd * n + first_row..dd * n + first_row + len])
    }

    /// Entry (i, j); zero outside the band.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if self.in_band(i, j) {
            self.data[self.index(i, j)]
        } else {
            0.0
        }
    }

    /// Sets entry (i, j), which must lie in the band.
    pub fn set(&mut self, i: usize, j: usize, value: f64) {
        let k = self.index(i, j);
        self.data[k] = value;
    }

    /// Adds `value` to entry (i, j), which must lie in the band.
    pub fn add(&mut self, i: usize, j: usize, value: f64) {
        let k = self.index(i, j);
        self.data[k] += value;
    }

    fn assert_same_shape(&self, other: &Self) {
        assert_eq!((self.n, self.kl, self.ku), (other.n, other.kl, other.ku), "band shapes differ");
    }

    /// `self = alpha * other` (same shape).
    pub(crate) fn assign_scaled(&mut self, alpha: f64, other: &Self) {
        self.assert_same_shape(other);
        self.data.iter_mut().zip(&other.data).for_each(|(a, b)| *a = alpha * b);
    }

    /// `|A|`, entry by entry.
    pub fn abs(&self) -> BandMatrix {
        BandMatrix { data: self.data.iter().map(|a| a.abs()).collect(), ..self.clone() }
    }

    /// `self *= alpha`.
    pub fn scale(&mut self, alpha: f64) {
        self.data.iter_mut().for_each(|a| *a *= alpha);
    }

    /// `self += alpha * other` (same shape).
    pub fn axpy(&mut self, alpha: f64, other: &Self) {
        self.assert_same_shape(other);
        if alpha != 0.0 {
            self.data.iter_mut().zip(&other.data).for_each(|(a, b)| *a += alpha * b);
        }
    }

    /// `y += alpha * A x`, one pass per diagonal.
    pub fn mul_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.n && y.len() == self.n);
        for dd in 0..self.width() {
            let (i0, a) = self.diagonal(dd);
            let j0 = i0 + dd - self.kl;
            for ((yi, aij), xj) in y[i0..i0 + a.len()].iter_mut().zip(a).zip(&x[j0..j0 + a.len()]) {
                *yi += alpha * aij * xj;
            }
        }
    }

    /// `x^T A y`.
    pub fn bilinear(&self, x: &[f64], y: &[f64]) -> f64 {
        let mut ay = vec![0.0; self.n];
        self.mul_add(1.0, y, &mut ay);
        dot(x, &ay)
    }

    /// The same matrix as a dense one.
    pub fn to_dense(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, self.n, |i, j| self.get(i, j))
    }

    /// Largest |a_ij - a_ji| relative to the largest |a_ij|: zero for a symmetric matrix.
    pub fn asymmetry(&self) -> f64 {
        let scale = self.data.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        let mut worst = 0.0_f64;
        for i in 0..self.n {
            for j in i..(i + self.ku.max(self.kl) + 1).min(self.n) {
                worst = worst.max((self.get(i, j) - self.get(j, i)).abs());
            }
        }
        if scale > 0.0 {
            worst / scale
        } else {
            0.0
        }
    }

    /// Is this symmetric matrix positive definite?
    pub fn is_positive_definite(&self) -> bool {
        self.negative_eigenvalues() == Some(0)
    }

    /// How many eigenvalues of this symmetric matrix are negative: the negative pivots of its
    /// band `L D L^T` factorisation without pivoting (Sylvester's law of inertia; the Sturm count
    /// of `K - sigma M` is the number of eigenvalues of the pencil below sigma). `None` when a
    /// pivot is zero or not a number: the matrix is singular to the elimination, and the count
    /// is undecided.
    pub(crate) fn negative_eigenvalues(&self) -> Option<usize> {
        let b = self.kl.max(self.ku);
        let n = self.n;
        // The unit lower factor in a dense row window of width b + 1: l[i][j - i + b], D apart.
        let mut l = vec![0.0; n * (b + 1)];
        let mut d = vec![0.0; n];
        let mut negative = 0;
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                let mut s = self.get(i, j);
                for k in i.saturating_sub(b).max(j.saturating_sub(b))..j {
                    s -= l[i * (b + 1) + k + b - i] * d[k] * l[j * (b + 1) + k + b - j];
                }
                if i == j {
                    if !(s != 0.0 && s.is_finite()) {
                        return None;
                    }
                    d[i] = s;
                    negative += usize::from(s < 0.0);
                } else {
                    l[i * (b + 1) + j + b - i] = s / d[j];
                }
            }
        }
        Some(negative)
    }
}

/// A symmetric operator applied to a vector, `y += alpha A x`: a band matrix, or a stiffness whose
/// products are computed more accurately than from its assembled band.
pub trait Product {
    fn mul_add(&self, alpha: f64, x: &[f64], y: &mut [f64]);
}

impl Product for BandMatrix {
    fn mul_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        BandMatrix::mul_add(self, alpha, x, y);
    }
}

/// Euclidean inner product.
///
/// Four partial sums break the dependency chain of one running sum, which otherwise bounds the
/// short band rows of the time loop by the latency of a floating-point add.
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        for k in 0..4 {
            acc[k] += a[k] * b[k];
        }
    }
    let tail: f64 = xr.iter().zip(yr).map(|(a, b)| a * b).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// A band matrix stored in a [`BandLu`]'s working layout (rows with room for pivoting fill).
#[derive(Clone, Debug)]
pub struct LuOperand(Vec<f64>);

/// The factorisation failed: the matrix is singular to working precision.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("matrix is singular (zero pivot in column {column})")]
pub struct Singular {
    pub column: usize,
}

/// LU factorisation with partial pivoting of a band matrix, `P A = L U` (LAPACK `gbtf2`).
///
/// Row interchanges can widen U by `kl` diagonals, so rows are stored with `kl` extra columns on
/// the right. The buffers are allocated once by [`BandLu::new`]; [`BandLu::factor`] refactors in place.
#[derive(Clone, Debug)]
pub struct BandLu {
    n: usize,
    kl: usize,
    ku: usize,
    /// Row i holds columns `i - kl ..= i + ku + kl` at `i * width + (j + kl - i)`.
    lu: Vec<f64>,
    pivots: Vec<usize>,
    /// 1 / u_kk, so the back substitution multiplies instead of divides.
    inv_diagonal: Vec<f64>,
}

impl BandLu {
    /// Workspace for matrices shaped like `a`.
    pub fn new(a: &BandMatrix) -> Self {
        let (kl, ku) = a.bandwidths();
        Self {
            n: a.n,
            kl,
            ku,
            lu: vec![0.0; a.n * (2 * kl + ku + 1)],
            pivots: vec![0; a.n],
            inv_diagonal: vec![0.0; a.n],
        }
    }

    fn width(&self) -> usize {
        2 * self.kl + self.ku + 1
    }

    /// `a` in this factorisation's working layout, for [`BandLu::factor_combination`].
    pub(crate) fn operand(&self, a: &BandMatrix) -> LuOperand {
        assert_eq!((a.n, a.kl, a.ku), (self.n, self.kl, self.ku), "band shapes differ");
        let w = self.width();
        let mut rows = vec![0.0; self.n * w];
        for dd in 0..a.width() {
            // Entry (i, j) of diagonal dd sits at offset dd of row i here too.
            let (i0, diag) = a.diagonal(dd);
            for (r, value) in diag.iter().enumerate() {
                rows[(i0 + r) * w + dd] = *value;
            }
        }
        LuOperand(rows)
    }

    /// Factors `a` (same shape as the matrix given to [`BandLu::new`]) in place of the old factors.
    pub fn factor(&mut self, a: &BandMatrix) -> Result<(), Singular> {
        assert_eq!((a.n, a.kl, a.ku), (self.n, self.kl, self.ku), "band shapes differ");
        let w = self.width();
        self.lu.fill(0.0);
        for dd in 0..a.width() {
            let (i0, diag) = a.diagonal(dd);
            for (r, value) in diag.iter().enumerate() {
                self.lu[(i0 + r) * w + dd] = *value;
            }
        }
        self.eliminate()
    }

    /// Factors `constant + sum alpha_k term_k` without an intermediate matrix: the combination
    /// is formed by contiguous axpys straight into the working storage (the time loop's path).
    pub fn factor_combination<'a>(
        &mut self,
        constant: &LuOperand,
        terms: impl IntoIterator<Item = (f64, &'a LuOperand)>,
    ) -> Result<(), Singular> {
        self.lu.copy_from_slice(&constant.0);
        for (alpha, term) in terms {
            if alpha != 0.0 {
                self.lu.iter_mut().zip(&term.0).for_each(|(x, t)| *x += alpha * t);
            }
        }
        self.eliminate()
    }

    /// Gaussian elimination with partial pivoting of the working storage. The chain's matrices
    /// always have five diagonals on each side: that case gets its own instance of the kernel,
    /// with the loop bounds known at compile time.
    fn eliminate(&mut self) -> Result<(), Singular> {
        let (lu, pivots, inv) = (&mut self.lu[..], &mut self.pivots[..], &mut self.inv_diagonal[..]);
        match (self.kl, self.ku) {
            (5, 5) => eliminate(lu, pivots, inv, self.n, 5, 5),
            (kl, ku) => eliminate(lu, pivots, inv, self.n, kl, ku),
        }
    }

    /// Solves `A x = b` in place with the current factors.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        assert_eq!(b.len(), self.n);
        match (self.kl, self.ku) {
            (5, 5) => substitute(&self.lu, &self.pivots, &self.inv_diagonal, b, 5, 5),
            (kl, ku) => substitute(&self.lu, &self.pivots, &self.inv_diagonal, b, kl, ku),
        }
    }
}

/// `P A = L U` in place (LAPACK `gbtf2`), in the row layout of [`BandLu`]. Row swaps can fill
/// U up to `kl + ku` superdiagonals, so every update spans that many columns (zeros beyond the
/// actual fill change nothing).
#[inline(always)]
fn eliminate(
    lu: &mut [f64],
    pivots: &mut [usize],
    inv_diagonal: &mut [f64],
    n: usize,
    kl: usize,
    ku: usize,
) -> Result<(), Singular> {
    let w = 2 * kl + ku + 1;
    let at = |i: usize, j: usize| i * w + (j + kl - i);
    for k in 0..n {
        let last_row = (k + kl).min(n - 1);
        let last_col = (k + kl + ku).min(n - 1);
        let (mut p, mut best) = (k, lu[at(k, k)].abs());
        for i in k + 1..=last_row {
            let v = lu[at(i, k)].abs();
            if v > best {
                (p, best) = (i, v);
            }
        }
        pivots[k] = p;
        let pivot = lu[at(p, k)];
        if pivot == 0.0 || !pivot.is_finite() {
            return Err(Singular { column: k });
        }
        inv_diagonal[k] = 1.0 / pivot;
        if p != k {
            for j in k..=last_col {
                lu.swap(at(k, j), at(p, j));
            }
        }
        let span = last_col - k;
        let (above, below) = lu.split_at_mut((k + 1) * w);
        let pivot_row = &above[k * w + kl + 1..k * w + kl + 1 + span];
        for (r, row) in below.chunks_exact_mut(w).take(last_row - k).enumerate() {
            // Row i = k + 1 + r: column k sits at offset kl - r - 1.
            let ik = kl - r - 1;
            let l = row[ik] * inv_diagonal[k];
            row[ik] = l;
            for (x, u) in row[ik + 1..ik + 1 + span].iter_mut().zip(pivot_row) {
                *x -= l * u;
            }
        }
    }
    Ok(())
}

/// Forward and back substitution with the factors of [`eliminate`]. The back substitution goes
/// by columns: each solved unknown updates the rows above it, which are independent of each
/// other (no dependency chain through a running sum).
#[inline(always)]
fn substitute(lu: &[f64], pivots: &[usize], inv_diagonal: &[f64], b: &mut [f64], kl: usize, ku: usize) {
    let n = b.len();
    let w = 2 * kl + ku + 1;
    // Entries of one column are w - 1 apart: (i, k) sits at i (w - 1) + k + kl.
    for k in 0..n {
        b.swap(k, pivots[k]);
        let bk = b[k];
        let last = (k + kl).min(n - 1);
        for (i, bi) in b.iter_mut().enumerate().take(last + 1).skip(k + 1) {
            *bi -= lu[i * (w - 1) + k + kl] * bk;
        }
    }
    for k in (0..n).rev() {
        b[k] *= inv_diagonal[k];
        let bk = b[k];
        let first = k.saturating_sub(kl + ku);
        for (i, bi) in b.iter_mut().enumerate().take(k).skip(first) {
            *bi -= lu[i * (w - 1) + k + kl] * bk;
        }
    }
}

/// Why a generalised eigenproblem could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EigenError {
    #[error("stiffness matrix is not positive definite (is every beam connected to the hub?)")]
    StiffnessNotDefinite,
    #[error("mass matrix is not positive definite")]
    MassNotDefinite,
    #[error("subspace iteration did not converge in {iterations} iterations")]
    NotConverged { iterations: usize },
    #[error("the dense eigensolver did not converge")]
    Dense,
    #[error("an eigenpair's backward error |K x - lambda M x| / ||K| |x| + |lambda| |M| |x|| is {residual:.1e}, \
        above the bound {limit:.0e}", limit = RESIDUAL_LIMIT)]
    Residual { residual: f64 },
    #[error("the Sturm count of K - sigma M at sigma = {shift:.6e} 1/s^2 finds {} eigenvalues below it where the \
        solver found {expected}: a mode was \
            skipped", below.map_or("an undecided number of".to_owned(), |b| b.to_string()))]
    Skipped { shift: f64, expected: usize, below: Option<usize> },
    #[error("no gap of {:.0}% in the {subspace} Ritz values above the {count}-th places a Sturm shift to check that \
        no mode was skipped", STURM_GAP * 100.0)]
    NoGap { count: usize, subspace: usize },
}

/// faer's copy of a dense matrix.
fn to_faer(a: &DMatrix<f64>) -> faer::Mat<f64> {
    faer::Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// Eigenvalues, ascending, and orthonormal eigenvectors (columns, in the same order) of the
/// symmetric matrix `a`: nalgebra's implicit symmetric QR. (faer's self-adjoint
/// eigendecomposition was measured and not kept: on the reduced pencils of a 200-element beam,
/// whose eigenvalues span 1e9, it put the lowest rotating frequency 0.8 % low, 4.4771 against
/// 4.5125 rad/s; BENCHMARKS.md.)
pub(crate) fn symmetric_eigen(a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), EigenError> {
    let eig = nalgebra::SymmetricEigen::new(a.clone());
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let values = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    Ok((values, DMatrix::from_fn(a.nrows(), a.ncols(), |r, c| eig.eigenvectors[(r, order[c])])))
}

/// The eigenvalues of a general real matrix, in no particular order: faer's (Hessenberg
/// reduction, then the real Schur form): 2.3 times faster than nalgebra's at order 600
/// (BENCHMARKS.md, bench (f)).
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, EigenError> {
    let values = to_faer(a).eigenvalues().map_err(|_| EigenError::Dense)?;
    Ok(values.into_iter().map(|z| Complex::new(z.re, z.im)).collect())
}

/// Eigenpairs of `K x = lambda M x`, ascending, with `x^T M x = 1`.
#[derive(Clone, Debug)]
pub struct EigenPairs {
    /// lambda = omega^2, ascending.
    pub values: Vec<f64>,
    /// One column per eigenvalue, mass-normalised.
    pub vectors: DMatrix<f64>,
}

/// A symmetric pencil (A, B), B positive definite, reduced to standard form by the Cholesky
/// factor `B = L L^T`: `C = L^-1 A L^-T` (symmetrised against round-off), whose eigenvectors y
/// give the pencil's as `x = L^-T y`. faer's blocked Cholesky and triangular solves: 2 to 3
/// times faster than nalgebra's at orders 60 to 600 (BENCHMARKS.md, (j)).
pub struct CholeskyReduction {
    l: faer::Mat<f64>,
    /// `L^-1 A L^-T`.
    pub c: DMatrix<f64>,
}

impl CholeskyReduction {
    /// `None` when B is not positive definite.
    pub fn new(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<Self> {
        let l = to_faer(b).llt(faer::Side::Lower).ok()?.L().to_owned();
        let c = reduced(&l, a);
        Some(Self { l, c })
    }

    /// `x = L^-T y`, column by column.
    pub(crate) fn back_transform(&self, y: &DMatrix<f64>) -> DMatrix<f64> {
        let mut x = to_faer(y);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(self.l.transpose(), x.as_mut(), faer::Par::Seq);
        DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)])
    }
}

/// `C = L^-1 A L^-T` for a symmetric A and lower-triangular L: `X = L^-1 A`, then
/// `L^-1 X^T = L^-1 A L^-T`, symmetrised against round-off as `(C + C^T) / 2`.
fn reduced(l: &faer::Mat<f64>, a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut x = to_faer(a);
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l.as_ref(), x.as_mut(), faer::Par::Seq);
    let mut c = x.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l.as_ref(), c.as_mut(), faer::Par::Seq);
    let n = a.nrows();
    DMatrix::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]))
}

/// All eigenpairs of the dense symmetric-definite pencil (K, M).
///
/// Reduced with the Cholesky factor of K (M x = mu K x, lambda = 1 / mu), which keeps the lowest
/// eigenvalues accurate when K's norm is large (with chol(M) the lowest cantilever frequency loses about six digits).
pub(crate) fn dense_generalized_eigen(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Result<EigenPairs, EigenError> {
    let reduction = CholeskyReduction::new(m, k).ok_or(EigenError::StiffnessNotDefinite)?;
    let (mus, ys) = symmetric_eigen(&reduction.c)?;
    if mus.iter().any(|mu| !(*mu > 0.0)) {
        return Err(EigenError::MassNotDefinite);
    }
    // Largest mu is the lowest lambda.
    let n = k.nrows();
    let ys = DMatrix::from_fn(n, n, |r, c| ys[(r, n - 1 - c)]);
    let mut vectors = reduction.back_transform(&ys);
    let values = mus.iter().rev().map(|mu| 1.0 / mu).collect();
    for mut x in vectors.column_iter_mut() {
        let mass = (x.transpose() * m * &x)[(0, 0)];
        x /= mass.sqrt();
        normalise_sign(x.as_mut_slice());
    }
    Ok(EigenPairs { values, vectors })
}

/// All eigenpairs, ascending, of `A x = lambda M x` for symmetric A (possibly indefinite) and
/// positive definite M, reduced with chol(M) = L L^T: `(L^-1 A L^-T) y = lambda y`, `x = L^-T y`,
/// so that `x^T M x = 1`.
pub fn symmetric_pencil_eigen(a: &DMatrix<f64>, m: &DMatrix<f64>) -> Result<EigenPairs, EigenError> {
    let reduction = CholeskyReduction::new(a, m).ok_or(EigenError::MassNotDefinite)?;
    let (values, y) = symmetric_eigen(&reduction.c)?;
    Ok(EigenPairs { values, vectors: reduction.back_transform(&y) })
}

/// The smallest positive `lambda` with `K x = lambda B x`, K positive definite, B symmetric
/// (indefinite allowed): the load factor at which `K - lambda B` first becomes singular. `None`
/// when no positive one exists (B negative semi-definite: the loading never destabilises).
pub(crate) fn critical_load_factor(k: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<Option<f64>, EigenError> {
    // B x = mu K x with mu = 1 / lambda: the largest mu gives the smallest positive lambda.
    let c = CholeskyReduction::new(b, k).ok_or(EigenError::StiffnessNotDefinite)?.c;
    let mu = symmetric_eigen(&c)?.0.last().copied().unwrap_or(f64::NEG_INFINITY);
    let scale = c.abs().max();
    Ok((mu > 1e-13 * scale).then(|| 1.0 / mu))
}

/// Modified Gram-Schmidt (twice) in the M inner product on the columns of `x`, with `kx = K x`
/// and `mx = M x` updated alike. A column that collapses (its M-norm falls below 1e-10 of what
/// it was) is replaced by a pseudo-random vector.
fn m_orthonormalise(
    x: &mut DMatrix<f64>,
    kx: &mut DMatrix<f64>,
    mx: &mut DMatrix<f64>,
    m: &BandMatrix,
    k: &dyn Product,
    seed: &mut u64,
) {
    let (n, p) = x.shape();
    for j in 0..p {
        for attempt in 0..3 {
            let before = dot(x.column(j).as_slice(), mx.column(j).as_slice()).max(0.0).sqrt();
            for _ in 0..2 {
                for i in 0..j {
                    let r = dot(mx.column(i).as_slice(), x.column(j).as_slice());
                    for a in [&mut *x, &mut *kx, &mut *mx] {
                        // Columns i < j of one column-major matrix: split to borrow both.
                        let (head, tail) = a.as_mut_slice().split_at_mut(j * n);
                        let (ci, cj) = (&head[i * n..(i + 1) * n], &mut tail[..n]);
                        cj.iter_mut().zip(ci).for_each(|(y, x)| *y -= r * x);
                    }
                }
            }
            let norm = dot(x.column(j).as_slice(), mx.column(j).as_slice()).max(0.0).sqrt();
            if norm > 1e-10 * before && norm > 0.0 {
                x.column_mut(j).unscale_mut(norm);
                kx.column_mut(j).unscale_mut(norm);
                mx.column_mut(j).unscale_mut(norm);
                break;
            }
            // Collapsed: start the column afresh.
            for i in 0..n {
                x[(i, j)] = next_noise(seed);
            }
            kx.column_mut(j).fill(0.0);
            mx.column_mut(j).fill(0.0);
            k.mul_add(1.0, x.column(j).as_slice(), kx.column_mut(j).as_mut_slice());
            m.mul_add(1.0, x.column(j).as_slice(), mx.column_mut(j).as_mut_slice());
            debug_assert!(attempt < 2, "three collapses in a row");
        }
    }
}

/// A deterministic pseudo-random number in [-0.5, 0.5) (xorshift).
fn next_noise(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

/// Makes the largest-magnitude component positive, so mode shapes are reproducible.
fn normalise_sign(x: &mut [f64]) {
    let big = x.iter().fold(0.0_f64, |m, &v| if v.abs() > m.abs() { v } else { m });
    if big < 0.0 {
        x.iter_mut().for_each(|v| *v = -*v);
    }
}

/// The largest relative residual an eigenpair of [`lowest_eigenpairs`] may have, where the
/// pencil's round-off allows it (see [`EigenCheck`]).
pub const RESIDUAL_LIMIT: f64 = 1e-8;

/// Two Ritz values closer than this (relative) count as one cluster: the Sturm shift is placed in
/// a gap wider than this, never inside a cluster.
const STURM_GAP: f64 = 1e-3;

/// How the eigenpairs of [`lowest_eigenpairs`] were checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EigenCheck {
    /// The largest backward error of the pairs ([`backward_error`]).
    pub residual: f64,
    /// The Sturm shift sigma (1/s^2) and the number of eigenvalues below it, from the inertia of
    /// `K - sigma M`; it equals the number of pairs found below sigma, so none was skipped.
    pub sturm_shift: f64,
    pub below_shift: usize,
    /// The size of the subspace that gave them (the order itself for the dense solver).
    pub subspace: usize,
}

/// The lowest eigenpairs of a pencil and how they were checked.
#[derive(Clone, Debug)]
pub struct LowestModes {
    pub pairs: EigenPairs,
    pub check: EigenCheck,
}

/// The backward error of an eigenpair of (K, M) measured against the entries' sizes,
/// `|K x - lambda M x| / | |K| |x| + |lambda| |M| |x| |` (Euclidean norms, `|A|` entry by entry):
/// how large a relative change of the entries of K and M makes the pair exact. Round-off in x
/// alone gives a few eps at any mesh, where the plain `|r| / (|K x| + |lambda| |M x|)` grows with
/// the stiffness's condition (`eps |K| |x| / |K x|`, the element count to the fourth power).
/// `k` gives the products `K x`; `abs_k` and `abs_m` are `|K|` and `|M|` ([`BandMatrix::abs`]).
pub fn backward_error(
    k: &dyn Product,
    abs_k: &BandMatrix,
    m: &BandMatrix,
    abs_m: &BandMatrix,
    lambda: f64,
    x: &[f64],
) -> f64 {
    let n = x.len();
    let (mut r, mut scale) = (vec![0.0; n], vec![0.0; n]);
    k.mul_add(1.0, x, &mut r);
    m.mul_add(-lambda, x, &mut r);
    let x_abs: Vec<f64> = x.iter().map(|v| v.abs()).collect();
    abs_k.mul_add(1.0, &x_abs, &mut scale);
    abs_m.mul_add(lambda.abs(), &x_abs, &mut scale);
    (dot(&r, &r) / dot(&scale, &scale)).sqrt()
}

/// The `count` lowest eigenpairs of the band pencil (K, M), K and M positive definite, each
/// checked: its backward error ([`backward_error`]) is at most [`RESIDUAL_LIMIT`], and the Sturm
/// count of `K - sigma M` at a shift in a gap of the spectrum above them confirms that no
/// eigenvalue below it was skipped. A subspace that fails either check, or does not converge, is
/// doubled, twice; the dense solver takes orders up to twice the subspace. `k_product` gives the products `K x`
/// (the assembled band's, or more accurate ones); `k` is factored and counted.
pub fn lowest_eigenpairs(
    k: &BandMatrix,
    k_product: &dyn Product,
    m: &BandMatrix,
    count: usize,
) -> Result<LowestModes, EigenError> {
    let n = k.order();
    let count = count.min(n);
    let mut p = (2 * count).max(count + 8);
    let mut failure = None;
    for _ in 0..3 {
        let found = if 2 * p >= n { dense_lowest(k, m, n) } else { subspace_iteration(k, k_product, m, count, p) };
        let (pairs, ritz) = match found {
            Ok(found) => found,
            Err(e @ (EigenError::StiffnessNotDefinite | EigenError::MassNotDefinite)) => return Err(e),
            Err(e) => {
                failure = Some(e);
                p *= 2;
                continue;
            }
        };
        match check(k, k_product, m, &pairs, &ritz, count) {
            Ok(check) => {
                let pairs = EigenPairs {
                    values: pairs.values[..count].to_vec(),
                    vectors: pairs.vectors.columns(0, count).into_owned(),
                };
                return Ok(LowestModes { pairs, check: EigenCheck { subspace: ritz.len(), ..check } });
            }
            Err(e) => failure = Some(e),
        }
        if 2 * p >= n {
            break;
        }
        p *= 2;
    }
    Err(failure.expect("a failure ends the loop"))
}

/// All eigenpairs by the dense solver, with their values as the Ritz values.
fn dense_lowest(k: &BandMatrix, m: &BandMatrix, n: usize) -> Result<(EigenPairs, Vec<f64>), EigenError> {
    let all = dense_generalized_eigen(&k.to_dense(), &m.to_dense())?;
    debug_assert_eq!(all.values.len(), n);
    let ritz = all.values.clone();
    Ok((all, ritz))
}

/// The residual and Sturm checks of [`lowest_eigenpairs`] on the first `count` of `pairs`, with
/// `ritz` the Ritz values of the whole subspace (ascending; each at least its eigenvalue).
fn check(
    k: &BandMatrix,
    k_product: &dyn Product,
    m: &BandMatrix,
    pairs: &EigenPairs,
    ritz: &[f64],
    count: usize,
) -> Result<EigenCheck, EigenError> {
    let (abs_k, abs_m) = (k.abs(), m.abs());
    let residual = (0..count)
        .map(|j| backward_error(k_product, &abs_k, m, &abs_m, pairs.values[j], pairs.vectors.column(j).as_slice()))
        .fold(0.0, f64::max);
    if !(residual <= RESIDUAL_LIMIT) {
        return Err(EigenError::Residual { residual });
    }
    // The shift: in the first gap wider than STURM_GAP at or above the count-th value, a third of
    // the way up (the Ritz value above the gap may still be high), unless every Ritz value lies
    // below it: then above them all.
    let n = k.order();
    let gap = (count - 1..ritz.len().saturating_sub(1)).find(|&j| ritz[j + 1] > ritz[j] * (1.0 + STURM_GAP));
    let (sigma, expected) = match gap {
        Some(j) => (ritz[j] + (ritz[j + 1] - ritz[j]) / 3.0, j + 1),
        None if ritz.len() == n => (ritz[n - 1] * (1.0 + STURM_GAP), n),
        None => return Err(EigenError::NoGap { count, subspace: ritz.len() }),
    };
    let mut shifted = k.clone();
    shifted.axpy(-sigma, m);
    match shifted.negative_eigenvalues() {
        Some(below) if below == expected => {
            Ok(EigenCheck { residual, sturm_shift: sigma, below_shift: below, subspace: 0 })
        }
        below => Err(EigenError::Skipped { shift: sigma, expected, below }),
    }
}

/// Subspace iteration with Ritz projection (Bathe, *Finite Element Procedures*, sec. 11.6) on `p`
/// vectors, for the `count` lowest eigenpairs of (K, M). Cost is linear in the order: each
/// iteration is one band solve with K per vector and a small dense eigenproblem. Returns the `p`
/// Ritz pairs and values.
fn subspace_iteration(
    k: &BandMatrix,
    k_product: &dyn Product,
    m: &BandMatrix,
    count: usize,
    p: usize,
) -> Result<(EigenPairs, Vec<f64>), EigenError> {
    let n = k.order();
    if !k.is_positive_definite() {
        return Err(EigenError::StiffnessNotDefinite);
    }
    // K is positive definite: the block elimination on the structure's tree where it applies.
    let mut k_lu = TreeLu::new(k);
    k_lu.factor(k).map_err(|_| EigenError::StiffnessNotDefinite)?;

    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut x = starting_vectors(k, m, p, &mut seed);
    let (abs_k, abs_m) = (k.abs(), m.abs());
    let mut previous = vec![f64::INFINITY; count];
    let mut y = vec![0.0; n];
    let mut kx = DMatrix::<f64>::zeros(n, p);
    let mut mx = DMatrix::<f64>::zeros(n, p);
    let mut last_change = f64::INFINITY;
    for iteration in 0..SUBSPACE_ITERATIONS {
        // X̄ = K^-1 M X, then K X̄ and M X̄ by products: K X̄ from `k_product`, not as M X, which
        // holds the solve's round-off, eps |K| |X̄|, and would cost a fine mesh's bending
        // eigenvalues their digits.
        kx.fill(0.0);
        mx.fill(0.0);
        for j in 0..p {
            y.fill(0.0);
            m.mul_add(1.0, x.column(j).as_slice(), &mut y);
            k_lu.solve_in_place(&mut y);
            x.column_mut(j).copy_from_slice(&y);
            k_product.mul_add(1.0, &y, kx.column_mut(j).as_mut_slice());
            m.mul_add(1.0, &y, mx.column_mut(j).as_mut_slice());
        }
        // One K^-1 M sweep can make the columns nearly parallel (all turned towards the lowest
        // mode when the spectrum spans many decades): M-orthonormalise them, applying the same
        // column operations to K X̄ and M X̄.
        m_orthonormalise(&mut x, &mut kx, &mut mx, m, k_product, &mut seed);
        let kr = x.transpose() * &kx;
        let mr = x.transpose() * &mx;
        let kr = (&kr + kr.transpose()) * 0.5;
        let mr = (&mr + mr.transpose()) * 0.5;
        let ritz = dense_generalized_eigen(&kr, &mr)?;
        x = &x * &ritz.vectors;
        let change = (0..count).map(|i| (ritz.values[i] - previous[i]).abs() / ritz.values[i]).fold(0.0, f64::max);
        // Converged, or stalled at the round-off floor of an ill-conditioned pencil: the change,
        // already below 1e-9, no longer falls (while the iteration converges, however slowly, it
        // falls every time).
        // The eigenvalues settle before the vectors (their error is the square of the vectors'):
        // once they have, the iteration goes on until the wanted pairs' backward errors are
        // within RESIDUAL_LIMIT too, or to its last iteration (then `check` refuses them).
        let settled = change <= SUBSPACE_TOLERANCE || (iteration > 10 && change <= 1e-9 && change >= last_change);
        last_change = change;
        previous.copy_from_slice(&ritz.values[..count]);
        let last = iteration + 1 == SUBSPACE_ITERATIONS;
        let within = || {
            (0..count).all(|j| {
                backward_error(k_product, &abs_k, m, &abs_m, ritz.values[j], x.column(j).as_slice()) <= RESIDUAL_LIMIT
            })
        };
        if settled && (last || within()) {
            for mut col in x.column_iter_mut() {
                normalise_sign(col.as_mut_slice());
            }
            return Ok((EigenPairs { values: ritz.values.clone(), vectors: x }, ritz.values));
        }
    }
    Err(EigenError::NotConverged { iterations: SUBSPACE_ITERATIONS })
}

/// The subspace iteration's relative change of the wanted eigenvalues at convergence.
const SUBSPACE_TOLERANCE: f64 = 1e-12;
/// Its iterations at most.
const SUBSPACE_ITERATIONS: usize = 200;

/// `p` starting vectors: the mass diagonal, then unit vectors at the largest `m_ii / k_ii`, then
/// a deterministic pseudo-random fill (Bathe's choice plus noise against unlucky orthogonality).
fn starting_vectors(k: &BandMatrix, m: &BandMatrix, p: usize, seed: &mut u64) -> DMatrix<f64> {
    let n = k.order();
    let mut x = DMatrix::<f64>::zeros(n, p);
    let mut ratio: Vec<(usize, f64)> = (0..n).map(|i| (i, m.get(i, i) / k.get(i, i))).collect();
    ratio.sort_by(|a, b| b.1.total_cmp(&a.1));
    for j in 0..p {
        for i in 0..n {
            let noise = next_noise(seed);
            x[(i, j)] = match j {
                0 => m.get(i, i),
                _ => 1e-3 * noise * m.get(i, i),
            };
        }
        if j > 0 {
            x[(ratio[(j - 1) % n].0, j)] += 1.0;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pencil whose mass is singular (a DOF without inertia) has an infinite eigenvalue: both
    /// dense solvers refuse it rather than return it; a stiffness that is not definite is
    /// refused by the one that factors it.
    #[test]
    fn singular_pencils_are_refused() {
        let k = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![2.0, 3.0]));
        let m = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.0]));
        assert_eq!(dense_generalized_eigen(&k, &m).unwrap_err(), EigenError::MassNotDefinite);
        assert_eq!(symmetric_pencil_eigen(&k, &m).unwrap_err(), EigenError::MassNotDefinite);
        assert_eq!(dense_generalized_eigen(&m, &k).unwrap_err(), EigenError::StiffnessNotDefinite);
        let pairs = dense_generalized_eigen(&k, &DMatrix::identity(2, 2)).unwrap();
        assert!((pairs.values[0] - 2.0).abs() < 1e-14 && (pairs.values[1] - 3.0).abs() < 1e-14, "{:?}", pairs.values);
    }

    /// `K x = lambda B x` for diagonal pencils, whose factors are `k_i / b_i`: the smallest
    /// positive one; none without load, and none where B's only positive part is round-off of
    /// its size (1e-14 of it), while a small real one (1e-10 of it) counts.
    #[test]
    fn critical_load_factors_of_diagonal_pencils() {
        let diagonal = |d: &[f64]| DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(d));
        let lambda = critical_load_factor(&diagonal(&[2.0, 8.0, 3.0]), &diagonal(&[1.0, 1.0, -1.0])).unwrap().unwrap();
        assert!((lambda - 2.0).abs() < 1e-14, "{lambda}");
        assert_eq!(critical_load_factor(&diagonal(&[2.0, 8.0]), &diagonal(&[0.0, 0.0])).unwrap(), None);
        assert_eq!(critical_load_factor(&diagonal(&[1.0, 1.0]), &diagonal(&[-100.0, 1e-12])).unwrap(), None);
        let small = critical_load_factor(&diagonal(&[1.0, 1.0]), &diagonal(&[-100.0, 1e-8])).unwrap().unwrap();
        assert!((small / 1e8 - 1.0).abs() < 1e-12, "{small}");
    }

    /// faer's general eigenvalues: a quarter turn scaled by 2 has +-2i; a triangular matrix its
    /// diagonal.
    #[test]
    fn general_eigenvalues_of_known_matrices() {
        let turn = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 2.0, 0.0]);
        let mut z = eigenvalues(&turn).unwrap();
        z.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!(
            (z[0] - Complex::new(0.0, -2.0)).norm() < 1e-14 && (z[1] - Complex::new(0.0, 2.0)).norm() < 1e-14,
            "{z:?}"
        );
        let upper = DMatrix::from_row_slice(3, 3, &[3.0, 1.0, 4.0, 0.0, -1.0, 5.0, 0.0, 0.0, 2.0]);
        let mut re: Vec<f64> = eigenvalues(&upper).unwrap().iter().map(|z| z.re).collect();
        re.sort_by(f64::total_cmp);
        assert!((re[0] + 1.0).abs() < 1e-13 && (re[1] - 2.0).abs() < 1e-13 && (re[2] - 3.0).abs() < 1e-13, "{re:?}");
        let (values, vectors) = symmetric_eigen(&DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0])).unwrap();
        assert!((values[0] - 1.0).abs() < 1e-14 && (values[1] - 3.0).abs() < 1e-14, "ascending: {values:?}");
        assert!((vectors[(0, 1)].abs() - 0.5f64.sqrt()).abs() < 1e-14);
    }

    /// A reproducible non-symmetric band matrix with a weak diagonal, so pivoting is exercised.
    fn test_matrix(n: usize, kl: usize, ku: usize) -> BandMatrix {
        let mut a = BandMatrix::zeros(n, kl, ku);
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let v = (1.3 * i as f64 + 2.1 * j as f64 + 0.7).sin();
                a.set(i, j, if i == j { 0.1 * v } else { v });
            }
        }
        a
    }

    /// The product by diagonals is the dense product: unequal bands, a full one (a reduced
    /// model's), one with super-diagonals only.
    #[test]
    fn the_product_is_the_dense_product() {
        for &(n, kl, ku) in &[(1, 0, 0), (7, 2, 1), (7, 6, 6), (16, 0, 3), (17, 4, 2), (30, 5, 5)] {
            let a = test_matrix(n, kl, ku);
            let x: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).cos() - 0.2).collect();
            let mut y: Vec<f64> = (0..n).map(|i| i as f64).collect();
            a.mul_add(-1.5, &x, &mut y);
            let dense = a.to_dense() * nalgebra::DVector::from_column_slice(&x) * -1.5;
            for (i, yi) in y.iter().enumerate() {
                assert!(
                    (yi - i as f64 - dense[i]).abs() < 1e-12 * (1.0 + dense[i].abs()),
                    "n={n} kl={kl} ku={ku} row {i}"
                );
            }
        }
    }

    #[test]
    fn band_lu_solves_against_dense_residual() {
        for &(n, kl, ku) in &[(1, 0, 0), (7, 2, 1), (30, 5, 5), (12, 11, 11)] {
            let a = test_matrix(n, kl, ku);
            let x_true: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
            let mut b = vec![0.0; n];
            a.mul_add(1.0, &x_true, &mut b);
            let mut lu = BandLu::new(&a);
            lu.factor(&a).unwrap();
            lu.solve_in_place(&mut b);
            let err = b.iter().zip(&x_true).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(err < 1e-10, "n={n} kl={kl} ku={ku}: error {err}");
        }
    }

    /// Matrices of one model share their band, so a combination of them is one pass over
    /// their storage; a matrix of another band would mix its diagonals with theirs, and is
    /// refused instead.
    #[test]
    #[should_panic(expected = "band shapes differ")]
    fn a_combination_of_matrices_of_different_bands_is_refused() {
        let mut a = BandMatrix::zeros(4, 1, 1);
        a.axpy(2.0, &BandMatrix::zeros(4, 2, 2));
    }

    /// A regular matrix with zeros on its diagonal is solved only by exchanging rows: the
    /// tridiagonal one with zero diagonal and unit off-diagonals, of even order (its determinant
    /// is +-1), and the solution `x_i = i + 1` recovered exactly (every multiplier is 0 or 1).
    #[test]
    fn a_zero_diagonal_needs_and_gets_row_exchanges() {
        let n = 6;
        let mut a = BandMatrix::zeros(n, 1, 1);
        for i in 0..n - 1 {
            a.set(i, i + 1, 1.0);
            a.set(i + 1, i, 1.0);
        }
        let x: Vec<f64> = (0..n).map(|i| (i + 1) as f64).collect();
        let mut b = vec![0.0; n];
        a.mul_add(1.0, &x, &mut b);
        let mut lu = BandLu::new(&a);
        lu.factor(&a).expect("a regular matrix");
        lu.solve_in_place(&mut b);
        assert_eq!(b, x);
    }

    #[test]
    fn singular_matrix_is_reported() {
        let a = BandMatrix::zeros(4, 1, 1);
        let mut lu = BandLu::new(&a);
        assert_eq!(lu.factor(&a), Err(Singular { column: 0 }));
    }

    #[test]
    fn positive_definiteness() {
        let mut a = BandMatrix::zeros(5, 1, 1);
        for i in 0..5 {
            a.set(i, i, 2.0);
            if i + 1 < 5 {
                a.set(i, i + 1, -1.0);
                a.set(i + 1, i, -1.0);
            }
        }
        assert!(a.is_positive_definite());
        a.set(2, 2, -0.5);
        assert!(!a.is_positive_definite());
    }

    /// Positive definiteness decided as the eigenvalues (nalgebra's symmetric QR, another
    /// algorithm) decide it: symmetric band matrices of half-bandwidths 1 to 4, shifted so that
    /// their lowest eigenvalue is +0.05 or -0.05. Every diagonal entry stays above 0.05, so
    /// the answer rests on the elimination's updates, not on the sign of a diagonal entry.
    #[test]
    fn positive_definite_exactly_when_the_lowest_eigenvalue_is_positive() {
        let n = 9;
        for b in 1..=4 {
            let mut a = BandMatrix::zeros(n, b, b);
            for i in 0..n {
                for j in i..(i + b + 1).min(n) {
                    let v = (0.9 * i as f64 + 1.7 * j as f64 + 0.4).sin();
                    a.set(i, j, v);
                    a.set(j, i, v);
                }
            }
            let lowest = symmetric_eigen(&a.to_dense()).unwrap().0[0];
            for margin in [0.05, -0.05] {
                let mut shifted = a.clone();
                (0..n).for_each(|i| shifted.add(i, i, margin - lowest));
                assert!((0..n).all(|i| shifted.get(i, i) > 0.05), "half-bandwidth {b}: a diagonal entry decides");
                assert_eq!(
                    shifted.is_positive_definite(),
                    margin > 0.0,
                    "half-bandwidth {b}, lowest eigenvalue {margin}"
                );
            }
        }
        // Semi-definite is not definite: a free-free chain of unit springs, whose rigid motion
        // has the eigenvalue 0, gives the exact pivot 0 at its last node.
        let mut free = BandMatrix::zeros(4, 1, 1);
        for i in 0..3 {
            for (r, c, v) in [(i, i, 1.0), (i + 1, i + 1, 1.0), (i, i + 1, -1.0), (i + 1, i, -1.0)] {
                free.add(r, c, v);
            }
        }
        assert!(!free.is_positive_definite());
    }

    /// The largest `|a_ij - a_ji|` over the largest `|a_ij|`, with the pair's far entry outside
    /// the band (zero) and a wider band above than below.
    #[test]
    fn asymmetry_is_the_largest_mismatch_over_the_largest_entry() {
        let mut a = BandMatrix::zeros(4, 1, 2);
        for i in 0..4 {
            a.set(i, i, -4.0);
        }
        a.set(1, 2, 1.5);
        a.set(2, 1, 1.5);
        assert_eq!(a.asymmetry(), 0.0);
        a.set(2, 3, 0.5);
        a.set(3, 2, -0.5);
        assert_eq!(a.asymmetry(), 0.25);
        a.set(1, 3, 3.0); // (3, 1) lies outside the band
        assert_eq!(a.asymmetry(), 0.75);
        assert_eq!(BandMatrix::zeros(3, 1, 1).asymmetry(), 0.0);
    }

    /// The noise that starts and restarts subspace vectors is uniform on [-0.5, 0.5): every draw
    /// in range, the mean 0 and the variance 1/12 to within five times their standard errors
    /// over 100 000 draws (`sqrt(1/12 / N)` = 9.1e-4 and `sqrt((1/80 - 1/144) / N)` = 2.4e-4).
    #[test]
    fn the_noise_is_uniform_on_the_unit_interval_about_zero() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let draws: Vec<f64> = (0..100_000).map(|_| next_noise(&mut seed)).collect();
        assert!(draws.iter().all(|x| (-0.5..0.5).contains(x)));
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let variance = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / draws.len() as f64;
        assert!(mean.abs() < 5.0 * 9.1e-4, "mean {mean}");
        assert!((variance - 1.0 / 12.0).abs() < 5.0 * 2.4e-4, "variance {variance}");
    }

    /// Two parallel columns: the second collapses under Gram-Schmidt to round-off (not to exact
    /// zero: 1.1 is not a binary fraction) and starts afresh from noise. Every column comes out
    /// M-orthonormal, and `kx = K x`, `mx = M x` still hold (normalising the round-off instead
    /// would scale the updates' round-off in `kx` and `mx` up to their size). The columns are
    /// of size 1e-6, as `K^-1 M x` of a stiff structure is: the collapse test is relative to
    /// each column's own size, so the first column, which nothing collapses, is only normalised.
    #[test]
    fn a_collapsed_column_is_restarted_and_every_column_stays_consistent() {
        let n = 12;
        let (mut k, mut m) = (BandMatrix::zeros(n, 1, 1), BandMatrix::zeros(n, 0, 0));
        for i in 0..n {
            k.set(i, i, 2.0);
            m.set(i, i, 1.0 + 0.1 * i as f64);
            if i + 1 < n {
                k.set(i, i + 1, -1.0);
                k.set(i + 1, i, -1.0);
            }
        }
        let (kd, md) = (k.to_dense(), m.to_dense());
        let column = |i: usize| 1e-6 * (1.0 + (0.3 * i as f64).sin());
        let mut x = DMatrix::from_fn(n, 3, |i, j| [column(i), 1.1 * column(i), 1e-6 * (0.7 * i as f64).cos()][j]);
        let first = x.column(0) / (x.column(0).transpose() * &md * x.column(0))[(0, 0)].sqrt();
        let (mut kx, mut mx) = (&kd * &x, &md * &x);
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        m_orthonormalise(&mut x, &mut kx, &mut mx, &m, &k, &mut seed);
        assert_ne!(seed, 0x2545_f491_4f6c_dd1d_u64, "the collapsed column was not restarted");
        let gram = x.transpose() * &md * &x;
        assert!((gram - DMatrix::identity(3, 3)).abs().max() < 1e-12, "not M-orthonormal");
        assert!((&kd * &x - kx).abs().max() < 1e-12 && (&md * &x - mx).abs().max() < 1e-12);
        assert!((x.column(0) - first).abs().max() < 1e-14, "the first column was not kept");
    }

    /// The sign convention that makes mode shapes reproducible: the largest-magnitude component
    /// positive and, of two equally large, the first (nodes are numbered outwards, so the one
    /// nearer the hub). An antisymmetric mode of a symmetric structure has such a pair.
    #[test]
    fn the_first_of_the_largest_components_is_made_positive() {
        let mut x = [0.5, -1.0, 1.0, 0.25];
        normalise_sign(&mut x);
        assert_eq!(x, [-0.5, 1.0, -1.0, -0.25]);
        let mut y = [0.5, 1.0, -1.0];
        normalise_sign(&mut y);
        assert_eq!(y, [0.5, 1.0, -1.0]);
    }

    /// Subspace iteration where it converges slowly: `K = Q diag(d) Q^T`, `M = I`, with Q a
    /// Householder reflection (orthogonal to round-off), so the eigenvalues are `d`. Four modes
    /// wanted give a subspace of 12 vectors, and the fourth Ritz value converges by the factor
    /// `(d_4 / d_13)^2` an iteration (Bathe, sec. 11.6): 0.35 for `d_i = 1 + 0.1 i` and 0.73 for
    /// `d_i = 1 + 0.02 i`, some 25 and 90 iterations to the relative change 1e-12 at which the
    /// iteration stops. Measured: 3.1e-13 and 2.2e-12 of `d`, asserted within about three and
    /// two times that. Stopping at the stall test's 1e-9 leaves 1e-10 or more; so did the stall
    /// test itself before the twenty-first session, when it took a change falling by less than
    /// half an iteration for a stall and stopped the clustered spectrum at 1.9e-9.
    ///
    /// A stiff structure's spectrum, the cluster `1 + 0.02 i` and then modes up to 3e6 times
    /// higher, cannot reach 1e-12: K's round-off, the unit round-off times `|K| / d_1`, 3.3e-10,
    /// is the floor. The change reaches it after some 100 iterations and then no longer falls,
    /// and the stall test stops there: 1.8e-10 measured, asserted within 5e-10 (a floor of
    /// round-off, which another processor's vector kernels round otherwise). Without the stall
    /// test, or with it only in the first ten iterations, the iteration ends unconverged.
    #[test]
    fn subspace_iteration_converges_on_clustered_spectra() {
        let n = 40;
        let v = nalgebra::DVector::from_fn(n, |i, _| 1.0 + (0.37 * i as f64).sin());
        let q = DMatrix::identity(n, n) - &v * v.transpose() * (2.0 / v.norm_squared());
        let evenly = |step: f64| nalgebra::DVector::from_fn(n, |i, _| 1.0 + step * i as f64);
        let stiff = nalgebra::DVector::from_fn(n, |i, _| {
            if i < 20 {
                1.0 + 0.02 * i as f64
            } else {
                1.4 * (3e6 / 1.4_f64).powf((i - 19) as f64 / 20.0)
            }
        });
        let m = BandMatrix::from_dense(&DMatrix::identity(n, n));
        for (d, allowed) in [(evenly(0.1), 1e-12), (evenly(0.02), 5e-12), (stiff, 5e-10)] {
            let k = &q * DMatrix::from_diagonal(&d) * q.transpose();
            let k = BandMatrix::from_dense(&(0.5 * (&k + k.transpose())));
            let pairs = lowest_eigenpairs(&k, &k, &m, 4).unwrap().pairs;
            let worst = (0..4).map(|j| (pairs.values[j] - d[j]).abs() / d[j]).fold(0.0, f64::max);
            assert!(
                worst < allowed,
                "d_{} = {}: worst relative error {worst:e} in {:?}",
                n - 1,
                d[n - 1],
                pairs.values
            );
        }
    }

    /// A subspace too small to see past a cluster is doubled: 4 modes of a pencil whose 15
    /// lowest eigenvalues lie within 0.1 % of one another give the 12 Ritz values of the first
    /// subspace no gap for a Sturm shift; the doubled one (24) reaches past the cluster, and its
    /// eigenvalues are the pencil's.
    #[test]
    fn a_subspace_without_a_gap_above_its_modes_is_doubled() {
        let n = 80;
        let d: Vec<f64> = (0..n).map(|i| if i < 15 { 1.0 + 5e-5 * i as f64 } else { 2.0 + i as f64 }).collect();
        let k = BandMatrix::from_dense(&DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.clone())));
        let m = BandMatrix::from_dense(&DMatrix::identity(n, n));
        let modes = lowest_eigenpairs(&k, &k, &m, 4).unwrap();
        assert_eq!((modes.check.subspace, modes.check.below_shift), (24, 15), "{:?}", modes.check);
        for j in 0..4 {
            assert!((modes.pairs.values[j] - d[j]).abs() < 1e-12, "mode {j}: {} vs {}", modes.pairs.values[j], d[j]);
        }
    }

    /// A fixed-free chain of n unit springs with masses `mass(i)`: K and M.
    fn spring_chain(n: usize, mass: impl Fn(usize) -> f64) -> (BandMatrix, BandMatrix) {
        let mut k = BandMatrix::zeros(n, 1, 1);
        let mut m = BandMatrix::zeros(n, 1, 1);
        for i in 0..n {
            k.set(i, i, if i + 1 == n { 1.0 } else { 2.0 });
            m.set(i, i, mass(i));
            if i + 1 < n {
                k.set(i, i + 1, -1.0);
                k.set(i + 1, i, -1.0);
            }
        }
        (k, m)
    }

    /// The checks of `lowest_eigenpairs` on a spring-mass chain whose eigenpairs the dense solver
    /// gives: the true lowest pairs pass, with the Sturm count confirming them; pairs that leave
    /// out the lowest mode (as a subspace iteration that lost it would return) fail the Sturm
    /// count; and a pair whose vector is off by 1e-6 fails the residual.
    #[test]
    fn the_checks_refuse_a_skipped_mode_and_an_inexact_pair() {
        let n = 30;
        let (k, m) = spring_chain(n, |i| 1.0 + 0.01 * i as f64);
        let all = dense_generalized_eigen(&k.to_dense(), &m.to_dense()).unwrap();
        let first = |from: usize, count: usize| EigenPairs {
            values: all.values[from..from + count].to_vec(),
            vectors: all.vectors.columns(from, count).into_owned(),
        };
        let ritz: Vec<f64> = all.values[..12].to_vec();
        let passed = check(&k, &k, &m, &first(0, 3), &ritz, 3).unwrap();
        assert_eq!(passed.below_shift, 3);
        assert!(passed.residual < 1e-14 && passed.sturm_shift > all.values[2] && passed.sturm_shift < all.values[3]);
        // Modes 2 to 4 reported as the three lowest: their residuals are fine, the count is not.
        let skipped = all.values[1..13].to_vec();
        assert!(matches!(
            check(&k, &k, &m, &first(1, 3), &skipped, 3),
            Err(EigenError::Skipped { expected: 3, below: Some(4), .. })
        ));
        let mut inexact = first(0, 3);
        inexact.vectors[(n / 2, 0)] += 1e-6;
        assert!(matches!(check(&k, &k, &m, &inexact, &ritz, 3), Err(EigenError::Residual { .. })));
    }

    /// Fixed-free spring-mass chain: k_i = 1, m_i = 1; eigenvalues 4 sin^2((2j-1) pi / (2(2n+1))).
    #[test]
    fn subspace_iteration_matches_closed_form_chain() {
        let n = 60;
        let (k, m) = spring_chain(n, |_| 1.0);
        let pairs = lowest_eigenpairs(&k, &k, &m, 4).unwrap().pairs;
        for (j, &lam) in pairs.values.iter().enumerate() {
            let theta = (2 * j + 1) as f64 * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64);
            let exact = 4.0 * theta.sin().powi(2);
            assert!((lam - exact).abs() < 1e-10 * exact, "mode {j}: {lam} vs {exact}");
        }
        let dense = dense_generalized_eigen(&k.to_dense(), &m.to_dense()).unwrap();
        for j in 0..4 {
            assert!((dense.values[j] - pairs.values[j]).abs() < 1e-10 * dense.values[j]);
        }
        // Both solvers' vectors: K x = lambda M x, x^T M x = 1, the largest component positive.
        // The residual relative to lambda: at most 2.2e-7 measured for the subspace iteration
        // (it stops on the eigenvalues' change, 1e-12, and a vector's error is of the order of
        // its square root), 3.3e-13 for the dense solver.
        let (kd, md) = (k.to_dense(), m.to_dense());
        for (values, vectors, allowed) in
            [(&pairs.values, &pairs.vectors, 5e-7), (&dense.values, &dense.vectors, 1e-12)]
        {
            for (j, x) in vectors.column_iter().take(4).enumerate() {
                let residual = (&kd * x - &md * x * values[j]).norm() / values[j];
                assert!(residual < allowed, "mode {j}: relative residual {residual}");
                assert!(((x.transpose() * &md * x)[(0, 0)] - 1.0).abs() < 1e-12, "mode {j}");
                let largest = x.iter().fold(0.0_f64, |m, &v| if v.abs() > m.abs() { v } else { m });
                assert!(largest > 0.0, "mode {j}: sign");
            }
        }
    }
}
