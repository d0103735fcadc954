//! Combustion submodels (physics.md §5).
//!
//! * Ignition delay correlations returning τ_id in seconds (Hardenberg–Hase, Wolfer,
//!   Watson, Assanis) and the Livengood–Wu integrand 1/τ_id (§5.3).
//! * [`WhitehouseWay`] preparation and reaction rates (§5.1), the model NTUA used for
//!   the MWM IDI engine.
//! * [`WatsonWiebe`] premixed + diffusion double-Wiebe burn law (§5.2).
//! * [`HiroyasuKadota`] spray Sauter mean diameter and the Whitehouse–Way
//!   preparation-constant scaling K = K_ref (SMD_ref/SMD)^2.5 (§5.4).

use super::{pow_pos, pow_pos_s, soft_floor};
use crate::scalar::Scalar;
use std::f64::consts::PI;

/// Molar gas constant as used by Hardenberg & Hase \[J/(mol K)\].
pub const R_MOLAR_HH: f64 = 8.3143;

/// Molar mass of O2 \[kg/kmol\].
pub const M_O2: f64 = 31.998;

/// One standard atmosphere \[Pa\] (Wolfer's pressure unit).
const ATM_PA: f64 = 101_325.0;

/// Temperature floor of the delay correlations \[K\] (keeps exp(E/T) finite).
const T_FLOOR_K: f64 = 200.0;

/// Pressure floor of the power-law delay correlations \[bar\].
const P_FLOOR_BAR: f64 = 0.1;

/// Crank speed floor where a correlation divides by ω \[rad/s\].
const OMEGA_FLOOR: f64 = 1.0;

/// Hardenberg & Hase (1979, SAE 790493; Heywood 1988 eq. 10.37) ignition delay in
/// crank-angle degrees:
///
/// ```text
/// τ_id \[°CA\] = (0.36 + 0.22 S̄p) · exp[ E_A (1/(R̃ T) − 1/17190) (21.2/(p − 12.4))^0.63 ]
/// E_A = 618 840/(CN + 25) J/mol,  R̃ = 8.3143 J/(mol K),  p in bar
/// ```
///
/// `p_pa` \[Pa\], `t_k` \[K\], `mean_piston_speed` S̄p \[m/s\], `cetane` CN \[-\]. Returns °CA.
/// The correlation needs p > 12.4 bar: `p − 12.4 bar` is softly floored at 0.5 bar, T at
/// 200 K and CN + 25 at 5, so the result stays finite (and very long) at low pressure.
pub fn hardenberg_hase_deg<S: Scalar>(p_pa: S, t_k: S, mean_piston_speed: S, cetane: f64) -> S {
    let e_a = 618_840.0 / (cetane + 25.0).max(5.0);
    let t = soft_floor(t_k, T_FLOOR_K, 10.0);
    let dp = soft_floor(p_pa * 1e-5 - 12.4, 0.5, 0.25);
    let arrh = (t * R_MOLAR_HH).recip() - 1.0 / 17190.0;
    let press = (dp.recip() * 21.2).powf(0.63);
    (arrh * press * e_a).exp() * (mean_piston_speed * 0.22 + 0.36)
}

/// Hardenberg & Hase delay in seconds: `τ [s] = τ[°CA] · (π/180)/ω`, ω \[rad/s\]
/// (softly floored at 1 rad/s); other arguments as [`hardenberg_hase_deg`].
pub fn hardenberg_hase_s<S: Scalar>(p_pa: S, t_k: S, mean_piston_speed: S, cetane: f64, omega: S) -> S {
    hardenberg_hase_deg(p_pa, t_k, mean_piston_speed, cetane) * (PI / 180.0) / soft_floor(omega, OMEGA_FLOOR, 0.5)
}

/// Wolfer (1938; Heywood 1988 Table 10.3): `τ_id [ms] = 0.44 p[atm]^−1.19 exp(4650/T)`.
/// `p_pa` \[Pa\] (converted to atm, floored at ~0.1 bar), `t_k` \[K\] (floored at 200 K).
/// Returns seconds.
pub fn wolfer_s<S: Scalar>(p_pa: S, t_k: S) -> S {
    let p_atm = soft_floor(p_pa, P_FLOOR_BAR * 1e5, 0.05e5) / ATM_PA;
    let t = soft_floor(t_k, T_FLOOR_K, 10.0);
    p_atm.powf(-1.19) * (t.recip() * 4650.0).exp() * 0.44e-3
}

/// Watson, Pilley & Marzouk (1980, SAE 800029): `τ_id [ms] = 3.45 p\[bar\]^−1.02
/// exp(2100/T)`. `p_pa` \[Pa\], `t_k` \[K\] (floored as in [`wolfer_s`]). Returns seconds.
pub fn watson_s<S: Scalar>(p_pa: S, t_k: S) -> S {
    let p_bar = soft_floor(p_pa * 1e-5, P_FLOOR_BAR, 0.05);
    let t = soft_floor(t_k, T_FLOOR_K, 10.0);
    p_bar.powf(-1.02) * (t.recip() * 2100.0).exp() * 3.45e-3
}

