//! The compressor: its map file (speed lines of corrected flow, pressure ratio and
//! efficiency), the evaluable model with β-line inversion and surge/choke/speed
//! extrapolation, and the outlet temperature and power (physics.md §9.1–9.2).

use serde::{Deserialize, Serialize};

use std::path::Path;

use super::extrapolation::bump;
use super::map_file::{Issues, parse_json, read_file};
use super::pchip::{Pchip, locate, pchip_local};
use super::*;
use crate::scalar::{Dual64, Scalar, c, is_real, smoothstep};

// ---------------------------------------------------------------------------------------
// Compressor map: JSON image and validation
// ---------------------------------------------------------------------------------------

/// One measured (or synthetic) point of a compressor speed line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressorMapPoint {
    /// Corrected mass flow ṁ √(T01/T_ref)/(p01/p_ref) \[kg/s\].
    pub mdot_corr_kg_s: f64,
    /// Total-to-total pressure ratio p02/p01 \[-\].
    pub pr: f64,
    /// Total-to-total isentropic efficiency \[-\].
    pub eta: f64,
}

/// One compressor speed line, points ordered from surge (lowest flow, highest PR) to choke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressorSpeedLine {
    /// Corrected speed N √(T_ref/T01) \[rpm\].
    pub n_corr_rpm: f64,
    /// Points, surge → choke.
    pub points: Vec<CompressorMapPoint>,
}

/// Compressor map file (`models/maps/*_compressor.json`), schema version 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressorMap {
    /// Must be 1.
    pub schema_version: u32,
    /// Short name.
    pub name: String,
    /// Where the numbers come from.
    pub source: String,
    /// Reference temperature of the corrected quantities \[K\].
    #[serde(rename = "t_ref_K")]
    pub t_ref_k: f64,
    /// Reference pressure of the corrected quantities \[bar\].
    pub p_ref_bar: f64,
    /// Speed lines, by increasing corrected speed.
    pub speed_lines: Vec<CompressorSpeedLine>,
}

const COMP_WHAT: &str = "compressor map";

impl CompressorMap {
    /// Parses a compressor map from JSON text and validates it
    /// ([`CompressorMap::validate`]). Parse errors name the JSON path.
    pub fn from_json_str(s: &str) -> Result<Self, MapError> {
        let map: Self = parse_json(s, COMP_WHAT)?;
        map.validate()?;
        Ok(map)
    }

