//! The radar's two bookkeeping rules, chosen once per scenario ([`crate::Model`]) and applied
//! by the step: which detections may start a new track ([`TrackedFilter`], `scan.drop_tracked`)
//! and when a track is deleted ([`Deleter`], `tracker.deletion`). Each is where a simulated
//! radar either reads the simulation's truth identities (the paper's reliable association) or
//! only what it measures (docs/model.md §4–§5), so each is one value with one `match`.

use crate::config::{Deletion, DropTracked, Scenario};
use crate::dynamics::Target;
use crate::initiation::Buffer;
use crate::scan::drop_near_tracks;
use crate::tracker::{Track, Tracker};
use crate::types::{Covariance, Detection};

/// Which of the scan's detections belong to a target already tracked, and so start nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackedFilter {
    /// By truth identity: a tracked target is not looked for by the scan, and a confirmed
    /// buffer of a tracked target is a duplicate.
    Truth,
    /// By a distance gate (m) around each confirmed track's estimated position, after the scan.
    Gate {
        /// The gate radius (m).
        gate_m: f64,
    },
}

impl TrackedFilter {
    /// The rule `scenario.scan` names.
    pub fn new(scenario: &Scenario) -> Self {
        match scenario.scan.drop_tracked {
            DropTracked::Truth => Self::Truth,
            DropTracked::Gate => Self::Gate {
                gate_m: scenario.scan.drop_gate_m,
            },
        }
    }

    /// Whether the scan passes over `target` (its detection would only duplicate a track).
    #[inline]
    pub fn skips(&self, target: &Target, tracker: &Tracker) -> bool {
        matches!(self, Self::Truth) && tracker.tracks_target(target.id)
    }

    /// Removes, after the scan, the detections that belong to a confirmed track.
    #[inline]
    pub fn drop_tracked(&self, detections: &mut Vec<Detection>, tracker: &Tracker) {
        if let Self::Gate { gate_m } = *self {
            drop_near_tracks(detections, tracker.track_slots(), gate_m);
        }
    }

    /// Whether a confirmed `buffer` would start a second track of a tracked target (only the
    /// truth knows; a gated radar cannot tell).
    #[inline]
    pub fn is_duplicate(&self, buffer: &Buffer, tracker: &Tracker) -> bool {
        matches!(self, Self::Truth) && buffer.target_id.is_some_and(|id| tracker.tracks_target(id))
    }
}

/// When a confirmed track is deleted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Deleter {
    /// In the slot its target leaves the surveillance area; a false track after
    /// `max_missed_dwells` slots without a measurement.
    Truth {
        /// Slots without a measurement that end a false track.
        max_missed_dwells: u32,
    },
    /// As [`Deleter::Truth`], and a track the radar can no longer use is lost: one that has
    /// gone `unmeasured_slots` slots in a row without a measurement and whose one-slot
    /// prediction has an azimuth variance above `max_azimuth_var_rad2` (the beam would be
    /// pointed blind), and one whose prediction lies beyond `range_m` (outside the
    /// surveillance region).
    Lost {
        /// Slots without a measurement that end a false track.
        max_missed_dwells: u32,
        /// Consecutive slots without a measurement before a track can be lost.
        unmeasured_slots: u32,
        /// Range (m) beyond which a predicted track is dropped.
        range_m: f64,
        /// Azimuth variance (rad²) of the prediction beyond which an unmeasured track is lost:
        /// `(lost_beamwidths · beam width)²`.
        max_azimuth_var_rad2: f64,
    },
    /// After `max_missed_dwells` consecutive dwells without a measurement, or once the
    /// one-slot prediction lies beyond `range_m` (what a real radar can observe).
    MissedDwells {
        /// Dwells without a measurement that end a track.
        max_missed_dwells: u32,
        /// Range (m) beyond which a predicted track is dropped.
        range_m: f64,
    },
}

impl Deleter {
    /// The rule `scenario.tracker` names.
    pub fn new(scenario: &Scenario) -> Self {
        let t = &scenario.tracker;
        match t.deletion {
            Deletion::Truth => Self::Truth {
                max_missed_dwells: t.max_missed_dwells,
            },
            Deletion::Lost => Self::Lost {
                max_missed_dwells: t.max_missed_dwells,
                unmeasured_slots: t.lost_unmeasured_slots,
                range_m: t.deletion_range_m,
                max_azimuth_var_rad2: (t.lost_beamwidths * scenario.scan.beam_spacing_deg)
                    .to_radians()
                    .powi(2),
            },
            Deletion::MissedDwells => Self::MissedDwells {
                max_missed_dwells: t.max_missed_dwells,
                range_m: t.deletion_range_m,
            },
        }
    }

    /// Target `id` left the area: under truth and lost-track deletion its tracks go with it.
    #[inline]
    pub fn target_exited(&self, tracker: &mut Tracker, id: u32) {
        if !matches!(self, Self::MissedDwells { .. }) {
            tracker.drop_target(id);
        }
    }

