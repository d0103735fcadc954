//! Engine events and the discrete modes they switch.
//!
//! Every cylinder has six crank-angle events per cycle: IVO, IVC, EVO, EVC (valve modes) and
//! SOI, EOI (injection). They are held as absolute, unwrapped crank angles. After each the next
//! occurrence is scheduled a full cycle (4π) later, so every crank event fires once per cycle.
//! A fuelled cylinder also ignites once per cycle, where its Livengood–Wu delay integral
//! reaches 1: a state event. The solver sees one monotone root function, the larger of
//! `θ − θ_next` and `I_k − 1` ([`Modes::event_function`]), which has exactly one zero per
//! event and cannot re-fire after a reset (diffsol-notes §3.4).

use super::build::{CombustionModel, Engine};
use super::layout::{cyl, gov, vol};
use crate::physics::combustion::WiebeShape;
use std::f64::consts::PI;

/// Kinds of crank-angle event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// Intake valve opens.
    Ivo,
    /// Intake valve closes.
    Ivc,
    /// Exhaust valve opens.
    Evo,
    /// Exhaust valve closes.
    Evc,
    /// Start of injection: the fuel of the cycle is set from the pump map here.
    Soi,
    /// End of injection.
    Eoi,
    /// Ignition: the delay integral reached 1 (a state event, not a crank angle).
    Ign,
}

impl EventKind {
    /// The crank-angle kinds, in table order.
    pub const CRANK: [EventKind; 6] = [Self::Ivo, Self::Ivc, Self::Evo, Self::Evc, Self::Soi, Self::Eoi];
    /// Short lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ivo => "ivo",
            Self::Ivc => "ivc",
            Self::Evo => "evo",
            Self::Evc => "evc",
            Self::Soi => "soi",
            Self::Eoi => "eoi",
            Self::Ign => "ign",
        }
    }
    /// Slot of a crank-angle kind in `CylModes::next`.
    fn index(self) -> usize {
        debug_assert!(self != Self::Ign, "ignition has no crank-angle schedule");
        self as usize
    }
}

/// Discrete state of one cylinder.
#[derive(Clone, Debug, PartialEq)]
pub struct CylModes {
    /// Absolute crank angle at which the intake valve opened, while it is open \[rad\].
    pub iv_open_at: Option<f64>,
    /// Absolute crank angle at which the exhaust valve opened, while it is open \[rad\].
    pub ev_open_at: Option<f64>,
    /// Injection under way.
    pub injecting: bool,
    /// Injection rate per crank angle \[kg/rad\].
    pub inj_rate_per_rad: f64,
    /// Fuel of the current cycle, set at SOI \[kg\].
    pub fuel_cycle: f64,
    /// Value of the cumulative injected-fuel state at the last SOI \[kg\].
    pub inj_at_soi: f64,
    /// Whitehouse–Way preparation-constant factor K/K_ref of this injection, fixed at its
    /// SOI from the spray (1 without the spray coupling; [`Engine::preparation_factor`]).
    pub k_prep_factor: f64,
    /// Ignition-delay integral running (set at SOI, cleared at ignition).
    pub ign_active: bool,
    /// Burning: from ignition (the delay integral reaching 1, an event) to the next SOI.
    pub burning: bool,
    /// Crank angle of this cycle's SOI \[rad\] (0 before the first; ignition, which reads it,
    /// only follows an SOI). Not NaN: the modes are compared with `==` (the Jacobian cache's
    /// key), and a NaN would make every comparison fail.
    pub soi_at: f64,
    /// Watson double-Wiebe shape of this cycle's burn, fixed at its ignition from the
    /// measured delay and the trapped φ (Watson et al. 1980: the constants are functions
    /// of the ignition delay and the equivalence ratio); None before ignition and with
    /// Whitehouse–Way combustion.
    pub wiebe: Option<WiebeShape<f64>>,
    /// Main-chamber (p \[Pa\], T \[K\], V \[m³\]) at the last IVC: Woschni's reference state.
    pub ivc_ref: Option<[f64; 3]>,
    /// Next absolute crank angle of each event kind \[rad\], indexed by `EventKind as usize`.
    pub next: [f64; 6],
}

