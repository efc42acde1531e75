"""The wheel installs and runs without Rust: ``maturin build --release`` gives an abi3 wheel, which
is installed into a fresh virtual environment and run there from a ``PATH`` without ``cargo``,
outside the source tree.

The fresh environment borrows the third-party packages (torch, gymnasium, ...) of the one running
the tests through a ``.pth`` line, so the test does not download them again: Python appends that
folder to ``sys.path`` after the venv's own ``site-packages`` and does not run its ``.pth`` files,
so the source tree's editable install is not visible and ``import cdrl`` must find the wheel.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MATURIN = Path(sys.executable).parent / "maturin"

QUICK_START = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    import cdrl
    from cdrl import agents, pretrained

    assert Path(cdrl.__file__).resolve().is_relative_to(Path(sys.prefix).resolve()), cdrl.__file__
    env = cdrl.RadarVectorEnv(64, scenario="train", seed=0)
    obs, info = env.reset(seed=0)
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(env.baseline_actions("oa", track_fraction=0.9))
    assert obs.shape == (64, 11) and info["utility"].shape == (64,)

    from stable_baselines3 import DDPG
    from cdrl.envs.sb3 import RadarSB3VecEnv

    model = DDPG("MlpPolicy", RadarSB3VecEnv(8, scenario="train", seed=0), learning_starts=200, verbose=0)
    model.learn(total_timesteps=400)
    for name in pretrained.AGENTS:
        assert len(agents.load_seeds(name)) >= 5, name
    print("quick start ok", cdrl.__version__)
    """
)


@pytest.mark.slow
@pytest.mark.skipif(not MATURIN.exists(), reason="maturin is a dev dependency")
def test_the_wheel_installs_and_runs_without_rust(tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    subprocess.run([str(MATURIN), "build", "--release", "--quiet", "--out", str(wheels)], cwd=ROOT, check=True)
    (wheel,) = wheels.glob("cdrl-*.whl")
    assert "abi3" in wheel.name
    names = zipfile.ZipFile(wheel).namelist()
    assert any(n.startswith("cdrl/_core") for n in names)
    assert any(n.startswith("cdrl/pretrained/ddpg/seed_0.pt") for n in names)
    assert any(n.startswith("cdrl/scenarios/case1.toml") for n in names)
    assert not any(n.startswith("experiments/") for n in names)  # beside the library, not in it

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--quiet", str(wheel)], check=True
    )
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    (site / "borrowed_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")

    path = os.pathsep.join([str(venv / "bin"), "/usr/bin", "/bin"])
    assert shutil.which("cargo", path=path) is None and shutil.which("rustc", path=path) is None
    # A bare environment, but SB3's logs where the suite keeps them (tests/conftest.py).
    env = {"PATH": path, "HOME": str(tmp_path), "MPLBACKEND": "Agg", "SB3_LOGDIR": os.environ["SB3_LOGDIR"]}
    out = subprocess.run([str(python), "-c", QUICK_START], cwd=tmp_path, env=env, check=True, capture_output=True, text=True)
    assert "quick start ok" in out.stdout
    version = subprocess.run(
        [str(venv / "bin" / "cdrl"), "--version"], cwd=tmp_path, env=env, check=True, capture_output=True, text=True
    )
    assert version.stdout.strip().startswith("cdrl ")
