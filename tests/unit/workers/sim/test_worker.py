"""The simulator worker on the in-memory bus: lockstep, determinism, commands, bad input, services."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork, QueryFailed
from schemas.sim import ArmCommand, ArmState, ListObjectsRequest, ObjectPoses, ObjectRequest, ResetRequest, SpawnRequest
from schemas.topics import ARM_COMMAND, ARM_STATE, SIM_LIST, SIM_REMOVE, SIM_RESET, SIM_SET_POSE, SIM_SPAWN, TRUTH_OBJECTS
from tests.support.processes import wait_until
from workers.sim.worker import Simulator, SimulatorConfig


class Client:
    """What a controller does: send each tick's commands, collect states and ground truth."""

    def __init__(self, **config) -> None:
        network = InMemoryNetwork()
        self.sim = Simulator(SimulatorConfig(**config))
        self.bus = InMemoryBus("simtest", "controller", network)
        self.states: dict[str, list[ArmState]] = {"l": [], "r": []}
        self.truth: list[ObjectPoses] = []
        self.ticked = threading.Condition()
        for side in "lr":
            self.bus.subscribe(ARM_STATE[side], lambda s, side=side: self._on_state(side, s))
        self.bus.subscribe(TRUTH_OBJECTS, self.truth.append)
        self.sim.attach(InMemoryBus("simtest", "sim", network))

    def _on_state(self, side: str, state: ArmState) -> None:
        with self.ticked:
            self.states[side].append(state)
            self.ticked.notify_all()

    def command(self, tick: int, right=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Tick ``tick``: the right hand's twist, the left arm still."""
        self.send(tick, right=dict(v_x_mps=right[0], v_y_mps=right[1], v_z_mps=right[2], w_z_radps=right[3]))

    def send(self, tick: int, right: dict, left: dict | None = None) -> ArmState:
        """Tick ``tick`` with the given ArmCommand fields for each arm; returns the right arm's state after it."""
        self.bus.publish(ARM_COMMAND["l"], ArmCommand(tick=tick, **(left or {})))
        self.bus.publish(ARM_COMMAND["r"], ArmCommand(tick=tick, **right))
        with self.ticked:
            self.ticked.wait_for(lambda: len(self.states["r"]) >= tick, timeout=10)
        return self.states["r"][-1]

    def close(self) -> None:
        self.sim.close()


@pytest.fixture
def client():
    clients = []

    def make(**config):
        clients.append(Client(**config))
        return clients[-1]

    yield make
    for c in clients:
        c.close()


def test_lockstep_ticks_follow_the_commands_and_the_hand_moves(client):
    c = client(seed=1, objects=["food_box"], lockstep_timeout_s=5.0)
    for tick in range(1, 31):  # 1 s at 30 Hz, right hand up at 5 cm/s
        c.command(tick, right=(0.0, 0.0, 0.05, 0.0))
    states = c.states["r"]
    assert [s.tick for s in states] == list(range(1, 31))
    assert {s.status for s in states} == {"tracking"}
    rise = states[-1].hand.position.z - states[0].hand.position.z
    assert abs(rise - 0.05 * 29 / 30) < 0.005
    assert states[-1].header.stamp_ns - states[0].header.stamp_ns == round(29 * 8 * 1e9 / 240)  # 8 steps a tick
    assert len(c.truth[-1].objects) == 1 and c.truth[-1].objects[0].name == "food_box"


def _episode(client, seed: int) -> np.ndarray:
    c = client(seed=seed, objects=["wooden_block", "wooden_block"], lockstep_timeout_s=5.0)
    for tick in range(1, 16):
        c.command(tick, right=(0.03, -0.02, 0.0, 0.1))
    hands = [[s.hand.position.x, s.hand.position.y, s.hand.position.z] for s in c.states["r"]]
    blocks = [[o.pose.position.x, o.pose.position.y, o.pose.orientation.w] for t in c.truth for o in t.objects]
    return np.array(hands + blocks)


def test_the_same_seed_and_commands_give_the_same_episode(client):
    assert np.array_equal(_episode(client, 4), _episode(client, 4))
    assert not np.array_equal(_episode(client, 4), _episode(client, 5))


def test_a_missing_command_holds_the_arm_still_and_says_why(client):
    c = client(lockstep_timeout_s=0.05)
    wait_until(lambda: len(c.states["r"]) >= 3, 10, what="ticks without commands")
    states = c.states["r"][:3]
    assert {s.status for s in states} == {"rejected"} and "no command for tick" in states[0].reason
    assert states[0].hand == states[-1].hand or np.allclose(
        [states[0].hand.position.x, states[0].hand.position.z], [states[-1].hand.position.x, states[-1].hand.position.z],
        atol=1e-4)


def test_a_malformed_command_is_counted_and_the_arm_holds_still(client):
    c = client(lockstep_timeout_s=0.2)
    c.command(1, right=(0.0, 0.0, 0.05, 0.0))
    c.bus.publish_raw(ARM_COMMAND["r"].key("simtest"), b'{"tick": 2, "v_x_mps": null}')  # what NaN becomes in JSON
    with c.ticked:
        c.ticked.wait_for(lambda: len(c.states["r"]) >= 2, timeout=10)
    assert c.states["r"][1].status == "rejected"
    assert c.sim._bus.stats.decode_errors[ARM_COMMAND["r"].key("simtest")] == 1


def test_services_place_list_move_and_remove_objects_and_refuse_bad_requests(client):
    c = client(lockstep=True, lockstep_timeout_s=0.05)
    reply = c.bus.query(SIM_SPAWN, SpawnRequest(name="soap_box", x_m=0.7, y_m=0.1), timeout_s=10)
    object_id = reply.object_ids[0]
    assert object_id.startswith("soap_box#") and [p.object_id for p in reply.placed] == [object_id]
    listing = c.bus.query(SIM_LIST, ListObjectsRequest(), timeout_s=10)
    assert len(listing.library) == 26 and "tv_remote" in listing.library
    moved = c.bus.query(SIM_SET_POSE, ObjectRequest(object_id=object_id, x_m=0.6, y_m=-0.1), timeout_s=10)
    assert abs(moved.placed[0].pose.position.x - 0.6) < 1e-3
    for bad, message in ((SpawnRequest(name="spork", x_m=0.7, y_m=0.0), "unknown object"),
                         (SpawnRequest(name="mug", x_m=3.0, y_m=0.0), "not on the table")):
        with pytest.raises(QueryFailed, match=message) as failed:
            c.bus.query(SIM_SPAWN, bad, timeout_s=10)
        assert failed.value.code == "bad_request"
    with pytest.raises(QueryFailed, match="needs x_m and y_m"):
        c.bus.query(SIM_SET_POSE, ObjectRequest(object_id=object_id), timeout_s=10)
    assert c.bus.query(SIM_REMOVE, ObjectRequest(object_id=object_id), timeout_s=10).placed == []
    with pytest.raises(QueryFailed, match="no object"):
        c.bus.query(SIM_REMOVE, ObjectRequest(object_id=object_id), timeout_s=10)
    reset = c.bus.query(SIM_RESET, ResetRequest(seed=2, objects=["wooden_block"] * 3), timeout_s=20)
    assert len(reset.placed) == 3
    assert not c.sim.done.is_set()  # still ticking after every bad request


def test_bad_configurations_fail_at_construction():
    with pytest.raises(ValueError, match="240 Hz"):
        Simulator(SimulatorConfig(physics_rate_hz=100))
    from workers.sim.pr2_model import ModelError

    with pytest.raises(ModelError, match="unknown arm"):
        Simulator(SimulatorConfig(lockstep_arms=["x"]))


def test_without_frames_during_moves_the_camera_skips_pose_moves_and_renders_right_after_them(client):
    from schemas.topics import CAMERA_DEPTH

    c = client(seed=1, objects=["food_box"], lockstep_timeout_s=5.0, render=True, camera_every_ticks=2,
               camera_during_moves=False, camera_width=160, camera_height=120)
    frames = []
    c.bus.subscribe(CAMERA_DEPTH, lambda image: frames.append(image.header.stamp_ns))
    ticks = {}
    for tick in range(1, 13):
        moving = tick in (5, 6, 7, 8)  # the right arm on its way to its ready pose, then still again
        state = c.send(tick, right=dict(ready=True) if moving else {})
        ticks[state.header.stamp_ns] = tick
    wait_until(lambda: len(frames) >= 5, 10)
    # every other tick, none during the move, the first tick after it (an odd one) at once, then every other again
    assert [ticks[stamp] for stamp in frames] == [2, 4, 9, 10, 12]


def test_a_hand_pushing_toward_the_robot_with_the_upper_arm_on_the_table_keeps_its_height(client):
    """A contact-eval push of the toothpaste (at 497457f): the right upper arm and elbow came down on the table, the
    shoulder's joints held still though their targets ran ahead, and the hand, v_z = 0 commanded, climbed 19 cm
    and passed over the carton. The held joints are taken out of the solution and the others keep the hand low."""
    sim = client(objects=[])
    robot = sim.sim.world.robot
    qpos = robot.articulation.get_qpos().copy()
    qpos[robot.arm_joint_indices("r")] = [0.08, 0.4, -0.32, -0.68, 3.45, -1.82, 0.62]  # the logged arm at the push
    with sim.sim._lock:
        robot.set_qpos(qpos)
        sim.sim.controllers["r"].desired_position = None
    for tick in range(1, 6):
        start = sim.send(tick, right=dict(v_x_mps=0.0))
    heights, statuses = [], set()
    for tick in range(6, 81):  # 2.5 s toward the robot, as the push commanded
        state = sim.send(tick, right=dict(v_x_mps=-0.047, v_y_mps=0.017))
        heights.append(state.hand.position.z)
        statuses.add(state.status)
    assert "held" in statuses
    assert max(heights) - start.hand.position.z < 0.015, f"the hand rose {max(heights) - start.hand.position.z:.3f} m"
    assert start.hand.position.x - state.hand.position.x > 0.08  # and it still went most of the 11.7 cm asked
