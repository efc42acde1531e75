//! Many radars stepped in one call, in parallel, into caller-owned buffers.
//!
//! Buffers are a structure of arrays: one flat slice per quantity, env-major (`M` entries,
//! or `M × k` for observations and per-slot quantities). Env `m` draws only from its own
//! stream `(seed, m)`, so results are bit-identical whatever the number of threads.
//!
//! ## Autoreset: gymnasium's `NEXT_STEP` mode
//! When env `m` ends an episode (terminated or truncated) in step `k`, step `k` returns its
//! last observation as usual. The next call to [`VecEnv::step`] ignores env `m`'s action,
//! resets it on its continuing stream, writes the first observation of the new episode,
//! reward 0, `terminated = truncated = false`, and sets `resets[m] = true`. Its metrics in
//! that call describe the fresh episode (zero utility and costs, `λ0`).

use std::sync::Arc;

use rayon::ThreadPool;

use crate::env::{Model, Observation, RadarEnv, StepResult};
use crate::error::{ActionError, BufferError, Error, Result};
use crate::rng::RandomSource;
use crate::snapshot;

/// The caller-owned output of one [`VecEnv::step`] (each slice env-major).
#[derive(Debug)]
pub struct StepBuffers<'a> {
    /// `M × obs_len` observations.
    pub observations: &'a mut [f64],
    /// `M` rewards.
    pub rewards: &'a mut [f64],
    /// `M` terminations (always false: the task has no terminal state).
    pub terminations: &'a mut [bool],
    /// `M` truncations (episode length reached).
    pub truncations: &'a mut [bool],
    /// `M` flags: this call reset the env instead of stepping it.
    pub resets: &'a mut [bool],
    /// `M` utilities `U_t`.
    pub utility: &'a mut [f64],
    /// `M` weighted tracking costs `Σ w c` (m²).
    pub tracking_cost: &'a mut [f64],
    /// `M` missed-target counts.
    pub n_miss: &'a mut [u32],
    /// `M` executed budget fractions `Σ τ/T0`.
    pub budget_fraction: &'a mut [f64],
    /// `M` requested budget fractions (raw action sum over `T0`).
    pub requested_fraction: &'a mut [f64],
    /// `M` multipliers `λ_t` that priced the reward.
    pub lagrange_multiplier: &'a mut [f64],
    /// `M` counts of true targets present.
    pub targets_present: &'a mut [u32],
    /// `M` counts of confirmed tracks.
    pub tracks: &'a mut [u32],
    /// `M` counts of tracks confirmed this step.
    pub confirmations: &'a mut [u32],
    /// `M × N`: target of each confirmation this step, in order (−1: false track or none).
    pub confirmed_target_id: &'a mut [i64],
    /// `M × N`: `T_init` (slots) of each confirmation this step (−1: unknown or none).
    pub confirmed_initiation_slots: &'a mut [i64],
}

macro_rules! split_fields {
    ($self:ident, $mid:expr, $obs:expr, $n:expr, [$($per_env:ident),*], [$($per_slot:ident),*]) => {{
        $(let $per_env = $self.$per_env.split_at_mut($mid);)*
        $(let $per_slot = $self.$per_slot.split_at_mut($mid * $n);)*
        let observations = $self.observations.split_at_mut($mid * $obs);
        (
            StepBuffers { observations: observations.0, $($per_env: $per_env.0,)* $($per_slot: $per_slot.0,)* },
            StepBuffers { observations: observations.1, $($per_env: $per_env.1,)* $($per_slot: $per_slot.1,)* },
        )
    }};
}

