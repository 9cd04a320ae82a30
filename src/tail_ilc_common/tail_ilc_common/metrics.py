"""Tracking-error metrics of the paper's wafer-scanning use: the error during the
constant-velocity (scanning) window matters, elsewhere only its peak."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ErrorMetrics:
    peak_error_constant_velocity: float   # max |e| in the window [m | rad]
    rms_error_constant_velocity: float    # rms e in the window [m | rad]
    peak_error: float                     # max |e| over the trial [m | rad]


def error_metrics(error: np.ndarray, window: np.ndarray) -> ErrorMetrics:
    """Metrics of one error signal; ``window`` is the boolean scanning-window mask."""
    e = np.asarray(error, dtype=float)
    ew = e[window]
    if ew.size == 0:
        raise ValueError("the constant-velocity window holds no sample")
    return ErrorMetrics(float(np.max(np.abs(ew))), float(np.sqrt(np.mean(ew**2))),
                        float(np.max(np.abs(e))))
