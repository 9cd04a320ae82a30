"""Frequency responses of the loop, for the ILC filters and for convergence checks, and
the loops' margins (python-control).

With u = K e + f applied after d samples of delay, e = S r - J f where

    S = (I + P z^-d K)^-1,   J = S P z^-d        (P: ZOH-discretized plant)

``nominal_frf`` gives them per DOF from the nominal rigid body (what the ILC designer
knows); ``true_frf`` gives the MIMO ones of the true plant (modes, coupling, mass
error) for robust-convergence certificates. ``loop_margins`` reads the margins of a
loop's response with ``control.stability_margins`` (on its FRD over a dense grid, as one
would from a measured FRF); ``plant_margins`` keeps both sets of a plant in the disk
cache, as a sim logs them at every start.
"""
from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import control as ct
import numpy as np

from mmpa_model.controller import delay, design_controller, evaluate, nominal_plant_discrete
from mmpa_model.parameters import N_DOF, MMPAParameters
from mmpa_model.plant import true_plant_discrete
from tail_ilc_core.disk_cache import cache_key, read_cached, write_cached


def unit_circle(freqs_hz: np.ndarray, sample_time: float) -> np.ndarray:
    return np.exp(1j * 2 * np.pi * np.asarray(freqs_hz, dtype=float) * sample_time)


@dataclass(frozen=True)
class LoopFRF:
    """Per-DOF frequency responses, arrays of shape (6, n_freq)."""

    freqs_hz: np.ndarray
    P: np.ndarray      # plant (ZOH)
    K: np.ndarray      # controller
    delay: np.ndarray  # z^-d
    S: np.ndarray      # sensitivity
    J: np.ndarray      # process sensitivity, from f to -e

    @property
    def loop(self) -> np.ndarray:
        return self.P * self.delay * self.K


def nominal_frf(params: MMPAParameters, freqs_hz: np.ndarray) -> LoopFRF:
    """S, J of the nominal rigid body under the designed controller, per DOF."""
    ts = params.sample_time
    K = design_controller(params).frequency_response(unit_circle(freqs_hz, ts))
    P = np.array([evaluate(nominal_plant_discrete(params, i), freqs_hz, ts)
                  for i in range(N_DOF)])
    z_d = np.broadcast_to(evaluate(delay(params), freqs_hz, ts), P.shape)
    S = 1.0 / (1.0 + P * z_d * K)
    return LoopFRF(np.asarray(freqs_hz, float), P, K, z_d, S, S * P * z_d)


def true_frf(params: MMPAParameters, freqs_hz: np.ndarray) -> dict[str, np.ndarray]:
    """MIMO P, S, J of the true plant, shape (n_freq, 6, 6); J = (I + P z^-d K)^-1 P z^-d."""
    ts = params.sample_time
    P = np.moveaxis(evaluate(true_plant_discrete(params), freqs_hz, ts), -1, 0)
    K = design_controller(params).frequency_response(unit_circle(freqs_hz, ts))  # (6, nf)
    Pd = P * evaluate(delay(params), freqs_hz, ts)[:, None, None]
    S = np.linalg.inv(np.eye(N_DOF) + Pd * K.T[:, None, :])
    return {"freqs_hz": np.asarray(freqs_hz, float), "P": P, "S": S, "J": S @ Pd}


@dataclass(frozen=True)
class Margins:
    crossover_hz: float        # gain crossover: the first frequency where |L| falls through 1
    phase_margin_deg: float
    modulus_margin: float      # 1 / max |S|: the distance of L to -1
    gain_margin: float         # above the crossover: 1 / |L| where the phase is -180 deg
    peak_sensitivity_db: float


