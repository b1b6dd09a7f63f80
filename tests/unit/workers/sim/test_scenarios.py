"""Scenes from a seed: touching groups for singulation (ch. 2.3.2), a single object for exploration (ch. 3.6)."""

from __future__ import annotations

import numpy as np
import pytest

from workers.sim.objects import ObjectError
from workers.sim.scenarios import Workspace, _tilt_rad, contact_graph_connected, place_single, place_touching
from workers.sim.scene import SceneConfig, SimScene


@pytest.mark.parametrize("names", [["wooden_block"] * 2, ["wooden_block"] * 5,
                                   ["wooden_block", "wooden_block_line", "wooden_block_high_texture"],
                                   ["food_box", "soap_box", "toothpaste"]])
def test_touching_scenes_are_connected_upright_and_in_the_workspace(names):
    world = SimScene(SceneConfig())
    ids = place_touching(world, names, seed=11)
    assert len(ids) == len(names) and contact_graph_connected(world, ids)
    for object_id in ids:
        pose = world.object_pose(object_id)
        assert Workspace().contains(*pose.p[:2]) and _tilt_rad(pose) < 0.2
    world.step(240)  # and they stay put
    assert contact_graph_connected(world, ids)


def _poses(ids, world):
    return np.array([np.concatenate([world.object_pose(i).p, world.object_pose(i).q]) for i in ids])


def test_the_same_seed_gives_the_same_scene_and_others_differ():
    scenes = {}
    for seed in (5, 5, 6):
        world = SimScene(SceneConfig())
        scenes.setdefault(seed, []).append(_poses(place_touching(world, ["wooden_block"] * 3, seed), world))
    assert np.array_equal(scenes[5][0], scenes[5][1])
    assert not np.allclose(scenes[5][0], scenes[6][0])


def test_a_single_object_lands_at_its_seeded_pose_in_the_workspace():
    first, second = SimScene(SceneConfig()), SimScene(SceneConfig())
    a, b = place_single(first, "tv_remote", seed=3), place_single(second, "tv_remote", seed=3)
    assert np.array_equal(first.object_pose(a).p, second.object_pose(b).p)
    assert Workspace().contains(*first.object_pose(a).p[:2])


def test_a_touching_scene_needs_two_objects():
    with pytest.raises(ObjectError, match="at least two"):
        place_touching(SimScene(SceneConfig()), ["wooden_block"], seed=0)
