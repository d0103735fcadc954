//! Engine mechanisms that are parameter changes: the model the engine is built from is the
//! model file with these applied. Mechanisms that need equations of their own (transient
//! friction and compressor, aftercooler inertia, oil viscosity, blowby) are carried into
//! [`super::build::Mechanisms`] instead; measurement faults do not touch the engine at all.

use crate::config::model::ModelConfig;

/// The model with every parameter-change mechanism of its `mechanisms` block applied:
/// * `brake_load_lag`: brake fill time constant τ + Δτ;
/// * `injector_imbalance`: that cylinder's fuel factor × (1 + δ);
/// * `wall_thermal_inertia`: ρc of every wall × s;
/// * `injection_timing_offset`: SOI before TDC − retard;
/// * `turbo_inertia`: rotor inertia × s;
/// * `governor_dynamics`: governor natural frequency × s;
/// * `heat_transfer_scale`: heat-transfer multiplier × s;
/// * `effective_compression_ratio`: compression ratio + Δ.
///
/// Each is the identity at its neutral value (see [`crate::mechanisms::CATALOGUE`]).
pub fn effective_model(m: &ModelConfig) -> ModelConfig {
    let mut e = m.clone();
    let mech = &m.mechanisms;
    if let Some(b) = &mech.brake_load_lag {
        e.brake.fill_time_constant_s += b.extra_lag_s;
    }
    if let Some(ii) = &mech.injector_imbalance {
        let n = m.cylinders.n_cylinders;
        if e.injection.cylinder_fuel_factors.is_empty() {
            e.injection.cylinder_fuel_factors = vec![1.0; n];
        }
        let k = (ii.cylinder.round() as usize).clamp(1, n) - 1;
        e.injection.cylinder_fuel_factors[k] *= 1.0 + ii.fuel_delta;
    }
    if let Some(w) = &mech.wall_thermal_inertia {
        for wall in [&mut e.walls.head, &mut e.walls.piston, &mut e.walls.liner, &mut e.walls.prechamber] {
            wall.rho_c_j_m3k *= w.capacity_scale;
        }
    }
    if let Some(t) = &mech.injection_timing_offset {
        e.injection.soi_deg_btdc -= t.retard_deg;
    }
    if let Some(t) = &mech.turbo_inertia {
        e.turbocharger.inertia_kg_m2 *= t.inertia_scale;
    }
    if let Some(g) = &mech.governor_dynamics {
        e.governor.natural_frequency_rad_s *= g.frequency_scale;
    }
    if let Some(h) = &mech.heat_transfer_scale {
        e.heat_transfer.multiplier *= h.scale;
    }
    if let Some(c) = &mech.effective_compression_ratio {
        e.cylinders.compression_ratio += c.delta;
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::model::*;

    #[test]
    fn neutral_values_change_nothing_and_others_change_their_parameter() {
        let base = crate::config::default_model();
        let mut m = base.clone();
        m.mechanisms.turbo_inertia = Some(TurboInertiaCfg { inertia_scale: 1.0 });
        m.mechanisms.injection_timing_offset = Some(InjectionTimingOffsetCfg { retard_deg: 0.0 });
        m.mechanisms.effective_compression_ratio = Some(EffectiveCompressionRatioCfg { delta: 0.0 });
        let e = effective_model(&m);
        assert_eq!(serde_json::to_value(&e.turbocharger).unwrap(), serde_json::to_value(&base.turbocharger).unwrap());
        assert_eq!(e.injection.soi_deg_btdc, base.injection.soi_deg_btdc);
        assert_eq!(e.cylinders.compression_ratio, base.cylinders.compression_ratio);

        m.mechanisms.turbo_inertia = Some(TurboInertiaCfg { inertia_scale: 2.0 });
        m.mechanisms.injector_imbalance = Some(InjectorImbalanceCfg { cylinder: 3.0, fuel_delta: 0.1 });
        m.mechanisms.injection_timing_offset = Some(InjectionTimingOffsetCfg { retard_deg: 2.0 });
        let e = effective_model(&m);
        assert_eq!(e.turbocharger.inertia_kg_m2, 2.0 * base.turbocharger.inertia_kg_m2);
        assert_eq!(e.injection.soi_deg_btdc, base.injection.soi_deg_btdc - 2.0);
        let f = &e.injection.cylinder_fuel_factors;
        assert_eq!(f.len(), 6);
        assert!((f[2] - 1.1).abs() < 1e-15 && f.iter().enumerate().all(|(i, v)| i == 2 || *v == 1.0));
    }
}
