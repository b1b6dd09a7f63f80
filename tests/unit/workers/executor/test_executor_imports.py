"""The executor runs beside a real robot's driver: importing it, and checking a request of every law, primitive
and proxy (which loads every plug-in), imports neither the simulator nor the point-cloud library."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.support.processes import REPO

PROBE = """
import json, sys
from bus import InMemoryBus
from schemas.control import BehaviourRequest
from workers.executor.behaviour import BehaviourRejected, check_request
from workers.executor.controllers import controller_names
from workers.executor.primitives import primitive_names
from workers.executor.worker import Executor
from workers.tracker.proxies import proxy_names

Executor().attach(InMemoryBus("probe", "executor"))
checked = 0
for law in controller_names():
    for primitive in primitive_names():
        for proxy in proxy_names():
            try:
                check_request(BehaviourRequest(goal_x_m=0.7, goal_y_m=0.0, controller=law, primitive=primitive,
                                               proxy=proxy))
                checked += 1
            except BehaviourRejected:
                pass
print(json.dumps({"checked": checked, "loaded": sorted(m for m in ("sapien", "open3d") if m in sys.modules)}))
"""


def test_the_executor_imports_neither_sapien_nor_open3d():
    result = subprocess.run([sys.executable, "-c", PROBE], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["checked"] > 20  # every law met the primitives and proxies it can drive
    assert report["loaded"] == [], report


def test_the_probe_sees_a_module_that_is_imported():
    """The check itself works: the simulator's worker does import SAPIEN."""
    probe = "import sys, workers.sim.worker; print('sapien' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.stdout.strip() == "True", result.stderr
