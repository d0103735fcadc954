//! Errors of the pressure-only analysis: every message names the file and, for data files,
//! the line, the column, the value found and what was expected.

use crate::error::ConfigError;

/// What went wrong in the pressure-only analysis.
#[derive(Debug, thiserror::Error)]
pub enum PressureError {
    /// A file could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file.
        path: String,
        /// "cannot read", "cannot write", …
        action: &'static str,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A data file (CSV, Yanmar txt) holds something unusable.
    #[error("{file}{}{}: {value} — expected {expected}", line.map(|l| format!(":{l}")).unwrap_or_default(), column.as_ref().map(|c| format!(", column {c}")).unwrap_or_default())]
    Data {
        /// The file.
        file: String,
        /// 1-based line number, where one line is at fault.
        line: Option<usize>,
        /// Column name (or 1-based number) at fault.
        column: Option<String>,
        /// The value found (quoted as read, or a description).
        value: String,
        /// What was expected instead.
        expected: String,
    },
    /// A JSON file (model, sidecar) was rejected: every problem with its JSON path.
    #[error("{0}")]
    Config(#[from] ConfigError),
    /// The closed-cycle simulation failed.
    #[error("simulation failed: {0}")]
    Sim(String),
    /// A fit failed, or the data do not allow the analysis asked for.
    #[error("{0}")]
    Analysis(String),
}

impl PressureError {
    /// A [`PressureError::Data`] error.
    pub fn data(
        file: &str,
        line: Option<usize>,
        column: Option<&str>,
        value: impl Into<String>,
        expected: impl Into<String>,
    ) -> Self {
        PressureError::Data {
            file: file.to_string(),
            line,
            column: column.map(str::to_string),
            value: value.into(),
            expected: expected.into(),
        }
    }
}
