//! Tracking dwells with measurement-origin uncertainty (`[association]`, docs/model.md §11):
//! a dwell sees every target inside its beam and range window, plus false alarms, and the
//! tracks it illuminates take those returns by GNN or JPDA. Under `rule = "truth"` this module
//! is not used: a dwell measures its own track's target ([`crate::tracker::execute_dwell`]).
//!
//! A slot runs in two passes. Every track is first predicted to the slot. Then each dwell, in
//! track-slot order: it points at its track's predicted azimuth and looks into the box that
//! bounds that track's gate, `r̂ ± √(γ S_rr)` in range and `θ̂ ± √(γ S_θθ)` in azimuth (at
//! least one beam wide, at most the gate of a track at §5's lost limit), with the covariance the
//! dwell expects in `S`; a gate wider than one
//! beam is covered by adjacent beam positions, as a phased array spreads a dwell over a track
//! whose angle it knows worse than its beam. It returns what the sensor sees there
//! ([`TrackingSensor::illuminate`]); the tracks whose predictions lie inside the dwell's cell
//! form its cluster, and associate its returns. A track illuminated by two dwells is updated
//! twice, each time with independent returns.

use crate::association::Gnn;
use crate::config::{AssociationConfig, AssociationRule, InterferenceRegion, Scenario, gate_of};
use crate::dynamics::Target;
use crate::ekf::Ekf;
use crate::jpda::{Jpda, reduce};
use crate::measurement::h;
use crate::rng::RandomSource;
use crate::sensor::{CellReturns, DwellCell, Return, TrackingSensor};
use crate::tracker::Tracker;
use crate::types::Covariance;

/// How a cluster takes a dwell's returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// Each track at most one return, by the gated global-nearest-neighbour rule.
    Gnn,
    /// Each track every gated return, weighted by its JPDA probability.
    Jpda,
}

/// The association model of a scenario whose `association.rule` is `gnn` or `jpda`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OriginModel {
    rule: Rule,
    /// `γ`, the gate on the squared Mahalanobis distance (and a GNN miss's cost).
    gate: f64,
    /// `P_D`.
    detection_probability: f64,
    /// `P_G`.
    gate_probability: f64,
    /// Clutter density `λ` (per m·rad).
    clutter_density: f64,
    /// What the sensor returns per cell.
    odds: CellReturns,
    /// Half the beam width (rad).
    half_beam_rad: f64,
    /// The largest half-width (rad) of a dwell's box: the gate of a track whose position the
    /// radar knows to `tracker.lost_beamwidths` beam widths across (§5's lost-track limit),
    /// `√γ · lost_beamwidths · φ`; a box's range half-window is capped at the same times the
    /// predicted range.
    max_half_width_rad: f64,
    /// Most joint events JPDA enumerates per dwell.
    max_joint_events: usize,
}

/// What the dwells of one slot did, for the step metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SlotAssociation {
    /// Updates the filter refused as numerically unusable (the track coasted instead).
    pub rejected: u32,
    /// JPDA dwells with more joint events than `association.max_joint_events`, associated by
    /// GNN instead.
    pub fallbacks: u32,
}

/// Reusable buffers of a slot's association (not part of an env's state).
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    returns: Vec<Return>,
    cluster: Vec<usize>,
    /// `cluster × returns`: squared Mahalanobis distances (∞ outside the gate).
    distance: Vec<f64>,
    /// `cluster × returns`: JPDA likelihood ratios (0 outside the gate).
    ratio: Vec<f64>,
    beta: Vec<f64>,
    assignment: Vec<Option<usize>>,
    measured: Vec<bool>,
    gnn: Gnn,
    jpda: Jpda,
}

impl OriginModel {
    /// The model of `scenario.association`, or `None` under `rule = "truth"`.
    pub fn new(scenario: &Scenario) -> Option<Self> {
        let a: &AssociationConfig = &scenario.association;
        let rule = match a.rule {
            AssociationRule::Truth => return None,
            AssociationRule::Gnn => Rule::Gnn,
            AssociationRule::Jpda => Rule::Jpda,
        };
        let beam_rad = scenario.scan.beam_spacing_deg.to_radians();
        let clutter_density = scenario.scan.pfa / (a.range_cell_m * beam_rad);
        let lost_sigma_rad = scenario.tracker.lost_beamwidths * beam_rad;
        Some(Self {
            max_half_width_rad: a.gate().sqrt() * lost_sigma_rad,
            rule,
            gate: a.gate(),
            detection_probability: a.detection_probability,
            gate_probability: a.gate_probability,
            clutter_density,
            odds: CellReturns {
                detection_probability: a.detection_probability,
                clutter_density,
            },
            half_beam_rad: 0.5 * beam_rad,
            max_joint_events: a.max_joint_events as usize,
        })
    }

