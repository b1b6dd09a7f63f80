"""The contact learner, without a bus: trains score models from examples and scores an outline's points.

`train` fits one push kind's `ContactModel` to examples (their log scores, ch. 4.2.3), recording what it was trained
on. A push the monitor stopped early (`ContactExample.ran_to_the_end` false) failed, whatever its short trajectory
measured: by default (``stopped_early="penalised"``) it scores no better than the worst tenth of the pushes that ran
their time (the 90th percentile of their push-stability scores, the 10th of their turns), as the thesis's robot
learned "the combined result" of everything that makes a push work (4.4.1), the tracking under its hand included;
``dropped`` leaves such pushes out, ``as_measured`` takes their scores as they are. `ContactLearner` holds one model per kind and answers `ContactLearner.score`: every point of an outline scored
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
STOPPED_EARLY = ("penalised", "dropped", "as_measured")
PENALTY_QUANTILE = 0.9  # a push stopped early scores as the worst tenth of those that ran their time


class LearnerError(Exception):
    """A request the learner cannot answer; ``code`` is the error reply's."""

    def __init__(self, code: str, reason: str) -> None:
        super().__init__(reason)
        self.code, self.reason = code, reason


def scores_of(examples: Iterable[ContactExample], kind: str, score: str = "tracked",
              stopped_early: str = "penalised") -> tuple[list[ContactExample], np.ndarray]:
    """(the examples of ``kind`` kept, their scores from the ``score`` source), pushes stopped early handled as
    ``stopped_early`` says (see the module docstring)."""
    if score not in SCORE_SOURCES:
        raise ValueError(f"unknown score source {score!r}; known: {', '.join(SCORE_SOURCES)}")
    if stopped_early not in STOPPED_EARLY:
        raise ValueError(f"unknown stopped_early {stopped_early!r}; known: {', '.join(STOPPED_EARLY)}")
    chosen = [e for e in examples if e.kind == kind and (e.ran_to_the_end or stopped_early != "dropped")]
    values = np.array([e.score if score == "tracked" else e.true_score for e in chosen], dtype=float)
    ran = np.array([e.ran_to_the_end for e in chosen], dtype=bool)
    if stopped_early == "penalised" and ran.any() and not ran.all():
        higher = HIGHER_IS_BETTER[kind]
        worst = float(np.quantile(values[ran], 1 - PENALTY_QUANTILE if higher else PENALTY_QUANTILE))
        values[~ran] = np.minimum(values[~ran], worst) if higher else np.maximum(values[~ran], worst)
    return chosen, values


def training_set(examples: Iterable[ContactExample], kind: str, score: str = "tracked",
                 stopped_early: str = "penalised") -> tuple[np.ndarray, np.ndarray, list[ContactExample]]:
    """(features (n, d), log-score targets (n,), the examples) of ``kind``, from the ``score`` source
    (`scores_of`)."""
    chosen, values = scores_of(examples, kind, score, stopped_early)
    features = np.array([e.features for e in chosen]) if chosen else np.zeros((0, FeatureParams().length))
    return features, np.array([log_target(v, kind) for v in values]), chosen


def train(examples: Iterable[ContactExample], kind: str, *, score: str = "tracked", stopped_early: str = "penalised",
          kernel: KernelParams | None = None, features: FeatureParams = FeatureParams(),
          sources: list[str] | None = None) -> ContactModel:
    """A model of ``kind`` fitted to ``examples`` (see the module docstring); its metadata names the objects, the
    number of examples (and of those stopped early), the score source, the rule for pushes stopped early, the
    ``sources`` (log paths) and the git commit.

    Raises:
        workers.learners.contact.model.ModelError: fewer than 2 examples of the kind.
    """
    x, y, chosen = training_set(examples, kind, score, stopped_early)
    metadata = {"objects": sorted({e.object for e in chosen}), "score_source": score, "stopped_early": stopped_early,
                "stopped_early_examples": sum(not e.ran_to_the_end for e in chosen),
                "sources": list(sources or []), "commit": git_commit(Path(__file__).resolve().parent),
                "episodes_digest": _digest([e.episode_id for e in chosen])}
    return ContactModel.fit(kind, x, y, kernel or THESIS_PARAMS[kind], features, metadata)


def _digest(names: list[str]) -> str:
    return hashlib.sha256("\n".join(names).encode()).hexdigest()[:16]


class ContactLearner:
    """Score models by push kind, and the scoring of outlines (see the module docstring).

    Args:
        features: The feature parameters this learner computes with; a model built with others is refused.
    """

    def __init__(self, features: FeatureParams = FeatureParams()) -> None:
        self.features = features
        self.models: dict[str, ContactModel] = {}

    def load(self, path: str | Path) -> ContactModel:
        """Loads a model file for its kind (replacing that kind's model).

        Raises:
            workers.learners.contact.model.ModelError: unreadable, or built with other parameters (ModelMismatch).
        """
        model = ContactModel.load(path, features=self.features)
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


__all__ = ["ContactLearner", "LearnerError", "PENALTY_QUANTILE", "SCORE_SOURCES", "STOPPED_EARLY", "scores_of", "train",
           "training_set"]
