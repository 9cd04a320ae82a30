"""Helpers for tests that talk to real ROS 2 nodes over DDS.

``RosProcess`` starts ``ros2 run PKG EXE ...`` as a subprocess in the test session's
ROS domain and stops it with SIGINT; ``call`` makes a service call with a deadline from
an rclpy node without blocking forever. The pytest fixtures in conftest.py wrap these.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

TOKEN_VAR = "TAIL_ILC_TEST_TOKEN"


class RosProcess:
    """A node started with ``ros2 run``; output goes to ``log_path``."""

    def __init__(self, package: str, executable: str, args: list[str], log_path: Path,
                 env: dict[str, str] | None = None):
        self.cmd = ["ros2", "run", package, executable, *args]
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     env={**os.environ, **(env or {})})

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        """Send ``sig`` to the ros2 front end, wait, and return the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
                raise AssertionError(f"{self.cmd} did not exit within {timeout} s of {sig!r}:\n"
                                     + self.output()) from None
        self._log.close()
        return self.proc.returncode

    def kill(self) -> None:
        """SIGKILL the whole process group (teardown of a test that failed)."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(10)
        self._log.close()


def call(node: Node, client, request, timeout: float = 10.0):
    """Call a service with a deadline; raise AssertionError on timeout."""
    if not client.wait_for_service(timeout_sec=timeout):
        raise AssertionError(f"service {client.srv_name} not available within {timeout} s")
    future = client.call_async(request)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        executor.spin_until_future_complete(future, timeout_sec=timeout)
    finally:
        executor.remove_node(node)
        executor.shutdown()
    if not future.done():
        client.remove_pending_request(future)
        raise AssertionError(f"service {client.srv_name} did not answer within {timeout} s")
    return future.result()


def spin_until(node: Node, predicate, timeout: float = 10.0) -> bool:
    """Spin ``node`` until ``predicate()`` is true or ``timeout`` passes."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)
        executor.shutdown()
    return predicate()


def processes_with_token(token: str) -> list[int]:
    """Pids of live processes whose environment carries this test session's token."""
    needle = f"{TOKEN_VAR}={token}".encode()
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as stream:
                if needle in stream.read().split(b"\0"):
                    pids.append(int(entry))
        except OSError:
            continue
    return pids


def new_context(domain_id: int) -> rclpy.context.Context:
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    return context
