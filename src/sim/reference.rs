//! `dieselsim reference`: a tight-tolerance run with the estimated error of each output
//! channel, from a second run at a 10× tighter tolerance. If the error were proportional to
//! rtol, err(R) ≈ |y(R) − y(R/10)|·10/9; but below rtol ≈ 1e-7 the measured convergence of
//! per-cycle outputs is irregular (the per-cycle speed error was 2.8e-5 rpm at 1e-8 and
//! 2.3e-5 rpm at 1e-9 against 1e-11), so the estimate reported is ten times the largest
//! difference over the neighbouring cycles ([`WINDOW_CYCLES`]) plus a round-off floor (1e-12
//! of the value); the tests check it bounds the distance to a run 1000× tighter.

use super::Simulation;
use super::recorder::CycleRecord;
use super::runner::RunResult;
use super::study::{StudyCase, run_cases};
use crate::error::SimError;
use crate::solver::Method;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Safety factor of the estimate over the observed difference.
pub const SAFETY: f64 = 10.0;

/// Estimated absolute errors of one cycle's outputs.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CycleEstimate {
    /// Cycle number.
    pub cycle: i64,
    /// Speed \[rpm\].
    pub speed_rpm: f64,
    /// Boost \[bar\].
    pub boost_bar: f64,
    /// Turbocharger speed \[rpm\].
    pub tc_speed_rpm: f64,
    /// imep \[bar\].
    pub imep_bar: f64,
    /// Peak pressure per cylinder \[bar\].
    pub pmax_bar: Vec<f64>,
}

/// A reference run and its error estimate.
pub struct Reference {
    /// Tolerance of the reference.
    pub rtol: f64,
    /// The reference run.
    pub run: RunResult,
    /// The check run at rtol/10.
    pub check: RunResult,
    /// Per-cycle estimates.
    pub estimate: Vec<CycleEstimate>,
    /// The largest estimate of each channel.
    pub max_estimate: CycleEstimate,
}

/// Half-width of the cycle window over which the estimate takes the largest difference.
///
/// Why: the per-cycle difference of two tolerances can cross zero where the true error does
/// not (measured, 1 s of the default transient against rtol 1e-11: cycle 1's speed error was
/// −1.46e-5 rpm at rtol 1e-7 and −1.51e-5 rpm at 1e-8, a difference of 5e-7, so ten times the
/// difference, 5e-6, was below the true error). The global error varies smoothly from cycle to
/// cycle, so the envelope of the differences over the neighbouring cycles is the estimate.
pub const WINDOW_CYCLES: usize = 2;

fn raw(a: f64, b: f64) -> f64 {
    (a - b).abs()
}

/// `SAFETY` × the largest of `d` over the cycles within [`WINDOW_CYCLES`] of each cycle, plus
/// a round-off floor of 1e-12 of the value.
fn envelope(d: &[f64], values: &[f64]) -> Vec<f64> {
    (0..d.len())
        .map(|k| {
            let lo = k.saturating_sub(WINDOW_CYCLES);
            let hi = (k + WINDOW_CYCLES + 1).min(d.len());
            SAFETY * d[lo..hi].iter().fold(0.0_f64, |m, &x| m.max(x)) + 1e-12 * values[k].abs()
        })
        .collect()
}

/// Per-cycle error estimates of `a` from the tighter run `b`: per channel, [`SAFETY`] times
/// the largest difference within [`WINDOW_CYCLES`] cycles.
pub fn estimate(a: &[CycleRecord], b: &[CycleRecord]) -> Vec<CycleEstimate> {
    let n = a.len().min(b.len());
    let channel = |f: &dyn Fn(&CycleRecord) -> f64| -> Vec<f64> {
        let d: Vec<f64> = (0..n).map(|k| raw(f(&a[k]), f(&b[k]))).collect();
        let v: Vec<f64> = (0..n).map(|k| f(&a[k])).collect();
        envelope(&d, &v)
    };
    let speed = channel(&|c| c.speed_rpm);
    let boost = channel(&|c| c.boost_bar);
    let tc = channel(&|c| c.tc_speed_rpm);
    let imep = channel(&|c| c.imep_bar);
    let n_cyl = a.first().map_or(0, |c| c.pmax_bar.len());
    let pmax: Vec<Vec<f64>> = (0..n_cyl).map(|j| channel(&|c| c.pmax_bar.get(j).copied().unwrap_or(0.0))).collect();
    (0..n)
        .map(|k| CycleEstimate {
            cycle: a[k].cycle,
            speed_rpm: speed[k],
            boost_bar: boost[k],
            tc_speed_rpm: tc[k],
            imep_bar: imep[k],
            pmax_bar: pmax.iter().map(|p| p[k]).collect(),
        })
        .collect()
}

