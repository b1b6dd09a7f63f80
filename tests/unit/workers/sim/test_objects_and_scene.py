"""The object library as data, and the table scene: validation, stability at rest, mass properties, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from workers.sim.objects import CHAPTER_OBJECTS, ObjectError, get_object, load_library, load_object
from workers.sim.scene import SceneConfig, SimScene


@pytest.fixture(scope="module")
def library():
    return load_library()


def test_every_chapters_objects_are_in_the_library_with_their_chapter(library):
    for chapter, names in CHAPTER_OBJECTS.items():
        for name in names:
            assert chapter in get_object(name, library).chapters, (chapter, name)
    assert len(CHAPTER_OBJECTS[3]) == len(CHAPTER_OBJECTS[5]) == 15 and len(CHAPTER_OBJECTS[4]) == 6


def test_the_properties_that_shape_pushes_are_there(library):
    remote = library["tv_remote"]
    assert remote.com_offset_m[0] < 0  # heavier battery end
    assert max(p.friction[0] for p in remote.parts) >= 1.0  # rubber buttons
    assert max(p.friction[0] for p in library["bowl"].parts) <= 0.3  # slides along the gripper
    for bottle in ("red_bottle", "water_bottle"):
        low, high = library[bottle].extent_m
        assert high[2] - low[2] > 2.5 * (high[0] - low[0])  # tall and narrow: topples
    low, high = library["towel"].extent_m
    assert high[2] - low[2] <= 0.03  # low


def test_the_footprint_radius_holds_every_part_at_any_heading(tmp_path, library):
    assert library["wooden_block"].footprint_radius_m == pytest.approx(np.hypot(0.05, 0.025))
    assert library["salt"].footprint_radius_m == pytest.approx(0.045)  # an upright cylinder: its radius
    path = tmp_path / "x.yaml"
    path.write_text("name: x\nmass_kg: 1\nparts: [{shape: cylinder, size_m: [0.02, 0.1], xyz_m: [0.03, 0.04, 0.05]},"
                    " {shape: box, size_m: [0.02, 0.02, 0.02], xyz_m: [-0.05, 0, 0.01]}]\n")
    assert load_object(path).footprint_radius_m == pytest.approx(0.05 + 0.02)  # the cylinder reaches farther
    for spec in library.values():  # never smaller than the box's farthest side
        low, high = spec.extent_m
        assert spec.footprint_radius_m >= max(np.abs(low[:2]).max(), np.abs(high[:2]).max()) - 1e-9, spec.name


@pytest.mark.parametrize("text, message", [
    ("name: x\nmass_kg: 1\nparts: [{shape: cone, size_m: [1]}]\n", "not one of"),
    ("name: x\nmass_kg: -1\nparts: [{shape: box, size_m: [1, 1, 1]}]\n", "mass_kg must be positive"),
    ("name: x\nmass_kg: 1\nparts: [{shape: box, size_m: [1, 1]}]\n", "3 positive numbers"),
    ("name: x\nmass_kg: 1\ncolour: red\nparts: [{shape: box, size_m: [1, 1, 1]}]\n", "colour"),
    ("name: y\nmass_kg: 1\nparts: [{shape: box, size_m: [1, 1, 1]}]\n", "differs from the file name"),
    ("name: x\nmass_kg: 1\nparts: [{shape: box, size_m: [1, 1, 1], friction: [0.2, 0.5]}]\n", "dynamic <= static"),
])
def test_invalid_object_files_name_the_problem(tmp_path, text, message):
    path = tmp_path / "x.yaml"
    path.write_text(text)
    with pytest.raises(ObjectError, match=message):
        load_object(path)


def test_unknown_objects_list_the_known_ones(library):
    with pytest.raises(ObjectError, match="unknown object 'spork'.*food_box"):
        get_object("spork", library)


def test_every_object_rests_on_the_table_with_its_mass_and_centre_of_mass(library):
    scene = SimScene(SceneConfig(), library)
    for name in sorted(library):  # one at a time at the same spot: no neighbour to lean on
        object_id = scene.spawn(name, 0.7, 0.0, 0.4)
        body = scene.objects[object_id].body
        assert np.isclose(body.mass, library[name].mass_kg, rtol=1e-5)
        start = np.asarray(scene.object_pose(object_id).p)
        scene.step(240)  # 1 s
        moved = np.linalg.norm(np.asarray(scene.object_pose(object_id).p) - start)
        assert moved < 0.005, f"{name} did not rest: moved {moved:.4f} m"
        scene.remove(object_id)
    assert not scene.objects


def test_bad_placements_are_refused():
    scene = SimScene(SceneConfig())
    with pytest.raises(ObjectError, match="not on the table"):
        scene.spawn("food_box", 0.1, 0.0)
    object_id = scene.spawn("food_box", 0.7, 0.0)
    with pytest.raises(ObjectError, match="not on the table"):
        scene.set_pose(object_id, 0.7, 3.0)
    with pytest.raises(ObjectError, match="no object 'ghost#9'"):
        scene.remove("ghost#9")
    with pytest.raises(ValueError, match="1/240"):
        SimScene(SceneConfig(timestep_s=1 / 100))


def _collision_run() -> np.ndarray:
    scene = SimScene(SceneConfig())
    ids = [scene.spawn("food_box", 0.6, 0.0), scene.spawn("soap_box", 0.77, 0.02, 0.3),
           scene.spawn("red_bottle", 0.9, -0.05)]
    scene.objects[ids[0]].body.set_linear_velocity([1.0, 0.0, 0.0])  # slides ~13 cm: into the soap box
    trajectory = []
    for _ in range(240):
        scene.step()
        trajectory.append([np.concatenate([scene.object_pose(i).p, scene.object_pose(i).q]) for i in ids])
    return np.array(trajectory)


def test_the_same_actions_give_identical_trajectories():
    first, second = _collision_run(), _collision_run()
    assert np.abs(first[-1, 1, :3] - first[0, 1, :3]).max() > 0.01  # the collision really moved the soap box
    assert np.array_equal(first, second)


def test_a_reset_puts_the_torso_head_and_arms_where_a_fresh_scene_has_them():
    """The joints are held where a reset teleports them, so a reset that kept what a push had moved would keep it
    for good (measured: the forearm pressed on the table by a fingertip push lifted the torso, and the Kinect on it,
    1.7 cm, every later reset of the cell held it there, and over a contact-eval cell the camera rose up to 3.3 cm;
    the same push after a reset then started from another view of the table than in a fresh cell). A reset puts
    the torso, the head and the arms exactly where a fresh scene has them, the arms' IK solved from that posture."""
    scene = SimScene(SceneConfig())
    scene.arms_to_ready()
    fresh = scene.robot.articulation.get_qpos().copy()
    displaced = fresh.copy()
    for joint, offset in (("torso_lift_joint", 0.017), ("head_tilt_joint", 0.002), ("head_pan_joint", -0.003)):
        displaced[scene.robot.joint_index[joint]] += offset
    displaced[scene.robot.arm_joint_indices("l")] += 0.05
    scene.robot.set_qpos(displaced)  # as a push leaves the robot: the joints held where they are
    scene.arms_to_ready()
    assert np.array_equal(scene.robot.articulation.get_qpos(), fresh)
    assert np.array_equal(scene.robot.targets, fresh.astype(float))
