//! Model file of a single cylinder for pressure-only analysis (`models/yanmar_l100v.json`):
//! geometry, valve closing/opening, operating point, IVC temperature estimate, heat-transfer
//! correlation and the optional mechanism blocks of the catalogue
//! ([`crate::mechanisms`]) that act on a pressure trace. Unknown keys are rejected; every
//! semantic problem is reported with its JSON path, its value and what was expected.

use super::closed::{ClosedMotoredCase, MotoredHeatTransfer};
use super::data::TestInputs;
use super::error::PressureError;
use crate::error::{ConfigError, Issue, Num};
use crate::physics::kinematics::CrankGeometry;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The mechanisms of the catalogue that act on a pressure-only trace, in catalogue order.
pub const PRESSURE_MECHANISMS: [&str; 5] =
    ["heat_transfer_scale", "blowby", "effective_compression_ratio", "pressure_tdc_offset", "pressure_pegging_offset"];

/// Crank-angle margin kept inside IVC…EVO for the analysis window \[°\]: larger than the
/// bound of `pressure_tdc_offset` (3°), so a shifted trace is still inside the simulation.
pub const WINDOW_MARGIN_DEG: f64 = 5.0;

/// The whole file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureModel {
    /// Format version (1).
    pub schema_version: u32,
    /// Name.
    pub name: String,
    /// Where each value comes from.
    #[serde(default)]
    pub notes: Vec<String>,
    /// Cylinder geometry and valve events.
    pub engine: EngineCfg,
    /// Operating point (the measured data's sidecar overrides speed, intake pressure and,
    /// where known, the wall temperature).
    pub operating_point: OperatingPointCfg,
    /// Wall heat transfer.
    pub heat_transfer: HeatTransferCfg,
    /// Optional mechanisms; each is on when present.
    #[serde(default, skip_serializing_if = "MechanismsCfg::is_empty")]
    pub mechanisms: MechanismsCfg,
}

/// Geometry \[mm\] and valve events \[° ATDC of firing TDC\].
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineCfg {
    /// Bore \[mm\].
    pub bore_mm: f64,
    /// Stroke \[mm\].
    pub stroke_mm: f64,
    /// Connecting rod, centre to centre \[mm\].
    pub conrod_mm: f64,
    /// Nominal (geometric) compression ratio \[-\].
    pub compression_ratio: f64,
    /// Intake valve closing \[° ATDC\] (negative: before firing TDC).
    pub ivc_deg_atdc: f64,
    /// Exhaust valve opening \[° ATDC\].
    pub evo_deg_atdc: f64,
}

/// Operating point and the state at IVC.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPointCfg {
    /// Engine speed \[rpm\].
    pub speed_rpm: f64,
    /// Intake pressure \[bar, absolute\]; the pressure at IVC is taken equal to it.
    pub intake_pressure_bar: f64,
    /// Estimated gas temperature at IVC \[K\].
    pub t_ivc_k: f64,
    /// Crankcase pressure, the sink of the blowby \[bar, absolute\].
    pub crankcase_pressure_bar: f64,
}

/// Wall heat transfer.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeatTransferCfg {
    /// `woschni_motored` (Woschni 1967, C1 = 2.28, C2 = 0) or `adiabatic`.
    pub correlation: String,
    /// Wall temperature \[K\], all surfaces.
    pub wall_temperature_k: f64,
}

/// `heat_transfer_scale` block.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HeatTransferScaleCfg {
    /// Multiplier on the heat-transfer coefficient \[-\].
    pub scale: f64,
}
/// `blowby` block.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BlowbyCfg {
    /// Effective leak area C_d·A \[mm²\].
    pub area_mm2: f64,
}
/// `effective_compression_ratio` block.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EffectiveCrCfg {
    /// Change of the compression ratio \[-\].
    pub delta: f64,
}
/// `pressure_tdc_offset` block.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TdcOffsetCfg {
    /// The recorded pressure at θ is the true pressure at θ + offset \[°CA\].
    pub offset_deg: f64,
}
/// `pressure_pegging_offset` block.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PeggingOffsetCfg {
    /// Constant added to the true pressure \[bar\].
    pub offset_bar: f64,
}

/// The optional mechanism blocks, named as in [`crate::mechanisms::CATALOGUE`].
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MechanismsCfg {
    /// Heat-transfer coefficient multiplier.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heat_transfer_scale: Option<HeatTransferScaleCfg>,
    /// Leak to the crankcase.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blowby: Option<BlowbyCfg>,
    /// Compression ratio off nominal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effective_compression_ratio: Option<EffectiveCrCfg>,
    /// Crank-angle phasing error of the pressure trace.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_tdc_offset: Option<TdcOffsetCfg>,
    /// Pegging error of the pressure trace.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_pegging_offset: Option<PeggingOffsetCfg>,
}

