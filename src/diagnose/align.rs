//! Putting simulation and measurement side by side: the simulated channels at the measured
//! samples (by crank angle when the data has it, else by time), noise-weighted residuals,
//! and the error statistics of a channel.

use crate::measured::MeasuredData;
use serde::Serialize;

/// Unwrapped crank angle of the measured samples \[°\]: each step advances by the wrapped
/// difference (mod 720°).
pub fn unwrap_crank(c: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(c.len());
    let mut acc = c.first().copied().unwrap_or(0.0);
    out.push(acc);
    for w in c.windows(2) {
        acc += (w[1] - w[0]).rem_euclid(720.0);
        out.push(acc);
    }
    out
}

/// Linear interpolation of `y(x)` at `xq`, `x` increasing; held constant outside.
fn interp(x: &[f64], y: &[f64], xq: f64) -> f64 {
    let n = x.len();
    if n == 0 {
        return f64::NAN;
    }
    if xq <= x[0] {
        return y[0];
    }
    if xq >= x[n - 1] {
        return y[n - 1];
    }
    let j = x.partition_point(|v| *v <= xq).clamp(1, n - 1);
    let (x0, x1) = (x[j - 1], x[j]);
    let w = if x1 > x0 { (xq - x0) / (x1 - x0) } else { 0.0 };
    y[j - 1] + w * (y[j] - y[j - 1])
}

/// Abscissae for aligning `sim` to `data`: (sim abscissa, data abscissa). By crank angle
/// when both have it: the data's unwrapped angle is shifted by whole cycles to the sim's
/// angle at the data's first sample time (the recorded origin of a test bed's encoder is
/// arbitrary only up to the cycle); else by time.
fn abscissae(sim: &MeasuredData, data: &MeasuredData) -> (Vec<f64>, Vec<f64>) {
    match (&sim.crank_deg, &data.crank_deg) {
        (Some(sc), Some(dc)) => {
            let mut d = unwrap_crank(dc);
            let th0 = interp(&sim.t_s, sc, data.t_s[0]);
            let k = ((th0 - d[0]) / 720.0).round();
            for v in d.iter_mut() {
                *v += 720.0 * k;
            }
            (sc.clone(), d)
        }
        _ => (sim.t_s.clone(), data.t_s.clone()),
    }
}

/// The simulated value of every measured channel at every measured sample, in the data's
/// channel order. A measured channel the simulation lacks is an error.
pub fn simulated_at_data(sim: &MeasuredData, data: &MeasuredData) -> Result<Vec<Vec<f64>>, String> {
    let (xs, xd) = abscissae(sim, data);
    data.channels
        .iter()
        .map(|(name, _)| {
            let ys = sim.channel(name).ok_or_else(|| format!("the model does not simulate channel {name}"))?;
            Ok(xd.iter().map(|&x| interp(&xs, ys, x)).collect())
        })
        .collect()
}

/// Error statistics of one channel.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ChannelError {
    /// Channel.
    pub channel: String,
    /// Root-mean-square of simulated − measured.
    pub rmse: f64,
    /// Mean of simulated − measured.
    pub bias: f64,
    /// Largest |simulated − measured|.
    pub worst: f64,
    /// Time of the worst error \[s\].
    pub worst_t_s: f64,
    /// Noise σ estimated from the data.
    pub noise: f64,
    /// Samples used.
    pub samples: usize,
}

/// Statistics of `sim − meas` over the samples `idx`.
pub fn channel_error(name: &str, sim: &[f64], meas: &[f64], t: &[f64], idx: &[usize], noise: f64) -> ChannelError {
    let (mut s2, mut s1, mut worst, mut wt) = (0.0, 0.0, 0.0_f64, 0.0);
    for &i in idx {
        let e = sim[i] - meas[i];
        s2 += e * e;
        s1 += e;
        if e.abs() > worst {
            worst = e.abs();
            wt = t[i];
        }
    }
    let n = idx.len().max(1) as f64;
    ChannelError {
        channel: name.to_string(),
        rmse: (s2 / n).sqrt(),
        bias: s1 / n,
        worst,
        worst_t_s: wt,
        noise,
        samples: idx.len(),
    }
}

/// RMSE over the pressure channels together (`p_cyl_bar`), appended when there are several.
pub fn with_pressure_aggregate(errors: &mut Vec<ChannelError>) {
    let p: Vec<&ChannelError> = errors.iter().filter(|e| crate::measured::cylinder_of(&e.channel).is_some()).collect();
    if p.len() < 2 {
        return;
    }
    let n: usize = p.iter().map(|e| e.samples).sum();
    let s2: f64 = p.iter().map(|e| e.rmse * e.rmse * e.samples as f64).sum();
    let s1: f64 = p.iter().map(|e| e.bias * e.samples as f64).sum();
    let worst = p.iter().map(|e| e.worst).fold(0.0, f64::max);
    let wt = p.iter().find(|e| e.worst == worst).map_or(0.0, |e| e.worst_t_s);
    let noise = (p.iter().map(|e| e.noise * e.noise).sum::<f64>() / p.len() as f64).sqrt();
    errors.push(ChannelError {
        channel: "p_cyl_bar".into(),
        rmse: (s2 / n.max(1) as f64).sqrt(),
        bias: s1 / n.max(1) as f64,
        worst,
        worst_t_s: wt,
        noise,
        samples: n,
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measured::Sidecar;

    fn data(t: Vec<f64>, crank: Option<Vec<f64>>, ch: Vec<f64>) -> MeasuredData {
        MeasuredData {
            t_s: t,
            crank_deg: crank,
            channels: vec![("speed_rpm".into(), ch)],
            sidecar: Sidecar {
                schema_version: 1,
                scenario: crate::config::scenario_from_str(crate::config::DEFAULT_SCENARIO_JSON, "x").unwrap(),
                sensors: Default::default(),
            },
        }
    }

    #[test]
    fn wrapped_crank_angles_align_to_the_unwrapped_simulation() {
        // Simulation: unwrapped angle 1000..1100 °, channel = angle.
        let th: Vec<f64> = (0..=100).map(|i| 1000.0 + i as f64).collect();
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 1e-4).collect();
        let sim = data(t.clone(), Some(th.clone()), th.clone());
        // Data: the same samples with the angle wrapped into [0, 720).
        let wrapped: Vec<f64> = th.iter().map(|v| v.rem_euclid(720.0)).collect();
        let meas = data(t, Some(wrapped), vec![0.0; 101]);
        let at = simulated_at_data(&sim, &meas).unwrap();
        for (a, b) in at[0].iter().zip(&th) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn statistics_of_a_known_error() {
        let sim = [1.0, 2.0, 3.0, 4.0];
        let meas = [1.0, 1.0, 3.0, 2.0];
        let e = channel_error("x", &sim, &meas, &[0.0, 0.1, 0.2, 0.3], &[0, 1, 2, 3], 0.1);
        assert!((e.rmse - (5.0f64 / 4.0).sqrt()).abs() < 1e-12);
        assert!((e.bias - 0.75).abs() < 1e-12);
        assert_eq!((e.worst, e.worst_t_s), (2.0, 0.3));
    }
}
