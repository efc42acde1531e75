//! Confirmed tracks by track slot: creation from a confirmed buffer, tracking dwells, costs and
//! deletion (paper, "Extended Kalman Filter" and "Tracking Cost Function"; docs/model.md §3, §5).
//!
//! A track takes the lowest free slot and keeps it for life; the action and observation
//! vectors are indexed by slot.

use serde::{Deserialize, Serialize};

use crate::config::{InterferenceRegion, TrackerConfig, WeightsConfig};
use crate::dynamics::Target;
use crate::ekf::Ekf;
use crate::initiation::Buffer;
use crate::rng::RandomSource;
use crate::sensor::TrackingSensor;
use crate::types::Covariance;
use crate::weights::weight;

/// One confirmed track.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Its filter.
    pub filter: Ekf,
    /// The target it follows (`None`: a false track from false alarms).
    pub target_id: Option<u32>,
    /// Slot in which it was confirmed.
    pub confirmed_slot: u32,
    /// Consecutive dwells (for a false track: slots) without a measurement.
    pub missed: u32,
    /// Consecutive slots without a measurement (0 at confirmation and after a measurement).
    pub unmeasured: u32,
    /// Its cost `trace(E P Eᵀ)` after the last slot (m²).
    pub cost: f64,
    /// Its weight `w_n` after the last slot.
    pub weight: f64,
    /// The target its GOSPA assignment last gave it, when GOSPA is scored (`association`):
    /// a change to another target is a track swap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identity: Option<u32>,
}

impl Track {
    /// A track from a confirmed buffer, predicted from the buffer's last detection to `slot`.
    pub fn from_buffer(
        buffer: &Buffer,
        slot: u32,
        dt: f64,
        q: &Covariance,
        cfg: &TrackerConfig,
    ) -> Self {
        let (previous, gap_s) = match buffer.previous {
            Some((p, s)) => (p, f64::from(buffer.last_slot - s) * dt),
            None => (buffer.last, 1.0),
        };
        let mut filter = Ekf::two_point(
            buffer.last,
            previous,
            gap_s,
            cfg.initial_position_var_m2,
            cfg.initial_velocity_var_m2ps2,
        );
        for _ in buffer.last_slot..slot {
            filter.predict(dt, q);
        }
        Self {
            filter,
            target_id: buffer.target_id,
            confirmed_slot: slot,
            missed: 0,
            unmeasured: 0,
            cost: filter.position_cost(),
            weight: 1.0,
            identity: None,
        }
    }
}

impl Track {
    /// Closes the track's slot: its miss counters after a slot in which it took a measurement
    /// (`measured`) or not, having been dwelled on (`dwelled`) or not, and its cost.
    #[inline]
    pub fn close_slot(&mut self, measured: bool, dwelled: bool) {
        if measured {
            self.missed = 0;
            self.unmeasured = 0;
        } else {
            self.unmeasured += 1;
            if dwelled || self.target_id.is_none() {
                self.missed += 1;
            }
        }
        self.cost = self.filter.position_cost();
    }
}

/// The context of a tracking dwell.
#[derive(Debug, Clone, Copy)]
pub struct DwellContext<'a> {
    /// Slot length `T0` (s).
    pub dt: f64,
    /// The filter's process noise `Q(T0) σ²_w`.
    pub q: &'a Covariance,
    /// The measurement model.
    pub sensor: &'a TrackingSensor,
    /// Interference regions.
    pub regions: &'a [InterferenceRegion],
}

/// What a dwell did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DwellOutcome {
    /// A measurement updated the track.
    Measured,
    /// No measurement (no dwell, no target, or a beam loss of 0): predicted only.
    Coasted,
    /// A measurement was drawn but the filter rejected it as numerically unusable; the track
    /// coasts. Counted in the step metrics.
    Rejected,
}

