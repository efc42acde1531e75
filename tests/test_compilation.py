"""``--compile`` (``cdrl.agents.compilation``): the hand-written update through torch.compile,
the eager update's arithmetic up to rounding; refused in one line without a C++ compiler."""

from __future__ import annotations

import shutil

import pytest
import torch

from cdrl.agents import compilation, ddpg, dqn
from cdrl.agents.population import member_seeds
from cdrl.agents.recipes import WHERE_IT_RAN
from cdrl.cli import main

TINY = {"total_steps": 640, "num_envs": 8, "learning_starts": 160, "eval_every": 320, "eval_episodes": 1, "eval_slots": 30}


def _filled(algorithm: type, config: object) -> object:
    """Two members whose replays hold the same random transitions."""
    agent = algorithm(config, [member_seeds(0), member_seeds(1)])
    rng = torch.Generator().manual_seed(7)
    shape = (2, 96)
    width = agent.d if isinstance(agent, ddpg.DDPG) else agent.row
    obs = torch.rand(*shape, width, generator=rng)
    if isinstance(agent, ddpg.DDPG):
        action = torch.rand(*shape, agent.n, generator=rng) / 2
    else:
        action = torch.randint(0, agent.levels, shape, generator=rng)
    agent.replay.add(
        torch.ones(shape, dtype=torch.bool),
        obs=obs,
        action=action,
        reward=torch.randn(shape, generator=rng),
        next_obs=torch.roll(obs, 1, dims=1),
    )
    return agent


def _parameters(agent: object) -> list[torch.Tensor]:
    if isinstance(agent, ddpg.DDPG):
        return [*agent.actor_opt.params, *agent.critic_opt.params]
    return list(agent.optimizer.params)


@pytest.mark.skipif(not any(shutil.which(c) for c in compilation.COMPILERS), reason="no C++ compiler")
@pytest.mark.parametrize(
    ("algorithm", "config_class"), [(ddpg.DDPG, ddpg.DDPGConfig), (dqn.DQN, dqn.DQNConfig)], ids=["ddpg", "dqn"]
)
def test_the_compiled_update_is_the_eager_one_to_rounding(algorithm: type, config_class: type) -> None:
    start = [p.clone() for p in _parameters(_filled(algorithm, config_class(**TINY, batch_size=32)))]
    eager = _filled(algorithm, config_class(**TINY, batch_size=32))
    fast = _filled(algorithm, config_class(**TINY, batch_size=32, compile=True))
    for _ in range(5):
        mine, theirs = fast.update(), eager.update()
        assert mine.keys() == theirs.keys()
        for key, value in theirs.items():
            torch.testing.assert_close(mine[key], value, rtol=1e-4, atol=1e-6)
    for a, b in zip(_parameters(fast), _parameters(eager), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)
    assert any(not torch.equal(a, first) for a, first in zip(_parameters(fast), start, strict=True))


def test_compile_is_refused_without_a_cxx_compiler(monkeypatch: pytest.MonkeyPatch, capsys, tmp_path) -> None:
    monkeypatch.setattr(compilation.shutil, "which", lambda name: None)
    with pytest.raises(ValueError, match="C\\+\\+ compiler"):
        compilation.check_compile(True)
    compilation.check_compile(False)
    with pytest.raises(SystemExit) as raised:
        main(["train", "--algo", "ddpg", "--compile", "--steps", "256", "--out", str(tmp_path / "r")])
    assert raised.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cdrl train: error: --compile needs a C++ compiler") and "\n" not in err
    assert not (tmp_path / "r").exists()


def test_a_compiled_run_is_its_recipes() -> None:
    # Where the arithmetic ran, not what it is: cdrl ship takes a compiled run as the recipe's.
    assert "compile" in WHERE_IT_RAN
