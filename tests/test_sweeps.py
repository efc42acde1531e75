"""Seeds on Ray Tune (local instance): two seeds write their folders, and an interrupted sweep
resumes from the seeds' checkpoints."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cdrl.agents import checkpoint

pytest.importorskip("ray.tune")  # the optional extra; `make test` installs it


def _command(out: Path, *extra: str) -> list[str]:
    common = ["--algo", "dqn", "--seeds", "0-1", "--steps", "20000", "--num-envs", "8", "--eval-every", "2000", "--ray"]
    return [sys.executable, "-m", "cdrl", "train", *common, *extra]


@pytest.mark.slow
@pytest.mark.ray
def test_ray_seeds_write_their_folders_and_resume_after_an_interruption(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    env = os.environ | {"RAY_USAGE_STATS_ENABLED": "0"}
    first = subprocess.Popen(_command(out, "--out", str(out)), env=env, start_new_session=True)
    paths = [out / f"seed_{s}" / "checkpoint.pt" for s in (0, 1)]
    deadline = time.monotonic() + 240
    while not all(p.exists() for p in paths):
        assert first.poll() is None, "the sweep ended before it could be interrupted"
        assert time.monotonic() < deadline, "no checkpoints after 240 s"
        time.sleep(0.2)
    os.killpg(first.pid, signal.SIGKILL)  # the driver, Ray's local instance and its workers
    first.wait()
    interrupted = [checkpoint.load(p)["env_steps"] for p in paths]
    assert all(s < 20000 for s in interrupted), interrupted
    # A kill while Tune writes its experiment state can leave it empty (seen in CI): the seeds'
    # own checkpoints must be enough to resume.
    for state in (out / "tune").glob("experiment_state*.json"):
        state.write_text("")
    subprocess.run(_command(out, "--resume", str(out)), env=env, check=True, timeout=600)
    for p in paths:
        assert checkpoint.load(p)["env_steps"] == 20000
        steps = [int(line.split(",")[0]) for line in (p.parent / "log.csv").read_text().splitlines()[1:]]
        assert steps[0] == 2000 and steps[-1] == 20000 and steps == sorted(steps), steps  # continued, not restarted
    assert (out / "tune").is_dir()


@pytest.mark.slow
@pytest.mark.ray
def test_tune_searches_a_space_with_a_held_out_objective(tmp_path: Path) -> None:
    space = tmp_path / "space.toml"
    space.write_text('[search]\nnum_samples = 2\nseeds = "0-1"\nepisodes = 1\n[space.lr]\nloguniform = [1e-5, 1e-3]\n')
    out = tmp_path / "search"
    env = os.environ | {"RAY_USAGE_STATS_ENABLED": "0"}
    cmd = [sys.executable, "-m", "cdrl", "tune", "--algo", "dqn", "--space", str(space), "--steps", "1600", "--out", str(out)]
    done = subprocess.run(cmd, env=env, check=True, timeout=600, capture_output=True, text=True)
    assert "best: {'lr':" in done.stdout and "held-out utility IQM" in done.stdout
    assert len(list((out / "tune").glob("*/seed_1/checkpoint.pt"))) == 2  # two trials, two seeds each


def test_a_bad_search_space_is_a_clear_error(tmp_path: Path) -> None:
    from cdrl.agents.sweeps import load_space

    bad = tmp_path / "bad.toml"
    bad.write_text("[space.lr]\nnormal = [0, 1]\n")
    with pytest.raises(ValueError, match="needs exactly one of"):
        load_space(bad)
    bad.write_bytes(b"\xff\xfe")
    with pytest.raises(ValueError, match="not a readable TOML"):
        load_space(bad)
