"""The contact learner as a process on real Zenoh: a model trained on a small recorded log answers a query from
another process with the scores the in-memory bus gives, and a learner fed by ``pushlab replay --fast`` learns the
model ``pushlab learn contact`` fits from the files."""

from __future__ import annotations

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork, QueryFailed
from bus.zenoh_bus import ZenohBus
from schemas.learning import ContactScoreRequest
from schemas.perception import Point2
from schemas.topics import LEARN_CONTACT_SCORE
from workers.learners.contact.synthetic import box_outline, publish_pushes
from tests.support.processes import pushlab, run_pushlab, stop, wait_until
from workers.learners.contact.model import ContactModel
from workers.worker_registry import make_worker

pytestmark = pytest.mark.integration
CELL = "itest"


@pytest.fixture
def recorded(tmp_path):
    network = InMemoryNetwork()
    recorder = make_worker("recorder", out=str(tmp_path / "log"), validate=False)
    recorder.attach(InMemoryBus("cell", "recorder", network))
    publish_pushes(InMemoryBus("cell", "experimenter", network), 12)
    recorder.close()
    done = run_pushlab("learn", "contact", str(tmp_path / "log"), "--out", str(tmp_path / "models"))
    assert done.returncode == 0, done.stdout
    return tmp_path


def _request(kind: str) -> ContactScoreRequest:
    return ContactScoreRequest(kind=kind, boundary=[Point2(float(x), float(y))
                                                    for x, y in box_outline((0.62, 0.05), yaw=0.4)])


def _healthy(router) -> None:
    wait_until(lambda: run_pushlab("health", "learner", "--connect", router.endpoint, "--cell", CELL,
                                   timeout_s=30).returncode == 0, 60, 0.2, "the learner to be up")


def test_scores_over_zenoh_between_processes_are_the_in_memory_ones(router, recorded):
    models = [str(recorded / "models" / f"{kind}.npz") for kind in ("straight", "rotate")]
    learner = pushlab("learner", "contact", "--model", models[0], "--model", models[1], "--connect", router.endpoint,
                      "--cell", CELL)
    client = ZenohBus(CELL, "itest-client", connect=[router.endpoint])
    network = InMemoryNetwork()
    local = make_worker("learner", models=models)
    local.attach(InMemoryBus(CELL, "learner", network))
    in_memory = InMemoryBus(CELL, "client", network)
    try:
        _healthy(router)
        for kind in ("straight", "rotate"):
            remote = client.query(LEARN_CONTACT_SCORE, _request(kind), timeout_s=20)
            here = in_memory.query(LEARN_CONTACT_SCORE, _request(kind), timeout_s=20)
            assert np.array_equal(remote.scores, here.scores) and remote.best_index == here.best_index
            assert remote.model_version == here.model_version
        with pytest.raises(QueryFailed) as failure:  # a bad request over Zenoh, and the learner serves on
            client.query(LEARN_CONTACT_SCORE, ContactScoreRequest(kind="straight", boundary=[Point2(0, 0)]),
                         timeout_s=20)
        assert failure.value.code == "bad_request"
        assert client.query(LEARN_CONTACT_SCORE, _request("straight"), timeout_s=20).scores
    finally:
        client.close()
        code, output = stop(learner)
    assert code == 0, output


def test_a_replay_into_a_listening_learner_learns_the_files_model(router, recorded):
    learner = pushlab("learner", "contact", "--learn", "--out", str(recorded / "learned"), "--connect",
                      router.endpoint, "--cell", CELL)
    client = ZenohBus(CELL, "itest-client", connect=[router.endpoint])
    try:
        _healthy(router)
        replayed = run_pushlab("replay", str(recorded / "log"), "--fast", "--connect", router.endpoint,
                               "--wait-subscribers", "1", timeout_s=120)
        assert replayed.returncode == 0, replayed.stdout
        expected = {kind: ContactModel.load(recorded / "models" / f"{kind}.npz").version
                    for kind in ("straight", "rotate")}

        def learned(kind):  # the learner takes the pushes in as they come: until all are in, it has fewer
            try:
                reply = client.query(LEARN_CONTACT_SCORE, _request(kind), timeout_s=20)
            except QueryFailed as failure:
                assert failure.code == "no_model"  # none of that kind has come in yet
                return None
            return reply if reply.model_version == expected[kind] else None

        for kind in ("straight", "rotate"):
            reply = wait_until(lambda: learned(kind), 30, 0.2, f"the learner to have learned every {kind} push")
            assert reply.examples == 12
    finally:
        client.close()
        code, output = stop(learner)
    assert code == 0, output
    for kind in ("straight", "rotate"):
        assert ContactModel.load(recorded / "learned" / f"{kind}.npz").version == \
            ContactModel.load(recorded / "models" / f"{kind}.npz").version
