//! Apparent heat release of a measured cylinder-pressure trace: the classic single-zone
//! analysis an engine researcher runs on every fired trace, IVC → EVO.
//!
//! ```text
//! dQ_net/dθ   = γ/(γ−1) p dV/dθ + 1/(γ−1) V dp/dθ            [J/rad]
//! dQ_gross/dθ = dQ_net/dθ + Q̇_wall/ω
//! T = p V/(m R),  γ = γ(T) of air (NASA-7, `GasModel`),  m = p_IVC V_IVC/(R T_IVC)
//! ```
//!
//! (Heywood 1988 §10.3.1 eqs. 10.4–10.5; Gatowski et al. 1984, SAE 840358, without their
//! crevice and blowby terms). For a fixed-composition ideal gas with u = u(T) this is the
//! first law dQ = m c_v(T) dT + p dV exactly, with γ taken at the instantaneous mean
//! temperature; the analysis of a trace simulated by [`super::closed`] therefore returns
//! the simulation's own wall heat, to the derivative's discretisation error (tested). Where
//! the gas burns, air properties are the usual single-zone simplification: products have a
//! lower γ, so the apparent release reads a few per cent low.
//!
//! The wall heat is Woschni's: closed-valve C1 = 2.28 and, from the start of combustion
//! (the injection angle of the test inputs), C2 = 3.24e-3 m/(s K) for direct injection with
//! the motored pressure p_IVC (V_IVC/V)^1.36 (Woschni 1967; Heywood 1988 eq. 12.19); before
//! it, and for a motored trace, C2 = 0 as in [`super::closed`].
//!
//! dp/dθ is the first-derivative Savitzky–Golay filter (least-squares line or parabola over
//! 2k + 1 points, the same weights for both: dp/dθ ≈ Σ j p_{i+j} / (h Σ j²), Savitzky &
//! Golay 1964): the ensemble mean of 60 cycles still carries 0.02 bar of noise per sample,
//! which a plain central difference over 0.2° turns into ±0.6 J/° of apparent release at
//! TDC. The measurement corrections of the pressure diagnosis are applied first: the
//! recorded p_rec(θ) = p(θ + δθ) + δp, so p(θ_i + δθ) = p_rec(θ_i) − δp.

use super::closed::{MotoredHeatTransfer, heat_transfer_area};
use crate::physics::heat_transfer::{Woschni, WoschniPhase, WoschniReference};
use crate::physics::kinematics::CrankGeometry;
use crate::thermo::{GasModel, T_MAX_INVERSION, T_MIN_INVERSION};
use serde::Serialize;

/// Woschni's C2 for direct-injection engines \[m/(s K)\] (Heywood 1988 eq. 12.19).
pub const WOSCHNI_C2_DI: f64 = 3.24e-3;

/// What the analysis needs besides the trace.
#[derive(Clone, Debug)]
pub struct HeatReleaseOptions {
    /// Gas temperature at IVC \[K\] (fixes the trapped mass with the pressure read at IVC).
    pub t_ivc_k: f64,
    /// Wall heat transfer (`None`: none, the net release is reported as gross).
    pub wall: Option<MotoredHeatTransfer>,
    /// Where Woschni's combustion term starts \[° ATDC\] (`None`: a motored trace, C2 = 0).
    pub combustion_start_deg: Option<f64>,
    /// TDC phasing error of the recording δθ \[°\] (the pressure diagnosis's `pressure_tdc_offset`).
    pub tdc_offset_deg: f64,
    /// Pegging error of the recording δp \[bar\] (the diagnosis's `pressure_pegging_offset`).
    pub pegging_offset_bar: f64,
    /// Half-width of the derivative filter \[°\] (k = round(half-width / step) points, at least 1).
    pub derivative_half_width_deg: f64,
    /// The IVC state to use instead of the trace's own: (trapped mass \[kg\], IVC pressure
    /// \[Pa\], the Woschni reference). The cycle-by-cycle analysis takes the ensemble's: a single
    /// cycle's sample at IVC carries the sensor's full noise.
    pub ivc_state: Option<(f64, f64)>,
    /// The burn's start and end \[° ATDC\] to use instead of the trace's own (the minimum of
    /// the gross cumulative before the peak rate and its maximum after it). The cycle-by-cycle
    /// analysis takes the ensemble's: the maximum of one cycle's noisy cumulative is biased
    /// high by its noise (2.7 % on the Yanmar fired file).
    pub burn_bounds_deg: Option<(f64, f64)>,
}

impl Default for HeatReleaseOptions {
    fn default() -> Self {
        Self {
            t_ivc_k: 320.0,
            wall: Some(MotoredHeatTransfer { t_wall_k: 400.0, scale: 1.0 }),
            combustion_start_deg: None,
            tdc_offset_deg: 0.0,
            pegging_offset_bar: 0.0,
            derivative_half_width_deg: 1.0,
            ivc_state: None,
            burn_bounds_deg: None,
        }
    }
}

/// Per-angle result over the analysis window.
#[derive(Clone, Debug, Default, Serialize)]
pub struct HeatReleaseTrace {
    /// Crank angle after the TDC correction \[° ATDC\].
    pub theta_deg: Vec<f64>,
    /// Pressure after the pegging correction \[bar\].
    pub p_bar: Vec<f64>,
    /// Cylinder volume \[m³\].
    pub volume_m3: Vec<f64>,
    /// Mean gas temperature pV/(mR) \[K\].
    pub t_k: Vec<f64>,
    /// γ(T) of air \[-\].
    pub gamma: Vec<f64>,
    /// Net apparent heat-release rate \[J/°\].
    pub net_j_per_deg: Vec<f64>,
    /// Wall heat-transfer rate \[J/°\], positive gas → wall.
    pub wall_j_per_deg: Vec<f64>,
    /// Gross heat-release rate, net + wall \[J/°\].
    pub gross_j_per_deg: Vec<f64>,
    /// Cumulative net release from the window start \[J\] (trapezoidal in θ).
    pub net_cum_j: Vec<f64>,
    /// Cumulative gross release from the window start \[J\].
    pub gross_cum_j: Vec<f64>,
}