/// Assanis, Filipi, Fiveland & Syrimis (2003, J. Eng. Gas Turbines Power 125:450),
/// designed for transients: `τ_id [ms] = 2.4 φ^−0.2 p̄[bar]^−1.02 exp(2100/T̄)`, p̄ and T̄
/// the means over the delay (or instantaneous values in a Livengood–Wu integral).
/// `p_pa` \[Pa\], `t_k` \[K\], `phi` equivalence ratio \[-\] (softly floored at 0.05).
/// Returns seconds.
pub fn assanis_s<S: Scalar>(p_pa: S, t_k: S, phi: S) -> S {
    let p_bar = soft_floor(p_pa * 1e-5, P_FLOOR_BAR, 0.05);
    let t = soft_floor(t_k, T_FLOOR_K, 10.0);
    let phi = soft_floor(phi, 0.05, 0.025);
    phi.powf(-0.2) * p_bar.powf(-1.02) * (t.recip() * 2100.0).exp() * 2.4e-3
}

/// Livengood–Wu integrand `1/τ_id(p(t), T(t))` [1/s]: integrate it as a state from SOI;
/// ignition occurs when the integral reaches 1 (Livengood & Wu 1955; physics.md §5.3).
/// `tau_id_s` \[s\] is floored at 1e-9 s.
pub fn livengood_wu_integrand<S: Scalar>(tau_id_s: S) -> S {
    soft_floor(tau_id_s, 1e-9, 0.0).recip()
}

/// Which ignition-delay correlation to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IgnitionDelayCorrelation {
    /// [`hardenberg_hase_s`] (default; the only one with cetane number and S̄p).
    #[default]
    HardenbergHase,
    /// [`wolfer_s`].
    Wolfer,
    /// [`watson_s`].
    Watson,
    /// [`assanis_s`].
    Assanis,
}

/// Ignition-delay model selection.
///
/// Defaults: Hardenberg–Hase, CN = 45 (physics.md §1 typical diesel 45–50 and the §5.3
/// check case), multiplier 1 (calibration factor on τ_id \[F\]).
#[derive(Clone, Debug)]
pub struct IgnitionDelay {
    /// Correlation.
    pub correlation: IgnitionDelayCorrelation,
    /// Fuel cetane number \[-\] (Hardenberg–Hase only).
    pub cetane_number: f64,
    /// Multiplier on τ_id \[-\].
    pub multiplier: f64,
}

impl Default for IgnitionDelay {
    fn default() -> Self {
        Self { correlation: IgnitionDelayCorrelation::HardenbergHase, cetane_number: 45.0, multiplier: 1.0 }
    }
}

impl IgnitionDelay {
    /// τ_id \[s\] of the selected correlation times `multiplier`; p \[Pa\], T \[K\], φ \[-\],
    /// S̄p \[m/s\], ω \[rad/s\] (arguments a correlation does not use are ignored). The
    /// correlations and their sources are on the functions (physics.md §5.3).
    pub fn tau_s<S: Scalar>(&self, p_pa: S, t_k: S, phi: S, mean_piston_speed: S, omega: S) -> S {
        let tau = match self.correlation {
            IgnitionDelayCorrelation::HardenbergHase => {
                hardenberg_hase_s(p_pa, t_k, mean_piston_speed, self.cetane_number, omega)
            }
            IgnitionDelayCorrelation::Wolfer => wolfer_s(p_pa, t_k),
            IgnitionDelayCorrelation::Watson => watson_s(p_pa, t_k),
            IgnitionDelayCorrelation::Assanis => assanis_s(p_pa, t_k, phi),
        };
        tau * self.multiplier
    }

    /// Livengood–Wu rate `1/τ_id` \[1/s\] for the delay-integral state (Livengood & Wu 1955;
    /// physics.md §5.3); arguments as [`Self::tau_s`].
    pub fn livengood_wu_rate<S: Scalar>(&self, p_pa: S, t_k: S, phi: S, mean_piston_speed: S, omega: S) -> S {
        livengood_wu_integrand(self.tau_s(p_pa, t_k, phi, mean_piston_speed, omega))
    }
}

/// O2 partial pressure `p_O2 = X_O2 p = (Y_O2 M_mix/M_O2) p` \[Pa\]; p \[Pa\], Y_O2 mass
/// fraction \[-\] (floored at 0; linear, so continuous), M_mix mixture molar mass \[kg/kmol\]
/// (physics.md §5.1).
pub fn oxygen_partial_pressure<S: Scalar>(p_pa: S, y_o2: S, molar_mass_mix: S) -> S {
    soft_floor(y_o2, 0.0, 0.0) * molar_mass_mix * p_pa / M_O2
}

