//! Sparse LU of the Newton matrix with its pivot order fixed once per integration.
//!
//! Why not faer's sparse LU alone: the Newton matrix `I − c J` keeps one sparsity pattern for
//! a whole run and is factorised tens of thousands of times (64191 times in the default 20 s
//! job). faer's numeric LU redoes its partial pivoting and the column-by-column symbolic
//! reach every time. Measured on the MWM Newton matrix (152 states, 1333 entries, h = 1e-4 s)
//! in a throwaway micro-benchmark, one faer numeric LU took 60–64 µs (simplicial or
//! automatic; supernodal 84 µs) and one solve 3.7 µs. That was a quarter of the whole run in
//! a `perf` profile, with triangular solves and row permutations another 11 %.
//!
//! This module does what KLU's refactorisation does, with a simpler pivot rule:
//! - **Order.** AMD on the pattern of `A + Aᵀ` (faer's `amd::order`), applied symmetrically.
//! - **Pivots.** The diagonal of the permuted matrix. As `c → 0` the Newton matrix tends to
//!   the identity, so its diagonal is the natural pivot.
//! - **Symbolic factorisation, once.** The exact structural fill of the unsymmetric pattern
//!   under diagonal pivots, by eliminating the pattern as booleans (bitset rows, O(n³/64)):
//!   valid for any values. On the MWM Newton matrix (1261 entries) L + U hold 494 + 709
//!   entries off the diagonal, against 814 + 814 with the fill of the symmetrised pattern
//!   (elimination tree of A + Aᵀ) used before.
//! - **Numeric factorisation.** A left-looking sweep over that fixed pattern: no search, no
//!   reach, no allocation.
//! - **Pivot check.** Each pivot must be at least [`PIVOT_TOL`] times the largest entry below
//!   it in its column of `D⁻¹ A D`, D the states' nominal magnitudes (threshold partial
//!   pivoting's acceptance test, made in the states' own units: the similarity leaves the
//!   pivots unchanged). Where it fails, the adapter [`StaticPivotLu`] factorises that matrix
//!   with faer's partial-pivoting LU instead: a weak diagonal pivot is never used.
//!
//! Measured (with the symmetrised fill): 1924 entries in L + U, about 20 µs per numeric LU
//! in the profile. The default
//! 20 s job took 12.68 and 12.64 s against 18.21 and 17.90 s with faer's LU, run alternately,
//! with the same steps. No factorisation fell back in the default job, the speed test, the
//! 10→95 % test, the SAE 50 at 30 °C run or the 1–16-cylinder scaling study.

use diffsol::{Context, FaerContext, FaerSparseLU, FaerSparseMat, FaerVec, Matrix, MatrixCommon, Vector};
// diffsol's linear-solver trait for matrices lives in diffsol-la (pinned to diffsol's version).
use diffsol_la::{LaError, LinearOp, LinearSolver};
use faer::dyn_stack::{MemBuffer, MemStack};
use std::cell::{Cell, RefCell};

/// Smallest accepted |pivot| relative to the largest |entry| below it in its column (KLU's
/// default partial-pivoting tolerance, 1e-3).
pub const PIVOT_TOL: f64 = 1e-3;