impl<'a> StepBuffers<'a> {
    /// Checks every length against `m` envs, `obs_len` and `n` slots.
    pub fn check(&self, m: usize, obs_len: usize, n: usize) -> Result<(), BufferError> {
        let lens: [(&'static str, usize, usize); 16] = [
            ("observations", self.observations.len(), m * obs_len),
            ("rewards", self.rewards.len(), m),
            ("terminations", self.terminations.len(), m),
            ("truncations", self.truncations.len(), m),
            ("resets", self.resets.len(), m),
            ("utility", self.utility.len(), m),
            ("tracking_cost", self.tracking_cost.len(), m),
            ("n_miss", self.n_miss.len(), m),
            ("budget_fraction", self.budget_fraction.len(), m),
            ("requested_fraction", self.requested_fraction.len(), m),
            ("lagrange_multiplier", self.lagrange_multiplier.len(), m),
            ("targets_present", self.targets_present.len(), m),
            ("tracks", self.tracks.len(), m),
            ("confirmations", self.confirmations.len(), m),
            ("confirmed_target_id", self.confirmed_target_id.len(), m * n),
            (
                "confirmed_initiation_slots",
                self.confirmed_initiation_slots.len(),
                m * n,
            ),
        ];
        for (name, got, expected) in lens {
            if got != expected {
                return Err(BufferError {
                    name,
                    expected,
                    got,
                });
            }
        }
        Ok(())
    }

    pub(crate) fn split_at(
        self,
        mid: usize,
        obs_len: usize,
        n: usize,
    ) -> (StepBuffers<'a>, StepBuffers<'a>) {
        split_fields!(
            self,
            mid,
            obs_len,
            n,
            [
                rewards,
                terminations,
                truncations,
                resets,
                utility,
                tracking_cost,
                n_miss,
                budget_fraction,
                requested_fraction,
                lagrange_multiplier,
                targets_present,
                tracks,
                confirmations
            ],
            [confirmed_target_id, confirmed_initiation_slots]
        )
    }

    /// Writes env `i`'s step (or reset, when `result` is `None`) into row `i`; `obs_len` and
    /// `n` are the observation length and the number of track slots.
    ///
    /// # Panics
    /// If a buffer is shorter than row `i` needs.
    pub fn write<R: RandomSource>(
        &mut self,
        i: usize,
        env: &RadarEnv<R>,
        result: Option<&StepResult>,
        kind: Observation,
        obs_len: usize,
        n: usize,
    ) {
        env.write_observation_unchecked(
            kind,
            &mut self.observations[i * obs_len..(i + 1) * obs_len],
        );
        let m = env.metrics();
        self.rewards[i] = result.map_or(0.0, |r| r.reward);
        self.terminations[i] = result.is_some_and(|r| r.terminated);
        self.truncations[i] = result.is_some_and(|r| r.truncated);
        self.resets[i] = result.is_none();
        self.utility[i] = m.utility;
        self.tracking_cost[i] = m.tracking_cost;
        self.n_miss[i] = m.n_miss;
        self.budget_fraction[i] = m.budget_fraction;
        self.requested_fraction[i] = m.requested_fraction;
        self.lagrange_multiplier[i] = m.lagrange_multiplier;
        self.targets_present[i] = m.targets_present;
        self.tracks[i] = m.tracks;
        self.confirmations[i] = m.confirmations;
        let ids = &mut self.confirmed_target_id[i * n..(i + 1) * n];
        let inits = &mut self.confirmed_initiation_slots[i * n..(i + 1) * n];
        ids.fill(-1);
        inits.fill(-1);
        if result.is_some() {
            for (k, c) in env.confirmations().iter().enumerate() {
                ids[k] = c.target_id.map_or(-1, i64::from);
                inits[k] = c.initiation_slots.map_or(-1, i64::from);
            }
        }
    }
}

/// `M` radars of one scenario.
pub struct VecEnv {
    model: Arc<Model>,
    envs: Vec<RadarEnv>,
    needs_reset: Vec<bool>,
    kind: Observation,
    pool: Option<ThreadPool>,
    threads: usize,
    levels: Vec<f64>,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("num_envs", &self.envs.len())
            .field("threads", &self.threads)
            .finish_non_exhaustive()
    }
}

/// Envs per parallel task, at least: below this, splitting costs more than it saves.
const MIN_CHUNK: usize = 32;

/// The most envs in one batch: about 4 GiB of state at the train scenario's size; more is
/// a mistake (or a job for several processes), not an allocation to attempt.
pub const MAX_ENVS: usize = 1 << 20;
/// The most worker threads of one batch.
pub const MAX_THREADS: usize = 256;

