//! Pressure-only diagnosis: what the base model gets wrong on the fit cycles, which
//! mechanisms of the catalogue explain it (fits with [`crate::fit::fit_bounded`], forward
//! selection by BIC), and what that gains on held-out cycles.
//!
//! Noise model. The fit target is the ensemble mean of the fit cycles. Its error at angle i
//! is ē_i + b̄: a white part of variance a = σ_w²/n and a common per-file offset of variance
//! b = σ_o²/n (the per-cycle pegging scatter averaged over n cycles; [`NoiseEstimate`]).
//! The covariance C = a I + b 11ᵀ is whitened exactly, r_w = (r − γ r̄)/√a with
//! γ = 1 − sqrt(a/(a + N b)), so χ² = r_wᵀ r_w = rᵀ C⁻¹ r. Without the offset term a
//! constant error would be weighted by σ_w²/n instead of σ_o²/n and a pegging offset would
//! be "found" in pure noise.

use super::data::{CHANNEL, NoiseEstimate, PressureData};
use super::error::PressureError;
use super::load::load_pressure_csv;
use super::metrics::{ErrorMetrics, TraceMetrics, error_metrics, trace_metrics};
use super::model::{Conditions, MechValues, PRESSURE_MECHANISMS, PressureModel, load_pressure_model, spec};
use crate::fit::{FitOptions, aic, bic, fit_bounded};
use crate::physics::kinematics::CrankGeometry;
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Options of the diagnosis.
#[derive(Clone, Debug)]
pub struct DiagnoseOptions {
    /// Relative tolerance of the closed-cycle BDF.
    pub rtol: f64,
    /// Levenberg–Marquardt options.
    pub fit: FitOptions,
    /// "Not explained by the catalogue" when the extended model's residual RMS exceeds this
    /// multiple of the noise expected in the ensemble mean.
    pub unexplained_ratio: f64,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        DiagnoseOptions {
            rtol: 1e-8,
            fit: FitOptions { max_iter: 40, fd_step: 1e-3, rel_tol: 1e-7, broyden: false },
            unexplained_ratio: 3.0,
        }
    }
}

/// Score of one candidate model (the current selection plus one mechanism).
#[derive(Clone, Debug, Serialize)]
pub struct CandidateScore {
    /// The mechanism added.
    pub mechanism: String,
    /// All mechanisms of this candidate model.
    pub model: Vec<String>,
    /// Fitted parameters, `mechanism.key` → value.
    pub parameters: BTreeMap<String, f64>,
    /// Standard errors from the Gauss–Newton covariance.
    pub std_errors: BTreeMap<String, f64>,
    /// χ² at the fit.
    pub chi2: f64,
    /// BIC = χ² + k ln N.
    pub bic: f64,
    /// AIC = χ² + 2k.
    pub aic: f64,
    /// BIC minus the BIC of the model it extends (negative: better).
    pub delta_bic: f64,
    /// Residual evaluations (simulations) of the fit.
    pub evaluations: usize,
    /// Parameters that ended on a bound of the catalogue.
    pub at_bound: Vec<String>,
    /// The added parameter ended at its neutral value: the same model as the one it extends,
    /// so it is never accepted (a lower BIC would only be better convergence of the others).
    pub at_neutral: bool,
    /// RMSE of this candidate model against the validation ensemble mean \[bar\] (forward
    /// steps only).
    pub validation_rmse: Option<f64>,
    /// The fit failed (then χ² and BIC are infinite).
    pub error: Option<String>,
    #[serde(skip)]
    x: Vec<f64>,
}

/// One step of the stepwise selection.
#[derive(Clone, Debug, Serialize)]
pub struct SelectionStep {
    /// 1-based step.
    pub step: usize,
    /// `add` (forward: each candidate is the model plus one mechanism) or `remove`
    /// (backward: each candidate is the model less the mechanism named).
    pub kind: String,
    /// Mechanisms already in the model.
    pub base: Vec<String>,
    /// Its BIC.
    pub base_bic: f64,
    /// Every candidate tried at this step.
    pub tried: Vec<CandidateScore>,
    /// The mechanism added or removed, if that lowered the BIC.
    pub accepted: Option<String>,
    /// RMSE of the model after this step against the fit ensemble mean \[bar\].
    pub fit_rmse_after: Option<f64>,
    /// RMSE of the model after this step against the validation ensemble mean \[bar\]: the
    /// held-out value of each nested model along the selection path.
    pub validation_rmse_after: Option<f64>,
}

