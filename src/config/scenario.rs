//! The test schedule file (`scenarios/*.json`): initial operating point, lever and load
//! schedules, ambient, coolant and oil, duration. A pure serde mirror.

use serde::{Deserialize, Serialize};

/// Root of a scenario file.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Format version; this build reads version 1.
    pub schema_version: u32,
    /// Human-readable name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Simulated time after the steady start \[s\].
    pub duration_s: f64,
    /// Operating point the transient starts from (found by the steady-state solver).
    pub initial: InitialCfg,
    /// Brake lever: load demand against time, linear between points [% of full-load torque at the initial speed].
    pub load_schedule: Vec<LoadPoint>,
    /// Governor lever: change of the speed setting against time, linear between points; empty = constant.
    #[serde(default)]
    pub lever_schedule: Vec<LeverPoint>,
    /// Ambient air.
    pub ambient: AmbientCfg,
    /// Engine coolant temperature \[K\].
    pub coolant_temperature_k: f64,
    /// Lubricating oil.
    pub oil: OilCfg,
}

/// Initial steady operating point.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct InitialCfg {
    /// Engine speed \[rpm\].
    pub speed_rpm: f64,
    /// Brake load \[% of full-load torque at this speed\].
    pub load_pct: f64,
}

/// One point of the load schedule.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct LoadPoint {
    /// Time from the start of the transient \[s\].
    pub t_s: f64,
    /// Load demand [% of full-load torque at the initial speed].
    pub load_pct: f64,
}

/// One point of the governor lever schedule.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct LeverPoint {
    /// Time from the start of the transient \[s\].
    pub t_s: f64,
    /// Change of the governor speed setting from its steady value \[rpm\].
    pub speed_setting_change_rpm: f64,
}

/// Ambient conditions.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct AmbientCfg {
    /// Pressure \[bar\].
    pub p_bar: f64,
    /// Temperature \[K\].
    pub temperature_k: f64,
}

/// Lubricating oil.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct OilCfg {
    /// SAE grade, e.g. "SAE 30", "15W-40".
    pub grade: String,
    /// Mean oil temperature \[°C\].
    pub temperature_c: f64,
}
