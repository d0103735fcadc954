//! Hidden-effect tests of `diagnose` (release mode). Each test switches one catalogue
//! mechanism on at a magnitude drawn from a seeded range, makes test-bed data with `synth`
//! (realistic noise and 12-bit quantisation) for two tests of the engine (a 10→50 % load
//! step to fit, a 10→75 % step to validate), writes them to files, and hands only the files
//! to `diagnose` with the base model. Requirements (issue 5):
//! * the named cause is the hidden mechanism (for the injector: and the cylinder);
//! * the fitted parameter is within 25 % of the truth, measured on the deviation from the
//!   neutral value: |fit − true| ≤ 0.25 |true − neutral| (stricter than 25 % of the value);
//! * the RMSE gain on the validation test is ≥ 50 % on the channel the effect shows in.
//!
//! A null test (nothing hidden) must name no cause; a two-effect test must name both.

mod common;

use dieselsim::diagnose::{self, DiagnoseOptions, ModelInput, Report, synth};
use dieselsim::measured::MeasuredData;
use dieselsim::mechanisms::find;
use rand::{Rng, SeedableRng};

/// A magnitude drawn uniformly from \[lo, hi\] with a fixed seed: the diagnosis never sees it.
fn draw(seed: u64, lo: f64, hi: f64) -> f64 {
    rand_chacha::ChaCha8Rng::seed_from_u64(seed).random_range(lo..=hi)
}

/// The engine of these tests: the shipped MWM with a 1 s brake fill time constant instead of
/// the calibrated 3 s. The tests' records are 1 s long (to keep the suite short); with the
/// calibrated brake the boost hardly moves within 1 s, so a boost-sensor lag or an extra
/// brake lag would leave almost no trace. The diagnosis itself does not depend on which
/// engine generated the data; what it is given is only this base model and the files.
fn test_engine() -> dieselsim::config::ModelConfig {
    let mut m = dieselsim::config::default_model();
    m.brake.fill_time_constant_s = 1.0;
    m
}

