"""A readable pure-numpy implementation of one radar, written from docs/model.md and the paper.

It is the independent cross-check of the Rust core and the honest speed baseline: what a
researcher would write without cdrl. It is optimised for clarity, not speed. It reads the
same scenario files and gives the same observation, action, reward, metrics, info keys and
``tracks()``/``targets()`` inspection as :class:`cdrl.RadarEnv`.

Random draws come from its own numpy generator, or, with ``noise=(uniforms, normals)``, from
externally supplied sequences consumed in the model's documented draw order (per slot: the
dwells — two normals per measured dwell; the scan — one uniform per untracked target, two
normals per detection, one uniform for a false alarm and two more if one occurs; the truth
motion — two normals per constant-velocity target when the truth is noisy; the appearances —
one uniform per spawn try and four per spawned target). Driven by the same sequence as
``cdrl._core.ReplayEnv``, the two must agree step by step.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cdrl import scenarios
from cdrl._core import ActionError, Scenario
from cdrl.envs.spaces import canonical_observation

BOLTZMANN = 1.380649e-23


def wrap(angle: float) -> float:
    """Angle wrapped into (−π, π]."""
    if -math.pi < angle <= math.pi:
        return angle
    w = (angle + math.pi) % (2 * math.pi) - math.pi
    return w + 2 * math.pi if w <= -math.pi else w


def shnidman_snr_db(pd: float, pfa: float, n: int, swerling: int) -> float:
    """Shnidman's required single-pulse SNR (dB) (Shnidman 2002)."""
    k = {0: math.inf, 1: 1.0, 2: float(n), 3: 2.0, 4: 2.0 * n}[swerling]
    alpha = 0.0 if n < 40 else 0.25
    eta = math.sqrt(-0.8 * math.log(4 * pfa * (1 - pfa))) + math.copysign(1.0, pd - 0.5) * math.sqrt(
        -0.8 * math.log(4 * pd * (1 - pd))
    )
    x_inf = eta * (eta + 2 * math.sqrt(n / 2 + alpha - 0.25))
    if math.isinf(k):
        c = 1.0
    else:
        c1 = (((17.7006 * pd - 18.4496) * pd + 14.5339) * pd - 3.525) / k
        c2 = (math.exp(27.31 * pd - 25.14) + (pd - 0.8) * (0.7 * math.log(1e-5 / pfa) + (2 * n - 20) / 80)) / k
        c = 10 ** ((c1 if pd <= 0.872 else c1 + c2) / 10)
    return 10 * math.log10(c * x_inf / n)


class _Noise:
    """Uniforms and normals from a numpy generator or from two given sequences."""

    def __init__(self, seed: int | None, replay: tuple[Any, Any] | None) -> None:
        self.rng = np.random.default_rng(seed)
        self.replay = None if replay is None else (list(map(float, replay[0])), list(map(float, replay[1])))
        self.used = [0, 0]

    def _next(self, which: int) -> float:
        assert self.replay is not None
        seq = self.replay[which]
        if self.used[which] >= len(seq):
            raise ValueError(f"the noise sequence ran out ({self.used[0]} uniforms, {self.used[1]} normals used)")
        self.used[which] += 1
        return seq[self.used[which] - 1]

    def uniform(self) -> float:
        return self._next(0) if self.replay else float(self.rng.random())

    def normal(self) -> float:
        return self._next(1) if self.replay else float(self.rng.standard_normal())

    def uniform_in(self, lo: float, hi: float) -> float:
        return lo + (hi - lo) * self.uniform()


@dataclass
class _Target:
    id: int
    x: np.ndarray  # [x, y, vx, vy] (m, m/s)
    age: int
    first_slot: int
    max_age: int
    arc: dict[str, float] | None = None  # radius, azimuth0, rate, az_min, az_max


@dataclass
class _Track:
    x: np.ndarray
    P: np.ndarray
    target_id: int | None
    missed: int = 0
    cost: float = 0.0
    weight: float = 1.0
    unmeasured: int = 0  # consecutive slots without a measurement


@dataclass
class _Buffer:
    symbols: str  # "V" and "X", oldest first
    last: np.ndarray  # position of the last detection (m)
    last_slot: int
    previous: tuple[np.ndarray, int] | None
    target_id: int | None
    ticket: int | None = None


@dataclass
class _Detection:
    position: np.ndarray
    target_id: int | None