/// The engine researcher's numbers of one analysed trace.
#[derive(Clone, Debug, Serialize)]
pub struct HeatReleaseSummary {
    /// Analysis window after the TDC correction \[° ATDC\].
    pub window_deg: (f64, f64),
    /// Trapped mass from the pressure at IVC and T_IVC \[kg\].
    pub trapped_mass_kg: f64,
    /// Pressure at IVC (the window's first sample, corrected) \[bar\].
    pub p_ivc_bar: f64,
    /// Net release over the window \[J\].
    pub net_j: f64,
    /// Wall heat over the window \[J\].
    pub wall_j: f64,
    /// Gross release over the window \[J\].
    pub gross_j: f64,
    /// Gross release from the minimum of its cumulative before the peak rate to the maximum
    /// after it (or between [`HeatReleaseOptions::burn_bounds_deg`] where given): the burn's
    /// heat release \[J\].
    pub burn_j: f64,
    /// Where the burn starts and ends \[° ATDC\] (see [`HeatReleaseOptions::burn_bounds_deg`]).
    pub burn_bounds_deg: (f64, f64),
    /// Largest |gross cumulative| over the window \[J\]: a motored trace's analysis error.
    pub max_abs_gross_cum_j: f64,
    /// Peak gross rate \[J/°\] and where \[° ATDC\].
    pub peak_rate_j_per_deg: f64,
    /// Angle of the peak gross rate \[° ATDC\].
    pub peak_rate_deg: f64,
    /// Angles at 10, 50 and 90 % of `burn_j` \[° ATDC\].
    pub ca10_deg: f64,
    /// CA50 \[° ATDC\].
    pub ca50_deg: f64,
    /// CA90 \[° ATDC\].
    pub ca90_deg: f64,
    /// Gross indicated mean effective pressure over −180 … +180° \[bar\], if the trace covers
    /// it to within [`IMEP_END_GAP_DEG`] at each end.
    pub imep_gross_bar: Option<f64>,
    /// The angles the gross IMEP was integrated over \[° ATDC\].
    pub imep_window_deg: Option<(f64, f64)>,
    /// The Wiebe function fitted to the burn fraction ([`wiebe_of`]; None when the fit fails,
    /// there is no burn, or it was not asked for: [`analyse`] leaves it None).
    pub wiebe: Option<WiebeFit>,
}

/// Wiebe's burn fraction x_b(θ) = 1 − exp(−a ((θ − θ_s)/Δθ)^(m+1)) for θ > θ_s (Wiebe 1970;
/// Heywood 1988 eq. 9.23) with a = [`WIEBE_A`] (99.9 % burned at θ_s + Δθ), fitted by
/// bounded Levenberg–Marquardt to the measured burn fraction (gross cumulative normalised
/// between its minimum before the peak rate and its maximum after it). Only a/Δθ^(m+1) and
/// m are identified by a curve, so a is fixed, as is usual.
#[derive(Clone, Debug, Serialize)]
pub struct WiebeFit {
    /// Start of combustion θ_s \[° ATDC\].
    pub start_deg: f64,
    /// Duration Δθ \[°\].
    pub duration_deg: f64,
    /// Shape exponent m \[-\].
    pub m: f64,
    /// RMS of the burn-fraction residual \[-\].
    pub rms: f64,
}

/// Wiebe's efficiency parameter: x_b = 0.999 at the end of combustion, a = −ln(0.001).
pub const WIEBE_A: f64 = 6.907755278982137;

/// Wiebe burn fraction at θ \[°\] (see [`WiebeFit`]).
pub fn wiebe_fraction(theta_deg: f64, start_deg: f64, duration_deg: f64, m: f64) -> f64 {
    if theta_deg <= start_deg {
        return 0.0;
    }
    1.0 - (-WIEBE_A * ((theta_deg - start_deg) / duration_deg).powf(m + 1.0)).exp()
}

/// Fit [`WiebeFit`] to the burn fraction `x` at `theta` (increasing, x from 0 to 1), started
/// from the Wiebe through the data's CA10 and CA90 with m = 2; `None` if the data have no
/// rise or the fit fails.
fn fit_wiebe(theta: &[f64], x: &[f64], ca10: f64, ca90: f64) -> Option<WiebeFit> {
    if !(ca10.is_finite() && ca90.is_finite() && ca90 > ca10) || theta.len() < 8 {
        return None;
    }
    let k = |f: f64, m: f64| (-(1.0_f64 - f).ln() / WIEBE_A).powf(1.0 / (m + 1.0));
    let d0 = (ca90 - ca10) / (k(0.9, 2.0) - k(0.1, 2.0));
    let s0 = ca10 - k(0.1, 2.0) * d0;
    let (lo, hi) = (theta[0], theta[theta.len() - 1]);
    let bounds = [(lo - 30.0, ca10), (1.0, 4.0 * (hi - lo)), (0.0, 6.0)];
    let clamp = |v: f64, b: (f64, f64)| v.clamp(b.0, b.1);
    let x0 = [clamp(s0, bounds[0]), clamp(d0, bounds[1]), 2.0];
    let residual = |p: &[f64]| -> Result<Vec<f64>, String> {
        Ok(theta.iter().zip(x).map(|(t, xb)| wiebe_fraction(*t, p[0], p[1], p[2]) - xb).collect())
    };
    let opts = crate::fit::FitOptions { max_iter: 60, fd_step: 1e-4, rel_tol: 1e-10, broyden: false };
    let r = crate::fit::fit_bounded(residual, &x0, &bounds, &opts).ok()?;
    let rms = (r.chi2 / theta.len() as f64).sqrt();
    Some(WiebeFit { start_deg: r.x[0], duration_deg: r.x[1], m: r.x[2], rms })
}

/// Largest gap at either end of −180 … 180° the gross IMEP may leave \[°\].
pub const IMEP_END_GAP_DEG: f64 = 5.0;

/// First-derivative Savitzky–Golay weights w_j = j / Σ j² for j = −k … k (per sample step).
fn sg_weights(k: usize) -> Vec<f64> {
    let kk = k as f64;
    let s2 = kk * (kk + 1.0) * (2.0 * kk + 1.0) / 3.0;
    (-(k as i64)..=k as i64).map(|j| j as f64 / s2).collect()
}

