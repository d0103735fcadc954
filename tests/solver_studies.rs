//! Solver studies on a short transient: the reference's error estimate bounds the distance
//! to an even tighter run; BDF's error falls monotonically as rtol tightens; the fixed-step
//! scheme converges as its step shrinks; parallel runs equal serial ones.

mod common;

use dieselsim::config;
use dieselsim::sim::reference::reference;
use dieselsim::sim::study::{StudyCase, compare, monotone, rows, run_cases};
use dieselsim::sim::{Simulation, output};
use dieselsim::solver::Method;

fn short(duration_s: f64) -> Simulation {
    let m = config::load_model(&common::repo_file("models/mwm_tbrhs518s.json")).expect("model");
    let mut s = config::load_scenario(&common::repo_file("scenarios/load_10_75_1180rpm.json")).expect("scenario");
    s.duration_s = duration_s;
    Simulation::new(&m, &s, Some(&common::repo_file("models"))).expect("simulation")
}

#[test]
fn reference_error_estimate_bounds_the_distance_to_a_tighter_run() {
    let mut sim = short(1.0);
    // A common start for all three runs (the estimate is about the transient's integration).
    let start = run_cases(&sim, &[StudyCase { method: Method::Bdf, rtol: 1e-9, step_deg: 0.0 }], 1).remove(0);
    sim.start = start.start.clone();
    let r = reference(&sim, 1e-7).expect("reference runs");
    let tighter = run_cases(&sim, &[StudyCase { method: Method::Bdf, rtol: 1e-10, step_deg: 0.0 }], 1).remove(0);
    assert!(tighter.error.is_none());
    assert_eq!(r.run.cycles.len(), tighter.cycles.len());
    let mut worst_ratio: f64 = 0.0;
    for ((a, b), e) in r.run.cycles.iter().zip(&tighter.cycles).zip(&r.estimate) {
        let pairs = [
            ((a.speed_rpm - b.speed_rpm).abs(), e.speed_rpm),
            ((a.boost_bar - b.boost_bar).abs(), e.boost_bar),
            ((a.tc_speed_rpm - b.tc_speed_rpm).abs(), e.tc_speed_rpm),
            ((a.imep_bar - b.imep_bar).abs(), e.imep_bar),
        ];
        for (k, (diff, bound)) in pairs.iter().enumerate() {
            assert!(diff <= bound, "cycle {} channel {k}: true error {diff:e} above the estimate {bound:e}", a.cycle);
            worst_ratio = worst_ratio.max(diff / bound);
        }
        for ((p, q), bound) in a.pmax_bar.iter().zip(&b.pmax_bar).zip(&e.pmax_bar) {
            assert!((p - q).abs() <= *bound, "cycle {} pmax: {:e} above {:e}", a.cycle, (p - q).abs(), bound);
        }
    }
    println!(
        "reference rtol 1e-7: worst (true error)/(estimate) = {worst_ratio:.3}; max speed estimate {:.2e} rpm",
        r.max_estimate.speed_rpm
    );
}

#[test]
fn bdf_error_falls_monotonically_with_rtol_and_rk4_with_the_step() {
    let mut sim = short(1.0);
    let reference = run_cases(&sim, &[StudyCase { method: Method::Bdf, rtol: 1e-10, step_deg: 0.0 }], 1).remove(0);
    sim.start = reference.start.clone();
    let mut cases: Vec<StudyCase> =
        [1e-4, 1e-5, 1e-6, 1e-7].iter().map(|&r| StudyCase { method: Method::Bdf, rtol: r, step_deg: 0.0 }).collect();
    cases.extend([2.0, 1.0, 0.5, 0.2].iter().map(|&s| StudyCase { method: Method::Rk4Fixed, rtol: 0.0, step_deg: s }));
    let runs = run_cases(&sim, &cases, 2);
    let table = rows(&cases, &runs, &reference);
    for r in &table {
        println!(
            "{:<20} speed err {:.3e} rpm, pmax err {:.3e} bar, events {}",
            r.label, r.errors.speed_rpm, r.errors.pmax_bar, r.transient_events
        );
        assert!(r.error.is_none(), "{}: {:?}", r.label, r.error);
        // No event missed or duplicated.
        assert_eq!(r.transient_events, reference.transient_events, "{}", r.label);
    }
    assert!(monotone(&table, Method::Bdf, 1e-6), "BDF error not monotone in rtol");
    let svg = std::env::temp_dir().join(format!("dieselsim_wp_{}.svg", std::process::id()));
    dieselsim::sim::plot::work_precision_svg(&table, true, &svg).expect("plot");
    let text = std::fs::read_to_string(&svg).expect("svg written");
    assert!(text.starts_with("<svg") && text.contains("bdf") && text.contains("rk4_fixed"));
    let _ = std::fs::remove_file(&svg);
    assert!(monotone(&table, Method::Rk4Fixed, 1e-6), "RK4 error not monotone in the step");
    // Parallel equals serial.
    let serial = run_cases(&sim, &cases[..2], 1);
    for (a, b) in serial.iter().zip(&runs[..2]) {
        assert_eq!(output::cycles_csv(&sim, a), output::cycles_csv(&sim, b));
        assert_eq!(compare(a, b).speed_rpm, 0.0);
    }
}