thread_local! {
    /// Factorisations on this thread that failed the pivot check and went to faer's LU.
    static FALLBACKS: Cell<usize> = const { Cell::new(0) };
    /// State scales for the solvers built on this thread (see [`ScaleGuard`]).
    static SCALES: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Sets the state scales that [`StaticPivotLu`]s built on this thread use for their pivot
/// check, until dropped, and counts their fallbacks meanwhile. diffsol builds its linear
/// solver through `Default`, so the scales cannot be passed as an argument. Without a guard
/// (or with scales of the wrong length) the check is made on the unscaled matrix: still safe,
/// but with the MWM's mixed units it refuses nearly every factorisation (11062 of 11065 on
/// 3 s of the default transient).
pub struct ScaleGuard {
    fallbacks_at_set: usize,
}

impl ScaleGuard {
    /// Use `scale` (each state's typical magnitude) for the solvers built while the guard lives.
    pub fn set(scale: &[f64]) -> Self {
        SCALES.with(|s| *s.borrow_mut() = scale.to_vec());
        Self { fallbacks_at_set: FALLBACKS.with(|c| c.get()) }
    }

    /// Factorisations on this thread that failed the static pivot check and were done by
    /// faer's partial-pivoting LU instead, since [`Self::set`] (runs are single-threaded).
    pub fn fallbacks(&self) -> usize {
        FALLBACKS.with(|c| c.get()) - self.fallbacks_at_set
    }
}

impl Drop for ScaleGuard {
    fn drop(&mut self) {
        SCALES.with(|s| s.borrow_mut().clear());
    }
}

/// A pivot that failed the check: its column in the permuted order, its value and the
/// largest entry below it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PivotFailure {
    /// Column in the permuted (AMD) order.
    pub column: usize,
    /// The diagonal pivot found.
    pub pivot: f64,
    /// Largest |entry| below it, in scaled units (`D⁻¹ A D`).
    pub column_max: f64,
}

/// Static-pivot sparse LU of a fixed-pattern `n × n` matrix given in compressed columns.
#[derive(Debug, Clone)]
pub struct StaticLu {
    n: usize,
    /// `perm[new] = old`.
    perm: Vec<usize>,
    /// Scale of each permuted state (`scale[perm[new]]`): the pivot check is made on
    /// `D⁻¹ A D`, which has the same pivots as `A` but entries free of the states' units.
    scale: Vec<f64>,
    /// Its reciprocal (set-up work, so the factorisation only multiplies).
    inv_scale: Vec<f64>,
    /// For each permuted column, the range in `a_src`/`a_row` of the matrix entries it holds.
    a_ptr: Vec<usize>,
    /// Index of the entry in the matrix's value array.
    a_src: Vec<usize>,
    /// Its permuted row.
    a_row: Vec<usize>,
    /// Strict lower factor by columns (rows ascending), unit diagonal implied.
    l_ptr: Vec<usize>,
    l_idx: Vec<usize>,
    l_val: Vec<f64>,
    /// Strict upper factor by columns (rows ascending).
    u_ptr: Vec<usize>,
    u_idx: Vec<usize>,
    u_val: Vec<f64>,
    /// Reciprocal pivots.
    inv_diag: Vec<f64>,
    work: Vec<f64>,
    /// Number of entries of the pattern (length of the value array `factor` reads).
    n_vals: usize,
}

