"""Perceptual proxies and the single-object tracker on analytic depth images (no renderer)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.support.synthetic_depth import Box, SyntheticCamera
from workers.segmenter.segmentation import segment
from workers.tracker.proxies import ProxyFailed, ProxyInput, ProxyUnsure, make_proxy, proxy_names, register_proxy
from workers.tracker.proxies.ellipse import fit_ellipse
from workers.tracker.proxies.sphere import fit_sphere
from workers.tracker.tracker import SingleObjectTracker

FRAME_NS = 33_333_333


def _clusters(*boxes: Box):
    camera = SyntheticCamera(boxes=list(boxes))
    return segment(camera.depth(), camera.intrinsics, camera.pose).clusters


def test_the_registry_lists_the_thesis_proxies_and_refuses_unknown_names():
    assert set(proxy_names()) >= {"centroid", "sphere", "bounding_box", "ellipse", "feature_points"}
    with pytest.raises(ValueError, match="unknown proxy 'hull'.*centroid"):
        make_proxy("hull")
    with pytest.raises(ValueError, match="already registered"):
        @register_proxy
        class Impostor:
            name = "centroid"


def test_the_bounding_box_proxy_gives_the_centre_and_long_axis_of_a_box():
    (cluster,) = _clusters(Box(0.78, -0.1, (0.2, 0.08, 0.05), yaw=0.6))
    estimate = make_proxy("bounding_box").estimate(ProxyInput(cluster))
    assert np.hypot(estimate.x_m - 0.78, estimate.y_m + 0.1) < 0.004
    assert abs(estimate.theta_rad - 0.6) < 0.03 and estimate.period_rad == pytest.approx(np.pi)
    assert estimate.quality > 0.9


def test_the_centroid_and_ellipse_proxies_on_a_box():
    (cluster,) = _clusters(Box(0.78, 0.1, (0.2, 0.08, 0.05), yaw=-0.4))
    centroid = make_proxy("centroid").estimate(ProxyInput(cluster))
    ellipse = make_proxy("ellipse").estimate(ProxyInput(cluster))
    assert np.hypot(centroid.x_m - 0.78, centroid.y_m - 0.1) < 0.02  # visible points lean toward the camera
    assert centroid.theta_rad is None
    assert abs(ellipse.theta_rad + 0.4) < 0.05 and ellipse.quality > 0.4


def test_ellipse_and_sphere_fits_on_exact_points():
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    xy = np.column_stack([0.1 * np.cos(t), 0.03 * np.sin(t)]) @ np.array([[np.cos(0.5), np.sin(0.5)],
                                                                           [-np.sin(0.5), np.cos(0.5)]])
    centre, major, minor, angle = fit_ellipse(xy + (0.7, 0.1))
    assert np.allclose(centre, (0.7, 0.1)) and abs(angle - 0.5) < 1e-6 and major > 2 * minor
    rng = np.random.default_rng(1)
    directions = rng.normal(size=(300, 3))
    directions[:, 2] = np.abs(directions[:, 2])  # the visible upper half
    ball = (0.8, -0.1, 0.78) + 0.05 * directions / np.linalg.norm(directions, axis=1, keepdims=True)
    outliers = rng.uniform((0.7, -0.2, 0.72), (0.9, 0.0, 0.8), size=(60, 3))
    centre, radius, share = fit_sphere(np.vstack([ball, outliers]))
    assert np.linalg.norm(centre - (0.8, -0.1, 0.78)) < 0.002 and abs(radius - 0.05) < 0.002 and share > 0.75
    with pytest.raises(ProxyFailed, match="4 points"):
        fit_sphere(ball[:3])


def test_theta_is_unwrapped_through_a_half_turn_and_never_flips():
    tracker = SingleObjectTracker(make_proxy("bounding_box"))
    thetas = []
    for k, yaw in enumerate(np.linspace(0.0, 3.6, 37)):  # past pi: an axis would flip without unwrapping
        state = tracker.update(k * FRAME_NS, _clusters(Box(0.78, 0.0, (0.2, 0.08, 0.05), yaw=yaw)))
        assert state.detected
        thetas.append(state.object.theta_rad)
    assert np.allclose(thetas, np.linspace(0.0, 3.6, 37), atol=0.03)
    assert state.object.theta_dot_radps == pytest.approx(0.1 / (FRAME_NS * 1e-9), rel=0.3)


def test_the_tracker_takes_the_largest_cluster_then_the_nearest_and_reports_no_detection_rather_than_jumping():
    big, small = Box(0.75, -0.2, (0.2, 0.12, 0.06)), Box(0.75, 0.25, (0.06, 0.06, 0.06))
    tracker = SingleObjectTracker(make_proxy("bounding_box"))
    first = tracker.update(0, _clusters(big, small))
    assert first.detected and abs(first.object.y_m + 0.2) < 0.01  # the largest
    moved = Box(0.77, -0.2, big.size)
    second = tracker.update(FRAME_NS, _clusters(moved, small))
    assert second.detected and abs(second.object.x_m - 0.77) < 0.005
    assert second.object.x_dot_mps == pytest.approx(0.6, rel=0.15)
    gone = tracker.update(2 * FRAME_NS, _clusters(small))  # the object vanished (fell, or fully occluded)
    assert not gone.detected and "no cluster near" in gone.reason
    assert (gone.object.x_m, gone.object.y_m) == (second.object.x_m, second.object.y_m)
    assert gone.object.x_dot_mps == 0.0
    back = tracker.update(3 * FRAME_NS, _clusters(moved, small))
    assert back.detected and abs(back.object.y_m + 0.2) < 0.01
    failed = tracker.update(4 * FRAME_NS, [], segmentation_reason="no_table: nothing horizontal")
    assert not failed.detected and "segmentation failed" in failed.reason
    tracker.reset()
    assert abs(tracker.update(5 * FRAME_NS, _clusters(small)).object.y_m - 0.25) < 0.01  # after a reset: the largest


def test_an_object_hidden_by_the_hand_moves_with_it_for_the_registered_model_and_holds_for_the_thesiss_proxies():
    box = Box(0.70, 0.0, (0.10, 0.06, 0.04))
    model, centroid = SingleObjectTracker(make_proxy("registered_model")), SingleObjectTracker(make_proxy("centroid"))
    hand = np.array([[0.60, 0.0], [0.40, 0.4]])  # the right hand behind the box, the left one far
    first = [tracker.update(0, _clusters(box), hands=hand) for tracker in (model, centroid)]
    assert all(track.detected for track in first)
    for k in range(1, 6):  # the hand covers the box and pushes it 1 cm a frame: nothing of it is seen
        hand = hand + [[0.01, 0.0], [0.0, 0.0]]
        carried, held = (t.update(k * FRAME_NS, [], hands=hand) for t in (model, centroid))
        assert not carried.detected and carried.hidden_by_hand and "hidden by the hand" in carried.reason
        assert carried.object.x_m == pytest.approx(0.70 + 0.01 * k, abs=0.003) and carried.object.occluded_fraction == 1
        assert carried.object.frames_since_good_fit == k and carried.object.x_dot_mps == pytest.approx(0.3)
        assert not held.detected and not held.hidden_by_hand and held.object.x_m == first[1].object.x_m
    leaving = hand + [[-0.02, 0.0], [0.0, 0.0]]  # the hand draws back, still over it: a hand pushes, never pulls
    stays = model.update(6 * FRAME_NS - FRAME_NS // 2, [], hands=leaving)
    assert stays.hidden_by_hand and stays.object.x_m == pytest.approx(0.75, abs=0.003)
    back = model.update(6 * FRAME_NS, _clusters(Box(0.755, 0.0, box.size)), hands=hand)  # the hand lifts off
    assert back.detected and back.object.x_m == pytest.approx(0.755, abs=0.003)
    # A hand that has just come over the object hides it without carrying it.
    arriving = np.array([[0.40, -0.4], [0.40, 0.4]])
    assert model.update(7 * FRAME_NS, _clusters(Box(0.755, 0.0, box.size)), hands=arriving).detected
    covered = model.update(8 * FRAME_NS, [], hands=np.array([[0.64, 0.0], [0.40, 0.4]]))
    assert covered.hidden_by_hand and covered.object.x_m == pytest.approx(0.755, abs=0.003)
    # A hand out of reach does not carry the object: it is lost, and the state holds.
    far = np.array([[0.40, -0.4], [0.40, 0.4]])
    assert model.update(9 * FRAME_NS, _clusters(Box(0.755, 0.0, box.size)), hands=far).detected
    gone = model.update(10 * FRAME_NS, [], hands=far + [[0.02, 0.0], [0.0, 0.0]])
    assert not gone.detected and not gone.hidden_by_hand


def test_the_occluded_fraction_grows_when_part_of_the_object_is_hidden():
    tracker = SingleObjectTracker(make_proxy("centroid"))
    tracker.update(0, _clusters(Box(0.75, 0.0, (0.2, 0.1, 0.05))))
    occluder = Box(0.72, 0.0, (0.08, 0.3, 0.04), base_z=0.72 + 0.2)  # an arm above, hiding a band of the box
    camera = SyntheticCamera(boxes=[Box(0.75, 0.0, (0.2, 0.1, 0.05)), occluder])
    mask = np.isfinite(SyntheticCamera(rects=[], boxes=[occluder]).depth())
    clusters = segment(camera.depth(), camera.intrinsics, camera.pose, mask).clusters
    state = tracker.update(FRAME_NS, clusters)
    assert state.detected and 0.05 < state.object.occluded_fraction < 0.9


def test_the_sphere_proxy_stays_within_the_clusters_own_extent():
    from workers.segmenter.cluster import SegmentedCluster
    from workers.segmenter.footprint import Rectangle

    # A 4 cm patch of a 0.25 m sphere whose centre lies 0.2 m to the side: the best sphere through the points is
    # far larger than the object, and centred off it.
    rng = np.random.default_rng(2)
    centre = np.array([0.9, 0.0, 0.59])
    towards = np.array([0.7, 0.0, 0.74]) - centre
    directions = towards / np.linalg.norm(towards) + rng.normal(0, 0.08, (600, 3))
    points = (centre + 0.25 * directions / np.linalg.norm(directions, axis=1, keepdims=True)).astype(np.float32)
    assert np.ptp(points[:, :2], axis=0).max() < 0.13
    unbounded, radius, _ = fit_sphere(points)
    assert radius > 0.2 and unbounded[0] > 0.85  # (what the fit alone gives: 20 cm beside the object)
    cluster = SegmentedCluster(points=points, pixels=np.zeros((len(points), 2), np.uint16), point_count=len(points),
                               centroid=points.mean(axis=0), boundary=np.zeros((0, 2)),
                               rectangle=Rectangle((0.7, 0.0), 0.05, 0.05, 0.0), height_m=0.03,
                               robot_adjacent_fraction=0.0)
    estimate = make_proxy("sphere").estimate(ProxyInput(cluster))
    low, high = points.min(axis=0), points.max(axis=0)
    assert low[0] <= estimate.x_m <= high[0] and low[1] <= estimate.y_m <= high[1]


def test_the_registered_model_is_captured_afresh_once_a_tipped_object_is_seen_outside_it_and_again_clear():
    """A standing bottle-sized box falls onto its side under the hand: the model of its 7 x 4.5 cm top no longer
    explains the 20 cm outline, most of which lies outside it (what the hand hides only removes outline: an object
    seen outside its model changed its shape): unsure of it (the tracker holds it) until three such frames of one
    size came in a row, when the model is the outline seen, provisionally (the hand may cut it); seen clear of the
    robot for three frames, the model is the whole new outline. A hand that only hides part of the standing box is
    no reason: its cut outline never becomes the model."""
    standing, lying = Box(0.70, 0.0, (0.07, 0.045, 0.2)), Box(0.70, -0.10, (0.07, 0.2, 0.045))
    proxy = make_proxy("registered_model")
    assert proxy.estimate(ProxyInput(_clusters(standing)[0])).y_m == pytest.approx(0.0, abs=0.003)
    over_standing = Box(0.68, -0.01, (0.06, 0.05, 0.04), base_z=0.72 + 0.24)  # hides 57 % of its outline
    (cut,) = [c for c in _under([standing], over_standing) if c.robot_adjacent_fraction > 0]
    for _ in range(5):
        kept = proxy.estimate(ProxyInput(cut))
        assert kept.y_m == pytest.approx(0.0, abs=0.004) and kept.x_m == pytest.approx(0.70, abs=0.004)
    hand = Box(0.70, -0.06, (0.06, 0.06, 0.04), base_z=0.72 + 0.08)
    under_hand = _under([lying], hand)[0]
    assert under_hand.robot_adjacent_fraction > 0
    for _ in range(2):  # the model does not explain it, and the new shape is not yet known to have settled
        with pytest.raises(ProxyUnsure, match="outside the model: the object is changing its shape"):
            proxy.estimate(ProxyInput(under_hand))
    captured = proxy.estimate(ProxyInput(under_hand))
    assert captured.y_m == pytest.approx(-0.10, abs=0.02) and captured.x_m == pytest.approx(0.70, abs=0.01)
    assert captured.frames_since_good_fit == 0 and proxy._provisional  # captured, provisionally
    clear = _clusters(lying)[0]
    assert clear.robot_adjacent_fraction == 0
    seen = [proxy.estimate(ProxyInput(clear)) for _ in range(3)]
    assert seen[2].y_m == pytest.approx(-0.10, abs=0.003) and seen[2].x_m == pytest.approx(0.70, abs=0.003)
    assert seen[2].frames_since_good_fit == 0 and not proxy._provisional
    moved = proxy.estimate(ProxyInput(_clusters(Box(0.71, -0.10, lying.size))[0]))
    assert moved.x_m == pytest.approx(0.71, abs=0.003) and moved.quality > 0.9


def _under(boxes: list[Box], *arms: Box):
    """The clusters of ``boxes`` with ``arms`` above them, the arms masked as the robot."""
    camera = SyntheticCamera(boxes=boxes + list(arms))
    mask = np.isfinite(SyntheticCamera(rects=[], boxes=list(arms)).depth())
    return segment(camera.depth(), camera.intrinsics, camera.pose, mask).clusters


def test_the_registered_model_takes_every_part_of_an_object_the_arm_splits_and_nothing_beside_it():
    """A 30 cm brush-like box with an arm across its middle shows as two clusters. The registered model registers
    both parts, though neither centroid is near the whole's; when the arm then covers the part it was following,
    it takes the far part instead of losing the object. A box beside the brush is never taken as a part of it. The
    thesis's centroid proxy keeps its definition (the nearest cluster) and loses the brush."""
    brush, beside = Box(0.70, 0.05, (0.07, 0.30, 0.04)), Box(0.70, -0.15, (0.06, 0.06, 0.06))
    proxy = make_proxy("registered_model")
    seen: list[ProxyInput] = []
    estimate = proxy.estimate
    proxy.estimate = lambda observation: seen.append(observation) or estimate(observation)
    model, centroid = SingleObjectTracker(proxy), SingleObjectTracker(make_proxy("centroid"))
    for tracker in (model, centroid):
        assert tracker.update(0, _clusters(brush, beside)).detected
    moved = Box(0.71, 0.05, brush.size)
    arm = Box(0.66, 0.06, (0.35, 0.08, 0.04), base_z=0.72 + 0.08)  # across the brush's middle, reaching in
    split = _under([moved, beside], arm)
    on_brush = [c for c in split if abs(c.centroid[0] - 0.71) < 0.03 and c.centroid[1] > -0.1]
    assert len(on_brush) == 2 and all(c.robot_adjacent_fraction > 0 for c in on_brush)
    track = model.update(FRAME_NS, split)
    assert track.detected and track.object.x_m == pytest.approx(0.71, abs=0.004)
    assert track.object.y_m == pytest.approx(0.05, abs=0.004)
    parts = [seen[-1].cluster] + seen[-1].fragments  # both parts, not the box beside
    assert sorted(c.point_count for c in parts) == sorted(c.point_count for c in on_brush)
    lost = centroid.update(FRAME_NS, split)  # each part's centroid is far from the whole's
    assert not lost.detected and "no cluster near" in lost.reason
    # The arm moves over the part the tracker followed (the nearest to the last detection): the far end remains.
    followed = seen[-1].cluster
    cover = Box(0.70, float(followed.centroid[1]), (0.35, 0.16, 0.04), base_z=0.72 + 0.08)
    far_end = _under([moved, beside], cover)
    remaining = [c for c in far_end if abs(c.centroid[0] - 0.71) < 0.03 and c.centroid[1] > -0.1]
    assert len(remaining) == 1 and np.linalg.norm(remaining[0].centroid[:2] - followed.centroid[:2]) > 0.08
    still = model.update(2 * FRAME_NS, far_end)
    assert still.detected and still.object.x_m == pytest.approx(0.71, abs=0.006)
    assert still.object.y_m == pytest.approx(0.05, abs=0.006)


