"""tail_ilc_common.node_main: a signal is never lost, also one that comes while the node
is still being built and that a library swallows there."""
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.graph

SCRIPT = textwrap.dedent("""
    import os, signal, sys, time
    import rclpy.node
    from tail_ilc_common.node_main import run_node

    def make_node():
        node = rclpy.node.Node("swallower")
        try:  # a library that catches everything, as some do around their own work
            os.kill(os.getpid(), signal.{sig})
            time.sleep(0.5)
        except BaseException:
            pass
        print("built", flush=True)
        return node

    sys.exit(run_node("swallower", make_node))
""")


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_swallowed_during_start_up_still_stops_the_node(sig, ros_domain_id):
    out = subprocess.run([sys.executable, "-c", SCRIPT.format(sig=sig)], capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "built" in out.stdout


def test_a_signal_during_start_up_ends_the_start_up(ros_domain_id):
    script = SCRIPT.replace("except BaseException:\n        pass", "finally:\n        pass")
    out = subprocess.run([sys.executable, "-c", script.format(sig="SIGINT")],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "built" not in out.stdout  # the KeyboardInterrupt cut the build short
