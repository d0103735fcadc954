//! The drive logic of a run: the steady-state search (speed held by an ideal dynamometer,
//! rack set between cycles until the torque balances the load) and the transient (speed
//! free, governor and brake dynamics on).

use super::Simulation;
use super::recorder::{CycleRecord, Recorder, TraceRow, invariants};
use crate::engine::Modes;
use crate::engine::events::EventKind;
use crate::engine::layout::{crank, cyl, gov};
use crate::error::SimError;
use crate::solver::{Driver, SolverStats, integrate};
use crate::units::{rad_s_to_rpm, to_deg};
use serde::Serialize;
use std::cell::RefCell;
use std::f64::consts::PI;

/// Outcome of the steady-state search.
#[derive(Clone, Debug, Serialize)]
pub struct SteadyReport {
    /// Whether the tolerance was met.
    pub converged: bool,
    /// Cycles run.
    pub cycles: usize,
    /// Last cycle-to-cycle relative change.
    pub last_change: f64,
    /// Tolerance asked for.
    pub tolerance: f64,
    /// Rack at the steady point \[%\].
    pub rack_pct: f64,
    /// Speed \[rpm\].
    pub speed_rpm: f64,
    /// Brake torque demanded \[N m\].
    pub torque_nm: f64,
    /// Net (indicated − friction) torque reached \[N m\].
    pub net_torque_nm: f64,
    /// Whether the rack sat at a stop, so the demanded torque could not be met.
    pub rack_limited: bool,
    /// Boost \[bar\].
    pub boost_bar: f64,
    /// Turbocharger speed \[rpm\].
    pub tc_speed_rpm: f64,
    /// Mean peak pressure over the cylinders \[bar\].
    pub pmax_bar: f64,
    /// Brake specific fuel consumption \[g/kWh\].
    pub bsfc_g_kwh: f64,
    /// Brake power \[kW\].
    pub power_kw: f64,
    /// Trapped AFR.
    pub afr: f64,
}

/// The state at which a transient starts (the end of the steady search): reused so that
/// runs compared in a study start from the very same point.
#[derive(Clone, Debug)]
pub struct StartState {
    /// Solver time \[s\].
    pub t: f64,
    /// State.
    pub y: Vec<f64>,
    /// Modes (valves, injection, governor setting, brake reference) at that time.
    pub modes: Modes,
    /// The steady-state report.
    pub steady: Option<SteadyReport>,
}

/// One handled event.
#[derive(Clone, Debug)]
pub struct EventRecord {
    /// Cylinder (0-based).
    pub cylinder: usize,
    /// Kind.
    pub kind: EventKind,
    /// Angle a crank-angle event was scheduled for \[rad, unwrapped\]; None for ignition,
    /// which the delay integral decides.
    pub scheduled: Option<f64>,
    /// Angle at which the solver located it \[rad\].
    pub located: f64,
    /// Whether it happened in the transient (else in the steady search).
    pub transient: bool,
}

/// Everything a run produced, including a failure if one happened.
#[derive(Debug)]
pub struct RunResult {
    /// Transient cycles (numbered from 0).
    pub cycles: Vec<CycleRecord>,
    /// Steady-search cycles.
    pub steady_cycles: Vec<CycleRecord>,
    /// Steady report.
    pub steady: Option<SteadyReport>,
    /// 1 °CA samples of the transient (if enabled).
    pub traces: Vec<TraceRow>,
    /// Solver statistics of the whole run.
    pub stats: SolverStats,
    /// Relative mass-conservation error over the transient.
    pub mass_rel_error: f64,
    /// Largest per-cycle energy residual relative to the cycle's fuel energy.
    pub energy_rel_error: f64,
    /// Events fired in the transient.
    pub transient_events: usize,
    /// Accepted transient steps at which a turbocharger map was extrapolated.
    pub map_extrapolation_steps: u64,
    /// The same, by kind of extrapolation (a step may count under several kinds).
    pub map_extrapolation_by_kind: std::collections::BTreeMap<&'static str, u64>,
    /// Every event handled, steady search and transient.
    pub event_log: Vec<EventRecord>,
    /// The failure, if the run did not finish.
    pub error: Option<SimError>,
    /// The transient's start state (to start other runs from the same point).
    pub start: Option<StartState>,
    /// Wall time of the transient alone, from the end of the steady search (or the given
    /// start state) to the end of the run \[s\]; `stats.wall_time_s` includes the search.
    pub transient_wall_time_s: Option<f64>,
    /// Accepted steps (steady search and transient) ending within `FIRING_WINDOW_DEG` (−5 … +15 °CA) of a
    /// firing TDC.
    pub steps_near_firing: u64,
    /// Accepted steps ending elsewhere.
    pub steps_elsewhere: u64,
}

