//! Loading and validating the input files.
//!
//! Syntax and type errors come from serde with the JSON path of the field
//! (`serde_path_to_error`); semantic checks (`validate`) report every problem at once,
//! each with its path, its value and what was expected.

pub mod model;
pub mod scenario;
mod validate;

pub use model::ModelConfig;
pub use scenario::ScenarioConfig;
pub use validate::{validate_model, validate_scenario};

use crate::error::{ConfigError, Issue};
use serde::de::DeserializeOwned;
use std::path::Path;

/// The schema version this build reads.
pub const SCHEMA_VERSION: u32 = 1;

/// The default model, embedded so `dieselsim run` works with no files.
pub const DEFAULT_MODEL_JSON: &str = include_str!("../../models/mwm_tbrhs518s.json");
/// The default scenario (10→75 % load at 1180 rpm, 20 s).
pub const DEFAULT_SCENARIO_JSON: &str = include_str!("../../scenarios/load_10_75_1180rpm.json");

/// The embedded default model, parsed (a test checks that it parses and validates).
pub fn default_model() -> ModelConfig {
    model_from_str(DEFAULT_MODEL_JSON, "(embedded) models/mwm_tbrhs518s.json").expect("the embedded model is valid")
}

/// The embedded default scenario, parsed (the 10→75 % load step the default job runs).
pub fn default_scenario() -> ScenarioConfig {
    scenario_from_str(DEFAULT_SCENARIO_JSON, "(embedded) scenarios/load_10_75_1180rpm.json")
        .expect("the embedded scenario is valid")
}

/// Parse JSON text into `T`, giving the JSON path of the first syntax or type error.
pub fn parse_json<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        // serde_path_to_error writes `?` for a key it could not read (e.g. `{not json`).
        let path = if path.is_empty() || path == "." || path == "?" { "(root)".to_string() } else { path };
        ConfigError { file: file.to_string(), issues: vec![Issue { path, message: inner.to_string() }] }
    })
}

/// Read a file to a string with a clear error.
pub fn read_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError {
        file: path.display().to_string(),
        issues: vec![Issue { path: "(file)".into(), message: format!("cannot read the file: {e}") }],
    })
}

/// Parse and validate a model from JSON text.
pub fn model_from_str(text: &str, file: &str) -> Result<ModelConfig, ConfigError> {
    let m: ModelConfig = parse_json(text, file)?;
    let issues = validate_model(&m);
    if issues.is_empty() { Ok(m) } else { Err(ConfigError { file: file.to_string(), issues }) }
}

/// Parse and validate a scenario from JSON text.
pub fn scenario_from_str(text: &str, file: &str) -> Result<ScenarioConfig, ConfigError> {
    let s: ScenarioConfig = parse_json(text, file)?;
    let issues = validate_scenario(&s);
    if issues.is_empty() { Ok(s) } else { Err(ConfigError { file: file.to_string(), issues }) }
}

/// Load and validate a model file.
pub fn load_model(path: &Path) -> Result<ModelConfig, ConfigError> {
    model_from_str(&read_text(path)?, &path.display().to_string())
}

/// Write `model` as `dir/file_name` with its turbocharger maps (read from `model_dir`, or
/// the embedded ones) copied to `dir/maps/`, so the written model loads from `dir`.
pub fn write_model_with_maps(
    dir: &Path,
    model_dir: Option<&Path>,
    model: &ModelConfig,
    file_name: &str,
) -> Result<(), String> {
    let io = |p: &Path, e: std::io::Error| format!("cannot write {}: {e}", p.display());
    let mut m = model.clone();
    std::fs::create_dir_all(dir.join("maps")).map_err(|e| io(&dir.join("maps"), e))?;
    for (rel, key) in [
        (&mut m.turbocharger.compressor_map, "turbocharger.compressor_map"),
        (&mut m.turbocharger.turbine_map, "turbocharger.turbine_map"),
    ] {
        let text = crate::engine::build::map_text(model_dir, rel, key).map_err(|e| e.to_string())?;
        let name = Path::new(rel.as_str()).file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default();
        let out = dir.join("maps").join(&name);
        std::fs::write(&out, text).map_err(|e| io(&out, e))?;
        *rel = format!("maps/{name}");
    }
    let text = serde_json::to_string_pretty(&m).map_err(|e| e.to_string())?;
    let p = dir.join(file_name);
    std::fs::write(&p, text).map_err(|e| io(&p, e))
}

/// Load and validate a scenario file.
pub fn load_scenario(path: &Path) -> Result<ScenarioConfig, ConfigError> {
    scenario_from_str(&read_text(path)?, &path.display().to_string())
}
