//! The turbine: its map file (flow lines against expansion ratio and reduced speed, and
//! efficiency against blade speed ratio) and the evaluable model (physics.md §9.3).

use serde::{Deserialize, Serialize};

use std::path::Path;

use super::extrapolation::bump;
use super::map_file::{Issues, parse_json, read_file};
use super::pchip::{Pchip, locate, pchip_local};
use super::*;

const TURB_WHAT: &str = "turbine map";
use crate::scalar::{Scalar, c, reg_root};

// ---------------------------------------------------------------------------------------
// Turbine map: JSON image and validation
// ---------------------------------------------------------------------------------------

/// One point of a turbine flow line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineFlowPoint {
    /// Expansion ratio p03/p4 (total inlet to static outlet) \[-\].
    pub er: f64,
    /// Reduced mass flow ṁ √T03 / p03 \[kg/s · K^0.5 / bar\], per entry.
    #[serde(rename = "mdot_red_kg_sqrtK_per_s_bar")]
    pub mdot_red_kg_sqrtk_per_s_bar: f64,
}

/// One turbine flow line at constant reduced speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineSpeedLine {
    /// Reduced speed N/√T03 \[rpm/K^0.5\].
    #[serde(rename = "n_red_rpm_per_sqrtK")]
    pub n_red_rpm_per_sqrtk: f64,
    /// Points by increasing expansion ratio.
    pub points: Vec<TurbineFlowPoint>,
}

/// One point of the turbine efficiency curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineEfficiencyPoint {
    /// Blade speed ratio U/c_s \[-\].
    pub bsr: f64,
    /// Total-to-static isentropic efficiency \[-\].
    pub eta: f64,
}

/// Turbine map file (`models/maps/*_turbine.json`), schema version 1. The flow lines are
/// per entry; a twin-entry turbine is `n_entries` identical quasi-steady entries on one
/// shaft, each with its own inlet state and the common outlet pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbineMap {
    /// Must be 1.
    pub schema_version: u32,
    /// Short name.
    pub name: String,
    /// Where the numbers come from.
    pub source: String,
    /// Rotor tip (inlet) diameter for the blade speed U = ω D/2 \[m\].
    pub tip_diameter_m: f64,
    /// Number of identical entries (2 for twin entry) \[-\].
    pub n_entries: u32,
    /// Flow lines per entry, by increasing reduced speed.
    pub speed_lines: Vec<TurbineSpeedLine>,
    /// Efficiency against blade speed ratio, by increasing BSR, starting at (0, 0).
    pub efficiency: Vec<TurbineEfficiencyPoint>,
}

impl TurbineMap {
    /// Parses a turbine map from JSON text and validates it ([`TurbineMap::validate`]).
    pub fn from_json_str(s: &str) -> Result<Self, MapError> {
        let map: Self = parse_json(s, TURB_WHAT)?;
        map.validate()?;
        Ok(map)
    }

