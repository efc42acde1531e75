//! The baselines driven through real envs: budgets, batch equivalence, bad arguments.

mod common;

use radar_core::baselines::{Baseline, allocate, allocate_batch};
use radar_core::env::{Observation, RadarEnv};
use radar_core::vec_env::{OwnedBuffers, VecEnv};

#[test]
fn each_baseline_spends_the_track_fraction() {
    let mut env = RadarEnv::new(common::model(common::scripted(3)), 1, 0);
    let mut dwell = [0.0; 5];
    allocate(&env, Baseline::Equal, 0.9, &mut dwell).unwrap();
    assert_eq!(dwell, [0.0; 5], "no track: everything scans");
    for _ in 0..300 {
        for baseline in [Baseline::Equal, Baseline::Distance, Baseline::Optimization] {
            allocate(&env, baseline, 0.9, &mut dwell).unwrap();
            let tracked = env.tracks().iter().flatten().count();
            let total: f64 = dwell.iter().sum();
            if tracked > 0 {
                assert!((total - 2.25).abs() < 1e-9, "{baseline:?}: {dwell:?}");
            }
            for (d, slot) in dwell.iter().zip(env.tracks()) {
                assert!(slot.is_some() || *d == 0.0);
            }
        }
        allocate(&env, Baseline::Optimization, 0.9, &mut dwell).unwrap();
        let r = env.step(&dwell).unwrap();
        assert!(r.metrics.budget_fraction <= 0.9 + 1e-9);
    }
    assert_eq!(env.tracks().iter().flatten().count(), 3);
    allocate(&env, Baseline::Equal, 0.5, &mut dwell).unwrap();
    let active: Vec<f64> = dwell.iter().copied().filter(|&d| d > 0.0).collect();
    assert_eq!(active, vec![1.25 / 3.0; 3]);
}

#[test]
fn batch_allocation_equals_per_env_allocation() {
    let mut vec = VecEnv::new(
        common::model(common::train()),
        70,
        4,
        Observation::Centralized,
        Some(2),
    )
    .unwrap();
    let mut bufs = OwnedBuffers::for_env(&vec);
    vec.reset(Some(4), &mut bufs.observations).unwrap();
    let mut batch = vec![0.0; 70 * 5];
    for _ in 0..60 {
        for baseline in [Baseline::Equal, Baseline::Distance, Baseline::Optimization] {
            allocate_batch(&vec, baseline, &[0.9], &mut batch).unwrap();
            for (m, env) in vec.envs().iter().enumerate() {
                let mut one = [0.0; 5];
                allocate(env, baseline, 0.9, &mut one).unwrap();
                assert_eq!(&batch[m * 5..(m + 1) * 5], &one);
            }
        }
        vec.step(&batch, bufs.view()).unwrap();
    }
}

#[test]
fn per_env_track_fractions_equal_per_env_allocation() {
    let mut vec = VecEnv::new(
        common::model(common::train()),
        40,
        4,
        Observation::Centralized,
        Some(2),
    )
    .unwrap();
    let mut bufs = OwnedBuffers::for_env(&vec);
    vec.reset(Some(9), &mut bufs.observations).unwrap();
    let fractions: Vec<f64> = (0..40).map(|m| f64::from(m) / 39.0).collect();
    let mut batch = vec![0.0; 40 * 5];
    for _ in 0..40 {
        allocate_batch(&vec, Baseline::Optimization, &fractions, &mut batch).unwrap();
        for (m, env) in vec.envs().iter().enumerate() {
            let mut one = [0.0; 5];
            allocate(env, Baseline::Optimization, fractions[m], &mut one).unwrap();
            assert_eq!(&batch[m * 5..(m + 1) * 5], &one);
        }
        vec.step(&batch, bufs.view()).unwrap();
    }
    let mut out = vec![0.0; 40 * 5];
    assert!(allocate_batch(&vec, Baseline::Equal, &fractions[..39], &mut out).is_err());
    let mut bad = fractions.clone();
    bad[17] = f64::NAN;
    assert!(allocate_batch(&vec, Baseline::Equal, &bad, &mut out).is_err());
}

#[test]
fn bad_arguments_are_errors() {
    let vec = VecEnv::new(
        common::model(common::train()),
        3,
        4,
        Observation::Centralized,
        Some(1),
    )
    .unwrap();
    let mut out = vec![0.0; 15];
    assert!(allocate_batch(&vec, Baseline::Equal, &[1.5], &mut out).is_err());
    assert!(allocate_batch(&vec, Baseline::Equal, &[0.9], &mut out[..14]).is_err());
    let mut one = [0.0; 4];
    assert!(allocate(&vec.envs()[0], Baseline::Distance, 0.9, &mut one).is_err());
}
