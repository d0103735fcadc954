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

use std::cell::Cell;
use std::f64::consts::PI;
use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::scalar::{Dual64, Scalar, c, is_real, reg_root, smoothstep};

// ---------------------------------------------------------------------------------------
// Constants
// ---------------------------------------------------------------------------------------

/// Ratio of specific heats used only to form the compressor head coordinate
/// `h = PR^((γ−1)/γ) − 1` of the map (air, γ = 1.4) [-]. It is an internal coordinate
/// change (exactly invertible), not a thermodynamic property of the working gas.
pub const GAMMA_MAP: f64 = 1.4;
const K_MAP: f64 = (GAMMA_MAP - 1.0) / GAMMA_MAP;

/// Turbocharger rotor polar moment of inertia of the KKK M4B 754/345 [kg m²] (source papers).
pub const TC_INERTIA_KG_M2: f64 = 7.5e-4;

/// rpm → rad/s.
pub const RPM_TO_RAD_S: f64 = PI / 30.0;

/// Left of surge: the flow falls linearly from the surge flow and crosses zero at a
/// shut-off pressure ratio at most `PR_s + SURGE_SHUTOFF_FRAC·(PR_s − 1) + DPR_MIN` [-].
pub const SURGE_SHUTOFF_FRAC: f64 = 0.05;
/// Right of choke: a pressure-ratio drop of `CHOKE_DROP_FRAC·(PR_c − 1) + DPR_MIN` below
/// the choke pressure ratio adds one choke flow (plus the passage term) [-]. With 4 the
/// flow at PR = 1 is ≈ 1.25 ṁ_choke: in map terms a steep PR drop at nearly constant flow
/// (physics.md §9.1) while dṁ/dPR stays finite.
pub const CHOKE_DROP_FRAC: f64 = 4.0;
/// Minimum pressure-ratio width of the surge/choke extrapolation ramps [-].
pub const DPR_MIN: f64 = 0.01;
/// Linearised conductance of the stationary compressor passage, kg/s (corrected) per unit
/// pressure ratio. It is the only flow path at N = 0 (`ṁ = K (1 − PR)`), and fades with
/// speed as `K ν₀⁴/(ν₀⁴ + ν⁴)` (ν = N/N_max, ν₀ = lowest line) so that it does not mask
/// choke at high speed. [F: plausible value, regularised orifice of ≈ 3e-3 m²]
pub const K_PASSAGE: f64 = 5.0;
/// Lower bound on the compressor isentropic efficiency returned by the map [-]
/// (extrapolation above the top speed multiplies η by exp(1 − N/N_max)).
pub const ETA_C_MIN: f64 = 0.05;

/// Regularisation parameter δ of the turbine flow function
/// `F = regRoot(1 − ER⁻², δ)` [-]; |ER − 1| ≲ δ/2 is the smoothed zone.
pub const TURBINE_REG_DELTA: f64 = 0.01;

/// Reverse flow through the turbine (ER < 1) is this fraction of the mirrored Stodola
/// flow once |1 − ER⁻²| ≫ [`TURBINE_REVERSE_X0`] (higher loss when flowing backwards
/// through rotor and nozzle) [-]. [F: plausible value; no surge/backflow data]
pub const TURBINE_REVERSE_FACTOR: f64 = 0.5;
/// Width in x = 1 − ER⁻² over which the reverse-flow damping sets in [-].
pub const TURBINE_REVERSE_X0: f64 = 0.1;

const P_FLOOR_PA: f64 = 1.0;
const T_FLOOR_K: f64 = 1.0;

// ---------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------

/// Error from reading or validating a map.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("cannot read map file {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The JSON does not parse into the map structure.
    #[error("{what} JSON does not parse at `{path}`: {message}")]
    Parse {
        /// Which map ("compressor map", "turbine map").
        what: String,
        /// JSON path of the offending element.
        path: String,
        /// serde_json's message.
        message: String,
    },
    /// The map parsed but is not usable; every problem found is listed.
    #[error("{what} is invalid ({} problem(s)):\n  {}", .issues.len(), .issues.join("\n  "))]
    Invalid {
        /// Which map.
        what: String,
        /// One message per problem, each starting with a JSON-path-like location.
        issues: Vec<String>,
    },
}

impl MapError {
    /// The list of validation problems (empty for I/O and parse errors).
    pub fn issues(&self) -> &[String] {
        match self {
            MapError::Invalid { issues, .. } => issues,
            _ => &[],
        }
    }
}

fn parse_json<T: for<'de> Deserialize<'de>>(s: &str, what: &str) -> Result<T, MapError> {
    let de = &mut serde_json::Deserializer::from_str(s);
    serde_path_to_error::deserialize(de).map_err(|e| MapError::Parse {
        what: what.to_string(),
        path: e.path().to_string(),
        message: e.inner().to_string(),
    })
}

fn read_file(path: &Path) -> Result<String, MapError> {
    std::fs::read_to_string(path).map_err(|source| MapError::Io { path: path.display().to_string(), source })
}

/// Collects validation problems.
struct Issues(Vec<String>);

impl Issues {
    fn push(&mut self, loc: &str, msg: impl fmt::Display) {
        self.0.push(format!("{loc}: {msg}"));
    }
    /// Finite and > 0 (or ≥ 0 if `allow_zero`); returns whether the value is usable.
    fn positive(&mut self, loc: &str, v: f64, allow_zero: bool) -> bool {
        if !v.is_finite() {
            self.push(loc, format!("{v} is not a finite number"));
            false
        } else if v < 0.0 || (!allow_zero && v == 0.0) {
            let need = if allow_zero { ">= 0" } else { "> 0" };
            self.push(loc, format!("{v} must be {need}"));
            false
        } else {
            true
        }
    }
    fn finish(self, what: &str) -> Result<(), MapError> {
        if self.0.is_empty() { Ok(()) } else { Err(MapError::Invalid { what: what.to_string(), issues: self.0 }) }
    }
}

// ---------------------------------------------------------------------------------------
// Extrapolation counter and calibration multipliers
// ---------------------------------------------------------------------------------------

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

fn bump(c: &Cell<u64>) {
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

/// Calibration multipliers applied to a map (OpenWAM `FMassMultiplier`, `FCRMultiplier`,
/// `FEffMultiplier` convention):
/// * `flow`: map mass flow × flow;
/// * `eta`: map efficiency × eta;
/// * `pr`: (map PR − 1) × pr, i.e. a query ratio X is looked up at `1 + (X − 1)/pr`
///   (X = compressor PR or turbine expansion ratio). The thermodynamics (outlet
///   temperature, power, blade speed ratio) always use the real X.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapScale {
    /// Mass-flow multiplier [-].
    pub flow: f64,
    /// Efficiency multiplier [-].
    pub eta: f64,
    /// Multiplier of (pressure ratio − 1) [-].
    pub pr: f64,
}

impl Default for MapScale {
    fn default() -> Self {
        Self { flow: 1.0, eta: 1.0, pr: 1.0 }
    }
}

impl MapScale {
    fn check(&self, issues: &mut Issues) {
        issues.positive("scale.flow", self.flow, false);
        issues.positive("scale.eta", self.eta, false);
        issues.positive("scale.pr", self.pr, false);
    }
}

// ---------------------------------------------------------------------------------------
// Monotone piecewise cubic Hermite interpolation (PCHIP)
// ---------------------------------------------------------------------------------------

/// Fritsch–Butland node slope from the two adjacent secants (weighted harmonic mean,
/// zero at a local extremum). Shape preserving; |d| ≤ 3 min(|Δ₀|, |Δ₁|).
fn fb_slope<S: Scalar>(h0: f64, h1: f64, del0: S, del1: S) -> S {
    if del0.re() * del1.re() <= 0.0 {
        c(0.0)
    } else {
        let w1 = 2.0 * h1 + h0;
        let w2 = h1 + 2.0 * h0;
        c::<S>(w1 + w2) / (c::<S>(w1) / del0 + c::<S>(w2) / del1)
    }
}

/// Cubic Hermite basis [h00, h10, h01, h11] at local coordinate `t` ∈ [0, 1].
#[inline]
fn hermite_basis<S: Scalar>(t: S) -> [S; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [t3 * 2.0 - t2 * 3.0 + 1.0, t3 - t2 * 2.0 + t, t2 * 3.0 - t3 * 2.0, t3 - t2]
}

/// Cubic Hermite through (y0, d0), (y1, d1) with basis `w` ([`hermite_basis`]) on an
/// interval of width `h`.
#[inline]
fn hermite_with<S: Scalar + std::ops::Mul<Y, Output = S>, Y: Scalar>(
    w: &[S; 4],
    h: f64,
    y0: Y,
    y1: Y,
    d0: Y,
    d1: Y,
) -> S {
    w[0] * y0 + w[1] * d0 * h + w[2] * y1 + w[3] * d1 * h
}

/// Cubic Hermite on one interval of width `h`, local coordinate `t` ∈ [0, 1].
fn hermite<S: Scalar>(t: S, h: f64, y0: S, y1: S, d0: S, d1: S) -> S {
    hermite_with(&hermite_basis(t), h, y0, y1, d0, d1)
}

/// Index i of the interval [x_i, x_{i+1}] for x (clamped to [0, n−2]).
fn locate(xs: &[f64], x: f64) -> usize {
    let n = xs.len();
    if n < 2 {
        return 0;
    }
    // partition_point: first index with xs[k] > x
    let k = xs.partition_point(|v| *v <= x);
    k.saturating_sub(1).min(n - 2)
}

/// PCHIP through values that are themselves scalars (computed on demand by `yv`), used
/// across speed lines. Only the four nodes i−1 … i+2 are evaluated. End slopes are the end
/// secants.
fn pchip_local<S: Scalar>(xs: &[f64], i: usize, yv: impl Fn(usize) -> S, xq: S) -> S {
    let n = xs.len();
    if n < 2 {
        return yv(0);
    }
    let h = xs[i + 1] - xs[i];
    let y0 = yv(i);
    let y1 = yv(i + 1);
    let del = (y1 - y0) / h;
    let d0 = if i == 0 {
        del
    } else {
        let hm = xs[i] - xs[i - 1];
        fb_slope(hm, h, (y0 - yv(i - 1)) / hm, del)
    };
    let d1 = if i + 2 >= n {
        del
    } else {
        let hp = xs[i + 2] - xs[i + 1];
        fb_slope(h, hp, del, (yv(i + 2) - y1) / hp)
    };
    hermite((xq - xs[i]) / h, h, y0, y1, d0, d1)
}

/// Interval `i` (width `h`) and Hermite basis `w` of a query point of a [`Pchip`].
struct Basis<S> {
    i: usize,
    h: f64,
    w: [S; 4],
}

/// A PCHIP through fixed f64 data, with precomputed node slopes.
#[derive(Debug, Clone)]
struct Pchip {
    x: Vec<f64>,
    y: Vec<f64>,
    d: Vec<f64>,
}

impl Pchip {
    /// `x` strictly increasing, at least two points (checked by the map validators).
    fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        let n = x.len();
        let mut d = vec![0.0; n];
        if n >= 2 {
            let del: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / (x[k + 1] - x[k])).collect();
            d[0] = del[0];
            d[n - 1] = del[n - 2];
            for k in 1..n - 1 {
                d[k] = fb_slope(x[k] - x[k - 1], x[k + 1] - x[k], del[k - 1], del[k]);
            }
        }
        Self { x, y, d }
    }

    fn last_x(&self) -> f64 {
        self.x.last().copied().unwrap_or(0.0)
    }

    /// Value; outside the data the end cubic is continued (used for β, which only leaves
    /// [0, 1] by rounding).
    fn eval<S: Scalar>(&self, xq: S) -> S {
        match self.basis(xq) {
            Some(b) => self.eval_with(&b),
            None => c(self.y.first().copied().unwrap_or(0.0)),
        }
    }

    /// The interval of `xq` and its Hermite basis, for evaluating several PCHIPs on the same
    /// nodes with one look-up ([`Pchip::eval_with`]); `None` with fewer than two nodes.
    #[inline]
    fn basis<S: Scalar>(&self, xq: S) -> Option<Basis<S>> {
        if self.x.len() < 2 {
            return None;
        }
        let i = locate(&self.x, xq.re());
        let h = self.x[i + 1] - self.x[i];
        Some(Basis { i, h, w: hermite_basis((xq - self.x[i]) / h) })
    }

    /// Value from a basis found on this PCHIP's nodes (or on identical ones).
    #[inline]
    fn eval_with<S: Scalar>(&self, b: &Basis<S>) -> S {
        let i = b.i;
        hermite_with(&b.w, b.h, self.y[i], self.y[i + 1], self.d[i], self.d[i + 1])
    }

    /// First (`last` false) or last node value: what [`Pchip::eval`] gives exactly at the
    /// first or last node (the Hermite basis there is [1, 0, 0, 0] or [0, 0, 1, 0]).
    fn end_value(&self, last: bool) -> f64 {
        let v = if last { self.y.last() } else { self.y.first() };
        v.copied().unwrap_or(0.0)
    }

    /// Value, held constant outside the data.
    fn eval_clamped<S: Scalar>(&self, xq: S) -> S {
        let n = self.x.len();
        if n == 0 {
            c(0.0)
        } else if xq.re() <= self.x[0] {
            c(self.y[0])
        } else if xq.re() >= self.x[n - 1] {
            c(self.y[n - 1])
        } else {
            self.eval(xq)
        }
    }
}

/// Real-part floor: `x` if `x ≥ lo`, else the constant `lo` (derivative 0).
fn floor_re<S: Scalar>(x: S, lo: f64) -> S {
    if x.re() >= lo { x } else { c(lo) }
}

// ---------------------------------------------------------------------------------------
// Compressor map: JSON image and validation
// ---------------------------------------------------------------------------------------

/// One measured (or synthetic) point of a compressor speed line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressorMapPoint {
    /// Corrected mass flow ṁ √(T01/T_ref)/(p01/p_ref) [kg/s].
    pub mdot_corr_kg_s: f64,
    /// Total-to-total pressure ratio p02/p01 [-].
    pub pr: f64,
    /// Total-to-total isentropic efficiency [-].
    pub eta: f64,
}

/// One compressor speed line, points ordered from surge (lowest flow, highest PR) to choke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressorSpeedLine {
    /// Corrected speed N √(T_ref/T01) \[rpm\].
    pub n_corr_rpm: f64,
    /// Points, surge → choke.
    pub points: Vec<CompressorMapPoint>,
}

/// Compressor map file (`models/maps/*_compressor.json`), schema version 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressorMap {
    /// Must be 1.
    pub schema_version: u32,
    /// Short name.
    pub name: String,
    /// Where the numbers come from.
    pub source: String,
    /// Reference temperature of the corrected quantities \[K\].
    #[serde(rename = "t_ref_K")]
    pub t_ref_k: f64,
    /// Reference pressure of the corrected quantities \[bar\].
    pub p_ref_bar: f64,
    /// Speed lines, by increasing corrected speed.
    pub speed_lines: Vec<CompressorSpeedLine>,
}

const COMP_WHAT: &str = "compressor map";
const TURB_WHAT: &str = "turbine map";

