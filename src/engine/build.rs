//! Building the runtime engine from a validated model file: unit conversion to SI at this
//! edge, derived geometry, maps loaded and checked.

use super::Schedule;
use super::layout::Layout;
use crate::config::model::{ModelConfig, WallCfg};
use crate::error::{ConfigError, Issue};
use crate::physics::brake::BrakeParams;
use crate::physics::combustion::{HiroyasuKadota, IgnitionDelay, IgnitionDelayCorrelation, WatsonWiebe, WhitehouseWay};
use crate::physics::friction::{RezekaHenein, RingFrictionModel, StribeckRing, TransientFriction};
use crate::physics::heat_transfer::{Annand, WallParams, Woschni};
use crate::physics::kinematics::CrankGeometry;
use crate::physics::smoke::SmokeParams;
use crate::physics::valves::ValveGeometry;
use crate::thermo::GasModel;
use crate::turbo::{Compressor, ExtrapCounter, MapError, MapScale, Turbine};
use crate::units::{bar, deg, rpm_to_rad_s};
use std::f64::consts::PI;
use std::path::Path;

/// Event angles relative to a cylinder's firing TDC \[rad\], each in [0, 4π).
#[derive(Clone, Debug)]
pub struct EventAngles {
    /// Intake opens.
    pub ivo: f64,
    /// Intake closes.
    pub ivc: f64,
    /// Exhaust opens.
    pub evo: f64,
    /// Exhaust closes.
    pub evc: f64,
}

/// A wall surface with its two thermal nodes.
#[derive(Clone, Debug)]
pub struct Wall {
    /// Geometry and material.
    pub params: WallParams,
    /// Whether the coolant-side sink is the oil (piston) rather than the coolant.
    pub sink_is_oil: bool,
}

/// Turbocharger constants \[SI\].
#[derive(Clone, Debug)]
pub struct TurboParams {
    /// Rotor inertia \[kg m²\].
    pub inertia: f64,
    /// Mechanical efficiency.
    pub mech_eff: f64,
    /// Air-filter loss \[Pa\].
    pub filter_dp: f64,
    /// Exhaust back pressure above ambient \[Pa\].
    pub backpressure: f64,
    /// Floor of the shaft speed in the torque balance \[rad/s\].
    pub min_omega: f64,
    /// Calibration multipliers.
    pub turbine_flow_scale: f64,
    /// Calibration multiplier on turbine efficiency.
    pub turbine_eff_scale: f64,
    /// Calibration multiplier on compressor flow.
    pub compressor_flow_scale: f64,
}

/// Aftercooler constants \[SI\].
#[derive(Clone, Debug)]
pub struct AftercoolerParams {
    /// Effectiveness at zero flow.
    pub eff_low: f64,
    /// Effectiveness at the reference flow.
    pub eff_ref: f64,
    /// Reference flow \[kg/s\].
    pub mdot_ref: f64,
    /// Flow constant C in ṁ = C sqrt(ρ) regRoot(Δp) \[m²\].
    pub flow_const: f64,
    /// Water temperature \[K\].
    pub t_water: f64,
}

/// Mechanical governor constants (the law is in `physics::governor`).
pub use crate::physics::governor::GovernorParams;

/// Friction model choice.
#[derive(Clone, Debug)]
pub enum Friction {
    /// Instantaneous six-term Rezeka–Henein, constants set from the mean fmep.
    RezekaHenein(Box<RezekaHenein>),
    /// Mean fmep as a constant torque within the cycle: fmep(N) = fmep_ref + k (N − N_ref).
    MeanFmep {
        /// fmep at the reference speed \[Pa\].
        fmep_ref: f64,
        /// Slope \[Pa per rad/s\].
        slope: f64,
        /// Reference speed \[rad/s\].
        omega_ref: f64,
    },
}

/// Heat-transfer correlation.
#[derive(Clone, Debug)]
pub enum HeatModel {
    /// Annand convection + radiation (constants in `Engine::annand`).
    Annand,
    /// Woschni, with the motored pressure from each cycle's IVC state.
    Woschni(Woschni),
}

