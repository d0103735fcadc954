//! In-cylinder heat transfer and wall conduction (physics.md §6).
//!
//! * [`Annand`] (Annand 1963) with a choice of gas viscosity ([`GasViscosity`]) and a
//!   radiation term active only during combustion; a prechamber variant with the
//!   velocity scale `max(S̄p, |u_th|)`.
//! * [`Woschni`] (Woschni 1967) with its phase-dependent C1, C2 and the motored
//!   pressure.
//! * [`wall_heat_flow`], [`radiation_heat_flow`] and the lumped two-node wall
//!   ([`WallParams`], [`wall_node_rates`]).
//!
//! Heat flows are positive from gas to wall.

use super::{pow_pos, soft_clamp, soft_floor};
use crate::scalar::{Scalar, smooth_abs, smooth_max};

/// Stefan–Boltzmann constant σ \[W/(m² K⁴)\].
pub const STEFAN_BOLTZMANN: f64 = 5.670374419e-8;

/// Temperature floor used inside the property correlations \[K\]: keeps T^0.7, T^−0.55
/// finite and differentiable for any finite input (never active in an engine).
const T_FLOOR_K: f64 = 100.0;

/// Pressure floor used inside the correlations \[Pa\].
const P_FLOOR_PA: f64 = 100.0;

/// Sutherland's law for air: `μ = 1.458e-6 T^1.5 / (T + 110.4)` \[Pa s\], T \[K\]
/// (Sutherland 1893; constants for air as in White, *Viscous Fluid Flow*; physics.md §6.1).
pub fn viscosity_sutherland<S: Scalar>(t_k: S) -> S {
    let t = soft_floor(t_k, T_FLOOR_K, 10.0);
    t.powf(1.5) * 1.458e-6 / (t + 110.4)
}

/// Heywood's power law for air and combustion products:
/// `μ = 3.3e-7 T^0.7 / (1 + 0.027 φ)` \[Pa s\], T \[K\], φ fuel/air equivalence ratio \[-\]
/// (Heywood 1988 §4.8 / App. D; physics.md §6.1). φ is floored at 0.
pub fn viscosity_heywood<S: Scalar>(t_k: S, phi: S) -> S {
    let t = soft_floor(t_k, T_FLOOR_K, 10.0);
    t.powf(0.7) * 3.3e-7 / (soft_floor(phi, 0.0, 0.01) * 0.027 + 1.0)
}

/// Which gas-viscosity law the Annand Reynolds number uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GasViscosity {
    /// [`viscosity_heywood`] (composition-aware through φ). Default.
    #[default]
    Heywood,
    /// [`viscosity_sutherland`] (air; ignores φ).
    Sutherland,
}

impl GasViscosity {
    /// Gas dynamic viscosity μ \[Pa s\] at T \[K\] and equivalence ratio φ \[-\], by
    /// [`viscosity_heywood`] or [`viscosity_sutherland`] (physics.md §6.1).
    pub fn viscosity<S: Scalar>(self, t_k: S, phi: S) -> S {
        match self {
            GasViscosity::Heywood => viscosity_heywood(t_k, phi),
            GasViscosity::Sutherland => viscosity_sutherland(t_k),
        }
    }
}

/// Convective wall heat flow `Q̇ = h A (T_g − T_w)` \[W\], positive gas → wall;
/// h \[W/(m² K)\], A \[m²\], T \[K\] (Newton's law of cooling).
pub fn wall_heat_flow<S: Scalar>(h: S, area: S, t_gas: S, t_wall: S) -> S {
    h * area * (t_gas - t_wall)
}

/// Radiative wall heat flow `Q̇ = c A (T_g⁴ − T_w⁴)` \[W\] (Annand 1963 form);
/// c \[W/(m² K⁴)\] (e.g. 0.576 σ = 3.27e-8 for diesel combustion), A \[m²\], T \[K\].
pub fn radiation_heat_flow<S: Scalar>(c_rad: S, area: S, t_gas: S, t_wall: S) -> S {
    c_rad * area * (t_gas.powi(4) - t_wall.powi(4))
}

