//! From measured data to a better model (`dieselsim synth`, `dieselsim diagnose`).
//!
//! `diagnose` runs the model on the test's known inputs (the sidecar's scenario), aligns it
//! with the data and reports what it gets wrong (per channel, per cycle, per crank-angle
//! window, per cylinder); then it searches the mechanism catalogue for the cause
//! ([`search`]), writes the extended model and measures the gain on data the fit did not
//! see (another test, or the held-out end of this one).

pub mod align;
pub mod apply;
pub mod report;
pub mod search;
pub mod simulate;
pub mod synth;

use crate::config::ModelConfig;
use crate::measured::{MeasuredData, cylinder_of, sensors};
use crate::mechanisms::DataKind;
use crate::solver::SolverOptions;
use align::{ChannelError, channel_error, simulated_at_data, unwrap_crank, with_pressure_aggregate};
use search::{Candidate, Evaluator, SearchOptions, Target};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Settings of a diagnosis.
#[derive(Clone, Debug)]
pub struct DiagnoseOptions {
    /// Solver settings of every run (the same for all, so differences are the model's).
    pub solver: SolverOptions,
    /// Without validation data: the last fraction of the samples is held out of the fit.
    pub holdout_fraction: f64,
    /// Search settings.
    pub search: SearchOptions,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self { solver: SolverOptions::default(), holdout_fraction: 0.3, search: SearchOptions::default() }
    }
}

/// Where the residual of the base model sits.
#[derive(Clone, Debug, Serialize)]
pub struct Concentration {
    /// Engine cycles of the transient with the largest residual (cycle, RMS in σ).
    pub worst_cycles: Vec<(usize, f64)>,
    /// 30° windows of each cylinder's own cycle (start ° after its firing TDC, RMS of the
    /// pressure residual in σ), largest first.
    pub pressure_windows: Vec<(f64, f64)>,
    /// Pressure RMSE per cylinder \[bar\].
    pub per_cylinder_rmse_bar: Vec<(usize, f64)>,
    /// Share of χ² per channel.
    pub chi2_share: BTreeMap<String, f64>,
}

/// The gain on validation data.
#[derive(Clone, Debug, Serialize)]
pub struct Gain {
    /// What the validation data is.
    pub validation: String,
    /// RMSE of the base model per channel.
    pub validation_rmse_before: BTreeMap<String, f64>,
    /// RMSE of the extended model per channel.
    pub validation_rmse_after: BTreeMap<String, f64>,
    /// 100 (1 − after/before) per channel \[%\].
    pub gain_pct: BTreeMap<String, f64>,
    /// Noise σ of the validation data per channel (the floor of any RMSE).
    pub noise: BTreeMap<String, f64>,
}

/// The diagnosis report (`report.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// `explained`, `no significant discrepancy`, or `not explained by the catalogue`.
    pub verdict: String,
    /// The main cause, or None.
    pub cause: Option<search::Cause>,
    /// Every accepted cause, in the order found.
    pub causes: Vec<search::Cause>,
    /// Base-model RMSE per channel on the fit data.
    pub baseline_rmse: BTreeMap<String, f64>,
    /// Base-model error statistics per channel on the fit data.
    pub baseline: Vec<ChannelError>,
    /// Where the base model's residual concentrates.
    pub concentration: Concentration,
    /// Noise σ per channel estimated from the data.
    pub noise_estimated: BTreeMap<String, f64>,
    /// Noise σ per channel stated by the sidecar.
    pub noise_stated: BTreeMap<String, f64>,
    /// Residuals in the fit.
    pub n_residuals: usize,
    /// χ²/n of the base model.
    pub reduced_chi2_base: f64,
    /// χ²/n of the extended model.
    pub reduced_chi2_final: f64,
    /// Every candidate with its score.
    pub candidates: Vec<search::CandidateScore>,
    /// Gain on validation data.
    pub gain: Gain,
    /// Engine simulations run.
    pub simulations: usize,
    /// Wall time \[s\].
    pub wall_time_s: f64,
}

/// Reduced χ² above which a model is said to leave the data unexplained: RMS residual more
/// than √1.5 ≈ 1.22 times the noise.
pub const UNEXPLAINED_REDUCED_CHI2: f64 = 1.5;

/// Fewest samples `diagnose` accepts in the data it fits and in validation data. Why 100:
/// each channel's noise σ is the MAD of its second differences, whose relative standard
/// error is about 1.1/√m for m of them (11 % at 98), and without validation data the last
/// 30 % (here 30 samples) is held out to measure the gain; with a handful of samples both
/// would be noise (3 samples were accepted and gave a verdict).
pub const MIN_DIAGNOSE_SAMPLES: usize = 100;

/// `Err` naming `what` when `data` has fewer than [`MIN_DIAGNOSE_SAMPLES`] samples.
pub fn require_samples(data: &MeasuredData, what: &str) -> Result<(), String> {
    let n = data.t_s.len();
    if n < MIN_DIAGNOSE_SAMPLES {
        return Err(format!(
            "{what}: {n} samples: diagnose needs at least {MIN_DIAGNOSE_SAMPLES} (the noise of every \
             channel is estimated from its second differences, and 30 % is held out for the gain)"
        ));
    }
    Ok(())
}