/// A named cause with its fitted parameters.
#[derive(Clone, Debug, Serialize)]
pub struct Cause {
    /// Catalogue name.
    pub mechanism: String,
    /// `key` → value (the catalogue key, e.g. `offset_bar`).
    pub parameters: BTreeMap<String, f64>,
    /// `key` → standard error.
    pub std_errors: BTreeMap<String, f64>,
    /// The parameter ended on a bound of the catalogue (the data want more than it allows).
    pub at_bound: bool,
    /// Standard errors scaled by sqrt(max(1, χ²/(N − k))): what they are worth when the
    /// residual is dominated by model error rather than noise.
    pub std_errors_scaled: BTreeMap<String, f64>,
    /// How much the BIC of the final model rises when this mechanism is removed and the
    /// others refitted (its importance; causes are listed largest first).
    pub delta_bic_if_removed: f64,
}

/// Parameter correlation matrix from (JᵀJ)⁻¹.
#[derive(Clone, Debug, Serialize)]
pub struct Correlation {
    /// `mechanism.key`, in matrix order.
    pub parameters: Vec<String>,
    /// Correlation coefficients (NaN where singular).
    pub matrix: Vec<Vec<f64>>,
    /// Standard errors of a joint fit of these parameters, linearised here.
    pub std_errors: Vec<f64>,
}

/// Held-out gain.
#[derive(Clone, Debug, Serialize)]
pub struct Gain {
    /// Cycles of the validation data.
    pub validation_cycles: Vec<u32>,
    /// RMSE of the base model against the validation ensemble mean, per channel \[bar\].
    pub validation_rmse_before: BTreeMap<String, f64>,
    /// RMSE of the extended model, per channel \[bar\].
    pub validation_rmse_after: BTreeMap<String, f64>,
    /// (before − after)/before × 100, per channel.
    pub percent: BTreeMap<String, f64>,
}

/// Metrics of the measured trace and of both models.
#[derive(Clone, Debug, Serialize)]
pub struct MetricsSet {
    /// Ensemble mean of the fit cycles.
    pub measured: TraceMetrics,
    /// Base model as first configured.
    pub base: TraceMetrics,
    /// Extended model.
    pub extended: TraceMetrics,
}

/// Traces for the figure (not serialised).
#[derive(Clone, Debug, Default)]
pub struct Traces {
    /// Angles of the window \[° ATDC\].
    pub theta_deg: Vec<f64>,
    /// Ensemble mean of the fit cycles \[bar\].
    pub measured: Vec<f64>,
    /// Ensemble mean of the validation cycles \[bar\].
    pub validation: Vec<f64>,
    /// Base model \[bar\].
    pub base: Vec<f64>,
    /// Extended model \[bar\].
    pub extended: Vec<f64>,
}

