//! Pure physics submodels of the engine (no state, no I/O).
//!
//! Every function is generic over [`Scalar`] so that the engine's
//! right-hand side can be differentiated by forward-mode AD. Branches only test real
//! parts, and every non-smooth operation (clamp, |x|, sign, powers near zero) goes
//! through the helpers below, which are either C¹ or at least continuous and never
//! produce NaN for finite inputs. SI units throughout (Pa, K, m, kg, s, rad/s, J, W).
//!
//! The physics reference is `shared/physics.md`; section numbers (§) in the doc comments
//! refer to it. Constants tagged \[F\] there are unconfirmed and kept as parameters.

pub mod brake;
pub mod combustion;
pub mod friction;
pub mod governor;
pub mod heat_transfer;
pub mod kinematics;
pub mod oil;
pub mod orifice;
pub mod smoke;
pub mod valves;

use crate::scalar::Scalar;

/// Below this positive value [`pow_pos`] switches to a linear fade to zero, so that
/// `x^(n−3)` inside num-dual's `powf` can neither overflow nor multiply `inf · 0`.
pub(crate) const POW_TINY: f64 = 1e-30;

/// C¹ soft lower bound ("Huber floor"), exact outside a band of half-width `w`:
///
/// ```text
/// f(x) = lo                        x ≤ lo − w
///      = lo + (x − lo + w)²/(4w)   lo − w < x < lo + w
///      = x                         x ≥ lo + w
/// ```
///
/// Value and slope are continuous at both band edges (slope 0 → 1); `f ≥ lo` and
/// `f ≥ x`, with `f − max(x, lo) ≤ w/4`. Unlike `smooth_max` it leaves values away from
/// the bound untouched, so calibrated check values stay exact. `w ≤ 0` gives the hard
/// (continuous) `max`. Same unit as `x`.
#[inline]
pub fn soft_floor<S: Scalar>(x: S, lo: f64, w: f64) -> S {
    let xr = x.re();
    // `x * 0.0 + lo` rather than a constant: the same value and a zero derivative, but a NaN
    // tangent still passes, so the sparsity probe sees the dependence on x on this side too.
    if w <= 0.0 {
        return if xr >= lo { x } else { x * 0.0 + lo };
    }
    if xr >= lo + w {
        x
    } else if xr <= lo - w {
        x * 0.0 + lo
    } else {
        let d = x - lo + w;
        d * d * (0.25 / w) + lo
    }
}

/// C¹ soft upper bound: mirror image of [`soft_floor`], `f(x) = −soft_floor(−x, −hi, w)`.
/// Exact (= x) for x ≤ hi − w, = hi for x ≥ hi + w. Same unit as `x`.
#[inline]
pub fn soft_ceil<S: Scalar>(x: S, hi: f64, w: f64) -> S {
    -soft_floor(-x, -hi, w)
}

/// C¹ soft clamp of `x` to `[lo, hi]`: `soft_ceil(soft_floor(x, lo, w), hi, w)`, with the
/// band half-width `w` reduced to `(hi − lo)/4` if needed so the two bands never overlap.
/// Exact inside `[lo + w, hi − w]`, constant outside `[lo − w, hi + w]`. If `hi < lo`
/// the bounds are swapped (never panics). Same unit as `x`.
#[inline]
pub fn soft_clamp<S: Scalar>(x: S, lo: f64, hi: f64, w: f64) -> S {
    let (lo, hi) = if hi < lo { (hi, lo) } else { (lo, hi) };
    let w = w.min(0.25 * (hi - lo));
    soft_ceil(soft_floor(x, lo, w), hi, w)
}

/// Half-width \[rad/s\] of the smoothed sign of a constant torque that opposes rotation
/// (the brake's C1, the mean-fmep friction), for the implicit solver: at 1180 rpm the sign
/// is 1 − 8e-6.
pub const OPPOSING_TORQUE_SIGN_WIDTH_RAD_S: f64 = 0.5;

/// Smooth sign `x / sqrt(x² + ε²)` [-]: odd, C∞, |value| < 1, equal to ±1 within
/// `ε²/(2x²)` for |x| ≫ ε. Used to make friction and load torques oppose rotation
/// while staying differentiable through ω = 0 (a true `signum` would make the
/// Jacobian singular and chatter at standstill). `eps > 0` in the unit of `x`.
#[inline]
pub fn smooth_sign<S: Scalar>(x: S, eps: f64) -> S {
    x / (x * x + eps * eps).sqrt()
}

