"""Trial 0 of a goal: the feedforward it names, or the feedforward server's answer for
its task (a warm start: the ILC iterates from the served signal instead of from mass
feedforward). Messages in, ``Learner.learn(initial=...)`` arrays out; no node here."""
from __future__ import annotations

import math

import numpy as np

from tail_ilc_common.conversions import from_float64_field
from tail_ilc_core.trajectory import AXES
from tail_ilc_msgs.srv import GetFeedforward


def signal_problem(signals, references, field: str = "initial_feedforward") -> str | None:
    """What is wrong with the signals of a goal's ``field`` (an axis the task does not
    move, twice, a length other than the references', a non-finite value), or None."""
    axes = [r.axis for r in references]
    n = len(references[0].position) if references else 0
    seen = set()
    for i, signal in enumerate(signals):
        if signal.axis not in axes:
            return (f"{field}[{i}].axis: {signal.axis!r} is not an axis of the references "
                    f"({', '.join(axes)})")
        if signal.axis in seen:
            return f"{field}[{i}].axis: {signal.axis} appears twice"
        seen.add(signal.axis)
        force = from_float64_field(signal.force)
        if len(force) != n:
            return f"{field}[{i}].force: {len(force)} samples, the references have {n}"
        if not np.all(np.isfinite(force)):
            k = int(np.argmax(~np.isfinite(force)))
            return f"{field}[{i}].force[{k}]: {force[k]!r} is not finite"
        if not math.isfinite(signal.sample_time) or signal.sample_time < 0:
            return f"{field}[{i}].sample_time: {signal.sample_time!r} must be finite and >= 0 s"
    return None


def initial_from_signals(signals, references) -> dict[int, np.ndarray]:
    """{DOF: force [N]} of feedforward signals; ValueError as ``signal_problem`` says."""
    problem = signal_problem(signals, references)
    if problem is not None:
        raise ValueError(problem)
    return {AXES.index(s.axis): from_float64_field(s.force) for s in signals}


def served_request(references) -> GetFeedforward.Request:
    """The server's default answer for every axis of the task at once."""
    return GetFeedforward.Request(references=list(references), policy="")


def initial_from_answer(answer, references) -> tuple[dict[int, np.ndarray], str]:
    """(initial feedforward, the served policy) of a GetFeedforward answer; ValueError
    with the server's message when it did not serve, or served something unfit."""
    if not answer.success:
        raise ValueError(f"the feedforward server refused: {answer.message}")
    problem = signal_problem(answer.feedforwards, references, "served feedforwards")
    if problem is not None:
        raise ValueError(problem)
    policy = answer.feedforwards[0].policy if answer.feedforwards else ""
    return initial_from_signals(answer.feedforwards, references), policy
