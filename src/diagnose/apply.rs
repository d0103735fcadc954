//! Switching a catalogue mechanism on in a model file, at given parameter values.

use crate::config::ModelConfig;
use crate::config::model::*;
use crate::mechanisms::{MechanismSpec, find};

/// Constants of the 1998 paper's correction laws that the diagnosis does not fit (only the
/// factor c is fitted): transient friction α_max = 5 rad/s² with a 0.1 s filter; transient
/// compressor a_max = 2·10⁴ rad/s² with a 0.05 s filter. [F: chosen so that c ≈ 0.4 and
/// c ≈ 1 give visible but moderate corrections on the MWM transients]
const FRICTION_ALPHA_MAX: f64 = 5.0;
const FRICTION_FILTER_S: f64 = 0.1;
const COMPRESSOR_ACCEL_MAX: f64 = 2.0e4;
const COMPRESSOR_FILTER_S: f64 = 0.05;

/// `model` with mechanism `name` on at `values` (one per catalogue parameter, in order).
/// A mechanism already in the model is replaced.
pub fn with_mechanism(model: &ModelConfig, name: &str, values: &[f64]) -> Result<ModelConfig, String> {
    let spec = find(name).ok_or_else(|| format!("\"{name}\" is not a mechanism: see `dieselsim mechanisms`"))?;
    if values.len() != spec.params.len() {
        return Err(format!("{name}: {} values given, expected {}", values.len(), spec.params.len()));
    }
    let v = |i: usize| values[i];
    let mut m = model.clone();
    let mc = &mut m.mechanisms;
    match name {
        "transient_friction" => {
            mc.transient_friction = Some(TransientFrictionCfg {
                c: v(0),
                alpha_max_rad_s2: FRICTION_ALPHA_MAX,
                filter_time_s: FRICTION_FILTER_S,
            })
        }
        "oil_viscosity_friction" => {
            let ring = mc.oil_viscosity_friction.as_ref().map_or("rezeka_henein".to_string(), |o| o.ring_model.clone());
            mc.oil_viscosity_friction = Some(OilViscosityFrictionCfg { ring_model: ring, viscosity_exponent: v(0) })
        }
        "transient_compressor" => {
            mc.transient_compressor = Some(TransientCompressorCfg {
                c: v(0),
                accel_max_rad_s2: COMPRESSOR_ACCEL_MAX,
                filter_time_s: COMPRESSOR_FILTER_S,
            })
        }
        // A lag shorter than 1 ms is no lag; the state equation needs τ > 0.
        "aftercooler_inertia" => {
            mc.aftercooler_inertia = (v(0) >= 1e-3).then_some(AftercoolerInertiaCfg { time_constant_s: v(0) })
        }
        "brake_load_lag" => mc.brake_load_lag = Some(BrakeLoadLagCfg { extra_lag_s: v(0) }),
        "injector_imbalance" => {
            mc.injector_imbalance = Some(InjectorImbalanceCfg { cylinder: v(0).round(), fuel_delta: v(1) })
        }
        "wall_thermal_inertia" => mc.wall_thermal_inertia = Some(WallThermalInertiaCfg { capacity_scale: v(0) }),
        "injection_timing_offset" => mc.injection_timing_offset = Some(InjectionTimingOffsetCfg { retard_deg: v(0) }),
        "turbo_inertia" => mc.turbo_inertia = Some(TurboInertiaCfg { inertia_scale: v(0) }),
        "governor_dynamics" => mc.governor_dynamics = Some(GovernorDynamicsCfg { frequency_scale: v(0) }),
        "heat_transfer_scale" => mc.heat_transfer_scale = Some(HeatTransferScaleCfg { scale: v(0) }),
        "blowby" => mc.blowby = Some(BlowbyCfg { area_mm2: v(0) }),
        "effective_compression_ratio" => {
            mc.effective_compression_ratio = Some(EffectiveCompressionRatioCfg { delta: v(0) })
        }
        "pressure_tdc_offset" => mc.pressure_tdc_offset = Some(PressureTdcOffsetCfg { offset_deg: v(0) }),
        "pressure_pegging_offset" => mc.pressure_pegging_offset = Some(PressurePeggingOffsetCfg { offset_bar: v(0) }),
        "sensor_lag" => mc.sensor_lag = Some(SensorLagCfg { time_constant_s: v(0) }),
        _ => return Err(format!("\"{name}\" has no model block")),
    }
    Ok(m)
}

/// Whether the model already has mechanism `name` on.
pub fn has_mechanism(model: &ModelConfig, name: &str) -> bool {
    serde_json::to_value(&model.mechanisms).ok().and_then(|v| v.get(name).cloned()).is_some_and(|b| !b.is_null())
}

