"""The command line end to end on short scenarios."""

import json
from pathlib import Path

import pytest

from cdrl.cli import main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    import cdrl

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"cdrl {cdrl.__version__}"


def test_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    for command in ("evaluate", "sweep", "compare", "plot"):
        assert command in out


def test_every_option_of_every_command_has_help() -> None:
    # cdrl train's trainer options included: they are generated from the configs' fields
    # (cdrl.agents.options), so a field declared without a help line shows here too.
    import argparse

    from cdrl.cli import build_parser

    parser = build_parser(train_options=True)
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert {c.dest for c in commands._choices_actions if not (c.help or "").strip()} == set()
    missing = [
        f"{name} {'/'.join(action.option_strings) or action.dest}"
        for name, sub in commands.choices.items()
        for action in sub._actions
        if not isinstance(action, argparse._HelpAction) and not (action.help or "").strip()
    ]
    assert missing == []
    assert {"evaluate", "sweep", "compare", "train", "plot", "rollouts", "check-recipe"} <= set(commands.choices)
    train = commands.choices["train"]
    assert len(train._actions) > 20  # the generated options are there to be checked


def test_evaluate_then_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    main(["evaluate", "--policy", "da", "--scenario", "case1", "--episodes", "2", "--slots", "120", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "utility per slot" in out and "DA on case1" in out
    result_dir = tmp_path / "case1_DA"
    assert (result_dir / "result.json").exists()
    main(["plot", str(result_dir)])
    assert (result_dir / "case1_DA_dwell.png").exists()


def test_compare_writes_tables_and_figures(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["compare", "--cases", "case1", "case3_fast", "--episodes", "2", "--slots", "100", "--sweep-episodes", "1"]
    main([*args, "--out", str(tmp_path)])
    table = (tmp_path / "comparison.md").read_text()
    assert "| EA |" in table and "Case III (fast)" in table
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["format_version"] == 3  # the reproduction's format
    records = summary["records"]
    assert {(r["method"], r["case"]) for r in records} == {(m, c) for m in ("EA", "DA", "OA") for c in ("case1", "case3_fast")}
    assert (tmp_path / "figures" / "case1_comparison.png").exists()
    assert (tmp_path / "figures" / "case1_sweep.png").exists()
    main(["plot", str(tmp_path)])


def test_bad_policy_and_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for argv, message in (
        (["evaluate", "--policy", "xx", "--out", str(tmp_path)], "unknown policy"),
        (["evaluate", "--policy", "ea", "--scenario", "nope", "--out", str(tmp_path)], "unknown scenario"),
        (["train", "--algo", "ddpg", "--seeds", "3-1", "--out", str(tmp_path)], "bad seed range"),
        (["train", "--algo", "ddpg", "--steps", "0", "--out", str(tmp_path)], "total_steps must be a positive integer"),
        (["evaluate", "--policy", "ea", "--slots", "0", "--out", str(tmp_path)], "time.episode_slots"),
        (["evaluate", "--policy", "ea", "--num-envs", "-2", "--out", str(tmp_path)], "num_envs must be at least 1"),
        (["evaluate", "--policy", "ea", "--num-envs", "0", "--out", str(tmp_path)], "num_envs must be at least 1"),
        (["evaluate", "--policy", "ea", "--episodes", "-1", "--out", str(tmp_path)], "episodes must be at least 1"),
        (["evaluate", "--policy", "ea", "--seed", "-1", "--slots", "5", "--out", str(tmp_path)], "seed"),
        (["train", "--algo", "dqn", "--warm-start", "oa", "--out", str(tmp_path)], "--warm-start is an option of --algo ddpg"),
        (
            ["train", "--algo", "cem-oa", "--max-track-fraction", "0.9", "--out", str(tmp_path)],
            "of --algo ddpg and dqn",
        ),
        (["train", "--algo", "ddpg", "--max-track-fraction", "0", "--out", str(tmp_path)], "max_track_fraction"),
        (["train", "--algo", "dqn", "--max-track-fraction", "1.5", "--out", str(tmp_path)], "max_track_fraction"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and err.count("\n") == 1, err


def test_train_plot_and_evaluate_a_checkpoint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    main(["train", "--algo", "dqn", "--steps", "960", "--num-envs", "8", "--out", str(run)])
    assert (run / "checkpoint.pt").exists() and (run / "log.csv").exists()
    main(["plot", str(run)])
    assert (run / "learning_curves.png").stat().st_size > 1000
    main(
        [
            "evaluate",
            "--policy",
            str(run / "checkpoint.pt"),
            "--scenario",
            "case1",
            "--episodes",
            "2",
            "--slots",
            "150",
            "--out",
            str(tmp_path),
        ]
    )
    assert "CDRL-DQL on case1" in capsys.readouterr().out


def test_train_a_population_then_evaluate_and_plot_its_seeds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "pop"
    main(["train", "--algo", "dqn", "--seeds", "0-1", "--steps", "960", "--num-envs", "8", "--out", str(run)])
    assert all((run / f"seed_{s}" / "checkpoint.pt").exists() for s in (0, 1))
    main(["plot", str(run)])
    assert (run / "learning_curves.png").stat().st_size > 1000
    capsys.readouterr()
    main(["evaluate", "--policy", str(run), "--scenario", "case1", "--episodes", "2", "--slots", "150", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "seeds 0, 1 × 2 episodes" in out and "IQM" in out
    # resuming the population without naming its seeds continues both
    main(["train", "--algo", "dqn", "--steps", "1280", "--num-envs", "8", "--resume", str(run)])
    from cdrl.agents import checkpoint

    assert [checkpoint.load(run / f"seed_{s}" / "checkpoint.pt")["env_steps"] for s in (0, 1)] == [1280, 1280]
    # asking for fewer steps than the checkpoints hold trains nothing: a clear error, not a
    # report of a checkpoint that is never written
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--algo", "dqn", "--steps", "960", "--num-envs", "8", "--resume", str(run)])
    assert exit_info.value.code == 2
    assert "already at 1280 env steps" in capsys.readouterr().err


def test_an_unparsable_option_value_is_argparses_usage_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--algo", "dqn", "--max-track-fraction", "lots", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert (
        "argument --max-track-fraction: expected a number or 'none', got 'lots'" in err.splitlines()[-1]
        and "Traceback" not in err
    )
