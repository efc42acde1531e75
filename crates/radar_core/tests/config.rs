//! The scenario: defaults, TOML round trips, overrides, and a `ConfigError` naming the field
//! for every value out of its domain.

#[allow(clippy::wildcard_imports)]
use radar_core::config::*;
use radar_core::error::ConfigError;

fn field_of(err: &ConfigError) -> &str {
    match err {
        ConfigError::InvalidValue { field, .. } => field,
        other => panic!("expected an invalid value, got {other}"),
    }
}

#[test]
fn defaults_are_model_md_and_valid() {
    let s = Scenario::default();
    s.validate().unwrap();
    assert_eq!(s.time.revisit_interval_s, 2.5);
    assert_eq!(s.max_tracks(), 5);
    assert_eq!(s.dwell_of_level(10), 2.5);
    assert_eq!(s.dwell_of_level(4), 1.0);
}

#[test]
fn toml_round_trip() {
    let mut s = Scenario::default();
    s.interference.push(InterferenceRegion {
        x_min_m: 0.0,
        x_max_m: 1.0,
        y_min_m: -1.0,
        y_max_m: 0.0,
        noise_factor: 7.0,
    });
    s.targets.push(ScriptedTarget {
        id: Some(3),
        appear_slot: 2000,
        position_m: [8000.0, 5000.0],
        velocity_mps: [1.0, -0.2],
        max_age_slots: None,
    });
    let text = s.to_toml_string();
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), s);
}

#[test]
fn sections_must_be_tables() {
    // serde alone fills `TimeConfig` positionally from an array.
    for (text, field) in [
        ("time = [1.0, 2]", "time"),
        ("spawn = 3", "spawn"),
        ("[scan]\nshnidman = 1", ""),
    ] {
        match Scenario::from_toml_str(text) {
            Err(ConfigError::InvalidValue {
                field: f, reason, ..
            }) => {
                assert_eq!(f, field, "{text}");
                assert!(reason.contains("must be a table"), "{reason}");
            }
            Err(ConfigError::Parse(msg)) if field.is_empty() => {
                assert!(msg.contains("shnidman"), "{msg}");
            }
            other => panic!("{text}: {other:?}"),
        }
    }
    let err =
        Scenario::from_toml_with_overrides("", &[("time".into(), "[1, 2]".into())]).unwrap_err();
    assert_eq!(field_of(&err), "time");
}

#[test]
fn unknown_keys_are_rejected() {
    let err = Scenario::from_toml_str("[time]\nrevisit_intervall_s = 2.0\n").unwrap_err();
    assert!(
        matches!(&err, ConfigError::Parse(msg) if msg.contains("revisit_intervall_s")),
        "{err}"
    );
    let err = Scenario::from_toml_str("[tyme]\n").unwrap_err();
    assert!(
        matches!(&err, ConfigError::Parse(msg) if msg.contains("tyme")),
        "{err}"
    );
}

#[test]
fn size_fields_have_upper_bounds() {
    // Checked at load time: unbounded, these allocate until the process aborts.
    for (text, field) in [
        (
            "[time]\nrevisit_interval_s = 1e308",
            "time.revisit_interval_s",
        ),
        ("[action]\ndwell_levels = 4294967295", "action.dwell_levels"),
        (
            "[initiation]\nmax_buffers = 4294967295",
            "initiation.max_buffers",
        ),
        ("[scan]\nn_pulses = 100000", "scan.n_pulses"),
    ] {
        let err = Scenario::from_toml_str(text).unwrap_err();
        assert_eq!(field_of(&err), field, "{text}");
    }
}

