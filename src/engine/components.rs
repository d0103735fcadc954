//! Stateless component laws of the engine network: compressor, aftercooler, turbine,
//! injection and pump, walls, friction, governor and brake. Each reads gas states and
//! parameters and returns flows or torques; none owns a state.

use super::Environment;
use super::build::{Engine, Friction, HeatModel, Wall};
use super::combustion::CombustionRates;
use super::events::CylModes;
use super::events::Modes;
use super::rhs::Gas;
use crate::config::model::FrictionCfg;
use crate::error::{ConfigError, Issue};
use crate::physics::friction::{FmepReference, RezekaHenein, fmep_to_mean_torque};
use crate::physics::heat_transfer::{WoschniPhase, WoschniReference, wall_node_rates};
use crate::physics::kinematics::CrankGeometry;
use crate::physics::{interp1, smooth_sign, soft_clamp};
use crate::scalar::{Scalar, c, reg_root};
use crate::turbo::{ExtrapCounter, compressor_outlet_temperature};
use crate::units::{bar, rpm_to_rad_s};

use std::f64::consts::PI;

/// Heat-transfer coefficients of one cylinder.
pub struct CylinderHeat<S> {
    /// Main chamber \[W/m²/K\].
    pub h_main: S,
    /// Prechamber \[W/m²/K\] (0 for DI).
    pub h_pre: S,
    /// Radiation weight 0–1 (Annand only).
    pub radiation: S,
}

/// Compressor operating point.
pub struct CompressorFlow<S> {
    /// Mass flow into the aftercooler hot side \[kg/s\] (negative in back-flow).
    pub mdot: S,
    /// Outlet total temperature \[K\].
    pub t02: S,
}

/// Rezeka–Henein constants set so the cycle-mean fmep at the reference speed equals the
/// model's `fmep_ref_bar` (the way NTUA set them), using a representative fired
/// pressure curve (polytropic compression, n = 1.35, from 1.6 bar at BDC, plus a 40 bar
/// Gaussian bump centred 0.15 rad (8.6 °CA) after TDC: 111 bar peak; 1.5 bar in the
/// gas-exchange strokes). Method and shapes: [`RezekaHenein::calibrate_to_fmep`]
/// (physics.md §7.1); the reference oil is SAE 30 at 90 °C, `fmep_ref_bar` [bar] at
/// `reference_speed_rpm` \[rpm\], `vd_total` \[m³\].
pub fn calibrated_rezeka_henein(
    geom: &CrankGeometry,
    n_cyl: usize,
    fr: &FrictionCfg,
    angles: &super::build::EventAngles,
    vd_total: f64,
    ring_model: crate::physics::friction::RingFrictionModel,
) -> Result<RezekaHenein, ConfigError> {
    let mut rh = RezekaHenein { bore_m: geom.bore, ring_model, ..RezekaHenein::default() };
    let deg = |a: f64| a.to_degrees();
    rh.valve_train.ivo_deg = deg(angles.ivo);
    rh.valve_train.ivc_deg = deg(angles.ivc);
    rh.valve_train.evo_deg = deg(angles.evo);
    rh.valve_train.evc_deg = deg(angles.evc);
    // Reference cylinder-pressure samples over 720° (polytropic compression and expansion
    // with a combustion bump): only the friction *shape* depends on it, the level is set by
    // the target fmep.
    let n = 1440;
    let v_bdc = geom.v_clearance + geom.swept_volume();
    let p_ivc = 1.6e5;
    let p_cyl: Vec<f64> = (0..n)
        .map(|i| {
            let th = 4.0 * PI * i as f64 / n as f64;
            let th_c = if th > 2.0 * PI { th - 4.0 * PI } else { th };
            let v = geom.volume(th_c);
            let comp = p_ivc * (v_bdc / v).powf(1.35);
            let bump = 4e6 * (-((th_c - 0.15) / 0.25).powi(2)).exp();
            if th_c.abs() < PI { comp + bump } else { 1.5e5 }
        })
        .collect();
    let reference = FmepReference {
        p_cyl: &p_cyl,
        omega: rpm_to_rad_s(fr.reference_speed_rpm),
        mu_oil: crate::physics::oil::viscosity_pa_s(crate::physics::oil::OilGrade::Sae30, 363.15),
        n_cylinders: n_cyl,
        v_d_total_m3: vd_total,
        crank_radius_m: 0.5 * geom.stroke,
        conrod_length_m: geom.conrod,
        target_fmep_pa: bar(fr.fmep_ref_bar),
    };
    rh.calibrate_to_fmep(&reference).map_err(|e| ConfigError {
        file: "(model)".into(),
        issues: vec![Issue {
            path: "friction.fmep_ref_bar".into(),
            message: format!("cannot set the Rezeka–Henein constants: {e}"),
        }],
    })?;
    Ok(rh)
}

