"""What a learned task needs before it joins a dataset: the sim's own measurement says
the ILC converged.

A goal's client chooses its references, its trial 0 and how many trials run; none of
that is trusted. What is trusted is the sim: it ran the best trial and reports, per
axis, the peak error in the scanning windows and the rms sigma of the sensor noise it
ran with. A converged ILC leaves the noise alone, a peak of about 4-5 sigma over a scan
of thousands of samples. A task joins when

    trials >= min_trials  and  peak_d <= noise_factor * sigma_d  for every moving DOF d,

so that a one-trial goal (its "learned" signal is the client's), one stopped early, or
one whose trials never reached the floor is learned and answered but never appended.
"""
from __future__ import annotations

import math
import re

from ilc_expert.learning import LearnResult
from tail_ilc_core.trajectory import AXES

PLANT_ID = re.compile(r"[0-9a-f]{12}")
"""A sim's plant fingerprint (mmpa_model MMPAParameters.fingerprint)."""


def admission_problem(learned: LearnResult, noise_rms: dict[int, float], plant_id: str,
                      min_trials: int, noise_factor: float) -> str | None:
    """Why ``learned`` may not join a dataset, or None. ``noise_rms``: the sim's sigma per
    moving DOF in the best trial [m | rad]; ``plant_id``: the fingerprint it reported."""
    if learned.failed or not learned.history:
        return "the learning failed"
    if learned.trials < min_trials:
        return (f"{learned.trials} trial(s) run, a task joins after at least "
                f"append_min_trials = {min_trials}")
    if not PLANT_ID.fullmatch(plant_id or ""):
        return f"the sim reported no plant fingerprint (plant_id {plant_id!r})"
    for dof, peak in learned.history[learned.best_trial].items():
        sigma = noise_rms.get(dof, 0.0)
        if not (math.isfinite(sigma) and sigma > 0):
            return f"axis {AXES[dof]}: the sim reported no sensor noise rms ({sigma!r})"
        if not peak <= noise_factor * sigma:
            return (f"axis {AXES[dof]}: best peak error {peak:.3g} is {peak / sigma:.3g} x the "
                    f"sim's noise rms {sigma:.3g} (append_noise_factor {noise_factor:g}): "
                    "not converged")
    return None
