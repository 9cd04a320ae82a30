"""The expert dataset as a bag: what build_dataset records, and the reader that makes a
recorded run a dataset again (``tail_ilc_ff train --dataset bags/<run>``).

Topics of an expert run's bag:

    /ilc_expert/dataset        tail_ilc_msgs/msg/ExpertRecord, one per learned trajectory
                               (reference, converged feedforward, the best trial's signals)
    /ilc_expert/trial_metrics  tail_ilc_msgs/msg/TrialMetrics of every trial (peak and rms
                               errors per axis, no signals)
    /ilc_expert/trials         tail_ilc_msgs/msg/TrialResult of every trial, every signal,
                               when asked (--record-trials)

This module is the one place that converts between the dataset and those messages.
"""
from __future__ import annotations

from pathlib import Path

from ilc_expert.dataset import FORMAT, VERSION, ExpertDataset, ExpertRecord
from tail_ilc_common.bag_reader import bag_files, read_messages, read_topics
from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_from_msg
from tail_ilc_msgs.msg import ExpertRecord as ExpertRecordMsg
from tail_ilc_msgs.msg import TrialMetrics, TrialResult

DATASET_TOPIC = "ilc_expert/dataset"   # relative: in the node's namespace
METRICS_TOPIC = "ilc_expert/trial_metrics"
TRIALS_TOPIC = "ilc_expert/trials"
MANIFEST_FIELDS = ("q_cutoff_hz", "q_order", "learning_gain", "max_trials", "tolerance")


def trial_metrics(result: TrialResult, sim: str = "") -> TrialMetrics:
    """The metrics of a trial without its signals (a few hundred bytes, not megabytes)."""
    return TrialMetrics(
        header=result.header, trajectory_id=result.trajectory_id, trial=result.trial,
        policy=result.policy, sim=sim, axes=[a.axis for a in result.axes],
        peak_error_constant_velocity=[a.peak_error_constant_velocity for a in result.axes],
        rms_error_constant_velocity=[a.rms_error_constant_velocity for a in result.axes],
        peak_error=[a.peak_error for a in result.axes], noise_seed=result.noise_seed,
        compute_time=result.compute_time)


def record_message(record: ExpertRecord, reference, best: TrialResult, manifest: dict,
                   sim: str = "", stamp=None) -> ExpertRecordMsg:
    """The ExpertRecord message of a learned trajectory: ``reference`` is its Trajectory
    message, ``best`` the TrialResult of its best trial (for the feedback signal)."""
    axis = next(a for a in best.axes if a.axis == record.axis)
    msg = ExpertRecordMsg(
        dataset=str(manifest["set"]), mode=str(manifest["mode"]), reference=reference,
        learned=to_float64_array(record.learned), applied=to_float64_array(record.applied),
        error=to_float64_array(record.error), feedback=axis.feedback,
        peak_error_history=to_float64_array(record.peak_history), trials=record.trials,
        best_trial=record.best_trial, converged=bool(record.converged),
        certificate=float(record.certificate),
        q_cutoff_hz=float(manifest["q_cutoff_hz"]), q_order=int(manifest["q_order"]),
        learning_gain=float(manifest["learning_gain"]), max_trials=int(manifest["max_trials"]),
        tolerance=float(manifest["tolerance"]), sim=sim)
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def record_from_message(msg: ExpertRecordMsg) -> ExpertRecord:
    return ExpertRecord.for_trajectory(
        trajectory_from_msg(msg.reference), learned=from_float64_field(msg.learned),
        applied=from_float64_field(msg.applied), error=from_float64_field(msg.error),
        peak_history=from_float64_field(msg.peak_error_history), trials=int(msg.trials),
        best_trial=int(msg.best_trial), converged=bool(msg.converged),
        certificate=float(msg.certificate))


def is_topic(resolved: str, relative: str) -> bool:
    """Whether a recorded (resolved) topic name is ``relative`` in some namespace."""
    return resolved == "/" + relative or resolved.endswith("/" + relative)


def is_bag(path: str | Path) -> bool:
    path = Path(path)
    if path.is_file():
        return path.suffix == ".mcap"
    return path.is_dir() and ((path / "metadata.yaml").exists() or any(path.glob("*.mcap")))


def expert_dataset_from_bag(path: str | Path) -> ExpertDataset:
    """The expert dataset of an expert run's bag (directory or .mcap, also one whose
    writer was killed: its complete chunks). A trajectory recorded twice keeps its last
    record; records of different sets, modes or ILC settings are refused."""
    from rclpy.serialization import deserialize_message

    bag_files(path)  # FileNotFoundError for a path that is no bag
    records: dict[str, ExpertRecord] = {}
    manifest: dict | None = None
    names = {t for t in read_topics(path) if is_topic(t, DATASET_TOPIC)}
    for m in read_messages(path, names):
        msg = deserialize_message(m.data, ExpertRecordMsg)
        this = {"format": FORMAT, "version": VERSION, "set": msg.dataset, "mode": msg.mode,
                "sample_time": msg.reference.sample_time,
                **{k: getattr(msg, k) for k in MANIFEST_FIELDS}}
        if manifest is None:
            manifest = this
        elif this != manifest:
            diff = {k: (manifest[k], this[k]) for k in this if this[k] != manifest[k]}
            raise ValueError(f"{path}: records of different datasets in one bag: {diff}")
        records[msg.reference.id] = record_from_message(msg).check(str(path))
    if manifest is None:
        raise ValueError(f"{path}: no {DATASET_TOPIC} messages: not the bag of an expert run "
                         "(ros2 run ilc_expert build_dataset)")
    manifest["source"] = f"bag {path}"
    return ExpertDataset(manifest, [records[k] for k in sorted(records)])

