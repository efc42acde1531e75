//! Target dynamics: the constant-velocity model, arc targets, spawning and exit rules
//! (paper, "Target Motion Model" and "Target Spawning Model"; docs/model.md §1–2).

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::config::{ArcTarget, ScriptedTarget, SpawnConfig};
use crate::rng::RandomSource;
use crate::types::{Covariance, Position, State};

/// Transition matrix `F(T)` of the constant-velocity model.
pub fn transition(dt: f64) -> Covariance {
    let mut f = Covariance::identity();
    f[(0, 2)] = dt;
    f[(1, 3)] = dt;
    f
}

/// White-acceleration process noise `Q(T) σ²_w` (paper, eq. for `Q_t`).
pub fn process_noise(dt: f64, variance: f64) -> Covariance {
    let (q11, q12, q22) = (
        dt.powi(4) / 4.0 * variance,
        dt.powi(3) / 2.0 * variance,
        dt * dt * variance,
    );
    let mut q = Covariance::zeros();
    q[(0, 0)] = q11;
    q[(1, 1)] = q11;
    q[(0, 2)] = q12;
    q[(2, 0)] = q12;
    q[(1, 3)] = q12;
    q[(3, 1)] = q12;
    q[(2, 2)] = q22;
    q[(3, 3)] = q22;
    q
}

/// How a truth target moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// Constant velocity, optionally with white-acceleration noise.
    ConstantVelocity,
    /// A circle of radius `radius_m` around the radar, reversing at two azimuth limits.
    Arc {
        /// Radius (m).
        radius_m: f64,
        /// Azimuth at age 0 (rad).
        azimuth0_rad: f64,
        /// Signed angular rate (rad/s).
        rate_radps: f64,
        /// Lower limit (rad).
        azimuth_min_rad: f64,
        /// Upper limit (rad).
        azimuth_max_rad: f64,
    },
}

/// A truth target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Identity, unique within an episode.
    pub id: u32,
    /// State `[x, y, ẋ, ẏ]` (m, m/s) at the current slot.
    pub state: State,
    /// Slots since the target appeared (0 in its first slot).
    pub age: u32,
    /// The slot in which it appeared.
    pub first_slot: u32,
    /// It is removed once `age` exceeds this.
    pub max_age: u32,
    /// Its motion model.
    pub motion: Motion,
}

impl Target {
    /// A constant-velocity target.
    pub fn constant_velocity(
        id: u32,
        slot: u32,
        position: Position,
        velocity: Position,
        max_age: u32,
    ) -> Self {
        Self {
            id,
            state: State::new(position.x, position.y, velocity.x, velocity.y),
            age: 0,
            first_slot: slot,
            max_age,
            motion: Motion::ConstantVelocity,
        }
    }

    /// A scripted constant-velocity target from the scenario.
    pub fn from_scripted(id: u32, spec: &ScriptedTarget, default_max_age: u32) -> Self {
        let p = Position::new(spec.position_m[0], spec.position_m[1]);
        let v = Position::new(spec.velocity_mps[0], spec.velocity_mps[1]);
        Self::constant_velocity(
            id,
            spec.appear_slot,
            p,
            v,
            spec.max_age_slots.unwrap_or(default_max_age),
        )
    }

    /// An arc target from the scenario, placed at its initial azimuth.
    pub fn from_arc(id: u32, spec: &ArcTarget, default_max_age: u32) -> Self {
        let motion = Motion::Arc {
            radius_m: spec.radius_m,
            azimuth0_rad: spec.azimuth_rad,
            rate_radps: spec.angular_rate_radps,
            azimuth_min_rad: spec.azimuth_min_rad,
            azimuth_max_rad: spec.azimuth_max_rad,
        };
        Self {
            id,
            state: arc_state(&motion, 0.0),
            age: 0,
            first_slot: spec.appear_slot,
            max_age: spec.max_age_slots.unwrap_or(default_max_age),
            motion,
        }
    }

    /// A target drawn from the spawn model: range, azimuth, speed and heading uniform.
    pub fn spawn<R: RandomSource>(id: u32, slot: u32, cfg: &SpawnConfig, rng: &mut R) -> Self {
        let range = rng.uniform_in(cfg.range_min_m, cfg.range_max_m);
        let azimuth = rng.uniform_in(0.0, TAU);
        let speed = rng.uniform_in(cfg.speed_min_mps, cfg.speed_max_mps);
        let heading = rng.uniform_in(0.0, TAU);
        let p = Position::new(range * azimuth.cos(), range * azimuth.sin());
        let v = Position::new(speed * heading.cos(), speed * heading.sin());
        Self::constant_velocity(id, slot, p, v, cfg.max_age_slots)
    }

