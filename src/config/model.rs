//! The engine model file (`models/*.json`): a pure serde mirror, no physics.
//!
//! Keys that are not SI carry their unit (`bore_mm`, `ivo_deg_btdc`); unknown keys are
//! rejected (`deny_unknown_fields` on every struct). Semantic checks live in
//! `super::validate`, which reports every problem with its JSON path.

use serde::{Deserialize, Serialize};

/// Root of a model file.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Format version; this build reads version 1.
    pub schema_version: u32,
    /// Human-readable engine name.
    pub name: String,
    /// Free text: where the numbers come from.
    #[serde(default)]
    pub description: String,
    /// Geometry and layout of the cylinders.
    pub cylinders: CylindersCfg,
    /// IDI prechamber; absent for a DI engine (single zone).
    #[serde(default)]
    pub prechamber: Option<PrechamberCfg>,
    /// Intake and exhaust valves.
    pub valves: ValvesCfg,
    /// Fuel properties.
    pub fuel: FuelCfg,
    /// Injection timing and duration.
    pub injection: InjectionCfg,
    /// Fuel-pump characteristic (fuel per stroke against rack and speed).
    pub pump: PumpCfg,
    /// Ignition delay and combustion law.
    pub combustion: CombustionCfg,
    /// Gas-to-wall heat transfer correlation.
    pub heat_transfer: HeatTransferCfg,
    /// Wall thermal nodes.
    pub walls: WallsCfg,
    /// Intake manifold downstream of the aftercooler.
    pub intake_manifold: PlenumCfg,
    /// Exhaust manifold branches.
    pub exhaust_manifold: ExhaustCfg,
    /// Turbocharger.
    pub turbocharger: TurboCfg,
    /// Aftercooler (charge-air cooler) between compressor and intake manifold.
    pub aftercooler: AftercoolerCfg,
    /// Friction model.
    pub friction: FrictionCfg,
    /// Crank train inertia.
    pub crankshaft: CrankCfg,
    /// Mechanical governor.
    pub governor: GovernorCfg,
    /// Dynamometer (brake) load.
    pub brake: BrakeCfg,
    /// Smoke correlation.
    pub smoke: SmokeCfg,
    /// Optional mechanisms of the 1998 paper and its successors; each is on when present.
    #[serde(default)]
    pub mechanisms: MechanismsCfg,
}

/// Switchable mechanisms (the measured-data issue adds and removes them). A mechanism is on
/// when its block is present.
#[derive(Deserialize, Serialize, Clone, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct MechanismsCfg {
    /// Transient friction correction T_fr,tr = T_fr (1 + c |ᾱ|/α_max), ᾱ the crankshaft
    /// acceleration filtered over about a cycle (1998 paper, eq. 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transient_friction: Option<TransientFrictionCfg>,
    /// Friction follows the oil's viscosity (Vogel, by SAE grade and temperature); without it
    /// the friction constants see the reference oil (SAE 30 at 90 °C) whatever the scenario.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oil_viscosity_friction: Option<OilViscosityFrictionCfg>,
    /// Transient compressor correction PR_tr = PR_st (1 − c ā_tc/a_max) (1998 paper, eq. 4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transient_compressor: Option<TransientCompressorCfg>,
    /// Aftercooler thermal inertia: the outlet temperature lags its steady value with a time
    /// constant (1998 paper, eq. 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aftercooler_inertia: Option<AftercoolerInertiaCfg>,
    /// Extra first-order lag of the hydraulic brake's filling.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brake_load_lag: Option<BrakeLoadLagCfg>,
    /// One cylinder's injector delivers more or less fuel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub injector_imbalance: Option<InjectorImbalanceCfg>,
    /// Heat capacity of the wall nodes scaled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_thermal_inertia: Option<WallThermalInertiaCfg>,
    /// Start of injection shifted at every speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub injection_timing_offset: Option<InjectionTimingOffsetCfg>,
    /// Turbocharger rotor inertia scaled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turbo_inertia: Option<TurboInertiaCfg>,
    /// Governor natural frequency scaled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub governor_dynamics: Option<GovernorDynamicsCfg>,
    /// Gas-to-wall heat-transfer coefficient scaled (on top of `heat_transfer.multiplier`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heat_transfer_scale: Option<HeatTransferScaleCfg>,
    /// Leak past the rings to the crankcase.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blowby: Option<BlowbyCfg>,
    /// Compression ratio changed (clearance volume).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effective_compression_ratio: Option<EffectiveCompressionRatioCfg>,
    /// Measurement fault: pressure trace phase error. The engine ignores it; `synth` and
    /// `diagnose` apply it to the recorded cylinder pressures.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_tdc_offset: Option<PressureTdcOffsetCfg>,
    /// Measurement fault: pressure pegging error (applied to the recorded pressures).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_pegging_offset: Option<PressurePeggingOffsetCfg>,
    /// Measurement fault: first-order lag of the boost sensor (applied to the recorded boost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_lag: Option<SensorLagCfg>,
}

