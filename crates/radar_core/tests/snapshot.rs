//! Env snapshots: a restored batch continues bit-identically (across autoresets and thread
//! counts), and bytes that are not a state of this batch are refused without changing it.

mod common;

use ciborium::Value;
use radar_core::baselines::{Baseline, allocate_batch};
use radar_core::env::Observation;
use radar_core::error::Error;
use radar_core::rng::{RandomSource, StreamRng};
use radar_core::vec_env::{OwnedBuffers, VecEnv};

const M: usize = 16;

/// A batch of the train scenario with short episodes, so that snapshots fall between
/// autoresets, advanced `slots` slots under OA with random extra dwell.
fn advanced(slots: usize, threads: usize) -> (VecEnv, OwnedBuffers, StreamRng) {
    let mut s = common::train();
    s.time.episode_slots = 40;
    let mut env = VecEnv::new(
        common::model(s),
        M,
        5,
        Observation::Centralized,
        Some(threads),
    )
    .unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    env.reset(Some(5), &mut bufs.observations).unwrap();
    let mut rng = StreamRng::new(9, 0);
    for _ in 0..slots {
        step(&mut env, &mut bufs, &mut rng);
    }
    (env, bufs, rng)
}

fn step(env: &mut VecEnv, bufs: &mut OwnedBuffers, rng: &mut StreamRng) {
    let n = env.max_tracks();
    let mut a = vec![0.0; M * n];
    allocate_batch(env, Baseline::Optimization, &[0.9], &mut a).unwrap();
    for x in &mut a {
        *x *= rng.uniform_in(0.8, 1.3);
    }
    env.step(&a, bufs.view()).unwrap();
}

fn run(env: &mut VecEnv, rng: &mut StreamRng, slots: usize) -> Vec<OwnedBuffers> {
    let mut bufs = OwnedBuffers::for_env(env);
    (0..slots)
        .map(|_| {
            step(env, &mut bufs, rng);
            bufs.clone()
        })
        .collect()
}

#[test]
fn a_restored_batch_continues_bit_identically() {
    for at in [0, 39, 40, 117] {
        let (mut original, _, rng) = advanced(at, 2);
        let state = original.state();
        // A fresh batch of the same scenario, other seed, other thread count.
        let mut restored = VecEnv::new(
            original.model().clone(),
            M,
            1234,
            Observation::Centralized,
            Some(1),
        )
        .unwrap();
        restored.set_state(&state).unwrap();
        assert_eq!(restored.pending_resets(), original.pending_resets());
        assert_eq!(
            restored.state(),
            state,
            "a restored batch has the same state"
        );
        let (mut r1, mut r2) = (rng.clone(), rng);
        let ahead = run(&mut original, &mut r1, 130);
        assert_eq!(
            run(&mut restored, &mut r2, 130),
            ahead,
            "snapshot at slot {at}"
        );
        assert!(ahead.iter().any(|b| b.tracks.iter().any(|&t| t > 0)));
        assert!(ahead.iter().any(|b| b.resets.iter().any(|&r| r)));
    }
}

#[test]
fn branching_from_one_state_repeats_the_same_future() {
    let (mut env, _, rng) = advanced(25, 2);
    let state = env.state();
    let first = run(&mut env, &mut rng.clone(), 30);
    env.set_state(&state).unwrap();
    assert_eq!(run(&mut env, &mut rng.clone(), 30), first);
}

fn refused(env: &mut VecEnv, bytes: &[u8]) -> String {
    let before = env.state();
    let err = env.set_state(bytes).unwrap_err();
    assert_eq!(env.state(), before, "a refused state changes nothing");
    match err {
        Error::State(reason) => reason,
        other => panic!("expected a state error, got {other:?}"),
    }
}

