//! A simulation run: steady-state search at the scenario's initial point, then the
//! transient, with per-cycle records, optional 1 °CA traces and conservation checks.

pub mod calibrate;
pub mod output;
pub mod plot;
pub mod recorder;
pub mod reference;
mod runner;
pub mod sensitivity;
pub mod study;
pub mod validate;

pub use recorder::{CycleRecord, TraceRow};
pub use runner::{EventRecord, RunResult, StartState, SteadyReport};

use crate::config::{ModelConfig, ScenarioConfig};
use crate::engine::layout::{cyl, gov, vol};
use crate::engine::{Engine, Environment, Schedule};
use crate::error::{ConfigError, Issue, SimError};
use crate::physics::oil::{OilGrade, viscosity_pa_s};
use crate::solver::SolverOptions;
use crate::units::{bar, celsius_to_k, rpm_to_rad_s};
use std::f64::consts::PI;
use std::path::Path;

/// Steady-state search settings.
#[derive(Clone, Debug)]
pub struct SteadyOptions {
    /// Largest number of cycles.
    pub max_cycles: usize,
    /// Tolerance on the cycle-to-cycle relative change of torque balance, boost,
    /// turbocharger speed and rack.
    pub tolerance: f64,
    /// Divisor of wall heat capacities during the search (walls settle in a few cycles).
    pub wall_capacity_divisor: f64,
    /// Divisor of the turbocharger inertia during the search.
    pub tc_inertia_divisor: f64,
}

impl Default for SteadyOptions {
    fn default() -> Self {
        Self { max_cycles: 120, tolerance: 1e-3, wall_capacity_divisor: 100.0, tc_inertia_divisor: 10.0 }
    }
}

/// Everything needed to run one model on one scenario.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The engine with the scenario's schedules.
    pub engine: Engine,
    /// Ambient, coolant and oil.
    pub env: Environment,
    /// Initial speed \[rad/s\].
    pub omega0: f64,
    /// Initial load \[fraction of full-load torque\].
    pub load0: f64,
    /// Transient duration \[s\].
    pub duration: f64,
    /// Solver settings.
    pub solver: SolverOptions,
    /// Steady-search settings.
    pub steady: SteadyOptions,
    /// Write 1 °CA traces.
    pub traces: bool,
    /// Show a progress bar (only on a terminal).
    pub progress: bool,
    /// Fault injection for tests of the failure path: (transient time \[s\], state index)
    /// whose rate becomes NaN from then on. None in normal runs.
    pub fault_nan: Option<(f64, usize)>,
    /// Start the transient from this state instead of searching the steady state.
    pub start: Option<StartState>,
}

impl Simulation {
    /// Build from validated inputs; `model_dir` locates the map files (None: embedded model).
    pub fn new(model: &ModelConfig, scenario: &ScenarioConfig, model_dir: Option<&Path>) -> Result<Self, ConfigError> {
        let mut engine = Engine::build(model, model_dir)?;
        let grade = OilGrade::from_name(&scenario.oil.grade).ok_or_else(|| ConfigError {
            file: "(scenario)".into(),
            issues: vec![Issue {
                path: "oil.grade".into(),
                message: format!(
                    "\"{}\" is not a known oil grade: expected one of SAE 10, SAE 20, SAE 30, SAE 40, SAE 50, 10W-30, 15W-40, 20W-50",
                    scenario.oil.grade
                ),
            }],
        })?;
        let t_oil = celsius_to_k(scenario.oil.temperature_c);
        let (mu_oil, mu_oil_ref) = (viscosity_pa_s(grade, t_oil), viscosity_pa_s(OilGrade::Sae30, celsius_to_k(90.0)));
        let env = Environment {
            p_amb: bar(scenario.ambient.p_bar),
            t_amb: scenario.ambient.temperature_k,
            t_coolant: scenario.coolant_temperature_k,
            t_oil,
            mu_oil,
            mu_oil_ref,
            mu_friction: engine.friction_viscosity_for(mu_oil, mu_oil_ref),
        };
        engine.load = Schedule { points: scenario.load_schedule.iter().map(|p| (p.t_s, p.load_pct)).collect() };
        engine.lever =
            Schedule { points: scenario.lever_schedule.iter().map(|p| (p.t_s, p.speed_setting_change_rpm)).collect() };
        let omega0 = rpm_to_rad_s(scenario.initial.speed_rpm);
        engine.initial_speed_hint = omega0;
        Ok(Self {
            engine,
            env,
            omega0,
            load0: scenario.initial.load_pct / 100.0,
            duration: scenario.duration_s,
            solver: SolverOptions::default(),
            steady: SteadyOptions::default(),
            traces: false,
            progress: false,
            fault_nan: None,
            start: None,
        })
    }

