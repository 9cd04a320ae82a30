"""Shared fixtures: an isolated ROS domain per test session, rclpy contexts, and nodes
started with ``ros2 run`` that are stopped (and checked for leftovers) afterwards."""
from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import time
import uuid
from collections import defaultdict
from pathlib import Path

import pytest
import rclpy
from ros_testing import TOKEN_VAR, new_context, processes_with_token

from tail_ilc_common.node_process import NodeProcess, use_private_domain

ROOT = Path(__file__).resolve().parents[1]
GRAPH_FIXTURES = {"ros_context", "ros_node", "ros2_run"}
SLOW_FIXTURES = {"small_datasets", "small_model"}  # an ILC-built dataset, a trained model
SLOW_SECONDS = 20.0   # a test that took longer (setup + call + teardown) is ``slow``
DURATIONS = Path(__file__).with_name("durations.json")   # what the last runs measured


# Files that take a minute or more (the run's "slowest 10 test files"), longest first:
# pytest-xdist hands out files in collection order, and a long file started last keeps
# one worker busy while the others are done. Only the schedule depends on this list.
LONGEST_FIRST = ("test_ros2_param_verbs.py", "test_in_service_core.py", "test_demo.py",
                 "test_in_service.py", "test_ilc_expert_node.py", "test_ros2_verbs.py",
                 "test_network_split.py", "test_expert_bags.py", "test_tail_ilc_server.py",
                 "test_mmpa_node.py")


MARKERS = (
    "core: no ROS graph, no node processes (numpy, torch, files); `make test-fast`",
    "graph: real nodes talking over DDS (given to every test that asks for a ROS fixture)",
    "slow: over 20 s in the last run that measured it (tests/durations.json), or it needs "
    "the session's datasets or model; `make test-fast` leaves them out",
)


def pytest_configure(config):
    """The markers and warning filters, here and not in one ini file: `make test` reads
    pyproject.toml, `colcon test` each package's setup.cfg (its files of this suite)."""
    for marker in MARKERS:
        config.addinivalue_line("markers", marker)
    config.addinivalue_line("filterwarnings",
                            "ignore:module .sre_.* is deprecated:DeprecationWarning")


def pytest_collection_modifyitems(items):
    """Every test is ``graph`` (real nodes, DDS: it asks for a ROS fixture or is marked)
    or ``core`` (numpy, torch, files; no ROS graph). ``slow``: it needs the session's
    datasets or model, or is marked in place. The longest files go first."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest
    measured = _durations()                                           # keep their order
    for item in items:
        if SLOW_FIXTURES & set(item.fixturenames) or measured.get(item.nodeid,
                                                                   0.0) > SLOW_SECONDS:
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker("graph") is None and GRAPH_FIXTURES & set(
                item.fixturenames):
            item.add_marker(pytest.mark.graph)
        if item.get_closest_marker("graph") is None:
            item.add_marker(pytest.mark.core)


FILE_SECONDS: dict[str, float] = defaultdict(float)  # test file: setup + call + teardown
FILE_CPU: dict[str, float] = defaultdict(float)  # its CPU seconds, with waited-for children


def _cpu_seconds() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _measure_cpu(item, when: str):
    start = _cpu_seconds()
    yield
    item.user_properties.append((f"cpu_{when}", _cpu_seconds() - start))  # to the report


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    yield from _measure_cpu(item, "setup")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    yield from _measure_cpu(item, "call")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item):
    yield from _measure_cpu(item, "teardown")


def _durations() -> dict[str, float]:
    try:
        return json.loads(DURATIONS.read_text())
    except (OSError, ValueError):
        return {}


TEST_SECONDS: dict[str, float] = defaultdict(float)  # test id: setup + call + teardown


def pytest_runtest_logreport(report):
    path = report.nodeid.split("::")[0] or report.location[0]  # '' outside the rootdir
    TEST_SECONDS[report.nodeid] += report.duration
    FILE_SECONDS[path] += report.duration
    FILE_CPU[path] += dict(report.user_properties).get(f"cpu_{report.when}", 0.0)


def pytest_terminal_summary(terminalreporter):
    """The 10 slowest test files (with xdist: a file runs on one worker, so the run
    lasts at least its slowest file), with the CPU time they took (of the tests' process
    and the processes it started and waited for): a file far below its wall time waits,
    one near it computes."""
    terminalreporter.write_sep("=", "slowest 10 test files (setup + call + teardown)")
    terminalreporter.write_line(f"{'wall':>9} {'CPU':>8}  file")
    for path, seconds in sorted(FILE_SECONDS.items(), key=lambda kv: -kv[1])[:10]:
        terminalreporter.write_line(f"{seconds:8.1f}s {FILE_CPU[path]:7.1f}s  {path}")
    terminalreporter.write_line(f"{sum(FILE_SECONDS.values()):8.1f}s "
                                f"{sum(FILE_CPU.values()):7.1f}s  all files")
    config = terminalreporter.config
    if hasattr(config, "workerinput") or not TEST_SECONDS:
        return   # an xdist worker: the controller has every report
    if config.option.markexpr or config.option.keyword or [
            Path(a).name for a in config.args] != ["tests"]:
        return   # only the whole suite measures (a part of it: `make test-fast`, a file)
    before = _durations()
    after = {k: round(v, 2) for k, v in TEST_SECONDS.items()}   # what this run has
    newly = sorted(k for k, v in after.items() if v > SLOW_SECONDS
                   and before.get(k, 0.0) <= SLOW_SECONDS)
    freed = sorted(k for k, v in after.items() if v <= SLOW_SECONDS
                   and before.get(k, 0.0) > SLOW_SECONDS)
    try:
        DURATIONS.write_text(json.dumps(dict(sorted(after.items())), indent=0) + "\n")
    except OSError:
        return
    terminalreporter.write_sep("=", f"slow: over {SLOW_SECONDS:g} s, by this run's "
                               f"measurement (tests/durations.json)")
    terminalreporter.write_line(f"{sum(v > SLOW_SECONDS for v in after.values())} tests "
                                f"slow; newly slow: {', '.join(newly) or 'none'}; no longer: "
                                f"{', '.join(freed) or 'none'}")


@pytest.fixture(scope="session", autouse=True)
def ros_domain_id(tmp_path_factory):
    """This session's own ROS_DOMAIN_ID (inherited by every node it starts) and a token
    that marks its processes; at the end no process carrying the token may be left.
    Bags the nodes record by default go to a session directory, not the repo's bags/."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    domain, lock = use_private_domain()
    token = uuid.uuid4().hex
    os.environ["TAIL_ILC_BAGS"] = str(tmp_path_factory.mktemp("bags"))
    os.environ["TAIL_ILC_CACHE"] = str(tmp_path_factory.mktemp("cache"))  # drawn classes
    os.environ[TOKEN_VAR] = token
    yield domain
    leftovers = processes_with_token(token)
    for pid in leftovers:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    lock.close()
    assert not leftovers, f"processes left behind by the tests: {leftovers}"