    /// Reads, parses and validates a turbine map file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, MapError> {
        Self::from_json_str(&read_file(path.as_ref())?)
    }

    /// Checks the map and reports all problems at once: schema version, positive tip
    /// diameter, ≥ 1 entry, ≥ 2 flow lines with finite positive strictly increasing
    /// reduced speeds; per line finite ER ≥ 1 strictly increasing, finite reduced flow ≥ 0
    /// strictly increasing, zero flow only at ER = 1 (and required there), ≥ 2 points with
    /// ER > 1; efficiency curve with ≥ 3 points, BSR finite strictly increasing from 0,
    /// 0 ≤ η ≤ 1, η(0) = 0 and a positive maximum.
    pub fn validate(&self) -> Result<(), MapError> {
        let mut is = Issues::default();
        if self.schema_version != 1 {
            is.push("schema_version", format!("{} is not supported (expected 1)", self.schema_version));
        }
        is.within("tip_diameter_m", self.tip_diameter_m, 0.005, 2.0, "a rotor tip diameter in m");
        if self.n_entries == 0 {
            is.push("n_entries", "0 must be >= 1");
        }
        if self.speed_lines.len() < 2 {
            is.push("speed_lines", format!("{} speed line(s); at least 2 are needed", self.speed_lines.len()));
        }
        let mut prev_speed: Option<f64> = None;
        for (i, line) in self.speed_lines.iter().enumerate() {
            let lp = format!("speed_lines[{i}]");
            let nloc = format!("{lp}.n_red_rpm_per_sqrtK");
            if is.positive(&nloc, line.n_red_rpm_per_sqrtk, false) {
                if let Some(p) = prev_speed
                    && line.n_red_rpm_per_sqrtk <= p
                {
                    is.push(
                        &nloc,
                        format!(
                            "{} is not above the previous line's {} (speed lines must be sorted by strictly increasing speed)",
                            crate::error::Num(line.n_red_rpm_per_sqrtk), crate::error::Num(p)
                        ),
                    );
                }
                prev_speed = Some(line.n_red_rpm_per_sqrtk);
            }
            let n_gt1 = line.points.iter().filter(|p| p.er > 1.0).count();
            if n_gt1 < 2 {
                is.push(&format!("{lp}.points"), format!("{n_gt1} point(s) with er > 1; at least 2 are needed"));
            }
            let mut prev: Option<TurbineFlowPoint> = None;
            for (j, p) in line.points.iter().enumerate() {
                let pp = format!("{lp}.points[{j}]");
                let floc = format!("{pp}.mdot_red_kg_sqrtK_per_s_bar");
                let ok_er = if !p.er.is_finite() {
                    is.push(&format!("{pp}.er"), format!("{} is not a finite number", p.er));
                    false
                } else if p.er < 1.0 {
                    is.push(&format!("{pp}.er"), format!("{} must be >= 1", crate::error::Num(p.er)));
                    false
                } else {
                    true
                };
                let m = p.mdot_red_kg_sqrtk_per_s_bar;
                let ok_m = is.positive(&floc, m, true);
                if ok_er && ok_m {
                    if p.er == 1.0 && m != 0.0 {
                        is.push(&floc, format!("{} must be 0 at er = 1 (no pressure drop)", crate::error::Num(m)));
                    }
                    if p.er > 1.0 && m == 0.0 {
                        is.push(&floc, "0 must be > 0 for er > 1");
                    }
                }
                if let Some(q) = prev {
                    if ok_er && q.er.is_finite() && p.er <= q.er {
                        is.push(
                            &format!("{pp}.er"),
                            format!(
                                "{} is not above the previous point's {} (expansion ratio must increase along a line)",
                                crate::error::Num(p.er),
                                crate::error::Num(q.er)
                            ),
                        );
                    }
                    if ok_m && q.mdot_red_kg_sqrtk_per_s_bar.is_finite() && m <= q.mdot_red_kg_sqrtk_per_s_bar {
                        is.push(
                            &floc,
                            format!(
                                "{} is not above the previous point's {} (flow must increase with expansion ratio)",
                                m, q.mdot_red_kg_sqrtk_per_s_bar
                            ),
                        );
                    }
                }
                prev = Some(*p);
            }
        }
        if self.efficiency.len() < 3 {
            is.push("efficiency", format!("{} point(s); at least 3 are needed", self.efficiency.len()));
        }
        let mut prev_bsr: Option<f64> = None;
        let mut eta_max: f64 = 0.0;
        for (j, p) in self.efficiency.iter().enumerate() {
            let pp = format!("efficiency[{j}]");
            if is.positive(&format!("{pp}.bsr"), p.bsr, true) {
                if let Some(b) = prev_bsr
                    && p.bsr <= b
                {
                    is.push(
                        &format!("{pp}.bsr"),
                        format!(
                            "{} is not above the previous point's {} (BSR must increase)",
                            crate::error::Num(p.bsr),
                            crate::error::Num(b)
                        ),
                    );
                }
                prev_bsr = Some(p.bsr);
            }
            if is.positive(&format!("{pp}.eta"), p.eta, true) {
                if p.eta > 1.0 {
                    is.push(&format!("{pp}.eta"), format!("{} must be <= 1", crate::error::Num(p.eta)));
                }
                eta_max = eta_max.max(p.eta);
            }
        }
        if let Some(p0) = self.efficiency.first()
            && (p0.bsr != 0.0 || p0.eta != 0.0)
        {
            is.push(
                "efficiency[0]",
                format!(
                    "(bsr {}, eta {}) must be (0, 0): no shaft power at standstill",
                    crate::error::Num(p0.bsr),
                    crate::error::Num(p0.eta)
                ),
            );
        }
        if !self.efficiency.is_empty() && eta_max <= 0.0 {
            is.push("efficiency", "all efficiencies are zero");
        }
        is.finish(TURB_WHAT)
    }
}

