"""Reproducible noise seeds derived from names and counters.

A seed that depends only on what a trial is (a base seed, a trajectory id, the trial
index) and not on when or where it runs makes a dataset independent of which sim ran
which trajectory, of how many sims there were and of interruptions.
"""
from __future__ import annotations

import zlib

import numpy as np


def derived_seed(*parts: int | str) -> int:
    """A 63-bit seed from integers and strings (strings enter as their CRC-32), through
    numpy's SeedSequence: different parts give independent streams."""
    entropy = [zlib.crc32(p.encode()) if isinstance(p, str) else int(p) for p in parts]
    if any(e < 0 for e in entropy):
        raise ValueError(f"seed parts must be >= 0, got {parts!r}")
    state = np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint64)[0]
    return int(state >> np.uint64(1))


def trial_noise_seed(base: int, *parts: int | str) -> int:
    """The ``noise_seed`` of a RunTrial request named by ``parts``: derived from ``base``,
    or -1 (the sim's own sequence) when ``base`` is negative."""
    return -1 if base < 0 else derived_seed(base, *parts)
