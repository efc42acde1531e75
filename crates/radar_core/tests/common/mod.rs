//! Scenarios shared by the integration tests.
#![allow(dead_code)]

use std::sync::Arc;

use radar_core::config::{Scenario, ScriptedTarget};
use radar_core::env::Model;

/// The train scenario of docs/model.md: spawn model, 2000-slot episodes, 1–5 initial targets.
pub fn train() -> Scenario {
    let mut s = Scenario::default();
    s.spawn.initial_targets_min = 1;
    s.spawn.initial_targets_max = 5;
    s
}

/// `count` scripted targets at 5–9 km from slot 0, no random spawns, no false alarms.
pub fn scripted(count: usize) -> Scenario {
    let mut s = Scenario::default();
    s.spawn.enabled = false;
    s.scan.false_alarm_probability = 0.0;
    for k in 0..count {
        let angle = k as f64 * 1.1;
        let range = 5000.0 + 1000.0 * k as f64;
        s.targets.push(ScriptedTarget {
            id: None,
            appear_slot: 0,
            position_m: [range * angle.cos(), range * angle.sin()],
            velocity_mps: [1.0, -0.5],
            max_age_slots: None,
        });
    }
    s
}

pub fn model(s: Scenario) -> Arc<Model> {
    Model::new(s).expect("valid scenario")
}

/// The train scenario with both features of `[randomize]` drawn with probability `p`.
pub fn randomized(p: f64) -> Scenario {
    let mut s = train();
    s.randomize.asset_weights_probability = p;
    s.randomize.interference_probability = p;
    s
}