/// Whitehouse & Way (1969–70, Proc. IMechE 184(3J); Heywood 1988 §14.4.3; physics.md
/// §5.1) fuel preparation and reaction rates, in SI with ω instead of N:
///
/// ```text
/// P = K · f_K · M_i^(1−x) · M_u^x · p_O2^m                                  \[kg/s\]
/// R = min_s( k_R , 1/τ_min ) · M_pu,   k_R = K' p_O2 exp(−act/T) / (ω sqrt T)   \[kg/s\]
/// dM_u/dt = ṁ_inj − P,   dM_pu/dt = P − R,   ṁ_fuel,b = R
/// ```
///
/// M_i fuel injected so far \[kg\], M_u unprepared fuel \[kg\], M_pu = ∫(P − R)dt prepared
/// but unburned fuel \[kg\], p_O2 \[Pa\], T \[K\], ω crank speed \[rad/s\], f_K an extra factor
/// on K (e.g. the SMD scaling [`preparation_k_factor`]; 1 if unused).
///
/// Limits (made smooth so the rhs can be differentiated): R ∝ M_pu, so it vanishes with
/// the prepared fuel and can never burn more than is prepared; R ∝ p_O2 so it vanishes
/// with the oxygen; the kinetic rate constant k_R is capped by the harmonic blend
/// `k_R/(1 + k_R τ_min)` ≤ 1/τ_min, the smooth form of "R ≤ M_pu/Δt" (physics.md), so
/// the reaction cannot make the system arbitrarily stiff. Negative masses or p_O2 from
/// solver overshoot give P = R = 0.
///
/// Units: K \[s⁻¹ Pa^−m\]; K' \[K^0.5 Pa⁻¹ s⁻²\] (with ω in rad/s; a K' quoted for N in rpm
/// is multiplied by π/30, since K'_N/N = (K'_N π/30)/ω).
///
/// Defaults [F: all to be calibrated against measured heat release or steady-state
/// performance]: x = 2/3 (droplet-surface argument), m = 0.4, act = 7800 K (the commonly
/// quoted values), K = 2.4 s⁻¹Pa^−0.4 (gives a preparation time scale of ~1.5 ms at a
/// prechamber p_O2 of 14 bar), K' = 700 K^0.5 Pa⁻¹ s⁻² (~0.5 ms reaction time at 1800 K,
/// 14 bar O2, 1500 rpm), τ_min = 1e-5 s, ω floor 1 rad/s.
#[derive(Clone, Debug)]
pub struct WhitehouseWay {
    /// Preparation constant K \[s⁻¹ Pa^−m\].
    pub k_prep: f64,
    /// Preparation exponent x \[-\].
    pub x_exp: f64,
    /// Oxygen exponent m \[-\].
    pub m_o2_exp: f64,
    /// Reaction constant K' \[K^0.5 Pa⁻¹ s⁻²\].
    pub k_react: f64,
    /// Activation temperature act \[K\].
    pub act_temp_k: f64,
    /// Minimum reaction time τ_min of the smooth rate cap \[s\].
    pub min_reaction_time_s: f64,
    /// Soft floor of ω in the reaction rate \[rad/s\].
    pub omega_floor: f64,
}

impl Default for WhitehouseWay {
    fn default() -> Self {
        Self {
            k_prep: 2.4,
            x_exp: 2.0 / 3.0,
            m_o2_exp: 0.4,
            k_react: 700.0,
            act_temp_k: 7800.0,
            min_reaction_time_s: 1e-5,
            omega_floor: 1.0,
        }
    }
}

impl WhitehouseWay {
    /// Preparation rate `P = K f_K M_i^(1−x) M_u^x p_O2^m` \[kg/s\] (Whitehouse & Way;
    /// physics.md §5.1).
    /// `m_inj` M_i \[kg\], `m_unprep` M_u \[kg\], `p_o2` \[Pa\], `k_factor` f_K \[-\].
    /// Zero whenever M_i, M_u or p_O2 ≤ 0.
    pub fn preparation_rate<S: Scalar>(&self, m_inj: S, m_unprep: S, p_o2: S, k_factor: S) -> S {
        let x = self.x_exp.clamp(0.0, 1.0);
        let m = self.m_o2_exp;
        // The usual case, every factor well above zero: the three powers as one exponential,
        // exp((1 − x) ln M_i + x ln M_u + m ln p_O2) (three logarithms and one exponential
        // instead of three `powf`, each a logarithm and an exponential; equal to round-off).
        // No fuel injected, or none left unprepared (M_u reaches 0 in finite time, since
        // x < 1): P = 0 exactly, as the product of pow_pos factors would give (one of them is
        // 0 with zero derivative), without the powers of the others. A NaN p_O2 still goes
        // through, so that it reaches the solver's failure report.
        if (m_inj.re() <= 0.0 || m_unprep.re() <= 0.0) && !p_o2.re().is_nan() {
            return S::zero();
        }
        let tiny = super::POW_TINY;
        if x > 0.0 && x < 1.0 && m > 0.0 && m_inj.re() >= tiny && m_unprep.re() >= tiny && p_o2.re() >= tiny {
            let e = m_inj.ln() * (1.0 - x) + m_unprep.ln() * x + p_o2.ln() * m;
            return e.exp() * k_factor * self.k_prep;
        }
        // pow_pos is 0 at and below zero and NaN-free for dual numbers there.
        let mi = if x < 1.0 { pow_pos(m_inj, 1.0 - x) } else { S::one() };
        let mu = if x > 0.0 { pow_pos(m_unprep, x) } else { S::one() };
        mi * mu * pow_pos(p_o2, self.m_o2_exp) * k_factor * self.k_prep
    }

