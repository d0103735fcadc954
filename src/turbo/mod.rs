//! Turbocharger: compressor and turbine maps, their extrapolation, compressor and
//! turbine thermodynamics, and the shaft balance (physics.md §9).
//!
//! * Maps are read from JSON (`models/maps/kkk_m4b_compressor.json`,
//!   `models/maps/kkk_m4b_turbine.json`). Units outside SI (rpm, bar) only appear at the
//!   JSON edge, always with the unit in the key name. Inside this module everything is SI:
//!   kg/s, Pa, K, rad/s, W, J/(kg K).
//! * [`CompressorMap`] / [`TurbineMap`] are the serde images of the files
//!   (`#[serde(deny_unknown_fields)]`), with `from_json_str`, `from_file` and a `validate`
//!   that reports every problem at once with a JSON-path-like location.
//! * [`Compressor`] / [`Turbine`] are the prepared, evaluable models (splines, calibration
//!   multipliers [`MapScale`]). All evaluation functions are generic over [`Scalar`], so
//!   with a dual number the derivatives come out exactly. Branches only test real parts.
//! * Every use of extrapolation is counted in an [`ExtrapCounter`] (`Cell` counters, usable
//!   through `&` from an `Fn` closure).
//!
//! Sources: physics.md §9; OpenWAM `TSAEMap.cpp` (extrapolation above the highest speed),
//! `TTurbinaSimple.cpp` (reduced quantities, BSR efficiency); Moraal & Kolmanovsky 1999
//! (SAE 1999-01-0908, similarity below the lowest speed); Watson & Janota 1982 (turbine
//! efficiency against blade speed ratio); Modelica.Fluid `regRoot` (regularisation near
//! zero pressure difference); Fritsch & Carlson 1980 / Fritsch & Butland 1984 (monotone
//! piecewise cubic Hermite interpolation, "PCHIP").
//!
//! Files: `map_file` (reading and validating the JSON maps, calibration multipliers),
//! `extrapolation` (the counter of map extrapolations), `pchip` (monotone cubic
//! interpolation), `compressor` and `turbine` (the maps and their evaluable models).

use std::f64::consts::PI;

use crate::scalar::{Scalar, c, smooth_max};

mod compressor;
mod extrapolation;
mod map_file;
mod pchip;
#[cfg(test)]
mod synthetic_maps;
#[cfg(test)]
mod tests;
mod turbine;

pub use compressor::*;
pub use extrapolation::ExtrapCounter;
pub use map_file::{MapError, MapScale};
pub use turbine::*;

/// Ratio of specific heats used only to form the compressor head coordinate
/// `h = PR^((γ−1)/γ) − 1` of the map (air, γ = 1.4) \[-\]. It is an internal coordinate
/// change (exactly invertible), not a thermodynamic property of the working gas.
pub const GAMMA_MAP: f64 = 1.4;
const K_MAP: f64 = (GAMMA_MAP - 1.0) / GAMMA_MAP;

/// Turbocharger rotor polar moment of inertia of the KKK M4B 754/345 \[kg m²\] (source papers).
pub const TC_INERTIA_KG_M2: f64 = 7.5e-4;

/// rpm → rad/s.
pub const RPM_TO_RAD_S: f64 = PI / 30.0;