/// Velocity scale for the prechamber heat transfer: `max(S̄p, |u_th|)`, done as
/// `smooth_max(S̄p, smooth_abs(u_th, ε), ε)` \[m/s\] so that it is C∞ through throat flow
/// reversal (physics.md §6.1, "common practice" \[F\]). `eps` \[m/s\] (e.g. 0.1).
pub fn prechamber_velocity_scale<S: Scalar>(mean_piston_speed: S, u_throat: S, eps: f64) -> S {
    smooth_max(mean_piston_speed, smooth_abs(u_throat, eps), eps)
}

/// Annand (1963, Proc. IMechE 177:973; Heywood 1988 ch. 12; physics.md §6.1):
///
/// ```text
/// q̇/A = a (k/L) Re^b (T − T_w) + c (T⁴ − T_w⁴),   Re = ρ v L / μ,   ρ = p/(R T),
/// k = μ c_p / Pr
/// ```
///
/// with v = S̄p and L = B in the cylinder. μ(T) is [`GasViscosity::Heywood`] by default
/// (μ = 3.3e-7 T^0.7/(1 + 0.027φ)), or Sutherland's law for air.
///
/// Defaults: a = 0.45 (physics.md: 0.35–0.8, 0.4–0.5 typical 4-stroke diesel; NTUA's
/// value unknown, calibrate \[F\]), b = 0.7, c = 0.576 σ = 3.27e-8 W/(m² K⁴) during
/// combustion and 0 otherwise (Annand's diesel value, radiation only while burning),
/// Pr = 0.7, velocity floor 0.01 m/s (keeps Re > 0 at standstill).
#[derive(Clone, Debug)]
pub struct Annand {
    /// Convective constant a \[-\].
    pub a: f64,
    /// Reynolds exponent b \[-\].
    pub b: f64,
    /// Radiation constant during combustion \[W/(m² K⁴)\].
    pub c_rad_combustion: f64,
    /// Radiation constant outside combustion \[W/(m² K⁴)\].
    pub c_rad_other: f64,
    /// Prandtl number \[-\].
    pub prandtl: f64,
    /// Gas-viscosity law.
    pub viscosity: GasViscosity,
    /// Soft lower bound of the velocity scale \[m/s\].
    pub velocity_floor: f64,
}

impl Default for Annand {
    fn default() -> Self {
        Self {
            a: 0.45,
            b: 0.7,
            c_rad_combustion: 0.576 * STEFAN_BOLTZMANN,
            c_rad_other: 0.0,
            prandtl: 0.7,
            viscosity: GasViscosity::Heywood,
            velocity_floor: 0.01,
        }
    }
}

impl Annand {
    /// Convective coefficient `h = a (k/L) Re^b` \[W/(m² K)\] (Annand 1963).
    ///
    /// `p` \[Pa\], `t_gas` \[K\], `r_gas` specific gas constant \[J/(kg K)\], `cp` \[J/(kg K)\],
    /// `phi` equivalence ratio \[-\] (only for the Heywood viscosity), `velocity` the
    /// velocity scale \[m/s\] (S̄p for the cylinder), `length` the length scale \[m\]
    /// (bore for the cylinder).
    #[allow(clippy::too_many_arguments)]
    pub fn h<S: Scalar>(&self, p: S, t_gas: S, r_gas: S, cp: S, phi: S, velocity: S, length: f64) -> S {
        let t = soft_floor(t_gas, T_FLOOR_K, 10.0);
        let p = soft_floor(p, P_FLOOR_PA, 10.0);
        let rho = p / (r_gas * t);
        let mu = self.viscosity.viscosity(t, phi);
        let v = soft_floor(velocity, self.velocity_floor, 0.5 * self.velocity_floor);
        let re = rho * v * length / mu;
        let k = mu * cp / self.prandtl;
        k / length * pow_pos(re, self.b) * self.a
    }

    /// Prechamber variant: [`Self::h`] with velocity `max(S̄p, |u_th|)`
    /// ([`prechamber_velocity_scale`], 0.1 m/s smoothing) and length `d_pc`, the
    /// prechamber equivalent diameter \[m\] (physics.md §6.1 \[F: common practice\]).
    /// `u_throat` \[m/s\] is the throat velocity ṁ_th/(ρ_up C_d A_th) of either sign.
    #[allow(clippy::too_many_arguments)]
    pub fn h_prechamber<S: Scalar>(
        &self,
        p: S,
        t_gas: S,
        r_gas: S,
        cp: S,
        phi: S,
        mean_piston_speed: S,
        u_throat: S,
        d_pc: f64,
    ) -> S {
        let v = prechamber_velocity_scale(mean_piston_speed, u_throat, 0.1);
        self.h(p, t_gas, r_gas, cp, phi, v, d_pc)
    }