#[derive(PartialEq)]
enum Phase {
    Steady,
    Transient,
}

struct Runner<'s> {
    sim: &'s Simulation,
    modes: &'s RefCell<Modes>,
    phase: Phase,
    rec: Recorder,
    steady_cycles: Vec<CycleRecord>,
    last_y: Vec<f64>,
    /// Whether each state is a gas mass, which must stay positive (checked every step;
    /// worked out once from the layout's names and units, not per step).
    positive_mass: Vec<bool>,
    last_t: f64,
    t_end: f64,
    do_transient: bool,
    /// Steady search: rack history (rack, torque error) of past cycles.
    history: Vec<(f64, f64)>,
    last_metrics: Option<[f64; 3]>,
    steady_report: Option<SteadyReport>,
    transient_start: Option<(f64, Vec<f64>)>,
    transient_events: usize,
    event_log: Vec<EventRecord>,
    done: bool,
    rack_limited: bool,
    net_torque: f64,
    extrap_steps: u64,
    extrap_kinds: std::collections::BTreeMap<&'static str, u64>,
    progress: Option<indicatif::ProgressBar>,
    start_state: Option<StartState>,
    steady_seen: usize,
    located_events: usize,
    /// When the transient started (wall clock).
    transient_clock: Option<std::time::Instant>,
    /// Accepted steps ending within [`FIRING_WINDOW_DEG`] of some cylinder's firing TDC, and
    /// the others (steady search and transient together).
    steps_by_firing: [u64; 2],
}

