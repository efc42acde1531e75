//! Validation of a scenario: every field's domain and the bounds on sizes, with a
//! `ConfigError` naming the first field out of its domain.

#[allow(clippy::wildcard_imports)]
use super::*;

impl Scenario {
    /// Checks every field; the error names the first one out of its domain.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let t = &self.time;
        positive("time.revisit_interval_s", t.revisit_interval_s)?;
        if t.revisit_interval_s > MAX_REVISIT_INTERVAL_S {
            return Err(ConfigError::invalid(
                "time.revisit_interval_s",
                format!("{:e}", t.revisit_interval_s),
                "must be at most 3600 s",
            ));
        }
        at_least("time.episode_slots", t.episode_slots, 1)?;

        let m = &self.motion;
        non_negative("motion.filter_process_noise", m.filter_process_noise)?;
        non_negative("motion.truth_process_noise", m.truth_process_noise)?;

        self.validate_spawn()?;

        let me = &self.measurement;
        positive("measurement.snr0", me.snr0)?;
        positive("measurement.reference_range_m", me.reference_range_m)?;
        positive("measurement.reference_dwell_s", me.reference_dwell_s)?;
        positive("measurement.range_noise_var_m2", me.range_noise_var_m2)?;
        positive(
            "measurement.azimuth_noise_var_rad2",
            me.azimuth_noise_var_rad2,
        )?;
        non_negative("measurement.min_dwell_s", me.min_dwell_s)?;

        self.validate_scan()?;

        let i = &self.initiation;
        at_least("initiation.m", i.m, 1)?;
        within("initiation.n", i.n, i.m, MAX_WINDOW)?;
        positive("initiation.gate_m", i.gate_m)?;
        within("initiation.max_buffers", i.max_buffers, 1, MAX_BUFFERS)?;

        let tr = &self.tracker;
        within("tracker.max_tracks", tr.max_tracks, 1, MAX_TRACKS_LIMIT)?;
        positive(
            "tracker.initial_position_var_m2",
            tr.initial_position_var_m2,
        )?;
        positive(
            "tracker.initial_velocity_var_m2ps2",
            tr.initial_velocity_var_m2ps2,
        )?;
        at_least("tracker.max_missed_dwells", tr.max_missed_dwells, 1)?;
        positive("tracker.deletion_range_m", tr.deletion_range_m)?;
        positive("tracker.lost_beamwidths", tr.lost_beamwidths)?;
        at_least("tracker.lost_unmeasured_slots", tr.lost_unmeasured_slots, 1)?;

        let w = &self.weights;
        finite("weights.asset_position_m[0]", w.asset_position_m[0])?;
        finite("weights.asset_position_m[1]", w.asset_position_m[1])?;
        positive("weights.near_radius_m", w.near_radius_m)?;
        positive("weights.max_weight", w.max_weight)?;
        non_negative("weights.base_weight", w.base_weight)?;
        non_negative("weights.distance_scale_m", w.distance_scale_m)?;
        positive("weights.far_weight", w.far_weight)?;

        non_negative(
            "beam_misalignment.exponent",
            self.beam_misalignment.exponent,
        )?;
        self.validate_interference()?;
        self.validate_randomize()?;

        let r = &self.reward;
        non_negative("reward.miss_penalty", r.miss_penalty)?;
        finite("reward.budget_limit", r.budget_limit)?;
        if !(r.budget_limit > 0.0 && r.budget_limit <= 1.0) {
            return Err(ConfigError::invalid(
                "reward.budget_limit",
                r.budget_limit,
                "must lie in (0, 1]",
            ));
        }

        let d = &self.dual;
        non_negative("dual.initial", d.initial)?;
        non_negative("dual.learning_rate", d.learning_rate)?;
        non_negative("dual.proportional_gain", d.proportional_gain)?;
        non_negative("dual.derivative_gain", d.derivative_gain)?;