    /// Radiation constant `c = c_other + (c_comb − c_other) w` \[W/(m² K⁴)\] for a
    /// combustion weight `w` (1 while burning, 0 otherwise; clamped to \[0, 1\]) \[-\]: Annand's
    /// c during combustion only (physics.md §6.1); the linear blend is the project's, so
    /// the engine may pass a smooth weight (e.g. a smoothstep of the burn rate) to avoid a
    /// jump in the heat flux at start/end of combustion.
    pub fn radiation_constant<S: Scalar>(&self, combustion_weight: S) -> S {
        let w = soft_clamp(combustion_weight, 0.0, 1.0, 0.0);
        w * (self.c_rad_combustion - self.c_rad_other) + self.c_rad_other
    }

    /// Total Annand wall heat flow `h A (T − T_w) + c(w) A (T⁴ − T_w⁴)` \[W\], positive
    /// gas → wall; h from [`Self::h`] \[W/(m² K)\], A \[m²\], T \[K\], w as in
    /// [`Self::radiation_constant`].
    pub fn heat_flow<S: Scalar>(&self, h: S, area: S, t_gas: S, t_wall: S, combustion_weight: S) -> S {
        wall_heat_flow(h, area, t_gas, t_wall)
            + radiation_heat_flow(self.radiation_constant(combustion_weight), area, t_gas, t_wall)
    }
}

/// Phase of the cycle, selecting Woschni's C1 and C2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WoschniPhase {
    /// Valves open (EVO → IVC): C1 = 6.18 (+0.417 swirl), C2 = 0.
    GasExchange,
    /// Closed, before combustion: C1 = 2.28 (+0.308 swirl), C2 = `c2_compression` (0).
    Compression,
    /// Closed, combustion and expansion: C1 = 2.28 (+0.308 swirl), C2 = `c2_combustion`.
    CombustionExpansion,
}

/// Reference state for Woschni's combustion velocity term, usually taken at IVC.
#[derive(Clone, Debug)]
pub struct WoschniReference {
    /// Swept volume of the cylinder V_d \[m³\].
    pub v_d_m3: f64,
    /// Reference pressure p_r \[Pa\].
    pub p_r_pa: f64,
    /// Reference temperature T_r \[K\].
    pub t_r_k: f64,
    /// Reference volume V_r \[m³\].
    pub v_r_m3: f64,
}

/// Woschni (1967, SAE 670931; Heywood 1988 eq. 12.19; physics.md §6.2, as implemented
/// in OpenWAM `TCilindro4T.cpp`):
///
/// ```text
/// h = 3.26 B^−0.2 p[kPa]^0.8 T^−0.55 w^0.8                     \[W/(m² K)\]
/// w = C1 S̄p + C2 (V_d T_r / (p_r V_r)) (p − p_mot)             \[m/s\]
/// p_mot = p_r (V_r/V)^n
/// ```
///
/// Defaults: coefficient 3.26; C1 = 6.18 (gas exchange) / 2.28 (closed); swirl terms
/// 0.417 / 0.308 times `swirl_ratio` = v_s/S̄p (default 0, no swirl data); C2 = 0 in
/// compression, 6.22e-3 m/(s K) in combustion/expansion (divided-chamber/IDI value;
/// 3.24e-3 for DI); motored polytropic index n = 1.36 (OpenWAM). `p − p_mot` is softly
/// floored at 0 (1 kPa band) so heat loss in a late expansion cannot make w smaller than
/// the motored value, and w is softly floored at 0.1 m/s.
#[derive(Clone, Debug)]
pub struct Woschni {
    /// Leading coefficient \[W/(m² K) with p in kPa, B in m\].
    pub coeff: f64,
    /// C1 during gas exchange \[-\].
    pub c1_gas_exchange: f64,
    /// C1 during the closed period \[-\].
    pub c1_closed: f64,
    /// Swirl coefficient added to C1 in gas exchange \[-\].
    pub c1_swirl_gas_exchange: f64,
    /// Swirl coefficient added to C1 in the closed period \[-\].
    pub c1_swirl_closed: f64,
    /// Swirl velocity ratio v_s/S̄p \[-\].
    pub swirl_ratio: f64,
    /// C2 during compression \[m/(s K)\].
    pub c2_compression: f64,
    /// C2 during combustion/expansion \[m/(s K)\].
    pub c2_combustion: f64,
    /// Polytropic index of the motored pressure \[-\].
    pub motored_n: f64,
}

