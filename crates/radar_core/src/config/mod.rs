//! The scenario: every parameter of the simulated radar, with `docs/model.md`'s defaults.
//!
//! A scenario is read from TOML (the format Python and Rust share). Every section and every
//! field is optional and falls back to the default documented on it; unknown keys are
//! rejected. [`Scenario::validate`] checks every value and names the first offending field.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

mod validate;

/// A complete scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// Free-form name, shown in results.
    pub name: String,
    /// Slot length and episode length.
    pub time: TimeConfig,
    /// Process noise of the truth and of the filter.
    pub motion: MotionConfig,
    /// The random target spawn model.
    pub spawn: SpawnConfig,
    /// The tracking-dwell measurement model.
    pub measurement: MeasurementConfig,
    /// The surveillance scan: radar equation, beams, detection, false alarms.
    pub scan: ScanConfig,
    /// M-of-N track initiation.
    pub initiation: InitiationConfig,
    /// Confirmed tracks: slots, initial covariance, deletion.
    pub tracker: TrackerConfig,
    /// Tracking priorities `w_n`.
    pub weights: WeightsConfig,
    /// Beam misalignment loss (Case III).
    pub beam_misalignment: BeamMisalignmentConfig,
    /// Rectangular regions that inflate the measurement noise (Case IV).
    pub interference: Vec<InterferenceRegion>,
    /// Utility and budget constraint.
    pub reward: RewardConfig,
    /// The dual variable λ.
    pub dual: DualConfig,
    /// The discrete action grid of the per-target agents.
    pub action: ActionConfig,
    /// Constant-velocity targets with a fixed appearance slot.
    pub targets: Vec<ScriptedTarget>,
    /// Targets on a circular arc around the radar (Case III).
    pub arc_targets: Vec<ArcTarget>,
    /// Per-episode random weights and interference regions (a training distribution).
    pub randomize: RandomizeConfig,
}

/// Slot length and episode length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimeConfig {
    /// Revisit interval `T0` (s): the physical length of one slot. Default 2.5.
    pub revisit_interval_s: f64,
    /// Slots per episode; the episode is truncated after this many steps. Default 2000.
    pub episode_slots: u32,
}

impl Default for TimeConfig {
    fn default() -> Self {
        Self {
            revisit_interval_s: 2.5,
            episode_slots: 2000,
        }
    }
}

/// Process noise of the truth and of the filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionConfig {
    /// `σ²_w` of the filter's white-acceleration model (m²/s⁴). Default 16.
    pub filter_process_noise: f64,
    /// `σ²_w` of the truth (m²/s⁴); 0 gives deterministic constant velocity. Default 0.
    pub truth_process_noise: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            filter_process_noise: 16.0,
            truth_process_noise: 0.0,
        }
    }
}

/// The random spawn model (paper, "Target Spawning Model").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpawnConfig {
    /// Whether random targets spawn at all. Default true.
    pub enabled: bool,
    /// A spawn is tried at every slot `t` with `t mod interval_slots = 0`. Default 100.
    pub interval_slots: u32,
    /// Probability that a try spawns a target. Default 0.03.
    pub probability: f64,
    /// Lower bound of the initial range (m). Default 5000.
    pub range_min_m: f64,
    /// Upper bound of the initial range (m). Default 15000.
    pub range_max_m: f64,
    /// Lower bound of the speed (m/s). Default 0.5.
    pub speed_min_mps: f64,
    /// Upper bound of the speed (m/s). Default 2.
    pub speed_max_mps: f64,
    /// Fewest targets present at reset (drawn uniformly between min and max). Default 0.
    pub initial_targets_min: u32,
    /// Most targets present at reset. Default 0.
    pub initial_targets_max: u32,
    /// A target is removed once its age (slots since it appeared) exceeds this. Default 3000.
    pub max_age_slots: u32,
    /// A target is removed once its range exceeds this (m). Default 20000.
    pub exit_range_m: f64,
}