macro_rules! mechanism_block {
    ($(#[$doc:meta])* $name:ident { $($(#[$fdoc:meta])* $field:ident),+ }) => {
        $(#[$doc])*
        #[derive(Deserialize, Serialize, Clone, Debug, PartialEq)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $($(#[$fdoc])* pub $field: f64,)+
        }
    };
}

mechanism_block!(
    /// `brake_load_lag`.
    BrakeLoadLagCfg {
        /// Added fill time constant \[s\].
        extra_lag_s
    }
);
mechanism_block!(
    /// `injector_imbalance`.
    InjectorImbalanceCfg {
        /// Cylinder number (1-based, a whole number).
        cylinder,
        /// Relative change of that cylinder's fuel \[-\].
        fuel_delta
    }
);
mechanism_block!(
    /// `wall_thermal_inertia`.
    WallThermalInertiaCfg {
        /// Multiplier on ρc of every wall node \[-\].
        capacity_scale
    }
);
mechanism_block!(
    /// `injection_timing_offset`.
    InjectionTimingOffsetCfg {
        /// SOI retard \[°CA\] (negative: advance).
        retard_deg
    }
);
mechanism_block!(
    /// `turbo_inertia`.
    TurboInertiaCfg {
        /// Multiplier on the rotor inertia \[-\].
        inertia_scale
    }
);
mechanism_block!(
    /// `governor_dynamics`.
    GovernorDynamicsCfg {
        /// Multiplier on the governor natural frequency \[-\].
        frequency_scale
    }
);
mechanism_block!(
    /// `heat_transfer_scale`.
    HeatTransferScaleCfg {
        /// Multiplier on the heat-transfer coefficient \[-\].
        scale
    }
);
mechanism_block!(
    /// `blowby`.
    BlowbyCfg {
        /// Equivalent leak area C_d·A per cylinder \[mm²\].
        area_mm2
    }
);
mechanism_block!(
    /// `effective_compression_ratio`.
    EffectiveCompressionRatioCfg {
        /// Change of the compression ratio \[-\].
        delta
    }
);
mechanism_block!(
    /// `pressure_tdc_offset`.
    PressureTdcOffsetCfg {
        /// Phase error: recorded p(θ) = true p(θ + offset) \[°CA\].
        offset_deg
    }
);
mechanism_block!(
    /// `pressure_pegging_offset`.
    PressurePeggingOffsetCfg {
        /// Added constant \[bar\].
        offset_bar
    }
);
mechanism_block!(
    /// `sensor_lag`.
    SensorLagCfg {
        /// Boost-sensor time constant \[s\].
        time_constant_s
    }
);

/// Transient friction constants.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct TransientFrictionCfg {
    /// c (paper: 0.4).
    pub c: f64,
    /// Normalising acceleration α_max \[rad/s²\].
    pub alpha_max_rad_s2: f64,
    /// Time constant of the acceleration filter \[s\].
    pub filter_time_s: f64,
}

/// Oil-viscosity friction.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct OilViscosityFrictionCfg {
    /// Ring friction law: `rezeka_henein` (hydrodynamic + mixed terms) or `stribeck`.
    pub ring_model: String,
    /// s in μ_seen = μ_ref (μ/μ_ref)^s: 1 (default) is the full viscosity dependence.
    #[serde(default = "one")]
    pub viscosity_exponent: f64,
}

/// Transient compressor constants.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct TransientCompressorCfg {
    /// c (paper: 1.0).
    pub c: f64,
    /// Normalising turbocharger acceleration \[rad/s²\].
    pub accel_max_rad_s2: f64,
    /// Time constant of the acceleration filter \[s\].
    pub filter_time_s: f64,
}

/// Aftercooler thermal inertia.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct AftercoolerInertiaCfg {
    /// Time constant of the outlet temperature \[s\].
    pub time_constant_s: f64,
}

