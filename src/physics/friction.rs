//! Engine friction (physics.md §7).
//!
//! * [`RezekaHenein`]: six-term instantaneous friction torque (Rezeka & Henein, SAE
//!   840179, as used by NTUA), with an optional Stribeck piston-ring law
//!   ([`StribeckRing`], Taraza, Henein & Bryzik 2000) and a calibration of the
//!   coefficients to a target fmep ([`RezekaHenein::calibrate_to_fmep`]).
//! * [`TransientFriction`]: the transient correction factor `1 + c |α|/α_max` (§7.3).
//! * [`ChenFlynn`]: mean fmep correlation (Chen & Flynn, SAE 650733) and its mean
//!   torque (§7.4).
//!
//! **Sign convention.** Every torque returned here is a *friction torque to be
//! subtracted* from the indicated torque in `I dω/dt = Σ T_k − T_fr − T_L`. It carries
//! the (smoothed) sign of ω, so friction always opposes rotation: it is positive when
//! the engine turns forwards, negative if it turns backwards, and passes through zero
//! differentiably at ω = 0 (via [`smooth_sign`] with half-width
//! `omega_sign_eps`), so the Jacobian of the crankshaft equation stays finite at
//! standstill and cranking.

use super::{pow_pos, smooth_sign, soft_floor};
use crate::scalar::{Scalar, c, smooth_abs, smoothstep};
use std::f64::consts::PI;
use std::fmt;

/// Crank angle of one 4-stroke cycle \[rad\].
const CYCLE_RAD: f64 = 4.0 * PI;

/// One group of identical plain journal bearings (Petroff torque, term 6).
#[derive(Clone, Debug)]
pub struct JournalBearing {
    /// Number of bearings in the group \[-\].
    pub count: f64,
    /// Journal diameter D_b \[m\].
    pub diameter_m: f64,
    /// Bearing length L_b \[m\].
    pub length_m: f64,
    /// Radial clearance c_b \[m\].
    pub radial_clearance_m: f64,
}

impl JournalBearing {
    /// Petroff geometric factor `count · π D³ L / (4 c)` \[m³\] so that the Petroff
    /// torque is `μ ω ·` this (shear stress μωR/c over the journal area 2πRL, times R;
    /// Petroff, physics.md §7.1 term 6). D, L, c \[m\].
    pub fn petroff_factor(&self) -> f64 {
        let c = self.radial_clearance_m.max(1e-9);
        self.count * PI * self.diameter_m.powi(3) * self.length_m / (4.0 * c)
    }
}

/// Valve-train data for term 4 (per cylinder). All angles are cylinder crank angles
/// from firing TDC in degrees, on a 0–720° cycle.
///
/// Defaults: the physics.md valve events (IVO 309°, IVC 600°, EVO 116°, EVC 407°, i.e.
/// 291 °CA each); one intake and one exhaust valve; spring preload 300 N, rate
/// 30 kN/m, maximum lift 14 mm, cam base-circle radius 20 mm [F: typical for a
/// 140 mm bore, not MWM data].
#[derive(Clone, Debug)]
pub struct ValveTrainFriction {
    /// Number of intake valves per cylinder \[-\].
    pub n_intake: f64,
    /// Number of exhaust valves per cylinder \[-\].
    pub n_exhaust: f64,
    /// Spring preload at closed valve \[N\].
    pub spring_preload_n: f64,
    /// Spring rate \[N/m\].
    pub spring_rate_n_per_m: f64,
    /// Maximum valve lift \[m\].
    pub lift_max_m: f64,
    /// Effective friction radius at the cam (base-circle radius) \[m\].
    pub cam_radius_m: f64,
    /// Intake valve opening \[°CA\].
    pub ivo_deg: f64,
    /// Intake valve closing \[°CA\].
    pub ivc_deg: f64,
    /// Exhaust valve opening \[°CA\].
    pub evo_deg: f64,
    /// Exhaust valve closing \[°CA\].
    pub evc_deg: f64,
}

impl Default for ValveTrainFriction {
    fn default() -> Self {
        Self {
            n_intake: 1.0,
            n_exhaust: 1.0,
            spring_preload_n: 300.0,
            spring_rate_n_per_m: 30.0e3,
            lift_max_m: 0.014,
            cam_radius_m: 0.020,
            ivo_deg: 309.0,
            ivc_deg: 600.0,
            evo_deg: 116.0,
            evc_deg: 407.0,
        }
    }
}

/// Stribeck piston-ring friction coefficient (physics.md §7.2, Taraza, Henein &
/// Bryzik 2000) with a smooth blend between its two branches.
///
/// `s = μ |U_p| / W` (duty parameter, dimensionless), `W = w (p_e + p_g)` \[N/m\];
/// `f = f0` (boundary) for `s < s_cr`, `f = C4 s^C5` (hydrodynamic) for `s ≥ s_cr`.
/// The branches are discontinuous at s_cr, so they are blended with a Hermite
/// smoothstep over `[s_cr, (1 + blend_width) s_cr]`.
///
/// Defaults: f0 = 0.28, s_cr = 1e-5 (per the source papers \[F\]); C5 = 0.5
/// (hydrodynamic theory); C4 = 3.0 (middle of the physics.md 2–5 range \[F\]);
/// blend_width = 2 (blend over \[s_cr, 3 s_cr\], physics.md suggestion).
#[derive(Clone, Debug)]
pub struct StribeckRing {
    /// Boundary/mixed friction coefficient f0 \[-\].
    pub f0: f64,
    /// Critical duty parameter s_cr \[-\].
    pub s_cr: f64,
    /// Hydrodynamic coefficient C4 \[-\].
    pub c4: f64,
    /// Hydrodynamic exponent C5 \[-\].
    pub c5: f64,
    /// Width of the blend above s_cr, in units of s_cr \[-\].
    pub blend_width: f64,
}

impl Default for StribeckRing {
    fn default() -> Self {
        Self { f0: 0.28, s_cr: 1e-5, c4: 3.0, c5: 0.5, blend_width: 2.0 }
    }
}

impl StribeckRing {
    /// Ring friction coefficient f(s) \[-\] for duty parameter `s = μ|U_p|/W` [-]:
    /// `f = (1 − b) f0 + b C4 s^C5`, `b = smoothstep((s − s_cr)/(blend_width s_cr))`
    /// (C¹). Source: Taraza, Henein & Bryzik (2000) via physics.md §7.2.
    pub fn coefficient<S: Scalar>(&self, s: S) -> S {
        let width = (self.blend_width * self.s_cr).max(1e-30);
        let b = smoothstep((s - self.s_cr) / width);
        let hydro = pow_pos(s, self.c5) * self.c4;
        (S::one() - b) * self.f0 + b * hydro
    }
}

