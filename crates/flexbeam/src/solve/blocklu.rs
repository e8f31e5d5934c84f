//! The Newmark step for systems whose 3 x 3 node blocks couple as a tree, the shape of every
//! structure's matrices (an element couples a node only with its neighbours, and the structure
//! is a forest rooted at the hub, numbered so that every node's parent has a lower number).
//!
//! Each step solves `S(t) x = b + M q + c G w` (the displacement form of the step, see
//! [`crate::time::linear`]) with the Newmark matrix `S(t) = S_0 + sum_k y_k(t) S_k`. S(t) is
//! factored by block elimination from the leaves to the roots (from the highest node number
//! down), which produces no fill on a tree: with p the parent of node i,
//! `D'_i = D_i - sum_{children c} W_c A_ci`, `W_i = A_pi D'_i^-1` (each `D'_i` inverted in
//! closed form); a solve is the right-hand side with the forward substitution
//! `y_i = r_i - sum_c W_c y_c`, leaves first, and the back substitution
//! `x_i = D'_i^-1 (y_i - A_ip x_p)`, roots first. A chain is the tree whose node i has parent
//! i - 1.
//!
//! Where the hub motion is prescribed, the matrices of the coming steps are known before the
//! steps are taken: [`BlockNewmark::factor`] evaluates and factors S(t) for [`LANES`] motion
//! states at once, one state in each lane of the processor's vector registers, and each step
//! then solves with the lane of its state (a hub body's step, whose motion is an unknown of the
//! step, holds S(t) at an earlier state and has the sweep multiply out what changed since:
//! [`BlockNewmark::solve_changed`]). Fixed-size 3 x 3 algebra written out keeps each
//! node's work to a few dozen multiply-adds, which is what these small systems are limited by
//! (a general band LU spends most of its time on index arithmetic and pivot search).
//! Elimination without pivoting is safe for the Newmark matrix, whose symmetric part is
//! positive definite in every stable and mildly unstable regime; a nearly singular pivot block
//! is reported, and the caller falls back to the band LU with partial pivoting. [`BlockLu`] is
//! the same elimination for one matrix at a time (one lane): the nonlinear model's Newton
//! tangent.

use std::ops::{Add, Mul, Sub};

use multiversion::multiversion;
use multiversion::target::target_cfg_f;
use nalgebra::Vector3;

use crate::solve::linalg::BandMatrix;

/// How many motion states one factorisation pass handles: one per lane of a 256-bit vector.
pub const LANES: usize = 4;

/// A 3 x 3 block, row-major.
type Block = [f64; 9];

/// The most terms `S_k` the kernel takes (the motion has five scalars).
pub(crate) const MAX_TERMS: usize = 5;

/// One node row of a tree-structured block matrix: `[A_ip, A_ii, A_pi]` for node i with parent p
/// (the coupling blocks are zero at a root).
type BlockRow = [Block; 3];

/// One number per motion state of a batch. Arithmetic is lane by lane, which the compiler turns
/// into vector instructions.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Lanes<const W: usize = LANES>([f64; W]);

impl<const W: usize> Lanes<W> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; W])
    }

    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l], other.0[l])))
    }
}

impl<const W: usize> Add for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        self.zip(other, |a, b| a + b)
    }
}

impl<const W: usize> Sub for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        self.zip(other, |a, b| a - b)
    }
}

impl<const W: usize> Mul for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, other: Self) -> Self {
        self.zip(other, |a, b| a * b)
    }
}

/// `a b + c`, fused into one rounding where the processor has FMA (`FMA` is a constant of each
/// compiled clone; without the instruction `mul_add` would be a slow library call).
#[inline(always)]
fn fma<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

impl<const W: usize> Lanes<W> {
    /// `self b + c`, lane by lane.
    #[inline(always)]
    fn mul_add<const FMA: bool>(self, b: Self, c: Self) -> Self {
        Self(std::array::from_fn(|l| fma::<FMA>(self.0[l], b.0[l], c.0[l])))
    }
}

/// A 3 x 3 block per lane, row-major.
type LaneBlock<const W: usize = LANES> = [Lanes<W>; 9];

/// `out = a b`, lane by lane.
#[inline(always)]
fn lane_product<const FMA: bool, const W: usize>(a: &LaneBlock<W>, b: &LaneBlock<W>, out: &mut LaneBlock<W>) {
    for r in 0..3 {
        for c in 0..3 {
            out[3 * r + c] =
                a[3 * r + 2].mul_add::<FMA>(b[6 + c], a[3 * r + 1].mul_add::<FMA>(b[3 + c], a[3 * r] * b[c]));
        }
    }
}

/// A block is treated as singular when |det| falls below this times its largest entry cubed.
const BLOCK_PIVOT_TOLERANCE: f64 = 1e-12;

