//! Criterion benches of the engine core: one right-hand-side evaluation, one Jacobian
//! (exact, one num-dual J·v per column as the dense path assembles it), and one engine
//! cycle at 1250 rpm full load (the steady search holds the speed, so every iteration
//! integrates the same 720 °CA from the same start).

use criterion::{Criterion, criterion_group, criterion_main};
use dieselsim::config;
use dieselsim::engine::Modes;
use dieselsim::scalar::Dual64;
use dieselsim::sim::Simulation;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn simulation(speed_rpm: f64, load_pct: f64) -> Simulation {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let m = config::load_model(&root.join("models/mwm_tbrhs518s.json")).expect("model");
    let mut s = config::load_scenario(&root.join("scenarios/load_10_75_1180rpm.json")).expect("scenario");
    s.initial.speed_rpm = speed_rpm;
    s.initial.load_pct = load_pct;
    Simulation::new(&m, &s, Some(&root.join("models"))).expect("simulation")
}

fn benches(c: &mut Criterion) {
    let sim = simulation(1250.0, 100.0);
    let e = &sim.engine;
    let y = sim.initial_guess();
    let n = y.len();
    let mut modes = Modes::new(e, y[e.layout.crank]);
    modes.all_on();
    let mut dy = vec![0.0; n];
    c.bench_function("rhs_eval", |b| b.iter(|| e.rhs(&sim.env, &modes, 0.0, black_box(&y), &mut dy)));
    let mut yd = vec![Dual64::from(0.0); n];
    let mut dyd = vec![Dual64::from(0.0); n];
    c.bench_function("jacobian_dense_ad", |b| {
        b.iter(|| {
            for j in 0..n {
                for (i, v) in y.iter().enumerate() {
                    yd[i] = Dual64::new(*v, if i == j { 1.0 } else { 0.0 });
                }
                e.rhs(&sim.env, &modes, 0.0, black_box(&yd), &mut dyd);
            }
        })
    });
    let mut one = simulation(1250.0, 100.0);
    one.steady.max_cycles = 1;
    one.steady.tolerance = 0.0;
    c.bench_function("engine_cycle_1250rpm_full_load", |b| b.iter(|| black_box(one.steady_only().steady_cycles.len())));
}

/// Two engine cycles at 1250 rpm full load with every method of this build (rtol 1e-6; RK4 at
/// 0.2 °CA; CVODE with `--features cvode`).
fn methods(c: &mut Criterion) {
    use dieselsim::solver::{LinearAlgebra, Method};
    let mut g = c.benchmark_group("two_cycles_1250rpm_full_load");
    let mut cases = vec![
        ("bdf_sparse", Method::Bdf, LinearAlgebra::Sparse),
        ("bdf_dense", Method::Bdf, LinearAlgebra::Dense),
        ("tr_bdf2_sparse", Method::TrBdf2, LinearAlgebra::Sparse),
        ("esdirk34_sparse", Method::Esdirk34, LinearAlgebra::Sparse),
        ("tsit45", Method::Tsit45, LinearAlgebra::Sparse),
        ("rk4_fixed_0.2deg", Method::Rk4Fixed, LinearAlgebra::Sparse),
    ];
    // SUNDIALS CVODE + KLU (its own sparse solver; `linear_algebra` does not apply).
    if Method::Cvode.available() {
        cases.push(("cvode_klu", Method::Cvode, LinearAlgebra::Sparse));
    }
    for (name, method, la) in cases {
        let mut sim = simulation(1250.0, 100.0);
        sim.solver.method = method;
        sim.solver.linear_algebra = la;
        sim.steady.max_cycles = 2;
        sim.steady.tolerance = 0.0;
        g.bench_function(name, |b| b.iter(|| black_box(sim.steady_only().steady_cycles.len())));
    }
    g.finish();
}

criterion_group! {
    name = engine;
    config = Criterion::default().sample_size(10).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = benches, methods
}
criterion_main!(engine);
