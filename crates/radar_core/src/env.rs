//! One radar as a reinforcement-learning environment (docs/model.md §6).
//!
//! Within slot `t` the order is fixed: execute the dwells (track updates and costs), then the
//! scan (detections, initiation, new tracks), then utility and reward with `λ_t`, then
//! `λ_{t+1}`; finally the truth moves to slot `t + 1`, targets that exit are removed (with
//! their tracks) and new targets appear. The observation returned after slot `t` is
//! `[w_n c_t^n]_n, [τ_t^n]_n, λ_{t+1}` (the paper's `s_{t+1}`), with zeros for slots that are
//! empty at the start of slot `t + 1`.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::budget::{self, DualVariable};
use crate::config::{InterferenceRegion, Scenario, WeightsConfig};
use crate::dynamics::Target;
use crate::error::{ActionError, BufferError, Result};
use crate::gospa::{Gospa, GospaSolver};
use crate::initiation::{Buffer, Initiator};
use crate::origin::{SlotAssociation, Workspace as OriginWorkspace};
use crate::randomize::Features;
use crate::rng::{RandomSource, StreamRng};
use crate::scan::{Detection, ScanContext, scan};
use crate::tracker::{DwellContext, DwellOutcome, Track, Tracker, execute_dwell};
use crate::types::Position;

pub use crate::model::Model;
pub use crate::observation::{Observation, Segment};

/// Per-step metrics of one radar.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Utility `U_t`.
    pub utility: f64,
    /// Weighted tracking cost `Σ w_n c_t^n` (m²).
    pub tracking_cost: f64,
    /// Targets present without a confirmed track, `N_miss,t`.
    pub n_miss: u32,
    /// Executed tracking fraction `Σ τ_n / T0` (after masking and scaling).
    pub budget_fraction: f64,
    /// Requested fraction: the raw action's sum over `T0`.
    pub requested_fraction: f64,
    /// `λ_t`, the multiplier that priced this step's reward.
    pub lagrange_multiplier: f64,
    /// True targets present in slot `t`.
    pub targets_present: u32,
    /// Confirmed tracks at the end of slot `t` (false tracks included).
    pub tracks: u32,
    /// Tracks confirmed in slot `t`.
    pub confirmations: u32,
    /// Scan time `τ_s` (s).
    pub scan_time_s: f64,
    /// Measurements the filter rejected as numerically unusable (normally 0).
    pub rejected_measurements: u32,
    /// The largest cost `c_n` (unweighted, m²) among the slot's tracks; 0 with none.
    pub max_track_cost: f64,
    /// Tracks the deletion rule ended at the end of slot `t` (docs/model.md §5), those that
    /// went with their target's exit aside.
    pub lost_tracks: u32,
    /// GOSPA (m) between the tracks' estimates and the targets' positions after slot `t`
    /// (`association`, docs/model.md §11); 0 when not scored (`association.scores()`, which a
    /// report checks before it reads these).
    #[serde(default)]
    pub gospa: f64,
    /// GOSPA's localisation part `Σ d²` (m²).
    #[serde(default)]
    pub gospa_localisation: f64,
    /// GOSPA's missed-target part, `c²/2` per target without a track within `c` (m²).
    #[serde(default)]
    pub gospa_missed: f64,
    /// GOSPA's false-track part, `c²/2` per track without a target within `c` (m²).
    #[serde(default)]
    pub gospa_false: f64,
    /// Tracks whose GOSPA assignment moved to another target in slot `t` (0 when not scored).
    #[serde(default)]
    pub track_swaps: u32,
    /// JPDA dwells past `association.max_joint_events`, associated by GNN instead.
    #[serde(default)]
    pub association_fallbacks: u32,
}

/// A track confirmed in the last step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confirmation {
    /// The track slot it was given.
    pub track_slot: usize,
    /// Its target (`None`: a false track).
    pub target_id: Option<u32>,
    /// Slots from the target's first slot to the confirmation, `T_init`.
    pub initiation_slots: Option<u32>,
}

/// The outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// Reward `r_t = U_t − λ_t (Σ τ/T0 − Θmax)`.
    pub reward: f64,
    /// Always false: the task has no terminal state.
    pub terminated: bool,
    /// The episode reached `time.episode_slots`.
    pub truncated: bool,
    /// The step's metrics.
    pub metrics: StepMetrics,
}