impl Default for Woschni {
    fn default() -> Self {
        Self {
            coeff: 3.26,
            c1_gas_exchange: 6.18,
            c1_closed: 2.28,
            c1_swirl_gas_exchange: 0.417,
            c1_swirl_closed: 0.308,
            swirl_ratio: 0.0,
            c2_compression: 0.0,
            c2_combustion: 6.22e-3,
            motored_n: 1.36,
        }
    }
}

impl Woschni {
    /// Motored pressure `p_mot = p_r (V_r/V)^n` \[Pa\]; p_r \[Pa\], V_r, V \[m³\]
    /// (Woschni 1967; n = `motored_n`). V is floored at 1e-9 m³.
    pub fn motored_pressure<S: Scalar>(&self, p_r_pa: f64, v_r_m3: f64, v_m3: S) -> S {
        let v = soft_floor(v_m3, 1e-9, 0.0);
        (v / v_r_m3).powf(-self.motored_n) * p_r_pa
    }

    /// (C1, C2) of a phase \[-\], \[m/(s K)\] (Woschni 1967; physics.md §6.2; swirl terms
    /// included).
    pub fn constants(&self, phase: WoschniPhase) -> (f64, f64) {
        match phase {
            WoschniPhase::GasExchange => (self.c1_gas_exchange + self.c1_swirl_gas_exchange * self.swirl_ratio, 0.0),
            WoschniPhase::Compression => {
                (self.c1_closed + self.c1_swirl_closed * self.swirl_ratio, self.c2_compression)
            }
            WoschniPhase::CombustionExpansion => {
                (self.c1_closed + self.c1_swirl_closed * self.swirl_ratio, self.c2_combustion)
            }
        }
    }

    /// Characteristic gas velocity `w = C1 S̄p + C2 V_d T_r/(p_r V_r) (p − p_mot)` \[m/s\]
    /// (Woschni 1967; physics.md §6.2); p, p_mot \[Pa\], S̄p \[m/s\], reference state `r` in SI.
    pub fn velocity<S: Scalar>(
        &self,
        phase: WoschniPhase,
        p: S,
        p_motored: S,
        mean_piston_speed: S,
        r: &WoschniReference,
    ) -> S {
        let (c1, c2) = self.constants(phase);
        let k = c2 * r.v_d_m3 * r.t_r_k / (r.p_r_pa * r.v_r_m3).max(1e-12);
        let dp = soft_floor(p - p_motored, 0.0, 1e3);
        let w = mean_piston_speed * c1 + dp * k;
        soft_floor(w, 0.1, 0.05)
    }

    /// Heat-transfer coefficient `h = 3.26 B^−0.2 p[kPa]^0.8 T^−0.55 w^0.8` \[W/(m² K)\]
    /// (Woschni 1967; physics.md §6.2); bore \[m\], p \[Pa\] (converted to kPa), T \[K\], w from
    /// [`Self::velocity`].
    #[allow(clippy::too_many_arguments)]
    pub fn h<S: Scalar>(
        &self,
        phase: WoschniPhase,
        bore_m: f64,
        p: S,
        t_gas: S,
        mean_piston_speed: S,
        p_motored: S,
        r: &WoschniReference,
    ) -> S {
        let w = self.velocity(phase, p, p_motored, mean_piston_speed, r);
        let p_kpa = soft_floor(p, P_FLOOR_PA, 10.0) * 1e-3;
        let t = soft_floor(t_gas, T_FLOOR_K, 10.0);
        p_kpa.powf(0.8) * t.powf(-0.55) * w.powf(0.8) * (self.coeff * bore_m.max(1e-6).powf(-0.2))
    }

