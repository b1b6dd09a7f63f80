"""The Kinect v1's default intrinsics (ROS openni_camera, facts section 6), for any resolution.

fx = fy = 525 px and (cx, cy) = ((W - 1) / 2, (H - 1) / 2) at 640 x 480, scaled with the image size. Kept free of
the simulator so that anything drawing Kinect-like images (the demo publisher) shares the same numbers.
"""

from __future__ import annotations

FOCAL_PX_AT_640X480 = 525.0


def kinect_intrinsics(width: int, height: int) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) in pixels for a ``width`` x ``height`` image."""
    return (FOCAL_PX_AT_640X480 * width / 640.0, FOCAL_PX_AT_640X480 * height / 480.0,
            (width - 1) / 2.0, (height - 1) / 2.0)