impl CompressorMap {
    /// Parses a compressor map from JSON text and validates it
    /// ([`CompressorMap::validate`]). Parse errors name the JSON path.
    pub fn from_json_str(s: &str) -> Result<Self, MapError> {
        let map: Self = parse_json(s, COMP_WHAT)?;
        map.validate()?;
        Ok(map)
    }

    /// Reads, parses and validates a compressor map file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, MapError> {
        Self::from_json_str(&read_file(path.as_ref())?)
    }

    /// Checks the map and reports all problems at once: schema version, positive finite
    /// references, ≥ 2 speed lines with finite positive, strictly increasing speeds,
    /// ≥ 3 points per line, finite positive flow and PR, 0 < η ≤ 1, flow strictly
    /// increasing and PR strictly decreasing along each line, surge PR and choke flow
    /// increasing with speed.
    pub fn validate(&self) -> Result<(), MapError> {
        let mut is = Issues(Vec::new());
        if self.schema_version != 1 {
            is.push("schema_version", format!("{} is not supported (expected 1)", self.schema_version));
        }
        is.positive("t_ref_K", self.t_ref_k, false);
        is.positive("p_ref_bar", self.p_ref_bar, false);
        if self.speed_lines.len() < 2 {
            is.push("speed_lines", format!("{} speed line(s); at least 2 are needed", self.speed_lines.len()));
        }
        let mut prev_speed: Option<f64> = None;
        let mut prev_surge_pr: Option<f64> = None;
        let mut prev_choke_flow: Option<f64> = None;
        for (i, line) in self.speed_lines.iter().enumerate() {
            let lp = format!("speed_lines[{i}]");
            let nloc = format!("{lp}.n_corr_rpm");
            if is.positive(&nloc, line.n_corr_rpm, false) {
                if let Some(p) = prev_speed
                    && line.n_corr_rpm <= p
                {
                    is.push(
                        &nloc,
                        format!(
                            "{} is not above the previous line's {} (speed lines must be sorted by strictly increasing speed)",
                            line.n_corr_rpm, p
                        ),
                    );
                }
                prev_speed = Some(line.n_corr_rpm);
            }
            if line.points.len() < 3 {
                is.push(&format!("{lp}.points"), format!("{} point(s); at least 3 are needed", line.points.len()));
            }
            let mut prev: Option<CompressorMapPoint> = None;
            let mut all_ok = true;
            for (j, p) in line.points.iter().enumerate() {
                let pp = format!("{lp}.points[{j}]");
                let ok_m = is.positive(&format!("{pp}.mdot_corr_kg_s"), p.mdot_corr_kg_s, false);
                let ok_pr = is.positive(&format!("{pp}.pr"), p.pr, false);
                let mut ok_eta = is.positive(&format!("{pp}.eta"), p.eta, false);
                if ok_eta && p.eta > 1.0 {
                    is.push(&format!("{pp}.eta"), format!("{} must be <= 1", p.eta));
                    ok_eta = false;
                }
                all_ok &= ok_m && ok_pr && ok_eta;
                if let Some(q) = prev {
                    if ok_m && q.mdot_corr_kg_s.is_finite() && p.mdot_corr_kg_s <= q.mdot_corr_kg_s {
                        is.push(
                            &format!("{pp}.mdot_corr_kg_s"),
                            format!(
                                "{} is not above the previous point's {} (mass flow must increase from surge to choke along a speed line)",
                                p.mdot_corr_kg_s, q.mdot_corr_kg_s
                            ),
                        );
                    }
                    if ok_pr && q.pr.is_finite() && p.pr >= q.pr {
                        is.push(
                            &format!("{pp}.pr"),
                            format!(
                                "{} is not below the previous point's {} (PR must decrease with mass flow along a speed line)",
                                p.pr, q.pr
                            ),
                        );
                    }
                }
                prev = Some(*p);
            }
            if all_ok && !line.points.is_empty() {
                let surge = line.points[0];
                let choke = line.points[line.points.len() - 1];
                if let Some(sp) = prev_surge_pr
                    && surge.pr <= sp
                {
                    is.push(
                        &format!("{lp}.points[0].pr"),
                        format!(
                            "surge PR {} is not above the slower line's surge PR {} (speed lines must not cross)",
                            surge.pr, sp
                        ),
                    );
                }
                if let Some(cm) = prev_choke_flow
                    && choke.mdot_corr_kg_s <= cm
                {
                    is.push(
                        &format!("{lp}.points[{}].mdot_corr_kg_s", line.points.len() - 1),
                        format!("choke flow {} is not above the slower line's choke flow {}", choke.mdot_corr_kg_s, cm),
                    );
                }
                prev_surge_pr = Some(surge.pr);
                prev_choke_flow = Some(choke.mdot_corr_kg_s);
            }
        }
        is.finish(COMP_WHAT)
    }
}

// ---------------------------------------------------------------------------------------
// Compressor model
// ---------------------------------------------------------------------------------------

/// One prepared speed line: similarity-normalised quantities as PCHIPs in β ∈ [0, 1].
#[derive(Debug, Clone)]
struct CompLine {
    /// ṁ_corr/ν [kg/s].
    q_flow: Pchip,
    /// h/ν², h = PR^((γ−1)/γ) − 1 with γ = [`GAMMA_MAP`] [-].
    q_head: Pchip,
    /// η [-].
    eta: Pchip,
}

impl CompLine {
    /// [ṁ/ν, h/ν², η] at `on`. The three PCHIPs share the β nodes of the line, so one
    /// interval look-up and one Hermite basis serve all three.
    fn eval_all<S: Scalar>(&self, on: On<S>) -> [S; 3] {
        match on {
            On::Beta(beta) => match self.q_flow.basis(beta) {
                Some(b) => [self.q_flow.eval_with(&b), self.q_head.eval_with(&b), self.eta.eval_with(&b)],
                None => [self.q_flow.eval(beta), self.q_head.eval(beta), self.eta.eval(beta)],
            },
            On::Surge | On::Choke => {
                let last = matches!(on, On::Choke);
                [self.q_flow.end_value(last), self.q_head.end_value(last), self.eta.end_value(last)].map(c)
            }
        }
    }

    /// h/ν² at `on`.
    fn head<S: Scalar>(&self, on: On<S>) -> S {
        match on {
            On::Beta(beta) => self.q_head.eval(beta),
            On::Surge => c(self.q_head.end_value(false)),
            On::Choke => c(self.q_head.end_value(true)),
        }
    }
}

/// Where a point lies on the map ([`Compressor::map_position`]): ν = N/N_max, PR on the
/// map's axis, PR at the surge and choke ends of the speed line, and the line heads there
/// ([`Compressor::line_head`]).
struct MapPosition<S> {
    nu: S,
    pr_map: S,
    pr_s: S,
    pr_c: S,
    h_s: f64,
    h_c: f64,
}

/// Where a speed line is read: at β, or at its surge (β = 0) or choke (β = 1) end. The ends
/// are the tabulated end points, read directly (what the PCHIPs give there, exactly).
#[derive(Clone, Copy)]
enum On<S> {
    Beta(S),
    Surge,
    Choke,
}

/// Result of a compressor map look-up (map scale applied).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressorPoint<S> {
    /// Corrected mass flow [kg/s] (negative: back-flow left of the shut-off PR).
    pub mdot_corr: S,
    /// Isentropic efficiency [-].
    pub eta: S,
}

/// Compressor state in physical (uncorrected) quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressorState<S> {
    /// Actual mass flow [kg/s].
    pub mdot: S,
    /// Isentropic efficiency [-].
    pub eta: S,
    /// Outlet total temperature \[K\].
    pub t02: S,
    /// Power absorbed from the shaft \[W\].
    pub power: S,
}

/// Prepared compressor model: map, β-line splines and calibration multipliers.
#[derive(Debug, Clone)]
pub struct Compressor {
    map: CompressorMap,
    scale: MapScale,
    /// ν_i = N_i/N_max for the speed lines.
    nu: Vec<f64>,
    lines: Vec<CompLine>,
    /// Each line's h/ν² at β = m / [`HEAD_GRID`], m = 0..=HEAD_GRID: where the inversion
    /// starts ([`Compressor::invert_beta`]).
    head_grid: Vec<Vec<f64>>,
    n_max_rpm: f64,
    t_ref: f64,
    p_ref: f64,
    /// η at N = 0: mean of the lowest line's tabulated efficiencies [-].
    eta_zero_speed: f64,
}

/// Intervals of the β grid on which the compressor map inversion finds its starting
/// interval. With 64 the linear start inside the bracketing interval is within about 1e-4
/// of the root, so the Newton iteration usually ends after two evaluations instead of four
/// from the secant between the line's ends.
const HEAD_GRID: usize = 64;

fn pr_from_head<S: Scalar>(h: S) -> S {
    (h + 1.0).powf(1.0 / K_MAP)
}

impl Compressor {
    /// Prepares a validated map for evaluation with calibration multipliers `scale`.
    ///
    /// Each speed line is re-parameterised by β ∈ [0, 1] = normalised cumulative chord
    /// length in (ṁ/Δṁ_line, h/Δh_line) from surge (β = 0) to choke (β = 1); ṁ/ν, h/ν²
    /// and η become PCHIPs in β through the tabulated points (so the tabulated points are
    /// reproduced exactly). Errors: the map's or the scale's validation problems.
    pub fn new(map: CompressorMap, scale: MapScale) -> Result<Self, MapError> {
        map.validate()?;
        let mut is = Issues(Vec::new());
        scale.check(&mut is);
        is.finish(COMP_WHAT)?;
        let n_max_rpm = map.speed_lines.last().map(|l| l.n_corr_rpm).unwrap_or(1.0);
        let mut nu = Vec::with_capacity(map.speed_lines.len());
        let mut lines = Vec::with_capacity(map.speed_lines.len());
        for line in &map.speed_lines {
            let v = line.n_corr_rpm / n_max_rpm;
            let m: Vec<f64> = line.points.iter().map(|p| p.mdot_corr_kg_s).collect();
            let h: Vec<f64> = line.points.iter().map(|p| p.pr.powf(K_MAP) - 1.0).collect();
            let e: Vec<f64> = line.points.iter().map(|p| p.eta).collect();
            let beta = beta_coordinates(&m, &h);
            lines.push(CompLine {
                q_flow: Pchip::new(beta.clone(), m.iter().map(|x| x / v).collect()),
                q_head: Pchip::new(beta.clone(), h.iter().map(|x| x / (v * v)).collect()),
                eta: Pchip::new(beta, e),
            });
            nu.push(v);
        }
        let eta_zero_speed = map
            .speed_lines
            .first()
            .map_or(0.5, |l| l.points.iter().map(|p| p.eta).sum::<f64>() / l.points.len().max(1) as f64);
        let head_grid = lines
            .iter()
            .map(|l| (0..=HEAD_GRID).map(|m| l.head(On::Beta(m as f64 / HEAD_GRID as f64))).collect())
            .collect();
        Ok(Self {
            eta_zero_speed,
            t_ref: map.t_ref_k,
            p_ref: map.p_ref_bar * 1e5,
            map,
            scale,
            nu,
            lines,
            head_grid,
            n_max_rpm,
        })
    }

    /// [`Self::line_head`] at ν and β = m / [`HEAD_GRID`], from the lines' heads tabulated
    /// there (the same values and operations, so the same result to the bit) [-]. `i` is
    /// `locate(&self.nu, ν)`, found once per inversion.
    fn line_head_on_grid(&self, nu: f64, i: usize, m: usize) -> f64 {
        self.head_across_lines(nu, || i, |k| self.head_grid[k][m])
    }

    /// Parses, validates and prepares a compressor map from JSON text.
    pub fn from_json_str(s: &str, scale: MapScale) -> Result<Self, MapError> {
        Self::new(CompressorMap::from_json_str(s)?, scale)
    }

    /// Reads, validates and prepares a compressor map file.
    pub fn from_file(path: impl AsRef<Path>, scale: MapScale) -> Result<Self, MapError> {
        Self::new(CompressorMap::from_file(path)?, scale)
    }

    /// The underlying map.
    pub fn map(&self) -> &CompressorMap {
        &self.map
    }

    /// The calibration multipliers.
    pub fn scale(&self) -> MapScale {
        self.scale
    }

    /// Replaces the calibration multipliers; each must be finite and > 0.
    pub fn set_scale(&mut self, scale: MapScale) -> Result<(), MapError> {
        let mut is = Issues(Vec::new());
        scale.check(&mut is);
        is.finish(COMP_WHAT)?;
        self.scale = scale;
        Ok(())
    }

    /// Reference temperature T_ref of the corrected quantities \[K\].
    pub fn t_ref(&self) -> f64 {
        self.t_ref
    }

    /// Reference pressure p_ref of the corrected quantities \[Pa\].
    pub fn p_ref(&self) -> f64 {
        self.p_ref
    }

    /// Corrected speed `N_corr = N / sqrt(T01/T_ref)` \[rpm\] from the shaft speed ω [rad/s]
    /// and the inlet total temperature T01 \[K\] (physics.md §9.1).
    pub fn corrected_speed_rpm<S: Scalar>(&self, omega_rad_s: S, t01: S) -> S {
        omega_rad_s / RPM_TO_RAD_S / (floor_re(t01, T_FLOOR_K) / self.t_ref).sqrt()
    }

    /// Actual mass flow `ṁ = ṁ_corr (p01/p_ref) / sqrt(T01/T_ref)` [kg/s] from the corrected
    /// flow [kg/s], p01 \[Pa\], T01 \[K\] (physics.md §9.1).
    pub fn actual_mass_flow<S: Scalar>(&self, mdot_corr: S, p01: S, t01: S) -> S {
        mdot_corr * (p01 / self.p_ref) / (floor_re(t01, T_FLOOR_K) / self.t_ref).sqrt()
    }

    /// [ṁ/ν, h/ν², η] interpolated across speed lines (PCHIP in ν), ν in the map range.
    /// Each of the (up to four) lines the PCHIP needs is read once for all three.
    fn q_interp_all<S: Scalar>(&self, nu: S, on: On<S>) -> [S; 3] {
        let i = locate(&self.nu, nu.re());
        let first = i.saturating_sub(1);
        let last = (i + 2).min(self.lines.len() - 1);
        let mut vals = [[S::zero(); 3]; 4];
        for k in first..=last {
            vals[k - first] = self.lines[k].eval_all(on);
        }
        std::array::from_fn(|q| pchip_local(&self.nu, i, |k| vals[k - first][q], nu))
    }

    /// The line head at ν ≥ 0 from each line's value `head_of(k)` of h/ν² [-]: ν² times the
    /// lowest line's below ν₀, the top line's (unscaled) above ν = 1, ν² times their PCHIP in
    /// ν between, with `i()` = `locate(&self.nu, ν)` (called only there).
    /// [`Self::line_head`] and [`Self::line_head_on_grid`] differ only in where the lines'
    /// values come from, so both go through here and agree to the bit.
    fn head_across_lines<S: Scalar>(&self, nu: S, i: impl FnOnce() -> usize, head_of: impl Fn(usize) -> S) -> S {
        if nu.re() < self.nu[0] {
            nu * nu * head_of(0)
        } else if nu.re() > 1.0 {
            head_of(self.lines.len() - 1)
        } else {
            nu * nu * pchip_local(&self.nu, i(), head_of, nu)
        }
    }

