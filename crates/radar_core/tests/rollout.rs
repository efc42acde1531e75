//! Rollouts in one call: the same rows as stepping slot by slot with the same policy, split
//! into chunks or not, and every argument checked before anything moves.

mod common;

use radar_core::baselines::{Baseline, allocate_batch};
use radar_core::env::Observation;
use radar_core::error::Error;
use radar_core::outputs::{Column, STEP_OUTPUTS};
use radar_core::rng::{RandomSource, StreamRng};
use radar_core::rollout::{Policy, collect};
use radar_core::vec_env::{OwnedBuffers, VecEnv};

const M: usize = 12;

fn batch(threads: usize) -> VecEnv {
    let mut s = common::train();
    s.time.episode_slots = 50;
    let mut env = VecEnv::new(
        common::model(s),
        M,
        3,
        Observation::Centralized,
        Some(threads),
    )
    .unwrap();
    let mut obs = vec![0.0; M * env.observation_len()];
    env.reset(Some(3), &mut obs).unwrap();
    env
}

fn collected(env: &mut VecEnv, policy: &mut Policy, slots: usize) -> (Vec<f64>, OwnedBuffers) {
    let (n, o) = (env.max_tracks(), env.observation_len());
    let mut actions = vec![0.0; slots * M * n];
    let mut out = OwnedBuffers::new(slots * M, n, o);
    collect(env, policy, slots, &mut actions, out.view()).unwrap();
    (actions, out)
}

/// Concatenates slot-major buffers, as two calls of `collect` should equal one.
fn concat(a: &OwnedBuffers, b: &OwnedBuffers) -> Vec<(&'static str, Column)> {
    let join = |x: Column, y: Column| match (x, y) {
        (Column::F64(x), Column::F64(y)) => Column::F64([x, y].concat()),
        (Column::Bool(x), Column::Bool(y)) => Column::Bool([x, y].concat()),
        (Column::U32(x), Column::U32(y)) => Column::U32([x, y].concat()),
        (Column::I64(x), Column::I64(y)) => Column::I64([x, y].concat()),
        _ => unreachable!("the same output has the same type"),
    };
    a.clone()
        .into_columns()
        .into_iter()
        .zip(b.clone().into_columns())
        .map(|((name, _, x), (_, _, y))| (name, join(x, y)))
        .collect()
}

fn named(b: &OwnedBuffers) -> Vec<(&'static str, Column)> {
    b.clone()
        .into_columns()
        .into_iter()
        .map(|(name, _, c)| (name, c))
        .collect()
}

#[test]
fn oa_rollout_equals_stepping_slot_by_slot() {
    let slots = 130; // two autoresets
    let mut env = batch(2);
    let (actions, out) = collected(
        &mut env,
        &mut Policy::Baseline {
            rule: Baseline::Optimization,
            track_fractions: vec![0.9],
        },
        slots,
    );
    let mut reference = batch(1);
    let n = reference.max_tracks();
    let mut bufs = OwnedBuffers::for_env(&reference);
    let mut a = vec![0.0; M * n];
    for t in 0..slots {
        allocate_batch(&reference, Baseline::Optimization, &[0.9], &mut a).unwrap();
        reference.step(&a, bufs.view()).unwrap();
        assert_eq!(
            &actions[t * M * n..(t + 1) * M * n],
            &a[..],
            "actions of slot {t}"
        );
        let o = reference.observation_len();
        assert_eq!(
            &out.observations[t * M * o..(t + 1) * M * o],
            &bufs.observations[..]
        );
        assert_eq!(&out.rewards[t * M..(t + 1) * M], &bufs.rewards[..]);
        assert_eq!(&out.resets[t * M..(t + 1) * M], &bufs.resets[..]);
        assert_eq!(&out.n_miss[t * M..(t + 1) * M], &bufs.n_miss[..]);
        assert_eq!(
            &out.confirmed_initiation_slots[t * M * n..(t + 1) * M * n],
            &bufs.confirmed_initiation_slots[..]
        );
    }
    assert!(out.resets.iter().filter(|&&r| r).count() == 2 * M);
    assert!(out.tracks.iter().any(|&k| k > 0));
}

#[test]
fn chunked_collection_equals_one_call_for_every_policy() {
    let policies = [
        Policy::Baseline {
            rule: Baseline::Distance,
            track_fractions: (0..M).map(|m| 0.5 + 0.04 * m as f64).collect(),
        },
        Policy::Constant(vec![0.3, 0.2, 0.0, 1.0, 0.1]),
        Policy::uniform(0.0, 0.8, 17, M).unwrap(),
    ];
    for policy in policies {
        let (mut p1, mut p2) = (policy.clone(), policy);
        let mut whole = batch(2);
        let (a_all, all) = collected(&mut whole, &mut p1, 90);
        let mut parts = batch(1);
        let (a1, first) = collected(&mut parts, &mut p2, 37);
        let (a2, second) = collected(&mut parts, &mut p2, 53);
        assert_eq!([a1, a2].concat(), a_all);
        assert_eq!(concat(&first, &second), named(&all));
    }
}

