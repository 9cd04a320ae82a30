"""The study's evaluation through the graph (tail_ilc_bringup.evaluate): with two sims
the tasks run on both at once, and the results are those of one sim, task after task."""
import pytest

from tail_ilc_bringup.evaluate import Evaluation, GraphEvaluator
from tail_ilc_common.service_call import ServiceTimeout

pytestmark = pytest.mark.graph


def test_two_sims_share_the_tasks_and_give_the_results_of_one(ros2_run, ros_node,
                                                               small_model, monkeypatch):
    from tail_ilc_msgs.srv import GetFeedforward, GetTrajectorySet, RunTrial
    procs = [ros2_run("trajectory_server", "server"), ros2_run("mmpa_sim", "sim"),
             ros2_run("mmpa_sim", "sim", "--ros-args", "-r", "__node:=mmpa_sim_2"),
             ros2_run("tail_ilc_ff", "server", "--ros-args", "-p", f"model:={small_model}")]
    for srv, name in ((GetTrajectorySet, "/trajectory_server/get_set"),
                      (RunTrial, "/mmpa_sim/run_trial"), (RunTrial, "/mmpa_sim_2/run_trial"),
                      (GetFeedforward, "/tail_ilc_ff/get_feedforward")):
        client = ros_node.create_client(srv, name)
        assert client.wait_for_service(timeout_sec=60), [p.output() for p in procs]
    served_by = []
    trial = GraphEvaluator.trial

    def counted(self, refs, forces, policy, seed=-1):
        served_by.append(self.sim.srv_name)
        return trial(self, refs, forces, policy, seed)

    monkeypatch.setattr(GraphEvaluator, "trial", counted)

    def evaluate(sims):
        ev = GraphEvaluator(ros_node, timeout=30.0, sims=sims)
        try:
            ids = ev.set_ids("test")[:6]
            return ev.run("test", ids, ["mass"], None, {ids[0]}, Evaluation())
        finally:
            ev.close()

    one = evaluate(("mmpa_sim",))
    assert set(served_by) == {"mmpa_sim/run_trial_priority"} and len(served_by) == 12
    served_by.clear()
    two = evaluate(("mmpa_sim", "mmpa_sim_2"))
    assert set(served_by) == {"mmpa_sim/run_trial_priority", "mmpa_sim_2/run_trial_priority"}
    assert two.ids == one.ids and two.default == one.default == "mass+basis_ff"
    assert two.peaks == one.peaks and two.true == one.true
    assert two.ma == one.ma and two.msd == one.msd
    assert two.novelty == one.novelty and list(two.errors) == list(one.errors)
    assert list(two.peaks) == list(one.peaks) == ["mass+basis_ff", "mass"]
    # a sim that is not there: the set stops at its first failed task, the tasks not
    # started are not run
    served_by.clear()
    ev = GraphEvaluator(ros_node, timeout=0.5, sims=("mmpa_sim", "no_such_sim"))
    try:
        ids = ev.set_ids("test")[:40]
        with pytest.raises(ServiceTimeout, match="no_such_sim"):
            ev.run("test", ids, ["mass"], None, set(), Evaluation())
    finally:
        ev.close()
    # (every task run would make 2 trials on mmpa_sim or 1 attempt on the other each)
    assert "no_such_sim/run_trial_priority" in served_by and len(served_by) < len(ids)