/// Every lane's inverse by its adjugate, `D^-1 = adj(D) / det D`, into `out`; false when a
/// lane's block is nearly singular.
#[inline(always)]
fn lane_inverse<const W: usize>(d: &LaneBlock<W>, out: &mut LaneBlock<W>) -> bool {
    // c(r0, r1, c0, c1) = d[r0][c0] d[r1][c1] - d[r0][c1] d[r1][c0]; swapping c0, c1 negates it.
    let c =
        |r0: usize, r1: usize, c0: usize, c1: usize| d[3 * r0 + c0] * d[3 * r1 + c1] - d[3 * r0 + c1] * d[3 * r1 + c0];
    // Transposed cofactors.
    let adj = [
        c(1, 2, 1, 2),
        c(0, 2, 2, 1),
        c(0, 1, 1, 2),
        c(1, 2, 2, 0),
        c(0, 2, 0, 2),
        c(0, 1, 2, 0),
        c(1, 2, 0, 1),
        c(0, 2, 1, 0),
        c(0, 1, 0, 1),
    ];
    let det = d[0] * adj[0] + d[1] * adj[3] + d[2] * adj[6];
    let largest = d.iter().fold(Lanes::splat(0.0), |m, x| m.zip(*x, |m, x| m.max(x.abs())));
    let regular = (0..W).all(|l| det.0[l].abs() > BLOCK_PIVOT_TOLERANCE * largest.0[l].powi(3) && det.0[l].is_finite());
    let scale = Lanes::splat(1.0).zip(det, |one, det| one / det);
    for (out, adj) in out.iter_mut().zip(&adj) {
        *out = *adj * scale;
    }
    regular
}

/// The parent of every node block, or `None` if the matrices' union pattern is not a tree
/// numbered parents first (a block coupled with more than one lower-numbered block). The order
/// counts whole nodes: an order that is not a multiple of 3 (a reduced model of 1, 2, 4 or 5
/// coordinates) is padded with uncoupled coordinates.
fn tree_of(matrices: &[&BandMatrix]) -> Option<Vec<Option<usize>>> {
    let n = matrices.first()?.order();
    if n == 0 || matrices.iter().any(|a| a.order() != n) {
        return None;
    }
    let mut parents = vec![None; n.div_ceil(3)];
    for a in matrices {
        let (kl, ku) = a.bandwidths();
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let (bi, bj) = (i / 3, j / 3);
                if bi == bj || a.get(i, j) == 0.0 {
                    continue;
                }
                let (child, parent) = if bi > bj { (bi, bj) } else { (bj, bi) };
                match parents[child] {
                    None => parents[child] = Some(parent),
                    Some(p) if p == parent => {}
                    Some(_) => return None,
                }
            }
        }
    }
    Some(parents)
}

/// The node rows of `a` on the tree `parents`, padded as [`tree_of`] says with diagonal
/// entries `padding`.
fn block_rows(a: &BandMatrix, parents: &[Option<usize>], padding: f64) -> Vec<BlockRow> {
    let mut rows = vec![[[0.0; 9]; 3]; parents.len()];
    fill_rows(a, parents, padding, &mut rows);
    rows
}

/// The node rows of `a` into `rows`; entries outside the tree's blocks are not read.
fn fill_rows(a: &BandMatrix, parents: &[Option<usize>], padding: f64, rows: &mut [BlockRow]) {
    let n = a.order();
    let entry = |i: usize, j: usize| match (i < n && j < n, i == j) {
        (true, _) => a.get(i, j),
        (false, true) => padding,
        (false, false) => 0.0,
    };
    let block = |bi: usize, bj: usize| -> Block { std::array::from_fn(|k| entry(3 * bi + k / 3, 3 * bj + k % 3)) };
    for (i, row) in rows.iter_mut().enumerate() {
        *row = match parents[i] {
            Some(p) => [block(i, p), block(i, i), block(p, i)],
            None => [[0.0; 9], block(i, i), [0.0; 9]],
        };
    }
}

#[inline(always)]
fn node(x: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2])
}

#[inline(always)]
fn set_node(x: &mut [f64], i: usize, value: Vector3<f64>) {
    x[3 * i..3 * i + 3].copy_from_slice(value.as_slice());
}

/// `a x`, written out: generic products compile to slower code for these small operands. (Sums
/// as trees: chains of fused multiply-adds would make the substitutions wait on their latency.)
#[inline(always)]
fn mul(a: &Block, x: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        a[0] * x.x + a[1] * x.y + a[2] * x.z,
        a[3] * x.x + a[4] * x.y + a[5] * x.z,
        a[6] * x.x + a[7] * x.y + a[8] * x.z,
    )
}

/// `a x` in one lane of `a`.
#[inline(always)]
fn lane_mul<const W: usize>(a: &LaneBlock<W>, lane: usize, x: &Vector3<f64>) -> Vector3<f64> {
    let a = |e: usize| a[e].0[lane];
    Vector3::new(
        a(0) * x.x + a(1) * x.y + a(2) * x.z,
        a(3) * x.x + a(4) * x.y + a(5) * x.z,
        a(6) * x.x + a(7) * x.y + a(8) * x.z,
    )
}

/// A pivot block of the Newmark matrix was nearly singular; the factorisation is unusable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NearlySingularBlock;

/// Node i's share of the factors of S(t), for the batch's states lane by lane.
#[derive(Clone, Copy, Debug)]
struct NodeFactors<const W: usize = LANES> {
    /// `W_i = A_pi D'_i^-1` (zero at a root).
    multiplier: LaneBlock<W>,
    /// `D'_i^-1`.
    inverse: LaneBlock<W>,
    /// `A_ip`, the block of S(t) coupling node i with its parent.
    upper: LaneBlock<W>,
}

impl<const W: usize> NodeFactors<W> {
    const ZERO: Self =
        Self { multiplier: [Lanes([0.0; W]); 9], inverse: [Lanes([0.0; W]); 9], upper: [Lanes([0.0; W]); 9] };
}