impl Wall {
    /// dT/dt of the gas-side and coolant-side nodes \[K/s\] (physics.md §6.3; equations on
    /// [`wall_node_rates`]), with the heat capacities divided by `divisor` (> 1 only in the
    /// steady-state search). `q_gas` \[W\] into the surface, node and sink temperatures \[K\].
    pub fn node_rates<S: Scalar>(&self, q_gas: S, t_wg: S, t_wc: S, t_sink: f64, divisor: f64) -> (S, S) {
        let (a, b) = wall_node_rates(q_gas, t_wg, t_wc, t_sink, &self.params);
        (a * divisor, b * divisor)
    }
}

impl Engine {
    /// Dynamic SOI relative to firing TDC \[rad\] (negative = before TDC) at speed ω \[rad/s\]:
    /// −(SOI_ref + advance·(ω − ω_ref)), SOI_ref \[rad\], advance \[rad per rad/s\]: static SOI
    /// plus a speed advance (physics.md §10.2; the linear advance law is the project's \[F\]).
    pub fn soi_local(&self, omega: f64) -> f64 {
        -(self.soi_btdc + self.soi_advance * (omega - self.soi_ref_omega))
    }

    /// Fuel per stroke m_f,cyc = f(y, ω) \[kg\] from the pump map, bilinear in rack fraction y
    /// \[-\] and speed ω \[rad/s\], clamped at the table edges (physics.md §10.2; NTUA: measured
    /// Bosch PE-P map).
    pub fn fuel_per_stroke(&self, rack: f64, omega: f64) -> f64 {
        let col: Vec<f64> = self.pump_fuel.iter().map(|row| interp1(&self.pump_omega, row, omega)).collect();
        interp1(&self.pump_rack, &col, rack).max(0.0)
    }

    /// Whitehouse–Way preparation-constant factor K/K_ref \[-\] of an injection of `fuel` \[kg\]
    /// into gas of density `rho` \[kg/m³\] (the injection chamber at SOI) at engine speed
    /// `omega` [rad/s]: NTUA's `(SMD_ref/SMD)^n` with SMD = A Δp^−0.135 ρ^0.121 V_f^0.131
    /// (Hiroyasu & Kadota; physics.md §5.1, §5.4) and Δp ∝ ω² ([`super::build::SPRAY_DP_PA`]);
    /// the fuel density cancels, so K/K_ref = (ω/ω_ref)^(0.27 n) (ρ_ref/ρ)^(0.121 n)
    /// (m_f,ref/m_f)^(0.131 n). 1 without the `spray_coupling` block or for no fuel.
    pub fn preparation_factor(&self, fuel: f64, rho: f64, omega: f64) -> f64 {
        match &self.spray {
            Some(s) if fuel > 0.0 => {
                let dp = super::build::SPRAY_DP_PA * (omega / s.omega_ref).powi(2);
                let smd = s.hk.smd_m(dp, rho, fuel / super::build::FUEL_DENSITY_KG_M3);
                crate::physics::combustion::preparation_k_factor(s.smd_ref_m, smd, s.exponent)
            }
            _ => 1.0,
        }
    }

    /// Injection duration Δθ_inj = max(Δθ_ref m_f/m_f,ref, Δθ_min) \[rad of crank\], fuel m_f
    /// \[kg\]: proportional to the fuel quantity, at least the minimum. The project's
    /// construction: a rectangular rate of fixed height per crank angle (physics.md §5.1 \[F\]:
    /// no measured needle lift).
    pub fn injection_duration(&self, fuel: f64) -> f64 {
        (self.inj_dur_ref * fuel / self.inj_fuel_ref).max(self.inj_dur_min)
    }

