"""``ros2 run ilc_expert build_dataset --set train``: the expert dataset of a set.

Learns every task of the set (from trajectory_server: every axis of its trial at once,
the moving and the held ones) by ILC, one worker per sim node (all RunTrial services
found, or --sims), with a progress bar; each finished task is written at once, so an
interrupted build resumes where it stopped (a rerun skips what is done). A sim that
disappears is waited for (--sim-wait); its task goes back to the queue and is learned
from scratch by the next free sim.

The run is recorded into a bag (see expert_dataset.bag): the metrics of every
trial on /ilc_expert/trial_metrics and every learned trajectory on /ilc_expert/dataset,
published on those topics too. The bag is a dataset of its own
(``ros2 run tail_ilc_ff train --dataset bags/<run>``).
"""
from __future__ import annotations

import argparse
import queue
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from tqdm import tqdm

from expert_dataset.bag import (
    DATASET_TOPIC,
    METRICS_TOPIC,
    TRIALS_TOPIC,
    record_message,
)
from expert_dataset.dataset import ExpertDatasetWriter, ExpertRecord, expert_record
from ilc_expert.learning import CertificateError, Learner, policy_label
from ilc_expert.settings import (
    PARAMS,
    ilc_manifest,
    ilc_settings,
    model_parameters,
    provenance,
    sim_names,
)
from ilc_expert.sim_client import SimPool, SimTrialRunner, SimUnavailable
from tail_ilc_bags.run_bag import RunBag, default_bag_dir
from tail_ilc_common.conversions import trajectory_from_msg, trial_metrics
from tail_ilc_common.guards import safe_id
from tail_ilc_common.node_main import spin_until_done
from tail_ilc_common.params import declare_parameters
from tail_ilc_common.service_call import ServiceTimeout, call_from_thread
from tail_ilc_core.trajectory import AXES
from tail_ilc_msgs.msg import ExpertRecord as ExpertRecordMsg
from tail_ilc_msgs.msg import TrialMetrics, TrialResult
from tail_ilc_msgs.srv import GetTrajectorySet


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="ros2 run ilc_expert build_dataset",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--set", default="train", help="train | test | all | an evaluation "
                        "set of the class (random, durations); default train")
    parser.add_argument("--axis", default="", help="axis to learn the set on (default: the "
                        "class's axis)")
    parser.add_argument("--output", default=None, help="dataset directory "
                        "(default datasets/expert-<set>)")
    parser.add_argument("--offset", type=int, default=0, help="first member of the set")
    parser.add_argument("--count", type=int, default=0, help="members to learn (0 = all)")
    parser.add_argument("--stride", type=int, default=1, help="learn every n-th member")
    parser.add_argument("--sims", default=None, help="comma-separated sim names "
                        "(default: the sim_nodes parameter, or every RunTrial service)")
    parser.add_argument("--max-trials", type=int, default=None,
                        help="default: the max_trials parameter (config/expert.yaml)")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="[m]; default: the tolerance parameter (config/expert.yaml)")
    parser.add_argument("--sim-wait", type=float, default=60.0,
                        help="seconds to wait for a sim to come (back) before giving up")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--record", default=None, metavar="BAG",
                        help="bag of this run (default $TAIL_ILC_BAGS or bags/, then "
                        "<UTC time>_expert-<set>)")
    parser.add_argument("--no-record", action="store_true", help="record no bag")
    parser.add_argument("--record-trials", action="store_true",
                        help="record every trial with all its signals (default: the metrics "
                        "of every trial, the signals of each trajectory's best trial)")
    args = parser.parse_args(argv)
    if args.max_trials is not None and args.max_trials < 1:
        parser.error(f"--max-trials {args.max_trials} must be >= 1")
    if args.tolerance is not None and (not np.isfinite(args.tolerance) or args.tolerance < 0):
        parser.error(f"--tolerance {args.tolerance} must be finite and >= 0")
    if args.offset < 0 or args.count < 0:
        parser.error("--offset and --count must be >= 0")
    if args.stride < 1:
        parser.error(f"--stride {args.stride} must be >= 1")
    return args


