//! Importer of the Yanmar L100V text layout of C. Depcik's heat-release package
//! (`depcik/heat-release`, GPL-3.0): tab-separated, one row per crank angle, the first
//! column the crank angle in ° ATDC of firing TDC, then one column per cycle, pressure in
//! bar. The first row holds one constant pegging value in every cycle column; it is not a
//! sample and is dropped (its value is kept in the notes).

use super::data::{FuelFlow, PressureData, TestInputs};
use super::error::PressureError;
use std::path::Path;

/// Speed of the Yanmar motoring file \[rpm\]: not stated separately; the fired point's speed
/// from `Input Required for HR2022.xlsx` is the best estimate (data README).
pub const YANMAR_SPEED_RPM: f64 = 1799.90256;
/// Intake pressure of the Yanmar test \[bar\] (sheet: 101325 Pa).
pub const YANMAR_INTAKE_BAR: f64 = 1.01325;

/// The fired point of the Yanmar test (operating-point sheet `Input Required for HR2022.xlsx`,
/// data README): start of injection \[° ATDC\], ULSD injected \[g/s\], DME added with the
/// intake air \[g/s\].
pub const YANMAR_FIRED_SOI_DEG: f64 = -9.6;
/// ULSD mass flow of the fired point \[g/s\] (sheet: 1.93256e-4 kg/s).
pub const YANMAR_FIRED_DIESEL_G_S: f64 = 0.193256;
/// DME mass flow of the fired point \[g/s\] (sheet: 6.5004e-5 kg/s).
pub const YANMAR_FIRED_DME_G_S: f64 = 0.065004;
/// Lower heating values \[MJ/kg\], not in the sheet: diesel 42.5 and DME 27.6 (Arcoumanis et
/// al. 2008, Fuel 87:1014, Table 1; quoted DME values range 27.6–28.9 MJ/kg, which moves
/// the fuel energy per cycle by ±0.8 %).
pub const LHV_DIESEL_MJ_KG: f64 = 42.5;
/// See [`LHV_DIESEL_MJ_KG`].
pub const LHV_DME_MJ_KG: f64 = 27.6;

/// Which Yanmar file is imported: the motoring file, or the fired point (18 N m, ULSD with
/// DME assist), whose sidecar then carries the injection angle and the fuels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum YanmarTrace {
    /// `YanmarL100vMotoringv2014.txt`.
    Motored,
    /// `18.0NM_DME_ULSD_18ESRRaw.txt`.
    Fired,
}

/// Read a Yanmar-layout text file into [`PressureData`] (cycles numbered 1, 2, … by column).
///
/// Checks: every row has the same number of fields, every field is a finite number, the
/// crank angle increases in a uniform step, the pressures look like bar. The test inputs are
/// those of the data README (speed, intake pressure); the wall and intake temperatures and
/// the sensor noise are not known (`null`); the resolution is estimated from the data (the
/// most frequent step between distinct pressure values).
pub fn import_yanmar_txt(path: &Path, kind: YanmarTrace) -> Result<PressureData, PressureError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PressureError::Io {
        path: file.clone(),
        action: "cannot read",
        source: e,
    })?;
    parse_yanmar_txt(&text, &file, kind)
}

