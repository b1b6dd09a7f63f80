"""The main job's episode client: another push from where the last one left the object, while pushes end short."""

import pytest

from bus import InMemoryBus, InMemoryNetwork
from schemas.control import BehaviourResult
from schemas.geometry import Pose
from schemas.sim import ObjectPose, SimReply
from schemas.topics import CONTROL_BEHAVIOUR, SIM_LIST, SIM_RESET, SIM_SPAWN
from workers.executor.episode import EpisodeConfig, run_episode


def _stack(outcomes: list[str]) -> tuple[InMemoryBus, list]:
    """A bus whose simulator and executor are stand-ins; the executor answers ``outcomes`` in turn and keeps the
    requests it got."""
    network = InMemoryNetwork()
    stand_in = InMemoryBus("c", "stand-in", network)
    placed = SimReply(placed=[ObjectPose(object_id="food_box#1", name="food_box", pose=Pose())],
                      object_ids=["food_box#1"])
    stand_in.serve(SIM_LIST, lambda request: placed)
    stand_in.serve(SIM_RESET, lambda request: SimReply())
    stand_in.serve(SIM_SPAWN, lambda request: placed)
    requests = []

    def behave(request):
        requests.append(request)
        outcome = outcomes[len(requests) - 1]
        return BehaviourResult(success=outcome == "success", outcome=outcome, arm="l", position_error_m=0.02)

    stand_in.serve(CONTROL_BEHAVIOUR, behave)
    stand_in.declare_alive("executor")
    return InMemoryBus("c", "episode", network), requests


@pytest.mark.parametrize("short", ["too_far", "off_goal_at_rest"])
def test_a_push_that_ends_short_is_followed_by_another_each_its_own_episode(short):
    bus, requests = _stack([short, "success"])
    result = run_episode(bus, EpisodeConfig(wait_s=5.0, pushes=3))
    assert result.outcome == "success"
    assert [r.episode_id for r in requests] == ["episode/food_box", "episode/food_box/push-2"]
    assert [r.labels["push"] for r in requests] == ["1", "2"]


def test_pushes_stop_at_the_limit_and_the_last_result_is_returned():
    bus, requests = _stack(["not_between", "no_object", "timeout", "success"])
    assert run_episode(bus, EpisodeConfig(wait_s=5.0, pushes=3)).outcome == "timeout"
    assert len(requests) == 3


@pytest.mark.parametrize("outcome", ["unreachable", "blocked", "no_placement"])
def test_a_behaviour_that_never_ran_is_not_asked_again(outcome):
    bus, requests = _stack([outcome, "success"])
    assert run_episode(bus, EpisodeConfig(wait_s=5.0, pushes=3)).outcome == outcome
    assert len(requests) == 1


def test_fewer_than_one_push_is_a_clear_error():
    bus, requests = _stack(["success"])
    with pytest.raises(ValueError, match="pushes must be at least 1"):
        run_episode(bus, EpisodeConfig(wait_s=5.0, pushes=0))
    assert requests == []