    /// Deletes, at the end of a slot of `dt` seconds (filter process noise `q`), the tracks
    /// the rule counts as lost; returns how many.
    pub fn delete_lost(&self, tracker: &mut Tracker, dt: f64, q: &Covariance) -> u32 {
        tracker.retain(|track| !self.is_lost(track, dt, q))
    }

    /// Whether the rule counts `track` as lost at the end of a slot of `dt` seconds (filter
    /// process noise `q`).
    #[inline]
    pub fn is_lost(&self, track: &Track, dt: f64, q: &Covariance) -> bool {
        let false_track_ended = |max: u32| track.target_id.is_none() && track.missed >= max;
        match *self {
            Self::Truth { max_missed_dwells } => false_track_ended(max_missed_dwells),
            Self::Lost {
                max_missed_dwells,
                unmeasured_slots,
                range_m,
                max_azimuth_var_rad2,
            } => {
                // A track seen in the last few slots (measured, or confirmed from the scan's
                // detections) is held whatever its covariance says: the filter's σ²_w is
                // conservative, and a radar deletes a track on misses in a row, not on one.
                let p = track.filter.predicted_position(dt);
                false_track_ended(max_missed_dwells)
                    || p[0].hypot(p[1]) > range_m
                    || (track.unmeasured >= unmeasured_slots
                        && track.filter.predicted_azimuth_variance(dt, q) > max_azimuth_var_rad2)
            }
            Self::MissedDwells {
                max_missed_dwells,
                range_m,
            } => {
                let p = track.filter.predicted_position(dt);
                track.missed >= max_missed_dwells || p[0].hypot(p[1]) > range_m
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrackerConfig;
    use crate::dynamics::process_noise;
    use crate::initiation::History;
    use crate::types::{Measurement, Position};

    /// The filter's process noise for a 2.5 s slot.
    fn q() -> Covariance {
        process_noise(2.5, 16.0)
    }

    /// A track of target `id` (`None`: a false track) at (x, 0) m moving +2 m/s in x,
    /// confirmed in slot 7 with `P0 = diag(1e4, 1e4, 100, 100)` predicted to it.
    fn track(id: Option<u32>, x: f64, missed: u32) -> Track {
        let buffer = Buffer {
            history: History::default(),
            last: Position::new(x, 0.0),
            last_slot: 7,
            previous: Some((Position::new(x - 10.0, 0.0), 5)),
            target_id: id,
            queue_ticket: Some(0),
        };
        Track {
            missed,
            ..Track::from_buffer(&buffer, 7, 2.5, &q(), &TrackerConfig::default())
        }
    }

    /// The azimuth standard deviation (rad) of `track`'s one-slot prediction, by the dense
    /// products `F P Fᵀ + Q` and `g P gᵀ` (an independent form of the filter's).
    fn azimuth_std(track: &Track) -> f64 {
        let f = Covariance::new(
            1.0, 0.0, 2.5, 0.0, 0.0, 1.0, 0.0, 2.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        );
        let ahead = f * track.filter.x;
        let p = f * track.filter.p * f.transpose() + q();
        let r2 = ahead[0].powi(2) + ahead[1].powi(2);
        let g = nalgebra::Vector4::new(-ahead[1] / r2, ahead[0] / r2, 0.0, 0.0);
        (g.transpose() * p * g)[(0, 0)].sqrt()
    }

    #[test]
    fn the_predicted_azimuth_variance_is_the_dense_product() {
        let mut t = track(Some(1), 3000.0, 0);
        t.filter.x[1] = -4000.0; // off the x axis, so that the cross term counts
        t.filter.p[(0, 1)] = 2000.0;
        t.filter.p[(1, 0)] = 2000.0;
        t.filter.p[(0, 3)] = 30.0;
        t.filter.p[(3, 0)] = 30.0;
        let var = t.filter.predicted_azimuth_variance(2.5, &q());
        assert!((var.sqrt() / azimuth_std(&t) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_track_is_lost_when_its_beam_would_point_blind() {
        let beam = 2f64.to_radians();
        let rule = Deleter::Lost {
            max_missed_dwells: 3,
            unmeasured_slots: 3,
            range_m: 21_000.0,
            max_azimuth_var_rad2: beam * beam,
        };
        // P0 gives σ ≈ 103 m across the beam one slot ahead: 2° at about 2.95 km.
        let edge = 103.5 / beam;
        let unmeasured = |x: f64, slots: u32| Track {
            unmeasured: slots,
            ..track(Some(1), x, 0)
        };
        assert!(azimuth_std(&unmeasured(edge - 100.0, 0)) > beam);
        assert!(azimuth_std(&unmeasured(edge + 100.0, 0)) < beam);
        // Blind near the radar, but lost only after three slots in a row without a measurement.
        assert!(!rule.is_lost(&unmeasured(edge - 100.0, 2), 2.5, &q()));
        assert!(rule.is_lost(&unmeasured(edge - 100.0, 3), 2.5, &q()));
        // Farther out the beam still covers it: held however long.
        assert!(!rule.is_lost(&unmeasured(edge + 100.0, 30), 2.5, &q()));
        // Beyond the surveillance region: lost even when just measured.
        assert!(rule.is_lost(&unmeasured(21_000.0, 0), 2.5, &q()));
        // False tracks end by missed slots as under the truth rule; true ones go with their target.
        assert!(rule.is_lost(&track(None, 9000.0, 3), 2.5, &q()));
        let mut tracker = Tracker::new(2);
        tracker.insert(0, track(Some(1), 9000.0, 0));
        tracker.insert(1, track(Some(2), 9000.0, 0));
        rule.target_exited(&mut tracker, 1);
        assert!(!tracker.tracks_target(1) && tracker.tracks_target(2));
    }

    #[test]
    fn truth_deletion_ends_false_tracks_by_missed_slots_and_true_ones_with_their_target() {
        let rule = Deleter::Truth {
            max_missed_dwells: 3,
        };
        assert!(!rule.is_lost(&track(Some(1), 5000.0, 99), 2.5, &q())); // a true track never by misses
        assert!(!rule.is_lost(&track(None, 5000.0, 2), 2.5, &q()));
        assert!(rule.is_lost(&track(None, 5000.0, 3), 2.5, &q()));
        let mut tracker = Tracker::new(3);
        tracker.insert(0, track(Some(1), 5000.0, 0));
        tracker.insert(1, track(Some(2), 6000.0, 0));
        tracker.insert(2, track(None, 7000.0, 3));
        rule.target_exited(&mut tracker, 1);
        rule.delete_lost(&mut tracker, 2.5, &q());
        assert_eq!(tracker.len(), 1);
        assert!(tracker.tracks_target(2));
    }

    #[test]
    fn missed_dwell_deletion_reads_only_the_track() {
        let rule = Deleter::MissedDwells {
            max_missed_dwells: 3,
            range_m: 10_000.0,
        };
        assert!(!rule.is_lost(&track(Some(1), 5000.0, 2), 2.5, &q()));
        assert!(rule.is_lost(&track(Some(1), 5000.0, 3), 2.5, &q()));
        // The one-slot prediction of a track at 9 995 m moving out at 2 m/s is 10 000 m: kept;
        // at 9 996 m it is beyond the range.
        assert!(!rule.is_lost(&track(None, 9995.0, 0), 2.5, &q()));
        assert!(rule.is_lost(&track(None, 9996.0, 0), 2.5, &q()));
        let mut tracker = Tracker::new(1);
        tracker.insert(0, track(Some(1), 5000.0, 0));
        rule.target_exited(&mut tracker, 1); // the truth's exit is not the radar's to see
        assert!(tracker.tracks_target(1));
    }

    #[test]
    fn the_truth_filter_skips_tracked_targets_and_the_gate_drops_near_detections() {
        let mut tracker = Tracker::new(2);
        tracker.insert(0, track(Some(1), 5000.0, 0));
        let tracked =
            Target::constant_velocity(1, 0, Position::new(5000.0, 0.0), Position::zeros(), 9);
        let other =
            Target::constant_velocity(2, 0, Position::new(5000.0, 0.0), Position::zeros(), 9);
        let detection = |x: f64, id: u32| Detection {
            z: Measurement::new(x, 0.0),
            position: Position::new(x, 0.0),
            target_id: Some(id),
        };
        let truth = TrackedFilter::Truth;
        assert!(truth.skips(&tracked, &tracker) && !truth.skips(&other, &tracker));
        let gate = TrackedFilter::Gate { gate_m: 100.0 };
        assert!(!gate.skips(&tracked, &tracker));
        // The track is at 5 000 m: 5 100 m is on the gate (dropped), 5 200 m beyond it.
        let mut found = vec![detection(5100.0, 2), detection(5200.0, 1)];
        truth.drop_tracked(&mut found, &tracker);
        assert_eq!(found.len(), 2);
        gate.drop_tracked(&mut found, &tracker);
        assert_eq!(
            found.iter().map(|d| d.target_id).collect::<Vec<_>>(),
            [Some(1)]
        );
        let mut buffer = track_buffer(1);
        assert!(truth.is_duplicate(&buffer, &tracker) && !gate.is_duplicate(&buffer, &tracker));
        buffer.target_id = Some(2);
        assert!(!truth.is_duplicate(&buffer, &tracker));
    }

    fn track_buffer(id: u32) -> Buffer {
        Buffer {
            history: History::default(),
            last: Position::new(5000.0, 0.0),
            last_slot: 7,
            previous: None,
            target_id: Some(id),
            queue_ticket: Some(0),
        }
    }
}