/// Which piston-ring law terms 1–2 use.
#[derive(Clone, Debug, Default)]
pub enum RingFrictionModel {
    /// Rezeka–Henein hydrodynamic (term 1) plus mixed (term 2) ring friction.
    #[default]
    RezekaHenein,
    /// Stribeck ring friction (replaces terms 1 and 2), scaled by `a_stribeck`;
    /// meant for runs where the oil-viscosity mechanism is on.
    Stribeck(StribeckRing),
}

/// Target shares of the friction components at the calibration point (physics.md
/// §7.1 "typical shares at rated conditions"). They are normalised to sum 1 when used.
///
/// Defaults: rings hydrodynamic 0.20 + rings mixed 0.15 + skirt 0.15 (piston assembly
/// 0.50, range 0.40–0.55), bearings 0.25 (0.20–0.30), valve train 0.10 (0.07–0.15),
/// auxiliaries 0.15 (0.10–0.20). The split of the piston-assembly share among its three
/// terms is my choice \[F\].
#[derive(Clone, Debug)]
pub struct FrictionShares {
    /// Term 1, piston rings hydrodynamic \[-\].
    pub ring_hydro: f64,
    /// Term 2, piston rings mixed \[-\].
    pub ring_mixed: f64,
    /// Term 3, piston skirt \[-\].
    pub skirt: f64,
    /// Term 4, valve train \[-\].
    pub valve_train: f64,
    /// Term 5, auxiliaries \[-\].
    pub auxiliaries: f64,
    /// Term 6, crankshaft bearings \[-\].
    pub bearings: f64,
}

impl Default for FrictionShares {
    fn default() -> Self {
        Self { ring_hydro: 0.20, ring_mixed: 0.15, skirt: 0.15, valve_train: 0.10, auxiliaries: 0.15, bearings: 0.25 }
    }
}

impl FrictionShares {
    fn total(&self) -> f64 {
        self.ring_hydro + self.ring_mixed + self.skirt + self.valve_train + self.auxiliaries + self.bearings
    }
}

/// Instantaneous friction torques of one cylinder's terms 1–4 \[N m\] (signed as the
/// module doc says). With the Stribeck ring model, `ring_hydro` holds the whole ring
/// friction and `ring_mixed` is zero.
#[derive(Clone, Copy, Debug)]
pub struct CylinderFrictionTerms<S> {
    /// Term 1: piston rings, hydrodynamic \[N m\].
    pub ring_hydro: S,
    /// Term 2: piston rings, mixed lubrication \[N m\].
    pub ring_mixed: S,
    /// Term 3: piston skirt, hydrodynamic \[N m\].
    pub skirt: S,
    /// Term 4: valve train \[N m\].
    pub valve_train: S,
}

impl<S: Scalar> CylinderFrictionTerms<S> {
    /// Sum of the four terms \[N m\].
    pub fn total(&self) -> S {
        self.ring_hydro + self.ring_mixed + self.skirt + self.valve_train
    }
}

/// Cycle-mean friction torque of the whole engine by component \[N m\].
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionBreakdown {
    /// Term 1 (all cylinders) \[N m\].
    pub ring_hydro: f64,
    /// Term 2 (all cylinders) \[N m\].
    pub ring_mixed: f64,
    /// Term 3 (all cylinders) \[N m\].
    pub skirt: f64,
    /// Term 4 (all cylinders) \[N m\].
    pub valve_train: f64,
    /// Term 5 \[N m\].
    pub auxiliaries: f64,
    /// Term 6 \[N m\].
    pub bearings: f64,
}

impl FrictionBreakdown {
    /// Total cycle-mean friction torque \[N m\].
    pub fn total(&self) -> f64 {
        self.ring_hydro + self.ring_mixed + self.skirt + self.valve_train + self.auxiliaries + self.bearings
    }

    /// Friction mean effective pressure `fmep = 4π T̄ / V_d,total` \[Pa\] (4-stroke), V_d \[m³\]
    /// (definition; [`mean_torque_to_fmep`]).
    pub fn fmep_pa(&self, v_d_total_m3: f64) -> f64 {
        mean_torque_to_fmep(self.total(), v_d_total_m3)
    }
}

/// Why a friction calibration failed.
#[derive(Clone, Debug, PartialEq)]
pub enum FrictionError {
    /// The cylinder-pressure trace has no samples.
    EmptyPressureTrace,
    /// A reference quantity is non-finite or non-positive; names it.
    InvalidReference(&'static str),
    /// A friction term has zero (or negative) mean at the reference point although it
    /// was given a non-zero share, so it cannot be scaled; names it.
    DegenerateTerm(&'static str),
}

impl fmt::Display for FrictionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrictionError::EmptyPressureTrace => write!(f, "cylinder-pressure trace is empty"),
            FrictionError::InvalidReference(what) => {
                write!(f, "friction calibration reference `{what}` must be finite and > 0")
            }
            FrictionError::DegenerateTerm(what) => {
                write!(f, "friction term `{what}` has zero mean at the reference point but a non-zero share")
            }
        }
    }
}

impl std::error::Error for FrictionError {}

/// Reference operating point for [`RezekaHenein::calibrate_to_fmep`] and
/// [`RezekaHenein::cycle_mean`].
#[derive(Clone, Debug)]
pub struct FmepReference<'a> {
    /// Engine speed ω \[rad/s\] (> 0).
    pub omega: f64,
    /// Oil dynamic viscosity μ \[Pa s\] (> 0), e.g. from [`super::oil`].
    pub mu_oil: f64,
    /// One cycle of a representative cylinder pressure \[Pa\], equally spaced in crank
    /// angle over 720°, sample i at θ_i = i·720°/n from firing TDC (periodic, so the
    /// rectangle rule used for the mean is spectrally accurate).
    pub p_cyl: &'a [f64],
    /// Crank radius r = S/2 \[m\].
    pub crank_radius_m: f64,
    /// Connecting-rod length l \[m\].
    pub conrod_length_m: f64,
    /// Number of cylinders; all are assumed to follow the same pressure curve \[-\].
    pub n_cylinders: usize,
    /// Total swept volume V_d of the engine \[m³\].
    pub v_d_total_m3: f64,
    /// Target fmep \[Pa\] (calibration only; ignored by `cycle_mean`).
    pub target_fmep_pa: f64,
}