    /// Full-load torque \[N m\] at speed ω \[rad/s\] (defines "load %"), interpolated in the
    /// model's curve ([`crate::physics::brake::BrakeParams::full_load_torque`]).
    pub fn full_load_torque(&self, omega: f64) -> f64 {
        self.brake.full_load_torque(omega)
    }

    /// Compressor flow from the map at shaft speed ω_tc \[rad/s\] and pressure ratio `pr`,
    /// inlet p1 \[Pa\], T1 \[K\]: ṁ = ṁ_corr (p1/p_ref)/sqrt(T1/T_ref), and the outlet
    /// temperature of [`compressor_outlet_temperature`] (physics.md §9.1–9.2: T02 = T1 (1 +
    /// (PR^((γ−1)/γ) − 1)/η) for PR ≥ 1, the expansion form below); `pr` \[-\], ṁ \[kg/s\], T02
    /// \[K\]. η is softly floored at 0.3 (off-map extrapolation would otherwise heat the
    /// charge without bound), γ is that of air at T1.
    pub fn compressor_flow<S: Scalar>(
        &self,
        omega_tc: S,
        pr: S,
        p1: f64,
        t1: f64,
        counter: &ExtrapCounter,
    ) -> CompressorFlow<S> {
        let comp = &self.compressor;
        let theta = t1 / comp.t_ref();
        let n_corr = self.compressor_corrected_speed(omega_tc, t1);
        let pt = comp.compressor_point(n_corr, pr, counter);
        let mdot = pt.mdot_corr * (p1 / comp.p_ref() / theta.sqrt());
        let gamma = self.gas.gamma(c::<S>(t1), S::zero());
        let eta = crate::physics::soft_floor(pt.eta, 0.3, 0.05);
        let t02 = compressor_outlet_temperature(c::<S>(t1), pr, eta, gamma);
        CompressorFlow { mdot, t02 }
    }

    /// Aftercooler core flow from the hot side to the intake manifold \[kg/s\]:
    /// ṁ = C sqrt(ρ_up) regRoot(Δp) (quadratic loss Δp = ṁ²/(C² ρ), regularised near Δp = 0).
    /// The loss is physics.md §9.6's Δp_ac = k_ac ṁ²/ρ (C = 1/sqrt(k_ac) \[m²\]); regRoot is
    /// Modelica's (physics.md §3.3) with δ = 50 Pa. ρ \[kg/m³\], Δp \[Pa\]. Also returns whether
    /// the hot side is the donor.
    pub fn aftercooler_flow<S: Scalar>(&self, cac: &Gas<S>, im: &Gas<S>) -> (S, bool) {
        let dp = cac.p - im.p;
        let donor = dp.re() >= 0.0;
        let rho = if donor { cac.rho } else { im.rho };
        (rho.sqrt() * reg_root(dp, 50.0) * self.ac.flow_const, donor)
    }

    /// Aftercooler effectiveness ε = ε_low + (ε_ref − ε_low) ṁ/ṁ_ref \[-\], ṁ \[kg/s\]: linear in
    /// flow between the zero-flow and reference values, held within \[0, 1\] ("a function of
    /// load", 1998 paper), for T2' = T2 − ε (T2 − T_w) (physics.md §9.6).
    pub fn aftercooler_effectiveness<S: Scalar>(&self, mdot: S) -> S {
        let e = (mdot / self.ac.mdot_ref) * (self.ac.eff_ref - self.ac.eff_low) + self.ac.eff_low;
        soft_clamp(e, 0.0, 1.0, 0.01)
    }

    /// One turbine entry fed by an exhaust branch: (mass flow \[kg/s\], power \[W\]) at the
    /// branch's p03 \[Pa\], T03 \[K\], cp and γ, outlet pressure `p4` \[Pa\] and shaft
    /// speed ω_tc \[rad/s\] (physics.md §9.3; [`crate::turbo::Turbine::turbine_entry`]).
    pub fn turbine_flow<S: Scalar>(&self, g: &Gas<S>, p4: f64, omega_tc: S, counter: &ExtrapCounter) -> (S, S) {
        let tp = self.turbine.turbine_entry(g.p, g.t, c(p4), omega_tc, g.cp, g.gamma, counter);
        (tp.mdot, tp.power)
    }

