//! Closed part of a motored cycle, IVC → EVO, single zone of air, with Woschni wall heat
//! transfer and blowby through an isentropic orifice to the crankcase; solved with diffsol
//! BDF in crank angle. The gas exchange (EVO → IVC) is not modelled: the IVC state is an
//! input.
//!
//! States (per radian of crank angle θ, constant speed ω):
//!
//! ```text
//! dU/dθ      = −p dV/dθ − (Q̇_w + ṁ_bb h)/ω     U sensible internal energy [J]
//! dm/dθ      = −ṁ_bb/ω                         m trapped mass [kg]
//! dm_bb/dθ   = ṁ_bb/ω                          leaked mass [kg]
//! dQ_w/dθ    = Q̇_w/ω                           heat to the walls [J]
//! dW/dθ      = p dV/dθ                         work done by the gas [J]
//! dH_bb/dθ   = ṁ_bb h/ω                        enthalpy leaked [J]
//! ```
//!
//! with p = m R T/V, T from u = U/m (NASA-7 air, [`GasModel`], sensible datum 298.15 K),
//! h = h_s(T). m + m_bb and U + Q_w + W + H_bb are linear invariants, which the BDF
//! integration keeps to round-off (tested).

use crate::physics::heat_transfer::{Woschni, WoschniPhase, WoschniReference};
use crate::physics::kinematics::CrankGeometry;
use crate::physics::orifice::{Donor, mass_flux_forward};
use crate::scalar::{Dual64, Scalar};
use crate::thermo::GasModel;
use diffsol::{MatrixCommon, NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod};

/// Number of states.
const NS: usize = 6;

/// Woschni heat transfer of a motored cycle.
#[derive(Clone, Debug)]
pub struct MotoredHeatTransfer {
    /// Wall temperature, one for all surfaces \[K\].
    pub t_wall_k: f64,
    /// Multiplier on the heat-transfer coefficient (mechanism `heat_transfer_scale`) \[-\].
    pub scale: f64,
}

/// Inputs of one closed motored cycle \[SI\].
#[derive(Clone, Debug)]
pub struct ClosedMotoredCase {
    /// Slider-crank geometry (clearance volume from the effective compression ratio).
    pub geom: CrankGeometry,
    /// IVC \[° ATDC\].
    pub ivc_deg: f64,
    /// EVO \[° ATDC\].
    pub evo_deg: f64,
    /// Engine speed \[rpm\].
    pub speed_rpm: f64,
    /// Pressure at IVC \[Pa\].
    pub p_ivc_pa: f64,
    /// Temperature at IVC \[K\].
    pub t_ivc_k: f64,
    /// Wall heat transfer; `None` = adiabatic.
    pub heat: Option<MotoredHeatTransfer>,
    /// Effective blowby area C_d·A \[m²\] (0: none).
    pub blowby_cda_m2: f64,
    /// Crankcase pressure \[Pa\].
    pub p_crankcase_pa: f64,
}

/// Solution of [`solve_closed_motored`] at the output angles.
#[derive(Clone, Debug, Default)]
pub struct ClosedMotoredSolution {
    /// Output angles \[° ATDC\].
    pub theta_deg: Vec<f64>,
    /// Cylinder pressure \[Pa\].
    pub p_pa: Vec<f64>,
    /// Gas temperature \[K\].
    pub t_k: Vec<f64>,
    /// Trapped mass \[kg\].
    pub mass_kg: Vec<f64>,
    /// Mass leaked since IVC \[kg\].
    pub leaked_kg: Vec<f64>,
    /// Sensible internal energy \[J\].
    pub u_j: Vec<f64>,
    /// Heat to the walls since IVC \[J\].
    pub q_wall_j: Vec<f64>,
    /// Work done by the gas since IVC \[J\].
    pub work_j: Vec<f64>,
    /// Enthalpy leaked since IVC \[J\].
    pub h_leaked_j: Vec<f64>,
    /// Trapped mass at IVC \[kg\].
    pub mass_ivc_kg: f64,
    /// U at IVC \[J\].
    pub u_ivc_j: f64,
}