    /// Reads, parses and validates a compressor map file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, MapError> {
        Self::from_json_str(&read_file(path.as_ref())?)
    }

    /// Checks the map and reports all problems at once: schema version, positive finite
    /// references, ≥ 2 speed lines with finite positive, strictly increasing speeds,
    /// ≥ 3 points per line, finite positive flow and PR, 0 < η ≤ 1, flow strictly
    /// increasing and PR strictly decreasing along each line, surge PR and choke flow
    /// increasing with speed.
    pub fn validate(&self) -> Result<(), MapError> {
        let mut is = Issues::default();
        if self.schema_version != 1 {
            is.push("schema_version", format!("{} is not supported (expected 1)", self.schema_version));
        }
        is.within("t_ref_K", self.t_ref_k, 150.0, 500.0, "a reference temperature in K");
        is.within("p_ref_bar", self.p_ref_bar, 0.1, 10.0, "a reference pressure in bar");
        if self.speed_lines.len() < 2 {
            is.push("speed_lines", format!("{} speed line(s); at least 2 are needed", self.speed_lines.len()));
        }
        let mut prev_speed: Option<f64> = None;
        let mut prev_surge_pr: Option<f64> = None;
        let mut prev_choke_flow: Option<f64> = None;
        for (i, line) in self.speed_lines.iter().enumerate() {
            let lp = format!("speed_lines[{i}]");
            let nloc = format!("{lp}.n_corr_rpm");
            if is.positive(&nloc, line.n_corr_rpm, false) {
                if let Some(p) = prev_speed
                    && line.n_corr_rpm <= p
                {
                    is.push(
                        &nloc,
                        format!(
                            "{} is not above the previous line's {} (speed lines must be sorted by strictly increasing speed)",
                            crate::error::Num(line.n_corr_rpm), crate::error::Num(p)
                        ),
                    );
                }
                prev_speed = Some(line.n_corr_rpm);
            }
            if line.points.len() < 3 {
                is.push(&format!("{lp}.points"), format!("{} point(s); at least 3 are needed", line.points.len()));
            }
            let mut prev: Option<CompressorMapPoint> = None;
            let mut all_ok = true;
            for (j, p) in line.points.iter().enumerate() {
                let pp = format!("{lp}.points[{j}]");
                let ok_m = is.positive(&format!("{pp}.mdot_corr_kg_s"), p.mdot_corr_kg_s, false);
                let ok_pr = is.positive(&format!("{pp}.pr"), p.pr, false);
                let mut ok_eta = is.positive(&format!("{pp}.eta"), p.eta, false);
                if ok_eta && p.eta > 1.0 {
                    is.push(&format!("{pp}.eta"), format!("{} must be <= 1", crate::error::Num(p.eta)));
                    ok_eta = false;
                }
                all_ok &= ok_m && ok_pr && ok_eta;
                if let Some(q) = prev {
                    if ok_m && q.mdot_corr_kg_s.is_finite() && p.mdot_corr_kg_s <= q.mdot_corr_kg_s {
                        is.push(
                            &format!("{pp}.mdot_corr_kg_s"),
                            format!(
                                "{} is not above the previous point's {} (mass flow must increase from surge to choke along a speed line)",
                                crate::error::Num(p.mdot_corr_kg_s), crate::error::Num(q.mdot_corr_kg_s)
                            ),
                        );
                    }
                    if ok_pr && q.pr.is_finite() && p.pr >= q.pr {
                        is.push(
                            &format!("{pp}.pr"),
                            format!(
                                "{} is not below the previous point's {} (PR must decrease with mass flow along a speed line)",
                                crate::error::Num(p.pr), crate::error::Num(q.pr)
                            ),
                        );
                    }
                }
                prev = Some(*p);
            }
            if all_ok && !line.points.is_empty() {
                let surge = line.points[0];
                let choke = line.points[line.points.len() - 1];
                if let Some(sp) = prev_surge_pr
                    && surge.pr <= sp
                {
                    is.push(
                        &format!("{lp}.points[0].pr"),
                        format!(
                            "surge PR {} is not above the slower line's surge PR {} (speed lines must not cross)",
                            crate::error::Num(surge.pr),
                            crate::error::Num(sp)
                        ),
                    );
                }
                if let Some(cm) = prev_choke_flow
                    && choke.mdot_corr_kg_s <= cm
                {
                    is.push(
                        &format!("{lp}.points[{}].mdot_corr_kg_s", line.points.len() - 1),
                        format!(
                            "choke flow {} is not above the slower line's choke flow {}",
                            crate::error::Num(choke.mdot_corr_kg_s),
                            crate::error::Num(cm)
                        ),
                    );
                }
                prev_surge_pr = Some(surge.pr);
                prev_choke_flow = Some(choke.mdot_corr_kg_s);
            }
        }
        is.finish(COMP_WHAT)
    }
}

// ---------------------------------------------------------------------------------------
// Compressor model
// ---------------------------------------------------------------------------------------

/// One prepared speed line: similarity-normalised quantities as PCHIPs in β ∈ \[0, 1\].
#[derive(Debug, Clone)]
pub(super) struct CompLine {
    /// ṁ_corr/ν \[kg/s\].
    pub(super) q_flow: Pchip,
    /// h/ν², h = PR^((γ−1)/γ) − 1 with γ = [`GAMMA_MAP`] \[-\].
    pub(super) q_head: Pchip,
    /// η \[-\].
    pub(super) eta: Pchip,
}

impl CompLine {
    /// \[ṁ/ν, h/ν², η\] at `on`. The three PCHIPs share the β nodes of the line, so one
    /// interval look-up and one Hermite basis serve all three.
    pub(super) fn eval_all<S: Scalar>(&self, on: On<S>) -> [S; 3] {
        match on {
            On::Beta(beta) => match self.q_flow.basis(beta) {
                Some(b) => [self.q_flow.eval_with(&b), self.q_head.eval_with(&b), self.eta.eval_with(&b)],
                None => [self.q_flow.eval(beta), self.q_head.eval(beta), self.eta.eval(beta)],
            },
            On::Surge | On::Choke => {
                let last = matches!(on, On::Choke);
                [self.q_flow.end_value(last), self.q_head.end_value(last), self.eta.end_value(last)].map(c)
            }
        }
    }

    /// h/ν² at `on`.
    fn head<S: Scalar>(&self, on: On<S>) -> S {
        match on {
            On::Beta(beta) => self.q_head.eval(beta),
            On::Surge => c(self.q_head.end_value(false)),
            On::Choke => c(self.q_head.end_value(true)),
        }
    }
}

