//! Apparent heat release of measured pressure traces (`dieselsim heat-release`): the Yanmar
//! L100V fired trace (C. Depcik, depcik/heat-release, GPL-3.0, via `DIESELSIM_DATA`) analysed
//! with the measurement faults that the pressure diagnosis finds in the same engine's motored
//! trace, checked against what the test bed metered (air, fuel, torque), none of which the
//! analysis or the diagnosis sees.

mod common;

use dieselsim::pressure::heat_release::{Overrides, run_cli};
use dieselsim::pressure::{YanmarTrace, import_cli};
use std::path::{Path, PathBuf};

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dieselsim_hr_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The fired point's metered charge per cycle \[kg\]: intake air 5.8149e-3 kg/s and DME
/// 6.5004e-5 kg/s (operating-point sheet) at 1799.90256 rpm, one cycle per two revolutions.
const METERED_CHARGE_KG: f64 = (5.814897e-3 + 6.5004e-5) * 120.0 / 1799.90256;
/// Brake mean effective pressure of the fired point \[bar\]: 18 N m (the file's name) on 435 cm³,
/// bmep = 4π T / V_d.
const BMEP_BAR: f64 = 4.0 * std::f64::consts::PI * 18.0 / 435e-6 * 1e-5;

#[test]
fn the_motored_diagnosis_corrects_the_fired_trace_and_it_then_closes_against_the_test_bed() {
    let (Some(motored), Some(fired)) = (
        common::data_file("yanmar_l100v/YanmarL100vMotoringv2014.txt"),
        common::data_file("yanmar_l100v/18.0NM_DME_ULSD_18ESRRaw.txt"),
    ) else {
        return;
    };
    let dir = out_dir("yanmar");
    let model = common::repo_file("models/yanmar_l100v.json");
    // 1. Diagnose the motored trace (cycles 1–30, validated on 31–60) as the README does.
    let (fit, val) = (dir.join("fit.csv"), dir.join("val.csv"));
    import_cli(&motored, &fit, 1, 30, YanmarTrace::Motored).unwrap();
    import_cli(&motored, &val, 31, 30, YanmarTrace::Motored).unwrap();
    dieselsim::pressure::run_diagnose_cli(&model, &fit, Some(&val), &dir.join("diag")).unwrap();
    let ext = json(&dir.join("diag/extended_model.json"));
    let tdc = f(&ext["mechanisms"]["pressure_tdc_offset"]["offset_deg"]);
    let peg = f(&ext["mechanisms"]["pressure_pegging_offset"]["offset_bar"]);
    println!("motored diagnosis: TDC offset {tdc:.3}°, pegging offset {peg:.3} bar");
    // 2. Analyse the fired trace without and with those two measurement corrections (the
    //    engine as shipped otherwise: the diagnosis's heat-transfer and CR values are not
    //    identified by the motored trace, see the README).
    let fired_csv = dir.join("fired.csv");
    import_cli(&fired, &fired_csv, 1, 60, YanmarTrace::Fired).unwrap();
    let corrected = Overrides { tdc_offset_deg: Some(tdc), pegging_offset_bar: Some(peg), ..Overrides::default() };
    let mut r = Vec::new();
    for (name, ov) in [("raw", Overrides::default()), ("corrected", corrected)] {
        let out = dir.join(name);
        std::fs::create_dir_all(&out).unwrap();
        println!("{}", run_cli(&model, &fired_csv, ov, &out).unwrap());
        r.push(json(&out.join("heat_release.json")));
    }
    let (raw, cor) = (&r[0], &r[1]);
    let closure = |j: &serde_json::Value| f(&j["burn_over_fuel_energy"]);
    let mass = |j: &serde_json::Value| f(&j["summary"]["trapped_mass_kg"]) / METERED_CHARGE_KG;
    let imep = |j: &serde_json::Value| f(&j["summary"]["imep_gross_bar"]);
    println!(
        "burn / fuel energy {:.3} → {:.3}; trapped mass / metered charge {:.3} → {:.3}; gross IMEP {:.3} → {:.3} bar (bmep {BMEP_BAR:.3})",
        closure(raw),
        closure(cor),
        mass(raw),
        mass(cor),
        imep(raw),
        imep(cor)
    );
    // Energy: the sheet's combustion efficiency is 0.98; single-zone air properties, Woschni's
    // wall heat and the unmodelled crevice and blowby losses allow 0.80–1.05 (bounds chosen
    // before the analysis was run).
    assert!((0.80..=1.05).contains(&closure(cor)), "corrected closure {}", closure(cor));
    assert!(closure(raw) < 0.80, "the raw trace closes too: {}", closure(raw));
    // Mass: trapped = metered fresh charge + residual gas (a few per cent at CR 21.2), with
    // T_IVC an estimate (320 ± 20 K is ±6 %): −10 … +15 %.
    assert!((0.90..=1.15).contains(&mass(cor)), "corrected trapped mass ratio {}", mass(cor));
    assert!(mass(raw) > 1.3, "the raw trace's pressure level: {}", mass(raw));
    // Work: the gross IMEP must exceed the bmep by friction and pumping.
    assert!(imep(cor) > BMEP_BAR && imep(cor) < BMEP_BAR + 3.0, "corrected gross IMEP {}", imep(cor));
    assert!(imep(raw) < BMEP_BAR, "the raw trace's IMEP is below the brake's: {}", imep(raw));
    // Phasing: injection (−9.6°) < CA10 < CA50 < CA90 < EVO.
    let s = &cor["summary"];
    let (ca10, ca50, ca90) = (f(&s["ca10_deg"]), f(&s["ca50_deg"]), f(&s["ca90_deg"]));
    assert!(-9.6 < ca10 && ca10 < ca50 && ca50 < ca90 && ca90 < 144.0, "{ca10} {ca50} {ca90}");
    // A single Wiebe fits the corrected burn within a few per cent of the burn fraction (the
    // DME's early releases and the premixed spike are what it misses); its start lies before
    // CA10 and within 15° of the injection.
    let w = &s["wiebe"];
    println!("Wiebe: {w}");
    assert!(f(&w["rms"]) < 0.05, "{w}");
    assert!(f(&w["start_deg"]) > -9.6 - 15.0 && f(&w["start_deg"]) < ca10, "{w}");
    // Cycle by cycle: IMEP is linear in p, so the mean of the cycles' gross IMEPs is the
    // ensemble's; a steady diesel point varies by a few per cent at most (COV below 5 %).
    let cs = &cor["cycles"];
    assert_eq!(cs["per_cycle"].as_array().unwrap().len(), 60);
    let (im, cov) = (f(&cs["imep_mean_bar"]), f(&cs["imep_cov_pct"]));
    println!("cycle by cycle: IMEP {im:.4} bar, COV {cov:.3} %, σ CA50 {:.3}°", f(&cs["ca50_std_deg"]));
    assert!((im - imep(cor)).abs() < 1e-9 * im, "{im} vs {}", imep(cor));
    assert!(cov > 0.0 && cov < 5.0, "COV {cov}");
    // Every cycle on its own releases about its fuel's energy (0.8–1.2: the ensemble's bounds
    // widened by one cycle's noise) and burns half of it within 10° of the ensemble's CA50.
    // Until the single-zone properties were held inside the fits' range, three cycles whose
    // IVC sample lies near zero pressure read 6.8e12 J and CA50 at 18.9°.
    // Read between the ensemble's burn bounds, the cycles' burns average to the ensemble's
    // (at fixed bounds the burn is linear in p but for γ(T)).
    let burns: Vec<f64> = cs["per_cycle"].as_array().unwrap().iter().map(|c| f(&c["burn_j"])).collect();
    let mean_burn = burns.iter().sum::<f64>() / burns.len() as f64;
    let ens_burn = f(&s["burn_j"]);
    println!("cycle by cycle: burn {mean_burn:.3} J (ensemble {ens_burn:.3} J)");
    assert!((mean_burn - ens_burn).abs() < 5e-3 * ens_burn, "{mean_burn} vs {ens_burn}");
    let fuel = f(&cor["fuel_energy_j"]);
    for c in cs["per_cycle"].as_array().unwrap() {
        let b = f(&c["burn_j"]) / fuel;
        assert!((0.8..=1.2).contains(&b), "cycle {}: burn / fuel energy {b}", c["cycle"]);
        assert!((f(&c["ca50_deg"]) - ca50).abs() < 10.0, "cycle {}: CA50 {}", c["cycle"], c["ca50_deg"]);
    }
    // 3. The same corrections on the motored trace halve its apparent (spurious) release.
    let mot_csv = dir.join("motored.csv");
    import_cli(&motored, &mot_csv, 1, 60, YanmarTrace::Motored).unwrap();
    let mut g = Vec::new();
    for (name, ov) in [("mraw", Overrides::default()), ("mcorrected", corrected)] {
        let out = dir.join(name);
        std::fs::create_dir_all(&out).unwrap();
        println!("{}", run_cli(&model, &mot_csv, ov, &out).unwrap());
        g.push(f(&json(&out.join("heat_release.json"))["summary"]["gross_j"]));
    }
    assert!(g[1].abs() < 0.6 * g[0].abs(), "motored gross release {} → {} J", g[0], g[1]);
    let _ = std::fs::remove_dir_all(&dir);
}