    /// Prechamber variant: the gas velocity is `max(w, |u_th|)` (smooth, 0.1 m/s) with
    /// w from [`Self::velocity`] and u_th the throat velocity \[m/s\], and the length is
    /// the prechamber equivalent diameter `d_pc` \[m\]; otherwise as [`Self::h`] \[W/(m² K)\].
    /// This carries over to Woschni the prechamber practice physics.md §6.1 gives for
    /// Annand \[F\]; the project's construction, not a published Woschni variant.
    #[allow(clippy::too_many_arguments)]
    pub fn h_prechamber<S: Scalar>(
        &self,
        phase: WoschniPhase,
        d_pc: f64,
        p: S,
        t_gas: S,
        mean_piston_speed: S,
        p_motored: S,
        u_throat: S,
        r: &WoschniReference,
    ) -> S {
        let w = self.velocity(phase, p, p_motored, mean_piston_speed, r);
        let w = prechamber_velocity_scale(w, u_throat, 0.1);
        let p_kpa = soft_floor(p, P_FLOOR_PA, 10.0) * 1e-3;
        let t = soft_floor(t_gas, T_FLOOR_K, 10.0);
        p_kpa.powf(0.8) * t.powf(-0.55) * w.powf(0.8) * (self.coeff * d_pc.max(1e-6).powf(-0.2))
    }
}

/// One wall surface as two lumped nodes (physics.md §6.3, electrical analogy):
/// gas-side node T_wg —(conduction k A/Δx)— coolant-side node T_wc —(film h_c A)—
/// coolant T_cool, each node holding half the wall's heat capacity ρ c A Δx / 2.
///
/// `Default` is a wet cast-iron liner over the full stroke of the reference engine:
/// A = π B S = 0.0792 m², Δx = 10 mm, k = 50 W/(m K), ρ = 7200 kg/m³, c = 460 J/(kg K),
/// h_c = 5000 W/(m² K) (physics.md §6.3 table, mid-range \[L/F\]).
#[derive(Clone, Debug)]
pub struct WallParams {
    /// Surface area A \[m²\].
    pub area_m2: f64,
    /// Wall thickness Δx \[m\].
    pub thickness_m: f64,
    /// Thermal conductivity k_w \[W/(m K)\].
    pub conductivity_w_m_k: f64,
    /// Density ρ_w \[kg/m³\].
    pub density_kg_m3: f64,
    /// Specific heat c_w \[J/(kg K)\].
    pub specific_heat_j_kg_k: f64,
    /// Coolant-side film coefficient h_c \[W/(m² K)\].
    pub coolant_h_w_m2_k: f64,
}

impl Default for WallParams {
    fn default() -> Self {
        Self::cast_iron_liner(std::f64::consts::PI * 0.140 * 0.180)
    }
}

impl WallParams {
    /// Wet grey-cast-iron liner of area `area_m2`: Δx 10 mm, k 50 W/(m K),
    /// ρ c = 7200 × 460, h_c 5000 W/(m² K) (physics.md §6.3).
    pub fn cast_iron_liner(area_m2: f64) -> Self {
        Self {
            area_m2,
            thickness_m: 0.010,
            conductivity_w_m_k: 50.0,
            density_kg_m3: 7200.0,
            specific_heat_j_kg_k: 460.0,
            coolant_h_w_m2_k: 5000.0,
        }
    }

    /// Cast-iron head fire deck of area `area_m2` (physics.md: A_h ≈ 1.1–1.2 A_p):
    /// Δx 12.5 mm, k 50 W/(m K), ρ c = 7200 × 460, h_c 5000 W/(m² K) (physics.md §6.3).
    pub fn cast_iron_head(area_m2: f64) -> Self {
        Self { thickness_m: 0.0125, ..Self::cast_iron_liner(area_m2) }
    }

    /// Oil-cooled aluminium-alloy piston crown of area `area_m2`: Δx 15 mm,
    /// k 150 W/(m K), ρ c = 2700 × 900, underside h_c 1000 W/(m² K) (physics.md §6.3;
    /// oil film value \[F\]).
    pub fn aluminium_piston(area_m2: f64) -> Self {
        Self {
            area_m2,
            thickness_m: 0.015,
            conductivity_w_m_k: 150.0,
            density_kg_m3: 2700.0,
            specific_heat_j_kg_k: 900.0,
            coolant_h_w_m2_k: 1000.0,
        }
    }

