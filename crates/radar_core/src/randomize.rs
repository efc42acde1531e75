//! Per-episode features drawn at reset (`[randomize]`, docs/model.md §9): the weights rule and
//! the interference regions an episode runs with, when the scenario randomises them.
//!
//! An env keeps the drawn [`Features`] for its episode and reads its weights and regions from
//! them; a feature not drawn is the scenario's, so a scenario without `[randomize]` draws
//! nothing and steps exactly as before.

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::config::{InterferenceRegion, Scenario, WeightKind, WeightsConfig};
use crate::rng::RandomSource;

/// The features of one episode that differ from the scenario's (`None`: the scenario's).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Features {
    /// The episode's weights rule.
    pub weights: Option<WeightsConfig>,
    /// The episode's interference regions.
    pub interference: Option<Vec<InterferenceRegion>>,
}

impl Features {
    /// Whether every feature is the scenario's.
    pub fn is_scenario(&self) -> bool {
        self.weights.is_none() && self.interference.is_none()
    }

    /// The weights rule in force: the drawn one, else the scenario's.
    pub fn weights<'a>(&'a self, scenario: &'a Scenario) -> &'a WeightsConfig {
        self.weights.as_ref().unwrap_or(&scenario.weights)
    }

    /// The interference regions in force: the drawn ones, else the scenario's.
    pub fn interference<'a>(&'a self, scenario: &'a Scenario) -> &'a [InterferenceRegion] {
        self.interference
            .as_deref()
            .unwrap_or(&scenario.interference)
    }

