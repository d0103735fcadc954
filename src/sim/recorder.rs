//! Observation of accepted steps (never stops the solver): crank-angle-grid samples for
//! peak pressures and traces, cycle boundaries and per-cycle summaries, from the dense
//! interpolant between accepted steps.

use crate::engine::layout::{acc, crank, cyl, gov, vol};
use crate::engine::{Engine, Environment};
use crate::units::{rad_s_to_rpm, to_bar, to_deg};
use serde::Serialize;
use std::f64::consts::PI;

/// One engine cycle (720 °CA from cylinder 1's intake BDC).
#[derive(Clone, Debug, Serialize)]
pub struct CycleRecord {
    /// Cycle number from the start of the transient (steady-search cycles are negative).
    pub cycle: i64,
    /// Time at the end of the cycle, from the start of the transient \[s\].
    pub t_s: f64,
    /// Mean speed over the cycle \[rpm\].
    pub speed_rpm: f64,
    /// Rack at the end of the cycle \[%\].
    pub rack_pct: f64,
    /// Mean intake-manifold (boost) pressure \[bar abs\].
    pub boost_bar: f64,
    /// Mean turbocharger speed \[rpm\].
    pub tc_speed_rpm: f64,
    /// Mean indicated mean effective pressure over the cylinders \[bar\].
    pub imep_bar: f64,
    /// Brake mean effective pressure \[bar\].
    pub bmep_bar: f64,
    /// Mean brake torque \[N m\].
    pub brake_torque_nm: f64,
    /// Trapped air-fuel ratio of the cycle (air at IVC / fuel injected) \[-\].
    pub afr: f64,
    /// Bosch smoke number from the AFR.
    pub smoke_bsn: f64,
    /// Fuel injected per cylinder \[mg\].
    pub fuel_mg: Vec<f64>,
    /// Peak main-chamber pressure per cylinder \[bar\].
    pub pmax_bar: Vec<f64>,
    /// Peak prechamber pressure per cylinder \[bar\] (IDI).
    pub pmax_pre_bar: Vec<f64>,
    /// Energy residual of the cycle relative to the fuel energy burned in it \[-\].
    pub energy_rel_error: f64,
    /// Mean friction torque \[N m\].
    pub friction_torque_nm: f64,
    /// Mean compressor corrected mass flow ṁ √(T01/T_ref)/(p01/p_ref) \[kg/s\]: the map's
    /// abscissa, so the cycle can be placed on the compressor map. ṁ is the mass the
    /// compressor delivered in the cycle over the cycle's duration (from `acc.mass_in`).
    pub compressor_flow_kg_s: f64,
    /// Mean compressor total pressure ratio p_hot-side/p01 \[-\] (the plenum ratio, not the
    /// ratio at which the transient-compressor mechanism reads the map).
    pub compressor_pr: f64,
}

/// One 1 °CA trace sample.
#[derive(Clone, Debug)]
pub struct TraceRow {
    /// Time from the start of the transient \[s\].
    pub t_s: f64,
    /// Crank angle \[°\], unwrapped, 0 at cylinder 1 firing TDC of the first cycle.
    pub crank_deg: f64,
    /// Speed \[rpm\].
    pub speed_rpm: f64,
    /// Rack \[%\].
    pub rack_pct: f64,
    /// Boost \[bar\].
    pub boost_bar: f64,
    /// Turbocharger speed \[rpm\].
    pub tc_speed_rpm: f64,
    /// Intake-manifold (boost) temperature \[K\].
    pub t_boost_k: f64,
    /// Exhaust-manifold temperature, mean of the branches \[K\].
    pub t_exh_k: f64,
    /// Main-chamber pressure per cylinder \[bar\].
    pub p_cyl_bar: Vec<f64>,
    /// Prechamber pressure per cylinder \[bar\].
    pub p_pre_bar: Vec<f64>,
}

