//! Loader of the pressure-only data format: `cycle,crank_deg,p_cyl1_bar` CSV plus the JSON
//! sidecar of test inputs. Every rejection names the file, the line, the column, the value
//! and what was expected; nothing here panics on bad input.

use super::data::{CSV_HEADER, MIN_CYCLES, PressureData, TestInputs, sidecar_path};
use super::error::PressureError;
use crate::error::{ConfigError, Issue, Num};
use std::path::Path;

/// Highest plausible cylinder pressure in bar; above it the file is in kPa or Pa.
pub const P_MAX_PLAUSIBLE_BAR: f64 = 400.0;
/// The highest pressure of a real trace (motored or fired) exceeds this; below, MPa.
pub const P_PEAK_MIN_BAR: f64 = 3.0;
/// Lowest plausible value \[bar\]: absolute pressure with sensor noise, not a gauge pressure.
pub const P_MIN_PLAUSIBLE_BAR: f64 = -5.0;
/// Relative tolerance on the crank-angle step.
const STEP_TOL: f64 = 1e-6;

/// Load a pressure CSV and its sidecar ([`sidecar_path`]).
pub fn load_pressure_csv(path: &Path) -> Result<PressureData, PressureError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PressureError::Io {
        path: file.clone(),
        action: "cannot read",
        source: e,
    })?;
    let inputs = load_sidecar(&sidecar_path(path))?;
    parse_pressure_csv(&text, &file, inputs)
}

/// Load and check the sidecar of test inputs.
pub fn load_sidecar(path: &Path) -> Result<TestInputs, PressureError> {
    let file = path.display().to_string();
    let text = crate::config::read_text(path)?;
    let t: TestInputs = crate::config::parse_json(&text, &file)?;
    let issues = validate_inputs(&t);
    if issues.is_empty() { Ok(t) } else { Err(ConfigError { file, issues }.into()) }
}

/// Semantic checks of the test inputs (path, value, expectation).
pub fn validate_inputs(t: &TestInputs) -> Vec<Issue> {
    let mut v = Vec::new();
    let mut range = |path: &str, x: f64, lo: f64, hi: f64, what: &str| {
        if !x.is_finite() || x <= lo || x >= hi {
            v.push(Issue {
                path: path.into(),
                message: format!(
                    "{} is out of range: expected {what} between {} and {} (exclusive)",
                    Num(x),
                    Num(lo),
                    Num(hi)
                ),
            });
        }
    };
    range("speed_rpm", t.speed_rpm, 50.0, 20000.0, "an engine speed in rpm");
    range("intake_pressure_bar", t.intake_pressure_bar, 0.2, 10.0, "an absolute intake pressure in bar");
    if let Some(x) = t.intake_temperature_k {
        range("intake_temperature_k", x, 200.0, 500.0, "an intake temperature in K");
    }
    if let Some(x) = t.wall_temperature_k {
        range("wall_temperature_k", x, 250.0, 900.0, "a wall temperature in K");
    }
    if let Some(x) = t.sensor_noise_bar {
        range("sensor_noise_bar", x, 0.0, 5.0, "a noise σ in bar");
    }
    if let Some(x) = t.sensor_resolution_bar {
        range("sensor_resolution_bar", x, 0.0, 5.0, "a resolution in bar");
    }
    if let Some(x) = t.injection_deg_atdc {
        range("injection_deg_atdc", x, -90.0, 60.0, "a start of injection in ° ATDC");
    }
    for (i, f) in t.fuels.iter().enumerate() {
        range(&format!("fuels[{i}].mass_flow_g_s"), f.mass_flow_g_s, 0.0, 1000.0, "a fuel mass flow in g/s");
        range(&format!("fuels[{i}].lhv_mj_per_kg"), f.lhv_mj_per_kg, 5.0, 130.0, "a lower heating value in MJ/kg");
    }
    if t.motored && (t.injection_deg_atdc.is_some() || !t.fuels.is_empty()) {
        v.push(Issue {
            path: "motored".into(),
            message: "true, but the sidecar gives an injection angle or fuels: expected false for a fired trace".into(),
        });
    }
    if t.schema_version != 1 {
        v.push(Issue {
            path: "schema_version".into(),
            message: format!("{} is not supported: this build reads version 1", t.schema_version),
        });
    }
    v
}