        within(
            "action.dwell_levels",
            self.action.dwell_levels,
            2,
            MAX_DWELL_LEVELS,
        )?;
        self.validate_targets()
    }

    fn validate_spawn(&self) -> Result<(), ConfigError> {
        let s = &self.spawn;
        at_least("spawn.interval_slots", s.interval_slots, 1)?;
        probability("spawn.probability", s.probability)?;
        non_negative("spawn.range_min_m", s.range_min_m)?;
        positive("spawn.range_max_m", s.range_max_m)?;
        not_above(
            "spawn.range_min_m",
            s.range_min_m,
            "spawn.range_max_m",
            s.range_max_m,
        )?;
        non_negative("spawn.speed_min_mps", s.speed_min_mps)?;
        non_negative("spawn.speed_max_mps", s.speed_max_mps)?;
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
        within(
            "spawn.initial_targets_max",
            s.initial_targets_max,
            0,
            MAX_INITIAL_TARGETS,
        )?;
        at_least("spawn.max_age_slots", s.max_age_slots, 1)?;
        positive("spawn.exit_range_m", s.exit_range_m)?;
        if s.range_max_m >= s.exit_range_m {
            return Err(ConfigError::invalid(
                "spawn.range_max_m",
                s.range_max_m,
                "must be below spawn.exit_range_m",
            ));
        }
        Ok(())
    }

    fn validate_scan(&self) -> Result<(), ConfigError> {
        let s = &self.scan;
        positive("scan.transmit_power_w", s.transmit_power_w)?;
        finite("scan.transmit_gain_db", s.transmit_gain_db)?;
        finite("scan.receive_gain_db", s.receive_gain_db)?;
        positive("scan.wavelength_m", s.wavelength_m)?;
        positive("scan.rcs_m2", s.rcs_m2)?;
        finite("scan.system_loss_db", s.system_loss_db)?;
        positive("scan.system_temperature_k", s.system_temperature_k)?;
        positive("scan.beam_spacing_deg", s.beam_spacing_deg)?;
        if s.beam_spacing_deg > 360.0 {
            return Err(ConfigError::invalid(
                "scan.beam_spacing_deg",
                s.beam_spacing_deg,
                "must be at most 360",
            ));
        }
        finite("scan.pfa", s.pfa)?;
        if !(s.pfa > 0.0 && s.pfa < 0.5) {
            return Err(ConfigError::invalid(
                "scan.pfa",
                s.pfa,
                "must lie in (0, 0.5)",
            ));
        }
        within("scan.n_pulses", s.n_pulses, 1, MAX_PULSES)?;
        if s.swerling > 4 {
            return Err(ConfigError::invalid(
                "scan.swerling",
                s.swerling,
                "must be 0, 1, 2, 3 or 4",
            ));
        }
        probability("scan.false_alarm_probability", s.false_alarm_probability)?;
        positive("scan.surveillance_radius_m", s.surveillance_radius_m)?;
        positive("scan.drop_gate_m", s.drop_gate_m)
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

    fn validate_randomize(&self) -> Result<(), ConfigError> {
        let r = &self.randomize;
        probability(
            "randomize.asset_weights_probability",
            r.asset_weights_probability,
        )?;
        probability(
            "randomize.interference_probability",
            r.interference_probability,
        )?;
        within(
            "randomize.interference_regions_max",
            r.interference_regions_max,
            1,
            MAX_RANDOM_REGIONS,
        )?;
        positive(
            "randomize.interference_side_min_m",
            r.interference_side_min_m,
        )?;
        positive(
            "randomize.interference_side_max_m",
            r.interference_side_max_m,
        )?;
        not_above(
            "randomize.interference_side_min_m",
            r.interference_side_min_m,
            "randomize.interference_side_max_m",
            r.interference_side_max_m,
        )?;
        positive("randomize.noise_factor_min", r.noise_factor_min)?;
        positive("randomize.noise_factor_max", r.noise_factor_max)?;
        not_above(
            "randomize.noise_factor_min",
            r.noise_factor_min,
            "randomize.noise_factor_max",
            r.noise_factor_max,
        )?;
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

fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must be finite"))
    }
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must be positive"))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must not be negative"))
    }
}

fn probability(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, "must lie in [0, 1]"))
    }
}

fn within(field: &str, v: u32, min: u32, max: u32) -> Result<(), ConfigError> {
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

fn at_least(field: &str, v: u32, min: u32) -> Result<(), ConfigError> {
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
