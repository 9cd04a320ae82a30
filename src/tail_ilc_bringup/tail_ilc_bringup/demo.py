"""``ros2 run tail_ilc_bringup demo [--preset default|paper]`` (``make demo``): the
paper's simulation study through the ROS graph, end to end, with a report.

Starts trajectory_server, the sims, the feedforward server and the recorder with
``ros2 run`` in a ROS domain of its own; builds the expert datasets (train, test) with
``build_dataset``, recorded as bags; trains TAIL-ILC, its variants and NN-ILC with
``train`` from those bags; evaluates
every policy on train and test trajectories through the sim; writes
``reports/<run>/report.md``. Every process it started is stopped at the end, also on
Ctrl-C or when a step fails."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
import yaml

from tail_ilc_bringup.evaluate import Evaluation, GraphEvaluator
from tail_ilc_bringup.report import write_report
from tail_ilc_common.conversions import to_float64_array
from tail_ilc_common.dataset import dataset_ids, load_expert_dataset
from tail_ilc_common.node_process import NodeProcess, claim_domain_id
from tail_ilc_common.params import package_config
from tail_ilc_common.run_bag import BAGS_VAR
from tail_ilc_common.service_call import call_service
from tail_ilc_msgs.msg import MotionProfile
from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward, GetTrajectorySet

POLICIES = ["mass", "tail_ilc", "tail_ilc_lin", "lti_ilc", "nn_ilc", "mass+tail_ilc",
            "mass+tail_ilc_lin", "mass+lti_ilc", "mass+nn_ilc"]
OUT_OF_CLASS = [(0.2, 0.3, 7.5, 250.0, 2e4, 1.0), (0.05, 0.1, 2.0, 100.0, 1e4, 0.1),
                (0.4, 0.6, 15.0, 800.0, 8e4, 0.1), (0.02, 0.05, 1.0, 40.0, 2e3, 0.5)]


def say(msg: str) -> None:
    print(f"\n[demo {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def step(cmd: list[str]) -> None:
    """A step as a child process whose output shows on the terminal."""
    print("$ " + " ".join(cmd), flush=True)
    res = subprocess.run(cmd)
    if res.returncode != 0:
        raise RuntimeError(f"step failed ({res.returncode}): {' '.join(cmd)}")


class Graph:
    def __init__(self, logs: Path):
        self.logs, self.nodes = logs, []

    def start(self, package: str, exe: str, *args: str) -> NodeProcess:
        name = f"{package}_{exe}_{len(self.nodes)}"
        node = NodeProcess(package, exe, list(args), self.logs / f"{name}.log")
        self.nodes.append(node)
        return node

    def stop(self) -> None:
        for node in reversed(self.nodes):
            try:
                node.stop()
            except TimeoutError as exc:
                print(f"[demo] {exc}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_bringup demo", description=__doc__)
    p.add_argument("--preset", default="default", help="default | paper (config/demo.yaml)")
    p.add_argument("--run", default=None, help="run name (default demo-<UTC time>)")
    args = p.parse_args(argv if argv is not None else sys.argv[1:])
    presets = yaml.safe_load(package_config("tail_ilc_bringup", "demo.yaml").read_text())
    if args.preset not in presets:
        p.error(f"--preset {args.preset!r}: choose from {', '.join(presets)}")
    preset = presets[args.preset]
    run = args.run or time.strftime("demo-%Y%m%dT%H%M%SZ", time.gmtime())
    run_dir = Path("reports") / run
    data_dir = run_dir / "datasets"
    bag_dir = Path(os.environ.get(BAGS_VAR) or "bags") / run
    (run_dir / "logs").mkdir(parents=True, exist_ok=True)
    domain, lock = claim_domain_id(200, 250)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    t0 = time.monotonic()
    graph = Graph(run_dir / "logs")
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("tail_ilc_demo", context=context)
    try:
        say(f"run {run}, preset {args.preset}: {preset}; ROS_DOMAIN_ID {domain}")
        graph.start("tail_ilc_bringup", "record", "-o", str(bag_dir / "graph"),
                    "/tail_ilc_ff/served", "/rosout")
        graph.start("trajectory_server", "server", "--ros-args", "-p",
                    "publish_setpoints:=false")
        sims = ["mmpa_sim"] + [f"mmpa_sim_{i + 1}" for i in range(1, preset["sims"])]
        for sim in sims:
            graph.start("mmpa_sim", "sim", "--ros-args", "-r", f"__node:={sim}")
        say("1/4 expert datasets (frequency-domain ILC on the sims)")
        common = ["--sims", ",".join(sims), "--no-progress"]
        step(["ros2", "run", "ilc_expert", "build_dataset", "--set", "train", "--stride",
              str(preset["train_stride"]), "--output", str(data_dir / "train"),
              "--record", str(bag_dir / "expert-train"), *common])
        step(["ros2", "run", "ilc_expert", "build_dataset", "--set", "test", "--count",
              str(preset["test_count"]), "--output", str(data_dir / "test"),
              "--record", str(bag_dir / "expert-test"), *common])
        train, test = (same_dataset(data_dir / s, bag_dir / f"expert-{s}")
                       for s in ("train", "test"))
        say("2/4 training TAIL-ILC, its variants and NN-ILC, from the recorded bags")
        model_dir = run_dir / "model"
        step(["ros2", "run", "tail_ilc_ff", "train", "--dataset", str(bag_dir / "expert-train"),
              "--test-dataset", str(bag_dir / "expert-test"), "--output", str(model_dir),
              "--epochs", str(preset["tail_epochs"]), "--nn-epochs", str(preset["nn_epochs"]),
              "--no-progress"])
        say("3/4 evaluating every policy through the graph")
        graph.start("tail_ilc_ff", "server", "--ros-args", "-p", f"model:={model_dir}",
                    "-p", f"record_dir:={bag_dir / 'tail_ilc_ff'}")
        ff = node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
        if not ff.wait_for_service(timeout_sec=60):
            raise RuntimeError("the feedforward server did not come up")
        wait_for_subscriber(node, "/tail_ilc_ff/served", 10.0)  # the recorder
        ev = GraphEvaluator(node)
        sets = call_service(node, node.create_client(GetTrajectorySet,
                                                     "/trajectory_server/get_set"),
                            GetTrajectorySet.Request(name="train"), 30)
        index = {tid: i for i, tid in enumerate(sets.ids)}
        train_ids = train.ids[:: max(1, len(train.ids) // preset["evaluate_train"])]
        train_ids = train_ids[:preset["evaluate_train"]]
        test_ids = test.ids
        keep = {train_ids[0], test_ids[0]}
        evaluation = Evaluation()
        done = [0]

        def progress(traj_id):
            done[0] += 1
            if done[0] % 10 == 0:
                print(f"  evaluated {done[0]} trajectories", flush=True)

        ev.run("train", [index[i] for i in train_ids], POLICIES, train, keep, evaluation,
               progress)
        ev.run("test", [int(i.split("-")[1]) for i in test_ids], POLICIES, test, keep,
               evaluation, progress)
        floor = noise_floor(ev, evaluation, test_ids[0])
        outside = out_of_class_novelty(node, ff)
        say("4/4 report")
        notes = [f"preset `{args.preset}`: {describe(preset)}",
                 f"expert datasets: {len(train.records)} train / {len(test.records)} test "
                 f"trajectories ({data_dir})", f"model: {model_dir}",
                 f"recorded bags: {bag_dir}/ (expert-train, expert-test, tail_ilc_ff, graph)",
                 f"noise floor: {floor * 1e9:.2f} nm",
                 f"wall time: {(time.monotonic() - t0) / 60:.1f} min"]
        path = write_report(run_dir, model_dir, evaluation, train_ids, test_ids,
                            [r.peak_history for r in train.records], floor, outside, preset,
                            notes, 120e-6)
        say(f"wrote {path} in {(time.monotonic() - t0) / 60:.1f} min")
        return 0
    except KeyboardInterrupt:
        say("interrupted; stopping every process")
        return 130
    except (RuntimeError, OSError, ValueError, TimeoutError) as exc:
        say(f"failed: {exc}")
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        graph.stop()
        lock.close()


def wait_for_subscriber(node, topic: str, timeout: float) -> None:
    """Until someone (the recorder) subscribes to ``topic``, plus time to match."""
    deadline = time.monotonic() + timeout
    while node.count_subscribers(topic) < 1 and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(0.5)


def same_dataset(directory: Path, bag: Path):
    """The dataset as recorded in the bag, checked against the builder's directory."""
    recorded, ids = load_expert_dataset(bag), dataset_ids(directory)
    if recorded.ids != ids:
        raise RuntimeError(f"{bag} holds {len(recorded.ids)} trajectories, {directory} "
                           f"{len(ids)}: the recording is incomplete")
    return recorded


