//! Exhaust smoke (physics.md §11 \[F\]).
//!
//! Bosch smoke number from the cycle-mean trapped air/fuel ratio with an exponential
//! fit, and the AVL 415 conversion of filter smoke number to soot concentration.

use super::{soft_ceil, soft_floor};
use crate::scalar::Scalar;

/// Exponential smoke correlation `BSN = s1 exp(−s2 AFR)`, clamped to \[0, bsn_max\].
///
/// **Calibration constants** \[F\]: no NTUA correlation was found; the defaults s1 = 50,
/// s2 = 0.16 are physics.md's suggested start (BSN ≈ 4.5 at AFR 15, 3.3 at 17, 1.5 at 22,
/// 0.08 at 40). Fit them to measured steady-state smoke. bsn_max = 10 (top of the Bosch
/// scale); the upper clamp is C¹ with half-width `clamp_band` = 0.05 BSN.
#[derive(Clone, Debug)]
pub struct SmokeParams {
    /// Prefactor s1 \[BSN\].
    pub s1: f64,
    /// Exponent s2 \[-\] (per unit AFR).
    pub s2: f64,
    /// Upper limit of the scale \[BSN\].
    pub bsn_max: f64,
    /// Half-width of the smooth clamp \[BSN\].
    pub clamp_band: f64,
}

impl Default for SmokeParams {
    fn default() -> Self {
        Self { s1: 50.0, s2: 0.16, bsn_max: 10.0, clamp_band: 0.05 }
    }
}

impl SmokeParams {
    /// Bosch smoke number `BSN = clamp(s1 exp(−s2 AFR), 0, bsn_max)` \[-\], AFR the
    /// cycle-mean trapped air/fuel mass ratio \[-\] (physics.md §11 \[F\]). AFR is floored at
    /// 0 before the exponential, so any finite input gives a finite result.
    pub fn bsn<S: Scalar>(&self, afr: S) -> S {
        let afr = soft_floor(afr, 0.0, 0.0);
        let raw = (afr * (-self.s2)).exp() * self.s1;
        // exp > 0, so the lower bound 0 holds by construction; only the top is clamped
        // (a soft floor at 0 would lift small smoke numbers off their true value).
        soft_ceil(raw, self.bsn_max, self.clamp_band)
    }
}

/// Bosch smoke number with the given parameters; see [`SmokeParams::bsn`].
pub fn bosch_smoke_number<S: Scalar>(afr: S, params: &SmokeParams) -> S {
    params.bsn(afr)
}

/// AVL 415 soot concentration `C [mg/m³] = (4.95/0.405) FSN exp(0.38 FSN)`, returned in
/// kg/m³ (physics.md §11 \[L\]); FSN \[-\] ≈ BSN for FSN < ~8. FSN is floored at 0.
pub fn soot_concentration_kg_m3<S: Scalar>(fsn: S) -> S {
    let f = soft_floor(fsn, 0.0, 0.0);
    f * (f * 0.38).exp() * (4.95 / 0.405 * 1e-6)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;

    #[test]
    fn physics_md_values() {
        let s = SmokeParams::default();
        for (afr, want, tol) in [(15.0, 4.5, 0.05), (17.0, 3.3, 0.05), (22.0, 1.5, 0.05), (40.0, 0.08, 0.005)] {
            let b: f64 = s.bsn(afr);
            assert!((b - want).abs() < tol, "AFR {afr}: {b}");
        }
        let b: f64 = bosch_smoke_number(15.0, &s);
        assert!((b - 50.0 * (-2.4_f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn clamped_to_scale() {
        let s = SmokeParams::default();
        assert_eq!(s.bsn(0.0_f64), 10.0);
        assert_eq!(s.bsn(-1e6_f64), 10.0);
        assert!(s.bsn(1e6_f64) >= 0.0);
        assert!(s.bsn(1e6_f64) < 1e-6);
        let d = s.bsn(Dual64::new(-1e300, 1.0));
        assert!(d.re == 10.0 && d.eps == 0.0);
        // monotone decreasing in AFR
        let mut prev = f64::INFINITY;
        for i in 0..200 {
            let b = s.bsn(i as f64 * 0.5);
            assert!(b <= prev);
            prev = b;
        }
    }

    #[test]
    fn soot_conversion() {
        let c = soot_concentration_kg_m3(1.0_f64);
        assert!((c - 4.95 / 0.405 * 0.38_f64.exp() * 1e-6).abs() < 1e-15);
        assert_eq!(soot_concentration_kg_m3(-1.0_f64), 0.0);
    }
}