    /// Draws an episode's features.
    ///
    /// Draw order: if `asset_weights_probability > 0`, one uniform (asset weights or not) and,
    /// for asset weights, two more (the asset's range on the spawn annulus, its azimuth); then,
    /// if `interference_probability > 0`, one uniform (regions or not) and, with regions, the
    /// count (one uniform, only if `interference_regions_max > 1`) and five uniforms per region
    /// (its centre's range, uniform over the disc of radius `spawn.range_max_m`, and azimuth,
    /// its two sides, its noise factor).
    pub fn draw<R: RandomSource>(scenario: &Scenario, rng: &mut R) -> Self {
        let r = &scenario.randomize;
        let spawn = &scenario.spawn;
        let mut features = Self::default();
        if r.asset_weights_probability > 0.0 && rng.uniform() < r.asset_weights_probability {
            let range = rng.uniform_in(spawn.range_min_m, spawn.range_max_m);
            let azimuth = rng.uniform_in(0.0, TAU);
            features.weights = Some(WeightsConfig {
                kind: WeightKind::Asset,
                asset_position_m: [range * azimuth.cos(), range * azimuth.sin()],
                ..scenario.weights.clone()
            });
        }
        if r.interference_probability > 0.0 && rng.uniform() < r.interference_probability {
            let count = if r.interference_regions_max > 1 {
                rng.integer_in(1, r.interference_regions_max)
            } else {
                1
            };
            let regions = (0..count)
                .map(|_| {
                    // sqrt: uniform over the disc's area, not crowded at the radar.
                    let range = spawn.range_max_m * rng.uniform().sqrt();
                    let azimuth = rng.uniform_in(0.0, TAU);
                    let width =
                        rng.uniform_in(r.interference_side_min_m, r.interference_side_max_m);
                    let height =
                        rng.uniform_in(r.interference_side_min_m, r.interference_side_max_m);
                    let (x, y) = (range * azimuth.cos(), range * azimuth.sin());
                    InterferenceRegion {
                        x_min_m: x - width / 2.0,
                        x_max_m: x + width / 2.0,
                        y_min_m: y - height / 2.0,
                        y_max_m: y + height / 2.0,
                        noise_factor: rng.uniform_in(r.noise_factor_min, r.noise_factor_max),
                    }
                })
                .collect();
            features.interference = Some(regions);
        }
        features
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RandomizeConfig;
    use crate::rng::{ReplaySource, StreamRng};

    fn randomized(asset: f64, interference: f64) -> Scenario {
        Scenario {
            randomize: RandomizeConfig {
                asset_weights_probability: asset,
                interference_probability: interference,
                ..RandomizeConfig::default()
            },
            ..Scenario::default()
        }
    }

    #[test]
    fn nothing_is_drawn_without_randomisation() {
        let mut rng = ReplaySource::new(vec![], vec![]);
        let f = Features::draw(&Scenario::default(), &mut rng);
        assert!(f.is_scenario());
        assert_eq!(rng.consumed(), (0, 0));
    }

    #[test]
    fn the_draws_follow_the_documented_order() {
        let s = randomized(0.5, 0.5);
        // asset: yes (0.1 < 0.5), range 5 km + 0.5 × 10 km, azimuth π/2; regions: yes, count
        // 1 + floor(0.75 × 2) = 2, then five draws per region.
        let u = vec![
            0.1,
            0.5,
            0.25,
            0.2,
            0.75,
            0.25,
            0.0,
            0.0,
            1.0 - 1e-12,
            0.5,
            0.0,
            0.5,
            0.5,
            0.5,
            1.0,
        ];
        let mut rng = ReplaySource::new(u, vec![]);
        let f = Features::draw(&s, &mut rng);
        let w = f.weights.as_ref().unwrap();
        assert_eq!(w.kind, WeightKind::Asset);
        assert!(
            (w.asset_position_m[0]).abs() < 1e-9 && (w.asset_position_m[1] - 10_000.0).abs() < 1e-9
        );
        assert_eq!(w.max_weight, s.weights.max_weight);
        let regions = f.interference.as_ref().unwrap();
        assert_eq!(regions.len(), 2);
        // Region 1: range 15 km × sqrt(0.25), azimuth 0, sides 5 km and ~10 km, factor 6.
        let g = &regions[0];
        assert!((g.x_min_m - 5000.0).abs() < 1e-6 && (g.x_max_m - 10_000.0).abs() < 1e-6);
        assert!(
            (g.y_max_m - g.y_min_m - 10_000.0).abs() < 1e-6 && (g.noise_factor - 6.0).abs() < 1e-9
        );
        assert_eq!(rng.consumed(), (15, 0));
        assert!(!rng.exhausted());
        // Both "no": one uniform each, and the scenario's features.
        let mut rng = ReplaySource::new(vec![0.9, 0.9], vec![]);
        assert!(Features::draw(&s, &mut rng).is_scenario());
        assert_eq!(rng.consumed(), (2, 0));
    }

    #[test]
    fn drawn_features_respect_their_bounds_and_rates() {
        let s = randomized(0.3, 0.6);
        let r = &s.randomize;
        let mut rng = StreamRng::new(7, 0);
        let (mut assets, mut interfered, n) = (0_u32, 0_u32, 20_000_u32);
        for _ in 0..n {
            let f = Features::draw(&s, &mut rng);
            if let Some(w) = &f.weights {
                assets += 1;
                let range = w.asset_position_m[0].hypot(w.asset_position_m[1]);
                assert!((s.spawn.range_min_m..=s.spawn.range_max_m).contains(&range));
            }
            if let Some(regions) = &f.interference {
                interfered += 1;
                assert!((1..=r.interference_regions_max as usize).contains(&regions.len()));
                for g in regions {
                    let (w, h) = (g.x_max_m - g.x_min_m, g.y_max_m - g.y_min_m);
                    // (edges ± side/2 round: a micrometre of slack)
                    let sides = r.interference_side_min_m - 1e-6..=r.interference_side_max_m + 1e-6;
                    assert!(sides.contains(&w) && sides.contains(&h));
                    assert!((r.noise_factor_min..=r.noise_factor_max).contains(&g.noise_factor));
                    let centre = g
                        .x_min_m
                        .midpoint(g.x_max_m)
                        .hypot(g.y_min_m.midpoint(g.y_max_m));
                    assert!(centre <= s.spawn.range_max_m + 1e-9);
                }
            }
        }
        // Binomial rates within 5 standard deviations.
        for (count, p) in [(assets, 0.3), (interfered, 0.6)] {
            let sd = (f64::from(n) * p * (1.0 - p)).sqrt();
            assert!(
                (f64::from(count) - f64::from(n) * p).abs() < 5.0 * sd,
                "{count} of {n} at p = {p}"
            );
        }
    }
}
