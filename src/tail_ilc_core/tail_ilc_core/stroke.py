"""The planar stroke: where the mover may go in x and y [m]. One type for every package:
the plant declares it (mmpa_model's ``stroke``), the task classes draw inside it, the
trajectory server refuses what leaves it."""
from __future__ import annotations

import math
from typing import NamedTuple


class Stroke(NamedTuple):
    """x in [x_min, x_max], y in [y_min, y_max] [m] (a tuple of four, as the plant's
    params file writes it)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    @classmethod
    def of(cls, values) -> Stroke:
        """From four numbers [x_min, x_max, y_min, y_max], or ValueError naming them."""
        try:
            out = cls(*(float(v) for v in values))
        except (TypeError, ValueError):
            raise ValueError(f"stroke {values!r}: four numbers [x_min, x_max, y_min, y_max] "
                             "[m] expected") from None
        if not all(math.isfinite(v) for v in out) or out.x_min >= out.x_max \
                or out.y_min >= out.y_max:
            raise ValueError(f"stroke {list(values)}: finite, x_min < x_max and y_min < y_max "
                             "expected")
        return out

    def range(self, axis: str) -> tuple[float, float] | None:
        """(lo, hi) [m] of a planar axis, None for the others (no stroke limit)."""
        return {"x": (self.x_min, self.x_max), "y": (self.y_min, self.y_max)}.get(axis)
