"""The ros2 verbs that call and set, against the real nodes: service call and info, topic
echo of large answers, hz, bw and delay, topic pub with stamps, param get, set, dump,
describe, delete and load."""
import re
import subprocess
import time

import pytest
import yaml
from verbs_graph import PROFILE, ros2, ros2_all, running_graph, still_reference

pytestmark = pytest.mark.graph

graph = pytest.fixture(scope="module")(running_graph)


def test_service_call_and_echo_print_as_ros2cli(graph):
    types, res = [r.stdout for r in ros2_all(
        ("service", "list", "-t"),
        ("service", "call", "/trajectory_server/generate",
         "tail_ilc_msgs/srv/GenerateTrajectory", PROFILE))]
    assert "/trajectory_server/generate [tail_ilc_msgs/srv/GenerateTrajectory]" in types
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
    bad, hz = ros2_all(("service", "call", "/mmpa_sim/run_trial",
                        "tail_ilc_msgs/srv/RunTrial", "{referencs: []}", {"check": False}),
                       ("topic", "hz", "/diagnostics", "--duration", "3.5"))
    assert bad.returncode == 1 and "has no field 'referencs'" in bad.stderr
    assert "average rate:" in hz.stdout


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
    listed, absolute, relative, array, bare, unknown, nobody = ros2_all(
        ("param", "list", "/mmpa_sim"), ("param", "get", "/mmpa_sim", "mass"),
        ("param", "get", "mmpa_sim", "mass"), ("param", "get", "mmpa_sim", "mode_frequencies"),
        ("param", "get", "mmpa_sim", "mass", "--hide-type"),
        ("param", "get", "/mmpa_sim", "nosuch", {"check": False}),
        ("param", "get", "/nobody", "mass", {"check": False}))
    assert "  mass" in listed.stdout.splitlines()
    assert absolute.stdout.strip() == relative.stdout.strip() == "Double value is: 8.0"
    assert array.stdout.strip() == "Double values are: [720.0, 1150.0]"
    assert bare.stdout.strip() == "8.0"
    assert unknown.returncode == 1 and "Parameter not set" in unknown.stderr
    assert nobody.returncode == 1 and "Node not found" in nobody.stderr
    assert "Set parameter successful" in ros2("param", "set", "/trajectory_server",
                                              "settling_time", "0.3").stdout
    refused = ros2("param", "set", "/mmpa_sim", "mass", "9.0", check=False)
    # (as ros2param: the refusal and its reason on stderr, exit 0)
    assert refused.returncode == 0 and refused.stdout == ""
    assert refused.stderr.startswith("Setting parameter failed: ") and \
        "read-only" in refused.stderr
    dump = yaml.safe_load(ros2("param", "dump", "/trajectory_server").stdout)
    assert dump["/trajectory_server"]["ros__parameters"]["settling_time"] == 0.3


def test_param_list_as_ros2param(graph):
    """param list NODE: the node's names, sorted, no header; --filter (re.match),
    --param-prefixes and --param-type as ros2param has them; every node's under its
    '/node:' header; a node the graph does not have: 'Node not found', exit 1."""
    named, filtered, typed, prefixed, every, nobody, garbage = ros2_all(
        ("param", "list", "/mmpa_sim"), ("param", "list", "/mmpa_sim", "--filter", "mass"),
        ("param", "list", "mmpa_sim", "--filter", "^mass$", "--param-type"),
        ("param", "list", "/mmpa_sim", "--param-prefixes", "mass", "seed"),
        ("param", "list"), ("param", "list", "/nobody", {"check": False}),
        ("param", "list", "/mmpa_sim", "--filter", "(", {"check": False}))
    names = named.stdout.splitlines()
    assert names == sorted(names) and "  mass" in names and "/mmpa_sim:" not in names
    assert filtered.stdout.splitlines() == [n for n in names if n.startswith("  mass")]
    assert typed.stdout == "  mass (type: double)\n"
    assert prefixed.stdout == "  mass\n  seed\n"
    assert "/mmpa_sim:" in every.stdout.splitlines() and "  mass" in every.stdout.splitlines()
    assert nobody.returncode == 1 and nobody.stderr.strip() == "Node not found"
    assert garbage.returncode == 1 and garbage.stderr.startswith(
        "--filter: '(' is not a regular expression") and "Traceback" not in garbage.stderr


