//! The single-radar environment: budget, masking, dual update, reward, observation layout,
//! initiation, deletion and error paths.

mod common;

use radar_core::env::{Observation, RadarEnv};
use radar_core::error::ActionError;
use radar_core::rng::{RandomSource, StreamRng};

const T0: f64 = 2.5;

/// Steps with zero dwell until every scripted target is tracked.
fn until_tracked(env: &mut RadarEnv, targets: usize) {
    for _ in 0..200 {
        if env.tracks().iter().flatten().count() == targets {
            return;
        }
        env.step(&[0.0; 5]).unwrap();
    }
    panic!("targets were not all confirmed");
}

#[test]
fn empty_slots_are_masked() {
    let mut env = RadarEnv::new(common::model(common::scripted(1)), 1, 0);
    let r = env.step(&[1.0; 5]).unwrap();
    assert_eq!(r.metrics.budget_fraction, 0.0);
    assert!((r.metrics.requested_fraction - 2.0).abs() < 1e-12);
    assert_eq!(r.metrics.scan_time_s, T0);
}

#[test]
fn time_never_exceeds_t0_and_over_budget_actions_are_scaled() {
    let mut env = RadarEnv::new(common::model(common::scripted(3)), 2, 0);
    until_tracked(&mut env, 3);
    let active: Vec<usize> = (0..5).filter(|&k| env.tracks()[k].is_some()).collect();
    let action = [2.0, 1.0, 3.0, 0.5, 2.5];
    let r = env.step(&action).unwrap();
    let requested: f64 = active.iter().map(|&k| action[k]).sum();
    assert!(requested > T0);
    assert!((r.metrics.budget_fraction - 1.0).abs() < 1e-12);
    assert!(r.metrics.scan_time_s.abs() < 1e-12);
    let executed = env.executed_dwells();
    for &k in &active {
        assert!((executed[k] - action[k] * T0 / requested).abs() < 1e-12);
    }
    let mut rng = StreamRng::new(5, 0);
    for _ in 0..500 {
        let a: Vec<f64> = (0..5).map(|_| rng.uniform_in(0.0, 10.0)).collect();
        let r = env.step(&a).unwrap();
        assert!(r.metrics.budget_fraction <= 1.0 + 1e-12);
        assert!(env.executed_dwells().iter().sum::<f64>() <= T0 * (1.0 + 1e-12));
        assert!(r.metrics.scan_time_s >= 0.0);
    }
}

#[test]
fn huge_finite_dwells_are_scaled_like_any_other() {
    // Their sum overflows to inf; the rule still gives each track its share of T0.
    let mut env = RadarEnv::new(common::model(common::scripted(3)), 2, 0);
    until_tracked(&mut env, 3);
    let active: Vec<usize> = (0..5).filter(|&k| env.tracks()[k].is_some()).collect();
    let mut action = [f64::MAX; 5];
    action[active[0]] = f64::MAX / 2.0;
    let r = env.step(&action).unwrap();
    assert!((r.metrics.budget_fraction - 1.0).abs() < 1e-12);
    let executed = env.executed_dwells();
    let shares = 0.5 + (active.len() - 1) as f64;
    assert!((executed[active[0]] - 0.5 * T0 / shares).abs() < 1e-12);
    for &k in &active[1..] {
        assert!((executed[k] - T0 / shares).abs() < 1e-12);
    }
}

#[test]
fn dual_update_sign_and_reward() {
    let mut env = RadarEnv::new(common::model(common::scripted(2)), 3, 0);
    until_tracked(&mut env, 2);
    let mut obs = vec![0.0; 11];
    for action in [
        [1.25, 1.25, 0.0, 0.0, 0.0],
        [0.5, 0.25, 0.0, 0.0, 0.0],
        [0.0; 5],
    ] {
        let lambda = env.lagrange_multiplier();
        let r = env.step(&action).unwrap();
        let f = r.metrics.budget_fraction;
        assert_eq!(r.metrics.lagrange_multiplier, lambda);
        let expected = (lambda + 5000.0 * (f - 0.9)).max(0.0);
        assert!((env.lagrange_multiplier() - expected).abs() < 1e-9);
        env.write_observation(Observation::Centralized, &mut obs)
            .unwrap();
        assert_eq!(obs[10], env.lagrange_multiplier());
        let penalty = lambda * (f - 0.9);
        assert!((r.reward - (r.metrics.utility - penalty)).abs() < 1e-9 * r.reward.abs().max(1.0));
        let u = -r.metrics.tracking_cost - 3e4 * f64::from(r.metrics.n_miss);
        assert!((r.metrics.utility - u).abs() < 1e-9 * u.abs().max(1.0));
    }
    // Over budget raises λ, under budget lowers it.
    let before = env.lagrange_multiplier();
    env.step(&[2.5, 2.5, 0.0, 0.0, 0.0]).unwrap();
    assert!(env.lagrange_multiplier() > before);
}

