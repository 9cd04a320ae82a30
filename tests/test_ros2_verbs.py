"""The everyday ros2 verbs of the front end against the real nodes: node, topic, service,
action, param, interface, pkg and bag; and `ros2 run` from a terminal (the node reads it,
Ctrl-C reaches it once)."""
import os
import pty
import re
import select
import signal
import subprocess
import threading
import time

import pytest
import yaml

pytestmark = pytest.mark.graph

PROFILE = "{profile: {displacement: 0.1, max_velocity: 0.2, max_acceleration: 5.0, " \
    "max_jerk: 200.0, max_snap: 20000.0}}"


SPIN = ("--spin-time", "4")  # discovery under the load of a test session


def ros2(*args, timeout=60, check=True):
    if args[0] in ("node", "topic", "service", "action", "param") and args[1] in (
            "list", "info"):
        args = (*args, *SPIN)
    res = subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=timeout)
    if check:
        assert res.returncode == 0, (args, res.stdout[-2000:], res.stderr[-2000:])
    return res


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    """trajectory_server, a sim and the expert, started with ros2 run (module scope: the
    verbs are read-mostly; each test stops what it starts itself)."""
    from tail_ilc_common.node_process import NodeProcess
    logs = tmp_path_factory.mktemp("verbs")
    procs = [NodeProcess("trajectory_server", "server", [], logs / "ts.log"),
             NodeProcess("mmpa_sim", "sim", [], logs / "sim.log"),
             NodeProcess("ilc_expert", "expert", [], logs / "expert.log")]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        out = ros2("node", "list").stdout.split()
        if {"/trajectory_server", "/mmpa_sim", "/ilc_expert"} <= set(out) and \
                "/mmpa_sim/run_trial" in ros2("service", "list").stdout.split():
            break
    yield procs
    codes = [p.stop() for p in procs]
    assert codes == [0, 0, 0], [p.output()[-1000:] for p in procs]


def test_node_topic_and_interface(graph):
    assert {"/trajectory_server", "/mmpa_sim", "/ilc_expert"} <= set(
        ros2("node", "list").stdout.split())
    info = ros2("node", "info", "/mmpa_sim").stdout
    assert "/mmpa_sim/run_trial: tail_ilc_msgs/srv/RunTrial" in info
    assert "/mmpa_sim/trials: tail_ilc_msgs/msg/TrialResult" in info
    topics = ros2("topic", "list", "-t").stdout.splitlines()
    assert "/mmpa_sim/trials [tail_ilc_msgs/msg/TrialResult]" in topics
    assert "Publisher count: 1" in ros2("topic", "info", "/mmpa_sim/trials").stdout
    shown = ros2("interface", "show", "tail_ilc_msgs/msg/MotionProfile").stdout
    assert "float64 displacement" in shown
    assert "mmpa_sim sim" in ros2("pkg", "executables", "mmpa_sim").stdout
    missing = ros2("node", "info", "/nobody", check=False)
    assert missing.returncode == 1 and "Unable to find node '/nobody'" in missing.stderr


def test_the_graph_verbs_answer_as_ros2cli(graph):
    assert ros2("topic", "type", "/mmpa_sim/trials").stdout == \
        "tail_ilc_msgs/msg/TrialResult\n"
    assert ros2("topic", "find", "tail_ilc_msgs/msg/TrialResult", "-c").stdout == "1\n"
    assert "/mmpa_sim/run_trial" in ros2("service", "find",
                                         "tail_ilc_msgs/srv/RunTrial").stdout.split()
    assert ros2("action", "type", "/ilc_expert/learn").stdout == \
        "tail_ilc_msgs/action/LearnFeedforward\n"
    info = ros2("action", "info", "/ilc_expert/learn", "-t").stdout.splitlines()
    assert info[:2] == ["Action: /ilc_expert/learn", "Action clients: 0"]
    assert info[2:] == ["Action servers: 1",
                        "    /ilc_expert [tail_ilc_msgs/action/LearnFeedforward]"]
    assert int(ros2("node", "list", "-c").stdout) >= 3
    node = ros2("node", "info", "/ilc_expert").stdout
    assert "  Action Servers:\n    /ilc_expert/learn: tail_ilc_msgs/action/LearnFeedforward" \
        in node and "  Action Clients:" in node
    verbose = ros2("topic", "info", "/mmpa_sim/trials", "-v").stdout
    assert "Topic type hash: RIHS01_" in verbose and "GID: " in verbose
    shown = ros2("interface", "show", "geometry_msgs/msg/PoseStamped").stdout.splitlines()
    assert len(shown) == 17 and shown[0].startswith("# A Pose")  # nested: no comments
    assert shown[2:4] == ["std_msgs/Header header", "\tbuiltin_interfaces/Time stamp"]
    bare = ros2("interface", "show", "geometry_msgs/msg/PoseStamped", "--no-comments").stdout
    assert "#" not in bare and "" not in bare.splitlines()
    assert len(ros2("interface", "show", "geometry_msgs/msg/PoseStamped",
                    "--all-comments").stdout.splitlines()) > 17
    assert "    tail_ilc_msgs/msg/TrialResult" in ros2("interface", "list", "-m").stdout
    assert "tail_ilc_msgs" in ros2("interface", "packages").stdout.split()
    assert "tail_ilc_msgs/srv/RunTrial" in ros2("interface", "package",
                                                "tail_ilc_msgs").stdout.split()
    echo = subprocess.Popen(["ros2", "topic", "echo", "/verbs_chatter", "std_msgs/msg/String",
                             "--once", "--qos-reliability", "reliable"],
                            stdout=subprocess.PIPE, text=True)
    try:
        pub = ros2("topic", "pub", "/verbs_chatter", "std_msgs/msg/String", "{data: hi}",
                   "--once", "-w", "1", "--qos-reliability", "reliable")
        assert "publisher: beginning loop\npublishing #1: std_msgs.msg.String(data='hi')" \
            in pub.stdout
        assert echo.communicate(timeout=30)[0] == "data: hi\n---\n"
    finally:
        echo.poll() is None and echo.kill()


