"""The expert under more goals than threads: goals wait for a sim in a queue, not on
executor threads, so the running goal's trial answers are always delivered; a goal
cancelled while waiting ends at once; with no sim at all a goal ends after sim_wait;
a full queue rejects."""
from __future__ import annotations

import pytest
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from ros_testing import spin_until
from test_ilc_expert_node import goal_for, spin_future

from tail_ilc_msgs.action import LearnFeedforward

GOALS = 12  # more than the expert's 8 executor threads


@pytest.fixture
def one_sim_expert(ros2_run, ros_node):
    ros2_run("mmpa_sim", "sim")
    # patience 100: a goal runs all its max_trials (the full queue below must stay full)
    expert = ros2_run("ilc_expert", "expert", "--ros-args", "-p", "trial_timeout:=4.0",
                      "-p", "sim_nodes:=mmpa_sim", "-p", "max_waiting_goals:=14",
                      "-p", "patience:=100")
    # many goals answered at once: the goal and result answers are kept until taken
    # (rclpy's depth of 10 drops those beyond while this test is not spinning)
    deep = QoSProfile(depth=100, reliability=QoSReliabilityPolicy.RELIABLE)
    client = ActionClient(ros_node, LearnFeedforward, "/ilc_expert/learn",
                          goal_service_qos_profile=deep, result_service_qos_profile=deep,
                          cancel_service_qos_profile=deep)
    assert client.wait_for_server(timeout_sec=60), expert.output()
    assert spin_until(ros_node, lambda: "sim /mmpa_sim/run_trial: ready" in expert.output(),
                      60), expert.output()
    return expert, client


def test_more_goals_than_threads_all_learn_in_turn_on_one_sim(one_sim_expert, ros_node):
    expert, client = one_sim_expert
    pending = [client.send_goal_async(goal_for(f"train-{i:04d}", max_trials=2))
               for i in range(GOALS)]
    handles = [spin_future(ros_node, f, 30) for f in pending]
    assert all(h.accepted for h in handles)
    cancelled = handles[-1]  # still waiting: eleven goals are ahead of it on one sim
    spin_future(ros_node, cancelled.cancel_goal_async(), 20)
    results = [spin_future(ros_node, h.get_result_async(), 300) for h in handles]
    assert results[-1].status == GoalStatus.STATUS_CANCELED
    assert results[-1].result.message == "canceled while waiting for a sim"
    for res in results[:-1]:
        assert res.status == GoalStatus.STATUS_SUCCEEDED, (res.result.message,
                                                            expert.output()[-3000:])
        assert res.result.trials == 2
    assert "waits for a sim" in expert.output()
    assert "did not answer" not in expert.output()

    # a full queue rejects, the reason logged: long goals (100 trials each, patience
    # 100), so that none ends while the burst arrives (16: within the goal service's
    # burst of 14 + 8)
    over = [client.send_goal_async(goal_for(f"test-{i:04d}", max_trials=100, tolerance=0.0))
            for i in range(16)]
    handles = [spin_future(ros_node, f, 30) for f in over]
    assert sum(h.accepted for h in handles) <= 15  # one on the sim, 14 waiting
    assert spin_until(ros_node, lambda: "goal rejected: busy: 14 goals wait for a sim "
                      "(max_waiting_goals 14)" in expert.output(), 10), expert.output()[-2000:]
    for h in handles:
        if h.accepted:
            spin_future(ros_node, h.cancel_goal_async(), 20)
            spin_future(ros_node, h.get_result_async(), 300)


def test_with_no_sim_a_goal_ends_after_sim_wait(ros2_run, ros_node):
    expert = ros2_run("ilc_expert", "expert", "--ros-args", "-p", "sim_wait:=1.0",
                      "-p", "sim_nodes:=nosuch_sim")
    client = ActionClient(ros_node, LearnFeedforward, "/ilc_expert/learn")
    assert client.wait_for_server(timeout_sec=60), expert.output()
    handle = spin_future(ros_node, client.send_goal_async(goal_for("train-0001")), 30)
    res = spin_future(ros_node, handle.get_result_async(), 30)
    assert res.status == GoalStatus.STATUS_ABORTED
    assert res.result.message == ("no sim answered within sim_wait = 1.0 s "
                                  "(known: /nosuch_sim/run_trial)")


def test_a_goal_sent_before_its_sim_has_started_waits_for_it(ros2_run, ros_node):
    """A graph brought up at once: the goal is there before the sim serves (a sim needs
    a few seconds to start); it waits, says so, and learns once the sim is up."""
    expert = ros2_run("ilc_expert", "expert", "--ros-args", "-p", "sim_nodes:=mmpa_sim")
    client = ActionClient(ros_node, LearnFeedforward, "/ilc_expert/learn")
    assert client.wait_for_server(timeout_sec=60), expert.output()
    handle = spin_future(ros_node, client.send_goal_async(goal_for("train-0002",
                                                                   max_trials=2)), 30)
    assert handle.accepted
    assert spin_until(ros_node, lambda: "goal train-0002 waits for a sim (1 waiting; sims: "
                      "/mmpa_sim/run_trial)" in expert.output(), 10), expert.output()
    spin_until(ros_node, lambda: False, 6.0)  # a sim slow to start (more than 5 s)
    ros2_run("mmpa_sim", "sim")
    res = spin_future(ros_node, handle.get_result_async(), 120)
    assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.message
