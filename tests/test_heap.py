"""tail_ilc_common.heap: a node at rest keeps no request's memory."""
import subprocess
import sys
import textwrap

HEAP_SCRIPT = textwrap.dedent("""
    import sys, time
    import numpy as np
    from tail_ilc_common.heap import bound_heap

    def rss_mb():
        for line in open("/proc/self/status"):
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024

    bound = sys.argv[1] != "glibc"
    if bound:
        assert bound_heap(reuse_pages=sys.argv[1] == "reuse")
    before = rss_mb()
    for _ in range(3):  # requests of 1.6 MB signals, small objects allocated between them
        signals = [np.ones(200_000) for _ in range(150)]
        small = [np.ones(100) for _ in range(1000)]
        del signals
    deadline = time.monotonic() + (10 if bound else 1)
    while time.monotonic() < deadline and rss_mb() > before + 50:
        time.sleep(0.1)
    print(round(rss_mb() - before))
""")


def test_a_node_at_rest_gives_its_requests_memory_back():
    """bound_heap() (run_node's first step): 240 MB of freed signals are given back, at
    once or (reuse_pages) within seconds; glibc on its own keeps them (the control)."""
    kept = {mode: int(subprocess.run([sys.executable, "-c", HEAP_SCRIPT, mode],
                                     capture_output=True, text=True, timeout=60,
                                     check=True).stdout)
            for mode in ("bound", "reuse", "glibc")}
    assert kept["bound"] < 50 and kept["reuse"] < 50 < kept["glibc"], kept
