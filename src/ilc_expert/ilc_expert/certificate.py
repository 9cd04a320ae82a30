"""Robust monotonic convergence certificate: max over w of |Q (1 - J L)|, with J the
true plant's process sensitivity (mmpa_model's true FRF, as an FRF measurement would give
it). Below 1, the ILC converges monotonically in the 2-norm for that plant."""
from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ilc_expert.frequency_ilc import ILCSettings, learning_filter_response, q_magnitude
from mmpa_model.frequency_response import true_frf
from mmpa_model.parameters import MMPAParameters


@dataclass(frozen=True)
class Certificate:
    value: float             # max |Q (1 - J L)|
    frequency_hz: float      # where the max is
    first_unity_hz: float    # first frequency with |1 - J L| >= 1 (nan if none)

    @property
    def converges(self) -> bool:
        return self.value < 1.0


def certificate_grid(sample_time: float, n: int = 6000) -> np.ndarray:
    return np.logspace(-1, np.log10(0.4999 / sample_time), n)


def convergence_curves(params: MMPAParameters, dof: int, settings: ILCSettings,
                       freqs_hz: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """|1 - J L|, |Q| and |Q (1 - J L)| over frequency for the true plant."""
    freqs = certificate_grid(params.sample_time) if freqs_hz is None else freqs_hz
    J = true_frf(params, freqs)["J"][:, dof, dof]
    L = learning_filter_response(freqs, params, dof, settings.learning_gain)
    Q = q_magnitude(freqs, settings.q_cutoff_hz, settings.q_order, params.sample_time)
    one_minus = np.abs(1.0 - J * L)
    return {"freqs_hz": freqs, "one_minus_JL": one_minus, "Q": Q, "QJL": Q * one_minus}


_CERTIFICATE_LOCK = threading.Lock()


def convergence_certificate(params: MMPAParameters, dof: int,
                            settings: ILCSettings) -> Certificate:
    """The certificate of one DOF. It depends on the model and Q, L only, so it is
    computed once (0.5 s) and cached; concurrent callers wait for that one computation."""
    with _CERTIFICATE_LOCK:
        return _certificate(params, dof, settings)


@lru_cache(maxsize=64)
def _certificate(params: MMPAParameters, dof: int, settings: ILCSettings) -> Certificate:
    curves = convergence_curves(params, dof, settings)
    k = int(np.argmax(curves["QJL"]))
    above = np.nonzero(curves["one_minus_JL"] >= 1.0)[0]
    first = float(curves["freqs_hz"][above[0]]) if len(above) else float("nan")
    return Certificate(float(curves["QJL"][k]), float(curves["freqs_hz"][k]), first)
