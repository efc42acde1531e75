"""Scenario files and their loader.

The TOML files beside this module are the paper's scenarios (docs/model.md §7): ``train`` (the
spawn model), ``train_randomized`` (the spawn model with random weights and interference
regions per episode, docs/model.md §9), ``case1`` (the frozen test episode), ``case2`` (asset weights), ``case3_slow`` and
``case3_fast`` (arc target, beam misalignment) and ``case4`` (interference regions). They are
read by the Rust loader, which validates every field.
"""

from __future__ import annotations

import functools
import json
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cdrl._core import ConfigError, Scenario

__all__ = [
    "CASES",
    "CROSSINGS",
    "CROSSING_CASES",
    "CROSSING_TRAINING",
    "DEFAULT_TRACK_FRACTION",
    "DENSE_CASES",
    "DENSE_NAMES",
    "MIXTURE_SEPARATOR",
    "NAMES",
    "PAPER_NAMES",
    "REFERENCE_CASES",
    "TEST_SCENARIOS",
    "TRAINING",
    "Scenario",
    "check_keywords",
    "dense_training",
    "field_reference",
    "load",
    "parts_of",
    "path_of",
    "sections",
]

_HERE = Path(__file__).parent
# Every shipped scenario, by what it is for: the one list of each.
#: The paper's training scenarios (five track slots), the only ones an agent may learn on.
TRAINING: tuple[str, ...] = ("train", "train_randomized", "train_long")
#: The paper's four cases (Case III twice: slow and fast arc), the frozen test episodes whose
#: results the comparison reports, in the tables' order.
CASES: tuple[str, ...] = ("case1", "case2", "case3_slow", "case3_fast", "case4")
#: Episodes that are no case of the paper but the reference a behaviour finding is paired with
#: (``cdrl.behaviour.FINDINGS``): evaluated for it, never reported as a case.
REFERENCE_CASES: tuple[str, ...] = ("case4_clear",)
#: The paper's scenarios.
PAPER_NAMES: tuple[str, ...] = TRAINING + CASES + REFERENCE_CASES
#: Beyond the paper, 10-30 track slots (``tools/cases/make_dense.py``, docs/model.md §10): the
#: training scenarios, then the dense test cases, where the agents that run at any number of
#: track slots meet the baselines.
DENSE_TRAINING: tuple[str, ...] = ("train_dense", "train_mixed")
DENSE_CASES: tuple[str, ...] = ("dense_10", "dense_20", "dense_20_threat", "dense_30")
DENSE_NAMES: tuple[str, ...] = DENSE_TRAINING + DENSE_CASES
#: Beyond the paper, targets a dwell cannot tell apart (``tools/cases/make_crossing.py``,
#: docs/model.md §11): frozen crossing episodes under the dwell model with origin uncertainty,
#: where association meets the time budget; each episode under GNN, then under JPDA.
CROSSINGS: tuple[str, ...] = ("crossing_shallow", "crossing_steep", "parallel", "converging")
CROSSING_CASES: tuple[str, ...] = tuple(f"{c}_{rule}" for rule in ("gnn", "jpda") for c in CROSSINGS)
#: The spawn model with crossing pairs under JPDA: where an agent may learn ambiguity.
CROSSING_TRAINING: tuple[str, ...] = ("train_crossing",)
NAMES: tuple[str, ...] = PAPER_NAMES + DENSE_NAMES + CROSSING_TRAINING + CROSSING_CASES
#: The baselines' tracking budget δ (a fraction of T0) unless one is given: the paper's Θmax of
#: every case (``reward.budget_limit``), so that a baseline spends what the constraint allows.
DEFAULT_TRACK_FRACTION = 0.9
#: The frozen test episodes: results on them are the reported ones, so no training may use one.
TEST_SCENARIOS: tuple[str, ...] = CASES + REFERENCE_CASES + DENSE_CASES + CROSSING_CASES


#: What joins the scenarios of a training mixture's name (``"train+train_mixed"``,
#: ``cdrl.envs.mixture``).
MIXTURE_SEPARATOR = "+"


def parts_of(name: str) -> tuple[str, ...]:
    """The scenarios of a training scenario's name: ``"train+train_mixed"`` → both, a plain
    name or path → itself. ``ValueError`` for an empty part or a part named twice."""
    parts = tuple(p.strip() for p in str(name).split(MIXTURE_SEPARATOR))
    if any(not p for p in parts):
        raise ValueError(f"scenario mixture {name!r} has an empty part; write it as e.g. 'train+train_mixed'")
    if len(set(parts)) != len(parts):
        raise ValueError(f"scenario mixture {name!r} names a scenario twice")
    return parts


def path_of(name: str) -> Path:
    """The file of a named scenario."""
    if MIXTURE_SEPARATOR in name:
        raise ConfigError(
            f"{name!r} is a mixture of scenarios (cdrl.envs.mixture), which only training steps, and only for "
            "agents of the centralized observation; name one scenario here"
        )
    if name not in NAMES:
        raise ConfigError(f"unknown scenario {name!r}; expected one of {', '.join(NAMES)} or a path to a .toml file")
    return _HERE / f"{name}.toml"


