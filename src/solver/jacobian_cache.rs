//! The Jacobian–vector products of diffsol's coloured Jacobian, evaluated several colours at a
//! time.
//!
//! diffsol assembles the sparse Jacobian from one product J·v per colour of its column
//! colouring (26 colours for the MWM model), v being the 0/1 indicator of the colour's
//! columns, and takes all of them at the same state. Evaluated one by one (`dual_jac_v`), each
//! product repeats the real-valued part of the right-hand side: the temperature inversions,
//! the compressor-map inversion, every branch. This cache learns the colour vectors (diffsol
//! passes the same ones, in the same order, at every Jacobian) and, at a new state, evaluates
//! up to [`LANES`] colours in one pass of the right-hand side with num-dual's vector dual
//! number `DualSVec64`, one colour per lane. Each lane performs the floating-point operations
//! of a single-tangent evaluation, so the products are those of `dual_jac_v`, to the sign of
//! a zero (a test checks them against it).
//!
//! A product is served from the cache only for the exact state, time and modes it was
//! evaluated at; any other vector v (not 0/1, or a colour not seen before) is evaluated
//! directly, and a new 0/1 vector is learnt for the next state.
//!
//! **Split colouring** ([`SplitPlan`], used once the sparsity pattern is known). A few rows
//! sum over all cylinders: the intake manifold's and exhaust branches' balances, dω/dt, the
//! outflow and friction-work accumulators. Each cylinder's gas states appear in them, so a
//! colouring of the plain pattern gives every cylinder its own colours: 26 for the MWM, 56
//! for a 16-cylinder engine, a Jacobian whose cost grows as the square of the cylinders.
//! The right-hand side records each cylinder's contributions to those rows
//! (`Engine::rhs_split`); the rows are linear in them, so the derivative of a summed row
//! with respect to cylinder k's columns is read from cylinder k's contributions alone
//! (`Engine::summed_row_derivative`), and columns of different cylinders may share a colour
//! there. The colouring then treats each summed row as one row per cylinder: 19 colours
//! for 6 and for 16 cylinders (the densest cylinder row has 19 entries, the lower bound).
//! The whole Jacobian is evaluated at a new state and every 0/1 product diffsol asks for
//! is summed from its columns.

use crate::engine::rhs::CylShare;
use crate::engine::{Engine, Environment, Modes};
use crate::scalar::Dual64;
use nalgebra::{Const, U1};
use num_dual::{Derivative, DualSVec64};

/// Colours evaluated per pass of the right-hand side: the split colouring's 19 in two
/// passes. Measured on 1 s of the default transient (callgrind instruction counts, whole
/// run): 8 lanes 3.081e9, 10 lanes 3.053e9, 19 lanes (one pass) 3.103e9; see the README's
/// solver section.
pub const LANES: usize = 10;

/// Vector dual number with one tangent per colour of a pass.
type Wide = DualSVec64<LANES>;

/// Cached Jacobian–vector products at one (state, time, modes).
#[derive(Default)]
pub struct JacobianCache {
    /// The colours learnt so far: the columns where each 0/1 vector v is 1 (ascending).
    colours: Vec<Vec<usize>>,
    /// Key of the cached products.
    x: Vec<f64>,
    t: f64,
    modes: Option<Modes>,
    /// J·v for each learnt colour at the key (None: not evaluated at this key).
    products: Vec<Option<Vec<f64>>>,
    /// Scratch for the wide evaluation.
    xw: Vec<Wide>,
    yw: Vec<Wide>,
    /// Scratch for a single-tangent product.
    xd: Vec<Dual64>,
    yd: Vec<Dual64>,
    /// Products served from the cache (checked by the tests).
    served: usize,
    /// The split colouring and the whole Jacobian at the key, once the pattern is known.
    split: Option<SplitPlan>,
    /// Per-cylinder contributions of a wide pass.
    shares: Vec<CylShare<Wide>>,
}

