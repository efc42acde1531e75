//! Optimization-based allocation (Schöpe, Driessen and Yarovoy, 2019, as the paper describes
//! it; docs/model.md §8).
//!
//! Per track, the cost of dwell `τ` is the steady-state posterior position variance of the
//! constant-velocity Kalman filter at the track's predicted range `r̂`. The polar noise
//! decouples at the estimated position into an along-range term (`ρ = σ²_r(τ)`) and a
//! cross-range term (`ρ = r̂² σ²_θ(τ)`), each with Kalata's closed form:
//! `Λ = σ_w T0² / √ρ`, `r = 4 / (4 + Λ + √(Λ² + 8Λ))`, `α = 1 − r²`, `P11 = α ρ`, so
//! `c(τ) = P11(σ²_r(τ)) + P11(r̂² σ²_θ(τ))`, with `σ²_•(τ) = σ²_•0 f / SNR(τ, r̂)`.
//!
//! OA minimises `Σ w_n c_n(τ_n)` subject to `Σ τ_n ≤ B` by Lagrangian relaxation. For a
//! multiplier `μ` each track solves the convex 1-D problem `min w c(τ) + μ τ` on `[0, B]` by
//! golden-section search; `μ` follows a projected subgradient step on the dual,
//! `μ ← max(0, μ + s (Σ τ_n(μ) − B))` with the scale-free step `s = κ μ / B`, and falls back to
//! bisection on the bracket the subgradient steps found when they stall. The dwells are
//! finally scaled to meet the budget exactly. OA knows the weights and the interference
//! factors, not the beam misalignment.

use crate::config::{MeasurementConfig, Scenario};
use crate::measurement::tracking_snr;

/// Kalata's steady-state posterior position variance of a CV filter with position-noise
/// variance `rho` (m²), process noise `σ_w` (m/s², the standard deviation) and period `t0`.
#[inline]
pub fn steady_state_variance(rho: f64, sigma_w: f64, t0: f64) -> f64 {
    if rho.is_infinite() {
        return f64::INFINITY;
    }
    let tracking_index = sigma_w * t0 * t0 / rho.sqrt();
    let r = 4.0
        / (4.0 + tracking_index + (tracking_index * tracking_index + 8.0 * tracking_index).sqrt());
    (1.0 - r * r) * rho
}

/// What OA knows of one track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OaTrack {
    /// Predicted range (m).
    pub range_m: f64,
    /// Weight `w_n`.
    pub weight: f64,
    /// Interference factor on the noise variances.
    pub noise_factor: f64,
}

/// The constants of OA's cost model, from a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OaModel {
    /// `T0` (s).
    pub t0: f64,
    /// `σ_w` (m/s²).
    pub sigma_w: f64,
    /// The measurement model: `SNR0`, `r0`, `τ0`, `σ²_r0`, `σ²_θ0`, the same the sensor
    /// measures with, so that OA's SNR is [`tracking_snr`]'s.
    pub measurement: MeasurementConfig,
}

/// How the multiplier was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OaSolution {
    /// The multiplier `μ` (cost per second of dwell).
    pub multiplier: f64,
    /// Dual iterations (subgradient plus bisection).
    pub iterations: u32,
    /// Whether the bisection fallback was needed.
    pub bisection: bool,
}

const GOLDEN: f64 = 0.618_033_988_749_894_8;
/// 2.25 s × 0.618³² ≈ 4e-7 s: far below the budget tolerance.
const GOLDEN_ITERATIONS: u32 = 32;
const BUDGET_TOLERANCE: f64 = 1e-4;
const SUBGRADIENT_ITERATIONS: u32 = 25;
const STEP_GAIN: f64 = 1.75;
const BISECTION_ITERATIONS: u32 = 100;

impl OaModel {
    /// OA's constants for `scenario`.
    pub fn from_scenario(s: &Scenario) -> Self {
        Self {
            t0: s.time.revisit_interval_s,
            sigma_w: s.motion.filter_process_noise.sqrt(),
            measurement: s.measurement,
        }
    }

    /// Steady-state position cost `c(τ)` (m²) of `track` for dwell `tau` (s); infinite at 0.
    #[inline]
    pub fn cost(&self, track: &OaTrack, tau: f64) -> f64 {
        if tau <= 0.0 {
            return f64::INFINITY;
        }
        // OA steers the beam onto the track: no misalignment loss in its cost model.
        let snr = tracking_snr(&self.measurement, tau, track.range_m, 1.0);
        let scale = track.noise_factor / snr;
        let m = &self.measurement;
        steady_state_variance(m.range_noise_var_m2 * scale, self.sigma_w, self.t0)
            + steady_state_variance(
                track.range_m * track.range_m * m.azimuth_noise_var_rad2 * scale,
                self.sigma_w,
                self.t0,
            )
    }