    /// A companion of `self` (id `id`) on a crossing path, with probability
    /// `cfg.pair_probability`: the same speed, a heading off by `δ ~ U[−δmax, δmax]`
    /// (`pair_heading_max_deg`), placed so that both reach the same point `m ~ U[0, mmax]` slots
    /// of `dt` seconds later (`pair_meet_slots_max`), if neither turns; it ages and exits as a
    /// spawned target does.
    ///
    /// Draw order: none when `pair_probability` is 0; else one uniform, and two more (the
    /// heading offset, then the meeting slot) when a companion comes.
    pub fn companion<R: RandomSource>(
        &self,
        id: u32,
        dt: f64,
        cfg: &SpawnConfig,
        rng: &mut R,
    ) -> Option<Self> {
        if cfg.pair_probability <= 0.0 || rng.uniform() >= cfg.pair_probability {
            return None;
        }
        let max = cfg.pair_heading_max_deg.to_radians();
        let offset = rng.uniform_in(-max, max);
        let meet_s = dt * rng.uniform_in(0.0, f64::from(cfg.pair_meet_slots_max));
        let v = Position::new(self.state[2], self.state[3]);
        let (s, c) = offset.sin_cos();
        let w = Position::new(c * v.x - s * v.y, s * v.x + c * v.y);
        let p = self.position() + (v - w) * meet_s;
        Some(Self::constant_velocity(
            id,
            self.first_slot,
            p,
            w,
            cfg.max_age_slots,
        ))
    }

    /// Moves the target one slot of `dt` seconds; `truth_noise` is `σ²_w` of the truth.
    pub fn advance<R: RandomSource>(&mut self, dt: f64, truth_noise: f64, rng: &mut R) {
        self.age += 1;
        match self.motion {
            Motion::ConstantVelocity => {
                self.state[0] += dt * self.state[2];
                self.state[1] += dt * self.state[3];
                if truth_noise > 0.0 {
                    // Q = σ²_w g gᵀ per axis with g = [T²/2, T]: one acceleration draw per axis.
                    let sigma = truth_noise.sqrt();
                    let (ax, ay) = (sigma * rng.normal(), sigma * rng.normal());
                    let half = dt * dt / 2.0;
                    self.state += State::new(half * ax, half * ay, dt * ax, dt * ay);
                }
            }
            Motion::Arc { .. } => self.state = arc_state(&self.motion, dt * f64::from(self.age)),
        }
    }

    /// Range to the radar (m).
    pub fn range(&self) -> f64 {
        (self.state[0] * self.state[0] + self.state[1] * self.state[1]).sqrt()
    }

    /// Position (m).
    pub fn position(&self) -> Position {
        Position::new(self.state[0], self.state[1])
    }

    /// Whether the exit rules remove the target: too old, or beyond the exit range.
    pub fn has_exited(&self, exit_range_m: f64) -> bool {
        self.age > self.max_age || self.range() > exit_range_m
    }
}

