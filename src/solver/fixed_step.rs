//! The legacy scheme of classic transient codes: classical fourth-order Runge–Kutta marching
//! at a fixed crank-angle step (`--step-deg`), crank angle as the independent variable
//! (dy/dθ = f/ω, dt/dθ = 1/ω). A step that would cross a crank event is shortened to land on
//! it, and the march then rejoins the regular grid θ₀ + kΔθ, so cycle boundaries are grid
//! points. A step in which a delay integral reaches 1 (ignition, a state event) is cut back
//! to the crossing, found by regula falsi on the step fraction (each trial a shorter RK4
//! step from the same start). Time stops of the driver (end of the transient) are taken at
//! the first step end at or after them. No error control: accuracy is set by the step alone.
//!
//! With `locate_events` false (`--solver rk4_grid`) nothing is located: the march stays on
//! the grid and every event (crank or ignition) is taken at the end of the step in which it
//! falls, as classic transient codes did at their 1 °CA step, so each event is late by up to
//! one step.

use super::{Driver, SolverStats};
use crate::engine::{Engine, Environment, Modes};
use crate::error::SimError;
use std::cell::RefCell;
use std::time::Instant;

/// March with RK4 at `step_deg` °CA from `(t0, y0)` until the driver is finished; events
/// located (`locate_events`) or taken at the grid point after them.
#[allow(clippy::too_many_arguments)]
pub fn integrate_fixed_step(
    engine: &Engine,
    env: &Environment,
    modes: &RefCell<Modes>,
    t0: f64,
    y0: &[f64],
    step_deg: f64,
    locate_events: bool,
    driver: &mut dyn Driver,
) -> (SolverStats, Result<(), SimError>) {
    let start = Instant::now();
    let n = y0.len();
    let ti = engine.layout.crank;
    let h = step_deg.to_radians();
    let name = if locate_events { "rk4_fixed" } else { "rk4_grid" };
    let mut stats = SolverStats { method: format!("{name}_{step_deg}deg"), ..Default::default() };
    // θ-form state: the crank slot holds the time.
    let buf = RefCell::new(vec![0.0; n]);
    let f = |theta: f64, x: &[f64], out: &mut [f64], evals: &mut usize| {
        super::crank_angle::theta_form_rhs(engine, env, &modes.borrow(), theta, x, &mut buf.borrow_mut(), out);
        *evals += 1;
    };
    let theta0 = y0[ti];
    let mut theta = theta0;
    let mut x = y0.to_vec();
    x[ti] = t0;
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut evals = 0usize;
    // One classical RK4 step of dθ = dh from (θ, x0) into `x`.
    let mut rk4 = |theta: f64, x0: &[f64], dh: f64, x: &mut [f64], evals: &mut usize| {
        f(theta, x0, &mut k1, evals);
        for i in 0..n {
            tmp[i] = x0[i] + 0.5 * dh * k1[i];
        }
        f(theta + 0.5 * dh, &tmp, &mut k2, evals);
        for i in 0..n {
            tmp[i] = x0[i] + 0.5 * dh * k2[i];
        }
        f(theta + 0.5 * dh, &tmp, &mut k3, evals);
        for i in 0..n {
            tmp[i] = x0[i] + dh * k3[i];
        }
        f(theta + dh, &tmp, &mut k4, evals);
        for i in 0..n {
            x[i] = x0[i] + dh / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    };
    let mut grid_index: u64 = 0;
    let result = loop {
        let t_now = x[ti];
        if driver.finished(t_now) {
            break Ok(());
        }
        // Next grid point and next event: the step ends at whichever comes first.
        let mut next_grid = theta0 + (grid_index + 1) as f64 * h;
        while next_grid <= theta + 1e-12 {
            grid_index += 1;
            next_grid = theta0 + (grid_index + 1) as f64 * h;
        }
        let th_event = modes.borrow().theta_next();
        let mut th_end = if locate_events { next_grid.min(th_event) } else { next_grid };
        let mut dh = th_end - theta;
        // The driver's next time stop, asked before the step changes its bookkeeping.
        let time_stop = driver.next_stop(t_now);
        let x0 = x.clone();
        rk4(theta, &x0, dh, &mut x, &mut evals);
        // Ignition inside the step: cut the step back to the crossing of the ignition function.
        let ignites = {
            let m = modes.borrow();
            let (g0, g1) = (m.ignition_function(engine, &x0), m.ignition_function(engine, &x));
            let crosses = g0 < 0.0 && g1 >= 0.0;
            if crosses && locate_events {
                dh *= crossing_fraction(g0, g1, |a| {
                    rk4(theta, &x0, a * dh, &mut x, &mut evals);
                    m.ignition_function(engine, &x)
                });
                th_end = theta + dh;
            }
            crosses
        };
        stats.steps += 1;
        // Observe the step with linear interpolation in θ (the legacy codes' output is the
        // step ends; the recorder's grid points fall on them when Δθ divides 1°).
        let (t0s, t1s) = (x0[ti], x[ti]);
        let th0 = theta;
        let mut interp = |t: f64| {
            let a = if t1s > t0s { ((t - t0s) / (t1s - t0s)).clamp(0.0, 1.0) } else { 1.0 };
            let mut y: Vec<f64> = x0.iter().zip(&x).map(|(p, q)| p + a * (q - p)).collect();
            y[ti] = th0 + a * dh;
            y
        };
        if let Err(e) = driver.observe(t0s, t1s, &mut interp) {
            break Err(e);
        }
        theta = th_end;
        let mut y = x.clone();
        y[ti] = theta;
        if !y.iter().all(|v| v.is_finite()) {
            let i = y.iter().position(|v| !v.is_finite());
            break Err(driver.failure(x[ti], &y, &vec![0.0; n], "the fixed-step state became non-finite".into(), i));
        }
        if ignites || th_event <= th_end + 1e-12 {
            stats.events += 1;
            if let Err(e) = driver.on_event(x[ti], &mut y) {
                break Err(e);
            }
        }
        if time_stop.is_some_and(|ts| ts <= x[ti] + 1e-9)
            && let Err(e) = driver.on_stop(x[ti], &mut y)
        {
            break Err(e);
        }
        let t_keep = x[ti];
        x.copy_from_slice(&y);
        x[ti] = t_keep;
    };
    stats.rhs_evals = evals;
    stats.wall_time_s = start.elapsed().as_secs_f64();
    (stats, result)
}

/// Fraction `a` ∈ (0, 1] of a step at which `g` crosses zero, given `g(0) = g0 < 0 ≤ g1 =
/// g(1)`; `g_at(a)` redoes the step to `a` and returns g there, and the last call is at the
/// returned fraction. Regula falsi with the Illinois modification (the end kept twice in a
/// row has its value halved, so it cannot stick); it stops at |g| < 1e-10. If it has not
/// converged and stands on the early side, it ends where g ≥ 0, so that the crossing is
/// never skipped.
fn crossing_fraction(g0: f64, g1: f64, mut g_at: impl FnMut(f64) -> f64) -> f64 {
    let (mut lo, mut hi, mut glo, mut ghi) = (0.0, 1.0, g0, g1);
    let (mut a, mut g) = (1.0, g1);
    // Which end the last trial replaced: -1 the early one, +1 the late one, 0 none yet.
    let mut last_side = 0;
    for _ in 0..60 {
        a = (lo - glo * (hi - lo) / (ghi - glo)).clamp(lo, hi);
        g = g_at(a);
        if g.abs() < 1e-10 {
            return a;
        }
        if g < 0.0 {
            (lo, glo) = (a, g);
            if last_side == -1 {
                ghi *= 0.5;
            }
            last_side = -1;
        } else {
            (hi, ghi) = (a, g);
            if last_side == 1 {
                glo *= 0.5;
            }
            last_side = 1;
        }
    }
    if g < -1e-6 {
        g_at(hi);
        return hi;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::crossing_fraction;

    #[test]
    fn crossing_fraction_finds_the_zero_and_ends_on_it() {
        // Linear: found at once.
        let mut last = f64::NAN;
        let a = crossing_fraction(-0.3, 0.7, |a| {
            last = a;
            a - 0.3
        });
        assert!((a - 0.3).abs() < 1e-12 && last == a);
        // Steep and curved (the delay integral near ignition): within 1e-10 in g.
        let g = |a: f64| (8.0 * a).exp() - 20.0;
        let mut trials = 0;
        let a = crossing_fraction(g(0.0), g(1.0), |a| {
            trials += 1;
            g(a)
        });
        assert!(g(a).abs() < 1e-10, "g({a}) = {}", g(a));
        assert!(trials <= 15, "{trials} trials");
    }
}