#[test]
fn observation_layout() {
    let mut env = RadarEnv::new(common::model(common::scripted(2)), 4, 0);
    until_tracked(&mut env, 2);
    env.step(&[0.7, 0.3, 1.0, 0.0, 0.0]).unwrap();
    let mut ddpg = vec![0.0; 11];
    env.write_observation(Observation::Centralized, &mut ddpg)
        .unwrap();
    for k in 0..5 {
        match env.tracks()[k] {
            Some(t) => {
                assert_eq!(ddpg[k], t.weight * t.cost);
                assert_eq!(ddpg[5 + k], env.executed_dwells()[k]);
            }
            None => assert_eq!((ddpg[k], ddpg[5 + k]), (0.0, 0.0)),
        }
    }
    assert_eq!(ddpg[5 + 2], 0.0, "slot 2 is empty: its dwell was masked");
    let mut rows = vec![0.0; 60];
    env.write_observation(Observation::PerTarget, &mut rows)
        .unwrap();
    for k in 0..5 {
        assert_eq!(rows[k * 12], ddpg[k]);
        assert_eq!(&rows[k * 12 + 1..(k + 1) * 12], &ddpg[..]);
    }
}

#[test]
fn observation_segments_declare_the_layout_the_writer_fills() {
    // The positions `observation_layout` checks by hand are the declared segments.
    let named = |kind: Observation| {
        kind.segments(5)
            .iter()
            .map(|s| (s.name, s.start, s.len))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        named(Observation::Centralized),
        [
            ("weighted_cost", 0, 5),
            ("dwell_s", 5, 5),
            ("multiplier", 10, 1)
        ]
    );
    assert_eq!(
        named(Observation::PerTarget),
        [
            ("own_weighted_cost", 0, 1),
            ("weighted_cost", 1, 5),
            ("dwell_s", 6, 5),
            ("multiplier", 11, 1)
        ]
    );
    for kind in [Observation::Centralized, Observation::PerTarget] {
        for n in [1, 5, 9] {
            let segments = kind.segments(n);
            let mut end = 0;
            for s in &segments {
                assert_eq!(s.start, end, "{kind:?} n={n}: {} leaves a gap", s.name);
                end = s.range().end;
            }
            assert_eq!(*kind.shape(n).last().unwrap(), end);
        }
    }
}

#[test]
fn confirmation_initiation_time_and_n_miss() {
    let mut env = RadarEnv::new(common::model(common::scripted(1)), 5, 0);
    assert_eq!(env.targets().len(), 1);
    let mut confirmed_at = None;
    for slot in 0..20 {
        let r = env.step(&[0.0; 5]).unwrap();
        if r.metrics.confirmations == 1 {
            let c = env.confirmations()[0];
            assert_eq!(c.track_slot, 0);
            assert_eq!(c.target_id, Some(1));
            assert_eq!(c.initiation_slots, Some(slot));
            assert_eq!(r.metrics.n_miss, 0);
            let t = env.tracks()[0].unwrap();
            assert_eq!(t.cost, 2e4);
            confirmed_at = Some(slot);
            break;
        }
        assert_eq!(r.metrics.n_miss, 1);
    }
    // With the whole slot scanning, a 5 km target has Pd 0.99: VVV in slots 0–2.
    assert!(confirmed_at.unwrap() >= 2);
    let mut obs = vec![0.0; 11];
    env.write_observation(Observation::Centralized, &mut obs)
        .unwrap();
    assert_eq!(
        (obs[0], obs[5]),
        (2e4, 0.0),
        "a new track shows trace(E P0 Eᵀ) and dwell 0"
    );
}