impl Default for SpawnConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            interval_slots: 100,
            probability: 0.03,
            range_min_m: 5000.0,
            range_max_m: 15000.0,
            speed_min_mps: 0.5,
            speed_max_mps: 2.0,
            initial_targets_min: 0,
            initial_targets_max: 0,
            max_age_slots: 3000,
            exit_range_m: 20_000.0,
        }
    }
}

/// The tracking-dwell measurement model (paper, "Measurement Model").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeasurementConfig {
    /// Reference SNR `SNR0` (linear). Default 2.492 (3.97 dB), fitted by the case calibration on the
    /// paper's baseline Table (`docs/case-calibration.md`); 1 (0 dB) is the uncalibrated override.
    pub snr0: f64,
    /// Reference range `r0` (m). Default 3000.
    pub reference_range_m: f64,
    /// Reference dwell `τ0` (s). Default 1.
    pub reference_dwell_s: f64,
    /// Reference range variance `σ²_r0` (m²). Default 16.
    pub range_noise_var_m2: f64,
    /// Reference azimuth variance `σ²_θ0` (rad²). Default 1e-6.
    pub azimuth_noise_var_rad2: f64,
    /// Dwells shorter than this (s) count as no dwell. Default 1e-6.
    pub min_dwell_s: f64,
}

impl Default for MeasurementConfig {
    fn default() -> Self {
        Self {
            snr0: 2.492,
            reference_range_m: 3000.0,
            reference_dwell_s: 1.0,
            range_noise_var_m2: 16.0,
            azimuth_noise_var_rad2: 1e-6,
            min_dwell_s: 1e-6,
        }
    }
}

/// How scan detections of already tracked targets are recognised and dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DropTracked {
    /// By truth identity (the paper's reliable-association assumption).
    Truth,
    /// By a distance gate around each confirmed track's estimated position.
    Gate,
}

/// The surveillance scan (paper, "Radar Scanning Model").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScanConfig {
    /// Transmit power `Pt` (W). Default 10.
    pub transmit_power_w: f64,
    /// Transmit gain `Gt` (dB). Default 30.
    pub transmit_gain_db: f64,
    /// Receive gain `Gr` (dB). Default 30.
    pub receive_gain_db: f64,
    /// Wavelength `λ` (m). Default 0.03.
    pub wavelength_m: f64,
    /// Radar cross section `σ` (m²). Default 1.
    pub rcs_m2: f64,
    /// System loss `L` (dB). Default 10.
    pub system_loss_db: f64,
    /// System temperature `Ts` (K). Default 500.
    pub system_temperature_k: f64,
    /// Angle between adjacent scan beams `φ` (degrees); 360/φ beams. Default 2.
    pub beam_spacing_deg: f64,
    /// Per-cell false-alarm probability used to build the Pd table. Default 1e-3.
    pub pfa: f64,
    /// Pulses integrated per beam in Shnidman's equation. Default 1.
    pub n_pulses: u32,
    /// Swerling case 0–4 (0 = non-fluctuating). Default 1.
    pub swerling: u8,
    /// Probability `P_f` of one false detection per scan, uniform over the disc. Default 1e-3.
    pub false_alarm_probability: f64,
    /// Radius of the surveilled disc for false alarms (m). Default 20000.
    pub surveillance_radius_m: f64,
    /// How detections of tracked targets are dropped. Default `truth`.
    pub drop_tracked: DropTracked,
    /// Gate radius (m) of `drop_tracked = "gate"`. Default 100.
    pub drop_gate_m: f64,
}

impl Default for ScanConfig {
    fn default() -> Self {
        Self {
            transmit_power_w: 10.0,
            transmit_gain_db: 30.0,
            receive_gain_db: 30.0,
            wavelength_m: 0.03,
            rcs_m2: 1.0,
            system_loss_db: 10.0,
            system_temperature_k: 500.0,
            beam_spacing_deg: 2.0,
            pfa: 1e-3,
            n_pulses: 1,
            swerling: 1,
            false_alarm_probability: 1e-3,
            surveillance_radius_m: 20_000.0,
            drop_tracked: DropTracked::Truth,
            drop_gate_m: 100.0,
        }
    }
}

