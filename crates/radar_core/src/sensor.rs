//! The tracking sensor: what a dwell of `τ` seconds on a track returns (paper, "Measurement
//! Model" and "Beam Misalignment"; docs/model.md §2). Built once per scenario ([`crate::Model`])
//! and handed to every dwell, so that the measurement model is one component a study can
//! replace, apart from the track bookkeeping of [`crate::tracker::execute_dwell`].

use crate::config::{BeamMisalignmentConfig, InterferenceRegion, MeasurementConfig};
use crate::dynamics::Target;
use crate::measurement::{
    self, beam_misalignment_loss, h, interference_factor, noise_covariance, tracking_snr,
};
use crate::rng::RandomSource;
use crate::types::{Measurement, MeasurementCovariance};

/// The measurement model of tracking dwells: SNR from the dwell time and range, the beam loss
/// of pointing at the track's estimated azimuth, the interference factor at the target, and a
/// Gaussian draw with the resulting covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingSensor {
    measurement: MeasurementConfig,
    beam: BeamMisalignmentConfig,
}

impl TrackingSensor {
    /// The sensor of a scenario's measurement and beam settings.
    pub fn new(measurement: &MeasurementConfig, beam: &BeamMisalignmentConfig) -> Self {
        Self {
            measurement: *measurement,
            beam: beam.clone(),
        }
    }

    /// Whether a dwell of `dwell_s` seconds is a dwell at all (at least the shortest one the
    /// radar executes, and positive); a shorter one illuminates nothing.
    #[inline]
    pub fn dwells(&self, dwell_s: f64) -> bool {
        dwell_s >= self.measurement.min_dwell_s && dwell_s > 0.0
    }

    /// The measurement `z` of `target` and its covariance `R` from a dwell of `dwell_s`
    /// seconds pointed at `beam_azimuth` (rad, the track's estimate), with the episode's
    /// interference `regions`; `None` when the dwell is no dwell or the beam misses the target
    /// (a loss of 0, more than 90° off).
    ///
    /// Draw order: two normals (range, azimuth) when it returns a measurement, none otherwise.
    #[inline]
    pub fn measure<R: RandomSource>(
        &self,
        dwell_s: f64,
        beam_azimuth: f64,
        target: &Target,
        regions: &[InterferenceRegion],
        rng: &mut R,
    ) -> Option<(Measurement, MeasurementCovariance)> {
        if !self.dwells(dwell_s) {
            return None;
        }
        let truth = h(&target.state);
        let loss = if self.beam.enabled {
            beam_misalignment_loss(truth[1], beam_azimuth, self.beam.exponent)
        } else {
            1.0
        };
        // Written as `loss > 0` so that a NaN loss (a NaN estimate) measures nothing.
        (loss > 0.0).then(|| {
            let snr = tracking_snr(&self.measurement, dwell_s, truth[0], loss);
            let r = noise_covariance(
                &self.measurement,
                snr,
                interference_factor(regions, &target.position()),
            );
            (measurement::draw(&truth, &r, rng), r)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::StreamRng;
    use crate::types::Position;

    #[test]
    fn the_covariance_is_the_papers_closed_form() {
        let cfg = MeasurementConfig::default();
        let sensor = TrackingSensor::new(&cfg, &BeamMisalignmentConfig::default());
        let r0 = cfg.reference_range_m;
        // At the reference range and dwell, beam on target, no interference: R = diag(σ²) / SNR0.
        let target = Target::constant_velocity(1, 0, Position::new(r0, 0.0), Position::zeros(), 10);
        let mut rng = StreamRng::new(3, 0);
        let (_, r) = sensor
            .measure(cfg.reference_dwell_s, 0.0, &target, &[], &mut rng)
            .unwrap();
        assert!((r[(0, 0)] - cfg.range_noise_var_m2 / cfg.snr0).abs() < 1e-12 * r[(0, 0)]);
        assert!((r[(1, 1)] - cfg.azimuth_noise_var_rad2 / cfg.snr0).abs() < 1e-12 * r[(1, 1)]);
        // Twice the range: 16 × the variance (r⁻⁴); twice the dwell halves it.
        let far =
            Target::constant_velocity(1, 0, Position::new(2.0 * r0, 0.0), Position::zeros(), 10);
        let (_, r_far) = sensor
            .measure(2.0 * cfg.reference_dwell_s, 0.0, &far, &[], &mut rng)
            .unwrap();
        assert!((r_far[(0, 0)] / r[(0, 0)] - 8.0).abs() < 1e-9);
    }

    #[test]
    fn no_dwell_or_a_missed_beam_draws_nothing() {
        let cfg = MeasurementConfig::default();
        let beam = BeamMisalignmentConfig {
            enabled: true,
            exponent: 2.0,
        };
        let sensor = TrackingSensor::new(&cfg, &beam);
        let target =
            Target::constant_velocity(1, 0, Position::new(5000.0, 0.0), Position::zeros(), 10);
        let mut rng = StreamRng::new(3, 0);
        let mut untouched = rng.clone();
        assert!(sensor.measure(0.0, 0.0, &target, &[], &mut rng).is_none());
        assert!(sensor.measure(1.0, 3.0, &target, &[], &mut rng).is_none()); // 172° off
        assert!(sensor.measure(1.0, 0.5, &target, &[], &mut rng).is_some());
        // Nothing was drawn before the measurement, which took two normals.
        untouched.normal();
        untouched.normal();
        assert_eq!(rng.uniform(), untouched.uniform());
    }
}
