"""Guided pushing (ch. 2.2): push along boundary hypotheses in untested orientations until every cluster's
boundaries lie only in pushed bins.

A cluster is singulated when no bin of its boundary histogram that holds a boundary is empty in its push history
(`workers.singulation.outcome.singulated`). The cluster pushed last is pushed again while it is not singulated (the
original executive's rule); otherwise the first unsingulated cluster by track id. Its candidates are the push vectors
of its boundaries in unpushed bins, ranked (`workers.singulation.push_vectors.rank`), but none that would end it, or
anything it carries, off the table (an object pushed off is lost; with nothing else left, the cluster is passed
over); a cluster whose centroid lies outside the robot's workspace offers none that start outside it (an object out
of reach is reported, not pushed), one inside it offers them last (a pull from the far side of an object at the edge
of reach is its only way back).

Beyond the thesis: when the best of those would carry something out of the robot's workspace (or every one would
end something off the table), and the cluster's centroid lies ``recentre_m`` (6 cm) or more from the workspace's
centre, the first candidates bring it back toward that centre through its centroid (`recentring_pushes`); its
boundary pushes follow. The thesis's PR2 could still carry out a push that left its workspace, ours cannot (see
`workers.singulation.push_vectors`): a pair tested along the table's width drifted to y = -0.25 m, where both ways
along its diagonal boundary left reach (one past y = -0.30 m, the other over the near edge), and the pushes chosen
anyway ended it out of reach (2-high-texture, scene 3 at `88194de`). A push back tests no boundary and counts in no bin
(`workers.singulation.outcome`).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.singulation.hypotheses import orientation_bin
from workers.singulation.methods import PlannerView, recentring_pushes, register_method
from workers.singulation.outcome import singulated
from workers.singulation.push_vectors import PushVector, rank


@register_method
class Guided:
    name: ClassVar[str] = "guided"

    def __init__(self, bins: int = 4, recentre_m: float | None = 0.06, **_: object) -> None:
        """``recentre_m``: see the module docstring (None: never push a cluster back)."""
        self.bins = bins
        self.recentre_m = recentre_m

    def singulated(self, view: PlannerView) -> set[int]:
        return {t.track_id for t in view.tracks if singulated(t, view.histograms[t.track_id])}

    def candidates(self, view: PlannerView, rng: np.random.Generator, excluded: set[int]) -> list[PushVector]:
        done = self.singulated(view)
        order = sorted(t.track_id for t in view.tracks if t.track_id not in done and t.track_id not in excluded)
        if view.last_pushed in order:
            order.remove(view.last_pushed)
            order.insert(0, view.last_pushed)
        for track_id in order:
            track, boundaries = view.track(track_id), view.boundaries[track_id]
            within_reach = view.workspace.contains(np.asarray(track.points, dtype=float)[:, :2].mean(axis=0))
            untested = [p for p in view.pushes[track_id]
                        if track.history[orientation_bin(boundaries[p.boundary].angle_rad, self.bins)] == 0
                        and (within_reach or not p.starts_outside)]
            kept = rank([p for p in untested if not p.off_table])
            if untested and self.recentre_m is not None and (not kept or kept[0].leaves_workspace):
                kept = recentring_pushes(view, track_id, self.recentre_m) + kept
            if kept:
                return kept
        return []
