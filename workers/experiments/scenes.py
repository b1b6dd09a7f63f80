"""Scenes as data (ch. 2.3.2): scene files, the random scene generator, and setting a scene on the table.

A scene file (`schemas.sim.Scene`, YAML or JSON by its suffix) lists library objects with their poses::

    name: two blocks
    objects:
      - {name: wooden_block, x_m: 0.62, y_m: 0.00, yaw_rad: 0.0}
      - {name: wooden_block_low_texture, x_m: 0.62, y_m: 0.10, yaw_rad: 0.0}

`generate_scene` draws one as the thesis did (a random 2-D pose per object in the workspace, then the objects
pushed together until they touch: the simulator's ``sim/reset`` with the objects and a seed) and returns the poses
the objects came to rest in; `set_scene` clears the table and places a scene's objects at their poses.
"""

from __future__ import annotations

import json
from pathlib import Path

import msgspec
import yaml

from bus.base import Bus
from schemas.sim import ResetRequest, Scene, ScenePlacement, SpawnRequest
from schemas.topics import SIM_RESET, SIM_SPAWN
from workers.geometry import yaw_of

# Where scenes are set (the objects' centres once they touch): the x range of the ch. 3 experiments' object starts
# (`workers.experiments.cell.EXPERIMENT_WORKSPACE`, where either arm brings the fingers-down hand around an object at
# every heading), across the middle 0.4 m. The singulation planner must be able to push every object every way,
# and a pull needs the hand beyond the object's far side: the hand reaches x = 0.75 m, so far sides must lie inside
# about 0.72 m. With centres out to 0.72 m (5 cm further out, once chosen for hand room on the near side), pairs
# on 2-high-texture started 0.74-0.81 m deep, and 8 of 10 trials ended with the pulls back out of reach.
SCENE_REGION = (0.50, 0.68, -0.20, 0.20)


class SceneError(ValueError):
    """A scene file that cannot be read (not YAML or JSON, a missing or unknown field, no objects)."""


def load_scene(path: Path) -> Scene:
    """The scene in ``path``.

    Raises:
        SceneError: see the class.
    """
    path = Path(path)
    try:
        text = path.read_text()
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
        scene = msgspec.convert(data, Scene)
    except (OSError, ValueError, yaml.YAMLError, msgspec.ValidationError) as error:
        raise SceneError(f"{path}: not a scene file: {error}") from None
    if not scene.objects:
        raise SceneError(f"{path}: a scene needs at least one object")
    return scene


def save_scene(scene: Scene, path: Path) -> Path:
    """Writes ``scene`` to ``path`` (YAML, or JSON for a ``.json`` suffix)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = msgspec.to_builtins(scene)
    path.write_text(json.dumps(data, indent=1) if path.suffix == ".json" else yaml.safe_dump(data, sort_keys=False))
    return path


def generate_scene(bus: Bus, names: list[str], seed: int, name: str = "",
                   region: tuple[float, float, float, float] = SCENE_REGION) -> Scene:
    """A random touching scene of ``names`` from ``seed``, set on the table by the simulator (see the module
    docstring); one object is placed alone."""
    reply = bus.query(SIM_RESET, ResetRequest(seed=seed, objects=list(names), region=list(region)), timeout_s=300)
    return Scene(name=name, seed=seed, objects=[
        ScenePlacement(name=p.name, x_m=p.pose.position.x, y_m=p.pose.position.y, yaw_rad=yaw_of(p.pose.orientation))
        for p in reply.placed])


def set_scene(bus: Bus, scene: Scene) -> list[str]:
    """Clears the table and places ``scene``'s objects at their poses; their instance ids, in order.

    Raises:
        bus.errors.QueryFailed: an unknown object or a pose off the table (the simulator's ``bad_request``).
    """
    bus.query(SIM_RESET, ResetRequest(), timeout_s=120)
    ids = []
    for placement in scene.objects:
        reply = bus.query(SIM_SPAWN, SpawnRequest(name=placement.name, x_m=placement.x_m, y_m=placement.y_m,
                                                  yaw_rad=placement.yaw_rad), timeout_s=120)
        ids.extend(reply.object_ids)
    return ids


__all__ = ["SCENE_REGION", "SceneError", "generate_scene", "load_scene", "save_scene", "set_scene"]
