//! The right-hand side dy/dt of the whole engine, generic over [`Scalar`] so that the same
//! code gives f(y) (f64) and the exact J·v (num-dual). Pure: it reads the engine, the
//! scenario environment and the discrete modes, and writes `dy` only.

use super::Environment;
use super::build::Engine;
use super::events::Modes;
use super::layout::{acc, crank, cyl, gov, vol};
use crate::physics::orifice::{Donor, orifice_flow};
use crate::scalar::{Scalar, c};
use crate::turbo::shaft_acceleration;
use std::f64::consts::PI;

/// Thermodynamic state of one gas volume, derived from its `[m, mb, U]` states.
#[derive(Clone, Copy, Debug)]
pub struct Gas<S> {
    /// Mass \[kg\].
    pub m: S,
    /// Burned-fuel fraction x = mb/m \[-\].
    pub x: S,
    /// Temperature \[K\].
    pub t: S,
    /// Pressure \[Pa\].
    pub p: S,
    /// Gas constant \[J/kg/K\].
    pub r: S,
    /// cp \[J/kg/K\].
    pub cp: S,
    /// Ratio of specific heats.
    pub gamma: S,
    /// Sensible specific enthalpy \[J/kg\].
    pub h: S,
    /// Density \[kg/m³\].
    pub rho: S,
}

impl<S: Scalar> Gas<S> {
    /// Donor state for an orifice.
    pub fn donor(&self) -> Donor<S> {
        Donor { p: self.p, t: self.t, r: self.r, gamma: self.gamma }
    }
}

/// Contributions of one flow to a volume: mass, burned-fuel mass and enthalpy rates.
#[derive(Clone, Copy, Debug)]
pub struct Port<S> {
    /// Mass rate \[kg/s\].
    pub m: S,
    /// Burned-fuel mass rate \[kg/s\].
    pub mb: S,
    /// Enthalpy rate \[W\].
    pub h: S,
}

impl<S: Scalar> Port<S> {
    fn zero() -> Self {
        Self { m: S::zero(), mb: S::zero(), h: S::zero() }
    }
    fn add(&mut self, m: S, x: S, h: S) {
        self.m += m;
        self.mb += m * x;
        self.h += m * h;
    }
    fn add_port(&mut self, o: &Port<S>) {
        self.m += o.m;
        self.mb += o.mb;
        self.h += o.h;
    }
}

/// One cylinder's contributions to the rows that sum over all cylinders: the intake
/// manifold's and its exhaust branch's balances, the crankshaft torques and the blowby
/// accumulators. Recorded by [`Engine::rhs_split`] so that a Jacobian can tell the
/// cylinders apart in those rows (see `solver::jacobian_cache`).
#[derive(Clone, Copy, Debug)]
pub struct CylShare<S> {
    /// Flows into the intake manifold.
    pub im: Port<S>,
    /// Flows into the cylinder's exhaust branch.
    pub ex: Port<S>,
    /// Gas and reciprocating-inertia torque \[N m\].
    pub torque_gas: S,
    /// Friction torque before the transient-friction factor \[N m\].
    pub torque_fric: S,
    /// Blowby mass rate \[kg/s\].
    pub blowby_m: S,
    /// Blowby enthalpy rate \[W\].
    pub blowby_h: S,
}

impl<S: Scalar> CylShare<S> {
    /// No contributions.
    pub fn zero() -> Self {
        Self {
            im: Port::zero(),
            ex: Port::zero(),
            torque_gas: S::zero(),
            torque_fric: S::zero(),
            blowby_m: S::zero(),
            blowby_h: S::zero(),
        }
    }
}

/// The real coefficients with which the per-cylinder contributions ([`CylShare`]) enter the
/// summed rows at one state: every summed row is linear in them (see
/// [`Engine::summed_row_derivative`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct SumCoefs {
    /// 1 / equivalent crank inertia \[1/(kg m²)\]; 0 while the speed is held.
    pub inv_inertia: f64,
    /// Transient-friction factor on the friction torque \[-\] (1 without the mechanism).
    pub fric_factor: f64,
    /// Crank speed ω \[rad/s\].
    pub omega: f64,
}