    /// The head variable the speed line ν ≥ 0 is inverted in, at `on` [-]: the isentropic
    /// head h = PR^κ − 1 (κ = (γ−1)/γ) for ν₀ ≤ ν ≤ 1 (ν² times the PCHIP of h/ν² across the
    /// lines) and below ν₀ (ν² times the lowest line's h/ν²); above ν = 1 the top line's
    /// head, which [`Self::pr_of_line_head`] scales by ν^1.2. Why a head and not PR: PR is a
    /// fixed increasing function of it, so β solves PR(β) = PR* exactly where it solves
    /// h(β) = h*, and the inversion's iterations need no `powf`.
    fn line_head<S: Scalar>(&self, nu: S, on: On<S>) -> S {
        self.head_across_lines(nu, || locate(&self.nu, nu.re()), |k| self.lines[k].head(on))
    }

    /// PR from the line head `h` of [`Self::line_head`] at ν: `(h + 1)^(1/κ)`, above ν = 1
    /// OpenWAM's `(PR_top − 1) ν^1.2 + 1`.
    fn pr_of_line_head<S: Scalar>(&self, nu: S, h: S) -> S {
        if nu.re() > 1.0 { (pr_from_head(h) - 1.0) * nu.powf(1.2) + 1.0 } else { pr_from_head(h) }
    }

    /// The inverse of [`Self::pr_of_line_head`]: the line head whose PR at ν is `pr`.
    fn line_head_of_pr<S: Scalar>(&self, nu: S, pr: S) -> S {
        let pr_line = if nu.re() > 1.0 { (pr - 1.0) / nu.powf(1.2) + 1.0 } else { pr };
        pr_line.powf(K_MAP) - 1.0
    }

    /// (ṁ_corr, PR, η) on the speed line ν ≥ 0 at β (map axes, unscaled).
    ///
    /// * ν₀ ≤ ν ≤ 1: PCHIP in ν of ṁ/ν, h/ν², η at fixed β;
    /// * ν < ν₀: similarity with the lowest line: ṁ ∝ ν, h ∝ ν², η kept (Moraal &
    ///   Kolmanovsky 1999); at ν = 0 the line collapses to (ṁ = 0, PR = 1). Because the
    ///   whole line collapses onto PR = 1, η(β) is blended towards the β-independent mean
    ///   η of the lowest line with w = smoothstep(ν/ν₀) (w = 1 at ν₀ with zero slope,
    ///   w = 0 at ν = 0), which keeps η continuous in (N, PR) at N = 0;
    /// * ν > 1: OpenWAM `TSAEMap::InterpolateMAP`: ṁ ∝ ν^1.2, (PR − 1) ∝ ν^1.2,
    ///   η × exp(1 − ν).
    fn line_point<S: Scalar>(&self, nu: S, on: On<S>) -> (S, S, S) {
        let nu0 = self.nu[0];
        if nu.re() < nu0 {
            let [flow, head, eta0] = self.lines[0].eval_all(on);
            let m = nu * flow;
            let pr = pr_from_head(nu * nu * head);
            let w = smoothstep(nu / nu0);
            let eta = eta0 * w + (c::<S>(1.0) - w) * self.eta_zero_speed;
            (m, pr, eta)
        } else if nu.re() > 1.0 {
            let top = self.lines.len() - 1;
            let [flow, head, eta_top] = self.lines[top].eval_all(on);
            let s = nu.powf(1.2);
            let m = flow * s;
            let pr = (pr_from_head(head) - 1.0) * s + 1.0;
            let eta = eta_top * (-nu + 1.0).exp();
            (m, pr, eta)
        } else {
            let [flow, head, eta] = self.q_interp_all(nu, on);
            (nu * flow, pr_from_head(nu * nu * head), eta)
        }
    }

    /// Solves h(β; ν) = target for β ∈ (0, 1) in f64 (safeguarded Newton with bisection),
    /// h the line head of [`Self::line_head`], given h(0) = `h_surge` > target > h(1) =
    /// `h_choke`, started inside the interval of the β grid ([`HEAD_GRID`]) that brackets
    /// the target. Returns β, h(β) − target and ∂h/∂β at β. Converged when
    /// |h − target| ≤ 1e-14 κ (1 + target), which is |PR − PR*| ≤ 1e-14 PR* below ν = 1
    /// (dPR/dh = PR/(κ (1 + h))), or when the Newton step left is below 1e-8, which the
    /// caller then takes.
    fn invert_beta(&self, nu: f64, target: f64, h_surge: f64, h_choke: f64) -> (f64, f64, f64) {
        let eval = |b: f64| {
            let v = self.line_head(Dual64::from(nu), On::Beta(Dual64::new(b, 1.0)));
            (v.re - target, v.eps)
        };
        // The start: bisect the β grid (f64 line heads, no dual parts) for the interval whose
        // ends bracket the target, then interpolate linearly inside it; the interval's ends
        // are a valid bracket for the iteration (continuity), whatever h(β) does between.
        let (mut m_lo, mut m_hi) = (0, HEAD_GRID);
        let (mut g_lo, mut g_hi) = (h_surge - target, h_choke - target);
        let i = locate(&self.nu, nu);
        while m_hi - m_lo > 1 {
            let mid = (m_lo + m_hi) / 2;
            let g = self.line_head_on_grid(nu, i, mid) - target;
            if g > 0.0 {
                (m_lo, g_lo) = (mid, g);
            } else {
                (m_hi, g_hi) = (mid, g);
            }
        }
        let dbeta = 1.0 / HEAD_GRID as f64;
        let (mut lo, mut hi) = (m_lo as f64 * dbeta, m_hi as f64 * dbeta);
        let frac = if g_lo - g_hi > 0.0 { g_lo / (g_lo - g_hi) } else { 0.5 };
        let mut b = (lo + frac * dbeta).clamp(1e-6, 1.0 - 1e-6);
        let tol = 1e-14 * K_MAP * (1.0 + target.abs());
        let mut last = (b, f64::NAN, -1.0);
        for _ in 0..200 {
            let (g, dg) = eval(b);
            last = (b, g, dg);
            // Converged when the residual is at round-off, or when the next Newton step is
            // below 1e-8: the caller's closing Newton step (in `S`) takes it, leaving an error
            // of about (g''/2g')·1e-16, round-off again.
            if g.abs() <= tol || (dg.is_finite() && dg != 0.0 && (g / dg).abs() <= 1e-8) {
                break;
            }
            if g > 0.0 {
                lo = b;
            } else {
                hi = b;
            }
            if hi - lo <= 4.0 * f64::EPSILON {
                break;
            }
            let newton = if dg.is_finite() && dg != 0.0 { b - g / dg } else { f64::NAN };
            b = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        }
        last
    }

    /// Where (`n_corr_rpm` \[rpm\], `pr` [-]) lies on the map, without inverting it:
    /// ν = N/N_max, PR_map, PR_surge(ν), PR_choke(ν), the pressure ratios on the map's axis
    /// (unscaled; see [`Compressor::compressor_point`]), and the line heads at surge and
    /// choke; N < 0 taken as 0. Counts in `counter`
    /// each way the point lies outside the map (below or above its speed range, left of
    /// surge, right of choke).
    fn map_position<S: Scalar>(&self, n_corr_rpm: S, pr: S, counter: &ExtrapCounter) -> MapPosition<S> {
        let n = if n_corr_rpm.re() > 0.0 { n_corr_rpm } else { c(0.0) };
        let nu = n / self.n_max_rpm;
        if nu.re() < self.nu[0] {
            bump(&counter.below_min_speed);
        } else if nu.re() > 1.0 {
            bump(&counter.above_max_speed);
        }
        let pr_map = (pr - 1.0) / self.scale.pr + 1.0;
        let (h_s, h_c) = (self.line_head(nu, On::Surge), self.line_head(nu, On::Choke));
        let (pr_s, pr_c) = (self.pr_of_line_head(nu, h_s), self.pr_of_line_head(nu, h_c));
        if pr_map.re() > pr_s.re() * (1.0 + 1e-12) {
            bump(&counter.left_of_surge);
        } else if pr_map.re() < pr_c.re() * (1.0 - 1e-12) {
            bump(&counter.right_of_choke);
        }
        MapPosition { nu, pr_map, pr_s, pr_c, h_s: h_s.re(), h_c: h_c.re() }
    }

    /// Count in `counter` the ways the point (`n_corr_rpm` \[rpm\], `pr` [-]) lies outside
    /// the map, as [`Compressor::compressor_point`] would, without inverting the map for the
    /// flow.
    pub fn count_extrapolation(&self, n_corr_rpm: f64, pr: f64, counter: &ExtrapCounter) {
        let _ = self.map_position(n_corr_rpm, pr, counter);
    }

    /// Compressor map look-up: corrected mass flow and isentropic efficiency at corrected
    /// speed `n_corr_rpm` \[rpm\] and total-to-total pressure ratio `pr` = p02/p01 [-].
    ///
    /// Inside the map: PR(β; N) = PR is inverted for β in the line head h(β; N) = h(PR)
    /// (f64 safeguarded Newton, then one Newton step in `S` so the dual parts carry the
    /// exact implicit derivative dβ = −(∂h/∂N dN − dh(PR))/(∂h/∂β)); then ṁ(β; N),
    /// η(β; N). Outside (each counted in
    /// `counter`):
    /// * N < N_min, N > N_max: see the speed-line extrapolation (similarity below, OpenWAM
    ///   (N/N_max)^1.2 above); N < 0 is treated as 0;
    /// * PR > PR_surge(N) (left of surge, no surge dynamics):
    ///   `ṁ = ṁ_s − (ṁ_s/ΔP_so + K_p)(PR − PR_s)` with
    ///   ΔP_so = [`SURGE_SHUTOFF_FRAC`]·(PR_s − 1) + [`DPR_MIN`]: zero flow at a shut-off
    ///   PR slightly above surge, back-flow (ṁ < 0) beyond, η = η_s;
    /// * PR < PR_choke(N): `ṁ = ṁ_c + (ṁ_c/ΔP_ch + K_p)(PR_c − PR)`, ΔP_ch =
    ///   [`CHOKE_DROP_FRAC`]·(PR_c − 1) + [`DPR_MIN`], η = η_c;
    ///
    /// with K_p = [`K_PASSAGE`]·ν₀⁴/(ν₀⁴ + ν⁴). At N = 0 this gives ṁ = K_PASSAGE (1 − PR).
    /// The result is continuous in (N, PR), piecewise smooth, finite for finite inputs.
    /// [`MapScale`]: the map is read at PR_map = 1 + (PR − 1)/scale.pr, ṁ × scale.flow,
    /// η × scale.eta; η ≥ [`ETA_C_MIN`].
    pub fn compressor_point<S: Scalar>(&self, n_corr_rpm: S, pr: S, counter: &ExtrapCounter) -> CompressorPoint<S> {
        let MapPosition { nu, pr_map, pr_s, pr_c, h_s, h_c } = self.map_position(n_corr_rpm, pr, counter);
        let nu0 = self.nu[0];
        let nu0_4 = nu0.powi(4);
        let k_pass = c::<S>(K_PASSAGE * nu0_4) / (nu.powi(4) + nu0_4);
        let (m, eta) = if pr_map.re() >= pr_s.re() {
            let (m_s, _, eta_s) = self.line_point(nu, On::Surge);
            let dp_so = floor_re(pr_s - 1.0, 0.0) * SURGE_SHUTOFF_FRAC + DPR_MIN;
            let k = m_s / dp_so + k_pass;
            (m_s - k * (pr_map - pr_s), eta_s)
        } else if pr_map.re() <= pr_c.re() {
            let (m_c, _, eta_c) = self.line_point(nu, On::Choke);
            let dp_ch = floor_re(pr_c - 1.0, 0.0) * CHOKE_DROP_FRAC + DPR_MIN;
            let k = m_c / dp_ch + k_pass;
            (m_c + k * (pr_c - pr_map), eta_c)
        } else {
            let h_map = self.line_head_of_pr(nu, pr_map);
            let (b0, g0, dg) = self.invert_beta(nu.re(), h_map.re(), h_s, h_c);
            let beta = if dg.is_finite() && dg.abs() > 1e-300 {
                // In f64 the residual at b0 is the iteration's last: no dual parts to carry.
                let g = if is_real::<S>() { c::<S>(g0) } else { self.line_head(nu, On::Beta(c::<S>(b0))) - h_map };
                c::<S>(b0) - g / dg
            } else {
                c::<S>(b0)
            };
            let (m, _, eta) = self.line_point(nu, On::Beta(beta));
            (m, eta)
        };
        CompressorPoint { mdot_corr: m * self.scale.flow, eta: floor_re(eta * self.scale.eta, ETA_C_MIN) }
    }

    /// Surge and choke ends of the (possibly extrapolated) speed line at `n_corr_rpm`:
    /// `((ṁ_corr_surge, PR_surge), (ṁ_corr_choke, PR_choke))` [kg/s, -], scale applied.
    /// Not counted as extrapolation.
    pub fn line_ends(&self, n_corr_rpm: f64) -> ((f64, f64), (f64, f64)) {
        let nu = n_corr_rpm.max(0.0) / self.n_max_rpm;
        let (ms, ps, _) = self.line_point(nu, On::Surge);
        let (mc, pc, _) = self.line_point(nu, On::Choke);
        let sp = |p: f64| 1.0 + (p - 1.0) * self.scale.pr;
        ((ms * self.scale.flow, sp(ps)), (mc * self.scale.flow, sp(pc)))
    }

    /// Compressor operating point in physical quantities from shaft speed ω [rad/s], inlet
    /// total state p01 \[Pa\], T01 \[K\], outlet pressure p02 \[Pa\], cp [J/(kg K)] and γ [-]:
    /// corrected speed → [`Compressor::compressor_point`] → actual flow
    /// ([`Compressor::actual_mass_flow`]), T02 ([`compressor_outlet_temperature`]) and
    /// power ([`compressor_power`]; for ṁ < 0 the power is ṁ cp (T02 − T01) as well,
    /// which is not physical: no surge model).
    #[allow(clippy::too_many_arguments)]
    pub fn operating_point<S: Scalar>(
        &self,
        omega_rad_s: S,
        p01: S,
        t01: S,
        p02: S,
        cp: S,
        gamma: S,
        counter: &ExtrapCounter,
    ) -> CompressorState<S> {
        let p01 = floor_re(p01, P_FLOOR_PA);
        let t01 = floor_re(t01, T_FLOOR_K);
        let n = self.corrected_speed_rpm(omega_rad_s, t01);
        let pr = p02 / p01;
        let pt = self.compressor_point(n, pr, counter);
        let mdot = self.actual_mass_flow(pt.mdot_corr, p01, t01);
        let t02 = compressor_outlet_temperature(t01, pr, pt.eta, gamma);
        CompressorState { mdot, eta: pt.eta, t02, power: compressor_power(mdot, cp, t01, t02) }
    }
}