/// Linear invariants: total mass and total energy of the gas-side system \[kg, J\].
pub fn invariants(e: &Engine, y: &[f64]) -> (f64, f64) {
    let l = &e.layout;
    let mut m = 0.0;
    let mut u = 0.0;
    let vols = [l.cac, l.im, l.ex[0], l.ex[1]];
    for o in vols {
        m += y[o + vol::M];
        u += y[o + vol::U];
    }
    let mut burned = 0.0;
    let mut work_heat = 0.0;
    for &o in &l.cyl {
        m += y[o + cyl::MC + vol::M];
        u += y[o + cyl::MC + vol::U];
        if e.idi {
            m += y[o + cyl::PC + vol::M];
            u += y[o + cyl::PC + vol::U];
        }
        burned += y[o + cyl::F_BURN];
        work_heat += y[o + cyl::W] + y[o + cyl::QW];
    }
    let a = l.acc;
    let mass = m + y[a + acc::M_OUT] - y[a + acc::M_IN] - burned;
    let energy = u + work_heat + y[a + acc::Q_AC] + y[a + acc::Q_EXW] + y[a + acc::H_OUT]
        - y[a + acc::H_IN]
        - burned * (e.lhv + e.fuel_enthalpy);
    (mass, energy)
}

/// Factor from compressor mass flow to corrected flow, √(T01/T_ref)/(p01/p_ref) \[-\], at the
/// filter outlet state (the map's inlet).
fn flow_correction(e: &Engine, env: &Environment) -> f64 {
    let p1 = e.compressor_inlet_pressure(env);
    let comp = &e.compressor;
    (env.t_amb / comp.t_ref()).sqrt() / (p1 / comp.p_ref())
}

/// Accumulates samples of the cycle under way.
#[derive(Clone, Debug)]
pub struct Recorder {
    /// Crank angle of the next cycle boundary \[rad\].
    pub next_boundary: f64,
    /// State at the last boundary.
    pub boundary_y: Vec<f64>,
    /// Time at the last boundary \[s\].
    pub boundary_t: f64,
    /// Next 1 °CA grid angle \[°\].
    next_grid_deg: f64,
    pmax: Vec<f64>,
    pmax_pre: Vec<f64>,
    boost_sum: f64,
    tc_sum: f64,
    comp_pr_sum: f64,
    samples: usize,
    /// Fuel injected per cylinder this cycle \[kg\] (filled at SOI events).
    pub fuel: Vec<f64>,
    /// Air trapped at IVC this cycle \[kg\] (filled at IVC events).
    pub air: f64,
    /// Fuel of the IVC-matched injections \[kg\].
    pub fuel_total: f64,
    /// Completed cycles.
    pub cycles: Vec<CycleRecord>,
    /// Trace rows (if enabled).
    pub traces: Option<Vec<TraceRow>>,
    /// Cycle number given to the next completed cycle.
    pub next_cycle_number: i64,
    /// Time origin of the outputs \[s\].
    pub t_origin: f64,
    /// Crank-angle origin of the traces \[rad\].
    pub theta_origin: f64,
}

/// The first whole degree of the output grid strictly after a cycle's start `th` \[rad\]
/// (returned in degrees). A grid angle within 1e-9 rad of the start is the boundary sample
/// that closed the previous cycle (`observe` takes a grid angle up to 1e-9 rad past a step's
/// end into that step), so it is not sampled again. Why not `ceil`: a start a few ulps below
/// a whole degree then gave the first cycle a 721st sample, and its mean boost moved by
/// 5e-6 relative between builds that differ by round-off.
fn first_grid_deg(th: f64) -> f64 {
    to_deg(th + 1e-9).floor() + 1.0
}

impl Recorder {
    /// Start at a cycle boundary with state `y` at time `t`.
    pub fn new(e: &Engine, t: f64, y: &[f64], traces: bool) -> Self {
        let th = y[e.layout.crank + crank::THETA];
        Self {
            next_boundary: th + 4.0 * PI,
            boundary_y: y.to_vec(),
            boundary_t: t,
            next_grid_deg: first_grid_deg(th),
            pmax: vec![0.0; e.n_cyl],
            pmax_pre: vec![0.0; e.n_cyl],
            boost_sum: 0.0,
            tc_sum: 0.0,
            comp_pr_sum: 0.0,
            samples: 0,
            fuel: vec![0.0; e.n_cyl],
            air: 0.0,
            fuel_total: 0.0,
            cycles: Vec::new(),
            traces: traces.then(Vec::new),
            next_cycle_number: 0,
            t_origin: t,
            theta_origin: th + PI,
        }
    }

    /// Restart the cycle bookkeeping at a boundary (used when the transient starts).
    pub fn restart(&mut self, e: &Engine, t: f64, y: &[f64]) {
        let traces = self.traces.is_some();
        let cycles = std::mem::take(&mut self.cycles);
        *self = Self::new(e, t, y, traces);
        self.cycles = cycles;
    }

