//! The measurement model (paper, "Measurement Model"; docs/model.md §3).
//!
//! `z = h(x) + v`, `h(x) = [√(x² + y²), atan2(y, x)]ᵀ`, `v ~ N(0, R)`,
//! `R = diag(σ²_r0, σ²_θ0) · f / SNR` with `f` the interference factor.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::config::{InterferenceRegion, MeasurementConfig};
use crate::rng::RandomSource;
use crate::types::{Jacobian, Measurement, MeasurementCovariance, Position, State};

/// Wraps an angle into (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// `h(x)`: range (m) and azimuth (rad, in (−π, π]) of a state.
#[inline]
pub fn h(x: &State) -> Measurement {
    Measurement::new((x[0] * x[0] + x[1] * x[1]).sqrt(), x[1].atan2(x[0]))
}

/// `H = ∂h/∂x` at `x`. Undefined at the origin (returns non-finite entries there).
#[inline]
pub fn jacobian(x: &State) -> Jacobian {
    let r2 = x[0] * x[0] + x[1] * x[1];
    let r = r2.sqrt();
    let mut j = Jacobian::zeros();
    j[(0, 0)] = x[0] / r;
    j[(0, 1)] = x[1] / r;
    j[(1, 0)] = -x[1] / r2;
    j[(1, 1)] = x[0] / r2;
    j
}

/// The Cartesian position of a polar measurement.
#[inline]
pub fn polar_to_cartesian(z: &Measurement) -> Position {
    let (s, c) = z[1].sin_cos();
    Position::new(z[0] * c, z[0] * s)
}

/// Tracking SNR `SNR0 · (τ/τ0) · (r/r0)⁻⁴ · L_bm` (paper, eq. `SNR_bm`), linear.
#[inline]
pub fn tracking_snr(cfg: &MeasurementConfig, dwell_s: f64, range_m: f64, beam_loss: f64) -> f64 {
    let rr = cfg.reference_range_m / range_m;
    cfg.snr0 * (dwell_s / cfg.reference_dwell_s) * (rr * rr) * (rr * rr) * beam_loss
}

/// `R = diag(σ²_r0, σ²_θ0) · factor / snr` (paper, eq. `sigma`).
#[inline]
pub fn noise_covariance(cfg: &MeasurementConfig, snr: f64, factor: f64) -> MeasurementCovariance {
    let scale = factor / snr;
    MeasurementCovariance::new(
        cfg.range_noise_var_m2 * scale,
        0.0,
        0.0,
        cfg.azimuth_noise_var_rad2 * scale,
    )
}

/// A noisy measurement of `truth` with covariance `r` (diagonal): `z = truth + v`, the
/// azimuth wrapped into (−π, π].
///
/// Draw order: two normals, range then azimuth.
#[inline]
pub fn draw<R: RandomSource>(
    truth: &Measurement,
    r: &MeasurementCovariance,
    rng: &mut R,
) -> Measurement {
    Measurement::new(
        truth[0] + r[(0, 0)].sqrt() * rng.normal(),
        wrap_angle(truth[1] + r[(1, 1)].sqrt() * rng.normal()),
    )
}

/// Beam misalignment loss `cos^i(|Θ − Θ̂|)`, 0 beyond π/2 (paper, eq. `BM_c`).
#[inline]
pub fn beam_misalignment_loss(true_azimuth: f64, beam_azimuth: f64, exponent: f64) -> f64 {
    let off = wrap_angle(true_azimuth - beam_azimuth).abs();
    if off > FRAC_PI_2 {
        0.0
    } else {
        off.cos().powf(exponent)
    }
}

/// Noise-variance factor at `p`: the largest factor of the regions containing it, else 1.
#[inline]
pub fn interference_factor(regions: &[InterferenceRegion], p: &Position) -> f64 {
    regions
        .iter()
        .filter(|r| {
            (r.x_min_m..=r.x_max_m).contains(&p.x) && (r.y_min_m..=r.y_max_m).contains(&p.y)
        })
        .map(|r| r.noise_factor)
        .fold(1.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_in_half_open_interval() {
        for a in [-10.0, -PI, -3.0, 0.0, 3.0, PI, 10.0, 3.0 * PI] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-12);
        }
        assert_eq!(wrap_angle(-PI), PI);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        for x in [
            State::new(3000.0, 4000.0, 1.0, 2.0),
            State::new(-9000.0, 100.0, 0.0, 0.0),
            State::new(-5.0, -12_000.0, 0.0, 0.0),
        ] {
            let j = jacobian(&x);
            for k in 0..4 {
                let eps = 1e-3;
                let mut xp = x;
                let mut xm = x;
                xp[k] += eps;
                xm[k] -= eps;
                let dz = h(&xp) - h(&xm);
                let num = [dz[0] / (2.0 * eps), wrap_angle(dz[1]) / (2.0 * eps)];
                for row in 0..2 {
                    let tol = 1e-6 * j[(row, k)].abs().max(1e-6);
                    assert!(
                        (j[(row, k)] - num[row]).abs() < tol,
                        "H[{row},{k}] {} vs {}",
                        j[(row, k)],
                        num[row]
                    );
                }
            }
        }
    }

    #[test]
    fn snr_scales_as_the_paper_says() {
        // The default SNR0 is the calibrated 3.97 dB; the closed forms below use 0 dB.
        assert_eq!(MeasurementConfig::default().snr0, 2.492);
        let cfg = MeasurementConfig {
            snr0: 1.0,
            ..MeasurementConfig::default()
        };
        assert!((tracking_snr(&cfg, 1.0, 3000.0, 1.0) - 1.0).abs() < 1e-15);
        assert!((tracking_snr(&cfg, 2.0, 6000.0, 1.0) - 2.0 / 16.0).abs() < 1e-15);
        let r = noise_covariance(&cfg, 0.5, 7.0);
        assert!((r[(0, 0)] - 16.0 * 14.0).abs() < 1e-12 && (r[(1, 1)] - 14e-6).abs() < 1e-18);
    }

    #[test]
    fn beam_loss() {
        assert_eq!(beam_misalignment_loss(0.3, 0.3, 2.0), 1.0);
        assert!((beam_misalignment_loss(PI / 3.0, 0.0, 2.0) - 0.25).abs() < 1e-12);
        assert_eq!(beam_misalignment_loss(2.0, 0.0, 2.0), 0.0);
        // Across the ±π cut the offset is small.
        assert!(beam_misalignment_loss(PI - 0.01, -PI + 0.01, 2.0) > 0.99);
    }

    #[test]
    fn interference_takes_the_largest_factor() {
        let regions = vec![
            InterferenceRegion {
                x_min_m: 0.0,
                x_max_m: 10.0,
                y_min_m: -10.0,
                y_max_m: 0.0,
                noise_factor: 7.0,
            },
            InterferenceRegion {
                x_min_m: -5.0,
                x_max_m: 5.0,
                y_min_m: -5.0,
                y_max_m: 5.0,
                noise_factor: 10.0,
            },
        ];
        assert_eq!(
            interference_factor(&regions, &Position::new(8.0, -8.0)),
            7.0
        );
        assert_eq!(
            interference_factor(&regions, &Position::new(1.0, -1.0)),
            10.0
        );
        assert_eq!(
            interference_factor(&regions, &Position::new(20.0, 20.0)),
            1.0
        );
    }
}