/// β coordinates of a speed line: normalised cumulative chord length in
/// (ṁ/(ṁ_max − ṁ_min), h/(h_max − h_min)), 0 at surge, 1 at choke.
fn beta_coordinates(m: &[f64], h: &[f64]) -> Vec<f64> {
    let n = m.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let span = |v: &[f64]| {
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        if hi > lo { hi - lo } else { 1.0 }
    };
    let (sm, sh) = (span(m), span(h));
    let mut s = vec![0.0; n];
    for k in 1..n {
        let dm = (m[k] - m[k - 1]) / sm;
        let dh = (h[k] - h[k - 1]) / sh;
        s[k] = s[k - 1] + (dm * dm + dh * dh).sqrt();
    }
    let total = s[n - 1];
    s.iter().map(|v| v / total).collect()
}

/// Compressor outlet total temperature \[K\] (physics.md §9.2, Heywood 1988 §6.8):
/// `T02 = T01 [1 + (PR^((γ−1)/γ) − 1)/η]` for PR ≥ 1.
/// For PR < 1 (beyond choke the wheel expands the gas) the expansion form
/// `T02 = T01 [1 + η (PR^((γ−1)/γ) − 1)]` is used, so T02 stays in (T01(1 − η), T01]
/// (continuous at PR = 1). T01 \[K\], PR [-], η [-] (floored at [`ETA_C_MIN`]), γ [-].
pub fn compressor_outlet_temperature<S: Scalar>(t01: S, pr: S, eta: S, gamma: S) -> S {
    let eta = floor_re(eta, ETA_C_MIN);
    let gamma = floor_re(gamma, 1.0 + 1e-6);
    let k = (gamma - 1.0) / gamma;
    let pr = floor_re(pr, 1e-9);
    let x = (pr.ln() * k).exp() - 1.0;
    if pr.re() >= 1.0 { t01 * (x / eta + 1.0) } else { t01 * (x * eta + 1.0) }
}

/// Compressor power absorbed from the shaft \[W\]: `P_c = ṁ cp (T02 − T01)`
/// (physics.md §9.2). ṁ [kg/s], cp [J/(kg K)], T01, T02 \[K\].
pub fn compressor_power<S: Scalar>(mdot: S, cp: S, t01: S, t02: S) -> S {
    mdot * cp * (t02 - t01)
}

/// Turbocharger shaft acceleration [rad/s²] (physics.md §9.4, OpenWAM
/// `TEjeTurbogrupo.cpp`): `dω/dt = (η_m P_t − P_c)/(I max(ω, ω_min))`, with the total
/// turbine power P_t \[W\] (sum of the entries), compressor power P_c \[W\], shaft speed ω
/// [rad/s], inertia I [kg m²] (e.g. [`TC_INERTIA_KG_M2`]), mechanical efficiency η_m [-]
/// and a speed floor ω_min [rad/s] > 0 that keeps the torque finite at standstill.
pub fn shaft_acceleration<S: Scalar>(
    power_turbine: S,
    power_compressor: S,
    omega: S,
    inertia: f64,
    eta_mech: f64,
    omega_min: f64,
) -> S {
    (power_turbine * eta_mech - power_compressor) / (floor_re(omega, omega_min.max(1e-9)) * inertia)
}

// ---------------------------------------------------------------------------------------
// Turbine map: JSON image and validation
// ---------------------------------------------------------------------------------------

/// One point of a turbine flow line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineFlowPoint {
    /// Expansion ratio p03/p4 (total inlet to static outlet) [-].
    pub er: f64,
    /// Reduced mass flow ṁ √T03 / p03 [kg/s · K^0.5 / bar], per entry.
    #[serde(rename = "mdot_red_kg_sqrtK_per_s_bar")]
    pub mdot_red_kg_sqrtk_per_s_bar: f64,
}

/// One turbine flow line at constant reduced speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineSpeedLine {
    /// Reduced speed N/√T03 [rpm/K^0.5].
    #[serde(rename = "n_red_rpm_per_sqrtK")]
    pub n_red_rpm_per_sqrtk: f64,
    /// Points by increasing expansion ratio.
    pub points: Vec<TurbineFlowPoint>,
}

/// One point of the turbine efficiency curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineEfficiencyPoint {
    /// Blade speed ratio U/c_s [-].
    pub bsr: f64,
    /// Total-to-static isentropic efficiency [-].
    pub eta: f64,
}

/// Turbine map file (`models/maps/*_turbine.json`), schema version 1. The flow lines are
/// per entry; a twin-entry turbine is `n_entries` identical quasi-steady entries on one
/// shaft, each with its own inlet state and the common outlet pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineMap {
    /// Must be 1.
    pub schema_version: u32,
    /// Short name.
    pub name: String,
    /// Where the numbers come from.
    pub source: String,
    /// Rotor tip (inlet) diameter for the blade speed U = ω D/2 \[m\].
    pub tip_diameter_m: f64,
    /// Number of identical entries (2 for twin entry) [-].
    pub n_entries: u32,
    /// Flow lines per entry, by increasing reduced speed.
    pub speed_lines: Vec<TurbineSpeedLine>,
    /// Efficiency against blade speed ratio, by increasing BSR, starting at (0, 0).
    pub efficiency: Vec<TurbineEfficiencyPoint>,
}

impl TurbineMap {
    /// Parses a turbine map from JSON text and validates it ([`TurbineMap::validate`]).
    pub fn from_json_str(s: &str) -> Result<Self, MapError> {
        let map: Self = parse_json(s, TURB_WHAT)?;
        map.validate()?;
        Ok(map)
    }

    /// Reads, parses and validates a turbine map file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, MapError> {
        Self::from_json_str(&read_file(path.as_ref())?)
    }

    /// Checks the map and reports all problems at once: schema version, positive tip
    /// diameter, ≥ 1 entry, ≥ 2 flow lines with finite positive strictly increasing
    /// reduced speeds; per line finite ER ≥ 1 strictly increasing, finite reduced flow ≥ 0
    /// strictly increasing, zero flow only at ER = 1 (and required there), ≥ 2 points with
    /// ER > 1; efficiency curve with ≥ 3 points, BSR finite strictly increasing from 0,
    /// 0 ≤ η ≤ 1, η(0) = 0 and a positive maximum.
    pub fn validate(&self) -> Result<(), MapError> {
        let mut is = Issues(Vec::new());
        if self.schema_version != 1 {
            is.push("schema_version", format!("{} is not supported (expected 1)", self.schema_version));
        }
        is.positive("tip_diameter_m", self.tip_diameter_m, false);
        if self.n_entries == 0 {
            is.push("n_entries", "0 must be >= 1");
        }
        if self.speed_lines.len() < 2 {
            is.push("speed_lines", format!("{} speed line(s); at least 2 are needed", self.speed_lines.len()));
        }
        let mut prev_speed: Option<f64> = None;
        for (i, line) in self.speed_lines.iter().enumerate() {
            let lp = format!("speed_lines[{i}]");
            let nloc = format!("{lp}.n_red_rpm_per_sqrtK");
            if is.positive(&nloc, line.n_red_rpm_per_sqrtk, false) {
                if let Some(p) = prev_speed
                    && line.n_red_rpm_per_sqrtk <= p
                {
                    is.push(
                        &nloc,
                        format!(
                            "{} is not above the previous line's {} (speed lines must be sorted by strictly increasing speed)",
                            line.n_red_rpm_per_sqrtk, p
                        ),
                    );
                }
                prev_speed = Some(line.n_red_rpm_per_sqrtk);
            }
            let n_gt1 = line.points.iter().filter(|p| p.er > 1.0).count();
            if n_gt1 < 2 {
                is.push(&format!("{lp}.points"), format!("{n_gt1} point(s) with er > 1; at least 2 are needed"));
            }
            let mut prev: Option<TurbineFlowPoint> = None;
            for (j, p) in line.points.iter().enumerate() {
                let pp = format!("{lp}.points[{j}]");
                let floc = format!("{pp}.mdot_red_kg_sqrtK_per_s_bar");
                let ok_er = if !p.er.is_finite() {
                    is.push(&format!("{pp}.er"), format!("{} is not a finite number", p.er));
                    false
                } else if p.er < 1.0 {
                    is.push(&format!("{pp}.er"), format!("{} must be >= 1", p.er));
                    false
                } else {
                    true
                };
                let m = p.mdot_red_kg_sqrtk_per_s_bar;
                let ok_m = is.positive(&floc, m, true);
                if ok_er && ok_m {
                    if p.er == 1.0 && m != 0.0 {
                        is.push(&floc, format!("{m} must be 0 at er = 1 (no pressure drop)"));
                    }
                    if p.er > 1.0 && m == 0.0 {
                        is.push(&floc, "0 must be > 0 for er > 1");
                    }
                }
                if let Some(q) = prev {
                    if ok_er && q.er.is_finite() && p.er <= q.er {
                        is.push(
                            &format!("{pp}.er"),
                            format!(
                                "{} is not above the previous point's {} (expansion ratio must increase along a line)",
                                p.er, q.er
                            ),
                        );
                    }
                    if ok_m && q.mdot_red_kg_sqrtk_per_s_bar.is_finite() && m <= q.mdot_red_kg_sqrtk_per_s_bar {
                        is.push(
                            &floc,
                            format!(
                                "{} is not above the previous point's {} (flow must increase with expansion ratio)",
                                m, q.mdot_red_kg_sqrtk_per_s_bar
                            ),
                        );
                    }
                }
                prev = Some(*p);
            }
        }
        if self.efficiency.len() < 3 {
            is.push("efficiency", format!("{} point(s); at least 3 are needed", self.efficiency.len()));
        }
        let mut prev_bsr: Option<f64> = None;
        let mut eta_max: f64 = 0.0;
        for (j, p) in self.efficiency.iter().enumerate() {
            let pp = format!("efficiency[{j}]");
            if is.positive(&format!("{pp}.bsr"), p.bsr, true) {
                if let Some(b) = prev_bsr
                    && p.bsr <= b
                {
                    is.push(
                        &format!("{pp}.bsr"),
                        format!("{} is not above the previous point's {} (BSR must increase)", p.bsr, b),
                    );
                }
                prev_bsr = Some(p.bsr);
            }
            if is.positive(&format!("{pp}.eta"), p.eta, true) {
                if p.eta > 1.0 {
                    is.push(&format!("{pp}.eta"), format!("{} must be <= 1", p.eta));
                }
                eta_max = eta_max.max(p.eta);
            }
        }
        if let Some(p0) = self.efficiency.first()
            && (p0.bsr != 0.0 || p0.eta != 0.0)
        {
            is.push(
                "efficiency[0]",
                format!("(bsr {}, eta {}) must be (0, 0): no shaft power at standstill", p0.bsr, p0.eta),
            );
        }
        if !self.efficiency.is_empty() && eta_max <= 0.0 {
            is.push("efficiency", "all efficiencies are zero");
        }
        is.finish(TURB_WHAT)
    }
}

// ---------------------------------------------------------------------------------------
// Turbine model
// ---------------------------------------------------------------------------------------

/// Turbine flow function regularised at ER = 1: `F = regRoot(x, δ)`, x = 1 − ER⁻²
/// (Stodola ellipse `sqrt(1 − ER⁻²)` for ER ≫ 1 + δ; slope dF/dER = 2/√δ at ER = 1).
/// For ER < 1 (x < 0) the reverse branch −sqrt(ER⁻² − 1) (Stodola with inlet and outlet
/// swapped, in inlet-reduced form) is damped by `k + (1 − k)/(1 + (x/x₀)²)`,
/// k = [`TURBINE_REVERSE_FACTOR`], x₀ = [`TURBINE_REVERSE_X0`] (C¹ at x = 0).
fn turbine_flow_function<S: Scalar>(er: S) -> S {
    let x = c::<S>(1.0) - (er * er).recip();
    let f = reg_root(x, TURBINE_REG_DELTA);
    if x.re() >= 0.0 {
        f
    } else {
        let r = x / TURBINE_REVERSE_X0;
        f * ((c::<S>(1.0) + r * r).recip() * (1.0 - TURBINE_REVERSE_FACTOR) + TURBINE_REVERSE_FACTOR)
    }
}

/// Prepared turbine flow line: capacity φ = ṁ_red / F(ER) as a PCHIP in ER (> 1).
#[derive(Debug, Clone)]
struct TurbLine {
    /// φ [kg/s · K^0.5 / Pa].
    phi: Pchip,
}

/// Result of one turbine entry evaluation (map scale applied).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurbinePoint<S> {
    /// Mass flow through the entry [kg/s] (negative: reverse flow for p4 > p03).
    pub mdot: S,
    /// Shaft power of the entry \[W\] (before mechanical losses).
    pub power: S,
    /// Total-to-static isentropic efficiency [-].
    pub eta: S,
    /// Outlet total temperature \[K\].
    pub t04: S,
}

/// Prepared turbine model (one entry's map; call [`Turbine::turbine_entry`] once per entry).
#[derive(Debug, Clone)]
pub struct Turbine {
    map: TurbineMap,
    scale: MapScale,
    /// Reduced speeds of the lines [rad/s/K^0.5].
    n_red: Vec<f64>,
    lines: Vec<TurbLine>,
    /// Smallest tabulated ER over the lines (1 if a line starts at 1).
    er_table_min: f64,
    /// Smallest of the lines' largest tabulated ER.
    er_table_max: f64,
    eta_curve: Pchip,
    bsr_table_max: f64,
    tip_diameter: f64,
}

impl Turbine {
    /// Prepares a validated turbine map with calibration multipliers `scale`.
    ///
    /// For every tabulated point with ER > 1 the flow capacity φ = ṁ_red/F(ER) is stored
    /// (F: [`TURBINE_REG_DELTA`]-regularised Stodola function), so that ṁ_red = φ F(ER)
    /// reproduces the table exactly; φ is a PCHIP in ER per line and a PCHIP across lines
    /// in reduced speed. Units: reduced speed → rad/s/K^0.5, reduced flow → per Pa.
    pub fn new(map: TurbineMap, scale: MapScale) -> Result<Self, MapError> {
        map.validate()?;
        let mut is = Issues(Vec::new());
        scale.check(&mut is);
        is.finish(TURB_WHAT)?;
        let mut n_red = Vec::new();
        let mut lines = Vec::new();
        let mut er_table_min = f64::INFINITY;
        let mut er_table_max = f64::INFINITY;
        for line in &map.speed_lines {
            n_red.push(line.n_red_rpm_per_sqrtk * RPM_TO_RAD_S);
            let (er, phi): (Vec<f64>, Vec<f64>) = line
                .points
                .iter()
                .filter(|p| p.er > 1.0)
                .map(|p| {
                    let f = turbine_flow_function(p.er);
                    (p.er, p.mdot_red_kg_sqrtk_per_s_bar * 1e-5 / f)
                })
                .unzip();
            let first = line.points.first().map(|p| p.er).unwrap_or(1.0);
            er_table_min = er_table_min.min(first);
            er_table_max = er_table_max.min(er.last().copied().unwrap_or(1.0));
            lines.push(TurbLine { phi: Pchip::new(er, phi) });
        }
        let eta_curve =
            Pchip::new(map.efficiency.iter().map(|p| p.bsr).collect(), map.efficiency.iter().map(|p| p.eta).collect());
        let bsr_table_max = eta_curve.last_x();
        Ok(Self {
            tip_diameter: map.tip_diameter_m,
            map,
            scale,
            n_red,
            lines,
            er_table_min,
            er_table_max,
            eta_curve,
            bsr_table_max,
        })
    }

