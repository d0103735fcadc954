//! `dieselsim calibrate`: fit the unconfirmed (\[F\]) constants of an engine model to the
//! 1998 paper's steady-state targets by bounded Levenberg–Marquardt ([`crate::fit`]).
//!
//! Only steady operating points are used, as the paper did ("the steady-state measurements
//! are used for the calibration of the individual submodel constants"). Every target names
//! its source; each residual is (model − target)/σ with σ the tolerance of the validation
//! issue (or 5 % where the paper gives a plain number). The transients stay predictions.

use super::{Simulation, SteadyReport};
use crate::config::{ModelConfig, ScenarioConfig};
use crate::fit::{FitOptions, fit_bounded};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// What a target compares, read from a steady report.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Net brake torque \[N m\].
    TorqueNm,
    /// Brake power \[kW\].
    PowerKw,
    /// Brake specific fuel consumption \[g/kWh\].
    BsfcGKwh,
    /// Boost pressure, absolute \[bar\].
    BoostBar,
    /// Turbocharger speed \[krpm\].
    TcSpeedKrpm,
    /// Engine fuel flow \[kg/h\] (bsfc × power).
    FuelKgH,
    /// Largest main-chamber pressure of the cycle \[bar\].
    PmaxBar,
}

impl Quantity {
    /// The quantity in a steady report.
    pub fn read(self, r: &SteadyReport) -> f64 {
        match self {
            Self::TorqueNm => r.net_torque_nm.min(r.torque_nm),
            Self::PowerKw => r.power_kw,
            Self::BsfcGKwh => r.bsfc_g_kwh,
            Self::BoostBar => r.boost_bar,
            Self::TcSpeedKrpm => r.tc_speed_rpm / 1e3,
            Self::FuelKgH => r.bsfc_g_kwh * r.power_kw / 1e3,
            Self::PmaxBar => r.pmax_bar,
        }
    }
}

/// One steady target of the calibration.
#[derive(Clone, Debug, Serialize)]
pub struct Target {
    /// What it is.
    pub name: &'static str,
    /// Operating point: speed \[rpm\].
    pub speed_rpm: f64,
    /// Operating point: load \[% of the full-load torque curve\]; above 100 means the rack
    /// is at its stop (the engine gives what full fuelling gives).
    pub load_pct: f64,
    /// Quantity compared.
    pub quantity: Quantity,
    /// Target value.
    pub value: f64,
    /// Weight σ of the residual (model − value)/σ, in the quantity's unit.
    pub sigma: f64,
    /// Where the value comes from.
    pub source: &'static str,
}

/// Full fuelling: a demand above the full-load curve puts the rack on its stop.
const FULL_RACK_LOAD_PCT: f64 = 130.0;

/// The paper's steady targets (Rakopoulos, Giakoumis & Hountalas 1998, Table 1 and §4).
pub fn paper_targets() -> Vec<Target> {
    let t = |name, speed_rpm, load_pct, quantity, value, sigma, source| Target {
        name,
        speed_rpm,
        load_pct,
        quantity,
        value,
        sigma,
        source,
    };
    use Quantity::*;
    vec![
        t(
            "full-load torque at 1250 rpm [N m]",
            1250.0,
            FULL_RACK_LOAD_PCT,
            TorqueNm,
            1520.0,
            76.0,
            "Table 1: 1520 N m at 1250 rpm; σ = 5 %",
        ),
        t(
            "full-load power at 1500 rpm [kW]",
            1500.0,
            FULL_RACK_LOAD_PCT,
            PowerKw,
            236.0,
            11.8,
            "Table 1: 320 HP (236 kW) at 1500 rpm; σ = 5 %",
        ),
        t(
            "full-load bsfc at 1250 rpm [g/kWh]",
            1250.0,
            FULL_RACK_LOAD_PCT,
            BsfcGKwh,
            215.0,
            15.0,
            "§4: 200–230 g/kWh; centre ± half band",
        ),
        t(
            "full-load boost at 1250 rpm [bar abs]",
            1250.0,
            FULL_RACK_LOAD_PCT,
            BoostBar,
            1.65,
            0.05,
            "§4: 1.6–1.7 bar; centre ± half band",
        ),
        t(
            "full-load turbocharger speed at 1250 rpm [krpm]",
            1250.0,
            FULL_RACK_LOAD_PCT,
            TcSpeedKrpm,
            42.5,
            2.5,
            "§4: 40–45 krpm; centre ± half band",
        ),
        t(
            "fuel flow at 1250 rpm, 25 % load [kg/h]",
            1250.0,
            25.0,
            FuelKgH,
            13.0,
            0.65,
            "§4: 13–37 kg/h over 25–90 % load at 1250 rpm; σ = 5 %",
        ),
        t(
            "fuel flow at 1250 rpm, 90 % load [kg/h]",
            1250.0,
            90.0,
            FuelKgH,
            37.0,
            1.85,
            "§4: 13–37 kg/h over 25–90 % load at 1250 rpm; σ = 5 %",
        ),
        t(
            "max pressure at 1000 rpm, 3 % load [bar]",
            1000.0,
            3.0,
            PmaxBar,
            50.0,
            5.0,
            "§5, Figure 7: the initial steady state of the speed test, 50 bar; σ = 10 %",
        ),
    ]
}

