"""Object footprints in the table plane: the ordered concave boundary and the minimum-area rectangle.

The boundary is traced on an occupancy raster of the footprint (``cell_m`` cells, 5 mm like the voxels): the
points are drawn into a small image, gaps up to 2 ``close_cells`` cells are closed (morphological closing, as the
points of one surface are a few millimetres apart), and OpenCV's border following gives the outer contour of the
largest blob, in order (`concave_boundaries`: of every blob; a cluster the arm lies across can show two, the
clustering's tolerance joining what the raster keeps apart). Concavities wider than about two cells are kept, as
in the original implementation's alpha shape (alpha 0.01 m). Vertices are cell centres: the boundary lies within
half a cell of the points' outline. The contact-location features of ch. 4 are computed on this boundary.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Rectangle:
    """A rotated rectangle: centre (x, y), the longer and shorter sides, the longer side's angle in [-pi/2, pi/2)."""

    centre: tuple[float, float]
    length_m: float
    width_m: float
    angle_rad: float


def concave_boundary(xy: np.ndarray, cell_m: float = 0.005, close_cells: int = 1) -> np.ndarray:
    """The ordered counter-clockwise boundary (m, 2) of the points ``xy`` (n, 2), without a closing repeat: of the
    largest blob when the points fall into several.

    Fewer than three points are returned as they are.
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 3:
        return xy.copy()
    return concave_boundaries(xy, cell_m, close_cells)[0]


def concave_boundaries(xy: np.ndarray, cell_m: float = 0.005, close_cells: int = 1) -> list[np.ndarray]:
    """The ordered counter-clockwise boundary (m, 2) of every blob the points ``xy`` (n >= 1, 2) fall into on the
    raster, largest first (`concave_boundary` is the first)."""
    xy = np.asarray(xy, dtype=float)
    pad = close_cells + 1
    origin = xy.min(axis=0) - pad * cell_m
    cells = np.floor((xy - origin) / cell_m).astype(np.int32)
    shape = cells.max(axis=0) + pad + 1
    image = np.zeros((shape[1], shape[0]), np.uint8)
    image[cells[:, 1], cells[:, 0]] = 255
    if close_cells:
        image = cv2.morphologyEx(image, cv2.MORPH_CLOSE, np.ones((2 * close_cells + 1,) * 2, np.uint8))
    contours, _ = cv2.findContours(image, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    boundaries = []
    for contour in sorted(contours, key=cv2.contourArea, reverse=True):
        boundary = origin + (contour.reshape(-1, 2) + 0.5) * cell_m
        boundaries.append(boundary[::-1] if _signed_area(boundary) < 0 else boundary)
    return boundaries


def _signed_area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def min_area_rectangle(xy: np.ndarray) -> Rectangle:
    """The minimum-area rectangle of ``xy`` (n >= 1, 2) (OpenCV's rotating calipers)."""
    (cx, cy), (a, b), angle_deg = cv2.minAreaRect(np.ascontiguousarray(xy, dtype=np.float32).reshape(-1, 1, 2))
    angle = np.radians(angle_deg)
    if b > a:  # make the angle that of the longer side
        a, b, angle = b, a, angle + np.pi / 2
    angle = (angle + np.pi / 2) % np.pi - np.pi / 2
    return Rectangle((float(cx), float(cy)), float(a), float(b), float(angle))


def polygon_area(polygon: np.ndarray) -> float:
    """Area of a simple polygon (m, 2), m^2 (positive either way round)."""
    return abs(_signed_area(polygon)) if len(polygon) >= 3 else 0.0
