"""Scenes from a seed, as the thesis's experiments set them up.

* `place_single` (ch. 3.6): one object at a random position and heading in the robot's workspace.
* `place_touching` (ch. 2.3.2): K objects at random poses in the workspace, then pushed together until they are
  in contact with one another. Each object is driven toward the group's centroid at ``push_speed_mps`` until the
  object-object contact graph (PhysX contacts, separation within ``contact_tolerance_m``) is connected, then all
  are stopped and left to settle. A configuration in which an object tipped over (its up axis more than
  ``max_tilt_rad`` from vertical) or left the workspace is discarded and drawn again, up to ``max_attempts``.

The same seed and the same object list give the same scene (the draws come from one generator, and the physics is
deterministic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

from workers.sim.objects import ObjectError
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


def place_touching(world: SimScene, names: list[str], seed: int, workspace: Workspace = Workspace(),
                   push_speed_mps: float = 0.1, contact_tolerance_m: float = 0.001, max_tilt_rad: float = 0.2,
                   max_attempts: int = 20, max_push_s: float = 10.0) -> list[str]:
    """Spawns ``names`` touching one another (see the module docstring); returns their instance ids.

    Raises:
        ObjectError: no acceptable configuration in ``max_attempts`` draws.
    """
    if len(names) < 2:
        raise ObjectError("a touching scene needs at least two objects")
    rng = np.random.default_rng(seed)
    for _ in range(max_attempts):
        ids = [world.spawn(name, *workspace.draw(rng)) for name in names]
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
        if connected and upright and inside and contact_graph_connected(world, ids, contact_tolerance_m):
            return ids
        for object_id in ids:
            world.remove(object_id)
    raise ObjectError(f"no touching configuration of {names} in {max_attempts} draws (seed {seed})")