/// One calibrated constant: how it is read from and written into a model.
#[derive(Clone, Debug, Serialize)]
pub struct Param {
    /// JSON path in the model file (or a description for derived parameters).
    pub key: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Why it is free: what physics.md or the paper says about it.
    pub why: &'static str,
    #[serde(skip)]
    get: fn(&ModelConfig) -> f64,
    #[serde(skip)]
    set: fn(&mut ModelConfig, f64),
}

/// Full-rack delivery of the pump at `n_rpm` \[mg/stroke\] (linear in speed between the
/// map's columns, on the last rack row).
fn full_rack_fuel_at(m: &ModelConfig, n_rpm: f64) -> f64 {
    let p = &m.pump;
    let row = p.fuel_mg_per_stroke.last().map(|r| r.as_slice()).unwrap_or(&[]);
    let s = &p.speed_rpm;
    let i = s.iter().rposition(|&v| v <= n_rpm).unwrap_or(0).min(s.len().saturating_sub(2));
    let w = ((n_rpm - s[i]) / (s[i + 1] - s[i])).clamp(0.0, 1.0);
    row[i] * (1.0 - w) + row[i + 1] * w
}

fn full_rack_fuel_mg(m: &ModelConfig) -> f64 {
    full_rack_fuel_at(m, 1250.0)
}

/// Scale the whole pump map so that the full-rack delivery at 1250 rpm becomes `v`: the
/// map's shape is kept.
fn set_full_rack_fuel_mg(m: &mut ModelConfig, v: f64) {
    let f = v / full_rack_fuel_mg(m);
    for row in &mut m.pump.fuel_mg_per_stroke {
        for x in row.iter_mut() {
            *x *= f;
        }
    }
}

/// Full-rack delivery at 1500 rpm over that at 1250 rpm \[-\].
fn pump_speed_ratio(m: &ModelConfig) -> f64 {
    full_rack_fuel_at(m, 1500.0) / full_rack_fuel_at(m, 1250.0)
}

/// Tilt the pump map above 1250 rpm so that the full-rack delivery ratio 1500/1250 becomes
/// `r`: column N > 1250 rpm is multiplied by 1 + (r/r₀ − 1)(N − 1250)/250; the columns up to
/// 1250 rpm keep their shape (the paper's Figure 2 gives the falling trend, not its slope).
fn set_pump_speed_ratio(m: &mut ModelConfig, r: f64) {
    let k = r / pump_speed_ratio(m) - 1.0;
    let speeds = m.pump.speed_rpm.clone();
    for row in &mut m.pump.fuel_mg_per_stroke {
        for (x, n) in row.iter_mut().zip(&speeds) {
            *x *= 1.0 + k * (n - 1250.0).max(0.0) / 250.0;
        }
    }
}