    /// `argmin_τ w c(τ) + μ τ` on `[0, budget]` by golden-section search.
    fn best_dwell(&self, track: &OaTrack, mu: f64, budget: f64) -> f64 {
        let f = |tau: f64| track.weight * self.cost(track, tau) + mu * tau;
        let (mut a, mut b) = (0.0, budget);
        let mut x1 = b - GOLDEN * (b - a);
        let mut x2 = a + GOLDEN * (b - a);
        let (mut f1, mut f2) = (f(x1), f(x2));
        for _ in 0..GOLDEN_ITERATIONS {
            if f1 < f2 {
                b = x2;
                (x2, f2) = (x1, f1);
                x1 = b - GOLDEN * (b - a);
                f1 = f(x1);
            } else {
                a = x1;
                (x1, f1) = (x2, f2);
                x2 = a + GOLDEN * (b - a);
                f2 = f(x2);
            }
        }
        0.5 * (a + b)
    }

    /// Fills `out` with each track's best dwell for `mu`; returns their sum.
    fn dwells(&self, tracks: &[OaTrack], mu: f64, budget: f64, out: &mut [f64]) -> f64 {
        let mut sum = 0.0;
        for (o, t) in out.iter_mut().zip(tracks) {
            *o = self.best_dwell(t, mu, budget);
            sum += *o;
        }
        sum
    }

    /// [`allocate`](Self::allocate) with a floor under the multiplier: where every track's
    /// `argmin_τ w c(τ) + price τ` fits in `budget` together, those dwells (the slot then
    /// spends less than its budget, because no second of it is worth `price` m² of weighted
    /// cost); otherwise `allocate(budget)`, whose multiplier is then at least `price`. So the
    /// multiplier is `max(price, μ(budget))`, and `price = 0` is [`allocate`](Self::allocate).
    ///
    /// # Panics
    /// If `out` and `tracks` differ in length.
    pub fn allocate_priced(
        &self,
        tracks: &[OaTrack],
        budget: f64,
        price: f64,
        out: &mut [f64],
    ) -> OaSolution {
        assert_eq!(tracks.len(), out.len(), "one dwell per track");
        if price > 0.0 && budget > 0.0 && self.dwells(tracks, price, budget, out) <= budget {
            return OaSolution {
                multiplier: price,
                iterations: 1,
                bisection: false,
            };
        }
        self.allocate(tracks, budget, out)
    }