/// Rezeka–Henein (SAE 840179) six-term instantaneous friction model, physics.md §7.1.
///
/// Per cylinder (θ = that cylinder's crank angle from firing TDC, U_p = ω dx/dθ,
/// W_r = w (p_e + p_g,r) ring load per unit circumference \[N/m\], p_g,top = p_cyl − p_cc,
/// lower rings `lower_ring_gas_fraction · p_g,top`):
///
/// ```text
/// 1 rings, hydrodynamic  F1 = a1 π B Σ_r sqrt(μ |U_p| W_r)                    ∝ μ^0.5
/// 2 rings, mixed         F2 = a2 π B Σ_r W_r (1 − |sin θ|)                    ∝ μ^0
/// 3 skirt, hydrodynamic  F3 = a3 μ |U_p| A_sk / h_sk                          ∝ μ
///   torque of a piston force: T = F |dx/dθ| (so that T ω = F |U_p|)
/// 4 valve train          T4 = a4 · ½ r_cam Σ_valves F_spring,v(θ)   (½: camshaft at half speed)
/// engine:
/// 5 auxiliaries          T5 = a5 (1 + k5 |ω|)
/// 6 bearings (Petroff)   T6 = a6 μ ω Σ_b n_b π D_b³ L_b / (4 c_b)
/// ```
///
/// a1, a2, a3, a4, a6 are dimensionless, a5 is in N m, k5 in s/rad. The shapes are the
/// physics.md reconstruction \[F\]; the constants are meant to be set by
/// [`Self::calibrate_to_fmep`], as NTUA did. Valve spring force while a valve is open
/// is modelled as `F_max sin²(π ξ)` over the event (ξ ∈ \[0, 1\] the event fraction,
/// `F_max = preload + rate · lift_max`), which is C¹ and zero while closed \[F shape\].
/// The auxiliaries' injection-pump pulses are not modelled.
///
/// Defaults (B = 140 mm engine, \[F\] unless noted): coefficients a1 = 7.5, a2 = 0.133,
/// a3 = 1.46, a4 = 1.36, a5 = 20 N m, a6 = 4.54, a_stribeck = 1.02: the result of
/// [`Self::calibrate_to_fmep`] with the default shares to fmep = 1.8 bar (physics.md:
/// 1.5–2.0 bar expected) at 1500 rpm, SAE 30 at 90 °C, for a representative fired
/// cycle with p_max = 148 bar (the unit tests' trace), so the defaults are already
/// consistent; recalibrate for the engine's own reference point. a4 > 1 because term 4
/// lumps the whole valve train (cam bearings, rockers) onto the cam-follower force.
/// k5 = 5e-3 s/rad; 4 rings of face width 2.5 mm with elastic pressure 0.2 MPa (physics.md
/// §7.2 example), lower rings at 0.3 p_g (physics.md 0.2–0.5); crankcase 1.013 bar;
/// skirt area 0.0176 m² (two thrust faces of a 80 mm skirt), clearance 30 μm
/// (physics.md 20–50 μm); 7 main bearings D = 105 mm, L = 40 mm, c = 50 μm and 6 rod
/// bearings D = 90 mm, L = 35 mm, c = 45 μm; Rezeka–Henein ring law; smoothing
/// half-widths 0.5 rad/s (sign of ω), 1e-3 m/s (|U_p|), 1e-6 m/rad (|dx/dθ|) and 1e-3
/// (|sin θ|).
#[derive(Clone, Debug)]
pub struct RezekaHenein {
    /// Term 1 coefficient \[-\].
    pub a1: f64,
    /// Term 2 coefficient (boundary friction coefficient) \[-\].
    pub a2: f64,
    /// Term 3 coefficient \[-\].
    pub a3: f64,
    /// Term 4 coefficient (cam/follower friction coefficient) \[-\].
    pub a4: f64,
    /// Term 5 constant \[N m\].
    pub a5: f64,
    /// Term 5 linear speed coefficient \[s/rad\] (shape, not changed by calibration).
    pub k5: f64,
    /// Term 6 coefficient \[-\].
    pub a6: f64,
    /// Scale of the Stribeck ring friction when that model is selected \[-\].
    pub a_stribeck: f64,
    /// Cylinder bore B \[m\].
    pub bore_m: f64,
    /// Number of rings n_r \[-\] (top ring plus lower rings).
    pub n_rings: f64,
    /// Ring face width w \[m\].
    pub ring_width_m: f64,
    /// Ring elastic (tension) pressure p_e \[Pa\].
    pub ring_elastic_pressure_pa: f64,
    /// Gas pressure behind the lower rings as a fraction of the top ring's \[-\].
    pub lower_ring_gas_fraction: f64,
    /// Crankcase pressure p_cc \[Pa\]; gas load uses p_cyl − p_cc (floored at 0).
    pub crankcase_pressure_pa: f64,
    /// Skirt wetted area A_sk \[m²\].
    pub skirt_area_m2: f64,
    /// Skirt clearance h_sk \[m\].
    pub skirt_clearance_m: f64,
    /// Valve-train data (term 4).
    pub valve_train: ValveTrainFriction,
    /// Main bearings (term 6).
    pub main_bearings: JournalBearing,
    /// Connecting-rod big-end bearings (term 6).
    pub rod_bearings: JournalBearing,
    /// Piston-ring law for terms 1–2.
    pub ring_model: RingFrictionModel,
    /// Target shares for [`Self::calibrate_to_fmep`].
    pub shares: FrictionShares,
    /// Half-width of the smooth sign of ω \[rad/s\].
    pub omega_sign_eps: f64,
    /// Half-width of the smooth |U_p| \[m/s\].
    pub piston_speed_eps: f64,
    /// Half-width of the smooth |dx/dθ| \[m/rad\].
    pub dxdtheta_eps: f64,
    /// Half-width of the smooth |sin θ| \[-\].
    pub sin_eps: f64,
}

