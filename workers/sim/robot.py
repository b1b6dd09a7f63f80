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

from workers.arm.gripper import GRIPPER_MAX_WIDTH_M
from workers.sim.cartesian_control import CartesianControlConfig, CartesianVelocityController
from workers.sim.pr2_model import (ARM_EFFORT_LIMITS, ARM_SPEED_LIMITS, COLLISION_BOXES, ModelError,
                                   PR2ModelOptions, arm_joint_names, write_pr2_urdf)

ROBOT_COLLISION_BIT = 1 << 29

# Arms folded to the sides, out of the camera's view of the table (shoulder pan, lift, upper-arm roll, elbow, forearm
# roll, wrist flex, wrist roll).
TUCKED_ARMS = {"l": (1.2, 1.0, 1.6, -2.0, 0.0, -0.5, 0.0), "r": (-1.2, 1.0, -1.6, -2.0, 0.0, -0.5, 0.0)}


@dataclass(frozen=True)
class DriveGains:
    """PD gains of the joint drives (SAPIEN force mode).

    Attributes:
        stiffness: N·m/rad (N/m for the torso and the fingers).
        damping: N·m·s/rad (N·s/m).
        force_limit: N·m (N) for every joint but the arms', whose limits are the PR2's (`ARM_EFFORT_LIMITS`).
        finger_stiffness: N/m of each prismatic finger.
        finger_damping: N·s/m of each finger.
        finger_force_limit: N each finger squeezes with at most.
        torso_stiffness: N/m of the torso lift, stiff as the PR2's spindle drive: with the arms' gains, a forearm
            or upper arm pressed on the table lifted the torso 1.7 cm, and with it the Kinect, for good (a reset
            holds the joints where they are).
        torso_damping: N·s/m of the torso lift.
        torso_force_limit: N the torso lift gives at most.
    """

    stiffness: float = 2000.0
    damping: float = 100.0
    force_limit: float = 1000.0
    finger_stiffness: float = 2000.0
    finger_damping: float = 50.0
    finger_force_limit: float = 50.0
    torso_stiffness: float = 1e6
    torso_damping: float = 2e4
    torso_force_limit: float = 1e5


def gripper_joint_names(side: str) -> tuple[str, str]:
    """The two prismatic finger joints of ``side`` (each at half the gripper width)."""
    arm_joint_names(side)  # validates the side
    return f"{side}_gripper_l_finger_joint", f"{side}_gripper_r_finger_joint"



# Fixed IK seeds for the right arm (the left arm mirrors them: joints about z and x change sign).
_SEEDS_R = ((-0.88, 0.552, -1.573, -2.036, 2.967, -1.17, -1.922), (-0.3, 0.4, 0.0, -1.6, 0.0, -0.9, 0.0),
            (-1.0, 0.2, -1.0, -1.2, 1.5, -1.0, 0.0), (0.0, 0.8, -0.5, -2.0, 0.0, -0.5, 0.0))
_MIRROR = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


MAX_LEAD_RAD = 0.05  # how far an arm joint's drive target may run ahead of the joint (`PR2.apply_arm_velocities`)
# a still joint whose target leads it by this share of MAX_LEAD_RAD is held back (0.8 let the hand rise 1.6 cm,
# the upper arm on the table, before its shoulder was held, once the stiff torso no longer gave way: 1.1 cm at 0.6)
HELD_LEAD_SHARE = 0.6
HELD_SPEED_RADPS = 0.05  # "still": slower than this


def table_clearance(table_height_m: float) -> dict[str, float]:
    """`PR2.arm_ik`'s height limits for a pose reached over a table: the elbow's, forearm's and wrist's frames 2 cm
    above it (beside a level hand the wrist comes that low) and the bulky upper arm's and elbow's collision boxes
    1 cm above it (measured: IK solutions whose elbow frame was 4.5 to 10 cm over the table had the upper arm's
    box on the table, which stalled the joint-space approach). The forearm's box, the whole forearm's bounding
    box, is not checked: it would rule out every level hand near the table, which the real forearm, thinner at
    the wrist, allows."""
    return dict(links_above_z=table_height_m + 0.02, elbow_above_z=table_height_m + 0.01)


