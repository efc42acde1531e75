"""The Rust extension ``cdrl._core``: the simulated radar (``crates/radar_core``) behind a thin
PyO3 layer. This stub is its documentation and its types (``mypy.stubtest`` holds it to the
compiled module in ``make test``).

Symbols, as in [the radar model](../model.md): ``M`` envs in a batch (``num_envs``), ``N`` track
slots (``max_tracks``), ``T`` slots of a rollout, ``T0`` the revisit interval (s), ``τ`` a dwell
time (s), ``λ`` the Lagrange multiplier. An observation row has ``O`` entries: ``2N + 1`` for
``"centralized"`` (``[w_n c_n]``, ``[τ_n]``, ``λ_{t+1}``), shape ``(M, O)``; ``"per_target"``
gives one row of ``2N + 2`` per track slot, shape ``(M, N, 2N + 2)``. Arrays are float64 unless
said otherwise; every array returned is a fresh numpy array the caller owns.

Most users want :class:`cdrl.envs.vector.RadarVectorEnv`, the gymnasium vector env over
:class:`VecEnv`.
"""

from collections.abc import Sequence
from typing import Any, TypedDict, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "MAX_COLLECT_BYTES",
    "MAX_ENVS",
    "MAX_THREADS",
    "STEP_OUTPUTS",
    "ActionError",
    "ConfigError",
    "DetectionTable",
    "ExtendedKalmanFilter",
    "ReplayEnv",
    "RolloutPolicy",
    "Scenario",
    "VecEnv",
    "__version__",
    "associate",
    "gospa",
    "level_dwell_times",
    "oa_dwell_times",
    "oa_track_cost",
    "observation_segments",
    "observation_shape",
    "shnidman_snr_db",
]

__version__: str

class ConfigError(ValueError):
    """An invalid scenario: names the offending field and value."""

class ActionError(ValueError):
    """An action that cannot be executed (wrong shape, NaN, infinite or negative dwell time)."""

MAX_ENVS: int
"""The most envs in one batch (about 4 GiB of state at the train scenario's size)."""
MAX_THREADS: int
"""The most worker threads of one batch."""
MAX_COLLECT_BYTES: int
"""The most output bytes one :meth:`VecEnv.collect` call may allocate; longer rollouts go in
chunks (:meth:`VecEnv.bytes_per_slot` says how many slots fit)."""
STEP_OUTPUTS: list[tuple[str, str]]
"""Every step output's name and width ("env", "track_slot" or "observation"), in order."""