/// Products a solve adds to its right-hand side beside `M q + C w`: `sum_k d_k S_k z + e G u`,
/// the terms of S(t) (and G) at a state other than the one factored (a hub body's step, whose
/// motion is an unknown of the step, holds S(t) at an earlier state and corrects for the change).
#[derive(Clone, Copy, Debug)]
pub struct Changed<'a> {
    /// `d_k`, one per term `S_k` in the kernel's order.
    pub terms: &'a [f64],
    pub z: &'a [f64],
    pub gyroscopic: f64,
    pub u: &'a [f64],
}

/// The Newmark step's linear algebra for a tree-structured block system.
#[derive(Clone, Debug)]
pub struct BlockNewmark {
    /// The parent of each node (lower-numbered), `None` at a root.
    parents: Vec<Option<usize>>,
    mass: Vec<BlockRow>,
    gyroscopic: Vec<BlockRow>,
    /// The structural damping C_d, when there is one.
    damping: Option<Vec<BlockRow>>,
    /// With damping: `C_d + c G` for each lane's state (one row set per lane, contiguous), formed
    /// when a batch is factored so that the sweep multiplies w once, as without damping.
    velocity: [Vec<BlockRow>; LANES],
    /// `S_0` and the `S_k`.
    effective: Vec<BlockRow>,
    effective_terms: Vec<Vec<BlockRow>>,
    /// The motion scalars `y_k` of the batch factored last, one lane per state.
    y: Vec<Lanes>,
    /// The damping coefficient c (`C = c G`) of each lane's state.
    c: [f64; LANES],
    /// The factors node by node, lane l for the batch's state l (interleaved: the factorisation
    /// stores whole vectors, each step reads its lane).
    factors: Vec<NodeFactors>,
    /// The children's updates `sum_c W_c A_ci` of each node during the factorisation.
    updates: Vec<LaneBlock>,
    /// q, w, rhs and a change's z and u padded to whole nodes, when the order is not a multiple
    /// of 3.
    padded: Option<[Vec<f64>; 5]>,
}

impl BlockNewmark {
    /// The kernel for `M`, `G`, the damping `C_d` (if any), `S_0` and the `S_k`, or `None` if
    /// their 3 x 3 node blocks do not couple as a tree numbered parents first or there are more
    /// than five `S_k`.
    pub fn new(
        mass: &BandMatrix,
        gyroscopic: &BandMatrix,
        damping: Option<&BandMatrix>,
        effective: &BandMatrix,
        effective_terms: &[&BandMatrix],
    ) -> Option<Self> {
        if effective_terms.len() > MAX_TERMS {
            return None;
        }
        let all: Vec<&BandMatrix> =
            [mass, gyroscopic, effective].into_iter().chain(damping).chain(effective_terms.iter().copied()).collect();
        let parents = tree_of(&all)?;
        let (order, nodes) = (mass.order(), parents.len());
        Some(Self {
            mass: block_rows(mass, &parents, 1.0),
            gyroscopic: block_rows(gyroscopic, &parents, 0.0),
            damping: damping.map(|c| block_rows(c, &parents, 0.0)),
            velocity: std::array::from_fn(|_| if damping.is_some() { vec![[[0.0; 9]; 3]; nodes] } else { vec![] }),
            effective: block_rows(effective, &parents, 1.0),
            effective_terms: effective_terms.iter().map(|k| block_rows(k, &parents, 0.0)).collect(),
            y: vec![Lanes::splat(0.0); effective_terms.len()],
            c: [0.0; LANES],
            factors: vec![NodeFactors::ZERO; nodes],
            updates: vec![[Lanes::splat(0.0); 9]; nodes],
            padded: (!order.is_multiple_of(3)).then(|| std::array::from_fn(|_| vec![0.0; 3 * nodes])),
            parents,
        })
    }

    /// Evaluates and factors S(t) for [`LANES`] motion states at once: lane l for the state
    /// with scalars `y[k][l]` and damping coefficient `c[l]`. On error no lane is usable.
    pub fn factor(&mut self, y: &[[f64; LANES]], c: [f64; LANES]) -> Result<(), NearlySingularBlock> {
        for (slot, lanes) in self.y.iter_mut().zip(y) {
            *slot = Lanes(*lanes);
        }
        self.c = c;
        if let Some(damping) = &self.damping {
            for (rows, c) in self.velocity.iter_mut().zip(c) {
                for ((v, d), g) in rows.iter_mut().zip(damping).zip(&self.gyroscopic) {
                    *v = std::array::from_fn(|b| std::array::from_fn(|e| d[b][e] + c * g[b][e]));
                }
            }
        }
        factor_lanes(self)
    }

    /// `rhs <- S(t)^-1 (rhs + M q + (C_d + c G) w)` for the state factored in `lane`.
    pub fn solve(&mut self, lane: usize, q: &[f64], w: &[f64], rhs: &mut [f64]) {
        self.solve_with(lane, q, w, None, rhs)
    }

    /// [`solve`](Self::solve) with `changed`'s products in the right-hand side too.
    pub fn solve_changed(&mut self, lane: usize, q: &[f64], w: &[f64], changed: &Changed, rhs: &mut [f64]) {
        self.solve_with(lane, q, w, Some(changed), rhs)
    }