/// One simulated radar.
///
/// It serialises (for [`crate::snapshot`]) as its [`EnvState`]: everything but the shared
/// model.
#[derive(Debug, Clone, Serialize)]
pub struct RadarEnv<R = StreamRng> {
    #[serde(skip)]
    model: Arc<Model>,
    stream: u64,
    sim: Sim<R>,
}

/// The state of one [`RadarEnv`] without its model, as a snapshot holds it: the random
/// stream's position, truth, tracks, initiation buffers, λ, the slot and the last step's
/// outputs. [`RadarEnv::from_state`] checks it against a model before using it.
#[derive(Debug, Clone, Deserialize)]
pub struct EnvState<R> {
    stream: u64,
    sim: Sim<R>,
}

/// The simulation state of one radar; the shared [`Model`] is passed in, so that stepping
/// touches no reference count shared between threads.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Sim<R> {
    rng: R,
    slot: u32,
    /// The episode's drawn weights and regions (`[randomize]`); absent from the snapshot of a
    /// scenario that randomises nothing, so such snapshots are as before.
    #[serde(default, skip_serializing_if = "Features::is_scenario")]
    features: Features,
    targets: Vec<Target>,
    next_id: u32,
    tracker: Tracker,
    initiator: Initiator,
    dual: DualVariable,
    obs_cost: Vec<f64>,
    obs_dwell: Vec<f64>,
    dwell: Vec<f64>,
    detections: Vec<Detection>,
    confirmations: Vec<Confirmation>,
    metrics: StepMetrics,
    /// Buffers of the association and GOSPA (no state: rebuilt on use), boxed and made on
    /// first use, so that a radar of the paper's model stays as small in memory as before.
    #[serde(skip)]
    scratch: Option<Box<Scratch>>,
}

/// Reusable buffers of a step that hold no state between steps.
#[derive(Debug, Clone, Default)]
struct Scratch {
    origin: OriginWorkspace,
    gospa: GospaSolver,
    track_positions: Vec<Position>,
    target_positions: Vec<Position>,
}

impl RadarEnv<StreamRng> {
    /// An env on stream `stream` of `seed`, reset.
    pub fn new(model: Arc<Model>, seed: u64, stream: u64) -> Self {
        let mut env = Self::with_source(model, StreamRng::new(seed, stream));
        env.stream = stream;
        env
    }

    /// Starts a new episode; `Some(seed)` reseeds this env's stream, `None` continues it.
    pub fn reset(&mut self, seed: Option<u64>) {
        if let Some(seed) = seed {
            self.sim.rng = StreamRng::new(seed, self.stream);
        }
        self.restart();
    }

    /// Starts a new episode on stream `stream` of `seed`, which this env keeps from now on
    /// (a later `reset(Some(s))` restarts stream `stream` of `s`).
    pub fn reset_on_stream(&mut self, seed: u64, stream: u64) {
        self.stream = stream;
        self.reset(Some(seed));
    }
}

impl<R: RandomSource> RadarEnv<R> {
    /// An env drawing from `rng`, reset.
    pub fn with_source(model: Arc<Model>, rng: R) -> Self {
        let s = model.scenario();
        let n = s.max_tracks();
        let sim = Sim {
            tracker: Tracker::new(n),
            initiator: Initiator::from_config(&s.initiation),
            dual: DualVariable::new(&s.dual),
            obs_cost: vec![0.0; n],
            obs_dwell: vec![0.0; n],
            dwell: vec![0.0; n],
            detections: Vec::new(),
            confirmations: Vec::new(),
            metrics: StepMetrics::default(),
            scratch: None,
            targets: Vec::new(),
            next_id: model.first_free_id,
            slot: 0,
            features: Features::default(),
            rng,
        };
        let mut env = Self {
            model,
            stream: 0,
            sim,
        };
        env.restart();
        env
    }

    /// The env whose state `state` is, running `model`: refused (naming what does not fit)
    /// unless the state has the shape `model` gives, so that a state from another scenario or
    /// a damaged one cannot make a later step index out of bounds.
    pub fn from_state(model: Arc<Model>, state: EnvState<R>) -> Result<Self, String> {
        state.sim.check(&model)?;
        Ok(Self {
            model,
            stream: state.stream,
            sim: state.sim,
        })
    }

    /// Starts a new episode on the current random stream (`Sim::restart` documents the draws).
    pub fn restart(&mut self) {
        self.sim.restart(&self.model);
    }

    /// Checks an action without touching the env: `N` finite, non-negative dwell times.
    pub fn validate_action(&self, action: &[f64], env_index: usize) -> Result<(), ActionError> {
        validate_action(action, self.model.scenario.max_tracks(), env_index)
    }