def test_the_registered_model_believes_a_far_registration_only_when_it_explains_enough_of_the_object():
    """A registration that moves the model farther than ``max_motion_m`` from its last pose (out of the trust
    region) is believed only when it fits well and sees a good share of the model's outline: a small
    piece of a long object fits at many places along it (in a recorded run the model of a 30 cm brush slid 17.6 cm
    along its axis on a frame that showed only its tip). The whole object seen there is believed."""
    from workers.tracker.proxies.registered_model import _Fit

    brush = Box(0.70, 0.05, (0.07, 0.30, 0.04))
    moved = Box(0.70, -0.07, brush.size)  # 12 cm along its axis in one frame
    arm = Box(0.70, -0.02, (0.30, 0.30, 0.04), base_z=0.72 + 0.08)  # covers all but the moved brush's far end
    stub = [c for c in _under([moved], arm) if c.robot_adjacent_fraction > 0]
    assert len(stub) == 1 and stub[0].centroid[1] < -0.17
    proxy = make_proxy("registered_model")
    start = proxy.estimate(ProxyInput(_clusters(brush)[0]))
    # every start registers the stub where the moved brush truly is, and well: only the share seen is against it
    register = proxy._fit
    proxy._fit = lambda visible, t, theta, anchor=None: _Fit(np.array([0.70, -0.07]), start.theta_rad, 0.95, 0.001)
    with pytest.raises(ProxyFailed, match=r"no good fit within 0.02 m .* moved it 0.1[12]\d m"):
        proxy.estimate(ProxyInput(stub[0]))
    assert np.allclose(proxy.outline().mean(axis=0), [0.70, 0.05], atol=0.003)  # the model stays where it was
    proxy._fit = register
    whole = proxy.estimate(ProxyInput(_clusters(moved)[0]))  # the whole brush seen there: believed
    assert whole.y_m == pytest.approx(-0.07, abs=0.004) and whole.x_m == pytest.approx(0.70, abs=0.004)
    near = proxy.estimate(ProxyInput(_clusters(Box(0.70, -0.085, brush.size))[0]))  # 1.5 cm on: inside the region
    assert near.y_m == pytest.approx(-0.085, abs=0.004)
    # The tracker holds an object its proxy is unsure of (in view, placed nowhere believable), though a hand that
    # pushes is at it: carried with the hand, a model the hand slides along moves off the object.
    proxy = make_proxy("registered_model")
    tracker = SingleObjectTracker(proxy)
    hand = np.array([[0.70, -0.06], [0.40, 0.4]])  # over the brush, 11 cm from its centre
    assert tracker.update(0, _clusters(brush), hands=hand).detected
    proxy._fit = lambda visible, t, theta, anchor=None: _Fit(np.array([0.70, -0.20]), start.theta_rad, 0.95, 0.001)
    held = tracker.update(FRAME_NS, _clusters(brush), hands=hand + [[0.0, 0.01], [0.0, 0.0]])
    assert not held.detected and not held.hidden_by_hand and "proxy failed: no good fit" in held.reason
    assert (held.object.x_m, held.object.y_m) == pytest.approx((0.70, 0.05), abs=0.004)


