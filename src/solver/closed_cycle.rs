//! A closed single-zone cylinder (IVC → EVO) with frozen composition, no heat transfer and a
//! prescribed Wiebe heat addition: the engine's cylinder energy equation in its simplest
//! setting, used to check the property routines, the kinematics and the integration against
//! Cantera's reactor-network solutions (`../shared/data/cantera/closed_cycle_*`).
//!
//! dU/dθ = −p dV/dθ + dQ/dθ,  p = m R T / V,  T from u = U/m (NASA-7, sensible datum),
//! with crank angle as the independent variable (constant speed: the case is motored).

use crate::physics::kinematics::CrankGeometry;
use crate::thermo::GasModel;
use diffsol::{MatrixCommon, NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod};

/// Inputs of one closed-cycle case \[SI except where named\].
#[derive(Clone, Debug)]
pub struct ClosedCycleCase {
    /// Bore \[m\].
    pub bore: f64,
    /// Stroke \[m\].
    pub stroke: f64,
    /// Rod \[m\].
    pub conrod: f64,
    /// Compression ratio.
    pub compression_ratio: f64,
    /// Pressure at IVC \[Pa\].
    pub p_ivc: f64,
    /// Temperature at IVC \[K\].
    pub t_ivc: f64,
    /// IVC \[° ATDC\].
    pub ivc_deg: f64,
    /// Total heat added \[J\] (0: motored).
    pub q_total: f64,
    /// Start of heat addition \[° ATDC\].
    pub soc_deg: f64,
    /// Duration \[°\].
    pub duration_deg: f64,
    /// Wiebe efficiency parameter a.
    pub wiebe_a: f64,
    /// Wiebe form factor m.
    pub wiebe_m: f64,
}

/// Wiebe heat-release rate dQ/dθ \[J/rad\]: Q_tot · a (m+1)/Δθ · ξ^m exp(−a ξ^(m+1)),
/// ξ = (θ − θ_0)/Δθ ∈ \[0, 1\] (Heywood 1988 eq. 9.23).
pub fn wiebe_rate(case: &ClosedCycleCase, theta: f64) -> f64 {
    let dth = case.duration_deg.to_radians();
    let xi = (theta - case.soc_deg.to_radians()) / dth;
    if !(0.0..=1.0).contains(&xi) || case.q_total == 0.0 {
        return 0.0;
    }
    let (a, m) = (case.wiebe_a, case.wiebe_m);
    case.q_total * a * (m + 1.0) / dth * xi.powf(m) * (-a * xi.powf(m + 1.0)).exp()
}

/// Solve the case and return (p \[Pa\], T \[K\]) at each output angle \[° ATDC\], increasing and
/// after IVC. Heat release is stopped at exactly SOC and its end so its kinks are steps
/// boundaries (`solve_dense` restarts nowhere; the rate is continuous there for m > 0).
pub fn solve_closed_cycle(case: &ClosedCycleCase, out_deg: &[f64], rtol: f64) -> Result<Vec<(f64, f64)>, String> {
    let geom = CrankGeometry::new(case.bore, case.stroke, case.conrod, case.compression_ratio);
    let gas = GasModel::diesel();
    let v0 = geom.volume(case.ivc_deg.to_radians());
    let r = gas.r_gas(0.0);
    let mass = case.p_ivc * v0 / (r * case.t_ivc);
    let u0 = mass * gas.u_sensible(case.t_ivc, 0.0);
    let pressure = |th: f64, u: f64| {
        let t = gas.temperature_from_u(u / mass, 0.0, 800.0);
        (mass * r * t / geom.volume(th), t)
    };
    let problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(case.ivc_deg.to_radians())
        .rtol(rtol)
        .atol([rtol * u0.abs().max(1.0)])
        .rhs_implicit(
            |x, _p, th, y| {
                let (p, _) = pressure(th, x[0]);
                y[0] = -p * geom.dv_dtheta(th) + wiebe_rate(case, th);
            },
            |x, _p, th, v, y| {
                // dp/dU = R/(V cv) at fixed mass and composition.
                let u = x[0] / mass;
                let t = gas.temperature_from_u(u, 0.0, 800.0);
                let cv = gas.cv(t, 0.0);
                y[0] = -(r / (geom.volume(th) * cv)) * geom.dv_dtheta(th) * v[0];
            },
        )
        .init(move |_p, _t, y| y[0] = u0, 1)
        .build()
        .map_err(|e| e.to_string())?;
    let mut solver = problem.bdf::<NalgebraLU<f64>>().map_err(|e| e.to_string())?;
    let t_eval: Vec<f64> = out_deg.iter().map(|d| d.to_radians()).collect();
    let (ys, _) = solver.solve_dense(&t_eval).map_err(|e| e.to_string())?;
    let us: Vec<f64> = (0..t_eval.len()).map(|j| ys.inner()[(0, j)]).collect();
    Ok(t_eval.iter().zip(us).map(|(&th, u)| pressure(th, u)).collect())
}
