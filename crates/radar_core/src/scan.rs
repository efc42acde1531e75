//! The surveillance scan of a uniform circular array (paper, "Radar Scanning Model";
//! docs/model.md §4): beam timing, the radar equation, detection draws with SNR-dependent noise,
//! and false alarms.

use std::f64::consts::{PI, TAU};

use crate::config::{InterferenceRegion, MeasurementConfig, ScanConfig};
use crate::detection::{DetectionTable, from_db};
use crate::dynamics::Target;
use crate::error::Result;
use crate::measurement::{
    self, h, interference_factor, noise_covariance, polar_to_cartesian, wrap_angle,
};
use crate::rng::RandomSource;
use crate::tracker::Track;
use crate::types::Measurement;

/// Boltzmann's constant (J/K).
pub const BOLTZMANN: f64 = 1.380_649e-23;

/// One scan detection (declared with the other plain data types, so that initiation, which
/// consumes detections, does not depend on the scan that makes them).
pub use crate::types::Detection;

/// Drops the detections within `gate_m` of a confirmed track's estimated position: under
/// gate-based dropping those are taken to be the tracked targets' and do not start buffers.
pub fn drop_near_tracks(detections: &mut Vec<Detection>, tracks: &[Option<Track>], gate_m: f64) {
    detections.retain(|d| {
        tracks
            .iter()
            .flatten()
            .all(|t| (t.filter.position() - d.position).norm() > gate_m)
    });
}

/// The scan's precomputed constants: the Pd table and the radar-equation factor.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanModel {
    /// The Pd lookup table.
    pub table: DetectionTable,
    /// `Pt Gt Gr λ² σ / ((4π)³ L k Ts)` (m⁴/s): SNR per second of beam time at 1 m.
    radar_constant: f64,
    /// Number of beams `360°/φ`.
    beams: f64,
}

impl ScanModel {
    /// Builds the table and constants of `cfg`.
    pub fn new(cfg: &ScanConfig) -> Result<Self> {
        let table = DetectionTable::new(cfg.pfa, cfg.n_pulses, cfg.swerling)?;
        let radar_constant = cfg.transmit_power_w
            * from_db(cfg.transmit_gain_db)
            * from_db(cfg.receive_gain_db)
            * cfg.wavelength_m.powi(2)
            * cfg.rcs_m2
            / ((4.0 * PI).powi(3)
                * from_db(cfg.system_loss_db)
                * BOLTZMANN
                * cfg.system_temperature_k);
        Ok(Self {
            table,
            radar_constant,
            beams: 360.0 / cfg.beam_spacing_deg,
        })
    }

    /// Time per beam `τ_beam = τ_s φ / 360°` (s).
    #[inline]
    pub fn beam_time(&self, scan_time_s: f64) -> f64 {
        scan_time_s / self.beams
    }

    /// Scan SNR (linear) of a target at `range_m` for a beam of `beam_time_s` (paper, eq. `SNRscan`).
    #[inline]
    pub fn snr(&self, beam_time_s: f64, range_m: f64) -> f64 {
        let r2 = range_m * range_m;
        self.radar_constant * beam_time_s / (r2 * r2)
    }

    /// Detection probability of a target at `range_m` when the scan lasts `scan_time_s`.
    #[inline]
    pub fn pd(&self, scan_time_s: f64, range_m: f64) -> f64 {
        if scan_time_s <= 0.0 {
            0.0
        } else {
            self.table
                .pd_linear(self.snr(self.beam_time(scan_time_s), range_m))
        }
    }
}

/// What the scan needs besides the model: noise references, regions and false alarms.
#[derive(Debug, Clone, Copy)]
pub struct ScanContext<'a> {
    /// Reference noise variances.
    pub measurement: &'a MeasurementConfig,
    /// Scan configuration (false alarms).
    pub scan: &'a ScanConfig,
    /// Interference regions.
    pub regions: &'a [InterferenceRegion],
}

