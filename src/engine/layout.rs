//! The state-vector layout: every state named with its unit, in a fixed, documented order.
//!
//! Blocks, in order: crank `[theta, omega]`, turbo `[omega]`, governor `[rack, rack_rate]`,
//! brake `[load]`, plenums `cac`, `im`, `exA`, `exB` (each `[m, mb, U]`), then per cylinder
//! `cylK.*` (see [`cyl`]), then the global accumulators (see [`acc`]). Only the owner of a
//! block indexes into it, through the constants below.

/// Crank block.
pub mod crank {
    /// Unwrapped crank angle \[rad\], 0 at cylinder 1 firing TDC.
    pub const THETA: usize = 0;
    /// Crankshaft angular speed \[rad/s\].
    pub const OMEGA: usize = 1;
    /// Block length.
    pub const LEN: usize = 2;
}

/// Governor block.
pub mod gov {
    /// Rack position \[fraction of full travel\].
    pub const RACK: usize = 0;
    /// Rack velocity \[1/s\].
    pub const RATE: usize = 1;
    /// Block length.
    pub const LEN: usize = 2;
}

/// Plenum (gas volume) block, also used for each cylinder chamber.
pub mod vol {
    /// Gas mass \[kg\].
    pub const M: usize = 0;
    /// Burned-fuel mass contained in the gas \[kg\] (composition variable x = mb/m).
    pub const MB: usize = 1;
    /// Sensible internal energy \[J\].
    pub const U: usize = 2;
    /// Block length.
    pub const LEN: usize = 3;
}

/// Cylinder block, local indices.
pub mod cyl {
    /// Main chamber `[m, mb, U]` starts here.
    pub const MC: usize = 0;
    /// Prechamber `[m, mb, U]` starts here (IDI; unused entries are absent for DI).
    pub const PC: usize = 3;
    /// Cumulative fuel injected \[kg\].
    pub const F_INJ: usize = 6;
    /// Cumulative fuel prepared (Whitehouse–Way) \[kg\].
    pub const F_PREP: usize = 7;
    /// Cumulative fuel burned \[kg\].
    pub const F_BURN: usize = 8;
    /// Ignition-delay integral ∫dt/τ_id since start of injection \[-\].
    pub const IGN: usize = 9;
    /// Cumulative indicated work ∫p dV \[J\].
    pub const W: usize = 10;
    /// Cumulative gas-to-wall heat \[J\].
    pub const QW: usize = 11;
    /// Wall nodes: head gas side, head coolant side, piston ×2, liner ×2, prechamber ×2 \[K\].
    pub const WALL: usize = 12;
    /// Number of wall nodes.
    pub const N_WALL: usize = 8;
    /// Crank angle since ignition \[rad\] (drives the Watson double-Wiebe law).
    pub const BURN_ANGLE: usize = 20;
    /// Block length.
    pub const LEN: usize = 21;
    /// Names of the wall nodes.
    pub const WALL_NAMES: [&str; 8] = [
        "T_head_gas",
        "T_head_cool",
        "T_piston_gas",
        "T_piston_cool",
        "T_liner_gas",
        "T_liner_cool",
        "T_pre_gas",
        "T_pre_cool",
    ];
}

/// Global accumulators (integrals used for conservation checks and cycle summaries).
pub mod acc {
    /// Air mass that entered through the compressor \[kg\].
    pub const M_IN: usize = 0;
    /// Gas mass that left through the turbine \[kg\].
    pub const M_OUT: usize = 1;
    /// Sensible enthalpy that entered through the compressor \[J\].
    pub const H_IN: usize = 2;
    /// Sensible enthalpy that left through the turbine \[J\].
    pub const H_OUT: usize = 3;
    /// Heat removed by the aftercooler \[J\].
    pub const Q_AC: usize = 4;
    /// Heat lost through the exhaust manifold walls \[J\].
    pub const Q_EXW: usize = 5;
    /// Brake work \[J\].
    pub const W_BRAKE: usize = 6;
    /// Friction work \[J\].
    pub const W_FRIC: usize = 7;
    /// Block length.
    pub const LEN: usize = 8;
}

/// Offsets of every block and the name, unit and nominal magnitude of every state.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Crank block offset.
    pub crank: usize,
    /// Turbocharger speed offset.
    pub turbo: usize,
    /// Governor block offset.
    pub gov: usize,
    /// Brake load-state offset.
    pub brake: usize,
    /// Aftercooler hot-side plenum.
    pub cac: usize,
    /// Intake manifold.
    pub im: usize,
    /// Exhaust branches A and B.
    pub ex: [usize; 2],
    /// Cylinder block offsets.
    pub cyl: Vec<usize>,
    /// Accumulator block offset.
    pub acc: usize,
    /// Aftercooler outlet temperature \[K\] (aftercooler_inertia mechanism).
    pub ac_t_out: Option<usize>,
    /// Filtered crankshaft acceleration \[rad/s²\] (transient_friction mechanism).
    pub crank_accel: Option<usize>,
    /// Filtered turbocharger acceleration \[rad/s²\] (transient_compressor mechanism).
    pub turbo_accel: Option<usize>,
    /// Whether cylinders have prechambers.
    pub idi: bool,
    /// Total number of states.
    pub n: usize,
    /// `component.state` names, e.g. `cyl3.mc.U`.
    pub names: Vec<String>,
    /// SI unit of each state.
    pub units: Vec<&'static str>,
    /// Typical magnitude of each state, used for the absolute tolerance.
    pub nominal: Vec<f64>,
}

