//! The search for causes: screen every candidate mechanism with one simulation, fit the most
//! promising ones fully, and add causes greedily while the BIC keeps falling.
//!
//! Cost is what shapes it: a residual evaluation is a whole engine transient. Screening
//! takes one finite-difference column per candidate at the base point (measurement faults
//! reuse the base simulation: they change only what the sensors report), predicts each
//! candidate's χ² drop from the linearised model, and only the `top_k` are fitted by
//! Levenberg–Marquardt. Later causes are screened with the same base-point columns,
//! projected orthogonal to the causes already chosen.

use super::align::simulated_at_data;
use super::apply::with_mechanism;
use crate::config::{ModelConfig, ScenarioConfig};
use crate::fit::{FitOptions, bic, fit_bounded};
use crate::measured::{MeasuredData, sensors};
use crate::mechanisms::{DataKind, Kind, MechanismSpec};
use crate::solver::SolverOptions;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// One candidate: a mechanism with one free parameter (injector imbalance is one candidate
/// per cylinder, the cylinder fixed).
#[derive(Clone, Debug)]
pub struct Candidate {
    /// Catalogue entry.
    pub spec: &'static MechanismSpec,
    /// Label in reports (`injector_imbalance[cyl 3]`).
    pub label: String,
    /// Every parameter at its neutral (fixed parameters at their fixed value).
    pub values: Vec<f64>,
    /// Index of the fitted parameter.
    pub free: usize,
}

impl Candidate {
    /// Bounds of the free parameter.
    pub fn bounds(&self) -> (f64, f64) {
        let p = &self.spec.params[self.free];
        (p.lo, p.hi)
    }
    /// Neutral value of the free parameter.
    pub fn neutral(&self) -> f64 {
        self.spec.params[self.free].neutral
    }
    /// All parameter values with the free one at `x`.
    pub fn at(&self, x: f64) -> Vec<f64> {
        let mut v = self.values.clone();
        v[self.free] = x;
        v
    }
    /// Parameters by key at free value `x`.
    pub fn named(&self, x: f64) -> BTreeMap<String, f64> {
        self.spec.params.iter().zip(self.at(x)).map(|(p, v)| (p.key.to_string(), v)).collect()
    }
}

/// The candidates for transient data: every catalogue mechanism not already in the model.
pub fn candidates(model: &ModelConfig, kind: DataKind) -> Vec<Candidate> {
    let mut out = Vec::new();
    for spec in crate::mechanisms::CATALOGUE {
        if !spec.data.contains(&kind) || super::apply::has_mechanism(model, spec.name) {
            continue;
        }
        let neutral: Vec<f64> = spec.params.iter().map(|p| p.neutral).collect();
        if spec.name == "injector_imbalance" {
            for k in 1..=model.cylinders.n_cylinders {
                let mut v = neutral.clone();
                v[0] = k as f64;
                out.push(Candidate { spec, label: format!("injector_imbalance[cyl {k}]"), values: v, free: 1 });
            }
        } else {
            out.push(Candidate { spec, label: spec.name.to_string(), values: neutral, free: 0 });
        }
    }
    out
}

/// Measured data prepared for fitting: noise per channel and the samples used.
pub struct Target<'a> {
    /// The data.
    pub data: &'a MeasuredData,
    /// Noise σ per channel (data order).
    pub sigma: Vec<f64>,
    /// Sample indices used.
    pub idx: Vec<usize>,
}

