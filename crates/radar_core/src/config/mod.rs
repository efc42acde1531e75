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
    /// Measurement-origin uncertainty: what a dwell returns, how tracks associate it.
    #[serde(skip_serializing_if = "AssociationConfig::is_default")]
    pub association: AssociationConfig,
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

/// One field of a scenario section, as the docs list it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldDoc {
    /// Its dotted TOML key (`time.revisit_interval_s`).
    pub key: &'static str,
    /// Its doc comment (the default follows from [`Scenario::default`]).
    pub doc: &'static str,
}

/// Declares a scenario section once: each field's doc, type, default and (optionally) the
/// check of its own domain, from which the struct, its `Default`, its [`FieldDoc`]s and its
/// `check_fields` follow; the field's dotted key, which every error names, is made from the
/// section's name and the field's. Checks across fields stay in `validate.rs`.
macro_rules! config_section {
    (
        $(#[$attr:meta])*
        pub struct $name:ident ($section:literal) {
            $(
                $(#[doc = $doc:literal])+
                $field:ident: $ty:ty = $default:expr $(=> $check:ident $(($($arg:expr),*))?)?,
            )*
        }
    ) => {
        $(#[$attr])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            $(
                $(#[doc = $doc])+
                #[doc = concat!("\n\nDefault `", stringify!($default), "`.")]
                pub $field: $ty,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $($field: $default),* }
            }
        }

        impl $name {
            /// The section's fields, in order.
            pub const FIELDS: &'static [FieldDoc] = &[
                $(FieldDoc { key: concat!($section, ".", stringify!($field)), doc: concat!($($doc, "\n"),+) }),*
            ];

            /// Checks each field's own domain; the error names the first one out of it.
            pub(crate) fn check_fields(&self) -> Result<(), ConfigError> {
                $($(validate::$check(concat!($section, ".", stringify!($field)), self.$field $($(, $arg)*)?)?;)?)*
                Ok(())
            }
        }
    };
}

config_section! {
    /// Slot length and episode length.
    pub struct TimeConfig ("time") {
        /// Revisit interval `T0` (s): the physical length of one slot (at most 3600 s).
        revisit_interval_s: f64 = 2.5 => positive,
        /// Slots per episode; the episode is truncated after this many steps.
        episode_slots: u32 = 2000 => at_least(1),
    }
}

config_section! {
    /// Process noise of the truth and of the filter.
    pub struct MotionConfig ("motion") {
        /// `σ²_w` of the filter's white-acceleration model (m²/s⁴).
        filter_process_noise: f64 = 16.0 => non_negative,
        /// `σ²_w` of the truth (m²/s⁴); 0 gives deterministic constant velocity.
        truth_process_noise: f64 = 0.0 => non_negative,
    }
}

config_section! {
    /// The random spawn model (paper, "Target Spawning Model").
    pub struct SpawnConfig ("spawn") {
        /// Whether random targets spawn at all.
        enabled: bool = true,
        /// A spawn is tried at every slot `t` with `t mod interval_slots = 0`.
        interval_slots: u32 = 100 => at_least(1),
        /// Probability that a try spawns a target.
        probability: f64 = 0.03 => probability,
        /// Lower bound of the initial range (m).
        range_min_m: f64 = 5000.0 => non_negative,
        /// Upper bound of the initial range (m), below `exit_range_m`.
        range_max_m: f64 = 15000.0 => positive,
        /// Lower bound of the speed (m/s).
        speed_min_mps: f64 = 0.5 => non_negative,
        /// Upper bound of the speed (m/s).
        speed_max_mps: f64 = 2.0 => non_negative,
        /// Fewest targets present at reset (drawn uniformly between min and max).
        initial_targets_min: u32 = 0,
        /// Most targets present at reset.
        initial_targets_max: u32 = 0 => within(0, MAX_INITIAL_TARGETS),
        /// A target is removed once its age (slots since it appeared) exceeds this.
        max_age_slots: u32 = 3000 => at_least(1),
        /// A target is removed once its range exceeds this (m).
        exit_range_m: f64 = 20_000.0 => positive,
        /// Probability that a spawned target (at reset or later) comes with a companion on a
        /// crossing path (docs/model.md §11): same speed, heading off by up to
        /// `pair_heading_max_deg`, placed so that the two meet `pair_meet_slots_max` slots
        /// later at most. 0 (the default) draws nothing.
        pair_probability: f64 = 0.0 => probability,
        /// Largest heading difference (degrees) of a companion, drawn uniformly in ± this.
        pair_heading_max_deg: f64 = 60.0 => non_negative,
        /// Latest meeting (slots after the spawn) of a companion and its target, drawn
        /// uniformly from 0 to this.
        pair_meet_slots_max: u32 = 1000,
    }
}

