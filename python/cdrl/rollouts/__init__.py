"""Rollout generation at simulator speed: :func:`collect` (arrays shaped ``(slots, num_envs,
...)``), :func:`iter_collect` (the same in memory-bounded chunks) and :func:`write_dataset`
(Parquet or Minari, sharded, optionally on Ray). Built-in policies run inside the Rust core
with no Python between slots; any :class:`cdrl.policies.Policy` runs through the vector env.
"""

from cdrl.rollouts.collect import FIELDS, Constant, RolloutBatch, Uniform, collect, core_outputs, iter_collect
from cdrl.rollouts.datasets import FORMATS, DatasetSpec, read_parquet, shard_seeds, write_dataset
from cdrl.rollouts.episodes import Episode, episodes

__all__ = [
    "FIELDS",
    "FORMATS",
    "Constant",
    "DatasetSpec",
    "Episode",
    "RolloutBatch",
    "Uniform",
    "collect",
    "core_outputs",
    "episodes",
    "iter_collect",
    "read_parquet",
    "shard_seeds",
    "write_dataset",
]
