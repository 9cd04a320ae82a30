"""Launch files: the XML and YAML forms read into the same processes (arguments, let,
conditions, eval, groups, namespaces, includes, params and remaps), anything else refused
by name; and `ros2 launch tail_ilc_bringup testbed.launch.xml` bringing up the graph,
Ctrl-C stopping every process cleanly."""
import signal
import subprocess
import time
import uuid
from pathlib import Path

import pytest
from ros_testing import spin_until

from tail_ilc_cli.launch_file import Launch, LaunchError, join_namespace

XML = """<launch>
  <arg name="count" default="2" description="how many"/>
  <arg name="ns" default="outer"/>
  <let name="twice" value="$(eval '2 * $(var count)')"/>
  <node pkg="mmpa_sim" exec="sim" name="sim_$(var twice)">
    <param name="mass" value="$(var count).5"/>
    <param name="label" value=""/>
    <param from="$(dirname)/plant.yaml"/>
    <remap from="~/trials" to="/all_trials"/>
    <env name="MODE" value="x"/>
  </node>
  <node pkg="mmpa_sim" exec="sim" name="third" if="$(eval '$(var count) >= 3')"/>
  <group>
    <push-ros-namespace namespace="$(var ns)"/>
    <node pkg="ilc_expert" exec="expert" namespace="inner"/>
    <node pkg="ilc_expert" exec="expert" namespace="/absolute" unless="false"/>
  </group>
  <node pkg="trajectory_server" exec="server"/>
  <include file="$(dirname)/included.launch.xml">
    <arg name="who" value="$(var ns)_child"/>
  </include>
  <executable cmd="echo $(env TAIL_ILC_NONE absent) $(optenv NOPE dflt)" name="hello"/>
  <log message="count is $(var count)"/>
</launch>
"""
INCLUDED_XML = """<launch>
  <arg name="who"/>
  <node pkg="tail_ilc_ff" exec="server" name="$(var who)"/>
</launch>
"""
YAML = """launch:
- arg: {name: count, default: "2", description: how many}
- arg: {name: ns, default: outer}
- let: {name: twice, value: "$(eval '2 * $(var count)')"}
- node:
    pkg: mmpa_sim
    exec: sim
    name: sim_$(var twice)
    param:
    - {name: mass, value: "$(var count).5"}
    - {name: label, value: ""}
    - {from: "$(dirname)/plant.yaml"}
    remap:
    - {from: "~/trials", to: /all_trials}
    env:
    - {name: MODE, value: x}
- node: {pkg: mmpa_sim, exec: sim, name: third, if: "$(eval '$(var count) >= 3')"}
- group:
    children:
    - push-ros-namespace: {namespace: $(var ns)}
    - node: {pkg: ilc_expert, exec: expert, namespace: inner}
    - node: {pkg: ilc_expert, exec: expert, namespace: /absolute, unless: false}
- node: {pkg: trajectory_server, exec: server}
- include:
    file: $(dirname)/included.launch.yaml
    arg:
    - {name: who, value: $(var ns)_child}
- executable: {cmd: "echo $(env TAIL_ILC_NONE absent) $(optenv NOPE dflt)", name: hello}
- log: {message: count is $(var count)}
"""
INCLUDED_YAML = """launch:
- arg: {name: who}
- node: {pkg: tail_ilc_ff, exec: server, name: $(var who)}
"""


def commands(tmp_path: Path, kind: str, arguments: dict) -> Launch:
    (tmp_path / "a.launch.xml").write_text(XML)
    (tmp_path / "included.launch.xml").write_text(INCLUDED_XML)
    (tmp_path / "a.launch.yaml").write_text(YAML)
    (tmp_path / "included.launch.yaml").write_text(INCLUDED_YAML)
    launch = Launch()
    launch.load(tmp_path / f"a.launch.{kind}", arguments)
    return launch