    /// Parses, validates and prepares a turbine map from JSON text.
    pub fn from_json_str(s: &str, scale: MapScale) -> Result<Self, MapError> {
        Self::new(TurbineMap::from_json_str(s)?, scale)
    }

    /// Reads, validates and prepares a turbine map file.
    pub fn from_file(path: impl AsRef<Path>, scale: MapScale) -> Result<Self, MapError> {
        Self::new(TurbineMap::from_file(path)?, scale)
    }

    /// The underlying map.
    pub fn map(&self) -> &TurbineMap {
        &self.map
    }

    /// The calibration multipliers.
    pub fn scale(&self) -> MapScale {
        self.scale
    }

    /// Replaces the calibration multipliers; each must be finite and > 0.
    pub fn set_scale(&mut self, scale: MapScale) -> Result<(), MapError> {
        let mut is = Issues(Vec::new());
        scale.check(&mut is);
        is.finish(TURB_WHAT)?;
        self.scale = scale;
        Ok(())
    }

    /// Rotor tip diameter \[m\].
    pub fn tip_diameter(&self) -> f64 {
        self.tip_diameter
    }

    /// Number of entries of the turbine (2: twin entry).
    pub fn n_entries(&self) -> u32 {
        self.map.n_entries
    }

    /// Efficiency from the blade speed ratio table (PCHIP, last value held beyond the table,
    /// counted), × scale.eta, clamped to [0, 1].
    fn eta_from_bsr<S: Scalar>(&self, bsr: S, counter: &ExtrapCounter) -> S {
        if bsr.re() > self.bsr_table_max {
            bump(&counter.turbine_bsr_above_table);
        }
        let e = self.eta_curve.eval_clamped(bsr) * self.scale.eta;
        if e.re() < 0.0 {
            c(0.0)
        } else if e.re() > 1.0 {
            c(1.0)
        } else {
            e
        }
    }

    /// One turbine entry, quasi-steady (physics.md §9.3).
    ///
    /// Inputs: inlet total pressure p03 \[Pa\], inlet total temperature T03 \[K\], outlet static
    /// pressure p4 \[Pa\], shaft speed ω [rad/s], gas cp [J/(kg K)] and γ [-].
    /// * ER = p03/p4; the map is read at ER_map = 1 + (ER − 1)/scale.pr and reduced speed
    ///   N_red = N/√T03 (PCHIP in ER along each line, PCHIP across lines; speeds outside
    ///   the table hold the nearest line, ER outside the tabulated range holds the flow
    ///   capacity φ; all counted).
    /// * ṁ = scale.flow · φ(ER_map, N_red) · regRoot(1 − ER_map⁻², δ) · p03/√T03: equals the
    ///   table at its points, is smooth through ER = 1 (dṁ/dER finite) and gives a smooth,
    ///   damped reverse flow for ER < 1 (counted; |ṁ| < k φ p4/√T03, T03 taken as the
    ///   temperature of the reverse stream too).
    /// * Δh_s = cp T03 (1 − ER^(−(γ−1)/γ)), c_s = √(2 Δh_s), U = ω D_t/2, BSR = U/c_s,
    ///   η = η(BSR) × scale.eta (Watson & Janota 1982; OpenWAM `TTurbinaSimple`).
    /// * P = ṁ Δh_s η, T04 = T03 − P/(ṁ cp) = T03 [1 − η (1 − ER^(−(γ−1)/γ))].
    /// * For ER ≤ 1: η = 0, P = 0, T04 = T03. Negative ω is treated as 0; pressures and
    ///   temperatures are floored at 1 Pa / 1 K, so finite inputs never give NaN.
    #[allow(clippy::too_many_arguments)]
    pub fn turbine_entry<S: Scalar>(
        &self,
        p03: S,
        t03: S,
        p4: S,
        n_tc_rad_s: S,
        cp: S,
        gamma: S,
        counter: &ExtrapCounter,
    ) -> TurbinePoint<S> {
        let p03 = floor_re(p03, P_FLOOR_PA);
        let p4 = floor_re(p4, P_FLOOR_PA);
        let t03 = floor_re(t03, T_FLOOR_K);
        let omega = floor_re(n_tc_rad_s, 0.0);
        let cp = floor_re(cp, 1.0);
        let gamma = floor_re(gamma, 1.0 + 1e-6);
        let er = p03 / p4;
        let er_map = floor_re((er - 1.0) / self.scale.pr + 1.0, 1e-6);
        let sqrt_t = t03.sqrt();

        // Reduced speed, held inside the table.
        let n_red = omega / sqrt_t;
        let n_lo = self.n_red[0];
        let n_hi = self.n_red[self.n_red.len() - 1];
        let nr = if n_red.re() < n_lo {
            bump(&counter.turbine_below_min_speed);
            c(n_lo)
        } else if n_red.re() > n_hi {
            bump(&counter.turbine_above_max_speed);
            c(n_hi)
        } else {
            n_red
        };
        let e = er_map.re();
        if e < 1.0 {
            bump(&counter.turbine_reverse_flow);
        } else if e < self.er_table_min {
            bump(&counter.turbine_er_below_table);
        } else if e > self.er_table_max {
            bump(&counter.turbine_er_above_table);
        }
        let i = locate(&self.n_red, nr.re());
        let phi = pchip_local(&self.n_red, i, |k| self.lines[k].phi.eval_clamped(er_map), nr);
        let mdot = phi * turbine_flow_function(er_map) * self.scale.flow * p03 / sqrt_t;

        if er.re() <= 1.0 {
            return TurbinePoint { mdot, power: c(0.0), eta: c(0.0), t04: t03 };
        }
        let k = (gamma - 1.0) / gamma;
        let x = c::<S>(1.0) - (-(er.ln() * k)).exp();
        let dh_s = cp * t03 * x;
        let c_s = (dh_s * 2.0).sqrt();
        let eta = if c_s.re() <= 1e-12 {
            c(0.0)
        } else {
            let u = omega * (0.5 * self.tip_diameter);
            self.eta_from_bsr(u / c_s, counter)
        };
        TurbinePoint { mdot, power: mdot * dh_s * eta, eta, t04: t03 * (c::<S>(1.0) - eta * x) }
    }

    /// Blade speed ratio `BSR = U/c_s`, U = ω D_t/2, c_s = √(2 cp T03 (1 − ER^(−(γ−1)/γ)))
    /// [-] (physics.md §9.3); ω [rad/s], T03 \[K\], ER = p03/p4 [-], cp [J/(kg K)], γ [-].
    /// Returns +∞ for ER ≤ 1 (no isentropic spouting velocity).
    pub fn blade_speed_ratio(&self, omega: f64, t03: f64, er: f64, cp: f64, gamma: f64) -> f64 {
        let x = 1.0 - er.powf(-(gamma - 1.0) / gamma);
        if x <= 0.0 {
            return f64::INFINITY;
        }
        omega.max(0.0) * 0.5 * self.tip_diameter / (2.0 * cp * t03 * x).sqrt()
    }
}

