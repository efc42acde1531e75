"""Rollout datasets on disk: Parquet (one row per transition) and Minari (one entry per
episode), each with a header from which the dataset can be regenerated.

The layout is in ``docs/results-format.md``. A dataset is written in shards: shard ``k`` runs
its own batch of envs seeded from ``numpy.random.SeedSequence(seed).spawn(shards)[k]``, so
shards never share random streams, and the same ``(seed, shards)`` gives the same dataset
whether the shards run one after another here or as Ray tasks (``ray=True``).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cdrl import files, names, scenarios
from cdrl._core import Scenario
from cdrl._core import __version__ as core_version
from cdrl.envs.single import env_spec
from cdrl.envs.spaces import action_space, canonical_observation, observation_space
from cdrl.policies import Policy, action_space_of
from cdrl.rollouts.collect import BUILT_IN, PolicySpec, RolloutBatch, iter_collect
from cdrl.rollouts.episodes import INFO_COLUMNS, Episode, Transitions, episodes, episodes_per_env, slots_for
from cdrl.scenarios import DEFAULT_TRACK_FRACTION

FORMATS = ("parquet", "minari")
# The leading underscore keeps the header out of what Arrow (pyarrow, pandas) reads as the
# dataset's files: it skips names starting with "_" or ".", so read_table(folder) works.
HEADER_FILE = "_dataset.json"
#: The header's name in datasets written before it had the underscore (still read).
LEGACY_HEADER_FILE = "dataset.json"
FORMAT_NAME = "cdrl rollouts 1"


def _id_stem(policy: str) -> str:
    """A Minari id's policy part: ``oa``, ``dqn-seed0``, ``dqn-seed0-levels``."""
    agent, sep, rest = policy.partition(":")
    return f"{agent}-seed{rest.replace(':', '-')}" if sep else policy


def shard_seeds(seed: int, shards: int) -> list[int]:
    """The base seed of each shard: independent ``SeedSequence`` children of ``seed``."""
    children = np.random.SeedSequence(seed).spawn(shards)
    return [int(c.generate_state(1, np.uint64)[0]) for c in children]


@dataclasses.dataclass(frozen=True)
class DatasetSpec:
    """Everything a dataset is made from; stored as its header, so it regenerates it."""

    policy: str
    scenario_toml: str
    num_envs: int
    episodes: int
    seed: int
    shards: int = 1
    track_fraction: float = DEFAULT_TRACK_FRACTION
    chunk: int | None = None
    observation: str = "centralized"
    """The observation the policy reads and the data hold (``per_target`` for the DQN agents)."""
    action_space: str = "seconds"
    """Its actions: dwell times (s) or dwell ``levels``."""

    def header(self) -> dict[str, Any]:
        return {
            "format": FORMAT_NAME,
            "cdrl_version": core_version,
            **dataclasses.asdict(self),
            "shard_seeds": shard_seeds(self.seed, self.shards),
            "shard_episodes": episodes_per_env(self.episodes, self.shards).tolist(),
        }

    @staticmethod
    def from_header(header: dict[str, Any]) -> DatasetSpec:
        if header.get("format") != FORMAT_NAME:
            raise ValueError(f"not a cdrl rollout dataset header (format {header.get('format')!r})")
        fields = {f.name for f in dataclasses.fields(DatasetSpec)}
        return DatasetSpec(**{k: v for k, v in header.items() if k in fields})

    def scenario(self) -> Scenario:
        return Scenario.from_toml(self.scenario_toml)


def _active_envs(spec: DatasetSpec, count: int) -> int:
    """Envs of a shard of ``count`` episodes that contribute at least one."""
    return min(spec.num_envs, count)


def _shard_batches(spec: DatasetSpec, shard: int, progress: Callable[[int], None] | None) -> Iterator[RolloutBatch]:
    seed = shard_seeds(spec.seed, spec.shards)[shard]
    count = int(episodes_per_env(spec.episodes, spec.shards)[shard])
    scenario = spec.scenario()
    slots = slots_for(count, spec.num_envs, scenario.episode_slots)
    # Env m runs stream (seed, m) whatever the batch size, so envs that would contribute no
    # episode are left out without changing the others.
    policy = names.load_policy(spec.policy, BUILT_IN)
    for batch in iter_collect(
        policy, scenario, _active_envs(spec, count), slots, seed, track_fraction=spec.track_fraction, chunk=spec.chunk
    ):
        if progress is not None:
            progress(batch.slots)
        yield batch


def _parquet_table(cols: dict[str, np.ndarray], header: dict[str, Any]) -> Any:
    import pyarrow as pa

    def column(v: np.ndarray) -> Any:
        if v.ndim == 1:
            return pa.array(v)
        flat = v.reshape(len(v), -1)
        return pa.FixedSizeListArray.from_arrays(pa.array(flat.ravel()), flat.shape[1])

    table = pa.table({k: column(v) for k, v in cols.items()})
    return table.replace_schema_metadata({"cdrl": json.dumps(header)})


