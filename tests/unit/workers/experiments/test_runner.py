"""Running an experiment's objects: one object's failure is reported and the others run, in one process or on
parallel cells."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from bus.errors import QueryFailed
from workers.cli import main
from workers.experiments.runner import ObjectsFailed, run_objects


def _run_one(name: str, out: Path) -> None:  # module level: a spawned cell imports it
    if name == "salt":
        raise QueryFailed("pushlab/cell/sim/set_pose", "bad_request", "(0.375, -0.144) is not on the table")
    (out / name).write_text("done")


@pytest.mark.parametrize("cells", [1, 2])
def test_a_failing_object_is_reported_and_the_others_run(tmp_path, cells):
    failures = run_objects(["mug", "salt", "bowl"], functools.partial(_run_one, out=tmp_path), cells)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bowl", "mug"]
    assert list(failures) == ["salt"] and "is not on the table" in failures["salt"]
    assert "QueryFailed" in failures["salt"]  # the whole traceback, as text


def test_the_run_command_names_the_failed_objects_and_exits_1(monkeypatch, tmp_path, capsys):
    import workers.experiments.explore as explore_module

    def failing(*args, **kwargs):
        raise ObjectsFailed({"salt": "Traceback ...\nQueryFailed: query pushlab/cell/sim/set_pose: bad_request"})

    monkeypatch.setattr(explore_module, "explore", failing)
    assert main(["run", "explore", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "1 object(s) failed" in err and "salt: QueryFailed" in err and "resumes them" in err


def test_an_interrupted_run_says_its_work_is_kept_and_exits_130_without_a_traceback(monkeypatch, tmp_path, capsys):
    import workers.experiments.explore as explore_module

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(explore_module, "explore", interrupted)
    assert main(["run", "explore", "--out", str(tmp_path)]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and str(tmp_path) in err and "resumes" in err and "Traceback" not in err


def test_a_cell_process_stops_when_its_parent_dies():
    import os
    import select
    import subprocess
    import sys

    child = ("import signal; from workers.experiments.runner import die_with_parent; die_with_parent(); "
             "print('ready', flush=True); signal.pause()")
    parent = ("import subprocess, sys; p = subprocess.Popen([sys.executable, '-c', %r], stdout=subprocess.PIPE, "
              "text=True); p.stdout.readline(); print(p.pid, flush=True)" % child)
    from tests.support.processes import REPO

    out = subprocess.run([sys.executable, "-c", parent], capture_output=True, text=True, timeout=60, cwd=REPO)
    pid = int(out.stdout.strip())
    try:
        exited = os.pidfd_open(pid)  # readable once the process has exited
    except ProcessLookupError:
        return  # already gone
    try:
        readable, _, _ = select.select([exited], [], [], 10)
        if not readable:
            os.kill(pid, 9)
            raise AssertionError("the child outlived its parent")
    finally:
        os.close(exited)
