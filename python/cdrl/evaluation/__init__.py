"""Evaluation: run any policy for whole episodes on the vectorized env, with error bars.

``evaluate(policy, "case1", episodes=10, seed=0)`` runs ``episodes`` full episodes in one batch
(episode ``k`` is env ``k`` of a ``RadarVectorEnv`` seeded with ``seed``, i.e. random stream
``(seed, k)``; batches of more than ``num_envs`` episodes use ``seed + b`` for batch ``b``).
``evaluate_members(policies, ...)`` runs several policies (a method's seeds, or the baselines)
on the same episodes side by side in one vector env, one batched decision per slot for all of
them (``cdrl.policies.stack``). Episode 0 is the *recorded* episode: its per-slot time series are kept for plots. For the
case files (scripted targets) the episodes differ only in their detection and measurement
noise, so episode 0 is the frozen case episode and the others give confidence intervals.

Metrics per episode (docs/model.md §6, §8): mean utility per slot, mean weighted tracking cost
(m²), mean N_miss, mean executed budget fraction, its violation of Θmax and the fraction of
slots whose executed budget exceeds Θmax, λ mean/min/max, and the
track initiation time T_init (slots and seconds, averaged over confirmed true targets) with
the count of targets never confirmed. Aggregates carry 95 % Student-t confidence intervals.

Results save to a directory as ``result.json`` (metadata, per-episode metrics, aggregates)
and ``series.npz`` (time series); see ``docs/results-format.md``.

Four concerns, one module each: :mod:`~cdrl.evaluation.intervals` (confidence intervals),
:mod:`~cdrl.evaluation.runner` (running episodes, recording the series),
:mod:`~cdrl.evaluation.result` (the saved form) and :mod:`~cdrl.evaluation.sweep` (the δ sweep).
"""

from cdrl.evaluation.intervals import Interval, confidence_interval
from cdrl.evaluation.result import FORMAT_VERSION, PER_EPISODE_KEYS, EvaluationResult
from cdrl.evaluation.runner import TRUTH_EVERY, evaluate, evaluate_members
from cdrl.evaluation.sweep import SWEEP_METRICS, SweepResult, sweep

__all__ = [
    "FORMAT_VERSION",
    "PER_EPISODE_KEYS",
    "SWEEP_METRICS",
    "TRUTH_EVERY",
    "EvaluationResult",
    "Interval",
    "SweepResult",
    "confidence_interval",
    "evaluate",
    "evaluate_members",
    "sweep",
]
