//! Dynamometer load (physics.md §10.3): the hydraulic brake's torque law and fill lag as the
//! engine integrates them, and the full-load torque curve that defines "load %".
//!
//! The load state L is the brake's fill as a fraction of the full-load torque at the
//! transient's reference speed ω_ref (the scenario's initial speed): L = 0.75 is "75 % load".
//! At a fixed fill a hydraulic brake's torque grows as ω^s (s = 2), so when the engine droops
//! the brake asks for less than L times the full-load torque (README, *Validation*).

use super::{OPPOSING_TORQUE_SIGN_WIDTH_RAD_S, interp1, pow_pos, smooth_sign};
use crate::scalar::Scalar;

/// The brake's constants (model file `brake`).
#[derive(Clone, Debug)]
pub struct BrakeParams {
    /// Constant torque C1 \[N m\].
    pub c1: f64,
    /// Speed exponent s \[-\] (2 for a hydraulic brake).
    pub exponent: f64,
    /// Fill time constant τ_fill \[s\].
    pub tau_fill: f64,
    /// Full-load torque curve: speeds \[rad/s\], increasing.
    pub fl_omega: Vec<f64>,
    /// Full-load torque at those speeds \[N m\].
    pub fl_torque: Vec<f64>,
}

impl BrakeParams {
    /// Brake torque `T_L = sgn(ω) (C1 + L T_ref |ω/ω_ref|^s)` \[N m\] (physics.md §10.3 \[L\]:
    /// the hydraulic dynamometer's T = C1 + k ω^s, with the fill coefficient k written as
    /// L T_ref/ω_ref^s). L the fill \[-\], ω \[rad/s\], T_ref the full-load torque at ω_ref
    /// \[N m\], ω_ref \[rad/s\]. A brake only absorbs power (T_L ω ≥ 0): the torque is odd in
    /// ω, so a stalling engine is not driven backwards by C1, and C1's sign is smoothed over
    /// ±[`OPPOSING_TORQUE_SIGN_WIDTH_RAD_S`] (relative change 8e-6 at 1180 rpm) for the implicit solver.
    pub fn torque<S: Scalar>(&self, load: S, omega: S, t_ref: f64, omega_ref: f64) -> S {
        let x = omega / omega_ref;
        // pow_pos is 0 at and below 0: the difference is sgn(x)|x|^s, exactly x^s for x > 0.
        let ratio = pow_pos(x, self.exponent) - pow_pos(-x, self.exponent);
        let c1 =
            if self.c1 == 0.0 { S::zero() } else { smooth_sign(omega, OPPOSING_TORQUE_SIGN_WIDTH_RAD_S) * self.c1 };
        load * ratio * t_ref + c1
    }

    /// Fill lag `dL/dt = (L_cmd − L)/τ_fill` \[1/s\] (physics.md §10.3: the brake follows
    /// its lever with a first-order lag). L, L_cmd \[-\] (the lever's load demand / 100).
    pub fn fill_rate<S: Scalar>(&self, load: S, load_cmd: f64) -> S {
        (-load + load_cmd) / self.tau_fill
    }

