//! Poppet-valve lift and flow area (physics.md §3.2).

use crate::scalar::Scalar;

/// One valve set of a cylinder \[SI\].
#[derive(Clone, Debug)]
pub struct ValveGeometry {
    /// Valve head diameter \[m\].
    pub diameter: f64,
    /// Maximum lift \[m\].
    pub max_lift: f64,
    /// Discharge coefficient on the curtain area.
    pub cd: f64,
    /// Number of valves of this kind per cylinder.
    pub count: usize,
    /// Open period \[rad of crank angle\].
    pub duration: f64,
}

impl ValveGeometry {
    /// Harmonic lift L(ξ) = L_max sin²(πξ), ξ = (θ − θ_open)/duration ∈ \[0, 1\], zero outside \[m\].
    /// Zero slope at opening and closing (no cam data exist for the MWM; physics.md §3.2).
    /// `since_open` θ − θ_open \[rad of crank angle\].
    pub fn lift<S: Scalar>(&self, since_open: S) -> S {
        let xi = since_open / self.duration;
        if xi.re() <= 0.0 || xi.re() >= 1.0 {
            return S::zero();
        }
        let s = (xi * std::f64::consts::PI).sin();
        s * s * self.max_lift
    }
    /// Effective flow area C_d·n·π D L (curtain area) \[m²\], limited by the port area
    /// πD²/4 per valve, which the curtain reaches at L = D/4; `since_open` [rad of crank
    /// angle]. Curtain reference area and port limit: physics.md §3.2 (the port limit here
    /// takes the head diameter D and no stem instead of (π/4)(D_p² − D_s²); the blend of
    /// the two areas is a smooth minimum, numerical regularisation, not physics).
    pub fn effective_area<S: Scalar>(&self, since_open: S) -> S {
        let l = self.lift(since_open);
        let curtain = l * (std::f64::consts::PI * self.diameter);
        let port = std::f64::consts::PI / 4.0 * self.diameter * self.diameter;
        // a·b/(a⁴ + b⁴)^(1/4): a smooth minimum that is exactly 0 at zero lift, so a closed
        // valve never leaks, and keeps the Jacobian continuous where curtain meets port area.
        let r = curtain / port;
        let a = r / (r.powi(4) + 1.0).sqrt().sqrt() * port;
        a * (self.cd * self.count as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lift_is_zero_outside_and_peaks_in_middle() {
        let v = ValveGeometry { diameter: 0.06, max_lift: 0.014, cd: 0.6, count: 1, duration: 5.0 };
        assert_eq!(v.lift(-0.1_f64), 0.0);
        assert_eq!(v.lift(5.1_f64), 0.0);
        assert!((v.lift(2.5_f64) - 0.014).abs() < 1e-15);
        assert!(v.effective_area(2.5_f64) > 0.0);
    }
}
