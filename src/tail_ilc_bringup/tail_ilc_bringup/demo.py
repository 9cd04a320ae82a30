"""``ros2 run tail_ilc_bringup demo [--preset default|paper] [--sim-params FILE]``
(``make demo``): the paper's simulation study through the ROS graph, end to end, with a
report.

Starts trajectory_server, the sims (on the plant of ``--sim-params``, a ROS params file
for mmpa_sim; default mmpa_model's config/mmpa.yaml), the feedforward server and the
recorder with ``ros2 run`` in a ROS domain of its own; builds the expert datasets with
``build_dataset`` (train and test on x and y, and the evaluation sets off the grid and
of other durations), recorded as bags; trains every student of both axes with ``train``
from those bags; evaluates every applied policy and the server's default against the
ILC re-learned on each trajectory, through the sim; writes ``reports/<run>/report.md``.
Every process it started is stopped at the end, also on Ctrl-C or when a step fails."""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
import yaml

from ilc_expert.dataset import dataset_ids, load_expert_dataset
from mmpa_model.parameters import load_parameters, write_parameters
from tail_ilc_bringup.evaluate import Evaluation, GraphEvaluator
from tail_ilc_bringup.report import StudyResults, write_report
from tail_ilc_common.conversions import to_float64_array
from tail_ilc_common.node_process import NodeProcess, use_private_domain
from tail_ilc_common.params import package_config
from tail_ilc_common.run_bag import BAGS_VAR
from tail_ilc_common.service_call import call_service
from tail_ilc_msgs.msg import MotionProfile
from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward

OUT_OF_CLASS = [(0.2, 0.3, 7.5, 250.0, 2e4, 1.0), (0.05, 0.1, 2.0, 100.0, 1e4, 0.1),
                (0.4, 0.6, 15.0, 800.0, 8e4, 0.1), (0.02, 0.05, 1.0, 40.0, 2e3, 0.5)]


@dataclass(frozen=True)
class DatasetSpec:
    """An expert dataset the study builds: a set of the class on an axis."""

    key: str        # train, test, random, durations, train-y, test-y
    set: str
    axis: str
    selection: list  # build_dataset arguments that pick the members

    @classmethod
    def all(cls, preset: dict) -> list[DatasetSpec]:
        out = []
        for axis in preset["axes"]:
            suffix = "" if axis == "x" else f"-{axis}"
            out += [cls(f"train{suffix}", "train", axis, ["--stride", str(preset["train_stride"])]),
                    cls(f"test{suffix}", "test", axis, ["--count", str(preset["test_count"])])]
        out += [cls("random", "random", "x", ["--count", str(preset["random_count"])]),
                cls("durations", "durations", "x", ["--count", str(preset["durations_count"])])]
        return out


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


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_bringup demo", description=__doc__)
    p.add_argument("--preset", default="default", help="default | paper | smoke "
                   "(config/demo.yaml)")
    p.add_argument("--sim-params", default=None, help="the plant: a ROS params file for "
                   "mmpa_sim (what it sets overrides mmpa_model's config/mmpa.yaml)")
    p.add_argument("--run", default=None, help="run name (default demo-<UTC time>)")
    return p.parse_args(argv)


def plant_file(user_file: str | None, run_dir: Path) -> tuple[Path, str]:
    """The plant as one params file for every node of the run (``/**``), and a line that
    names it for the report."""
    params = load_parameters(user_file)
    path = write_parameters(params, run_dir / "plant.yaml")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    return path, (f"plant: {user_file or 'mmpa_model config/mmpa.yaml'} ({path}, sha256 "
                  f"{digest}): mass {params.mass} kg, mass_error {params.mass_error}, "
                  f"commutation eps {params.commutation_eps} pitch {params.magnet_pitch} m, "
                  f"modes {list(params.mode_frequencies)} Hz, damping {params.damping[0]} "
                  "N s/m in x")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv if argv is not None else sys.argv[1:])
    presets = yaml.safe_load(package_config("tail_ilc_bringup", "demo.yaml").read_text())
    timeouts = presets.pop("timeouts")
    if args.preset not in presets:
        print(f"demo: --preset {args.preset!r}: choose from {', '.join(presets)}",
              file=sys.stderr)
        return 2
    preset = presets[args.preset]
    run = args.run or time.strftime("demo-%Y%m%dT%H%M%SZ", time.gmtime())
    run_dir = Path("reports") / run
    (run_dir / "logs").mkdir(parents=True, exist_ok=True)
    try:
        plant, plant_note = plant_file(args.sim_params, run_dir)
    except (OSError, ValueError) as exc:
        print(f"demo: --sim-params: {exc}", file=sys.stderr)
        return 2
    domain, lock = use_private_domain(200, 250)
    study = Study(run, run_dir, Path(os.environ.get(BAGS_VAR) or "bags") / run, preset,
                  args.preset, plant, plant_note, Graph(run_dir / "logs"), timeouts)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("tail_ilc_demo", context=context)
    try:
        say(f"run {run}, preset {args.preset}: {preset}; ROS_DOMAIN_ID {domain}")
        path = study.run(node)
        say(f"wrote {path} in {study.minutes():.1f} min")
        return 0
    except KeyboardInterrupt:
        say("interrupted; stopping every process")
        return 130
    except (RuntimeError, OSError, ValueError, TimeoutError, KeyError) as exc:
        say(f"failed: {exc}")
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        study.graph.stop()
        lock.close()


