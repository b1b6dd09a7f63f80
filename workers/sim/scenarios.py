"""Scenes from a seed, as the thesis's experiments set them up.

* `place_single` (ch. 3.6): one object at a random position and heading in the robot's workspace.
* `place_touching` (ch. 2.3.2): K objects at random poses in the workspace, then pushed together until they are
  in contact with one another. The poses are drawn apart, in the workspace grown by ``spread_m`` (a group of six
  does not start apart inside a small one): no object's bounding circle overlaps another's, so none starts inside
  another (the physics would pop it on top). Each object is driven toward the group's centroid at
  ``push_speed_mps`` until the object-object contact graph (PhysX contacts, separation within
  ``contact_tolerance_m``) is connected, then all are stopped and left to settle. A configuration in which an
  object tipped over (its up axis more than ``max_tilt_rad`` from vertical), left the workspace or no longer rests
  on the table (its base more than ``max_lift_m`` above it: pushed onto another object or into the bowl) is
  discarded and drawn again, up to ``max_attempts``.

The same seed and the same object list give the same scene (the draws come from one generator, and the physics is
deterministic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

from workers.sim.objects import ObjectError, get_object
from workers.sim.scene import SimScene


@dataclass(frozen=True)
class Workspace:
    """Where on the table scenes are set: a rectangle both arms reach (see the reachability map), metres."""

    x_min: float = 0.52
    x_max: float = 0.82
    y_min: float = -0.3
    y_max: float = 0.3

    def contains(self, x: float, y: float) -> bool:
        """Whether (x, y) lies inside."""
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max

    def draw(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """A uniform random (x, y, yaw)."""
        return (float(rng.uniform(self.x_min, self.x_max)), float(rng.uniform(self.y_min, self.y_max)),
                float(rng.uniform(-np.pi, np.pi)))


def place_single(world: SimScene, name: str, seed: int, workspace: Workspace = Workspace()) -> str:
    """Spawns ``name`` at a random pose in ``workspace`` drawn from ``seed``; returns its instance id."""
    x, y, yaw = workspace.draw(np.random.default_rng(seed))
    object_id = world.spawn(name, x, y, yaw)
    world.step(24)  # settle 0.1 s
    return object_id


def contact_graph_connected(world: SimScene, object_ids: list[str], tolerance_m: float = 0.001) -> bool:
    """Whether the objects form one group through object-object contacts."""
    components = {world.objects[i].body: i for i in object_ids}
    neighbours: dict[str, set[str]] = {i: set() for i in object_ids}
    for contact in world.scene.get_contacts():
        a, b = (components.get(body) for body in contact.bodies)
        if a is None or b is None or a == b:
            continue
        if any(point.separation <= tolerance_m for point in contact.points):
            neighbours[a].add(b)
            neighbours[b].add(a)
    seen, frontier = {object_ids[0]}, [object_ids[0]]
    while frontier:
        for other in neighbours[frontier.pop()] - seen:
            seen.add(other)
            frontier.append(other)
    return len(seen) == len(object_ids)


def _tilt_rad(pose: sapien.Pose) -> float:
    up = pose.to_transformation_matrix()[:3, 2]
    return float(np.arccos(np.clip(up[2], -1.0, 1.0)))


def draw_apart(rng: np.random.Generator, workspace: Workspace, radii: list[float],
               tries: int = 200) -> list[tuple[float, float, float]] | None:
    """A pose per radius, drawn uniformly in ``workspace`` until its circle overlaps none drawn before it (up to
    ``tries`` draws each); None when some object found no room."""
    poses: list[tuple[float, float, float]] = []
    for radius in radii:
        for _ in range(tries):
            pose = workspace.draw(rng)
            if all(np.hypot(pose[0] - x, pose[1] - y) >= radius + other
                   for (x, y, _), other in zip(poses, radii)):
                poses.append(pose)
                break
        else:
            return None
    return poses


def place_touching(world: SimScene, names: list[str], seed: int, workspace: Workspace = Workspace(),
                   push_speed_mps: float = 0.1, contact_tolerance_m: float = 0.001, max_tilt_rad: float = 0.2,
                   max_lift_m: float = 0.003, spread_m: float = 0.05, max_attempts: int = 20,
                   max_push_s: float = 10.0) -> list[str]:
    """Spawns ``names`` touching one another (see the module docstring); returns their instance ids.

    Raises:
        ObjectError: no acceptable configuration in ``max_attempts`` draws.
    """
    if len(names) < 2:
        raise ObjectError("a touching scene needs at least two objects")
    rng = np.random.default_rng(seed)
    radii = [get_object(name, world.library).footprint_radius_m for name in names]
    drawn_in = Workspace(workspace.x_min - spread_m, workspace.x_max + spread_m, workspace.y_min - spread_m,
                         workspace.y_max + spread_m)
    for _ in range(max_attempts):
        poses = draw_apart(rng, drawn_in, radii)
        if poses is None:
            continue
        ids = []
        try:
            for name, pose in zip(names, poses):
                ids.append(world.spawn(name, *pose))
        except ObjectError:  # a pose by the robot: draw again
            for object_id in ids:
                world.remove(object_id)
            continue
        world.step(24)
        connected = False
        for _ in range(int(max_push_s / world.config.timestep_s)):
            if contact_graph_connected(world, ids, contact_tolerance_m):
                connected = True
                break
            positions = np.array([world.object_pose(i).p for i in ids])
            centroid = positions[:, :2].mean(axis=0)
            for object_id, position in zip(ids, positions):
                direction = centroid - position[:2]
                distance = np.linalg.norm(direction)
                body = world.objects[object_id].body
                vz = body.linear_velocity[2]
                velocity = direction / distance * push_speed_mps if distance > 1e-6 else np.zeros(2)
                body.set_linear_velocity([velocity[0], velocity[1], vz])
            world.step()
        for object_id in ids:
            world.objects[object_id].body.set_linear_velocity([0.0, 0.0, 0.0])
            world.objects[object_id].body.set_angular_velocity([0.0, 0.0, 0.0])
        world.step(48)  # settle 0.2 s
        upright = all(_tilt_rad(world.object_pose(i)) <= max_tilt_rad for i in ids)
        inside = all(workspace.contains(*world.object_pose(i).p[:2]) for i in ids)
        on_table = all(world.object_pose(i).p[2] <= world.config.table_height_m + max_lift_m for i in ids)
        if connected and upright and inside and on_table and contact_graph_connected(world, ids, contact_tolerance_m):
            return ids
        for object_id in ids:
            world.remove(object_id)
    raise ObjectError(f"no touching configuration of {names} in {max_attempts} draws (seed {seed})")
