"""Launch files: the XML and YAML forms read into the same processes (arguments, let,
conditions, eval, groups, namespaces, includes, params and remaps), anything else refused
by name; and `ros2 launch tail_ilc_bringup testbed.launch.xml` bringing up the graph,
Ctrl-C stopping every process cleanly."""
import os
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
  <executable cmd="echo $(env TAIL_ILC_NONE absent) $(env NOPE dflt)" name="hello"/>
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
- executable: {cmd: "echo $(env TAIL_ILC_NONE absent) $(env NOPE dflt)", name: hello}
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
    assert list(by_label) == ["sim-1", "expert-2", "expert-3", "server-4", "server-5",
                              "hello-6"]      # (one count, as launch labels processes)
    sim = by_label["sim-1"].cmd
    assert sim[0].endswith("/lib/mmpa_sim/sim") and sim[1:] == [
        "--ros-args", "-r", "__node:=sim_4", "-p", "mass:=2.5", "-p", "label:=''",
        "--params-file", f"{tmp_path}/plant.yaml", "-r", "~/trials:=/all_trials"]
    assert by_label["sim-1"].env == {"MODE": "x"}
    assert by_label["expert-2"].cmd[-2:] == ["-r", "__ns:=/lab/inner"]
    assert by_label["expert-3"].cmd[-2:] == ["-r", "__ns:=/absolute"]
    assert by_label["server-4"].cmd[1:] == ["--ros-args"]  # the group's namespace ended
    assert by_label["server-5"].cmd[1:] == ["--ros-args", "-r", "__node:=lab_child"]
    assert by_label["hello-6"].cmd == ["echo", "absent", "dflt"]
    assert launch.logs == ["count is 2"]
    three = commands(tmp_path, kind, {"count": "3"})
    assert [p.label for p in three.processes][:2] == ["sim-1", "sim-2"]
    assert three.processes[2].label == "expert-3"
    assert "__node:=sim_6" in three.processes[0].cmd and \
        "__node:=third" in three.processes[1].cmd