/// A flow `mdot` \[kg/s\] from volume a to b, carrying the donor's x and h.
fn transfer<S: Scalar>(mdot: S, a_is_donor: bool, a: &Gas<S>, b: &Gas<S>, pa: &mut Port<S>, pb: &mut Port<S>) {
    let (x, h) = if a_is_donor { (a.x, a.h) } else { (b.x, b.h) };
    pa.add(-mdot, x, h);
    pb.add(mdot, x, h);
}

impl Engine {
    /// Gas state of a volume of size `v` \[m³\] from its block `[m, mb, U]` [kg, kg, J]:
    /// x = mb/m, T, h_s and cp from u = U/m ([`crate::thermo::GasModel::state_from_u`]),
    /// p = m R(x) T/V and γ = cp/(cp − R) (ideal gas, physics.md §1.2), ρ = m/V.
    pub fn gas_state<S: Scalar>(&self, y: &[S], v: S) -> Gas<S> {
        let m = y[vol::M];
        // Burned-gas fraction, unclamped: the driver rejects a state with m ≤ 0 after every
        // accepted step, and the property fits are evaluated for any x.
        let x = y[vol::MB] / m;
        let u = y[vol::U] / m;
        let (t, h, cp) = self.gas.state_from_u(u, x);
        let r = self.gas.r_gas(x);
        let p = m * r * t / v;
        // γ = cp/cv with cv = cp − R, as GasModel::gamma (physics.md §1.2).
        Gas { m, x, t, p, r, cp, gamma: cp / (cp - r), h, rho: m / v }
    }

    /// Main-chamber volume of cylinder `k` at crank angle `theta` \[rad\]:
    /// V_mc = V(θ − θ_k) − V_pc \[m³\], θ_k the cylinder's phase (physics.md §2.3, §4).
    pub fn main_volume<S: Scalar>(&self, k: usize, theta: S) -> S {
        self.geom.volume(theta - self.phase[k]) - self.v_pc
    }

    /// The right-hand side dy/dt at time `t` \[s\]: the filling-and-emptying balances of every
    /// volume (physics.md §2.1–2.2), orifice flows through the valves and the throat (§3),
    /// combustion (§5), wall heat (§6), friction (§7), turbocharger (§9), governor and brake
    /// (§10), and the crankshaft I_eq dω/dt = Σ T_k − T_fr − T_L with the reciprocating
    /// inertia's dω/dt part as I_eq = I + Σ m_rec (dx/dθ)² (§4). States and rates in SI.
    pub fn rhs<S: Scalar>(&self, env: &Environment, modes: &Modes, t: f64, y: &[S], dy: &mut [S]) {
        self.rhs_impl(env, modes, t, y, dy, None);
    }

    /// [`Engine::rhs`], recording in `shares` each cylinder's contributions to the summed
    /// rows; returns their coefficients.
    pub fn rhs_split<S: Scalar>(
        &self,
        env: &Environment,
        modes: &Modes,
        t: f64,
        y: &[S],
        dy: &mut [S],
        shares: &mut Vec<CylShare<S>>,
    ) -> SumCoefs {
        shares.clear();
        self.rhs_impl(env, modes, t, y, dy, Some(shares))
    }

