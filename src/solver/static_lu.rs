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
//! - **Numeric factorisation.** A left-looking elimination compiled once into a list of
//!   updates `f[t] −= f[l]·f[u]` over the factor's value slots (3247 updates on the MWM
//!   Newton matrix): no search, no reach, no scatter, no allocation. The solves are one flat
//!   loop per triangle over (row, column, value) entries. Measured by instruction count on
//!   1 s of the default transient (callgrind): 628M → 416M in 32294 solves (19.4k → 12.9k
//!   per solve), the whole run 3.704e9 → 3.485e9 (−5.9 %), the same steps; the results move
//!   by round-off (≤ 5e-11 relative per cycle).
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
///
/// Everything that depends only on the pattern is worked out once in [`Self::new`]: where
/// each matrix entry lands among the factor's values, and the list of elimination updates
/// `f[t] −= f[l]·f[u]` in left-looking order. A factorisation then runs that list, and a
/// solve runs one flat loop per triangle. Why flat: the factors have about 8 entries per
/// column on the MWM, so the per-column loop set-up of a column-by-column sweep cost as much
/// as the arithmetic (19.4k instructions per solve before, for 1355 entries).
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
    /// Slot in `f` of each entry of the matrix's value array.
    a_slot: Vec<u32>,
    /// The slots no matrix entry lands on (fill-in and absent diagonals): the ones a
    /// factorisation must zero, where zeroing all of `f` cost 1.3 % of a run's instructions.
    zero_slots: Vec<u32>,
    /// Elimination updates `f[t] −= f[l] · f[u]` as `[t, l, u]`, column after column.
    ops: Vec<[u32; 3]>,
    /// Range of each permuted column's updates in `ops`.
    ops_ptr: Vec<usize>,
    /// Factor values: the strict lower factor L by columns (`[0, nl)`, unit diagonal
    /// implied), then the strict upper factor by columns (`[nl, nl + nu)`), then the pivots
    /// (`[nl + nu, nl + nu + n)`). After [`Self::factor`] each upper column j is divided by
    /// its pivot (Û = U D⁻¹, so the upper factor is (I + Û) D).
    f: Vec<f64>,
    /// Range of each column's entries in L's part of `f`.
    l_ptr: Vec<usize>,
    /// Row and column of each L entry.
    l_row: Vec<u32>,
    l_col: Vec<u32>,
    /// Range of each column's entries in the upper part (offsets from `nl`).
    u_ptr: Vec<usize>,
    /// Row and column of each upper entry.
    u_row: Vec<u32>,
    u_col: Vec<u32>,
    /// Reciprocal pivots.
    inv_diag: Vec<f64>,
    /// Number of entries of the pattern (length of the value array `factor` reads).
    n_vals: usize,
}

