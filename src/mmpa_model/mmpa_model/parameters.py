"""All numbers of the MMPA and its controller, in one validated dataclass.

Each field is declared once, with its default, unit, description and range
(``tail_ilc_core.declared``); ``config/mmpa.yaml``, the ROS params file the sim node
declares its parameters from, is generated from the declarations (``make config``), and
``load_parameters`` reads it without ROS.
"""
from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from mmpa_model.coil_array import COIL_MARGIN
from mmpa_model.sim_node_settings import SimNodeSettings
from mmpa_model.wrench_error import (
    STANDARD_GRAVITY,
    WrenchErrorTerm,
    check_total_amplitude,
    commutation_terms,
    parse_terms,
)
from tail_ilc_core.config import config_file, load_defaults
from tail_ilc_core.declared import check_declared, declare, finite
from tail_ilc_core.stroke import Stroke
from tail_ilc_core.trajectory import AXES

N_DOF = len(AXES)
SIM_NODE_PARAMETERS = frozenset(f.name for f in fields(SimNodeSettings))
"""The sim node's own parameters (sim_node_settings.py, mmpa_sim's config/sim.yaml): a
sim's params file may carry them beside the plant's; ``load_parameters`` skips them."""


HEADER = """\
The moving-magnet planar actuator (MMPA) and its feedback controller: the plant model
every package designs and simulates from (mmpa_model.parameters.load_parameters), and
the defaults of `ros2 run mmpa_sim sim` (override with --ros-args -p name:=value; the
node's own options are in mmpa_sim's config/sim.yaml). No published
parameter set of the TU/e MMPA exists; these are values typical of precision planar
stages. DOF order everywhere: x y z rx ry rz (m, rad; N, N m).
Generated from the declarations in mmpa_model/parameters.py by `make config`: edit
them there, not this file."""


def _six(v, p) -> bool:
    return len(v) == N_DOF and finite(v)


def _pair(v, p) -> bool:
    return len(v) == 2 and finite(v)


MAX_COILS = 40_000   # coils under every position of the stroke (their errors are drawn)


def _coil_pitch(v, p) -> bool:
    """0.002 m <= p < the plate's sides, and at most MAX_COILS coils over the stroke."""
    if not (finite(v) and 0.002 <= v < min(p.plate_size[:2])):
        return False
    if len(p.stroke) != 4 or not finite(p.stroke):
        return True   # the stroke's own check names it
    sx, sy = abs(p.stroke[1] - p.stroke[0]), abs(p.stroke[3] - p.stroke[2])
    count = ((sx + p.plate_size[0]) / v + 2 * COIL_MARGIN + 3) * (
        (sy + p.plate_size[1]) / v + 2 * COIL_MARGIN + 3)
    return count <= MAX_COILS


def _below_nyquist(v, p) -> bool:
    return len(v) >= 1 and finite(v) and all(0 < f < 0.5 / p.sample_time for f in v)