def test_param_describe_delete_and_load(graph, tmp_path):
    described, refused, nobody = ros2_all(
        ("param", "describe", "mmpa_sim", "mass", "compute_threads"),
        ("param", "delete", "/mmpa_sim", "mass", {"check": False}),
        ("param", "describe", "/nobody", "mass", {"check": False}))
    described = described.stdout
    assert described.startswith("Parameter name: mass\n  Type: double\n  Description: ")
    assert "  Constraints:\n    Read only: true\n" in described
    assert "Parameter name: compute_threads\n  Type: integer\n" in described
    assert "    Min value: 0\n    Max value: 64\n" in described
    assert refused.returncode == 0 and refused.stderr.startswith("Deleting parameter failed")
    assert "Node not found" in nobody.stderr
    params = tmp_path / "ts.yaml"
    params.write_text("/trajectory_server:\n  ros__parameters:\n    settling_time: 0.25\n"
                      "/**:\n  ros__parameters:\n    use_sim_time: false\n"
                      "/mmpa_sim:\n  ros__parameters:\n    mass: 9.0\n")  # not this node's
    loaded = ros2("param", "load", "/trajectory_server", str(params)).stdout.splitlines()
    assert sorted(loaded) == ["Set parameter settling_time successful",
                              "Set parameter use_sim_time successful"]
    assert ros2("param", "load", "/trajectory_server", str(params),
                "--no-use-wildcard").stdout == "Set parameter settling_time successful\n"
    assert ros2("param", "get", "/trajectory_server", "settling_time").stdout.strip() == \
        "Double value is: 0.25"


def test_service_info_and_stamped_topics(graph):
    info, unknown = ros2_all(("service", "info", "/mmpa_sim/run_trial"),
                             ("service", "info", "/nosuch", {"check": False}))
    info = info.stdout.splitlines()
    assert info[0] == "Type: tail_ilc_msgs/srv/RunTrial" and info[2] == "Services count: 1"
    assert re.fullmatch(r"Clients count: \d+", info[1]) and len(info) == 3
    assert unknown.returncode == 1 and "Unknown service '/nosuch'" in unknown.stderr
    pub = subprocess.Popen(["ros2", "topic", "pub", "/verbs_pose", "geometry_msgs/msg/"
                            "PoseStamped", "{header: auto, pose: {position: {x: 0.5}}}",
                            "-r", "20", "-p", "0"], stdout=subprocess.DEVNULL)
    try:
        echo, delay, bw = [r.stdout for r in ros2_all(
            ("topic", "echo", "/verbs_pose", "--once", "--field", "header.stamp.sec",
             "--no-lost-messages"),
            ("topic", "delay", "/verbs_pose", "--duration", "4"),
            ("topic", "bw", "/verbs_pose", "--duration", "4"))]
        assert abs(int(echo.split()[0]) - time.time()) < 60  # 'auto': stamped now
        assert delay.startswith("average delay: ") and "\tmin: " in delay
        seconds = [float(v) for v in delay.split("average delay: ")[1].split()[:1]]
        assert 0 <= seconds[0] < 1.0  # stamped at publish, received a moment later
        bw = bw.splitlines()
        assert bw[0] == "Subscribed to [/verbs_pose]"
        assert re.fullmatch(r"\d+\.\d\d KB/s from \d+ messages", bw[1]), bw  # 20 x 84 B/s
        assert re.fullmatch(r"\tMessage size mean: 0\.\d\d KB min: 0\.\d\d KB max: 0\.\d\d KB",
                            bw[2]), bw
    finally:
        pub.terminate()
        pub.wait(10)