/// Run the reference at `rtol` and the check at `rtol/10` (on two threads).
pub fn reference(sim: &Simulation, rtol: f64) -> Result<Reference, SimError> {
    // Both runs start from one steady start (found at the check tolerance), so the estimate
    // measures the transient's integration error alone.
    let sim = &match &sim.start {
        Some(_) => sim.clone(),
        None => {
            let first = run_cases(sim, &[StudyCase { method: Method::Bdf, rtol: rtol / 10.0, step_deg: 0.0 }], 1);
            let mut s = sim.clone();
            s.start = first.first().and_then(|r| r.start.clone());
            s
        }
    };
    let cases = [
        StudyCase { method: Method::Bdf, rtol, step_deg: 0.0 },
        StudyCase { method: Method::Bdf, rtol: rtol / 10.0, step_deg: 0.0 },
    ];
    let mut runs = run_cases(sim, &cases, 2);
    let check = runs
        .pop()
        .ok_or_else(|| SimError::Io { path: "(check run)".into(), source: std::io::Error::other("missing") })?;
    let run = runs
        .pop()
        .ok_or_else(|| SimError::Io { path: "(reference run)".into(), source: std::io::Error::other("missing") })?;
    if let Some(e) = run.error.as_ref().or(check.error.as_ref()) {
        return Err(SimError::Io { path: "(reference run)".into(), source: std::io::Error::other(e.to_string()) });
    }
    let estimate = estimate(&run.cycles, &check.cycles);
    let mut max = CycleEstimate { cycle: -1, pmax_bar: vec![0.0; sim.engine.n_cyl], ..Default::default() };
    for e in &estimate {
        max.speed_rpm = max.speed_rpm.max(e.speed_rpm);
        max.boost_bar = max.boost_bar.max(e.boost_bar);
        max.tc_speed_rpm = max.tc_speed_rpm.max(e.tc_speed_rpm);
        max.imep_bar = max.imep_bar.max(e.imep_bar);
        for (m, v) in max.pmax_bar.iter_mut().zip(&e.pmax_bar) {
            *m = m.max(*v);
        }
    }
    Ok(Reference { rtol, run, check, estimate, max_estimate: max })
}

/// Write `cycles.csv`, `error_estimate.csv` and `summary.json` of a reference into `dir`.
pub fn write(dir: &Path, sim: &Simulation, r: &Reference) -> Result<(), SimError> {
    super::output::write_outputs(dir, sim, &r.run)?;
    let mut s = String::from("cycle,speed_rpm,boost_bar,tc_speed_rpm,imep_bar");
    for k in 1..=sim.engine.n_cyl {
        let _ = write!(s, ",pmax_bar_cyl{k}");
    }
    s.push('\n');
    for e in &r.estimate {
        let _ = write!(s, "{},{},{},{},{}", e.cycle, e.speed_rpm, e.boost_bar, e.tc_speed_rpm, e.imep_bar);
        for v in &e.pmax_bar {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    let p = dir.join("error_estimate.csv");
    std::fs::write(&p, s).map_err(|e| SimError::Io { path: p.display().to_string(), source: e })?;
    let j = serde_json::json!({ "rtol": r.rtol, "check_rtol": r.rtol / 10.0, "safety_factor": SAFETY, "max_estimate": r.max_estimate });
    let p = dir.join("reference.json");
    std::fs::write(&p, serde_json::to_string_pretty(&j).unwrap_or_default())
        .map_err(|e| SimError::Io { path: p.display().to_string(), source: e })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_covers_a_zero_crossing_of_the_difference() {
        // Differences 3e-5, 5e-7 (a crossing), 1e-7, 2e-5: cycle 1 takes the window's largest.
        let d = [3e-5, 5e-7, 1e-7, 2e-5, 1e-9, 1e-9, 1e-9];
        let e = envelope(&d, &[0.0; 7]);
        assert!((e[1] - SAFETY * 3e-5).abs() < 1e-18);
        assert!((e[2] - SAFETY * 3e-5).abs() < 1e-18);
        assert!((e[5] - SAFETY * 2e-5).abs() < 1e-18, "cycle 5 sees cycle 3");
        assert!((e[6] - SAFETY * 1e-9).abs() < 1e-18, "cycle 6 is beyond the window of cycle 3");
        // The round-off floor.
        assert!((envelope(&[0.0], &[1000.0])[0] - 1e-9).abs() < 1e-20);
    }
}