    /// Full-load torque at ω \[N m\], linear between the curve's points and held beyond its
    /// ends; ω \[rad/s\]. "Load %" is a fraction of it at the transient's initial speed.
    pub fn full_load_torque(&self, omega: f64) -> f64 {
        interp1(&self.fl_omega, &self.fl_torque, omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;

    fn brake() -> BrakeParams {
        BrakeParams {
            c1: 20.0,
            exponent: 2.0,
            tau_fill: 3.0,
            fl_omega: vec![100.0, 130.0, 160.0],
            fl_torque: vec![1400.0, 1520.0, 1500.0],
        }
    }

    #[test]
    fn torque_scales_with_the_fill_and_as_omega_to_the_s() {
        let b = brake();
        let (t_ref, w_ref) = (1520.0, 123.6);
        // At the reference speed: C1 + L T_ref (C1 times its smoothed sign w/sqrt(w² + ε²)).
        let c1 = |w: f64| 20.0 * w / (w * w + OPPOSING_TORQUE_SIGN_WIDTH_RAD_S.powi(2)).sqrt();
        let t: f64 = b.torque(0.75, w_ref, t_ref, w_ref);
        assert!((t - (c1(w_ref) + 0.75 * 1520.0)).abs() < 1e-9, "{t}");
        // ω² law: 5 % droop leaves 0.95² of the speed term.
        let t95: f64 = b.torque(0.75, 0.95 * w_ref, t_ref, w_ref);
        assert!((t95 - (c1(0.95 * w_ref) + 0.75 * 1520.0 * 0.9025)).abs() < 1e-9, "{t95}");
        // An empty brake leaves C1 only (its smoothed sign 1 − 8e-6 at 1180 rpm).
        assert!((b.torque(0.0_f64, w_ref, t_ref, w_ref) - 20.0).abs() < 20.0 * 1e-5);
        // A stopped engine feels no brake torque, a reversed one the mirrored torque: the
        // brake only absorbs power (T ω ≥ 0).
        assert_eq!(b.torque(0.75_f64, 0.0, t_ref, w_ref), 0.0);
        for w in [-200.0, -10.0, -0.1, 0.1, 10.0, 200.0] {
            let (fwd, back): (f64, f64) = (b.torque(0.75, w, t_ref, w_ref), b.torque(0.75, -w, t_ref, w_ref));
            assert_eq!(fwd, -back, "odd in ω at {w}");
            assert!(fwd * w > 0.0, "absorbs power at {w}: {fwd}");
        }
        // Exact derivatives: ∂T/∂ω = s L T_ref ω^(s−1)/ω_ref^s + C1 ε²/(ω² + ε²)^(3/2),
        // ∂T/∂L = T_ref (ω/ω_ref)^s.
        let w = 110.0;
        let dw = b.torque(Dual64::from(0.5), Dual64::new(w, 1.0), t_ref, w_ref).eps;
        let eps2 = OPPOSING_TORQUE_SIGN_WIDTH_RAD_S.powi(2);
        let dc1 = 20.0 * eps2 / (w * w + eps2).powf(1.5);
        assert!((dw - 2.0 * 0.5 * t_ref * w / (w_ref * w_ref) - dc1).abs() < 1e-9 * dw.abs(), "{dw}");
        let dl = b.torque(Dual64::new(0.5, 1.0), Dual64::from(w), t_ref, w_ref).eps;
        assert!((dl - t_ref * (w / w_ref).powi(2)).abs() < 1e-9 * dl, "{dl}");
    }

    #[test]
    fn fill_follows_a_step_demand_with_its_time_constant() {
        let b = brake();
        assert_eq!(b.fill_rate(0.1_f64, 0.75), (0.75 - 0.1) / 3.0);
        assert_eq!(b.fill_rate(0.75_f64, 0.75), 0.0);
        // Integrated (RK4, 1 ms) from 10 % after a step to 75 %: after one τ the fill has
        // covered 1 − 1/e of the step, after five τ all but e⁻⁵.
        let (mut l, dt) = (0.1_f64, 1e-3);
        let mut t = 0.0;
        let f = |l: f64| b.fill_rate(l, 0.75);
        let mut at_tau = f64::NAN;
        while t < 5.0 * b.tau_fill - 1e-9 {
            let (k1, k2) = (f(l), f(l + 0.5 * dt * f(l)));
            let k3 = f(l + 0.5 * dt * k2);
            let k4 = f(l + dt * k3);
            l += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            t += dt;
            if (t - b.tau_fill).abs() < 0.5 * dt {
                at_tau = l;
            }
        }
        let step = 0.75 - 0.1;
        assert!((at_tau - (0.1 + step * (1.0 - (-1.0_f64).exp()))).abs() < 1e-9, "{at_tau}");
        assert!((l - (0.75 - step * (-5.0_f64).exp())).abs() < 1e-9, "{l}");
    }

    #[test]
    fn full_load_curve_is_linear_between_points_and_held_at_its_ends() {
        let b = brake();
        assert_eq!(b.full_load_torque(130.0), 1520.0);
        assert!((b.full_load_torque(115.0) - 1460.0).abs() < 1e-9);
        assert!((b.full_load_torque(145.0) - 1510.0).abs() < 1e-9);
        assert_eq!(b.full_load_torque(50.0), 1400.0);
        assert_eq!(b.full_load_torque(300.0), 1500.0);
    }
}
