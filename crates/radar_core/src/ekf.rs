//! The extended Kalman filter of one track (paper, "Extended Kalman Filter").
//!
//! Symbols as in the paper: state `x` (4), covariance `P`, transition `F(T0)`, process noise
//! `Q`, measurement function `h` with Jacobian `H` evaluated at the predicted state,
//! measurement noise `R`, innovation covariance `S = H P Hᵀ + R`, gain `K = P Hᵀ S⁻¹`.
//! The covariance update is the Joseph form `P ← (I − KH) P (I − KH)ᵀ + K R Kᵀ`, which stays
//! symmetric positive definite where the paper's `(I − KH) P` drifts; `P` is re-symmetrised
//! after every step.

use serde::{Deserialize, Serialize};

use crate::error::FilterError;
use crate::measurement::wrap_angle;
use crate::types::{Covariance, Measurement, MeasurementCovariance, Position, State};

/// The linearised innovation terms of one measurement ([`Ekf::innovation_terms`]).
struct Innovation {
    /// `ν = [ν_r, ν_θ]`.
    nu: [f64; 2],
    /// `S`'s entries `[S_rr, S_rθ, S_θθ]`.
    s: [f64; 3],
    /// The two columns of `P Hᵀ`.
    ph: [[f64; 4]; 2],
    /// `H`'s entries `[a, b, c, d]`: `H = [[a, b, 0, 0], [c, d, 0, 0]]`.
    h: [f64; 4],
}

/// State estimate and covariance of one track.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ekf {
    /// Estimate `x̂` (m, m/s).
    pub x: State,
    /// Covariance `P`.
    pub p: Covariance,
}

impl Ekf {
    /// A filter at `x` with covariance `p`.
    pub fn new(x: State, p: Covariance) -> Self {
        Self { x, p }
    }

    /// The position the estimate predicts `dt` seconds ahead (constant velocity, no update).
    #[inline]
    pub fn predicted_position(&self, dt: f64) -> Position {
        Position::new(self.x[0] + dt * self.x[2], self.x[1] + dt * self.x[3])
    }

    /// The variance (rad²) of the azimuth the estimate predicts `dt` seconds ahead, with
    /// process noise `q`: `g P' gᵀ`, where `P'` is the position block of `F P Fᵀ + Q` and
    /// `g = (−y, x) / r²` the azimuth's gradient at the predicted position (first order, as
    /// the filter's own `H`). Infinite at the origin, where the azimuth is undefined.
    ///
    /// This is the pointing uncertainty of the next dwell's beam (docs/model.md §5).
    #[inline]
    pub fn predicted_azimuth_variance(&self, dt: f64, q: &Covariance) -> f64 {
        let p = &self.p;
        // Position block of F P Fᵀ + Q for F = [[I, dt·I], [0, I]].
        let block = |i: usize, j: usize| {
            p[(i, j)]
                + dt * (p[(i, j + 2)] + p[(i + 2, j)])
                + dt * dt * p[(i + 2, j + 2)]
                + q[(i, j)]
        };
        let ahead = self.predicted_position(dt);
        let r2 = ahead.x * ahead.x + ahead.y * ahead.y;
        if r2 == 0.0 {
            return f64::INFINITY;
        }
        let (gx, gy) = (-ahead.y / r2, ahead.x / r2);
        gx * gx * block(0, 0) + 2.0 * gx * gy * block(0, 1) + gy * gy * block(1, 1)
    }

    /// Two-point initialisation: position from the last detection, velocity from the last
    /// two detections `gap_s` seconds apart, `P0 = diag(pos_var, pos_var, vel_var, vel_var)`.
    pub fn two_point(
        last: Position,
        previous: Position,
        gap_s: f64,
        pos_var: f64,
        vel_var: f64,
    ) -> Self {
        let v = (last - previous) / gap_s;
        let x = State::new(last.x, last.y, v.x, v.y);
        let p = Covariance::from_diagonal(&State::new(pos_var, pos_var, vel_var, vel_var));
        Self { x, p }
    }