@pytest.mark.parametrize("min_information", [0.0, None])
def test_the_registered_model_stays_put_along_what_the_visible_outline_does_not_constrain(min_information):
    """With both ends of a long box hidden by the robot only its sides show, and nothing seen says where along its
    axis it is: registration keeps the model where it was last placed along the axis, rather than carrying it on
    with the last frame's motion (measured: a small brush at rest, seen as a strip of one side, slid 4.5 cm along
    its axis and then 10 cm back), while across the axis it still follows what is seen. Without the test
    (``min_information`` 0) the model drifts on along the axis, as the measurement found."""
    options = {} if min_information is None else {"min_information": min_information, "min_turn_information": 0.0}
    tracker = SingleObjectTracker(make_proxy("registered_model", **options))
    size = (0.07, 0.30, 0.04)
    assert tracker.update(0, _clusters(Box(0.70, 0.05, size))).detected
    assert tracker.update(FRAME_NS, _clusters(Box(0.70, 0.06, size))).object.y_m == pytest.approx(0.06, abs=0.003)
    ends = [Box(0.70, y, (0.20, 0.08, 0.04), base_z=0.72 + 0.08) for y in (0.06 + 0.15, 0.06 - 0.15)]
    for k in range(1, 5):  # at rest along the axis, sliding across it; the ends hidden
        x = 0.70 + 0.004 * k
        sides = [c for c in _under([Box(x, 0.06, size)], *ends) if c.robot_adjacent_fraction > 0]
        assert len(sides) == 1
        track = tracker.update((k + 1) * FRAME_NS, sides)
        # within 3.5 mm: the footprint is traced on 5 mm cells, its boundary within half a cell of the points
        assert track.detected and track.object.x_m == pytest.approx(x, abs=0.0035)
    if min_information is None:
        assert track.object.y_m == pytest.approx(0.06, abs=0.004)
    else:
        assert track.object.y_m > 0.06 + 0.02


