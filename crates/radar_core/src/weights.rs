//! Tracking priorities `w_n` (paper, Case II, eq. `case2:weights`).

use crate::config::{WeightKind, WeightsConfig};
use crate::types::Position;

/// The weight of a track whose **estimated** position is `estimate` (m).
#[inline]
pub fn weight(cfg: &WeightsConfig, estimate: &Position) -> f64 {
    match cfg.kind {
        WeightKind::Equal => 1.0,
        WeightKind::Asset => {
            let asset = Position::new(cfg.asset_position_m[0], cfg.asset_position_m[1]);
            let d = estimate.norm().min((estimate - asset).norm());
            if d <= cfg.near_radius_m {
                cfg.max_weight
                    .min(cfg.base_weight + cfg.distance_scale_m / d)
            } else {
                cfg.far_weight
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_ii_weights() {
        let cfg = WeightsConfig {
            kind: WeightKind::Asset,
            ..WeightsConfig::default()
        };
        // 15 km from the radar and far from the asset: weight 1.
        assert_eq!(weight(&cfg, &Position::new(-15_000.0, 0.0)), 1.0);
        // 5 km from the radar: 4 + 2 = 6.
        assert!(
            (weight(
                &cfg,
                &Position::new(5000.0, 0.0).component_mul(&Position::new(-1.0, 1.0))
            ) - 6.0)
                .abs()
                < 1e-12
        );
        // 1 km from the asset: capped at 10.
        assert_eq!(weight(&cfg, &Position::new(2500.0, -9000.0)), 10.0);
        // Exactly 10 km: 4 + 1 = 5, just outside: 1.
        assert!((weight(&cfg, &Position::new(-10_000.0, 0.0)) - 5.0).abs() < 1e-12);
        assert_eq!(weight(&cfg, &Position::new(-10_000.1, 0.0)), 1.0);
        assert_eq!(
            weight(&WeightsConfig::default(), &Position::new(1.0, 1.0)),
            1.0
        );
    }
}