    /// The model of `rule` with its parameters given directly (the gate from `P_G`, and the
    /// clutter density `λ` per m·rad), for associating returns outside an env: the
    /// cross-checks against other trackers build it so. Its beam is 2° wide; only
    /// [`Self::run_slot`] reads that.
    pub fn from_parts(
        rule: Rule,
        gate_probability: f64,
        detection_probability: f64,
        clutter_density: f64,
        max_joint_events: usize,
    ) -> Self {
        let half_beam_rad = 1f64.to_radians();
        let gate = gate_of(gate_probability);
        Self {
            max_half_width_rad: gate.sqrt() * 2.0 * half_beam_rad,
            rule,
            gate,
            detection_probability,
            gate_probability,
            clutter_density,
            odds: CellReturns {
                detection_probability,
                clutter_density,
            },
            half_beam_rad,
            max_joint_events,
        }
    }

    /// The clutter density `λ` (per m·rad) the JPDA weights assume and the sensor draws.
    pub fn clutter_density(&self) -> f64 {
        self.clutter_density
    }

    /// One slot of dwells (`dwells`, s, by track slot) for every track of `tracker`: predict,
    /// dwell in slot order, associate, and close each track's slot
    /// ([`crate::tracker::Track::close_slot`]).
    ///
    /// Draw order: for each track slot in order whose dwell is a dwell and whose track has a
    /// usable prediction, the draws of [`TrackingSensor::illuminate`].
    ///
    /// # Panics
    /// Never: a cluster holds occupied slots only.
    #[allow(clippy::too_many_arguments)]
    pub fn run_slot<R: RandomSource>(
        &self,
        tracker: &mut Tracker,
        dwells: &[f64],
        targets: &[Target],
        sensor: &TrackingSensor,
        regions: &[InterferenceRegion],
        dt: f64,
        q: &Covariance,
        ws: &mut Workspace,
        rng: &mut R,
    ) -> SlotAssociation {
        let tracks = tracker.track_slots_mut();
        for track in tracks.iter_mut().flatten() {
            track.filter.predict(dt, q);
        }
        ws.measured.clear();
        ws.measured.resize(tracks.len(), false);
        let mut out = SlotAssociation::default();
        for (k, &dwell_s) in dwells.iter().enumerate() {
            let Some(track) = &tracks[k] else { continue };
            if !sensor.dwells(dwell_s) {
                continue;
            }
            let expected = sensor.expected_covariance(dwell_s, &track.filter.position(), regions);
            let predicted = h(&track.filter.x);
            let Ok((_, s)) = track.filter.innovation(&predicted, &expected) else {
                continue;
            };
            // The gate's box, at least one beam wide, at most the gate of a track at the lost
            // limit: a radar does not spread one dwell over a region it could not use.
            let max_half = self.max_half_width_rad.max(self.half_beam_rad);
            let half_window = (self.gate * s[(0, 0)])
                .sqrt()
                .min(self.max_half_width_rad * predicted[0]);
            let cell = DwellCell {
                azimuth_rad: predicted[1],
                half_width_rad: (self.gate * s[(1, 1)])
                    .sqrt()
                    .clamp(self.half_beam_rad, max_half),
                range_min_m: (predicted[0] - half_window).max(0.0),
                range_max_m: predicted[0] + half_window,
            };
            sensor.illuminate(
                dwell_s,
                &cell,
                targets,
                regions,
                &self.odds,
                &expected,
                rng,
                &mut ws.returns,
            );
            ws.cluster.clear();
            ws.cluster.extend(
                tracks
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| t.is_some_and(|t| cell.contains(&h(&t.filter.x))))
                    .map(|(j, _)| j),
            );
            if ws.returns.is_empty() || ws.cluster.is_empty() {
                continue;
            }
            let filters: Vec<Ekf> = ws
                .cluster
                .iter()
                .map(|&j| tracks[j].as_ref().map(|t| t.filter))
                .collect::<Option<_>>()
                .expect("a cluster holds occupied slots");
            let returns = std::mem::take(&mut ws.returns);
            let updated = self.associate(&filters, &returns, ws, &mut out);
            ws.returns = returns;
            for (&j, filter) in ws.cluster.iter().zip(updated) {
                if let (Some(track), Some(filter)) = (&mut tracks[j], filter) {
                    track.filter = filter;
                    ws.measured[j] = true;
                }
            }
        }
        for (k, track) in tracks.iter_mut().enumerate() {
            if let Some(track) = track {
                track.close_slot(ws.measured[k], sensor.dwells(dwells[k]));
            }
        }
        out
    }

    /// The posteriors of a cluster's `filters` given a dwell's `returns`: `Some` for a track
    /// that took a return (GNN) or gated one (JPDA), `None` for one that coasts. Afterwards
    /// [`Workspace::marginals`] holds JPDA's association probabilities and
    /// [`Workspace::assignment`] GNN's assignment, whichever ran.
    pub fn associate(
        &self,
        filters: &[Ekf],
        returns: &[Return],
        ws: &mut Workspace,
        out: &mut SlotAssociation,
    ) -> Vec<Option<Ekf>> {
        let (rows, cols) = (filters.len(), returns.len());
        ws.distance.clear();
        ws.ratio.clear();
        ws.beta.clear();
        ws.assignment.clear();
        let miss = 1.0 - self.detection_probability * self.gate_probability;
        for f in filters {
            for ret in returns {
                let (d2, ratio) = match f.innovation(&ret.z, &ret.r) {
                    Ok((nu, s)) => {
                        let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
                        let d2 = (s[(1, 1)] * nu[0] * nu[0] - 2.0 * s[(0, 1)] * nu[0] * nu[1]
                            + s[(0, 0)] * nu[1] * nu[1])
                            / det;
                        if d2 < self.gate {
                            let pdf = (-0.5 * d2).exp() / (std::f64::consts::TAU * det.sqrt());
                            let l = self.detection_probability * pdf / self.clutter_density;
                            (d2, l / miss)
                        } else {
                            (f64::INFINITY, 0.0)
                        }
                    }
                    Err(_) => (f64::INFINITY, 0.0),
                };
                ws.distance.push(d2);
                ws.ratio.push(ratio);
            }
        }
        let use_jpda = self.rule == Rule::Jpda && {
            let events =
                ws.jpda
                    .marginals(&ws.ratio, rows, cols, self.max_joint_events, &mut ws.beta);
            if events.is_err() {
                ws.beta.clear();
                out.fallbacks += 1;
            }
            events.is_ok()
        };
        if use_jpda {
            return combine(filters, returns, ws, out);
        }
        ws.gnn
            .assign_with_miss(&ws.distance, rows, cols, self.gate, &mut ws.assignment);
        filters
            .iter()
            .zip(&ws.assignment)
            .map(|(f, a)| {
                let ret = &returns[(*a)?];
                let mut post = *f;
                if post.update(&ret.z, &ret.r).is_err() {
                    out.rejected += 1;
                    return None;
                }
                Some(post)
            })
            .collect()
    }
}