/// Everything the diagnosis found (`report.json`).
#[derive(Clone, Debug, Serialize)]
pub struct PressureReport {
    /// Model file.
    pub model_file: String,
    /// Fit data.
    pub measured_file: String,
    /// Validation data (or how it was split off).
    pub validation_file: String,
    /// The channel.
    pub channel: String,
    /// Analysis window \[° ATDC\].
    pub window_deg: [f64; 2],
    /// Points in the window (N of the BIC).
    pub n_points: usize,
    /// Fit cycles.
    pub fit_cycles: Vec<u32>,
    /// Conditions of the simulation.
    pub conditions: Conditions,
    /// Noise estimated from the fit cycles.
    pub noise: NoiseEstimate,
    /// How the noise enters χ².
    pub noise_model: String,
    /// RMS error of the base model on the fit data, per channel \[bar\].
    pub baseline_rmse: BTreeMap<String, f64>,
    /// Error of the base model on the fit data.
    pub baseline: ErrorMetrics,
    /// Error of the extended model on the fit data.
    pub extended_error: ErrorMetrics,
    /// Peak, loss angle, polytropic exponents.
    pub metrics: MetricsSet,
    /// χ² of the base model.
    pub chi2_base: f64,
    /// Each mechanism alone added to the base (the first selection step).
    pub candidates: Vec<CandidateScore>,
    /// All selection steps.
    pub selection: Vec<SelectionStep>,
    /// The most significant cause (first selected), or null.
    pub cause: Option<Cause>,
    /// All selected causes, in order of selection, with the parameters of the final joint fit.
    pub causes: Vec<Cause>,
    /// Correlation of the selected parameters.
    pub correlation: Option<Correlation>,
    /// Correlation of all five parameters, linearised at the extended model: which could
    /// trade off against which.
    pub catalogue_correlation: Correlation,
    /// χ²/(N − k) of the extended model.
    pub reduced_chi2: f64,
    /// Extended-model residual RMS over the noise expected in the ensemble mean.
    pub residual_to_noise: f64,
    /// Whether the extended model explains the data to the noise (criterion below).
    pub explained: bool,
    /// One-sentence verdict.
    pub verdict: String,
    /// The criterion of "not explained".
    pub criterion: String,
    /// Held-out gain.
    pub gain: Gain,
    /// Traces for the figure.
    #[serde(skip)]
    pub traces: Traces,
    /// The extended model (written to `extended_model.json`).
    #[serde(skip)]
    pub extended_model: PressureModel,
}

/// The fit problem: target, noise, model.
struct Problem<'a> {
    model: &'a PressureModel,
    cond: Conditions,
    theta: Vec<f64>,
    target: Vec<f64>,
    a: f64,
    gamma: f64,
    rtol: f64,
}

impl Problem<'_> {
    fn trace(&self, v: &MechValues) -> Result<Vec<f64>, String> {
        self.model.recorded_trace(&self.cond, v, &self.theta, self.rtol)
    }
    fn whiten(&self, trace: &[f64]) -> Vec<f64> {
        let r: Vec<f64> = trace.iter().zip(&self.target).map(|(m, d)| m - d).collect();
        let mean = r.iter().sum::<f64>() / r.len() as f64;
        let s = self.a.sqrt();
        r.iter().map(|v| (v - self.gamma * mean) / s).collect()
    }
    fn values(set: &[usize], x: &[f64]) -> MechValues {
        let mut v = MechValues::neutral();
        for (i, &m) in set.iter().enumerate() {
            v.0[m] = x[i];
        }
        v
    }
    fn residual(&self, set: &[usize], x: &[f64]) -> Result<Vec<f64>, String> {
        Ok(self.whiten(&self.trace(&Self::values(set, x))?))
    }
    fn bounds(set: &[usize]) -> Vec<(f64, f64)> {
        set.iter()
            .map(|&m| (spec(PRESSURE_MECHANISMS[m]).params[0].lo, spec(PRESSURE_MECHANISMS[m]).params[0].hi))
            .collect()
    }
    /// Correlation and linearised standard errors of the parameters `set` at `v`.
    fn correlation(&self, set: &[usize], v: &MechValues, fd_step: f64) -> Result<Correlation, String> {
        let x: Vec<f64> = set.iter().map(|&m| v.0[m]).collect();
        let bounds = Self::bounds(set);
        let r0 = self.whiten(&self.trace(v)?);
        let cols: Vec<Result<Vec<f64>, String>> = (0..set.len())
            .into_par_iter()
            .map(|i| {
                let mut h = fd_step * (bounds[i].1 - bounds[i].0);
                if x[i] + h > bounds[i].1 {
                    h = -h;
                }
                let mut xp = x.clone();
                xp[i] += h;
                let mut vp = *v;
                vp.0[set[i]] = xp[i];
                let rp = self.whiten(&self.trace(&vp)?);
                Ok(rp.iter().zip(&r0).map(|(a, b)| (a - b) / h).collect())
            })
            .collect();
        let mut j = DMatrix::zeros(r0.len(), set.len());
        for (i, c) in cols.into_iter().enumerate() {
            j.set_column(i, &nalgebra::DVector::from_vec(c?));
        }
        let k = set.len();
        let (matrix, std_errors) = match (j.transpose() * &j).try_inverse() {
            Some(cov) => (
                (0..k).map(|a| (0..k).map(|b| cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt()).collect()).collect(),
                (0..k).map(|a| cov[(a, a)].max(0.0).sqrt()).collect(),
            ),
            None => (vec![vec![f64::NAN; k]; k], vec![f64::NAN; k]),
        };
        Ok(Correlation { parameters: set.iter().map(|&m| param_name(m)).collect(), matrix, std_errors })
    }
}

