"""tail_ilc_common.cpu_priority: a batch node's every thread, and its own session's
autogroup, at its nice value; a session it shares is left alone."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tail_ilc_common.cpu_priority import autogroup_nice

SCRIPT = textwrap.dedent("""
    import os, threading
    from tail_ilc_common.cpu_priority import autogroup_nice, lower_cpu_priority

    gate = threading.Event()
    before = threading.Thread(target=gate.wait, daemon=True)  # a DDS thread, running
    before.start()
    group_before = autogroup_nice()
    try:
        lower_cpu_priority(10)
        after = threading.Thread(target=gate.wait, daemon=True)  # started later: inherits
        after.start()
        nice = {os.getpriority(os.PRIO_PROCESS, int(t)) for t in os.listdir("/proc/self/task")}
    finally:
        gate.set()
    print(sorted(nice), group_before, autogroup_nice())
""")


def run(new_session: bool) -> tuple[str, str, str]:
    """The child's threads' nice values, and its session's autogroup nice before and
    after ``lower_cpu_priority(10)``."""
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                          timeout=60, start_new_session=new_session)
    assert done.returncode == 0, done.stderr
    threads, before, after = done.stdout.rsplit(" ", 2)
    return threads, before, after.strip()


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="Linux threads")
def test_every_thread_and_an_own_session_get_the_nice_value():
    # An own session has an autogroup of its own where the kernel makes them (None: it
    # does not, or the session is in a cgroup, which the file then does not name).
    threads, before, after = run(new_session=True)
    assert threads == "[10]"
    assert after == ("None" if before == "None" else "10")
    ours = autogroup_nice()  # this session: pytest's too, and left alone
    shared_threads, shared_before, shared_after = run(new_session=False)
    assert shared_threads == "[10]"
    assert shared_before == shared_after == str(ours)


def test_a_nice_value_outside_0_to_19_is_refused():
    from tail_ilc_common.cpu_priority import lower_cpu_priority
    with pytest.raises(ValueError, match="cpu_nice: 20 is outside 0..19"):
        lower_cpu_priority(20)
    assert os.getpriority(os.PRIO_PROCESS, 0) < 20