def _rectangle(x0, x1, y0, y1):
    """The corners of an axis-aligned rectangle on the table, in order."""
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


@pytest.mark.parametrize("shares", [True, False])
def test_what_the_visible_outline_constrains_weakly_moves_the_registered_model_only_in_part(shares):
    """A 25 cm brush at rest, the robot over one end (its cut flagged as an occlusion edge): its sides fix it across
    its axis, and only the end seen fixes it along it, weakly. The end's outline goes 2.5 mm back and forth between
    frames (the raster), and the fits with it: the model kept moves along the axis only in part, while across it
    it follows what is seen (measured on recorded frames: a hair brush under the fingertips-down push, its fits
    0.5-1.2 cm back and forth along its handle, ended 1.4-1.8 cm off). Without the shares (``full_information``
    at ``min_information``) the model goes all the way with every fit."""
    options = {} if shares else {"full_information": 0.0, "full_turn_information": 0.0}
    proxy = make_proxy("registered_model", **options)
    proxy.estimate(ProxyInput(_outlined(_rectangle(0.685, 0.715, -0.125, 0.125))))
    def cut(xy):  # the robot's cut across the brush
        return xy[:, 1] > 0.026

    along = []
    for k in range(12):
        end = -0.125 + (0.0025 if k % 2 == 0 else -0.0025)
        along.append(proxy.estimate(ProxyInput(_outlined(_rectangle(0.685, 0.715, end, 0.03), cut))).y_m)
    swing = np.ptp(along[4:])
    assert swing < 0.002 if shares else swing > 0.0045
    across = proxy.estimate(ProxyInput(_outlined(_rectangle(0.688, 0.718, -0.125, 0.03), cut)))
    assert across.x_m == pytest.approx(0.703, abs=0.001)