    /// Kinetic rate constant `k_R = K' p_O2 exp(−act/T)/(ω sqrt T)` \[1/s\] (uncapped;
    /// Whitehouse & Way, physics.md §5.1, with ω for N);
    /// p_O2 \[Pa\] (floored at 0), T \[K\] (floored at 200 K), ω \[rad/s\] (floored).
    pub fn reaction_rate_constant<S: Scalar>(&self, p_o2: S, t_k: S, omega: S) -> S {
        let t = soft_floor(t_k, T_FLOOR_K, 10.0);
        let w = soft_floor(omega, self.omega_floor, 0.5 * self.omega_floor);
        // R is linear in p_O2, so the hard floor max(p_O2, 0) is its continuous extension.
        let p = soft_floor(p_o2, 0.0, 0.0);
        p * (t.recip() * (-self.act_temp_k)).exp() / (w * t.sqrt()) * self.k_react
    }

    /// Reaction (burn) rate `R = k_R/(1 + k_R τ_min) · max(M_pu, 0)` \[kg/s\] (Whitehouse
    /// & Way with the smooth cap described on the type; R is linear in M_pu, so the
    /// floor at 0 is its continuous extension). `m_prep_unburned` M_pu \[kg\],
    /// p_O2 \[Pa\], T \[K\], ω \[rad/s\].
    pub fn reaction_rate<S: Scalar>(&self, m_prep_unburned: S, p_o2: S, t_k: S, omega: S) -> S {
        let k = self.reaction_rate_constant(p_o2, t_k, omega);
        let k_eff = k / (k * self.min_reaction_time_s.max(0.0) + 1.0);
        k_eff * soft_floor(m_prep_unburned, 0.0, 0.0)
    }

    /// Both rates (P, R) \[kg/s\] from (M_i, M_pu, M_u, p_O2, T, ω, f_K); see
    /// [`Self::preparation_rate`] and [`Self::reaction_rate`].
    #[allow(clippy::too_many_arguments)]
    pub fn rates<S: Scalar>(
        &self,
        m_inj: S,
        m_prep_unburned: S,
        m_unprep: S,
        p_o2: S,
        t_k: S,
        omega: S,
        k_factor: S,
    ) -> (S, S) {
        (self.preparation_rate(m_inj, m_unprep, p_o2, k_factor), self.reaction_rate(m_prep_unburned, p_o2, t_k, omega))
    }
}

/// Shape constants of one Watson double-Wiebe burn (computed at ignition).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WiebeShape<S> {
    /// Premixed fraction β \[-\], in \[0, 1\].
    pub beta: S,
    /// Premixed exponent K1 \[-\].
    pub k1: S,
    /// Premixed exponent K2 \[-\].
    pub k2: S,
    /// Diffusion coefficient K3 \[-\].
    pub k3: S,
    /// Diffusion exponent K4 \[-\].
    pub k4: S,
}

impl WiebeShape<f64> {
    /// The same constants in the scalar type `S` (constants: zero derivatives).
    pub fn to_scalar<S: Scalar>(&self) -> WiebeShape<S> {
        WiebeShape {
            beta: S::from(self.beta),
            k1: S::from(self.k1),
            k2: S::from(self.k2),
            k3: S::from(self.k3),
            k4: S::from(self.k4),
        }
    }
}

/// Watson, Pilley & Marzouk (1980, SAE 800029; Heywood 1988 §14.4.3; physics.md §5.2)
/// double-Wiebe premixed + diffusion burn law:
///
/// ```text
/// m_b/m_f = β f1(τ) + (1 − β) f2(τ),    τ = (t − t_ign)/Δt_comb
/// f1 = 1 − (1 − τ^K1)^K2,   K1 = 2 + 1.25e-8 (τ_id[ms] N[rpm])^2.4,   K2 = 5000
/// f2 = 1 − exp(−K3 τ^K4),   K3 = 14.2/φ^0.644,   K4 = 0.79 K3^0.25
/// β  = 1 − a φ^b / τ_id[ms]^c,  clamped to \[0, 1\]
/// ```
///
/// f1 is 0 for τ ≤ 0 and 1 for τ ≥ 1; f2 continues past τ = 1 (it reaches
/// 1 − exp(−K3) there), so the cumulative fraction is the exact integral of the rate for
/// all τ.
///
/// Defaults: a = 0.926, b = 0.37, c = 0.26 (Watson; Heywood ranges 0.8–0.95,
/// 0.25–0.45, 0.25–0.5), K2 = 5000, the K1/K3/K4 constants above, Δθ_comb = 125 °CA
/// (Watson's normalisation \[F: 100–140 in codes, calibrate\]). The correlation was fitted
/// on DI engines and over-predicts premixing in an IDI prechamber.
#[derive(Clone, Debug)]
pub struct WatsonWiebe {
    /// β constant a \[-\].
    pub a: f64,
    /// β exponent of φ, b \[-\].
    pub b: f64,
    /// β exponent of τ_id, c \[-\].
    pub c: f64,
    /// K1 constant term \[-\].
    pub k1_base: f64,
    /// K1 coefficient \[-\] (with τ_id in ms, N in rpm).
    pub k1_coeff: f64,
    /// K1 exponent \[-\].
    pub k1_exp: f64,
    /// K2 \[-\].
    pub k2: f64,
    /// K3 coefficient \[-\].
    pub k3_coeff: f64,
    /// K3 exponent of φ \[-\].
    pub k3_exp: f64,
    /// K4 coefficient \[-\].
    pub k4_coeff: f64,
    /// K4 exponent of K3 \[-\].
    pub k4_exp: f64,
    /// Combustion duration Δθ_comb \[°CA\].
    pub duration_deg: f64,
}