/// `mechanism.key` of mechanism `m`.
fn param_name(m: usize) -> String {
    format!("{}.{}", PRESSURE_MECHANISMS[m], spec(PRESSURE_MECHANISMS[m]).params[0].key)
}

fn cause_of(m: usize, x: f64, se: f64) -> Cause {
    let p = &spec(PRESSURE_MECHANISMS[m]).params[0];
    let key = p.key.to_string();
    Cause {
        mechanism: PRESSURE_MECHANISMS[m].into(),
        parameters: BTreeMap::from([(key.clone(), x)]),
        std_errors: BTreeMap::from([(key.clone(), se)]),
        std_errors_scaled: BTreeMap::from([(key, se)]),
        at_bound: on_bound(m, x),
        delta_bic_if_removed: f64::NAN,
    }
}

/// Whether `x` sits on a bound of mechanism `m` (to 1e-9 of the bound width).
fn on_bound(m: usize, x: f64) -> bool {
    let p = &spec(PRESSURE_MECHANISMS[m]).params[0];
    let tol = 1e-9 * (p.hi - p.lo);
    (x - p.lo).abs() <= tol || (x - p.hi).abs() <= tol
}

fn channel_map(v: f64) -> BTreeMap<String, f64> {
    BTreeMap::from([(CHANNEL.to_string(), v)])
}

/// Fit the mechanisms `set` from `x0` and, when different, from every parameter at its
/// neutral value; keep the lower χ². Scored against `ref_bic`.
fn score(p: &Problem, set: &[usize], x0: &[f64], n: usize, ref_bic: f64, opts: &FitOptions) -> CandidateScore {
    let names: Vec<String> = set.iter().map(|&m| PRESSURE_MECHANISMS[m].to_string()).collect();
    let added = names.last().cloned().unwrap_or_default();
    let bounds = Problem::bounds(set);
    let neutral: Vec<f64> = set.iter().map(|&m| MechValues::neutral().0[m]).collect();
    let mut res = fit_bounded(|x| p.residual(set, x), x0, &bounds, opts);
    if neutral != x0 {
        let alt = fit_bounded(|x| p.residual(set, x), &neutral, &bounds, opts);
        res = match (res, alt) {
            (Ok(a), Ok(b)) => Ok(if b.chi2 < a.chi2 { b } else { a }),
            (Err(_), b) => b,
            (a, Err(_)) => a,
        };
    }
    match res {
        Ok(f) => {
            let b = bic(f.chi2, set.len(), n);
            let (m_added, x_added) = (set[set.len() - 1], f.x[set.len() - 1]);
            let w = bounds[set.len() - 1].1 - bounds[set.len() - 1].0;
            CandidateScore {
                mechanism: added,
                model: names,
                parameters: set.iter().zip(&f.x).map(|(&m, &x)| (param_name(m), x)).collect(),
                std_errors: set.iter().zip(&f.std_err).map(|(&m, &s)| (param_name(m), s)).collect(),
                chi2: f.chi2,
                bic: b,
                aic: aic(f.chi2, set.len()),
                delta_bic: b - ref_bic,
                evaluations: f.evaluations,
                at_bound: set
                    .iter()
                    .zip(&f.x)
                    .filter(|(m, x)| on_bound(**m, **x))
                    .map(|(&m, _)| param_name(m))
                    .collect(),
                at_neutral: (x_added - MechValues::neutral().0[m_added]).abs() <= 1e-9 * w,
                validation_rmse: None,
                error: None,
                x: f.x,
            }
        }
        Err(e) => CandidateScore {
            mechanism: added,
            model: names,
            parameters: BTreeMap::new(),
            std_errors: BTreeMap::new(),
            chi2: f64::INFINITY,
            bic: f64::INFINITY,
            aic: f64::INFINITY,
            delta_bic: f64::INFINITY,
            evaluations: 0,
            at_bound: Vec::new(),
            at_neutral: false,
            validation_rmse: None,
            error: Some(e),
            x: x0.to_vec(),
        },
    }
}

