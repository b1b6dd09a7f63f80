"""The executor closing the loop on one in-memory bus with the rendering simulator, the segmenter and the tracker:
the food box pushed 0.2 m, a pull, bad requests.

Success is what the executor saw through its proxy (epsilon 0.02 m), as in the thesis, whose robot had no other
measure, and then saw again with the object at rest once the hand had left (``off_goal_at_rest`` when it was not
within epsilon then); the tests also check the ground truth. The centroid proxy sits 1.5 to 2 cm from the food
box's true centre (its visible side faces pull it toward the camera; `pushlab eval perception`), and the overhead
hand hides the box's near side while it pushes, which pulls the centroid further (measured: the box ends 4.8 cm
from the goal in truth with centroid alignment, 3.5 cm with MPC, while the proxy reports 1.9 cm under the hand,
and over 2 cm at rest). With the bounding-box proxy (0.1 cm off when unoccluded) the true error is within epsilon
(measured 1.7 cm).
"""

from __future__ import annotations

import math

import pytest

from bus import InMemoryBus, InMemoryNetwork, QueryFailed
from schemas.control import BehaviourRequest
from schemas.topics import CONTROL_BEHAVIOUR, CONTROL_PLAN, CONTROL_STEP, EPISODE
from workers.executor.worker import Executor
from workers.experiments.cell import HALF_RESOLUTION, Cell

CENTROID_BIAS_M = 0.03  # the centroid proxy's error on the food box under the pushing hand, 2.4 to 2.9 cm measured


class Rig(Cell):
    """An experiment cell that also keeps the control records of the last behaviour."""

    def __init__(self) -> None:
        super().__init__(["centroid", "bounding_box"])
        self.records, self.plans, self.episodes = [], [], []
        self.bus.subscribe(CONTROL_STEP, self.records.append)
        self.bus.subscribe(CONTROL_PLAN, self.plans.append)
        self.bus.subscribe(EPISODE, self.episodes.append)

    def run(self, name: str, x: float, y: float, **request):
        self.place(name, x, y, 0.1)
        self.records.clear()
        self.plans.clear()
        self.episodes.clear()
        result = self.bus.query(CONTROL_BEHAVIOUR, BehaviourRequest(**request), timeout_s=900)
        return result, self.truth["pose"].position


@pytest.fixture(scope="module")
def rig():
    rig = Rig()
    yield rig
    rig.sim.close()


@pytest.mark.parametrize("controller", ["centroid_alignment", "mpc"])
def test_the_food_box_pushed_0_2_m_ends_within_epsilon_of_the_goal(rig, controller):
    result, truth = rig.run("food_box", 0.7, 0.1, goal_x_m=0.7, goal_y_m=-0.1, proxy="centroid",
                            controller=controller, primitive="overhead_push")
    assert result.stopped_error_m < 0.02 and result.at_rest, result  # the monitor's success, under the hand
    assert result.outcome == ("success" if result.position_error_m < 0.02 else "off_goal_at_rest"), result
    assert result.arm == "l" and result.retreated
    assert math.hypot(truth.x - 0.7, truth.y + 0.1) < 0.02 + CENTROID_BIAS_M, truth
    assert rig.records and rig.records[0].controller == controller and rig.records[-1].behaviour_id >= 1
    # the behaviour is an episode in the log, with its plan, and every tick says how old its state is
    assert [e.event for e in rig.episodes] == ["start", "end"] and rig.episodes[1].labels["outcome"] == result.outcome
    assert rig.episodes[1].labels["arm"] == "l" and rig.episodes[0].labels["controller"] == controller
    assert len(rig.plans) == 1 and rig.plans[0].behaviour_id == rig.records[0].behaviour_id
    assert rig.plans[0].contact.y > rig.plans[0].object.y_m  # the far side from the goal, which lies toward -y
    assert all(0.0 <= r.age_s <= 1 / 15 + 1e-6 for r in rig.records) and len({r.age_s > 0 for r in rig.records}) == 2
    if controller == "mpc":
        assert all(r.predicted is not None and len(r.predicted) == 6 for r in rig.records)


def test_with_an_unbiased_proxy_the_true_error_is_within_epsilon(rig):
    result, truth = rig.run("food_box", 0.7, 0.1, goal_x_m=0.7, goal_y_m=-0.1, proxy="bounding_box",
                            controller="centroid_alignment", primitive="overhead_push")
    assert result.success and math.hypot(truth.x - 0.7, truth.y + 0.1) < 0.02, (result, truth)


def test_a_pull_moves_an_object_toward_the_robot(rig):
    result, truth = rig.run("tv_remote", 0.68, -0.15, goal_x_m=0.5, goal_y_m=-0.15, proxy="centroid",
                            controller="direct_goal_pull", primitive="gripper_pull")
    assert result.outcome in ("success", "off_goal_at_rest", "not_moving", "timeout"), result
    assert truth.x < 0.68 - 0.05, truth  # it came at least 5 cm toward the robot


def test_a_small_bottle_under_the_reaching_arm_is_met_by_both_fingers_and_tracked_through_the_gaps():
    # At the experiments' camera setup the left forearm, reaching across the medicine bottle (4.4 cm) to push it
    # left, leaves 14-19 of its 196 voxels in view and for a few frames none. Before, the wide-open fingers passed
    # either side of it, and the held hand kept it hidden until `no_object`; now it goes 18 cm toward the goal.
    cell = Cell(["bounding_box"], camera=HALF_RESOLUTION)
    try:
        x, y = 0.593, -0.017
        cell.place("medicine_bottle", x, y, 0.1)
        result, _, final, _ = cell.attempt(BehaviourRequest(goal_x_m=0.62, goal_y_m=0.2, proxy="bounding_box",
                                                            controller="centroid_alignment", primitive="overhead_push",
                                                            arm="l"))
    finally:
        cell.close()
    assert result.duration_s > 2.0, result
    assert final[1] > y + 0.12, (result, final)


@pytest.mark.parametrize("request_fields, message", [
    (dict(controller="pid"), "unknown controller"),
    (dict(proxy="hull"), "unknown proxy"),
    (dict(primitive="poke"), "unknown primitive"),
    (dict(controller="direct_goal_pull", primitive="overhead_push"), "drives gripper_pull"),
    (dict(controller="spin_correction", proxy="centroid"), "needs an orientation"),
    (dict(arm="x"), "unknown arm"),
    (dict(epsilon_m=0.0), "positive"),
])
def test_bad_requests_get_a_bad_request_reply_naming_the_problem(request_fields, message):
    network = InMemoryNetwork()
    Executor().attach(InMemoryBus("bad", "executor", network))
    client = InMemoryBus("bad", "client", network)
    with pytest.raises(QueryFailed, match=message) as failed:
        client.query(CONTROL_BEHAVIOUR, BehaviourRequest(goal_x_m=0.8, goal_y_m=0.0, **request_fields), timeout_s=10)
    assert failed.value.code == "bad_request"
