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


def test_what_start_up_built_is_outside_the_collections_while_serving(ros_domain_id):
    """A full collection while serving walks only what came after start-up (gc.freeze):
    the libraries' and the node's objects are in the permanent generation."""
    script = textwrap.dedent("""
        import gc, os, signal, sys
        import numpy, rclpy.node
        from tail_ilc_common.node_main import run_node

        def make_node():
            node = rclpy.node.Node("frozen")
            def report():
                print("frozen", gc.get_freeze_count(), "walked", len(gc.get_objects()),
                      flush=True)
                os.kill(os.getpid(), signal.SIGINT)
            node.create_timer(0.1, report)
            return node

        sys.exit(run_node("frozen", make_node))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 0, out.stdout + out.stderr
    words = out.stdout.split()
    frozen, walked = int(words[words.index("frozen") + 1]), int(words[words.index("walked") + 1])
    assert frozen > 20_000 and walked < frozen / 10, out.stdout


def test_the_callbacks_in_flight_finish_before_the_node_is_destroyed(ros_context):
    """run_node waits for what a MultiThreadedExecutor's threads still run when the spin
    ends (an answer half computed) before it destroys the node under them."""
    import threading
    import time

    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    from tail_ilc_common.node_main import finish_callbacks

    node = rclpy.create_node("in_flight", context=ros_context)
    started, done = threading.Event(), threading.Event()

    def slow():
        timer.cancel()
        started.set()
        time.sleep(0.5)
        done.set()

    timer = node.create_timer(0.01, slow)
    executor = MultiThreadedExecutor(num_threads=2, context=ros_context)
    executor.add_node(node)
    try:
        while not started.is_set():
            executor.spin_once(timeout_sec=0.1)
        assert not done.is_set()
        assert finish_callbacks(executor, grace=5.0)
        assert done.is_set()
    finally:
        executor.shutdown()
        node.destroy_node()
