"""Helpers for tests that talk to real ROS 2 nodes over DDS (the process and service
helpers themselves live in tail_ilc_common, shared with the benchmarks and the demo)."""
from __future__ import annotations

import os
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from tail_ilc_common.service_call import call_service

TOKEN_VAR = "TAIL_ILC_TEST_TOKEN"


def call(node: Node, client, request, timeout: float = 10.0):
    """A service call that fails the test (AssertionError) when it times out."""
    try:
        return call_service(node, client, request, timeout)
    except TimeoutError as exc:
        raise AssertionError(str(exc)) from exc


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