config_section! {
    /// The tracking-dwell measurement model (paper, "Measurement Model").
    #[derive(Copy)]
    pub struct MeasurementConfig ("measurement") {
        /// Reference SNR `SNR0` (linear): 3.97 dB, fitted by the case calibration on the
        /// paper's baseline Table (`docs/case-calibration.md`); 1 (0 dB) is the uncalibrated
        /// override.
        snr0: f64 = 2.492 => positive,
        /// Reference range `r0` (m).
        reference_range_m: f64 = 3000.0 => positive,
        /// Reference dwell `τ0` (s).
        reference_dwell_s: f64 = 1.0 => positive,
        /// Reference range variance `σ²_r0` (m²).
        range_noise_var_m2: f64 = 16.0 => positive,
        /// Reference azimuth variance `σ²_θ0` (rad²).
        azimuth_noise_var_rad2: f64 = 1e-6 => positive,
        /// Dwells shorter than this (s) count as no dwell.
        min_dwell_s: f64 = 1e-6 => non_negative,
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

config_section! {
    /// The surveillance scan (paper, "Radar Scanning Model").
    pub struct ScanConfig ("scan") {
        /// Transmit power `Pt` (W).
        transmit_power_w: f64 = 10.0 => positive,
        /// Transmit gain `Gt` (dB).
        transmit_gain_db: f64 = 30.0 => finite,
        /// Receive gain `Gr` (dB).
        receive_gain_db: f64 = 30.0 => finite,
        /// Wavelength `λ` (m).
        wavelength_m: f64 = 0.03 => positive,
        /// Radar cross section `σ` (m²).
        rcs_m2: f64 = 1.0 => positive,
        /// System loss `L` (dB).
        system_loss_db: f64 = 10.0 => finite,
        /// System temperature `Ts` (K).
        system_temperature_k: f64 = 500.0 => positive,
        /// Angle between adjacent scan beams `φ` (degrees, at most 360); 360/φ beams.
        beam_spacing_deg: f64 = 2.0 => positive,
        /// Per-cell false-alarm probability used to build the Pd table, in (0, 0.5).
        pfa: f64 = 1e-3 => finite,
        /// Pulses integrated per beam in Shnidman's equation.
        n_pulses: u32 = 1 => within(1, MAX_PULSES),
        /// Swerling case 0–4 (0 = non-fluctuating).
        swerling: u8 = 1,
        /// Probability `P_f` of one false detection per scan, uniform over the disc.
        false_alarm_probability: f64 = 1e-3 => probability,
        /// Radius of the surveilled disc for false alarms (m).
        surveillance_radius_m: f64 = 20_000.0 => positive,
        /// How detections of tracked targets are dropped.
        drop_tracked: DropTracked = DropTracked::Truth,
        /// Gate radius (m) of `drop_tracked = "gate"`.
        drop_gate_m: f64 = 100.0 => positive,
    }
}

config_section! {
    /// M-of-N track initiation (paper, "M-of-N Track Initiation Model").
    pub struct InitiationConfig ("initiation") {
        /// Detections `M` needed in the window.
        m: u32 = 3 => at_least(1),
        /// Window length `N` in scans, from `M` to 32.
        n: u32 = 4,
        /// Association gate `T_d` (m).
        gate_m: f64 = 100.0 => positive,
        /// Most tentative buffers at once `K`.
        max_buffers: u32 = 10 => within(1, MAX_BUFFERS),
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

config_section! {
    /// Confirmed tracks.
    pub struct TrackerConfig ("tracker") {
        /// Most confirmed tracks `N`: the length of the action vector.
        max_tracks: u32 = 5 => within(1, MAX_TRACKS_LIMIT),
        /// Initial position variance of a new track (m²).
        initial_position_var_m2: f64 = 1e4 => positive,
        /// Initial velocity variance of a new track (m²/s²).
        initial_velocity_var_m2ps2: f64 = 100.0 => positive,
        /// Deletion rule.
        deletion: Deletion = Deletion::Lost,
        /// Consecutive dwells (or slots, for a false track) without a measurement before
        /// deletion.
        max_missed_dwells: u32 = 3 => at_least(1),
        /// Predicted range beyond which `lost` and `missed_dwells` deletion drop a track (m).
        deletion_range_m: f64 = 21_000.0 => positive,
        /// Under `lost` deletion, the azimuth standard deviation of a track's prediction, in
        /// beam widths, beyond which an unmeasured track is lost.
        lost_beamwidths: f64 = 1.0 => positive,
        /// Under `lost` deletion, the consecutive slots without a measurement before a track
        /// can be lost.
        lost_unmeasured_slots: u32 = 3 => at_least(1),
    }
}

/// How a track takes the returns of its dwells (docs/model.md §11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssociationRule {
    /// A dwell returns its own track's target alone (the paper's reliable association).
    Truth,
    /// A dwell returns every target in its beam and range window, and false alarms; each track
    /// the dwell illuminates takes at most one return, by the global nearest-neighbour rule.
    Gnn,
    /// As `gnn`, but each illuminated track takes every gated return, weighted by its joint
    /// probabilistic data association (JPDA) probability.
    Jpda,
}

config_section! {
    /// Measurement-origin uncertainty (docs/model.md §11): what a tracking dwell returns when it
    /// sees every target inside its beam, and how the tracks it illuminates take those returns.
    /// Off by default (`rule = "truth"`), which leaves every paper case as it was.
    pub struct AssociationConfig ("association") {
        /// `truth`: a dwell measures its track's own target (the paper); `gnn` or `jpda`: a
        /// dwell returns every target in its beam (`scan.beam_spacing_deg` wide) and range
        /// window, plus false alarms, and the illuminated tracks associate them.
        rule: AssociationRule = AssociationRule::Truth,
        /// Gate probability `P_G`: a return is gated to a track when its squared Mahalanobis
        /// distance is below `γ = −2 ln(1 − P_G)` (the χ² quantile with 2 degrees of freedom);
        /// the dwell's range window is the dwelled track's gate, `r̂ ± √(γ S_rr)`. In (0, 1).
        gate_probability: f64 = 0.99 => finite,
        /// Probability `P_D` that a target inside a dwell's beam and range window is detected;
        /// 1 is the paper's tracking dwell, which always measures.
        detection_probability: f64 = 1.0 => probability,
        /// Range cell (m): a dwell's range window of width `W` holds `W / range_cell_m` cells,
        /// each a false alarm with probability `scan.pfa`, so the clutter density is
        /// `scan.pfa / (range_cell_m · beam width)` per m·rad.
        range_cell_m: f64 = 15.0 => positive,
        /// Most joint association events JPDA enumerates for one dwell; a dwell with more is
        /// associated by GNN instead and counted in `association_fallbacks`.
        max_joint_events: u32 = 4096 => at_least(1),
        /// Cut-off `c` (m) of the GOSPA metric (`p = 2`, `α = 2`) between tracks and truth.
        gospa_cutoff_m: f64 = 500.0 => positive,
        /// Score GOSPA and track swaps under `rule = "truth"` too (they are always scored under
        /// `gnn` and `jpda`; unscored, their step outputs hold 0).
        score: bool = false,
    }
}

impl AssociationConfig {
    /// Whether this is the default (so a scenario that leaves it out writes no `[association]`
    /// table, and its fingerprint stays what it was before the section existed).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether GOSPA and track swaps are scored.
    pub fn scores(&self) -> bool {
        self.score || self.rule != AssociationRule::Truth
    }

    /// The gate on the squared Mahalanobis distance for this config's `P_G` ([`gate_of`]).
    pub fn gate(&self) -> f64 {
        gate_of(self.gate_probability)
    }
}

/// The gate `γ = −2 ln(1 − P_G)` on the squared Mahalanobis distance that a 2-D innovation
/// falls inside with probability `P_G` (the χ² quantile with 2 degrees of freedom, in closed
/// form).
pub fn gate_of(gate_probability: f64) -> f64 {
    -2.0 * (-gate_probability).ln_1p()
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

config_section! {
    /// Tracking priorities (paper, Case II, eq. `case2:weights`).
    ///
    /// With `d` the smaller of the estimated distances to the radar and to the asset:
    /// `w = min(max_weight, base_weight + distance_scale_m / d)` if `d ≤ near_radius_m`, else
    /// `far_weight`.
    pub struct WeightsConfig ("weights") {
        /// The rule.
        kind: WeightKind = WeightKind::Equal,
        /// Asset position (m).
        asset_position_m: [f64; 2] = [2500.0, -10_000.0],
        /// Radius of the high-priority zones (m).
        near_radius_m: f64 = 10_000.0 => positive,
        /// Cap of the weight.
        max_weight: f64 = 10.0 => positive,
        /// Weight offset inside the zone.
        base_weight: f64 = 4.0 => non_negative,
        /// Distance scale of the inverse-distance term (m).
        distance_scale_m: f64 = 10_000.0 => non_negative,
        /// Weight outside the zones.
        far_weight: f64 = 1.0 => positive,
    }
}

config_section! {
    /// Beam misalignment loss `L_bm = cos^i(|Θ − Θ̂|)`, 0 beyond π/2 (paper, Case III).
    pub struct BeamMisalignmentConfig ("beam_misalignment") {
        /// Whether the loss applies.
        enabled: bool = false,
        /// Beam-pattern exponent `i`.
        exponent: f64 = 2.0 => non_negative,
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

config_section! {
    /// Per-episode randomisation of the features Cases II and IV add to the spawn model: a
    /// training distribution that shows weights above 1 and interference (docs/model.md §9).
    /// Each reset draws the episode's weights rule and regions; everything else stays the
    /// scenario's. With both probabilities 0 (the default) nothing is drawn and episodes are
    /// the scenario's.
    pub struct RandomizeConfig ("randomize") {
        /// Probability that an episode's weights follow the asset rule (`weights.kind =
        /// "asset"` with the scenario's other weight settings) around an asset at a random
        /// position, range uniform on the spawn annulus and azimuth uniform.
        asset_weights_probability: f64 = 0.0 => probability,
        /// Probability that an episode has interference regions (replacing the scenario's).
        interference_probability: f64 = 0.0 => probability,
        /// Most regions in such an episode: 1 to this many, uniformly.
        interference_regions_max: u32 = 2 => within(1, MAX_RANDOM_REGIONS),
        /// Shortest side of a region (m); each side is uniform between the bounds.
        interference_side_min_m: f64 = 5000.0 => positive,
        /// Longest side of a region (m).
        interference_side_max_m: f64 = 10_000.0 => positive,
        /// Smallest noise factor of a region (uniform between the bounds).
        noise_factor_min: f64 = 2.0 => positive,
        /// Largest noise factor of a region.
        noise_factor_max: f64 = 10.0 => positive,
    }
}

impl RandomizeConfig {
    /// Whether an episode may draw a feature of its own (some probability above 0); where not,
    /// every episode runs with the scenario's weights and regions.
    pub fn draws_anything(&self) -> bool {
        self.asset_weights_probability > 0.0 || self.interference_probability > 0.0
    }
}

config_section! {
    /// Utility and budget constraint (paper, "Problem Formulation").
    pub struct RewardConfig ("reward") {
        /// Trade-off coefficient `β` on missed targets.
        miss_penalty: f64 = 3e4 => non_negative,
        /// Budget limit `Θmax` on the tracking fraction `Σ τ_n / T0`, in (0, 1].
        budget_limit: f64 = 0.9 => finite,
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

config_section! {
    /// The dual variable λ (paper, DQL-based framework, dual update).
    pub struct DualConfig ("dual") {
        /// Update rule.
        update: DualUpdate = DualUpdate::Gradient,
        /// Initial value `λ0`.
        initial: f64 = 5000.0 => non_negative,
        /// Step size `α` (the integral gain of the PID rule).
        learning_rate: f64 = 5000.0 => non_negative,
        /// Proportional gain of the PID rule.
        proportional_gain: f64 = 0.0 => non_negative,
        /// Derivative gain of the PID rule (on the rise of the violation).
        derivative_gain: f64 = 0.0 => non_negative,
    }
}

config_section! {
    /// The discrete action grid of the per-target (DQN) agents.
    pub struct ActionConfig ("action") {
        /// Dwell levels `L`, evenly spaced on [0, T0].
        dwell_levels: u32 = 11 => within(2, MAX_DWELL_LEVELS),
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

    /// Every field of every section declared with `config_section!`, in the sections' order:
    /// its dotted key, its default as a TOML literal and its doc (the scenario reference's
    /// rows; the list sections `interference`, `targets` and `arc_targets` have no defaults).
    ///
    /// # Panics
    /// Never: every section's default serialises, and every key names one of its fields.
    pub fn field_docs() -> Vec<(&'static str, String, &'static str)> {
        let defaults = default_table().expect("the default scenario serialises");
        [
            TimeConfig::FIELDS,
            MotionConfig::FIELDS,
            SpawnConfig::FIELDS,
            MeasurementConfig::FIELDS,
            ScanConfig::FIELDS,
            InitiationConfig::FIELDS,
            TrackerConfig::FIELDS,
            AssociationConfig::FIELDS,
            WeightsConfig::FIELDS,
            BeamMisalignmentConfig::FIELDS,
            RandomizeConfig::FIELDS,
            RewardConfig::FIELDS,
            DualConfig::FIELDS,
            ActionConfig::FIELDS,
        ]
        .concat()
        .into_iter()
        .map(|f| {
            let (section, field) = f.key.split_once('.').expect("a dotted key");
            let value = &defaults[section][field];
            (f.key, value.to_string(), f.doc)
        })
        .collect()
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
    let schema = default_table().map_err(|e| ConfigError::Parse(e.to_string()))?;
    walk(&schema, given, "")
}

/// The default scenario as a TOML table with every section, `[association]` included (a
/// scenario's own TOML leaves that section out while it is the default).
fn default_table() -> Result<toml::Table, toml::ser::Error> {
    let mut table = toml::Table::try_from(Scenario::default())?;
    table.insert(
        "association".into(),
        toml::Value::Table(toml::Table::try_from(AssociationConfig::default())?),
    );
    Ok(table)
}
