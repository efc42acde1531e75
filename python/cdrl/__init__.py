"""cdrl: constrained deep reinforcement learning for cognitive-radar time allocation.

The simulated radar is the Rust core ``cdrl._core``; this package adds the gymnasium envs
(:mod:`cdrl.envs`), scenario files (:mod:`cdrl.scenarios`), the baselines, rollouts and
datasets (:mod:`cdrl.rollouts`, :mod:`cdrl.datasets`), evaluation with across-seed statistics, the CDRL-DDPG and
CDRL-DQL trainers (:mod:`cdrl.agents`), plots and the ``cdrl`` command line. The module map
is ``docs/architecture.md``.
"""

import gymnasium as gym

from cdrl._core import ActionError, ConfigError, Scenario
from cdrl._core import __version__ as __version__
from cdrl.envs import RadarEnv, RadarVectorEnv
from cdrl.evaluation import EvaluationResult, evaluate, evaluate_members

__all__ = [
    "ActionError",
    "ConfigError",
    "EvaluationResult",
    "RadarEnv",
    "RadarVectorEnv",
    "Scenario",
    "__version__",
    "evaluate",
    "evaluate_members",
]

if "cdrl/Radar-v0" not in gym.registry:
    gym.register(
        id="cdrl/Radar-v0",
        entry_point="cdrl.envs.single:RadarEnv",
        vector_entry_point="cdrl.envs.vector:RadarVectorEnv",
    )