/// The switchable mechanisms, in SI.
#[derive(Clone, Debug, Default)]
pub struct Mechanisms {
    /// Transient friction: factor and the acceleration filter time \[s\].
    pub transient_friction: Option<(TransientFriction, f64)>,
    /// Friction sees the scenario's oil viscosity through μ_ref (μ/μ_ref)^s: Some(s), else
    /// the reference oil's.
    pub oil_viscosity_exponent: Option<f64>,
    /// Blowby: equivalent leak area C_d·A per cylinder \[m²\] (0: none).
    pub blowby_cda: f64,
    /// Transient compressor: (c, a_max \[rad/s²\], filter time \[s\]).
    pub transient_compressor: Option<(f64, f64, f64)>,
    /// Aftercooler outlet-temperature time constant \[s\].
    pub aftercooler_tau: Option<f64>,
}

/// Combustion law.
#[derive(Clone, Debug, PartialEq)]
pub enum CombustionModel {
    /// Whitehouse–Way preparation + reaction.
    WhitehouseWay,
    /// Watson double-Wiebe.
    Watson,
}

/// The engine: every parameter in SI, ready for the right-hand side.
#[derive(Clone, Debug)]
pub struct Engine {
    /// Name from the model file.
    pub name: String,
    /// Number of cylinders.
    pub n_cyl: usize,
    /// Slider-crank geometry.
    pub geom: CrankGeometry,
    /// Crank angle of each cylinder's firing TDC \[rad\] (cylinder 1 at 0).
    pub phase: Vec<f64>,
    /// IDI (prechamber) engine.
    pub idi: bool,
    /// Prechamber volume \[m³\] (0 for DI).
    pub v_pc: f64,
    /// Throat C_d·A \[m²\].
    pub throat_cda: f64,
    /// Prechamber wall area \[m²\].
    pub pc_wall_area: f64,
    /// Prechamber equivalent diameter \[m\].
    pub pc_diameter: f64,
    /// Head heat-transfer area \[m²\].
    pub head_area: f64,
    /// Piston heat-transfer area \[m²\].
    pub piston_ht_area: f64,
    /// Liner height exposed at TDC (clearance height) \[m\].
    pub liner_land: f64,
    /// Reciprocating mass \[kg\].
    pub m_rec: f64,
    /// Intake valves.
    pub intake: ValveGeometry,
    /// Exhaust valves.
    pub exhaust: ValveGeometry,
    /// Event angles.
    pub angles: EventAngles,
    /// Gas properties.
    pub gas: GasModel,
    /// Lower heating value \[J/kg\].
    pub lhv: f64,
    /// Sensible enthalpy the fuel brings \[J/kg\] (0: liquid fuel at 298 K).
    pub fuel_enthalpy: f64,
    /// SOI before TDC at the reference speed \[rad\].
    pub soi_btdc: f64,
    /// SOI advance \[rad per rad/s\].
    pub soi_advance: f64,
    /// Reference speed of the SOI \[rad/s\].
    pub soi_ref_omega: f64,
    /// Injection duration at the reference fuel \[rad\].
    pub inj_dur_ref: f64,
    /// Reference fuel \[kg\].
    pub inj_fuel_ref: f64,
    /// Shortest injection \[rad\].
    pub inj_dur_min: f64,
    /// Per-cylinder fuel multipliers.
    pub cyl_fuel_factor: Vec<f64>,
    /// Pump map: rack fractions.
    pub pump_rack: Vec<f64>,
    /// Pump map: speeds \[rad/s\].
    pub pump_omega: Vec<f64>,
    /// Pump map: fuel per stroke \[kg\], row per rack.
    pub pump_fuel: Vec<Vec<f64>>,
    /// Combustion law.
    pub combustion: CombustionModel,
    /// Whitehouse–Way law.
    pub ww: WhitehouseWay,
    /// NTUA's spray coupling of the preparation constant (None: K = K_ref).
    pub spray: Option<SprayCoupling>,
    /// Watson double-Wiebe law.
    pub watson: WatsonWiebe,
    /// Ignition-delay correlation.
    pub ignition: IgnitionDelay,
    /// Heat-transfer correlation.
    pub heat_model: HeatModel,
    /// Heat transfer: Annand constants.
    pub annand: Annand,
    /// Switchable mechanisms.
    pub mech: Mechanisms,
    /// Heat-transfer multiplier.
    pub ht_multiplier: f64,
    /// Further multiplier on the prechamber heat-transfer coefficient \[-\].
    pub ht_pc_multiplier: f64,
    /// Walls: head, piston, liner, prechamber.
    pub walls: [Wall; 4],
    /// Volumes \[m³\].
    pub v_im: f64,
    /// Aftercooler hot side \[m³\].
    pub v_cac: f64,
    /// Each exhaust branch \[m³\].
    pub v_exb: f64,
    /// Exhaust branch (0 or 1) of each cylinder.
    pub branch_of: Vec<usize>,
    /// Exhaust wall conductance \[W/K\].
    pub ex_wall_g: f64,
    /// Exhaust wall temperature \[K\].
    pub ex_wall_t: f64,
    /// Compressor (map and calibration scale).
    pub compressor: Compressor,
    /// Turbine (map and calibration scale).
    pub turbine: Turbine,
    /// Scratch counter the right-hand side's map evaluations write to and nobody reads:
    /// extrapolation is counted per accepted step by [`Engine::map_extrapolation_at`].
    pub extrap_scratch: ExtrapCounter,
    /// Turbocharger constants.
    pub tc: TurboParams,
    /// Aftercooler constants.
    pub ac: AftercoolerParams,
    /// Friction model.
    pub friction: Friction,
    /// Total crank-train inertia \[kg m²\].
    pub inertia: f64,
    /// Governor.
    pub governor: GovernorParams,
    /// Brake.
    pub brake: BrakeParams,
    /// Smoke correlation (s1, s2 from the model; the Bosch scale's top at 10 BSN).
    pub smoke: SmokeParams,
    /// Load demand against transient time \[%\], set from the scenario.
    pub load: Schedule,
    /// Governor setting change against transient time \[rpm\], set from the scenario.
    pub lever: Schedule,
    /// Speed at which the first SOI angles are set \[rad/s\].
    pub initial_speed_hint: f64,
    /// 'Single-cylinder' comparison mode: every cylinder injects the fuel cylinder 1 got at
    /// its last SOI, the way a one-cylinder model copied to all cylinders behaves (1998
    /// paper §5: in the first cycles of a load increase the real cylinders differ by 10 %).
    pub copy_cylinder1_fuel: bool,
    /// State layout.
    pub layout: Layout,
}

