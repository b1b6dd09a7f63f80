"""``pushlab bench learner``: the contact learner's score query end to end over Zenoh, and its training time.

* **training**: the pushes of ``datasets/experiments/collect-contacts/logs`` (when that run is here) read into
  examples, then both kinds' SVRs fitted on all of them; without the logs, on synthetic pushes (and it says so);
* **score query, 200 boundary points**, on the models a fresh clone serves (``datasets/models/contact``; the ones
  just trained when those are not here, and it says which): in the process (features + prediction, the baseline),
  over the in-memory bus, and over Zenoh from this process to a ``pushlab learner contact`` process (the target: a
  median of at most 5 ms end to end), in both of Zenoh's topologies on one router:

  - **via the router**: the learner and its client are the router's clients (the default deployment); every query
    and reply crosses the router's process;
  - **peer to peer**: both are peers that listen on loopback and connect to the same router, which introduces
    them (gossip); the query then goes straight from one to the other.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bus import InMemoryBus, InMemoryNetwork
from bus.measurement import free_port, stats_ms
from bus.zenoh_bus import ZenohBus
from schemas.learning import ContactScoreRequest
from schemas.perception import Point2
from schemas.topics import LEARN_CONTACT_SCORE
from workers.bench.bus import CELL, BenchStack, _wait_for
from workers.geometry import resample_closed_polyline
from workers.learners.contact.learner import train
from workers.worker_registry import make_worker

COLLECTED = Path("datasets") / "experiments" / "collect-contacts" / "logs"
SHIPPED = Path("datasets") / "models" / "contact"
POINTS = 200


def _outline(points: int = POINTS) -> np.ndarray:
    """``points`` points around a 0.20 x 0.08 m box, as the executor sends a tracked footprint."""
    corners = np.array([[0.5, -0.04], [0.7, -0.04], [0.7, 0.04], [0.5, 0.04]])
    outline = resample_closed_polyline(corners, 0.56 / points)
    return outline[:points]


def _examples(quick: bool) -> tuple[list, str, float]:
    """(examples, where they came from, seconds it took to read them)."""
    started = time.perf_counter()
    if COLLECTED.is_dir() and not quick:
        from workers.learners.contact.dataset import examples_from_logs

        return examples_from_logs([COLLECTED]), str(COLLECTED), time.perf_counter() - started
    from workers.learners.contact.synthetic import publish_pushes

    network = InMemoryNetwork()
    learner = make_worker("learner", learn=True)
    learner.attach(InMemoryBus("bench", "learner", network))
    publish_pushes(InMemoryBus("bench", "pushes", network), 40 if quick else 200, names=("a", "b"))
    return [learner.examples[k] for k in sorted(learner.examples)], "synthetic pushes", time.perf_counter() - started


def _timed(call, rounds: int) -> list[float]:
    times = []
    for _ in range(rounds):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return times


def run(quick: bool = False) -> list[dict]:
    examples, source, read_s = _examples(quick)
    rows = []
    models = {}
    fit_started = time.perf_counter()
    for kind in ("straight", "rotate"):
        models[kind] = train(examples, kind)
    fit_s = time.perf_counter() - fit_started
    rows.append({"bench": "learner.training", "source": source, "pushes": len(examples),
                 "straight": sum(e.kind == "straight" for e in examples),
                 "rotate": sum(e.kind == "rotate" for e in examples), "read_logs_s": round(read_s, 2),
                 "fit_both_kinds_s": round(fit_s, 3), "total_s": round(read_s + fit_s, 2), "target_s": 120,
                 "support_vectors": {k: len(m.support) for k, m in models.items()}})
    rounds = 50 if quick else 300
    outline = _outline()
    request = ContactScoreRequest(kind="straight", boundary=[Point2(float(x), float(y)) for x, y in outline],
                                  centroid=Point2(0.6, 0.0))
    with tempfile.TemporaryDirectory() as folder:
        shipped = [SHIPPED / f"{kind}.npz" for kind in models]
        if all(path.is_file() for path in shipped):
            files, served = [str(path) for path in shipped], str(SHIPPED)
        else:
            files, served = [str(models[k].save(Path(folder) / f"{k}.npz")) for k in models], "just trained"
        local = make_worker("learner", models=files)
        in_process = _timed(lambda: local.learner.score("straight", outline, (0.6, 0.0)), rounds)
        network = InMemoryNetwork()
        local.attach(InMemoryBus(CELL, "learner", network))
        client = InMemoryBus(CELL, "bench-client", network)
        in_memory = _timed(lambda: client.query(LEARN_CONTACT_SCORE, request, timeout_s=10), rounds)
        over_zenoh = {topology: _over_zenoh(files, request, rounds, topology) for topology in TOPOLOGIES}
    row = {"bench": "learner.score_query", "points": POINTS, "rounds": rounds, "models": served,
           "support_vectors": {k: len(m.support) for k, m in local.learner.models.items()},
           "in_process_ms": stats_ms(in_process), "in_memory_bus_ms": stats_ms(in_memory)}
    for topology, times in over_zenoh.items():
        row[f"zenoh_{topology}_ms"] = stats_ms(times)
        row[f"zenoh_{topology}_over_in_process"] = round(float(np.median(times)) / float(np.median(in_process)), 2) \
            if np.median(in_process) > 0 else math.nan
    row["target_median_ms"] = 5.0
    rows.append(row)
    return rows


TOPOLOGIES = ("via_router", "peer_to_peer")


def _over_zenoh(files: list[str], request: ContactScoreRequest, rounds: int, topology: str) -> list[float]:
    """Score-query round trips from this process to a learner process in ``topology`` (see the module docstring)."""
    with BenchStack() as stack:
        if topology == "via_router":
            learner_flags: list[str] = []
            bus = stack.bus("bench-learner")
        else:
            learner_flags = ["--mode", "peer", "--listen", f"tcp/127.0.0.1:{free_port()}"]
            bus = ZenohBus(CELL, "bench-learner", mode="peer", connect=[stack.endpoint],
                           listen=[f"tcp/127.0.0.1:{free_port()}"])
        stack.start([sys.executable, "-m", "workers.cli", "learner", "contact",
                     *sum((["--model", f] for f in files), []), "--connect", stack.endpoint, "--cell", CELL,
                     *learner_flags])
        try:
            def answers() -> bool:
                try:
                    return bool(bus.query(LEARN_CONTACT_SCORE, request, timeout_s=1).scores)
                except Exception:  # noqa: BLE001 - not up yet
                    return False

            if not _wait_for(answers, 60):
                raise RuntimeError(f"the learner process did not answer ({topology})")
            for _ in range(20):  # warm the route (peer to peer: until the direct link carries it)
                bus.query(LEARN_CONTACT_SCORE, request, timeout_s=10)
            return _timed(lambda: bus.query(LEARN_CONTACT_SCORE, request, timeout_s=10), rounds)
        finally:
            bus.close()
