//! Pressure-only diagnosis (`dieselsim::pressure`):
//! * the closed motored cycle without heat transfer and blowby against Cantera case A;
//! * hidden-effect tests on synthetic pressure-only data made by the model itself with
//!   realistic noise (white σ 0.17 bar per sample, per-cycle pegging scatter σ 0.15 bar,
//!   0.0061 bar quantisation: the Yanmar file's measured values), the effect's magnitude drawn
//!   from a seeded range the diagnosis never sees; a null test; a two-effect test;
//! * the real Yanmar L100V motored data (`$DIESELSIM_DATA/yanmar_l100v/`): importer numbers
//!   and a diagnosis on cycles 1–30 validated on 31–60.

mod common;

use dieselsim::pressure::closed::{ClosedMotoredCase, solve_closed_motored};
use dieselsim::pressure::data::{PressureData, TestInputs};
use dieselsim::pressure::diagnose::PressureReport;
use dieselsim::pressure::model::{MechValues, PRESSURE_MECHANISMS, load_pressure_model};
use dieselsim::pressure::{YanmarTrace, diagnose_pressure, import_yanmar_txt, load_pressure_csv};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng as StdRng;
use rand_distr::{Distribution, Normal};
use std::path::PathBuf;

const WHITE_BAR: f64 = 0.17;
const OFFSET_BAR: f64 = 0.15;
const RESOLUTION_BAR: f64 = 0.0061;

