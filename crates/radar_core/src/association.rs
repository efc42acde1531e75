//! Global nearest neighbour association: the optimal one-to-one assignment of rows to
//! columns on a cost, with a gate, in two forms.
//!
//! - [`Gnn::assign`] (paper, "M-of-N Track Initiation Model": detections to buffers): a pair
//!   farther apart than the gate is forbidden; the assignment first maximises the number of
//!   gated pairs and, among those, minimises the summed distance (forbidden pairs get a cost
//!   larger than any sum of allowed ones and are dropped afterwards). GOSPA's assignment
//!   ([`crate::gospa`]) is this form with every pair allowed.
//! - [`Gnn::assign_with_miss`] (a dwell's returns to the tracks it illuminates,
//!   docs/model.md §11): a row may also go unassigned at a stated cost, and the assignment
//!   minimises the summed cost, misses included; a pair costing the miss or more is never
//!   made. It is the rule of Stone Soup's `GNNWith2DAssignment` with a distance hypothesiser
//!   whose missed distance is the gate, which the tests check it against.
//!
//! Both are solved exactly by the Hungarian method (shortest augmenting paths with potentials,
//! `O(n² m)`), which for the ≤ 10 × ≤ 10 problems here costs well under a microsecond.

/// Reusable workspace of the assignment solver (no allocation after warm-up).
#[derive(Debug, Clone, Default)]
pub struct Gnn {
    u: Vec<f64>,
    v: Vec<f64>,
    p: Vec<usize>,
    way: Vec<usize>,
    minv: Vec<f64>,
    used: Vec<bool>,
    cost: Vec<f64>,
}

impl Gnn {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// Assigns rows to columns. `distance` is row-major `rows × cols`; `out[i]` becomes the
    /// column given to row `i`, or `None`. Pairs farther apart than `gate` are never assigned.
    ///
    /// # Panics
    /// If `distance` does not hold `rows × cols` entries.
    pub fn assign(
        &mut self,
        distance: &[f64],
        rows: usize,
        cols: usize,
        gate: f64,
        out: &mut Vec<Option<usize>>,
    ) {
        assert_eq!(
            distance.len(),
            rows * cols,
            "distance matrix must be rows × cols"
        );
        out.clear();
        out.resize(rows, None);
        if rows == 0 || cols == 0 {
            return;
        }
        let forbidden = 2.0 * (rows.min(cols) as f64 + 1.0) * (gate + 1.0);
        let allowed = |d: f64| d.is_finite() && d <= gate;
        // The solver needs rows ≤ cols; transpose otherwise.
        let transpose = rows > cols;
        let (n, m) = if transpose {
            (cols, rows)
        } else {
            (rows, cols)
        };
        self.cost.clear();
        for i in 0..n {
            for j in 0..m {
                let d = if transpose {
                    distance[j * cols + i]
                } else {
                    distance[i * cols + j]
                };
                self.cost.push(if allowed(d) { d } else { forbidden });
            }
        }
        self.solve(n, m);
        for j in 1..=m {
            let i = self.p[j];
            if i == 0 {
                continue;
            }
            let (row, col) = if transpose {
                (j - 1, i - 1)
            } else {
                (i - 1, j - 1)
            };
            if allowed(distance[row * cols + col]) {
                out[row] = Some(col);
            }
        }
    }

    /// Assigns each row at most one column, minimising the summed `cost` of the pairs made
    /// plus `miss_cost` per row left unassigned. `cost` is row-major `rows × cols`; a pair whose
    /// cost is not below `miss_cost` (or not finite) is never made. `out[i]` becomes row `i`'s
    /// column, or `None`.
    ///
    /// # Panics
    /// If `cost` does not hold `rows × cols` entries.
    pub fn assign_with_miss(
        &mut self,
        cost: &[f64],
        rows: usize,
        cols: usize,
        miss_cost: f64,
        out: &mut Vec<Option<usize>>,
    ) {
        assert_eq!(cost.len(), rows * cols, "cost matrix must be rows × cols");
        out.clear();
        out.resize(rows, None);
        if rows == 0 || cols == 0 {
            return;
        }
        let allowed = |c: f64| c.is_finite() && c < miss_cost;
        // Every row missed is a full assignment of cost rows · miss_cost, so a forbidden entry
        // above that is never part of the optimum.
        let forbidden = 2.0 * (rows as f64 + 1.0) * (miss_cost.abs() + 1.0);
        // Columns: the real ones, then one miss column per row (its own only).
        let m = cols + rows;
        self.cost.clear();
        for i in 0..rows {
            for j in 0..cols {
                let c = cost[i * cols + j];
                self.cost.push(if allowed(c) { c } else { forbidden });
            }
            for k in 0..rows {
                self.cost.push(if k == i { miss_cost } else { forbidden });
            }
        }
        self.solve(rows, m);
        for j in 1..=cols {
            let i = self.p[j];
            if i != 0 && allowed(cost[(i - 1) * cols + (j - 1)]) {
                out[i - 1] = Some(j - 1);
            }
        }
    }

