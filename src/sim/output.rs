//! Writing a run's results: `cycles.csv`, `summary.json` and (optionally) `traces.csv`.
//! Numbers are printed with Rust's shortest round-trip format, so identical runs give
//! byte-identical files.

use super::Simulation;
use super::runner::RunResult;
use crate::error::SimError;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

fn io_err(path: &Path, source: std::io::Error) -> SimError {
    SimError::Io { path: path.display().to_string(), source }
}

/// `cycles.csv` text of the transient cycles.
pub fn cycles_csv(sim: &Simulation, r: &RunResult) -> String {
    records_csv(sim, &r.cycles)
}

/// CSV text of a list of cycle records.
pub fn records_csv(sim: &Simulation, cycles: &[super::CycleRecord]) -> String {
    let n = sim.engine.n_cyl;
    let mut s = String::from(
        "cycle,t_s,speed_rpm,rack_pct,boost_bar,tc_speed_rpm,imep_bar,bmep_bar,brake_torque_nm,afr,smoke_bsn",
    );
    for k in 1..=n {
        let _ = write!(s, ",fuel_mg_cyl{k}");
    }
    for k in 1..=n {
        let _ = write!(s, ",pmax_bar_cyl{k}");
    }
    if sim.engine.idi {
        for k in 1..=n {
            let _ = write!(s, ",pmax_pre_bar_cyl{k}");
        }
    }
    s.push_str(",friction_torque_nm,energy_rel_error,compressor_flow_kg_s,compressor_pr\n");
    for c in cycles {
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            c.cycle,
            c.t_s,
            c.speed_rpm,
            c.rack_pct,
            c.boost_bar,
            c.tc_speed_rpm,
            c.imep_bar,
            c.bmep_bar,
            c.brake_torque_nm,
            c.afr,
            c.smoke_bsn
        );
        for v in c.fuel_mg.iter().chain(c.pmax_bar.iter()).chain(c.pmax_pre_bar.iter()) {
            let _ = write!(s, ",{v}");
        }
        let _ = writeln!(
            s,
            ",{},{},{},{}",
            c.friction_torque_nm, c.energy_rel_error, c.compressor_flow_kg_s, c.compressor_pr
        );
    }
    s
}

/// `traces.csv` text (1 °CA samples).
pub fn traces_csv(sim: &Simulation, r: &RunResult) -> String {
    let n = sim.engine.n_cyl;
    let mut s = String::from("t_s,crank_deg,speed_rpm,rack_pct,boost_bar,tc_speed_rpm,T_boost_K,T_exh_K");
    for k in 1..=n {
        let _ = write!(s, ",p_cyl{k}_bar");
    }
    if sim.engine.idi {
        for k in 1..=n {
            let _ = write!(s, ",p_pre_cyl{k}_bar");
        }
    }
    s.push('\n');
    for t in &r.traces {
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{}",
            t.t_s, t.crank_deg, t.speed_rpm, t.rack_pct, t.boost_bar, t.tc_speed_rpm, t.t_boost_k, t.t_exh_k
        );
        for v in t.p_cyl_bar.iter().chain(t.p_pre_bar.iter()) {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// Summary metrics of the transient.
pub fn summary_json(sim: &Simulation, r: &RunResult) -> serde_json::Value {
    let cy = &r.cycles;
    let initial = r.steady.as_ref().map(|s| s.speed_rpm).unwrap_or(f64::NAN);
    let speeds: Vec<f64> = cy.iter().map(|c| c.speed_rpm).collect();
    let min_speed = speeds.iter().copied().fold(f64::INFINITY, f64::min);
    let final_speed = speeds.last().copied().unwrap_or(f64::NAN);
    let droop = |s: f64| 100.0 * (initial - s) / initial;
    let max_smoke = cy.iter().map(|c| c.smoke_bsn).fold(0.0, f64::max);
    let max_pmax = cy.iter().flat_map(|c| c.pmax_bar.iter().copied()).fold(0.0, f64::max);
    let mut stats = serde_json::to_value(&r.stats).unwrap_or(json!({}));
    stats["steps_per_cycle"] = json!(r.stats.steps as f64 / (cy.len() + r.steady_cycles.len()).max(1) as f64);
    stats["transient_wall_time_s"] = json!(r.transient_wall_time_s);
    json!({
        "model": sim.engine.name,
        "solver": stats,
        "conservation": {
            "mass_rel_error": r.mass_rel_error,
            "energy_rel_error": r.energy_rel_error,
        },
        "metrics": {
            "initial_speed_rpm": initial,
            "min_speed_rpm": min_speed,
            "final_speed_rpm": final_speed,
            "max_speed_droop_pct": droop(min_speed),
            "final_speed_droop_pct": droop(final_speed),
            "boost_initial_bar": r.steady.as_ref().map(|s| s.boost_bar).unwrap_or(f64::NAN),
            "boost_final_bar": cy.last().map(|c| c.boost_bar).unwrap_or(f64::NAN),
            "max_smoke_bsn": max_smoke,
            "max_pmax_bar": max_pmax,
            "cycles": cy.len(),
        },
        "steady_state": r.steady,
        "transient_events": r.transient_events,
        "map_extrapolation_steps": r.map_extrapolation_steps,
        "map_extrapolation_by_kind": r.map_extrapolation_by_kind,
        "error": r.error.as_ref().map(|e| e.to_string()),
    })
}

/// Write all outputs into `dir` (created if needed).
pub fn write_outputs(dir: &Path, sim: &Simulation, r: &RunResult) -> Result<(), SimError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let p = dir.join("cycles.csv");
    std::fs::write(&p, cycles_csv(sim, r)).map_err(|e| io_err(&p, e))?;
    let p = dir.join("steady_cycles.csv");
    std::fs::write(&p, records_csv(sim, &r.steady_cycles)).map_err(|e| io_err(&p, e))?;
    let p = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&summary_json(sim, r)).unwrap_or_default();
    std::fs::write(&p, text).map_err(|e| io_err(&p, e))?;
    if sim.traces {
        let p = dir.join("traces.csv");
        std::fs::write(&p, traces_csv(sim, r)).map_err(|e| io_err(&p, e))?;
    }
    Ok(())
}