/// Where a point lies on the map ([`Compressor::map_position`]): ν = N/N_max, PR on the
/// map's axis, PR at the surge and choke ends of the speed line, and the line heads there
/// ([`Compressor::line_head`]).
struct MapPosition<S> {
    nu: S,
    pr_map: S,
    pr_s: S,
    pr_c: S,
    h_s: f64,
    h_c: f64,
}

/// Where a speed line is read: at β, or at its surge (β = 0) or choke (β = 1) end. The ends
/// are the tabulated end points, read directly (what the PCHIPs give there, exactly).
#[derive(Clone, Copy)]
pub(super) enum On<S> {
    Beta(S),
    Surge,
    Choke,
}

/// Result of a compressor map look-up (map scale applied).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressorPoint<S> {
    /// Corrected mass flow \[kg/s\] (negative: back-flow left of the shut-off PR).
    pub mdot_corr: S,
    /// Isentropic efficiency \[-\].
    pub eta: S,
}

/// Compressor state in physical (uncorrected) quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressorState<S> {
    /// Actual mass flow \[kg/s\].
    pub mdot: S,
    /// Isentropic efficiency \[-\].
    pub eta: S,
    /// Outlet total temperature \[K\].
    pub t02: S,
    /// Power absorbed from the shaft \[W\].
    pub power: S,
}

/// Prepared compressor model: map, β-line splines and calibration multipliers.
#[derive(Debug, Clone)]
pub struct Compressor {
    map: CompressorMap,
    scale: MapScale,
    /// ν_i = N_i/N_max for the speed lines.
    pub(super) nu: Vec<f64>,
    pub(super) lines: Vec<CompLine>,
    /// Each line's h/ν² at β = m / [`HEAD_GRID`], m = 0..=HEAD_GRID: where the inversion
    /// starts ([`Compressor::invert_beta`]).
    head_grid: Vec<Vec<f64>>,
    n_max_rpm: f64,
    t_ref: f64,
    p_ref: f64,
    /// η at N = 0: mean of the lowest line's tabulated efficiencies \[-\].
    pub(super) eta_zero_speed: f64,
}

/// Intervals of the β grid on which the compressor map inversion finds its starting
/// interval. With 64 the linear start inside the bracketing interval is within about 1e-4
/// of the root, so the Newton iteration usually ends after two evaluations instead of four
/// from the secant between the line's ends.
pub(super) const HEAD_GRID: usize = 64;

fn pr_from_head<S: Scalar>(h: S) -> S {
    (h + 1.0).powf(1.0 / K_MAP)
}

impl Compressor {
    /// Prepares a validated map for evaluation with calibration multipliers `scale`.
    ///
    /// Each speed line is re-parameterised by β ∈ \[0, 1\] = normalised cumulative chord
    /// length in (ṁ/Δṁ_line, h/Δh_line) from surge (β = 0) to choke (β = 1); ṁ/ν, h/ν²
    /// and η become PCHIPs in β through the tabulated points (so the tabulated points are
    /// reproduced exactly). Errors: the map's or the scale's validation problems.
    pub fn new(map: CompressorMap, scale: MapScale) -> Result<Self, MapError> {
        map.validate()?;
        scale.validate(COMP_WHAT)?;
        let n_max_rpm = map.speed_lines.last().map(|l| l.n_corr_rpm).unwrap_or(1.0);
        let mut nu = Vec::with_capacity(map.speed_lines.len());
        let mut lines = Vec::with_capacity(map.speed_lines.len());
        for line in &map.speed_lines {
            let v = line.n_corr_rpm / n_max_rpm;
            let m: Vec<f64> = line.points.iter().map(|p| p.mdot_corr_kg_s).collect();
            let h: Vec<f64> = line.points.iter().map(|p| p.pr.powf(K_MAP) - 1.0).collect();
            let e: Vec<f64> = line.points.iter().map(|p| p.eta).collect();
            let beta = beta_coordinates(&m, &h);
            lines.push(CompLine {
                q_flow: Pchip::new(beta.clone(), m.iter().map(|x| x / v).collect()),
                q_head: Pchip::new(beta.clone(), h.iter().map(|x| x / (v * v)).collect()),
                eta: Pchip::new(beta, e),
            });
            nu.push(v);
        }
        let eta_zero_speed = map
            .speed_lines
            .first()
            .map_or(0.5, |l| l.points.iter().map(|p| p.eta).sum::<f64>() / l.points.len().max(1) as f64);
        let head_grid = lines
            .iter()
            .map(|l| (0..=HEAD_GRID).map(|m| l.head(On::Beta(m as f64 / HEAD_GRID as f64))).collect())
            .collect();
        Ok(Self {
            eta_zero_speed,
            t_ref: map.t_ref_k,
            p_ref: map.p_ref_bar * 1e5,
            map,
            scale,
            nu,
            lines,
            head_grid,
            n_max_rpm,
        })
    }

