//! Joint probabilistic data association (JPDA; Bar-Shalom, Willett & Tian, *Tracking and
//! Data Fusion*, §6): the probability that each return of a dwell belongs to each track it
//! illuminates, by exact enumeration of the cluster's joint events, and the combined update
//! that weights every gated return by it (docs/model.md §11).
//!
//! A joint event gives each track of the cluster either no return or one gated return, no
//! return to two tracks. With `P_D` the detection probability, `P_G` the gate probability,
//! `λ` the clutter density and `N(ν; 0, S)` a gated return's Gaussian likelihood, an event's
//! weight is the product over tracks of `1 − P_D P_G` (a track without a return) or
//! `P_D N(ν; 0, S) / λ` (a track with one); the marginal `β_ij` of track `i` and return `j` is
//! the normalised sum of the weights of the events that pair them, `β_i0` that of the events
//! that leave `i` without one. This is the event weight of Stone Soup's `JPDA` with a
//! `PDAHypothesiser` behind a distance gate, which the tests check these numbers against.
//!
//! Each track's rows are divided by its no-return weight before the enumeration (so that it
//! weighs 1), which changes no marginal and keeps products of many small or large
//! likelihoods in range.

use crate::ekf::Ekf;
use crate::types::{Covariance, State};

/// Reusable workspace of the enumeration (no allocation after warm-up).
#[derive(Debug, Clone, Default)]
pub struct Jpda {
    used: Vec<bool>,
    choice: Vec<usize>,
}

impl Jpda {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// The marginal association probabilities of `rows` tracks and `cols` returns.
    ///
    /// `ratio` is row-major `rows × cols`: track `i`'s weight of return `j` over its weight of
    /// no return (`P_D N / λ / (1 − P_D P_G)`), 0 for a return outside its gate. `beta`
    /// becomes row-major `rows × (cols + 1)`: column 0 the probability that the track took no
    /// return, column `j + 1` that it took return `j`; each row sums to 1.
    ///
    /// # Errors
    /// The number of joint events, when it exceeds `max_events` (then `beta` is unspecified).
    ///
    /// # Panics
    /// If `ratio` does not hold `rows × cols` entries.
    pub fn marginals(
        &mut self,
        ratio: &[f64],
        rows: usize,
        cols: usize,
        max_events: usize,
        beta: &mut Vec<f64>,
    ) -> Result<usize, usize> {
        assert_eq!(ratio.len(), rows * cols, "ratio matrix must be rows × cols");
        beta.clear();
        beta.resize(rows * (cols + 1), 0.0);
        self.used.clear();
        self.used.resize(cols, false);
        self.choice.clear();
        self.choice.resize(rows, 0);
        let mut walk = Walk {
            ratio,
            rows,
            cols,
            max_events,
            events: 0,
            total: 0.0,
            used: &mut self.used,
            choice: &mut self.choice,
            beta,
        };
        walk.visit(0, 1.0)?;
        let (events, total) = (walk.events, walk.total);
        // The all-miss event has weight 1, so the total is at least 1.
        for b in beta.iter_mut() {
            *b /= total;
        }
        Ok(events)
    }
}

/// One depth-first enumeration of the joint events.
struct Walk<'a> {
    ratio: &'a [f64],
    rows: usize,
    cols: usize,
    max_events: usize,
    events: usize,
    total: f64,
    used: &'a mut [bool],
    choice: &'a mut [usize],
    beta: &'a mut [f64],
}

impl Walk<'_> {
    /// Gives track `i` each of its choices in turn (no return first, then each free gated
    /// return in order), with `weight` the product of the choices so far.
    fn visit(&mut self, i: usize, weight: f64) -> Result<(), usize> {
        if i == self.rows {
            self.events += 1;
            if self.events > self.max_events {
                return Err(self.events);
            }
            self.total += weight;
            for (row, &c) in self.choice.iter().enumerate() {
                self.beta[row * (self.cols + 1) + c] += weight;
            }
            return Ok(());
        }
        self.choice[i] = 0;
        self.visit(i + 1, weight)?;
        for j in 0..self.cols {
            let r = self.ratio[i * self.cols + j];
            if r > 0.0 && !self.used[j] {
                self.used[j] = true;
                self.choice[i] = j + 1;
                let result = self.visit(i + 1, weight * r);
                self.used[j] = false;
                result?;
            }
        }
        Ok(())
    }
}

