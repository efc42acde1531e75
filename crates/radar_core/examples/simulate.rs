//! Runs the paper's baselines on a scenario and prints their metrics.
//!
//! `cargo run --release -p radar_core --example simulate -- [SCENARIO.toml] [EPISODES] [SLOTS]`
//!
//! Without a file it runs the train scenario of docs/model.md (spawn model, 1–5 initial targets).
#![allow(clippy::print_stdout)] // a command-line program: printing is its job

use radar_core::baselines::{Baseline, allocate_batch};
use radar_core::config::Scenario;
use radar_core::env::{Model, Observation};
use radar_core::vec_env::{OwnedBuffers, VecEnv};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut scenario = match args.first() {
        Some(path)
            if std::path::Path::new(path)
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("toml")) =>
        {
            Scenario::from_path(path)?
        }
        _ => {
            let mut s = Scenario {
                name: "train".into(),
                ..Scenario::default()
            };
            s.spawn.initial_targets_min = 1;
            s.spawn.initial_targets_max = 5;
            s
        }
    };
    let numbers: Vec<u32> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let episodes = *numbers.first().unwrap_or(&64) as usize;
    if let Some(&slots) = numbers.get(1) {
        scenario.time.episode_slots = slots;
    }
    let slots = scenario.time.episode_slots as usize;
    let model = Model::new(scenario)?;
    println!(
        "scenario `{}`: {episodes} episodes of {slots} slots, track fraction 0.9",
        model.scenario().name
    );
    println!(
        "| policy | utility / slot | weighted cost / slot (m²) | N_miss / slot | budget fraction | mean T_init (slots) |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, baseline) in [
        ("EA", Baseline::Equal),
        ("DA", Baseline::Distance),
        ("OA", Baseline::Optimization),
    ] {
        let mut env = VecEnv::new(model.clone(), episodes, 1, Observation::Centralized, None)?;
        let mut bufs = OwnedBuffers::for_env(&env);
        env.reset(Some(1), &mut bufs.observations)?;
        let mut dwell = vec![0.0; episodes * env.max_tracks()];
        let (mut utility, mut cost, mut miss, mut budget) = (0.0, 0.0, 0.0, 0.0);
        let (mut init_sum, mut init_count) = (0i64, 0i64);
        for _ in 0..slots {
            allocate_batch(&env, baseline, &[0.9], &mut dwell)?;
            env.step(&dwell, bufs.view())?;
            utility += bufs.utility.iter().sum::<f64>();
            cost += bufs.tracking_cost.iter().sum::<f64>();
            miss += bufs.n_miss.iter().map(|&m| f64::from(m)).sum::<f64>();
            budget += bufs.budget_fraction.iter().sum::<f64>();
            for &t in bufs.confirmed_initiation_slots.iter().filter(|&&t| t >= 0) {
                init_sum += t;
                init_count += 1;
            }
        }
        let per = (slots * episodes) as f64;
        let t_init = if init_count > 0 {
            init_sum as f64 / init_count as f64
        } else {
            f64::NAN
        };
        println!(
            "| {name} | {:.4e} | {:.4e} | {:.4} | {:.4} | {t_init:.2} |",
            utility / per,
            cost / per,
            miss / per,
            budget / per
        );
    }
    Ok(())
}