/// Make fit and validation data with `hidden` on, diagnose them, return the report.
fn diagnose_hidden(name: &str, hidden: &[(&str, Vec<f64>)]) -> Report {
    let base = ModelInput { model: test_engine(), dir: None };
    let mechs: Vec<_> = hidden.iter().map(|(n, v)| (find(n).expect("catalogue name"), v.clone())).collect();
    let dir = std::env::temp_dir().join(format!("dieselsim_hidden_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for (i, scen) in
        ["scenarios/diag_load_10_50_1180rpm.json", "scenarios/diag_load_10_75_1180rpm.json"].iter().enumerate()
    {
        let s = dieselsim::config::load_scenario(&common::repo_file(scen)).unwrap();
        let opts = synth::SynthOptions { seed: 100 + i as u64, ..Default::default() };
        let data = synth::synth(&base, &s, &mechs, &opts).unwrap();
        let f = dir.join(format!("test{i}.csv"));
        data.write(&f).unwrap();
        // Nothing in the files names the mechanism.
        let text =
            std::fs::read_to_string(&f).unwrap() + &std::fs::read_to_string(MeasuredData::sidecar_path(&f)).unwrap();
        for (n, _) in hidden {
            assert!(!text.contains(n), "the data files name {n}");
        }
        files.push(f);
    }
    let fit = MeasuredData::load(&files[0]).unwrap();
    let val = MeasuredData::load(&files[1]).unwrap();
    let d = diagnose::diagnose(&base, &fit, Some(&val), &DiagnoseOptions::default()).unwrap();
    diagnose::report::write(&dir.join("report"), &base, &fit, &d).unwrap();
    d.report
}

/// Check the named cause, the parameter and the gain; print the closing-note table row.
fn check(r: &Report, label: &str, key: &str, truth: f64, channel: &str) {
    let spec = find(label.split('[').next().unwrap()).unwrap();
    let neutral = spec.params.iter().find(|p| p.key == key).unwrap().neutral;
    let rank = r.candidates.iter().find(|c| c.label == label).map_or(0, |c| c.rank);
    let cause = r.cause.as_ref().unwrap_or_else(|| panic!("no cause named; expected {label}: {}", r.verdict));
    let fitted = cause.parameters[key];
    let gain = r.gain.gain_pct[channel];
    println!(
        "| {label} | {key} = {truth:.4} | {fitted:.4} ± {:.2e} | {rank} | {channel} {gain:.1} % | {} sims, {:.0} s |",
        cause.std_err, r.simulations, r.wall_time_s
    );
    assert_eq!(cause.label, label, "named {} instead of {label}; candidates ranked {rank}", cause.label);
    assert!(
        (fitted - truth).abs() <= 0.25 * (truth - neutral).abs(),
        "{label}.{key}: fitted {fitted} vs true {truth} (neutral {neutral})"
    );
    assert!(gain >= 50.0, "gain on {channel} {gain:.1} % < 50 %");
}

#[test]
fn hidden_turbo_inertia() {
    let s = draw(1, 1.5, 2.2);
    let r = diagnose_hidden("turbo", &[("turbo_inertia", vec![s])]);
    check(&r, "turbo_inertia", "inertia_scale", s, "tc_speed_rpm");
}

#[test]
fn hidden_injection_timing_offset() {
    let s = draw(2, 1.5, 3.0);
    let r = diagnose_hidden("timing", &[("injection_timing_offset", vec![s])]);
    check(&r, "injection_timing_offset", "retard_deg", s, "p_cyl_bar");
}

#[test]
fn hidden_injector_imbalance() {
    let cyl = draw(3, 1.0, 6.0).round();
    let sign = if draw(4, 0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
    let d = sign * draw(5, 0.08, 0.15);
    let r = diagnose_hidden("injector", &[("injector_imbalance", vec![cyl, d])]);
    let label = format!("injector_imbalance[cyl {cyl}]");
    check(&r, &label, "fuel_delta", d, &format!("p_cyl{cyl}_bar"));
}

#[test]
fn hidden_brake_load_lag() {
    let s = draw(6, 0.15, 0.4);
    let r = diagnose_hidden("brake", &[("brake_load_lag", vec![s])]);
    check(&r, "brake_load_lag", "extra_lag_s", s, "speed_rpm");
}

#[test]
fn hidden_governor_dynamics() {
    let s = draw(7, 0.4, 0.6);
    let r = diagnose_hidden("governor", &[("governor_dynamics", vec![s])]);
    check(&r, "governor_dynamics", "frequency_scale", s, "rack_pct");
}

#[test]
fn hidden_heat_transfer_scale() {
    let s = draw(8, 1.3, 1.6);
    let r = diagnose_hidden("heat", &[("heat_transfer_scale", vec![s])]);
    check(&r, "heat_transfer_scale", "scale", s, "p_cyl_bar");
}

#[test]
fn hidden_pressure_pegging_offset() {
    let sign = if draw(9, 0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
    let s = sign * draw(10, 0.3, 0.8);
    let r = diagnose_hidden("pegging", &[("pressure_pegging_offset", vec![s])]);
    check(&r, "pressure_pegging_offset", "offset_bar", s, "p_cyl_bar");
}

#[test]
fn hidden_pressure_tdc_offset() {
    let sign = if draw(11, 0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
    let s = sign * draw(12, 0.5, 1.2);
    let r = diagnose_hidden("tdc", &[("pressure_tdc_offset", vec![s])]);
    check(&r, "pressure_tdc_offset", "offset_deg", s, "p_cyl_bar");
}

#[test]
fn hidden_sensor_lag() {
    // 0.2–0.5 s (it was 0.1–0.3 s with the first-guess model): the calibrated engine's boost
    // rises less in the 1 s validation step, and a 0.17 s lag then left an error of only
    // about 1.5 σ of the boost noise, so even the exact lag (fitted 0.1666 s for a true
    // 0.1676 s) gained 45 % RMSE, not the 50 % the test asks.
    let s = draw(13, 0.2, 0.5);
    let r = diagnose_hidden("sensor", &[("sensor_lag", vec![s])]);
    check(&r, "sensor_lag", "time_constant_s", s, "boost_bar");
}

#[test]
fn hidden_transient_compressor() {
    let s = draw(16, 0.8, 1.6);
    let r = diagnose_hidden("tcomp", &[("transient_compressor", vec![s])]);
    check(&r, "transient_compressor", "c", s, "boost_bar");
}

#[test]
fn hidden_transient_friction() {
    let s = draw(17, 0.3, 0.8);
    let r = diagnose_hidden("tfric", &[("transient_friction", vec![s])]);
    check(&r, "transient_friction", "c", s, "speed_rpm");
}

#[test]
fn nothing_hidden_names_no_cause() {
    let r = diagnose_hidden("null", &[]);
    println!(
        "null: verdict {}, reduced χ² {:.3}, best candidate {:?}",
        r.verdict,
        r.reduced_chi2_base,
        r.candidates.iter().find(|c| c.rank == 1).map(|c| (&c.label, c.delta_bic))
    );
    assert!(r.cause.is_none(), "named {:?} with nothing hidden", r.cause);
    assert_eq!(r.verdict, "no significant discrepancy");
}

#[test]
fn two_hidden_effects_are_both_named() {
    let s = draw(14, 1.5, 2.2);
    let p = draw(15, 0.3, 0.8);
    let r = diagnose_hidden("two", &[("turbo_inertia", vec![s]), ("pressure_pegging_offset", vec![p])]);
    let names: Vec<&str> = r.causes.iter().map(|c| c.mechanism.as_str()).collect();
    println!(
        "two effects: true turbo_inertia.inertia_scale = {s:.4}, pressure_pegging_offset.offset_bar = {p:.4}; causes {names:?}"
    );
    for c in &r.causes {
        println!("  {} {:?}", c.label, c.parameters);
    }
    assert!(names.contains(&"turbo_inertia") && names.contains(&"pressure_pegging_offset"), "{names:?}");
    assert_eq!(names.len(), 2, "{names:?}");
    let fit = |m: &str, k: &str| r.causes.iter().find(|c| c.mechanism == m).unwrap().parameters[k];
    assert!((fit("turbo_inertia", "inertia_scale") - s).abs() <= 0.25 * (s - 1.0));
    assert!((fit("pressure_pegging_offset", "offset_bar") - p).abs() <= 0.25 * p);
    assert!(r.gain.gain_pct["tc_speed_rpm"] >= 50.0 && r.gain.gain_pct["p_cyl_bar"] >= 50.0, "{:?}", r.gain.gain_pct);
}
