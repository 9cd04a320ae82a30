"""Property-based tests (hypothesis) of the ROS-free cores a participant's input reaches:
trajectory generation, trial-request parsing, the model loader and the bag reader. For
arbitrary finite and non-finite numbers, strings and shapes each gives a valid result or
its clear error (the one exception type it documents), never another exception."""
import json
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmpa_sim.errors import TrialInputError
from mmpa_sim.trial_request import parse_trial_request
from tail_ilc_bags.bag_reader import CorruptBag, bag_files, read_messages, read_topics
from tail_ilc_common.conversions import to_float64_array
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_ff.models.model import ModelError
from tail_ilc_ff.models.model_set import load_models
from tail_ilc_msgs.msg import FeedforwardSignal, Trajectory
from tail_ilc_msgs.srv import RunTrial
from trajectory_server.fourth_order import ProfileError
from trajectory_server.generate import generate_trajectory

FAST = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])
numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1.7e308, -1.7e308, 1e-300,
                                     0.2, 0.3, 7.5, 250.0, 2e4, 120e-6]))


@FAST
@given(p=numbers, v=numbers, a=numbers, j=numbers, d=numbers, duration=numbers,
       sample_time=numbers, start=numbers, axis=st.sampled_from(["x", "y", "q", ""]))
def test_generate_is_a_trajectory_or_a_profile_error(p, v, a, j, d, duration, sample_time,
                                                     start, axis):
    try:
        t = generate_trajectory(MotionProfile(p, v, a, j, d), axis=axis, duration=duration,
                                sample_time=sample_time, start_time=start,
                                max_samples=200_000)
    except ProfileError as exc:
        assert str(exc)
        return
    assert 2 <= t.n_samples <= 200_000
    for name in ("position", "velocity", "acceleration", "jerk", "snap"):
        assert np.all(np.isfinite(getattr(t, name)))
    assert t.position[-1] == p


arrays = st.lists(numbers, min_size=0, max_size=12)


@FAST
@given(pos=arrays, vel=arrays, force=arrays, ts=numbers, ff_ts=numbers,
       axis=st.sampled_from(["x", "y", "rz", "w", ""]), ff_axis=st.sampled_from(["x", "z", ""]),
       window=st.tuples(numbers, numbers), two=st.booleans())
def test_trial_request_parses_or_names_the_field(pos, vel, force, ts, ff_ts, axis, ff_axis,
                                                 window, two):
    ref = Trajectory(axis=axis, sample_time=ts, position=to_float64_array(np.array(pos)),
                     velocity=to_float64_array(np.array(vel)),
                     constant_velocity_start=window[0], constant_velocity_end=window[1])
    req = RunTrial.Request(references=[ref, ref] if two else [ref], feedforward=[
        FeedforwardSignal(axis=ff_axis, sample_time=ff_ts,
                          force=to_float64_array(np.array(force)))])
    try:
        inputs = parse_trial_request(req, 120e-6, 1000)
    except TrialInputError as exc:
        assert str(exc)
        return
    assert np.all(np.isfinite(inputs.reference)) and np.all(np.isfinite(inputs.feedforward))
    assert inputs.reference.shape == inputs.feedforward.shape == (6, len(pos))


json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**15, 10**15), numbers,
              st.text(max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=12)


@pytest.fixture(scope="module")
def model_doc(small_model):
    return json.loads((small_model / "x" / "model.json").read_text())


def _mutations(doc):
    """Paths (tuples of keys) into the document's config, to replace with junk."""
    config = doc["config"]
    paths = [("config", k) for k in config]
    paths += [("config", "student_specs", s, k) for s, spec in config["student_specs"].items()
              for k in spec]
    paths += [("novelty", k) for k in doc["novelty"]]
    return paths


@settings(max_examples=120, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_model_loader_refuses_wrong_shapes_clearly(small_model, model_doc, tmp_path_factory,
                                                   data):
    bad = tmp_path_factory.mktemp("model")
    shutil.copytree(small_model, bad / "m")
    doc = json.loads(json.dumps(model_doc))
    whole = data.draw(st.booleans())
    if whole:
        doc = data.draw(json_values)
    else:
        path = data.draw(st.sampled_from(_mutations(doc)))
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = data.draw(json_values)
    (bad / "m" / "x" / "model.json").write_text(json.dumps(doc))
    try:
        models = load_models(bad / "m")
    except ModelError as exc:
        assert str(exc)
        return
    model = models.for_axis("x")  # loaded: it must then also predict, or refuse clearly
    from tail_ilc_ff.models.model import rest_refs
    try:
        out = model.predict("", rest_refs(500))
    except ModelError:
        return
    assert out.shape == (1, 500)


@FAST
@given(blob=st.binary(max_size=2000), meta=st.one_of(st.none(), st.text(max_size=200),
                                                     json_values))
def test_bag_reader_reads_or_says_corrupt(tmp_path_factory, blob, meta):
    import yaml
    bag = tmp_path_factory.mktemp("bag")
    (bag / "b_0.mcap").write_bytes(blob)
    if meta is not None:
        text = meta if isinstance(meta, str) else yaml.safe_dump(meta)
        (bag / "metadata.yaml").write_text(text)
    try:
        files = bag_files(bag)
        list(read_messages(bag))
        read_topics(bag)
    except (CorruptBag, FileNotFoundError, IsADirectoryError) as exc:
        assert str(exc)
        return
    assert all(f.parent.resolve() == bag.resolve() for f in files)


def test_a_flipped_chunk_is_refused_naming_it(tmp_path):
    """64 bytes flipped inside a chunk: the CRC says so, nothing of it is read as data."""
    from tail_ilc_bags.bag_writer import BagWriter
    writer = BagWriter(tmp_path / "flip")
    writer.add_topic("/t", "std_msgs/msg/String")
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    for i in range(200):
        writer.write("/t", serialize_message(String(data="x" * 500 + str(i))), 10**9 + i)
    path = writer.close() / "flip_0.mcap"
    assert len(list(read_messages(tmp_path / "flip"))) == 200    # whole before the flip
    data = bytearray(path.read_bytes())
    middle = len(data) // 3
    for k in range(middle, middle + 64):
        data[k] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(CorruptBag, match="flip_0.mcap: corrupt data"):
        list(read_messages(tmp_path / "flip"))
    (tmp_path / "x.mcap").write_bytes(b"not a bag at all")
    with pytest.raises(CorruptBag, match="not an MCAP file"):
        list(read_messages(tmp_path / "x.mcap"))
