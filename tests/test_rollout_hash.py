"""A 1000-step rollout of EA, DA and OA on every scenario, hashed: refactors of the simulator
must leave every bit of it unchanged. The pinned digest was computed before the architecture
rework (step-output table, roles moved out of the slot, generic batch) and after it, with the
same result; it was re-pinned once since, when the case calibration rewrote the case files
(docs/case-calibration.md). It depends on the platform's libm (transcendental functions): this
is the digest of x86-64 Linux with glibc, the machines the project's CI runs on; elsewhere the
test is skipped rather than failed."""

from __future__ import annotations

import hashlib
import platform

import numpy as np
import pytest

import cdrl

KEYS = (
    "utility",
    "tracking_cost",
    "n_miss",
    "budget_fraction",
    "requested_fraction",
    "lagrange_multiplier",
    "targets_present",
    "tracks",
    "confirmations",
    "confirmed_target_id",
    "confirmed_initiation_slots",
    "resets",
    "cost",
)
DIGEST = "9a444680b1834a02935f0be2d6651ed71b6f638a03e41cecc2e986032eac0911"


@pytest.mark.skipif(
    platform.machine() != "x86_64" or platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
    reason="the pinned digest is x86-64 Linux glibc's",
)
def test_a_fixed_seed_rollout_is_bit_identical_to_the_pinned_one() -> None:
    h = hashlib.sha256()
    for scenario in ("train", "case1", "case2", "case3_slow", "case3_fast", "case4"):
        for rule in ("ea", "da", "oa"):
            env = cdrl.RadarVectorEnv(4, scenario, seed=2026, num_threads=1, time={"episode_slots": 400})
            obs, _ = env.reset()
            h.update(obs.tobytes())
            for _ in range(1000):
                a = env.baseline_actions(rule, 0.9)
                obs, r, _, _, info = env.step(a)
                h.update(a.tobytes())
                h.update(obs.tobytes())
                h.update(r.tobytes())
                for k in KEYS:
                    h.update(np.ascontiguousarray(info[k], dtype=np.float64).tobytes())
    assert h.hexdigest() == DIGEST
