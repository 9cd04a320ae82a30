"""The minimal ``ros2`` front end: resolution as ros2run, clear errors, signal forwarding."""
import os
import shutil
import signal
import subprocess
import time

import pytest
from ros_testing import processes_with_token

pytestmark = pytest.mark.graph


def ros2(*args, timeout=30):
    return subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=timeout)


def test_front_end_is_on_path_and_says_what_it_is():
    path = shutil.which("ros2")
    assert path and path.endswith("install/tail_ilc_cli/bin/ros2")  # the package's script
    out = ros2("--help")
    assert out.returncode == 0 and "NOT ros2cli" in out.stdout and "run" in out.stdout
    out = ros2("doctor")
    assert out.returncode == 2 and "not available in this front end" in out.stderr
    out = ros2("launch", "tail_ilc_bringup", "testbed.launch.py")
    assert out.returncode == 1 and "file 'testbed.launch.py' was not found" in out.stderr


def test_help_lists_every_verb_and_pkg_is_ros2pkg():
    """`ros2 --help` names every sub-verb the parsers take (bw, delay, describe, ...);
    `ros2 pkg` has ros2pkg's verbs, flags, outputs and errors (stderr, exit 1)."""
    from tail_ilc_cli.front_end import _sub_verbs
    from tail_ilc_cli.verbs import parser
    text = ros2("--help").stdout
    for verb, subs in _sub_verbs(parser()).items():
        assert f"  ros2 {verb} {'|'.join(subs)} ..." in text, verb
    assert "  ros2 pkg executables|list|prefix|xml ..." in text
    assert "service find|info|list|type|call" in text and "|bw|delay|" in text
    helped = ros2("pkg", "executables", "--help")
    assert helped.returncode == 0 and helped.stdout.startswith(
        "usage: ros2 pkg executables [-h] [--full-path] [package_name]")
    full = ros2("pkg", "executables", "mmpa_sim", "--full-path").stdout.split()
    short = ros2("pkg", "executables", "mmpa_sim").stdout.splitlines()
    assert [f"mmpa_sim {os.path.basename(p)}" for p in full] == short and "mmpa_sim sim" in short
    assert all(p.startswith("/") and os.access(p, os.X_OK) for p in full)
    prefix, share = ros2("pkg", "prefix", "mmpa_sim"), ros2("pkg", "prefix", "mmpa_sim",
                                                              "--share")
    assert share.stdout == os.path.join(prefix.stdout.strip(), "share", "mmpa_sim") + "\n"
    assert "mmpa_sim" in ros2("pkg", "list").stdout.splitlines()
    assert ros2("pkg", "xml", "mmpa_sim", "-t", "name").stdout == "mmpa_sim\n"
    assert ros2("pkg", "xml", "mmpa_sim").stdout.startswith("<package")
    for args, message in ((("executables", "nope"), "Package 'nope' not found"),
                          (("prefix", "nope"), "Package not found"),
                          (("xml", "mmpa_sim", "-t", "nosuchtag"), "XML tag not found")):
        out = ros2("pkg", *args)
        assert out.returncode == 1 and out.stderr.strip() == message, (args, out.stderr)


def test_interface_proto_prints_a_default_message_as_ros2cli():
    assert ros2("interface", "proto", "geometry_msgs/msg/Point").stdout == \
        '"x: 0.0\ny: 0.0\nz: 0.0\n"\n'
    goal = ros2("interface", "proto", "tail_ilc_msgs/action/LearnFeedforward",
                "--no-quotes").stdout
    assert goal.startswith("references: []\n") and goal.endswith("\n\n")
    request = ros2("interface", "proto", "tail_ilc_msgs/srv/GenerateTrajectory").stdout
    assert request.startswith('"profile:\n  displacement: 0.0\n')


def test_unknown_package_and_executable_are_clear_errors():
    out = ros2("run", "nope", "nope")
    assert out.returncode == 1 and "Package 'nope' not found" in out.stderr
    out = ros2("run", "trajectory_server", "nope")
    assert out.returncode == 1
    assert "No executable found: 'nope'" in out.stderr and "server" in out.stderr


def test_resolution_matches_ros2run(tmp_path):
    # A prefix of our own: the ament index marker plus lib/PKG/EXE, a dot folder that
    # must be skipped, and a non-executable file of the same name elsewhere.
    prefix = tmp_path / "prefix"
    (prefix / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (prefix / "share/ament_index/resource_index/packages/fakepkg").touch()
    exe = prefix / "lib/fakepkg/sub/hello"
    exe.parent.mkdir(parents=True)
    exe.write_text("#!/bin/sh\necho hello \"$@\"\n")
    exe.chmod(0o755)
    hidden = prefix / "lib/fakepkg/.hidden/hello"
    hidden.parent.mkdir(parents=True)
    hidden.write_text("#!/bin/sh\necho hidden\n")
    hidden.chmod(0o755)
    env = {**os.environ, "AMENT_PREFIX_PATH": f"{prefix}:{os.environ['AMENT_PREFIX_PATH']}"}
    out = subprocess.run(["ros2", "run", "fakepkg", "hello", "--ros-args", "-p", "a:=1"],
                         capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 0 and out.stdout.strip() == "hello --ros-args -p a:=1"
    twin = prefix / "lib/fakepkg/hello"
    twin.write_text("#!/bin/sh\necho twin\n")
    twin.chmod(0o755)
    out = subprocess.run(["ros2", "run", "fakepkg", "hello"], capture_output=True, text=True,
                         env=env, timeout=30)
    assert out.returncode == 1 and "Multiple executables found" in out.stderr


def test_sigterm_and_sigint_reach_the_node(ros2_run, ros_domain_id):
    for sig in (signal.SIGTERM, signal.SIGINT):
        proc = ros2_run("trajectory_server", "server")
        deadline = time.monotonic() + 20
        while "serving" not in proc.output() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert "serving" in proc.output(), proc.output()
        token = os.environ["TAIL_ILC_TEST_TOKEN"]
        assert len(processes_with_token(token)) >= 2  # the front end and the node
        assert proc.stop(sig) == 0, proc.output()


def test_flow_style_keeps_messages_in_block_style_as_ros2cli():
    """rosidl_runtime_py's message_to_yaml with flow_style: a message's mappings stay in
    block style, the arrays go inline (and what is inside an inline array with them)."""
    from tail_ilc_cli.message_yaml import message_to_yaml
    from tail_ilc_common.conversions import to_float64_array
    from tail_ilc_msgs.msg import AxisResult, FeedforwardSignal, TrialResult
    signal_yaml = message_to_yaml(FeedforwardSignal(trajectory_id="t", axis="x",
                                                    force=to_float64_array([1.0, 2.0])),
                                  flow_style=True)
    assert signal_yaml.startswith("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n"
                                  "  frame_id: ''\ntrajectory_id: t\naxis: x\n")
    assert "\nforce: [1.0, 2.0]\n" in signal_yaml
    trial = message_to_yaml(TrialResult(axes=[AxisResult(axis="y")]), flow_style=True)
    assert "\naxes: [{axis: y, error: [], " in trial
    block = message_to_yaml(FeedforwardSignal(force=to_float64_array([1.0])))
    assert "\nforce:\n- 1.0\n" in block
