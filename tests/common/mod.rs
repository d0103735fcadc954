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

/// A pressure-only CSV (`cycle,crank_deg,p_cyl1_bar`) of two cycles of the Yanmar L100V's
/// geometry, −179.8 … 539.8° ATDC every 0.2°: a polytropic compression and expansion (n =
/// 1.33 from 1 bar at BDC, peaking near 55 bar), no combustion.
pub fn synthetic_pressure_csv() -> String {
    let g = dieselsim::physics::kinematics::CrankGeometry::new(0.086, 0.075, 0.118, 21.2);
    let v0 = g.volume(std::f64::consts::PI);
    let mut text = String::from("cycle,crank_deg,p_cyl1_bar\n");
    for c in 1..=2 {
        for i in 0..3599 {
            let th = -179.8 + 0.2 * i as f64;
            text += &format!("{c},{th:.1},{:.5}\n", (v0 / g.volume(th.to_radians())).powf(1.33));
        }
    }
    text
}
