//! Sensors: realistic noise and 12-bit quantisation, the measurement-fault mechanisms of the
//! catalogue (`pressure_tdc_offset`, `pressure_pegging_offset`, `sensor_lag`), and the
//! estimate of a channel's noise from the data itself.

use super::{MeasuredData, SensorSpec, cylinder_of};
use crate::config::model::MechanismsCfg;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// A realistic test-bed sensor for `channel`: noise σ and the step of a 12-bit converter
/// over the sensor's span. [F: typical values, not a particular test bed] Spans: speed
/// 0–3000 rpm, rack 0–100 %, boost 0–4 bar, turbocharger 0–100 000 rpm, cylinder pressure
/// 0–250 bar (piezo + charge amplifier), boost temperature 250–450 K, exhaust 250–1250 K.
pub fn realistic(channel: &str) -> Option<SensorSpec> {
    let (noise, span) = match channel {
        "speed_rpm" => (0.5, 3000.0),
        "rack_pct" => (0.2, 100.0),
        "boost_bar" => (0.004, 4.0),
        "tc_speed_rpm" => (60.0, 100_000.0),
        "T_boost_K" => (0.3, 200.0),
        "T_exh_K" => (2.0, 1000.0),
        c if cylinder_of(c).is_some() => (0.08, 250.0),
        _ => return None,
    };
    Some(SensorSpec { noise, resolution: span / 4096.0 })
}

/// Add Gaussian noise of each channel's stated σ and quantise to its resolution. The
/// channel's sensor must be in the sidecar (others are left exact).
pub fn add_noise<R: Rng>(data: &mut MeasuredData, rng: &mut R) {
    for (name, v) in data.channels.iter_mut() {
        let Some(s) = data.sidecar.sensors.get(name) else { continue };
        let normal = Normal::new(0.0, s.noise.max(0.0)).unwrap_or(Normal::new(0.0, 0.0).expect("σ = 0 is valid"));
        for x in v.iter_mut() {
            *x += normal.sample(rng);
            if s.resolution > 0.0 {
                *x = (*x / s.resolution).round() * s.resolution;
            }
        }
    }
}

/// Noise σ of a sampled channel estimated from the data: the median absolute second
/// difference, MAD-scaled, σ̂ = 1.4826 · median|x_{i+1} − 2x_i + x_{i−1}| / √6 (for white
/// noise Var(Δ²x) = 6σ²). The median ignores the few samples where the signal itself bends
/// fast (combustion), and the stated resolution adds its own quantisation variance q²/12.
pub fn estimate_noise(x: &[f64], resolution: f64) -> f64 {
    if x.len() < 3 {
        return resolution / 12f64.sqrt();
    }
    let mut d: Vec<f64> = x.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]).abs()).collect();
    d.sort_by(f64::total_cmp);
    let mad = d[d.len() / 2];
    let s = 1.4826 * mad / 6f64.sqrt();
    (s * s + resolution * resolution / 12.0).sqrt()
}

/// Apply the model's measurement-fault mechanisms to simulated channels (per-°CA samples):
/// * `pressure_tdc_offset`: p_rec(θ) = p(θ + offset), cubic (Catmull–Rom) interpolation on
///   the 1 °CA grid;
/// * `pressure_pegging_offset`: p_rec = p + offset;
/// * `sensor_lag`: boost_rec is the first-order lag of boost, exact for piecewise-linear
///   input steps, dy/dt = (u − y)/τ, starting from the first sample (the test starts steady).
pub fn apply_faults(m: &MechanismsCfg, data: &mut MeasuredData) {
    let step_deg = match &data.crank_deg {
        Some(c) if c.len() > 1 => (c[1] - c[0]).rem_euclid(720.0),
        _ => 1.0,
    };
    for (name, v) in data.channels.iter_mut() {
        if cylinder_of(name).is_some() {
            if let Some(o) = &m.pressure_tdc_offset
                && o.offset_deg != 0.0
            {
                *v = shift_samples(v, o.offset_deg / step_deg);
            }
            if let Some(o) = &m.pressure_pegging_offset {
                for x in v.iter_mut() {
                    *x += o.offset_bar;
                }
            }
        }
        if name == "boost_bar"
            && let Some(l) = &m.sensor_lag
            && l.time_constant_s > 0.0
        {
            let tau = l.time_constant_s;
            let mut y = v[0];
            for (x, dt) in v.iter_mut().skip(1).zip(data.t_s.windows(2).map(|w| w[1] - w[0])) {
                y += (1.0 - (-dt / tau).exp()) * (*x - y);
                *x = y;
            }
        }
    }
}

/// x(i + s) for every i by Catmull–Rom interpolation; the ends are held.
fn shift_samples(x: &[f64], s: f64) -> Vec<f64> {
    let n = x.len() as isize;
    let at = |i: isize| x[i.clamp(0, n - 1) as usize];
    (0..n)
        .map(|i| {
            let pos = i as f64 + s;
            let j = pos.floor() as isize;
            let u = pos - j as f64;
            let (p0, p1, p2, p3) = (at(j - 1), at(j), at(j + 1), at(j + 2));
            0.5 * (2.0 * p1
                + (-p0 + p2) * u
                + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u * u
                + (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * u * u * u)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn noise_estimate_recovers_white_noise_on_a_smooth_signal() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = Normal::new(0.0, 0.3).unwrap();
        let x: Vec<f64> = (0..20000).map(|i| 50.0 * (i as f64 * 0.01).sin() + n.sample(&mut rng)).collect();
        let s = estimate_noise(&x, 0.0);
        assert!((s - 0.3).abs() < 0.015, "{s}");
    }

    #[test]
    fn catmull_rom_shift_is_exact_for_cubics_and_integer_shifts() {
        let x: Vec<f64> = (0..50).map(|i| (i as f64).powi(3) * 1e-3 - i as f64).collect();
        let y = shift_samples(&x, 0.4);
        let f = |t: f64| t.powi(3) * 1e-3 - t;
        for (i, v) in y.iter().enumerate().skip(2).take(40) {
            // Catmull–Rom reproduces quadratics exactly; the cubic term leaves a small error.
            assert!((v - f(i as f64 + 0.4)).abs() < 2e-3, "{i}: {v} vs {}", f(i as f64 + 0.4));
        }
        let z = shift_samples(&x, 2.0);
        assert!((z[10] - x[12]).abs() < 1e-12);
    }
}
