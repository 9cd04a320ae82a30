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
    moving standard deviation (MSD, the fading part) over the exposure time (slit width /
    scan speed: a point of the wafer is exposed while the slit passes it)."""

    peak_true_error: float    # max |e_true| in the scanning windows [m | rad]
    moving_average_peak: float  # max |MA| [m | rad]
    moving_std_peak: float    # max MSD [m | rad]


def exposure_samples(windows: np.ndarray, speed: np.ndarray, sample_time: float,
                     slit_m: float) -> np.ndarray:
    """The exposure of each scanning window (k, 2) [s] in samples: the time the slit
    (``slit_m`` wide in the scan direction [m]) takes to pass a point, slit / scan speed,
    the speed (n,) [m/s] the median of the window's; at least one sample."""
    n = len(speed)
    out = []
    for start, end in np.asarray(windows, dtype=float).reshape(-1, 2):
        lo, hi = int(np.ceil(start / sample_time)), int(np.floor(end / sample_time)) + 1
        v = float(np.median(np.abs(speed[max(lo, 0):min(hi, n)]))) if hi > lo else 0.0
        out.append(max(1, int(round(slit_m / v / sample_time))) if v > 0 else 1)
    return np.array(out, dtype=np.int64)


def exposure_metrics(true_error: np.ndarray, window: np.ndarray,
                     exposure_samples: int | np.ndarray,
                     windows: list[np.ndarray] | None = None) -> ExposureMetrics:
    """MA(k) = mean and MSD(k) = standard deviation of e_true over the N samples
    k..k+N-1 of an exposure, at every k whose whole exposure lies inside one scanning
    window; the peaks over every window. ``window``: the boolean mask of all of them;
    ``windows``: one mask per window with ``exposure_samples`` one N per window (None:
    the whole mask is one window of N = ``exposure_samples``); N shrinks to the
    window's longest stretch when no exposure fits."""
    e = np.asarray(true_error, dtype=float)
    window = np.asarray(window, dtype=bool)
    if not window.any():
        raise ValueError("the constant-velocity window holds no sample")
    masks = [window] if windows is None else [np.asarray(w, dtype=bool) for w in windows]
    counts = np.broadcast_to(np.asarray(exposure_samples, dtype=np.int64), (len(masks),))
    c1 = np.concatenate(([0.0], np.cumsum(e)))
    c2 = np.concatenate(([0.0], np.cumsum(e * e)))
    ma = msd = 0.0
    for mask, count in zip(masks, counts, strict=True):
        if not mask.any():
            continue
        n_exp = int(max(1, min(int(count), _longest_run(mask))))
        inside = np.concatenate(([0], np.cumsum(mask)))
        k = np.arange(len(e) - n_exp + 1)
        full = (inside[k + n_exp] - inside[k]) == n_exp
        mean = (c1[k + n_exp] - c1[k])[full] / n_exp
        var = np.maximum((c2[k + n_exp] - c2[k])[full] / n_exp - mean**2, 0.0)
        ma, msd = max(ma, float(np.max(np.abs(mean)))), max(msd, float(np.sqrt(np.max(var))))
    return ExposureMetrics(float(np.max(np.abs(e[window]))), ma, msd)


def _longest_run(mask: np.ndarray) -> int:
    """Length of the longest stretch of True in ``mask``."""
    padded = np.concatenate(([0], mask.astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(padded))
    return int(np.max(edges[1::2] - edges[::2])) if len(edges) else 0
