"""Rand-ICP (ch. 2.3.2): a random cluster pushed through its centroid in a random direction; done when every
cluster's most recent push moved it as one rigid body (a good ICP fit).

The cluster is drawn among those not yet confirmed so (the thesis draws "a randomly chosen cluster"; drawing a
confirmed one again would only add pushes before the same stop). Pushes into other clusters, off the table or out
of the workspace are discarded (`feasible`).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.singulation.methods import PlannerView, random_cluster_pushes, register_method
from workers.singulation.outcome import MOVED_TOGETHER
from workers.singulation.push_vectors import PushVector


@register_method
class RandIcp:
    name: ClassVar[str] = "rand_icp"

    def __init__(self, **_: object) -> None:
        pass

    def singulated(self, view: PlannerView) -> set[int]:
        return {t.track_id for t in view.tracks if view.last_outcome.get(t.track_id) == MOVED_TOGETHER}

    def candidates(self, view: PlannerView, rng: np.random.Generator, excluded: set[int]) -> list[PushVector]:
        return random_cluster_pushes(view, rng, self.singulated(view), excluded)