@pytest.mark.parametrize("grown_share, lean_reach_m", [(None, None), (1.0, 0.0), (1.0, None)])
def test_the_registered_model_is_captured_again_when_the_object_seen_clear_shows_more_than_it(grown_share,
                                                                                               lean_reach_m):
    """The first frame showed a 25 cm brush 2 cm short (measured in a rendered eval: 28 cm of a 30 cm brush, the next
    frames all of it, nothing of the robot in view). Seen whole and clear of the robot, the object shows more than
    the model has, so after ``recapture_frames`` such frames of one size the model is the outline seen: the estimate
    is the whole brush's centre. Without it (``grown_share`` 1) the short model stays short: its footprint reported
    is grown to what is seen beyond it (`_leaning`) less its tolerance, 2 mm off, and with neither (``lean_reach_m``
    0) 1 cm off."""
    options = {name: value for name, value in (("grown_share", grown_share), ("lean_reach_m", lean_reach_m))
               if value is not None}
    proxy = make_proxy("registered_model", **options)
    first = proxy.estimate(ProxyInput(_outlined(_rectangle(0.685, 0.715, -0.105, 0.125))))
    assert first.y_m == pytest.approx(0.01, abs=0.001)
    for _ in range(3):
        estimate = proxy.estimate(ProxyInput(_outlined(_rectangle(0.685, 0.715, -0.125, 0.125))))
    if grown_share is None:
        assert estimate.y_m == pytest.approx(0.0, abs=0.001)
        assert np.ptp(proxy.outline()[:, 1]) == pytest.approx(0.25, abs=0.003)
    elif lean_reach_m is None:
        assert estimate.y_m == pytest.approx(0.002, abs=0.0005)
        assert np.ptp(proxy.outline()[:, 1]) == pytest.approx(0.23, abs=0.003)
    else:
        assert abs(estimate.y_m) > 0.006


def _outlined(polygon, occlusion_edge=None):
    """A scripted cluster: the points of a 5 mm grid inside ``polygon`` (its boundary), flagged on an occlusion edge
    where ``occlusion_edge`` (xy -> bool) says."""
    from matplotlib.path import Path as Polygon

    from workers.segmenter.cluster import SegmentedCluster
    from workers.segmenter.footprint import min_area_rectangle

    outline = np.asarray(polygon, dtype=float)
    low, high = outline.min(axis=0), outline.max(axis=0)
    grid = np.stack(np.meshgrid(np.arange(low[0], high[0] + 1e-9, 0.005), np.arange(low[1], high[1] + 1e-9, 0.005)),
                    axis=-1).reshape(-1, 2)
    inside = grid[Polygon(outline).contains_points(grid, radius=1e-6)]
    points = np.column_stack([inside, np.full(len(inside), 0.77)]).astype(np.float32)
    return SegmentedCluster(points=points, pixels=np.zeros((len(points), 2), np.uint16), point_count=len(points),
                            centroid=points.mean(axis=0), boundary=outline, rectangle=min_area_rectangle(outline),
                            height_m=0.05, robot_adjacent_fraction=0.0 if occlusion_edge is None else 0.3,
                            occlusion_edge=None if occlusion_edge is None else occlusion_edge(inside))


@pytest.mark.parametrize("occlusion_edge_m", [0.0, None])
def test_the_registered_model_is_registered_to_the_objects_own_edges_not_where_the_hand_cuts_the_view(
        occlusion_edge_m):
    """The hand over all but a corner of a box: the visible outline is the corner's two edges and the hand's cut
    across it, whose points the segmenter flags as an occlusion edge (the robot in front). The cut is where the view
    stops, not where the box does: the model is registered to the corner alone, and the cut neither pulls it nor
    counts against its fit. Without the flags (``occlusion_edge_m`` 0) the cut's ends, near the model's edges, pull
    and two thirds of the visible outline fit nothing (measured in rendered pushes: a food box under the overhead
    hand and a telephone under the fingertips, the model turned 0.12-0.18 rad off on such a corner, 1.7-2.4 cm)."""
    options = {} if occlusion_edge_m is None else {"occlusion_edge_m": occlusion_edge_m}
    proxy = make_proxy("registered_model", **options)
    proxy.estimate(ProxyInput(_outlined([(0.6, -0.05), (0.8, -0.05), (0.8, 0.05), (0.6, 0.05)])))
    cut_from, cut_to = np.array([0.72, 0.05]), np.array([0.80, -0.03])
    across = np.array([cut_from[1] - cut_to[1], cut_to[0] - cut_from[0]]) / np.linalg.norm(cut_to - cut_from)
    corner = _outlined([cut_to, (0.8, 0.05), cut_from], lambda xy: np.abs((xy - cut_from) @ across) < 0.008)
    estimate = proxy.estimate(ProxyInput(corner))
    error = np.hypot(estimate.x_m - 0.70, estimate.y_m)
    if occlusion_edge_m is None:
        assert estimate.quality > 0.95 and error < 1e-4 and abs(estimate.theta_rad) < 1e-3
    else:
        assert estimate.quality < 0.7 and error > 1e-4


