//! Crank angle as the independent variable (the alternative to time), for measuring the
//! choice. The state vector keeps its layout, but the `crank.theta` slot holds the time t
//! and every rate is divided by ω: dy/dθ = f(t, y)/ω, dt/dθ = 1/ω. All crank events are
//! then exact stop times (no root finding); the driver's time stops (cycle boundaries of the
//! steady search, end of the transient) become a root on the time slot, and ignition (the
//! delay integrals reaching 1) a second root. The driver sees
//! time-layout states, so the simulation logic is shared with the time formulation.
//!
//! Limitation: the explicit time dependence of the schedules (load lever, governor lever)
//! is not differentiated in J·v here (they are piecewise linear in t); in the time
//! formulation it does not enter the Jacobian at all.

use super::{Driver, SolverOptions, SolverStats, observe_failed};
use crate::engine::{Engine, Environment, Modes};
use crate::error::SimError;
use crate::scalar::{Dual64, DualNum};
use diffsol::{
    FaerSparseLU, FaerSparseMat, OdeBuilder, OdeEquations, OdeSolverMethod, OdeSolverStopReason, Op, Vector,
};
use std::cell::{Cell, RefCell};
use std::time::Instant;

/// Integrate with crank angle as the independent variable (BDF, sparse LU).
pub fn integrate_crank_angle(
    engine: &Engine,
    env: &Environment,
    modes: &RefCell<Modes>,
    t0: f64,
    y0: &[f64],
    opts: &SolverOptions,
    driver: &mut dyn Driver,
) -> (SolverStats, Result<(), SimError>) {
    let n = y0.len();
    let start = Instant::now();
    let ti = engine.layout.crank;
    let wi = engine.layout.crank + 1;
    // Absolute tolerance of the time slot: a fraction of a cycle's duration.
    let mut atol: Vec<f64> = engine.layout.nominal.iter().map(|v| v * opts.atol).collect();
    atol[ti] = 0.1 * opts.atol;
    let theta0 = y0[ti];
    let mut x0 = y0.to_vec();
    x0[ti] = t0;
    let buf = RefCell::new(vec![0.0; n]);
    let bufx = RefCell::new(vec![Dual64::from(0.0); n]);
    let bufy = RefCell::new(vec![Dual64::from(0.0); n]);
    let non_finite = Cell::new(None::<usize>);
    let time_stop = Cell::new(f64::INFINITY);
    let rhs = |x: &[f64], _p: &[f64], th: f64, dy: &mut [f64]| {
        theta_form_rhs(engine, env, &modes.borrow(), th, x, &mut buf.borrow_mut(), dy);
        if non_finite.get().is_none()
            && let Some(i) = dy.iter().position(|v| !v.is_finite())
        {
            non_finite.set(Some(i));
        }
    };
    let jac_v = |x: &[f64], _p: &[f64], th: f64, v: &[f64], out: &mut [f64]| {
        let (mut xd, mut yd) = (bufx.borrow_mut(), bufy.borrow_mut());
        for i in 0..n {
            xd[i] = Dual64::new(x[i], v[i]);
        }
        xd[ti] = Dual64::from(th);
        engine.rhs(env, &modes.borrow(), x[ti], &xd, &mut yd);
        let w = xd[wi];
        for i in 0..n {
            out[i] = (yd[i] / w).eps;
        }
        out[ti] = (w.recip()).eps;
    };
    // Root 0: the driver's next time stop; root 1: ignition (the delay integrals).
    let root = |x: &[f64], _p: &[f64], _th: f64, g: &mut [f64]| {
        g[0] = x[ti] - time_stop.get();
        g[1] = modes.borrow().ignition_function(engine, x);
    };
    let mut stats = SolverStats {
        method: format!("{}_sparse_crank_angle", opts.method.name()),
        rtol: opts.rtol,
        atol: opts.atol,
        ..Default::default()
    };
    let saved = modes.borrow().clone();
    modes.borrow_mut().all_on();
    let built = OdeBuilder::<FaerSparseMat<f64>>::new()
        .t0(theta0)
        .rtol(opts.rtol)
        .atol(atol)
        .rhs_implicit(&rhs, &jac_v)
        .init(move |_p, _t, y| y.copy_from_slice(&x0), n)
        .root(&root, 2)
        .build();
    *modes.borrow_mut() = saved;
    let result = match built {
        Err(e) => Err(driver.failure(t0, y0, &vec![0.0; n], e.to_string(), None)),
        Ok(mut problem) => {
            problem.ode_options.max_number_timesteps = usize::MAX / 2;
            // The time slot's scale: a tenth of a second, as its absolute tolerance.
            let mut scale = engine.layout.nominal.clone();
            scale[ti] = 0.1;
            let lu_scales = super::static_lu::ScaleGuard::set(&scale);
            macro_rules! bdf_with {
                ($lu:ty) => {
                    match problem.bdf::<$lu>() {
                        Ok(mut s) => {
                            drive(&mut s, engine, env, modes, driver, &mut stats, &non_finite, &time_stop, &rhs)
                        }
                        Err(e) => Err(driver.failure(t0, y0, &vec![0.0; n], e.to_string(), None)),
                    }
                };
            }
            let r = if opts.linear_algebra == super::LinearAlgebra::SparseFaer {
                bdf_with!(FaerSparseLU<f64>)
            } else {
                bdf_with!(super::static_lu::StaticPivotLu)
            };
            stats.lu_pivot_fallbacks = lu_scales.fallbacks();
            let ops = problem.eqn.rhs().statistics();
            stats.rhs_evals = ops.number_of_calls;
            stats.jac_v_evals = ops.number_of_jac_muls;
            stats.jacobian_evals = ops.number_of_matrix_evals;
            r
        }
    };
    stats.wall_time_s = start.elapsed().as_secs_f64();
    (stats, result)
}

