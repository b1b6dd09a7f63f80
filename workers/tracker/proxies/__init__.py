"""Perceptual proxies (ch. 3.3): what a controller sees of an object, computed from its cluster.

A proxy is a class with a ``name``, registered with `register_proxy`; every module of this package is imported
when the registry is first used, so adding a proxy is adding one file here. `make_proxy` builds one by name; a
proxy says whether it gives an orientation (``provides_theta``) and whether it needs the colour image.

Contract (`Proxy`): ``estimate`` takes a `ProxyInput` (the tracked cluster, and the colour image for proxies that
set ``needs_color``) and returns a `ProxyEstimate` (x, y, theta or None, a fit quality), or raises `ProxyFailed`
with the reason when it cannot fit this frame (`ProxyUnsure` when it sees the object but cannot tell where it went:
the tracker then holds the last state, never carries it with a hand). ``reset`` forgets any model built from
earlier frames.

A proxy that keeps a model of the object may also set ``follows_hand`` and offer ``follow(displacement_xy)``: the
tracker calls it on a frame where the object is not seen while a hand is at it (hidden by the hand, not gone), and
the proxy moves its model with the hand and returns that estimate. The thesis's proxies do not (they summarise
what is visible, and keep their definitions).

A proxy that keeps a model may also set ``merges_fragments`` and offer ``outline()``: the model's outline on the
table where the proxy last placed it (None before it has one). The tracker then passes, beside a tracked cluster
that borders the robot, the frame's other clusters that border it too and whose centroids lie inside that outline
(`ProxyInput.fragments`: the parts of one object that the arm across it splits into several clusters), and takes
those inside the outline as the object when none is near the last detection (`workers.tracker.tracker`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from workers.registry import Registry
from workers.segmenter.cluster import SegmentedCluster


class ProxyFailed(Exception):
    """The proxy cannot estimate the object from this frame; the message says why."""


class ProxyUnsure(ProxyFailed):
    """The object is in view but the proxy cannot tell where it went (its fits disagree with its last estimate and
    none explains enough of it): the tracker holds the last state rather than carrying it with a hand."""


@dataclass
class ProxyInput:
    """What a proxy sees of one frame: the tracked cluster (robot frame), on request the colour image, and for a
    proxy that ``merges_fragments`` the other clusters of the same object (module docstring)."""

    cluster: SegmentedCluster
    color: np.ndarray | None = None
    fragments: list[SegmentedCluster] = field(default_factory=list)


@dataclass
class ProxyEstimate:
    """A proxy's state estimate.

    Attributes:
        x_m: Position on the table.
        y_m: Position on the table.
        theta_rad: Orientation, or None for position-only proxies.
        period_rad: The orientation's ambiguity: pi for an axis (ellipse, rectangle), 2 pi for a full heading.
        quality: 0 (poor) .. 1 (good), the proxy's own measure.
        fit_residual_m: RMS distance of the points to the proxy's model, for proxies that fit one.
        occluded_fraction: Share of the object's model not seen now, for proxies that know it (the tracker's own
            measure, from the footprint's area, otherwise).
        frames_since_good_fit: Frames since the proxy's fit was last good (0: this one).
    """

    x_m: float
    y_m: float
    theta_rad: float | None = None
    period_rad: float = 2 * np.pi
    quality: float = 1.0
    fit_residual_m: float | None = None
    occluded_fraction: float | None = None
    frames_since_good_fit: int = 0


class Proxy(Protocol):
    """A perceptual proxy (see the module docstring)."""

    name: ClassVar[str]
    provides_theta: ClassVar[bool]
    needs_color: ClassVar[bool]

    def reset(self) -> None: ...

    def estimate(self, observation: ProxyInput) -> ProxyEstimate: ...


def follows_hand(proxy: Proxy) -> bool:
    """Whether ``proxy`` can carry its model with the hand that hides the object (see the module docstring)."""
    return bool(getattr(proxy, "follows_hand", False))


def merges_fragments(proxy: Proxy) -> bool:
    """Whether ``proxy`` takes the other clusters inside its model's outline as parts of the object (module
    docstring)."""
    return bool(getattr(proxy, "merges_fragments", False))


PROXIES = Registry("proxy", __name__)
register_proxy = PROXIES.register
proxy_names = PROXIES.names
proxy_class = PROXIES.get  # the class: ``provides_theta``, ``needs_color``


def make_proxy(name: str, **options: Any) -> Proxy:
    """A new proxy of the registered ``name`` (ValueError, listing the known ones, for an unknown name)."""
    return PROXIES.make(name, **options)
