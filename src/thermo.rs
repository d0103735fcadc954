//! Thermodynamic properties of the working gas: NASA 7-coefficient species polynomials and
//! the lean air/combustion-products mixture described by one scalar, the burned-fuel mass
//! fraction `x`.
//!
//! Sources: `physics.md` §1 (NASA polynomials §1.1, mixture rules §1.2, burned-fuel-fraction
//! composition §1.3, sensible-enthalpy datum "Option A" §1.5); coefficients from NASA TM-4513
//! (McBride, Gordon & Reno 1993) as shipped in Cantera 3.2.0's `nasa_gas.yaml`.
//!
//! Units are SI with the kmol: T in K, molar properties in J/kmol and J/(kmol K), specific
//! properties in J/kg and J/(kg K), molar masses in kg/kmol.
//!
//! Everything that a solver differentiates is generic over [`Scalar`], so the same code gives
//! values with `f64` and exact directional derivatives with dual numbers. Branches test only
//! real parts, so a dual perturbation follows the branch of its base point.

use crate::scalar::{Scalar, c, is_real};

/// Universal gas constant R_u \[J/(kmol K)\].
///
/// The exact SI value N_A·k_B = 6.02214076e26 /kmol × 1.380649e-23 J/K (CODATA 2018, exact
/// since the 2019 SI redefinition); it is Cantera's `ct.gas_constant`, which the reference
/// data were made with. physics.md §1.1 rounds it to 8314.4626.
pub const R_U: f64 = 8314.46261815324;

/// Reference temperature of the sensible-enthalpy datum \[K\]: h_s,i(T_REF) = 0 (physics.md §1.5,
/// Option A). It is also the temperature at which NASA TM-4513 sets the elements' enthalpy to 0.
pub const T_REF: f64 = 298.15;

/// Lowest temperature the inversion [`GasModel::temperature_from_u`] iterates at \[K\].
pub const T_MIN_INVERSION: f64 = 150.0;

/// Highest temperature the inversion [`GasModel::temperature_from_u`] iterates at \[K\].
pub const T_MAX_INVERSION: f64 = 6000.0;

/// NASA 7-coefficient polynomial fit of one species' ideal-gas standard-state properties,
/// in two temperature ranges joined at `t_mid` (physics.md §1.1; NASA TM-4513):
///
/// ```text
/// cp/R_u     = a1 + a2 T + a3 T² + a4 T³ + a5 T⁴
/// h/(R_u T)  = a1 + a2 T/2 + a3 T²/3 + a4 T³/4 + a5 T⁴/5 + a6/T
/// s°/R_u     = a1 ln T + a2 T + a3 T²/2 + a4 T³/3 + a5 T⁴/4 + a7
/// ```
///
/// h is absolute (includes the enthalpy of formation; elements at 298.15 K have h = 0) and
/// s° is at p_ref = 1 atm. The data are fitted on \[200, 6000\] K; outside that range the
/// polynomials are simply evaluated (no clamping, no warning), because a solver's trial state
/// may stray there briefly and a smooth continuation is better than a kink.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nasa7 {
    /// Species name as in `nasa_gas.yaml`.
    pub name: &'static str,
    /// Molar mass M \[kg/kmol\].
    pub molar_mass: f64,
    /// Temperature joining the two ranges \[K\].
    pub t_mid: f64,
    /// Coefficients a1..a7 for T ≤ t_mid.
    pub low: [f64; 7],
    /// Coefficients a1..a7 for T > t_mid.
    pub high: [f64; 7],
}

/// O2 from NASA TM-4513 (`nasa_gas.yaml`, note TPIS89), 200–1000–6000 K; digits exactly as in
/// `shared/data/cantera/nasa7_coefficients.json`.
pub const O2: Nasa7 = Nasa7 {
    name: "O2",
    molar_mass: 31.998,
    t_mid: 1000.0,
    low: [3.78245636, -0.00299673415, 9.847302e-06, -9.68129508e-09, 3.24372836e-12, -1063.94356, 3.65767573],
    high: [3.66096083, 0.000656365523, -1.41149485e-07, 2.05797658e-11, -1.29913248e-15, -1215.97725, 3.41536184],
};

/// N2 from NASA TM-4513 (`nasa_gas.yaml`, note TPIS78), 200–1000–6000 K.
pub const N2: Nasa7 = Nasa7 {
    name: "N2",
    molar_mass: 28.014,
    t_mid: 1000.0,
    low: [3.53100528, -0.000123660987, -5.02999437e-07, 2.43530612e-09, -1.40881235e-12, -1046.97628, 2.96747468],
    high: [2.95257626, 0.00139690057, -4.92631691e-07, 7.86010367e-11, -4.60755321e-15, -923.948645, 5.87189252],
};

/// CO2 from NASA TM-4513 (`nasa_gas.yaml`, note L 7/88), 200–1000–6000 K.
pub const CO2: Nasa7 = Nasa7 {
    name: "CO2",
    molar_mass: 44.009,
    t_mid: 1000.0,
    low: [2.35677352, 0.00898459677, -7.12356269e-06, 2.45919022e-09, -1.43699548e-13, -48371.9697, 9.90105222],
    high: [4.63659493, 0.00274131991, -9.95828531e-07, 1.60373011e-10, -9.16103468e-15, -49024.9341, -1.93534855],
};

/// H2O from NASA TM-4513 (`nasa_gas.yaml`, note L 8/89), 200–1000–6000 K.
pub const H2O: Nasa7 = Nasa7 {
    name: "H2O",
    molar_mass: 18.015,
    t_mid: 1000.0,
    low: [4.19864056, -0.0020364341, 6.52040211e-06, -5.48797062e-09, 1.77197817e-12, -30293.7267, -0.849032208],
    high: [2.67703787, 0.00297318329, -7.7376969e-07, 9.44336689e-11, -4.26900959e-15, -29885.8938, 6.88255571],
};

/// CO from NASA TM-4513 (`nasa_gas.yaml`, note TPIS79), 200–1000–6000 K. Not part of the lean
/// mixture of [`GasModel`]; kept for rich-product models (physics.md §1.4).
pub const CO: Nasa7 = Nasa7 {
    name: "CO",
    molar_mass: 28.01,
    t_mid: 1000.0,
    low: [3.57953347, -0.00061035368, 1.01681433e-06, 9.07005884e-10, -9.04424499e-13, -14344.086, 3.50840928],
    high: [3.04848583, 0.00135172818, -4.85794075e-07, 7.88536486e-11, -4.69807489e-15, -14266.1171, 6.0170979],
};

/// cp/R_u of one coefficient set: a1 + a2 T + a3 T² + a4 T³ + a5 T⁴ \[-\] (Horner form).
#[inline]
fn cp_r<S: Scalar>(a: &[f64; 7], t: S) -> S {
    t * (t * (t * (t * a[4] + a[3]) + a[2]) + a[1]) + a[0]
}

/// h/R_u of one coefficient set: a1 T + a2 T²/2 + a3 T³/3 + a4 T⁴/4 + a5 T⁵/5 + a6 \[K\].
/// Written without the 1/T of the textbook form so that T → 0 stays finite.
#[inline]
fn h_r<S: Scalar>(a: &[f64; 7], t: S) -> S {
    t * (t * (t * (t * (t * (a[4] / 5.0) + a[3] / 4.0) + a[2] / 3.0) + a[1] / 2.0) + a[0]) + a[5]
}

/// s°/R_u of one coefficient set: a1 ln T + a2 T + a3 T²/2 + a4 T³/3 + a5 T⁴/4 + a7 \[-\].
#[inline]
fn s_r<S: Scalar>(a: &[f64; 7], t: S) -> S {
    t.ln() * a[0] + t * (t * (t * (t * (a[4] / 4.0) + a[3] / 3.0) + a[2] / 2.0) + a[1]) + a[6]
}

