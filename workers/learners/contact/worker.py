"""The contact learner worker: serves ``learn/contact/score`` from trained models, or learns from what it hears.

* ``models``: model files to load (one per push kind; `ContactModel.load`, refused when built with other feature
  parameters than the worker's ``features``, or another feature version). It scores every point of the
  requested outline (`learner.ContactLearner.score`).
* ``learn``: it also listens to every cell's episodes, plans, control ticks and truth (one subscription to
  ``pushlab/**``, so that they come in the order they were published; what ``pushlab replay LOGS --fast``
  publishes: ``--key`` filters a replay to what the learner reads), assembles the pushes whose labels match
  ``where`` (`dataset.PushAssembler`) and, at the first score query after new pushes arrived, fits each kind's
  model to all of them (`learner.train`): the same models ``pushlab learn contact`` fits from the files, once every
  push is in (a query while a replay is still arriving is answered by the model of the pushes so far, or
  ``no_model`` before two pushes of the kind). With ``out``, the models it fitted are written there
  (``<out>/<kind>.npz``) when it closes.

Bad requests get typed error replies (``bad_request``, ``no_model``) and the worker keeps serving.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path

import msgspec

from bus import codec
from bus.base import Bus, RawSample
from bus.errors import DecodeError, ServiceError
from schemas.learning import PUSH_KINDS, ContactScoreReply, ContactScoreRequest
from schemas.perception import Point2
from schemas.topics import LEARN_CONTACT_SCORE, TOPICS, split_key
from workers.learners.contact.dataset import DEFAULT_WHERE, PUSH_TOPICS, PushAssembler, example_of, matches
from workers.learners.contact.features import FeatureParams
from workers.learners.contact.learner import SCORE_SOURCES, STOPPED_EARLY, ContactLearner, LearnerError, train
from workers.learners.contact.model import ModelError

log = logging.getLogger("pushlab.learner")


class ContactLearnerConfig(msgspec.Struct, kw_only=True):
    """The contact learner worker (see the module docstring).

    Attributes:
        learner: Which learner (``contact``: the command is ``pushlab learner contact``).
        models: Model files to serve.
        learn: Learn from the pushes heard on the bus.
        out: With ``learn``, the folder the fitted models are written to on close ("": not written).
        where: With ``learn``, the labels a push must have to be learned from.
        stopped_early: With ``learn``, how pushes the monitor stopped early count (`learner.STOPPED_EARLY`).
        score: With ``learn``, the score trained on: ``tracked`` or ``true``.
        features: The feature parameters (a model built with others is refused).
    """

    learner: str = "contact"
    models: list[str] = []
    learn: bool = False
    out: str = ""
    where: dict[str, str] = msgspec.field(default_factory=lambda: dict(DEFAULT_WHERE))
    stopped_early: str = "penalised"
    score: str = "tracked"
    features: FeatureParams = msgspec.field(default_factory=FeatureParams)


class ContactLearnerWorker:
    """The worker (see the module docstring)."""

    name = "learner"

    def __init__(self, config: ContactLearnerConfig | None = None) -> None:
        self.config = config or ContactLearnerConfig()
        if self.config.learner != "contact":
            raise ValueError(f"learner: this worker is the contact learner, not {self.config.learner!r}")
        if self.config.stopped_early not in STOPPED_EARLY:
            raise ValueError(f"learner: unknown stopped_early {self.config.stopped_early!r}; known: "
                             f"{', '.join(STOPPED_EARLY)}")
        if self.config.score not in SCORE_SOURCES:
            raise ValueError(f"learner: unknown score {self.config.score!r}; known: {', '.join(SCORE_SOURCES)}")
        self.done = threading.Event()
        self.exit_code = 0
        self.learner = ContactLearner(self.config.features)
        for path in self.config.models:
            model = self.learner.load(path)  # ModelError: refuse to start on a bad file
            log.info("learner: serving %s from %s (%d examples)", model.version, path,
                     model.metadata.get("examples", 0))
        self._lock = threading.Lock()
        self._assembler = PushAssembler()
        self.examples: dict[str, object] = {}
        self._fitted_examples = 0
        self._fitted: set[str] = set()

    def attach(self, bus: Bus) -> None:
        """Serves ``learn/contact/score``; with ``learn``, listens to every cell's pushes."""
        if self.config.learn:
            # One subscription for every key: one subscription's samples arrive in the order they were published,
            # where separate ones (one per topic) may be called on separate threads and interleave an episode's
            # end marker with its last ticks.
            bus.subscribe_raw("pushlab/**", self._on_sample)
        bus.serve(LEARN_CONTACT_SCORE, self._serve)

    def _on_sample(self, sample: RawSample) -> None:
        topic = TOPICS.resolve(sample.key)
        if topic not in PUSH_TOPICS:
            return
        try:
            message = codec.decode(sample.payload, topic.type, sample.key)
        except DecodeError as error:
            log.warning("learner: dropped %s: %s", sample.key, error)
            return
        parts = split_key(sample.key)
        if parts is None:
            return
        with self._lock:
            push = self._assembler.add(parts[0], message)
            if push is not None and matches(push.labels, self.config.where):
                example = example_of(push, self.config.features)
                if example is not None:
                    self.examples[example.episode_id] = example

    def _fit_if_new(self) -> None:
        """Fits every kind to all examples heard, if some arrived since the last fit."""
        if not self.config.learn or len(self.examples) == self._fitted_examples:
            return
        examples = [self.examples[key] for key in sorted(self.examples)]
        for kind in PUSH_KINDS:
            try:
                self.learner.models[kind] = train(examples, kind, score=self.config.score,
                                                  stopped_early=self.config.stopped_early,
                                                  features=self.config.features, sources=["bus"])
                self._fitted.add(kind)
            except ModelError as error:
                log.info("learner: no %s model yet: %s", kind, error)
        self._fitted_examples = len(self.examples)

    def _serve(self, request: ContactScoreRequest) -> ContactScoreReply:
        with self._lock:
            self._fit_if_new()
            boundary = [(p.x, p.y) for p in request.boundary]
            centroid = None if request.centroid is None else (request.centroid.x, request.centroid.y)
            try:
                scores, best, model = self.learner.score(request.kind, boundary, centroid)
            except LearnerError as error:
                raise ServiceError(error.code, error.reason) from None
        point = request.boundary[best]
        return ContactScoreReply(kind=request.kind, scores=[float(s) for s in scores], best_index=best,
                                 best=Point2(point.x, point.y), model_version=model.version,
                                 examples=int(model.metadata.get("examples", 0)))

    def close(self) -> None:
        """Writes the models fitted from the bus to ``out`` (with ``learn``)."""
        with self._lock:
            if not (self.config.learn and self.config.out):
                return
            self._fit_if_new()
            for kind in sorted(self._fitted):
                path = self.learner.models[kind].save(Path(self.config.out) / f"{kind}.npz")
                log.info("learner: wrote %s", path)
            self._fitted.clear()