/// Analyse one pressure trace `p_rec_bar` recorded at `theta_rec_deg` (uniform step, ° ATDC)
/// of an engine of geometry `geom` at `speed_rpm`, over IVC … EVO (`window_deg`, ° ATDC, the
/// margins already applied). Errors (a message) when the window, less the derivative filter's
/// half-width, is not inside the recorded angles, or the pressure at IVC is not positive.
pub fn analyse(
    geom: &CrankGeometry,
    speed_rpm: f64,
    window_deg: (f64, f64),
    theta_rec_deg: &[f64],
    p_rec_bar: &[f64],
    opts: &HeatReleaseOptions,
) -> Result<(HeatReleaseTrace, HeatReleaseSummary), String> {
    let n = theta_rec_deg.len();
    if n < 3 || p_rec_bar.len() != n {
        return Err(format!("{n} angles and {} pressures: expected the same number, at least 3", p_rec_bar.len()));
    }
    let h = theta_rec_deg[1] - theta_rec_deg[0];
    if h.is_nan() || h <= 0.0 {
        return Err(format!("crank-angle step {h}°: expected angles increasing in a uniform step"));
    }
    let k = ((opts.derivative_half_width_deg / h).round() as usize).max(1);
    let w = sg_weights(k);
    // Corrected angles and pressures.
    let th: Vec<f64> = theta_rec_deg.iter().map(|t| t + opts.tdc_offset_deg).collect();
    let p: Vec<f64> = p_rec_bar.iter().map(|q| (q - opts.pegging_offset_bar) * 1e5).collect();
    let first = th.iter().position(|t| *t >= window_deg.0 - 1e-9).unwrap_or(n);
    let last = th.iter().rposition(|t| *t <= window_deg.1 + 1e-9).unwrap_or(0);
    if first < k || last + k >= n || last <= first {
        return Err(format!(
            "the window {:.1}…{:.1}° ATDC (with the ±{k}-point derivative filter) is not inside the recorded {:.1}…{:.1}° (after the TDC correction)",
            window_deg.0,
            window_deg.1,
            th[0],
            th[n - 1]
        ));
    }
    let gas = GasModel::diesel();
    let r = gas.r_gas(0.0);
    let v_ivc = geom.volume(th[first].to_radians());
    let (m, p_ivc) = match opts.ivc_state {
        Some(st) => st,
        None => (p[first] * v_ivc / (r * opts.t_ivc_k), p[first]),
    };
    if p_ivc.is_nan() || p_ivc <= 0.0 || m.is_nan() || m <= 0.0 {
        return Err(format!("pressure at IVC {} bar: expected a positive absolute pressure", p_ivc * 1e-5));
    }
    let omega = speed_rpm * std::f64::consts::PI / 30.0;
    let sp = 2.0 * geom.stroke * speed_rpm / 60.0;
    let woschni = Woschni { c2_compression: 0.0, c2_combustion: WOSCHNI_C2_DI, ..Woschni::default() };
    // The reference state is the IVC state the mass came from: for one cycle of a noisy
    // trace, the ensemble's (its own IVC sample can be near zero, which scaled Woschni's
    // combustion term, ∝ (p − p_mot)/p_r, without bound).
    let reference = WoschniReference { v_d_m3: geom.swept_volume(), p_r_pa: p_ivc, t_r_k: opts.t_ivc_k, v_r_m3: v_ivc };
    let rad = std::f64::consts::PI / 180.0;
    let mut tr = HeatReleaseTrace::default();
    for i in first..=last {
        let thr = th[i].to_radians();
        let v = geom.volume(thr);
        let dv = geom.dv_dtheta(thr); // m³/rad
        let dp = (0..=2 * k).map(|j| w[j] * p[i + j - k]).sum::<f64>() / (h * rad); // Pa/rad
        let t = p[i] * v / (m * r);
        // Properties and wall heat at a temperature inside the fits' range: one cycle's
        // sample can be near or below zero pressure (±0.4 bar of sensor noise near BDC in the
        // Yanmar fired file), i.e. T ≤ 0, where γ(T) of the continued fits passes through
        // 1 and 1/(γ − 1) through infinity. The ensemble's T never leaves the range.
        let t_prop = t.clamp(T_MIN_INVERSION, T_MAX_INVERSION);
        let g = gas.gamma(t_prop, 0.0);
        let net = (g / (g - 1.0) * p[i] * dv + v * dp / (g - 1.0)) * rad;
        let wall = match &opts.wall {
            Some(ht) => {
                let phase = match opts.combustion_start_deg {
                    Some(s) if th[i] >= s => WoschniPhase::CombustionExpansion,
                    _ => WoschniPhase::Compression,
                };
                let p_mot = woschni.motored_pressure(p_ivc, v_ivc, v);
                let hc = woschni.h(phase, geom.bore, p[i].max(0.0), t_prop, sp, p_mot, &reference);
                hc * heat_transfer_area(geom, v) * ht.scale * (t_prop - ht.t_wall_k) / omega * rad
            }
            None => 0.0,
        };
        tr.theta_deg.push(th[i]);
        tr.p_bar.push(p[i] * 1e-5);
        tr.volume_m3.push(v);
        tr.t_k.push(t);
        tr.gamma.push(g);
        tr.net_j_per_deg.push(net);
        tr.wall_j_per_deg.push(wall);
        tr.gross_j_per_deg.push(net + wall);
    }
    let cum = |rate: &[f64]| {
        let mut c = vec![0.0; rate.len()];
        for j in 1..rate.len() {
            c[j] = c[j - 1] + 0.5 * (rate[j] + rate[j - 1]) * h;
        }
        c
    };
    tr.net_cum_j = cum(&tr.net_j_per_deg);
    tr.gross_cum_j = cum(&tr.gross_j_per_deg);
    let wall_cum = cum(&tr.wall_j_per_deg);
    let last_of = |v: &[f64]| v.last().copied().unwrap_or(0.0);
    let (ipk, mut i_lo, mut i_hi) = burn_bounds(&tr);
    if let Some(bounds) = opts.burn_bounds_deg {
        (i_lo, i_hi) = bound_indices(&tr, bounds);
    }
    let g = &tr.gross_cum_j;
    let burn = g[i_hi] - g[i_lo];
    let crossing = |f: f64| {
        let target = g[i_lo] + f * burn;
        (i_lo..i_hi)
            .find(|&j| g[j + 1] >= target)
            .map(|j| {
                let s = if g[j + 1] > g[j] { (target - g[j]) / (g[j + 1] - g[j]) } else { 0.0 };
                tr.theta_deg[j] + s * h
            })
            .unwrap_or(f64::NAN)
    };
    // Gross IMEP: ∫ p dV over −180 … 180° (trapezoidal in V) / V_d. A trace shifted by the TDC
    // correction may start or end up to IMEP_END_GAP_DEG inside ±180°; dV/dθ = 0 at BDC, so
    // the missing ends hold ∫ p dV ≈ p_BDC V''(BDC) δ³/6, under 0.1 % of V_d·bar at 5°.
    let imep_gross = {
        let lo = th.iter().position(|t| *t >= -180.0 - 1e-9);
        let hi = th.iter().rposition(|t| *t <= 180.0 + 1e-9);
        match (lo, hi) {
            (Some(a), Some(b)) if th[a] <= -180.0 + IMEP_END_GAP_DEG && th[b] >= 180.0 - IMEP_END_GAP_DEG => {
                let work: f64 = (a..b)
                    .map(|j| {
                        let (v0, v1) = (geom.volume(th[j].to_radians()), geom.volume(th[j + 1].to_radians()));
                        0.5 * (p[j] + p[j + 1]) * (v1 - v0)
                    })
                    .sum();
                Some((work / geom.swept_volume() * 1e-5, (th[a], th[b])))
            }
            _ => None,
        }
    };
    let summary = HeatReleaseSummary {
        window_deg: (th[first], th[last]),
        trapped_mass_kg: m,
        p_ivc_bar: p_ivc * 1e-5,
        net_j: last_of(&tr.net_cum_j),
        wall_j: last_of(&wall_cum),
        gross_j: last_of(&tr.gross_cum_j),
        burn_j: burn,
        burn_bounds_deg: (tr.theta_deg[i_lo], tr.theta_deg[i_hi]),
        max_abs_gross_cum_j: g.iter().fold(0.0_f64, |a, x| a.max(x.abs())),
        peak_rate_j_per_deg: tr.gross_j_per_deg[ipk],
        peak_rate_deg: tr.theta_deg[ipk],
        ca10_deg: crossing(0.1),
        ca50_deg: crossing(0.5),
        ca90_deg: crossing(0.9),
        imep_gross_bar: imep_gross.map(|x| x.0),
        imep_window_deg: imep_gross.map(|x| x.1),
        wiebe: None,
    };
    Ok((tr, summary))
}

