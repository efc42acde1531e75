//! Monte Carlo mean confirmation time of the M-of-N initiator at a constant Pd, against the
//! exact value of the Markov chain written independently from the paper's rule.

use std::collections::HashMap;

use radar_core::initiation::{Initiator, MOfN};
use radar_core::rng::{RandomSource, StreamRng};
use radar_core::scan::Detection;
use radar_core::types::{Measurement, Position};

/// The paper's rule on strings: confirm with ≥ 3 V in the last 4; otherwise drop up to the
/// next V while 3 cannot be reached in the window of 4 starting at the first V.
fn judge(mut h: String) -> Result<bool, String> {
    let tail: String = h.chars().rev().take(4).collect();
    if tail.matches('V').count() >= 3 {
        return Ok(true);
    }
    loop {
        if h.is_empty() {
            return Ok(false);
        }
        let first: String = h.chars().take(4).collect();
        if h.len() <= 4 && first.matches('V').count() + (4 - h.len()) >= 3 {
            return Err(h);
        }
        h.remove(0);
        let next_v = h.find('V').unwrap_or(h.len());
        h.drain(..next_v);
    }
}

/// Expected slots from a target's first slot to its confirmation, one scan per slot.
fn markov_mean(p: f64) -> f64 {
    // State: the buffer string, "" for no buffer. W(s) = Σ P(outcome) · (0 if confirmed, else
    // 1 + W(next)). Value iteration to the fixed point.
    let next = |s: &str, hit: bool| -> Option<String> {
        if s.is_empty() {
            if !hit {
                return Some(String::new());
            }
            return match judge("V".to_owned()) {
                Ok(true) => None,
                Ok(false) => Some(String::new()),
                Err(h) => Some(h),
            };
        }
        let h = format!("{s}{}", if hit { 'V' } else { 'X' });
        match judge(h) {
            Ok(true) => None,
            Ok(false) => Some(String::new()),
            Err(h) => Some(h),
        }
    };
    let mut w: HashMap<String, f64> = HashMap::new();
    w.insert(String::new(), 0.0);
    for _ in 0..5000 {
        let states: Vec<String> = w.keys().cloned().collect();
        for s in states {
            let mut value = 0.0;
            for (hit, prob) in [(true, p), (false, 1.0 - p)] {
                if let Some(n) = next(&s, hit) {
                    value += prob * (1.0 + *w.entry(n).or_insert(0.0));
                }
            }
            w.insert(s, value);
        }
    }
    w[""]
}

fn monte_carlo_mean(p: f64, runs: u32, seed: u64) -> f64 {
    let mut rng = StreamRng::new(seed, 0);
    let mut pool = Initiator::new(MOfN { m: 3, n: 4 }, 100.0, 10);
    let position = Position::new(8000.0, 0.0);
    let detection = Detection {
        z: Measurement::new(8000.0, 0.0),
        position,
        target_id: Some(1),
    };
    let mut total = 0u64;
    for _ in 0..runs {
        pool.clear();
        let mut slot = 0u32;
        loop {
            let hit = rng.uniform() < p;
            let dets: &[Detection] = if hit {
                std::slice::from_ref(&detection)
            } else {
                &[]
            };
            pool.scan(dets, slot);
            if pool.pop_confirmed().is_some() {
                break;
            }
            slot += 1;
        }
        total += u64::from(slot);
    }
    total as f64 / f64::from(runs)
}

#[test]
fn markov_chain_gives_the_issue_values() {
    assert!(
        (markov_mean(0.9) - 2.38).abs() < 0.005,
        "{}",
        markov_mean(0.9)
    );
    assert!(
        (markov_mean(0.5) - 7.77).abs() < 0.005,
        "{}",
        markov_mean(0.5)
    );
}

#[test]
fn monte_carlo_matches_the_markov_chain() {
    for (p, tol) in [(0.9, 0.012), (0.5, 0.06), (0.7, 0.03)] {
        let mc = monte_carlo_mean(p, 100_000, 12);
        let exact = markov_mean(p);
        assert!(
            (mc - exact).abs() < tol,
            "Pd {p}: MC {mc} vs Markov {exact}"
        );
    }
}
