//! Property tests: random valid scenarios and random (often absurd) actions over long
//! episodes never panic and give finite outputs; arbitrary TOML never panics the loader.

use proptest::prelude::*;
use radar_core::config::{ArcTarget, InterferenceRegion, Scenario, ScriptedTarget, WeightKind};
use radar_core::env::{Model, Observation, RadarEnv};
use radar_core::rng::{RandomSource, StreamRng};

fn scenario_strategy() -> impl Strategy<Value = Scenario> {
    (
        1u32..8,
        (1u32..4, 0u32..3),
        0.0f64..0.5,
        (0u32..6, any::<bool>(), any::<bool>(), any::<bool>()),
        (0.5f64..5.0, 0u32..3, 0.0f64..1.0),
    )
        .prop_map(
            |(
                tracks,
                (m, extra),
                spawn_p,
                (initial, beam, asset, interference),
                (t0, scripted, fa),
            )| {
                let mut s = Scenario::default();
                s.time.revisit_interval_s = t0;
                s.time.episode_slots = 400;
                s.tracker.max_tracks = tracks;
                s.initiation.m = m;
                s.initiation.n = m + extra;
                s.spawn.probability = spawn_p;
                s.spawn.interval_slots = 10;
                s.spawn.initial_targets_max = initial;
                s.scan.false_alarm_probability = fa;
                s.beam_misalignment.enabled = beam;
                if asset {
                    s.weights.kind = WeightKind::Asset;
                }
                if interference {
                    s.interference.push(InterferenceRegion {
                        x_min_m: 0.0,
                        x_max_m: 1e4,
                        y_min_m: -1e4,
                        y_max_m: 0.0,
                        noise_factor: 7.0,
                    });
                }
                for k in 0..scripted {
                    s.targets.push(ScriptedTarget {
                        id: None,
                        appear_slot: 3 * k,
                        position_m: [300.0 + 4000.0 * f64::from(k), -200.0],
                        velocity_mps: [30.0, 5.0],
                        max_age_slots: Some(150),
                    });
                }
                s.arc_targets.push(ArcTarget {
                    id: Some(99),
                    appear_slot: 0,
                    radius_m: 10_000.0,
                    azimuth_rad: 0.3,
                    angular_rate_radps: 0.5,
                    azimuth_min_rad: 0.0,
                    azimuth_max_rad: 2.0,
                    max_age_slots: None,
                });
                s
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn long_episodes_stay_finite(s in scenario_strategy(), seed in any::<u64>(), scale in prop_oneof![Just(0.0), Just(1.0), Just(1e3), Just(1e12)]) {
        let model = Model::new(s).unwrap();
        let n = model.scenario().max_tracks();
        let t0 = model.scenario().time.revisit_interval_s;
        let mut env = RadarEnv::new(model, seed, 0);
        let mut rng = StreamRng::new(seed, 1);
        let mut obs = vec![0.0; n * (2 * n + 2)];
        for _ in 0..400 {
            let a: Vec<f64> = (0..n).map(|_| if rng.uniform() < 0.2 { 0.0 } else { scale * rng.uniform() }).collect();
            let r = env.step(&a).unwrap();
            prop_assert!(r.reward.is_finite());
            prop_assert!(r.metrics.utility.is_finite() && r.metrics.tracking_cost.is_finite());
            prop_assert!(r.metrics.budget_fraction <= 1.0 + 1e-12);
            prop_assert!(env.executed_dwells().iter().all(|d| d.is_finite() && *d >= 0.0 && *d <= t0 * (1.0 + 1e-12)));
            env.write_observation(Observation::PerTarget, &mut obs).unwrap();
            prop_assert!(obs.iter().all(|v| v.is_finite()));
            for t in env.tracks().iter().flatten() {
                prop_assert!(t.filter.p.iter().all(|v| v.is_finite()));
                prop_assert!(t.filter.p == t.filter.p.transpose());
            }
        }
    }

    #[test]
    fn arbitrary_toml_never_panics(text in "\\PC{0,200}") {
        let _ = Scenario::from_toml_str(&text);
    }

    #[test]
    fn numeric_fields_out_of_range_are_errors(value in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), Just(0.0)]) {
        let text = format!("[time]\nrevisit_interval_s = {value:?}\n").replace("NaN", "nan");
        prop_assert!(Scenario::from_toml_str(&text).is_err());
    }
}
