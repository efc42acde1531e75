//! Rollouts without a caller between slots: a built-in policy and a [`VecEnv`] stepped for
//! many slots in one call, for datasets and large evaluations at simulator speed.
//!
//! [`collect`] writes `T` slots of a batch of `M` envs into one set of [`StepBuffers`] of
//! `T × M` rows, slot-major: row `t M + m` is env `m`'s output of the `t`-th step, so every
//! buffer reads as a `(T, M, …)` array. The actions each step executed go to their own
//! `T × M × N` buffer. Collecting `T1` slots and then `T2` more gives exactly the rows of one
//! call of `T1 + T2` slots: a [`Policy`] keeps its random streams between calls.

use crate::baselines::{Baseline, allocate_batch, check_track_fractions};
use crate::error::{BufferError, Error, Result};
use crate::rng::{RandomSource, StreamRng};
use crate::vec_env::{StepBuffers, VecEnv};

/// A policy the core can run by itself.
#[derive(Debug, Clone)]
pub enum Policy {
    /// EA, DA or OA with tracking fraction δ, one for all envs or one per env.
    Baseline {
        /// The allocation rule.
        rule: Baseline,
        /// δ for all envs (one value) or per env.
        track_fractions: Vec<f64>,
    },
    /// The same dwell times (s, by track slot) in every env and slot; masking and scaling
    /// apply as for any action.
    Constant(Vec<f64>),
    /// Dwell times uniform on `[low, high)` s, independently per env, track slot and slot;
    /// env `m` draws from stream `(seed, m)`, so the draws do not depend on threads.
    Uniform {
        /// Lower bound (s).
        low: f64,
        /// Upper bound (s).
        high: f64,
        /// One stream per env.
        streams: Vec<StreamRng>,
    },
}

impl Policy {
    /// The uniform policy on `[low, high)` s for `num_envs` envs, seeded with `seed`.
    pub fn uniform(low: f64, high: f64, seed: u64, num_envs: usize) -> Result<Self> {
        if !(low.is_finite() && high.is_finite() && 0.0 <= low && low <= high) {
            return Err(Error::InvalidArgument {
                name: "low, high",
                value: if low.is_finite() && low >= 0.0 {
                    high
                } else {
                    low
                },
                reason: "need finite 0 <= low <= high (s)",
            });
        }
        let streams = (0..num_envs as u64)
            .map(|m| StreamRng::new(seed, m))
            .collect();
        Ok(Self::Uniform { low, high, streams })
    }

    /// Checks the policy against `env`, so that [`collect`] cannot fail halfway.
    fn check<R: RandomSource + Send + Sync>(&self, env: &VecEnv<R>) -> Result<()> {
        let (m, n) = (env.num_envs(), env.max_tracks());
        match self {
            Self::Baseline {
                track_fractions, ..
            } => check_track_fractions(track_fractions, m),
            Self::Constant(dwells) => {
                crate::env::validate_action(dwells, n, 0)?;
                Ok(())
            }
            Self::Uniform { streams, .. } if streams.len() != m => Err(BufferError {
                name: "uniform policy streams",
                expected: m,
                got: streams.len(),
            }
            .into()),
            Self::Uniform { .. } => Ok(()),
        }
    }

    /// The actions (`M × N`, s) of every env's next slot.
    fn act<R: RandomSource + Send + Sync>(
        &mut self,
        env: &VecEnv<R>,
        out: &mut [f64],
    ) -> Result<()> {
        let n = env.max_tracks();
        match self {
            Self::Baseline {
                rule,
                track_fractions,
            } => allocate_batch(env, *rule, track_fractions, out),
            Self::Constant(dwells) => {
                for row in out.chunks_exact_mut(n) {
                    row.copy_from_slice(dwells);
                }
                Ok(())
            }
            Self::Uniform { low, high, streams } => {
                for (row, rng) in out.chunks_exact_mut(n).zip(streams.iter_mut()) {
                    for a in row {
                        *a = rng.uniform_in(*low, *high);
                    }
                }
                Ok(())
            }
        }
    }
}

/// Steps `env` for `slots` slots under `policy`: the actions go to `actions` (`T × M × N`)
/// and the step outputs to `out`, a set of buffers for `T × M` rows (slot-major). Everything
/// is checked before the first step; on an error no env has moved.
pub fn collect<R: RandomSource + Send + Sync>(
    env: &mut VecEnv<R>,
    policy: &mut Policy,
    slots: usize,
    actions: &mut [f64],
    out: StepBuffers<'_>,
) -> Result<()> {
    let (m, n, obs_len) = (env.num_envs(), env.max_tracks(), env.observation_len());
    policy.check(env)?;
    out.check(slots * m, obs_len, n)?;
    if actions.len() != slots * m * n {
        return Err(BufferError {
            name: "actions",
            expected: slots * m * n,
            got: actions.len(),
        }
        .into());
    }
    let mut rest = out;
    for a in actions.chunks_exact_mut(m * n) {
        let (now, later) = rest.split_at(m, obs_len, n);
        policy.act(env, a)?;
        env.step(a, now)?;
        rest = later;
    }
    Ok(())
}
