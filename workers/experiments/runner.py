"""Running an experiment's objects on parallel cells, resumably.

Each object runs on one cell in its own process (``cells`` at a time); every attempt is appended, as it finishes,
to ``<out>/attempts/<object>.jsonl`` and flushed, so a crash or Ctrl-C loses at most the attempt under way. A
rerun reads what is there and skips the trials already finished.
"""

from __future__ import annotations

import json
import multiprocessing
from pathlib import Path
from typing import Callable


def attempts_dir(out: Path) -> Path:
    return Path(out) / "attempts"


def read_attempts(out: Path) -> list[dict]:
    """Every recorded attempt under ``out`` (a truncated last line, from a crash, is skipped)."""
    rows = []
    for path in sorted(attempts_dir(out).glob("*.jsonl")):
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return rows


class AttemptLog:
    """Appends attempts of one object to its file."""

    def __init__(self, out: Path, name: str) -> None:
        attempts_dir(out).mkdir(parents=True, exist_ok=True)
        self.path = attempts_dir(out) / f"{name}.jsonl"
        self.done = [json.loads(line) for line in self.path.read_text().splitlines()
                     if line.strip().endswith("}")] if self.path.exists() else []

    def write(self, row: dict) -> None:
        with open(self.path, "a") as handle:
            handle.write(json.dumps(row) + "\n")
            handle.flush()
        self.done.append(row)


def run_objects(objects: list[str], run_one: Callable[[str], None], cells: int) -> None:
    """``run_one(object)`` for every object, ``cells`` processes at a time (in this process for one cell)."""
    if cells <= 1:
        for name in objects:
            run_one(name)
        return
    context = multiprocessing.get_context("spawn")  # a fresh process: its own renderer and physics
    with context.Pool(cells) as pool:
        for _ in pool.imap_unordered(run_one, objects):
            pass
