"""Every message type: registered once, a self-describing JSON Schema, a lossless JSON round trip."""

from __future__ import annotations

import json

import jsonschema
import msgspec
import numpy as np
import pytest

from bus import codec
from schemas import SCHEMAS, json_schema
from schemas.geometry import Pose
from schemas.perception import Footprint, ObjectState, Point2, Rectangle2
from schemas.base import STAMP_AT_PUBLISH, Message, Time, mcap_schema_name
from schemas.sensors import CameraCalibration, DepthImage, NumericType, PointCloud, RawImage

FOXGLOVE_TYPES = {
    "pushlab.sensors.RawImage": "foxglove.RawImage",
    "pushlab.sensors.DepthImage": "foxglove.RawImage",
    "pushlab.sensors.CameraCalibration": "foxglove.CameraCalibration",
    "pushlab.sensors.PointCloud": "foxglove.PointCloud",
    "pushlab.geometry.FrameTransform": "foxglove.FrameTransform",
    "pushlab.geometry.FrameTransforms": "foxglove.FrameTransforms",
    "pushlab.visualization.SceneUpdate": "foxglove.SceneUpdate",
}


def _example(cls):
    """A default instance of every registered type (required fields filled)."""
    required = {"EpisodeEvent": dict(episode_id="e", event="start"), "WorkerConfig": dict(worker="w"),
                "WorkerStatus": dict(worker="w"), "ServiceEvent": dict(service="s", kind="request",
                                                                       payload=msgspec.Raw(b'{"a":1}')),
                "ArmCommand": dict(tick=1), "ObjectPoses": dict(tick=1), "ObjectRequest": dict(object_id="box#1"),
                "SpawnRequest": dict(name="food_box", x_m=0.7, y_m=0.0),
                "ArmState": dict(tick=1, joint_names=["j"], positions_rad=[0.1], velocities_radps=[0.0],
                                 hand=Pose()),
                "TrackedObject": dict(proxy="ellipse", detected=True),
                "BehaviourRequest": dict(goal_x_m=0.8, goal_y_m=0.0),
                "BehaviourResult": dict(success=True, outcome="success"),
                "ControlRecord": dict(behaviour_id=1, tick=1, proxy="centroid", controller="mpc",
                                      primitive="overhead_push", arm="r", object=ObjectState(x_m=0.7, y_m=0.0)),
                "BehaviourPlan": dict(behaviour_id=1, episode_id="e", proxy="centroid", controller="mpc",
                                      primitive="overhead_push", arm="l", track_stamp_ns=1, cluster_id=0,
                                      object=ObjectState(x_m=0.7), footprint=Footprint(
                                          boundary=[Point2(0.6, 0.0), Point2(0.8, 0.0), Point2(0.7, 0.1)],
                                          rectangle=Rectangle2(centre=Point2(0.7, 0.05), length_m=0.2, width_m=0.1,
                                                               angle_rad=0.0), height_m=0.1),
                                      contact=Point2(0.7, 0.0), hand_start=Point2(0.7, -0.03), heading_rad=1.57,
                                      gripper_width_m=0.09, goal_x_m=0.7, goal_y_m=0.2),
                "ContactScoreRequest": dict(kind="straight", boundary=[Point2(0.6, 0.0), Point2(0.7, 0.0),
                                                                       Point2(0.65, 0.05)]),
                "ContactScoreReply": dict(kind="straight", scores=[0.01, 0.02, 0.03], best_index=0,
                                          best=Point2(0.6, 0.0), model_version="straight-0123456789ab"),
                "Attempt": dict(experiment="explore", object="mug", arm="l", proxy="centroid",
                                controller="centroid_alignment", primitive="overhead_push", trial=1, attempt=1,
                                start_x_m=0.6, start_y_m=0.1, goal_x_m=0.6, goal_y_m=-0.1, outcome="success",
                                tracked_error_m=0.009, true_error_m=0.02, true_final_x_m=0.6, true_final_y_m=-0.08,
                                duration_s=5.0, seed=0),
                "PushRequest": dict(start_x_m=0.6, start_y_m=0.0, heading_rad=1.57, length_m=0.1),
                "PushResult": dict(outcome="pushed"),
                "SingulateResult": dict(reason="singulated"),
                "SingulationState": dict(episode_id="e", method="guided"),
                "SingulationTrial": dict(scene_set="2-low-texture", scene=0, scene_name="2-low-texture/0",
                                         method="guided(4)", seed=1, objects=2, reason="singulated", pushes=1,
                                         attempts=1, believed_singulated=True, believed_objects=2, separated=True,
                                         success=True)}
    return cls(**required.get(cls.__name__, {}))


@pytest.mark.parametrize("cls", list(SCHEMAS), ids=lambda c: c.schema_name)
def test_every_type_has_a_header_first_and_a_valid_self_contained_schema(cls):
    assert cls.__struct_fields__[0] == "header"
    schema = json_schema(cls)
    assert schema["type"] == "object"
    assert schema["$id"] == f"{cls.schema_name}/v{cls.schema_version}"
    jsonschema.Draft202012Validator.check_schema(schema)
    instance = json.loads(codec.encode(_example(cls)))
    jsonschema.validate(instance, schema)
    assert all(ref.startswith("#/") for ref in _refs(schema))