    fn solve_with(&mut self, lane: usize, q: &[f64], w: &[f64], changed: Option<&Changed>, rhs: &mut [f64]) {
        let Some([mut qp, mut wp, mut rp, mut zp, mut up]) = self.padded.take() else {
            return sweep(self, lane, q, w, changed, rhs);
        };
        let n = q.len();
        qp[..n].copy_from_slice(q);
        wp[..n].copy_from_slice(w);
        rp[..n].copy_from_slice(rhs);
        let changed = changed.map(|c| {
            zp[..n].copy_from_slice(c.z);
            up[..n].copy_from_slice(c.u);
            Changed { z: &zp[..], u: &up[..], ..*c }
        });
        sweep(self, lane, &qp, &wp, changed.as_ref(), &mut rp);
        rhs.copy_from_slice(&rp[..n]);
        self.padded = Some([qp, wp, rp, zp, up]);
    }
}

/// [`BlockNewmark::factor`]: node by node, S(t) in every lane, then the block elimination.
/// Compiled also for AVX2 with FMA and chosen at run time where the processor has them (the
/// lanes then fill one vector register).
#[multiversion(targets("x86_64+avx2+fma"))]
fn factor_lanes(kernel: &mut BlockNewmark) -> Result<(), NearlySingularBlock> {
    let BlockNewmark { parents, effective, effective_terms, y, factors, updates, .. } = kernel;
    let (s0, terms, factors) = (&effective[..], &effective_terms[..], &mut factors[..]);
    const FMA: bool = target_cfg_f!(target_feature = "fma");
    // The number of terms as a constant, so that the sums over them unroll.
    match y.len() {
        0 => factor_nodes::<0, FMA, LANES>(parents, s0, terms, y, factors, updates),
        1 => factor_nodes::<1, FMA, LANES>(parents, s0, terms, y, factors, updates),
        2 => factor_nodes::<2, FMA, LANES>(parents, s0, terms, y, factors, updates),
        3 => factor_nodes::<3, FMA, LANES>(parents, s0, terms, y, factors, updates),
        4 => factor_nodes::<4, FMA, LANES>(parents, s0, terms, y, factors, updates),
        _ => factor_nodes::<MAX_TERMS, FMA, LANES>(parents, s0, terms, y, factors, updates),
    }
}

/// [`factor_lanes`] for `N` terms `S_k`, leaves first. The lane blocks are updated in place,
/// entry by entry: moving them as values compiles to memory copies.
#[inline(always)]
#[allow(clippy::needless_range_loop, clippy::manual_memcpy)]
fn factor_nodes<const N: usize, const FMA: bool, const W: usize>(
    parents: &[Option<usize>],
    s0: &[BlockRow],
    terms: &[Vec<BlockRow>],
    y: &[Lanes<W>],
    factors: &mut [NodeFactors<W>],
    updates: &mut [LaneBlock<W>],
) -> Result<(), NearlySingularBlock> {
    let nodes = s0.len();
    let terms: [&[BlockRow]; N] = std::array::from_fn(|k| &terms[k][..nodes]);
    let y: [Lanes<W>; N] = std::array::from_fn(|k| y[k]);
    let zero = [Lanes::splat(0.0); 9];
    updates.iter_mut().for_each(|u| *u = zero);
    // Node i's row of S(t) ([A_ip, A_ii, A_pi]), W_i, D'_i^-1 and W_i A_ip.
    let (mut s, mut w, mut inverse, mut update) = ([zero; 3], zero, zero, zero);
    for i in (0..nodes).rev() {
        // S(t) = S_0 + sum_k y_k S_k, entry by entry (accumulating in memory is store-bound).
        for b in 0..3 {
            for e in 0..9 {
                let mut sum = Lanes::splat(s0[i][b][e]);
                for k in 0..N {
                    sum = y[k].mul_add::<FMA>(Lanes::splat(terms[k][i][b][e]), sum);
                }
                s[b][e] = sum;
            }
        }
        // D'_i = D_i - sum_c W_c A_ci.
        for e in 0..9 {
            s[1][e] = s[1][e] - updates[i][e];
        }
        if !lane_inverse(&s[1], &mut inverse) {
            return Err(NearlySingularBlock);
        }
        let f = &mut factors[i];
        match parents[i] {
            Some(p) => {
                // W_i = A_pi D'_i^-1, and the parent's update W_i A_ip.
                lane_product::<FMA, W>(&s[2], &inverse, &mut w);
                lane_product::<FMA, W>(&w, &s[0], &mut update);
                for e in 0..9 {
                    updates[p][e] = updates[p][e] + update[e];
                    f.multiplier[e] = w[e];
                }
            }
            None => f.multiplier = zero,
        }
        for e in 0..9 {
            f.inverse[e] = inverse[e];
            f.upper[e] = s[0][e];
        }
    }
    Ok(())
}