impl VecEnv {
    /// `num_envs` radars of `model`, env `m` on stream `(seed, m)`, stepped by `threads`
    /// worker threads (`None`: one per core).
    pub fn new(
        model: Arc<Model>,
        num_envs: usize,
        seed: u64,
        kind: Observation,
        threads: Option<usize>,
    ) -> Result<Self> {
        if !(1..=MAX_ENVS).contains(&num_envs) {
            return Err(Error::InvalidArgument {
                name: "num_envs",
                value: num_envs as f64,
                reason: "must lie in [1, 2**20]",
            });
        }
        if threads.is_some_and(|t| !(1..=MAX_THREADS).contains(&t)) {
            return Err(Error::InvalidArgument {
                name: "num_threads",
                value: threads.unwrap_or(0) as f64,
                reason: "must lie in [1, 256]",
            });
        }
        let threads = threads.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
        });
        let pool = if threads > 1 {
            let built = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
            Some(built.map_err(|_| Error::InvalidArgument {
                name: "num_threads",
                value: threads as f64,
                reason: "could not start the worker threads",
            })?)
        } else {
            None
        };
        let envs = (0..num_envs)
            .map(|m| RadarEnv::new(Arc::clone(&model), seed, m as u64))
            .collect();
        let s = model.scenario();
        let levels = (0..s.action.dwell_levels as usize)
            .map(|l| s.dwell_of_level(l))
            .collect();
        Ok(Self {
            envs,
            needs_reset: vec![false; num_envs],
            kind,
            pool,
            threads,
            levels,
            model,
        })
    }

    /// Number of envs `M`.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Worker threads.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Track slots per env `N`.
    pub fn max_tracks(&self) -> usize {
        self.model.scenario().max_tracks()
    }

    /// Observation entries per env.
    pub fn observation_len(&self) -> usize {
        self.kind.len(self.model.scenario())
    }

    /// The observation kind.
    pub fn observation_kind(&self) -> Observation {
        self.kind
    }

    /// The shared model.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The envs, for inspection.
    pub fn envs(&self) -> &[RadarEnv] {
        &self.envs
    }

    /// Which envs wait for their autoreset: they ended an episode in the last step, and the
    /// next step resets them instead of stepping.
    pub fn pending_resets(&self) -> &[bool] {
        &self.needs_reset
    }

    /// The whole simulation state of the batch as bytes ([`crate::snapshot`]).
    pub fn state(&self) -> Vec<u8> {
        snapshot::encode(&self.model, &self.envs, &self.needs_reset)
    }

    /// Restores a state from [`VecEnv::state`] of a batch of the same scenario and size; the
    /// batch then continues exactly as the one it was taken from. On an error nothing changes.
    pub fn set_state(&mut self, bytes: &[u8]) -> Result<()> {
        let (envs, needs_reset) = snapshot::decode(&self.model, bytes, self.envs.len())?;
        self.envs = envs;
        self.needs_reset = needs_reset;
        Ok(())
    }

    /// Dwell times (s) of the discrete levels.
    pub fn dwell_levels(&self) -> &[f64] {
        &self.levels
    }

    /// Resets every env (`Some(seed)`: env `m` restarts stream `(seed, m)`) and writes the
    /// first observations (`M × obs_len`).
    pub fn reset(&mut self, seed: Option<u64>, observations: &mut [f64]) -> Result<()> {
        self.reset_each(observations, |_, env| env.reset(seed))
    }

    /// Resets every env with one base seed per group of envs and writes the first
    /// observations: the `M` envs split into `G = seeds.len()` consecutive groups of `M / G`,
    /// and env `j` of group `g` restarts stream `(seeds[g], j)`, as env `j` of a batch of
    /// `M / G` seeded with `seeds[g]` would. This is how independent experiments (the members
    /// of a training population) share one batch: each group draws exactly what it would draw
    /// alone. `G = 1` is [`VecEnv::reset`] with `Some(seeds[0])`.
    pub fn reset_groups(&mut self, seeds: &[u64], observations: &mut [f64]) -> Result<()> {
        let m = self.envs.len();
        if seeds.is_empty() || m % seeds.len() != 0 {
            return Err(Error::InvalidArgument {
                name: "seeds",
                value: seeds.len() as f64,
                reason: "the number of group seeds must divide num_envs",
            });
        }
        let group = m / seeds.len();
        self.reset_each(observations, |i, env| {
            env.reset_on_stream(seeds[i / group], (i % group) as u64);
        })
    }

    /// Runs `reset(index, env)` on every env in parallel, writes the observations and clears
    /// the pending autoresets.
    fn reset_each(
        &mut self,
        observations: &mut [f64],
        reset: impl Fn(usize, &mut RadarEnv) + Sync,
    ) -> Result<()> {
        let obs_len = self.observation_len();
        if observations.len() != self.envs.len() * obs_len {
            return Err(BufferError {
                name: "observations",
                expected: self.envs.len() * obs_len,
                got: observations.len(),
            }
            .into());
        }
        let kind = self.kind;
        let chunk = self.chunk_len();
        let work = |first: usize, envs: &mut [RadarEnv], obs: &mut [f64]| {
            for (k, (env, out)) in envs
                .iter_mut()
                .zip(obs.chunks_exact_mut(obs_len))
                .enumerate()
            {
                reset(first + k, env);
                env.write_observation_unchecked(kind, out);
            }
        };
        let envs = &mut self.envs;
        match &self.pool {
            Some(pool) => pool.install(|| {
                use rayon::prelude::*;
                envs.par_chunks_mut(chunk)
                    .zip(observations.par_chunks_mut(chunk * obs_len))
                    .enumerate()
                    .for_each(|(c, (e, o))| work(c * chunk, e, o));
            }),
            None => work(0, envs, observations),
        }
        self.needs_reset.fill(false);
        Ok(())
    }

    /// Runs `f(index, env, row)` for every env and its `row_len`-entry row of `out`, in
    /// parallel on this batch's threads.
    pub fn for_each_env_row(
        &self,
        out: &mut [f64],
        row_len: usize,
        f: impl Fn(usize, &RadarEnv, &mut [f64]) + Sync,
    ) {
        // Below one chunk the work stays on this thread: waking the pool costs more.
        match &self.pool {
            Some(pool) if self.envs.len() > MIN_CHUNK => pool.install(|| {
                use rayon::prelude::*;
                self.envs
                    .par_iter()
                    .zip(out.par_chunks_mut(row_len))
                    .enumerate()
                    .with_min_len(MIN_CHUNK)
                    .for_each(|(i, (e, r))| f(i, e, r));
            }),
            _ => self
                .envs
                .iter()
                .zip(out.chunks_mut(row_len))
                .enumerate()
                .for_each(|(i, (e, r))| f(i, e, r)),
        }
    }

    /// Sets every env's λ (e.g. to resume a training run); `values` has one entry per env,
    /// each finite and non-negative.
    pub fn set_lagrange_multipliers(&mut self, values: &[f64]) -> Result<()> {
        if values.len() != self.envs.len() {
            return Err(BufferError {
                name: "lagrange_multipliers",
                expected: self.envs.len(),
                got: values.len(),
            }
            .into());
        }
        if let Some(&bad) = values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(Error::InvalidArgument {
                name: "lagrange_multiplier",
                value: bad,
                reason: "must be finite and non-negative",
            });
        }
        for (env, &v) in self.envs.iter_mut().zip(values) {
            env.set_lagrange_multiplier(v);
        }
        Ok(())
    }

    /// Resets the envs where `mask` is true on their continuing streams and rewrites their
    /// observation rows; the others are untouched. For adapters with same-step autoreset
    /// (stable-baselines3), which reset an env in the step that ends its episode.
    pub fn reset_some(&mut self, mask: &[bool], observations: &mut [f64]) -> Result<()> {
        let (m, obs_len) = (self.envs.len(), self.observation_len());
        if mask.len() != m {
            return Err(BufferError {
                name: "mask",
                expected: m,
                got: mask.len(),
            }
            .into());
        }
        if observations.len() != m * obs_len {
            return Err(BufferError {
                name: "observations",
                expected: m * obs_len,
                got: observations.len(),
            }
            .into());
        }
        for (i, env) in self.envs.iter_mut().enumerate().filter(|(i, _)| mask[*i]) {
            env.reset(None);
            self.needs_reset[i] = false;
            env.write_observation_unchecked(
                self.kind,
                &mut observations[i * obs_len..(i + 1) * obs_len],
            );
        }
        Ok(())
    }

    fn chunk_len(&self) -> usize {
        MIN_CHUNK.max(self.envs.len().div_ceil(self.threads * 4))
    }

    /// Steps every env with continuous dwell times `actions` (`M × N`, s). All actions are
    /// validated first: on an error no env has moved.
    pub fn step(&mut self, actions: &[f64], out: StepBuffers<'_>) -> Result<()> {
        self.check_actions(actions)?;
        out.check(self.envs.len(), self.observation_len(), self.max_tracks())?;
        self.step_validated(actions, out);
        Ok(())
    }

    /// Steps every env with discrete dwell levels (`M × N`, each in `0..L`).
    pub fn step_levels(&mut self, levels: &[i64], out: StepBuffers<'_>) -> Result<()> {
        let actions = self.level_dwells(levels)?;
        out.check(self.envs.len(), self.observation_len(), self.max_tracks())?;
        self.step_validated(&actions, out);
        Ok(())
    }

    /// The error [`Self::step`] would give for `actions` (`M × N` dwell times), without
    /// stepping.
    pub fn check_actions(&self, actions: &[f64]) -> Result<()> {
        let n = self.max_tracks();
        if actions.len() != self.envs.len() * n {
            return Err(ActionError::WrongLength {
                expected: self.envs.len() * n,
                got: actions.len(),
            }
            .into());
        }
        for (i, row) in actions.chunks_exact(n).enumerate() {
            crate::env::validate_action(row, n, i)?;
        }
        Ok(())
    }

    /// The dwell times (s) of discrete dwell levels (`M × N`, each in `0..L`), or the error
    /// [`Self::step_levels`] would give.
    pub fn level_dwells(&self, levels: &[i64]) -> Result<Vec<f64>> {
        let n = self.max_tracks();
        let m = self.envs.len();
        if levels.len() != m * n {
            return Err(ActionError::WrongLength {
                expected: m * n,
                got: levels.len(),
            }
            .into());
        }
        let max = self.levels.len() - 1;
        let mut actions = Vec::with_capacity(levels.len());
        for (k, &level) in levels.iter().enumerate() {
            let index = usize::try_from(level).ok().filter(|&l| l <= max);
            let Some(index) = index else {
                return Err(ActionError::LevelOutOfRange {
                    env: k / n,
                    slot: k % n,
                    value: level,
                    max,
                }
                .into());
            };
            actions.push(self.levels[index]);
        }
        Ok(actions)
    }

    fn step_validated(&mut self, actions: &[f64], out: StepBuffers<'_>) {
        let ctx = Leaf {
            kind: self.kind,
            obs_len: self.observation_len(),
            n: self.max_tracks(),
        };
        match &self.pool {
            Some(pool) if self.envs.len() > self.chunk_len() => {
                let chunk = self.chunk_len();
                let (envs, needs_reset) = (&mut self.envs, &mut self.needs_reset);
                pool.install(|| split_run(envs, needs_reset, actions, out, &ctx, chunk));
            }
            _ => ctx.run(&mut self.envs, &mut self.needs_reset, actions, out),
        }
    }
}