impl Nasa7 {
    /// The coefficient set used at temperature `t` \[K\].
    ///
    /// `T ≤ t_mid` takes the low set, like Cantera (`NasaPoly2::updateProperties` tests
    /// `T <= m_midT`). The two fits differ at t_mid by up to ~5e-9 relative (TM-4513 data),
    /// so the choice at exactly t_mid is visible at the reference data's precision (its grid
    /// contains 1000 K); taking Cantera's side makes the comparison exact there too.
    #[inline]
    fn coeffs(&self, t: f64) -> &[f64; 7] {
        if t <= self.t_mid { &self.low } else { &self.high }
    }

    /// Specific gas constant R = R_u/M \[J/(kg K)\].
    pub fn r_specific(&self) -> f64 {
        R_U / self.molar_mass
    }

    /// Molar isobaric heat capacity cp = R_u (a1 + a2 T + a3 T² + a4 T³ + a5 T⁴)
    /// \[J/(kmol K)\], T in K (NASA TM-4513; physics.md §1.1).
    pub fn cp_molar<S: Scalar>(&self, t: S) -> S {
        cp_r(self.coeffs(t.re()), t) * R_U
    }

    /// Absolute molar enthalpy h = R_u (a1 T + a2 T²/2 + a3 T³/3 + a4 T⁴/4 + a5 T⁵/5 + a6)
    /// \[J/kmol\], including the enthalpy of formation at 298.15 K (NASA TM-4513; physics.md §1.1).
    pub fn h_molar<S: Scalar>(&self, t: S) -> S {
        h_r(self.coeffs(t.re()), t) * R_U
    }

    /// Standard-state molar entropy at p° = 1 atm,
    /// s° = R_u (a1 ln T + a2 T + a3 T²/2 + a4 T³/3 + a5 T⁴/4 + a7) \[J/(kmol K)\]
    /// (NASA TM-4513; physics.md §1.1). NaN for T ≤ 0.
    pub fn s_molar<S: Scalar>(&self, t: S) -> S {
        s_r(self.coeffs(t.re()), t) * R_U
    }

    /// Specific isobaric heat capacity cp/M \[J/(kg K)\].
    pub fn cp_mass<S: Scalar>(&self, t: S) -> S {
        self.cp_molar(t) / self.molar_mass
    }

    /// Absolute specific enthalpy h/M \[J/kg\] (datum: elements at 298.15 K, as NASA TM-4513).
    pub fn h_mass<S: Scalar>(&self, t: S) -> S {
        self.h_molar(t) / self.molar_mass
    }

    /// Absolute specific internal energy u = h − R T with R = R_u/M \[J/kg\] (ideal gas,
    /// physics.md §1.1).
    pub fn u_mass<S: Scalar>(&self, t: S) -> S {
        self.h_mass(t) - t * self.r_specific()
    }
}

/// Number of species of the lean mixture, in the order O2, N2, CO2, H2O.
pub const N_SPECIES: usize = 4;

/// Lean mixture of air and complete-combustion products of a CnHm fuel, described by the
/// burned-fuel mass fraction x = m_fuel,burned / m (physics.md §1.3).
///
/// Burning fuel mass m_fb in air, CnHm + (n + m/4) O2 → n CO2 + (m/2) H2O, consumes
/// (n + m/4) M_O2/M_f kg O2 and forms n M_CO2/M_f kg CO2 and (m/2) M_H2O/M_f kg H2O per kg
/// fuel; N2 is inert. With m_air = (1 − x) m the mass fractions are linear in x:
///
/// ```text
/// Y_i(x) = Y_i,air (1 − x) + e_i x
/// e_O2 = −(n + m/4) M_O2/M_f,  e_N2 = 0,  e_CO2 = n M_CO2/M_f,  e_H2O = (m/2) M_H2O/M_f
/// ```
///
/// Σ e_i = 1 (mass balance), so Σ Y_i = 1 for every x. The model is valid for
/// 0 ≤ x ≤ x_st; above x_st the same linear formulas are continued (Y_O2 < 0, non-physical)
/// rather than cut off, so that every property stays smooth for the solver's trial states.
/// Argon and other minor air constituents are ignored: air is O2 + N2 only.
///
/// Enthalpy datum (physics.md §1.5, Option A): sensible enthalpies
/// h_s,i(T) = h_i(T) − h_i(298.15 K), so heats of formation are excluded and the combustion
/// heat must be supplied as an explicit source ṁ_burn·LHV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasModel {
    /// Species O2, N2, CO2, H2O.
    species: [Nasa7; N_SPECIES],
    /// R_i = R_u/M_i \[J/(kg K)\].
    r_species: [f64; N_SPECIES],
    /// Absolute h_i(T_REF) \[J/kg\], subtracted to form sensible enthalpies.
    h_ref: [f64; N_SPECIES],
    /// Y_i,air \[-\].
    y_air: [f64; N_SPECIES],
    /// dY_i/dx = e_i − Y_i,air \[-\].
    dy_dx: [f64; N_SPECIES],
    /// Mole fraction of O2 in the (O2 + N2) air \[-\].
    air_o2_mole_fraction: f64,
    /// Carbon atoms n in CnHm.
    fuel_c: f64,
    /// Hydrogen atoms m in CnHm.
    fuel_h: f64,
    /// M_f \[kg/kmol\].
    fuel_molar_mass: f64,
    /// Stoichiometric burned fraction x_st \[-\].
    x_st: f64,
    /// Mixture polynomials of the low (T ≤ [`T_MID`]) and high temperature range.
    mix: [MixRange; 2],
    /// u_s(T_j, x) = air + x · slope at T_j = 150 K + j [`GUESS_DT`] \[J/kg\], for the
    /// inversion's starting point ([`GasModel::t_guess`]).
    guess_u_air: [f64; GUESS_INTERVALS + 1],
    guess_u_slope: [f64; GUESS_INTERVALS + 1],
    /// 1/c_v(T_j, x) ≈ dT/du at the same nodes needs c_v = air + x · slope \[J/(kg K)\].
    guess_cv_air: [f64; GUESS_INTERVALS + 1],
    guess_cv_slope: [f64; GUESS_INTERVALS + 1],
    /// R(x) = r_air + x · r_slope \[J/(kg K)\] (the species sum done once).
    r_air: f64,
    r_slope: f64,
}

/// Temperature joining the two ranges of every species of [`GasModel`] \[K\]. The mixture
/// polynomials ([`MixPoly`]) need one common joint; TM-4513 uses 1000 K for all four.
const T_MID: f64 = 1000.0;
const _: () = assert!(O2.t_mid == T_MID && N2.t_mid == T_MID && CO2.t_mid == T_MID && H2O.t_mid == T_MID);

/// Mixture cp and sensible h at one composition in one temperature range, as polynomials
/// in T \[J/(kg K)\], \[J/kg\]:
///
/// ```text
/// cp(T)  = c0 + c1 T + c2 T² + c3 T³ + c4 T⁴
/// h_s(T) = h0 + c0 T + c1 T²/2 + c2 T³/3 + c3 T⁴/4 + c4 T⁵/5
/// ```
///
/// c_k = Σ Y_i R_i a_i,k+1 and h0 = Σ Y_i (R_i a_i,6 − h_i(T_REF)) (physics.md §1.1, §1.2,
/// §1.5): the species sums of the NASA-7 terms, done once per composition instead of once
/// per species and temperature (the mixture rule is linear in Y_i, so this is the same
/// polynomial, only summed in another order). `cp` holds c0..c4, `h` holds
/// \[h0, c0, c1/2, c2/3, c3/4, c4/5\].
#[derive(Debug, Clone, Copy, PartialEq)]
struct MixPoly<S> {
    cp: [S; 5],
    h: [S; 6],
}

