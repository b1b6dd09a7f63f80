"""Candidate object boundaries in the image (ch. 2.2.1): Scharr edges of the colour and the depth image, joined.

The x and y Scharr derivatives (OpenCV) of each colour channel and of the depth image give gradient magnitudes:
the colour one is the largest of the three channels' at each pixel, so that two surfaces of different hue but
nearly equal brightness still meet at an edge (the original code took the derivatives of the grey image; the
library's plain and low-texture blocks, brown and grey, differ by 19 grey levels and by 69 in blue, and pressed
flush together they showed no seam in grey, 3-low-texture scene 0 at `49829e9`). Each magnitude is thresholded (the
depth one in metres per pixel, the colour one in levels per pixel, scaled by the Scharr kernel's weight sum so
thresholds read as per-pixel differences), the two binary images are joined, isolated
pixels and small blobs (8-connected components of fewer than ``min_edge_pixels``) are dropped, and each remaining
component is one edge: the pixels a boundary hypothesis is fitted to. Next to a pixel without depth no depth
difference is measured (a missing reading is not an edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SCHARR_WEIGHT = 16.0  # the Scharr kernel's weights either side of its centre sum to 3 + 10 + 3: a unit step gives 16


class EdgeError(ValueError):
    """Images that no edge can be found in (shapes that differ, not 2-D)."""


@dataclass(frozen=True)
class EdgeParams:
    """Thresholds of `edge_image` and `edge_components`.

    Attributes:
        colour_step: A difference in one colour channel between neighbouring pixels (0-255) that makes an edge.
        depth_step_m: A depth difference between neighbouring pixels that makes an edge (original 0.05 m weighted).
        min_edge_pixels: Components with fewer pixels are noise (the original's min_edge_length is in links).
    """

    colour_step: float = 24.0
    depth_step_m: float = 0.01
    min_edge_pixels: int = 12


def gradient_magnitude(image: np.ndarray) -> np.ndarray:
    """The Scharr gradient magnitude of a float image, per pixel of step (NaN treated as 0 difference)."""
    filled = np.array(image, dtype=np.float32)  # a copy: the missing readings are zeroed in it
    valid = np.isfinite(filled)
    filled[~valid] = 0.0
    dx = cv2.Scharr(filled, cv2.CV_32F, 1, 0)
    dy = cv2.Scharr(filled, cv2.CV_32F, 0, 1)
    magnitude = cv2.magnitude(dx, dy) / SCHARR_WEIGHT
    # next to a missing depth there is no measured difference
    near_invalid = cv2.dilate((~valid).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    magnitude[near_invalid] = 0.0
    return magnitude


def colour_gradient_magnitude(colour: np.ndarray) -> np.ndarray:
    """The Scharr gradient magnitude of a colour image (H, W, C), the largest of its channels' at each pixel, per
    pixel of step; a grey image (H, W) is its own one channel."""
    colour = np.ascontiguousarray(colour)
    largest = None
    for channel in (cv2.split(colour) if colour.ndim == 3 else [colour]):
        magnitude = cv2.magnitude(cv2.Scharr(channel, cv2.CV_32F, 1, 0), cv2.Scharr(channel, cv2.CV_32F, 0, 1))
        largest = magnitude if largest is None else cv2.max(largest, magnitude)
    return largest / SCHARR_WEIGHT


def edge_image(colour: np.ndarray | None, depth_m: np.ndarray | None, params: EdgeParams = EdgeParams()) -> np.ndarray:
    """(H, W) bool: the joined, thresholded colour and depth edges (either image may be None; a colour image is
    (H, W, 3) RGB, its edge strength the largest channel's, or (H, W) grey)."""
    shapes = {np.asarray(i).shape[:2] for i in (colour, depth_m) if i is not None}
    if len(shapes) != 1:
        raise EdgeError(f"the colour and depth images must have one shape, got {sorted(shapes)}")
    edges = np.zeros(next(iter(shapes)), dtype=bool)
    if colour is not None:
        edges |= colour_gradient_magnitude(colour) > params.colour_step
    if depth_m is not None:
        edges |= gradient_magnitude(depth_m) > params.depth_step_m
    return edges


def edge_components(edges: np.ndarray, params: EdgeParams = EdgeParams()) -> list[np.ndarray]:
    """Each 8-connected component of ``edges`` with at least ``min_edge_pixels`` pixels, as (k, 2) (column, row)
    pixel arrays, largest first."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(edges.astype(np.uint8), connectivity=8)
    rows, columns = np.nonzero(labels)  # every edge pixel once, in row-major order
    pixel_labels = labels[rows, columns]
    order = np.argsort(pixel_labels, kind="stable")  # grouped by component, row-major within each
    starts = np.searchsorted(pixel_labels[order], np.arange(1, count + 1))
    components = []
    for label in range(1, count):
        if stats[label, cv2.CC_STAT_AREA] >= params.min_edge_pixels:
            chosen = order[starts[label - 1]:starts[label]]
            components.append(np.column_stack([columns[chosen], rows[chosen]]))
    components.sort(key=len, reverse=True)
    return components


__all__ = ["EdgeError", "EdgeParams", "edge_components", "edge_image", "gradient_magnitude"]
