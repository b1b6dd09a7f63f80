"""``goal_ray``: the primitive's own placement (ch. 3.2.1), behind the object on the ray from the goal through its
centroid: the contact the ch. 3 and ch. 5 behaviours push at."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.executor.contacts import Candidate, ContactUnavailable, PushSpec, register_contact_rule


@register_contact_rule
class GoalRay:
    name: ClassVar[str] = "goal_ray"

    def candidates(self, footprint, centroid: np.ndarray, push: PushSpec, primitive, scorer) -> list[Candidate]:
        try:
            placement = primitive.place(footprint, centroid, push.goal_xy)
        except ValueError as error:
            raise ContactUnavailable(str(error)) from None
        return [Candidate(placement.contact_xy, placement=placement)]