impl MechanismsCfg {
    /// No mechanism on.
    pub fn is_empty(&self) -> bool {
        *self == MechanismsCfg::default()
    }

    /// The parameter values in [`PRESSURE_MECHANISMS`] order (neutral where absent).
    pub fn values(&self) -> MechValues {
        let mut v = MechValues::neutral();
        if let Some(m) = self.heat_transfer_scale {
            v.0[0] = m.scale;
        }
        if let Some(m) = self.blowby {
            v.0[1] = m.area_mm2;
        }
        if let Some(m) = self.effective_compression_ratio {
            v.0[2] = m.delta;
        }
        if let Some(m) = self.pressure_tdc_offset {
            v.0[3] = m.offset_deg;
        }
        if let Some(m) = self.pressure_pegging_offset {
            v.0[4] = m.offset_bar;
        }
        v
    }

    /// Switch mechanism `index` (into [`PRESSURE_MECHANISMS`]) on with value `x`.
    pub fn set(&mut self, index: usize, x: f64) {
        match index {
            0 => self.heat_transfer_scale = Some(HeatTransferScaleCfg { scale: x }),
            1 => self.blowby = Some(BlowbyCfg { area_mm2: x }),
            2 => self.effective_compression_ratio = Some(EffectiveCrCfg { delta: x }),
            3 => self.pressure_tdc_offset = Some(TdcOffsetCfg { offset_deg: x }),
            _ => self.pressure_pegging_offset = Some(PeggingOffsetCfg { offset_bar: x }),
        }
    }
}

/// Values of the five pressure mechanisms' parameters, [`PRESSURE_MECHANISMS`] order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechValues(pub [f64; 5]);

impl MechValues {
    /// Every mechanism at its neutral value (the catalogue's).
    pub fn neutral() -> Self {
        let mut v = [0.0; 5];
        for (i, name) in PRESSURE_MECHANISMS.iter().enumerate() {
            v[i] = spec(name).params[0].neutral;
        }
        MechValues(v)
    }
}

/// The catalogue entry of a pressure mechanism.
pub fn spec(name: &str) -> &'static crate::mechanisms::MechanismSpec {
    crate::mechanisms::find(name).unwrap_or_else(|| unreachable!("{name} is in the catalogue (tested)"))
}

fn push(issues: &mut Vec<Issue>, path: &str, message: String) {
    issues.push(Issue { path: path.into(), message });
}

fn range(issues: &mut Vec<Issue>, path: &str, v: f64, lo: f64, hi: f64, what: &str) {
    if !v.is_finite() || v <= lo || v >= hi {
        push(
            issues,
            path,
            format!("{} is out of range: expected {what} between {} and {} (exclusive)", Num(v), Num(lo), Num(hi)),
        );
    }
}

/// Semantic checks; an empty list means the model is usable.
pub fn validate_pressure_model(m: &PressureModel) -> Vec<Issue> {
    let mut is = Vec::new();
    if m.schema_version != 1 {
        push(&mut is, "schema_version", format!("{} is not supported: this build reads version 1", m.schema_version));
    }
    let e = &m.engine;
    range(&mut is, "engine.bore_mm", e.bore_mm, 10.0, 1000.0, "a bore in mm");
    range(&mut is, "engine.stroke_mm", e.stroke_mm, 10.0, 2000.0, "a stroke in mm");
    range(
        &mut is,
        "engine.conrod_mm",
        e.conrod_mm,
        0.5 * e.stroke_mm.max(10.0),
        10000.0,
        "a rod longer than the crank radius, in mm",
    );
    range(&mut is, "engine.compression_ratio", e.compression_ratio, 4.0, 40.0, "a compression ratio");
    range(
        &mut is,
        "engine.ivc_deg_atdc",
        e.ivc_deg_atdc,
        -240.0,
        -60.0,
        "an intake closing in ° ATDC (before firing TDC)",
    );
    range(&mut is, "engine.evo_deg_atdc", e.evo_deg_atdc, 60.0, 240.0, "an exhaust opening in ° ATDC");
    let o = &m.operating_point;
    range(&mut is, "operating_point.speed_rpm", o.speed_rpm, 50.0, 20000.0, "an engine speed in rpm");
    range(
        &mut is,
        "operating_point.intake_pressure_bar",
        o.intake_pressure_bar,
        0.2,
        10.0,
        "an absolute pressure in bar",
    );
    range(&mut is, "operating_point.t_ivc_k", o.t_ivc_k, 200.0, 1000.0, "a temperature at IVC in K");
    range(
        &mut is,
        "operating_point.crankcase_pressure_bar",
        o.crankcase_pressure_bar,
        0.2,
        10.0,
        "an absolute pressure in bar",
    );
    let h = &m.heat_transfer;
    if !["woschni_motored", "adiabatic"].contains(&h.correlation.as_str()) {
        push(
            &mut is,
            "heat_transfer.correlation",
            format!(
                "\"{}\" is not a known option: expected one of [\"woschni_motored\", \"adiabatic\"]",
                h.correlation
            ),
        );
    }
    range(&mut is, "heat_transfer.wall_temperature_k", h.wall_temperature_k, 250.0, 900.0, "a wall temperature in K");
    let v = m.mechanisms.values().0;
    let on = [
        m.mechanisms.heat_transfer_scale.is_some(),
        m.mechanisms.blowby.is_some(),
        m.mechanisms.effective_compression_ratio.is_some(),
        m.mechanisms.pressure_tdc_offset.is_some(),
        m.mechanisms.pressure_pegging_offset.is_some(),
    ];
    for (i, name) in PRESSURE_MECHANISMS.iter().enumerate() {
        let p = &spec(name).params[0];
        if on[i] && !(v[i].is_finite() && v[i] >= p.lo && v[i] <= p.hi) {
            push(
                &mut is,
                &format!("mechanisms.{name}.{}", p.key),
                format!(
                    "{} is out of range: expected {} [{}] from {} to {}",
                    Num(v[i]),
                    p.meaning,
                    p.unit,
                    Num(p.lo),
                    Num(p.hi)
                ),
            );
        }
    }
    if e.compression_ratio > 4.0 && e.compression_ratio + v[2] <= 4.0 {
        push(
            &mut is,
            "mechanisms.effective_compression_ratio.delta",
            format!("{} makes the compression ratio {}: expected above 4", Num(v[2]), Num(e.compression_ratio + v[2])),
        );
    }
    is
}

