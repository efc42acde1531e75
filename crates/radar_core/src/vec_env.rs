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
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::env::{Model, Observation, RadarEnv};
use crate::error::{ActionError, BufferError, Error, Result};
use crate::rng::{RandomSource, StreamRng};
use crate::snapshot;

pub use crate::outputs::{OwnedBuffers, RowLayout, StepBuffers};

/// `M` radars of one scenario, each drawing from its own random source: seeded streams
/// (`StreamRng`, the default) or replayed noise sequences (`ReplaySource`, for cross-checks).
pub struct VecEnv<R = StreamRng> {
    model: Arc<Model>,
    envs: Vec<RadarEnv<R>>,
    needs_reset: Vec<bool>,
    kind: Observation,
    pool: Option<ThreadPool>,
    threads: usize,
    levels: Vec<f64>,
}

impl<R> std::fmt::Debug for VecEnv<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("num_envs", &self.envs.len())
            .field("threads", &self.threads)
            .finish_non_exhaustive()
    }
}

/// Envs per parallel task, at least: below this, splitting costs more than it saves.
pub const MIN_CHUNK: usize = 32;

/// The most envs in one batch: about 4 GiB of state at the train scenario's size; more is
/// a mistake (or a job for several processes), not an allocation to attempt.
pub const MAX_ENVS: usize = 1 << 20;
/// The most worker threads of one batch.
pub const MAX_THREADS: usize = 256;