@dataclass
class Study:
    name: str
    run_dir: Path
    bag_dir: Path
    preset: dict
    preset_name: str
    plant: Path
    plant_note: str
    graph: Graph
    timeouts: dict[str, float]   # config/demo.yaml: service, node_start, subscriber [s]

    def __post_init__(self) -> None:
        self.t0 = time.monotonic()
        self.data_dir = self.run_dir / "datasets"
        self.model_dir = self.run_dir / "model"
        self.specs = DatasetSpec.all(self.preset)

    def minutes(self) -> float:
        return (time.monotonic() - self.t0) / 60

    def run(self, node) -> Path:
        self.start_graph()
        say("1/4 expert datasets (frequency-domain ILC on the sims)")
        data = self.build_datasets()
        say("2/4 training every student of each axis, from the recorded bags")
        self.train()
        say("3/4 evaluating every policy through the graph")
        self.graph.start("tail_ilc_ff", "server", "--ros-args", "-p",
                         f"model:={self.model_dir}", "-p",
                         f"record_dir:={self.bag_dir / 'tail_ilc_ff'}")
        ff = node.create_client(GetFeedforward, "tail_ilc_ff/get_feedforward")
        if not ff.wait_for_service(timeout_sec=self.timeouts["node_start"]):
            raise RuntimeError("the feedforward server did not come up within "
                               f"{self.timeouts['node_start']} s")
        wait_for_subscriber(node, "/tail_ilc_ff/served", self.timeouts["subscriber"])
        evaluator = GraphEvaluator(node, timeout=self.timeouts["service"])
        evaluations = self.evaluate(evaluator, data)
        floor = noise_floor(evaluator, evaluations["test"].ids[0])
        outside = out_of_class_novelty(node, ff, self.timeouts["service"])
        say("4/4 report")
        notes = [f"preset `{self.preset_name}`: {describe(self.preset)}", self.plant_note,
                 "expert datasets: " + ", ".join(f"{k} {len(d.records)}"
                                                 for k, d in data.items())
                 + f" trajectories ({self.data_dir})", f"model: {self.model_dir}",
                 f"recorded bags: {self.bag_dir}/ (expert-<dataset>, tail_ilc_ff, graph)",
                 f"noise floor: {floor * 1e9:.2f} nm",
                 f"wall time: {self.minutes():.1f} min"]
        return write_report(self.run_dir, self.model_dir, StudyResults(
            evaluations, [r.peak_history for r in data["train"].records], floor, outside,
            notes, float(load_parameters(self.plant).sample_time)))

    def start_graph(self) -> None:
        self.graph.start("tail_ilc_bringup", "record", "-o", str(self.bag_dir / "graph"),
                         "/tail_ilc_ff/served", "/rosout")
        self.graph.start("trajectory_server", "server", "--ros-args", "-p",
                         "publish_setpoints:=false")
        self.sims = ["mmpa_sim"] + [f"mmpa_sim_{i + 1}" for i in range(1, self.preset["sims"])]
        for sim in self.sims:
            self.graph.start("mmpa_sim", "sim", "--ros-args", "-r", f"__node:={sim}",
                             "--params-file", str(self.plant))

    def build_datasets(self) -> dict:
        """Every dataset of the study, through build_dataset; read back from its bag and
        checked against the builder's directory."""
        data = {}
        for spec in self.specs:
            step(["ros2", "run", "ilc_expert", "build_dataset", "--set", spec.set, "--axis",
                  spec.axis, *spec.selection, "--output", str(self.data_dir / spec.key),
                  "--record", str(self.bag_dir / f"expert-{spec.key}"), "--sims",
                  ",".join(self.sims), "--no-progress", "--ros-args", "-p",
                  f"mmpa_config:={self.plant}"])
            data[spec.key] = same_dataset(self.data_dir / spec.key,
                                          self.bag_dir / f"expert-{spec.key}")
        return data

    def train(self) -> None:
        cmd = ["ros2", "run", "tail_ilc_ff", "train", "--output", str(self.model_dir),
               "--epochs", str(self.preset["tail_epochs"]), "--nn-epochs",
               str(self.preset["nn_epochs"]), "--sim-params", str(self.plant), "--no-progress"]
        for spec in self.specs:
            if spec.set in ("train", "test"):
                flag = "--dataset" if spec.set == "train" else "--test-dataset"
                cmd += [flag, str(self.bag_dir / f"expert-{spec.key}")]
        step(cmd)

    def evaluate(self, ev: GraphEvaluator, data: dict) -> dict[str, Evaluation]:
        """Each evaluation set (and training trajectories for Table II's figure) with the
        applied policies of its axis's model, the default and the re-learned ILC."""
        index = json.loads((self.model_dir / "models.json").read_text())
        policies = {axis: applied_policies(self.model_dir / axis) for axis in index["axes"]}
        done = [0]

        def progress(traj_id):
            done[0] += 1
            if done[0] % 20 == 0:
                print(f"  evaluated {done[0]} trajectories", flush=True)

        n_train = self.preset["evaluate_train"]
        train_ids = data["train"].ids[:: max(1, len(data["train"].ids) // n_train)][:n_train]
        plan = {"train": ("train", "x", train_ids)}
        for spec in self.specs:
            if spec.set != "train":
                plan[spec.key] = (spec.set, spec.axis, data[spec.key].ids)
        out = {}
        for key, (set_name, axis, ids) in plan.items():
            out[key] = ev.run(set_name, ids, policies[axis], data[key], {ids[0]}, Evaluation(),
                              axis, progress)
        return out


def applied_policies(model_dir: Path) -> list[str]:
    """mass and mass+<student> (correction mode) as the model.json of an axis lists them."""
    config = json.loads((model_dir / "model.json").read_text())["config"]
    students = config["students"]
    return ["mass", *(f"mass+{s}" for s in students)] if config["mode"] == "correction" \
        else ["mass", *students]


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
    return (f"axes {', '.join(preset['axes'])}; every {preset['train_stride']}th training "
            f"trajectory, {preset['test_count']} test, {preset['random_count']} off the grid, "
            f"{preset['durations_count']} of other durations; TAIL-ILC "
            f"{preset['tail_epochs']} epochs (paper 5000), NN-ILC {preset['nn_epochs']} "
            f"epochs, {preset['sims']} sims")


def noise_floor(ev: GraphEvaluator, traj_id: str) -> float:
    """Peak error in the scanning window of a stage held at rest (noise alone)."""
    ref = ev.trajectory("test", ev.set_ids("test").index(traj_id))
    ref.position = to_float64_array(np.zeros(len(ref.position)))
    peaks = [ev.trial(ref, np.zeros(len(ref.position)), "none", ev.seed("rest", i))[0]
             for i in range(5)]
    return float(np.mean(peaks))


def out_of_class_novelty(node, ff_client, timeout: float) -> dict[str, float]:
    """The novelty the server gives requests outside the class (the report's figure)."""
    gen = node.create_client(GenerateTrajectory, "trajectory_server/generate")
    out = {}
    for p, v, a, j, d, start in OUT_OF_CLASS:
        res = call_service(node, gen, GenerateTrajectory.Request(profile=MotionProfile(
            displacement=p, max_velocity=v, max_acceleration=a, max_jerk=j, max_snap=d),
            start_time=start, duration=2.5), timeout)
        if not res.success:
            continue
        ans = call_service(node, ff_client, GetFeedforward.Request(reference=res.trajectory,
                                                                   policy="mass"), timeout)
        out[f"p={p} v={v} a={a} start={start}"] = ans.novelty
    return out


if __name__ == "__main__":
    raise SystemExit(main())
