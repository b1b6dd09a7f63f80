"""The PR2 model the simulator loads: example-robot-data's BSD PR2 URDF, prepared for SAPIEN.

What `build_pr2_urdf` changes, and why (dimensions from the PR2's own URDF, ROS ``pr2_description``):

* ``<transmission>`` and ``<gazebo>`` elements are removed: SAPIEN's URDF parser rejects the old-style transmissions.
* Mesh paths become absolute, so the prepared file can live anywhere.
* The Kinect v1 mount of the thesis's robot is added (this 2010 model has none): ``head_mount_link`` at
  (-0.138, 0, 0.091) from ``head_plate_frame``, the IR link at (-0.032267, 0.0125, 0.136453) from the mount, the
  RGB link 0.030 m to its right, and both optical frames (rpy -pi/2, 0, -pi/2; the IR one 0.010 m to the left, as
  upstream). Cameras attach to the x-forward ``head_mount_kinect_rgb_link``.
* Joints pushing never uses are fixed (the laser tilt mount; the casters and the gripper gap joint already are).
* Optionally (`PR2ModelOptions.simplify_collisions`, on by default) every collision mesh is replaced by the box of
  that mesh's bounding box in the link frame (the AABB table of the facts). That keeps contact where the arm
  really is, for pushing, at a fraction of the cost of convex meshes. Links without an entry there (casters and
  wheels, which sit inside the base box; the zero-size roll and sensor links; the gripper's parallel-linkage
  links, which the finger boxes cover) get no collision. The upper arm, the elbow and the forearm
  (`HULL_COLLISION_LINKS`) keep their upstream mesh, which SAPIEN loads as its convex hull (0.6 and 0.5 of its
  box's volume for the upper arm and the elbow): they are rounded and taper where a hand near the table brings
  them down to it. On their boxes, once the torso was as stiff as the PR2's spindle and no longer gave way under
  them, the gripper sweep's placement at (0.64, 0.17) stopped 2.9 cm above its start (the upper arm's box on the
  table's corner) and the fingertip push's at (0.6, 0.15) 1.6 cm (the elbow's); on the hulls both come down.
* Optionally (`PR2ModelOptions.parallel_gripper`, on by default) the gripper's linkage (finger, fingertip and
  parallel links on four revolute joints that upstream ties together with mimic tags, which SAPIEN does not
  enforce) becomes two prismatic fingers, ``<side>_gripper_l_finger_joint`` and ``<side>_gripper_r_finger_joint``,
  each 0 to 0.045 m (half the 0 to 0.09 m gap), as the facts suggest. Each finger is a box from the finger root
  (x = 0.0769 m in the palm) to 0.19 m, 1 cm beyond the tool frame, 1.6 cm thick and 2.2 cm tall, like the
  upstream fingertip; its inner face is at y = +-q. The linkage's unconstrained joints jammed at a 3 cm gap and
  gave way under contact; the prismatic pair opens to every width and is rigid when pushed.
* Optionally visuals are removed, for physics-only scenes (SAPIEN aborts when a physics-only scene loads a URDF
  with visuals while a render device exists).
"""

from __future__ import annotations

import hashlib
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from workers.arm.gripper import FINGER_STROKE_M

PACKAGE_PREFIX = "package://example-robot-data/robots"