// ---------------------------------------------------------------------------------------
// Turbine model
// ---------------------------------------------------------------------------------------

/// Turbine flow function regularised at ER = 1: `F = regRoot(x, δ)`, x = 1 − ER⁻²
/// (Stodola ellipse `sqrt(1 − ER⁻²)` for ER ≫ 1 + δ; slope dF/dER = 2/√δ at ER = 1).
/// For ER < 1 (x < 0) the reverse branch −sqrt(ER⁻² − 1) (Stodola with inlet and outlet
/// swapped, in inlet-reduced form) is damped by `k + (1 − k)/(1 + (x/x₀)²)`,
/// k = [`TURBINE_REVERSE_FACTOR`], x₀ = [`TURBINE_REVERSE_X0`] (C¹ at x = 0).
fn turbine_flow_function<S: Scalar>(er: S) -> S {
    let x = c::<S>(1.0) - (er * er).recip();
    let f = reg_root(x, TURBINE_REG_DELTA);
    if x.re() >= 0.0 {
        f
    } else {
        let r = x / TURBINE_REVERSE_X0;
        f * ((c::<S>(1.0) + r * r).recip() * (1.0 - TURBINE_REVERSE_FACTOR) + TURBINE_REVERSE_FACTOR)
    }
}

/// Prepared turbine flow line: capacity φ = ṁ_red / F(ER) as a PCHIP in ER (> 1).
#[derive(Debug, Clone)]
struct TurbLine {
    /// φ \[kg/s · K^0.5 / Pa\].
    phi: Pchip,
}

/// Result of one turbine entry evaluation (map scale applied).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurbinePoint<S> {
    /// Mass flow through the entry \[kg/s\] (negative: reverse flow for p4 > p03).
    pub mdot: S,
    /// Shaft power of the entry \[W\] (before mechanical losses).
    pub power: S,
    /// Total-to-static isentropic efficiency \[-\].
    pub eta: S,
    /// Outlet total temperature \[K\].
    pub t04: S,
}

/// Prepared turbine model (one entry's map; call [`Turbine::turbine_entry`] once per entry).
#[derive(Debug, Clone)]
pub struct Turbine {
    map: TurbineMap,
    scale: MapScale,
    /// Reduced speeds of the lines \[rad/s/K^0.5\].
    n_red: Vec<f64>,
    lines: Vec<TurbLine>,
    /// Smallest tabulated ER over the lines (1 if a line starts at 1).
    er_table_min: f64,
    /// Smallest of the lines' largest tabulated ER.
    er_table_max: f64,
    eta_curve: Pchip,
    bsr_table_max: f64,
    tip_diameter: f64,
}