def describe(preset: dict) -> str:
    return (f"every {preset['train_stride']}th training trajectory, "
            f"{preset['test_count']} test trajectories, TAIL-ILC {preset['tail_epochs']} "
            f"epochs (paper 5000), NN-ILC {preset['nn_epochs']} epochs, {preset['sims']} sims")


def noise_floor(ev: GraphEvaluator, evaluation: Evaluation, traj_id: str) -> float:
    """Peak error in the scanning window of a stage held at rest (noise alone)."""
    ref = ev.trajectory("test", int(traj_id.split("-")[1]))
    ref.position = to_float64_array(np.zeros(len(ref.position)))
    peaks = [ev.trial(ref, np.zeros(len(ref.position)), "none", ev.seed("rest", i))[0]
             for i in range(5)]
    return float(np.mean(peaks))


def out_of_class_novelty(node, ff_client) -> dict[str, float]:
    gen = node.create_client(GenerateTrajectory, "/trajectory_server/generate")
    out = {}
    for p, v, a, j, d, start in OUT_OF_CLASS:
        res = call_service(node, gen, GenerateTrajectory.Request(profile=MotionProfile(
            displacement=p, max_velocity=v, max_acceleration=a, max_jerk=j, max_snap=d),
            start_time=start), 30)
        if not res.success:
            continue
        ans = call_service(node, ff_client, GetFeedforward.Request(reference=res.trajectory,
                                                                   policy="mass"), 30)
        out[f"p={p} v={v} a={a} start={start}"] = ans.novelty
    return out


if __name__ == "__main__":
    raise SystemExit(main())
