//! The only unit conversions in the crate: non-SI units live at the input/output edges.

use std::f64::consts::PI;

/// Degrees to radians.
#[inline]
pub fn deg(x_deg: f64) -> f64 {
    x_deg * PI / 180.0
}

/// Radians to degrees.
#[inline]
pub fn to_deg(x_rad: f64) -> f64 {
    x_rad * 180.0 / PI
}

/// bar to Pa.
#[inline]
pub fn bar(x_bar: f64) -> f64 {
    x_bar * 1e5
}

/// Pa to bar.
#[inline]
pub fn to_bar(x_pa: f64) -> f64 {
    x_pa * 1e-5
}

/// rpm to rad/s.
#[inline]
pub fn rpm_to_rad_s(n_rpm: f64) -> f64 {
    n_rpm * PI / 30.0
}

/// rad/s to rpm.
#[inline]
pub fn rad_s_to_rpm(w: f64) -> f64 {
    w * 30.0 / PI
}

/// °C to K.
#[inline]
pub fn celsius_to_k(t_c: f64) -> f64 {
    t_c + 273.15
}