def _write_parquet_shard(spec: DatasetSpec, shard: int, out: Path, progress: Callable[[int], None] | None) -> int:
    import pyarrow.parquet as pq

    header = spec.header()
    count = int(episodes_per_env(spec.episodes, spec.shards)[shard])
    active = _active_envs(spec, count)
    transitions = Transitions(active, episodes_per_env(count, spec.num_envs)[:active])
    rows = 0
    for part, batch in enumerate(_shard_batches(spec, shard, progress)):
        cols = transitions.columns(batch)
        if not len(cols["env"]):
            continue
        table = _parquet_table(cols, header)

        def write(path: Path, table: Any = table) -> None:
            pq.write_table(table, path)

        files.write_with(out / f"part-{shard:03d}-{part:05d}.parquet", write)
        rows += len(cols["env"])
    return rows


@contextmanager
def _minari_root(root: Path) -> Iterator[None]:
    """Minari finds datasets through ``MINARI_DATASETS_PATH``; set it while writing."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _buffer(episode: Episode, index: int) -> Any:
    from minari.data_collector import EpisodeBuffer

    # Minari stores one info row per observation: row 0 belongs to the reset (zeros, with the λ
    # that priced the episode's first step).
    infos = {k: np.concatenate([np.zeros_like(v[:1]), v]) for k, v in episode.infos.items()}
    infos["lagrange_multiplier"][0] = episode.infos["lagrange_multiplier"][0]
    return EpisodeBuffer(
        id=index,
        observations=episode.observations,
        actions=episode.actions,
        rewards=episode.rewards,
        terminations=episode.terminations,
        truncations=episode.truncations,
        infos=infos,
    )


def _spaces(spec: DatasetSpec) -> tuple[Any, Any]:
    """The dataset's observation and action spaces; dwell times as a float64 box (the dwells the
    core executed, unrounded; the env declares float32), levels as the env's ``MultiDiscrete``."""
    import gymnasium as gym

    scenario = spec.scenario()
    actions = action_space(scenario, spec.observation, spec.action_space)
    if isinstance(actions, gym.spaces.Box):
        actions = gym.spaces.Box(actions.low.astype(np.float64), actions.high.astype(np.float64), dtype=np.float64)
    return observation_space(scenario, spec.observation), actions


def _shard_id(dataset_id: str, shard: int, shards: int) -> str:
    if shards == 1:
        return dataset_id
    stem, _, version = dataset_id.rpartition("-v")
    return f"{stem}-shard{shard}-v{version}" if stem and version.isdigit() else f"{dataset_id}-shard{shard}"


def _write_minari_shard(
    spec: DatasetSpec, shard: int, root: Path, dataset_id: str, progress: Callable[[int], None] | None
) -> int:
    import minari

    scenario = spec.scenario()
    count = int(episodes_per_env(spec.episodes, spec.shards)[shard])
    group: list[Any] = []
    dataset = None
    written = 0
    with _minari_root(root), warnings.catch_warnings():
        # Minari recommends authors, e-mails and permalinks; the header carries provenance.
        warnings.simplefilter("ignore", UserWarning)
        for episode in episodes(_shard_batches(spec, shard, progress), spec.num_envs, count, _active_envs(spec, count)):
            group.append(_buffer(episode, written))
            written += 1
            if len(group) == 64 or written == count:
                if dataset is None:
                    obs_space, act_space = _spaces(spec)
                    dataset = minari.create_dataset_from_buffers(
                        _shard_id(dataset_id, shard, spec.shards),
                        group,
                        env=env_spec(scenario, spec.observation, spec.action_space),
                        observation_space=obs_space,
                        action_space=act_space,
                        algorithm_name=spec.policy,
                        description=f"cdrl rollouts of {spec.policy} (header under the 'cdrl' key)",
                        data_format="hdf5",
                    )
                else:
                    dataset.update_dataset_from_buffer(group)
                group = []
        if dataset is not None:
            dataset.storage.update_metadata({"cdrl": spec.header()})
    return written