    /// Conductance of the wall `k A / Δx` \[W/K\].
    pub fn conduction_conductance(&self) -> f64 {
        self.conductivity_w_m_k * self.area_m2 / self.thickness_m.max(1e-9)
    }

    /// Conductance of the coolant film `h_c A` \[W/K\].
    pub fn coolant_conductance(&self) -> f64 {
        self.coolant_h_w_m2_k * self.area_m2
    }

    /// Heat capacity of each node, `ρ c A Δx / 2` \[J/K\] (floored at 1e-9).
    pub fn node_capacity(&self) -> f64 {
        (0.5 * self.density_kg_m3 * self.specific_heat_j_kg_k * self.area_m2 * self.thickness_m).max(1e-9)
    }

    /// Steady node temperatures (T_wg, T_wc) \[K\] for a constant gas-side heat flow
    /// `q_gas_w` \[W\] and coolant temperature `t_cool` \[K\]: series resistances (physics.md
    /// §6.3), `T_wc = T_cool + Q/(h_c A)`, `T_wg = T_wc + Q Δx/(k A)`.
    pub fn steady_temperatures(&self, q_gas_w: f64, t_cool: f64) -> (f64, f64) {
        let t_wc = t_cool + q_gas_w / self.coolant_conductance().max(1e-12);
        let t_wg = t_wc + q_gas_w / self.conduction_conductance().max(1e-12);
        (t_wg, t_wc)
    }

    /// Slow time constant of the wall \[s\]: the smaller-magnitude eigenvalue of the
    /// two-node system, `τ = 1/λ_min`. For a thin wall this tends to the physics.md
    /// lumped value C_w R_total.
    pub fn time_constant_s(&self) -> f64 {
        let cn = self.node_capacity();
        let g = self.conduction_conductance();
        let h = self.coolant_conductance();
        // Jacobian [[-g, g], [g, -(g + h)]] / C
        let tr = (2.0 * g + h) / cn;
        let det = g * h / (cn * cn);
        let disc = (tr * tr - 4.0 * det).max(0.0).sqrt();
        let lam_min = 0.5 * (tr - disc);
        if lam_min > 0.0 { 1.0 / lam_min } else { f64::INFINITY }
    }
}

