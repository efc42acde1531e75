"""The command line's user errors: one line on stderr, exit status 2, before any work starts
and with nothing written (README: "a user error is one line on stderr and exit status 2")."""

import os
import warnings
from pathlib import Path
from typing import Any

import pytest

from cdrl import datasets, pretrained, scenarios
from cdrl.cli import main


def _tree(root: Path) -> list[Path]:
    """Everything under ``root``, hidden entries included (a staging folder left behind shows)."""
    return sorted(root.rglob("*"))


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """The one stderr line of ``cdrl argv``, which must exit with status 2 and no traceback."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2, argv
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


# Every command that writes, each with its --out left for the test to add (short options: a
# command that got past the check would still finish quickly).
WRITERS = {
    "evaluate": ["evaluate", "--policy", "ea", "--episodes", "1", "--slots", "20"],
    "sweep": ["sweep", "--episodes", "1", "--slots", "20"],
    "compare": ["compare", "--cases", "case1", "--episodes", "1", "--slots", "20", "--sweep-episodes", "0"],
    "train": ["train", "--algo", "dqn", "--steps", "960", "--num-envs", "8"],
    "reproduce": ["reproduce", "--episodes", "1", "--slots", "20", "--sweep-episodes", "0"],
    "rollouts": ["rollouts", "--policy", "ea", "--num-envs", "1"],
    "tune": ["tune", "--algo", "dqn", "--space", "space.toml", "--steps", "100"],
}


@pytest.mark.parametrize("command", list(WRITERS))
def test_an_output_path_under_a_file_is_refused_before_any_work(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    afile = tmp_path / "afile"
    afile.write_text("not a folder")
    before = _tree(tmp_path)
    for out in (afile / "sub", afile):
        err = _refused([*WRITERS[command], "--out", str(out)], capsys)
        assert f"cdrl {command}: error: --out {out}: {afile} is a file, not a folder" in err
    assert _tree(tmp_path) == before and afile.read_text() == "not a folder"


def test_an_unwritable_output_folder_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    if os.geteuid() == 0:
        # root writes anywhere: answer for the permission bits as everyone else meets them.
        real_access = os.access
        monkeypatch.setattr(os, "access", lambda p, mode: Path(p) != locked and real_access(p, mode))
    try:
        for command in ("evaluate", "train", "rollouts"):
            err = _refused([*WRITERS[command], "--out", str(locked / "run")], capsys)
            assert f"--out {locked / 'run'}: {locked} is not writable (permission denied)" in err
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o755)


def test_a_relative_minari_root_works(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # Minari joined a relative root twice (ds/cdrl/train/ea-v0/data/ds/cdrl/...) and left a
    # dataset of 0 episodes behind.
    minari = pytest.importorskip("minari")
    monkeypatch.chdir(tmp_path)
    argv = ["rollouts", "--policy", "ea", "--num-envs", "2", "--format", "minari", "--out", "ds"]
    main(argv)
    assert "dataset written to ds/cdrl/train/ea-v0" in capsys.readouterr().out
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "ds"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        assert minari.load_dataset("cdrl/train/ea-v0").total_episodes == 2
        assert list(minari.list_local_datasets()) == ["cdrl/train/ea-v0"]
    before = _tree(tmp_path)
    assert "Minari dataset 'cdrl/train/ea-v0' already exists under ds" in _refused(argv, capsys)
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("format", ["parquet", "minari"])
def test_a_dataset_that_fails_midway_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, format: str) -> None:
    if format == "minari":
        pytest.importorskip("minari")
    name = f"_write_{format}_shard"
    write_shard = getattr(datasets, name)

    def then_fail(*args: object) -> int:
        write_shard(*args)  # the shard is written (to the staging folder), then the disk is full
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(datasets, name, then_fail)
    kwargs: dict[str, Any] = {"num_envs": 2, "format": format, "progress": False, "time": {"episode_slots": 30}}
    with pytest.raises(OSError, match="No space left"):
        datasets.write_dataset(tmp_path / "new" / "ds", "ea", "case1", **kwargs)
    assert list(tmp_path.iterdir()) == []  # the folders made for it went too
    root = tmp_path / "kept"
    (root / "notes.txt").parent.mkdir()
    (root / "notes.txt").write_text("mine")
    with pytest.raises(OSError, match="No space left"):
        datasets.write_dataset(root, "ea", "case1", **kwargs)
    assert _tree(root) == [root / "notes.txt"]


def test_plot_reads_the_folders_sweep_and_evaluate_write(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    main([*WRITERS["sweep"], "--out", str(tmp_path / "sw")])
    (tmp_path / "sw" / "sweep_case1.png").unlink()
    main(["plot", str(tmp_path / "sw")])  # was: "no cdrl result under sw", exit 1
    assert (tmp_path / "sw" / "sweep_case1.png").stat().st_size > 1000
    for policy in ("ea", "oa"):
        main(["evaluate", "--policy", policy, "--episodes", "1", "--slots", "20", "--out", str(tmp_path / "ev")])
    main(["plot", str(tmp_path / "ev")])
    assert (tmp_path / "ev" / "figures" / "case1_comparison.png").exists()
    (tmp_path / "empty").mkdir()
    assert "no cdrl result, sweep or training run under" in _refused(["plot", str(tmp_path / "empty")], capsys)
    assert "no such file or folder" in _refused(["plot", str(tmp_path / "nothere")], capsys)
    assert list((tmp_path / "empty").iterdir()) == []


def test_a_policy_spec_gets_the_same_message_in_every_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    seeds = pretrained.seeds_of("ddpg")
    unshipped = f"ddpg:{max(seeds) + 1}"
    commands = {"evaluate": WRITERS["evaluate"], "rollouts": WRITERS["rollouts"]}
    said = {
        c: _refused([*argv, "--policy", unshipped, "--out", str(tmp_path)], capsys).split("error: ")[1]
        for c, argv in commands.items()
    }
    assert said["evaluate"] == said["rollouts"] == f"policy {unshipped!r}: shipped seeds of ddpg are {seeds}\n"
    for argv in commands.values():
        assert "unknown policy 'dpg' (did you mean 'ddpg'?)" in _refused(
            [*argv, "--policy", "dpg", "--out", str(tmp_path)], capsys
        )
        assert "unknown policy 'dpg:0' (did you mean 'ddpg:0'?)" in _refused(
            [*argv, "--policy", "dpg:0", "--out", str(tmp_path)], capsys
        )
    missing = str(tmp_path / "runs" / "nothere")
    err = _refused([*WRITERS["evaluate"], "--policy", missing, "--out", str(tmp_path)], capsys)
    assert f"policy {missing!r}: no such file or folder" in err and "unknown policy" not in err
    err = _refused([*WRITERS["rollouts"], "--policy", missing, "--out", str(tmp_path)], capsys)
    assert "not a path" in err
    assert list(tmp_path.iterdir()) == []
    # one shipped seed is a spec evaluate reads too, as rollouts does
    main([*WRITERS["evaluate"], "--policy", "ddpg:0", "--out", str(tmp_path)])
    assert (tmp_path / "case1_CDRL-DDPG_seed0" / "result.json").exists()


def test_train_refuses_an_existing_run_and_a_test_case(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    (run / "seed_7").mkdir(parents=True)
    (run / "seed_7" / "checkpoint.pt").write_text("an old seed")
    (run / "log.csv").write_text("env_steps,old\n1,2\n")
    before = _tree(tmp_path)
    err = _refused([*WRITERS["train"], "--out", str(run)], capsys)
    assert f"--out {run} already holds a run (log.csv, seed_7)" in err and "--overwrite" in err and "--resume" in err
    assert "give one of them" in _refused([*WRITERS["train"], "--resume", str(run), "--overwrite"], capsys)
    assert "no such folder" in _refused([*WRITERS["train"], "--resume", str(tmp_path / "nothere")], capsys)
    for case in ("case1", "CASE2", str(scenarios.path_of("case4")), "dense_20"):
        err = _refused([*WRITERS["train"], "--scenario", case, "--out", str(tmp_path / "new")], capsys)
        assert "is a test case, not a training scenario" in err and "--allow-test-scenario" in err
    # --allow-test-scenario passes that check (and meets the next: the run already there)
    err = _refused([*WRITERS["train"], "--scenario", "case1", "--allow-test-scenario", "--out", str(run)], capsys)
    assert "already holds a run" in err
    assert _tree(tmp_path) == before
    # --overwrite starts afresh: the old log and the old seed's folder are gone
    main([*WRITERS["train"], "--out", str(run), "--overwrite"])
    assert not (run / "seed_7").exists() and (run / "checkpoint.pt").exists()
    assert (run / "log.csv").read_text().startswith("env_steps,") and "old" not in (run / "log.csv").read_text()


def test_names_are_read_in_any_case_with_the_closest_name_for_a_typo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "unknown scenario 'cas1' (did you mean 'case1'?)" in _refused([*WRITERS["evaluate"], "--scenario", "cas1"], capsys)
    assert "unknown --algo 'dpg' (did you mean 'ddpg'?)" in _refused(["train", "--algo", "dpg", "--out", str(tmp_path)], capsys)
    assert "unknown case 'cse1' (did you mean 'case1'?)" in _refused(["compare", "--cases", "cse1"], capsys)
    # --algo DQN is dqn: the error is the next check's
    assert "total_steps must be a positive integer" in _refused(
        ["train", "--algo", "DQN", "--steps", "0", "--out", str(tmp_path)], capsys
    )
    main([*WRITERS["evaluate"], "--scenario", "Case1", "--out", str(tmp_path)])
    assert (tmp_path / "case1_EA" / "result.json").exists()


def test_a_run_that_ends_before_learning_starts_says_so_and_the_option_moves_the_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["train", "--algo", "dqn", "--steps", "960", "--num-envs", "8", "--eval-every", "960"]
    capsys.readouterr()
    main([*base, "--out", str(tmp_path / "early")])
    err = capsys.readouterr().err
    assert "warning: --steps 960 ends at or before learning starts (--learning-starts 5000)" in err
    main([*base, "--learning-starts", "480", "--out", str(tmp_path / "learns")])
    assert "warning" not in capsys.readouterr().err
    from cdrl.agents import checkpoint

    state = checkpoint.load(tmp_path / "learns" / "checkpoint.pt")
    assert state["config"]["learning_starts"] == 480 and state["updates"] > 0