def write_dataset(
    out: str | Path,
    policy: PolicySpec,
    scenario: str | Scenario = "train",
    num_envs: int = 1024,
    episodes: int | None = None,
    seed: int = 0,
    *,
    format: str = "parquet",
    dataset_id: str | None = None,
    shards: int = 1,
    track_fraction: float = DEFAULT_TRACK_FRACTION,
    chunk: int | None = None,
    ray: bool = False,
    address: str | None = None,
    progress: bool = True,
    **overrides: Any,
) -> Path:
    """Collects ``episodes`` whole episodes (default ``num_envs``) of ``policy`` (a built-in
    name: ``ea``, ``da``, ``oa``, ``random``, or a shipped agent's seed such as ``dqn:0``,
    :func:`cdrl.names.load_policy`) and writes them to ``out``, in the observation and action space the
    policy acts in (the DQN agents': per-target rows; dwell levels for ``dqn:<seed>:levels``).

    ``format="parquet"``: ``out/_dataset.json`` (the header, a name Arrow's readers skip) and ``out/part-SSS-PPPPP.parquet``,
    one row per transition. ``format="minari"``: ``out`` is Minari's datasets root, so that
    ``MINARI_DATASETS_PATH=out`` and ``minari.load_dataset(dataset_id)`` loads it (default id
    ``cdrl/<scenario>/<policy>-v0``). ``shards`` splits the work into independently seeded
    parts; ``ray=True`` runs them as Ray tasks (local, or the cluster at ``address``; the
    output folder must then be shared). Returns the dataset's folder.
    """
    if format not in FORMATS:
        raise ValueError(f"unknown format {format!r}; expected one of {', '.join(FORMATS)}")
    if not isinstance(policy, str):
        raise ValueError(
            "datasets are written for policies a header can name (ea, da, oa, random, a shipped agent's seed "
            "such as dqn:0, or dqn:0:levels); collect() takes any policy"
        )
    resolved = names.load_policy(policy, BUILT_IN)
    if not isinstance(shards, int) or shards < 1:
        raise ValueError(f"shards must be a positive integer, got {shards!r}")
    s = scenarios.load(scenario, **overrides)
    count = num_envs if episodes is None else episodes
    if not isinstance(count, int) or count < shards:
        raise ValueError(f"episodes must be an integer of at least shards = {shards}, got {episodes!r}")
    name = scenario if isinstance(scenario, str) and not str(scenario).endswith(".toml") else "custom"
    learned = resolved if isinstance(resolved, Policy) and not isinstance(resolved, str) else None
    spec = DatasetSpec(
        policy=policy.lower(),
        scenario_toml=s.to_toml(),
        num_envs=num_envs,
        episodes=count,
        seed=seed,
        shards=shards,
        track_fraction=track_fraction,
        chunk=chunk,
        observation="centralized" if learned is None else canonical_observation(learned.observation),
        action_space="seconds" if learned is None else action_space_of(learned),
    )
    given = Path(out)
    # Absolute: Minari joins its datasets root to paths it has already joined to it, so a
    # relative root came out doubled (ds/cdrl/train/ea-v0/data/ds/cdrl/...), and Ray's workers
    # need not share this process's working directory.
    out = given.absolute()
    dataset_id = dataset_id or f"cdrl/{name}/{_id_stem(spec.policy)}-v0"
    folder = given if format == "parquet" else given / dataset_id
    if format == "parquet":
        if out.exists() and any(out.glob("part-*.parquet")):
            raise ValueError(f"{given} already holds a Parquet dataset; choose another folder")
    elif (out / dataset_id).exists():
        raise ValueError(f"Minari dataset {dataset_id!r} already exists under {given}")

    with _staged(out) as stage:

        def run(shard: int, report: Callable[[int], None] | None) -> int:
            if format == "parquet":
                return _write_parquet_shard(spec, shard, stage, report)
            return _write_minari_shard(spec, shard, stage, dataset_id, report)

        _run_shards(run, spec, ray=ray, address=address, progress=progress)
        if format == "parquet":
            _publish_parquet(stage, out, spec)
        else:
            if shards > 1:
                _combine_minari(stage, dataset_id, spec)
            _publish_minari(stage, out, dataset_id)
    return folder


@contextmanager
def _staged(out: Path) -> Iterator[Path]:
    """A hidden folder inside ``out`` (made, with its parents, where missing) that a dataset is
    written into; the caller moves the finished dataset into ``out`` before the block ends. The
    folder is removed whatever happens, and on an error or Ctrl-C so are the folders made for
    ``out`` (those still empty), so that a failed run leaves nothing behind: no dataset of 0
    episodes, no shard without its header. Its name starts with ``.``, which Arrow's readers and
    Minari's listings skip."""
    made = [p for p in (out, *out.parents) if not p.exists()]  # the deepest first
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out, prefix=".cdrl-writing-"))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        for p in made:
            try:
                p.rmdir()
            except OSError:  # not empty: something else was written there meanwhile
                break
        raise
    shutil.rmtree(stage, ignore_errors=True)


