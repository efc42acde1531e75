//! # `radar_core`
//!
//! The simulated track-while-scan radar of cdrl, after Lu, Gursoy, Mohan and Varshney,
//! "Constrained Deep Reinforcement Learning for Cognitive Radar Resource Management", with
//! every modelling choice the paper leaves open fixed as in the project's `docs/model.md`.
//!
//! ## Symbols
//! Time is slotted: slot `t = 0, 1, …` lasts the revisit interval `T0` (s). A target's state
//! is `x = [x, y, ẋ, ẏ]ᵀ` (m, m/s) around the radar at the origin; `F(T0)` and `Q(T0)σ²_w`
//! are the constant-velocity transition and process noise. A tracking dwell of `τ` seconds
//! gives `z = [r, θ]ᵀ = h(x) + v` with `v ~ N(0, R)`, `R = diag(σ²_r0, σ²_θ0)/SNR(τ, r)`.
//! Each confirmed track `n` (one of `N` slots) runs an EKF with covariance `P`; its cost is
//! `c_n = trace(E P Eᵀ)`. The rest of the slot, `τ_s = T0 − Σ τ_n`, scans 360°/φ beams;
//! detections feed M-of-N initiation buffers. The utility is
//! `U = −Σ w_n c_n − β N_miss`, the reward `r = U − λ (Σ τ_n/T0 − Θmax)`, and the dual
//! variable moves as `λ ← max(0, λ + α (Σ τ_n/T0 − Θmax))`.
//!
//! ## Example
//! ```
//! use radar_core::{Model, Observation, OwnedBuffers, Scenario, VecEnv};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scenario = Scenario::from_toml_str("[spawn]\ninitial_targets_min = 1\ninitial_targets_max = 5\n")?;
//! let model = Model::new(scenario)?; // validates, builds the Pd table
//! let mut env = VecEnv::new(model, 64, 7, Observation::Centralized, None)?;
//! let mut bufs = OwnedBuffers::for_env(&env); // caller-owned, structure of arrays
//! env.reset(Some(7), &mut bufs.observations)?;
//! let dwell = vec![0.4; 64 * env.max_tracks()]; // seconds, by track slot
//! env.step(&dwell, bufs.view())?;
//! assert!(bufs.budget_fraction.iter().all(|&f| f <= 1.0));
//! # Ok(())
//! # }
//! ```
//!
//! ## Layout
//! One module per concept: [`config`] (the scenario), [`dynamics`] (truth), [`measurement`],
//! [`detection`] (Shnidman, Pd table), [`ekf`], [`association`] (GNN), [`jpda`], [`origin`] (dwells that see every target in
//! their beam, `[association]`), [`gospa`] (tracks against truth), [`scan`],
//! [`initiation`] (M-of-N buffers), [`tracker`], [`weights`], [`budget`] (utility, reward, λ),
//! [`model`] (a validated scenario and its tables), [`randomize`] (per-episode features), [`env`](mod@env) (one radar), [`outputs`] (what a step returns), [`vec_env`] (many, in parallel), [`snapshot`] (env state as bytes), [`rollout`] (many slots under a built-in policy in one call) and [`baselines`] (EA, DA, OA).

pub mod association;
pub mod baselines;
pub mod bookkeeping;
pub mod budget;
pub mod config;
pub mod detection;
pub mod dynamics;
pub mod ekf;
pub mod env;
pub mod error;
pub mod gospa;
pub mod initiation;
pub mod jpda;
pub mod measurement;
pub mod model;
pub mod observation;
pub mod origin;
pub mod outputs;
pub mod randomize;
pub mod rng;
pub mod rollout;
pub mod scan;
pub mod sensor;
pub mod snapshot;
pub mod tracker;
pub mod types;
pub mod vec_env;
pub mod weights;

pub use config::Scenario;

pub use error::{ActionError, ConfigError, Error, FilterError, Result};

pub use env::{Model, Observation, RadarEnv, Segment, StepMetrics, StepResult};
pub use vec_env::{OwnedBuffers, StepBuffers, VecEnv};
