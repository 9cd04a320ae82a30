"""``ros2 launch PKG FILE [name:=value ...]`` (or ``ros2 launch PATH ...``) for XML and
YAML launch files (read by launch_file.py): every process started when its timers say
(at once without), each line it prints prefixed with ``[exec-N]``, its start and end
reported in launch's words, a process with ``respawn`` started again ``respawn_delay``
after it ends (up to ``respawn_max_retries`` times). On Ctrl-C (SIGINT) or SIGTERM every
process gets SIGINT, then SIGTERM after 5 s and SIGKILL after 5 more, as launch
escalates; nothing is started or respawned after. Exits when every process has ended
and none is still to start: 0, as launch does also when a process died (a launch file
that cannot be read: 1 with the reason)."""
from __future__ import annotations

import argparse
import ctypes
import datetime
import os
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from tail_ilc_cli.launch_file import (
    Launch,
    LaunchError,
    Process,
    declared_arguments,
    find_launch_file,
)

SIGTERM_TIMEOUT = 5.0   # [s] launch's sigterm_timeout and sigkill_timeout
PR_SET_PDEATHSIG = 1


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ros2 launch", description="Run a launch file")
    p.add_argument("-n", "--noninteractive", action="store_true",
                   help="Run the launch system non-interactively, with no terminal "
                   "associated")
    p.add_argument("-d", "--debug", action="store_true", help="Put the launch system in "
                   "debug mode, provides more verbose output.")
    group = p.add_mutually_exclusive_group()
    group.add_argument("-p", "--print", "--print-description", action="store_true",
                       help="Print the launch description to the console without launching "
                       "it.")
    group.add_argument("-s", "--show-args", "--show-arguments", action="store_true",
                       help="Show arguments that may be given to the launch file.")
    p.add_argument("-a", "--show-all-subprocesses-output", action="store_true",
                   help="Show all launched subprocesses' output by overriding their output "
                   "configuration using the OVERRIDE_LAUNCH_PROCESS_OUTPUT envvar.")
    p.add_argument("package_name", help="Name of the ROS package which contains the launch "
                   "file (or the launch file's path)")
    p.add_argument("launch_file_name", nargs="?", help="Name of the launch file")
    p.add_argument("launch_arguments", nargs="*", help="Arguments to the launch file; "
                   "'<name>:=<value>' (for duplicates, last one wins)")
    return p


def resolve(args) -> tuple[Path, dict[str, str]]:
    """The launch file and the name:=value arguments, as ros2launch reads them."""
    rest = list(args.launch_arguments)
    if args.launch_file_name is None or ":=" in args.launch_file_name:
        if args.launch_file_name is not None:
            rest.insert(0, args.launch_file_name)
        path = Path(args.package_name)
        if not path.is_file():
            raise LaunchError(f"{path}: no such launch file (or name the package and the "
                              "file: ros2 launch PKG FILE)")
    else:
        path = find_launch_file(args.package_name, args.launch_file_name)
    arguments = {}
    for item in rest:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            raise LaunchError(f"malformed launch argument {item!r}, expected format "
                              "'<name>:=<value>'")
        arguments[name] = value
    return path, arguments


_OUTPUT = threading.Lock()   # one line at a time from every thread


def emit(line: str) -> None:
    """A whole line to stdout (print writes the text and the newline apart)."""
    with _OUTPUT:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()


def say(label: str, level: str, text: str) -> None:
    emit(f"[{level}] [{label}]: {text}")


def show_arguments(path: Path) -> str:
    lines = ["Arguments (pass arguments as '<name>:=<value>'):", ""]
    for e in declared_arguments(path):
        lines.append(f"    '{e.attrs['name']}':")
        lines.append(f"        {e.attrs.get('description', 'no description given')}")
        if "default" in e.attrs:
            lines.append(f"        (default: '{e.attrs['default']}')")
        lines.append("")
    return "\n".join(lines if len(lines) > 2 else ["No arguments."])


def _die_with_parent() -> None:
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


