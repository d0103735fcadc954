//! Dynamometer load and load-application profile (physics.md §10.3).
//!
//! * [`HydraulicBrake`]: `T_L = C1 + k ω^s` (s = 2 for a hydraulic dynamometer).
//! * [`LoadProfile`]: the operator's lever ramp `k_cmd(t)` (C¹) and the brake's
//!   slower water fill, a first-order lag state `dk/dt = (k_cmd − k)/τ_fill`
//!   ([`fill_rate`]).
//!
//! The load torque carries the smooth sign of ω, so like friction it always opposes
//! rotation and is to be subtracted: `I dω/dt = Σ T_k − T_fr − T_L`.

use super::{smooth_sign, soft_floor};
use crate::scalar::{Scalar, smooth_abs};

/// Dynamometer torque law `T_L = (C1 + k |ω|^s) · sgn_s(ω)` (physics.md §10.3 [L]).
///
/// Defaults: C1 = 0 N m, s = 2 (hydraulic, e.g. the Schenck brake of the source papers;
/// s ≈ 1 for eddy-current/generator, s = 0 for constant torque), sign/|ω| smoothing
/// half-width 0.5 rad/s.
#[derive(Clone, Debug)]
pub struct HydraulicBrake {
    /// Constant torque C1 [N m].
    pub c1_nm: f64,
    /// Speed exponent s [-].
    pub exponent: f64,
    /// Half-width of the smooth |ω| and sign [rad/s].
    pub omega_eps: f64,
}

impl Default for HydraulicBrake {
    fn default() -> Self {
        Self { c1_nm: 0.0, exponent: 2.0, omega_eps: 0.5 }
    }
}

impl HydraulicBrake {
    /// Load torque `T_L = (C1 + k |ω|_s^s) sgn_s(ω)` [N m] with the brake coefficient
    /// `k` = C2 [N m/(rad/s)^s] (usually the fill state) and ω [rad/s]. With s = 2 this
    /// is ≈ k ω|ω|, odd and C∞.
    pub fn torque<S: Scalar>(&self, k: S, omega: S) -> S {
        let w = smooth_abs(omega, self.omega_eps);
        let speed_term = if self.exponent == 0.0 { k } else { k * w.powf(self.exponent) };
        (speed_term + self.c1_nm) * smooth_sign(omega, self.omega_eps)
    }

    /// Brake coefficient giving torque `torque_nm` [N m] at speed `omega` [rad/s]:
    /// `k = (T − C1)/ω^s` [N m/(rad/s)^s] (physics.md: k_1 = T_1/ω_0²). Uses |ω| floored
    /// at `omega_eps`.
    pub fn k_for_torque(&self, torque_nm: f64, omega: f64) -> f64 {
        let w = omega.abs().max(self.omega_eps.max(1e-9));
        (torque_nm - self.c1_nm) / w.powf(self.exponent)
    }
}

/// C¹ ramp from 0 to 1 over u ∈ [0, 1] [-]: linear in the middle with quadratic rounded
/// corners each occupying `corner_fraction` of the ramp (clamped to [0, 0.5]);
/// `corner_fraction = 0` is the plain linear ramp, 0.5 a ramp made of two parabolas.
///
/// With D = 1 and corner width 2δ = corner_fraction, the middle slope is v = 1/(1 − 2δ):
/// `r = v u²/(4δ)` on [0, 2δ], `v (u − δ)` on [2δ, 1 − 2δ], `1 − v (1 − u)²/(4δ)` on
/// [1 − 2δ, 1]; 0 before and 1 after. Value and slope are continuous everywhere.
pub fn ramp_c1(u: f64, corner_fraction: f64) -> f64 {
    let two_delta = if corner_fraction.is_nan() { 0.0 } else { corner_fraction.clamp(0.0, 0.5) };
    let delta = 0.5 * two_delta;
    if u.is_nan() || u <= 0.0 {
        return 0.0;
    }
    if u >= 1.0 {
        return 1.0;
    }
    let v = 1.0 / (1.0 - two_delta);
    if delta == 0.0 {
        u
    } else if u < two_delta {
        v * u * u / (4.0 * delta)
    } else if u > 1.0 - two_delta {
        1.0 - v * (1.0 - u) * (1.0 - u) / (4.0 * delta)
    } else {
        v * (u - delta)
    }
}