impl Target<'_> {
    /// Number of residuals.
    pub fn len(&self) -> usize {
        self.idx.len() * self.data.channels.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Runs models, caching the physical simulation so that measurement faults cost nothing.
pub struct Evaluator {
    /// Model directory (maps).
    pub model_dir: Option<PathBuf>,
    /// Solver settings.
    pub solver: SolverOptions,
    cache: Mutex<HashMap<String, Arc<Result<MeasuredData, String>>>>,
    /// Engine simulations run so far.
    pub simulations: AtomicUsize,
}

impl Evaluator {
    /// New evaluator.
    pub fn new(model_dir: Option<PathBuf>, solver: SolverOptions) -> Self {
        Self { model_dir, solver, cache: Mutex::new(HashMap::new()), simulations: AtomicUsize::new(0) }
    }

    /// What the test bed would record from `model` on `scenario`.
    pub fn channels(&self, model: &ModelConfig, scenario: &ScenarioConfig) -> Result<MeasuredData, String> {
        let mut physical = model.clone();
        let mc = &mut physical.mechanisms;
        mc.pressure_tdc_offset = None;
        mc.pressure_pegging_offset = None;
        mc.sensor_lag = None;
        let key = serde_json::to_string(&(&physical, scenario)).map_err(|e| e.to_string())?;
        let cached = self.cache.lock().map_err(|e| e.to_string())?.get(&key).cloned();
        let raw = match cached {
            Some(r) => r,
            None => {
                self.simulations.fetch_add(1, Ordering::Relaxed);
                let r =
                    Arc::new(super::simulate::simulate(&physical, self.model_dir.as_deref(), scenario, &self.solver));
                self.cache.lock().map_err(|e| e.to_string())?.insert(key, r.clone());
                r
            }
        };
        let mut d = raw.as_ref().clone()?;
        sensors::apply_faults(&model.mechanisms, &mut d);
        Ok(d)
    }

    /// Noise-weighted residuals (simulated − measured)/σ of `model` against `target`.
    pub fn residual(&self, model: &ModelConfig, target: &Target) -> Result<Vec<f64>, String> {
        let sim = self.channels(model, &target.data.sidecar.scenario)?;
        let at = simulated_at_data(&sim, target.data)?;
        let mut r = Vec::with_capacity(target.len());
        for (c, (_, meas)) in target.data.channels.iter().enumerate() {
            let s = target.sigma[c];
            for &i in &target.idx {
                r.push((at[c][i] - meas[i]) / s);
            }
        }
        Ok(r)
    }
}

/// The base model with a list of (candidate, free value) applied.
pub fn model_with(base: &ModelConfig, parts: &[(&Candidate, f64)]) -> Result<ModelConfig, String> {
    let mut m = base.clone();
    for (c, x) in parts {
        m = with_mechanism(&m, c.spec.name, &c.at(*x))?;
    }
    Ok(m)
}

/// Score of one candidate.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateScore {
    /// Mechanism name.
    pub mechanism: String,
    /// Label (mechanism and fixed parameters).
    pub label: String,
    /// `measurement` or `engine`.
    pub kind: String,
    /// `fitted` (Levenberg–Marquardt) or `screened` (linearised estimate only).
    pub stage: String,
    /// Parameters (fitted, or the linearised estimate).
    pub parameters: BTreeMap<String, f64>,
    /// Standard error of the free parameter (Gauss–Newton covariance).
    pub std_err: f64,
    /// χ² drop predicted by the linearised screening.
    pub screening_delta_chi2: f64,
    /// χ² of the fitted model (NaN if only screened).
    pub chi2: f64,
    /// BIC of the fitted model minus the base model's (negative: better), on the screening
    /// window (the whole record when it is shorter).
    pub delta_bic: f64,
    /// AIC minus the base model's.
    pub delta_aic: f64,
    /// Rank by ΔBIC among the fitted, then by screening among the rest (1 = best).
    pub rank: usize,
}

/// Settings of the search.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    /// Candidates fitted fully after screening.
    pub top_k: usize,
    /// Largest number of causes.
    pub max_causes: usize,
    /// A cause is accepted when it lowers the BIC by more than this (Kass & Raftery 1995:
    /// ΔBIC > 10 is "very strong" evidence).
    pub bic_margin: f64,
    /// Screening runs simulate only the first this many seconds of a longer test (the ranking
    /// needs the transient's response, not its whole tail); fits use the whole record.
    pub screen_window_s: f64,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self { top_k: 3, max_causes: 3, bic_margin: 10.0, screen_window_s: 1.5 }
    }
}