/// Executes one slot of a track: predict, and if the sensor returns a measurement of its
/// target from the dwell ([`TrackingSensor::measure`], pointed at the predicted azimuth),
/// update. The cost is the posterior's (the prior's without a measurement).
///
/// Draw order: two normals (range, azimuth) when a measurement is made, none otherwise.
pub fn execute_dwell<R: RandomSource>(
    track: &mut Track,
    dwell_s: f64,
    target: Option<&Target>,
    ctx: &DwellContext<'_>,
    rng: &mut R,
) -> DwellOutcome {
    track.filter.predict(ctx.dt, ctx.q);
    let looked = target.and_then(|t| {
        ctx.sensor
            .measure(dwell_s, track.filter.azimuth(), t, ctx.regions, rng)
    });
    let outcome = match looked {
        Some((z, r)) if track.filter.update(&z, &r).is_ok() => DwellOutcome::Measured,
        Some(_) => DwellOutcome::Rejected,
        None => DwellOutcome::Coasted,
    };
    track.close_slot(
        outcome == DwellOutcome::Measured,
        ctx.sensor.dwells(dwell_s),
    );
    outcome
}

/// The `N` track slots of one radar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tracker {
    slots: Vec<Option<Track>>,
}

impl Tracker {
    /// `n` empty slots.
    pub fn new(n: usize) -> Self {
        Self {
            slots: vec![None; n],
        }
    }

    /// Empties every slot.
    pub fn clear(&mut self) {
        self.slots.iter_mut().for_each(|s| *s = None);
    }

    /// The slots.
    pub fn track_slots(&self) -> &[Option<Track>] {
        &self.slots
    }

    /// The slots, mutable.
    pub fn track_slots_mut(&mut self) -> &mut [Option<Track>] {
        &mut self.slots
    }

    /// The lowest free slot.
    pub fn free_track_slot(&self) -> Option<usize> {
        self.slots.iter().position(Option::is_none)
    }

    /// Number of confirmed tracks.
    pub fn len(&self) -> usize {
        self.slots.iter().flatten().count()
    }

    /// Whether no track is confirmed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether a confirmed track follows target `id`.
    pub fn tracks_target(&self, id: u32) -> bool {
        self.slots.iter().flatten().any(|t| t.target_id == Some(id))
    }

    /// Sets every track's weight at its estimated position and returns the weighted cost
    /// `Σ w_n c_n` (m²), summed in slot order.
    pub fn weigh(&mut self, cfg: &WeightsConfig) -> f64 {
        let mut weighted_cost = 0.0;
        for track in self.slots.iter_mut().flatten() {
            track.weight = weight(cfg, &track.filter.position());
            weighted_cost += track.weight * track.cost;
        }
        weighted_cost
    }

    /// Empties the slots that follow target `id` (it left the surveillance area).
    pub fn drop_target(&mut self, id: u32) {
        for slot in &mut self.slots {
            if slot.is_some_and(|t| t.target_id == Some(id)) {
                *slot = None;
            }
        }
    }

    /// Empties every slot whose track `keep` refuses (the deletion rule is
    /// [`crate::bookkeeping::Deleter`]'s); returns how many it emptied.
    pub fn retain(&mut self, mut keep: impl FnMut(&Track) -> bool) -> u32 {
        let mut removed = 0;
        for slot in &mut self.slots {
            if slot.as_ref().is_some_and(|t| !keep(t)) {
                *slot = None;
                removed += 1;
            }
        }
        removed
    }

    /// The largest cost among the tracks (m²); 0 with none.
    pub fn max_cost(&self) -> f64 {
        self.slots
            .iter()
            .flatten()
            .map(|t| t.cost)
            .fold(0.0, f64::max)
    }

