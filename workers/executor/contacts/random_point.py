"""``random``: a point drawn uniformly along the footprint's boundary (ch. 4.2's data collection, and the random
baseline of ch. 4.4), then the other boundary samples in a random order; the request's ``contact_seed`` draws
them."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.executor.contacts import Candidate, PushSpec, boundary_samples, register_contact_rule


@register_contact_rule
class RandomPoint:
    name: ClassVar[str] = "random"

    def candidates(self, footprint, centroid: np.ndarray, push: PushSpec, primitive, scorer) -> list[Candidate]:
        points = boundary_samples(footprint)
        order = np.random.default_rng(push.seed).permutation(len(points))
        return [Candidate(points[i]) for i in order]