/// An accepted cause.
#[derive(Clone, Debug, Serialize)]
pub struct Cause {
    /// Mechanism name.
    pub mechanism: String,
    /// Label.
    pub label: String,
    /// Fitted parameters by key.
    pub parameters: BTreeMap<String, f64>,
    /// Standard error of the fitted parameter.
    pub std_err: f64,
    /// BIC drop it brought when added \[-\].
    pub delta_bic: f64,
}

/// Outcome of the search.
pub struct SearchResult {
    /// Accepted causes in the order found.
    pub causes: Vec<Cause>,
    /// The extended model.
    pub model: ModelConfig,
    /// Every candidate's score (first round).
    pub candidates: Vec<CandidateScore>,
    /// χ² of the base and of the extended model on the fit data.
    pub chi2_base: f64,
    /// χ² of the extended model.
    pub chi2_final: f64,
    /// Residual of the extended model.
    pub residual_final: Vec<f64>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// What one candidate's screening found: the local quadratic model of the residual in the
/// free parameter's offset δ from neutral, r(δ) ≈ r0 + J δ + ½ H δ², from two extra runs
/// (both sides of neutral, or two points on the one side a bounded parameter has), or one
/// run and H = 0 for the injector candidates, whose effect is linear in the fuel change.
struct Screen {
    /// Slope at neutral (per unit of the parameter): the column later causes are
    /// screened against.
    j: Vec<f64>,
    /// Offset δ minimising the quadratic model within the bounds.
    best: f64,
    /// Predicted χ² drop at `best`.
    drop: f64,
}

/// Minimise Σ (r0 + J δ + ½ H δ²)² over δ ∈ \[lo, hi\]: a grid of 401 points then a golden
/// refinement around the best (no simulations, O(n) per point).
fn quadratic_minimum(r0: &[f64], j: &[f64], h: &[f64], lo: f64, hi: f64) -> (f64, f64) {
    let f = |d: f64| -> f64 { r0.iter().zip(j).zip(h).map(|((r, j), h)| (r + j * d + 0.5 * h * d * d).powi(2)).sum() };
    let n = 400;
    let step = (hi - lo) / n as f64;
    let (mut bi, mut bf) = (0, f64::INFINITY);
    for i in 0..=n {
        let v = f(lo + step * i as f64);
        if v < bf {
            (bi, bf) = (i, v);
        }
    }
    let (mut a, mut b) = (lo + step * (bi as f64 - 1.0).max(0.0), (lo + step * (bi as f64 + 1.0)).min(hi));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) < f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let x = 0.5 * (a + b);
    (x, f(x))
}

fn screen(ev: &Evaluator, base: &ModelConfig, target: &Target, c: &Candidate, r0: &[f64]) -> Option<Screen> {
    let (lo, hi) = c.bounds();
    let n = c.neutral();
    let run = |d: f64| -> Option<Vec<f64>> { ev.residual(&model_with(base, &[(c, n + d)]).ok()?, target).ok() };
    let chi0: f64 = dot(r0, r0);
    let (j, h) = if c.spec.name == "injector_imbalance" {
        let d = 0.25 * (hi - n);
        let r1 = run(d)?;
        (r1.iter().zip(r0).map(|(a, b)| (a - b) / d).collect(), vec![0.0; r0.len()])
    } else {
        // Two offsets d1, d2 (both sides when neutral is interior), quadratic through 0, d1, d2.
        let (d1, d2) = if n > lo && n < hi {
            (-0.25 * (n - lo), 0.25 * (hi - n))
        } else if n <= lo {
            (0.1 * (hi - n), 0.3 * (hi - n))
        } else {
            (-0.1 * (n - lo), -0.3 * (n - lo))
        };
        let (r1, r2) = (run(d1)?, run(d2)?);
        let mut j = Vec::with_capacity(r0.len());
        let mut h = Vec::with_capacity(r0.len());
        for i in 0..r0.len() {
            let (a, b) = ((r1[i] - r0[i]) / d1, (r2[i] - r0[i]) / d2);
            // Divided differences: slope at 0 and curvature of the parabola through the points.
            let hh = 2.0 * (b - a) / (d2 - d1);
            j.push(a - 0.5 * hh * d1);
            h.push(hh);
        }
        (j, h)
    };
    let (best, f) = quadratic_minimum(r0, &j, &h, lo - n, hi - n);
    Some(Screen { j, best, drop: (chi0 - f).max(0.0) })
}

