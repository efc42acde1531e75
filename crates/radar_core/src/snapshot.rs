//! Env snapshots: the whole simulation state of a batch of envs as bytes.
//!
//! A snapshot holds every env's random stream position, truth, tracks, initiation buffers, λ,
//! slot and last step's outputs, and which envs wait for an autoreset; restoring it into an
//! env of the same scenario continues bit-identically. It is what pickling an env, branching a
//! simulation (rollout or tree-search planners) and moving an env to another process use.
//!
//! The encoding is CBOR (RFC 8949, via `ciborium`): self-describing, so a damaged or foreign
//! byte string is an error rather than a misread, and readable outside Rust. Decoding is
//! data only (no code runs) and bounded (`ciborium` limits nesting, `serde` caps
//! preallocation), and every env state is checked against the model before use
//! ([`RadarEnv::from_state`]). The envelope names the format version and the scenario by
//! [`Model::fingerprint`]: a snapshot is refused by an env of another scenario.

use std::sync::Arc;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::env::{EnvState, Model, RadarEnv};
use crate::error::{Error, Result};
use crate::rng::RandomSource;

/// Marks a cdrl snapshot.
const MAGIC: &str = "cdrl env state";
/// The layout version; a change to any serialised state type bumps it.
pub const FORMAT_VERSION: u32 = 2;

#[derive(Serialize)]
struct Out<'a, R> {
    magic: &'static str,
    format: u32,
    scenario: u64,
    envs: &'a [RadarEnv<R>],
    needs_reset: &'a [bool],
}

#[derive(Deserialize)]
struct In<R> {
    magic: String,
    format: u32,
    scenario: u64,
    envs: Vec<EnvState<R>>,
    needs_reset: Vec<bool>,
}

/// The snapshot of `envs` (all running `model`) and their pending autoresets.
///
/// # Panics
/// Never: writing into a `Vec` cannot fail, and every state type has a CBOR form.
pub fn encode<R: Serialize>(model: &Model, envs: &[RadarEnv<R>], needs_reset: &[bool]) -> Vec<u8> {
    let out = Out {
        magic: MAGIC,
        format: FORMAT_VERSION,
        scenario: model.fingerprint(),
        envs,
        needs_reset,
    };
    let mut bytes = Vec::new();
    ciborium::into_writer(&out, &mut bytes).expect("writing into a Vec cannot fail");
    bytes
}

/// The envs and pending autoresets of snapshot `bytes`, which must hold `num_envs` envs of
/// `model`'s scenario.
pub fn decode<R: DeserializeOwned + RandomSource>(
    model: &Arc<Model>,
    bytes: &[u8],
    num_envs: usize,
) -> Result<(Vec<RadarEnv<R>>, Vec<bool>)> {
    let bad = |reason: String| Error::State(reason);
    let state: In<R> = ciborium::from_reader(bytes).map_err(|e| {
        bad(format!(
            "cannot decode it ({e}); it was not made by get_state()"
        ))
    })?;
    if state.magic != MAGIC {
        return Err(bad("it is not a cdrl env state".into()));
    }
    if state.format != FORMAT_VERSION {
        return Err(bad(format!(
            "it has format version {}, this build reads {FORMAT_VERSION}",
            state.format
        )));
    }
    if state.scenario != model.fingerprint() {
        return Err(bad("it belongs to another scenario".into()));
    }
    if state.envs.len() != num_envs || state.needs_reset.len() != num_envs {
        return Err(bad(format!(
            "it holds {} envs, this batch has {num_envs}",
            state.envs.len()
        )));
    }
    let envs = state
        .envs
        .into_iter()
        .enumerate()
        .map(|(i, s)| {
            RadarEnv::from_state(Arc::clone(model), s).map_err(|e| bad(format!("env {i}: {e}")))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((envs, state.needs_reset))
}