/// Cylinder geometry and firing.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct CylindersCfg {
    /// Number of cylinders.
    pub n_cylinders: usize,
    /// Firing order, 1-based cylinder numbers; equal spacing of 720°/n.
    pub firing_order: Vec<usize>,
    /// Bore \[mm\].
    pub bore_mm: f64,
    /// Stroke \[mm\].
    pub stroke_mm: f64,
    /// Connecting-rod length, centre to centre \[mm\].
    pub conrod_mm: f64,
    /// Geometric compression ratio (total clearance volume incl. prechamber).
    pub compression_ratio: f64,
    /// Reciprocating mass per cylinder (piston, rings, pin, share of rod) \[kg\].
    pub reciprocating_mass_kg: f64,
    /// Cylinder-head fire-deck area as a multiple of the piston area.
    pub head_area_factor: f64,
    /// Piston-crown area as a multiple of the piston area.
    pub piston_area_factor: f64,
}

/// Prechamber of an IDI engine.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct PrechamberCfg {
    /// Prechamber volume as a fraction of the total clearance volume.
    pub volume_fraction: f64,
    /// Throat (total) flow area \[mm²\].
    pub throat_area_mm2: f64,
    /// Throat discharge coefficient.
    pub throat_cd: f64,
    /// Prechamber wall area \[cm²\].
    pub wall_area_cm2: f64,
}

/// Both valves.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct ValvesCfg {
    /// Intake valve(s).
    pub intake: IntakeValveCfg,
    /// Exhaust valve(s).
    pub exhaust: ExhaustValveCfg,
}

/// Intake valve timing and geometry.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct IntakeValveCfg {
    /// Opening before TDC (gas-exchange TDC) \[°CA\].
    pub ivo_deg_btdc: f64,
    /// Closing after BDC \[°CA\].
    pub ivc_deg_abdc: f64,
    /// Valve head diameter \[mm\].
    pub diameter_mm: f64,
    /// Maximum lift \[mm\].
    pub max_lift_mm: f64,
    /// Discharge coefficient on the curtain area.
    pub cd: f64,
    /// Valves per cylinder.
    pub count: usize,
}

/// Exhaust valve timing and geometry.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct ExhaustValveCfg {
    /// Opening before BDC \[°CA\].
    pub evo_deg_bbdc: f64,
    /// Closing after TDC (gas-exchange TDC) \[°CA\].
    pub evc_deg_atdc: f64,
    /// Valve head diameter \[mm\].
    pub diameter_mm: f64,
    /// Maximum lift \[mm\].
    pub max_lift_mm: f64,
    /// Discharge coefficient on the curtain area.
    pub cd: f64,
    /// Valves per cylinder.
    pub count: usize,
}

/// Fuel.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FuelCfg {
    /// Lower heating value \[MJ/kg\].
    pub lhv_mj_kg: f64,
    /// Carbon atoms of the surrogate CnHm.
    pub carbon_atoms: f64,
    /// Hydrogen atoms of the surrogate CnHm.
    pub hydrogen_atoms: f64,
}

/// Injection timing.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct InjectionCfg {
    /// Dynamic start of injection before firing TDC at the reference speed \[°CA\].
    pub soi_deg_btdc: f64,
    /// Speed advance of the start of injection [°CA per 1000 rpm above the reference speed].
    pub advance_deg_per_1000rpm: f64,
    /// Reference speed of `soi_deg_btdc` \[rpm\].
    pub reference_speed_rpm: f64,
    /// Injection duration at the reference fuel quantity \[°CA\].
    pub duration_deg_at_reference: f64,
    /// Reference fuel quantity for the duration \[mg per stroke\].
    pub reference_fuel_mg: f64,
    /// Shortest injection \[°CA\].
    pub min_duration_deg: f64,
    /// Multiplier on the delivered fuel of each cylinder (injector imbalance); empty = all 1.
    #[serde(default)]
    pub cylinder_fuel_factors: Vec<f64>,
}

/// Fuel-pump map: bilinear in rack position and pump speed.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct PumpCfg {
    /// Rack positions of the table, increasing \[% of full travel\].
    pub rack_pct: Vec<f64>,
    /// Engine speeds of the table, increasing \[rpm\].
    pub speed_rpm: Vec<f64>,
    /// Fuel per stroke, one row per rack position, one column per speed \[mg\].
    pub fuel_mg_per_stroke: Vec<Vec<f64>>,
}