impl StaticLu {
    /// Symbolic set-up for the pattern `col_ptr`/`row_idx` (compressed columns; rows within a
    /// column in any order, no duplicates). The diagonal need not be in the pattern. `scale`
    /// holds each state's typical magnitude (the layout's nominals), for the pivot check.
    pub fn new(n: usize, col_ptr: &[usize], row_idx: &[usize], scale: &[f64]) -> Self {
        assert_eq!(scale.len(), n, "one scale per state");
        // The unchecked indexing of `factor` and `solve_in_place` relies on these.
        assert!(col_ptr.len() == n + 1 && col_ptr[n] == row_idx.len(), "column pointers of an n × n pattern");
        assert!(row_idx.iter().all(|&r| r < n), "row indices below n");
        let perm = amd_order(n, col_ptr, row_idx);
        let scale: Vec<f64> = perm.iter().map(|&old| scale[old].abs().max(f64::MIN_POSITIVE)).collect();
        let inv_scale = scale.iter().map(|v| 1.0 / v).collect();
        let mut inv = vec![0; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        // Entries of A by permuted column.
        let mut a_ptr = vec![0; n + 1];
        for new in 0..n {
            a_ptr[new + 1] = a_ptr[new] + (col_ptr[perm[new] + 1] - col_ptr[perm[new]]);
        }
        let mut a_src = Vec::with_capacity(row_idx.len());
        let mut a_row = Vec::with_capacity(row_idx.len());
        for &old in &perm {
            for e in col_ptr[old]..col_ptr[old + 1] {
                a_src.push(e);
                a_row.push(inv[row_idx[e]]);
            }
        }
        // Exact structural fill of LU with diagonal pivots: eliminate the permuted pattern as
        // booleans (rows as bitsets), row i taking row k's entries right of k wherever
        // (i, k) is set. No numerical cancellation is assumed, so the fill holds for any values.
        let words = n.div_ceil(64);
        let mut pat = vec![0u64; n * words];
        let set = |pat: &mut [u64], i: usize, j: usize| pat[i * words + j / 64] |= 1 << (j % 64);
        let get = |pat: &[u64], i: usize, j: usize| pat[i * words + j / 64] >> (j % 64) & 1 == 1;
        for j in 0..n {
            for &i in &a_row[a_ptr[j]..a_ptr[j + 1]] {
                set(&mut pat, i, j);
            }
        }
        for k in 0..n {
            for i in k + 1..n {
                if get(&pat, i, k) {
                    // Row k's entries right of the diagonal (those left of it are L's, and
                    // row k's words before k/64 hold only columns < k).
                    for w in k / 64..words {
                        let mut bits = pat[k * words + w];
                        if w == k / 64 {
                            bits &= u64::MAX.checked_shl(k as u32 % 64 + 1).unwrap_or(0);
                        }
                        pat[i * words + w] |= bits;
                    }
                }
            }
        }
        // L by columns (rows ascending) and U by columns (rows ascending).
        let mut l_ptr = vec![0; n + 1];
        let mut l_idx = Vec::new();
        let mut u_ptr = vec![0; n + 1];
        let mut u_idx = Vec::new();
        for j in 0..n {
            l_idx.extend((j + 1..n).filter(|&i| get(&pat, i, j)));
            l_ptr[j + 1] = l_idx.len();
            u_idx.extend((0..j).filter(|&k| get(&pat, k, j)));
            u_ptr[j + 1] = u_idx.len();
        }
        let (nl, nu) = (l_idx.len(), u_idx.len());
        Self {
            n,
            perm,
            scale,
            inv_scale,
            a_ptr,
            a_src,
            a_row,
            l_ptr,
            l_idx,
            l_val: vec![0.0; nl],
            u_ptr,
            u_idx,
            u_val: vec![0.0; nu],
            inv_diag: vec![0.0; n],
            work: vec![0.0; n],
            n_vals: row_idx.len(),
        }
    }

    /// Entries of `L` plus `U` including the diagonal (the fill of the fixed pattern).
    pub fn factor_nnz(&self) -> usize {
        self.l_idx.len() + self.u_idx.len() + self.n
    }

    /// Numeric factorisation of the matrix with values `vals` (in the order of the pattern
    /// given to [`Self::new`]). Fails, leaving the factors unusable, at the first pivot below
    /// [`PIVOT_TOL`] times the largest entry under it (or zero, or not finite).
    pub fn factor(&mut self, vals: &[f64]) -> Result<(), PivotFailure> {
        let n = self.n;
        assert!(vals.len() >= self.n_vals, "fewer values than the pattern has entries");
        let x = &mut self.work[..n];
        // SAFETY (every `get_unchecked` below): row indices in `a_row`, `l_idx` and `u_idx` are
        // below n and value indices in `a_src` are below the pattern's length, all by
        // construction in `new` (which checks the pattern); x has length n and `vals` was checked
        // above to cover the pattern.
        for j in 0..n {
            for e in self.a_ptr[j]..self.a_ptr[j + 1] {
                unsafe { *x.get_unchecked_mut(*self.a_row.get_unchecked(e)) = *vals.get_unchecked(self.a_src[e]) };
            }
            for p in self.u_ptr[j]..self.u_ptr[j + 1] {
                let k = self.u_idx[p];
                let ukj = unsafe { *x.get_unchecked(k) };
                unsafe { *x.get_unchecked_mut(k) = 0.0 };
                self.u_val[p] = ukj;
                if ukj != 0.0 {
                    let (lo, hi) = (self.l_ptr[k], self.l_ptr[k + 1]);
                    for (&i, &l) in self.l_idx[lo..hi].iter().zip(&self.l_val[lo..hi]) {
                        unsafe { *x.get_unchecked_mut(i) -= l * ukj };
                    }
                }
            }
            let d = x[j];
            x[j] = 0.0;
            let lj = &self.l_idx[self.l_ptr[j]..self.l_ptr[j + 1]];
            let column_max = lj.iter().fold(0.0_f64, |m, &i| m.max(x[i].abs() * self.inv_scale[i])) * self.scale[j];
            if !(d.is_finite() && d != 0.0 && d.abs() >= PIVOT_TOL * column_max) {
                for &i in lj {
                    x[i] = 0.0;
                }
                return Err(PivotFailure { column: j, pivot: d, column_max });
            }
            let inv = 1.0 / d;
            self.inv_diag[j] = inv;
            let (lo, hi) = (self.l_ptr[j], self.l_ptr[j + 1]);
            for (&i, l) in self.l_idx[lo..hi].iter().zip(&mut self.l_val[lo..hi]) {
                let xi = unsafe { x.get_unchecked_mut(i) };
                *l = *xi * inv;
                *xi = 0.0;
            }
        }
        Ok(())
    }

    /// Solve `A x = b` in place (after a successful [`Self::factor`]).
    pub fn solve_in_place(&self, b: &mut [f64], work: &mut [f64]) {
        let n = self.n;
        let y = &mut work[..n];
        for (yn, &old) in y.iter_mut().zip(&self.perm) {
            *yn = b[old];
        }
        for j in 0..n {
            let yj = y[j];
            if yj != 0.0 {
                let (lo, hi) = (self.l_ptr[j], self.l_ptr[j + 1]);
                for (&i, &l) in self.l_idx[lo..hi].iter().zip(&self.l_val[lo..hi]) {
                    // SAFETY: every row index of L and U is below n (built from the permuted
                    // pattern in `new`, checked there), and y has length n.
                    unsafe { *y.get_unchecked_mut(i) -= l * yj };
                }
            }
        }
        for j in (0..n).rev() {
            let zj = y[j] * self.inv_diag[j];
            y[j] = zj;
            if zj != 0.0 {
                let (lo, hi) = (self.u_ptr[j], self.u_ptr[j + 1]);
                for (&k, &u) in self.u_idx[lo..hi].iter().zip(&self.u_val[lo..hi]) {
                    // SAFETY: as above.
                    unsafe { *y.get_unchecked_mut(k) -= u * zj };
                }
            }
        }
        for (&yn, &old) in y.iter().zip(&self.perm) {
            b[old] = yn;
        }
    }

    /// Solve `Aᵀ x = b` in place (after a successful [`Self::factor`]).
    pub fn solve_transpose_in_place(&self, b: &mut [f64], work: &mut [f64]) {
        let y = work;
        for (new, &old) in self.perm.iter().enumerate() {
            y[new] = b[old];
        }
        // Uᵀ w = y: row j of Uᵀ is column j of U.
        for j in 0..self.n {
            let s: f64 = (self.u_ptr[j]..self.u_ptr[j + 1]).map(|p| self.u_val[p] * y[self.u_idx[p]]).sum();
            y[j] = (y[j] - s) * self.inv_diag[j];
        }
        // Lᵀ z = w.
        for j in (0..self.n).rev() {
            let s: f64 = (self.l_ptr[j]..self.l_ptr[j + 1]).map(|q| self.l_val[q] * y[self.l_idx[q]]).sum();
            y[j] -= s;
        }
        for (new, &old) in self.perm.iter().enumerate() {
            b[old] = y[new];
        }
    }
}

/// AMD ordering of the pattern of `A + Aᵀ` (faer); `perm[new] = old`.
fn amd_order(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Vec<usize> {
    use faer::sparse::SymbolicSparseColMatRef;
    use faer::sparse::linalg::amd;
    let a = SymbolicSparseColMatRef::new_unsorted_checked(n, n, col_ptr, None, row_idx);
    let mut perm = vec![0usize; n];
    let mut perm_inv = vec![0usize; n];
    let mut buf = MemBuffer::new(amd::order_maybe_unsorted_scratch::<usize>(n, row_idx.len()));
    match amd::order_maybe_unsorted(&mut perm, &mut perm_inv, a, amd::Control::default(), MemStack::new(&mut buf)) {
        Ok(_) => perm,
        // Only on index overflow, impossible at these sizes; the natural order still works.
        Err(_) => (0..n).collect(),
    }
}

/// diffsol linear solver: [`StaticLu`], with faer's partial-pivoting sparse LU for any
/// Newton matrix whose diagonal pivots fail the check.
#[derive(Default)]
pub struct StaticPivotLu {
    inner: Option<Inner>,
}

struct Inner {
    a: FaerSparseMat<f64>,
    lu: StaticLu,
    fallback: FaerSparseLU<f64>,
    /// The last factorisation is the fallback's.
    on_fallback: bool,
    work: RefCell<Vec<f64>>,
}

impl LinearSolver<FaerSparseMat<f64>> for StaticPivotLu {
    fn set_linearisation<C: LinearOp<T = f64, V = FaerVec<f64>, M = FaerSparseMat<f64>, C = FaerContext>>(
        &mut self,
        op: &C,
    ) {
        let s = self.inner.as_mut().expect("set_sparsity before set_linearisation");
        op.matrix_inplace(&mut s.a);
        let vals = s.a.inner()[0].val();
        s.on_fallback = s.lu.factor(vals).is_err();
        if s.on_fallback {
            FALLBACKS.with(|c| c.set(c.get() + 1));
            s.fallback.set_linearisation(op);
        }
    }

    fn set_sparsity<C: LinearOp<T = f64, V = FaerVec<f64>, M = FaerSparseMat<f64>, C = FaerContext>>(
        &mut self,
        op: &C,
    ) {
        assert_eq!(op.context().nbatch(), 1, "StaticPivotLu factorises one matrix, not a batch");
        let (nr, nc) = (op.nrows(), op.ncols());
        let a = FaerSparseMat::new_from_sparsity(nr, nc, op.sparsity(), *op.context());
        let sym = a.inner()[0].symbolic();
        let scale = SCALES.with(|s| s.borrow().clone());
        let scale = if scale.len() == nc { scale } else { vec![1.0; nc] };
        let lu = StaticLu::new(nc, sym.col_ptr(), sym.row_idx(), &scale);
        let mut fallback = FaerSparseLU::default();
        fallback.set_sparsity(op);
        self.inner = Some(Inner { a, lu, fallback, on_fallback: false, work: RefCell::new(vec![0.0; nc]) });
    }

    fn solve_in_place(&self, x: &mut FaerVec<f64>) -> Result<(), LaError> {
        self.solve(x, false)
    }

    fn solve_transpose_in_place(&self, x: &mut FaerVec<f64>) -> Result<(), LaError> {
        self.solve(x, true)
    }
}

impl StaticPivotLu {
    fn solve(&self, x: &mut FaerVec<f64>, transpose: bool) -> Result<(), LaError> {
        let s = self.inner.as_ref().expect("set_sparsity before solve");
        if s.on_fallback {
            return if transpose { s.fallback.solve_transpose_in_place(x) } else { s.fallback.solve_in_place(x) };
        }
        let mut work = s.work.borrow_mut();
        let b = x.inner_mut().col_as_slice_mut(0);
        if transpose {
            s.lu.solve_transpose_in_place(b, &mut work);
        } else {
            s.lu.solve_in_place(b, &mut work);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random sparse `n × n` matrix in compressed columns with a dominant diagonal scaled
    /// by `diag`, plus a few dense rows and columns (like the manifold and crank rows).
    fn random(n: usize, seed: u64, diag: f64) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for (j, col) in cols.iter_mut().enumerate() {
            col.push((j, diag * (1.0 + rng.random_range(0.0..1.0))));
            for i in 0..n {
                let dense = i % 17 == 3 || j % 19 == 5;
                if i != j && (dense || rng.random_range(0.0..1.0) < 0.04) {
                    col.push((i, rng.random_range(-1.0..1.0)));
                }
            }
        }
        let mut ptr = vec![0];
        let (mut idx, mut val) = (Vec::new(), Vec::new());
        for col in cols {
            for (i, v) in col {
                idx.push(i);
                val.push(v);
            }
            ptr.push(idx.len());
        }
        (ptr, idx, val)
    }

    fn mul(n: usize, ptr: &[usize], idx: &[usize], val: &[f64], x: &[f64], transpose: bool) -> Vec<f64> {
        let mut y = vec![0.0; n];
        for j in 0..n {
            for e in ptr[j]..ptr[j + 1] {
                if transpose {
                    y[j] += val[e] * x[idx[e]];
                } else {
                    y[idx[e]] += val[e] * x[j];
                }
            }
        }
        y
    }

    #[test]
    fn solves_and_transposed_solves_match_the_product_to_round_off() {
        for (seed, n) in [(1, 40), (2, 150), (3, 300)] {
            let (ptr, idx, val) = random(n, seed, 30.0);
            let mut lu = StaticLu::new(n, &ptr, &idx, &vec![1.0; n]);
            lu.factor(&val).expect("diagonally dominant: static pivots hold");
            assert!(lu.factor_nnz() >= idx.len());
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 2.0).collect();
            let mut work = vec![0.0; n];
            for transpose in [false, true] {
                let mut b = mul(n, &ptr, &idx, &val, &x, transpose);
                if transpose {
                    lu.solve_transpose_in_place(&mut b, &mut work);
                } else {
                    lu.solve_in_place(&mut b, &mut work);
                }
                let err = b.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                assert!(err < 1e-12, "n {n} transpose {transpose}: max error {err:e}");
            }
            // Refactorising new values in the same pattern reuses the set-up.
            let val2: Vec<f64> = val.iter().map(|v| v * 1.5).collect();
            lu.factor(&val2).unwrap();
            let mut b = mul(n, &ptr, &idx, &val2, &x, false);
            lu.solve_in_place(&mut b, &mut work);
            assert!(b.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-12));
        }
    }

    #[test]
    fn a_weak_diagonal_pivot_is_refused_not_used() {
        // [[1e-9, 1], [1, 1]]: the diagonal pivot 1e-9 is far below the entry under it.
        let (ptr, idx, val) = (vec![0, 2, 4], vec![0, 1, 0, 1], vec![1e-9, 1.0, 1.0, 1.0]);
        let mut lu = StaticLu::new(2, &ptr, &idx, &[1.0, 1.0]);
        let e = lu.factor(&val).unwrap_err();
        assert!(e.pivot.abs() < PIVOT_TOL * e.column_max, "{e:?}");
        // A zero diagonal outside the pattern is refused too.
        let (ptr, idx, val) = (vec![0, 1, 2], vec![1, 0], vec![1.0, 1.0]);
        let mut lu = StaticLu::new(2, &ptr, &idx, &[1.0, 1.0]);
        assert!(lu.factor(&val).is_err());
    }

    /// A fixed matrix as a diffsol linear operator.
    struct Fixed(FaerSparseMat<f64>);

    impl LinearOp for Fixed {
        type T = f64;
        type V = FaerVec<f64>;
        type M = FaerSparseMat<f64>;
        type C = FaerContext;
        fn nrows(&self) -> usize {
            self.0.nrows()
        }
        fn ncols(&self) -> usize {
            self.0.ncols()
        }
        fn context(&self) -> &FaerContext {
            self.0.context()
        }
        fn matrix_inplace(&self, y: &mut FaerSparseMat<f64>) {
            y.copy_from(&self.0);
        }
        fn sparsity(&self) -> Option<<FaerSparseMat<f64> as Matrix>::Sparsity> {
            self.0.sparsity().map(|s| s.to_owned().expect("a valid pattern"))
        }
    }

    /// Solve `A x = A·1` through the diffsol adapter; returns x and the fallbacks it took.
    fn adapter_solve(n: usize, ptr: &[usize], idx: &[usize], val: &[f64], scale: &[f64]) -> (Vec<f64>, usize) {
        let ij: Vec<(usize, usize)> =
            (0..n).flat_map(|j| idx[ptr[j]..ptr[j + 1]].iter().map(move |&i| (i, j))).collect();
        let m = FaerSparseMat::try_from_triplets(n, n, ij, val.to_vec(), FaerContext::default()).unwrap();
        let op = Fixed(m);
        let guard = ScaleGuard::set(scale);
        let mut ls = StaticPivotLu::default();
        ls.set_sparsity(&op);
        ls.set_linearisation(&op);
        let b = mul(n, ptr, idx, val, &vec![1.0; n], false);
        let mut x = FaerVec::from_vec(b, FaerContext::default());
        ls.solve_in_place(&mut x).unwrap();
        (x.inner_mut().col_as_slice_mut(0).to_vec(), guard.fallbacks())
    }

    #[test]
    fn the_diffsol_adapter_uses_fixed_pivots_and_falls_back_to_faer_when_they_fail() {
        let n = 60;
        let (ptr, idx, val) = random(n, 7, 30.0);
        let (x, fallbacks) = adapter_solve(n, &ptr, &idx, &val, &vec![1.0; n]);
        assert_eq!(fallbacks, 0);
        assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-12), "{x:?}");
        // Rows swapped in pairs: the dominant entries leave the diagonal, the fixed pivots fail,
        // faer's partial pivoting solves the (still well-conditioned) system.
        let (ptr, mut idx, val) = random(n, 8, 30.0);
        for i in idx.iter_mut() {
            *i ^= 1;
        }
        let (x, fallbacks) = adapter_solve(n, &ptr, &idx, &val, &vec![1.0; n]);
        assert_eq!(fallbacks, 1);
        assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-9), "{x:?}");
    }

    #[test]
    fn the_pivot_check_is_made_in_the_states_own_units() {
        // [[1, 1e-6], [1e4, 1]] in units where state 0 is ~1e-3 and state 1 is ~10: unscaled,
        // the entry 1e4 under the first pivot refuses it; scaled (1e4 · 1e-3/10 = 1) it is fine.
        let (ptr, idx, val) = (vec![0, 2, 4], vec![0, 1, 0, 1], vec![1.0, 1e4, 1e-6, 1.0]);
        assert!(StaticLu::new(2, &ptr, &idx, &[1.0, 1.0]).factor(&val).is_err());
        let mut lu = StaticLu::new(2, &ptr, &idx, &[1e-3, 10.0]);
        lu.factor(&val).unwrap();
        let mut b = mul(2, &ptr, &idx, &val, &[2.0, -3.0], false);
        lu.solve_in_place(&mut b, &mut [0.0; 2]);
        assert!((b[0] - 2.0).abs() < 1e-10 && (b[1] + 3.0).abs() < 1e-10, "{b:?}");
    }
}
