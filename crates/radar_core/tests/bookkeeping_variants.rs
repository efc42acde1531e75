//! The step under every combination of the two bookkeeping rules (`scan.drop_tracked`,
//! `tracker.deletion`), pinned: the Python rollout hash covers the default (truth, truth) only.
//! The digests were taken before the rules became `bookkeeping` components and did not move;
//! they were re-pinned once, when the case calibration moved SNR0's default to 2.492 (2026-12-24).

mod common;

use radar_core::baselines::{Baseline, allocate};
use radar_core::config::{Deletion, DropTracked};
use radar_core::env::RadarEnv;

/// FNV-1a over the bits of every step's reward, `N_miss`, track count and tracking cost.
fn digest(drop: DropTracked, deletion: Deletion) -> u64 {
    let mut s = common::train();
    s.scan.drop_tracked = drop;
    s.tracker.deletion = deletion;
    s.scan.false_alarm_probability = 0.05; // false tracks, for the deletion rules to end
    // Targets that leave within an episode (by age), and a deletion range beyond the exit
    // range: a track outlives its vanished target by its missed dwells.
    s.spawn.max_age_slots = 300;
    s.tracker.deletion_range_m = 2.0 * s.spawn.exit_range_m;
    let mut env = RadarEnv::new(common::model(s), 11, 2);
    let mut action = vec![0.0; env.scenario().max_tracks()];
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bits: u64| {
        for b in bits.to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for _ in 0..3000 {
        allocate(&env, Baseline::Distance, 0.6, &mut action).unwrap();
        let out = env.step(&action).unwrap();
        eat(out.reward.to_bits());
        eat(u64::from(out.metrics.n_miss));
        eat(u64::from(out.metrics.tracks));
        eat(out.metrics.tracking_cost.to_bits());
        if out.truncated {
            env.reset(None);
        }
    }
    h
}

#[test]
fn every_bookkeeping_variant_steps_as_pinned() {
    let got = [
        digest(DropTracked::Truth, Deletion::Truth),
        digest(DropTracked::Truth, Deletion::MissedDwells),
        digest(DropTracked::Gate, Deletion::Truth),
        digest(DropTracked::Gate, Deletion::MissedDwells),
    ];
    let distinct: std::collections::HashSet<_> = got.iter().collect();
    assert_eq!(distinct.len(), 4, "each rule changes the rollout");
    assert_eq!(got, PINNED);
}

const PINNED: [u64; 4] = [
    0x1e06_c422_6afd_97fb,
    0x5009_9bc7_cf93_76fa,
    0x5b76_b977_be26_214a,
    0xd8d5_f07e_badd_bc26,
];