@functools.cache
def sections() -> frozenset[str]:
    """The scenario file's top-level sections (``time``, ``measurement``, ...): the names an
    env's keyword overrides may use."""
    return frozenset(tomllib.loads(load("train").to_toml()))


def check_keywords(owner: str, overrides: Mapping[str, Any]) -> None:
    """``TypeError`` for a keyword argument of ``owner`` that names no scenario section (a
    section, or ``section.field``, is an override): an env is called like any Python function,
    and tools that probe keywords (torchrl passes ``frameskip`` and retries without it on
    exactly this error) must see the error Python would raise."""
    for name in overrides:
        if name.split(".", 1)[0] not in sections():
            raise TypeError(
                f"{owner}() got an unexpected keyword argument {name!r} "
                f"(keyword overrides name scenario sections: {', '.join(sorted(sections()))})"
            )


def _literal(value: Any) -> str:
    """A TOML literal for an override value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, (int, float, str)):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_literal(v) for v in value) + "]"
    raise ConfigError(f"cannot use {type(value).__name__} {value!r} as a scenario value")


def _flatten(prefix: str, value: Any) -> list[tuple[str, str]]:
    if isinstance(value, dict):
        return [pair for k, v in value.items() for pair in _flatten(f"{prefix}.{k}" if prefix else k, v)]
    return [(prefix, _literal(value))]


def load(name_or_path: str | Path | Scenario = "train", **overrides: Any) -> Scenario:
    """A validated scenario by name (see ``NAMES``) or path, with optional overrides.

    Overrides address fields by section: ``load("case1", time={"episode_slots": 500})`` or,
    with dotted keys, ``load("case1", **{"time.episode_slots": 500})``. An unknown key or an
    out-of-range value raises :class:`cdrl.ConfigError` naming the field.
    """
    if isinstance(name_or_path, Scenario):
        if not overrides:
            return name_or_path
        text = name_or_path.to_toml()
    else:
        path = Path(name_or_path) if str(name_or_path).endswith(".toml") else path_of(str(name_or_path))
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ConfigError(f"cannot read scenario file {str(path)!r}: {e.strerror}") from e
        except UnicodeDecodeError as e:
            raise ConfigError(f"scenario file {str(path)!r} is not UTF-8 text (byte {e.start}): a scenario is a TOML file") from e
    pairs = [pair for key, value in overrides.items() for pair in _flatten(key, value)]
    return Scenario.from_toml(text, pairs)


def dense_training(tracks: int) -> Scenario:
    """``train_dense``'s spawn model at ``tracks`` track slots (and as many initiation buffers):
    the spawn probability and the starting targets (4–12 at 10 slots) scaled by ``tracks / 10``,
    so that ``tracks / 10`` times ``train_dense``'s targets are alive (about ``tracks`` over an
    episode), 2000 slots each (docs/model.md §10). Fresh episodes of it are where an agent
    trained at 10 slots is *validated* at another count; the frozen ``dense_*`` episodes are
    its tests."""
    if not isinstance(tracks, int) or isinstance(tracks, bool) or tracks < 1:
        raise ValueError(f"tracks must be a positive integer, got {tracks!r}")
    base = load("train_dense")
    spawn = tomllib.loads(base.to_toml())["spawn"]
    scale = tracks / base.max_tracks
    return load(
        base,
        tracker={"max_tracks": tracks},
        initiation={"max_buffers": tracks},
        spawn={
            "probability": min(1.0, spawn["probability"] * scale),
            "initial_targets_min": round(spawn["initial_targets_min"] * scale),
            "initial_targets_max": round(spawn["initial_targets_max"] * scale),
        },
    )


def field_reference() -> str:
    """The scenario reference (``docs/scenario-reference.md``): every field of every section,
    its default and its doc, as markdown, from the fields' one declaration in the core
    (:meth:`Scenario.fields`)."""
    lines = [
        "# Scenario reference",
        "",
        "Every field of a scenario file, its default and what it means, section by section. Written",
        "from the fields' one declaration in the core (`config_section!` in",
        "`crates/radar_core/src/config/mod.rs`) by `python -m tools.scenario_reference`; a test",
        "keeps this page equal to it. A file sets any of them (`[time]`, `episode_slots = 500`);",
        "the lists `interference`, `targets` and `arc_targets` and their fields are in",
        "[the model](model.md). The model's choices behind each default are in",
        "[model-decisions.md](model-decisions.md).",
    ]
    section = None
    for key, default, doc in Scenario.fields():
        head, _, field = key.partition(".")
        if head != section:
            section = head
            lines += ["", f"## `[{head}]`", "", "| field | default | meaning |", "|---|---|---|"]
        meaning = " ".join(doc.split()).replace("|", "\\|")
        lines.append(f"| `{field}` | `{default}` | {meaning} |")
    return "\n".join(lines) + "\n"
