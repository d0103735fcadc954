//! Combustion in one cylinder: ignition delay as an integral, then Whitehouse–Way
//! (preparation + reaction) or Watson double-Wiebe burning (physics.md §5).
//!
//! In an IDI engine all fuel is injected into the prechamber. Burning starts there; as the
//! prechamber's oxygen is used up the burning moves to the main chamber (the jet of
//! burning prechamber gas): the share burned in the prechamber is its oxygen mass fraction
//! relative to fresh air, and the reaction sees the share-weighted O2 partial pressure and
//! temperature of both chambers. This is the "single combustion law with the fuel burned
//! split by where the oxygen is" of physics.md §2.3.

use super::build::{CombustionModel, Engine};
use super::events::CylModes;
use super::layout::cyl;
use super::rhs::Gas;
use crate::physics::combustion::oxygen_partial_pressure;
use crate::physics::soft_clamp;
use crate::scalar::Scalar;

/// Rates of one cylinder's combustion states.
pub struct CombustionRates<S> {
    /// Fuel preparation rate [kg/s].
    pub prep: S,
    /// Fuel burn rate [kg/s].
    pub burn: S,
    /// Ignition-delay integral rate [1/s].
    pub ign_rate: S,
    /// Rate of the crank angle since ignition [rad/s].
    pub burn_angle_rate: S,
    /// Share of the burn in the prechamber [-] (0 for DI).
    pub pc_share: S,
    /// Radiation weight: 1 after ignition, 0 before [-].
    pub radiation_gate: S,
}

impl Engine {
    /// O2 partial pressure of a gas [Pa].
    fn p_o2<S: Scalar>(&self, g: &Gas<S>) -> S {
        let y = self.gas.mass_fractions(g.x);
        oxygen_partial_pressure(g.p, y[0], self.gas.molar_mass(g.x))
    }

    /// Combustion rates of cylinder block `yc` (its `cyl.*` states) with modes `m`; `zone`
    /// is where the fuel is injected (prechamber, or the main chamber for DI); ω [rad/s].
    /// Rates as on [`CombustionRates`] ([kg/s], [1/s], [rad/s]). Laws: the Livengood–Wu
    /// delay integral of the selected correlation (physics.md §5.3) at the zone's p and T,
    /// with S̄p = ω S/π and the trapped φ = m_f,cyc/(F_st m); then Whitehouse–Way P and R
    /// (physics.md §5.1: P at the zone's p_O2, R at the share-weighted p_O2 and T of both
    /// chambers, the IDI split of the module docs, physics.md §2.3) or the Watson
    /// double-Wiebe rate ṁ_b = m_f,cyc (ω/Δθ_comb) d(m_b/m_f)/dτ (physics.md §5.2).
    pub fn combustion_rates<S: Scalar>(
        &self,
        yc: &[S],
        m: &CylModes,
        zone: &Gas<S>,
        mc: &Gas<S>,
        omega: S,
    ) -> CombustionRates<S> {
        let mean_piston_speed = omega * (self.geom.stroke / std::f64::consts::PI);
        // Overall trapped equivalence ratio of the cycle (for the correlations that use it).
        let trapped = mc.m.re() + if self.idi { zone.m.re() } else { 0.0 };
        let phi_zone = S::from(m.fuel_cycle / (trapped * self.gas.f_stoich()).max(1e-12));
        // Livengood–Wu integral from SOI, at the injection zone's p and T, until ignition
        // (the integral reaching 1 is an event: `Modes::event_function`).
        let ign_rate = if m.ign_active {
            self.ignition.livengood_wu_rate(zone.p, zone.t, phi_zone, mean_piston_speed, omega)
        } else {
            S::zero()
        };
        let gate = if m.burning { S::one() } else { S::zero() };
        // Where the burning happens (IDI): by the prechamber's oxygen left. Only needed while
        // burning (every rate that uses it is gated): skipped otherwise. The sparsity probe
        // runs with every cylinder burning (`Modes::all_on`), so its couplings are in the
        // pattern.
        let y_air = self.gas.air_mass_fractions()[0];
        let (share, p_o2, t_burn) = if !m.burning {
            (S::zero(), S::zero(), S::zero())
        } else if self.idi {
            let s = soft_clamp(self.gas.mass_fractions(zone.x)[0] / y_air, 0.0, 1.0, 0.02);
            let po = self.p_o2(zone) * s + self.p_o2(mc) * (S::one() - s);
            (s, po, zone.t * s + mc.t * (S::one() - s))
        } else {
            (S::zero(), self.p_o2(mc), mc.t)
        };
        let injected = yc[cyl::F_INJ];
        let prepared = yc[cyl::F_PREP];
        let burned = yc[cyl::F_BURN];
        match self.combustion {
            CombustionModel::WhitehouseWay => {
                let ww = &self.ww;
                let m_i = injected - m.inj_at_soi;
                let m_u = injected - prepared;
                let m_pu = prepared - burned;
                let prep = ww.preparation_rate(m_i, m_u, self.p_o2(zone), S::one());
                let burn = if m.burning { ww.reaction_rate(m_pu, p_o2, t_burn, omega) } else { S::zero() };
                CombustionRates {
                    prep,
                    burn,
                    ign_rate,
                    burn_angle_rate: S::zero(),
                    pc_share: share,
                    radiation_gate: gate,
                }
            }
            CombustionModel::Watson => {
                // Crank angle since ignition drives τ; the delay is the angle from SOI to
                // ignition (θ − θ_SOI − angle since ignition) over ω.
                let ww = &self.watson;
                let angle = yc[cyl::BURN_ANGLE];
                let dur = ww.duration_deg.to_radians();
                let tau = angle / dur;
                let tau_id = self.ignition.tau_s(zone.p, zone.t, phi_zone, mean_piston_speed, omega);
                let shape = ww.shape(phi_zone, tau_id, omega);
                let frac_rate = crate::physics::combustion::burn_rate_fraction(tau, &shape) * omega / dur;
                let burn = frac_rate * m.fuel_cycle * gate;
                CombustionRates {
                    prep: burn,
                    burn,
                    ign_rate,
                    burn_angle_rate: omega * gate,
                    pc_share: share,
                    radiation_gate: gate,
                }
            }
        }
    }
}
