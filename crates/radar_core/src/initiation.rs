//! M-of-N track initiation (paper, "M-of-N Track Initiation Model"; docs/model.md §5).
//!
//! A tentative buffer holds a symbol string that starts with V (a detection) and gains V or X
//! (no associated detection) each scan. It is confirmed when its last `N` symbols hold at
//! least `M` V's. When `M` can no longer be reached in the window of `N` scans that starts at
//! its first V, the symbols up to the next V are dropped, and the buffer is deleted if none is
//! left. With 3-of-4 this gives the paper's cases: VVV, VVXV and VXVV confirm; VXX and VVXX
//! are deleted; VXVX becomes VX.
//!
//! Confirmed buffers wait for a free track slot in first-come-first-served order; while they
//! wait they keep associating detections, and they lose their place if their last `N`
//! symbols no longer hold `M` V's.

use serde::{Deserialize, Serialize};

use crate::association::Gnn;
use crate::config::InitiationConfig;
use crate::types::{Detection, Position};

/// A symbol string, oldest symbol first, of at most 64 symbols.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct History {
    /// Symbol `i` (0 = oldest) is bit `len − 1 − i`; 1 = V.
    bits: u64,
    len: u32,
}

impl History {
    /// The string "V".
    pub fn start() -> Self {
        Self { bits: 1, len: 1 }
    }

    /// Parses a string of V and X (for tests and docs).
    pub fn parse(s: &str) -> Self {
        s.chars().fold(Self::default(), |h, c| h.pushed(c == 'V'))
    }

    fn pushed(mut self, hit: bool) -> Self {
        self.push(hit);
        self
    }

    /// Appends V (`hit`) or X.
    pub fn push(&mut self, hit: bool) {
        if self.len == 64 {
            self.keep_last(63);
        }
        self.bits = (self.bits << 1) | u64::from(hit);
        self.len += 1;
    }

    /// Symbols held.
    pub fn len(&self) -> u32 {
        self.len
    }

    /// Whether no symbol is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether this is a string the operations above can produce: 0 to 64 symbols and no
    /// bit set beyond them (a deserialised history need not be).
    pub fn is_well_formed(&self) -> bool {
        self.len <= 64 && self.bits & !mask(self.len) == 0
    }

    /// V's among the last `n` symbols.
    fn count_last(&self, n: u32) -> u32 {
        let k = n.min(self.len);
        (self.bits & mask(k)).count_ones()
    }

    /// V's among the first `n` symbols.
    fn count_first(&self, n: u32) -> u32 {
        let k = n.min(self.len);
        (self.bits >> (self.len - k)).count_ones()
    }

    fn keep_last(&mut self, n: u32) {
        let k = n.min(self.len);
        self.bits &= mask(k);
        self.len = k;
    }

    /// Drops leading X's.
    fn trim_leading_misses(&mut self) {
        while self.len > 0 && (self.bits >> (self.len - 1)) & 1 == 0 {
            self.len -= 1;
            self.bits &= mask(self.len);
        }
    }

    /// Drops the first symbol and every X after it, up to the next V.
    fn drop_to_next_hit(&mut self) {
        self.len -= 1;
        self.bits &= mask(self.len);
        self.trim_leading_misses();
    }
}

impl std::fmt::Display for History {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for i in (0..self.len).rev() {
            f.write_str(if (self.bits >> i) & 1 == 1 { "V" } else { "X" })?;
        }
        Ok(())
    }
}

fn mask(k: u32) -> u64 {
    if k >= 64 { u64::MAX } else { (1u64 << k) - 1 }
}

/// What a scan did to a buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// Still tentative.
    Tentative,
    /// `M` of the last `N` scans detected it.
    Confirmed,
    /// `M` can no longer be reached: delete the buffer.
    Deleted,
}

/// The M-of-N rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MOfN {
    /// Detections needed.
    pub m: u32,
    /// Window length in scans.
    pub n: u32,
}