# Collision boxes: link-name suffix -> (AABB min, AABB max) of the upstream collision mesh in the link frame, metres.
COLLISION_BOXES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "base_link": ((-0.334, -0.334, 0.000), (0.334, 0.334, 0.656)),
    "torso_lift_link": ((-0.288, -0.264, -0.506), (0.112, 0.264, 0.314)),
    "head_pan_link": ((-0.113, -0.160, -0.066), (0.145, 0.161, 0.079)),
    "head_tilt_link": ((-0.183, -0.147, 0.046), (0.081, 0.147, 0.155)),
    "shoulder_pan_link": ((-0.127, -0.127, -0.491), (0.229, 0.127, 0.142)),
    "shoulder_lift_link": ((-0.127, -0.077, -0.127), (0.122, 0.076, 0.127)),
    "upper_arm_link": ((-0.052, -0.077, -0.086), (0.484, 0.076, 0.083)),
    "elbow_flex_link": ((-0.080, -0.047, -0.080), (0.093, 0.046, 0.080)),
    "forearm_link": ((0.095, -0.060, -0.054), (0.357, 0.060, 0.066)),
    "wrist_flex_link": ((-0.037, -0.021, -0.041), (0.028, 0.021, 0.037)),
    "gripper_palm_link": ((0.029, -0.050, -0.024), (0.125, 0.051, 0.024)),
    "gripper_l_finger_link": ((-0.009, -0.009, -0.028), (0.095, 0.046, 0.028)),
    "gripper_r_finger_link": ((-0.009, -0.046, -0.028), (0.095, 0.009, 0.028)),
    "gripper_l_finger_tip_link": ((-0.026, -0.016, -0.011), (0.031, 0.029, 0.011)),
    "gripper_r_finger_tip_link": ((-0.026, -0.029, -0.011), (0.031, 0.016, 0.011)),
}

# Links whose collision is their upstream mesh's convex hull rather than its box (see the module docstring).
HULL_COLLISION_LINKS = ("upper_arm_link", "elbow_flex_link", "forearm_link")

# The parallel gripper (see the module docstring): finger root in the palm frame, finger box in the finger frame
# (for the left finger; the right one mirrors y), stroke per finger, and the finger's mass.
FINGER_ROOT_X = 0.07691
FINGER_BOX = ((0.0, 0.0, -0.011), (0.113, 0.016, 0.011))
FINGER_MASS_KG = 0.17
GRIPPER_LINKAGE = ("gripper_l_finger_link", "gripper_r_finger_link", "gripper_l_parallel_link",
                   "gripper_r_parallel_link", "gripper_l_finger_tip_link", "gripper_r_finger_tip_link",
                   "gripper_l_finger_tip_frame")

# The Kinect mount: (child, parent, xyz, rpy) of each fixed joint, from the facts (section 3.1).
_OPTICAL_RPY = (-math.pi / 2, 0.0, -math.pi / 2)
KINECT_FRAMES: tuple[tuple[str, str, tuple[float, float, float], tuple[float, float, float]], ...] = (
    ("head_mount_link", "head_plate_frame", (-0.138, 0.0, 0.091), (0.0, 0.0, 0.0)),
    ("head_mount_kinect_ir_link", "head_mount_link", (-0.032267, 0.0125, 0.136453), (0.0, 0.0, 0.0)),
    ("head_mount_kinect_ir_optical_frame", "head_mount_kinect_ir_link", (0.0, 0.010, 0.0), _OPTICAL_RPY),
    ("head_mount_kinect_rgb_link", "head_mount_kinect_ir_link", (0.0, -0.030, 0.0), (0.0, 0.0, 0.0)),
    ("head_mount_kinect_rgb_optical_frame", "head_mount_kinect_rgb_link", (0.0, 0.0, 0.0), _OPTICAL_RPY),
)

# Joint speed limits of the arm joints above, rad/s (URDF velocity limits, the facts' section 3.2).
ARM_SPEED_LIMITS = (2.088, 2.082, 3.27, 3.3, 3.6, 3.078, 3.6)

ARM_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "upper_arm_roll_joint", "elbow_flex_joint",
              "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint")

# Effort limits of the arm joints above, N·m (the facts' section 3.2): the drives never exceed what the PR2's
# motors give, so contact forces stay those of the real arm.
ARM_EFFORT_LIMITS = (30.0, 30.0, 30.0, 30.0, 30.0, 10.0, 10.0)


class ModelError(Exception):
    """The PR2 model package is missing or its URDF is not what this module expects."""


