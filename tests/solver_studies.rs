//! Solver studies on a short transient: the reference's error estimate bounds the distance
//! to an even tighter run; BDF's error falls monotonically as rtol tightens; the fixed-step
//! scheme converges as its step shrinks; parallel runs equal serial ones.

mod common;

use dieselsim::config;
use dieselsim::sim::reference::reference;
use dieselsim::sim::study::{StudyCase, compare, monotone, monotone_by_channel, rows, run_cases};
use dieselsim::sim::{Simulation, output};
use dieselsim::solver::Method;
use dieselsim::solver::sparsity::{probe_columns, probe_jac_v};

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
    // Not only speed: per-cylinder peak pressure, imep and the per-°CA pressure fall too.
    let by_channel = monotone_by_channel(&table, Method::Bdf);
    println!("BDF monotone by channel: {by_channel:?}");
    for ch in ["speed_rpm", "pmax_bar", "imep_bar", "p_cyl_bar"] {
        assert!(by_channel[ch], "BDF {ch} error not monotone in rtol: {by_channel:?}");
    }
    // Event angles (crank events and ignitions, per cylinder and kind) are located within the
    // solution's error: their error against the reference shrinks with the tolerance.
    let ev = |label: &str| table.iter().find(|r| r.label == label).map(|r| r.errors.event_deg).unwrap();
    let (e4, e7) = (ev("bdf rtol 1e-4"), ev("bdf rtol 1e-7"));
    println!("BDF event-angle error: rtol 1e-4 {e4:.2e} °CA, 1e-7 {e7:.2e} °CA");
    assert!(e7 < 0.1 * e4 && e7 < 1e-3, "event angles: {e4:e} °CA at rtol 1e-4, {e7:e} °CA at 1e-7");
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

/// The classic codes' march (`rk4_grid`: events at the grid point after them) converges only
/// to first order in the step, because each event is late by up to one step, while the same
/// RK4 with its events located is far more accurate at the same step.
#[test]
fn grid_event_rk4_is_first_order_and_its_events_late_by_up_to_a_step() {
    let mut sim = short(0.5);
    let reference = run_cases(&sim, &[StudyCase { method: Method::Bdf, rtol: 1e-10, step_deg: 0.0 }], 1).remove(0);
    sim.start = reference.start.clone();
    let steps = [1.0, 0.5, 0.25];
    let mut cases: Vec<StudyCase> =
        steps.iter().map(|&s| StudyCase { method: Method::Rk4Grid, rtol: 0.0, step_deg: s }).collect();
    cases.push(StudyCase { method: Method::Rk4Fixed, rtol: 0.0, step_deg: 0.25 });
    let runs = run_cases(&sim, &cases, 2);
    let table = rows(&cases, &runs, &reference);
    for r in &table {
        println!(
            "{:<20} speed err {:.3e} rpm, pmax err {:.3e} bar, event err {:.3e} °CA, events {}",
            r.label, r.errors.speed_rpm, r.errors.pmax_bar, r.errors.event_deg, r.transient_events
        );
        assert!(r.error.is_none(), "{}: {:?}", r.label, r.error);
    }
    assert!(monotone(&table, Method::Rk4Grid, 1e-6), "grid-event RK4 error not monotone in the step");
    for (r, &step) in table.iter().zip(&steps) {
        // Late by a sizeable part of a step (not located), and by at most two: a crank event
        // by up to one, an ignition by up to one more after its late SOI.
        assert!(r.errors.event_deg <= 2.0 * step && r.errors.event_deg > 0.3 * step, "{}", r.label);
    }
    // First order: halving the step about halves the pressure error (fourth order would
    // divide it by 16).
    let p: Vec<f64> = table.iter().take(3).map(|r| r.errors.pmax_bar).collect();
    for w in p.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 1.2 && ratio < 4.0, "pmax error ratio per halving {ratio} ({p:?})");
    }
    let located = &table[3];
    assert!(located.errors.pmax_bar < 0.1 * table[2].errors.pmax_bar, "located {:e}", located.errors.pmax_bar);
}

/// The sparsity pattern as the solvers probe it (`solver::sparsity`), as (row, column) pairs.
fn probed_pattern(sim: &Simulation, modes: &dieselsim::engine::Modes, t: f64, y: &[f64]) -> Vec<(usize, usize)> {
    let cols = probe_columns(y.len(), |v, out| probe_jac_v(&sim.engine, &sim.env, modes, t, y, v, out));
    cols.iter().enumerate().flat_map(|(j, rows)| rows.iter().map(move |&i| (i, j))).collect()
}

