"""The demo's graph says which of its processes died and how: a sim killed from
outside is named with its signal and its log, before the next step waits for it."""
from __future__ import annotations

import time

import pytest

from tail_ilc_bringup.demo import Graph


def test_a_killed_sim_is_named_with_its_signal(tmp_path):
    graph = Graph(tmp_path)
    sim = graph.start("mmpa_sim", "sim", "--ros-args", "-r", "__node:=doomed_sim")
    try:
        deadline = time.monotonic() + 60
        while sim.node_pid() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert graph.deaths() == []
        graph.check()
        sim.kill_node()
        deadline = time.monotonic() + 30
        while sim.alive() and time.monotonic() < deadline:
            time.sleep(0.1)
        (death,) = graph.deaths()
        assert death.startswith("mmpa_sim sim --ros-args -r __node:=doomed_sim died "
                                "(killed by SIGKILL)"), death
        assert str(sim.log_path) in death
        with pytest.raises(RuntimeError, match="a process of the graph died: mmpa_sim sim"):
            graph.check()
    finally:
        graph.stop()


def test_a_run_resumes_only_with_its_preset_and_plant(tmp_path):
    from tail_ilc_bringup.demo import resume_problem
    run = tmp_path / "run"
    run.mkdir()
    assert resume_problem(run, "smoke", None, "plant: 1\n") is None        # a new run
    assert resume_problem(run, "smoke", "plant: 1\n", "plant: 1\n") is None
    assert "made with --preset smoke, not default" in resume_problem(
        run, "default", "plant: 1\n", "plant: 1\n")
    assert "another plant" in resume_problem(run, "smoke", "plant: 1\n", "plant: 2\n")


def test_a_rerun_records_into_a_new_part_and_reads_every_part(tmp_path):
    from tail_ilc_bringup.demo import Study
    study = Study.__new__(Study)
    study.bag_dir = tmp_path
    assert study.new_bag("expert-train") == tmp_path / "expert-train"
    (tmp_path / "expert-train").mkdir()
    (tmp_path / "expert-train" / "metadata.yaml").write_text("x")
    assert study.new_bag("expert-train") == tmp_path / "expert-train.1"
    (tmp_path / "expert-train.1").mkdir()              # killed: its file, no metadata.yaml
    (tmp_path / "expert-train.1" / "expert-train.1_0.mcap").write_bytes(b"")
    (tmp_path / "expert-train.2").mkdir()              # killed before it wrote anything
    assert study.bags("expert-train") == [tmp_path / "expert-train",
                                          tmp_path / "expert-train.1"]
    assert study.new_bag("expert-train") == tmp_path / "expert-train.3"