    /// [`Self::line_head`] at ν and β = m / [`HEAD_GRID`], from the lines' heads tabulated
    /// there (the same values and operations, so the same result to the bit) \[-\]. `i` is
    /// `locate(&self.nu, ν)`, found once per inversion.
    pub(super) fn line_head_on_grid(&self, nu: f64, i: usize, m: usize) -> f64 {
        self.head_across_lines(nu, || i, |k| self.head_grid[k][m])
    }

    /// Parses, validates and prepares a compressor map from JSON text.
    pub fn from_json_str(s: &str, scale: MapScale) -> Result<Self, MapError> {
        Self::new(CompressorMap::from_json_str(s)?, scale)
    }

    /// Reads, validates and prepares a compressor map file.
    pub fn from_file(path: impl AsRef<Path>, scale: MapScale) -> Result<Self, MapError> {
        Self::new(CompressorMap::from_file(path)?, scale)
    }

    /// The underlying map.
    pub fn map(&self) -> &CompressorMap {
        &self.map
    }

    /// The calibration multipliers.
    pub fn scale(&self) -> MapScale {
        self.scale
    }

    /// Replaces the calibration multipliers; each must be finite and > 0.
    pub fn set_scale(&mut self, scale: MapScale) -> Result<(), MapError> {
        scale.validate(COMP_WHAT)?;
        self.scale = scale;
        Ok(())
    }

    /// Reference temperature T_ref of the corrected quantities \[K\].
    pub fn t_ref(&self) -> f64 {
        self.t_ref
    }

    /// Reference pressure p_ref of the corrected quantities \[Pa\].
    pub fn p_ref(&self) -> f64 {
        self.p_ref
    }

    /// Corrected speed `N_corr = N / sqrt(T01/T_ref)` \[rpm\] from the shaft speed ω \[rad/s\]
    /// and the inlet total temperature T01 \[K\] (physics.md §9.1).
    pub fn corrected_speed_rpm<S: Scalar>(&self, omega_rad_s: S, t01: S) -> S {
        omega_rad_s / RPM_TO_RAD_S / (floor_re(t01, T_FLOOR_K) / self.t_ref).sqrt()
    }

    /// Actual mass flow `ṁ = ṁ_corr (p01/p_ref) / sqrt(T01/T_ref)` \[kg/s\] from the corrected
    /// flow \[kg/s\], p01 \[Pa\], T01 \[K\] (physics.md §9.1).
    pub fn actual_mass_flow<S: Scalar>(&self, mdot_corr: S, p01: S, t01: S) -> S {
        mdot_corr * (p01 / self.p_ref) / (floor_re(t01, T_FLOOR_K) / self.t_ref).sqrt()
    }

    /// \[ṁ/ν, h/ν², η\] interpolated across speed lines (PCHIP in ν), ν in the map range.
    /// Each of the (up to four) lines the PCHIP needs is read once for all three.
    fn q_interp_all<S: Scalar>(&self, nu: S, on: On<S>) -> [S; 3] {
        let i = locate(&self.nu, nu.re());
        let first = i.saturating_sub(1);
        let last = (i + 2).min(self.lines.len() - 1);
        let mut vals = [[S::zero(); 3]; 4];
        for k in first..=last {
            vals[k - first] = self.lines[k].eval_all(on);
        }
        std::array::from_fn(|q| pchip_local(&self.nu, i, |k| vals[k - first][q], nu))
    }

    /// The line head at ν ≥ 0 from each line's value `head_of(k)` of h/ν² \[-\]: ν² times the
    /// lowest line's below ν₀, the top line's (unscaled) above ν = 1, ν² times their PCHIP in
    /// ν between, with `i()` = `locate(&self.nu, ν)` (called only there).
    /// [`Self::line_head`] and [`Self::line_head_on_grid`] differ only in where the lines'
    /// values come from, so both go through here and agree to the bit.
    fn head_across_lines<S: Scalar>(&self, nu: S, i: impl FnOnce() -> usize, head_of: impl Fn(usize) -> S) -> S {
        if nu.re() < self.nu[0] {
            nu * nu * head_of(0)
        } else if nu.re() > 1.0 {
            head_of(self.lines.len() - 1)
        } else {
            nu * nu * pchip_local(&self.nu, i(), head_of, nu)
        }
    }