fn wall(cfg: &WallCfg, area: f64) -> Wall {
    Wall {
        params: WallParams {
            area_m2: area,
            thickness_m: cfg.thickness_mm * 1e-3,
            conductivity_w_m_k: cfg.conductivity_w_mk,
            density_kg_m3: cfg.rho_c_j_m3k,
            specific_heat_j_kg_k: 1.0,
            coolant_h_w_m2_k: cfg.coolant_htc_w_m2k,
        },
        sink_is_oil: cfg.sink == "oil",
    }
}

/// Load a map file given relative to the model file; the embedded default maps are used
/// when the model itself is the embedded default (`model_dir` = None).
pub fn map_text(model_dir: Option<&Path>, rel: &str, path: &str) -> Result<String, ConfigError> {
    match model_dir {
        Some(d) => crate::config::read_text(&d.join(rel)).map_err(|mut e| {
            e.issues[0].path = path.to_string();
            e
        }),
        None => match rel {
            "maps/kkk_m4b_compressor.json" => Ok(include_str!("../../models/maps/kkk_m4b_compressor.json").into()),
            "maps/kkk_m4b_turbine.json" => Ok(include_str!("../../models/maps/kkk_m4b_turbine.json").into()),
            _ => Err(ConfigError {
                file: "(embedded model)".into(),
                issues: vec![Issue { path: path.into(), message: format!("\"{rel}\" is not an embedded map") }],
            }),
        },
    }
}

