//! Pressure-only model diagnosis: what a closed-cycle model of one cylinder gets wrong about a
//! measured (motored) cylinder-pressure trace, and which mechanisms of the catalogue
//! ([`crate::mechanisms`]) explain it.
//!
//! * [`data`]: the measured data in memory, the sidecar of test inputs, the noise estimate;
//!   [`load`]: the `cycle,crank_deg,p_cyl1_bar` CSV loader; [`import`]: the Yanmar L100V text
//!   layout (C. Depcik, depcik/heat-release).
//! * [`model`]: the model file (`models/yanmar_l100v.json`); [`closed`]: the IVC → EVO
//!   single-zone simulation with Woschni heat transfer and blowby (diffsol BDF).
//! * [`metrics`]: the engine researcher's numbers (peak, loss angle, polytropic exponents,
//!   where the residual sits); [`diagnose`]: fits and forward selection by BIC;
//!   [`report`]: `report.md`, `report.json`, `extended_model.json`, `pressure_fit.svg`.
//! * [`heat_release`]: the single-zone apparent heat release of a (fired) trace.

pub mod closed;
pub mod data;
pub mod diagnose;
pub mod error;
pub mod heat_release;
pub mod import;
pub mod load;
pub mod metrics;
pub mod model;
pub mod report;

pub use data::{PressureData, TestInputs};
pub use diagnose::{PressureReport, diagnose_pressure, run_diagnose_cli};
pub use error::PressureError;
pub use import::{YanmarTrace, import_cli, import_yanmar_txt};
pub use load::load_pressure_csv;
pub use model::{PressureModel, load_pressure_model};