    /// Allocates `budget` seconds among `tracks` into `out` (same length).
    ///
    /// # Panics
    /// If `out` and `tracks` differ in length.
    pub fn allocate(&self, tracks: &[OaTrack], budget: f64, out: &mut [f64]) -> OaSolution {
        assert_eq!(tracks.len(), out.len(), "one dwell per track");
        let none = OaSolution {
            multiplier: 0.0,
            iterations: 0,
            bisection: false,
        };
        match tracks.len() {
            0 => return none,
            1 => {
                out[0] = budget;
                return none;
            }
            _ if budget <= 0.0 => {
                out.fill(0.0);
                return none;
            }
            _ => {}
        }
        // Start from the mean marginal cost at the equal split.
        let share = budget / tracks.len() as f64;
        let h = 1e-4 * share;
        let slope: f64 = tracks
            .iter()
            .map(|t| t.weight * (self.cost(t, share - h) - self.cost(t, share + h)) / (2.0 * h))
            .sum::<f64>()
            / tracks.len() as f64;
        let mut mu = slope.max(f64::MIN_POSITIVE);
        let (mut lo, mut hi) = (0.0_f64, f64::INFINITY);
        let tolerance = BUDGET_TOLERANCE * budget;
        let mut iterations = 0;
        let mut bisection = false;
        loop {
            iterations += 1;
            let g = self.dwells(tracks, mu, budget, out) - budget;
            if g.abs() <= tolerance {
                break;
            }
            if g > 0.0 {
                lo = lo.max(mu);
            } else {
                hi = hi.min(mu);
            }
            let stalled = iterations >= SUBGRADIENT_ITERATIONS;
            if stalled || bisection {
                bisection = true;
                if iterations >= SUBGRADIENT_ITERATIONS + BISECTION_ITERATIONS {
                    break;
                }
                mu = if hi.is_finite() {
                    if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi }
                } else {
                    2.0 * mu.max(lo)
                };
            } else {
                // Projected subgradient step on the dual with step κ μ / B. With c(τ) ∝ τ^(-3/4)
                // at low SNR the optimal dwell falls as μ^(-4/7), so κ = 7/4 is the step that
                // a locally exact linearisation would take.
                mu = (mu + STEP_GAIN * mu / budget * g).max(0.0);
                if mu <= lo || mu >= hi {
                    mu = if hi.is_finite() && lo > 0.0 {
                        (lo * hi).sqrt()
                    } else if hi.is_finite() {
                        0.5 * hi
                    } else {
                        2.0 * lo
                    };
                }
            }
        }
        let sum: f64 = out.iter().sum();
        if sum > 0.0 {
            for t in out.iter_mut() {
                *t *= budget / sum;
            }
        }
        OaSolution {
            multiplier: mu,
            iterations,
            bisection,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// OA at SNR0 = 1 (0 dB), the value the check allocation below was computed for.
    fn model() -> OaModel {
        let mut s = Scenario::default();
        s.measurement.snr0 = 1.0;
        OaModel::from_scenario(&s)
    }

    fn track(range_m: f64) -> OaTrack {
        OaTrack {
            range_m,
            weight: 1.0,
            noise_factor: 1.0,
        }
    }

    #[test]
    fn kalata_check_values() {
        for (rho, expected) in [(1.0, 0.99520), (1e2, 88.1574), (1e4, 5051.37)] {
            let v = steady_state_variance(rho, 4.0, 2.5);
            assert!(
                (v - expected).abs() < 1e-4 * expected.max(1.0) + 5e-6,
                "{rho}: {v}"
            );
        }
    }

    /// Kalata's closed form against the Riccati recursion of the 1-D CV filter with a
    /// position measurement: iterate predict + update to the fixed point.
    #[test]
    fn kalata_matches_the_riccati_fixed_point() {
        for rho in [1e-2, 1.0, 16.0, 1e3, 1e5, 1e7] {
            let (t, q) = (2.5_f64, 16.0);
            let (mut p11, mut p12, mut p22) = (1e8, 0.0, 1e4);
            for _ in 0..20_000 {
                // Predict with F = [[1, T], [0, 1]] and Q = q [[T⁴/4, T³/2], [T³/2, T²]].
                let a11 = p11 + 2.0 * t * p12 + t * t * p22 + q * t.powi(4) / 4.0;
                let a12 = p12 + t * p22 + q * t.powi(3) / 2.0;
                let a22 = p22 + q * t * t;
                // Update with H = [1, 0], R = rho.
                let s = a11 + rho;
                (p11, p12, p22) = (
                    a11 - a11 * a11 / s,
                    a12 - a11 * a12 / s,
                    a22 - a12 * a12 / s,
                );
            }
            let closed = steady_state_variance(rho, 4.0, 2.5);
            assert!(
                (closed - p11).abs() < 1e-9 * p11.max(1e-9),
                "rho {rho}: {closed} vs {p11}"
            );
        }
    }

    #[test]
    fn model_md_check_allocation() {
        let tracks = [track(6000.0), track(9000.0), track(13_000.0)];
        let mut out = [0.0; 3];
        model().allocate(&tracks, 0.9 * 2.5, &mut out);
        for (got, want) in out.iter().zip([0.213, 0.578, 1.459]) {
            assert!((got - want).abs() < 1.5e-3, "{out:?}");
        }
    }

    /// KKT at an interior optimum: equal weighted marginal cost, budget met.
    #[test]
    fn kkt_conditions_hold() {
        let m = model();
        let tracks = [
            OaTrack {
                range_m: 5000.0,
                weight: 1.0,
                noise_factor: 1.0,
            },
            OaTrack {
                range_m: 11_000.0,
                weight: 6.0,
                noise_factor: 1.0,
            },
            OaTrack {
                range_m: 8000.0,
                weight: 1.0,
                noise_factor: 7.0,
            },
            OaTrack {
                range_m: 14_000.0,
                weight: 2.0,
                noise_factor: 1.0,
            },
            OaTrack {
                range_m: 17_000.0,
                weight: 1.0,
                noise_factor: 10.0,
            },
        ];
        let budget = 2.25;
        let mut out = [0.0; 5];
        let sol = m.allocate(&tracks, budget, &mut out);
        assert!((out.iter().sum::<f64>() - budget).abs() < 1e-3 * budget);
        let marginal: Vec<f64> = tracks
            .iter()
            .zip(&out)
            .map(|(t, &tau)| {
                let h = 1e-6;
                -t.weight * (m.cost(t, tau + h) - m.cost(t, tau - h)) / (2.0 * h)
            })
            .collect();
        let mean = marginal.iter().sum::<f64>() / 5.0;
        for v in &marginal {
            assert!((v / mean - 1.0).abs() < 2e-3, "{marginal:?}");
        }
        assert!((sol.multiplier / mean - 1.0).abs() < 5e-3);
    }

    /// At a price that the budget does not bind, each dwell is where the track's marginal
    /// weighted cost equals the price (a finite difference of `cost`, not the solver's search);
    /// where the budget binds, or at price 0, the priced allocation is OA's.
    #[test]
    fn priced_allocation_stops_where_a_second_is_worth_the_price() {
        let m = model();
        let tracks = [
            track(3000.0),
            OaTrack {
                range_m: 5000.0,
                weight: 2.0,
                noise_factor: 1.0,
            },
            track(6000.0),
        ];
        let budget = 2.25;
        let (mut priced, mut oa) = ([0.0; 3], [0.0; 3]);
        let price = 1500.0;
        let sol = m.allocate_priced(&tracks, budget, price, &mut priced);
        let spent: f64 = priced.iter().sum();
        assert!(spent < 0.9 * budget, "{priced:?}");
        assert_eq!(sol.multiplier, price);
        for (t, &tau) in tracks.iter().zip(&priced) {
            let h = 1e-6;
            let marginal = -t.weight * (m.cost(t, tau + h) - m.cost(t, tau - h)) / (2.0 * h);
            assert!(
                (marginal / price - 1.0).abs() < 1e-3,
                "{marginal} at {tau} s"
            );
        }
        // A lone track too stops there, short of the budget that `allocate` gives it whole.
        let mut one = [0.0];
        m.allocate_priced(&tracks[..1], budget, price, &mut one);
        assert!((one[0] - priced[0]).abs() < 1e-6, "{one:?} {priced:?}");
        for p in [0.0, 1.0] {
            m.allocate_priced(&tracks, budget, p, &mut priced);
            m.allocate(&tracks, budget, &mut oa);
            assert_eq!(priced, oa, "price {p}");
        }
    }

    #[test]
    fn zero_and_one_track() {
        let mut none: [f64; 0] = [];
        model().allocate(&[], 2.25, &mut none);
        let mut one = [0.0];
        model().allocate(&[track(9000.0)], 2.25, &mut one);
        assert_eq!(one, [2.25]);
        let mut two = [1.0, 1.0];
        model().allocate(&[track(9000.0), track(4000.0)], 0.0, &mut two);
        assert_eq!(two, [0.0, 0.0]);
    }

    /// Brute force over a dwell grid for two and three tracks: OA's cost is within 1 %.
    #[test]
    fn matches_a_grid_search() {
        let m = model();
        let budget = 2.25;
        let sets: [&[OaTrack]; 3] = [
            &[track(6000.0), track(15_000.0)],
            &[
                OaTrack {
                    range_m: 7000.0,
                    weight: 8.0,
                    noise_factor: 1.0,
                },
                track(12_000.0),
            ],
            &[
                track(6000.0),
                track(9000.0),
                OaTrack {
                    range_m: 13_000.0,
                    weight: 1.0,
                    noise_factor: 7.0,
                },
            ],
        ];
        for tracks in sets {
            let mut out = vec![0.0; tracks.len()];
            m.allocate(tracks, budget, &mut out);
            let total = |taus: &[f64]| {
                tracks
                    .iter()
                    .zip(taus)
                    .map(|(t, &tau)| t.weight * m.cost(t, tau))
                    .sum::<f64>()
            };
            let steps = 400;
            let mut best = f64::INFINITY;
            for i in 1..steps {
                let a = budget * f64::from(i) / f64::from(steps);
                if tracks.len() == 2 {
                    best = best.min(total(&[a, budget - a]));
                } else {
                    for j in 1..(steps - i) {
                        let b = budget * f64::from(j) / f64::from(steps);
                        best = best.min(total(&[a, b, budget - a - b]));
                    }
                }
            }
            let oa = total(&out);
            assert!(oa <= best * 1.01, "OA {oa} vs grid {best}");
            assert!(oa >= best * 0.99, "grid {best} should be near-optimal too");
        }
    }
}