/// M-of-N track initiation (paper, "M-of-N Track Initiation Model").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitiationConfig {
    /// Detections `M` needed in the window. Default 3.
    pub m: u32,
    /// Window length `N` in scans. Default 4.
    pub n: u32,
    /// Association gate `T_d` (m). Default 100.
    pub gate_m: f64,
    /// Most tentative buffers at once `K`. Default 10.
    pub max_buffers: u32,
}

impl Default for InitiationConfig {
    fn default() -> Self {
        Self {
            m: 3,
            n: 4,
            gate_m: 100.0,
            max_buffers: 10,
        }
    }
}

/// When a confirmed track is deleted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Deletion {
    /// The paper's rule: in the slot its target is removed; a false track after
    /// `max_missed_dwells` slots without a measurement.
    Truth,
    /// `truth`, and a track the radar can no longer use is lost (docs/model.md §5): one that
    /// has gone `lost_unmeasured_slots` slots in a row without a measurement and whose
    /// one-slot prediction has an azimuth standard deviation above `lost_beamwidths` beam
    /// widths (`scan.beam_spacing_deg`), and one predicted beyond `deletion_range_m`.
    Lost,
    /// After `max_missed_dwells` consecutive dwells without a measurement, or when the
    /// predicted range exceeds `deletion_range_m` (what a real radar can observe).
    MissedDwells,
}

/// Confirmed tracks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// Most confirmed tracks `N`: the length of the action vector. Default 5.
    pub max_tracks: u32,
    /// Initial position variance of a new track (m²). Default 1e4.
    pub initial_position_var_m2: f64,
    /// Initial velocity variance of a new track (m²/s²). Default 100.
    pub initial_velocity_var_m2ps2: f64,
    /// Deletion rule. Default `lost`.
    pub deletion: Deletion,
    /// Consecutive dwells (or slots, for a false track) without a measurement before
    /// deletion. Default 3.
    pub max_missed_dwells: u32,
    /// Predicted range beyond which `lost` and `missed_dwells` deletion drop a track (m).
    /// Default 21000.
    pub deletion_range_m: f64,
    /// Under `lost` deletion, the azimuth standard deviation of a track's prediction, in beam
    /// widths, beyond which an unmeasured track is lost. Default 1.
    pub lost_beamwidths: f64,
    /// Under `lost` deletion, the consecutive slots without a measurement before a track can
    /// be lost. Default 3.
    pub lost_unmeasured_slots: u32,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            max_tracks: 5,
            initial_position_var_m2: 1e4,
            initial_velocity_var_m2ps2: 100.0,
            deletion: Deletion::Lost,
            max_missed_dwells: 3,
            deletion_range_m: 21_000.0,
            lost_beamwidths: 1.0,
            lost_unmeasured_slots: 3,
        }
    }
}

/// Which priority rule sets `w_n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeightKind {
    /// `w_n = 1` (Cases I, III, IV).
    Equal,
    /// Case II: higher weight near the radar or the asset.
    Asset,
}

/// Tracking priorities (paper, Case II, eq. `case2:weights`).
///
/// With `d` the smaller of the estimated distances to the radar and to the asset:
/// `w = min(max_weight, base_weight + distance_scale_m / d)` if `d ≤ near_radius_m`, else
/// `far_weight`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WeightsConfig {
    /// The rule. Default `equal`.
    pub kind: WeightKind,
    /// Asset position (m). Default (2500, −10000).
    pub asset_position_m: [f64; 2],
    /// Radius of the high-priority zones (m). Default 10000.
    pub near_radius_m: f64,
    /// Cap of the weight. Default 10.
    pub max_weight: f64,
    /// Weight offset inside the zone. Default 4.
    pub base_weight: f64,
    /// Distance scale of the inverse-distance term (m). Default 10000.
    pub distance_scale_m: f64,
    /// Weight outside the zones. Default 1.
    pub far_weight: f64,
}