/// The single Gaussian with the mean and covariance of the mixture `Σ w_k N(x_k, P_k)`
/// (weights summing to 1): `x̄ = Σ w_k x_k`, `P̄ = Σ w_k (P_k + (x_k − x̄)(x_k − x̄)ᵀ)`. With
/// the prior as the no-return component and each gated return's update as the others, this
/// is JPDA's combined update, the spread-of-innovations term included.
pub fn reduce(components: impl Iterator<Item = (f64, Ekf)> + Clone) -> Ekf {
    let mean: State = components.clone().map(|(w, f)| f.x * w).sum();
    let mut p = Covariance::zeros();
    for (w, f) in components {
        let d = f.x - mean;
        p += (f.p + d * d.transpose()) * w;
    }
    Ekf::new(mean, 0.5 * (p + p.transpose()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{RandomSource, StreamRng};

    /// The marginals by listing every assignment of tracks to returns or none.
    fn brute_force(ratio: &[f64], rows: usize, cols: usize) -> Vec<f64> {
        let mut beta = vec![0.0; rows * (cols + 1)];
        let mut total = 0.0;
        let choices = (cols + 1).pow(rows as u32);
        for code in 0..choices {
            let picks: Vec<usize> = (0..rows)
                .map(|i| code / (cols + 1).pow(i as u32) % (cols + 1))
                .collect();
            let mut seen = vec![false; cols];
            let mut w = 1.0;
            for (i, &c) in picks.iter().enumerate() {
                if c > 0 {
                    if seen[c - 1] {
                        w = 0.0;
                    }
                    seen[c - 1] = true;
                    w *= ratio[i * cols + c - 1];
                }
            }
            total += w;
            for (i, &c) in picks.iter().enumerate() {
                beta[i * (cols + 1) + c] += w;
            }
        }
        beta.iter().map(|b| b / total).collect()
    }

    #[test]
    fn one_track_is_the_pdaf() {
        // One track: β_j = L_j / (1 + Σ L), β_0 = 1 / (1 + Σ L).
        let mut beta = Vec::new();
        let n = Jpda::new()
            .marginals(&[2.0, 0.0, 6.0], 1, 3, 100, &mut beta)
            .unwrap();
        assert_eq!(n, 3);
        let expected = [1.0 / 9.0, 2.0 / 9.0, 0.0, 6.0 / 9.0];
        for (b, e) in beta.iter().zip(expected) {
            assert!((b - e).abs() < 1e-15);
        }
    }

    #[test]
    fn agrees_with_brute_force_and_rows_sum_to_one() {
        let mut rng = StreamRng::new(5, 0);
        let mut jpda = Jpda::new();
        let mut beta = Vec::new();
        for _ in 0..300 {
            let rows = 1 + (rng.uniform() * 4.0) as usize;
            let cols = (rng.uniform() * 5.0) as usize;
            let ratio: Vec<f64> = (0..rows * cols)
                .map(|_| {
                    if rng.uniform() < 0.3 {
                        0.0
                    } else {
                        50.0 * rng.uniform()
                    }
                })
                .collect();
            jpda.marginals(&ratio, rows, cols, usize::MAX, &mut beta)
                .unwrap();
            let want = brute_force(&ratio, rows, cols);
            for (b, w) in beta.iter().zip(&want) {
                assert!((b - w).abs() < 1e-12, "{b} vs {w}");
            }
            for row in beta.chunks(cols + 1) {
                assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_event_limit_is_reported() {
        // Two tracks both gating two returns: 1 + 2 + 2 + 2 = 7 events.
        let mut beta = Vec::new();
        let mut jpda = Jpda::new();
        assert_eq!(jpda.marginals(&[1.0; 4], 2, 2, 7, &mut beta), Ok(7));
        assert_eq!(jpda.marginals(&[1.0; 4], 2, 2, 6, &mut beta), Err(7));
    }

    #[test]
    fn reduction_keeps_the_mean_and_adds_the_spread() {
        let p = Covariance::identity();
        let a = Ekf::new(State::new(0.0, 0.0, 0.0, 0.0), p);
        let b = Ekf::new(State::new(2.0, 0.0, 0.0, 0.0), p);
        let r = reduce([(0.5, a), (0.5, b)].into_iter());
        assert_eq!(r.x, State::new(1.0, 0.0, 0.0, 0.0));
        // Each component is 1 away from the mean along x: variance 1 + 1.
        assert_eq!(r.p[(0, 0)], 2.0);
        assert_eq!(r.p[(1, 1)], 1.0);
        // One component is itself.
        assert_eq!(reduce([(1.0, b)].into_iter()), b);
    }
}
