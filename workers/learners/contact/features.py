"""Shape features of a push contact (ch. 4.1.2): a local and a global histogram of the object's outline, in the
push's frame, 96 numbers in all.

The outline (the footprint's boundary on the table) is resampled every ``boundary_spacing_m`` along its length. The
frame is the contact's: origin at the contact point, +x toward the object's centre, +y to its left.

* **local** (6 x 6 = 36): walking along the outline to either side of the contact while the points stay within
  ``local_half_width_m`` (0.05 m) of the contact in local y (Fig. 31), the points' occupancy of a square of side
  2 x ``local_half_width_m`` centred on the contact, in ``local_bins`` x ``local_bins`` cells;
* **global** (12 x 5 = 60): shape context about the contact (Fig. 32), every outline point's angle from the
  contact-to-centre direction (``global_angle_bins`` bins, the first starting at that direction) and log distance
  (``global_radius_bins`` bins, log-spaced from ``global_min_radius_m`` to ``global_max_radius_m``, nearer points
  in the first, farther ones left out).

Each histogram is binarised (1 for a non-empty cell) and then L1-normalised (ch. 4.2.3). The original code built
the local one as a 20 x 20 occupancy at 5 mm, resized it to 6 x 6 and smoothed it with a 5 x 5 Gaussian of sigma 0.2
cells before normalising: a smoothing that small changes a cell by under 1e-5, and a binarised resize is the
coarse occupancy computed here directly.

`FEATURE_VERSION` names this definition; models record it with `FeatureParams` and a learner refuses a model built
with other ones.
"""

from __future__ import annotations

import math

import msgspec
import numpy as np

from workers.geometry import resample_closed_polyline

FEATURE_VERSION = 1


class FeatureError(ValueError):
    """An outline or contact no feature can be computed from."""


class FeatureParams(msgspec.Struct, kw_only=True, frozen=True):
    """The feature definition's parameters (ch. 4.1.2; `original_implementation.md`)."""

    boundary_spacing_m: float = 0.005
    local_bins: int = 6
    local_half_width_m: float = 0.05
    global_angle_bins: int = 12
    global_radius_bins: int = 5
    global_min_radius_m: float = 0.5 / 32
    global_max_radius_m: float = 0.5

    @property
    def local_length(self) -> int:
        return self.local_bins * self.local_bins

    @property
    def length(self) -> int:
        return self.local_length + self.global_angle_bins * self.global_radius_bins


def outline(boundary: np.ndarray, params: FeatureParams = FeatureParams()) -> np.ndarray:
    """The outline ``boundary`` ((n, 2), in order) resampled every ``boundary_spacing_m``.

    Raises:
        FeatureError: fewer than 3 points, values not finite, or no length.
    """
    boundary = np.asarray(boundary, dtype=float).reshape(-1, 2)
    if len(boundary) < 3 or not np.all(np.isfinite(boundary)):
        raise FeatureError(f"an outline needs at least 3 finite points, got {len(boundary)}")
    try:
        return resample_closed_polyline(boundary, params.boundary_spacing_m)
    except ValueError as error:
        raise FeatureError(str(error)) from None


def area_centroid(boundary: np.ndarray) -> np.ndarray:
    """The area centroid of the polygon ``boundary`` (its vertex mean when it encloses no area)."""
    points = np.asarray(boundary, dtype=float).reshape(-1, 2)
    x, y = points[:, 0], points[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = cross.sum() / 2
    if abs(area) < 1e-12:
        return points.mean(axis=0)
    return np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6 * area)


