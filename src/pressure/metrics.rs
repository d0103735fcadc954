//! The engine researcher's numbers of a motored pressure trace and of a model's error.

use crate::physics::kinematics::CrankGeometry;
use serde::Serialize;

/// Compression window of the polytropic fit \[° ATDC\].
pub const COMPRESSION_WINDOW_DEG: (f64, f64) = (-100.0, -30.0);
/// Expansion window of the polytropic fit \[° ATDC\].
pub const EXPANSION_WINDOW_DEG: (f64, f64) = (30.0, 100.0);
/// Width of the residual bins \[°\].
pub const BIN_DEG: f64 = 20.0;
/// Points within this fraction of the peak enter the parabola of the peak angle.
pub const PEAK_FIT_FRACTION: f64 = 0.02;

/// Metrics of one trace.
#[derive(Clone, Debug, Serialize)]
pub struct TraceMetrics {
    /// Highest sample \[bar\].
    pub peak_bar: f64,
    /// Its angle on the grid \[° ATDC\].
    pub peak_deg: f64,
    /// Vertex of a least-squares parabola through the samples within 2 % of the peak \[° ATDC\]
    /// (less sensitive to noise than the grid maximum).
    pub peak_deg_fit: f64,
    /// Thermodynamic loss angle: how far before TDC the motored peak lies, −peak_deg_fit \[°\].
    pub loss_angle_deg: f64,
    /// Polytropic exponent of compression, −d ln p/d ln V over −100…−30° \[-\].
    pub n_compression: f64,
    /// Polytropic exponent of expansion over +30…+100° \[-\].
    pub n_expansion: f64,
}

/// Error of a model trace against a measured one over the window.
#[derive(Clone, Debug, Serialize)]
pub struct ErrorMetrics {
    /// Root-mean-square error over the grid points (one per 0.2 °CA here) \[bar\].
    pub rmse_bar: f64,
    /// Mean of model − measured \[bar\].
    pub bias_bar: f64,
    /// Largest |model − measured| \[bar\] …
    pub worst_bar: f64,
    /// … and its angle \[° ATDC\].
    pub worst_deg: f64,
    /// RMSE and bias per crank-angle bin, worst first in [`ErrorMetrics::worst_bins`].
    pub bins: Vec<Bin>,
}

/// One crank-angle bin of the residual.
#[derive(Clone, Debug, Serialize)]
pub struct Bin {
    /// Start \[° ATDC\].
    pub from_deg: f64,
    /// End \[° ATDC\].
    pub to_deg: f64,
    /// RMSE in the bin \[bar\].
    pub rmse_bar: f64,
    /// Mean error in the bin \[bar\].
    pub bias_bar: f64,
    /// Share of the window's sum of squares in this bin \[-\].
    pub share: f64,
}

impl ErrorMetrics {
    /// The `n` bins with the largest share of the squared error.
    pub fn worst_bins(&self, n: usize) -> Vec<&Bin> {
        let mut b: Vec<&Bin> = self.bins.iter().collect();
        b.sort_by(|a, c| c.share.total_cmp(&a.share));
        b.truncate(n);
        b
    }
}

/// Slope of the least-squares line y = a + b x.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Polytropic exponent n = −slope of ln p against ln V by least squares over `window`
/// \[° ATDC\] (points with p ≤ 0 skipped). NaN with fewer than 3 points.
pub fn polytropic_exponent(geom: &CrankGeometry, theta_deg: &[f64], p_bar: &[f64], window: (f64, f64)) -> f64 {
    let (mut lv, mut lp) = (Vec::new(), Vec::new());
    for (t, p) in theta_deg.iter().zip(p_bar) {
        if *t >= window.0 && *t <= window.1 && *p > 0.0 {
            lv.push(geom.volume(t.to_radians()).ln());
            lp.push(p.ln());
        }
    }
    if lv.len() < 3 { f64::NAN } else { -slope(&lv, &lp) }
}

/// Metrics of one trace on its grid; `geom` is the nominal geometry (the volume the
/// measured trace is referred to).
pub fn trace_metrics(geom: &CrankGeometry, theta_deg: &[f64], p_bar: &[f64]) -> TraceMetrics {
    let (i, peak) = p_bar.iter().enumerate().fold((0, f64::MIN), |a, (i, &p)| if p > a.1 { (i, p) } else { a });
    // Parabola p = c0 + c1 t + c2 t² through the points within PEAK_FIT_FRACTION of the peak
    // (contiguous around the maximum), t relative to the grid maximum.
    let thr = peak - PEAK_FIT_FRACTION * peak.abs();
    let (mut lo, mut hi) = (i, i);
    while lo > 0 && p_bar[lo - 1] >= thr {
        lo -= 1;
    }
    while hi + 1 < p_bar.len() && p_bar[hi + 1] >= thr {
        hi += 1;
    }
    let t0 = theta_deg[i];
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for k in lo..=hi {
        let t = theta_deg[k] - t0;
        let phi = nalgebra::Vector3::new(1.0, t, t * t);
        a += phi * phi.transpose();
        b += phi * p_bar[k];
    }
    let vertex = match a.lu().solve(&b) {
        Some(c) if hi - lo >= 2 && c[2] < 0.0 => (t0 - c[1] / (2.0 * c[2])).clamp(theta_deg[lo], theta_deg[hi]),
        _ => t0,
    };
    TraceMetrics {
        peak_bar: peak,
        peak_deg: t0,
        peak_deg_fit: vertex,
        loss_angle_deg: -vertex,
        n_compression: polytropic_exponent(geom, theta_deg, p_bar, COMPRESSION_WINDOW_DEG),
        n_expansion: polytropic_exponent(geom, theta_deg, p_bar, EXPANSION_WINDOW_DEG),
    }
}