/// The ignition-delay correlation named in the model.
fn ignition_delay(c: &crate::config::model::IgnitionDelayCfg) -> IgnitionDelay {
    let correlation = match c.correlation.as_str() {
        "wolfer" => IgnitionDelayCorrelation::Wolfer,
        "watson" => IgnitionDelayCorrelation::Watson,
        "assanis" => IgnitionDelayCorrelation::Assanis,
        _ => IgnitionDelayCorrelation::HardenbergHase,
    };
    IgnitionDelay { correlation, cetane_number: c.cetane_number, multiplier: c.multiplier }
}

/// NTUA's spray-quality coupling of the Whitehouse–Way preparation constant (physics.md
/// §5.1, §5.4): `K = K_ref (SMD_ref/SMD)^n`, SMD by Hiroyasu & Kadota from the injection's
/// fuel, the injection chamber's gas density and the engine speed at SOI
/// ([`Engine::preparation_factor`]).
#[derive(Clone, Debug)]
pub struct SprayCoupling {
    /// Exponent n \[-\].
    pub exponent: f64,
    /// SMD of the reference injection \[m\].
    pub smd_ref_m: f64,
    /// Engine speed of the reference injection \[rad/s\].
    pub omega_ref: f64,
    /// The SMD correlation (pintle nozzle).
    pub hk: HiroyasuKadota,
}

/// Mean injection pressure drop of the reference injection in the SMD \[Pa\]. The injection
/// rate per crank angle is the same at every injection (duration ∝ fuel), so the rate in time
/// is ∝ ω and the nozzle's pressure drop (ṁ ∝ sqrt(Δp)) ∝ ω²: Δp = Δp_ref (ω/ω_ref)². Only
/// that ratio enters SMD_ref/SMD, so Δp_ref's value does not matter (25 MPa, physics.md §5.4's
/// check value).
pub const SPRAY_DP_PA: f64 = 25e6;
/// Fuel density for the SMD's fuel volume \[kg/m³\] (diesel; cancels in SMD_ref/SMD as well).
pub const FUEL_DENSITY_KG_M3: f64 = 840.0;

impl SprayCoupling {
    /// The coupling of a model's `spray_coupling` block (reference fuel \[mg\], density
    /// \[kg/m³\]).
    fn from_cfg(c: &crate::config::model::SprayCouplingCfg) -> Self {
        let hk = HiroyasuKadota::default(); // pintle nozzle (IDI)
        let smd_ref_m =
            hk.smd_m(SPRAY_DP_PA, c.reference_density_kg_m3, c.reference_fuel_mg * 1e-6 / FUEL_DENSITY_KG_M3);
        Self { exponent: c.smd_exponent, smd_ref_m, omega_ref: rpm_to_rad_s(c.reference_speed_rpm), hk }
    }
}

/// The Whitehouse–Way law with the model's constants.
fn whitehouse_way(c: &crate::config::model::WhitehouseWayCfg) -> WhitehouseWay {
    WhitehouseWay {
        k_prep: c.k_prep,
        x_exp: c.x_exp,
        m_o2_exp: c.o2_exp,
        k_react: c.k_react,
        act_temp_k: c.act_temp_k,
        ..WhitehouseWay::default()
    }
}

/// A map that does not load or validate, reported against the model key that names it.
fn map_error(file: &str, key: &str, e: MapError) -> ConfigError {
    let issues = if e.issues().is_empty() {
        vec![Issue { path: key.into(), message: e.to_string() }]
    } else {
        e.issues().iter().map(|m| Issue { path: format!("{key} ({file}) {m}"), message: "rejected".into() }).collect()
    };
    ConfigError { file: file.into(), issues }
}

impl Engine {
    /// The embedded default model (MWM TbRHS 518S), built: the engine of the unit tests.
    #[cfg(test)]
    pub(crate) fn embedded_for_tests() -> Self {
        Self::build(&crate::config::default_model(), None).unwrap()
    }