/// Parse `--mechanism NAME` and `--param [NAME.]KEY=VALUE` arguments into (spec, values):
/// a key without a mechanism prefix must belong to exactly one of the named mechanisms,
/// and every parameter of every named mechanism needs a value.
pub fn parse_mechanism_args(
    names: &[String],
    params: &[String],
) -> Result<Vec<(&'static MechanismSpec, Vec<f64>)>, String> {
    let mut out: Vec<(&'static MechanismSpec, Vec<Option<f64>>)> = Vec::new();
    for n in names {
        let spec =
            find(n).ok_or_else(|| format!("--mechanism: \"{n}\" is not a mechanism: see `dieselsim mechanisms`"))?;
        out.push((spec, vec![None; spec.params.len()]));
    }
    for p in params {
        let (lhs, rhs) =
            p.split_once('=').ok_or_else(|| format!("--param: \"{p}\" is not KEY=VALUE (or MECHANISM.KEY=VALUE)"))?;
        let value: f64 = rhs.trim().parse().map_err(|_| format!("--param {lhs}: \"{rhs}\" is not a number"))?;
        let (mech, key) = match lhs.split_once('.') {
            Some((m, k)) => (Some(m), k),
            None => (None, lhs),
        };
        let hits: Vec<usize> = out
            .iter()
            .enumerate()
            .filter(|(_, (s, _))| mech.is_none_or(|m| m == s.name) && s.params.iter().any(|q| q.key == key))
            .map(|(i, _)| i)
            .collect();
        let i = match hits.as_slice() {
            [i] => *i,
            [] => return Err(format!("--param {lhs}: no --mechanism given has a parameter \"{key}\"")),
            _ => return Err(format!("--param {lhs}: ambiguous, write MECHANISM.{key}=VALUE")),
        };
        let (spec, vals) = &mut out[i];
        let j = spec.params.iter().position(|q| q.key == key).unwrap_or(0);
        let q = &spec.params[j];
        if !(q.lo..=q.hi).contains(&value) {
            return Err(format!(
                "--param {}.{key}: {value} is out of range: expected {} from {} to {}",
                spec.name, q.meaning, q.lo, q.hi
            ));
        }
        vals[j] = Some(value);
    }
    out.into_iter()
        .map(|(s, vals)| {
            let mut v = Vec::new();
            for (q, x) in s.params.iter().zip(vals) {
                v.push(x.ok_or_else(|| {
                    format!("--mechanism {}: expected --param {}=VALUE ({} in {})", s.name, q.key, q.meaning, q.unit)
                })?);
            }
            Ok((s, v))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_catalogue_mechanism_has_a_block_and_round_trips_through_json() {
        let base = crate::config::default_model();
        for spec in crate::mechanisms::CATALOGUE {
            let vals: Vec<f64> = spec
                .params
                .iter()
                .map(|p| if p.key == "cylinder" { 2.0 } else { p.neutral + 0.3 * (p.hi - p.neutral) })
                .collect();
            let m = with_mechanism(&base, spec.name, &vals).unwrap();
            assert!(has_mechanism(&m, spec.name) || spec.name == "aftercooler_inertia", "{}", spec.name);
            let text = serde_json::to_string(&m).unwrap();
            let back = crate::config::model_from_str(&text, "x").unwrap();
            assert!(has_mechanism(&back, spec.name), "{}", spec.name);
        }
    }

    #[test]
    fn mechanism_arguments_are_parsed_and_checked() {
        let names = vec!["turbo_inertia".to_string(), "sensor_lag".to_string()];
        let got = parse_mechanism_args(&names, &["inertia_scale=1.5".into(), "time_constant_s=0.2".into()]).unwrap();
        assert_eq!(got[0].1, vec![1.5]);
        assert_eq!(got[1].1, vec![0.2]);
        let e = parse_mechanism_args(&names, &["inertia_scale=1.5".into()]).unwrap_err();
        assert!(e.contains("time_constant_s"), "{e}");
        let e = parse_mechanism_args(&names, &["inertia_scale=9".into(), "time_constant_s=0.2".into()]).unwrap_err();
        assert!(e.contains("out of range"), "{e}");
        let e = parse_mechanism_args(&["nope".to_string()], &[]).unwrap_err();
        assert!(e.contains("not a mechanism"), "{e}");
        let two = vec!["aftercooler_inertia".to_string(), "sensor_lag".to_string()];
        let e = parse_mechanism_args(&two, &["time_constant_s=0.2".into()]).unwrap_err();
        assert!(e.contains("ambiguous"), "{e}");
        let ok = parse_mechanism_args(
            &two,
            &["sensor_lag.time_constant_s=0.2".into(), "aftercooler_inertia.time_constant_s=2".into()],
        );
        assert!(ok.is_ok(), "{ok:?}");
    }
}