impl VecEnv<StreamRng> {
    /// `num_envs` radars of `model`, env `m` on stream `(seed, m)`, stepped by `threads`
    /// worker threads (`None`: one per core).
    pub fn new(
        model: Arc<Model>,
        num_envs: usize,
        seed: u64,
        kind: Observation,
        threads: Option<usize>,
    ) -> Result<Self> {
        check_num_envs(num_envs)?;
        let envs = (0..num_envs)
            .map(|m| RadarEnv::new(Arc::clone(&model), seed, m as u64))
            .collect();
        Self::from_envs(model, envs, kind, threads)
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
}

fn check_num_envs(num_envs: usize) -> Result<()> {
    if (1..=MAX_ENVS).contains(&num_envs) {
        Ok(())
    } else {
        Err(Error::InvalidArgument {
            name: "num_envs",
            value: num_envs as f64,
            reason: "must lie in [1, 2**20]",
        })
    }
}

impl<R: RandomSource + Send + Sync> VecEnv<R> {
    /// A batch of `envs` (each running `model`), stepped by `threads` worker threads
    /// (`None`: one per core).
    pub fn from_envs(
        model: Arc<Model>,
        envs: Vec<RadarEnv<R>>,
        kind: Observation,
        threads: Option<usize>,
    ) -> Result<Self> {
        let num_envs = envs.len();
        check_num_envs(num_envs)?;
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
    pub fn envs(&self) -> &[RadarEnv<R>] {
        &self.envs
    }

    /// Which envs wait for their autoreset: they ended an episode in the last step, and the
    /// next step resets them instead of stepping.
    pub fn pending_resets(&self) -> &[bool] {
        &self.needs_reset
    }

    /// Dwell times (s) of the discrete levels.
    pub fn dwell_levels(&self) -> &[f64] {
        &self.levels
    }

    /// Starts a new episode in every env on its continuing random source and writes the
    /// first observations.
    pub fn restart(&mut self, observations: &mut [f64]) -> Result<()> {
        self.reset_each(observations, |_, env| env.restart())
    }

    /// Runs `reset(index, env)` on every env in parallel, writes the observations and clears
    /// the pending autoresets.
    fn reset_each(
        &mut self,
        observations: &mut [f64],
        reset: impl Fn(usize, &mut RadarEnv<R>) + Sync,
    ) -> Result<()> {
        self.check_observations(observations)?;
        let obs_len = self.observation_len();
        let kind = self.kind;
        let chunk = self.chunk_len();
        let work = |first: usize, envs: &mut [RadarEnv<R>], obs: &mut [f64]| {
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

    /// Writes every env's current observation (what its last step or reset returned) into
    /// `observations` (`num_envs × observation_len`, env-major).
    pub fn write_observations(&self, observations: &mut [f64]) -> Result<()> {
        self.check_observations(observations)?;
        let (o, kind) = (self.observation_len(), self.kind);
        self.for_each_env_row(observations, o, MIN_CHUNK, |_, env, row| {
            env.write_observation_unchecked(kind, row);
        });
        Ok(())
    }

    /// An observation buffer must hold every env's row.
    fn check_observations(&self, observations: &[f64]) -> Result<()> {
        let expected = self.envs.len() * self.observation_len();
        if observations.len() == expected {
            return Ok(());
        }
        Err(BufferError {
            name: "observations",
            expected,
            got: observations.len(),
        }
        .into())
    }

    /// Runs `f(index, env, row)` for every env and its `row_len`-entry row of `out`, in
    /// parallel on this batch's threads, at least `min_envs` envs to a task (the smallest
    /// batch worth waking a thread for: [`MIN_CHUNK`] for work of a microsecond per env, fewer
    /// for heavier work such as OA's optimisation).
    pub fn for_each_env_row(
        &self,
        out: &mut [f64],
        row_len: usize,
        min_envs: usize,
        f: impl Fn(usize, &RadarEnv<R>, &mut [f64]) + Sync,
    ) {
        let min_envs = min_envs.max(1);
        // Below two tasks' worth the work stays on this thread: waking the pool costs more.
        match &self.pool {
            Some(pool) if self.envs.len() >= 2 * min_envs => pool.install(|| {
                use rayon::prelude::*;
                self.envs
                    .par_iter()
                    .zip(out.par_chunks_mut(row_len))
                    .enumerate()
                    .with_min_len(min_envs)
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
            env.restart();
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
                    track_slot: k % n,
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
        let ctx = SerialStep(RowLayout {
            kind: self.kind,
            obs_len: self.observation_len(),
            n: self.max_tracks(),
        });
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

/// One step of a run of envs on the calling thread (what each parallel task does), with the
/// layout it writes.
struct SerialStep(RowLayout);

impl SerialStep {
    fn run<R: RandomSource>(
        &self,
        envs: &mut [RadarEnv<R>],
        needs_reset: &mut [bool],
        actions: &[f64],
        mut out: StepBuffers<'_>,
    ) {
        for (i, (env, pending)) in envs.iter_mut().zip(needs_reset.iter_mut()).enumerate() {
            if *pending {
                env.restart();
                *pending = false;
                out.write(i, env, None, self.0);
            } else {
                let n = self.0.n;
                let result = env.step_unchecked(&actions[i * n..(i + 1) * n]);
                *pending = result.terminated || result.truncated;
                out.write(i, env, Some(&result), self.0);
            }
        }
    }
}

/// Divide and conquer over envs with `rayon::join`: every leaf owns disjoint rows of every
/// buffer, so no synchronisation is needed and the result does not depend on the split.
fn split_run<R: RandomSource + Send>(
    envs: &mut [RadarEnv<R>],
    needs_reset: &mut [bool],
    actions: &[f64],
    out: StepBuffers<'_>,
    ctx: &SerialStep,
    chunk: usize,
) {
    if envs.len() <= chunk {
        ctx.run(envs, needs_reset, actions, out);
        return;
    }
    let mid = envs.len() / 2;
    let (ea, eb) = envs.split_at_mut(mid);
    let (ra, rb) = needs_reset.split_at_mut(mid);
    let (aa, ab) = actions.split_at(mid * ctx.0.n);
    let (oa, ob) = out.split_at(mid, ctx.0.obs_len, ctx.0.n);
    rayon::join(
        || split_run(ea, ra, aa, oa, ctx, chunk),
        || split_run(eb, rb, ab, ob, ctx, chunk),
    );
}

impl<R: Serialize> VecEnv<R> {
    /// The whole simulation state of the batch as bytes ([`crate::snapshot`]).
    pub fn state(&self) -> Vec<u8> {
        snapshot::encode(&self.model, &self.envs, &self.needs_reset)
    }
}

impl<R: DeserializeOwned + RandomSource> VecEnv<R> {
    /// Restores a state from [`VecEnv::state`] of a batch of the same scenario and size; the
    /// batch then continues exactly as the one it was taken from. On an error nothing changes.
    pub fn set_state(&mut self, bytes: &[u8]) -> Result<()> {
        let (envs, needs_reset) = snapshot::decode(&self.model, bytes, self.envs.len())?;
        self.envs = envs;
        self.needs_reset = needs_reset;
        Ok(())
    }
}

impl OwnedBuffers {
    /// Buffers sized for `env`.
    pub fn for_env<R: RandomSource + Send + Sync>(env: &VecEnv<R>) -> Self {
        Self::new(env.num_envs(), env.max_tracks(), env.observation_len())
    }
}
