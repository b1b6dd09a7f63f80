"""Sensor messages: colour and depth images, camera calibration and point clouds (Foxglove shapes).

Bulk data travels as ``bytes`` with its layout in sibling fields (encoding, step, fields, point_stride), never as
lists of numbers. On the wire and in MCAP (JSON encoding) bytes are base64 strings, as Foxglove expects.
"""

from __future__ import annotations

import enum

import msgspec
import numpy as np

from schemas.base import FoxgloveStamped
from schemas.geometry import Pose

# Foxglove RawImage encodings and the numpy dtype and channel count of each.
IMAGE_ENCODINGS: dict[str, tuple[str, int]] = {
    "rgb8": ("u1", 3),
    "bgr8": ("u1", 3),
    "rgba8": ("u1", 4),
    "bgra8": ("u1", 4),
    "mono8": ("u1", 1),
    "mono16": ("<u2", 1),
    "16UC1": ("<u2", 1),
    "32FC1": ("<f4", 1),
}


class RawImage(FoxgloveStamped, kw_only=True):
    """An uncompressed image (Foxglove ``RawImage``).

    Attributes:
        width: Columns, pixels.
        height: Rows, pixels.
        encoding: Pixel format, one of `IMAGE_ENCODINGS` (``rgb8`` for colour).
        step: Bytes per row.
        data: ``height * step`` bytes, row-major, little-endian for multi-byte pixels.
    """

    schema_name = "pushlab.sensors.RawImage"
    foxglove_name = "foxglove.RawImage"

    width: int = 0
    height: int = 0
    encoding: str = "rgb8"
    step: int = 0
    data: bytes = b""

    @classmethod
    def from_array(cls, pixels: np.ndarray, encoding: str, **fields) -> "RawImage":
        """Builds an image from an (H, W) or (H, W, C) array whose dtype and channels match ``encoding``."""
        dtype, channels = _image_layout(encoding)
        pixels = np.ascontiguousarray(pixels, dtype=np.dtype(dtype))
        expected_ndim = 2 if channels == 1 else 3
        if pixels.ndim != expected_ndim or (channels > 1 and pixels.shape[2] != channels):
            raise ValueError(f"an {encoding} image needs shape (H, W{', ' + str(channels) if channels > 1 else ''}), "
                             f"got {pixels.shape}")
        height, width = pixels.shape[:2]
        return cls(width=width, height=height, encoding=encoding, step=width * channels * pixels.itemsize,
                   data=pixels.tobytes(), **fields)

    def to_array(self) -> np.ndarray:
        """The pixels as an (H, W) or (H, W, C) array; raises ValueError when data, step and size disagree."""
        dtype, channels = _image_layout(self.encoding)
        itemsize = np.dtype(dtype).itemsize
        if self.step < self.width * channels * itemsize or len(self.data) != self.height * self.step:
            raise ValueError(f"{self.encoding} image {self.width}x{self.height} with step {self.step} "
                             f"cannot hold {len(self.data)} bytes")
        rows = np.frombuffer(self.data, dtype=np.uint8).reshape(self.height, self.step)
        rows = rows[:, : self.width * channels * itemsize]
        pixels = np.ascontiguousarray(rows).view(np.dtype(dtype)).reshape(self.height, self.width, channels)
        return pixels[..., 0] if channels == 1 else pixels


DEPTH_ENCODINGS = ("16UC1", "32FC1")
MM_PER_M = 1000.0


class DepthImage(RawImage, kw_only=True):
    """A depth image registered to the colour camera, along the optical axis: ``16UC1`` millimetres (0: no return;
    what the simulator publishes, half the bytes, lossless to 0.5 mm) or ``32FC1`` metres (NaN: no return).

    Shaped as Foxglove's ``RawImage`` so Foxglove's image panel shows it (both encodings are among its raw ones).
    Build one with `from_metres` and read it with `metres`, whatever the encoding.
    """

    schema_name = "pushlab.sensors.DepthImage"
    foxglove_name = "foxglove.RawImage"

    encoding: str = "32FC1"

    @classmethod
    def from_metres(cls, depth_m: np.ndarray, encoding: str = "16UC1", **fields) -> "DepthImage":
        """A depth image of ``depth_m`` ((H, W) metres, NaN or non-positive where there is no return).

        ``16UC1`` rounds to the nearest millimetre; depths beyond 65.535 m, and no return, become 0.
        """
        depth = np.asarray(depth_m, dtype=np.float32)
        if encoding == "32FC1":
            return cls.from_array(depth, encoding, **fields)
        if encoding != "16UC1":
            raise ValueError(f"a depth image is one of {', '.join(DEPTH_ENCODINGS)}, not {encoding!r}")
        millimetres = np.rint(np.where(np.isfinite(depth) & (depth > 0), depth, 0.0) * MM_PER_M)
        millimetres[millimetres > np.iinfo(np.uint16).max] = 0
        return cls.from_array(millimetres.astype(np.uint16), encoding, **fields)

    def metres(self) -> np.ndarray:
        """The depth as (H, W) float32 metres, NaN where there is no return.

        Raises:
            ValueError: an encoding other than `DEPTH_ENCODINGS`, or data that does not fit the size.
        """
        if self.encoding not in DEPTH_ENCODINGS:
            raise ValueError(f"a depth image is one of {', '.join(DEPTH_ENCODINGS)}, not {self.encoding!r}")
        pixels = self.to_array()
        if self.encoding == "32FC1":
            return pixels
        depth = pixels.astype(np.float32) / np.float32(MM_PER_M)
        depth[pixels == 0] = np.nan
        return depth