// ---------------------------------------------------------------------------------------
// Tests (and the generator of the synthetic KKK M4B maps)
// ---------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    const COMP_JSON: &str = include_str!("../models/maps/kkk_m4b_compressor.json");
    const TURB_JSON: &str = include_str!("../models/maps/kkk_m4b_turbine.json");

    /// Generator of the synthetic, plausible KKK M4B 754/345 maps. The formulas and
    /// parameters are documented in `models/maps/README.md`; regenerate the JSON files with
    /// `cargo test --release -- --ignored write_synthetic_maps`.
    pub(super) mod generator {
        use super::super::*;

        // --- compressor -------------------------------------------------------------
        pub const SPEEDS_KRPM: [f64; 9] = [15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0];
        pub const N_DESIGN_RPM: f64 = 44_000.0;
        /// Shut-off head h0 = PR0^(2/7) − 1 of the ellipse at N_DESIGN (∝ N²).
        pub const H0_DESIGN: f64 = 0.245;
        /// Zero-head ("ellipse") flow at N_DESIGN (∝ N) [kg/s].
        pub const MDOT_ELL_DESIGN: f64 = 0.517;
        /// Surge line h_s = A ṁ^b through these two points (ṁ [kg/s], PR).
        pub const SURGE_P1: (f64, f64) = (0.15, 1.3);
        pub const SURGE_P2: (f64, f64) = (0.30, 2.1);
        /// Choke end of every line at x = ṁ/ṁ_ell = X_CHOKE.
        pub const X_CHOKE: f64 = 0.97;
        pub const POINTS_PER_LINE: usize = 10;
        /// Efficiency island.
        pub const ETA_PEAK: f64 = 0.78;
        pub const X_OPT: f64 = 0.68;
        pub const C_X_SURGE_SIDE: f64 = 1.2;
        pub const C_X_CHOKE_SIDE: f64 = 3.0;
        pub const N_OPT_RPM: f64 = 40_000.0;
        pub const C_N_LOW: f64 = 0.25;
        pub const C_N_HIGH: f64 = 0.6;

        fn head(pr: f64) -> f64 {
            pr.powf(K_MAP) - 1.0
        }

        fn round(x: f64, decimals: i32) -> f64 {
            let s = 10f64.powi(decimals);
            (x * s).round() / s
        }

        pub fn surge_law() -> (f64, f64) {
            let (m1, p1) = SURGE_P1;
            let (m2, p2) = SURGE_P2;
            let b = (head(p2) / head(p1)).ln() / (m2 / m1).ln();
            (head(p2) / m2.powf(b), b)
        }

        pub fn compressor_eta(x: f64, n_rpm: f64) -> f64 {
            let dx = x - X_OPT;
            let cx = if dx < 0.0 { C_X_SURGE_SIDE } else { C_X_CHOKE_SIDE };
            let dn = (n_rpm - N_OPT_RPM) / N_DESIGN_RPM;
            let cn = if dn < 0.0 { C_N_LOW } else { C_N_HIGH };
            ETA_PEAK - cx * dx * dx - cn * dn * dn
        }

        pub fn compressor_map() -> CompressorMap {
            let (a, b) = surge_law();
            let speed_lines = SPEEDS_KRPM
                .iter()
                .map(|&nk| {
                    let n = nk * 1000.0;
                    let r = n / N_DESIGN_RPM;
                    let h0 = H0_DESIGN * r * r;
                    let m_ell = MDOT_ELL_DESIGN * r;
                    // surge: h0 sqrt(1 − (m/m_ell)²) = a m^b  (bisection)
                    let (mut lo, mut hi) = (1e-9, m_ell * (1.0 - 1e-12));
                    for _ in 0..200 {
                        let m = 0.5 * (lo + hi);
                        let x = m / m_ell;
                        if h0 * (1.0 - x * x).sqrt() > a * m.powf(b) {
                            lo = m;
                        } else {
                            hi = m;
                        }
                    }
                    let x_s = 0.5 * (lo + hi) / m_ell;
                    let (phi_s, phi_c) = (x_s.acos(), X_CHOKE.acos());
                    let points = (0..POINTS_PER_LINE)
                        .map(|j| {
                            let t = j as f64 / (POINTS_PER_LINE - 1) as f64;
                            let phi = phi_s + (phi_c - phi_s) * t;
                            let (x, y) = (phi.cos(), phi.sin());
                            CompressorMapPoint {
                                mdot_corr_kg_s: round(x * m_ell, 5),
                                pr: round((1.0 + y * h0).powf(1.0 / K_MAP), 4),
                                eta: round(compressor_eta(x, n), 4),
                            }
                        })
                        .collect();
                    CompressorSpeedLine { n_corr_rpm: n, points }
                })
                .collect();
            CompressorMap {
                schema_version: 1,
                name: "KKK M4B 754/345 compressor (synthetic)".into(),
                source: "SYNTHETIC, PLAUSIBLE map: the real KKK M4B 754/345 compressor map is not public. \
                         Generated by the analytic model in models/maps/README.md (one ellipse per speed line in \
                         (corrected flow, isentropic head) with shut-off head proportional to N^2 and zero-head flow \
                         proportional to N, surge line h = A*mdot^b through (0.15 kg/s, 1.3) and (0.30 kg/s, 2.1), \
                         quadratic efficiency island peaking at 0.78 near 40 krpm), sized so that the MWM TbRHS 518S \
                         full-load air flow (0.33-0.40 kg/s) sits at PR 1.7-1.75 near 42-45 krpm with eta 0.74-0.78. \
                         Replace with measured data when available; calibrate with MapScale."
                    .into(),
                t_ref_k: 298.0,
                p_ref_bar: 1.0,
                speed_lines,
            }
        }

        // --- turbine ----------------------------------------------------------------
        pub const TURB_SPEEDS: [f64; 6] = [500.0, 800.0, 1100.0, 1400.0, 1700.0, 2000.0];
        pub const TURB_ER: [f64; 10] = [1.0, 1.05, 1.1, 1.2, 1.35, 1.5, 1.7, 2.0, 2.4, 3.0];
        /// Stodola capacity per entry at zero speed [kg/s K^0.5/bar].
        pub const PHI0: f64 = 4.39;
        /// Centrifugal blockage: capacity × (1 − A_N (N_red/N_REF)²/ER).
        pub const A_N: f64 = 0.06;
        pub const N_REF: f64 = 1500.0;
        pub const TIP_DIAMETER_M: f64 = 0.134;
        /// Efficiency cubic η = b B + c B² + d B³: peak ETA_T_MAX at BSR_OPT, zero at BSR_MAX.
        pub const BSR_OPT: f64 = 0.67;
        pub const BSR_MAX: f64 = 1.2;
        pub const ETA_T_MAX: f64 = 0.715;
        pub const BSR_NODES: [f64; 13] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.67, 0.75, 0.85, 0.95, 1.05, 1.2];

        /// Coefficients (b, c, d) of the OpenWAM-type cubic (physics.md §9.3).
        pub fn turbine_eta_coeffs() -> (f64, f64, f64) {
            // rows: η(Bo) = ηm, η'(Bo) = 0, η(BM) = 0 — Cramer's rule.
            let (bo, bm) = (BSR_OPT, BSR_MAX);
            let m = [[bo, bo * bo, bo * bo * bo], [1.0, 2.0 * bo, 3.0 * bo * bo], [bm, bm * bm, bm * bm * bm]];
            let r = [ETA_T_MAX, 0.0, 0.0];
            let det = |a: [[f64; 3]; 3]| {
                a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                    + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
            };
            let d0 = det(m);
            let col = |k: usize| {
                let mut a = m;
                for (row, rv) in a.iter_mut().zip(r) {
                    row[k] = rv;
                }
                det(a) / d0
            };
            (col(0), col(1), col(2))
        }

        pub fn turbine_map() -> TurbineMap {
            let speed_lines = TURB_SPEEDS
                .iter()
                .map(|&n| TurbineSpeedLine {
                    n_red_rpm_per_sqrtk: n,
                    points: TURB_ER
                        .iter()
                        .map(|&er| {
                            let s = n / N_REF;
                            let m = PHI0 * (1.0 - A_N * s * s / er) * (1.0 - 1.0 / (er * er)).sqrt();
                            TurbineFlowPoint { er, mdot_red_kg_sqrtk_per_s_bar: round(m, 4) }
                        })
                        .collect(),
                })
                .collect();
            let (b, c2, d) = turbine_eta_coeffs();
            let efficiency = BSR_NODES
                .iter()
                .map(|&x| TurbineEfficiencyPoint {
                    bsr: x,
                    eta: round((b * x + c2 * x * x + d * x * x * x).max(0.0), 4),
                })
                .collect();
            TurbineMap {
                schema_version: 1,
                name: "KKK M4B 754/345 twin-entry turbine, per entry (synthetic)".into(),
                source: "SYNTHETIC, PLAUSIBLE map: the real KKK M4B 754/345 turbine map is not public. \
                         Per-entry reduced flow from a Stodola ellipse mdot_red = PHI0 (1 - A_N (N_red/1500)^2/ER) \
                         sqrt(1 - ER^-2) and an OpenWAM-type cubic efficiency against blade speed ratio (peak 0.715 \
                         at BSR 0.67, zero at 1.2); see models/maps/README.md. Sized so that at MWM TbRHS 518S full \
                         load (1500 rpm) the two entries pass about 0.37 kg/s at T03 830 K and ER 1.6 and, with \
                         mechanical efficiency 0.97, drive the compressor design point (44 krpm, PR 1.75). \
                         Replace with measured data when available; calibrate with MapScale."
                    .into(),
                tip_diameter_m: TIP_DIAMETER_M,
                n_entries: 2,
                speed_lines,
                efficiency,
            }
        }

        // --- JSON writers (one point per line) ----------------------------------------
        fn js(s: &str) -> String {
            serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
        }

        pub fn compressor_json(m: &CompressorMap) -> String {
            let mut o = String::new();
            o.push_str("{\n");
            o.push_str(&format!("  \"schema_version\": {},\n", m.schema_version));
            o.push_str(&format!("  \"name\": {},\n", js(&m.name)));
            o.push_str(&format!("  \"source\": {},\n", js(&m.source)));
            o.push_str(&format!("  \"t_ref_K\": {:?},\n", m.t_ref_k));
            o.push_str(&format!("  \"p_ref_bar\": {:?},\n", m.p_ref_bar));
            o.push_str("  \"speed_lines\": [\n");
            for (i, l) in m.speed_lines.iter().enumerate() {
                o.push_str(&format!("    {{\n      \"n_corr_rpm\": {:?},\n      \"points\": [\n", l.n_corr_rpm));
                for (j, p) in l.points.iter().enumerate() {
                    let sep = if j + 1 < l.points.len() { "," } else { "" };
                    o.push_str(&format!(
                        "        {{ \"mdot_corr_kg_s\": {:?}, \"pr\": {:?}, \"eta\": {:?} }}{sep}\n",
                        p.mdot_corr_kg_s, p.pr, p.eta
                    ));
                }
                let sep = if i + 1 < m.speed_lines.len() { "," } else { "" };
                o.push_str(&format!("      ]\n    }}{sep}\n"));
            }
            o.push_str("  ]\n}\n");
            o
        }

        pub fn turbine_json(m: &TurbineMap) -> String {
            let mut o = String::new();
            o.push_str("{\n");
            o.push_str(&format!("  \"schema_version\": {},\n", m.schema_version));
            o.push_str(&format!("  \"name\": {},\n", js(&m.name)));
            o.push_str(&format!("  \"source\": {},\n", js(&m.source)));
            o.push_str(&format!("  \"tip_diameter_m\": {:?},\n", m.tip_diameter_m));
            o.push_str(&format!("  \"n_entries\": {},\n", m.n_entries));
            o.push_str("  \"speed_lines\": [\n");
            for (i, l) in m.speed_lines.iter().enumerate() {
                o.push_str(&format!(
                    "    {{\n      \"n_red_rpm_per_sqrtK\": {:?},\n      \"points\": [\n",
                    l.n_red_rpm_per_sqrtk
                ));
                for (j, p) in l.points.iter().enumerate() {
                    let sep = if j + 1 < l.points.len() { "," } else { "" };
                    o.push_str(&format!(
                        "        {{ \"er\": {:?}, \"mdot_red_kg_sqrtK_per_s_bar\": {:?} }}{sep}\n",
                        p.er, p.mdot_red_kg_sqrtk_per_s_bar
                    ));
                }
                let sep = if i + 1 < m.speed_lines.len() { "," } else { "" };
                o.push_str(&format!("      ]\n    }}{sep}\n"));
            }
            o.push_str("  ],\n  \"efficiency\": [\n");
            for (j, p) in m.efficiency.iter().enumerate() {
                let sep = if j + 1 < m.efficiency.len() { "," } else { "" };
                o.push_str(&format!("    {{ \"bsr\": {:?}, \"eta\": {:?} }}{sep}\n", p.bsr, p.eta));
            }
            o.push_str("  ]\n}\n");
            o
        }
    }

    // ----------------------------------------------------------------------------------
    // helpers
    // ----------------------------------------------------------------------------------

    fn comp() -> Compressor {
        Compressor::from_json_str(COMP_JSON, MapScale::default()).expect("compressor map")
    }

    fn turb() -> Turbine {
        Turbine::from_json_str(TURB_JSON, MapScale::default()).expect("turbine map")
    }

    fn comp_map() -> CompressorMap {
        CompressorMap::from_json_str(COMP_JSON).expect("compressor map")
    }

    fn turb_map() -> TurbineMap {
        TurbineMap::from_json_str(TURB_JSON).expect("turbine map")
    }

    const CP_EXH: f64 = 1150.0;
    const GAMMA_EXH: f64 = 1.333;

    fn rpm(x: f64) -> f64 {
        x * RPM_TO_RAD_S
    }

    fn issues_of(r: Result<(), MapError>) -> Vec<String> {
        match r {
            Err(e) => {
                println!("{e}");
                e.issues().to_vec()
            }
            Ok(()) => Vec::new(),
        }
    }

    fn any_contains(v: &[String], parts: &[&str]) -> bool {
        v.iter().any(|s| parts.iter().all(|p| s.contains(p)))
    }

    // ----------------------------------------------------------------------------------
    // generator / files
    // ----------------------------------------------------------------------------------

    #[test]
    #[ignore = "writes models/maps/*.json; run explicitly to regenerate the synthetic maps"]
    fn write_synthetic_maps() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/maps");
        std::fs::create_dir_all(&dir).expect("mkdir");
        let cm = generator::compressor_map();
        cm.validate().expect("generated compressor map validates");
        let tm = generator::turbine_map();
        tm.validate().expect("generated turbine map validates");
        std::fs::write(dir.join("kkk_m4b_compressor.json"), generator::compressor_json(&cm)).expect("write");
        std::fs::write(dir.join("kkk_m4b_turbine.json"), generator::turbine_json(&tm)).expect("write");
    }

    #[test]
    fn shipped_maps_equal_the_generator_output() {
        assert_eq!(comp_map(), generator::compressor_map());
        assert_eq!(turb_map(), generator::turbine_map());
        assert_eq!(COMP_JSON, generator::compressor_json(&comp_map()));
        assert_eq!(TURB_JSON, generator::turbine_json(&turb_map()));
    }

    #[test]
    fn map_files_load_and_validate() {
        let cm = comp_map();
        assert_eq!(cm.speed_lines.len(), 9);
        assert!(cm.source.contains("SYNTHETIC"));
        let tm = turb_map();
        assert_eq!(tm.n_entries, 2);
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/maps");
        assert!(Compressor::from_file(dir.join("kkk_m4b_compressor.json"), MapScale::default()).is_ok());
        assert!(Turbine::from_file(dir.join("kkk_m4b_turbine.json"), MapScale::default()).is_ok());
        let missing = CompressorMap::from_file(dir.join("does_not_exist.json"));
        assert!(matches!(missing, Err(MapError::Io { .. })));
        // generator sanity: surge law anchors, efficiency cubic peak
        let (a, b) = generator::surge_law();
        assert!((a * 0.15f64.powf(b) - (1.3f64.powf(K_MAP) - 1.0)).abs() < 1e-12);
        let (b1, c2, d) = generator::turbine_eta_coeffs();
        let e = |x: f64| b1 * x + c2 * x * x + d * x * x * x;
        assert!((e(0.67) - 0.715).abs() < 1e-12 && e(1.2).abs() < 1e-12);
        for k in 1..120 {
            let x = k as f64 * 0.01;
            assert!(e(x) > 0.0 && e(x) <= 0.715 + 1e-12, "cubic at {x}: {}", e(x));
        }
    }

    // ----------------------------------------------------------------------------------
    // validation
    // ----------------------------------------------------------------------------------

    #[test]
    fn non_monotone_compressor_line_is_rejected_naming_the_field() {
        let mut m = comp_map();
        let prev = m.speed_lines[3].points[1].pr;
        m.speed_lines[3].points[2].pr = prev + 0.01;
        let v = issues_of(m.validate());
        assert!(
            any_contains(&v, &["speed_lines[3].points[2].pr", "is not below the previous point's", "PR must decrease"]),
            "{v:?}"
        );
        let mut m = comp_map();
        m.speed_lines[1].points[4].mdot_corr_kg_s = m.speed_lines[1].points[3].mdot_corr_kg_s;
        let v = issues_of(m.validate());
        assert!(any_contains(&v, &["speed_lines[1].points[4].mdot_corr_kg_s", "not above"]), "{v:?}");
    }

    #[test]
    fn nan_and_negative_values_are_rejected_naming_the_field() {
        let mut m = comp_map();
        m.speed_lines[0].points[1].eta = f64::NAN;
        m.speed_lines[2].points[0].mdot_corr_kg_s = -0.1;
        m.t_ref_k = f64::INFINITY;
        let v = issues_of(m.validate());
        assert!(any_contains(&v, &["speed_lines[0].points[1].eta", "not a finite number"]), "{v:?}");
        assert!(any_contains(&v, &["speed_lines[2].points[0].mdot_corr_kg_s", "must be > 0"]), "{v:?}");
        assert!(any_contains(&v, &["t_ref_K"]), "{v:?}");
        let mut t = turb_map();
        t.speed_lines[1].points[3].mdot_red_kg_sqrtk_per_s_bar = f64::NAN;
        t.efficiency[4].eta = 1.5;
        let v = issues_of(t.validate());
        assert!(any_contains(&v, &["speed_lines[1].points[3].mdot_red_kg_sqrtK_per_s_bar", "finite"]), "{v:?}");
        assert!(any_contains(&v, &["efficiency[4].eta", "<= 1"]), "{v:?}");
    }

    #[test]
    fn unsorted_speeds_are_rejected_and_all_issues_are_reported() {
        let mut m = comp_map();
        m.speed_lines.swap(2, 3);
        m.speed_lines[5].points.truncate(2);
        m.schema_version = 2;
        let v = issues_of(m.validate());
        assert!(any_contains(&v, &["speed_lines[3].n_corr_rpm", "not above the previous line's", "sorted"]), "{v:?}");
        assert!(any_contains(&v, &["speed_lines[5].points", "at least 3"]), "{v:?}");
        assert!(any_contains(&v, &["schema_version"]), "{v:?}");
        assert!(v.len() >= 3);
        let mut t = turb_map();
        t.speed_lines.swap(0, 1);
        t.speed_lines[2].points[4].er = 1.01;
        t.efficiency[0].eta = 0.1;
        let v = issues_of(t.validate());
        assert!(any_contains(&v, &["speed_lines[1].n_red_rpm_per_sqrtK", "sorted"]), "{v:?}");
        assert!(any_contains(&v, &["speed_lines[2].points[4].er", "not above"]), "{v:?}");
        assert!(any_contains(&v, &["efficiency[0]", "(0, 0)"]), "{v:?}");
    }

    #[test]
    fn json_errors_name_the_path_and_unknown_fields_are_rejected() {
        let bad = COMP_JSON.replacen("\"pr\": ", "\"pr\": \"x\", \"dummy\": ", 1);
        match CompressorMap::from_json_str(&bad) {
            Err(MapError::Parse { path, message, .. }) => {
                assert_eq!(path, "speed_lines[0].points[0].pr", "{message}");
            }
            other => panic!("expected parse error, got {other:?}"),
        }
        let unknown = COMP_JSON.replacen("\"p_ref_bar\"", "\"p_ref_kPa\": 100, \"p_ref_bar\"", 1);
        match CompressorMap::from_json_str(&unknown) {
            Err(e @ MapError::Parse { .. }) => assert!(e.to_string().contains("p_ref_kPa"), "{e}"),
            other => panic!("expected parse error, got {other:?}"),
        }
        let unknown = TURB_JSON.replacen("\"er\": 1.0,", "\"er\": 1.0, \"T\": 3,", 1);
        assert!(matches!(TurbineMap::from_json_str(&unknown), Err(MapError::Parse { .. })));
        let r = Compressor::new(comp_map(), MapScale { flow: 0.0, eta: f64::NAN, pr: 1.0 });
        let v = match r {
            Err(e) => e.issues().to_vec(),
            Ok(_) => Vec::new(),
        };
        assert!(any_contains(&v, &["scale.flow"]) && any_contains(&v, &["scale.eta"]), "{v:?}");
    }

    // ----------------------------------------------------------------------------------
    // compressor evaluation
    // ----------------------------------------------------------------------------------

    #[test]
    fn head_grid_reproduces_line_heads_and_the_inversion_converges_from_its_start() {
        // The start of the inversion reads the tabulated grid: it must be the line head there,
        // bit for bit, at every speed (below, inside and above the map's speed range).
        let cmp = comp();
        for nu in [0.1, cmp.nu[0], 0.33, 0.5, 0.77, 1.0, 1.1] {
            let i = locate(&cmp.nu, nu);
            for m in [0, 1, 17, 32, 63, HEAD_GRID] {
                let b = m as f64 / HEAD_GRID as f64;
                assert_eq!(cmp.line_head_on_grid(nu, i, m), cmp.line_head(nu, On::Beta(b)), "nu {nu} m {m}");
            }
            // Inside the line: the root found reproduces the target head to round-off after
            // the closing Newton step, and the iteration's last residual is already small.
            let (hs, hc) = (cmp.line_head(nu, On::Surge), cmp.line_head(nu, On::Choke));
            for q in [0.03, 0.3, 0.5, 0.8, 0.97] {
                let target = hs + q * (hc - hs);
                let (b, g, dg) = cmp.invert_beta(nu, target, hs, hc);
                let beta = b - g / dg;
                let h = cmp.line_head(nu, On::Beta(beta));
                assert!((h - target).abs() < 1e-13 * (1.0 + target.abs()), "nu {nu} q {q}: {h} vs {target}");
                assert!(g.abs() < 1e-6 * (hs - hc).abs(), "nu {nu} q {q}: last residual {g}");
            }
        }
    }

    #[test]
    fn line_ends_and_shared_lookups_are_exact() {
        // On::Surge / On::Choke read the end nodes; they must equal the PCHIPs at β = 0, 1
        // bit for bit, and the shared-basis evaluation must equal the separate ones.
        let cmp = comp();
        for nu in [0.1, cmp.nu[0], 0.5, 0.77, 1.0, 1.1] {
            for (end, b) in [(On::Surge, 0.0), (On::Choke, 1.0)] {
                assert_eq!(cmp.line_point(nu, end), cmp.line_point(nu, On::Beta(b)), "nu {nu} beta {b}");
                assert_eq!(cmp.line_head(nu, end), cmp.line_head(nu, On::Beta(b)), "nu {nu} beta {b}");
            }
            for b in [0.0, 0.13, 0.5, 0.91, 1.0] {
                for l in &cmp.lines {
                    let all = l.eval_all(On::Beta(b));
                    assert_eq!(all, [l.q_flow.eval(b), l.q_head.eval(b), l.eta.eval(b)]);
                }
            }
        }
    }

    #[test]
    fn compressor_reproduces_tabulated_points() {
        let c = comp();
        let cnt = ExtrapCounter::new();
        let mut worst: f64 = 0.0;
        for line in &c.map().speed_lines {
            for p in &line.points {
                let r = c.compressor_point(line.n_corr_rpm, p.pr, &cnt);
                let em = (r.mdot_corr - p.mdot_corr_kg_s).abs() / p.mdot_corr_kg_s;
                let ee = (r.eta - p.eta).abs();
                worst = worst.max(em).max(ee);
                assert!(em < 1e-10 && ee < 1e-10, "N {} {p:?}: got {r:?}", line.n_corr_rpm);
            }
        }
        assert_eq!(cnt.total(), 0, "{cnt}");
        println!("max deviation at tabulated points: {worst:e}");
    }

    #[test]
    fn compressor_design_point() {
        let c = comp();
        let cnt = ExtrapCounter::new();
        let r = c.compressor_point(44_000.0, 1.75, &cnt);
        let ((ms, ps), (mc, pc)) = c.line_ends(44_000.0);
        println!(
            "compressor 44 krpm, PR 1.75: mdot_corr = {:.4} kg/s, eta = {:.4}; line surge ({ms:.4}, {ps:.4}) choke ({mc:.4}, {pc:.4})",
            r.mdot_corr, r.eta
        );
        assert!((0.33..=0.40).contains(&r.mdot_corr), "{r:?}");
        assert!((0.74..=0.78).contains(&r.eta), "{r:?}");
        let r = c.compressor_point(42_000.0, 1.7, &cnt);
        println!("compressor 42 krpm, PR 1.70: mdot_corr = {:.4} kg/s, eta = {:.4}", r.mdot_corr, r.eta);
        assert!((0.33..=0.40).contains(&r.mdot_corr), "{r:?}");
        assert_eq!(cnt.total(), 0);
        // peak efficiency of the map ~0.78
        let peak = c.map().speed_lines.iter().flat_map(|l| l.points.iter().map(|p| p.eta)).fold(0.0, f64::max);
        assert!((0.77..=0.785).contains(&peak), "{peak}");
        // surge line passes roughly through (0.15, 1.3) and (0.30, 2.1)
        let m = c.map();
        let surge: Vec<(f64, f64)> =
            m.speed_lines.iter().map(|l| (l.points[0].mdot_corr_kg_s, l.points[0].pr)).collect();
        for (mt, pt) in [(0.15, 1.3), (0.30, 2.1)] {
            let k = surge.partition_point(|(mm, _)| *mm < mt).clamp(1, surge.len() - 1);
            let (m0, p0) = surge[k - 1];
            let (m1, p1) = surge[k];
            let p = p0 + (p1 - p0) * (mt - m0) / (m1 - m0);
            assert!((p - pt).abs() < 0.03, "surge PR at {mt}: {p}");
        }
    }

    #[test]
    fn compressor_similarity_below_lowest_line_and_openwam_above_highest() {
        let c = comp();
        let cnt = ExtrapCounter::new();
        let l0 = &c.map().speed_lines[0];
        let r = 0.5;
        for p in &l0.points {
            let h = p.pr.powf(K_MAP) - 1.0;
            let pr = (1.0 + h * r * r).powf(1.0 / K_MAP);
            let q = c.compressor_point(l0.n_corr_rpm * r, pr, &cnt);
            assert!((q.mdot_corr - p.mdot_corr_kg_s * r).abs() < 1e-10, "{q:?} {p:?}");
            // η blended towards the zero-speed mean with w = smoothstep(0.5) = 0.5
            assert!((q.eta - (0.5 * p.eta + 0.5 * c.eta_zero_speed)).abs() < 1e-10);
        }
        let top = c.map().speed_lines.last().expect("lines").clone();
        let s: f64 = 1.1;
        for p in &top.points {
            let pr = 1.0 + (p.pr - 1.0) * s.powf(1.2);
            let q = c.compressor_point(top.n_corr_rpm * s, pr, &cnt);
            assert!((q.mdot_corr - p.mdot_corr_kg_s * s.powf(1.2)).abs() < 1e-10, "{q:?}");
            assert!((q.eta - p.eta * (-0.1f64).exp()).abs() < 1e-10);
        }
        assert_eq!(cnt.below_min_speed.get(), l0.points.len() as u64);
        assert_eq!(cnt.above_max_speed.get(), top.points.len() as u64);
        assert_eq!(cnt.left_of_surge.get() + cnt.right_of_choke.get(), 0);
        // N = 0: passage only, PR = 1 gives zero flow; flow >= 0 for PR <= 1
        let z = c.compressor_point(0.0, 1.0, &cnt);
        assert_eq!(z.mdot_corr, 0.0);
        let z = c.compressor_point(-5000.0, 0.9, &cnt);
        assert!((z.mdot_corr - K_PASSAGE * 0.1).abs() < 1e-12, "{z:?}");
        let z = c.compressor_point(0.0, 1.1, &cnt);
        assert!((z.mdot_corr + K_PASSAGE * 0.1).abs() < 1e-12, "{z:?}");
        for k in 0..=100 {
            let n = 15_000.0 * k as f64 / 100.0;
            let ((ms, ps), (mc, pc)) = c.line_ends(n);
            assert!(ms >= 0.0 && mc >= ms && ps >= pc && pc >= 1.0);
            let q = c.compressor_point(n, 0.5 * (ps + pc), &cnt);
            assert!(q.mdot_corr >= 0.0);
        }
    }

    #[test]
    fn compressor_surge_and_choke_extrapolation() {
        let c = comp();
        let cnt = ExtrapCounter::new();
        let n = 44_000.0;
        let ((ms, ps), (mc, pc)) = c.line_ends(n);
        // left of surge: monotone decrease to zero at a shut-off PR slightly above surge
        let dp_so = SURGE_SHUTOFF_FRAC * (ps - 1.0) + DPR_MIN;
        let at = |pr: f64| c.compressor_point(n, pr, &cnt).mdot_corr;
        assert!((at(ps) - ms).abs() < 1e-9);
        assert!(at(ps + 0.5 * dp_so) > 0.0 && at(ps + 0.5 * dp_so) < ms);
        assert!(at(ps + dp_so) <= 0.0);
        assert!(at(ps + 0.3) < -0.5, "back-flow {}", at(ps + 0.3));
        // right of choke: flow rises beyond choke flow as PR falls
        assert!((at(pc) - mc).abs() < 1e-9);
        assert!(at(pc - 0.05) > mc && at(pc - 0.1) > at(pc - 0.05));
        assert!(at(0.8).is_finite() && at(-1.0).is_finite() && at(1e6).is_finite());
        assert!(cnt.left_of_surge.get() >= 4 && cnt.right_of_choke.get() >= 4);
        let (mut lo, mut hi) = (ps, ps + dp_so);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if at(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        println!(
            "44 krpm: surge ({ms:.4} kg/s, PR {ps:.4}), shut-off PR {lo:.4}, choke ({mc:.4}, {pc:.4}), mdot(PR=1) = {:.4}",
            at(1.0)
        );
    }

    #[test]
    fn compressor_is_continuous_on_fine_grids() {
        let c = comp();
        let cnt = ExtrapCounter::new();
        // along PR at fixed speeds (including below/above the map and at line speeds)
        let speeds = [
            0.0, 2_000.0, 7_500.0, 14_999.0, 15_000.0, 17_500.0, 20_000.0, 27_300.0, 35_000.0, 43_700.0, 50_000.0,
            54_999.0, 55_000.0, 55_001.0, 62_000.0, 75_000.0,
        ];
        let (mut max_dm, mut max_de): (f64, f64) = (0.0, 0.0);
        for &n in &speeds {
            let mut prev = c.compressor_point(n, 0.8, &cnt);
            let steps = 28_000;
            for k in 1..=steps {
                let pr = 0.8 + 2.8 * k as f64 / steps as f64;
                let q = c.compressor_point(n, pr, &cnt);
                max_dm = max_dm.max((q.mdot_corr - prev.mdot_corr).abs());
                max_de = max_de.max((q.eta - prev.eta).abs());
                prev = q;
            }
        }
        println!("PR sweep (step 1e-4): max |dmdot| = {max_dm:.3e} kg/s, max |deta| = {max_de:.3e}");
        assert!(max_dm < 3e-3 && max_de < 5e-3);
        // very low speed: the similarity-scaled line is short (ΔPR ∝ N²) and steep
        // (dṁ/dPR ∝ 1/N) but continuous: finer steps give proportionally smaller changes
        for n in [100.0, 500.0] {
            let mut prev = c.compressor_point(n, 0.9999, &cnt);
            let (mut dm, mut de): (f64, f64) = (0.0, 0.0);
            for k in 1..=40_000 {
                let q = c.compressor_point(n, 0.9999 + 4e-4 * k as f64 / 40_000.0, &cnt);
                dm = dm.max((q.mdot_corr - prev.mdot_corr).abs());
                de = de.max((q.eta - prev.eta).abs());
                prev = q;
            }
            println!("N {n} rpm, PR step 1e-8: max |dmdot| = {dm:.3e}, max |deta| = {de:.3e}");
            assert!(dm < 1e-5 && de < 1e-5);
        }
        // along N at fixed PR
        let (mut max_dm, mut max_de): (f64, f64) = (0.0, 0.0);
        for &pr in &[0.9, 1.0, 1.02, 1.05, 1.1, 1.3, 1.5, 1.75, 2.0, 2.3, 2.8, 3.2] {
            let mut prev = c.compressor_point(0.0, pr, &cnt);
            for k in 1..=70_000 {
                let q = c.compressor_point(k as f64, pr, &cnt);
                max_dm = max_dm.max((q.mdot_corr - prev.mdot_corr).abs());
                max_de = max_de.max((q.eta - prev.eta).abs());
                prev = q;
            }
        }
        println!("N sweep (step 1 rpm): max |dmdot| = {max_dm:.3e} kg/s, max |deta| = {max_de:.3e}");
        assert!(max_dm < 3e-3 && max_de < 5e-3);
        // no jump at the boundaries themselves
        let eps = 1e-9;
        for line in &c.map().speed_lines {
            let n = line.n_corr_rpm;
            for pr in [1.05, 1.3, 1.6, 2.0, 2.5] {
                let a = c.compressor_point(n - eps * n, pr, &cnt);
                let b = c.compressor_point(n + eps * n, pr, &cnt);
                assert!((a.mdot_corr - b.mdot_corr).abs() < 1e-6 && (a.eta - b.eta).abs() < 1e-6);
            }
        }
        for n in [5_000.0, 15_000.0, 31_000.0, 44_000.0, 55_000.0, 60_000.0] {
            let ((_, ps), (_, pc)) = c.line_ends(n);
            for pr in [ps, pc] {
                let a = c.compressor_point(n, pr * (1.0 - eps), &cnt);
                let b = c.compressor_point(n, pr * (1.0 + eps), &cnt);
                assert!(
                    (a.mdot_corr - b.mdot_corr).abs() < 1e-6 && (a.eta - b.eta).abs() < 1e-6,
                    "N {n} PR {pr}: {a:?} {b:?}"
                );
            }
        }
    }

    fn check_deriv(name: &str, ad: f64, fd: f64, abs_floor: f64) {
        let err = (ad - fd).abs();
        assert!(err <= 1e-6 * ad.abs().max(fd.abs()) + abs_floor, "{name}: dual {ad:e} vs finite difference {fd:e}");
    }

    #[test]
    fn compressor_dual_derivatives_match_finite_differences() {
        let c = comp();
        let cnt = ExtrapCounter::new();
        let mut n_checked = 0;
        for n in [9_000.0, 17_300.0, 27_300.0, 43_700.0, 52_100.0, 61_000.0] {
            let ((_, ps), (_, pc)) = c.line_ends(n);
            for pr in [ps + 0.3 * (pc - ps), ps + 0.71 * (pc - ps), ps + 0.013, ps + 0.4, pc - 0.021, 0.93] {
                let f = |nn: f64, pp: f64| c.compressor_point(nn, pp, &cnt);
                let dn = c.compressor_point(Dual64::new(n, 1.0), Dual64::from(pr), &cnt);
                let dp = c.compressor_point(Dual64::from(n), Dual64::new(pr, 1.0), &cnt);
                let hn = 1e-2;
                let hp = 1e-6;
                let fdn_m = (f(n + hn, pr).mdot_corr - f(n - hn, pr).mdot_corr) / (2.0 * hn);
                let fdn_e = (f(n + hn, pr).eta - f(n - hn, pr).eta) / (2.0 * hn);
                let fdp_m = (f(n, pr + hp).mdot_corr - f(n, pr - hp).mdot_corr) / (2.0 * hp);
                let fdp_e = (f(n, pr + hp).eta - f(n, pr - hp).eta) / (2.0 * hp);
                let tag = format!("N {n} PR {pr:.4}");
                check_deriv(&format!("{tag} dm/dN"), dn.mdot_corr.eps, fdn_m, 1e-13);
                check_deriv(&format!("{tag} deta/dN"), dn.eta.eps, fdn_e, 1e-13);
                check_deriv(&format!("{tag} dm/dPR"), dp.mdot_corr.eps, fdp_m, 1e-9);
                check_deriv(&format!("{tag} deta/dPR"), dp.eta.eps, fdp_e, 1e-9);
                assert!((dn.mdot_corr.re - f(n, pr).mdot_corr).abs() < 1e-12);
                n_checked += 1;
            }
        }
        assert_eq!(n_checked, 36);
        // the derivative stays finite at the line ends and at N = 0
        for (n, pr) in [(0.0, 1.0), (44_000.0, c.line_ends(44_000.0).0.1), (44_000.0, c.line_ends(44_000.0).1.1)] {
            let d = c.compressor_point(Dual64::new(n, 1.0), Dual64::new(pr, 1.0), &cnt);
            assert!(d.mdot_corr.eps.is_finite() && d.eta.eps.is_finite());
        }
    }

    #[test]
    fn extrapolation_counters_count() {
        let c = comp();
        let t = turb();
        let cnt = ExtrapCounter::new();
        let _ = c.compressor_point(10_000.0, 1.02, &cnt);
        assert_eq!(cnt.below_min_speed.get(), 1);
        let _ = c.compressor_point(60_000.0, 2.0, &cnt);
        assert_eq!(cnt.above_max_speed.get(), 1);
        let _ = c.compressor_point(40_000.0, 2.5, &cnt);
        assert_eq!(cnt.left_of_surge.get(), 1);
        let _ = c.compressor_point(40_000.0, 1.05, &cnt);
        assert_eq!(cnt.right_of_choke.get(), 1);
        let before = cnt.total();
        let _ = c.compressor_point(40_000.0, 1.6, &cnt);
        assert_eq!(cnt.total(), before);
        // usable through & from an Fn closure
        let f = |pr: f64| c.compressor_point(40_000.0, pr, &cnt).mdot_corr;
        let _ = f(3.0) + f(3.1);
        assert_eq!(cnt.left_of_surge.get(), 3);
        let tp = |p03: f64, t03: f64, n: f64| t.turbine_entry(p03, t03, 1e5, rpm(n), CP_EXH, GAMMA_EXH, &cnt);
        let _ = tp(1.6e5, 830.0, 5_000.0);
        assert_eq!(cnt.turbine_below_min_speed.get(), 1);
        let _ = tp(1.6e5, 830.0, 80_000.0);
        assert_eq!(cnt.turbine_above_max_speed.get(), 1);
        let _ = tp(3.5e5, 830.0, 44_000.0);
        assert_eq!(cnt.turbine_er_above_table.get(), 1);
        let _ = tp(0.9e5, 830.0, 44_000.0);
        assert_eq!(cnt.turbine_reverse_flow.get(), 1);
        let _ = tp(1.02e5, 830.0, 44_000.0);
        assert_eq!(cnt.turbine_bsr_above_table.get(), 2);
        assert_eq!(cnt.turbine_er_below_table.get(), 0);
        println!("{cnt}");
        cnt.reset();
        assert_eq!(cnt.total(), 0);
    }

    #[test]
    fn map_scale_is_applied_consistently() {
        let s = MapScale { flow: 1.1, eta: 0.95, pr: 1.05 };
        let c0 = comp();
        let c1 = Compressor::from_json_str(COMP_JSON, s).expect("map");
        let mut c2 = comp();
        assert!(c2.set_scale(MapScale { flow: -1.0, ..s }).is_err());
        assert!(c2.set_scale(s).is_ok() && c2.scale() == c1.scale());
        let cnt = ExtrapCounter::new();
        for (n, pr) in [(30_000.0, 1.35), (44_000.0, 1.75), (44_000.0, 2.5), (10_000.0, 1.01)] {
            let a = c0.compressor_point(n, pr, &cnt);
            let b = c1.compressor_point(n, 1.0 + s.pr * (pr - 1.0), &cnt);
            assert!((b.mdot_corr - s.flow * a.mdot_corr).abs() < 1e-12);
            assert!((b.eta - (s.eta * a.eta).max(ETA_C_MIN)).abs() < 1e-12);
        }
        let t0 = turb();
        let t1 = Turbine::from_json_str(TURB_JSON, s).expect("map");
        let a = t0.turbine_entry(1.6e5, 830.0, 1e5, rpm(44_000.0), CP_EXH, GAMMA_EXH, &cnt);
        let er1 = 1.0 + s.pr * 0.6;
        let b = t1.turbine_entry(er1 * 1e5, 830.0, 1e5, rpm(44_000.0), CP_EXH, GAMMA_EXH, &cnt);
        assert!((b.mdot / er1 * 1.6 - s.flow * a.mdot).abs() < 1e-12);
    }

    #[test]
    fn compressor_never_returns_nan() {
        let c = comp();
        let cnt = ExtrapCounter::new();
        let ns = [-1e5, -1.0, 0.0, 1e-6, 1.0, 1e3, 14_999.9, 15_000.0, 3e4, 55_000.0, 1e5, 1e6];
        let prs = [-5.0, -1.0, 0.0, 1e-9, 0.5, 0.99, 1.0, 1.0001, 1.2, 2.0, 3.0, 10.0, 1e3];
        for &n in &ns {
            for &pr in &prs {
                let q = c.compressor_point(Dual64::new(n, 1.0), Dual64::new(pr, 1.0), &cnt);
                assert!(
                    q.mdot_corr.re.is_finite()
                        && q.mdot_corr.eps.is_finite()
                        && q.eta.re.is_finite()
                        && q.eta.eps.is_finite(),
                    "N {n} PR {pr}: {q:?}"
                );
                assert!(q.eta.re >= ETA_C_MIN && q.eta.re <= 1.0);
                let st = c.operating_point(rpm(n), 1e5, 298.0, pr * 1e5, 1005.0, 1.4, &cnt);
                assert!(st.mdot.is_finite() && st.t02.is_finite() && st.t02 > 0.0 && st.power.is_finite());
            }
        }
    }

    #[test]
    fn compressor_thermodynamics_helpers() {
        let t02 = compressor_outlet_temperature(300.0_f64, 2.0, 0.75, 1.4);
        let expect = 300.0 * (1.0 + (2.0f64.powf(0.4 / 1.4) - 1.0) / 0.75);
        assert!((t02 - expect).abs() < 1e-10);
        assert!((compressor_outlet_temperature(300.0_f64, 1.0, 0.7, 1.4) - 300.0).abs() < 1e-12);
        let t_low = compressor_outlet_temperature(300.0_f64, 0.9, 0.7, 1.4);
        assert!(t_low < 300.0 && t_low > 300.0 * 0.3);
        assert!((compressor_power(0.35_f64, 1005.0, 300.0, 380.0) - 0.35 * 1005.0 * 80.0).abs() < 1e-9);
        let c = comp();
        let n = c.corrected_speed_rpm(rpm(44_000.0), 310.0);
        assert!((n - 44_000.0 / (310.0f64 / 298.0).sqrt()).abs() < 1e-9);
        let m = c.actual_mass_flow(0.35, 0.97e5, 310.0);
        assert!((m - 0.35 * 0.97 / (310.0f64 / 298.0).sqrt()).abs() < 1e-12);
        let a = shaft_acceleration(30e3_f64, 25e3, rpm(44_000.0), TC_INERTIA_KG_M2, 0.97, 100.0);
        assert!((a - (0.97 * 30e3 - 25e3) / (TC_INERTIA_KG_M2 * rpm(44_000.0))).abs() < 1e-6);
        assert!(shaft_acceleration(0.0_f64, 10.0, 0.0, TC_INERTIA_KG_M2, 0.97, 100.0).is_finite());
    }

    // ----------------------------------------------------------------------------------
    // turbine
    // ----------------------------------------------------------------------------------

    #[test]
    fn turbine_reproduces_tabulated_points_and_eta_curve() {
        let t = turb();
        let cnt = ExtrapCounter::new();
        let t03: f64 = 900.0;
        for line in &t.map().speed_lines {
            let omega = rpm(line.n_red_rpm_per_sqrtk * t03.sqrt());
            for p in &line.points {
                let r = t.turbine_entry(p.er * 1e5, t03, 1e5, omega, CP_EXH, GAMMA_EXH, &cnt);
                let red = r.mdot * t03.sqrt() / (p.er * 1e5) * 1e5;
                assert!(
                    (red - p.mdot_red_kg_sqrtk_per_s_bar).abs() <= 1e-12 * p.mdot_red_kg_sqrtk_per_s_bar.max(1.0),
                    "{p:?}: {red}"
                );
            }
        }
        for p in &t.map().efficiency {
            let e = t.eta_from_bsr(p.bsr, &cnt);
            assert!((e - p.eta).abs() < 1e-14);
        }
        // low ER points are beyond the BSR table (η = 0 there); no flow extrapolation
        assert_eq!(cnt.total(), cnt.turbine_bsr_above_table.get(), "{cnt}");
    }

    #[test]
    fn turbine_design_point_and_power_balance() {
        let t = turb();
        let c = comp();
        let cnt = ExtrapCounter::new();
        let om = rpm(44_000.0);
        let r = t.turbine_entry(1.6e5, 830.0, 1e5, om, CP_EXH, GAMMA_EXH, &cnt);
        let bsr = t.blade_speed_ratio(om, 830.0, 1.6, CP_EXH, GAMMA_EXH);
        println!(
            "turbine entry p03 1.6 bar, T03 830 K, ER 1.6, 44 krpm: mdot = {:.4} kg/s, eta = {:.4}, BSR = {bsr:.3}, power = {:.2} kW, T04 = {:.1} K",
            r.mdot,
            r.eta,
            r.power / 1e3,
            r.t04
        );
        assert!((0.17..=0.19).contains(&r.mdot), "{r:?}");
        assert!((0.67..=0.73).contains(&r.eta), "{r:?}");
        assert!((r.t04 - (830.0 - r.power / (r.mdot * CP_EXH))).abs() < 1e-9);
        let cs = c.operating_point(om, 1e5, 298.0, 1.75e5, 1005.0, 1.4, &cnt);
        let pt = 2.0 * r.power * 0.97;
        println!(
            "power balance: 2 entries x eta_m 0.97 = {:.2} kW vs compressor (1 bar, 298 K, PR 1.75) {:.2} kW (mdot {:.4} kg/s, T02 {:.1} K)",
            pt / 1e3,
            cs.power / 1e3,
            cs.mdot,
            cs.t02
        );
        assert!(pt > cs.power, "turbine must drive the compressor design point");
        assert!(pt < 1.4 * cs.power, "but not by a wide margin");
        for er in [1.5, 1.8] {
            let r = t.turbine_entry(er * 1e5, 830.0, 1e5, om, CP_EXH, GAMMA_EXH, &cnt);
            println!("  ER {er}: per entry mdot = {:.4} kg/s, eta = {:.4}", r.mdot, r.eta);
        }
        assert_eq!(cnt.total(), 0);
    }

    #[test]
    fn turbine_is_smooth_through_er_one_and_reverse_flow_is_bounded() {
        let t = turb();
        let cnt = ExtrapCounter::new();
        let om = rpm(40_000.0);
        let f = |p03: f64| t.turbine_entry(p03, 800.0, 1e5, om, CP_EXH, GAMMA_EXH, &cnt);
        let z = f(1e5);
        assert!(z.mdot.abs() < 1e-15 && z.power == 0.0 && z.t04 == 800.0);
        let d = t.turbine_entry(
            Dual64::new(1e5, 1.0),
            Dual64::from(800.0),
            Dual64::from(1e5),
            Dual64::from(om),
            Dual64::from(CP_EXH),
            Dual64::from(GAMMA_EXH),
            &cnt,
        );
        assert!(d.mdot.eps.is_finite() && d.mdot.eps > 0.0);
        println!("turbine dmdot/dp03 at ER = 1: {:.3e} kg/s/Pa", d.mdot.eps);
        let mut prev = f(0.5e5);
        let mut max_d: f64 = 0.0;
        for k in 1..=40_000 {
            let p = 0.5e5 + 2.5e5 * k as f64 / 40_000.0;
            let q = f(p);
            max_d = max_d.max((q.mdot - prev.mdot).abs());
            assert!(q.mdot >= prev.mdot, "flow must increase with p03");
            assert!((q.power - prev.power).abs() < 50.0, "power jump at p03 {p}");
            prev = q;
        }
        assert!(max_d < 2e-3, "{max_d}");
        let rev = f(0.3e5);
        assert!(rev.mdot < 0.0 && rev.power == 0.0 && rev.eta == 0.0);
        // continuity across reduced-speed lines and the table edges
        for nr in [500.0, 800.0, 1100.0, 1400.0, 1700.0, 2000.0] {
            let om = rpm(nr * 830.0f64.sqrt());
            let a = t.turbine_entry(1.7e5, 830.0, 1e5, om * (1.0 - 1e-9), CP_EXH, GAMMA_EXH, &cnt);
            let b = t.turbine_entry(1.7e5, 830.0, 1e5, om * (1.0 + 1e-9), CP_EXH, GAMMA_EXH, &cnt);
            assert!((a.mdot - b.mdot).abs() < 1e-9 && (a.power - b.power).abs() < 1e-3);
        }
    }

    #[test]
    fn turbine_dual_derivatives_match_finite_differences() {
        let t = turb();
        let cnt = ExtrapCounter::new();
        let cases = [
            (1.6e5, 830.0, 1.0e5, rpm(44_000.0)),
            (1.27e5, 760.0, 1.02e5, rpm(31_000.0)),
            (2.13e5, 905.0, 1.05e5, rpm(52_000.0)),
            (3.6e5, 950.0, 1.0e5, rpm(60_000.0)),
            (1.0013e5, 700.0, 1.0e5, rpm(30_000.0)),
            (0.93e5, 700.0, 1.0e5, rpm(30_000.0)),
            (1.4e5, 800.0, 1.0e5, rpm(9_000.0)),
            (1.4e5, 800.0, 1.0e5, rpm(70_000.0)),
        ];
        for (p03, t03, p4, om) in cases {
            let x = [p03, t03, p4, om];
            let hs = [1e-3 * p03 * 1e-3, 1e-5 * t03, 1e-3 * p4 * 1e-3, 1e-5 * om];
            for k in 0..4 {
                let dual = |i: usize| {
                    if i == k { Dual64::new(x[i], 1.0) } else { Dual64::from(x[i]) }
                };
                let d = t.turbine_entry(
                    dual(0),
                    dual(1),
                    dual(2),
                    dual(3),
                    Dual64::from(CP_EXH),
                    Dual64::from(GAMMA_EXH),
                    &cnt,
                );
                let ev = |s: f64| {
                    let mut y = x;
                    y[k] += s * hs[k];
                    t.turbine_entry(y[0], y[1], y[2], y[3], CP_EXH, GAMMA_EXH, &cnt)
                };
                let (a, b) = (ev(1.0), ev(-1.0));
                let h2 = 2.0 * hs[k];
                let tag = format!("p03 {p03} T03 {t03} p4 {p4} w {om:.1} var {k}");
                let sc = [1e-5 / 1e5, 1e-5, 1e-5 / 1e5, 1e-5];
                check_deriv(&format!("{tag} mdot"), d.mdot.eps, (a.mdot - b.mdot) / h2, 1e-9 * sc[k]);
                check_deriv(&format!("{tag} power"), d.power.eps, (a.power - b.power) / h2, 1e-3 * sc[k]);
                check_deriv(&format!("{tag} eta"), d.eta.eps, (a.eta - b.eta) / h2, 1e-9 * sc[k]);
                check_deriv(&format!("{tag} t04"), d.t04.eps, (a.t04 - b.t04) / h2, 1e-7 * sc[k]);
            }
        }
    }

    #[test]
    fn turbine_never_returns_nan() {
        let t = turb();
        let cnt = ExtrapCounter::new();
        let ps = [-1e5, 0.0, 1.0, 1e3, 0.99e5, 1e5, 1.00001e5, 2e5, 3e5, 1e7];
        let ts = [-10.0, 0.0, 1.0, 300.0, 830.0, 2000.0];
        let oms = [-1e3, 0.0, 1.0, 1e3, 5e3, 1e5];
        for &p03 in &ps {
            for &p4 in &[0.0, 1e3, 1e5, 3e5] {
                for &t03 in &ts {
                    for &om in &oms {
                        let d = |v: f64| Dual64::new(v, 1.0);
                        let r = t.turbine_entry(
                            d(p03),
                            d(t03),
                            d(p4),
                            d(om),
                            Dual64::from(CP_EXH),
                            Dual64::from(GAMMA_EXH),
                            &cnt,
                        );
                        for v in [r.mdot, r.power, r.eta, r.t04] {
                            assert!(v.re.is_finite() && v.eps.is_finite(), "{p03} {p4} {t03} {om}: {r:?}");
                        }
                        assert!(r.power.re >= 0.0 && (0.0..=1.0).contains(&r.eta.re) && r.t04.re > 0.0);
                    }
                }
            }
        }
    }
}