impl Default for WeightsConfig {
    fn default() -> Self {
        Self {
            kind: WeightKind::Equal,
            asset_position_m: [2500.0, -10_000.0],
            near_radius_m: 10_000.0,
            max_weight: 10.0,
            base_weight: 4.0,
            distance_scale_m: 10_000.0,
            far_weight: 1.0,
        }
    }
}

/// Beam misalignment loss `L_bm = cos^i(|Θ − Θ̂|)`, 0 beyond π/2 (paper, Case III).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BeamMisalignmentConfig {
    /// Whether the loss applies. Default false.
    pub enabled: bool,
    /// Beam-pattern exponent `i`. Default 2.
    pub exponent: f64,
}

impl Default for BeamMisalignmentConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            exponent: 2.0,
        }
    }
}

/// An axis-aligned region that multiplies the measurement-noise variances (Case IV).
/// Where regions overlap, the largest factor applies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterferenceRegion {
    /// Western edge (m).
    pub x_min_m: f64,
    /// Eastern edge (m).
    pub x_max_m: f64,
    /// Southern edge (m).
    pub y_min_m: f64,
    /// Northern edge (m).
    pub y_max_m: f64,
    /// Variance factor (≥ 1 for degradation).
    pub noise_factor: f64,
}

/// Per-episode randomisation of the features Cases II and IV add to the spawn model: a
/// training distribution that shows weights above 1 and interference (docs/model.md §9). Each
/// reset draws the episode's weights rule and regions; everything else stays the scenario's.
/// With both probabilities 0 (the default) nothing is drawn and episodes are the scenario's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomizeConfig {
    /// Probability that an episode's weights follow the asset rule (`weights.kind = "asset"`
    /// with the scenario's other weight settings) around an asset at a random position, range
    /// uniform on the spawn annulus and azimuth uniform. Default 0.
    pub asset_weights_probability: f64,
    /// Probability that an episode has interference regions (replacing the scenario's).
    /// Default 0.
    pub interference_probability: f64,
    /// Most regions in such an episode: 1 to this many, uniformly. Default 2.
    pub interference_regions_max: u32,
    /// Shortest side of a region (m); each side is uniform between the bounds. Default 5000.
    pub interference_side_min_m: f64,
    /// Longest side of a region (m). Default 10000.
    pub interference_side_max_m: f64,
    /// Smallest noise factor of a region (uniform between the bounds). Default 2.
    pub noise_factor_min: f64,
    /// Largest noise factor of a region. Default 10.
    pub noise_factor_max: f64,
}

impl RandomizeConfig {
    /// Whether an episode may draw a feature of its own (some probability above 0); where not,
    /// every episode runs with the scenario's weights and regions.
    pub fn draws_anything(&self) -> bool {
        self.asset_weights_probability > 0.0 || self.interference_probability > 0.0
    }
}

impl Default for RandomizeConfig {
    fn default() -> Self {
        Self {
            asset_weights_probability: 0.0,
            interference_probability: 0.0,
            interference_regions_max: 2,
            interference_side_min_m: 5000.0,
            interference_side_max_m: 10_000.0,
            noise_factor_min: 2.0,
            noise_factor_max: 10.0,
        }
    }
}

/// Utility and budget constraint (paper, "Problem Formulation").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Trade-off coefficient `β` on missed targets. Default 3e4.
    pub miss_penalty: f64,
    /// Budget limit `Θmax` on the tracking fraction `Σ τ_n / T0`, in (0, 1]. Default 0.9.
    pub budget_limit: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            miss_penalty: 3e4,
            budget_limit: 0.9,
        }
    }
}