def still_reference(samples: int, ident: str = "still") -> dict:
    return {"id": ident, "axis": "x", "sample_time": 0.00012,
            **{k: [0.0] * samples for k in ("position", "velocity", "acceleration", "jerk",
                                             "snap")},
            "constant_velocity_start": 0.0, "constant_velocity_end": samples * 0.00012 / 2}


def test_service_call_and_echo_print_as_ros2cli(graph):
    types = ros2("service", "list", "-t").stdout
    assert "/trajectory_server/generate [tail_ilc_msgs/srv/GenerateTrajectory]" in types
    res = ros2("service", "call", "/trajectory_server/generate",
               "tail_ilc_msgs/srv/GenerateTrajectory", PROFILE).stdout
    # ros2cli prints the request and the response as their repr
    assert res.startswith("requester: making request: tail_ilc_msgs.srv.GenerateTrajectory_"
                          "Request(profile=tail_ilc_msgs.msg.MotionProfile(displacement=0.1")
    response = res.split("response:\n", 1)[1]
    assert response.startswith("tail_ilc_msgs.srv.GenerateTrajectory_Response(success=True")
    echoes = [subprocess.Popen(["ros2", "topic", "echo", "/mmpa_sim/trials", *flags],
                               stdout=subprocess.PIPE, text=True)
              for flags in (["--once"], ["--once", "--no-arr"],
                            ["--once", "--field", "trajectory_id"])]
    try:
        check_trial_echoes(echoes)
    finally:
        for e in echoes:
            e.poll() is None and e.kill()
            e.communicate()
    bad = ros2("service", "call", "/mmpa_sim/run_trial", "tail_ilc_msgs/srv/RunTrial",
               "{referencs: []}", check=False)
    assert bad.returncode == 1 and "has no field 'referencs'" in bad.stderr
    hz = ros2("topic", "hz", "/diagnostics", "--duration", "3.5").stdout
    assert "average rate:" in hz


def check_trial_echoes(echoes) -> None:
    time.sleep(4.0)
    # a request larger than the kernel's argument limit (128 KiB) goes through --stdin
    request = yaml.safe_dump({"references": [still_reference(20000, "stdin-trial")]},
                             default_flow_style=True, width=10**9)
    assert len(request) > 128 * 1024
    called = subprocess.run(["ros2", "service", "call", "/mmpa_sim/run_trial",
                             "tail_ilc_msgs/srv/RunTrial", "--stdin"], input=request,
                            capture_output=True, text=True, timeout=120)
    assert called.returncode == 0 and "RunTrial_Response(success=True" in called.stdout, \
        called.stderr[-2000:]
    full, no_arr, scalar = [e.communicate(timeout=60)[0] for e in echoes]
    first = yaml.safe_load(full.split("\n---\n")[0])
    error = first["axes"][0]["error"]  # truncated at 128 elements, as ros2cli does
    assert first["trajectory_id"] == "stdin-trial" and len(error) == 129 and error[-1] == "..."
    assert "axes: '<sequence type: tail_ilc_msgs/msg/AxisResult, length: 1>'" in no_arr
    assert scalar == "stdin-trial\n---\n"  # a field that is not a message: printed as is