    fn rhs_impl<S: Scalar>(
        &self,
        env: &Environment,
        modes: &Modes,
        t: f64,
        y: &[S],
        dy: &mut [S],
        mut shares: Option<&mut Vec<CylShare<S>>>,
    ) -> SumCoefs {
        let l = &self.layout;
        for d in dy.iter_mut() {
            *d = S::zero();
        }
        let theta = y[l.crank + crank::THETA];
        let omega = y[l.crank + crank::OMEGA];
        let rpm = omega * (30.0 / PI);
        let mean_piston_speed = omega * (self.geom.stroke / PI);

        // ---- plenum gas states
        let cac = self.gas_state(&y[l.cac..], c(self.v_cac));
        let im = self.gas_state(&y[l.im..], c(self.v_im));
        let ex = [self.gas_state(&y[l.ex[0]..], c(self.v_exb)), self.gas_state(&y[l.ex[1]..], c(self.v_exb))];
        let mut p_cac = Port::zero();
        let mut p_im = Port::zero();
        let mut p_ex = [Port::zero(), Port::zero()];

        // ---- compressor (map) feeding the aftercooler hot side
        let p1 = self.compressor_inlet_pressure(env);
        let t1 = env.t_amb;
        let omega_tc = y[l.turbo];
        let pr = self.compressor_pressure_ratio(&cac, p1, y, modes);
        let comp = self.compressor_flow(omega_tc, pr, p1, t1, &self.extrap_scratch);
        let air_h1 = self.gas.h_sensible(c::<S>(t1), S::zero());
        let h02 = self.gas.h_sensible(comp.t02, S::zero());
        // Back-flow (surge side) leaves with the hot-side gas.
        let (hc, xc) = if comp.mdot.re() >= 0.0 { (h02, S::zero()) } else { (cac.h, cac.x) };
        p_cac.add(comp.mdot, xc, hc);
        let p_comp = comp.mdot * (h02 - air_h1);

        // ---- aftercooler core: hot side -> intake manifold
        let (mdot_ac, cac_donor) = self.aftercooler_flow(&cac, &im);
        let eff = self.aftercooler_effectiveness(mdot_ac);
        let t_out_steady = cac.t - (cac.t - self.ac.t_water) * eff;
        // Aftercooler thermal inertia (eq. 3): the outlet temperature is a state lagging its
        // steady value; without the mechanism it is the steady value.
        let t_out = match (self.mech.aftercooler_tau, l.ac_t_out) {
            (Some(tau), Some(i)) => {
                dy[i] = (t_out_steady - y[i]) / (tau / modes.wall_capacity_divisor);
                y[i]
            }
            _ => t_out_steady,
        };
        let (h_ac_out, x_ac, q_ac) = if cac_donor {
            let h_out = self.gas.h_sensible(t_out, cac.x);
            (h_out, cac.x, mdot_ac * (cac.h - h_out))
        } else {
            (im.h, im.x, S::zero())
        };
        let h_ac_in = if cac_donor { cac.h } else { im.h };
        p_cac.add(-mdot_ac, x_ac, h_ac_in);
        p_im.add(mdot_ac, x_ac, h_ac_out);

        // ---- turbine entries, one per exhaust branch, to the common outlet
        let p4 = env.p_amb + self.tc.backpressure;
        let mut p_turb = S::zero();
        let mut mdot_turb_total = S::zero();
        let mut h_turb_total = S::zero();
        for b in 0..2 {
            let tp = self.turbine_flow(&ex[b], p4, omega_tc, &self.extrap_scratch);
            p_ex[b].add(-tp.0, ex[b].x, ex[b].h);
            p_turb += tp.1;
            mdot_turb_total += tp.0;
            h_turb_total += tp.0 * ex[b].h;
        }
        // Exhaust-branch wall heat loss (hA (T − T_wall)).
        let q_exw = [(ex[0].t - self.ex_wall_t) * self.ex_wall_g, (ex[1].t - self.ex_wall_t) * self.ex_wall_g];

        // ---- cylinders
        let mut torque_gas = S::zero();
        let mut torque_fric = S::zero();
        let mut inertia_eq = c::<S>(self.inertia);
        let (mut blowby_m, mut blowby_h) = (S::zero(), S::zero());
        for k in 0..self.n_cyl {
            let o = l.cyl[k];
            let m = &modes.cyl[k];
            let phi = theta - self.phase[k];
            let slider = self.geom.slider(phi);
            let v_mc = self.geom.volume_at_displacement(slider.x) - self.v_pc;
            let (dxdth, d2x) = (slider.dx, slider.d2x);
            let dvdt = dxdth * omega * self.geom.piston_area();
            let mc = self.gas_state(&y[o + cyl::MC..], v_mc);
            let mut p_mc = Port::zero();
            let mut share = CylShare::zero();
            // Prechamber and throat.
            let (pc, mut p_pc, throat_speed) = if self.idi {
                let pc = self.gas_state(&y[o + cyl::PC..], c(self.v_pc));
                let mut p_pc = Port::zero();
                let (mdot, mc_donor) = orifice_flow(c(self.throat_cda), &mc.donor(), &pc.donor());
                transfer(mdot, mc_donor, &mc, &pc, &mut p_mc, &mut p_pc);
                let rho_up = if mc_donor { mc.rho } else { pc.rho };
                (Some(pc), p_pc, mdot / (rho_up * self.throat_cda))
            } else {
                (None, Port::zero(), S::zero())
            };
            // Valves.
            if let Some(since) =
                self.valve_since_open(modes, m.iv_open_at, phi, self.angles.ivo, self.intake.duration, theta)
            {
                let area = self.intake.effective_area(since);
                let (mdot, im_donor) = orifice_flow(area, &im.donor(), &mc.donor());
                transfer(mdot, im_donor, &im, &mc, &mut share.im, &mut p_mc);
            }
            let b = self.branch_of[k];
            if let Some(since) =
                self.valve_since_open(modes, m.ev_open_at, phi, self.angles.evo, self.exhaust.duration, theta)
            {
                let area = self.exhaust.effective_area(since);
                let (mdot, mc_donor) = orifice_flow(area, &mc.donor(), &ex[b].donor());
                transfer(mdot, mc_donor, &mc, &ex[b], &mut p_mc, &mut share.ex);
            }

            // Blowby past the rings to the crankcase at ambient state (the leaked gas leaves
            // the system; crankcase air enters when the cylinder is below ambient).
            if self.mech.blowby_cda > 0.0 {
                let amb = Donor { p: c(env.p_amb), t: c(env.t_amb), r: c(self.gas.r_gas(0.0)), gamma: c(1.4) };
                let (mdot, mc_donor) = orifice_flow(c(self.mech.blowby_cda), &mc.donor(), &amb);
                let (x, h) = if mc_donor { (mc.x, mc.h) } else { (S::zero(), air_h1) };
                p_mc.add(-mdot, x, h);
                share.blowby_m = mdot;
                share.blowby_h = mdot * h;
            }

            // Injection and combustion (fuel is added to the gas as it burns).
            let inj_rate = if m.injecting { omega * m.inj_rate_per_rad } else { S::zero() };
            let zone = pc.as_ref().unwrap_or(&mc);
            let comb = self.combustion_rates(&y[o..], m, zone, &mc, omega);
            dy[o + cyl::F_INJ] = inj_rate;
            dy[o + cyl::F_PREP] = comb.prep;
            dy[o + cyl::F_BURN] = comb.burn;
            dy[o + cyl::IGN] = comb.ign_rate;
            dy[o + cyl::BURN_ANGLE] = comb.burn_angle_rate;
            let burn_pc = comb.burn * comb.pc_share;
            let burn_mc = comb.burn - burn_pc;
            let e_fuel = self.lhv + self.fuel_enthalpy;
            p_mc.add(burn_mc, S::one(), c(e_fuel));
            p_pc.add(burn_pc, S::one(), c(e_fuel));

            // Heat transfer to walls.
            let tw = &y[o + cyl::WALL..o + cyl::WALL + cyl::N_WALL];
            let ht = self.cylinder_heat_transfer(
                modes,
                phi,
                m,
                &mc,
                pc.as_ref(),
                v_mc,
                mean_piston_speed,
                throat_speed,
                &comb,
            );
            let (h_mc, h_pc, radiating) = (ht.h_main, ht.h_pre, ht.radiation);
            let liner_area = (slider.x + self.liner_land) * (PI * self.geom.bore);
            let q_head = self.wall_heat(h_mc, c(self.head_area), mc.t, tw[0], radiating);
            let q_piston = self.wall_heat(h_mc, c(self.piston_ht_area), mc.t, tw[2], radiating);
            let q_liner = self.wall_heat(h_mc, liner_area, mc.t, tw[4], radiating);
            let q_mc = q_head + q_piston + q_liner;
            let q_pc = if let Some(pc) = &pc {
                self.wall_heat(h_pc, c(self.pc_wall_area), pc.t, tw[6], radiating)
            } else {
                S::zero()
            };
            // Wall nodes: [gas side, coolant side] per surface.
            for (s, q) in [q_head, q_piston, q_liner, q_pc].into_iter().enumerate() {
                let w = &self.walls[s];
                let sink = if w.sink_is_oil { env.t_oil } else { env.t_coolant };
                let (dg, dc) = w.node_rates(q, tw[2 * s], tw[2 * s + 1], sink, modes.wall_capacity_divisor);
                dy[o + cyl::WALL + 2 * s] = dg;
                dy[o + cyl::WALL + 2 * s + 1] = dc;
            }

            // Volume balances.
            self.volume_balance(&p_mc, &mc, dvdt, q_mc, &mut dy[o + cyl::MC..]);
            if let Some(pc) = &pc {
                self.volume_balance(&p_pc, pc, S::zero(), q_pc, &mut dy[o + cyl::PC..]);
            }
            dy[o + cyl::W] = mc.p * dvdt;
            dy[o + cyl::QW] = q_mc + q_pc;

            // Crank torques: gas force on the piston and reciprocating inertia; the inertia
            // term's dω/dt part is moved to the left side as an equivalent inertia.
            share.torque_gas =
                (mc.p - env.p_amb) * self.geom.piston_area() * dxdth - omega * omega * dxdth * d2x * self.m_rec;
            inertia_eq += dxdth * dxdth * self.m_rec;
            share.torque_fric = self.cylinder_friction(phi, slider.sin, omega, mc.p, dxdth, env);
            p_im.add_port(&share.im);
            p_ex[b].add_port(&share.ex);
            torque_gas += share.torque_gas;
            torque_fric += share.torque_fric;
            blowby_m += share.blowby_m;
            blowby_h += share.blowby_h;
            if let Some(v) = shares.as_mut() {
                v.push(share);
            }
        }
        torque_fric += self.engine_friction(omega, env);
        // Transient friction (eq. 2): friction rises with the cycle-filtered acceleration.
        let mut fric_factor = 1.0;
        if let (Some((tf, _)), Some(i)) = (&self.mech.transient_friction, l.crank_accel) {
            let f = tf.factor(y[i]);
            fric_factor = f.re();
            torque_fric *= f;
        }

        // ---- plenum balances
        self.volume_balance(&p_cac, &cac, S::zero(), S::zero(), &mut dy[l.cac..]);
        self.volume_balance(&p_im, &im, S::zero(), S::zero(), &mut dy[l.im..]);
        for b in 0..2 {
            self.volume_balance(&p_ex[b], &ex[b], S::zero(), q_exw[b], &mut dy[l.ex[b]..]);
        }

        // ---- turbocharger shaft
        let inertia_tc = self.tc.inertia / modes.tc_inertia_divisor;
        dy[l.turbo] = shaft_acceleration(p_turb, p_comp, omega_tc, inertia_tc, self.tc.mech_eff, self.tc.min_omega);
        if let (Some((_, _, tau)), Some(i)) = (self.mech.transient_compressor, l.turbo_accel) {
            dy[i] = (dy[l.turbo] - y[i]) / tau;
        }

        // ---- governor rack (second order) and brake load (first-order fill lag)
        let t_tr = t - modes.t_transient_start;
        let rack = y[l.gov + gov::RACK];
        let rack_rate = y[l.gov + gov::RATE];
        if !modes.hold_rack {
            let setting = modes.speed_setting0_rpm + if modes.transient { self.lever.at(t_tr) } else { 0.0 };
            let y_ss = self.governor.steady_rack(rpm, setting);
            dy[l.gov + gov::RACK] = rack_rate;
            dy[l.gov + gov::RATE] = self.governor.rack_accel(rack, rack_rate, y_ss);
        }
        let load = y[l.brake];
        if modes.transient {
            let cmd = self.load.at(t_tr) / 100.0;
            dy[l.brake] = self.brake.fill_rate(load, cmd);
        }
        let torque_brake = self.brake.torque(load, omega, modes.brake_ref_torque, modes.brake_ref_omega);

        // ---- crankshaft
        dy[l.crank + crank::THETA] = omega;
        if !modes.hold_speed {
            dy[l.crank + crank::OMEGA] = (torque_gas - torque_fric - torque_brake) / inertia_eq;
        }
        if let (Some((_, tau)), Some(i)) = (&self.mech.transient_friction, l.crank_accel) {
            dy[i] = (dy[l.crank + crank::OMEGA] - y[i]) / *tau;
        }

        // ---- accumulators (conservation checks and cycle summaries)
        let a = l.acc;
        dy[a + acc::M_IN] = comp.mdot;
        dy[a + acc::H_IN] = comp.mdot * hc;
        dy[a + acc::M_OUT] = mdot_turb_total + blowby_m;
        dy[a + acc::H_OUT] = h_turb_total + blowby_h;
        dy[a + acc::Q_AC] = q_ac;
        dy[a + acc::Q_EXW] = q_exw[0] + q_exw[1];
        dy[a + acc::W_BRAKE] = torque_brake * omega;
        dy[a + acc::W_FRIC] = torque_fric * omega;
        if let Some((t_fault, i)) = modes.fault_nan
            && t >= t_fault
        {
            dy[i] = S::from(f64::NAN);
        }
        SumCoefs {
            inv_inertia: if modes.hold_speed { 0.0 } else { 1.0 / inertia_eq.re() },
            fric_factor,
            omega: omega.re(),
        }
    }