/// How the dual variable moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DualUpdate {
    /// `λ ← max(0, λ + α g)` with `g = Σ τ/T0 − Θmax` (the paper's derivation).
    Gradient,
    /// PID Lagrangian (Stooke et al. 2020): integral `α`, plus proportional and derivative terms.
    Pid,
    /// λ stays at its initial value.
    Fixed,
}

/// The dual variable λ (paper, DQL-based framework, dual update).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DualConfig {
    /// Update rule. Default `gradient`.
    pub update: DualUpdate,
    /// Initial value `λ0`. Default 5000.
    pub initial: f64,
    /// Step size `α` (the integral gain of the PID rule). Default 5000.
    pub learning_rate: f64,
    /// Proportional gain of the PID rule. Default 0.
    pub proportional_gain: f64,
    /// Derivative gain of the PID rule (on the rise of the violation). Default 0.
    pub derivative_gain: f64,
}

impl Default for DualConfig {
    fn default() -> Self {
        Self {
            update: DualUpdate::Gradient,
            initial: 5000.0,
            learning_rate: 5000.0,
            proportional_gain: 0.0,
            derivative_gain: 0.0,
        }
    }
}

/// The discrete action grid of the per-target (DQN) agents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActionConfig {
    /// Dwell levels `L`, evenly spaced on [0, T0]. Default 11.
    pub dwell_levels: u32,
}

impl Default for ActionConfig {
    fn default() -> Self {
        Self { dwell_levels: 11 }
    }
}

/// A constant-velocity target with a fixed appearance slot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptedTarget {
    /// Optional label; unlabelled targets are numbered in order of appearance.
    #[serde(default)]
    pub id: Option<u32>,
    /// Slot in which the target appears.
    pub appear_slot: u32,
    /// Position at `appear_slot` (m).
    pub position_m: [f64; 2],
    /// Velocity (m/s).
    pub velocity_mps: [f64; 2],
    /// Overrides `spawn.max_age_slots` for this target.
    #[serde(default)]
    pub max_age_slots: Option<u32>,
}

/// A target on a circle around the radar, ping-ponging between two azimuth limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArcTarget {
    /// Optional label.
    #[serde(default)]
    pub id: Option<u32>,
    /// Slot in which the target appears.
    pub appear_slot: u32,
    /// Radius of the arc (m).
    pub radius_m: f64,
    /// Azimuth at `appear_slot` (rad), within the limits.
    pub azimuth_rad: f64,
    /// Angular rate (rad/s); its sign is the initial direction.
    pub angular_rate_radps: f64,
    /// Lower azimuth limit (rad).
    pub azimuth_min_rad: f64,
    /// Upper azimuth limit (rad).
    pub azimuth_max_rad: f64,
    /// Overrides `spawn.max_age_slots` for this target.
    #[serde(default)]
    pub max_age_slots: Option<u32>,
}

/// Upper bound on `tracker.max_tracks`; keeps observation vectors small.
pub const MAX_TRACKS_LIMIT: u32 = 64;
/// Upper bound on the M-of-N window (the buffer history is a 64-bit word).
pub const MAX_WINDOW: u32 = 32;
/// Upper bound on `spawn.initial_targets_max`.
pub const MAX_INITIAL_TARGETS: u32 = 1000;
/// Upper bound on `initiation.max_buffers`: association is cubic in the buffer count, and the
/// buffers are preallocated.
pub const MAX_BUFFERS: u32 = 1024;
/// Upper bound on `randomize.interference_regions_max`.
pub const MAX_RANDOM_REGIONS: u32 = 64;
/// Upper bound on `action.dwell_levels` (a DQN head has one output per level).
pub const MAX_DWELL_LEVELS: u32 = 1024;
/// Upper bound on `scan.n_pulses` (the detection table is built per pulse count).
pub const MAX_PULSES: u32 = 1024;
/// Upper bound on `time.revisit_interval_s` (1 h): observation bounds derive from it and must
/// stay finite in float32.
pub const MAX_REVISIT_INTERVAL_S: f64 = 3600.0;

