"""The prepared PR2: what is stripped and added, and its kinematics against the PR2's published dimensions."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sapien

from workers.sim.pr2_model import HULL_COLLISION_LINKS, ModelError, PR2ModelOptions, arm_joint_names, build_pr2_urdf
from workers.sim.robot import DriveGains, PR2

# the torso driven as the arms' joints are, as before its own gains
ARM_GAINS_ON_THE_TORSO = DriveGains(torso_stiffness=DriveGains().stiffness, torso_damping=DriveGains().damping,
                                    torso_force_limit=DriveGains().force_limit)


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])  # physics only: no renderer, no Vulkan
    scene.set_timestep(1 / 240)
    return scene, PR2(scene, model_dir=tmp_path_factory.mktemp("models"))


def test_the_prepared_urdf_loads_in_sapien_and_has_what_pushing_needs():
    urdf = ET.fromstring(build_pr2_urdf())
    assert urdf.find("transmission") is None and urdf.find("gazebo") is None
    assert urdf.find("link/visual") is None
    shapes = {link.get("name"): {geometry[0].tag for geometry in link.iter("geometry")} for link in urdf.iter("link")}
    hulls = {f"{side}_{name}" for side in "lr" for name in HULL_COLLISION_LINKS}
    assert {name for name, tags in shapes.items() if tags} >= hulls  # visuals are gone: all collision
    assert all(shapes[name] == {"mesh"} for name in hulls)  # the arm's links SAPIEN loads as their convex hulls
    assert all(tags <= {"box"} for name, tags in shapes.items() if name not in hulls)
    assert urdf.find("joint[@name='laser_tilt_mount_joint']").get("type") == "fixed"
    names = {link.get("name") for link in urdf.findall("link")}
    assert {"head_mount_link", "head_mount_kinect_rgb_link", "head_mount_kinect_rgb_optical_frame",
            "head_mount_kinect_ir_optical_frame"} <= names
    assert "package://" not in build_pr2_urdf(PR2ModelOptions(visuals=True))


def test_bad_options_fail_clearly():
    with pytest.raises(ModelError, match="no such joint"):
        build_pr2_urdf(PR2ModelOptions(fixed_joints=("elbow_of_nobody",)))
    with pytest.raises(ModelError, match="unknown arm"):
        arm_joint_names("middle")


def test_both_arms_have_seven_joints(robot):
    _, pr2 = robot
    for side in "lr":
        assert len(pr2.arm_joint_indices(side)) == 7
    assert "torso_lift_joint" in pr2.joints and "head_tilt_joint" in pr2.joints


@pytest.mark.parametrize("torso_m", [0.0, 0.3])
def test_zero_pose_frames_match_the_facts(robot, torso_m):
    _, pr2 = robot
    pr2.set_qpos(np.zeros(len(pr2.joints)))
    pr2.set_joint("torso_lift_joint", torso_m)
    expected = {
        "l_gripper_tool_frame": (0.951, 0.188, 0.7907), "r_gripper_tool_frame": (0.951, -0.188, 0.7907),
        "head_mount_kinect_rgb_optical_frame": (-0.1461, -0.0175, 1.4641),
        "head_mount_kinect_ir_optical_frame": (-0.1461, 0.0225, 1.4641),
    }
    for link, (x, y, z) in expected.items():
        assert np.allclose(pr2.link_pose(link).p, (x, y, z + torso_m), atol=1e-3), link


def test_tilting_the_head_swings_the_kinect_forward_and_down(robot):
    _, pr2 = robot
    pr2.set_qpos(np.zeros(len(pr2.joints)))
    pr2.set_joint("head_tilt_joint", 0.5)
    optical = pr2.link_pose("head_mount_kinect_rgb_optical_frame")
    assert np.allclose(optical.p, (0.012, -0.0175, 1.499), atol=2e-3)
    view = optical.to_transformation_matrix()[:3, 2]  # the optical frame looks along its z axis
    assert np.allclose(view, (0.878, 0.0, -0.479), atol=2e-3)


def test_the_drives_hold_a_pose_without_self_collision(robot):
    scene, pr2 = robot
    pr2.set_qpos(np.zeros(len(pr2.joints)))
    for _ in range(480):  # 2 s at 240 Hz
        pr2.compensate_gravity()
        scene.step()
    assert np.abs(pr2.articulation.get_qpos()).max() < 1e-3


@pytest.mark.parametrize("gains, holds", [(DriveGains(), True), (ARM_GAINS_ON_THE_TORSO, False)])
def test_the_torso_holds_its_height_when_the_table_pushes_the_arm_up(tmp_path, gains, holds):
    """A forearm or upper arm pressed on the table pushes the robot up (measured: 1.7 cm of torso lift on the arms'
    gains, kept for good as a reset holds the joints where they are). The torso's drive, as stiff as the PR2's
    spindle, holds it within a millimetre under 100 N up on the shoulder; on the arms' gains it gives way."""
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.set_timestep(1 / 240)
    pr2 = PR2(scene, gains=gains, model_dir=tmp_path)
    pr2.set_qpos(np.zeros(len(pr2.joints)))
    pr2.set_joint("torso_lift_joint", 0.2)
    shoulder = pr2.links["l_shoulder_pan_link"]
    for _ in range(240):  # 1 s
        pr2.compensate_gravity()
        shoulder.add_force_torque([0.0, 0.0, 100.0], [0.0, 0.0, 0.0])
        scene.step()
    lift = float(pr2.articulation.get_qpos()[pr2.joint_index["torso_lift_joint"]]) - 0.2
    assert abs(lift) < 1e-3 if holds else lift > 0.01
