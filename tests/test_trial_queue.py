"""The sim's trial queue without ROS: one trial at a time, the learners' first, at most
max_waiting others waiting, the rest busy at once."""
from __future__ import annotations

import threading
import time

import pytest

from mmpa_sim.errors import Busy
from mmpa_sim.trial_queue import TrialQueue


def test_priority_goes_first_and_the_rest_wait_in_a_bounded_line():
    queue, order, started = TrialQueue(2), [], threading.Event()
    release = threading.Event()

    def trial(name, priority):
        try:
            with queue.turn(priority):
                order.append(name)
                started.set()
                release.wait(5)
        except Busy as exc:
            order.append(f"{name}: {exc}")

    running = threading.Thread(target=trial, args=("first", False))
    running.start()
    assert started.wait(5)
    waiting = [threading.Thread(target=trial, args=(f"public{k}", False)) for k in range(2)]
    for t in waiting:
        t.start()
    time.sleep(0.2)
    trial("third public", False)       # two wait already: busy at once
    assert order[-1].startswith("third public: busy: 2 trials wait (max_waiting_trials 2)")
    learner = threading.Thread(target=trial, args=("learner", True))
    learner.start()
    time.sleep(0.2)
    release.set()
    for t in (running, *waiting, learner):
        t.join(5)
    assert order[0] == "first" and order[2] == "learner", order
    assert queue.refused == 1
    with pytest.raises(ValueError, match="max_waiting_trials"):
        TrialQueue(-1)
