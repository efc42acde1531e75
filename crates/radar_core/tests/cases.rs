//! The premises of the paper's Cases II–IV, checked on the simulator with a fixed dwell:
//! a fast arc target under beam misalignment costs more to track than a slow one (Case III),
//! a target in an interference region costs more than outside it (Case IV), and Case II's
//! weights rise near the asset.

mod common;

use radar_core::config::{ArcTarget, InterferenceRegion, ScriptedTarget, WeightKind};
use radar_core::env::RadarEnv;

/// Mean posterior cost of slot 0 over `slots` steps after it is confirmed, dwell 1 s.
fn mean_cost(mut env: RadarEnv, slots: usize) -> f64 {
    while env.tracks()[0].is_none() {
        env.step(&[0.0; 5]).unwrap();
    }
    let mut total = 0.0;
    for _ in 0..slots {
        env.step(&[1.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        total += env.tracks()[0].expect("the track persists").cost;
    }
    total / slots as f64
}

fn arc(rate: f64) -> RadarEnv {
    let mut s = common::scripted(0);
    s.beam_misalignment.enabled = true;
    s.arc_targets.push(ArcTarget {
        id: Some(4),
        appear_slot: 0,
        radius_m: 10_000.0,
        azimuth_rad: 1.0,
        angular_rate_radps: rate,
        azimuth_min_rad: 0.0,
        azimuth_max_rad: 3.0,
        max_age_slots: Some(100_000),
    });
    // The fast target jumps 72° per slot; let the initiation gate follow it.
    s.initiation.gate_m = 20_000.0;
    RadarEnv::new(common::model(s), 3, 0)
}

#[test]
fn fast_arc_target_costs_more_under_beam_misalignment() {
    let slow = mean_cost(arc(0.005), 400);
    let fast = mean_cost(arc(0.5), 400);
    assert!(fast > 1.5 * slow, "fast {fast} vs slow {slow}");
}

#[test]
fn interference_raises_the_cost() {
    let target = |x: f64| ScriptedTarget {
        id: None,
        appear_slot: 0,
        position_m: [x, -5000.0],
        velocity_mps: [0.0, 0.0],
        max_age_slots: None,
    };
    let mut inside = common::scripted(0);
    inside.targets.push(target(5000.0));
    inside.interference.push(InterferenceRegion {
        x_min_m: 0.0,
        x_max_m: 10_000.0,
        y_min_m: -10_000.0,
        y_max_m: 0.0,
        noise_factor: 7.0,
    });
    let mut outside = inside.clone();
    outside.targets[0] = target(-5000.0);
    let a = mean_cost(RadarEnv::new(common::model(inside), 4, 0), 300);
    let b = mean_cost(RadarEnv::new(common::model(outside), 4, 0), 300);
    // Steady-state variance grows roughly as factor^(3/4) at these SNRs: 7^0.75 ≈ 4.3.
    assert!(a > 3.0 * b && a < 7.0 * b, "inside {a} vs outside {b}");
}

#[test]
fn case_ii_weights_rise_near_the_asset() {
    let mut s = common::scripted(0);
    s.weights.kind = WeightKind::Asset;
    s.targets.push(ScriptedTarget {
        id: None,
        appear_slot: 0,
        position_m: [2500.0, -12_500.0],
        velocity_mps: [0.0, 0.0],
        max_age_slots: None,
    });
    s.targets.push(ScriptedTarget {
        id: None,
        appear_slot: 0,
        position_m: [-15_000.0, 5000.0],
        velocity_mps: [0.0, 0.0],
        max_age_slots: None,
    });
    let mut env = RadarEnv::new(common::model(s), 5, 0);
    for _ in 0..50 {
        env.step(&[1.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
    }
    let mut weights: Vec<(u32, f64)> = env
        .tracks()
        .iter()
        .flatten()
        .map(|t| (t.target_id.unwrap(), t.weight))
        .collect();
    weights.sort_by_key(|w| w.0);
    assert_eq!(weights.len(), 2);
    assert!(
        (weights[0].1 - 8.0).abs() < 0.3,
        "2.5 km from the asset: 4 + 10000/2500 = 8, got {weights:?}"
    );
    assert_eq!(weights[1].1, 1.0);
}
