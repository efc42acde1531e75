"""CDRL-DDPG's trainer against stable-baselines3's DDPG, side by side in one run on one host.

    python benches/bench_vs_sb3.py [--steps 40000] [--random 5000] [--seeds 5] [--precisions fp32 bf16] [--compile]

Both learn on the train scenario from 16 envs with the same update-to-data ratio (one update of
a batch of 256 per vector step of 16 envs), the same networks (actor 256-128, critic 100-100),
γ = 0.9, ``--random`` env steps before the first update, torch on ``--threads`` threads (0:
each library's own choice, torch's default for SB3, one thread per population of fewer than
four for cdrl), and no evaluation during training. SB3 runs on ``RadarSB3VecEnv(16)`` (``train_freq=1`` vector step,
``gradient_steps=1``); cdrl runs ``cdrl.agents.ddpg.train`` with the default recipe's update
(slot relabelling, the budget and saturation penalties), so cdrl does more per update, not
less. One seed: one run each. ``--seeds`` seeds: cdrl trains them as one population (its
networks batched), SB3 one run after another, as a user of SB3 would. Prints env-steps/s of
the whole run (the random phase included) and the ratios, for ``docs/benchmarks.md``; every
``--precisions`` mode of cdrl (bf16 where the CPU has it natively, ``agents.precision``) against
the same SB3 runs, in the same run; with ``--compile`` each of them also with ``--compile``
(``agents.compilation``), its compile counted in its time (the first run of a process compiles;
a later one of the same shapes finds inductor's kernels cached on disk).
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import tempfile
import time

import torch

from cdrl.agents.compilation import check_compile
from cdrl.agents.precision import check_precision


def sb3_run(steps: int, random_steps: int, seed: int) -> float:
    """Seconds of one SB3 DDPG run."""
    from stable_baselines3 import DDPG

    from cdrl.envs.sb3 import RadarSB3VecEnv

    env = RadarSB3VecEnv(16, "train", seed=seed)
    model = DDPG(
        "MlpPolicy",
        env,
        learning_rate=2e-4,
        buffer_size=steps,
        learning_starts=random_steps,
        batch_size=256,
        tau=0.01,
        gamma=0.9,
        train_freq=(1, "step"),
        gradient_steps=1,
        policy_kwargs={"net_arch": {"pi": [256, 128], "qf": [100, 100]}},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return time.perf_counter() - start


def cdrl_run(
    steps: int, random_steps: int, seeds: list[int], threads: int, precision: str = "fp32", compile: bool = False
) -> float:
    """Seconds of one cdrl training of ``seeds`` (one population) at ``precision``, compiled or not."""
    from cdrl.agents import ddpg

    config = dataclasses.replace(
        ddpg.DDPGConfig(),
        total_steps=steps,
        learning_starts=random_steps,
        num_envs=16,
        updates_per_step=1,
        batch_size=256,
        eval_every=steps,  # one log row and checkpoint, at the end
        eval_episodes=1,
        eval_slots=10,
        torch_threads=threads,
        precision=precision,
        compile=compile,
    )
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        ddpg.train(config, out, seeds=seeds, progress=False)
        return time.perf_counter() - start


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=40_000, help="env steps per seed")
    p.add_argument("--random", type=int, default=5_000, help="env steps of random actions before learning")
    p.add_argument("--seeds", type=int, default=5, help="seeds of the population row")
    p.add_argument("--threads", type=int, default=1, help="torch threads (0: each library's default)")
    p.add_argument("--precisions", nargs="+", default=["fp32"], help="cdrl's modes (fp32, bf16), each against SB3")
    p.add_argument("--compile", action="store_true", help="also each precision with cdrl's --compile")
    args = p.parse_args()
    for precision in args.precisions:
        check_precision(precision)
    check_compile(args.compile)
    modes = [(p, c) for p in args.precisions for c in ((False, True) if args.compile else (False,))]
    default_threads = torch.get_num_threads()
    print(f"{platform.processor() or platform.machine()}, torch {torch.__version__}, {args.steps} env steps per seed")
    rows = []
    for label, seeds in (("one seed", [0]), (f"{args.seeds} seeds", list(range(args.seeds)))):
        total = args.steps * len(seeds)
        ours = {f"{p}{', compiled' if c else ''}": cdrl_run(args.steps, args.random, seeds, args.threads, p, c) for p, c in modes}
        torch.set_num_threads(args.threads or default_threads)
        theirs = sum(sb3_run(args.steps, args.random, s) for s in seeds)
        for mode, seconds in ours.items():
            rows.append((label, mode, total / seconds, total / theirs))
        print(f"{label}: cdrl {', '.join(f'{p} {t:.1f} s' for p, t in ours.items())}, SB3 {theirs:.1f} s", flush=True)
    print("| run | cdrl mode | cdrl-DDPG (env-steps/s) | SB3 DDPG (env-steps/s) | ratio |")
    print("|---|---|---|---|---|")
    for label, mode, ours_rate, theirs_rate in rows:
        print(f"| {label} | {mode} | {ours_rate:,.0f} | {theirs_rate:,.0f} | {ours_rate / theirs_rate:.2f}× |")


if __name__ == "__main__":
    main()
