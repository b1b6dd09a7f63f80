"""The simulated world: a table in front of the fixed-base PR2, and library objects on it.

Frames: the world is the robot's ``base_footprint`` (x forward, y left, z up). The table top is a box whose upper
surface is at ``table_height_m``, spanning x from ``table_front_x_m`` to ``table_front_x_m + table_depth_m`` and y
over ``table_width_m`` centred on the robot. Objects are placed by their footprint centre (x, y) and yaw on the
table surface.

Physics: SAPIEN's CPU PhysX, ``timestep_s`` per step (240 Hz by default); the robot's gravity compensation is
applied before every step. With ``render`` off the scene has no renderer at all (no Vulkan needed).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import sapien

from workers.geometry import wxyz_from_rpy
from workers.sim.objects import ObjectError, ObjectSpec, get_object, load_library
from workers.sim.pr2_model import PR2ModelOptions
from workers.sim.robot import PR2, ik_seeds
from workers.sim.textures import texture_image


@dataclass(frozen=True)
class SceneConfig:
    """The world's layout and physics.

    Attributes:
        render: Create a renderer (cameras, visuals) or not (physics only).
        timestep_s: Physics step, seconds (240 Hz or faster).
        table_height_m: Height of the table surface.
        table_front_x_m: Distance from the robot's base origin to the table's near edge.
        table_depth_m: Table extent along x.
        table_width_m: Table extent along y.
        table_friction: Static and dynamic friction of the table top.
        torso_m: Torso lift height (0 to 0.31 m).
        head_tilt_rad: Head tilt (positive looks down).
        ready_hand_m: The ready pose of the hands: (x, |y|, height above the table), fingers forward and level,
            beside the table and outside the camera's image (where behaviours start and retreat to).
    """

    render: bool = False
    timestep_s: float = 1.0 / 240.0
    table_height_m: float = 0.72
    table_front_x_m: float = 0.42
    table_depth_m: float = 0.75
    table_width_m: float = 1.3
    table_friction: tuple[float, float] = (0.5, 0.4)
    torso_m: float = 0.2
    head_tilt_rad: float = 0.95
    ready_hand_m: tuple[float, float, float] = (0.4, 0.6, 0.15)


@dataclass
class PlacedObject:
    """An object in the scene: its instance id, its spec and its SAPIEN entity."""

    object_id: str
    spec: ObjectSpec
    entity: sapien.Entity

    @property
    def body(self):
        """The rigid-body component (pose, velocity, mass)."""
        return self.entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)


class SimScene:
    """The table-top world with the PR2.

    Args:
        config: Layout and physics.
        library: Object specs by name (the shipped library by default).
    """

    def __init__(self, config: SceneConfig = SceneConfig(), library: dict[str, ObjectSpec] | None = None) -> None:
        if config.timestep_s > 1.0 / 240.0 + 1e-12:
            raise ValueError(f"physics needs a timestep of 1/240 s or less, got {config.timestep_s}")
        self.config = config
        self.library = library if library is not None else load_library()
        systems = [sapien.physx.PhysxCpuSystem()]
        if config.render:
            systems.append(sapien.render.RenderSystem())
        self.scene = sapien.Scene(systems)
        self.scene.set_timestep(config.timestep_s)
        self.objects: dict[str, PlacedObject] = {}
        self._counter = itertools.count(1)
        self.steps = 0
        self._add_table()
        self.robot = PR2(self.scene, PR2ModelOptions(visuals=config.render))
        for joint, value in self._posture().items():
            self.robot.set_joint(joint, value)
        if config.render:
            self.scene.set_ambient_light([0.45, 0.45, 0.45])
            self.scene.add_directional_light([0.3, 0.2, -1.0], [0.7, 0.7, 0.7])

    # --- the table ------------------------------------------------------------------------------------------------------
    def _add_table(self) -> None:
        config = self.config
        half = np.array([config.table_depth_m, config.table_width_m, 0.04]) / 2
        builder = self.scene.create_actor_builder()
        material = self.scene.create_physical_material(*config.table_friction, 0.0)
        builder.add_box_collision(half_size=half, material=material)
        if config.render:
            builder.add_box_visual(half_size=half, material=sapien.render.RenderMaterial(base_color=[0.55, 0.4, 0.25, 1]))
        builder.set_physx_body_type("static")
        self.table = builder.build(name="table")
        self.table.set_pose(sapien.Pose([config.table_front_x_m + half[0], 0.0, config.table_height_m - half[2]]))

    def on_table(self, x: float, y: float, margin_m: float = 0.0) -> bool:
        """Whether (x, y) lies on the table top, ``margin_m`` inside its edges."""
        config = self.config
        return (config.table_front_x_m + margin_m <= x <= config.table_front_x_m + config.table_depth_m - margin_m
                and abs(y) <= config.table_width_m / 2 - margin_m)

    # --- the arms ---------------------------------------------------------------------------------------------------------
    def ready_hand_pose(self, side: str) -> sapien.Pose:
        """The ready pose of the hand of ``side`` (`SceneConfig.ready_hand_m`), in the robot frame."""
        x, y, height = self.config.ready_hand_m
        return sapien.Pose([x, y if side == "l" else -y, self.config.table_height_m + height])

    def _posture(self) -> dict[str, float]:
        """The torso's and head's joint values of the scene (the camera's pose on the robot)."""
        return {"torso_lift_joint": self.config.torso_m, "head_pan_joint": 0.0,
                "head_tilt_joint": self.config.head_tilt_rad}

    def arms_to_ready(self, sides: str = "lr") -> None:
        """Puts the arms of ``sides`` in their ready pose at once (at reset; a pose move goes there in motion), and
        the torso and head back at the scene's posture: a reset starts every episode with the camera where it was
        (the joints are held at the pose a reset teleports them to, so a posture a push had moved would stay).

        Raises:
            ValueError: the configured ready pose is out of the arm's reach.
        """
        qpos = self.robot.articulation.get_qpos().copy()
        for joint, value in self._posture().items():
            qpos[self.robot.joint_index[joint]] = value
        self.robot.set_qpos(qpos)  # first: the arms' IK below starts from the posture, not from what a push left
        for side in sides:
            solution = self.robot.arm_ik(side, self.ready_hand_pose(side), ik_seeds(side), margin_rad=0.1,
                                         links_above_z=self.config.table_height_m + 0.05)
            if solution is None:
                raise ValueError(f"the ready pose {self.config.ready_hand_m} is out of reach of arm {side}")
            qpos[self.robot.arm_joint_indices(side)] = solution
        self.robot.set_qpos(qpos)

    # --- objects ----------------------------------------------------------------------------------------------------------
    def spawn(self, name: str, x: float, y: float, yaw: float = 0.0) -> str:
        """Places library object ``name`` with its footprint centre at (x, y) on the table; returns its instance id.

        Raises:
            ObjectError: unknown object, a place off the table, or one where the object would overlap the robot.
        """
        spec = get_object(name, self.library)
        if not self.on_table(x, y):
            raise ObjectError(f"({x:.3f}, {y:.3f}) is not on the table")
        object_id = f"{name}#{next(self._counter)}"
        entity = self._build(spec, object_id)
        self.objects[object_id] = PlacedObject(object_id, spec, entity)
        try:
            self.set_pose(object_id, x, y, yaw)
        except ObjectError:
            self.remove(object_id)
            raise
        return object_id

    def _build(self, spec: ObjectSpec, object_id: str) -> sapien.Entity:
        builder = self.scene.create_actor_builder()
        for part in spec.parts:
            material = self.scene.create_physical_material(part.friction[0], part.friction[1], spec.restitution)
            pose = sapien.Pose(part.xyz_m, wxyz_from_rpy(part.rpy_rad))
            if part.shape in ("cylinder", "capsule"):
                # SAPIEN's cylinders and capsules run along x; the library's along z.
                pose = pose * sapien.Pose(q=wxyz_from_rpy((0.0, -np.pi / 2, 0.0)))
                geometry = {"radius": part.size_m[0], "half_length": part.size_m[1] / 2}
            elif part.shape == "sphere":
                geometry = {"radius": part.size_m[0]}
            else:
                geometry = {"half_size": np.asarray(part.size_m) / 2}
            getattr(builder, f"add_{part.shape}_collision")(pose, **geometry, material=material)
            if self.config.render:
                color = sapien.render.RenderMaterial(base_color=[*(part.color or spec.color), 1.0])
                texture = part.texture or spec.texture
                if texture is not None:
                    color.base_color_texture = sapien.render.RenderTexture2D(
                        texture_image(texture.pattern, part.color or spec.color, texture.seed), "R8G8B8A8Unorm")
                getattr(builder, f"add_{part.shape}_visual")(pose, **geometry, material=color)
        entity = builder.build(name=object_id)
        body = entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        # The builder gave the parts a uniform density; scale to the object's mass and shift its centre of mass.
        scale = spec.mass_kg / body.mass
        body.set_mass(spec.mass_kg)
        body.set_inertia(np.asarray(body.inertia) * scale)
        centre = body.cmass_local_pose
        body.set_cmass_local_pose(sapien.Pose(np.asarray(centre.p) + np.asarray(spec.com_offset_m), centre.q))
        return entity

    def _placed(self, object_id: str) -> PlacedObject:
        try:
            return self.objects[object_id]
        except KeyError:
            raise ObjectError(f"no object {object_id!r} in the scene; present: {', '.join(self.objects) or 'none'}") from None

    def set_pose(self, object_id: str, x: float, y: float, yaw: float = 0.0) -> None:
        """Puts an object back on the table at (x, y, yaw), at rest (the experimenter's "replace the object").

        Raises:
            ObjectError: unknown object, a place off the table, or one where the object's bounding box would overlap
                a robot link's (the object stays where it was).
        """
        placed = self._placed(object_id)
        if not self.on_table(x, y):
            raise ObjectError(f"({x:.3f}, {y:.3f}) is not on the table")
        previous = placed.entity.pose
        placed.entity.set_pose(sapien.Pose([x, y, self.config.table_height_m + 1e-4], wxyz_from_rpy((0.0, 0.0, yaw))))
        link = self._robot_link_overlapping(placed)
        if link is not None:
            placed.entity.set_pose(previous)
            raise ObjectError(f"{object_id} at ({x:.3f}, {y:.3f}) would overlap the robot's {link}")
        placed.body.set_linear_velocity([0.0, 0.0, 0.0])
        placed.body.set_angular_velocity([0.0, 0.0, 0.0])

    def _robot_link_overlapping(self, placed: PlacedObject) -> str | None:
        """The first robot link whose world bounding box overlaps the object's, or None."""
        low, high = placed.body.compute_global_aabb_tight()
        for link in self.robot.articulation.get_links():
            if not link.get_collision_shapes():
                continue
            link_low, link_high = link.compute_global_aabb_tight()
            if np.all(low < link_high) and np.all(link_low < high):
                return link.get_name()
        return None

    def remove(self, object_id: str) -> None:
        """Takes an object out of the scene."""
        placed = self.objects.pop(self._placed(object_id).object_id)
        self.scene.remove_entity(placed.entity)

    def object_pose(self, object_id: str) -> sapien.Pose:
        """The world pose of an object's origin (footprint centre)."""
        return self._placed(object_id).entity.pose

    # --- time ---------------------------------------------------------------------------------------------------------------
    def step(self, substeps: int = 1) -> None:
        """Advances physics by ``substeps`` steps, compensating the robot's gravity before each."""
        for _ in range(substeps):
            self.robot.compensate_gravity()
            self.scene.step()
            self.steps += 1

    @property
    def time_ns(self) -> int:
        """Simulated time since the scene was built, ns (steps times the timestep, without accumulated rounding)."""
        return round(self.steps * self.config.timestep_s * 1e9)