/// Left of surge: the flow falls linearly from the surge flow and crosses zero at a
/// shut-off pressure ratio at most `PR_s + SURGE_SHUTOFF_FRAC·(PR_s − 1) + DPR_MIN` \[-\].
pub const SURGE_SHUTOFF_FRAC: f64 = 0.05;
/// Right of choke: a pressure-ratio drop of `CHOKE_DROP_FRAC·(PR_c − 1) + DPR_MIN` below
/// the choke pressure ratio adds one choke flow (plus the passage term) \[-\]. With 4 the
/// flow at PR = 1 is ≈ 1.25 ṁ_choke: in map terms a steep PR drop at nearly constant flow
/// (physics.md §9.1) while dṁ/dPR stays finite.
pub const CHOKE_DROP_FRAC: f64 = 4.0;
/// Minimum pressure-ratio width of the surge/choke extrapolation ramps \[-\].
pub const DPR_MIN: f64 = 0.01;
/// Linearised conductance of the stationary compressor passage, kg/s (corrected) per unit
/// pressure ratio. It is the only flow path at N = 0 (`ṁ = K (1 − PR)`), and fades with
/// speed as `K ν₀⁴/(ν₀⁴ + ν⁴)` (ν = N/N_max, ν₀ = lowest line) so that it does not mask
/// choke at high speed. [F: plausible value, regularised orifice of ≈ 3e-3 m²]
pub const K_PASSAGE: f64 = 5.0;
/// Lower bound on the compressor isentropic efficiency returned by the map \[-\]
/// (extrapolation above the top speed multiplies η by exp(1 − N/N_max)).
pub const ETA_C_MIN: f64 = 0.05;

/// Regularisation parameter δ of the turbine flow function
/// `F = regRoot(1 − ER⁻², δ)` \[-\]; |ER − 1| ≲ δ/2 is the smoothed zone.
pub const TURBINE_REG_DELTA: f64 = 0.01;

/// Reverse flow through the turbine (ER < 1) is this fraction of the mirrored Stodola
/// flow once |1 − ER⁻²| ≫ [`TURBINE_REVERSE_X0`] (higher loss when flowing backwards
/// through rotor and nozzle) \[-\]. [F: plausible value; no surge/backflow data]
pub const TURBINE_REVERSE_FACTOR: f64 = 0.5;
/// Width in x = 1 − ER⁻² over which the reverse-flow damping sets in \[-\].
pub const TURBINE_REVERSE_X0: f64 = 0.1;

const P_FLOOR_PA: f64 = 1.0;
const T_FLOOR_K: f64 = 1.0;

/// Real-part floor: `x` if `x ≥ lo`, else the constant `lo` (derivative 0).
fn floor_re<S: Scalar>(x: S, lo: f64) -> S {
    if x.re() >= lo { x } else { c(lo) }
}

/// Width of the smooth floor on the turbocharger speed in [`shaft_acceleration`] \[rad/s\]
/// (0.01 % of the 15000–45000 rpm range the MWM's turbocharger runs in; the floor only acts
/// near standstill).
pub const SHAFT_SPEED_FLOOR_WIDTH_RAD_S: f64 = 1.0;

/// Turbocharger shaft acceleration \[rad/s²\] (physics.md §9.4, OpenWAM
/// `TEjeTurbogrupo.cpp`): `dω/dt = (η_m P_t − P_c)/(I max(ω, ω_min))`, with the total
/// turbine power P_t \[W\] (sum of the entries), compressor power P_c \[W\], shaft speed ω
/// \[rad/s\], inertia I \[kg m²\] (e.g. [`TC_INERTIA_KG_M2`]), mechanical efficiency η_m \[-\]
/// and a speed floor ω_min \[rad/s\] > 0 that keeps the torque finite at standstill. The
/// floor is the smooth maximum `(ω + ω_min + √((ω − ω_min)² + ε²))/2`, ε =
/// [`SHAFT_SPEED_FLOOR_WIDTH_RAD_S`], so the rate stays C¹ (and its Jacobian continuous)
/// through it; far above the floor it differs from ω by ε²/(4(ω − ω_min)).
pub fn shaft_acceleration<S: Scalar>(
    power_turbine: S,
    power_compressor: S,
    omega: S,
    inertia: f64,
    eta_mech: f64,
    omega_min: f64,
) -> S {
    let omega = smooth_max(omega, c(omega_min), SHAFT_SPEED_FLOOR_WIDTH_RAD_S);
    (power_turbine * eta_mech - power_compressor) / (omega * inertia)
}
