//! Mechanical all-speed governor and fuel-injection pump (physics.md §10.1–10.2).
//!
//! * [`GovernorParams`]: steady rack characteristic of a Bosch RSUV-type all-speed
//!   governor and the identified second-order rack dynamics
//!   `ÿ = ω_n² (y_ss − y) − 2 ζ ω_n ẏ` (Watson & Marzouk SAE 770123 style, as NTUA).
//! * [`PumpCharacteristic`]: parametric delivery fallback `q = k_q (y − y0)(1 + k_N (ω − ω_ref))`.
//! * [`PumpMap`]: bilinear interpolation of a measured pump map (rack × speed →
//!   delivery per stroke), with [`PumpMap::validate`] reporting problems by index.
//!
//! Rack position y is in metres of rack travel; speeds are crankshaft ω [rad/s] (the
//! in-line pump turns at ω/2, which is absorbed in the constants).

use super::soft_clamp;
use crate::scalar::Scalar;
use std::fmt;

/// Governor steady characteristic and rack dynamics (all constants are **calibration
/// constants** [F]: the RSUV data were not found).
///
/// Steady characteristic, for a lever position λ ∈ [0, 1]:
///
/// ```text
/// ω_set(λ) = ω_set,0 + λ (ω_set,1 − ω_set,0),   y0(λ) = y0,0 + λ (y0,1 − y0,0)
/// K_droop(λ) = δ ω_set(λ) / (y_full − y_idle)        [rad/s per m of rack]
/// y_ss = soft_clamp( y0(λ) − (ω − ω_set(λ))/K_droop(λ),  y_idle, y_full )
/// ```
///
/// so the rack leaves y0 at ω_set and crosses the whole travel over a speed rise of
/// δ ω_set (δ = full-range droop fraction). The clamp is C¹ with a band half-width of
/// `clamp_band_fraction (y_full − y_idle)`.
///
/// Defaults [F]: y_idle = 2 mm, y_full = 12 mm (rack travel), ω_set from 600 rpm
/// (62.83 rad/s, lever 0) to 1550 rpm (162.32 rad/s, lever 1, just above the 1500 rpm
/// rating so full load is reachable at rated speed), y0 = y_full at both lever ends
/// (ω_set is the break-away speed), δ = 0.05 (physics.md 4–6 %), ω_n = 40 rad/s and
/// ζ = 0.6 (middle of physics.md's 20–60 rad/s and 0.4–0.8), clamp band 2 % of travel.
#[derive(Clone, Debug)]
pub struct GovernorParams {
    /// Idle-stop (minimum) rack position y_idle [m].
    pub y_idle_m: f64,
    /// Full-load-stop rack position y_full [m].
    pub y_full_m: f64,
    /// Set (break-away) speed at lever 0 [rad/s].
    pub omega_set_lever0: f64,
    /// Set (break-away) speed at lever 1 [rad/s].
    pub omega_set_lever1: f64,
    /// Rack position at the set speed, lever 0 [m].
    pub y0_lever0_m: f64,
    /// Rack position at the set speed, lever 1 [m].
    pub y0_lever1_m: f64,
    /// Full-range speed droop δ [-].
    pub droop_fraction: f64,
    /// Natural frequency ω_n of the rack dynamics [rad/s].
    pub omega_n: f64,
    /// Damping ratio ζ [-].
    pub zeta: f64,
    /// Half-width of the smooth clamp as a fraction of the rack travel [-].
    pub clamp_band_fraction: f64,
}

impl Default for GovernorParams {
    fn default() -> Self {
        let rpm = std::f64::consts::PI / 30.0;
        Self {
            y_idle_m: 0.002,
            y_full_m: 0.012,
            omega_set_lever0: 600.0 * rpm,
            omega_set_lever1: 1550.0 * rpm,
            y0_lever0_m: 0.012,
            y0_lever1_m: 0.012,
            droop_fraction: 0.05,
            omega_n: 40.0,
            zeta: 0.6,
            clamp_band_fraction: 0.02,
        }
    }
}

impl GovernorParams {
    /// Lever position clamped to [0, 1] (hard, continuous; the lever is an input).
    fn lever01(lever: f64) -> f64 {
        if lever.is_nan() { 0.0 } else { lever.clamp(0.0, 1.0) }
    }

