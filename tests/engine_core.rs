//! The engine core: exact Jacobian-vector products, crank-angle events, steady states,
//! conservation, determinism and the failure path. Release mode (`cargo test --release`).

mod common;

use dieselsim::config::{self, ModelConfig, ScenarioConfig};
use dieselsim::engine::Modes;
use dieselsim::engine::events::EventKind;
use dieselsim::error::SimError;
use dieselsim::scalar::Dual64;
use dieselsim::sim::{Simulation, output};
use std::collections::HashMap;

fn default_inputs() -> (ModelConfig, ScenarioConfig) {
    let m = config::load_model(&common::repo_file("models/mwm_tbrhs518s.json")).expect("model loads");
    let s = config::load_scenario(&common::repo_file("scenarios/load_10_75_1180rpm.json")).expect("scenario loads");
    (m, s)
}

fn simulation(m: &ModelConfig, s: &ScenarioConfig) -> Simulation {
    Simulation::new(m, s, Some(&common::repo_file("models"))).expect("simulation builds")
}

/// A short version of the default transient (load step at 0.2 s, 1.5 s long).
fn short_scenario() -> ScenarioConfig {
    let (_, mut s) = default_inputs();
    s.duration_s = 1.5;
    s
}

#[test]
fn jacobian_vector_product_matches_central_differences() {
    let (m, s) = default_inputs();
    let sim = simulation(&m, &s);
    let e = &sim.engine;
    // The initial guess has equal pressures in manifold and cylinders, i.e. it sits exactly on
    // the flow-reversal kink of every valve; perturb it so the comparison is at a smooth point.
    let y: Vec<f64> =
        sim.initial_guess().iter().enumerate().map(|(i, v)| v * (1.0 + 0.03 * (i as f64 * 1.7).sin())).collect();
    let mut y = y;
    for &o in &e.layout.cyl {
        // Mid-combustion fuel states, away from the zero-mass kinks of the burn laws.
        y[o + dieselsim::engine::layout::cyl::F_INJ] = 8e-5;
        y[o + dieselsim::engine::layout::cyl::F_PREP] = 5e-5;
        y[o + dieselsim::engine::layout::cyl::F_BURN] = 2e-5;
        y[o + dieselsim::engine::layout::cyl::IGN] = 1.05;
    }
    let n = y.len();
    // Every mode on so that valves, throat, injection and combustion all contribute.
    let mut modes = Modes::new(e, y[e.layout.crank]);
    modes.all_on();
    // all_on is the sparsity probe's setting: valves held half open at a fixed lift. Here the
    // valves are open through their modes, so the lift follows the crank angle.
    modes.probe_valves_open = false;
    modes.brake_ref_omega = sim.omega0;
    modes.brake_ref_torque = 1000.0;
    let mut worst: f64 = 0.0;
    for trial in 0..4 {
        // A deterministic direction with components of every state's own scale.
        let v: Vec<f64> =
            (0..n).map(|i| e.layout.nominal[i] * (((i * 7 + trial * 13) % 11) as f64 / 11.0 - 0.45)).collect();
        let yd: Vec<Dual64> = y.iter().zip(&v).map(|(a, b)| Dual64::new(*a, *b)).collect();
        let mut fd = vec![Dual64::from(0.0); n];
        e.rhs(&sim.env, &modes, 0.01, &yd, &mut fd);
        let jv: Vec<f64> = fd.iter().map(|d| d.eps).collect();
        let h = 1e-6;
        let yp: Vec<f64> = y.iter().zip(&v).map(|(a, b)| a + h * b).collect();
        let ym: Vec<f64> = y.iter().zip(&v).map(|(a, b)| a - h * b).collect();
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        e.rhs(&sim.env, &modes, 0.01, &yp, &mut fp);
        e.rhs(&sim.env, &modes, 0.01, &ym, &mut fm);
        for i in 0..n {
            let fdi = (fp[i] - fm[i]) / (2.0 * h);
            let scale = jv[i].abs().max(fdi.abs()).max(1e-9 * e.layout.nominal[i]);
            let rel = (jv[i] - fdi).abs() / scale;
            if rel > 1e-5 {
                panic!("J·v of {} differs from central FD: AD {} FD {} (rel {rel:.2e})", e.layout.names[i], jv[i], fdi);
            }
            worst = worst.max(rel);
        }
    }
    println!("J·v (num-dual) vs central FD: worst relative difference {worst:.2e}");
}

