"""ros2 -- the TAIL-ILC testbed's stand-in for ros2cli (``ros2 run`` and the everyday verbs).

The ROS 2 Jazzy PyPI wheels carry no ros2cli, so this package installs the console script
``ros2`` (``scripts/setup.sh`` skips the package where a real ros2cli is present); run and
pkg import the standard library only. It implements ``run``
exactly as ros2run resolves executables: the package's prefix from the ament index
(``share/ament_index/resource_index/packages/PKG`` on AMENT_PREFIX_PATH), then the one
executable file named EXE under ``<prefix>/lib/PKG`` (dot folders skipped). Arguments
after EXE, ``--ros-args ...`` included, reach the node unchanged. From a terminal the
node runs in the terminal's foreground process group, as with ros2run: it reads the
terminal (pdb, ``--prefix 'gdb -ex run --args'``, input()) and gets Ctrl-C from it
directly; otherwise (scripts, tests) in a group of its own, SIGINT, SIGTERM, SIGHUP and
SIGQUIT forwarded. If this process dies, the node gets SIGTERM. ``pkg`` (pkg_verb.py) and
``bag record|play|info|reindex`` (the project's bag tools) are done here;
``topic``, ``service``, ``action``, ``param``, ``node``, ``interface`` and ``launch`` by
``tail_ilc_cli.verbs`` and ``tail_ilc_cli.launch``.
"""
import argparse
import ctypes
import os
import shlex
import signal
import subprocess
import sys

from tail_ilc_cli.pkg_verb import executable_paths
from tail_ilc_cli.verbs import COMMANDS
from tail_ilc_core.ament_index import package_prefix

HELP = """\
usage: ros2 <verb> ...

This is NOT ros2cli. It is the `ros2` front end of the TAIL-ILC testbed (package
tail_ilc_cli), built where no ros2cli exists: ROS 2 Jazzy's PyPI wheels have none.
It implements, with ros2cli's arguments and output as far as they apply:

  ros2 run [--prefix PREFIX] PKG EXE [args ...]     (resolution as in ros2run)
  ros2 pkg {pkg}
{verbs}
  ros2 bag record|play|info|reindex ...   (the project's recorder, replayer, info, reindex)
  ros2 launch PKG FILE [name:=value ...]   (XML and YAML launch files)

`ros2 <verb> <sub> -h` lists a verb's options. There is no daemon: a verb discovers the
graph for --spin-time seconds. Python launch files, doctor and the rest: use a full
ROS 2 Jazzy install, where this file is not installed.
"""

FORWARDED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
PR_SET_PDEATHSIG = 1


def _sub_verbs(parser: argparse.ArgumentParser) -> dict[str, list[str]]:
    """verb -> its sub-verbs, as a parser registers them."""
    out = {}
    for action in parser._subparsers._group_actions:           # noqa: SLF001 - argparse's
        for verb, sub in action.choices.items():                 # one way to list them
            inner = sub._subparsers._group_actions if sub._subparsers else []  # noqa: SLF001
            out[verb] = [name for a in inner for name in a.choices]
    return out


def help_text() -> str:
    """HELP with every verb and sub-verb the front end has (from the parsers that take
    them, so nothing is left out)."""
    from tail_ilc_cli.pkg_verb import parser as pkg_parser
    from tail_ilc_cli.verbs import parser
    verbs = _sub_verbs(parser())
    lines = "\n".join(f"  ros2 {verb} {'|'.join(verbs[verb])} ..." for verb in COMMANDS)
    return HELP.format(pkg="|".join(_sub_verbs(pkg_parser())) + " ...", verbs=lines)


