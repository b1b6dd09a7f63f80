"""Loading the prepared PR2 into a SAPIEN scene: fixed base, joint drives, no self-collision.

Self-collision is masked: the simplified boxes of neighbouring links (shoulder and torso, upper arm and shoulder)
overlap at the zero pose, and pushing needs the robot to touch the world, not itself. Every robot shape shares one
bit of SAPIEN's third collision group, and shapes that share a bit there never collide.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sapien

from workers.sim.pr2_model import ModelError, PR2ModelOptions, arm_joint_names, write_pr2_urdf

ROBOT_COLLISION_BIT = 1 << 29


@dataclass(frozen=True)
class DriveGains:
    """PD gains of the joint drives (SAPIEN force mode): stiffness N·m/rad (N/m), damping N·m·s/rad, force limit."""

    stiffness: float = 2000.0
    damping: float = 100.0
    force_limit: float = 1000.0


class PR2:
    """The PR2 articulation in a scene, with joints found by name.

    Args:
        scene: A SAPIEN scene (physics-only or rendering).
        options: How the model is prepared (`PR2ModelOptions`).
        gains: Drive gains for every active joint.
        model_dir: Where the prepared URDF is written (a cache directory by default).
    """

    def __init__(self, scene: sapien.Scene, options: PR2ModelOptions = PR2ModelOptions(),
                 gains: DriveGains = DriveGains(), model_dir: Path | None = None) -> None:
        loader = scene.create_urdf_loader()
        loader.fix_root_link = True
        self.articulation = loader.load(str(write_pr2_urdf(options, model_dir)))
        self.joints = {joint.get_name(): joint for joint in self.articulation.get_active_joints()}
        self.joint_index = {name: i for i, name in enumerate(self.joints)}
        self.links = {link.get_name(): link for link in self.articulation.get_links()}
        for link in self.articulation.get_links():
            for shape in link.get_collision_shapes():
                groups = list(shape.get_collision_groups())
                groups[2] |= ROBOT_COLLISION_BIT
                shape.set_collision_groups(groups)
        for joint in self.joints.values():
            joint.set_drive_property(stiffness=gains.stiffness, damping=gains.damping,
                                     force_limit=gains.force_limit, mode="force")
        self.set_qpos(np.zeros(len(self.joints)))

    def arm_joint_indices(self, side: str) -> list[int]:
        """Indices into qpos of the seven arm joints of ``side`` (``l`` or ``r``)."""
        names = arm_joint_names(side)
        missing = [n for n in names if n not in self.joint_index]
        if missing:
            raise ModelError(f"the loaded model lacks arm joints {missing}")
        return [self.joint_index[n] for n in names]

    def set_qpos(self, qpos: np.ndarray) -> None:
        """Teleports the joints to ``qpos`` and holds them there (drive targets)."""
        qpos = np.asarray(qpos, dtype=np.float32)
        self.articulation.set_qpos(qpos)
        self.articulation.set_qvel(np.zeros_like(qpos))
        for joint, target in zip(self.joints.values(), qpos):
            joint.set_drive_target(float(target))

    def set_joint(self, name: str, value: float) -> None:
        """Teleports one joint (the torso height, the head tilt) and holds it."""
        qpos = self.articulation.get_qpos().copy()
        qpos[self.joint_index[name]] = value
        self.set_qpos(qpos)

    def compensate_gravity(self) -> None:
        """Applies gravity and Coriolis compensation; call before every physics step."""
        self.articulation.set_qf(self.articulation.compute_passive_force(gravity=True, coriolis_and_centrifugal=True))

    def link_pose(self, name: str) -> sapien.Pose:
        """The world pose of link ``name``."""
        try:
            return self.links[name].entity_pose
        except KeyError:
            raise ModelError(f"the model has no link {name!r}") from None
