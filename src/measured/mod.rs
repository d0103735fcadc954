//! Measured test-bed data: the CSV format, its JSON sidecar, loading with checks, writing.
//!
//! **Format** (README, "Measured data"): a CSV whose header has `t_s` (time from the start of
//! the test's transient, s) and any of `crank_deg` (crank angle of cylinder 1 in its 720°
//! cycle, firing TDC = 0 or any fixed origin; it may wrap), `speed_rpm`, `rack_pct`,
//! `boost_bar` (absolute), `tc_speed_rpm`, `p_cyl1_bar`…`p_cylN_bar` (absolute),
//! `T_boost_K`, `T_exh_K`. Rows are samples (per °CA or in time). The sidecar `DATA.csv.json`
//! holds the test's known inputs (the scenario: load and lever schedules, ambient, oil) and
//! each sensor's stated noise and resolution.

pub mod sensors;

use crate::config::ScenarioConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// A problem with a measured-data file: where it is and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct DataError {
    /// File.
    pub file: String,
    /// 1-based line of the CSV (header = 1), if the problem has one.
    pub line: Option<usize>,
    /// Column name, if the problem has one.
    pub column: Option<String>,
    /// What is wrong, with the value and what was expected.
    pub message: String,
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ", line {l}")?;
        }
        if let Some(c) = &self.column {
            write!(f, ", column {c}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for DataError {}

/// Stated properties of one sensor (sidecar).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Standard deviation of the sensor's noise, in the channel's unit.
    pub noise: f64,
    /// Resolution (quantisation step), in the channel's unit (0: none).
    pub resolution: f64,
}

/// The sidecar: the test's known inputs and its sensors.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    /// Format version (1).
    pub schema_version: u32,
    /// The scenario that drove the test (the same format as `scenarios/*.json`).
    pub scenario: ScenarioConfig,
    /// Stated noise and resolution per channel.
    #[serde(default)]
    pub sensors: BTreeMap<String, SensorSpec>,
}

/// Measured (or synthetic) test-bed data.
#[derive(Clone, Debug)]
pub struct MeasuredData {
    /// Sample times from the start of the transient \[s\].
    pub t_s: Vec<f64>,
    /// Crank angle of cylinder 1 as recorded \[°CA\], if present (may wrap at 720°).
    pub crank_deg: Option<Vec<f64>>,
    /// Channels by name, in file order, each as long as `t_s`.
    pub channels: Vec<(String, Vec<f64>)>,
    /// Sidecar.
    pub sidecar: Sidecar,
}

/// Plausible range of a channel's values, used to catch wrong units (a pressure in Pa or
/// kPa, a temperature in °C). Returns (lo, hi, expected unit) or None for an unknown name.
pub fn plausible_range(name: &str) -> Option<(f64, f64, &'static str)> {
    Some(match name {
        "speed_rpm" => (0.0, 6000.0, "rpm"),
        "rack_pct" => (-5.0, 130.0, "% of rack travel"),
        "boost_bar" => (0.3, 8.0, "bar absolute"),
        "tc_speed_rpm" => (0.0, 300_000.0, "rpm"),
        "T_boost_K" => (200.0, 600.0, "K"),
        "T_exh_K" => (250.0, 1500.0, "K"),
        n if cylinder_of(n).is_some() => (-5.0, 400.0, "bar absolute"),
        _ => return None,
    })
}

/// Cylinder number of a `p_cylK_bar` column.
pub fn cylinder_of(name: &str) -> Option<usize> {
    let k: usize = name.strip_prefix("p_cyl")?.strip_suffix("_bar")?.parse().ok()?;
    (k >= 1).then_some(k)
}

impl MeasuredData {
    /// A channel by name.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.channels.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }

    /// Sidecar path of a data file: `DATA.csv.json`.
    pub fn sidecar_path(csv: &Path) -> PathBuf {
        let mut s = csv.as_os_str().to_owned();
        s.push(".json");
        PathBuf::from(s)
    }

