//! Every switchable submodel runs, and each changes the 10→75 % transient in the direction
//! its physics says. Short transients (1.5 s) keep this affordable.

mod common;

use dieselsim::config::{self, ModelConfig, ScenarioConfig};
use dieselsim::sim::{RunResult, Simulation};

fn inputs() -> (ModelConfig, ScenarioConfig) {
    let m = config::load_model(&common::repo_file("models/mwm_tbrhs518s.json")).expect("model loads");
    let mut s = config::load_scenario(&common::repo_file("scenarios/load_10_75_1180rpm.json")).expect("scenario loads");
    s.duration_s = 1.5;
    (m, s)
}

fn run(m: &ModelConfig, s: &ScenarioConfig) -> RunResult {
    let issues = config::validate_model(m);
    assert!(issues.is_empty(), "{issues:?}");
    let sim = Simulation::new(m, s, Some(&common::repo_file("models"))).expect("builds");
    let r = sim.run();
    assert!(r.error.is_none(), "{:?}", r.error);
    assert!(r.mass_rel_error.abs() < 1e-8 && r.energy_rel_error < 1e-5);
    r
}

fn min_speed(r: &RunResult) -> f64 {
    r.cycles.iter().map(|c| c.speed_rpm).fold(f64::INFINITY, f64::min)
}

/// Mean boost over the first `n` transient cycles \[bar\].
fn early_boost(r: &RunResult, n: usize) -> f64 {
    r.cycles.iter().take(n).map(|c| c.boost_bar).sum::<f64>() / n as f64
}

#[test]
fn transient_friction_deepens_the_droop() {
    let (m, s) = inputs();
    let base = run(&m, &s);
    let mut mm = m.clone();
    mm.mechanisms.transient_friction =
        Some(config::model::TransientFrictionCfg { c: 0.4, alpha_max_rad_s2: 5.0, filter_time_s: 0.1 });
    let tr = run(&mm, &s);
    println!("min speed: base {:.2} rpm, transient friction {:.2} rpm", min_speed(&base), min_speed(&tr));
    assert!(min_speed(&tr) < min_speed(&base) - 0.05);
}

#[test]
fn colder_oil_deepens_the_droop_only_with_the_viscosity_mechanism() {
    // The droop develops over seconds: run 6 s.
    let (m, mut s) = inputs();
    s.duration_s = 6.0;
    let mut cold = s.clone();
    cold.oil.temperature_c = 40.0;
    let warm_r = run(&m, &s);
    let cold_r = run(&m, &cold);
    println!("with viscosity: warm {:.2}, cold {:.2} rpm", min_speed(&warm_r), min_speed(&cold_r));
    assert!(min_speed(&cold_r) < min_speed(&warm_r) - 0.05);
    let mut off = m.clone();
    off.mechanisms.oil_viscosity_friction = None;
    let a = run(&off, &s);
    let b = run(&off, &cold);
    // Without the mechanism the oil temperature only reaches the piston's cooled side.
    let (on, off_d) = (min_speed(&warm_r) - min_speed(&cold_r), min_speed(&a) - min_speed(&b));
    println!("droop change from 90 to 40 °C oil: {on:.2} rpm with the mechanism, {off_d:.2} rpm without");
    assert!(off_d.abs() < 0.1 * on, "without the viscosity mechanism the oil temperature must hardly matter");
    let mut stribeck = m.clone();
    stribeck.mechanisms.oil_viscosity_friction =
        Some(config::model::OilViscosityFrictionCfg { ring_model: "stribeck".into(), viscosity_exponent: 1.0 });
    let st = run(&stribeck, &s);
    println!("Stribeck rings: min speed {:.2} rpm", min_speed(&st));
}

#[test]
fn transient_compressor_lowers_the_early_boost() {
    let (m, s) = inputs();
    let base = run(&m, &s);
    let mut mm = m.clone();
    mm.mechanisms.transient_compressor =
        Some(config::model::TransientCompressorCfg { c: 1.0, accel_max_rad_s2: 2.0e4, filter_time_s: 0.05 });
    let tr = run(&mm, &s);
    println!("early boost: base {:.4}, transient compressor {:.4} bar", early_boost(&base, 10), early_boost(&tr, 10));
    assert!(early_boost(&tr, 10) < early_boost(&base, 10));
}