impl Runner<'_> {
    fn omega0(&self) -> f64 {
        self.sim.omega0
    }

    /// Steady search, at a cycle boundary: compare the cycle's net torque with the load and
    /// choose the next rack (secant on the torque error, damped).
    fn steady_boundary(&mut self, y: &mut [f64]) -> Result<(), SimError> {
        let e = &self.sim.engine;
        let l = &e.layout;
        // Act once per closed cycle (a stop without a newly closed cycle changes nothing).
        if self.rec.cycles.len() <= self.steady_seen {
            return Ok(());
        }
        self.steady_seen = self.rec.cycles.len();
        let Some(c) = self.rec.cycles.last().cloned() else { return Ok(()) };
        self.steady_cycles.push(c.clone());
        let t_full = e.full_load_torque(self.omega0());
        let t_load = self.sim.load0 * t_full;
        let t_net = c.imep_bar * 1e5 * e.swept_volume_total() / (4.0 * PI) - c.friction_torque_nm;
        let err = (t_load - t_net) / t_full;
        let rack = y[l.gov + gov::RACK];
        self.history.push((rack, err));
        let metrics = [c.boost_bar, c.tc_speed_rpm, c.pmax_bar.iter().sum::<f64>() / e.n_cyl as f64];
        // At a rack stop the load cannot be met (or undercut): the point is then steady when
        // everything else is, and the report says the torque was limited.
        let g = &e.governor;
        let at_stop = (rack >= g.rack_max - 1e-9 && err > 0.0) || (rack <= g.rack_min + 1e-9 && err < 0.0);
        self.rack_limited = at_stop;
        self.net_torque = t_net;
        let mut change = if at_stop { 0.0 } else { err.abs() };
        if let Some(m0) = self.last_metrics {
            for (a, b) in m0.iter().zip(metrics.iter()) {
                change = change.max(((b - a) / a.abs().max(1e-9)).abs());
            }
        } else {
            change = f64::INFINITY;
        }
        self.last_metrics = Some(metrics);
        let n = self.steady_cycles.len();
        let tol = self.sim.steady.tolerance;
        if change < tol && n >= 4 {
            self.finish_steady(true, n, change, y);
            return Ok(());
        }
        if n >= self.sim.steady.max_cycles {
            self.finish_steady(false, n, change, y);
            return Err(SimError::NotSteady { cycles: n, change, tolerance: tol });
        }
        // Torque per unit rack: secant over the last two cycles when usable, else ~1.2 T_full.
        let mut slope = 1.2;
        if self.history.len() >= 2 {
            let (r1, e1) = self.history[self.history.len() - 2];
            let (r2, e2) = self.history[self.history.len() - 1];
            if (r2 - r1).abs() > 1e-4 {
                let s = -(e2 - e1) / (r2 - r1);
                if s > 0.3 && s < 5.0 {
                    slope = s;
                }
            }
        }
        let new_rack = (rack + 0.8 * err / slope).clamp(g.rack_min, g.rack_max);
        y[l.gov + gov::RACK] = new_rack;
        Ok(())
    }

    fn finish_steady(&mut self, converged: bool, n: usize, change: f64, y: &mut [f64]) {
        let e = &self.sim.engine;
        let l = &e.layout;
        let c = self.steady_cycles.last().cloned();
        let rack = y[l.gov + gov::RACK];
        let omega = self.omega0();
        let report = c.map(|c| {
            let fuel: f64 = c.fuel_mg.iter().sum::<f64>() * 1e-6;
            let t_load = self.sim.load0 * e.full_load_torque(omega);
            let power = if self.rack_limited { self.net_torque.min(t_load) * omega } else { t_load * omega };
            let cycle_time = 4.0 * PI / omega;
            SteadyReport {
                converged,
                cycles: n,
                last_change: change,
                tolerance: self.sim.steady.tolerance,
                rack_pct: 100.0 * rack,
                speed_rpm: rad_s_to_rpm(omega),
                torque_nm: t_load,
                net_torque_nm: self.net_torque,
                rack_limited: self.rack_limited,
                boost_bar: c.boost_bar,
                tc_speed_rpm: c.tc_speed_rpm,
                pmax_bar: c.pmax_bar.iter().sum::<f64>() / e.n_cyl as f64,
                bsfc_g_kwh: if power > 0.0 { fuel / cycle_time * 1e3 * 3.6e6 / power } else { f64::INFINITY },
                power_kw: power * 1e-3,
                afr: c.afr,
            }
        });
        self.steady_report = report;
        if !converged || !self.do_transient {
            self.done = true;
            return;
        }
        // Start the transient here: speed free, governor on with its setting chosen so its
        // steady rack equals the steady-state rack at this speed, brake at the steady load.
        let mut m = self.modes.borrow_mut();
        m.hold_speed = false;
        m.hold_rack = false;
        m.wall_capacity_divisor = 1.0;
        m.tc_inertia_divisor = 1.0;
        m.transient = true;
        m.t_transient_start = self.last_t;
        m.speed_setting0_rpm = rad_s_to_rpm(omega) + rack / e.governor.gain;
        m.fault_nan = self.sim.fault_nan.map(|(tf, i)| (self.last_t + tf, i));
        y[l.gov + gov::RATE] = 0.0;
        y[l.brake] = self.sim.load0;
        self.t_end = self.last_t + self.sim.duration;
        self.phase = Phase::Transient;
        self.transient_clock = Some(std::time::Instant::now());
        self.transient_start = Some((self.last_t, y.to_vec()));
        self.start_state =
            Some(StartState { t: self.last_t, y: y.to_vec(), modes: m.clone(), steady: self.steady_report.clone() });
        drop(m);
        self.rec.restart(e, self.last_t, y);
    }
}