@pytest.mark.parametrize("lean_reach_m", [None, 0.0])
def test_the_registered_model_reports_the_footprint_an_object_leaning_under_the_hand_shows_beyond_it(lean_reach_m):
    """A 10 x 6 cm standing footprint, and then the same with its top leaning 2 cm beyond one side over 4 cm of it
    (seen from above), the robot beside it: the model still fits (81 % of the outline on it), and the footprint
    reported is the model's grown to what is seen beyond it, its centre 0.8 cm toward the lean (2 cm less the 4 mm
    tolerance, halved), where the model alone stays at the standing centre (``lean_reach_m`` 0; measured on recorded
    pushes: a red bottle tipping under the overhead hand, the model 2.8 cm off its true footprint centre). Hidden
    under the hand, the model moves with it as it leaned when last seen."""
    standing = [(0.65, -0.03), (0.75, -0.03), (0.75, 0.03), (0.65, 0.03)]
    leaning = [(0.65, -0.03), (0.68, -0.03), (0.68, -0.05), (0.72, -0.05), (0.72, -0.03), (0.75, -0.03),
               (0.75, 0.03), (0.65, 0.03)]
    proxy = make_proxy("registered_model", **({} if lean_reach_m is None else {"lean_reach_m": lean_reach_m}))
    proxy.estimate(ProxyInput(_outlined(standing)))
    seen = proxy.estimate(ProxyInput(_outlined(leaning, lambda xy: np.zeros(len(xy), dtype=bool))))
    hidden = proxy.follow(np.array([0.0, -0.01]))
    lean = -0.008 if lean_reach_m is None else 0.0
    assert seen.quality == pytest.approx(0.81, abs=0.01)
    assert (seen.x_m, seen.y_m) == pytest.approx((0.70, lean), abs=0.0005)
    assert (hidden.x_m, hidden.y_m) == pytest.approx((0.70, lean - 0.01), abs=0.0005)


def test_the_registered_model_is_not_captured_again_from_a_cut_outline_of_its_own_size():
    """A 20 x 10 cm box's model, and then an outline of another shape but the same area, 30 % of it outside the
    model: the object changed its shape. Where the robot borders it, the outline may be cut where the robot hides
    it, and an object that kept its footprint's size only leaned under the hand (measured: a teddy bear leaning
    under the fingertips, a capture from its cut outline 3.0 cm off where the old model was 1.0-1.3 cm off): the
    proxy stays unsure (the tracker holds the object) and keeps the model. Seen clear of the robot, the estimate is
    the footprint seen at once, and the model is captured once it has settled (so it is with the robot beside it
    but behind it: it hides nothing); a footprint of twice the area under the robot (a box fallen over) is
    captured, provisionally."""
    box = [(0.6, -0.05), (0.8, -0.05), (0.8, 0.05), (0.6, 0.05)]
    leaning = [(0.585, -0.0435), (0.815, -0.0435), (0.815, 0.0435), (0.585, 0.0435)]  # 23 x 8.7 cm
    side_hidden = lambda xy: xy[:, 1] > 0.04  # noqa: E731 (the robot in front of it there)
    proxy = make_proxy("registered_model")
    proxy.estimate(ProxyInput(_outlined(box)))
    for k in range(5):
        with pytest.raises(ProxyUnsure, match="changing its shape" if k < 2 else "leans under the hand"):
            proxy.estimate(ProxyInput(_outlined(leaning, side_hidden)))
    assert np.allclose(proxy.outline().max(axis=0) - proxy.outline().min(axis=0), [0.2, 0.1], atol=0.003)
    clear = proxy.estimate(ProxyInput(_outlined(leaning)))  # settled: the same size on every frame since
    assert clear.quality == 1.0 and not proxy._provisional
    assert np.allclose(proxy.outline().max(axis=0) - proxy.outline().min(axis=0), [0.23, 0.087], atol=0.003)
    proxy = make_proxy("registered_model")
    proxy.estimate(ProxyInput(_outlined(box)))
    seen = [proxy.estimate(ProxyInput(_outlined(leaning))) for _ in range(3)]  # clear of the robot from the first
    assert all(np.hypot(s.x_m - 0.70, s.y_m) < 0.002 for s in seen)
    assert [s.quality for s in seen] == [0.0, 0.0, 1.0]  # the footprint seen, then the model captured once settled
    proxy = make_proxy("registered_model")  # the robot beside it but behind (nothing flagged): nothing hidden
    proxy.estimate(ProxyInput(_outlined(box)))
    behind = proxy.estimate(ProxyInput(_outlined(leaning, lambda xy: np.zeros(len(xy), dtype=bool))))
    assert behind.quality == 0.0 and np.hypot(behind.x_m - 0.70, behind.y_m) < 0.002
    proxy = make_proxy("registered_model")
    proxy.estimate(ProxyInput(_outlined(box)))
    fallen = [(0.6, -0.05), (0.8, -0.05), (0.8, 0.15), (0.6, 0.15)]
    near_end_hidden = lambda xy: xy[:, 0] < 0.605  # noqa: E731
    for _ in range(2):
        with pytest.raises(ProxyUnsure, match="changing its shape"):
            proxy.estimate(ProxyInput(_outlined(fallen, near_end_hidden)))
    captured = proxy.estimate(ProxyInput(_outlined(fallen, near_end_hidden)))
    assert (captured.x_m, captured.y_m) == pytest.approx((0.70, 0.05), abs=0.002) and proxy._provisional