def _refs(node):
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "$ref":
                yield value
            else:
                yield from _refs(value)
    elif isinstance(node, list):
        for value in node:
            yield from _refs(value)


@pytest.mark.parametrize("cls", list(SCHEMAS), ids=lambda c: c.schema_name)
def test_round_trip_is_lossless(cls):
    message = _example(cls)
    payload = codec.encode(message)
    again = codec.decode(payload, cls)
    assert codec.encode(again) == payload


def test_foxglove_shaped_types_carry_foxglove_names_and_fields():
    for name, foxglove in FOXGLOVE_TYPES.items():
        cls = next(c for c in SCHEMAS if c.schema_name == name)
        assert mcap_schema_name(cls) == foxglove
    image = json_schema(RawImage)["properties"]
    for field in ("timestamp", "frame_id", "width", "height", "encoding", "step", "data"):
        assert field in image
    assert image["data"] == {"type": "string", "contentEncoding": "base64", "default": ""}
    cloud = json_schema(PointCloud)["properties"]
    for field in ("timestamp", "frame_id", "pose", "point_stride", "fields", "data"):
        assert field in cloud


def test_a_second_type_with_the_same_name_is_refused():
    with pytest.raises(TypeError, match="defined twice"):
        class Clash(Message, kw_only=True):  # noqa: F841
            schema_name = "pushlab.meta.Clock"


def test_header_defaults_to_stamping_at_publish():
    assert RawImage().header.stamp_ns == STAMP_AT_PUBLISH


def test_time_split():
    assert Time.from_ns(3_000_000_123) == Time(3, 123)
    assert Time(3, 123).to_ns() == 3_000_000_123


def test_images_convert_to_and_from_arrays():
    rgb = np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)
    image = RawImage.from_array(rgb, "rgb8")
    assert (image.width, image.height, image.step) == (5, 4, 15)
    assert np.array_equal(codec.decode(codec.encode(image), RawImage).to_array(), rgb)
    depth = np.array([[0.5, np.nan], [1.25, 2.0]], dtype=np.float32)
    back = codec.decode(codec.encode(DepthImage.from_array(depth, "32FC1")), DepthImage).to_array()
    assert np.array_equal(back, depth, equal_nan=True)


def test_depth_in_millimetres_reads_back_in_metres_to_half_a_millimetre():
    depth = np.array([[0.5, np.nan, 0.0], [1.2504, 2.0, 70.0]], dtype=np.float32)
    image = codec.decode(codec.encode(DepthImage.from_metres(depth)), DepthImage)
    assert image.encoding == "16UC1" and image.step == 6  # two bytes a pixel
    assert image.to_array().tolist() == [[500, 0, 0], [1250, 2000, 0]]  # no return and beyond 65.535 m: 0
    back = image.metres()
    assert back.dtype == np.float32 and np.isnan(back[0, 1:]).all() and np.isnan(back[1, 2])
    assert np.allclose(back[[0, 1, 1], [0, 0, 1]], [0.5, 1.2504, 2.0], atol=0.0005)
    assert np.array_equal(DepthImage.from_metres(depth, "32FC1").metres(), depth, equal_nan=True)
    with pytest.raises(ValueError, match="one of 16UC1, 32FC1"):
        DepthImage.from_metres(depth, "mono8")
    with pytest.raises(ValueError, match="one of 16UC1, 32FC1"):
        DepthImage.from_array(np.zeros((2, 2, 3), np.uint8), "rgb8").metres()


def test_bad_images_raise_clear_errors():
    with pytest.raises(ValueError, match="unknown image encoding"):
        RawImage.from_array(np.zeros((2, 2, 3), np.uint8), "yuv")
    with pytest.raises(ValueError, match="needs shape"):
        RawImage.from_array(np.zeros((2, 2)), "rgb8")
    with pytest.raises(ValueError, match="cannot hold"):
        RawImage(width=4, height=4, encoding="rgb8", step=12, data=b"short").to_array()


def test_point_clouds_pack_and_unpack_columns():
    x = np.array([0.1, 0.2, 0.3], np.float32)
    intensity = np.array([1, 2, 3], np.uint8)
    cloud = PointCloud.from_arrays(x=x, y=x * 2, z=x * 3, intensity=intensity)
    assert cloud.point_stride == 13
    assert [f.type for f in cloud.fields] == [NumericType.FLOAT32] * 3 + [NumericType.UINT8]
    columns = codec.decode(codec.encode(cloud), PointCloud).to_arrays()
    assert np.array_equal(columns["y"], x * 2) and np.array_equal(columns["intensity"], intensity)
    with pytest.raises(ValueError, match="differ in length"):
        PointCloud.from_arrays(x=x, y=x[:2])
    with pytest.raises(ValueError, match="whole number"):
        PointCloud(point_stride=12, data=b"12345").to_arrays()


def test_camera_calibration_pinhole_layout():
    calibration = CameraCalibration.pinhole(640, 480, 525.0, 525.0, 319.5, 239.5)
    assert calibration.K == [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]
    assert len(calibration.P) == 12 and calibration.P[2] == 319.5