impl Default for RezekaHenein {
    fn default() -> Self {
        Self {
            a1: 7.5,
            a2: 0.133,
            a3: 1.46,
            a4: 1.36,
            a5: 20.0,
            k5: 5e-3,
            a6: 4.54,
            a_stribeck: 1.02,
            bore_m: 0.140,
            n_rings: 4.0,
            ring_width_m: 2.5e-3,
            ring_elastic_pressure_pa: 0.2e6,
            lower_ring_gas_fraction: 0.3,
            crankcase_pressure_pa: 1.013e5,
            skirt_area_m2: 0.0176,
            skirt_clearance_m: 30e-6,
            valve_train: ValveTrainFriction::default(),
            main_bearings: JournalBearing { count: 7.0, diameter_m: 0.105, length_m: 0.040, radial_clearance_m: 50e-6 },
            rod_bearings: JournalBearing { count: 6.0, diameter_m: 0.090, length_m: 0.035, radial_clearance_m: 45e-6 },
            ring_model: RingFrictionModel::RezekaHenein,
            shares: FrictionShares::default(),
            omega_sign_eps: 0.5,
            piston_speed_eps: 1e-3,
            dxdtheta_eps: 1e-6,
            sin_eps: 1e-3,
        }
    }
}

/// Wrap an angle in degrees to [0, 720) by its real part (a constant shift, so the
/// derivative is untouched).
fn wrap_720<S: Scalar>(deg: S) -> S {
    let shift = 720.0 * (deg.re() / 720.0).floor();
    deg - shift
}

/// `sin²(π ξ)` window of a valve event from `open_deg` to `close_deg` (cycle wrap
/// allowed); 0 outside. C¹ in θ.
fn valve_window<S: Scalar>(theta_deg: S, open_deg: f64, close_deg: f64) -> S {
    let dur = wrap_720(c::<f64>(close_deg - open_deg));
    if dur <= 0.0 {
        return S::zero();
    }
    let since_open = wrap_720(theta_deg - open_deg);
    if since_open.re() >= dur {
        return S::zero();
    }
    let s = (since_open * (PI / dur)).sin();
    s * s
}

/// Slider-crank `dx/dθ = r [sin θ + λ sin θ cos θ / sqrt(1 − λ² sin² θ)]` \[m/rad\]
/// (physics.md §4), used only to build the calibration cycle.
fn slider_crank_dxdtheta(theta: f64, r: f64, l: f64) -> f64 {
    let lam = r / l;
    let (s, co) = theta.sin_cos();
    r * (s + lam * s * co / (1.0 - lam * lam * s * s).max(1e-12).sqrt())
}

impl RezekaHenein {
    /// Ring loads per unit circumference `W_r = w (p_e + p_g,r)` \[N/m\] of the top ring
    /// and of each lower ring, for cylinder pressure `p_cyl` \[Pa\].
    fn ring_loads<S: Scalar>(&self, p_cyl: S) -> (S, S) {
        // Gas pressure can only push the ring outwards: floor the gauge pressure at 0
        // (C¹ floor, 1 kPa band) so a crankcase-side overpressure cannot make W < p_e w.
        let p_g = soft_floor(p_cyl - self.crankcase_pressure_pa, 0.0, 1e3);
        let w_top = (p_g + self.ring_elastic_pressure_pa) * self.ring_width_m;
        let w_low = (p_g * self.lower_ring_gas_fraction + self.ring_elastic_pressure_pa) * self.ring_width_m;
        (w_top, w_low)
    }

    /// Terms 1–4 of one cylinder, separately \[N m\], signed to oppose rotation.
    ///
    /// Inputs: `theta_cyl` this cylinder's crank angle from firing TDC \[rad\] (any
    /// range; wrapped to the 720° cycle for the valve events), `omega` crank speed
    /// \[rad/s\], `p_cyl` cylinder pressure \[Pa\], `dxdtheta` piston dx/dθ \[m/rad\]
    /// (physics.md §4), `mu_oil` oil viscosity \[Pa s\]. Equations in the type docs
    /// (Rezeka & Henein SAE 840179; physics.md §7.1).
    pub fn cylinder_terms<S: Scalar>(
        &self,
        theta_cyl: S,
        omega: S,
        p_cyl: S,
        dxdtheta: S,
        mu_oil: f64,
    ) -> CylinderFrictionTerms<S> {
        self.cylinder_terms_with_sin(theta_cyl, theta_cyl.sin(), omega, p_cyl, dxdtheta, mu_oil)
    }

    /// [`Self::cylinder_terms`] given `sin_theta` = sin θ_cyl as well (the engine has it from
    /// the slider kinematics, so the sine is not taken twice).
    pub fn cylinder_terms_with_sin<S: Scalar>(
        &self,
        theta_cyl: S,
        sin_theta: S,
        omega: S,
        p_cyl: S,
        dxdtheta: S,
        mu_oil: f64,
    ) -> CylinderFrictionTerms<S> {
        let mu = mu_oil.max(0.0);
        let sgn = smooth_sign(omega, self.omega_sign_eps);
        let abs_dx = smooth_abs(dxdtheta, self.dxdtheta_eps);
        let abs_up = smooth_abs(omega * dxdtheta, self.piston_speed_eps);
        let (w_top, w_low) = self.ring_loads(p_cyl);
        let n_low = (self.n_rings - 1.0).max(0.0);
        let circ = PI * self.bore_m;
        // A piston force F does work F|U_p| = T ω, hence the crank torque F |dx/dθ|.
        let to_torque = abs_dx * sgn;

        let (ring_hydro, ring_mixed) = match &self.ring_model {
            RingFrictionModel::RezekaHenein => {
                // |U_p| is smoothed (> 0), W > 0, so the square roots stay differentiable.
                let f1 = ((abs_up * w_top * mu).sqrt() + (abs_up * w_low * mu).sqrt() * n_low) * (self.a1 * circ);
                let one_minus_sin = soft_floor(S::one() - smooth_abs(sin_theta, self.sin_eps), 0.0, 0.0);
                let f2 = (w_top + w_low * n_low) * one_minus_sin * (self.a2 * circ);
                (f1 * to_torque, f2 * to_torque)
            }
            RingFrictionModel::Stribeck(st) => {
                let ring = |w: S| st.coefficient(abs_up * mu / w) * w;
                let f = (ring(w_top) + ring(w_low) * n_low) * (self.a_stribeck * circ);
                (f * to_torque, S::zero())
            }
        };

        // Couette shear of the skirt film: F3 ∝ μ U_p, so F3 |dx/dθ| sgn(ω) = const · ω (dx/dθ)²,
        // naturally odd and smooth in ω; no sign smoothing needed.
        let skirt =
            omega * dxdtheta * dxdtheta * (self.a3 * mu * self.skirt_area_m2 / self.skirt_clearance_m.max(1e-9));

        let vt = &self.valve_train;
        let f_max = vt.spring_preload_n + vt.spring_rate_n_per_m * vt.lift_max_m;
        let theta_deg = wrap_720(theta_cyl * (180.0 / PI));
        let spring = valve_window(theta_deg, vt.ivo_deg, vt.ivc_deg) * (vt.n_intake * f_max)
            + valve_window(theta_deg, vt.evo_deg, vt.evc_deg) * (vt.n_exhaust * f_max);
        let valve_train = spring * sgn * (self.a4 * 0.5 * vt.cam_radius_m);

        CylinderFrictionTerms { ring_hydro, ring_mixed, skirt, valve_train }
    }