@dataclass(frozen=True)
class PR2ModelOptions:
    """How to prepare the model.

    Attributes:
        visuals: Keep visual meshes (needed for rendering; drop them for physics-only scenes).
        simplify_collisions: Replace collision meshes by their bounding boxes, but the arm's hulls (see the module
            docstring).
        parallel_gripper: Replace the gripper linkage by two prismatic fingers (see the module docstring).
        kinect: Add the head-mounted Kinect frames.
        fixed_joints: Joints to turn into fixed joints at their zero position.
    """

    visuals: bool = False
    simplify_collisions: bool = True
    parallel_gripper: bool = True
    kinect: bool = True
    fixed_joints: tuple[str, ...] = field(default=("laser_tilt_mount_joint",))


def find_pr2_urdf() -> Path:
    """The PR2 URDF shipped by the ``example-robot-data`` package."""
    for root in dict.fromkeys([Path(sys.prefix), Path(sys.base_prefix), *map(Path, sys.path)]):
        candidate = root / "cmeel.prefix/share/example-robot-data/robots/pr2_description/urdf/pr2.urdf"
        if candidate.is_file():
            return candidate
        candidate = root / "share/example-robot-data/robots/pr2_description/urdf/pr2.urdf"
        if candidate.is_file():
            return candidate
    raise ModelError("the PR2 model was not found: install the example-robot-data package (pip install -e .)")


def _xyz(values) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _box_collision(link: ET.Element, box, tag: str = "collision") -> None:
    (x0, y0, z0), (x1, y1, z1) = box
    collision = ET.SubElement(link, tag)
    ET.SubElement(collision, "origin", xyz=_xyz(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)), rpy="0 0 0")
    geometry = ET.SubElement(collision, "geometry")
    ET.SubElement(geometry, "box", size=_xyz((x1 - x0, y1 - y0, z1 - z0)))


def _inertial(link: ET.Element, mass: float, xyz=(0.0, 0.0, 0.0), inertia: float = 1e-6) -> None:
    element = ET.SubElement(link, "inertial")
    ET.SubElement(element, "mass", value=f"{mass:g}")
    ET.SubElement(element, "origin", xyz=_xyz(xyz), rpy="0 0 0")
    ET.SubElement(element, "inertia", ixx=f"{inertia:g}", ixy="0", ixz="0", iyy=f"{inertia:g}", iyz="0",
                  izz=f"{inertia:g}")


def _fixed_or_prismatic_joint(robot: ET.Element, name: str, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0),
                              axis=None, stroke: float = 0.0) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type="fixed" if axis is None else "prismatic")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_xyz(xyz), rpy=_xyz(rpy))
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=_xyz(axis))
        ET.SubElement(joint, "limit", lower="0", upper=f"{stroke:g}", effort="100", velocity="0.2")


def _replace_gripper_linkage(robot: ET.Element, visuals: bool) -> None:
    for side in ("l", "r"):
        if robot.find(f"link[@name='{side}_gripper_palm_link']") is None:
            raise ModelError(f"the model has no {side}_gripper_palm_link to mount the fingers on")
        doomed = {f"{side}_{name}" for name in GRIPPER_LINKAGE}
        for link in [link for link in robot.findall("link") if link.get("name") in doomed]:
            robot.remove(link)
        for joint in [j for j in robot.findall("joint") if j.find("child").get("link") in doomed]:
            robot.remove(joint)
        (x0, y0, z0), (x1, y1, z1) = FINGER_BOX
        for finger, sign in (("l", 1.0), ("r", -1.0)):
            name = f"{side}_gripper_{finger}_finger_link"
            box = ((x0, min(sign * y0, sign * y1), z0), (x1, max(sign * y0, sign * y1), z1))
            link = ET.SubElement(robot, "link", name=name)
            _inertial(link, FINGER_MASS_KG, ((x0 + x1) / 2, sign * (y0 + y1) / 2, 0.0), inertia=2e-4)
            _box_collision(link, box)
            if visuals:
                _box_collision(link, box, tag="visual")
            _fixed_or_prismatic_joint(robot, f"{side}_gripper_{finger}_finger_joint", f"{side}_gripper_palm_link",
                                      name, (FINGER_ROOT_X, 0.0, 0.0), axis=(0.0, sign, 0.0), stroke=FINGER_STROKE_M)


