//! The scalar type every physics function is written over.
//!
//! Physics functions are generic over [`Scalar`] so that the same code evaluates the
//! right-hand side with `f64` and, with [`num_dual::Dual64`], gives the exact
//! Jacobian-vector product `J·v` that the implicit solvers need (forward-mode AD).
//! Branches must only test the real part (`x.re()`), so that a branch taken at a state
//! is the same for its dual perturbation.

pub use num_dual::{Dual64, DualNum, DualNumCopy, DualStruct};

/// A real number or a forward-mode dual number with `f64` parts.
pub trait Scalar: DualNumCopy<Primitive = f64> + DualStruct<Real = f64> + 'static {}
impl<T: DualNumCopy<Primitive = f64> + DualStruct<Real = f64> + 'static> Scalar for T {}

/// Whether `S` is plain `f64` (no dual parts). A compile-time constant after
/// monomorphisation: lets a function skip work that only the dual parts need, where the f64
/// result is already at hand.
#[inline]
pub fn is_real<S: Scalar>() -> bool {
    std::any::TypeId::of::<S>() == std::any::TypeId::of::<f64>()
}

/// Lift a constant into the scalar type.
#[inline]
pub fn c<S: Scalar>(x: f64) -> S {
    S::from(x)
}

/// Smooth absolute value `sqrt(x² + ε²)` \[same unit as x\]; C∞, ≥ |x|, error ≤ ε.
#[inline]
pub fn smooth_abs<S: Scalar>(x: S, eps: f64) -> S {
    (x * x + eps * eps).sqrt()
}

/// Smooth maximum `(a + b + sqrt((a−b)² + ε²))/2`; tends to max(a, b) as ε → 0.
#[inline]
pub fn smooth_max<S: Scalar>(a: S, b: S, eps: f64) -> S {
    (a + b + smooth_abs(a - b, eps)) * 0.5
}

/// Smooth minimum `(a + b − sqrt((a−b)² + ε²))/2`.
#[inline]
pub fn smooth_min<S: Scalar>(a: S, b: S, eps: f64) -> S {
    (a + b - smooth_abs(a - b, eps)) * 0.5
}

/// Hermite smooth step: 0 for x ≤ 0, 3x²−2x³ on (0, 1), 1 for x ≥ 1 (C¹).
#[inline]
pub fn smoothstep<S: Scalar>(x: S) -> S {
    // `x * 0.0 + c` rather than the constant c: the same value and derivative (0), but a NaN
    // tangent still passes, so the sparsity probe (solver::sparsity) sees the dependence on x
    // while the step is saturated (+ 0.0 turns the −0.0 of a negative x into +0.0).
    if x.re() <= 0.0 {
        x * 0.0 + 0.0
    } else if x.re() >= 1.0 {
        x * 0.0 + 1.0
    } else {
        x * x * (-x * 2.0 + 3.0)
    }
}

/// Modelica `regRoot`: `x / (x² + δ²)^(1/4)`; behaves as sign(x)·sqrt(|x|) for |x| ≫ δ
/// and as x/sqrt(δ) for |x| ≪ δ (C∞, odd, monotone). Modelica.Fluid.Utilities.regRoot.
#[inline]
pub fn reg_root<S: Scalar>(x: S, delta: f64) -> S {
    x / (x * x + delta * delta).sqrt().sqrt()
}

/// The real parts of a slice of scalars.
pub fn re_vec<S: Scalar>(x: &[S]) -> Vec<f64> {
    x.iter().map(|v| v.re()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_functions_limits() {
        assert!((smooth_max(3.0_f64, 1.0, 1e-9) - 3.0).abs() < 1e-9);
        assert!((smooth_min(3.0_f64, 1.0, 1e-9) - 1.0).abs() < 1e-9);
        assert!((smooth_abs(-2.0_f64, 1e-9) - 2.0).abs() < 1e-9);
        assert_eq!(smoothstep(-1.0_f64), 0.0);
        assert_eq!(smoothstep(2.0_f64), 1.0);
        assert!((smoothstep(0.5_f64) - 0.5).abs() < 1e-15);
        let r: f64 = reg_root(100.0, 1e-3);
        assert!((r - 10.0).abs() < 1e-6);
        assert!((reg_root(-100.0_f64, 1e-3) + 10.0).abs() < 1e-6);
    }

    #[test]
    fn dual_derivative_of_reg_root_is_finite_at_zero() {
        let x = Dual64::new(0.0, 1.0);
        let y = reg_root(x, 1e-2);
        assert!((y.eps - 1.0 / 0.1).abs() < 1e-9);
    }
}