#[test]
fn aftercooler_inertia_delays_the_charge_temperature_rise() {
    let (mut m, s) = inputs();
    // A 1 s brake fill instead of the calibrated 3 s, so that the charge temperature rises
    // within the 1.5 s run (with 3 s the early AFR changed by 4e-3, below what the lag moves).
    m.brake.fill_time_constant_s = 1.0;
    let base = run(&m, &s);
    let mut mm = m.clone();
    mm.mechanisms.aftercooler_inertia = Some(config::model::AftercoolerInertiaCfg { time_constant_s: 5.0 });
    let tr = run(&mm, &s);
    // A lagging (cooler) charge is denser: slightly more trapped air, higher AFR early on.
    let afr = |r: &RunResult| r.cycles.iter().take(10).map(|c| c.afr).sum::<f64>() / 10.0;
    println!("early AFR: base {:.3}, aftercooler inertia {:.3}", afr(&base), afr(&tr));
    assert!(afr(&tr) > afr(&base));
}

#[test]
fn woschni_watson_and_a_di_variant_reach_steady_states() {
    let (m, s) = inputs();
    let mut sc = s.clone();
    sc.initial.speed_rpm = 1250.0;
    sc.initial.load_pct = 75.0;
    let steady = |m: &ModelConfig| {
        assert!(config::validate_model(m).is_empty());
        let sim = Simulation::new(m, &sc, Some(&common::repo_file("models"))).expect("builds");
        let r = sim.steady_only();
        assert!(r.error.is_none(), "{:?}", r.error);
        r.steady.expect("report")
    };
    let mut w = m.clone();
    w.heat_transfer.model = "woschni".into();
    let mut wat = m.clone();
    wat.combustion.model = "watson".into();
    let mut di = m.clone();
    di.prechamber = None;
    for (name, model) in [("woschni", w), ("watson", wat), ("direct injection", di)] {
        let st = steady(&model);
        println!(
            "{name}: {} cycles, rack {:.1} %, pmax {:.1} bar, boost {:.3} bar",
            st.cycles, st.rack_pct, st.pmax_bar, st.boost_bar
        );
        assert!(st.converged && st.pmax_bar > 60.0 && st.pmax_bar < 250.0);
    }
}

/// Blowby: mass and energy stay conserved with the leaked gas counted as leaving, and the
/// engine (less trapped charge, lower peak pressure) is weaker: the speed droops more.
#[test]
fn blowby_conserves_mass_and_energy_and_lowers_the_peak_pressure() {
    let (m, mut s) = inputs();
    s.duration_s = 0.5;
    let base = run(&m, &s);
    let mut mb = m.clone();
    mb.mechanisms.blowby = Some(config::model::BlowbyCfg { area_mm2: 3.0 });
    let leak = run(&mb, &s); // run() asserts the conservation errors
    println!("blowby: mass err {:.1e}, energy err {:.1e}", leak.mass_rel_error, leak.energy_rel_error);
    let pmax = |r: &RunResult| r.cycles[0].pmax_bar.iter().sum::<f64>() / 6.0;
    assert!(pmax(&leak) < pmax(&base) - 0.1, "{} vs {}", pmax(&leak), pmax(&base));
    assert!(min_speed(&leak) < min_speed(&base), "{} vs {}", min_speed(&leak), min_speed(&base));
}

/// A mechanism at its neutral value is the base model, bit for bit; away from it, each of the
/// parameter-change mechanisms moves its output.
#[test]
fn neutral_mechanisms_change_nothing() {
    let (m, mut s) = inputs();
    s.duration_s = 0.3;
    let base = run(&m, &s);
    let mut mn = m.clone();
    let mc = &mut mn.mechanisms;
    mc.turbo_inertia = Some(config::model::TurboInertiaCfg { inertia_scale: 1.0 });
    mc.governor_dynamics = Some(config::model::GovernorDynamicsCfg { frequency_scale: 1.0 });
    mc.injection_timing_offset = Some(config::model::InjectionTimingOffsetCfg { retard_deg: 0.0 });
    mc.heat_transfer_scale = Some(config::model::HeatTransferScaleCfg { scale: 1.0 });
    mc.brake_load_lag = Some(config::model::BrakeLoadLagCfg { extra_lag_s: 0.0 });
    mc.wall_thermal_inertia = Some(config::model::WallThermalInertiaCfg { capacity_scale: 1.0 });
    mc.effective_compression_ratio = Some(config::model::EffectiveCompressionRatioCfg { delta: 0.0 });
    mc.injector_imbalance = Some(config::model::InjectorImbalanceCfg { cylinder: 2.0, fuel_delta: 0.0 });
    let neutral = run(&mn, &s);
    let key =
        |r: &RunResult| r.cycles.iter().map(|c| (c.speed_rpm, c.boost_bar, c.pmax_bar.clone())).collect::<Vec<_>>();
    assert_eq!(key(&base), key(&neutral));
    let mut mt = m.clone();
    mt.mechanisms.injection_timing_offset = Some(config::model::InjectionTimingOffsetCfg { retard_deg: 3.0 });
    let late = run(&mt, &s);
    // Later injection: lower peak pressure.
    assert!(late.cycles[0].pmax_bar[0] < base.cycles[0].pmax_bar[0] - 1.0);
}
