//! The vectorized env: determinism across thread counts, equivalence with single envs,
//! gymnasium's `NEXT_STEP` autoreset, discrete levels and error paths.

mod common;

use radar_core::env::{Observation, RadarEnv};
use radar_core::error::{ActionError, Error};
use radar_core::rng::{RandomSource, StreamRng};
use radar_core::vec_env::{OwnedBuffers, VecEnv};

fn random_actions(rng: &mut StreamRng, len: usize) -> Vec<f64> {
    (0..len).map(|_| rng.uniform_in(0.0, 1.2)).collect()
}

fn rollout(threads: usize, kind: Observation, steps: usize) -> Vec<OwnedBuffers> {
    let model = common::model(common::train());
    let mut env = VecEnv::new(model, 100, 2024, kind, Some(threads)).unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    env.reset(Some(2024), &mut bufs.observations).unwrap();
    let mut rng = StreamRng::new(77, 0);
    let mut out = vec![bufs.clone()];
    for _ in 0..steps {
        let a = random_actions(&mut rng, 100 * 5);
        env.step(&a, bufs.view()).unwrap();
        out.push(bufs.clone());
    }
    out
}

#[test]
fn same_bits_for_1_2_and_8_threads() {
    for kind in [Observation::Centralized, Observation::PerTarget] {
        let one = rollout(1, kind, 300);
        assert_eq!(rollout(2, kind, 300), one);
        assert_eq!(rollout(8, kind, 300), one);
        // Something happened: tracks were confirmed and rewards vary.
        let last = one.last().unwrap();
        assert!(last.tracks.iter().any(|&t| t > 0));
    }
}

#[test]
fn group_g_of_a_grouped_reset_is_a_batch_seeded_with_seeds_g() {
    // Three groups of four envs stepped as one batch of 12 for 600 slots, against three
    // standalone batches of four seeded with the groups' seeds.
    let model = common::model(common::train());
    let seeds = [11_u64, 12, 977];
    let mut grouped = VecEnv::new(model.clone(), 12, 0, Observation::Centralized, Some(2)).unwrap();
    let mut gbufs = OwnedBuffers::for_env(&grouped);
    grouped
        .reset_groups(&seeds, &mut gbufs.observations)
        .unwrap();
    let mut alone: Vec<(VecEnv, OwnedBuffers)> = seeds
        .iter()
        .map(|&s| {
            let mut env =
                VecEnv::new(model.clone(), 4, s, Observation::Centralized, Some(1)).unwrap();
            let mut bufs = OwnedBuffers::for_env(&env);
            env.reset(Some(s), &mut bufs.observations).unwrap();
            (env, bufs)
        })
        .collect();
    let mut rng = StreamRng::new(5, 0);
    for _ in 0..600 {
        let a = random_actions(&mut rng, 12 * 5);
        grouped.step(&a, gbufs.view()).unwrap();
        for (g, (env, bufs)) in alone.iter_mut().enumerate() {
            env.step(&a[g * 20..(g + 1) * 20], bufs.view()).unwrap();
            assert_eq!(
                &gbufs.observations[g * 44..(g + 1) * 44],
                &bufs.observations[..]
            );
            assert_eq!(&gbufs.rewards[g * 4..(g + 1) * 4], &bufs.rewards[..]);
        }
    }
    assert!(gbufs.tracks.iter().any(|&t| t > 0));
    // A group count that does not divide the batch is an error, and nothing moved.
    assert!(matches!(
        grouped.reset_groups(&[1, 2, 3, 4, 5], &mut gbufs.observations),
        Err(Error::InvalidArgument { name: "seeds", .. })
    ));
}

#[test]
fn env_m_is_a_standalone_env_on_stream_m() {
    let model = common::model(common::train());
    let mut vec = VecEnv::new(model.clone(), 5, 9, Observation::Centralized, Some(2)).unwrap();
    let mut bufs = OwnedBuffers::for_env(&vec);
    vec.reset(Some(9), &mut bufs.observations).unwrap();
    let mut single = RadarEnv::new(model, 9, 3);
    let mut obs = vec![0.0; 11];
    let mut rng = StreamRng::new(1, 0);
    for _ in 0..200 {
        let a = random_actions(&mut rng, 25);
        vec.step(&a, bufs.view()).unwrap();
        let r = single.step(&a[15..20]).unwrap();
        single
            .write_observation(Observation::Centralized, &mut obs)
            .unwrap();
        assert_eq!(&bufs.observations[33..44], &obs[..]);
        assert_eq!(bufs.rewards[3], r.reward);
        assert_eq!(bufs.utility[3], r.metrics.utility);
        assert_eq!(bufs.n_miss[3], r.metrics.n_miss);
    }
}