impl MOfN {
    /// Applies the rule to a history whose newest symbol was just appended (or just started),
    /// pruning it as described in the module docs.
    pub fn judge(&self, h: &mut History) -> Fate {
        if h.count_last(self.n) >= self.m {
            // Only the last N symbols can matter from now on.
            h.keep_last(self.n);
            h.trim_leading_misses();
            return Fate::Confirmed;
        }
        loop {
            if h.is_empty() {
                return Fate::Deleted;
            }
            let open = self.n.saturating_sub(h.len());
            if h.len() <= self.n && h.count_first(self.n) + open >= self.m {
                return Fate::Tentative;
            }
            h.drop_to_next_hit();
        }
    }
}

/// A tentative (or confirmed, waiting) initiation buffer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Buffer {
    /// Its symbol string.
    pub history: History,
    /// Position of its last detection (m); the association gate is centred here.
    pub last: Position,
    /// Slot of its last detection.
    pub last_slot: u32,
    /// Position and slot of the detection before the last, if any.
    pub previous: Option<(Position, u32)>,
    /// The target that caused its last detection (`None`: a false alarm).
    pub target_id: Option<u32>,
    /// Place in the confirmation queue while confirmed (smaller = earlier).
    pub queue_ticket: Option<u64>,
}

/// The pool of initiation buffers of one radar.
///
/// Serialised (for env snapshots) without its scratch space, which every scan rebuilds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Initiator {
    rule: MOfN,
    gate_m: f64,
    max_buffers: usize,
    buffers: Vec<Buffer>,
    next_ticket: u64,
    #[serde(skip)]
    gnn: Gnn,
    #[serde(skip)]
    distance: Vec<f64>,
    #[serde(skip)]
    assignment: Vec<Option<usize>>,
    #[serde(skip)]
    taken: Vec<bool>,
}

impl Initiator {
    /// The empty pool a scenario's `[initiation]` describes: its M-of-N rule, gate and buffer
    /// limit.
    pub fn from_config(cfg: &InitiationConfig) -> Self {
        Self::new(
            MOfN { m: cfg.m, n: cfg.n },
            cfg.gate_m,
            cfg.max_buffers as usize,
        )
    }

    /// An empty pool.
    pub fn new(rule: MOfN, gate_m: f64, max_buffers: usize) -> Self {
        Self {
            rule,
            gate_m,
            max_buffers,
            buffers: Vec::with_capacity(max_buffers),
            next_ticket: 0,
            gnn: Gnn::new(),
            distance: Vec::new(),
            assignment: Vec::new(),
            taken: Vec::new(),
        }
    }

    /// Whether this pool (e.g. a deserialised one) has `like`'s settings and buffers that a
    /// scan at `slot` can continue: at most `max_buffers`, non-empty well-formed histories,
    /// detections no later than `slot` and in order, queue tickets already handed out.
    pub fn check_like(&self, like: &Self, slot: u32) -> Result<(), String> {
        if self.rule != like.rule
            || self.gate_m != like.gate_m
            || self.max_buffers != like.max_buffers
        {
            return Err("the initiation settings differ from the scenario's".into());
        }
        if self.buffers.len() > self.max_buffers {
            return Err(format!(
                "{} initiation buffers, the scenario allows {}",
                self.buffers.len(),
                self.max_buffers
            ));
        }
        let fits = |b: &Buffer| {
            !b.history.is_empty()
                && b.history.is_well_formed()
                && b.last_slot <= slot
                && b.previous.is_none_or(|(_, s)| s <= b.last_slot)
                && b.queue_ticket.is_none_or(|t| t < self.next_ticket)
        };
        match self.buffers.iter().position(|b| !fits(b)) {
            Some(k) => Err(format!(
                "initiation buffer {k} is not one a scan can continue"
            )),
            None => Ok(()),
        }
    }

    /// Drops every buffer.
    pub fn clear(&mut self) {
        self.buffers.clear();
        self.next_ticket = 0;
    }

    /// The buffers, in creation order.
    pub fn buffers(&self) -> &[Buffer] {
        &self.buffers
    }

    /// Buffers still being confirmed: every buffer but the confirmed ones that wait for a
    /// free track slot (what more scan time can still help).
    pub fn tentative(&self) -> usize {
        self.buffers
            .iter()
            .filter(|b| b.queue_ticket.is_none())
            .count()
    }