/// Combustion law selection.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct CombustionCfg {
    /// `whitehouse_way` or `watson`.
    pub model: String,
    /// Whitehouse–Way constants.
    pub whitehouse_way: WhitehouseWayCfg,
    /// Watson double-Wiebe constants.
    pub watson: WatsonCfg,
    /// Ignition delay correlation.
    pub ignition_delay: IgnitionDelayCfg,
}

/// Whitehouse–Way preparation and reaction constants.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct WhitehouseWayCfg {
    /// Preparation constant K \[kg^(1−x−y)·s⁻¹·bar^(−m)\] per kg-based masses (calibrated).
    pub k_prep: f64,
    /// Exponent x of unprepared fuel.
    pub x_exp: f64,
    /// Exponent m of the oxygen partial pressure \[bar\].
    pub o2_exp: f64,
    /// Reaction constant K' \[K^0.5·rpm·s⁻¹·bar⁻¹\] (calibrated).
    pub k_react: f64,
    /// Activation temperature \[K\].
    pub act_temp_k: f64,
    /// NTUA's spray-quality coupling of the preparation constant (physics.md §5.1, §5.4):
    /// `K = K_ref (SMD_ref/SMD)^n`, SMD by Hiroyasu & Kadota at each injection. Absent:
    /// `K = K_ref` (the shipped MWM model, calibrated without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spray_coupling: Option<SprayCouplingCfg>,
}

/// Reference of the spray coupling: the injection at which `K = K_ref`.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct SprayCouplingCfg {
    /// Exponent n of `(SMD_ref/SMD)^n` \[-\] (2.5 per the source papers).
    pub smd_exponent: f64,
    /// Fuel per stroke of the reference injection \[mg\].
    pub reference_fuel_mg: f64,
    /// Gas density in the injection chamber at the reference SOI \[kg/m³\].
    pub reference_density_kg_m3: f64,
    /// Engine speed of the reference injection \[rpm\].
    pub reference_speed_rpm: f64,
}

/// Watson double-Wiebe constants.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct WatsonCfg {
    /// Combustion duration \[°CA\].
    pub duration_deg: f64,
    /// Premixed fraction constants a, b, c (β = 1 − a φ^b / τ_id^c).
    pub a: f64,
    /// See `a`.
    pub b: f64,
    /// See `a`.
    pub c: f64,
}

/// Ignition delay.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct IgnitionDelayCfg {
    /// `hardenberg_hase`, `wolfer`, `watson` or `assanis`.
    pub correlation: String,
    /// Cetane number (Hardenberg–Hase).
    pub cetane_number: f64,
    /// Multiplier on the correlation's delay (calibration).
    pub multiplier: f64,
}

/// Heat-transfer correlation.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct HeatTransferCfg {
    /// `annand` or `woschni`.
    pub model: String,
    /// Annand a (convection).
    pub annand_a: f64,
    /// Annand b (Reynolds exponent).
    pub annand_b: f64,
    /// Annand radiation constant during combustion \[W/m²/K⁴\].
    pub annand_c_radiation: f64,
    /// Multiplier on the coefficient (calibration, and the `heat_transfer_scale` mechanism).
    pub multiplier: f64,
    /// Further multiplier on the prechamber coefficient only (IDI; 1 when absent). The
    /// prechamber velocity scale max(S̄p, |u_throat|) is common practice, not a measured law
    /// (physics.md §6.1 \[F\]), so its level is calibrated separately from the main chamber's.
    #[serde(default = "one")]
    pub prechamber_multiplier: f64,
}

fn one() -> f64 {
    1.0
}

/// Wall thermal nodes (per cylinder, per surface: gas side and coolant side).
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct WallsCfg {
    /// Cylinder head fire deck.
    pub head: WallCfg,
    /// Piston crown (cooled by oil).
    pub piston: WallCfg,
    /// Liner.
    pub liner: WallCfg,
    /// Prechamber wall (IDI only).
    pub prechamber: WallCfg,
}

/// One wall: thickness, conductivity, heat capacity, coolant film.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct WallCfg {
    /// Thickness \[mm\].
    pub thickness_mm: f64,
    /// Thermal conductivity \[W/m/K\].
    pub conductivity_w_mk: f64,
    /// Volumetric heat capacity ρc \[J/m³/K\].
    pub rho_c_j_m3k: f64,
    /// Coolant-side film coefficient \[W/m²/K\].
    pub coolant_htc_w_m2k: f64,
    /// `coolant` or `oil`: which scenario temperature is the sink.
    pub sink: String,
}