#[test]
fn autoreset_follows_next_step() {
    let mut s = common::scripted(2);
    s.time.episode_slots = 4;
    let model = common::model(s);
    let mut env = VecEnv::new(model, 3, 1, Observation::Centralized, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    env.reset(Some(1), &mut bufs.observations).unwrap();
    let first_obs = bufs.observations.clone();
    let action = vec![0.5; 15];
    for k in 1..=4 {
        env.step(&action, bufs.view()).unwrap();
        assert!(bufs.truncations.iter().all(|&t| t == (k == 4)));
        assert!(bufs.resets.iter().all(|&r| !r));
        assert!(bufs.terminations.iter().all(|&t| !t));
    }
    assert!(env.envs().iter().all(|e| e.slot() == 4));
    // The next call ignores the (even absurd) action and resets.
    env.step(&[100.0; 15], bufs.view()).unwrap();
    assert!(bufs.resets.iter().all(|&r| r));
    assert!(bufs.rewards.iter().all(|&r| r == 0.0));
    assert!(bufs.truncations.iter().all(|&t| !t));
    assert!(env.envs().iter().all(|e| e.slot() == 0));
    assert_eq!(
        bufs.observations, first_obs,
        "a reset env observes zeros and λ0"
    );
    assert!(bufs.lagrange_multiplier.iter().all(|&l| l == 5000.0));
    // And the episode after that steps normally.
    env.step(&action, bufs.view()).unwrap();
    assert!(bufs.resets.iter().all(|&r| !r));
    assert!(env.envs().iter().all(|e| e.slot() == 1));
}

#[test]
fn discrete_levels_are_dwell_times() {
    let model = common::model(common::scripted(3));
    let mut a = VecEnv::new(model.clone(), 4, 5, Observation::PerTarget, Some(1)).unwrap();
    let mut b = VecEnv::new(model, 4, 5, Observation::PerTarget, Some(1)).unwrap();
    assert_eq!(a.dwell_levels().len(), 11);
    assert_eq!(a.dwell_levels()[10], 2.5);
    let (mut ba, mut bb) = (OwnedBuffers::for_env(&a), OwnedBuffers::for_env(&b));
    let mut rng = StreamRng::new(3, 0);
    for _ in 0..100 {
        let levels: Vec<i64> = (0..20).map(|_| i64::from(rng.integer_in(0, 10))).collect();
        let dwell: Vec<f64> = levels.iter().map(|&l| 0.25 * l as f64).collect();
        a.step_levels(&levels, ba.view()).unwrap();
        b.step(&dwell, bb.view()).unwrap();
        assert_eq!(ba, bb);
    }
    let mut bad = vec![0i64; 20];
    bad[13] = 11;
    let err = a.step_levels(&bad, ba.view()).unwrap_err();
    assert_eq!(
        err,
        Error::Action(ActionError::LevelOutOfRange {
            env: 2,
            track_slot: 3,
            value: 11,
            max: 10
        })
    );
    bad[13] = -1;
    assert!(a.step_levels(&bad, ba.view()).is_err());
}

#[test]
fn a_bad_row_is_an_error_and_no_env_moves() {
    let model = common::model(common::train());
    let mut env = VecEnv::new(model, 8, 3, Observation::Centralized, Some(2)).unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    env.reset(Some(3), &mut bufs.observations).unwrap();
    let mut a = vec![0.5; 40];
    a[3 * 5 + 1] = f64::NAN;
    let err = env.step(&a, bufs.view()).unwrap_err();
    assert!(err.to_string().contains("env 3, track slot 1"), "{err}");
    assert!(env.envs().iter().all(|e| e.slot() == 0));
    a[3 * 5 + 1] = -2.0;
    assert!(
        env.step(&a, bufs.view())
            .unwrap_err()
            .to_string()
            .contains("negative")
    );
    assert!(env.step(&a[..39], bufs.view()).is_err());
    let mut short = OwnedBuffers::for_env(&env);
    short.rewards.pop();
    a[3 * 5 + 1] = 0.0;
    let err = env.step(&a, short.view()).unwrap_err();
    assert!(err.to_string().contains("rewards"), "{err}");
    assert!(env.envs().iter().all(|e| e.slot() == 0));
    env.step(&a, bufs.view()).unwrap();
    assert!(env.envs().iter().all(|e| e.slot() == 1));
}

#[test]
fn bad_construction_is_an_error() {
    let model = common::model(common::train());
    assert!(VecEnv::new(model.clone(), 0, 0, Observation::Centralized, None).is_err());
    assert!(VecEnv::new(model.clone(), 4, 0, Observation::Centralized, Some(0)).is_err());
    // Limits checked before anything is allocated or spawned.
    assert!(VecEnv::new(model.clone(), usize::MAX, 0, Observation::Centralized, None).is_err());
    assert!(VecEnv::new(model, 4, 0, Observation::Centralized, Some(1000)).is_err());
}

#[test]
fn reset_some_resets_only_the_masked_envs() {
    let mut s = common::scripted(1);
    s.time.episode_slots = 3;
    let mut env = VecEnv::new(common::model(s), 3, 2, Observation::Centralized, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    env.reset(Some(2), &mut bufs.observations).unwrap();
    for _ in 0..3 {
        env.step(&[0.0; 15], bufs.view()).unwrap();
    }
    env.reset_some(&[true, false, false], &mut bufs.observations)
        .unwrap();
    assert_eq!(env.envs()[0].slot(), 0);
    env.step(&[0.0; 15], bufs.view()).unwrap();
    assert_eq!(
        bufs.resets,
        vec![false, true, true],
        "env 0 was reset already and steps; 1 and 2 autoreset now"
    );
    assert_eq!(env.envs()[0].slot(), 1);
    assert!(env.reset_some(&[true], &mut bufs.observations).is_err());
}

#[test]
fn executed_dwells_active_slots_and_scan_time_agree_with_the_other_outputs() {
    let model = common::model(common::train());
    let mut env = VecEnv::new(model, 40, 8, Observation::Centralized, Some(2)).unwrap();
    let mut bufs = OwnedBuffers::for_env(&env);
    env.reset(Some(8), &mut bufs.observations).unwrap();
    let (t0, n) = (
        env.model().scenario().time.revisit_interval_s,
        env.max_tracks(),
    );
    let mut rng = StreamRng::new(1, 0);
    let mut scaled = 0;
    for _ in 0..400 {
        let a = random_actions(&mut rng, 40 * n);
        let active_before = bufs.active.clone();
        env.step(&a, bufs.view()).unwrap();
        for i in 0..40 {
            let dwell = &bufs.executed_dwells[i * n..(i + 1) * n];
            let sum: f64 = dwell.iter().sum();
            assert!((sum / t0 - bufs.budget_fraction[i]).abs() < 1e-12);
            assert!((bufs.scan_time_s[i] - (t0 - sum).max(0.0)).abs() < 1e-12);
            let active = &bufs.active[i * n..(i + 1) * n];
            assert_eq!(active.iter().filter(|&&x| x).count() as u32, bufs.tracks[i]);
            if bufs.resets[i] {
                assert!(dwell.iter().all(|&d| d == 0.0));
                continue;
            }
            // A slot empty when the action was taken executes nothing; the rest execute the
            // request, scaled down together when it exceeds T0.
            for k in 0..n {
                let requested = a[i * n + k];
                if !active_before[i * n + k] {
                    assert_eq!(dwell[k], 0.0);
                } else if bufs.requested_fraction[i] <= 1.0 && dwell[k] != requested {
                    panic!(
                        "env {i} slot {k}: {} executed for {requested} requested",
                        dwell[k]
                    );
                }
            }
            scaled += usize::from(sum < a[i * n..(i + 1) * n].iter().sum::<f64>() - 1e-12);
        }
    }
    assert!(scaled > 0, "some requests were masked or scaled");
}