/// The split colouring of one engine's Jacobian pattern (see the module documentation).
pub struct SplitPlan {
    /// Rows of each column's non-zeros (diffsol's probed pattern).
    pattern: Vec<Vec<usize>>,
    /// The cylinder whose block holds each column (None: a shared state).
    owner: Vec<Option<usize>>,
    /// Whether each row sums over the cylinders.
    summed: Vec<bool>,
    /// Columns of each colour.
    colours: Vec<Vec<usize>>,
    /// The Jacobian's values at the key, aligned with `pattern`.
    values: Vec<Vec<f64>>,
    /// Whether `values` holds the Jacobian at the cache's key.
    fresh: bool,
}

impl SplitPlan {
    /// The split colouring of `pattern` (the rows of each column) for `engine`.
    pub fn new(engine: &Engine, pattern: Vec<Vec<usize>>) -> Self {
        let l = &engine.layout;
        let n = pattern.len();
        let n_cyl = engine.n_cyl;
        let mut owner = vec![None; n];
        for (k, &o) in l.cyl.iter().enumerate() {
            for w in owner.iter_mut().skip(o).take(crate::engine::layout::cyl::LEN) {
                *w = Some(k);
            }
        }
        let zero = CylShare::<f64>::zero();
        let co = crate::engine::rhs::SumCoefs::default();
        let summed: Vec<bool> = (0..n).map(|r| engine.summed_row_derivative(r, 0, &zero, &co).is_some()).collect();
        // Virtual rows: a plain row is itself; a summed row r is one row per cylinder
        // (n + r (n_cyl + 1) + k) plus one for the shared states (k = n_cyl), a shared
        // column being in all of them.
        let virtual_rows: Vec<Vec<usize>> = pattern
            .iter()
            .enumerate()
            .map(|(j, rows)| {
                let mut v = Vec::new();
                for &r in rows {
                    if !summed[r] {
                        v.push(r);
                    } else {
                        let base = n + r * (n_cyl + 1);
                        match owner[j] {
                            Some(k) => v.push(base + k),
                            None => v.extend((0..=n_cyl).map(|k| base + k)),
                        }
                    }
                }
                v
            })
            .collect();
        let colour = super::sparsity::greedy_colouring(&virtual_rows);
        let n_colours = colour.iter().map(|c| c + 1).max().unwrap_or(0);
        let mut colours = vec![Vec::new(); n_colours];
        for (j, &c) in colour.iter().enumerate() {
            colours[c].push(j);
        }
        let values = pattern.iter().map(|r| vec![0.0; r.len()]).collect();
        Self { pattern, owner, summed, colours, values, fresh: false }
    }

    /// Number of colours (J·v products per Jacobian).
    pub fn n_colours(&self) -> usize {
        self.colours.len()
    }
}

/// The columns where `v` is 1, if every entry of `v` is exactly 0 or 1 (and at least one is 1).
fn indicator_columns(v: &[f64]) -> Option<Vec<usize>> {
    let mut cols = Vec::new();
    for (i, &vi) in v.iter().enumerate() {
        if vi == 1.0 {
            cols.push(i);
        } else if vi != 0.0 {
            return None;
        }
    }
    (!cols.is_empty()).then_some(cols)
}

impl JacobianCache {
    /// Use the split colouring for the Jacobian pattern `pattern` (rows of each column).
    pub fn set_pattern(&mut self, engine: &Engine, pattern: Vec<Vec<usize>>) {
        self.split = Some(SplitPlan::new(engine, pattern));
    }

    /// Colours of the split plan, if set.
    pub fn split_colours(&self) -> Option<usize> {
        self.split.as_ref().map(|p| p.n_colours())
    }

