"""Training throughput: env-steps/s of each trainer, single seed and population, with the
time of one vector step broken down into acting, the env step, storing and the updates,
measured in one run beside the bare env's rate at the same batch size, and the distance of the
update to the host's matmul rate: the matmuls of one update are recorded (their shapes,
strides and dtypes), their FLOPs counted, and the same matmuls replayed alone on fresh tensors,
so that "update GFLOP/s" (the update's matmul FLOPs over its whole time) stands beside "the
same matmuls alone" (the host's rate for exactly those shapes) and their ratio is the share of
the update the matmuls could fill at the host's rate.

    python benches/bench_train.py [--members 1 10] [--steps 300] [--algos ddpg dqn] [--precisions fp32 bf16]
        [--devices cpu cuda] [--compile] [--profile] [--matmuls]

Each configuration runs its trainer's default config (``num_envs`` envs per member,
``updates_per_step`` updates per vector step, the default batch) sampling from a full replay
buffer of the default capacity, with torch's thread count as the trainer picks it. Medians of
``--repeats`` timings. The figures go to ``docs/benchmarks.md`` with the command.

``--compile`` adds, after each CDRL-DDPG and CDRL-DQL row, the same with ``--compile``
(``agents.compilation``), timed after its first update (which compiles, and whose seconds the
last column reports for every row).

``--matmuls`` prints, after the table, every eager row's matmuls shape by shape, each timed
alone (:func:`matmul_table`): which of them keeps the update from the host's rate.

``--devices cuda`` times the trainers with ``--device cuda`` (``agents.device``: the radars on
the CPU, the networks, replay and updates on the GPU), waiting for the GPU at the end of each
timed part so that its time is the part's; it is skipped, with a line saying so, where torch
sees no GPU. The profile (``--profile``) is of the CPU side only.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from typing import Any

import numpy as np
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from cdrl.agents import ddpg, dqn, set_ddpg
from cdrl.agents.device import DEVICES
from cdrl.agents.population import member_seeds
from cdrl.agents.precision import PRECISIONS
from cdrl.agents.training import VectorStep, training_env

_MATMULS = {
    torch.ops.aten.mm.default,
    torch.ops.aten.bmm.default,
    torch.ops.aten.addmm.default,
    torch.ops.aten.baddbmm.default,
}


#: One matmul operand as recorded: shape, strides, dtype.
Layout = tuple[tuple[int, ...], tuple[int, ...], torch.dtype]


class _RecordMatmuls(TorchDispatchMode):
    """Records every matmul-family call (the op and its tensor arguments' layouts)."""

    def __init__(self) -> None:
        super().__init__()
        self.calls: list[tuple[object, list[Layout]]] = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # type: ignore[no-untyped-def]
        if func in _MATMULS:
            self.calls.append((func, [(tuple(a.shape), tuple(a.stride()), a.dtype) for a in args if isinstance(a, torch.Tensor)]))
        return func(*args, **(kwargs or {}))


def _flops(func: object, layouts: list[Layout]) -> int:
    """2·m·n·k (times the batch) of one recorded matmul."""
    a, b = (layouts[1], layouts[2]) if func in (torch.ops.aten.addmm.default, torch.ops.aten.baddbmm.default) else layouts[:2]
    (*batch, m, k), n = a[0], b[0][-1]
    return 2 * int(np.prod(batch or [1])) * m * k * n


def _fresh(shape: tuple[int, ...], stride: tuple[int, ...], dtype: torch.dtype, at: torch.device) -> torch.Tensor:
    """A random tensor on ``at`` laid out as recorded (a broadcast bias's zero strides included)."""
    size = 1 + sum((n - 1) * st for n, st in zip(shape, stride, strict=True))
    return torch.randn(size, device=at).to(dtype).as_strided(shape, stride)


def _sync(at: torch.device) -> None:
    """Waits for the work queued on ``at`` (a GPU runs its kernels after the calls that queue them return)."""
    if at.type == "cuda":
        torch.cuda.synchronize(at)


def _record(agent: object) -> tuple[torch.device, list[tuple[object, list[Layout]]]]:
    """The device of ``agent``'s update and the matmuls one update runs (op, operand layouts)."""
    with _RecordMatmuls() as rec:
        agent.update()  # type: ignore[attr-defined]
    return agent.transfer.device, rec.calls  # type: ignore[attr-defined]


def _median_seconds(at: torch.device, calls: list[tuple[object, list[torch.Tensor]]], repeats: int, rounds: int = 1) -> float:
    """The median over ``repeats`` timings of the seconds one pass over ``calls`` takes, each
    timing ``rounds`` passes in a row (a single short kernel is timed over several calls)."""
    times = []
    for _ in range(repeats):
        _sync(at)
        start = time.perf_counter()
        for _ in range(rounds):
            for f, args in calls:
                f(*args)  # type: ignore[operator]
        _sync(at)
        times.append((time.perf_counter() - start) / rounds)
    return statistics.median(times)


def matmul_rate(agent: object, repeats: int = 50) -> tuple[float, float, int]:
    """One update's matmul FLOPs and the seconds the same matmuls take alone (median of
    ``repeats`` replays on fresh tensors of the recorded shapes, strides and dtypes), and how
    many matmuls an update runs."""
    at, calls = _record(agent)
    tensors = [(f, [_fresh(sh, st, dt, at) for sh, st, dt in lay]) for f, lay in calls]
    flops = sum(_flops(f, lay) for f, lay in calls)
    return flops, _median_seconds(at, tensors, repeats), len(calls)


def matmul_table(agent: object, repeats: int = 15, calls: int = 20) -> str:
    """Each distinct matmul of one update (op, operand shapes, strides and dtypes; strides not
    shown) replayed alone on fresh tensors: calls per update, µs per call (median of
    ``repeats`` timings of ``calls`` calls in a row) and its GFLOP/s, and its share of the
    matmuls' time alone, as a markdown table, costliest first. What the "matmuls alone" column
    sums, shape by shape, so that a slow kernel (a narrow layer) reads from the table."""
    at, recorded = _record(agent)
    counts: dict[tuple, int] = {}
    for f, lay in recorded:
        counts[(f, tuple(lay))] = counts.get((f, tuple(lay)), 0) + 1
    rows = []
    for (f, lay), count in counts.items():
        args = [_fresh(sh, st, dt, at) for sh, st, dt in lay]
        per_call = _median_seconds(at, [(f, args)], repeats, calls)
        rows.append((count * per_call, f, lay, count, per_call, _flops(f, list(lay))))
    rows.sort(key=lambda r: r[0], reverse=True)
    total = sum(r[0] for r in rows)
    out = ["| op | operands (shape, dtype) | calls per update | µs per call | GFLOP/s | share |", "|---|---|---|---|---|---|"]
    for spent, f, lay, count, per_call, flops in rows:
        operands = " · ".join(f"{'×'.join(map(str, sh))} {str(dt).removeprefix('torch.')}" for sh, _, dt in lay)
        name = str(f).removeprefix("aten.").removesuffix(".default")
        rate = flops / per_call / 1e9
        out.append(f"| `{name}` | {operands} | {count} | {per_call * 1e6:.1f} | {rate:.1f} | {spent / total:.0%} |")
    return "\n".join(out)


def profile_update(agent: object, updates: int = 200, top: int = 12) -> str:
    """Where one update's time goes: torch's profiler over ``updates`` updates, the ``top`` ops
    by their own CPU time, as a markdown table (op, calls per update, µs per update, share)."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(updates):
            agent.update()  # type: ignore[attr-defined]
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in events)
    rows = ["| op | calls per update | µs per update | share |", "|---|---|---|---|"]
    for e in events[:top]:
        own = e.self_cpu_time_total
        rows.append(f"| `{e.key}` | {e.count / updates:.1f} | {own / updates:.1f} | {own / total:.0%} |")
    return "\n".join(rows)


#: The trainers whose update ``--compile`` compiles (``agents.compilation``).
COMPILED = ("ddpg", "dqn")
#: The gradient trainers benchmarked: config class and algorithm, by ``--algo`` name.
TRAINERS: dict[str, tuple[Any, Any]] = {
    "ddpg": (ddpg.DDPGConfig, ddpg.DDPG),
    "dqn": (dqn.DQNConfig, dqn.DQN),
    "set-ddpg": (set_ddpg.SetDDPGConfig, set_ddpg.SetDDPG),
}


def bench(
    algo: str,
    members: int,
    steps: int,
    repeats: int,
    precision: str = "fp32",
    profile: bool = False,
    device: str = "cpu",
    compile: bool = False,
    matmuls_of: dict[tuple, tuple[float, float, int]] | None = None,
    shapes: bool = False,
) -> dict[str, Any]:
    """One row. A compiled update (``compile``) is timed after its compile (reported apart) and
    its matmuls are the eager update's of the same configuration, read from ``matmuls_of``
    (which every eager row fills): recording them would run the compiled code eagerly."""
    config_class, algorithm = TRAINERS[algo]
    config = config_class(precision=precision, device=device, **({"compile": True} if compile else {}))
    config.validate()
    seeds = [member_seeds(s) for s in range(members)]
    torch.set_num_threads(1 if members < 4 else 2)
    agent = algorithm(config, seeds)
    at = agent.transfer.device
    # The trainer's own env (a mixture for CDRL-SET's recipe), as the training loop builds it.
    env = training_env(config.scenario, members * config.num_envs, members, agent.observation, agent.action_space)
    obs, _ = env.reset(seed=[m.env for m in seeds])
    for _ in range(400):  # fill the replay buffers past a batch
        a = agent.act(obs, 0, env)
        nxt, r, _, _, info = env.step(a)
        agent.store(VectorStep(obs, a, r, nxt, info, env))
        obs = nxt
    # Sample from a full buffer, as late in training: random rows of a buffer of hundreds of MB
    # miss the caches, which a nearly empty one would hide. Writing materialises every page. The
    # rows are the transitions just stored, repeated: a buffer of zeros timed the compiled bf16
    # update of five members slower than the eager one, real rows faster (docs/benchmarks.md,
    # 2026-12-25).
    stored = max(1, int(agent.replay.size.min()))
    for t in agent.replay.data.values():
        reps = -(-t.shape[1] // stored)
        t.copy_(t[:, :stored].repeat(1, reps, *([1] * (t.dim() - 2)))[:, : t.shape[1]])
    agent.replay.size.fill_(agent.replay.capacity)
    start = time.perf_counter()
    agent.update()  # a compiled update compiles here
    _sync(at)
    first_update_s = time.perf_counter() - start
    for _ in range(3):
        agent.update()
    parts: dict[str, list[float]] = {"act": [], "env step": [], "store": [], "updates": []}
    for _ in range(repeats):
        t = dict.fromkeys(parts, 0.0)
        for _ in range(steps):
            t0 = time.perf_counter()
            a = agent.act(obs, 10**12, env)
            t1 = time.perf_counter()
            nxt, r, _, _, info = env.step(a)
            t2 = time.perf_counter()
            agent.store(VectorStep(obs, a, r, nxt, info, env))
            _sync(at)
            t3 = time.perf_counter()
            for _ in range(config.updates_per_step):
                agent.update()
            _sync(at)
            t4 = time.perf_counter()
            obs = nxt
            t["act"] += t1 - t0
            t["env step"] += t2 - t1
            t["store"] += t3 - t2
            t["updates"] += t4 - t3
        for k, v in t.items():
            parts[k].append(v / steps)
    per_step = {k: statistics.median(v) for k, v in parts.items()}
    key = (algo, members, precision, device)
    if compile:
        flops, alone_s, matmuls = (matmuls_of or {})[key]
    else:
        flops, alone_s, matmuls = matmul_rate(agent)
        if matmuls_of is not None:
            matmuls_of[key] = (flops, alone_s, matmuls)
    profiled = profile_update(agent) if profile else ""
    # A compiled update's matmuls are the eager one's: its table would repeat the eager row's.
    by_shape = matmul_table(agent) if shapes and not compile else ""
    total = sum(per_step.values())
    bare = training_env(config.scenario, members * config.num_envs, members, agent.observation, agent.action_space)
    bare.reset(seed=0)
    rng = np.random.default_rng(0)
    shape = (bare.num_envs, bare.scenario.max_tracks)  # one dwell (s) or level per track slot
    # Random dwells as in benches/bench_vec_env.py: uniform on [0, 0.5] s, or levels 0-2.
    draws = [rng.integers(0, 3, shape) if agent.observation == "per_target" else rng.uniform(0, 0.5, shape) for _ in range(16)]
    start = time.perf_counter()
    for i in range(steps):
        bare.step(draws[i % 16])
    bare_rate = members * config.num_envs * steps / (time.perf_counter() - start)
    return {
        "envs": members * config.num_envs,
        "env_steps_per_s": members * config.num_envs / total,
        "per_member_env_steps_per_s": config.num_envs / total,
        "update_ms": per_step["updates"] / config.updates_per_step * 1e3,
        **{f"{k} %": 100 * v / total for k, v in per_step.items()},
        "bare_env_steps_per_s": bare_rate,
        "update_gflops": flops / (per_step["updates"] / config.updates_per_step) / 1e9,
        "alone_gflops": flops / alone_s / 1e9,
        "matmuls": matmuls,
        "first_update_s": first_update_s,
        "profile": profiled,
        "matmul_table": by_shape,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--members", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--steps", type=int, default=300, help="vector steps per timing")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--algos", nargs="+", choices=tuple(TRAINERS), default=["ddpg", "dqn"])
    parser.add_argument(
        "--precisions", nargs="+", choices=PRECISIONS, default=["fp32"], help="bf16: where the CPU has native bf16"
    )
    parser.add_argument("--profile", action="store_true", help="also print where each update's time goes (torch's profiler)")
    parser.add_argument(
        "--matmuls", action="store_true", help="also print each eager update's matmuls shape by shape, each timed alone"
    )
    parser.add_argument(
        "--compile", action="store_true", help="also time each ddpg and dqn row with --compile (after its compile)"
    )
    parser.add_argument(
        "--devices",
        nargs="+",
        choices=DEVICES,
        default=["cpu"],
        help="cuda: the networks on the GPU (skipped where none is seen)",
    )
    args = parser.parse_args()
    devices = list(args.devices)
    if "cuda" in devices and not torch.cuda.is_available():
        print("--devices cuda skipped: torch sees no CUDA device on this machine\n")
        devices.remove("cuda")
    print(
        "| trainer | precision | compiled | device | members K | envs | env-steps/s (all members) | per member | one update (ms) "
        "| act | env step | store | updates | bare env, same batch (env-steps/s) "
        "| update GFLOP/s | the same matmuls alone (GFLOP/s) | share | first update (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    matmuls_of: dict[tuple, tuple[float, float, int]] = {}
    profiles: list[tuple[str, str]] = []
    tables: list[tuple[str, str]] = []
    compiles = (False, True) if args.compile else (False,)
    for algo in args.algos:
        for k, precision, device in itertools.product(args.members, args.precisions, devices):
            for compile in compiles if algo in COMPILED else (False,):
                r = bench(algo, k, args.steps, args.repeats, precision, args.profile, device, compile, matmuls_of, args.matmuls)
                compiled = "yes" if compile else "no"
                print(
                    f"| {algo} | {precision} | {compiled} | {device} | {k} | {r['envs']:.0f} | "
                    f"{r['env_steps_per_s']:,.0f} | {r['per_member_env_steps_per_s']:,.0f} | "
                    f"{r['update_ms']:.2f} | {r['act %']:.1f} % | {r['env step %']:.1f} % | {r['store %']:.1f} % | "
                    f"{r['updates %']:.1f} % | {r['bare_env_steps_per_s']:,.0f} | "
                    f"{r['update_gflops']:.1f} | {r['alone_gflops']:.1f} | {r['update_gflops'] / r['alone_gflops']:.0%} | "
                    f"{r['first_update_s']:.2f} |",
                    flush=True,
                )
                title = f"{algo}, {precision}, compiled {compiled}, {device}, K = {k}: {r['matmuls']} matmuls per update"
                profiles.append((title, r["profile"]))
                if r["matmul_table"]:
                    tables.append((f"{title}, each alone", r["matmul_table"]))
    for title, table in (profiles if args.profile else []) + tables:
        print(f"\n{title}\n\n{table}")


if __name__ == "__main__":
    main()
