//! The paper's baselines as pure functions of a radar's confirmed tracks (paper, "Numerical
//! Results"; docs/model.md §8): equal allocation (EA), distance-based allocation (DA) and
//! optimization-based allocation (OA). Each splits the tracking budget `δ T0`
//! (`track_fraction` δ) among the tracks; with no track everything goes to scanning.
//!
//! The baselines decide from what the radar knows before the slot: each track's predicted
//! position (the last posterior moved one slot by `F`), its current weight and, for OA, the
//! interference factor at the predicted position.

pub mod oa;

use crate::env::RadarEnv;
use crate::error::{Error, Result};
use crate::measurement::interference_factor;
use crate::rng::RandomSource;
use crate::vec_env::VecEnv;

pub use oa::{OaModel, OaSolution, OaTrack};

/// Which baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Baseline {
    /// Equal allocation.
    Equal,
    /// Distance-based allocation.
    Distance,
    /// Optimization-based allocation (Schöpe et al. 2019).
    Optimization,
}

impl std::str::FromStr for Baseline {
    type Err = Error;

    /// `"ea"`, `"da"` or `"oa"`.
    fn from_str(name: &str) -> Result<Self> {
        match name {
            "ea" => Ok(Self::Equal),
            "da" => Ok(Self::Distance),
            "oa" => Ok(Self::Optimization),
            other => Err(Error::UnknownName {
                kind: "baseline",
                name: other.to_owned(),
                expected: "\"ea\", \"da\" or \"oa\"",
            }),
        }
    }
}

/// What a baseline knows of one track before the slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forecast {
    /// Predicted range (m).
    pub range_m: f64,
    /// Current weight `w_n`.
    pub weight: f64,
    /// Interference factor at the predicted position.
    pub noise_factor: f64,
}

/// The forecast of every slot of `env` (`None` for an empty slot).
pub fn forecasts<R: RandomSource>(env: &RadarEnv<R>, out: &mut Vec<Option<Forecast>>) {
    let s = env.scenario();
    let dt = s.time.revisit_interval_s;
    out.clear();
    out.extend(env.tracks().iter().map(|slot| {
        slot.map(|t| {
            let p = t.filter.predicted_position(dt);
            Forecast {
                range_m: p.norm(),
                weight: t.weight,
                noise_factor: interference_factor(env.interference(), &p),
            }
        })
    }));
}

/// EA: `budget_s` split equally among the active slots.
pub fn equal_allocation(
    active: impl Iterator<Item = bool> + Clone,
    budget_s: f64,
    out: &mut [f64],
) {
    let count = active.clone().filter(|&a| a).count();
    for (o, a) in out.iter_mut().zip(active) {
        *o = if a { budget_s / count as f64 } else { 0.0 };
    }
}

/// DA: `budget_s` split in proportion to the predicted ranges.
pub fn distance_allocation(ranges: &[Option<f64>], budget_s: f64, out: &mut [f64]) {
    let total: f64 = ranges.iter().flatten().sum();
    for (o, r) in out.iter_mut().zip(ranges) {
        *o = match r {
            Some(r) if total > 0.0 => budget_s * r / total,
            _ => 0.0,
        };
    }
}

/// Checks a track fraction δ ∈ [0, 1].
pub fn check_track_fraction(track_fraction: f64) -> Result<()> {
    if track_fraction.is_finite() && (0.0..=1.0).contains(&track_fraction) {
        Ok(())
    } else {
        Err(Error::InvalidArgument {
            name: "track_fraction",
            value: track_fraction,
            reason: "must lie in [0, 1]",
        })
    }
}

/// Checks that a per-env argument of a batch of `m` envs holds one value for all or one per env.
fn check_per_env(name: &'static str, values: &[f64], m: usize) -> Result<()> {
    if values.len() == 1 || values.len() == m {
        return Ok(());
    }
    Err(crate::error::BufferError {
        name,
        expected: m,
        got: values.len(),
    }
    .into())
}

/// Checks track fractions for a batch of `m` envs: one δ for all, or one per env, each in
/// [0, 1].
pub fn check_track_fractions(track_fractions: &[f64], m: usize) -> Result<()> {
    check_per_env("track_fractions", track_fractions, m)?;
    track_fractions
        .iter()
        .try_for_each(|&f| check_track_fraction(f))
}

/// The dwell times (s, by slot) that `baseline` chooses for `env`'s next slot.
pub fn allocate<R: RandomSource>(
    env: &RadarEnv<R>,
    baseline: Baseline,
    track_fraction: f64,
    out: &mut [f64],
) -> Result<()> {
    allocate_priced(env, baseline, track_fraction, 0.0, out)
}

/// Checks a price of dwell (m² of weighted cost per second): finite and ≥ 0, and 0 for any
/// baseline but OA, the only one that weighs a cost against time.
pub fn check_price(baseline: Baseline, price: f64) -> Result<()> {
    if !(price.is_finite() && price >= 0.0) {
        return Err(Error::InvalidArgument {
            name: "price",
            value: price,
            reason: "must be finite and non-negative",
        });
    }
    if price > 0.0 && baseline != Baseline::Optimization {
        return Err(Error::InvalidArgument {
            name: "price",
            value: price,
            reason: "applies to \"oa\" only (EA and DA do not weigh a cost against time)",
        });
    }
    Ok(())
}

