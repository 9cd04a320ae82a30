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


@dataclass(frozen=True)
class ExposureMetrics:
    """The lithographer's view of a scan: the true position error (the mover itself, no
    sensor noise) during exposure, as its moving average (MA, the overlay part) and
    moving standard deviation (MSD, the fading part) over the exposure time."""

    peak_true_error: float    # max |e_true| in the scanning windows [m | rad]
    moving_average_peak: float  # max |MA| [m | rad]
    moving_std_peak: float    # max MSD [m | rad]


def exposure_metrics(true_error: np.ndarray, window: np.ndarray,
                     exposure_samples: int) -> ExposureMetrics:
    """MA(k) = mean and MSD(k) = standard deviation of e_true over the N =
    ``exposure_samples`` samples k..k+N-1, at every k whose whole exposure lies inside
    the scanning ``window`` (a boolean mask); N shrinks to the longest stretch of the
    window when no exposure fits."""
    e = np.asarray(true_error, dtype=float)
    window = np.asarray(window, dtype=bool)
    if not window.any():
        raise ValueError("the constant-velocity window holds no sample")
    longest = _longest_run(window)
    n_exp = int(max(1, min(int(exposure_samples), longest)))
    c1 = np.concatenate(([0.0], np.cumsum(e)))
    c2 = np.concatenate(([0.0], np.cumsum(e * e)))
    inside = np.concatenate(([0], np.cumsum(window)))
    k = np.arange(len(e) - n_exp + 1)
    full = (inside[k + n_exp] - inside[k]) == n_exp
    mean = (c1[k + n_exp] - c1[k])[full] / n_exp
    var = np.maximum((c2[k + n_exp] - c2[k])[full] / n_exp - mean**2, 0.0)
    return ExposureMetrics(float(np.max(np.abs(e[window]))), float(np.max(np.abs(mean))),
                           float(np.sqrt(np.max(var))))


def _longest_run(mask: np.ndarray) -> int:
    """Length of the longest stretch of True in ``mask``."""
    padded = np.concatenate(([0], mask.astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(padded))
    return int(np.max(edges[1::2] - edges[::2])) if len(edges) else 0
