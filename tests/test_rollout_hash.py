"""A 1000-step rollout of EA, DA and OA on every scenario, hashed: refactors of the simulator
must leave every bit of it unchanged. The pinned digest was computed before the architecture
rework (step-output table, roles moved out of the slot, generic batch) and after it, with the
same result; it was re-pinned twice since, each time the case calibration rewrote the case files
(docs/case-calibration.md), the second time (2026-12-24) with SNR0's default moved from 2.66 to
2.492, which changes every scenario's rollout. The lost-track rule (docs/model.md §5, the default
since 2026-12-24) left it as it was: the baselines never leave a track unmeasured, and the
rollout hashes none of the two step outputs that came with it. It depends on the platform's libm (transcendental functions): this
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
DIGEST = "c4b2c7590431983e5532e8cae1dda715e938ad737ea88e026ff5342a670b77ec"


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
