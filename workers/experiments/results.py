"""Results that last: an experiment's tables (Markdown and CSV) and figures (PNG) in a folder kept in git
(`datasets/results/<experiment>/` by default), with what produced them, so a reader compares with the thesis
without running for hours.

The folder holds ``README.md`` (how the results were made, then every table in Markdown with the thesis's values
beside ours, then the figures), one CSV per table, the figures, and ``provenance.json``: the command line, the
git commit that wrote the report (``-dirty`` when the tree had changes) and the commits the attempts ran at (a
report rebuilt later, or an experiment resumed after a change, may differ from them), the seed, the objects, the
number of attempts and their outcomes, and when; and ``attempts.jsonl.gz``, the records the tables count, one JSON
line each as the experiment logged them (about 0.1 KB an attempt once compressed), so that a rerun elsewhere is
compared with them attempt by attempt (`read_results_attempts`). The MCAP logs the records come from stay in the
experiment's folder, out of git.
"""

from __future__ import annotations

import csv
import datetime
import gzip
import json
import shutil
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from workers.recorder.worker import git_commit

RESULTS_ROOT = Path("datasets") / "results"
UNRECORDED = "unrecorded"  # the commit of attempts recorded before `schemas.experiment.Attempt.commit` was kept
ATTEMPTS_FILE = "attempts.jsonl.gz"


def results_dir(experiment: str) -> Path:
    """Where ``experiment``'s lasting results go by default."""
    return RESULTS_ROOT / experiment


@dataclass
class Table:
    """One table: its title, its rows (dicts with the same keys) and the notes printed under it."""

    name: str
    title: str
    rows: list[dict]
    notes: list[str] = field(default_factory=list)


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.3f}" if abs(value) >= 1e-3 or value == 0 else f"{value:.2e}"
    return "-" if value is None else str(value)


def markdown_table(rows: list[dict]) -> str:
    """``rows`` as a GitHub Markdown table (columns: the first row's keys)."""
    if not rows:
        return "(no rows)"
    columns = list(rows[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    lines += ["| " + " | ".join(_cell(row.get(c)) for c in columns) + " |" for row in rows]
    return "\n".join(lines)


def _commits(counts: dict[str, int]) -> str:
    """``counts`` (commit -> attempts) in words, each commit shortened: "`a1b2c3d` (40), `d4e5f6a-dirty` (2)"."""
    def short(commit: str) -> str:
        return commit if commit == UNRECORDED else commit[:7] + "-dirty" * commit.endswith("-dirty")
    return ", ".join(f"`{short(commit)}` ({n})" for commit, n in counts.items()) or "-"


def write_results(folder: Path, experiment: str, tables: list[Table], figures: list[Path], attempts: list[dict],
                  summary: str = "", subject: str = "object", outcome: str = "outcome",
                  counted: tuple[str, str] = ("attempts", "objects")) -> Path:
    """Writes the results folder (see the module docstring) and returns it. ``figures`` are copied in; the seeds
    are the attempts' own (a report rebuilt later may be run with any). ``subject`` and ``outcome`` name the
    attempt fields counted as the objects and the outcomes (a singulation trial's scene set and failure cause), and
    ``counted`` what the header calls the attempts and the objects."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    provenance = {
        "experiment": experiment, "command": " ".join(["pushlab", *sys.argv[1:]]) if sys.argv[1:] else "(python API)",
        "commit": git_commit(Path(__file__).resolve().parent),
        "attempt_commits": dict(sorted(Counter(r.get("commit") or UNRECORDED for r in attempts).items())),
        "seeds": sorted({r["seed"] for r in attempts}), "objects": sorted({r[subject] for r in attempts}),
        "attempts": len(attempts), "outcomes": dict(sorted(Counter(r[outcome] or "success" for r in attempts).items())),
        "written": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    (folder / "provenance.json").write_text(json.dumps(provenance, indent=2) + "\n")
    # mtime=0: the same records give the same bytes, so a rebuilt report changes the file only when they change
    with gzip.GzipFile(folder / ATTEMPTS_FILE, "wb", mtime=0) as handle:
        handle.write("".join(json.dumps(row, sort_keys=True) + "\n" for row in attempts).encode())
    lines = [f"# {experiment}: results", "",
             f"Made by `{provenance['command']}` at commit `{provenance['commit']}` (the attempts ran at "
             f"{_commits(provenance['attempt_commits'])}), seed "
             f"{', '.join(map(str, provenance['seeds'])) or '-'}, "
             f"{len(attempts)} {counted[0]} on {len(provenance['objects'])} {counted[1]} ({provenance['written']}). "
             "Errors are in metres; each column's name and the notes say what it measures (as the robot "
             f"tracked it, or in truth). Every {counted[0][:-1]}'s record: `{ATTEMPTS_FILE}`.", ""]
    if summary:
        lines += [summary, ""]
    for table in tables:
        with open(folder / f"{table.name}.csv", "w", newline="") as handle:
            if table.rows:
                writer = csv.DictWriter(handle, fieldnames=list(table.rows[0]))
                writer.writeheader()
                writer.writerows(table.rows)
        lines += [f"## {table.title}", "", markdown_table(table.rows), ""]
        lines += [f"{note}" for note in table.notes] + ([""] if table.notes else [])
    for figure in figures:
        if Path(figure).exists():
            if Path(figure).resolve() != (folder / Path(figure).name).resolve():
                shutil.copyfile(figure, folder / Path(figure).name)
            lines += [f"![{Path(figure).stem}]({Path(figure).name})", ""]
    (folder / "README.md").write_text("\n".join(lines))
    return folder


def read_results_attempts(folder: Path) -> list[dict]:
    """The records a results folder's tables count (``attempts.jsonl.gz``, written by `write_results`), in order.

    Raises:
        FileNotFoundError: the folder was written before the records were kept, or is not a results folder.
        EOFError, gzip.BadGzipFile: the file is cut off, or is not gzip.
    """
    with gzip.open(Path(folder) / ATTEMPTS_FILE, "rt") as handle:
        return [json.loads(line) for line in handle]
