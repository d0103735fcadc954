//! Pressure-only model diagnosis (in progress): measured-data format, importers, model file
//! and closed-cycle simulation.

pub mod closed;
pub mod data;
pub mod error;
pub mod import;
pub mod load;
pub mod model;

pub use data::{PressureData, TestInputs};
pub use error::PressureError;
pub use import::{import_cli, import_yanmar_txt};
pub use load::load_pressure_csv;
pub use model::{PressureModel, load_pressure_model};
