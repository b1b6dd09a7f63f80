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
  in the first, farther ones and the contact's own point left out).

Each histogram is binarised (1 for a non-empty cell) and then L1-normalised (ch. 4.2.3). The original code built
the local one as a 20 x 20 occupancy at 5 mm, resized it to 6 x 6 and smoothed it with a 5 x 5 Gaussian of sigma 0.2
cells before normalising: a smoothing that small changes a cell by under 1e-5, and a binarised resize is the
coarse occupancy computed here directly.

`FEATURE_VERSION` names this definition; models record it with `FeatureParams` and a learner refuses a model built
with other ones.
"""

from __future__ import annotations

import functools
import math

import msgspec
import numpy as np

from workers.geometry import resample_closed_polyline

FEATURE_VERSION = 1
ROUND_DIGITS = 9  # local coordinates to the nanometre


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


def _normalised_binary(histograms: np.ndarray) -> np.ndarray:
    """Each row binarised (1 for a non-empty cell), then L1-normalised (an empty row stays zero)."""
    binary = (histograms > 0).astype(float)
    totals = binary.sum(axis=1, keepdims=True)
    return np.divide(binary, totals, out=np.zeros_like(binary), where=totals > 0)


def _frames(contacts: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(m, 2, 2): `contact_frame` of every contact."""
    toward = centre[None, :] - contacts
    lengths = np.hypot(toward[:, 0], toward[:, 1])
    if not np.all(lengths > 1e-9):
        raise FeatureError("the contact is at the object's centre: no push frame")
    x_axis = toward / lengths[:, None]
    return np.stack([x_axis, np.column_stack([-x_axis[:, 1], x_axis[:, 0]])], axis=1)


def _local_coordinates(points: np.ndarray, contacts: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, y), each (m, n): every outline point in every contact's frame, rounded to `ROUND_DIGITS` decimals of a
    metre (a point on a cell's edge, such as the contact's own side at local x = 0, must not fall either side of it
    by the rounding of the rotation). Two contiguous arrays rather than one (m, n, 2): every later pass reads one
    coordinate, and strided reads made each pass up to 1.5 times slower."""
    dx = points[None, :, 0] - contacts[:, 0, None]
    dy = points[None, :, 1] - contacts[:, 1, None]
    coordinates = []
    for row in frames[:, 0], frames[:, 1]:
        value = dx * row[:, 0, None] + dy * row[:, 1, None]
        np.round(value, ROUND_DIGITS, out=value)
        value += 0.0  # no negative zero
        coordinates.append(value)
    return coordinates[0], coordinates[1]


def _band_walk(x: np.ndarray, y: np.ndarray, half_width_m: float) -> np.ndarray:
    """(m, n) which outline points each contact's walk selects: from the point nearest the contact, along the outline
    both ways while the points stay within ``half_width_m`` of it in local y (Fig. 31). ``x``, ``y``: (m, n) the
    outline in each contact's frame (whose origin is the contact). The walks are counted, not stepped: each row's
    in-band flags in walking order, the length of the leading run each way, then every point by its steps from
    the start."""
    m, n = x.shape
    nearest = np.argmin(x * x + y * y, axis=1)
    in_band = np.abs(y) <= half_width_m
    # each row in walking order (from its nearest point on), read from the row laid twice end to end: a gather on
    # flat indices, several times quicker than `take_along_axis` with a modulo on arrays of this size
    twice = np.concatenate([in_band, in_band], axis=1).ravel()
    walked = twice[(nearest + 2 * n * np.arange(m))[:, None] + np.arange(n)[None, :]]

    def leading_run(flags: np.ndarray) -> np.ndarray:
        out = ~flags
        return np.where(out.any(axis=1), np.argmax(out, axis=1), flags.shape[1])

    forward, backward = leading_run(walked[:, 1:]), leading_run(walked[:, :0:-1])
    offset = np.arange(n)[None, :] - nearest[:, None]  # each point's steps from the start, walking forward
    offset += n * (offset < 0)
    return (offset <= forward[:, None]) | (offset >= n - backward[:, None])


def _histograms(cells: np.ndarray, keep: np.ndarray, length: int) -> np.ndarray:
    """(m, length): per row of ``cells`` ((m, n) cell indices, overwritten), how many of the entries ``keep``
    selects fall in each cell (the others are counted in a spare cell, then dropped: no gather of the kept
    entries)."""
    m = len(cells)
    cells[~keep] = length
    cells += (length + 1) * np.arange(m)[:, None]
    return np.bincount(cells.ravel(), minlength=m * (length + 1)).reshape(m, length + 1)[:, :length].astype(float)


def local_histograms(points: np.ndarray, contacts: np.ndarray, frames: np.ndarray,
                     params: FeatureParams = FeatureParams(),
                     local: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(m, ``local_bins`` squared): the local descriptor of the resampled outline ``points`` at each contact
    (``local``: the points in the contacts' frames, (x, y) as `_local_coordinates` gives them, when already
    computed)."""
    x, y = _local_coordinates(points, contacts, frames) if local is None else local
    selected = _band_walk(x, y, params.local_half_width_m)
    half, bins = params.local_half_width_m, params.local_bins

    def cell(value: np.ndarray) -> np.ndarray:
        # the square's far edges belong to its last cells, as in numpy's histogram2d (points past them are not kept)
        scaled = value + half
        scaled /= 2 * half
        scaled *= bins
        np.floor(scaled, out=scaled)
        return np.minimum(scaled.astype(int), bins - 1)

    inside = selected
    inside &= np.abs(x) <= half
    inside &= np.abs(y) <= half
    cells = cell(x)
    cells *= bins
    cells += cell(y)
    counts = _histograms(cells, inside, bins * bins)
    return _normalised_binary(counts)


