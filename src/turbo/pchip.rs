//! Monotone piecewise cubic Hermite interpolation (PCHIP; Fritsch & Carlson 1980, Fritsch &
//! Butland 1984), generic over [`Scalar`] so that dual numbers carry exact derivatives.

use crate::scalar::{Scalar, c};

/// Fritsch–Butland node slope from the two adjacent secants (weighted harmonic mean,
/// zero at a local extremum). Shape preserving; |d| ≤ 3 min(|Δ₀|, |Δ₁|).
pub(super) fn fb_slope<S: Scalar>(h0: f64, h1: f64, del0: S, del1: S) -> S {
    if del0.re() * del1.re() <= 0.0 {
        c(0.0)
    } else {
        let w1 = 2.0 * h1 + h0;
        let w2 = h1 + 2.0 * h0;
        c::<S>(w1 + w2) / (c::<S>(w1) / del0 + c::<S>(w2) / del1)
    }
}

/// Cubic Hermite basis \[h00, h10, h01, h11\] at local coordinate `t` ∈ \[0, 1\].
#[inline]
pub(super) fn hermite_basis<S: Scalar>(t: S) -> [S; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [t3 * 2.0 - t2 * 3.0 + 1.0, t3 - t2 * 2.0 + t, t2 * 3.0 - t3 * 2.0, t3 - t2]
}

/// Cubic Hermite through (y0, d0), (y1, d1) with basis `w` ([`hermite_basis`]) on an
/// interval of width `h`.
#[inline]
pub(super) fn hermite_with<S: Scalar + std::ops::Mul<Y, Output = S>, Y: Scalar>(
    w: &[S; 4],
    h: f64,
    y0: Y,
    y1: Y,
    d0: Y,
    d1: Y,
) -> S {
    w[0] * y0 + w[1] * d0 * h + w[2] * y1 + w[3] * d1 * h
}

/// Cubic Hermite on one interval of width `h`, local coordinate `t` ∈ \[0, 1\].
pub(super) fn hermite<S: Scalar>(t: S, h: f64, y0: S, y1: S, d0: S, d1: S) -> S {
    hermite_with(&hermite_basis(t), h, y0, y1, d0, d1)
}

/// Index i of the interval \[x_i, x_{i+1}\] for x (clamped to \[0, n−2\]).
pub(super) fn locate(xs: &[f64], x: f64) -> usize {
    let n = xs.len();
    if n < 2 {
        return 0;
    }
    // partition_point: first index with xs[k] > x
    let k = xs.partition_point(|v| *v <= x);
    k.saturating_sub(1).min(n - 2)
}

/// PCHIP through values that are themselves scalars (computed on demand by `yv`), used
/// across speed lines. Only the four nodes i−1 … i+2 are evaluated. End slopes are the end
/// secants.
pub(super) fn pchip_local<S: Scalar>(xs: &[f64], i: usize, yv: impl Fn(usize) -> S, xq: S) -> S {
    let n = xs.len();
    if n < 2 {
        return yv(0);
    }
    let h = xs[i + 1] - xs[i];
    let y0 = yv(i);
    let y1 = yv(i + 1);
    let del = (y1 - y0) / h;
    let d0 = if i == 0 {
        del
    } else {
        let hm = xs[i] - xs[i - 1];
        fb_slope(hm, h, (y0 - yv(i - 1)) / hm, del)
    };
    let d1 = if i + 2 >= n {
        del
    } else {
        let hp = xs[i + 2] - xs[i + 1];
        fb_slope(h, hp, del, (yv(i + 2) - y1) / hp)
    };
    hermite((xq - xs[i]) / h, h, y0, y1, d0, d1)
}

/// Interval `i` (width `h`) and Hermite basis `w` of a query point of a [`Pchip`].
pub(super) struct Basis<S> {
    i: usize,
    h: f64,
    w: [S; 4],
}

/// A PCHIP through fixed f64 data, with precomputed node slopes.
#[derive(Debug, Clone)]
pub(super) struct Pchip {
    x: Vec<f64>,
    y: Vec<f64>,
    d: Vec<f64>,
}

impl Pchip {
    /// `x` strictly increasing, at least two points (checked by the map validators).
    pub(super) fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        let n = x.len();
        let mut d = vec![0.0; n];
        if n >= 2 {
            let del: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / (x[k + 1] - x[k])).collect();
            d[0] = del[0];
            d[n - 1] = del[n - 2];
            for k in 1..n - 1 {
                d[k] = fb_slope(x[k] - x[k - 1], x[k + 1] - x[k], del[k - 1], del[k]);
            }
        }
        Self { x, y, d }
    }

    pub(super) fn last_x(&self) -> f64 {
        self.x.last().copied().unwrap_or(0.0)
    }

    /// Value; outside the data the end cubic is continued (used for β, which only leaves
    /// \[0, 1\] by rounding).
    pub(super) fn eval<S: Scalar>(&self, xq: S) -> S {
        match self.basis(xq) {
            Some(b) => self.eval_with(&b),
            None => c(self.y.first().copied().unwrap_or(0.0)),
        }
    }

    /// The interval of `xq` and its Hermite basis, for evaluating several PCHIPs on the same
    /// nodes with one look-up ([`Pchip::eval_with`]); `None` with fewer than two nodes.
    #[inline]
    pub(super) fn basis<S: Scalar>(&self, xq: S) -> Option<Basis<S>> {
        if self.x.len() < 2 {
            return None;
        }
        let i = locate(&self.x, xq.re());
        let h = self.x[i + 1] - self.x[i];
        Some(Basis { i, h, w: hermite_basis((xq - self.x[i]) / h) })
    }

    /// Value from a basis found on this PCHIP's nodes (or on identical ones).
    #[inline]
    pub(super) fn eval_with<S: Scalar>(&self, b: &Basis<S>) -> S {
        let i = b.i;
        hermite_with(&b.w, b.h, self.y[i], self.y[i + 1], self.d[i], self.d[i + 1])
    }

    /// First (`last` false) or last node value: what [`Pchip::eval`] gives exactly at the
    /// first or last node (the Hermite basis there is \[1, 0, 0, 0\] or \[0, 0, 1, 0\]).
    pub(super) fn end_value(&self, last: bool) -> f64 {
        let v = if last { self.y.last() } else { self.y.first() };
        v.copied().unwrap_or(0.0)
    }

    /// Value, held constant outside the data.
    pub(super) fn eval_clamped<S: Scalar>(&self, xq: S) -> S {
        let n = self.x.len();
        if n == 0 {
            c(0.0)
        } else if xq.re() <= self.x[0] {
            c(self.y[0])
        } else if xq.re() >= self.x[n - 1] {
            c(self.y[n - 1])
        } else {
            self.eval(xq)
        }
    }
}