#[test]
fn jacobian_pattern_does_not_depend_on_the_probe_state_and_saved_starts_conserve() {
    // Probed at the steady search's first guess and at the transient's start (a cycle
    // boundary with other valves, flows and ignition states), the pattern must be the same:
    // with one-point probing the two differed by 57 entries, and runs from a saved start
    // closed mass and energy only to the tolerance.
    let mut sim = short(0.4);
    let first = run_cases(&sim, &[StudyCase { method: Method::Bdf, rtol: 1e-6, step_deg: 0.0 }], 1).remove(0);
    let st = first.start.clone().expect("start state");
    let mut all_on = st.modes.clone();
    all_on.all_on();
    let at_guess = probed_pattern(&sim, &all_on, 0.0, &sim.initial_guess());
    let at_start = probed_pattern(&sim, &all_on, st.t, &st.y);
    println!("pattern: {} entries at the first guess, {} at the start", at_guess.len(), at_start.len());
    assert_eq!(at_guess, at_start);
    // A loose run from the saved start closes its balances to round-off, as the Newton
    // matrix is the Jacobian.
    sim.start = Some(st);
    let r = run_cases(&sim, &[StudyCase { method: Method::Bdf, rtol: 1e-4, step_deg: 0.0 }], 1).remove(0);
    assert!(r.error.is_none(), "{:?}", r.error);
    println!("from the saved start at rtol 1e-4: mass {:.1e}, energy {:.1e}", r.mass_rel_error, r.energy_rel_error);
    assert!(r.mass_rel_error.abs() < 1e-10 && r.energy_rel_error < 1e-10);
}

#[test]
fn fixed_pivot_lu_agrees_with_faers_lu_and_keeps_its_pivots_on_the_mwm() {
    // The default sparse LU fixes its pivot order once per run (solver::static_lu); faer's
    // LU re-pivots every time. Same steps, round-off-level differences: a wrong factor would
    // show as failed Newton iterations or differences of the order of the tolerance.
    let mut sim = short(0.5);
    let fixed = sim.run();
    sim.solver.linear_algebra = dieselsim::solver::LinearAlgebra::SparseFaer;
    let faer = sim.run();
    assert!(fixed.stats.lu_factorizations > 100, "{:?}", fixed.stats);
    assert_eq!(fixed.stats.lu_pivot_fallbacks, 0, "the scaled diagonal pivots should hold on the MWM");
    assert_eq!(fixed.cycles.len(), faer.cycles.len());
    let mut worst = (0.0_f64, 0.0_f64);
    for (a, b) in fixed.cycles.iter().zip(&faer.cycles) {
        worst.0 = worst.0.max((a.speed_rpm - b.speed_rpm).abs());
        for (pa, pb) in a.pmax_bar.iter().zip(&b.pmax_bar) {
            worst.1 = worst.1.max((pa - pb).abs());
        }
    }
    println!("fixed-pivot vs faer LU: speed {:.1e} rpm, pmax {:.1e} bar", worst.0, worst.1);
    assert!(worst.0 < 1e-4 && worst.1 < 1e-3, "{worst:?}");
    assert!(fixed.mass_rel_error.abs() < 1e-12 && fixed.energy_rel_error < 1e-11);
}

/// The scaling study on 1- and 2-cylinder engines (2 steady cycles, one run each): every
/// accepted step is counted once, near a firing or not, for every case; a BDF firing takes
/// tens of steps (the premixed burn alone is 0.1–0.2 °CA steps over about 5 °CA), an RK4
/// firing its 20 steps of 1 °CA and a few cut short at events; every case's cycles are
/// within 0.1 bar (max pressure) and 0.05 bar (imep) of the BDF sparse run's.
#[test]
fn scaling_study_splits_the_steps_into_firings_and_the_rest() {
    let m = config::default_model();
    let s = config::default_scenario();
    let dir = std::env::temp_dir().join(format!("dieselsim_scaling_{}", std::process::id()));
    let text = dieselsim::sim::study::scaling_study(&m, &s, None, &[1, 2], 2, 1, &dir).unwrap();
    println!("{text}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("scaling.json")).unwrap()).unwrap();
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2 * dieselsim::sim::study::SCALING_CASES.len());
    for r in rows {
        let f = |k: &str| r[k].as_f64().unwrap();
        let (n, cycles) = (f("cylinders"), f("cycles"));
        let total = f("steps_per_cycle") * cycles;
        let split = f("steps_per_firing") * n * cycles + f("other_steps_per_cycle") * cycles;
        assert!((total - split).abs() < 1e-9 * total, "{r}");
        match r["method"].as_str().unwrap() {
            "bdf" => assert!(f("steps_per_firing") > 20.0, "{r}"),
            // 1 °CA steps over the 20 °CA window, plus the steps cut short at its events
            "rk4_fixed" => assert!((20.0..26.0).contains(&f("steps_per_firing")), "{r}"),
            _ => {}
        }
        // every case is compared with the BDF sparse run at the accuracy the bar asks for
        assert!(f("imep_diff_vs_bdf_bar") < 0.05 && f("pmax_diff_vs_bdf_bar") < 0.1, "{r}");
        if r["case"] == "bdf sparse" {
            assert_eq!(f("pmax_diff_vs_bdf_bar"), 0.0);
        }
    }
    let ratios = &j["per_cylinder_cost_ratio_16_over_6"];
    assert_eq!(ratios.as_object().unwrap().len(), dieselsim::sim::study::SCALING_CASES.len());
    assert!(ratios["bdf sparse"].is_null(), "no 6- and 16-cylinder runs here: {ratios}");
    let _ = std::fs::remove_dir_all(&dir);
}