    /// Puts `track` into track slot `track_slot`.
    pub fn insert(&mut self, track_slot: usize, track: Track) {
        debug_assert!(self.slots[track_slot].is_none());
        self.slots[track_slot] = Some(track);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{BeamMisalignmentConfig, MeasurementConfig};
    use crate::dynamics::process_noise;
    use crate::initiation::History;
    use crate::rng::StreamRng;
    use crate::types::Position;

    fn buffer() -> Buffer {
        Buffer {
            history: History::parse("VVV"),
            last: Position::new(5010.0, 0.0),
            last_slot: 7,
            previous: Some((Position::new(5000.0, 0.0), 5)),
            target_id: Some(3),
            queue_ticket: Some(0),
        }
    }

    #[test]
    fn new_track_uses_two_point_initialisation() {
        let q = process_noise(2.5, 16.0);
        let t = Track::from_buffer(&buffer(), 7, 2.5, &q, &TrackerConfig::default());
        assert_eq!(t.filter.x, crate::types::State::new(5010.0, 0.0, 2.0, 0.0));
        assert_eq!(t.cost, 2e4);
        // Confirmed two slots after its last detection: predicted forward.
        let later = Track::from_buffer(&buffer(), 9, 2.5, &q, &TrackerConfig::default());
        assert!((later.filter.x[0] - 5020.0).abs() < 1e-9);
        assert!(later.cost > 2e4);
    }

    #[test]
    fn dwell_lowers_cost_and_zero_dwell_coasts() {
        let q = process_noise(2.5, 16.0);
        let sensor = TrackingSensor::new(
            &MeasurementConfig::default(),
            &BeamMisalignmentConfig::default(),
        );
        let ctx = DwellContext {
            dt: 2.5,
            q: &q,
            sensor: &sensor,
            regions: &[],
        };
        let target = Target::constant_velocity(
            3,
            0,
            Position::new(5015.0, 0.0),
            Position::new(2.0, 0.0),
            3000,
        );
        let mut rng = StreamRng::new(1, 0);
        let mut a = Track::from_buffer(&buffer(), 7, 2.5, &q, &TrackerConfig::default());
        let mut b = a;
        assert_eq!(
            execute_dwell(&mut a, 1.0, Some(&target), &ctx, &mut rng),
            DwellOutcome::Measured
        );
        assert_eq!(
            execute_dwell(&mut b, 0.0, Some(&target), &ctx, &mut rng),
            DwellOutcome::Coasted
        );
        assert!(a.cost < 2e4 && b.cost > 2e4);
        assert_eq!((a.missed, b.missed), (0, 0));
        // A dwell on a vanished target is a miss.
        assert_eq!(
            execute_dwell(&mut a, 1.0, None, &ctx, &mut rng),
            DwellOutcome::Coasted
        );
        assert_eq!(a.missed, 1);
    }

    #[test]
    fn beam_loss_of_zero_gives_no_measurement() {
        let q = process_noise(2.5, 16.0);
        let beam = BeamMisalignmentConfig {
            enabled: true,
            exponent: 2.0,
        };
        let sensor = TrackingSensor::new(&MeasurementConfig::default(), &beam);
        let ctx = DwellContext {
            dt: 2.5,
            q: &q,
            sensor: &sensor,
            regions: &[],
        };
        // The target is behind the radar relative to the track's estimate.
        let target =
            Target::constant_velocity(3, 0, Position::new(-5015.0, 0.0), Position::zeros(), 3000);
        let mut rng = StreamRng::new(1, 0);
        let mut t = Track::from_buffer(&buffer(), 7, 2.5, &q, &TrackerConfig::default());
        assert_eq!(
            execute_dwell(&mut t, 1.0, Some(&target), &ctx, &mut rng),
            DwellOutcome::Coasted
        );
        assert_eq!(t.missed, 1);
    }

    #[test]
    fn slots_are_taken_lowest_first() {
        let q = process_noise(2.5, 16.0);
        let mut tr = Tracker::new(3);
        let t = Track::from_buffer(&buffer(), 7, 2.5, &q, &TrackerConfig::default());
        assert_eq!(tr.free_track_slot(), Some(0));
        tr.insert(0, t);
        tr.insert(2, t);
        assert_eq!(tr.free_track_slot(), Some(1));
        assert_eq!(tr.len(), 2);
        assert!(tr.tracks_target(3) && !tr.tracks_target(4));
        tr.track_slots_mut()[0] = None;
        assert_eq!(tr.free_track_slot(), Some(0));
    }
}