def test_params(graph):
    assert "  mass" in ros2("param", "list", "/mmpa_sim").stdout.splitlines()
    assert ros2("param", "get", "/mmpa_sim", "mass").stdout.strip() == "Double value is: 8.0"
    assert ros2("param", "get", "mmpa_sim", "mass").stdout.strip() == "Double value is: 8.0"
    assert ros2("param", "get", "mmpa_sim", "mode_frequencies").stdout.strip() == \
        "Double values are: [720.0, 1150.0]"
    assert ros2("param", "get", "mmpa_sim", "mass", "--hide-type").stdout.strip() == "8.0"
    unknown = ros2("param", "get", "/mmpa_sim", "nosuch", check=False)
    assert unknown.returncode == 1 and "Parameter not set" in unknown.stderr
    nobody = ros2("param", "get", "/nobody", "mass", check=False)
    assert nobody.returncode == 1 and "Node not found" in nobody.stderr
    assert "Set parameter successful" in ros2("param", "set", "/trajectory_server",
                                              "settling_time", "0.3").stdout
    refused = ros2("param", "set", "/mmpa_sim", "mass", "9.0", check=False)
    assert refused.returncode == 1 and "read-only" in refused.stdout
    dump = yaml.safe_load(ros2("param", "dump", "/trajectory_server").stdout)
    assert dump["/trajectory_server"]["ros__parameters"]["settling_time"] == 0.3


def test_param_describe_delete_and_load(graph, tmp_path):
    described = ros2("param", "describe", "mmpa_sim", "mass", "compute_threads").stdout
    assert described.startswith("Parameter name: mass\n  Type: double\n  Description: ")
    assert "  Constraints:\n    Read only: true\n" in described
    assert "Parameter name: compute_threads\n  Type: integer\n" in described
    assert "    Min value: 0\n    Max value: 64\n" in described
    refused = ros2("param", "delete", "/mmpa_sim", "mass", check=False)
    assert refused.returncode == 1 and refused.stderr.startswith("Deleting parameter failed")
    assert "Node not found" in ros2("param", "describe", "/nobody", "mass",
                                    check=False).stderr
    params = tmp_path / "ts.yaml"
    params.write_text("/trajectory_server:\n  ros__parameters:\n    settling_time: 0.25\n"
                      "/**:\n  ros__parameters:\n    use_sim_time: false\n")
    loaded = ros2("param", "load", "/trajectory_server", str(params)).stdout.splitlines()
    assert sorted(loaded) == ["Set parameter settling_time successful",
                              "Set parameter use_sim_time successful"]
    assert ros2("param", "load", "/trajectory_server", str(params),
                "--no-use-wildcard").stdout == "Set parameter settling_time successful\n"
    assert ros2("param", "get", "/trajectory_server", "settling_time").stdout.strip() == \
        "Double value is: 0.25"


def test_service_info_and_stamped_topics(graph):
    info = ros2("service", "info", "/mmpa_sim/run_trial").stdout.splitlines()
    assert info[0] == "Type: tail_ilc_msgs/srv/RunTrial" and info[2] == "Services count: 1"
    assert re.fullmatch(r"Clients count: \d+", info[1]) and len(info) == 3
    unknown = ros2("service", "info", "/nosuch", check=False)
    assert unknown.returncode == 1 and "Unknown service '/nosuch'" in unknown.stderr
    pub = subprocess.Popen(["ros2", "topic", "pub", "/verbs_pose", "geometry_msgs/msg/"
                            "PoseStamped", "{header: auto, pose: {position: {x: 0.5}}}",
                            "-r", "20", "-p", "0"], stdout=subprocess.DEVNULL)
    try:
        echo = ros2("topic", "echo", "/verbs_pose", "--once", "--field", "header.stamp.sec",
                    "--no-lost-messages")
        assert abs(int(echo.stdout.split()[0]) - time.time()) < 60  # 'auto': stamped now
        delay = ros2("topic", "delay", "/verbs_pose", "--duration", "4").stdout
        assert delay.startswith("average delay: ") and "\tmin: " in delay
        seconds = [float(v) for v in delay.split("average delay: ")[1].split()[:1]]
        assert 0 <= seconds[0] < 1.0  # stamped at publish, received a moment later
        bw = ros2("topic", "bw", "/verbs_pose", "--duration", "4").stdout.splitlines()
        assert bw[0] == "Subscribed to [/verbs_pose]"
        assert re.fullmatch(r"\d+\.\d\d KB/s from \d+ messages", bw[1]), bw  # 20 x 84 B/s
        assert re.fullmatch(r"\tMessage size mean: 0\.\d\d KB min: 0\.\d\d KB max: 0\.\d\d KB",
                            bw[2]), bw
    finally:
        pub.terminate()
        pub.wait(10)