def _die_with_parent() -> None:
    """In the child before exec: receive SIGTERM when this front end dies."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def run(package: str, executable: str, argv: list[str], prefix_cmd: str | None) -> int:
    prefix = package_prefix(package)
    if prefix is None:
        searched = os.environ.get("AMENT_PREFIX_PATH", "") or "<AMENT_PREFIX_PATH is empty>"
        print(f"Package '{package}' not found (searched AMENT_PREFIX_PATH={searched}; "
              "did you source env.sh?)", file=sys.stderr)
        return 1
    matches = [p for p in executable_paths(prefix, package) if os.path.basename(p) == executable]
    if not matches:
        available = sorted({os.path.basename(p) for p in executable_paths(prefix, package)})
        print(f"No executable found: '{executable}' in package '{package}' "
              f"(available: {', '.join(available) or 'none'})", file=sys.stderr)
        return 1
    if len(matches) > 1:
        print("Multiple executables found:\n" + "\n".join(f"- {m}" for m in matches),
              file=sys.stderr)
        return 1
    cmd = (shlex.split(prefix_cmd) if prefix_cmd else []) + [matches[0]] + argv
    interactive = os.isatty(sys.stdin.fileno()) if sys.stdin else False
    if interactive:
        # The terminal's foreground group, as ros2run: the node reads the terminal (pdb,
        # gdb, input()) and the terminal's Ctrl-C / Ctrl-\ reach it (and this process,
        # which then just waits). A SIGTERM or SIGHUP sent to this process is forwarded.
        child = subprocess.Popen(cmd, preexec_fn=_die_with_parent)
        for signum in (signal.SIGINT, signal.SIGQUIT):
            signal.signal(signum, signal.SIG_IGN)
        forwarded = (signal.SIGTERM, signal.SIGHUP)
    else:
        # Own process group: a signal sent to this process is forwarded once.
        child = subprocess.Popen(cmd, process_group=0, preexec_fn=_die_with_parent)
        forwarded = FORWARDED_SIGNALS
    for signum in forwarded:
        signal.signal(signum, lambda s, _frame: child.poll() is None and child.send_signal(s))
    returncode = child.wait()
    if returncode < 0:
        name = signal.Signals(-returncode).name
        print(f"[ros2run]: {name}", file=sys.stderr)
        return 128 - returncode
    if returncode != 0:
        print(f"[ros2run]: Process exited with failure {returncode}", file=sys.stderr)
    return returncode


def bag(argv: list[str]) -> int:
    """ros2 bag record|play|info|reindex: the project's recorder, replayer, info and
    reindexer, which take rosbag2's options themselves."""
    executables = {"record": "record", "play": "replay", "info": "info", "reindex": "reindex"}
    if not argv or argv[0] not in executables:
        print(f"usage: ros2 bag {'|'.join(executables)} ... (ros2 bag <verb> -h for its "
              "options)", file=sys.stderr)
        return 2
    executable = executables[argv[0]]
    return run("tail_ilc_bags", executable, argv[1:], None)


def main() -> int:
    args = sys.argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(help_text(), end="")
        return 0 if args else 2
    if args[0] in COMMANDS:
        from tail_ilc_cli.verbs import main as verbs
        try:
            return verbs(args)
        except ImportError as exc:   # rclpy or the messages: imported by the command
            print(f"ros2 {args[0]}: the workspace is not sourced ({exc}); run "
                  "`source env.sh`", file=sys.stderr)
            return 2
    if args[0] == "launch":
        try:
            from tail_ilc_cli.launch import main as launch
        except ImportError as exc:
            print(f"ros2 launch: the workspace is not sourced ({exc}); run `source env.sh`",
                  file=sys.stderr)
            return 2
        return launch(args[1:])
    if args[0] == "pkg":
        from tail_ilc_cli.pkg_verb import main as pkg
        return pkg(args[1:])
    if args[0] == "bag":
        return bag(args[1:])
    if args[0] != "run":
        print(f"ros2: '{args[0]}' is not available in this front end (see 'ros2 --help'; "
              "for doctor, ... use a full ROS 2 install).", file=sys.stderr)
        return 2
    text = help_text()
    parser = argparse.ArgumentParser(prog="ros2 run", usage=text.splitlines()[0][7:],
                                     description=text.split("\n", 2)[2])
    parser.add_argument("--prefix", help="prefix command, e.g. 'gdb -ex run --args'")
    parser.add_argument("package_name")
    parser.add_argument("executable_name")
    parser.add_argument("argv", nargs=argparse.REMAINDER,
                        help="passed to the executable unchanged (use --ros-args ...)")
    ns = parser.parse_args(args[1:])
    return run(ns.package_name, ns.executable_name, ns.argv, ns.prefix)


if __name__ == "__main__":
    sys.exit(main())
