"""CEM-OA: OA's split between the tracks, with each slot's tracking fraction δ chosen by a
three-parameter rule whose parameters the cross-entropy method learns (docs/training.md,
"CEM-OA").

OA spends δ = Θmax of every slot that holds a track and nothing of a slot that holds none, so
the budget an empty slot leaves is lost, and the scan gets the same 1 − Θmax of T0 whether the
radar is confirming a new target or not. The rule changes both, with what the radar knows:

* **A budget bank** (:class:`~cdrl.agents.bank.BudgetBank`). Every slot pays ``Θmax − Σ τ / T0``
  into the env's bank (an empty slot pays Θmax). A slot with no tentative buffer tracks with
  ``δ = min(cap, Θmax + bank / H)``: the bank is spent over about ``H`` slots, never borrowed
  from. With ``bank ≥ 0`` throughout, the episode's mean budget
  ``Σ_t Σ τ / (T T0) = Θmax − bank_T / T`` never exceeds Θmax: the constraint holds by
  construction, in any scenario.
* **Scan while confirming.** While the radar holds a tentative initiation buffer (a detection it
  is confirming, ``RadarVectorEnv.tentative_buffers``), the slot tracks with
  ``δ = min(tentative_fraction, Θmax)`` and leaves the rest to the scan, whose longer beams raise
  the detection probability that the M-of-N confirmation waits on.

A rule may also price dwell (:attr:`BankRule.price`, set by hand; the search leaves it at 0):
OA's multiplier floored at ``price · exp(−bank / price_scale)``, so a slot whose tracks are
cheap spends less than δ T0 and the bank keeps the rest for a slot whose tracks are dear.

The three parameters are learned on ``train_long`` (the paper's spawn model over test-length episodes),
never on a case file: each generation draws ``population`` candidates from a diagonal Gaussian
over an unconstrained vector ``z`` (mapped into :data:`BOUNDS` by a logistic), runs each on the
same ``num_envs`` fresh episodes as OA (the same seeds: common random numbers until a
different detection shifts the later spawns, docs/model-decisions.md) and refits the Gaussian to the
``elites`` best. A candidate is *feasible* when its mean N_miss is no worse than OA's on the
same episodes (the shortcut of finding 5 is not a gain); feasible candidates rank above
infeasible ones, feasible ones by utility, infeasible ones by their N_miss excess. The budget
needs no penalty: the bank keeps it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from cdrl import scenarios
from cdrl.agents import checkpoint
from cdrl.agents.bank import BudgetBank
from cdrl.agents.logging import RunLogger
from cdrl.agents.options import RunConfig, option
from cdrl.agents.population import member_seeds
from cdrl.agents.training import TrainingInterrupted, check_positive_integers, member_dirs
from cdrl.envs.vector import RadarVectorEnv
from cdrl.rollouts.loop import SLOT_METRICS, MetricSums, reported, run

if TYPE_CHECKING:
    from cdrl._core import Scenario

ALGO = "cem-oa"
NAME = "CEM-OA"
#: The learned parameters and the interval the search maps each into.
BOUNDS: dict[str, tuple[float, float]] = {
    "tentative_fraction": (0.3, 0.9),
    "cap": (0.9, 1.0),
    "log10_horizon_slots": (1.0, 4.0),
}


@dataclass(frozen=True)
class BankRule:
    """CEM-OA's per-slot tracking budget (see the module docs): three numbers the search learns,
    and a price of dwell that it does not (0, none, unless set by hand)."""

    tentative_fraction: float
    """δ (fraction of T0) while a tentative buffer exists; above Θmax it acts as Θmax."""
    cap: float
    """The most δ a slot may track with when the bank is full, in [0, 1]."""
    horizon_slots: float
    """Slots over which the bank is spent (H ≥ 1): ``δ = Θmax + bank / H``. Below one slot, a
    slot would spend more than the bank holds."""
    price: float = 0.0
    """The price of dwell at an empty bank (m² of weighted tracking cost per second, ≥ 0): OA's
    multiplier is floored at ``price · exp(−bank / price_scale)``, so a slot whose tracks are
    cheap spends less than δ T0 and the bank keeps the rest
    (:meth:`cdrl.RadarVectorEnv.baseline_actions`). 0 is OA's split at δ. Not searched: on
    ``train_long`` the search drove it to its floor (docs/training.md, "A price of dwell")."""
    price_scale: float = math.inf
    """The bank (slots of T0) over which the price falls by a factor e (> 0; ∞: a fixed price)."""

    def __post_init__(self) -> None:
        for name in ("tentative_fraction", "cap"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} must lie in [0, 1], got {value!r}")
        h = self.horizon_slots
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h >= 1.0):
            raise ValueError(f"horizon_slots must be a finite number of slots ≥ 1, got {h!r}")
        p = self.price
        if not (isinstance(p, (int, float)) and math.isfinite(p) and p >= 0.0):
            raise ValueError(f"price must be a finite number ≥ 0 (m² per second of dwell), got {p!r}")
        b = self.price_scale
        if not (isinstance(b, (int, float)) and b > 0.0):
            raise ValueError(f"price_scale must be a positive number of slots (or inf), got {b!r}")

    @classmethod
    def from_search(cls, z: np.ndarray) -> BankRule:
        """The rule of the search's unconstrained vector ``z`` (one entry per :data:`BOUNDS`)."""
        (t_lo, t_hi), (c_lo, c_hi), (h_lo, h_hi) = BOUNDS.values()
        s = 1.0 / (1.0 + np.exp(-np.asarray(z, dtype=np.float64)))
        horizon = 10 ** (h_lo + (h_hi - h_lo) * s[2])
        return cls(float(t_lo + (t_hi - t_lo) * s[0]), float(c_lo + (c_hi - c_lo) * s[1]), float(horizon))

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


