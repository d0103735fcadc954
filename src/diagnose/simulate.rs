//! A model run seen as a test bed sees it: per-°CA channels with the measurement faults of
//! the model's mechanism block applied.

use crate::config::{ModelConfig, ScenarioConfig};
use crate::measured::{MeasuredData, Sidecar, sensors};
use crate::sim::Simulation;
use crate::solver::SolverOptions;
use std::collections::BTreeMap;
use std::path::Path;

/// Run `model` on `scenario` and return its channels sampled every 1 °CA of the transient:
/// `t_s`, unwrapped `crank_deg` and speed, rack, boost, turbocharger speed, boost and exhaust
/// temperatures and the main-chamber pressure of every cylinder. A solver failure is an
/// error carrying the solver's report (time, crank angle, cycle, state).
pub fn simulate(
    model: &ModelConfig,
    model_dir: Option<&Path>,
    scenario: &ScenarioConfig,
    solver: &SolverOptions,
) -> Result<MeasuredData, String> {
    let mut sim = Simulation::new(model, scenario, model_dir).map_err(|e| e.to_string())?;
    sim.solver = solver.clone();
    sim.traces = true;
    sim.progress = false;
    let r = sim.run();
    if let Some(e) = r.error {
        return Err(e.to_string());
    }
    let tr = &r.traces;
    let n = sim.engine.n_cyl;
    let col = |f: &dyn Fn(&crate::sim::recorder::TraceRow) -> f64| tr.iter().map(f).collect::<Vec<f64>>();
    let mut channels = vec![
        ("speed_rpm".to_string(), col(&|t| t.speed_rpm)),
        ("rack_pct".to_string(), col(&|t| t.rack_pct)),
        ("boost_bar".to_string(), col(&|t| t.boost_bar)),
        ("tc_speed_rpm".to_string(), col(&|t| t.tc_speed_rpm)),
        ("T_boost_K".to_string(), col(&|t| t.t_boost_k)),
        ("T_exh_K".to_string(), col(&|t| t.t_exh_k)),
    ];
    for k in 0..n {
        channels.push((format!("p_cyl{}_bar", k + 1), col(&|t| t.p_cyl_bar[k])));
    }
    let mut data = MeasuredData {
        t_s: col(&|t| t.t_s),
        crank_deg: Some(col(&|t| t.crank_deg)),
        channels,
        sidecar: Sidecar { schema_version: 1, scenario: scenario.clone(), sensors: BTreeMap::new() },
    };
    sensors::apply_faults(&model.mechanisms, &mut data);
    Ok(data)
}