/// A finished fit: (parameters, χ², standard errors, residual).
type Fitted = (Vec<f64>, f64, Vec<f64>, Vec<f64>);

/// Fit the free parameters of `parts` (starting values given) by Levenberg–Marquardt.
fn fit_parts(
    ev: &Evaluator,
    base: &ModelConfig,
    target: &Target,
    parts: &[(&Candidate, f64)],
    max_iter: usize,
) -> Result<Fitted, String> {
    let bounds: Vec<(f64, f64)> = parts.iter().map(|(c, _)| c.bounds()).collect();
    let x0: Vec<f64> = parts.iter().map(|(_, x)| *x).collect();
    let res = |x: &[f64]| {
        let p: Vec<(&Candidate, f64)> = parts.iter().zip(x).map(|((c, _), v)| (*c, *v)).collect();
        ev.residual(&model_with(base, &p)?, target)
    };
    let opts = FitOptions { max_iter, fd_step: 0.01, rel_tol: 1e-3, broyden: true };
    let f = fit_bounded(res, &x0, &bounds, &opts)?;
    let p: Vec<(&Candidate, f64)> = parts.iter().zip(&f.x).map(|((c, _), v)| (*c, *v)).collect();
    let r = ev.residual(&model_with(base, &p)?, target)?;
    Ok((f.x, f.chi2, f.std_err, r))
}

