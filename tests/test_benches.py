"""The training benchmark still runs every gradient trainer's recipe as it stands (it once built
its env from ``config.scenario`` alone and stopped on CDRL-SET's mixture): one row each at the
smallest size, its figures positive and its parts summing to the whole."""

import importlib.util
from pathlib import Path

import pytest
import torch

BENCHES = Path(__file__).resolve().parents[1] / "benches"


def _bench_train():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("bench_train", BENCHES / "bench_train.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("algo", ["ddpg", "dqn", "set-ddpg"])
def test_bench_train_times_each_trainers_recipe(algo: str) -> None:
    threads = torch.get_num_threads()
    try:
        row = _bench_train().bench(algo, members=1, steps=2, repeats=1, shapes=True)
    finally:
        torch.set_num_threads(threads)  # the benchmark sets the trainer's count
    assert row["env_steps_per_s"] > 0 and row["update_ms"] > 0
    assert row["alone_gflops"] > 0 and row["bare_env_steps_per_s"] > 0
    assert sum(row[f"{part} %"] for part in ("act", "env step", "store", "updates")) == pytest.approx(100.0)
    # The shape-by-shape table holds every matmul of the update once per distinct layout.
    lines = row["matmul_table"].splitlines()[2:]
    assert lines and sum(int(line.split(" | ")[2]) for line in lines) == row["matmuls"]
