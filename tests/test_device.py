"""``--device`` (``cdrl.agents.device``): the gradient trainers' networks, optimizer state,
replay and updates on the CPU or a CUDA GPU, the radars on the CPU, one copy each way per
vector step; checkpoints on the CPU whatever the device. CI runs the CPU path; the tests marked
``cuda`` run where torch sees a GPU."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from torch import nn

import cdrl
from cdrl import agents, pretrained
from cdrl.agents import checkpoint, ddpg, device, dqn, precision, recipes, set_ddpg, training
from cdrl.agents.options import apply
from cdrl.agents.population import MemberGenerators, member_seeds
from cdrl.agents.training import VectorStep
from cdrl.cli import _DEFAULT, build_parser, main
from cdrl.envs import mixture

TINY = {"total_steps": 1024, "num_envs": 8, "learning_starts": 256, "eval_every": 512, "eval_episodes": 1, "eval_slots": 30}
#: The gradient trainers: module and config class, by ``--algo`` name.
TRAINERS: dict[str, tuple[Any, Any]] = {
    "ddpg": (ddpg, ddpg.DDPGConfig),
    "dqn": (dqn, dqn.DQNConfig),
    "set-ddpg": (set_ddpg, set_ddpg.SetDDPGConfig),
}
ALGORITHMS = {"ddpg": ddpg.DDPG, "dqn": dqn.DQN, "set-ddpg": set_ddpg.SetDDPG}
DEVICES = ["cpu", pytest.param("cuda", marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="torch sees no GPU"))]
cuda_only = pytest.mark.skipif(not torch.cuda.is_available(), reason="torch sees no GPU")


def _state(path: Path) -> Iterator[tuple[str, Any]]:
    """Every entry of a checkpoint (tensors and plain values, by path), its wall time left out."""

    def walk(x: Any, at: str) -> Iterator[tuple[str, Any]]:
        if isinstance(x, dict):
            for k, v in x.items():
                yield from walk(v, f"{at}/{k}")
        elif isinstance(x, (list, tuple)):
            for i, v in enumerate(x):
                yield from walk(v, f"{at}/{i}")
        else:
            yield at, x

    state = checkpoint.load(path)
    state.pop("wall_s")
    state["config"].pop("device")
    yield from walk(state, "")


def _log(path: Path) -> list[dict[str, str]]:
    with open(path.parent / "log.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


def _same_run(a: list[Path], b: list[Path]) -> None:
    """Two runs' checkpoints and logs are equal bit for bit (wall times aside)."""
    for pa, pb in zip(a, b, strict=True):
        sa, sb = dict(_state(pa)), dict(_state(pb))
        assert sa.keys() == sb.keys()
        for key, va in sa.items():
            vb = sb[key]
            if isinstance(va, torch.Tensor):
                assert va.dtype == vb.dtype and torch.equal(va, vb), key
            else:
                assert va == vb or (va != va and vb != vb), key  # NaN: a loss not logged yet
        assert _log(pa) == _log(pb)


def _placed(root: object) -> Iterator[tuple[str, torch.Tensor | torch.Generator]]:
    """Every tensor and generator an algorithm holds, by where it holds it."""
    seen: set[int] = set()
    todo: list[tuple[str, object]] = [("algo", root)]
    while todo:
        at, x = todo.pop()
        if id(x) in seen:
            continue
        seen.add(id(x))
        if isinstance(x, (torch.Tensor, torch.Generator)):
            yield at, x
        elif isinstance(x, nn.Module):
            todo += [(f"{at}.{n}", t) for n, t in (*x.named_parameters(), *x.named_buffers())]
        elif isinstance(x, dict):
            todo += [(f"{at}[{k!r}]", v) for k, v in x.items()]
        elif isinstance(x, (list, tuple)):
            todo += [(f"{at}[{i}]", v) for i, v in enumerate(x)]
        elif type(x).__module__.startswith("cdrl.") and hasattr(x, "__dict__"):
            todo += [(f"{at}.{k}", v) for k, v in vars(x).items()]


