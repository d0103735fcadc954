//! Engine-oil dynamic viscosity from the Vogel equation (physics.md §8).
//!
//! `μ(T) = C1 · exp(C2 / (T_C + C3))` with μ in Pa s, T_C the oil temperature in °C,
//! C2 and C3 in °C. Monograde constants: Seireg & Dandage (1982), as reproduced in
//! Shigley's *Mechanical Engineering Design* (journal-bearing chapter), converted to SI
//! and °C in physics.md §8.1 \[V\]. Multigrade constants: Vogel fits made for physics.md
//! §8.2 through typical commercial KV40/KV100 data and a Walther extrapolation to
//! 150 °C (about ±15 % uncertainty, low-shear values) \[F inputs\].

use crate::scalar::{Scalar, c};

/// Lowest oil temperature accepted by the Vogel evaluation \[°C\]. Below about −40 °C the
/// fits are far outside their data, and as `T_C → −C3` the exponent diverges; clamping
/// keeps μ finite for every finite input.
const T_MIN_C: f64 = -40.0;

/// Kelvin to degrees Celsius offset \[K\].
const KELVIN_OFFSET: f64 = 273.15;

/// Oil grades with tabulated Vogel constants (physics.md §8.1 and §8.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OilGrade {
    /// SAE 10 monograde (Seireg & Dandage).
    Sae10,
    /// SAE 20 monograde (Seireg & Dandage).
    Sae20,
    /// SAE 30 monograde (Seireg & Dandage); the source papers' reference oil.
    Sae30,
    /// SAE 40 monograde (Seireg & Dandage).
    Sae40,
    /// SAE 50 monograde (Seireg & Dandage).
    Sae50,
    /// SAE 10W-30 multigrade (physics.md fit, \[F\] inputs).
    Sae10W30,
    /// SAE 15W-40 multigrade (physics.md fit, \[F\] inputs).
    Sae15W40,
    /// SAE 20W-50 multigrade (physics.md fit, \[F\] inputs).
    Sae20W50,
}

/// Vogel constants `μ = c1 exp(c2/(T_C + c3))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VogelConstants {
    /// Pre-exponential factor C1 \[Pa s\].
    pub c1_pa_s: f64,
    /// Temperature coefficient C2 \[°C\].
    pub c2_c: f64,
    /// Temperature offset C3 \[°C\].
    pub c3_c: f64,
}

impl OilGrade {
    /// All tabulated grades, monogrades first.
    pub const ALL: [OilGrade; 8] = [
        OilGrade::Sae10,
        OilGrade::Sae20,
        OilGrade::Sae30,
        OilGrade::Sae40,
        OilGrade::Sae50,
        OilGrade::Sae10W30,
        OilGrade::Sae15W40,
        OilGrade::Sae20W50,
    ];

    /// Parse a grade name. Case-insensitive; an optional leading "SAE", spaces,
    /// hyphens and underscores are ignored, so "SAE 30", "sae30", "30", "10W-30",
    /// "SAE 15W-40" and "20w50" are all accepted. Returns `None` for unknown grades.
    pub fn from_name(name: &str) -> Option<Self> {
        let norm: String =
            name.chars().filter(|ch| !matches!(ch, ' ' | '-' | '_' | '\t')).flat_map(char::to_uppercase).collect();
        let key = norm.strip_prefix("SAE").unwrap_or(&norm);
        match key {
            "10" => Some(OilGrade::Sae10),
            "20" => Some(OilGrade::Sae20),
            "30" => Some(OilGrade::Sae30),
            "40" => Some(OilGrade::Sae40),
            "50" => Some(OilGrade::Sae50),
            "10W30" => Some(OilGrade::Sae10W30),
            "15W40" => Some(OilGrade::Sae15W40),
            "20W50" => Some(OilGrade::Sae20W50),
            _ => None,
        }
    }

    /// Canonical display name, e.g. "SAE 30", "SAE 15W-40".
    pub fn name(self) -> &'static str {
        match self {
            OilGrade::Sae10 => "SAE 10",
            OilGrade::Sae20 => "SAE 20",
            OilGrade::Sae30 => "SAE 30",
            OilGrade::Sae40 => "SAE 40",
            OilGrade::Sae50 => "SAE 50",
            OilGrade::Sae10W30 => "SAE 10W-30",
            OilGrade::Sae15W40 => "SAE 15W-40",
            OilGrade::Sae20W50 => "SAE 20W-50",
        }
    }

    /// Vogel constants of the grade (physics.md §8.1 table for monogrades, §8.2 for
    /// multigrades).
    pub fn vogel(self) -> VogelConstants {
        let (c1_pa_s, c2_c, c3_c) = match self {
            OilGrade::Sae10 => (1.0894e-4, 643.1, 70.56),
            OilGrade::Sae20 => (9.3769e-5, 706.4, 70.56),
            OilGrade::Sae30 => (9.7216e-5, 755.6, 70.56),
            OilGrade::Sae40 => (8.3427e-5, 819.1, 70.56),
            OilGrade::Sae50 => (1.1721e-4, 838.7, 70.56),
            OilGrade::Sae10W30 => (7.1745e-5, 1009.1, 109.4),
            OilGrade::Sae15W40 => (7.3301e-5, 1072.0, 109.8),
            OilGrade::Sae20W50 => (7.1042e-5, 1117.6, 106.7),
        };
        VogelConstants { c1_pa_s, c2_c, c3_c }
    }
}