#[test]
fn each_bad_field_is_named() {
    let cases: Vec<(&str, &str)> = vec![
        (
            "[time]\nrevisit_interval_s = 0.0",
            "time.revisit_interval_s",
        ),
        (
            "[time]\nrevisit_interval_s = -2.5",
            "time.revisit_interval_s",
        ),
        (
            "[time]\nrevisit_interval_s = nan",
            "time.revisit_interval_s",
        ),
        ("[time]\nepisode_slots = 0", "time.episode_slots"),
        (
            "[motion]\nfilter_process_noise = -1.0",
            "motion.filter_process_noise",
        ),
        (
            "[motion]\ntruth_process_noise = inf",
            "motion.truth_process_noise",
        ),
        ("[spawn]\nprobability = 1.5", "spawn.probability"),
        ("[spawn]\ninterval_slots = 0", "spawn.interval_slots"),
        ("[spawn]\nrange_min_m = 16000.0", "spawn.range_min_m"),
        ("[spawn]\nspeed_min_mps = 3.0", "spawn.speed_min_mps"),
        (
            "[spawn]\ninitial_targets_min = 2",
            "spawn.initial_targets_min",
        ),
        (
            "[spawn]\nrange_max_m = 19000.0\nexit_range_m = 18000.0",
            "spawn.range_max_m",
        ),
        ("[measurement]\nsnr0 = 0.0", "measurement.snr0"),
        (
            "[measurement]\nazimuth_noise_var_rad2 = -inf",
            "measurement.azimuth_noise_var_rad2",
        ),
        ("[scan]\npfa = 0.0", "scan.pfa"),
        ("[scan]\nswerling = 5", "scan.swerling"),
        ("[scan]\nn_pulses = 0", "scan.n_pulses"),
        ("[scan]\nbeam_spacing_deg = 400.0", "scan.beam_spacing_deg"),
        (
            "[scan]\nfalse_alarm_probability = -0.1",
            "scan.false_alarm_probability",
        ),
        ("[initiation]\nm = 5\nn = 4", "initiation.n"),
        ("[initiation]\nm = 0", "initiation.m"),
        ("[initiation]\nm = 3\nn = 40", "initiation.n"),
        ("[initiation]\ngate_m = 0.0", "initiation.gate_m"),
        ("[tracker]\nmax_tracks = 0", "tracker.max_tracks"),
        ("[tracker]\nmax_tracks = 65", "tracker.max_tracks"),
        (
            "[tracker]\ninitial_position_var_m2 = 0.0",
            "tracker.initial_position_var_m2",
        ),
        ("[weights]\nmax_weight = -1.0", "weights.max_weight"),
        (
            "[beam_misalignment]\nexponent = -2.0",
            "beam_misalignment.exponent",
        ),
        ("[reward]\nbudget_limit = 0.0", "reward.budget_limit"),
        ("[reward]\nbudget_limit = 1.2", "reward.budget_limit"),
        ("[dual]\nlearning_rate = -5.0", "dual.learning_rate"),
        ("[action]\ndwell_levels = 1", "action.dwell_levels"),
        (
            "[[interference]]\nx_min_m = 5.0\nx_max_m = 0.0\ny_min_m = 0.0\ny_max_m = 1.0\nnoise_factor = 7.0",
            "interference[0].x_min_m",
        ),
        (
            "[[interference]]\nx_min_m = 0.0\nx_max_m = 1.0\ny_min_m = 1.0\ny_max_m = 1.0\nnoise_factor = 7.0",
            "interference[0].y_min_m",
        ),
        (
            "[[interference]]\nx_min_m = 0.0\nx_max_m = 1.0\ny_min_m = 0.0\ny_max_m = 1.0\nnoise_factor = 0.0",
            "interference[0].noise_factor",
        ),
        (
            "[[targets]]\nappear_slot = 0\nposition_m = [nan, 0.0]\nvelocity_mps = [0.0, 0.0]",
            "targets[0].position_m[0]",
        ),
        (
            "[[arc_targets]]\nappear_slot = 0\nradius_m = 1e4\nazimuth_rad = 3.0\nangular_rate_radps = 0.5\nazimuth_min_rad = 0.0\nazimuth_max_rad = 1.0",
            "arc_targets[0].azimuth_rad",
        ),
        (
            "[[arc_targets]]\nappear_slot = 0\nradius_m = 0.0\nazimuth_rad = 0.5\nangular_rate_radps = 0.5\nazimuth_min_rad = 0.0\nazimuth_max_rad = 1.0",
            "arc_targets[0].radius_m",
        ),
    ];
    for (text, field) in cases {
        let err = Scenario::from_toml_str(text).unwrap_err();
        assert_eq!(field_of(&err), field, "for {text:?}: {err}");
        assert!(err.to_string().contains(field));
    }
}

#[test]
fn overrides_replace_fields_and_are_validated() {
    let base = "[time]\nepisode_slots = 100\n";
    let s = Scenario::from_toml_with_overrides(
        base,
        &[
            ("time.episode_slots".into(), "7".into()),
            ("weights.kind".into(), "\"asset\"".into()),
            ("name".into(), "\"x\"".into()),
        ],
    )
    .unwrap();
    assert_eq!(
        (s.time.episode_slots, s.weights.kind, s.name.as_str()),
        (7, WeightKind::Asset, "x")
    );
    let err = Scenario::from_toml_with_overrides(base, &[("time.episode_slot".into(), "7".into())])
        .unwrap_err();
    assert!(err.to_string().contains("episode_slot"), "{err}");
    let err =
        Scenario::from_toml_with_overrides(base, &[("reward.budget_limit".into(), "2.0".into())])
            .unwrap_err();
    assert_eq!(field_of(&err), "reward.budget_limit");
    assert!(
        Scenario::from_toml_with_overrides(base, &[("time.episode_slots.x".into(), "1".into())])
            .is_err()
    );
    assert!(
        Scenario::from_toml_with_overrides(
            base,
            &[("time.episode_slots".into(), "not toml".into())]
        )
        .is_err()
    );
}

#[test]
fn missing_file_is_an_io_error() {
    let err = Scenario::from_path("/definitely/not/here.toml").unwrap_err();
    assert!(matches!(err, ConfigError::Io { .. }));
}
