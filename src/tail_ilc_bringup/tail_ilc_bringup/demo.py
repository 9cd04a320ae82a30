"""``ros2 run tail_ilc_bringup demo [--preset default|paper|smoke] [--sim-params FILE]``
(``make demo``): the simulation study through the ROS graph, end to end, with a report.

Starts trajectory_server (on the preset's task class), the sims (on the plant of
``--sim-params``, a ROS params file for mmpa_sim, or the preset's; default mmpa_model's
config/mmpa.yaml), the feedforward server and the recorder with ``ros2 run`` in a ROS
domain of its own; builds the preset's expert datasets with ``build_dataset`` (every
axis of a task at once), recorded as bags; trains every student of every axis with
``train`` from those bags; evaluates every applied policy and the server's default
against the ILC re-learned on each task, through the sim; writes
``reports/<run>/report.md``. Every process it started is stopped at the end, also on
Ctrl-C or when a step fails."""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
import yaml

from expert_dataset.dataset import dataset_ids, merge_datasets
from expert_dataset.loader import load_expert_dataset
from mmpa_model.parameters import load_parameters, write_parameters
from tail_ilc_bags.run_bag import BAGS_VAR
from tail_ilc_bringup.evaluate import Evaluation, GraphEvaluator
from tail_ilc_bringup.presets import DatasetSpec, DemoPreset, Timeouts, load_presets
from tail_ilc_bringup.report import StudyResults, write_report
from tail_ilc_common.conversions import to_float64_array
from tail_ilc_common.node_process import NodeProcess, use_private_domain
from tail_ilc_common.params import package_config
from tail_ilc_common.service_call import call_service, shared_service_qos, wait_for_service
from tail_ilc_core.trajectory import DERIVATIVES
from tail_ilc_msgs.msg import MotionProfile
from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward
from trajectory_server.trajectory_class import class_file

OUT_OF_CLASS = {  # label -> per axis (axis, start [m], displacement [m], v, a, j, snap)
    "reversed 0.2 m in x": [("x", 0.1, -0.2, 0.3, 7.5, 375.0, 3.5e4)],
    "diagonal 0.2 m, x and y at 0.3 m/s": [("x", 0.0, 0.2, 0.3, 7.5, 375.0, 3.5e4),
                                             ("y", 0.0, 0.2, 0.3, 7.5, 375.0, 3.5e4)],
    "fast: 0.4 m in y at 1.5 m/s, 30 m/s^2": [("y", -0.2, 0.4, 1.5, 30.0, 3000.0, 3e5)],
    "small: 0.01 m in x at 0.05 m/s": [("x", 0.0, 0.01, 0.05, 1.0, 40.0, 2e3)],
}