impl Default for WatsonWiebe {
    fn default() -> Self {
        Self {
            a: 0.926,
            b: 0.37,
            c: 0.26,
            k1_base: 2.0,
            k1_coeff: 1.25e-8,
            k1_exp: 2.4,
            k2: 5000.0,
            k3_coeff: 14.2,
            k3_exp: 0.644,
            k4_coeff: 0.79,
            k4_exp: 0.25,
            duration_deg: 125.0,
        }
    }
}

impl WatsonWiebe {
    /// Premixed fraction `β = 1 − a φ^b / τ_id[ms]^c`, clamped to \[0, 1\] \[-\] (Watson et al.
    /// 1980; physics.md §5.2).
    /// `phi` \[-\] (floored at 0.01), `tau_id_s` \[s\] (floored at 1 μs). The clamp is hard
    /// (continuous): β is evaluated once per cycle at ignition.
    pub fn premixed_fraction<S: Scalar>(&self, phi: S, tau_id_s: S) -> S {
        let phi = soft_floor(phi, 0.01, 0.005);
        let tau_ms = soft_floor(tau_id_s * 1e3, 1e-3, 5e-4);
        let beta = S::one() - phi.powf(self.b) * tau_ms.powf(-self.c) * self.a;
        if beta.re() < 0.0 {
            S::zero()
        } else if beta.re() > 1.0 {
            S::one()
        } else {
            beta
        }
    }

    /// All shape constants at ignition: β, K1 (τ_id \[s\] → ms, ω \[rad/s\] → rpm), K2, K3,
    /// K4 (formulas on the type).
    pub fn shape<S: Scalar>(&self, phi: S, tau_id_s: S, omega: S) -> WiebeShape<S> {
        let beta = self.premixed_fraction(phi, tau_id_s);
        let n_rpm = omega * (30.0 / PI);
        let k1 = pow_pos(tau_id_s * 1e3 * n_rpm, self.k1_exp) * self.k1_coeff + self.k1_base;
        let phi_f = soft_floor(phi, 0.01, 0.005);
        let k3 = phi_f.powf(-self.k3_exp) * self.k3_coeff;
        let k4 = k3.powf(self.k4_exp) * self.k4_coeff;
        WiebeShape { beta, k1, k2: S::from(self.k2), k3, k4 }
    }

    /// Combustion duration `Δt_comb = Δθ_comb (π/180)/ω` \[s\]; ω \[rad/s\] (floored).
    pub fn duration_s<S: Scalar>(&self, omega: S) -> S {
        soft_floor(omega, OMEGA_FLOOR, 0.5).recip() * (self.duration_deg * PI / 180.0)
    }
}

/// Cumulative burned fraction `m_b/m_f = β f1(τ) + (1 − β) f2(τ)` \[-\] of a Watson
/// double-Wiebe burn at normalised time τ = (t − t_ign)/Δt_comb \[-\] (Watson et al.
/// 1980; formulas on [`WatsonWiebe`]). 0 for τ ≤ 0.
pub fn burned_fraction<S: Scalar>(tau: S, shape: &WiebeShape<S>) -> S {
    if tau.re() <= 0.0 {
        return S::zero();
    }
    let f1 = if tau.re() >= 1.0 {
        S::one()
    } else {
        let u = S::one() - pow_pos_s(tau, shape.k1);
        S::one() - pow_pos_s(u, shape.k2)
    };
    let f2 = S::one() - (-(pow_pos_s(tau, shape.k4) * shape.k3)).exp();
    shape.beta * f1 + (S::one() - shape.beta) * f2
}

/// Burn-rate fraction (Watson et al. 1980), the derivative of [`burned_fraction`] in
/// τ \[-\]:
///
/// ```text
/// d(m_b/m_f)/dτ = β K1 K2 τ^(K1−1) (1 − τ^K1)^(K2−1) + (1 − β) K3 K4 τ^(K4−1) exp(−K3 τ^K4)
/// ```
///
/// \[-\]; the premixed part is 0 outside 0 < τ < 1, the whole rate 0 for τ ≤ 0. Divide
/// by Δt_comb for d/dt.
pub fn burn_rate_fraction<S: Scalar>(tau: S, shape: &WiebeShape<S>) -> S {
    if tau.re() <= 0.0 {
        return S::zero();
    }
    let premixed = if tau.re() >= 1.0 {
        S::zero()
    } else {
        let tk1 = pow_pos_s(tau, shape.k1);
        shape.k1 * shape.k2 * pow_pos_s(tau, shape.k1 - 1.0) * pow_pos_s(S::one() - tk1, shape.k2 - 1.0)
    };
    let tk4 = pow_pos_s(tau, shape.k4);
    let diffusion = shape.k3 * shape.k4 * pow_pos_s(tau, shape.k4 - 1.0) * (-(tk4 * shape.k3)).exp();
    shape.beta * premixed + (S::one() - shape.beta) * diffusion
}

