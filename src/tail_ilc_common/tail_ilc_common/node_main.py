"""The ``main()`` of every node: init, build, spin, and a clean exit.

SIGINT (KeyboardInterrupt) and SIGTERM (ExternalShutdownException) end the spin with
exit code 0; an error while building the node (a bad parameter, an unloadable model, an
unstable design) is printed as ``<name>: cannot start: ...`` with exit code 1.
"""
from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor


def run_node(name: str, make_node: Callable[[], object],
             startup_errors: tuple[type[BaseException], ...] = (),
             executor: Callable[[], Executor] = SingleThreadedExecutor, args=None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        spinner = executor()
        spinner.add_node(node)
        spinner.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError, ParameterException, *startup_errors) as exc:
        print(f"{name}: cannot start: {exc}", flush=True)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