    /// Observe the step (t0, t1]: sample every whole degree and close cycles at boundaries.
    /// `env` gives the compressor inlet state of the cycle's map point; `th0` and `y1` are
    /// the crank angle at t0 \[rad\] and the state at t1.
    #[allow(clippy::too_many_arguments)] // the step's two ends, its interpolant, the engine
    pub fn observe(
        &mut self,
        e: &Engine,
        env: &Environment,
        t0: f64,
        t1: f64,
        interp: &mut dyn FnMut(f64) -> Vec<f64>,
        th0: f64,
        y1: &[f64],
    ) {
        let l = &e.layout;
        let th1 = y1[l.crank + crank::THETA];
        // A grid angle within 1e-9 rad past the step end belongs to this step: the cycle
        // boundary must close at the stop placed exactly on it despite round-off.
        while self.next_grid_deg.to_radians() <= th1 + 1e-9 {
            let target = self.next_grid_deg.to_radians();
            // Time at the grid angle: θ is monotone in t; Newton on the interpolant.
            let mut t = if th1 > th0 { (t0 + (target - th0) / (th1 - th0) * (t1 - t0)).clamp(t0, t1) } else { t1 };
            let mut y = interp(t);
            for _ in 0..3 {
                let w = y[l.crank + crank::OMEGA].max(1e-3);
                let dt = (target - y[l.crank + crank::THETA]) / w;
                // Converged: no further interpolation for a correction below 1e-13 s.
                if dt.abs() < 1e-13 {
                    break;
                }
                t = (t + dt).clamp(t0, t1);
                y = interp(t);
            }
            self.sample(e, env, t, &y);
            if target >= self.next_boundary - 1e-9 {
                self.close_cycle(e, env, t, &y);
            }
            self.next_grid_deg += 1.0;
        }
    }

    fn sample(&mut self, e: &Engine, env: &Environment, t: f64, y: &[f64]) {
        let l = &e.layout;
        let th = y[l.crank + crank::THETA];
        // The pressures are kept only when traces are written (no allocation otherwise).
        let traces = self.traces.is_some();
        let (mut pc, mut pp) = (Vec::new(), Vec::new());
        for k in 0..e.n_cyl {
            let o = l.cyl[k];
            let g = e.gas_state(&y[o + cyl::MC..], e.main_volume(k, th));
            self.pmax[k] = self.pmax[k].max(g.p);
            if traces {
                pc.push(g.p);
            }
            if e.idi {
                let gp = e.gas_state(&y[o + cyl::PC..], e.v_pc);
                self.pmax_pre[k] = self.pmax_pre[k].max(gp.p);
                if traces {
                    pp.push(gp.p);
                }
            }
        }
        let im = e.gas_state(&y[l.im..], e.v_im);
        self.boost_sum += im.p;
        self.tc_sum += y[l.turbo];
        let cac = e.gas_state(&y[l.cac..], e.v_cac);
        self.comp_pr_sum += cac.p / e.compressor_inlet_pressure(env);
        self.samples += 1;
        if let Some(tr) = &mut self.traces {
            let t_exh = 0.5 * (e.gas_state(&y[l.ex[0]..], e.v_exb).t + e.gas_state(&y[l.ex[1]..], e.v_exb).t);
            tr.push(TraceRow {
                t_s: t - self.t_origin,
                crank_deg: to_deg(th - self.theta_origin),
                speed_rpm: rad_s_to_rpm(y[l.crank + crank::OMEGA]),
                rack_pct: 100.0 * y[l.gov + gov::RACK],
                boost_bar: to_bar(im.p),
                tc_speed_rpm: rad_s_to_rpm(y[l.turbo]),
                t_boost_k: im.t,
                t_exh_k: t_exh,
                p_cyl_bar: pc.iter().map(|p| to_bar(*p)).collect(),
                p_pre_bar: pp.iter().map(|p| to_bar(*p)).collect(),
            });
        }
    }

