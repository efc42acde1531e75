//! What a step returns: the one table of step outputs.
//!
//! Every output is declared once, in the `step_outputs!` table below, with its element type
//! and its width per env; the table generates the borrowed buffers a step writes into
//! ([`StepBuffers`]), the owned ones ([`OwnedBuffers`]), their length checks and splitting,
//! the list of names and widths ([`STEP_OUTPUTS`]) and the conversion into typed columns
//! ([`OwnedBuffers::into_columns`]) that the Python binding turns into its dict. Adding an
//! output is one line here, one assignment in [`StepBuffers::write`] and one key in the stub.
//! Every buffer is env-major: env `i` owns entries `i w..(i + 1) w` of an output of width `w`.
//!
//! **Outputs on demand.** An empty buffer is an output the caller does not record: the checks
//! accept it, the split keeps it empty and [`StepBuffers::write`] skips it, so a caller that
//! needs three outputs allocates and fills three ([`OwnedBuffers::selected`]). Every output
//! has at least one entry per env, so an empty buffer is never a recorded one.

use crate::env::{Observation, RadarEnv, StepResult};
use crate::error::{BufferError, Error};
use crate::rng::RandomSource;

/// How many entries an output has per env.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Width {
    /// One.
    Env,
    /// One per track slot (`N`).
    TrackSlot,
    /// The observation's length.
    Observation,
}

impl Width {
    /// Entries per env for `n` track slots and observations of `obs_len` entries.
    pub const fn len(self, n: usize, obs_len: usize) -> usize {
        match self {
            Self::Env => 1,
            Self::TrackSlot => n,
            Self::Observation => obs_len,
        }
    }
}

/// One output's values, by element type, for callers that build their own arrays.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Real values.
    F64(Vec<f64>),
    /// Flags.
    Bool(Vec<bool>),
    /// Counts.
    U32(Vec<u32>),
    /// Identifiers and slot counts with −1 for none.
    I64(Vec<i64>),
}

macro_rules! column_from {
    ($($ty:ty => $variant:ident),*) => {
        $(impl From<Vec<$ty>> for Column {
            fn from(v: Vec<$ty>) -> Self {
                Self::$variant(v)
            }
        })*
    };
}
column_from!(f64 => F64, bool => Bool, u32 => U32, i64 => I64);