#: OA itself as a rule: δ = Θmax always (a full bank is never spent above Θmax).
OA_RULE = BankRule(tentative_fraction=0.9, cap=0.9, horizon_slots=1.0)


class CemOaPolicy:
    """OA's dwells with a per-env tracking fraction from a :class:`BankRule` (one rule for every
    env, or one per env, which is how the search runs a whole generation in one batch).

    The policy keeps each env's bank between calls and empties it where an env starts an episode
    (``env.slots() == 0``), so one instance serves any number of episodes in sequence."""

    observation = "centralized"
    action_space = "seconds"

    def __init__(self, rules: BankRule | Sequence[BankRule], name: str = NAME) -> None:
        listed = [rules] if isinstance(rules, BankRule) else list(rules)
        if not listed:
            raise ValueError("CemOaPolicy needs at least one rule")
        self.rules = listed
        self._name = name
        self._tentative = np.array([r.tentative_fraction for r in listed])
        self._cap = np.array([r.cap for r in listed])
        self._horizon = np.array([r.horizon_slots for r in listed])
        self._price = np.array([r.price for r in listed])
        self._price_scale = np.array([r.price_scale for r in listed])
        self._bank = BudgetBank()

    @property
    def name(self) -> str:
        return self._name

    @classmethod
    def stacked(cls, members: list[CemOaPolicy], envs_each: int) -> CemOaPolicy | None:
        """One policy with every member's rule on its own envs (:func:`cdrl.policies.stack`);
        ``None`` when a member already holds one rule per env."""
        if any(len(m.rules) != 1 for m in members):
            return None
        return cls([m.rules[0] for m in members for _ in range(envs_each)], name=f"{members[0].name} (stacked)")

    @property
    def bank(self) -> np.ndarray | None:
        """Each env's saved budget: Σ (Θmax − Σ τ / T0) over its episode so far (fractions of T0), or
        ``None`` before the first slot."""
        return self._bank.saved

    def track_fractions(self, env: RadarVectorEnv) -> np.ndarray:
        """Each env's δ for its next slot (fraction of T0), from its bank and buffers."""
        m = env.num_envs
        if len(self.rules) not in (1, m):
            raise ValueError(f"{len(self.rules)} rules for {m} envs: give one rule, or one per env")
        # Never above Θmax while confirming, nor above the bank's Θmax + bank / H: the bank stays ≥ 0.
        return self._bank.limits(env, self._cap, self._horizon, while_confirming=self._tentative)

    def pay(self, env: RadarVectorEnv, actions: np.ndarray) -> None:
        """Pays the slot whose dwells (s, ``(num_envs, N)``) are ``actions`` into the bank:
        ``Θmax − Σ τ / T0`` per env. Follows :meth:`track_fractions` for the same slot."""
        self._bank.pay(env, actions)

    @property
    def priced(self) -> np.ndarray:
        """Whether each rule prices dwell (``price > 0``): one per rule."""
        return self._price > 0

    def oa_dwells(self, env: RadarVectorEnv, fractions: np.ndarray) -> np.ndarray:
        """OA's dwell times (s), ``(num_envs, N)``, at the δ ``fractions`` of
        :meth:`track_fractions` (which sizes the bank) and each env's price at its bank (a slot
        may spend less than δ T0)."""
        bank = self._bank.saved
        assert bank is not None, "oa_dwells() follows track_fractions()"
        prices = self._price * np.exp(-bank / self._price_scale)
        return env.baseline_actions("oa", fractions, prices)

    def act(self, observations: np.ndarray, env: RadarVectorEnv) -> np.ndarray:
        """OA's dwell times (s), shape ``(num_envs, N)``, at this slot's δ and price; pays the slot
        into the bank."""
        actions = self.oa_dwells(env, self.track_fractions(env))
        self.pay(env, actions)
        return actions