/// Discrete modes of the whole engine plus the operating-mode switches of the drive loop.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// Per cylinder.
    pub cyl: Vec<CylModes>,
    /// Steady-state search: crank speed held constant.
    pub hold_speed: bool,
    /// Steady-state search: rack held (set between cycles by the speed controller).
    pub hold_rack: bool,
    /// Divides wall heat capacities (steady search uses > 1 so walls settle in a few cycles).
    pub wall_capacity_divisor: f64,
    /// Divides the turbocharger inertia (steady search uses > 1).
    pub tc_inertia_divisor: f64,
    /// Time at which the transient schedules start \[s\].
    pub t_transient_start: f64,
    /// Whether the transient schedules are active.
    pub transient: bool,
    /// Governor speed setting before any lever movement \[rpm\].
    pub speed_setting0_rpm: f64,
    /// Brake torque at load fraction 1 and the reference speed \[N m\].
    pub brake_ref_torque: f64,
    /// Reference speed of the brake law \[rad/s\].
    pub brake_ref_omega: f64,
    /// Which crank-angle event kinds stop and restart the solver, indexed by
    /// `EventKind as usize`: all of them, or SOI and EOI and any valve kinds chosen to
    /// restart although the valve areas follow the crank angle (the other valve events are
    /// located on the interpolant by the driver). See [`Self::valve_events_restart`].
    pub stops: [bool; 6],
    /// Sparsity probe only: every valve treated as half open.
    pub probe_valves_open: bool,
    /// Fault injection for testing the failure path: from this time on \[s\], the rate of
    /// the named state index is NaN (None in every normal run).
    pub fault_nan: Option<(f64, usize)>,
}

/// Wrap `target` forward by whole cycles until it lies after `after` \[rad\].
fn next_after(target: f64, after: f64) -> f64 {
    let four_pi = 4.0 * PI;
    let k = ((after - target) / four_pi).floor() + 1.0;
    let mut t = target + k * four_pi;
    // Guard against round-off putting the new event at (or before) the current angle.
    while t <= after + 1e-9 {
        t += four_pi;
    }
    t
}

impl Modes {
    /// Modes at crank angle `theta0` \[rad\] for an engine that is not injecting yet.
    pub fn new(engine: &Engine, theta0: f64) -> Self {
        let mut cylm = Vec::with_capacity(engine.n_cyl);
        for c in 0..engine.n_cyl {
            let ph = engine.phase[c];
            let mut next = [f64::INFINITY; 6];
            next[EventKind::Ivo.index()] = next_after(ph + engine.angles.ivo, theta0);
            next[EventKind::Ivc.index()] = next_after(ph + engine.angles.ivc, theta0);
            next[EventKind::Evo.index()] = next_after(ph + engine.angles.evo, theta0);
            next[EventKind::Evc.index()] = next_after(ph + engine.angles.evc, theta0);
            next[EventKind::Soi.index()] = next_after(ph + engine.soi_local(engine.initial_speed_hint), theta0);
            // A valve is open at theta0 if its next closing comes before its next opening.
            let iv_open_at = (next[1] < next[0]).then(|| next[0] - 4.0 * PI);
            let ev_open_at = (next[3] < next[2]).then(|| next[2] - 4.0 * PI);
            cylm.push(CylModes {
                iv_open_at,
                ev_open_at,
                injecting: false,
                inj_rate_per_rad: 0.0,
                fuel_cycle: 0.0,
                inj_at_soi: 0.0,
                k_prep_factor: 1.0,
                ign_active: false,
                burning: false,
                soi_at: 0.0,
                wiebe: None,
                ivc_ref: None,
                next,
            });
        }
        Self {
            cyl: cylm,
            hold_speed: true,
            hold_rack: true,
            wall_capacity_divisor: 1.0,
            tc_inertia_divisor: 1.0,
            t_transient_start: 0.0,
            transient: false,
            speed_setting0_rpm: 0.0,
            brake_ref_torque: 0.0,
            brake_ref_omega: 1.0,
            stops: [true; 6],
            probe_valves_open: false,
            fault_nan: None,
        }
    }

    /// Every mode on (valves open, injecting, ignition running): used once to probe the
    /// Jacobian's sparsity so that every coupling appears in the pattern.
    pub fn all_on(&mut self) {
        for c in &mut self.cyl {
            c.iv_open_at = Some(c.next[0] - 0.5);
            c.ev_open_at = Some(c.next[2] - 0.5);
            c.injecting = true;
            c.inj_rate_per_rad = 1e-6;
            c.ign_active = true;
            c.burning = true;
            // Any shape: the probe needs the burn rate's couplings, not its values.
            c.wiebe = Some(WiebeShape { beta: 0.5, k1: 2.0, k2: 5000.0, k3: 14.0, k4: 0.9 });
        }
        self.hold_speed = false;
        self.hold_rack = false;
        self.transient = true;
        self.probe_valves_open = true;
    }

