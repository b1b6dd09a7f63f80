"""Fixed (ch. 2.3.2): a random cluster pushed through its centroid in a random direction, until every cluster has
been pushed ``fixed_pushes`` times (the thesis's 3). Clusters a split or a merge makes start with none."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.singulation.methods import PlannerView, random_cluster_pushes, register_method
from workers.singulation.push_vectors import PushVector


@register_method
class Fixed:
    name: ClassVar[str] = "fixed"

    def __init__(self, fixed_pushes: int = 3, **_: object) -> None:
        self.fixed_pushes = fixed_pushes

    def singulated(self, view: PlannerView) -> set[int]:
        return {t.track_id for t in view.tracks if view.counts.get(t.track_id, 0) >= self.fixed_pushes}

    def candidates(self, view: PlannerView, rng: np.random.Generator, excluded: set[int]) -> list[PushVector]:
        return random_cluster_pushes(view, rng, self.singulated(view), excluded)
