//! `dieselsim synth`: test-bed-like data from a model variant. The files name the scenario
//! and the sensors, never the mechanism or its values.

use super::ModelInput;
use super::apply::with_mechanism;
use crate::config::ScenarioConfig;
use crate::measured::{MeasuredData, SensorSpec, cylinder_of, sensors};
use crate::mechanisms::MechanismSpec;
use crate::solver::SolverOptions;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Settings of `synth`.
#[derive(Clone, Debug)]
pub struct SynthOptions {
    /// Add realistic sensor noise and 12-bit quantisation (else exact values).
    pub noise: bool,
    /// Seed of the noise (ChaCha8: the same seed gives the same file on any machine).
    pub seed: u64,
    /// Cycle-to-cycle variation: relative σ of each cylinder-cycle's combustion pressure
    /// rise (0: none).
    pub ccv: f64,
    /// Solver settings.
    pub solver: SolverOptions,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self { noise: true, seed: 1, ccv: 0.0, solver: SolverOptions::default() }
    }
}

/// Synthetic data: `model` with `mechanisms` switched on, run on `scenario`, recorded per °CA
/// (crank angle wrapped into [0, 720) as an encoder reports it).
pub fn synth(
    model: &ModelInput,
    scenario: &ScenarioConfig,
    mechanisms: &[(&'static MechanismSpec, Vec<f64>)],
    opts: &SynthOptions,
) -> Result<MeasuredData, String> {
    let mut m = model.model.clone();
    for (spec, v) in mechanisms {
        m = with_mechanism(&m, spec.name, v)?;
    }
    let issues = crate::config::validate_model(&m);
    if let Some(i) = issues.first() {
        return Err(format!("the variant model is invalid: {i}"));
    }
    let mut data = super::simulate::simulate(&m, model.dir.as_deref(), scenario, &opts.solver)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    if opts.ccv > 0.0 {
        add_cycle_variation(&m, &mut data, opts.ccv, &mut rng);
    }
    if let Some(c) = &mut data.crank_deg {
        for v in c.iter_mut() {
            *v = v.rem_euclid(720.0);
        }
    }
    for (name, _) in &data.channels {
        let spec = if opts.noise {
            sensors::realistic(name).unwrap_or(SensorSpec { noise: 0.0, resolution: 0.0 })
        } else {
            SensorSpec { noise: 0.0, resolution: 0.0 }
        };
        data.sidecar.sensors.insert(name.clone(), spec);
    }
    if opts.noise {
        sensors::add_noise(&mut data, &mut rng);
    }
    Ok(data)
}

/// Scale each cylinder-cycle's pressure rise over −40…+100 °CA around its firing TDC by
/// (1 + ε w), ε ~ N(0, ccv), w a raised-cosine window: a stand-in for the combustion
/// variability of a real engine that the model does not have.
fn add_cycle_variation<R: rand::Rng>(m: &crate::config::ModelConfig, data: &mut MeasuredData, ccv: f64, rng: &mut R) {
    let Some(crank) = data.crank_deg.clone() else { return };
    let n = m.cylinders.n_cylinders;
    let normal = Normal::new(0.0, ccv).unwrap_or(Normal::new(0.0, 0.0).expect("σ = 0 is valid"));
    for (name, v) in data.channels.iter_mut() {
        let Some(k) = cylinder_of(name) else { continue };
        let slot = m.cylinders.firing_order.iter().position(|&c| c == k).unwrap_or(0);
        let phase = slot as f64 * 720.0 / n as f64;
        let base = v.iter().copied().fold(f64::INFINITY, f64::min);
        let mut cycle = i64::MIN;
        let mut eps = 0.0;
        for (i, x) in v.iter_mut().enumerate() {
            // Angle from this cylinder's firing TDC in (−360, 360].
            let a = (crank[i] - phase + 360.0).rem_euclid(720.0) - 360.0;
            let c = ((crank[i] - phase + 360.0) / 720.0).floor() as i64;
            if c != cycle {
                cycle = c;
                eps = normal.sample(rng);
            }
            if (-40.0..=100.0).contains(&a) {
                let w = 0.5 * (1.0 - (2.0 * std::f64::consts::PI * (a + 40.0) / 140.0).cos());
                *x = base + (*x - base) * (1.0 + eps * w);
            }
        }
    }
}
