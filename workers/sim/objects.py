"""The object library: one YAML file per object in ``workers/sim/objects/``, so a user adds an object without code.

A file describes a rigid object built from primitives, with its origin at the centre of its footprint on the table
surface (z up). The origin is the object's position in the ground truth (``truth/objects``) that every true error is
measured from: an origin off the centre of what the camera sees adds up to that offset to every true error. Six
library objects have theirs off the centre of their bounding box, at the body with a handle or lens to one side or
where head and handle meet: the camcorder 2.5 cm, the mug 1.25 cm, the hair and large brushes 1 cm, the small brush
and the teddy bear 0.5 cm.

    name: food_box
    chapters: [3, 5]                 # the thesis chapters whose experiments use it
    description: an upright cereal box
    mass_kg: 0.35
    com_offset_m: [0, 0, 0]          # added to the geometric centre of mass (a heavier end, a weighted base)
    color: [0.85, 0.55, 0.15]        # RGB in [0, 1], the default of every part
    parts:
      - shape: box                   # box | cylinder | sphere | capsule
        size_m: [0.16, 0.06, 0.22]   # box: full extents; cylinder, capsule: [radius, length]; sphere: [radius]
        xyz_m: [0, 0, 0.11]          # part centre in the object frame
        rpy_rad: [0, 0, 0]           # cylinders and capsules run along the part's z axis
        friction: [0.5, 0.4]         # static, dynamic
        color: [1, 1, 1]             # optional
        texture: {pattern: grain}    # optional, overrides the object's
    texture: {pattern: print, seed: 3}  # optional surface pattern: print | noise | grain (workers/sim/textures.py)

`load_library()` validates every file (unknown keys, wrong types, non-positive sizes or mass all fail with the file
and field named) and returns the specs by name; `ObjectSpec.extent_m` is the axis-aligned bounding box.

Users' own objects: ``PUSHLAB_OBJECT_PATH`` names directories of object files (separated like ``PATH``), searched
before the library, so every command that takes an object name (``pushlab sim --objects``, ``pushlab run ...
--objects``, ``pushlab eval perception --objects``, the main job's ``PUSHLAB_EPISODE_OBJECT``) finds them. A name
found in two places is taken from the first; a warning names the file used and the one it shadows.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import msgspec
import numpy as np
import yaml

from workers.geometry import matrix_from_rpy, rotation_of
from workers.segmenter.footprint import min_area_rectangle

LIBRARY_DIR = Path(__file__).with_name("objects")
OBJECT_PATH_VARIABLE = "PUSHLAB_OBJECT_PATH"

log = logging.getLogger("pushlab.sim.objects")
_shadowed_warned: set[tuple[Path, Path]] = set()

# The objects of each chapter's experiments, as the thesis lists them (ch. 5's "bear" and "phone" are the teddy bear
# and the telephone of ch. 3; ch. 2 pushes wooden blocks, one with a line across it, in low and high texture).
CHAPTER_OBJECTS: dict[int, tuple[str, ...]] = {
    2: ("wooden_block", "wooden_block_line", "wooden_block_low_texture", "wooden_block_high_texture"),
    3: ("plate", "towel", "hair_brush", "toothpaste", "food_box", "shampoo", "telephone", "soap_box", "mug",
        "medicine_bottle", "teddy_bear", "red_bottle", "tv_remote", "bowl", "salt"),
    4: ("large_brush", "small_brush", "toothpaste", "soap_box", "food_box", "camcorder"),
    5: ("teddy_bear", "food_box", "telephone", "large_brush", "soap_box", "camcorder", "glad_box", "salt", "batteries",
        "mug", "shampoo", "bowl", "large_vitamins", "plate", "water_bottle"),
}
SHAPES = {"box": 3, "cylinder": 2, "capsule": 2, "sphere": 1}


class ObjectError(Exception):
    """An object file is invalid, or an object name is unknown."""


class TextureSpec(msgspec.Struct, forbid_unknown_fields=True):
    """A procedural surface pattern (`workers.sim.textures`): ``print``, ``noise`` or ``grain``, from a seed."""

    pattern: str
    seed: int = 0


class PartSpec(msgspec.Struct, forbid_unknown_fields=True):
    """One primitive of an object (see the module docstring for units)."""

    shape: str
    size_m: list[float]
    xyz_m: list[float] = msgspec.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_rad: list[float] = msgspec.field(default_factory=lambda: [0.0, 0.0, 0.0])
    friction: list[float] = msgspec.field(default_factory=lambda: [0.5, 0.4])
    color: list[float] | None = None
    texture: TextureSpec | None = None


class ObjectSpec(msgspec.Struct, forbid_unknown_fields=True):
    """A library object (see the module docstring)."""

    name: str
    mass_kg: float
    parts: list[PartSpec]
    chapters: list[int] = []
    description: str = ""
    com_offset_m: list[float] = msgspec.field(default_factory=lambda: [0.0, 0.0, 0.0])
    color: list[float] = msgspec.field(default_factory=lambda: [0.7, 0.7, 0.7])
    restitution: float = 0.0
    notes: str = ""
    texture: TextureSpec | None = None

    @property
    def extent_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) corners of the axis-aligned box around all parts, metres, object frame (rotations included)."""
        corners = [_part_corners(part) for part in self.parts]
        return np.min([c.min(axis=0) for c in corners], axis=0), np.max([c.max(axis=0) for c in corners], axis=0)

    @property
    def footprint_radius_m(self) -> float:
        """The radius of a circle about the origin that holds the footprint at any heading: the farthest any part
        reaches, an upright round part by its centre's distance plus its radius, any other by its box's corners."""
        radius = 0.0
        for part in self.parts:
            if part.shape != "box" and np.allclose(part.rpy_rad[:2], 0.0):
                reach = float(np.hypot(*part.xyz_m[:2])) + part.size_m[0]
            else:
                reach = float(np.max(np.linalg.norm(_part_corners(part)[:, :2], axis=1)))
            radius = max(radius, reach)
        return radius

    def hull_points_m(self, samples: int = 32) -> np.ndarray:
        """Points (N, 3) on the parts' surfaces, object frame, whose convex hull is the object's to within the
        sampling (``samples`` per circle): a box's 8 corners, a cylinder's two end circles, a sphere's or a
        capsule's end spheres (points spread evenly over each). Their projection on the table at a true pose is the
        object's true footprint there, upright or tipped."""
        clouds = []
        for part in self.parts:
            if part.shape == "box":
                clouds.append(_part_corners(part))
                continue
            if part.shape == "cylinder":
                radius, length = part.size_m
                angles = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
                ring = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(samples)], axis=1)
                local = np.vstack([ring + [0, 0, -length / 2], ring + [0, 0, length / 2]])
            else:
                radius = part.size_m[0]
                ends = [0.0] if part.shape == "sphere" else [-part.size_m[1] / 2, part.size_m[1] / 2]
                sphere = radius * _even_sphere(samples * samples // 4)
                local = np.vstack([sphere + [0, 0, end] for end in ends])
            clouds.append(local @ matrix_from_rpy(part.rpy_rad).T + np.asarray(part.xyz_m, dtype=float))
        return np.vstack(clouds)

def footprint_centre_xy(hull_points_m: np.ndarray, pose) -> np.ndarray:
    """The centre (x, y) of an object's true footprint, from its ``hull_points_m`` (`ObjectSpec.hull_points_m`) with
    the object at ``pose`` (a `schemas.geometry.Pose`): of the minimum-area rectangle around the hull points
    projected on the table, the point a footprint-based proxy reports, upright or tipped (the experimenter's
    truth)."""
    position = pose.position
    xy = rotation_of(pose.orientation).apply(hull_points_m)[:, :2] + [position.x, position.y]
    return np.asarray(min_area_rectangle(xy).centre, dtype=float)


def _even_sphere(count: int) -> np.ndarray:
    """``count`` unit vectors spread evenly over the sphere (a Fibonacci lattice)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    azimuth = np.pi * (1.0 + 5.0 ** 0.5) * k
    ring = np.sqrt(1.0 - z * z)
    return np.stack([ring * np.cos(azimuth), ring * np.sin(azimuth), z], axis=1)


_CORNER_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def _part_corners(part: PartSpec) -> np.ndarray:
    """The 8 corners (8, 3) of the box around a part, in the object's frame."""
    return (_CORNER_SIGNS * _half_extent(part)) @ matrix_from_rpy(part.rpy_rad).T + np.asarray(part.xyz_m)


def _half_extent(part: PartSpec) -> np.ndarray:
    if part.shape == "box":
        return np.asarray(part.size_m) / 2
    if part.shape == "sphere":
        return np.full(3, part.size_m[0])
    radius, length = part.size_m
    extra = radius if part.shape == "capsule" else 0.0
    return np.array([radius, radius, length / 2 + extra])


def _validate(spec: ObjectSpec, source: str) -> ObjectSpec:
    def fail(what: str) -> None:
        raise ObjectError(f"{source}: {what}")

    if spec.mass_kg <= 0:
        fail(f"mass_kg must be positive, got {spec.mass_kg}")
    if not spec.parts:
        fail("an object needs at least one part")
    for i, part in enumerate(spec.parts):
        if part.shape not in SHAPES:
            fail(f"parts[{i}].shape {part.shape!r} is not one of {', '.join(SHAPES)}")
        if len(part.size_m) != SHAPES[part.shape] or min(part.size_m) <= 0:
            fail(f"parts[{i}].size_m for a {part.shape} is {SHAPES[part.shape]} positive numbers, got {part.size_m}")
        if len(part.xyz_m) != 3 or len(part.rpy_rad) != 3:
            fail(f"parts[{i}]: xyz_m and rpy_rad are 3 numbers each")
        if len(part.friction) != 2 or min(part.friction) < 0 or part.friction[1] > part.friction[0] + 1e-9:
            fail(f"parts[{i}].friction is [static, dynamic] with 0 <= dynamic <= static, got {part.friction}")
    if len(spec.com_offset_m) != 3:
        fail("com_offset_m is 3 numbers")
    from workers.sim.textures import PATTERNS

    for where, texture in [("texture", spec.texture)] + [(f"parts[{i}].texture", p.texture) for i, p in enumerate(spec.parts)]:
        if texture is not None and texture.pattern not in PATTERNS:
            fail(f"{where}.pattern {texture.pattern!r} is not one of {', '.join(PATTERNS)}")
    return spec


def load_object(path: Path) -> ObjectSpec:
    """One object file, validated."""
    try:
        data = yaml.safe_load(path.read_text())
        spec = msgspec.convert(data, ObjectSpec)
    except (OSError, yaml.YAMLError) as error:
        raise ObjectError(f"{path}: cannot read: {error}") from None
    except msgspec.ValidationError as error:
        raise ObjectError(f"{path}: {error}") from None
    if spec.name != path.stem:
        raise ObjectError(f"{path}: name {spec.name!r} differs from the file name {path.stem!r}")
    return _validate(spec, str(path))


def object_directories(environ: dict[str, str] | None = None) -> list[Path]:
    """Where object files are looked for, first match first: the directories of ``PUSHLAB_OBJECT_PATH``, then the
    library.

    Raises:
        ObjectError: a directory of the path does not exist.
    """
    text = (os.environ if environ is None else environ).get(OBJECT_PATH_VARIABLE, "")
    directories = [Path(part).expanduser() for part in text.split(os.pathsep) if part.strip()]
    for directory in directories:
        if not directory.is_dir():
            raise ObjectError(f"{OBJECT_PATH_VARIABLE}: {directory} is not a directory")
    return [*directories, LIBRARY_DIR]


def load_library(directory: Path | None = None, environ: dict[str, str] | None = None) -> dict[str, ObjectSpec]:
    """Every ``*.yaml`` object, by name: of ``directory`` alone, or by default of every directory of
    `object_directories` (a name in two of them is taken from the first, with a warning naming both files).

    Raises:
        ObjectError: a file is invalid (the message names it and the field), a directory of the path is missing, or
            ``directory`` holds no object file.
    """
    if directory is not None:
        specs = {path.stem: load_object(path) for path in sorted(Path(directory).glob("*.yaml"))}
        if not specs:
            raise ObjectError(f"no object files in {directory}")
        return specs
    specs: dict[str, ObjectSpec] = {}
    sources: dict[str, Path] = {}
    for folder in object_directories(environ):
        for path in sorted(folder.glob("*.yaml")):
            used = sources.get(path.stem)
            if used is not None:
                if (used, path) not in _shadowed_warned:
                    _shadowed_warned.add((used, path))
                    log.warning("object %s: %s is used, %s is shadowed (%s comes first)", path.stem, used, path,
                                OBJECT_PATH_VARIABLE if used.parent != LIBRARY_DIR else "the library")
                continue
            specs[path.stem], sources[path.stem] = load_object(path), path
    if not specs:
        raise ObjectError(f"no object files in {', '.join(map(str, object_directories(environ)))}")
    return specs


def get_object(name: str, library: dict[str, ObjectSpec] | None = None) -> ObjectSpec:
    """The object called ``name``; an unknown name raises `ObjectError` listing the known ones."""
    library = library if library is not None else load_library()
    try:
        return library[name]
    except KeyError:
        raise ObjectError(f"unknown object {name!r}; known: {', '.join(sorted(library))}") from None