/// Parse Yanmar-layout text (see [`import_yanmar_txt`]); `file` names it in errors.
pub fn parse_yanmar_txt(text: &str, file: &str, kind: YanmarTrace) -> Result<PressureData, PressureError> {
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut width = None;
    for (k, line) in text.lines().enumerate() {
        let ln = k + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').map(str::trim).filter(|f| !f.is_empty()).collect();
        let w = *width.get_or_insert(fields.len());
        if fields.len() != w {
            return Err(PressureError::data(
                file,
                Some(ln),
                None,
                format!("{} fields", fields.len()),
                format!("{w} tab-separated fields (crank angle + one per cycle), as on the first row"),
            ));
        }
        if w < 3 {
            return Err(PressureError::data(
                file,
                Some(ln),
                None,
                format!("{w} field(s)"),
                "a crank angle and at least 2 cycle columns",
            ));
        }
        let mut vals = Vec::with_capacity(w);
        for (j, f) in fields.iter().enumerate() {
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() => vals.push(v),
                _ => {
                    let col = if j == 0 { "1 (crank angle)".to_string() } else { format!("{} (cycle {j})", j + 1) };
                    return Err(PressureError::data(file, Some(ln), Some(&col), format!("\"{f}\""), "a finite number"));
                }
            }
        }
        rows.push((ln, vals));
    }
    if rows.len() < 4 {
        return Err(PressureError::data(file, None, None, format!("{} rows", rows.len()), "at least 4 crank angles"));
    }
    let n_cyc = rows[0].1.len() - 1;
    let fired = kind == YanmarTrace::Fired;
    let mut notes = vec![
        format!(
            "imported by dieselsim::pressure::import_yanmar_txt from the Yanmar L100V {} file of C. Depcik's heat-release package (depcik/heat-release, GPL-3.0)",
            if fired { "fired (18 N m, ULSD with DME assist)" } else { "motoring" }
        ),
        if fired {
            "speed_rpm, injection_deg_atdc and the fuel mass flows from the operating-point sheet; lower heating values from Arcoumanis et al. 2008 (not in the sheet); the sheet's combustion efficiency is 0.9799".to_string()
        } else {
            "speed_rpm: the motoring file states no speed; the fired point's 1799.9 rpm (operating-point sheet) is the best estimate".to_string()
        },
        "intake_pressure_bar: 101325 Pa from the operating-point sheet".to_string(),
        "intake and wall temperatures not measured (the sheet's 400 K wall temperature is its default)".to_string(),
    ];
    // A first row that is one constant in every cycle is the pegging value, not a sample.
    let first = &rows[0].1[1..];
    if first.iter().all(|v| *v == first[0]) {
        notes.push(format!(
            "first row ({}°, the constant pegging value {} bar in every cycle) dropped",
            rows[0].1[0], first[0]
        ));
        rows.remove(0);
    }
    let step = rows[1].1[0] - rows[0].1[0];
    for w in rows.windows(2) {
        let d = w[1].1[0] - w[0].1[0];
        if d <= 0.0 || (d - step).abs() > 1e-6 * step.abs() {
            return Err(PressureError::data(
                file,
                Some(w[1].0),
                Some("1 (crank angle)"),
                format!("{} after {}", w[1].1[0], w[0].1[0]),
                format!("crank angle increasing in uniform steps of {step}°"),
            ));
        }
    }
    let (mut pmax, mut pmax_line) = (f64::NEG_INFINITY, 0);
    for (ln, r) in &rows {
        for v in &r[1..] {
            if *v > pmax {
                (pmax, pmax_line) = (*v, *ln);
            }
        }
    }
    if !(super::load::P_PEAK_MIN_BAR..=super::load::P_MAX_PLAUSIBLE_BAR).contains(&pmax) {
        return Err(PressureError::data(
            file,
            Some(pmax_line),
            None,
            format!("highest pressure {pmax}"),
            format!(
                "a pressure in bar peaking between {} and {}",
                super::load::P_PEAK_MIN_BAR,
                super::load::P_MAX_PLAUSIBLE_BAR
            ),
        ));
    }
    let crank_deg: Vec<f64> = rows.iter().map(|r| r.1[0]).collect();
    let p_bar: Vec<Vec<f64>> = (1..=n_cyc).map(|j| rows.iter().map(|r| r.1[j]).collect()).collect();
    let resolution = estimate_resolution(&p_bar);
    if let Some(r) = resolution {
        notes.push(format!(
            "sensor_resolution_bar {r:.5}: estimated by the importer (most frequent step between distinct pressure values)"
        ));
    }
    let inputs = TestInputs {
        schema_version: 1,
        engine: if fired {
            "Yanmar L100V, single-cylinder 4-stroke DI diesel, fired at 18 N m (ULSD with DME assist)".into()
        } else {
            "Yanmar L100V, single-cylinder 4-stroke DI diesel, motored".into()
        },
        source: format!(
            "C. Depcik, depcik/heat-release (GPL-3.0), {}",
            Path::new(file).file_name().map_or(file.into(), |n| n.to_string_lossy())
        ),
        motored: !fired,
        speed_rpm: YANMAR_SPEED_RPM,
        intake_pressure_bar: YANMAR_INTAKE_BAR,
        intake_temperature_k: None,
        wall_temperature_k: None,
        sensor_noise_bar: None,
        sensor_resolution_bar: resolution,
        injection_deg_atdc: fired.then_some(YANMAR_FIRED_SOI_DEG),
        fuels: if fired {
            vec![
                FuelFlow {
                    name: "ULSD".into(),
                    mass_flow_g_s: YANMAR_FIRED_DIESEL_G_S,
                    lhv_mj_per_kg: LHV_DIESEL_MJ_KG,
                },
                FuelFlow { name: "DME".into(), mass_flow_g_s: YANMAR_FIRED_DME_G_S, lhv_mj_per_kg: LHV_DME_MJ_KG },
            ]
        } else {
            Vec::new()
        },
        notes,
    };
    Ok(PressureData { crank_deg, cycle_ids: (1..=n_cyc as u32).collect(), p_bar, inputs })
}

/// The most frequent step between sorted distinct pressure values \[bar\], counted in units
/// of 1e-5 bar (the file's printed precision), ignoring steps below 1e-4 bar (print
/// rounding); `None` when there is no clear quantisation.
pub fn estimate_resolution(p_bar: &[Vec<f64>]) -> Option<f64> {
    let mut v: Vec<i64> = p_bar.iter().flatten().map(|p| (p * 1e5).round() as i64).collect();
    v.sort_unstable();
    v.dedup();
    let mut counts = std::collections::BTreeMap::new();
    for w in v.windows(2) {
        let d = w[1] - w[0];
        if d >= 10 {
            *counts.entry(d).or_insert(0usize) += 1;
        }
    }
    // Merge neighbouring counts (±1e-5 rounding of the printed values).
    let best = counts
        .keys()
        .map(|&d| (d, (d - 1..=d + 1).map(|e| counts.get(&e).copied().unwrap_or(0)).sum::<usize>()))
        .max_by_key(|&(_, n)| n)?;
    let total: usize = counts.values().sum();
    if best.1 * 4 < total {
        return None; // no dominant step
    }
    let (num, den) = (best.0 - 1..=best.0 + 1)
        .map(|e| (e as f64 * counts.get(&e).copied().unwrap_or(0) as f64, counts.get(&e).copied().unwrap_or(0) as f64))
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    Some(num / den * 1e-5)
}