/// [`BlockNewmark::solve`]: the right-hand side `rhs + M q + (C_d + c G) w` (and a change's
/// products) node by node with the forward substitution, then the back substitution. Compiled
/// also for AVX2 with FMA, as [`factor_lanes`].
#[multiversion(targets("x86_64+avx2+fma"))]
fn sweep(kernel: &BlockNewmark, lane: usize, q: &[f64], w: &[f64], changed: Option<&Changed>, rhs: &mut [f64]) {
    let Some(changed) = changed else {
        let rows = Rows::<0, false>::of(kernel, lane, q, w, &[], None);
        return substitute(&kernel.parents, &kernel.factors, lane, rhs, &rows);
    };
    // The terms that changed, without allocating; the sum over them unrolled.
    let mut terms = [(0.0, &kernel.effective[..]); MAX_TERMS];
    let mut count = 0;
    for (d, t) in changed.terms.iter().zip(&kernel.effective_terms).filter(|(d, _)| **d != 0.0) {
        terms[count] = (*d, &t[..]);
        count += 1;
    }
    let (parents, factors, changed) = (&kernel.parents, &kernel.factors, Some(changed));
    match count {
        0 => substitute(parents, factors, lane, rhs, &Rows::<0, true>::of(kernel, lane, q, w, &terms, changed)),
        1 => substitute(parents, factors, lane, rhs, &Rows::<1, true>::of(kernel, lane, q, w, &terms, changed)),
        2 => substitute(parents, factors, lane, rhs, &Rows::<2, true>::of(kernel, lane, q, w, &terms, changed)),
        3 => substitute(parents, factors, lane, rhs, &Rows::<3, true>::of(kernel, lane, q, w, &terms, changed)),
        4 => substitute(parents, factors, lane, rhs, &Rows::<4, true>::of(kernel, lane, q, w, &terms, changed)),
        _ => substitute(parents, factors, lane, rhs, &Rows::<MAX_TERMS, true>::of(kernel, lane, q, w, &terms, changed)),
    }
}

/// What the substitutions add to each node's rows as they go: `[A_ip, A_ii]` times x_p, x_i into
/// row i ([`own`](Self::own)) and `A_pi x_i` into row p ([`to_parent`](Self::to_parent)).
trait NodeRows {
    fn own(&self, i: usize, p: Option<usize>) -> Vector3<f64>;
    fn to_parent(&self, i: usize) -> Vector3<f64>;
}

/// Nothing: a plain solve.
struct NoRows;

impl NodeRows for NoRows {
    #[inline(always)]
    fn own(&self, _: usize, _: Option<usize>) -> Vector3<f64> {
        Vector3::zeros()
    }

    #[inline(always)]
    fn to_parent(&self, _: usize) -> Vector3<f64> {
        Vector3::zeros()
    }
}