    /// Set speed `ω_set(λ)` [rad/s] for lever position λ ∈ [0, 1] (clamped).
    pub fn omega_set(&self, lever: f64) -> f64 {
        let l = Self::lever01(lever);
        self.omega_set_lever0 + l * (self.omega_set_lever1 - self.omega_set_lever0)
    }

    /// Rack position at the set speed `y0(λ)` [m] for lever λ ∈ [0, 1] (clamped).
    pub fn y0(&self, lever: f64) -> f64 {
        let l = Self::lever01(lever);
        self.y0_lever0_m + l * (self.y0_lever1_m - self.y0_lever0_m)
    }

    /// Droop gain `K_droop(λ) = δ ω_set(λ)/(y_full − y_idle)` [(rad/s)/m].
    pub fn k_droop(&self, lever: f64) -> f64 {
        let travel = (self.y_full_m - self.y_idle_m).abs().max(1e-9);
        (self.droop_fraction * self.omega_set(lever)).abs().max(1e-9) / travel
    }

    /// Steady rack position `y_ss = soft_clamp(y0 − (ω − ω_set)/K_droop, y_idle,
    /// y_full)` [m] at crank speed ω [rad/s] and lever λ (physics.md §10.1).
    pub fn steady_rack<S: Scalar>(&self, omega: S, lever: f64) -> S {
        let y = -(omega - self.omega_set(lever)) / self.k_droop(lever) + self.y0(lever);
        let band = self.clamp_band_fraction * (self.y_full_m - self.y_idle_m).abs();
        soft_clamp(y, self.y_idle_m, self.y_full_m, band)
    }

    /// Rack acceleration `ÿ = ω_n² (y_ss − y) − 2 ζ ω_n ẏ` [m/s²] (linearised,
    /// identified second-order governor, Watson & Marzouk 1977 / physics.md §10.1);
    /// y, y_ss [m], ẏ [m/s].
    pub fn rack_accel<S: Scalar>(&self, y: S, y_dot: S, y_ss: S) -> S {
        (y_ss - y) * (self.omega_n * self.omega_n) - y_dot * (2.0 * self.zeta * self.omega_n)
    }

    /// First-order form of the rack dynamics: `(dy/dt, dẏ/dt) = (ẏ, ÿ)` with
    /// y_ss from [`Self::steady_rack`] at (ω, lever); units as above.
    pub fn rack_rhs<S: Scalar>(&self, y: S, y_dot: S, omega: S, lever: f64) -> (S, S) {
        let y_ss = self.steady_rack(omega, lever);
        (y_dot, self.rack_accel(y, y_dot, y_ss))
    }
}

/// Parametric pump delivery (physics.md §10.2 fallback [F]):
/// `q = k_q (y − y0) (1 + k_N (ω − ω_ref))` volume per stroke [m³], softly floored at 0
/// (a pump cannot deliver negative fuel), and mass `m_f = ρ_f q` [kg].
///
/// Defaults [F]: y0 = 1 mm (zero-delivery rack), k_q = 2.082e-5 m³/m so that the
/// 12 mm full-load stop gives 229 mm³ = 192 mg/stroke (physics.md §10.2 full-load
/// fuelling at 1500 rpm), k_N = 0 (physics.md: |k_N ΔN| ≲ 10 %), ω_ref = 1500 rpm,
/// ρ_f = 840 kg/m³, floor band 0.5 mm³.
#[derive(Clone, Debug)]
pub struct PumpCharacteristic {
    /// Delivery gain k_q [m³ per stroke per m of rack].
    pub k_q: f64,
    /// Zero-delivery rack position y0 [m].
    pub y0_m: f64,
    /// Speed sensitivity k_N [1/(rad/s)].
    pub k_n: f64,
    /// Reference speed ω_ref [rad/s].
    pub omega_ref: f64,
    /// Fuel density ρ_f [kg/m³].
    pub fuel_density: f64,
    /// Half-width of the soft floor at zero delivery [m³].
    pub floor_band_m3: f64,
}

impl Default for PumpCharacteristic {
    fn default() -> Self {
        Self {
            k_q: 229e-9 / 0.011,
            y0_m: 0.001,
            k_n: 0.0,
            omega_ref: 1500.0 * std::f64::consts::PI / 30.0,
            fuel_density: 840.0,
            floor_band_m3: 0.5e-9,
        }
    }
}