impl<S: Scalar> MixPoly<S> {
    /// cp(T) \[J/(kg K)\] (Horner form).
    #[inline]
    fn cp(&self, t: S) -> S {
        let c = &self.cp;
        t * (t * (t * (t * c[4] + c[3]) + c[2]) + c[1]) + c[0]
    }

    /// h_s(T) \[J/kg\] (Horner form; no 1/T, so T → 0 stays finite).
    #[inline]
    fn h(&self, t: S) -> S {
        let c = &self.h;
        t * (t * (t * (t * (t * c[5] + c[4]) + c[3]) + c[2]) + c[1]) + c[0]
    }

    /// dcp/dT = c1 + 2 c2 T + 3 c3 T² + 4 c4 T³ \[J/(kg K²)\] (Horner form).
    #[inline]
    fn dcp_dt(&self, t: S) -> S {
        let c = &self.cp;
        t * (t * (t * (c[4] * 4.0) + c[3] * 3.0) + c[2] * 2.0) + c[1]
    }
}

/// Number of intervals of the table behind [`GasModel::t_guess`].
const GUESS_INTERVALS: usize = 128;

/// Node spacing of that table \[K\]: [`T_MIN_INVERSION`] to [`T_MAX_INVERSION`].
const GUESS_DT: f64 = (T_MAX_INVERSION - T_MIN_INVERSION) / GUESS_INTERVALS as f64;

/// The mixture polynomial of one range as a function of x: coefficients
/// `air + x · slope`, since Y_i(x) is linear in x (physics.md §1.3).
#[derive(Debug, Clone, Copy, PartialEq)]
struct MixRange {
    air: MixPoly<f64>,
    slope: MixPoly<f64>,
}

impl MixRange {
    /// Σ_i w_i (per-species polynomial) for species weights `w` (Y_i,air or dY_i/dx).
    fn weighted(
        species: &[Nasa7; N_SPECIES],
        h_ref: &[f64; N_SPECIES],
        w: &[f64; N_SPECIES],
        high: bool,
    ) -> MixPoly<f64> {
        let mut p = MixPoly { cp: [0.0; 5], h: [0.0; 6] };
        for ((sp, href), wi) in species.iter().zip(h_ref).zip(w) {
            let a = if high { &sp.high } else { &sp.low };
            let r = R_U / sp.molar_mass;
            for (k, ak) in a[..5].iter().enumerate() {
                p.cp[k] += wi * r * ak;
                p.h[k + 1] += wi * r * ak / (k + 1) as f64;
            }
            p.h[0] += wi * (r * a[5] - href);
        }
        p
    }

    /// Coefficients at burned fraction x \[-\].
    #[inline]
    fn at<S: Scalar>(&self, x: S) -> MixPoly<S> {
        MixPoly {
            cp: std::array::from_fn(|k| x * self.slope.cp[k] + self.air.cp[k]),
            h: std::array::from_fn(|k| x * self.slope.h[k] + self.air.h[k]),
        }
    }

    /// (h_s, cp) at a fixed (f64) temperature `t` \[K\] and burned fraction x \[-\]: the
    /// polynomials are evaluated in f64 and only the combination in x is in `S`.
    #[inline]
    fn hs_cp_at_fixed_t<S: Scalar>(&self, t: f64, x: S) -> (S, S) {
        (x * self.slope.h(t) + self.air.h(t), x * self.slope.cp(t) + self.air.cp(t))
    }
}

impl GasModel {
    /// Build the mixture model for air with O2 mole fraction `air_o2_mole_fraction` (rest N2)
    /// and a fuel CnHm with n = `fuel_c`, m = `fuel_h` (physics.md §1.3).
    ///
    /// Y_O2,air = X_O2 M_O2 / (X_O2 M_O2 + (1 − X_O2) M_N2). The fuel molar mass is
    /// M_f = n M_C + m M_H with M_C = M_CO2 − M_O2 and M_H = (M_H2O − M_O2/2)/2, i.e. the atomic
    /// weights implied by the species molar masses (C 12.011, H 1.008, O 15.999, as Cantera),
    /// so that the reaction conserves mass to round-off.
    ///
    /// Expects 0 < X_O2 ≤ 1, n ≥ 0, m ≥ 0, n + m > 0; other inputs give meaningless (possibly
    /// non-finite) properties rather than a panic.
    pub fn new(air_o2_mole_fraction: f64, fuel_c: f64, fuel_h: f64) -> Self {
        let species = [O2, N2, CO2, H2O];
        let m_o2 = O2.molar_mass;
        let m_n2 = N2.molar_mass;
        let m_c = CO2.molar_mass - m_o2;
        let m_h = 0.5 * (H2O.molar_mass - 0.5 * m_o2);
        let fuel_molar_mass = fuel_c * m_c + fuel_h * m_h;

        let x_o2 = air_o2_mole_fraction;
        let m_air = x_o2 * m_o2 + (1.0 - x_o2) * m_n2;
        let y_air = [x_o2 * m_o2 / m_air, (1.0 - x_o2) * m_n2 / m_air, 0.0, 0.0];

        // Product yields e_i per kg of fuel burned (O2 consumed counts negative).
        let o2_stoich = fuel_c + 0.25 * fuel_h;
        let e = [
            -o2_stoich * m_o2 / fuel_molar_mass,
            0.0,
            fuel_c * CO2.molar_mass / fuel_molar_mass,
            0.5 * fuel_h * H2O.molar_mass / fuel_molar_mass,
        ];
        let dy_dx = [e[0] - y_air[0], e[1] - y_air[1], e[2] - y_air[2], e[3] - y_air[3]];
        // Y_O2(x_st) = 0: Y_O2,air (1 − x) = (−e_O2) x.
        let x_st = y_air[0] / (y_air[0] - e[0]);

        let h_ref = species.map(|s| s.h_mass(T_REF));
        let range = |high| MixRange {
            air: MixRange::weighted(&species, &h_ref, &y_air, high),
            slope: MixRange::weighted(&species, &h_ref, &dy_dx, high),
        };
        let mix = [range(false), range(true)];
        // u_s(T, x) = h_s(T, x) − R(x) T is linear in x: its value at x = 0 and its slope.
        let r_species = species.map(|s| s.r_specific());
        let r_air: f64 = (0..N_SPECIES).map(|i| y_air[i] * r_species[i]).sum();
        let r_slope: f64 = (0..N_SPECIES).map(|i| dy_dx[i] * r_species[i]).sum();
        let node = |j: usize| T_MIN_INVERSION + j as f64 * GUESS_DT;
        let m = |t: f64| &mix[usize::from(t > T_MID)];
        let guess_u_air = std::array::from_fn(|j| m(node(j)).air.h(node(j)) - r_air * node(j));
        let guess_u_slope = std::array::from_fn(|j| m(node(j)).slope.h(node(j)) - r_slope * node(j));
        let guess_cv_air = std::array::from_fn(|j| m(node(j)).air.cp(node(j)) - r_air);
        let guess_cv_slope = std::array::from_fn(|j| m(node(j)).slope.cp(node(j)) - r_slope);
        Self {
            species,
            r_species,
            h_ref,
            y_air,
            dy_dx,
            air_o2_mole_fraction,
            fuel_c,
            fuel_h,
            fuel_molar_mass,
            x_st,
            mix,
            guess_u_air,
            guess_u_slope,
            guess_cv_air,
            guess_cv_slope,
            r_air,
            r_slope,
        }
    }

    /// The project's default: dry air O2:N2 = 1:3.76 by mole (X_O2 = 1/4.76, as Cantera's
    /// reference mixtures and Heywood 1988 §3.1) burning n-dodecane C12H26 as the diesel
    /// surrogate (physics.md §1.1, §1.3).
    pub fn diesel() -> Self {
        Self::new(1.0 / 4.76, 12.0, 26.0)
    }

