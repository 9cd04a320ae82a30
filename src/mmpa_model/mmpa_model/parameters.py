"""All numbers of the MMPA and its controller, in one validated dataclass.

The defaults live in this package's ``config/mmpa.yaml`` (a ROS params file);
``load_parameters`` reads them without ROS, the sim node declares them as ROS parameters.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from mmpa_model.wrench_error import (
    STANDARD_GRAVITY,
    WrenchErrorTerm,
    check_total_amplitude,
    commutation_terms,
    parse_terms,
)
from tail_ilc_core.config import config_file, load_defaults
from tail_ilc_core.trajectory import AXES

N_DOF = len(AXES)
SIM_NODE_PARAMETERS = ("publish_pose_wrench", "pose_wrench_rate", "exposure_time")
"""The sim node's own parameters (mmpa_sim's config/sim.yaml): a sim's params file may
carry them beside the plant's; ``load_parameters`` skips them (tests check the list)."""


@dataclass(frozen=True)
class MMPAParameters:
    sample_time: float
    delay_samples: int
    mass: float
    plate_size: tuple[float, ...]
    negative_stiffness: tuple[float, ...]
    mass_error: float
    inertia_error: float
    damping: tuple[float, ...]
    mode_frequencies: tuple[float, ...]
    mode_damping: tuple[float, ...]
    mode_input: tuple[float, ...]
    mode_output: tuple[float, ...]
    commutation_eps: float
    magnet_pitch: float
    wrench_error_terms: tuple[float, ...]
    stroke: tuple[float, ...]
    force_to_torque_lever: float
    noise_rms: tuple[float, ...]
    seed: int
    crossover: tuple[float, ...]
    integrator_ratio: float
    derivative_ratio: float
    lowpass_ratio: float
    lowpass_damping: float
    notch: bool
    notch_frequencies: tuple[float, ...]
    notch_depth: float
    notch_width: float
    divergence_limit: float
    max_samples: int
    compute_threads: int

    @classmethod
    def from_mapping(cls, values: dict) -> MMPAParameters:
        """Build from a name -> value mapping (lists become tuples); then validate."""
        names = {f.name for f in fields(cls)}
        unknown, missing = sorted(set(values) - names), sorted(names - set(values))
        if unknown or missing:
            raise ValueError(f"MMPA parameters: unknown {unknown}, missing {missing}")
        params = cls(**{k: tuple(float(x) for x in v) if isinstance(v, (list, tuple)) else v
                        for k, v in values.items()})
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

    def wrench_errors(self) -> tuple[WrenchErrorTerm, ...]:
        """Every term of E(x, y): ``commutation_eps``' two, then ``wrench_error_terms``."""
        return commutation_terms(self.commutation_eps) + parse_terms(self.wrench_error_terms)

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
        def check(name: str, ok: bool, limit: str) -> None:
            if not ok:
                raise ValueError(f"parameter {name} = {getattr(self, name)!r}: must be {limit}")

        def finite(values) -> bool:
            return all(math.isfinite(float(v)) for v in np.ravel(values))

        check("sample_time", finite([self.sample_time]) and 0 < self.sample_time < 0.1,
              "in (0, 0.1) s")
        check("delay_samples", 0 <= int(self.delay_samples) <= 10, "an integer in 0..10")
        check("mass", finite([self.mass]) and self.mass > 0, "> 0 kg")
        check("plate_size", len(self.plate_size) == 3 and finite(self.plate_size)
              and min(self.plate_size) > 0, "3 sizes > 0 m")
        for name in ("negative_stiffness", "damping", "noise_rms", "crossover"):
            values = getattr(self, name)
            check(name, len(values) == N_DOF and finite(values), f"{N_DOF} finite values")
        check("damping", min(self.damping) >= 0, ">= 0")
        check("noise_rms", min(self.noise_rms) >= 0, ">= 0")
        check("crossover", min(self.crossover) > 0
              and max(self.crossover) < 0.2 / self.sample_time, "> 0 and < 0.2 / sample_time Hz")
        check("mass_error", finite([self.mass_error]) and -0.5 < self.mass_error < 0.5,
              "in (-0.5, 0.5)")
        check("inertia_error", finite([self.inertia_error]) and -0.5 < self.inertia_error < 0.5,
              "in (-0.5, 0.5)")
        nm = self.n_modes
        check("mode_frequencies", finite(self.mode_frequencies) and all(
            0 < f < 0.5 / self.sample_time for f in self.mode_frequencies), "in (0, Nyquist) Hz")
        check("mode_damping", len(self.mode_damping) == nm and finite(self.mode_damping)
              and all(0 < z < 1 for z in self.mode_damping), "one value in (0, 1) per mode")
        for name in ("mode_input", "mode_output"):
            check(name, len(getattr(self, name)) == N_DOF * nm and finite(getattr(self, name)),
                  f"{N_DOF} values per mode ({N_DOF * nm})")
        check("commutation_eps", finite([self.commutation_eps])
              and 0 <= self.commutation_eps < 0.2, "in [0, 0.2)")
        check("magnet_pitch", finite([self.magnet_pitch]) and self.magnet_pitch > 0, "> 0 m")
        check_total_amplitude(self.wrench_errors())  # parse_terms names a bad term
        x0, x1, y0, y1 = (self.stroke + (0.0,) * 4)[:4]
        check("stroke", len(self.stroke) == 4 and finite(self.stroke) and x0 < x1 and y0 < y1
              and max(map(abs, self.stroke)) <= 10.0,
              "[x_min, x_max, y_min, y_max] with min < max, within +-10 m")
        check("force_to_torque_lever", finite([self.force_to_torque_lever])
              and abs(self.force_to_torque_lever) < 0.1, "|.| < 0.1 m")
        for name in ("integrator_ratio", "derivative_ratio", "lowpass_ratio"):
            check(name, finite([getattr(self, name)]) and getattr(self, name) > 1, "> 1")
        check("lowpass_damping", 0 < self.lowpass_damping < 2, "in (0, 2)")
        check("notch", isinstance(self.notch, bool), "true or false")
        check("notch_frequencies", len(self.notch_frequencies) >= 1
              and finite(self.notch_frequencies) and all(
                  0 < f < 0.5 / self.sample_time for f in self.notch_frequencies),
              "one or more frequencies in (0, Nyquist) Hz")
        check("notch_depth", finite([self.notch_depth]) and 0 <= self.notch_depth < 1,
              "in [0, 1)")
        check("notch_width", finite([self.notch_width]) and 0 < self.notch_width < 2,
              "in (0, 2)")
        check("divergence_limit", finite([self.divergence_limit]) and self.divergence_limit > 0,
              "> 0")
        check("max_samples", 2 <= int(self.max_samples) <= 10**8, "in 2..1e8 (safety limit)")
        check("seed", 0 <= int(self.seed) <= 2**62, "in 0..2^62")
        check("compute_threads", 0 <= int(self.compute_threads) <= 64, "in 0..64")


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
