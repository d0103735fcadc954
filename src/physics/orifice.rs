//! Compressible isentropic orifice flow with reverse flow and a regularised
//! near-zero-pressure-difference branch (Heywood 1988 App. C, eqs. C.8–C.9; physics.md §3.1, §3.3).

use crate::scalar::{Scalar, c};

/// Upstream (donor) stagnation state of a flow.
#[derive(Clone, Copy, Debug)]
pub struct Donor<S> {
    /// Pressure \[Pa\].
    pub p: S,
    /// Temperature \[K\].
    pub t: S,
    /// Gas constant \[J/kg/K\].
    pub r: S,
    /// Ratio of specific heats.
    pub gamma: S,
}

/// Pressure ratio above which the flow law is replaced by a linear one, so that dṁ/dΔp stays
/// finite as Δp → 0 (physics.md §3.3 option 3). At 0.995 the replaced branch carries below
/// about 0.5 % of a typical valve flow.
pub const PR_LINEAR: f64 = 0.995;

/// Mass flux function ṁ/(C_d A) for flow from `up` to a downstream static pressure `p_down`
/// with `p_down ≤ up.p` [kg/s/m²]:
///
/// unchoked: `p0/sqrt(R T0) · pr^(1/γ) · sqrt(2γ/(γ−1) · (1 − pr^((γ−1)/γ)))`,
/// choked (pr ≤ (2/(γ+1))^(γ/(γ−1))): `p0/sqrt(R T0) · sqrt(γ) (2/(γ+1))^((γ+1)/(2(γ−1)))`,
/// and for pr > [`PR_LINEAR`] the unchoked value at PR_LINEAR scaled by (1 − pr)/(1 − PR_LINEAR).
/// pr = p_down/p0, `p_down` \[Pa\], donor state in SI (Heywood 1988 App. C eqs. C.8–C.9;
/// physics.md §3.1, linear branch §3.3 option 3).
pub fn mass_flux_forward<S: Scalar>(up: &Donor<S>, p_down: S) -> S {
    let g = up.gamma;
    let pr = p_down / up.p;
    let base = up.p / (up.r * up.t).sqrt();
    // pr^(1/γ), and pr^((γ−1)/γ) = pr / pr^(1/γ): one power instead of two. The flow is
    // choked where pr ≤ (2/(γ+1))^(γ/(γ−1)), that is where pr^((γ−1)/γ) ≤ 2/(γ+1): the
    // same test without a third power (it only chooses the branch: real parts suffice).
    // pr = 0 gives 0/0 = NaN here: choked, as before.
    let unchoked = |pr: S, a: S| -> S {
        let inner = (-(pr / a) + 1.0) * (g * 2.0 / (g - 1.0));
        a * inner.sqrt()
    };
    let a = (pr.ln() / g).exp();
    let ratio = (pr / a).re();
    let psi = if ratio.is_nan() || ratio <= 2.0 / (g.re() + 1.0) {
        g.sqrt() * ((g + 1.0).recip() * 2.0).powd((g + 1.0) / ((g - 1.0) * 2.0))
    } else if pr.re() < PR_LINEAR {
        unchoked(pr, a)
    } else {
        let pl = c::<S>(PR_LINEAR);
        unchoked(pl, (pl.ln() / g).exp()) * (-pr + 1.0) / (1.0 - PR_LINEAR)
    };
    base * psi
}

/// Signed mass flow from side `a` to side `b` through effective area `cda` = C_d·A \[m²\]
/// [kg/s]: positive from a to b. The donor is the higher-pressure side (reverse flow):
/// `ṁ = sign(p_a − p_b) · C_d A · Φ(donor, p_downstream)`, Φ = [`mass_flux_forward`]
/// (physics.md §3.1). Returns the flow and whether `a` was the donor.
pub fn orifice_flow<S: Scalar>(cda: S, a: &Donor<S>, b: &Donor<S>) -> (S, bool) {
    if a.p.re() >= b.p.re() {
        (cda * mass_flux_forward(a, b.p), true)
    } else {
        (-(cda * mass_flux_forward(b, a.p)), false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;

    fn air(p: f64, t: f64) -> Donor<f64> {
        Donor { p, t, r: 287.0, gamma: 1.4 }
    }

    #[test]
    fn choked_flux_function_is_0_6847() {
        let up = air(2e5, 300.0);
        let f = mass_flux_forward(&up, 0.5e5);
        let expect = 2e5 / (287.0_f64 * 300.0).sqrt() * 0.6847;
        assert!((f / expect - 1.0).abs() < 1e-4);
    }

    #[test]
    fn continuous_at_critical_ratio_and_linear_switch() {
        let up = air(1e5, 300.0);
        let pc = (2.0_f64 / 2.4).powf(1.4 / 0.4);
        let a = mass_flux_forward(&up, 1e5 * (pc - 1e-9));
        let b = mass_flux_forward(&up, 1e5 * (pc + 1e-9));
        assert!((a - b).abs() / a < 1e-6);
        let a = mass_flux_forward(&up, 1e5 * (PR_LINEAR - 1e-12));
        let b = mass_flux_forward(&up, 1e5 * (PR_LINEAR + 1e-12));
        assert!((a - b).abs() / a < 1e-6);
        assert!(mass_flux_forward(&up, 1e5).abs() < 1e-12);
    }

    #[test]
    fn choked_exactly_below_the_critical_ratio_and_at_zero_back_pressure() {
        // The branch is chosen by pr^((γ−1)/γ) ≤ 2/(γ+1), not by pr ≤ pr_crit: the two must
        // agree, so the flux is the choked constant just below pr_crit and rises above it
        // (it decreases with pr on the unchoked branch), and p_down = 0 is choked, finite.
        let up = air(1e5, 300.0);
        let pc = (2.0_f64 / 2.4).powf(1.4 / 0.4);
        let choked = mass_flux_forward(&up, 0.0);
        assert!(choked.is_finite() && choked > 0.0, "{choked}");
        assert_eq!(mass_flux_forward(&up, 1e5 * pc * (1.0 - 1e-6)), choked);
        assert_eq!(mass_flux_forward(&up, 1e5 * 0.1), choked);
        let above = mass_flux_forward(&up, 1e5 * pc * (1.0 + 1e-6));
        assert!(above != choked && (above / choked - 1.0).abs() < 1e-9, "{above} vs {choked}");
    }

    #[test]
    fn antisymmetric_under_swap() {
        let a = air(1.2e5, 350.0);
        let b = air(1.0e5, 350.0);
        let (f1, _) = orifice_flow(1e-4, &a, &b);
        let (f2, _) = orifice_flow(1e-4, &b, &a);
        assert!((f1 + f2).abs() < 1e-15);
        assert!(f1 > 0.0);
    }

    #[test]
    fn derivative_is_finite_at_zero_pressure_difference() {
        let a = Donor {
            p: Dual64::new(1e5, 1.0),
            t: Dual64::from(300.0),
            r: Dual64::from(287.0),
            gamma: Dual64::from(1.4),
        };
        let b =
            Donor { p: Dual64::from(1e5), t: Dual64::from(300.0), r: Dual64::from(287.0), gamma: Dual64::from(1.4) };
        let (f, _) = orifice_flow(Dual64::from(1e-4), &a, &b);
        assert!(f.eps.is_finite() && f.eps > 0.0);
    }
}