    /// Heat-transfer coefficients of the main chamber and the prechamber \[W/m²/K\] and the
    /// radiation weight, by the selected correlation, times the calibration multiplier.
    /// Annand: velocity S̄p (prechamber: max(S̄p, |u_throat|)), radiation after ignition.
    /// Woschni: gas-exchange constants while a valve is open, compression constants before
    /// ignition, combustion constants after; motored pressure from this cycle's IVC state;
    /// radiation is inside Woschni's correlation. Equations and sources on
    /// [`crate::physics::heat_transfer::Annand`] (physics.md §6.1) and
    /// [`crate::physics::heat_transfer::Woschni`] (physics.md §6.2). `crank_phi` \[rad\],
    /// `v_mc` \[m³\], `mean_piston_speed` and `u_throat` \[m/s\].
    #[allow(clippy::too_many_arguments)]
    pub fn cylinder_heat_transfer<S: Scalar>(
        &self,
        modes: &Modes,
        crank_phi: S,
        m: &CylModes,
        mc: &Gas<S>,
        pc: Option<&Gas<S>>,
        v_mc: S,
        mean_piston_speed: S,
        u_throat: S,
        comb: &CombustionRates<S>,
    ) -> CylinderHeat<S> {
        let k = self.ht_multiplier;
        let k_pc = k * self.ht_pc_multiplier;
        let phi = |g: &Gas<S>| g.x / self.gas.x_stoich();
        match &self.heat_model {
            HeatModel::Annand => {
                let a = &self.annand;
                let h_main = a.h(mc.p, mc.t, mc.r, mc.cp, phi(mc), mean_piston_speed, self.geom.bore) * k;
                let h_pre = pc.map_or(S::zero(), |g| {
                    a.h_prechamber(g.p, g.t, g.r, g.cp, phi(g), mean_piston_speed, u_throat, self.pc_diameter) * k_pc
                });
                CylinderHeat { h_main, h_pre, radiation: comb.radiation_gate }
            }
            HeatModel::Woschni(w) => {
                let valve_open = if modes.valve_events_restart() {
                    m.iv_open_at.is_some() || m.ev_open_at.is_some()
                } else {
                    let ph = crank_phi.re();
                    self.valve_since_open(modes, None, ph, self.angles.ivo, self.intake.duration, ph).is_some()
                        || self.valve_since_open(modes, None, ph, self.angles.evo, self.exhaust.duration, ph).is_some()
                };
                let phase = if valve_open {
                    WoschniPhase::GasExchange
                } else if comb.radiation_gate.re() > 0.5 {
                    WoschniPhase::CombustionExpansion
                } else {
                    WoschniPhase::Compression
                };
                let [p_r, t_r, v_r] = m.ivc_ref.unwrap_or([mc.p.re(), mc.t.re(), v_mc.re()]);
                let r = WoschniReference { v_d_m3: self.geom.swept_volume(), p_r_pa: p_r, t_r_k: t_r, v_r_m3: v_r };
                let p_mot = w.motored_pressure(p_r, v_r, v_mc);
                let h_main = w.h(phase, self.geom.bore, mc.p, mc.t, mean_piston_speed, p_mot, &r) * k;
                let h_pre = pc.map_or(S::zero(), |g| {
                    w.h_prechamber(phase, self.pc_diameter, g.p, g.t, mean_piston_speed, p_mot, u_throat, &r) * k_pc
                });
                CylinderHeat { h_main, h_pre, radiation: S::zero() }
            }
        }
    }

    /// Gas-to-wall heat flow `Q̇ = h A (T_g − T_w) + c(w) A (T_g⁴ − T_w⁴)` \[W\]: Annand
    /// convection plus radiation while `radiating` w (0–1) (Annand 1963; physics.md §6.1).
    /// h \[W/(m² K)\], A \[m²\], T \[K\].
    pub fn wall_heat<S: Scalar>(&self, h: S, area: S, t_gas: S, t_wall: S, radiating: S) -> S {
        self.annand.heat_flow(h, area, t_gas, t_wall, radiating) * 1.0
    }

