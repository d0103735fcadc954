//! The counter of map extrapolations: every evaluation that leaves a map's data is counted
//! by kind, so a run can report how much of it rested on extrapolated map values.

use std::cell::Cell;
use std::fmt;

/// Counts how often each kind of map extrapolation was used (one count per evaluation and
/// kind). `Cell`-based: it can be bumped through `&self`, e.g. from inside an `Fn` RHS
/// closure; it is not `Sync`. Compressor kinds are unprefixed, turbine kinds `turbine_*`.
#[derive(Debug, Default, Clone)]
pub struct ExtrapCounter {
    /// Compressor: corrected speed below the lowest speed line (similarity used).
    pub below_min_speed: Cell<u64>,
    /// Compressor: corrected speed above the highest speed line (OpenWAM (N/N_max)^1.2).
    pub above_max_speed: Cell<u64>,
    /// Compressor: PR above the surge PR (surge-side ramp / back-flow).
    pub left_of_surge: Cell<u64>,
    /// Compressor: PR below the choke PR (beyond-choke ramp).
    pub right_of_choke: Cell<u64>,
    /// Turbine: reduced speed below the lowest tabulated speed (lowest line held).
    pub turbine_below_min_speed: Cell<u64>,
    /// Turbine: reduced speed above the highest tabulated speed (highest line held).
    pub turbine_above_max_speed: Cell<u64>,
    /// Turbine: 1 ≤ ER below the tabulated range (flow capacity held).
    pub turbine_er_below_table: Cell<u64>,
    /// Turbine: ER above the tabulated range (flow capacity held, Stodola asymptote).
    pub turbine_er_above_table: Cell<u64>,
    /// Turbine: ER < 1 (regularised reverse flow, no work).
    pub turbine_reverse_flow: Cell<u64>,
    /// Turbine: blade speed ratio above the efficiency table (last value held).
    pub turbine_bsr_above_table: Cell<u64>,
}

pub(super) fn bump(c: &Cell<u64>) {
    c.set(c.get().saturating_add(1));
}

impl ExtrapCounter {
    /// A counter with all counts zero.
    pub fn new() -> Self {
        Self::default()
    }

    fn cells(&self) -> [(&'static str, &Cell<u64>); 10] {
        [
            ("below_min_speed", &self.below_min_speed),
            ("above_max_speed", &self.above_max_speed),
            ("left_of_surge", &self.left_of_surge),
            ("right_of_choke", &self.right_of_choke),
            ("turbine_below_min_speed", &self.turbine_below_min_speed),
            ("turbine_above_max_speed", &self.turbine_above_max_speed),
            ("turbine_er_below_table", &self.turbine_er_below_table),
            ("turbine_er_above_table", &self.turbine_er_above_table),
            ("turbine_reverse_flow", &self.turbine_reverse_flow),
            ("turbine_bsr_above_table", &self.turbine_bsr_above_table),
        ]
    }

    /// Sum of all counts.
    pub fn total(&self) -> u64 {
        self.cells().iter().fold(0u64, |a, (_, c)| a.saturating_add(c.get()))
    }

    /// Sets all counts to zero.
    pub fn reset(&self) {
        for (_, c) in self.cells() {
            c.set(0);
        }
    }

    /// `(name, count)` for every kind.
    pub fn snapshot(&self) -> Vec<(&'static str, u64)> {
        self.cells().iter().map(|(n, c)| (*n, c.get())).collect()
    }
}

impl fmt::Display for ExtrapCounter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> =
            self.snapshot().into_iter().filter(|(_, n)| *n > 0).map(|(k, n)| format!("{k}={n}")).collect();
        if parts.is_empty() { write!(f, "no extrapolation") } else { write!(f, "{}", parts.join(", ")) }
    }
}
