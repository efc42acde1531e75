//! Validation of a scenario: every field's domain and the bounds on sizes, with a
//! `ConfigError` naming the first field out of its domain.

#[allow(clippy::wildcard_imports)]
use super::*;

impl Scenario {
    /// Checks every field; the error names the first one out of its domain.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // Each field's own domain, declared with the field (`config_section!`).
        self.time.check_fields()?;
        self.motion.check_fields()?;
        self.spawn.check_fields()?;
        self.measurement.check_fields()?;
        self.scan.check_fields()?;
        self.initiation.check_fields()?;
        self.tracker.check_fields()?;
        self.association.check_fields()?;
        self.weights.check_fields()?;
        self.beam_misalignment.check_fields()?;
        self.randomize.check_fields()?;
        self.reward.check_fields()?;
        self.dual.check_fields()?;
        self.action.check_fields()?;
        // What a single field's domain cannot say: bounds, orders and sizes across fields.
        self.validate_ranges()?;
        self.validate_interference()?;
        self.validate_targets()
    }

    fn validate_ranges(&self) -> Result<(), ConfigError> {
        let pg = self.association.gate_probability;
        if !(pg > 0.0 && pg < 1.0) {
            return Err(ConfigError::invalid(
                "association.gate_probability",
                format!("{pg:e}"),
                "must be in (0, 1)",
            ));
        }
        let t = &self.time;
        if t.revisit_interval_s > MAX_REVISIT_INTERVAL_S {
            return Err(ConfigError::invalid(
                "time.revisit_interval_s",
                format!("{:e}", t.revisit_interval_s),
                "must be at most 3600 s",
            ));
        }
        let s = &self.spawn;
        not_above(
            "spawn.range_min_m",
            s.range_min_m,
            "spawn.range_max_m",
            s.range_max_m,
        )?;
        not_above(
            "spawn.speed_min_mps",
            s.speed_min_mps,
            "spawn.speed_max_mps",
            s.speed_max_mps,
        )?;
        not_above(
            "spawn.initial_targets_min",
            s.initial_targets_min,
            "spawn.initial_targets_max",
            s.initial_targets_max,
        )?;
        if s.range_max_m >= s.exit_range_m {
            return Err(ConfigError::invalid(
                "spawn.range_max_m",
                s.range_max_m,
                "must be below spawn.exit_range_m",
            ));
        }
        let sc = &self.scan;
        if sc.beam_spacing_deg > 360.0 {
            return Err(ConfigError::invalid(
                "scan.beam_spacing_deg",
                sc.beam_spacing_deg,
                "must be at most 360",
            ));
        }
        if !(sc.pfa > 0.0 && sc.pfa < 0.5) {
            return Err(ConfigError::invalid(
                "scan.pfa",
                sc.pfa,
                "must lie in (0, 0.5)",
            ));
        }
        if sc.swerling > 4 {
            return Err(ConfigError::invalid(
                "scan.swerling",
                sc.swerling,
                "must be 0, 1, 2, 3 or 4",
            ));
        }
        let i = &self.initiation;
        within("initiation.n", i.n, i.m, MAX_WINDOW)?;
        let w = &self.weights;
        finite("weights.asset_position_m[0]", w.asset_position_m[0])?;
        finite("weights.asset_position_m[1]", w.asset_position_m[1])?;
        let r = &self.randomize;
        not_above(
            "randomize.interference_side_min_m",
            r.interference_side_min_m,
            "randomize.interference_side_max_m",
            r.interference_side_max_m,
        )?;
        not_above(
            "randomize.noise_factor_min",
            r.noise_factor_min,
            "randomize.noise_factor_max",
            r.noise_factor_max,
        )?;
        let budget = self.reward.budget_limit;
        if !(budget > 0.0 && budget <= 1.0) {
            return Err(ConfigError::invalid(
                "reward.budget_limit",
                budget,
                "must lie in (0, 1]",
            ));
        }
        Ok(())
    }

    fn validate_interference(&self) -> Result<(), ConfigError> {
        for (k, region) in self.interference.iter().enumerate() {
            let field = |name: &str| format!("interference[{k}].{name}");
            for (name, v) in [
                ("x_min_m", region.x_min_m),
                ("x_max_m", region.x_max_m),
                ("y_min_m", region.y_min_m),
                ("y_max_m", region.y_max_m),
            ] {
                finite(&field(name), v)?;
            }
            if region.x_min_m >= region.x_max_m {
                return Err(ConfigError::invalid(
                    &field("x_min_m"),
                    region.x_min_m,
                    "must be below x_max_m (empty or inverted region)",
                ));
            }
            if region.y_min_m >= region.y_max_m {
                return Err(ConfigError::invalid(
                    &field("y_min_m"),
                    region.y_min_m,
                    "must be below y_max_m (empty or inverted region)",
                ));
            }
            positive(&field("noise_factor"), region.noise_factor)?;
        }
        Ok(())
    }

    fn validate_targets(&self) -> Result<(), ConfigError> {
        for (k, target) in self.targets.iter().enumerate() {
            let field = |name: &str| format!("targets[{k}].{name}");
            for (j, v) in target.position_m.iter().enumerate() {
                finite(&field(&format!("position_m[{j}]")), *v)?;
            }
            for (j, v) in target.velocity_mps.iter().enumerate() {
                finite(&field(&format!("velocity_mps[{j}]")), *v)?;
            }
            if let Some(age) = target.max_age_slots {
                at_least(&field("max_age_slots"), age, 1)?;
            }
        }
        for (k, arc) in self.arc_targets.iter().enumerate() {
            let field = |name: &str| format!("arc_targets[{k}].{name}");
            positive(&field("radius_m"), arc.radius_m)?;
            finite(&field("azimuth_min_rad"), arc.azimuth_min_rad)?;
            finite(&field("azimuth_max_rad"), arc.azimuth_max_rad)?;
            finite(&field("angular_rate_radps"), arc.angular_rate_radps)?;
            finite(&field("azimuth_rad"), arc.azimuth_rad)?;
            if arc.azimuth_min_rad >= arc.azimuth_max_rad {
                return Err(ConfigError::invalid(
                    &field("azimuth_min_rad"),
                    arc.azimuth_min_rad,
                    "must be below azimuth_max_rad",
                ));
            }
            if !(arc.azimuth_min_rad..=arc.azimuth_max_rad).contains(&arc.azimuth_rad) {
                return Err(ConfigError::invalid(
                    &field("azimuth_rad"),
                    arc.azimuth_rad,
                    "must lie within the azimuth limits",
                ));
            }
            if let Some(age) = arc.max_age_slots {
                at_least(&field("max_age_slots"), age, 1)?;
            }
        }
        Ok(())
    }
}

/// A lower bound `lo` (field `field`) that must not exceed its upper bound `hi` (`upper`).
fn not_above<T: PartialOrd + std::fmt::Display + Copy>(
    field: &str,
    lo: T,
    upper: &str,
    hi: T,
) -> Result<(), ConfigError> {
    if lo > hi {
        return Err(ConfigError::invalid(
            field,
            lo,
            &format!("must not exceed {upper}"),
        ));
    }
    Ok(())
}

pub(super) fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must be finite"))
    }
}

pub(super) fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must be positive"))
    }
}

pub(super) fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must not be negative"))
    }
}

pub(super) fn probability(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must lie in [0, 1]"))
    }
}

pub(super) fn within(field: &str, v: u32, min: u32, max: u32) -> Result<(), ConfigError> {
    at_least(field, v, min)?;
    if v <= max {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            field,
            v,
            &format!("must be at most {max}"),
        ))
    }
}

pub(super) fn at_least(field: &str, v: u32, min: u32) -> Result<(), ConfigError> {
    if v >= min {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            field,
            v,
            &format!("must be at least {min}"),
        ))
    }
}
