//! Detection probability: Shnidman's equation and the paper's Pd lookup table
//! (paper, "Measurement Acquisition Model During Scanning"; docs/model.md §4).
//!
//! Shnidman (2002), "Determination of required SNR values", IEEE T-AES 38(3): the SNR per
//! pulse needed for detection probability `Pd` at false-alarm probability `Pfa` with `N`
//! non-coherently integrated pulses and a Swerling 0–4 target.

use crate::error::{Error, Result};

/// Required single-pulse SNR (dB) for `pd` at `pfa`, `n_pulses` pulses, Swerling case
/// `swerling` (0 = non-fluctuating, 1–4 the Swerling cases), by Shnidman's equation.
pub fn shnidman_snr_db(pd: f64, pfa: f64, n_pulses: u32, swerling: u8) -> Result<f64> {
    if !(pd > 0.0 && pd < 1.0) {
        return Err(Error::InvalidArgument {
            name: "pd",
            value: pd,
            reason: "must lie in (0, 1)",
        });
    }
    if !(pfa > 0.0 && pfa < 0.5) {
        return Err(Error::InvalidArgument {
            name: "pfa",
            value: pfa,
            reason: "must lie in (0, 0.5)",
        });
    }
    if n_pulses == 0 {
        return Err(Error::InvalidArgument {
            name: "n_pulses",
            value: 0.0,
            reason: "must be at least 1",
        });
    }
    let n = f64::from(n_pulses);
    let k = match swerling {
        0 => f64::INFINITY,
        1 => 1.0,
        2 => n,
        3 => 2.0,
        4 => 2.0 * n,
        _ => {
            return Err(Error::InvalidArgument {
                name: "swerling",
                value: f64::from(swerling),
                reason: "must be 0, 1, 2, 3 or 4",
            });
        }
    };
    let alpha = if n_pulses < 40 { 0.0 } else { 0.25 };
    let eta = (-0.8 * (4.0 * pfa * (1.0 - pfa)).ln()).sqrt()
        + (pd - 0.5).signum() * (-0.8 * (4.0 * pd * (1.0 - pd)).ln()).sqrt();
    let x_inf = eta * (eta + 2.0 * (n / 2.0 + alpha - 0.25).sqrt());
    let c = if k.is_infinite() {
        1.0
    } else {
        let c1 = (((17.7006 * pd - 18.4496) * pd + 14.5339) * pd - 3.525) / k;
        let c2 = ((27.31 * pd - 25.14).exp()
            + (pd - 0.8) * (0.7 * (1e-5 / pfa).ln() + (2.0 * n - 20.0) / 80.0))
            / k;
        let c_db = if pd <= 0.872 { c1 } else { c1 + c2 };
        10f64.powf(c_db / 10.0)
    };
    Ok(10.0 * (c * x_inf / n).log10())
}

/// The paper's lookup table: `Pd = 0.01, 0.02, …, 0.99` against required SNR (dB).
///
/// Lookup is nearest neighbour in dB. Below the first entry by more than half the first step
/// the target is not detected (`Pd = 0`); at or above the last entry `Pd = 0.99`.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionTable {
    pd: Vec<f64>,
    snr_db: Vec<f64>,
    /// Linear SNR of each decision boundary: the midpoints (in dB) between entries, preceded
    /// by the `Pd = 0` cut. Comparing in linear SNR avoids a logarithm per lookup.
    boundaries: Vec<f64>,
}

/// Number of entries of the table.
pub const TABLE_LEN: usize = 99;

impl DetectionTable {
    /// Builds the table for `pfa`, `n_pulses` and `swerling` with Shnidman's equation.
    pub fn new(pfa: f64, n_pulses: u32, swerling: u8) -> Result<Self> {
        let pd: Vec<f64> = (1..=TABLE_LEN).map(|i| i as f64 / 100.0).collect();
        let snr_db = pd
            .iter()
            .map(|&p| shnidman_snr_db(p, pfa, n_pulses, swerling))
            .collect::<Result<Vec<_>>>()?;
        debug_assert!(
            snr_db.windows(2).all(|w| w[1] > w[0]),
            "Shnidman SNR must increase with Pd"
        );
        let mut boundaries = Vec::with_capacity(TABLE_LEN);
        boundaries.push(from_db(snr_db[0] - (snr_db[1] - snr_db[0]) / 2.0));
        boundaries.extend(snr_db.windows(2).map(|w| from_db(w[0].midpoint(w[1]))));
        Ok(Self {
            pd,
            snr_db,
            boundaries,
        })
    }

    /// Detection probabilities of the entries.
    pub fn pd_levels(&self) -> &[f64] {
        &self.pd
    }

    /// Required SNR (dB) of the entries.
    pub fn snr_db(&self) -> &[f64] {
        &self.snr_db
    }

    /// `Pd` for a linear SNR.
    #[inline]
    pub fn pd_linear(&self, snr: f64) -> f64 {
        if snr >= self.last_linear() {
            return self.pd[TABLE_LEN - 1];
        }
        // Count of boundaries at or below snr: 0 → below the cut, k → entry k − 1.
        let k = self.boundaries.partition_point(|&b| b <= snr);
        if k == 0 { 0.0 } else { self.pd[k - 1] }
    }