    /// Friction torque of one cylinder, terms 1–4 summed \[N m\] (see the type docs for
    /// the equations, Rezeka & Henein SAE 840179 via physics.md §7.1; module docs for
    /// the sign). `theta_cyl` \[rad from that cylinder's firing TDC\], `omega` \[rad/s\],
    /// `p_cyl` \[Pa\], `dxdtheta` \[m/rad\], `mu_oil` \[Pa s\].
    pub fn cylinder_torque<S: Scalar>(&self, theta_cyl: S, omega: S, p_cyl: S, dxdtheta: S, mu_oil: f64) -> S {
        self.cylinder_terms(theta_cyl, omega, p_cyl, dxdtheta, mu_oil).total()
    }

    /// Term 5, auxiliaries: `T5 = a5 (1 + k5 |ω|) · sgn_s(ω)` \[N m\], ω \[rad/s\] (physics.md
    /// §7.1 term 5, a_5 + b_5 ω with b_5 = a5 k5).
    pub fn auxiliaries_torque<S: Scalar>(&self, omega: S) -> S {
        let abs_w = smooth_abs(omega, self.omega_sign_eps);
        (abs_w * self.k5 + 1.0) * smooth_sign(omega, self.omega_sign_eps) * self.a5
    }

    /// Term 6, crankshaft bearings (Petroff): `T6 = a6 μ ω Σ_b n_b π D³ L/(4c)` \[N m\];
    /// ω \[rad/s\], μ \[Pa s\] (physics.md §7.1 term 6). Odd in ω, so it needs no sign smoothing.
    pub fn bearing_torque<S: Scalar>(&self, omega: S, mu_oil: f64) -> S {
        let g = self.main_bearings.petroff_factor() + self.rod_bearings.petroff_factor();
        omega * (self.a6 * mu_oil.max(0.0) * g)
    }

    /// Engine-level friction, terms 5 + 6 \[N m\]: `a5 (1 + k5|ω|) sgn_s(ω) + a6 μ ω Σ
    /// π D³L/(4c)` (Rezeka & Henein via physics.md §7.1). ω \[rad/s\], μ \[Pa s\].
    pub fn engine_torque<S: Scalar>(&self, omega: S, mu_oil: f64) -> S {
        self.auxiliaries_torque(omega) + self.bearing_torque(omega, mu_oil)
    }

    /// Cycle-mean friction torque of the whole engine, by term \[N m\], at the reference
    /// point `r` (all cylinders following `r.p_cyl`, constant ω):
    /// `T̄ = n_cyl · (1/n) Σ_i T_cyl(θ_i) + T5 + T6`, rectangle rule on the periodic
    /// samples. `target_fmep_pa` is ignored.
    pub fn cycle_mean(&self, r: &FmepReference<'_>) -> Result<FrictionBreakdown, FrictionError> {
        check_reference(r, false)?;
        let n = r.p_cyl.len();
        let mut sum = [0.0_f64; 4];
        for (i, &p) in r.p_cyl.iter().enumerate() {
            let theta = CYCLE_RAD * i as f64 / n as f64;
            let dx = slider_crank_dxdtheta(theta, r.crank_radius_m, r.conrod_length_m);
            let t = self.cylinder_terms(theta, r.omega, p, dx, r.mu_oil);
            sum[0] += t.ring_hydro;
            sum[1] += t.ring_mixed;
            sum[2] += t.skirt;
            sum[3] += t.valve_train;
        }
        let k = r.n_cylinders as f64 / n as f64;
        Ok(FrictionBreakdown {
            ring_hydro: sum[0] * k,
            ring_mixed: sum[1] * k,
            skirt: sum[2] * k,
            valve_train: sum[3] * k,
            auxiliaries: self.auxiliaries_torque(r.omega),
            bearings: self.bearing_torque(r.omega, r.mu_oil),
        })
    }

    /// Scale the coefficients so that the cycle-mean fmep at the reference point equals
    /// `r.target_fmep_pa`, with each component carrying its share from `self.shares`
    /// (normalised to sum 1). This is how NTUA set the Rezeka–Henein constants
    /// (physics.md §7.1). Method: evaluate each term's cycle mean with unit coefficient
    /// (the model is linear in each coefficient), then
    /// `a_j = share_j · T̄_target / T̄_j(a_j = 1)`, with `T̄_target = fmep V_d/(4π)`.
    /// With the Stribeck ring law, `a_stribeck` takes the ring_hydro + ring_mixed share
    /// (and a1, a2 are left untouched). k5 and the geometry are kept.
    ///
    /// Returns the calibrated breakdown. On error the coefficients are unchanged.
    pub fn calibrate_to_fmep(&mut self, r: &FmepReference<'_>) -> Result<FrictionBreakdown, FrictionError> {
        check_reference(r, true)?;
        let share_sum = self.shares.total();
        if !(share_sum.is_finite() && share_sum > 0.0) {
            return Err(FrictionError::InvalidReference("shares"));
        }
        let mut unit = self.clone();
        unit.a1 = 1.0;
        unit.a2 = 1.0;
        unit.a3 = 1.0;
        unit.a4 = 1.0;
        unit.a5 = 1.0;
        unit.a6 = 1.0;
        unit.a_stribeck = 1.0;
        let u = unit.cycle_mean(r)?;
        let target = fmep_to_mean_torque(r.target_fmep_pa, r.v_d_total_m3);
        let sh = &self.shares;
        let scale = |share: f64, mean: f64, name: &'static str| -> Result<f64, FrictionError> {
            let share = share / share_sum;
            if share == 0.0 {
                Ok(0.0)
            } else if mean > 0.0 && mean.is_finite() {
                Ok(share * target / mean)
            } else {
                Err(FrictionError::DegenerateTerm(name))
            }
        };
        let stribeck = matches!(self.ring_model, RingFrictionModel::Stribeck(_));
        let (a1, a2, a_str) = if stribeck {
            let a = scale(sh.ring_hydro + sh.ring_mixed, u.ring_hydro, "rings (Stribeck)")?;
            (self.a1, self.a2, a)
        } else {
            (
                scale(sh.ring_hydro, u.ring_hydro, "ring_hydro")?,
                scale(sh.ring_mixed, u.ring_mixed, "ring_mixed")?,
                self.a_stribeck,
            )
        };
        let a3 = scale(sh.skirt, u.skirt, "skirt")?;
        let a4 = scale(sh.valve_train, u.valve_train, "valve_train")?;
        let a5 = scale(sh.auxiliaries, u.auxiliaries, "auxiliaries")?;
        let a6 = scale(sh.bearings, u.bearings, "bearings")?;
        self.a1 = a1;
        self.a2 = a2;
        self.a3 = a3;
        self.a4 = a4;
        self.a5 = a5;
        self.a6 = a6;
        self.a_stribeck = a_str;
        self.cycle_mean(r)
    }
}

