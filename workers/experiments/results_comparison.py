"""Two results folders side by side (`pushlab results compare A B`): did a rerun reproduce the results?

A rerun on another machine, or at another commit, is compared with the results kept in git:

- **tables**: every CSV the two folders share, row by row in order (the tables are written sorted), cell by cell.
  Numbers are equal within ``tolerance`` (absolute); anything else is equal as text. A table in one folder only, or
  with another number of rows, is a difference; so is a column in one folder only (a table written before the
  column was added), and the columns both have are still compared. Figures are not compared: the same data give
  other bytes under another matplotlib.
- **attempts**: the records the tables count (``attempts.jsonl.gz``, `workers.experiments.results`), where both
  folders have them. Attempts are paired by what identifies them in their experiment (`IDENTITY`, the n-th of a
  repeated identity paired with the n-th), and every other field compared as the table cells are; the commit the
  attempt ran at is not compared (a rerun at another commit is what is being checked). An attempt in one folder
  only is a difference.

Pure: folders in, a `Comparison` out.
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from workers.experiments.results import ATTEMPTS_FILE, read_results_attempts

# the fields that name an attempt in its experiment (those of them an experiment's records have)
IDENTITY = ("experiment", "object", "scene_set", "method", "scene", "trial", "attempt", "push_kind", "contact",
            "proxy", "controller", "primitive")
NOT_COMPARED = frozenset({"commit"})
SHOWN = 20  # differences listed in full; the rest are counted


@dataclass(frozen=True)
class Difference:
    """One value that differs: where (``source`` is a CSV's name or ``attempts``; ``row`` names the row or the
    attempt), which column, and both values (None where one side has none)."""

    source: str
    row: str
    column: str
    a: object
    b: object


@dataclass
class Comparison:
    """What `compare_results` found. ``compared``: values compared per source; ``differences``: the first `SHOWN`
    in full; ``counts``: every difference, per source; ``largest``: per numeric column, the largest absolute
    difference (``source/column`` -> value); ``problems``: what could not be compared value by value (a table in one
    folder only, rows or columns that differ, attempts in one folder only)."""

    compared: Counter = field(default_factory=Counter)
    differences: list[Difference] = field(default_factory=list)
    counts: Counter = field(default_factory=Counter)
    largest: dict[str, float] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        """True when every value compared is equal and nothing was left out of the comparison."""
        return not self.counts and not self.problems

    def to_json(self) -> dict:
        return {"identical": self.identical, "compared": dict(self.compared), "differing": dict(self.counts),
                "largest_difference": self.largest, "problems": self.problems,
                "differences": [d.__dict__ for d in self.differences]}


def _number(value) -> float | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


def _compare_value(comparison: Comparison, source: str, row: str, column: str, a, b, tolerance: float) -> None:
    comparison.compared[source] += 1
    x, y = _number(a), _number(b)
    if x is not None and y is not None:
        key = f"{source}/{column}"
        if x == y or (math.isnan(x) and math.isnan(y)):  # equal infinities too
            comparison.largest.setdefault(key, 0.0)
            return
        gap = abs(x - y)
        comparison.largest[key] = max(comparison.largest.get(key, 0.0), gap)
        if not gap <= tolerance:  # NaN against a number differs
            _differ(comparison, source, row, column, a, b)
    elif a != b:
        _differ(comparison, source, row, column, a, b)


def _differ(comparison: Comparison, source: str, row: str, column: str, a, b) -> None:
    comparison.counts[source] += 1
    if len(comparison.differences) < SHOWN:
        comparison.differences.append(Difference(source, row, column, a, b))


def _read_csv(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        return list(reader.fieldnames or []), list(reader)


def _compare_tables(comparison: Comparison, a: Path, b: Path, tolerance: float) -> None:
    names_a, names_b = {p.name for p in a.glob("*.csv")}, {p.name for p in b.glob("*.csv")}
    for name in sorted(names_a ^ names_b):
        comparison.problems.append(f"{name}: only in {a if name in names_a else b}")
    for name in sorted(names_a & names_b):
        (columns_a, rows_a), (columns_b, rows_b) = _read_csv(a / name), _read_csv(b / name)
        shared = [c for c in columns_a if c in columns_b]
        if set(columns_a) != set(columns_b):  # a table from before a column was added: its other columns compared
            for side, only in ((a, set(columns_a) - set(columns_b)), (b, set(columns_b) - set(columns_a))):
                if only:
                    comparison.problems.append(f"{name}: columns only in {side}: {', '.join(sorted(only))}")
        if len(rows_a) != len(rows_b):
            comparison.problems.append(f"{name}: {len(rows_a)} rows against {len(rows_b)}")
            continue
        for index, (row_a, row_b) in enumerate(zip(rows_a, rows_b)):
            label = f"row {index + 1} ({', '.join(str(row_a[c]) for c in shared[:2])})"
            for column in shared:
                _compare_value(comparison, name, label, column, row_a[column], row_b[column], tolerance)


def _keyed(rows: list[dict]) -> dict[tuple, dict]:
    """Each attempt under its identity, the n-th repeat of an identity numbered n."""
    keyed, seen = {}, Counter()
    for row in rows:
        identity = tuple((name, row[name]) for name in IDENTITY if name in row)
        seen[identity] += 1
        keyed[identity + (("repeat", seen[identity]),)] = row
    return keyed


def _label(key: tuple) -> str:
    return " ".join(f"{name}={value}" for name, value in key if name != "repeat" or value > 1)


def _compare_attempts(comparison: Comparison, a: Path, b: Path, tolerance: float) -> None:
    has_a, has_b = (a / ATTEMPTS_FILE).exists(), (b / ATTEMPTS_FILE).exists()
    if not (has_a or has_b):
        return
    if has_a != has_b:
        comparison.problems.append(f"{ATTEMPTS_FILE}: only in {a if has_a else b}; the attempts are not compared")
        return
    rows_a, rows_b = _keyed(read_results_attempts(a)), _keyed(read_results_attempts(b))
    for side, only in ((a, rows_a.keys() - rows_b.keys()), (b, rows_b.keys() - rows_a.keys())):
        if only:
            shown = "; ".join(_label(k) for k in sorted(only, key=str)[:3])
            comparison.problems.append(f"{len(only)} attempts only in {side} ({shown}{' ...' * (len(only) > 3)})")
    for key in (k for k in rows_a if k in rows_b):
        row_a, row_b = rows_a[key], rows_b[key]
        for column in sorted((row_a.keys() | row_b.keys()) - NOT_COMPARED):
            _compare_value(comparison, "attempts", _label(key), column, row_a.get(column), row_b.get(column),
                           tolerance)


def compare_results(a: Path, b: Path, tolerance: float = 0.0) -> Comparison:
    """Compares results folder ``a`` with ``b`` (see the module docstring); numbers within ``tolerance`` are equal.

    Raises:
        FileNotFoundError: either folder does not exist.
        ValueError: a negative tolerance.
    """
    a, b = Path(a), Path(b)
    for folder in (a, b):
        if not folder.is_dir():
            raise FileNotFoundError(f"no results folder {folder}")
    if not tolerance >= 0:
        raise ValueError(f"tolerance {tolerance} is not >= 0")
    comparison = Comparison()
    _compare_tables(comparison, a, b, tolerance)
    _compare_attempts(comparison, a, b, tolerance)
    return comparison


def format_comparison(comparison: Comparison, a: Path, b: Path) -> str:
    """The comparison in words: the verdict, per source what was compared and how much differs, the largest
    differences, the problems and the first differences."""
    lines = [f"{a} against {b}: " + ("identical" if comparison.identical else "DIFFERENT")]
    for source, count in sorted(comparison.compared.items()):
        lines.append(f"  {source}: {count} values compared, {comparison.counts.get(source, 0)} differ")
    largest = sorted(((v, k) for k, v in comparison.largest.items() if v > 0), reverse=True)[:10]
    if largest:
        lines.append("  largest numeric differences: " + ", ".join(f"{k} {v:.3g}" for v, k in largest))
    lines += [f"  {problem}" for problem in comparison.problems]
    for d in comparison.differences:
        lines.append(f"  {d.source}, {d.row}, {d.column}: {d.a!r} against {d.b!r}")
    hidden = sum(comparison.counts.values()) - len(comparison.differences)
    if hidden > 0:
        lines.append(f"  ... and {hidden} more (--json lists the counts)")
    return "\n".join(lines)
