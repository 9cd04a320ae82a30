"""What separates the true plant from the nominal model, effect by effect: the
parameters each effect is made of and the values that remove it. The error budget
(``ros2 run mmpa_sim budget``) and the report switch effects off with these, one at a
time or all but one."""
from __future__ import annotations

from mmpa_model.parameters import N_DOF, MMPAParameters

EFFECTS: dict[str, dict] = {
    "mass and inertia error": {"mass_error": 0.0, "inertia_error": 0.0},
    "damping": {"damping": (0.0,) * N_DOF},
    "magnet lattice": {"commutation_eps": 0.0, "wrench_error_terms": (0.0,) * 6},
    "array misalignment": {"array_offset": (0.0, 0.0), "array_rotation": 0.0},
    "coil grid": {"coil_error_terms": (0.0,) * 6},
    "coil tolerances": {"coil_gain_tolerance": 0.0, "coil_position_tolerance": 0.0},
    "cable slab": {"cable_stiffness": (0.0, 0.0), "cable_drag": (0.0, 0.0)},
    "flexible modes": {"mode_input": None},
    "mode input over the stroke": {"mode_input_gradient": None},
    "force-to-torque lever": {"force_to_torque_lever": 0.0},
}
"""Effect -> the parameter values that remove it (None: zeros of the parameter's length)."""


def without(params: MMPAParameters, names) -> MMPAParameters:
    """The plant with the effects ``names`` removed."""
    unknown = sorted(set(names) - set(EFFECTS))
    if unknown:
        raise ValueError(f"unknown effects {unknown}; known: {', '.join(EFFECTS)}")
    changes = {}
    for name in names:
        for key, value in EFFECTS[name].items():
            changes[key] = (0.0,) * len(getattr(params, key)) if value is None else value
    return params.replace(**changes)


def only(params: MMPAParameters, name: str) -> MMPAParameters:
    """The nominal plant with the effect ``name`` alone (the misalignment acts on the
    magnet lattice: it keeps the lattice, and so does the modes' gradient the modes)."""
    keep = {name} | ({"magnet lattice"} if name == "array misalignment" else set()) | (
        {"flexible modes"} if name == "mode input over the stroke" else set())
    return without(params, [e for e in EFFECTS if e not in keep])