#[test]
fn uniform_draws_lie_in_range_and_bad_arguments_are_refused() {
    let mut env = batch(1);
    let (actions, _) = collected(&mut env, &mut Policy::uniform(0.25, 0.5, 1, M).unwrap(), 20);
    assert!(actions.iter().all(|a| (0.25..0.5).contains(a)));
    let mean = actions.iter().sum::<f64>() / actions.len() as f64;
    // 20·12·5 = 1200 draws of U[0.25, 0.5): mean 0.375, standard error 0.0021.
    assert!((mean - 0.375).abs() < 0.01, "mean {mean}");

    for (low, high) in [
        (-1.0, 1.0),
        (1.0, 0.5),
        (0.0, f64::NAN),
        (f64::INFINITY, 1.0),
    ] {
        assert!(Policy::uniform(low, high, 0, M).is_err(), "{low}, {high}");
    }
    let n = env.max_tracks();
    let before = env.state();
    let mut out = OwnedBuffers::new(5 * M, n, env.observation_len());
    let mut actions = vec![0.0; 5 * M * n];
    let bad = [
        Policy::Constant(vec![0.1; 4]),
        Policy::Constant(vec![0.1, 0.1, f64::NAN, 0.1, 0.1]),
        Policy::Baseline {
            rule: Baseline::Equal,
            track_fractions: vec![1.5],
        },
        Policy::Baseline {
            rule: Baseline::Equal,
            track_fractions: vec![0.5; 3],
        },
        Policy::uniform(0.0, 1.0, 0, M + 1).unwrap(),
    ];
    for mut policy in bad {
        assert!(collect(&mut env, &mut policy, 5, &mut actions, out.view()).is_err());
    }
    let mut ok = Policy::Constant(vec![0.1; 5]);
    let err = collect(&mut env, &mut ok, 5, &mut actions[1..], out.view()).unwrap_err();
    assert!(matches!(err, Error::Buffer(_)));
    assert_eq!(env.state(), before, "nothing moved");
}

#[test]
fn uniform_streams_do_not_depend_on_the_thread_count() {
    let mut rng = StreamRng::new(17, 4);
    let (a, _) = collected(
        &mut batch(4),
        &mut Policy::uniform(0.0, 1.0, 17, M).unwrap(),
        2,
    );
    let n = 5;
    let expected: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
    assert_eq!(&a[4 * n..5 * n], &expected[..]);
}

#[test]
fn every_output_is_concatenated() {
    // The schema table is the one list of outputs: the comparison above covers all of them.
    let (_, out) = collected(&mut batch(1), &mut Policy::Constant(vec![0.2; 5]), 3);
    let names: Vec<_> = named(&out).into_iter().map(|(n, _)| n).collect();
    let declared: Vec<_> = STEP_OUTPUTS.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, declared);
    assert!(declared.contains(&"executed_dwells") && declared.contains(&"active"));
}

#[test]
fn a_selection_of_outputs_records_exactly_those_and_the_same_values() {
    let slots = 90;
    let policy = Policy::Baseline {
        rule: Baseline::Distance,
        track_fractions: vec![0.7],
    };
    let (_, all) = collected(&mut batch(2), &mut policy.clone(), slots);
    let mut env = batch(2);
    let (n, o) = (env.max_tracks(), env.observation_len());
    let picked = ["rewards", "n_miss", "confirmed_target_id", "resets"];
    let mut out = OwnedBuffers::selected(slots * M, n, o, &picked).unwrap();
    let mut actions = vec![0.0; slots * M * n];
    collect(
        &mut env,
        &mut policy.clone(),
        slots,
        &mut actions,
        out.view(),
    )
    .unwrap();
    assert!(out.observations.is_empty() && out.utility.is_empty() && out.active.is_empty());
    let mine = named(&out);
    // In the table's order, the same values as the full recording's columns.
    assert_eq!(
        mine.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
        ["rewards", "resets", "n_miss", "confirmed_target_id"]
    );
    let full = named(&all);
    for (name, column) in &mine {
        assert_eq!(
            Some(column),
            full.iter().find(|(k, _)| k == name).map(|(_, c)| c),
            "{name}"
        );
    }
    let bytes = OwnedBuffers::bytes_per_env_of(n, o, &picked).unwrap();
    assert_eq!(bytes, 8 + 1 + 4 + 8 * n);
    let err = OwnedBuffers::selected(1, n, o, &["rewards", "utilty"]).unwrap_err();
    assert!(
        err.to_string().contains("\"utilty\"") && err.to_string().contains("utility"),
        "{err}"
    );
    // A recorded buffer of the wrong length is still an error.
    let mut short = OwnedBuffers::selected(slots * M, n, o, &["rewards"]).unwrap();
    short.rewards.pop();
    assert!(
        collect(
            &mut batch(1),
            &mut policy.clone(),
            slots,
            &mut actions,
            short.view()
        )
        .is_err()
    );
}