/// The constants the calibration fits, with their bounds.
pub fn calibration_params() -> Vec<Param> {
    vec![
        Param {
            key: "heat_transfer.annand_a",
            unit: "-",
            lo: 0.35,
            hi: 0.8,
            why: "Annand a; the MWM value was not found [F]; bounds: Annand's range 0.35–0.8 (physics.md §6.1)",
            get: |m| m.heat_transfer.annand_a,
            set: |m, v| m.heat_transfer.annand_a = v,
        },
        Param {
            key: "heat_transfer.prechamber_multiplier",
            unit: "-",
            lo: 0.05,
            hi: 1.5,
            why: "the prechamber velocity scale max(S̄p, |u_throat|) is common practice, not a law [F]",
            get: |m| m.heat_transfer.prechamber_multiplier,
            set: |m, v| m.heat_transfer.prechamber_multiplier = v,
        },
        Param {
            key: "friction.fmep_ref_bar",
            unit: "bar",
            lo: 1.0,
            hi: 2.5,
            why: "the fmep at 1500 rpm the Rezeka–Henein constants are set to [F]; 1.5–2.0 bar expected for a 16.6 l engine (physics.md §7.4), 1.0 allowed",
            get: |m| m.friction.fmep_ref_bar,
            set: |m, v| m.friction.fmep_ref_bar = v,
        },
        Param {
            key: "injection.soi_deg_btdc",
            unit: "°CA BTDC",
            lo: 0.0,
            hi: 20.0,
            why: "static injection timing, not given by the paper [F]; sets the pressure peak",
            get: |m| m.injection.soi_deg_btdc,
            set: |m, v| m.injection.soi_deg_btdc = v,
        },
        Param {
            key: "pump.fuel_mg_per_stroke (full rack at 1250 rpm; the map is scaled)",
            unit: "mg/stroke",
            lo: 150.0,
            hi: 260.0,
            why: "the paper's Figure 2 gives the shape of the pump map, not its calibration",
            get: full_rack_fuel_mg,
            set: set_full_rack_fuel_mg,
        },
        Param {
            key: "pump.fuel_mg_per_stroke (full-rack delivery ratio 1500/1250 rpm; the map is tilted in speed)",
            unit: "-",
            lo: 0.9,
            hi: 1.0,
            why: "the paper (Figure 2, §5) says the delivery falls with speed at full rack, so at most 1; its slope is not given",
            get: pump_speed_ratio,
            set: set_pump_speed_ratio,
        },
        Param {
            key: "turbocharger.turbine_flow_scale",
            unit: "-",
            lo: 0.5,
            hi: 1.3,
            why: "the KKK maps are synthetic (shape from the type, scale unknown) [F]",
            get: |m| m.turbocharger.turbine_flow_scale,
            set: |m, v| m.turbocharger.turbine_flow_scale = v,
        },
        Param {
            key: "turbocharger.turbine_efficiency_scale",
            unit: "-",
            lo: 0.7,
            hi: 1.2,
            why: "as above: the turbine map's efficiency level is not known [F]",
            get: |m| m.turbocharger.turbine_efficiency_scale,
            set: |m, v| m.turbocharger.turbine_efficiency_scale = v,
        },
    ]
}

/// A model with the parameters `x` written in.
pub fn apply(base: &ModelConfig, params: &[Param], x: &[f64]) -> ModelConfig {
    let mut m = base.clone();
    for (p, v) in params.iter().zip(x) {
        (p.set)(&mut m, *v);
    }
    m
}

/// Steady-search tolerance of the calibration runs: tighter than the default 1e-3 so the
/// finite-difference Jacobian sees the parameters rather than the search's stopping noise
/// (at 1e-4 the bsfc is repeatable to 3e-5 relative, measured at 1250 rpm 25 %).
const STEADY_TOLERANCE: f64 = 1e-4;

/// Run the steady points of `targets` on `model` and read each target's quantity.
pub fn evaluate(
    model: &ModelConfig,
    scenario: &ScenarioConfig,
    model_dir: Option<&Path>,
    targets: &[Target],
) -> Result<Vec<f64>, String> {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for t in targets {
        if !points.contains(&(t.speed_rpm, t.load_pct)) {
            points.push((t.speed_rpm, t.load_pct));
        }
    }
    let reports: Vec<Result<SteadyReport, String>> = points
        .par_iter()
        .map(|&(speed, load)| {
            let mut s = scenario.clone();
            s.initial.speed_rpm = speed;
            s.initial.load_pct = load;
            let mut sim = Simulation::new(model, &s, model_dir).map_err(|e| e.to_string())?;
            sim.steady.tolerance = STEADY_TOLERANCE;
            let r = sim.steady_only();
            if let Some(e) = r.error {
                return Err(format!("steady {speed} rpm {load} %: {e}"));
            }
            r.steady.ok_or_else(|| format!("steady {speed} rpm {load} %: no steady state"))
        })
        .collect();
    targets
        .iter()
        .map(|t| {
            let i = points.iter().position(|p| *p == (t.speed_rpm, t.load_pct)).unwrap_or(0);
            reports[i].as_ref().map(|r| t.quantity.read(r)).map_err(Clone::clone)
        })
        .collect()
}

