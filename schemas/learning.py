"""Learner messages: the contact learner's score service (ch. 4), ``learn/contact/score``.

A client sends the object's outline on the table (the tracked footprint's boundary, which is also the set of
candidate contacts) and the push kind; the learner answers a predicted score per boundary point, the best point
and the version of the model that scored them. Errors are typed replies (`schemas.meta.ErrorReply`): ``bad_request``
(fewer than 3 points, a value not finite, an unknown kind) and ``no_model`` (no model of that kind loaded, or none
trained yet).
"""

from __future__ import annotations

from schemas.base import Message
from schemas.perception import Point2

STRAIGHT, ROTATE = "straight", "rotate"
PUSH_KINDS = (STRAIGHT, ROTATE)
# Which way a kind's score is better: push-stability (eq. 14) is a distance, lower is better; the rotate score is
# the net turn, higher is better.
HIGHER_IS_BETTER = {STRAIGHT: False, ROTATE: True}


class ContactScoreRequest(Message, kw_only=True):
    """Score every point of an object's outline as the contact of a push (ch. 4.4).

    Attributes:
        kind: ``straight`` (push-stability, eq. 14) or ``rotate`` (net turn, ch. 4.1.1).
        boundary: The object's outline on the table, in order (robot frame, metres): the shape the features
            describe and the points scored.
        centroid: The object's centre (the tracked cluster's centroid); None: the outline's area centroid.
    """

    schema_name = "pushlab.learning.ContactScoreRequest"

    kind: str
    boundary: list[Point2]
    centroid: Point2 | None = None


class ContactScoreReply(Message, kw_only=True):
    """The learner's scores for a `ContactScoreRequest`.

    Attributes:
        kind: The push kind scored.
        scores: The predicted score of each boundary point, in the request's order (metres of mean deviation from
            the push line for ``straight``, radians of turn for ``rotate``).
        best_index: The best point's index (lowest score for ``straight``, highest for ``rotate``).
        best: The best point.
        model_version: The scoring model's version (`workers.learners.contact.model.ContactModel.version`).
        examples: How many pushes the model was trained on.
    """

    schema_name = "pushlab.learning.ContactScoreReply"

    kind: str
    scores: list[float]
    best_index: int
    best: Point2
    model_version: str
    examples: int = 0


__all__ = ["ContactScoreReply", "ContactScoreRequest", "HIGHER_IS_BETTER", "PUSH_KINDS", "ROTATE", "STRAIGHT"]