/// Load application: the lever moves the brake command from `k_initial` to `k_final`
/// over `dt_lever_s` starting at `t_start_s` ([`ramp_c1`] shape), and the brake
/// follows with the fill lag τ_fill ([`fill_rate`]).
///
/// Defaults (NTUA's reference transient, physics.md §10.3 [F ramp]): 10 % → 75 % of
/// full-load torque (taken as 1520 N m) at 1180 rpm with s = 2, i.e.
/// k_initial = 152/123.57² = 9.955e-3 and k_final = 1140/123.57² = 7.466e-2
/// N m/(rad/s)²; t_start = 0 s, Δt_lever = 1.0 s (physics.md 0.5–1.5 s),
/// τ_fill = 0.5 s [F: the brake's fill lag was not found], corner fraction 0.2.
#[derive(Clone, Debug)]
pub struct LoadProfile {
    /// Time at which the lever starts to move [s].
    pub t_start_s: f64,
    /// Lever travel time Δt_lever [s].
    pub dt_lever_s: f64,
    /// Brake coefficient before the step [N m/(rad/s)^s].
    pub k_initial: f64,
    /// Brake coefficient after the step [N m/(rad/s)^s].
    pub k_final: f64,
    /// Fill time constant τ_fill [s].
    pub tau_fill_s: f64,
    /// Fraction of the ramp in rounded corners [-], see [`ramp_c1`].
    pub corner_fraction: f64,
}

impl Default for LoadProfile {
    fn default() -> Self {
        let brake = HydraulicBrake::default();
        let omega0 = 1180.0 * std::f64::consts::PI / 30.0;
        Self {
            t_start_s: 0.0,
            dt_lever_s: 1.0,
            k_initial: brake.k_for_torque(0.10 * 1520.0, omega0),
            k_final: brake.k_for_torque(0.75 * 1520.0, omega0),
            tau_fill_s: 0.5,
            corner_fraction: 0.2,
        }
    }
}

impl LoadProfile {
    /// Profile for a torque step `torque_initial → torque_final` [N m] defined at speed
    /// `omega0` [rad/s] for `brake` (k_j = (T_j − C1)/ω0^s); timing as given.
    pub fn from_torques(
        brake: &HydraulicBrake,
        torque_initial: f64,
        torque_final: f64,
        omega0: f64,
        t_start_s: f64,
        dt_lever_s: f64,
        tau_fill_s: f64,
    ) -> Self {
        Self {
            t_start_s,
            dt_lever_s,
            k_initial: brake.k_for_torque(torque_initial, omega0),
            k_final: brake.k_for_torque(torque_final, omega0),
            tau_fill_s,
            corner_fraction: 0.2,
        }
    }

    /// Lever position λ(t) ∈ [0, 1] [-]: `ramp_c1((t − t_start)/Δt_lever)`; a
    /// non-positive Δt_lever gives a step at t_start. t [s].
    pub fn lever(&self, t: f64) -> f64 {
        if self.dt_lever_s > 0.0 {
            ramp_c1((t - self.t_start_s) / self.dt_lever_s, self.corner_fraction)
        } else if t >= self.t_start_s {
            1.0
        } else {
            0.0
        }
    }

    /// Commanded brake coefficient `k_cmd(t) = k_initial + λ(t)(k_final − k_initial)`
    /// [N m/(rad/s)^s]; t [s]. C¹ in t.
    pub fn k_command(&self, t: f64) -> f64 {
        self.k_initial + self.lever(t) * (self.k_final - self.k_initial)
    }