    /// Constant-velocity prediction over `dt` seconds with process noise `q` (= `Q(dt) σ²_w`).
    ///
    /// `F P Fᵀ` is formed from the block structure of `F = [[I, dt·I], [0, I]]`: add `dt` times
    /// the velocity rows to the position rows, then the same for the columns. The kernels
    /// work on the column-major arrays behind the fixed-size matrices, so that every loop
    /// unrolls without bounds checks.
    #[inline]
    pub fn predict(&mut self, dt: f64, q: &Covariance) {
        self.x[0] += dt * self.x[2];
        self.x[1] += dt * self.x[3];
        let p = &mut self.p.data.0; // p[column][row]
        for col in p.iter_mut() {
            col[0] += dt * col[2];
            col[1] += dt * col[3];
        }
        let [c0, c1, c2, c3] = p;
        for row in 0..4 {
            c0[row] += dt * c2[row];
            c1[row] += dt * c3[row];
        }
        let q = &q.data.0;
        // Add Q and mirror the upper triangle: the row and column passes round differently,
        // and P must stay exactly symmetric.
        for col in 0..4 {
            for row in 0..=col {
                let v = p[col][row] + q[col][row];
                p[col][row] = v;
                p[row][col] = v;
            }
        }
    }

    /// The innovation of `z` against the prediction, `ν = z − h(x̂)` (angle wrapped), and its
    /// covariance `S = H P Hᵀ + R`, both as `[[S_rr, S_rθ], [S_rθ, S_θθ]]`: what a gate and an
    /// association likelihood read. The same terms [`Self::update`] uses.
    ///
    /// # Errors
    /// As [`Self::update`], for a noise, a state or an `S` it could not use.
    #[inline]
    pub fn innovation(
        &self,
        z: &Measurement,
        r_cov: &MeasurementCovariance,
    ) -> Result<(Measurement, MeasurementCovariance), FilterError> {
        let t = self.innovation_terms(z, r_cov)?;
        let [s00, s01, s11] = t.s;
        Ok((
            Measurement::new(t.nu[0], t.nu[1]),
            MeasurementCovariance::new(s00, s01, s01, s11),
        ))
    }

