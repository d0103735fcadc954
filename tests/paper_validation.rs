//! The 1998 paper's numbers against the calibrated MWM model (release mode:
//! `cargo test --release --test paper_validation`). Each assertion states its tolerance and
//! the source of the paper value; `calibrated` quantities are targets of `dieselsim
//! calibrate`, the others are predictions. Quantities the model does not yet reproduce are
//! listed in README.md ("Validation against the 1998 paper") and not asserted here.

use dieselsim::config::{self, ScenarioConfig};
use dieselsim::sim::calibrate::{evaluate, paper_targets};
use dieselsim::sim::validate::{boost_delay_cycles, droop_rpm, max_droop_rpm};
use dieselsim::sim::{RunResult, Simulation};
use rayon::prelude::*;
use std::path::Path;

fn scenario(name: &str) -> ScenarioConfig {
    config::load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name)).expect("scenario")
}

fn run(s: &ScenarioConfig) -> RunResult {
    let m = config::default_model();
    let r = Simulation::new(&m, s, None).expect("builds").run();
    assert!(r.error.is_none(), "run failed: {:?}", r.error);
    r
}

/// Calibrated: every steady target of `dieselsim calibrate` within its σ (the validation
/// issue's tolerances: torque and power ±5 %, bsfc in 200–230 g/kWh, boost in 1.6–1.7 bar,
/// turbocharger speed in 40–45 krpm; fuel flows ±5 %, low-load peak pressure ±10 %).
#[test]
fn shipped_model_meets_its_steady_calibration_targets() {
    let m = config::default_model();
    let s = config::scenario_from_str(config::DEFAULT_SCENARIO_JSON, "default").unwrap();
    let targets = paper_targets();
    let v = evaluate(&m, &s, None, &targets).expect("steady points");
    for (t, v) in targets.iter().zip(&v) {
        println!("{:<55} paper {:>8.3}  model {:>8.3}  σ {}", t.name, t.value, v, t.sigma);
    }
    for (t, v) in targets.iter().zip(&v) {
        assert!(
            (v - t.value).abs() <= t.sigma,
            "{}: model {v:.3}, paper {} ± {} ({})",
            t.name,
            t.value,
            t.sigma,
            t.source
        );
    }
}

/// 10→50 % at 1180 rpm (paper §5, Figure 5): final droop ≈25 rpm (±5 rpm, calibrated: the
/// governor gain), boost response after ≈12 cycles (±3, calibrated: the brake fill time),
/// max main-chamber pressure 60–65 bar during cycles 30–50 (predicted; mean of those cycles
/// within ±10 % of 62.5 bar).
#[test]
fn load_10_50_droop_boost_delay_and_peak_pressure() {
    let r = run(&scenario("load_10_50_1180rpm.json"));
    let (droop, delay) = (droop_rpm(&r), boost_delay_cycles(&r));
    let pm: Vec<f64> =
        r.cycles.iter().skip(30).take(21).map(|c| c.pmax_bar.iter().copied().fold(0.0, f64::max)).collect();
    let mean_pm = pm.iter().sum::<f64>() / pm.len() as f64;
    println!(
        "10→50 %: final droop {droop:.2} rpm, boost delay {delay} cycles, max pressure cycles 30–50 {mean_pm:.2} bar"
    );
    assert!((droop - 25.0).abs() <= 5.0, "final droop {droop:.2} rpm, paper 25 ± 5");
    assert!((delay - 12.0).abs() <= 3.0, "boost delay {delay} cycles, paper 12 ± 3");
    assert_eq!(pm.len(), 21, "the run has cycles 30–50");
    assert!((mean_pm - 62.5).abs() <= 6.25, "max pressure {mean_pm:.2} bar in cycles 30–50, paper 60–65");
}