    /// The head variable the speed line ν ≥ 0 is inverted in, at `on` [-]: the isentropic
    /// head h = PR^κ − 1 (κ = (γ−1)/γ) for ν₀ ≤ ν ≤ 1 (ν² times the PCHIP of h/ν² across the
    /// lines) and below ν₀ (ν² times the lowest line's h/ν²); above ν = 1 the top line's
    /// head, which [`Self::pr_of_line_head`] scales by ν^1.2. Why a head and not PR: PR is a
    /// fixed increasing function of it, so β solves PR(β) = PR* exactly where it solves
    /// h(β) = h*, and the inversion's iterations need no `powf`.
    pub(super) fn line_head<S: Scalar>(&self, nu: S, on: On<S>) -> S {
        self.head_across_lines(nu, || locate(&self.nu, nu.re()), |k| self.lines[k].head(on))
    }

    /// PR from the line head `h` of [`Self::line_head`] at ν: `(h + 1)^(1/κ)`, above ν = 1
    /// OpenWAM's `(PR_top − 1) ν^1.2 + 1`.
    fn pr_of_line_head<S: Scalar>(&self, nu: S, h: S) -> S {
        if nu.re() > 1.0 { (pr_from_head(h) - 1.0) * nu.powf(1.2) + 1.0 } else { pr_from_head(h) }
    }

    /// The inverse of [`Self::pr_of_line_head`]: the line head whose PR at ν is `pr`.
    fn line_head_of_pr<S: Scalar>(&self, nu: S, pr: S) -> S {
        let pr_line = if nu.re() > 1.0 { (pr - 1.0) / nu.powf(1.2) + 1.0 } else { pr };
        pr_line.powf(K_MAP) - 1.0
    }

    /// (ṁ_corr, PR, η) on the speed line ν ≥ 0 at β (map axes, unscaled).
    ///
    /// * ν₀ ≤ ν ≤ 1: PCHIP in ν of ṁ/ν, h/ν², η at fixed β;
    /// * ν < ν₀: similarity with the lowest line: ṁ ∝ ν, h ∝ ν², η kept (Moraal &
    ///   Kolmanovsky 1999); at ν = 0 the line collapses to (ṁ = 0, PR = 1). Because the
    ///   whole line collapses onto PR = 1, η(β) is blended towards the β-independent mean
    ///   η of the lowest line with w = smoothstep(ν/ν₀) (w = 1 at ν₀ with zero slope,
    ///   w = 0 at ν = 0), which keeps η continuous in (N, PR) at N = 0;
    /// * ν > 1: OpenWAM `TSAEMap::InterpolateMAP`: ṁ ∝ ν^1.2, (PR − 1) ∝ ν^1.2,
    ///   η × exp(1 − ν).
    pub(super) fn line_point<S: Scalar>(&self, nu: S, on: On<S>) -> (S, S, S) {
        let nu0 = self.nu[0];
        if nu.re() < nu0 {
            let [flow, head, eta0] = self.lines[0].eval_all(on);
            let m = nu * flow;
            let pr = pr_from_head(nu * nu * head);
            let w = smoothstep(nu / nu0);
            let eta = eta0 * w + (c::<S>(1.0) - w) * self.eta_zero_speed;
            (m, pr, eta)
        } else if nu.re() > 1.0 {
            let top = self.lines.len() - 1;
            let [flow, head, eta_top] = self.lines[top].eval_all(on);
            let s = nu.powf(1.2);
            let m = flow * s;
            let pr = (pr_from_head(head) - 1.0) * s + 1.0;
            let eta = eta_top * (-nu + 1.0).exp();
            (m, pr, eta)
        } else {
            let [flow, head, eta] = self.q_interp_all(nu, on);
            (nu * flow, pr_from_head(nu * nu * head), eta)
        }
    }