    /// The derivative-carrying part of summed row `row` that cylinder `k`'s contributions
    /// `share` make, with the coefficients `co` of [`Engine::rhs_split`]; None for a row that
    /// does not sum over cylinders. Mirrors the end of [`Engine::rhs`]: the manifold
    /// balances take the flows as they are (`volume_balance`), dω/dt = (T_gas − f T_fric −
    /// T_brake)/I, the filtered acceleration (dω/dt − a)/τ, the outflow accumulators the
    /// blowby, the friction work f T_fric ω. A test compares the Jacobian built from it with
    /// column-by-column products.
    pub fn summed_row_derivative<S: Scalar>(
        &self,
        row: usize,
        k: usize,
        share: &CylShare<S>,
        co: &SumCoefs,
    ) -> Option<S> {
        let l = &self.layout;
        let port = |p: &Port<S>, q: usize| match q {
            vol::M => p.m,
            vol::MB => p.mb,
            _ => p.h,
        };
        if (l.im..l.im + 3).contains(&row) {
            return Some(port(&share.im, row - l.im));
        }
        for b in 0..2 {
            if (l.ex[b]..l.ex[b] + 3).contains(&row) {
                return Some(if self.branch_of[k] == b { port(&share.ex, row - l.ex[b]) } else { S::zero() });
            }
        }
        let domega = (share.torque_gas - share.torque_fric * co.fric_factor) * co.inv_inertia;
        if row == l.crank + crank::OMEGA {
            return Some(domega);
        }
        if let (Some((_, tau)), Some(i)) = (&self.mech.transient_friction, l.crank_accel)
            && row == i
        {
            return Some(domega / *tau);
        }
        let a = l.acc;
        if row == a + acc::M_OUT {
            Some(share.blowby_m)
        } else if row == a + acc::H_OUT {
            Some(share.blowby_h)
        } else if row == a + acc::W_FRIC {
            Some(share.torque_fric * (co.fric_factor * co.omega))
        } else {
            None
        }
    }

