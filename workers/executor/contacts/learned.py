"""``learned``: the boundary samples ranked by the contact learner's predicted score (ch. 4.4): lowest first for
straight-line pushes (push-stability, eq. 14), highest first for rotate pushes (net turn)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from schemas.learning import HIGHER_IS_BETTER
from workers.executor.contacts import Candidate, ContactUnavailable, PushSpec, boundary_samples, register_contact_rule


@register_contact_rule
class Learned:
    name: ClassVar[str] = "learned"

    def candidates(self, footprint, centroid: np.ndarray, push: PushSpec, primitive, scorer) -> list[Candidate]:
        if scorer is None:
            raise ContactUnavailable("no contact learner to ask (the executor has no scorer)")
        points = boundary_samples(footprint)
        scores = np.asarray(scorer(push.kind, points, np.asarray(centroid, dtype=float)), dtype=float)
        if scores.shape != (len(points),) or not np.all(np.isfinite(scores)):
            raise ContactUnavailable(f"the learner gave {scores.shape} scores for {len(points)} points")
        order = np.argsort(-scores if HIGHER_IS_BETTER[push.kind] else scores, kind="stable")
        return [Candidate(points[i], score=float(scores[i])) for i in order]