/// Noise σ per channel estimated from the data (floored by the stated resolution).
pub fn noise_of(data: &MeasuredData) -> Vec<f64> {
    data.channels
        .iter()
        .map(|(n, v)| {
            let res = data.sidecar.sensors.get(n).map_or(0.0, |s| s.resolution);
            sensors::estimate_noise(v, res).max(1e-12)
        })
        .collect()
}

fn errors_of(sim: &[Vec<f64>], data: &MeasuredData, idx: &[usize], noise: &[f64]) -> Vec<ChannelError> {
    let mut e: Vec<ChannelError> = data
        .channels
        .iter()
        .enumerate()
        .map(|(c, (n, v))| channel_error(n, &sim[c], v, &data.t_s, idx, noise[c]))
        .collect();
    with_pressure_aggregate(&mut e);
    e
}

/// Crank-angle position of every sample in its 720° cycle counted from the first sample,
/// and its cycle number (by time when the data has no crank angle: 720° per 2 revolutions
/// at the measured mean speed is not known, so 0.1 s windows stand in for cycles).
fn cycles_of(data: &MeasuredData) -> (Vec<usize>, Option<Vec<f64>>) {
    match &data.crank_deg {
        Some(c) => {
            let u = unwrap_crank(c);
            let cyc = u.iter().map(|x| ((x - u[0]) / 720.0).floor() as usize).collect();
            (cyc, Some(c.iter().map(|x| x.rem_euclid(720.0)).collect()))
        }
        None => (data.t_s.iter().map(|t| ((t - data.t_s[0]) / 0.1).floor() as usize).collect(), None),
    }
}

fn concentration(
    model: &ModelConfig,
    data: &MeasuredData,
    sim: &[Vec<f64>],
    idx: &[usize],
    noise: &[f64],
) -> Concentration {
    let (cyc, crank) = cycles_of(data);
    let ncyc = cyc.iter().max().map_or(1, |m| m + 1);
    let mut per_cycle = vec![(0.0, 0usize); ncyc];
    let mut windows = vec![(0.0, 0usize); 24];
    let mut share = BTreeMap::new();
    let mut total = 0.0;
    let n = model.cylinders.n_cylinders;
    let mut phase = vec![0.0; n + 1];
    for (i, &k) in model.cylinders.firing_order.iter().enumerate() {
        if k <= n {
            phase[k] = i as f64 * 720.0 / n as f64;
        }
    }
    let mut per_cyl = Vec::new();
    for (c, (name, meas)) in data.channels.iter().enumerate() {
        let mut s = 0.0;
        let mut s_bar = 0.0;
        for &i in idx {
            let z = (sim[c][i] - meas[i]) / noise[c];
            s += z * z;
            s_bar += (sim[c][i] - meas[i]).powi(2);
            per_cycle[cyc[i]].0 += z * z;
            per_cycle[cyc[i]].1 += 1;
            if let (Some(k), Some(cr)) = (cylinder_of(name), &crank) {
                let own = (cr[i] - phase.get(k).copied().unwrap_or(0.0)).rem_euclid(720.0);
                let w = ((own / 30.0) as usize).min(23);
                windows[w].0 += z * z;
                windows[w].1 += 1;
            }
        }
        total += s;
        share.insert(name.clone(), s);
        if let Some(k) = cylinder_of(name) {
            per_cyl.push((k, (s_bar / idx.len().max(1) as f64).sqrt()));
        }
    }
    for v in share.values_mut() {
        *v /= total.max(1e-300);
    }
    let rms = |(s, k): (f64, usize)| if k > 0 { (s / k as f64).sqrt() } else { 0.0 };
    let mut worst_cycles: Vec<(usize, f64)> =
        per_cycle.into_iter().enumerate().filter(|(_, v)| v.1 > 0).map(|(i, v)| (i, rms(v))).collect();
    worst_cycles.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    worst_cycles.truncate(5);
    let mut pressure_windows: Vec<(f64, f64)> =
        windows.into_iter().enumerate().filter(|(_, v)| v.1 > 0).map(|(i, v)| (30.0 * i as f64, rms(v))).collect();
    pressure_windows.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.total_cmp(&b.0)));
    pressure_windows.truncate(5);
    Concentration { worst_cycles, pressure_windows, per_cylinder_rmse_bar: per_cyl, chi2_share: share }
}

/// A loaded model with its folder.
pub struct ModelInput {
    /// The model.
    pub model: ModelConfig,
    /// Its folder (maps), None for the embedded default.
    pub dir: Option<PathBuf>,
}

