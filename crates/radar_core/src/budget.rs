//! Utility, reward and the dual variable (paper, "Problem Formulation" and the dual update of
//! the DQL-based framework; docs/model.md §6).

use serde::{Deserialize, Serialize};

use crate::config::{DualConfig, DualUpdate};

/// The utility `U = −Σ w_n c_n − β N_miss`.
#[inline]
pub fn utility(weighted_cost: f64, n_miss: u32, miss_penalty: f64) -> f64 {
    -weighted_cost - miss_penalty * f64::from(n_miss)
}

/// The constraint violation `g = Σ τ_n / T0 − Θmax` of an executed budget fraction.
#[inline]
pub fn violation(budget_fraction: f64, budget_limit: f64) -> f64 {
    budget_fraction - budget_limit
}

/// The reward `r = U − λ (Σ τ_n / T0 − Θmax)` (paper, eq. `reward`).
#[inline]
pub fn reward(utility: f64, lambda: f64, budget_fraction: f64, budget_limit: f64) -> f64 {
    utility - lambda * violation(budget_fraction, budget_limit)
}

/// The dwell times a slot executes for `action` (s, by track slot) into `out`, and their sum
/// (s): entries of slots that are not `occupied` are 0; if the rest sum to more than `t0`
/// they are scaled to sum to `t0`.
pub fn execute(
    action: &[f64],
    occupied: impl Iterator<Item = bool>,
    t0: f64,
    out: &mut [f64],
) -> f64 {
    for ((d, a), held) in out.iter_mut().zip(action).zip(occupied) {
        *d = if held { *a } else { 0.0 };
    }
    let sum: f64 = out.iter().sum();
    if sum > t0 {
        if sum.is_finite() {
            let scale = t0 / sum;
            for d in out.iter_mut() {
                *d *= scale;
            }
        } else {
            // Finite entries whose sum overflows: divide by the largest first, so that the
            // shares (and hence the rule's result) survive; `t0 / inf` would zero them.
            let peak = out.iter().copied().fold(0.0, f64::max);
            let shares: f64 = out.iter().map(|d| d / peak).sum();
            for d in out.iter_mut() {
                *d = *d / peak * (t0 / shares);
            }
        }
        return out.iter().sum::<f64>().min(t0);
    }
    sum
}

/// The dual variable λ and its update rule.
///
/// * `gradient`: `λ ← max(0, λ + α g)`, the sign of the paper's derivation (its algorithm
///   boxes print the opposite sign).
/// * `pid`: the PID Lagrangian of Stooke, Achiam and Abbeel (2020):
///   `I ← max(0, I + α g)`, `λ = max(0, I + K_p g + K_d max(0, g − g_prev))`, with `I`
///   starting at `λ0`; with `K_p = K_d = 0` it is exactly the gradient rule.
/// * `fixed`: λ stays at `λ0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DualVariable {
    cfg: DualConfig,
    lambda: f64,
    integral: f64,
    previous_violation: Option<f64>,
}

impl DualVariable {
    /// λ at its initial value.
    pub fn new(cfg: &DualConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            lambda: cfg.initial,
            integral: cfg.initial,
            previous_violation: None,
        }
    }

    /// Back to λ0.
    pub fn reset(&mut self) {
        *self = Self::new(&self.cfg);
    }

    /// Its settings.
    pub fn settings(&self) -> &DualConfig {
        &self.cfg
    }

    /// The current λ.
    #[inline]
    pub fn value(&self) -> f64 {
        self.lambda
    }

    /// Sets λ (and the PID integral) directly, e.g. when resuming from a checkpoint.
    pub fn set_value(&mut self, lambda: f64) {
        self.lambda = lambda.max(0.0);
        self.integral = self.lambda;
    }

    /// One update with violation `g`; returns the new λ.
    #[inline]
    pub fn update(&mut self, g: f64) -> f64 {
        match self.cfg.update {
            DualUpdate::Fixed => {}
            DualUpdate::Gradient => {
                self.lambda = (self.lambda + self.cfg.learning_rate * g).max(0.0);
            }
            DualUpdate::Pid => {
                self.integral = (self.integral + self.cfg.learning_rate * g).max(0.0);
                let rise = self
                    .previous_violation
                    .map_or(0.0, |prev| (g - prev).max(0.0));
                self.lambda = (self.integral
                    + self.cfg.proportional_gain * g
                    + self.cfg.derivative_gain * rise)
                    .max(0.0);
            }
        }
        self.previous_violation = Some(g);
        self.lambda
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_rule_has_the_derivations_sign() {
        let mut d = DualVariable::new(&DualConfig::default());
        assert_eq!(d.value(), 5000.0);
        // Over budget (fraction 1.0 > 0.9): λ rises by α · 0.1.
        assert!((d.update(0.1) - 5500.0).abs() < 1e-9);
        // Under budget: it falls, and never below zero.
        assert!((d.update(-0.5) - 3000.0).abs() < 1e-9);
        assert_eq!(d.update(-0.9), 0.0);
        assert_eq!(d.update(-0.9), 0.0);
    }

    #[test]
    fn pid_without_p_and_d_is_the_gradient_rule() {
        let mut g = DualVariable::new(&DualConfig::default());
        let mut p = DualVariable::new(&DualConfig {
            update: DualUpdate::Pid,
            ..DualConfig::default()
        });
        for v in [0.1, 0.05, -0.3, -0.9, 0.2, 0.0, -0.05] {
            assert!((g.update(v) - p.update(v)).abs() < 1e-9);
        }
    }

    #[test]
    fn pid_terms_damp_and_react() {
        let cfg = DualConfig {
            update: DualUpdate::Pid,
            proportional_gain: 1000.0,
            derivative_gain: 2000.0,
            ..DualConfig::default()
        };
        let mut p = DualVariable::new(&cfg);
        // First step: integral 5000 + 500, proportional 100, no derivative yet.
        assert!((p.update(0.1) - 5600.0).abs() < 1e-9);
        // Rising violation adds the derivative term: I = 6500, P = 200, D = 2000 · 0.1.
        assert!((p.update(0.2) - 6900.0).abs() < 1e-9);
        let mut f = DualVariable::new(&DualConfig {
            update: DualUpdate::Fixed,
            ..DualConfig::default()
        });
        assert_eq!(f.update(0.5), 5000.0);
    }

    #[test]
    fn reward_is_utility_minus_penalty() {
        let u = utility(1234.0, 2, 3e4);
        assert_eq!(u, -1234.0 - 6e4);
        assert!((reward(u, 5000.0, 1.0, 0.9) - (u - 500.0)).abs() < 1e-9);
        assert!((reward(u, 5000.0, 0.5, 0.9) - (u + 2000.0)).abs() < 1e-9);
    }
}