# The right arm's soft joint limits (ROS pr2_description; continuous joints over a full turn), for the random seeds.
_SEED_RANGES_R = ((-2.135, 0.565), (-0.354, 1.296), (-3.75, 0.65), (-2.121, -0.15), (-np.pi, np.pi), (-2.0, -0.1),
                  (-np.pi, np.pi))
_RANDOM_SEEDS_R = np.random.default_rng(20140101).uniform(*np.array(_SEED_RANGES_R).T, size=(40, 7))


def ik_seeds(side: str) -> list[np.ndarray]:
    """Arm poses of ``side`` that `PR2.arm_ik` starts from: four fixed ones that cover the table between them,
    then 40 spread over the joint ranges (fixed too). The 7-joint arm reaches most hand poses in many ways, and
    only some keep the elbow off the table: with the four alone, a level hand 2-5 cm over the table (a sweep's)
    was placed in 0-3 % of the experiments' pushes, with all of them in 58-63 % (measured)."""
    arm_joint_names(side)  # validates the side
    return [np.asarray(seed) * (_MIRROR if side == "l" else 1.0) for seed in (*_SEEDS_R, *_RANDOM_SEEDS_R)]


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
        self._arm_indices: dict[str, list[int]] = {}
        self._joint_list = list(self.joints.values())
        self.links = {link.get_name(): link for link in self.articulation.get_links()}
        for link in self.articulation.get_links():
            for shape in link.get_collision_shapes():
                groups = list(shape.get_collision_groups())
                groups[2] |= ROBOT_COLLISION_BIT
                shape.set_collision_groups(groups)
        efforts = {f"{side}_{name}": effort for side in "lr" for name, effort in
                   zip((n.removeprefix("l_") for n in arm_joint_names("l")), ARM_EFFORT_LIMITS)}
        fingers = {name for side in "lr" for name in gripper_joint_names(side)}
        for name, joint in self.joints.items():
            if name in fingers:
                joint.set_drive_property(stiffness=gains.finger_stiffness, damping=gains.finger_damping,
                                         force_limit=gains.finger_force_limit, mode="force")
            elif name == "torso_lift_joint":
                joint.set_drive_property(stiffness=gains.torso_stiffness, damping=gains.torso_damping,
                                         force_limit=gains.torso_force_limit, mode="force")
            else:
                joint.set_drive_property(stiffness=gains.stiffness, damping=gains.damping,
                                         force_limit=efforts.get(name, gains.force_limit), mode="force")
        self._kinematics = self.articulation.create_pinocchio_model()
        self._link_index = {link.get_name(): i for i, link in enumerate(self.articulation.get_links())}
        self.targets = np.zeros(len(self.joints))
        self.set_qpos(np.zeros(len(self.joints)))

    def arm_joint_indices(self, side: str) -> list[int]:
        """Indices into qpos of the seven arm joints of ``side`` (``l`` or ``r``)."""
        indices = self._arm_indices.get(side)
        if indices is None:
            names = arm_joint_names(side)
            missing = [n for n in names if n not in self.joint_index]
            if missing:
                raise ModelError(f"the loaded model lacks arm joints {missing}")
            indices = self._arm_indices[side] = [self.joint_index[n] for n in names]
        return list(indices)  # a copy: the cache is asked every physics substep and must not be changed by a caller

    def gripper_joint_indices(self, side: str) -> list[int]:
        """Indices into qpos of the two finger joints of ``side``."""
        names = gripper_joint_names(side)
        missing = [n for n in names if n not in self.joint_index]
        if missing:
            raise ModelError(f"the loaded model lacks the prismatic fingers {missing} (PR2ModelOptions.parallel_gripper)")
        return [self.joint_index[n] for n in names]

    def gripper_width(self, side: str) -> float:
        """The gap between the finger pads of ``side``, m."""
        return float(sum(self.articulation.get_qpos()[self.gripper_joint_indices(side)]))

    def command_gripper(self, side: str, width_m: float) -> None:
        """Drives the fingers of ``side`` toward a gap of ``width_m`` (0 closes; at most `GRIPPER_MAX_WIDTH_M`).

        Raises:
            ValueError: the width is not a finite number within [0, GRIPPER_MAX_WIDTH_M].
        """
        if not np.isfinite(width_m) or not 0.0 <= width_m <= GRIPPER_MAX_WIDTH_M + 1e-9:
            raise ValueError(f"a gripper width is within [0, {GRIPPER_MAX_WIDTH_M:g}] m, got {width_m!r}")
        for index in self.gripper_joint_indices(side):
            self.targets[index] = width_m / 2
            self._joint_list[index].set_drive_target(width_m / 2)

    def set_qpos(self, qpos: np.ndarray) -> None:
        """Teleports the joints to ``qpos`` and holds them there (drive targets)."""
        qpos = np.asarray(qpos, dtype=np.float32)
        self.articulation.set_qpos(qpos)
        self.articulation.set_qvel(np.zeros_like(qpos))
        self.targets = qpos.astype(float)
        for joint, target in zip(self.joints.values(), qpos):
            joint.set_drive_target(float(target))
            joint.set_drive_velocity_target(0.0)

    @staticmethod
    def hand_link(side: str) -> str:
        """The hand frame of ``side``: the gripper tool frame, 0.18 m in front of the palm."""
        arm_joint_names(side)  # validates the side
        return f"{side}_gripper_tool_frame"

    def hand_jacobian(self, side: str, qpos: np.ndarray | None = None) -> np.ndarray:
        """The 6 x 7 Jacobian of the hand point (linear rows first) in the root frame, for the arm's joints, at the
        articulation's joint positions ``qpos`` (the current ones when not given).

        SAPIEN 3.0's linear rows (``get_link_jacobian(i, local=False)``) give the velocity of the point at the root
        origin; the hand point's is v - p x w, so the rows are corrected by -[p]x times the angular rows.
        """
        q = self.articulation.get_qpos() if qpos is None else qpos
        index = self._link_index[self.hand_link(side)]
        self._kinematics.compute_full_jacobian(q)
        jacobian = np.array(self._kinematics.get_link_jacobian(index, local=False), dtype=float)
        px, py, pz = self.link_pose(self.hand_link(side)).p
        skew = np.array([[0.0, -pz, py], [pz, 0.0, -px], [-py, px, 0.0]])
        jacobian[:3] -= skew @ jacobian[3:]
        return jacobian[:, self.arm_joint_indices(side)]

    def arm_controller(self, side: str, posture: np.ndarray | None = None,
                       config: CartesianControlConfig = CartesianControlConfig()) -> CartesianVelocityController:
        """A Cartesian velocity controller for ``side`` with this model's joint limits (posture: the current pose)."""
        indices = self.arm_joint_indices(side)
        joints = [self._joint_list[i] for i in indices]
        limits = np.array([joint.get_limits()[0] for joint in joints], dtype=float)
        current = self.articulation.get_qpos()[indices].astype(float)
        return CartesianVelocityController(lower=limits[:, 0], upper=limits[:, 1],
                                           speed_limits=np.array(ARM_SPEED_LIMITS),
                                           posture=current if posture is None else np.asarray(posture, dtype=float),
                                           joint_names=arm_joint_names(side), config=config)

    def arm_ik(self, side: str, target: sapien.Pose, seeds: list[np.ndarray], tolerance_m: float = 0.002,
               margin_rad: float = 0.02, links_above_z: float | None = None,
               elbow_above_z: float | None = None) -> np.ndarray | None:
        """Arm joint positions that put the hand at ``target`` (root frame) within the joint limits, or None.

        Pinocchio's solver ignores joint limits, so each seed's solution is checked (continuous joints wrapped to
        [-pi, pi)) and the first one inside every limit by ``margin_rad``, with its position error below
        ``tolerance_m``, is returned. With ``links_above_z``, the elbow, forearm and wrist must also be above that
        height, and with ``elbow_above_z`` the upper arm's and elbow's collision boxes wholly above that one (an arm
        that starts inside the table is thrown out of it by the physics; one whose path passes through it is stopped
        there).
        """
        indices = self.arm_joint_indices(side)
        limits = np.array([self._joint_list[i].get_limits()[0] for i in indices], dtype=float)
        continuous = ~np.isfinite(limits).all(axis=1)
        mask = np.zeros(len(self.joints), dtype=np.int32)
        mask[indices] = 1
        hand = self._link_index[self.hand_link(side)]
        q = self.articulation.get_qpos().astype(float)
        for seed in seeds:
            q[indices] = seed
            solution, converged, error = self._kinematics.compute_inverse_kinematics(
                hand, target, initial_qpos=q, active_qmask=mask, max_iterations=300)
            arm = np.asarray(solution, dtype=float)[indices]
            arm[continuous] = (arm[continuous] + np.pi) % (2 * np.pi) - np.pi
            inside = np.all((arm >= limits[:, 0] + margin_rad) | continuous) and np.all(
                (arm <= limits[:, 1] - margin_rad) | continuous)
            if converged and inside and np.linalg.norm(np.asarray(error)[:3]) < tolerance_m:
                if links_above_z is None or self._arm_above(side, np.asarray(solution, dtype=float), links_above_z,
                                                            elbow_above_z):
                    return arm
        return None

    def _arm_above(self, side: str, q: np.ndarray, z: float, boxes_z: float | None) -> bool:
        self._kinematics.compute_forward_kinematics(q)
        pose = lambda name: self._kinematics.get_link_pose(self._link_index[f"{side}_{name}"])  # noqa: E731
        if any(pose(name).p[2] <= z for name in ("elbow_flex_link", "forearm_link", "wrist_flex_link")):
            return False
        for name in () if boxes_z is None else ("upper_arm_link", "elbow_flex_link"):  # every box corner
            low, high = COLLISION_BOXES[name]
            corners = np.array([[x, y, w] for x in (low[0], high[0]) for y in (low[1], high[1])
                                for w in (low[2], high[2])])
            link = pose(name)
            if np.min(corners @ link.to_transformation_matrix()[2, :3] + link.p[2]) <= boxes_z:
                return False
        return True

    def held_back(self, side: str, qpos: np.ndarray | None = None) -> np.ndarray:
        """Which of ``side``'s arm joints something holds back (the table under the upper arm, an object, the
        effort limit), and which way: +1 where the drive target leads the joint upward by nearly `MAX_LEAD_RAD`
        and the joint is still, -1 the same downward, 0 elsewhere (`CartesianVelocityController.step`'s ``held``).
        A joint that lags its target while moving, as the heavy shoulder does in a fast move, is not held."""
        indices = self.arm_joint_indices(side)
        lead = self.targets[indices] - (self.articulation.get_qpos() if qpos is None else qpos)[indices]
        still = np.abs(self.articulation.get_qvel()[indices]) < HELD_SPEED_RADPS
        return np.where(still & (np.abs(lead) >= HELD_LEAD_SHARE * MAX_LEAD_RAD), np.sign(lead), 0.0)

    def apply_arm_velocities(self, side: str, joint_velocities: np.ndarray, dt: float,
                             max_lead_rad: float = MAX_LEAD_RAD) -> None:
        """Moves the arm's drive targets by ``joint_velocities * dt`` (velocity feed-forward included).

        A target never leads its joint by more than ``max_lead_rad``: a joint held back by contact or by its effort
        limit must not wind its target up (an unbounded target later swings the arm with the full drive torque).
        """
        indices = self.arm_joint_indices(side)
        qdot = np.asarray(joint_velocities, dtype=float)
        actual = self.articulation.get_qpos()[indices]
        targets = np.clip(self.targets[indices] + qdot * dt, actual - max_lead_rad, actual + max_lead_rad)
        self.targets[indices] = targets
        for index, target, velocity in zip(indices, targets.tolist(), qdot.tolist()):
            joint = self._joint_list[index]
            joint.set_drive_target(target)
            joint.set_drive_velocity_target(velocity)

    def tuck_arms(self, sides: str = "lr") -> None:
        """Folds the arms of ``sides`` to the sides (`TUCKED_ARMS`), clearing the camera's view of the table."""
        qpos = self.articulation.get_qpos().copy()
        for side in sides:
            qpos[self.arm_joint_indices(side)] = TUCKED_ARMS[side]
        self.set_qpos(qpos)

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