/// One scan of `scan_time_s` seconds over `targets`; appends detections to `out`.
///
/// Draw order (part of the contract, so that an external noise sequence can replay it): for
/// each target in order that `skip` does not exclude, one uniform (detected if below `Pd`)
/// and, if detected, two normals (range, azimuth noise); then one uniform for a false alarm
/// and, if one occurs, two uniforms (radius, azimuth).
pub fn scan<R: RandomSource>(
    model: &ScanModel,
    ctx: &ScanContext<'_>,
    scan_time_s: f64,
    targets: &[Target],
    mut skip: impl FnMut(&Target) -> bool,
    rng: &mut R,
    out: &mut Vec<Detection>,
) {
    let beam_time = model.beam_time(scan_time_s.max(0.0));
    for target in targets {
        if skip(target) {
            continue;
        }
        let truth = h(&target.state);
        let snr = model.snr(beam_time, truth[0]);
        let pd = if scan_time_s > 0.0 {
            model.table.pd_linear(snr)
        } else {
            0.0
        };
        if rng.uniform() >= pd {
            continue;
        }
        let r = noise_covariance(
            ctx.measurement,
            snr,
            interference_factor(ctx.regions, &target.position()),
        );
        let noisy = measurement::draw(&truth, &r, rng);
        let z = Measurement::new(noisy[0].abs(), noisy[1]);
        out.push(Detection {
            z,
            position: polar_to_cartesian(&z),
            target_id: Some(target.id),
        });
    }
    if rng.uniform() < ctx.scan.false_alarm_probability {
        let radius = ctx.scan.surveillance_radius_m * rng.uniform().sqrt();
        let azimuth = wrap_angle(TAU * rng.uniform() - PI);
        let z = Measurement::new(radius, azimuth);
        out.push(Detection {
            z,
            position: polar_to_cartesian(&z),
            target_id: None,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detection::to_db;
    use crate::rng::StreamRng;
    use crate::types::Position;

    #[test]
    fn radar_equation_check_value() {
        // docs/model.md: 7.56 dB at 20 km with τ_s = 2.5 s over 180 beams.
        let model = ScanModel::new(&ScanConfig::default()).unwrap();
        let snr = model.snr(model.beam_time(2.5), 20_000.0);
        assert!((to_db(snr) - 7.56).abs() < 0.01, "{} dB", to_db(snr));
        assert!((model.beam_time(2.5) - 2.5 / 180.0).abs() < 1e-15);
    }

    #[test]
    fn no_scan_time_no_detection() {
        let model = ScanModel::new(&ScanConfig::default()).unwrap();
        assert_eq!(model.pd(0.0, 5000.0), 0.0);
        assert_eq!(model.pd(2.5, 100.0), 0.99);
    }

    #[test]
    fn detection_rate_and_noise_match_the_model() {
        let model = ScanModel::new(&ScanConfig::default()).unwrap();
        let measurement = MeasurementConfig::default();
        let scan_cfg = ScanConfig {
            false_alarm_probability: 0.0,
            ..ScanConfig::default()
        };
        let ctx = ScanContext {
            measurement: &measurement,
            scan: &scan_cfg,
            regions: &[],
        };
        let target = Target::constant_velocity(
            1,
            0,
            Position::new(12_000.0, 5000.0),
            Position::zeros(),
            3000,
        );
        let pd = model.pd(0.25, target.range());
        assert!(pd > 0.05 && pd < 0.95);
        let mut rng = StreamRng::new(8, 0);
        let mut out = vec![];
        let trials = 40_000;
        let mut sq = 0.0;
        for _ in 0..trials {
            out.clear();
            scan(
                &model,
                &ctx,
                0.25,
                std::slice::from_ref(&target),
                |_| false,
                &mut rng,
                &mut out,
            );
            for d in &out {
                sq += (d.z[0] - target.range()).powi(2);
            }
        }
        let hits = f64::from(trials) * pd;
        let rate = sq / hits;
        let expected = 16.0 / model.snr(model.beam_time(0.25), target.range());
        assert!((rate / expected - 1.0).abs() < 0.05, "{rate} vs {expected}");
    }

    #[test]
    fn false_alarms_are_uniform_on_the_disc() {
        let model = ScanModel::new(&ScanConfig::default()).unwrap();
        let measurement = MeasurementConfig::default();
        let scan_cfg = ScanConfig {
            false_alarm_probability: 1.0,
            ..ScanConfig::default()
        };
        let ctx = ScanContext {
            measurement: &measurement,
            scan: &scan_cfg,
            regions: &[],
        };
        let mut rng = StreamRng::new(4, 0);
        let mut out = vec![];
        for _ in 0..20_000 {
            scan(&model, &ctx, 2.5, &[], |_| false, &mut rng, &mut out);
        }
        assert_eq!(out.len(), 20_000);
        assert!(
            out.iter()
                .all(|d| d.target_id.is_none() && d.z[0] <= 20_000.0)
        );
        // Half the area lies inside radius R/√2.
        let inner = out
            .iter()
            .filter(|d| d.z[0] < 20_000.0 / 2f64.sqrt())
            .count();
        assert!((inner as f64 / 20_000.0 - 0.5).abs() < 0.02);
    }
}
