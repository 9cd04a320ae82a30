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
SIGQUIT forwarded. If this process dies, the node gets SIGTERM. ``pkg executables`` and
``bag record|play|info`` (the project's recorder, replayer and info) are done here;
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

from tail_ilc_core.ament_index import package_prefix

HELP = """\
usage: ros2 <verb> ...

This is NOT ros2cli. It is the `ros2` front end of the TAIL-ILC testbed (package
tail_ilc_cli), built where no ros2cli exists: ROS 2 Jazzy's PyPI wheels have none.
It implements, with ros2cli's arguments and output as far as they apply:

  ros2 run [--prefix PREFIX] PKG EXE [args ...]     (resolution as in ros2run)
  ros2 pkg executables [PKG]
  ros2 topic list|info|echo|hz|pub|type|find ...
  ros2 service list|type|call|find ...
  ros2 action list|info|type|send_goal ...
  ros2 param list|get|set|dump ...
  ros2 node list|info ...
  ros2 interface show|list|packages|package ...
  ros2 bag record|play|info ...   (the project's recorder, replayer and info)
  ros2 launch PKG FILE [name:=value ...]   (XML and YAML launch files)

`ros2 <verb> <sub> -h` lists a verb's options. There is no daemon: a verb discovers the
graph for --spin-time seconds. Python launch files, doctor and the rest: use a full
ROS 2 Jazzy install, where this file is not installed.
"""
RCLPY_VERBS = ("topic", "service", "action", "param", "node", "interface")

FORWARDED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
PR_SET_PDEATHSIG = 1


def executable_paths(prefix: str, package: str) -> list[str]:
    """Every executable file under ``<prefix>/lib/<package>``, dot folders skipped."""
    paths = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, "lib", package)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.access(path, os.X_OK):
                paths.append(path)
    return paths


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


def pkg(argv: list[str]) -> int:
    """ros2 pkg executables [PKG] (and ros2 pkg prefix PKG)."""
    if argv[:1] == ["prefix"] and len(argv) == 2:
        prefix = package_prefix(argv[1])
        print(prefix or f"Package not found: {argv[1]}", file=sys.stdout if prefix else sys.stderr)
        return 0 if prefix else 1
    if not argv or argv[0] != "executables" or len(argv) > 2:
        print("usage: ros2 pkg executables [PKG] | ros2 pkg prefix PKG", file=sys.stderr)
        return 2
    packages = [argv[1]] if len(argv) == 2 else sorted({
        name for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if prefix
        for name in _listdir(os.path.join(prefix, "share", "ament_index", "resource_index",
                                          "packages"))})
    for package in packages:
        prefix = package_prefix(package)
        if prefix is None:
            print(f"Package '{package}' not found", file=sys.stderr)
            return 1
        for path in executable_paths(prefix, package):
            print(f"{package} {os.path.basename(path)}")
    return 0


def _listdir(path: str) -> list[str]:
    try:
        return os.listdir(path)
    except OSError:
        return []


def bag(argv: list[str]) -> int:
    """ros2 bag record|play|info: the project's recorder, replayer and info, which take
    rosbag2's options themselves."""
    if not argv or argv[0] not in ("record", "play", "info"):
        print("usage: ros2 bag record|play|info ... (ros2 bag <verb> -h for its options)",
              file=sys.stderr)
        return 2
    executable = {"record": "record", "play": "replay", "info": "info"}[argv[0]]
    return run("tail_ilc_bags", executable, argv[1:], None)


def main() -> int:
    args = sys.argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(HELP, end="")
        return 0 if args else 2
    if args[0] in RCLPY_VERBS:
        try:
            from tail_ilc_cli.verbs import main as verbs
        except ImportError as exc:
            print(f"ros2 {args[0]}: the workspace is not sourced ({exc}); run "
                  "`source env.sh`", file=sys.stderr)
            return 2
        return verbs(args)
    if args[0] == "launch":
        try:
            from tail_ilc_cli.launch import main as launch
        except ImportError as exc:
            print(f"ros2 launch: the workspace is not sourced ({exc}); run `source env.sh`",
                  file=sys.stderr)
            return 2
        return launch(args[1:])
    if args[0] == "pkg":
        return pkg(args[1:])
    if args[0] == "bag":
        return bag(args[1:])
    if args[0] != "run":
        print(f"ros2: '{args[0]}' is not available in this front end (see 'ros2 --help'; "
              "for doctor, ... use a full ROS 2 install).", file=sys.stderr)
        return 2
    parser = argparse.ArgumentParser(prog="ros2 run", usage=HELP.splitlines()[0][7:],
                                     description=HELP.split("\n", 2)[2])
    parser.add_argument("--prefix", help="prefix command, e.g. 'gdb -ex run --args'")
    parser.add_argument("package_name")
    parser.add_argument("executable_name")
    parser.add_argument("argv", nargs=argparse.REMAINDER,
                        help="passed to the executable unchanged (use --ros-args ...)")
    ns = parser.parse_args(args[1:])
    return run(ns.package_name, ns.executable_name, ns.argv, ns.prefix)


if __name__ == "__main__":
    sys.exit(main())
