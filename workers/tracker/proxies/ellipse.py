"""The ellipse proxy (ch. 3.3): a 2D ellipse fitted to the cluster's x, y points; theta is its major axis.

The fit is the ellipse of the points' mean and covariance (its axes are the principal axes). Position is the 3D
centroid's x, y, as in the thesis's tracker (ch. 4.3, 5.5.2). Quality: 1 - minor/major axis ratio, near 0 for a
round footprint, whose orientation is ill-defined (the bowl of ch. 3.6).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.tracker.proxies import ProxyEstimate, ProxyFailed, ProxyInput, register_proxy


def fit_ellipse(xy: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """(centre, major and minor semi-axes, major-axis angle in [-pi/2, pi/2)) of the covariance ellipse of ``xy``."""
    if len(xy) < 3:
        raise ProxyFailed(f"an ellipse needs 3 points or more, got {len(xy)}")
    centre = xy.mean(axis=0)
    values, vectors = np.linalg.eigh(np.cov((xy - centre).T))
    major = vectors[:, 1]
    angle = (np.arctan2(major[1], major[0]) + np.pi / 2) % np.pi - np.pi / 2
    return centre, 2 * float(np.sqrt(max(values[1], 0.0))), 2 * float(np.sqrt(max(values[0], 0.0))), float(angle)


@register_proxy
class EllipseProxy:
    name: ClassVar[str] = "ellipse"
    provides_theta: ClassVar[bool] = True
    needs_color: ClassVar[bool] = False

    def reset(self) -> None:
        pass

    def estimate(self, observation: ProxyInput) -> ProxyEstimate:
        cluster = observation.cluster
        _, major, minor, angle = fit_ellipse(cluster.points[:, :2].astype(float))
        x, y, _ = cluster.centroid
        quality = 1.0 - minor / major if major > 0 else 0.0
        return ProxyEstimate(float(x), float(y), angle, period_rad=np.pi, quality=float(quality))