def test_device_is_a_train_option_of_every_gradient_trainer() -> None:
    made = agents.train_options()
    assert made["device"].defaults == dict.fromkeys(TRAINERS, "cpu")
    for algo, (_, config_class) in TRAINERS.items():
        args = build_parser().parse_args(["train", "--algo", algo, "--device", "cpu", "--steps", "512"])
        config = config_class()
        apply(config, algo, {n: getattr(args, n) for n in made if getattr(args, n) is not _DEFAULT}, made)
        assert config.device == "cpu" and config.total_steps == 512
        assert config == config_class(total_steps=512)  # "cpu" is the default


def test_an_unknown_device_is_refused_in_one_line(capsys, tmp_path) -> None:
    for _, config_class in TRAINERS.values():
        for bad in ("tpu", "gpu", "cuda0", "", 0):
            with pytest.raises(ValueError, match="device must be one of cpu, cuda"):
                config_class(device=bad).validate()
    with pytest.raises(SystemExit) as raised:
        main(["train", "--algo", "dqn", "--device", "tpu", "--steps", "256", "--out", str(tmp_path / "r")])
    assert raised.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err == "cdrl train: error: device must be one of cpu, cuda (or cuda:N), got 'tpu'"
    assert not (tmp_path / "r").exists()


def test_cuda_where_torch_sees_none_is_refused_in_one_line(monkeypatch: pytest.MonkeyPatch, capsys, tmp_path) -> None:
    if torch.cuda.is_available():  # this machine has one: as if it had none
        monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    for _, config_class in TRAINERS.values():
        for name in ("cuda", "cuda:0"):
            with pytest.raises(ValueError, match=f"^--device {name}: torch sees no CUDA device on this machine"):
                config_class(device=name).validate()
    with pytest.raises(SystemExit) as raised:
        main(["train", "--algo", "set-ddpg", "--device", "cuda", "--steps", "256", "--out", str(tmp_path / "r")])
    assert raised.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cdrl train: error: --device cuda: torch sees no CUDA device on this machine") and "\n" not in err
    assert not (tmp_path / "r").exists()


def test_bf16_on_a_gpu_asks_the_gpu_not_the_cpu(monkeypatch: pytest.MonkeyPatch) -> None:
    # On --device cuda the bf16 products are cuBLAS's: Ampere (8.0) or newer, whatever the CPU has.
    monkeypatch.setattr(precision, "cpu_flags", lambda: frozenset({"avx2"}))
    monkeypatch.setattr(precision, "native_cuda_bf16", lambda name: False)
    with pytest.raises(ValueError, match=r"^precision bf16 on --device cuda needs a GPU of compute capability 8\.0"):
        precision.check_precision("bf16", "cuda")
    monkeypatch.setattr(precision, "native_cuda_bf16", lambda name: True)
    precision.check_precision("bf16", "cuda")  # a CPU without bf16 does not matter there
    with pytest.raises(ValueError, match="AVX512_BF16 or AMX"):
        precision.check_precision("bf16", "cpu")
    precision.check_precision("fp32", "cuda")


def test_transfer_moves_arrays_in_one_copy_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    arrays = [
        rng.normal(size=(3, 5, 7)).astype(np.float32),
        rng.random((3, 5)) < 0.5,
        rng.normal(size=(4,)),
        rng.integers(-9, 9, (2, 3)),
        np.zeros((0, 3), np.float32),
        rng.random(13) < 0.5,
        rng.normal(size=(2, 2)).astype(np.float32)[:, ::-1],  # not contiguous
    ]
    for transfer in (device.Transfer("cpu", pack=True), *([device.Transfer("cuda")] if torch.cuda.is_available() else [])):
        assert transfer.pack
        moved = transfer.to_device(*arrays)
        for a, t in zip(arrays, moved, strict=True):
            assert t.device.type == transfer.device.type and t.shape == a.shape and t.dtype == torch.from_numpy(a.copy()).dtype
            back = transfer.to_host(t)
            assert back.dtype == a.dtype and np.array_equal(back, a)
    plain = device.Transfer("cpu")
    assert not plain.pack
    a = arrays[0]
    (t,) = plain.to_device(a)
    assert t.data_ptr() == a.ctypes.data  # on the CPU, no copy: the array's own memory
    assert plain.to_host(t).ctypes.data == a.ctypes.data