def say(msg: str) -> None:
    print(f"\n[demo {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def step(cmd: list[str], graph: Graph | None = None) -> None:
    """A step as a child process whose output shows on the terminal; a process of
    ``graph`` that dies meanwhile is said at once (the step may wait for it a while)."""
    print("$ " + " ".join(cmd), flush=True)
    child, said = subprocess.Popen(cmd), set()
    while child.poll() is None:
        try:
            child.wait(1.0)
        except subprocess.TimeoutExpired:
            pass
        for death in (graph.deaths() if graph is not None else []):
            if death not in said:
                said.add(death)
                say(f"{death}; the step goes on without it")
    if child.returncode != 0:
        raise RuntimeError(f"step failed ({child.returncode}): {' '.join(cmd)}")


class Graph:
    def __init__(self, logs: Path):
        self.logs, self.nodes = logs, []

    def start(self, package: str, exe: str, *args: str) -> NodeProcess:
        name = f"{package}_{exe}_{len(self.nodes)}"
        node = NodeProcess(package, exe, list(args), self.logs / f"{name}.log")
        self.nodes.append(node)
        return node

    def deaths(self) -> list[str]:
        """The processes this graph started that are gone, each with how it ended (exit
        code, or the signal that killed it, as its ``ros2 run`` front end reports it)."""
        out = []
        for node in self.nodes:
            code = node.proc.poll()
            if code is None:
                continue
            said = re.findall(r"Process exited with failure (-?\d+)", node.output())
            code = int(said[-1]) if said else code
            sig = -code if code < 0 else code - 128 if code > 128 else 0  # 128 + N: the shell's
            how = (f"killed by {signal.Signals(sig).name}" if sig in signal.valid_signals()
                   and sig > 0 else f"exit code {code}")
            out.append(f"{' '.join(node.cmd[2:])} died ({how}); its log: {node.log_path}")
        return out

    def check(self) -> None:
        """RuntimeError naming every process of the graph that died."""
        if dead := self.deaths():
            raise RuntimeError("a process of the graph died: " + "; ".join(dead))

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
    p.add_argument("--run", default=None, help="run name (default demo-<UTC time>); a run "
                   "that exists is resumed: its datasets and model are checked and reused "
                   "where whole, the rest is done again")
    p.add_argument("--lab-day", action="store_true", help="then a day in the lab on the "
                   "trained model (config/lab_day.yaml): learning in service, a plant "
                   "change, the warning, adapting; a section of the report")
    return p.parse_args(argv)


def plant_file(user_file: str | None, run_dir: Path) -> tuple[Path, str]:
    """The plant as one params file for every node of the run (``/**``), and a line that
    names it for the report."""
    params = load_parameters(user_file)
    path = write_parameters(params, run_dir / "plant.yaml")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    terms = [t for t in params.magnet_terms() if t.amplitude]
    return path, (f"plant: {user_file or 'mmpa_model config/mmpa.yaml'} ({path}, sha256 "
                  f"{digest}): mass {params.mass} kg, mass_error {params.mass_error}, "
                  f"{len(terms)} wrench-error terms at pitch {params.magnet_pitch} m "
                  f"({', '.join(t.label() for t in terms)}), the array offset by "
                  f"{list(params.array_offset)} m and rotated by {params.array_rotation} rad, "
                  f"{len([t for t in params.coil_terms() if t.amplitude])} coil-grid terms at "
                  f"pitch {params.coil_pitch} m, coil gains +-{params.coil_gain_tolerance} and "
                  f"placements +-{params.coil_position_tolerance} m (seed {params.coil_seed}), "
                  f"cable slab {list(params.cable_stiffness)} N/m toward "
                  f"{list(params.cable_neutral)} m with drag {list(params.cable_drag)} N, modes "
                  f"{list(params.mode_frequencies)} Hz with input gradients "
                  f"{list(params.mode_input_gradient)} 1/m, damping {params.damping[0]} N s/m "
                  f"in x, stroke {list(params.stroke)} m")


def resume_problem(run_dir: Path, preset: str, plant_before: str | None,
                   plant_now: str) -> str | None:
    """Why this run may not be continued with ``preset`` and this plant, or None (a new
    run, or the same preset and plant: its finished steps are reused). The preset is
    kept in ``run.json``."""
    record = run_dir / "run.json"
    doc = json.loads(record.read_text()) if record.exists() else {}
    if record.exists() and doc.get("preset") != preset:
        return f"it was made with --preset {doc.get('preset')}, not {preset}"
    if plant_before is not None and plant_before != plant_now:
        return "it was made with another plant (its plant.yaml differs)"
    record.write_text(json.dumps({**doc, "preset": preset}) + "\n")
    return None


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv if argv is not None else sys.argv[1:])
    try:
        timeouts, presets = load_presets(package_config("tail_ilc_bringup", "demo.yaml"))
    except (OSError, ValueError) as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2
    if args.preset not in presets:
        print(f"demo: --preset {args.preset!r}: choose from {', '.join(presets)}",
              file=sys.stderr)
        return 2
    preset = presets[args.preset]
    run = args.run or time.strftime("demo-%Y%m%dT%H%M%SZ", time.gmtime())
    run_dir = Path("reports") / run
    (run_dir / "logs").mkdir(parents=True, exist_ok=True)
    user_plant = args.sim_params or (str(package_config("tail_ilc_bringup", preset.plant))
                                     if preset.plant else None)
    before = (run_dir / "plant.yaml").read_text() if (run_dir / "plant.yaml").exists() else None
    try:
        plant, plant_note = plant_file(user_plant, run_dir)
    except (OSError, ValueError) as exc:
        print(f"demo: --sim-params: {exc}", file=sys.stderr)
        return 2
    if problem := resume_problem(run_dir, args.preset, before, plant.read_text()):
        if before is not None:
            plant.write_text(before)   # the run stays what it was
        print(f"demo: --run {run}: {problem}; name another run", file=sys.stderr)
        return 2
    domain, lock = use_private_domain()
    study = Study(run, run_dir, Path(os.environ.get(BAGS_VAR) or "bags") / run, preset,
                  args.preset, plant, plant_note, Graph(run_dir / "logs"), timeouts)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("tail_ilc_demo", context=context)
    try:
        say(f"run {run}, preset {args.preset}: {preset.describe()}; ROS_DOMAIN_ID {domain}")
        path = study.run(node)
        if args.lab_day:
            study.lab_day(path)
        say(f"wrote {path} in {study.minutes():.1f} min")
        return 0
    except KeyboardInterrupt:
        say("interrupted; stopping every process")
        return 130
    except (RuntimeError, OSError, ValueError, TimeoutError, KeyError) as exc:
        say(f"failed: {exc}")
        for death in study.graph.deaths():
            if death not in str(exc):
                say(f"  {death}")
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
    preset: DemoPreset
    preset_name: str
    plant: Path
    plant_note: str
    graph: Graph
    timeouts: Timeouts           # config/demo.yaml

    def __post_init__(self) -> None:
        self.t0 = time.monotonic()
        self.data_dir = self.run_dir / "datasets"
        self.sources: dict[str, list[Path]] = {}   # a dataset read from elsewhere than its bags
        self.model_dir = self.run_dir / "model"

    def minutes(self) -> float:
        return (time.monotonic() - self.t0) / 60

    def new_bag(self, name: str) -> Path:
        """A bag directory for ``name`` in this run: ``<name>``, or ``<name>.<k>`` when an
        earlier attempt of the run (``--run NAME`` again) left some."""
        k, path = 0, self.bag_dir / name
        while path.exists():
            k += 1
            path = self.bag_dir / f"{name}.{k}"
        return path

    def bags(self, name: str) -> list[Path]:
        """Every part of ``name`` this run recorded, oldest first."""
        parts = [self.bag_dir / name, *(self.bag_dir / f"{name}.{k}" for k in range(1, 100))]
        return [p for p in parts if p.is_dir() and ((p / "metadata.yaml").exists()
                                                    or any(p.glob("*.mcap")))]

    def run(self, node) -> Path:
        self.start_graph()
        say("1/4 expert datasets (frequency-domain ILC on the sims, every axis of a task)")
        data = self.build_datasets()
        self.graph.check()
        say("2/4 training every student of each axis, from the recorded bags")
        self.train()
        self.graph.check()
        say("3/4 evaluating every policy through the graph")
        self.graph.start("tail_ilc_ff", "server", "--ros-args", "-p",
                         f"model:={self.model_dir}", "-p",
                         f"record_dir:={self.new_bag('tail_ilc_ff')}")
        ff = node.create_client(GetFeedforward, "tail_ilc_ff/get_feedforward",
                                qos_profile=shared_service_qos())
        if not wait_for_service(ff, self.timeouts.node_start, say):
            raise RuntimeError("the feedforward server did not come up within "
                               f"{self.timeouts.node_start} s")
        wait_for_subscriber(node, "/tail_ilc_ff/served", self.timeouts.subscriber)
        evaluator = GraphEvaluator(node, timeout=self.timeouts.service, sims=tuple(self.sims))
        try:
            evaluations = self.evaluate(evaluator, data)
        finally:
            evaluator.close()
        test_key = self.preset.test[0]
        floor = noise_floor(evaluator, self.spec(test_key), evaluations[test_key].ids[0])
        outside = out_of_class_novelty(node, ff, self.timeouts.service)
        say("4/4 report")
        notes = [f"preset `{self.preset_name}`: {self.preset.describe()}", self.plant_note,
                 "expert datasets: " + ", ".join(f"{k} {len(d.records)}"
                                                 for k, d in data.items())
                 + f" tasks ({self.data_dir})", f"model: {self.model_dir}",
                 f"recorded bags: {self.bag_dir}/ (expert-<dataset>, tail_ilc_ff, graph)",
                 f"noise floor: {floor * 1e9:.2f} nm",
                 f"wall time: {self.minutes():.1f} min"]
        train_key = self.preset.train[0]
        return write_report(self.run_dir, self.model_dir, StudyResults(
            evaluations, [r.peak_history for r in data[train_key].records], floor, outside,
            notes, float(load_parameters(self.plant).sample_time), dict(self.preset.evaluate),
            train_key, test_key, str(self.plant)))

    def lab_day(self, report: Path) -> None:
        """A day in the lab on the trained model and its training dataset, appended to
        the report."""
        from tail_ilc_bringup.lab_day_cli import markdown, run_lab_day
        say("lab day: serving, learning in service, a plant change, adapting")
        cfg = yaml.safe_load(package_config("tail_ilc_bringup", "lab_day.yaml").read_text())
        cfg.update(self.preset.lab_day or {})   # a preset may make the day shorter
        out_dir = self.run_dir / "lab_day"
        out_dir.mkdir(exist_ok=True)
        out = run_lab_day(self.model_dir, self.data_dir / self.preset.train[0],
                          str(self.plant), out_dir, cfg, class_file(self.preset.class_file))
        with open(report, "a", encoding="utf-8") as stream:
            stream.write("\n## A day in the lab (learning in service)\n\n" + markdown(out)
                         + "\n\n![lab day](lab_day/lab_day.png)\n")

    def spec(self, key: str) -> DatasetSpec:
        return self.preset.dataset(key)

    def start_graph(self) -> None:
        self.graph.start("tail_ilc_bags", "record", "-o", str(self.new_bag("graph")),
                         "/tail_ilc_ff/served", "/rosout")
        self.graph.start("trajectory_server", "server", "--ros-args", "-p",
                         "publish_setpoints:=false", "-p",
                         f"class_config:={class_file(self.preset.class_file)}", "-p",
                         f"mmpa_config:={self.plant}")
        self.sims = ["mmpa_sim"] + [f"mmpa_sim_{i + 1}" for i in range(1, self.preset.sims)]
        for sim in self.sims:
            self.graph.start("mmpa_sim", "sim", "--ros-args", "-r", f"__node:={sim}",
                             "--params-file", str(self.plant))

    def build_datasets(self) -> dict:
        """Every dataset of the study, through build_dataset; read back from its bags and
        checked against the builder's directory. A rerun of the run (``--run NAME``)
        reuses a dataset its bags hold whole, and resumes one that is not (build_dataset
        skips the tasks done, recording the rest into another part)."""
        data = {}
        for spec in self.preset.datasets:
            name = f"expert-{spec.key}"
            if spec.key in self.finished():
                try:
                    data[spec.key] = same_dataset(self.data_dir / spec.key, self.bags(name))
                    say(f"  {spec.key}: {len(data[spec.key].records)} tasks, built by an "
                        f"earlier attempt of this run, recorded whole in "
                        f"{', '.join(p.name for p in self.bags(name))}: reused")
                    continue
                except (RuntimeError, ValueError, OSError) as exc:
                    say(f"  {spec.key}: built before, but {exc}: building again")
            axis = ["--axis", spec.axis] if spec.axis else []
            self.graph.check()
            step(["ros2", "run", "ilc_expert", "build_dataset", "--set", spec.set, *axis,
                  *spec.selection, "--output", str(self.data_dir / spec.key),
                  "--record", str(self.new_bag(name)), "--sims",
                  ",".join(self.sims), "--no-progress", "--ros-args", "-p",
                  f"mmpa_config:={self.plant}"], self.graph)
            try:
                data[spec.key] = same_dataset(self.data_dir / spec.key, self.bags(name))
            except RuntimeError as exc:   # a killed build's last chunk never reached its bag
                if not self.bags(name)[:-1]:
                    raise
                say(f"  {exc}; an earlier attempt was killed: {spec.key} is read from its "
                    "directory")
                self.sources[spec.key] = [self.data_dir / spec.key]
                data[spec.key] = load_expert_dataset(self.data_dir / spec.key)
            self.finish(spec.key)
        return data

    def finished(self) -> set[str]:
        """The steps of this run done whole (run.json): dataset keys, "model"."""
        record = self.run_dir / "run.json"
        return set(json.loads(record.read_text()).get("done", [])) if record.exists() else set()

    def finish(self, what: str) -> None:
        record = self.run_dir / "run.json"
        doc = json.loads(record.read_text()) if record.exists() else {}
        doc["done"] = sorted({*doc.get("done", []), what})
        record.write_text(json.dumps(doc) + "\n")

    def trained_model(self) -> bool:
        """A model this run trained already, whole and loadable (a rerun reuses it)."""
        from tail_ilc_ff.models.model_set import load_models
        if "model" not in self.finished() or not (self.model_dir / "models.json").exists():
            return False
        try:
            load_models(self.model_dir)
        except Exception as exc:  # noqa: BLE001 - any fault: train again
            say(f"  the model in {self.model_dir} does not load ({exc}): training again")
            return False
        return True

    def train(self) -> None:
        if self.trained_model():
            say(f"  {self.model_dir}: trained by an earlier attempt of this run, loads: reused")
            return
        epochs = self.preset.net_epochs
        cmd = ["ros2", "run", "tail_ilc_ff", "train", "--output", str(self.model_dir),
               "--epochs", str(self.preset.tail_epochs), "--set",
               f"tail_ilc.patience={self.preset.tail_patience}", "--nn-epochs",
               str(self.preset.nn_epochs), "--set", f"nn_planar.epochs={epochs}", "--set",
               f"seq_ilc.epochs={epochs}", "--set", f"field_net.epochs={epochs}", "--sim-params",
               str(self.plant), "--no-progress"]
        for flag, keys in (("--dataset", self.preset.train),
                           ("--test-dataset", self.preset.test)):
            for key in keys:
                for part in self.sources.get(key) or self.bags(f"expert-{key}"):
                    cmd += [flag, str(part)]
        step(cmd)
        self.finish("model")

    def evaluate(self, ev: GraphEvaluator, data: dict) -> dict[str, Evaluation]:
        """Each evaluated set (and training tasks for Table II's figure) with the applied
        policies, the default and the re-learned ILC."""
        index = json.loads((self.model_dir / "models.json").read_text())
        policies = applied_policies(self.model_dir / index["axes"][0])
        done = [0]

        def progress(task_id):
            done[0] += 1
            if done[0] % 20 == 0:
                print(f"  evaluated {done[0]} tasks", flush=True)

        n_train = self.preset.evaluate_train
        train_key = self.preset.train[0]
        train_ids = data[train_key].ids
        train_ids = train_ids[:: max(1, len(train_ids) // n_train)][:n_train]
        plan = {"train": (self.spec(train_key), train_ids)}
        for key in self.preset.evaluate:
            plan[key] = (self.spec(key), data[key].ids)
        out = {}
        for key, (spec, ids) in plan.items():
            out[key] = ev.run(spec.set, ids, policies, data[spec.key], {ids[0]}, Evaluation(),
                              spec.axis, progress)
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


def same_dataset(directory: Path, bags: list[Path]):
    """The dataset as recorded in its bags (the parts of one build), checked against the
    builder's directory."""
    if not bags:
        raise FileNotFoundError(f"{directory}: no recording")
    recorded = load_expert_dataset(bags[0])
    for part in bags[1:]:
        recorded = merge_datasets(recorded, load_expert_dataset(part), str(directory))
    ids = dataset_ids(directory)
    if recorded.ids != ids:
        raise RuntimeError(f"{', '.join(map(str, bags))} hold {len(recorded.ids)} "
                           f"trajectories, {directory} {len(ids)}: the recording is incomplete")
    return recorded


def noise_floor(ev: GraphEvaluator, spec: DatasetSpec, task_id: str) -> float:
    """Peak error in the scanning windows of a task with the stage held at rest at its
    start (noise alone), the mean of 5 trials."""
    refs = ev.task(spec.set, ev.set_ids(spec.set).index(task_id), spec.axis)
    for ref in refs:
        n = len(ref.position)
        ref.position = to_float64_array(np.full(n, ref.position[0]))
        for name in DERIVATIVES[1:]:
            setattr(ref, name, to_float64_array(np.zeros(n)))
    zero = {r.axis: np.zeros(len(r.position)) for r in refs}
    peaks = [ev.trial(refs, zero, "none", ev.seed("rest", i))[0]["peak"] for i in range(5)]
    return float(np.mean(peaks))


def out_of_class_novelty(node, ff_client, timeout: float) -> dict[str, float]:
    """The novelty the server gives tasks outside the class (the report's figure)."""
    gen = node.create_client(GenerateTrajectory, "trajectory_server/generate")
    out = {}
    for label, axes in OUT_OF_CLASS.items():
        refs = []
        for axis, start, p, v, a, j, d in axes:
            res = call_service(node, gen, GenerateTrajectory.Request(
                profile=MotionProfile(displacement=p, max_velocity=v, max_acceleration=a,
                                      max_jerk=j, max_snap=d),
                axis=axis, start_position=start, start_time=0.1, duration=2.5), timeout)
            if res.success:
                refs.append(res.trajectory)
        if len(refs) != len(axes):
            continue
        ans = call_service(node, ff_client, GetFeedforward.Request(references=refs,
                                                                   policy="mass"), timeout)
        if ans.success:
            out[label] = ans.novelty
    return out


if __name__ == "__main__":
    raise SystemExit(main())
