"""Nodes started with ``ros2 run`` as subprocesses, and ROS domains claimed for a run.

Used by the tests, the benchmarks and the demo orchestration: each starts its nodes in
a ROS_DOMAIN_ID of its own and stops them with SIGINT, checking they exit cleanly.
"""
from __future__ import annotations

import fcntl
import os
import signal
import subprocess
from pathlib import Path
from typing import IO

RTPS_PORT_BASE, RTPS_DOMAIN_GAIN = 7400, 250  # RTPS 9.6.1.1: domain d's ports 7400 + 250 d + ...
LAST_DOMAIN = 232                                # Fast DDS: higher ids' ports pass 65535
EPHEMERAL_PORTS = Path("/proc/sys/net/ipv4/ip_local_port_range")


def last_domain_below_ephemeral_ports() -> int:
    """The highest ROS_DOMAIN_ID whose 250 well-known RTPS ports all lie below the ports
    the kernel hands out itself (Linux's default 32768-60999: domain 100). In a domain
    above it, any socket numbered by the kernel (a DDS send socket, a DNS query) can sit
    on one of the domain's well-known ports (ROS 2's domain-id guide: 0-101 on Linux).
    -1 when no domain fits."""
    try:
        low = int(EPHEMERAL_PORTS.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        low = 32768
    return max(-1, min(LAST_DOMAIN, (low - RTPS_PORT_BASE) // RTPS_DOMAIN_GAIN - 1))


def private_domains(first: int = 50) -> list[int]:
    """The domains a run claims from, in order: first.. up to the last one below the
    ephemeral ports, then the others up to LAST_DOMAIN (used only when those are taken)."""
    safe = last_domain_below_ephemeral_ports()
    return [*range(first, safe + 1), *range(max(first, safe + 1), LAST_DOMAIN + 1)]


def claim_domain_id(first: int | None = None, last: int | None = None) -> tuple[int, IO]:
    """A ROS_DOMAIN_ID that no other run on this machine holds: in first..last if given,
    else from ``private_domains()``.

    Returns the id and the open lock file; the claim lasts while the file stays open.
    """
    domains = (private_domains() if first is None
               else range(first, (LAST_DOMAIN if last is None else last) + 1))
    for domain in domains:
        lock = open(f"/tmp/tail_ilc_ros_domain_{domain}.lock", "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, lock
        except BlockingIOError:
            lock.close()
    raise RuntimeError(f"no free ROS_DOMAIN_ID among the {len(domains)} in "
                       f"{min(domains, default=first)}..{max(domains, default=last)}")


LOOPBACK_PROFILES = {"fastdds.xml": "fastdds_localhost.xml"}  # profile -> its loopback variant


def use_private_domain(first: int | None = None, last: int | None = None) -> tuple[int, IO]:
    """Claim a free domain (``claim_domain_id``) and set this process's environment, which
    the nodes it starts inherit, to it: ROS_DOMAIN_ID, localhost discovery unless the
    caller chose another range, and then the loopback variant of the project's Fast DDS
    profile, so that the nodes' UDP sockets listen on 127.0.0.1 only.

    Returns the id and the lock file (the claim lasts while it stays open).
    """
    domain, lock = claim_domain_id(first, last)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    profile = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
    if profile and os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST":
        name = Path(profile).name
        loopback = Path(profile).with_name(LOOPBACK_PROFILES.get(name, name))
        if loopback.is_file():
            os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(loopback)
    return domain, lock


class NodeProcess:
    """``ros2 run PKG EXE ARGS...`` in a new session; output goes to ``log_path``."""

    def __init__(self, package: str, executable: str, args: list[str] | tuple = (),
                 log_path: str | Path = os.devnull, env: dict[str, str] | None = None):
        self.cmd = ["ros2", "run", package, executable, *args]
        self.log_path = Path(log_path)
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     env={**os.environ, **(env or {})})

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        if str(self.log_path) == os.devnull:
            return ""
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        """Send ``sig`` to the ros2 front end, wait, return the exit code.

        Raises TimeoutError (after SIGKILL) when the node does not exit in time.
        """
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
                raise TimeoutError(f"{self.cmd} did not exit within {timeout} s of "
                                   f"{signal.Signals(sig).name}:\n{self.output()}") from None
        self._log.close()
        return self.proc.returncode

    def node_pid(self) -> int | None:
        """Pid of the node itself: the child of the ros2 front end (None if gone)."""
        try:
            path = Path(f"/proc/{self.proc.pid}/task/{self.proc.pid}/children")
            children = path.read_text().split()
        except OSError:
            return None
        return int(children[0]) if children else None

    def kill_node(self) -> None:
        """SIGKILL the node itself (a crash, not a shutdown); the front end then exits."""
        pid = self.node_pid()
        if pid is not None:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.proc.wait(10)
        self._log.close()

    def kill(self) -> None:
        """SIGKILL the front end; the node follows (it gets SIGTERM when its parent dies)."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(10)
        self._log.close()