fn check_reference(r: &FmepReference<'_>, need_target: bool) -> Result<(), FrictionError> {
    let pos = |x: f64| x.is_finite() && x > 0.0;
    if r.p_cyl.is_empty() {
        return Err(FrictionError::EmptyPressureTrace);
    }
    if r.p_cyl.iter().any(|p| !p.is_finite()) {
        return Err(FrictionError::InvalidReference("p_cyl"));
    }
    let checks = [
        (r.omega, "omega"),
        (r.mu_oil, "mu_oil"),
        (r.crank_radius_m, "crank_radius_m"),
        (r.conrod_length_m, "conrod_length_m"),
        (r.v_d_total_m3, "v_d_total_m3"),
        (r.n_cylinders as f64, "n_cylinders"),
    ];
    for (v, name) in checks {
        if !pos(v) {
            return Err(FrictionError::InvalidReference(name));
        }
    }
    if r.conrod_length_m <= r.crank_radius_m {
        return Err(FrictionError::InvalidReference("conrod_length_m"));
    }
    if need_target && !pos(r.target_fmep_pa) {
        return Err(FrictionError::InvalidReference("target_fmep_pa"));
    }
    Ok(())
}

/// Mean friction torque of a 4-stroke engine from its fmep: `T̄ = fmep · V_d / (4π)`
/// \[N m\]; fmep \[Pa\], V_d total swept volume \[m³\] (work per cycle fmep·V_d over 4π rad).
/// Source: definition of mean effective pressure (Heywood 1988 §2.7).
pub fn fmep_to_mean_torque<S: Scalar>(fmep_pa: S, v_d_total_m3: f64) -> S {
    fmep_pa * (v_d_total_m3 / CYCLE_RAD)
}

/// Inverse of [`fmep_to_mean_torque`]: `fmep = 4π T̄ / V_d` \[Pa\]; T̄ \[N m\], V_d \[m³\]
/// (definition of mean effective pressure).
pub fn mean_torque_to_fmep<S: Scalar>(torque_nm: S, v_d_total_m3: f64) -> S {
    torque_nm * (CYCLE_RAD / v_d_total_m3.max(1e-12))
}

/// Transient friction correction (Rakopoulos et al. 1998, eq. 2, per the source
/// papers; physics.md §7.3 \[F\]): `T_fr,tr = T_fr,st · (1 + c · α/α_max)`,
/// α = dω/dt \[rad/s²\].
///
/// Defaults: c = 0.4 (source papers), α_max = 50 rad/s² [F: the papers do not define it;
/// use the largest |α| of the transient], `signed = false` (use |α|, the physics.md safe
/// default: friction overshoot in any transient), `alpha_eps` = 0.1 rad/s² (half-width
/// of the smooth |α|).
#[derive(Clone, Debug)]
pub struct TransientFriction {
    /// Correction constant c \[-\].
    pub c: f64,
    /// Normalising acceleration α_max \[rad/s²\].
    pub alpha_max_rad_s2: f64,
    /// Use the signed α (friction falls while decelerating) instead of |α|.
    pub signed: bool,
    /// Half-width of the smooth |α| \[rad/s²\].
    pub alpha_eps: f64,
}

impl Default for TransientFriction {
    fn default() -> Self {
        Self { c: 0.4, alpha_max_rad_s2: 50.0, signed: false, alpha_eps: 0.1 }
    }
}

impl TransientFriction {
    /// Multiplier `1 + c |α|_s/α_max` (or `1 + c α/α_max` if `signed`) \[-\]; α \[rad/s²\].
    /// |α| is smoothed (`sqrt(α² + ε²)`); the signed form is softly floored at 0 so
    /// friction can never reverse. Source: Rakopoulos et al. 1998 via physics.md §7.3.
    pub fn factor<S: Scalar>(&self, alpha: S) -> S {
        let a_max = self.alpha_max_rad_s2.abs().max(1e-12);
        if self.signed {
            soft_floor(alpha * (self.c / a_max) + 1.0, 0.0, 0.05)
        } else {
            smooth_abs(alpha, self.alpha_eps) * (self.c / a_max) + 1.0
        }
    }
}

/// Chen & Flynn (1965, SAE 650733) mean fmep correlation, physics.md §7.4 [L form, F
/// constants]: `fmep [bar] = C + A p_max[bar] + B S̄p + Q S̄p²`.
///
/// Defaults (the "widely used set"): C = 0.137 bar, A = 0.005 \[-\], B = 0.162 bar s/m,
/// Q = 0 bar s²/m². Calibrate C and B for this engine (physics.md notes the set is at
/// the high end for a 16.6 L engine).
#[derive(Clone, Debug)]
pub struct ChenFlynn {
    /// Constant term C \[bar\].
    pub c_bar: f64,
    /// Peak-pressure coefficient A \[-\] (bar per bar).
    pub a: f64,
    /// Mean-piston-speed coefficient B \[bar s/m\].
    pub b_bar_s_m: f64,
    /// Quadratic piston-speed coefficient Q \[bar s²/m²\].
    pub q_bar_s2_m2: f64,
}

impl Default for ChenFlynn {
    fn default() -> Self {
        Self { c_bar: 0.137, a: 0.005, b_bar_s_m: 0.162, q_bar_s2_m2: 0.0 }
    }
}