/// A fitted parameter in the report.
#[derive(Clone, Debug, Serialize)]
pub struct FittedParam {
    /// The parameter.
    #[serde(flatten)]
    pub param: Param,
    /// Start value (the input model's).
    pub start: f64,
    /// Fitted value.
    pub fitted: f64,
    /// Standard error from the Gauss–Newton covariance (σ-weighted residuals).
    pub std_err: f64,
    /// Whether the fit ended on a bound.
    pub at_bound: bool,
}

/// A target in the report.
#[derive(Clone, Debug, Serialize)]
pub struct TargetResult {
    /// The target.
    #[serde(flatten)]
    pub target: Target,
    /// Model value before calibration.
    pub before: f64,
    /// Model value after calibration.
    pub after: f64,
    /// Whether |after − value| ≤ σ.
    pub within: bool,
}

/// The calibration report (`calibration.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    /// Fitted parameters.
    pub params: Vec<FittedParam>,
    /// Targets, before and after.
    pub targets: Vec<TargetResult>,
    /// χ² (sum of squared σ-weighted residuals) before.
    pub chi2_before: f64,
    /// χ² after.
    pub chi2_after: f64,
    /// Model evaluations (each: every steady point of the targets).
    pub evaluations: usize,
    /// LM iterations.
    pub iterations: usize,
    /// Runs of the dynamics stage (empty when it was skipped); the last one is the result.
    pub dynamics: Vec<DynamicsRun>,
    /// The calibrated model.
    #[serde(skip)]
    pub model: ModelConfig,
}

/// Calibrate `base` to the paper's steady targets.
pub fn calibrate(
    base: &ModelConfig,
    scenario: &ScenarioConfig,
    model_dir: Option<&Path>,
    max_iter: usize,
) -> Result<Calibration, String> {
    let targets = paper_targets();
    let params = calibration_params();
    let x0: Vec<f64> = params.iter().map(|p| (p.get)(base)).collect();
    let bounds: Vec<(f64, f64)> = params.iter().map(|p| (p.lo, p.hi)).collect();
    let fail = |msg: String| format!("calibration: {msg}");
    let count = std::sync::atomic::AtomicUsize::new(0);
    let residual = |x: &[f64]| -> Result<Vec<f64>, String> {
        let m = apply(base, &params, x);
        let v = evaluate(&m, scenario, model_dir, &targets)?;
        let r: Vec<f64> = v.iter().zip(&targets).map(|(v, t)| (v - t.value) / t.sigma).collect();
        let k = count.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        eprintln!("calibrate: evaluation {k}: χ² = {:.3}", r.iter().map(|r| r * r).sum::<f64>());
        Ok(r)
    };
    let before = evaluate(base, scenario, model_dir, &targets).map_err(fail)?;
    let opts = FitOptions { max_iter, fd_step: 0.02, rel_tol: 1e-3, broyden: false };
    let fit = fit_bounded(residual, &x0, &bounds, &opts).map_err(fail)?;
    let model = apply(base, &params, &fit.x);
    let after = evaluate(&model, scenario, model_dir, &targets).map_err(fail)?;
    let chi2 = |v: &[f64]| v.iter().zip(&targets).map(|(v, t)| ((v - t.value) / t.sigma).powi(2)).sum::<f64>();
    Ok(Calibration {
        params: params
            .iter()
            .enumerate()
            .map(|(i, p)| FittedParam {
                param: p.clone(),
                start: x0[i],
                fitted: fit.x[i],
                std_err: fit.std_err[i],
                at_bound: fit.x[i] <= p.lo + 1e-9 * (p.hi - p.lo) || fit.x[i] >= p.hi - 1e-9 * (p.hi - p.lo),
            })
            .collect(),
        chi2_before: chi2(&before),
        chi2_after: chi2(&after),
        targets: targets
            .into_iter()
            .zip(before.iter().zip(&after))
            .map(|(t, (b, a))| {
                let within = (a - t.value).abs() <= t.sigma;
                TargetResult { target: t, before: *b, after: *a, within }
            })
            .collect(),
        evaluations: fit.evaluations,
        iterations: fit.iterations,
        dynamics: Vec::new(),
        model,
    })
}

