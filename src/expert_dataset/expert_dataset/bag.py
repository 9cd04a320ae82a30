"""The expert dataset as a bag: what build_dataset records, and the reader that makes a
recorded run a dataset again (``tail_ilc_ff train --dataset bags/<run>``).

Topics of an expert run's bag:

    /ilc_expert/dataset        tail_ilc_msgs/msg/ExpertRecord, one per learned task (the
                               references of every axis, each axis' converged feedforward
                               and the best trial's signals)
    /ilc_expert/trial_metrics  tail_ilc_msgs/msg/TrialMetrics of every trial (peak and rms
                               errors per axis, no signals)
    /ilc_expert/trials         tail_ilc_msgs/msg/TrialResult of every trial, every signal,
                               when asked (--record-trials)

This module is the one place that converts between the dataset and those messages.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from expert_dataset.dataset import FORMAT, VERSION, ExpertDataset, ExpertRecord, check_manifest
from tail_ilc_bags.bag_reader import bag_files, read_messages, read_topics
from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_from_msg
from tail_ilc_core.trajectory import AXES
from tail_ilc_msgs.msg import AxisRecord, TrialResult
from tail_ilc_msgs.msg import ExpertRecord as ExpertRecordMsg

DATASET_TOPIC = "ilc_expert/dataset"   # relative: in the node's namespace
METRICS_TOPIC = "ilc_expert/trial_metrics"
TRIALS_TOPIC = "ilc_expert/trials"
MANIFEST_FIELDS = ("q_cutoff_hz", "q_order", "learning_gain", "max_trials", "tolerance")


def record_message(record: ExpertRecord, references, best: TrialResult, manifest: dict,
                   sim: str = "", stamp=None) -> ExpertRecordMsg:
    """The ExpertRecord message of a learned task: ``references`` are its Trajectory
    messages (every axis), ``best`` the TrialResult of its best trial (for the feedback)."""
    by_axis = {a.axis: a for a in best.axes}
    refs = sorted(references, key=lambda r: AXES.index(r.axis))
    axes = [AxisRecord(
        axis=r.axis, learned=to_float64_array(record.learned[r.axis]),
        applied=to_float64_array(record.applied[r.axis]),
        error=to_float64_array(record.error[r.axis]), feedback=by_axis[r.axis].feedback,
        peak_error_history=to_float64_array(record.axis_history(r.axis)),
        certificate=float(record.certificates.get(r.axis, float("nan")))) for r in refs]
    msg = ExpertRecordMsg(
        dataset=str(manifest["set"]), mode=str(manifest["mode"]), id=record.id,
        references=refs, axes=axes, peak_error_history=to_float64_array(record.peak_history),
        trials=record.trials, best_trial=record.best_trial, converged=bool(record.converged),
        q_cutoff_hz=float(manifest["q_cutoff_hz"]), q_order=int(manifest["q_order"]),
        learning_gain=float(manifest["learning_gain"]), max_trials=int(manifest["max_trials"]),
        tolerance=float(manifest["tolerance"]), sim=sim,
        provenance=json.dumps(record.provenance))
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def record_from_message(msg: ExpertRecordMsg) -> ExpertRecord:
    refs = {r.axis: trajectory_from_msg(r) for r in msg.references}
    axes = {a.axis: a for a in msg.axes}
    missing = sorted(set(refs) ^ set(axes))
    if missing or len(refs) != len(msg.references) or len(axes) != len(msg.axes):
        raise ValueError(f"{msg.id}: references and axes do not match ({missing or 'repeated'})")
    return ExpertRecord(
        id=msg.id, references=refs,
        learned={a: from_float64_field(x.learned) for a, x in axes.items()},
        applied={a: from_float64_field(x.applied) for a, x in axes.items()},
        error={a: from_float64_field(x.error) for a, x in axes.items()},
        peak_history=from_float64_field(msg.peak_error_history), trials=int(msg.trials),
        best_trial=int(msg.best_trial), converged=bool(msg.converged),
        certificates={a: float(x.certificate) for a, x in axes.items()},
        axis_histories={a: from_float64_field(x.peak_error_history) for a, x in axes.items()},
        provenance=provenance_of(msg))


def provenance_of(msg: ExpertRecordMsg) -> dict:
    """The record's provenance ({} when the message has none); ValueError when it is not
    a JSON object."""
    if not msg.provenance:
        return {}
    value = json.loads(msg.provenance)
    if not isinstance(value, dict):
        raise ValueError(f"{msg.id}: provenance is not a JSON object")
    return value


@contextmanager
def stderr_to(stream):
    """File descriptor 2 of this process into ``stream`` for a block."""
    sys.stderr.flush()
    saved = os.dup(2)
    os.dup2(stream.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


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
    writer was killed: its complete chunks). A task recorded twice keeps its last
    record; records of different sets, modes or ILC settings are refused."""
    from rclpy.serialization import deserialize_message

    bag_files(path)  # FileNotFoundError for a path that is no bag
    records: dict[str, ExpertRecord] = {}
    manifest: dict | None = None
    names = {t for t in read_topics(path) if is_topic(t, DATASET_TOPIC)}
    for m in read_messages(path, names):
        with tempfile.TemporaryFile() as complaint, stderr_to(complaint):
            try:  # the C layer writes why to fd 2: kept for the message, not printed
                msg = deserialize_message(m.data, ExpertRecordMsg)
            except Exception as exc:  # noqa: BLE001 - rclpy raises several types for bad CDR
                complaint.seek(0)
                why = complaint.read().decode(errors="replace").strip() or str(exc)
                raise ValueError(f"{path}: a {DATASET_TOPIC} message does not decode as "
                                 f"this ExpertRecord (a task with every axis, dataset format "
                                 f"{VERSION}): recorded by another version? ({why})") from exc
        this = {"format": FORMAT, "version": VERSION, "set": msg.dataset, "mode": msg.mode,
                "sample_time": msg.references[0].sample_time if msg.references else None,
                **{k: getattr(msg, k) for k in MANIFEST_FIELDS}}
        if manifest is None:
            manifest = this
        elif this != manifest:
            diff = {k: (manifest[k], this[k]) for k in this if this[k] != manifest[k]}
            raise ValueError(f"{path}: records of different datasets in one bag: {diff}")
        record = record_from_message(msg).check(str(path))
        if msg.id in records and not records[msg.id].same_as(record):
            raise ValueError(f"{path}: two different records of task {msg.id!r} (a record "
                             "published later does not replace one learned): refused")
        records.setdefault(msg.id, record)
    if manifest is None:
        raise ValueError(f"{path}: no {DATASET_TOPIC} messages: not the bag of an expert run "
                         "(ros2 run ilc_expert build_dataset)")
    manifest["source"] = f"bag {path}"
    check_manifest(manifest, str(path))
    return ExpertDataset(manifest, [records[k] for k in sorted(records)])

