//! The observations an env writes (docs/model.md §6): their layout, declared once
//! ([`Observation::segments`]), and the writer that follows it. After slot `t` the centralized
//! vector is `[w_n c_t^n]_n, [τ_t^n]_n, λ_{t+1}` (the paper's `s_{t+1}`), zeros for the track
//! slots empty at the start of slot `t + 1`; a per-target row puts its own slot's `w_n c_n`
//! before it.

use crate::config::Scenario;

/// Which observation an env writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Observation {
    /// The centralized `2N + 1` vector (one agent deciding every dwell; the paper's DDPG).
    Centralized,
    /// One `2N + 2` row per track slot, `N` rows.
    PerTarget,
}

impl std::str::FromStr for Observation {
    type Err = crate::Error;

    /// `"centralized"` (or its earlier name `"ddpg"`) or `"per_target"`.
    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "centralized" | "ddpg" => Ok(Self::Centralized),
            "per_target" => Ok(Self::PerTarget),
            other => Err(crate::Error::UnknownName {
                kind: "observation",
                name: other.to_owned(),
                expected: "\"centralized\" or \"per_target\"",
            }),
        }
    }
}

/// One named part of an observation row: entries `start..start + len`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// What the entries hold (`weighted_cost`, `dwell_s`, `multiplier`, `own_weighted_cost`).
    pub name: &'static str,
    /// The first entry.
    pub start: usize,
    /// How many entries.
    pub len: usize,
}

impl Segment {
    /// The entries `start..start + len`.
    pub const fn range(self) -> std::ops::Range<usize> {
        self.start..self.start + self.len
    }
}

impl Observation {
    /// The named segments of one observation row for `n` track slots, in order, with no gaps:
    /// the centralized vector is `weighted_cost` (`w_n c_n`, m², one per track slot), `dwell_s`
    /// (the executed `τ_n`, s) and `multiplier` (`λ_{t+1}`); a per-target row is its track
    /// slot's `own_weighted_cost` followed by the centralized vector. The one declaration of
    /// the layout: [`Self::shape`], the writer and the Python side's slices follow from it.
    pub fn segments(self, n: usize) -> Vec<Segment> {
        let central = Self::centralized_at(n, self.centralized_start());
        match self {
            Self::Centralized => central.to_vec(),
            Self::PerTarget => [&[Self::OWN_WEIGHTED_COST][..], &central].concat(),
        }
    }

    /// A per-target row's first segment: its own track slot's `w_n c_n`.
    const OWN_WEIGHTED_COST: Segment = Segment {
        name: "own_weighted_cost",
        start: 0,
        len: 1,
    };

    /// Where the centralized vector starts in a row.
    const fn centralized_start(self) -> usize {
        match self {
            Self::Centralized => 0,
            Self::PerTarget => Self::OWN_WEIGHTED_COST.len,
        }
    }

    /// The centralized vector's three segments for `n` track slots, from entry `at` on (no
    /// allocation: the writer calls this for every env and step).
    const fn centralized_at(n: usize, at: usize) -> [Segment; 3] {
        [
            Segment {
                name: "weighted_cost",
                start: at,
                len: n,
            },
            Segment {
                name: "dwell_s",
                start: at + n,
                len: n,
            },
            Segment {
                name: "multiplier",
                start: at + 2 * n,
                len: 1,
            },
        ]
    }

    /// Entries in one row: where its last segment ends (the centralized vector's multiplier;
    /// no allocation, the writer asks for every env and step).
    pub const fn row_len(self, n: usize) -> usize {
        let [_, _, multiplier] = Self::centralized_at(n, self.centralized_start());
        multiplier.start + multiplier.len
    }

    /// The shape of one env's observation for `n` track slots: `(2N + 1,)` for the
    /// centralized vector; `(N, 2N + 2)` per target, one row per track slot
    /// ([`Self::segments`] gives each row's layout).
    pub fn shape(self, n: usize) -> Vec<usize> {
        match self {
            Self::Centralized => vec![self.row_len(n)],
            Self::PerTarget => vec![n, self.row_len(n)],
        }
    }

    /// Entries written per env.
    pub fn len(self, scenario: &Scenario) -> usize {
        self.shape(scenario.max_tracks()).iter().product()
    }

    /// Writes an observation of this kind for the slot values `cost` (`w_n c_n`, m², one per
    /// track slot), `dwell` (the executed `τ_n`, s) and `multiplier` (`λ_{t+1}`) into `out`,
    /// which holds [`Self::shape`]'s entries, segment by segment ([`Self::segments`]).
    pub(crate) fn write(self, cost: &[f64], dwell: &[f64], multiplier: f64, out: &mut [f64]) {
        let n = cost.len();
        match self {
            Self::Centralized => write_centralized(cost, dwell, multiplier, out),
            Self::PerTarget => {
                // The row's own cost, then the centralized vector.
                let row = self.row_len(n);
                for (k, chunk) in out.chunks_exact_mut(row).enumerate().take(n) {
                    chunk[Self::OWN_WEIGHTED_COST.start] = cost[k];
                    write_centralized(
                        cost,
                        dwell,
                        multiplier,
                        &mut chunk[Self::OWN_WEIGHTED_COST.len..],
                    );
                }
            }
        }
    }
}

/// The centralized vector, segment by segment.
fn write_centralized(cost: &[f64], dwell: &[f64], multiplier: f64, out: &mut [f64]) {
    let [c, d, m] = Observation::centralized_at(cost.len(), 0);
    out[c.range()].copy_from_slice(cost);
    out[d.range()].copy_from_slice(dwell);
    out[m.start] = multiplier;
}
