"""The everyday ros2cli verbs for the project's pip environment (the ROS 2 Jazzy wheels
have no ros2cli), laid out as ros2cli's: one module per command with each sub-verb's
arguments and main (``topic_verb.py`` ... ``interface_verb.py``), registered in
``COMMANDS``; their arguments and output formats are ros2cli's as far as they apply.
``front_end.py`` (the ``ros2`` command) hands them here; ``run``, ``pkg`` and ``bag`` it
does itself."""
from __future__ import annotations

import argparse
import importlib
import signal
import sys

COMMANDS = {"topic": "topic_verb", "service": "service_verb", "action": "action_verb",
            "param": "param_verb", "node": "node_verb", "interface": "interface_verb"}
"""Command -> its module (imported when a command runs: the front end's ``run`` and
``pkg`` read this table with the standard library alone)."""


def command(name: str):
    return importlib.import_module(f"tail_ilc_cli.{COMMANDS[name]}")


def parser() -> argparse.ArgumentParser:
    """Every command's sub-verbs, each with its ``main`` as a default of its arguments."""
    root = argparse.ArgumentParser(prog="ros2")
    verbs = root.add_subparsers(dest="verb", required=True)
    for name in COMMANDS:
        command(name).add_arguments(verbs)
    return root


def main(argv: list[str]) -> int:
    # Ctrl-C (or a SIGINT sent by a script) ends a verb with KeyboardInterrupt, also when
    # the process was started with SIGINT ignored (a background job of a shell script)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    args = parser().parse_args(argv)
    try:
        if not command(args.verb).NEEDS_NODE:
            return args.main(args)
        from tail_ilc_cli import graph
        with graph.cli_node(args.spin_time, getattr(args, "cli_node_name", None)) as (
                node, executor):
            return args.main(node, executor, args)
    except (LookupError, ValueError, TimeoutError) as exc:
        print(exc.args[0] if exc.args else str(exc), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
