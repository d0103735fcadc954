//! Pressure-only measured data in memory: cycles of one cylinder-pressure channel on a common
//! crank-angle grid, the known test inputs (the JSON sidecar), ensemble statistics and the
//! noise estimate.
//!
//! On disk (see [`super::load`]): a CSV with the header `cycle,crank_deg,p_cyl1_bar`
//! (crank angle in ° ATDC of firing TDC, pressure absolute in bar, the rows of one cycle
//! together and in increasing crank angle) plus a sidecar `<name>.csv.json` holding
//! [`TestInputs`].

use super::error::PressureError;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The one pressure channel of the format (cylinder 1, bar).
pub const CHANNEL: &str = "p_cyl1_bar";

/// The CSV header, exactly.
pub const CSV_HEADER: [&str; 3] = ["cycle", "crank_deg", CHANNEL];

/// Fewest cycles a file may hold: the noise is estimated from the cycle-to-cycle scatter.
pub const MIN_CYCLES: usize = 2;

/// Known inputs of the test, from the sidecar JSON (`<data>.csv.json`). `null` = not known.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestInputs {
    /// Format version (1).
    pub schema_version: u32,
    /// Engine, free text.
    pub engine: String,
    /// Where the data come from (citation, licence).
    pub source: String,
    /// Whether the trace is motored (no fuel). The closed-cycle model only does motored traces.
    pub motored: bool,
    /// Engine speed \[rpm\].
    pub speed_rpm: f64,
    /// Intake (manifold) pressure \[bar, absolute\].
    pub intake_pressure_bar: f64,
    /// Intake air temperature \[K\], if measured.
    pub intake_temperature_k: Option<f64>,
    /// Combustion-chamber wall temperature \[K\], if measured.
    pub wall_temperature_k: Option<f64>,
    /// Pressure-sensor noise σ \[bar\] from the sensor's specification, if known.
    pub sensor_noise_bar: Option<f64>,
    /// Smallest pressure step the acquisition resolves \[bar\], if known.
    pub sensor_resolution_bar: Option<f64>,
    /// Start of injection \[° ATDC\], if fired and known (where the heat-release analysis
    /// switches on Woschni's combustion term).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub injection_deg_atdc: Option<f64>,
    /// Fuels burned in the test (empty when motored or not known).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fuels: Vec<FuelFlow>,
    /// Free-text notes (how each value was obtained).
    #[serde(default)]
    pub notes: Vec<String>,
}

/// One fuel of a fired test: its mass flow and lower heating value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuelFlow {
    /// Name, free text.
    pub name: String,
    /// Mass flow \[g/s\].
    pub mass_flow_g_s: f64,
    /// Lower heating value \[MJ/kg\].
    pub lhv_mj_per_kg: f64,
}

impl TestInputs {
    /// Fuel energy supplied per cycle of a 4-stroke engine \[J\]: Σ ṁ_i LHV_i · 120/n
    /// (n \[rpm\]); `None` without fuels.
    pub fn fuel_energy_per_cycle_j(&self) -> Option<f64> {
        if self.fuels.is_empty() {
            return None;
        }
        let per_s: f64 = self.fuels.iter().map(|f| f.mass_flow_g_s * 1e-3 * f.lhv_mj_per_kg * 1e6).sum();
        Some(per_s * 120.0 / self.speed_rpm)
    }
}

/// Cycles of cylinder pressure on one crank-angle grid.
#[derive(Clone, Debug)]
pub struct PressureData {
    /// Crank angle \[° ATDC of firing TDC\], strictly increasing, uniform step.
    pub crank_deg: Vec<f64>,
    /// Cycle numbers as in the file.
    pub cycle_ids: Vec<u32>,
    /// Pressure \[bar\], `p_bar\[cycle\]\[angle\]`.
    pub p_bar: Vec<Vec<f64>>,
    /// The known test inputs.
    pub inputs: TestInputs,
}

/// Noise of the pressure trace, estimated from the data.
///
/// Method: the deviations of each cycle from the ensemble mean of its file are split into a
/// per-cycle constant (pegging scatter, σ_offset: standard deviation over cycles of each
/// cycle's mean deviation in the window) and the remainder (σ_white: pooled standard
/// deviation about that constant), both with the n/(n−1) correction. The high-frequency
/// estimator σ_hf = rms(second difference)/√6 of each cycle is reported beside it as a check
/// (it sees only the white part, and is biased low if the sensor chain low-passes the noise).
#[derive(Clone, Debug, Serialize)]
pub struct NoiseEstimate {
    /// Cycles used.
    pub n_cycles: usize,
    /// Points per cycle used.
    pub n_points: usize,
    /// σ of the per-sample (white) part \[bar\].
    pub white_bar: f64,
    /// σ of the per-cycle constant (pegging scatter) \[bar\].
    pub offset_bar: f64,
    /// Total cycle-to-cycle σ, sqrt(white² + offset²) \[bar\].
    pub total_bar: f64,
    /// High-frequency (second-difference) estimator \[bar\].
    pub hf_bar: f64,
    /// One line saying how it was estimated.
    pub method: String,
}