/// Target of the dynamics stage: the 10→50 % test's boost response delay \[cycles\] (the
/// paper: boost and turbocharger speed respond after about 1.2 s, 12 cycles).
pub const BOOST_DELAY_CYCLES: f64 = 12.0;
/// Target of the dynamics stage: the 10→50 % test's final speed droop \[rpm\] (paper: ≈25).
pub const FINAL_DROOP_RPM: f64 = 25.0;
/// Brake fill time constants tried \[s\]: the boost delay is a whole number of cycles, not
/// a smooth function, so it is searched on a grid rather than by LM.
const BRAKE_TAU_GRID_S: [f64; 7] = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];

/// One 10→50 % run of the dynamics stage.
#[derive(Clone, Debug, Serialize)]
pub struct DynamicsRun {
    /// Brake fill time constant \[s\].
    pub brake_fill_time_constant_s: f64,
    /// Governor gain \[% rack per rpm\].
    pub governor_gain_pct_per_rpm: f64,
    /// Boost response delay \[cycles\] (10 % of the boost change).
    pub boost_delay_cycles: f64,
    /// Final speed droop \[rpm\].
    pub final_droop_rpm: f64,
}

/// Second stage, as the issue allows: the brake's fill time constant (to the boost delay)
/// and the governor gain (to the final droop) from the 10→50 % transient at 1180 rpm.
pub fn calibrate_dynamics(
    base: &ModelConfig,
    scenario: &ScenarioConfig,
    model_dir: Option<&Path>,
) -> Result<(ModelConfig, Vec<DynamicsRun>), String> {
    let run = |tau: f64, gain: f64| -> Result<DynamicsRun, String> {
        let mut m = base.clone();
        m.brake.fill_time_constant_s = tau;
        m.governor.gain_pct_per_rpm = gain;
        let sim = Simulation::new(&m, scenario, model_dir).map_err(|e| e.to_string())?;
        let r = sim.run();
        if let Some(e) = &r.error {
            return Err(format!("10→50 % with brake τ {tau} s, gain {gain}: {e}"));
        }
        Ok(DynamicsRun {
            brake_fill_time_constant_s: tau,
            governor_gain_pct_per_rpm: gain,
            boost_delay_cycles: super::validate::boost_delay_cycles(&r),
            final_droop_rpm: super::validate::droop_rpm(&r),
        })
    };
    let g0 = base.governor.gain_pct_per_rpm;
    let grid: Vec<DynamicsRun> = BRAKE_TAU_GRID_S.par_iter().map(|&tau| run(tau, g0)).collect::<Result<_, _>>()?;
    // Closest delay; among equals the smaller time constant.
    let best = grid
        .iter()
        .min_by(|a, b| {
            let da = (a.boost_delay_cycles - BOOST_DELAY_CYCLES).abs();
            let db = (b.boost_delay_cycles - BOOST_DELAY_CYCLES).abs();
            da.total_cmp(&db).then(a.brake_fill_time_constant_s.total_cmp(&b.brake_fill_time_constant_s))
        })
        .cloned()
        .ok_or("no brake time constant tried")?;
    let tau = best.brake_fill_time_constant_s;
    let mut runs = grid;
    // Governor gain by the secant method on droop − target (the droop is about ∝ 1/gain).
    let (mut ga, mut fa) = (g0, best.final_droop_rpm - FINAL_DROOP_RPM);
    let mut gb = g0 * best.final_droop_rpm / FINAL_DROOP_RPM;
    for _ in 0..4 {
        let r = run(tau, gb)?;
        let fb = r.final_droop_rpm - FINAL_DROOP_RPM;
        runs.push(r);
        if fb.abs() < 0.05 || (fb - fa).abs() < 1e-9 {
            break;
        }
        let gn = (gb - fb * (gb - ga) / (fb - fa)).clamp(0.2 * g0, 5.0 * g0);
        (ga, fa, gb) = (gb, fb, gn);
    }
    let last = runs.last().cloned().ok_or("no governor run")?;
    let mut m = base.clone();
    m.brake.fill_time_constant_s = tau;
    m.governor.gain_pct_per_rpm = last.governor_gain_pct_per_rpm;
    Ok((m, runs))
}