struct Leaf {
    kind: Observation,
    obs_len: usize,
    n: usize,
}

impl Leaf {
    fn run(
        &self,
        envs: &mut [RadarEnv],
        needs_reset: &mut [bool],
        actions: &[f64],
        mut out: StepBuffers<'_>,
    ) {
        for (i, (env, pending)) in envs.iter_mut().zip(needs_reset.iter_mut()).enumerate() {
            if *pending {
                env.reset(None);
                *pending = false;
                out.write(i, env, None, self.kind, self.obs_len, self.n);
            } else {
                let result = env.step_unchecked(&actions[i * self.n..(i + 1) * self.n]);
                *pending = result.terminated || result.truncated;
                out.write(i, env, Some(&result), self.kind, self.obs_len, self.n);
            }
        }
    }
}

/// Divide and conquer over envs with `rayon::join`: every leaf owns disjoint rows of every
/// buffer, so no synchronisation is needed and the result does not depend on the split.
fn split_run(
    envs: &mut [RadarEnv],
    needs_reset: &mut [bool],
    actions: &[f64],
    out: StepBuffers<'_>,
    ctx: &Leaf,
    chunk: usize,
) {
    if envs.len() <= chunk {
        ctx.run(envs, needs_reset, actions, out);
        return;
    }
    let mid = envs.len() / 2;
    let (ea, eb) = envs.split_at_mut(mid);
    let (ra, rb) = needs_reset.split_at_mut(mid);
    let (aa, ab) = actions.split_at(mid * ctx.n);
    let (oa, ob) = out.split_at(mid, ctx.obs_len, ctx.n);
    rayon::join(
        || split_run(ea, ra, aa, oa, ctx, chunk),
        || split_run(eb, rb, ab, ob, ctx, chunk),
    );
}