impl PumpCharacteristic {
    /// Delivered volume per stroke `q = k_q (y − y0)(1 + k_N (ω − ω_ref))` [m³], softly
    /// floored at 0; y [m], ω [rad/s].
    pub fn delivery_m3<S: Scalar>(&self, y: S, omega: S) -> S {
        let q = (y - self.y0_m) * ((omega - self.omega_ref) * self.k_n + 1.0) * self.k_q;
        super::soft_floor(q, 0.0, self.floor_band_m3)
    }

    /// Fuel mass per stroke `ρ_f q` [kg]; y [m], ω [rad/s].
    pub fn fuel_mass_kg<S: Scalar>(&self, y: S, omega: S) -> S {
        self.delivery_m3(y, omega) * self.fuel_density
    }
}

/// Which axis of a [`PumpMap`] an issue refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapAxis {
    /// Rack-position axis.
    Rack,
    /// Speed axis.
    Speed,
}

/// A problem found by [`PumpMap::validate`]. All but `DeliveryDecreasingWithRack` are
/// errors ([`Self::is_error`]).
#[derive(Clone, Debug, PartialEq)]
pub enum PumpMapIssue {
    /// An axis has fewer than 2 points.
    TooFewPoints {
        /// Axis concerned.
        axis: MapAxis,
        /// Its length.
        len: usize,
    },
    /// `axis[index]` is not finite.
    NonFiniteAxis {
        /// Axis concerned.
        axis: MapAxis,
        /// Offending index.
        index: usize,
    },
    /// `axis[index] ≤ axis[index − 1]`: the axis is not strictly increasing there.
    NotIncreasing {
        /// Axis concerned.
        axis: MapAxis,
        /// Index of the first value that is not larger than its predecessor.
        index: usize,
    },
    /// The table does not have one row per rack point.
    RowCount {
        /// Number of rack points.
        expected: usize,
        /// Number of rows given.
        found: usize,
    },
    /// A row does not have one value per speed point.
    RowLength {
        /// Row (rack) index.
        rack_index: usize,
        /// Number of speed points.
        expected: usize,
        /// Number of values given.
        found: usize,
    },
    /// A table value is non-finite or negative.
    InvalidValue {
        /// Rack index.
        rack_index: usize,
        /// Speed index.
        speed_index: usize,
    },
    /// Warning only: delivery falls as the rack opens, between rack points
    /// `rack_index − 1` and `rack_index` at speed point `speed_index`.
    DeliveryDecreasingWithRack {
        /// Rack index.
        rack_index: usize,
        /// Speed index.
        speed_index: usize,
    },
}

impl PumpMapIssue {
    /// Whether this issue makes the map unusable.
    pub fn is_error(&self) -> bool {
        !matches!(self, PumpMapIssue::DeliveryDecreasingWithRack { .. })
    }
}

impl fmt::Display for PumpMapIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PumpMapIssue::TooFewPoints { axis, len } => {
                write!(f, "{axis:?} axis has {len} points (need ≥ 2)")
            }
            PumpMapIssue::NonFiniteAxis { axis, index } => {
                write!(f, "{axis:?} axis value at index {index} is not finite")
            }
            PumpMapIssue::NotIncreasing { axis, index } => write!(
                f,
                "{axis:?} axis is not strictly increasing at index {index} (value ≤ value at {})",
                index.saturating_sub(1)
            ),
            PumpMapIssue::RowCount { expected, found } => {
                write!(f, "table has {found} rows, expected {expected} (one per rack point)")
            }
            PumpMapIssue::RowLength { rack_index, expected, found } => {
                write!(f, "table row {rack_index} has {found} values, expected {expected} (one per speed point)")
            }
            PumpMapIssue::InvalidValue { rack_index, speed_index } => {
                write!(f, "table value [{rack_index}][{speed_index}] is non-finite or negative")
            }
            PumpMapIssue::DeliveryDecreasingWithRack { rack_index, speed_index } => write!(
                f,
                "warning: delivery decreases between rack points {} and {rack_index} at speed point {speed_index}",
                rack_index.saturating_sub(1)
            ),
        }
    }
}

/// Measured fuel-pump map: delivery per stroke on a rack × speed grid, interpolated
/// bilinearly (NTUA used the measured Bosch PE-P map; physics.md §10.2). Units SI: rack
/// [m], crank speed [rad/s], delivery [kg per stroke] (convert mm / rpm / mg when
/// loading). Outside the grid the inputs are clamped to the axis ends (constant
/// extrapolation: continuous, and never negative).
#[derive(Clone, Debug)]
pub struct PumpMap {
    rack_m: Vec<f64>,
    omega_rad_s: Vec<f64>,
    delivery_kg: Vec<Vec<f64>>,
}