class _StepOutputs(TypedDict):
    """What ``step`` returns: one array per output of the core's table (``radar_core::outputs``),
    env axis first; :meth:`VecEnv.collect` puts a slot axis ``T`` before it. A :class:`VecEnv`
    built with ``outputs`` returns only those keys. Type-only: the dict is a plain dict."""

    observations: npt.NDArray[np.float64]
    """``(M, O)`` observations (``(M, N, 2N + 2)`` per target): what the next action sees."""
    rewards: npt.NDArray[np.float64]
    """``(M,)`` rewards ``r_t = U_t − λ_t (Σ τ_n / T0 − Θmax)``."""
    terminations: npt.NDArray[np.bool_]
    """``(M,)`` bool, always false: the task has no terminal state."""
    truncations: npt.NDArray[np.bool_]
    """``(M,)`` bool: the episode reached its length."""
    resets: npt.NDArray[np.bool_]
    """``(M,)`` bool: this call reset the env (its autoreset) instead of stepping it."""
    utility: npt.NDArray[np.float64]
    """``(M,)`` utilities ``U_t = −Σ w_n c_n − β N_miss``."""
    tracking_cost: npt.NDArray[np.float64]
    """``(M,)`` weighted tracking costs ``Σ w_n c_n`` (m²)."""
    n_miss: npt.NDArray[np.int64]
    """``(M,)`` int64: true targets without a confirmed track."""
    budget_fraction: npt.NDArray[np.float64]
    """``(M,)`` executed budget fractions ``Σ τ_n / T0``."""
    requested_fraction: npt.NDArray[np.float64]
    """``(M,)`` requested budget fractions (the raw action's sum over ``T0``)."""
    lagrange_multiplier: npt.NDArray[np.float64]
    """``(M,)`` the multiplier ``λ_t`` that priced the reward."""
    targets_present: npt.NDArray[np.int64]
    """``(M,)`` int64: true targets present."""
    tracks: npt.NDArray[np.int64]
    """``(M,)`` int64: confirmed tracks."""
    confirmations: npt.NDArray[np.int64]
    """``(M,)`` int64: tracks confirmed this step."""
    rejected_measurements: npt.NDArray[np.int64]
    """``(M,)`` int64: measurements the filter rejected as numerically unusable this step (normally 0)."""
    max_track_cost: npt.NDArray[np.float64]
    """``(M,)`` the largest unweighted track cost ``max c_n`` of this step (m²; 0 with no track)."""
    lost_tracks: npt.NDArray[np.int64]
    """``(M,)`` int64: tracks the deletion rule ended this step (docs/model.md §5; exits of their targets aside)."""
    gospa: npt.NDArray[np.float64]
    """``(M,)`` GOSPA (m; ``p = 2``, ``α = 2``) between the tracks and the truth after this step
    (docs/model.md §11; 0 where the scenario does not score it)."""
    gospa_localisation: npt.NDArray[np.float64]
    """``(M,)`` GOSPA's localisation part ``Σ d²`` (m²)."""
    gospa_missed: npt.NDArray[np.float64]
    """``(M,)`` GOSPA's missed-target part, ``c²/2`` per target without a track within the cut-off (m²)."""
    gospa_false: npt.NDArray[np.float64]
    """``(M,)`` GOSPA's false-track part, ``c²/2`` per track without a target within the cut-off (m²)."""
    track_swaps: npt.NDArray[np.int64]
    """``(M,)`` int64: tracks whose GOSPA assignment moved to another target this step."""
    association_fallbacks: npt.NDArray[np.int64]
    """``(M,)`` int64: JPDA dwells past ``association.max_joint_events``, associated by GNN instead."""
    confirmed_target_id: npt.NDArray[np.int64]
    """``(M, N)`` int64: the target of each confirmation this step, in order (−1: a false track or none)."""
    confirmed_initiation_slots: npt.NDArray[np.int64]
    """``(M, N)`` int64: ``T_init`` (slots) of each confirmation this step (−1: unknown or none)."""
    scan_time_s: npt.NDArray[np.float64]
    """``(M,)`` scan times ``τ_s = T0 − Σ τ_n`` (s)."""
    executed_dwells: npt.NDArray[np.float64]
    """``(M, N)`` dwell times executed this step (s, by track slot: empty slots zeroed, a sum over ``T0`` scaled to ``T0``)."""
    active: npt.NDArray[np.bool_]
    """``(M, N)`` bool: whether each track slot holds a track for the next action."""

@final
class Scenario:
    """A validated radar scenario: every parameter of [the model](../model.md), read from TOML
    (the files in ``cdrl/scenarios/``; :func:`cdrl.scenarios.load` finds them by name).
    Pickles as its TOML text."""

    @staticmethod
    def from_toml(text: str, overrides: list[tuple[str, str]] = ...) -> Scenario:
        """Parses and validates TOML ``text``; ``overrides`` are ``(dotted key, TOML literal)``
        pairs applied first, e.g. ``("measurement.snr0", "1.0")``. Raises :class:`ConfigError`
        naming the offending field and value."""
    @staticmethod
    def fields() -> list[tuple[str, str, str]]:
        """Every field of the scenario's sections, in order: ``(dotted key, default as a TOML
        literal, doc)``, from their one declaration in the core (``config_section!``)."""
    def to_toml(self) -> str:
        """Every field as TOML, defaults included: ``from_toml`` of it is an equal scenario."""
    def __reduce__(self) -> tuple[Any, tuple[str, list[tuple[str, str]]]]: ...
    @property
    def name(self) -> str:
        """The scenario's name (``"train"``, ``"case1"``, …)."""
    @property
    def max_tracks(self) -> int:
        """Number of track slots ``N``."""
    @property
    def revisit_interval_s(self) -> float:
        """Revisit interval ``T0`` (s): one slot."""
    @property
    def episode_slots(self) -> int:
        """Slots per episode."""
    @property
    def dwell_levels(self) -> int:
        """Number of discrete dwell levels ``L`` (evenly spaced on ``[0, T0]``)."""
    @property
    def budget_limit(self) -> float:
        """Budget limit ``Θmax``: the largest mean share ``Σ τ_n / T0`` of a slot."""
    @property
    def initial_lagrange_multiplier(self) -> float:
        """Initial dual variable ``λ0``."""
    @property
    def randomizes(self) -> bool:
        """Whether episodes draw their own weights or interference regions (``[randomize]``)."""
    @property
    def scores_gospa(self) -> bool:
        """Whether steps score GOSPA and track swaps (``[association]``: any rule but ``truth``, or ``score = true``)."""

