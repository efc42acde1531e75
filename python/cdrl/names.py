"""The names a user types, read in one place: scenario and algorithm names (case-insensitive,
with a "did you mean" for a typo) and policy specs, so that every command accepts the same
spellings and refuses a bad one in the same words.

A policy spec is one of

* a built-in rule: ``ea``, ``da``, ``oa`` (and ``random`` where the command runs it);
* a shipped agent (a key of :data:`cdrl.pretrained.AGENTS`): ``ddpg`` is every shipped seed,
  ``ddpg:3`` one of them, ``dqn:0:levels`` a DQN seed's greedy dwell levels as the actions
  (without its scan-floor cap);
* a path, where the command takes one: a population run folder (every ``seed_*/`` in it), a run
  folder or a checkpoint (``.pt``, or an SB3 ``.zip``).

Every refusal is a :class:`ValueError` (a :class:`FileNotFoundError` for a path that does not
exist) whose text is one line, which the command line prints as it is.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from cdrl import agents, pretrained, scenarios
from cdrl.baselines import BASELINES, baseline
from cdrl.policies import Policy

__all__ = [
    "PolicyName",
    "choose",
    "closest",
    "did_you_mean",
    "is_test_scenario",
    "load_members",
    "load_policy",
    "load_shipped_seed",
    "parse_policy",
    "scenario_name",
]

#: What a path to a policy looks like (a spec that is no name and no existing file).
_CHECKPOINT_SUFFIXES = (".pt", ".zip")


def closest(word: str, choices: Sequence[str]) -> str | None:
    """The choice closest to ``word`` (difflib's ratio at least 0.6, compared in lower case), if any."""
    lowered = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(word.lower(), list(lowered), n=1)
    return lowered[close[0]] if close else None


def did_you_mean(word: str, choices: Sequence[str]) -> str:
    """``" (did you mean 'x'?)"`` for the choice :func:`closest` to ``word``, else ``""``: the
    words put after a mistyped name in an error."""
    match = closest(word, choices)
    return "" if match is None else f" (did you mean {match!r}?)"


def choose(what: str, word: str, choices: Sequence[str]) -> str:
    """The choice ``word`` names, in any case; a :class:`ValueError` naming ``what`` (``"--algo"``),
    the closest choice and all of them otherwise."""
    for c in choices:
        if c.lower() == word.lower():
            return c
    raise ValueError(f"unknown {what} {word!r}{did_you_mean(word, choices)}; expected one of {', '.join(choices)}")


def scenario_name(text: str) -> str:
    """A scenario as the loader wants it: a shipped scenario's name in any case (``Case1`` →
    ``case1``) or a ``.toml`` path, unchanged. A :class:`ValueError` (``unknown scenario ...``,
    with the closest name) for anything else. Names joined by ``+`` (a training mixture,
    ``cdrl.envs.mixture``) are read part by part."""
    if scenarios.MIXTURE_SEPARATOR in text:
        return scenarios.MIXTURE_SEPARATOR.join(scenario_name(part) for part in scenarios.parts_of(text))
    if text.endswith(".toml"):
        return text
    for name in scenarios.NAMES:
        if name.lower() == text.lower():
            return name
    raise ValueError(
        f"unknown scenario {text!r}{did_you_mean(text, scenarios.NAMES)}; "
        f"expected one of {', '.join(scenarios.NAMES)} or a path to a .toml file"
    )


def is_test_scenario(text: str) -> bool:
    """Whether ``text`` (a name or a ``.toml`` path) is one of the frozen test episodes: the case
    files (``case1`` … ``case4``) and the dense cases (``dense_10`` … ``dense_30``), whose
    results are the reported ones; an agent trained on one is tested on its training data. A
    mixture ``"a+b"`` is one where any part is."""
    tests = scenarios.TEST_SCENARIOS
    if scenarios.MIXTURE_SEPARATOR in text:  # a mixture (cdrl.envs.mixture) is one where any part is
        return any(is_test_scenario(part) for part in scenarios.parts_of(text))
    if not text.endswith(".toml"):
        return text.lower() in tests
    # A path to a shipped test file is the same file under another name.
    path = Path(text).resolve()
    return any(path == scenarios.path_of(name).resolve() for name in tests)


@dataclass(frozen=True)
class PolicyName:
    """A policy spec read by :func:`parse_policy` (nothing loaded yet)."""

    text: str
    """The spec as typed."""
    kind: Literal["built-in", "shipped", "path"]
    """A rule the package runs by name, a shipped agent, or a file or folder."""
    name: str
    """The rule's or agent's name in lower case, or the path."""
    seed: int | None = None
    """A shipped agent's seed (``None``: every shipped seed)."""
    levels: bool = False
    """A DQN seed's greedy levels as its actions (``dqn:<seed>:levels``)."""


def _unknown(text: str, built_in: Sequence[str], paths: bool) -> ValueError:
    agent, sep, rest = text.partition(":")
    if sep:
        # "dpg:0": the agent part mistyped; suggest the whole spec with the right agent.
        match = closest(agent, list(pretrained.AGENTS))
        hint = "" if match is None else f" (did you mean {f'{match}:{rest}'!r}?)"
    else:
        hint = did_you_mean(text, [*built_in, *pretrained.AGENTS])
    forms = f"{', '.join(built_in)}, a shipped agent ({', '.join(pretrained.AGENTS)}: every seed), one seed of it (ddpg:0)"
    if paths:
        forms += ", a run folder or a checkpoint path"
    return ValueError(f"unknown policy {text!r}{hint}; expected {forms}")


def _looks_like_path(text: str) -> bool:
    return "/" in text or os.sep in text or text.startswith(".") or Path(text).suffix in _CHECKPOINT_SUFFIXES


def parse_policy(text: str, built_in: Sequence[str], paths: bool = True) -> PolicyName:
    """Reads policy spec ``text`` (the module's forms); ``built_in`` lists the rules the command
    runs by name, ``paths`` whether it takes a file or folder. Shipped seeds are checked here
    (``ddpg:9``: ``shipped seeds of ddpg are [0, 1, 2, 3, 4]``), nothing is loaded."""
    lowered = text.lower()
    if lowered in built_in:
        return PolicyName(text, "built-in", lowered)
    if lowered in pretrained.AGENTS:
        return PolicyName(text, "shipped", lowered)
    agent, sep, rest = lowered.partition(":")
    if sep and agent in pretrained.AGENTS:
        seed, _, variant = rest.partition(":")
        shipped = pretrained.seeds_of(agent)
        if not seed.isdigit() or variant not in ("", "levels"):
            raise ValueError(
                f"policy {text!r}: a shipped agent's seed is {agent}:<seed> (or dqn:<seed>:levels); "
                f"shipped seeds of {agent} are {shipped}"
            )
        if int(seed) not in shipped:
            raise ValueError(f"policy {text!r}: shipped seeds of {agent} are {shipped}")
        return PolicyName(text, "shipped", agent, int(seed), bool(variant))
    if Path(text).exists() or _looks_like_path(text):
        if not paths:
            raise ValueError(
                f"policy {text!r}: this command takes {', '.join(built_in)} or a shipped agent's seed (ddpg:0), not a path"
            )
        if not Path(text).exists():
            raise FileNotFoundError(f"policy {text!r}: no such file or folder (a run folder or a checkpoint path)")
        return PolicyName(text, "path", text)
    raise _unknown(text, built_in, paths)


def load_shipped_seed(agent: str, seed: int, levels: bool = False) -> Policy:
    """Shipped seed ``seed`` of ``agent`` as a policy, acting as it was shipped or, with
    ``levels``, a DQN seed sending its greedy levels themselves (the paper's action space,
    ``MultiDiscrete``; the env applies its own rule to a sum above T0)."""
    # The DQN module (and torch with it) loads only when a DQN seed's levels are asked for, so
    # that reading a spec stays light for the command line.
    from cdrl.agents.dqn import DQNPolicy

    policy = agents.load(pretrained.path_of(agent, seed))
    if not levels:
        return policy
    if not isinstance(policy, DQNPolicy):
        raise ValueError(
            f"policy '{agent}:{seed}:levels': only a DQN agent's seed acts in dwell levels; {agent} sends dwell times"
        )
    return DQNPolicy(policy.q, policy.scaling, dataclasses.replace(policy.to_actions, max_track_fraction=None))


def load_policy(text: str, built_in: Sequence[str]) -> str | Policy:
    """The one policy ``text`` names where a name must regenerate it (a dataset's header): a
    rule of ``built_in`` as its name (``ea``, ``da``, ``oa``, ``random``: the core runs it), or
    one shipped seed, ``<agent>:<seed>``, loaded from the package and acting as it was shipped
    (``dqn:0``: CDRL-DQL's seed 0, its greedy levels sent as dwell times under its scan-floor
    cap), or ``<agent>:<seed>:levels``, a DQN seed sending its greedy levels themselves (the
    paper's action space; the env applies its own rule to a sum above T0, so the rollout is not
    the capped agent's). No path: a file is no name a header can regenerate from."""
    spec = parse_policy(text, built_in, paths=False)
    if spec.kind == "built-in":
        return spec.name
    if spec.seed is None:
        # A dataset is one policy's; every shipped seed would be several.
        raise ValueError(
            f"policy {text!r}: a dataset holds one seed of an agent, {spec.name}:<seed>; "
            f"shipped seeds of {spec.name} are {pretrained.seeds_of(spec.name)}"
        )
    return load_shipped_seed(spec.name, spec.seed, spec.levels)


def load_members(text: str, track_fraction: float) -> list[tuple[int | None, Policy]]:
    """The policies spec ``text`` stands for, with their training seeds (``None`` for a baseline
    or an SB3 checkpoint): a baseline at ``track_fraction`` δ (a fraction of T0), every shipped
    seed of an agent or one of them, every seed of a population run folder, or one checkpoint."""
    spec = parse_policy(text, tuple(BASELINES), paths=True)
    if spec.kind == "built-in":
        return [(None, baseline(spec.name, track_fraction))]
    if spec.kind == "shipped":
        if spec.seed is None:
            return list(agents.load_seeds(spec.name))
        return [(spec.seed, load_shipped_seed(spec.name, spec.seed, spec.levels))]
    if Path(spec.name).suffix == ".zip":
        return [(None, agents.load(spec.name))]
    return list(agents.load_seeds(Path(spec.name)))
