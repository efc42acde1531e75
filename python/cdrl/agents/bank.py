"""A budget bank: the budget each env's earlier slots left unspent, and the most a slot may
track with so that the episode's mean budget never exceeds Θmax.

The constraint of the task is an average, ``Σ_t Σ τ_t / (T T0) ≤ Θmax``, but the env's dual
variable is updated from each slot alone (docs/model.md §6): a slot above Θmax raises λ even
when earlier slots left budget unspent, and λ clamped at 0 does not carry what they left. The
bank carries it. Every slot pays ``Θmax − Σ τ / T0`` into it (an empty slot pays Θmax), and a
slot may track with at most ``min(cap, Θmax + bank / H)`` of T0: spent over about ``H`` slots
and never borrowed from, and never above Θmax while the radar confirms a detection (where the
user asks for that). With ``bank ≥ 0`` throughout, the episode's mean budget is
``Θmax − bank_T / T ≤ Θmax``: the constraint holds by construction, in any scenario.

CEM-OA (:mod:`cdrl.agents.cem_oa`) keeps one bank per env of the vector env it acts in (as does
CDRL-PPO+B, an experiment outside the package: ``experiments/agents/ppo.py``).
"""

from __future__ import annotations

import math

import numpy as np

from cdrl.envs.vector import RadarVectorEnv

#: The bank (slots of T0) at which :meth:`BudgetBank.feature` reads 1: an empty stretch of
#: about 110 slots at Θmax = 0.9. The feature grows as log(1 + bank) beyond it.
FEATURE_FULL_SLOTS = 100.0


class BudgetBank:
    """Each env's saved budget between calls, emptied where an env starts an episode
    (``env.slots() == 0``), so one instance serves any number of episodes in sequence."""

    def __init__(self) -> None:
        self._saved: np.ndarray | None = None

    @property
    def saved(self) -> np.ndarray | None:
        """Each env's bank: Σ (Θmax − Σ τ / T0) over its episode so far (fractions of T0), or
        ``None`` before the first slot."""
        return self._saved

    def open(self, env: RadarVectorEnv) -> np.ndarray:
        """The bank at this slot of ``env``: sized to its envs, emptied where an episode starts."""
        if self._saved is None or self._saved.shape != (env.num_envs,):
            self._saved = np.zeros(env.num_envs)
        self._saved[env.slots() == 0] = 0.0
        return self._saved

    def limits(
        self,
        env: RadarVectorEnv,
        cap: float | np.ndarray,
        horizon_slots: float | np.ndarray = 1.0,
        while_confirming: float | np.ndarray | None = None,
    ) -> np.ndarray:
        """The most each env's next slot may track with (fraction of T0), ``min(cap, Θmax +
        bank / H)``, at least Θmax wherever ``cap`` is; with ``while_confirming``, never above
        ``min(while_confirming, Θmax)`` while the radar holds a tentative initiation buffer
        (``RadarVectorEnv.tentative_buffers``)."""
        saved = self.open(env)
        limit = env.scenario.budget_limit
        spend = np.clip(limit + saved / horizon_slots, 0.0, cap)
        if while_confirming is None:
            return spend
        # While a detection waits on the next scans, the scan keeps at least OA's 1 − Θmax: spending
        # the bank then would buy tracking with the confirmation (docs/findings.md, finding 5).
        confirming = env.tentative_buffers() > 0
        return np.where(confirming, np.minimum(np.minimum(while_confirming, limit), spend), spend)

    def pay(self, env: RadarVectorEnv, dwells_s: np.ndarray) -> None:
        """Pays the slot whose dwells (s, ``(num_envs, N)``) are ``dwells_s`` into the bank:
        ``Θmax − Σ τ / T0`` per env. Follows :meth:`open` (or :meth:`limits`) for the same slot."""
        assert self._saved is not None, "pay() follows open()"
        self._saved += env.scenario.budget_limit - np.asarray(dwells_s).sum(axis=1) / env.scenario.revisit_interval_s

    def feature(self) -> np.ndarray:
        """The bank as an input of a network, float32 ``(num_envs,)``: ``log(1 + bank) /
        log(1 + FEATURE_FULL_SLOTS)`` (0 for an empty bank). Follows :meth:`open`."""
        assert self._saved is not None, "feature() follows open()"
        return (np.log1p(np.maximum(self._saved, 0.0)) / math.log1p(FEATURE_FULL_SLOTS)).astype(np.float32)