/// `x^n` for a real exponent `n > 0`, made safe at and below zero \[unit of x to the n\]:
/// 0 for x ≤ 0; a linear fade `x · τ^(n−1)` for 0 < x < τ = 1e-30 (continuous with
/// `x^n` at τ); `x^n` otherwise. num-dual's `powf` evaluates `x^(n−3)`, which is
/// `inf` at x = 0 and gives NaN derivatives; this guard avoids that.
#[inline]
pub fn pow_pos<S: Scalar>(x: S, n: f64) -> S {
    let xr = x.re();
    if xr <= 0.0 {
        S::zero()
    } else if xr < POW_TINY {
        x * POW_TINY.powf(n - 1.0)
    } else {
        x.powf(n)
    }
}

/// `x^n` with a scalar (possibly dual) exponent `n`, guarded like [`pow_pos`]:
/// 0 for x ≤ 0, linear fade below 1e-30, `exp(n ln x)` otherwise. Intended for n > 0.
#[inline]
pub fn pow_pos_s<S: Scalar>(x: S, n: S) -> S {
    let xr = x.re();
    if xr <= 0.0 {
        S::zero()
    } else if xr < POW_TINY {
        x * ((n - 1.0) * POW_TINY.ln()).exp()
    } else {
        (x.ln() * n).exp()
    }
}

/// Linear interpolation in a table `xs` (increasing, at least one point) → `ys`, held at
/// the ends; same unit as `ys`.
pub fn interp1(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[xs.len() - 1] {
        return ys[ys.len() - 1];
    }
    let i = xs.partition_point(|&v| v <= x);
    let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    ys[i - 1] + t * (ys[i] - ys[i - 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual64;

    #[test]
    fn soft_floor_exact_outside_band_and_c1() {
        assert_eq!(soft_floor(5.0_f64, 1.0, 0.5), 5.0);
        assert_eq!(soft_floor(-5.0_f64, 1.0, 0.5), 1.0);
        // continuity of value and slope at the band edges
        let h = 1e-7;
        for &x0 in &[0.5_f64, 1.5] {
            let a = soft_floor(x0 - h, 1.0, 0.5);
            let b = soft_floor(x0 + h, 1.0, 0.5);
            assert!((a - b).abs() < 1e-6);
            let da = soft_floor(Dual64::new(x0 - h, 1.0), 1.0, 0.5).eps;
            let db = soft_floor(Dual64::new(x0 + h, 1.0), 1.0, 0.5).eps;
            assert!((da - db).abs() < 1e-6);
        }
        assert!(soft_floor(1.0_f64, 1.0, 0.5) >= 1.0);
    }

    #[test]
    fn soft_clamp_limits() {
        assert_eq!(soft_clamp(0.5_f64, 0.0, 1.0, 0.05), 0.5);
        assert_eq!(soft_clamp(3.0_f64, 0.0, 1.0, 0.05), 1.0);
        assert_eq!(soft_clamp(-3.0_f64, 0.0, 1.0, 0.05), 0.0);
        assert_eq!(soft_clamp(-3.0_f64, 1.0, 0.0, 0.05), 0.0);
    }

    #[test]
    fn pow_pos_is_nan_free_at_zero() {
        for &x in &[0.0, 1e-40, 1e-30, 1e-20, -1.0] {
            let y = pow_pos(Dual64::new(x, 1.0), 0.5);
            assert!(y.re.is_finite() && y.eps.is_finite());
            let z = pow_pos_s(Dual64::new(x, 1.0), Dual64::new(0.7, 1.0));
            assert!(z.re.is_finite() && z.eps.is_finite());
        }
        assert!((pow_pos(4.0_f64, 0.5) - 2.0).abs() < 1e-15);
        assert!((pow_pos_s(4.0_f64, 0.5) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn smooth_sign_limits() {
        assert!((smooth_sign(100.0_f64, 0.1) - 1.0).abs() < 1e-5);
        assert!((smooth_sign(-100.0_f64, 0.1) + 1.0).abs() < 1e-5);
        assert_eq!(smooth_sign(0.0_f64, 0.1), 0.0);
    }
}
