"""Ray RLlib on the Rust batch: ``register()`` names cdrl's env for RLlib, and
:func:`ppo_config` is a documented PPO configuration whose env runners step
:class:`~cdrl.envs.vector.RadarVectorEnv` itself (``pip install 'cdrl[rllib]'``).

RLlib's env runners build their envs with ``gymnasium.make_vec``. With
``gym_env_vectorize_mode="vector_entry_point"`` a runner's ``num_envs_per_env_runner`` radars are
one ``RadarVectorEnv``, stepped in Rust, not that many Python envs; each runner is one process.

**The constraint.** λ lives in the env (docs/model.md §6): every radar updates its own λ from
its executed dwells, puts it in the observation and prices the reward with it, so RLlib's
algorithms optimise the Lagrangian reward as they would any reward, with the dual learned
alongside the policy, as in the paper. RLlib has no constrained-RL API of its own (no cost
signal, no Lagrangian learner); an RLlib-side λ would need a custom ``Learner`` that reads
``infos["cost"]`` (``Σ τ / T0 − Θmax``, in every step's infos) and a connector that prices the
reward with it. Neither is needed for the env's own λ.
"""

from __future__ import annotations

from typing import Any

from cdrl.envs.single import RadarEnv
from cdrl.envs.vector import RadarVectorEnv

#: The name ``register()`` gives the env in RLlib's (Tune's) registry.
ENV_NAME = "cdrl-radar"


def make_env(config: dict[str, Any]) -> RadarEnv | RadarVectorEnv:
    """RLlib's env creator: ``config`` holds ``RadarEnv``/``RadarVectorEnv`` keyword arguments
    (``scenario``, ``observation``, scenario-section overrides, ...). RLlib adds ``num_envs``
    when it builds a runner's vector env (``vector_entry_point`` mode): then one
    ``RadarVectorEnv`` of that many radars. Seeds are RLlib's: with ``.debugging(seed=s)`` each
    runner resets its env with its own seed (derived from ``s`` and its index), and env ``m``
    of a runner then follows stream ``(that seed, m)``."""
    kwargs = dict(config)
    num_envs = kwargs.pop("num_envs", None)
    if num_envs is None:
        return RadarEnv(**kwargs)
    return RadarVectorEnv(int(num_envs), **kwargs)


def register(name: str = ENV_NAME) -> str:
    """Registers :func:`make_env` under ``name`` with RLlib (``ray.tune.register_env``); returns it."""
    from ray.tune.registry import register_env

    register_env(name, make_env)
    return name


def ppo_config(
    scenario: str = "train",
    num_env_runners: int = 2,
    envs_per_runner: int = 16,
    seed: int = 0,
    train_batch_size: int = 4096,
) -> Any:
    """A PPO configuration (``ray.rllib.algorithms.ppo.PPOConfig``) on cdrl's env: the
    paper's discount γ = 0.9, ``num_env_runners`` runner processes of ``envs_per_runner``
    radars each (one Rust batch per runner), ``train_batch_size`` env steps per iteration.
    Build and train it with ``algo = ppo_config().build_algo(); algo.train()``."""
    from ray.rllib.algorithms.ppo import PPOConfig

    name = register()
    return (
        PPOConfig()
        .environment(name, env_config={"scenario": scenario})
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=envs_per_runner,
            gym_env_vectorize_mode="vector_entry_point",
            rollout_fragment_length="auto",
        )
        .training(gamma=0.9, train_batch_size_per_learner=train_batch_size, minibatch_size=512, num_epochs=4, lr=3e-4)
        .debugging(seed=seed)
    )
