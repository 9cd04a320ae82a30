"""The everyday ros2 verbs of the front end against the real nodes: node, topic, service
and action lists and infos, interface, pkg, action send_goal and bag; and `ros2 run` from
a terminal (the node reads it, Ctrl-C reaches it once). The verbs that call and set:
test_ros2_param_verbs.py."""
import os
import pty
import select
import signal
import subprocess
import threading
import time

import pytest
import yaml
from verbs_graph import ros2, ros2_all, running_graph, still_reference

pytestmark = pytest.mark.graph

graph = pytest.fixture(scope="module")(running_graph)


def test_node_topic_and_interface(graph):
    nodes, info, topics, topic_info, shown, executables, missing = ros2_all(
        ("node", "list"), ("node", "info", "/mmpa_sim"), ("topic", "list", "-t"),
        ("topic", "info", "/mmpa_sim/trials"),
        ("interface", "show", "tail_ilc_msgs/msg/MotionProfile"),
        ("pkg", "executables", "mmpa_sim"), ("node", "info", "/nobody", {"check": False}))
    assert {"/trajectory_server", "/mmpa_sim", "/ilc_expert"} <= set(nodes.stdout.split())
    assert "/mmpa_sim/run_trial: tail_ilc_msgs/srv/RunTrial" in info.stdout
    assert "/mmpa_sim/trials: tail_ilc_msgs/msg/TrialResult" in info.stdout
    assert "/mmpa_sim/trials [tail_ilc_msgs/msg/TrialResult]" in topics.stdout.splitlines()
    assert "Publisher count: 1" in topic_info.stdout
    assert "float64 displacement" in shown.stdout
    assert "mmpa_sim sim" in executables.stdout
    assert missing.returncode == 1 and "Unable to find node '/nobody'" in missing.stderr


def test_the_graph_verbs_answer_as_ros2cli(graph):
    pose = "geometry_msgs/msg/PoseStamped"
    (topic_type, found, services, action_type, action_info, count, node, verbose, shown,
     bare, commented, interfaces, packages, package) = [r.stdout for r in ros2_all(
        ("topic", "type", "/mmpa_sim/trials"),
        ("topic", "find", "tail_ilc_msgs/msg/TrialResult", "-c"),
        ("service", "find", "tail_ilc_msgs/srv/RunTrial"),
        ("action", "type", "/ilc_expert/learn"),
        ("action", "info", "/ilc_expert/learn", "-t"), ("node", "list", "-c"),
        ("node", "info", "/ilc_expert"), ("topic", "info", "/mmpa_sim/trials", "-v"),
        ("interface", "show", pose), ("interface", "show", pose, "--no-comments"),
        ("interface", "show", pose, "--all-comments"), ("interface", "list", "-m"),
        ("interface", "packages"), ("interface", "package", "tail_ilc_msgs"))]
    assert topic_type == "tail_ilc_msgs/msg/TrialResult\n" and found == "1\n"
    assert "/mmpa_sim/run_trial" in services.split()
    assert action_type == "tail_ilc_msgs/action/LearnFeedforward\n"
    info = action_info.splitlines()
    assert info[0] == "Action: /ilc_expert/learn" and info[1].startswith("Action clients: ")
    clients = int(info[1].removeprefix("Action clients: "))  # the session's domain: an
    for line in info[2:2 + clients]:                          # earlier test's may remain
        assert line.startswith("    /") and line.endswith(
            " [tail_ilc_msgs/action/LearnFeedforward]"), info
    assert info[2 + clients:] == ["Action servers: 1",
                                  "    /ilc_expert [tail_ilc_msgs/action/LearnFeedforward]"]
    assert int(count) >= 3
    assert "  Action Servers:\n    /ilc_expert/learn: tail_ilc_msgs/action/LearnFeedforward" \
        in node and "  Action Clients:" in node
    assert "Topic type hash: RIHS01_" in verbose and "GID: " in verbose
    shown = shown.splitlines()
    assert len(shown) == 17 and shown[0].startswith("# A Pose")  # nested: no comments
    assert shown[2:4] == ["std_msgs/Header header", "\tbuiltin_interfaces/Time stamp"]
    assert "#" not in bare and "" not in bare.splitlines()
    assert len(commented.splitlines()) > 17
    assert "    tail_ilc_msgs/msg/TrialResult" in interfaces
    assert "tail_ilc_msgs" in packages.split()
    assert "tail_ilc_msgs/srv/RunTrial" in package.split()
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


def test_the_list_verbs_count_and_topic_list_is_verbose_as_ros2cli(graph):
    """topic list -c / service list -c / action list -c print only the count of what
    the list prints; topic list -v prints ros2topic's two blocks, 'Published topics:'
    and 'Subscribed topics:', one ' * NAME [TYPE] N publisher(s)' line per topic."""
    topics, count, verbose, services, service_count, actions, action_count = [
        r.stdout for r in ros2_all(
            ("topic", "list"), ("topic", "list", "-c"), ("topic", "list", "-v"),
            ("service", "list"), ("service", "list", "-c"), ("action", "list"),
            ("action", "list", "-c"))]
    assert int(count) == len(topics.split()) > 0   # (the same graph, discovered twice)
    assert int(service_count) == len(services.split()) > 0
    assert int(action_count) == len(actions.split()) >= 1
    assert verbose.endswith("\n\n")       # (each block ends in a newline, then print's)
    published, subscribed = verbose.split("\n\n")[:2]
    assert published.splitlines()[0] == "Published topics:"
    assert " * /mmpa_sim/trials [tail_ilc_msgs/msg/TrialResult] 1 publisher" in \
        published.splitlines()
    assert subscribed.splitlines()[0] == "Subscribed topics:"
    assert all(line.startswith(" * /") and "subscriber" in line
               for line in subscribed.splitlines()[1:])


def test_topic_pub_names_its_node(graph):
    """topic pub -n NAME: the publishing node is /NAME in the graph (ros2topic's
    DirectNode(node_name=...)), not the hidden _ros2cli_<pid>."""
    pub = subprocess.Popen(["ros2", "topic", "pub", "-n", "verbs_talker", "/verbs_named",
                            "std_msgs/msg/String", "{data: named}", "-r", "5"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if "/verbs_talker" in ros2("node", "list").stdout.split():
                break
        else:
            pytest.fail("the publishing node /verbs_talker never joined the graph")
    finally:
        pub.terminate()
        pub.wait(timeout=30)