/// Check that two data sets share the crank-angle grid.
fn same_grid(a: &PressureData, b: &PressureData, what: &str) -> Result<(), PressureError> {
    if a.crank_deg.len() != b.crank_deg.len() || a.crank_deg.iter().zip(&b.crank_deg).any(|(x, y)| (x - y).abs() > 1e-6)
    {
        return Err(PressureError::Analysis(format!("{what} is not on the crank-angle grid of the fit data")));
    }
    Ok(())
}

/// Diagnose the model at `model_path` against the pressure data `measured`; validate on
/// `validate` (or, when `None`, fit on the first half of the cycles of `measured` and
/// validate on the second half). Writes `report.md`, `report.json`, `extended_model.json`
/// and `pressure_fit.svg` into `out_dir`.
pub fn diagnose_pressure(
    model_path: &Path,
    measured: &Path,
    validate: Option<&Path>,
    out_dir: &Path,
) -> Result<PressureReport, PressureError> {
    diagnose_pressure_with(model_path, measured, validate, out_dir, &DiagnoseOptions::default())
}

/// The closed-cycle model has no combustion: a fired trace is an error that says what to use.
fn require_motored(d: &PressureData, path: &Path) -> Result<(), PressureError> {
    if d.inputs.motored {
        return Ok(());
    }
    Err(PressureError::Analysis(format!(
        "{}: a fired trace (its sidecar says motored: false), but the closed-cycle model simulates motored traces only: analyse it with `dieselsim heat-release`",
        path.display()
    )))
}

/// [`diagnose_pressure`] with options.
pub fn diagnose_pressure_with(
    model_path: &Path,
    measured: &Path,
    validate: Option<&Path>,
    out_dir: &Path,
    opts: &DiagnoseOptions,
) -> Result<PressureReport, PressureError> {
    let model = load_pressure_model(model_path)?;
    let data = load_pressure_csv(measured)?;
    require_motored(&data, measured)?;
    let (fit, val, val_name) = match validate {
        Some(v) => {
            let val = load_pressure_csv(v)?;
            require_motored(&val, v)?;
            same_grid(&data, &val, &v.display().to_string())?;
            (data, val, v.display().to_string())
        }
        None => {
            if data.n_cycles() < 4 {
                return Err(PressureError::Analysis(format!(
                    "{}: {} cycles cannot be split into fit and validation halves of at least 2",
                    measured.display(),
                    data.n_cycles()
                )));
            }
            let (a, b) = data.split_at(data.n_cycles() / 2);
            (a, b, format!("second half of {} (no validation file given)", measured.display()))
        }
    };
    let mut report = diagnose_data(&model, &fit, &val, opts)?;
    report.model_file = model_path.display().to_string();
    report.measured_file = measured.display().to_string();
    report.validation_file = val_name;
    super::report::write_outputs(&report, out_dir)?;
    Ok(report)
}