impl StaticLu {
    /// Symbolic set-up for the pattern `col_ptr`/`row_idx` (compressed columns; rows within a
    /// column in any order, no duplicates). The diagonal need not be in the pattern. `scale`
    /// holds each state's typical magnitude (the layout's nominals), for the pivot check.
    pub fn new(n: usize, col_ptr: &[usize], row_idx: &[usize], scale: &[f64]) -> Self {
        assert_eq!(scale.len(), n, "one scale per state");
        // The unchecked indexing of `factor` and the solves relies on these.
        assert!(col_ptr.len() == n + 1 && col_ptr[n] == row_idx.len(), "column pointers of an n × n pattern");
        assert!(row_idx.iter().all(|&r| r < n), "row indices below n");
        let perm = amd_order(n, col_ptr, row_idx);
        let scale: Vec<f64> = perm.iter().map(|&old| scale[old].abs().max(f64::MIN_POSITIVE)).collect();
        let inv_scale = scale.iter().map(|v| 1.0 / v).collect();
        let mut inv = vec![0; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        // Permuted position (row, column) of each entry of the value array.
        let mut a_pos = vec![(0, 0); row_idx.len()];
        for old in 0..n {
            for e in col_ptr[old]..col_ptr[old + 1] {
                a_pos[e] = (inv[row_idx[e]], inv[old]);
            }
        }
        // Exact structural fill of LU with diagonal pivots: eliminate the permuted pattern as
        // booleans (rows as bitsets), row i taking row k's entries right of k wherever
        // (i, k) is set. No numerical cancellation is assumed, so the fill holds for any values.
        let words = n.div_ceil(64);
        let mut pat = vec![0u64; n * words];
        let set = |pat: &mut [u64], i: usize, j: usize| pat[i * words + j / 64] |= 1 << (j % 64);
        let get = |pat: &[u64], i: usize, j: usize| pat[i * words + j / 64] >> (j % 64) & 1 == 1;
        for &(i, j) in &a_pos {
            set(&mut pat, i, j);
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
        let n_slots = nl + nu + n;
        assert!(n_slots < u32::MAX as usize, "factor too large for 32-bit slots");
        let col_of = |ptr: &[usize], len: usize| -> Vec<u32> {
            let mut c = vec![0u32; len];
            for j in 0..n {
                c[ptr[j]..ptr[j + 1]].fill(j as u32);
            }
            c
        };
        let (l_col, u_col) = (col_of(&l_ptr, nl), col_of(&u_ptr, nu));
        // Slot of each (row, column) of column j, through a scatter array over rows.
        let mut slot_of_row = vec![u32::MAX; n];
        let column_slots = |j: usize, slot_of_row: &mut [u32]| {
            for (p, &k) in u_idx[u_ptr[j]..u_ptr[j + 1]].iter().enumerate() {
                slot_of_row[k] = (nl + u_ptr[j] + p) as u32;
            }
            slot_of_row[j] = (nl + nu + j) as u32;
            for (p, &i) in l_idx[l_ptr[j]..l_ptr[j + 1]].iter().enumerate() {
                slot_of_row[i] = (l_ptr[j] + p) as u32;
            }
        };
        // Matrix entries: every one lies in the fill pattern (it contains A's).
        let mut a_slot = vec![0u32; row_idx.len()];
        let mut by_col: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (e, &(_, j)) in a_pos.iter().enumerate() {
            by_col[j].push(e);
        }
        // Left-looking updates of column j: for each k with U(k, j) set (rows ascending, so
        // U(k, j) is final when used), column j minus L(:, k)·U(k, j).
        let mut ops = Vec::new();
        let mut ops_ptr = vec![0; n + 1];
        for j in 0..n {
            column_slots(j, &mut slot_of_row);
            for &e in &by_col[j] {
                a_slot[e] = slot_of_row[a_pos[e].0];
            }
            for (p, &k) in u_idx[u_ptr[j]..u_ptr[j + 1]].iter().enumerate() {
                let u = (nl + u_ptr[j] + p) as u32;
                for (q, &i) in l_idx[l_ptr[k]..l_ptr[k + 1]].iter().enumerate() {
                    let t = slot_of_row[i];
                    debug_assert!(t != u32::MAX, "fill pattern misses ({i}, {j})");
                    ops.push([t, (l_ptr[k] + q) as u32, u]);
                }
            }
            ops_ptr[j + 1] = ops.len();
            for &k in &u_idx[u_ptr[j]..u_ptr[j + 1]] {
                slot_of_row[k] = u32::MAX;
            }
            slot_of_row[j] = u32::MAX;
            for &i in &l_idx[l_ptr[j]..l_ptr[j + 1]] {
                slot_of_row[i] = u32::MAX;
            }
        }
        assert!(ops.iter().flatten().all(|&s| (s as usize) < n_slots), "update slots inside the factor");
        assert!(a_slot.iter().all(|&s| (s as usize) < n_slots), "matrix entries inside the factor");
        let to_u32 = |v: &[usize]| v.iter().map(|&i| i as u32).collect::<Vec<u32>>();
        let mut covered = vec![false; n_slots];
        for &slot in &a_slot {
            covered[slot as usize] = true;
        }
        let zero_slots = (0..n_slots as u32).filter(|&slot| !covered[slot as usize]).collect();
        Self {
            n,
            perm,
            scale,
            inv_scale,
            a_slot,
            zero_slots,
            ops,
            ops_ptr,
            f: vec![0.0; n_slots],
            l_ptr,
            l_row: to_u32(&l_idx),
            l_col,
            u_ptr,
            u_row: to_u32(&u_idx),
            u_col,
            inv_diag: vec![0.0; n],
            n_vals: row_idx.len(),
        }
    }

    /// Entries of `L` plus `U` including the diagonal (the fill of the fixed pattern).
    pub fn factor_nnz(&self) -> usize {
        self.f.len()
    }

    /// Elimination updates of one numeric factorisation (multiply–subtracts).
    pub fn update_count(&self) -> usize {
        self.ops.len()
    }

    /// Numeric factorisation of the matrix with values `vals` (in the order of the pattern
    /// given to [`Self::new`]). Fails, leaving the factors unusable, at the first pivot below
    /// [`PIVOT_TOL`] times the largest entry under it (or zero, or not finite).
    pub fn factor(&mut self, vals: &[f64]) -> Result<(), PivotFailure> {
        let n = self.n;
        assert!(vals.len() >= self.n_vals, "fewer values than the pattern has entries");
        let nl = self.l_row.len();
        let nu = self.u_row.len();
        // Plain slices (not the Vecs) in the loops, so the compiler keeps their pointers in
        // registers instead of reloading them after every store.
        let f: &mut [f64] = &mut self.f;
        let ops: &[[u32; 3]] = &self.ops;
        let (l_row, inv_scale) = (&self.l_row[..], &self.inv_scale[..]);
        // SAFETY (every `get_unchecked` below): all slots in `a_slot`, `zero_slots` and `ops`
        // are below f.len() (asserted or built so in `new`), `a_slot` has the pattern's
        // length, which `vals` covers (checked above), and the row indices of L are below n.
        // Every slot is either zeroed or overwritten by its matrix entry.
        for &s in &self.zero_slots {
            unsafe { *f.get_unchecked_mut(s as usize) = 0.0 };
        }
        for (e, &s) in self.a_slot.iter().enumerate() {
            unsafe { *f.get_unchecked_mut(s as usize) = *vals.get_unchecked(e) };
        }
        for j in 0..n {
            for &[t, l, u] in &ops[self.ops_ptr[j]..self.ops_ptr[j + 1]] {
                unsafe {
                    let d = *f.get_unchecked(l as usize) * *f.get_unchecked(u as usize);
                    *f.get_unchecked_mut(t as usize) -= d;
                }
            }
            let d = f[nl + nu + j];
            let (lo, hi) = (self.l_ptr[j], self.l_ptr[j + 1]);
            let column_max =
                (lo..hi).fold(0.0_f64, |m, p| m.max(f[p].abs() * inv_scale[l_row[p] as usize])) * self.scale[j];
            if !(d.is_finite() && d != 0.0 && d.abs() >= PIVOT_TOL * column_max) {
                return Err(PivotFailure { column: j, pivot: d, column_max });
            }
            let inv = 1.0 / d;
            self.inv_diag[j] = inv;
            f[lo..hi].iter_mut().for_each(|v| *v *= inv);
            f[nl + self.u_ptr[j]..nl + self.u_ptr[j + 1]].iter_mut().for_each(|v| *v *= inv);
        }
        Ok(())
    }

    /// Solve `A x = b` in place (after a successful [`Self::factor`]).
    ///
    /// With `P A Pᵀ = L (I + Û) D`: y = P b, then L y' = y (L in column order: an entry's
    /// column is final once every earlier column has been applied), (I + Û) z = y' (columns
    /// in reverse order), x = Pᵀ D⁻¹ z.
    pub fn solve_in_place(&self, b: &mut [f64], work: &mut [f64]) {
        let n = self.n;
        let nl = self.l_row.len();
        let y = &mut work[..n];
        for (yn, &old) in y.iter_mut().zip(&self.perm) {
            *yn = b[old];
        }
        let (lv, uv) = (&self.f[..nl], &self.f[nl..nl + self.u_row.len()]);
        // SAFETY: every row and column index of L and U is below n (built in `new` from the
        // checked pattern), and y has length n.
        for ((&i, &j), &l) in self.l_row.iter().zip(&self.l_col).zip(lv) {
            unsafe {
                let d = l * *y.get_unchecked(j as usize);
                *y.get_unchecked_mut(i as usize) -= d;
            }
        }
        for ((&k, &j), &u) in self.u_row.iter().zip(&self.u_col).zip(uv).rev() {
            unsafe {
                let d = u * *y.get_unchecked(j as usize);
                *y.get_unchecked_mut(k as usize) -= d;
            }
        }
        for ((&yn, &inv), &old) in y.iter().zip(&self.inv_diag).zip(&self.perm) {
            b[old] = yn * inv;
        }
    }

    /// Solve `Aᵀ x = b` in place (after a successful [`Self::factor`]):
    /// `Aᵀ = Pᵀ D (I + Û)ᵀ Lᵀ P`, so y = D⁻¹ P b, then (I + Û)ᵀ z = y (columns ascending:
    /// z_j −= Û_kj z_k), then Lᵀ w = z (columns descending: w_j −= L_ij w_i), x = Pᵀ w.
    pub fn solve_transpose_in_place(&self, b: &mut [f64], work: &mut [f64]) {
        let n = self.n;
        let nl = self.l_row.len();
        let y = &mut work[..n];
        for ((yn, &old), &inv) in y.iter_mut().zip(&self.perm).zip(&self.inv_diag) {
            *yn = b[old] * inv;
        }
        let (lv, uv) = (&self.f[..nl], &self.f[nl..nl + self.u_row.len()]);
        for ((&k, &j), &u) in self.u_row.iter().zip(&self.u_col).zip(uv) {
            y[j as usize] -= u * y[k as usize];
        }
        for ((&i, &j), &l) in self.l_row.iter().zip(&self.l_col).zip(lv).rev() {
            y[j as usize] -= l * y[i as usize];
        }
        for (&yn, &old) in y.iter().zip(&self.perm) {
            b[old] = yn;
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