@final
class VecEnv:
    """A batch of ``M`` radars of one scenario, stepped in parallel with the GIL released.

    Env ``m`` draws only from its own random stream ``(seed, m)``, so every result is
    bit-identical whatever ``num_threads`` is. Autoreset follows gymnasium's ``NEXT_STEP``
    mode: an env that ends its episode in one step returns its last observation; the next
    :meth:`step` ignores its action, resets it and says so in ``resets``.

    Example:

        >>> import numpy as np
        >>> from cdrl import _core, scenarios
        >>> env = _core.VecEnv(scenarios.load("train"), num_envs=8, seed=0)
        >>> env.reset().shape  # (M, 2N + 1)
        (8, 11)
        >>> out = env.step(env.baseline_actions("oa", np.array([0.9]), np.array([0.0])))
        >>> out["rewards"].shape, out["executed_dwells"].shape
        ((8,), (8, 5))
    """

    def __new__(
        cls,
        scenario: Scenario,
        num_envs: int,
        seed: int = 0,
        observation: str = "centralized",
        num_threads: int | None = None,
        outputs: Sequence[str] | None = None,
    ) -> VecEnv:
        """``num_envs`` radars of ``scenario``; ``observation`` is ``"centralized"`` (one
        ``2N + 1`` row per env) or ``"per_target"`` (one ``2N + 2`` row per track slot);
        ``num_threads`` workers (``None``: one per core, at most :data:`MAX_THREADS`).
        ``outputs`` names the step outputs :meth:`step` returns (default: every one of
        :data:`STEP_OUTPUTS`; it must name ``observations``, which a reset returns too); the
        others are neither allocated nor filled."""
    @property
    def num_envs(self) -> int:
        """``M``, the number of envs."""
    @property
    def max_tracks(self) -> int:
        """``N``, the number of track slots (the action's width)."""
    @property
    def num_threads(self) -> int:
        """The worker threads that step the batch."""
    @property
    def observation_shape(self) -> list[int]:
        """The observations' shape, env axis first: ``[M, 2N + 1]`` or ``[M, N, 2N + 2]``."""
    @property
    def dwell_levels(self) -> npt.NDArray[np.float64]:
        """``(L,)`` the dwell time (s) of each discrete level :meth:`step_levels` takes."""
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float64]:
        """Resets every env (``seed``: env ``m`` restarts stream ``(seed, m)``; ``None``
        continues each stream) and returns the first observations, ``(M, O)``."""
    def reset_groups(self, seeds: list[int]) -> npt.NDArray[np.float64]:
        """Resets every env with one base seed per group of ``M / len(seeds)`` consecutive envs
        (env ``j`` of group ``g`` restarts stream ``(seeds[g], j)``: a population's members
        each see their own seed's episodes); returns the observations, ``(M, O)``."""
    def reset_some(self, mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
        """Resets the envs where ``mask`` (``(M,)`` bool) is true, each on its continuing
        stream; returns every env's observation, ``(M, O)``."""
    def step(self, actions: npt.NDArray[np.float64]) -> _StepOutputs:
        """Steps every env one slot with dwell times ``actions`` (s), ``(M, N)`` float64, by
        track slot. Entries of empty track slots are ignored and a row summing over ``T0`` is
        scaled to ``T0``; a NaN, infinite or negative entry raises :class:`ActionError` and
        nothing is stepped. Returns the step outputs, each with the env axis first."""
    def step_levels(self, levels: npt.NDArray[np.int64]) -> _StepOutputs:
        """:meth:`step` with discrete dwell levels in ``0..L``, ``(M, N)`` int64 (level ``k``
        is ``dwell_levels[k]`` seconds)."""
    def check_actions(self, actions: npt.NDArray[np.float64]) -> None:
        """Raises the error :meth:`step` would raise for ``actions``, without stepping."""
    def check_levels(self, levels: npt.NDArray[np.int64]) -> None:
        """Raises the error :meth:`step_levels` would raise for ``levels``, without stepping."""
    def baseline_actions(
        self, baseline: str, track_fractions: npt.NDArray[np.float64], prices: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """The dwell times (s), ``(M, N)``, that a baseline (``"ea"``, ``"da"`` or ``"oa"``)
        picks for every env's next slot. ``track_fractions`` (δ ∈ [0, 1], the share of ``T0``
        the tracks may take) and ``prices`` (m² of weighted tracking cost per second of dwell,
        ≥ 0, OA only: a floor on OA's multiplier; 0 is plain OA) each hold one value for all
        envs or one per env."""
    def lagrange_multipliers(self) -> npt.NDArray[np.float64]:
        """``(M,)`` every env's current λ (the multiplier that prices the next action)."""
    def set_lagrange_multipliers(self, values: npt.NDArray[np.float64]) -> None:
        """Sets every env's λ (``(M,)``, finite and ≥ 0), e.g. to resume training."""
    def tracks(self) -> dict[str, npt.NDArray[Any]]:
        """The confirmed tracks by track slot: ``active`` ``(M, N)`` bool, ``state``
        ``(M, N, 4)`` (``[x, y, ẋ, ẏ]``, m and m/s), ``covariance`` ``(M, N, 4, 4)``,
        ``target_id`` ``(M, N)`` (−1 for a false track or an empty slot), ``cost`` (m²) and
        ``weight`` ``(M, N)``."""
    def targets(self) -> list[dict[str, npt.NDArray[Any]]]:
        """The truth targets, one dict per env: ``id`` ``(K,)``, ``state`` ``(K, 4)`` (m,
        m/s), ``age`` ``(K,)`` (slots) and ``first_slot`` ``(K,)`` for its ``K`` targets."""
    def episode_features(self) -> list[str]:
        """Each env's current weights rule and interference regions as TOML text (the
        scenario's, unless its ``[randomize]`` section drew them for this episode)."""
    def slots(self) -> npt.NDArray[np.int64]:
        """``(M,)`` the slot index of every env (the next step simulates this slot)."""
    def tentative_buffers(self) -> npt.NDArray[np.int64]:
        """``(M,)`` the tentative initiation buffers of every env: detections the radar is
        still confirming (a confirmed buffer waiting for a free track slot does not count)."""
    def bytes_per_slot(self, outputs: Sequence[str] | None = None) -> int:
        """Bytes one slot of :meth:`collect` allocates for the whole batch: the step outputs
        named in ``outputs`` (default: every one) and the executed actions."""
    def observations(self) -> npt.NDArray[np.float64]:
        """``(M, O)`` the current observation of every env (what the last step or reset
        returned)."""
    def pending_resets(self) -> npt.NDArray[np.bool_]:
        """``(M,)`` bool: whether each env waits for its autoreset (it ended an episode in the
        last step)."""
    def collect(
        self, policy: RolloutPolicy, slots: int, outputs: Sequence[str] | None = None
    ) -> tuple[npt.NDArray[np.float64], _StepOutputs]:
        """Steps every env ``slots`` slots (``T``) under a built-in ``policy`` without returning
        to Python between slots (the GIL released throughout). Returns the executed actions,
        ``(T, M, N)`` seconds, and the step outputs as :meth:`step` returns them with a
        leading slot axis (``observations`` ``(T, M, O)``, ``rewards`` ``(T, M)``, …), only
        those named in ``outputs`` (default: every one). At most :data:`MAX_COLLECT_BYTES` per
        call; ``ValueError`` says how many slots fit."""
    def get_state(self) -> bytes:
        """The whole simulation state as bytes (CBOR): random stream positions, truth, tracks,
        initiation buffers, λ, slots and pending autoresets."""
    def set_state(self, state: bytes) -> None:
        """Restores a state from :meth:`get_state` of a batch of the same scenario and size; a
        ``ValueError`` says why a state does not fit, and then nothing changes."""

@final
class RolloutPolicy:
    """A policy the core runs by itself in :meth:`VecEnv.collect`, with no Python between
    slots: a baseline, constant dwell times, or uniform random ones."""

    @staticmethod
    def baseline(rule: str, track_fractions: npt.NDArray[np.float64]) -> RolloutPolicy:
        """``"ea"``, ``"da"`` or ``"oa"`` at tracking fraction δ (``track_fractions``: one
        value, or one per env)."""
    @staticmethod
    def constant(dwells: npt.NDArray[np.float64]) -> RolloutPolicy:
        """The same dwell times (s, ``(N,)``: one per track slot) in every env and slot."""
    @staticmethod
    def uniform(low: float, high: float, seed: int, num_envs: int) -> RolloutPolicy:
        """Dwell times uniform on ``[low, high)`` s; env ``m`` draws from its own stream
        ``(seed, m)``, kept between :meth:`VecEnv.collect` calls."""

@final
class ReplayEnv:
    """One radar replaying given uniforms (each in [0, 1)) and standard normals in the core's
    documented draw order, with a one-env :class:`VecEnv`'s interface (``M = 1``): what lets
    the numpy reference (:mod:`cdrl.reference`) be checked against the core step by step."""

    def __new__(
        cls,
        scenario: Scenario,
        uniforms: npt.NDArray[np.float64],
        normals: npt.NDArray[np.float64],
        observation: str = "centralized",
    ) -> ReplayEnv:
        """A radar of ``scenario`` drawing from ``uniforms`` and ``normals`` (1-D) in order; its
        first episode starts here. Running out of either raises ``ValueError``."""
    @property
    def num_envs(self) -> int:
        """1."""
    @property
    def max_tracks(self) -> int:
        """``N``, the number of track slots."""
    @property
    def consumed(self) -> tuple[int, int]:
        """Draws consumed so far: ``(uniforms, normals)``."""
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float64]:
        """Starts a new episode on the continuing noise sequence (the first call after
        construction returns the episode the constructor started); a replay takes no seed."""
    def step(self, actions: npt.NDArray[np.float64]) -> _StepOutputs:
        """One step with dwell times (s), ``(1, N)``; as :meth:`VecEnv.step`."""
    def step_levels(self, levels: npt.NDArray[np.int64]) -> _StepOutputs:
        """One step with dwell levels in ``0..L``, ``(1, N)`` int64; as :meth:`VecEnv.step_levels`."""
    def baseline_actions(
        self, baseline: str, track_fractions: npt.NDArray[np.float64], prices: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """The dwell times (s), ``(1, N)``, a baseline picks for the next slot; as
        :meth:`VecEnv.baseline_actions`."""
    def lagrange_multipliers(self) -> npt.NDArray[np.float64]:
        """``(1,)`` the current λ."""
    def tracks(self) -> dict[str, npt.NDArray[Any]]:
        """The confirmed tracks, as :meth:`VecEnv.tracks` with ``M = 1``."""
    def targets(self) -> list[dict[str, npt.NDArray[Any]]]:
        """The truth targets, as :meth:`VecEnv.targets` with ``M = 1``."""
    def slots(self) -> npt.NDArray[np.int64]:
        """``(1,)`` the slot index (the next step simulates this slot)."""

@final
class DetectionTable:
    """The paper's Pd lookup table: Pd = 0.01 … 0.99 in steps of 0.01 against the required SNR
    (dB) from Shnidman's equation ([the model](../model.md), §4)."""

    def __new__(cls, pfa: float = 1e-3, n_pulses: int = 1, swerling: int = 1) -> DetectionTable:
        """The table at false-alarm probability ``pfa``, ``n_pulses`` pulses and Swerling case
        ``swerling`` (0 to 4)."""
    @property
    def pd_levels(self) -> npt.NDArray[np.float64]:
        """``(99,)`` the detection probabilities of the entries."""
    @property
    def snr_db(self) -> npt.NDArray[np.float64]:
        """``(99,)`` the required SNR (dB) of the entries, strictly increasing."""
    def pd(self, snr_db: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Pd of each SNR (dB) in ``snr_db``, by nearest neighbour in dB: 0 more than half a
        step below the first entry, 0.99 at or above the last."""

@final
class ExtendedKalmanFilter:
    """The extended Kalman filter of one track: state ``x = [x, y, ẋ, ẏ]`` (m, m/s) and
    measurement ``z = [range_m, azimuth_rad]``, the code the env runs."""

    def __new__(cls, x: npt.NDArray[np.float64], P: npt.NDArray[np.float64]) -> ExtendedKalmanFilter:
        """A filter at state ``x`` ``(4,)`` with covariance ``P`` ``(4, 4)``, symmetric."""
    def predict(self, dt: float, process_noise: float) -> None:
        """Constant-velocity prediction over ``dt`` seconds with white-acceleration variance
        ``process_noise`` (``σ²_w``, m²/s⁴)."""
    def update(self, z: npt.NDArray[np.float64], R: npt.NDArray[np.float64]) -> None:
        """Joseph-form update with ``z = [range_m, azimuth_rad]`` ``(2,)`` and the measurement
        noise ``R`` ``(2, 2)``, diagonal (m², rad²); H is evaluated at the predicted state."""
    @property
    def x(self) -> npt.NDArray[np.float64]:
        """``(4,)`` the state estimate (a copy)."""
    @property
    def P(self) -> npt.NDArray[np.float64]:
        """``(4, 4)`` the covariance (a copy)."""

def associate(
    rule: str,
    means: npt.NDArray[np.float64],
    covariances: npt.NDArray[np.float64],
    measurements: npt.NDArray[np.float64],
    noise_variances: npt.NDArray[np.float64],
    *,
    gate_probability: float,
    detection_probability: float,
    clutter_density: float,
    max_joint_events: int = 4096,
) -> dict[str, Any]:
    """Associates one dwell's returns to a cluster of tracks and updates them, as a dwell under
    ``[association]`` does (docs/model.md §11).

    ``rule`` is ``"gnn"`` or ``"jpda"``; ``means`` ``(k, 4)`` (m, m/s) and ``covariances``
    ``(k, 4, 4)`` are the tracks' predictions; ``measurements`` ``(m, 2)`` (range m, azimuth
    rad) the returns, with diagonal ``noise_variances`` ``(m, 2)`` (m², rad²). A return is
    gated below the χ² quantile of ``gate_probability``; ``clutter_density`` is per m·rad.
    Returns ``means``, ``covariances`` (posteriors; a coasting track's prior), ``took`` (k
    flags), ``marginals`` (``(k, m + 1)`` JPDA probabilities, column 0 no return; empty under
    GNN or after a fallback), ``assignment`` (GNN's return per track or −1), ``rejected`` and
    ``fallback``."""

def gospa(tracks: npt.NDArray[np.float64], truths: npt.NDArray[np.float64], cutoff_m: float) -> dict[str, Any]:
    """GOSPA (``p = 2``, ``α = 2``) between track positions ``(n, 2)`` and true positions
    ``(m, 2)`` (m): ``distance`` (m), its parts ``localisation``, ``missed`` and ``false`` (m²)
    and ``assignment`` (each track's truth within ``cutoff_m``, or −1)."""

def shnidman_snr_db(
    pd: npt.NDArray[np.float64], pfa: float = 1e-3, n_pulses: int = 1, swerling: int = 1
) -> npt.NDArray[np.float64]:
    """The single-pulse SNR (dB) Shnidman's equation requires for each detection probability in
    ``pd``: 18.548 dB for Pd = 0.9, Pfa = 1e-3, one pulse, Swerling 1."""

def oa_dwell_times(
    predicted_ranges_m: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64],
    budget_s: float,
    scenario: Scenario,
    noise_multipliers: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.float64]:
    """OA's dwell times (s) for tracks at ``predicted_ranges_m`` (m) with ``weights``, sharing
    ``budget_s`` seconds: the allocation that minimises the weighted sum of the tracks'
    steady-state costs (:func:`oa_track_cost`). ``noise_multipliers`` scale each track's
    measurement noise (interference; default 1). All three arrays have one entry per track."""

def oa_track_cost(dwell_s: float, predicted_range_m: float, scenario: Scenario, noise_multiplier: float = 1.0) -> float:
    """OA's steady-state position cost ``c(τ)`` (m²) of one track at ``predicted_range_m`` (m)
    dwelt on for ``dwell_s`` seconds each slot: the function OA minimises."""

def observation_shape(scenario: Scenario, observation: str) -> list[int]:
    """One env's observation shape: ``[2N + 1]`` (``"centralized"``) or ``[N, 2N + 2]``
    (``"per_target"``)."""

def observation_segments(observation: str, max_tracks: int) -> list[tuple[str, int, int]]:
    """The named segments ``(name, start, length)`` of one observation row, in order: the
    centralized row is ``weighted_cost`` (``w_n c_n``, m², ``N``), ``dwell_s`` (the executed
    ``τ_n``, s, ``N``) and ``multiplier`` (``λ_{t+1}``, 1); a per-target row puts its track
    slot's ``own_weighted_cost`` first. The one declaration of the layout."""

def level_dwell_times(revisit_interval_s: float, levels: int) -> list[float]:
    """The dwell time (s) of each of ``levels`` dwell levels, evenly spaced on
    ``[0, revisit_interval_s]``."""