/// Index of the peak gross rate, and the burn's bounds: the minimum of the gross cumulative
/// before the peak and its maximum after it.
fn burn_bounds(tr: &HeatReleaseTrace) -> (usize, usize, usize) {
    let r = &tr.gross_j_per_deg;
    let g = &tr.gross_cum_j;
    let ipk = (0..r.len()).fold(0, |b, j| if r[j] > r[b] { j } else { b });
    let i_lo = (0..=ipk).fold(0, |b, j| if g[j] < g[b] { j } else { b });
    let i_hi = (ipk..g.len()).fold(ipk, |b, j| if g[j] > g[b] { j } else { b });
    (ipk, i_lo, i_hi)
}

/// Indices of the samples of `tr` nearest the angles `bounds` \[° ATDC\] (the cycles of a
/// file share the ensemble's grid, so a summary's `burn_bounds_deg` are sample angles).
fn bound_indices(tr: &HeatReleaseTrace, bounds: (f64, f64)) -> (usize, usize) {
    let nearest = |x: f64| {
        (0..tr.theta_deg.len())
            .min_by(|&i, &j| (tr.theta_deg[i] - x).abs().total_cmp(&(tr.theta_deg[j] - x).abs()))
            .unwrap_or(0)
    };
    (nearest(bounds.0), nearest(bounds.1))
}

/// The [`WiebeFit`] of an analysed trace `tr` with its summary `s` (None without a burn).
/// Kept out of [`analyse`] so that the cycle-by-cycle analysis does not fit 60 curves
/// nobody reads.
pub fn wiebe_of(tr: &HeatReleaseTrace, s: &HeatReleaseSummary) -> Option<WiebeFit> {
    if tr.gross_cum_j.is_empty() || s.burn_j.is_nan() || s.burn_j <= 0.0 {
        return None;
    }
    let (i_lo, i_hi) = bound_indices(tr, s.burn_bounds_deg);
    let g = &tr.gross_cum_j;
    let xb: Vec<f64> = (i_lo..=i_hi).map(|j| (g[j] - g[i_lo]) / s.burn_j).collect();
    fit_wiebe(&tr.theta_deg[i_lo..=i_hi], &xb, s.ca10_deg, s.ca90_deg)
}

/// A whole analysis as `dieselsim heat-release` runs it: the inputs used and the results.
#[derive(Clone, Debug, Serialize)]
pub struct HeatReleaseReport {
    /// Model file.
    pub model_file: String,
    /// Measured file.
    pub measured_file: String,
    /// Cycles averaged (the ensemble mean is analysed).
    pub n_cycles: usize,
    /// Whether the sidecar calls the trace motored.
    pub motored: bool,
    /// Speed \[rpm\] (sidecar).
    pub speed_rpm: f64,
    /// Temperature at IVC \[K\] (the model's estimate).
    pub t_ivc_k: f64,
    /// Wall temperature \[K\].
    pub t_wall_k: f64,
    /// Where the wall temperature comes from.
    pub t_wall_source: String,
    /// Corrections applied: TDC offset \[°\] and pegging offset \[bar\], and where they come from.
    pub tdc_offset_deg: f64,
    /// Pegging offset \[bar\].
    pub pegging_offset_bar: f64,
    /// Where the corrections come from.
    pub corrections_source: String,
    /// Compression ratio used (the model's, plus its `effective_compression_ratio`).
    pub compression_ratio: f64,
    /// Woschni multiplier used (the model's `heat_transfer_scale`).
    pub heat_transfer_scale: f64,
    /// Start of Woschni's combustion term \[° ATDC\] (sidecar injection angle).
    pub combustion_start_deg: Option<f64>,
    /// Derivative filter half-width \[°\].
    pub derivative_half_width_deg: f64,
    /// Fuel energy supplied per cycle \[J\] (sidecar fuels).
    pub fuel_energy_j: Option<f64>,
    /// burn_j / fuel energy \[-\].
    pub burn_over_fuel_energy: Option<f64>,
    /// The results (of the ensemble mean).
    pub summary: HeatReleaseSummary,
    /// Cycle by cycle: the same analysis of every cycle on its own.
    pub cycles: CycleStatistics,
}

/// One cycle analysed on its own.
#[derive(Clone, Debug, Serialize)]
pub struct CycleResult {
    /// Cycle number as in the file.
    pub cycle: u32,
    /// Gross IMEP \[bar\] (None if the trace does not cover −180 … 180°).
    pub imep_gross_bar: Option<f64>,
    /// Burn \[J\].
    pub burn_j: f64,
    /// CA50 \[° ATDC\].
    pub ca50_deg: f64,
    /// Peak pressure in the window \[bar\].
    pub p_max_bar: f64,
}

/// Cycle-to-cycle variation: each cycle of the file analysed on its own.
#[derive(Clone, Debug, Serialize)]
pub struct CycleStatistics {
    /// Each cycle's numbers.
    pub per_cycle: Vec<CycleResult>,
    /// Mean and coefficient of variation (σ/mean, per cent) of the gross IMEP.
    pub imep_mean_bar: Option<f64>,
    /// COV of the gross IMEP \[%\].
    pub imep_cov_pct: Option<f64>,
    /// Standard deviation of CA50 over the cycles \[°\].
    pub ca50_std_deg: f64,
    /// Standard deviation of the peak pressure \[bar\].
    pub p_max_std_bar: f64,
}