@dataclass
class _Step:
    metrics: dict[str, float] = field(default_factory=dict)
    confirmations: list[tuple[int, int | None, int | None]] = field(default_factory=list)  # slot, target, T_init


class ReferenceRadarEnv:
    """One radar in plain numpy. ``step(dwell_times)`` takes seconds per track slot."""

    def __init__(
        self,
        scenario: str | Scenario = "train",
        seed: int | None = None,
        observation: str = "centralized",
        noise: tuple[Any, Any] | None = None,
        **overrides: Any,
    ) -> None:
        observation = canonical_observation(observation)
        self.scenario = scenarios.load(scenario, **overrides)
        self.c = tomllib.loads(self.scenario.to_toml())
        # The reference is the paper's model; association is checked against Stone Soup instead
        # (tests/test_association_reference.py), and crossing pairs by the core's own tests.
        if self.c.get("association", {}).get("rule", "truth") != "truth":
            raise ValueError("the reference implements the paper's reliable association only (association.rule = 'truth')")
        if self.c["spawn"].get("pair_probability", 0.0) > 0.0:
            raise ValueError("the reference implements the paper's spawn model only (spawn.pair_probability = 0)")
        self.observation = observation
        self.noise = _Noise(seed, noise)
        self.N = self.c["tracker"]["max_tracks"]
        self.T0 = self.c["time"]["revisit_interval_s"]
        sw = self.c["motion"]["filter_process_noise"]
        T = self.T0
        g = np.array([[T**2 / 2, 0], [0, T**2 / 2], [T, 0], [0, T]])
        self.F = np.eye(4) + np.diag([T, T], 2)
        self.Q = sw * g @ g.T
        sc = self.c["scan"]
        self.table_pd = np.arange(1, 100) / 100
        self.table_db = np.array([shnidman_snr_db(p, sc["pfa"], sc["n_pulses"], sc["swerling"]) for p in self.table_pd])
        db = 10 ** ((sc["transmit_gain_db"] + sc["receive_gain_db"] - sc["system_loss_db"]) / 10)
        self.radar_constant = sc["transmit_power_w"] * db * sc["wavelength_m"] ** 2 * sc["rcs_m2"]
        self.radar_constant /= (4 * math.pi) ** 3 * BOLTZMANN * sc["system_temperature_k"]
        self.beams = 360.0 / sc["beam_spacing_deg"]
        labels = [t["id"] for t in self.c.get("targets", []) + self.c.get("arc_targets", []) if "id" in t]
        self.first_free_id = max(labels) + 1 if labels else 1
        self._restart()
        self._stepped = False

    # ----------------------------------------------------------------- episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode; ``seed`` re-seeds the generator (not allowed in replay mode)."""
        if seed is not None:
            if self.noise.replay:
                raise ValueError("a replayed noise sequence takes no seed")
            self.noise.rng = np.random.default_rng(seed)
        # The constructor has started an episode already: like cdrl.RadarEnv in replay mode,
        # the first reset returns it rather than drawing a new one.
        if self._stepped or seed is not None:
            self._restart()
        self._stepped = False
        return self._observation(), {"lagrange_multiplier": self.lam}

    def _restart(self) -> None:
        self.slot = 0
        self.truth: list[_Target] = []
        self.next_id = self.first_free_id
        self.tracks_: list[_Track | None] = [None] * self.N
        self.buffers: list[_Buffer] = []
        self.next_ticket = 0
        self.lam = self.c["dual"]["initial"]
        self.integral = self.lam
        self.previous_violation: float | None = None
        self.obs_cost = np.zeros(self.N)
        self.obs_dwell = np.zeros(self.N)
        self.weights, self.regions = self._draw_features()
        sp = self.c["spawn"]
        lo, hi = sp["initial_targets_min"], sp["initial_targets_max"]
        count = min(hi, lo + int(self.noise.uniform() * (hi - lo + 1))) if hi > lo else lo
        for _ in range(count):
            self.truth.append(self._spawn(0))
        self._appear(0)

    def _draw_features(self) -> tuple[dict[str, Any], list[dict[str, float]]]:
        """The episode's weights rule and interference regions (docs/model.md §9)."""
        r, sp = self.c["randomize"], self.c["spawn"]
        weights, regions = self.c["weights"], self.c.get("interference", [])
        u = self.noise.uniform
        if r["asset_weights_probability"] > 0 and u() < r["asset_weights_probability"]:
            rng, az = sp["range_min_m"] + (sp["range_max_m"] - sp["range_min_m"]) * u(), 2 * math.pi * u()
            weights = {**weights, "kind": "asset", "asset_position_m": [rng * math.cos(az), rng * math.sin(az)]}
        if r["interference_probability"] > 0 and u() < r["interference_probability"]:
            most = r["interference_regions_max"]
            count = min(most, 1 + int(u() * most)) if most > 1 else 1
            regions = []
            for _ in range(count):
                rng, az = sp["range_max_m"] * math.sqrt(u()), 2 * math.pi * u()
                lo, hi = r["interference_side_min_m"], r["interference_side_max_m"]
                w, h = lo + (hi - lo) * u(), lo + (hi - lo) * u()
                f = r["noise_factor_min"] + (r["noise_factor_max"] - r["noise_factor_min"]) * u()
                x, y = rng * math.cos(az), rng * math.sin(az)
                regions.append(
                    {"x_min_m": x - w / 2, "x_max_m": x + w / 2, "y_min_m": y - h / 2, "y_max_m": y + h / 2, "noise_factor": f}
                )
        return weights, regions

    def _take_id(self) -> int:
        self.next_id += 1
        return self.next_id - 1

    def _spawn(self, slot: int) -> _Target:
        sp = self.c["spawn"]
        r = self.noise.uniform_in(sp["range_min_m"], sp["range_max_m"])
        az = self.noise.uniform_in(0, 2 * math.pi)
        v = self.noise.uniform_in(sp["speed_min_mps"], sp["speed_max_mps"])
        heading = self.noise.uniform_in(0, 2 * math.pi)
        x = np.array([r * math.cos(az), r * math.sin(az), v * math.cos(heading), v * math.sin(heading)])
        return _Target(self._take_id(), x, 0, slot, sp["max_age_slots"])

    def _appear(self, slot: int) -> None:
        sp = self.c["spawn"]
        for t in self.c.get("targets", []):
            if t["appear_slot"] == slot:
                tid = t["id"] if "id" in t else self._take_id()
                x = np.array([*t["position_m"], *t["velocity_mps"]], dtype=float)
                self.truth.append(_Target(tid, x, 0, slot, t.get("max_age_slots", sp["max_age_slots"])))
        for a in self.c.get("arc_targets", []):
            if a["appear_slot"] == slot:
                tid = a["id"] if "id" in a else self._take_id()
                arc = {k: a[k] for k in ("radius_m", "azimuth_rad", "angular_rate_radps", "azimuth_min_rad", "azimuth_max_rad")}
                target = _Target(tid, np.zeros(4), 0, slot, a.get("max_age_slots", sp["max_age_slots"]), arc)
                target.x = self._arc_state(arc, 0.0)
                self.truth.append(target)
        if sp["enabled"] and slot % sp["interval_slots"] == 0 and self.noise.uniform() < sp["probability"]:
            self.truth.append(self._spawn(slot))

    @staticmethod
    def _arc_state(arc: dict[str, float], elapsed: float) -> np.ndarray:
        """Ping-pong on the circle: the azimuth is a triangle wave between the limits."""
        width = arc["azimuth_max_rad"] - arc["azimuth_min_rad"]
        u = (arc["azimuth_rad"] - arc["azimuth_min_rad"] + arc["angular_rate_radps"] * elapsed) % (2 * width)
        az, rate = (
            (arc["azimuth_min_rad"] + u, arc["angular_rate_radps"])
            if u <= width
            else (arc["azimuth_min_rad"] + 2 * width - u, -arc["angular_rate_radps"])
        )
        r = arc["radius_m"]
        return np.array([r * math.cos(az), r * math.sin(az), -r * rate * math.sin(az), r * rate * math.cos(az)])

    # ----------------------------------------------------------------- one slot
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (self.N,):
            raise ActionError(f"expected {self.N} dwell times, got {a.size}")
        if not np.isfinite(a).all():
            raise ActionError(f"dwell time of env 0, track slot {int(np.flatnonzero(~np.isfinite(a))[0])} is not finite")
        if (a < 0).any():
            raise ActionError(f"dwell time of env 0, track slot {int(np.flatnonzero(a < 0)[0])} is negative")
        self._stepped = True
        requested = float(a.sum()) / self.T0
        dwell = np.where([t is not None for t in self.tracks_], a, 0.0)  # empty slots get 0
        executed = float(dwell.sum())
        if executed > self.T0:  # over budget: scale to T0
            dwell = dwell * (self.T0 / executed)
            executed = min(float(dwell.sum()), self.T0)
        self._dwells(dwell)
        scan_time = max(0.0, self.T0 - executed)
        self._scan(scan_time)
        out = _Step()
        self._confirm(out)

        weighted = 0.0
        for tr in self.tracks_:
            if tr is not None:
                tr.weight = self._weight(tr.x[:2])
                weighted += tr.weight * tr.cost
        tracked = {tr.target_id for tr in self.tracks_ if tr is not None}
        n_miss = sum(1 for t in self.truth if t.id not in tracked)
        fraction = executed / self.T0
        limit = self.c["reward"]["budget_limit"]
        utility = -weighted - self.c["reward"]["miss_penalty"] * n_miss
        lam = self.lam
        reward = utility - lam * (fraction - limit)
        self._dual_update(fraction - limit)
        out.metrics = {
            "utility": utility,
            "tracking_cost": weighted,
            "n_miss": n_miss,
            "budget_fraction": fraction,
            "requested_fraction": requested,
            "lagrange_multiplier": lam,
            "targets_present": len(self.truth),
            "tracks": sum(tr is not None for tr in self.tracks_),
            "confirmations": len(out.confirmations),
            "max_track_cost": max((tr.cost for tr in self.tracks_ if tr is not None), default=0.0),
        }
        out.metrics["lost_tracks"] = self._advance()
        for k, tr in enumerate(self.tracks_):
            self.obs_cost[k], self.obs_dwell[k] = (tr.weight * tr.cost, dwell[k]) if tr is not None else (0.0, 0.0)
        info: dict[str, Any] = dict(out.metrics)
        info["cost"] = fraction - limit
        ids, inits = np.full(self.N, -1), np.full(self.N, -1)
        for j, (_, target, init) in enumerate(out.confirmations):
            ids[j] = -1 if target is None else target
            inits[j] = -1 if init is None else init
        info["confirmed_target_id"], info["confirmed_initiation_slots"] = ids, inits
        truncated = self.slot >= self.c["time"]["episode_slots"]
        return self._observation(), reward, False, truncated, info

    def _dwells(self, dwell: np.ndarray) -> None:
        me, beam = self.c["measurement"], self.c["beam_misalignment"]
        for k, tr in enumerate(self.tracks_):
            if tr is None:
                continue
            tr.x, tr.P = self.F @ tr.x, self.F @ tr.P @ self.F.T + self.Q
            target = next((t for t in self.truth if t.id == tr.target_id), None)
            dwelled = dwell[k] >= me["min_dwell_s"] and dwell[k] > 0
            measured = False
            if target is not None and dwelled:
                r, theta = math.hypot(target.x[0], target.x[1]), math.atan2(target.x[1], target.x[0])
                loss = 1.0
                if beam["enabled"]:
                    off = abs(wrap(theta - math.atan2(tr.x[1], tr.x[0])))
                    loss = 0.0 if off > math.pi / 2 else math.cos(off) ** beam["exponent"]
                if loss > 0:
                    snr = me["snr0"] * dwell[k] / me["reference_dwell_s"] * (me["reference_range_m"] / r) ** 4 * loss
                    f = self._interference(target.x[:2]) / snr
                    R = np.diag([me["range_noise_var_m2"] * f, me["azimuth_noise_var_rad2"] * f])
                    z = np.array(
                        [r + math.sqrt(R[0, 0]) * self.noise.normal(), wrap(theta + math.sqrt(R[1, 1]) * self.noise.normal())]
                    )
                    measured = self._ekf_update(tr, z, R)
            tr.unmeasured = 0 if measured else tr.unmeasured + 1
            if measured:
                tr.missed = 0
            elif dwelled or tr.target_id is None:
                tr.missed += 1
            tr.cost = tr.P[0, 0] + tr.P[1, 1]

    @staticmethod
    def _ekf_update(tr: _Track, z: np.ndarray, R: np.ndarray) -> bool:
        """Joseph-form EKF update with the innovation angle wrapped."""
        px, py = tr.x[0], tr.x[1]
        r2 = px * px + py * py
        if r2 == 0 or not np.isfinite(R).all() or (np.diag(R) <= 0).any():
            return False
        r = math.sqrt(r2)
        H = np.array([[px / r, py / r, 0, 0], [-py / r2, px / r2, 0, 0]])
        S = H @ tr.P @ H.T + R
        K = tr.P @ H.T @ np.linalg.inv(S)
        nu = np.array([z[0] - r, wrap(z[1] - math.atan2(py, px))])
        A = np.eye(4) - K @ H
        P = A @ tr.P @ A.T + K @ R @ K.T
        tr.x, tr.P = tr.x + K @ nu, (P + P.T) / 2
        return True

    def _interference(self, p: np.ndarray) -> float:
        factors = [
            g["noise_factor"]
            for g in self.regions
            if g["x_min_m"] <= p[0] <= g["x_max_m"] and g["y_min_m"] <= p[1] <= g["y_max_m"]
        ]
        return max([1.0, *factors])

    def _weight(self, p: np.ndarray) -> float:
        w = self.weights
        if w["kind"] == "equal":
            return 1.0
        d = min(float(np.linalg.norm(p)), float(np.linalg.norm(p - np.array(w["asset_position_m"]))))
        return min(w["max_weight"], w["base_weight"] + w["distance_scale_m"] / d) if d <= w["near_radius_m"] else w["far_weight"]

    def _pd(self, snr: float) -> float:
        """Nearest neighbour in dB in the Pd table, with the docs/model.md boundary rules."""
        if snr <= 0:
            return 0.0
        db = 10 * math.log10(snr)
        t = self.table_db
        if db >= t[-1]:
            return 0.99
        if db < t[0] - (t[1] - t[0]) / 2:
            return 0.0
        return float(self.table_pd[int(np.argmin(np.abs(t - db)))])

    def _scan(self, scan_time: float) -> None:
        sc, me = self.c["scan"], self.c["measurement"]
        tracked = {tr.target_id for tr in self.tracks_ if tr is not None}
        by_truth = sc["drop_tracked"] == "truth"
        beam_time = scan_time / self.beams
        detections = []
        for t in self.truth:
            if by_truth and t.id in tracked:
                continue
            r, theta = math.hypot(t.x[0], t.x[1]), math.atan2(t.x[1], t.x[0])
            snr = self.radar_constant * beam_time / r**4
            pd = self._pd(snr) if scan_time > 0 else 0.0
            if self.noise.uniform() >= pd:
                continue
            f = self._interference(t.x[:2]) / snr
            rm = abs(r + math.sqrt(me["range_noise_var_m2"] * f) * self.noise.normal())
            am = wrap(theta + math.sqrt(me["azimuth_noise_var_rad2"] * f) * self.noise.normal())
            detections.append(_Detection(np.array([rm * math.cos(am), rm * math.sin(am)]), t.id))
        if self.noise.uniform() < sc["false_alarm_probability"]:
            rm = sc["surveillance_radius_m"] * math.sqrt(self.noise.uniform())
            am = wrap(2 * math.pi * self.noise.uniform() - math.pi)
            detections.append(_Detection(np.array([rm * math.cos(am), rm * math.sin(am)]), None))
        if not by_truth:
            gate = sc["drop_gate_m"]
            detections = [
                d
                for d in detections
                if all(np.linalg.norm(tr.x[:2] - d.position) > gate for tr in self.tracks_ if tr is not None)
            ]
        self._initiate(detections)

    def _assign(self, detections: list[_Detection]) -> dict[int, int]:
        """Global nearest neighbour by exhaustive search: most gated pairs, then least total
        distance. Buffer index → detection index."""
        gate = self.c["initiation"]["gate_m"]
        dist = [[float(np.linalg.norm(d.position - b.last)) for d in detections] for b in self.buffers]
        best: tuple[int, float, dict[int, int]] = (0, 0.0, {})

        def search(i: int, used: set[int], pairs: dict[int, int], total: float) -> None:
            nonlocal best
            if i == len(self.buffers):
                if len(pairs) > best[0] or (len(pairs) == best[0] and total < best[1]):
                    best = (len(pairs), total, dict(pairs))
                return
            search(i + 1, used, pairs, total)
            for j, d in enumerate(dist[i]):
                if j not in used and d <= gate:
                    pairs[i] = j
                    search(i + 1, used | {j}, pairs, total + d)
                    del pairs[i]

        search(0, set(), {}, 0.0)
        return best[2]

    def _judge(self, b: _Buffer) -> str:
        """The M-of-N rule on the symbol string (docs/model.md §5)."""
        m, n = self.c["initiation"]["m"], self.c["initiation"]["n"]
        if b.symbols[-n:].count("V") >= m:
            b.symbols = b.symbols[-n:].lstrip("X")
            return "confirmed"
        while b.symbols:
            if len(b.symbols) <= n and b.symbols[:n].count("V") + (n - len(b.symbols)) >= m:
                return "tentative"
            b.symbols = b.symbols[1:].lstrip("X")
        return "deleted"

    def _settle(self, b: _Buffer) -> None:
        fate = self._judge(b)
        if fate == "confirmed":
            if b.ticket is None:
                b.ticket, self.next_ticket = self.next_ticket, self.next_ticket + 1
        else:
            b.ticket = None

    def _initiate(self, detections: list[_Detection]) -> None:
        pairs = self._assign(detections)
        for i, b in enumerate(self.buffers):
            if i in pairs:
                d = detections[pairs[i]]
                b.previous, b.last, b.last_slot, b.target_id = (b.last, b.last_slot), d.position, self.slot, d.target_id
            b.symbols += "V" if i in pairs else "X"
            self._settle(b)
        self.buffers = [b for b in self.buffers if b.symbols]
        taken = set(pairs.values())
        for j, d in enumerate(detections):
            if j not in taken and len(self.buffers) < self.c["initiation"]["max_buffers"]:
                b = _Buffer("V", d.position, self.slot, None, d.target_id)
                self._settle(b)
                self.buffers.append(b)

    def _confirm(self, out: _Step) -> None:
        tr_cfg = self.c["tracker"]
        while None in self.tracks_:
            waiting = [b for b in self.buffers if b.ticket is not None]
            if not waiting:
                break
            b = min(waiting, key=lambda b: b.ticket if b.ticket is not None else 0)
            self.buffers.remove(b)
            tracked = {tr.target_id for tr in self.tracks_ if tr is not None}
            if self.c["scan"]["drop_tracked"] == "truth" and b.target_id is not None and b.target_id in tracked:
                continue
            prev, gap = (b.previous[0], (b.last_slot - b.previous[1]) * self.T0) if b.previous else (b.last, 1.0)
            x = np.array([*b.last, *((b.last - prev) / gap)])
            P = np.diag([tr_cfg["initial_position_var_m2"]] * 2 + [tr_cfg["initial_velocity_var_m2ps2"]] * 2)
            for _ in range(b.last_slot, self.slot):
                x, P = self.F @ x, self.F @ P @ self.F.T + self.Q
            k = self.tracks_.index(None)
            self.tracks_[k] = _Track(x, P, b.target_id, cost=P[0, 0] + P[1, 1])
            target = next((t for t in self.truth if t.id == b.target_id), None)
            out.confirmations.append((k, b.target_id, None if target is None else self.slot - target.first_slot))

    def _dual_update(self, g: float) -> None:
        d = self.c["dual"]
        if d["update"] == "gradient":
            self.lam = max(0.0, self.lam + d["learning_rate"] * g)
        elif d["update"] == "pid":
            self.integral = max(0.0, self.integral + d["learning_rate"] * g)
            rise = 0.0 if self.previous_violation is None else max(0.0, g - self.previous_violation)
            self.lam = max(0.0, self.integral + d["proportional_gain"] * g + d["derivative_gain"] * rise)
        self.previous_violation = g

    def _advance(self) -> int:
        """Truth to the next slot, exits (with their tracks), deletion, appearances; returns
        the tracks the deletion rule ended (those that went with their target aside)."""
        sw = self.c["motion"]["truth_process_noise"]
        for t in self.truth:
            t.age += 1
            if t.arc is not None:
                t.x = self._arc_state(t.arc, self.T0 * t.age)
            else:
                t.x = t.x + np.array([self.T0 * t.x[2], self.T0 * t.x[3], 0, 0])
                if sw > 0:
                    ax, ay = math.sqrt(sw) * self.noise.normal(), math.sqrt(sw) * self.noise.normal()
                    t.x = t.x + np.array([self.T0**2 / 2 * ax, self.T0**2 / 2 * ay, self.T0 * ax, self.T0 * ay])
        tr_cfg, exit_range = self.c["tracker"], self.c["spawn"]["exit_range_m"]
        exited = {t.id for t in self.truth if t.age > t.max_age or math.hypot(t.x[0], t.x[1]) > exit_range}
        self.truth = [t for t in self.truth if t.id not in exited]
        lost = 0
        for k, tr in enumerate(self.tracks_):
            if tr is None:
                continue
            if tr_cfg["deletion"] != "missed_dwells" and tr.target_id in exited:
                self.tracks_[k] = None
                continue
            if tr_cfg["deletion"] in ("truth", "lost"):
                gone = tr.target_id is None and tr.missed >= tr_cfg["max_missed_dwells"]
                if tr_cfg["deletion"] == "lost":
                    # Unmeasured for lost_unmeasured_slots slots and the beam of the next dwell
                    # would point blind: the prediction's azimuth standard deviation, F P Fᵀ + Q
                    # through the azimuth's gradient, against lost_beamwidths beam widths; and
                    # a prediction outside the region.
                    ahead, P_ahead = self.F @ tr.x, self.F @ tr.P @ self.F.T + self.Q
                    r2 = ahead[0] ** 2 + ahead[1] ** 2
                    g = np.array([-ahead[1] / r2, ahead[0] / r2])
                    beam = math.radians(tr_cfg["lost_beamwidths"] * self.c["scan"]["beam_spacing_deg"])
                    long_unseen = tr.unmeasured >= tr_cfg["lost_unmeasured_slots"]
                    blind = long_unseen and float(g @ P_ahead[:2, :2] @ g) > beam**2
                    gone = gone or blind or math.sqrt(r2) > tr_cfg["deletion_range_m"]
            else:
                ahead = self.F @ tr.x
                gone = tr.missed >= tr_cfg["max_missed_dwells"] or math.hypot(ahead[0], ahead[1]) > tr_cfg["deletion_range_m"]
            if gone:
                self.tracks_[k] = None
                lost += 1
        self.slot += 1
        self._appear(self.slot)
        return lost

    # ----------------------------------------------------------------- views
    def _observation(self) -> np.ndarray:
        ddpg = np.concatenate([self.obs_cost, self.obs_dwell, [self.lam]])
        if self.observation == "centralized":
            return ddpg
        return np.column_stack([self.obs_cost, np.tile(ddpg, (self.N, 1))])

    def tracks(self) -> dict[str, np.ndarray]:
        """``active``, ``state``, ``covariance``, ``target_id`` (−1: false or empty), ``cost``, ``weight``."""
        out = {
            "active": np.zeros(self.N, bool),
            "state": np.zeros((self.N, 4)),
            "covariance": np.zeros((self.N, 4, 4)),
            "target_id": np.full(self.N, -1),
            "cost": np.zeros(self.N),
            "weight": np.zeros(self.N),
        }
        for k, tr in enumerate(self.tracks_):
            if tr is not None:
                out["active"][k], out["state"][k], out["covariance"][k] = True, tr.x, tr.P
                out["target_id"][k] = -1 if tr.target_id is None else tr.target_id
                out["cost"][k], out["weight"][k] = tr.cost, tr.weight
        return out

    def targets(self) -> dict[str, np.ndarray]:
        """Truth: ``id``, ``state`` (K, 4), ``age``, ``first_slot``."""
        return {
            "id": np.array([t.id for t in self.truth], dtype=np.int64),
            "state": np.array([t.x for t in self.truth]).reshape(-1, 4),
            "age": np.array([t.age for t in self.truth], dtype=np.int64),
            "first_slot": np.array([t.first_slot for t in self.truth], dtype=np.int64),
        }

    def baseline_action(self, rule: str = "ea", track_fraction: float = 0.9) -> np.ndarray:
        """EA or DA from the tracks' predicted ranges (OA is the Rust core's)."""
        budget = track_fraction * self.T0
        active = [tr is not None for tr in self.tracks_]
        if rule == "ea":
            k = sum(active)
            return np.array([budget / k if a else 0.0 for a in active]) if k else np.zeros(self.N)
        if rule == "da":
            ranges = np.array([math.hypot(*(self.F @ tr.x)[:2]) if tr is not None else 0.0 for tr in self.tracks_])
            return budget * ranges / ranges.sum() if ranges.sum() > 0 else np.zeros(self.N)
        raise ValueError(f"the reference implements 'ea' and 'da', not {rule!r}")
