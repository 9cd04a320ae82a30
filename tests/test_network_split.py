"""The graph across hosts: the dataset builder (with trajectory_server) and each of two
sims in network namespaces of their own, joined by veth pairs, DDS over UDP only (no
shared memory across them; the project's Fast DDS profile for the rest). One link goes
down in the middle of a build: the build finishes on the other sim, nothing is learned
twice, nothing is lost; the link comes back up and that sim is used again."""
import json
import os
import shutil
import signal
import subprocess
import time
import uuid
from pathlib import Path

import pytest
from conftest import ROOT

from expert_dataset.loader import load_expert_dataset

pytestmark = pytest.mark.graph

NS = {"exp": "10.77.1.1", "sim1": "10.77.1.2", "sim2": "10.77.2.2"}


def udp_only_profile() -> str:
    """The project's Fast DDS profile without its shared-memory transport (descriptor and
    use): UDP between the hosts, everything else as the project sets it."""
    import xml.etree.ElementTree as ET

    ns = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"
    ET.register_namespace("", ns)
    root = ET.fromstring((ROOT / "src/tail_ilc_bringup/config/fastdds.xml").read_text())
    q = f"{{{ns}}}"
    descriptors = root.find(f"{q}transport_descriptors")
    shm = [d for d in descriptors if d.findtext(f"{q}type") == "SHM"]
    ids = {d.findtext(f"{q}transport_id") for d in shm}
    for d in shm:
        descriptors.remove(d)
    for used in root.iter(f"{q}userTransports"):
        for ref in [r for r in used if r.text in ids]:
            used.remove(ref)
    text = ET.tostring(root, encoding="unicode")
    assert shm and "SHM" not in text and "<useBuiltinTransports>false" in text
    return text


def sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True, capture_output=True, text=True)


@pytest.fixture
def hosts(tmp_path):
    """Three namespaces: exp <-> sim1 over one veth pair, exp <-> sim2 over another."""
    if shutil.which("ip") is None or os.geteuid() != 0:
        pytest.skip("needs root and iproute2 (ip netns) for network namespaces")
    tag = uuid.uuid4().hex[:6]
    names = {k: f"tl{tag}{k}" for k in NS}
    links = {"sim1": (f"va{tag}", f"vb{tag}", "10.77.1.1/24", "10.77.1.2/24"),
             "sim2": (f"vc{tag}", f"vd{tag}", "10.77.2.1/24", "10.77.2.2/24")}
    try:
        for ns in names.values():
            sh("ip", "netns", "add", ns)
            sh("ip", "-n", ns, "link", "set", "lo", "up")
        for sim, (a, b, addr_a, addr_b) in links.items():
            sh("ip", "link", "add", a, "type", "veth", "peer", "name", b)
            sh("ip", "link", "set", a, "netns", names["exp"])
            sh("ip", "link", "set", b, "netns", names[sim])
            sh("ip", "-n", names["exp"], "addr", "add", addr_a, "dev", a)
            sh("ip", "-n", names[sim], "addr", "add", addr_b, "dev", b)
            sh("ip", "-n", names["exp"], "link", "set", a, "up", "multicast", "on")
            sh("ip", "-n", names[sim], "link", "set", b, "up", "multicast", "on")
    except subprocess.CalledProcessError as exc:
        for ns in names.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        pytest.skip(f"network namespaces not available here: {exc.stderr.strip()}")
    (tmp_path / "udp_only.xml").write_text(udp_only_profile())
    procs: list[subprocess.Popen] = []
    try:
        yield names, links, tmp_path / "udp_only.xml", procs
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
        for ns in names.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def start(names, profile, procs, host: str, peers: list[str], log: Path, *cmd: str):
    env = {**os.environ, "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": ";".join(peers)}
    proc = subprocess.Popen(["ip", "netns", "exec", names[host], *cmd], env=env,
                            stdout=open(log, "wb"), stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)
    procs.append(proc)
    return proc


TASKS = 100  # 30 before the split, ~10 during it (12 s), the healed sim shares the rest


def test_a_build_survives_a_network_split(hosts, tmp_path):
    names, links, profile, procs = hosts
    exp_peers = [NS["sim1"], NS["sim2"]]
    for sim, node in (("sim1", "mmpa_sim"), ("sim2", "mmpa_sim_2")):
        start(names, profile, procs, sim, [NS["exp"] if sim == "sim1" else "10.77.2.1"],
              tmp_path / f"{sim}.log", "ros2", "run", "mmpa_sim", "sim", "--ros-args",
              "-r", f"__node:={node}")
    start(names, profile, procs, "exp", exp_peers, tmp_path / "ts.log",
          "ros2", "run", "trajectory_server", "server", "--ros-args", "-p",
          "publish_setpoints:=false")
    out = tmp_path / "ds"
    build = start(names, profile, procs, "exp", exp_peers, tmp_path / "build.log",
                  "ros2", "run", "ilc_expert", "build_dataset", "--set", "train", "--count",
                  str(TASKS), "--output", str(out), "--sims", "mmpa_sim,mmpa_sim_2",
                  "--no-progress", "--sim-wait", "120", "--record", str(tmp_path / "bag"),
                  # 5 s: a trial's 2 MB over UDP can take seconds on a loaded machine (at
                  # 2 s, with one busy process per core, most trials timed out)
                  "--ros-args", "-p", "trial_timeout:=5.0")

    def learned() -> list[dict]:
        path = out / "log.jsonl"
        return [json.loads(line) for line in path.read_text().splitlines()] \
            if path.exists() else []

    deadline = time.monotonic() + 240
    while len(learned()) < 30 and time.monotonic() < deadline and build.poll() is None:
        time.sleep(0.2)
    assert len(learned()) >= 30, (tmp_path / "build.log").read_text()[-3000:]
    a = links["sim1"][0]
    sh("ip", "-n", names["exp"], "link", "set", a, "down")          # the split
    cut = len(learned())
    time.sleep(12.0)
    during = len(learned())
    sh("ip", "-n", names["exp"], "link", "set", a, "up")            # healed
    assert build.wait(240) == 0, (tmp_path / "build.log").read_text()[-3000:]
    for log in tmp_path.glob("*.log"):  # every process ran on the UDP-only profile
        assert "XMLPARSER" not in log.read_text(), log.read_text()[:2000]
    assert during > cut  # the other sim kept learning while the link was down
    ids = [r["id"] for r in learned()]
    assert len(ids) == len(set(ids)) == TASKS  # nothing learned twice, nothing lost
    data = load_expert_dataset(out)
    assert len(data.records) == TASKS and max(r.final_peak_error for r in data.records) < 5e-9
    # which sim learned what: from the recorded bag (ExpertRecord.sim), in order
    from rclpy.serialization import deserialize_message

    from tail_ilc_bags.bag_reader import read_messages
    from tail_ilc_msgs.msg import ExpertRecord
    sims = [deserialize_message(m.data, ExpertRecord).sim
            for m in read_messages(tmp_path / "bag") if m.topic.endswith("ilc_expert/dataset")]
    assert len(sims) == TASKS
    before, after = sims[:cut], sims[during + 5:]
    assert {"/mmpa_sim/run_trial", "/mmpa_sim_2/run_trial"} <= set(before)
    assert "/mmpa_sim/run_trial" in after, sims  # the healed sim is used again