def contact_frame(contact: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(2, 2) rows: the local x axis (contact toward centre) and y axis, in the robot frame.

    Raises:
        FeatureError: the contact at the centre.
    """
    toward = np.asarray(centre, dtype=float) - np.asarray(contact, dtype=float)
    length = float(np.linalg.norm(toward))
    if not length > 1e-9:
        raise FeatureError("the contact is at the object's centre: no push frame")
    x_axis = toward / length
    return np.array([x_axis, [-x_axis[1], x_axis[0]]])


def _normalised_binary(histogram: np.ndarray) -> np.ndarray:
    binary = (histogram.ravel() > 0).astype(float)
    total = binary.sum()
    return binary / total if total > 0 else binary


def _nearest_index(points: np.ndarray, contact: np.ndarray) -> int:
    return int(np.argmin(np.sum((points - contact) ** 2, axis=1)))


def local_histogram(points: np.ndarray, contact: np.ndarray, frame: np.ndarray,
                    params: FeatureParams = FeatureParams()) -> np.ndarray:
    """The local descriptor (``local_bins`` squared) of the resampled outline ``points`` at ``contact``."""
    local = (points - contact) @ frame.T
    n, start = len(points), _nearest_index(points, contact)
    selected = {start}
    for step in (1, -1):  # walk to either side while the points stay in the band (Fig. 31)
        index = start
        for _ in range(n - 1):
            index = (index + step) % n
            if abs(local[index, 1]) > params.local_half_width_m or index in selected:
                break
            selected.add(index)
    chosen = local[sorted(selected)]
    half = params.local_half_width_m
    histogram, _, _ = np.histogram2d(chosen[:, 0], chosen[:, 1], bins=params.local_bins,
                                     range=[[-half, half], [-half, half]])
    return _normalised_binary(histogram)


def global_histogram(points: np.ndarray, contact: np.ndarray, frame: np.ndarray,
                     params: FeatureParams = FeatureParams()) -> np.ndarray:
    """The shape context (``global_angle_bins`` x ``global_radius_bins``) of the outline ``points`` about
    ``contact``, its first angle bin starting at the contact-to-centre direction."""
    local = (points - contact) @ frame.T
    radius = np.hypot(local[:, 0], local[:, 1])
    angle = np.mod(np.arctan2(local[:, 1], local[:, 0]), 2 * math.pi)
    edges = np.geomspace(params.global_min_radius_m, params.global_max_radius_m, params.global_radius_bins + 1)
    keep = radius < params.global_max_radius_m
    radial = np.clip(np.searchsorted(edges, radius[keep], side="right") - 1, 0, params.global_radius_bins - 1)
    angular = np.minimum((angle[keep] / (2 * math.pi) * params.global_angle_bins).astype(int),
                         params.global_angle_bins - 1)
    histogram = np.zeros((params.global_angle_bins, params.global_radius_bins))
    np.add.at(histogram, (angular, radial), 1.0)
    return _normalised_binary(histogram)


def contact_features(boundary: np.ndarray, contacts: np.ndarray, centre: np.ndarray | None = None,
                     params: FeatureParams = FeatureParams()) -> np.ndarray:
    """(m, 96) features of each of ``contacts`` ((m, 2)) on the outline ``boundary`` about ``centre`` (None: the
    outline's area centroid): the local descriptor, then the global one.

    Raises:
        FeatureError: a bad outline, a contact not finite or at the centre.
    """
    points = outline(boundary, params)
    centre = area_centroid(np.asarray(boundary, dtype=float).reshape(-1, 2)) if centre is None else \
        np.asarray(centre, dtype=float)
    contacts = np.asarray(contacts, dtype=float).reshape(-1, 2)
    if not (np.all(np.isfinite(contacts)) and np.all(np.isfinite(centre))):
        raise FeatureError("contacts and the centre must be finite")
    rows = []
    for contact in contacts:
        frame = contact_frame(contact, centre)
        rows.append(np.concatenate([local_histogram(points, contact, frame, params),
                                    global_histogram(points, contact, frame, params)]))
    return np.array(rows).reshape(-1, params.length)


__all__ = ["FEATURE_VERSION", "FeatureError", "FeatureParams", "area_centroid", "contact_features", "contact_frame",
           "global_histogram", "local_histogram", "outline"]