impl Runner<'_> {
    /// Record a handled event (and count it if the transient is running).
    fn log_event(&mut self, cylinder: usize, kind: EventKind, scheduled: Option<f64>, located: f64) {
        let transient = self.phase == Phase::Transient;
        if transient {
            self.transient_events += 1;
        }
        self.event_log.push(EventRecord { cylinder, kind, scheduled, located, transient });
    }

    /// Valve events inside the accepted step (t0, t1], located on the interpolant (no
    /// restart): Newton on θ(t) = θ_event, then the modes and the record are updated.
    fn locate_valve_events(&mut self, t0: f64, t1: f64, interp: &mut dyn FnMut(f64) -> Vec<f64>, th0: f64, y1: &[f64]) {
        let e = &self.sim.engine;
        let (ci, wi) = (e.layout.crank + crank::THETA, e.layout.crank + crank::OMEGA);
        let th1 = y1[ci];
        loop {
            let Some((k, kind, th_e)) = self.modes.borrow().next_valve_event() else { break };
            if th_e > th1 {
                break;
            }
            let mut t = if th1 > th0 { (t0 + (th_e - th0) / (th1 - th0) * (t1 - t0)).clamp(t0, t1) } else { t1 };
            let mut y = interp(t);
            for _ in 0..6 {
                let dt = (th_e - y[ci]) / y[wi].max(1e-3);
                t = (t + dt).clamp(t0, t1);
                y = interp(t);
                if dt.abs() < 1e-14 {
                    break;
                }
            }
            let located = y[ci];
            let scheduled = self.modes.borrow_mut().fire(e, k, kind, th_e, &mut y);
            if kind == EventKind::Ivc {
                self.rec.on_ivc(e, k, &y);
            }
            self.located_events += 1;
            self.log_event(k, kind, scheduled, located);
        }
    }
}