    /// Hungarian method on `self.cost` (`n × m`, `n ≤ m`), 1-based potentials; leaves the
    /// row matched to column `j` in `self.p[j]` (0 = none).
    fn solve(&mut self, n: usize, m: usize) {
        for buf in [&mut self.u, &mut self.v] {
            buf.clear();
            buf.resize(n.max(m) + 1, 0.0);
        }
        self.p.clear();
        self.p.resize(m + 1, 0);
        self.way.clear();
        self.way.resize(m + 1, 0);
        for i in 1..=n {
            self.p[0] = i;
            let mut j0 = 0;
            self.minv.clear();
            self.minv.resize(m + 1, f64::INFINITY);
            self.used.clear();
            self.used.resize(m + 1, false);
            loop {
                self.used[j0] = true;
                let i0 = self.p[j0];
                let mut delta = f64::INFINITY;
                let mut j1 = 0;
                for j in 1..=m {
                    if !self.used[j] {
                        let cur = self.cost[(i0 - 1) * m + (j - 1)] - self.u[i0] - self.v[j];
                        if cur < self.minv[j] {
                            self.minv[j] = cur;
                            self.way[j] = j0;
                        }
                        if self.minv[j] < delta {
                            delta = self.minv[j];
                            j1 = j;
                        }
                    }
                }
                for j in 0..=m {
                    if self.used[j] {
                        self.u[self.p[j]] += delta;
                        self.v[j] -= delta;
                    } else {
                        self.minv[j] -= delta;
                    }
                }
                j0 = j1;
                if self.p[j0] == 0 {
                    break;
                }
            }
            loop {
                let j1 = self.way[j0];
                self.p[j0] = self.p[j1];
                j0 = j1;
                if j0 == 0 {
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{RandomSource, StreamRng};

    fn assign(d: &[f64], rows: usize, cols: usize, gate: f64) -> Vec<Option<usize>> {
        let mut out = vec![];
        Gnn::new().assign(d, rows, cols, gate, &mut out);
        out
    }

    /// Exhaustive search: most gated pairs, then least total distance.
    fn brute_force(d: &[f64], rows: usize, cols: usize, gate: f64) -> (usize, f64) {
        #[allow(clippy::too_many_arguments)] // a test-only recursion, clearer with plain arguments
        fn rec(
            i: usize,
            d: &[f64],
            rows: usize,
            cols: usize,
            gate: f64,
            used: &mut Vec<bool>,
            acc: (usize, f64),
            best: &mut (usize, f64),
        ) {
            if i == rows {
                if acc.0 > best.0 || (acc.0 == best.0 && acc.1 < best.1) {
                    *best = acc;
                }
                return;
            }
            rec(i + 1, d, rows, cols, gate, used, acc, best);
            for j in 0..cols {
                if !used[j] && d[i * cols + j] <= gate {
                    used[j] = true;
                    rec(
                        i + 1,
                        d,
                        rows,
                        cols,
                        gate,
                        used,
                        (acc.0 + 1, acc.1 + d[i * cols + j]),
                        best,
                    );
                    used[j] = false;
                }
            }
        }
        let mut best = (0, f64::INFINITY);
        rec(
            0,
            d,
            rows,
            cols,
            gate,
            &mut vec![false; cols],
            (0, 0.0),
            &mut best,
        );
        best
    }

    /// The least `Σ cost + miss · unassigned` over every assignment, by enumeration.
    fn brute_force_with_miss(c: &[f64], rows: usize, cols: usize, miss: f64) -> f64 {
        fn rec(c: &[f64], cols: usize, miss: f64, i: usize, rows: usize, used: &mut [bool]) -> f64 {
            if i == rows {
                return 0.0;
            }
            let mut best = miss + rec(c, cols, miss, i + 1, rows, used);
            for j in 0..cols {
                let v = c[i * cols + j];
                if !used[j] && v.is_finite() && v < miss {
                    used[j] = true;
                    best = best.min(v + rec(c, cols, miss, i + 1, rows, used));
                    used[j] = false;
                }
            }
            best
        }
        rec(c, cols, miss, 0, rows, &mut vec![false; cols])
    }

    #[test]
    fn with_a_miss_cost_a_row_may_stay_unassigned_when_that_is_cheaper() {
        // Row 0 is close to column 0; row 1 to column 0 too; column 1 is just inside row 0's
        // gate. Maximising pairs would give (0→1, 1→0) at 8.95 + 0.2; 0→0 and a miss cost 0.1 + 9.
        let c = [0.1, 8.95, 0.2, f64::INFINITY];
        let mut gnn = Gnn::new();
        let mut out = Vec::new();
        gnn.assign_with_miss(&c, 2, 2, 9.0, &mut out);
        assert_eq!(out, vec![Some(0), None]);
        // A pair at the miss cost or above is never made.
        gnn.assign_with_miss(&[9.0], 1, 1, 9.0, &mut out);
        assert_eq!(out, vec![None]);
    }

    #[test]
    fn with_a_miss_cost_agrees_with_brute_force_on_random_matrices() {
        let mut rng = StreamRng::new(11, 0);
        let mut gnn = Gnn::new();
        let mut out = Vec::new();
        for _ in 0..400 {
            let rows = 1 + (rng.uniform() * 5.0) as usize;
            let cols = 1 + (rng.uniform() * 5.0) as usize;
            let miss = 1.0 + 8.0 * rng.uniform();
            let c: Vec<f64> = (0..rows * cols).map(|_| 12.0 * rng.uniform()).collect();
            gnn.assign_with_miss(&c, rows, cols, miss, &mut out);
            let mut used = vec![false; cols];
            let mut total = 0.0;
            for (i, a) in out.iter().enumerate() {
                match a {
                    Some(j) => {
                        assert!(!used[*j] && c[i * cols + j] < miss);
                        used[*j] = true;
                        total += c[i * cols + j];
                    }
                    None => total += miss,
                }
            }
            let best = brute_force_with_miss(&c, rows, cols, miss);
            assert!((total - best).abs() < 1e-9, "{total} vs {best}");
        }
    }

    #[test]
    fn hand_built_matrix_prefers_the_global_optimum() {
        // Greedy would take (0,0) = 1 and leave row 1 with 9; optimal is (0,1) + (1,0) = 2 + 2.
        let d = [1.0, 2.0, 2.0, 9.0];
        assert_eq!(assign(&d, 2, 2, 100.0), vec![Some(1), Some(0)]);
    }

    #[test]
    fn gate_forbids_pairs() {
        let d = [50.0, 150.0, 120.0, 30.0];
        assert_eq!(assign(&d, 2, 2, 100.0), vec![Some(0), Some(1)]);
        let d = [150.0, 150.0, 120.0, 130.0];
        assert_eq!(assign(&d, 2, 2, 100.0), vec![None, None]);
    }

    #[test]
    fn more_buffers_than_detections_and_the_reverse() {
        // Three buffers (rows), one detection (column) nearest buffer 2.
        let d = [40.0, 70.0, 10.0];
        assert_eq!(assign(&d, 3, 1, 100.0), vec![None, None, Some(0)]);
        // One buffer, three detections.
        let d = [40.0, 70.0, 10.0];
        assert_eq!(assign(&d, 1, 3, 100.0), vec![Some(2)]);
        assert_eq!(assign(&[], 0, 3, 100.0), Vec::<Option<usize>>::new());
        assert_eq!(assign(&[], 2, 0, 100.0), vec![None, None]);
    }

    #[test]
    fn maximises_gated_pairs_before_distance() {
        // Taking (0,0) = 1 would leave row 1 without a gated partner; 2 pairs beat 1.
        let d = [1.0, 90.0, 80.0, 500.0];
        assert_eq!(assign(&d, 2, 2, 100.0), vec![Some(1), Some(0)]);
    }

    #[test]
    fn agrees_with_brute_force_on_random_matrices() {
        let mut rng = StreamRng::new(17, 0);
        let mut gnn = Gnn::new();
        let mut out = vec![];
        for _ in 0..2000 {
            let rows = rng.integer_in(0, 6) as usize;
            let cols = rng.integer_in(0, 6) as usize;
            let d: Vec<f64> = (0..rows * cols)
                .map(|_| rng.uniform_in(0.0, 200.0))
                .collect();
            gnn.assign(&d, rows, cols, 100.0, &mut out);
            let count = out.iter().flatten().count();
            let total: f64 = out
                .iter()
                .enumerate()
                .filter_map(|(i, c)| c.map(|j| d[i * cols + j]))
                .sum();
            let mut cols_used: Vec<usize> = out.iter().flatten().copied().collect();
            cols_used.sort_unstable();
            cols_used.dedup();
            assert_eq!(cols_used.len(), count, "a column was used twice");
            let (bc, bt) = brute_force(&d, rows, cols, 100.0);
            assert_eq!(count, bc);
            if bc > 0 {
                assert!((total - bt).abs() < 1e-9, "{total} vs {bt}");
            }
        }
    }
}