/// The Newmark step's right-hand side `M q + c V w`, `V = G` (or `C_d + c G` with c = 1 where
/// there is damping), and with `CHANGED` a change's `sum_k d_k S_k z + e G u` over its `N`
/// terms.
struct Rows<'a, const N: usize, const CHANGED: bool> {
    mass: &'a [BlockRow],
    velocity: &'a [BlockRow],
    c: f64,
    damped: bool,
    gyroscopic: &'a [BlockRow],
    terms: [(f64, &'a [BlockRow]); N],
    q: &'a [f64],
    w: &'a [f64],
    z: &'a [f64],
    u: &'a [f64],
    e: f64,
}

impl<'a, const N: usize, const CHANGED: bool> Rows<'a, N, CHANGED> {
    #[inline(always)]
    fn of(
        kernel: &'a BlockNewmark,
        lane: usize,
        q: &'a [f64],
        w: &'a [f64],
        terms: &[(f64, &'a [BlockRow])],
        changed: Option<&Changed<'a>>,
    ) -> Self {
        let (velocity, c) = match &kernel.damping {
            Some(_) => (&kernel.velocity[lane][..], 1.0),
            None => (&kernel.gyroscopic[..], kernel.c[lane]),
        };
        Rows {
            mass: &kernel.mass,
            velocity,
            c,
            damped: kernel.damping.is_some(),
            gyroscopic: &kernel.gyroscopic,
            terms: std::array::from_fn(|k| terms[k]),
            q,
            w,
            z: changed.map_or(&[], |c| c.z),
            u: changed.map_or(&[], |c| c.u),
            e: changed.map_or(0.0, |c| c.gyroscopic),
        }
    }

    /// Block b of node i's row (0: A_ip, 1: A_ii, 2: A_pi) times node x of the vectors.
    #[inline(always)]
    fn product(&self, i: usize, b: usize, x: usize) -> Vector3<f64> {
        let (mass, velocity) = (&self.mass[i][b], &self.velocity[i][b]);
        if !CHANGED {
            return mul(mass, &node(self.q, x)) + mul(velocity, &node(self.w, x)) * self.c;
        }
        let zx = node(self.z, x);
        let mut r = mul(mass, &node(self.q, x));
        for (d, t) in &self.terms {
            r += mul(&t[i][b], &zx) * *d;
        }
        if self.damped {
            r + mul(velocity, &node(self.w, x)) + mul(&self.gyroscopic[i][b], &node(self.u, x)) * self.e
        } else {
            // V = G: one product of G with c w + e u.
            r + mul(velocity, &(node(self.w, x) * self.c + node(self.u, x) * self.e))
        }
    }
}

impl<const N: usize, const CHANGED: bool> NodeRows for Rows<'_, N, CHANGED> {
    #[inline(always)]
    fn own(&self, i: usize, p: Option<usize>) -> Vector3<f64> {
        let r = self.product(i, 1, i);
        match p {
            Some(p) => r + self.product(i, 0, p),
            None => r,
        }
    }

    #[inline(always)]
    fn to_parent(&self, i: usize) -> Vector3<f64> {
        self.product(i, 2, i)
    }
}

/// The forward substitution, leaves first, `y_i = r_i + own(i) - sum_c (W_c y_c - to_parent(c))`,
/// and the back substitution, roots first, `x_i = D'_i^-1 (y_i - A_ip x_p)`, with the factors in
/// `lane`.
#[inline(always)]
fn substitute<const W: usize>(
    parents: &[Option<usize>],
    factors: &[NodeFactors<W>],
    lane: usize,
    rhs: &mut [f64],
    rows: &impl NodeRows,
) {
    // What node i + 1 pushes into row i when i is its parent, carried in registers (a chain's
    // every step); pushes into other rows go through memory.
    let mut carried = Vector3::zeros();
    for (i, f) in factors.iter().enumerate().rev() {
        let y = node(rhs, i) + rows.own(i, parents[i]) + carried;
        set_node(rhs, i, y);
        carried = Vector3::zeros();
        if let Some(p) = parents[i] {
            let pushed = rows.to_parent(i) - lane_mul(&f.multiplier, lane, &y);
            if p + 1 == i {
                carried = pushed;
            } else {
                set_node(rhs, p, node(rhs, p) + pushed);
            }
        }
    }
    // x of node i - 1, carried for the same reason.
    let mut previous = Vector3::zeros();
    for (i, f) in factors.iter().enumerate() {
        let mut y = node(rhs, i);
        match parents[i] {
            Some(p) if p + 1 == i => y -= lane_mul(&f.upper, lane, &previous),
            Some(p) => y -= lane_mul(&f.upper, lane, &node(rhs, p)),
            None => {}
        }
        previous = lane_mul(&f.inverse, lane, &y);
        set_node(rhs, i, previous);
    }
}

/// One tree-structured block matrix (3 x 3 node blocks, a whole number of nodes) at a time, by
/// the same block elimination: the nonlinear model's Newton tangent, refactored every iteration.
#[derive(Clone, Debug)]
pub struct BlockLu {
    parents: Vec<Option<usize>>,
    rows: Vec<BlockRow>,
    factors: Vec<NodeFactors<1>>,
    updates: Vec<LaneBlock<1>>,
}

impl BlockLu {
    /// For matrices of `a`'s order and pattern, or `None` when the order is not a multiple of 3
    /// or the node blocks of `a` do not couple as a tree numbered parents first.
    pub fn new(a: &BandMatrix) -> Option<Self> {
        if !a.order().is_multiple_of(3) {
            return None;
        }
        let parents = tree_of(&[a])?;
        let rows = block_rows(a, &parents, 0.0);
        Some(Self {
            factors: vec![NodeFactors::ZERO; rows.len()],
            updates: vec![[Lanes::splat(0.0); 9]; rows.len()],
            rows,
            parents,
        })
    }

    /// Factors `a`, whose entries lie in the pattern of the matrix given to [`BlockLu::new`].
    pub fn factor(&mut self, a: &BandMatrix) -> Result<(), NearlySingularBlock> {
        fill_rows(a, &self.parents, 0.0, &mut self.rows);
        factor_one(self)
    }

    /// `b <- A^-1 b`.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        solve_one(&self.parents, &self.factors, b);
    }
}

/// [`BlockLu::factor`]'s elimination, compiled as [`factor_lanes`].
#[multiversion(targets("x86_64+avx2+fma"))]
fn factor_one(lu: &mut BlockLu) -> Result<(), NearlySingularBlock> {
    const FMA: bool = target_cfg_f!(target_feature = "fma");
    factor_nodes::<0, FMA, 1>(&lu.parents, &lu.rows, &[], &[], &mut lu.factors, &mut lu.updates)
}

/// [`BlockLu::solve_in_place`]'s substitutions, compiled as [`factor_lanes`].
#[multiversion(targets("x86_64+avx2+fma"))]
fn solve_one(parents: &[Option<usize>], factors: &[NodeFactors<1>], b: &mut [f64]) {
    substitute(parents, factors, 0, b, &NoRows);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::linalg::BandLu;

    /// A test matrix of order n whose node blocks couple as `parents` says (a chain, node i on
    /// node i - 1, when `None`), diagonally dominant when `shift` is large.
    fn tree_matrix(n: usize, parents: Option<&[Option<usize>]>, seed: f64, shift: f64) -> BandMatrix {
        let parent = |b: usize| match parents {
            Some(p) => p[b],
            None => b.checked_sub(1),
        };
        let coupled = |bi: usize, bj: usize| bi == bj || parent(bi) == Some(bj) || parent(bj) == Some(bi);
        let w = (0..n)
            .map(|i| (0..n).filter(|&j| coupled(i / 3, j / 3)).map(|j| i.abs_diff(j)).max().unwrap_or(0))
            .max()
            .unwrap_or(0);
        let mut a = BandMatrix::zeros(n, w, w);
        for i in 0..n {
            for j in 0..n {
                if coupled(i / 3, j / 3) {
                    let v = (seed * i as f64 + 1.3 * j as f64).sin();
                    a.set(i, j, if i == j { shift + v } else { v });
                }
            }
        }
        a
    }

    fn matrix(n: usize, seed: f64, shift: f64) -> BandMatrix {
        tree_matrix(n, None, seed, shift)
    }

    /// A tree with a branch point, a joint with two children and a second root.
    const TREE: [Option<usize>; 8] = [None, Some(0), Some(1), Some(1), Some(3), Some(0), None, Some(6)];

    /// Every lane's solve against forming `S` and `b + M q + (C_d + c G) w` in band storage and
    /// solving by the band LU with pivoting, for a batch of distinct motion states, each solved
    /// twice, without and with a damping matrix, and with every number of terms `S_k` the kernel
    /// takes (each has its own compiled elimination).
    #[test]
    fn agrees_with_the_band_lu() {
        for n in 1..=15 {
            agrees_with_the_band_lu_at(n, None);
        }
        agrees_with_the_band_lu_at(24, Some(&TREE));
    }

    fn agrees_with_the_band_lu_at(n: usize, parents: Option<&[Option<usize>]>) {
        let m = |seed, shift| tree_matrix(n, parents, seed, shift);
        let (m, g, s0, d) = (m(0.3, 4.0), m(0.9, 0.0), m(0.7, 6.0), m(0.45, 1.0));
        let terms = [(1.1, 0.5), (0.2, 0.1), (0.55, 0.3), (1.7, -0.2), (0.35, 0.05)]
            .map(|(seed, shift)| tree_matrix(n, parents, seed, shift));
        assert_eq!(terms.len(), MAX_TERMS);
        for count in 0..=MAX_TERMS {
            let terms: Vec<&BandMatrix> = terms[..count].iter().collect();
            for damping in [None, Some(&d)] {
                agrees_with_damping(n, &m, &g, damping, &s0, &terms);
            }
        }
    }

    fn agrees_with_damping(
        n: usize,
        m: &BandMatrix,
        g: &BandMatrix,
        damping: Option<&BandMatrix>,
        s0: &BandMatrix,
        terms: &[&BandMatrix],
    ) {
        let mut kernel = BlockNewmark::new(m, g, damping, s0, terms).expect("a tree");
        let q: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let w: Vec<f64> = (0..n).map(|i| (2.0 * i as f64).sin()).collect();
        let b: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
        let states = [
            ([0.5, -0.25, 0.3, 0.1, -0.4], 0.8),
            ([1.5, 0.75, -0.2, 0.6, 0.2], -0.4),
            ([0.0, 0.1, 0.0, -0.1, 0.5], 0.0),
            ([-0.3, 0.2, 0.4, 0.0, 0.1], 1.2),
        ];
        let y: Vec<[f64; LANES]> = (0..terms.len()).map(|k| std::array::from_fn(|l| states[l].0[k])).collect();
        kernel.factor(&y, std::array::from_fn(|l| states[l].1)).unwrap();
        for _ in 0..2 {
            for (lane, (y, c)) in states.iter().enumerate() {
                let mut s = s0.clone();
                for (y, term) in y.iter().zip(terms) {
                    s.axpy(*y, term);
                }
                let mut expected = b.clone();
                m.mul_add(1.0, &q, &mut expected);
                g.mul_add(*c, &w, &mut expected);
                if let Some(d) = damping {
                    d.mul_add(1.0, &w, &mut expected);
                }
                let mut lu = BandLu::new(&s);
                lu.factor(&s).unwrap();
                lu.solve_in_place(&mut expected);

                let mut got = b.clone();
                kernel.solve(lane, &q, &w, &mut got);
                for (p, e) in got.iter().zip(&expected) {
                    assert!(
                        (p - e).abs() < 1e-12 * e.abs().max(1.0),
                        "n {n}, {} terms, lane {lane}: {p} vs {e}",
                        terms.len()
                    );
                }
            }
        }
    }

    /// The elimination is compiled with and without fused multiply-adds and the processor picks
    /// one at run time, so the suite would otherwise check only one of them: both are run here
    /// on the same batch and give the factors of the chosen one to round-off (the products are
    /// rounded once or twice).
    #[test]
    fn the_elimination_with_and_without_fused_multiply_adds_agree() {
        let m = |seed, shift| tree_matrix(24, Some(&TREE), seed, shift);
        let (mass, g, s0, s1, s2) = (m(0.3, 4.0), m(0.9, 0.0), m(0.7, 6.0), m(1.1, 0.5), m(0.2, 0.1));
        let mut kernel = BlockNewmark::new(&mass, &g, None, &s0, &[&s1, &s2]).expect("a tree");
        kernel.factor(&[[0.5, 1.5, 0.0, -0.3], [-0.25, 0.75, 0.1, 0.2]], [0.0; LANES]).unwrap();
        let chosen = kernel.factors.clone();
        for fma in [false, true] {
            let BlockNewmark { parents, effective, effective_terms, y, factors, updates, .. } = &mut kernel;
            factors.iter_mut().for_each(|f| *f = NodeFactors::ZERO);
            let eliminate = if fma { factor_nodes::<2, true, LANES> } else { factor_nodes::<2, false, LANES> };
            eliminate(parents, effective, effective_terms, y, factors, updates).unwrap();
            for (i, (got, expected)) in factors.iter().zip(&chosen).enumerate() {
                for (got, expected) in [
                    (got.multiplier, expected.multiplier),
                    (got.inverse, expected.inverse),
                    (got.upper, expected.upper),
                ] {
                    for (g, e) in got.iter().flat_map(|x| x.0).zip(expected.iter().flat_map(|x| x.0)) {
                        assert!((g - e).abs() < 1e-12 * e.abs().max(1.0), "fma {fma}, node {i}: {g} vs {e}");
                    }
                }
            }
        }
    }

    /// One matrix at a time (the nonlinear model's tangent), refactored with new entries.
    #[test]
    fn block_lu_agrees_with_the_band_lu() {
        for (nodes, parents) in [1, 2, 3, 4, 5, 8].into_iter().map(|k| (k, if k == 8 { Some(&TREE[..]) } else { None }))
        {
            let n = 3 * nodes;
            let mut lu = BlockLu::new(&tree_matrix(n, parents, 0.3, 4.0)).expect("a tree");
            for (seed, shift) in [(0.3, 4.0), (0.8, 2.5)] {
                let a = tree_matrix(n, parents, seed, shift);
                lu.factor(&a).unwrap();
                let b: Vec<f64> = (0..n).map(|i| (0.5 * i as f64).cos()).collect();
                let mut expected = b.clone();
                let mut band = BandLu::new(&a);
                band.factor(&a).unwrap();
                band.solve_in_place(&mut expected);
                let mut got = b;
                lu.solve_in_place(&mut got);
                for (p, e) in got.iter().zip(&expected) {
                    assert!((p - e).abs() < 1e-12 * e.abs().max(1.0), "{nodes} nodes: {p} vs {e}");
                }
            }
        }
        assert!(BlockLu::new(&matrix(4, 0.3, 4.0)).is_none(), "not a whole number of nodes");
        let zero = BandMatrix::zeros(6, 5, 5);
        assert_eq!(BlockLu::new(&zero).unwrap().factor(&zero), Err(NearlySingularBlock));
    }

    #[test]
    fn closed_form_inverse_in_every_lane() {
        let d = [4.0, 1.0, -2.0, 0.5, 3.0, 1.0, -1.0, 2.0, 5.0];
        let lanes: LaneBlock = std::array::from_fn(|e| Lanes(std::array::from_fn(|l| d[e] * (1.0 + l as f64))));
        let mut inverse = [Lanes::splat(0.0); 9];
        assert!(lane_inverse(&lanes, &mut inverse));
        for l in 0..LANES {
            let dl: Block = lanes.map(|x| x.0[l]);
            let il: Block = inverse.map(|x| x.0[l]);
            for r in 0..3 {
                for c in 0..3 {
                    let product: f64 = (0..3).map(|k| il[3 * r + k] * dl[3 * k + c]).sum();
                    assert!((product - if r == c { 1.0 } else { 0.0 }).abs() < 1e-14, "lane {l}");
                }
            }
        }
        // One singular lane spoils the batch.
        let mut spoilt = lanes;
        for (e, value) in [1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0].into_iter().enumerate() {
            spoilt[e].0[2] = value;
        }
        assert!(!lane_inverse(&spoilt, &mut inverse));
    }

    /// The pivot test is relative, `|det D| > 1e-12 max|D_ij|^3`, so scaling a block changes
    /// nothing: a well-conditioned block is accepted at any scale and one with the relative
    /// determinant 1e-10 / 6^3 = 4.6e-13 (`det = -eps` for the block below) is refused at any
    /// scale (a structure's mass and stiffness blocks lie many powers of ten apart).
    #[test]
    fn the_pivot_test_does_not_depend_on_the_scale() {
        let regular = [4.0, 1.0, -2.0, 0.5, 3.0, 1.0, -1.0, 2.0, 5.0];
        let eps = 1e-10;
        let nearly_singular = [1.0, 2.0, 3.0, 2.0, 4.0, 6.0 + eps, 0.0, 1.0, 1.0];
        let mut inverse = [Lanes::<1>::splat(0.0); 9];
        for scale in [1e-6, 1e-3, 1.0, 1e3, 1e9] {
            let lanes = |d: Block| -> LaneBlock<1> { d.map(|x| Lanes([scale * x])) };
            assert!(lane_inverse(&lanes(regular), &mut inverse), "a regular block refused at scale {scale}");
            assert!(
                !lane_inverse(&lanes(nearly_singular), &mut inverse),
                "a nearly singular block accepted at scale {scale}"
            );
        }
    }

    #[test]
    fn refuses_what_is_not_a_tree_and_singular_blocks() {
        let mut a = BandMatrix::zeros(9, 6, 6);
        for i in 0..9 {
            a.set(i, i, 1.0);
        }
        a.set(3, 0, 1.0); // node 1 on node 0
        assert_eq!(tree_of(&[&a]), Some(vec![None, Some(0), None]));
        a.set(6, 0, 1.0); // node 2 on node 0: a second child
        assert_eq!(tree_of(&[&a]), Some(vec![None, Some(0), Some(0)]));
        a.set(6, 3, 1.0); // node 2 also on node 1: a cycle, which elimination would fill
        assert!(tree_of(&[&a]).is_none());
        // A coupling given by its entry above the diagonal alone (a pattern that is not
        // symmetric) is found as well.
        let mut upper = BandMatrix::zeros(9, 3, 3);
        for i in 0..9 {
            upper.set(i, i, 1.0);
        }
        upper.set(0, 3, 1.0);
        assert_eq!(tree_of(&[&upper]), Some(vec![None, Some(0), None]));
        // Matrices of different orders, or of none, have no common tree.
        assert!(tree_of(&[&BandMatrix::zeros(9, 1, 1), &BandMatrix::zeros(6, 1, 1)]).is_none());
        assert!(tree_of(&[&BandMatrix::zeros(0, 0, 0)]).is_none());
        let zero = BandMatrix::zeros(6, 5, 5);
        let mut kernel = BlockNewmark::new(&zero, &zero, None, &zero, &[]).unwrap();
        assert_eq!(kernel.factor(&[], [0.0; LANES]), Err(NearlySingularBlock));
    }
}
