"""The errors the sim node raises on purpose, one family (``SimError``); each is also the
built-in kind it always was (a TrialInputError is a ValueError, Busy a RuntimeError)."""
from __future__ import annotations


class SimError(Exception):
    """Every error of mmpa_sim that says what is wrong with a request or a state."""


class TrialInputError(SimError, ValueError):
    """A RunTrial request that cannot be simulated: the field and the limit named."""


class Busy(SimError, RuntimeError):
    """``max_waiting`` trials of other callers already wait."""