impl VogelConstants {
    /// Vogel viscosity `μ = C1 exp(C2/(T_C + C3))` \[Pa s\] at oil temperature
    /// `t_oil_k` \[K\] (converted to °C, clamped below at −40 °C so μ stays finite).
    /// Generic so an oil-temperature state can be differentiated.
    /// Source: Vogel equation, constants per physics.md §8.
    pub fn viscosity<S: Scalar>(&self, t_oil_k: S) -> S {
        let t_c = t_oil_k - KELVIN_OFFSET;
        // Hard clamp on the real part: continuous, and only active far outside the
        // engine's range (it protects against T_C + C3 → 0).
        let t_c = if t_c.re() < T_MIN_C { c(T_MIN_C) } else { t_c };
        ((t_c + self.c3_c).recip() * self.c2_c).exp() * self.c1_pa_s
    }
}

/// Dynamic viscosity μ \[Pa s\] of `grade` at oil temperature `t_oil_k` \[K\]:
/// `μ = C1 exp(C2/(T_C + C3))`, T_C = T − 273.15 °C (Vogel; Seireg & Dandage 1982
/// constants for monogrades, physics.md §8.2 fits for multigrades). Temperatures below
/// −40 °C are clamped to −40 °C.
pub fn viscosity_pa_s(grade: OilGrade, t_oil_k: f64) -> f64 {
    grade.vogel().viscosity(t_oil_k)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (grade, μ40, μ90, μ100) in mPa s from physics.md §8.1/§8.2.
    const TABLE: [(OilGrade, f64, f64, f64); 8] = [
        (OilGrade::Sae10, 36.6, 5.98, 4.73),
        (OilGrade::Sae20, 55.9, 7.64, 5.90),
        (OilGrade::Sae30, 90.3, 10.75, 8.16),
        (OilGrade::Sae40, 137.7, 13.71, 10.16),
        (OilGrade::Sae50, 230.9, 21.75, 16.01),
        (OilGrade::Sae10W30, 61.7, 11.33, 8.89),
        (OilGrade::Sae15W40, 94.1, 15.69, 12.15),
        (OilGrade::Sae20W50, 144.5, 20.85, 15.84),
    ];

    #[test]
    fn table_values() {
        for (g, m40, m90, m100) in TABLE {
            for (tc, want) in [(40.0, m40), (90.0, m90), (100.0, m100)] {
                let got = viscosity_pa_s(g, tc + 273.15) * 1e3;
                // the table's μ values and the rounded (5-digit) constants agree to 0.26 %
                // at worst (10W-30 at 40 °C), so compare at 0.3 %
                assert!(((got - want) / want).abs() < 3e-3, "{} at {tc} °C: {got} vs {want}", g.name());
            }
        }
    }

    #[test]
    fn sae30_at_90c() {
        let mu = viscosity_pa_s(OilGrade::Sae30, 363.15);
        assert!((mu - 10.75e-3).abs() < 0.01e-3);
    }

    #[test]
    fn names() {
        assert_eq!(OilGrade::from_name("SAE 30"), Some(OilGrade::Sae30));
        assert_eq!(OilGrade::from_name("sae30"), Some(OilGrade::Sae30));
        assert_eq!(OilGrade::from_name("10W-30"), Some(OilGrade::Sae10W30));
        assert_eq!(OilGrade::from_name("SAE 15W-40"), Some(OilGrade::Sae15W40));
        assert_eq!(OilGrade::from_name("20w50"), Some(OilGrade::Sae20W50));
        assert_eq!(OilGrade::from_name("SAE 5W-30"), None);
        assert_eq!(OilGrade::from_name(""), None);
        for g in OilGrade::ALL {
            assert_eq!(OilGrade::from_name(g.name()), Some(g));
        }
    }

    #[test]
    fn monotone_and_finite_when_cold() {
        for g in OilGrade::ALL {
            let mut prev = f64::INFINITY;
            for t in (200..450).step_by(5) {
                let mu = viscosity_pa_s(g, t as f64);
                assert!(mu.is_finite() && mu > 0.0);
                assert!(mu <= prev);
                prev = mu;
            }
        }
    }
}