/// Screen, fit and select causes for `target` starting from `base`.
pub fn search(
    ev: &Evaluator,
    base: &ModelConfig,
    target: &Target,
    cands: &[Candidate],
    opts: &SearchOptions,
) -> Result<SearchResult, String> {
    // Screening target: the first `screen_window_s` of a longer test, simulated that long.
    let t = &target.data.t_s;
    let short_idx: Vec<usize> = target.idx.iter().copied().filter(|&i| t[i] - t[0] <= opts.screen_window_s).collect();
    let short_data = (short_idx.len() < target.idx.len()).then(|| {
        let mut d = target.data.clone();
        d.sidecar.scenario.duration_s = d.sidecar.scenario.duration_s.min(opts.screen_window_s + 0.05);
        d
    });
    let short_target = short_data.as_ref().map(|d| Target { data: d, sigma: target.sigma.clone(), idx: short_idx });
    let st = short_target.as_ref().unwrap_or(target);
    // The whole-record base run goes beside the screening (it is needed only after it).
    // Screening: a local quadratic model per candidate, in parallel, in candidate order.
    let (r0, screened) = rayon::join(
        || ev.residual(base, target),
        || -> Result<(Vec<f64>, Vec<Option<Screen>>), String> {
            let r0s = ev.residual(base, st)?;
            let screens = cands.par_iter().map(|c| screen(ev, base, st, c, &r0s)).collect();
            Ok((r0s, screens))
        },
    );
    let r0 = r0?;
    let (r0s, screens) = screened?;
    let n = r0.len();
    let chi2_base = dot(&r0, &r0);
    let ln_n = (n.max(1) as f64).ln();
    let ln_ns = (r0s.len().max(1) as f64).ln();
    // Later causes are screened on the screening window: the current residual restricted to it.
    let restrict = |r: &[f64]| -> Vec<f64> {
        let (nf, ns) = (target.idx.len(), st.idx.len());
        (0..target.data.channels.len()).flat_map(|c| r[c * nf..c * nf + ns].to_vec()).collect()
    };
    let screened: Vec<(f64, f64)> =
        screens.iter().map(|s| s.as_ref().map_or((0.0, 0.0), |s| (s.drop, s.best))).collect();
    let cols: Vec<Option<(f64, Vec<f64>)>> = screens.into_iter().map(|s| s.map(|s| (s.best, s.j))).collect();
    let mut order: Vec<usize> = (0..cands.len()).collect();
    order.sort_by(|&a, &b| screened[b].0.total_cmp(&screened[a].0).then(a.cmp(&b)));
    let start = |i: usize| {
        let (lo, hi) = cands[i].bounds();
        (cands[i].neutral() + screened[i].1).clamp(lo, hi)
    };
    // Full fits of the most promising (those the linear model says can matter at all).
    // A candidate is fitted when its predicted drop could make it a cause (more than the BIC
    // penalty plus the margin) and is within a factor 20 of the best prediction: the quadratic
    // screen ranks well but is not exact, the factor leaves room for its error.
    let best_drop = order.first().map_or(0.0, |&i| screened[i].0);
    let fit_idx: Vec<usize> = order
        .iter()
        .copied()
        .take(opts.top_k)
        .filter(|&i| screened[i].0 > ln_ns + opts.bic_margin && screened[i].0 >= 0.05 * best_drop)
        .collect();
    // The candidates are fitted and ranked on the screening window; the best is then refitted
    // on the whole record (from its window optimum, so in few runs).
    let fits: Vec<(usize, Result<Fitted, String>)> =
        fit_idx.par_iter().map(|&i| (i, fit_parts(ev, base, st, &[(&cands[i], start(i))], 8))).collect();
    let (ns, chi2_base_s) = (r0s.len(), dot(&r0s, &r0s));
    let mut scores: Vec<CandidateScore> = cands
        .iter()
        .enumerate()
        .map(|(i, c)| CandidateScore {
            mechanism: c.spec.name.into(),
            label: c.label.clone(),
            kind: if c.spec.kind == Kind::Measurement { "measurement".into() } else { "engine".into() },
            stage: "screened".into(),
            parameters: c.named(start(i)),
            std_err: f64::NAN,
            screening_delta_chi2: screened[i].0,
            chi2: f64::NAN,
            delta_bic: f64::NAN,
            delta_aic: f64::NAN,
            rank: 0,
        })
        .collect();
    let mut best: Option<(usize, f64, f64, f64, Vec<f64>)> = None; // (cand, x, chi2, se, residual)
    for (i, f) in fits {
        if let Ok((x, chi2, se, r)) = f {
            let s = &mut scores[i];
            s.stage = "fitted".into();
            s.parameters = cands[i].named(x[0]);
            s.std_err = se[0];
            s.chi2 = chi2;
            s.delta_bic = bic(chi2, 1, ns) - bic(chi2_base_s, 0, ns);
            s.delta_aic = chi2 + 2.0 - chi2_base_s;
            if best.as_ref().is_none_or(|b| chi2 < b.2) {
                best = Some((i, x[0], chi2, se[0], r));
            }
        }
    }
    if short_target.is_some()
        && let Some((i, x, ..)) = best
    {
        best = fit_parts(ev, base, target, &[(&cands[i], x)], 2).ok().map(|(x, chi2, se, r)| (i, x[0], chi2, se[0], r));
    }
    // Ranks: fitted by ΔBIC, then the screened by predicted drop.
    let mut rank_order: Vec<usize> = (0..cands.len()).collect();
    rank_order.sort_by(|&a, &b| {
        let key = |i: usize| if scores[i].stage == "fitted" { (0, scores[i].delta_bic) } else { (1, -screened[i].0) };
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1)).then(a.cmp(&b))
    });
    for (r, &i) in rank_order.iter().enumerate() {
        scores[i].rank = r + 1;
    }

    let mut causes: Vec<Cause> = Vec::new();
    let mut chosen: Vec<(usize, f64)> = Vec::new();
    let mut chi2_cur = chi2_base;
    let mut r_cur = r0.clone();
    if let Some((i, x, chi2, se, r)) = best
        && chi2_base - chi2 - ln_n > opts.bic_margin
    {
        causes.push(Cause {
            mechanism: cands[i].spec.name.into(),
            label: cands[i].label.clone(),
            parameters: cands[i].named(x),
            std_err: se,
            delta_bic: chi2 + ln_n - chi2_base,
        });
        chosen.push((i, x));
        chi2_cur = chi2;
        r_cur = r;
    }
    // Further causes: screen with the base columns projected orthogonal to the chosen ones.
    while !chosen.is_empty() && causes.len() < opts.max_causes {
        let basis: Vec<Vec<f64>> =
            orthonormal(chosen.iter().filter_map(|(i, _)| cols[*i].as_ref().map(|c| c.1.clone())));
        let r_cur_s = restrict(&r_cur);
        let mut pred: Vec<(f64, usize)> = Vec::new();
        for (j, col) in cols.iter().enumerate() {
            let Some((_, cj)) = col else { continue };
            if chosen.iter().any(|(i, _)| cands[*i].spec.name == cands[j].spec.name) {
                continue;
            }
            let mut v = cj.clone();
            for b in &basis {
                let p = dot(b, &v);
                for (vi, bi) in v.iter_mut().zip(b) {
                    *vi -= p * bi;
                }
            }
            let vv = dot(&v, &v);
            if vv > 1e-12 * dot(cj, cj) {
                let vr = dot(&v, &r_cur_s);
                pred.push((vr * vr / vv, j));
            }
        }
        pred.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let tries: Vec<usize> =
            pred.iter().take(2).filter(|(d, _)| *d > ln_ns + opts.bic_margin).map(|(_, j)| *j).collect();
        let results: Vec<(usize, Result<Fitted, String>)> = tries
            .par_iter()
            .map(|&j| {
                let mut parts: Vec<(&Candidate, f64)> = chosen.iter().map(|(i, x)| (&cands[*i], *x)).collect();
                parts.push((&cands[j], start(j)));
                (j, fit_parts(ev, base, target, &parts, 8))
            })
            .collect();
        let mut next: Option<(usize, Fitted)> = None;
        for (j, res) in results {
            if let Ok(f) = res
                && next.as_ref().is_none_or(|b| f.1 < b.1.1)
            {
                next = Some((j, f));
            }
        }
        match next {
            Some((j, (x, chi2, se, r))) if chi2_cur - chi2 - ln_n > opts.bic_margin => {
                for (k, c) in chosen.iter_mut().enumerate() {
                    c.1 = x[k];
                    causes[k].parameters = cands[c.0].named(x[k]);
                    causes[k].std_err = se[k];
                }
                let last = x[x.len() - 1];
                causes.push(Cause {
                    mechanism: cands[j].spec.name.into(),
                    label: cands[j].label.clone(),
                    parameters: cands[j].named(last),
                    std_err: se[se.len() - 1],
                    delta_bic: chi2 + ln_n - chi2_cur,
                });
                chosen.push((j, last));
                chi2_cur = chi2;
                r_cur = r;
            }
            _ => break,
        }
    }
    let parts: Vec<(&Candidate, f64)> = chosen.iter().map(|(i, x)| (&cands[*i], *x)).collect();
    let model = model_with(base, &parts)?;
    Ok(SearchResult { causes, model, candidates: scores, chi2_base, chi2_final: chi2_cur, residual_final: r_cur })
}

/// Gram–Schmidt orthonormal basis of the given vectors (dependent ones dropped).
fn orthonormal(vs: impl Iterator<Item = Vec<f64>>) -> Vec<Vec<f64>> {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for mut v in vs {
        for b in &basis {
            let p = dot(b, &v);
            for (vi, bi) in v.iter_mut().zip(b) {
                *vi -= p * bi;
            }
        }
        let norm = dot(&v, &v).sqrt();
        if norm > 1e-300 {
            basis.push(v.iter().map(|x| x / norm).collect());
        }
    }
    basis
}