    /// One slot with dwell times `action` (s, by track slot). Entries of empty slots are set
    /// to 0; if the rest sum to more than `T0` they are scaled to sum to `T0`.
    pub fn step(&mut self, action: &[f64]) -> Result<StepResult, ActionError> {
        self.validate_action(action, 0)?;
        Ok(self.step_unchecked(action))
    }

    /// [`Self::step`] for an action already validated.
    pub(crate) fn step_unchecked(&mut self, action: &[f64]) -> StepResult {
        self.sim.step(&self.model, action)
    }

    /// Writes the current observation of kind `kind` into `out`, which must hold
    /// `kind.len(scenario)` entries.
    pub fn write_observation(&self, kind: Observation, out: &mut [f64]) -> Result<(), BufferError> {
        let expected = kind.len(self.scenario());
        if out.len() != expected {
            return Err(BufferError {
                name: "observation",
                expected,
                got: out.len(),
            });
        }
        self.write_observation_unchecked(kind, out);
        Ok(())
    }

    /// [`Self::write_observation`] into a buffer of the right length.
    pub(crate) fn write_observation_unchecked(&self, kind: Observation, out: &mut [f64]) {
        kind.write(
            &self.sim.obs_cost,
            &self.sim.obs_dwell,
            self.sim.dual.value(),
            out,
        );
    }

    /// The model this env runs.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The scenario this env runs.
    pub fn scenario(&self) -> &Scenario {
        &self.model.scenario
    }

    /// The current slot index `t` (the next step simulates slot `t`).
    pub fn slot(&self) -> u32 {
        self.sim.slot
    }

    /// Truth targets present in the current slot.
    pub fn targets(&self) -> &[Target] {
        &self.sim.targets
    }

    /// Track slots (posterior of the last step, or empty).
    pub fn tracks(&self) -> &[Option<Track>] {
        self.sim.tracker.track_slots()
    }

    /// Initiation buffers.
    pub fn buffers(&self) -> &[Buffer] {
        self.sim.initiator.buffers()
    }

    /// The number of tentative initiation buffers ([`Initiator::tentative`]).
    pub fn tentative_buffers(&self) -> usize {
        self.sim.initiator.tentative()
    }

    /// Tracks confirmed in the last step.
    pub fn confirmations(&self) -> &[Confirmation] {
        &self.sim.confirmations
    }

    /// Metrics of the last step.
    pub fn metrics(&self) -> &StepMetrics {
        &self.sim.metrics
    }

    /// The current λ (the one that prices the next action).
    pub fn lagrange_multiplier(&self) -> f64 {
        self.sim.dual.value()
    }

    /// Sets λ, e.g. to continue a training run; negative values clamp to 0.
    pub fn set_lagrange_multiplier(&mut self, lambda: f64) {
        self.sim.dual.set_value(lambda);
    }

    /// The random source (e.g. to ask a replayed noise sequence whether it ran out).
    pub fn source(&self) -> &R {
        &self.sim.rng
    }

    /// The weights rule of the current episode (the scenario's unless `[randomize]` drew one).
    pub fn weights(&self) -> &WeightsConfig {
        self.sim.features.weights(&self.model.scenario)
    }

    /// The interference regions of the current episode (the scenario's unless `[randomize]`
    /// drew them).
    pub fn interference(&self) -> &[InterferenceRegion] {
        self.sim.features.interference(&self.model.scenario)
    }

    /// The current episode's weights rule and interference regions as TOML, in the scenario
    /// file's form (a `[weights]` table and `[[interference]]` entries).
    ///
    /// # Panics
    /// Never: both have a TOML form.
    pub fn features_toml(&self) -> String {
        #[derive(Serialize)]
        struct InForce<'a> {
            weights: &'a WeightsConfig,
            interference: &'a [InterferenceRegion],
        }
        toml::to_string(&InForce {
            weights: self.weights(),
            interference: self.interference(),
        })
        .expect("weights and regions always serialise")
    }

    /// Executed dwell times of the last step (s, by slot).
    pub fn executed_dwells(&self) -> &[f64] {
        &self.sim.dwell
    }
}

