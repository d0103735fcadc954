//! Mechanical all-speed governor: the fuel-pump rack the engine integrates (physics.md §10.1).
//!
//! The rack is the state pair (y, ẏ) in fractions of its travel. Its set point is the steady
//! characteristic of an all-speed governor, [`GovernorParams::steady_rack`]; it moves toward
//! it as the identified second-order system of [`GovernorParams::rack_accel`] (Watson &
//! Marzouk, SAE 770123, as the NTUA codes), and its idle and full-load stops hold it
//! ([`rack_stop_accel`]). The pump delivery per stroke (rack × speed map of the model file)
//! is `Engine::fuel_per_stroke`.

use super::soft_clamp;
use crate::scalar::Scalar;

/// Governor constants of an engine (built from the model file's `governor` block).
#[derive(Clone, Debug)]
pub struct GovernorParams {
    /// Natural frequency ω_n of the rack dynamics \[rad/s\].
    pub omega_n: f64,
    /// Damping ratio ζ \[-\].
    pub zeta: f64,
    /// Steady rack per rpm of (speed setting − speed) \[1/rpm\] (the droop gain).
    pub gain: f64,
    /// Idle stop \[rack fraction\].
    pub rack_min: f64,
    /// Full-load stop \[rack fraction\].
    pub rack_max: f64,
}

impl GovernorParams {
    /// Steady rack of the all-speed governor \[fraction\] at speed `rpm` \[rpm\] and speed
    /// setting `setting_rpm` \[rpm\] (physics.md §10.1):
    ///
    /// ```text
    /// y_ss = soft_clamp( K (N_set − N), y_min, y_max )
    /// ```
    ///
    /// with K = `gain` \[1/rpm\] (a proportional droop: the rack falls by K per rpm of speed
    /// rise) and a C¹ clamp whose band is 1 % of the rack fraction on each side.
    pub fn steady_rack<S: Scalar>(&self, rpm: S, setting_rpm: f64) -> S {
        let y = (-rpm + setting_rpm) * self.gain;
        soft_clamp(y, self.rack_min, self.rack_max, 0.01)
    }

    /// Rack acceleration \[1/s², rack fraction\]: the identified second-order governor
    /// `ÿ = ω_n² (y_ss − y) − 2 ζ ω_n ẏ` (Watson & Marzouk 1977; physics.md §10.1) plus the
    /// push of the idle and full-load stops ([`rack_stop_accel`]), which the set point y_ss
    /// respects but an overshooting rack would otherwise pass (the speed test reached 103.3 %).
    /// `rack`, `y_ss` \[fraction\], `rack_rate` \[1/s\].
    pub fn rack_accel<S: Scalar>(&self, rack: S, rack_rate: S, y_ss: S) -> S {
        let wn = self.omega_n;
        (y_ss - rack) * (wn * wn) - rack_rate * (2.0 * self.zeta * wn)
            + rack_stop_accel(rack, rack_rate, self.rack_min, self.rack_max)
    }
}

/// Natural frequency ω_c of the rack's end stops \[rad/s\] (see [`rack_stop_accel`]).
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
/// `y`, `lo`, `hi` are rack fractions \[-\], `y_dot` \[1/s\].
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

    /// The MWM model's governor block (`models/mwm_tbrhs518s.json`).
    fn mwm() -> GovernorParams {
        GovernorParams { omega_n: 30.0, zeta: 0.7, gain: 0.011779, rack_min: 0.0, rack_max: 1.0 }
    }

    #[test]
    fn steady_rack_is_the_droop_line_clamped_to_the_stops() {
        let g = mwm();
        // On the droop line, away from the clamp bands: exactly K (N_set − N), slope −K.
        let y: f64 = g.steady_rack(1150.0, 1180.0);
        assert!((y - 30.0 * g.gain).abs() < 1e-15, "{y}");
        let d = g.steady_rack(Dual64::new(1150.0, 1.0), 1180.0);
        assert!((d.eps + g.gain).abs() < 1e-15);
        // Beyond the bands: the stops exactly, with zero slope.
        assert_eq!(g.steady_rack(1000.0, 1180.0), 1.0);
        assert_eq!(g.steady_rack(1300.0, 1180.0), 0.0);
        assert_eq!(g.steady_rack(Dual64::new(1000.0, 1.0), 1180.0).eps, 0.0);
        // Monotone non-increasing and continuous in speed through both bands.
        let mut prev = f64::INFINITY;
        for k in 0..20_000 {
            let n = 1080.0 + 0.01 * k as f64;
            let y: f64 = g.steady_rack(n, 1180.0);
            assert!((0.0..=1.0).contains(&y) && y <= prev + 1e-15 && (prev == f64::INFINITY || prev - y < 1e-3));
            prev = y;
        }
    }

    #[test]
    fn rack_settles_on_its_set_point_with_the_damping_of_its_constants() {
        let g = mwm();
        // Free of the stops the law is the linear second-order system.
        assert_eq!(g.rack_accel(0.4, 0.0, 0.4), 0.0);
        assert!((g.rack_accel(0.4_f64, 1.0, 0.4) + 2.0 * 0.7 * 30.0).abs() < 1e-12);
        assert!((g.rack_accel(0.3_f64, 0.0, 0.4) - 0.1 * 900.0).abs() < 1e-12);
        // From the idle stop to a set point of 0.6: settles there, overshooting as ζ = 0.7 says
        // (exp(−π ζ/√(1 − ζ²)) = 4.6 % of the step).
        let (mut y, mut v, mut max_y) = (0.0_f64, 0.0_f64, 0.0_f64);
        let dt = 1e-5;
        for _ in 0..100_000 {
            v += dt * g.rack_accel(y, v, 0.6);
            y += dt * v;
            max_y = max_y.max(y);
        }
        let overshoot = (max_y - 0.6) / 0.6;
        assert!((y - 0.6).abs() < 1e-9, "{y}");
        assert!(
            (overshoot - (-std::f64::consts::PI * 0.7 / (1.0 - 0.49_f64).sqrt()).exp()).abs() < 2e-3,
            "{overshoot}"
        );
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