/// Parse and validate a model from JSON text; `file` names it in errors.
pub fn pressure_model_from_str(text: &str, file: &str) -> Result<PressureModel, ConfigError> {
    let m: PressureModel = crate::config::parse_json(text, file)?;
    let issues = validate_pressure_model(&m);
    if issues.is_empty() { Ok(m) } else { Err(ConfigError { file: file.to_string(), issues }) }
}

/// Load and validate a model file.
pub fn load_pressure_model(path: &Path) -> Result<PressureModel, PressureError> {
    let text = crate::config::read_text(path)?;
    Ok(pressure_model_from_str(&text, &path.display().to_string())?)
}

/// Operating conditions of a simulation: the model's, overridden by the test inputs.
#[derive(Clone, Debug, Serialize)]
pub struct Conditions {
    /// Speed \[rpm\] (test inputs).
    pub speed_rpm: f64,
    /// Pressure at IVC = intake pressure \[bar\] (test inputs).
    pub p_ivc_bar: f64,
    /// Temperature at IVC \[K\] (the model's estimate).
    pub t_ivc_k: f64,
    /// Wall temperature \[K\] (test inputs if measured, else the model's).
    pub t_wall_k: f64,
    /// Where the wall temperature comes from.
    pub t_wall_source: String,
}

impl PressureModel {
    /// The conditions a simulation of `inputs` uses (see [`Conditions`]).
    pub fn conditions(&self, inputs: &TestInputs) -> Conditions {
        let (t_wall_k, t_wall_source) = match inputs.wall_temperature_k {
            Some(t) => (t, "measured (sidecar)".to_string()),
            None => (self.heat_transfer.wall_temperature_k, "model file (not measured)".to_string()),
        };
        Conditions {
            speed_rpm: inputs.speed_rpm,
            p_ivc_bar: inputs.intake_pressure_bar,
            t_ivc_k: self.operating_point.t_ivc_k,
            t_wall_k,
            t_wall_source,
        }
    }

    /// Analysis window \[° ATDC\]: IVC…EVO less [`WINDOW_MARGIN_DEG`] at each end.
    pub fn window_deg(&self) -> (f64, f64) {
        (self.engine.ivc_deg_atdc + WINDOW_MARGIN_DEG, self.engine.evo_deg_atdc - WINDOW_MARGIN_DEG)
    }

    /// The closed-cycle case for `conditions` with the engine mechanisms of `v`.
    pub fn closed_case(&self, c: &Conditions, v: &MechValues) -> ClosedMotoredCase {
        let e = &self.engine;
        let heat = (self.heat_transfer.correlation == "woschni_motored")
            .then_some(MotoredHeatTransfer { t_wall_k: c.t_wall_k, scale: v.0[0] });
        ClosedMotoredCase {
            geom: CrankGeometry::new(
                e.bore_mm * 1e-3,
                e.stroke_mm * 1e-3,
                e.conrod_mm * 1e-3,
                e.compression_ratio + v.0[2],
            ),
            ivc_deg: e.ivc_deg_atdc,
            evo_deg: e.evo_deg_atdc,
            speed_rpm: c.speed_rpm,
            p_ivc_pa: c.p_ivc_bar * 1e5,
            t_ivc_k: c.t_ivc_k,
            heat,
            blowby_cda_m2: v.0[1] * 1e-6,
            p_crankcase_pa: self.operating_point.crankcase_pressure_bar * 1e5,
        }
    }