#[test]
fn tracks_are_deleted_with_their_target() {
    let mut s = common::scripted(1);
    s.targets[0].max_age_slots = Some(30);
    let mut env = RadarEnv::new(common::model(s), 6, 0);
    until_tracked(&mut env, 1);
    let mut obs = vec![0.0; 11];
    while !env.targets().is_empty() {
        env.step(&[1.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    }
    assert_eq!(env.slot(), 31);
    assert!(env.tracks().iter().all(Option::is_none));
    env.write_observation(Observation::Centralized, &mut obs)
        .unwrap();
    assert!(obs[..10].iter().all(|&v| v == 0.0));
}

#[test]
fn fcfs_queue_waits_for_a_free_slot() {
    let mut s = common::scripted(4);
    s.tracker.max_tracks = 2;
    let mut env = RadarEnv::new(common::model(s), 7, 0);
    // Dwells on both slots, so that the tracks are held (an unmeasured track is lost).
    for _ in 0..30 {
        let r = env.step(&[0.5, 0.5]).unwrap();
        assert!(r.metrics.tracks <= 2);
    }
    assert_eq!(env.tracks().iter().flatten().count(), 2);
    assert_eq!(
        env.metrics().n_miss,
        2,
        "two confirmed targets wait for a slot and count as missed"
    );
    assert!(env.buffers().iter().any(|b| b.queue_ticket.is_some()));
}

#[test]
fn bad_actions_are_errors_and_change_nothing() {
    let mut env = RadarEnv::new(common::model(common::scripted(2)), 8, 0);
    until_tracked(&mut env, 2);
    let mut twin = env.clone();
    assert_eq!(
        env.step(&[0.0; 4]),
        Err(ActionError::WrongLength {
            expected: 5,
            got: 4
        })
    );
    assert!(matches!(
        env.step(&[f64::NAN, 0.0, 0.0, 0.0, 0.0]),
        Err(ActionError::NonFinite { track_slot: 0, .. })
    ));
    assert!(matches!(
        env.step(&[0.0, f64::INFINITY, 0.0, 0.0, 0.0]),
        Err(ActionError::NonFinite { track_slot: 1, .. })
    ));
    assert!(matches!(
        env.step(&[0.0, 0.0, -0.1, 0.0, 0.0]),
        Err(ActionError::Negative { track_slot: 2, .. })
    ));
    let a = env.step(&[1.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
    let b = twin.step(&[1.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(a, b);
    assert_eq!(env.tracks(), twin.tracks());
}

#[test]
fn reset_with_a_seed_reproduces_the_episode() {
    let model = common::model(common::train());
    let mut env = RadarEnv::new(model, 9, 3);
    let run = |env: &mut RadarEnv| -> Vec<f64> {
        (0..300)
            .map(|_| env.step(&[0.5; 5]).unwrap().reward)
            .collect()
    };
    env.reset(Some(42));
    let first = run(&mut env);
    env.reset(Some(42));
    assert_eq!(run(&mut env), first);
    env.reset(Some(43));
    assert_ne!(run(&mut env), first);
    env.reset(None);
    assert_ne!(run(&mut env), first, "None continues the stream");
}

#[test]
fn train_scenario_starts_with_one_to_five_targets() {
    let model = common::model(common::train());
    let mut env = RadarEnv::new(model, 10, 0);
    let mut counts = [0; 6];
    for seed in 0..400 {
        env.reset(Some(seed));
        let n = env.targets().len();
        assert!((1..=6).contains(&n), "{n}");
        counts[n.min(5)] += 1;
    }
    assert!(counts[1..=5].iter().all(|&c| c > 40), "{counts:?}");
}

#[test]
fn truncation_at_episode_end() {
    let mut s = common::scripted(1);
    s.time.episode_slots = 7;
    let mut env = RadarEnv::new(common::model(s), 11, 0);
    for k in 1..=7 {
        let r = env.step(&[0.0; 5]).unwrap();
        assert_eq!(r.truncated, k == 7);
        assert!(!r.terminated);
    }
}

#[test]
fn observation_buffer_of_the_wrong_length_is_an_error() {
    let env = RadarEnv::new(common::model(common::scripted(1)), 12, 0);
    let mut short = vec![0.0; 10];
    assert!(
        env.write_observation(Observation::Centralized, &mut short)
            .is_err()
    );
    let mut rows = vec![0.0; 60];
    assert!(
        env.write_observation(Observation::PerTarget, &mut rows)
            .is_ok()
    );
    assert!(
        env.write_observation(Observation::Centralized, &mut rows)
            .is_err()
    );
}

#[test]
fn a_randomised_episode_weighs_and_measures_with_its_own_features() {
    use radar_core::config::WeightKind;
    use radar_core::weights::weight;

    let model = common::model(common::randomized(1.0));
    let mut env = RadarEnv::new(model.clone(), 3, 0);
    let mut twin = RadarEnv::new(model, 3, 0);
    let mut drawn = Vec::new();
    for episode in 0..4 {
        assert_eq!(
            env.weights(),
            twin.weights(),
            "the same stream draws the same features"
        );
        assert_eq!(env.weights().kind, WeightKind::Asset);
        assert!(!env.interference().is_empty() && env.interference().len() <= 2);
        assert!(
            env.scenario().interference.is_empty(),
            "the scenario itself is unchanged"
        );
        drawn.push(env.weights().asset_position_m);
        for _ in 0..60 {
            env.step(&[0.5; 5]).unwrap();
            twin.step(&[0.5; 5]).unwrap();
        }
        // Every track is weighed by the episode's rule at its estimate.
        for track in env.tracks().iter().flatten() {
            assert_eq!(
                track.weight,
                weight(env.weights(), &track.filter.position()),
                "episode {episode}"
            );
        }
        env.reset(None);
        twin.reset(None);
    }
    drawn.dedup();
    assert_eq!(drawn.len(), 4, "each episode draws its own asset");
}

#[test]
fn without_randomisation_the_features_are_the_scenarios() {
    let mut s = common::train();
    s.weights.kind = radar_core::config::WeightKind::Asset;
    let env = RadarEnv::new(common::model(s.clone()), 3, 0);
    assert_eq!(env.weights(), &s.weights);
    assert_eq!(env.interference(), s.interference.as_slice());
}