/// JPDA's combined update of each track from `ws.beta`: the mixture of its prior (weight
/// `β_0`) and its update by each gated return (weight `β_j`), reduced to one Gaussian.
fn combine(
    filters: &[Ekf],
    returns: &[Return],
    ws: &Workspace,
    out: &mut SlotAssociation,
) -> Vec<Option<Ekf>> {
    let cols = returns.len();
    filters
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let gated = (0..cols).filter(|&j| ws.ratio[i * cols + j] > 0.0);
            // A track without a gated return coasts.
            gated.clone().next()?;
            let beta = &ws.beta[i * (cols + 1)..(i + 1) * (cols + 1)];
            let mut components = vec![(beta[0], *f)];
            for j in gated {
                let mut post = *f;
                if post.update(&returns[j].z, &returns[j].r).is_err() {
                    out.rejected += 1;
                    return None;
                }
                components.push((beta[j + 1], post));
            }
            Some(reduce(components.iter().copied()))
        })
        .collect()
}

impl Workspace {
    /// JPDA's marginals of the last [`OriginModel::associate`], row-major `tracks ×
    /// (returns + 1)` (column 0: no return); empty when GNN associated.
    pub fn marginals(&self) -> &[f64] {
        &self.beta
    }

    /// GNN's assignment of the last [`OriginModel::associate`] (each track's return, or
    /// `None`); empty when JPDA associated.
    pub fn assignment(&self) -> &[Option<usize>] {
        &self.assignment
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{AssociationRule, Scenario};
    use crate::dynamics::process_noise;
    use crate::rng::StreamRng;
    use crate::tracker::Track;
    use crate::types::{Position, State};

    fn scenario(rule: AssociationRule) -> Scenario {
        let mut s = Scenario::default();
        s.association.rule = rule;
        s
    }

    fn track_at(x: f64, y: f64, target: u32) -> Track {
        let p = Covariance::from_diagonal(&nalgebra::Vector4::new(400.0, 400.0, 1.0, 1.0));
        let filter = Ekf::new(State::new(x, y, 0.0, 0.0), p);
        Track {
            filter,
            target_id: Some(target),
            confirmed_slot: 0,
            missed: 0,
            unmeasured: 0,
            cost: filter.position_cost(),
            weight: 1.0,
            identity: None,
        }
    }

    fn still(id: u32, x: f64, y: f64) -> Target {
        Target::constant_velocity(id, 0, Position::new(x, y), Position::zeros(), 3000)
    }

    #[test]
    fn truth_builds_no_model_and_the_density_follows_the_cell() {
        assert!(OriginModel::new(&scenario(AssociationRule::Truth)).is_none());
        let s = scenario(AssociationRule::Jpda);
        let m = OriginModel::new(&s).unwrap();
        // scan.pfa = 1e-3 per 15 m cell of a 2° beam.
        let want = 1e-3 / 15.0 / 2f64.to_radians();
        assert!((m.clutter_density() - want).abs() < 1e-15 * want);
    }

    /// One slot under `rule` of the tracks `tracks` (by slot, in a tracker of `n`) with
    /// `dwells`, against `targets`, on random stream `seed`.
    fn one_slot(
        rule: AssociationRule,
        n: usize,
        tracks: &[(usize, Track)],
        targets: &[Target],
        dwells: &[f64],
        seed: u64,
    ) -> Tracker {
        let s = scenario(rule);
        let model = OriginModel::new(&s).unwrap();
        let sensor = TrackingSensor::new(&s.measurement, &s.beam_misalignment);
        let mut tracker = Tracker::new(n);
        for (slot, track) in tracks {
            tracker.insert(*slot, *track);
        }
        let q = process_noise(2.5, 16.0);
        let mut rng = StreamRng::new(seed, 0);
        let mut ws = Workspace::default();
        model.run_slot(
            &mut tracker,
            dwells,
            targets,
            &sensor,
            &[],
            2.5,
            &q,
            &mut ws,
            &mut rng,
        );
        tracker
    }

    #[test]
    fn a_dwell_on_one_of_two_close_targets_updates_both_tracks() {
        // Two tracks 60 m apart in range on one bearing, inside one beam and one window.
        let tracks = [(0, track_at(5000.0, 0.0, 1)), (2, track_at(5060.0, 0.0, 2))];
        let targets = [still(1, 5000.0, 0.0), still(2, 5060.0, 0.0)];
        for rule in [AssociationRule::Gnn, AssociationRule::Jpda] {
            let tracker = one_slot(rule, 3, &tracks, &targets, &[1.0, 0.0, 0.0], 9);
            let after: Vec<&Track> = tracker.track_slots().iter().flatten().collect();
            // Both were measured by the one dwell on slot 0.
            for (a, (_, b)) in after.iter().zip(&tracks) {
                assert!(a.unmeasured == 0 && a.missed == 0, "{rule:?}");
                assert!(a.cost < b.cost, "{rule:?}");
            }
        }
    }

    #[test]
    fn a_dwell_never_looks_wider_than_the_gate_of_a_lost_track() {
        // A track known to 5 km and dwelled on for 10 µs: its gate spans kilometres and half
        // the sky, but the dwell's box stops at the lost limit, so its clutter stays bounded.
        let mut t = track_at(10_000.0, 0.0, 1);
        t.filter.p = Covariance::from_diagonal(&nalgebra::Vector4::new(2.5e7, 2.5e7, 1.0, 1.0));
        let s = scenario(AssociationRule::Jpda);
        let model = OriginModel::new(&s).unwrap();
        let sensor = TrackingSensor::new(&s.measurement, &s.beam_misalignment);
        let q = process_noise(2.5, 16.0);
        let mut tracker = Tracker::new(1);
        tracker.insert(0, t);
        let mut ws = Workspace::default();
        let mut most = 0;
        for seed in 0..200 {
            let mut trk = tracker.clone();
            let mut rng = StreamRng::new(seed, 0);
            model.run_slot(
                &mut trk,
                &[1e-5],
                &[],
                &sensor,
                &[],
                2.5,
                &q,
                &mut ws,
                &mut rng,
            );
            most = most.max(ws.returns.len());
            for r in &ws.returns {
                assert!((r.z[0] - 10_000.0).abs() <= model.max_half_width_rad * 10_000.0 + 1e-6);
                assert!(r.z[1].abs() <= model.max_half_width_rad + 1e-12);
            }
        }
        // λ V at the limit: 1e-3 / (15 m · 2°) × (2 · 1059 m) × (2 · 0.106 rad) ≈ 0.86.
        assert!(most <= 12, "{most} false alarms in one dwell");
    }

    #[test]
    fn a_far_track_is_not_in_the_cluster_and_coasts() {
        let tracks = [(0, track_at(5000.0, 0.0, 1)), (1, track_at(0.0, 5000.0, 2))];
        let targets = [still(1, 5000.0, 0.0), still(2, 0.0, 5000.0)];
        let tracker = one_slot(AssociationRule::Jpda, 2, &tracks, &targets, &[1.0, 0.0], 1);
        let t = tracker.track_slots();
        assert_eq!(t[0].unwrap().unmeasured, 0);
        // Not dwelled on and not illuminated: unmeasured, but not a missed dwell.
        assert_eq!((t[1].unwrap().unmeasured, t[1].unwrap().missed), (1, 0));
    }
}