    /// The species, in the order of every per-species array: O2, N2, CO2, H2O.
    pub fn species(&self) -> &[Nasa7; N_SPECIES] {
        &self.species
    }

    /// O2 mole fraction of the air X_O2 \[-\], as given to [`GasModel::new`].
    pub fn air_o2_mole_fraction(&self) -> f64 {
        self.air_o2_mole_fraction
    }

    /// Fuel formula (n, m) of CnHm.
    pub fn fuel_formula(&self) -> (f64, f64) {
        (self.fuel_c, self.fuel_h)
    }

    /// Fuel molar mass M_f = n M_C + m M_H \[kg/kmol\] (170.34 for C12H26).
    pub fn fuel_molar_mass(&self) -> f64 {
        self.fuel_molar_mass
    }

    /// Mass fractions of fresh air, Y_i,air \[-\], order O2, N2, CO2, H2O (physics.md §1.3).
    pub fn air_mass_fractions(&self) -> [f64; N_SPECIES] {
        self.y_air
    }

    /// Constant slopes dY_i/dx = e_i − Y_i,air \[-\], order O2, N2, CO2, H2O (physics.md §1.3,
    /// §2.1: (∂u/∂x)_T = Σ u_i dY_i/dx).
    pub fn mass_fraction_slopes(&self) -> [f64; N_SPECIES] {
        self.dy_dx
    }

    /// Mass fractions Y_i(x) = Y_i,air + (dY_i/dx) x \[-\], order O2, N2, CO2, H2O, for
    /// burned-fuel fraction x \[-\] (physics.md §1.3). Linear continuation outside \[0, x_st\].
    pub fn mass_fractions<S: Scalar>(&self, x: S) -> [S; N_SPECIES] {
        std::array::from_fn(|i| x * self.dy_dx[i] + self.y_air[i])
    }

    /// Stoichiometric burned-fuel fraction x_st = Y_O2,air / (Y_O2,air + (n + m/4) M_O2/M_f)
    /// \[-\], where Y_O2(x_st) = 0 (physics.md §1.3; 0.0628 for C12H26 in air).
    pub fn x_stoich(&self) -> f64 {
        self.x_st
    }

    /// Stoichiometric fuel/air mass ratio F_st = x_st/(1 − x_st) \[-\] (physics.md §1.1: 0.0670).
    pub fn f_stoich(&self) -> f64 {
        self.x_st / (1.0 - self.x_st)
    }

    /// Stoichiometric air/fuel mass ratio AFR_st = (1 − x_st)/x_st
    /// = (n + m/4) M_O2 / (M_f Y_O2,air) \[-\] (physics.md §1.1: 14.92 for C12H26).
    pub fn afr_stoich(&self) -> f64 {
        (1.0 - self.x_st) / self.x_st
    }

    /// Burned fraction of complete lean products at air excess ratio λ ≥ 1 \[-\]:
    /// x = F/(1 + F), F = F_st/λ (products of fuel mass F per kg of air); λ \[-\]. The
    /// inverse of [`GasModel::lambda_from_x`] (physics.md §1.3).
    pub fn x_from_lambda(&self, lambda: f64) -> f64 {
        let f = self.f_stoich() / lambda;
        f / (1.0 + f)
    }

    /// Burned air excess ratio λ_b = F_st/F_b with F_b = x/(1 − x) \[-\] (physics.md §1.3:
    /// a mix of air and lean products equals the products at λ_b). Infinite for x = 0.
    pub fn lambda_from_x<S: Scalar>(&self, x: S) -> S {
        (-x + 1.0) / x * self.f_stoich()
    }

    /// Mixture molar mass M = 1 / Σ (Y_i/M_i) \[kg/kmol\] (physics.md §1.2).
    pub fn molar_mass<S: Scalar>(&self, x: S) -> S {
        self.r_gas(x).recip() * R_U
    }

    /// Specific gas constant R(x) = R_u Σ Y_i/M_i \[J/(kg K)\] (physics.md §1.2); linear in x,
    /// so evaluated as Σ Y_i,air R_i + x Σ (dY_i/dx) R_i with both sums formed once.
    pub fn r_gas<S: Scalar>(&self, x: S) -> S {
        x * self.r_slope + self.r_air
    }

    /// O2 mole fraction X_O2 = (Y_O2/M_O2) M(x) \[-\] (physics.md §1.2); 0 at x_st.
    pub fn o2_mole_fraction<S: Scalar>(&self, x: S) -> S {
        let y_o2 = self.mass_fractions(x)[0];
        y_o2 * self.r_species[0] / self.r_gas(x)
    }

    /// Species specific heats cp_i(T) \[J/(kg K)\], T \[K\], order O2, N2, CO2, H2O (NASA
    /// TM-4513; physics.md §1.1).
    pub fn cp_species<S: Scalar>(&self, t: S) -> [S; N_SPECIES] {
        std::array::from_fn(|i| self.species[i].cp_mass(t))
    }

    /// Species sensible enthalpies h_s,i(T) = h_i(T) − h_i(298.15 K) \[J/kg\], order O2, N2,
    /// CO2, H2O (physics.md §1.5 Option A). Use these for the enthalpy carried by a stream of
    /// a given species set; for a stream of mixture x use [`GasModel::h_sensible`].
    pub fn h_sensible_species<S: Scalar>(&self, t: S) -> [S; N_SPECIES] {
        std::array::from_fn(|i| self.species[i].h_mass(t) - self.h_ref[i])
    }

    /// The mixture polynomials of the range holding temperature `t` \[K\]: T ≤ 1000 K takes
    /// the low set, like [`Nasa7`] (and Cantera) for each species.
    #[inline]
    fn mix_range(&self, t: f64) -> &MixRange {
        &self.mix[usize::from(t > T_MID)]
    }

    /// Sensible enthalpy and cp of the mixture in one polynomial evaluation:
    /// (Σ Y_i h_s,i(T) \[J/kg\], Σ Y_i cp_i(T) \[J/(kg K)\]) (physics.md §1.2, §1.5), by the
    /// mixture polynomials ([`MixPoly`]).
    #[inline]
    fn hs_cp<S: Scalar>(&self, t: S, x: S) -> (S, S) {
        let p = self.mix_range(t.re()).at(x);
        (p.h(t), p.cp(t))
    }

    /// Mixture isobaric specific heat cp(T, x) = Σ Y_i(x) cp_i(T) \[J/(kg K)\] (physics.md §1.2),
    /// by the mixture polynomial (`MixPoly`).
    pub fn cp<S: Scalar>(&self, t: S, x: S) -> S {
        let m = self.mix_range(t.re());
        let c = |k: usize| x * m.slope.cp[k] + m.air.cp[k];
        t * (t * (t * (t * c(4) + c(3)) + c(2)) + c(1)) + c(0)
    }

    /// Mixture isochoric specific heat cv = cp − R(x) \[J/(kg K)\] (ideal gas, physics.md §1.2).
    pub fn cv<S: Scalar>(&self, t: S, x: S) -> S {
        self.cp(t, x) - self.r_gas(x)
    }

    /// Ratio of specific heats γ = cp/cv \[-\] (physics.md §1.2).
    pub fn gamma<S: Scalar>(&self, t: S, x: S) -> S {
        let cp = self.cp(t, x);
        cp / (cp - self.r_gas(x))
    }

    /// Mixture sensible enthalpy h_s(T, x) = Σ Y_i(x) \[h_i(T) − h_i(298.15 K)\] \[J/kg\]
    /// (physics.md §1.5 Option A: datum h_s = 0 at 298.15 K for every composition, so no
    /// heat of formation is included).
    pub fn h_sensible<S: Scalar>(&self, t: S, x: S) -> S {
        self.hs_cp(t, x).0
    }

