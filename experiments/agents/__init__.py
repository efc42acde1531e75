"""The experiments' trainers, registered with cdrl on import (``cdrl.agents.register``): then
``cdrl train --algo`` takes their names, their config fields are ``cdrl train`` options, and
``cdrl.agents.load`` reads their checkpoints.

* ``pqn`` (CDRL-PQN, :mod:`experiments.agents.pqn`) and ``ppo`` (CDRL-PPO, CDRL-PPO+B,
  :mod:`experiments.agents.ppo`): on-policy learners over many envs, sharing
  :mod:`experiments.agents.on_policy`;
* ``sac`` (CDRL-SAC, :mod:`experiments.agents.sac`): SAC in CDRL-DDPG's place;
* ``res-ddpg`` (RES-DDPG, :mod:`experiments.agents.residual`): a learned correction of CEM-OA.

None is shipped: docs/training.md says what each measured and why.
"""

from cdrl import agents
from cdrl.agents import Trainer, training
from experiments.agents import on_policy, ppo, pqn, residual, sac

#: The experiments' trainers by ``algo`` name, as registered.
TRAINERS = {
    pqn.ALGO: Trainer(pqn.PQNConfig, pqn.train, pqn.policy_from_checkpoint, ("q",), on_policy.effort, training.finished),
    ppo.ALGO: Trainer(ppo.PPOConfig, ppo.train, ppo.policy_from_checkpoint, ("actor",), on_policy.effort, training.finished),
    sac.ALGO: Trainer(sac.SACConfig, sac.train, sac.policy_from_checkpoint, ("actor",), training.effort, training.finished),
    residual.ALGO: Trainer(
        residual.ResidualConfig, residual.train, residual.policy_from_checkpoint, ("actor",), training.effort, training.finished
    ),
}

for _algo, _trainer in TRAINERS.items():
    agents.register(_algo, _trainer)