/// State of an arc target `elapsed` seconds after it appeared. The azimuth is a triangle
/// wave between the limits, so the target ping-pongs at constant |ω| with no drift.
pub fn arc_state(motion: &Motion, elapsed: f64) -> State {
    let Motion::Arc {
        radius_m,
        azimuth0_rad,
        rate_radps,
        azimuth_min_rad,
        azimuth_max_rad,
    } = *motion
    else {
        unreachable!("arc_state is only called for arc targets")
    };
    let width = azimuth_max_rad - azimuth_min_rad;
    let unfolded = (azimuth0_rad - azimuth_min_rad + rate_radps * elapsed).rem_euclid(2.0 * width);
    let (azimuth, azimuth_rate) = if unfolded <= width {
        (azimuth_min_rad + unfolded, rate_radps)
    } else {
        (azimuth_min_rad + 2.0 * width - unfolded, -rate_radps)
    };
    let (s, c) = azimuth.sin_cos();
    State::new(
        radius_m * c,
        radius_m * s,
        -radius_m * azimuth_rate * s,
        radius_m * azimuth_rate * c,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::StreamRng;

    #[test]
    fn q_is_sigma_g_g_transpose_per_axis() {
        let q = process_noise(2.5, 16.0);
        assert!((q[(0, 0)] - 2.5f64.powi(4) / 4.0 * 16.0).abs() < 1e-12);
        assert!((q[(0, 2)] - 2.5f64.powi(3) / 2.0 * 16.0).abs() < 1e-12);
        assert_eq!(q[(0, 1)], 0.0);
        assert_eq!(q, q.transpose());
        // Rank one per axis: det of the (x, ẋ) block is zero.
        assert!((q[(0, 0)] * q[(2, 2)] - q[(0, 2)] * q[(2, 0)]).abs() < 1e-9);
    }

    #[test]
    fn constant_velocity_is_deterministic_without_noise() {
        let mut rng = StreamRng::new(0, 0);
        let mut t = Target::constant_velocity(
            1,
            0,
            Position::new(1000.0, 0.0),
            Position::new(2.0, -1.0),
            3000,
        );
        for _ in 0..10 {
            t.advance(2.5, 0.0, &mut rng);
        }
        assert!((t.state[0] - 1050.0).abs() < 1e-9 && (t.state[1] + 25.0).abs() < 1e-9);
        assert_eq!(t.age, 10);
    }

    #[test]
    fn truth_noise_has_the_filter_covariance() {
        let mut rng = StreamRng::new(5, 0);
        let q = process_noise(2.5, 16.0);
        let n = 100_000;
        let mut acc = Covariance::zeros();
        for _ in 0..n {
            let mut t = Target::constant_velocity(1, 0, Position::zeros(), Position::zeros(), 10);
            t.advance(2.5, 16.0, &mut rng);
            acc += t.state * t.state.transpose();
        }
        acc /= f64::from(n);
        for (a, b) in acc.iter().zip(q.iter()) {
            assert!((a - b).abs() < 0.03 * q[(0, 0)].max(1.0), "{acc} vs {q}");
        }
    }

    #[test]
    fn arc_target_keeps_radius_and_reverses_at_limits() {
        let spec = ArcTarget {
            id: Some(4),
            appear_slot: 0,
            radius_m: 10_000.0,
            azimuth_rad: 0.5,
            angular_rate_radps: 0.005,
            azimuth_min_rad: 0.0,
            azimuth_max_rad: 1.0,
            max_age_slots: None,
        };
        let mut rng = StreamRng::new(0, 0);
        let mut t = Target::from_arc(4, &spec, 3000);
        let mut azimuths = vec![];
        for _ in 0..400 {
            t.advance(2.5, 0.0, &mut rng);
            assert!((t.range() - 10_000.0).abs() < 1e-6);
            let speed = t.state[2].hypot(t.state[3]);
            assert!((speed - 50.0).abs() < 1e-9);
            azimuths.push(t.state[1].atan2(t.state[0]));
        }
        assert!(azimuths.iter().all(|a| (-1e-12..=1.0 + 1e-12).contains(a)));
        // 0.0125 rad per slot: from 0.5 up to 1.0 takes 40 slots, then it comes back.
        assert!((azimuths[39] - 1.0).abs() < 1e-9);
        assert!(azimuths[50] < azimuths[45]);
    }

    #[test]
    fn spawn_draws_within_bounds() {
        let cfg = SpawnConfig::default();
        let mut rng = StreamRng::new(11, 0);
        for id in 0..1000 {
            let t = Target::spawn(id, 0, &cfg, &mut rng);
            let r = t.range();
            let v = t.state[2].hypot(t.state[3]);
            assert!((5000.0..=15000.0).contains(&r));
            assert!((0.5..=2.0).contains(&v));
        }
    }

    #[test]
    fn a_companion_meets_its_target_at_the_drawn_slot_with_the_same_speed() {
        let cfg = SpawnConfig {
            pair_probability: 1.0,
            ..SpawnConfig::default()
        };
        let mut rng = StreamRng::new(4, 0);
        for id in 0..200 {
            let t = Target::spawn(id, 7, &cfg, &mut rng);
            // Replay the companion's draws to know its meeting slot.
            let mut replay = rng.clone();
            let c = t.companion(1000 + id, 2.5, &cfg, &mut rng).unwrap();
            replay.uniform();
            let offset = replay.uniform_in(-60f64.to_radians(), 60f64.to_radians());
            let meet_s = 2.5 * replay.uniform_in(0.0, 1000.0);
            let (speed, cspeed) = (t.state[2].hypot(t.state[3]), c.state[2].hypot(c.state[3]));
            assert!((speed - cspeed).abs() < 1e-12 && c.first_slot == 7);
            let turn = (c.state[3].atan2(c.state[2]) - t.state[3].atan2(t.state[2])).sin();
            assert!((turn - offset.sin()).abs() < 1e-9);
            let at = |x: &Target| x.position() + Position::new(x.state[2], x.state[3]) * meet_s;
            assert!((at(&t) - at(&c)).norm() < 1e-6);
        }
        // Without pairs, no draw.
        let mut a = StreamRng::new(1, 0);
        let t = Target::spawn(1, 0, &SpawnConfig::default(), &mut a);
        let mut before = a.clone();
        assert!(
            t.companion(2, 2.5, &SpawnConfig::default(), &mut a)
                .is_none()
        );
        assert_eq!(a.uniform(), before.uniform());
    }

    #[test]
    fn exit_rules() {
        let mut t = Target::constant_velocity(
            1,
            0,
            Position::new(19_999.0, 0.0),
            Position::new(1.0, 0.0),
            3,
        );
        assert!(!t.has_exited(20_000.0));
        t.state[0] = 20_001.0;
        assert!(t.has_exited(20_000.0));
        t.state[0] = 0.0;
        t.age = 3;
        assert!(!t.has_exited(20_000.0));
        t.age = 4;
        assert!(t.has_exited(20_000.0));
    }
}
