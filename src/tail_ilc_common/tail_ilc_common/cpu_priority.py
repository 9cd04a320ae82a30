"""Batch work yields the cores to the answers a user waits for.

The sims and the expert learn: each trial is seconds of numerical work, and a goal
waits for whole trials anyway. The feedforward server answers in milliseconds, on the
same cores. With equal priority the scheduler shares the cores fairly, and an answer
waits behind trials (bench/load.py: 16 clients with 12 learn goals on 2 sims, 2 cores).
A nice value of 10 gives a busy sim about a tenth of the weight of a node at 0 (CFS:
1024 / 1.25^10 = 110) when both want a core, and all of a core when nothing else does.

Two things make a nice value count on Linux. It is kept per thread (os.nice() would
change the calling thread only, not the DDS threads already running), so every thread
is set. And with autogroups (``kernel.sched_autogroup_enabled``, on by default) the
scheduler first shares the cores between sessions, a terminal or a ``setsid`` each, and
a thread's nice weighs only inside its session: a node whose session was made for it
(``setsid ros2 run ...``, as ``NodeProcess`` and the benchmarks start nodes) also sets
its session's autogroup nice value. In a terminal's session it does not (that would
lower the terminal for what runs there next); there a thread's nice weighs against the
other nodes started from the same terminal or launch file."""
from __future__ import annotations

import errno
import os
import time
from pathlib import Path

AUTOGROUP = Path("/proc/self/autogroup")


def autogroup_nice() -> int | None:
    """This session's autogroup nice value (``/autogroup-N nice K``), or None where the
    kernel has no autogroups, the session is in a cpu cgroup or the root group (the file
    is then empty), or the file does not read as one."""
    try:
        fields = AUTOGROUP.read_text().split()
        return int(fields[-1]) if len(fields) == 3 and fields[1] == "nice" else None
    except (OSError, ValueError):
        return None


def _session_is_own() -> bool:
    """True when this session was made for this node: led by it or by its parent (a
    ``ros2 run`` front end started with ``setsid``) and holding no other process. A
    terminal's session is not: it outlives the node, and what is started from it next
    would inherit the lowered autogroup."""
    me, parent, sid = os.getpid(), os.getppid(), os.getsid(0)
    if sid not in (me, parent):
        return False
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) not in (me, parent):
            try:
                if os.getsid(int(entry.name)) == sid:
                    return False
            except (OSError, OverflowError):  # gone meanwhile, or not ours to ask
                continue
    return True


def lower_cpu_priority(nice: int) -> int:
    """Every thread of this process (and each started after, which inherits it) at
    ``nice`` (0..19; only ever lowered, as an unprivileged process may), and this
    session's autogroup when the session is this node's own (module docstring). Returns
    the threads changed."""
    if not 0 <= nice <= 19:
        raise ValueError(f"cpu_nice: {nice} is outside 0..19")
    if nice == 0:
        return 0
    changed = 0
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:  # not Linux: the process's priority
        tids = [0]
    for tid in tids:
        try:
            if os.getpriority(os.PRIO_PROCESS, tid) < nice:
                os.setpriority(os.PRIO_PROCESS, tid, nice)
                changed += 1
        except OSError:  # the thread ended meanwhile
            continue
    group_nice = autogroup_nice()
    try:
        if group_nice is not None and group_nice < nice and _session_is_own():
            _write_autogroup_nice(nice)
    except Exception:  # noqa: BLE001 - best effort: a /proc that reads otherwise, or a
        pass           # write not allowed, leaves the session alone; the threads' nice stays
    return changed


def _write_autogroup_nice(nice: int, tries: int = 5) -> None:
    """The kernel takes one autogroup change per 100 ms from an unprivileged process,
    machine-wide (EAGAIN otherwise): nodes started together retry for up to 0.5 s."""
    for attempt in range(tries):
        try:
            AUTOGROUP.write_text(str(nice))
            return
        except OSError as error:
            if error.errno != errno.EAGAIN or attempt == tries - 1:
                raise
            time.sleep(0.11)