@pytest.mark.parametrize("algo", list(TRAINERS))
def test_device_cpu_trains_what_the_default_does_bit_for_bit_with_one_copy_each_way_per_step(
    algo: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    module, config_class = TRAINERS[algo]
    default = module.train(config_class(**TINY), tmp_path / "default", seeds=[0, 1], progress=False)
    # The same run with device "cpu" named, and through the GPU path's packed copies on the CPU,
    # counted: one copy to the device per stored step (and the first observation), one back per
    # chosen action, as many each way per slot of the held-out evaluations.
    copies = {"to_device": 0, "to_host": 0}
    init, to_device, to_host = device.Transfer.__init__, device.Transfer.to_device, device.Transfer.to_host

    def packing(self: device.Transfer, at: str | torch.device = "cpu", pack: bool | None = None) -> None:
        init(self, at, True)

    def counted(method: Any, name: str) -> Any:
        def call(self: device.Transfer, *args: Any) -> Any:
            copies[name] += 1
            return method(self, *args)

        return call

    monkeypatch.setattr(device.Transfer, "__init__", packing)
    monkeypatch.setattr(device.Transfer, "to_device", counted(to_device, "to_device"))
    monkeypatch.setattr(device.Transfer, "to_host", counted(to_host, "to_host"))
    named = module.train(config_class(**TINY, device="cpu"), tmp_path / "named", seeds=[0, 1], progress=False)
    _same_run(default, named)
    steps = TINY["total_steps"] // TINY["num_envs"]
    slots = TINY["total_steps"] // TINY["eval_every"] * TINY["eval_slots"]
    assert copies == {"to_device": 1 + steps + slots, "to_host": steps + slots}


@pytest.mark.parametrize("at", DEVICES)
@pytest.mark.parametrize("algo", list(TRAINERS))
def test_a_population_lives_on_its_device_and_its_checkpoint_on_the_cpu(algo: str, at: str, tmp_path: Path) -> None:
    module, config_class = TRAINERS[algo]
    config = config_class(**TINY, device=at, n_step=2) if algo != "set-ddpg" else config_class(**TINY, device=at)
    algorithm = ALGORITHMS[algo](config, [member_seeds(0), member_seeds(1)])
    env = training.training_env(config.scenario, 2 * config.num_envs, 2, algorithm.observation, algorithm.action_space)
    obs, _ = env.reset(seed=[0, 1])
    for step in range(40):
        actions = algorithm.act(obs, 10**9 if step > 20 else 0, env)
        assert isinstance(actions, np.ndarray)
        nxt, rewards, _, _, infos = env.step(actions)
        algorithm.store(VectorStep(obs, actions, rewards, nxt, infos, env))
        obs = nxt
        if step > 30:
            assert all(torch.isfinite(v).all() for v in algorithm.update().values())
    placed = dict(_placed(algorithm))
    assert any(isinstance(t, torch.Generator) for t in placed.values()) and len(placed) > 20
    assert {n: t.device.type for n, t in placed.items() if t.device.type != at} == {}
    # Its checkpoint holds CPU tensors (read without map_location) and loads on the CPU.
    [path] = module.train(config, tmp_path / "run", progress=False)
    body = path.read_bytes().partition(b"\n")[2]
    raw = torch.load(io.BytesIO(body), weights_only=True)
    tensors = [v for _, v in _state_of(raw)]
    assert tensors and all(t.device.type == "cpu" for t in tensors)
    policy = agents.load(path)
    spaces = {"observation": policy.observation, "action_space": getattr(policy, "action_space", "seconds")}
    eval_env = cdrl.RadarVectorEnv(2, mixture.shape_of(config.scenario), seed=3, **spaces)
    obs, _ = eval_env.reset(seed=3)
    for _ in range(5):
        obs, *_ = eval_env.step(policy.act(obs, eval_env))
    assert all(p.device.type == "cpu" for _, p in _placed(policy) if isinstance(p, torch.Tensor))


def _state_of(x: Any) -> Iterator[tuple[str, torch.Tensor]]:
    if isinstance(x, torch.Tensor):
        yield "", x
    elif isinstance(x, dict):
        for v in x.values():
            yield from _state_of(v)
    elif isinstance(x, (list, tuple)):
        for v in x:
            yield from _state_of(v)


def test_a_checkpoint_saves_cpu_tensors_as_they_are() -> None:
    t, u = torch.arange(3.0), torch.zeros(2)
    payload = {"a": t, "b": [u, (t, 1)], "c": "x"}
    out = checkpoint.on_cpu(payload)
    assert out["a"] is t and out["b"][0] is u and out["b"][1][0] is t and out["b"][1][1] == 1 and out["c"] == "x"


def test_a_generator_refuses_another_devices_state() -> None:
    generators = MemberGenerators([member_seeds(0)])
    generators.set_state(0, generators.get_state(0))
    with pytest.raises(ValueError, match="resume the run with the --device it was trained on"):
        generators.set_state(0, torch.zeros(16, dtype=torch.uint8))  # a CUDA (Philox) generator's size


def test_device_is_not_a_departure_from_a_recipe() -> None:
    for name, recipe in pretrained.AGENTS.items():
        if recipe.algo not in TRAINERS:
            continue
        trained = recipes.config(recipe).to_dict() | {"device": "cuda"}
        assert recipes.departures(recipe, trained) == [], name
        assert "--device cuda" in recipes.command(recipe, name, "0-4", trained)
        # precision changes the arithmetic: another recipe.
        assert recipes.departures(recipe, trained | {"precision": "bf16"}) == ["precision"]


@cuda_only
@pytest.mark.parametrize("algo", list(TRAINERS))
def test_a_cuda_population_trains_finite_and_ships_a_cpu_checkpoint(algo: str, tmp_path: Path) -> None:
    module, config_class = TRAINERS[algo]
    paths = module.train(config_class(**TINY, device="cuda"), tmp_path / "run", seeds=[0, 1], progress=False)
    for path in paths:
        state = checkpoint.load(path)
        assert state["config"]["device"] == "cuda" and state["updates"] > 0
        assert all(t.device.type == "cpu" for _, t in _state_of(state))
        for row in _log(path)[1:]:
            assert all(math.isfinite(float(v)) for k, v in row.items() if k.startswith(("losses/", "eval_"))), row
        policy = agents.load(path)
        spaces = {"observation": policy.observation, "action_space": getattr(policy, "action_space", "seconds")}
        env = cdrl.RadarVectorEnv(2, mixture.shape_of(config_class().scenario), seed=1, **spaces)
        obs, _ = env.reset(seed=1)
        for _ in range(5):
            actions = policy.act(obs, env)
            assert np.isfinite(actions).all()
            obs, *_ = env.step(actions)
    # A CUDA run resumes on CUDA only (its generators are CUDA's).
    with pytest.raises(ValueError, match="resume the run with the --device it was trained on"):
        module.train(config_class(**{**TINY, "total_steps": 1536}), tmp_path / "run", seeds=[0, 1], resume=True, progress=False)
    resumed = module.train(
        config_class(**{**TINY, "total_steps": 1536}, device="cuda"), tmp_path / "run", seeds=[0, 1], resume=True, progress=False
    )
    assert checkpoint.load(resumed[0])["env_steps"] == 1536
