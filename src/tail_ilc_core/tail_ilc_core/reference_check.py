"""Is a reference what it says it is? Its derivatives are those of its position, and it
is at rest at both ends.

A setpoint's velocity, acceleration, jerk and snap are the successive time derivatives
of its position. For each pair (x, x') the residual of the trapezoidal integral,

    r_k = (x_k - x_0) - Ts * sum_{i<k} (x'_i + x'_{i+1}) / 2,

stays within ``tolerance`` of the range of x once the trapezoid's own error is allowed
for: max |r| - min(Ts TV(x'), tol max |x - x_0|) <= tol max |x - x_0|, with TV(x') =
sum |x'_{i+1} - x'_i| (a jump of x', such as the steps of a 4th-order profile's snap,
is off by up to Ts |jump| / 2 between samples; capped, so that a derivative made rough
on purpose buys no slack). A profile sampled at 8.3 kHz leaves well below 1 % after that
allowance; scaling one derivative by 10 leaves about 900 %. A task whose signals
disagree would teach the students a feedforward of a motion nobody ran.
"""
from __future__ import annotations

import numpy as np

from tail_ilc_core.trajectory import DERIVATIVES

CONSISTENCY_TOLERANCE = 0.05
"""max |r| / range of the integrated signal that a reference may leave (see the module)."""
REST_TOLERANCE = 1e-3
"""|x'| at the first and last sample, relative to max |x'|, of a reference at rest."""


def integration_residual(x: np.ndarray, dx: np.ndarray, sample_time: float) -> float:
    """(max_k |r_k| - the trapezoid's allowance) / max |x - x_0| (the module's r), 0 when
    that is <= 0 or for a signal that stays put and whose derivative integrates to
    nothing."""
    x, dx = np.asarray(x, dtype=float), np.asarray(dx, dtype=float)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (dx[1:] + dx[:-1])) * sample_time))
    residual = float(np.max(np.abs((x - x[0]) - integral)))
    scale = float(np.max(np.abs(x - x[0])))
    residual -= min(sample_time * float(np.sum(np.abs(np.diff(dx)))),
                    CONSISTENCY_TOLERANCE * scale)
    floor = 1e-9 * max(1.0, float(np.max(np.abs(dx))) * sample_time)
    return residual / max(scale, floor) if residual > floor else 0.0


def reference_problem(signals: dict[str, np.ndarray], sample_time: float, field: str,
                      tolerance: float = CONSISTENCY_TOLERANCE) -> str | None:
    """What is inconsistent in one reference's signals (position..snap by name), naming
    ``field`` and the limit, or None."""
    for name, derivative in zip(DERIVATIVES[:-1], DERIVATIVES[1:], strict=True):
        ratio = integration_residual(signals[name], signals[derivative], sample_time)
        if not ratio <= tolerance:
            return (f"{field}.{derivative}: its integral leaves {name} by {ratio:.3g} of "
                    f"its range (limit {tolerance:g}): the signals are not the derivatives "
                    "of one motion")
    for name in DERIVATIVES[1:]:
        x = np.asarray(signals[name], dtype=float)
        peak = float(np.max(np.abs(x)))
        ends = max(abs(float(x[0])), abs(float(x[-1])))
        if peak > 0 and ends > REST_TOLERANCE * peak:
            return (f"{field}.{name}: {ends:.3g} at an end, {ends / peak:.3g} of its peak "
                    f"(limit {REST_TOLERANCE:g}): a task starts and ends at rest")
    return None
