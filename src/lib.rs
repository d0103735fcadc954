//! # dieselsim
//!
//! A crank-angle-resolved ("filling and emptying") transient simulator of turbocharged,
//! aftercooled multi-cylinder diesel engines. Every cylinder (with its IDI prechamber),
//! the manifolds, the turbocharger, the wall temperatures, the crankshaft, the governor and
//! the brake contribute states to **one** stiff state vector, integrated by an adaptive
//! implicit solver (diffsol BDF by default) with crank-angle events for every valve and
//! injection timing.
//!
//! ## Architecture
//! * [`config`]: serde mirror of `models/*.json` and `scenarios/*.json`; semantic checks
//!   report every problem with its JSON path.
//! * [`physics`]: pure, unit-tested submodels (kinematics, orifice, valves, combustion, heat
//!   transfer, friction, oil); [`thermo`]: NASA-7 ideal-gas properties; [`turbo`]: maps.
//! * [`engine`]: the runtime network — layout (who owns which states), discrete modes and
//!   events, and the generic right-hand side.
//! * [`solver`]: the only module that knows diffsol.
//! * [`sim`]: steady-state search, transient, recording, outputs.
//! * [`fit`]: bounded Levenberg–Marquardt and information criteria (model diagnosis).
//! * [`mechanisms`]: the catalogue of mechanisms the diagnosis can add, with bounds.
//! * [`measured`]: the measured-data format; [`diagnose`]: synth, diagnosis, gain.
//! * [`figures`]: the papers' style of figures from a run's output directory (PNG and SVG).
//!
//! ## Units
//! SI inside (Pa, K, kg, m, s, rad, J, W); non-SI only at the edges, with the unit in the name
//! (`speed_rpm`, `p_bar`, `ivo_deg_btdc`). Conversions live in [`units`].
#![warn(missing_docs)]

pub mod config;
pub mod diagnose;
pub mod engine;
pub mod error;
pub mod figures;
pub mod fit;
pub mod measured;
pub mod mechanisms;
pub mod physics;
pub mod pressure;
pub mod scalar;
pub mod sim;
pub mod solver;
pub mod thermo;
pub mod turbo;
pub mod units;