impl PumpMap {
    /// Check a candidate map: axes finite, ≥ 2 points and strictly increasing (reported
    /// by index), table shape `rack.len() × omega.len()`, values finite and ≥ 0, plus a
    /// warning wherever delivery decreases with rack. Returns all issues found.
    pub fn validate(rack_m: &[f64], omega_rad_s: &[f64], delivery_kg: &[Vec<f64>]) -> Vec<PumpMapIssue> {
        let mut issues = Vec::new();
        for (axis, v) in [(MapAxis::Rack, rack_m), (MapAxis::Speed, omega_rad_s)] {
            if v.len() < 2 {
                issues.push(PumpMapIssue::TooFewPoints { axis, len: v.len() });
            }
            for (index, x) in v.iter().enumerate() {
                if !x.is_finite() {
                    issues.push(PumpMapIssue::NonFiniteAxis { axis, index });
                }
            }
            for index in 1..v.len() {
                // "not Greater" also flags NaN pairs (already reported above).
                if v[index].partial_cmp(&v[index - 1]) != Some(std::cmp::Ordering::Greater) {
                    issues.push(PumpMapIssue::NotIncreasing { axis, index });
                }
            }
        }
        if delivery_kg.len() != rack_m.len() {
            issues.push(PumpMapIssue::RowCount { expected: rack_m.len(), found: delivery_kg.len() });
        }
        for (i, row) in delivery_kg.iter().enumerate() {
            if row.len() != omega_rad_s.len() {
                issues.push(PumpMapIssue::RowLength { rack_index: i, expected: omega_rad_s.len(), found: row.len() });
            }
            for (j, q) in row.iter().enumerate() {
                if !(q.is_finite() && *q >= 0.0) {
                    issues.push(PumpMapIssue::InvalidValue { rack_index: i, speed_index: j });
                }
            }
        }
        for i in 1..delivery_kg.len() {
            let (prev, row) = (&delivery_kg[i - 1], &delivery_kg[i]);
            for j in 0..row.len().min(prev.len()) {
                if row[j] < prev[j] {
                    issues.push(PumpMapIssue::DeliveryDecreasingWithRack { rack_index: i, speed_index: j });
                }
            }
        }
        issues
    }

    /// Build a map after [`Self::validate`]; fails with the list of issues if any is an
    /// error (warnings are accepted). `delivery_kg[i][j]` is the delivery at
    /// `rack_m[i]`, `omega_rad_s[j]`.
    pub fn new(rack_m: Vec<f64>, omega_rad_s: Vec<f64>, delivery_kg: Vec<Vec<f64>>) -> Result<Self, Vec<PumpMapIssue>> {
        let issues = Self::validate(&rack_m, &omega_rad_s, &delivery_kg);
        if issues.iter().any(PumpMapIssue::is_error) {
            return Err(issues);
        }
        Ok(Self { rack_m, omega_rad_s, delivery_kg })
    }

    /// Rack axis [m].
    pub fn rack_axis(&self) -> &[f64] {
        &self.rack_m
    }

    /// Speed axis [rad/s].
    pub fn speed_axis(&self) -> &[f64] {
        &self.omega_rad_s
    }

    /// Delivery table [kg/stroke], rows = rack points.
    pub fn table(&self) -> &[Vec<f64>] {
        &self.delivery_kg
    }

    /// Cell index i with axis[i] ≤ x ≤ axis[i+1] and the fraction t ∈ [0, 1] [-], after
    /// clamping x to the axis range (continuous). The axis has ≥ 2 increasing points.
    fn locate<S: Scalar>(axis: &[f64], x: S) -> (usize, S) {
        let n = axis.len();
        let (lo, hi) = (axis[0], axis[n - 1]);
        let x = if x.re() < lo {
            S::from(lo)
        } else if x.re() > hi {
            S::from(hi)
        } else {
            x
        };
        // first index with axis[k] > x, minus one, kept inside [0, n − 2]
        let k = axis.partition_point(|&a| a <= x.re());
        let i = k.saturating_sub(1).min(n - 2);
        let t = (x - axis[i]) / (axis[i + 1] - axis[i]);
        (i, t)
    }

