"""Seeds and hyperparameter searches as Ray Tune trials (the optional ``cdrl[ray]`` extra).

* :func:`train_seeds_on_ray` — ``cdrl train --seeds 0-9 --ray``: one trial per seed (a
  population of one, ``tune.with_resources`` one CPU each), seed s writing
  ``OUT/seed_s/{checkpoint.pt,log.csv}`` exactly as the in-process population does, Tune's own
  state in ``OUT/tune/``. Interrupted, ``--resume OUT`` runs the seeds again as a new Tune
  experiment, every unfinished seed continuing from its last checkpoint.
* :func:`tune_hyperparameters` — ``cdrl tune --space space.toml``: Tune samples configs from a
  search space; each trial trains a population of training seeds and reports the IQM of the
  members' held-out utility on the *train* scenario (held-out evaluation seeds, never a case
  file) as the objective.

Ray starts a local instance by default (nothing to set up); ``address`` joins an existing
cluster. Every trial runs in a Ray worker process, so the trainers must be importable there
(``pip install cdrl`` on every node). A trainer registered with ``cdrl.agents.register`` travels
in the trial's closure, so its module must be importable there too (the repository's
``experiments``: Ray puts the driver's working directory, the repository's root, on its workers' path).
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cdrl import scenarios
from cdrl.agents import checkpoint, trainers
from cdrl.agents.population import parse_seeds
from cdrl.agents.training import member_dirs


def _ray() -> Any:
    try:
        import ray
    except ImportError as e:
        raise ValueError("--ray needs Ray Tune: pip install 'cdrl[ray]'") from e
    return ray


def _init(address: str | None) -> None:
    ray = _ray()
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False, configure_logging=False)


def _trainer(algo: str) -> Any:
    """cdrl trainer ``algo`` (``agents.trainers``)."""
    known = trainers()
    if algo not in known:
        raise ValueError(f"unknown algorithm {algo!r}; expected one of {', '.join(known)}")
    return known[algo]


def _one_thread(config: Any, **changes: Any) -> Any:
    """``config`` with ``changes``, and torch on one thread where the trainer uses torch: a
    trial holds one CPU (``tune.with_resources``)."""
    if "torch_threads" in {f.name for f in dataclasses.fields(config)}:
        changes["torch_threads"] = 1
    return dataclasses.replace(config, **changes)


def _seed_trial(algo: str, config: Any, out: str, resume: bool) -> Any:
    """The function trainable of one seed (a closure Tune ships to its workers); with
    ``resume``, a seed continues from its checkpoint if it has one (and is done if that is
    complete), as the in-process population resumes."""
    trainer = _trainer(algo)  # here: a worker knows a registered trainer only from the closure

    def trainable(params: dict[str, Any]) -> None:
        from ray import tune

        seed = int(params["seed"])
        path = Path(out) / f"seed_{seed}" / "checkpoint.pt"
        resuming = resume and path.exists()
        if not (resuming and trainer.finished(checkpoint.load(path), config)):
            [path] = trainer.train(_one_thread(config), out, seeds=[seed], resume=resuming, progress=False)
        tune.report({"seed": seed, "checkpoint": str(path)})

    return trainable


def train_seeds_on_ray(
    algo: str, config: Any, seeds: Sequence[int], out: str | Path, resume: bool = False, address: str | None = None
) -> list[Path]:
    """Trains ``seeds`` of ``algo`` as Ray Tune trials (see the module docs); returns the
    members' checkpoints in seed order."""
    config.validate()
    _init(address)
    from ray import tune

    root = Path(out).resolve()
    root.mkdir(parents=True, exist_ok=True)
    trainable = tune.with_resources(_seed_trial(algo, config, str(root), resume), {"cpu": 1})
    # A resumed sweep is a new Tune experiment over the same seeds, each trial continuing from
    # its seed's own checkpoint (or done if that is complete), rather than Tune's restore of its
    # saved experiment: an interruption while Tune writes that state (a SIGKILL, a crash) can
    # leave it empty, and Tune then restores the trials without their config.
    tuner = tune.Tuner(
        trainable,
        param_space={"seed": tune.grid_search([int(s) for s in seeds])},
        run_config=tune.RunConfig(name="tune", storage_path=str(root), verbose=0),
    )
    results = tuner.fit()
    errors = results.errors
    if errors:
        raise RuntimeError(f"{len(errors)} Ray trial(s) failed; the first: {errors[0]}")
    return [d / "checkpoint.pt" for d in member_dirs(root, seeds)]


