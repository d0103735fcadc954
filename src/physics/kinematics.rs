//! Slider-crank kinematics (Heywood 1988, ch. 2; physics.md §4).

use crate::scalar::Scalar;

/// Geometry of one cylinder's slider-crank \[SI\].
#[derive(Clone, Debug)]
pub struct CrankGeometry {
    /// Bore B \[m\].
    pub bore: f64,
    /// Stroke S \[m\].
    pub stroke: f64,
    /// Connecting-rod length l \[m\].
    pub conrod: f64,
    /// Total clearance volume V_c (main chamber + prechamber) \[m³\].
    pub v_clearance: f64,
}

/// Piston position and its crank-angle derivatives at one crank angle
/// ([`CrankGeometry::slider`]).
#[derive(Clone, Copy, Debug)]
pub struct Slider<S> {
    /// sin θ \[-\].
    pub sin: S,
    /// Displacement from TDC x \[m\].
    pub x: S,
    /// dx/dθ \[m/rad\].
    pub dx: S,
    /// d²x/dθ² \[m/rad²\].
    pub d2x: S,
}

impl CrankGeometry {
    /// From bore, stroke, rod \[m\] and compression ratio CR \[-\]: V_c = V_d/(CR − 1) \[m³\]
    /// (definition of CR, CR = (V_d + V_c)/V_c).
    pub fn new(bore: f64, stroke: f64, conrod: f64, compression_ratio: f64) -> Self {
        let vd = std::f64::consts::PI / 4.0 * bore * bore * stroke;
        Self { bore, stroke, conrod, v_clearance: vd / (compression_ratio - 1.0) }
    }
    /// Piston area A_p = πB²/4 \[m²\] (definition).
    pub fn piston_area(&self) -> f64 {
        std::f64::consts::PI / 4.0 * self.bore * self.bore
    }
    /// Swept volume V_d = A_p S \[m³\] (definition).
    pub fn swept_volume(&self) -> f64 {
        self.piston_area() * self.stroke
    }
    /// Piston displacement from TDC, x(θ) = r(1 − cosθ) + l(1 − sqrt(1 − λ² sin²θ)) \[m\];
    /// θ from firing TDC \[rad\], r = S/2, λ = r/l (physics.md §4).
    pub fn displacement<S: Scalar>(&self, theta: S) -> S {
        let r = 0.5 * self.stroke;
        let lam = r / self.conrod;
        let s = theta.sin();
        (-theta.cos() + 1.0) * r + (-(-(s * s) * (lam * lam) + 1.0).sqrt() + 1.0) * self.conrod
    }
    /// dx/dθ = r sinθ \[1 + λ cosθ / sqrt(1 − λ² sin²θ)\] \[m/rad\], θ \[rad\] (physics.md §4).
    pub fn dx_dtheta<S: Scalar>(&self, theta: S) -> S {
        let r = 0.5 * self.stroke;
        let lam = r / self.conrod;
        let (s, c) = theta.sin_cos();
        s * r * (c * lam / (-(s * s) * (lam * lam) + 1.0).sqrt() + 1.0)
    }
    /// d²x/dθ² = r [cosθ + (λ cos2θ + λ³ sin⁴θ)/(1 − λ² sin²θ)^(3/2)] \[m/rad²\] (exact),
    /// θ \[rad\] (physics.md §4).
    pub fn d2x_dtheta2<S: Scalar>(&self, theta: S) -> S {
        let r = 0.5 * self.stroke;
        let lam = r / self.conrod;
        let (s, c) = theta.sin_cos();
        let q = -(s * s) * (lam * lam) + 1.0;
        let c2 = (theta * 2.0).cos();
        (c + (c2 * lam + s.powi(4) * lam.powi(3)) / (q * q.sqrt())) * r
    }
    /// x(θ), dx/dθ and d²x/dθ² together ([`Self::displacement`], [`Self::dx_dtheta`],
    /// [`Self::d2x_dtheta2`]; same equations and units) from one `sin_cos` and one square
    /// root, with cos 2θ = 1 − 2 sin²θ. Why: the right-hand side needs all three for every
    /// cylinder at every evaluation, and computed apart they took five sines, five cosines
    /// and four roots.
    pub fn slider<S: Scalar>(&self, theta: S) -> Slider<S> {
        let r = 0.5 * self.stroke;
        let lam = r / self.conrod;
        let (s, c) = theta.sin_cos();
        let s2 = s * s;
        let q = -s2 * (lam * lam) + 1.0;
        let sq = q.sqrt();
        let c2 = -s2 * 2.0 + 1.0;
        Slider {
            sin: s,
            x: (-c + 1.0) * r + (-sq + 1.0) * self.conrod,
            dx: s * r * (c * lam / sq + 1.0),
            d2x: (c + (c2 * lam + s2 * s2 * lam.powi(3)) / (q * sq)) * r,
        }
    }
    /// Cylinder volume V(θ) = V_c + A_p x(θ) \[m³\], θ \[rad\] (physics.md §4).
    pub fn volume<S: Scalar>(&self, theta: S) -> S {
        self.volume_at_displacement(self.displacement(theta))
    }
    /// Cylinder volume V = V_c + A_p x \[m³\] at piston displacement x \[m\] (e.g. a
    /// [`Slider`]'s).
    pub fn volume_at_displacement<S: Scalar>(&self, x: S) -> S {
        x * self.piston_area() + self.v_clearance
    }
    /// dV/dθ = A_p dx/dθ \[m³/rad\], θ \[rad\] (physics.md §4).
    pub fn dv_dtheta<S: Scalar>(&self, theta: S) -> S {
        self.dx_dtheta(theta) * self.piston_area()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn mwm() -> CrankGeometry {
        CrankGeometry::new(0.140, 0.180, 0.350, 17.7)
    }

    #[test]
    fn mwm_check_values_physics_md() {
        let g = mwm();
        assert!((g.swept_volume() - 2.770885e-3).abs() < 1e-8);
        assert!((g.volume(0.0_f64) - 1.6592e-4).abs() < 1e-8);
        assert!((g.volume(PI / 2.0_f64) - 1.7325e-3).abs() < 1e-7);
        assert!((g.volume(PI) - 2.9368e-3).abs() < 1e-7);
        assert!((g.dv_dtheta(PI / 2.0_f64) - 1.3854e-3).abs() < 1e-7);
    }

    #[test]
    fn slider_equals_the_separate_functions() {
        // One sin_cos and cos 2θ = 1 − 2 sin²θ instead of separate calls: the same values to
        // round-off over a whole cycle, for f64 and through dual numbers.
        let g = mwm();
        for k in 0..=144 {
            let th = -2.0 * PI + k as f64 * PI / 36.0 + 0.013;
            let s = g.slider(th);
            assert!((s.x - g.displacement(th)).abs() < 1e-15, "x at {th}");
            assert!((s.dx - g.dx_dtheta(th)).abs() < 1e-15, "dx at {th}");
            assert!((s.d2x - g.d2x_dtheta2(th)).abs() < 1e-14, "d2x at {th}");
            let d = g.slider(crate::scalar::Dual64::new(th, 1.0));
            assert!((d.x.eps - s.dx).abs() < 1e-14 && (d.dx.eps - s.d2x).abs() < 1e-13, "duals at {th}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let g = mwm();
        for k in 0..72 {
            let th = k as f64 * 0.1 - 3.0;
            let h = 1e-5;
            let fd = (g.displacement(th + h) - g.displacement(th - h)) / (2.0 * h);
            assert!((fd - g.dx_dtheta(th)).abs() < 1e-9, "dx at {th}");
            let fd2 = (g.dx_dtheta(th + h) - g.dx_dtheta(th - h)) / (2.0 * h);
            assert!((fd2 - g.d2x_dtheta2(th)).abs() < 1e-8, "d2x at {th}");
        }
    }
}