    /// `Pd` for an SNR in dB (NaN counts as no detection).
    pub fn pd_db(&self, snr_db: f64) -> f64 {
        if snr_db.is_nan() {
            0.0
        } else {
            self.pd_linear(from_db(snr_db))
        }
    }

    #[inline]
    fn last_linear(&self) -> f64 {
        from_db(self.snr_db[TABLE_LEN - 1])
    }
}

/// dB → linear power ratio.
#[inline]
pub fn from_db(db: f64) -> f64 {
    10f64.powf(db / 10.0)
}

/// Linear power ratio → dB.
#[inline]
pub fn to_db(x: f64) -> f64 {
    10.0 * x.log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact Swerling 1, one pulse: `Pd = Pfa^(1/(1+SNR))`.
    fn swerling1_exact_snr_db(pd: f64, pfa: f64) -> f64 {
        to_db(pfa.ln() / pd.ln() - 1.0)
    }

    #[test]
    fn model_md_check_values() {
        assert!((shnidman_snr_db(0.9, 1e-3, 1, 1).unwrap() - 18.548).abs() < 1e-3);
        assert!((shnidman_snr_db(0.9, 1e-3, 1, 0).unwrap() - 10.807).abs() < 1e-3);
    }

    #[test]
    fn swerling1_against_the_exact_formula() {
        // Shnidman fits within about 1 dB over 0.1 ≤ Pd ≤ 0.99 at Pfa = 1e-3 (the edge of his
        // stated range), and within 0.6 dB over 0.3 ≤ Pd ≤ 0.9.
        for i in 10..=99 {
            let pd = f64::from(i) / 100.0;
            let err = shnidman_snr_db(pd, 1e-3, 1, 1).unwrap() - swerling1_exact_snr_db(pd, 1e-3);
            let tol = if (30..=90).contains(&i) { 0.6 } else { 1.1 };
            assert!(err.abs() < tol, "Pd {pd}: {err} dB");
        }
    }

    #[test]
    fn more_pulses_need_less_snr_per_pulse() {
        for sw in 0..=4 {
            let one = shnidman_snr_db(0.8, 1e-6, 1, sw).unwrap();
            let ten = shnidman_snr_db(0.8, 1e-6, 10, sw).unwrap();
            assert!(ten < one, "Swerling {sw}");
        }
    }

    #[test]
    fn bad_arguments_are_errors() {
        assert!(shnidman_snr_db(1.0, 1e-3, 1, 1).is_err());
        assert!(shnidman_snr_db(f64::NAN, 1e-3, 1, 1).is_err());
        assert!(shnidman_snr_db(0.5, 0.0, 1, 1).is_err());
        assert!(shnidman_snr_db(0.5, 1e-3, 0, 1).is_err());
        assert!(shnidman_snr_db(0.5, 1e-3, 1, 7).is_err());
    }

    #[test]
    fn table_is_increasing_and_looks_up_by_nearest_neighbour() {
        for sw in 0..=4 {
            let t = DetectionTable::new(1e-3, 1, sw).unwrap();
            assert!(t.snr_db().windows(2).all(|w| w[1] > w[0]));
        }
        let t = DetectionTable::new(1e-3, 1, 1).unwrap();
        let s = t.snr_db();
        assert_eq!(t.pd_db(s[0]), 0.01);
        assert_eq!(t.pd_db(s[89]), 0.90);
        assert_eq!(t.pd_db(s[89] + 0.4 * (s[90] - s[89])), 0.90);
        assert_eq!(t.pd_db(s[89] + 0.6 * (s[90] - s[89])), 0.91);
        assert_eq!(t.pd_db(s[98]), 0.99);
        assert_eq!(t.pd_db(s[98] + 30.0), 0.99);
        let half = (s[1] - s[0]) / 2.0;
        assert_eq!(t.pd_db(s[0] - 0.9 * half), 0.01);
        assert_eq!(t.pd_db(s[0] - 1.1 * half), 0.0);
        assert_eq!(t.pd_linear(0.0), 0.0);
        assert_eq!(t.pd_db(f64::NAN), 0.0);
        assert_eq!(t.pd_db(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn linear_lookup_agrees_with_a_db_search() {
        let t = DetectionTable::new(1e-3, 1, 1).unwrap();
        let s = t.snr_db();
        for k in 0..4000 {
            let db = -10.0 + f64::from(k) * 0.01;
            let expected = if db >= s[98] {
                0.99
            } else if db < s[0] - (s[1] - s[0]) / 2.0 {
                0.0
            } else {
                let (mut best, mut dist) = (0, f64::INFINITY);
                for (i, &v) in s.iter().enumerate() {
                    if (v - db).abs() < dist {
                        best = i;
                        dist = (v - db).abs();
                    }
                }
                t.pd_levels()[best]
            };
            assert_eq!(t.pd_db(db), expected, "at {db} dB");
        }
    }
}