/// A plenum.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct PlenumCfg {
    /// Volume \[L\].
    pub volume_l: f64,
}

/// Exhaust manifold branches, one per turbine entry.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct ExhaustCfg {
    /// Volume of each branch \[L\].
    pub branch_volume_l: f64,
    /// Cylinders (1-based) feeding each branch.
    pub branches: Vec<Vec<usize>>,
    /// Wall heat-loss conductance of each branch, hA \[W/K\].
    pub wall_conductance_w_k: f64,
    /// Temperature of the manifold wall surroundings \[K\].
    pub wall_temperature_k: f64,
}

/// Turbocharger.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct TurboCfg {
    /// Compressor map file, relative to the model file.
    pub compressor_map: String,
    /// Turbine map file, relative to the model file.
    pub turbine_map: String,
    /// Rotor inertia \[kg m²\].
    pub inertia_kg_m2: f64,
    /// Mechanical efficiency of the shaft.
    pub mechanical_efficiency: f64,
    /// Multiplier on turbine flow (calibration).
    pub turbine_flow_scale: f64,
    /// Multiplier on turbine efficiency (calibration).
    pub turbine_efficiency_scale: f64,
    /// Multiplier on compressor flow (calibration).
    pub compressor_flow_scale: f64,
    /// Air-filter pressure loss \[bar\].
    pub filter_dp_bar: f64,
    /// Exhaust back pressure above ambient at the turbine outlet \[bar\].
    pub exhaust_backpressure_bar: f64,
    /// Lowest turbocharger speed used in the torque balance \[rpm\].
    pub min_speed_rpm: f64,
}

/// Aftercooler.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct AftercoolerCfg {
    /// Hot-side volume between compressor and cooler core \[L\].
    pub volume_l: f64,
    /// Effectiveness at zero flow.
    pub effectiveness_low_flow: f64,
    /// Effectiveness at the reference flow.
    pub effectiveness_ref_flow: f64,
    /// Reference charge-air flow \[kg/s\].
    pub reference_flow_kg_s: f64,
    /// Pressure drop at the reference flow \[bar\].
    pub pressure_drop_bar_at_ref: f64,
    /// Cooling-water temperature \[K\].
    pub water_temperature_k: f64,
}

/// Friction model.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FrictionCfg {
    /// `rezeka_henein` (instantaneous, per °CA) or `mean_fmep`.
    pub model: String,
    /// Mean fmep at the reference point used to set the constants \[bar\].
    pub fmep_ref_bar: f64,
    /// Reference speed of `fmep_ref_bar` \[rpm\].
    pub reference_speed_rpm: f64,
    /// Speed dependence of the mean fmep: fmep = fmep_ref + k (N − N_ref) \[bar per 1000 rpm\].
    pub fmep_slope_bar_per_1000rpm: f64,
}

/// Crank train.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct CrankCfg {
    /// Total moment of inertia: engine, flywheel and brake \[kg m²\].
    pub total_inertia_kg_m2: f64,
}

/// Mechanical all-speed governor.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct GovernorCfg {
    /// Undamped natural frequency of the rack dynamics \[rad/s\].
    pub natural_frequency_rad_s: f64,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Rack travel per rpm of speed below the set speed \[% per rpm\] (inverse droop).
    pub gain_pct_per_rpm: f64,
    /// Idle (minimum) rack \[%\].
    pub min_rack_pct: f64,
    /// Full-load stop \[%\].
    pub max_rack_pct: f64,
}

/// Hydraulic dynamometer: T = C1 + k(t) ω^s.
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct BrakeCfg {
    /// Constant torque part C1 \[N m\].
    pub c1_nm: f64,
    /// Speed exponent s (2 for a hydraulic brake).
    pub speed_exponent: f64,
    /// Time constant of the brake's water fill that lags the lever \[s\].
    pub fill_time_constant_s: f64,
    /// Full-load torque curve defining "load %": speeds \[rpm\].
    pub full_load_speed_rpm: Vec<f64>,
    /// Full-load torque at those speeds \[N m\].
    pub full_load_torque_nm: Vec<f64>,
}

/// Bosch smoke number BSN = s1 exp(−s2 AFR).
#[derive(Deserialize, Serialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct SmokeCfg {
    /// s1 (calibration).
    pub s1: f64,
    /// s2 (calibration).
    pub s2: f64,
}