    /// Load `path` and its sidecar, checking everything; every problem is a [`DataError`].
    pub fn load(path: &Path) -> Result<Self, DataError> {
        let file = path.display().to_string();
        let err = |line: Option<usize>, column: Option<&str>, message: String| DataError {
            file: file.clone(),
            line,
            column: column.map(str::to_string),
            message,
        };
        let side_path = Self::sidecar_path(path);
        let side_text = std::fs::read_to_string(&side_path).map_err(|e| DataError {
            file: side_path.display().to_string(),
            line: None,
            column: None,
            message: format!("cannot read the sidecar (the test's scenario and sensors): {e}"),
        })?;
        let sidecar: Sidecar =
            crate::config::parse_json(&side_text, &side_path.display().to_string()).map_err(|e| DataError {
                file: side_path.display().to_string(),
                line: None,
                column: None,
                // The issues only: `file` already names the sidecar.
                message: e.issues.iter().map(|i| i.to_string()).collect::<Vec<_>>().join("; "),
            })?;
        let scen_issues = crate::config::validate_scenario(&sidecar.scenario);
        if let Some(i) = scen_issues.first() {
            return Err(DataError {
                file: side_path.display().to_string(),
                line: None,
                column: None,
                message: format!("scenario.{}: {}", i.path, i.message),
            });
        }
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| err(None, None, format!("cannot read: {e}")))?;
        let header: Vec<String> = rdr
            .headers()
            .map_err(|e| err(Some(1), None, format!("bad header: {e}")))?
            .iter()
            .map(String::from)
            .collect();
        if !header.iter().any(|h| h == "t_s") {
            return Err(err(Some(1), None, "no `t_s` column: expected the sample time in s".into()));
        }
        for (i, h) in header.iter().enumerate() {
            if h != "t_s" && h != "crank_deg" && plausible_range(h).is_none() {
                return Err(err(
                    Some(1),
                    Some(h),
                    "unknown column: expected t_s, crank_deg, speed_rpm, rack_pct, boost_bar, tc_speed_rpm, \
                     p_cyl1_bar..p_cylN_bar, T_boost_K or T_exh_K"
                        .into(),
                ));
            }
            if header[..i].contains(h) {
                return Err(err(Some(1), Some(h), "column appears twice".into()));
            }
        }
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
        for (r, rec) in rdr.records().enumerate() {
            let line = r + 2;
            let rec = rec.map_err(|e| err(Some(line), None, format!("bad row: {e}")))?;
            if rec.len() != header.len() {
                return Err(err(Some(line), None, format!("{} fields: expected {}", rec.len(), header.len())));
            }
            for (j, field) in rec.iter().enumerate() {
                let v: f64 = field
                    .parse()
                    .map_err(|_| err(Some(line), Some(&header[j]), format!("\"{field}\" is not a number")))?;
                if !v.is_finite() {
                    return Err(err(Some(line), Some(&header[j]), format!("{field} is not a finite number")));
                }
                cols[j].push(v);
            }
        }
        let n = cols[0].len();
        if n < 3 {
            return Err(err(None, None, format!("{n} samples: expected at least 3")));
        }
        let it = header.iter().position(|h| h == "t_s").unwrap_or(0);
        let t = &cols[it];
        let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        for (i, dt) in dts.iter().enumerate() {
            if *dt <= 0.0 {
                return Err(err(
                    Some(i + 3),
                    Some("t_s"),
                    format!("time {} after {}: expected strictly increasing time", t[i + 1], t[i]),
                ));
            }
        }
        dts.sort_by(f64::total_cmp);
        let median_dt = dts[dts.len() / 2];
        for (i, w) in t.windows(2).enumerate() {
            if w[1] - w[0] > 5.0 * median_dt {
                return Err(err(
                    Some(i + 3),
                    Some("t_s"),
                    format!(
                        "gap of {:.6} s between {} and {} s: expected samples every {:.6} s or so (median step)",
                        w[1] - w[0],
                        w[0],
                        w[1],
                        median_dt
                    ),
                ));
            }
        }
        let mut crank = None;
        let mut channels = Vec::new();
        for (j, h) in header.iter().enumerate() {
            if j == it {
                continue;
            }
            let v = std::mem::take(&mut cols[j]);
            if h == "crank_deg" {
                for (i, c) in v.iter().enumerate() {
                    if !(-720.0..=1440.0).contains(c) {
                        return Err(err(
                            Some(i + 2),
                            Some(h),
                            format!("{} is out of range: expected degrees of a 720° cycle", crate::error::Num(*c)),
                        ));
                    }
                }
                // Per-°CA sampling: between samples the angle advances, or wraps once.
                for (i, w) in v.windows(2).enumerate() {
                    let d = (w[1] - w[0]).rem_euclid(720.0);
                    if d == 0.0 || d > 90.0 {
                        return Err(err(
                            Some(i + 3),
                            Some(h),
                            format!(
                                "crank angle {} after {}: expected it to advance by less than 90° (or wrap at 720°)",
                                w[1], w[0]
                            ),
                        ));
                    }
                }
                crank = Some(v);
                continue;
            }
            let (lo, hi, unit) = plausible_range(h).unwrap_or((f64::MIN, f64::MAX, ""));
            if let Some(i) = v.iter().position(|x| !(lo..=hi).contains(x)) {
                return Err(err(
                    Some(i + 2),
                    Some(h),
                    format!(
                        "{} is implausible: expected {unit} between {} and {} (wrong unit?)",
                        crate::error::Num(v[i]),
                        crate::error::Num(lo),
                        crate::error::Num(hi)
                    ),
                ));
            }
            channels.push((h.clone(), v));
        }
        if channels.is_empty() {
            return Err(err(
                Some(1),
                None,
                "no measured channel: expected at least one of speed_rpm, boost_bar, …".into(),
            ));
        }
        for name in sidecar.sensors.keys() {
            if !channels.iter().any(|(n, _)| n == name) {
                return Err(DataError {
                    file: side_path.display().to_string(),
                    line: None,
                    column: Some(format!("sensors.{name}")),
                    message: "names a sensor with no column in the data".into(),
                });
            }
        }
        for (name, s) in &sidecar.sensors {
            if !(s.noise.is_finite() && s.noise >= 0.0 && s.resolution.is_finite() && s.resolution >= 0.0) {
                return Err(DataError {
                    file: side_path.display().to_string(),
                    line: None,
                    column: Some(format!("sensors.{name}")),
                    message: format!("noise {} and resolution {}: expected finite values ≥ 0", s.noise, s.resolution),
                });
            }
        }
        Ok(Self { t_s: std::mem::take(&mut cols[it]), crank_deg: crank, channels, sidecar })
    }

    /// Write the CSV and its sidecar. Numbers use the shortest round-trip format.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        use std::fmt::Write as _;
        let mut s = String::from("t_s");
        if self.crank_deg.is_some() {
            s.push_str(",crank_deg");
        }
        for (n, _) in &self.channels {
            let _ = write!(s, ",{n}");
        }
        s.push('\n');
        for i in 0..self.t_s.len() {
            let _ = write!(s, "{}", self.t_s[i]);
            if let Some(c) = &self.crank_deg {
                let _ = write!(s, ",{}", c[i]);
            }
            for (_, v) in &self.channels {
                let _ = write!(s, ",{}", v[i]);
            }
            s.push('\n');
        }
        std::fs::write(path, s).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        let side = Self::sidecar_path(path);
        let text = serde_json::to_string_pretty(&self.sidecar).map_err(|e| e.to_string())?;
        std::fs::write(&side, text).map_err(|e| format!("cannot write {}: {e}", side.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sidecar_json() -> String {
        let scen: serde_json::Value = serde_json::from_str(crate::config::DEFAULT_SCENARIO_JSON).unwrap();
        serde_json::json!({"schema_version": 1, "scenario": scen, "sensors": {"speed_rpm": {"noise": 0.5, "resolution": 0.1}}})
            .to_string()
    }

    fn write_case(name: &str, csv: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("dieselsim_measured_{}_{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("data.csv");
        std::fs::write(&p, csv).unwrap();
        std::fs::write(MeasuredData::sidecar_path(&p), sidecar_json()).unwrap();
        p
    }

    #[test]
    fn loads_a_good_file_and_round_trips() {
        let p = write_case(
            "good",
            "t_s,crank_deg,speed_rpm,boost_bar\n0,718,1180,1.06\n0.001,719,1181,1.06\n0.002,0,1180.5,1.07\n",
        );
        let d = MeasuredData::load(&p).unwrap();
        assert_eq!(d.t_s.len(), 3);
        assert_eq!(d.channel("speed_rpm").unwrap(), &[1180.0, 1181.0, 1180.5]);
        let p2 = p.with_file_name("again.csv");
        d.write(&p2).unwrap();
        let d2 = MeasuredData::load(&p2).unwrap();
        assert_eq!(d2.channels, d.channels);
        assert_eq!(d2.crank_deg, d.crank_deg);
    }

    fn load_err(name: &str, csv: &str) -> DataError {
        MeasuredData::load(&write_case(name, csv)).unwrap_err()
    }

    #[test]
    fn bad_files_give_errors_with_line_column_and_expectation() {
        let e = load_err("nan", "t_s,speed_rpm\n0,1180\n0.1,NaN\n0.2,1180\n");
        assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("speed_rpm")), "{e}");
        assert!(e.message.contains("finite"), "{e}");
        let e = load_err("order", "t_s,speed_rpm\n0,1180\n0.2,1180\n0.1,1180\n");
        assert_eq!((e.line, e.column.as_deref()), (Some(4), Some("t_s")), "{e}");
        assert!(e.message.contains("increasing"), "{e}");
        let e = load_err("gap", "t_s,speed_rpm\n0,1\n0.1,1\n0.2,1\n0.3,1\n5.0,1\n5.1,1\n");
        assert!(e.message.contains("gap"), "{e}");
        let e = load_err("unknown", "t_s,speed_rmp\n0,1\n0.1,1\n0.2,1\n");
        assert_eq!(e.column.as_deref(), Some("speed_rmp"), "{e}");
        assert!(e.message.contains("unknown column"), "{e}");
        // Cylinder pressure in kPa instead of bar.
        let e = load_err("units", "t_s,p_cyl1_bar\n0,101.3\n0.1,5500\n0.2,101\n");
        assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("p_cyl1_bar")), "{e}");
        assert!(e.message.contains("wrong unit"), "{e}");
        let e = load_err("celsius", "t_s,T_boost_K\n0,45\n0.1,45\n0.2,45\n");
        assert!(e.message.contains("implausible"), "{e}");
        let e = load_err("crank", "t_s,crank_deg,speed_rpm\n0,10,1\n0.1,10,1\n0.2,11,1\n");
        assert_eq!(e.column.as_deref(), Some("crank_deg"), "{e}");
        let e = load_err("short", "t_s,speed_rpm\n0,1\n");
        assert!(e.message.contains("at least 3"), "{e}");
        let e = load_err("text", "t_s,speed_rpm\n0,1\n0.1,fast\n0.2,1\n");
        assert!(e.message.contains("not a number"), "{e}");
        // An absurd value is echoed short, not as 301 digits.
        let e = load_err("huge", "t_s,speed_rpm\n0,1\n0.1,1e300\n0.2,1\n");
        assert!(e.message.starts_with("1e300 is implausible"), "{e}");
    }

    #[test]
    fn a_missing_or_bad_sidecar_is_reported() {
        let p = write_case("noside", "t_s,speed_rpm\n0,1\n0.1,1\n0.2,1\n");
        std::fs::remove_file(MeasuredData::sidecar_path(&p)).unwrap();
        let e = MeasuredData::load(&p).unwrap_err();
        assert!(e.file.ends_with("data.csv.json") && e.message.contains("sidecar"), "{e}");
        std::fs::write(MeasuredData::sidecar_path(&p), r#"{"schema_version":1,"scenario":{},"sensors":{}}"#).unwrap();
        let e = MeasuredData::load(&p).unwrap_err();
        assert!(e.message.contains("scenario"), "{e}");
        // A syntax error: the sidecar named once (as the file), the JSON position in the message.
        std::fs::write(MeasuredData::sidecar_path(&p), "{not json").unwrap();
        let e = MeasuredData::load(&p).unwrap_err();
        assert!(e.message.starts_with("(root): key must be a string at line 1"), "{e}");
        assert_eq!(e.to_string().matches("data.csv.json").count(), 1, "{e}");
    }
}
