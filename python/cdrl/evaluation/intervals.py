"""Confidence intervals over episodes: a mean with its 95 % Student-t interval."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Two-sided 95 % Student-t quantiles for 1..30 degrees of freedom; 1.96 beyond.
_T975: tuple[float, ...] = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160)
_T975 += (2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048)
_T975 += (2.045, 2.042)


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class Interval:
    """A mean with its 95 % confidence interval over episodes."""

    mean: float
    low: float
    high: float
    n: int

    def as_dict(self) -> dict[str, float | None]:
        """``{mean, low, high}`` for JSON (``None`` where not finite)."""
        return {"mean": _json_float(self.mean), "low": _json_float(self.low), "high": _json_float(self.high)}

    def overlaps(self, other: Interval) -> bool:
        """Whether the two intervals share any value."""
        return self.low <= other.high and other.low <= self.high

    def __format__(self, spec: str) -> str:
        spec = spec or ".4g"
        half = (self.high - self.low) / 2
        return f"{self.mean:{spec}} ± {half:{spec}}" if math.isfinite(half) else f"{self.mean:{spec}}"


def confidence_interval(values: np.ndarray) -> Interval:
    """Mean and 95 % Student-t interval of finite ``values`` (NaNs are skipped)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    n = len(v)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(v.mean())
    if n == 1:
        return Interval(mean, math.nan, math.nan, 1)
    t = _T975[n - 2] if n - 1 <= len(_T975) else 1.96
    half = t * float(v.std(ddof=1)) / math.sqrt(n)
    return Interval(mean, mean - half, mean + half, n)