/// `calibration.md`: the parameter and target tables.
pub fn markdown(c: &Calibration) -> String {
    let mut s = String::from("| constant | unit | start | calibrated | ± s.e. | bounds |\n|---|---|---|---|---|---|\n");
    for p in &c.params {
        s.push_str(&format!(
            "| `{}` | {} | {:.4} | {:.4} | {:.2e} | [{}, {}]{} |\n",
            p.param.key,
            p.param.unit,
            p.start,
            p.fitted,
            p.std_err,
            p.param.lo,
            p.param.hi,
            if p.at_bound { " (at bound)" } else { "" }
        ));
    }
    s.push_str("\n| target | paper | σ | before | after | within σ | source |\n|---|---|---|---|---|---|---|\n");
    for t in &c.targets {
        s.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.3} | {} | {} |\n",
            t.target.name,
            t.target.value,
            t.target.sigma,
            t.before,
            t.after,
            if t.within { "yes" } else { "no" },
            t.target.source
        ));
    }
    s.push_str(&format!(
        "\nχ² {:.2} → {:.2} ({} model evaluations, {} LM iterations)\n",
        c.chi2_before, c.chi2_after, c.evaluations, c.iterations
    ));
    if let Some(last) = c.dynamics.last() {
        s.push_str(&format!(
            "\nDynamics stage (10→50 % at 1180 rpm; targets: boost delay {BOOST_DELAY_CYCLES} cycles, final droop {FINAL_DROOP_RPM} rpm):\n\n| brake fill τ [s] | governor gain [%/rpm] | boost delay [cycles] | final droop [rpm] |\n|---|---|---|---|\n"
        ));
        for r in &c.dynamics {
            s.push_str(&format!(
                "| {} | {:.4} | {} | {:.2} |\n",
                r.brake_fill_time_constant_s, r.governor_gain_pct_per_rpm, r.boost_delay_cycles, r.final_droop_rpm
            ));
        }
        s.push_str(&format!(
            "\nChosen: brake.fill_time_constant_s = {}, governor.gain_pct_per_rpm = {:.4}\n",
            last.brake_fill_time_constant_s, last.governor_gain_pct_per_rpm
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_round_trip_through_the_model() {
        let base = crate::config::default_model();
        let params = calibration_params();
        let x: Vec<f64> = params.iter().map(|p| 0.5 * (p.lo + p.hi)).collect();
        let m = apply(&base, &params, &x);
        for (p, v) in params.iter().zip(&x) {
            assert!(((p.get)(&m) - v).abs() < 1e-9 * v.abs().max(1.0), "{}", p.key);
        }
        // The pump map keeps its shape: every entry scaled by the same factor.
        // The 1250 rpm column keeps its shape: every rack row scaled by the same factor.
        let f = m.pump.fuel_mg_per_stroke[3][2] / base.pump.fuel_mg_per_stroke[3][2];
        let g = m.pump.fuel_mg_per_stroke[5][2] / base.pump.fuel_mg_per_stroke[5][2];
        assert!((f - g).abs() < 1e-12);
        // Start values of the shipped model lie inside the bounds.
        for p in &params {
            let v = (p.get)(&base);
            assert!(v >= p.lo && v <= p.hi, "{} = {v} outside [{}, {}]", p.key, p.lo, p.hi);
        }
    }

    #[test]
    fn targets_have_positive_weights_and_sources() {
        for t in paper_targets() {
            assert!(t.sigma > 0.0 && t.value > 0.0 && !t.source.is_empty(), "{}", t.name);
        }
    }
}
