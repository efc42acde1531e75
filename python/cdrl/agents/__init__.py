"""The constrained deep-RL agents: CDRL-DQL (shared per-target DQN) and CDRL-DDPG (one
centralized agent), their shared pieces (replay buffer, networks, scaling, checkpoints, logs),
and stable-baselines3 training on the same env.

``cdrl.agents.load(path)`` turns any checkpoint into a policy for :func:`cdrl.evaluate`.
"""

from __future__ import annotations

from pathlib import Path

from cdrl.policies import Policy


def load(path: str | Path) -> Policy:
    """The policy of a checkpoint written by a cdrl trainer (``.pt``) or an SB3 run (``.zip``)."""
    p = Path(path)
    if p.is_dir():
        candidates = [p / "checkpoint.pt", p / "model.zip"]
        p = next((c for c in candidates if c.exists()), candidates[0])
    if p.suffix == ".zip":
        from cdrl.agents.sb3 import load_policy

        return load_policy(p)
    from cdrl.agents import checkpoint, ddpg, dqn

    state = checkpoint.load(p)
    if state["algo"] == "ddpg":
        return ddpg.policy_from_checkpoint(state)
    if state["algo"] == "dqn":
        return dqn.policy_from_checkpoint(state)
    raise ValueError(f"{p}: unknown algorithm {state['algo']!r}")