    /// Solves h(β; ν) = target for β ∈ (0, 1) in f64 (safeguarded Newton with bisection),
    /// h the line head of [`Self::line_head`], given h(0) = `h_surge` > target > h(1) =
    /// `h_choke`, started inside the interval of the β grid ([`HEAD_GRID`]) that brackets
    /// the target. Returns β, h(β) − target and ∂h/∂β at β. Converged when
    /// |h − target| ≤ 1e-14 κ (1 + target), which is |PR − PR*| ≤ 1e-14 PR* below ν = 1
    /// (dPR/dh = PR/(κ (1 + h))), or when the Newton step left is below 1e-8, which the
    /// caller then takes.
    pub(super) fn invert_beta(&self, nu: f64, target: f64, h_surge: f64, h_choke: f64) -> (f64, f64, f64) {
        let eval = |b: f64| {
            let v = self.line_head(Dual64::from(nu), On::Beta(Dual64::new(b, 1.0)));
            (v.re - target, v.eps)
        };
        // The start: bisect the β grid (f64 line heads, no dual parts) for the interval whose
        // ends bracket the target, then interpolate linearly inside it; the interval's ends
        // are a valid bracket for the iteration (continuity), whatever h(β) does between.
        let (mut m_lo, mut m_hi) = (0, HEAD_GRID);
        let (mut g_lo, mut g_hi) = (h_surge - target, h_choke - target);
        let i = locate(&self.nu, nu);
        while m_hi - m_lo > 1 {
            let mid = (m_lo + m_hi) / 2;
            let g = self.line_head_on_grid(nu, i, mid) - target;
            if g > 0.0 {
                (m_lo, g_lo) = (mid, g);
            } else {
                (m_hi, g_hi) = (mid, g);
            }
        }
        let dbeta = 1.0 / HEAD_GRID as f64;
        let (mut lo, mut hi) = (m_lo as f64 * dbeta, m_hi as f64 * dbeta);
        let frac = if g_lo - g_hi > 0.0 { g_lo / (g_lo - g_hi) } else { 0.5 };
        let mut b = (lo + frac * dbeta).clamp(1e-6, 1.0 - 1e-6);
        let tol = 1e-14 * K_MAP * (1.0 + target.abs());
        let mut last = (b, f64::NAN, -1.0);
        for _ in 0..200 {
            let (g, dg) = eval(b);
            last = (b, g, dg);
            // Converged when the residual is at round-off, or when the next Newton step is
            // below 1e-8: the caller's closing Newton step (in `S`) takes it, leaving an error
            // of about (g''/2g')·1e-16, round-off again.
            if g.abs() <= tol || (dg.is_finite() && dg != 0.0 && (g / dg).abs() <= 1e-8) {
                break;
            }
            if g > 0.0 {
                lo = b;
            } else {
                hi = b;
            }
            if hi - lo <= 4.0 * f64::EPSILON {
                break;
            }
            let newton = if dg.is_finite() && dg != 0.0 { b - g / dg } else { f64::NAN };
            b = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        }
        last
    }

    /// Where (`n_corr_rpm` \[rpm\], `pr` \[-\]) lies on the map, without inverting it:
    /// ν = N/N_max, PR_map, PR_surge(ν), PR_choke(ν), the pressure ratios on the map's axis
    /// (unscaled; see [`Compressor::compressor_point`]), and the line heads at surge and
    /// choke; N < 0 taken as 0. Counts in `counter`
    /// each way the point lies outside the map (below or above its speed range, left of
    /// surge, right of choke).
    fn map_position<S: Scalar>(&self, n_corr_rpm: S, pr: S, counter: &ExtrapCounter) -> MapPosition<S> {
        let n = if n_corr_rpm.re() > 0.0 { n_corr_rpm } else { c(0.0) };
        let nu = n / self.n_max_rpm;
        if nu.re() < self.nu[0] {
            bump(&counter.below_min_speed);
        } else if nu.re() > 1.0 {
            bump(&counter.above_max_speed);
        }
        let pr_map = (pr - 1.0) / self.scale.pr + 1.0;
        let (h_s, h_c) = (self.line_head(nu, On::Surge), self.line_head(nu, On::Choke));
        let (pr_s, pr_c) = (self.pr_of_line_head(nu, h_s), self.pr_of_line_head(nu, h_c));
        if pr_map.re() > pr_s.re() * (1.0 + 1e-12) {
            bump(&counter.left_of_surge);
        } else if pr_map.re() < pr_c.re() * (1.0 - 1e-12) {
            bump(&counter.right_of_choke);
        }
        MapPosition { nu, pr_map, pr_s, pr_c, h_s: h_s.re(), h_c: h_c.re() }
    }

    /// Count in `counter` the ways the point (`n_corr_rpm` \[rpm\], `pr` \[-\]) lies outside
    /// the map, as [`Compressor::compressor_point`] would, without inverting the map for the
    /// flow.
    pub fn count_extrapolation(&self, n_corr_rpm: f64, pr: f64, counter: &ExtrapCounter) {
        let _ = self.map_position(n_corr_rpm, pr, counter);
    }

