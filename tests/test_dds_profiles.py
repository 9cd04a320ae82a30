"""The project's two Fast DDS profiles, and what the loopback one does: with localhost
discovery a node's DDS sockets listen on 127.0.0.1 only (issue 14, item 4)."""
from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from ros_testing import spin_until

from tail_ilc_common import node_process
from tail_ilc_common.node_process import (
    claim_domain_id,
    last_domain_below_ephemeral_ports,
    private_domains,
    use_private_domain,
)

CONFIG = Path(__file__).resolve().parents[1] / "src/tail_ilc_bringup/config"
WHITELIST = "<interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>"


def without_comment_and_whitelist(text: str) -> str:
    text = re.sub(r"<!--.*?-->", "", text, count=1, flags=re.S)  # the header comment
    return "\n".join(line for line in text.splitlines() if line.strip() != WHITELIST)


def test_loopback_profile_is_the_default_profile_restricted_to_loopback():
    default = (CONFIG / "fastdds.xml").read_text()
    loopback = (CONFIG / "fastdds_localhost.xml").read_text()
    assert WHITELIST not in default
    assert loopback.count(WHITELIST) == 1
    assert without_comment_and_whitelist(default) == without_comment_and_whitelist(loopback)


@pytest.mark.parametrize("name", ["fastdds.xml", "fastdds_localhost.xml"])
def test_a_service_response_waits_for_its_client_to_be_discovered(name):
    """rmw_fastrtps gives a service's response writer the profile named "service" (in
    place of the default one): it waits max_blocking_time for the client's reader before
    dropping the answer (rmw's 100 ms lost goal acceptances on a loaded machine), and
    keeps the default profile's per-sample memory."""
    import xml.etree.ElementTree as ET

    q = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
    root = ET.fromstring((CONFIG / name).read_text())
    writers = {w.get("profile_name"): w for w in root.iter(f"{q}data_writer")}
    service = writers["service"]
    wait = service.find(f"{q}qos/{q}reliability/{q}max_blocking_time")
    assert float(wait.findtext(f"{q}sec", "0")) + 1e-9 * float(
        wait.findtext(f"{q}nanosec", "0")) >= 1.0
    default = next(w for w in writers.values() if w.get("is_default_profile") == "true")
    assert service.findtext(f"{q}historyMemoryPolicy") == \
        default.findtext(f"{q}historyMemoryPolicy") == "DYNAMIC"


@pytest.mark.parametrize("profile, expected", [
    (None, None),  # Fast DDS's defaults stay the defaults (bench/dds.py's first case)
    (str(CONFIG / "fastdds.xml"), str(CONFIG / "fastdds_localhost.xml")),
    ("/elsewhere/mine.xml", "/elsewhere/mine.xml"),  # a user's own profile is kept
])
def test_use_private_domain_picks_the_loopback_profile(monkeypatch, profile, expected):
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    if profile is None:
        monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    else:
        monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", profile)
    monkeypatch.setenv("ROS_DOMAIN_ID", os.environ["ROS_DOMAIN_ID"])  # restored after
    domain, lock = use_private_domain(230, 250)
    lock.close()
    assert os.environ["ROS_DOMAIN_ID"] == str(domain)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") == expected


@pytest.mark.parametrize("ports, last", [
    ("32768\t60999\n", 100),   # Linux's default: domain 100's ports end at 32649
    ("32900 60999", 101),       # domain 101's 32650..32899 fit below 32900
    ("32899 60999", 100),
    ("49152 65535", 166),
    ("1024 65535", -1),         # none fits
    ("", 100),                  # unreadable: Linux's default assumed
])
def test_the_last_domain_below_the_ephemeral_ports(tmp_path, monkeypatch, ports, last):
    (tmp_path / "range").write_text(ports)
    monkeypatch.setattr(node_process, "EPHEMERAL_PORTS", tmp_path / "range")
    assert last_domain_below_ephemeral_ports() == last


def test_a_run_claims_a_domain_below_the_ephemeral_ports_first(monkeypatch, tmp_path):
    """Runs claim domains whose ports the kernel never gives to a socket of its own
    first, and the others only when those are all held."""
    (tmp_path / "range").write_text("32768 60999")
    monkeypatch.setattr(node_process, "EPHEMERAL_PORTS", tmp_path / "range")
    order = private_domains()
    assert order == [*range(50, 101), *range(101, 233)]
    domain, lock = claim_domain_id()
    lock.close()
    assert domain in order


def process_tree(pid: int) -> list[int]:
    pids, todo = [], [pid]
    while todo:
        p = todo.pop()
        pids.append(p)
        for task in Path(f"/proc/{p}/task").glob("*/children"):
            todo += [int(c) for c in task.read_text().split()]
    return pids


def udp_sockets(pids: list[int]) -> list[tuple[str, int]]:
    """(local address, port) of every IPv4 UDP socket the processes hold (/proc)."""
    inodes = set()
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = []
    for row in Path(f"/proc/{pids[0]}/net/udp").read_text().splitlines()[1:]:
        cols = row.split()
        if cols[9] in inodes:
            addr, port = cols[1].split(":")
            ip = ".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0))
            found.append((ip, int(port, 16)))
    return found


def test_node_listens_on_loopback_only_with_localhost_discovery(ros2_run, ros_node):
    """The session runs with localhost discovery (conftest, use_private_domain): every
    well-known DDS port of the domain (RTPS port base 7400 + 250 * domain, 250 ports)
    that the node opens is bound to 127.0.0.1, none to 0.0.0.0 or another interface."""
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("fastdds_localhost.xml")
    if int(os.environ["ROS_DOMAIN_ID"]) > last_domain_below_ephemeral_ports():
        pytest.skip("the session's domain has ports among the ephemeral ones, where the "
                    "node's send sockets can land (every domain below was taken)")
    sim = ros2_run("mmpa_sim", "sim")
    assert spin_until(ros_node, lambda: "/mmpa_sim" in {
        f"{ns.rstrip('/')}/{n}" for n, ns in ros_node.get_node_names_and_namespaces()}, 30)
    base = 7400 + 250 * int(os.environ["ROS_DOMAIN_ID"])
    sockets = udp_sockets(process_tree(sim.pid))
    dds = [(ip, port) for ip, port in sockets if base <= port < base + 250]
    assert dds, sockets
    assert all(ip == "127.0.0.1" for ip, _ in dds), sockets
