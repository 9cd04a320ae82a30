"""Whose messages count: a topic's messages are taken only while every publisher on it
is a node trusted to publish there, one node per trusted name.

rclpy does not tell a subscriber which publisher sent a message, so the check is on the
topic: the graph's publishers (node name and GID) every time it is asked, and the
subscription's matched count between two looks. A publisher of another node name, two
publishers of one trusted name (a duplicate node, an impostor), or a publisher that came
and went before it could be seen (the matched total grew past the GIDs seen) taints the
topic for ``hold_s`` seconds: nothing it carries counts meanwhile, and the names are
reported once. Without SROS2 (not in these wheels) a node that takes a trusted name
while the real one is gone cannot be told apart; see docs/faults.md.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field


@dataclass
class PublisherTrust:
    trusted: frozenset[str]         # fully qualified node names ("/mmpa_sim")
    hold_s: float = 60.0            # a taint lasts this long after it was last seen
    seen: set = field(default_factory=set)          # every publisher GID seen
    unseen: int = 0                                 # publishers that came and went unseen
    tainted_until: float = 0.0
    reported: set = field(default_factory=set)      # problems already reported

    def observe(self, publishers: list[tuple[str, bytes]], matched_total: int | None = None,
                now: float | None = None) -> list[str]:
        """One look at the topic's publishers ((node name, GID) each) and the matched
        total so far; the problems not reported before."""
        now = time.monotonic() if now is None else now
        problems = []
        names = [name for name, _ in publishers]
        for name in sorted(set(names)):
            if name not in self.trusted:
                problems.append(f"a publisher of node {name}, not a trusted one "
                                f"({', '.join(sorted(self.trusted))})")
            elif names.count(name) > 1:
                problems.append(f"{names.count(name)} publishers of node {name}: a "
                                "duplicate node or an impostor")
        self.seen.update(gid for _, gid in publishers)
        missed = (matched_total or 0) - len(self.seen) - self.unseen
        if missed > 0:
            problems.append("a publisher came and went unseen")
            self.unseen += missed
        if problems:
            self.tainted_until = now + self.hold_s
        new = [p for p in problems if p not in self.reported]
        self.reported.update(new)
        return new

    def trusted_now(self, now: float | None = None) -> bool:
        """No taint within the last ``hold_s`` seconds."""
        return (time.monotonic() if now is None else now) >= self.tainted_until