SEARCH_KINDS = ("uniform", "loguniform", "choice", "randint")


def load_space(path: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """A search-space file: ``[search]`` (``num_samples``, ``seeds``, ``episodes``,
    ``algorithm`` = ``random`` | ``optuna``) and ``[space.FIELD]`` tables, each with one of
    ``uniform = [lo, hi]``, ``loguniform = [lo, hi]``, ``randint = [lo, hi]``, ``choice = [...]``
    over a field of the algorithm's config. Returns ``(search options, space)`` as plain data."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"{path}: not a readable TOML search space ({e})") from None
    search = {"num_samples": 8, "seeds": "0-2", "episodes": 4, "algorithm": "random"} | data.get("search", {})
    space = data.get("space", {})
    if not space:
        raise ValueError(f"{path}: no [space.FIELD] tables")
    for name, spec in space.items():
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in SEARCH_KINDS:
            raise ValueError(f"{path}: [space.{name}] needs exactly one of {', '.join(SEARCH_KINDS)}")
    return search, space


def _tune_domain(spec: dict[str, Any]) -> Any:
    from ray import tune

    kind, args = next(iter(spec.items()))
    if kind == "choice":
        return tune.choice(list(args))
    lo, hi = args
    return {"uniform": tune.uniform, "loguniform": tune.loguniform, "randint": tune.randint}[kind](lo, hi)


def tune_hyperparameters(algo: str, config: Any, space_file: str | Path, out: str | Path, address: str | None = None) -> dict:
    """Searches the space in ``space_file`` (see :func:`load_space`); returns the best trial's
    config overrides and objective. Each trial writes its population under ``out/tune/``."""
    search, space = load_space(space_file)
    fields = {f.name for f in dataclasses.fields(config)}
    unknown = sorted(set(space) - fields)
    if unknown:
        raise ValueError(f"{space_file}: {', '.join(unknown)} not fields of the {algo} config")
    seeds = parse_seeds(str(search["seeds"]))
    _init(address)
    from ray import tune

    root = Path(out).resolve()
    episodes = int(search["episodes"])
    trainer = _trainer(algo)  # here: a worker knows a registered trainer only from the closure

    def trainable(params: dict[str, Any]) -> None:
        from cdrl import agents, statistics
        from cdrl.evaluation import evaluate_members

        cfg = _one_thread(config, **params)
        trial_dir = Path(tune.get_context().get_trial_dir())
        paths = trainer.train(cfg, trial_dir, seeds=seeds, progress=False)
        policies = [agents.load(p) for p in paths]
        import numpy as np

        # Every seed's held-out episodes on each scenario it trained on (a mixture's parts alike).
        scores = []
        for part in scenarios.parts_of(cfg.scenario):
            runs = evaluate_members(policies, part, episodes=episodes, seed=cfg.eval_seed, record_series=False, progress=False)
            scores.append(np.stack([r.per_episode["utility"] for r in runs]))
        tune.report({"utility_iqm": statistics.iqm(np.concatenate(scores, axis=1)).mean})

    search_alg = None
    if search["algorithm"] == "optuna":
        try:
            from ray.tune.search.optuna import OptunaSearch
        except ImportError as e:
            raise ValueError("algorithm = 'optuna' needs optuna: pip install optuna") from e
        search_alg = OptunaSearch()
    tuner = tune.Tuner(
        tune.with_resources(trainable, {"cpu": 1}),
        param_space={k: _tune_domain(v) for k, v in space.items()},
        tune_config=tune.TuneConfig(
            metric="utility_iqm", mode="max", num_samples=int(search["num_samples"]), search_alg=search_alg
        ),
        run_config=tune.RunConfig(name="tune", storage_path=str(root), verbose=0),
    )
    best = tuner.fit().get_best_result()
    return {"config": best.config, "utility_iqm": (best.metrics or {}).get("utility_iqm"), "path": best.path}
