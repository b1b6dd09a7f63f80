"""The centroid proxy (ch. 3.3): the x, y of the cluster's 3D centroid; no orientation."""

from __future__ import annotations

from typing import ClassVar

from workers.tracker.proxies import ProxyEstimate, ProxyInput, register_proxy


@register_proxy
class CentroidProxy:
    name: ClassVar[str] = "centroid"
    provides_theta: ClassVar[bool] = False
    needs_color: ClassVar[bool] = False

    def reset(self) -> None:
        pass

    def estimate(self, observation: ProxyInput) -> ProxyEstimate:
        x, y, _ = observation.cluster.centroid
        return ProxyEstimate(float(x), float(y))