    /// Bilinear delivery `q(y, ω)` [kg/stroke] on the cell [y_i, y_i+1] × [ω_j, ω_j+1]
    /// with fractions t, u:
    ///
    /// ```text
    /// q = (1−t)(1−u) q_ij + t(1−u) q_i+1,j + (1−t)u q_i,j+1 + t u q_i+1,j+1
    /// ```
    ///
    /// Continuous everywhere, differentiable inside cells; y [m], ω [rad/s] clamped to
    /// the grid.
    pub fn delivery<S: Scalar>(&self, y: S, omega: S) -> S {
        let (i, t) = Self::locate(&self.rack_m, y);
        let (j, u) = Self::locate(&self.omega_rad_s, omega);
        let q = &self.delivery_kg;
        let one = S::one();
        (one - t) * (one - u) * q[i][j]
            + t * (one - u) * q[i + 1][j]
            + (one - t) * u * q[i][j + 1]
            + t * u * q[i + 1][j + 1]
    }
}

/// Natural frequency ω_c of the rack's end stops [rad/s] (see [`rack_stop_accel`]).
/// Why 1000: about 30× the governor's own frequency (20–60 rad/s, physics.md §10.1), so a
/// rack arriving at 2 travel/s penetrates at most 2/(e ω_c) ≈ 0.07 % of its travel, while the
/// contact's time scale (1 ms, 6 °CA at 1000 rpm) stays well inside the stability range of the
/// explicit methods at their usual steps (ω_c h = 0.17 for RK4 at 1 °CA and 1000 rpm).
pub const RACK_STOP_OMEGA: f64 = 1000.0;

/// Penetration over which the stop's damping builds up to its full value [fraction of the
/// rack travel]: the contact force is then continuous at first contact (a damper acting at
/// once would make the acceleration jump by 2 ω_c ẏ there).
pub const RACK_STOP_DAMPING_RAMP: f64 = 1e-4;

