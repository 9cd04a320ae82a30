"""The closed-loop trial simulator: true plant + decoupled PID controllers + delay,
sample by sample, with the position-dependent wrench error acting inside the loop.

At every sample k (Ts = 120 us by default):

    y_k  = C x_k + n_k                              measured position (sensor noise n)
    e_k  = r_k - y_k                                tracking error
    u_k  = K(e)_k + f_k                             feedback + feedforward command
    w_k  = u_{k-d} + M(q_k) (u_{k-d} + w_lev)       d samples of computation delay; the
           + F_cable(q_k, v_k)                      wrench of the true stage at the mover's
                                                    *true* position q_k and velocity v_k
                                                    (true_wrench.py: the magnet and coil
                                                    lattices, the coils' own errors, the
                                                    cable slab), on the commanded wrench
                                                    with the levitation force
    x_{k+1} = A x_k + B(q_k) w_k                    ZOH-exact true plant, the modes' input
                                                    scaled where the mover is (plant.py)

(the levitation force w_lev = m g in z balances gravity, so only M's share of it acts).
A trial starts with the mover at rest at the references' first samples: plant and
controller in the equilibrium of the loop that holds r_0 with no feedforward (the
integrators carrying the static force that M(q_0) w_lev and the cable leave), as after
a long rest there. The loop runs in a numba kernel (one 6-DOF 2.5 s trial in
milliseconds); batches run in parallel threads. A trial whose |e| exceeds the
divergence limit stops there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from mmpa_model.cable_slab import cable_force
from mmpa_model.coil_array import CoilTable, table_field
from mmpa_model.controller import DiscreteController, design_controller
from mmpa_model.parameters import N_DOF, MMPAParameters
from mmpa_model.plant import input_matrix_at, mode_input_rows, true_plant_discrete
from mmpa_model.stability import check_closed_loop_stable
from mmpa_model.true_wrench import TrueWrench
from tail_ilc_core.metrics import ErrorMetrics, error_metrics


@numba.njit(cache=True, fastmath=False, nogil=True)  # the node serves while a trial runs
def _trial_kernel(A, B, C, cA, cB, cC, cD, delay, fundamentals, max_harmonic, wave_lattice,
                  wave_nx, wave_ny, wave, out_dof, in_dof, a_cos, a_sin, w_lev, limit,
                  coil_pitch, coil_tx, coil_ty, coil_i0, coil_j0, coil_coef, coils_on,
                  cable_k, cable_n, cable_d, cable_v, row_mode, mode_gx, mode_gy,
                  x0, xc0, u0, r, f, noise, e_out, y_out, fb_out, u_out):
    """One trial from the rest state (x0, xc0, u0); returns the sample at which
    |e| > limit, or -1. Outputs are written. Every effect of true_wrench.py and the
    modes' position-dependent input at the mover's true state (x[0], x[1]; velocity
    x[6], x[7]) of each sample."""
    n_x, n_dof = B.shape
    n_c = cA.shape[1]
    n = r.shape[1]
    x = x0.copy()
    xn = np.zeros(n_x)
    xc = xc0.copy()
    xcn = np.zeros(n_c)
    pending = np.zeros((delay + 1, n_dof))   # ring buffer of commands u_{k-d}..u_k
    for slot in range(delay + 1):
        for i in range(n_dof):
            pending[slot, i] = u0[i]
    w = np.zeros(n_dof)
    w_cmd = np.zeros(n_dof)
    n_w = wave_nx.shape[0]
    cos_w = np.zeros(n_w)
    sin_w = np.zeros(n_w)
    n_lat = fundamentals.shape[0]
    top = 1
    for lat in range(n_lat):
        top = max(top, max_harmonic[lat, 0], max_harmonic[lat, 1])
    harm = np.zeros((n_lat, 2, 2, top + 1))   # lattice, fundamental, (cos, sin), n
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
        qx, qy = x[0], x[1]
        for i in range(n_dof):
            w[i] = applied[i]
            w_cmd[i] = applied[i] + w_lev[i]
        for lat in range(n_lat):
            for d in range(2):
                phase = (fundamentals[lat, d, 0] * qx + fundamentals[lat, d, 1] * qy
                         + fundamentals[lat, d, 2])
                c1, s1 = np.cos(phase), np.sin(phase)
                harm[lat, d, 0, 0], harm[lat, d, 1, 0] = 1.0, 0.0
                for m in range(1, max_harmonic[lat, d] + 1):
                    cm, sm = harm[lat, d, 0, m - 1], harm[lat, d, 1, m - 1]
                    harm[lat, d, 0, m] = cm * c1 - sm * s1
                    harm[lat, d, 1, m] = sm * c1 + cm * s1
        for v in range(n_w):
            lat, nx, ny = wave_lattice[v], wave_nx[v], wave_ny[v]
            cx, sx = harm[lat, 0, 0, nx], harm[lat, 0, 1, nx]
            cy, sy = harm[lat, 1, 0, abs(ny)], harm[lat, 1, 1, abs(ny)]
            if ny < 0:
                sy = -sy
            cos_w[v] = cx * cy - sx * sy
            sin_w[v] = sx * cy + cx * sy
        for t in range(out_dof.shape[0]):
            v = wave[t]
            w[out_dof[t]] += (a_cos[t] * cos_w[v] - a_sin[t] * sin_w[v]) * w_cmd[in_dof[t]]
        if coils_on:
            g, lever_x, lever_y = table_field(qx, qy, coil_pitch, coil_tx, coil_ty, coil_i0,
                                              coil_j0, coil_coef)
            for i in range(n_dof):
                w[i] += g * w_cmd[i]
            w[3] += lever_y * w_cmd[2]
            w[4] -= lever_x * w_cmd[2]
            w[5] += lever_x * w_cmd[1] - lever_y * w_cmd[0]
        w[0] += cable_force(qx, x[n_dof], cable_k[0], cable_n[0], cable_d[0], cable_v)
        w[1] += cable_force(qy, x[n_dof + 1], cable_k[1], cable_n[1], cable_d[1], cable_v)
        for s in range(n_x):
            acc = 0.0
            for t in range(n_x):
                acc += A[s, t] * x[t]
            bw = 0.0
            for i in range(n_dof):
                bw += B[s, i] * w[i]
            j = row_mode[s]
            if j >= 0:
                bw *= 1.0 + mode_gx[j] * qx + mode_gy[j] * qy
            xn[s] = acc + bw
        for s in range(n_x):
            x[s] = xn[s]
    return -1


@numba.njit(cache=True, parallel=True, nogil=True)
def _batch_kernel(A, B, C, cA, cB, cC, cD, delay, fundamentals, max_harmonic, wave_lattice,
                  wave_nx, wave_ny, wave, out_dof, in_dof, a_cos, a_sin, w_lev, limit,
                  coil_pitch, coil_tx, coil_ty, coil_i0, coil_j0, coil_coef, coils_on,
                  cable_k, cable_n, cable_d, cable_v, row_mode, mode_gx, mode_gy,
                  x0, xc0, u0, r, f, noise, e_out, y_out, fb_out, u_out, diverged):
    for b in numba.prange(r.shape[0]):
        diverged[b] = _trial_kernel(
            A, B, C, cA, cB, cC, cD, delay, fundamentals, max_harmonic, wave_lattice, wave_nx,
            wave_ny, wave, out_dof, in_dof, a_cos, a_sin, w_lev, limit, coil_pitch, coil_tx,
            coil_ty, coil_i0, coil_j0, coil_coef, coils_on, cable_k, cable_n, cable_d, cable_v,
            row_mode, mode_gx, mode_gy, x0[b], xc0[b], u0[b], r[b], f[b], noise[b], e_out[b],
            y_out[b], fb_out[b], u_out[b])


@dataclass
class TrialSignals:
    """Per-DOF signals of one trial, shape (6, n): rows x y z rx ry rz."""

    error: np.ndarray         # r - y_measured [m | rad]
    measured: np.ndarray      # y_measured [m | rad]
    feedback: np.ndarray      # controller output [N | N m]
    total: np.ndarray         # feedback + feedforward command [N | N m]
    feedforward: np.ndarray   # [N | N m]
    diverged_at: int | None   # first sample with |e| > divergence_limit, or None
    true_error: np.ndarray | None = None  # r - C x: the error of the mover itself, no
                                          # sensor noise [m | rad]


class ClosedLoopSimulator:
    """Trials of the true plant under the nominal-designed feedback controller."""

    def __init__(self, params: MMPAParameters):
        self.params = params
        self.controller: DiscreteController = design_controller(params)
        self.plant = true_plant_discrete(params)   # python-control StateSpace, dt = Ts
        check_closed_loop_stable(self.plant, self.controller, params.delay_samples)
        self._noise_rms = np.array(params.noise_rms)
        self.wrench = TrueWrench(params)
        self._kernel_terms = self.wrench.kernel_terms()
        self._coil_table = CoilTable.of(self.wrench.coils)
        self._w_lev = params.levitation_wrench()
        # The controllers' integrator directions: cA v = v (Tustin maps s = 0 to z = 1).
        c = self.controller
        self._integrator = []
        for i in range(N_DOF):
            v = np.linalg.svd(c.A[i] - np.eye(c.A.shape[1]))[2][-1]
            gain = float(c.C[i] @ v)
            self._integrator.append(v / gain if abs(gain) > 1e-12 else np.zeros_like(v))

    def noise(self, n_samples: int, seed) -> np.ndarray:
        """Seeded white sensor noise, (6, n) [m | rad]."""
        rng = np.random.default_rng(seed)
        return rng.standard_normal((N_DOF, n_samples)) * self._noise_rms[:, None]

    def rest_state(self, r0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(plant state, controller states, command) of the loop at rest at r0 (6,):
        x = A x + B(r0) w and C x = r0 give the generalized force w that holds the mover
        (against the levitation stiffness, through the modes); the command u with
        u + M(r0) (u + w_lev) + F_cable(r0, 0) = w (M = E + G I + Lambda, true_wrench.py)
        is carried by the controllers' integrators (e = 0)."""
        A, C = np.asarray(self.plant.A), np.asarray(self.plant.C)
        B = input_matrix_at(np.asarray(self.plant.B), self.params, r0[0], r0[1])
        n_x = A.shape[0]
        rest = np.block([[np.eye(n_x) - A, -B], [C, np.zeros((N_DOF, N_DOF))]])
        sol = np.linalg.solve(rest, np.concatenate([np.zeros(n_x), r0]))
        x, w = sol[:n_x], sol[n_x:]
        E0 = self.wrench.matrix(r0[0], r0[1])
        cable = self.wrench.cable(r0[0], r0[1])
        u = np.linalg.solve(np.eye(N_DOF) + E0, w - E0 @ self._w_lev - cable)
        xc = np.stack([self._integrator[i] * u[i] for i in range(N_DOF)])
        return x, xc, u

    def _args(self):
        p, c, params = self.plant, self.controller, self.params
        coils = self.wrench.coils
        return (np.ascontiguousarray(p.A), np.ascontiguousarray(p.B),
                np.ascontiguousarray(p.C), c.A, c.B, c.C, c.D, int(params.delay_samples),
                *self._kernel_terms.arrays(), self._w_lev, float(params.divergence_limit),
                *self._coil_table.arrays(), not coils.perfect,
                np.array(params.cable_stiffness, dtype=float),
                np.array(params.cable_neutral, dtype=float),
                np.array(params.cable_drag, dtype=float), float(params.cable_drag_velocity),
                *mode_input_rows(params))

    def task_trial(self, positions: dict[int, np.ndarray],
                   feedforwards: dict[int, np.ndarray | None], window: np.ndarray, seed=0
                   ) -> tuple[TrialSignals, dict[int, ErrorMetrics]]:
        """One trial of a task: the reference position (n,) of each DOF it names (the
        others held at 0) and their feedforward (None: none), and the error metrics of
        each of those DOFs in the scanning ``window`` (a boolean mask)."""
        n = len(next(iter(positions.values())))
        r = np.zeros((N_DOF, n))
        f = np.zeros_like(r)
        for dof, position in positions.items():
            r[dof] = position
            if feedforwards.get(dof) is not None:
                f[dof] = feedforwards[dof]
        signals = self.run(r, f, seed)
        return signals, {d: error_metrics(signals.error[d], window) for d in positions}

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
        rest = [self.rest_state(references[b, :, 0]) for b in range(batch)]
        x0, xc0, u0 = (np.stack([r[i] for r in rest]) for i in range(3))
        out = [np.empty_like(references) for _ in range(4)]
        diverged = np.full(batch, -1, dtype=np.int64)
        _batch_kernel(*self._args(), x0, xc0, u0, references, ff, noise, *out, diverged)
        for b in np.nonzero(diverged >= 0)[0]:  # a stopped trial: nothing after the stop
            for signals in out:
                signals[b, :, diverged[b] + 1:] = 0.0
        true_error = out[0] + noise
        for b in np.nonzero(diverged >= 0)[0]:
            true_error[b, :, diverged[b] + 1:] = 0.0
        return [TrialSignals(out[0][b], out[1][b], out[2][b], out[3][b], ff[b],
                             None if diverged[b] < 0 else int(diverged[b]), true_error[b])
                for b in range(batch)]