/// Fuel burn rate `ṁ_b = m_f,tot/Δt_comb · d(m_b/m_f)/dτ` \[kg/s\] at time
/// `t_since_ign` after ignition \[s\]; `m_fuel_total` \[kg\], `dt_comb` \[s\] (floored at
/// 1e-6 s). The heat release rate is this times LHV (physics.md §5.2).
pub fn wiebe_burn_rate<S: Scalar>(t_since_ign: S, dt_comb: S, m_fuel_total: S, shape: &WiebeShape<S>) -> S {
    let dt = soft_floor(dt_comb, 1e-6, 0.0);
    burn_rate_fraction(t_since_ign / dt, shape) * m_fuel_total / dt
}

/// Hiroyasu & Kadota (1974, SAE 740715; Heywood 1988 eq. 10.35) spray Sauter mean
/// diameter: `SMD [μm] = A Δp[MPa]^−0.135 ρ_a^0.121 V_f[mm³]^0.131`.
///
/// Default A = 25.1 (pintle nozzle, IDI; [`Self::A_HOLE`] = 23.9 for hole nozzles).
#[derive(Clone, Debug)]
pub struct HiroyasuKadota {
    /// Constant A [μm with Δp in MPa, ρ in kg/m³, V_f in mm³].
    pub a_um: f64,
}

impl Default for HiroyasuKadota {
    fn default() -> Self {
        Self { a_um: Self::A_PINTLE }
    }
}

impl HiroyasuKadota {
    /// A for a pintle nozzle (IDI) \[μm\].
    pub const A_PINTLE: f64 = 25.1;
    /// A for a hole nozzle \[μm\].
    pub const A_HOLE: f64 = 23.9;

    /// SMD \[m\], `SMD = A Δp^−0.135 ρ_a^0.121 V_f^0.131` in the units of the type
    /// (Hiroyasu & Kadota; physics.md §5.4), from the mean injection pressure drop
    /// `dp_inj_pa` \[Pa\] (floored at 0.1 MPa), the gas density `rho_gas` \[kg/m³\] (floored
    /// at 0.1) and the fuel volume per stroke (per hole) `v_fuel_m3` \[m³\] (floored at
    /// 1e-3 mm³), so SMD > 0.
    pub fn smd_m<S: Scalar>(&self, dp_inj_pa: S, rho_gas: S, v_fuel_m3: S) -> S {
        let dp_mpa = soft_floor(dp_inj_pa * 1e-6, 0.1, 0.05);
        let rho = soft_floor(rho_gas, 0.1, 0.05);
        let v_mm3 = soft_floor(v_fuel_m3 * 1e9, 1e-3, 5e-4);
        dp_mpa.powf(-0.135) * rho.powf(0.121) * v_mm3.powf(0.131) * (self.a_um * 1e-6)
    }
}

