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
    common = ["--algo", "dqn", "--seeds", "0-1", "--steps", "60000", "--num-envs", "8", "--eval-every", "5000", "--ray"]
    return [sys.executable, "-m", "cdrl", "train", *common, *extra]


@pytest.mark.slow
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
    assert all(s < 60000 for s in interrupted), interrupted
    subprocess.run(_command(out, "--resume", str(out)), env=env, check=True, timeout=600)
    for p in paths:
        assert checkpoint.load(p)["env_steps"] == 60000
        steps = [int(line.split(",")[0]) for line in (p.parent / "log.csv").read_text().splitlines()[1:]]
        assert steps[0] == 5000 and steps[-1] == 60000 and steps == sorted(steps), steps  # continued, not restarted
    assert (out / "tune").is_dir()