    /// Rack fraction that delivers `fuel` \[kg/stroke\] at speed ω (bisection on the pump map).
    pub fn rack_for_fuel(&self, fuel: f64, omega: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.engine.fuel_per_stroke(mid, omega) < fuel {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// A first guess of the state at crank angle −π (cylinder 1 at BDC) for the initial
    /// point; the steady-state search takes it from there.
    pub fn initial_guess(&self) -> Vec<f64> {
        let e = &self.engine;
        let l = &e.layout;
        let mut y = vec![0.0; l.n];
        let load = self.load0;
        let torque = load * e.full_load_torque(self.omega0);
        // Fuel for that torque at a brake efficiency of ~38 %.
        let fuel = torque * 4.0 * PI / (0.38 * e.lhv * e.n_cyl as f64);
        let rack = self.rack_for_fuel(fuel, self.omega0).max(0.05);
        y[l.crank] = -PI;
        y[l.crank + 1] = self.omega0;
        y[l.turbo] = rpm_to_rad_s(15000.0 + 28000.0 * load);
        y[l.gov + gov::RACK] = rack;
        y[l.brake] = load;
        let p_boost = self.env.p_amb * (1.0 + 0.6 * load);
        let fill = |y: &mut [f64], p: f64, t: f64, v: f64, x: f64| {
            let r = e.gas.r_gas(x);
            let m = p * v / (r * t);
            y[vol::M] = m;
            y[vol::MB] = m * x;
            y[vol::U] = m * e.gas.u_sensible(t, x);
        };
        fill(&mut y[l.cac..], p_boost * 1.03, 380.0, e.v_cac, 0.0);
        fill(&mut y[l.im..], p_boost, 325.0, e.v_im, 0.0);
        for b in 0..2 {
            fill(&mut y[l.ex[b]..], p_boost * 0.95, 650.0 + 250.0 * load, e.v_exb, 0.02);
        }
        for k in 0..e.n_cyl {
            let o = l.cyl[k];
            let v = e.main_volume(k, -PI);
            fill(&mut y[o + cyl::MC..], p_boost, 340.0, v, 0.01);
            if e.idi {
                fill(&mut y[o + cyl::PC..], p_boost, 340.0, e.v_pc, 0.01);
            } else {
                // DI: the prechamber entries are inert placeholders (never integrated).
                fill(&mut y[o + cyl::PC..], 1e5, 300.0, 1e-6, 0.0);
            }
            let tw = [480.0, 420.0, 560.0, 470.0, 430.0, 380.0, 560.0, 450.0];
            y[o + cyl::WALL..o + cyl::WALL + cyl::N_WALL].copy_from_slice(&tw);
        }
        if let Some(i) = l.ac_t_out {
            y[i] = 325.0;
        }
        // Filtered accelerations (transient mechanisms) start at rest: zero.
        y
    }

    /// Run the steady-state search and then the transient.
    pub fn run(&self) -> RunResult {
        runner::run(self, true)
    }

    /// Run the steady-state search only.
    pub fn steady_only(&self) -> RunResult {
        runner::run(self, false)
    }
}

/// Errors of a whole run as a convenience for callers.
pub type RunError = SimError;
