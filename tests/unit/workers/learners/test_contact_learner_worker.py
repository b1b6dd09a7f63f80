"""The contact learner trained on a small recorded log: it serves scores over the bus, learns the same model from a
replay as from the files, and answers every bad request with its typed error while it keeps serving."""

import math

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork, QueryFailed
from replay.player import replay
from replay.reader import LogReader
from schemas.learning import ContactScoreRequest
from schemas.perception import Point2
from schemas.topics import LEARN_CONTACT_SCORE
from workers.learners.contact.synthetic import box_outline, publish_pushes
from workers.cli import main
from workers.learners.contact.dataset import examples_from_logs
from workers.learners.contact.features import FeatureParams
from workers.learners.contact.learner import LearnerError
from workers.learners.contact.model import ContactModel, ModelMismatch
from workers.worker_registry import make_worker


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A log of 16 straight and 16 rotate synthetic pushes, and the models `pushlab learn contact` fits to it."""
    folder = tmp_path_factory.mktemp("contact")
    network = InMemoryNetwork()
    recorder = make_worker("recorder", out=str(folder / "log"), validate=False)
    recorder.attach(InMemoryBus("cell", "recorder", network))
    publish_pushes(InMemoryBus("cell", "experimenter", network), 16)
    recorder.close()
    assert main(["learn", "contact", str(folder / "log"), "--out", str(folder / "models")]) == 0
    return folder


def _request(kind="straight", boundary=None, centroid=(0.6, 0.0)):
    points = box_outline((0.6, 0.0), yaw=0.3) if boundary is None else boundary
    return ContactScoreRequest(kind=kind, boundary=[Point2(float(x), float(y)) for x, y in points],
                               centroid=None if centroid is None else Point2(*centroid))


def _serving(models, **config):
    network = InMemoryNetwork()
    worker = make_worker("learner", models=[str(m) for m in models], **config)
    worker.attach(InMemoryBus("cell", "learner", network))
    return worker, InMemoryBus("cell", "client", network)


def test_the_files_give_one_example_per_push_with_its_scores(recorded):
    examples = examples_from_logs([recorded / "log"])
    assert len(examples) == 32 and {e.kind for e in examples} == {"straight", "rotate"}
    # the synthetic box drifts in proportion to the contact's distance from its side's middle: both scores agree
    # with the tracked one (offset 2 mm: the same distances from the line)
    for example in examples:
        assert example.score == pytest.approx(example.true_score, abs=1e-9 if example.kind == "rotate" else 1e-3)


def test_a_served_model_scores_every_boundary_point_as_the_file_does(recorded):
    worker, client = _serving([recorded / "models" / "straight.npz", recorded / "models" / "rotate.npz"])
    model = ContactModel.load(recorded / "models" / "straight.npz")
    reply = client.query(LEARN_CONTACT_SCORE, _request(), timeout_s=10)
    boundary = box_outline((0.6, 0.0), yaw=0.3)
    from workers.learners.contact.features import contact_features

    expected = model.predict(contact_features(boundary, boundary, (0.6, 0.0)))
    assert np.allclose(reply.scores, expected) and len(reply.scores) == len(boundary)
    assert reply.best_index == int(np.argmin(expected)) and reply.model_version == model.version
    assert (reply.best.x, reply.best.y) == pytest.approx(tuple(boundary[reply.best_index]))
    rotate = client.query(LEARN_CONTACT_SCORE, _request("rotate"), timeout_s=10)
    assert rotate.best_index == int(np.argmax(rotate.scores)) and rotate.model_version.startswith("rotate-")
    worker.close()


def test_what_was_learned_is_what_the_synthetic_pushes_reward(recorded):
    """The box drifts least when pushed at the middle of a side: the learned best straight contact lies nearer a
    side's middle than the average boundary point does."""
    worker, client = _serving([recorded / "models" / "straight.npz"])
    boundary = box_outline((0.6, 0.0), yaw=0.0)
    reply = client.query(LEARN_CONTACT_SCORE, _request(boundary=boundary), timeout_s=10)
    local = boundary - (0.6, 0.0)

    def off_middle(p):
        return abs(p[1]) if abs(abs(p[0]) - 0.1) < 1e-6 else abs(p[0])

    distances = np.array([off_middle(p) for p in local])
    assert distances[reply.best_index] < distances.mean()
    worker.close()


