//! The engine network built from a model file: every component's parameters in SI, the
//! state layout, the discrete modes that crank-angle events switch, and the right-hand side.
//!
//! Evaluation order in [`Engine::rhs`]: crank kinematics → gas states of every volume →
//! stateless connectors (valves, throat, compressor, cooler, turbine) → volume balances →
//! combustion and walls → shafts, governor, brake → accumulators.

pub mod build;
pub mod combustion;
pub mod components;
pub mod events;
pub mod layout;
pub mod mechanisms;
pub mod rhs;

pub use build::Engine;
pub use events::{EventKind, Modes};
pub use layout::Layout;

/// Scenario inputs that are constant during a run \[SI\].
#[derive(Clone, Debug)]
pub struct Environment {
    /// Ambient pressure \[Pa\].
    pub p_amb: f64,
    /// Ambient temperature \[K\].
    pub t_amb: f64,
    /// Coolant temperature \[K\].
    pub t_coolant: f64,
    /// Oil temperature \[K\].
    pub t_oil: f64,
    /// Oil dynamic viscosity at `t_oil` \[Pa s\].
    pub mu_oil: f64,
    /// Reference viscosity of the friction constants \[Pa s\].
    pub mu_oil_ref: f64,
    /// Viscosity the friction sees \[Pa s\], fixed for the run
    /// ([`build::Engine::friction_viscosity_for`]).
    pub mu_friction: f64,
}

/// A piecewise-linear schedule of (time \[s\], value); constant beyond its ends.
#[derive(Clone, Debug, Default)]
pub struct Schedule {
    /// Points, increasing in time.
    pub points: Vec<(f64, f64)>,
}

impl Schedule {
    /// Value at time `t` \[s\] (linear between points, clamped at the ends).
    pub fn at(&self, t: f64) -> f64 {
        let p = &self.points;
        match p.len() {
            0 => 0.0,
            _ if t <= p[0].0 => p[0].1,
            _ if t >= p[p.len() - 1].0 => p[p.len() - 1].1,
            _ => {
                let i = p.partition_point(|q| q.0 <= t);
                let (a, b) = (p[i - 1], p[i]);
                a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
            }
        }
    }
}