/// Parse CSV text (see [`load_pressure_csv`]); `file` names it in errors.
pub fn parse_pressure_csv(text: &str, file: &str, inputs: TestInputs) -> Result<PressureData, PressureError> {
    let err = |line: Option<usize>, col: Option<&str>, value: String, expected: String| {
        PressureError::data(file, line, col, value, expected)
    };
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let header = rdr.headers().map_err(|e| err(Some(1), None, e.to_string(), "a CSV header line".into()))?.clone();
    let names: Vec<&str> = header.iter().collect();
    for (i, h) in names.iter().enumerate() {
        if !CSV_HEADER.contains(h) {
            return Err(err(
                Some(1),
                Some(&format!("{}", i + 1)),
                format!("unknown column \"{h}\""),
                format!("exactly the columns {}", CSV_HEADER.join(",")),
            ));
        }
    }
    for need in CSV_HEADER {
        if !names.contains(&need) {
            return Err(err(
                Some(1),
                None,
                format!("header \"{}\" lacks column \"{need}\"", names.join(",")),
                format!("exactly the columns {}", CSV_HEADER.join(",")),
            ));
        }
    }
    if names.len() != CSV_HEADER.len() {
        return Err(err(Some(1), None, format!("header \"{}\"", names.join(",")), "each column once".into()));
    }
    let col = |name: &str| names.iter().position(|h| *h == name).unwrap_or(0);
    let (ic, it, ip) = (col("cycle"), col("crank_deg"), col(CSV_HEADER[2]));

    // (cycle id, angles, pressures, line of each row)
    struct Cyc {
        id: u32,
        th: Vec<f64>,
        p: Vec<f64>,
        lines: Vec<usize>,
    }
    let mut cycles: Vec<Cyc> = Vec::new();
    let (mut p_max, mut p_max_line) = (f64::NEG_INFINITY, 0usize);
    let (mut p_min, mut p_min_line) = (f64::INFINITY, 0usize);
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            err(line, None, e.to_string(), "3 comma-separated fields per row".into())
        })?;
        let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
        if rec.iter().all(|f| f.is_empty()) {
            continue;
        }
        let field = |i: usize| rec.get(i).unwrap_or("");
        let id: u32 = field(ic).parse().map_err(|_| {
            err(Some(line), Some("cycle"), format!("\"{}\"", field(ic)), "a cycle number (integer ≥ 0)".into())
        })?;
        let num = |i: usize, name: &str, what: &str| -> Result<f64, PressureError> {
            let s = field(i);
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(Some(line), Some(name), format!("\"{s}\""), format!("a finite number ({what})"))),
            }
        };
        let th = num(it, "crank_deg", "crank angle in ° ATDC")?;
        let p = num(ip, CSV_HEADER[2], "absolute cylinder pressure in bar")?;
        if !(-360.0..=720.0).contains(&th) {
            return Err(err(
                Some(line),
                Some("crank_deg"),
                format!("{th}"),
                "a crank angle in ° ATDC between −360 and 720".into(),
            ));
        }
        if p > p_max {
            (p_max, p_max_line) = (p, line);
        }
        if p < p_min {
            (p_min, p_min_line) = (p, line);
        }
        match cycles.last_mut() {
            Some(c) if c.id == id => {
                c.th.push(th);
                c.p.push(p);
                c.lines.push(line);
            }
            _ => {
                if cycles.iter().any(|c| c.id == id) {
                    return Err(err(
                        Some(line),
                        Some("cycle"),
                        format!("cycle {id} appears again after other cycles"),
                        "the rows of each cycle together".into(),
                    ));
                }
                cycles.push(Cyc { id, th: vec![th], p: vec![p], lines: vec![line] });
            }
        }
    }
    if cycles.len() < MIN_CYCLES {
        return Err(err(
            None,
            None,
            format!("{} cycle(s)", cycles.len()),
            format!("at least {MIN_CYCLES} cycles (the noise is estimated from the cycle-to-cycle scatter)"),
        ));
    }
    // Units: a cylinder pressure in bar lies between about −5 (noise) and 400.
    if p_max > P_MAX_PLAUSIBLE_BAR {
        let unit = if p_max > 40_000.0 { "Pa" } else { "kPa" };
        return Err(err(
            Some(p_max_line),
            Some(CSV_HEADER[2]),
            format!("{p_max} (looks like {unit}, not bar)"),
            format!("absolute pressure in bar, at most {P_MAX_PLAUSIBLE_BAR}"),
        ));
    }
    if p_max < P_PEAK_MIN_BAR {
        return Err(err(
            Some(p_max_line),
            Some(CSV_HEADER[2]),
            format!("highest pressure {p_max} (looks like MPa or a gauge pressure, not bar)"),
            format!("a cylinder-pressure trace in bar whose peak exceeds {P_PEAK_MIN_BAR}"),
        ));
    }
    if p_min < P_MIN_PLAUSIBLE_BAR {
        return Err(err(
            Some(p_min_line),
            Some(CSV_HEADER[2]),
            format!("{p_min}"),
            format!("an absolute pressure in bar, not below {P_MIN_PLAUSIBLE_BAR}"),
        ));
    }
    // Crank-angle grid: strictly increasing, uniform, the same for every cycle.
    let c0 = &cycles[0];
    if c0.th.len() < 3 {
        return Err(err(
            c0.lines.first().copied(),
            Some("crank_deg"),
            format!("cycle {} has {} rows", c0.id, c0.th.len()),
            "at least 3 crank angles per cycle".into(),
        ));
    }
    let step = c0.th[1] - c0.th[0];
    for c in &cycles {
        for k in 1..c.th.len() {
            let d = c.th[k] - c.th[k - 1];
            if d <= 0.0 {
                return Err(err(
                    Some(c.lines[k]),
                    Some("crank_deg"),
                    format!("{} after {} in cycle {}", c.th[k], c.th[k - 1], c.id),
                    "crank angle strictly increasing within a cycle".into(),
                ));
            }
            if (d - step).abs() > STEP_TOL * step.abs().max(1e-3) {
                let what = if d > step { "a gap" } else { "an irregular step" };
                return Err(err(
                    Some(c.lines[k]),
                    Some("crank_deg"),
                    format!("{} after {} in cycle {} ({what} of {d}°)", c.th[k], c.th[k - 1], c.id),
                    format!("a uniform step of {step}° (the step of the first cycle)"),
                ));
            }
        }
        if c.th.len() != c0.th.len() || (c.th[0] - c0.th[0]).abs() > STEP_TOL * step.abs() {
            return Err(err(
                c.lines.first().copied(),
                Some("crank_deg"),
                format!("cycle {} covers {}…{}° in {} rows", c.id, c.th[0], c.th[c.th.len() - 1], c.th.len()),
                format!(
                    "the grid of cycle {}: {}…{}° in {} rows",
                    c0.id,
                    c0.th[0],
                    c0.th[c0.th.len() - 1],
                    c0.th.len()
                ),
            ));
        }
    }
    Ok(PressureData {
        crank_deg: c0.th.clone(),
        cycle_ids: cycles.iter().map(|c| c.id).collect(),
        p_bar: cycles.into_iter().map(|c| c.p).collect(),
        inputs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> TestInputs {
        TestInputs {
            schema_version: 1,
            engine: "test".into(),
            source: "synthetic".into(),
            motored: true,
            speed_rpm: 1800.0,
            intake_pressure_bar: 1.0,
            intake_temperature_k: None,
            wall_temperature_k: Some(400.0),
            sensor_noise_bar: None,
            sensor_resolution_bar: None,
            injection_deg_atdc: None,
            fuels: Vec::new(),
            notes: vec![],
        }
    }

    /// Two cycles of 5 points, peak 40 bar.
    fn good() -> String {
        let mut s = String::from("cycle,crank_deg,p_cyl1_bar\n");
        for c in 1..=2 {
            for (t, p) in [("-0.4", 1), ("-0.2", 5), ("0", 40), ("0.2", 5), ("0.4", 1)] {
                s += &format!("{c},{t},{p}\n");
            }
        }
        s
    }

    fn parse(s: &str) -> Result<PressureData, PressureError> {
        parse_pressure_csv(s, "t.csv", inputs())
    }

    fn data_err(s: &str) -> (Option<usize>, Option<String>, String, String) {
        match parse(s) {
            Err(PressureError::Data { line, column, value, expected, .. }) => (line, column, value, expected),
            other => panic!("expected a data error, got {other:?}"),
        }
    }

    #[test]
    fn good_file_loads() {
        let d = parse(&good()).unwrap();
        assert_eq!(d.n_cycles(), 2);
        assert_eq!(d.crank_deg.len(), 5);
        assert_eq!(d.p_bar[1][2], 40.0);
    }

    #[test]
    fn nan_is_rejected_with_line_and_column() {
        let s = good().replacen("40", "NaN", 1);
        let (line, col, value, expected) = data_err(&s);
        assert_eq!(line, Some(4));
        assert_eq!(col.as_deref(), Some("p_cyl1_bar"));
        assert!(value.contains("NaN") && expected.contains("finite"), "{value} / {expected}");
    }

    #[test]
    fn gap_in_crank_angle_is_rejected() {
        // Cycle 1 loses its row at 0°: −0.2 is followed by 0.2.
        let s = good().replacen("1,0,40\n", "", 1);
        let (line, col, value, _) = data_err(&s);
        assert_eq!(line, Some(4));
        assert_eq!(col.as_deref(), Some("crank_deg"));
        assert!(value.contains("gap"), "{value} at {line:?}");
    }

    #[test]
    fn non_monotone_crank_angle_is_rejected() {
        let mut s = String::from("cycle,crank_deg,p_cyl1_bar\n");
        for c in 1..=2 {
            for (t, p) in [(0.0, 1.0), (0.2, 5.0), (0.1, 40.0), (0.3, 1.0)] {
                s += &format!("{c},{t},{p}\n");
            }
        }
        let (line, col, _, expected) = data_err(&s);
        assert_eq!((line, col.as_deref()), (Some(4), Some("crank_deg")));
        assert!(expected.contains("increasing"));
    }

    #[test]
    fn unknown_and_missing_columns_are_rejected() {
        let (line, col, value, _) = data_err(&good().replacen("p_cyl1_bar", "p_cyl1_kpa", 1));
        assert_eq!((line, col.as_deref()), (Some(1), Some("3")));
        assert!(value.contains("p_cyl1_kpa"));
        let s = good().replacen("cycle,crank_deg,p_cyl1_bar", "cycle,crank_deg,p_cyl1_bar,T_K", 1);
        let (_, _, value, _) = data_err(&s);
        assert!(value.contains("T_K"), "{value}");
    }

    #[test]
    fn pressures_in_kpa_pa_or_mpa_are_rejected() {
        let kpa = good().replace(",40\n", ",4000\n");
        assert!(data_err(&kpa).2.contains("kPa"));
        let pa = good().replace(",40\n", ",4000000\n");
        assert!(data_err(&pa).2.contains("looks like Pa"));
        let mpa = good().replace(",40\n", ",0.4\n").replace(",5\n", ",0.2\n").replace(",1\n", ",0.1\n");
        assert!(data_err(&mpa).2.contains("MPa"));
    }

    #[test]
    fn too_few_cycles_is_rejected() {
        let one: String = good().lines().take(6).map(|l| format!("{l}\n")).collect();
        let (_, _, value, expected) = data_err(&one);
        assert!(value.contains("1 cycle") && expected.contains("at least 2"), "{value} / {expected}");
    }

    #[test]
    fn garbage_does_not_panic() {
        for s in [
            "",
            "\n\n",
            "cycle,crank_deg\n1,2\n",
            "cycle,crank_deg,p_cyl1_bar\nx,y,z\n",
            "a,b,c\n1,2,3,4\n",
            "cycle,crank_deg,p_cyl1_bar\n1,0,1,2\n",
        ] {
            assert!(parse(s).is_err(), "{s:?} should be rejected");
        }
        let interleaved = good().replacen("1,-0.2,", "2,-0.2,", 1);
        assert!(parse(&interleaved).is_err());
    }

    #[test]
    fn bad_sidecar_names_the_json_path() {
        let mut t = inputs();
        t.speed_rpm = -5.0;
        t.wall_temperature_k = Some(5000.0);
        let issues = validate_inputs(&t);
        let paths: Vec<&str> = issues.iter().map(|i| i.path.as_str()).collect();
        assert_eq!(paths, vec!["speed_rpm", "wall_temperature_k"]);
        assert!(issues[0].message.contains("-5"));
        let e = crate::config::parse_json::<TestInputs>(r#"{"schema_version":1,"speedrpm":1}"#, "x.json").unwrap_err();
        assert!(e.to_string().contains("speedrpm"), "{e}");
    }
}
