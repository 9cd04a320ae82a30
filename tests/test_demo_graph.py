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