def _image_layout(encoding: str) -> tuple[str, int]:
    try:
        return IMAGE_ENCODINGS[encoding]
    except KeyError:
        raise ValueError(f"unknown image encoding {encoding!r}; known: {', '.join(IMAGE_ENCODINGS)}") from None


class CameraCalibration(FoxgloveStamped, kw_only=True):
    """Pinhole camera intrinsics (Foxglove ``CameraCalibration``, the ROS ``CameraInfo`` layout).

    Attributes:
        width: Image columns, pixels.
        height: Image rows, pixels.
        distortion_model: ``plumb_bob`` (5 coefficients in ``D``) or ``rational_polynomial``.
        D: Distortion coefficients (empty or zeros for an ideal pinhole).
        K: 3x3 intrinsic matrix, row-major: fx, 0, cx, 0, fy, cy, 0, 0, 1 (pixels).
        R: 3x3 rectification matrix, row-major (identity for a monocular camera).
        P: 3x4 projection matrix, row-major (pixels).
    """

    schema_name = "pushlab.sensors.CameraCalibration"
    foxglove_name = "foxglove.CameraCalibration"

    width: int = 0
    height: int = 0
    distortion_model: str = "plumb_bob"
    D: list[float] = []
    K: list[float] = msgspec.field(default_factory=lambda: [0.0] * 9)
    R: list[float] = msgspec.field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    P: list[float] = msgspec.field(default_factory=lambda: [0.0] * 12)

    @classmethod
    def pinhole(cls, width: int, height: int, fx: float, fy: float, cx: float, cy: float, **fields):
        """An ideal pinhole camera (no distortion)."""
        return cls(width=width, height=height, D=[0.0] * 5, K=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
                   P=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0], **fields)


class NumericType(enum.IntEnum):
    """Element type of a packed point-cloud field (Foxglove ``NumericType``)."""

    UINT8 = 1
    INT8 = 2
    UINT16 = 3
    INT16 = 4
    UINT32 = 5
    INT32 = 6
    FLOAT32 = 7
    FLOAT64 = 8


_NUMPY_OF_NUMERIC = {
    NumericType.UINT8: "u1", NumericType.INT8: "i1", NumericType.UINT16: "<u2", NumericType.INT16: "<i2",
    NumericType.UINT32: "<u4", NumericType.INT32: "<i4", NumericType.FLOAT32: "<f4", NumericType.FLOAT64: "<f8",
}
_NUMERIC_OF_NUMPY = {np.dtype(v): k for k, v in _NUMPY_OF_NUMERIC.items()}


class PackedElementField(msgspec.Struct):
    """One field of a packed point (Foxglove ``PackedElementField``): name, byte offset, element type."""

    name: str
    offset: int
    type: NumericType


class PointCloud(FoxgloveStamped, kw_only=True):
    """A packed point cloud (Foxglove ``PointCloud``).

    Attributes:
        pose: Origin of the cloud in ``frame_id``.
        point_stride: Bytes per point.
        fields: Layout of each point (``x``, ``y``, ``z`` in metres; optionally ``red``, ``green``, ``blue``, ...).
        data: ``len(points) * point_stride`` bytes.
    """

    schema_name = "pushlab.sensors.PointCloud"
    foxglove_name = "foxglove.PointCloud"

    pose: Pose = msgspec.field(default_factory=Pose)
    point_stride: int = 0
    fields: list[PackedElementField] = []
    data: bytes = b""

    @classmethod
    def from_arrays(cls, **columns_and_fields) -> "PointCloud":
        """Packs named 1-D columns of equal length (``x=..., y=..., z=..., red=...``) into a cloud.

        Keyword arguments that are numpy arrays become point fields in the given order; the rest are passed to the
        message (``header=...``, ``pose=...``).
        """
        columns = {k: v for k, v in columns_and_fields.items() if isinstance(v, np.ndarray)}
        fields = {k: v for k, v in columns_and_fields.items() if not isinstance(v, np.ndarray)}
        lengths = {len(v) for v in columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"point-cloud columns differ in length: {sorted(lengths)}")
        dtype = np.dtype([(name, np.dtype(_NUMPY_OF_NUMERIC[_numeric_type(col.dtype)])) for name, col in columns.items()])
        packed = np.empty(lengths.pop() if lengths else 0, dtype=dtype)
        for name, col in columns.items():
            packed[name] = col
        layout = [PackedElementField(name, dtype.fields[name][1], _numeric_type(dtype.fields[name][0]))
                  for name in columns]
        return cls(point_stride=dtype.itemsize, fields=layout, data=packed.tobytes(), **fields)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The columns as a dict of 1-D arrays; raises ValueError when the layout does not fit the data."""
        if self.point_stride <= 0 or len(self.data) % self.point_stride:
            raise ValueError(f"{len(self.data)} bytes are not a whole number of {self.point_stride}-byte points")
        dtype = np.dtype({"names": [f.name for f in self.fields],
                          "formats": [_NUMPY_OF_NUMERIC[NumericType(f.type)] for f in self.fields],
                          "offsets": [f.offset for f in self.fields], "itemsize": self.point_stride})
        packed = np.frombuffer(self.data, dtype=dtype)
        return {f.name: packed[f.name].copy() for f in self.fields}


def _numeric_type(dtype: np.dtype) -> NumericType:
    try:
        return _NUMERIC_OF_NUMPY[np.dtype(dtype).newbyteorder("<") if np.dtype(dtype).itemsize > 1 else np.dtype(dtype)]
    except KeyError:
        raise ValueError(f"point-cloud fields cannot hold dtype {dtype}") from None