/// Diagnose `measured` against `model`; `validate` is data of another test of the same
/// engine (else the last `holdout_fraction` of `measured` is held out). Writes nothing.
pub fn diagnose(
    model: &ModelInput,
    measured: &MeasuredData,
    validate: Option<&MeasuredData>,
    opts: &DiagnoseOptions,
) -> Result<Diagnosis, String> {
    require_samples(measured, "measured data")?;
    if let Some(v) = validate {
        require_samples(v, "validation data")?;
    }
    let t0 = std::time::Instant::now();
    let ev = Evaluator::new(model.dir.clone(), opts.solver.clone());
    let n = measured.t_s.len();
    let fit_len = if validate.is_some() { n } else { ((1.0 - opts.holdout_fraction) * n as f64).round() as usize };
    let noise = noise_of(measured);
    let target = Target { data: measured, sigma: noise.clone(), idx: (0..fit_len.clamp(1, n)).collect() };
    let base_sim = ev.channels(&model.model, &measured.sidecar.scenario)?;
    let base_at = simulated_at_data(&base_sim, measured)?;
    let baseline = errors_of(&base_at, measured, &target.idx, &noise);
    let conc = concentration(&model.model, measured, &base_at, &target.idx, &noise);
    let cands: Vec<Candidate> = search::candidates(&model.model, DataKind::Transient);
    let found = search::search(&ev, &model.model, &target, &cands, &opts.search)?;
    let nres = target.len().max(1) as f64;
    let (red_base, red_final) = (found.chi2_base / nres, found.chi2_final / nres);
    let verdict = if !found.causes.is_empty() && red_final <= UNEXPLAINED_REDUCED_CHI2 {
        "explained"
    } else if found.causes.is_empty() && red_base <= UNEXPLAINED_REDUCED_CHI2 {
        "no significant discrepancy"
    } else if found.causes.is_empty() {
        "not explained by the catalogue"
    } else {
        "partly explained; the rest is not explained by the catalogue"
    };
    // Gain on data the fit did not see.
    let (vdata, vidx, label) = match validate {
        Some(v) => (v, (0..v.t_s.len()).collect::<Vec<_>>(), "validation data (another test)".to_string()),
        None => (
            measured,
            (fit_len.min(n)..n).collect(),
            format!("held-out last {:.0} % of the samples", 100.0 * opts.holdout_fraction),
        ),
    };
    let vnoise = noise_of(vdata);
    let before = errors_of(
        &simulated_at_data(&ev.channels(&model.model, &vdata.sidecar.scenario)?, vdata)?,
        vdata,
        &vidx,
        &vnoise,
    );
    let after = errors_of(
        &simulated_at_data(&ev.channels(&found.model, &vdata.sidecar.scenario)?, vdata)?,
        vdata,
        &vidx,
        &vnoise,
    );
    let mut gain = Gain {
        validation: label,
        validation_rmse_before: BTreeMap::new(),
        validation_rmse_after: BTreeMap::new(),
        gain_pct: BTreeMap::new(),
        noise: BTreeMap::new(),
    };
    for (b, a) in before.iter().zip(&after) {
        gain.validation_rmse_before.insert(b.channel.clone(), b.rmse);
        gain.validation_rmse_after.insert(a.channel.clone(), a.rmse);
        gain.gain_pct.insert(b.channel.clone(), 100.0 * (1.0 - a.rmse / b.rmse.max(1e-300)));
        gain.noise.insert(b.channel.clone(), b.noise);
    }
    Ok(Report {
        verdict: verdict.into(),
        cause: found.causes.first().cloned(),
        causes: found.causes.clone(),
        baseline_rmse: baseline.iter().map(|e| (e.channel.clone(), e.rmse)).collect(),
        baseline,
        concentration: conc,
        noise_estimated: measured.channels.iter().zip(&noise).map(|((n, _), s)| (n.clone(), *s)).collect(),
        noise_stated: measured.sidecar.sensors.iter().map(|(n, s)| (n.clone(), s.noise)).collect(),
        n_residuals: target.len(),
        reduced_chi2_base: red_base,
        reduced_chi2_final: red_final,
        candidates: found.candidates,
        gain,
        simulations: ev.simulations.load(std::sync::atomic::Ordering::Relaxed),
        wall_time_s: t0.elapsed().as_secs_f64(),
    })
    .map(|report| {
        let ext_at = ev
            .channels(&found.model, &measured.sidecar.scenario)
            .and_then(|s| simulated_at_data(&s, measured))
            .unwrap_or_else(|_| base_at.clone());
        Diagnosis { report, extended: found.model, base_at, ext_at, fit_len }
    })
}

/// A diagnosis: the report, the extended model and the simulated channels at the measured
/// samples (for the figures).
pub struct Diagnosis {
    /// The report.
    pub report: Report,
    /// Base model plus the fitted causes.
    pub extended: ModelConfig,
    /// Base model at the measured samples, per channel.
    pub base_at: Vec<Vec<f64>>,
    /// Extended model at the measured samples, per channel.
    pub ext_at: Vec<Vec<f64>>,
    /// Samples used by the fit (the first `fit_len`).
    pub fit_len: usize,
}

/// Load a model file (None: the embedded default).
pub fn load_model(path: Option<&Path>) -> Result<ModelInput, String> {
    match path {
        Some(p) => Ok(ModelInput {
            model: crate::config::load_model(p).map_err(|e| e.to_string())?,
            dir: Some(p.parent().map(Path::to_path_buf).unwrap_or_default()),
        }),
        None => Ok(ModelInput { model: crate::config::default_model(), dir: None }),
    }
}