    /// Oil viscosity the friction sees \[Pa s\]: with the `oil_viscosity_friction` mechanism
    /// μ_ref (μ/μ_ref)^s of the scenario's oil μ, else the reference oil μ_ref of the friction
    /// constants. Constant for a run: evaluated once at set-up into `Environment::mu_friction`.
    /// μ, μ_ref \[Pa s\] (Vogel, physics.md §8). The power law in s is the project's
    /// construction (a mechanism knob: s = 0 friction blind to the oil, s = 1 the full
    /// viscosity dependence of the hydrodynamic terms of physics.md §7.1), not from a source.
    pub fn friction_viscosity_for(&self, mu_oil: f64, mu_oil_ref: f64) -> f64 {
        match self.mech.oil_viscosity_exponent {
            Some(1.0) => mu_oil,
            Some(s) => mu_oil_ref * (mu_oil / mu_oil_ref).powf(s),
            None => mu_oil_ref,
        }
    }

    /// Friction torque of one cylinder \[N m\] at its crank angle φ from firing TDC \[rad\]:
    /// Rezeka–Henein terms 1–4 (physics.md §7.1), 0 for the mean-fmep model (all of it is in
    /// [`Self::engine_friction`]). `sin_phi` = sin φ \[-\] (from the slider kinematics),
    /// ω \[rad/s\], `p_cyl` \[Pa\], `dxdth` \[m/rad\].
    pub fn cylinder_friction<S: Scalar>(
        &self,
        phi: S,
        sin_phi: S,
        omega: S,
        p_cyl: S,
        dxdth: S,
        env: &Environment,
    ) -> S {
        match &self.friction {
            Friction::RezekaHenein(rh) => {
                rh.cylinder_terms_with_sin(phi, sin_phi, omega, p_cyl, dxdth, env.mu_friction).total()
            }
            Friction::MeanFmep { .. } => S::zero(),
        }
    }

    /// Engine-level friction torque \[N m\] (auxiliaries and bearings, or the whole mean fmep)
    /// at ω \[rad/s\]. Rezeka–Henein: terms 5 + 6 (physics.md §7.1). Mean fmep:
    /// `T = fmep V_d/(4π) sgn_s(ω)`, fmep = fmep_ref + k (ω − ω_ref) \[Pa\] (definition of mean
    /// effective pressure; the fmep linear in speed is the project's simplification of the
    /// physics.md §7.4 mean-fmep approach).
    pub fn engine_friction<S: Scalar>(&self, omega: S, env: &Environment) -> S {
        match &self.friction {
            Friction::RezekaHenein(rh) => rh.engine_torque(omega, env.mu_friction),
            Friction::MeanFmep { fmep_ref, slope, omega_ref } => {
                let fmep = (omega - *omega_ref) * *slope + *fmep_ref;
                fmep_to_mean_torque(fmep, self.swept_volume_total())
                    * smooth_sign(omega, crate::physics::OPPOSING_TORQUE_SIGN_WIDTH_RAD_S)
            }
        }
    }
}

impl Engine {
    /// Whether the turbocharger maps are extrapolated at state `y` (evaluated once per
    /// accepted step by the recorder; the right-hand side's own evaluations, trial states
    /// and J·v included, are not counted). Returns the counts by kind.
    pub fn map_extrapolation_at(&self, env: &Environment, modes: &Modes, y: &[f64]) -> ExtrapCounter {
        let counter = ExtrapCounter::default();
        let l = &self.layout;
        let cac = self.gas_state(&y[l.cac..], self.v_cac);
        let p1 = self.compressor_inlet_pressure(env);
        let pr = self.compressor_pressure_ratio(&cac, p1, y, modes);
        // Only where the point lies matters here, not the flow (no map inversion).
        let n_corr = self.compressor_corrected_speed(y[l.turbo], env.t_amb);
        self.compressor.count_extrapolation(n_corr, pr, &counter);
        for b in 0..2 {
            let ex = self.gas_state(&y[l.ex[b]..], self.v_exb);
            let _ = self.turbine_flow(&ex, env.p_amb + self.tc.backpressure, y[l.turbo], &counter);
        }
        counter
    }

