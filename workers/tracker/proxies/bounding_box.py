"""The bounding-box proxy (ch. 3.3): centre and dominant (longer) axis of the footprint's minimum-area rectangle.

It depends only on the outline, not on where the points are dense. Quality: how much of the rectangle the
footprint fills (1 for a box seen whole; low for an L-shaped remnant or a partly occluded object).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.segmenter.footprint import polygon_area
from workers.tracker.proxies import ProxyEstimate, ProxyInput, register_proxy


@register_proxy
class BoundingBoxProxy:
    name: ClassVar[str] = "bounding_box"
    provides_theta: ClassVar[bool] = True
    needs_color: ClassVar[bool] = False

    def reset(self) -> None:
        pass

    def estimate(self, observation: ProxyInput) -> ProxyEstimate:
        cluster = observation.cluster
        rectangle = cluster.rectangle
        area = rectangle.length_m * rectangle.width_m
        fill = polygon_area(cluster.boundary) / area if area > 0 else 0.0
        return ProxyEstimate(rectangle.centre[0], rectangle.centre[1], rectangle.angle_rad, period_rad=np.pi,
                             quality=float(np.clip(fill, 0.0, 1.0)))
