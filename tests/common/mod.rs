//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Environment variable that points at the independent reference data (`../shared/data`).
pub const DATA_ENV: &str = "DIESELSIM_DATA";

/// Path of a reference-data file, relative to `$DIESELSIM_DATA`.
///
/// * variable unset (a user's fresh clone): prints why the test is skipped and returns `None`;
/// * variable set and the file missing: panics, naming the file (CI must not skip silently).
pub fn data_file(rel: &str) -> Option<PathBuf> {
    match std::env::var_os(DATA_ENV) {
        None => {
            eprintln!(
                "SKIPPED: {DATA_ENV} is not set, so the reference file {rel} cannot be found (set it to ../shared/data)"
            );
            None
        }
        Some(dir) => {
            let p = PathBuf::from(dir).join(rel);
            assert!(p.is_file(), "{DATA_ENV} is set but the reference file {} is missing", p.display());
            Some(p)
        }
    }
}

/// Path of a file in this repository (models/, scenarios/).
pub fn repo_file(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}