impl Turbine {
    /// Prepares a validated turbine map with calibration multipliers `scale`.
    ///
    /// For every tabulated point with ER > 1 the flow capacity φ = ṁ_red/F(ER) is stored
    /// (F: [`TURBINE_REG_DELTA`]-regularised Stodola function), so that ṁ_red = φ F(ER)
    /// reproduces the table exactly; φ is a PCHIP in ER per line and a PCHIP across lines
    /// in reduced speed. Units: reduced speed → rad/s/K^0.5, reduced flow → per Pa.
    pub fn new(map: TurbineMap, scale: MapScale) -> Result<Self, MapError> {
        map.validate()?;
        scale.validate(TURB_WHAT)?;
        let mut n_red = Vec::new();
        let mut lines = Vec::new();
        let mut er_table_min = f64::INFINITY;
        let mut er_table_max = f64::INFINITY;
        for line in &map.speed_lines {
            n_red.push(line.n_red_rpm_per_sqrtk * RPM_TO_RAD_S);
            let (er, phi): (Vec<f64>, Vec<f64>) = line
                .points
                .iter()
                .filter(|p| p.er > 1.0)
                .map(|p| {
                    let f = turbine_flow_function(p.er);
                    (p.er, p.mdot_red_kg_sqrtk_per_s_bar * 1e-5 / f)
                })
                .unzip();
            let first = line.points.first().map(|p| p.er).unwrap_or(1.0);
            er_table_min = er_table_min.min(first);
            er_table_max = er_table_max.min(er.last().copied().unwrap_or(1.0));
            lines.push(TurbLine { phi: Pchip::new(er, phi) });
        }
        let eta_curve =
            Pchip::new(map.efficiency.iter().map(|p| p.bsr).collect(), map.efficiency.iter().map(|p| p.eta).collect());
        let bsr_table_max = eta_curve.last_x();
        Ok(Self {
            tip_diameter: map.tip_diameter_m,
            map,
            scale,
            n_red,
            lines,
            er_table_min,
            er_table_max,
            eta_curve,
            bsr_table_max,
        })
    }

    /// Parses, validates and prepares a turbine map from JSON text.
    pub fn from_json_str(s: &str, scale: MapScale) -> Result<Self, MapError> {
        Self::new(TurbineMap::from_json_str(s)?, scale)
    }

    /// Reads, validates and prepares a turbine map file.
    pub fn from_file(path: impl AsRef<Path>, scale: MapScale) -> Result<Self, MapError> {
        Self::new(TurbineMap::from_file(path)?, scale)
    }

    /// The underlying map.
    pub fn map(&self) -> &TurbineMap {
        &self.map
    }

    /// The calibration multipliers.
    pub fn scale(&self) -> MapScale {
        self.scale
    }

    /// Replaces the calibration multipliers; each must be finite and > 0.
    pub fn set_scale(&mut self, scale: MapScale) -> Result<(), MapError> {
        scale.validate(TURB_WHAT)?;
        self.scale = scale;
        Ok(())
    }

    /// Rotor tip diameter \[m\].
    pub fn tip_diameter(&self) -> f64 {
        self.tip_diameter
    }

    /// Number of entries of the turbine (2: twin entry).
    pub fn n_entries(&self) -> u32 {
        self.map.n_entries
    }

    /// Total-to-static efficiency η(BSR) \[-\] from the map's blade speed ratio table (PCHIP,
    /// last value held beyond the table, counted), × scale.eta, clamped to \[0, 1\]; BSR \[-\]
    /// (efficiency against blade speed ratio, physics.md §9.3).
    pub(super) fn eta_from_bsr<S: Scalar>(&self, bsr: S, counter: &ExtrapCounter) -> S {
        if bsr.re() > self.bsr_table_max {
            bump(&counter.turbine_bsr_above_table);
        }
        let e = self.eta_curve.eval_clamped(bsr) * self.scale.eta;
        if e.re() < 0.0 {
            c(0.0)
        } else if e.re() > 1.0 {
            c(1.0)
        } else {
            e
        }
    }

