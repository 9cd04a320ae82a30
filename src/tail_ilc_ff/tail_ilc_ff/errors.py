"""The errors tail_ilc_ff raises on purpose, one family (``FeedforwardError``) for every
subpackage: a caller that wants all of them catches that; each is also the built-in kind
it always was (a ModelError is a ValueError, Busy a RuntimeError)."""
from __future__ import annotations


class FeedforwardError(Exception):
    """Every error of tail_ilc_ff that says what is wrong with an input or a state."""


class ModelError(FeedforwardError, ValueError):
    """A model directory that is missing, corrupt or does not fit the request."""


class LengthError(ModelError):
    """A reference longer than a student serves (its ``n_samples``: the trained length of
    a whole-signal student)."""


class Busy(FeedforwardError, RuntimeError):
    """More requests than ``max_pending`` are in the server."""


class Refused(FeedforwardError):
    """A service said no (request, adapt): its message, and exit code 2."""
