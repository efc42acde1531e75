//! The tracking sensor: what a dwell of `τ` seconds on a track returns (paper, "Measurement
//! Model" and "Beam Misalignment"; docs/model.md §2). Built once per scenario ([`crate::Model`])
//! and handed to every dwell, so that the measurement model is one component a study can
//! replace, apart from the track bookkeeping of [`crate::tracker::execute_dwell`].

use crate::config::{BeamMisalignmentConfig, InterferenceRegion, MeasurementConfig};
use crate::dynamics::Target;
use crate::measurement::{
    self, beam_misalignment_loss, h, interference_factor, noise_covariance, tracking_snr,
    wrap_angle,
};
use crate::rng::RandomSource;
use crate::types::{Measurement, MeasurementCovariance, Position};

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

/// The region a tracking dwell looks into: an azimuth sector around its beam's pointing (one
/// beam, or as many adjacent beam positions as cover the track's gate) and a range window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwellCell {
    /// Pointing azimuth (rad): the dwelled track's predicted azimuth.
    pub azimuth_rad: f64,
    /// Half the sector's width (rad).
    pub half_width_rad: f64,
    /// Near edge of the range window (m, at least 0).
    pub range_min_m: f64,
    /// Far edge of the range window (m).
    pub range_max_m: f64,
}

impl DwellCell {
    /// Whether range and azimuth `z` lie inside the cell (edges included).
    #[inline]
    pub fn contains(&self, z: &Measurement) -> bool {
        (self.range_min_m..=self.range_max_m).contains(&z[0])
            && wrap_angle(z[1] - self.azimuth_rad).abs() <= self.half_width_rad
    }

    /// Its extent in measurement space (m·rad).
    #[inline]
    pub fn volume(&self) -> f64 {
        (self.range_max_m - self.range_min_m) * 2.0 * self.half_width_rad
    }
}

/// One return of a dwell that sees every target in its cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Return {
    /// Measured range and azimuth (m, rad).
    pub z: Measurement,
    /// The covariance the radar gives it.
    pub r: MeasurementCovariance,
    /// The target that caused it; `None` for a false alarm.
    pub target_id: Option<u32>,
}

/// The odds of a dwell's returns when it sees every target in its cell (`[association]`,
/// docs/model.md §11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellReturns {
    /// Probability that a target inside the cell is detected.
    pub detection_probability: f64,
    /// Clutter density: expected false alarms per m·rad of the cell.
    pub clutter_density: f64,
}

impl TrackingSensor {
    /// The covariance a dwell of `dwell_s` seconds expects for a return from `position`
    /// (m; the track's prediction): its SNR on the beam's axis at that range, and the
    /// interference factor there.
    #[inline]
    pub fn expected_covariance(
        &self,
        dwell_s: f64,
        position: &Position,
        regions: &[InterferenceRegion],
    ) -> MeasurementCovariance {
        let snr = tracking_snr(&self.measurement, dwell_s, position.norm(), 1.0);
        noise_covariance(
            &self.measurement,
            snr,
            interference_factor(regions, position),
        )
    }

    /// The returns of a dwell of `dwell_s` seconds into `cell`, appended to `out` (cleared
    /// first): each of `targets` inside the cell is detected with probability
    /// `odds.detection_probability` and measured as [`Self::measure`] would, with its own SNR
    /// (its range, its beam loss off the cell's azimuth, its interference factor); then a
    /// Poisson number of false alarms of mean `odds.clutter_density` × the cell's volume,
    /// uniform over the cell, each given `false_alarm_r` (the covariance the dwell expected:
    /// the radar cannot tell a false alarm from its track's return). Nothing for a dwell that
    /// is no dwell.
    ///
    /// Draw order: for each target inside the cell, in slice order, one uniform when the
    /// detection probability is below 1 and two normals (range, azimuth) when detected; then
    /// one uniform for the number of false alarms when their mean is above 0, and two uniforms
    /// (range, azimuth) per false alarm.
    #[allow(clippy::too_many_arguments)]
    pub fn illuminate<R: RandomSource>(
        &self,
        dwell_s: f64,
        cell: &DwellCell,
        targets: &[Target],
        regions: &[InterferenceRegion],
        odds: &CellReturns,
        false_alarm_r: &MeasurementCovariance,
        rng: &mut R,
        out: &mut Vec<Return>,
    ) {
        out.clear();
        if !self.dwells(dwell_s) {
            return;
        }
        for target in targets {
            let truth = h(&target.state);
            if !cell.contains(&truth) {
                continue;
            }
            if odds.detection_probability < 1.0 && rng.uniform() >= odds.detection_probability {
                continue;
            }
            if let Some((z, r)) = self.measure(dwell_s, cell.azimuth_rad, target, regions, rng) {
                out.push(Return {
                    z,
                    r,
                    target_id: Some(target.id),
                });
            }
        }
        let mean = odds.clutter_density * cell.volume();
        if mean > 0.0 {
            for _ in 0..poisson(mean, rng.uniform()) {
                let range = rng.uniform_in(cell.range_min_m, cell.range_max_m);
                let azimuth = wrap_angle(
                    cell.azimuth_rad + rng.uniform_in(-cell.half_width_rad, cell.half_width_rad),
                );
                out.push(Return {
                    z: Measurement::new(range, azimuth),
                    r: *false_alarm_r,
                    target_id: None,
                });
            }
        }
    }
}

/// Most false alarms one dwell returns: a bound no physical mean comes near (a 10 km window
/// of 15 m cells, one beam wide, at `P_fa = 0.5` expects 333), so that a damaged setting
/// cannot loop.
const MAX_FALSE_ALARMS: u32 = 1000;

/// The Poisson(`mean`) quantile of `u` ∈ [0, 1), by inversion (one uniform per count, so the
/// draw order does not depend on the count).
fn poisson(mean: f64, u: f64) -> u32 {
    let mut k = 0;
    let mut p = (-mean).exp();
    let mut cdf = p;
    while u >= cdf && k < MAX_FALSE_ALARMS {
        k += 1;
        p *= mean / f64::from(k);
        cdf += p;
        if p == 0.0 && cdf < u {
            // The tail underflowed below what `u` asks for: `u` lies within rounding of 1.
            break;
        }
    }
    k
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