/// Import a Yanmar-layout file and write cycles `first_cycle ..= first_cycle + n_cycles − 1`
/// to `out_csv` (and its sidecar). Returns a one-paragraph summary for the command line
/// (`dieselsim import-yanmar`).
pub fn import_cli(
    txt: &Path,
    out_csv: &Path,
    first_cycle: u32,
    n_cycles: usize,
    kind: YanmarTrace,
) -> Result<String, String> {
    let all = import_yanmar_txt(txt, kind).map_err(|e| e.to_string())?;
    let part = all.select_cycles(first_cycle, n_cycles).map_err(|e| e.to_string())?;
    if let Some(dir) = out_csv.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    }
    part.write_csv(out_csv).map_err(|e| e.to_string())?;
    let mean = part.ensemble_mean();
    let (i, pk) = mean.iter().enumerate().fold((0, f64::MIN), |a, (i, &p)| if p > a.1 { (i, p) } else { a });
    Ok(format!(
        "imported {} of {} cycles (cycles {}–{}) from {}: {} angles {}…{}° ATDC step {:.3}°, ensemble peak {:.2} bar at {:.1}° ATDC\nwrote {} and {}",
        part.n_cycles(),
        all.n_cycles(),
        first_cycle,
        first_cycle as usize + n_cycles - 1,
        txt.display(),
        part.crank_deg.len(),
        part.crank_deg[0],
        part.crank_deg[part.crank_deg.len() - 1],
        part.step_deg(),
        pk,
        part.crank_deg[i],
        out_csv.display(),
        super::data::sidecar_path(out_csv).display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 cycles × (pegging row + 6 angles).
    fn small() -> String {
        let mut s = String::from("-180.00000\t0.98\t0.98\t0.98\t\n");
        for k in 1..=6 {
            let th = -180.0 + 0.2 * k as f64;
            let p = [1.0 + k as f64, 1.1 + k as f64, 0.9 + k as f64 * 2.0];
            s += &format!("{th:.5}\t{:.5}\t{:.5}\t{:.5}\t\n", p[0], p[1], p[2]);
        }
        s
    }

    #[test]
    fn small_file_imports_and_round_trips_through_the_csv_format() {
        let d = parse_yanmar_txt(&small(), "s.txt", YanmarTrace::Motored).unwrap();
        assert_eq!(d.n_cycles(), 3);
        assert_eq!(d.crank_deg.len(), 6, "pegging row dropped");
        assert_eq!(d.crank_deg[0], -179.8);
        assert_eq!(d.p_bar[2][5], 12.9);
        assert!(d.inputs.notes.iter().any(|n| n.contains("pegging value 0.98")));
        let dir = std::env::temp_dir().join(format!("dieselsim_import_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("s.csv");
        d.write_csv(&csv).unwrap();
        let back = crate::pressure::load::load_pressure_csv(&csv).unwrap();
        assert_eq!(back.p_bar, d.p_bar);
        assert_eq!(back.crank_deg, d.crank_deg);
        assert_eq!(back.inputs, d.inputs);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn ragged_rows_and_bad_numbers_are_rejected_with_line_and_column() {
        let s = small().replacen("\t2.10000", "", 1);
        match parse_yanmar_txt(&s, "s.txt", YanmarTrace::Motored) {
            Err(PressureError::Data { line: Some(2), .. }) => {}
            other => panic!("{other:?}"),
        }
        let s = small().replacen("2.10000", "abc", 1);
        match parse_yanmar_txt(&s, "s.txt", YanmarTrace::Motored) {
            Err(PressureError::Data { line: Some(2), column: Some(c), .. }) => assert!(c.contains("cycle 2"), "{c}"),
            other => panic!("{other:?}"),
        }
        let s = small().replacen("-179.40000", "-179.30000", 1);
        assert!(matches!(
            parse_yanmar_txt(&s, "s.txt", YanmarTrace::Motored),
            Err(PressureError::Data { line: Some(4), .. })
        ));
    }

    #[test]
    fn resolution_is_the_dominant_step() {
        let q = 0.0061;
        let p = vec![(0..200).map(|k| 1.0 + q * (k * 3 % 97) as f64).collect::<Vec<_>>()];
        let r = estimate_resolution(&p).unwrap();
        assert!((r - q).abs() < 2e-5, "{r}");
    }
}