fn model_path() -> PathBuf {
    common::repo_file("models/yanmar_l100v.json")
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dieselsim_pressure_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn inputs() -> TestInputs {
    TestInputs {
        schema_version: 1,
        engine: "synthetic Yanmar L100V".into(),
        source: "tests/pressure_diagnosis.rs".into(),
        motored: true,
        speed_rpm: 1799.9,
        intake_pressure_bar: 1.01325,
        intake_temperature_k: None,
        wall_temperature_k: None,
        sensor_noise_bar: None,
        sensor_resolution_bar: Some(RESOLUTION_BAR),
        injection_deg_atdc: None,
        fuels: Vec::new(),
        notes: vec![],
    }
}

/// 60 noisy cycles of the model with mechanism values `truth` on the analysis window,
/// written as fit (1–30) and validation (31–60) files; returns their paths.
fn synthetic(name: &str, truth: &MechValues, seed: u64) -> (PathBuf, PathBuf, PathBuf) {
    let model = load_pressure_model(&model_path()).unwrap();
    let (lo, hi) = model.window_deg();
    let n = ((hi - lo) / 0.2).round() as usize;
    let grid: Vec<f64> = (0..=n).map(|k| ((lo + 0.2 * k as f64) * 1e6).round() / 1e6).collect();
    let cond = model.conditions(&inputs());
    let p_true = model.recorded_trace(&cond, truth, &grid, 1e-10).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let white = Normal::new(0.0, WHITE_BAR).unwrap();
    let offset = Normal::new(0.0, OFFSET_BAR).unwrap();
    let p_bar: Vec<Vec<f64>> = (0..60)
        .map(|_| {
            let o = offset.sample(&mut rng);
            p_true
                .iter()
                .map(|p| ((p + o + white.sample(&mut rng)) / RESOLUTION_BAR).round() * RESOLUTION_BAR)
                .collect()
        })
        .collect();
    let all = PressureData { crank_deg: grid, cycle_ids: (1..=60).collect(), p_bar, inputs: inputs() };
    let dir = out_dir(name);
    let fit = dir.join("fit.csv");
    let val = dir.join("val.csv");
    all.select_cycles(1, 30).unwrap().write_csv(&fit).unwrap();
    all.select_cycles(31, 30).unwrap().write_csv(&val).unwrap();
    (fit, val, dir.join("out"))
}

fn index(name: &str) -> usize {
    PRESSURE_MECHANISMS.iter().position(|m| *m == name).unwrap()
}

/// Draw |x| uniformly in \[lo, hi\] with a random sign (or positive only).
fn draw(rng: &mut StdRng, lo: f64, hi: f64, signed: bool) -> f64 {
    let x = rng.random_range(lo..hi);
    if signed && rng.random_bool(0.5) { -x } else { x }
}

fn rank_of(r: &PressureReport, name: &str) -> usize {
    let mut c: Vec<_> = r.candidates.iter().collect();
    c.sort_by(|a, b| a.bic.total_cmp(&b.bic));
    c.iter().position(|c| c.mechanism == name).map(|i| i + 1).unwrap_or(0)
}

fn param(r: &PressureReport, name: &str) -> f64 {
    let c = r.causes.iter().find(|c| c.mechanism == name).unwrap_or_else(|| panic!("{name} not among the causes"));
    *c.parameters.values().next().unwrap()
}

/// One hidden effect: the diagnosis must name it first, fit it within 25 %, gain ≥ 50 %.
fn hidden_effect(name: &str, true_value: f64, seed: u64) {
    let mut truth = MechValues::neutral();
    truth.0[index(name)] = true_value;
    let (fit, val, out) = synthetic(name, &truth, seed);
    let t = std::time::Instant::now();
    let r = diagnose_pressure(&model_path(), &fit, Some(&val), &out).unwrap();
    let x = param(&r, name);
    let gain = r.gain.percent["p_cyl1_bar"];
    println!(
        "HIDDEN | {name} | true {true_value:.4} | fitted {x:.4} ± {:.4} | rank {} | causes {:?} | base RMSE {:.4} | validation {:.4} -> {:.4} bar ({gain:.1} %) | {:.1} s",
        r.causes[0].std_errors.values().next().unwrap(),
        rank_of(&r, name),
        r.causes.iter().map(|c| c.mechanism.as_str()).collect::<Vec<_>>(),
        r.baseline.rmse_bar,
        r.gain.validation_rmse_before["p_cyl1_bar"],
        r.gain.validation_rmse_after["p_cyl1_bar"],
        t.elapsed().as_secs_f64()
    );
    assert_eq!(r.cause.as_ref().map(|c| c.mechanism.as_str()), Some(name), "verdict: {}", r.verdict);
    assert!((x / true_value - 1.0).abs() < 0.25, "{name}: fitted {x}, true {true_value}");
    assert!(gain >= 50.0, "{name}: validation gain {gain:.1} %");
    // The extended model loads back with the same loader and carries the fitted block.
    let back = load_pressure_model(&out.join("extended_model.json")).unwrap();
    assert!((back.mechanisms.values().0[index(name)] / x - 1.0).abs() < 1e-12);
    for f in ["report.md", "report.json", "pressure_fit.svg"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn hidden_pressure_tdc_offset() {
    let mut rng = StdRng::seed_from_u64(11);
    hidden_effect("pressure_tdc_offset", draw(&mut rng, 0.5, 2.0, true), 101);
}

#[test]
fn hidden_pressure_pegging_offset() {
    let mut rng = StdRng::seed_from_u64(12);
    hidden_effect("pressure_pegging_offset", draw(&mut rng, 0.2, 1.0, true), 102);
}

#[test]
fn hidden_heat_transfer_scale() {
    let mut rng = StdRng::seed_from_u64(13);
    let x = if rng.random_bool(0.5) { draw(&mut rng, 0.5, 0.7, false) } else { draw(&mut rng, 1.4, 2.0, false) };
    hidden_effect("heat_transfer_scale", x, 103);
}

#[test]
fn hidden_effective_compression_ratio() {
    let mut rng = StdRng::seed_from_u64(14);
    hidden_effect("effective_compression_ratio", draw(&mut rng, 0.8, 2.0, true), 104);
}

#[test]
fn hidden_blowby() {
    let mut rng = StdRng::seed_from_u64(15);
    hidden_effect("blowby", draw(&mut rng, 0.5, 2.0, false), 105);
}

#[test]
fn null_data_name_no_cause() {
    let (fit, val, out) = synthetic("null", &MechValues::neutral(), 106);
    let r = diagnose_pressure(&model_path(), &fit, Some(&val), &out).unwrap();
    let best = r.candidates.iter().map(|c| c.delta_bic).fold(f64::INFINITY, f64::min);
    println!("NULL | best ΔBIC {best:.2} | base RMSE {:.4} bar | verdict {}", r.baseline.rmse_bar, r.verdict);
    assert!(r.cause.is_none() && r.causes.is_empty(), "named {:?}: {}", r.cause, r.verdict);
    assert!(r.verdict.starts_with("no significant discrepancy"), "{}", r.verdict);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(json["cause"].is_null());
}

#[test]
fn two_hidden_effects_pegging_and_tdc_offset_are_both_named() {
    let mut rng = StdRng::seed_from_u64(17);
    let mut truth = MechValues::neutral();
    let (peg, tdc) = (draw(&mut rng, 0.2, 1.0, true), draw(&mut rng, 0.5, 2.0, true));
    truth.0[index("pressure_pegging_offset")] = peg;
    truth.0[index("pressure_tdc_offset")] = tdc;
    let (fit, val, out) = synthetic("two", &truth, 107);
    let r = diagnose_pressure(&model_path(), &fit, Some(&val), &out).unwrap();
    let names: Vec<&str> = r.causes.iter().map(|c| c.mechanism.as_str()).collect();
    println!(
        "TWO | true peg {peg:.4} tdc {tdc:.4} | causes {names:?} | fitted peg {:.4} tdc {:.4} | gain {:.1} %",
        param(&r, "pressure_pegging_offset"),
        param(&r, "pressure_tdc_offset"),
        r.gain.percent["p_cyl1_bar"]
    );
    assert_eq!(names.len(), 2, "{names:?}: {}", r.verdict);
    assert!(names.contains(&"pressure_pegging_offset") && names.contains(&"pressure_tdc_offset"), "{names:?}");
    assert!((param(&r, "pressure_pegging_offset") / peg - 1.0).abs() < 0.25);
    assert!((param(&r, "pressure_tdc_offset") / tdc - 1.0).abs() < 0.25);
    assert!(r.gain.percent["p_cyl1_bar"] >= 50.0);
}

/// (θ \[° ATDC\], p \[Pa\]) rows of the Cantera case A reference.
fn cantera_case_a() -> Option<Vec<(f64, f64)>> {
    let path = common::data_file("cantera/closed_cycle_A_motored_adiabatic.csv")?;
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').map(str::trim).collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (it, ip) = (col("theta_deg_ATDC"), col("p_Pa"));
    Some(
        lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let f: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
                (f[it], f[ip])
            })
            .collect(),
    )
}

#[test]
fn without_heat_transfer_and_blowby_it_reproduces_cantera_case_a() {
    let Some(r) = cantera_case_a() else { return };
    let case = ClosedMotoredCase {
        geom: dieselsim::physics::kinematics::CrankGeometry::new(0.086, 0.075, 0.118, 21.2),
        ivc_deg: -122.0,
        evo_deg: 144.0,
        speed_rpm: 1800.0,
        p_ivc_pa: 1.0e5,
        t_ivc_k: 330.0,
        heat: None,
        blowby_cda_m2: 0.0,
        p_crankcase_pa: 1.01325e5,
    };
    let angles: Vec<f64> = r.iter().map(|x| x.0).collect();
    let s = solve_closed_motored(&case, &angles, 1e-10).unwrap();
    let worst = r.iter().zip(&s.p_pa).map(|((_, pr), p)| (p / pr - 1.0).abs()).fold(0.0, f64::max);
    println!("Cantera case A: max relative pressure error {worst:.2e}");
    assert!(worst < 1e-4, "pressure error {worst:.2e}");
}

/// The Yanmar file, or None (skipped) when DIESELSIM_DATA is unset.
fn yanmar() -> Option<PathBuf> {
    common::data_file("yanmar_l100v/YanmarL100vMotoringv2014.txt")
}

#[test]
fn yanmar_import_reproduces_the_readme_numbers() {
    let Some(path) = yanmar() else { return };
    let d = import_yanmar_txt(&path, YanmarTrace::Motored).unwrap();
    assert_eq!(d.n_cycles(), 60);
    assert_eq!(d.crank_deg.len(), 3599, "3600 rows less the pegging row");
    assert_eq!((d.crank_deg[0], *d.crank_deg.last().unwrap()), (-179.8, 539.8));
    let mean = d.ensemble_mean();
    let (i, pk) = mean.iter().enumerate().fold((0, 0.0), |a, (i, &p)| if p > a.1 { (i, p) } else { a });
    let peaks: Vec<f64> = d.p_bar.iter().map(|c| c.iter().copied().fold(f64::MIN, f64::max)).collect();
    let m = peaks.iter().sum::<f64>() / 60.0;
    let sd = (peaks.iter().map(|p| (p - m).powi(2)).sum::<f64>() / 59.0).sqrt();
    println!("Yanmar: ensemble peak {pk:.3} bar at {:.1}°, per-cycle peaks {m:.3} ± {sd:.3} bar", d.crank_deg[i]);
    assert!((pk - 51.65).abs() < 0.01, "{pk}");
    assert!((d.crank_deg[i] + 2.6).abs() < 1e-9);
    assert!((m - 51.83).abs() < 0.01 && (sd - 0.19).abs() < 0.01, "{m} ± {sd}");
    let res = d.inputs.sensor_resolution_bar.unwrap();
    assert!((res - 0.0061).abs() < 1e-4, "{res}");
    // Round trip through the CSV format.
    let dir = out_dir("yanmar_import");
    let csv = dir.join("all.csv");
    d.write_csv(&csv).unwrap();
    let back = load_pressure_csv(&csv).unwrap();
    assert_eq!(back.p_bar, d.p_bar);
}

#[test]
fn yanmar_diagnosis_cycles_1_30_validated_on_31_60() {
    let Some(path) = yanmar() else { return };
    let dir = out_dir("yanmar");
    let (fit, val) = (dir.join("fit.csv"), dir.join("val.csv"));
    println!("{}", dieselsim::pressure::import_cli(&path, &fit, 1, 30, YanmarTrace::Motored).unwrap());
    println!("{}", dieselsim::pressure::import_cli(&path, &val, 31, 30, YanmarTrace::Motored).unwrap());
    let out = dir.join("out");
    let t = std::time::Instant::now();
    let summary = dieselsim::pressure::run_diagnose_cli(&model_path(), &fit, Some(&val), &out).unwrap();
    println!("{summary}\n({:.1} s)", t.elapsed().as_secs_f64());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    println!("{md}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let m = &r["metrics"];
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    // The base model's peak-pressure and loss-angle errors are reported: measured 51.77 bar at
    // −2.6° (loss angle 2.5°), model 50.73 bar at −0.2° (0.26°).
    let peak_err = f(&m["base"]["peak_bar"]) - f(&m["measured"]["peak_bar"]);
    assert!(peak_err < -0.5 && peak_err > -2.0, "base peak error {peak_err}");
    assert!(f(&m["measured"]["loss_angle_deg"]) > 2.0 && f(&m["base"]["loss_angle_deg"]) < 0.5);
    // The named cause: a crank-angle phasing error of the trace, of the size of the loss-angle
    // discrepancy (2.3°); measured 2.82°.
    assert_eq!(r["cause"]["mechanism"], "pressure_tdc_offset", "{}", r["verdict"]);
    let off = f(&r["cause"]["parameters"]["offset_deg"]);
    assert!((1.5..=3.0).contains(&off), "TDC offset {off}");
    // It alone (first forward step) lowers the held-out RMSE by at least 40 % (measured 46 %:
    // 1.995 → 1.072 bar). No other single mechanism gets 10 % (heat transfer, the next best,
    // 3 %), so the bar separates the named cause from the others.
    let step1 = &r["selection"][0];
    assert_eq!(step1["accepted"], "pressure_tdc_offset");
    let before = f(&r["gain"]["validation_rmse_before"]["p_cyl1_bar"]);
    let after1 = f(&step1["validation_rmse_after"]);
    assert!((before - after1) / before >= 0.40, "TDC offset alone: {before} -> {after1}");
    for c in r["candidates"].as_array().unwrap().iter().filter(|c| c["mechanism"] != "pressure_tdc_offset") {
        let g = (before - f(&c["validation_rmse"])) / before;
        println!("  {} alone: held-out gain {:.1} %", c["mechanism"], g * 100.0);
        assert!(g < 0.10, "{} alone gains {:.1} %", c["mechanism"], g * 100.0);
    }
    // The extended model: at least 60 % (measured 68.6 %), yet not to the noise: the residual
    // stays far above it, and the report says so.
    let gain = f(&r["gain"]["percent"]["p_cyl1_bar"]);
    assert!(gain >= 60.0, "gain {gain}");
    assert_eq!(r["explained"], false);
    assert!(f(&r["residual_to_noise"]) > 3.0);
    assert!(r["verdict"].as_str().unwrap().contains("not explained by the catalogue"));
    // Correlations reported for the selected parameters.
    assert!(r["correlation"]["matrix"].as_array().unwrap().len() >= 2);
    let back = load_pressure_model(&out.join("extended_model.json")).unwrap();
    assert!(back.mechanisms.pressure_tdc_offset.is_some());
}
