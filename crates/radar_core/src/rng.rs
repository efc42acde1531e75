//! Random sources.
//!
//! Every env owns one [`RandomSource`]. The default, [`StreamRng`], is a PCG-64 (MCG) stream
//! whose state is derived from `(seed, stream)` by `SplitMix64`, so env `m` of a batch seeded
//! with `s` draws the same numbers whatever the number of threads or the batch size. The
//! trait lets a test drive an env from an externally supplied noise sequence instead; the env
//! is generic over it, so the hot path pays no dynamic dispatch.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// The draws the simulation needs: uniforms on [0, 1) and standard normals.
pub trait RandomSource {
    /// A uniform draw on [0, 1).
    fn uniform(&mut self) -> f64;
    /// A standard normal draw.
    fn normal(&mut self) -> f64;

    /// A uniform draw on [lo, hi).
    fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A uniform integer in `lo..=hi`.
    fn integer_in(&mut self, lo: u32, hi: u32) -> u32 {
        let span = f64::from(hi - lo + 1);
        (lo + (self.uniform() * span) as u32).min(hi)
    }
}

/// The `SplitMix64` finaliser: a bijective mix of 64 bits.
pub const fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of stream `stream` under base seed `seed` (used for env `m` of a batch).
pub const fn derive_seed(seed: u64, stream: u64) -> u64 {
    splitmix64(seed ^ splitmix64(stream.wrapping_add(0x6A09_E667_F3BC_C909)))
}

/// The default random source: PCG-64 MCG seeded from `(seed, stream)`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StreamRng {
    inner: Pcg64Mcg,
}

impl StreamRng {
    /// Stream `stream` of base seed `seed`.
    pub fn new(seed: u64, stream: u64) -> Self {
        let a = derive_seed(seed, stream);
        let b = splitmix64(a);
        let mut bytes = [0u8; 16];
        bytes[..8].copy_from_slice(&a.to_le_bytes());
        bytes[8..].copy_from_slice(&b.to_le_bytes());
        Self {
            inner: Pcg64Mcg::from_seed(bytes),
        }
    }
}

impl RandomSource for StreamRng {
    #[inline]
    fn uniform(&mut self) -> f64 {
        // 53 random mantissa bits: exactly representable, in [0, 1).
        (self.inner.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    #[inline]
    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.inner)
    }
}

/// A random source that replays externally supplied draws: uniforms and normals from two
/// separate sequences, each consumed in order. Used to drive two implementations of the model
/// with the same noise; when a sequence runs out it keeps returning 0.5 (or 0) and
/// [`ReplaySource::exhausted`] turns true, so the caller can report it instead of going on.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReplaySource {
    uniforms: Vec<f64>,
    normals: Vec<f64>,
    next_uniform: usize,
    next_normal: usize,
    exhausted: bool,
}

impl ReplaySource {
    /// Replays `uniforms` (each in [0, 1)) and `normals`.
    pub fn new(uniforms: Vec<f64>, normals: Vec<f64>) -> Self {
        Self {
            uniforms,
            normals,
            ..Self::default()
        }
    }

    /// Whether a draw was asked for beyond the end of a sequence.
    pub fn exhausted(&self) -> bool {
        self.exhausted
    }

    /// Draws consumed so far: (uniforms, normals).
    pub fn consumed(&self) -> (usize, usize) {
        (self.next_uniform, self.next_normal)
    }
}

impl RandomSource for ReplaySource {
    fn uniform(&mut self) -> f64 {
        let v = self.uniforms.get(self.next_uniform).copied();
        self.next_uniform += 1;
        v.unwrap_or_else(|| {
            self.exhausted = true;
            0.5
        })
    }

    fn normal(&mut self) -> f64 {
        let v = self.normals.get(self.next_normal).copied();
        self.next_normal += 1;
        v.unwrap_or_else(|| {
            self.exhausted = true;
            0.0
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let mut a = StreamRng::new(7, 0);
        let mut b = StreamRng::new(7, 0);
        let mut c = StreamRng::new(7, 1);
        let xa: Vec<f64> = (0..8).map(|_| a.uniform()).collect();
        let xb: Vec<f64> = (0..8).map(|_| b.uniform()).collect();
        let xc: Vec<f64> = (0..8).map(|_| c.uniform()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn uniform_and_normal_moments() {
        let mut r = StreamRng::new(1, 2);
        let n = 200_000;
        let (mut su, mut sn, mut sn2) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            su += u;
            let z = r.normal();
            sn += z;
            sn2 += z * z;
        }
        let n = f64::from(n);
        assert!((su / n - 0.5).abs() < 0.005);
        assert!((sn / n).abs() < 0.01);
        assert!((sn2 / n - 1.0).abs() < 0.01);
    }

    #[test]
    fn replay_returns_the_sequences_and_flags_their_end() {
        let mut r = ReplaySource::new(vec![0.25, 0.75], vec![-1.0]);
        assert_eq!((r.uniform(), r.normal(), r.uniform()), (0.25, -1.0, 0.75));
        assert!(!r.exhausted());
        assert_eq!(r.normal(), 0.0);
        assert!(r.exhausted());
        assert_eq!(r.consumed(), (2, 2));
    }

    #[test]
    fn integer_in_covers_its_range() {
        let mut r = StreamRng::new(3, 0);
        let mut seen = [0u32; 5];
        for _ in 0..10_000 {
            let k = r.integer_in(1, 5);
            seen[(k - 1) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c > 1800), "{seen:?}");
    }
}