/// The right-hand side in closure form: (x, p, θ, dx/dθ).
type RhsFn<'f> = dyn Fn(&[f64], &[f64], f64, &mut [f64]) + 'f;

/// The right-hand side in crank-angle form at crank angle θ \[rad\]: dx/dθ = f(t, y)/ω with
/// dt/dθ = 1/ω in the crank slot, where `x` holds the time t in that slot. `buf` is scratch
/// of the state's length. Shared by the BDF crank-angle drive and the fixed-step scheme.
pub fn theta_form_rhs(
    engine: &Engine,
    env: &Environment,
    modes: &Modes,
    theta: f64,
    x: &[f64],
    buf: &mut [f64],
    out: &mut [f64],
) {
    let ti = engine.layout.crank;
    buf.copy_from_slice(x);
    buf[ti] = theta;
    engine.rhs(env, modes, x[ti], buf, out);
    let w = buf[ti + 1];
    for d in out.iter_mut() {
        *d /= w;
    }
    out[ti] = 1.0 / w;
}

/// θ-layout state x (time in the crank slot) at crank angle θ → time-layout y.
fn to_time_layout(x: &[f64], theta: f64, ti: usize) -> Vec<f64> {
    let mut y = x.to_vec();
    y[ti] = theta;
    y
}

#[allow(clippy::too_many_arguments)]
fn drive<'a, Eqn, S>(
    solver: &mut S,
    engine: &Engine,
    _env: &Environment,
    modes: &RefCell<Modes>,
    driver: &mut dyn Driver,
    stats: &mut SolverStats,
    non_finite: &Cell<Option<usize>>,
    time_stop: &Cell<f64>,
    rhs: &RhsFn<'_>,
) -> Result<(), SimError>
where
    Eqn: OdeEquations<T = f64> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    let n = engine.layout.n;
    let ti = engine.layout.crank;
    let wi = ti + 1;
    let mut dx = vec![0.0; n];
    let fail = |solver: &S, msg: String, driver: &dyn Driver| {
        let st = solver.state();
        let t = st.y.get_index(ti);
        let y = to_time_layout(&st.y.clone_as_vec(), st.t, ti);
        driver.failure(t, &y, &vec![0.0; n], msg, non_finite.get())
    };
    // Re-arm after every change: next crank event as a stop time, next driver stop as a root.
    let rearm = |solver: &mut S, driver: &dyn Driver| -> Result<(), String> {
        let st = solver.state();
        let (th, t) = (st.t, st.y.get_index(ti));
        time_stop.set(driver.next_stop(t).unwrap_or(f64::INFINITY));
        let th_next = modes.borrow().theta_next();
        if th_next > th { solver.set_stop_time(th_next).map_err(|e| e.to_string()) } else { Ok(()) }
    };
    if let Err(e) = rearm(solver, driver) {
        return Err(fail(solver, e, driver));
    }
    let mut th_prev = solver.state().t;
    let result = loop {
        let t_now = solver.state().y.get_index(ti);
        if driver.finished(t_now) {
            break Ok(());
        }
        let reason = match solver.step() {
            Ok(r) => r,
            Err(e) => break Err(fail(solver, e.to_string(), driver)),
        };
        // Observe (θ_prev, θ_end] in time: interpolate θ for a requested t by Newton on the
        // time slot of the interpolant.
        let th_end = match reason {
            OdeSolverStopReason::RootFound(th_r, _) => th_r,
            _ => solver.state().t,
        };
        let failed = RefCell::new(None::<String>);
        {
            let x0 = solver.interpolate(th_prev).map(|v| v.clone_as_vec());
            let x1 = solver.interpolate(th_end).map(|v| v.clone_as_vec());
            let (Ok(x0), Ok(x1)) = (x0, x1) else { break Err(fail(solver, "interpolation failed".into(), driver)) };
            let (t0, t1) = (x0[ti], x1[ti]);
            let mut interp = |t: f64| {
                let mut th = if t1 > t0 { th_prev + (t - t0) / (t1 - t0) * (th_end - th_prev) } else { th_end };
                let mut x = x1.clone();
                for _ in 0..4 {
                    th = th.clamp(th_prev, th_end);
                    match solver.interpolate(th) {
                        Ok(v) => x = v.clone_as_vec(),
                        Err(e) => {
                            failed.borrow_mut().get_or_insert(e.to_string());
                            break;
                        }
                    }
                    let d = (t - x[ti]) * x[wi];
                    th += d;
                    if d.abs() < 1e-13 {
                        break;
                    }
                }
                to_time_layout(&x, th.clamp(th_prev, th_end), ti)
            };
            if let Err(e) = driver.observe(t0, t1, &mut interp) {
                break Err(e);
            }
        }
        if let Some(msg) = observe_failed(failed) {
            break Err(fail(solver, msg, driver));
        }
        match reason {
            OdeSolverStopReason::InternalTimestep => {}
            OdeSolverStopReason::TstopReached | OdeSolverStopReason::RootFound(..) => {
                let is_root = matches!(reason, OdeSolverStopReason::RootFound(..));
                let is_time_stop = matches!(reason, OdeSolverStopReason::RootFound(_, 0));
                if is_root && let Err(e) = solver.state_mut_back(th_end) {
                    break Err(fail(solver, e.to_string(), driver));
                }
                let st = solver.state();
                let (th, mut y) = (st.t, to_time_layout(&st.y.clone_as_vec(), st.t, ti));
                let t = st.y.get_index(ti);
                let r = if is_time_stop {
                    driver.on_stop(t, &mut y)
                } else {
                    stats.events += 1;
                    driver.on_event(t, &mut y)
                };
                if let Err(e) = r {
                    break Err(e);
                }
                let mut x = y.clone();
                x[ti] = t;
                rhs(&x, &[], th, &mut dx);
                let stm = solver.state_mut();
                let ctx = stm.y.context().clone();
                stm.y.copy_from(&Eqn::V::from_slice(&x, ctx.clone()));
                stm.dy.copy_from(&Eqn::V::from_slice(&dx, ctx));
                if let Err(e) = rearm(solver, driver) {
                    break Err(fail(solver, e, driver));
                }
            }
        }
        th_prev = th_end;
    };
    stats.record(solver.get_statistics());
    result
}
