"""The one registry of students: each student lives in a module of its own with its
class, its training (``fit``), its spec schema and its declared training settings, and
names itself in a ``StudentKind`` (student_api.py); this list is the only other place
a student is named. The model, the trainer, the report and the demo read ``REGISTRY``.
The order is the training order (nn_planar, seq_ilc and field_net use the wavevectors
basis_ff found). Adding a student: docs/develop.md.
"""
from __future__ import annotations

from tail_ilc_ff.students import basis_ff, lti_ilc, neural_field, nn_ilc, planar_nets, tail_ilc
from tail_ilc_ff.students.student_api import StudentKind

REGISTRY: dict[str, StudentKind] = {k.name: k for k in (
    tail_ilc.TAIL_ILC,
    tail_ilc.TAIL_ILC_LIN,
    lti_ilc.KIND,
    basis_ff.KIND,
    nn_ilc.KIND,
    planar_nets.NN_PLANAR,
    planar_nets.SEQ_ILC,
    neural_field.KIND,
)}
STUDENTS: tuple[str, ...] = tuple(REGISTRY)
