"""tail_ilc_common.cpu_priority: a batch node's every thread, and its own session's
autogroup, at its nice value; a session it shares is left alone."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

SCRIPT = textwrap.dedent("""
    import os, threading
    from pathlib import Path
    from tail_ilc_common.cpu_priority import lower_cpu_priority

    gate = threading.Event()
    before = threading.Thread(target=gate.wait)  # a DDS thread, already running
    before.start()
    lower_cpu_priority(10)
    after = threading.Thread(target=gate.wait)   # started later: inherits
    after.start()
    nice = {os.getpriority(os.PRIO_PROCESS, int(t)) for t in os.listdir("/proc/self/task")}
    gate.set()
    group = Path("/proc/self/autogroup")
    print(sorted(nice), group.read_text().split()[-1] if group.exists() else "none")
""")


def run(new_session: bool) -> tuple[str, str]:
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                         timeout=60, check=True, start_new_session=new_session).stdout
    threads, group = out.rsplit(" ", 1)
    return threads, group.strip()


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="Linux threads")
def test_every_thread_and_an_own_session_get_the_nice_value():
    threads, group = run(new_session=True)
    assert threads == "[10]"
    if Path("/proc/self/autogroup").exists():
        assert group == "10"
    shared_threads, shared_group = run(new_session=False)  # this session: pytest's too
    assert shared_threads == "[10]"
    if Path("/proc/self/autogroup").exists():
        assert shared_group == Path("/proc/self/autogroup").read_text().split()[-1]


def test_a_nice_value_outside_0_to_19_is_refused():
    from tail_ilc_common.cpu_priority import lower_cpu_priority
    with pytest.raises(ValueError, match="cpu_nice: 20 is outside 0..19"):
        lower_cpu_priority(20)
    assert os.getpriority(os.PRIO_PROCESS, 0) < 20