/// Mean and sample standard deviation (n − 1) of finite values (NaN if fewer than 2).
fn mean_std(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let x: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    if x.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (m, (x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt())
}

/// Analyse every cycle of `d` on its own with the options of the ensemble analysis and the
/// ensemble's IVC state `ivc` (trapped mass \[kg\], pressure \[Pa\]): a cycle's own pressure at
/// IVC is one sample, and in the Yanmar fired file single samples near BDC scatter by
/// ±0.4 bar (one cycle's pegging-corrected IVC pressure is negative); and with the
/// ensemble's burn bounds \[° ATDC\], between which each cycle's burn and CA50 are read.
fn cycle_statistics(
    d: &super::PressureData,
    geom: &CrankGeometry,
    speed_rpm: f64,
    window: (f64, f64),
    opts: &HeatReleaseOptions,
    ivc: (f64, f64),
    burn_bounds: (f64, f64),
) -> Result<CycleStatistics, String> {
    let opts = HeatReleaseOptions { ivc_state: Some(ivc), burn_bounds_deg: Some(burn_bounds), ..opts.clone() };
    let opts = &opts;
    let mut per_cycle = Vec::new();
    for (id, p) in d.cycle_ids.iter().zip(&d.p_bar) {
        let (tr, s) =
            analyse(geom, speed_rpm, window, &d.crank_deg, p, opts).map_err(|e| format!("cycle {id}: {e}"))?;
        let pk = tr.p_bar.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        per_cycle.push(CycleResult {
            cycle: *id,
            imep_gross_bar: s.imep_gross_bar,
            burn_j: s.burn_j,
            ca50_deg: s.ca50_deg,
            p_max_bar: pk,
        });
    }
    let (im, isd) = mean_std(per_cycle.iter().filter_map(|c| c.imep_gross_bar));
    let (_, ca50_std_deg) = mean_std(per_cycle.iter().map(|c| c.ca50_deg));
    let (_, p_max_std_bar) = mean_std(per_cycle.iter().map(|c| c.p_max_bar));
    Ok(CycleStatistics {
        per_cycle,
        imep_mean_bar: im.is_finite().then_some(im),
        imep_cov_pct: (im.is_finite() && im != 0.0).then(|| 100.0 * isd / im.abs()),
        ca50_std_deg,
        p_max_std_bar,
    })
}

/// Corrections given on the command line (each overrides the model's mechanism block).
#[derive(Clone, Copy, Debug, Default)]
pub struct Overrides {
    /// TDC offset \[°\].
    pub tdc_offset_deg: Option<f64>,
    /// Pegging offset \[bar\].
    pub pegging_offset_bar: Option<f64>,
    /// Derivative filter half-width \[°\].
    pub derivative_half_width_deg: Option<f64>,
}

/// `dieselsim heat-release`: analyse the ensemble mean of `measured` (pressure-only CSV and
/// sidecar) with the geometry, IVC temperature and wall heat transfer of the pressure model
/// `model`, its measurement mechanisms (`pressure_tdc_offset`, `pressure_pegging_offset`, as
/// an extended model of `diagnose` carries them) and engine mechanisms
/// (`effective_compression_ratio`, `heat_transfer_scale`) applied unless overridden; write
/// `heat_release.csv`, `heat_release.json` and the figure `heat_release.svg`/`.png` to `out`.
/// Returns the summary text.
pub fn run_cli(
    model: &std::path::Path,
    measured: &std::path::Path,
    ov: Overrides,
    out: &std::path::Path,
) -> Result<String, String> {
    use super::model::MechValues;
    let m = super::model::load_pressure_model(model).map_err(|e| e.to_string())?;
    let d = super::load::load_pressure_csv(measured).map_err(|e| e.to_string())?;
    if m.mechanisms.blowby.is_some_and(|b| b.area_mm2 > 0.0) {
        return Err(format!(
            "{}: mechanisms.blowby is on, but the single-zone analysis has no blowby term: remove it (the trapped mass would be wrong)",
            model.display()
        ));
    }
    let c = m.conditions(&d.inputs);
    let v: MechValues = m.mechanisms.values();
    let case = m.closed_case(&c, &v);
    let from_model = m.mechanisms.pressure_tdc_offset.is_some() || m.mechanisms.pressure_pegging_offset.is_some();
    let corrections_source = match (ov.tdc_offset_deg.is_some() || ov.pegging_offset_bar.is_some(), from_model) {
        (true, _) => "command line (where given), else the model's mechanisms".to_string(),
        (false, true) => "the model's mechanisms (pressure_tdc_offset, pressure_pegging_offset)".to_string(),
        (false, false) => "none".to_string(),
    };
    let opts = HeatReleaseOptions {
        t_ivc_k: c.t_ivc_k,
        wall: case.heat.clone(),
        combustion_start_deg: d.inputs.injection_deg_atdc,
        tdc_offset_deg: ov.tdc_offset_deg.unwrap_or(v.0[3]),
        pegging_offset_bar: ov.pegging_offset_bar.unwrap_or(v.0[4]),
        derivative_half_width_deg: ov.derivative_half_width_deg.unwrap_or(1.0),
        ivc_state: None,
        burn_bounds_deg: None,
    };
    for (flag, x, lo, hi) in [
        ("--tdc-offset-deg", opts.tdc_offset_deg, -10.0, 10.0),
        ("--pegging-offset-bar", opts.pegging_offset_bar, -5.0, 5.0),
        ("--smooth-deg", opts.derivative_half_width_deg, 0.0, 10.0),
    ] {
        if !(x.is_finite() && x >= lo && x <= hi) || (flag == "--smooth-deg" && x <= 0.0) {
            return Err(format!("{flag}: {} is out of range: expected {lo} to {hi}", crate::error::Num(x)));
        }
    }
    let mean = d.ensemble_mean();
    let (tr, mut summary) = analyse(&case.geom, c.speed_rpm, m.window_deg(), &d.crank_deg, &mean, &opts)
        .map_err(|e| format!("{}: {e}", measured.display()))?;
    summary.wiebe = wiebe_of(&tr, &summary);
    let fuel = d.inputs.fuel_energy_per_cycle_j();
    let ivc = (summary.trapped_mass_kg, summary.p_ivc_bar * 1e5);
    let cycles = cycle_statistics(&d, &case.geom, c.speed_rpm, m.window_deg(), &opts, ivc, summary.burn_bounds_deg)
        .map_err(|e| format!("{}: {e}", measured.display()))?;
    let report = HeatReleaseReport {
        model_file: model.display().to_string(),
        measured_file: measured.display().to_string(),
        n_cycles: d.n_cycles(),
        motored: d.inputs.motored,
        speed_rpm: c.speed_rpm,
        t_ivc_k: c.t_ivc_k,
        t_wall_k: c.t_wall_k,
        t_wall_source: c.t_wall_source.clone(),
        tdc_offset_deg: opts.tdc_offset_deg,
        pegging_offset_bar: opts.pegging_offset_bar,
        corrections_source,
        compression_ratio: 1.0 + case.geom.swept_volume() / case.geom.v_clearance,
        heat_transfer_scale: v.0[0],
        combustion_start_deg: opts.combustion_start_deg,
        derivative_half_width_deg: opts.derivative_half_width_deg,
        fuel_energy_j: fuel,
        burn_over_fuel_energy: fuel.map(|f| summary.burn_j / f),
        summary,
        cycles,
    };
    write_outputs(&tr, &report, out)?;
    let fig = crate::figures::heat_release::HeatReleaseFigure {
        title: format!(
            "apparent heat release: {} ({} cycles), TDC {:+.2}°, pegging {:+.3} bar",
            measured.file_name().map_or(report.measured_file.clone(), |n| n.to_string_lossy().into_owned()),
            report.n_cycles,
            report.tdc_offset_deg,
            report.pegging_offset_bar
        ),
        trace: tr,
        summary: report.summary.clone(),
        fired: !report.motored,
    };
    crate::figures::write_figure(&fig, out, "heat_release").map_err(|e| e.to_string())?;
    Ok(summary_text(&report, out))
}

fn write_outputs(tr: &HeatReleaseTrace, r: &HeatReleaseReport, out: &std::path::Path) -> Result<(), String> {
    let io = |p: &std::path::Path, e: std::io::Error| format!("{}: cannot write: {e}", p.display());
    let p = out.join("heat_release.csv");
    let mut w = csv::Writer::from_path(&p).map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    w.write_record([
        "crank_deg",
        "p_bar",
        "volume_m3",
        "t_k",
        "gamma",
        "net_j_per_deg",
        "wall_j_per_deg",
        "gross_j_per_deg",
        "net_cum_j",
        "gross_cum_j",
    ])
    .map_err(|e| e.to_string())?;
    for i in 0..tr.theta_deg.len() {
        w.serialize((
            tr.theta_deg[i],
            tr.p_bar[i],
            tr.volume_m3[i],
            tr.t_k[i],
            tr.gamma[i],
            tr.net_j_per_deg[i],
            tr.wall_j_per_deg[i],
            tr.gross_j_per_deg[i],
            tr.net_cum_j[i],
            tr.gross_cum_j[i],
        ))
        .map_err(|e| e.to_string())?;
    }
    w.flush().map_err(|e| io(&p, e))?;
    let p = out.join("heat_release.json");
    let text = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
    std::fs::write(&p, text + "\n").map_err(|e| io(&p, e))
}

/// The command line's summary of a report.
pub fn summary_text(r: &HeatReleaseReport, out: &std::path::Path) -> String {
    let s = &r.summary;
    let mut t = format!(
        "heat release: {} ({} cycles, {}), {} at {:.1} rpm\n",
        r.measured_file,
        r.n_cycles,
        if r.motored { "motored" } else { "fired" },
        r.model_file,
        r.speed_rpm
    );
    t += &format!(
        "  corrections: TDC {:+.3}°, pegging {:+.3} bar ({}); CR {:.3}, Woschni × {:.3}, T_IVC {:.0} K, wall {:.0} K ({})\n",
        r.tdc_offset_deg,
        r.pegging_offset_bar,
        r.corrections_source,
        r.compression_ratio,
        r.heat_transfer_scale,
        r.t_ivc_k,
        r.t_wall_k,
        r.t_wall_source
    );
    t += &format!(
        "  window {:.1}…{:.1}° ATDC, trapped mass {:.1} mg; net {:.1} J, wall {:.1} J, gross {:.1} J (largest |gross cumulative| {:.1} J)\n",
        s.window_deg.0,
        s.window_deg.1,
        s.trapped_mass_kg * 1e6,
        s.net_j,
        s.wall_j,
        s.gross_j,
        s.max_abs_gross_cum_j
    );
    if !r.motored {
        t += &format!(
            "  burn {:.1} J; peak rate {:.2} J/° at {:.1}°; CA10 {:.2}°, CA50 {:.2}°, CA90 {:.2}° ATDC\n",
            s.burn_j, s.peak_rate_j_per_deg, s.peak_rate_deg, s.ca10_deg, s.ca50_deg, s.ca90_deg
        );
    }
    if let (false, Some(w)) = (r.motored, &s.wiebe) {
        t += &format!(
            "  Wiebe fit (a = {WIEBE_A:.3}): start {:.2}° ATDC, duration {:.2}°, m {:.3}; RMS of the burn fraction {:.4}\n",
            w.start_deg, w.duration_deg, w.m, w.rms
        );
    }
    if let (Some(i), Some(w)) = (s.imep_gross_bar, s.imep_window_deg) {
        t += &format!("  gross IMEP {i:.3} bar (p dV over {:.1}…{:.1}°)\n", w.0, w.1);
    }
    let cs = &r.cycles;
    if let (false, Some(m), Some(cov)) = (r.motored, cs.imep_mean_bar, cs.imep_cov_pct) {
        t += &format!(
            "  cycle by cycle ({} cycles): gross IMEP {m:.3} bar, COV {cov:.2} %; σ of CA50 {:.2}°, of the peak pressure {:.3} bar\n",
            cs.per_cycle.len(),
            cs.ca50_std_deg,
            cs.p_max_std_bar
        );
    }
    if let (Some(f), Some(c)) = (r.fuel_energy_j, r.burn_over_fuel_energy) {
        t += &format!("  fuel energy supplied {f:.1} J per cycle: burn / fuel energy {c:.3}\n");
    }
    t += &format!("wrote {}/heat_release.csv, heat_release.json, heat_release.svg and heat_release.png", out.display());
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pressure::closed::{ClosedMotoredCase, ClosedMotoredSolution, solve_closed_motored};

    fn yanmar() -> CrankGeometry {
        CrankGeometry::new(0.086, 0.075, 0.118, 21.2)
    }

    #[test]
    fn savitzky_golay_weights_differentiate_a_parabola_exactly() {
        for k in 1..6 {
            let w = sg_weights(k);
            let f = |x: f64| 3.0 + 2.0 * x - 0.7 * x * x;
            let x0 = 0.4;
            let h = 0.2;
            let d: f64 = (0..=2 * k).map(|j| w[j] * f(x0 + (j as f64 - k as f64) * h)).sum::<f64>() / h;
            assert!((d - (2.0 - 1.4 * x0)).abs() < 1e-12, "k {k}: {d}");
        }
    }

    /// The closed-cycle model's motored trace of the Yanmar's geometry (IVC −122°, EVO 144°,
    /// 1800 rpm, 1 bar and 320 K at IVC, Woschni to a 400 K wall), sampled every 0.2°: the
    /// geometry, the heat transfer, the angles and the solution.
    fn model_motored_trace() -> (CrankGeometry, MotoredHeatTransfer, Vec<f64>, ClosedMotoredSolution) {
        let geom = yanmar();
        let ht = MotoredHeatTransfer { t_wall_k: 400.0, scale: 1.0 };
        let case = ClosedMotoredCase {
            geom: geom.clone(),
            ivc_deg: -122.0,
            evo_deg: 144.0,
            speed_rpm: 1800.0,
            p_ivc_pa: 1.0e5,
            t_ivc_k: 320.0,
            heat: Some(ht.clone()),
            blowby_cda_m2: 0.0,
            p_crankcase_pa: 1.0e5,
        };
        let angles: Vec<f64> = (0..=1330).map(|i| -122.0 + 0.2 * i as f64).collect();
        let s = solve_closed_motored(&case, &angles, 1e-10).unwrap();
        (geom, ht, angles, s)
    }

    /// The analysis of the closed-cycle model's own motored trace (same gas, same Woschni)
    /// returns its wall heat: gross release ≈ 0 while the wall takes tens of joules.
    #[test]
    fn analysing_the_models_motored_trace_returns_its_own_wall_heat() {
        let (geom, ht, angles, s) = model_motored_trace();
        let p_bar: Vec<f64> = s.p_pa.iter().map(|p| p * 1e-5).collect();
        // The window starts 2° after IVC (room for the derivative filter), where the model's
        // temperature fixes the same trapped mass.
        let i0 = angles.iter().position(|a| (*a + 120.0).abs() < 1e-9).unwrap();
        let i_end = angles.iter().position(|a| (*a - 139.0).abs() < 1e-9).unwrap();
        let opts = HeatReleaseOptions { t_ivc_k: s.t_k[i0], wall: Some(ht), ..HeatReleaseOptions::default() };
        let (tr, sum) = analyse(&geom, 1800.0, (-120.0, 139.0), &angles, &p_bar, &opts).unwrap();
        let q_wall_model = s.q_wall_j[i_end] - s.q_wall_j[i0];
        println!(
            "motored model trace: wall {:.3} J (model {q_wall_model:.3} J), net {:.3} J, gross {:.4} J, max |gross cum| {:.4} J",
            sum.wall_j, sum.net_j, sum.gross_j, sum.max_abs_gross_cum_j
        );
        assert!(q_wall_model > 5.0, "the case must lose heat: {q_wall_model}");
        assert!((sum.wall_j - q_wall_model).abs() < 1e-3 * q_wall_model, "{} vs {q_wall_model}", sum.wall_j);
        // What is left is the derivative filter's bias near TDC (its error grows as the
        // half-width squared): 1.1 % of the wall heat at the default ±1°, 0.2 % at ±0.4°.
        assert!(sum.gross_j.abs() < 1e-3 * q_wall_model, "{}", sum.gross_j);
        assert!(sum.max_abs_gross_cum_j < 0.02 * q_wall_model, "{}", sum.max_abs_gross_cum_j);
        let narrow = HeatReleaseOptions { derivative_half_width_deg: 0.4, ..opts.clone() };
        let (_, sn) = analyse(&geom, 1800.0, (-120.0, 139.0), &angles, &p_bar, &narrow).unwrap();
        println!("±0.4° filter: max |gross cum| {:.4} J", sn.max_abs_gross_cum_j);
        assert!(sn.max_abs_gross_cum_j < 0.25 * sum.max_abs_gross_cum_j, "{}", sn.max_abs_gross_cum_j);
        assert!((sum.trapped_mass_kg - s.mass_ivc_kg).abs() < 1e-12 * s.mass_ivc_kg);
        assert_eq!(tr.theta_deg.len(), tr.gross_cum_j.len());
    }

    /// One cycle of a noisy file analysed with the ensemble's IVC state (as the cycle-by-cycle
    /// statistics do): a sample at zero pressure in its compression (T = pV/(mR) = 0 there)
    /// moves the model trace's release by a bounded amount. The properties are taken inside the
    /// fits' range and Woschni's reference from the IVC state; before, γ(0 K) of the continued
    /// fits made such a cycle release about 1e12 J.
    #[test]
    fn a_zero_pressure_sample_in_one_cycle_gives_a_bounded_release() {
        let (geom, ht, angles, s) = model_motored_trace();
        let clean: Vec<f64> = s.p_pa.iter().map(|p| p * 1e-5).collect();
        let i0 = angles.iter().position(|a| (*a + 120.0).abs() < 1e-9).unwrap();
        let opts = HeatReleaseOptions {
            t_ivc_k: s.t_k[i0],
            wall: Some(ht),
            combustion_start_deg: Some(-10.0),
            ..HeatReleaseOptions::default()
        };
        let (_, base) = analyse(&geom, 1800.0, (-120.0, 139.0), &angles, &clean, &opts).unwrap();
        // The ensemble's IVC state, and a cycle whose first window sample (the IVC sample a
        // cycle's own analysis would take its reference from) and one more read 0 bar.
        let ivc = (base.trapped_mass_kg, base.p_ivc_bar * 1e5);
        let one = HeatReleaseOptions { ivc_state: Some(ivc), ..opts.clone() };
        let mut noisy = clean.clone();
        let i_mid = angles.iter().position(|a| (*a + 90.0).abs() < 1e-9).unwrap();
        noisy[i0] = 0.0;
        noisy[i_mid] = 0.0;
        let (tr, sum) = analyse(&geom, 1800.0, (-120.0, 139.0), &angles, &noisy, &one).unwrap();
        println!("zero samples: gross {:.3} J (clean {:.3} J), burn {:.3} J", sum.gross_j, base.gross_j, sum.burn_j);
        assert!(tr.gamma.iter().all(|g| *g > 1.2 && *g < 1.45), "γ left the gas's range");
        // Mid-window, a 1 bar dip is V Δp/(γ − 1) in and out again within the derivative
        // filter's ±1° (its weights sum to zero) plus the p dV of one sample, under 1 J; at
        // the window's first sample only the second half is inside: at most half of
        // V_IVC Δp/(γ − 1) ≈ 4e-4 m³ · 1e5 Pa / 0.4 = 100 J.
        assert!((sum.gross_j - base.gross_j).abs() < 50.0, "{} vs {}", sum.gross_j, base.gross_j);
        assert!(sum.max_abs_gross_cum_j < 200.0, "{}", sum.max_abs_gross_cum_j);
    }

    /// A trace made by integrating the same first law forward with a prescribed Wiebe release
    /// (adiabatic, RK4 at 0.01°, sampled every 0.2°): the analysis recovers its total and its
    /// CA10/50/90.
    #[test]
    fn a_prescribed_wiebe_release_is_recovered() {
        let geom = yanmar();
        let gas = GasModel::diesel();
        let r = gas.r_gas(0.0);
        let (q_tot, soc, dur, a, mw) = (600.0, -5.0, 50.0, 5.0, 2.0);
        let xb = |th: f64| {
            if th <= soc { 0.0 } else { 1.0 - (-a * ((th - soc) / dur).powf(mw + 1.0)).exp() }
        };
        let dq = |th: f64| (xb(th + 1e-4) - xb(th - 1e-4)) / 2e-4 * q_tot; // J/°
        let (t_ivc, p_ivc) = (320.0, 1.0e5);
        let v0 = geom.volume((-122.0_f64).to_radians());
        let m = p_ivc * v0 / (r * t_ivc);
        // dp/dθ [Pa/°] from the first law with γ(T), T = pV/(mR).
        let rhs = |th: f64, p: f64| {
            let thr = th.to_radians();
            let v = geom.volume(thr);
            let dv = geom.dv_dtheta(thr) * std::f64::consts::PI / 180.0;
            let g = gas.gamma(p * v / (m * r), 0.0);
            ((g - 1.0) * dq(th) - g * p * dv) / v
        };
        let (mut th, mut p, hh) = (-122.0, p_ivc, 0.01);
        let mut angles = Vec::new();
        let mut pres = Vec::new();
        for step in 0..=(272.0_f64 / hh).round() as usize {
            if step % 20 == 0 {
                angles.push(th);
                pres.push(p * 1e-5);
            }
            let k1 = rhs(th, p);
            let k2 = rhs(th + 0.5 * hh, p + 0.5 * hh * k1);
            let k3 = rhs(th + 0.5 * hh, p + 0.5 * hh * k2);
            let k4 = rhs(th + hh, p + hh * k3);
            p += hh / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            th = -122.0 + (step + 1) as f64 * hh;
        }
        // The window starts 2° after the first sample (room for the filter); the analysis's
        // trapped mass is the forward one when T there is the forward T.
        let i0 = angles.iter().position(|t| (*t + 120.0).abs() < 1e-6).unwrap();
        let t0 = pres[i0] * 1e5 * geom.volume((-120.0_f64).to_radians()) / (m * r);
        let opts = HeatReleaseOptions {
            t_ivc_k: t0,
            wall: None,
            derivative_half_width_deg: 0.4,
            ..HeatReleaseOptions::default()
        };
        let (tr, s) = analyse(&geom, 1800.0, (-120.0, 139.0), &angles, &pres, &opts).unwrap();
        let ca = |f: f64| soc + dur * (-(1.0 - f).ln() / a).powf(1.0 / (mw + 1.0));
        println!(
            "Wiebe: burn {:.3} J (600), CA10 {:.3} ({:.3}), CA50 {:.3} ({:.3}), CA90 {:.3} ({:.3})",
            s.burn_j,
            s.ca10_deg,
            ca(0.1),
            s.ca50_deg,
            ca(0.5),
            s.ca90_deg,
            ca(0.9)
        );
        assert!((s.burn_j - q_tot).abs() < 0.005 * q_tot, "{}", s.burn_j);
        // The fit recovers the start, the shape and the identified a/Δθ^(m+1): with a fixed
        // at 6.908 instead of the trace's 5, Δθ = 50 (6.908/5)^(1/3) = 55.74°.
        let w = wiebe_of(&tr, &s).expect("a fit");
        let d_eq = dur * (WIEBE_A / a).powf(1.0 / (mw + 1.0));
        println!(
            "Wiebe fit: start {:.4}, duration {:.4} ({d_eq:.4}), m {:.4}, rms {:.2e}",
            w.start_deg, w.duration_deg, w.m, w.rms
        );
        assert!((w.start_deg - soc).abs() < 0.1 && (w.m - mw).abs() < 0.02, "{w:?}");
        assert!((w.duration_deg - d_eq).abs() < 0.2 && w.rms < 2e-3, "{w:?}");
        for (got, f) in [(s.ca10_deg, 0.1), (s.ca50_deg, 0.5), (s.ca90_deg, 0.9)] {
            assert!((got - ca(f)).abs() < 0.1, "CA{}: {got} vs {}", f * 100.0, ca(f));
        }
    }

    #[test]
    fn a_tdc_offset_moves_the_analysis_by_the_offset_and_a_window_outside_the_data_is_an_error() {
        let geom = yanmar();
        let angles: Vec<f64> = (0..1500).map(|i| -140.0 + 0.2 * i as f64).collect();
        let p: Vec<f64> = angles
            .iter()
            .map(|t| 1.0 * (geom.volume((-140.0_f64).to_radians()) / geom.volume(t.to_radians())).powf(1.35))
            .collect();
        let base = HeatReleaseOptions { wall: None, ..HeatReleaseOptions::default() };
        let shifted = HeatReleaseOptions { tdc_offset_deg: 1.0, ..base.clone() };
        let (_, a) = analyse(&geom, 1800.0, (-117.0, 139.0), &angles, &p, &base).unwrap();
        let (_, b) = analyse(&geom, 1800.0, (-117.0, 139.0), &angles, &p, &shifted).unwrap();
        // Polytropic n = 1.35 below air's γ: heat leaves the gas on compression, returns on
        // expansion. A 1° phasing error changes the apparent release.
        assert!(a.max_abs_gross_cum_j > 0.0 && (a.net_j - b.net_j).abs() > 0.1, "{} {}", a.net_j, b.net_j);
        assert!((b.window_deg.0 - (-117.0)).abs() < 0.2 + 1e-9);
        let e = analyse(&geom, 1800.0, (-150.0, 139.0), &angles, &p, &base).unwrap_err();
        assert!(e.contains("not inside the recorded"), "{e}");
    }
}