#[test]
fn other_scenarios_sizes_and_garbage_are_refused() {
    let (source, _, _) = advanced(10, 1);
    let state = source.state();
    let mut other = common::train();
    other.time.episode_slots = 41;
    let mut env = VecEnv::new(
        common::model(other),
        M,
        0,
        Observation::Centralized,
        Some(1),
    )
    .unwrap();
    assert!(refused(&mut env, &state).contains("another scenario"));

    let mut small = VecEnv::new(
        source.model().clone(),
        M / 2,
        0,
        Observation::Centralized,
        Some(1),
    )
    .unwrap();
    assert!(refused(&mut small, &state).contains("holds 16 envs"));

    let mut env = VecEnv::new(
        source.model().clone(),
        M,
        0,
        Observation::Centralized,
        Some(1),
    )
    .unwrap();
    for bytes in [
        &[][..],
        b"not a state",
        &state[..state.len() / 2],
        &state[..state.len() - 1],
    ] {
        assert!(refused(&mut env, bytes).contains("cannot decode"));
    }
}

/// `state` with the first map entry named `key` replaced by `f(old value)`.
fn tampered(state: &[u8], key: &str, f: &dyn Fn(&Value) -> Value) -> Vec<u8> {
    fn walk(v: &mut Value, key: &str, f: &dyn Fn(&Value) -> Value) -> bool {
        match v {
            Value::Map(entries) => entries.iter_mut().any(|(k, val)| {
                if k.as_text() == Some(key) {
                    *val = f(val);
                    true
                } else {
                    walk(val, key, f)
                }
            }),
            Value::Array(items) => items.iter_mut().any(|item| walk(item, key, f)),
            _ => false,
        }
    }
    let mut v: Value = ciborium::from_reader(state).unwrap();
    assert!(walk(&mut v, key, f), "no field {key}");
    let mut out = Vec::new();
    ciborium::into_writer(&v, &mut out).unwrap();
    out
}

/// A replacement for one field's value.
type Edit = Box<dyn Fn(&Value) -> Value>;

#[test]
fn a_state_that_does_not_fit_the_scenario_is_refused() {
    let (source, _, _) = advanced(30, 1);
    let state = source.state();
    let mut env = VecEnv::new(
        source.model().clone(),
        M,
        0,
        Observation::Centralized,
        Some(1),
    )
    .unwrap();
    let int = |x: u64| Value::Integer(x.into());
    let cases: [(&str, Edit, &str); 6] = [
        ("format", Box::new(move |_| int(99)), "format version 99"),
        (
            "magic",
            Box::new(|_| Value::Text("other".into())),
            "not a cdrl env state",
        ),
        (
            "max_buffers",
            Box::new(move |_| int(1_000_000)),
            "initiation settings",
        ),
        ("slot", Box::new(move |_| int(5000)), "past the episode"),
        (
            "obs_cost",
            Box::new(|_| Value::Array(vec![Value::Float(0.0)])),
            "1 observed costs",
        ),
        (
            "learning_rate",
            Box::new(|_| Value::Float(1.0)),
            "dual variable",
        ),
    ];
    for (key, f, expected) in cases {
        let reason = refused(&mut env, &tampered(&state, key, &*f));
        assert!(reason.contains(expected), "{key}: {reason}");
    }
}

#[test]
fn a_randomised_batch_restores_its_episodes_features() {
    let mut env = VecEnv::new(
        common::model(common::randomized(0.5)),
        M,
        5,
        Observation::Centralized,
        Some(2),
    )
    .unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    env.reset(Some(5), &mut bufs.observations).unwrap();
    let mut rng = StreamRng::new(9, 0);
    run(&mut env, &mut rng, 20);
    let state = env.state();
    let mut restored = VecEnv::new(
        env.model().clone(),
        M,
        77,
        Observation::Centralized,
        Some(1),
    )
    .unwrap();
    restored.set_state(&state).unwrap();
    for (a, b) in env.envs().iter().zip(restored.envs()) {
        assert_eq!(a.weights(), b.weights());
        assert_eq!(a.interference(), b.interference());
    }
    let (mut r1, mut r2) = (rng.clone(), rng);
    assert_eq!(run(&mut restored, &mut r2, 50), run(&mut env, &mut r1, 50));
    // Some envs drew features and some did not: both kinds round-trip.
    assert!(env.envs().iter().any(|e| !e.interference().is_empty()));
    assert!(env.envs().iter().any(|e| e.interference().is_empty()));
}