    /// Build from a validated model. `model_dir` is the folder of the model file (maps are
    /// found relative to it); `None` for the embedded default model.
    pub fn build(model: &ModelConfig, model_dir: Option<&Path>) -> Result<Self, ConfigError> {
        let effective = super::mechanisms::effective_model(model);
        let m = &effective;
        let cy = &m.cylinders;
        let n = cy.n_cylinders;
        let geom =
            CrankGeometry::new(cy.bore_mm * 1e-3, cy.stroke_mm * 1e-3, cy.conrod_mm * 1e-3, cy.compression_ratio);
        let ap = geom.piston_area();
        // Firing TDC of the i-th cylinder in the firing order is at i·720°/n.
        let mut phase = vec![0.0; n];
        for (i, &k) in cy.firing_order.iter().enumerate() {
            phase[k - 1] = i as f64 * 4.0 * PI / n as f64;
        }
        let (idi, v_pc, throat_cda, pc_wall_area) = match &m.prechamber {
            Some(pc) => (
                true,
                pc.volume_fraction * geom.v_clearance,
                pc.throat_area_mm2 * 1e-6 * pc.throat_cd,
                pc.wall_area_cm2 * 1e-4,
            ),
            None => (false, 0.0, 0.0, 0.0),
        };
        let pc_diameter = if idi { (6.0 * v_pc / PI).cbrt() } else { 0.0 };
        let iv = &m.valves.intake;
        let ev = &m.valves.exhaust;
        let dur_in = deg(180.0 + iv.ivo_deg_btdc + iv.ivc_deg_abdc);
        let dur_ex = deg(180.0 + ev.evo_deg_bbdc + ev.evc_deg_atdc);
        let wrap = |a: f64| a.rem_euclid(4.0 * PI);
        let angles = EventAngles {
            ivo: wrap(deg(360.0 - iv.ivo_deg_btdc)),
            ivc: wrap(deg(360.0 - iv.ivo_deg_btdc) + dur_in),
            evo: wrap(deg(180.0 - ev.evo_deg_bbdc)),
            evc: wrap(deg(180.0 - ev.evo_deg_bbdc) + dur_ex),
        };
        let intake = ValveGeometry {
            diameter: iv.diameter_mm * 1e-3,
            max_lift: iv.max_lift_mm * 1e-3,
            cd: iv.cd,
            count: iv.count,
            duration: dur_in,
        };
        let exhaust = ValveGeometry {
            diameter: ev.diameter_mm * 1e-3,
            max_lift: ev.max_lift_mm * 1e-3,
            cd: ev.cd,
            count: ev.count,
            duration: dur_ex,
        };
        let gas = GasModel::new(1.0 / 4.76, m.fuel.carbon_atoms, m.fuel.hydrogen_atoms);
        let inj = &m.injection;
        let cyl_fuel_factor =
            if inj.cylinder_fuel_factors.is_empty() { vec![1.0; n] } else { inj.cylinder_fuel_factors.clone() };
        let pump_fuel = m.pump.fuel_mg_per_stroke.iter().map(|r| r.iter().map(|q| q * 1e-6).collect()).collect();
        let combustion =
            if m.combustion.model == "watson" { CombustionModel::Watson } else { CombustionModel::WhitehouseWay };
        let annand = Annand {
            a: m.heat_transfer.annand_a,
            b: m.heat_transfer.annand_b,
            c_rad_combustion: m.heat_transfer.annand_c_radiation,
            ..Annand::default()
        };
        let w = &m.walls;
        let head_area = cy.head_area_factor * ap;
        let piston_ht_area = cy.piston_area_factor * ap;
        let liner_area = PI * geom.bore * geom.stroke;
        let walls = [
            wall(&w.head, head_area),
            wall(&w.piston, piston_ht_area),
            wall(&w.liner, liner_area),
            wall(&w.prechamber, if idi { pc_wall_area } else { 1e-4 }),
        ];
        let mut branch_of = vec![0; n];
        for (b, br) in m.exhaust_manifold.branches.iter().enumerate() {
            for &k in br {
                branch_of[k - 1] = b;
            }
        }
        let tcc = &m.turbocharger;
        let comp_text = map_text(model_dir, &tcc.compressor_map, "turbocharger.compressor_map")?;
        let compressor =
            Compressor::from_json_str(&comp_text, MapScale { flow: tcc.compressor_flow_scale, ..MapScale::default() })
                .map_err(|e| map_error(&tcc.compressor_map, "turbocharger.compressor_map", e))?;
        let turb_text = map_text(model_dir, &tcc.turbine_map, "turbocharger.turbine_map")?;
        let turbine = Turbine::from_json_str(
            &turb_text,
            MapScale { flow: tcc.turbine_flow_scale, eta: tcc.turbine_efficiency_scale, ..MapScale::default() },
        )
        .map_err(|e| map_error(&tcc.turbine_map, "turbocharger.turbine_map", e))?;
        let tc = TurboParams {
            inertia: tcc.inertia_kg_m2,
            mech_eff: tcc.mechanical_efficiency,
            filter_dp: bar(tcc.filter_dp_bar),
            backpressure: bar(tcc.exhaust_backpressure_bar),
            min_omega: rpm_to_rad_s(tcc.min_speed_rpm),
            turbine_flow_scale: tcc.turbine_flow_scale,
            turbine_eff_scale: tcc.turbine_efficiency_scale,
            compressor_flow_scale: tcc.compressor_flow_scale,
        };
        let acc = &m.aftercooler;
        // ṁ_ref = C sqrt(ρ_ref Δp_ref) with ρ_ref at 2 bar, 400 K (typical hot-side state).
        let rho_ref = 2e5 / (287.0 * 400.0);
        let ac = AftercoolerParams {
            eff_low: acc.effectiveness_low_flow,
            eff_ref: acc.effectiveness_ref_flow,
            mdot_ref: acc.reference_flow_kg_s,
            flow_const: acc.reference_flow_kg_s / (rho_ref * bar(acc.pressure_drop_bar_at_ref)).sqrt(),
            t_water: acc.water_temperature_k,
        };
        let fr = &m.friction;
        let vd_total = geom.swept_volume() * n as f64;
        let friction = if fr.model == "mean_fmep" {
            Friction::MeanFmep {
                fmep_ref: bar(fr.fmep_ref_bar),
                slope: bar(fr.fmep_slope_bar_per_1000rpm) / rpm_to_rad_s(1000.0),
                omega_ref: rpm_to_rad_s(fr.reference_speed_rpm),
            }
        } else {
            let stribeck = m.mechanisms.oil_viscosity_friction.as_ref().is_some_and(|o| o.ring_model == "stribeck");
            let ring = if stribeck {
                RingFrictionModel::Stribeck(StribeckRing::default())
            } else {
                RingFrictionModel::RezekaHenein
            };
            Friction::RezekaHenein(Box::new(crate::engine::components::calibrated_rezeka_henein(
                &geom, n, fr, &angles, vd_total, ring,
            )?))
        };
        let g = &m.governor;
        let b = &m.brake;
        let nominal_mass = 1.2 * geom.swept_volume() * 2.0;
        let mc = &m.mechanisms;
        let mech = Mechanisms {
            transient_friction: mc.transient_friction.as_ref().map(|t| {
                (
                    TransientFriction { c: t.c, alpha_max_rad_s2: t.alpha_max_rad_s2, ..TransientFriction::default() },
                    t.filter_time_s,
                )
            }),
            oil_viscosity_exponent: mc.oil_viscosity_friction.as_ref().map(|o| o.viscosity_exponent),
            blowby_cda: mc.blowby.as_ref().map_or(0.0, |b| b.area_mm2 * 1e-6),
            transient_compressor: mc.transient_compressor.as_ref().map(|t| (t.c, t.accel_max_rad_s2, t.filter_time_s)),
            aftercooler_tau: mc.aftercooler_inertia.as_ref().map(|a| a.time_constant_s),
        };
        let extra =
            [mech.aftercooler_tau.is_some(), mech.transient_friction.is_some(), mech.transient_compressor.is_some()];
        let layout = Layout::new(n, idi, nominal_mass, nominal_mass * 5.0, extra);
        let heat_model =
            if m.heat_transfer.model == "woschni" { HeatModel::Woschni(Woschni::default()) } else { HeatModel::Annand };
        Ok(Self {
            name: m.name.clone(),
            n_cyl: n,
            liner_land: (geom.v_clearance - v_pc) / ap,
            geom,
            phase,
            idi,
            v_pc,
            throat_cda,
            pc_wall_area,
            pc_diameter,
            head_area,
            piston_ht_area,
            m_rec: cy.reciprocating_mass_kg,
            intake,
            exhaust,
            angles,
            gas,
            lhv: m.fuel.lhv_mj_kg * 1e6,
            fuel_enthalpy: 0.0,
            soi_btdc: deg(inj.soi_deg_btdc),
            soi_advance: deg(inj.advance_deg_per_1000rpm) / rpm_to_rad_s(1000.0),
            soi_ref_omega: rpm_to_rad_s(inj.reference_speed_rpm),
            inj_dur_ref: deg(inj.duration_deg_at_reference),
            inj_fuel_ref: inj.reference_fuel_mg * 1e-6,
            inj_dur_min: deg(inj.min_duration_deg),
            cyl_fuel_factor,
            pump_rack: m.pump.rack_pct.iter().map(|r| r / 100.0).collect(),
            pump_omega: m.pump.speed_rpm.iter().map(|&r| rpm_to_rad_s(r)).collect(),
            pump_fuel,
            combustion,
            ww: whitehouse_way(&m.combustion.whitehouse_way),
            spray: m.combustion.whitehouse_way.spray_coupling.as_ref().map(SprayCoupling::from_cfg),
            watson: WatsonWiebe {
                a: m.combustion.watson.a,
                b: m.combustion.watson.b,
                c: m.combustion.watson.c,
                duration_deg: m.combustion.watson.duration_deg,
                ..WatsonWiebe::default()
            },
            ignition: ignition_delay(&m.combustion.ignition_delay),
            heat_model,
            annand,
            mech,
            ht_multiplier: m.heat_transfer.multiplier,
            ht_pc_multiplier: m.heat_transfer.prechamber_multiplier,
            walls,
            v_im: m.intake_manifold.volume_l * 1e-3,
            v_cac: acc.volume_l * 1e-3,
            v_exb: m.exhaust_manifold.branch_volume_l * 1e-3,
            branch_of,
            ex_wall_g: m.exhaust_manifold.wall_conductance_w_k,
            ex_wall_t: m.exhaust_manifold.wall_temperature_k,
            compressor,
            turbine,
            extrap_scratch: ExtrapCounter::default(),
            tc,
            ac,
            friction,
            inertia: m.crankshaft.total_inertia_kg_m2,
            governor: GovernorParams {
                omega_n: g.natural_frequency_rad_s,
                zeta: g.damping_ratio,
                gain: g.gain_pct_per_rpm / 100.0,
                rack_min: g.min_rack_pct / 100.0,
                rack_max: g.max_rack_pct / 100.0,
            },
            brake: BrakeParams {
                c1: b.c1_nm,
                exponent: b.speed_exponent,
                tau_fill: b.fill_time_constant_s,
                fl_omega: b.full_load_speed_rpm.iter().map(|&r| rpm_to_rad_s(r)).collect(),
                fl_torque: b.full_load_torque_nm.clone(),
            },
            smoke: SmokeParams { s1: m.smoke.s1, s2: m.smoke.s2, ..SmokeParams::default() },
            load: Schedule::default(),
            lever: Schedule::default(),
            initial_speed_hint: rpm_to_rad_s(1000.0),
            copy_cylinder1_fuel: false,
            layout,
        })
    }

    /// Total swept volume \[m³\].
    pub fn swept_volume_total(&self) -> f64 {
        self.geom.swept_volume() * self.n_cyl as f64
    }
}