    /// Compressor map look-up: corrected mass flow and isentropic efficiency at corrected
    /// speed `n_corr_rpm` \[rpm\] and total-to-total pressure ratio `pr` = p02/p01 \[-\].
    ///
    /// Inside the map: PR(β; N) = PR is inverted for β in the line head h(β; N) = h(PR)
    /// (f64 safeguarded Newton, then one Newton step in `S` so the dual parts carry the
    /// exact implicit derivative dβ = −(∂h/∂N dN − dh(PR))/(∂h/∂β)); then ṁ(β; N),
    /// η(β; N). Outside (each counted in
    /// `counter`):
    /// * N < N_min, N > N_max: see the speed-line extrapolation (similarity below, OpenWAM
    ///   (N/N_max)^1.2 above); N < 0 is treated as 0;
    /// * PR > PR_surge(N) (left of surge, no surge dynamics):
    ///   `ṁ = ṁ_s − (ṁ_s/ΔP_so + K_p)(PR − PR_s)` with
    ///   ΔP_so = [`SURGE_SHUTOFF_FRAC`]·(PR_s − 1) + [`DPR_MIN`]: zero flow at a shut-off
    ///   PR slightly above surge, back-flow (ṁ < 0) beyond, η = η_s;
    /// * PR < PR_choke(N): `ṁ = ṁ_c + (ṁ_c/ΔP_ch + K_p)(PR_c − PR)`, ΔP_ch =
    ///   [`CHOKE_DROP_FRAC`]·(PR_c − 1) + [`DPR_MIN`], η = η_c;
    ///
    /// with K_p = [`K_PASSAGE`]·ν₀⁴/(ν₀⁴ + ν⁴). At N = 0 this gives ṁ = K_PASSAGE (1 − PR).
    /// The result is continuous in (N, PR), piecewise smooth, finite for finite inputs.
    /// [`MapScale`]: the map is read at PR_map = 1 + (PR − 1)/scale.pr, ṁ × scale.flow,
    /// η × scale.eta; η ≥ [`ETA_C_MIN`].
    pub fn compressor_point<S: Scalar>(&self, n_corr_rpm: S, pr: S, counter: &ExtrapCounter) -> CompressorPoint<S> {
        let MapPosition { nu, pr_map, pr_s, pr_c, h_s, h_c } = self.map_position(n_corr_rpm, pr, counter);
        let nu0 = self.nu[0];
        let nu0_4 = nu0.powi(4);
        let k_pass = c::<S>(K_PASSAGE * nu0_4) / (nu.powi(4) + nu0_4);
        let (m, eta) = if pr_map.re() >= pr_s.re() {
            let (m_s, _, eta_s) = self.line_point(nu, On::Surge);
            let dp_so = floor_re(pr_s - 1.0, 0.0) * SURGE_SHUTOFF_FRAC + DPR_MIN;
            let k = m_s / dp_so + k_pass;
            (m_s - k * (pr_map - pr_s), eta_s)
        } else if pr_map.re() <= pr_c.re() {
            let (m_c, _, eta_c) = self.line_point(nu, On::Choke);
            let dp_ch = floor_re(pr_c - 1.0, 0.0) * CHOKE_DROP_FRAC + DPR_MIN;
            let k = m_c / dp_ch + k_pass;
            (m_c + k * (pr_c - pr_map), eta_c)
        } else {
            let h_map = self.line_head_of_pr(nu, pr_map);
            let (b0, g0, dg) = self.invert_beta(nu.re(), h_map.re(), h_s, h_c);
            let beta = if dg.is_finite() && dg.abs() > 1e-300 {
                // In f64 the residual at b0 is the iteration's last: no dual parts to carry.
                let g = if is_real::<S>() { c::<S>(g0) } else { self.line_head(nu, On::Beta(c::<S>(b0))) - h_map };
                c::<S>(b0) - g / dg
            } else {
                c::<S>(b0)
            };
            let (m, _, eta) = self.line_point(nu, On::Beta(beta));
            (m, eta)
        };
        CompressorPoint { mdot_corr: m * self.scale.flow, eta: floor_re(eta * self.scale.eta, ETA_C_MIN) }
    }