    /// One turbine entry, quasi-steady (physics.md §9.3).
    ///
    /// Inputs: inlet total pressure p03 \[Pa\], inlet total temperature T03 \[K\], outlet static
    /// pressure p4 \[Pa\], shaft speed ω \[rad/s\], gas cp \[J/(kg K)\] and γ \[-\].
    /// * ER = p03/p4; the map is read at ER_map = 1 + (ER − 1)/scale.pr and reduced speed
    ///   N_red = N/√T03 (PCHIP in ER along each line, PCHIP across lines; speeds outside
    ///   the table hold the nearest line, ER outside the tabulated range holds the flow
    ///   capacity φ; all counted).
    /// * ṁ = scale.flow · φ(ER_map, N_red) · regRoot(1 − ER_map⁻², δ) · p03/√T03: equals the
    ///   table at its points, is smooth through ER = 1 (dṁ/dER finite) and gives a smooth,
    ///   damped reverse flow for ER < 1 (counted; |ṁ| < k φ p4/√T03, T03 taken as the
    ///   temperature of the reverse stream too).
    /// * Δh_s = cp T03 (1 − ER^(−(γ−1)/γ)), c_s = √(2 Δh_s), U = ω D_t/2, BSR = U/c_s,
    ///   η = η(BSR) × scale.eta (Watson & Janota 1982; OpenWAM `TTurbinaSimple`).
    /// * P = ṁ Δh_s η, T04 = T03 − P/(ṁ cp) = T03 \[1 − η (1 − ER^(−(γ−1)/γ))\].
    /// * For ER ≤ 1: η = 0, P = 0, T04 = T03. Negative ω is treated as 0; pressures and
    ///   temperatures are floored at 1 Pa / 1 K, so finite inputs never give NaN.
    #[allow(clippy::too_many_arguments)]
    pub fn turbine_entry<S: Scalar>(
        &self,
        p03: S,
        t03: S,
        p4: S,
        n_tc_rad_s: S,
        cp: S,
        gamma: S,
        counter: &ExtrapCounter,
    ) -> TurbinePoint<S> {
        let p03 = floor_re(p03, P_FLOOR_PA);
        let p4 = floor_re(p4, P_FLOOR_PA);
        let t03 = floor_re(t03, T_FLOOR_K);
        let omega = floor_re(n_tc_rad_s, 0.0);
        let cp = floor_re(cp, 1.0);
        let gamma = floor_re(gamma, 1.0 + 1e-6);
        let er = p03 / p4;
        let er_map = floor_re((er - 1.0) / self.scale.pr + 1.0, 1e-6);
        let sqrt_t = t03.sqrt();

        // Reduced speed, held inside the table.
        let n_red = omega / sqrt_t;
        let n_lo = self.n_red[0];
        let n_hi = self.n_red[self.n_red.len() - 1];
        let nr = if n_red.re() < n_lo {
            bump(&counter.turbine_below_min_speed);
            c(n_lo)
        } else if n_red.re() > n_hi {
            bump(&counter.turbine_above_max_speed);
            c(n_hi)
        } else {
            n_red
        };
        let e = er_map.re();
        if e < 1.0 {
            bump(&counter.turbine_reverse_flow);
        } else if e < self.er_table_min {
            bump(&counter.turbine_er_below_table);
        } else if e > self.er_table_max {
            bump(&counter.turbine_er_above_table);
        }
        let i = locate(&self.n_red, nr.re());
        let phi = pchip_local(&self.n_red, i, |k| self.lines[k].phi.eval_clamped(er_map), nr);
        let mdot = phi * turbine_flow_function(er_map) * self.scale.flow * p03 / sqrt_t;

        if er.re() <= 1.0 {
            return TurbinePoint { mdot, power: c(0.0), eta: c(0.0), t04: t03 };
        }
        let k = (gamma - 1.0) / gamma;
        let x = c::<S>(1.0) - (-(er.ln() * k)).exp();
        let dh_s = cp * t03 * x;
        let c_s = (dh_s * 2.0).sqrt();
        let eta = if c_s.re() <= 1e-12 {
            c(0.0)
        } else {
            let u = omega * (0.5 * self.tip_diameter);
            self.eta_from_bsr(u / c_s, counter)
        };
        TurbinePoint { mdot, power: mdot * dh_s * eta, eta, t04: t03 * (c::<S>(1.0) - eta * x) }
    }

    /// Blade speed ratio `BSR = U/c_s`, U = ω D_t/2, c_s = √(2 cp T03 (1 − ER^(−(γ−1)/γ)))
    /// \[-\] (physics.md §9.3); ω \[rad/s\], T03 \[K\], ER = p03/p4 \[-\], cp \[J/(kg K)\], γ \[-\].
    /// Returns +∞ for ER ≤ 1 (no isentropic spouting velocity).
    pub fn blade_speed_ratio(&self, omega: f64, t03: f64, er: f64, cp: f64, gamma: f64) -> f64 {
        let x = 1.0 - er.powf(-(gamma - 1.0) / gamma);
        if x <= 0.0 {
            return f64::INFINITY;
        }
        omega.max(0.0) * 0.5 * self.tip_diameter / (2.0 * cp * t03 * x).sqrt()
    }
}