@pytest.fixture(scope="session")
def ros_context(ros_domain_id):
    """An rclpy context in the session's domain."""
    context = new_context(ros_domain_id)
    yield context
    rclpy.try_shutdown(context=context)


@pytest.fixture
def ros_node(ros_context, request):
    """A fresh rclpy node for one test (destroyed afterwards)."""
    name = "test_" + "".join(c if c.isalnum() else "_" for c in request.node.name)[:50]
    node = rclpy.create_node(name, context=ros_context)
    yield node
    node.destroy_node()


@pytest.fixture
def ros2_run(tmp_path):
    """Factory: ``ros2_run(pkg, exe, *args)`` starts a node with ``ros2 run``; every node
    still running at the end of the test is stopped with SIGINT and must exit 0."""
    started: list[NodeProcess] = []

    def start(package: str, executable: str, *args: str, env: dict | None = None) -> NodeProcess:
        log = tmp_path / f"{package}_{executable}_{len(started)}.log"
        proc = NodeProcess(package, executable, list(args), log, env)
        started.append(proc)
        return proc

    yield start
    failures = []
    for proc in started:
        if proc.alive():
            try:
                code = proc.stop()
            except TimeoutError as exc:
                failures.append(str(exc))
                continue
            if code != 0:
                failures.append(f"{proc.cmd} exited {code}:\n{proc.output()}")
    time.sleep(0.1)
    assert not failures, "\n".join(failures)


def shared(tmp_path_factory, worker_id: str, name: str, build):
    """``build(directory)`` once per test run: with pytest-xdist the workers of a run
    share it (the first builds it under a lock, the others wait and reuse it)."""
    if worker_id == "master":           # one process: nothing to share
        out = tmp_path_factory.mktemp(name)
        build(out)
        return out
    root = tmp_path_factory.getbasetemp().parent   # this run's, common to its workers
    out, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(out, ignore_errors=True)
            out.mkdir()
            build(out)
            done.touch()
    return out


@pytest.fixture(scope="session")
def small_datasets(tmp_path_factory, worker_id):
    """(train, test) expert datasets of planar tasks (see small_class.py)."""
    from small_class import build_planar
    root = shared(tmp_path_factory, worker_id, "expert", build_planar)
    return root / "train", root / "test"


@pytest.fixture(scope="session")
def small_model(small_datasets, tmp_path_factory, worker_id):
    """A model of axes x and y trained on the small planar datasets with few epochs, its
    directory."""
    from tail_ilc_ff.training.train_cli import main as train_main

    def train(out):
        code = train_main(["--dataset", str(small_datasets[0]), "--test-dataset",
                           str(small_datasets[1]), "--output", str(out / "small"),
                           "--epochs", "300", "--nn-epochs", "4", "--set", "nn_planar.epochs=4",
                           "--set", "seq_ilc.epochs=3", "--set", "field_net.epochs=2",
                           "--no-progress"])
        assert code == 0
    return shared(tmp_path_factory, worker_id, "models", train) / "small"