    /// `out = J(x, t)·v` under `modes`. A vector that is not a learnt colour is evaluated
    /// the plain way (`dual_jac_v`, one tangent).
    #[allow(clippy::too_many_arguments)] // the right-hand side's arguments plus the product's
    pub fn jac_v(
        &mut self,
        engine: &Engine,
        env: &Environment,
        modes: &Modes,
        t: f64,
        x: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) {
        let Some(cols) = indicator_columns(v) else {
            self.direct(engine, env, modes, t, x, v, out);
            return;
        };
        let same_key = self.t == t && self.x == x && self.modes.as_ref() == Some(modes);
        if !same_key {
            self.x.clear();
            self.x.extend_from_slice(x);
            self.t = t;
            self.modes = Some(modes.clone());
            self.products.iter_mut().for_each(|p| *p = None);
            if let Some(plan) = self.split.as_mut() {
                plan.fresh = false;
            } else {
                self.evaluate_all(engine, env, modes, t, x);
            }
        }
        if self.split.is_some() {
            if !self.split.as_ref().is_some_and(|p| p.fresh) {
                self.evaluate_split(engine, env, modes, t, x);
            }
            let plan = self.split.as_ref().expect("checked above");
            out.iter_mut().for_each(|o| *o = 0.0);
            for &j in &cols {
                for (&r, &val) in plan.pattern[j].iter().zip(&plan.values[j]) {
                    out[r] += val;
                }
            }
            self.served += 1;
            return;
        }
        if let Some(k) = self.colours.iter().position(|c| *c == cols)
            && let Some(p) = &self.products[k]
        {
            out.copy_from_slice(p);
            self.served += 1;
            return;
        }
        self.direct(engine, env, modes, t, x, v, out);
        self.colours.push(cols);
        self.products.push(Some(out.to_vec()));
    }

    /// One single-tangent product, `super::dual_jac_v` on this cache's scratch.
    #[allow(clippy::too_many_arguments)] // as `jac_v`
    fn direct(
        &mut self,
        engine: &Engine,
        env: &Environment,
        modes: &Modes,
        t: f64,
        x: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) {
        self.xd.resize(x.len(), Dual64::from(0.0));
        self.yd.resize(x.len(), Dual64::from(0.0));
        super::dual_jac_v(engine, env, modes, t, x, v, out, &mut self.xd, &mut self.yd);
    }

    /// The whole Jacobian at (x, t) by the split colouring, [`LANES`] colours per pass.
    fn evaluate_split(&mut self, engine: &Engine, env: &Environment, modes: &Modes, t: f64, x: &[f64]) {
        let n = x.len();
        self.xw.resize(n, Wide::from(0.0));
        self.yw.resize(n, Wide::from(0.0));
        let plan = self.split.as_mut().expect("split plan set");
        for first in (0..plan.colours.len()).step_by(LANES) {
            let last = (first + LANES).min(plan.colours.len());
            seed_lanes(&mut self.xw, x, &plan.colours[first..last]);
            let co = engine.rhs_split(env, modes, t, &self.xw, &mut self.yw, &mut self.shares);
            for (lane, cols) in plan.colours[first..last].iter().enumerate() {
                for &j in cols {
                    for (&r, val) in plan.pattern[j].iter().zip(plan.values[j].iter_mut()) {
                        *val = match (plan.summed[r], plan.owner[j]) {
                            (true, Some(k)) => {
                                let d = engine.summed_row_derivative(r, k, &self.shares[k], &co).expect("a summed row");
                                lane_value(&d.eps, lane)
                            }
                            _ => lane_value(&self.yw[r].eps, lane),
                        };
                    }
                }
            }
        }
        plan.fresh = true;
    }

    /// Evaluate every learnt colour at (x, t), [`LANES`] per pass.
    fn evaluate_all(&mut self, engine: &Engine, env: &Environment, modes: &Modes, t: f64, x: &[f64]) {
        let n = x.len();
        self.xw.resize(n, Wide::from(0.0));
        self.yw.resize(n, Wide::from(0.0));
        for first in (0..self.colours.len()).step_by(LANES) {
            let last = (first + LANES).min(self.colours.len());
            seed_lanes(&mut self.xw, x, &self.colours[first..last]);
            engine.rhs(env, modes, t, &self.xw, &mut self.yw);
            for (lane, k) in (first..last).enumerate() {
                let p = self.products[k].get_or_insert_with(|| vec![0.0; n]);
                for (o, y) in p.iter_mut().zip(&self.yw) {
                    *o = lane_value(&y.eps, lane);
                }
            }
        }
    }
}