impl ChenFlynn {
    /// fmep \[Pa\] = 1e5 · (C + A p_max/1e5 + B S̄p + Q S̄p²), p_max the cycle peak
    /// cylinder pressure \[Pa\], S̄p = 2SN/60 the mean piston speed \[m/s\]
    /// (Chen & Flynn 1965 via physics.md §7.4).
    pub fn fmep_pa<S: Scalar>(&self, p_max_pa: S, mean_piston_speed: S) -> S {
        let sp = mean_piston_speed;
        (p_max_pa * (self.a * 1e-5) + sp * self.b_bar_s_m + sp * sp * self.q_bar_s2_m2 + self.c_bar) * 1e5
    }

    /// Mean friction torque of a 4-stroke engine \[N m\]:
    /// `T_fr = fmep · V_d,total/(4π) · sgn_s(ω)`, opposing rotation (module docs);
    /// p_max \[Pa\], S̄p \[m/s\], V_d total swept volume \[m³\], ω \[rad/s\], `omega_eps` the
    /// smooth-sign half-width \[rad/s\].
    pub fn mean_torque<S: Scalar>(
        &self,
        p_max_pa: S,
        mean_piston_speed: S,
        v_d_total_m3: f64,
        omega: S,
        omega_eps: f64,
    ) -> S {
        fmep_to_mean_torque(self.fmep_pa(p_max_pa, mean_piston_speed), v_d_total_m3) * smooth_sign(omega, omega_eps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::oil::{OilGrade, viscosity_pa_s};
    use crate::scalar::{Dual64, DualNum};

    const R: f64 = 0.090;
    const L: f64 = 0.350;
    const VD_TOT: f64 = 0.016625;
    const OMEGA: f64 = 1500.0 * PI / 30.0;

    fn volume(theta: f64) -> f64 {
        let ap = PI * 0.14 * 0.14 / 4.0;
        let lam = R / L;
        let x = R * (1.0 - theta.cos()) + L * (1.0 - (1.0 - (lam * theta.sin()).powi(2)).sqrt());
        1.659212e-4 + ap * x
    }

    /// Representative fired cycle: polytropic compression/expansion from 2 bar at BDC
    /// with a Gaussian combustion bump, peak ≈ 140 bar a few degrees ATDC; 2 bar in the
    /// gas-exchange strokes.
    fn pressure_trace(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let th = 4.0 * PI * i as f64 / n as f64;
                let deg = th.to_degrees();
                let rel = if deg > 360.0 { deg - 720.0 } else { deg };
                if rel.abs() <= 180.0 {
                    let poly = 2e5 * (volume(PI) / volume(th)).powf(1.35);
                    poly * (1.0 + 0.6 * (-((rel - 10.0) / 25.0).powi(2)).exp())
                } else {
                    2e5
                }
            })
            .collect()
    }

