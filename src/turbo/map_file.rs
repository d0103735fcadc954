//! Reading and validating the JSON maps: the error type, the JSON reader that names the
//! path of a bad field, the collector of validation problems, and the calibration
//! multipliers every map carries.

use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

/// Error from reading or validating a map.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("cannot read map file {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The JSON does not parse into the map structure.
    #[error("{what} JSON does not parse at `{path}`: {message}")]
    Parse {
        /// Which map ("compressor map", "turbine map").
        what: String,
        /// JSON path of the offending element.
        path: String,
        /// serde_json's message.
        message: String,
    },
    /// The map parsed but is not usable; every problem found is listed.
    #[error("{what} is invalid ({} problem(s)):\n  {}", .issues.len(), .issues.join("\n  "))]
    Invalid {
        /// Which map.
        what: String,
        /// One message per problem, each starting with a JSON-path-like location.
        issues: Vec<String>,
    },
}

impl MapError {
    /// The list of validation problems (empty for I/O and parse errors).
    pub fn issues(&self) -> &[String] {
        match self {
            MapError::Invalid { issues, .. } => issues,
            _ => &[],
        }
    }
}

pub(super) fn parse_json<T: for<'de> Deserialize<'de>>(s: &str, what: &str) -> Result<T, MapError> {
    let de = &mut serde_json::Deserializer::from_str(s);
    serde_path_to_error::deserialize(de).map_err(|e| MapError::Parse {
        what: what.to_string(),
        path: e.path().to_string(),
        message: e.inner().to_string(),
    })
}

pub(super) fn read_file(path: &Path) -> Result<String, MapError> {
    std::fs::read_to_string(path).map_err(|source| MapError::Io { path: path.display().to_string(), source })
}

/// Collects validation problems.
#[derive(Default)]
pub(super) struct Issues(Vec<String>);

impl Issues {
    pub(super) fn push(&mut self, loc: &str, msg: impl fmt::Display) {
        self.0.push(format!("{loc}: {msg}"));
    }
    /// Finite and > 0 (or ≥ 0 if `allow_zero`); returns whether the value is usable.
    pub(super) fn positive(&mut self, loc: &str, v: f64, allow_zero: bool) -> bool {
        if !v.is_finite() {
            self.push(loc, format!("{v} is not a finite number"));
            false
        } else if v < 0.0 || (!allow_zero && v == 0.0) {
            let need = if allow_zero { ">= 0" } else { "> 0" };
            self.push(loc, format!("{} must be {need}", crate::error::Num(v)));
            false
        } else {
            true
        }
    }
    /// Finite and within `[lo, hi]` (`what` names the quantity and its unit); returns
    /// whether the value is usable.
    pub(super) fn within(&mut self, loc: &str, v: f64, lo: f64, hi: f64, what: &str) -> bool {
        let ok = v.is_finite() && (lo..=hi).contains(&v);
        if !ok {
            let (v, lo, hi) = (crate::error::Num(v), crate::error::Num(lo), crate::error::Num(hi));
            self.push(loc, format!("{v} is out of range: expected {what} from {lo} to {hi}"));
        }
        ok
    }
    pub(super) fn finish(self, what: &str) -> Result<(), MapError> {
        if self.0.is_empty() { Ok(()) } else { Err(MapError::Invalid { what: what.to_string(), issues: self.0 }) }
    }
}

/// Calibration multipliers applied to a map (OpenWAM `FMassMultiplier`, `FCRMultiplier`,
/// `FEffMultiplier` convention):
/// * `flow`: map mass flow × flow;
/// * `eta`: map efficiency × eta;
/// * `pr`: (map PR − 1) × pr, i.e. a query ratio X is looked up at `1 + (X − 1)/pr`
///   (X = compressor PR or turbine expansion ratio). The thermodynamics (outlet
///   temperature, power, blade speed ratio) always use the real X.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapScale {
    /// Mass-flow multiplier \[-\].
    pub flow: f64,
    /// Efficiency multiplier \[-\].
    pub eta: f64,
    /// Multiplier of (pressure ratio − 1) \[-\].
    pub pr: f64,
}

impl Default for MapScale {
    fn default() -> Self {
        Self { flow: 1.0, eta: 1.0, pr: 1.0 }
    }
}

impl MapScale {
    /// Every multiplier finite and > 0; the error names the map (`what`) and the field.
    pub fn validate(&self, what: &str) -> Result<(), MapError> {
        let mut issues = Issues::default();
        issues.positive("scale.flow", self.flow, false);
        issues.positive("scale.eta", self.eta, false);
        issues.positive("scale.pr", self.pr, false);
        issues.finish(what)
    }
}