def test_bad_requests_get_their_typed_errors_and_the_learner_keeps_serving(recorded):
    worker, client = _serving([recorded / "models" / "straight.npz"])
    cases = [
        (_request(boundary=[(0.6, 0.0), (0.7, 0.0)]), "bad_request", "at least 3 points"),
        # NaN travels as JSON null, which the request's float fields refuse on decode
        (_request(boundary=[(0.6, 0.0), (math.nan, 0.0), (0.7, 0.1)]), "bad_request", "Expected `float`, got `null`"),
        (_request(centroid=(math.nan, 0.0)), "bad_request", "Expected `float`, got `null`"),
        (_request(kind="sideways"), "bad_request", "unknown push kind"),
        (_request(kind="rotate"), "no_model", "no rotate model is loaded"),
    ]
    for request, code, reason in cases:
        with pytest.raises(QueryFailed, match=reason) as failure:
            client.query(LEARN_CONTACT_SCORE, request, timeout_s=10)
        assert failure.value.code == code
    assert client.query(LEARN_CONTACT_SCORE, _request(), timeout_s=10).scores  # still serving
    with pytest.raises(LearnerError, match="finite") as failure:  # a NaN handed to the learner itself
        worker.learner.score("straight", [(0.6, 0.0), (math.nan, 0.0), (0.7, 0.1)])
    assert failure.value.code == "bad_request"
    empty, empty_client = _serving([])
    with pytest.raises(QueryFailed, match="no straight model") as failure:
        empty_client.query(LEARN_CONTACT_SCORE, _request(), timeout_s=10)
    assert failure.value.code == "no_model"
    worker.close()
    empty.close()


def test_a_model_built_with_other_features_is_refused_at_start(recorded):
    with pytest.raises(ModelMismatch, match=r"local_half_width_m 0\.05 in the file, 0\.04 here"):
        make_worker("learner", models=[str(recorded / "models" / "straight.npz")],
                    features=FeatureParams(local_half_width_m=0.04))


def test_a_learner_listening_to_a_replay_trains_the_files_model(recorded, tmp_path):
    """``pushlab replay LOGS --fast`` into ``pushlab learner contact --learn``: the same scores, the same model."""
    network = InMemoryNetwork()
    learner = make_worker("learner", learn=True, out=str(tmp_path / "learned"))
    learner.attach(InMemoryBus("cell", "learner", network))
    replay(LogReader(recorded / "log"), InMemoryBus("cell", "replay", network), rate=None)
    client = InMemoryBus("cell", "client", network)
    for kind in ("straight", "rotate"):
        reply = client.query(LEARN_CONTACT_SCORE, _request(kind), timeout_s=10)
        from_files = ContactModel.load(recorded / "models" / f"{kind}.npz")
        assert reply.model_version == from_files.version and reply.examples == 16
    learner.close()
    assert ContactModel.load(tmp_path / "learned" / "straight.npz").version == \
        ContactModel.load(recorded / "models" / "straight.npz").version


def test_pushes_stopped_before_their_time_score_as_failures_unless_asked_otherwise():
    from workers.learners.contact.learner import scores_of
    from workers.learners.contact.synthetic import publish_push

    network = InMemoryNetwork()
    learner = make_worker("learner", learn=True)
    learner.attach(InMemoryBus("cell", "learner", network))
    pushes, stamp = InMemoryBus("cell", "pushes", network), 0
    outcomes = ["timeout"] * 10 + ["no_object", "too_far"]
    for index, outcome in enumerate(outcomes):
        stamp = publish_push(pushes, index, outcome=outcome, start_ns=stamp)
    examples = [learner.examples[k] for k in sorted(learner.examples)]
    assert [e.ran_to_the_end for e in examples].count(False) == 2
    measured = {e.episode_id: e.score for e in examples}
    kept, penalised = scores_of(examples, "straight")
    complete = np.array([measured[e.episode_id] for e in kept if e.ran_to_the_end])
    for example, value in zip(kept, penalised):
        if example.ran_to_the_end:
            assert value == measured[example.episode_id]
        else:  # no better than the worst tenth of the complete pushes
            assert value == max(measured[example.episode_id], np.quantile(complete, 0.9))
    assert len(scores_of(examples, "straight", stopped_early="dropped")[0]) == 10
    assert np.array_equal(scores_of(examples, "straight", stopped_early="as_measured")[1],
                          [measured[e.episode_id] for e in kept])
    rotate_kept, _ = scores_of(examples, "rotate")
    assert rotate_kept == []