    /// The pressure trace the sensor would record \[bar\] at `angles_deg`, with the mechanism
    /// values `v`: the engine mechanisms change the simulation; `pressure_tdc_offset` reads
    /// the true trace at θ + offset, `pressure_pegging_offset` adds a constant.
    pub fn recorded_trace(
        &self,
        c: &Conditions,
        v: &MechValues,
        angles_deg: &[f64],
        rtol: f64,
    ) -> Result<Vec<f64>, String> {
        let shifted: Vec<f64> = angles_deg.iter().map(|a| a + v.0[3]).collect();
        let s = super::closed::solve_closed_motored(&self.closed_case(c, v), &shifted, rtol)?;
        Ok(s.p_pa.iter().map(|p| p * 1e-5 + v.0[4]).collect())
    }

    /// A copy with the mechanisms of `values` switched on (indices into
    /// [`PRESSURE_MECHANISMS`]).
    pub fn with_mechanisms(&self, on: &[(usize, f64)]) -> PressureModel {
        let mut m = self.clone();
        for &(i, x) in on {
            m.mechanisms.set(i, x);
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanisms::DataKind;

    const YANMAR: &str = include_str!("../../models/yanmar_l100v.json");

    #[test]
    fn pressure_mechanisms_are_catalogue_entries_for_pressure_only_data() {
        for name in PRESSURE_MECHANISMS {
            let s = crate::mechanisms::find(name).expect(name);
            assert!(s.data.contains(&DataKind::PressureOnly), "{name}");
            assert_eq!(s.params.len(), 1, "{name}");
        }
        let v = MechValues::neutral();
        assert_eq!(v.0, [1.0, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn shipped_model_loads_as_first_configured() {
        let m = pressure_model_from_str(YANMAR, "yanmar_l100v.json").unwrap();
        assert!(m.mechanisms.is_empty(), "as first configured: no mechanisms");
        assert_eq!(m.engine.compression_ratio, 21.2);
        assert_eq!((m.engine.ivc_deg_atdc, m.engine.evo_deg_atdc), (-122.0, 144.0));
        assert_eq!(m.heat_transfer.correlation, "woschni_motored");
    }

    #[test]
    fn bad_values_are_reported_with_path_value_and_expectation() {
        let mut v: serde_json::Value = serde_json::from_str(YANMAR).unwrap();
        v["engine"]["compression_ratio"] = 2.0.into();
        v["heat_transfer"]["correlation"] = "annand".into();
        v["mechanisms"] = serde_json::json!({"blowby": {"area_mm2": 9.0}});
        let e = pressure_model_from_str(&v.to_string(), "m.json").unwrap_err();
        let paths: Vec<&str> = e.issues.iter().map(|i| i.path.as_str()).collect();
        assert_eq!(paths, vec!["engine.compression_ratio", "heat_transfer.correlation", "mechanisms.blowby.area_mm2"]);
        assert!(e.issues[2].message.contains('9') && e.issues[2].message.contains("from 0 to 5"), "{}", e.issues[2]);
    }

    #[test]
    fn unknown_keys_are_rejected_with_their_path() {
        let mut v: serde_json::Value = serde_json::from_str(YANMAR).unwrap();
        v["mechanisms"] = serde_json::json!({"blowby": {"area_cm2": 1.0}});
        let e = pressure_model_from_str(&v.to_string(), "m.json").unwrap_err();
        assert!(e.issues[0].path.contains("mechanisms.blowby") && e.issues[0].message.contains("area_cm2"), "{e}");
        v["mechanisms"] = serde_json::json!({"ring_leak": {}});
        let e = pressure_model_from_str(&v.to_string(), "m.json").unwrap_err();
        assert!(e.to_string().contains("ring_leak"), "{e}");
    }

    #[test]
    fn extended_model_round_trips() {
        let m = pressure_model_from_str(YANMAR, "y.json").unwrap();
        let x = m.with_mechanisms(&[(0, 1.7), (4, 0.25)]);
        let text = serde_json::to_string_pretty(&x).unwrap();
        let back = pressure_model_from_str(&text, "x.json").unwrap();
        assert_eq!(back.mechanisms, x.mechanisms);
        assert_eq!(back.mechanisms.values().0, [1.7, 0.0, 0.0, 0.0, 0.25]);
    }
}