impl<R> Sim<R> {
    /// Whether this state fits `model`: its sizes, the settings it copies from the scenario,
    /// and the orderings a step relies on (a target cannot have appeared after the current
    /// slot). The numbers themselves are taken as they are.
    fn check(&self, model: &Model) -> Result<(), String> {
        let s = &model.scenario;
        let n = s.max_tracks();
        let sizes = [
            ("track slots", self.tracker.track_slots().len()),
            ("observed costs", self.obs_cost.len()),
            ("observed dwells", self.obs_dwell.len()),
            ("executed dwells", self.dwell.len()),
        ];
        if let Some((name, len)) = sizes.iter().find(|(_, len)| *len != n) {
            return Err(format!("{len} {name}, the scenario has {n} track slots"));
        }
        if self.confirmations.len() > n || self.confirmations.iter().any(|c| c.track_slot >= n) {
            return Err(format!("confirmations do not fit {n} track slots"));
        }
        self.initiator
            .check_like(&Initiator::from_config(&s.initiation), self.slot)?;
        if self.dual.settings() != &s.dual {
            return Err("the dual variable's settings differ from the scenario's".into());
        }
        if self.slot > s.time.episode_slots {
            return Err(format!(
                "slot {} is past the episode's {} slots",
                self.slot, s.time.episode_slots
            ));
        }
        if let Some(t) = self.targets.iter().find(|t| t.first_slot > self.slot) {
            return Err(format!(
                "target {} appears in slot {}, after the current slot {}",
                t.id, t.first_slot, self.slot
            ));
        }
        if self.next_id < model.first_free_id {
            return Err(format!(
                "next target id {} is below the scenario's first free id {}",
                self.next_id, model.first_free_id
            ));
        }
        Ok(())
    }
}

impl<R: RandomSource> Sim<R> {
    /// Starts a new episode.
    ///
    /// Draw order: the episode's features (none unless the scenario randomises them; see
    /// [`Features::draw`]), the number of initial targets (one uniform, only if the scenario's
    /// range of initial targets is not a single value), four uniforms per initial target (and
    /// its companion's draws, [`Target::companion`]), then slot 0's spawn try (see
    /// `Sim::advance`).
    fn restart(&mut self, model: &Model) {
        self.features = Features::draw(&model.scenario, &mut self.rng);
        self.slot = 0;
        self.targets.clear();
        self.next_id = model.first_free_id;
        self.tracker.clear();
        self.initiator.clear();
        self.dual.reset();
        self.obs_cost.iter_mut().for_each(|v| *v = 0.0);
        self.obs_dwell.iter_mut().for_each(|v| *v = 0.0);
        self.confirmations.clear();
        let spawn = &model.scenario.spawn;
        let count = if spawn.initial_targets_max > spawn.initial_targets_min {
            self.rng
                .integer_in(spawn.initial_targets_min, spawn.initial_targets_max)
        } else {
            spawn.initial_targets_min
        };
        for _ in 0..count {
            let id = self.take_id();
            let target = Target::spawn(id, 0, spawn, &mut self.rng);
            self.push_spawned(target, model);
        }
        self.appear(model, 0);
        self.metrics = StepMetrics {
            lagrange_multiplier: self.dual.value(),
            targets_present: self.targets.len() as u32,
            ..StepMetrics::default()
        };
    }

    fn take_id(&mut self) -> u32 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// Targets that appear in `slot`: scripted and arc targets due then, and a random spawn
    /// try when `slot` is a multiple of `spawn.interval_slots` (one uniform, and four more if
    /// a target spawns, then its companion's draws, [`Target::companion`]).
    fn appear(&mut self, model: &Model, slot: u32) {
        let s = &model.scenario;
        for spec in s.targets.iter().filter(|t| t.appear_slot == slot) {
            let id = spec.id.unwrap_or_else(|| self.take_id());
            self.targets
                .push(Target::from_scripted(id, spec, s.spawn.max_age_slots));
        }
        for spec in s.arc_targets.iter().filter(|t| t.appear_slot == slot) {
            let id = spec.id.unwrap_or_else(|| self.take_id());
            self.targets
                .push(Target::from_arc(id, spec, s.spawn.max_age_slots));
        }
        if s.spawn.enabled
            && slot % s.spawn.interval_slots == 0
            && self.rng.uniform() < s.spawn.probability
        {
            let id = self.take_id();
            let target = Target::spawn(id, slot, &s.spawn, &mut self.rng);
            self.push_spawned(target, model);
        }
    }