/// Heat-transfer area of a flat-crowned cylinder, A = 2 A_p + 4 V/B \[m²\]: head and piston
/// crown (A_p = π B²/4 each) plus the liner wetted by the gas column of height V/A_p
/// (Heywood 1988 §12.4, bowl and valve-pocket areas neglected). V \[m³\], B \[m\].
pub fn heat_transfer_area(geom: &CrankGeometry, volume_m3: f64) -> f64 {
    2.0 * geom.piston_area() + 4.0 * volume_m3 / geom.bore
}

/// Motored Woschni wall heat flow Q̇ = s · h · A · (T − T_w) \[W\], positive gas → wall, with
/// h = 3.26 B^−0.2 p\[kPa\]^0.8 T^−0.55 w^0.8 \[W/(m² K)\] and w = C1 S̄p, C1 = 2.28 (closed
/// valves, no swirl), C2 = 0 (motored: p = p_mot, Woschni 1967, SAE 670931; Heywood 1988
/// eq. 12.19; the coefficient function is [`Woschni::h`]). p \[Pa\], T, T_w \[K\], S̄p mean
/// piston speed \[m/s\], A \[m²\], s the `heat_transfer_scale` multiplier \[-\].
pub fn woschni_motored_heat_flow<S: Scalar>(
    bore_m: f64,
    p_pa: S,
    t_k: S,
    mean_piston_speed: f64,
    area_m2: f64,
    ht: &MotoredHeatTransfer,
) -> S {
    let w = Woschni { c2_compression: 0.0, ..Woschni::default() };
    // C2 = 0: the reference state does not enter.
    let reference = WoschniReference { v_d_m3: 1.0, p_r_pa: 1.0, t_r_k: 1.0, v_r_m3: 1.0 };
    let h = w.h(WoschniPhase::Compression, bore_m, p_pa, t_k, S::from(mean_piston_speed), p_pa, &reference);
    h * (t_k - ht.t_wall_k) * (area_m2 * ht.scale)
}

/// Blowby mass flow past the rings to the crankcase \[kg/s\]: isentropic nozzle of effective
/// area C_d·A \[m²\] from the cylinder (p \[Pa\], T \[K\], R \[J/(kg K)\], γ) to the crankcase
/// pressure p_cc \[Pa\], choked below the critical ratio ([`mass_flux_forward`], Heywood 1988
/// App. C eqs. C.8–C.9). Outflow only: when p ≤ p_cc (late expansion of a motored cycle) the
/// flow is zero — reverse blowby is neglected, which keeps the trapped mass monotone.
pub fn blowby_mass_flow<S: Scalar>(cda_m2: f64, p_pa: S, t_k: S, r: f64, gamma: S, p_cc_pa: f64) -> S {
    if cda_m2 <= 0.0 || p_pa.re() <= p_cc_pa {
        return S::zero();
    }
    let up = Donor { p: p_pa, t: t_k, r: S::from(r), gamma };
    mass_flux_forward(&up, S::from(p_cc_pa)) * cda_m2
}

struct Rhs<'a> {
    case: &'a ClosedMotoredCase,
    gas: GasModel,
    r: f64,
    omega: f64,
    sp: f64,
}

impl Rhs<'_> {
    fn eval<S: Scalar>(&self, th: f64, y: &[S], dy: &mut [S]) {
        let g = &self.case.geom;
        let (u, m) = (y[0], y[1]);
        let v = g.volume(th);
        let dv = g.dv_dtheta(th);
        let x0 = S::zero();
        let t = self.gas.temperature_from_u(u / m, x0, 500.0);
        let p = m * t * (self.r / v);
        let q = match &self.case.heat {
            Some(ht) => woschni_motored_heat_flow(g.bore, p, t, self.sp, heat_transfer_area(g, v), ht),
            None => S::zero(),
        };
        let mdot =
            blowby_mass_flow(self.case.blowby_cda_m2, p, t, self.r, self.gas.gamma(t, x0), self.case.p_crankcase_pa);
        let hdot = mdot * self.gas.h_sensible(t, x0);
        dy[0] = -(p * dv) - (q + hdot) / self.omega;
        dy[1] = -mdot / self.omega;
        dy[2] = mdot / self.omega;
        dy[3] = q / self.omega;
        dy[4] = p * dv;
        dy[5] = hdot / self.omega;
    }
}