    /// One scan: associate `detections` (already without tracked targets) to the buffers by
    /// GNN, append V or X, judge every buffer, then open buffers for unassigned detections
    /// while fewer than `max_buffers` exist.
    pub fn scan(&mut self, detections: &[Detection], slot: u32) {
        let (rows, cols) = (self.buffers.len(), detections.len());
        self.distance.clear();
        for b in &self.buffers {
            self.distance
                .extend(detections.iter().map(|d| (d.position - b.last).norm()));
        }
        self.gnn.assign(
            &self.distance,
            rows,
            cols,
            self.gate_m,
            &mut self.assignment,
        );
        self.taken.clear();
        self.taken.resize(cols, false);
        let rule = self.rule;
        for (buffer, assigned) in self.buffers.iter_mut().zip(&self.assignment) {
            if let Some(j) = *assigned {
                self.taken[j] = true;
                let d = &detections[j];
                buffer.previous = Some((buffer.last, buffer.last_slot));
                buffer.last = d.position;
                buffer.last_slot = slot;
                buffer.target_id = d.target_id;
            }
            buffer.history.push(assigned.is_some());
            let fate = rule.judge(&mut buffer.history);
            Self::settle(buffer, fate, &mut self.next_ticket);
        }
        self.buffers.retain(|b| !b.history.is_empty());
        for (d, taken) in detections.iter().zip(&self.taken) {
            if *taken || self.buffers.len() >= self.max_buffers {
                continue;
            }
            let mut buffer = Buffer {
                history: History::start(),
                last: d.position,
                last_slot: slot,
                previous: None,
                target_id: d.target_id,
                queue_ticket: None,
            };
            let fate = rule.judge(&mut buffer.history);
            Self::settle(&mut buffer, fate, &mut self.next_ticket);
            self.buffers.push(buffer);
        }
    }

    fn settle(buffer: &mut Buffer, fate: Fate, next_ticket: &mut u64) {
        match fate {
            Fate::Confirmed => {
                if buffer.queue_ticket.is_none() {
                    buffer.queue_ticket = Some(*next_ticket);
                    *next_ticket += 1;
                }
            }
            Fate::Tentative => buffer.queue_ticket = None,
            Fate::Deleted => {
                buffer.queue_ticket = None;
                buffer.history = History::default();
            }
        }
    }

    /// Whether a confirmed buffer waits for a slot.
    pub fn has_confirmed(&self) -> bool {
        self.buffers.iter().any(|b| b.queue_ticket.is_some())
    }

