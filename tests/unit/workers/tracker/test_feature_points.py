"""The feature-point proxy on scripted frames: a textured box seen whole, then two thirds hidden by the hand with
what is left looking different (scripted: its texture inverted, so no feature matches), then whole again and moved. The model is never rebuilt from the occluded frame, so the
estimate after the hand leaves is the true motion."""

from __future__ import annotations

import cv2
import numpy as np

from workers.segmenter.cluster import SegmentedCluster
from workers.segmenter.footprint import Rectangle
from workers.tracker.proxies import ProxyInput, make_proxy

METRES_PER_PIXEL = 0.001
TEXTURE = cv2.resize(np.random.default_rng(3).integers(0, 256, (20, 25), dtype=np.uint8), (100, 80),
                     interpolation=cv2.INTER_NEAREST)  # 4-pixel blocks: corners everywhere


def _frame(shift_px: int, visible_columns: slice = slice(None), adjacent: float = 0.0, hand: bool = False):
    """The box's texture at column offset ``shift_px`` in a 200 x 200 image; its cluster made of the visible
    columns; with ``hand``, a plain grey hand over the rest and the visible part's texture inverted."""
    image = np.full((200, 200), 90, np.uint8)
    image[60:140, 50 + shift_px:150 + shift_px] = 255 - TEXTURE if hand else TEXTURE
    columns = np.arange(50 + shift_px, 150 + shift_px)[visible_columns]
    if hand:
        image[50:150, columns[-1] + 1:160 + shift_px] = 200
    rows = np.arange(60, 140)
    u, v = np.meshgrid(columns, rows)
    pixels = np.column_stack([u.ravel(), v.ravel()]).astype(np.uint16)
    points = np.column_stack([0.6 + (pixels[:, 1] - 100.0) * METRES_PER_PIXEL,
                              -(pixels[:, 0] - 100.0) * METRES_PER_PIXEL,
                              np.full(len(pixels), 0.75)]).astype(np.float32)
    cluster = SegmentedCluster(points=points, pixels=pixels, point_count=len(points), centroid=points.mean(axis=0),
                               boundary=np.zeros((0, 2)), rectangle=Rectangle((0.0, 0.0), 0.1, 0.08, 0.0),
                               height_m=0.05, robot_adjacent_fraction=adjacent)
    return ProxyInput(cluster, np.repeat(image[:, :, None], 3, axis=2))


def _estimates(occluded_fraction_seen: float):
    proxy = make_proxy("feature_points")
    first = proxy.estimate(_frame(0))
    model = proxy._model_pose, proxy._model[1].copy()
    hidden = proxy.estimate(_frame(0, slice(0, 35), adjacent=occluded_fraction_seen, hand=True))
    kept = proxy._model_pose == model[0] and np.array_equal(proxy._model[1], model[1])
    after = proxy.estimate(_frame(6))  # the hand gone, the box 6 mm to the right (-y)
    return first, hidden, kept, after


def test_an_occluded_frame_does_not_replace_the_model_and_the_motion_after_it_is_matched_exactly():
    first, hidden, kept, after = _estimates(occluded_fraction_seen=0.3)
    assert abs(first.y_m) < 1e-3 and first.quality == 1.0
    assert hidden.quality == 0.1  # the fallback: the features left visible did not match
    assert kept
    assert after.quality > 0.5  # matched to the model from before the hand came
    assert abs(after.y_m - (first.y_m - 0.006)) < 0.001 and abs(after.x_m - first.x_m) < 0.001
    assert abs(after.theta_rad - first.theta_rad) < 0.02


def test_the_same_frame_without_the_robot_beside_it_starts_a_new_model_there():
    # (what the proxy did at every fallback: the frame after the hand left then matched nothing)
    first, hidden, kept, after = _estimates(occluded_fraction_seen=0.0)
    assert hidden.quality == 0.1 and not kept and after.quality == 0.1
