"""cdrl: constrained deep reinforcement learning for cognitive-radar time allocation.

The simulated radar is the Rust core ``cdrl._core``; this package adds gymnasium envs,
scenario files and, in later modules, baselines, evaluation and trainers.
"""

import gymnasium as gym

from cdrl._core import ActionError, ConfigError, Scenario
from cdrl._core import __version__ as __version__
from cdrl.envs import RadarEnv, RadarVectorEnv
from cdrl.evaluation import EvaluationResult, evaluate

__all__ = ["ActionError", "ConfigError", "EvaluationResult", "RadarEnv", "RadarVectorEnv", "Scenario", "__version__", "evaluate"]

if "cdrl/Radar-v0" not in gym.registry:
    gym.register(
        id="cdrl/Radar-v0",
        entry_point="cdrl.envs.single:RadarEnv",
        vector_entry_point="cdrl.envs.vector:RadarVectorEnv",
    )