impl NoiseEstimate {
    /// Noise of the ensemble mean of `n_cycles` cycles at one angle, white part \[bar\].
    pub fn mean_white_bar(&self) -> f64 {
        self.white_bar / (self.n_cycles as f64).sqrt()
    }
    /// Noise of the ensemble mean's common offset \[bar\].
    pub fn mean_offset_bar(&self) -> f64 {
        self.offset_bar / (self.n_cycles as f64).sqrt()
    }
    /// Expected RMS of the residual of a perfect model against the ensemble mean \[bar\].
    pub fn mean_total_bar(&self) -> f64 {
        self.total_bar / (self.n_cycles as f64).sqrt()
    }
}

/// Path of the sidecar of a data file: the same name with `.json` appended.
pub fn sidecar_path(csv: &Path) -> PathBuf {
    let mut s = csv.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

impl PressureData {
    /// Number of cycles.
    pub fn n_cycles(&self) -> usize {
        self.p_bar.len()
    }

    /// Crank-angle step \[°\].
    pub fn step_deg(&self) -> f64 {
        if self.crank_deg.len() < 2 { f64::NAN } else { self.crank_deg[1] - self.crank_deg[0] }
    }

    /// Ensemble mean over the cycles at each angle \[bar\].
    pub fn ensemble_mean(&self) -> Vec<f64> {
        let n = self.n_cycles().max(1) as f64;
        (0..self.crank_deg.len()).map(|i| self.p_bar.iter().map(|c| c[i]).sum::<f64>() / n).collect()
    }

    /// Indices of the grid points with `lo ≤ θ ≤ hi` (a small tolerance for rounding).
    pub fn index_range(&self, lo_deg: f64, hi_deg: f64) -> std::ops::Range<usize> {
        let tol = 1e-6;
        let a = self.crank_deg.iter().position(|&t| t >= lo_deg - tol).unwrap_or(self.crank_deg.len());
        let b = self.crank_deg.iter().rposition(|&t| t <= hi_deg + tol).map(|i| i + 1).unwrap_or(0);
        a..b.max(a)
    }

    /// The cycles numbered `first ..= first + n − 1` (by cycle number).
    pub fn select_cycles(&self, first: u32, n: usize) -> Result<PressureData, PressureError> {
        let want: Vec<u32> = (0..n as u32).map(|k| first + k).collect();
        let mut p = Vec::with_capacity(n);
        for id in &want {
            match self.cycle_ids.iter().position(|c| c == id) {
                Some(i) => p.push(self.p_bar[i].clone()),
                None => {
                    return Err(PressureError::Analysis(format!(
                        "cycle {id} is not in the data (cycles {}..={} present)",
                        self.cycle_ids.first().copied().unwrap_or(0),
                        self.cycle_ids.last().copied().unwrap_or(0)
                    )));
                }
            }
        }
        Ok(PressureData { crank_deg: self.crank_deg.clone(), cycle_ids: want, p_bar: p, inputs: self.inputs.clone() })
    }

    /// Split after the first `k` cycles (fit, validation).
    pub fn split_at(&self, k: usize) -> (PressureData, PressureData) {
        let k = k.min(self.n_cycles());
        let part = |r: std::ops::Range<usize>| PressureData {
            crank_deg: self.crank_deg.clone(),
            cycle_ids: self.cycle_ids[r.clone()].to_vec(),
            p_bar: self.p_bar[r].to_vec(),
            inputs: self.inputs.clone(),
        };
        (part(0..k), part(k..self.n_cycles()))
    }

    /// Estimate the noise over the index range `r` ([`NoiseEstimate`]).
    pub fn estimate_noise(&self, r: std::ops::Range<usize>) -> NoiseEstimate {
        let n = self.n_cycles();
        let np = r.len();
        let mean = self.ensemble_mean();
        let (mut ss_white, mut offsets) = (0.0, Vec::with_capacity(n));
        let mut hf = (0.0, 0usize);
        for c in &self.p_bar {
            let d: Vec<f64> = r.clone().map(|i| c[i] - mean[i]).collect();
            let m = d.iter().sum::<f64>() / np.max(1) as f64;
            offsets.push(m);
            ss_white += d.iter().map(|v| (v - m).powi(2)).sum::<f64>();
            for i in r.start + 1..r.end.saturating_sub(1) {
                hf.0 += (c[i + 1] - 2.0 * c[i] + c[i - 1]).powi(2);
                hf.1 += 1;
            }
        }
        let corr = n as f64 / (n as f64 - 1.0).max(1.0);
        let white = (ss_white / (n * np).max(1) as f64 * corr).sqrt();
        let offset_var = offsets.iter().map(|m| m * m).sum::<f64>() / n.max(1) as f64 * corr;
        // The white part contributes σ_w²/np to each cycle's mean deviation: remove it.
        let offset = (offset_var - white * white / np.max(1) as f64).max(0.0).sqrt();
        let hf_bar = (hf.0 / hf.1.max(1) as f64 / 6.0).sqrt();
        NoiseEstimate {
            n_cycles: n,
            n_points: np,
            white_bar: white,
            offset_bar: offset,
            total_bar: (white * white + offset * offset).sqrt(),
            hf_bar,
            method: "cycle-to-cycle scatter about the ensemble mean, split into a per-cycle offset and a white remainder; second-difference estimator as a check".into(),
        }
    }

    /// Write the CSV (`cycle,crank_deg,p_cyl1_bar`, numbers in shortest round-trip form) and
    /// its sidecar ([`sidecar_path`]).
    pub fn write_csv(&self, path: &Path) -> Result<(), PressureError> {
        let io = |p: &Path, e| PressureError::Io { path: p.display().to_string(), action: "cannot write", source: e };
        let f = std::fs::File::create(path).map_err(|e| io(path, e))?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "{}", CSV_HEADER.join(",")).map_err(|e| io(path, e))?;
        for (id, c) in self.cycle_ids.iter().zip(&self.p_bar) {
            for (t, p) in self.crank_deg.iter().zip(c) {
                writeln!(w, "{id},{t},{p}").map_err(|e| io(path, e))?;
            }
        }
        w.flush().map_err(|e| io(path, e))?;
        let side = sidecar_path(path);
        let text = serde_json::to_string_pretty(&self.inputs).map_err(|e| PressureError::Analysis(e.to_string()))?;
        std::fs::write(&side, text + "\n").map_err(|e| io(&side, e))?;
        Ok(())
    }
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
            wall_temperature_k: None,
            sensor_noise_bar: None,
            sensor_resolution_bar: None,
            injection_deg_atdc: None,
            fuels: Vec::new(),
            notes: vec![],
        }
    }

    #[test]
    fn noise_estimate_separates_per_cycle_offsets_from_white_noise() {
        // Deterministic pseudo-noise: white part ±0.2 (σ 0.2), offsets ±0.1 per cycle.
        let np = 2000;
        let mut p = Vec::new();
        for c in 0..40 {
            let off = if c % 2 == 0 { 0.1 } else { -0.1 };
            p.push((0..np).map(|i| 10.0 + off + if (i * 7 + c * 3) % 2 == 0 { 0.2 } else { -0.2 }).collect());
        }
        let d = PressureData {
            crank_deg: (0..np).map(|i| i as f64 * 0.2).collect(),
            cycle_ids: (1..=40).collect(),
            p_bar: p,
            inputs: inputs(),
        };
        let n = d.estimate_noise(0..np);
        assert!((n.offset_bar - 0.1).abs() < 0.01, "{n:?}");
        assert!((n.white_bar - 0.2).abs() < 0.02, "{n:?}");
    }

    #[test]
    fn select_and_split_cycles() {
        let d = PressureData {
            crank_deg: vec![0.0, 1.0],
            cycle_ids: vec![1, 2, 3, 4],
            p_bar: vec![vec![1.0, 2.0], vec![2.0, 3.0], vec![3.0, 4.0], vec![4.0, 5.0]],
            inputs: inputs(),
        };
        let s = d.select_cycles(2, 2).unwrap();
        assert_eq!(s.cycle_ids, vec![2, 3]);
        assert_eq!(s.ensemble_mean(), vec![2.5, 3.5]);
        assert!(d.select_cycles(4, 2).is_err());
        let (a, b) = d.split_at(1);
        assert_eq!((a.n_cycles(), b.n_cycles()), (1, 3));
        assert_eq!(d.index_range(0.5, 5.0), 1..2);
    }
}