#[test]
fn events_fire_once_per_cycle_at_their_nominal_angles_at_constant_speed() {
    // 100 cycles of the steady search, where the dynamometer holds the speed exactly
    // constant, so every event angle is known exactly in advance.
    let (m, mut s) = default_inputs();
    s.initial.load_pct = 50.0;
    let mut sim = simulation(&m, &s);
    sim.steady.max_cycles = 100;
    sim.steady.tolerance = 0.0; // never "converged": run all 100 cycles
    let r = sim.steady_only();
    assert!(matches!(r.error, Some(SimError::NotSteady { cycles: 100, .. })), "expected 100 cycles, got {:?}", r.error);
    assert_eq!(r.steady_cycles.len(), 100);
    let e = &sim.engine;
    let theta_end = r.event_log.last().map(|ev| ev.located).unwrap_or(0.0);
    let mut counts: HashMap<(usize, EventKind), usize> = HashMap::new();
    let mut worst_deg: f64 = 0.0;
    for ev in &r.event_log {
        *counts.entry((ev.cylinder, ev.kind)).or_default() += 1;
        match ev.scheduled {
            Some(a) => worst_deg = worst_deg.max((ev.located - a).abs().to_degrees()),
            None => assert_eq!(ev.kind, EventKind::Ign, "a crank-angle event without a schedule"),
        }
    }
    // Events fired within the 100 cycles: each cylinder and kind once per 720°, ignition
    // included (every cylinder is fuelled at 50 % load).
    let cycles = (theta_end + std::f64::consts::PI) / (4.0 * std::f64::consts::PI);
    for k in 0..e.n_cyl {
        for kind in EventKind::CRANK.into_iter().chain([EventKind::Ign]) {
            let c = counts.get(&(k, kind)).copied().unwrap_or(0);
            assert!(
                (c as f64 - cycles).abs() <= 1.0,
                "cylinder {} {:?}: {c} events in {cycles:.2} cycles",
                k + 1,
                kind
            );
        }
    }
    // No duplicates: per cylinder and kind, located angles are 720° apart (± the EOI drift
    // from fuel changes).
    // The first cycle starts from the initial guess; there a delay integral can reach 1 only
    // late in the cycle (in cylinder 4, 18° before its second SOI, not near TDC).
    // Ignitions are checked from each cylinder's second SOI on.
    let mut by: HashMap<(usize, EventKind), Vec<f64>> = HashMap::new();
    let mut sois = vec![0; e.n_cyl];
    for ev in &r.event_log {
        if ev.kind == EventKind::Soi {
            sois[ev.cylinder] += 1;
        }
        if ev.kind != EventKind::Ign || sois[ev.cylinder] >= 2 {
            by.entry((ev.cylinder, ev.kind)).or_default().push(ev.located);
        }
    }
    for ((k, kind), v) in &by {
        for w in v.windows(2) {
            let gap = (w[1] - w[0]).to_degrees();
            assert!(gap > 600.0 && gap < 840.0, "cylinder {} {:?}: consecutive events {gap:.3}° apart", k + 1, kind);
        }
    }
    // Each ignition follows its cylinder's SOI by a delay of a few degrees.
    for k in 0..e.n_cyl {
        for ign in &by[&(k, EventKind::Ign)] {
            let soi = by[&(k, EventKind::Soi)].iter().copied().filter(|s| s < ign).fold(f64::NAN, f64::max);
            let delay = (ign - soi).to_degrees();
            assert!(delay > 0.5 && delay < 30.0, "cylinder {}: ignition {delay:.2}° after SOI", k + 1);
        }
    }
    println!("{} events in {cycles:.2} cycles; worst |located − nominal| = {worst_deg:.3e} °CA", r.event_log.len());
    assert!(worst_deg < 1e-6, "an event was located {worst_deg:e} °CA from its nominal angle");
}