/// Solve the closed motored cycle from IVC and return the state at `out_deg` \[° ATDC\]
/// (increasing, within \[IVC, EVO\]). `rtol` is the relative tolerance of the BDF (nalgebra
/// dense LU; exact J·v by forward-mode AD through the same right-hand side).
pub fn solve_closed_motored(
    case: &ClosedMotoredCase,
    out_deg: &[f64],
    rtol: f64,
) -> Result<ClosedMotoredSolution, String> {
    if let Some(bad) = out_deg.iter().find(|d| !(**d >= case.ivc_deg - 1e-9 && **d <= case.evo_deg + 1e-9)) {
        return Err(format!("output angle {bad}° is outside IVC…EVO ({}…{}°)", case.ivc_deg, case.evo_deg));
    }
    if out_deg.windows(2).any(|w| w[1] < w[0]) {
        return Err("output angles must increase".into());
    }
    let gas = GasModel::diesel();
    let r = gas.r_gas(0.0);
    let g = &case.geom;
    let v0 = g.volume(case.ivc_deg.to_radians());
    let m0 = case.p_ivc_pa * v0 / (r * case.t_ivc_k);
    let u0 = m0 * gas.u_sensible(case.t_ivc_k, 0.0);
    if !(m0.is_finite() && m0 > 0.0 && u0.is_finite()) {
        return Err(format!("IVC state not physical: p {} Pa, T {} K", case.p_ivc_pa, case.t_ivc_k));
    }
    let omega = case.speed_rpm * std::f64::consts::PI / 30.0;
    let sp = 2.0 * g.stroke * case.speed_rpm / 60.0;
    let rhs = Rhs { case, gas, r, omega, sp };
    // Scales for the absolute tolerances: energy m cv T_ivc, mass m0.
    let e_scale = m0 * 718.0 * case.t_ivc_k;
    let atol = [rtol * e_scale, rtol * m0, rtol * m0, rtol * e_scale, rtol * e_scale, rtol * e_scale];
    let problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(case.ivc_deg.to_radians())
        .rtol(rtol)
        .atol(atol)
        .rhs_implicit(
            |x, _p, th, y| rhs.eval::<f64>(th, x, y),
            |x, _p, th, v, y| {
                let xd: Vec<Dual64> = (0..NS).map(|i| Dual64::new(x[i], v[i])).collect();
                let mut yd = [Dual64::from(0.0); NS];
                rhs.eval(th, &xd, &mut yd);
                for i in 0..NS {
                    y[i] = yd[i].eps;
                }
            },
        )
        .init(
            move |_p, _t, y| {
                y[0] = u0;
                y[1] = m0;
                y[2..NS].fill(0.0);
            },
            NS,
        )
        .build()
        .map_err(|e| e.to_string())?;
    let mut solver = problem.bdf::<NalgebraLU<f64>>().map_err(|e| e.to_string())?;
    let t_eval: Vec<f64> = out_deg.iter().map(|d| d.to_radians()).collect();
    let (ys, _) = solver.solve_dense(&t_eval).map_err(|e| e.to_string())?;
    let ys = ys.inner();
    let mut s = ClosedMotoredSolution { mass_ivc_kg: m0, u_ivc_j: u0, ..Default::default() };
    for (j, th) in t_eval.iter().enumerate() {
        let (u, m) = (ys[(0, j)], ys[(1, j)]);
        let t = gas.temperature_from_u(u / m, 0.0, 500.0);
        s.theta_deg.push(out_deg[j]);
        s.p_pa.push(m * r * t / g.volume(*th));
        s.t_k.push(t);
        s.u_j.push(u);
        s.mass_kg.push(m);
        s.leaked_kg.push(ys[(2, j)]);
        s.q_wall_j.push(ys[(3, j)]);
        s.work_j.push(ys[(4, j)]);
        s.h_leaked_j.push(ys[(5, j)]);
    }
    if s.p_pa.iter().any(|p| !p.is_finite()) {
        return Err("non-finite pressure in the solution".into());
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(heat: Option<MotoredHeatTransfer>, blowby_mm2: f64) -> ClosedMotoredCase {
        ClosedMotoredCase {
            geom: CrankGeometry::new(0.086, 0.075, 0.118, 21.2),
            ivc_deg: -122.0,
            evo_deg: 144.0,
            speed_rpm: 1800.0,
            p_ivc_pa: 1.01325e5,
            t_ivc_k: 320.0,
            heat,
            blowby_cda_m2: blowby_mm2 * 1e-6,
            p_crankcase_pa: 1.01325e5,
        }
    }

    fn grid() -> Vec<f64> {
        (0..=1330).map(|k| -122.0 + 0.2 * k as f64).collect()
    }

    #[test]
    fn blowby_lowers_the_mass_monotonically_and_conserves_mass_and_energy() {
        let s = solve_closed_motored(&case(None, 2.0), &grid(), 1e-8).unwrap();
        // Monotone to the integration tolerance: the dense output is a polynomial between
        // steps, and where the leak stops (p = p_cc) it may wiggle at the rtol level.
        for w in s.mass_kg.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-7), "mass rose: {} -> {}", w[0], w[1]);
        }
        assert!(s.mass_kg.windows(2).filter(|w| w[1] < w[0]).count() > 500, "mass falls while p > p_cc");
        let lost = 1.0 - s.mass_kg.last().unwrap() / s.mass_ivc_kg;
        assert!(lost > 0.005, "2 mm² should leak a visible fraction, leaked {lost}");
        let mut worst_m: f64 = 0.0;
        let mut worst_e: f64 = 0.0;
        for j in 0..s.mass_kg.len() {
            worst_m = worst_m.max(((s.mass_kg[j] + s.leaked_kg[j]) / s.mass_ivc_kg - 1.0).abs());
            let e = s.u_j[j] + s.q_wall_j[j] + s.work_j[j] + s.h_leaked_j[j] - s.u_ivc_j;
            worst_e = worst_e.max(e.abs() / s.u_ivc_j.abs().max(1.0));
        }
        assert!(worst_m < 1e-13, "mass + leaked drifts by {worst_m:e}");
        assert!(worst_e < 1e-12, "energy drifts by {worst_e:e}");
    }

    #[test]
    fn heat_transfer_lowers_peak_pressure_and_moves_it_before_tdc() {
        let peak = |s: &ClosedMotoredSolution| {
            s.p_pa.iter().zip(&s.theta_deg).fold((0.0, 0.0), |a, (&p, &t)| if p > a.0 { (p, t) } else { a })
        };
        let a = peak(&solve_closed_motored(&case(None, 0.0), &grid(), 1e-8).unwrap());
        let ht = MotoredHeatTransfer { t_wall_k: 400.0, scale: 1.0 };
        let sol = solve_closed_motored(&case(Some(ht.clone()), 0.0), &grid(), 1e-8).unwrap();
        let b = peak(&sol);
        let c = peak(
            &solve_closed_motored(&case(Some(MotoredHeatTransfer { scale: 2.0, ..ht }), 0.0), &grid(), 1e-8).unwrap(),
        );
        assert!(b.0 < a.0 && c.0 < b.0, "peaks {a:?} {b:?} {c:?}");
        assert!(a.1.abs() < 0.11 && b.1 < 0.0 && c.1 < b.1, "peak angles {a:?} {b:?} {c:?}");
        // The gas first receives heat (T < T_w early in compression), then loses it.
        assert!(sol.q_wall_j[50] < 0.0 && *sol.q_wall_j.last().unwrap() > 0.0);
    }

    #[test]
    fn area_is_two_crowns_plus_the_liner() {
        let g = CrankGeometry::new(0.1, 0.1, 0.2, 11.0);
        let v = g.volume(0.0);
        let a = heat_transfer_area(&g, v);
        let expect = 2.0 * g.piston_area() + std::f64::consts::PI * 0.1 * (v / g.piston_area());
        assert!((a / expect - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_output_angles_are_errors() {
        assert!(solve_closed_motored(&case(None, 0.0), &[-130.0], 1e-6).is_err());
        assert!(solve_closed_motored(&case(None, 0.0), &[0.0, -1.0], 1e-6).is_err());
    }
}
