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
use crate::physics::combustion::{WiebeShape, oxygen_partial_pressure};
use crate::physics::soft_clamp;
use crate::scalar::Scalar;

/// Rates of one cylinder's combustion states.
pub struct CombustionRates<S> {
    /// Fuel preparation rate \[kg/s\].
    pub prep: S,
    /// Fuel burn rate \[kg/s\].
    pub burn: S,
    /// Ignition-delay integral rate \[1/s\].
    pub ign_rate: S,
    /// Rate of the crank angle since ignition \[rad/s\].
    pub burn_angle_rate: S,
    /// Share of the burn in the prechamber \[-\] (0 for DI).
    pub pc_share: S,
    /// Radiation weight: 1 after ignition, 0 before \[-\].
    pub radiation_gate: S,
}

impl Engine {
    /// Trapped equivalence ratio of a cycle `φ = m_f,cyc/(F_st (m_mc + m_pc))` \[-\] (physics.md
    /// §5.2–5.3: the correlations' φ), masses \[kg\]; `m_pc` 0 for DI.
    pub fn trapped_phi(&self, m_mc: f64, m_pc: f64, fuel_cycle: f64) -> f64 {
        fuel_cycle / ((m_mc + m_pc) * self.gas.f_stoich()).max(1e-12)
    }

    /// Watson double-Wiebe shape of cylinder `c`'s burn at its ignition: the constants of
    /// [`crate::physics::combustion::WatsonWiebe::shape`] (Watson et al. 1980; physics.md
    /// §5.2) at the measured delay τ_id = Δθ_id/ω \[s\] (`delay_angle` \[rad\] from SOI to
    /// ignition), the trapped φ of `fuel_cycle` \[kg\] and the state `y` (ω \[rad/s\], chamber
    /// masses \[kg\]).
    pub fn watson_shape_at_ignition(&self, c: usize, y: &[f64], delay_angle: f64, fuel_cycle: f64) -> WiebeShape<f64> {
        let l = &self.layout;
        let o = l.cyl[c];
        let omega = y[l.crank + super::layout::crank::OMEGA];
        let m_pc = if self.idi { y[o + cyl::PC + super::layout::vol::M] } else { 0.0 };
        let phi = self.trapped_phi(y[o + cyl::MC + super::layout::vol::M], m_pc, fuel_cycle);
        self.watson.shape(phi, delay_angle.max(0.0) / omega.max(1e-3), omega)
    }

    /// O2 partial pressure of a gas \[Pa\].
    fn p_o2<S: Scalar>(&self, g: &Gas<S>) -> S {
        let y = self.gas.mass_fractions(g.x);
        oxygen_partial_pressure(g.p, y[0], self.gas.molar_mass(g.x))
    }

    /// Combustion rates of cylinder block `yc` (its `cyl.*` states) with modes `m`; `zone`
    /// is where the fuel is injected (prechamber, or the main chamber for DI); ω \[rad/s\].
    /// Rates as on [`CombustionRates`] (\[kg/s\], \[1/s\], \[rad/s\]). Laws: the Livengood–Wu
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
        let phi_zone = S::from(self.trapped_phi(mc.m.re(), if self.idi { zone.m.re() } else { 0.0 }, m.fuel_cycle));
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
                let prep = ww.preparation_rate(m_i, m_u, self.p_o2(zone), S::from(m.k_prep_factor));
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
                // The crank angle since ignition drives τ; the shape was fixed at ignition
                // (`Modes::fire`), so the burn follows one double-Wiebe curve per cycle.
                let dur = self.watson.duration_deg.to_radians();
                let tau = yc[cyl::BURN_ANGLE] / dur;
                let frac_rate = match &m.wiebe {
                    Some(w) => crate::physics::combustion::burn_rate_fraction(tau, &w.to_scalar()) * omega / dur,
                    None => S::zero(),
                };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{default_model, default_scenario};
    use crate::engine::events::{EventKind, Modes};
    use crate::engine::layout::{crank, vol};
    use crate::physics::combustion::burned_fraction;

    /// The Watson burn follows one double-Wiebe curve per cycle: its shape is fixed at the
    /// ignition event from the measured delay and the trapped φ, the rate does not move with
    /// the chamber state afterwards (it did when the shape was re-evaluated from the
    /// instantaneous delay correlation at every call), and the rate integrates to the
    /// burned fraction of that shape.
    #[test]
    fn watson_shape_is_fixed_at_ignition_and_its_rate_integrates_to_the_burned_fraction() {
        let mut model = default_model();
        model.combustion.model = "watson".into();
        let sim = crate::sim::Simulation::new(&model, &default_scenario(), None).unwrap();
        let e = &sim.engine;
        let mut y = sim.initial_guess();
        let th0 = y[e.layout.crank];
        let mut modes = Modes::new(e, th0);
        let (c, o) = (0, e.layout.cyl[0]);
        modes.fire(e, c, EventKind::Soi, th0, &mut y);
        let fuel = modes.cyl[c].fuel_cycle;
        assert!(fuel > 0.0 && modes.cyl[c].wiebe.is_none());
        let delay = 6.0_f64.to_radians();
        modes.fire(e, c, EventKind::Ign, th0 + delay, &mut y);
        let m = &modes.cyl[c];
        let omega = y[e.layout.crank + crank::OMEGA];
        let phi = e.trapped_phi(y[o + cyl::MC + vol::M], y[o + cyl::PC + vol::M], fuel);
        // The delay the event sees: the angle between the two events, as the modes stored it.
        let shape = e.watson.shape(phi, ((th0 + delay) - th0) / omega, omega);
        assert_eq!(m.wiebe, Some(shape));

        let mc = e.gas_state(&y[o + cyl::MC..], e.main_volume(c, th0 + delay));
        let pc = e.gas_state(&y[o + cyl::PC..], e.v_pc);
        let mut hot = y.clone();
        hot[o + cyl::PC + vol::U] *= 1.3;
        let pc_hot = e.gas_state(&hot[o + cyl::PC..], e.v_pc);
        let dur = e.watson.duration_deg.to_radians();
        let rate = |tau: f64, zone: &Gas<f64>| {
            let mut yc = y[o..].to_vec();
            yc[cyl::BURN_ANGLE] = tau * dur;
            e.combustion_rates(&yc, m, zone, &mc, omega).burn
        };
        assert!(rate(0.05, &pc) > 0.0);
        assert_eq!(rate(0.05, &pc), rate(0.05, &pc_hot), "the burn follows the chamber state");

        // ∫ ṁ_b dt = m_f,cyc · burned_fraction(τ_end), dt = Δθ_comb dτ/ω (Simpson in τ; the
        // diffusion term's τ^(K4−1) singularity at 0 is integrable and limits the accuracy).
        let (n, tau_end) = (20_000, 1.2);
        let h = tau_end / n as f64;
        let mut sum = rate(0.0, &pc) + rate(tau_end, &pc);
        for k in 1..n {
            sum += rate(k as f64 * h, &pc) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        let burned = sum * h / 3.0 * dur / omega;
        let expected = fuel * burned_fraction(tau_end, &shape);
        println!("Watson burn: ∫ rate dt {burned:.6e} kg, m_f burned_fraction {expected:.6e} kg");
        assert!((burned - expected).abs() < 2e-3 * expected, "{burned} vs {expected}");
    }
}
