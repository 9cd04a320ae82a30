"""The ``main()`` of every node and command-line client: init, build, spin, clean exit.

SIGINT and SIGTERM end the spin with exit code 0 after the callback in progress (one
that comes while the node is being built ends the start-up, exit code 0); an error
while building the node (a bad parameter, an unloadable model, an unstable
design) is printed as ``<name>: cannot start: ...`` with exit code 1.
"""
from __future__ import annotations

import gc
import signal
import threading
import traceback
from collections.abc import Callable
from typing import TypeVar

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from tail_ilc_common.heap import bound_heap

T = TypeVar("T")


class _SignalStop:
    """SIGINT and SIGTERM from ``rclpy.init`` on: always a flag that ends the spin; while
    the node is still being built (or torn down) also a KeyboardInterrupt, so a long
    start-up is cut short. The flag matters when a library swallows that
    KeyboardInterrupt: a signal during start-up is then not lost, the spin ends at once."""

    def __init__(self) -> None:
        self.requested = threading.Event()
        self.spinning = False

    def __call__(self, _signum, _frame) -> None:
        self.requested.set()
        if not self.spinning:
            raise KeyboardInterrupt


_STOP = _SignalStop()


def init_without_signal_handlers(args=None) -> None:
    """``rclpy.init`` without rclpy's SIGINT/SIGTERM handlers, ours instead (see
    spin_until_signal)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _STOP)


def freeze_startup_objects() -> None:
    """Collect once, then move every object alive (the imported libraries and the built
    node: about 250 000 in the feedforward server, torch's among them) into the garbage
    collector's permanent generation (``gc.freeze``). A full collection while serving
    then walks only what came after (it took ~140 ms, holding the GIL, over the server's
    start-up objects), and the interpreter's last collection at exit skips them (the
    server's exit after its bag is closed: ~1.1 s before, ~0.3 s after). The price: a
    frozen object is never collected as part of a reference cycle (a start-up model
    swapped out later is freed by reference counting alone)."""
    gc.collect()
    gc.freeze()


def spin_until_signal(spinner: Executor, period: float = 0.2) -> None:
    """Spin until SIGINT or SIGTERM (also one that came while the node was being built).
    The signal only sets a flag: the callback running when it comes (a service answer
    half sent, a message half written) completes, and the spin ends within ``period``
    [s] after it. rclpy's own handlers would shut the context down under that callback
    and raise KeyboardInterrupt inside it."""
    _STOP.spinning = True
    try:
        while not _STOP.requested.is_set() and spinner.context.ok():
            spinner.spin_once(timeout_sec=period)
    finally:
        _STOP.spinning = False


def finish_callbacks(spinner: Executor, grace: float = 10.0) -> bool:
    """Wait up to ``grace`` [s] for the callbacks still running on the executor's threads
    (a MultiThreadedExecutor's answers in flight) before the node is destroyed under
    them: a publisher destroyed under a callback fails it with InvalidHandle, and its
    client gets "internal error". rclpy's Executor.shutdown does not wait (it tests the
    flag it has just set), so its work tracker is asked directly. True when none is left."""
    tracker = getattr(spinner, "_work_tracker", None)
    return tracker is None or tracker.wait(grace)


def run_node(name: str, make_node: Callable[[], object],
             startup_errors: tuple[type[BaseException], ...] = (),
             executor: Callable[[object], Executor] = lambda _node: SingleThreadedExecutor(),
             args=None, reuse_heap_pages: bool = False) -> int:
    """Init, build the node, spin it with ``executor(node)`` until SIGINT/SIGTERM (its
    heap bounded first: ``heap.bound_heap(reuse_heap_pages)``). Then ``node.stopping()``
    when it has one (a server answers what waits and finishes what computes), the
    callbacks in flight are waited for, and the node is destroyed."""
    bound_heap(reuse_heap_pages)
    init_without_signal_handlers(args)
    node = None
    try:
        try:
            node = make_node()
        except (ValueError, OSError, ParameterException, *startup_errors) as exc:
            print(f"{name}: cannot start: {exc}", flush=True)
            return 1
        spinner = executor(node)
        spinner.add_node(node)
        freeze_startup_objects()
        spin_until_signal(spinner)
        if hasattr(node, "stopping"):   # what its callbacks still wait for, ended first
            node.stopping()
        finish_callbacks(spinner)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - while serving: say so, with the traceback
        print(f"{name}: stopped by an unexpected error while serving: {exc!r}\n"
              f"{traceback.format_exc()}", flush=True)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def spin_until_done(node, work: Callable[[], T], num_threads: int = 8,
                    on_interrupt: Callable[[], None] | None = None, grace: float = 5.0) -> T:
    """Run ``work()`` in a thread while a MultiThreadedExecutor spins ``node`` here.

    For command-line clients whose work calls services from plain threads
    (``call_from_thread``): the executor spins in the calling (main) thread and is shut
    down only after its last spin has returned. A background spinner thread still inside
    rcl's wait when the process exits can abort it ("terminate called without an active
    exception"). Returns the result of ``work()`` or raises its exception. On SIGINT (or
    a context shut down by it) ``on_interrupt()`` tells the work to stop, the work gets
    ``grace`` seconds to return (so that no thread calls into a destroyed node), and
    KeyboardInterrupt is raised.
    """
    executor = MultiThreadedExecutor(num_threads=num_threads, context=node.context)
    executor.add_node(node)
    future = Future()  # no executor: its done callback (wake) runs in the work thread

    def target() -> None:
        try:
            future.set_result(work())
        except BaseException as exc:  # handed to the main thread
            future.set_exception(exc)

    thread = threading.Thread(target=target, name="work", daemon=True)
    thread.start()
    try:
        executor.spin_until_future_complete(future)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
    if not future.done():
        if on_interrupt is not None:
            on_interrupt()
        thread.join(grace)
        raise KeyboardInterrupt
    return future.result()
