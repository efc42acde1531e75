"""Detection probability: Shnidman's equation and the paper's Pd table (the Rust code the
scan uses).

``shnidman_snr_db(0.9, 1e-3)`` is 18.548 dB (Swerling 1, one pulse); ``swerling=0`` gives
10.807 dB.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from cdrl._core import DetectionTable
from cdrl._core import shnidman_snr_db as _shnidman

__all__ = ["DetectionTable", "shnidman_snr_db"]


def shnidman_snr_db(pd: npt.ArrayLike, pfa: float = 1e-3, n_pulses: int = 1, swerling: int = 1) -> np.ndarray | float:
    """Required single-pulse SNR (dB) for detection probability ``pd`` (scalar or array, each
    in (0, 1)) at false-alarm probability ``pfa`` with ``n_pulses`` non-coherently integrated
    pulses and Swerling case ``swerling`` (0 = non-fluctuating, 1–4). Raises ``ValueError``
    for arguments outside their domain."""
    arr = np.asarray(pd, dtype=np.float64)
    out = _shnidman(np.ascontiguousarray(arr), pfa, n_pulses, swerling)
    return float(out.ravel()[0]) if arr.ndim == 0 else out.reshape(arr.shape)
