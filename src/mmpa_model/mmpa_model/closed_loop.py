"""The closed-loop trial simulator: true plant + decoupled PID controllers + delay,
sample by sample, with the commutation error acting inside the loop.

At every sample k (Ts = 120 us by default):

    y_k  = C x_k + n_k                              measured position (sensor noise n)
    e_k  = r_k - y_k                                tracking error
    u_k  = K(e)_k + f_k                             feedback + feedforward command
    w_k  = g(q_k) * u_{k-d}                         d samples of computation delay,
           g_x = 1 + eps cos(2 pi q_x / pitch)      commutation gain at the *true*
           g_y = 1 + eps cos(2 pi q_y / pitch)      position of the mover (y likewise)
    x_{k+1} = A x_k + B w_k                         ZOH-exact true plant

The loop runs in a numba kernel (one 6-DOF 2.5 s trial in milliseconds); batches run
in parallel threads. A trial whose |e| exceeds the divergence limit stops there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from mmpa_model.controller import DiscreteController, design_controller
from mmpa_model.parameters import N_DOF, MMPAParameters
from mmpa_model.plant import true_plant_discrete
from mmpa_model.stability import check_closed_loop_stable
from tail_ilc_common.metrics import ErrorMetrics, error_metrics


@numba.njit(cache=True, fastmath=False)
def _trial_kernel(A, B, C, cA, cB, cC, cD, delay, eps, pitch, limit, r, f, noise,
                  e_out, y_out, fb_out, u_out):
    """One trial; returns the sample at which |e| > limit, or -1. Outputs are written."""
    n_x, n_dof = B.shape
    n_c = cA.shape[1]
    n = r.shape[1]
    x = np.zeros(n_x)
    xn = np.zeros(n_x)
    xc = np.zeros((n_dof, n_c))
    xcn = np.zeros(n_c)
    pending = np.zeros((delay + 1, n_dof))   # ring buffer of commands u_{k-d}..u_k
    w = np.zeros(n_dof)
    two_pi_over_pitch = 2.0 * np.pi / pitch
    for k in range(n):
        slot = k % (delay + 1)
        for i in range(n_dof):
            yi = noise[i, k]
            for s in range(n_x):
                yi += C[i, s] * x[s]
            ei = r[i, k] - yi
            e_out[i, k] = ei
            if abs(ei) > limit:
                return k
            fb = cD[i] * ei
            for s in range(n_c):
                fb += cC[i, s] * xc[i, s]
            for s in range(n_c):
                acc = cB[i, s] * ei
                for t in range(n_c):
                    acc += cA[i, s, t] * xc[i, t]
                xcn[s] = acc
            for s in range(n_c):
                xc[i, s] = xcn[s]
            y_out[i, k] = yi
            fb_out[i, k] = fb
            u_out[i, k] = fb + f[i, k]
            pending[slot, i] = fb + f[i, k]
        applied = pending[(k + 1) % (delay + 1)]   # u_{k-d}
        for i in range(n_dof):
            w[i] = applied[i]
        w[0] *= 1.0 + eps * np.cos(two_pi_over_pitch * x[0])
        w[1] *= 1.0 + eps * np.cos(two_pi_over_pitch * x[1])
        for s in range(n_x):
            acc = 0.0
            for t in range(n_x):
                acc += A[s, t] * x[t]
            for i in range(n_dof):
                acc += B[s, i] * w[i]
            xn[s] = acc
        for s in range(n_x):
            x[s] = xn[s]
    return -1


@numba.njit(cache=True, parallel=True)
def _batch_kernel(A, B, C, cA, cB, cC, cD, delay, eps, pitch, limit, r, f, noise,
                  e_out, y_out, fb_out, u_out, diverged):
    for b in numba.prange(r.shape[0]):
        diverged[b] = _trial_kernel(A, B, C, cA, cB, cC, cD, delay, eps, pitch, limit,
                                    r[b], f[b], noise[b], e_out[b], y_out[b], fb_out[b],
                                    u_out[b])


@dataclass
class TrialSignals:
    """Per-DOF signals of one trial, shape (6, n): rows x y z rx ry rz."""

    error: np.ndarray         # r - y_measured [m | rad]
    measured: np.ndarray      # y_measured [m | rad]
    feedback: np.ndarray      # controller output [N | N m]
    total: np.ndarray         # feedback + feedforward command [N | N m]
    feedforward: np.ndarray   # [N | N m]
    diverged_at: int | None   # first sample with |e| > divergence_limit, or None


class ClosedLoopSimulator:
    """Trials of the true plant under the nominal-designed feedback controller."""

    def __init__(self, params: MMPAParameters):
        self.params = params
        self.controller: DiscreteController = design_controller(params)
        self.plant = true_plant_discrete(params)   # python-control StateSpace, dt = Ts
        check_closed_loop_stable(self.plant, self.controller, params.delay_samples)
        self._noise_rms = np.array(params.noise_rms)

    def noise(self, n_samples: int, seed) -> np.ndarray:
        """Seeded white sensor noise, (6, n) [m | rad]."""
        rng = np.random.default_rng(seed)
        return rng.standard_normal((N_DOF, n_samples)) * self._noise_rms[:, None]

    def _args(self):
        p, c = self.plant, self.controller
        return (np.ascontiguousarray(p.A), np.ascontiguousarray(p.B),
                np.ascontiguousarray(p.C), c.A, c.B, c.C, c.D, int(self.params.delay_samples),
                float(self.params.commutation_eps), float(self.params.magnet_pitch),
                float(self.params.divergence_limit))

    def axis_trial(self, dof: int, position: np.ndarray, feedforward: np.ndarray | None,
                   window: np.ndarray, seed=0) -> tuple[TrialSignals, ErrorMetrics]:
        """One trial moving DOF ``dof`` alone (the others held at 0): its reference
        ``position`` and ``feedforward`` (n,) [m | rad], [N | N m], and the error
        metrics of that DOF in the scanning ``window`` (a boolean mask)."""
        r = np.zeros((N_DOF, len(position)))
        r[dof] = position
        f = np.zeros_like(r)
        if feedforward is not None:
            f[dof] = feedforward
        signals = self.run(r, f, seed)
        return signals, error_metrics(signals.error[dof], window)

    def run(self, reference: np.ndarray, feedforward: np.ndarray | None = None,
            seed=0) -> TrialSignals:
        """One trial: reference and feedforward (6, n) [m | rad], [N | N m]."""
        return self.run_batch(reference[None], None if feedforward is None
                              else feedforward[None], [seed])[0]

    def run_batch(self, references: np.ndarray, feedforwards: np.ndarray | None,
                  seeds) -> list[TrialSignals]:
        """Trials of a batch (B, 6, n), in parallel threads, one noise seed each."""
        references = np.ascontiguousarray(references, dtype=np.float64)
        batch, dofs, n = references.shape
        if dofs != N_DOF:
            raise ValueError(f"references must have {N_DOF} rows (x y z rx ry rz), got {dofs}")
        ff = (np.zeros_like(references) if feedforwards is None
              else np.ascontiguousarray(feedforwards, dtype=np.float64))
        if ff.shape != references.shape:
            raise ValueError(f"feedforward shape {ff.shape} != reference shape {references.shape}")
        seeds = list(seeds)
        if len(seeds) != batch:
            raise ValueError(f"{len(seeds)} seeds for {batch} trials")
        noise = np.stack([self.noise(n, s) for s in seeds])
        out = [np.empty_like(references) for _ in range(4)]
        diverged = np.full(batch, -1, dtype=np.int64)
        _batch_kernel(*self._args(), references, ff, noise, *out, diverged)
        for b in np.nonzero(diverged >= 0)[0]:  # a stopped trial: nothing after the stop
            for signals in out:
                signals[b, :, diverged[b] + 1:] = 0.0
        return [TrialSignals(out[0][b], out[1][b], out[2][b], out[3][b], ff[b],
                             None if diverged[b] < 0 else int(diverged[b]))
                for b in range(batch)]