/// Error of `model` against `measured` (same grid) \[bar\], with [`BIN_DEG`] bins from the
/// first angle.
pub fn error_metrics(theta_deg: &[f64], model: &[f64], measured: &[f64]) -> ErrorMetrics {
    let e: Vec<f64> = model.iter().zip(measured).map(|(m, d)| m - d).collect();
    let n = e.len().max(1) as f64;
    let ss: f64 = e.iter().map(|v| v * v).sum();
    let (iw, worst) =
        e.iter().enumerate().fold((0, 0.0_f64), |a, (i, &v)| if v.abs() > a.1 { (i, v.abs()) } else { a });
    let mut bins = Vec::new();
    if let (Some(&t_first), Some(&t_last)) = (theta_deg.first(), theta_deg.last()) {
        let mut from = t_first;
        while from < t_last {
            let to = (from + BIN_DEG).min(t_last);
            let idx: Vec<usize> = (0..e.len())
                .filter(|&k| theta_deg[k] >= from && (theta_deg[k] < to || (to == t_last && theta_deg[k] <= to)))
                .collect();
            if !idx.is_empty() {
                let s: f64 = idx.iter().map(|&k| e[k] * e[k]).sum();
                bins.push(Bin {
                    from_deg: from,
                    to_deg: to,
                    rmse_bar: (s / idx.len() as f64).sqrt(),
                    bias_bar: idx.iter().map(|&k| e[k]).sum::<f64>() / idx.len() as f64,
                    share: if ss > 0.0 { s / ss } else { 0.0 },
                });
            }
            from = to;
        }
    }
    ErrorMetrics {
        rmse_bar: (ss / n).sqrt(),
        bias_bar: e.iter().sum::<f64>() / n,
        worst_bar: worst,
        worst_deg: theta_deg.get(iw).copied().unwrap_or(f64::NAN),
        bins,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polytropic_exponent_of_an_exact_polytrope() {
        let g = CrankGeometry::new(0.086, 0.075, 0.118, 21.2);
        let th: Vec<f64> = (0..=700).map(|k| -120.0 + 0.2 * k as f64).collect();
        let v0 = g.volume((-120.0f64).to_radians());
        let p: Vec<f64> = th.iter().map(|t| (v0 / g.volume(t.to_radians())).powf(1.33)).collect();
        assert!((polytropic_exponent(&g, &th, &p, COMPRESSION_WINDOW_DEG) - 1.33).abs() < 1e-10);
        let m = trace_metrics(&g, &th, &p);
        assert!(m.peak_deg.abs() < 1e-9 && m.peak_deg_fit.abs() < 0.05, "{m:?}");
    }

    #[test]
    fn parabola_finds_a_peak_between_grid_points() {
        let g = CrankGeometry::new(0.086, 0.075, 0.118, 21.2);
        let th: Vec<f64> = (0..=200).map(|k| -20.0 + 0.2 * k as f64).collect();
        let p: Vec<f64> = th.iter().map(|t| 50.0 - 0.1 * (t + 2.53).powi(2)).collect();
        let m = trace_metrics(&g, &th, &p);
        assert!((m.peak_deg_fit + 2.53).abs() < 1e-9, "{m:?}");
        assert!((m.loss_angle_deg - 2.53).abs() < 1e-9);
    }

    #[test]
    fn error_metrics_and_bins() {
        let th: Vec<f64> = (0..=100).map(|k| k as f64).collect();
        let meas = vec![0.0; 101];
        let model: Vec<f64> = th.iter().map(|t| if *t >= 40.0 && *t < 60.0 { 2.0 } else { 0.0 }).collect();
        let e = error_metrics(&th, &model, &meas);
        assert_eq!(e.bins.len(), 5);
        assert_eq!(e.worst_bins(1)[0].from_deg, 40.0);
        assert!((e.worst_bins(1)[0].share - 1.0).abs() < 1e-12);
        assert!((e.bias_bar - 40.0 / 101.0).abs() < 1e-12);
        assert_eq!(e.worst_bar, 2.0);
    }
}
