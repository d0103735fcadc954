//! Pressure-only model diagnosis (in progress): measured-data format and importers.

pub mod data;
pub mod error;
pub mod import;
pub mod load;

pub use data::{PressureData, TestInputs};
pub use error::PressureError;
pub use import::{import_cli, import_yanmar_txt};
pub use load::load_pressure_csv;