    /// Removes and returns the confirmed buffer that was confirmed first (FCFS).
    pub fn pop_confirmed(&mut self) -> Option<Buffer> {
        let (k, _) = self
            .buffers
            .iter()
            .enumerate()
            .filter_map(|(k, b)| b.queue_ticket.map(|t| (k, t)))
            .min_by_key(|&(_, t)| t)?;
        Some(self.buffers.remove(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Measurement;

    const RULE: MOfN = MOfN { m: 3, n: 4 };

    /// Feeds a V/X string symbol by symbol; returns the final fate and string.
    fn run(symbols: &str) -> (Fate, String) {
        let mut chars = symbols.chars();
        assert_eq!(chars.next(), Some('V'));
        let mut h = History::start();
        let mut fate = RULE.judge(&mut h);
        for c in chars {
            assert_eq!(fate, Fate::Tentative, "{symbols}: judged before its end");
            h.push(c == 'V');
            fate = RULE.judge(&mut h);
        }
        (fate, h.to_string())
    }

    #[test]
    fn the_papers_cases() {
        assert_eq!(run("VVV").0, Fate::Confirmed);
        assert_eq!(run("VVXV").0, Fate::Confirmed);
        assert_eq!(run("VXVV").0, Fate::Confirmed);
        assert_eq!(run("VXX").0, Fate::Deleted);
        assert_eq!(run("VVXX").0, Fate::Deleted);
        assert_eq!(run("VXVX"), (Fate::Tentative, "VX".to_owned()));
    }

    #[test]
    fn more_sequences() {
        assert_eq!(run("V"), (Fate::Tentative, "V".to_owned()));
        assert_eq!(run("VX"), (Fate::Tentative, "VX".to_owned()));
        assert_eq!(run("VV"), (Fate::Tentative, "VV".to_owned()));
        assert_eq!(run("VXV"), (Fate::Tentative, "VXV".to_owned()));
        assert_eq!(run("VVX"), (Fate::Tentative, "VVX".to_owned()));
        assert_eq!(run("VXVXV"), (Fate::Tentative, "VXV".to_owned()));
        assert_eq!(run("VXVXVV").0, Fate::Confirmed);
        assert_eq!(run("VXVXX").0, Fate::Deleted);
        // 2-of-3 and 1-of-1 follow the same rule.
        let two_of_three = MOfN { m: 2, n: 3 };
        let mut h = History::parse("VXX");
        assert_eq!(two_of_three.judge(&mut h), Fate::Deleted);
        let mut h = History::parse("VXV");
        assert_eq!(two_of_three.judge(&mut h), Fate::Confirmed);
        let mut h = History::start();
        assert_eq!(MOfN { m: 1, n: 1 }.judge(&mut h), Fate::Confirmed);
    }

    #[test]
    fn history_parses_and_prints() {
        for s in ["V", "VX", "VXXV", "VVXVXV"] {
            assert_eq!(History::parse(s).to_string(), s);
        }
        let mut h = History::start();
        for _ in 0..100 {
            h.push(true);
        }
        assert_eq!(h.len(), 64);
    }

    fn det(x: f64, y: f64, id: Option<u32>) -> Detection {
        let p = Position::new(x, y);
        Detection {
            z: Measurement::new(p.norm(), y.atan2(x)),
            position: p,
            target_id: id,
        }
    }

    #[test]
    fn pool_confirms_in_fcfs_order_and_gates() {
        let mut pool = Initiator::new(RULE, 100.0, 10);
        // Target 1 detected every scan from slot 0, target 2 from slot 1; a far detection
        // (outside the gate of both) opens its own buffer.
        pool.scan(&[det(5000.0, 0.0, Some(1))], 0);
        pool.scan(&[det(5001.0, 0.0, Some(1)), det(0.0, 8000.0, Some(2))], 1);
        pool.scan(
            &[
                det(0.0, 8001.0, Some(2)),
                det(5002.0, 1.0, Some(1)),
                det(-9000.0, 0.0, None),
            ],
            2,
        );
        assert_eq!(pool.buffers().len(), 3);
        assert!(pool.has_confirmed());
        // Target 1's VVV waits for a track slot; target 2's VV and the false alarm's V do not.
        assert_eq!(pool.tentative(), 2);
        pool.scan(&[det(0.0, 8002.0, Some(2))], 3);
        let first = pool.pop_confirmed().unwrap();
        assert_eq!(first.target_id, Some(1));
        assert_eq!(first.previous.unwrap().1, 1);
        let second = pool.pop_confirmed().unwrap();
        assert_eq!(second.target_id, Some(2));
        assert!(pool.pop_confirmed().is_none());
        // The false-alarm buffer VXX after slot 4 is deleted.
        pool.scan(&[], 4);
        assert!(pool.buffers().is_empty());
    }

    #[test]
    fn pool_is_bounded() {
        let mut pool = Initiator::new(RULE, 100.0, 2);
        pool.scan(
            &[
                det(1000.0, 0.0, None),
                det(3000.0, 0.0, None),
                det(6000.0, 0.0, None),
            ],
            0,
        );
        assert_eq!(pool.buffers().len(), 2);
        assert_eq!(pool.buffers()[1].last, Position::new(3000.0, 0.0));
    }

    #[test]
    fn waiting_confirmed_buffers_lose_their_place_when_detections_stop() {
        let mut pool = Initiator::new(RULE, 100.0, 10);
        for slot in 0..3 {
            pool.scan(&[det(5000.0, 0.0, Some(1))], slot);
        }
        assert!(pool.has_confirmed());
        pool.scan(&[], 3);
        assert!(pool.has_confirmed(), "VVVX still holds 3 of the last 4");
        pool.scan(&[], 4);
        assert!(!pool.has_confirmed(), "VVXX does not");
    }
}