@pytest.mark.parametrize("kind", ["xml", "yaml"])
def test_a_launch_file_becomes_the_processes_launch_would_start(tmp_path, kind):
    launch = commands(tmp_path, kind, {"ns": "lab"})
    by_label = {p.label: p for p in launch.processes}
    assert list(by_label) == ["sim-1", "expert-1", "expert-2", "server-1", "server-2",
                              "hello-1"]
    sim = by_label["sim-1"].cmd
    assert sim[0].endswith("/lib/mmpa_sim/sim") and sim[1:] == [
        "--ros-args", "-r", "__node:=sim_4", "-p", "mass:=2.5", "-p", "label:=''",
        "--params-file", f"{tmp_path}/plant.yaml", "-r", "~/trials:=/all_trials"]
    assert by_label["sim-1"].env == {"MODE": "x"}
    assert by_label["expert-1"].cmd[-2:] == ["-r", "__ns:=/lab/inner"]
    assert by_label["expert-2"].cmd[-2:] == ["-r", "__ns:=/absolute"]
    assert by_label["server-1"].cmd[1:] == ["--ros-args"]  # the group's namespace ended
    assert by_label["server-2"].cmd[1:] == ["--ros-args", "-r", "__node:=lab_child"]
    assert by_label["hello-1"].cmd == ["echo", "absent", "dflt"]
    assert launch.logs == ["count is 2"]
    three = commands(tmp_path, kind, {"count": "3"})
    assert [p.label for p in three.processes][:2] == ["sim-1", "sim-2"]
    assert "__node:=sim_6" in three.processes[0].cmd and \
        "__node:=third" in three.processes[1].cmd


@pytest.mark.parametrize("text, message", [
    ("<launch><timer period='1'/></launch>", "<timer> is not supported here"),
    ("<launch><node pkg='mmpa_sim' exec='sim' exec_name='x'/></launch>",
     "<node> attribute(s) exec_name not supported here"),
    ("<launch><log message='$(command ls)'/></launch>", "substitution $(command) is not "
     "supported here"),
    ("<launch><arg name='needed'/></launch>", "launch argument 'needed' is required"),
    ("<launch><log message='$(var nope)'/></launch>", "no launch argument or let named 'nope'"),
    ("<launch><node pkg='mmpa_sim' exec='sim' if='maybe'/></launch>", "'maybe' is not a "
     "boolean"),
    ("<launch><node pkg='no_such_pkg' exec='x'/></launch>", "package 'no_such_pkg' not found"),
    ("<launch><node pkg='mmpa_sim' exec='nope'/></launch>", "executable 'nope' of package "
     "'mmpa_sim': not found"),
    ("<launch><node pkg='mmpa_sim' exec='sim'><set_remap from='a' to='b'/></node></launch>",
     "child <set_remap from to> is not supported here"),
    ("<nolaunch/>", "the root element is <nolaunch>"),
])
def test_what_launch_files_here_cannot_do_is_refused_by_name(tmp_path, text, message):
    path = tmp_path / "bad.launch.xml"
    path.write_text(text)
    with pytest.raises(LaunchError, match=None) as exc:
        Launch().load(path, {})
    assert message in str(exc.value) and str(path) in str(exc.value)


def test_namespaces_join_as_launch_ros_joins_them():
    assert join_namespace("", "") == "" and join_namespace("", "a") == "/a"
    assert join_namespace("/lab", "a/b") == "/lab/a/b" and join_namespace("/lab", "/x") == "/x"


def test_the_testbed_launch_file_brings_up_the_graph_and_ctrl_c_stops_it(ros_node):
    from rclpy.action import ActionClient

    from tail_ilc_msgs.action import LearnFeedforward
    from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward, RunTrial
    ns = f"/launch{uuid.uuid4().hex[:6]}"
    proc = subprocess.Popen(["ros2", "launch", "tail_ilc_bringup", "testbed.launch.xml",
                             "sims:=2", f"namespace:={ns}"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        clients = [ros_node.create_client(RunTrial, f"{ns}/mmpa_sim/run_trial"),
                   ros_node.create_client(RunTrial, f"{ns}/mmpa_sim_2/run_trial"),
                   ros_node.create_client(GenerateTrajectory, f"{ns}/trajectory_server/generate"),
                   ros_node.create_client(GetFeedforward, f"{ns}/tail_ilc_ff/get_feedforward")]
        learn = ActionClient(ros_node, LearnFeedforward, f"{ns}/ilc_expert/learn")
        assert spin_until(ros_node, lambda: all(c.service_is_ready() for c in clients)
                          and learn.server_is_ready(), 120), "graph did not come up"
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out = proc.communicate(timeout=60)[0]
        except subprocess.TimeoutExpired:
            proc.kill()
            out = proc.communicate()[0]
    assert proc.returncode == 0, out[-3000:]
    assert "[WARNING] [launch]: user interrupted with ctrl-c (SIGINT)" in out
    started = [line for line in out.splitlines() if "process started with pid" in line]
    cleanly = [line for line in out.splitlines() if "process has finished cleanly" in line]
    assert len(started) == 5 and len(cleanly) == 5, out[-3000:]
    pids = [int(line.split("[")[-1].rstrip("]")) for line in started]
    time.sleep(0.5)
    for pid in pids:
        assert not Path(f"/proc/{pid}").exists() or \
            "zombie" in Path(f"/proc/{pid}/status").read_text().lower(), pid
