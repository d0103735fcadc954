//! Error types, one per layer, with structured fields.

use std::fmt;

/// One problem found in an input file: where (JSON path), what value, what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// JSON path of the offending field, e.g. `cylinders.bore_mm`.
    pub path: String,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

/// An input file could not be used. All problems found are listed, not only the first.
#[derive(Debug, Clone)]
pub struct ConfigError {
    /// The file (or a description of the input).
    pub file: String,
    /// Every problem found.
    pub issues: Vec<Issue>,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.issues.len();
        writeln!(f, "{}: {} problem{} found", self.file, n, if n == 1 { "" } else { "s" })?;
        for i in &self.issues {
            writeln!(f, "  - {i}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigError {}

/// A number as an error message shows it: plain where that is short (`0.35`, `-1`,
/// `100000`), in exponent form outside 1e-4 ≤ |v| < 1e7 (`1e300`, `2.5e-7`), so that an
/// absurd input value is echoed in a few characters rather than Rust's 300-digit `Display`.
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if !v.is_finite() || v == 0.0 || (1e-4..1e7).contains(&v.abs()) { write!(f, "{v}") } else { write!(f, "{v:e}") }
    }
}

/// Simulation failures. Solver failures carry the time, crank angle, cycle and the state
/// component most responsible, and the run keeps the cycles finished so far.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The input files were rejected.
    #[error("{0}")]
    Config(#[from] ConfigError),
    /// The integrator gave up.
    #[error(
        "solver failed at t = {t_s:.6} s, crank angle {crank_deg:.3} °CA (cycle {cycle}, {cycle_deg:.2} °CA into it); state most likely at fault: {component} = {value:.6e}; cause: {cause}"
    )]
    Solver {
        /// Simulated time \[s\].
        t_s: f64,
        /// Unwrapped crank angle \[°\].
        crank_deg: f64,
        /// Engine cycle number (0-based).
        cycle: usize,
        /// Crank angle within the cycle \[°\].
        cycle_deg: f64,
        /// Name of the state component with the largest scaled change or a non-finite value.
        component: String,
        /// Its value.
        value: f64,
        /// The solver's message.
        cause: String,
    },
    /// A steady state was not reached.
    #[error(
        "steady state not reached after {cycles} cycles (last cycle-to-cycle change {change:.3e}, tolerance {tolerance:.1e})"
    )]
    NotSteady {
        /// Cycles run.
        cycles: usize,
        /// Last relative change.
        change: f64,
        /// Tolerance asked for.
        tolerance: f64,
    },
    /// A study could not be made as asked (e.g. repeated runs that should be identical differ).
    #[error("study failed: {0}")]
    Study(String),
    /// Writing results failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_stay_short() {
        let show = |v: f64| Num(v).to_string();
        assert_eq!(show(0.35), "0.35");
        assert_eq!(show(-1.0), "-1");
        assert_eq!(show(0.0), "0");
        assert_eq!(show(100000.0), "100000");
        assert_eq!(show(1e12), "1e12");
        assert_eq!(show(1e300), "1e300");
        assert_eq!(show(-1e300), "-1e300");
        assert_eq!(show(1e-300), "1e-300");
        assert_eq!(show(2.5e-7), "2.5e-7");
        assert_eq!(show(f64::NAN), "NaN");
        assert_eq!(show(f64::INFINITY), "inf");
    }
}
