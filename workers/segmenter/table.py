"""The supporting table: the dominant near-horizontal plane of the cloud, by RANSAC (ch. 3.3, 5.5.2).

RANSAC runs on a random subset of the points (`TableConfig.ransac_points`), as often as ``max_planes``: each plane
found is set aside and the search goes on in the rest, so a floor, a wall or a second table in view is seen and
passed over. Among the planes within ``max_tilt_deg`` of horizontal and at least ``min_height_m`` up (a floor is
not a table), the one with the most support is the table. A table plane holding most of the sample ends the
search early (no other plane can have more support).
Its plane is then refitted by least squares to all its inliers in the full cloud, and its outline is the convex
hull of the largest connected patch of inliers (on a 1 cm raster): a wall or an object behind the table crosses the
table's plane in a line of inliers, which must not stretch the outline.

A table already known (the last frame's fit, say: the table does not move, and in the robot frame it stays put
while the base does) is kept when it still holds: when at least ``keep_fraction`` of its fitted support still lies
on its plane, it is returned as it was (the plane and the outline, with this cloud's support) and nothing is
searched or refitted; otherwise the search runs as above. The search, refit and outline are most of a frame's table
work (about a sixth of an experiment's CPU time at 320 x 240, measured by sampling an attempt).

RANSAC is `ransac_plane`, vectorised over its hypotheses and drawn from the seeded generator, so the same cloud and
seed give the same plane every time. Open3D's ``segment_plane`` did not: its parallel search returned 3 different
planes in 30 fits of one cloud on a busy machine (measured), which made the closed loop, and the main job, differ
from run to run.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import cv2
import numpy as np
import shapely

OK = "ok"
NO_DEPTH = "no_depth"
NO_TABLE = "no_table"


@dataclass(frozen=True)
class TableConfig:
    """Table finding (defaults: the original implementation's 0.015 m and 5 degrees).

    Attributes:
        distance_m: RANSAC inlier distance.
        max_tilt_deg: Largest angle between a table's normal and the vertical.
        ransac_points: Points RANSAC samples from (a random subset, for speed).
        iterations: RANSAC iterations per plane.
        max_planes: Planes looked for before choosing.
        min_inliers: Support a plane needs (points of the full cloud).
        min_height_m: Lowest table top (planes below are floors).
        keep_fraction: Share of a known table's fitted support that must still lie on its plane for it to be kept.
    """

    distance_m: float = 0.015
    max_tilt_deg: float = 5.0
    ransac_points: int = 4000
    iterations: int = 200
    max_planes: int = 3
    min_inliers: int = 500
    min_height_m: float = 0.2
    keep_fraction: float = 0.5


@dataclass
class TableFit:
    """A found table (``status`` ok) or why there is none.

    Attributes:
        status: ``ok``, ``no_depth`` or ``no_table``.
        reason: Why, when not ok.
        normal: (3,) unit normal, pointing up.
        offset_m: d of n . p + d = 0.
        tilt_rad: Angle of the normal from the vertical.
        polygon: (m, 2) convex outline of the inliers, counter-clockwise.
        inliers: Inlier count in the full cloud.
        planes_seen: Planes RANSAC found.
        kept: A known table kept (nothing searched); ``inliers`` is this cloud's support of it, ``fitted_inliers``
            the support it was fitted with.
        fitted_inliers: The support of the fit (``inliers`` for a table found in this cloud).
    """

    status: str
    reason: str = ""
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    offset_m: float = 0.0
    tilt_rad: float = 0.0
    polygon: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    inliers: int = 0
    planes_seen: int = 0
    kept: bool = False
    fitted_inliers: int = 0

    @property
    def ok(self) -> bool:
        return self.status == OK

    def heights(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of ``points`` (n, 3) above the plane, metres."""
        return points @ self.normal.astype(np.float32) + np.float32(self.offset_m)

    def contains_xy(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Whether each (x, y) lies inside the outline, at least ``margin_m`` from its edge (negative: outside by).

        Shapely's answer (`shapely.contains_xy`: strictly inside), every point. With no margin and a convex outline
        (a found table's), most points are decided in numpy by the side of each edge they lie on, several times
        quicker; the points within rounding of an edge's line (`_EDGE_TOLERANCE`) are left to shapely."""
        if len(self.polygon) < 3:
            return np.zeros(len(xy), dtype=bool)
        outline = shapely.Polygon(self.polygon)
        if margin_m:
            outline = outline.buffer(-margin_m)
        elif _convex_counter_clockwise(self.polygon):
            inside, undecided = _inside_convex(self.polygon, xy)
            if np.any(undecided):
                chosen = xy[undecided]
                inside[undecided] = shapely.contains_xy(outline, chosen[:, 0], chosen[:, 1])
            return inside
        return shapely.contains_xy(outline, xy[:, 0], xy[:, 1])


# |cross product| (m^2) below which a point's side of an edge is left to shapely: far above the rounding of the
# float64 products of table-sized coordinates (~1e-16 m^2), far below any distance that matters
_EDGE_TOLERANCE = 1e-10


def _convex_counter_clockwise(polygon: np.ndarray) -> bool:
    """Whether ``polygon`` turns left or goes straight at every vertex and turns once around in all (convex,
    counter-clockwise; a star's outline turns left at every vertex too, but twice around). A turn that rounding
    makes a hair's right is not convex: shapely decides then."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    following = np.roll(edges, -1, axis=0)
    turns = edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0]
    around = float(np.sum(np.arctan2(turns, np.sum(edges * following, axis=1))))
    return bool(np.all(turns >= 0.0)) and abs(around - 2 * np.pi) < 1e-6


def _inside_convex(polygon: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a convex counter-clockwise ``polygon``: which points of ``xy`` lie inside it (left of every edge by more
    than `_EDGE_TOLERANCE`), and which are undecided (within it of an edge's line, and right of none by more)."""
    x, y = xy[:, 0].astype(np.float64), xy[:, 1].astype(np.float64)
    inside = np.ones(len(xy), dtype=bool)
    outside = np.zeros(len(xy), dtype=bool)
    for (ax, ay), (bx, by) in zip(polygon, np.roll(polygon, -1, axis=0)):
        side = (bx - ax) * (y - ay) - (by - ay) * (x - ax)  # (b - a) x (p - a): positive on the edge's left
        inside &= side > _EDGE_TOLERANCE
        outside |= side < -_EDGE_TOLERANCE
    return inside, ~inside & ~outside


def _upward(plane: np.ndarray) -> tuple[np.ndarray, float]:
    normal, offset = plane[:3], float(plane[3])
    norm = float(np.linalg.norm(normal))
    normal, offset = normal / norm, offset / norm
    if normal[2] < 0:
        normal, offset = -normal, -offset
    return normal, offset


def find_table(points: np.ndarray, config: TableConfig = TableConfig(), seed: int = 0,
               known: TableFit | None = None) -> TableFit:
    """The table in ``points`` (n, 3), robot frame with z up; ``known`` (a table found before) is kept while it still
    holds (see the module docstring)."""
    if len(points) < config.min_inliers:
        return TableFit(NO_DEPTH if len(points) == 0 else NO_TABLE,
                        f"{len(points)} valid depth points; a table needs at least {config.min_inliers}")
    if known is not None and known.ok:
        support = int(np.count_nonzero(np.abs(known.heights(points)) < config.distance_m))
        if support >= config.min_inliers and support >= config.keep_fraction * known.fitted_inliers:
            return dataclasses.replace(known, inliers=support, planes_seen=0, kept=True)
    rng = np.random.default_rng(seed)
    sample = points[rng.choice(len(points), size=min(config.ransac_points, len(points)), replace=False)]
    scale = len(points) / len(sample)
    candidates: list[tuple[int, np.ndarray, float, float]] = []
    planes_seen = 0
    for _ in range(config.max_planes):
        if len(sample) < 3 or len(sample) * scale < config.min_inliers:
            break
        plane, inliers = ransac_plane(sample, config.distance_m, config.iterations, rng)
        if len(inliers) * scale < config.min_inliers:
            break
        planes_seen += 1
        normal, offset = _upward(plane)
        tilt = float(np.arccos(np.clip(normal[2], -1.0, 1.0)))
        if tilt <= np.radians(config.max_tilt_deg) and -offset / normal[2] >= config.min_height_m:
            candidates.append((len(inliers), normal, offset, tilt))
            if len(inliers) > len(sample) / 2:
                break
        sample = np.delete(sample, inliers, axis=0)
    if not candidates:
        return TableFit(NO_TABLE, f"no plane within {config.max_tilt_deg:g} deg of horizontal and "
                                  f"{config.min_height_m:g} m up among the {planes_seen} found",
                        planes_seen=planes_seen)
    _, normal, offset, _ = max(candidates, key=lambda c: c[0])
    distance = np.abs(points @ normal.astype(np.float32) + np.float32(offset))
    on_plane = points[distance < config.distance_m]
    if len(on_plane) < config.min_inliers:
        return TableFit(NO_TABLE, f"the best horizontal plane has {len(on_plane)} inliers", planes_seen=planes_seen)
    normal, offset = _refit(on_plane, rng)
    tilt = float(np.arccos(np.clip(normal[2], -1.0, 1.0)))
    outline_sample = on_plane if len(on_plane) <= 10000 else on_plane[rng.choice(len(on_plane), 10000, replace=False)]
    hull = _outline(outline_sample[:, :2])
    return TableFit(OK, normal=normal, offset_m=offset, tilt_rad=tilt, polygon=hull, inliers=len(on_plane),
                    planes_seen=planes_seen, fitted_inliers=len(on_plane))


def ransac_plane(points: np.ndarray, distance_m: float, iterations: int, rng: np.random.Generator,
                 probability: float = 0.99999, block: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """The plane (a, b, c, d) of most support among planes through random triples of ``points`` (n, 3), refined by
    least squares on its inliers, and the indices of the points within ``distance_m`` of it.

    Hypotheses are drawn and scored ``block`` at a time, at most ``iterations``; the search stops once the best
    support makes a better plane unlikely to have been missed (``probability``, as Open3D's ``segment_plane``: a
    table holding most of the points needs one block). Deterministic for a generator state: ties go to the first
    hypothesis drawn.
    """
    points = np.asarray(points, dtype=np.float32)
    best_support, best_plane, drawn = -1, None, 0
    while drawn < iterations:
        count = min(block, iterations - drawn)
        drawn += count
        triples = points[rng.integers(0, len(points), size=(count, 3))]
        normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
        lengths = np.linalg.norm(normals, axis=1)
        usable = lengths > 1e-9  # three points on a line span no plane
        if np.any(usable):
            normals = normals[usable] / lengths[usable, None]
            offsets = -np.einsum("ij,ij->i", normals, triples[usable, 0])
            support = np.count_nonzero(np.abs(points @ normals.T + offsets) < distance_m, axis=0)
            index = int(np.argmax(support))
            if support[index] > best_support:
                best_support, best_plane = int(support[index]), np.append(normals[index], offsets[index])
        if best_support > 0:
            inlier_share = min(best_support / len(points), 1.0 - 1e-12)
            needed = np.log(1.0 - probability) / np.log(1.0 - inlier_share ** 3)
            if drawn >= needed:
                break
    if best_plane is None:
        return np.array([0.0, 0.0, 1.0, 0.0]), np.zeros(0, dtype=np.int64)
    inliers = np.flatnonzero(np.abs(points @ best_plane[:3] + best_plane[3]) < distance_m)
    if len(inliers) >= 3:
        on_plane = points[inliers].astype(np.float64)
        centre = on_plane.mean(axis=0)
        normal = np.linalg.svd(on_plane - centre, full_matrices=False)[2][-1]
        best_plane = np.append(normal, -normal @ centre)
        inliers = np.flatnonzero(np.abs(points @ best_plane[:3].astype(np.float32) + np.float32(best_plane[3]))
                                 < distance_m)
    return best_plane.astype(np.float64), inliers


def _refit(points: np.ndarray, rng: np.random.Generator, limit: int = 20000) -> tuple[np.ndarray, float]:
    """Least-squares plane through ``points`` (a random ``limit`` of them): the normal is the smallest principal axis."""
    if len(points) > limit:
        points = points[rng.choice(len(points), size=limit, replace=False)]
    centre = points.mean(axis=0, dtype=np.float64)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2]
    return _upward(np.array([*normal, -float(normal @ centre)]))


def _outline(xy: np.ndarray, cell_m: float = 0.01) -> np.ndarray:
    """Convex hull of the largest 8-connected patch of ``xy`` on a ``cell_m`` raster (gaps of a cell closed)."""
    origin = xy.min(axis=0) - 2 * cell_m
    cells = np.floor((xy - origin) / cell_m).astype(np.int32)
    shape = cells.max(axis=0) + 3
    image = np.zeros((shape[1], shape[0]), np.uint8)
    image[cells[:, 1], cells[:, 0]] = 1
    image = cv2.morphologyEx(image, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(image, connectivity=8)
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    rows, cols = np.nonzero(labels == largest)
    patch = origin + (np.column_stack([cols, rows]) + 0.5) * cell_m
    hull = cv2.convexHull(patch.astype(np.float32)).reshape(-1, 2).astype(float)
    return hull if _signed_area(hull) >= 0 else hull[::-1]


def _signed_area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


class TableMemory:
    """Which table a stream of frames keeps (the segmenter worker's rule): the last table searched for, kept by
    `find_table` while it still holds, for at most ``kept_frames`` frames after its search (then searched for
    again; 0: in every frame), and forgotten after a jump back in sim time (a reset) or a frame with no table."""

    def __init__(self, kept_frames: int) -> None:
        self.kept_frames = kept_frames
        self._table: TableFit | None = None
        self._frames = 0  # frames since it was searched for
        self._last_stamp_ns = -1

    def known(self, stamp_ns: int) -> TableFit | None:
        """The table to pass to `find_table` for the frame at ``stamp_ns``, if any."""
        if stamp_ns < self._last_stamp_ns or self._frames >= self.kept_frames:
            self._table = None
        self._last_stamp_ns = stamp_ns
        return self._table

    def remember(self, table: TableFit) -> None:
        """What the frame found: a new search's table, the kept one, or none."""
        if table.ok and not table.kept:
            self._table, self._frames = table, 0
        elif table.ok:
            self._frames += 1
        else:
            self._table = None