    /// Corrected compressor speed N_corr = ω (30/π)/sqrt(T1/T_ref) \[rpm\] from the shaft
    /// speed ω \[rad/s\] and the inlet temperature T1 \[K\] (physics.md §9.1).
    pub fn compressor_corrected_speed<S: Scalar>(&self, omega_tc: S, t1: f64) -> S {
        omega_tc * (30.0 / PI) / (t1 / self.compressor.t_ref()).sqrt()
    }

    /// Compressor inlet total pressure p01 = p_amb − Δp_filter \[Pa\] (physics.md §9.3 gives
    /// p_atm − k_f ṁ² \[F\]; here Δp_filter is a constant \[Pa\]).
    pub fn compressor_inlet_pressure(&self, env: &Environment) -> f64 {
        env.p_amb - self.tc.filter_dp
    }

    /// Pressure ratio at which the compressor map is read: the plenum ratio, corrected by
    /// the transient-compressor mechanism (1998 paper, eq. 4; physics.md §9.5 \[F\]) while the
    /// shaft accelerates: during acceleration the compressor gives a lower ratio than its
    /// steady map at the same flow, so the map is read at PR_st = PR / (1 − c ā/a_max),
    /// the inverse of PR_tr = PR_st (1 − c ā/a_max). Only acceleration counts, and only
    /// in the transient (the steady search runs the shaft with a reduced inertia). PR \[-\],
    /// p1 \[Pa\], ā the filtered shaft acceleration state \[rad/s²\].
    pub fn compressor_pressure_ratio<S: Scalar>(&self, cac: &Gas<S>, p1: f64, y: &[S], modes: &Modes) -> S {
        let pr = cac.p / p1;
        match (self.mech.transient_compressor, self.layout.turbo_accel) {
            (Some((c_tr, a_max, _)), Some(i)) if modes.transient => {
                let a = crate::physics::soft_floor(y[i], 0.0, 0.02 * a_max);
                pr / crate::physics::soft_floor(-(a * (c_tr / a_max)) + 1.0, 0.5, 0.05)
            }
            _ => pr,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::turbo::compressor_outlet_temperature;

    fn engine() -> Engine {
        Engine::embedded_for_tests()
    }

    /// A gas volume of `v` \[m³\] holding air at p \[Pa\] and T \[K\].
    fn air(e: &Engine, p: f64, t: f64, v: f64) -> Gas<f64> {
        let m = p * v / (e.gas.r_gas(0.0) * t);
        e.gas_state(&[m, 0.0, m * e.gas.u_sensible(t, 0.0)], v)
    }

    /// The default engine with NTUA's spray coupling referenced to 188.7 mg into 25.05 kg/m³
    /// (the MWM's full-load injection at 1250 rpm).
    fn engine_with_spray(n: f64) -> Engine {
        let mut m = crate::config::default_model();
        m.combustion.whitehouse_way.spray_coupling = Some(crate::config::model::SprayCouplingCfg {
            smd_exponent: n,
            reference_fuel_mg: 188.7,
            reference_density_kg_m3: 25.05,
            reference_speed_rpm: 1250.0,
        });
        Engine::build(&m, None).unwrap()
    }

    #[test]
    fn spray_coupling_scales_preparation_as_the_smd_to_the_minus_n() {
        let (m_ref, rho_ref, w_ref) = (188.7e-6, 25.05, rpm_to_rad_s(1250.0));
        // Off (the shipped model): 1 at any injection.
        assert_eq!(engine().preparation_factor(60e-6, 16.5, w_ref), 1.0);
        let e = engine_with_spray(2.5);
        // 1 at the reference injection; 1 without fuel.
        assert!((e.preparation_factor(m_ref, rho_ref, w_ref) - 1.0).abs() < 1e-12);
        assert_eq!(e.preparation_factor(0.0, rho_ref, w_ref), 1.0);
        // Elsewhere (ω/ω_ref)^(0.27 n) (ρ_ref/ρ)^(0.121 n) (m_ref/m)^(0.131 n): Hiroyasu–
        // Kadota's exponents with Δp ∝ ω² (constant rate per crank angle), the fuel density
        // cancelling. The MWM's 25 % load point at 1250 rpm (58 mg into 16.5 kg/m³): 1.67,
        // preparation faster.
        for (m_f, rho, n_rpm) in [(58e-6, 16.5, 1250.0), (189.6e-6, 14.05, 1000.0), (20e-6, 30.0, 1500.0)] {
            let w = rpm_to_rad_s(n_rpm);
            let expect =
                (w / w_ref).powf(0.27 * 2.5) * (rho_ref / rho).powf(0.121 * 2.5) * (m_ref / m_f).powf(0.131 * 2.5);
            let k = e.preparation_factor(m_f, rho, w);
            assert!((k - expect).abs() < 1e-12 * expect, "{m_f} kg into {rho} kg/m³ at {n_rpm} rpm: {k} vs {expect}");
        }
        assert!((e.preparation_factor(58e-6, 16.5, w_ref) - 1.67).abs() < 0.01);
        // n = 0 is the neutral value: no coupling.
        assert!((engine_with_spray(0.0).preparation_factor(58e-6, 16.5, 1.3 * w_ref) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn fuel_per_stroke_is_bilinear_in_the_pump_map_and_held_at_its_edges() {
        let e = engine();
        let (r, w, f) = (&e.pump_rack, &e.pump_omega, &e.pump_fuel);
        assert!(r.len() >= 2 && w.len() >= 2);
        // At the nodes: the table.
        for (i, &ri) in r.iter().enumerate() {
            for (j, &wj) in w.iter().enumerate() {
                assert!((e.fuel_per_stroke(ri, wj) - f[i][j]).abs() < 1e-15, "node ({i}, {j})");
            }
        }
        // Between four nodes: the bilinear mean at the cell centre.
        let (rm, wm) = (0.5 * (r[0] + r[1]), 0.5 * (w[0] + w[1]));
        let mean = 0.25 * (f[0][0] + f[0][1] + f[1][0] + f[1][1]);
        assert!((e.fuel_per_stroke(rm, wm) - mean).abs() < 1e-15);
        // Outside: held at the edge; never negative.
        let (r_hi, w_hi) = (*r.last().unwrap(), *w.last().unwrap());
        assert_eq!(e.fuel_per_stroke(r_hi + 0.5, w_hi + 100.0), e.fuel_per_stroke(r_hi, w_hi));
        assert!(e.fuel_per_stroke(-1.0, w[0]) >= 0.0);
        // More rack never gives less fuel (the pump's rack characteristic).
        for &wj in w {
            let mut last = 0.0;
            for k in 0..=100 {
                let q = e.fuel_per_stroke(r[0] + (r_hi - r[0]) * k as f64 / 100.0, wj);
                assert!(q >= last - 1e-18, "rack characteristic falls at ω {wj}");
                last = q;
            }
        }
    }

    #[test]
    fn injection_duration_is_proportional_to_the_fuel_above_its_floor() {
        let e = engine();
        assert!((e.injection_duration(e.inj_fuel_ref) - e.inj_dur_ref).abs() < 1e-15);
        let big = 1.5 * e.inj_fuel_ref;
        assert!((e.injection_duration(big) - 1.5 * e.inj_dur_ref).abs() < 1e-12);
        assert_eq!(e.injection_duration(0.0), e.inj_dur_min);
        assert!(e.inj_dur_min < e.inj_dur_ref);
    }

    #[test]
    fn soi_is_the_static_timing_at_the_reference_speed_and_advances_linearly() {
        let e = engine();
        assert!((e.soi_local(e.soi_ref_omega) + e.soi_btdc).abs() < 1e-15);
        let dw = 20.0;
        let slope = (e.soi_local(e.soi_ref_omega + dw) - e.soi_local(e.soi_ref_omega)) / dw;
        assert!((slope + e.soi_advance).abs() < 1e-12, "{slope}");
    }

    #[test]
    fn aftercooler_flow_is_quadratic_in_the_pressure_drop_and_reverses_with_it() {
        let e = engine();
        let (v_cac, v_im) = (e.v_cac, e.v_im);
        let flow = |dp: f64| {
            let (hot, im) = (air(&e, 1.5e5 + dp, 360.0, v_cac), air(&e, 1.5e5, 320.0, v_im));
            (e.aftercooler_flow(&hot, &im), hot.rho, im.rho)
        };
        // Far above the δ = 50 Pa regularisation: ṁ = C sqrt(ρ_hot Δp), to regRoot's
        // relative deviation (δ/Δp)²/4 = 1.6e-4 at 2 kPa.
        let dev = 1.01 * (50.0_f64 / 2000.0).powi(2) / 4.0;
        let ((m1, donor), rho1, _) = flow(2000.0);
        assert!(donor && m1 > 0.0);
        assert!((m1 / (e.ac.flow_const * (rho1 * 2000.0).sqrt()) - 1.0).abs() < dev, "{m1}");
        // Reversed: the intake manifold is the donor, the flow negative, with its density.
        let ((m2, donor2), _, rho_im) = flow(-2000.0);
        assert!(!donor2 && m2 < 0.0);
        assert!((-m2 / (e.ac.flow_const * (rho_im * 2000.0).sqrt()) - 1.0).abs() < dev, "{m2}");
        // Continuous and finite through Δp = 0.
        let ((m0, _), _, _) = flow(0.0);
        assert_eq!(m0, 0.0);
        let ((m_small, _), _, _) = flow(1.0);
        assert!(m_small > 0.0 && m_small < m1 * 0.1);
    }

    #[test]
    fn aftercooler_effectiveness_is_linear_in_the_flow_and_stays_in_0_1() {
        let e = engine();
        let ac = &e.ac;
        let eff = |m: f64| e.aftercooler_effectiveness(m);
        assert!((eff(0.0) - ac.eff_low).abs() < 1e-12);
        assert!((eff(ac.mdot_ref) - ac.eff_ref).abs() < 1e-12);
        assert!((eff(0.5 * ac.mdot_ref) - 0.5 * (ac.eff_low + ac.eff_ref)).abs() < 1e-12);
        for m in [-10.0, -1.0, 5.0 * ac.mdot_ref, 1e3] {
            let v = eff(m);
            assert!((0.0..=1.0).contains(&v), "ε({m}) = {v}");
        }
    }

    /// The compressor's corrected-flow similarity: at the same corrected speed and pressure
    /// ratio the mass flow scales as p1/sqrt(T1), and the outlet temperature is the turbo
    /// module's law at the map's efficiency (floored at 0.3).
    #[test]
    fn compressor_flow_follows_the_corrected_flow_similarity() {
        let e = engine();
        let counter = ExtrapCounter::default();
        let (p_ref, t_ref) = (e.compressor.p_ref(), e.compressor.t_ref());
        let w = 40_000.0 * std::f64::consts::PI / 30.0;
        let pr = 1.6;
        let base = e.compressor_flow(w, pr, p_ref, t_ref, &counter);
        assert!(base.mdot > 0.0);
        // Same corrected speed at a hotter, lower-pressure inlet: ω ∝ sqrt(T1).
        let (p1, t1) = (0.9 * p_ref, 1.1 * t_ref);
        let hot = e.compressor_flow(w * (t1 / t_ref).sqrt(), pr, p1, t1, &counter);
        let expect = base.mdot * (p1 / p_ref) / (t1 / t_ref).sqrt();
        assert!((hot.mdot - expect).abs() < 1e-9 * expect, "{} vs {expect}", hot.mdot);
        let pt = e.compressor.compressor_point(e.compressor_corrected_speed(w, t_ref), pr, &counter);
        let gamma = e.gas.gamma(t_ref, 0.0);
        let eta = crate::physics::soft_floor(pt.eta, 0.3, 0.05);
        assert_eq!(base.t02, compressor_outlet_temperature(t_ref, pr, eta, gamma));
        // Compression heats the charge above the isentropic outlet temperature.
        assert!(base.t02 > t_ref * pr.powf((gamma - 1.0) / gamma));
    }
}