    fn reference(p: &[f64], mu: f64) -> FmepReference<'_> {
        FmepReference {
            omega: OMEGA,
            mu_oil: mu,
            p_cyl: p,
            crank_radius_m: R,
            conrod_length_m: L,
            n_cylinders: 6,
            v_d_total_m3: VD_TOT,
            target_fmep_pa: 1.8e5,
        }
    }

    #[test]
    fn calibration_hits_target_fmep_and_shares() {
        let p = pressure_trace(1440);
        let mu = viscosity_pa_s(OilGrade::Sae30, 363.15);
        for stribeck in [false, true] {
            let mut rh = RezekaHenein::default();
            if stribeck {
                rh.ring_model = RingFrictionModel::Stribeck(StribeckRing::default());
            }
            let r = reference(&p, mu);
            let b = rh.calibrate_to_fmep(&r).unwrap();
            let fmep = b.fmep_pa(VD_TOT);
            assert!((fmep - 1.8e5).abs() / 1.8e5 < 1e-6, "fmep {fmep}");
            // independent re-evaluation
            let fmep2 = rh.cycle_mean(&r).unwrap().fmep_pa(VD_TOT);
            assert!((fmep2 / 1e5 - 1.8).abs() < 1e-6);
            let t = b.total();
            assert!((b.bearings / t - 0.25).abs() < 1e-9);
            assert!((b.valve_train / t - 0.10).abs() < 1e-9);
            assert!((b.auxiliaries / t - 0.15).abs() < 1e-9);
            assert!(((b.ring_hydro + b.ring_mixed + b.skirt) / t - 0.50).abs() < 1e-9);
        }
    }

    #[test]
    fn defaults_are_calibrated() {
        let p = pressure_trace(1440);
        let mu = viscosity_pa_s(OilGrade::Sae30, 363.15);
        for model in [RingFrictionModel::RezekaHenein, RingFrictionModel::Stribeck(StribeckRing::default())] {
            let rh = RezekaHenein { ring_model: model, ..Default::default() };
            let fmep = rh.cycle_mean(&reference(&p, mu)).unwrap().fmep_pa(VD_TOT);
            assert!((fmep / 1.8e5 - 1.0).abs() < 0.01, "{fmep}");
        }
    }

    #[test]
    fn dual_derivatives_match_finite_differences() {
        let rh =
            RezekaHenein { ring_model: RingFrictionModel::Stribeck(StribeckRing::default()), ..Default::default() };
        let f = |th: Dual64, w: Dual64, p: Dual64| {
            let dx = th.sin() * R; // any smooth dx/dθ will do for the check
            rh.cylinder_torque(th, w, p, dx, 0.01) + rh.engine_torque(w, 0.01)
        };
        let (th, w, p) = (0.3, OMEGA, 60e5);
        for k in 0..3 {
            let e = |i: usize| if i == k { 1.0 } else { 0.0 };
            let d = f(Dual64::new(th, e(0)), Dual64::new(w, e(1)), Dual64::new(p, e(2))).eps;
            let h = [1e-6, 1e-4, 1.0][k];
            let fp = f(Dual64::from(th + h * e(0)), Dual64::from(w + h * e(1)), Dual64::from(p + h * e(2))).re;
            let fm = f(Dual64::from(th - h * e(0)), Dual64::from(w - h * e(1)), Dual64::from(p - h * e(2))).re;
            let fd = (fp - fm) / (2.0 * h);
            assert!((d - fd).abs() < 1e-5 * (1.0 + fd.abs()), "arg {k}: {d} vs {fd}");
        }
    }

    #[test]
    fn calibration_rejects_bad_reference() {
        let mut rh = RezekaHenein::default();
        let before = rh.a1;
        let r = reference(&[], 0.01);
        assert_eq!(rh.calibrate_to_fmep(&r), Err(FrictionError::EmptyPressureTrace));
        let p = pressure_trace(10);
        let mut r = reference(&p, 0.01);
        r.target_fmep_pa = -1.0;
        assert!(rh.calibrate_to_fmep(&r).is_err());
        assert_eq!(rh.a1, before);
    }

    #[test]
    fn thicker_oil_gives_more_friction() {
        let p = pressure_trace(720);
        let mu90 = viscosity_pa_s(OilGrade::Sae30, 363.15);
        let mu60 = viscosity_pa_s(OilGrade::Sae30, 333.15);
        assert!(mu60 > mu90);
        for stribeck in [false, true] {
            let mut rh = RezekaHenein::default();
            if stribeck {
                rh.ring_model = RingFrictionModel::Stribeck(StribeckRing::default());
            }
            rh.calibrate_to_fmep(&reference(&p, mu90)).unwrap();
            let hot = rh.cycle_mean(&reference(&p, mu90)).unwrap().total();
            let cold = rh.cycle_mean(&reference(&p, mu60)).unwrap().total();
            assert!(cold > hot * 1.05, "cold {cold} hot {hot}");
            // SAE 50 vs SAE 30 at the same temperature
            let mu50 = viscosity_pa_s(OilGrade::Sae50, 363.15);
            let thick = rh.cycle_mean(&reference(&p, mu50)).unwrap().total();
            assert!(thick > hot);
        }
    }

    #[test]
    fn mixed_lubrication_peaks_near_firing_tdc() {
        let n = 1440;
        let p = pressure_trace(n);
        let mu = viscosity_pa_s(OilGrade::Sae30, 363.15);
        let mut rh = RezekaHenein::default();
        rh.calibrate_to_fmep(&reference(&p, mu)).unwrap();
        let mut best = (0.0, f64::MIN);
        for (i, &pc) in p.iter().enumerate() {
            let th = 4.0 * PI * i as f64 / n as f64;
            let dx = slider_crank_dxdtheta(th, R, L);
            let t = rh.cylinder_terms(th, OMEGA, pc, dx, mu).ring_mixed;
            if t > best.1 {
                best = (th.to_degrees(), t);
            }
        }
        let deg = if best.0 > 360.0 { best.0 - 720.0 } else { best.0 };
        assert!(deg.abs() < 40.0, "peak at {deg} °CA");
        // and the mixed-film term is positive (opposes forward rotation)
        assert!(best.1 > 0.0);
    }

    #[test]
    fn friction_opposes_rotation_and_is_smooth_at_zero_speed() {
        let rh = RezekaHenein::default();
        let mu = 0.01;
        let fwd = rh.cylinder_torque(1.0, OMEGA, 50e5, 0.08, mu) + rh.engine_torque(OMEGA, mu);
        let back = rh.cylinder_torque(1.0, -OMEGA, 50e5, 0.08, mu) + rh.engine_torque(-OMEGA, mu);
        assert!(fwd > 0.0 && back < 0.0);
        assert!((fwd + back).abs() < 1e-9 * fwd);
        for model in [RingFrictionModel::RezekaHenein, RingFrictionModel::Stribeck(StribeckRing::default())] {
            let mut rh = rh.clone();
            rh.ring_model = model;
            for &th in &[0.0, PI, 2.0 * PI, 1.0] {
                let w = Dual64::new(0.0, 1.0);
                let t = rh.cylinder_torque(Dual64::from(th), w, Dual64::from(1e5), Dual64::from(0.0), mu)
                    + rh.engine_torque(w, mu);
                assert!(t.re.abs() < 1e-12);
                assert!(t.eps.is_finite());
                let t = rh.cylinder_torque(
                    Dual64::new(th, 1.0),
                    Dual64::from(OMEGA),
                    Dual64::from(1e5),
                    Dual64::from(0.0),
                    mu,
                );
                assert!(t.re.is_finite() && t.eps.is_finite());
            }
        }
    }

    #[test]
    fn stribeck_coefficient_is_continuous() {
        let st = StribeckRing::default();
        assert!((st.coefficient(1e-6_f64) - 0.28).abs() < 1e-12);
        let s = 2e-4_f64;
        assert!((st.coefficient(s) - 3.0 * s.sqrt()).abs() < 1e-12);
        let mut prev = st.coefficient(st.s_cr);
        let mut s = st.s_cr;
        while s < 4.0 * st.s_cr {
            s += 1e-9;
            let f = st.coefficient(s);
            assert!((f - prev).abs() < 1e-4);
            prev = f;
        }
        let d = st.coefficient(Dual64::new(0.0, 1.0));
        assert!(d.re.is_finite() && d.eps.is_finite());
    }

    #[test]
    fn transient_factor() {
        let tf = TransientFriction::default();
        assert!((tf.factor(50.0_f64) - 1.4).abs() < 1e-4);
        assert!((tf.factor(-50.0_f64) - 1.4).abs() < 1e-4);
        assert!((tf.factor(0.0_f64) - 1.0).abs() < 1e-3);
        let signed = TransientFriction { signed: true, ..Default::default() };
        assert!((signed.factor(-50.0_f64) - 0.6).abs() < 1e-12);
        assert!(signed.factor(-1e4_f64) >= 0.0);
    }

    #[test]
    fn chen_flynn_check_value() {
        // physics.md §7.4: 1500 rpm (S̄p = 9 m/s), p_max = 140 bar → ≈ 2.3 bar
        let cf = ChenFlynn::default();
        let fmep = cf.fmep_pa(140e5_f64, 9.0);
        assert!((fmep - 2.295e5).abs() < 1.0, "{fmep}");
        let t = cf.mean_torque(140e5, 9.0, VD_TOT, OMEGA, 0.5);
        assert!((t - 2.295e5 * VD_TOT / (4.0 * PI)).abs() < 1e-3 * t);
        assert!((t - 303.6).abs() < 0.1);
        assert!(cf.mean_torque(140e5, 9.0, VD_TOT, -OMEGA, 0.5) < 0.0);
        let back: f64 = mean_torque_to_fmep(fmep_to_mean_torque(1.8e5, VD_TOT), VD_TOT);
        assert!((back - 1.8e5).abs() < 1e-6);
    }
}