/// Rates of the two wall nodes (physics.md §6.3, lumped capacitance):
///
/// ```text
/// C/2 · dT_wg/dt = Q̇_gas − (k A/Δx)(T_wg − T_wc)
/// C/2 · dT_wc/dt = (k A/Δx)(T_wg − T_wc) − h_c A (T_wc − T_cool),   C = ρ c A Δx
/// ```
///
/// `q_gas_w` heat flow from the gas into this surface \[W\] (instantaneous or
/// cycle-mean), T \[K\]. Returns (dT_wg/dt, dT_wc/dt) \[K/s\]. At steady state the nodes
/// sit at [`WallParams::steady_temperatures`]. The gas-side node is the surface
/// temperature to use in `h A (T − T_wg)`.
pub fn wall_node_rates<S: Scalar>(q_gas_w: S, t_wg: S, t_wc: S, t_cool: f64, wall: &WallParams) -> (S, S) {
    let cn = wall.node_capacity();
    let q_cond = (t_wg - t_wc) * wall.conduction_conductance();
    let q_cool = (t_wc - t_cool) * wall.coolant_conductance();
    ((q_gas_w - q_cond) / cn, (q_cond - q_cool) / cn)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;
    use std::f64::consts::PI;

    const B: f64 = 0.140;
    const R_AIR: f64 = 287.0;

    /// Motored TDC state of physics.md §5.3: 2 bar, 320 K at IVC, n = 1.35, CR 17.7.
    fn motored_tdc() -> (f64, f64) {
        let cr: f64 = 17.7;
        (2e5 * cr.powf(1.35), 320.0 * cr.powf(0.35))
    }

    fn woschni_ref() -> WoschniReference {
        WoschniReference { v_d_m3: 2.770885e-3, p_r_pa: 2e5, t_r_k: 320.0, v_r_m3: 2.770885e-3 + 1.659212e-4 }
    }

    #[test]
    fn viscosities_agree_roughly() {
        for t in [300.0_f64, 800.0, 1500.0, 2500.0] {
            let s = viscosity_sutherland(t);
            let h = viscosity_heywood(t, 0.0);
            assert!((s / h - 1.0).abs() < 0.15, "T {t}: {s} vs {h}");
        }
        // air at 300 K ≈ 1.85e-5 Pa s
        assert!((viscosity_sutherland(300.0_f64) - 1.846e-5).abs() < 0.02e-5);
    }

    #[test]
    fn woschni_magnitudes() {
        let w = Woschni::default();
        let r = woschni_ref();
        let (p, t) = motored_tdc();
        let p_mot = w.motored_pressure(r.p_r_pa, r.v_r_m3, 1.659212e-4);
        let h_mot = w.h(WoschniPhase::Compression, B, p, t, 9.0, p_mot, &r);
        // motored TDC, large diesel: O(2 kW/m²K) (Heywood 1988 ch. 12 ranges)
        assert!((1000.0..4000.0).contains(&h_mot), "motored {h_mot}");
        let h_fired = w.h(WoschniPhase::CombustionExpansion, B, 140e5, 1800.0, 9.0, p_mot, &r);
        assert!((2000.0..12000.0).contains(&h_fired), "fired {h_fired}");
        assert!(h_fired > 1.5 * h_mot);
        // gas exchange: low
        let h_ge = w.h(WoschniPhase::GasExchange, B, 2e5, 400.0, 9.0, 2e5, &r);
        assert!((100.0..1000.0).contains(&h_ge), "gas exchange {h_ge}");
        // closed-form check of the motored value (p in kPa, w = 2.28·9)
        let want = 3.26 * B.powf(-0.2) * (p / 1e3).powf(0.8) * t.powf(-0.55) * (2.28 * 9.0_f64).powf(0.8);
        assert!((h_mot - want).abs() < 1e-6 * want);
    }

    #[test]
    fn annand_magnitudes() {
        let a = Annand::default();
        let (p, t) = motored_tdc();
        let h_mot = a.h(p, t, R_AIR, 1100.0, 0.0, 9.0, B);
        assert!((1500.0..6000.0).contains(&h_mot), "motored {h_mot}");
        let h_fired = a.h(140e5, 1800.0, 290.0, 1300.0, 0.6, 9.0, B);
        assert!((2000.0..12000.0).contains(&h_fired), "fired {h_fired}");
        // radiation only during combustion
        let ap = PI * B * B / 4.0;
        let q_no = a.heat_flow(h_fired, ap, 1800.0, 500.0, 0.0);
        let q_yes = a.heat_flow(h_fired, ap, 1800.0, 500.0, 1.0);
        assert!((q_no - h_fired * ap * 1300.0).abs() < 1e-9 * q_no);
        let rad = 0.576 * STEFAN_BOLTZMANN * ap * (1800.0_f64.powi(4) - 500.0_f64.powi(4));
        assert!((q_yes - q_no - rad).abs() < 1e-9 * rad);
        // Sutherland variant within 20 %
        let s = Annand { viscosity: GasViscosity::Sutherland, ..Default::default() };
        let h_s = s.h(p, t, R_AIR, 1100.0, 0.0, 9.0, B);
        assert!((h_s / h_mot - 1.0).abs() < 0.2);
    }

    #[test]
    fn prechamber_velocity_scale_takes_the_larger() {
        let v: f64 = prechamber_velocity_scale(9.0, -60.0, 0.1);
        assert!((v - 60.0).abs() < 1e-3);
        let v: f64 = prechamber_velocity_scale(9.0, 0.0, 0.1);
        assert!((v - 9.0).abs() < 1e-2);
        let a = Annand::default();
        let h_fast = a.h_prechamber(80e5, 1200.0, 287.0, 1200.0, 0.5, 9.0, 80.0, 0.05);
        let h_slow = a.h_prechamber(80e5, 1200.0, 287.0, 1200.0, 0.5, 9.0, 0.0, 0.05);
        assert!(h_fast > 3.0 * h_slow);
        let w = Woschni::default();
        let r = woschni_ref();
        let h1 = w.h_prechamber(WoschniPhase::Compression, 0.05, 80e5, 1200.0, 9.0, 80e5, 80.0, &r);
        let h0 = w.h_prechamber(WoschniPhase::Compression, 0.05, 80e5, 1200.0, 9.0, 80e5, 0.0, &r);
        assert!(h1 > 2.5 * h0);
    }

    #[test]
    fn wall_steady_state_is_series_solution() {
        for wall in [
            WallParams::default(),
            WallParams::cast_iron_head(1.15 * PI * B * B / 4.0),
            WallParams::aluminium_piston(PI * B * B / 4.0),
        ] {
            let q = 5000.0;
            let t_cool = 358.0;
            // integrate the node equations to steady state (implicit-enough explicit
            // Euler with a step well below the fast time constant)
            let cn = wall.node_capacity();
            let dt = 0.2 * cn / (2.0 * wall.conduction_conductance() + wall.coolant_conductance());
            let (mut tg, mut tc) = (t_cool, t_cool);
            let n = (20.0 * wall.time_constant_s() / dt) as usize;
            for _ in 0..n {
                let (a, b) = wall_node_rates(q, tg, tc, t_cool, &wall);
                tg += dt * a;
                tc += dt * b;
            }
            let (sg, sc) = wall.steady_temperatures(q, t_cool);
            let series_g = t_cool + q * (1.0 / wall.coolant_conductance() + 1.0 / wall.conduction_conductance());
            assert!((sg - series_g).abs() < 1e-9);
            assert!((tg - sg).abs() < 1e-3, "{tg} vs {sg}");
            assert!((tc - sc).abs() < 1e-3, "{tc} vs {sc}");
            let (a, b) = wall_node_rates(q, sg, sc, t_cool, &wall);
            assert!(a.abs() < 1e-9 && b.abs() < 1e-9);
        }
    }

    #[test]
    fn liner_time_constant_is_seconds_to_tens_of_seconds() {
        // physics.md §6.3: τ_w = C_w R_total, "tens of seconds" for a cast-iron liner;
        // with its mid-range table values (10 mm, h_c 5000) the lumped value is 13 s,
        // and the two-node slow mode is a little faster.
        let wall = WallParams::default();
        let tau = wall.time_constant_s();
        let lumped =
            2.0 * wall.node_capacity() * (1.0 / wall.conduction_conductance() + 1.0 / wall.coolant_conductance());
        assert!((12.0..14.0).contains(&lumped), "{lumped}");
        assert!(tau < lumped && tau > 0.5 * lumped, "{tau} vs {lumped}");
    }

    #[test]
    fn dual_derivatives_match_finite_differences() {
        let a = Annand::default();
        let w = Woschni::default();
        let r = woschni_ref();
        let fa = |t: Dual64| {
            a.h(
                Dual64::from(80e5),
                t,
                Dual64::from(290.0),
                Dual64::from(1250.0),
                Dual64::from(0.5),
                Dual64::from(9.0),
                B,
            )
        };
        let fw = |t: Dual64| {
            w.h(WoschniPhase::CombustionExpansion, B, Dual64::from(80e5), t, Dual64::from(9.0), Dual64::from(60e5), &r)
        };
        for f in [&fa as &dyn Fn(Dual64) -> Dual64, &fw] {
            let t = 1500.0;
            let d = f(Dual64::new(t, 1.0)).eps;
            let fd = (f(Dual64::from(t + 1e-3)).re - f(Dual64::from(t - 1e-3)).re) / 2e-3;
            assert!((d - fd).abs() < 1e-6 * fd.abs(), "{d} vs {fd}");
        }
    }

    #[test]
    fn dual_derivatives_are_finite() {
        let a = Annand::default();
        let h = a.h(
            Dual64::new(0.0, 1.0),
            Dual64::new(0.0, 1.0),
            Dual64::from(287.0),
            Dual64::from(1000.0),
            Dual64::from(0.0),
            Dual64::new(0.0, 1.0),
            B,
        );
        assert!(h.re.is_finite() && h.eps.is_finite());
        let w = Woschni::default();
        let h = w.h(
            WoschniPhase::CombustionExpansion,
            B,
            Dual64::new(1e5, 1.0),
            Dual64::new(300.0, 1.0),
            Dual64::new(0.0, 1.0),
            Dual64::new(1e5, 0.0),
            &woschni_ref(),
        );
        assert!(h.re.is_finite() && h.eps.is_finite());
    }
}