@dataclass
class CemOaConfig(RunConfig):
    """The cross-entropy search of CEM-OA's rule (see the module docs)."""

    scenario: str = "train_long"
    """Training scenario (name or .toml path); never a case file."""
    num_envs: int = 48
    """Episodes per candidate and generation (the same episodes for every candidate and OA)."""
    generations: int = option(12, "refits of the search distribution")
    """Refits of the search distribution."""
    population: int = option(16, "candidates per generation")
    """Candidates per generation (the first is the search mean itself)."""
    elites: int = 4
    """Candidates the distribution is refitted to."""
    initial_std: float = 1.5
    """Standard deviation of the first generation, in the search's unconstrained coordinates."""
    min_std: float = 0.1
    """Added to every refitted standard deviation, so the search never collapses early."""
    eval_episodes: int = 16
    """Held-out episodes on which each generation's search mean is logged."""
    eval_seed: int = 10_000
    """Seed of the held-out episodes (the same for every generation and seed)."""
    tensorboard: bool = option(False, "also write TensorBoard scalars")
    """Also write TensorBoard scalars."""

    def validate(self) -> None:
        """Raises ``ValueError`` naming the first field out of range."""
        check_positive_integers(self, ("generations", "population", "elites", "num_envs", "eval_episodes"))
        if self.elites > self.population:
            raise ValueError(f"elites ({self.elites}) must not exceed population ({self.population})")
        if not (self.initial_std > 0 and self.min_std >= 0):
            raise ValueError("initial_std must be positive and min_std non-negative")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def run_rules(scen: Scenario, rules: Sequence[BankRule], episodes: int, seed: int) -> dict[str, np.ndarray]:
    """Every rule on the same ``episodes`` episodes of ``scen`` (seed ``seed``), in one batch:
    each rule's mean utility, tracking cost, N_miss, budget and λ per slot, shape ``(len(rules),)``."""
    k = len(rules)
    env = RadarVectorEnv(k * episodes, scen, seed=seed, infos=SLOT_METRICS)
    obs, _ = env.reset(seed=[seed] * k)
    policy = CemOaPolicy([r for r in rules for _ in range(episodes)])
    sums = MetricSums(k * episodes)
    run(policy.act, env, obs, scen.episode_slots, observers=(sums,))
    return {key: v.reshape(k, episodes).mean(axis=1) for key, v in sums.means().items()}


def rank(res: dict[str, np.ndarray], reference_n_miss: float) -> np.ndarray:
    """Scores that order candidates as the module docs say: feasible (N_miss ≤ the reference's)
    by utility, every feasible one above every infeasible one, those by their N_miss excess."""
    excess = res["n_miss"] - reference_n_miss
    feasible = excess <= 0
    worst = float(np.min(res["utility"])) if len(res["utility"]) else 0.0
    return np.where(feasible, res["utility"], worst - 1.0 - 1e9 * excess)


