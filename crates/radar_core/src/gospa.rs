//! The generalised optimal sub-pattern assignment metric (GOSPA; Rahmathullah, García-Fernández
//! & Svensson, 2017) between the tracks' estimated positions and the targets' true ones, with
//! `p = 2` and `α = 2`, and the track swaps its assignment shows (docs/model.md §11).
//!
//! With cut-off `c`, GOSPA is `(min_γ Σ_{(i,j)∈γ} d(x_i, y_j)² + c²/2 (|X| + |Y| − 2|γ|))^{1/2}`
//! over assignments `γ` of pairs closer than `c`: the localisation error of the pairs, plus
//! `c²/2` per missed target and per false track. It is read here as Stone Soup's
//! `GOSPAMetric` reports it (which the tests check against): the three parts are the terms of
//! the sum, each in m², and the distance is the square root of their total.

use crate::association::Gnn;
use crate::types::Position;

/// GOSPA between a set of track positions and a set of true positions.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gospa {
    /// The metric (m).
    pub distance: f64,
    /// `Σ d²` over the assigned pairs (m²).
    pub localisation: f64,
    /// `c²/2` per target without a track within `c` (m²).
    pub missed: f64,
    /// `c²/2` per track without a target within `c` (m²).
    pub false_tracks: f64,
}

/// Reusable workspace: the assignment solver, its matrix and its answer.
#[derive(Debug, Clone, Default)]
pub struct GospaSolver {
    gnn: Gnn,
    cost: Vec<f64>,
    assignment: Vec<Option<usize>>,
}

impl GospaSolver {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// GOSPA between `tracks` and `truths` with cut-off `cutoff_m`; afterwards
    /// [`Self::assigned`] gives each track's target within the cut-off.
    pub fn compute(&mut self, tracks: &[Position], truths: &[Position], cutoff_m: f64) -> Gospa {
        let c2 = cutoff_m * cutoff_m;
        let (n, m) = (tracks.len(), truths.len());
        self.cost.clear();
        for t in tracks {
            for y in truths {
                self.cost.push((t - y).norm_squared().min(c2));
            }
        }
        // Every pair allowed: the optimum assigns min(n, m) pairs at `min(d², c²)`, and a pair
        // at the cut-off costs what leaving both unassigned does (c²/2 twice).
        self.gnn
            .assign(&self.cost, n, m, f64::INFINITY, &mut self.assignment);
        let mut localisation = 0.0;
        let mut pairs = 0;
        for (i, a) in self.assignment.iter_mut().enumerate() {
            if let Some(j) = *a {
                let d2 = self.cost[i * m + j];
                if d2 < c2 {
                    localisation += d2;
                    pairs += 1;
                } else {
                    *a = None;
                }
            }
        }
        let half = 0.5 * c2;
        let missed = half * (m - pairs) as f64;
        let false_tracks = half * (n - pairs) as f64;
        Gospa {
            distance: (localisation + missed + false_tracks).sqrt(),
            localisation,
            missed,
            false_tracks,
        }
    }

    /// The target (index into the last `truths`) assigned to track `i` within the cut-off.
    pub fn assigned(&self, i: usize) -> Option<usize> {
        self.assignment.get(i).copied().flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{RandomSource, StreamRng};

    /// GOSPA by enumerating every partial assignment of tracks to targets.
    fn brute_force(x: &[Position], y: &[Position], c: f64) -> f64 {
        fn rec(x: &[Position], y: &[Position], c: f64, i: usize, used: &mut [bool]) -> f64 {
            if i == x.len() {
                let unused = used.iter().filter(|u| !**u).count();
                return c * c / 2.0 * unused as f64;
            }
            let mut best = c * c / 2.0 + rec(x, y, c, i + 1, used);
            for j in 0..y.len() {
                let d2 = (x[i] - y[j]).norm_squared();
                if !used[j] && d2 < c * c {
                    used[j] = true;
                    best = best.min(d2 + rec(x, y, c, i + 1, used));
                    used[j] = false;
                }
            }
            best
        }
        rec(x, y, c, 0, &mut vec![false; y.len()]).sqrt()
    }

    #[test]
    fn closed_forms() {
        let mut g = GospaSolver::new();
        let a = Position::new(0.0, 0.0);
        let b = Position::new(3.0, 4.0);
        // One pair 5 m apart.
        let r = g.compute(&[a], &[b], 100.0);
        assert_eq!((r.localisation, r.missed, r.false_tracks), (25.0, 0.0, 0.0));
        assert_eq!(r.distance, 5.0);
        assert_eq!(g.assigned(0), Some(0));
        // Beyond the cut-off: one miss and one false track, c²/2 each.
        let r = g.compute(&[a], &[b], 4.0);
        assert_eq!((r.localisation, r.missed, r.false_tracks), (0.0, 8.0, 8.0));
        assert_eq!(g.assigned(0), None);
        // Nothing against two targets.
        let r = g.compute(&[], &[a, b], 10.0);
        assert_eq!((r.missed, r.distance), (100.0, 10.0));
        assert_eq!(g.compute(&[], &[], 10.0).distance, 0.0);
    }

    #[test]
    fn agrees_with_brute_force() {
        let mut rng = StreamRng::new(3, 0);
        let mut g = GospaSolver::new();
        for _ in 0..300 {
            let n = (rng.uniform() * 5.0) as usize;
            let m = (rng.uniform() * 5.0) as usize;
            let mut pos = || Position::new(100.0 * rng.uniform(), 100.0 * rng.uniform());
            let x: Vec<Position> = (0..n).map(|_| pos()).collect();
            let y: Vec<Position> = (0..m).map(|_| pos()).collect();
            let c = 10.0 + 60.0 * rng.uniform();
            let r = g.compute(&x, &y, c);
            let want = brute_force(&x, &y, c);
            assert!((r.distance - want).abs() < 1e-9, "{} vs {want}", r.distance);
        }
    }
}