    /// `ν`, `S`, `P Hᵀ` and `H`'s four entries at the prediction, checked: the one place of
    /// the linearisation, so that a gate and the update it admits see the same numbers. Always
    /// inlined: returned by value through `update`'s `Result`, it cost 19 % of
    /// `ekf_predict_update` (137 → 163 ns) where it was merely `#[inline]`.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn innovation_terms(
        &self,
        z: &Measurement,
        r_cov: &MeasurementCovariance,
    ) -> Result<Innovation, FilterError> {
        let (rv, av) = (r_cov[(0, 0)], r_cov[(1, 1)]);
        if !(rv.is_finite() && av.is_finite() && rv > 0.0 && av > 0.0) {
            return Err(FilterError::InvalidNoise {
                range_var: rv,
                azimuth_var: av,
            });
        }
        let (px, py) = (self.x[0], self.x[1]);
        let r2 = px * px + py * py;
        if r2 == 0.0 {
            return Err(FilterError::AtOrigin);
        }
        let range = r2.sqrt();
        let (inv_r, inv_r2) = (1.0 / range, 1.0 / r2);
        // H = [[a, b, 0, 0], [c, d, 0, 0]].
        let (a, b, c, d) = (px * inv_r, py * inv_r, -py * inv_r2, px * inv_r2);
        let p = &self.p.data.0; // p[column][row]
        // P Hᵀ as two columns.
        let h0: [f64; 4] = std::array::from_fn(|i| a * p[0][i] + b * p[1][i]);
        let h1: [f64; 4] = std::array::from_fn(|i| c * p[0][i] + d * p[1][i]);
        let s00 = a * h0[0] + b * h0[1] + rv;
        let s01 = a * h1[0] + b * h1[1];
        let s11 = c * h1[0] + d * h1[1] + av;
        let det = s00 * s11 - s01 * s01;
        if !(det.is_finite() && det > 0.0 && s00 > 0.0) {
            return Err(FilterError::SingularInnovation { det });
        }
        Ok(Innovation {
            nu: [z[0] - range, wrap_angle(z[1] - py.atan2(px))],
            s: [s00, s01, s11],
            ph: [h0, h1],
            h: [a, b, c, d],
        })
    }

    /// Measurement update with `z = [r, θ]` and noise `r_cov` (diagonal), Joseph form,
    /// innovation angle wrapped to (−π, π].
    ///
    /// `H` has non-zero entries only in the position columns, so the Joseph product is formed
    /// without the 4×4 matrix `I − KH`: with `M = (I − KH) P` and `W = M Hᵀ`,
    /// `(I − KH) P (I − KH)ᵀ + K R Kᵀ = M + (K R − W) Kᵀ`, the same product term by term.
    #[inline]
    pub fn update(
        &mut self,
        z: &Measurement,
        r_cov: &MeasurementCovariance,
    ) -> Result<(), FilterError> {
        let Innovation {
            nu: [nu0, nu1],
            s: [s00, s01, s11],
            ph: [h0, h1],
            h: [a, b, c, d],
        } = self.innovation_terms(z, r_cov)?;
        let (rv, av) = (r_cov[(0, 0)], r_cov[(1, 1)]);
        let p = &self.p.data.0; // p[column][row]
        let det = s00 * s11 - s01 * s01;
        let inv_det = 1.0 / det;
        let (i00, i01, i11) = (s11 * inv_det, -s01 * inv_det, s00 * inv_det);
        let k0: [f64; 4] = std::array::from_fn(|i| h0[i] * i00 + h1[i] * i01);
        let k1: [f64; 4] = std::array::from_fn(|i| h0[i] * i01 + h1[i] * i11);
        let x_new = State::from_fn(|i, _| self.x[i] + k0[i] * nu0 + k1[i] * nu1);
        // M = P − K (P Hᵀ)ᵀ (column-major m[col][row]).
        let m: [[f64; 4]; 4] = std::array::from_fn(|col| {
            std::array::from_fn(|row| p[col][row] - (k0[row] * h0[col] + k1[row] * h1[col]))
        });
        // V = K R − M Hᵀ.
        let v0: [f64; 4] =
            std::array::from_fn(|row| k0[row] * rv - (a * m[0][row] + b * m[1][row]));
        let v1: [f64; 4] =
            std::array::from_fn(|row| k1[row] * av - (c * m[0][row] + d * m[1][row]));
        // P⁺ = M + V Kᵀ, symmetrised.
        let joseph = |row: usize, col: usize| m[col][row] + v0[row] * k0[col] + v1[row] * k1[col];
        let p_new = Covariance::from_fn(|row, col| 0.5 * (joseph(row, col) + joseph(col, row)));
        if !(x_new.iter().all(|v| v.is_finite()) && p_new.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite);
        }
        self.x = x_new;
        self.p = p_new;
        Ok(())
    }

    /// The paper's tracking cost `trace(E P Eᵀ)`: the sum of the position variances (m²).
    #[inline]
    pub fn position_cost(&self) -> f64 {
        self.p[(0, 0)] + self.p[(1, 1)]
    }

    /// Estimated position (m).
    #[inline]
    pub fn position(&self) -> Position {
        Position::new(self.x[0], self.x[1])
    }

    /// Estimated range (m).
    #[inline]
    pub fn range(&self) -> f64 {
        (self.x[0] * self.x[0] + self.x[1] * self.x[1]).sqrt()
    }

    /// Estimated azimuth (rad).
    #[inline]
    pub fn azimuth(&self) -> f64 {
        self.x[1].atan2(self.x[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{process_noise, transition};
    use crate::measurement::{h, jacobian};
    use crate::rng::{RandomSource, StreamRng};
    use nalgebra::DMatrix;

    fn textbook_step(
        x: &State,
        p: &Covariance,
        z: &Measurement,
        r: &MeasurementCovariance,
    ) -> (State, Covariance) {
        // An independent dense implementation: standard covariance form, general inverse.
        let j = jacobian(x);
        let hm = DMatrix::from_fn(2, 4, |i, k| j[(i, k)]);
        let pd = DMatrix::from_fn(4, 4, |i, j| p[(i, j)]);
        let rd = DMatrix::from_fn(2, 2, |i, j| r[(i, j)]);
        let s = &hm * &pd * hm.transpose() + rd;
        let k = &pd * hm.transpose() * s.try_inverse().unwrap();
        let zp = h(x);
        let nu = DMatrix::from_column_slice(2, 1, &[z[0] - zp[0], wrap_angle(z[1] - zp[1])]);
        let xn = DMatrix::from_column_slice(4, 1, x.as_slice()) + &k * nu;
        let pn = (DMatrix::identity(4, 4) - &k * &hm) * &pd;
        (
            State::from_fn(|i, _| xn[(i, 0)]),
            Covariance::from_fn(|i, j| pn[(i, j)]),
        )
    }

    #[test]
    fn update_matches_a_textbook_step() {
        let x = State::new(6000.0, -2500.0, 1.5, 0.3);
        let mut p = Covariance::from_diagonal(&State::new(900.0, 400.0, 25.0, 16.0));
        p[(0, 1)] = 120.0;
        p[(1, 0)] = 120.0;
        let z = Measurement::new(6510.0, -0.39);
        let r = MeasurementCovariance::new(9.0, 0.0, 0.0, 4e-6);
        let (xe, pe) = textbook_step(&x, &p, &z, &r);
        let mut f = Ekf::new(x, p);
        f.update(&z, &r).unwrap();
        assert!((f.x - xe).norm() < 1e-9 * xe.norm());
        assert!((f.p - pe).norm() < 1e-8 * pe.norm(), "{} vs {}", f.p, pe);
    }

    #[test]
    fn predict_matches_dense_products() {
        let mut p = Covariance::from_fn(|i, j| 1.0 + (i * 4 + j) as f64);
        p = p * p.transpose();
        let q = process_noise(2.5, 16.0);
        let f = transition(2.5);
        let mut ekf = Ekf::new(State::new(1.0, 2.0, 3.0, 4.0), p);
        ekf.predict(2.5, &q);
        let expected = f * p * f.transpose() + q;
        assert!((ekf.p - expected).norm() < 1e-9 * expected.norm());
        assert_eq!(ekf.x, f * State::new(1.0, 2.0, 3.0, 4.0));
    }

    #[test]
    fn innovation_is_wrapped_across_pi() {
        // Target just above the −x axis, measurement just below it: the innovation is small.
        let x = State::new(-10_000.0, 1.0, 0.0, 0.0);
        let p = Covariance::from_diagonal(&State::new(100.0, 100.0, 1.0, 1.0));
        let z = Measurement::new(10_000.0, -std::f64::consts::PI + 1e-4);
        let mut f = Ekf::new(x, p);
        f.update(&z, &MeasurementCovariance::new(1.0, 0.0, 0.0, 1e-8))
            .unwrap();
        assert!((f.x[1] - (-0.5)).abs() < 2.0, "moved to {}", f.x[1]);
        assert!(f.x[0] < -9990.0);
    }

    #[test]
    fn joseph_form_keeps_p_symmetric_positive_definite() {
        let mut rng = StreamRng::new(3, 0);
        let q = process_noise(2.5, 16.0);
        for exp in -6..=9 {
            let rv = 10f64.powi(exp);
            let r = MeasurementCovariance::new(rv, 0.0, 0.0, rv * 1e-7);
            let mut f = Ekf::new(
                State::new(8000.0, 3000.0, 1.0, 1.0),
                Covariance::from_diagonal(&State::new(1e4, 1e4, 100.0, 100.0)),
            );
            for _ in 0..500 {
                f.predict(2.5, &q);
                let truth = h(&f.x);
                let z = Measurement::new(
                    truth[0] + rv.sqrt() * rng.normal(),
                    truth[1] + (rv * 1e-7).sqrt() * rng.normal(),
                );
                f.update(&z, &r).unwrap();
                assert_eq!(f.p, f.p.transpose());
                assert!(
                    f.p.cholesky().is_some(),
                    "P lost definiteness at R = {rv}: {}",
                    f.p
                );
            }
        }
    }

    #[test]
    fn bad_noise_and_origin_are_errors_not_panics() {
        let mut f = Ekf::new(State::new(1000.0, 0.0, 0.0, 0.0), Covariance::identity());
        let z = Measurement::new(1000.0, 0.0);
        let before = f;
        assert!(
            f.update(&z, &MeasurementCovariance::new(f64::NAN, 0.0, 0.0, 1.0))
                .is_err()
        );
        assert!(
            f.update(&z, &MeasurementCovariance::new(0.0, 0.0, 0.0, 1.0))
                .is_err()
        );
        assert_eq!(f, before);
        let mut at_origin = Ekf::new(State::zeros(), Covariance::identity());
        assert_eq!(
            at_origin.update(&z, &MeasurementCovariance::identity()),
            Err(FilterError::AtOrigin)
        );
    }

    /// Filter consistency: with truth drawn from the filter's own Q, the normalised estimation
    /// error squared (NEES) averaged over Monte-Carlo runs lies in its two-sided 99 % χ² band.
    #[test]
    fn nees_is_chi_square_consistent() {
        let runs = 200;
        let steps = 60;
        let dt = 2.5;
        let q = process_noise(dt, 16.0);
        let mut rng = StreamRng::new(99, 0);
        let mut nees_sum = vec![0.0; steps];
        for _ in 0..runs {
            let mut truth = State::new(7000.0, -4000.0, 1.0, -0.5);
            let p0 = Covariance::from_diagonal(&State::new(1e4, 1e4, 100.0, 100.0));
            let mut est = truth;
            for k in 0..4 {
                est[k] += p0[(k, k)].sqrt() * rng.normal();
            }
            let mut f = Ekf::new(est, p0);
            for nees in &mut nees_sum {
                let (ax, ay) = (4.0 * rng.normal(), 4.0 * rng.normal());
                truth = transition(dt) * truth
                    + State::new(dt * dt / 2.0 * ax, dt * dt / 2.0 * ay, dt * ax, dt * ay);
                f.predict(dt, &q);
                let r = MeasurementCovariance::new(16.0, 0.0, 0.0, 1e-6);
                let zt = h(&truth);
                let z = Measurement::new(zt[0] + 4.0 * rng.normal(), zt[1] + 1e-3 * rng.normal());
                f.update(&z, &r).unwrap();
                let e = truth - f.x;
                *nees += (e.transpose() * f.p.try_inverse().unwrap() * e)[(0, 0)];
            }
        }
        // Pooled over runs × steps: chi2(4·R·K) / (R·K), normal approximation of its 99 % band.
        let total: f64 = nees_sum.iter().sum::<f64>() / f64::from(runs * steps as u32);
        let dof = 4.0 * f64::from(runs) * steps as f64;
        let half_width = 2.576 * (2.0 * dof).sqrt() / (f64::from(runs) * steps as f64);
        assert!(
            (total - 4.0).abs() < half_width,
            "mean NEES {total}, band ±{half_width}"
        );
        // Per step (200 runs each), the 99.9 % band of chi2(800)/200 is about [3.38, 4.68].
        for (k, s) in nees_sum.iter().enumerate() {
            let m = s / f64::from(runs);
            assert!((3.3..4.8).contains(&m), "step {k}: mean NEES {m}");
        }
    }
}