@pytest.mark.parametrize("text, message", [
    ("<launch><node pkg='mmpa_sim' exec='sim' sigterm_timeout='1'/></launch>",
     "<node> attribute(s) sigterm_timeout not supported here"),
    ("<launch><executable cmd='ls' shell='true'/></launch>",
     "<executable> attribute(s) shell not supported here"),
    ("<launch><log message='$(optenv HOME x)'/></launch>", "launch has no $(optenv)"),
    ("<launch><set_use_sim_time value='true'/></launch>", "set_use_sim_time> is refused "
     "here: jazzy's set_use_sim_time sets use_sim_time on launch's own node"),
    ("<launch><log message='$(not maybe)'/></launch>", "'maybe' is not a boolean"),
    ("<launch><log message='$(and true)'/></launch>", "$(and) takes 2 argument(s), not 1"),
    ("<launch><log message='$(command false)'/></launch>", "executed command failed"),
    ("<launch><log message='$(file-content /no/such/file)'/></launch>", "file not found"),
    ("<launch><log message='$(find-exec no_such_exe_here)'/></launch>",
     "executable 'no_such_exe_here' not found on the PATH"),
    ("<launch><log message='$(log_dir)'/></launch>", "substitution $(log_dir) is not "
     "supported here"),
    ("<launch><log message='$(any true false)'/></launch>", "jazzy's launch fails on $(any)"),
    ("<launch><timer period='soon'/></launch>", "<timer period>: 'soon' is not a number"),
    ("<launch><node pkg='mmpa_sim' exec='sim' respawn='perhaps'/></launch>",
     "'perhaps' is not a boolean"),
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


FEATURES_XML = """<launch>
  <arg name="flag" default="true"/>
  <set_env name="TAIL_ILC_LAUNCH_A" value="one"/>
  <unset_env name="TAIL_ILC_LAUNCH_GONE"/>
  <set_parameter name="use_sim_time" value="true"/>
  <set_remap from="/chatter" to="/talk"/>
  <group>
    <set_parameter name="inner" value="2"/>
    <set_env name="TAIL_ILC_LAUNCH_A" value="two"/>
    <node pkg="mmpa_sim" exec="sim" exec_name="scoped_sim" respawn="true"
          respawn_delay="1.5" respawn_max_retries="2">
      <param name="grp">
        <param name="a" value="1"/>
        <param name="sub"><param name="b" value="x"/></param>
      </param>
      <param name="use_sim_time" value="false"/>
      <remap from="/own" to="/mine"/>
    </node>
  </group>
  <timer period="2.5">
    <node pkg="trajectory_server" exec="server"/>
    <timer period="1"><log message="late"/></timer>
  </timer>
  <executable name="subs" cmd="echo $(not $(var flag)) $(and true 0) $(or false yes)
    $(equals 1.0 1) $(equals true 1) $(not-equals a b) $(if $(var flag) yes no) $(if false a)"/>
  <executable name="ev" cmd="echo $(eval 'int(2.7)+len([1,2])') $(eval 'math.floor(pi)')"/>
  <executable name="direct" cmd="$(exec-in-pkg sim mmpa_sim) $(find-exec sh)"/>
  <log message="$(file-content $(dirname)/note.txt)"/>
  <log message="$(command 'echo hi')"/>
</launch>
"""
FEATURES_YAML = """launch:
- set_env: {name: TAIL_ILC_LAUNCH_A, value: one}
- set_parameter: {name: use_sim_time, value: "true"}
- timer:
    period: 2.5
    children:
    - node:
        pkg: mmpa_sim
        exec: sim
        exec_name: timed_sim
        param:
        - name: grp
          param:
          - {name: a, value: 1}
"""


def test_launch_entities_and_substitutions_mean_what_launch_says(tmp_path):
    """As launch and launch_ros (jazzy) define them: set_env/unset_env and set_parameter/
    set_remap for every process after them in their scope (a scoped group's end undoes
    them), set_parameter's before the node's own parameters (which win), the set remaps
    before the node's own (the first matching rule wins, as launch_ros orders them);
    nested params joined with '.'; exec_name the process' label; respawn, respawn_delay,
    respawn_max_retries kept for the runner; a timer's entities after its period (nested:
    the sum); the boolean substitutions typed as launch types them (1, 0, YAML's
    booleans), equals as booleans or floats when both are; eval with Python's builtins
    and math; exec-in-pkg, find-exec, file-content and command."""
    (tmp_path / "note.txt").write_text("a note\n")
    (tmp_path / "f.launch.xml").write_text(FEATURES_XML)
    launch = Launch()
    launch.load(tmp_path / "f.launch.xml", {})
    by_label = {p.label: p for p in launch.processes}
    # labels count in the order processes start: the timer's last
    assert list(by_label) == ["scoped_sim-1", "server-5", "subs-2", "ev-3", "direct-4"]
    sim = by_label["scoped_sim-1"]
    assert sim.cmd[sim.cmd.index("--ros-args") + 1:] == [
        "-p", "use_sim_time:=true", "-p", "inner:=2", "-p", "grp.a:=1", "-p", "grp.sub.b:=x",
        "-p", "use_sim_time:=false", "-r", "/chatter:=/talk", "-r", "/own:=/mine"]
    assert sim.env == {"TAIL_ILC_LAUNCH_A": "two", "TAIL_ILC_LAUNCH_GONE": None}
    assert (sim.respawn, sim.respawn_delay, sim.respawn_max_retries, sim.delay) == (
        True, 1.5, 2, 0.0)
    server = by_label["server-5"]
    assert server.cmd[1:] == ["--ros-args", "-p", "use_sim_time:=true", "-r",
                              "/chatter:=/talk"]
    assert server.env == {"TAIL_ILC_LAUNCH_A": "one", "TAIL_ILC_LAUNCH_GONE": None}
    assert server.delay == 2.5 and not server.respawn
    env = server.environment({"TAIL_ILC_LAUNCH_GONE": "x", "KEEP": "y"})
    assert env == {"KEEP": "y", "TAIL_ILC_LAUNCH_A": "one"}
    assert launch.later_logs == [(3.5, "late")]
    assert by_label["subs-2"].cmd == ["echo", "false", "false", "true", "true", "true",
                                      "true", "yes"]
    assert by_label["ev-3"].cmd == ["echo", "4", "3"]
    direct = by_label["direct-4"].cmd
    assert direct[0].endswith("/lib/mmpa_sim/sim") and direct[1].endswith("/sh")
    assert launch.logs == ["a note\n", "hi\n"]

    (tmp_path / "f.launch.yaml").write_text(FEATURES_YAML)
    launch = Launch()
    launch.load(tmp_path / "f.launch.yaml", {})
    (timed,) = launch.processes
    assert timed.label == "timed_sim-1" and timed.delay == 2.5
    assert timed.cmd[1:] == ["--ros-args", "-p", "use_sim_time:=true", "-p", "grp.a:=1"]
    assert timed.env == {"TAIL_ILC_LAUNCH_A": "one"}


def test_ros2_launch_respawns_and_fires_timers(tmp_path):
    """A process with respawn is started again respawn_delay after it ends, up to
    respawn_max_retries times (three starts for 2), as launch's ExecuteProcess does; a
    timer's process starts after its period; the environment set reaches the process;
    output as launch routes it (screen: shown; log: stderr shown, both streams logged);
    the launch ends by itself when nothing is left to run or to start, with 0 (launch
    reports a process that died, and does not fail for it)."""
    (tmp_path / "r.launch.xml").write_text("""<launch>
  <set_env name="TAIL_ILC_LAUNCH_WORD" value="hello"/>
  <executable name="flaky" cmd="sh -c 'echo run $TAIL_ILC_LAUNCH_WORD; exit 3'"
              respawn="true" respawn_delay="0.4" respawn_max_retries="2" output="screen"/>
  <executable name="quiet" cmd="sh -c 'echo out; echo err 1>&amp;2'"/>
  <timer period="1.5"><executable name="late" cmd="echo timed" output="both"/></timer>
</launch>
""")
    t0 = time.monotonic()
    out = subprocess.run(["ros2", "launch", str(tmp_path / "r.launch.xml")],
                         capture_output=True, text=True, timeout=60,
                         env={**os.environ, "ROS_LOG_DIR": str(tmp_path / "log")})
    elapsed = time.monotonic() - t0
    lines = out.stdout.splitlines()
    assert sum("[flaky-1]: process started" in line for line in lines) == 3, out.stdout
    assert sum("[flaky-1] run hello" in line for line in lines) == 3, out.stdout
    assert sum("exit code 3" in line for line in lines) == 3, out.stdout
    assert any("[late-3] timed" in line for line in lines), out.stdout
    # output="log" (the default): stderr on the screen, stdout in the launch's log only
    assert "[quiet-2] err" in lines and "[quiet-2] out" not in lines, out.stdout
    log_dir = lines[0].split("All log files can be found below ")[1]
    logged = (Path(log_dir) / "launch.log").read_text().splitlines()
    assert "[quiet-2] out" in logged and "[late-3] timed" in logged, logged
    assert lines.index(next(x for x in lines if "[late-3]: process started" in x)) > \
        lines.index(next(x for x in lines if "[flaky-1]: process started" in x))
    assert "cmd 'sh -c echo run $TAIL_ILC_LAUNCH_WORD; exit 3'" in out.stdout  # as launch
    assert 1.5 <= elapsed < 30 and out.returncode == 0, (elapsed, out.stdout)