@dataclass(frozen=True)
class MMPAParameters:
    """Every number of the plant, its controller and the simulator (defaults: the
    shipped plant; ``config/mmpa.yaml`` is generated from these declarations)."""

    sample_time: float = declare(0.00012, "sample time Ts (8.33 kHz)", "s", "in (0, 0.1) s",
                                 lambda v, p: finite(v) and 0 < v < 0.1)
    delay_samples: int = declare(1, "computation delay", "samples", "an integer in 0..10",
                                 lambda v, p: 0 <= int(v) <= 10)
    mass: float = declare(8.0, "nominal mover mass", "kg", "> 0 kg",
                          lambda v, p: finite(v) and v > 0,
                          section="nominal rigid body (what the engineer knows)")
    plate_size: tuple[float, ...] = declare(
        (0.24, 0.24, 0.03), "mover plate length, width, height (the inertias)", "m",
        "3 sizes > 0 m", lambda v, p: len(v) == 3 and finite(v) and min(v) > 0)
    negative_stiffness: tuple[float, ...] = declare(
        (0.0, 0.0, 20000.0, 60.0, 60.0, 0.0), "levitation negative stiffness per DOF "
        "(> 0 = unstable)", "N/m | N m/rad", f"{N_DOF} finite values", _six)
    mass_error: float = declare(0.03, "true mass / nominal - 1", "", "in (-0.5, 0.5)",
                                lambda v, p: finite(v) and -0.5 < v < 0.5,
                                section="what the true plant has on top (the gap ILC learns)")
    inertia_error: float = declare(0.04, "true inertia / nominal - 1", "", "in (-0.5, 0.5)",
                                   lambda v, p: finite(v) and -0.5 < v < 0.5)
    damping: tuple[float, ...] = declare(
        (2.0, 2.0, 2.0, 0.02, 0.02, 0.02), "viscous (eddy-current) damping per DOF",
        "N s/m | N m s/rad", f"{N_DOF} finite values >= 0", lambda v, p: _six(v, p)
        and min(v) >= 0)
    mode_frequencies: tuple[float, ...] = declare(
        (720.0, 1150.0), "internal flexible-mode frequencies", "Hz", "in (0, Nyquist) Hz",
        lambda v, p: finite(v) and all(0 < f < 0.5 / p.sample_time for f in v))
    mode_damping: tuple[float, ...] = declare(
        (0.008, 0.005), "flexible-mode relative damping", "", "one value in (0, 1) per mode",
        lambda v, p: len(v) == p.n_modes and finite(v) and all(0 < z < 1 for z in v))
    mode_input: tuple[float, ...] = declare(
        (0.30, 0.15, 0.50, 0.40, 0.40, 0.05, 0.10, 0.25, 0.05, 0.05, 0.05, 0.50),
        "modal participation of the actuation, 6 per mode (output * input < 0: "
        "non-collocated)", "", f"{N_DOF} values per mode",
        lambda v, p: len(v) == N_DOF * p.n_modes and finite(v), row=N_DOF)
    mode_output: tuple[float, ...] = declare(
        (-0.60, -0.40, -0.80, -0.80, -0.80, -0.10, -0.30, -0.60, -0.10, -0.10, -0.10, -0.80),
        "modal participation in the sensors, 6 per mode", "", f"{N_DOF} values per mode",
        lambda v, p: len(v) == N_DOF * p.n_modes and finite(v), row=N_DOF)
    mode_input_gradient: tuple[float, ...] = declare(
        (0.8, 0.3, -0.5, 0.9), "change of each mode's modal input over the stroke: mode j's "
        "input is mode_input_j (1 + g_jx x + g_jy y) (the force acts where the active coils "
        "are); g_x, g_y per mode", "1/m", "2 values per mode, |g| <= 10 1/m",
        lambda v, p: len(v) == 2 * p.n_modes and finite(v) and max(map(abs, v)) <= 10,
        row=2)
    magnet_pitch: float = declare(
        0.025, "magnet pitch tau of the wrench error", "m", "> 0 m",
        lambda v, p: finite(v) and v > 0, section="position-dependent wrench error: w_true = "
        "(I + E(x, y)) w_cmd, w_cmd including the levitation force m g in z (wrench_error.py)")
    commutation_eps: float = declare(
        0.0, "shorthand for two wrench-error terms: force gains 1 + eps cos(2 pi x / pitch) "
        "on Fx, its y twin on Fy", "", "in [0, 0.2)", lambda v, p: finite(v) and 0 <= v < 0.2)
    wrench_error_terms: tuple[float, ...] = declare(
        (0.0, 0.0, 1.0, 1.0, 0.004, 0.0,     # Fx -> Fx, (x + y)
         0.0, 0.0, 1.0, -1.0, 0.003, 0.9,    # Fx -> Fx, (x - y)
         0.0, 0.0, 3.0, 3.0, 0.001, 0.4,     # Fx -> Fx, third harmonic of (x + y)
         1.0, 1.0, 1.0, 1.0, 0.003, 1.7,     # Fy -> Fy, (x + y)
         1.0, 1.0, 1.0, -1.0, 0.004, -0.6,   # Fy -> Fy, (x - y)
         1.0, 1.0, 3.0, -3.0, 0.001, 2.2,    # Fy -> Fy, third harmonic of (x - y)
         1.0, 0.0, 1.0, -1.0, 0.002, 1.2,    # Fx -> Fy
         5.0, 0.0, 1.0, 1.0, 0.0005, 0.3,    # Fx -> Tz [m]
         0.0, 2.0, 1.0, 1.0, 0.002, 0.7,     # Fz (levitation) -> Fx
         1.0, 2.0, 1.0, -1.0, 0.002, 2.1,    # Fz (levitation) -> Fy
         2.0, 2.0, 1.0, 1.0, 0.003, 0.0),    # Fz -> Fz (levitation ripple)
        "the terms of E(x, y), 6 numbers each: out_dof, in_dof, n_x, n_y, amplitude, "
        "phase: amplitude cos(2 pi (n_x x + n_y y) / pitch + phase) in entry (out, in); DOF "
        "0..5 = x y z rx ry rz; amplitude [-], [m] for a force-to-torque entry; phase [rad]. "
        "The default: a Halbach array rotated 45 degrees (fundamentals in x + y and x - y, a "
        "third harmonic), Fx -> Fy and Fx -> Tz coupling, and the levitation force leaking "
        "into x, y and z", "", "6 numbers per term, |E| small (parse_terms names a bad term)",
        lambda v, p: check_total_amplitude(p.magnet_terms()) is None, row=6)
    array_offset: tuple[float, ...] = declare(
        (3.0e-4, -2.0e-4), "offset of the magnet array from the frame the commutation "
        "assumes: its terms are evaluated at R(-theta) (q - offset)", "m",
        "x, y within +-0.1 m", lambda v, p: _pair(v, p) and max(map(abs, v)) <= 0.1)
    array_rotation: float = declare(
        1.0e-3, "rotation theta of the magnet array against that frame: its terms' "
        "wavevectors turn by theta, and so does the force it exerts (F = R(theta) F_cmd)",
        "rad", "|.| <= 0.1 rad", lambda v, p: finite(v) and abs(v) <= 0.1)
    coil_pitch: float = declare(
        0.03, "pitch of the stator's coil grid (not a multiple of the magnet pitch); the "
        "coils under the plate carry the wrench, each fading in over two pitches "
        "(coil_array.py)", "m", f">= 0.002 m, below the plate's sides, at most {MAX_COILS} "
        "coils under the stroke", _coil_pitch,
        section="the stator's coils (coil_array.py): their grid's commutation error, "
        "their own gains and placements")
    coil_error_terms: tuple[float, ...] = declare(
        (0.0, 0.0, 1.0, 0.0, 0.0015, 0.4,    # Fx -> Fx, the coil columns
         0.0, 0.0, 2.0, 0.0, 0.0006, -1.1,   # its second harmonic
         1.0, 1.0, 0.0, 1.0, 0.0015, 2.0,    # Fy -> Fy, the coil rows
         1.0, 1.0, 1.0, 1.0, 0.0004, 0.3,    # Fy -> Fy, (x + y)
         0.0, 2.0, 1.0, 0.0, 0.0008, 1.3,    # Fz (levitation) -> Fx
         1.0, 2.0, 0.0, 1.0, 0.0008, -0.5,   # Fz (levitation) -> Fy
         2.0, 2.0, 1.0, 1.0, 0.001, 0.8),    # Fz -> Fz
        "the commutation error of the coil grid: terms of E in the form of "
        "wrench_error_terms (out_dof, in_dof, n_x, n_y, amplitude, phase), with the coil "
        "pitch for tau, in the stator's frame", "",
        "6 numbers per term, |E| small (parse_terms names a bad term)",
        lambda v, p: check_total_amplitude(p.coil_terms(), "coil_error_terms") is None,
        row=6)
    coil_gain_tolerance: float = declare(
        0.003, "standard deviation of each coil's gain error g_ij", "", "in [0, 0.05]",
        lambda v, p: finite(v) and 0 <= v <= 0.05)
    coil_position_tolerance: float = declare(
        2.0e-5, "standard deviation of each coil's placement error (x and y)", "m",
        "in [0, 0.001] m", lambda v, p: finite(v) and 0 <= v <= 0.001)
    coil_seed: int = declare(7, "the coils' errors: coil (i, j) draws from (coil_seed, i, "
                             "j)", "", "in 0..2^32-1", lambda v, p: 0 <= int(v) < 2**32)
    cable_stiffness: tuple[float, ...] = declare(
        (1.0, 1.5), "the cable slab's stiffness toward its neutral point, x y", "N/m",
        "2 values in [0, 1000] N/m", lambda v, p: _pair(v, p) and 0 <= min(v)
        and max(v) <= 1000, section="the cable slab (cable_slab.py): F = -k (q - n) - d "
        "tanh(v / v_d)")
    cable_neutral: tuple[float, ...] = declare(
        (-0.35, 0.05), "where the slab pulls no force, x y", "m", "x, y within +-10 m",
        lambda v, p: _pair(v, p) and max(map(abs, v)) <= 10)
    cable_drag: tuple[float, ...] = declare(
        (0.05, 0.04), "the slab's drag against the motion, x y", "N",
        "2 values in [0, 100] N", lambda v, p: _pair(v, p) and 0 <= min(v) and max(v) <= 100)
    cable_drag_velocity: float = declare(
        0.005, "speed over which the drag turns round (tanh)", "m/s", "in [1e-5, 1] m/s",
        lambda v, p: finite(v) and 1e-5 <= v <= 1)
    stroke: Stroke = declare(
        Stroke(-0.25, 0.25, -0.25, 0.25), "x_min, x_max, y_min, y_max: references outside are "
        "refused; the trajectory server reads it too", "m",
        "[x_min, x_max, y_min, y_max] with min < max, within +-10 m",
        lambda v, p: len(v) == 4 and finite(v) and v[0] < v[1] and v[2] < v[3]
        and max(map(abs, v)) <= 10.0)
    force_to_torque_lever: float = declare(
        0.0005, "Fx -> Ty and Fy -> -Tx lever arm", "m", "|.| < 0.1 m",
        lambda v, p: finite(v) and abs(v) < 0.1)
    noise_rms: tuple[float, ...] = declare(
        (3.0e-10, 3.0e-10, 3.0e-10, 2.0e-9, 2.0e-9, 2.0e-9), "sensor noise rms per DOF",
        "m | rad", f"{N_DOF} finite values >= 0", lambda v, p: _six(v, p) and min(v) >= 0)
    seed: int = declare(1, "noise seed: trial n of a node uses (seed, node name, n)", "",
                        "in 0..2^62", lambda v, p: 0 <= int(v) <= 2**62)
    crossover: tuple[float, ...] = declare(
        (100.0, 100.0, 80.0, 80.0, 80.0, 80.0), "feedback bandwidth per DOF", "Hz",
        "> 0 and < 0.2 / sample_time Hz", lambda v, p: _six(v, p) and min(v) > 0
        and max(v) < 0.2 / p.sample_time,
        section="feedback: rigid-body decoupling + PID with 2nd-order lowpass per DOF")
    integrator_ratio: float = declare(10.0, "crossover / integrator corner", "", "> 1",
                                      lambda v, p: finite(v) and v > 1)
    derivative_ratio: float = declare(3.0, "crossover / derivative (lead) corner", "", "> 1",
                                      lambda v, p: finite(v) and v > 1)
    lowpass_ratio: float = declare(5.0, "lowpass corner / crossover", "", "> 1",
                                   lambda v, p: finite(v) and v > 1)
    lowpass_damping: float = declare(0.5, "lowpass relative damping", "", "in (0, 2)",
                                     lambda v, p: finite(v) and 0 < v < 2)
    notch: bool = declare(False, "notches at notch_frequencies in every DOF's controller",
                          "", "true or false", lambda v, p: isinstance(v, bool))
    notch_frequencies: tuple[float, ...] = declare(
        (720.0,), "the flexible modes to notch (from an FRF measurement)", "Hz",
        "one or more frequencies in (0, Nyquist) Hz", _below_nyquist)
    notch_depth: float = declare(0.1, "|N| at the notch frequency (0.1 = -20 dB)", "",
                                 "in [0, 1)", lambda v, p: finite(v) and 0 <= v < 1)
    notch_width: float = declare(0.2, "relative damping of the notch's poles (its width)",
                                 "", "in (0, 2)", lambda v, p: finite(v) and 0 < v < 2)
    divergence_limit: float = declare(
        0.001, "|error| that stops a trial as diverged", "m | rad", "> 0",
        lambda v, p: finite(v) and v > 0, section="the trial simulator's limits")
    max_samples: int = declare(200000, "cap on the samples of one trial", "",
                               "in 2..1e8 (safety limit)", lambda v, p: 2 <= int(v) <= 10**8)

    @classmethod
    def from_mapping(cls, values: dict) -> MMPAParameters:
        """Build from a name -> value mapping (lists become tuples; a name not given keeps
        its default); then validate."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"MMPA parameters: unknown {unknown} (known: {sorted(names)})")
        params = cls(**{k: tuple(float(x) for x in v) if isinstance(v, (list, tuple)) else v
                        for k, v in values.items()})
        if len(params.stroke) == 4:   # the one Stroke type (a wrong length: validate names it)
            object.__setattr__(params, "stroke", Stroke(*params.stroke))
        params.validate()
        return params

    def replace(self, **changes) -> MMPAParameters:
        """A copy with some fields changed (validated)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return MMPAParameters.from_mapping(values)

    @functools.cached_property   # frozen: every value is fixed, computed once per plant
    def fingerprint(self) -> str:
        """12 hex digits of SHA-256 over every value: the same plant, the same string
        (a record's provenance says which plant learned it)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()[:12]

    @property
    def n_modes(self) -> int:
        return len(self.mode_frequencies)

    def nominal_inertia(self) -> np.ndarray:
        """Nominal mass and inertias per DOF [kg | kg m^2] of a uniform plate."""
        a, b, h = self.plate_size
        m = self.mass
        return np.array([m, m, m, m * (b**2 + h**2) / 12, m * (a**2 + h**2) / 12,
                         m * (a**2 + b**2) / 12])

    def magnet_terms(self) -> tuple[WrenchErrorTerm, ...]:
        """The magnet array's terms of E: ``commutation_eps``' two, then
        ``wrench_error_terms`` (true_wrench.py adds the coils' and the rest)."""
        return commutation_terms(self.commutation_eps) + parse_terms(self.wrench_error_terms)

    def coil_terms(self) -> tuple[WrenchErrorTerm, ...]:
        """The coil grid's terms of E (``coil_error_terms``)."""
        return parse_terms(self.coil_error_terms, "coil_error_terms")

    def levitation_wrench(self) -> np.ndarray:
        """The static part of the commanded wrench: the true weight m g in z [N]."""
        w = np.zeros(N_DOF)
        w[2] = self.true_inertia()[2] * STANDARD_GRAVITY
        return w

    def outside_stroke(self, x: np.ndarray, y: np.ndarray) -> str | None:
        """None, or what leaves the stroke: the first sample of x or y outside it."""
        for name, values, lo, hi in (("x", x, *self.stroke[:2]), ("y", y, *self.stroke[2:])):
            values = np.asarray(values, dtype=float)
            bad = (values < lo) | (values > hi)
            if bad.any():
                k = int(np.argmax(bad))
                return (f"{name} = {values[k]:.6g} m at sample {k} is outside the stroke "
                        f"[{lo:g}, {hi:g}] m")
        return None

    def true_inertia(self) -> np.ndarray:
        scale = np.array([1 + self.mass_error] * 3 + [1 + self.inertia_error] * 3)
        return self.nominal_inertia() * scale

    def validate(self) -> None:
        """Each field against its declaration (the first refused one is named)."""
        check_declared(self)


def default_config_path() -> Path:
    """config/mmpa.yaml of the installed package (or of the source tree)."""
    return config_file("mmpa_model", "mmpa.yaml", __file__)


def load_parameters(path: str | Path | None = None, **overrides) -> MMPAParameters:
    """The parameters of config/mmpa.yaml, updated by those of a params file ``path``
    (its one node section, any name: a plant file may set only what differs), then by
    ``overrides``; validated."""
    values = load_defaults(default_config_path())
    if path:
        values.update({k: v for k, v in load_defaults(Path(path)).items()
                       if k not in SIM_NODE_PARAMETERS})
    values.update(overrides)
    return MMPAParameters.from_mapping(values)


def write_parameters(params: MMPAParameters, path: str | Path, section: str = "/**") -> Path:
    """A ROS params file of every parameter under ``section`` ("/**": every node, so a
    sim renamed with __node:=... reads it too)."""
    import yaml

    values = {f.name: list(v) if isinstance(v := getattr(params, f.name), tuple) else v
              for f in fields(params)}
    path = Path(path)
    path.write_text(yaml.safe_dump({section: {"ros__parameters": values}}, sort_keys=False))
    return path