def search(config: CemOaConfig, seed: int, out: Path, resume: bool = False, progress: bool = True) -> Path:
    """One seed's search; writes ``out/checkpoint.pt`` after every generation (the rule of the
    search mean, and the search's state for ``resume``) and ``out/log.csv`` (one row per
    generation); returns the checkpoint. With ``resume`` it continues from ``out/checkpoint.pt``
    to ``config.generations``, drawing what an uninterrupted search would have drawn."""
    config.validate()
    scen = scenarios.load(config.scenario)
    rng = np.random.default_rng(member_seeds(seed).env)
    dim = len(BOUNDS)
    mean, std = np.zeros(dim), np.full(dim, config.initial_std)
    done, wall = 0, 0.0
    path = out / "checkpoint.pt"
    if resume:
        state = _resumable(path, seed, config.generations)
        done, wall = int(state["updates"]), float(state["wall_s"])
        mean, std = np.asarray(state["optimizers"]["search"]["mean"]), np.asarray(state["optimizers"]["search"]["std"])
        rng.bit_generator.state = state["generator"]
    logger = RunLogger(out, config.tensorboard)
    start = time.perf_counter() - wall
    bar = tqdm(total=config.generations, initial=done, desc=f"CEM-OA seed {seed}", unit="generation", disable=not progress)
    written: list[Path] = [path] if resume else []
    try:
        for g in range(done, config.generations):
            z = mean + std * rng.standard_normal((config.population, dim))
            z[0] = mean
            rules = [BankRule.from_search(row) for row in z]
            episode_seed = int(rng.integers(2**31))
            res = run_rules(scen, [*rules, OA_RULE], config.num_envs, episode_seed)
            oa = {k: float(v[-1]) for k, v in res.items()}
            cand = {k: v[:-1] for k, v in res.items()}
            order = np.argsort(rank(cand, oa["n_miss"]))
            elite = z[order[-config.elites :]]
            mean, std = elite.mean(axis=0), elite.std(axis=0) + config.min_std
            final = BankRule.from_search(mean)
            ev = run_rules(scen, [final, OA_RULE], config.eval_episodes, config.eval_seed)
            env_steps = (g + 1) * config.num_envs * scen.episode_slots
            row = {
                "env_steps": float(env_steps),
                "updates": float(g + 1),
                "wall_s": time.perf_counter() - start,
                **{f"train_{k}": float(v[0]) for k, v in cand.items()},
                "train_oa_utility": oa["utility"],
                "train_oa_n_miss": oa["n_miss"],
                "feasible": float(np.sum(cand["n_miss"] <= oa["n_miss"])),
                **{f"rule_{k}": v for k, v in final.to_dict().items()},
                **{f"eval_{reported(k)}": float(v[0]) for k, v in ev.items()},
                "eval_oa_utility": float(ev["utility"][1]),
                "eval_oa_n_miss": float(ev["n_miss"][1]),
            }
            logger.log(row)
            checkpoint.save_run(
                path,
                algo=ALGO,
                config=config.to_dict(),
                seed=seed,
                env_steps=env_steps,
                updates=g + 1,
                wall_s=row["wall_s"],
                rule=final.to_dict(),
                networks={},
                optimizers={"search": {"mean": mean.tolist(), "std": std.tolist()}},
                generator=rng.bit_generator.state,
                simulated_slots=(g + 1) * (config.population + 1) * config.num_envs * scen.episode_slots,
            )
            written, done = [path], g + 1
            bar.update(1)
            gain = (row["eval_utility"] - row["eval_oa_utility"]) / abs(row["eval_oa_utility"])
            bar.set_postfix(held_out_vs_oa=f"{gain:+.2%}")
    except KeyboardInterrupt:
        raise TrainingInterrupted(written, done * config.num_envs * scen.episode_slots) from None
    finally:
        bar.close()
        logger.close()
    return path


def _resumable(path: Path, seed: int, generations: int) -> dict[str, Any]:
    """The checkpoint at ``path`` if a search of ``seed`` can continue from it to ``generations``."""
    state = checkpoint.load(path)
    if state.get("policy_only") or "optimizers" not in state:
        raise ValueError(f"{path} holds a rule only (no search state); it cannot resume training")
    if state["algo"] != ALGO:
        raise ValueError(f"{path} is a {state['algo']} checkpoint, not {ALGO}")
    if state["seed"] != seed:
        raise ValueError(f"{path} was trained with seed {state['seed']}, not {seed}")
    if state["updates"] >= generations:  # finished(), for the generations asked here
        raise ValueError(
            f"{path.parent} is already at {state['updates']} generations; --generations {generations} "
            "would search nothing (ask for more generations to continue)"
        )
    return state


def train(
    config: CemOaConfig,
    out: str | Path,
    seeds: Sequence[int] | None = None,
    resume: bool = False,
    progress: bool = True,
) -> list[Path]:
    """Searches CEM-OA's rule for ``seeds`` (default ``[config.seed]``, written to ``out/``;
    several seeds to ``out/seed_s/``, one after the other: each search is already one batch of
    its candidates); returns the checkpoints."""
    config.validate()
    chosen = [config.seed] if seeds is None else list(seeds)
    if len(set(chosen)) != len(chosen):
        raise ValueError(f"seeds must be distinct, got {chosen}")
    dirs = member_dirs(out, seeds)
    return [search(dataclasses.replace(config, seed=s), s, d, resume, progress) for s, d in zip(chosen, dirs, strict=True)]


def finished(state: dict[str, Any], config: CemOaConfig) -> bool:
    """Whether a CEM-OA checkpoint has searched ``config.generations`` generations already."""
    return int(state["updates"]) >= config.generations


def effort(state: dict[str, Any]) -> tuple[str, str]:
    """What a CEM-OA checkpoint's search took: the work per seed and its wall time."""
    c = state["config"]
    work = (
        f"{state['updates']} generations of {c['population']} candidates and OA on {c['num_envs']} episodes each "
        f"({state['simulated_slots']:,} simulated slots)"
    )
    return work, f"{state['wall_s'] / 60:.1f} min per seed (the seeds one after the other)"


def policy_from_checkpoint(state: dict[str, Any]) -> CemOaPolicy:
    """The policy of a CEM-OA checkpoint."""
    return CemOaPolicy(BankRule(**state["rule"]))
