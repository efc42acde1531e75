"""Gymnasium adapters over the Rust core: the native vector env, the single env, and (in
``cdrl.envs.sb3``, which imports stable-baselines3) the SB3 adapter."""

from cdrl.envs.single import RadarEnv
from cdrl.envs.vector import RadarVectorEnv

__all__ = ["RadarEnv", "RadarVectorEnv"]