    /// Crank angle since the valve opened \[rad\], while it is open. With restarting valve
    /// events the open state is the mode set at the event (`open_at`); otherwise it follows
    /// the cylinder's crank angle φ directly (opening angle `open` in the 720° cycle).
    pub fn valve_since_open<S: Scalar>(
        &self,
        modes: &Modes,
        open_at: Option<f64>,
        phi: S,
        open: f64,
        duration: f64,
        theta: S,
    ) -> Option<S> {
        if modes.probe_valves_open {
            return Some(phi * 0.0 + 0.5 * duration);
        }
        if modes.valve_events_restart() {
            return open_at.map(|a| theta - a);
        }
        let k = ((phi.re() - open) / (4.0 * PI)).floor();
        let since = phi - open - 4.0 * PI * k;
        (since.re() < duration).then_some(since)
    }

    /// Mass, burned-fuel and energy balance of one volume (physics.md §2.1–2.2):
    /// dm/dt = Σṁ, d(mb)/dt = Σṁx, dU/dt = Σṁh − p dV/dt − Q̇_w (U sensible, fuel energy in ṁh).
    fn volume_balance<S: Scalar>(&self, port: &Port<S>, g: &Gas<S>, dvdt: S, q_wall: S, dy: &mut [S]) {
        dy[vol::M] = port.m;
        dy[vol::MB] = port.mb;
        dy[vol::U] = port.h - g.p * dvdt - q_wall;
    }
}
