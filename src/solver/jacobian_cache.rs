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

use crate::engine::{Engine, Environment, Modes};
use crate::scalar::Dual64;
use nalgebra::{Const, U1};
use num_dual::{Derivative, DualSVec64};

/// Colours evaluated per pass of the right-hand side. Measured on 1 s of the default
/// transient (callgrind instruction counts, whole run): see the README's solver section.
pub const LANES: usize = 8;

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
            self.evaluate_all(engine, env, modes, t, x);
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

    /// Evaluate every learnt colour at (x, t), [`LANES`] per pass.
    fn evaluate_all(&mut self, engine: &Engine, env: &Environment, modes: &Modes, t: f64, x: &[f64]) {
        let n = x.len();
        self.xw.resize(n, Wide::from(0.0));
        self.yw.resize(n, Wide::from(0.0));
        for first in (0..self.colours.len()).step_by(LANES) {
            let last = (first + LANES).min(self.colours.len());
            for (w, &xi) in self.xw.iter_mut().zip(x) {
                *w = Wide::from(xi);
            }
            for (lane, cols) in self.colours[first..last].iter().enumerate() {
                for &j in cols {
                    self.xw[j] = Wide::from(x[j]).derivative(lane);
                }
            }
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
        use crate::config::{DEFAULT_MODEL_JSON, DEFAULT_SCENARIO_JSON, model_from_str, scenario_from_str};
        let model = model_from_str(DEFAULT_MODEL_JSON, "embedded").unwrap();
        let scenario = scenario_from_str(DEFAULT_SCENARIO_JSON, "embedded").unwrap();
        let sim = crate::sim::Simulation::new(&model, &scenario, None).unwrap();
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
}