macro_rules! step_outputs {
    ($($(#[doc = $doc:expr])* $name:ident: $ty:ident [$width:ident],)*) => {
        /// The caller-owned output of one [`crate::VecEnv::step`] (each slice env-major).
        #[derive(Debug)]
        pub struct StepBuffers<'a> {
            $($(#[doc = $doc])* pub $name: &'a mut [$ty],)*
        }

        /// Owned buffers for a [`crate::VecEnv`], for Rust callers, tests and benches.
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct OwnedBuffers {
            $($(#[doc = $doc])* pub $name: Vec<$ty>,)*
        }

        /// Every step output's name and width, in the order of the table.
        pub const STEP_OUTPUTS: &[(&str, Width)] = &[$((stringify!($name), Width::$width),)*];

        /// The names of [`STEP_OUTPUTS`], for messages.
        pub const STEP_OUTPUT_NAMES: &str = concat!("one of" $(, " ", stringify!($name))*);

        impl OwnedBuffers {
            /// Buffers for `m` envs with `n` track slots and `o` observation entries each.
            pub fn new(m: usize, n: usize, o: usize) -> Self {
                Self {
                    $($name: vec![$ty::default(); m * Width::$width.len(n, o)],)*
                }
            }

            /// Buffers of the outputs named in `names` only (the others empty: not recorded);
            /// an error names the first name that is not a step output.
            pub fn selected(m: usize, n: usize, o: usize, names: &[&str]) -> Result<Self, Error> {
                check_names(names)?;
                Ok(Self {
                    $($name: if names.contains(&stringify!($name)) {
                        vec![$ty::default(); m * Width::$width.len(n, o)]
                    } else {
                        Vec::new()
                    },)*
                })
            }

            /// Bytes the outputs named in `names` hold per env (see [`Self::bytes_per_env`]).
            pub fn bytes_per_env_of(n: usize, o: usize, names: &[&str]) -> Result<usize, Error> {
                check_names(names)?;
                Ok(0 $(+ if names.contains(&stringify!($name)) {
                    std::mem::size_of::<$ty>() * Width::$width.len(n, o)
                } else {
                    0
                })*)
            }

            /// Borrows every buffer for one step.
            pub fn view(&mut self) -> StepBuffers<'_> {
                StepBuffers {
                    $($name: &mut self.$name,)*
                }
            }

            /// Bytes every output holds per env, for `n` track slots and `o` observation entries.
            pub const fn bytes_per_env(n: usize, o: usize) -> usize {
                0 $(+ std::mem::size_of::<$ty>() * Width::$width.len(n, o))*
            }

            /// Every recorded buffer as a named column, in the order of [`STEP_OUTPUTS`] (an
            /// empty, unrecorded one is left out).
            pub fn into_columns(self) -> Vec<(&'static str, Width, Column)> {
                let mut columns = Vec::with_capacity(STEP_OUTPUTS.len());
                $(if !self.$name.is_empty() {
                    columns.push((stringify!($name), Width::$width, Column::from(self.$name)));
                })*
                columns
            }
        }

        impl<'a> StepBuffers<'a> {
            /// Checks every length against `m` envs, `obs_len` and `n` track slots (or 0: an
            /// output not recorded).
            pub fn check(&self, m: usize, obs_len: usize, n: usize) -> Result<(), BufferError> {
                $(
                    let expected = m * Width::$width.len(n, obs_len);
                    if !self.$name.is_empty() && self.$name.len() != expected {
                        return Err(BufferError {
                            name: stringify!($name),
                            expected,
                            got: self.$name.len(),
                        });
                    }
                )*
                Ok(())
            }

            /// The rows of envs `..mid` and `mid..`.
            pub(crate) fn split_at(self, mid: usize, obs_len: usize, n: usize) -> (Self, Self) {
                $(let $name = if self.$name.is_empty() {
                    (Default::default(), Default::default())
                } else {
                    self.$name.split_at_mut(mid * Width::$width.len(n, obs_len))
                };)*
                (
                    StepBuffers { $($name: $name.0,)* },
                    StepBuffers { $($name: $name.1,)* },
                )
            }
        }
    };
}

step_outputs! {
    /// `M × obs_len` observations.
    observations: f64 [Observation],
    /// `M` rewards.
    rewards: f64 [Env],
    /// `M` terminations (always false: the task has no terminal state).
    terminations: bool [Env],
    /// `M` truncations (episode length reached).
    truncations: bool [Env],
    /// `M` flags: this call reset the env instead of stepping it.
    resets: bool [Env],
    /// `M` utilities `U_t`.
    utility: f64 [Env],
    /// `M` weighted tracking costs `Σ w c` (m²).
    tracking_cost: f64 [Env],
    /// `M` missed-target counts.
    n_miss: u32 [Env],
    /// `M` executed budget fractions `Σ τ/T0`.
    budget_fraction: f64 [Env],
    /// `M` requested budget fractions (raw action sum over `T0`).
    requested_fraction: f64 [Env],
    /// `M` multipliers `λ_t` that priced the reward.
    lagrange_multiplier: f64 [Env],
    /// `M` counts of true targets present.
    targets_present: u32 [Env],
    /// `M` counts of confirmed tracks.
    tracks: u32 [Env],
    /// `M` counts of tracks confirmed this step.
    confirmations: u32 [Env],
    /// `M` counts of measurements the filter rejected as numerically unusable this step
    /// (normally 0: docs/model-decisions.md, "Tracks").
    rejected_measurements: u32 [Env],
    /// `M` largest unweighted track costs `max c_n` of this step (m²; 0 with no track).
    max_track_cost: f64 [Env],
    /// `M` counts of tracks the deletion rule ended this step (docs/model.md §5; exits of
    /// their targets aside).
    lost_tracks: u32 [Env],
    /// `M` GOSPA distances (m) between tracks and truth after this step (docs/model.md §11;
    /// 0 where the scenario does not score them, `association.score`).
    gospa: f64 [Env],
    /// `M` GOSPA localisation parts `Σ d²` (m²).
    gospa_localisation: f64 [Env],
    /// `M` GOSPA missed-target parts (m²).
    gospa_missed: f64 [Env],
    /// `M` GOSPA false-track parts (m²).
    gospa_false: f64 [Env],
    /// `M` counts of tracks whose GOSPA assignment moved to another target this step.
    track_swaps: u32 [Env],
    /// `M` counts of JPDA dwells associated by GNN for exceeding the joint-event limit.
    association_fallbacks: u32 [Env],
    /// `M × N`: target of each confirmation this step, in order (−1: false track or none).
    confirmed_target_id: i64 [TrackSlot],
    /// `M × N`: `T_init` (slots) of each confirmation this step (−1: unknown or none).
    confirmed_initiation_slots: i64 [TrackSlot],
    /// `M` scan times `τ_s = T0 − Σ τ` (s) of this step.
    scan_time_s: f64 [Env],
    /// `M × N` dwell times executed this step (s, by track slot: masked and scaled).
    executed_dwells: f64 [TrackSlot],
    /// `M × N`: whether each track slot holds a track for the next action.
    active: bool [TrackSlot],
}

fn check_names(names: &[&str]) -> Result<(), Error> {
    match names
        .iter()
        .find(|name| !STEP_OUTPUTS.iter().any(|(known, _)| known == *name))
    {
        Some(unknown) => Err(Error::UnknownName {
            kind: "step output",
            name: (*unknown).to_string(),
            expected: STEP_OUTPUT_NAMES,
        }),
        None => Ok(()),
    }
}

/// Sets entry `i` of an output unless it is not recorded (empty).
#[inline]
fn put<T>(buffer: &mut [T], i: usize, value: T) {
    if let Some(x) = buffer.get_mut(i) {
        *x = value;
    }
}

/// The shape of one env's rows in the step buffers: which observation it writes, its length,
/// and the number of track slots (the length of every per-slot output's row).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowLayout {
    /// The observation written (centralized or per-target).
    pub kind: Observation,
    /// Entries of one env's observation.
    pub obs_len: usize,
    /// Track slots `N`.
    pub n: usize,
}

impl StepBuffers<'_> {
    /// Writes env `i`'s step (or reset, when `result` is `None`) into row `i` of every recorded
    /// output, rows shaped by `layout`.
    ///
    /// # Panics
    /// If a recorded buffer is shorter than row `i` needs.
    pub fn write<R: RandomSource>(
        &mut self,
        i: usize,
        env: &RadarEnv<R>,
        result: Option<&StepResult>,
        layout: RowLayout,
    ) {
        let RowLayout { kind, obs_len, n } = layout;
        if !self.observations.is_empty() {
            env.write_observation_unchecked(
                kind,
                &mut self.observations[i * obs_len..(i + 1) * obs_len],
            );
        }
        let m = env.metrics();
        put(self.rewards, i, result.map_or(0.0, |r| r.reward));
        put(self.terminations, i, result.is_some_and(|r| r.terminated));
        put(self.truncations, i, result.is_some_and(|r| r.truncated));
        put(self.resets, i, result.is_none());
        put(self.utility, i, m.utility);
        put(self.tracking_cost, i, m.tracking_cost);
        put(self.n_miss, i, m.n_miss);
        put(self.budget_fraction, i, m.budget_fraction);
        put(self.requested_fraction, i, m.requested_fraction);
        put(self.lagrange_multiplier, i, m.lagrange_multiplier);
        put(self.targets_present, i, m.targets_present);
        put(self.tracks, i, m.tracks);
        put(self.confirmations, i, m.confirmations);
        put(self.rejected_measurements, i, m.rejected_measurements);
        put(self.max_track_cost, i, m.max_track_cost);
        put(self.lost_tracks, i, m.lost_tracks);
        put(self.gospa, i, m.gospa);
        put(self.gospa_localisation, i, m.gospa_localisation);
        put(self.gospa_missed, i, m.gospa_missed);
        put(self.gospa_false, i, m.gospa_false);
        put(self.track_swaps, i, m.track_swaps);
        put(self.association_fallbacks, i, m.association_fallbacks);
        put(self.scan_time_s, i, m.scan_time_s);
        let rows = i * n..(i + 1) * n;
        if let Some(ids) = self.confirmed_target_id.get_mut(rows.clone()) {
            ids.fill(-1);
            if result.is_some() {
                for (k, c) in env.confirmations().iter().enumerate() {
                    ids[k] = c.target_id.map_or(-1, i64::from);
                }
            }
        }
        if let Some(inits) = self.confirmed_initiation_slots.get_mut(rows.clone()) {
            inits.fill(-1);
            if result.is_some() {
                for (k, c) in env.confirmations().iter().enumerate() {
                    inits[k] = c.initiation_slots.map_or(-1, i64::from);
                }
            }
        }
        if let Some(dwells) = self.executed_dwells.get_mut(rows.clone()) {
            match result {
                Some(_) => dwells.copy_from_slice(env.executed_dwells()),
                // A reset executes nothing (the env still holds the last episode's dwells).
                None => dwells.fill(0.0),
            }
        }
        if let Some(active) = self.active.get_mut(rows) {
            for (a, slot) in active.iter_mut().zip(env.tracks()) {
                *a = slot.is_some();
            }
        }
    }
}