impl Driver for Runner<'_> {
    fn observe(&mut self, t0: f64, t1: f64, interp: &mut dyn FnMut(f64) -> Vec<f64>) -> Result<(), SimError> {
        let y1 = interp(t1);
        // The crank angle at the step's start: the state last handed to the driver (the
        // previous step's end, or the state after an event or a stop) whenever the step
        // starts there, which the drive loops guarantee; interpolated otherwise.
        let ci = self.sim.engine.layout.crank + crank::THETA;
        let th0 = if self.last_t == t0 { self.last_y[ci] } else { interp(t0)[ci] };
        if !self.modes.borrow().valve_events_restart() {
            self.locate_valve_events(t0, t1, interp, th0, &y1);
        }
        let n_before = self.rec.cycles.len();
        self.steps_by_firing[usize::from(!near_firing(y1[ci], &self.sim.engine.phase))] += 1;
        self.rec.observe(&self.sim.engine, &self.sim.env, t0, t1, interp, th0, &y1);
        // Guard the physical domain after each accepted step, naming the state.
        let e = &self.sim.engine;
        for (i, (v, &mass)) in y1.iter().zip(&self.positive_mass).enumerate() {
            let bad = !v.is_finite() || (mass && *v <= 0.0);
            if bad {
                return Err(self.failure(
                    t1,
                    &y1,
                    &vec![0.0; y1.len()],
                    format!("{} left its physical range", e.layout.names[i]),
                    Some(i),
                ));
            }
        }
        if self.rec.cycles.len() > n_before
            && let (Some(pb), Some(c)) = (&self.progress, self.rec.cycles.last())
        {
            if self.phase == Phase::Transient {
                pb.set_position(c.cycle as u64 + 1);
                pb.set_message(format!("t = {:.2} s, {:.1} rpm", c.t_s, c.speed_rpm));
            } else {
                pb.set_message(format!(
                    "steady search: cycle {}, {:.1} rpm",
                    self.steady_cycles.len() + 1,
                    c.speed_rpm
                ));
            }
        }
        // Map extrapolation, counted once per accepted step of the transient.
        if self.phase == Phase::Transient {
            let c = e.map_extrapolation_at(&self.sim.env, &self.modes.borrow(), &y1);
            if c.total() > 0 {
                self.extrap_steps += 1;
                for (k, n) in c.snapshot() {
                    if n > 0 {
                        *self.extrap_kinds.entry(k).or_default() += 1;
                    }
                }
            }
        }
        self.last_y = y1;
        self.last_t = t1;
        Ok(())
    }

    fn on_event(&mut self, t: f64, y: &mut [f64]) -> Result<(), SimError> {
        let e = &self.sim.engine;
        let th = y[e.layout.crank + crank::THETA];
        let mut modes = self.modes.borrow_mut();
        let due = modes.due(th, 1e-9);
        // The root finder lands on I = 1 to round-off; 1e-6 also admits a second cylinder
        // igniting at the same instant.
        for k in modes.ignitions_due(e, y, 1e-6) {
            modes.fire(e, k, EventKind::Ign, th, y);
            self.log_event(k, EventKind::Ign, None, th);
        }
        for (k, kind) in due {
            let scheduled = modes.fire(e, k, kind, th, y);
            if kind == EventKind::Soi {
                let f = modes.cyl[k].fuel_cycle;
                self.rec.on_soi(k, f);
                y[e.layout.cyl[k] + cyl::BURN_ANGLE] = 0.0;
            }
            if kind == EventKind::Ivc {
                self.rec.on_ivc(e, k, y);
            }
            self.log_event(k, kind, scheduled, th);
        }
        drop(modes);
        self.last_y = y.to_vec();
        self.last_t = t;
        Ok(())
    }

    fn on_stop(&mut self, t: f64, y: &mut [f64]) -> Result<(), SimError> {
        self.last_y = y.to_vec();
        self.last_t = t;
        if self.phase == Phase::Steady {
            self.steady_boundary(y)?;
        }
        Ok(())
    }

    fn next_stop(&self, t: f64) -> Option<f64> {
        match self.phase {
            // ω is held constant in the search, so the boundary time is exact.
            Phase::Steady => {
                let th = self.last_y[self.sim.engine.layout.crank + crank::THETA];
                let tb = self.last_t + (self.rec.next_boundary - th) / self.omega0();
                (tb > t + 1e-12).then_some(tb)
            }
            Phase::Transient => (self.t_end > t).then_some(self.t_end),
        }
    }

    fn finished(&self, t: f64) -> bool {
        self.done || (self.phase == Phase::Transient && t >= self.t_end - 1e-12)
    }

    fn failure(&self, t: f64, y: &[f64], dy: &[f64], cause: String, non_finite: Option<usize>) -> SimError {
        let e = &self.sim.engine;
        let l = &e.layout;
        let th = y.get(l.crank).copied().unwrap_or(f64::NAN);
        // Re-evaluate the rates at the failing state: the solver's stored derivative may be
        // from before the failure.
        let mut fresh = vec![0.0; y.len()];
        if y.len() == l.n {
            e.rhs(&self.sim.env, &self.modes.borrow(), t, y, &mut fresh);
        }
        let dy = if fresh.iter().any(|v| !v.is_finite()) { &fresh[..] } else { dy };
        // The state most likely at fault: a non-finite value, else the largest scaled rate.
        let mut worst = (0usize, f64::NEG_INFINITY);
        if let Some(i) = non_finite.filter(|i| *i < y.len()) {
            worst = (i, f64::INFINITY);
        }
        #[allow(clippy::needless_range_loop)] // i indexes y, dy and the layout together
        for i in 0..y.len() {
            let bad = !y[i].is_finite() || !dy.get(i).copied().unwrap_or(0.0).is_finite();
            let score = if bad {
                f64::INFINITY
            } else {
                dy.get(i).copied().unwrap_or(0.0).abs()
                    / (l.nominal[i] * self.sim.solver.atol + y[i].abs() * self.sim.solver.rtol)
            };
            if score > worst.1 && worst.1 < f64::INFINITY {
                worst = (i, score);
            }
        }
        let t0 = self.transient_start.as_ref().map(|s| s.0).unwrap_or(0.0);
        let th_rel = th + PI - self.rec.theta_origin + PI;
        let cycle = (th_rel / (4.0 * PI)).floor().max(0.0) as usize;
        SimError::Solver {
            t_s: t - t0,
            crank_deg: to_deg(th),
            cycle,
            cycle_deg: to_deg(th_rel - cycle as f64 * 4.0 * PI),
            component: l.names.get(worst.0).cloned().unwrap_or_default(),
            value: y.get(worst.0).copied().unwrap_or(f64::NAN),
            cause,
        }
    }
}