    /// Mixture sensible internal energy u_s(T, x) = h_s(T, x) − R(x) T \[J/kg\]
    /// (physics.md §1.5 Option A). Same datum as [`GasModel::h_sensible`], so
    /// u_s(298.15 K) = −R T_REF ≠ 0 and h_s = u_s + p/ρ holds exactly.
    pub fn u_sensible<S: Scalar>(&self, t: S, x: S) -> S {
        self.h_sensible(t, x) - self.r_gas(x) * t
    }

    /// (∂h_s/∂x)_T = Σ (dY_i/dx) h_s,i(T) \[J/kg\], T \[K\] (physics.md §1.3, §1.5; exact: h_s
    /// is linear in x).
    pub fn dh_dx<S: Scalar>(&self, t: S) -> S {
        let hs = self.h_sensible_species(t);
        (0..N_SPECIES).fold(S::zero(), |acc, i| acc + hs[i] * self.dy_dx[i])
    }

    /// (∂u_s/∂x)_T = Σ (dY_i/dx) \[h_s,i(T) − R_i T\] \[J/kg\] (physics.md §2.1; exact because
    /// u_s is linear in x). `x` is accepted for symmetry with the other properties and
    /// does not change the value.
    pub fn du_dx<S: Scalar>(&self, t: S, x: S) -> S {
        let _ = x;
        let hs = self.h_sensible_species(t);
        (0..N_SPECIES).fold(S::zero(), |acc, i| acc + (hs[i] - t * self.r_species[i]) * self.dy_dx[i])
    }

    /// Temperature T \[K\] with u_s(T, x) = u, for sensible internal energy `u` \[J/kg\] and
    /// burned fraction `x` \[-\]; `t_guess` \[K\] is a starting point (e.g. the previous step's T).
    ///
    /// Method (physics.md §1.2): Newton's method in f64 on u_s(T, x.re()) − u.re() = 0 with
    /// du_s/dT = cv, from `t_guess`, to |T − T*| < 1e-10 K: the last step is below 1e-10 K or
    /// the quadratic-convergence estimate of the error after it is below 1e-11 K (two
    /// iterations from [`GasModel::t_guess`]).
    /// Each iterate also tightens a bracket \[lo, hi\]; a Newton step that leaves the bracket,
    /// is non-finite or meets cv ≤ 0 is replaced by bisection, so the iteration cannot diverge.
    /// Iterates are clamped to [`T_MIN_INVERSION`, `T_MAX_INVERSION`] = \[150, 6000\] K.
    ///
    /// The f64 result T0 is then refined by one Newton step in the scalar type,
    /// `T = T0 + (u − u_s(T0, x))/cv(T0, x)` (its real part is not moved across T_mid = 1000 K,
    /// where the two fits disagree by ~1e-9). Its real part moves by at most the f64 error
    /// (~1e-11 K) and lands on the root to round-off, and its dual part is the implicit
    /// derivative dT = du/cv − (∂u_s/∂x)_T dx/cv (implicit-function theorem; cv at T0, exact to
    /// ~1e-14 relative), so a dual-number Jacobian needs no iteration derivative.
    ///
    /// Edge cases (never panics):
    /// * `u` or `x` not finite: returns NaN, so the solver rejects the step.
    /// * `t_guess` not finite: starts from 1000 K instead (the guess only affects speed).
    /// * u below u_s(150 K) or above u_s(6000 K): T0 stays at the bound, and the final step
    ///   continues T linearly with cv frozen at the bound (C¹ and monotone in u, so a
    ///   Jacobian never sees a zero derivative); such a T lies outside \[150, 6000\] K and
    ///   signals a state the caller should reject.
    pub fn temperature_from_u<S: Scalar>(&self, u: S, x: S, t_guess: f64) -> S {
        self.refined_state(u, x, t_guess).0
    }

    /// [`GasModel::temperature_from_u`]'s temperature together with h_s and cp at it:
    /// (T \[K\], h_s \[J/kg\], cp \[J/(kg K)\]). h_s and cp come from the f64 root T0 by a
    /// first-order step, h_s(T) = h_s(T0) + cp(T0) δ and cp(T) = cp(T0) + cp'(T0) δ with
    /// δ = T − T0: δ's real part is the round-off step (~1e-11 K), so the neglected terms
    /// are ~1e-22 relative, and its dual part carries dT exactly, so the derivatives are
    /// those of h_s(T, x) and cp(T, x) at T0 (x enters exactly: the properties are linear in x).
    /// For `S = f64` the properties the Newton iteration ended with are returned directly
    /// (see `solve_t_f64`; they agree with evaluating at T0 to 1e-14 relative).
    fn refined_state<S: Scalar>(&self, u: S, x: S, t_guess: f64) -> (S, S, S) {
        let (u_re, x_re) = (u.re(), x.re());
        if !u_re.is_finite() || !x_re.is_finite() {
            let nan = c(f64::NAN);
            return (nan, nan, nan);
        }
        let (t0, props) = self.solve_t_f64(u_re, x_re, t_guess);
        // In f64 there are no dual parts to carry: the root and its properties are the result.
        if is_real::<S>()
            && let Some((h, cp)) = props
        {
            return (c(t0), c(h), c(cp));
        }
        // At the constant T0 the properties are linear in x: polynomials in f64, x in S.
        let range = self.mix_range(t0);
        let (h, cp) = range.hs_cp_at_fixed_t(t0, x);
        let r = self.r_gas(x);
        let step = (u - (h - r * t0)) / (cp - r);
        // T0 is a root of its own range's polynomial to round-off. If the round-off step
        // crosses T_MID it would land on the other fit, which differs by ~1e-9 relative
        // there (a residual of that size): keep the real part at T0, take only the dual part.
        let crosses = (t0 <= T_MID) != (t0 + step.re() <= T_MID);
        let step = if crosses && step.re().abs() < 1e-9 { step - step.re() } else { step };
        let dcp = x * range.slope.dcp_dt(t0) + range.air.dcp_dt(t0);
        (step + t0, h + cp * step, cp + dcp * step)
    }

    /// Temperature, sensible enthalpy and cp of a gas of sensible internal energy `u` \[J/kg\]
    /// and burned fraction `x` [-]: (T \[K\], h_s(T, x) \[J/kg\], cp(T, x) \[J/(kg K)\]), T from
    /// [`GasModel::temperature_from_u`] (same method and edge cases) started at
    /// [`GasModel::t_guess`], h_s and cp at that T as [`GasModel::h_sensible`] and
    /// [`GasModel::cp`] (physics.md §1.2, §1.5), taken by a first-order step from the f64
    /// root (which agrees with evaluating them at T to round-off, see `refined_state`;
    /// outside \[150, 6000\] K it continues them linearly). A pure function of (u, x).
    pub fn state_from_u<S: Scalar>(&self, u: S, x: S) -> (S, S, S) {
        self.refined_state(u, x, self.t_guess(u.re(), x.re()))
    }