    /// Every valve event restarts the solver and the valve open states are the modes set at
    /// the events (true), or the valve events are located on the interpolant, except those
    /// chosen to restart, and the valve areas follow the crank angle directly (false: the sin²
    /// lift has zero slope at opening and closing, so the right-hand side stays C¹ across
    /// them). Derived from [`Self::stops`], so the two cannot disagree.
    pub fn valve_events_restart(&self) -> bool {
        self.stops[..4].iter().all(|&s| s)
    }

    /// The next angle \[rad\] of the events that stop the solver (the kinds set in
    /// [`Self::stops`]; the other valve events are located by the driver).
    pub fn theta_next(&self) -> f64 {
        let mut t = f64::INFINITY;
        for c in &self.cyl {
            for (next, &stop) in c.next.iter().zip(&self.stops) {
                if stop {
                    t = t.min(*next);
                }
            }
        }
        t
    }

    /// The event function whose zero stops the solver: the larger of `θ − θ_next` (next
    /// crank event) and [`Self::ignition_function`]. Both increase monotonically (θ and the
    /// delay integrals only grow) and firing an event moves its term below zero, so the
    /// function has one zero per event and cannot re-fire after a reset (diffsol-notes §3.4).
    pub fn event_function(&self, engine: &Engine, y: &[f64]) -> f64 {
        (y[engine.layout.crank] - self.theta_next()).max(self.ignition_function(engine, y))
    }

    /// The ignition part of the event function: the largest `I_k − 1` over the cylinders
    /// whose Livengood–Wu delay integral `I_k` is running (ignition where it reaches 1,
    /// Livengood & Wu 1955; physics.md §5.3), or −1 while none is.
    pub fn ignition_function(&self, engine: &Engine, y: &[f64]) -> f64 {
        let mut g = -1.0_f64;
        for (c, m) in self.cyl.iter().enumerate() {
            if m.ign_active {
                g = g.max(y[engine.layout.cyl[c] + cyl::IGN] - 1.0);
            }
        }
        g
    }

    /// Cylinders whose ignition is due in state `y`: the delay integral has reached 1 within
    /// `tol`.
    pub fn ignitions_due(&self, engine: &Engine, y: &[f64], tol: f64) -> Vec<usize> {
        (0..self.cyl.len())
            .filter(|&c| self.cyl[c].ign_active && y[engine.layout.cyl[c] + cyl::IGN] >= 1.0 - tol)
            .collect()
    }

    /// The next valve event (cylinder, kind, angle \[rad\]).
    pub fn next_valve_event(&self) -> Option<(usize, EventKind, f64)> {
        let mut best: Option<(usize, EventKind, f64)> = None;
        for (c, m) in self.cyl.iter().enumerate() {
            for k in [EventKind::Ivo, EventKind::Ivc, EventKind::Evo, EventKind::Evc] {
                if self.stops[k.index()] {
                    continue;
                }
                let a = m.next[k.index()];
                if best.is_none_or(|b| a < b.2) {
                    best = Some((c, k, a));
                }
            }
        }
        best
    }

    /// Events due at `theta` (within `tol` rad), in cylinder then table order, so that
    /// simultaneous events are handled together in a defined order.
    pub fn due(&self, theta: f64, tol: f64) -> Vec<(usize, EventKind)> {
        let mut v = Vec::new();
        for (c, m) in self.cyl.iter().enumerate() {
            for k in EventKind::CRANK {
                if self.stops[k.index()] && m.next[k.index()] <= theta + tol {
                    v.push((c, k));
                }
            }
        }
        v
    }