def _publish_parquet(stage: Path, out: Path, spec: DatasetSpec) -> None:
    """Moves the parts written to ``stage`` into ``out``, then writes the header, the mark of a
    finished dataset; an error on the way takes the parts moved so far back out."""
    moved: list[Path] = []
    try:
        for part in sorted(stage.glob("part-*.parquet")):
            os.replace(part, out / part.name)
            moved.append(out / part.name)
        files.write_text(out / HEADER_FILE, json.dumps(spec.header(), indent=2) + "\n")
    except BaseException:
        for p in moved:
            p.unlink(missing_ok=True)
        raise


def _publish_minari(stage: Path, root: Path, dataset_id: str) -> None:
    """Moves dataset ``dataset_id`` from the datasets root ``stage`` into ``root`` (one rename),
    with the namespace files Minari keeps in each namespace folder above it where ``root`` has none."""
    from minari.namespace import NAMESPACE_METADATA_FILENAME

    parts = dataset_id.split("/")[:-1]
    for k in range(1, len(parts) + 1):
        namespace = "/".join(parts[:k])
        (root / namespace).mkdir(exist_ok=True)
        meta = stage / namespace / NAMESPACE_METADATA_FILENAME
        if meta.exists() and not (root / namespace / NAMESPACE_METADATA_FILENAME).exists():
            os.replace(meta, root / namespace / NAMESPACE_METADATA_FILENAME)
    os.replace(stage / dataset_id, root / dataset_id)


def _run_shards(
    run: Callable[[int, Callable[[int], None] | None], int],
    spec: DatasetSpec,
    *,
    ray: bool,
    address: str | None,
    progress: bool,
) -> None:
    from tqdm.auto import tqdm

    scenario = spec.scenario()
    total = sum(slots_for(int(n), spec.num_envs, scenario.episode_slots) for n in episodes_per_env(spec.episodes, spec.shards))
    if not ray:
        with tqdm(total=total, unit="slot", disable=not progress, desc="rollouts") as bar:

            def report(slots: int) -> None:
                bar.update(slots)
                rate = bar.format_dict["rate"]
                if rate:
                    bar.set_postfix_str(f"{rate * spec.num_envs / 1e6:.2f} M env-steps/s")

            for shard in range(spec.shards):
                run(shard, report)
        return
    try:
        import ray as ray_lib
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ValueError("--ray needs Ray: pip install 'cdrl[ray]'") from e
    started = not ray_lib.is_initialized()
    if started:
        ray_lib.init(address=address, include_dashboard=False, log_to_driver=False)
    try:

        def one_shard(shard: int) -> int:
            return run(shard, None)

        task: Any = ray_lib.remote(num_cpus=1)(one_shard)
        pending = [task.remote(k) for k in range(spec.shards)]
        with tqdm(total=spec.shards, unit="shard", disable=not progress, desc="rollout shards") as bar:
            while pending:
                ready, pending = ray_lib.wait(pending)
                ray_lib.get(ready)
                bar.update(len(ready))
    finally:
        if started:
            ray_lib.shutdown()


def _combine_minari(root: Path, dataset_id: str, spec: DatasetSpec) -> None:
    import minari

    with _minari_root(root), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        parts = [minari.load_dataset(_shard_id(dataset_id, k, spec.shards)) for k in range(spec.shards)]
        combined = minari.combine_datasets(parts, new_dataset_id=dataset_id)
        combined.storage.update_metadata({"cdrl": spec.header()})
        for k in range(spec.shards):
            shutil.rmtree(root / _shard_id(dataset_id, k, spec.shards))


def read_parquet(path: str | Path) -> tuple[dict[str, Any], dict[str, npt.NDArray[Any]]]:
    """A Parquet rollout dataset as its header and one numpy array per column (observations
    reshaped to the scenario's observation shape), rows in shard, then slot, then env order."""
    import pyarrow as pa
    import pyarrow.dataset as pads

    folder = Path(path)
    header_file = folder / HEADER_FILE
    if not header_file.exists() and (folder / LEGACY_HEADER_FILE).exists():
        header_file = folder / LEGACY_HEADER_FILE
    if not header_file.exists():
        raise FileNotFoundError(f"no {HEADER_FILE} in {folder}: not a cdrl Parquet dataset (or not finished)")
    header = json.loads(header_file.read_text())
    spec = DatasetSpec.from_header(header)
    table = pads.dataset(sorted(folder.glob("part-*.parquet")), format="parquet").to_table()
    obs_shape = observation_space(spec.scenario(), spec.observation).shape
    out: dict[str, npt.NDArray[Any]] = {}
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        if pa.types.is_fixed_size_list(col.type):
            flat = col.flatten().to_numpy(zero_copy_only=False)
            shape = obs_shape if "observation" in name else (col.type.list_size,)
            out[name] = flat.reshape(len(col), *shape)
        else:
            out[name] = col.to_numpy(zero_copy_only=False)
    return header, out


__all__ = ["FORMATS", "INFO_COLUMNS", "DatasetSpec", "read_parquet", "shard_seeds", "write_dataset"]
