"""What the ros2-verb test modules share: the ``ros2`` command with the session's spin
time, and the graph they run against (trajectory_server, a sim and the expert, one per
module: each module's tests run on one xdist worker)."""
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor

PROFILE = "{profile: {displacement: 0.1, max_velocity: 0.2, max_acceleration: 5.0, " \
    "max_jerk: 200.0, max_snap: 20000.0}}"
SPIN = ("--spin-time", "4")  # discovery under the load of a test session


def ros2(*args, timeout=60, check=True):
    if args[0] in ("node", "topic", "service", "action", "param") and args[1] in (
            "list", "info") and SPIN[0] not in args:
        args = (*args, *SPIN)
    res = subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=timeout)
    if check:
        assert res.returncode == 0, (args, res.stdout[-2000:], res.stderr[-2000:])
    return res


def ros2_all(*calls: tuple, workers: int = 4) -> list[subprocess.CompletedProcess]:
    """Independent read-only ``ros2`` calls at once, their results in the order given
    (each spends seconds in discovery, which they can spend side by side). A call is the
    argument tuple of ``ros2``; a dict at its end holds the keyword arguments."""
    def one(call: tuple):
        kwargs = call[-1] if isinstance(call[-1], dict) else {}
        return ros2(*(call[:-1] if kwargs else call), **kwargs)
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(one, calls))


def running_graph(tmp_path_factory):
    """trajectory_server, a sim and the expert, started with ros2 run, up and serving
    (a module fixture: the verbs are read-mostly; each test stops what it starts)."""
    from tail_ilc_common.node_process import NodeProcess
    logs = tmp_path_factory.mktemp("verbs")
    procs = [NodeProcess("trajectory_server", "server", [], logs / "ts.log"),
             NodeProcess("mmpa_sim", "sim", [], logs / "sim.log"),
             NodeProcess("ilc_expert", "expert", [], logs / "expert.log")]
    serving = {"/trajectory_server/generate", "/mmpa_sim/run_trial",
               "/ilc_expert/get_parameters"}  # each node's, so each is discovered
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not serving <= set(
            ros2("service", "list", "--spin-time", "1").stdout.split()):
        continue
    yield procs
    codes = [p.stop() for p in procs]
    assert codes == [0, 0, 0], [p.output()[-1000:] for p in procs]


def still_reference(samples: int, ident: str = "still") -> dict:
    return {"id": ident, "axis": "x", "sample_time": 0.00012,
            **{k: [0.0] * samples for k in ("position", "velocity", "acceleration", "jerk",
                                             "snap")},
            "constant_velocity_start": 0.0, "constant_velocity_end": samples * 0.00012 / 2}