    /// Adds a spawned target and, when the spawn model pairs it ([`Target::companion`]), its
    /// companion.
    fn push_spawned(&mut self, target: Target, model: &Model) {
        let s = &model.scenario;
        let next = self.next_id;
        let companion = target.companion(next, s.time.revisit_interval_s, &s.spawn, &mut self.rng);
        self.targets.push(target);
        if let Some(c) = companion {
            self.take_id();
            self.targets.push(c);
        }
    }

    /// One slot with a validated action.
    fn step(&mut self, model: &Model, action: &[f64]) -> StepResult {
        let s = &model.scenario;
        let t0 = s.time.revisit_interval_s;
        let requested = action.iter().sum::<f64>() / t0;
        // 1. The action as executed: empty slots masked, an over-budget request scaled.
        let occupied = self.tracker.track_slots().iter().map(Option::is_some);
        let executed = budget::execute(action, occupied, t0, &mut self.dwell);
        // 2. The dwells: every track predicted, measured if illuminated, costed.
        let dwelt = self.run_dwells(model);
        // 3. The scan in the rest of the slot, initiation, and new tracks.
        let scan_time = (t0 - executed).max(0.0);
        self.run_scan(model, scan_time);
        self.confirm_tracks(model);
        // 4. Utility and reward priced with λ_t, then λ_{t+1}.
        let weighted_cost = self.tracker.weigh(self.features.weights(s));
        let n_miss = self.untracked_targets();
        let budget_fraction = executed / t0;
        let utility = budget::utility(weighted_cost, n_miss, s.reward.miss_penalty);
        let lambda = self.dual.value();
        let reward = budget::reward(utility, lambda, budget_fraction, s.reward.budget_limit);
        self.dual
            .update(budget::violation(budget_fraction, s.reward.budget_limit));
        self.metrics = StepMetrics {
            utility,
            tracking_cost: weighted_cost,
            n_miss,
            budget_fraction,
            requested_fraction: requested,
            lagrange_multiplier: lambda,
            targets_present: self.targets.len() as u32,
            tracks: self.tracker.len() as u32,
            confirmations: self.confirmations.len() as u32,
            scan_time_s: scan_time,
            rejected_measurements: dwelt.rejected,
            max_track_cost: self.tracker.max_cost(),
            lost_tracks: 0,
            association_fallbacks: dwelt.fallbacks,
            ..StepMetrics::default()
        };
        if s.association.scores() {
            self.score_gospa(s.association.gospa_cutoff_m);
        }

        // 5. The truth moves to slot t + 1, exits, deletions and new targets.
        self.metrics.lost_tracks = self.advance(model);
        self.record_observation();
        StepResult {
            reward,
            terminated: false,
            truncated: self.slot >= s.time.episode_slots,
            metrics: self.metrics,
        }
    }

    /// `N_miss`: targets present without a confirmed track.
    fn untracked_targets(&self) -> u32 {
        let tracked = self
            .targets
            .iter()
            .filter(|t| self.tracker.tracks_target(t.id))
            .count();
        (self.targets.len() - tracked) as u32
    }

    fn run_dwells(&mut self, model: &Model) -> SlotAssociation {
        let s = &model.scenario;
        let regions = self.features.interference(s);
        if let Some(origin) = &model.origin {
            return origin.run_slot(
                &mut self.tracker,
                &self.dwell,
                &self.targets,
                &model.sensor,
                regions,
                s.time.revisit_interval_s,
                &model.q,
                &mut self.scratch.get_or_insert_with(Box::default).origin,
                &mut self.rng,
            );
        }
        let ctx = DwellContext {
            dt: s.time.revisit_interval_s,
            q: &model.q,
            sensor: &model.sensor,
            regions,
        };
        let mut rejected = 0;
        for (track, &dwell) in self.tracker.track_slots_mut().iter_mut().zip(&self.dwell) {
            let Some(track) = track else { continue };
            let target = track
                .target_id
                .and_then(|id| self.targets.iter().find(|t| t.id == id));
            if execute_dwell(track, dwell, target, &ctx, &mut self.rng) == DwellOutcome::Rejected {
                rejected += 1;
            }
        }
        SlotAssociation {
            rejected,
            fallbacks: 0,
        }
    }