    fn close_cycle(&mut self, e: &Engine, env: &Environment, t: f64, y: &[f64]) {
        let l = &e.layout;
        let y0 = &self.boundary_y;
        let dt = t - self.boundary_t;
        let dth = y[l.crank] - y0[l.crank];
        let vd = e.geom.swept_volume();
        let imep = l.cyl.iter().map(|&o| (y[o + cyl::W] - y0[o + cyl::W]) / vd).sum::<f64>() / e.n_cyl as f64;
        let w_brake = y[l.acc + acc::W_BRAKE] - y0[l.acc + acc::W_BRAKE];
        let w_fric = y[l.acc + acc::W_FRIC] - y0[l.acc + acc::W_FRIC];
        let burned: f64 = l.cyl.iter().map(|&o| y[o + cyl::F_BURN] - y0[o + cyl::F_BURN]).sum();
        let (_, e1) = invariants(e, y);
        let (_, e0) = invariants(e, y0);
        let fuel_energy = (burned * e.lhv).max(1e-9);
        let afr = if self.fuel_total > 0.0 { self.air / self.fuel_total } else { f64::INFINITY };
        // With no fuel in the cycle the AFR is infinite and the correlation gives 0.
        let smoke = e.smoke.bsn(afr);
        let n = self.samples.max(1) as f64;
        self.cycles.push(CycleRecord {
            cycle: self.next_cycle_number,
            t_s: t - self.t_origin,
            speed_rpm: rad_s_to_rpm(dth / dt),
            rack_pct: 100.0 * y[l.gov + gov::RACK],
            boost_bar: to_bar(self.boost_sum / n),
            tc_speed_rpm: rad_s_to_rpm(self.tc_sum / n),
            imep_bar: to_bar(imep),
            bmep_bar: to_bar(w_brake / e.swept_volume_total()),
            brake_torque_nm: w_brake / dth,
            afr,
            smoke_bsn: smoke,
            fuel_mg: self.fuel.iter().map(|f| f * 1e6).collect(),
            pmax_bar: self.pmax.iter().map(|p| to_bar(*p)).collect(),
            pmax_pre_bar: self.pmax_pre.iter().map(|p| to_bar(*p)).collect(),
            energy_rel_error: (e1 - e0) / fuel_energy,
            friction_torque_nm: w_fric / dth,
            compressor_flow_kg_s: flow_correction(e, env) * (y[l.acc + acc::M_IN] - y0[l.acc + acc::M_IN]) / dt,
            compressor_pr: self.comp_pr_sum / n,
        });
        self.next_cycle_number += 1;
        self.boundary_y = y.to_vec();
        self.boundary_t = t;
        self.next_boundary += 4.0 * PI;
        for v in self.pmax.iter_mut().chain(self.pmax_pre.iter_mut()).chain(self.fuel.iter_mut()) {
            *v = 0.0;
        }
        self.boost_sum = 0.0;
        self.tc_sum = 0.0;
        self.comp_pr_sum = 0.0;
        self.samples = 0;
        self.air = 0.0;
        self.fuel_total = 0.0;
    }

    /// Record the start of injection of cylinder `k` with `fuel` \[kg\].
    pub fn on_soi(&mut self, k: usize, fuel: f64) {
        self.fuel[k] += fuel;
        self.fuel_total += fuel;
    }

    /// Record the intake-valve closure of cylinder `k` with state `y`: unreacted air trapped
    /// = m − x·m·(1 + AFR_st) (burned gas holds fuel plus its stoichiometric air).
    pub fn on_ivc(&mut self, e: &Engine, k: usize, y: &[f64]) {
        let o = e.layout.cyl[k];
        let mut air = 0.0;
        let mut parts = vec![o + cyl::MC];
        if e.idi {
            parts.push(o + cyl::PC);
        }
        for p in parts {
            let m = y[p + vol::M];
            let mb = y[p + vol::MB];
            air += m - mb * (1.0 + e.gas.afr_stoich());
        }
        self.air += air.max(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::first_grid_deg;

    #[test]
    fn the_first_grid_angle_is_the_next_whole_degree_whatever_the_round_off_at_the_start() {
        for deg in [0.0_f64, 180.0, 540.0, 123_456.0] {
            let th = deg.to_radians();
            // The start itself and a few ulps either side: the sample at `deg` closed the
            // previous cycle, so the new cycle's first sample is deg + 1.
            for ulps in -4_i64..=4 {
                let t = f64::from_bits((th.to_bits() as i64 + ulps) as u64);
                let t = if deg == 0.0 { ulps as f64 * 1e-15 } else { t };
                assert_eq!(first_grid_deg(t), deg + 1.0, "start {deg}° {ulps:+} ulps");
            }
            // A start between grid angles samples the next one.
            assert_eq!(first_grid_deg((deg + 0.5).to_radians()), deg + 1.0);
            assert_eq!(first_grid_deg((deg + 0.999).to_radians()), deg + 1.0);
        }
    }
}