def _is_link(link_name: str, suffix: str) -> bool:
    """Whether ``link_name`` is the link ``suffix`` names, of either arm (``l_forearm_link`` for ``forearm_link``)."""
    return link_name == suffix or link_name.endswith("_" + suffix)


def _box_for(link_name: str):
    for suffix, box in COLLISION_BOXES.items():
        if _is_link(link_name, suffix):
            return box
    return None


def build_pr2_urdf(options: PR2ModelOptions = PR2ModelOptions(), source: Path | None = None) -> str:
    """The prepared URDF text (see the module docstring)."""
    source = source or find_pr2_urdf()
    robot = ET.parse(source).getroot()
    if robot.tag != "robot" or robot.find("link[@name='base_footprint']") is None:
        raise ModelError(f"{source} is not the expected PR2 URDF")
    for tag in ("transmission", "gazebo"):
        for element in robot.findall(tag):
            robot.remove(element)
    joints = {j.get("name"): j for j in robot.findall("joint")}
    for name in options.fixed_joints:
        if name not in joints:
            raise ModelError(f"cannot fix joint {name}: the model has no such joint")
        joint = joints[name]
        joint.set("type", "fixed")
        for child in ("axis", "limit", "safety_controller", "dynamics", "calibration"):
            for element in joint.findall(child):
                joint.remove(element)
    if options.parallel_gripper:
        _replace_gripper_linkage(robot, options.visuals)
    for link in robot.findall("link"):
        if options.parallel_gripper and "_finger_link" in link.get("name"):
            continue  # the fingers' own boxes
        if not options.visuals:
            for element in link.findall("visual"):
                link.remove(element)
        if options.simplify_collisions:
            upstream = link.findall("collision")
            for element in upstream:
                link.remove(element)
            if any(_is_link(link.get("name"), name) for name in HULL_COLLISION_LINKS):
                link.extend(upstream)  # SAPIEN loads a collision mesh as its convex hull
                continue
            box = _box_for(link.get("name"))
            if box is not None:
                _box_collision(link, box)
    if options.kinect:
        if robot.find("link[@name='head_plate_frame']") is None:
            raise ModelError("the model has no head_plate_frame to mount the Kinect on")
        for child, parent, xyz, rpy in KINECT_FRAMES:
            _inertial(ET.SubElement(robot, "link", name=child), 0.01)
            _fixed_or_prismatic_joint(robot, f"{child}_joint", parent, child, xyz, rpy)
    robots_dir = source.parent.parent.parent
    return ET.tostring(robot, encoding="unicode").replace(PACKAGE_PREFIX, str(robots_dir))


def write_pr2_urdf(options: PR2ModelOptions = PR2ModelOptions(), directory: Path | None = None) -> Path:
    """Writes the prepared URDF (named by a hash of its content, so concurrent writers agree) and returns its path."""
    text = build_pr2_urdf(options)
    directory = Path(directory or Path.home() / ".cache" / "pushlab" / "models")
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"pr2-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not path.exists():
        temporary = path.with_suffix(f".{id(text)}.tmp")
        temporary.write_text(text)
        temporary.replace(path)
    return path


def arm_joint_names(side: str) -> tuple[str, ...]:
    """The seven arm joints of ``side`` (``l`` or ``r``), shoulder to wrist."""
    if side not in ("l", "r"):
        raise ModelError(f"unknown arm {side!r}: use 'l' or 'r'")
    return tuple(f"{side}_{name}" for name in ARM_JOINTS)


__all__ = ["ARM_EFFORT_LIMITS", "ARM_JOINTS", "ARM_SPEED_LIMITS", "FINGER_STROKE_M", "COLLISION_BOXES",
           "HULL_COLLISION_LINKS", "KINECT_FRAMES", "ModelError", "PR2ModelOptions", "arm_joint_names",
           "build_pr2_urdf", "find_pr2_urdf", "write_pr2_urdf"]
