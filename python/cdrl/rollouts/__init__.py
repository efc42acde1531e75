"""Rollout generation at simulator speed: :func:`collect` (arrays shaped ``(slots, num_envs,
...)``) and :func:`iter_collect` (the same in memory-bounded chunks), and :func:`episodes`
(whole episodes of a batch). Built-in policies run inside the Rust core with no Python between
slots; any :class:`cdrl.policies.Policy` runs through the vector env. Datasets on disk
(Parquet, Minari) are :mod:`cdrl.datasets`, one layer up: it names its policies by spec.
"""

from cdrl.rollouts.collect import FIELDS, Constant, RolloutBatch, Uniform, collect, core_outputs, iter_collect
from cdrl.rollouts.episodes import Episode, episodes

__all__ = [
    "FIELDS",
    "Constant",
    "Episode",
    "RolloutBatch",
    "Uniform",
    "collect",
    "core_outputs",
    "episodes",
    "iter_collect",
]