impl Scenario {
    /// Parses a scenario from TOML text and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Parse(e.to_string()))?;
        check_sections(&table)?;
        let scenario: Self = toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Parses `text`, applies `overrides` and validates. Each override is a dotted key
    /// (`time.episode_slots`) and a TOML literal (`500`, `"asset"`, `[1.0, 2.0]`); it replaces
    /// or adds that field. Unknown keys are rejected like any other.
    pub fn from_toml_with_overrides(
        text: &str,
        overrides: &[(String, String)],
    ) -> Result<Self, ConfigError> {
        let mut table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Parse(e.to_string()))?;
        for (key, literal) in overrides {
            let parsed: toml::Table =
                format!("value = {literal}")
                    .parse()
                    .map_err(|e: toml::de::Error| {
                        ConfigError::Parse(format!("override `{key}` = {literal}: {e}"))
                    })?;
            let value = parsed
                .get("value")
                .cloned()
                .ok_or_else(|| ConfigError::Parse(format!("override `{key}` has no value")))?;
            set_dotted(&mut table, key, value)?;
        }
        let text = toml::to_string(&table).map_err(|e| ConfigError::Parse(e.to_string()))?;
        Self::from_toml_str(&text)
    }

    /// Reads, parses and validates a scenario file.
    pub fn from_path(path: impl AsRef<std::path::Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text)
    }

    /// Writes the scenario as TOML (every field, defaults included).
    ///
    /// # Panics
    /// Never: every field of a scenario has a TOML form.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Number of track slots `N`.
    pub fn max_tracks(&self) -> usize {
        self.tracker.max_tracks as usize
    }

    /// The dwell time (s) of discrete level `level` of `action.dwell_levels`.
    pub fn dwell_of_level(&self, level: usize) -> f64 {
        level_dwell_s(
            self.time.revisit_interval_s,
            self.action.dwell_levels,
            level,
        )
    }
}

/// The dwell time (s) of level `level` of `levels` evenly spaced on `[0, T0]`: `l·T0/(L−1)`
/// (the one place of the formula; the Python side's `level_dwell_times` reads it). `levels`
/// is at least 2, as a validated scenario's `action.dwell_levels` is.
pub fn level_dwell_s(revisit_interval_s: f64, levels: u32, level: usize) -> f64 {
    revisit_interval_s * level as f64 / f64::from(levels - 1)
}

fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), ConfigError> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts
        .pop()
        .filter(|k| !k.is_empty())
        .ok_or_else(|| ConfigError::Parse(format!("override key `{key}` is empty")))?;
    let mut current = table;
    for section in parts {
        current = current
            .entry(section)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| {
                ConfigError::Parse(format!("override `{key}`: `{section}` is not a section"))
            })?;
    }
    current.insert(last.to_owned(), value);
    Ok(())
}

/// Every section that is a table in the scenario's schema must be a table in `given`: serde
/// would otherwise fill a struct positionally from an array (`time = [1, 2]`).
fn check_sections(given: &toml::Table) -> Result<(), ConfigError> {
    fn walk(schema: &toml::Table, given: &toml::Table, prefix: &str) -> Result<(), ConfigError> {
        for (key, value) in given {
            let Some(toml::Value::Table(inner)) = schema.get(key) else {
                continue;
            };
            let field = format!("{prefix}{key}");
            match value {
                toml::Value::Table(t) => walk(inner, t, &format!("{field}."))?,
                other => {
                    return Err(ConfigError::invalid(
                        &field,
                        other,
                        &format!("must be a table (a [{field}] section)"),
                    ));
                }
            }
        }
        Ok(())
    }
    let schema: toml::Table = toml::Table::try_from(Scenario::default())
        .map_err(|e| ConfigError::Parse(e.to_string()))?;
    walk(&schema, given, "")
}