def loop_margins(loop: np.ndarray, freqs_hz: np.ndarray) -> Margins:
    """Margins of one SISO loop from its frequency response on a dense grid, by
    ``control.stability_margins`` on the FRD (every crossing, then the ones that count)."""
    omega = 2 * np.pi * np.asarray(freqs_hz, float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control warns about FRD interpolation
        gm, pm, sm, wpc, wgc, _ = ct.stability_margins(ct.frd(loop, omega), returnall=True)
    gm, pm, sm = np.atleast_1d(gm), np.atleast_1d(pm), np.atleast_1d(sm)
    wpc, wgc = np.atleast_1d(wpc), np.atleast_1d(wgc)
    fc = float(wgc[0] / (2 * np.pi)) if len(wgc) else float("nan")
    upper = [g for g, w in zip(gm, wpc, strict=True) if len(wgc) and w > wgc[0]]
    ms = 1.0 / float(np.min(sm)) if len(sm) else float("nan")
    return Margins(fc, float(pm[0]) if len(pm) else float("nan"),
                   float(np.min(sm)) if len(sm) else float("nan"),
                   float(min(upper)) if upper else float("inf"), float(20 * np.log10(ms)))


def mode_gain(loop: np.ndarray, freqs_hz: np.ndarray, mode_hz: float,
              span: float = 0.15) -> float:
    """max |L| within +-span of a mode's frequency: 1 / it is the gain margin the mode
    leaves (no phase crossing needed; a non-collocated mode can take any phase)."""
    near = np.abs(np.asarray(freqs_hz) / mode_hz - 1.0) <= span
    return float(np.max(np.abs(loop[near]))) if np.any(near) else float("nan")


def margin_grid(params: MMPAParameters, n: int = 4000) -> np.ndarray:
    """Log-spaced frequencies from 0.1 Hz to just below Nyquist."""
    return np.logspace(-1, np.log10(0.499 / params.sample_time), n)


def nominal_margins(params: MMPAParameters) -> list[Margins]:
    freqs = margin_grid(params)
    frf = nominal_frf(params, freqs)
    return [loop_margins(frf.loop[i], freqs) for i in range(N_DOF)]


def true_loops(params: MMPAParameters, freqs_hz: np.ndarray) -> np.ndarray:
    """The true plant's diagonal loops P_ii z^-d K_i, shape (6, n_freq)."""
    ts = params.sample_time
    P = evaluate(true_plant_discrete(params), freqs_hz, ts)
    K = design_controller(params).frequency_response(unit_circle(freqs_hz, ts))
    z_d = evaluate(delay(params), freqs_hz, ts)
    return np.array([P[i, i] * z_d * K[i] for i in range(N_DOF)])


def true_margins(params: MMPAParameters) -> list[Margins]:
    """Per-DOF margins of the true plant's diagonal loops P_ii z^-d K_i."""
    freqs = margin_grid(params)
    loops = true_loops(params, freqs)
    return [loop_margins(loops[i], freqs) for i in range(N_DOF)]


MARGIN_CODE = ("frequency_response.py", "controller.py", "plant.py", "parameters.py")


def plant_margins(params: MMPAParameters) -> dict[str, list[Margins]]:
    """``nominal_margins`` and ``true_margins`` of a plant, read from the disk cache when
    this code computed them for the same parameters before (python-control's FRD margins
    take about 3 s of CPU; a graph starts its sims often)."""
    here = Path(__file__).resolve().parent
    name = "loop_margins-" + cache_key([params.fingerprint, ct.__version__],
                                       [here / f for f in MARGIN_CODE]) + ".json"
    cached = read_cached(name)
    try:
        margins = {kind: [Margins(**{k: float(v) for k, v in m.items()}) for m in cached[kind]]
                   for kind in ("nominal", "true")}
        if all(len(m) == N_DOF for m in margins.values()):
            return margins
    except (TypeError, KeyError, ValueError, AttributeError):  # none cached, or not margins
        pass
    margins = {"nominal": nominal_margins(params), "true": true_margins(params)}
    write_cached(name, {kind: [asdict(m) for m in ms] for kind, ms in margins.items()})
    return margins