#[test]
fn steady_states_converge_over_the_speed_and_load_range() {
    let (m, s) = default_inputs();
    let mut table = Vec::new();
    for speed in [1000.0, 1250.0, 1500.0] {
        for load in [10.0, 25.0, 50.0, 75.0, 100.0] {
            let mut sc = s.clone();
            sc.initial.speed_rpm = speed;
            sc.initial.load_pct = load;
            let sim = simulation(&m, &sc);
            let r = sim.steady_only();
            assert!(r.error.is_none(), "{speed} rpm {load} %: {:?}", r.error);
            let st = r.steady.expect("report");
            assert!(st.converged && st.last_change < sim.steady.tolerance);
            table.push((speed, load, st.cycles, st.net_torque_nm, st.boost_bar, st.tc_speed_rpm, st.rack_limited));
        }
    }
    println!("speed_rpm load_pct cycles net_torque_nm boost_bar tc_rpm rack_limited");
    for t in &table {
        println!("{} {} {} {:.0} {:.3} {:.0} {}", t.0, t.1, t.2, t.3, t.4, t.5, t.6);
    }
}

#[test]
fn twenty_second_transient_conserves_mass_and_energy_and_is_reproducible() {
    let (m, s) = default_inputs();
    assert_eq!(s.duration_s, 20.0);
    let sim = simulation(&m, &s);
    let a = sim.run();
    assert!(a.error.is_none(), "{:?}", a.error);
    println!(
        "20 s transient: {} cycles, mass rel error {:.2e}, worst per-cycle energy residual {:.2e} of the cycle's fuel energy, {} events",
        a.cycles.len(),
        a.mass_rel_error,
        a.energy_rel_error,
        a.transient_events
    );
    assert!(a.cycles.len() > 180);
    assert!(a.mass_rel_error.abs() < 1e-8);
    assert!(a.energy_rel_error < 1e-5);
    // Every cycle closes its own energy balance.
    for c in &a.cycles {
        assert!(c.energy_rel_error.abs() < 1e-5, "cycle {}: {}", c.cycle, c.energy_rel_error);
    }
    // 6 crank-angle events and one ignition per cylinder per cycle.
    let per_cycle = a.transient_events as f64 / a.cycles.len() as f64;
    assert!((per_cycle - 42.0).abs() < 0.5, "{per_cycle} events per cycle");
    // The transient's own wall time is reported beside the whole run's (steady search
    // included), and is part of it.
    let tw = a.transient_wall_time_s.expect("a transient ran");
    assert!(tw > 0.0 && tw <= a.stats.wall_time_s, "transient {tw} s, whole run {} s", a.stats.wall_time_s);
    assert_eq!(output::summary_json(&sim, &a)["solver"]["transient_wall_time_s"].as_f64(), Some(tw));
    let b = sim.run();
    assert_eq!(output::cycles_csv(&sim, &a), output::cycles_csv(&sim, &b), "two identical runs differ");
}