class Running:
    """The started processes, their output forwarded line by line."""

    def __init__(self, log_file=None, show_all: bool = False):
        self.log_file, self.show_all = log_file, show_all
        self.log_lock = threading.Lock()
        self.procs: list[tuple[Process, subprocess.Popen]] = []
        self.threads = []
        self.reported: set[int] = set()
        self.pending: list[tuple[float, int, Process]] = []   # (when [monotonic s], ...)
        self.respawns: dict[int, int] = {}                     # id(process) -> times
        self.stopping = False

    def schedule(self, p: Process, when: float) -> None:
        self.pending.append((when, len(self.pending), p))
        self.pending.sort(key=lambda item: item[:2])

    def start_due(self) -> None:
        """Start every pending process whose time has come."""
        now = time.monotonic()
        while self.pending and self.pending[0][0] <= now and not self.stopping:
            self.start(self.pending.pop(0)[2])

    def start(self, p: Process) -> None:
        """Start ``p`` in a process group of its own (a terminal's Ctrl-C reaches this
        process only, which passes it on); it gets SIGTERM if this process dies."""
        child = subprocess.Popen(p.cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 stdin=subprocess.DEVNULL, text=True, bufsize=1,
                                 env=p.environment(dict(os.environ)), cwd=p.cwd,
                                 process_group=0, preexec_fn=_die_with_parent)
        say(p.label, "INFO", f"process started with pid [{child.pid}]")
        # launch's output: screen shows both streams, log (the default) stderr only and
        # logs both, both does both; -a shows everything
        for stream, shown in ((child.stdout, p.output in ("screen", "both")),
                              (child.stderr, True)):
            thread = threading.Thread(target=self._forward, daemon=True, args=(
                p.label, stream, shown or self.show_all, p.output in ("log", "both")))
            thread.start()
            self.threads.append(thread)
        self.procs.append((p, child))

    def _forward(self, label: str, stream, shown: bool, logged: bool) -> None:
        for line in stream:
            text = f"[{label}] {line.rstrip()}"
            if shown:
                emit(text)
            if logged and self.log_file is not None:
                with self.log_lock:
                    self.log_file.write(text + "\n")
                    self.log_file.flush()

    def report_exits(self) -> None:
        for p, child in self.procs:
            code = child.poll()
            if code is None or child.pid in self.reported:
                continue
            self.reported.add(child.pid)
            if code == 0:
                say(p.label, "INFO", f"process has finished cleanly [pid {child.pid}]")
            else:
                say(p.label, "ERROR", f"process has died [pid {child.pid}, exit code {code}, "
                    f"cmd '{' '.join(part for part in p.cmd if part.strip())}'].")
            done = self.respawns.get(id(p), 0)
            if p.respawn and not self.stopping and (p.respawn_max_retries < 0
                                                    or done < p.respawn_max_retries):
                self.respawns[id(p)] = done + 1
                self.schedule(p, time.monotonic() + max(p.respawn_delay, 0.0))

    def alive(self) -> list[tuple[Process, subprocess.Popen]]:
        return [(p, c) for p, c in self.procs if c.poll() is None]

    def stop(self) -> None:
        """SIGINT to every process; SIGTERM, then SIGKILL, to those that stay."""
        self.stopping = True
        self.pending.clear()
        for sig, next_sig in ((signal.SIGINT, "SIGTERM"), (signal.SIGTERM, "SIGKILL"),
                              (signal.SIGKILL, None)):
            for _p, child in self.alive():
                try:
                    os.killpg(child.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + SIGTERM_TIMEOUT
            while self.alive() and time.monotonic() < deadline:
                time.sleep(0.05)
                self.report_exits()
            if not self.alive() or next_sig is None:
                break
            for p, _child in self.alive():
                say(p.label, "ERROR", f"process[{p.label}] failed to terminate "
                    f"'{SIGTERM_TIMEOUT:g}' seconds after receiving '{sig.name}', escalating to "
                    f"'{next_sig}'")
        for _p, child in self.procs:
            child.wait()
        for thread in self.threads:
            thread.join(timeout=2.0)
        self.report_exits()


def launch_log_dir() -> Path:
    """launch's log directory of this run: $ROS_LOG_DIR, or $ROS_HOME/log, or
    ~/.ros/log, then <date-time-host-pid>/, made."""
    base = os.environ.get("ROS_LOG_DIR") or os.path.join(
        os.environ.get("ROS_HOME") or os.path.expanduser("~/.ros"), "log")
    stamp = datetime.datetime.now().strftime("%Y-%m-%d-%H-%M-%S-%f")
    path = Path(base, f"{stamp}-{socket.gethostname()}-{os.getpid()}")
    path.mkdir(parents=True, exist_ok=True)
    return path


def main(argv: list[str]) -> int:
    args = parser().parse_intermixed_args(argv)  # options also after the file
    try:
        path, arguments = resolve(args)
        if args.show_args:
            print(show_arguments(path))
            return 0
        launch = Launch()
        launch.load(path, arguments)
    except (LaunchError, OSError) as exc:
        print(f"[ERROR] [launch]: {exc}", file=sys.stderr, flush=True)
        return 1
    if args.print:
        for p in launch.processes:
            env = " ".join(f"-u {k}" if v is None else f"{k}={shlex.quote(v)}"
                           for k, v in p.env.items())
            after = f"after {p.delay:g} s: " if p.delay else ""
            print(f"{p.label}: {after}{'env ' + env + ' ' if env else ''}{shlex.join(p.cmd)}")
        return 0
    log_dir = launch_log_dir()
    say("launch", "INFO", f"All log files can be found below {log_dir}")
    say("launch", "INFO", "Default logging verbosity is set to INFO")
    for message in launch.logs:
        say("launch.user", "INFO", message)
    stop = threading.Event()
    received: list[int] = []

    def on_signal(signum, _frame):
        received.append(signum)
        stop.set()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    log_file = (log_dir / "launch.log").open("a")
    running = Running(log_file, args.show_all_subprocesses_output)
    t0 = time.monotonic()
    for p in launch.processes:
        running.schedule(p, t0 + p.delay)
    logs = sorted(launch.later_logs, key=lambda item: item[0])   # (stable: file order)
    while not stop.is_set():
        while logs and time.monotonic() >= t0 + logs[0][0]:
            say("launch.user", "INFO", logs.pop(0)[1])
        try:
            running.start_due()
        except OSError as exc:
            print(f"[ERROR] [launch]: cannot start: {exc}", file=sys.stderr)
            running.stop()
            log_file.close()
            return 1
        running.report_exits()
        if not running.alive() and not running.pending and not logs:
            break
        stop.wait(0.05)
    if received:
        name = signal.Signals(received[0]).name
        say("launch", "WARNING", "user interrupted with ctrl-c (SIGINT)" if name == "SIGINT"
            else f"signal_handler(signum={received[0]})")
    running.stop()
    log_file.close()
    return 0   # (as launch: a process that died is reported, not the launch's failure)