/// NTUA coupling of spray quality to Whitehouse–Way preparation (physics.md §5.1/§5.4,
/// per the source papers \[F\]): `K/K_ref = (SMD_ref/SMD)^n` \[-\], n = 2.5 in the source
/// papers; SMD values \[m\] (the current one floored at 0.1 μm). Pass the result as
/// `k_factor` to [`WhitehouseWay::preparation_rate`].
pub fn preparation_k_factor<S: Scalar>(smd_ref_m: f64, smd_m: S, exponent: f64) -> S {
    (soft_floor(smd_m, 1e-7, 0.0).recip() * smd_ref_m).powf(exponent)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;

    const OMEGA_1500: f64 = 1500.0 * PI / 30.0;

    /// physics.md §5.3 check state: T_im 320 K, p_im 2 bar, CR 17.7, n = 1.35.
    fn check_state() -> (f64, f64) {
        let cr: f64 = 17.7;
        (2e5 * cr.powf(1.35), 320.0 * cr.powf(0.35))
    }

    #[test]
    // 3.14 below is the Hardenberg–Hase check value in °CA, not π.
    #[allow(clippy::approx_constant)]
    fn ignition_delay_check_values() {
        let (p, t) = check_state();
        assert!((p - 96.8e5).abs() < 0.05e5 && (t - 875.0).abs() < 0.5);
        let hh = hardenberg_hase_deg(p, t, 9.0, 45.0);
        assert!((hh - 3.14).abs() < 0.01, "HH {hh} °CA");
        let hh_s = hardenberg_hase_s(p, t, 9.0, 45.0, OMEGA_1500);
        assert!((hh_s - 0.349e-3).abs() < 0.002e-3, "HH {hh_s} s");
        let w = wolfer_s(p, t);
        assert!((w - 0.394e-3).abs() < 0.002e-3, "Wolfer {w}");
        let wa = watson_s(p, t);
        assert!((wa - 0.359e-3).abs() < 0.002e-3, "Watson {wa}");
        let a = assanis_s(p, t, 0.6);
        assert!((a - 0.276e-3).abs() < 0.002e-3, "Assanis {a}");
        let id = IgnitionDelay { correlation: IgnitionDelayCorrelation::Watson, ..Default::default() };
        assert!((id.tau_s(p, t, 0.6, 9.0, OMEGA_1500) - wa).abs() < 1e-15);
        assert!((id.livengood_wu_rate(p, t, 0.6, 9.0, OMEGA_1500) - 1.0 / wa).abs() < 1e-6);
        let id = IgnitionDelay::default();
        assert!((id.tau_s(p, t, 0.6, 9.0, OMEGA_1500) - hh_s).abs() < 1e-15);
    }

    #[test]
    fn ignition_delay_trends_and_robustness() {
        let (p, t) = check_state();
        // hotter / denser → shorter; higher cetane → shorter
        assert!(watson_s(p, t + 100.0) < watson_s(p, t));
        assert!(hardenberg_hase_deg(p, t + 100.0, 9.0, 45.0) < hardenberg_hase_deg(p, t, 9.0, 45.0));
        assert!(hardenberg_hase_deg(p * 1.5, t, 9.0, 45.0) < hardenberg_hase_deg(p, t, 9.0, 45.0));
        assert!(hardenberg_hase_deg(p, t, 9.0, 55.0) < hardenberg_hase_deg(p, t, 9.0, 45.0));
        // atmospheric / cold / zero inputs: finite, positive, NaN-free derivatives
        for &(pp, tt) in &[(1e5, 300.0), (0.0, 0.0), (-1e5, -10.0), (1e7, 3000.0)] {
            let pd = Dual64::new(pp, 1.0);
            let td = Dual64::new(tt, 1.0);
            let z = Dual64::new(0.0, 1.0);
            for v in [
                hardenberg_hase_s(pd, td, z, 45.0, z),
                wolfer_s(pd, td),
                watson_s(pd, td),
                assanis_s(pd, td, z),
                livengood_wu_integrand(watson_s(pd, td)),
            ] {
                assert!(v.re.is_finite() && v.re > 0.0 && v.eps.is_finite(), "{pp} {tt}: {v:?}");
            }
        }
    }

    #[test]
    fn livengood_wu_integral_reaches_one_at_tau() {
        // constant conditions: ∫ dt/τ reaches 1 at t = τ
        let (p, t) = check_state();
        let tau = watson_s(p, t);
        let n = 1000;
        let dt = tau / n as f64;
        let integral: f64 = (0..n).map(|_| livengood_wu_integrand(watson_s(p, t)) * dt).sum();
        assert!((integral - 1.0).abs() < 1e-9);
    }

    #[test]
    fn whitehouse_way_rates() {
        let ww = WhitehouseWay::default();
        let p_o2 = 14e5;
        // nothing injected → no preparation; nothing prepared → no burning
        assert_eq!(ww.preparation_rate(0.0, 0.0, p_o2, 1.0), 0.0);
        assert_eq!(ww.preparation_rate(1e-4, 0.0, p_o2, 1.0), 0.0);
        assert_eq!(ww.reaction_rate(-1e-6, p_o2, 1800.0, OMEGA_1500), 0.0);
        // no oxygen → neither
        assert_eq!(ww.preparation_rate(1e-4, 1e-4, 0.0, 1.0), 0.0);
        assert!(ww.reaction_rate(1e-5, 0.0, 1800.0, OMEGA_1500).abs() < 1e-20);
        // formula
        let m = 1.9e-4;
        let p = ww.preparation_rate(m, 0.5 * m, p_o2, 1.0);
        let want = 2.4 * m.powf(1.0 / 3.0) * (0.5 * m).powf(2.0 / 3.0) * p_o2.powf(0.4);
        assert!((p - want).abs() < 1e-12 * want);
        // The one-exponential form holds down to the pow_pos fade (1e-30): same formula there,
        // and its dual part is the analytic ∂P/∂M_u = x P / M_u.
        let tiny_mu = 2e-30;
        let p_tiny = ww.preparation_rate(m, tiny_mu, p_o2, 1.0);
        let want_tiny = 2.4 * m.powf(1.0 / 3.0) * tiny_mu.powf(2.0 / 3.0) * p_o2.powf(0.4);
        assert!((p_tiny - want_tiny).abs() < 1e-12 * want_tiny, "{p_tiny} vs {want_tiny}");
        let pd = ww.preparation_rate(Dual64::from(m), Dual64::new(0.5 * m, 1.0), Dual64::from(p_o2), Dual64::from(1.0));
        assert!((pd.eps - 2.0 / 3.0 * p / (0.5 * m)).abs() < 1e-12 * pd.eps, "{}", pd.eps);
        // preparation time scale ~ ms
        let tscale = m / p;
        assert!((3e-4..5e-3).contains(&tscale), "prep time {tscale}");
        // reaction: increases with T, capped by 1/τ_min
        let r1 = ww.reaction_rate(1e-5, p_o2, 1200.0, OMEGA_1500);
        let r2 = ww.reaction_rate(1e-5, p_o2, 2000.0, OMEGA_1500);
        assert!(r2 > r1 && r1 > 0.0);
        let fast = WhitehouseWay { k_react: 1e12, ..Default::default() };
        let r = fast.reaction_rate(1e-5, p_o2, 2000.0, OMEGA_1500);
        assert!(r <= 1e-5 / fast.min_reaction_time_s * (1.0 + 1e-9));
        assert!(r > 0.99 * 1e-5 / fast.min_reaction_time_s);
        // SMD coupling
        let p2 = ww.preparation_rate(m, 0.5 * m, p_o2, 2.0);
        assert!((p2 - 2.0 * p).abs() < 1e-12 * p);
        // dual numbers at the boundaries
        let z = Dual64::new(0.0, 1.0);
        let (pp, rr) = ww.rates(z, z, z, z, Dual64::new(0.0, 1.0), z, Dual64::from(1.0));
        assert!(pp.eps.is_finite() && rr.eps.is_finite());
        let po2: f64 = oxygen_partial_pressure(80e5, 0.2329, 28.85);
        assert!((po2 - 0.21 * 80e5).abs() < 0.001 * 80e5);
    }

    #[test]
    fn dual_derivatives_match_finite_differences() {
        let ww = WhitehouseWay::default();
        let f = |t: Dual64| {
            let (p, r) = ww.rates(
                Dual64::from(1e-4),
                Dual64::from(2e-5),
                Dual64::from(5e-5),
                Dual64::from(14e5),
                t,
                Dual64::from(OMEGA_1500),
                Dual64::from(1.0),
            );
            p + r + hardenberg_hase_s(Dual64::from(80e5), t, Dual64::from(9.0), 45.0, Dual64::from(OMEGA_1500)) * 1e-3
        };
        let t = 1100.0;
        let d = f(Dual64::new(t, 1.0)).eps;
        let fd = (f(Dual64::from(t + 1e-3)).re - f(Dual64::from(t - 1e-3)).re) / 2e-3;
        assert!((d - fd).abs() < 1e-6 * fd.abs(), "{d} vs {fd}");
    }

    #[test]
    fn watson_check_values() {
        let ww = WatsonWiebe::default();
        let s = ww.shape(0.6, 0.35e-3, OMEGA_1500);
        assert!((s.k1 - 2.042).abs() < 5e-4, "K1 {}", s.k1);
        assert!((s.k3 - 19.73).abs() < 0.01, "K3 {}", s.k3);
        assert!((s.k4 - 1.665).abs() < 5e-4, "K4 {}", s.k4);
        assert_eq!(s.beta, 0.0);
        let beta = ww.premixed_fraction(0.6_f64, 1e-3);
        assert!((beta - 0.233).abs() < 5e-4, "beta {beta}");
        // duration 125 °CA at 1500 rpm = 13.9 ms
        assert!((ww.duration_s(OMEGA_1500) - 125.0 / 9000.0).abs() < 1e-12);
    }

    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let n = n + n % 2;
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            let x = a + h * i as f64;
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
        }
        s * h / 3.0
    }

    #[test]
    fn cumulative_fraction_integrates_rate() {
        let ww = WatsonWiebe::default();
        for (phi, tau_id) in [(0.6, 1e-3), (0.4, 2e-3), (0.6, 0.35e-3)] {
            let s = ww.shape(phi, tau_id, OMEGA_1500);
            for tau_end in [0.02, 0.1, 0.5, 1.0, 1.3] {
                let q = simpson(|t| burn_rate_fraction(t, &s), 0.0, tau_end, 400_000);
                let f = burned_fraction(tau_end, &s);
                assert!((q - f).abs() < 1e-6, "φ {phi} τid {tau_id} τ {tau_end}: {q} vs {f}");
            }
            // nearly complete at the end of the duration
            assert!(burned_fraction(1.0, &s) > 0.999);
            // the AD derivative of the cumulative fraction is the rate
            for &t in &[0.01, 0.2, 0.7] {
                let d = burned_fraction(
                    Dual64::new(t, 1.0),
                    &WiebeShape {
                        beta: Dual64::from(s.beta),
                        k1: Dual64::from(s.k1),
                        k2: Dual64::from(s.k2),
                        k3: Dual64::from(s.k3),
                        k4: Dual64::from(s.k4),
                    },
                );
                let r = burn_rate_fraction(t, &s);
                assert!((d.eps - r).abs() < 1e-8 * r.max(1.0));
            }
        }
        let s = ww.shape(0.6, 1e-3, OMEGA_1500);
        assert_eq!(burn_rate_fraction(-0.1, &s), 0.0);
        assert_eq!(burned_fraction(-0.1, &s), 0.0);
        let dt = ww.duration_s(OMEGA_1500);
        let rate = wiebe_burn_rate(0.1 * dt, dt, 0.19e-3, &s);
        assert!((rate - burn_rate_fraction(0.1, &s) * 0.19e-3 / dt).abs() < 1e-15);
    }

    #[test]
    fn hiroyasu_kadota_check_value() {
        let hk = HiroyasuKadota::default();
        let smd = hk.smd_m(25e6_f64, 20.0, 225e-9);
        assert!((smd * 1e6 - 47.0).abs() < 0.6, "SMD {} μm", smd * 1e6);
        // finer spray → faster preparation, K ∝ SMD^-2.5
        let k = preparation_k_factor(smd, 0.5 * smd, 2.5);
        assert!((k - 2.0_f64.powf(2.5)).abs() < 1e-12);
        assert!((preparation_k_factor(smd, smd, 2.5) - 1.0).abs() < 1e-12);
        let d = hk.smd_m(Dual64::new(0.0, 1.0), Dual64::new(0.0, 1.0), Dual64::new(0.0, 1.0));
        assert!(d.re > 0.0 && d.eps.is_finite());
        // higher injection pressure → smaller drops
        assert!(hk.smd_m(40e6, 20.0, 225e-9) < smd);
    }
}
