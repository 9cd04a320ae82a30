"""Service calls with a deadline, from outside any executor callback."""
from __future__ import annotations

import threading
import time
from contextlib import contextmanager

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy

SHARED_SERVICE_DEPTH = 100
"""Answers a client of a shared service keeps until its process takes them (below)."""


def shared_service_qos(depth: int = SHARED_SERVICE_DEPTH) -> QoSProfile:
    """The QoS of a client of a service that many clients call at once
    (/tail_ilc_ff/get_feedforward). rmw_fastrtps sends every answer of a service to every
    client of it, in every process, and each client's reader keeps the ``depth`` latest
    until its process takes them and drops the rest: at rclpy's depth of 10, a client
    whose process is not scheduled while more than 10 answers to others arrive loses its
    own and times out. A deeper history costs nothing while the process keeps up (an
    answer leaves it once taken)."""
    return QoSProfile(depth=depth, reliability=QoSReliabilityPolicy.RELIABLE)


class OnDemandClient:
    """A client that exists only while calls use it: created for the first, destroyed
    after the last. rmw_fastrtps sends every answer of a service to every client of it
    (ros2/rclcpp#2397), so a node that holds a client it seldom calls takes, and drops,
    every answer the service gives anyone (the expert beside a busy feedforward server
    in bench/load.py). A new client matches the server in milliseconds;
    ``call_from_thread`` waits for that."""

    def __init__(self, node: Node, srv_type, srv_name: str, **kwargs):
        try:  # a bad name is refused now, at start-up, not at the first call
            node.resolve_service_name(srv_name)
        except Exception as exc:  # noqa: BLE001 - rcl's RCLError for any invalid name
            raise ValueError(f"service name {srv_name!r}: {exc}") from None
        self.node, self.srv_type, self.srv_name, self.kwargs = node, srv_type, srv_name, kwargs
        self._lock = threading.Lock()
        self._client = None
        self._users = 0

    @property
    def exists(self) -> bool:
        return self._client is not None

    @contextmanager
    def client(self):
        """The client, for the calls inside the ``with``."""
        with self._lock:
            if self._client is None:
                self._client = self.node.create_client(self.srv_type, self.srv_name,
                                                       **self.kwargs)
            self._users += 1
            client = self._client
        try:
            yield client
        finally:
            with self._lock:
                self._users -= 1
                if self._users == 0:
                    self.node.destroy_client(self._client)
                    self._client = None


class ServiceTimeout(TimeoutError):
    """The service was not available, or did not answer, in time."""


def wait_for_service(client, timeout: float, say=None) -> bool:
    """``client.wait_for_service`` that says what it waits for (``say(text)``) when the
    service is not there within a second: a graph started at once has nodes that serve
    seconds after their clients start."""
    if client.wait_for_service(timeout_sec=min(1.0, timeout)):
        return True
    if say is not None:
        say(f"waiting for service {client.srv_name} (up to {timeout:g} s)")
    return client.wait_for_service(timeout_sec=max(timeout - 1.0, 0.0))


def spin_future(node: Node, future, timeout: float):
    """The result of ``future`` (a goal's acceptance, its result), ``node`` spun on a
    private executor until it is done; ServiceTimeout after ``timeout`` [s]. A future
    already done (its answer taken while another one was awaited) is not spun again: its
    done callback would go to the executor that completed it, shut down since."""
    if future.done():
        return future.result()
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        executor.spin_until_future_complete(future, timeout_sec=timeout)
    finally:
        executor.remove_node(node)
        executor.shutdown()
    if not future.done():
        raise ServiceTimeout(f"no answer within {timeout} s")
    return future.result()


def call_service(node: Node, client, request, timeout: float = 10.0, retries: int = 1):
    """``client.call_async(request)`` spun on a private executor until answered or
    ``timeout`` [s] passes; then sent again up to ``retries`` times (a response can be
    lost when the client's response reader matches the server only after the request
    went out), and ServiceTimeout at the end. Never call from a callback."""
    if not wait_for_service(client, timeout, node.get_logger().info):
        raise ServiceTimeout(f"service {client.srv_name} not available within {timeout} s")
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        for _ in range(retries + 1):
            future = client.call_async(request)
            executor.spin_until_future_complete(future, timeout_sec=timeout)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
    finally:
        executor.remove_node(node)
        executor.shutdown()
    raise ServiceTimeout(f"service {client.srv_name} did not answer within {timeout} s "
                         f"({retries + 1} attempts)")


def call_from_thread(client, request, timeout: float = 10.0,
                     cancel: threading.Event | None = None, say=None):
    """A service call from a worker thread while an executor spins the node elsewhere;
    ServiceTimeout when the service is missing or does not answer in ``timeout`` [s], or
    at once when ``cancel`` is set (the process is stopping); ``say`` as in
    wait_for_service."""
    if not client.service_is_ready() and not wait_for_service(client, timeout, say):
        raise ServiceTimeout(f"service {client.srv_name} not available within {timeout} s")
    if cancel is not None and cancel.is_set():
        raise ServiceTimeout(f"service {client.srv_name}: call cancelled")
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _f: done.set())
    deadline = time.monotonic() + timeout
    while not done.wait(min(0.05, max(deadline - time.monotonic(), 0.0))):
        if cancel is not None and cancel.is_set() or time.monotonic() >= deadline:
            client.remove_pending_request(future)
            why = "call cancelled" if cancel is not None and cancel.is_set() else \
                f"did not answer within {timeout} s"
            raise ServiceTimeout(f"service {client.srv_name} {why}")
    return future.result()