    /// Surge and choke ends of the (possibly extrapolated) speed line at `n_corr_rpm`:
    /// `((ṁ_corr_surge, PR_surge), (ṁ_corr_choke, PR_choke))` \[kg/s, -\], scale applied.
    /// Not counted as extrapolation.
    pub fn line_ends(&self, n_corr_rpm: f64) -> ((f64, f64), (f64, f64)) {
        let nu = n_corr_rpm.max(0.0) / self.n_max_rpm;
        let (ms, ps, _) = self.line_point(nu, On::Surge);
        let (mc, pc, _) = self.line_point(nu, On::Choke);
        let sp = |p: f64| 1.0 + (p - 1.0) * self.scale.pr;
        ((ms * self.scale.flow, sp(ps)), (mc * self.scale.flow, sp(pc)))
    }

    /// Compressor operating point in physical quantities from shaft speed ω \[rad/s\], inlet
    /// total state p01 \[Pa\], T01 \[K\], outlet pressure p02 \[Pa\], cp \[J/(kg K)\] and γ \[-\]:
    /// corrected speed → [`Compressor::compressor_point`] → actual flow
    /// ([`Compressor::actual_mass_flow`]), T02 ([`compressor_outlet_temperature`]) and
    /// power ([`compressor_power`]; for ṁ < 0 the power is ṁ cp (T02 − T01) as well,
    /// which is not physical: no surge model).
    #[allow(clippy::too_many_arguments)]
    pub fn operating_point<S: Scalar>(
        &self,
        omega_rad_s: S,
        p01: S,
        t01: S,
        p02: S,
        cp: S,
        gamma: S,
        counter: &ExtrapCounter,
    ) -> CompressorState<S> {
        let p01 = floor_re(p01, P_FLOOR_PA);
        let t01 = floor_re(t01, T_FLOOR_K);
        let n = self.corrected_speed_rpm(omega_rad_s, t01);
        let pr = p02 / p01;
        let pt = self.compressor_point(n, pr, counter);
        let mdot = self.actual_mass_flow(pt.mdot_corr, p01, t01);
        let t02 = compressor_outlet_temperature(t01, pr, pt.eta, gamma);
        CompressorState { mdot, eta: pt.eta, t02, power: compressor_power(mdot, cp, t01, t02) }
    }
}

/// β coordinates of a speed line: normalised cumulative chord length in
/// (ṁ/(ṁ_max − ṁ_min), h/(h_max − h_min)), 0 at surge, 1 at choke.
fn beta_coordinates(m: &[f64], h: &[f64]) -> Vec<f64> {
    let n = m.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let span = |v: &[f64]| {
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        if hi > lo { hi - lo } else { 1.0 }
    };
    let (sm, sh) = (span(m), span(h));
    let mut s = vec![0.0; n];
    for k in 1..n {
        let dm = (m[k] - m[k - 1]) / sm;
        let dh = (h[k] - h[k - 1]) / sh;
        s[k] = s[k - 1] + (dm * dm + dh * dh).sqrt();
    }
    let total = s[n - 1];
    s.iter().map(|v| v / total).collect()
}

/// Compressor outlet total temperature \[K\] (physics.md §9.2, Heywood 1988 §6.8):
/// `T02 = T01 [1 + (PR^((γ−1)/γ) − 1)/η]` for PR ≥ 1.
/// For PR < 1 (beyond choke the wheel expands the gas) the expansion form
/// `T02 = T01 [1 + η (PR^((γ−1)/γ) − 1)]` is used, so T02 stays in (T01(1 − η), T01]
/// (continuous at PR = 1). T01 \[K\], PR \[-\], η \[-\] (floored at [`ETA_C_MIN`]), γ \[-\].
pub fn compressor_outlet_temperature<S: Scalar>(t01: S, pr: S, eta: S, gamma: S) -> S {
    let eta = floor_re(eta, ETA_C_MIN);
    let gamma = floor_re(gamma, 1.0 + 1e-6);
    let k = (gamma - 1.0) / gamma;
    let pr = floor_re(pr, 1e-9);
    let x = pr.powd(k) - 1.0;
    if pr.re() >= 1.0 { t01 * (x / eta + 1.0) } else { t01 * (x * eta + 1.0) }
}

/// Compressor power absorbed from the shaft \[W\]: `P_c = ṁ cp (T02 − T01)`
/// (physics.md §9.2). ṁ \[kg/s\], cp \[J/(kg K)\], T01, T02 \[K\].
pub fn compressor_power<S: Scalar>(mdot: S, cp: S, t01: S, t02: S) -> S {
    mdot * cp * (t02 - t01)
}