    /// GOSPA between the tracks' posterior positions and the targets' true ones in this slot,
    /// and the track swaps its assignment shows: a track assigned to a target other than the
    /// one it was last assigned (its `identity`) has swapped. Into `self.metrics`.
    fn score_gospa(&mut self, cutoff_m: f64) {
        let sc = self.scratch.get_or_insert_with(Box::default);
        sc.track_positions.clear();
        sc.track_positions.extend(
            self.tracker
                .track_slots()
                .iter()
                .flatten()
                .map(|t| t.filter.position()),
        );
        sc.target_positions.clear();
        sc.target_positions
            .extend(self.targets.iter().map(Target::position));
        let g: Gospa = sc
            .gospa
            .compute(&sc.track_positions, &sc.target_positions, cutoff_m);
        let mut swaps = 0;
        for (i, track) in self
            .tracker
            .track_slots_mut()
            .iter_mut()
            .flatten()
            .enumerate()
        {
            if let Some(j) = sc.gospa.assigned(i) {
                let id = self.targets[j].id;
                if track.identity.is_some_and(|old| old != id) {
                    swaps += 1;
                }
                track.identity = Some(id);
            }
        }
        let m = &mut self.metrics;
        (m.gospa, m.gospa_localisation, m.gospa_missed, m.gospa_false) =
            (g.distance, g.localisation, g.missed, g.false_tracks);
        m.track_swaps = swaps;
    }

    fn run_scan(&mut self, model: &Model, scan_time: f64) {
        let s = &model.scenario;
        let ctx = ScanContext {
            measurement: &s.measurement,
            scan: &s.scan,
            regions: self.features.interference(s),
        };
        self.detections.clear();
        let tracker = &self.tracker;
        scan(
            &model.scan,
            &ctx,
            scan_time,
            &self.targets,
            |t| model.tracked.skips(t, tracker),
            &mut self.rng,
            &mut self.detections,
        );
        model.tracked.drop_tracked(&mut self.detections, tracker);
        self.initiator.scan(&self.detections, self.slot);
    }

    /// Gives free slots to confirmed buffers in FCFS order.
    fn confirm_tracks(&mut self, model: &Model) {
        self.confirmations.clear();
        let s = &model.scenario;
        while let Some(track_slot) = self.tracker.free_track_slot() {
            let Some(buffer) = self.initiator.pop_confirmed() else {
                break;
            };
            if model.tracked.is_duplicate(&buffer, &self.tracker) {
                continue;
            }
            let track = Track::from_buffer(
                &buffer,
                self.slot,
                s.time.revisit_interval_s,
                &model.q,
                &s.tracker,
            );
            let initiation_slots = buffer
                .target_id
                .and_then(|id| self.targets.iter().find(|t| t.id == id))
                .map(|t| self.slot - t.first_slot);
            self.tracker.insert(track_slot, track);
            self.confirmations.push(Confirmation {
                track_slot,
                target_id: buffer.target_id,
                initiation_slots,
            });
        }
    }

    /// Moves the truth to the next slot, removes exited targets and their tracks, applies
    /// the deletion rule, and lets new targets appear; returns the tracks the rule deleted.
    fn advance(&mut self, model: &Model) -> u32 {
        let s = &model.scenario;
        let dt = s.time.revisit_interval_s;
        for target in &mut self.targets {
            target.advance(dt, s.motion.truth_process_noise, &mut self.rng);
        }
        let exit_range = s.spawn.exit_range_m;
        let tracker = &mut self.tracker;
        self.targets.retain(|t| {
            let exited = t.has_exited(exit_range);
            if exited {
                model.deleter.target_exited(tracker, t.id);
            }
            !exited
        });
        let lost = model.deleter.delete_lost(&mut self.tracker, dt, &model.q);
        self.slot += 1;
        self.appear(model, self.slot);
        lost
    }

    /// A slot that was empty when the action was taken (a track confirmed this step) has a
    /// masked dwell of 0, so the executed dwells can be copied as they are.
    fn record_observation(&mut self) {
        for (k, slot) in self.tracker.track_slots().iter().enumerate() {
            (self.obs_cost[k], self.obs_dwell[k]) = match slot {
                Some(track) => (track.weight * track.cost, self.dwell[k]),
                None => (0.0, 0.0),
            };
        }
    }
}

/// Checks `N` finite, non-negative dwell times.
pub fn validate_action(action: &[f64], n: usize, env: usize) -> Result<(), ActionError> {
    if action.len() != n {
        return Err(ActionError::WrongLength {
            expected: n,
            got: action.len(),
        });
    }
    for (track_slot, &value) in action.iter().enumerate() {
        if !value.is_finite() {
            return Err(ActionError::NonFinite {
                env,
                track_slot,
                value,
            });
        }
        if value < 0.0 {
            return Err(ActionError::Negative {
                env,
                track_slot,
                value,
            });
        }
    }
    Ok(())
}
