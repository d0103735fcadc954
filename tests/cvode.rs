//! SUNDIALS CVODE (BDF + KLU) on the engine model: it converges to the diffsol reference as
//! rtol tightens, locates every crank event once, conserves mass and energy, reports the same
//! statistics as the diffsol methods, and is reproducible. Only in a build with the `cvode`
//! feature (`cargo test --release --features cvode --test cvode`; `.ci/run` runs it).
#![cfg(feature = "cvode")]

mod common;

use dieselsim::config;
use dieselsim::sim::Simulation;
use dieselsim::sim::study::{StudyCase, monotone, rows, run_cases};
use dieselsim::solver::Method;

fn short(duration_s: f64) -> Simulation {
    let m = config::load_model(&common::repo_file("models/mwm_tbrhs518s.json")).expect("model");
    let mut s = config::load_scenario(&common::repo_file("scenarios/load_10_75_1180rpm.json")).expect("scenario");
    s.duration_s = duration_s;
    Simulation::new(&m, &s, Some(&common::repo_file("models"))).expect("simulation")
}

fn case(method: Method, rtol: f64) -> StudyCase {
    StudyCase { method, rtol, step_deg: 0.0 }
}

#[test]
fn cvode_converges_to_the_diffsol_reference_and_locates_every_event_once() {
    let mut sim = short(1.0);
    let reference = run_cases(&sim, &[case(Method::Bdf, 1e-10)], 1).remove(0);
    assert!(reference.error.is_none(), "{:?}", reference.error);
    sim.start = reference.start.clone();
    let cases: Vec<StudyCase> = [1e-4, 1e-5, 1e-6, 1e-7].iter().map(|&r| case(Method::Cvode, r)).collect();
    let runs = run_cases(&sim, &cases, 2);
    let table = rows(&cases, &runs, &reference);
    for (r, run) in table.iter().zip(&runs) {
        println!(
            "{:<18} speed err {:.3e} rpm, pmax err {:.3e} bar, event err {:.1e} deg, steps {}, rejected {}, rhs {}, \
             jac {}, LU {}, events {}, mass {:.1e}, energy {:.1e}",
            r.label,
            r.errors.speed_rpm,
            r.errors.pmax_bar,
            r.errors.event_deg,
            r.steps,
            r.rejected_steps,
            r.rhs_evals,
            r.jacobian_evals,
            r.lu_factorizations,
            r.transient_events,
            run.mass_rel_error,
            run.energy_rel_error
        );
        assert!(r.error.is_none(), "{}: {:?}", r.label, r.error);
        // No crank event missed or duplicated.
        assert_eq!(r.transient_events, reference.transient_events, "{}", r.label);
        // The same statistics as the diffsol methods, all filled in.
        assert!(r.steps > 0 && r.rhs_evals > r.steps && r.jacobian_evals > 0 && r.lu_factorizations > 0, "{}", r.label);
        assert!(run.stats.nonlinear_iterations >= r.steps, "{}", r.label);
        // The balances are linear invariants of the equations, which BDF keeps to round-off
        // when the Newton matrix is the Jacobian (measured ≤ 3e-14 at every rtol).
        assert!(run.mass_rel_error.abs() < 1e-10, "{}: mass {:e}", r.label, run.mass_rel_error);
        assert!(run.energy_rel_error < 1e-10, "{}: energy {:e}", r.label, run.energy_rel_error);
    }
    assert!(monotone(&table, Method::Cvode, 1e-6), "CVODE error not monotone in rtol");
    // At rtol 1e-7 CVODE agrees with diffsol's rtol 1e-10 run to well inside the issue's
    // matched-accuracy bar (0.1 rpm per-cycle speed, 0.1 bar per-cylinder max pressure).
    let tight = &table[3];
    assert!(tight.errors.speed_rpm < 0.01, "speed error {:e} rpm", tight.errors.speed_rpm);
    assert!(tight.errors.pmax_bar < 0.01, "pmax error {:e} bar", tight.errors.pmax_bar);
    // Event angles located within the solution's error.
    assert!(tight.errors.event_deg < 1e-3, "event angle error {:e} deg", tight.errors.event_deg);
}

#[test]
fn cvode_runs_are_reproducible_bit_for_bit_serial_and_parallel() {
    let sim = short(0.3);
    let cases = [case(Method::Cvode, 1e-6), case(Method::Cvode, 1e-6)];
    let par = run_cases(&sim, &cases, 2);
    let ser = run_cases(&sim, &cases[..1], 1);
    for r in par.iter().chain(&ser) {
        assert!(r.error.is_none(), "{:?}", r.error);
    }
    let bits = |r: &dieselsim::sim::RunResult| -> Vec<u64> {
        r.cycles
            .iter()
            .flat_map(|c| {
                [c.speed_rpm, c.boost_bar, c.tc_speed_rpm, c.imep_bar].into_iter().chain(c.pmax_bar.iter().copied())
            })
            .map(f64::to_bits)
            .collect()
    };
    assert!(!par[0].cycles.is_empty());
    assert_eq!(bits(&par[0]), bits(&par[1]));
    assert_eq!(bits(&par[0]), bits(&ser[0]));
    assert_eq!(par[0].stats.steps, ser[0].stats.steps);
}
