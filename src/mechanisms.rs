//! The mechanism catalogue: every physical or measurement effect the diagnosis can add to a
//! model, with its parameters, units and bounds (`dieselsim mechanisms` prints it).
//!
//! Each parameter has a *neutral* value at which the mechanism changes nothing, so the base
//! model is the extended model at its neutral point: candidate models are nested, which is
//! what makes the likelihood-ratio / BIC comparison in the diagnosis meaningful.

/// Where a mechanism acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A physical submodel of the engine (changes the simulation).
    Engine,
    /// A fault of the measurement chain (changes what the sensors report, not the engine).
    Measurement,
}

/// Which data a mechanism can be diagnosed from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataKind {
    /// Transient test-bed data of the multi-cylinder engine (speed, rack, boost, pressures).
    Transient,
    /// Crank-angle-resolved cylinder pressure only (e.g. a motored single-cylinder trace).
    PressureOnly,
}

/// One parameter of a mechanism.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// Key in the model file's mechanism block and on the command line (`--param key=value`).
    pub key: &'static str,
    /// Unit (SI or named).
    pub unit: &'static str,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Value at which the mechanism has no effect.
    pub neutral: f64,
    /// What it means.
    pub meaning: &'static str,
}

/// One mechanism.
#[derive(Clone, Copy, Debug)]
pub struct MechanismSpec {
    /// Identifier used in model files, reports and tests.
    pub name: &'static str,
    /// Physical or measurement.
    pub kind: Kind,
    /// Data it can be diagnosed from.
    pub data: &'static [DataKind],
    /// What it does and its source.
    pub description: &'static str,
    /// Parameters (1–3).
    pub params: &'static [ParamSpec],
}

const T: &[DataKind] = &[DataKind::Transient];
const TP: &[DataKind] = &[DataKind::Transient, DataKind::PressureOnly];

/// The catalogue, in a fixed order (reports list candidates in this order).
pub const CATALOGUE: &[MechanismSpec] = &[
    MechanismSpec {
        name: "transient_friction",
        kind: Kind::Engine,
        data: T,
        description: "friction torque raised in proportion to the filtered crank acceleration, T_fr (1 + c |a|/a_max) (1998 paper, eq. 2)",
        params: &[ParamSpec {
            key: "c",
            unit: "-",
            lo: 0.0,
            hi: 3.0,
            neutral: 0.0,
            meaning: "transient friction factor (paper: 0.4)",
        }],
    },
    MechanismSpec {
        name: "oil_viscosity_friction",
        kind: Kind::Engine,
        data: T,
        description: "hydrodynamic friction follows the oil's viscosity (Vogel law by SAE grade and temperature; Rezeka–Henein or Stribeck rings): mu_seen = mu_ref (mu/mu_ref)^s",
        params: &[ParamSpec {
            key: "viscosity_exponent",
            unit: "-",
            lo: 0.0,
            hi: 2.0,
            neutral: 0.0,
            meaning: "s: 0 = friction blind to the oil, 1 = full viscosity dependence",
        }],
    },
    MechanismSpec {
        name: "transient_compressor",
        kind: Kind::Engine,
        data: T,
        description: "compressor pressure ratio lowered while the rotor accelerates, PR_st (1 - c a_tc/a_max) (1998 paper, eq. 4)",
        params: &[ParamSpec {
            key: "c",
            unit: "-",
            lo: 0.0,
            hi: 3.0,
            neutral: 0.0,
            meaning: "transient compressor factor (paper: 1)",
        }],
    },
    MechanismSpec {
        name: "aftercooler_inertia",
        kind: Kind::Engine,
        data: T,
        description: "aftercooler outlet temperature lags its steady value, first order (1998 paper, eq. 3)",
        params: &[ParamSpec {
            key: "time_constant_s",
            unit: "s",
            lo: 0.0,
            hi: 20.0,
            neutral: 0.0,
            meaning: "thermal time constant of the cooler",
        }],
    },
    MechanismSpec {
        name: "brake_load_lag",
        kind: Kind::Engine,
        data: T,
        description: "the hydraulic brake fills more slowly than modelled: extra first-order lag added to its fill time constant",
        params: &[ParamSpec {
            key: "extra_lag_s",
            unit: "s",
            lo: 0.0,
            hi: 3.0,
            neutral: 0.0,
            meaning: "added fill time constant",
        }],
    },
    MechanismSpec {
        name: "injector_imbalance",
        kind: Kind::Engine,
        data: T,
        description: "one cylinder's injector delivers more or less fuel than the others",
        params: &[
            ParamSpec {
                key: "cylinder",
                unit: "-",
                lo: 1.0,
                hi: 16.0,
                neutral: 1.0,
                meaning: "cylinder number (discrete; fitted by enumeration)",
            },
            ParamSpec {
                key: "fuel_delta",
                unit: "-",
                lo: -0.4,
                hi: 0.4,
                neutral: 0.0,
                meaning: "relative change of that cylinder's fuel",
            },
        ],
    },
    MechanismSpec {
        name: "wall_thermal_inertia",
        kind: Kind::Engine,
        data: T,
        description: "the combustion-chamber walls store more or less heat than modelled: heat capacity of every wall node scaled",
        params: &[ParamSpec {
            key: "capacity_scale",
            unit: "-",
            lo: 0.1,
            hi: 10.0,
            neutral: 1.0,
            meaning: "multiplier on rho c of the walls",
        }],
    },
    MechanismSpec {
        name: "injection_timing_offset",
        kind: Kind::Engine,
        data: T,
        description: "dynamic start of injection later (positive) or earlier than the model's, at every speed",
        params: &[ParamSpec {
            key: "retard_deg",
            unit: "degCA",
            lo: -6.0,
            hi: 6.0,
            neutral: 0.0,
            meaning: "SOI retard",
        }],
    },
    MechanismSpec {
        name: "turbo_inertia",
        kind: Kind::Engine,
        data: T,
        description: "turbocharger rotor polar inertia differs from the model's",
        params: &[ParamSpec {
            key: "inertia_scale",
            unit: "-",
            lo: 0.25,
            hi: 4.0,
            neutral: 1.0,
            meaning: "multiplier on the rotor inertia",
        }],
    },
    MechanismSpec {
        name: "governor_dynamics",
        kind: Kind::Engine,
        data: T,
        description: "mechanical governor slower or faster than modelled: natural frequency of the rack dynamics scaled",
        params: &[ParamSpec {
            key: "frequency_scale",
            unit: "-",
            lo: 0.2,
            hi: 4.0,
            neutral: 1.0,
            meaning: "multiplier on the governor natural frequency",
        }],
    },
    MechanismSpec {
        name: "heat_transfer_scale",
        kind: Kind::Engine,
        data: TP,
        description: "gas-to-wall heat transfer coefficient scaled (Annand/Woschni constant uncertain by ±30 % in the literature)",
        params: &[ParamSpec {
            key: "scale",
            unit: "-",
            lo: 0.2,
            hi: 4.0,
            neutral: 1.0,
            meaning: "multiplier on the heat-transfer coefficient",
        }],
    },
    MechanismSpec {
        name: "blowby",
        kind: Kind::Engine,
        data: TP,
        description: "gas leaks past the rings to the crankcase through an equivalent orifice (isentropic nozzle, crankcase at ambient)",
        params: &[ParamSpec {
            key: "area_mm2",
            unit: "mm^2",
            lo: 0.0,
            hi: 5.0,
            neutral: 0.0,
            meaning: "equivalent leak area C_d A",
        }],
    },
    MechanismSpec {
        name: "effective_compression_ratio",
        kind: Kind::Engine,
        data: TP,
        description: "clearance volume differs from nominal (gasket, carbon, piston crown), so does the compression ratio",
        params: &[ParamSpec {
            key: "delta",
            unit: "-",
            lo: -4.0,
            hi: 4.0,
            neutral: 0.0,
            meaning: "change of the compression ratio",
        }],
    },
    MechanismSpec {
        name: "pressure_tdc_offset",
        kind: Kind::Measurement,
        data: TP,
        description: "crank-angle encoder misaligned with TDC: the recorded pressure at angle theta is the true pressure at theta + offset",
        params: &[ParamSpec {
            key: "offset_deg",
            unit: "degCA",
            lo: -3.0,
            hi: 3.0,
            neutral: 0.0,
            meaning: "phase error of the pressure trace",
        }],
    },
    MechanismSpec {
        name: "pressure_pegging_offset",
        kind: Kind::Measurement,
        data: TP,
        description: "piezoelectric pressure trace pegged wrongly: a constant is added to the true pressure",
        params: &[ParamSpec {
            key: "offset_bar",
            unit: "bar",
            lo: -3.0,
            hi: 3.0,
            neutral: 0.0,
            meaning: "pegging error",
        }],
    },
    MechanismSpec {
        name: "sensor_lag",
        kind: Kind::Measurement,
        data: T,
        description: "slow boost-pressure sensor or long pneumatic line: the recorded boost is a first-order lag of the true one",
        params: &[ParamSpec {
            key: "time_constant_s",
            unit: "s",
            lo: 0.0,
            hi: 1.0,
            neutral: 0.0,
            meaning: "sensor time constant",
        }],
    },
];