    /// Apply one event at crank angle `theta` to the modes and, where it resets a state,
    /// to `y`. Returns the nominal angle at which a crank-angle event was scheduled (None for
    /// ignition).
    pub fn fire(&mut self, engine: &Engine, c: usize, kind: EventKind, theta: f64, y: &mut [f64]) -> Option<f64> {
        if kind == EventKind::Ign {
            // The delay integral stops (it keeps its value, 1); burning starts.
            let m = &mut self.cyl[c];
            m.ign_active = false;
            m.burning = true;
            if engine.combustion == CombustionModel::Watson {
                m.wiebe = Some(engine.watson_shape_at_ignition(c, y, theta - m.soi_at, m.fuel_cycle));
            }
            return None;
        }
        let ph = engine.phase[c];
        let scheduled = self.cyl[c].next[kind.index()];
        // Cylinder 1's last fuel, for the single-cylinder comparison mode.
        let copied_fuel = self.cyl[0].fuel_cycle;
        let m = &mut self.cyl[c];
        match kind {
            EventKind::Ivo => {
                m.iv_open_at = Some(theta);
                m.next[kind.index()] = next_after(ph + engine.angles.ivo, theta);
            }
            EventKind::Ivc => {
                m.iv_open_at = None;
                let o = engine.layout.cyl[c];
                let v = engine.main_volume(c, theta);
                let g = engine.gas_state(&y[o..], v);
                m.ivc_ref = Some([g.p, g.t, v]);
                m.next[kind.index()] = next_after(ph + engine.angles.ivc, theta);
            }
            EventKind::Evo => {
                m.ev_open_at = Some(theta);
                m.next[kind.index()] = next_after(ph + engine.angles.evo, theta);
            }
            EventKind::Evc => {
                m.ev_open_at = None;
                m.next[kind.index()] = next_after(ph + engine.angles.evc, theta);
            }
            EventKind::Soi => {
                // Fuel of this cycle from the pump characteristic at the rack position and speed
                // existing now (the cylinder's static injection timing).
                let o = engine.layout.cyl[c];
                let omega = y[engine.layout.crank + 1];
                let rack = y[engine.layout.gov + gov::RACK];
                let fuel = if engine.copy_cylinder1_fuel && c != 0 {
                    copied_fuel
                } else {
                    engine.fuel_per_stroke(rack, omega) * engine.cyl_fuel_factor[c]
                };
                let dur = engine.injection_duration(fuel);
                m.fuel_cycle = fuel;
                m.inj_rate_per_rad = if fuel > 0.0 { fuel / dur } else { 0.0 };
                m.injecting = fuel > 0.0;
                m.inj_at_soi = y[o + cyl::F_INJ];
                if engine.spray.is_some() {
                    // The spray forms in the injection chamber: the prechamber (IDI) or the
                    // main chamber (DI), at its density now.
                    let rho = if engine.idi {
                        y[o + cyl::PC + vol::M] / engine.v_pc
                    } else {
                        y[o + cyl::MC + vol::M] / engine.main_volume(c, theta)
                    };
                    m.k_prep_factor = engine.preparation_factor(fuel, rho, omega);
                }
                m.ign_active = fuel > 0.0;
                m.burning = false;
                m.soi_at = theta;
                m.wiebe = None;
                y[o + cyl::IGN] = 0.0;
                m.next[EventKind::Eoi.index()] = theta + dur;
                // Next SOI with the advance at the present speed.
                m.next[kind.index()] = next_after(ph + engine.soi_local(omega), theta + dur);
            }
            EventKind::Eoi => {
                m.injecting = false;
                m.inj_rate_per_rad = 0.0;
                m.next[kind.index()] = f64::INFINITY;
            }
            EventKind::Ign => unreachable!("handled above"),
        }
        Some(scheduled)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Jacobian cache keys its products on `Modes == Modes`: a mode value that is not
    /// equal to itself (a NaN) would make every key differ and re-evaluate the whole
    /// Jacobian for each of diffsol's colour products (it did, for a NaN "no SOI yet":
    /// +8.6 % instructions on 1 s of the default transient).
    #[test]
    fn modes_equal_their_copies_in_every_phase() {
        use crate::config::{default_model, default_scenario};
        let sim = crate::sim::Simulation::new(&default_model(), &default_scenario(), None).unwrap();
        let e = &sim.engine;
        let mut y = sim.initial_guess();
        let mut m = Modes::new(e, 0.0);
        assert_eq!(m, m.clone(), "fresh modes");
        for kind in [EventKind::Ivo, EventKind::Evo, EventKind::Soi, EventKind::Ign, EventKind::Eoi, EventKind::Ivc] {
            m.fire(e, 0, kind, 1.0, &mut y);
            assert_eq!(m, m.clone(), "after {kind:?}");
        }
        m.all_on();
        assert_eq!(m, m.clone(), "sparsity-probe modes");
    }

    /// With the spray coupling the SOI fixes the injection's preparation factor from the
    /// fuel and the prechamber's density then; without it the factor stays 1.
    #[test]
    fn soi_fixes_the_spray_preparation_factor() {
        let mut model = crate::config::default_model();
        let plain = Engine::build(&model, None).unwrap();
        model.combustion.whitehouse_way.spray_coupling = Some(crate::config::model::SprayCouplingCfg {
            smd_exponent: 2.5,
            reference_fuel_mg: 188.7,
            reference_density_kg_m3: 25.05,
            reference_speed_rpm: 1250.0,
        });
        let e = Engine::build(&model, None).unwrap();
        for (engine, coupled) in [(&plain, false), (&e, true)] {
            let mut y = vec![0.0; engine.layout.n];
            let o = engine.layout.cyl[1];
            y[engine.layout.gov + gov::RACK] = 0.5;
            y[engine.layout.crank + 1] = 125.7;
            y[o + cyl::PC + vol::M] = 16.5 * engine.v_pc;
            let mut m = Modes::new(engine, 0.0);
            let soi = m.cyl[1].next[EventKind::Soi.index()];
            m.fire(engine, 1, EventKind::Soi, soi, &mut y);
            let k = m.cyl[1].k_prep_factor;
            if coupled {
                let expect = engine.preparation_factor(m.cyl[1].fuel_cycle, 16.5, 125.7);
                assert!(m.cyl[1].fuel_cycle > 0.0 && expect > 1.0, "{expect}");
                assert_eq!(k, expect);
            } else {
                assert_eq!(k, 1.0);
            }
            assert_eq!(m, m.clone(), "modes stay comparable");
        }
    }

    #[test]
    fn ignition_is_one_zero_of_the_event_function_per_injection() {
        let e = Engine::embedded_for_tests();
        let mut y = vec![0.0; e.layout.n];
        let mut m = Modes::new(&e, 0.0);
        let th_next = m.theta_next();
        let ign = |c: usize| e.layout.cyl[c] + cyl::IGN;
        // No delay integral running: the crank term alone, and −1 for ignition.
        assert_eq!(m.ignition_function(&e, &y), -1.0);
        assert_eq!(m.event_function(&e, &y), -th_next);
        // Cylinder 3 injecting: its integral I decides once I − 1 exceeds θ − θ_next.
        m.cyl[2].ign_active = true;
        y[ign(2)] = 0.4;
        assert_eq!(m.ignition_function(&e, &y), 0.4 - 1.0);
        y[ign(2)] = 1.0 - 1e-7;
        assert!(m.event_function(&e, &y) < 0.0);
        assert!(m.ignitions_due(&e, &y, 1e-6) == vec![2]);
        assert!(m.ignitions_due(&e, &y, 1e-8).is_empty());
        // Firing it: burning on, the integral stops, its term leaves the function.
        y[ign(2)] = 1.0;
        assert_eq!(m.fire(&e, 2, EventKind::Ign, 0.1, &mut y), None);
        assert!(m.cyl[2].burning && !m.cyl[2].ign_active);
        assert_eq!(m.event_function(&e, &y), -th_next);
        assert!(m.ignitions_due(&e, &y, 1e-6).is_empty());
        // The next SOI (fuelled: rack at half, 1200 rpm) resets the integral and stops the
        // burning until the next ignition.
        y[e.layout.gov + gov::RACK] = 0.5;
        y[e.layout.crank + 1] = 125.7;
        let soi = m.cyl[2].next[EventKind::Soi.index()];
        m.fire(&e, 2, EventKind::Soi, soi, &mut y);
        assert_eq!(y[ign(2)], 0.0);
        assert!(!m.cyl[2].burning && m.cyl[2].ign_active);
    }

    #[test]
    fn next_after_wraps_forward_by_cycles() {
        assert!((next_after(1.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((next_after(1.0, 1.0) - (1.0 + 4.0 * PI)).abs() < 1e-12);
        assert!((next_after(1.0, 30.0) - (1.0 + 12.0 * PI)).abs() < 1e-9);
        assert!((next_after(-20.0, -3.0) - (-20.0 + 8.0 * PI)).abs() < 1e-9);
    }
}
