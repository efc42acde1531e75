//! The model an env runs: a validated scenario with what is built once from it (the Pd table,
//! the process noise, the tracking sensor, the bookkeeping rules and the association model),
//! shared by every env of a batch.

use std::sync::Arc;

use crate::bookkeeping::{Deleter, TrackedFilter};
use crate::config::Scenario;
use crate::dynamics::process_noise;
use crate::error::Result;
use crate::origin::OriginModel;
use crate::scan::ScanModel;
use crate::sensor::TrackingSensor;
use crate::types::Covariance;

/// A validated scenario with its precomputed tables, shared by every env that runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub(crate) scenario: Scenario,
    pub(crate) scan: ScanModel,
    pub(crate) q: Covariance,
    /// The measurement model of tracking dwells.
    pub(crate) sensor: TrackingSensor,
    /// Which detections belong to a tracked target (`scan.drop_tracked`).
    pub(crate) tracked: TrackedFilter,
    /// When a track is deleted (`tracker.deletion`).
    pub(crate) deleter: Deleter,
    /// How dwells with origin uncertainty associate (`association`; `None` under `truth`).
    pub(crate) origin: Option<OriginModel>,
    /// The first target id not taken by a labelled scripted or arc target.
    pub(crate) first_free_id: u32,
    fingerprint: u64,
}

impl Model {
    /// Validates `scenario` and precomputes its Pd table and process noise.
    pub fn new(scenario: Scenario) -> Result<Arc<Self>> {
        scenario.validate()?;
        let scan = ScanModel::new(&scenario.scan)?;
        let q = process_noise(
            scenario.time.revisit_interval_s,
            scenario.motion.filter_process_noise,
        );
        let labelled = scenario
            .targets
            .iter()
            .filter_map(|t| t.id)
            .chain(scenario.arc_targets.iter().filter_map(|t| t.id));
        let first_free_id = labelled.max().map_or(1, |m| m + 1);
        let fingerprint = fnv1a(scenario.to_toml_string().as_bytes());
        Ok(Arc::new(Self {
            sensor: TrackingSensor::new(&scenario.measurement, &scenario.beam_misalignment),
            tracked: TrackedFilter::new(&scenario),
            deleter: Deleter::new(&scenario),
            origin: OriginModel::new(&scenario),
            scenario,
            scan,
            q,
            first_free_id,
            fingerprint,
        }))
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The scan model (Pd table, radar equation).
    pub fn scan_model(&self) -> &ScanModel {
        &self.scan
    }

    /// The filter's process noise `Q(T0) σ²_w`.
    pub fn process_noise(&self) -> &Covariance {
        &self.q
    }

    /// The measurement model of tracking dwells.
    pub fn sensor(&self) -> &TrackingSensor {
        &self.sensor
    }

    /// A 64-bit FNV-1a hash of the scenario's TOML: equal for equal scenarios, on every
    /// platform and build (unlike `std`'s hasher), so a snapshot can name the scenario it
    /// belongs to without carrying it.
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