@functools.lru_cache(maxsize=8)
def _radius_edges(params: FeatureParams) -> np.ndarray:
    """The global histogram's radius bin edges, log-spaced (computed once per parameters)."""
    edges = np.geomspace(params.global_min_radius_m, params.global_max_radius_m, params.global_radius_bins + 1)
    edges.flags.writeable = False
    return edges


def global_histograms(points: np.ndarray, contacts: np.ndarray, frames: np.ndarray,
                      params: FeatureParams = FeatureParams(),
                      local: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(m, ``global_angle_bins`` x ``global_radius_bins``): the shape context of the outline ``points`` about each
    contact, its first angle bin starting at the contact-to-centre direction."""
    x, y = _local_coordinates(points, contacts, frames) if local is None else local
    radius = x * x
    radius += y * y
    np.sqrt(radius, out=radius)
    angle = np.arctan2(y, x)
    np.add(angle, 2 * math.pi, out=angle, where=angle < 0)  # into [0, 2 pi)
    angle /= 2 * math.pi
    angle *= params.global_angle_bins
    # the contact's own point (radius 0) has no angle: left out, as shape context leaves out its reference point
    keep = radius < params.global_max_radius_m
    keep &= radius > 0
    # each radius's bin, the nearer ones in the first and the farther in the last: how many inner edges it reaches
    cells = np.minimum(angle.astype(int), params.global_angle_bins - 1)
    cells *= params.global_radius_bins
    cells += np.searchsorted(_radius_edges(params)[1:-1], radius, side="right")
    counts = _histograms(cells, keep, params.global_angle_bins * params.global_radius_bins)
    return _normalised_binary(counts)


def local_histogram(points: np.ndarray, contact: np.ndarray, frame: np.ndarray,
                    params: FeatureParams = FeatureParams()) -> np.ndarray:
    """The local descriptor of one contact (`local_histograms` of one)."""
    return local_histograms(points, np.asarray(contact, dtype=float)[None], np.asarray(frame)[None], params)[0]


def global_histogram(points: np.ndarray, contact: np.ndarray, frame: np.ndarray,
                     params: FeatureParams = FeatureParams()) -> np.ndarray:
    """The global descriptor of one contact (`global_histograms` of one)."""
    return global_histograms(points, np.asarray(contact, dtype=float)[None], np.asarray(frame)[None], params)[0]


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
    frames = _frames(contacts, centre)
    local = _local_coordinates(points, contacts, frames)
    return np.concatenate([local_histograms(points, contacts, frames, params, local),
                           global_histograms(points, contacts, frames, params, local)], axis=1)


__all__ = ["FEATURE_VERSION", "FeatureError", "FeatureParams", "area_centroid", "contact_features", "contact_frame",
           "global_histogram", "global_histograms", "local_histogram", "local_histograms", "outline"]
