"""The one loop that runs a policy through a vector env, and the per-slot metrics it averages.

Every Python caller that steps a policy slot by slot goes through :func:`run`: the evaluation
(:mod:`cdrl.evaluation.runner`), the trainers' held-out check
(:func:`cdrl.agents.training.held_out_evaluation`), CEM-OA's rule search
(:func:`cdrl.agents.cem_oa.run_rules`) and :func:`cdrl.rollouts.collect` for a policy the core
cannot run itself. What each caller keeps from a slot is an observer, called with the slot's
:class:`Step`; :class:`MetricSums` is the one that averages :data:`SLOT_METRICS`. The training
loop (:class:`cdrl.agents.training.TrainingRun`) interleaves storing and learning with the
steps and keeps its own loop, but sums the same metrics.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from cdrl.envs.vector import RadarVectorEnv

#: The per-slot step infos that evaluation and training average over slots, in this order:
#: utility U_t, weighted tracking cost Σ w c (m²), missed targets, executed budget Σ τ / T0
#: and the multiplier λ_t that priced the reward.
SLOT_METRICS = ("utility", "tracking_cost", "n_miss", "budget_fraction", "lagrange_multiplier")
#: The name a metric is reported under where it differs from the step info's (a mean of λ_t
#: over the slots is a summary of the multiplier, not its value).
REPORTED_NAMES = {"lagrange_multiplier": "lambda_mean"}


def reported(metric: str) -> str:
    """The name results and logs give ``metric``'s mean over slots."""
    return REPORTED_NAMES.get(metric, metric)


@dataclass(frozen=True)
class Step:
    """Slot ``t`` of a run: the actions sent and what :meth:`RadarVectorEnv.step` returned."""

    t: int
    actions: np.ndarray
    observations: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: dict[str, np.ndarray]


class Observer(Protocol):
    """Called after every slot with that slot's :class:`Step` and the env."""

    def __call__(self, step: Step, env: RadarVectorEnv) -> None: ...


Act = Callable[[np.ndarray, RadarVectorEnv], Any]


def run(
    act: Act,
    env: RadarVectorEnv,
    obs: np.ndarray,
    slots: int,
    observers: Sequence[Observer] = (),
    before: Callable[[int, RadarVectorEnv], None] | None = None,
) -> np.ndarray:
    """Steps ``env`` ``slots`` times from observation ``obs`` with the actions ``act(obs, env)``
    returns (a policy's ``act``, a trainer's ``greedy``), calling each observer after every step
    and ``before(t, env)`` before slot ``t``'s decision (e.g. to read the truth the decision will
    face). Returns the last observation."""
    for t in range(slots):
        if before is not None:
            before(t, env)
        actions = np.asarray(act(obs, env))
        obs, rewards, terminations, truncations, infos = env.step(actions)
        step = Step(t, actions, obs, rewards, terminations, truncations, infos)
        for observe in observers:
            observe(step, env)
    return obs


class MetricSums:
    """Per-env sums of ``metrics`` (default :data:`SLOT_METRICS`) over the slots observed.

    ``reduce`` maps each slot's per-env values before they are summed (e.g. to per-member means
    of a population's envs), so that the sum runs in the order its caller's numbers were made."""

    def __init__(
        self,
        envs: int,
        metrics: Sequence[str] = SLOT_METRICS,
        reduce: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.reduce = reduce
        width = envs if reduce is None else len(reduce(np.zeros(envs)))
        self.sums = {m: np.zeros(width) for m in metrics}
        self.slots = 0

    def __call__(self, step: Step, env: RadarVectorEnv) -> None:
        for m, total in self.sums.items():
            total += step.infos[m] if self.reduce is None else self.reduce(step.infos[m])
        self.slots += 1

    def means(self) -> dict[str, np.ndarray]:
        """Each metric's mean over the slots observed, under its step-info name."""
        return {m: v / self.slots for m, v in self.sums.items()}


class Stacked:
    """Keeps every slot's actions and step outputs, for :func:`cdrl.rollouts.collect`."""

    def __init__(self) -> None:
        self.steps: list[Step] = []

    def __call__(self, step: Step, env: RadarVectorEnv) -> None:
        self.steps.append(step)

    def arrays(self, infos: Sequence[str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The actions ``(slots, M, …)`` and the step outputs (observations, rewards,
        terminations, truncations and the named infos), each stacked over the slots."""
        s = self.steps
        out = {
            "observations": np.stack([x.observations for x in s]),
            "rewards": np.stack([x.rewards for x in s]),
            "terminations": np.stack([x.terminations for x in s]),
            "truncations": np.stack([x.truncations for x in s]),
        }
        out |= {k: np.stack([x.infos[k] for x in s]) for k in infos}
        return np.stack([x.actions for x in s]), out