/// 1000→1350 rpm at 3 % load (paper §5, Figure 7; predicted): the maximum pressure returns
/// to ≈50 bar at the end (±10 %). The rack, driven onto its full-load stop at speed, stays
/// at the stop: at most 0.1 % of the travel beyond it in the 1 °CA samples (it overshot to
/// 103.3 % before the stops were modelled).
#[test]
fn speed_increase_final_peak_pressure() {
    let m = config::default_model();
    let mut sim = Simulation::new(&m, &scenario("speed_1000_1350_3pct.json"), None).expect("builds");
    sim.traces = true;
    let r = sim.run();
    assert!(r.error.is_none(), "run failed: {:?}", r.error);
    let pm = r.cycles.last().map(|c| c.pmax_bar.iter().copied().fold(0.0, f64::max)).unwrap();
    let rack_max = r.traces.iter().map(|t| t.rack_pct).fold(f64::NEG_INFINITY, f64::max);
    println!("1000→1350 rpm: final max pressure {pm:.2} bar, largest rack {rack_max:.3} %");
    assert!((pm - 50.0).abs() <= 5.0, "final max pressure {pm:.2} bar, paper 50 ± 5");
    assert!((99.9..=100.1).contains(&rack_max), "the rack reaches its stop and stays there: {rack_max:.3} %");
}

/// Oil (the validation issue; predicted through the friction model, no per-case tuning): the
/// 10→75 % droop grows strictly as SAE 30 gets colder, 90 → 60 → 40 → 30 °C, and the SAE 50
/// at 30 °C droop is larger than the nominal one (its ratio is reported).
#[test]
fn colder_and_thicker_oil_gives_larger_droops() {
    let names = [
        "load_10_75_1180rpm.json",
        "load_10_75_1180rpm_sae30_60c.json",
        "load_10_75_1180rpm_sae30_40c.json",
        "load_10_75_1180rpm_sae30_30c.json",
        "load_10_75_1180rpm_sae50_30c.json",
    ];
    let droops: Vec<f64> = names.par_iter().map(|n| max_droop_rpm(&run(&scenario(n)))).collect();
    println!(
        "SAE 30 at 90/60/40/30 °C: {:?} rpm; SAE 50 at 30 °C: {:.2} rpm, ratio {:.2}",
        &droops[..4],
        droops[4],
        droops[4] / droops[0]
    );
    for w in droops[..4].windows(2) {
        assert!(w[1] > w[0], "droop not increasing as the oil gets colder: {:?}", &droops[..4]);
    }
    assert!(droops[4] > droops[0], "SAE 50 at 30 °C droop {:.2} not above the nominal {:.2}", droops[4], droops[0]);
}

/// `dieselsim sensitivity` on the 10→50 % run: the final droop of a proportional governor is
/// Δrack/gain, so raising the gain by 10 % must shrink it by about 1 − 1/1.1 = 9 % (the
/// brake's ω² law and the pump map bend that a little: elasticity −0.7 … −1.1), more than
/// the brake's fill time moves it; a constant that is not a number is refused, not run.
#[test]
fn sensitivity_of_the_droop_to_the_governor_gain_is_about_its_inverse() {
    use dieselsim::sim::sensitivity::{Param, ValidationSet, sensitivity};
    let m = config::default_model();
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let params = [
        Param::new("/governor/gain_pct_per_rpm", "test"),
        Param::new("/brake/fill_time_constant_s", "test"),
        Param::new("/combustion/model", "test: a string"),
    ];
    let steady_scenario = scenario("load_10_75_1180rpm.json");
    let set = ValidationSet {
        default_scenario: &steady_scenario,
        model_dir: None,
        scenarios_dir: &scenarios,
        threads: 2,
        only: Some(&["10-50"]),
    };
    let r = sensitivity(&m, &set, &params, 0.1).unwrap();
    let droop = |p: &str| {
        r.effects
            .iter()
            .find(|e| e.pointer == p && e.quantity.contains("final speed droop"))
            .unwrap_or_else(|| panic!("no droop effect of {p}"))
            .clone()
    };
    let (gain, fill) = (droop("/governor/gain_pct_per_rpm"), droop("/brake/fill_time_constant_s"));
    println!(
        "droop {:.3} rpm: gain +10 % → e {:.3}; fill time +10 % → e {:.3}",
        gain.base, gain.elasticity, fill.elasticity
    );
    assert!((-1.1..=-0.7).contains(&gain.elasticity), "{}", gain.elasticity);
    assert!(fill.elasticity.abs() < gain.elasticity.abs(), "{}", fill.elasticity);
    assert_eq!(r.base.len(), 3, "only the 10→50 % rows: {:?}", r.base.iter().map(|b| &b.quantity).collect::<Vec<_>>());
    assert!(r.refused.iter().any(|(p, e)| p == "/combustion/model" && e.contains("not a number")), "{:?}", r.refused);
}