    /// Starting temperature for the inversion of u_s(T, x) = u \[K\], for `u` \[J/kg\] and `x` [-]:
    /// in a table of u_s(T_j, x) and c_v(T_j, x) at 129 nodes from 150 K to 6000 K (45.7 K
    /// apart; the interval by bisection), the cubic Hermite interpolant of T(u) through the
    /// interval's ends with slopes dT/du = 1/c_v. Its error is at most 4.2e-5 K (measured by
    /// the test below for 0 ≤ x ≤ 1.2 x_st; 6.6e-4 K with 65 nodes), below the 2.2e-4 K from
    /// which [`GasModel::temperature_from_u`]'s Newton iteration stops after one step, where
    /// linear interpolation in the old 65-node table (0.4 K) needed two. In the interval
    /// holding T_MID = 1000 K, where the fits' c_v' jumps, it is 4.6e-4 K. Outside
    /// the table the end interval is continued linearly; a non-finite result (NaN input) is
    /// passed on, which [`GasModel::temperature_from_u`] replaces by its default start.
    pub fn t_guess(&self, u: f64, x: f64) -> f64 {
        let u_at = |j: usize| x * self.guess_u_slope[j] + self.guess_u_air[j];
        // Largest j < GUESS_INTERVALS with u_s(T_j) ≤ u (0 if none): u_s increases with T.
        let (mut lo, mut hi) = (0, GUESS_INTERVALS);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if u_at(mid) <= u {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (u0, u1) = (u_at(lo), u_at(lo + 1));
        let du = u1 - u0;
        let s = (u - u0) / du;
        let t0 = T_MIN_INVERSION + lo as f64 * GUESS_DT;
        if !(0.0..=1.0).contains(&s) {
            return t0 + s * GUESS_DT;
        }
        // Hermite basis on [0, 1]; the slopes in T per unit s are du/c_v.
        let cv_at = |j: usize| x * self.guess_cv_slope[j] + self.guess_cv_air[j];
        let (m0, m1) = (du / cv_at(lo), du / cv_at(lo + 1));
        let (s2, s3) = (s * s, s * s * s);
        let h01 = 3.0 * s2 - 2.0 * s3;
        let (h10, h11) = (s3 - 2.0 * s2 + s, s3 - s2);
        t0 + h01 * GUESS_DT + h10 * m0 + h11 * m1
    }

    /// Safeguarded Newton iteration of [`GasModel::temperature_from_u`], in f64 \[K\]; and,
    /// where it ends on a Newton step that stays in one range of the fits, h_s and cp at the
    /// root \[J/kg\], \[J/(kg K)\] by a first-order step from the last iterate, where both were
    /// evaluated: h_s + cp δ and cp + cp' δ, δ ≤ 2.2e-4 K the step, so the neglected terms
    /// are below ½ |cp'| δ² ≈ 1e-8 J/kg (1e-14 relative).
    fn solve_t_f64(&self, u: f64, x: f64, t_guess: f64) -> (f64, Option<(f64, f64)>) {
        /// Convergence threshold on the temperature step \[K\].
        const TOL: f64 = 1e-10;
        /// Newton converges in < 10 iterations from any guess in range; the rest is margin
        /// for bisection steps in pathological cases (cv ≤ 0 for x far outside \[0, 1\]).
        const MAX_ITER: usize = 40;
        /// Start used when the caller's guess is not finite \[K\].
        const DEFAULT_GUESS: f64 = 1000.0;

        let guess = if t_guess.is_finite() { t_guess } else { DEFAULT_GUESS };
        let mut t = guess.clamp(T_MIN_INVERSION, T_MAX_INVERSION);
        // Bracket: u_s(lo) ≤ u < u_s(hi) once the end is "known" (has been evaluated);
        // an unknown end is the clamp bound, which a Newton step may jump to once.
        let (mut lo, mut lo_known) = (T_MIN_INVERSION, false);
        let (mut hi, mut hi_known) = (T_MAX_INVERSION, false);
        // x is fixed: form the mixture coefficients of T's range once, and again only when
        // an iterate crosses into the other range.
        let r = self.r_gas(x);
        let mut range = usize::from(t > T_MID);
        let mut p = self.mix[range].at(x);
        for _ in 0..MAX_ITER {
            // u_s(T, x) and cv(T, x) [J/kg], [J/(kg K)].
            if usize::from(t > T_MID) != range {
                range = 1 - range;
                p = self.mix[range].at(x);
            }
            let (us, cv) = (p.h(t) - r * t, p.cp(t) - r);
            let f = us - u;
            if !f.is_finite() {
                return (f64::NAN, None);
            }
            if f <= 0.0 {
                lo = t;
                lo_known = true;
            } else {
                hi = t;
                hi_known = true;
            }
            // Standing on a clamp bound with the root beyond it: the bound is the answer.
            if (t <= T_MIN_INVERSION && f > 0.0) || (t >= T_MAX_INVERSION && f < 0.0) {
                return (t, None);
            }
            let newton = t - f / cv;
            // Converged (tested before the bracket logic: a converged step lands on the end of
            // the bracket that t itself just became): either the step itself is below TOL, or
            // the error left after it, (|cv'|/(2 cv)) step² for Newton's quadratic convergence,
            // is below TOL/10. |cv'|/cv is floored at 4e-4 /K, its maximum for 150–6000 K and
            // 0 ≤ x ≤ 1.2 x_st, so only steps < 2.2e-4 K qualify, where the quadratic model
            // holds. Not within 1 K of T_MID, where the two fits (and cv) jump.
            let step = newton - t;
            let dcp = p.dcp_dt(t);
            let k = (dcp / cv).abs().max(4e-4);
            let quadratic = (t - T_MID).abs() > 1.0 && 0.5 * k * step * step < 0.1 * TOL;
            if cv > 0.0 && (step.abs() < TOL || quadratic) {
                let props = (usize::from(newton > T_MID) == range).then(|| {
                    let cp = cv + r;
                    (us + r * t + cp * step, cp + dcp * step)
                });
                return (newton, props);
            }
            let t_new = if cv > 0.0 && newton > lo && newton < hi {
                newton
            } else if cv > 0.0 && newton <= lo && !lo_known {
                T_MIN_INVERSION
            } else if cv > 0.0 && newton >= hi && !hi_known {
                T_MAX_INVERSION
            } else {
                0.5 * (lo + hi)
            };
            if (t_new - t).abs() < TOL {
                return (t_new, None);
            }
            t = t_new;
        }
        (t, None)
    }
}

impl Default for GasModel {
    /// [`GasModel::diesel`].
    fn default() -> Self {
        Self::diesel()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;

    const ALL: [Nasa7; 5] = [O2, N2, CO2, H2O, CO];

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn polynomials_continuous_at_t_mid() {
        // TM-4513 fits are constrained to join at t_mid; what is left is the rounding of the
        // published 9-digit coefficients (≤ 5e-9 relative).
        let mut worst: f64 = 0.0;
        for sp in ALL {
            let t = sp.t_mid;
            worst = worst.max(rel(cp_r(&sp.high, t), cp_r(&sp.low, t)));
            worst = worst.max(rel(h_r(&sp.high, t), h_r(&sp.low, t)));
            worst = worst.max(rel(s_r(&sp.high, t), s_r(&sp.low, t)));
        }
        println!("max relative jump at T_mid: {worst:.2e}");
        assert!(worst < 1e-8, "jump {worst}");
    }

    #[test]
    fn species_derivatives_consistent() {
        // dh/dT = cp and ds/dT = cp/T, checked with dual numbers in both ranges.
        for sp in ALL {
            for t in [300.0, 800.0, 1500.0, 3000.0] {
                let td = Dual64::new(t, 1.0);
                let cp = sp.cp_molar(t);
                assert!(rel(sp.h_molar(td).eps, cp) < 1e-12);
                assert!(rel(sp.s_molar(td).eps, cp / t) < 1e-12);
                assert!(rel(sp.u_mass(td).eps, sp.cp_mass(t) - sp.r_specific()) < 1e-12);
            }
        }
    }

    #[test]
    fn mixture_polynomials_equal_species_sums() {
        // The mixture polynomials only re-order the sums Σ Y_i h_s,i and Σ Y_i cp_i.
        let gas = GasModel::diesel();
        let mut worst: f64 = 0.0;
        for x in [0.0, 0.02, gas.x_stoich(), 1.2 * gas.x_stoich()] {
            let y = gas.mass_fractions(x);
            for t in [200.0, 298.15, 300.0, 999.9, 1000.0, 1000.1, 1800.0, 3000.0, 6000.0] {
                let hs = gas.h_sensible_species(t);
                let cps = gas.cp_species(t);
                let h: f64 = (0..N_SPECIES).map(|i| y[i] * hs[i]).sum();
                let cp: f64 = (0..N_SPECIES).map(|i| y[i] * cps[i]).sum();
                // h_s is a difference of terms of size ~cp T (and, for CO2 and H2O, of the
                // formation enthalpies): compare against that size, not against h_s itself.
                let h_scale: f64 = cp * t + (0..N_SPECIES).map(|i| (y[i] * gas.h_ref[i]).abs()).sum::<f64>();
                let (dh, dc) = ((gas.h_sensible(t, x) - h).abs() / h_scale, rel(gas.cp(t, x), cp));
                worst = worst.max(dh).max(dc);
            }
        }
        println!("mixture polynomial vs species sums: max rel diff {worst:.2e}");
        assert!(worst < 1e-14, "{worst}");
    }

    #[test]
    fn mass_fractions_sum_to_one() {
        for gas in [GasModel::diesel(), GasModel::new(0.21, 12.0, 26.0)] {
            for k in 0..=20 {
                let x = gas.x_stoich() * k as f64 / 20.0;
                let s: f64 = gas.mass_fractions(x).iter().sum();
                assert!((s - 1.0).abs() < 1e-15, "sum {s} at x {x}");
            }
            let y = gas.mass_fractions(gas.x_stoich());
            assert!(y[0].abs() < 1e-15, "O2 left at x_st: {}", y[0]);
            assert!(gas.o2_mole_fraction(gas.x_stoich()).abs() < 1e-15);
            assert!((gas.o2_mole_fraction(0.0) - gas.air_o2_mole_fraction()).abs() < 1e-15);
        }
    }

    #[test]
    fn composition_matches_physics_md_for_21_79_air() {
        // physics.md §1.3 coefficients (6 significant digits) for X_O2 = 0.21.
        let gas = GasModel::new(0.21, 12.0, 26.0);
        let ya = gas.air_mass_fractions();
        let e: Vec<f64> = (0..N_SPECIES).map(|i| gas.mass_fraction_slopes()[i] + ya[i]).collect();
        assert!(rel(ya[0], 0.232909) < 3e-6);
        assert!(rel(ya[1], 0.767091) < 3e-6);
        assert!(rel(-e[0], 3.47518) < 3e-6);
        assert!(rel(e[2], 3.10032) < 3e-6);
        assert!(rel(e[3], 1.37487) < 3e-6);
        assert!(rel(gas.x_stoich(), 0.062811) < 1e-5);
        assert!(rel(gas.f_stoich(), 0.067021) < 1e-5);
        assert!(rel(gas.molar_mass(0.0), 28.8506) < 1e-5);
        assert!(rel(gas.r_gas(0.0), 288.19) < 2e-5);
        assert!(rel(gas.molar_mass(gas.x_stoich()), 28.669) < 2e-5);
        assert!(rel(gas.fuel_molar_mass(), 170.34) < 1e-15);
        // R(x) in its linear form is the species sum Σ Y_i(x) R_i.
        for k in 0..=8 {
            let x = 1.2 * gas.x_stoich() * k as f64 / 8.0;
            let y = gas.mass_fractions(x);
            let sum: f64 = (0..N_SPECIES).map(|i| y[i] * gas.r_species[i]).sum();
            assert!(rel(gas.r_gas(x), sum) < 1e-14, "x {x}");
        }
    }

    #[test]
    fn stoichiometry_of_dodecane() {
        let gas = GasModel::diesel();
        println!("x_st = {:.6}, AFR_st = {:.4}, F_st = {:.6}", gas.x_stoich(), gas.afr_stoich(), gas.f_stoich());
        assert!(rel(gas.x_stoich(), 0.0628) < 0.005);
        assert!(rel(gas.afr_stoich(), 14.9) < 0.005);
        assert!(rel(gas.x_from_lambda(1.0), gas.x_stoich()) < 1e-15);
        let x2 = gas.x_from_lambda(2.0);
        assert!(rel(gas.lambda_from_x(x2), 2.0) < 1e-14);
    }

    #[test]
    fn cp_and_gamma_match_physics_md_table() {
        // physics.md §1.1 table: Cantera with GRI-Mech 3.0 thermo, 21/79 air, 5 digits.
        // We use NASA TM-4513 fits, which differ from GRI's by up to ~0.2 % in cp here (the
        // measured worst case is printed); 0.3 % is that spread with margin, well above the
        // table's 5e-5 rounding.
        let table = [
            (300.0, 1010.1, 1.3992, 1071.9, 1.3709),
            (500.0, 1037.8, 1.3845, 1126.8, 1.3466),
            (800.0, 1105.3, 1.3527, 1218.9, 1.3122),
            (1000.0, 1151.0, 1.3340, 1279.1, 1.2932),
            (1500.0, 1219.3, 1.3095, 1378.3, 1.2665),
            (2000.0, 1260.6, 1.2964, 1438.7, 1.2525),
            (2500.0, 1286.6, 1.2886, 1474.9, 1.2448),
        ];
        let gas = GasModel::new(0.21, 12.0, 26.0);
        let xs = gas.x_stoich();
        let (mut wcp, mut wg) = (0.0_f64, 0.0_f64);
        for (t, cp_a, g_a, cp_p, g_p) in table {
            wcp = wcp.max(rel(gas.cp(t, 0.0), cp_a)).max(rel(gas.cp(t, xs), cp_p));
            wg = wg.max(rel(gas.gamma(t, 0.0), g_a)).max(rel(gas.gamma(t, xs), g_p));
        }
        println!("vs physics.md table: max rel err cp {wcp:.2e}, gamma {wg:.2e}");
        assert!(wcp < 3e-3 && wg < 3e-3, "cp {wcp}, gamma {wg}");
    }

    #[test]
    fn u_round_trip() {
        let gas = GasModel::diesel();
        let mut worst: f64 = 0.0;
        for k in 0..=5 {
            let x = gas.x_stoich() * k as f64 / 5.0;
            let mut t = 250.0;
            while t <= 3000.0 {
                let u = gas.u_sensible(t, x);
                for guess in [t, 300.0, 1000.0, 2900.0, 150.0, 6000.0, f64::NAN, 1e9] {
                    let back: f64 = gas.temperature_from_u(u, x, guess);
                    if (t - 1000.0).abs() < 1e-3 {
                        // The two TM-4513 fits differ by ~1e-9 relative at T_mid = 1000 K, so
                        // u_s(T) jumps there and a second root within ~1e-6 K above T_mid can
                        // exist: accept either root, judged by the residual.
                        let res = (gas.u_sensible(back, x) - u).abs() / u.abs();
                        assert!((back - t).abs() < 1e-5 && res < 1e-14, "{back} {res}");
                    } else {
                        worst = worst.max((back - t).abs());
                    }
                }
                // Alternate grid points and off-grid points (T = …, 274.37, 300, 324.37, …).
                t += if (t - 250.0) % 50.0 == 0.0 { 24.37 } else { 25.63 };
            }
        }
        println!("u round trip: max |ΔT| = {worst:.2e} K");
        assert!(worst < 1e-9, "{worst}");
    }

    #[test]
    fn t_guess_is_within_half_a_kelvin_and_state_from_u_inverts() {
        let gas = GasModel::diesel();
        let mut worst: f64 = 0.0;
        // Outside the table interval that holds T_MID (where c_v' jumps): the one-step bound.
        let mid_interval =
            |t: f64| ((t - T_MIN_INVERSION) / GUESS_DT).floor() == ((T_MID - T_MIN_INVERSION) / GUESS_DT).floor();
        let mut worst_smooth: f64 = 0.0;
        for k in 0..=6 {
            let x = 1.2 * gas.x_stoich() * k as f64 / 6.0;
            let mut t = 150.0;
            while t <= 6000.0 {
                let u = gas.u_sensible(t, x);
                let err = (gas.t_guess(u, x) - t).abs();
                worst = worst.max(err);
                if !mid_interval(t) {
                    worst_smooth = worst_smooth.max(err);
                }
                if (t - 1000.0).abs() > 1.0 {
                    let (tb, h, cp) = gas.state_from_u(u, x);
                    assert!((tb - t).abs() < 1e-9, "T {tb} vs {t}");
                    assert!((h - gas.h_sensible(tb, x)).abs() < 1e-12 * gas.h_sensible(tb, x).abs().max(1.0));
                    assert!((cp - gas.cp(tb, x)).abs() < 1e-12 * cp);
                }
                t += 7.3;
            }
        }
        println!("t_guess: max |error| {worst:.3e} K, {worst_smooth:.3e} K outside the T_MID interval");
        assert!(worst < 0.5, "{worst}");
        // Below the 2.2e-4 K from which Newton stops after one step (solve_t_f64).
        assert!(worst_smooth < 2.2e-4, "{worst_smooth}");
    }

    #[test]
    fn dual_derivatives_of_inversion() {
        let gas = GasModel::diesel();
        let mut worst: f64 = 0.0;
        for k in 0..=4 {
            let x = gas.x_stoich() * k as f64 / 4.0;
            for t in [260.0, 700.0, 999.9, 1000.0, 1000.1, 1800.0, 2900.0] {
                let u = gas.u_sensible(t, x);
                let dt_du = gas.temperature_from_u(Dual64::new(u, 1.0), Dual64::from(x), 500.0);
                let dt_dx = gas.temperature_from_u(Dual64::from(u), Dual64::new(x, 1.0), 500.0);
                // The derivatives at the solution T (= t up to 1e-12 K, except at T_mid where
                // the root may sit ~1e-6 K above it, on the other fit: see u_round_trip).
                let cv = gas.cv(dt_du.re, x);
                let dudx = gas.du_dx(dt_du.re, x);
                worst = worst.max(rel(dt_du.eps, 1.0 / cv));
                worst = worst.max(rel(dt_dx.eps, -dudx / cv));
                // Independent check of the implicit derivative by central differences.
                if (t - 1000.0).abs() < 1.0 {
                    continue; // a difference across T_mid sees the ~1e-9 fit jump
                }
                let h = 1e-3 * cv;
                let fd = (gas.temperature_from_u(u + h, x, t) - gas.temperature_from_u(u - h, x, t)) / (2.0 * h);
                assert!(rel(fd, dt_du.eps) < 1e-6, "fd {fd} vs {}", dt_du.eps);
            }
        }
        println!("dual dT/du, dT/dx vs 1/cv, -(du/dx)/cv: max rel err {worst:.2e}");
        assert!(worst < 1e-9, "{worst}");
    }

    #[test]
    fn state_from_u_derivatives_equal_direct_evaluation() {
        // h_s and cp of state_from_u come from a first-order step off the f64 root; their
        // values and dual parts must be those of evaluating the polynomials at T itself.
        let gas = GasModel::diesel();
        let mut worst: f64 = 0.0;
        for k in 0..=4 {
            let x0 = gas.x_stoich() * k as f64 / 4.0;
            for t in [260.0, 700.0, 998.0, 1003.0, 1800.0, 2900.0] {
                let u0 = gas.u_sensible(t, x0);
                for (du, dx) in [(1.0, 0.0), (0.0, 1.0), (0.7, -0.3)] {
                    let (u, x) = (Dual64::new(u0, du), Dual64::new(x0, dx));
                    let (tb, h, cp) = gas.state_from_u(u, x);
                    let (h_direct, cp_direct) = (gas.h_sensible(tb, x), gas.cp(tb, x));
                    let scale_h = h_direct.re.abs().max(1e3);
                    worst = worst.max((h.re - h_direct.re).abs() / scale_h);
                    worst = worst.max((h.eps - h_direct.eps).abs() / h_direct.eps.abs().max(1e-3 * scale_h));
                    worst = worst.max(rel(cp.re, cp_direct.re));
                    worst = worst.max((cp.eps - cp_direct.eps).abs() / cp_direct.eps.abs().max(1e-3));
                }
            }
        }
        println!("state_from_u vs direct h_s, cp (values and dual parts): max rel err {worst:.2e}");
        assert!(worst < 1e-10, "{worst}");
    }

    #[test]
    fn du_dx_is_exact_slope() {
        // u_s is linear in x, so a finite difference over a large interval is exact.
        let gas = GasModel::diesel();
        for t in [300.0, 1200.0, 2500.0] {
            let xs = gas.x_stoich();
            let fd = (gas.u_sensible(t, xs) - gas.u_sensible(t, 0.0)) / xs;
            assert!(rel(gas.du_dx(t, 0.03), fd) < 1e-9);
            let fdh = (gas.h_sensible(t, xs) - gas.h_sensible(t, 0.0)) / xs;
            assert!(rel(gas.dh_dx(t), fdh) < 1e-9);
            // and the dual derivative agrees
            let d = gas.u_sensible(Dual64::from(t), Dual64::new(0.02, 1.0));
            assert!(rel(d.eps, gas.du_dx(t, 0.02)) < 1e-12);
        }
    }

    #[test]
    fn sensible_datum() {
        let gas = GasModel::diesel();
        for x in [0.0, 0.03, gas.x_stoich()] {
            assert!(gas.h_sensible(T_REF, x).abs() < 1e-9);
            let r = gas.r_gas(x);
            assert!((gas.u_sensible(T_REF, x) + r * T_REF).abs() < 1e-9);
        }
    }

    #[test]
    fn inversion_edge_cases_do_not_panic() {
        let gas = GasModel::diesel();
        assert!(gas.temperature_from_u(f64::NAN, 0.0, 300.0).is_nan());
        assert!(gas.temperature_from_u(1e5, f64::INFINITY, 300.0).is_nan());
        assert!(gas.temperature_from_u(f64::NEG_INFINITY, 0.0, 300.0).is_nan());
        let d = gas.temperature_from_u(Dual64::new(f64::NAN, 1.0), Dual64::from(0.0), 300.0);
        assert!(d.re.is_nan());
        // Below u_s(150 K) and above u_s(6000 K): tangent continuation from the bound.
        let u_lo = gas.u_sensible(T_MIN_INVERSION, 0.0);
        let t = gas.temperature_from_u(u_lo - 1000.0, 0.0, 300.0);
        let expect = T_MIN_INVERSION - 1000.0 / gas.cv(T_MIN_INVERSION, 0.0);
        assert!((t - expect).abs() < 1e-9, "{t} vs {expect}");
        let u_hi = gas.u_sensible(T_MAX_INVERSION, 0.05);
        let t = gas.temperature_from_u(u_hi + 1000.0, 0.05, 300.0);
        let expect = T_MAX_INVERSION + 1000.0 / gas.cv(T_MAX_INVERSION, 0.05);
        assert!((t - expect).abs() < 1e-9, "{t} vs {expect}");
        // Absurd but finite inputs: finite answer, no panic.
        for (u, x) in [(1e30, 0.0), (-1e30, 0.0), (1e6, 5.0), (1e6, -3.0), (0.0, 1e3)] {
            let t: f64 = gas.temperature_from_u(u, x, 1e300);
            println!("u = {u:e}, x = {x}: T = {t}");
            assert!(t.is_finite(), "{t} for u {u}, x {x}");
        }
        // Slightly rich (x > x_st) still inverts: the linear continuation is smooth.
        let x = 1.1 * gas.x_stoich();
        let u = gas.u_sensible(2000.0, x);
        assert!((gas.temperature_from_u(u, x, 800.0) - 2000.0).abs() < 1e-9);
    }
}