/// [`allocate`] with OA's multiplier floored at `price` ([`OaModel::allocate_priced`]): a slot
/// whose tracks are cheap spends less than `track_fraction` of T0. `price = 0` is [`allocate`].
pub fn allocate_priced<R: RandomSource>(
    env: &RadarEnv<R>,
    baseline: Baseline,
    track_fraction: f64,
    price: f64,
    out: &mut [f64],
) -> Result<()> {
    check_track_fraction(track_fraction)?;
    check_price(baseline, price)?;
    let n = env.scenario().max_tracks();
    if out.len() != n {
        return Err(crate::error::BufferError {
            name: "dwell_times",
            expected: n,
            got: out.len(),
        }
        .into());
    }
    let budget = track_fraction * env.scenario().time.revisit_interval_s;
    let mut fc = Vec::with_capacity(n);
    forecasts(env, &mut fc);
    match baseline {
        Baseline::Equal => equal_allocation(fc.iter().map(Option::is_some), budget, out),
        Baseline::Distance => {
            let ranges: Vec<Option<f64>> = fc.iter().map(|f| f.map(|f| f.range_m)).collect();
            distance_allocation(&ranges, budget, out);
        }
        Baseline::Optimization => {
            let model = OaModel::from_scenario(env.scenario());
            let tracks: Vec<OaTrack> = fc
                .iter()
                .flatten()
                .map(|f| OaTrack {
                    range_m: f.range_m,
                    weight: f.weight,
                    noise_factor: f.noise_factor,
                })
                .collect();
            let mut dwell = vec![0.0; tracks.len()];
            model.allocate_priced(&tracks, budget, price, &mut dwell);
            let mut it = dwell.into_iter();
            for (o, f) in out.iter_mut().zip(&fc) {
                *o = if f.is_some() {
                    it.next().unwrap_or(0.0)
                } else {
                    0.0
                };
            }
        }
    }
    Ok(())
}

/// [`allocate`] for every env of a batch, in parallel, into `out` (`M × N`).
///
/// `track_fractions` holds one δ for every env, or a single δ for all of them: a policy that
/// picks each radar's tracking budget per slot keeps the baseline's split between tracks.
pub fn allocate_batch<R: RandomSource + Send + Sync>(
    envs: &VecEnv<R>,
    baseline: Baseline,
    track_fractions: &[f64],
    out: &mut [f64],
) -> Result<()> {
    allocate_batch_priced(envs, baseline, track_fractions, &[0.0], out)
}

/// [`allocate_priced`] for every env of a batch: [`allocate_batch`] with a price of dwell per
/// env (`prices`: one for every env, or a single one for all).
pub fn allocate_batch_priced<R: RandomSource + Send + Sync>(
    envs: &VecEnv<R>,
    baseline: Baseline,
    track_fractions: &[f64],
    prices: &[f64],
    out: &mut [f64],
) -> Result<()> {
    let m = envs.num_envs();
    check_track_fractions(track_fractions, m)?;
    check_per_env("prices", prices, m)?;
    prices.iter().try_for_each(|&p| check_price(baseline, p))?;
    let n = envs.max_tracks();
    if out.len() != m * n {
        return Err(crate::error::BufferError {
            name: "dwell_times",
            expected: m * n,
            got: out.len(),
        }
        .into());
    }
    let pick = |values: &[f64], i: usize| values[if values.len() == 1 { 0 } else { i }];
    // OA solves an optimisation per env (several µs); EA and DA are a few arithmetic
    // operations, for which only large batches are worth splitting.
    let min_envs = match baseline {
        Baseline::Optimization => 4,
        _ => crate::vec_env::MIN_CHUNK,
    };
    envs.for_each_env_row(out, n, min_envs, |i, env, row| {
        // Arguments were checked above, so a per-env error cannot occur.
        let _ = allocate_priced(
            env,
            baseline,
            pick(track_fractions, i),
            pick(prices, i),
            row,
        );
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_allocation_exact() {
        let mut out = [9.0; 5];
        equal_allocation([true, false, true, true, false].into_iter(), 2.25, &mut out);
        assert_eq!(out, [0.75, 0.0, 0.75, 0.75, 0.0]);
        equal_allocation([false; 5].into_iter(), 2.25, &mut out);
        assert_eq!(out, [0.0; 5]);
        equal_allocation(
            [false, true, false, false, false].into_iter(),
            2.25,
            &mut out,
        );
        assert_eq!(out, [0.0, 2.25, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn distance_allocation_exact() {
        let mut out = [9.0; 4];
        distance_allocation(
            &[Some(6000.0), None, Some(9000.0), Some(15000.0)],
            2.25,
            &mut out,
        );
        for (got, want) in out.iter().zip([2.25 * 0.2, 0.0, 2.25 * 0.3, 2.25 * 0.5]) {
            assert!((got - want).abs() < 1e-15, "{out:?}");
        }
        distance_allocation(&[None, Some(7000.0), None, None], 2.25, &mut out);
        assert_eq!(out, [0.0, 2.25, 0.0, 0.0]);
        distance_allocation(&[None; 4], 2.25, &mut out);
        assert_eq!(out, [0.0; 4]);
    }

    #[test]
    fn bad_track_fraction_is_an_error() {
        assert!(check_track_fraction(1.1).is_err());
        assert!(check_track_fraction(f64::NAN).is_err());
        assert!(check_track_fraction(0.0).is_ok());
    }
}