/// Owned buffers for a [`VecEnv`], for Rust callers, tests and benches.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OwnedBuffers {
    /// Each field as in [`StepBuffers`].
    pub observations: Vec<f64>,
    pub rewards: Vec<f64>,
    pub terminations: Vec<bool>,
    pub truncations: Vec<bool>,
    pub resets: Vec<bool>,
    pub utility: Vec<f64>,
    pub tracking_cost: Vec<f64>,
    pub n_miss: Vec<u32>,
    pub budget_fraction: Vec<f64>,
    pub requested_fraction: Vec<f64>,
    pub lagrange_multiplier: Vec<f64>,
    pub targets_present: Vec<u32>,
    pub tracks: Vec<u32>,
    pub confirmations: Vec<u32>,
    pub confirmed_target_id: Vec<i64>,
    pub confirmed_initiation_slots: Vec<i64>,
}

impl OwnedBuffers {
    /// Buffers sized for `env`.
    pub fn for_env(env: &VecEnv) -> Self {
        Self::new(env.num_envs(), env.max_tracks(), env.observation_len())
    }

    /// Buffers for `m` envs with `n` track slots and `o` observation entries each.
    pub fn new(m: usize, n: usize, o: usize) -> Self {
        Self {
            observations: vec![0.0; m * o],
            rewards: vec![0.0; m],
            terminations: vec![false; m],
            truncations: vec![false; m],
            resets: vec![false; m],
            utility: vec![0.0; m],
            tracking_cost: vec![0.0; m],
            n_miss: vec![0; m],
            budget_fraction: vec![0.0; m],
            requested_fraction: vec![0.0; m],
            lagrange_multiplier: vec![0.0; m],
            targets_present: vec![0; m],
            tracks: vec![0; m],
            confirmations: vec![0; m],
            confirmed_target_id: vec![0; m * n],
            confirmed_initiation_slots: vec![0; m * n],
        }
    }

    /// Borrows every buffer for one step.
    pub fn view(&mut self) -> StepBuffers<'_> {
        StepBuffers {
            observations: &mut self.observations,
            rewards: &mut self.rewards,
            terminations: &mut self.terminations,
            truncations: &mut self.truncations,
            resets: &mut self.resets,
            utility: &mut self.utility,
            tracking_cost: &mut self.tracking_cost,
            n_miss: &mut self.n_miss,
            budget_fraction: &mut self.budget_fraction,
            requested_fraction: &mut self.requested_fraction,
            lagrange_multiplier: &mut self.lagrange_multiplier,
            targets_present: &mut self.targets_present,
            tracks: &mut self.tracks,
            confirmations: &mut self.confirmations,
            confirmed_target_id: &mut self.confirmed_target_id,
            confirmed_initiation_slots: &mut self.confirmed_initiation_slots,
        }
    }
}