#[test]
fn a_solver_failure_names_time_angle_cycle_and_state_and_keeps_the_cycles() {
    let (m, _) = default_inputs();
    let s = short_scenario();
    let mut sim = simulation(&m, &s);
    let victim = sim.engine.layout.cyl[2]; // cyl3.mc.m; +2 is cyl3.mc.U
    sim.fault_nan = Some((0.8, victim + 2));
    let r = sim.run();
    let err = r.error.as_ref().expect("the injected fault must stop the run");
    let msg = err.to_string();
    println!("{msg}");
    match err {
        SimError::Solver { t_s, crank_deg, component, .. } => {
            assert!((*t_s - 0.8).abs() < 0.05, "failure time {t_s}");
            assert!(crank_deg.is_finite());
            assert_eq!(component, "cyl3.mc.U");
        }
        other => panic!("unexpected error {other}"),
    }
    assert!(msg.contains("cycle") && msg.contains("°CA") && msg.contains("cyl3.mc.U"));
    assert!(r.cycles.len() >= 5, "cycles before the failure are kept: {}", r.cycles.len());
    let dir = std::env::temp_dir().join(format!("dieselsim_fail_{}", std::process::id()));
    output::write_outputs(&dir, &sim, &r).expect("writes");
    let csv = std::fs::read_to_string(dir.join("cycles.csv")).expect("cycles.csv written");
    assert_eq!(csv.lines().count(), r.cycles.len() + 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn crank_angle_formulation_agrees_with_the_time_formulation() {
    let (m, _) = default_inputs();
    let s = short_scenario();
    let mut sim = simulation(&m, &s);
    sim.solver.rtol = 1e-7;
    let a = sim.run();
    sim.solver.independent = dieselsim::solver::Independent::CrankAngle;
    let b = sim.run();
    assert!(a.error.is_none() && b.error.is_none(), "{:?} {:?}", a.error, b.error);
    assert_eq!(a.cycles.len(), b.cycles.len());
    assert_eq!(a.transient_events, b.transient_events);
    let mut worst_speed: f64 = 0.0;
    let mut worst_pmax: f64 = 0.0;
    for (x, y) in a.cycles.iter().zip(&b.cycles) {
        worst_speed = worst_speed.max((x.speed_rpm - y.speed_rpm).abs());
        for (p, q) in x.pmax_bar.iter().zip(&y.pmax_bar) {
            worst_pmax = worst_pmax.max((p - q).abs());
        }
    }
    println!(
        "time vs crank angle (rtol 1e-7): worst per-cycle speed difference {worst_speed:.2e} rpm, pmax {worst_pmax:.2e} bar; steps {} vs {}",
        a.stats.steps, b.stats.steps
    );
    assert!(worst_speed < 0.05 && worst_pmax < 0.2);
    assert!(b.mass_rel_error.abs() < 1e-8 && b.energy_rel_error < 1e-5);
}

/// The three valve-event treatments (restart at every valve event, located on the
/// interpolant, located except EVO; see `ValveEvents`) solve the same problem: on the short
/// transient at rtol 1e-6 each agrees with a tight run (rtol 1e-9, every event restarting)
/// to within the accuracy that tolerance gives (measured errors 3.4e-3 rpm and 1.0e-2 bar or
/// less on the 20 s job), and each handles every event once.
#[test]
fn valve_event_treatments_agree_with_a_tight_reference() {
    use dieselsim::solver::ValveEvents;
    let (m, _) = default_inputs();
    let s = short_scenario();
    let run = |mode: ValveEvents, rtol: f64| {
        let mut sim = simulation(&m, &s);
        sim.solver.valve_events = mode;
        sim.solver.rtol = rtol;
        sim.solver.atol = rtol;
        let r = sim.run();
        assert!(r.error.is_none(), "{mode:?}: {:?}", r.error);
        r
    };
    let reference = run(ValveEvents::Restart, 1e-9);
    for mode in [ValveEvents::Restart, ValveEvents::Located, ValveEvents::EvoRestart, ValveEvents::Auto] {
        let r = run(mode, 1e-6);
        assert_eq!(r.cycles.len(), reference.cycles.len());
        let mut speed: f64 = 0.0;
        let mut pmax: f64 = 0.0;
        for (a, b) in r.cycles.iter().zip(&reference.cycles) {
            speed = speed.max((a.speed_rpm - b.speed_rpm).abs());
            for (p, q) in a.pmax_bar.iter().zip(&b.pmax_bar) {
                pmax = pmax.max((p - q).abs());
            }
        }
        println!(
            "{mode:?}: {} steps, {} rhs, speed error {speed:.2e} rpm, pmax error {pmax:.2e} bar",
            r.stats.steps, r.stats.rhs_evals
        );
        assert!(speed < 0.01, "{mode:?}: per-cycle speed {speed:e} rpm off the reference");
        assert!(pmax < 0.05, "{mode:?}: per-cycle max pressure {pmax:e} bar off the reference");
        assert_eq!(r.transient_events, reference.transient_events, "{mode:?}: events handled");
        assert_eq!(r.stats.events, reference.stats.events, "{mode:?}: events counted");
    }
    // `Auto` on the MWM (Annand heat transfer) is the EVO-only restart, except for CVODE.
    let e = &simulation(&m, &s).engine;
    use dieselsim::solver::Method;
    assert_eq!(ValveEvents::Auto.resolve(e, Method::Bdf), ValveEvents::EvoRestart);
    assert_eq!(ValveEvents::Auto.resolve(e, Method::Rk4Fixed), ValveEvents::EvoRestart);
    assert_eq!(ValveEvents::Auto.resolve(e, Method::Cvode), ValveEvents::Restart);
    assert_eq!(ValveEvents::Located.resolve(e, Method::Cvode), ValveEvents::Located);
}