    /// Rate of the brake fill state at time t: [`fill_rate`] with `k_command(t)` and
    /// `tau_fill_s` [N m/(rad/s)^s per s].
    pub fn fill_rate<S: Scalar>(&self, k: S, t: f64) -> S {
        fill_rate(k, S::from(self.k_command(t)), self.tau_fill_s)
    }
}

/// First-order fill lag of the brake `dk/dt = (k_cmd − k)/τ_fill`
/// [N m/(rad/s)^s per s]; k, k_cmd [N m/(rad/s)^s], τ_fill [s] (floored at 1 ms;
/// physics.md §10.3 slower brake response).
pub fn fill_rate<S: Scalar>(k: S, k_cmd: S, tau_fill_s: f64) -> S {
    (k_cmd - k) / soft_floor(S::from(tau_fill_s), 1e-3, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;
    use std::f64::consts::PI;

    #[test]
    fn torque_law() {
        let b = HydraulicBrake::default();
        let w = 1180.0 * PI / 30.0;
        let k = b.k_for_torque(1000.0, w);
        let t: f64 = b.torque(k, w);
        assert!((t - 1000.0).abs() < 1e-2);
        assert!((b.torque(k, -w) + t).abs() < 1e-9);
        let d = b.torque(Dual64::from(k), Dual64::new(0.0, 1.0));
        assert_eq!(d.re, 0.0);
        assert!(d.eps.is_finite());
        let eddy = HydraulicBrake { exponent: 1.0, c1_nm: 20.0, ..Default::default() };
        let t1: f64 = eddy.torque(2.0, 100.0);
        assert!((t1 - 220.0).abs() < 0.01);
        let constant = HydraulicBrake { exponent: 0.0, ..Default::default() };
        assert!((constant.torque(500.0_f64, 100.0) - 500.0).abs() < 0.01);
    }

    #[test]
    fn ramp_is_c1() {
        for cf in [0.0, 0.2, 0.5] {
            assert_eq!(ramp_c1(-1.0, cf), 0.0);
            assert_eq!(ramp_c1(2.0, cf), 1.0);
            assert!((ramp_c1(0.5, cf) - 0.5).abs() < 1e-12);
            let h = 1e-6;
            let mut prev_slope = 0.0;
            let mut u = -0.01;
            while u < 1.01 {
                let slope = (ramp_c1(u + h, cf) - ramp_c1(u - h, cf)) / (2.0 * h);
                if cf > 0.0 {
                    assert!((slope - prev_slope).abs() < 1e-2, "cf {cf} u {u}");
                }
                prev_slope = slope;
                u += 1e-4;
            }
        }
    }

    #[test]
    fn load_profile_and_lag() {
        let p = LoadProfile::default();
        let w0 = 1180.0 * PI / 30.0;
        assert!((p.k_initial * w0 * w0 - 152.0).abs() < 1e-9);
        assert!((p.k_final * w0 * w0 - 1140.0).abs() < 1e-9);
        assert_eq!(p.k_command(-1.0), p.k_initial);
        assert_eq!(p.k_command(5.0), p.k_final);
        // the lagged fill trails the command and converges to it
        let mut k = p.k_initial;
        let dt = 1e-3;
        let mut t = 0.0;
        while t < 6.0 {
            assert!(k <= p.k_command(t) + 1e-15);
            k += dt * p.fill_rate(k, t);
            t += dt;
        }
        assert!((k - p.k_final).abs() < 1e-3 * p.k_final);
        let q = LoadProfile::from_torques(&HydraulicBrake::default(), 152.0, 1140.0, w0, 1.0, 0.0, 0.5);
        assert_eq!(q.lever(0.999), 0.0);
        assert_eq!(q.lever(1.0), 1.0);
        assert_eq!(fill_rate(1.0_f64, 2.0, 0.0), 1000.0);
    }
}