/// A progress bar for runs on a terminal (cycles done, simulated time, current speed);
/// none when the output is not a terminal.
fn progress_bar(sim: &Simulation) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !sim.progress || !std::io::stderr().is_terminal() {
        return None;
    }
    let cycles = (sim.duration * sim.omega0 / (4.0 * PI)).ceil() as u64;
    let pb = indicatif::ProgressBar::new(cycles.max(1));
    let style = indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} cycles  {msg}  [{elapsed}]")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    pb.set_style(style);
    Some(pb)
}

/// Run a simulation: steady search, then (if `transient`) the scenario's transient.
pub fn run(sim: &Simulation, transient: bool) -> RunResult {
    let e = &sim.engine;
    let y0 = sim.initial_guess();
    let t0 = 0.0;
    let mut m0 = Modes::new(e, y0[e.layout.crank]);
    m0.wall_capacity_divisor = sim.steady.wall_capacity_divisor;
    m0.tc_inertia_divisor = sim.steady.tc_inertia_divisor;
    m0.brake_ref_omega = sim.omega0;
    m0.brake_ref_torque = e.full_load_torque(sim.omega0);
    let modes = RefCell::new(m0);
    let rec = Recorder::new(e, t0, &y0, sim.traces);
    let mut runner = Runner {
        sim,
        modes: &modes,
        phase: Phase::Steady,
        rec,
        steady_cycles: Vec::new(),
        last_y: y0.clone(),
        positive_mass: (0..sim.engine.layout.n)
            .map(|i| sim.engine.layout.units[i] == "kg" && sim.engine.layout.names[i].ends_with(".m"))
            .collect(),
        last_t: t0,
        t_end: f64::INFINITY,
        do_transient: transient,
        history: Vec::new(),
        last_metrics: None,
        steady_report: None,
        transient_start: None,
        transient_events: 0,
        event_log: Vec::new(),
        done: false,
        rack_limited: false,
        net_torque: 0.0,
        extrap_steps: 0,
        extrap_kinds: Default::default(),
        progress: progress_bar(sim),
        start_state: None,
        steady_seen: 0,
        located_events: 0,
        transient_clock: None,
        steps_by_firing: [0, 0],
    };
    // Start from a given state (a study's common start): straight into the transient.
    let (t0, y0) = match &sim.start {
        Some(st) if transient => {
            let mut m = st.modes.clone();
            m.fault_nan = sim.fault_nan.map(|(tf, i)| (st.t + tf, i));
            *modes.borrow_mut() = m;
            runner.phase = Phase::Transient;
            runner.transient_clock = Some(std::time::Instant::now());
            runner.t_end = st.t + sim.duration;
            runner.transient_start = Some((st.t, st.y.clone()));
            runner.steady_report = st.steady.clone();
            runner.start_state = Some(st.clone());
            runner.rec = Recorder::new(e, st.t, &st.y, sim.traces);
            runner.last_y = st.y.clone();
            runner.last_t = st.t;
            (st.t, st.y.clone())
        }
        _ => (t0, y0),
    };
    modes.borrow_mut().stops = sim.solver.valve_events.stops(e, sim.solver.method);
    let (mut stats, res) = integrate(e, &sim.env, &modes, t0, &y0, &sim.solver, &mut runner);
    let transient_wall_time_s = runner.transient_clock.map(|c| c.elapsed().as_secs_f64());
    stats.events += runner.located_events;
    if let Some(pb) = &runner.progress {
        pb.finish_and_clear();
    }
    // Conservation over the transient, from its first state to the last accepted one.
    let (mass_rel_error, transient_cycles) = match &runner.transient_start {
        Some((_, ys)) => {
            let (m_s, _) = invariants(e, ys);
            let (m_e, _) = invariants(e, &runner.last_y);
            let a = e.layout.acc;
            let throughput = (runner.last_y[a] - ys[a]).abs().max(1e-12);
            let n_steady = runner.steady_cycles.len();
            let all = std::mem::take(&mut runner.rec.cycles);
            let tr: Vec<CycleRecord> = all.into_iter().skip(n_steady).collect();
            ((m_e - m_s) / throughput, tr)
        }
        None => (0.0, Vec::new()),
    };
    let energy_rel_error = transient_cycles.iter().map(|c| c.energy_rel_error.abs()).fold(0.0, f64::max);
    RunResult {
        cycles: transient_cycles,
        steady_cycles: runner.steady_cycles,
        steady: runner.steady_report,
        traces: runner.rec.traces.take().unwrap_or_default(),
        stats,
        mass_rel_error,
        energy_rel_error,
        transient_events: runner.transient_events,
        map_extrapolation_steps: runner.extrap_steps,
        map_extrapolation_by_kind: runner.extrap_kinds.clone(),
        event_log: runner.event_log,
        error: res.err(),
        start: runner.start_state,
        transient_wall_time_s,
        steps_near_firing: runner.steps_by_firing[0],
        steps_elsewhere: runner.steps_by_firing[1],
    }
}

