"""Scenes from a seed: touching groups for singulation (ch. 2.3.2), a single object for exploration (ch. 3.6)."""

from __future__ import annotations

import numpy as np
import pytest

from workers.sim.objects import ObjectError
from workers.sim.scenarios import (Workspace, _tilt_rad, contact_graph_connected, draw_apart, place_single,
                                   place_touching)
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


def test_objects_are_drawn_apart_and_none_may_end_on_another():
    rng = np.random.default_rng(0)
    radii = [0.09, 0.065, 0.056, 0.056, 0.054, 0.045]
    poses = draw_apart(rng, Workspace(0.50, 0.77, -0.25, 0.25), radii)
    for i in range(len(radii)):
        for j in range(i):
            assert np.hypot(poses[i][0] - poses[j][0], poses[i][1] - poses[j][1]) >= radii[i] + radii[j]
    assert draw_apart(rng, Workspace(0.6, 0.65, 0.0, 0.05), [0.05, 0.05]) is None  # no room for the second
    # Two blocks drawn 8 mm apart, as this seed did before the draws kept apart, popped one onto the other.
    world = SimScene(SceneConfig())
    ids = place_touching(world, ["wooden_block", "wooden_block_low_texture"], 2008856762,
                         Workspace(0.55, 0.72, -0.20, 0.20))
    assert contact_graph_connected(world, ids)
    assert all(world.object_pose(i).p[2] <= world.config.table_height_m + 0.003 for i in ids)