def test_action_list_and_send_goal(graph):
    assert "/ilc_expert/learn [tail_ilc_msgs/action/LearnFeedforward]" in ros2(
        "action", "list", "-t").stdout.splitlines()
    rejected = ros2("action", "send_goal", "/ilc_expert/learn",
                    "tail_ilc_msgs/action/LearnFeedforward", "{max_trials: 0}")
    assert "Goal was rejected." in rejected.stdout  # exit 0, as ros2cli
    goal = yaml.safe_dump({"references": [still_reference(200)], "max_trials": 3,
                           "tolerance": 1e-10}, default_flow_style=True, width=100000)
    done = ros2("action", "send_goal", "/ilc_expert/learn",
                "tail_ilc_msgs/action/LearnFeedforward", goal, "--feedback")
    assert "Feedback:\n    " in done.stdout and "Result:\n    " in done.stdout
    assert "Goal finished with status: SUCCEEDED" in done.stdout


def test_send_goal_cancels_its_goal_on_ctrl_c(graph):
    # a warm start with no feedforward server in the graph: the goal executes, waiting
    # feedforward_timeout (10 s) for it, when Ctrl-C comes
    goal = yaml.safe_dump({"references": [still_reference(200, "long")], "max_trials": 3,
                           "warm_start": True}, default_flow_style=True, width=10**9)
    proc = subprocess.Popen(["ros2", "action", "send_goal", "/ilc_expert/learn",
                             "tail_ilc_msgs/action/LearnFeedforward", "--stdin", "-f"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    proc.stdin.write(goal)
    proc.stdin.close()
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()  # the pipe never fills: the goal is printed whole first, as ros2cli does
    deadline, looked, accepted = time.monotonic() + 90, 0, False
    while not accepted and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        seen = len(lines)
        accepted = any(line.startswith("Goal accepted") for line in lines[looked:seen])
        looked = seen
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    reader.join(timeout=10)
    out = "".join(lines)
    assert "Goal accepted with ID:" in out and "Canceling goal..." in out, out[-2000:]
    assert "Goal canceled." in out, out[-2000:]


def test_bag_record_info_play(graph, tmp_path):
    bag = tmp_path / "verbs_bag"
    rec = subprocess.Popen(["ros2", "bag", "record", "-o", str(bag), "/diagnostics"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(4.0)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(20) == 0, rec.stdout.read()
    info = ros2("bag", "info", str(bag)).stdout
    assert "Topic: /diagnostics | Type: diagnostic_msgs/msg/DiagnosticArray" in info
    recorded = int(info.split("Messages:")[1].split()[0])
    play = ros2("bag", "play", str(bag), "-r", "10", "--wait-subscribers", "0")
    assert recorded >= 2 and f"replayed {recorded} messages" in play.stdout


def _terminal_ros2(args: list[str]):
    """`ros2 ...` with a pseudo-terminal as its controlling terminal (a user's shell)."""
    primary, secondary = pty.openpty()

    def controlling():
        os.setsid()
        import fcntl
        import termios
        fcntl.ioctl(secondary, termios.TIOCSCTTY, 0)

    proc = subprocess.Popen(["ros2", *args], stdin=secondary, stdout=secondary,
                            stderr=secondary, preexec_fn=controlling, close_fds=True)
    os.close(secondary)
    return proc, primary


class Terminal:
    """What a pseudo-terminal shows, read as it comes."""

    def __init__(self, fd):
        self.fd, self.seen = fd, b""

    def wait_for(self, needle: bytes, timeout: float = 30.0) -> bytes:
        deadline = time.monotonic() + timeout
        while needle not in self.seen and time.monotonic() < deadline:
            ready, _, _ = select.select([self.fd], [], [], 0.2)
            if ready:
                try:
                    self.seen += os.read(self.fd, 4096)
                except OSError:
                    break
        return self.seen


def test_ros2_run_from_a_terminal_reads_it_and_gets_ctrl_c_once():
    node = ("import signal, sys, time\n"
            "print('ready', flush=True)\n"
            "print('got', input(), flush=True)\n"
            "hits = []\n"
            "signal.signal(signal.SIGINT, lambda *a: hits.append(1))\n"
            "print('waiting', flush=True)\n"
            "t = time.time()\n"
            "while time.time() - t < 3: time.sleep(0.05)\n"
            "print('sigints', len(hits), flush=True)\n")
    proc, fd = _terminal_ros2(["run", "--prefix", f"python3 -c \"{node}\"",
                               "tail_ilc_bags", "info"])
    term = Terminal(fd)
    try:
        assert b"ready" in term.wait_for(b"ready")
        os.write(fd, b"hello\n")   # the node reads the terminal (no SIGTTIN stop)
        assert b"got hello" in term.wait_for(b"got hello")
        assert b"waiting" in term.wait_for(b"waiting")
        os.write(fd, b"\x03")       # Ctrl-C at the terminal
        out = term.wait_for(b"sigints 1\r\n")
        assert b"sigints 1\r\n" in out, out  # exactly once, not forwarded a second time
        assert proc.wait(20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(fd)
