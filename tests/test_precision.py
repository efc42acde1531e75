"""``--precision bf16``: bf16 matmuls with fp32 weights (``cdrl.agents.precision``,
``BatchedMLP.compute_in``), where the CPU has native bf16; refused elsewhere."""

from __future__ import annotations

import pytest
import torch

from cdrl import agents
from cdrl.agents import dqn, precision
from cdrl.agents.batched import BatchedMLP
from cdrl.agents.networks import mlp
from cdrl.agents.population import member_seeds
from cdrl.cli import main

SIZES = [12, 64, 64, 11]


def _pair() -> tuple[BatchedMLP, BatchedMLP]:
    torch.manual_seed(0)
    members = [mlp(SIZES) for _ in range(3)]
    return BatchedMLP(SIZES, members), BatchedMLP(SIZES, members).compute_in(torch.bfloat16)


def test_fp32_is_the_plain_path_bit_for_bit() -> None:
    plain, _ = _pair()
    again = BatchedMLP(SIZES, 3)
    again.load_state_dict(plain.state_dict())
    again.compute_in(None)
    x = torch.randn(3, 40, SIZES[0])
    assert torch.equal(plain(x), again(x)) and torch.equal(plain.frozen()(x), again.frozen()(x))


def test_bf16_products_keep_fp32_tensors_and_agree_to_bf16_rounding() -> None:
    fp32, bf16 = _pair()
    x = torch.randn(3, 256, SIZES[0])
    exact = fp32.double()(x.double())
    y = bf16(x)
    assert y.dtype == torch.float32 and all(p.dtype == torch.float32 for p in bf16.parameters())
    # bf16 keeps 8 bits of mantissa (relative rounding 2^-9 ≈ 0.2 % a factor, per layer).
    assert ((y.double() - exact).norm() / exact.norm()).item() < 0.01
    # The hidden activations are bf16, the output layer's product fp32.
    _, tape = bf16.forward_keeping(x)
    assert [t.dtype for t in tape.inputs] == [torch.bfloat16, torch.bfloat16, torch.float32]
    assert torch.equal(bf16.frozen()(x), y)


def test_the_hand_written_backward_is_as_close_to_the_exact_gradients_as_autograds() -> None:
    # bf16 rounds differently in the two (autograd sums a bias's gradient in bf16, the hand-written
    # backward in fp32), so the reference is the float64 gradient of the fp32 network: the
    # hand-written one is no farther from it than autograd's through the same bf16 forward pass.
    fp32, bf16 = _pair()
    x = torch.randn(3, 128, SIZES[0])
    out, tape = bf16.forward_keeping(x)
    g = torch.randn_like(out)
    by_hand = [*bf16.gradients(tape, g), bf16.input_gradient(tape, g)]
    leaf = x.clone().requires_grad_()
    auto = torch.autograd.grad((bf16(leaf) * g).sum(), [*bf16.weights, *bf16.biases, leaf])
    exact_net, exact_x = fp32.double(), x.double().requires_grad_()
    exact = torch.autograd.grad((exact_net(exact_x) * g.double()).sum(), [*exact_net.weights, *exact_net.biases, exact_x])
    assert len(by_hand) == len(exact)
    for h, a, e in zip(by_hand, auto, exact, strict=True):
        assert h.dtype == torch.float32 and h.shape == e.shape
        assert (h.double() - e).norm() <= 1.05 * (a.double() - e).norm() + 1e-7 * e.norm()


def test_bf16_is_refused_where_the_cpu_has_no_native_bf16(monkeypatch: pytest.MonkeyPatch, capsys, tmp_path) -> None:
    monkeypatch.setattr(precision, "cpu_flags", lambda: frozenset({"avx2", "fma"}))
    with pytest.raises(ValueError, match="AVX512_BF16 or AMX"):
        precision.check_precision("bf16")
    with pytest.raises(ValueError, match="one of fp32, bf16"):
        precision.check_precision("fp16")
    precision.check_precision("fp32")
    with pytest.raises(SystemExit) as raised:
        main(["train", "--algo", "dqn", "--precision", "bf16", "--steps", "256", "--out", str(tmp_path / "r")])
    assert raised.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cdrl train: error: precision bf16 needs a CPU with native bf16") and "\n" not in err
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(not precision.native_bf16(), reason="this CPU has no native bf16")
def test_a_bf16_population_trains_and_ships_an_fp32_policy(tmp_path) -> None:
    config = dqn.DQNConfig(total_steps=2048, num_envs=4, eval_every=1024, eval_episodes=1, eval_slots=50, precision="bf16")
    (path,) = dqn.train(config, tmp_path / "run", seeds=[0], progress=False)
    policy = agents.load(path)
    assert all(p.dtype == torch.float32 for p in policy.q.parameters())


@pytest.mark.skipif(not precision.native_bf16(), reason="this CPU has no native bf16")
@pytest.mark.parametrize("algo", ["ddpg", "set-ddpg"])
def test_every_gradient_trainers_networks_multiply_in_bf16_when_asked(algo: str) -> None:
    trainer = agents.trainers()[algo]
    config = trainer.config(precision="bf16")
    config.validate()
    from cdrl.agents import ddpg, set_ddpg

    members = [member_seeds(0)]
    algorithm = ddpg.DDPG(config, members) if algo == "ddpg" else set_ddpg.SetDDPG(config, members)
    nets = [m for m in vars(algorithm).values() if isinstance(m, BatchedMLP)]
    nets += [p for part in ("actor", "critic") for p in getattr(getattr(algorithm, part), "parts", {}).values()]
    assert nets and all(n.compute_dtype == torch.bfloat16 for n in nets)