impl Layout {
    /// Build the layout for `n_cyl` cylinders. `nominal_mass` is a typical cylinder charge \[kg\];
    /// `extra` says which optional mechanism states exist (aftercooler outlet temperature,
    /// filtered crank acceleration, filtered turbocharger acceleration), appended last.
    pub fn new(n_cyl: usize, idi: bool, nominal_mass: f64, nominal_plenum_mass: f64, extra: [bool; 3]) -> Self {
        let mut names = Vec::new();
        let mut units = Vec::new();
        let mut nominal = Vec::new();
        let mut push = |n: String, u: &'static str, nom: f64| {
            names.push(n);
            units.push(u);
            nominal.push(nom);
            names.len() - 1
        };
        let crank = push("crank.theta".into(), "rad", 10.0);
        push("crank.omega".into(), "rad/s", 100.0);
        let turbo = push("turbo.omega".into(), "rad/s", 4000.0);
        let gov = push("governor.rack".into(), "1", 0.5);
        push("governor.rack_rate".into(), "1/s", 1.0);
        let brake = push("brake.load".into(), "1", 0.5);
        let plenum = |name: &str, push: &mut dyn FnMut(String, &'static str, f64) -> usize| {
            let o = push(format!("{name}.m"), "kg", nominal_plenum_mass);
            push(format!("{name}.mb"), "kg", nominal_plenum_mass * 0.03);
            push(format!("{name}.U"), "J", nominal_plenum_mass * 3e5);
            o
        };
        let cac = plenum("cac", &mut push);
        let im = plenum("im", &mut push);
        let ex_a = plenum("exA", &mut push);
        let ex_b = plenum("exB", &mut push);
        let mut cylo = Vec::new();
        for k in 1..=n_cyl {
            let o = push(format!("cyl{k}.mc.m"), "kg", nominal_mass);
            push(format!("cyl{k}.mc.mb"), "kg", nominal_mass * 0.03);
            push(format!("cyl{k}.mc.U"), "J", nominal_mass * 5e5);
            let pcs = if idi { 0.4 } else { 1e-3 };
            push(format!("cyl{k}.pc.m"), "kg", nominal_mass * pcs);
            push(format!("cyl{k}.pc.mb"), "kg", nominal_mass * pcs * 0.03);
            push(format!("cyl{k}.pc.U"), "J", nominal_mass * pcs * 5e5);
            let fuel = nominal_mass * 0.03;
            push(format!("cyl{k}.fuel_injected"), "kg", fuel);
            push(format!("cyl{k}.fuel_prepared"), "kg", fuel);
            push(format!("cyl{k}.fuel_burned"), "kg", fuel);
            push(format!("cyl{k}.ignition_integral"), "1", 1.0);
            push(format!("cyl{k}.work"), "J", fuel * 4e7);
            push(format!("cyl{k}.wall_heat"), "J", fuel * 1e7);
            for w in cyl::WALL_NAMES {
                push(format!("cyl{k}.{w}"), "K", 500.0);
            }
            push(format!("cyl{k}.burn_angle"), "rad", 1.0);
            cylo.push(o);
        }
        let accn = [
            ("acc.mass_in", "kg"),
            ("acc.mass_out", "kg"),
            ("acc.enthalpy_in", "J"),
            ("acc.enthalpy_out", "J"),
            ("acc.aftercooler_heat", "J"),
            ("acc.exhaust_wall_heat", "J"),
            ("acc.brake_work", "J"),
            ("acc.friction_work", "J"),
        ];
        let mut accs = usize::MAX;
        for (nm, u) in accn {
            let nom = if u == "kg" { nominal_mass * 100.0 } else { nominal_mass * 100.0 * 3e5 };
            accs = accs.min(push(nm.to_string(), u, nom));
        }
        let ac_t_out = extra[0].then(|| push("aftercooler.T_out".into(), "K", 350.0));
        let crank_accel = extra[1].then(|| push("crank.accel_filtered".into(), "rad/s^2", 10.0));
        let turbo_accel = extra[2].then(|| push("turbo.accel_filtered".into(), "rad/s^2", 1000.0));
        let n = names.len();
        Self {
            ac_t_out,
            crank_accel,
            turbo_accel,
            crank,
            turbo,
            gov,
            brake,
            cac,
            im,
            ex: [ex_a, ex_b],
            cyl: cylo,
            acc: accs,
            idi,
            n,
            names,
            units,
            nominal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_blocks_consistent() {
        let l = Layout::new(6, true, 3e-3, 0.03, [false; 3]);
        let mut s = l.names.clone();
        s.sort();
        s.dedup();
        assert_eq!(s.len(), l.n);
        assert_eq!(l.cyl[1] - l.cyl[0], cyl::LEN);
        assert_eq!(l.acc + acc::LEN, l.n);
        let m = Layout::new(6, true, 3e-3, 0.03, [true; 3]);
        assert_eq!(m.n, l.n + 3);
        assert_eq!(m.names[m.turbo_accel.unwrap()], "turbo.accel_filtered");
        assert_eq!(l.names[l.cyl[2] + cyl::WALL + 4], "cyl3.T_liner_gas");
        assert_eq!(l.names[l.turbo], "turbo.omega");
    }
}