/// Set `xw` to the state `x` with tangent `lane` on the columns of `colours[lane]`, one colour
/// per lane (at most [`LANES`]).
fn seed_lanes(xw: &mut [Wide], x: &[f64], colours: &[Vec<usize>]) {
    for (w, &xi) in xw.iter_mut().zip(x) {
        *w = Wide::from(xi);
    }
    for (lane, cols) in colours.iter().enumerate() {
        for &j in cols {
            xw[j] = Wide::from(x[j]).derivative(lane);
        }
    }
}

/// Tangent `lane` of a vector dual's derivative part (0 where it has none).
fn lane_value(eps: &Derivative<f64, Const<LANES>, U1>, lane: usize) -> f64 {
    eps.0.as_ref().map_or(0.0, |e| e[lane])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indicator_columns_accepts_only_0_1_vectors() {
        assert_eq!(indicator_columns(&[0.0, 1.0, 0.0, 1.0]), Some(vec![1, 3]));
        assert_eq!(indicator_columns(&[0.0, 0.5]), None);
        assert_eq!(indicator_columns(&[0.0, 0.0]), None);
        assert_eq!(indicator_columns(&[f64::NAN, 1.0]), None);
    }

    /// The cached, lane-batched products equal single-tangent dual evaluations, bit for bit
    /// up to the sign of zero, for colours of several columns, at the engine's start state
    /// and after the key changes.
    #[test]
    fn batched_products_equal_single_dual_products() {
        use crate::config::{default_model, default_scenario};
        let sim = crate::sim::Simulation::new(&default_model(), &default_scenario(), None).unwrap();
        let (engine, env) = (&sim.engine, &sim.env);
        let y0 = sim.initial_guess();
        let mut modes = Modes::new(engine, y0[engine.layout.crank]);
        // Injecting and burning in cylinder 1, so the combustion terms are in the products.
        modes.cyl[0].injecting = true;
        modes.cyl[0].inj_rate_per_rad = 1e-4;
        modes.cyl[0].burning = true;
        let n = y0.len();
        // A colouring that is not a valid one for the pattern does not matter here: the
        // product with any 0/1 vector is compared.
        let colours: Vec<Vec<usize>> = (0..11).map(|c| (c..n).step_by(11).collect()).collect();
        let direct = |x: &[f64], v: &[f64]| {
            let mut out = vec![0.0; n];
            let (mut xd, mut yd) = (vec![Dual64::from(0.0); n], vec![Dual64::from(0.0); n]);
            super::super::dual_jac_v(engine, env, &modes, 0.0, x, v, &mut out, &mut xd, &mut yd);
            out
        };
        let mut cache = JacobianCache::default();
        let mut y1 = y0.clone();
        y1[engine.layout.crank] += 0.01;
        for x in [&y0, &y1, &y0] {
            for _round in 0..2 {
                for cols in &colours {
                    let mut v = vec![0.0; n];
                    cols.iter().for_each(|&j| v[j] = 1.0);
                    let mut out = vec![0.0; n];
                    cache.jac_v(engine, env, &modes, 0.0, x, &v, &mut out);
                    let want = direct(x, &v);
                    for (i, (a, b)) in out.iter().zip(&want).enumerate() {
                        assert!(a == b || (a.is_nan() && b.is_nan()), "row {i}: {a} vs {b}");
                    }
                }
            }
        }
        // Learnt in the first round; every later product came from a batched pass.
        assert_eq!(cache.colours.len(), colours.len());
        assert!(cache.served >= 4 * colours.len(), "{}", cache.served);
        // A non-0/1 vector is passed through.
        let v: Vec<f64> = (0..n).map(|i| (i % 3) as f64 * 0.5).collect();
        let mut out = vec![0.0; n];
        cache.jac_v(engine, env, &modes, 0.0, &y0, &v, &mut out);
        assert_eq!(out, direct(&y0, &v));
    }

    /// The split colouring's Jacobian equals the column-by-column one (single-tangent
    /// products with each unit vector) on the MWM, on the MWM with the mechanisms that enter
    /// the summed rows (transient friction, blowby) and on a 16-cylinder engine, with every
    /// mode on and with the modes of a running transient, and it needs fewer colours than
    /// the plain colouring (26 → 19 on the MWM, 56 → 19 on 16 cylinders).
    #[test]
    fn split_colouring_gives_the_column_by_column_jacobian_with_fewer_colours() {
        use crate::config::model::{BlowbyCfg, TransientFrictionCfg};
        use crate::config::{default_model, default_scenario};
        use crate::solver::sparsity::{greedy_colouring, probe_columns, probe_jac_v};
        let mwm = default_model();
        let mut with_mech = mwm.clone();
        with_mech.mechanisms.transient_friction =
            Some(TransientFrictionCfg { c: 0.4, alpha_max_rad_s2: 200.0, filter_time_s: 0.1 });
        with_mech.mechanisms.blowby = Some(BlowbyCfg { area_mm2: 0.5 });
        let sixteen = crate::sim::study::derived_model(&mwm, 16);
        let scenario = default_scenario();
        for (label, model, plain_colours) in
            [("MWM", &mwm, 26), ("MWM + mechanisms", &with_mech, 0), ("16 cylinders", &sixteen, 56)]
        {
            let sim = crate::sim::Simulation::new(model, &scenario, None).unwrap();
            let (engine, env) = (&sim.engine, &sim.env);
            let y0 = sim.initial_guess();
            let n = y0.len();
            let mut probe_modes = Modes::new(engine, y0[engine.layout.crank]);
            probe_modes.all_on();
            let pattern = probe_columns(n, |v, out| probe_jac_v(engine, env, &probe_modes, 0.0, &y0, v, out));
            let plain = greedy_colouring(&pattern).iter().max().unwrap() + 1;
            if plain_colours > 0 {
                assert_eq!(plain, plain_colours, "{label}: plain colouring");
            }
            let mut cache = JacobianCache::default();
            cache.set_pattern(engine, pattern.clone());
            assert_eq!(cache.split_colours(), Some(19), "{label}");
            // A running transient: speed and rack free, cylinder 1 injecting and burning.
            let mut running = Modes::new(engine, y0[engine.layout.crank]);
            running.hold_speed = false;
            running.hold_rack = false;
            running.transient = true;
            running.cyl[0].injecting = true;
            running.cyl[0].inj_rate_per_rad = 1e-4;
            running.cyl[0].burning = true;
            let mut y1 = y0.clone();
            y1[engine.layout.crank] += 0.3;
            for (modes, x) in [(&probe_modes, &y0), (&running, &y0), (&running, &y1)] {
                let (mut xd, mut yd) = (vec![Dual64::from(0.0); n], vec![Dual64::from(0.0); n]);
                let mut checked_summed = 0;
                for j in 0..n {
                    let mut v = vec![0.0; n];
                    v[j] = 1.0;
                    let mut got = vec![0.0; n];
                    cache.jac_v(engine, env, modes, 0.0, x, &v, &mut got);
                    let mut want = vec![0.0; n];
                    super::super::dual_jac_v(engine, env, modes, 0.0, x, &v, &mut want, &mut xd, &mut yd);
                    for &r in &pattern[j] {
                        let (a, b) = (got[r], want[r]);
                        assert!(
                            (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
                            "{label}: J[{}, {}] = {a}, column by column {b}",
                            engine.layout.names[r],
                            engine.layout.names[j]
                        );
                        let plan = cache.split.as_ref().unwrap();
                        if plan.summed[r] && plan.owner[j].is_some() && b != 0.0 {
                            checked_summed += 1;
                        }
                    }
                    // Outside the pattern the product is zero.
                    for r in (0..n).filter(|r| !pattern[j].contains(r)) {
                        assert_eq!(want[r], 0.0, "{label}: entry ({r}, {j}) outside the pattern");
                    }
                }
                assert!(checked_summed > 5 * engine.n_cyl, "{label}: {checked_summed} summed-row entries");
            }
        }
    }
}