/// Look a mechanism up by name.
pub fn find(name: &str) -> Option<&'static MechanismSpec> {
    CATALOGUE.iter().find(|m| m.name == name)
}

/// The catalogue as a table (for `dieselsim mechanisms`).
pub fn catalogue_table() -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "| mechanism | kind | data | parameter | unit | bounds | neutral | meaning |\n|---|---|---|---|---|---|---|---|\n",
    );
    for m in CATALOGUE {
        let kind = match m.kind {
            Kind::Engine => "engine",
            Kind::Measurement => "measurement",
        };
        let data: Vec<&str> = m
            .data
            .iter()
            .map(|d| match d {
                DataKind::Transient => "transient",
                DataKind::PressureOnly => "pressure-only",
            })
            .collect();
        for (i, p) in m.params.iter().enumerate() {
            let (name, kind, data) = if i == 0 { (m.name, kind, data.join(", ")) } else { ("", "", String::new()) };
            let _ = writeln!(
                s,
                "| {name} | {kind} | {data} | {} | {} | [{}, {}] | {} | {} |",
                p.key, p.unit, p.lo, p.hi, p.neutral, p.meaning
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catalogue_is_complete_and_well_formed() {
        let required = [
            "transient_friction",
            "oil_viscosity_friction",
            "transient_compressor",
            "aftercooler_inertia",
            "brake_load_lag",
            "injector_imbalance",
            "wall_thermal_inertia",
            "injection_timing_offset",
            "turbo_inertia",
            "governor_dynamics",
            "pressure_tdc_offset",
            "pressure_pegging_offset",
            "sensor_lag",
            "heat_transfer_scale",
            "blowby",
            "effective_compression_ratio",
        ];
        for r in required {
            assert!(find(r).is_some(), "{r} missing");
        }
        for m in CATALOGUE {
            assert!((1..=3).contains(&m.params.len()), "{}", m.name);
            for p in m.params {
                assert!(p.lo < p.hi && (p.lo..=p.hi).contains(&p.neutral), "{}.{}", m.name, p.key);
            }
        }
        let names: std::collections::BTreeSet<_> = CATALOGUE.iter().map(|m| m.name).collect();
        assert_eq!(names.len(), CATALOGUE.len(), "duplicate names");
    }
}
