//! The Jacobian's sparsity pattern, probed at several states.
//!
//! The pattern is found by feeding a NaN tangent through the AD right-hand side (diffsol's
//! builder and the CVODE adapter both do this once per integration). NaN propagates through
//! every operation that depends on the input, but not through a branch that is not taken: a
//! choked orifice does not depend on its downstream state, a flow takes its composition from
//! whichever side is upstream, ignition terms are gated on injected fuel. Probed at one state,
//! the pattern lacks the couplings of the branches not taken there. Measured on the MWM
//! model: probed at the steady search's first guess it had 1203 entries and lacked 18 that the
//! transient's start state has (turbine speed on the exhaust manifolds, the ignition
//! integrals); probed at that start it had 1182 and lacked 39 (cylinders 2 and 4 on the intake
//! and exhaust manifolds, friction work on cylinder 5). With entries missing the Newton
//! matrix is not the Jacobian: runs started from a saved start state closed their mass and
//! energy balances only to the tolerance (1e-7 at rtol 1e-6) instead of to round-off.
//! The union over the state and [`PROBE_POINTS`] perturbed copies of it closes both gaps.

use crate::engine::{Engine, Environment, Modes};
use crate::scalar::Dual64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Perturbed states probed besides the actual one.
pub const PROBE_POINTS: usize = 8;

/// Largest positive offset of a probe, in nominals: small on even probes, large on odd ones
/// (a gate that opens at a state's nominal value, like the ignition integral's at 1, needs
/// the large one).
const OFFSET: [f64; 2] = [0.05, 1.5];

/// Deterministic perturbations of `y`: `y_i (1 + 0.3 u) + c |nominal_i| w` with u uniform
/// in \[−1, 1\], w in \[0, 1\] and c = 0.05 or 1.5 (`OFFSET`, alternately); seeded, so the
/// pattern is the same on every machine. Masses
/// scaled independently by up to ±30 % move each volume's pressure by as much, so across the
/// probes every orifice flows both ways, choked and not; the positive offset switches on
/// what is exactly zero at `y` (fuel not yet injected).
pub fn probe_points(y: &[f64], nominal: &[f64]) -> Vec<Vec<f64>> {
    (0..PROBE_POINTS as u64)
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_0000 + k);
            y.iter()
                .zip(nominal)
                .map(|(&x, &nom)| {
                    let u: f64 = rng.random_range(-1.0..=1.0);
                    let w: f64 = rng.random_range(0.0..=1.0);
                    x * (1.0 + 0.3 * u) + OFFSET[k as usize % 2] * nom.abs() * w
                })
                .collect()
        })
        .collect()
}

/// The J·v product used to probe the pattern: `out_i` is NaN where the product with tangent
/// `v` is NaN at `x` or at any of its [`probe_points`] whose right-hand side is finite (a
/// perturbed state that leaves the model's range would mark every row and is skipped), else
/// the product at `x`.
#[allow(clippy::too_many_arguments)] // the rhs's own arguments plus the product's
pub fn probe_jac_v(engine: &Engine, env: &Environment, modes: &Modes, t: f64, x: &[f64], v: &[f64], out: &mut [f64]) {
    let n = x.len();
    let mut xd = vec![Dual64::from(0.0); n];
    let mut yd = vec![Dual64::from(0.0); n];
    super::dual_jac_v(engine, env, modes, t, x, v, out, &mut xd, &mut yd);
    let mut probe = vec![0.0; n];
    for q in probe_points(x, &engine.layout.nominal) {
        super::dual_jac_v(engine, env, modes, t, &q, v, &mut probe, &mut xd, &mut yd);
        if yd.iter().all(|d| d.re.is_finite()) {
            for (o, p) in out.iter_mut().zip(&probe) {
                if p.is_nan() {
                    *o = f64::NAN;
                }
            }
        }
    }
}

/// Probe the sparsity pattern of an `n × n` Jacobian through J·v products: column `j`'s
/// non-zeros are the rows where the product with a NaN tangent in slot `j` (zero elsewhere)
/// is NaN (or non-zero). NaN propagates through every operation that depends on the input,
/// so couplings whose derivative happens to be zero at the probe point are found too.
/// Costs `n` products, once per integration.
pub fn probe_columns(n: usize, mut jac_v: impl FnMut(&[f64], &mut [f64])) -> Vec<Vec<usize>> {
    let mut v = vec![0.0; n];
    let mut out = vec![0.0; n];
    (0..n)
        .map(|j| {
            v[j] = f64::NAN;
            jac_v(&v, &mut out);
            v[j] = 0.0;
            out.iter().enumerate().filter(|(_, x)| x.is_nan() || **x != 0.0).map(|(i, _)| i).collect()
        })
        .collect()
}

/// Greedy distance-2 colouring of the columns of a sparse matrix given as the rows of each
/// column: two columns that have a non-zero in the same row get different colours, so the
/// columns of one colour can be recovered from a single product `J·Σ e_j` (each row of the
/// product belongs to at most one of them). Columns are coloured in natural order, each with
/// the smallest colour not used by a column it shares a row with (Curtis–Powell–Reid).
/// The result is not minimal in general but is for banded and block structures like the
/// engine's; `n_colours` is at most the largest number of non-zeros in a row times the
/// largest number in a column.
pub fn greedy_colouring(cols: &[Vec<usize>]) -> Vec<usize> {
    let n_rows = cols.iter().flatten().map(|r| r + 1).max().unwrap_or(0);
    // The columns that have a non-zero in each row.
    let mut cols_of_row = vec![Vec::new(); n_rows];
    for (j, rows) in cols.iter().enumerate() {
        for &r in rows {
            cols_of_row[r].push(j);
        }
    }
    let mut colour = vec![usize::MAX; cols.len()];
    // forbidden[c] == j marks colour c as used by a neighbour of column j.
    let mut forbidden = vec![usize::MAX; cols.len() + 1];
    for j in 0..cols.len() {
        for &r in &cols[j] {
            for &k in &cols_of_row[r] {
                if colour[k] != usize::MAX {
                    forbidden[colour[k]] = j;
                }
            }
        }
        colour[j] = (0..).find(|&c| forbidden[c] != j).unwrap_or(0);
    }
    colour
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probe_points_are_deterministic_bounded_and_distinct() {
        let y = [1.0, -2.0, 0.0, 1e5];
        let nom = [1.0, 1.0, 2.0, 1e5];
        let a = probe_points(&y, &nom);
        assert_eq!(a, probe_points(&y, &nom));
        assert_eq!(a.len(), PROBE_POINTS);
        for q in &a {
            for i in 0..y.len() {
                let lo = y[i] - 0.3 * y[i].abs();
                let hi = y[i] + 0.3 * y[i].abs() + 1.5 * nom[i];
                assert!(q[i] >= lo - 1e-12 && q[i] <= hi + 1e-12, "{i}: {} outside [{lo}, {hi}]", q[i]);
            }
            // A zero state stays within 1.5 nominals, on the positive side.
            assert!(q[2] >= 0.0 && q[2] <= 3.0);
        }
        assert!(a[0] != a[1]);
    }
}