/// The diagnosis on data in memory (no files written).
pub fn diagnose_data(
    model: &PressureModel,
    fit: &PressureData,
    val: &PressureData,
    opts: &DiagnoseOptions,
) -> Result<PressureReport, PressureError> {
    if !fit.inputs.motored {
        return Err(PressureError::Analysis(
            "the data are not motored: the closed-cycle model has no combustion".into(),
        ));
    }
    if fit.n_cycles() < 2 || val.n_cycles() < 1 {
        return Err(PressureError::Analysis("need at least 2 fit cycles and 1 validation cycle".into()));
    }
    let (lo, hi) = model.window_deg();
    let r = fit.index_range(lo, hi);
    let covered = r.len() >= 10
        && fit.crank_deg[r.start] - lo < fit.step_deg() + 1e-6
        && hi - fit.crank_deg[r.end - 1] < fit.step_deg() + 1e-6;
    if !covered {
        return Err(PressureError::Analysis(format!(
            "the data cover {}…{}° ATDC but the analysis window is {lo}…{hi}° (IVC + {m}°…EVO − {m}°)",
            fit.crank_deg.first().copied().unwrap_or(f64::NAN),
            fit.crank_deg.last().copied().unwrap_or(f64::NAN),
            m = super::model::WINDOW_MARGIN_DEG
        )));
    }
    let theta: Vec<f64> = fit.crank_deg[r.clone()].to_vec();
    let n = theta.len();
    let target: Vec<f64> = fit.ensemble_mean()[r.clone()].to_vec();
    let validation: Vec<f64> = val.ensemble_mean()[r.clone()].to_vec();
    let noise = fit.estimate_noise(r.clone());
    let a = noise.mean_white_bar().powi(2).max(1e-12);
    let b = noise.mean_offset_bar().powi(2);
    let gamma = 1.0 - (a / (a + n as f64 * b)).sqrt();
    let cond = model.conditions(&fit.inputs);
    let p =
        Problem { model, cond: cond.clone(), theta: theta.clone(), target: target.clone(), a, gamma, rtol: opts.rtol };

    // Start: the model as given (its own mechanisms, if any, are kept fixed).
    let v_given = model.mechanisms.values();
    let base_trace = p.trace(&v_given).map_err(PressureError::Sim)?;
    let chi2_base: f64 = p.whiten(&base_trace).iter().map(|v| v * v).sum();

    // Forward selection.
    let mut sel: Vec<usize> = Vec::new();
    let mut xsel: Vec<f64> = Vec::new();
    let mut se_sel: Vec<f64> = Vec::new();
    let mut cur_bic = bic(chi2_base, 0, n);
    let mut cur_chi2 = chi2_base;
    let mut steps = Vec::new();
    loop {
        let remaining: Vec<usize> = (0..PRESSURE_MECHANISMS.len()).filter(|m| !sel.contains(m)).collect();
        if remaining.is_empty() {
            break;
        }
        let tried: Vec<CandidateScore> = remaining
            .par_iter()
            .map(|&m| {
                let mut set = sel.clone();
                set.push(m);
                let mut x0 = xsel.clone();
                x0.push(v_given.0[m]);
                let mut c = score(&p, &set, &x0, n, cur_bic, &opts.fit);
                if c.error.is_none() {
                    let mut v = v_given;
                    for (i, &k) in set.iter().enumerate() {
                        v.0[k] = c.x[i];
                    }
                    c.validation_rmse = p.trace(&v).ok().map(|tr| error_metrics(&theta, &tr, &validation).rmse_bar);
                }
                c
            })
            .collect();
        let best = tried
            .iter()
            .enumerate()
            .filter(|(_, c)| c.error.is_none() && !c.at_neutral)
            .min_by(|x, y| x.1.bic.total_cmp(&y.1.bic));
        let accepted = match best {
            Some((i, c)) if c.bic < cur_bic => Some((remaining[i], c.clone())),
            _ => None,
        };
        let rmse_after = match &accepted {
            Some((m, c)) => {
                let mut set = sel.clone();
                set.push(*m);
                let mut v = v_given;
                for (i, &k) in set.iter().enumerate() {
                    v.0[k] = c.x[i];
                }
                let tr = p.trace(&v).map_err(PressureError::Sim)?;
                Some((error_metrics(&theta, &tr, &target).rmse_bar, error_metrics(&theta, &tr, &validation).rmse_bar))
            }
            None => None,
        };
        steps.push(SelectionStep {
            step: steps.len() + 1,
            kind: "add".into(),
            base: sel.iter().map(|&m| PRESSURE_MECHANISMS[m].to_string()).collect(),
            base_bic: cur_bic,
            tried,
            accepted: accepted.as_ref().map(|(m, _)| PRESSURE_MECHANISMS[*m].to_string()),
            fit_rmse_after: rmse_after.map(|r| r.0),
            validation_rmse_after: rmse_after.map(|r| r.1),
        });
        match accepted {
            Some((m, c)) => {
                sel.push(m);
                xsel = c.x.clone();
                se_sel = sel.iter().map(|&k| c.std_errors[&param_name(k)]).collect();
                cur_bic = c.bic;
                cur_chi2 = c.chi2;
            }
            None => break,
        }
    }
    // Backward elimination: a mechanism taken early may be superseded by later ones.
    let mut drop_one: Vec<f64> = Vec::new();
    while !sel.is_empty() {
        let tried: Vec<CandidateScore> = (0..sel.len())
            .into_par_iter()
            .map(|i| {
                let set: Vec<usize> = sel.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, &m)| m).collect();
                let x0: Vec<f64> = xsel.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, &x)| x).collect();
                let mut c = if set.is_empty() {
                    let b = bic(chi2_base, 0, n);
                    CandidateScore {
                        mechanism: String::new(),
                        model: vec![],
                        parameters: BTreeMap::new(),
                        std_errors: BTreeMap::new(),
                        chi2: chi2_base,
                        bic: b,
                        aic: aic(chi2_base, 0),
                        delta_bic: b - cur_bic,
                        evaluations: 0,
                        at_bound: vec![],
                        at_neutral: false,
                        validation_rmse: None,
                        error: None,
                        x: vec![],
                    }
                } else {
                    score(&p, &set, &x0, n, cur_bic, &opts.fit)
                };
                c.mechanism = PRESSURE_MECHANISMS[sel[i]].to_string();
                c
            })
            .collect();
        let best =
            tried.iter().enumerate().filter(|(_, c)| c.error.is_none()).min_by(|x, y| x.1.bic.total_cmp(&y.1.bic));
        let removed = match best {
            Some((i, c)) if c.bic < cur_bic => Some((i, c.clone())),
            _ => None,
        };
        if removed.is_none() {
            drop_one = tried.iter().map(|c| c.delta_bic).collect();
        }
        steps.push(SelectionStep {
            step: steps.len() + 1,
            kind: "remove".into(),
            base: sel.iter().map(|&m| PRESSURE_MECHANISMS[m].to_string()).collect(),
            base_bic: cur_bic,
            tried,
            accepted: removed.as_ref().map(|(i, _)| PRESSURE_MECHANISMS[sel[*i]].to_string()),
            fit_rmse_after: None,
            validation_rmse_after: None,
        });
        match removed {
            Some((i, c)) => {
                sel.remove(i);
                xsel = c.x.clone();
                se_sel = sel.iter().map(|&k| c.std_errors[&param_name(k)]).collect();
                cur_bic = c.bic;
                cur_chi2 = c.chi2;
            }
            None => break,
        }
    }
    let candidates = steps.first().map(|s| s.tried.clone()).unwrap_or_default();
    let v_ext = {
        let mut v = v_given;
        for (i, &m) in sel.iter().enumerate() {
            v.0[m] = xsel[i];
        }
        v
    };
    let ext_trace = if sel.is_empty() { base_trace.clone() } else { p.trace(&v_ext).map_err(PressureError::Sim)? };
    let mut causes: Vec<Cause> = sel
        .iter()
        .enumerate()
        .map(|(i, &m)| Cause { delta_bic_if_removed: drop_one[i], ..cause_of(m, xsel[i], se_sel[i]) })
        .collect();
    causes.sort_by(|a, b| b.delta_bic_if_removed.total_cmp(&a.delta_bic_if_removed));
    let inflation = (cur_chi2 / (n - sel.len()).max(1) as f64).max(1.0).sqrt();
    for c in &mut causes {
        for v in c.std_errors_scaled.values_mut() {
            *v *= inflation;
        }
    }
    let correlation = if sel.is_empty() {
        None
    } else {
        Some(p.correlation(&sel, &v_ext, opts.fit.fd_step).map_err(PressureError::Sim)?)
    };
    let all: Vec<usize> = (0..PRESSURE_MECHANISMS.len()).collect();
    let catalogue_correlation = p.correlation(&all, &v_ext, opts.fit.fd_step).map_err(PressureError::Sim)?;

    let baseline = error_metrics(&theta, &base_trace, &target);
    let extended_error = error_metrics(&theta, &ext_trace, &target);
    let e = &model.engine;
    let geom = CrankGeometry::new(e.bore_mm * 1e-3, e.stroke_mm * 1e-3, e.conrod_mm * 1e-3, e.compression_ratio);
    let metrics = MetricsSet {
        measured: trace_metrics(&geom, &theta, &target),
        base: trace_metrics(&geom, &theta, &base_trace),
        extended: trace_metrics(&geom, &theta, &ext_trace),
    };
    let noise_rms = noise.mean_total_bar();
    let residual_to_noise = extended_error.rmse_bar / noise_rms.max(1e-12);
    let explained = residual_to_noise <= opts.unexplained_ratio;
    let criterion = format!(
        "explained when the extended model's residual RMS over the window is at most {} × the noise expected in the ensemble mean of {} cycles, sqrt(σ_w² + σ_o²)/sqrt(n) = {:.4} bar",
        opts.unexplained_ratio, noise.n_cycles, noise_rms
    );
    let where_ = extended_error
        .worst_bins(2)
        .iter()
        .map(|b| {
            format!(
                "{:.0}…{:.0}° ({:.0} % of the squared residual, bias {:+.3} bar)",
                b.from_deg,
                b.to_deg,
                b.share * 100.0,
                b.bias_bar
            )
        })
        .collect::<Vec<_>>()
        .join(" and ");
    let verdict = if sel.is_empty() {
        if explained {
            "no significant discrepancy: no mechanism of the catalogue lowers the BIC, and the base model fits to the noise".to_string()
        } else {
            format!(
                "not explained by the catalogue: no mechanism lowers the BIC, yet the residual is {residual_to_noise:.1} × the noise, concentrated in {where_}"
            )
        }
    } else {
        let names = causes.iter().map(|c| c.mechanism.as_str()).collect::<Vec<_>>().join(" + ");
        if explained {
            format!("explained by {names} (residual {residual_to_noise:.1} × the noise)")
        } else {
            format!(
                "partly explained by {names}; the rest is not explained by the catalogue: residual {residual_to_noise:.1} × the noise, concentrated in {where_}"
            )
        }
    };
    let before = error_metrics(&theta, &base_trace, &validation).rmse_bar;
    let after = error_metrics(&theta, &ext_trace, &validation).rmse_bar;
    let gain = Gain {
        validation_cycles: val.cycle_ids.clone(),
        validation_rmse_before: channel_map(before),
        validation_rmse_after: channel_map(after),
        percent: channel_map((before - after) / before * 100.0),
    };
    let extended_model = model.with_mechanisms(&sel.iter().zip(&xsel).map(|(&m, &x)| (m, x)).collect::<Vec<_>>());
    Ok(PressureReport {
        model_file: String::new(),
        measured_file: String::new(),
        validation_file: String::new(),
        channel: CHANNEL.into(),
        window_deg: [theta[0], theta[n - 1]],
        n_points: n,
        fit_cycles: fit.cycle_ids.clone(),
        conditions: cond,
        noise_model: format!(
            "χ² of the ensemble mean of the {} fit cycles with covariance (σ_w²/n) I + (σ_o²/n) 11ᵀ: white σ_w/√n = {:.4} bar per point, common offset σ_o/√n = {:.4} bar",
            noise.n_cycles,
            noise.mean_white_bar(),
            noise.mean_offset_bar()
        ),
        noise,
        baseline_rmse: channel_map(baseline.rmse_bar),
        baseline,
        extended_error,
        metrics,
        chi2_base,
        candidates,
        selection: steps,
        cause: causes.first().cloned(),
        causes,
        correlation,
        catalogue_correlation,
        reduced_chi2: cur_chi2 / (n - sel.len()).max(1) as f64,
        residual_to_noise,
        explained,
        verdict,
        criterion,
        gain,
        traces: Traces { theta_deg: theta, measured: target, validation, base: base_trace, extended: ext_trace },
        extended_model,
    })
}

/// Run the diagnosis and return a human summary (for `dieselsim diagnose`).
pub fn run_diagnose_cli(model: &Path, measured: &Path, validate: Option<&Path>, out: &Path) -> Result<String, String> {
    let r = diagnose_pressure(model, measured, validate, out).map_err(|e| e.to_string())?;
    Ok(super::report::summary(&r, out))
}
