//! Criterion benches of the hot paths: `cargo bench -p radar_core`.

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use radar_core::association::Gnn;
use radar_core::baselines::{Baseline, OaModel, OaTrack, allocate_batch};
use radar_core::config::Scenario;
use radar_core::detection::DetectionTable;
use radar_core::dynamics::process_noise;
use radar_core::ekf::Ekf;
use radar_core::env::{Model, Observation, RadarEnv};
use radar_core::measurement::h;
use radar_core::rng::{RandomSource, StreamRng};
use radar_core::types::{Covariance, Measurement, MeasurementCovariance, State};
use radar_core::vec_env::{OwnedBuffers, VecEnv};

fn train() -> Scenario {
    let mut s = Scenario::default();
    s.spawn.initial_targets_min = 1;
    s.spawn.initial_targets_max = 5;
    s
}

fn ekf(c: &mut Criterion) {
    let q = process_noise(2.5, 16.0);
    let r = MeasurementCovariance::new(4.0, 0.0, 0.0, 1e-7);
    let start = Ekf::new(
        State::new(8000.0, 3000.0, 0.0, 0.0),
        Covariance::from_diagonal(&State::new(1e4, 1e4, 100.0, 100.0)),
    );
    // A stationary target and a cycle of noisy measurements, so the filter stays in its
    // steady state and the bench times only predict + update.
    let truth = h(&start.x);
    let mut rng = StreamRng::new(9, 0);
    let zs: Vec<Measurement> = (0..64)
        .map(|_| {
            Measurement::new(
                truth[0] + 2.0 * rng.normal(),
                truth[1] + 3e-4 * rng.normal(),
            )
        })
        .collect();
    c.bench_function("ekf_predict_update", |b| {
        let mut f = start;
        let mut k = 0;
        b.iter(|| {
            f.predict(2.5, &q);
            k = (k + 1) & 63;
            f.update(black_box(&zs[k]), &r).unwrap();
            black_box(f.p[(0, 0)])
        });
    });
}

fn gnn(c: &mut Criterion) {
    let mut rng = StreamRng::new(1, 0);
    let d: Vec<f64> = (0..20).map(|_| rng.uniform_in(0.0, 150.0)).collect();
    let mut gnn = Gnn::new();
    let mut out = Vec::new();
    c.bench_function("gnn_assign_5x4", |b| {
        b.iter(|| gnn.assign(black_box(&d), 5, 4, 100.0, &mut out));
    });
}

fn pd_lookup(c: &mut Criterion) {
    let table = DetectionTable::new(1e-3, 1, 1).unwrap();
    let mut x = 1.0;
    c.bench_function("pd_lookup", |b| {
        b.iter(|| {
            x = if x > 1e3 { 0.5 } else { x * 1.37 };
            black_box(table.pd_linear(black_box(x)))
        });
    });
}

fn oa(c: &mut Criterion) {
    let model = OaModel::from_scenario(&Scenario::default());
    let tracks: Vec<OaTrack> = [6000.0, 9000.0, 13_000.0, 16_000.0, 7500.0]
        .iter()
        .enumerate()
        .map(|(k, &r)| OaTrack {
            range_m: r,
            weight: 1.0 + k as f64,
            noise_factor: 1.0,
        })
        .collect();
    let mut out = [0.0; 5];
    c.bench_function("oa_allocate_5_tracks", |b| {
        b.iter(|| model.allocate(black_box(&tracks), 2.25, &mut out));
    });
}

fn env_step(c: &mut Criterion) {
    let model = Model::new(train()).unwrap();
    let mut env = RadarEnv::new(model, 1, 0);
    let mut rng = StreamRng::new(2, 0);
    c.bench_function("env_step_train", |b| {
        b.iter(|| {
            let a: [f64; 5] = std::array::from_fn(|_| rng.uniform_in(0.0, 0.5));
            let r = env.step(&a).unwrap();
            if r.truncated {
                env.reset(None);
            }
            black_box(r.reward)
        });
    });
}

fn vec_env_step(c: &mut Criterion) {
    let model = Model::new(train()).unwrap();
    let mut group = c.benchmark_group("vec_env_step_train");
    for m in [1usize, 64, 1024, 4096] {
        let mut env = VecEnv::new(model.clone(), m, 3, Observation::Centralized, None).unwrap();
        let mut bufs = OwnedBuffers::for_env(&env);
        env.reset(Some(3), &mut bufs.observations).unwrap();
        let mut rng = StreamRng::new(4, 0);
        let actions: Vec<Vec<f64>> = (0..16)
            .map(|_| (0..m * 5).map(|_| rng.uniform_in(0.0, 0.5)).collect())
            .collect();
        let mut k = 0;
        group.throughput(Throughput::Elements(m as u64));
        group.bench_function(format!("M={m}"), |b| {
            b.iter_batched_ref(
                || (),
                |()| {
                    k = (k + 1) % actions.len();
                    env.step(&actions[k], bufs.view()).unwrap();
                },
                BatchSize::SmallInput,
            );
        });
    }
    group.finish();
}

/// A baseline's decision plus the step, per slot, for 1024 envs: what a rollout of that
/// baseline costs in Rust (`benches/bench_rollouts.py` compares `cdrl.rollouts.collect` to it).
fn vec_env_baseline_step(c: &mut Criterion) {
    let model = Model::new(train()).unwrap();
    let mut group = c.benchmark_group("vec_env_baseline_step_train");
    let m = 1024;
    for (name, rule) in [
        ("ea", Baseline::Equal),
        ("da", Baseline::Distance),
        ("oa", Baseline::Optimization),
    ] {
        let mut env = VecEnv::new(model.clone(), m, 3, Observation::Centralized, None).unwrap();
        let mut bufs = OwnedBuffers::for_env(&env);
        env.reset(Some(3), &mut bufs.observations).unwrap();
        let mut actions = vec![0.0; m * 5];
        group.throughput(Throughput::Elements(m as u64));
        group.bench_function(name, |b| {
            b.iter(|| {
                allocate_batch(&env, rule, &[0.9], &mut actions).unwrap();
                env.step(&actions, bufs.view()).unwrap();
            });
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    ekf,
    gnn,
    pd_lookup,
    oa,
    env_step,
    vec_env_step,
    vec_env_baseline_step
);
criterion_main!(benches);