/// Crank-angle window around each firing TDC \[°, relative to it\] in which an accepted step
/// counts as spent on that firing: from before the earliest SOI (4.25 °CA BTDC in the MWM,
/// with the exhaust opening of the next cylinder in the firing order 0.1–0.25 °CA after it)
/// to past the premixed burn. Used to split the cost of a cycle into the firings' share and
/// the rest (the scaling study).
pub const FIRING_WINDOW_DEG: (f64, f64) = (-5.0, 15.0);

/// Whether crank angle `theta` \[rad\] lies within [`FIRING_WINDOW_DEG`] of a firing TDC at
/// one of `phases` \[rad\] (cycle 4π).
pub fn near_firing(theta: f64, phases: &[f64]) -> bool {
    let cycle = 4.0 * std::f64::consts::PI;
    let (lo, hi) = (FIRING_WINDOW_DEG.0.to_radians(), FIRING_WINDOW_DEG.1.to_radians());
    phases.iter().any(|ph| {
        // Angle after this TDC, in [−2π, 2π).
        let d = (theta - ph + 0.5 * cycle).rem_euclid(cycle) - 0.5 * cycle;
        d >= lo && d <= hi
    })
}

#[cfg(test)]
mod tests {
    use super::near_firing;

    #[test]
    fn a_step_is_near_a_firing_from_5_deg_before_to_15_deg_after_its_tdc_in_any_cycle() {
        let phases: Vec<f64> = [0.0_f64, 240.0, 480.0].iter().map(|d| d.to_radians()).collect();
        let at = |deg: f64| near_firing(deg.to_radians(), &phases);
        for deg in [-5.0, 0.0, 14.9, 235.0, 254.9, 475.1, 494.0, 715.5, 720.0, 734.0, 7200.0 + 3.0, -720.0 + 10.0] {
            assert!(at(deg), "{deg}");
        }
        for deg in [-5.2, 15.2, 100.0, 234.5, 255.5, 360.0, 600.0, 714.0, 7200.0 + 20.0] {
            assert!(!at(deg), "{deg}");
        }
    }
}