/// Acceleration of the fuel-pump rack from its mechanical end stops [1/s² in rack fraction,
/// i.e. (m/s²)/travel].
///
/// The governor law `ÿ = ω_n² (y_ss − y) − 2 ζ ω_n ẏ` moves the rack's set point only within
/// the stops, but a rack arriving with speed overshoots it (ζ < 1) and would pass the
/// full-load stop. The stops are an elastic gap, as Modelica's
/// `Mechanics.Translational.Components.ElastoGap` (Modelica Standard Library 4.0): with the
/// penetration δ = y − y_max (or y_min − y),
///
/// ```text
/// a_stop = −sign · max(0, ω_c² δ + 2 ω_c r(δ) ẏ_in),   r(δ) = min(1, δ/δ_r),   δ > 0
/// ```
///
/// where ẏ_in is the rack speed into the stop, ω_c = [`RACK_STOP_OMEGA`] (critically damped)
/// and δ_r = [`RACK_STOP_DAMPING_RAMP`]; 0 away from the stops. The stop only pushes (the
/// `max(0, ·)`: a rack leaving it is not held), and the force is continuous in y and ẏ.
/// `y`, `lo`, `hi` are rack fractions [-], `y_dot` [1/s].
pub fn rack_stop_accel<S: Scalar>(y: S, y_dot: S, lo: f64, hi: f64) -> S {
    let wc = RACK_STOP_OMEGA;
    let push = |delta: S, v_in: S| {
        let r = if delta.re() < RACK_STOP_DAMPING_RAMP { delta / RACK_STOP_DAMPING_RAMP } else { S::one() };
        let f = delta * (wc * wc) + r * v_in * (2.0 * wc);
        if f.re() > 0.0 { f } else { S::zero() }
    };
    if y.re() > hi {
        -push(y - hi, y_dot)
    } else if y.re() < lo {
        push(-y + lo, -y_dot)
    } else {
        S::zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;
    use std::f64::consts::PI;

    const RPM: f64 = PI / 30.0;

    #[test]
    fn steady_characteristic() {
        let g = GovernorParams::default();
        // below break-away: full-load stop
        assert_eq!(g.steady_rack(1000.0 * RPM, 1.0), g.y_full_m);
        // far above: idle stop
        assert_eq!(g.steady_rack(2000.0 * RPM, 1.0), g.y_idle_m);
        // on the droop line: linear, exact away from the clamp bands
        let ws = g.omega_set(1.0);
        let w = ws + 0.5 * g.droop_fraction * ws;
        let y: f64 = g.steady_rack(w, 1.0);
        assert!((y - 0.5 * (g.y_full_m + g.y_idle_m)).abs() < 1e-12, "{y}");
        // lever lowers the set speed
        assert!(g.steady_rack(1200.0 * RPM, 0.5) < g.steady_rack(1200.0 * RPM, 1.0));
        // monotone non-increasing in speed, continuous, finite derivative
        let mut prev = f64::INFINITY;
        for k in 0..2000 {
            let w = 1400.0 * RPM + k as f64 * 0.05;
            let y = g.steady_rack(w, 1.0);
            assert!(y <= prev + 1e-15);
            assert!(prev == f64::INFINITY || (prev - y) < 1e-4);
            prev = y;
            let d = g.steady_rack(Dual64::new(w, 1.0), 1.0);
            assert!(d.eps.is_finite() && d.eps <= 0.0);
        }
        // droop: full travel over 5 % of set speed
        assert!((g.k_droop(1.0) * (g.y_full_m - g.y_idle_m) - 0.05 * ws).abs() < 1e-9);
    }

    #[test]
    fn rack_dynamics_settle_to_steady_value() {
        let g = GovernorParams::default();
        let w = 1560.0 * RPM;
        let y_target: f64 = g.steady_rack(w, 1.0);
        let (mut y, mut v) = (g.y_idle_m, 0.0);
        let dt = 1e-4;
        for _ in 0..20_000 {
            let (dy, dv) = g.rack_rhs(y, v, w, 1.0);
            y += dt * dy;
            v += dt * dv;
        }
        assert!((y - y_target).abs() < 1e-7);
        assert_eq!(g.rack_accel(0.01, 0.0, 0.01), 0.0);
        assert!((g.rack_accel(0.0_f64, 1.0, 0.0) + 2.0 * 0.6 * 40.0).abs() < 1e-12);
    }

    #[test]
    fn parametric_pump() {
        let p = PumpCharacteristic::default();
        let q = p.delivery_m3(0.012, p.omega_ref);
        assert!((q - 229e-9).abs() < 1e-12);
        assert!((p.fuel_mass_kg(0.012, p.omega_ref) - 192.4e-6).abs() < 0.1e-6);
        assert_eq!(p.delivery_m3(0.0, p.omega_ref), 0.0);
        let fast = PumpCharacteristic { k_n: 1e-3, ..Default::default() };
        assert!(fast.delivery_m3(0.012, fast.omega_ref + 10.0) > q);
    }

    fn sample_map() -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
        let rack = vec![0.002, 0.006, 0.010, 0.012];
        let speed = vec![600.0 * RPM, 1000.0 * RPM, 1500.0 * RPM];
        // mg/stroke → kg
        let mg = [[10.0, 9.0, 8.0], [80.0, 78.0, 75.0], [160.0, 158.0, 155.0], [195.0, 193.0, 192.0]];
        let table = mg.iter().map(|r| r.iter().map(|v| v * 1e-6).collect()).collect();
        (rack, speed, table)
    }

    #[test]
    fn bilinear_map() {
        let (r, s, t) = sample_map();
        let m = PumpMap::new(r.clone(), s.clone(), t.clone()).unwrap();
        // grid points exact
        for (i, &y) in r.iter().enumerate() {
            for (j, &w) in s.iter().enumerate() {
                assert!((m.delivery(y, w) - t[i][j]).abs() < 1e-18);
            }
        }
        // cell centre = mean of the corners
        let q = m.delivery(0.5 * (r[1] + r[2]), 0.5 * (s[0] + s[1]));
        let want = 0.25 * (t[1][0] + t[2][0] + t[1][1] + t[2][1]);
        assert!((q - want).abs() < 1e-18);
        // clamped outside
        assert_eq!(m.delivery(1.0, 1e4), t[3][2]);
        assert_eq!(m.delivery(-1.0, -1e4), t[0][0]);
        // derivative in rack = cell slope
        let d = m.delivery(Dual64::new(0.008, 1.0), Dual64::from(s[0]));
        assert!((d.eps - (t[2][0] - t[1][0]) / 0.004).abs() < 1e-9);
        assert_eq!(m.rack_axis().len(), 4);
        assert_eq!(m.speed_axis().len(), 3);
        assert_eq!(m.table().len(), 4);
    }

    #[test]
    fn validation_reports_by_index() {
        let (mut r, mut s, t) = sample_map();
        r[2] = r[1]; // not increasing at rack index 2
        s.swap(1, 2); // speed not increasing at index 2
        let issues = PumpMap::validate(&r, &s, &t);
        assert!(issues.contains(&PumpMapIssue::NotIncreasing { axis: MapAxis::Rack, index: 2 }));
        assert!(issues.contains(&PumpMapIssue::NotIncreasing { axis: MapAxis::Speed, index: 2 }));
        assert!(PumpMap::new(r, s, t).is_err());

        let (r, s, mut t) = sample_map();
        t[2][1] = 1e-6; // below row 1 → warning only
        let issues = PumpMap::validate(&r, &s, &t);
        assert_eq!(issues, vec![PumpMapIssue::DeliveryDecreasingWithRack { rack_index: 2, speed_index: 1 }]);
        assert!(PumpMap::new(r.clone(), s.clone(), t.clone()).is_ok());
        t[0].pop();
        let issues = PumpMap::validate(&r, &s, &t);
        assert!(issues.iter().any(|i| matches!(i, PumpMapIssue::RowLength { rack_index: 0, .. })));
        assert!(!issues[0].to_string().is_empty());
        let issues = PumpMap::validate(&[0.0], &[f64::NAN, 1.0], &[vec![0.0, 0.0]]);
        assert!(issues.contains(&PumpMapIssue::TooFewPoints { axis: MapAxis::Rack, len: 1 }));
        assert!(issues.contains(&PumpMapIssue::NonFiniteAxis { axis: MapAxis::Speed, index: 0 }));
    }

    #[test]
    fn rack_stops_push_only_and_hold_an_arriving_rack_within_a_small_penetration() {
        // Inside the travel and exactly at a stop: no force.
        for y in [0.0, 0.3, 1.0] {
            assert_eq!(rack_stop_accel(y, 5.0_f64, 0.0, 1.0), 0.0);
        }
        // Beyond the full-load stop: pushes back, and never pulls a rack that leaves it.
        assert!(rack_stop_accel(1.001_f64, 0.0, 0.0, 1.0) < 0.0);
        assert_eq!(rack_stop_accel(1.0001_f64, -50.0, 0.0, 1.0), 0.0);
        // Below the idle stop: the mirror image.
        assert!((rack_stop_accel(-0.001_f64, 0.0, 0.0, 1.0) + rack_stop_accel(1.001_f64, 0.0, 0.0, 1.0)).abs() < 1e-9);
        // Continuous at first contact (the damping ramps in): 1e-9 inside, moving at 2/s.
        assert!(rack_stop_accel(1.0_f64 + 1e-9, 2.0, 0.0, 1.0).abs() < 1e-1);
        // The derivative (dual part) of the spring term is −ω_c².
        let d = rack_stop_accel(Dual64::new(1.01, 1.0), Dual64::from(0.0), 0.0, 1.0);
        assert!((d.eps + RACK_STOP_OMEGA * RACK_STOP_OMEGA).abs() < 1e-6);
        // A rack driven at 2 travel/s onto the stop by the governor (y_ss at the stop,
        // ω_n = 30 rad/s, ζ = 0.7), integrated with small explicit steps: without the stop it
        // overshoots; with it, the penetration stays below v/(e ω_c) and the rack comes to rest.
        let (wn, zeta) = (30.0, 0.7);
        let run = |with_stop: bool| {
            let (mut y, mut v, mut max_y) = (0.9_f64, 2.0_f64, 0.0_f64);
            let dt = 1e-6;
            for _ in 0..500_000 {
                let mut a = (1.0 - y) * wn * wn - v * 2.0 * zeta * wn;
                if with_stop {
                    a += rack_stop_accel(y, v, 0.0, 1.0);
                }
                v += a * dt;
                y += v * dt;
                max_y = max_y.max(y);
            }
            (y, max_y)
        };
        let (_, free_max) = run(false);
        let (y_end, stop_max) = run(true);
        println!(
            "rack overshoot: free {:.4e}, with the stop {:.4e} (travel fractions)",
            free_max - 1.0,
            stop_max - 1.0
        );
        assert!(free_max - 1.0 > 5e-3, "the free rack should overshoot: {free_max}");
        assert!(stop_max - 1.0 < 2.0 / (std::f64::consts::E * RACK_STOP_OMEGA), "penetration {}", stop_max - 1.0);
        assert!((y_end - 1.0).abs() < 1e-6, "rack at rest at the stop: {y_end}");
    }
}