def test_the_registered_models_motion_is_per_frame_after_frames_that_placed_nothing():
    """A box sliding 1 cm a frame, then three frames the proxy cannot use (a scrap of outline), then seen 4 cm on:
    the motion that predicts the next frame is the 1 cm a frame, not the 4 cm since the model was last placed
    (measured: after frames held, the whole change taken as one frame's motion carried a teddy bear's model 3 cm
    off in two frames)."""
    proxy = make_proxy("registered_model")

    def box(y):
        return _outlined([(0.6, y - 0.05), (0.8, y - 0.05), (0.8, y + 0.05), (0.6, y + 0.05)])

    for k in range(3):
        assert proxy.estimate(ProxyInput(box(0.01 * k))).y_m == pytest.approx(0.01 * k, abs=0.002)
    for _ in range(3):
        with pytest.raises(ProxyFailed, match="outline points"):
            proxy.estimate(ProxyInput(_outlined([(0.7, 0.0), (0.705, 0.0), (0.7, 0.004)])))
    assert proxy.estimate(ProxyInput(box(0.06))).y_m == pytest.approx(0.06, abs=0.002)
    assert np.allclose(proxy._motion[0], [0.0, 0.01], atol=0.001)


@pytest.mark.parametrize("candidate, believed", [((0.73, 0.0), True), ((0.67, 0.0), False)])
def test_a_far_registration_is_believed_only_with_all_the_outline_seen_inside_the_model(candidate, believed):
    """A 20 x 10 cm box slid 3 cm on while the hand covers its far end: the outline seen is its near end and sides,
    and the hand's cut across it (flagged as an occlusion edge, left out of the registration). Its own edges
    register well at more than one place, out of the trust region; a place is believed only where all the outline
    seen, the cut included, lies inside the model: the cut lies on the object (measured in a rendered push: a
    medicine bottle under the overhead hand, a sliver of its rim in view, the model jumped 3.6 cm with 95 % of that
    rim on it, the cut 4 cm outside it, and stayed 3.8-4.3 cm off)."""
    from workers.tracker.proxies.registered_model import _Fit

    proxy = make_proxy("registered_model")
    start = proxy.estimate(ProxyInput(_outlined([(0.6, -0.05), (0.8, -0.05), (0.8, 0.05), (0.6, 0.05)])))
    cut = _outlined([(0.63, -0.05), (0.80, -0.05), (0.80, 0.05), (0.63, 0.05)], lambda xy: xy[:, 0] > 0.795)
    proxy._fit = lambda visible, t, theta, anchor=None: _Fit(np.array(candidate), start.theta_rad, 0.95, 0.001,
                                                             0.0, np.eye(3))
    if believed:
        estimate = proxy.estimate(ProxyInput(cut))
        assert (estimate.x_m, proxy.outline().mean(axis=0)[0]) == pytest.approx((0.73, 0.73), abs=0.002)
    else:
        with pytest.raises(ProxyUnsure, match="no good fit within 0.02 m"):
            proxy.estimate(ProxyInput(cut))
        assert np.allclose(proxy.outline().mean(axis=0), [0.70, 0.0], atol=0.003)


def test_the_registered_model_registers_every_blob_of_a_cluster_not_only_its_boundarys():
    """A 15 cm brush with the hand across its middle: its two ends, 2 cm apart, are one cluster (the clustering's
    tolerance joins them) but two blobs on the footprint's raster, and the cluster's boundary is one of them, here
    each in turn. The model registers both: it sees both ends (the share of its outline not seen is the middle
    the hand hides, not the half with the other end) and stays where the brush is (measured at `49f643b`: a small
    brush at rest under the fingertip, its boundary going from one end to the other between frames, the model
    registered to each in turn turned and slid 3.7 cm along it)."""
    from workers.segmenter.cluster import SegmentedCluster
    from workers.segmenter.footprint import concave_boundaries, min_area_rectangle

    brush = [(0.60, -0.0225), (0.75, -0.0225), (0.75, 0.0225), (0.60, 0.0225)]
    proxy = make_proxy("registered_model")
    proxy.estimate(ProxyInput(_outlined(brush)))
    ends = [_outlined([(x0, -0.0225), (x1, -0.0225), (x1, 0.0225), (x0, 0.0225)],
                      lambda xy, cut=cut: np.abs(xy[:, 0] - cut) < 0.003)
            for x0, x1, cut in ((0.60, 0.665, 0.665), (0.685, 0.75, 0.685))]
    points = np.vstack([end.points for end in ends])
    flags = np.concatenate([end.occlusion_edge for end in ends])
    assert len(concave_boundaries(points[:, :2])) == 2
    for end in ends + ends:  # the boundary one end, then the other
        cluster = SegmentedCluster(points=points, pixels=np.zeros((len(points), 2), np.uint16),
                                   point_count=len(points), centroid=points.mean(axis=0), boundary=end.boundary,
                                   rectangle=min_area_rectangle(points[:, :2]), height_m=0.04,
                                   robot_adjacent_fraction=0.2, occlusion_edge=flags)
        estimate = proxy.estimate(ProxyInput(cluster))
        # within 3 mm and 0.03 rad: the other end's outline is traced on 5 mm cells, within half a cell of its points
        assert np.hypot(estimate.x_m - 0.675, estimate.y_m) < 0.003 and abs(estimate.theta_rad) < 0.03
        assert estimate.occluded_fraction < 0.2  # one end alone leaves more than half the outline unseen


