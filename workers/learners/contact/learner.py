"""The contact learner, without a bus: trains score models from examples and scores an outline's points.

`train` fits one push kind's `ContactModel` to examples (their log scores, ch. 4.2.3), recording what it was trained
on. `ContactLearner` holds one model per kind and answers `ContactLearner.score`: every point of an outline scored
as a contact, and the best. It refuses what it cannot score with a `LearnerError` whose ``code`` the worker sends as
the error reply's: ``bad_request`` (fewer than 3 points, values not finite, an unknown kind) or ``no_model``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Iterable

import numpy as np

from schemas.learning import HIGHER_IS_BETTER, PUSH_KINDS
from workers.learners.contact.dataset import ContactExample
from workers.learners.contact.features import FeatureError, FeatureParams, area_centroid, contact_features
from workers.learners.contact.model import THESIS_PARAMS, ContactModel, KernelParams
from workers.learners.contact.scores import log_target
from workers.recorder.worker import git_commit

SCORE_SOURCES = ("tracked", "true")  # train on the score from the recorded track, or from truth


class LearnerError(Exception):
    """A request the learner cannot answer; ``code`` is the error reply's."""

    def __init__(self, code: str, reason: str) -> None:
        super().__init__(reason)
        self.code, self.reason = code, reason


def training_set(examples: Iterable[ContactExample], kind: str, score: str = "tracked"
                 ) -> tuple[np.ndarray, np.ndarray, list[ContactExample]]:
    """(features (n, d), log-score targets (n,), the examples) of ``kind``, from the ``score`` source."""
    if score not in SCORE_SOURCES:
        raise ValueError(f"unknown score source {score!r}; known: {', '.join(SCORE_SOURCES)}")
    chosen = [e for e in examples if e.kind == kind]
    features = np.array([e.features for e in chosen]) if chosen else np.zeros((0, FeatureParams().length))
    targets = np.array([log_target(e.score if score == "tracked" else e.true_score, kind) for e in chosen])
    return features, targets, chosen


def train(examples: Iterable[ContactExample], kind: str, *, score: str = "tracked",
          kernel: KernelParams | None = None, features: FeatureParams = FeatureParams(),
          sources: list[str] | None = None) -> ContactModel:
    """A model of ``kind`` fitted to ``examples`` (see the module docstring); its metadata names the objects, the
    number of examples, the score source, the ``sources`` (log paths) and the git commit.

    Raises:
        workers.learners.contact.model.ModelError: fewer than 2 examples of the kind.
    """
    x, y, chosen = training_set(examples, kind, score)
    metadata = {"objects": sorted({e.object for e in chosen}), "score_source": score,
                "sources": list(sources or []), "commit": git_commit(Path(__file__).resolve().parent),
                "episodes_digest": _digest([e.episode_id for e in chosen])}
    return ContactModel.fit(kind, x, y, kernel or THESIS_PARAMS[kind], features, metadata)


def _digest(names: list[str]) -> str:
    return hashlib.sha256("\n".join(names).encode()).hexdigest()[:16]


class ContactLearner:
    """Score models by push kind, and the scoring of outlines (see the module docstring).

    Args:
        features: The feature parameters this learner computes with; a model built with others is refused.
        kernels: The kernel parameters expected per kind (None: whatever the model file says).
    """

    def __init__(self, features: FeatureParams = FeatureParams(),
                 kernels: dict[str, KernelParams] | None = None) -> None:
        self.features, self.kernels = features, kernels
        self.models: dict[str, ContactModel] = {}

    def load(self, path: str | Path) -> ContactModel:
        """Loads a model file for its kind (replacing that kind's model).

        Raises:
            workers.learners.contact.model.ModelError: unreadable, or built with other parameters (ModelMismatch).
        """
        model = ContactModel.load(path, features=self.features)
        if self.kernels is not None and model.kind in self.kernels:
            model = ContactModel.load(path, kernel=self.kernels[model.kind], features=self.features)
        self.models[model.kind] = model
        return model

    def score(self, kind: str, boundary: np.ndarray, centroid: np.ndarray | None = None
              ) -> tuple[np.ndarray, int, ContactModel]:
        """(the predicted score of every point of ``boundary`` as the contact, the best one's index, the model).

        Raises:
            LearnerError: ``bad_request`` or ``no_model`` (see the module docstring).
        """
        if kind not in PUSH_KINDS:
            raise LearnerError("bad_request", f"unknown push kind {kind!r}; known: {', '.join(PUSH_KINDS)}")
        boundary = np.asarray(boundary, dtype=float).reshape(-1, 2)
        if len(boundary) < 3:
            raise LearnerError("bad_request", f"an outline needs at least 3 points, got {len(boundary)}")
        if not np.all(np.isfinite(boundary)) or (centroid is not None and not np.all(np.isfinite(centroid))):
            raise LearnerError("bad_request", "the outline and the centroid must be finite")
        model = self.models.get(kind)
        if model is None:
            raise LearnerError("no_model", f"no {kind} model is loaded"
                               + (f" (loaded: {', '.join(sorted(self.models))})" if self.models else ""))
        centre = area_centroid(boundary) if centroid is None else np.asarray(centroid, dtype=float)
        try:
            features = contact_features(boundary, boundary, centre, self.features)
        except FeatureError as error:
            raise LearnerError("bad_request", str(error)) from None
        scores = model.predict(features)
        best = int(np.argmax(scores) if HIGHER_IS_BETTER[kind] else np.argmin(scores))
        return scores, best, model


__all__ = ["ContactLearner", "LearnerError", "SCORE_SOURCES", "train", "training_set"]