class DatasetBuilder:
    def __init__(self, node, args, values):
        self.node, self.args, self.values = node, args, values
        if args.max_trials is None:
            args.max_trials = int(values["max_trials"])
        if args.tolerance is None:
            args.tolerance = float(values["tolerance"])
        self.params = model_parameters(values)
        self.settings = ilc_settings(values)
        self.pool = SimPool(node, args.sims.split(",") if args.sims else sim_names(values),
                            MutuallyExclusiveCallbackGroup())
        self.sets = node.create_client(GetTrajectorySet, "trajectory_server/get_set",
                                       callback_group=MutuallyExclusiveCallbackGroup())
        self.failed: dict[str, str] = {}
        self.failing_since: dict[str, float] = {}
        self.stop = threading.Event()  # set on SIGINT: workers end after their trajectory
        self.bag: RunBag | None = None
        self.record_lock = threading.Lock()
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_metrics = node.create_publisher(TrialMetrics, METRICS_TOPIC, qos)
        self.pub_records = node.create_publisher(ExpertRecordMsg, DATASET_TOPIC, qos)
        self.pub_trials = (node.create_publisher(TrialResult, TRIALS_TOPIC, qos)
                           if args.record_trials else None)

    def on_trial(self, sim: str, result) -> None:
        """Every trial: its metrics recorded and published (and all of it when asked)."""
        metrics = trial_metrics(result, sim)
        if self.bag is not None:  # recorded under the names they resolve to (namespace, remaps)
            self.bag.write(self.pub_metrics.topic_name, metrics, depth=100)
            if self.pub_trials is not None:
                self.bag.write(self.pub_trials.topic_name, result, depth=100)
        self.publish(self.pub_metrics, metrics)
        if self.pub_trials is not None:
            self.publish(self.pub_trials, result)

    def on_record(self, sim: str, record: ExpertRecord, references, best) -> None:
        """A learned task, just written to the directory: into the bag, then published."""
        msg = record_message(record, references, best, self.manifest, sim,
                             self.node.get_clock().now().to_msg())
        if self.bag is not None:
            self.bag.write(self.pub_records.topic_name, msg, depth=100)
        self.publish(self.pub_records, msg)

    def publish(self, publisher, msg) -> None:
        """Publish for live listeners; after Ctrl-C has shut the context down there are
        none to reach, and what the bag and the directory hold must still be written."""
        try:
            publisher.publish(msg)
        except RuntimeError:  # rclpy's RCLError / InvalidHandle of a shut-down context
            if self.node.context.ok():
                raise

    def members(self) -> list[tuple[str, int]]:
        """(id, index in the set) of the requested members."""
        res = call_from_thread(self.sets, GetTrajectorySet.Request(name=self.args.set), 30.0)
        if not res.success:
            raise ValueError(f"trajectory_server: {res.message}")
        stop = res.total if not self.args.count else min(res.total,
                                                          self.args.offset + self.args.count)
        if self.args.offset >= res.total:
            raise ValueError(f"--offset {self.args.offset} is past the end of set "
                             f"{self.args.set!r} (total {res.total})")
        indices = list(range(self.args.offset, stop, self.args.stride))
        if len(res.ids) != res.total:
            raise ValueError(f"trajectory_server: get_set answered {len(res.ids)} ids for a "
                             f"total of {res.total}")
        # the ids become file names: a participant serving get_set must not choose where
        return [(safe_id(res.ids[i], "get_set id"), i) for i in indices]

    def fetch(self, index: int, traj_id: str) -> list:
        """Every axis' Trajectory message of member ``index`` (the task ``traj_id``)."""
        res = call_from_thread(self.sets, GetTrajectorySet.Request(
            name=self.args.set, offset=index, count=1, with_signals=True,
            axis=self.args.axis), 30.0)
        if not res.success:
            raise ValueError(f"trajectory_server: {res.message}")
        refs = list(res.trajectories)
        axes = [t.axis for t in refs]
        if not refs or any(t.id != traj_id for t in refs) or len(set(axes)) != len(axes) \
                or not set(axes) <= set(AXES):
            raise ValueError(f"trajectory_server: get_set answered "
                             f"{[(t.id, t.axis) for t in refs]} for member {index}, "
                             f"{traj_id!r} on distinct axes expected")
        return refs

    def learn_one(self, sim: str, msgs: list) -> tuple[ExpertRecord, object]:
        """The record of one task (every axis at once) and the TrialResult of its best
        trial."""
        refs = {AXES.index(m.axis): trajectory_from_msg(m) for m in msgs}
        learner = Learner(self.params, refs, self.settings, self.values["mode"],
                          force=self.values["force"])
        runner = SimTrialRunner(self.pool.client(sim), msgs, policy_label(learner.mode),
                                self.values["trial_timeout"],
                                on_result=lambda r: self.on_trial(sim, r), cancel=self.stop,
                                noise_seed=self.values["noise_seed"])
        result = learner.learn(runner, self.args.max_trials, self.args.tolerance,
                               self.values["patience"])
        if result.failed:
            if isinstance(result.failure, SimUnavailable):  # the sim, not the task
                raise result.failure
            raise RuntimeError(result.message)
        best = runner.results[result.best_trial]
        record = expert_record(msgs[0].id, refs, result)
        record.provenance = provenance("build_dataset", best, result.trials, self.values,
                                       set=self.args.set, sim=sim)
        return record, best

    def interrupted(self) -> bool:
        """Ctrl-C: the stop flag, or the context rclpy's signal handler already shut down
        (that can come before ``on_interrupt`` sets the flag)."""
        return self.stop.is_set() or not self.node.context.ok()

    def worker(self, todo: queue.Queue, writer: ExpertDatasetWriter, bar) -> None:
        while not self.interrupted():
            try:
                sim = self.pool.acquire(self.args.sim_wait)
            except RuntimeError:  # rclpy's RCLError once the context is shut down
                if self.interrupted():
                    return
                raise
            if sim is None:
                return  # no sim came (back) in time
            try:
                try:
                    traj_id, index = todo.get_nowait()
                except queue.Empty:
                    return
                try:
                    references = self.fetch(index, traj_id)
                    record, best = self.learn_one(sim, references)
                except (SimUnavailable, ServiceTimeout) as exc:
                    if self.interrupted():
                        return  # interrupted: relearned on the rerun
                    todo.put((traj_id, index))  # back to the queue, learned from scratch
                    self.sim_lost(sim, bar, f"lost during {traj_id} ({exc}); requeued")
                    self.stop.wait(1.0)  # back off before this sim is tried again
                    continue
                except (RuntimeError, ValueError, CertificateError) as exc:
                    if self.interrupted():
                        return  # the context went down under it: relearned on the rerun
                    self.failed[traj_id] = str(exc)
                    bar.write(f"[build_dataset] {traj_id} failed: {exc}")
                    bar.update(1)
                    continue
                self.failing_since.pop(sim, None)
                with self.record_lock:  # the directory and the bag hold the same records
                    if self.stop.is_set():
                        return  # interrupted: relearned on the rerun
                    writer.write(record)
                    self.on_record(sim, record, references, best)
                bar.set_postfix_str(f"{traj_id} on {sim.strip('/').split('/')[0]}: "
                                    f"{record.trials} trials, "
                                    f"{record.final_peak_error * 1e9:.2f} nm")
                bar.update(1)
            finally:
                self.pool.release(sim)

    def sim_lost(self, sim: str, bar, why: str) -> None:
        """A sim that keeps failing for longer than --sim-wait is retired from this build
        (a killed node's service can linger in the graph for a while)."""
        bar.write(f"[build_dataset] {sim} {why}")
        since = self.failing_since.setdefault(sim, time.monotonic())
        if time.monotonic() - since > self.args.sim_wait:
            self.pool.retire(sim)
            bar.write(f"[build_dataset] {sim} failing for over {self.args.sim_wait} s: "
                      "retired from this build")

    def run(self) -> int:
        members = self.members()
        ids = [m[0] for m in members]
        suffix = f"-{self.args.axis}" if self.args.axis else ""
        output = Path(self.args.output or f"datasets/expert-{self.args.set}{suffix}")
        writer = ExpertDatasetWriter(output, {
            "set": self.args.set, "axis": self.args.axis or "class",
            **ilc_manifest(self.values, self.params), "max_trials": self.args.max_trials,
            "tolerance": self.args.tolerance, "noise_seed": self.values["noise_seed"]})
        self.manifest = writer.manifest
        done = writer.done_ids()
        todo: queue.Queue = queue.Queue()
        for traj_id, index in members:
            if traj_id not in done:
                todo.put((traj_id, index))
        skipped = len(ids) - todo.qsize()
        deadline = time.monotonic() + self.args.sim_wait
        while not self.pool.names() and time.monotonic() < deadline:
            time.sleep(0.2)
        sims = self.pool.names()
        if not sims:
            print("[build_dataset] no sim found (start `ros2 run mmpa_sim sim`)", flush=True)
            return 2
        if not self.args.no_record:
            self.bag = RunBag(self.args.record
                              or default_bag_dir(f"expert-{self.args.set}{suffix}"))
            print(f"[build_dataset] recording into {self.bag.directory}", flush=True)
        print(f"[build_dataset] {output}: {len(ids)} tasks of {self.args.set!r}, "
              f"{skipped} already done, {todo.qsize()} to learn on {len(sims)} sim(s): "
              f"{', '.join(sims)}", flush=True)
        with tqdm(total=todo.qsize(), desc="learning", unit="task", file=sys.stderr,
                  disable=self.args.no_progress) as bar:
            workers = [threading.Thread(target=self.worker,
                                        args=(todo, writer, bar), daemon=True)
                       for _ in sims]
            for w in workers:
                w.start()
            for w in workers:
                w.join()
        if self.interrupted():
            return 130
        self.close_bag()
        left = todo.qsize()
        print(f"[build_dataset] learned {len(writer.done_ids()) - skipped} now, "
              f"{len(writer.done_ids())} in {output}; {len(self.failed)} failed, {left} left",
              flush=True)
        if left:
            print("[build_dataset] sims gone: rerun to resume", flush=True)
        return 0 if not left and not self.failed else 1

    def close_bag(self) -> None:
        """Summary and metadata.yaml of the run's bag (also after an interrupt)."""
        with self.record_lock:
            self.stop.set()  # no record after this one
        if self.bag is not None and not self.bag.closed:
            path = self.bag.close()
            print(f"[build_dataset] recorded {self.bag.message_count()} messages in {path}",
                  flush=True)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = rclpy.create_node("ilc_expert_dataset")
    builder = None
    try:
        values = declare_parameters(node, "ilc_expert", "expert.yaml", PARAMS)
        builder = DatasetBuilder(node, args, values)
        return spin_until_done(node, builder.run, on_interrupt=builder.stop.set)
    except (ValueError, ServiceTimeout, OSError) as exc:
        print(f"[build_dataset] error: {exc}", flush=True)
        return 1
    except KeyboardInterrupt:
        print("\n[build_dataset] interrupted; what is written stays, rerun to resume",
              flush=True)
        return 130
    finally:
        if builder is not None:
            builder.close_bag()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