def test_a_view_of_a_small_share_of_the_model_counts_for_that_share_of_it():
    """How well the visible outline fixes the model (`_information`) is a mean over its pairs, but a view paired
    with fewer than ``information_floor`` of the model's outline points counts as that many: a corner of 1.6 by
    0.8 cm says more about where a 4.5 cm box is than about a 15 cm brush, which it no longer fixes along its axis
    (measured at `49f643b`: a 2 cm piece of a small brush under the fingertips, read as fixing its pose, turned and
    slid the model 1 cm a frame along the brush at rest, 5.8 cm off). A view of the whole outline is unchanged."""
    from workers.tracker.proxies.registered_model import _rotation, _weighted_mean

    corner = np.array([(0.734 + 0.002 * k, 0.0225) for k in range(9)]
                      + [(0.75, 0.0225 - 0.002 * k) for k in range(1, 5)])
    for length, scaled in ((0.045, False), (0.15, True)):
        outline = [(0.75 - length, -0.0225), (0.75, -0.0225), (0.75, 0.0225), (0.75 - length, 0.0225)]
        information = {}
        for floor in (0.0, 0.1):
            proxy = make_proxy("registered_model", information_floor=floor)
            proxy.estimate(ProxyInput(_outlined(outline)))
            t, theta = proxy._pose
            rotation = _rotation(theta)

            def paired(points):  # each point with the model's nearest outline point, where it lies (weight 1)
                _, nearest = proxy._tree.query((points - t) @ rotation)
                world = proxy._model[0][nearest] @ rotation.T + t
                weights = np.ones(len(points))
                return proxy._information(world, nearest, weights, rotation, _weighted_mean(world, weights))

            information[floor] = paired(corner), paired(proxy.outline()), len(proxy._model[0])
        (plain, plain_whole, points), (floored, floored_whole, _) = information[0.0], information[0.1]
        assert np.allclose(plain_whole, floored_whole)
        if scaled:  # 13 pairs against 0.1 of the model's 195 points
            assert np.allclose(floored, plain * len(corner) / (0.1 * points))
            assert np.linalg.eigvalsh(floored[:2, :2])[0] < 0.05 <= np.linalg.eigvalsh(plain[:2, :2])[0]
        else:
            assert np.allclose(floored, plain)


def test_the_outline_the_robot_cuts_beyond_the_model_says_the_object_changed_its_shape():
    """A 20 x 10 cm box tipping away from the camera under the hand: its footprint now reaches 6 cm beyond the model
    where the robot in front cuts the view (flagged as an occlusion edge, left out of the registration). Its own
    edges still lie on the model, but the cut lies on the object: with more than ``contradicted_share`` of all the
    outline seen outside the model, the proxy is unsure (the object is changing its shape), rather than report the
    standing model (measured in recorded evals: a medicine bottle tipping under the fingertip, the model 1.8-2.0 cm
    behind its footprint, then a step of 2.1 cm). The cut inside the model says nothing of the kind."""
    box = [(0.6, -0.05), (0.8, -0.05), (0.8, 0.05), (0.6, 0.05)]
    cut_beyond = lambda xy: xy[:, 0] > 0.80  # noqa: E731 (the robot in front of it there)
    for reach, changed in ((0.86, True), (0.80, False)):
        proxy = make_proxy("registered_model")
        proxy.estimate(ProxyInput(_outlined(box)))
        tipping = _outlined([(0.6, -0.05), (reach, -0.05), (reach, 0.05), (0.6, 0.05)],
                            cut_beyond if changed else (lambda xy: xy[:, 0] > 0.79))
        if changed:
            with pytest.raises(ProxyUnsure, match="changing its shape"):
                proxy.estimate(ProxyInput(tipping))
        else:
            estimate = proxy.estimate(ProxyInput(tipping))
            assert np.hypot(estimate.x_m - 0.70, estimate.y_m) < 0.002


@pytest.mark.parametrize("held", [True, False])
def test_a_fit_from_another_start_is_kept_only_where_what_is_seen_puts_it(held):
    """When registration from the prediction finds nothing, the other starts (the last pose turned, the visible
    rectangle) are tried. A fit from one of them that is held (what is seen does not fix it: `_register`) stays
    where that start put it, so it is never kept: the frame fails and the model stays where it was (measured: a
    1 x 2 cm piece of a small brush's end, the model kept at the start turned 0.2 rad about it, 2.0 cm off for 9
    frames). A fit from another start that what is seen fixes is kept."""
    from workers.tracker.proxies.registered_model import _Fit

    proxy = make_proxy("registered_model")
    box = _outlined([(0.6, -0.05), (0.8, -0.05), (0.8, 0.05), (0.6, 0.05)])
    proxy.estimate(ProxyInput(box))
    # from the prediction (anchored at the last pose): too few points near the model; from every other start, a
    # fit at that start, good by its quality
    proxy._fit = lambda visible, t, theta, anchor=None: None if anchor is not None else _Fit(
        np.asarray(t, dtype=float), theta, 0.7, 0.002, 0.0, np.eye(3), held)
    if held:
        with pytest.raises(ProxyFailed, match="outline points"):
            proxy.estimate(ProxyInput(box))
        assert np.allclose(proxy.outline().mean(axis=0), [0.70, 0.0], atol=0.003) and abs(proxy._pose[1]) < 1e-6
    else:
        estimate = proxy.estimate(ProxyInput(box))
        assert estimate.quality == pytest.approx(0.7)


def test_the_registered_models_weighted_centre_is_numpys_average_to_the_bit():
    from workers.tracker.proxies.registered_model import _weighted_mean

    rng = np.random.default_rng(5)
    for n in [*range(1, 140), 300, 1000, 4000]:  # across numpy's blocks of pairwise summation
        points = rng.normal(0.6, 0.2, (n, 2))
        weights = np.clip(1.0 - rng.normal(size=n) ** 2, 0.0, None) ** 2 + 1e-3  # Tukey-like, some near 0
        assert np.array_equal(_weighted_mean(points, weights), np.average(points, axis=0, weights=weights))
